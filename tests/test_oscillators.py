"""AdaptiveFrequencyOscillators: eqs (1), (5)-(10), fed from Drake source systems.

Convergence times used below were measured with the paper's form (``PAPER``: a = 50, η = 1,
M = 1, Ω = min ω_i) and the default ω(0) = 2 rad/s (see the module docstring of the oscillators
for why slow signals are slower); the normalized form is tested at the end of the file:

* Figures measured with the DC law (``offset_estimator = "dc_law"``, the earlier default; the
  midrange default is faster on slow signals, see the module docstring of the oscillators):
  5 cm signals at 2.4-4 rad/s settle within 2 % in 8-9 s; at 1.6-2 rad/s in 11-17 s; at 1.2 rad/s
  in 33 s.  Below the loop's own bandwidth (the phase loop's natural frequency is √(a A/2) ≈
  1.1 rad/s for A = 5 cm, and the DC term learns at η = 1 /s) the separation between the fast phase
  and the slow adaptation is gone: α₀ follows part of the signal and the frequency estimate wanders.
  A 5 cm signal at 0.8 rad/s was still wandering by ±6 % after 120 s, so the two slowest cases use
  a 10 cm amplitude (hand-demonstrated slow movements are large), settling within 2 % in 35 s
  (0.8 rad/s) and 21 s (1.0 rad/s).  Each window below starts with a margin of ≥ 5 s.
"""

import dataclasses
import math

import numpy as np
import pytest
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import (
    Adder,
    ConstantVectorSource,
    LogVectorOutput,
    MatrixGain,
    Sine,
)

from pa_drake.learning.oscillators import (
    AdaptiveFrequencyOscillators,
    axis_step,
    fourier_estimate,
)
from pa_drake.params import OscillatorParams

DT = 1e-3
PAPER = OscillatorParams(coupling_form="paper", frequency_average="none")
NORMALIZED = OscillatorParams(coupling_form="normalized", frequency_average="period")


class Rig:
    """p = offset + A sin(ω t + φ₀) per axis (Drake Sine + constant) → oscillators; κ constant."""

    def __init__(self, freqs, amps, offsets, phases=None, kappa=0.0, params=PAPER, log_period=0.01):
        m = len(freqs)
        phases = np.zeros(m) if phases is None else np.asarray(phases, float)
        b = DiagramBuilder()
        sine = b.AddSystem(Sine(np.asarray(amps, float), np.asarray(freqs, float), phases))
        const = b.AddSystem(ConstantVectorSource(np.asarray(offsets, float)))
        adder = b.AddSystem(Adder(2, m))
        b.Connect(sine.get_output_port(0), adder.get_input_port(0))
        b.Connect(const.get_output_port(), adder.get_input_port(1))
        self.kappa_source = b.AddSystem(ConstantVectorSource([float(kappa)]))
        self.osc = b.AddSystem(AdaptiveFrequencyOscillators(m, params, DT))
        b.Connect(adder.get_output_port(), self.osc.GetInputPort("measured_position"))
        b.Connect(self.kappa_source.get_output_port(), self.osc.GetInputPort("automation_level"))
        self.logs = {
            name: LogVectorOutput(self.osc.GetOutputPort(name), b, log_period)
            for name in ("frequencies", "common_frequency")
        }
        self.diagram = b.Build()
        self.sim = Simulator(self.diagram)
        p0 = np.asarray(offsets, float) + np.asarray(amps, float) * np.sin(phases)
        self.osc.set_initial_offset(self.context(), p0)  # α_{i,0}(0) = p_i(0)

    def context(self):
        return self.osc.GetMyMutableContextFromRoot(self.sim.get_mutable_context())

    def set_kappa(self, kappa):
        ctx = self.kappa_source.GetMyMutableContextFromRoot(self.sim.get_mutable_context())
        self.kappa_source.get_mutable_source_value(ctx).set_value([float(kappa)])

    def run(self, t):
        self.sim.AdvanceTo(t)
        return self

    def log(self, name):
        data = self.logs[name].FindLog(self.sim.get_context())
        return data.sample_times(), data.data()

    def state(self):
        ctx = self.context()
        return [
            ctx.get_discrete_state(i).value().copy() for i in range(ctx.num_discrete_state_groups())
        ]


def worst_relative_error(rig, name, target, t0, t1, row=0):
    t, data = rig.log(name)
    sel = (t >= t0) & (t <= t1)
    assert sel.sum() > 10
    return np.max(np.abs(data[row, sel] - target) / target)


def test_5cm_sinusoid_at_2_4_rad_s_within_2_percent_by_10_s():
    rig = Rig([2.4], [0.05], [0.5]).run(15.0)
    assert worst_relative_error(rig, "frequencies", 2.4, 10.0, 15.0) < 0.02
    assert worst_relative_error(rig, "common_frequency", 2.4, 10.0, 15.0) < 0.02
    # The DC term has found the 0.5 m offset.
    offset = rig.osc.GetOutputPort("offset").Eval(rig.context())[0]
    assert offset == pytest.approx(0.5, abs=2e-3)


@pytest.mark.parametrize(
    "freq, amplitude, t0",
    [
        (4.0, 0.05, 10.0),
        (3.2, 0.05, 10.0),
        (2.4, 0.05, 10.0),
        (2.0, 0.05, 20.0),
        (1.6, 0.05, 22.0),
        (1.2, 0.05, 40.0),
        (1.0, 0.10, 30.0),
        (0.8, 0.10, 40.0),
    ],
)
def test_frequency_sweep_from_one_initial_frequency(freq, amplitude, t0):
    assert OscillatorParams().initial_frequency == 2.0
    rig = Rig([freq], [amplitude], [0.5]).run(t0 + 5.0)
    assert worst_relative_error(rig, "frequencies", freq, t0, t0 + 5.0) < 0.02


