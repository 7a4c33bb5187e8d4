"""The normal-force law of eqs (26)–(27): its numerical core, the Drake system and a short loop."""

import math

import numpy as np
import pytest
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import ConstantVectorSource, LogVectorOutput

from pa_drake.control.force import (
    NormalForceController,
    fade,
    pi_force_step,
    set_point_at,
    travel_guard,
)
from pa_drake.params import ForceControlParams, ParameterError

F_SP, K_P, K_I, DT = 10.0, 1.0, 1.0, 1e-3
LIMIT, LEAK, F_MAX = 10.0, 2.0, 30.0


def step(integral, f_n, in_contact=True, **kw):
    args = dict(
        set_point=F_SP,
        dt=DT,
        k_p=K_P,
        k_i=K_I,
        in_contact=in_contact,
        integral_limit=LIMIT,
        leak_rate=LEAK,
        max_force=F_MAX,
    )
    args.update(kw)
    return pi_force_step(integral, f_n, **args)


# ------------------------------------------------------------------------------------------
# Core


@pytest.mark.parametrize("f_n", [4.0, 10.0, 13.0])
def test_eq27_with_a_constant_force_deficit_is_exactly_linear_in_time(f_n):
    """F_k = f_sp + k_P e + k_I e k dt, e = f_sp − f_n (backward-Euler integral)."""
    e = F_SP - f_n
    integral = 0.0
    for k in range(1, 1501):  # |e| k dt stays below the 10 N·s bound
        force, integral = step(integral, f_n)
        assert integral == pytest.approx(e * k * DT, abs=1e-12)
        assert force == pytest.approx(F_SP + K_P * e + K_I * e * k * DT, abs=1e-12)


def test_at_the_set_point_the_law_is_the_feed_forward_and_the_integral_stays():
    force, integral = step(0.0, F_SP)
    assert (force, integral) == (F_SP, 0.0)
    force, integral = step(0.7, F_SP)
    assert integral == 0.7 and force == pytest.approx(F_SP + K_I * 0.7)


def test_sign_a_force_deficit_presses_harder_an_excess_presses_less():
    assert step(0.0, 6.0)[0] > F_SP  # pressing too lightly: press harder
    assert step(0.0, 14.0)[0] < F_SP  # too hard: back off
    assert step(0.0, 25.0)[0] < 0.0  # far too hard (a surface coming up): retract


def test_anti_windup_bounds_the_integral():
    integral = 0.0
    for _ in range(40000):  # 40 s of a 10 N deficit
        force, integral = step(integral, 0.0, max_force=1e9)
    assert integral == LIMIT
    assert force == pytest.approx(F_SP + K_P * F_SP + K_I * LIMIT)
    for _ in range(40000):  # and of a 15 N excess
        force, integral = step(integral, 25.0, max_force=1e9)
    assert integral == -LIMIT


def test_a_saturated_output_stops_the_integral_in_the_saturated_direction():
    integral = 0.0
    for _ in range(3000):
        force, integral = step(integral, 2.0, max_force=20.0)
    # f_sp + k_P·8 = 18 N; the integral may only bring the output up to the 20 N bound.
    assert force == 20.0
    assert integral == pytest.approx(2.0, abs=0.01)
    # Coming out of the saturation integrates again at once.
    force2, integral2 = step(integral, 12.0, max_force=20.0)
    assert integral2 < integral and force2 < 20.0


def test_out_of_contact_the_integral_leaks_to_zero_and_never_grows():
    integral = 5.0
    history = []
    for _ in range(3000):
        force, integral = step(integral, 0.0, in_contact=False)
        history.append(integral)
    h = np.array(history)
    assert np.all(np.diff(h) < 0) and np.all(h > 0)
    assert h[-1] == pytest.approx(5.0 * math.exp(-LEAK * 3.0), rel=0.01)  # e^{−rate t}
    # The push without contact: f_sp (1 + k_P) plus what is left of the integral.
    assert force == pytest.approx(F_SP * (1 + K_P) + K_I * h[-1])


def test_travel_guard_fades_the_push_and_pulls_back_beyond_the_limit():
    limit, width, k = 0.03, 0.01, 1000.0
    assert travel_guard(20.0, 0.0, limit, width, k) == 20.0
    assert travel_guard(20.0, 0.02, limit, width, k) == 20.0
    assert travel_guard(20.0, 0.025, limit, width, k) == pytest.approx(10.0)
    assert travel_guard(20.0, 0.03, limit, width, k) == 0.0
    assert travel_guard(20.0, 0.035, limit, width, k) == pytest.approx(-5.0)
    assert travel_guard(-4.0, 0.025, limit, width, k) == -4.0  # retracting: never faded
    xs = np.linspace(-0.01, 0.05, 601)
    ys = [travel_guard(20.0, x, limit, width, k) for x in xs]
    assert np.all(np.diff(ys) <= 1e-12)  # monotone in the travel
    assert fade(0.5, 0.0, 1.0) == pytest.approx(0.5)


