"""Safety monitor (pa_drake.safety): the arm's limits latch the controller's safe fallback.

Unit cases feed the monitor constant inputs; the closed-loop case runs a gain that the sampled
loop (S1) of pa_drake.feasibility calls unstable, bypassing that check, and checks that the arm
is stopped in the fallback and the breach is recorded.
"""

import math

import numpy as np
import pytest
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import ConstantVectorSource

from pa_drake.robot.plant import TORQUE_LIMITS, VELOCITY_LIMITS
from pa_drake.run import simulate
from pa_drake.safety import SafetyLimits, SafetyMonitor, describe_event, safety_metrics
from pa_drake.scenario import load_scenario_text

DT = 1e-3


def _monitor(
    q=None, v=None, tau=None, p=(0.5, 0.0, 0.3), pdot=(0.0, 0.0, 0.0), t=0.05, limits=None
):
    builder = DiagramBuilder()
    mon = builder.AddSystem(SafetyMonitor(limits or SafetyLimits(), time_step=DT))
    x = np.concatenate([np.zeros(7) if q is None else q, np.zeros(7) if v is None else v])
    for name, value in (
        ("robot_state", x),
        ("joint_torque", np.zeros(7) if tau is None else tau),
        ("tool_position", p),
        ("tool_velocity", pdot),
    ):
        src = builder.AddSystem(ConstantVectorSource(np.asarray(value, dtype=float)))
        builder.Connect(src.get_output_port(), mon.GetInputPort(name))
    diagram = builder.Build()
    sim = Simulator(diagram)
    sim.AdvanceTo(t)
    ctx = mon.GetMyContextFromRoot(sim.get_context())
    return mon, ctx


def test_within_the_limits_nothing_happens_and_peaks_are_kept():
    v = 0.9 * VELOCITY_LIMITS
    mon, ctx = _monitor(v=v, tau=0.5 * TORQUE_LIMITS, pdot=(1.0, 0.0, 0.0))
    rep = mon.report(ctx)
    assert not rep["stopped"] and rep["events"] == []
    np.testing.assert_allclose(rep["peak_joint_speed"], v)
    assert rep["peak_joint_speed_ratio"] == pytest.approx(0.9)
    assert rep["peak_tool_speed"] == pytest.approx(1.0)
    assert rep["torque_saturation_time"] == 0.0
    assert mon.GetOutputPort("safety_stop").Eval(ctx)[0] == 0.0


@pytest.mark.parametrize("joint", [0, 3, 6])
def test_a_joint_faster_than_its_limit_latches_the_stop_and_is_logged(joint):
    v = np.zeros(7)
    v[joint] = -1.01 * VELOCITY_LIMITS[joint]
    mon, ctx = _monitor(v=v)
    rep = mon.report(ctx)
    assert rep["stopped"] and mon.GetOutputPort("safety_stop").Eval(ctx)[0] == 1.0
    (event,) = rep["events"]  # the first breach of a kind and joint, once
    assert event["kind"] == "joint_velocity" and event["joint"] == joint
    assert event["value"] == pytest.approx(v[joint])
    assert event["limit"] == pytest.approx(VELOCITY_LIMITS[joint])
    assert event["time"] == pytest.approx(0.0)
    assert f"joint A{joint + 1}" in describe_event(event)


def test_position_overrun_beyond_the_tolerance_only():
    lim = SafetyLimits()
    q = np.zeros(7)
    q[3] = lim.position_limits[3] + 0.5 * lim.position_tolerance  # on the stop: allowed
    mon, ctx = _monitor(q=q)
    assert not mon.report(ctx)["stopped"]
    q[3] = lim.position_limits[3] + 2.0 * lim.position_tolerance
    mon, ctx = _monitor(q=q)
    assert [e["kind"] for e in mon.report(ctx)["events"]] == ["joint_position"]


def test_torque_saturation_is_timed_and_a_long_one_is_a_breach():
    tau = np.zeros(7)
    tau[5] = -TORQUE_LIMITS[5]
    hold = SafetyLimits().saturation_hold
    mon, ctx = _monitor(tau=tau, t=0.5 * hold)
    rep = mon.report(ctx)
    assert not rep["stopped"]
    # AdvanceTo(t) runs the updates at 0, dt, ..., t − dt: t/dt ticks of dt each.
    assert rep["torque_saturation_time"] == pytest.approx(0.5 * hold, abs=1e-9)
    mon, ctx = _monitor(tau=tau, t=hold + 0.01)
    (event,) = mon.report(ctx)["events"]
    assert event["kind"] == "joint_torque" and event["joint"] == 5
    assert event["time"] == pytest.approx(hold, abs=2 * DT)


