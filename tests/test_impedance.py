"""The tank impedance controller (paper §2.5) on the simulated arm, checked against physics."""

import math
from pathlib import Path

import numpy as np
import pytest
from conftest import build_loop
from conftest import energy_balance as _energy_balance
from conftest import tool_jacobian as _jacobian
from pydrake.systems.framework import DiagramBuilder, LeafSystem
from pydrake.systems.primitives import ConstantVectorSource

from pa_drake.control import TankImpedanceController
from pa_drake.params import ImpedanceParams, TankParams
from pa_drake.robot import HOME_Q, add_arm_world, home_tool_pose, set_home_pose

K_MAX = 2500.0
F = 10.0
HOME_TIP = home_tool_pose(add_arm_world(DiagramBuilder())).translation()

INPUTS = {
    "robot_state": 14,
    "desired_position": 3,
    "desired_velocity": 3,
    "desired_acceleration": 3,
    "variable_stiffness": 3,
    "force_feedforward": 3,
    "safety_stop": 1,
    "surface_normal": 3,
}
OUTPUTS = {
    "joint_torque": 7,
    "tank_energy": 1,
    "stiffness_scale": 1,
    "tool_position": 3,
    "tool_velocity": 3,
    "tool_angular_velocity": 3,
    "fallback_active": 1,
    "translational_damping": 3,
}


# ----------------------------------------------------------------------------------------------
# Structure


def test_ports_and_no_direct_feedthrough():
    world = add_arm_world(DiagramBuilder())
    controller = TankImpedanceController(world)
    assert {
        controller.get_input_port(i).get_name(): controller.get_input_port(i).size()
        for i in range(controller.num_input_ports())
    } == INPUTS
    assert {
        controller.get_output_port(i).get_name(): controller.get_output_port(i).size()
        for i in range(controller.num_output_ports())
    } == OUTPUTS
    for i in range(controller.num_input_ports()):
        for o in range(controller.num_output_ports()):
            assert not controller.HasDirectFeedthrough(i, o)
    assert controller.time_step == 1e-3


class _Follow(LeafSystem):
    """A stand-in for the learning systems: desired = measured + offset (direct feedthrough)."""

    def __init__(self, offset):
        super().__init__()
        self._offset = np.asarray(offset, float)
        self._u = self.DeclareVectorInputPort("u", 3)
        self.DeclareVectorOutputPort("y", 3, self._calc)

    def _calc(self, context, output):
        output.SetFromVector(self._u.Eval(context) + self._offset)


def test_tool_position_feeds_back_without_algebraic_loop():
    builder = DiagramBuilder()
    world = add_arm_world(builder)
    controller = builder.AddSystem(TankImpedanceController(world))
    builder.Connect(world.state_output_port(), controller.GetInputPort("robot_state"))
    builder.Connect(controller.GetOutputPort("joint_torque"), world.actuation_input_port())
    follow = builder.AddSystem(_Follow([0.0, 0.0, 0.0]))
    builder.Connect(controller.GetOutputPort("tool_position"), follow.get_input_port())
    builder.Connect(follow.get_output_port(), controller.GetInputPort("desired_position"))
    for name in ("desired_velocity", "desired_acceleration", "variable_stiffness"):
        source = builder.AddSystem(ConstantVectorSource(np.zeros(3)))
        builder.Connect(source.get_output_port(), controller.GetInputPort(name))
    diagram = builder.Build()  # raises on an algebraic loop
    from pydrake.systems.analysis import Simulator

    simulator = Simulator(diagram)
    set_home_pose(world, world.plant.GetMyMutableContextFromRoot(simulator.get_mutable_context()))
    simulator.AdvanceTo(0.05)


