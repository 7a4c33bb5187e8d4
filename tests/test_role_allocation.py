"""RoleAllocation: automation level κ (eqs 3-4) and stiffness K_v = κ k_max (eq 2)."""

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from pydrake.systems.analysis import Simulator

from pa_drake.learning.role_allocation import (
    RoleAllocation,
    automation_level_step,
    force_through_stages,
    nan_hold_ticks,
)
from pa_drake.params import RoleAllocationParams

DT = 1e-3


def make(params=None, m=3, force_dim=3, force=None, p=None, pd=None):
    """A RoleAllocation alone in a Simulator with fixed inputs."""
    params = RoleAllocationParams() if params is None else params
    system = RoleAllocation(m, force_dim, params, DT)
    sim = Simulator(system)
    ctx = sim.get_mutable_context()
    system.GetInputPort("external_force").FixValue(
        ctx, np.zeros(force_dim) if force is None else np.asarray(force, float)
    )
    system.GetInputPort("measured_position").FixValue(
        ctx, np.zeros(m) if p is None else np.asarray(p, float)
    )
    system.GetInputPort("desired_position").FixValue(
        ctx, np.zeros(m) if pd is None else np.asarray(pd, float)
    )
    sim.Initialize()
    return system, sim


def kappa_of(system, sim):
    return system.GetOutputPort("automation_level").Eval(sim.get_context())[0]


def trace(system, sim, t_final):
    """κ at every tick t_k = k·dt up to t_final (the value the output shows at t_k)."""
    n = round(t_final / DT)
    out = np.empty(n + 1)
    out[0] = kappa_of(system, sim)
    for k in range(1, n + 1):
        sim.AdvanceTo(k * DT)
        out[k] = kappa_of(system, sim)
    return np.arange(n + 1) * DT, out


@pytest.mark.parametrize("f_r, f_min", [(1.0, 0.01), (2.0, 0.05)])
def test_free_growth_follows_the_exponential_and_reaches_one_on_time(f_r, f_min):
    # Zero force and zero error: κ̇ = κ/f_r + f_min, κ(0) = 0 → κ = f_r f_min (e^{t/f_r} − 1).
    params = RoleAllocationParams(f_r=f_r, f_min=f_min)
    system, sim = make(params)
    t_full = f_r * math.log(1.0 + 1.0 / (f_r * f_min))
    t, kappa = trace(system, sim, t_full + 0.5)
    grow = (t > 0.5) & (t < t_full - 0.05)
    expected = f_r * f_min * np.expm1(t[grow] / f_r)
    np.testing.assert_allclose(kappa[grow], expected, rtol=0.01)
    reached = t[np.argmax(kappa >= 1.0)]
    assert kappa.max() == 1.0
    assert reached == pytest.approx(t_full, rel=0.01)
    assert np.all(kappa[t >= reached] == 1.0)  # saturated, eq (3) at κ = 1


def test_table_1_reaches_full_automation_at_4_615_s():
    system, sim = make()
    t, kappa = trace(system, sim, 5.0)
    assert t[np.argmax(kappa >= 1.0)] == pytest.approx(4.615, rel=0.01)


@pytest.mark.parametrize("force_n", [20.0, 12.0])
def test_force_above_lambda_2_at_full_automation_drives_kappa_to_zero(force_n):
    # κ(0) = 1, ‖F‖ > λ₂, no error: κ̇ = (κ/f_r + f_min) c with c = 1 − (F/λ₂)³ < 0, so
    # κ + f_r f_min = (1 + f_r f_min) e^{c t/f_r}, and κ hits 0 at
    # t = (f_r/|c|) ln(1 + 1/(f_r f_min)).
    params = RoleAllocationParams(initial_level=1.0)
    system, sim = make(params, force=[0.0, force_n, 0.0])
    c = 1.0 - (force_n / params.lambda_2) ** 3
    t_zero = params.f_r / -c * math.log(1.0 + 1.0 / (params.f_r * params.f_min))
    t, kappa = trace(system, sim, t_zero + 0.5)
    hit = t[np.argmax(kappa <= 0.0)]
    assert hit == pytest.approx(t_zero, rel=0.01)
    assert np.all(kappa[t >= hit] == 0.0)  # held at 0, eq (3) at κ = 0
    assert np.all(np.diff(kappa) <= 0.0)


