"""External force estimate from the arm's joint torques, as the robot itself would see it.

The LWR4+ estimates the external joint torques from its joint torque sensors and its dynamic model;
the operator force F_h of the paper (§3) is that estimate mapped to Cartesian space. This module
does the same from the quantities a real controller has — joint positions, velocities and the
torques it commanded — without reading the simulator's applied forces:

    (E1)  τ_ext[k] = M(q[k−1]) (v[k] − v[k−1]) / Δt + C(q, v)v[k−1] − τ_g(q[k−1])
                     − τ_cmd[k−1] + D v[k]

((E1) is this module's own derivation, not a paper equation: the discrete-time inverse-dynamics
residual over the last period; D the joints' viscous
damping, which the plant applies implicitly), then

    (E2)  F_ext = argmin_F ‖Jᵀ F − τ_ext‖² + ρ²‖F‖²,   F = [n; f] at the tool tip, world frame

and a first-order low-pass filter with cut-off ``cutoff_frequency`` on f, standing for the filtering
of a torque-sensor estimate. The translational part f is the paper's F_h (operator plus contact
forces: during wiping the surface's friction shows in its in-plane components, as in Fig. 4e).

Kernels (compiled, :mod:`pa_drake.jit`): :func:`external_joint_torque` (E1),
:func:`cartesian_force` (E2), :func:`low_pass` and :func:`estimate_step`, which runs the three on
the *sample* of the previous period — [M, C v, τ_g, J at q[k−1], v[k−1], τ_cmd[k−1]], packed
into one vector by :func:`pack_sample` — and the velocity v[k] now. Two Drake systems use it, in
the same way (each tick: the estimate from the last sample, then the sample of this tick):

* :class:`ExternalForceEstimator`, a LeafSystem on its own (robot state and commanded torque in,
  F_h out), which evaluates M, C v, τ_g and J itself in a private plant context;
* :class:`pa_drake.control.impedance.TankImpedanceController` with
  ``estimate_external_force=True``, which evaluates them anyway (J and τ_g every tick) at the same
  state, and so gives the same ``external_force`` output, bit for bit, without repeating those
  queries (the diagram uses this one).
"""

import math

import numpy as np
import numpy.typing as npt
from pydrake.multibody.plant import MultibodyPlant
from pydrake.multibody.tree import Frame, JacobianWrtVariable, JointIndex, ModelInstanceIndex
from pydrake.systems.framework import LeafSystem

from pa_drake.jit import kernel

__all__ = [
    "ExternalForceEstimator",
    "cartesian_force",
    "default_joint_damping",
    "estimate_step",
    "external_joint_torque",
    "filter_coefficient",
    "low_pass",
    "pack_sample",
    "sample_size",
]

#: ρ of (E2), the damping of the least-squares inverse.
RHO = 1e-3


@kernel
def external_joint_torque(
    M: np.ndarray,
    bias: np.ndarray,
    gravity: np.ndarray,
    tau_cmd: np.ndarray,
    damping: np.ndarray,
    v_prev: np.ndarray,
    v_now: np.ndarray,
    dt: float,
) -> np.ndarray:
    """(E1): the external joint torque over one control period [N·m] (n-vector); M (n×n),
    C v, τ_g, τ_cmd, D, v[k−1], v[k] n-vectors, Δt in s."""
    n = v_now.shape[0]
    tau = np.empty(n)
    for i in range(n):
        acc = 0.0
        for j in range(n):
            acc += M[i, j] * ((v_now[j] - v_prev[j]) / dt)
        tau[i] = acc + bias[i] - gravity[i] - tau_cmd[i] + damping[i] * v_now[i]
    return tau


@kernel
def cartesian_force(J: np.ndarray, tau_ext: np.ndarray, rho: float = RHO) -> np.ndarray:
    """(E2): the damped least-squares wrench [n; f] (6-vector, N·m and N) with Jᵀ [n; f] ≈
    τ_ext, from (J Jᵀ + ρ² I) F = J τ_ext solved by Cholesky (J: 6×n)."""
    rows, n = J.shape
    A = np.empty((rows, rows))
    b = np.empty(rows)
    for i in range(rows):
        acc = 0.0
        for k in range(n):
            acc += J[i, k] * tau_ext[k]
        b[i] = acc
        for j in range(i + 1):
            acc = 0.0
            for k in range(n):
                acc += J[i, k] * J[j, k]
            A[i, j] = acc
        A[i, i] += rho * rho
    # A = L Lᵀ (lower triangle of A overwritten by L), then L y = b, Lᵀ F = y.
    for j in range(rows):
        d = A[j, j]
        for k in range(j):
            d -= A[j, k] * A[j, k]
        d = math.sqrt(d)
        A[j, j] = d
        for i in range(j + 1, rows):
            acc = A[i, j]
            for k in range(j):
                acc -= A[i, k] * A[j, k]
            A[i, j] = acc / d
    for i in range(rows):
        acc = b[i]
        for k in range(i):
            acc -= A[i, k] * b[k]
        b[i] = acc / A[i, i]
    for i in range(rows - 1, -1, -1):
        acc = b[i]
        for k in range(i + 1, rows):
            acc -= A[k, i] * b[k]
        b[i] = acc / A[i, i]
    return b