def test_figure_8_common_frequency_is_the_minimum():
    # x at ω, y at 2ω (the paper's shape "8" at 1.1 rad/s): ω_y → 2ω, ω_x → ω, Ω = min → ω.
    w = 1.1
    rig = Rig([w, 2 * w], [0.10, 0.05], [0.5, 0.2]).run(25.0)
    assert worst_relative_error(rig, "common_frequency", w, 15.0, 25.0) < 0.03
    assert worst_relative_error(rig, "frequencies", w, 15.0, 25.0, row=0) < 0.03
    assert worst_relative_error(rig, "frequencies", 2 * w, 15.0, 25.0, row=1) < 0.03
    _t, omega = rig.log("frequencies")
    _, common = rig.log("common_frequency")
    np.testing.assert_array_equal(common[0], omega.min(axis=0))


@pytest.mark.parametrize("gating", ["literal", "coupling"])
def test_full_automation_freezes_the_learned_state_exactly(gating):
    rig = Rig(
        [2.4, 2.4],
        [0.05, 0.04],
        [0.5, 0.1],
        phases=[math.pi / 2, 0.0],
        params=OscillatorParams(gating=gating, coupling_form="paper", frequency_average="none"),
    ).run(3.0)
    rig.set_kappa(1.0)
    rig.run(3.0 + DT)  # the tick at t = 3 s still saw κ = 0 (inputs sampled at t_k)
    osc = rig.osc
    names = ("frequencies", "common_frequency", "offset", "position_estimate")
    before = {n: osc.GetOutputPort(n).Eval(rig.context()).copy() for n in names}
    alpha0, beta0 = osc.fourier_coefficients(rig.context())
    phi0 = osc.phases(rig.context())
    steps = 4000
    rig.run(3.0 + DT + steps * DT)
    alpha1, beta1 = osc.fourier_coefficients(rig.context())
    np.testing.assert_array_equal(alpha1, alpha0)  # bitwise
    np.testing.assert_array_equal(beta1, beta0)
    for n in ("frequencies", "common_frequency", "offset"):
        np.testing.assert_array_equal(osc.GetOutputPort(n).Eval(rig.context()), before[n])
    phi1 = osc.phases(rig.context())
    if gating == "literal":
        # eq (5) as printed: φ̇ = (1 − κ)(…) = 0, so the whole state is frozen.
        np.testing.assert_array_equal(phi1, phi0)
        np.testing.assert_array_equal(
            osc.GetOutputPort("position_estimate").Eval(rig.context()), before["position_estimate"]
        )
    else:
        # φ̇ = ω − (1 − κ)(…) = ω: the phase free-runs at the frozen frequencies.
        omega = before["frequencies"]
        advance = np.angle(np.exp(1j * (phi1 - phi0 - omega * steps * DT)))
        np.testing.assert_allclose(advance, 0.0, atol=1e-9)


@pytest.mark.parametrize("gating, expected", [("literal", 2.4 / (1 - 0.25)), ("coupling", 2.4)])
def test_gating_forms_at_constant_partial_automation(gating, expected):
    # Held 0 < κ < 1: the literal form stays locked only with (1 − κ) ω = ω_true, so ω inflates to
    # ω_true / (1 − κ) = 3.2 rad/s; the coupling form locks at ω_true.
    params = OscillatorParams(gating=gating, coupling_form="paper", frequency_average="none")
    rig = Rig([2.4], [0.05], [0.5], kappa=0.25, params=params).run(35.0)
    assert worst_relative_error(rig, "frequencies", expected, 30.0, 35.0) < 0.01


def test_frequency_clamp():
    # Signals outside [min_frequency, max_frequency] push ω onto a bound, never past it.
    params = OscillatorParams(
        min_frequency=1.0,
        max_frequency=3.0,
        initial_frequency=2.0,
        coupling_form="paper",
        frequency_average="none",
    )
    fast = Rig([9.0], [0.5], [0.0], params=params).run(5.0)
    _, omega = fast.log("frequencies")
    assert omega.min() >= 1.0 and omega.max() <= 3.0
    assert np.mean(omega[0, -100:] == 3.0) > 0.5  # pinned at the upper bound
    slow = Rig([0.6], [0.3], [0.0], params=params).run(20.0)
    _, omega = slow.log("frequencies")
    assert omega.min() >= 1.0 and omega.max() <= 3.0
    assert np.all(omega[0, -100:] == 1.0)  # pinned at the lower bound


def test_non_finite_measurement_suspends_learning():
    osc = AdaptiveFrequencyOscillators(2, time_step=DT, initial_offset=[0.5, 0.1])
    sim = Simulator(osc)
    ctx = sim.get_mutable_context()
    osc.GetInputPort("measured_position").FixValue(ctx, [math.nan, 0.3])
    osc.GetInputPort("automation_level").FixValue(ctx, [0.0])
    sim.AdvanceTo(1.0)
    omega = osc.GetOutputPort("frequencies").Eval(ctx)
    offset = osc.GetOutputPort("offset").Eval(ctx)
    assert omega[0] == OscillatorParams().initial_frequency and offset[0] == 0.5
    assert np.all(np.isfinite(omega)) and np.all(np.isfinite(offset))
    assert offset[1] > 0.1  # the healthy axis keeps learning its offset