def test_set_point_ramp():
    assert set_point_at(0.0, F_SP, 2.0) == 0.0
    assert set_point_at(1.0, F_SP, 2.0) == pytest.approx(5.0)
    assert set_point_at(2.0, F_SP, 2.0) == F_SP
    assert set_point_at(7.0, F_SP, 2.0) == F_SP
    assert set_point_at(0.0, F_SP, 0.0) == F_SP
    ts = np.linspace(0, 2, 201)
    assert np.all(np.diff([set_point_at(t, F_SP, 2.0) for t in ts]) >= 0)


def test_the_sign_of_eq27_decides_stability_on_a_compliant_contact():
    """A point mass (the arm's normal inertia Λ ≈ 9 kg, damping d = 100 N·s/m, zero stiffness)
    on the sponge (k_c = 2.1 kN/m, c = 107 N·s/m): the law with the deficit f_sp − f_n settles
    at f_sp; the printed sign (f_n − f_sp) runs away."""

    def simulate(sign, t_end=20.0):
        lam, d, kc, c = 9.0, 100.0, 2133.0, 107.0
        x, v, integral = 0.0, 0.0, 0.0  # x: penetration into the surface [m]
        fs = []
        for _ in range(int(t_end / DT)):
            f_n = max(0.0, kc * x + c * v) if x > 0 else 0.0
            e = sign * (F_SP - f_n)
            integral = max(-1e3, min(1e3, integral + DT * e))
            push = F_SP + K_P * e + K_I * integral
            a = (push - f_n - d * v) / lam
            v += DT * a
            x += DT * v
            fs.append(f_n)
        return np.array(fs)

    good = simulate(+1.0)
    assert np.abs(good[-2000:] - F_SP).max() < 0.01
    bad = simulate(-1.0)
    assert np.abs(bad[-2000:] - F_SP).max() > 5.0


def test_force_control_params_validate_their_relations():
    ForceControlParams().validate()
    with pytest.raises(ParameterError, match=r"travel_fade = 0\.05 .* travel_limit"):
        ForceControlParams(travel_fade=0.05).validate()
    with pytest.raises(ParameterError, match=r"contact_threshold = 12\.0 .* set_point"):
        ForceControlParams(contact_threshold=12.0).validate()
    with pytest.raises(ParameterError, match=r"max_force = -1\.0 is out of range"):
        ForceControlParams(max_force=-1.0).validate()


# ------------------------------------------------------------------------------------------
# Drake system


def _run_system(
    force,
    position,
    velocity=(0.0, 0.0, 0.0),
    t_end=1.0,
    normal=(0, 0, 1),
    normal_input=None,
    **kw,
):
    builder = DiagramBuilder()
    ctl = builder.AddSystem(NormalForceController(normal, time_step=DT, **kw))
    inputs = [("external_force", force), ("tool_position", position), ("tool_velocity", velocity)]
    if normal_input is not None:
        inputs.append(("normal", normal_input))
    for name, value in inputs:
        src = builder.AddSystem(ConstantVectorSource(np.asarray(value, dtype=float)))
        builder.Connect(src.get_output_port(), ctl.GetInputPort(name))
    logs = {
        name: LogVectorOutput(ctl.GetOutputPort(name), builder, DT)
        for name in (
            "force_feedforward",
            "normal_force",
            "set_point",
            "integral",
            "contact",
            "travel",
        )
    }
    diagram = builder.Build()
    sim = Simulator(diagram)
    sim.AdvanceTo(t_end)
    ctx = sim.get_context()
    out = {k: v.FindLog(ctx).data().T for k, v in logs.items()}
    out["time"] = logs["integral"].FindLog(ctx).sample_times()
    out["system"] = ctl
    out["context"] = ctl.GetMyContextFromRoot(ctx)
    return out


def test_ports_are_named_as_documented():
    ctl = NormalForceController()
    assert [ctl.get_input_port(i).get_name() for i in range(ctl.num_input_ports())] == [
        "external_force",
        "tool_position",
        "tool_velocity",
        "normal",
    ]
    assert [ctl.get_output_port(i).get_name() for i in range(ctl.num_output_ports())] == [
        "force_feedforward",
        "normal_force",
        "set_point",
        "integral",
        "contact",
        "travel",
    ]
    assert ctl.get_input_port(0).size() == 3 and ctl.get_output_port(0).size() == 3


