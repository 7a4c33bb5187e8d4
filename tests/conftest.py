"""Shared closed-loop harness: the arm world, the tank impedance controller, and test signals."""

import dataclasses
from collections.abc import Callable

import numpy as np
import pytest
from pydrake.common.value import AbstractValue
from pydrake.multibody.math import SpatialForce
from pydrake.multibody.plant import ExternallyAppliedSpatialForce
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder, LeafSystem
from pydrake.systems.primitives import ConstantVectorSource, LogVectorOutput

from pa_drake.control import TankImpedanceController
from pa_drake.robot import add_arm_world, home_tool_pose, set_home_pose


class TimeSignal(LeafSystem):
    """A vector output f(t), sampled by the discrete plant and controller at their ticks."""

    def __init__(self, size: int, fn: Callable[[float], np.ndarray]):
        super().__init__()
        self._fn = fn
        self.DeclareVectorOutputPort("y", size, self._calc)

    def _calc(self, context, output):
        output.SetFromVector(np.asarray(self._fn(context.get_time()), dtype=float))


class HandleForce(LeafSystem):
    """An operator force f(t) (world frame, N) on the handle point, as the plant's applied
    spatial force input. The plant samples it at each step: a zero-order hold."""

    def __init__(self, arm_world, fn: Callable[[float], np.ndarray]):
        super().__init__()
        self._fn = fn
        self._body = arm_world.handle_body.index()
        self._point = np.asarray(arm_world.handle_point, dtype=float)
        self.DeclareAbstractOutputPort(
            "spatial_forces", lambda: AbstractValue.Make([ExternallyAppliedSpatialForce()]),
            self._calc)
        self.DeclareVectorOutputPort("force", 3, self._calc_force)

    def _calc(self, context, output):
        f = ExternallyAppliedSpatialForce()
        f.body_index = self._body
        f.p_BoBq_B = self._point
        f.F_Bq_W = SpatialForce(np.zeros(3), np.asarray(self._fn(context.get_time()), float))
        output.set_value([f])

    def _calc_force(self, context, output):
        output.SetFromVector(np.asarray(self._fn(context.get_time()), dtype=float))


@dataclasses.dataclass
class Loop:
    """A built closed loop ready to simulate."""

    world: object
    controller: TankImpedanceController
    diagram: object
    simulator: Simulator
    logs: dict
    home_tip: np.ndarray

    @property
    def context(self):
        return self.simulator.get_mutable_context()

    def plant_context(self):
        return self.world.plant.GetMyMutableContextFromRoot(self.context)

    def controller_context(self):
        return self.controller.GetMyMutableContextFromRoot(self.context)

    def run(self, t_final: float):
        self.simulator.AdvanceTo(t_final)
        return self

    def log(self, name):
        data = self.logs[name].FindLog(self.context)
        return data.sample_times(), data.data()


def build_loop(*, stiffness=(0.0, 0.0, 0.0), force=None, desired_position=None,
               desired_velocity=(0.0, 0.0, 0.0), desired_acceleration=(0.0, 0.0, 0.0),
               force_feedforward=None, table_height=None, log_period=None,
               time_step=1e-3, **controller_kwargs) -> Loop:
    """Arm at HOME_Q under a TankImpedanceController; every signal a constant or a f(t)."""
    builder = DiagramBuilder()
    world = add_arm_world(builder, time_step=time_step, table_height=table_height)
    controller = builder.AddSystem(
        TankImpedanceController(world, time_step=time_step, **controller_kwargs))
    builder.Connect(world.state_output_port(), controller.GetInputPort("robot_state"))
    builder.Connect(controller.GetOutputPort("joint_torque"), world.actuation_input_port())
    home_tip = home_tool_pose(world).translation()
    if desired_position is None:
        desired_position = home_tip
    signals = {"desired_position": desired_position, "desired_velocity": desired_velocity,
               "desired_acceleration": desired_acceleration, "variable_stiffness": stiffness}
    if force_feedforward is not None:
        signals["force_feedforward"] = force_feedforward
    for name, value in signals.items():
        if callable(value):
            source = builder.AddSystem(TimeSignal(3, value))
        else:
            source = builder.AddSystem(ConstantVectorSource(np.asarray(value, dtype=float)))
        builder.Connect(source.get_output_port(0), controller.GetInputPort(name))
    period = log_period or controller.time_step
    logs = {
        "state": LogVectorOutput(world.state_output_port(), builder, period),
        "torque": LogVectorOutput(controller.GetOutputPort("joint_torque"), builder, period),
        "energy": LogVectorOutput(controller.GetOutputPort("tank_energy"), builder, period),
        "beta": LogVectorOutput(controller.GetOutputPort("stiffness_scale"), builder, period),
        "tool": LogVectorOutput(controller.GetOutputPort("tool_position"), builder, period),
        "fallback": LogVectorOutput(controller.GetOutputPort("fallback_active"), builder,
                                    period),
        "damping": LogVectorOutput(controller.GetOutputPort("translational_damping"), builder,
                                   period),
    }
    if force is not None:
        fn = force if callable(force) else (lambda t, f=np.asarray(force, float): f)
        pusher = builder.AddSystem(HandleForce(world, fn))
        builder.Connect(pusher.GetOutputPort("spatial_forces"),
                        world.plant.get_applied_spatial_force_input_port())
        logs["force"] = LogVectorOutput(pusher.GetOutputPort("force"), builder, period)
    diagram = builder.Build()
    simulator = Simulator(diagram)
    set_home_pose(world, world.plant.GetMyMutableContextFromRoot(simulator.get_mutable_context()))
    simulator.Initialize()
    return Loop(world, controller, diagram, simulator, logs, home_tip)


@pytest.fixture
def loop_factory():
    """``build_loop`` as a fixture."""
    return build_loop
