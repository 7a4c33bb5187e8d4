"""Variable-stiffness Cartesian impedance with an energy tank, paper §2.5 (eqs. (19)–(25)).

:class:`TankImpedanceController` realises, on the 7-DoF arm with gravity compensation, the
Cartesian impedance of eq. (19) without inertia reshaping (desired inertia = the arm's Λ_x):

    τ = g(q) + Jᵀ [Λ ẍ_d − D_d ṽ − K_d x̃ − F_f] + τ_null,        τ saturated to the joint limits

* x = tool_tip pose; J the 6×7 geometric Jacobian of tool_tip in world, rows [ω; v];
  Λ = (J M⁻¹ Jᵀ)⁻¹; ṽ = J q̇ − [0; ṗ_d]; x̃ = [ε_e; p − p_d] with ε_e the vector part of
  Q ⊗ Q_d⁻¹ (sign chosen so that its scalar part is ≥ 0); ẍ_d = [0; p̈_d] (constant orientation,
  ω_d = 0, as in the paper).
* K_d (eq. (20)): translation β_r K_v + K_f, with K_v = diag(variable_stiffness) routed through the
  energy tank and K_f = diag(fixed_stiffness) an ordinary, conservative spring (e.g. Z held at
  k_max in the planar task); rotation k_rot on ε_e (torque −k_rot ε_e, i.e. k_rot/2 per radian
  for small angles, with potential 2 k_rot (1 − |η̃|) = k_rot |Q − Q_d|² of eq. (24)).
* Task frame: with the ``surface_normal`` input connected, K_d, D_d and the engagement below are
  diagonal in the frame R(n) of :mod:`pa_drake.control.surface_frame` ((F1): the world turned by
  the smallest rotation taking ``normal_axis`` onto n) instead of the world's axes, and Q_d is the
  desired orientation turned by R(n), moved at most at ``orientation_rate`` and only while the
  tank can pay, the energy of the move booked in the tank (:func:`pa_drake.control.law.
  impedance_law`). Unconnected, R = I.
* Engagement of the reference. Per translational axis s_i = √(K_i/k_d) ∈ [0, 1] (K_i = K_v,i +
  K_f,i, capped at k_d): the axis is damped with d_i = d_p,min + (d_p − d_p,min) s_i and driven
  along s_i ṗ_d, s_i p̈_d. A stiff axis (κ = 1) gets exactly the paper's law; an axis the person
  guides with zero stiffness (κ = 0) is "passively guided" as the paper's §2.1 says — gravity
  compensation and light damping — instead of being pushed along the velocity and acceleration
  of a DMP that is still learning (with the full reference, the arm followed the DMP's p̈_d, the
  DMP learned the arm's acceleration back from eq. (18), and a 1-2 Hz ripple sustained itself:
  20-50 N against the person for 30 s after an intervention). Positive time-varying damping keeps
  eq. (25) with d_p/2 replaced by d_i/2, and the tank is charged with half the work the applied
  damping force actually took out (eq. (21); see "Energy tank" below). On rotation, d_r about
  the two axes normal to
  the tool axis and d_roll about it. The paper's D_d has one d_r; a single value cannot suit
  both the tilt inertia (≈ 0.13–0.21 kg·m² at the tool tip) and the roll inertia of joint 7
  and the tool (5.5e-4 kg·m²) at a 1 ms period. D_d stays positive definite, so eq. (25) holds with
  D_x = diag(d_p/2 I, D_r).
* F_f (eqs. (26)–(27)): the ``force_feedforward`` input enters the left side of eq. (19): the
  controller applies −F_f at the tool tip; F_f = [0, 0, f] with f > 0 presses the tool down with f
  newtons.
* τ_null = −N D_n Nᵀ q̇ (+ N K_n (q_0 − q) if a posture spring is configured, off by default: it
  is not passive without a tank), N = I − Jᵀ J#ᵀ, J# = M⁻¹ Jᵀ Λ: dynamically consistent, so it
  produces no task acceleration, and q̇ᵀ τ_null = −|Nᵀ q̇|²_{D_n} ≤ 0 (passive null space).
* The Coriolis feed-forward μ_x ẋ_d of docs/design.md §4 is not applied: Drake gives C(q, q̇) q̇ and
  J̇ q̇, not C and J̇ themselves, and evaluating them along ẋ_d would take two more bias-term
  evaluations and a Jacobian derivative per tick; the term is a fraction of a newton at these
  speeds (bounded in tests/test_impedance.py; docs/design.md §4).
* Refresh rate of the dynamics. M, Λ and N change slowly with q, so they are recomputed every
  ``dynamics_update_ticks`` ticks and kept in a state group, with S = D_n N Nᵀ; the Jacobian,
  pose and gravity are evaluated every tick. They enter only the null-space terms (the damping,
  and the posture spring if configured) and the Λ p̈_d feed-forward (docs/design.md §4).
  The null-space torque −S q̇ is passive for any N (S is positive semi-definite); a slightly old
  N only lets a little of that damping act on the task as well.

Energy tank (eq. (21), gates of :mod:`pa_drake.control.tank`): once per tick p_t pays the work that
the variable spring β_r K_v p̃ applied over the last period actually did on the arm, F_s · Δp with
Δp the measured tool displacement over that period, and receives half the work the damping force
took out, F_d · Δp (realised-work booking, :func:`~pa_drake.control.tank.tank_step_work`: the
force computed at tick k − 2 is the one that acted between the measurements k − 1 and k, so the
two last applied forces are kept in the state); β_r scales K_v.  Booking the sampled power
v = −p̃ᵀ K_v dp̃/dt instead (eq. (21) evaluated at the measurement) left a discrete-time energy
source in the tank's low band (docs/robustness.md).

Timing. The controller is discrete with period ``time_step`` (1 ms by default, the LWR's 1 kHz
research interface). At each tick it reads its inputs, computes the torque and stores it, with
the tank energy, β_r, the measured tool position and velocity and the fallback flag, in its
discrete state; every output port is one of those state groups. So the torque applied over a
period was computed from the measurement one period earlier: a one-tick (1 ms) delay, as on the
real arm's interface, and connecting ``tool_position`` back through learning systems into
``desired_position`` makes no algebraic loop. An initialization event fills the state from the
initial inputs (without advancing the tank), so the arm is gravity-compensated from t = 0.

Safe fallback. If any input (robot state, desired position/velocity/acceleration, stiffness or
feed-forward) is not finite, no impedance term is computed: the torque is gravity compensation
plus joint damping d_j = rate·M_jj(HOME_Q) (``ImpedanceParams.fallback_damping_rate``), or, when
the robot state itself is not finite, the last gravity torque computed from a finite state;
``fallback_active`` reads 1 and the tank is frozen. A nonzero ``safety_stop`` input (a breach of
the arm's limits, :mod:`pa_drake.safety`) selects the same fallback. With
``fallback_mode = "latch"`` (default) the controller stays in the fallback until its context
is reset.

External force estimate. With ``estimate_external_force=True`` (as in the diagram) the tick
also runs the estimate of :mod:`pa_drake.robot.force_estimate` ((E1)–(E2) there): it evaluates
M and C v at the state it has just set in its scratch context, keeps them with the Jacobian,
the gravity torque, v and the torque commanded over the period in one state group (the
*sample*), and at the next tick forms F_h from that sample and the new velocity. The
``external_force`` and ``external_joint_torque`` outputs are an ExternalForceEstimator's on
the same signals, bit for bit, without a second LeafSystem repeating the Jacobian, gravity and
mass-matrix queries.

The law is computed by the kernels of :mod:`pa_drake.control.law` and
:func:`pa_drake.control.tank.tank_step_work`; this system makes the Drake queries the law needs
(per tick: the state set in the scratch context, the Jacobian, the gravity torque and the tool
pose; every ``dynamics_update_ticks`` ticks M and one saddle-point inverse; with the estimate,
M and C v at every tick) and keeps the law's memory, with names
(:data:`pa_drake.control.law.MEMORY_FIELDS`, :data:`ImpedanceMemory`), and the refreshed
dynamics in its discrete state. A private plant context, made once in the constructor, is the
scratch space for the queries; it holds no controller memory (all of that is in the Context).
"""

