"""Normal-force control for wiping: the PI law with feed-forward of the paper's eqs. (26)–(27).

Hybrid impedance/force control (paper §3.2): the Cartesian impedance of eq. (19) has zero stiffness
along the surface normal n, and the feed-forward F_f enters the left side of eq. (19):

    F_f = F n                                                                        eq. (26)
    F   = f_sp + k_P (f_sp − f_n) + k_I ∫ (f_sp − f_n) dt                          eq. (27)

* n: the surface's outward unit normal (+z for a horizontal table), world frame: the
  constructor's, or the ``normal`` input's at each tick (an estimate that moves: F_f, f_n, the
  height n · p and the normal velocity are all taken along the current n; a non-unit input is
  normalised, a non-finite one is a non-finite input).
* f_n = n · F_h [N]: the normal reaction in the robot's force estimate F_h
  (:mod:`pa_drake.robot.force_estimate`: the force the environment exerts on the tool, from the
  joint torques). Pressed on the table, the table pushes the sponge up: f_n > 0.
* F [N]: the pressing force. :class:`~pa_drake.control.impedance.TankImpedanceController`
  applies −F_f at the tool tip, so F > 0 presses the tool into the surface with F newtons.
* f_sp [N] the set-point (10 N), k_P = 1 [-], k_I = 1 [1/s] (paper §3.2).

The normal axis keeps the damping of eq. (19): in the paper D_d = d_p I is constant, so with K = 0
along n the arm is still damped there with d_p. The project's impedance controller damps an
axis without stiffness only with d_p,min (it scales the damping with the axis's stiffness, for
free guidance), so this system adds ``normal_damping`` on the normal velocity v_n = n · ṗ:
F_f = (F + d_n v_n) n, i.e. −d_n v_n n at the tool (the diagram sets d_n = d_p − d_p,min, making
the total the paper's d_p). Damping only dissipates: the tank-based passivity argument of
eqs. (24)–(25) is unchanged.

Sign of the error. The paper prints the error as (F_h^Z − f_sp). Read with F_h^Z = f_n, that
law is a positive feedback: with k_P = 1 the net normal force on the arm is
F − f_n = k_I ∫ (f_n − f_sp), so an arm that presses too hard is pushed further in. Linearised
on a contact of stiffness k_c, with the arm's normal inertia Λ and damping d, the loop is
Λ s³ + d s² + (1 − k_P) k_c s − k_I k_c, which has a root in the right half-plane for every
k_I > 0. The error must be the force deficit f_sp − f_n, as above: the loop is then
Λ s³ + d s² + (1 + k_P) k_c s + k_I k_c, stable whenever d (1 + k_P) > Λ k_I (here 2·100 N·s/m
against ≤ 9 kg·1/s), and at rest f_n = f_sp with the integral at zero: the feed-forward f_sp
carries the set-point and the integral absorbs only what the model misses (e.g. a person's push
along the normal while guiding).

Safeguards (the paper does not need them on a table that stays put; a lost contact must not make
an arm with zero normal stiffness run away):

* Anti-windup: |∫| ≤ ``integral_limit``; the integral runs only while in contact
  (f_n ≥ ``contact_threshold``) and not in the direction of a saturated output
  (|F| ≤ ``max_force``); while the contact is lost it leaks to zero at ``integral_leak_rate``.
* Travel guard: the bounded integral alone does not stop a free arm — with K = 0 along n even
  f_sp (1 + k_P) = 20 N drives it at ≈ 0.2 m/s against the damping. So the pressing force fades
  smoothly to zero between ``travel_limit − travel_fade`` and ``travel_limit`` of travel into
  the surface beyond the last point where the contact was felt, and beyond ``travel_limit`` a
  spring ``guard_stiffness`` pulls the tool back. A retracting command (F < 0) is never faded.
  Before any contact the reference is the tool's position at the first tick.
* Approach: the set-point rises smoothly from 0 to f_sp over ``ramp_time`` from t = 0, so the
  force law alone brings the sponge down onto the surface at a few cm/s.
* Non-finite inputs: the output is F_f = 0 (no pressing), the state holds, contact reads 0.

Discretisation: one update per period ``time_step``; backward-Euler integral,
I_k = I_{k−1} + dt (f_sp − f_n[k]), F_k = f_sp + k_P (f_sp − f_n[k]) + k_I I_k, so with a constant
deficit e the output is exactly f_sp + k_P e + k_I e k dt until the bound. Outputs are state
output ports (one tick of delay, like the rest of the loop: no algebraic loop).

Ports of :class:`NormalForceController`:

========================== ==== ==============================================================
input  ``external_force``    3   F_h, estimated force on the tool, world [N]
input  ``tool_position``     3   tool tip position p, world [m]
input  ``tool_velocity``     3   tool tip velocity ṗ, world [m/s]
input  ``normal``            3   optional: n, the surface's outward unit normal, world [-]
                                 (the estimate of pa_drake.robot.surface_normal); unconnected:
                                 the constructor's ``normal``
output ``force_feedforward`` 3   F_f = (F + d_n v_n) n [N] (→ the impedance controller)
output ``normal_force``      1   f_n = n · F_h [N]
output ``set_point``         1   f_sp(t) after the ramp [N]
output ``integral``          1   ∫ (f_sp − f_n) dt [N·s]
output ``contact``           1   1 while f_n ≥ contact_threshold, else 0
output ``travel``            1   travel into the surface beyond the last contact point [m]
========================== ==== ==============================================================
"""

