"""Scenario → Drake Diagram: plant, operator, learning systems, controller and loggers.

The diagram is one loop at the control period ``task.time_step``::

    plant ──state──► TankImpedanceController ──joint_torque──► plant
      │                 │ tool_position / tool_velocity (3)
      │                 ▼
      │       select learned axes (MatrixGain S, m×3) ──► p, ṗ, p̈ (discrete derivative + low-pass)
      │                 ▼
      │       AdaptiveFrequencyOscillators ──Ω, offsets──► PeriodicDmp ──p_d, ṗ_d, p̈_d──┐
      │                 ▲                                   ▲                            │
      │                 └── κ (learning_level) ── RoleAllocation ◄──┴── p − p_d, ‖F_h‖    │
      │                                    │ K_v = κ k_max                               │
      │                                    ▼                                             ▼
      │                 embed into 3-D (Sᵀ, held axes at their home value) ──► controller inputs
      │
      └─ controller.external_force (F_h from the joint torques, the estimate of
         pa_drake.robot.force_estimate computed in the controller's tick) ──► RoleAllocation
    SimulatedOperator ──ExternallyAppliedSpatialForce──► plant

Wiping (a table and ``task.force_controlled_axis``, paper §3.2): zero stiffness along the surface
normal, and ``F_h, tool_position ──► NormalForceController ──F_f──► controller.force_feedforward``
(eqs. (26)–(27)); the role allocation sees only the in-plane components of F_h (a MatrixGain selects
them, force_dim = 2) and starts with the first demonstration, while the force law's approach
brings the sponge onto the table. With ``table.drops`` the table is a PD-held body whose desired
height follows the drops (a surface fault). With a ``faults`` block, a ForceSensorFault between
the estimate and its readers injects bias, noise, dropout or NaN samples into F_h.

A SafetyMonitor (pa_drake.safety) reads the arm's state, the torque command and the tool's
position and velocity; on a breach of the arm's limits its latched ``safety_stop`` puts the
controller into its safe fallback.

Plant, controller and tank together are the closed loop ṡ = H(s, F_h) of eq. (22), with the
state s = (ṽ, x̃, p_t) and H of eq. (23). Every feedback signal is a discrete state output, so the
diagram has no algebraic loop.
"""

import dataclasses
from collections.abc import Callable
from typing import TYPE_CHECKING

import numpy as np
from pydrake.geometry import Meshcat
from pydrake.math import RigidTransform
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import Context, DiagramBuilder, OutputPort
from pydrake.systems.primitives import (
    AffineSystem,
    ConstantVectorSource,
    DiscreteDerivative,
    LinearSystem,
    LogVectorOutput,
    MatrixGain,
    TrajectorySource,
)
from pydrake.trajectories import PiecewisePolynomial

from pa_drake.control.force import NormalForceController, SurfaceContactForce
from pa_drake.control.impedance import TankImpedanceController
from pa_drake.control.surface_frame import SurfaceCoordinates, surface_rotation
from pa_drake.learning.dmp import PeriodicDmp
from pa_drake.learning.oscillators import AdaptiveFrequencyOscillators
from pa_drake.learning.role_allocation import RoleAllocation
from pa_drake.operator import SimulatedOperator, surface_basis
from pa_drake.robot.plant import ArmWorld, add_arm_world
from pa_drake.robot.sensor_faults import ForceSensorFault
from pa_drake.robot.surface_normal import SurfaceNormalEstimator
from pa_drake.safety import SafetyLimits, SafetyMonitor, report_signals
from pa_drake.scenario import Scenario, table_tilt_angles

if TYPE_CHECKING:
    from pa_drake.viz import ReviewParams