import math
from typing import TYPE_CHECKING

import numpy as np
import numpy.typing as npt
from pydrake.common.containers import namedview
from pydrake.common.eigen_geometry import Quaternion
from pydrake.math import RotationMatrix
from pydrake.math import inv as _inv
from pydrake.multibody.plant import MultibodyPlant
from pydrake.multibody.tree import Frame, JacobianWrtVariable, ModelInstanceIndex
from pydrake.systems.framework import BasicVector, EventStatus, LeafSystem

from pa_drake.control.law import GAINS_FIELDS, MEMORY_FIELDS, impedance_law
from pa_drake.control.surface_frame import surface_rotation
from pa_drake.control.tank import tank_constants
from pa_drake.params import ImpedanceParams, TankParams
from pa_drake.robot.force_estimate import (
    default_joint_damping,
    estimate_step,
    filter_coefficient,
    pack_sample,
    sample_size,
)

if TYPE_CHECKING:
    from pa_drake.robot.plant import ArmWorld

__all__ = ["TankImpedanceController"]

# Tiny Tikhonov term: Λ = (J M⁻¹ Jᵀ + εI)⁻¹ (the eigenvalues of J M⁻¹ Jᵀ are ≈ 0.1–2000 at the
# home pose): invisible in regular poses, keeps Λ finite exactly at a singularity.
_LAMBDA_REGULARIZATION = 1e-9
# Returned by every event handler (EventStatus is copied into Drake by value).
_SUCCEEDED = EventStatus.Succeeded()
#: The law's memory with names (pa_drake.control.law.MEMORY_FIELDS).
ImpedanceMemory = namedview("ImpedanceMemory", MEMORY_FIELDS)
_FORCE_FIELDS = [f for f in MEMORY_FIELDS if "force" in f]
_FALLBACK = MEMORY_FIELDS.index("fallback")
_ENERGY = MEMORY_FIELDS.index("energy")
_BETA = MEMORY_FIELDS.index("beta")
_REFRESH = MEMORY_FIELDS.index("refresh_in")
_DAMPING_X, _DAMPING_Y, _DAMPING_Z = (MEMORY_FIELDS.index(f"damping_{c}") for c in "xyz")