import math
from collections.abc import Iterable

import numpy as np
import numpy.typing as npt
from pydrake.geometry import GeometryId
from pydrake.systems.framework import BasicVector, Context, LeafSystem

from pa_drake.jit import kernel
from pa_drake.params import ForceControlParams

__all__ = [
    "NormalForceController",
    "SurfaceContactForce",
    "fade",
    "normal_force_law",
    "pi_force_step",
    "set_point_at",
    "travel_guard",
]


# ------------------------------------------------------------------------------------------
# Kernels (compiled, pa_drake.jit: floats and 3-vectors)
# ------------------------------------------------------------------------------------------


@kernel
def fade(x: float, lo: float, hi: float) -> float:
    """1 for x ≤ lo, 0 for x ≥ hi, a half cosine between."""
    if x <= lo:
        return 1.0
    if x >= hi:
        return 0.0
    return 0.5 + 0.5 * math.cos(math.pi * (x - lo) / (hi - lo))


@kernel
def set_point_at(t: float, set_point: float, ramp_time: float) -> float:
    """f_sp(t): a smooth step from 0 at t = 0 to ``set_point`` at ``ramp_time`` [N]."""
    if ramp_time <= 0.0 or t >= ramp_time:
        return set_point
    if t <= 0.0:
        return 0.0
    r = t / ramp_time
    return set_point * r * r * (3.0 - 2.0 * r)


@kernel
def pi_force_step(
    integral: float,
    normal_force: float,
    set_point: float,
    dt: float,
    k_p: float,
    k_i: float,
    in_contact: bool,
    integral_limit: float,
    leak_rate: float,
    max_force: float,
) -> tuple[float, float]:
    """One tick of eq. (27) with anti-windup; returns (F [N], new integral [N·s]).

    In contact: I ← clip(I + dt (f_sp − f_n), ±integral_limit); out of contact:
    I ← I / (1 + leak_rate dt). F = f_sp + k_P (f_sp − f_n) + k_I I, saturated to ±max_force;
    when saturated, an integration step that pushes further into the saturation is undone.
    """
    e = set_point - normal_force
    if in_contact:
        new = integral + dt * e
        if new > integral_limit:
            new = integral_limit
        elif new < -integral_limit:
            new = -integral_limit
    else:
        new = integral / (1.0 + leak_rate * dt)
    base = set_point + k_p * e
    force = base + k_i * new
    if force > max_force:
        if k_i * (new - integral) > 0.0:
            new = integral
        force = min(base + k_i * new, max_force)
    elif force < -max_force:
        if k_i * (new - integral) < 0.0:
            new = integral
        force = max(base + k_i * new, -max_force)
    return force, new