def test_force_below_lambda_2_keeps_full_automation():
    system, sim = make(RoleAllocationParams(initial_level=1.0), force=[9.0, 0.0, 0.0])
    _, kappa = trace(system, sim, 1.0)
    assert np.all(kappa == 1.0)


def test_error_equal_to_lambda_1_holds_kappa():
    # ‖p − p_d‖ = λ₁ makes the bracket of eq (4) zero: κ̇ = 0 wherever κ is.
    params = RoleAllocationParams(initial_level=0.4, lambda_1=0.025)
    system, sim = make(params, m=2, p=[0.515, 0.02], pd=[0.5, 0.0])  # error (0.015, 0.02)
    _, kappa = trace(system, sim, 2.0)
    np.testing.assert_allclose(kappa, 0.4, atol=1e-12)


def test_larger_error_lowers_kappa_at_the_predicted_rate():
    # ‖p̃‖ = 3 λ₁ at κ = 0.5: κ̇ = (0.5/f_r + f_min)(1 − 3) = −1.02 /s at the first tick.
    params = RoleAllocationParams(initial_level=0.5)
    system, sim = make(params, m=1, p=[0.06], pd=[0.0])
    sim.AdvanceTo(DT)
    assert kappa_of(system, sim) == pytest.approx(0.5 - DT * 1.02, rel=1e-12)


@pytest.mark.parametrize("m", [1, 2, 3])
def test_stiffness_is_kappa_times_k_max_on_every_axis(m):
    params = RoleAllocationParams(k_max=1800.0, initial_level=0.3)
    system, sim = make(params, m=m)
    stiffness = system.GetOutputPort("stiffness")
    assert stiffness.size() == m
    for t in (0.0, 0.5, 1.7, 3.0):
        sim.AdvanceTo(t)
        kappa = kappa_of(system, sim)
        np.testing.assert_allclose(
            stiffness.Eval(sim.get_context()), np.full(m, 1800.0 * kappa), rtol=1e-15
        )
    assert kappa > 0.3


def feed(system, sim, forces, p=None):
    """Feed one F_h sample per tick (sample k at t_k = k·dt); κ, learning level and fault after
    each tick."""
    ctx = sim.get_mutable_context()
    port = system.GetInputPort("external_force")
    if p is not None:
        system.GetInputPort("measured_position").FixValue(ctx, np.asarray(p, float))
    out = []
    k0 = round(ctx.get_time() / DT)
    for k, f in enumerate(forces):
        port.FixValue(ctx, np.asarray(f, float))
        sim.AdvanceTo((k0 + k + 1) * DT)  # exactly one update (no drift of the time)
        c = sim.get_context()
        out.append(
            (
                kappa_of(system, sim),
                system.GetOutputPort("learning_level").Eval(c)[0],
                system.GetOutputPort("sensor_fault").Eval(c)[0],
            )
        )
    return np.array(out)


HOLD = nan_hold_ticks(RoleAllocationParams().force_hold_time, DT)


def test_hold_window_in_ticks():
    assert HOLD == 50
    assert nan_hold_ticks(0.02, 1e-3) == 20 and nan_hold_ticks(0.0, 1e-3) == 0
    assert nan_hold_ticks(0.05, 5e-4) == 100


@pytest.mark.parametrize("bad", [math.nan, math.inf, -math.inf])
def test_a_single_non_finite_force_sample_changes_nothing(bad):
    # κ rising during a demonstration (5 N, 5 mm): one bad sample in the middle is bridged by
    # the last finite one, and the trace equals the one without it.
    params = RoleAllocationParams(initial_level=0.3)
    samples = [[5.0, 0.0, 0.0]] * 200
    faulty = list(samples)
    faulty[100] = [bad, 0.0, 0.0]
    runs = []
    for forces in (samples, faulty):
        system, sim = make(params, p=[0.005, 0.0, 0.0])
        runs.append(feed(system, sim, forces))
    np.testing.assert_array_equal(runs[0], runs[1])
    assert runs[1][:, 2].max() == 0.0  # no fault latched
    np.testing.assert_array_equal(runs[1][:, 1], runs[1][:, 0])  # learners see κ