class TankImpedanceController(LeafSystem):
    """Tank-based variable-stiffness Cartesian impedance controller of the LWR4+ (paper §2.5).

    Input ports:
        robot_state (14): q, v of the arm (``plant.get_state_output_port(arm)``).
        desired_position (3): p_d in world, m.
        desired_velocity (3): ṗ_d, m/s.
        desired_acceleration (3): p̈_d, m/s².
        variable_stiffness (3): diagonal of K_v, N/m, routed through the tank (β_r, eq. (20));
            negative entries are treated as 0, entries above ``max_stiffness`` are clamped.
        force_feedforward (3): F_f of eqs. (26)–(27), N; zero if not connected.
        surface_normal (3): n, the surface's outward unit normal in world; the translational
            stiffness and damping are diagonal in the task frame R(n) that turns the
            ``normal_axis`` onto n, and Q_d turns with it (the sponge flat on the surface).
            ``variable_stiffness`` and ``fixed_stiffness`` are then per task axis. Not connected:
            R = I (the world's axes).
        safety_stop (1): nonzero requests the safe fallback (a safety monitor's latched stop,
            :mod:`pa_drake.safety`); never stops if not connected.

    Output ports (each a discrete-state group, so none depends directly on an input):
        joint_torque (7): the torque command, saturated to the joint torque limits, N·m.
        tank_energy (1): p_t, J.
        stiffness_scale (1): β_r applied at the last tick (0 in the fallback).
        tool_position (3): measured tool_tip position in world at the last tick, m.
        tool_velocity (3): measured tool_tip translational velocity, m/s.
        tool_angular_velocity (3): measured angular velocity of the tool in world, rad/s.
        fallback_active (1): 1.0 while the safe fallback is in force, else 0.0.
    """

    def __init__(
        self,
        arm_world: "ArmWorld | None" = None,
        params: ImpedanceParams | None = None,
        tank: TankParams | None = None,
        time_step: float = 1e-3,
        fixed_stiffness: npt.ArrayLike = (0.0, 0.0, 0.0),
        desired_orientation: RotationMatrix | Quaternion | npt.ArrayLike | None = None,
        *,
        plant: MultibodyPlant | None = None,
        frame: Frame | None = None,
        model_instance: ModelInstanceIndex | None = None,
        torque_limits: npt.ArrayLike | None = None,
        posture: npt.ArrayLike | None = None,
        estimate_external_force: bool = False,
        force_cutoff_frequency: float = 30.0,
        joint_damping: npt.ArrayLike | None = None,
        normal_axis: int | None = None,
    ) -> None:
        """
        Args:
            arm_world: an :class:`pa_drake.robot.plant.ArmWorld`; or give ``plant`` and
                ``frame`` (and ``model_instance`` when the plant has more than the arm).
            params: impedance gains (default :class:`ImpedanceParams`).
            tank: energy tank parameters (default :class:`TankParams`).
            time_step: control period, s.
            fixed_stiffness: constant translational stiffness per axis (N/m), not routed through
                the tank, e.g. [0, 0, k_max] for Z held stiff, [0, 0, 0] for a force-controlled Z.
            desired_orientation: Q_d as a RotationMatrix, a Quaternion or (w, x, y, z);
                default: the tool_tip orientation at HOME_Q.
            plant, frame, model_instance: the plant, the controlled frame and the arm's model
                instance when ``arm_world`` is not given.
            torque_limits: joint torque limits (7), N·m; default: the arm_world's, else the
                plant's actuator effort limits.
            posture: q_0 of the optional null-space posture spring (default HOME_Q).
            estimate_external_force: also estimate F_h from the joint torques
                (:mod:`pa_drake.robot.force_estimate`, (E1)–(E2) there) and give it on the
                ``external_force`` and ``external_joint_torque`` outputs: the same estimate as
                an :class:`~pa_drake.robot.force_estimate.ExternalForceEstimator` fed with this
                controller's ``robot_state`` and ``joint_torque``, bit for bit, but reusing the
                Jacobian, gravity and configuration this tick evaluates anyway.
            force_cutoff_frequency: cut-off of the estimate's low-pass filter, Hz.
            joint_damping: the joints' viscous damping D for the estimate (default: the
                plant's joint damping).
            normal_axis: with a ``surface_normal`` input, the world axis (0, 1, 2) that the
                task frame turns onto the surface normal n ((F1) of
                :mod:`pa_drake.control.surface_frame`): the stiffness and damping are then
                diagonal in that frame and Q_d is the desired orientation turned with it.
        """
        super().__init__()
        from pa_drake.robot.plant import HOME_Q, NUM_JOINTS

        if arm_world is not None:
            plant = arm_world.plant
            frame = arm_world.tool_frame
            model_instance = arm_world.arm
            if torque_limits is None:
                torque_limits = arm_world.torque_limits
        if plant is None or frame is None:
            raise ValueError("give arm_world, or plant and frame")
        self._params = (params or ImpedanceParams()).validate()
        self._tank_params = (tank or TankParams()).validate()
        if not time_step > 0:
            raise ValueError(f"time_step = {time_step!r} must be > 0")
        self._dt = float(time_step)
        n = (
            plant.num_velocities()
            if model_instance is None
            else plant.num_velocities(model_instance)
        )
        if n != NUM_JOINTS:
            raise ValueError(f"the arm must have {NUM_JOINTS} joints, the model has {n}")
        self._n = n

        # The arm's coordinates inside the plant.
        if plant.num_positions() == n and plant.num_velocities() == n:
            self._full = True
            self._vsel = None
        else:
            if model_instance is None:
                raise ValueError(f"the plant has more than the arm's {n} DoF: give model_instance")
            if (
                plant.num_positions(model_instance) != n
                or plant.num_velocities(model_instance) != n
            ):
                raise ValueError(f"the model instance must have {n} positions and velocities")
            self._full = False
            starts = []
            for j in plant.GetJointIndices(model_instance):
                joint = plant.get_joint(j)
                if joint.num_velocities() == 1:
                    starts.append(joint.velocity_start())
            self._vsel = np.array(sorted(starts))
            self._vsel_ix = np.ix_(self._vsel, self._vsel)
        self._plant = plant
        self._instance = model_instance
        self._frame = frame
        self._world = plant.world_frame()
        self._plant_context = plant.CreateDefaultContext()

        if torque_limits is None:
            if model_instance is None:
                indices = plant.GetJointActuatorIndices()
            else:
                indices = plant.GetJointActuatorIndices(model_instance)
            torque_limits = [plant.get_joint_actuator(i).effort_limit() for i in indices]
        self._tau_max = np.asarray(torque_limits, dtype=float).reshape(n).copy()
        if not np.all(np.isfinite(self._tau_max)) or np.any(self._tau_max <= 0):
            raise ValueError(f"torque limits must be finite and > 0, got {self._tau_max}")
        self._tau_min = -self._tau_max

        kf = np.asarray(fixed_stiffness, dtype=float).reshape(3)
        if not np.all(np.isfinite(kf)) or np.any(kf < 0):
            raise ValueError(f"fixed_stiffness must be finite and >= 0, got {kf}")
        self._fixed_stiffness = tuple(float(min(k, self._params.max_stiffness)) for k in kf)

        q_home = np.asarray(HOME_Q, dtype=float)
        self._posture = (
            q_home.copy() if posture is None else np.asarray(posture, dtype=float).reshape(n).copy()
        )

        # Q_d as (w, x, y, z), and the fallback's joint damping, both from the home pose.
        self._set_arm_positions(q_home)
        if desired_orientation is None:
            desired_orientation = frame.CalcPoseInWorld(self._plant_context).rotation()
        self._qd = self._quaternion_tuple(desired_orientation)
        m_home = self._mass_matrix()
        self._fallback_damping = self._params.fallback_damping_rate * np.diag(m_home).copy()

        # Constants in plain floats for the tick.
        p = self._params
        self._k_rot = float(p.k_rot)
        self._d_p = float(p.d_p)
        self._d_p_min = min(float(p.d_p_min), self._d_p)
        self._k_d = float(p.damping_reference_stiffness)
        self._d_r = float(p.d_r)
        self._d_roll = float(p.d_roll)
        self._d_null = float(p.d_null)
        self._k_null = float(p.k_null)
        self._k_cap = float(p.max_stiffness)
        self._latch = p.fallback_mode == "latch"
        self._decimation = int(p.dynamics_update_ticks)
        self._tank = tank_constants(self._tank_params)
        self._zero3 = np.zeros(3)
        gains = dict(
            max_stiffness=self._k_cap,
            reference_stiffness=self._k_d,
            d_p_min=self._d_p_min,
            d_p=self._d_p,
            k_rot=self._k_rot,
            d_r=self._d_r,
            d_roll=self._d_roll,
            k_null=self._k_null,
            time_step=self._dt,
            orientation_rate=float(p.orientation_rate),
        )
        self._gains = np.array([gains[name] for name in GAINS_FIELDS])
        self._kf = np.array(self._fixed_stiffness)
        self._qd_array = np.array(self._qd)
        # Scratch matrix [[M, Jᵀ], [J, −εI]] (overwritten each tick, holds no memory).
        self._kkt = np.zeros((n + 6, n + 6))
        self._kkt[n:, n:] = -_LAMBDA_REGULARIZATION * np.eye(6)

        # Ports.
        self._in_state = self.DeclareVectorInputPort("robot_state", 2 * n)
        self._in_pd = self.DeclareVectorInputPort("desired_position", 3)
        self._in_vd = self.DeclareVectorInputPort("desired_velocity", 3)
        self._in_ad = self.DeclareVectorInputPort("desired_acceleration", 3)
        self._in_kv = self.DeclareVectorInputPort("variable_stiffness", 3)
        self._in_ff = self.DeclareVectorInputPort("force_feedforward", 3)
        # A safety monitor's stop request (pa_drake.safety); unconnected: never stops.
        self._in_stop = self.DeclareVectorInputPort("safety_stop", 1)
        # The surface normal the task frame follows; unconnected: the world frame (R = I).
        self._in_normal = self.DeclareVectorInputPort("surface_normal", 3)
        if normal_axis is not None and normal_axis not in (0, 1, 2):
            raise ValueError(f"normal_axis = {normal_axis!r} is invalid: must be 0, 1 or 2")
        self._normal_axis = 2 if normal_axis is None else int(normal_axis)
        self._identity = np.eye(3)
        self._R_d = RotationMatrix(Quaternion(np.array(self._qd)))

        self._g_tau = self.DeclareDiscreteState(n)
        self._g_energy = self.DeclareDiscreteState(
            BasicVector([float(self._tank_params.initial_energy)])
        )
        self._g_beta = self.DeclareDiscreteState(BasicVector([1.0]))
        self._g_pos = self.DeclareDiscreteState(3)
        self._g_vel = self.DeclareDiscreteState(3)
        self._g_omega = self.DeclareDiscreteState(3)
        self._g_fallback = self.DeclareDiscreteState(1)
        self._g_damping = self.DeclareDiscreteState(BasicVector([self._d_p] * 3))
        # The law's memory (pa_drake.control.law.MEMORY_FIELDS), read once per tick (the tick
        # reads none of the output groups above but joint_torque, which the force estimate
        # needs): the tick rewrites tank_energy, stiffness_scale and translational_damping only
        # when their value changed (a discrete update starts from a copy of the state).
        memory = ImpedanceMemory(np.zeros(len(MEMORY_FIELDS)))
        memory.energy = self._tank_params.initial_energy
        memory.beta = 1.0
        memory.damping_x = memory.damping_y = memory.damping_z = self._d_p
        memory.desired_w, memory.desired_x, memory.desired_y, memory.desired_z = self._qd
        self._g_mem = self.DeclareDiscreteState(BasicVector(memory[:]))
        # Dynamics refreshed every `dynamics_update_ticks`: S = D_n N Nᵀ (n×n), the columns of
        # Λ that multiply [0; p̈_d] (6×3), the gravity torque g(q) (n; the fallback holds it
        # when the state itself is not finite), and N (n×n) if the posture spring is on.
        self._g_null_damping = self.DeclareDiscreteState(n * n)
        self._g_lambda = self.DeclareDiscreteState(18)
        self._g_holding = self.DeclareDiscreteState(n)
        self._g_null = self.DeclareDiscreteState(n * n if self._k_null > 0.0 else 1)

        self.DeclareStateOutputPort("joint_torque", self._g_tau)
        self.DeclareStateOutputPort("tank_energy", self._g_energy)
        self.DeclareStateOutputPort("stiffness_scale", self._g_beta)
        self.DeclareStateOutputPort("tool_position", self._g_pos)
        self.DeclareStateOutputPort("tool_velocity", self._g_vel)
        self.DeclareStateOutputPort("tool_angular_velocity", self._g_omega)
        self.DeclareStateOutputPort("fallback_active", self._g_fallback)
        self.DeclareStateOutputPort("translational_damping", self._g_damping)

        # External force estimate (pa_drake.robot.force_estimate): the sample of the last period
        # [M, C v, τ_g, J, v, τ_cmd, valid] (packed by pack_sample), f (3) and τ_ext (n).
        self._estimate = bool(estimate_external_force)
        if self._estimate:
            if not (force_cutoff_frequency > 0 and math.isfinite(force_cutoff_frequency)):
                raise ValueError(
                    f"force_cutoff_frequency = {force_cutoff_frequency!r} is out "
                    "of range: must be > 0 Hz"
                )
            self._est_alpha = filter_coefficient(self._dt, force_cutoff_frequency)
            if joint_damping is None:
                joint_damping = default_joint_damping(plant, model_instance, self._vsel)
            self._est_damping = np.asarray(joint_damping, dtype=float).reshape(n).copy()
            # How Drake lays out M and J here (flattened and restored in the same order).
            self._g_sample = self.DeclareDiscreteState(sample_size(n))
            self._g_force = self.DeclareDiscreteState(3)
            self._g_tau_ext = self.DeclareDiscreteState(n)
            self.DeclareStateOutputPort("external_force", self._g_force)
            self.DeclareStateOutputPort("external_joint_torque", self._g_tau_ext)

        self.DeclarePeriodicDiscreteUpdateEvent(self._dt, 0.0, self._tick)
        self.DeclareInitializationDiscreteUpdateEvent(self._on_initialize)

    # ------------------------------------------------------------------------------------------
    # Introspection (read-only)

    @property
    def params(self) -> ImpedanceParams:
        return self._params

    @property
    def tank_params(self) -> TankParams:
        return self._tank_params

    @property
    def time_step(self) -> float:
        return self._dt

    @property
    def fixed_stiffness(self) -> tuple[float, float, float]:
        return self._fixed_stiffness

    @property
    def desired_quaternion(self) -> tuple[float, float, float, float]:
        """Q_d as (w, x, y, z)."""
        return self._qd

    @property
    def torque_limits(self) -> np.ndarray:
        return self._tau_max.copy()

    @property
    def fallback_damping(self) -> np.ndarray:
        """Joint damping of the safe fallback, N·m·s/rad."""
        return self._fallback_damping.copy()

    # ------------------------------------------------------------------------------------------
    # Helpers

    @staticmethod
    def _quaternion_tuple(orientation) -> tuple[float, float, float, float]:
        if isinstance(orientation, RotationMatrix):
            q = orientation.ToQuaternion().wxyz()
        elif isinstance(orientation, Quaternion):
            q = orientation.wxyz()
        else:
            q = np.asarray(orientation, dtype=float).reshape(4)
        norm = float(np.linalg.norm(q))
        if not math.isfinite(norm) or norm < 1e-9:
            raise ValueError(f"desired_orientation must be a finite rotation, got {orientation}")
        return tuple(float(c) / norm for c in q)

    def _set_arm_positions(self, q):
        if self._full:
            self._plant.SetPositions(self._plant_context, q)
        else:
            self._plant.SetPositions(self._plant_context, self._instance, q)

    def _mass_matrix(self):
        m = self._plant.CalcMassMatrix(self._plant_context)
        return m if self._full else m[self._vsel_ix]

    def _jacobian(self):
        J = self._plant.CalcJacobianSpatialVelocity(
            self._plant_context,
            JacobianWrtVariable.kV,
            self._frame,
            self._zero3,
            self._world,
            self._world,
        )
        return J if self._full else J[:, self._vsel]

    def _bias(self):
        c = self._plant.CalcBiasTerm(self._plant_context)
        return c if self._full else c[self._vsel]

    def _gravity_torque(self):
        """g(q): the torque that holds the arm against gravity (= −τ_g of Drake)."""
        tau_g = self._plant.CalcGravityGeneralizedForces(self._plant_context)
        return -(tau_g if self._full else tau_g[self._vsel])

    # ------------------------------------------------------------------------------------------
    # Events

    def _on_initialize(self, context, discrete_state):
        return self._tick(context, discrete_state, False)

    def _tick(self, context, ds, integrate=True):
        """The periodic update (``integrate``: advance the tank; False at initialization)."""
        # The inputs (3-vectors entry by entry: cheaper than a numpy view of each), the Drake
        # queries the law needs, then one call of the law (pa_drake.control.law), which writes
        # the torque, the tool velocity and the memory into the new state.
        x = self._in_state.EvalBasicVector(context).value()
        u = self._in_pd.EvalBasicVector(context)
        pdx, pdy, pdz = u.GetAtIndex(0), u.GetAtIndex(1), u.GetAtIndex(2)
        u = self._in_vd.EvalBasicVector(context)
        vdx, vdy, vdz = u.GetAtIndex(0), u.GetAtIndex(1), u.GetAtIndex(2)
        u = self._in_ad.EvalBasicVector(context)
        adx, ady, adz = u.GetAtIndex(0), u.GetAtIndex(1), u.GetAtIndex(2)
        u = self._in_kv.EvalBasicVector(context)
        kvx, kvy, kvz = u.GetAtIndex(0), u.GetAtIndex(1), u.GetAtIndex(2)
        if self._in_ff.HasValue(context):
            u = self._in_ff.EvalBasicVector(context)
            ffx, ffy, ffz = u.GetAtIndex(0), u.GetAtIndex(1), u.GetAtIndex(2)
        else:
            ffx = ffy = ffz = 0.0
        frame, q_d = self._identity, self._qd_array
        normal_sum = 0.0
        if self._in_normal.HasValue(context):
            normal = self._in_normal.Eval(context)
            normal_sum = float(normal.sum())
            if math.isfinite(normal_sum):
                frame, q_d = self._surface_frame(normal)
                if frame is None:
                    normal_sum = math.nan
        # One sum: finite iff every entry is (inf − inf and nan stay non-finite).
        state_sum = sum(x.tolist())
        total = state_sum + (pdx + pdy + pdz) + (vdx + vdy + vdz) + (adx + ady + adz)
        total += (kvx + kvy + kvz) + (ffx + ffy + ffz) + normal_sum
        # The new state starts as a copy of the current one: the memory is read from it and
        # rewritten in place.
        mem = ds.get_mutable_value(self._g_mem)
        in_fallback = mem[_FALLBACK] != 0.0
        estimate = self._estimate and integrate
        if estimate:
            self._estimate_force(context, ds, x, math.isfinite(state_sum))
        stop = (
            self._in_stop.HasValue(context)
            and self._in_stop.EvalBasicVector(context).GetAtIndex(0) != 0.0
        )
        if not math.isfinite(total) or (self._latch and in_fallback) or stop:
            self._fallback(context, ds, x, mem, estimate)
            return _SUCCEEDED

        plant = self._plant
        pc = self._plant_context
        if self._full:
            plant.SetPositionsAndVelocities(pc, x)
            J = plant.CalcJacobianSpatialVelocity(
                pc, JacobianWrtVariable.kV, self._frame, self._zero3, self._world, self._world
            )
            g = plant.CalcGravityGeneralizedForces(pc)
        else:
            plant.SetPositionsAndVelocities(pc, self._instance, x)
            J = plant.CalcJacobianSpatialVelocity(
                pc, JacobianWrtVariable.kV, self._frame, self._zero3, self._world, self._world
            )[:, self._vsel]
            g = plant.CalcGravityGeneralizedForces(pc)[self._vsel]
        X = self._frame.CalcPoseInWorld(pc)
        p = X.translation()

        # Dynamics: S, Λ and N, refreshed every `dynamics_update_ticks` ticks and kept in their
        # state groups. The estimate needs M at every tick (and C v): both at this state.
        M = self._mass_matrix() if estimate else None
        refresh_in = mem[_REFRESH]
        if refresh_in <= 0.0 or not integrate:
            null_damping, lam, null_space = self._refresh_dynamics(ds, J, g, M)
            refresh_in = float(self._decimation)
        else:
            null_damping = ds.get_mutable_value(self._g_null_damping)
            lam = ds.get_mutable_value(self._g_lambda) if adx or ady or adz else null_damping
            null_space = ds.get_mutable_value(self._g_null) if self._k_null > 0.0 else lam
        torque = ds.get_mutable_value(self._g_tau)
        if estimate:  # the sample of this period (τ: the one applied over it), for the next tick
            pack_sample(
                M,
                self._bias(),
                g,
                J,
                x[self._n :],
                torque,
                ds.get_mutable_value(self._g_sample),
            )
        energy, beta = mem[_ENERGY], mem[_BETA]
        d_x, d_y, d_z = mem[_DAMPING_X], mem[_DAMPING_Y], mem[_DAMPING_Z]
        new_energy, new_beta, new_dx, new_dy, new_dz = impedance_law(
            J,
            x,
            g,
            p,
            X.rotation().ToQuaternion().wxyz(),
            pdx,
            pdy,
            pdz,
            vdx,
            vdy,
            vdz,
            adx,
            ady,
            adz,
            kvx,
            kvy,
            kvz,
            ffx,
            ffy,
            ffz,
            mem,
            torque,
            ds.get_mutable_value(self._g_vel),
            ds.get_mutable_value(self._g_omega),
            lam,
            null_damping,
            null_space,
            self._posture,
            self._tau_max,
            self._kf,
            q_d,
            frame,
            self._gains,
            self._tank,
            integrate,
            refresh_in,
        )
        if not math.isfinite(torque.sum()):
            # Finite inputs, a non-finite law (an overflow): the safe fallback instead.
            self._fallback(context, ds, x, mem, estimate)
            return _SUCCEEDED
        # The output groups that are copies of the memory: rewritten when they changed.
        if new_energy != energy:
            ds.get_mutable_vector(self._g_energy).SetAtIndex(0, new_energy)
        if new_beta != beta:
            ds.get_mutable_vector(self._g_beta).SetAtIndex(0, new_beta)
        ds.set_value(self._g_pos, p)
        if new_dx != d_x or new_dy != d_y or new_dz != d_z:
            damping = ds.get_mutable_vector(self._g_damping)
            damping.SetAtIndex(0, new_dx)
            damping.SetAtIndex(1, new_dy)
            damping.SetAtIndex(2, new_dz)
        if in_fallback:
            ds.get_mutable_vector(self._g_fallback).SetAtIndex(0, 0.0)
        return _SUCCEEDED

    def _surface_frame(self, normal):
        """(R, Q_d): the task frame R(n) of :func:`pa_drake.control.surface_frame.
        surface_rotation` and the desired orientation turned with it, R(n) Q_d,home as
        (w, x, y, z); (None, None) for a normal opposite the guessed axis."""
        try:
            R = surface_rotation(self._normal_axis, normal)
        except ValueError:
            return None, None
        q = (RotationMatrix(R) @ self._R_d).ToQuaternion().wxyz()
        return R, q

    def _estimate_force(self, context, ds, x, finite):
        """F_h over the last period from the sample stored at the previous tick and v now
        (:func:`pa_drake.robot.force_estimate.estimate_step`); no estimate after a tick with a
        non-finite state, or on the first tick."""
        sample = context.get_discrete_state(self._g_sample).value()
        if sample[-1] > 0.0 and finite:
            tau_ext, f = estimate_step(
                sample,
                x[self._n :],
                self._est_damping,
                self._dt,
                context.get_discrete_state(self._g_force).value(),
                self._est_alpha,
            )
            ds.set_value(self._g_tau_ext, tau_ext)
            ds.set_value(self._g_force, f)

    def _refresh_dynamics(self, ds, J, g, M=None):
        """S = D_n N Nᵀ, Λ[:, 3:] and N at the configuration in the scratch context (``J`` its
        Jacobian, ``g`` Drake's gravity generalized force τ_g = −g(q), ``M`` its mass matrix if
        already evaluated), written to their state groups with g(q); returns (S, Λ[:, 3:], N)
        flattened (N: the group's content when the posture spring is off).

        One inverse of the saddle-point matrix [[M, Jᵀ], [J, −εI]]: its top-left block is
        P = M⁻¹ − J# J M⁻¹ = Nᵀ M⁻¹, so N = M P, and its bottom-right block is −Λ.
        """
        n = self._n
        if M is None:
            M = self._mass_matrix()
        kkt = self._kkt
        kkt[:n, :n] = M
        kkt[:n, n:] = J.T
        kkt[n:, :n] = J
        inverse = _inv(kkt)
        N = M.dot(inverse[:n, :n])
        null_damping = (self._d_null * N).dot(N.T).ravel()
        lam = (-inverse[n:, n + 3 :]).ravel()
        ds.set_value(self._g_null_damping, null_damping)
        ds.set_value(self._g_lambda, lam)
        ds.set_value(self._g_holding, -g)
        if self._k_null > 0.0:
            null_space = N.ravel()
            ds.set_value(self._g_null, null_space)
        else:
            null_space = ds.get_mutable_value(self._g_null)
        return null_damping, lam, null_space

    def _fallback(self, context, ds, x, mem, estimate=False):
        """Gravity compensation plus joint damping; never lets a non-finite value through."""
        n = self._n
        memory = ImpedanceMemory(mem)  # the new state's memory, rewritten in place
        q = x[:n]
        if math.isfinite(q.sum()):
            v = x[n:]
            v = np.where(np.isfinite(v), v, 0.0)
            pc = self._plant_context
            xv = np.concatenate((q, v))
            if self._full:
                self._plant.SetPositionsAndVelocities(pc, xv)
            else:
                self._plant.SetPositionsAndVelocities(pc, self._instance, xv)
            gravity = self._gravity_torque()
            tau = gravity - self._fallback_damping * v
            ds.set_value(self._g_holding, gravity)
            X = self._frame.CalcPoseInWorld(pc)
            J = self._plant.CalcJacobianSpatialVelocity(
                pc, JacobianWrtVariable.kV, self._frame, self._zero3, self._world, self._world
            )
            if not self._full:
                J = J[:, self._vsel]
            p = X.translation()
            ds.get_mutable_vector(self._g_pos).SetFromVector(p)
            memory.tool_position_x, memory.tool_position_y, memory.tool_position_z = p.tolist()
            twist = J @ v  # [ω; ṗ]
            ds.get_mutable_vector(self._g_omega).SetFromVector(twist[:3])
            ds.get_mutable_vector(self._g_vel).SetFromVector(twist[3:])
        else:
            # No usable configuration: hold the gravity torque of the last finite state.
            tau = context.get_discrete_state(self._g_holding).value()
        if estimate:
            # The estimate's sample of this period (as an ExternalForceEstimator would keep it).
            if math.isfinite(x.sum()):
                pack_sample(
                    self._mass_matrix(),
                    self._bias(),
                    -gravity,
                    self._jacobian(),
                    v,
                    context.get_discrete_state(self._g_tau).value(),
                    ds.get_mutable_value(self._g_sample),
                )
            else:
                ds.get_mutable_value(self._g_sample)[-1] = 0.0
        tau = np.clip(tau, self._tau_min, self._tau_max)
        ds.get_mutable_vector(self._g_tau).SetFromVector(tau)
        ds.get_mutable_vector(self._g_beta).SetAtIndex(0, 0.0)
        ds.get_mutable_vector(self._g_fallback).SetAtIndex(0, 1.0)
        for name in _FORCE_FIELDS:  # no impedance force acts
            setattr(memory, name, 0.0)
        memory.fallback, memory.beta = 1.0, 0.0
        memory.refresh_in = 0.0  # on resuming, the dynamics are refreshed at once