@kernel
def low_pass(previous: np.ndarray, sample: np.ndarray, alpha: float) -> np.ndarray:
    """First-order low-pass step y ← y + α (x − y), elementwise (a new array)."""
    out = np.empty(previous.shape[0])
    for i in range(previous.shape[0]):
        out[i] = previous[i] + alpha * (sample[i] - previous[i])
    return out


def filter_coefficient(time_step: float, cutoff_frequency: float) -> float:
    """α = Δt / (Δt + 1 / (2π f_c)) of the discrete first-order low-pass filter."""
    return time_step / (time_step + 1.0 / (2 * math.pi * cutoff_frequency))


def default_joint_damping(
    plant: MultibodyPlant,
    arm_instance: ModelInstanceIndex | None,
    velocity_indices: np.ndarray | None = None,
) -> np.ndarray:
    """The viscous damping D of the arm's joints (the plant's default joint damping), ordered as
    the arm's velocities (``velocity_indices`` selects them from the plant's when the plant has
    more than the arm)."""
    damping = np.zeros(plant.num_velocities())
    joints = (
        plant.GetJointIndices(arm_instance)
        if arm_instance is not None
        else [JointIndex(i) for i in range(plant.num_joints())]
    )
    for ji in joints:
        joint = plant.get_joint(ji)
        for k, d in enumerate(joint.default_damping_vector()):
            damping[joint.velocity_start() + k] = d
    return damping if velocity_indices is None else damping[velocity_indices]


def sample_size(n: int) -> int:
    """Length of a packed sample for n joints: M (n²), C v, τ_g (n each), J (6n), v, τ_cmd (n
    each) and a validity flag."""
    return n * n + 10 * n + 1


@kernel
def pack_sample(
    M: np.ndarray,
    bias: np.ndarray,
    gravity: np.ndarray,
    J: np.ndarray,
    v: np.ndarray,
    tau_cmd: np.ndarray,
    out: np.ndarray,
) -> None:
    """Write the sample [M, C v, τ_g, J, v, τ_cmd, 1] into ``out`` (M and J row by row)."""
    n = v.shape[0]
    k = 0
    for i in range(n):
        for j in range(n):
            out[k] = M[i, j]
            k += 1
    for i in range(n):
        out[k + i] = bias[i]
        out[k + n + i] = gravity[i]
    k += 2 * n
    for i in range(6):
        for j in range(n):
            out[k] = J[i, j]
            k += 1
    for i in range(n):
        out[k + i] = v[i]
        out[k + n + i] = tau_cmd[i]
    out[k + 2 * n] = 1.0


@kernel
def estimate_step(
    sample: np.ndarray,
    v_now: np.ndarray,
    damping: np.ndarray,
    dt: float,
    force_prev: np.ndarray,
    alpha: float,
) -> tuple[np.ndarray, np.ndarray]:
    """(E1)–(E2) and the low-pass filter over one period: ``sample`` from :func:`pack_sample`
    at k−1, ``v_now`` = v[k], ``force_prev`` the filtered f at k−1 (3-vector, N).

    Returns (τ_ext (n-vector, N·m), the filtered f (3-vector, N)).
    """
    n = v_now.shape[0]
    a = n * n
    M = sample[:a].copy().reshape((n, n))
    J = sample[a + 2 * n : a + 8 * n].copy().reshape((6, n))
    tau_ext = external_joint_torque(
        M,
        sample[a : a + n],
        sample[a + n : a + 2 * n],
        sample[a + 9 * n : a + 10 * n],
        damping,
        sample[a + 8 * n : a + 9 * n],
        v_now,
        dt,
    )
    wrench = cartesian_force(J, tau_ext, RHO)
    return tau_ext, low_pass(force_prev, wrench[3:], alpha)