def test_the_measured_twist_is_the_tool_frames_spatial_velocity():
    """tool_velocity and tool_angular_velocity after a tick are the tool_tip frame's velocity in
    world as the plant computes it (Frame.CalcSpatialVelocityInWorld), the fallback's included."""
    world = add_arm_world(DiagramBuilder())
    rng = np.random.default_rng(5)
    q = rng.uniform(-0.5, 0.5, 7) + np.radians([0.0, -38.0, 0.0, 91.0, 0.0, -51.0, 0.0])
    qdot = rng.uniform(-0.5, 0.5, 7)
    plant_context = world.plant.CreateDefaultContext()
    world.plant.SetPositions(plant_context, q)
    world.plant.SetVelocities(plant_context, qdot)
    want = world.tool_frame.CalcSpatialVelocityInWorld(plant_context)
    for stop in (0.0, 1.0):
        controller = TankImpedanceController(world)
        context = controller.CreateDefaultContext()
        controller.GetInputPort("robot_state").FixValue(context, np.concatenate((q, qdot)))
        for name in ("desired_position", "desired_velocity", "desired_acceleration"):
            controller.GetInputPort(name).FixValue(context, np.zeros(3))
        controller.GetInputPort("variable_stiffness").FixValue(context, np.zeros(3))
        controller.GetInputPort("safety_stop").FixValue(context, [stop])
        context.SetDiscreteState(controller.EvalUniquePeriodicDiscreteUpdate(context))
        v = controller.GetOutputPort("tool_velocity").Eval(context)
        w = controller.GetOutputPort("tool_angular_velocity").Eval(context)
        assert controller.GetOutputPort("fallback_active").Eval(context)[0] == stop
        np.testing.assert_allclose(v, want.translational(), rtol=1e-12, atol=1e-14)
        np.testing.assert_allclose(w, want.rotational(), rtol=1e-12, atol=1e-14)


def test_damping_keeps_every_mode_within_the_sampling_rule():
    """max eig(M⁻¹ (Jᵀ D_d J + N D_n Nᵀ))·dt ≤ 0.5 at HOME_Q (docs/design.md §4), and the
    translational damping ratio at k_max along Λ's eigen-directions (documented 0.53/0.53/0.34)."""
    world = add_arm_world(DiagramBuilder())
    params = ImpedanceParams()
    plant = world.plant
    context = plant.CreateDefaultContext()
    set_home_pose(world, context)
    M = plant.CalcMassMatrix(context)
    J = _jacobian(world, context)
    z = world.tool_frame.CalcPoseInWorld(context).rotation().matrix()[:, 2]
    D = np.zeros((6, 6))
    D[:3, :3] = params.d_r * (np.eye(3) - np.outer(z, z)) + params.d_roll * np.outer(z, z)
    D[3:, 3:] = params.d_p * np.eye(3)
    lam = np.linalg.inv(J @ np.linalg.solve(M, J.T))
    N = np.eye(7) - J.T @ (np.linalg.solve(M, J.T) @ lam).T
    Dq = J.T @ D @ J + params.d_null * N @ N.T
    rate = np.max(np.linalg.eigvals(np.linalg.solve(M, Dq)).real) * 1e-3
    assert rate <= 0.5
    zeta = params.d_p / (2 * np.sqrt(K_MAX * np.linalg.eigvalsh(lam[3:, 3:])))
    np.testing.assert_allclose(np.sort(zeta)[::-1], [0.53, 0.53, 0.34], atol=0.01)
    # A single rotational damping d_r on all axes would break the rule (the roll inertia).
    D[:3, :3] = params.d_r * np.eye(3)
    Dq = J.T @ D @ J + params.d_null * N @ N.T
    assert np.max(np.linalg.eigvals(np.linalg.solve(M, Dq)).real) * 1e-3 > 1.0


# ----------------------------------------------------------------------------------------------
# Statics: stiffness, gravity, orientation


@pytest.mark.parametrize("kappa", [1.0, 0.5])
@pytest.mark.parametrize("axis", [0, 1, 2])
def test_static_deflection_is_force_over_stiffness(axis, kappa):
    k = kappa * K_MAX
    force = np.zeros(3)
    force[axis] = F
    loop = build_loop(stiffness=np.full(3, k), force=force).run(1.5)
    _, tool = loop.log("tool")
    deflection = tool[:, -1] - loop.home_tip
    assert deflection[axis] == pytest.approx(F / k, rel=0.05)
    off_axis = np.delete(deflection, axis)
    assert np.all(np.abs(off_axis) < 0.05 * F / k)
    _, beta = loop.log("beta")
    assert beta.min() == 1.0  # a comfortable tank never scales the stiffness


def test_gravity_compensation_holds_the_free_arm():
    loop = build_loop(stiffness=(0.0, 0.0, 0.0)).run(2.0)
    _, tool = loop.log("tool")
    drift = np.linalg.norm(tool - loop.home_tip[:, None], axis=0)
    assert drift.max() < 1e-3
    _, fallback = loop.log("fallback")
    assert fallback.max() == 0.0


