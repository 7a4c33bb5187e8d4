"""Scenario → Drake Diagram: plant, operator, learning systems, controller and loggers.

The diagram is one loop at the control period ``task.time_step``::

    plant ──state──► TankImpedanceController ──joint_torque──► plant
      │                 │ tool_position / tool_velocity (3)
      │                 ▼
      │       select learned axes (MatrixGain S, m×3) ──► p, ṗ, p̈ (discrete derivative + low-pass)
      │                 ▼
      │       AdaptiveFrequencyOscillators ──Ω, offsets──► PeriodicDmp ──p_d, ṗ_d, p̈_d──┐
      │                 ▲                                   ▲                            │
      │                 └──────── κ ── RoleAllocation ◄─────┴── p − p_d, ‖F_h‖            │
      │                                    │ K_v = κ k_max                               │
      │                                    ▼                                             ▼
      │                 embed into 3-D (Sᵀ, held axes at their home value) ──► controller inputs
      │
      └─ state, joint_torque ──► ExternalForceEstimator ──F_h──► RoleAllocation
    SimulatedOperator ──ExternallyAppliedSpatialForce──► plant

Every feedback signal is a discrete state output, so the diagram has no algebraic loop.
"""

import dataclasses

import numpy as np
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import (
    AffineSystem,
    DiscreteDerivative,
    LinearSystem,
    LogVectorOutput,
    MatrixGain,
)

from pa_drake.control.impedance import TankImpedanceController
from pa_drake.learning.dmp import PeriodicDmp
from pa_drake.learning.oscillators import AdaptiveFrequencyOscillators
from pa_drake.learning.role_allocation import RoleAllocation
from pa_drake.operator import SimulatedOperator
from pa_drake.robot.force_estimate import ExternalForceEstimator
from pa_drake.robot.plant import add_arm_world
from pa_drake.scenario import Scenario

#: Cut-off of the low-pass filter on the differentiated tool velocity (the p̈ of eq 18) [Hz].
ACCELERATION_FILTER_HZ = 30.0
#: Period of the signal loggers [s].
LOG_PERIOD = 0.005


@dataclasses.dataclass
class Simulation:
    """A built diagram and the handles needed to run, log and inspect it."""

    scenario: Scenario
    diagram: object
    world: object
    systems: dict
    loggers: dict          # name → VectorLogSink
    learned_axes: list[int]
    home_tool_position: np.ndarray
    simulator: Simulator | None = None

    def make_simulator(self) -> Simulator:
        """A Simulator with the initial conditions of the scenario (home pose, learners at p(0))."""
        sim = Simulator(self.diagram)
        self.set_initial_conditions(sim.get_mutable_context())
        sim.Initialize()
        self.simulator = sim
        return sim

    def set_initial_conditions(self, root_context) -> None:
        """Home pose; oscillator DC terms and DMP output start at the measured position."""
        world = self.world
        plant_ctx = world.plant.GetMyMutableContextFromRoot(root_context)
        q0 = np.radians(self.scenario.task.home_joint_positions_deg)
        world.plant.SetPositions(plant_ctx, world.arm, q0)
        world.plant.SetVelocities(plant_ctx, world.arm, np.zeros(7))
        p0 = self.home_tool_position[self.learned_axes]
        osc = self.systems["oscillators"]
        osc.set_initial_offset(osc.GetMyMutableContextFromRoot(root_context), p0)
        dmp = self.systems["dmp"]
        dmp.set_initial_position(dmp.GetMyMutableContextFromRoot(root_context), p0)
        ctrl = self.systems["controller"]
        if hasattr(ctrl, "set_initial_state"):
            ctrl.set_initial_state(ctrl.GetMyMutableContextFromRoot(root_context),
                                   plant_ctx)


def tool_pose_at(world, q):
    """Forward kinematics of the tool tip at joint positions q (a RigidTransform)."""
    ctx = world.plant.CreateDefaultContext()
    world.plant.SetPositions(ctx, world.arm, q)
    return world.tool_frame.CalcPoseInWorld(ctx)


