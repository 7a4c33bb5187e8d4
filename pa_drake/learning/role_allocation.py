"""Role allocation: the automation level κ and the variable stiffness it sets.

Equations (2)–(4) of the paper:

* (2) K_v = κ k_max I_m                                    (stiffness per learned axis) [N/m]
* (3) κ̇ = max{κ_r, 0} at κ = 0,  κ_r for 0 < κ < 1,  min{κ_r, 0} at κ = 1,  κ(0) = initial_level
* (4) κ_r = (κ / f_r + f_min) (1 − (‖F_h‖ / λ₂)³ − ‖p̃‖ / λ₁),   p̃ = p − p_d

Discretisation: explicit Euler at ``time_step``, κ_{k+1} = clip(κ_k + dt κ_r(κ_k, F_h(t_k),
p̃(t_k)), 0, 1).  The clip is the discrete-time form of the saturation (3): it never lets κ leave
[0, 1], lets κ leave a bound only when κ_r points inwards, and lands exactly on the bound when a
step would cross it.  With ‖F_h‖ = ‖p̃‖ = 0 the continuous solution is
κ(t) = f_r f_min (e^{t/f_r} − 1), which reaches 1 at t = f_r ln(1 + 1/(f_r f_min)) (4.615 s with
Table 1); explicit Euler at 1 ms reaches it at the 4618th tick, 4.618 s.

Non-finite inputs: a force or tracking error that is NaN or infinite is treated as an infinitely
large force, the limit of eq (4) — a maximal intervention: κ_r = −∞, and the clipped step gives
κ = 0 at that tick (the robot becomes compliant, the safe side for a person in contact).  κ, and
so K_v, is therefore always finite and in [0, 1].  Only the norm of ``external_force`` is used, so
its dimension (``force_dim``) is free: 3 for the translational force, 2 when only the XY
components count (the wiping task of §3.2).

Ports of :class:`RoleAllocation` (outputs are state output ports, so the κ feedback into the
learning systems forms no algebraic loop):

=========================== =========== ============================================
input ``external_force``     force_dim   F_h [N] (only ‖F_h‖ is used)
input ``measured_position``  m           p [m]
input ``desired_position``   m           p_d [m]
output ``automation_level``  1           κ ∈ [0, 1]
output ``stiffness``         m           K_v = κ k_max on every axis [N/m] (eq 2)
=========================== =========== ============================================
"""

from __future__ import annotations

import math

import numpy as np
from pydrake.systems.framework import LeafSystem

from pa_drake.params import RoleAllocationParams, check_count, check_time_step




# ------------------------------------------------------------------------------------------
# Numerical core (plain floats)
# ------------------------------------------------------------------------------------------

def automation_rate(kappa: float, force_norm: float, error_norm: float, f_r: float,
                    f_min: float, lambda_1: float, lambda_2: float) -> float:
    """κ_r of eq (4) [1/s]; −∞ for a non-finite force or error (maximal intervention)."""
    if not (math.isfinite(force_norm) and math.isfinite(error_norm)):
        return -math.inf
    x = force_norm / lambda_2
    return (kappa / f_r + f_min) * (1.0 - x * x * x - error_norm / lambda_1)


def automation_level_step(kappa: float, force_norm: float, error_norm: float, dt: float,
                          f_r: float, f_min: float, lambda_1: float, lambda_2: float) -> float:
    """One explicit-Euler step of eqs (3)–(4), saturated to [0, 1]."""
    nxt = kappa + dt * automation_rate(kappa, force_norm, error_norm, f_r, f_min, lambda_1,
                                       lambda_2)
    if nxt >= 1.0:
        return 1.0
    if nxt > 0.0:
        return nxt
    return 0.0   # also catches −∞ and NaN


def time_to_full_automation(f_r: float, f_min: float) -> float:
    """t at which κ(t) = f_r f_min (e^{t/f_r} − 1) (zero force and error) reaches 1 [s]."""
    return f_r * math.log1p(1.0 / (f_r * f_min))