def test_bad_samples_are_bridged_up_to_the_hold_window_then_the_fault_latches():
    params = RoleAllocationParams(initial_level=1.0)
    system, sim = make(params)
    nan = [math.nan, 0.0, 0.0]
    # 50 bad ticks: bridged (κ stays 1 with the last finite force, 0).
    out = feed(system, sim, [nan] * HOLD)
    assert out[:, 0].min() == 1.0 and out[:, 2].max() == 0.0
    # The 51st latches the fault: κ falls linearly at 1/fault_fall_time, the learners see 1.
    out = feed(system, sim, [nan] * 100)
    assert out[:, 2].min() == 1.0 and out[:, 1].min() == 1.0
    fall = DT / params.fault_fall_time
    np.testing.assert_allclose(out[:, 0], 1.0 - fall * np.arange(1, 101), atol=1e-12)
    # Latched: finite samples again do not unlatch it; κ reaches 0 and stays there.
    out = feed(system, sim, [[0.0, 0.0, 0.0]] * 500)
    assert out[:, 2].min() == 1.0 and out[:, 1].min() == 1.0
    assert out[-1, 0] == 0.0 and np.all(np.diff(out[:, 0]) <= 0.0)
    K = system.GetOutputPort("stiffness").Eval(sim.get_context())
    assert np.all(K == 0.0)
    # A supervisor's reset: eq (4) again from κ = 0 (zero force and error: κ grows at f_min).
    system.clear_sensor_fault(sim.get_mutable_context())
    out = feed(system, sim, [[0.0, 0.0, 0.0]] * 100)
    assert out[:, 2].max() == 0.0 and 0.0 < out[-1, 0] < 0.01
    np.testing.assert_array_equal(out[:, 1], out[:, 0])


def test_a_run_of_bad_samples_shorter_than_the_hold_resets_the_count():
    system, sim = make(RoleAllocationParams(initial_level=1.0))
    nan = [math.nan, 0.0, 0.0]
    ok = [0.0, 0.0, 0.0]
    out = feed(system, sim, ([nan] * (HOLD - 1) + [ok]) * 4)  # 4 × 49 bad ticks, never 51
    assert out[:, 2].max() == 0.0 and out[:, 0].min() == 1.0


def test_zero_hold_latches_at_the_first_bad_sample():
    system, sim = make(RoleAllocationParams(initial_level=1.0, force_hold_time=0.0))
    out = feed(system, sim, [[math.inf, 0.0, 0.0]])
    assert out[0, 2] == 1.0 and out[0, 0] == pytest.approx(1.0 - DT / 0.5)


def test_hold_uses_the_last_finite_force():
    # A person pushing 30 N (> λ₂): κ falls; the bridged NaN ticks keep pushing it down exactly
    # as the held 30 N would.
    params = RoleAllocationParams(initial_level=1.0)
    push = [[30.0, 0.0, 0.0]]
    runs = []
    for forces in (push * 40, push * 10 + [[math.nan] * 3] * 30):
        system, sim = make(params)
        runs.append(feed(system, sim, forces))
    np.testing.assert_array_equal(runs[0], runs[1])
    assert runs[1][-1, 0] < 0.5


def test_non_finite_error_is_a_maximal_intervention():
    system, sim = make(RoleAllocationParams(initial_level=0.8), m=2, p=[math.nan, 0.0])
    sim.AdvanceTo(0.1)
    assert kappa_of(system, sim) == 0.0


def test_only_the_force_norm_matters_and_force_dim_is_free():
    # A 2-D force (the XY components of the wiping task) of norm 15 N in two directions.
    params = RoleAllocationParams(initial_level=1.0)
    results = []
    for force in ([15.0, 0.0], [9.0, -12.0]):
        system, sim = make(params, m=2, force_dim=2, force=force)
        sim.AdvanceTo(0.2)
        results.append(kappa_of(system, sim))
    assert results[0] == pytest.approx(results[1], rel=1e-12)
    assert results[0] < 1.0


finite_or_not = st.one_of(
    st.floats(min_value=0.0, max_value=1e3), st.sampled_from([math.nan, math.inf, 1e300])
)