def test_set_initial_offset_and_initial_outputs():
    params = OscillatorParams(initial_frequency=3.0)
    osc = AdaptiveFrequencyOscillators(3, params, DT, initial_offset=[1.0, 2.0, 3.0])
    ctx = osc.CreateDefaultContext()
    np.testing.assert_array_equal(osc.GetOutputPort("offset").Eval(ctx), [1.0, 2.0, 3.0])
    np.testing.assert_array_equal(osc.GetOutputPort("frequencies").Eval(ctx), [3.0] * 3)
    assert osc.GetOutputPort("common_frequency").Eval(ctx)[0] == 3.0
    osc.set_initial_offset(ctx, [0.4, -0.2, 0.9])
    np.testing.assert_array_equal(osc.GetOutputPort("offset").Eval(ctx), [0.4, -0.2, 0.9])
    np.testing.assert_array_equal(
        osc.GetOutputPort("position_estimate").Eval(ctx), [0.4, -0.2, 0.9]
    )
    with pytest.raises(ValueError, match="offset"):
        osc.set_initial_offset(ctx, [0.0, 1.0])


def test_fourier_estimate_matches_the_series():
    alpha = [0.5, 0.1, -0.03, 0.02]
    beta = [0.0, 0.0, 0.07, -0.01]
    phi = 1.234
    series = sum(alpha[c] * math.cos(c * phi) + beta[c] * math.sin(c * phi) for c in range(4))
    estimate = fourier_estimate(phi, np.array(alpha), np.array(beta))
    assert estimate == pytest.approx(series, rel=1e-14)


def test_more_harmonics_lock_on_a_two_harmonic_signal():
    # M = 2 on p = 0.05 sin(2.4 t) + 0.02 sin(4.8 t): the fundamental is found, and p̂ tracks p.
    b = DiagramBuilder()
    sine = b.AddSystem(Sine(np.array([0.05, 0.02]), np.array([2.4, 4.8]), np.zeros(2)))
    mix = b.AddSystem(MatrixGain(np.array([[1.0, 1.0]])))
    osc = b.AddSystem(AdaptiveFrequencyOscillators(1, OscillatorParams(num_harmonics=2), DT))
    k = b.AddSystem(ConstantVectorSource([0.0]))
    b.Connect(sine.get_output_port(0), mix.get_input_port())
    b.Connect(mix.get_output_port(), osc.GetInputPort("measured_position"))
    b.Connect(k.get_output_port(), osc.GetInputPort("automation_level"))
    log_p = LogVectorOutput(mix.get_output_port(), b, DT)
    log_e = LogVectorOutput(osc.GetOutputPort("position_estimate"), b, DT)
    sim = Simulator(b.Build())
    sim.AdvanceTo(40.0)
    ctx = osc.GetMyContextFromRoot(sim.get_context())
    assert osc.GetOutputPort("frequencies").Eval(ctx)[0] == pytest.approx(2.4, rel=0.02)
    t = log_p.FindLog(sim.get_context()).sample_times()
    p = log_p.FindLog(sim.get_context()).data()[0]
    est = log_e.FindLog(sim.get_context()).data()[0]
    tail = t > 35.0
    assert np.sqrt(np.mean((p[tail] - est[tail]) ** 2)) < 0.1 * 0.05


def test_outputs_have_no_direct_feedthrough():
    osc = AdaptiveFrequencyOscillators(3)
    for i in range(osc.num_input_ports()):
        for o in range(osc.num_output_ports()):
            assert not osc.HasDirectFeedthrough(i, o)


def test_second_run_reproduces_the_first():
    # All state is in the Context: resetting it reproduces a run bit for bit.
    rig = Rig([2.4], [0.05], [0.5])
    default = rig.diagram.CreateDefaultContext()
    rig.run(2.0)
    first = rig.state()
    rig.sim.get_mutable_context().SetTimeStateAndParametersFrom(default)
    rig.osc.set_initial_offset(rig.context(), [0.5])
    rig.sim.Initialize()
    rig.run(2.0)
    for a, b in zip(first, rig.state(), strict=False):
        np.testing.assert_array_equal(a, b)


def paper_oscillator_oracle(p_of_t, steps, kappa, gating, params):
    """Eqs. (5)-(9) for one axis, M = 1, DC law of eq. (9) with c = 0, written from the paper
    with forward Euler (an oracle independent of the package): (φ, ω, α₀, α₁) after ``steps``."""
    phi, omega, a0, a1 = 0.0, params.initial_frequency, p_of_t(0.0), 0.0
    gate = 1.0 - kappa
    for k in range(steps):
        p = p_of_t(k * DT)
        e = p - (a0 + a1 * math.cos(phi))  # eqs. (7)-(8)
        pull = params.coupling * e * math.sin(phi)
        dphi = gate * (omega - pull) if gating == "literal" else omega - gate * pull  # eq. (5)
        domega = -gate * pull  # eq. (6)
        da0 = gate * params.offset_learning_rate * e  # eq. (9), c = 0
        da1 = gate * params.learning_rate * math.cos(phi) * e  # eq. (9), c = 1
        phi = (phi + DT * dphi) % (2 * math.pi)
        omega = min(max(omega + DT * domega, params.min_frequency), params.max_frequency)
        a0, a1 = a0 + DT * da0, a1 + DT * da1
    return phi, omega, a0, a1