def test_free_arm_comes_to_rest_after_a_nudge_without_sagging():
    """Zero stiffness, all joints nudged at 0.05 rad/s: the damping brings the arm to rest and
    it stays there (the position at 1 s and 2 s agree), though it is away from home."""
    loop = build_loop(stiffness=(0.0, 0.0, 0.0))
    loop.world.plant.SetVelocities(loop.plant_context(), loop.world.arm, np.full(7, 0.05))
    d_min = ImpedanceParams().d_p_min
    tau = 8.89 / d_min  # slowest task-space mode: Λ ≤ 8.89 kg at home
    t_rest = 7.0 * tau  # e^-7: < 0.1 % of the initial speed left
    loop.run(t_rest + 1.0)
    t, tool = loop.log("tool")
    moved = np.linalg.norm(tool[:, -1] - loop.home_tip)
    assert moved > 1e-3
    assert np.linalg.norm(tool[:, -1] - tool[:, np.searchsorted(t, t_rest)]) < 1e-4
    _, X = loop.log("state")
    assert np.abs(X[7:, -1]).max() < 1e-3


def test_without_gravity_compensation_the_arm_would_sag():
    """The drift check above can fail: the same arm with the gravity term removed sags."""
    loop = build_loop(stiffness=(0.0, 0.0, 0.0))
    controller = loop.controller
    plant = loop.world.plant
    original = plant.CalcGravityGeneralizedForces

    class Weightless:
        def __getattr__(self, name):
            return getattr(plant, name)

        def CalcGravityGeneralizedForces(self, context):
            return 0.0 * original(context)

    controller._plant = Weightless()
    loop.run(0.3)
    _, tool = loop.log("tool")
    assert np.linalg.norm(tool[:, -1] - loop.home_tip) > 0.01


def _self_motion(q):
    """Unit vector spanning the null space of the tool Jacobian (6×7) at ``q``."""
    world = add_arm_world(DiagramBuilder())
    context = world.plant.CreateDefaultContext()
    set_home_pose(world, context, q)
    return np.linalg.svd(_jacobian(world, context))[2][-1], world, context


@pytest.mark.parametrize("k_null", [0.0, 20.0])
def test_posture_spring_moves_the_elbow_and_not_the_tool(k_null):
    """Start 0.15 rad along the self-motion of HOME_Q, the tool held where it is. The
    dynamically consistent posture spring N K_n (q_0 − q) brings the elbow back to HOME_Q's
    self-motion coordinate without moving the tool; with K_n = 0 the null-space damping alone
    leaves the elbow where it is."""
    n, world, context = _self_motion(HOME_Q)
    q1 = HOME_Q + 0.15 * n
    set_home_pose(world, context, q1)
    X1 = world.tool_frame.CalcPoseInWorld(context)
    loop = build_loop(
        stiffness=np.full(3, K_MAX),
        desired_position=X1.translation(),
        desired_orientation=X1.rotation(),
        params=ImpedanceParams(k_null=k_null),
        q0=q1,
    ).run(2.0)
    t, X = loop.log("state")
    c = n @ (X[:7] - HOME_Q[:, None])
    _, tool = loop.log("tool")
    moved = np.linalg.norm(tool - X1.translation()[:, None], axis=0)
    assert moved.max() < 0.5e-3
    if k_null > 0.0:
        assert abs(c[-1]) < 0.05 * 0.15
        assert abs(c[np.searchsorted(t, 1.0)] - c[-1]) < 1e-3  # settled, not still moving
    else:
        assert abs(c[-1]) > 0.9 * 0.15


@pytest.mark.parametrize("axis", [0, 1])
def test_orientation_held_under_lateral_force(axis):
    force = np.zeros(3)
    force[axis] = F
    loop = build_loop(stiffness=np.full(3, K_MAX), force=force).run(1.5)
    world = loop.world
    R0 = home_tool_pose(world).rotation()
    R = world.tool_frame.CalcPoseInWorld(loop.plant_context()).rotation()
    angle = R0.inverse().multiply(R).ToAngleAxis().angle()
    assert angle < math.radians(1.0)
    # Statics: the handle's moment about the tool tip, |r × F|, is held by k_rot ε_e with
    # |ε_e| = sin(θ/2).
    r = world.handle_point - world.tool_frame.GetFixedPoseInBodyFrame().translation()
    moment = np.linalg.norm(np.cross(R.matrix() @ r, force))
    expected = 2 * math.asin(moment / ImpedanceParams().k_rot)
    assert angle == pytest.approx(expected, rel=0.05)