def test_tool_speed_workspace_and_non_finite_state():
    mon, ctx = _monitor(pdot=(1.2, 1.2, 0.0))  # 1.70 m/s > 1.5
    assert [e["kind"] for e in mon.report(ctx)["events"]] == ["tool_speed"]
    mon, ctx = _monitor(p=(0.5, 0.0, -0.01))  # below the mounting plane z = 0
    (event,) = mon.report(ctx)["events"]
    assert event["kind"] == "workspace" and event["value"] == pytest.approx(-0.01)
    q = np.zeros(7)
    q[2] = math.nan
    mon, ctx = _monitor(q=q)
    rep = mon.report(ctx)
    assert rep["stopped"] and rep["events"][0]["kind"] == "joint_position"


def test_the_floor_follows_the_lowest_table_surface():
    text = (
        "duration: 40\ntask: {learned_axes: [x, y], force_controlled_axis: z}\n"
        "table: {height: 0.19, drops: [{start: 30, depth: 0.1, duration: 1}]}\n"
        "segments:\n  - start: 5\n    pattern: {shape: ellipse, center: [0.55, 0, 0.184], "
        "size: [0.06, 0.03], frequency: 2.0}\n"
    )
    lim = SafetyLimits.for_scenario(load_scenario_text(text))
    assert lim.floor_offset == pytest.approx(0.19 - 0.1 - lim.penetration)


def _unstable_run(duration=1.5):
    # d_p = 2000 N·s/m with y and z held at k_max: the sampled loop (S1) is unstable (its bound
    # is ≈ 560 N·s/m); check_feasible refuses it, simulate() alone runs it.
    text = (
        f"duration: {duration}\ntask: {{learned_axes: [x], impedance: {{d_p: 2000}}}}\n"
        "segments:\n  - start: 0\n    pattern: {shape: circle, center: [0.50, 0.0, 0.202], "
        "size: [0.05, 0.05], frequency: 2.4}\n"
    )
    return simulate(load_scenario_text(text, "unstable"), progress=False, stop_after_breach=0.5)


def test_an_unstable_gain_trips_the_monitor_and_the_fallback_stops_the_arm():
    sim, s, _ = _unstable_run()
    assert sim.status == "failed"
    m = safety_metrics(s)
    first = m["safety_events"][0]
    assert first["kind"] == "joint_velocity" and first["time"] < 0.2
    t = s["time"]
    # The fallback holds from the tick after the breach; the run stops 0.5 s after it.
    assert s["fallback_active"][t > first["time"] + 2 * DT, 0].min() == 1.0
    assert sim.end_time == pytest.approx(first["time"] + 0.5, abs=2 * DT)
    # Stopped safely: gravity compensation and joint damping; the arm then moves only as the
    # person's hand (still on the handle, on its 0.12 m/s circle) pulls it.
    v = np.abs(s["robot_state"][:, 7:])
    assert (v[t > first["time"] + 0.1] < 0.5 * VELOCITY_LIMITS).all()
    assert np.linalg.norm(s["tool_velocity"][t > first["time"] + 0.1], axis=1).max() < 0.5
    assert np.isfinite(s["robot_state"]).all()


@pytest.mark.parametrize("rate,holds", [(150.0, True), (300.0, False)])
def test_the_fallback_holds_the_arm_where_its_bound_s2_says(rate, holds):
    """(S2) (pa_drake.feasibility): the fallback's damping map has spectral radius < 1 at
    150 /s and > 1 at 300 /s (1 ms). Stopped by a breach forced within 20 ms (a DMP amplitude
    of 1e7 flings p_d), the arm in the fallback then has its torques saturated for a few ticks
    at 150 /s and for most of the remaining 1.5 s at 300 /s (it chatters)."""
    from pa_drake.feasibility import loop_figures
    from pa_drake.params import ImpedanceParams
    from pa_drake.robot.plant import HOME_Q, add_arm_world
    from pa_drake.scenario import OperatorParams

    world = add_arm_world(DiagramBuilder())
    radius = loop_figures(
        world, HOME_Q, DT, ImpedanceParams(fallback_damping_rate=rate), OperatorParams()
    )["fallback_radius"]
    assert (radius < 1.0) == holds
    text = (
        "duration: 1.5\ntask: {dmp: {amplitude: 1.0e+7}, "
        f"impedance: {{fallback_damping_rate: {rate}}}}}\nsegments:\n  - start: 0\n"
    )
    sim, s, _ = simulate(load_scenario_text(text, "s2"), progress=False, stop_after_breach=None)
    m = safety_metrics(s)
    assert sim.status == "failed" and m["safety_events"][0]["time"] < 0.02
    saturated = m["safety"]["torque_saturation_time"]
    assert saturated < 0.05 if holds else saturated > 1.0