@pytest.mark.parametrize("gating", ["literal", "coupling"])
def test_system_matches_an_oracle_of_the_paper_equations(gating):
    params = OscillatorParams(
        gating=gating, offset_estimator="dc_law", coupling_form="paper", frequency_average="none"
    )
    osc = AdaptiveFrequencyOscillators(1, params, DT, initial_offset=[0.5])
    ctx = osc.CreateDefaultContext()
    osc.GetInputPort("automation_level").FixValue(ctx, [0.3])
    sim = Simulator(osc, ctx)

    def p_of_t(t):
        return 0.5 + 0.05 * math.sin(2.4 * t)

    steps = 1500
    for k in range(steps):
        osc.GetInputPort("measured_position").FixValue(ctx, [p_of_t(k * DT)])
        sim.AdvanceTo((k + 0.5) * DT)
    phi, omega, a0, a1 = paper_oscillator_oracle(p_of_t, steps, 0.3, gating, params)
    a, b = osc.fourier_coefficients(ctx)
    np.testing.assert_allclose(osc.phases(ctx), [phi], rtol=1e-9)
    np.testing.assert_allclose(osc.GetOutputPort("frequencies").Eval(ctx), [omega], rtol=1e-9)
    np.testing.assert_allclose(a[0], [a0, a1], rtol=1e-9, atol=1e-12)
    np.testing.assert_array_equal(b, 0.0)
    assert omega != params.initial_frequency


def test_midrange_offset_is_the_centre_of_a_figure_8():
    # x at ω, y at 2ω around (0.52, 0.06): (max + min)/2 over ≥ 1 period is the centre on both.
    w = 1.1
    rig = Rig([w, 2 * w], [0.10, 0.05], [0.52, 0.06], phases=[0.3, 1.0]).run(25.0)
    offset = rig.osc.GetOutputPort("offset").Eval(rig.context())
    np.testing.assert_allclose(offset, [0.52, 0.06], atol=1e-3)


def test_midrange_relocks_on_a_circle_moved_by_6_cm():
    # Lock on a 5 cm circle at 2.4 rad/s around (0.5, 0); then the same circle, same phase,
    # around (0.52, 0.06).  The midrange finds the new centre within ≈ 1.25 periods and Ω is
    # within 3 % after ≈ 5 s; the DC law (a d = 3 > ω: the phase stalls while α₀ lags) took 9 s.
    b = DiagramBuilder()
    sine = b.AddSystem(
        Sine(np.array([0.05, 0.05]), np.array([2.4, 2.4]), np.array([math.pi / 2, 0.0]))
    )
    centre = b.AddSystem(ConstantVectorSource([0.5, 0.0]))
    adder = b.AddSystem(Adder(2, 2))
    b.Connect(sine.get_output_port(0), adder.get_input_port(0))
    b.Connect(centre.get_output_port(), adder.get_input_port(1))
    osc = b.AddSystem(AdaptiveFrequencyOscillators(2, PAPER, DT, initial_offset=[0.55, 0.0]))
    k = b.AddSystem(ConstantVectorSource([0.0]))
    b.Connect(adder.get_output_port(), osc.GetInputPort("measured_position"))
    b.Connect(k.get_output_port(), osc.GetInputPort("automation_level"))
    log = LogVectorOutput(osc.GetOutputPort("common_frequency"), b, 0.01)
    sim = Simulator(b.Build())
    sim.AdvanceTo(20.0)
    ctx = centre.GetMyMutableContextFromRoot(sim.get_mutable_context())
    centre.get_mutable_source_value(ctx).set_value([0.52, 0.06])
    sim.AdvanceTo(35.0)
    data = log.FindLog(sim.get_context())
    t, common = data.sample_times(), data.data()[0]
    assert np.max(np.abs(common[t >= 27.0] / 2.4 - 1.0)) < 0.03
    assert np.max(np.abs(common[t >= 32.0] / 2.4 - 1.0)) < 0.01
    offset = osc.GetOutputPort("offset").Eval(osc.GetMyContextFromRoot(sim.get_context()))
    np.testing.assert_allclose(offset, [0.52, 0.06], atol=1e-3)


# ------------------------------------------------------------------------------------------
# Normalized coupling (coupling_form = "normalized") and the period mean of ω in eq (1)
# ------------------------------------------------------------------------------------------


def test_normalized_form_is_invariant_to_the_task_size():
    # Every law of the normalized form is homogeneous of degree 0 in (p, p̂, α, β, Â): scaling
    # the signal (centre at 0) scales the whole Fourier state and leaves φ and ω unchanged (the
    # amplitude floor, a length, is set below both signals' half-ranges).
    params = OscillatorParams(
        coupling_form="normalized", frequency_average="period", amplitude_floor=1e-9
    )
    runs = [
        Rig([1.8, 1.8], [a, 0.6 * a], [0.0, 0.0], phases=[math.pi / 2, 0.0], params=params).run(
            12.0
        )
        for a in (0.02, 0.12)
    ]
    (_, w_small), (_, w_large) = (r.log("frequencies") for r in runs)
    np.testing.assert_allclose(w_small, w_large, rtol=1e-6)
    assert np.max(np.abs(w_small[:, -100:] / 1.8 - 1.0)) < 0.03


@pytest.mark.parametrize("nu", [0.5, 1.0])
def test_normalized_phase_never_stalls(nu):
    # φ̇ = ω (1 − gate ν r sin φ) with |r| = |clip(e/Â, −1, 1)| ≤ 1: the phase advances by at
    # least (1 − ν) ω dt per step, whatever the error (a moved centre cannot stop it).
    rng = np.random.default_rng(3)
    amp, omega = 0.03, 2.0
    for _ in range(2000):
        phi = rng.uniform(0.0, 2 * math.pi)
        p = rng.normal(scale=0.5)  # errors up to ~50 Â
        nxt, *_ = axis_step(
            phi,
            omega,
            np.array([0.0, 0.03]),
            np.zeros(2),
            p,
            1.0,
            DT,
            nu * omega / amp,
            1.0,
            False,
            0.5,
            20.0,
            0.0,
            0.5 * omega,
            amp,
        )
        assert (nxt - phi) % (2 * math.pi) >= (1.0 - nu) * omega * DT - 1e-15


