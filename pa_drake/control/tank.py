"""Energy tank of the variable-stiffness controller: eqs. (20)–(21), gates of docs/design.md §1.

Notation (scalars, SI units):

* p_t, the tank's virtual energy in [0, p̄_t] (J);
* v = −p̃ᵀ K_v dp̃/dt, the power that the variable spring K_v would deliver to the robot at full
  stiffness (W). v > 0: the spring drives the robot and must be paid from the tank; v < 0: the
  spring absorbs energy, which the tank stores;
* d_p |dp̃/dt|², the power dissipated by the translational damping (W).

The tank evolves as (eq. (21) with the signed power of docs/design.md §1)

    dp_t/dt = ½ μ(p_t) d_p |dp̃/dt|² − β(p_t, v) v

and the variable stiffness applied to the robot is β_r(p_t, v) K_v (eq. (20)). With the storage
function of eq. (24) this gives V̇ = −ṽᵀ D_d ṽ + ½ d_p μ |dp̃/dt|² + (β_r − β) v + F_hᵀ ṽ, so
passivity, the inequality of eq. (25), holds whenever 0 ≤ μ ≤ 1 and (β_r − β) v ≤ 0. The gates
chosen here:

    rise(x; lo, hi) = 0 below lo, 1 above hi, ½ − ½ cos(π (x − lo)/(hi − lo)) between
    fall(x; lo, hi) = 1 − rise(x; lo, hi)
    β_r = rise(p_t; ε, ε + δ_p)
    β   = β_r                                  if v ≥ 0
          β_r · fall(p_t; p̄_t − δ_p, p̄_t)    if v < 0
    μ   = fall(p_t; p̄_t − δ_p, p̄_t)

They are smooth in p_t and have no smoothing band in v (which would leak power through the
bounds). β_r does not depend on v at all, and this is where they depart from the gates of
docs/design.md §1 (β_r = 1 − [v > 0] fall(p_t; ε, ε + δ_p), i.e. cut only while the spring drains
the tank): the controller applies its torque one tick after the measurement it was computed from
(a zero-order hold with a one-tick delay), so the sign of v over the interval the force acts on is
not known when the gate is chosen. With a sign-dependent β_r an empty tank leaks: each time the
robot's velocity reverses, a full-stiffness force booked as "charging" does positive work. In a
closed-loop check with an empty tank and the target 2 cm away, the arm ratcheted 16 mm towards
the target on ≈ 0.48 J of spring work the tank never paid. With β_r a function of p_t alone,
the stiffness is scaled the same way in both directions near the floor, and the inequality
(β_r − β) v ≤ 0 is kept by storing only β v ≤ β_r v when the spring charges the tank.
In discrete time (below) the same gates appear as functions of p_t alone: μ = fall(p_t; p̄_t − δ_p,
p̄_t) on the damping inflow, the same fall (β/β_r) on what a charging spring stores, and β_r.
Consequences: β_r < 1 only while p_t < ε + δ_p (an almost empty tank, a fault condition), and
there the spring is also softened while it absorbs energy; above that band β_r = 1 exactly.

Discrete time: realised work (:func:`tank_step_work`).  The controller's force acts one
tick after the measurement it was computed from, held over a period, so the sampled power of the
measurement is not the power of the force that acts.  Booking the tank with it (eq. (21) by
explicit Euler, the first version of this controller) leaves a
discrete-time energy source exactly where the tank must hold: inside the low band, β_r depends on
p_t, which the same spring power drives, and the delay term contains τ·rise'·β·(K_v p̃·u)² ≥ 0, a
steady pump (measured in the property tests: up to 0.27 J in 0.8 s at 1 ms, shrinking with the
period: 44 / 11 / 4.6 mJ at 1 / 0.5 / 0.25 ms for one case; docs/robustness.md).  The controller
therefore books, at each tick, the work that the spring and the damping force it applied actually
did over the last period, F · Δp with Δp the measured tool displacement: the tank pays exactly the
spring work that reached the arm (stores it, gated by fall(p_t; p̄_t − δ_p, p̄_t), when the spring
absorbed energy) and receives half the realised damping dissipation, gated by μ.  Summed over the
run, the change of p_t plus the spring work on the arm is then ≤ ½ of the dissipation, with no
sampling term, which is eq. (25) in discrete time.  Bounds: an overdraft (more spring work in one
period than the tank held, possible only within a tick of the floor) empties the tank and sets
β_r = 0 for that tick; an excess above p̄_t is discarded (dissipated, which is passive).

The functions are compiled kernels (:func:`pa_drake.jit.kernel`) on floats; the controller
calls :func:`tank_step_work` once per tick.
"""

