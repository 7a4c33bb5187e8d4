"""PeriodicDmp: eqs (11)-(18), learning a known waveform and rolling it out."""

import math

import numpy as np
import pytest
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder, LeafSystem
from pydrake.systems.primitives import ConstantVectorSource, LogVectorOutput

from pa_drake.learning.dmp import (
    PeriodicDmp,
    basis_centres,
    basis_functions,
    forcing_term,
    rls_update,
    shape_target,
)
from pa_drake.params import DmpParams

DT = 1e-3
OMEGA = 2.4
RADIUS = 0.05
CENTRE = np.array([0.5, 0.1])


class Demonstration(LeafSystem):
    """A 5 cm circle p(t) = g + R (cos Ω t, sin Ω t) with its exact ṗ, p̈, while t < t_stop;
    afterwards every measured signal is NaN (the operator is gone).

    κ = 0 before t_stop, 1 after.
    """

    def __init__(self, t_stop):
        super().__init__()
        self._t_stop = t_stop
        for name, order in (("p", 0), ("v", 1), ("a", 2)):
            self.DeclareVectorOutputPort(
                name, 2, lambda c, o, k=order: o.SetFromVector(self._signal(c.get_time(), k))
            )
        self.DeclareVectorOutputPort(
            "kappa", 1, lambda c, o: o.SetFromVector([0.0 if self._learning(c.get_time()) else 1.0])
        )

    def _learning(self, t):
        return t < self._t_stop - 0.5 * DT

    def _signal(self, t, order):
        if not self._learning(t):
            return np.full(2, np.nan)
        ph = OMEGA * t
        c, s = math.cos(ph), math.sin(ph)
        if order == 0:
            return CENTRE + RADIUS * np.array([c, s])
        if order == 1:
            return RADIUS * OMEGA * np.array([-s, c])
        return -RADIUS * OMEGA**2 * np.array([c, s])


def circle(phase):
    return CENTRE[:, None] + RADIUS * np.vstack([np.cos(phase), np.sin(phase)])


def learn_then_roll_out(t_stop, t_final, params=None):
    """Learn the circle with κ = 0 until t_stop (true Ω, true anchor), then κ = 1 and no input."""
    params = DmpParams() if params is None else params
    b = DiagramBuilder()
    demo = b.AddSystem(Demonstration(t_stop))
    dmp = b.AddSystem(PeriodicDmp(2, params, DT))
    freq = b.AddSystem(ConstantVectorSource([OMEGA]))
    anchor = b.AddSystem(ConstantVectorSource(CENTRE))
    b.Connect(freq.get_output_port(), dmp.GetInputPort("common_frequency"))
    b.Connect(anchor.get_output_port(), dmp.GetInputPort("anchor"))
    b.Connect(demo.GetOutputPort("kappa"), dmp.GetInputPort("automation_level"))
    b.Connect(demo.GetOutputPort("p"), dmp.GetInputPort("measured_position"))
    b.Connect(demo.GetOutputPort("v"), dmp.GetInputPort("measured_velocity"))
    b.Connect(demo.GetOutputPort("a"), dmp.GetInputPort("measured_acceleration"))
    names = ("desired_position", "desired_velocity", "desired_acceleration", "phase", "weights")
    logs = {n: LogVectorOutput(dmp.GetOutputPort(n), b, DT) for n in names}
    sim = Simulator(b.Build())
    ctx = dmp.GetMyMutableContextFromRoot(sim.get_mutable_context())
    dmp.set_initial_position(ctx, circle(0.0)[:, 0])  # p_d(0) = p(0)
    sim.AdvanceTo(t_stop)
    weights_at_stop = dmp.weights(ctx)
    sim.AdvanceTo(t_final)
    out = {}
    for n in names:
        data = logs[n].FindLog(sim.get_context())
        out[n] = data.data()
        out["t"] = data.sample_times()
    return dmp, ctx, out, weights_at_stop


@pytest.fixture(scope="module")
def rollout():
    period = 2 * math.pi / OMEGA
    t_stop = 8.0  # ≈ 3 demonstrated periods
    return (t_stop, period, *learn_then_roll_out(t_stop, t_stop + 2 * period))