def test_system_matches_the_core_and_keeps_the_integral_in_its_context():
    """Pressing with 7 N (a 3 N deficit) on a horizontal table, past the set-point ramp."""
    params = ForceControlParams(ramp_time=0.0)
    out = _run_system((0.0, 0.0, 7.0), (0.5, 0.0, 0.18), params=params, t_end=2.0)
    t = out["time"]
    # A sample logged at t = k·dt sees the k updates at 0, dt, ..., (k − 1)·dt.
    k = np.round(t / DT)
    np.testing.assert_allclose(out["integral"][:, 0], 3.0 * k * DT, atol=1e-9)
    assert out["force_feedforward"][0, 2] == 0.0  # before the first update
    np.testing.assert_allclose(
        out["force_feedforward"][1:, 2], 10.0 + 3.0 + 3.0 * k[1:] * DT, atol=1e-9
    )
    np.testing.assert_allclose(out["force_feedforward"][:, :2], 0.0)
    assert np.all(out["contact"][1:] == 1.0) and np.all(out["travel"] == 0.0)
    assert np.all(out["normal_force"][1:] == 7.0)
    ctx = out["context"]
    assert ctx.get_discrete_state(0).GetAtIndex(0) == pytest.approx(out["integral"][-1, 0])
    out["system"].set_integral(ctx, 99.0)
    assert ctx.get_discrete_state(0).GetAtIndex(0) == params.integral_limit


def test_feed_forward_points_along_the_normal_so_the_tool_presses_into_the_surface():
    """The impedance controller applies −F_f: F_f along +n presses into the surface, for any
    orientation of the surface."""
    n = np.array([0.0, -0.6, 0.8])
    out = _run_system(
        4.0 * n, (0.5, 0.0, 0.18), normal=n, t_end=0.5, params=ForceControlParams(ramp_time=0.0)
    )
    ff = out["force_feedforward"][-1]
    assert np.dot(ff, n) > 10.0
    np.testing.assert_allclose(np.cross(ff, n), 0.0, atol=1e-9)
    assert out["normal_force"][-1, 0] == pytest.approx(4.0)


def test_lost_contact_from_the_first_tick_ramps_the_push_and_holds_no_integral():
    out = _run_system((0.0, 0.0, 0.0), (0.5, 0.0, 0.2), t_end=3.0)
    assert np.all(out["integral"] == 0.0) and np.all(out["contact"] == 0.0)
    sp = out["set_point"][:, 0]
    np.testing.assert_allclose(out["force_feedforward"][:, 2], 2.0 * sp, atol=1e-12)
    assert sp[0] == 0.0 and sp[-1] == 10.0


def test_normal_damping_opposes_the_normal_velocity():
    out = _run_system(
        (0.0, 0.0, 10.0),
        (0.5, 0.0, 0.18),
        velocity=(0.3, 0.0, -0.1),
        normal_damping=80.0,
        params=ForceControlParams(ramp_time=0.0),
        t_end=0.1,
    )
    # Moving into the surface at 0.1 m/s: 8 N less push (the tool's −F_f is 8 N up).
    assert out["force_feedforward"][-1, 2] == pytest.approx(10.0 - 8.0)


def test_non_finite_inputs_give_no_push():
    out = _run_system((0.0, 0.0, math.nan), (0.5, 0.0, 0.18), t_end=0.1)
    assert np.all(out["force_feedforward"] == 0.0) and np.all(out["contact"] == 0.0)
    out = _run_system((0.0, 0.0, 10.0), (0.5, math.inf, 0.18), t_end=0.1)
    assert np.all(out["force_feedforward"] == 0.0)


@pytest.mark.parametrize(
    "kwargs",
    [
        dict(time_step=0.0),
        dict(normal=(0, 0, 0)),
        dict(normal_damping=-1.0),
        dict(time_step=math.nan),
    ],
)
def test_constructor_rejects_bad_arguments(kwargs):
    with pytest.raises(ValueError):
        NormalForceController(**kwargs)


# ------------------------------------------------------------------------------------------
# Closed loop: the arm, its impedance controller, the torque-based estimate and the force law