# ----------------------------------------------------------------------------------------------
# Passivity of eqs (24)-(25) with the tank


def _operator_force(seed, amplitude=15.0, t_release=3.0):
    """Seeded random operator: four sinusoids per axis (0.3-2.5 Hz), |amplitude| N, released
    at t_release so that the arm springs back on the tank's energy."""
    rng = np.random.default_rng(seed)
    freq = rng.uniform(0.3, 2.5, (3, 4))
    amp = rng.normal(0.0, 1.0, (3, 4))
    amp *= amplitude / np.sqrt((amp**2).sum(axis=1, keepdims=True))
    phase = rng.uniform(0.0, 2 * np.pi, (3, 4))

    def force(t):
        if t >= t_release:
            return np.zeros(3)
        return min(1.0, t / 0.2) * (amp * np.sin(2 * np.pi * freq * t + phase)).sum(axis=1)

    return force


_SCHEDULE = [(0.0, 0.0), (0.5, K_MAX), (1.2, 500.0), (1.8, K_MAX), (2.5, 0.0), (3.2, K_MAX)]


def _stiffness_schedule(t):
    """Steps up and down while the operator holds the arm away from p_d."""
    k = 0.0
    for start, value in _SCHEDULE:
        if t >= start:
            k = value
    return np.full(3, k)


def _stiffness_ramps(t):
    """The same levels reached at the rate eq (4) allows at most near κ = 1 (≈ 1/s of k_max)."""
    k = 0.0
    for start, value in _SCHEDULE:
        if t >= start:
            k = (
                value
                if start == 0.0
                else k + np.clip(value - k, -K_MAX * (t - start), K_MAX * (t - start))
            )
    return np.full(3, k)


#: The paper's constant D_d (the default schedules the damping with the stiffness).
CONSTANT_DAMPING = ImpedanceParams(d_p_min=ImpedanceParams().d_p)

PASSIVITY_CASES = {
    # The paper's tank, half full: never near its bounds here (exact regime of eq 25).
    "paper-tank": dict(tank=TankParams(), seed=1),
    # Default (stiffness-scheduled) damping: the stiffness ramps as eq (4) would move it; a step
    # onto an arm that light damping let stray far is a discretisation stress the one-tick
    # allowance does not cover (0.07 J over it).
    "scheduled-damping": dict(tank=TankParams(), seed=1, damping="scheduled"),
    # A 1 J tank starting low: driven to both bounds (stiffness cut, full-tank dissipation).
    "small-tank": dict(
        tank=TankParams(capacity=1.0, initial_energy=0.3, band=0.1, floor=0.02), seed=2
    ),
    # Planar task: Z held by a fixed k_max spring outside the tank.
    "fixed-z": dict(
        tank=TankParams(capacity=1.0, initial_energy=0.3, band=0.1, floor=0.02),
        seed=3,
        fixed=(0.0, 0.0, K_MAX),
        variable_axes=(1.0, 1.0, 0.0),
    ),
}