def build_simulation(scenario: Scenario, meshcat=None) -> Simulation:
    """Build the full progressive-automation diagram of a (validated) scenario."""
    task = scenario.task
    dt = task.time_step
    axes = task.learned_axis_indices()
    m = len(axes)
    S = np.zeros((m, 3))
    S[np.arange(m), axes] = 1.0
    held = np.eye(3) - S.T @ S

    builder = DiagramBuilder()
    table_height = scenario.table.height if scenario.table is not None else None
    world = add_arm_world(builder, time_step=dt, table_height=table_height)
    plant = world.plant
    q_home = np.radians(task.home_joint_positions_deg)
    X_home = tool_pose_at(world, q_home)
    p_home = X_home.translation().copy()

    k_max = task.role_allocation.k_max
    fixed_stiffness = k_max * np.diag(held)
    controller = builder.AddNamedSystem("controller", TankImpedanceController(
        world, params=task.impedance, tank=task.tank, time_step=dt,
        fixed_stiffness=fixed_stiffness, desired_orientation=X_home.rotation(), posture=q_home))
    builder.Connect(plant.get_state_output_port(world.arm),
                    controller.GetInputPort("robot_state"))
    builder.Connect(controller.GetOutputPort("joint_torque"),
                    plant.get_actuation_input_port(world.arm))

    estimator = builder.AddNamedSystem("force_estimator", ExternalForceEstimator(
        plant, world.arm, world.tool_frame, time_step=dt))
    builder.Connect(plant.get_state_output_port(world.arm),
                    estimator.GetInputPort("robot_state"))
    builder.Connect(controller.GetOutputPort("joint_torque"),
                    estimator.GetInputPort("joint_torque"))

    # Learned-axis measurements: p, ṗ, and p̈ by a discrete derivative of ṗ, low-passed.
    select_p = builder.AddNamedSystem("select_position", MatrixGain(S))
    select_v = builder.AddNamedSystem("select_velocity", MatrixGain(S))
    builder.Connect(controller.GetOutputPort("tool_position"), select_p.get_input_port())
    builder.Connect(controller.GetOutputPort("tool_velocity"), select_v.get_input_port())
    deriv = builder.AddNamedSystem("differentiate_velocity", DiscreteDerivative(m, dt))
    builder.Connect(select_v.get_output_port(), deriv.get_input_port())
    a = dt / (dt + 1.0 / (2 * np.pi * ACCELERATION_FILTER_HZ))
    lowpass = builder.AddNamedSystem("filter_acceleration", LinearSystem(
        A=(1 - a) * np.eye(m), B=a * np.eye(m), C=np.eye(m), D=np.zeros((m, m)),
        time_period=dt))
    builder.Connect(deriv.get_output_port(), lowpass.get_input_port())

    oscillators = builder.AddNamedSystem("oscillators", AdaptiveFrequencyOscillators(
        m, task.oscillators, time_step=dt))
    dmp = builder.AddNamedSystem("dmp", PeriodicDmp(m, task.dmp, time_step=dt))
    role = builder.AddNamedSystem("role_allocation", RoleAllocation(
        m, force_dim=3, params=task.role_allocation, time_step=dt))
    kappa = role.GetOutputPort("automation_level")

    builder.Connect(select_p.get_output_port(), oscillators.GetInputPort("measured_position"))
    builder.Connect(kappa, oscillators.GetInputPort("automation_level"))
    builder.Connect(oscillators.GetOutputPort("common_frequency"),
                    dmp.GetInputPort("common_frequency"))
    builder.Connect(oscillators.GetOutputPort("offset"), dmp.GetInputPort("anchor"))
    builder.Connect(kappa, dmp.GetInputPort("automation_level"))
    builder.Connect(select_p.get_output_port(), dmp.GetInputPort("measured_position"))
    builder.Connect(select_v.get_output_port(), dmp.GetInputPort("measured_velocity"))
    builder.Connect(lowpass.get_output_port(), dmp.GetInputPort("measured_acceleration"))
    builder.Connect(estimator.GetOutputPort("external_force"),
                    role.GetInputPort("external_force"))
    builder.Connect(select_p.get_output_port(), role.GetInputPort("measured_position"))
    builder.Connect(dmp.GetOutputPort("desired_position"), role.GetInputPort("desired_position"))

    # Embed the learned axes into 3-D controller references; held axes keep their home value.
    embed_p = builder.AddNamedSystem("embed_position", AffineSystem(
        D=S.T, y0=held @ p_home, time_period=0.0))
    embed_v = builder.AddNamedSystem("embed_velocity", MatrixGain(S.T))
    embed_a = builder.AddNamedSystem("embed_acceleration", MatrixGain(S.T))
    embed_k = builder.AddNamedSystem("embed_stiffness", MatrixGain(S.T))
    builder.Connect(dmp.GetOutputPort("desired_position"), embed_p.get_input_port())
    builder.Connect(dmp.GetOutputPort("desired_velocity"), embed_v.get_input_port())
    builder.Connect(dmp.GetOutputPort("desired_acceleration"), embed_a.get_input_port())
    builder.Connect(role.GetOutputPort("stiffness"), embed_k.get_input_port())
    builder.Connect(embed_p.get_output_port(), controller.GetInputPort("desired_position"))
    builder.Connect(embed_v.get_output_port(), controller.GetInputPort("desired_velocity"))
    builder.Connect(embed_a.get_output_port(), controller.GetInputPort("desired_acceleration"))
    builder.Connect(embed_k.get_output_port(), controller.GetInputPort("variable_stiffness"))

    # The person.
    operator = builder.AddNamedSystem("operator", SimulatedOperator(
        scenario.segments, scenario.operator, world.handle_body.index(), world.handle_point,
        tip_to_handle=_tip_to_handle_in_world(world, q_home), time_step=dt))
    builder.Connect(plant.get_body_poses_output_port(), operator.GetInputPort("body_poses"))
    builder.Connect(plant.get_body_spatial_velocities_output_port(),
                    operator.GetInputPort("body_spatial_velocities"))
    builder.Connect(kappa, operator.GetInputPort("automation_level"))
    builder.Connect(operator.GetOutputPort("spatial_force"),
                    plant.get_applied_spatial_force_input_port())

    # Loggers.
    def log(name, port):
        loggers[name] = LogVectorOutput(port, builder, LOG_PERIOD)

    loggers: dict = {}
    log("tool_position", controller.GetOutputPort("tool_position"))
    log("tool_velocity", controller.GetOutputPort("tool_velocity"))
    log("desired_position", embed_p.get_output_port())
    log("tank_energy", controller.GetOutputPort("tank_energy"))
    log("stiffness_scale", controller.GetOutputPort("stiffness_scale"))
    log("fallback_active", controller.GetOutputPort("fallback_active"))
    log("joint_torque", controller.GetOutputPort("joint_torque"))
    log("robot_state", plant.get_state_output_port(world.arm))
    log("automation_level", kappa)
    log("frequencies", oscillators.GetOutputPort("frequencies"))
    log("common_frequency", oscillators.GetOutputPort("common_frequency"))
    log("offset", oscillators.GetOutputPort("offset"))
    log("phase", dmp.GetOutputPort("phase"))
    log("external_force", estimator.GetOutputPort("external_force"))
    log("hand_force", operator.GetOutputPort("hand_force"))
    log("intended_position", operator.GetOutputPort("intended_position"))
    log("grip", operator.GetOutputPort("grip"))
    log("segment", operator.GetOutputPort("segment"))

    if meshcat is not None:
        from pydrake.geometry import MeshcatVisualizer, MeshcatVisualizerParams
        MeshcatVisualizer.AddToBuilder(builder, world.scene_graph, meshcat,
                                       MeshcatVisualizerParams(publish_period=1 / 32))

    diagram = builder.Build()
    diagram.set_name("progressive_automation")
    systems = dict(controller=controller, force_estimator=estimator, oscillators=oscillators,
                   dmp=dmp, role_allocation=role, operator=operator)
    return Simulation(scenario=scenario, diagram=diagram, world=world, systems=systems,
                      loggers=loggers, learned_axes=axes, home_tool_position=p_home)


def _tip_to_handle_in_world(world, q) -> np.ndarray:
    """Constant offset from the tool tip to the handle point, world frame, at pose q [m]."""
    ctx = world.plant.CreateDefaultContext()
    world.plant.SetPositions(ctx, world.arm, q)
    X_WH = world.handle_body.EvalPoseInWorld(ctx)
    p_handle = X_WH.multiply(world.handle_point)
    return p_handle - world.tool_frame.CalcPoseInWorld(ctx).translation()


def collect_signals(sim: Simulation) -> dict:
    """All logged signals as arrays: ``time`` (K,), and each signal (K, dim)."""
    ctx = sim.simulator.get_context()
    out = {}
    for name, logger in sim.loggers.items():
        log = logger.FindLog(ctx)
        if "time" not in out:
            out["time"] = log.sample_times().copy()
        out[name] = log.data().T.copy()
    out["learned_axes"] = np.asarray(sim.learned_axes)
    return out