import math
from typing import NamedTuple

from pa_drake.jit import kernel
from pa_drake.params import TankParams

__all__ = ["TankConstants", "fall", "rise", "tank_constants", "tank_step_work"]


@kernel
def rise(x: float, lo: float, hi: float) -> float:
    """Smooth step: 0 for x ≤ lo, 1 for x ≥ hi, a half cosine between (C¹ in x)."""
    if x <= lo:
        return 0.0
    if x >= hi:
        return 1.0
    return 0.5 - 0.5 * math.cos(math.pi * (x - lo) / (hi - lo))


@kernel
def fall(x: float, lo: float, hi: float) -> float:
    """1 − rise(x; lo, hi)."""
    return 1.0 - rise(x, lo, hi)


class TankConstants(NamedTuple):
    """(capacity p̄_t, band δ_p, floor ε) in J, unpacked once from :class:`TankParams`."""

    capacity: float
    band: float
    floor: float


def tank_constants(params: TankParams) -> TankConstants:
    """Validate ``params`` and return its constants for :func:`tank_step_work`."""
    params.validate()
    return TankConstants(float(params.capacity), float(params.band), float(params.floor))


@kernel
def tank_step_work(
    energy: float,
    spring_work: float,
    dissipated: float,
    constants: TankConstants,
    demand: float = 0.0,
) -> tuple[float, float]:
    """Book one period's realised work; returns (new energy, β_r for the force computed now).

    ``spring_work`` is the work the applied variable spring did on the arm over the last period
    (J; > 0: it drove the arm and the tank pays it, < 0: it absorbed energy, which the tank stores
    gated by fall(p_t; p̄_t − δ_p, p̄_t)); ``dissipated`` is the work the damping force took out of
    the arm over the same period (J, counted ≥ 0), half of which flows in, gated by μ (eq. (21)).
    β_r = rise(p_t; ε, ε + δ_p) (eq. (20)) at the new level, capped so that the force computed now
    cannot draw more than half of what is left: ``demand`` is the work the unscaled spring would
    do over one period at the sampled velocity (J, K_v p̃ · (−u) dt; ≤ 0 asks nothing), and
    β_r ≤ p_t / (2 demand) — two forces are always in flight (computed, not yet booked).  The new
    energy is within [0, p̄_t]: an overdraft (more spring work in one period than the tank held)
    empties the tank and sets β_r = 0 for this tick; an excess above p̄_t is discarded.
    """
    capacity, band, floor = constants[0], constants[1], constants[2]
    upper = capacity - band
    if floor + band <= energy <= upper:
        mu = store = 1.0  # the gates are exactly 1 inside the band-free range
    else:
        mu = store = fall(energy, upper, capacity)
    if dissipated < 0.0:
        dissipated = 0.0
    new = (
        energy + 0.5 * mu * dissipated - (spring_work if spring_work > 0.0 else store * spring_work)
    )
    if new < 0.0:
        return 0.0, 0.0
    if new > capacity:
        new = capacity
    beta_r = rise(new, floor, floor + band)
    if demand > 0.0 and 2.0 * beta_r * demand > new:
        beta_r = new / (2.0 * demand)
    return new, beta_r