#: Cut-off of the low-pass filter on the differentiated tool velocity (the p̈ of eq. (18)) [Hz].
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
    loggers: dict  # name → VectorLogSink
    learned_axes: list[int]
    home_tool_position: np.ndarray
    simulator: Simulator | None = None
    #: The learners' measured position at the home pose: the learned world axes of the home
    #: tool position, or on a followed surface its in-plane coordinates there (0, (F2)).
    home_learned_position: np.ndarray | None = None

    def make_simulator(self) -> Simulator:
        """A Simulator with the initial conditions of the scenario (home pose, learners at p(0))."""
        sim = Simulator(self.diagram)
        self.set_initial_conditions(sim.get_mutable_context())
        sim.Initialize()
        self.simulator = sim
        return sim

    def set_initial_conditions(self, root_context: Context) -> None:
        """Home pose; oscillator DC terms and DMP output start at the measured position."""
        world = self.world
        plant_ctx = world.plant.GetMyMutableContextFromRoot(root_context)
        q0 = np.radians(self.scenario.task.home_joint_positions_deg)
        world.plant.SetPositions(plant_ctx, world.arm, q0)
        world.plant.SetVelocities(plant_ctx, world.arm, np.zeros(7))
        p0 = (
            self.home_tool_position[self.learned_axes]
            if self.home_learned_position is None
            else self.home_learned_position
        )
        osc = self.systems["oscillators"]
        osc.set_initial_offset(osc.GetMyMutableContextFromRoot(root_context), p0)
        dmp = self.systems["dmp"]
        dmp.set_initial_position(dmp.GetMyMutableContextFromRoot(root_context), p0)
        ctrl = self.systems["controller"]
        if hasattr(ctrl, "set_initial_state"):
            ctrl.set_initial_state(ctrl.GetMyMutableContextFromRoot(root_context), plant_ctx)


def tool_pose_at(world: ArmWorld, q: np.ndarray) -> RigidTransform:
    """Forward kinematics of the tool tip at joint positions q (a RigidTransform)."""
    ctx = world.plant.CreateDefaultContext()
    world.plant.SetPositions(ctx, world.arm, q)
    return world.tool_frame.CalcPoseInWorld(ctx)


