"""Shared closed-loop harness: the arm world, the tank impedance controller, and test signals."""

import dataclasses
from collections.abc import Callable

import numpy as np
import pytest
from pydrake.common.value import AbstractValue
from pydrake.multibody.math import SpatialForce
from pydrake.multibody.plant import ExternallyAppliedSpatialForce
from pydrake.multibody.tree import JacobianWrtVariable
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
            "spatial_forces",
            lambda: AbstractValue.Make([ExternallyAppliedSpatialForce()]),
            self._calc,
        )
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


def build_loop(
    *,
    stiffness=(0.0, 0.0, 0.0),
    force=None,
    desired_position=None,
    desired_velocity=(0.0, 0.0, 0.0),
    desired_acceleration=(0.0, 0.0, 0.0),
    force_feedforward=None,
    table_height=None,
    log_period=None,
    time_step=1e-3,
    q0=None,
    **controller_kwargs,
) -> Loop:
    """Arm at rest at ``q0`` (default HOME_Q) under a TankImpedanceController; every signal a
    constant or a f(t)."""
    builder = DiagramBuilder()
    world = add_arm_world(builder, time_step=time_step, table_height=table_height)
    controller = builder.AddSystem(
        TankImpedanceController(world, time_step=time_step, **controller_kwargs)
    )
    builder.Connect(world.state_output_port(), controller.GetInputPort("robot_state"))
    builder.Connect(controller.GetOutputPort("joint_torque"), world.actuation_input_port())
    home_tip = home_tool_pose(world).translation()
    if desired_position is None:
        desired_position = home_tip
    signals = {
        "desired_position": desired_position,
        "desired_velocity": desired_velocity,
        "desired_acceleration": desired_acceleration,
        "variable_stiffness": stiffness,
    }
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
        "fallback": LogVectorOutput(controller.GetOutputPort("fallback_active"), builder, period),
        "damping": LogVectorOutput(
            controller.GetOutputPort("translational_damping"), builder, period
        ),
    }
    if force is not None:
        fixed = None if callable(force) else np.asarray(force, float)
        fn = force if fixed is None else (lambda t: fixed)
        pusher = builder.AddSystem(HandleForce(world, fn))
        builder.Connect(
            pusher.GetOutputPort("spatial_forces"),
            world.plant.get_applied_spatial_force_input_port(),
        )
        logs["force"] = LogVectorOutput(pusher.GetOutputPort("force"), builder, period)
    diagram = builder.Build()
    simulator = Simulator(diagram)
    set_home_pose(
        world, world.plant.GetMyMutableContextFromRoot(simulator.get_mutable_context()), q0
    )
    simulator.Initialize()
    return Loop(world, controller, diagram, simulator, logs, home_tip)


@pytest.fixture
def loop_factory():
    """``build_loop`` as a fixture."""
    return build_loop


def tool_jacobian(world, context):
    """The 6×7 spatial Jacobian [ω; v] of tool_tip in world at ``context``."""
    plant = world.plant
    return plant.CalcJacobianSpatialVelocity(
        context,
        JacobianWrtVariable.kV,
        world.tool_frame,
        np.zeros(3),
        plant.world_frame(),
        plant.world_frame(),
    )


