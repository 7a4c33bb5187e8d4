"""Role allocation: the automation level κ and the variable stiffness it sets.

Eqs. (2)–(4) of the paper:

* eq. (2) K_v = κ k_max I_m                                    (stiffness per learned axis) [N/m]
* eq. (3) κ̇ = max{κ_r, 0} at κ = 0,  κ_r for 0 < κ < 1,  min{κ_r, 0} at κ = 1,  κ(0) = initial_level
* eq. (4) κ_r = (κ / f_r + f_min) (1 − (‖F_h‖ / λ₂)³ − ‖p̃‖ / λ₁),   p̃ = p − p_d

Discretisation: explicit Euler at ``time_step``, κ_{k+1} = clip(κ_k + dt κ_r(κ_k, F_h(t_k),
p̃(t_k)), 0, 1).  The clip is the discrete-time form of the saturation in eq. (3): it never lets κ
leave [0, 1], lets κ leave a bound only when κ_r points inwards, and lands exactly on the bound
when a step would cross it.  With ‖F_h‖ = ‖p̃‖ = 0 the continuous solution is
κ(t) = f_r f_min (e^{t/f_r} − 1), which reaches 1 at t = f_r ln(1 + 1/(f_r f_min)) (4.615 s with
Table 1); explicit Euler at 1 ms reaches it at the 4618th tick, 4.618 s.

The person's voluntary force (``RoleAllocationParams.force_cutoff`` f_v > 0, beyond the paper):
eq. (4) reads the norm of F_h low-passed per component, through two first-order stages of
cut-off f_v each, α = Δt / (Δt + 1/(2π f_v)), started at the first F_h they see.  A hand's
physiological tremor (8–12 Hz) moves the arm's inertia and shows in F_h as a force the person
does not mean: a 2 mm tremor alone gives a median ‖F_h‖ of about 7 N, which holds κ near 0
through the cubic term.  With f_v = 3 Hz the stages pass a 4 rad/s task's 3rd harmonic (1.9 Hz)
at 0.71 and a 10 Hz tremor at 0.08, and delay a push by 2/(2π f_v) ≈ 0.11 s.  With f_v = 0
(default) eq. (4) reads F_h as estimated.

Non-finite inputs.  F_h is a sensor reading and may drop out for a sample or two (a corrupted
packet, a NaN from the estimator); p and p_d come from the controller and the DMP.

* A non-finite F_h sample is replaced by the last finite one for up to ``force_hold_time``
  (default 50 ms): κ follows eq. (4) with the held force, so an isolated bad sample changes
  nothing (one NaN tick used to drop κ to 0 and cost the learned task, docs/robustness.md).
* A longer run of non-finite F_h samples latches ``sensor_fault``: the force sensor is blind, the
  robot cannot feel a person push, so κ falls linearly from 1 to 0 in ``fault_fall_time``
  (compliant: the safe side; linear, so the spring force fades without a jump), and the
  learning is frozen: the ``learning_level`` output, which the oscillators and the DMP read as
  their κ (gate 1 − κ), reads 1 while the fault is latched, so they keep the task they learned
  instead of learning the arm coasting to rest.  The fault stays latched (also when F_h is
  finite again) until :meth:`RoleAllocation.clear_sensor_fault` or a new context: a sensor that
  went blind for longer than the hold window is a broken sensor, as the controller's fallback
  latches on a non-finite input.
* A non-finite tracking error (p or p_d) is treated as an infinitely large error, the limit of
  eq. (4): κ_r = −∞ and the clipped step gives κ = 0 at that tick (the controller, which reads
  the same p_d, falls back to gravity compensation anyway).

κ, K_v and the learning level are therefore always finite and in [0, 1] (K_v in [0, k_max]).
Only the norm of ``external_force`` is used, so its dimension (``force_dim``) is free: 3 for the
translational force, 2 when only the XY components count (the wiping task of §3.2).

Ports of :class:`RoleAllocation` (outputs are state output ports, so the κ feedback into the
learning systems forms no algebraic loop):

=========================== =========== ============================================
input ``external_force``     force_dim   F_h [N] (only ‖F_h‖ is used)
input ``measured_position``  m           p [m]
input ``desired_position``   m           p_d [m]
input ``lock_quality``       1           q ∈ [0, 1], only with ``rise_gate = "lock"``: eq. (4)'s
                                         rise is multiplied by q (the oscillators' output)
output ``automation_level``  1           κ ∈ [0, 1]
output ``stiffness``         m           K_v = κ k_max on every axis [N/m] (eq. (2))
output ``learning_level``    1           κ as the learners must see it: κ, or 1 (learning
                                         frozen) while ``sensor_fault`` is latched
output ``sensor_fault``      1           1.0 while the F_h sensor fault is latched, else 0.0
=========================== =========== ============================================
"""