@pytest.mark.parametrize("freq, amplitude, settle", [(4.0, 0.005, 8.0), (0.8, 0.12, 25.0)])
def test_normalized_form_locks_small_fast_and_large_slow_signals(freq, amplitude, settle):
    # The paper's a e sin φ is in metres: a·A = 0.25 rad/s for 5 mm, 6 rad/s for 12 cm against
    # ω = 4 and 0.8.  Per radian of phase and unit relative error, both lock within 3 %.
    rig = Rig(
        [freq, freq],
        [amplitude, amplitude],
        [0.5, 0.0],
        phases=[math.pi / 2, 0.0],
        params=NORMALIZED,
    ).run(settle + 5.0)
    assert worst_relative_error(rig, "common_frequency", freq, settle, settle + 5.0) < 0.03


def test_period_mean_removes_the_harmonic_ripple_from_the_common_frequency():
    # M = 1 on p = 0.04 sin(1.5 t) + 0.012 cos(4.5 t) (a 30 % 3rd harmonic): the harmonic stays in
    # e and swings ω_i within each period; the mean over one period 2π/ω_i has zero gain at ω_i
    # and its harmonics, so Ω = min ω̄_i is steady.
    b = DiagramBuilder()
    sine = b.AddSystem(
        Sine(np.array([0.04, 0.012]), np.array([1.5, 4.5]), np.array([0.0, math.pi / 2]))
    )
    mix = b.AddSystem(MatrixGain(np.array([[1.0, 1.0]])))
    osc = b.AddSystem(AdaptiveFrequencyOscillators(1, NORMALIZED, DT))
    k = b.AddSystem(ConstantVectorSource([0.0]))
    b.Connect(sine.get_output_port(0), mix.get_input_port())
    b.Connect(mix.get_output_port(), osc.GetInputPort("measured_position"))
    b.Connect(k.get_output_port(), osc.GetInputPort("automation_level"))
    log_w = LogVectorOutput(osc.GetOutputPort("frequencies"), b, 0.01)
    log_c = LogVectorOutput(osc.GetOutputPort("common_frequency"), b, 0.01)
    sim = Simulator(b.Build())
    sim.AdvanceTo(40.0)
    t = log_w.FindLog(sim.get_context()).sample_times()
    tail = t > 30.0
    w = log_w.FindLog(sim.get_context()).data()[0, tail]
    common = log_c.FindLog(sim.get_context()).data()[0, tail]
    assert np.max(np.abs(w / 1.5 - 1.0)) > 0.03  # the ripple is there
    assert np.max(np.abs(common / 1.5 - 1.0)) < 0.01  # and gone from Ω


def test_basic_divisor_finds_the_fundamental_of_whole_ratios():
    from pa_drake.learning.oscillators import basic_divisor

    assert basic_divisor(np.array([2.4, 2.4]), 3, 0.05, 0.5) == 1  # circle
    assert basic_divisor(np.array([1.1, 2.2]), 3, 0.05, 0.5) == 1  # figure 8: eq. (1)
    assert basic_divisor(np.array([2.0, 3.0]), 3, 0.05, 0.5) == 2  # 2:3 Lissajous: Ω = 1
    assert basic_divisor(np.array([3.0, 4.0]), 3, 0.05, 0.5) == 3  # 3:4
    assert basic_divisor(np.array([2.0, 3.04]), 3, 0.05, 0.5) == 2  # within the tolerance
    assert basic_divisor(np.array([2.0, 2.4]), 3, 0.05, 0.5) == 1  # 6:5: no whole ratio for k ≤ 3
    assert basic_divisor(np.array([0.8, 1.2]), 3, 0.05, 0.5) == 1  # Ω = 0.4 would be below ω_min


@pytest.mark.parametrize("basic", ["min", "harmonic"])
def test_lissajous_2_3_basic_frequency(basic):
    # x at 2Ω, y at 3Ω with Ω = 0.9 rad/s: eq. (1) returns 2Ω (a period in which the curve does
    # not close); the harmonic form returns Ω once it has held for one of its periods.
    w = 0.9
    params = dataclasses.replace(NORMALIZED, basic_frequency=basic)
    rig = Rig([2 * w, 3 * w], [0.04, 0.04], [0.5, 0.0], params=params).run(40.0)
    expected = w if basic == "harmonic" else 2 * w
    assert worst_relative_error(rig, "common_frequency", expected, 30.0, 40.0) < 0.03


def test_harmonic_basic_frequency_keeps_eq_1_on_a_figure_8():
    w = 1.1
    params = dataclasses.replace(PAPER, basic_frequency="harmonic")
    rig = Rig([w, 2 * w], [0.10, 0.05], [0.5, 0.2], params=params).run(25.0)
    base = Rig([w, 2 * w], [0.10, 0.05], [0.5, 0.2]).run(25.0)
    np.testing.assert_array_equal(rig.log("common_frequency")[1], base.log("common_frequency")[1])


