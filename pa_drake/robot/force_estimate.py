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

Numerical core: :func:`external_joint_torque` (E1), :func:`cartesian_force` (E2),
:func:`low_pass` and :func:`estimate_step`, which runs the three on the *sample* of the previous
period — [M, C v, τ_g, J at q[k−1], v[k−1], τ_cmd[k−1]], packed into one vector by
:func:`pack_sample` — and the velocity v[k] now. Two Drake systems use it:

* :class:`ExternalForceEstimator`, a LeafSystem on its own (robot state and commanded torque in,
  F_h out), which evaluates M, C v, τ_g and J itself in a private plant context;
* :class:`pa_drake.control.impedance.TankImpedanceController` with
  ``estimate_external_force=True``, which evaluates them anyway (J and τ_g every tick) at the same
  state, and so gives the same ``external_force`` output, bit for bit, without repeating those
  queries (the diagram uses this one).
"""

import functools
import math

import numpy as np
from pydrake.multibody.tree import JacobianWrtVariable, JointIndex
from pydrake.systems.framework import LeafSystem

try:  # The gufuncs behind np.linalg.solve: the same LAPACK call without its Python wrapper.
    from numpy.linalg import _umath_linalg as _lapack

    def _solve(a, b):
        return _lapack.solve1(a, b, signature="dd->d")
except (ImportError, AttributeError):  # pragma: no cover
    _solve = np.linalg.solve

__all__ = [
    "ExternalForceEstimator",
    "cartesian_force",
    "default_joint_damping",
    "estimate_step",
    "external_joint_torque",
    "filter_coefficient",
    "low_pass",
    "memory_order",
    "pack_sample",
    "sample_size",
]


def external_joint_torque(M, bias, gravity, tau_cmd, damping, v_prev, v_now, dt):
    """(E1): the external joint torque over one control period [N·m]."""
    return M.dot((v_now - v_prev) / dt) + bias - gravity - tau_cmd + damping * v_now


def cartesian_force(J, tau_ext, rho=1e-3):
    """(E2): damped least-squares wrench [n; f] with Jᵀ [n; f] ≈ τ_ext."""
    A = J.dot(J.T)
    A += _damping_matrix(A.shape[0], rho)  # ρ² on the diagonal (+ 0 elsewhere: exact)
    return _solve(A, J.dot(tau_ext))


@functools.lru_cache(maxsize=8)
def _damping_matrix(n: int, rho: float) -> np.ndarray:
    m = np.zeros((n, n))
    m.flat[:: n + 1] = rho * rho
    m.flags.writeable = False
    return m


def low_pass(previous, sample, alpha):
    """First-order low-pass step y ← y + α (x − y) on sequences of floats (a new list)."""
    return [y + alpha * (x - y) for y, x in zip(previous, sample, strict=False)]


def filter_coefficient(time_step: float, cutoff_frequency: float) -> float:
    """α = Δt / (Δt + 1 / (2π f_c)) of the discrete first-order low-pass filter."""
    return time_step / (time_step + 1.0 / (2 * math.pi * cutoff_frequency))


def default_joint_damping(plant, arm_instance, velocity_indices=None) -> np.ndarray:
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


def pack_sample(M, bias, gravity, J, v, tau_cmd, m_order="F", j_order="F") -> np.ndarray:
    """One vector [M, C v, τ_g, J, v, τ_cmd, 1] (M and J flattened in their memory order
    ``m_order``/``j_order``, so that :func:`estimate_step` computes with the very same arrays)."""
    return np.concatenate((M.ravel(m_order), bias, gravity, J.ravel(j_order), v, tau_cmd, (1.0,)))


def estimate_step(sample, v_now, damping, dt, force_prev, alpha, m_order="F", j_order="F"):
    """(E1)–(E2) and the low-pass filter over one period: ``sample`` from :func:`pack_sample`
    at k−1, ``v_now`` = v[k], ``force_prev`` the filtered f at k−1 (3 floats).

    Returns (τ_ext (n), filtered f as a list of 3 floats).
    """
    n = len(v_now)
    a = n * n
    M = sample[:a].reshape((n, n), order=m_order)
    bias = sample[a : a + n]
    gravity = sample[a + n : a + 2 * n]
    J = sample[a + 2 * n : a + 8 * n].reshape((6, n), order=j_order)
    v_prev = sample[a + 8 * n : a + 9 * n]
    tau_cmd = sample[a + 9 * n : a + 10 * n]
    tau_ext = external_joint_torque(M, bias, gravity, tau_cmd, damping, v_prev, v_now, dt)
    f = cartesian_force(J, tau_ext)[3:].tolist()
    return tau_ext, low_pass(force_prev, f, alpha)


def memory_order(a) -> str:
    """ "F" for a column-major (Fortran-ordered) matrix, else "C": how to flatten it for
    :func:`pack_sample`."""
    return "F" if a.flags.f_contiguous and not a.flags.c_contiguous else "C"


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
        plant,
        arm_instance,
        frame,
        time_step: float = 1e-3,
        cutoff_frequency: float = 30.0,
        joint_damping=None,
    ):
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
        # State groups: memory [q_prev (n), v_prev (n), tau_prev (n), started (1)], τ_ext (n)
        # and f (3); the outputs are state output ports (no Python call to evaluate them).
        self._g_memory = self.DeclareDiscreteState(3 * n + 1)
        self._g_tau_ext = self.DeclareDiscreteState(n)
        self._g_force = self.DeclareDiscreteState(3)
        self.DeclarePeriodicDiscreteUpdateEvent(time_step, 0.0, self._update)
        self.DeclareStateOutputPort("external_force", self._g_force)
        self.DeclareStateOutputPort("external_joint_torque", self._g_tau_ext)

    def _update(self, context, discrete_state):
        # The DiscreteValues handed to the handler start as a copy of the current state: the
        # previous sample is read from it before it is overwritten in place.
        n = self._n
        s = discrete_state.get_mutable_value(self._g_memory)
        x = self._state_in.Eval(context)
        tau = self._tau_in.Eval(context)
        finite = bool(np.isfinite(x).all() and np.isfinite(tau).all())
        if s[-1] > 0 and finite:
            plant, pc = self._plant, self._plant_context
            if self._full:
                plant.SetPositionsAndVelocities(pc, s[: 2 * n])
            else:
                plant.SetPositionsAndVelocities(pc, self._arm, s[: 2 * n])
            M = plant.CalcMassMatrix(pc)
            bias = plant.CalcBiasTerm(pc)
            grav = plant.CalcGravityGeneralizedForces(pc)
            J = plant.CalcJacobianSpatialVelocity(
                pc, JacobianWrtVariable.kV, self._frame, self._zero3, self._world, self._world
            )
            if not self._full:
                M, bias, grav = M[self._vsel_ix], bias[self._vsel], grav[self._vsel]
                J = J[:, self._vsel]
            tau_ext = external_joint_torque(
                M, bias, grav, s[2 * n : 3 * n], self._damping, s[n : 2 * n], x[n:], self._dt
            )
            f = cartesian_force(J, tau_ext)[3:].tolist()
            discrete_state.get_mutable_value(self._g_tau_ext)[:] = tau_ext
            f_prev = discrete_state.get_mutable_vector(self._g_force)
            f_prev.SetFromVector(low_pass(f_prev.value().tolist(), f, self._alpha))
        s[: 2 * n] = x
        s[2 * n : 3 * n] = tau
        s[-1] = 1.0 if finite else 0.0