class ExternalForceEstimator(LeafSystem):
    """Estimate F_h from joint measurements and commanded torques ((E1)–(E2) above).

    Discrete at ``time_step``. One period of delay: the estimate at step k describes the period
    [k−1, k].

    Input ports:
        robot_state: [q; v] of the arm (2n).
        joint_torque: the torques commanded to the arm's actuators (n) [N·m].
    Output ports:
        external_force: filtered translational force on the tool, world frame (3) [N].
        external_joint_torque: unfiltered τ_ext (n) [N·m].

    Inside the progressive-automation diagram the controller computes the same estimate
    (``TankImpedanceController(estimate_external_force=True)``); this system is the estimate on
    its own, for any controller.
    """

    def __init__(
        self,
        plant: MultibodyPlant,
        arm_instance: ModelInstanceIndex,
        frame: Frame,
        time_step: float = 1e-3,
        cutoff_frequency: float = 30.0,
        joint_damping: npt.ArrayLike | None = None,
    ) -> None:
        super().__init__()
        if not (time_step > 0):
            raise ValueError(f"time_step = {time_step!r} is out of range: must be > 0 s")
        if not (cutoff_frequency > 0 and math.isfinite(cutoff_frequency)):
            raise ValueError(
                f"cutoff_frequency = {cutoff_frequency!r} is out of range: must be > 0 Hz"
            )
        self._plant = plant
        self._arm = arm_instance
        self._frame = frame
        self._world = plant.world_frame()
        self._n = n = plant.num_velocities(arm_instance)
        # Other moving models (e.g. a movable table) are welded to the world through their own
        # joints: their coordinates do not enter the arm's dynamics, so the arm's rows and
        # columns of M, C v, τ_g and J are selected and the rest of the scratch state stays at
        # its default.
        self._full = plant.num_velocities() == n and plant.num_positions() == n
        self._vsel = None
        if not self._full:
            starts = sorted(
                plant.get_joint(j).velocity_start()
                for j in plant.GetJointIndices(arm_instance)
                if plant.get_joint(j).num_velocities() == 1
            )
            if len(starts) != n or plant.num_positions(arm_instance) != n:
                raise ValueError("ExternalForceEstimator expects an arm of 1-DoF joints")
            self._vsel = np.array(starts)
            self._vsel_ix = np.ix_(self._vsel, self._vsel)
        self._dt = time_step
        self._alpha = filter_coefficient(time_step, cutoff_frequency)
        if joint_damping is None:
            joint_damping = default_joint_damping(plant, arm_instance, self._vsel)
        self._damping = np.asarray(joint_damping, dtype=float)
        self._plant_context = plant.CreateDefaultContext()
        self._zero3 = np.zeros(3)

        self._state_in = self.DeclareVectorInputPort("robot_state", 2 * n)
        self._tau_in = self.DeclareVectorInputPort("joint_torque", n)
        # State groups: the sample of the last tick (pack_sample), τ_ext (n) and f (3); the
        # outputs are state output ports (no Python call to evaluate them).
        self._g_sample = self.DeclareDiscreteState(sample_size(n))
        self._g_tau_ext = self.DeclareDiscreteState(n)
        self._g_force = self.DeclareDiscreteState(3)
        self.DeclarePeriodicDiscreteUpdateEvent(time_step, 0.0, self._update)
        self.DeclareStateOutputPort("external_force", self._g_force)
        self.DeclareStateOutputPort("external_joint_torque", self._g_tau_ext)

    def _update(self, context, discrete_state):
        # The DiscreteValues handed to the handler start as a copy of the current state: the
        # previous sample is read from it before it is overwritten in place.
        n = self._n
        sample = discrete_state.get_mutable_value(self._g_sample)
        x = self._state_in.Eval(context)
        tau = self._tau_in.Eval(context)
        if not np.isfinite(x).all():
            sample[-1] = 0.0
            return
        if sample[-1] > 0.0:
            force = discrete_state.get_mutable_value(self._g_force)
            tau_ext, f = estimate_step(sample, x[n:], self._damping, self._dt, force, self._alpha)
            discrete_state.get_mutable_value(self._g_tau_ext)[:] = tau_ext
            force[:] = f
        if not np.isfinite(tau).all():
            sample[-1] = 0.0
            return
        plant, pc = self._plant, self._plant_context
        if self._full:
            plant.SetPositionsAndVelocities(pc, x)
        else:
            plant.SetPositionsAndVelocities(pc, self._arm, x)
        M = plant.CalcMassMatrix(pc)
        bias = plant.CalcBiasTerm(pc)
        grav = plant.CalcGravityGeneralizedForces(pc)
        J = plant.CalcJacobianSpatialVelocity(
            pc, JacobianWrtVariable.kV, self._frame, self._zero3, self._world, self._world
        )
        if not self._full:
            M, bias, grav = M[self._vsel_ix], bias[self._vsel], grav[self._vsel]
            J = J[:, self._vsel]
        pack_sample(M, bias, grav, J, x[n:], tau, sample)