def test_the_force_law_alone_brings_the_sponge_onto_the_table_and_presses_with_f_sp():
    from pa_drake.control import TankImpedanceController
    from pa_drake.control.force import SurfaceContactForce
    from pa_drake.robot import add_arm_world, home_tool_pose, set_home_pose
    from pa_drake.robot.force_estimate import ExternalForceEstimator

    builder = DiagramBuilder()
    world = add_arm_world(builder, table_height=0.19)
    ctrl = builder.AddSystem(TankImpedanceController(world, fixed_stiffness=(0.0, 0.0, 0.0)))
    builder.Connect(world.state_output_port(), ctrl.GetInputPort("robot_state"))
    builder.Connect(ctrl.GetOutputPort("joint_torque"), world.actuation_input_port())
    tip = home_tool_pose(world).translation()
    for name, value in [
        ("desired_position", tip),
        ("desired_velocity", np.zeros(3)),
        ("desired_acceleration", np.zeros(3)),
        ("variable_stiffness", [2500.0, 2500.0, 0.0]),
    ]:
        src = builder.AddSystem(ConstantVectorSource(np.asarray(value, float)))
        builder.Connect(src.get_output_port(), ctrl.GetInputPort(name))
    est = builder.AddSystem(ExternalForceEstimator(world.plant, world.arm, world.tool_frame))
    builder.Connect(world.state_output_port(), est.GetInputPort("robot_state"))
    builder.Connect(ctrl.GetOutputPort("joint_torque"), est.GetInputPort("joint_torque"))
    law = builder.AddSystem(NormalForceController(world.table_normal, normal_damping=80.0))
    builder.Connect(est.GetOutputPort("external_force"), law.GetInputPort("external_force"))
    builder.Connect(ctrl.GetOutputPort("tool_position"), law.GetInputPort("tool_position"))
    builder.Connect(ctrl.GetOutputPort("tool_velocity"), law.GetInputPort("tool_velocity"))
    builder.Connect(law.GetOutputPort("force_feedforward"), ctrl.GetInputPort("force_feedforward"))
    truth = builder.AddSystem(
        SurfaceContactForce(
            world.plant.GetCollisionGeometriesForBody(world.handle_body), world.table_geometry
        )
    )
    builder.Connect(
        world.plant.get_contact_results_output_port(), truth.GetInputPort("contact_results")
    )
    log_true = LogVectorOutput(truth.GetOutputPort("force"), builder, 0.01)
    log_fn = LogVectorOutput(law.GetOutputPort("normal_force"), builder, 0.01)
    log_int = LogVectorOutput(law.GetOutputPort("integral"), builder, 0.01)
    log_tip = LogVectorOutput(ctrl.GetOutputPort("tool_position"), builder, 0.01)
    diagram = builder.Build()
    sim = Simulator(diagram)
    set_home_pose(world, world.plant.GetMyMutableContextFromRoot(sim.get_mutable_context()))
    sim.AdvanceTo(4.0)
    ctx = sim.get_context()
    t = log_true.FindLog(ctx).sample_times()
    true = log_true.FindLog(ctx).data().T
    fn = log_fn.FindLog(ctx).data()[0]
    z = log_tip.FindLog(ctx).data()[2]
    late = t > 3.0
    # The table (the plant's contact results) carries f_sp; the robot's estimate agrees.
    assert np.abs(true[late, 2] - 10.0).max() < 0.2
    assert np.abs(fn[late] - 10.0).max() < 0.2
    assert np.abs(true[late, :2]).max() < 0.5  # at rest: no friction to speak of
    assert abs(log_int.FindLog(ctx).data()[0, -1]) < 0.5
    assert 0.003 < 0.19 - z[-1] < 0.008  # the sponge compresses a few mm
    assert z.min() > 0.19 - 0.01  # no overshoot through the sponge
    contact = t[np.flatnonzero(true[:, 2] > 2.0)[0]]
    assert 0.2 < contact < 1.5  # the approach takes a fraction of a second


def test_the_normal_input_replaces_the_constructors_normal():
    """A tilted normal on the input: f_n = n · F_h and F_f along n, whatever the constructor's
    (a non-unit input is normalised). At the set-point with a zero integral, F = f_sp."""
    c, s = np.cos(np.radians(20.0)), np.sin(np.radians(20.0))
    n = np.array([0.0, -s, c])
    f_sp = ForceControlParams().set_point
    out = _run_system(
        f_sp * n + np.array([3.0, 0.0, 0.0]),  # and a push along x, in the plane
        (0.55, 0.0, 0.18),
        t_end=0.5,
        normal=(0.0, 0.0, 1.0),
        normal_input=2.0 * n,
        params=ForceControlParams(ramp_time=0.0),
    )
    assert out["normal_force"][-1, 0] == pytest.approx(f_sp, rel=1e-12)
    np.testing.assert_allclose(out["force_feedforward"][-1], f_sp * n, rtol=1e-9, atol=1e-9)