def test_lock_quality_rises_once_the_oscillator_has_locked():
    # A 5 cm sinusoid at 2.4 rad/s locks within 10 s (paper form): q is 0 while ω(0) = 2 is
    # 17 % off, and 1 once the phase runs at ω (mean pull < μ₀ ω) and the fit has closed.
    rig = Rig([2.4], [0.05], [0.5]).run(1.0)
    port = rig.osc.GetOutputPort("lock_quality")
    assert port.Eval(rig.context())[0] == 0.0
    rig.run(15.0)
    assert port.Eval(rig.context())[0] == 1.0


def test_lock_quality_stays_zero_on_a_signal_the_oscillator_cannot_follow():
    # 3 mm at 12 rad/s with ω clamped to [0.5, 3]: the oscillator never locks, whatever κ does.
    params = dataclasses.replace(PAPER, max_frequency=3.0)
    rig = Rig([12.0], [0.003], [0.5], params=params).run(20.0)
    assert rig.osc.GetOutputPort("lock_quality").Eval(rig.context())[0] == 0.0


def _on_oscillators(b, position, m, params, initial_offset=None):
    """m oscillators added to ``b``, learning from the output port ``position`` at κ = 0."""
    kappa = b.AddSystem(ConstantVectorSource([0.0]))
    osc = b.AddSystem(AdaptiveFrequencyOscillators(m, params, DT, initial_offset=initial_offset))
    b.Connect(position, osc.GetInputPort("measured_position"))
    b.Connect(kappa.get_output_port(), osc.GetInputPort("automation_level"))
    return osc


def _after_an_approach(params, w=2.4, amplitude=0.025, approach=0.05, t_end=40.0):
    """The hand moves `approach` m along x over 2 s, then draws a circle there: the time from
    which Ω stays within 3 % of w (None if it does not by t_end)."""
    from pydrake.systems.primitives import TrajectorySource
    from pydrake.trajectories import PiecewisePolynomial

    b = DiagramBuilder()
    sine = b.AddSystem(Sine([amplitude] * 2, [w] * 2, [math.pi / 2, 0.0]))
    knots = np.array([[0.55, 0.55 - approach / 2, 0.55 - approach], [0.0, 0.0, 0.0]])
    ramp = b.AddSystem(TrajectorySource(PiecewisePolynomial.FirstOrderHold([0, 1, 2], knots)))
    adder = b.AddSystem(Adder(2, 2))
    b.Connect(sine.get_output_port(0), adder.get_input_port(0))
    b.Connect(ramp.get_output_port(), adder.get_input_port(1))
    osc = _on_oscillators(b, adder.get_output_port(), 2, params)
    log = LogVectorOutput(osc.GetOutputPort("common_frequency"), b, 0.05)
    sim = Simulator(b.Build())
    osc.set_initial_offset(
        osc.GetMyMutableContextFromRoot(sim.get_mutable_context()), [0.55 + amplitude, 0.0]
    )
    sim.AdvanceTo(t_end)
    data = log.FindLog(sim.get_context())
    ok = np.abs(data.data()[0] - w) / w < 0.03
    times = data.sample_times()
    return next((times[k] for k in range(len(ok)) if ok[k:].all()), None)


def test_a_window_held_at_the_locked_frequency_recovers_from_the_approach():
    # The 5 cm approach leaves a constant error that pulls ω down while the centre lags; with
    # windows of 2π/ω the window grows as ω falls. Held at the last locked ω it does not.
    held = _after_an_approach(dataclasses.replace(PAPER, centre_window="locked"))
    free = _after_an_approach(PAPER)
    assert held is not None and held < 25.0
    assert free is None or free > 35.0


def test_gate_is_one_minus_the_clipped_level_and_closed_on_nan():
    from pa_drake.learning.oscillators import gate_from_level

    assert [gate_from_level(k) for k in (-0.5, 0.0, 0.3, 1.0, 1.7)] == pytest.approx(
        [1.0, 1.0, 0.7, 0.0, 0.0]
    )
    assert gate_from_level(math.nan) == 0.0


@pytest.mark.parametrize("w, amplitude", [(4.0, 0.005), (3.5, 0.015)])
def test_crossing_seed_recovers_small_fast_tasks_after_the_approach(w, amplitude):
    # After the 5 cm approach ω sits far below a small fast circle, outside the locking range of
    # eqs. (5)-(6) (normalized form, windows held at the locked ω: not within 3 % by 45 s); the
    # period between the coordinate's own crossings seeds ω and the loop locks.
    base = dataclasses.replace(NORMALIZED, centre_window="locked")
    seeded = dataclasses.replace(base, frequency_seed="crossings")
    assert _after_an_approach(base, w=w, amplitude=amplitude, t_end=45.0) is None
    t_lock = _after_an_approach(seeded, w=w, amplitude=amplitude, t_end=45.0)
    assert t_lock is not None and t_lock < 25.0


def test_crossing_seed_leaves_a_locking_oscillator_alone():
    # 5 cm at 2.4 rad/s from ω(0) = 2 (17 % off, inside the locking range): no seed is made and
    # the run is the same as without the option, to the last bit.
    logs = []
    for seed in ("none", "crossings"):
        params = dataclasses.replace(PAPER, frequency_seed=seed)
        _, w = Rig([2.4], [0.05], [0.5], params=params).run(15.0).log("frequencies")
        logs.append(w)
    np.testing.assert_array_equal(logs[0], logs[1])