def test_rollout_reproduces_the_circle(rollout):
    t_stop, period, _dmp, _ctx, out, _ = rollout
    t = out["t"]
    sel = (t > t_stop) & (t <= t_stop + 2 * period - DT)
    err = np.linalg.norm(out["desired_position"][:, sel] - circle(OMEGA * t[sel]), axis=0)
    assert np.sqrt(np.mean(err**2)) < 2e-3
    assert np.all(np.isfinite(out["desired_position"]))


def test_rollout_velocity_and_acceleration(rollout):
    t_stop, period, _dmp, _ctx, out, _ = rollout
    t = out["t"]
    sel = (t > t_stop + 0.5) & (t <= t_stop + 2 * period - DT)
    ph = OMEGA * t[sel]
    v_ref = RADIUS * OMEGA * np.vstack([-np.sin(ph), np.cos(ph)])
    v_err = np.linalg.norm(out["desired_velocity"][:, sel] - v_ref, axis=0)
    assert np.sqrt(np.mean(v_err**2)) < 0.1 * RADIUS * OMEGA
    # ṗ_d and p̈_d are consistent: p̈_d is the time derivative of ṗ_d, ṗ_d that of p_d.
    acc_fd = np.gradient(out["desired_velocity"], t, axis=1)[:, sel]
    a_err = np.linalg.norm(out["desired_acceleration"][:, sel] - acc_fd, axis=0)
    assert np.sqrt(np.mean(a_err**2)) < 0.02 * RADIUS * OMEGA**2
    vel_fd = np.gradient(out["desired_position"], t, axis=1)[:, sel]
    dv = np.linalg.norm(out["desired_velocity"][:, sel] - vel_fd, axis=0)
    assert np.sqrt(np.mean(dv**2)) < 0.01 * RADIUS * OMEGA


def test_weights_do_not_move_at_full_automation(rollout):
    t_stop, _period, dmp, ctx, out, weights_at_stop = rollout
    assert np.abs(weights_at_stop).max() > 1.0  # something was learned (f_d ≈ 5 m)
    np.testing.assert_array_equal(dmp.weights(ctx), weights_at_stop)
    t = out["t"]
    logged = out["weights"][:, t >= t_stop]
    np.testing.assert_array_equal(
        logged, np.repeat(weights_at_stop.reshape(-1, 1), logged.shape[1], axis=1)
    )


def test_phase_advances_at_the_common_frequency(rollout):
    _, _, _, _, out, _ = rollout
    t = out["t"]
    grid = np.abs(t / DT - np.round(t / DT)) < 1e-6  # the last log sample is off the grid
    phase = out["phase"][0, grid]
    assert np.all((phase >= 0.0) & (phase <= 2 * math.pi))
    wrapped = np.angle(np.exp(1j * (phase - OMEGA * t[grid])))
    np.testing.assert_allclose(wrapped, 0.0, atol=1e-9)


def test_learned_weights_approximate_the_shape_target(rollout):
    # w_j should approach the kernel-weighted average of f_d (eq 18) around c_j; for the circle
    # f_d(Φ) = R (a_y β_y − 1) cos Φ − R a_y sin Φ in x.
    _, _, dmp, _ctx, _, weights = rollout
    p = DmpParams()
    c = dmp.centres
    fd_x = RADIUS * (p.alpha_y * p.beta_y - 1) * np.cos(c) - RADIUS * p.alpha_y * np.sin(c)
    amp = RADIUS * math.hypot(p.alpha_y * p.beta_y - 1, p.alpha_y)
    assert np.max(np.abs(weights[0] - fd_x)) < 0.1 * amp


def test_anchor_attracts_with_the_critically_damped_response():
    # w = 0, κ = 1: eq (12) with a_y = 4 β_y is critically damped with the double root
    # s = −a_y Ω / 2; from rest at p_d(0) = p0: p_d − g = (p0 − g)(1 + s t) e^{−s t}.
    omega = 1.0
    dmp = PeriodicDmp(1, DmpParams(), DT, initial_position=[0.3])
    sim = Simulator(dmp)
    ctx = sim.get_mutable_context()
    dmp.GetInputPort("common_frequency").FixValue(ctx, [omega])
    dmp.GetInputPort("anchor").FixValue(ctx, [0.1])
    dmp.GetInputPort("automation_level").FixValue(ctx, [1.0])
    for name in ("measured_position", "measured_velocity", "measured_acceleration"):
        dmp.GetInputPort(name).FixValue(ctx, [math.nan])
    s = DmpParams().alpha_y * omega / 2
    for t in (0.1, 0.2, 0.4, 0.8):
        sim.AdvanceTo(t)
        expected = 0.1 + 0.2 * (1 + s * t) * math.exp(-s * t)
        assert dmp.GetOutputPort("desired_position").Eval(ctx)[0] == pytest.approx(
            expected, abs=0.01 * 0.2
        )