@kernel
def travel_guard(
    force: float, travel: float, travel_limit: float, travel_fade: float, guard_stiffness: float
) -> float:
    """Fade a pressing force (> 0) to zero as the travel beyond the last contact reaches
    ``travel_limit``; beyond it add the pull-back spring [N]."""
    if force > 0.0:
        force *= fade(travel, travel_limit - travel_fade, travel_limit)
    if travel > travel_limit:
        force -= guard_stiffness * (travel - travel_limit)
    return force


@kernel
def normal_force_law(
    fx: float,
    fy: float,
    fz: float,
    px: float,
    py: float,
    pz: float,
    vx: float,
    vy: float,
    vz: float,
    normal: np.ndarray,
    t: float,
    integral: float,
    reference: float,
    law: tuple[float, ...],
) -> tuple[bool, float, float, float, float, float, bool, float]:
    """One tick of eqs. (26)–(27) with the safeguards, on F_h [N], p [m], ṗ [m/s] (entry by
    entry) and n (3-vector), world frame.

    ``integral`` [N·s] and ``reference`` [m, NaN before the first tick] are the state at the
    last tick; ``law`` the constants (f_sp, ramp time, dt, k_P, k_I, contact threshold,
    integral limit, leak rate, max force, travel limit, travel fade, guard stiffness, d_n).
    Returns (finite, f_n, f_sp, F + d_n v_n, new integral, new reference, in contact, travel):
    F_f = (F + d_n v_n) n. With a non-finite input ``finite`` is False and only f_sp is
    meaningful.
    """
    (f_set, ramp, dt, k_p, k_i, threshold, i_limit, leak, f_max, t_limit, t_fade, k_guard, d_n) = (
        law
    )
    nx, ny, nz = normal[0], normal[1], normal[2]
    f_n = nx * fx + ny * fy + nz * fz
    height = nx * px + ny * py + nz * pz
    v_n = nx * vx + ny * vy + nz * vz
    f_sp = set_point_at(t, f_set, ramp)
    if not (math.isfinite(f_n) and math.isfinite(height) and math.isfinite(v_n)):
        return False, f_n, f_sp, 0.0, integral, reference, False, 0.0
    in_contact = f_n >= threshold
    if in_contact or not math.isfinite(reference):
        reference = height
    travel = reference - height
    force, integral = pi_force_step(
        integral, f_n, f_sp, dt, k_p, k_i, in_contact, i_limit, leak, f_max
    )
    force = travel_guard(force, travel, t_limit, t_fade, k_guard) + d_n * v_n
    return True, f_n, f_sp, force, integral, reference, in_contact, travel


# ------------------------------------------------------------------------------------------
# Drake system
# ------------------------------------------------------------------------------------------