def _seed_run(params, w, amplitude, t_end):
    """p = 0.55 + A cos(ω t) on one axis from ω(0) = ω_min, κ = 0, read at every tick until the
    first seed (or ``t_end``): (t, φ, ω) of that tick and of the one before."""
    b = DiagramBuilder()
    sine = b.AddSystem(Sine([amplitude], [w], [math.pi / 2]))
    offset = b.AddSystem(ConstantVectorSource([0.55]))
    adder = b.AddSystem(Adder(2, 1))
    b.Connect(sine.get_output_port(0), adder.get_input_port(0))
    b.Connect(offset.get_output_port(), adder.get_input_port(1))
    params = dataclasses.replace(params, initial_frequency=params.min_frequency)
    osc = _on_oscillators(b, adder.get_output_port(), 1, params, initial_offset=[0.55])
    sim = Simulator(b.Build())
    ctx = osc.GetMyContextFromRoot(sim.get_context())
    frequency = osc.GetOutputPort("frequencies")
    before = (0.0, 0.0, params.min_frequency)
    for k in range(1, round(t_end / DT)):
        sim.AdvanceTo(k * DT)
        now = (sim.get_context().get_time(), osc.phases(ctx)[0], frequency.Eval(ctx)[0])
        if abs(now[2] - before[2]) > 1e-3:
            return before, now
        before = now
    return before, before


@pytest.mark.parametrize("w", [0.8, 2.4, 4.0])
def test_a_seed_also_sets_the_phase_of_the_crossing(w):
    # p − c = A cos θ, θ = ω t.  The crossing of the high-passed p through +ρ_h E (rising) comes
    # at θ = asin(ρ_h) − π/2 − atan(ω_min/ω) on a steady sinusoid (a first-order high-pass leads
    # by atan(ω_min/ω)); the seed's tick sets φ there.  E's release since the peak on the
    # upper side, 3/4 of a period before, lowers the threshold by e^(−(3/4) ω_min/ω) at most,
    # and the crossing comes that much earlier in phase.
    params = dataclasses.replace(INVARIANT, normalized_frequency_gain=1e-9)
    before, (t, phi, omega) = _seed_run(params, w, 0.03, 6 * 2 * math.pi / w)
    assert abs(before[2] - params.min_frequency) < 1e-6 and abs(omega - w) < 0.03 * w  # the seed
    miss = (phi - w * t + math.pi) % (2 * math.pi) - math.pi
    rho = params.seed_hysteresis
    released = math.asin(rho) - math.asin(rho * math.exp(-0.75 * params.min_frequency / w))
    assert -0.01 < miss < released + 0.01


def test_crossings_come_from_both_sides_of_a_one_sided_transient():
    # A 5 cm approach before a 5 mm circle at 2.4 rad/s: the high-passed approach peaks at
    # 3.2 cm on one side.  The hysteresis is a share of the smaller of the two sides' peaks, so
    # the circle's own crossings count once the low-pass has caught up with the approach
    # (1/ω_min · ln(3.2 cm / 5 mm) ≈ 3.7 s after it): the seed and the lock follow within four
    # periods (2.6 s each).  With the threshold a share of the larger peak (released over
    # 2π/ω_min) it stayed above the circle for another 8 s, and Ω was within 3 % after 29 s.
    t_lock = _after_an_approach(INVARIANT, w=2.4, amplitude=0.005, t_end=30.0)
    assert t_lock is not None and t_lock < 2.0 + 3.7 + 4 * 2 * math.pi / 2.4


def test_a_crossing_sooner_than_the_fastest_period_is_chatter():
    # A 2 cm sinusoid at 1.2 rad/s with a 30 Hz ripple of 1.5 mm while it rises, and thresholds
    # of ±0.4 mm: at each upward crossing the ripple takes it back and forth across them within
    # 33 ms.  Those crossings come sooner than 2π/ω_max after the last and do not count, so the
    # period read is the sinusoid's and the seed takes ω from ω_min to 1.2 rad/s (counted, two
    # 33 ms periods agree and seed the clamp ω_max = 20 rad/s).
    from pydrake.systems.primitives import TrajectorySource
    from pydrake.trajectories import PiecewisePolynomial

    t = np.arange(0.0, 25.0, DT)
    rising = np.cos(1.2 * t) > 0.0
    p = 0.02 * np.sin(1.2 * t) + 0.0015 * np.sin(2 * math.pi * 30.0 * t) * rising
    params = dataclasses.replace(
        INVARIANT, normalized_frequency_gain=1e-9, seed_hysteresis=0.02, initial_frequency=0.5
    )
    b = DiagramBuilder()
    source = b.AddSystem(TrajectorySource(PiecewisePolynomial.FirstOrderHold(t, p[None, :])))
    osc = _on_oscillators(b, source.get_output_port(), 1, params)
    log = LogVectorOutput(osc.GetOutputPort("frequencies"), b, 0.01)
    sim = Simulator(b.Build())
    sim.AdvanceTo(t[-1])
    omega = log.FindLog(sim.get_context()).data()[0]
    assert omega.max() < 1.3
    assert abs(omega[-1] - 1.2) < 0.03 * 1.2


def test_harmonics_wait_until_the_oscillator_is_at_the_coordinates_period():
    # After the 5 cm approach to a 10 cm circle at 2.4 rad/s, eqs. (9)-(10) with M = 3 fit
    # the approach and the circle at a fraction of its frequency by the harmonics c >= 2, and
    # Ω is within 3 % later than with M = 1.  With harmonic_learning = "at_period" the fit is its
    # first harmonic until ω_x is at the coordinate's own crossing period, as with M = 1.
    def locked(M, mode):
        params = dataclasses.replace(INVARIANT, num_harmonics=M, harmonic_learning=mode)
        return _after_an_approach(params, w=2.4, amplitude=0.05, t_end=45.0)

    alone = locked(1, "always")
    gated = locked(3, "at_period")
    assert alone is not None and gated is not None and abs(gated - alone) < 0.5
    always = locked(3, "always")
    assert always is None or always > gated + 3.0