def energy_balance(
    loop, stiffness_fn, fixed=(0.0, 0.0, 0.0), desired_position=None, gravity_lag=False
):
    """Storage, supply, dissipation and the discretisation allowance along a logged run.

    V = ½ q̇ᵀ M q̇ + 2 k_rot (1 − |η̃|) + ½ p̃ᵀ K_f p̃ + p_t: eq (24) (with ẋ_d = 0, ½ṽᵀΛṽ plus the
    null-space kinetic energy, which starts at 0) and the conservative fixed springs; V_task is
    the same with ½ṽᵀΛṽ alone.
    Supply: Σ F_k · (p_handle(k+1) − p_handle(k)), the work of the zero-order-held operator force
    (= ∫ F_hᵀ ṽ dt at the tool tip).
    Dissipation: ∫ ṽᵀ D_x ṽ with D_x = diag(d_i/2, D_r) (eq 25; d_i the translational damping the
    controller applied, logged from its ``translational_damping`` port), plus the two dissipations
    outside (22): the joints' viscous damping (0.15 N·m·s/rad) and the null-space damping.
    Allowance: dt ∫ ṽᵀ K_d ṽ dt with the applied stiffness K_d = diag(β_r K_v + K_f, k_rot/2).

    ``desired_position`` (a function of t; default: the home tip, constant) is the p_d the fixed
    springs are measured from. The balance is exact only for a reference the controller is told
    is at rest (desired velocity and acceleration 0): then the variable spring's work on the arm
    is exactly what the tank pays, wherever p_d moves. A moving p_d with fixed springs on the
    same axis injects energy that this balance does not book.

    ``gravity_lag``: add to the allowance the work of the delayed gravity compensation,
    2 dt ∫ |q̇ᵀ (∂g/∂q) q̇| dt (the torque g(q) is computed from a state one to two periods old,
    so along a motion it misses ≈ (∂g/∂q) q̇ · 1.5 dt; the gravity "stiffness" ∂g/∂q is tens of
    N·m/rad). It matters when the springs are gated off (an empty tank, κ = 0), where the
    spring allowance vanishes: 10 N on the handle for 0.5 s with an empty tank and κ_y = 1
    exceeded the spring allowance alone by 0.16 mJ (residual 0.34 mJ); with this term the
    allowance over the run is 1.3 mJ.

    Timing of p_t: the controller books the work its forces did over a period once it has
    measured the displacement, at the next tick, so the tank level that matches the arm's state
    sampled at t_i is the one logged at t_{i+1} (``p_t`` returned is the logged one). Without the
    shift V shows a one-tick transient whenever a force jumps (a stiffness step onto an arm held
    away from p_d: +5.6 mJ for one sample, given back over the next ones).

    Returns (t, V, supply, dissipation, allowance, p_t, V_task), each sampled at the log.
    """
    world, controller = loop.world, loop.controller
    params = controller.params
    plant = world.plant
    t, X = loop.log("state")
    _, energy = loop.log("energy")
    _, beta = loop.log("beta")
    _, force = loop.log("force")
    _, d_trans = loop.log("damping")
    dt = t[1] - t[0]
    qd = np.array(controller.desired_quaternion)
    context = plant.CreateDefaultContext()
    n = len(t)
    V = np.empty(n)
    V_task = np.empty(n)
    handle = np.empty((n, 3))
    dissipation = np.empty(n)
    lag = np.empty(n)
    damping = np.array(
        [plant.GetJointByName(f"joint_{i}", world.arm).default_damping() for i in range(1, 8)]
    )
    booked = np.concatenate((energy[0, 1:], energy[0, -1:]))  # p_t matching the state at t_i
    for i in range(n):
        plant.SetPositionsAndVelocities(context, X[:, i])
        M = plant.CalcMassMatrix(context)
        J = tool_jacobian(world, context)
        v = X[7:, i]
        X_WT = world.tool_frame.CalcPoseInWorld(context)
        quat = X_WT.rotation().ToQuaternion().wxyz()
        p_d = loop.home_tip if desired_position is None else desired_position(t[i])
        e = X_WT.translation() - p_d
        V[i] = (
            0.5 * v @ M @ v
            + 2 * params.k_rot * (1 - abs(quat @ qd))
            + 0.5 * e @ (np.asarray(fixed) * e)
            + booked[i]
        )
        handle[i] = plant.CalcPointsPositions(
            context, world.handle_body.body_frame(), world.handle_point, plant.world_frame()
        ).ravel()
        twist = J @ v
        omega, vel = twist[:3], twist[3:]
        z = X_WT.rotation().matrix()[:, 2]
        D_r = params.d_r * (np.eye(3) - np.outer(z, z)) + params.d_roll * np.outer(z, z)
        X7 = np.linalg.solve(M, J.T)
        lam_twist = np.linalg.solve(J @ X7, twist)  # Λ ṽ
        v_null = v - X7 @ lam_twist
        V_task[i] = V[i] - 0.5 * v @ M @ v + 0.5 * twist @ lam_twist  # ½ṽᵀΛṽ instead
        dissipation[i] = (
            0.5 * vel @ (d_trans[:, i] * vel)
            + omega @ D_r @ omega
            + v @ (damping * v)
            + params.d_null * v_null @ v_null
        )
        k = beta[0, i] * stiffness_fn(t[i]) + np.asarray(fixed)
        lag[i] = vel @ (k * vel) + 0.5 * params.k_rot * omega @ omega
        if gravity_lag:
            h = 1e-6
            q = X[:7, i]
            plant.SetPositions(context, q + h * v)
            g_plus = plant.CalcGravityGeneralizedForces(context)
            plant.SetPositions(context, q - h * v)
            g_minus = plant.CalcGravityGeneralizedForces(context)
            lag[i] += 2.0 * abs(v @ (g_plus - g_minus)) / (2 * h)
    supply = np.concatenate(
        ([0.0], np.cumsum(np.einsum("ij,ij->i", force.T[:-1], np.diff(handle, axis=0))))
    )
    integrate = lambda y: np.concatenate(([0.0], np.cumsum(y[:-1]) * dt))  # noqa: E731
    return (t, V, supply, integrate(dissipation), dt * integrate(lag), energy[0], V_task)