def test_forgetting_is_rescaled_to_the_time_step():
    # Far from the phase Ψ_j ≈ 0, so eq (16) gives P_j ← P_j / λ_dt: after 0.2 s, P_j = λ^(−200)
    # whatever the time step, because λ_dt = λ^(dt / 1 ms).
    lam = 0.999
    for dt in (1e-3, 2e-3, 5e-4):
        dmp = PeriodicDmp(1, DmpParams(forgetting=lam, forgetting_basis="sample"), dt)
        assert dmp.forgetting_per_step(1.0) == pytest.approx(lam ** (dt / 1e-3), rel=1e-12)
        sim = Simulator(dmp)
        ctx = sim.get_mutable_context()
        dmp.GetInputPort("common_frequency").FixValue(ctx, [1.0])
        dmp.GetInputPort("anchor").FixValue(ctx, [0.0])
        dmp.GetInputPort("automation_level").FixValue(ctx, [1.0])
        for name in ("measured_position", "measured_velocity", "measured_acceleration"):
            dmp.GetInputPort(name).FixValue(ctx, [0.0])
        sim.AdvanceTo(0.2 - 0.5 * dt)  # updates at t = 0, dt, …, 0.2 − dt
        opposite = dmp.num_basis // 2  # centre at π, the phase stays < 0.2
        assert dmp.covariance(ctx)[opposite] == pytest.approx(lam**-200, rel=1e-9)


def test_forgetting_per_period_of_phase_is_independent_of_the_frequency():
    # forgetting_basis = "phase": far from the phase (Ψ_j ≈ 0) eq (16) gives P_j ← P_j / λ_dt
    # with λ_dt = λ_Φ^(Ω dt / 2π), so once the phase has advanced by Δ, P_j = λ_Φ^(−Δ / 2π)
    # whatever Ω (a memory in periods, not in seconds).
    lam_phi, delta = 0.5, 0.6
    for omega in (0.8, 2.4, 3.5):
        params = DmpParams(forgetting_basis="phase", forgetting_per_period=lam_phi)
        dmp = PeriodicDmp(1, params, DT)
        assert dmp.forgetting_per_step(omega) == pytest.approx(
            lam_phi ** (omega * DT / (2 * math.pi)), rel=1e-12
        )
        sim = Simulator(dmp)
        ctx = sim.get_mutable_context()
        for name, v in {
            "common_frequency": [omega],
            "anchor": [0.0],
            "automation_level": [1.0],
            "measured_position": [0.0],
            "measured_velocity": [0.0],
            "measured_acceleration": [0.0],
        }.items():
            dmp.GetInputPort(name).FixValue(ctx, v)
        ticks = round(delta / (omega * DT))
        sim.AdvanceTo((ticks - 0.5) * DT)
        opposite = dmp.num_basis // 2  # centre at π, the phase stays < 0.6
        assert dmp.covariance(ctx)[opposite] == pytest.approx(
            lam_phi ** (-ticks * omega * DT / (2 * math.pi)), rel=1e-9
        )


def test_partial_automation_slows_learning():
    # The (1 − κ) of eq (17) scales every weight step: after one tick from w = 0, w_j = (1 − κ) Ψ_j
    # P_j(1) f_d with P_j(1) = P_j(0) / (λ + Ψ_j P_j(0)).
    results = {}
    for kappa in (0.0, 0.6, 1.0):
        dmp = PeriodicDmp(1, DmpParams(), DT, initial_position=[0.2])
        ctx = dmp.CreateDefaultContext()
        values = {
            "common_frequency": [2.0],
            "anchor": [0.1],
            "automation_level": [kappa],
            "measured_position": [0.15],
            "measured_velocity": [0.3],
            "measured_acceleration": [-0.4],
        }
        for name, v in values.items():
            dmp.GetInputPort(name).FixValue(ctx, v)
        simulator = Simulator(dmp, ctx)
        simulator.AdvanceTo(0.5 * DT)
        results[kappa] = dmp.weights(ctx)[0]
    p = DmpParams()
    fd = -0.4 / 4.0 - p.alpha_y * (p.beta_y * (0.1 - 0.15) - 0.3 / 2.0)
    psi = basis_functions(0.0, basis_centres(p.num_basis), p.basis_width)
    cov = 1.0 / (dmp.forgetting_per_step(2.0) + psi)
    np.testing.assert_allclose(results[0.0], psi * cov * fd, rtol=1e-12)
    np.testing.assert_allclose(results[0.6], 0.4 * psi * cov * fd, rtol=1e-12)
    np.testing.assert_array_equal(results[1.0], 0.0)


