"""External force estimate from the arm's joint torques, as the robot itself would see it.

The LWR4+ estimates the external joint torques from its joint torque sensors and its dynamic model;
the operator force F_h of the paper (§3) is that estimate mapped to Cartesian space. This module
does the same from the quantities a real controller has — joint positions, velocities and the
torques it commanded — without reading the simulator's applied forces:

    τ_ext[k] = M(q[k−1]) (v[k] − v[k−1]) / Δt + C(q, v)v[k−1] − τ_g(q[k−1]) − τ_cmd[k−1] + D v[k]   (1)

(the discrete-time inverse-dynamics residual over the last control period; D the joints' viscous
damping, which the plant applies implicitly), then

    F_ext = argmin_F ‖Jᵀ F − τ_ext‖² + ρ²‖F‖²,   F = [n; f] at the tool tip, world frame     (2)

and a first-order low-pass filter with cut-off ``cutoff_frequency`` on f, standing for the filtering
of a torque-sensor estimate. The translational part f is the paper's F_h (operator plus contact
forces: during wiping the surface's friction shows in its in-plane components, as in Fig. 4e).
"""

import math

import numpy as np
from pydrake.multibody.tree import JacobianWrtVariable
from pydrake.systems.framework import LeafSystem


def external_joint_torque(M, bias, gravity, tau_cmd, damping, v_prev, v_now, dt):
    """Eq (1): the external joint torque over one control period [N·m]."""
    return M @ ((v_now - v_prev) / dt) + bias - gravity - tau_cmd + damping * v_now


def cartesian_force(J, tau_ext, rho=1e-3):
    """Eq (2): damped least-squares wrench [n; f] with Jᵀ [n; f] ≈ τ_ext."""
    A = J @ J.T
    A.flat[:: A.shape[0] + 1] += rho * rho
    return np.linalg.solve(A, J @ tau_ext)


class ExternalForceEstimator(LeafSystem):
    """Estimate F_h from joint measurements and commanded torques (eqs 1–2 above).

    Discrete at ``time_step``. One period of delay: the estimate at step k describes the period
    [k−1, k].

    Input ports:
        robot_state: [q; v] of the arm (2n).
        joint_torque: the torques commanded to the arm's actuators (n) [N·m].
    Output ports:
        external_force: filtered translational force on the tool, world frame (3) [N].
        external_joint_torque: unfiltered τ_ext (n) [N·m].
    """

    def __init__(self, plant, arm_instance, frame, time_step: float = 1e-3,
                 cutoff_frequency: float = 30.0, joint_damping=None):
        super().__init__()
        if not (time_step > 0):
            raise ValueError(f"time_step = {time_step!r} is out of range: must be > 0 s")
        if not (cutoff_frequency > 0 and math.isfinite(cutoff_frequency)):
            raise ValueError(f"cutoff_frequency = {cutoff_frequency!r} is out of range: must be "
                             "> 0 Hz")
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
        if not self._full:
            starts = sorted(plant.get_joint(j).velocity_start()
                            for j in plant.GetJointIndices(arm_instance)
                            if plant.get_joint(j).num_velocities() == 1)
            if len(starts) != n or plant.num_positions(arm_instance) != n:
                raise ValueError("ExternalForceEstimator expects an arm of 1-DoF joints")
            self._vsel = np.array(starts)
            self._vsel_ix = np.ix_(self._vsel, self._vsel)
        self._dt = time_step
        self._alpha = time_step / (time_step + 1.0 / (2 * math.pi * cutoff_frequency))
        if joint_damping is None:
            joint_damping = np.zeros(plant.num_velocities())
            for ji in plant.GetJointIndices(arm_instance):
                joint = plant.get_joint(ji)
                for k, d in enumerate(joint.default_damping_vector()):
                    joint_damping[joint.velocity_start() + k] = d
            if not self._full:
                joint_damping = joint_damping[self._vsel]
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
                plant.SetPositionsAndVelocities(pc, s[:2 * n])
            else:
                plant.SetPositionsAndVelocities(pc, self._arm, s[:2 * n])
            M = plant.CalcMassMatrix(pc)
            bias = plant.CalcBiasTerm(pc)
            grav = plant.CalcGravityGeneralizedForces(pc)
            J = plant.CalcJacobianSpatialVelocity(
                pc, JacobianWrtVariable.kV, self._frame, self._zero3, self._world, self._world)
            if not self._full:
                M, bias, grav = M[self._vsel_ix], bias[self._vsel], grav[self._vsel]
                J = J[:, self._vsel]
            tau_ext = external_joint_torque(M, bias, grav, s[2 * n:3 * n], self._damping,
                                            s[n:2 * n], x[n:], self._dt)
            f = cartesian_force(J, tau_ext)[3:]
            discrete_state.get_mutable_value(self._g_tau_ext)[:] = tau_ext
            f_prev = discrete_state.get_mutable_value(self._g_force)
            f_prev += self._alpha * (f - f_prev)
        s[:2 * n] = x
        s[2 * n:3 * n] = tau
        s[-1] = 1.0 if finite else 0.0