from __future__ import annotations

import math

import numpy as np
from pydrake.systems.framework import Context, LeafSystem

from pa_drake.jit import kernel
from pa_drake.params import (
    RoleAllocationParams,
    check_count,
    check_start_time,
    check_time_step,
)
from pa_drake.robot.force_estimate import filter_coefficient

#: The constants vector of :func:`role_allocation_step`, in order.
CONSTANT_FIELDS = (
    "time_step",  # s
    "k_max",  # N/m
    "f_r",  # s
    "f_min",  # 1/s
    "lambda_1",  # m
    "lambda_2",  # N
    "hold_ticks",  # non-finite F_h samples bridged by the last finite one
    "fall_per_tick",  # κ's fall per tick after a sensor fault
    "force_filter",  # α of each low-pass stage on F_h (1: no filter)
)
_DT, _K_MAX, _F_R, _F_MIN, _L1, _L2, _HOLD, _FALL, _ALPHA = range(len(CONSTANT_FIELDS))

# ------------------------------------------------------------------------------------------
# Kernels (numba, pa_drake.jit); the system calls role_allocation_step per tick
# ------------------------------------------------------------------------------------------


@kernel
def automation_rate(
    kappa: float,
    force_norm: float,
    error_norm: float,
    f_r: float,
    f_min: float,
    lambda_1: float,
    lambda_2: float,
) -> float:
    """κ_r of eq. (4) [1/s]; −∞ for a non-finite force or error (maximal intervention)."""
    if not (math.isfinite(force_norm) and math.isfinite(error_norm)):
        return -math.inf
    x = force_norm / lambda_2
    return (kappa / f_r + f_min) * (1.0 - x * x * x - error_norm / lambda_1)


@kernel
def automation_level_step(
    kappa: float,
    force_norm: float,
    error_norm: float,
    dt: float,
    f_r: float,
    f_min: float,
    lambda_1: float,
    lambda_2: float,
    rise_gate: float = 1.0,
) -> float:
    """One explicit-Euler step of eqs. (3)–(4), saturated to [0, 1]; a positive rate is
    multiplied by ``rise_gate`` ∈ [0, 1] (the oscillators' lock quality, with
    ``RoleAllocationParams.rise_gate = "lock"``)."""
    rate = automation_rate(kappa, force_norm, error_norm, f_r, f_min, lambda_1, lambda_2)
    if rate > 0.0:
        rate *= rise_gate
    nxt = kappa + dt * rate
    if nxt >= 1.0:
        return 1.0
    if nxt > 0.0:
        return nxt
    return 0.0  # also catches −∞ and NaN


@kernel
def force_through_stages(force: np.ndarray, stages: np.ndarray, alpha: float) -> float:
    """Two first-order low-pass stages y ← y + α (x − y) on each component of ``force``
    (``stages`` = [first stage (n); second stage (n); primed], updated in place); returns the
    squared norm of the second stage [N²].  The first call (primed = 0) starts both stages at
    ``force``: eq. (4) then sees at once a force already on the handle when it starts."""
    n = force.shape[0]
    if stages[2 * n] == 0.0:
        for i in range(n):
            stages[i] = force[i]
            stages[n + i] = force[i]
        stages[2 * n] = 1.0
    total = 0.0
    for i in range(n):
        stages[i] += alpha * (force[i] - stages[i])
        stages[n + i] += alpha * (stages[i] - stages[n + i])
        total += stages[n + i] * stages[n + i]
    return total