def test_first_tick_matches_the_paper_equations():
    # From a state with learned weights, one tick of the system: transformation step with
    # Ψ(Φ_k), phase + dt Ω, then RLS on the sample at Φ_k (an oracle from the equations).
    params = DmpParams(num_basis=12)
    dmp = PeriodicDmp(2, params, DT, initial_position=[0.31, 0.12])
    ctx = dmp.CreateDefaultContext()
    rng = np.random.default_rng(0)
    w0 = rng.normal(size=(2, 12))
    ctx.get_mutable_discrete_state(dmp.state_group("weights")).SetFromVector(w0.reshape(-1))
    internal = ctx.get_discrete_state(dmp.state_group("internal")).value().copy()
    phase0 = 0.7
    psi0 = basis_functions(phase0, dmp.centres, dmp.width)
    internal[2:4] = forcing_term(w0, psi0)  # keep the derived entries consistent
    internal[4 + 12 :] = psi0  # layout [z, f, P, Ψ]
    ctx.get_mutable_discrete_state(dmp.state_group("internal")).SetFromVector(internal)
    ctx.get_mutable_discrete_state(dmp.state_group("phase")).SetFromVector([phase0])
    g, om, p, v, a = (
        np.array([0.3, 0.1]),
        2.2,
        np.array([0.32, 0.1]),
        np.array([0.1, -0.2]),
        np.array([-0.3, 0.05]),
    )
    for name, val in {
        "common_frequency": [om],
        "anchor": g,
        "automation_level": [0.25],
        "measured_position": p,
        "measured_velocity": v,
        "measured_acceleration": a,
    }.items():
        dmp.GetInputPort(name).FixValue(ctx, val)
    Simulator(dmp, ctx).AdvanceTo(0.5 * DT)
    # The oracle, written from eqs. (11)-(18) with numpy.
    ay, by = params.alpha_y, params.beta_y
    psi_oracle = np.exp(params.basis_width * (np.cos(phase0 - dmp.centres) - 1.0))  # eq. (14)
    f0 = (w0 * psi_oracle).sum(axis=1) / psi_oracle.sum()
    z1 = DT * om * (ay * (by * (g - np.array([0.31, 0.12]))) + f0)  # eq. (12), z(0) = 0
    pd1 = np.array([0.31, 0.12]) + DT * om * z1  # eq. (13), with the new z
    np.testing.assert_allclose(dmp.GetOutputPort("desired_position").Eval(ctx), pd1, rtol=1e-13)
    np.testing.assert_allclose(dmp.GetOutputPort("desired_velocity").Eval(ctx), om * z1, rtol=1e-12)
    assert dmp.GetOutputPort("phase").Eval(ctx)[0] == pytest.approx(phase0 + DT * om, rel=1e-14)
    lam = dmp.forgetting_per_step(om)
    cov1 = (1.0 / lam) * (1.0 - psi_oracle / (lam + psi_oracle))  # eq. (16) with P(0) = 1
    f_d = a / om**2 - ay * (by * (g - p) - v / om)  # eq. (18)
    w1 = w0 + 0.75 * psi_oracle * cov1 * (f_d[:, None] - w0)  # eqs. (15), (17)
    np.testing.assert_allclose(dmp.weights(ctx), w1, rtol=1e-12)
    np.testing.assert_allclose(dmp.covariance(ctx), cov1, rtol=1e-12)
    # p̈_d = Ω ż at the new state (eq. (12) with Ψ at the new phase and the new weights).
    psi1 = np.exp(params.basis_width * (np.cos(phase0 + DT * om - dmp.centres) - 1.0))
    f1 = (w1 * psi1).sum(axis=1) / psi1.sum()
    zdot = om * (ay * (by * (g - pd1) - z1) + f1)
    np.testing.assert_allclose(
        dmp.GetOutputPort("desired_acceleration").Eval(ctx), om * zdot, rtol=1e-9
    )