def build_simulation(
    scenario: Scenario,
    meshcat: Meshcat | None = None,
    person: Callable[[DiagramBuilder, ArmWorld, OutputPort], dict[str, OutputPort]] | None = None,
    review_params: "ReviewParams | None" = None,
) -> Simulation:
    """Build the full progressive-automation diagram of a (validated) scenario.

    ``person``: None for the scenario's SimulatedOperator, or a callable
    ``person(builder, world, automation_level)`` that adds another person (e.g. pa_drake.teach's
    mouse and gamepad) while the plant's applied-force input is still free, connects it, and
    returns its output ports by name: ``hand_force``, ``intended_position``, ``grip``,
    ``segment`` (as SimulatedOperator's). ``review_params``: the review drawing's
    ``pa_drake.viz.ReviewParams`` with a ``meshcat`` (None: its defaults).
    """
    task = scenario.task
    dt = task.time_step
    axes = task.learned_axis_indices()
    m = len(axes)
    S = np.zeros((m, 3))
    S[np.arange(m), axes] = 1.0
    held = np.eye(3) - S.T @ S

    builder = DiagramBuilder()
    table = scenario.table
    table_height = table.height if table is not None else None
    force_axis = task.force_axis_index() if table is not None else None
    if table is not None:
        world = add_arm_world(
            builder,
            time_step=dt,
            table_height=table_height,
            table_normal=table.unit_normal(),
            movable_table=bool(table.drops),
            tilting_table=bool(table.tilts),
        )
    else:
        world = add_arm_world(builder, time_step=dt, table_height=table_height)
    plant = world.plant
    q_home = np.radians(task.home_joint_positions_deg)
    X_home = tool_pose_at(world, q_home)
    p_home = X_home.translation().copy()
    if force_axis is not None:
        _check_approach(scenario, p_home)
    # The surface's task frame (pa_drake.control.surface_frame) when the robot does not wipe a
    # level table it knows: an estimated normal, or a known tilted one.
    follow_surface = force_axis is not None and (
        task.surface_normal.mode == "estimated"
        or bool(table.tilts)
        or world.table_normal is None
        or abs(world.table_normal[force_axis]) != 1.0
    )

    k_max = task.role_allocation.k_max
    fixed_stiffness = k_max * np.diag(held)
    if force_axis is not None:
        fixed_stiffness[force_axis] = 0.0  # K^Z = 0 along the surface normal (§3.2)
    # The controller also estimates F_h from the joint torques (pa_drake.robot.force_estimate,
    # the same estimate as an ExternalForceEstimator on its robot_state and joint_torque): it
    # evaluates the Jacobian, gravity and mass matrix of that state anyway.
    controller = builder.AddNamedSystem(
        "controller",
        TankImpedanceController(
            world,
            params=task.impedance,
            tank=task.tank,
            time_step=dt,
            fixed_stiffness=fixed_stiffness,
            desired_orientation=X_home.rotation(),
            posture=q_home,
            estimate_external_force=True,
            normal_axis=force_axis,
        ),
    )
    builder.Connect(plant.get_state_output_port(world.arm), controller.GetInputPort("robot_state"))
    builder.Connect(
        controller.GetOutputPort("joint_torque"), plant.get_actuation_input_port(world.arm)
    )
    # The arm's limits (pa_drake.safety): a breach latches the controller's safe fallback.
    safety = builder.AddNamedSystem(
        "safety_monitor", SafetyMonitor(SafetyLimits.for_scenario(scenario), time_step=dt)
    )
    builder.Connect(plant.get_state_output_port(world.arm), safety.GetInputPort("robot_state"))
    for name in ("joint_torque", "tool_position", "tool_velocity"):
        builder.Connect(controller.GetOutputPort(name), safety.GetInputPort(name))
    builder.Connect(safety.GetOutputPort("safety_stop"), controller.GetInputPort("safety_stop"))
    estimate = controller.GetOutputPort("external_force")
    # F_h as the role allocation and the force law see it: with injected faults if the
    # scenario asks for them (pa_drake.robot.sensor_faults), else the estimate itself.
    sensed_force = estimate
    if scenario.faults is not None:
        fault = builder.AddNamedSystem(
            "force_sensor_fault", ForceSensorFault(scenario.faults, time_step=dt)
        )
        builder.Connect(sensed_force, fault.get_input_port())
        sensed_force = fault.get_output_port()

    # The surface normal the robot follows: its estimate from F_h and ṗ
    # (pa_drake.robot.surface_normal), or the table's when it is told it; and the learned
    # in-plane coordinates of that surface.
    estimator = None
    normal_port = None
    coords = None
    if follow_surface:
        if task.surface_normal.mode == "estimated":
            guess = np.eye(3)[force_axis]
            estimator = builder.AddNamedSystem(
                "surface_normal",
                SurfaceNormalEstimator(
                    guess,
                    params=task.surface_normal,
                    time_step=dt,
                    contact_radius=world.contact_radius,
                ),
            )
            builder.Connect(sensed_force, estimator.GetInputPort("contact_force"))
            builder.Connect(
                controller.GetOutputPort("tool_velocity"), estimator.GetInputPort("tool_velocity")
            )
            builder.Connect(
                controller.GetOutputPort("tool_angular_velocity"),
                estimator.GetInputPort("angular_velocity"),
            )
            normal_port = estimator.GetOutputPort("normal")
        else:
            normal_port = builder.AddNamedSystem(
                "known_surface_normal", ConstantVectorSource(world.table_normal)
            ).get_output_port()
        builder.Connect(normal_port, controller.GetInputPort("surface_normal"))
        coords = builder.AddNamedSystem(
            "surface_coordinates", SurfaceCoordinates(force_axis, axes, anchor=p_home)
        )
        builder.Connect(normal_port, coords.GetInputPort("normal"))
        for name in ("tool_position", "tool_velocity"):
            builder.Connect(controller.GetOutputPort(name), coords.GetInputPort(name))
        builder.Connect(sensed_force, coords.GetInputPort("external_force"))

    # Learned-axis measurements: p, ṗ, and p̈ by a discrete derivative of ṗ, low-passed (on a
    # followed surface, its in-plane coordinates y, ẏ of (F2)).
    if coords is None:
        select_p = builder.AddNamedSystem("select_position", MatrixGain(S))
        select_v = builder.AddNamedSystem("select_velocity", MatrixGain(S))
        builder.Connect(controller.GetOutputPort("tool_position"), select_p.get_input_port())
        builder.Connect(controller.GetOutputPort("tool_velocity"), select_v.get_input_port())
        measured_p, measured_v = select_p.get_output_port(), select_v.get_output_port()
    else:
        measured_p = coords.GetOutputPort("position")
        measured_v = coords.GetOutputPort("velocity")
    deriv = builder.AddNamedSystem("differentiate_velocity", DiscreteDerivative(m, dt))
    builder.Connect(measured_v, deriv.get_input_port())
    a = dt / (dt + 1.0 / (2 * np.pi * ACCELERATION_FILTER_HZ))
    lowpass = builder.AddNamedSystem(
        "filter_acceleration",
        LinearSystem(
            A=(1 - a) * np.eye(m), B=a * np.eye(m), C=np.eye(m), D=np.zeros((m, m)), time_period=dt
        ),
    )
    builder.Connect(deriv.get_output_port(), lowpass.get_input_port())

    learning_start = (
        scenario.segments[0].start if task.oscillators.learning_start == "demonstration" else 0.0
    )
    oscillators = builder.AddNamedSystem(
        "oscillators",
        AdaptiveFrequencyOscillators(m, task.oscillators, time_step=dt, start_time=learning_start),
    )
    dmp = builder.AddNamedSystem("dmp", PeriodicDmp(m, task.dmp, time_step=dt))
    if force_axis is None:
        role = builder.AddNamedSystem(
            "role_allocation",
            RoleAllocation(m, force_dim=3, params=task.role_allocation, time_step=dt),
        )
        role_force = sensed_force
    else:
        # Only the in-plane components of F_h count for eq. (4) (§3.2); κ starts with the
        # person's first demonstration, after the approach.
        role = builder.AddNamedSystem(
            "role_allocation",
            RoleAllocation(
                m,
                force_dim=2,
                params=task.role_allocation,
                time_step=dt,
                start_time=scenario.segments[0].start,
            ),
        )
        if coords is None:
            in_plane = np.delete(np.eye(3), force_axis, axis=0)
            select_f = builder.AddNamedSystem("select_in_plane_force", MatrixGain(in_plane))
            builder.Connect(sensed_force, select_f.get_input_port())
            role_force = select_f.get_output_port()
        else:
            role_force = coords.GetOutputPort("in_plane_force")
    kappa = role.GetOutputPort("automation_level")
    # The learners read κ as the role allocation lets them: κ itself, or 1 (learning frozen)
    # while a force-sensor fault is latched (pa_drake.learning.role_allocation).
    learning_kappa = role.GetOutputPort("learning_level")

    builder.Connect(measured_p, oscillators.GetInputPort("measured_position"))
    builder.Connect(learning_kappa, oscillators.GetInputPort("automation_level"))
    builder.Connect(
        oscillators.GetOutputPort("common_frequency"), dmp.GetInputPort("common_frequency")
    )
    builder.Connect(oscillators.GetOutputPort("offset"), dmp.GetInputPort("anchor"))
    builder.Connect(learning_kappa, dmp.GetInputPort("automation_level"))
    builder.Connect(measured_p, dmp.GetInputPort("measured_position"))
    builder.Connect(measured_v, dmp.GetInputPort("measured_velocity"))
    builder.Connect(lowpass.get_output_port(), dmp.GetInputPort("measured_acceleration"))
    builder.Connect(role_force, role.GetInputPort("external_force"))
    builder.Connect(measured_p, role.GetInputPort("measured_position"))
    builder.Connect(dmp.GetOutputPort("desired_position"), role.GetInputPort("desired_position"))
    if task.role_allocation.rise_gate == "lock":
        builder.Connect(
            oscillators.GetOutputPort("lock_quality"), role.GetInputPort("lock_quality")
        )

    # Embed the learned axes into 3-D controller references; held axes keep their home value
    # (on a followed surface, p_d, ṗ_d, p̈_d of (F3)). The stiffness is per task axis.
    if coords is None:
        embed_p = builder.AddNamedSystem(
            "embed_position", AffineSystem(D=S.T, y0=held @ p_home, time_period=0.0)
        )
        embed_v = builder.AddNamedSystem("embed_velocity", MatrixGain(S.T))
        embed_a = builder.AddNamedSystem("embed_acceleration", MatrixGain(S.T))
        builder.Connect(dmp.GetOutputPort("desired_position"), embed_p.get_input_port())
        builder.Connect(dmp.GetOutputPort("desired_velocity"), embed_v.get_input_port())
        builder.Connect(dmp.GetOutputPort("desired_acceleration"), embed_a.get_input_port())
        desired = [e.get_output_port() for e in (embed_p, embed_v, embed_a)]
    else:
        for name in ("position", "velocity", "acceleration"):
            builder.Connect(
                dmp.GetOutputPort(f"desired_{name}"), coords.GetInputPort(f"desired_{name}")
            )
        desired = [
            coords.GetOutputPort(f"world_{name}")
            for name in ("position", "velocity", "acceleration")
        ]
    embed_k = builder.AddNamedSystem("embed_stiffness", MatrixGain(S.T))
    builder.Connect(role.GetOutputPort("stiffness"), embed_k.get_input_port())
    for name, port in zip(("position", "velocity", "acceleration"), desired, strict=True):
        builder.Connect(port, controller.GetInputPort(f"desired_{name}"))
    builder.Connect(embed_k.get_output_port(), controller.GetInputPort("variable_stiffness"))

    # The person. On a followed surface the person holds the handle of a tool turned flat on
    # the true surface: the handle's offset from the tip turns with the surface (F1).
    operator = None
    tip_to_handle = _tip_to_handle_in_world(world, q_home)
    if follow_surface:
        tip_to_handle = surface_rotation(force_axis, world.table_normal) @ tip_to_handle
    if person is None:
        operator = builder.AddNamedSystem(
            "operator",
            SimulatedOperator(
                scenario.segments,
                scenario.operator,
                world.handle_body.index(),
                world.handle_point,
                tip_to_handle=tip_to_handle,
                time_step=dt,
                surface_basis=None
                if force_axis is None
                else surface_basis(world.table_normal, force_axis),
            ),
        )
        builder.Connect(plant.get_body_poses_output_port(), operator.GetInputPort("body_poses"))
        builder.Connect(
            plant.get_body_spatial_velocities_output_port(),
            operator.GetInputPort("body_spatial_velocities"),
        )
        builder.Connect(kappa, operator.GetInputPort("automation_level"))
        builder.Connect(
            operator.GetOutputPort("spatial_force"), plant.get_applied_spatial_force_input_port()
        )
        person_ports = {
            name: operator.GetOutputPort(name)
            for name in ("hand_force", "intended_position", "grip", "segment")
        }
    else:
        person_ports = person(builder, world, kappa)

    # Loggers.
    def log(name, port):
        loggers[name] = LogVectorOutput(port, builder, LOG_PERIOD)

    loggers: dict = {}
    log("tool_position", controller.GetOutputPort("tool_position"))
    log("tool_velocity", controller.GetOutputPort("tool_velocity"))
    log("desired_position", desired[0])
    log("tank_energy", controller.GetOutputPort("tank_energy"))
    log("stiffness_scale", controller.GetOutputPort("stiffness_scale"))
    log("fallback_active", controller.GetOutputPort("fallback_active"))
    log("joint_torque", controller.GetOutputPort("joint_torque"))
    log("robot_state", plant.get_state_output_port(world.arm))
    log("automation_level", kappa)
    log("learning_level", learning_kappa)
    log("sensor_fault", role.GetOutputPort("sensor_fault"))
    log("frequencies", oscillators.GetOutputPort("frequencies"))
    log("common_frequency", oscillators.GetOutputPort("common_frequency"))
    log("lock_quality", oscillators.GetOutputPort("lock_quality"))
    log("offset", oscillators.GetOutputPort("offset"))
    log("phase", dmp.GetOutputPort("phase"))
    log("external_force", estimate)
    log("hand_force", person_ports["hand_force"])
    if scenario.faults is not None:
        log("sensed_force", sensed_force)
    log("intended_position", person_ports["intended_position"])
    log("grip", person_ports["grip"])
    log("segment", person_ports["segment"])

    if normal_port is not None:
        log("surface_normal", normal_port)
    if estimator is not None:
        log("normal_confidence", estimator.GetOutputPort("confidence"))
        log("normal_weights", estimator.GetOutputPort("weights"))

    systems: dict = {}
    if force_axis is not None:
        systems.update(
            _add_force_control(
                builder, scenario, world, controller, sensed_force, log, normal_port, estimator
            )
        )
    if estimator is not None:
        systems.update(surface_normal=estimator, surface_coordinates=coords)

    if meshcat is not None:
        # The arm, tool and table, and the review drawing (pa_drake.viz); both only read ports.
        from pa_drake.viz import add_review_visualization

        add_review_visualization(
            builder,
            meshcat,
            world,
            tool_position=controller.GetOutputPort("tool_position"),
            desired_position=desired[0],
            intended_position=person_ports["intended_position"],
            hand_force=person_ports["hand_force"],
            grip=person_ports["grip"],
            automation_level=kappa,
            common_frequency=oscillators.GetOutputPort("common_frequency"),
            tank_energy=controller.GetOutputPort("tank_energy"),
            tip_to_handle=_tip_to_handle_in_world(world, q_home),
            tank_capacity=task.tank.capacity,
            handle_axis=X_home.rotation().matrix()[:, 1],
            **({} if review_params is None else {"params": review_params}),
        )

    diagram = builder.Build()
    diagram.set_name("progressive_automation")
    systems.update(
        controller=controller,
        safety_monitor=safety,
        oscillators=oscillators,
        dmp=dmp,
        role_allocation=role,
        operator=operator,
    )
    return Simulation(
        scenario=scenario,
        diagram=diagram,
        world=world,
        systems=systems,
        loggers=loggers,
        learned_axes=axes,
        home_tool_position=p_home,
        home_learned_position=None if coords is None else np.zeros(m),
    )