@pytest.mark.parametrize("case", list(PASSIVITY_CASES))
def test_passivity_under_random_operator_and_stiffness_steps(case):
    """Eqs (24)-(25) on the simulated arm: V(t) − V(0) ≤ ∫F_hᵀṽ dt − ∫ṽᵀD_xṽ dt (− the other
    dissipations) + tolerance, at every sample, and p_t ∈ [0, p̄_t].

    What is exact in discrete time: p_t ∈ [0, p̄_t] and (β_r − β) v ≤ 0 at every tick
    (pa_drake.control.tank). What is not: the torque computed from the state at one tick acts,
    zero-order held, over the next period (the one-tick delay), so the springs act on a state
    ≈ dt old; like a negative damping K dt, this adds up to about dt ∫ ṽᵀ K_d ṽ dt of work that
    no sampled power accounts for. That is the tolerance. It vanishes linearly with dt (the
    worst residual measured 0.062 J at 1 ms, 0.031 J at 0.5 ms, 0.015 J at 0.25 ms in the
    paper-tank case; always ≈ 0.5 of this allowance), and it is small against what a
    non-passive controller does: without β_r the small-tank run gains 0.33 J and an empty tank
    1.0 J (see test_passivity_check_detects_an_ungated_spring).
    """
    cfg = PASSIVITY_CASES[case]
    tank = cfg["tank"]
    fixed = cfg.get("fixed", (0.0, 0.0, 0.0))
    axes = np.asarray(cfg.get("variable_axes", (1.0, 1.0, 1.0)))
    scheduled = cfg.get("damping") == "scheduled"
    levels = _stiffness_ramps if scheduled else _stiffness_schedule
    schedule = lambda t: axes * levels(t)  # noqa: E731
    params = ImpedanceParams() if scheduled else CONSTANT_DAMPING
    loop = build_loop(
        stiffness=schedule,
        force=_operator_force(cfg["seed"]),
        tank=tank,
        fixed_stiffness=fixed,
        params=params,
    ).run(4.0)
    _t, V, supply, dissipation, allowance, energy, V_task = _energy_balance(
        loop, schedule, fixed, gravity_lag=True
    )
    assert energy.min() >= 0.0 and energy.max() <= tank.capacity
    # Inequality (25), integrated, with every known dissipation on the right-hand side.
    residual = V - V[0] - supply + dissipation
    assert np.all(residual <= allowance + 1e-6), (residual.max(), allowance[residual.argmax()])
    # The brief form V(t) − V(0) ≤ ∫F_hᵀṽ dt (+ tolerance) follows, also for eq (24) taken
    # literally (½ṽᵀΛṽ: without the null-space kinetic energy, which starts at 0).
    assert np.all(V - V[0] <= supply + allowance + 1e-6)
    assert np.all(V_task - V_task[0] <= supply + allowance + 1e-6)
    # The run exercised the tank: real energy went in and out.
    assert supply.max() > 2.0
    if case == "small-tank":
        _, beta = loop.log("beta")
        assert beta.min() < 1.0 and energy.max() > 0.9 * tank.capacity


def test_passivity_check_detects_an_ungated_spring(monkeypatch):
    """The same energy balance fails for a controller that ignores the tank (β_r ≡ 1).

    The law's tank booking is replaced by one that always gives β_r = 1; that takes the law as
    plain Python (``NUMBA_DISABLE_JIT=1``, where a kernel calls what its module names at the
    time), so the test runs itself in a process with the JIT off."""
    import os
    import subprocess
    import sys

    if os.environ.get("NUMBA_DISABLE_JIT") != "1":
        here = Path(__file__).resolve()
        result = subprocess.run(
            [
                sys.executable,
                "-m",
                "pytest",
                "-q",
                "-p",
                "no:cacheprovider",
                f"{here}::test_passivity_check_detects_an_ungated_spring",
            ],
            capture_output=True,
            text=True,
            env={**os.environ, "NUMBA_DISABLE_JIT": "1"},
            cwd=here.parents[1],
        )
        assert result.returncode == 0, result.stdout[-3000:] + result.stderr[-3000:]
        return
    from pa_drake.control import law

    original = law.tank_step_work

    def ungated(*args):
        energy, _ = original(*args)
        return energy, 1.0

    monkeypatch.setattr(law, "tank_step_work", ungated)
    tank = TankParams(capacity=1.0, initial_energy=0.3, band=0.1, floor=0.02)
    loop = build_loop(
        stiffness=_stiffness_schedule, force=_operator_force(1), tank=tank, params=CONSTANT_DAMPING
    )
    loop.run(4.0)
    _t, V, supply, dissipation, allowance, _, _ = _energy_balance(loop, _stiffness_schedule)
    residual = V - V[0] - supply + dissipation
    assert np.max(residual - allowance) > 0.1


def test_empty_tank_cuts_rising_stiffness():
    """A target 2 cm away while K_v ramps 0 → k_max. Empty tank: β_r < 1, p_t never negative,
    and the spring cannot pull the arm to the target. A low tank (0.3 J, inside the floor band):
    β_r < 1 while it pays. Half-full: β_r = 1 and the arm reaches the target."""

    def ramp(t):
        return np.full(3, K_MAX * min(1.0, t / 0.5))

    target_offset = np.array([0.02, 0.0, 0.0])
    results = {}
    for label, e0 in (("empty", 0.0), ("low", 0.3), ("half", 5.0)):
        loop = build_loop(
            stiffness=ramp,
            tank=TankParams(initial_energy=e0),
            desired_position=HOME_TIP + target_offset,
        )
        home = loop.home_tip
        loop.run(1.5)
        _, tool = loop.log("tool")
        _, energy = loop.log("energy")
        _, beta = loop.log("beta")
        assert energy.min() >= 0.0
        results[label] = (
            np.linalg.norm(tool[:, -1] - (home + target_offset)),
            beta.min(),
            energy[0, -1],
        )
    distance, beta_min, _ = results["empty"]
    assert beta_min < 1.0 and distance > 0.019  # stays put: nothing to pay the spring with
    distance, beta_min, final = results["low"]
    assert beta_min < 1.0 and final < 0.3  # softened, and the tank paid for the motion
    distance, beta_min, _ = results["half"]
    assert beta_min == 1.0 and distance < 1e-3