@settings(max_examples=300, deadline=None)
@given(
    kappa=st.floats(min_value=0.0, max_value=1.0),
    force=finite_or_not,
    error=finite_or_not,
    f_r=st.floats(min_value=1e-3, max_value=10.0),
    f_min=st.floats(min_value=1e-4, max_value=1.0),
)
def test_step_keeps_kappa_in_the_unit_interval(kappa, force, error, f_r, f_min):
    nxt = automation_level_step(kappa, force, error, DT, f_r, f_min, 0.02, 10.0)
    assert 0.0 <= nxt <= 1.0
    if not (math.isfinite(force) and math.isfinite(error)):
        assert nxt == 0.0


@settings(max_examples=25, deadline=None)
@given(
    forces=st.lists(
        st.tuples(st.floats(-40, 40), st.floats(-40, 40), st.floats(-40, 40)),
        min_size=1,
        max_size=8,
    ),
    errors=st.lists(st.floats(-0.2, 0.2), min_size=1, max_size=8),
    k0=st.floats(0.0, 1.0),
)
def test_system_keeps_kappa_in_the_unit_interval(forces, errors, k0):
    system, sim = make(RoleAllocationParams(initial_level=k0), m=1)
    ctx = sim.get_mutable_context()
    t = 0.0
    for i in range(max(len(forces), len(errors))):
        system.GetInputPort("external_force").FixValue(ctx, np.array(forces[i % len(forces)]))
        system.GetInputPort("measured_position").FixValue(ctx, [errors[i % len(errors)]])
        t += 0.05
        sim.AdvanceTo(t)
        kappa = kappa_of(system, sim)
        assert 0.0 <= kappa <= 1.0


@settings(max_examples=40, deadline=None)
@given(
    samples=st.lists(
        st.tuples(st.sampled_from([0.0, 5.0, 12.0, 40.0, math.nan, math.inf]), st.integers(1, 80)),
        min_size=1,
        max_size=8,
    ),
    k0=st.floats(0.0, 1.0),
    hold=st.sampled_from([0.0, 0.005, 0.02]),
)
def test_any_sequence_of_force_samples_keeps_the_outputs_bounded(samples, k0, hold):
    """Runs of finite and non-finite samples: κ, K_v and the learning level stay finite and in
    range, and the fault latches exactly when a run of bad samples exceeds the hold window."""
    params = RoleAllocationParams(initial_level=k0, force_hold_time=hold)
    system, sim = make(params, m=1, p=[0.004])
    forces = [[value, 0.0, 0.0] for value, n in samples for _ in range(n)]
    out = feed(system, sim, forces)
    assert np.all(np.isfinite(out)) and out.min() >= 0.0 and out.max() <= 1.0
    limit = nan_hold_ticks(hold, DT)
    run, expected = 0, []
    latched = False
    for f in forces:
        run = 0 if math.isfinite(f[0]) else run + 1
        latched = latched or run > limit
        expected.append(1.0 if latched else 0.0)
    np.testing.assert_array_equal(out[:, 2], expected)
    assert np.all(out[out[:, 2] == 1.0, 1] == 1.0)
    K = system.GetOutputPort("stiffness").Eval(sim.get_context())[0]
    assert K == pytest.approx(out[-1, 0] * params.k_max, rel=1e-15, abs=0)


def test_outputs_have_no_direct_feedthrough():
    system = RoleAllocation(3)
    for i in range(system.num_input_ports()):
        for o in range(system.num_output_ports()):
            assert not system.HasDirectFeedthrough(i, o)


def test_state_lives_in_the_context():
    # Two contexts of one system evolve independently and identically (nothing on self).
    system = RoleAllocation(2, params=RoleAllocationParams(initial_level=0.2))
    runs = []
    for _ in range(2):
        sim = Simulator(system)
        ctx = sim.get_mutable_context()
        system.GetInputPort("external_force").FixValue(ctx, [3.0, 0.0, 0.0])
        system.GetInputPort("measured_position").FixValue(ctx, [0.01, 0.0])
        system.GetInputPort("desired_position").FixValue(ctx, [0.0, 0.0])
        sim.AdvanceTo(1.0)
        runs.append(kappa_of(system, sim))
    assert runs[0] == runs[1]
    fresh = system.CreateDefaultContext()
    assert system.GetOutputPort("automation_level").Eval(fresh)[0] == 0.2