class NormalForceController(LeafSystem):
    """The PI normal-force law with feed-forward (eqs. (26)–(27)) and its safeguards.

    See the module docstring for the law, the sign convention, the safeguards and the ports.
    State groups (discrete, in the Context): ``integral`` (1), ``reference`` (1: n · p at the
    last contact, NaN before the first tick), and the outputs ``force_feedforward`` (3),
    ``normal_force``, ``set_point``, ``contact``, ``travel`` (1 each).
    """

    def __init__(
        self,
        normal: npt.ArrayLike = (0.0, 0.0, 1.0),
        params: ForceControlParams | None = None,
        time_step: float = 1e-3,
        normal_damping: float = 0.0,
    ) -> None:
        """
        Args:
            normal: the surface's outward normal in world (normalised here).
            params: the force law's parameters (default :class:`ForceControlParams`).
            time_step: update period [s].
            normal_damping: d_n, damping added on the normal velocity [N·s/m] (≥ 0).
        """
        super().__init__()
        if not (
            isinstance(normal_damping, (int, float))
            and math.isfinite(normal_damping)
            and normal_damping >= 0
        ):
            raise ValueError(
                f"normal_damping = {normal_damping!r} is invalid: must be finite and >= 0 [N·s/m]"
            )
        self._d_n = float(normal_damping)
        if (
            isinstance(time_step, bool)
            or not isinstance(time_step, (int, float))
            or not math.isfinite(time_step)
            or time_step <= 0
        ):
            raise ValueError(f"time_step = {time_step!r} is invalid: must be finite and > 0 [s]")
        n = np.asarray(normal, dtype=float).reshape(3)
        norm = float(np.linalg.norm(n))
        if not math.isfinite(norm) or norm < 1e-9:
            raise ValueError(f"normal = {normal!r} is invalid: must be a finite non-zero vector")
        self._n = tuple(float(c) / norm for c in n)
        p = (params or ForceControlParams()).validate("force_control")
        self._params = p
        self._dt = float(time_step)
        self._fsp = float(p.set_point)
        self._kp = float(p.k_p)
        self._ki = float(p.k_i)
        self._ilim = float(p.integral_limit)
        self._threshold = float(p.contact_threshold)
        self._leak = float(p.integral_leak_rate)
        self._fmax = float(p.max_force)
        self._ramp = float(p.ramp_time)
        self._travel_limit = float(p.travel_limit)
        self._travel_fade = float(p.travel_fade)
        self._k_guard = float(p.guard_stiffness)
        self._law = (
            self._fsp,
            self._ramp,
            self._dt,
            self._kp,
            self._ki,
            self._threshold,
            self._ilim,
            self._leak,
            self._fmax,
            self._travel_limit,
            self._travel_fade,
            self._k_guard,
            self._d_n,
        )
        self._normal = np.array(self._n)

        self._u_force = self.DeclareVectorInputPort("external_force", 3)
        self._u_pos = self.DeclareVectorInputPort("tool_position", 3)
        self._u_vel = self.DeclareVectorInputPort("tool_velocity", 3)
        self._u_normal = self.DeclareVectorInputPort("normal", 3)
        self._g_int = self.DeclareDiscreteState(1)
        self._g_ref = self.DeclareDiscreteState(BasicVector([math.nan]))
        self._g_ff = self.DeclareDiscreteState(3)
        self._g_fn = self.DeclareDiscreteState(1)
        self._g_sp = self.DeclareDiscreteState(1)
        self._g_contact = self.DeclareDiscreteState(1)
        self._g_travel = self.DeclareDiscreteState(1)
        self.DeclareStateOutputPort("force_feedforward", self._g_ff)
        self.DeclareStateOutputPort("normal_force", self._g_fn)
        self.DeclareStateOutputPort("set_point", self._g_sp)
        self.DeclareStateOutputPort("integral", self._g_int)
        self.DeclareStateOutputPort("contact", self._g_contact)
        self.DeclareStateOutputPort("travel", self._g_travel)
        self.DeclarePeriodicDiscreteUpdateEvent(self._dt, 0.0, self._update)

    @property
    def params(self) -> ForceControlParams:
        return self._params

    @property
    def normal(self) -> tuple[float, float, float]:
        return self._n

    @property
    def time_step(self) -> float:
        return self._dt

    @property
    def normal_damping(self) -> float:
        return self._d_n

    def set_integral(self, context: Context, value: float) -> None:
        """Set ∫ (f_sp − f_n) dt in ``context`` (clipped to the bound)."""
        value = float(value)
        if not math.isfinite(value):
            raise ValueError(f"integral = {value!r} is invalid: must be finite")
        value = min(max(value, -self._ilim), self._ilim)
        context.get_mutable_discrete_state(self._g_int).SetFromVector([value])

    def _update(self, context, discrete_state):
        # 3-vectors entry by entry: cheaper than a numpy copy of each.
        f = self._u_force.EvalBasicVector(context)
        p = self._u_pos.EvalBasicVector(context)
        v = self._u_vel.EvalBasicVector(context)
        normal = self._normal
        if self._u_normal.HasValue(context):
            u = self._u_normal.Eval(context)
            size = math.sqrt(float(u @ u))
            normal = u / size if size > 1e-9 else np.full(3, math.nan)
        finite, f_n, f_sp, force, integral, reference, in_contact, travel = normal_force_law(
            f.GetAtIndex(0),
            f.GetAtIndex(1),
            f.GetAtIndex(2),
            p.GetAtIndex(0),
            p.GetAtIndex(1),
            p.GetAtIndex(2),
            v.GetAtIndex(0),
            v.GetAtIndex(1),
            v.GetAtIndex(2),
            normal,
            context.get_time(),
            context.get_discrete_state(self._g_int).GetAtIndex(0),
            context.get_discrete_state(self._g_ref).GetAtIndex(0),
            self._law,
        )
        ds = discrete_state
        ds.get_mutable_vector(self._g_sp).SetAtIndex(0, f_sp)
        if not finite:
            ds.get_mutable_vector(self._g_ff).SetFromVector((0.0, 0.0, 0.0))
            ds.get_mutable_vector(self._g_contact).SetAtIndex(0, 0.0)
            return
        nx, ny, nz = float(normal[0]), float(normal[1]), float(normal[2])
        ds.get_mutable_vector(self._g_ff).SetFromVector((force * nx, force * ny, force * nz))
        ds.get_mutable_vector(self._g_int).SetAtIndex(0, integral)
        ds.get_mutable_vector(self._g_ref).SetAtIndex(0, reference)
        ds.get_mutable_vector(self._g_fn).SetAtIndex(0, f_n)
        ds.get_mutable_vector(self._g_contact).SetAtIndex(0, 1.0 if in_contact else 0.0)
        ds.get_mutable_vector(self._g_travel).SetAtIndex(0, travel)