# ----------------------------------------------------------------------------------------------
# Safety: non-finite inputs and saturation


def _standalone(**kwargs):
    world = add_arm_world(DiagramBuilder())
    controller = TankImpedanceController(world, **kwargs)
    context = controller.CreateDefaultContext()
    values = {
        "robot_state": np.concatenate((HOME_Q, 0.1 * np.ones(7))),
        "desired_position": home_tool_pose(world).translation() + np.array([0.01, 0.0, 0.0]),
        "desired_velocity": np.zeros(3),
        "desired_acceleration": np.zeros(3),
        "variable_stiffness": np.full(3, K_MAX),
    }
    for name, value in values.items():
        controller.GetInputPort(name).FixValue(context, value)
    return world, controller, context, values


def _tick(controller, context):
    """One periodic update: the new discrete state, applied to the context."""
    update = controller.EvalUniquePeriodicDiscreteUpdate(context)
    context.SetDiscreteState(update)
    out = {
        controller.get_output_port(i).get_name(): controller.get_output_port(i).Eval(context).copy()
        for i in range(controller.num_output_ports())
    }
    return out


def _fallback_torque(world, controller, x):
    plant = world.plant
    context = plant.CreateDefaultContext()
    plant.SetPositionsAndVelocities(context, x)
    tau = -plant.CalcGravityGeneralizedForces(context) - controller.fallback_damping * x[7:]
    return np.clip(tau, -world.torque_limits, world.torque_limits)


@pytest.mark.parametrize("negated", [False, True])
@pytest.mark.parametrize("angle_deg", [5.0, 90.0, 150.0, 179.0])
def test_orientation_error_torque_is_k_rot_sin_half_angle_about_the_axis(angle_deg, negated):
    """With the arm at rest at HOME_Q and Q_d = Rot(u, θ) ⊗ Q_home, Q ⊗ Q_d⁻¹ = Rot(u, −θ): the
    controller applies the tool torque k_rot sin(θ/2) u (eq 20), up to errors near 180° (where
    the sign convention of ε_e, scalar part ≥ 0, matters); Q_d given as −Q_d (the same rotation)
    changes nothing."""
    from pydrake.common.eigen_geometry import AngleAxis
    from pydrake.math import RotationMatrix

    world = add_arm_world(DiagramBuilder())
    plant = world.plant
    context = plant.CreateDefaultContext()
    set_home_pose(world, context)
    R_home = home_tool_pose(world).rotation()
    u = np.array([0.3, -0.5, 0.8]) / np.linalg.norm([0.3, -0.5, 0.8])
    theta = math.radians(angle_deg)
    R_d = RotationMatrix(AngleAxis(theta, u)).multiply(R_home)
    k_rot = 10.0  # small enough that no joint saturates
    torques = {}
    turned = -R_d.ToQuaternion().wxyz() if negated else R_d
    for name, orientation in (("rest", R_home), ("turned", turned)):
        controller = TankImpedanceController(
            world, ImpedanceParams(k_rot=k_rot), desired_orientation=orientation
        )
        ctx = controller.CreateDefaultContext()
        for port, value in {
            "robot_state": np.concatenate((HOME_Q, np.zeros(7))),
            "desired_position": home_tool_pose(world).translation(),
            "desired_velocity": np.zeros(3),
            "desired_acceleration": np.zeros(3),
            "variable_stiffness": np.full(3, K_MAX),
        }.items():
            controller.GetInputPort(port).FixValue(ctx, value)
        torques[name] = _tick(controller, ctx)["joint_torque"]
    J = _jacobian(world, context)
    expected = J.T @ np.concatenate((k_rot * math.sin(theta / 2) * u, np.zeros(3)))
    np.testing.assert_allclose(torques["turned"] - torques["rest"], expected, atol=1e-9)