def test_set_automation_level():
    system = RoleAllocation(2, params=RoleAllocationParams(k_max=1000.0))
    ctx = system.CreateDefaultContext()
    system.set_automation_level(ctx, 0.75)
    assert system.GetOutputPort("automation_level").Eval(ctx)[0] == 0.75
    np.testing.assert_array_equal(system.GetOutputPort("stiffness").Eval(ctx), [750.0, 750.0])
    with pytest.raises(ValueError, match="kappa"):
        system.set_automation_level(ctx, math.nan)


@pytest.mark.parametrize("q", [0.0, 0.5, 1.0])
def test_the_lock_gate_scales_the_rise_and_never_the_fall(q):
    params = RoleAllocationParams(rise_gate="lock", f_r=1e6)  # κ̇ ≈ f_min: a straight line
    system, sim = make(params)
    system.GetInputPort("lock_quality").FixValue(sim.get_mutable_context(), [q])
    sim.AdvanceTo(2.0)
    assert kappa_of(system, sim) == pytest.approx(q * params.f_min * 2.0, rel=1e-3, abs=1e-12)
    # A push above λ₂ makes κ_r negative: κ falls at the same rate whatever q is.
    system.set_automation_level(sim.get_mutable_context(), 0.5)
    system.GetInputPort("external_force").FixValue(sim.get_mutable_context(), [20.0, 0.0, 0.0])
    sim.AdvanceTo(2.1)
    rate = (0.5 / 1e6 + params.f_min) * (1.0 - 8.0)
    assert kappa_of(system, sim) == pytest.approx(0.5 + 0.1 * rate, rel=1e-3)


def test_a_non_finite_lock_quality_stops_the_rise():
    system, sim = make(RoleAllocationParams(rise_gate="lock"))
    system.GetInputPort("lock_quality").FixValue(sim.get_mutable_context(), [math.nan])
    sim.AdvanceTo(1.0)
    assert kappa_of(system, sim) == 0.0


# ---- the low-pass on F_h before eq. (4) (force_cutoff) -------------------------------------


def _stage_coefficient(cutoff):
    return DT / (DT + 1.0 / (2.0 * math.pi * cutoff))


def test_force_stages_step_response_is_the_two_stage_formula():
    # y_k = β y_{k−1} + α x_k twice, unit step from k = 1: y2_k = 1 − β^k − k α β^k.
    alpha = _stage_coefficient(3.0)
    beta = 1.0 - alpha
    stages = np.zeros(3)
    assert force_through_stages(np.zeros(1), stages, alpha) == 0.0  # started at 0 N
    got = [math.sqrt(force_through_stages(np.ones(1), stages, alpha)) for _ in range(400)]
    k = np.arange(1, 401)
    np.testing.assert_allclose(got, 1.0 - beta**k - k * alpha * beta**k, rtol=1e-12)


