"""External force estimate from joint torques, against the force actually applied to the handle."""

import numpy as np
import pytest
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import ConstantVectorSource, LogVectorOutput

from pa_drake.control import TankImpedanceController
from pa_drake.robot import add_arm_world, home_tool_pose, set_home_pose
from pa_drake.robot.force_estimate import ExternalForceEstimator, cartesian_force
from tests.conftest import HandleForce


def _run(force_fn, t_final, stiffness=2500.0, table_height=None):
    builder = DiagramBuilder()
    world = add_arm_world(builder, table_height=table_height)
    ctrl = builder.AddSystem(TankImpedanceController(world))
    builder.Connect(world.state_output_port(), ctrl.GetInputPort("robot_state"))
    builder.Connect(ctrl.GetOutputPort("joint_torque"), world.actuation_input_port())
    tip = home_tool_pose(world).translation()
    for name, value in [
        ("desired_position", tip),
        ("desired_velocity", np.zeros(3)),
        ("desired_acceleration", np.zeros(3)),
        ("variable_stiffness", np.full(3, stiffness)),
    ]:
        src = builder.AddSystem(ConstantVectorSource(np.asarray(value, float)))
        builder.Connect(src.get_output_port(), ctrl.GetInputPort(name))
    est = builder.AddSystem(ExternalForceEstimator(world.plant, world.arm, world.tool_frame))
    builder.Connect(world.state_output_port(), est.GetInputPort("robot_state"))
    builder.Connect(ctrl.GetOutputPort("joint_torque"), est.GetInputPort("joint_torque"))
    push = builder.AddSystem(HandleForce(world, force_fn))
    builder.Connect(
        push.GetOutputPort("spatial_forces"), world.plant.get_applied_spatial_force_input_port()
    )
    log_est = LogVectorOutput(est.GetOutputPort("external_force"), builder, 1e-3)
    log_true = LogVectorOutput(push.GetOutputPort("force"), builder, 1e-3)
    diagram = builder.Build()
    sim = Simulator(diagram)
    set_home_pose(world, world.plant.GetMyMutableContextFromRoot(sim.get_mutable_context()))
    sim.AdvanceTo(t_final)
    a = log_est.FindLog(sim.get_context())
    b = log_true.FindLog(sim.get_context())
    return a.sample_times(), a.data().T, b.data().T


@pytest.mark.parametrize("axis", [0, 1, 2])
def test_constant_force_is_recovered(axis):
    f = np.zeros(3)
    f[axis] = 10.0
    _t, est, _ = _run(lambda t: f, 1.5)
    np.testing.assert_allclose(est[-1], f, atol=0.1)  # 1 % of 10 N


def test_no_force_reads_zero_while_the_arm_moves_under_gravity_and_damping():
    t, est, _ = _run(lambda t: np.zeros(3), 1.0, stiffness=0.0)
    assert np.abs(est[t > 0.05]).max() < 0.05


def test_slow_sinusoidal_force_is_tracked():
    # 5 N at 0.5 Hz on a moving arm (κ = 0.2): the 30 Hz filter adds 1° of lag (0.09 N).
    def fn(t):
        return np.array([5.0 * np.sin(np.pi * t), 3.0 * np.cos(np.pi * t), 0.0])

    t, est, true = _run(fn, 4.0, stiffness=500.0)
    m = t > 0.5
    err = est[m] - true[m]
    assert np.sqrt(np.mean(err**2)) < 0.15


def test_cartesian_force_inverts_the_jacobian_transpose():
    rng = np.random.default_rng(1)
    J = rng.normal(size=(6, 7))
    F = rng.normal(size=6)
    np.testing.assert_allclose(cartesian_force(J, J.T @ F, rho=0.0), F, atol=1e-9)


def test_controller_estimate_is_the_estimator_bit_for_bit():
    # The controller's own estimate (estimate_external_force=True, what the diagram uses) is the
    # ExternalForceEstimator's on the same robot_state and joint_torque, to the last bit.
    builder = DiagramBuilder()
    world = add_arm_world(builder)
    ctrl = builder.AddSystem(TankImpedanceController(world, estimate_external_force=True))
    builder.Connect(world.state_output_port(), ctrl.GetInputPort("robot_state"))
    builder.Connect(ctrl.GetOutputPort("joint_torque"), world.actuation_input_port())
    tip = home_tool_pose(world).translation()
    for name, value in [
        ("desired_position", tip),
        ("desired_velocity", np.zeros(3)),
        ("desired_acceleration", np.zeros(3)),
        ("variable_stiffness", np.full(3, 500.0)),
    ]:
        src = builder.AddSystem(ConstantVectorSource(np.asarray(value, float)))
        builder.Connect(src.get_output_port(), ctrl.GetInputPort(name))
    est = builder.AddSystem(ExternalForceEstimator(world.plant, world.arm, world.tool_frame))
    builder.Connect(world.state_output_port(), est.GetInputPort("robot_state"))
    builder.Connect(ctrl.GetOutputPort("joint_torque"), est.GetInputPort("joint_torque"))
    push = builder.AddSystem(
        HandleForce(world, lambda t: np.array([5.0 * np.sin(3 * t), 3.0, -2.0 * np.cos(2 * t)]))
    )
    builder.Connect(
        push.GetOutputPort("spatial_forces"), world.plant.get_applied_spatial_force_input_port()
    )
    logs = {
        name: LogVectorOutput(port, builder, 1e-3)
        for name, port in (
            ("ctrl_f", ctrl.GetOutputPort("external_force")),
            ("est_f", est.GetOutputPort("external_force")),
            ("ctrl_tau", ctrl.GetOutputPort("external_joint_torque")),
            ("est_tau", est.GetOutputPort("external_joint_torque")),
        )
    }
    diagram = builder.Build()
    sim = Simulator(diagram)
    set_home_pose(world, world.plant.GetMyMutableContextFromRoot(sim.get_mutable_context()))
    sim.AdvanceTo(0.5)
    data = {k: v.FindLog(sim.get_context()).data() for k, v in logs.items()}
    assert np.abs(data["est_f"]).max() > 1.0
    np.testing.assert_array_equal(data["ctrl_f"], data["est_f"])
    np.testing.assert_array_equal(data["ctrl_tau"], data["est_tau"])
    # A second run from the reset context repeats the first (the estimate's memory is state).
    first = data["ctrl_f"].copy()
    sim.get_mutable_context().SetTime(0.0)
    sim.get_mutable_context().SetStateAndParametersFrom(diagram.CreateDefaultContext())
    for logger in logs.values():
        logger.FindMutableLog(sim.get_mutable_context()).Clear()
    set_home_pose(world, world.plant.GetMyMutableContextFromRoot(sim.get_mutable_context()))
    sim.Initialize()
    sim.AdvanceTo(0.5)
    np.testing.assert_array_equal(logs["ctrl_f"].FindLog(sim.get_context()).data(), first)