@pytest.mark.parametrize(
    "port,index",
    [
        ("desired_position", 0),
        ("desired_velocity", 1),
        ("desired_acceleration", 2),
        ("variable_stiffness", 2),
        ("force_feedforward", 0),
    ],
)
@pytest.mark.parametrize("bad", [math.nan, math.inf])
def test_non_finite_input_gives_the_safe_fallback(port, index, bad):
    world, controller, context, values = _standalone()
    normal = _tick(controller, context)
    assert normal["fallback_active"][0] == 0.0 and np.all(np.isfinite(normal["joint_torque"]))
    value = values.get(port, np.zeros(3)).copy()
    value[index] = bad
    controller.GetInputPort(port).FixValue(context, value)
    energy = normal["tank_energy"][0]
    out = _tick(controller, context)
    assert out["fallback_active"][0] == 1.0
    np.testing.assert_allclose(
        out["joint_torque"], _fallback_torque(world, controller, values["robot_state"]), atol=1e-9
    )
    assert out["tank_energy"][0] == energy  # frozen


def test_a_law_that_overflows_on_finite_inputs_gives_the_safe_fallback(monkeypatch):
    # Finite inputs whose law returns a non-finite torque (an overflow inside the kernel): the
    # torque that leaves the controller is the fallback's, never the non-finite one.
    from pa_drake.control import impedance

    world, controller, context, values = _standalone()
    normal = _tick(controller, context)
    law = impedance.impedance_law

    def overflowing(*args):
        result = law(*args)
        args[21][3] = math.inf  # the torque buffer the kernel writes
        return result

    monkeypatch.setattr(impedance, "impedance_law", overflowing)
    out = _tick(controller, context)
    assert out["fallback_active"][0] == 1.0 and normal["fallback_active"][0] == 0.0
    np.testing.assert_allclose(
        out["joint_torque"], _fallback_torque(world, controller, values["robot_state"]), atol=1e-9
    )


def test_non_finite_state_holds_last_gravity_torque():
    world, controller, context, values = _standalone()
    _tick(controller, context)
    x = values["robot_state"].copy()
    x[3] = math.nan
    controller.GetInputPort("robot_state").FixValue(context, x)
    out = _tick(controller, context)
    assert out["fallback_active"][0] == 1.0
    hold = _fallback_torque(world, controller, np.concatenate((HOME_Q, np.zeros(7))))
    np.testing.assert_allclose(out["joint_torque"], hold, atol=1e-9)


@pytest.mark.parametrize("mode", ["latch", "resume"])
def test_fallback_latches_or_resumes(mode):
    _world, controller, context, values = _standalone(params=ImpedanceParams(fallback_mode=mode))
    normal = _tick(controller, context)["joint_torque"]
    controller.GetInputPort("desired_position").FixValue(context, np.full(3, math.nan))
    assert _tick(controller, context)["fallback_active"][0] == 1.0
    controller.GetInputPort("desired_position").FixValue(context, values["desired_position"])
    out = _tick(controller, context)
    if mode == "latch":
        assert out["fallback_active"][0] == 1.0
    else:
        assert out["fallback_active"][0] == 0.0
        np.testing.assert_allclose(out["joint_torque"], normal, rtol=1e-6, atol=1e-6)


def test_nan_desired_position_in_closed_loop_never_reaches_the_arm():
    """A NaN p_d from t = 0.3 s: the applied torques stay finite, equal gravity compensation plus
    joint damping, and the arm stays where it was."""
    home = HOME_TIP

    def desired(t):
        return np.full(3, math.nan) if t >= 0.3 else home

    loop = build_loop(stiffness=np.full(3, K_MAX), desired_position=desired)
    loop.run(1.3)
    t, torque = loop.log("torque")
    _, X = loop.log("state")
    _, fallback = loop.log("fallback")
    _, tool = loop.log("tool")
    assert np.all(np.isfinite(torque))
    assert fallback[0, t < 0.3].max() == 0.0 and fallback[0, t > 0.302].min() == 1.0
    # The torque logged at t_k was computed from the state logged at t_{k-1}.
    for k in np.flatnonzero(t > 0.31)[::50]:
        np.testing.assert_allclose(
            torque[:, k], _fallback_torque(loop.world, loop.controller, X[:, k - 1]), atol=1e-8
        )
    assert np.linalg.norm(tool[:, -1] - home) < 1e-3


def test_torques_are_saturated_to_the_joint_limits():
    world, controller, context, _values = _standalone(params=ImpedanceParams(max_stiffness=5000.0))
    controller.GetInputPort("desired_position").FixValue(context, np.array([2.0, 2.0, -2.0]))
    controller.GetInputPort("variable_stiffness").FixValue(context, np.full(3, 1e6))
    tau = _tick(controller, context)["joint_torque"]
    assert np.all(np.abs(tau) <= world.torque_limits + 1e-12)
    assert np.any(np.isclose(np.abs(tau), world.torque_limits))