@pytest.mark.parametrize("frequency", [1.0, 10.0])
def test_force_stages_pass_a_sinusoid_with_the_gain_of_the_transfer_function(frequency):
    # Steady state of H(z)² with H = α / (1 − β z⁻¹): amplitude × |H(e^{jωΔt})|².
    alpha = _stage_coefficient(3.0)
    w = 2.0 * math.pi * frequency
    gain = (alpha / abs(1.0 - (1.0 - alpha) * np.exp(-1j * w * DT))) ** 2
    stages = np.zeros(3)
    t = np.arange(round(6.0 / DT)) * DT
    y = [force_through_stages(np.array([math.sin(w * s)]), stages, alpha) for s in t]
    peak = math.sqrt(max(y[len(t) // 2 :]))
    assert peak == pytest.approx(gain, rel=1e-3)


def _tremor_run(cutoff, amplitude=7.0, frequency=10.0, t_final=6.0):
    """κ from 0 under a tremor-like force alone (no tracking error)."""
    params = RoleAllocationParams(force_cutoff=cutoff)
    system, sim = make(params)
    port = system.GetInputPort("external_force")
    ctx = sim.get_mutable_context()
    out = []
    for k in range(1, round(t_final / DT) + 1):
        port.FixValue(ctx, [amplitude * math.sin(2 * math.pi * frequency * k * DT), 0.0, 0.0])
        sim.AdvanceTo(k * DT)
        out.append(kappa_of(system, sim))
    return np.arange(1, len(out) + 1) * DT, np.array(out)


def test_a_tremor_force_through_the_filter_leaves_the_free_growth_of_eq_4():
    # 7 N at 10 Hz through the stages at 3 Hz: about 0.6 N, (0.06)³ ≈ 2e-4 of eq. (4)'s rate,
    # so κ reaches 1 at the free-growth time f_r ln(1 + 1/(f_r f_min)) = 4.615 s.
    t, kappa = _tremor_run(3.0)
    assert t[np.argmax(kappa >= 1.0)] == pytest.approx(4.615, rel=0.01)
    # Without the filter the same force's peaks (0.34 of the cubic term at 7 N) slow it.
    t0, kappa0 = _tremor_run(0.0)
    assert kappa0.max() < 1.0 or t0[np.argmax(kappa0 >= 1.0)] > 4.615 * 1.1


def test_a_push_through_the_filter_still_drops_kappa_after_a_bounded_delay():
    # κ(0) = 1, a 20 N push after 0.1 s.  The stages pass 90 % of it once 1 − β^k (1 + k α)
    # ≥ 0.9 (k α ≈ 3.89, 0.21 s at 3 Hz); from then on eq. (4) sees at least 18 N, with which
    # κ falls from 1 to 0 in (f_r/|c|) ln(1 + 1/(f_r f_min)), c = 1 − 1.8³ (as in the test
    # above).  The raw force drops it sooner.
    alpha = _stage_coefficient(3.0)
    k = np.arange(1, 2000)
    t90 = k[np.argmax(1.0 - (1.0 - alpha) ** k * (1.0 + k * alpha) >= 0.9)] * DT
    params = RoleAllocationParams()
    bound = t90 + params.f_r / (1.8**3 - 1.0) * math.log1p(1.0 / (params.f_r * params.f_min))

    def zero_time(cutoff):
        # No force for 0.1 s (the stages start at 0 N), then the push.
        params = RoleAllocationParams(initial_level=1.0, force_cutoff=cutoff)
        system, sim = make(params)
        sim.AdvanceTo(0.1)
        system.GetInputPort("external_force").FixValue(sim.get_mutable_context(), [20.0, 0, 0])
        for k in range(1, 1001):
            sim.AdvanceTo(0.1 + k * DT)
            if kappa_of(system, sim) <= 0.0:
                return k * DT
        return math.inf

    raw, filtered = zero_time(0.0), zero_time(3.0)
    assert raw < filtered <= bound


@pytest.mark.parametrize("start_time", [0.0, 0.5])
def test_a_force_already_on_the_handle_passes_the_stages_unchanged(start_time):
    # The stages start at the first F_h they see, so a constant force is a constant output and
    # κ follows eq. (4) exactly as with the raw force (bit for bit).
    def kappa_trace(cutoff):
        params = RoleAllocationParams(force_cutoff=cutoff)
        system = RoleAllocation(3, 3, params, DT, start_time=start_time)
        sim = Simulator(system)
        ctx = sim.get_mutable_context()
        system.GetInputPort("external_force").FixValue(ctx, [6.0, -3.0, 2.0])
        for name in ("measured_position", "desired_position"):
            system.GetInputPort(name).FixValue(ctx, np.zeros(3))
        sim.Initialize()
        return trace(system, sim, start_time + 3.0)[1]

    np.testing.assert_array_equal(kappa_trace(3.0), kappa_trace(0.0))


def test_a_blind_force_sensor_latches_the_fault_with_the_filter_too():
    # Non-finite F_h never reaches the stages (the held force does), and a long run of them
    # latches the sensor fault as without the filter: κ falls to 0, the learners freeze.
    params = RoleAllocationParams(initial_level=1.0, force_cutoff=3.0)
    system, sim = make(params, force=[1.0, 0.0, 0.0])
    sim.AdvanceTo(0.2)
    system.GetInputPort("external_force").FixValue(sim.get_mutable_context(), [math.nan] * 3)
    sim.AdvanceTo(0.2 + params.force_hold_time + params.fault_fall_time + 0.05)
    ctx = sim.get_context()
    assert system.sensor_fault(ctx)
    assert kappa_of(system, sim) == 0.0
    assert system.GetOutputPort("learning_level").Eval(ctx)[0] == 1.0
    state = ctx.get_discrete_state(system._g_filtered).value()
    assert np.all(np.isfinite(state))