@kernel
def role_allocation_step(
    force: np.ndarray,
    p: np.ndarray,
    p_d: np.ndarray,
    lock_quality: float,
    kappa: np.ndarray,
    stiffness: np.ndarray,
    learning: np.ndarray,
    fault: np.ndarray,
    last_force: np.ndarray,
    bad_samples: np.ndarray,
    filtered: np.ndarray,
    const: np.ndarray,
) -> None:
    """One tick of eqs. (2)–(4), the state groups updated in place (``kappa``, ``learning``,
    ``fault``, ``bad_samples``: 1 entry; ``stiffness`` m; ``last_force`` the last finite F_h;
    ``filtered`` the two low-pass stages on F_h, 2 × force_dim, and whether they started).

    A non-finite F_h is bridged by the last finite one for ``hold_ticks`` samples, then the
    sensor fault latches: κ falls by ``fall_per_tick`` per tick to 0 and the learning level is
    1 (the person leads and the learners follow).  Otherwise κ steps by eqs. (3)–(4) with the
    rise gated by ``lock_quality`` clipped to [0, 1] (a NaN closes it), and K_v = κ k_max.
    With ``force_filter`` α < 1 eq. (4) reads the norm of F_h through two first-order stages
    y ← y + α (x − y) (:func:`force_through_stages`)."""
    total = 0.0
    for fi in force:
        total += fi * fi
    if math.isfinite(total):
        for i in range(force.shape[0]):
            last_force[i] = force[i]
        bad_samples[0] = 0.0
    else:
        bad_samples[0] += 1.0
        if bad_samples[0] > const[_HOLD]:
            fault[0] = 1.0
    if const[_ALPHA] < 1.0:
        total = force_through_stages(last_force, filtered, const[_ALPHA])
    else:
        total = 0.0
        for fi in last_force:
            total += fi * fi
    if fault[0] != 0.0:
        level = max(kappa[0] - const[_FALL], 0.0)
        learning[0] = 1.0
    else:
        error = 0.0
        for i in range(p.shape[0]):
            error += (p[i] - p_d[i]) ** 2
        q = lock_quality
        gate = q if 0.0 <= q <= 1.0 else (1.0 if q > 1.0 else 0.0)  # NaN: no rise
        level = automation_level_step(
            kappa[0],
            math.sqrt(total),
            math.sqrt(error),
            const[_DT],
            const[_F_R],
            const[_F_MIN],
            const[_L1],
            const[_L2],
            gate,
        )
        learning[0] = level
    kappa[0] = level
    for i in range(stiffness.shape[0]):
        stiffness[i] = level * const[_K_MAX]  # eq. (2)


def nan_hold_ticks(hold_time: float, dt: float) -> int:
    """How many consecutive non-finite F_h samples are bridged by the last finite one."""
    return math.floor(hold_time / dt + 1e-9)


def time_to_full_automation(f_r: float, f_min: float) -> float:
    """t at which κ(t) = f_r f_min (e^{t/f_r} − 1) (zero force and error) reaches 1 [s]."""
    return f_r * math.log1p(1.0 / (f_r * f_min))


# ------------------------------------------------------------------------------------------
# Drake system
# ------------------------------------------------------------------------------------------