# ----------------------------------------------------------------------------------------------
# Tracking and the dropped Coriolis feed-forward


def _track_circle(radius=0.05, omega=2.4, duration=3.0, **controller_kwargs):
    """The paper's 5 cm circle at 2.4 rad/s (§3.1) at κ = 1: (loop, p_d, v_d)."""
    centre = HOME_TIP - [radius, 0.0, 0.0]

    def p_d(t):
        return centre + radius * np.array([np.cos(omega * t), np.sin(omega * t), 0.0])

    def v_d(t):
        return radius * omega * np.array([-np.sin(omega * t), np.cos(omega * t), 0.0])

    def a_d(t):
        return -radius * omega**2 * np.array([np.cos(omega * t), np.sin(omega * t), 0.0])

    loop = build_loop(
        stiffness=np.full(3, K_MAX),
        desired_position=p_d,
        desired_velocity=v_d,
        desired_acceleration=a_d,
        **controller_kwargs,
    )
    return loop.run(duration), p_d, v_d


def test_dynamics_refresh_period_leaves_the_tracked_path_unchanged():
    """M, Λ and N refreshed every ``dynamics_update_ticks`` (default) or at every tick: the tool
    paths along the circle agree within 10 µm, 4 % of the 0.26 mm tracking error. Refreshing
    them only at the start moves the path by more than that (the check can fail)."""
    every_tick, _, _ = _track_circle(params=ImpedanceParams(dynamics_update_ticks=1))
    _, reference = every_tick.log("tool")
    default, _, _ = _track_circle()
    assert default.controller.params.dynamics_update_ticks > 1
    _, tool = default.log("tool")
    assert np.abs(tool - reference).max() < 1e-5

    stale, _, _ = _track_circle(params=ImpedanceParams(dynamics_update_ticks=1), duration=0.0)
    stale.controller._decimation = 10**9  # after the first tick, never again
    _, tool = stale.run(3.0).log("tool")
    assert np.abs(tool - reference).max() > 1e-5


def test_circle_tracking_and_negligible_coriolis_feedforward():
    """A 5 cm circle at 2.4 rad/s (paper §3.1) at κ = 1: the arm tracks within 0.5 mm, and the
    feed-forward μ_x ẋ_d the controller leaves out (docs/design.md §4) stays below 0.3 N.

    μ_x ẋ_d = Λ (J M⁻¹ C(q, q̇) − J̇) J# ẋ_d is evaluated along the logged run: C(q, q̇)u by
    polarisation of Drake's C(q, w)w (Christoffel form, symmetric in its two velocities) and
    J̇u by a central difference of J along q̇.
    """
    loop, p_d, v_d = _track_circle()
    t, tool = loop.log("tool")
    # tool_position at t_k was measured at t_{k-1}.
    error = np.linalg.norm(tool - np.array([p_d(s - 1e-3) for s in t]).T, axis=0)
    assert error[t > 0.5].max() < 5e-4

    world = loop.world
    plant = world.plant
    context = plant.CreateDefaultContext()
    _, X = loop.log("state")

    def jacobian_at(q):
        plant.SetPositions(context, q)
        return _jacobian(world, context)

    def bias(q, w):
        plant.SetPositionsAndVelocities(context, np.concatenate((q, w)))
        return plant.CalcBiasTerm(context)

    worst = 0.0
    for k in np.flatnonzero(t > 0.5)[::25]:
        q, v = X[:7, k], X[7:, k]
        plant.SetPositionsAndVelocities(context, X[:, k])
        M = plant.CalcMassMatrix(context)
        J = _jacobian(world, context)
        X7 = np.linalg.solve(M, J.T)
        lam = np.linalg.inv(J @ X7)
        u = X7 @ lam @ np.concatenate((np.zeros(3), v_d(t[k])))
        Cu = 0.25 * (bias(q, v + u) - bias(q, v - u))
        h = 1e-6
        Jdot_u = (jacobian_at(q + h * v) - jacobian_at(q - h * v)) @ u / (2 * h)
        mu = lam @ (J @ np.linalg.solve(M, Cu) - Jdot_u)
        worst = max(worst, np.linalg.norm(mu[3:]))
    assert 0.0 < worst < 0.3