def test_non_positive_frequency_holds_the_primitive():
    dmp = PeriodicDmp(2, DmpParams(), DT, initial_position=[0.3, 0.2])
    sim = Simulator(dmp)
    ctx = sim.get_mutable_context()
    for name, v in {
        "common_frequency": [math.nan],
        "anchor": [0.0, 0.0],
        "automation_level": [0.0],
        "measured_position": [0.0, 0.0],
        "measured_velocity": [0.0, 0.0],
        "measured_acceleration": [0.0, 0.0],
    }.items():
        dmp.GetInputPort(name).FixValue(ctx, v)
    sim.AdvanceTo(0.5)
    np.testing.assert_array_equal(dmp.GetOutputPort("desired_position").Eval(ctx), [0.3, 0.2])
    assert dmp.GetOutputPort("phase").Eval(ctx)[0] == 0.0
    np.testing.assert_array_equal(dmp.weights(ctx), 0.0)
    dmp.GetInputPort("common_frequency").FixValue(ctx, [-1.0])
    sim.AdvanceTo(1.0)
    np.testing.assert_array_equal(dmp.GetOutputPort("desired_position").Eval(ctx), [0.3, 0.2])


def test_core_functions():
    centres = basis_centres(8)
    np.testing.assert_allclose(centres, 2 * np.pi * np.arange(8) / 8)
    phase = 1.3
    psi = basis_functions(phase, centres, 20.0)
    np.testing.assert_allclose(psi, np.exp(20.0 * (np.cos(phase - centres) - 1)))
    w = np.arange(16.0).reshape(2, 8)
    np.testing.assert_allclose(forcing_term(w, psi), (w * psi).sum(axis=1) / psi.sum())
    # eq (18) at p = g, ṗ = 0: f_d = p̈/Ω².
    assert shape_target(1.0, 0.0, 2.0, 1.0, 2.0, 20.0, 5.0) == pytest.approx(0.5)
    # eqs (15)-(17): identical to the literal eq (16) form with a per-axis P_{i,j}.
    weights = np.zeros((2, 8))
    cov = np.ones(8)
    fd = np.array([0.3, -0.2])
    rls_update(weights, cov, psi, fd, 0.5, 0.99)
    literal_p = (1 / 0.99) * (1.0 - 1.0 / (0.99 / psi + 1.0))
    np.testing.assert_allclose(cov, literal_p, rtol=1e-12)
    np.testing.assert_allclose(weights, 0.5 * psi * literal_p * fd[:, None], rtol=1e-12)


def test_set_initial_position():
    dmp = PeriodicDmp(3, initial_position=[1.0, 2.0, 3.0])
    ctx = dmp.CreateDefaultContext()
    np.testing.assert_array_equal(dmp.GetOutputPort("desired_position").Eval(ctx), [1, 2, 3])
    dmp.set_initial_position(ctx, [0.4, 0.5, 0.6])
    np.testing.assert_array_equal(dmp.GetOutputPort("desired_position").Eval(ctx), [0.4, 0.5, 0.6])
    np.testing.assert_array_equal(dmp.GetOutputPort("desired_velocity").Eval(ctx), 0.0)
    assert dmp.GetOutputPort("weights").size() == 3 * dmp.num_basis
    with pytest.raises(ValueError, match="p0"):
        dmp.set_initial_position(ctx, [0.0, math.inf, 0.0])


def test_outputs_have_no_direct_feedthrough():
    dmp = PeriodicDmp(3)
    for i in range(dmp.num_input_ports()):
        for o in range(dmp.num_output_ports()):
            assert not dmp.HasDirectFeedthrough(i, o)


def test_two_contexts_are_independent():
    dmp = PeriodicDmp(1, DmpParams(num_basis=10), DT)
    finals = []
    for _ in range(2):
        ctx = dmp.CreateDefaultContext()
        for name, v in {
            "common_frequency": [3.0],
            "anchor": [0.2],
            "automation_level": [0.2],
            "measured_position": [0.25],
            "measured_velocity": [0.1],
            "measured_acceleration": [0.0],
        }.items():
            dmp.GetInputPort(name).FixValue(ctx, v)
        Simulator(dmp, ctx).AdvanceTo(0.3)
        finals.append(
            [
                ctx.get_discrete_state(i).value().copy()
                for i in range(ctx.num_discrete_state_groups())
            ]
        )
    for a, b in zip(*finals, strict=False):
        np.testing.assert_array_equal(a, b)