class RoleAllocation(LeafSystem):
    """Automation level κ (eqs. (3)–(4)) and the stiffness K_v = κ k_max it sets (eq. (2)).

    ``num_axes`` is m, the dimension of the tracking error p − p_d (and of ``stiffness``);
    ``force_dim`` the dimension of ``external_force``.  Discrete state groups, written together
    at every update: ``automation_level`` (κ, 1), ``stiffness`` (K_v, m), ``learning_level``
    (1), ``sensor_fault`` (1), the last finite F_h (force_dim), the number of consecutive
    non-finite F_h samples (1) and the two stages of the F_h low-pass (2 force_dim + 1).  See the
    module docstring for the equations, the fault handling and the port list.

    ``start_time`` [s]: before it κ holds its initial level (eq. (3) starts there), e.g. while the
    wiping task's approach brings the sponge onto the table before the person's demonstration.
    """

    def __init__(
        self,
        num_axes: int,
        force_dim: int = 3,
        params: RoleAllocationParams | None = None,
        time_step: float = 1e-3,
        *,
        start_time: float = 0.0,
    ):
        super().__init__()
        params = RoleAllocationParams() if params is None else params
        self._start = check_start_time(start_time)
        m = check_count("num_axes", num_axes)
        nf = check_count("force_dim", force_dim)
        self._dt = check_time_step(time_step)
        if not isinstance(params, RoleAllocationParams):
            raise TypeError(f"params must be a RoleAllocationParams, got {type(params).__name__}")
        params.validate()
        self._params = params
        self._m, self._nf = m, nf
        self._kmax = float(params.k_max)
        constants = {
            "time_step": self._dt,
            "k_max": self._kmax,
            "f_r": params.f_r,
            "f_min": params.f_min,
            "lambda_1": params.lambda_1,
            "lambda_2": params.lambda_2,
            "hold_ticks": nan_hold_ticks(params.force_hold_time, self._dt),
            "fall_per_tick": self._dt / float(params.fault_fall_time),
            "force_filter": (
                filter_coefficient(self._dt, params.force_cutoff) if params.force_cutoff else 1.0
            ),
        }
        self._const = np.array([float(constants[name]) for name in CONSTANT_FIELDS])

        self._u_force = self.DeclareVectorInputPort("external_force", nf)
        self._u_p = self.DeclareVectorInputPort("measured_position", m)
        self._u_pd = self.DeclareVectorInputPort("desired_position", m)
        self._u_lock = (
            self.DeclareVectorInputPort("lock_quality", 1) if params.rise_gate == "lock" else None
        )
        k0 = float(params.initial_level)
        i_kappa = self.DeclareDiscreteState(np.array([k0]))
        i_stiff = self.DeclareDiscreteState(np.full(m, k0 * self._kmax))
        i_learn = self.DeclareDiscreteState(np.array([k0]))
        i_fault = self.DeclareDiscreteState(np.zeros(1))
        i_last = self.DeclareDiscreteState(np.zeros(nf))
        i_bad = self.DeclareDiscreteState(np.zeros(1))
        i_filtered = self.DeclareDiscreteState(np.zeros(2 * nf + 1))
        self._g_kappa, self._g_stiff = int(i_kappa), int(i_stiff)
        self._g_learn, self._g_fault = int(i_learn), int(i_fault)
        self._g_last, self._g_bad = int(i_last), int(i_bad)
        self._g_filtered = int(i_filtered)
        self.DeclareStateOutputPort("automation_level", i_kappa)
        self.DeclareStateOutputPort("stiffness", i_stiff)
        self.DeclareStateOutputPort("learning_level", i_learn)
        self.DeclareStateOutputPort("sensor_fault", i_fault)
        self.DeclarePeriodicDiscreteUpdateEvent(self._dt, 0.0, self._update)

    @property
    def num_axes(self) -> int:
        return self._m

    @property
    def force_dim(self) -> int:
        return self._nf

    @property
    def time_step(self) -> float:
        return self._dt

    @property
    def params(self) -> RoleAllocationParams:
        return self._params

    def set_automation_level(self, context: Context, kappa: float) -> None:
        """Set κ (clipped to [0, 1]), K_v and the learning level consistently in ``context``."""
        kappa = float(kappa)
        if not math.isfinite(kappa):
            raise ValueError(f"kappa = {kappa!r} is invalid: must be finite")
        kappa = min(max(kappa, 0.0), 1.0)
        context.get_mutable_discrete_state(self._g_kappa).SetFromVector([kappa])
        context.get_mutable_discrete_state(self._g_stiff).SetFromVector(
            np.full(self._m, kappa * self._kmax)
        )
        if not self.sensor_fault(context):
            context.get_mutable_discrete_state(self._g_learn).SetFromVector([kappa])

    def sensor_fault(self, context: Context) -> bool:
        """Whether the F_h sensor fault is latched in ``context``."""
        return context.get_discrete_state(self._g_fault).GetAtIndex(0) != 0.0

    def clear_sensor_fault(self, context: Context) -> None:
        """Unlatch the sensor fault (a supervisor's reset): κ then follows eq. (4) again from its
        current value and the learners see κ."""
        context.get_mutable_discrete_state(self._g_fault).SetFromVector([0.0])
        context.get_mutable_discrete_state(self._g_bad).SetFromVector([0.0])
        kappa = context.get_discrete_state(self._g_kappa).GetAtIndex(0)
        context.get_mutable_discrete_state(self._g_learn).SetFromVector([kappa])

    def _update(self, context, discrete_state):
        if context.get_time() < self._start - 1e-9:
            return
        ds = discrete_state
        lock = self._u_lock
        role_allocation_step(
            self._u_force.EvalBasicVector(context).value(),
            self._u_p.EvalBasicVector(context).value(),
            self._u_pd.EvalBasicVector(context).value(),
            1.0 if lock is None else lock.EvalBasicVector(context).GetAtIndex(0),
            ds.get_mutable_value(self._g_kappa),
            ds.get_mutable_value(self._g_stiff),
            ds.get_mutable_value(self._g_learn),
            ds.get_mutable_value(self._g_fault),
            ds.get_mutable_value(self._g_last),
            ds.get_mutable_value(self._g_bad),
            ds.get_mutable_value(self._g_filtered),
            self._const,
        )
