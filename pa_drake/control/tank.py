"""Energy tank of the variable-stiffness controller, paper eqs (20)–(21), gates of method notes §1.

Notation (scalars, SI units):

* ``energy`` p_t, the tank's virtual energy in [0, p̄_t] (J);
* ``power`` v = −p̃ᵀ K_v dp̃/dt, the power that the variable spring K_v would deliver to the robot
  at full stiffness (W). v > 0: the spring drives the robot and must be paid from the tank;
  v < 0: the spring absorbs energy, which the tank stores;
* ``damping_power`` d_p |dp̃/dt|², the power dissipated by the translational damping (W).

The tank evolves as (eq 21 with the signed power of method notes §1)

    dp_t/dt = ½ μ(p_t) d_p |dp̃/dt|² − β(p_t, v) v

and the variable stiffness applied to the robot is β_r(p_t, v) K_v (eq 20). With the storage
function (24) this gives V̇ = −ṽᵀ D_d ṽ + ½ d_p μ |dp̃/dt|² + (β_r − β) v + F_hᵀ ṽ, so passivity,
inequality (25), holds whenever 0 ≤ μ ≤ 1 and (β_r − β) v ≤ 0. The gates chosen here:

    rise(x; lo, hi) = 0 below lo, 1 above hi, ½ − ½ cos(π (x − lo)/(hi − lo)) between
    fall(x; lo, hi) = 1 − rise(x; lo, hi)
    β_r = rise(p_t; ε, ε + δ_p)
    β   = β_r                                  if v ≥ 0
          β_r · fall(p_t; p̄_t − δ_p, p̄_t)    if v < 0
    μ   = fall(p_t; p̄_t − δ_p, p̄_t)

They are smooth in p_t and have no smoothing band in v (which would leak power through the
bounds). β_r does not depend on v at all, and this is where they depart from the gates of
method notes §1 (β_r = 1 − [v > 0] fall(p_t; ε, ε + δ_p), i.e. cut only while the spring drains
the tank): the controller applies its torque one tick after the measurement it was computed from
(a zero-order hold with a one-tick delay), so the sign of v over the interval the force acts on is
not known when the gate is chosen. With a sign-dependent β_r an empty tank leaks: each time the
robot's velocity reverses, a full-stiffness force booked as "charging" does positive work. In a
closed-loop check with an empty tank and the target 2 cm away, the arm ratcheted 16 mm towards
the target on ≈ 0.48 J of spring work the tank never paid. With β_r a function of p_t alone,
the stiffness is scaled the same way in both directions near the floor, and the inequality
(β_r − β) v ≤ 0 is kept by storing only β v ≤ β_r v when the spring charges the tank.
Consequences: β_r < 1 only while p_t < ε + δ_p (an almost empty tank, a fault condition), and
there the spring is also softened while it absorbs energy; above that band β_r = 1 exactly.

Discrete time (:func:`tank_step`): the controller integrates the tank with the sampled power,
explicit Euler over one control period. Two guards make the bounds exact rather than
approximately true: if a step would take p_t below 0 (possible only when v > 0), β — and with it
β_r, which equals β for v > 0 — is reduced so that the step ends exactly at 0; if a step would
take p_t above p̄_t, the excess is discarded (dissipated, which is passive). The gate property
(β_r − β) v ≤ 0 holds exactly at every sample.

These are plain functions of Python floats: on 3-vectors and scalars they are several times
faster than numpy, and the controller calls them at 1 kHz.
"""

import math

from pa_drake.params import TankParams

__all__ = ["TankConstants", "fall", "gates", "rise", "tank_constants", "tank_step",
           "tank_step_general"]


def rise(x: float, lo: float, hi: float) -> float:
    """Smooth step: 0 for x ≤ lo, 1 for x ≥ hi, a half cosine between (C¹ in x)."""
    if x <= lo:
        return 0.0
    if x >= hi:
        return 1.0
    return 0.5 - 0.5 * math.cos(math.pi * (x - lo) / (hi - lo))


def fall(x: float, lo: float, hi: float) -> float:
    """1 − rise(x; lo, hi)."""
    return 1.0 - rise(x, lo, hi)


class TankConstants(tuple):
    """(capacity p̄_t, band δ_p, floor ε), unpacked once from :class:`TankParams`."""

    __slots__ = ()

    def __new__(cls, capacity: float, band: float, floor: float):
        return super().__new__(cls, (float(capacity), float(band), float(floor)))

    @property
    def capacity(self) -> float:
        return self[0]

    @property
    def band(self) -> float:
        return self[1]

    @property
    def floor(self) -> float:
        return self[2]


def tank_constants(params: TankParams) -> TankConstants:
    """Validate ``params`` and return its constants for :func:`gates` and :func:`tank_step`."""
    params.validate()
    return TankConstants(params.capacity, params.band, params.floor)


def gates(energy: float, power: float, constants: TankConstants) -> tuple[float, float, float]:
    """The gates (μ, β, β_r) at tank energy ``energy`` and spring power ``power``.

    Always 0 ≤ μ, β, β_r ≤ 1 and (β_r − β)·power ≤ 0. μ = 0 at p_t ≥ p̄_t; β = 0 when the tank
    is full and the spring would charge it (power < 0); β = β_r = 0 at or below the floor ε.
    """
    capacity, band, floor = constants
    upper = capacity - band
    mu = fall(energy, upper, capacity)
    beta_r = rise(energy, floor, floor + band)
    if power < 0.0:
        return mu, beta_r * fall(energy, upper, capacity), beta_r
    return mu, beta_r, beta_r


def tank_step(energy: float, power: float, damping_power: float, dt: float,
              constants: TankConstants) -> tuple[float, float, float, float]:
    """One explicit step of eq (21); returns (new energy, μ, β, β_r).

    ``damping_power`` is d_p |dp̃/dt|² (≥ 0); half of it, gated by μ, flows into the tank.
    The new energy is exactly within [0, p̄_t] (see the module docstring for the two guards).
    """
    capacity, band, floor = constants
    if floor + band <= energy <= capacity - band:
        # Fast path (the usual case): every gate is exactly 1 inside the band-free range, so
        # this is the general formula below with μ = β = β_r = 1, to the last bit.
        new = energy + dt * (0.5 * damping_power - power)
        if new > capacity:
            new = capacity
        elif new < 0.0:     # (needs one step to drain more than ε + δ_p)
            return tank_step_general(energy, power, damping_power, dt, constants)
        return new, 1.0, 1.0, 1.0
    return tank_step_general(energy, power, damping_power, dt, constants)


def tank_step_general(energy: float, power: float, damping_power: float, dt: float,
                      constants: TankConstants) -> tuple[float, float, float, float]:
    """:func:`tank_step` through :func:`gates` for any energy (no fast path)."""
    mu, beta, beta_r = gates(energy, power, constants)
    inflow = 0.5 * mu * damping_power
    new = energy + dt * (inflow - beta * power)
    if new < 0.0:
        # Only possible with power > 0 (then β_r = β): drain exactly what the tank holds.
        # (Unreachable with ε > 0 unless one step drains more than ε.)
        available = energy + dt * inflow
        beta = max(0.0, min(beta, available / (dt * power)))
        beta_r = beta
        new = 0.0
    capacity = constants[0]
    if new > capacity:
        new = capacity
    return new, mu, beta, beta_r