def _check_approach(scenario: Scenario, p_home) -> None:
    """The force law's approach must reach the table from the home pose: the tool tip starts
    above the surface, within the travel guard's reach (the gap along the normal the force law
    presses on, pa_drake.feasibility.approach_gap)."""
    from pa_drake.feasibility import approach_gap

    fc = scenario.task.force_control
    gap = approach_gap(scenario, p_home)
    # The contact counts from f_n ≥ contact_threshold (2 N: ≈1 mm of compression).
    reach = fc.travel_limit - fc.travel_fade - 0.002
    if not 0.0 < gap <= reach:
        raise ValueError(
            f"table.height = {scenario.table.height!r} is out of range for force-controlled "
            f"wiping: the tool tip at the home pose is {gap * 1e3:.1f} mm above the surface; it "
            f"must start above it and within {reach * 1e3:.1f} mm (task.force_control."
            "travel_limit - travel_fade, less 2 mm for the sponge to feel the contact)"
        )


def _add_force_control(
    builder, scenario: Scenario, world, controller, sensed_force, log, normal_port, estimator
) -> dict:
    """The normal-force law (eqs. (26)–(27)) along the followed normal (``normal_port``, None:
    the table's), its logs, the contact ground truth and the table's motion (surface faults,
    tilts)."""
    task = scenario.task
    dt = task.time_step
    plant = world.plant
    # The normal axis has no stiffness; the impedance damps such an axis with d_p,min only. The
    # force law tops it up to the paper's constant d_p (D_d = d_p I in eq. (19)).
    imp = task.impedance
    normal_damping = max(0.0, imp.d_p - getattr(imp, "d_p_min", imp.d_p))
    force = builder.AddNamedSystem(
        "force_controller",
        NormalForceController(
            world.table_normal,
            params=task.force_control,
            time_step=dt,
            normal_damping=normal_damping,
        ),
    )
    builder.Connect(sensed_force, force.GetInputPort("external_force"))
    builder.Connect(controller.GetOutputPort("tool_position"), force.GetInputPort("tool_position"))
    builder.Connect(controller.GetOutputPort("tool_velocity"), force.GetInputPort("tool_velocity"))
    builder.Connect(
        force.GetOutputPort("force_feedforward"), controller.GetInputPort("force_feedforward")
    )
    if normal_port is not None:
        builder.Connect(normal_port, force.GetInputPort("normal"))
    if estimator is not None:
        builder.Connect(force.GetOutputPort("contact"), estimator.GetInputPort("in_contact"))
    for name in ("normal_force", "set_point", "force_feedforward", "integral", "contact", "travel"):
        log("force_integral" if name == "integral" else name, force.GetOutputPort(name))
    contact = builder.AddNamedSystem(
        "surface_contact_force",
        SurfaceContactForce(
            plant.GetCollisionGeometriesForBody(world.handle_body), world.table_geometry
        ),
    )
    builder.Connect(
        plant.get_contact_results_output_port(), contact.GetInputPort("contact_results")
    )
    log("surface_contact_force", contact.GetOutputPort("force"))
    systems = dict(force_controller=force, surface_contact_force=contact)
    if world.table_instance is not None and scenario.table.tilts:
        knots = table_tilt_angles(scenario.table)
        times = [knots[0][0]]
        angles = [knots[0][1:]]
        for t, ax, ay in knots[1:]:
            if t > times[-1]:
                times.append(t)
                angles.append((ax, ay))
            else:
                angles[-1] = (ax, ay)
        times.append(max(times[-1], scenario.duration) + 1.0)
        angles.append(angles[-1])
        samples = np.radians(np.array(angles).T)
        # A smooth step per tilt: cubic between the knots, at rest at each (θ̇ = 0).
        hold = PiecewisePolynomial.CubicHermite(times, samples, np.zeros_like(samples))
        source = builder.AddNamedSystem(
            "table_motion", TrajectorySource(hold, output_derivative_order=1)
        )
        builder.Connect(
            source.get_output_port(), plant.get_desired_state_input_port(world.table_instance)
        )
        log("table_position", plant.get_state_output_port(world.table_instance))
        systems["table_motion"] = source
    elif world.table_instance is not None:
        times, heights = [0.0], [0.0]
        for d in scenario.table.drops:
            for t, q in (
                (d.start, 0.0),
                (d.start + d.drop_time, -d.depth),
                (d.start + d.drop_time + d.duration, -d.depth),
                (d.end, 0.0),
            ):
                if t > times[-1]:
                    times.append(t)
                    heights.append(q)
        times.append(max(times[-1], scenario.duration) + 1.0)
        heights.append(0.0)
        samples = np.vstack([heights, np.zeros(len(heights))])
        source = builder.AddNamedSystem(
            "table_motion", TrajectorySource(PiecewisePolynomial.FirstOrderHold(times, samples))
        )
        builder.Connect(
            source.get_output_port(), plant.get_desired_state_input_port(world.table_instance)
        )
        log("table_position", plant.get_state_output_port(world.table_instance))
        systems["table_motion"] = source
    return systems


def _tip_to_handle_in_world(world, q) -> np.ndarray:
    """Constant offset from the tool tip to the handle point, world frame, at pose q [m]."""
    ctx = world.plant.CreateDefaultContext()
    world.plant.SetPositions(ctx, world.arm, q)
    X_WH = world.handle_body.EvalPoseInWorld(ctx)
    p_handle = X_WH.multiply(world.handle_point)
    return p_handle - world.tool_frame.CalcPoseInWorld(ctx).translation()


def collect_signals(sim: Simulation) -> dict:
    """All logged signals as arrays: ``time`` (K,), and each signal (K, dim); and the safety
    monitor's figures (pa_drake.safety.report_signals)."""
    ctx = sim.simulator.get_context()
    out = {}
    for name, logger in sim.loggers.items():
        log = logger.FindLog(ctx)
        if "time" not in out:
            out["time"] = log.sample_times().copy()
        out[name] = log.data().T.copy()
    out["learned_axes"] = np.asarray(sim.learned_axes)
    monitor = sim.systems.get("safety_monitor")
    if monitor is not None:
        out.update(report_signals(monitor.report(monitor.GetMyContextFromRoot(ctx))))
    return out