#: Every option of docs/design.md §8 that acts on the oscillators.
INVARIANT = dataclasses.replace(
    NORMALIZED, centre_window="locked", frequency_seed="crossings", basic_frequency="harmonic"
)


@pytest.mark.parametrize("w_signal", [2.04, 2.075, 1.92, 1.85])
def test_lock_quality_reads_the_rate_the_phase_runs_at(w_signal):
    # ω held at ω(0) = 2 rad/s (ν_ω ≈ 0): the phase locks to a signal a few % off and runs at its
    # rate, so μ = 1 − w_signal/ω and q = clip(2 − |μ|/μ₀, 0, 1) with μ₀ = 3 %.
    params = dataclasses.replace(NORMALIZED, normalized_frequency_gain=1e-9)
    rig = Rig([w_signal], [0.02], [0.5], params=params).run(30.0)
    assert rig.log("frequencies")[1][0, -1] == pytest.approx(2.0, abs=1e-6)
    q = rig.osc.GetOutputPort("lock_quality").Eval(rig.context())[0]
    expected = min(max(2.0 - abs(1.0 - w_signal / 2.0) / 0.03, 0.0), 1.0)
    assert q == pytest.approx(expected, abs=0.06)


@pytest.mark.parametrize("w, amplitude", [(0.8, 0.03), (0.6, 0.02), (0.6, 0.04)])
def test_a_window_held_at_the_locked_frequency_still_holds_a_slow_period(w, amplitude):
    # Until an axis locks, windows held at ω(0) = 2 rad/s span 3.9 s, less than the period of a
    # task slower than 1.6 rad/s: the midrange then moves with the signal and the fit does not
    # close (measured: Ω within 3 % after 35-53 s, more than 4 periods).  The coordinate's own
    # crossing period, when longer, sets the window: Ω within 3 % in less than 4 periods.
    t_lock = _after_an_approach(INVARIANT, w=w, amplitude=amplitude, t_end=60.0)
    assert t_lock is not None and t_lock < 4 * 2 * math.pi / w


def test_learning_starts_at_start_time_as_if_the_signal_started_there():
    # Before start_time the state holds exactly; from it, eqs. (5)-(10) run as they would on
    # the same signal started at t = 0 (the laws do not depend on t itself).
    start, w, amp = 1.0, 2.4, 0.05

    def run(start_time, phase):
        # α_0 starts at p(start_time) = 0 in both runs.
        osc = AdaptiveFrequencyOscillators(
            1, NORMALIZED, DT, initial_offset=[0.0], start_time=start_time
        )
        b = DiagramBuilder()
        sine = b.AddSystem(Sine([amp], [w], [phase]))
        b.AddSystem(osc)
        kappa = b.AddSystem(ConstantVectorSource([0.0]))
        b.Connect(sine.get_output_port(0), osc.GetInputPort("measured_position"))
        b.Connect(kappa.get_output_port(), osc.GetInputPort("automation_level"))
        sim = Simulator(b.Build())
        ctx = osc.GetMyContextFromRoot(sim.get_context())
        return osc, sim, ctx, osc.CreateDefaultContext()

    osc, sim, ctx, held = run(start, -w * start)  # p(start) = 0, as p(0) of the other run
    sim.AdvanceTo(start - DT)
    for i in range(ctx.num_discrete_state_groups()):
        np.testing.assert_array_equal(
            ctx.get_discrete_state(i).value(), held.get_discrete_state(i).value()
        )
    sim.AdvanceTo(start + 3.0)
    late = osc.GetOutputPort("frequencies").Eval(ctx)[0]
    osc0, sim0, ctx0, _ = run(0.0, 0.0)
    sim0.AdvanceTo(3.0)
    early = osc0.GetOutputPort("frequencies").Eval(ctx0)[0]
    assert late != NORMALIZED.initial_frequency
    assert late == pytest.approx(early, rel=1e-9)


def test_voting_frequencies_leave_out_the_axes_that_barely_move():
    from pa_drake.learning.oscillators import voting_frequencies

    amp = np.array([0.059, 0.0023])  # a stroke and what a tilted plane leaves on its second axis
    np.testing.assert_array_equal(voting_frequencies(np.array([2.0, 1.7]), amp, 0.1), [2.0])
    np.testing.assert_array_equal(voting_frequencies(np.array([2.0, 1.7]), amp, 0.0), [2.0, 1.7])
    # Every axis at the amplitude floor (no movement yet): all of them vote.
    floor = np.full(2, 0.001)
    np.testing.assert_array_equal(voting_frequencies(np.array([2.0, 1.7]), floor, 0.1), [2.0, 1.7])


@pytest.mark.parametrize(("share", "expected"), [(0.0, 1.4), (0.1, 2.0)])
def test_an_axis_that_barely_moves_sets_omega_only_without_the_axis_share(share, expected):
    # x: a 5 cm stroke at 2 rad/s; y: 2 mm at 1.4 rad/s (4 % of x), which the scale-invariant
    # coupling locks on. Eq. (1) takes the smaller ω_i, that of the axis with no task; with
    # ρ_a = 0.1 only x forms Ω.
    params = dataclasses.replace(NORMALIZED, frequency_axis_share=share)
    rig = Rig([2.0, 1.4], [0.05, 0.002], [0.5, 0.2], params=params).run(40.0)
    assert worst_relative_error(rig, "common_frequency", expected, 30.0, 40.0) < 0.03