class SurfaceContactForce(LeafSystem):
    """The force the surface exerts on the tool, from the plant's contact results (3) [N].

    Ground truth for logs and metrics only (the force law sees nothing but the joint-torque
    estimate): the sum, over the hydroelastic and point contacts between the tool's geometries
    and the surface's geometry, of the force on the tool, world frame. Its output is computed
    on demand, so a logger sampling it at its own period costs one evaluation per sample.

    Input port ``contact_results`` (abstract ``ContactResults``); output port ``force`` (3).
    """

    def __init__(self, tool_geometries: Iterable[GeometryId], surface_geometry: GeometryId) -> None:
        super().__init__()
        from pydrake.common.value import Value
        from pydrake.multibody.plant import ContactResults

        self._tool = set(tool_geometries)
        self._surface = surface_geometry
        self._in = self.DeclareAbstractInputPort("contact_results", Value(ContactResults()))
        self.DeclareVectorOutputPort("force", 3, self._calc)

    def _calc(self, context, output):
        results = self._in.Eval(context)
        total = np.zeros(3)
        tool, surface = self._tool, self._surface
        for i in range(results.num_hydroelastic_contacts()):
            info = results.hydroelastic_contact_info(i)
            surf = info.contact_surface()
            f = info.F_Ac_W().translational()  # on the body of geometry M
            if surf.id_M() in tool and surf.id_N() == surface:
                total += f
            elif surf.id_N() in tool and surf.id_M() == surface:
                total -= f
        for i in range(results.num_point_pair_contacts()):
            info = results.point_pair_contact_info(i)
            pair = info.point_pair()
            f = info.contact_force()  # on body B (geometry id_B)
            if pair.id_B in tool and pair.id_A == surface:
                total += f
            elif pair.id_A in tool and pair.id_B == surface:
                total -= f
        output.SetFromVector(total)