# ------------------------------------------------------------------------------------------
# Drake system
# ------------------------------------------------------------------------------------------

class RoleAllocation(LeafSystem):
    """Automation level κ (eqs 3–4) and the stiffness K_v = κ k_max it sets (eq 2).

    ``num_axes`` is m, the dimension of the tracking error p − p_d (and of ``stiffness``);
    ``force_dim`` the dimension of ``external_force``.  Discrete state groups:
    ``automation_level`` (κ, 1) and ``stiffness`` (K_v, m), written together at every update.
    See the module docstring for the equations, the choices and the port list.

    ``start_time`` [s]: before it κ holds its initial level (eq 3 starts there), e.g. while the
    wiping task's approach brings the sponge onto the table before the person's demonstration.
    """

    def __init__(self, num_axes: int, force_dim: int = 3,
                 params: RoleAllocationParams = RoleAllocationParams(), time_step: float = 1e-3,
                 *, start_time: float = 0.0):
        super().__init__()
        if not (isinstance(start_time, (int, float)) and math.isfinite(start_time)):
            raise ValueError(f"start_time = {start_time!r} is invalid: must be finite [s]")
        self._start = float(start_time)
        m = check_count("num_axes", num_axes)
        nf = check_count("force_dim", force_dim)
        self._dt = check_time_step(time_step)
        if not isinstance(params, RoleAllocationParams):
            raise TypeError(f"params must be a RoleAllocationParams, got {type(params).__name__}")
        params.validate()
        self._params = params
        self._m, self._nf = m, nf
        self._kmax = float(params.k_max)
        self._f_r = float(params.f_r)
        self._f_min = float(params.f_min)
        self._l1 = float(params.lambda_1)
        self._l2 = float(params.lambda_2)

        self._u_force = self.DeclareVectorInputPort("external_force", nf)
        self._u_p = self.DeclareVectorInputPort("measured_position", m)
        self._u_pd = self.DeclareVectorInputPort("desired_position", m)
        k0 = float(params.initial_level)
        i_kappa = self.DeclareDiscreteState(np.array([k0]))
        i_stiff = self.DeclareDiscreteState(np.full(m, k0 * self._kmax))
        self._g_kappa, self._g_stiff = int(i_kappa), int(i_stiff)
        self.DeclareStateOutputPort("automation_level", i_kappa)
        self.DeclareStateOutputPort("stiffness", i_stiff)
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

    def set_automation_level(self, context, kappa: float) -> None:
        """Set κ (clipped to [0, 1]) and K_v consistently in ``context``."""
        kappa = float(kappa)
        if not math.isfinite(kappa):
            raise ValueError(f"kappa = {kappa!r} is invalid: must be finite")
        kappa = min(max(kappa, 0.0), 1.0)
        context.get_mutable_discrete_state(self._g_kappa).SetFromVector([kappa])
        context.get_mutable_discrete_state(self._g_stiff).SetFromVector(
            np.full(self._m, kappa * self._kmax))

    def _update(self, context, discrete_state):
        if context.get_time() < self._start - 1e-9:
            return
        f = self._u_force.EvalBasicVector(context)
        p = self._u_p.EvalBasicVector(context)
        pd = self._u_pd.EvalBasicVector(context)
        s = 0.0
        for i in range(self._nf):
            fi = f[i]
            s += fi * fi
        force_norm = math.sqrt(s)
        s = 0.0
        for i in range(self._m):
            ei = p[i] - pd[i]
            s += ei * ei
        error_norm = math.sqrt(s)
        kvec = discrete_state.get_mutable_vector(self._g_kappa)
        kappa = automation_level_step(kvec[0], force_norm, error_norm, self._dt, self._f_r,
                                      self._f_min, self._l1, self._l2)
        kvec[0] = kappa
        stiff = discrete_state.get_mutable_vector(self._g_stiff)
        k = kappa * self._kmax
        for i in range(self._m):
            stiff[i] = k
