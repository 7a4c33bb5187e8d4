"""Online estimate of the outward normal of the surface the tool wipes, from what the robot senses.

The paper (§3.2) assumes the surface's orientation is known. This module estimates it from two
signals the robot has anyway: the contact force f (world frame, the force the surface exerts on
the tool) and the tool-tip velocity v (world frame). The equations are this module's own,
numbered (N0)–(N6). In the diagram (pa_drake.diagram, ``task.surface_normal.mode: estimated``)
f is F_h, the robot's estimate of the external force from its joint torques
(:mod:`pa_drake.robot.force_estimate`), not the simulator's contact force: like a wrist F/T
sensor between the flange and a tool that carries the handle, it also holds the person's hand
force while the person guides. v is the tool tip's velocity from the joint velocities, and the
contact flag is the force law's (f_n ≥ its contact threshold along the current estimate).

Force path. The surface pushes along its outward normal n with f_n > 0 and drags the tool with
Coulomb friction opposite the sliding velocity, f = f_n n − μ f_n v/‖v‖. Removing the part of f
along v̂ = v/‖v‖ leaves the normal part::

    (N1)  f_⊥ = f − (f · v̂) v̂,    n_F = f_⊥ / ‖f_⊥‖,
          c_F = s(‖f_⊥‖ / f_ref) · s(‖v‖ / v_ref),    s(x) = x² / (1 + x²)

The estimate is unbiased while v̂ is the sliding direction. At a stroke reversal v → 0: the
measured v̂ is then dominated by the velocity noise, the friction (still μ f_n, up to
arctan μ ≈ 17°–27° of tilt for μ = 0.3–0.5) is no longer removed, and n_F leans towards the
friction force; where the noisy v̂ points out of the plane it also takes part of the normal
reaction away, and n_F can be tens of degrees off. The factor s(‖v‖/v_ref) of the confidence
c_F takes the force path out of the combination there (the speed factor is ½ at ‖v‖ = v_ref,
0.1 at v_ref / 3).

Sliding direction. The measured v also holds the tool's motion along n (the sponge compressed
and released as the force law works, a few mm/s), and f_⊥, orthogonal to v, leans by the angle
of v out of the plane. On a straight stroke (where the motion path is rank deficient and the
force path is used) the stroke's direction is known better from the motion's history: the
direction of most motion e₃ of Σ of (N2)–(N3), whose memory averages the compression out. The
v̂ of (N1) is the direction of::

    (N1′) u = c_S ‖v‖ σ e₃ + (1 − c_S) v,    σ = sign(e₃ · v),
          c_S = max(0, 1 − (λ₂ / λ₃) / ρ_max)

c_S, of the eigenvalues of (N3), is 1 on a straight stroke (λ₂ the noise) and 0 on a closed
pattern whose second direction carries more than ρ_max of the first's variance (the 6 × 3 cm
ellipse: λ₂/λ₃ = 0.25), whose sliding direction turns within the memory.

Turning tool. v is the velocity of the tool tip, the centre of the sponge's face; the surface
only constrains the velocity of the points in contact. While the tool turns at ω (the sponge
rocking on an edge while its orientation follows the estimate) the tip's velocity differs from a
contact point's by up to r_c ‖ω‖, r_c the largest distance from the tip to a point of the face,
all of it possibly along n: the sample leans out of the plane by up to r_c ‖ω‖ / ‖v‖. Each sample
is weighted by that lean against the tolerated one ε, and by how little it moves along f::

    (N0)  w_ω = (ε ‖v‖)² / ((ε ‖v‖)² + (r_c ‖ω‖)²),    w_s = 1 / (1 + (|v̂ · f̂| / c_p)⁸)

w_ω is ½ when the turn can lean the sample by ε, 1 with r_c = 0 (a point tool) or without the
angular velocity input. w_s leaves out the tool pressed into the surface or lifted off it (the
sponge compressed at the first contact and while the force law builds the normal force), which
moves along f and does not slide: with isotropic Coulomb friction every sliding direction makes
the same angle with f (|v̂ · f̂| = μ / √(1 + μ²), 0.45 at μ = 0.5), so w_s weighs all of them
alike (≥ 0.91 for μ ≤ 0.5 with c_p = 0.6), and the steep step at c_p leaves out a tool moving
within 53° of f. Both paths take w = w_ω w_s: c_F of (N1) is multiplied by it (a pressing v̂
along f would remove the normal reaction itself and leave the static friction as n_F) and a
sample enters (N2) with weight w. (N2) forgets in time whatever the weights: a sample left out
adds nothing, and the memory of an old plane still fades in T_m while the tool turns onto a new
one.

Motion path (Karayiannidis, Smith, Viña, Kragic, "Online contact point estimation for
uncalibrated tool use", IEEE ICRA 2014; their adaptive law L̇ = −βL + v vᵀ, ṅ = −γ(I − n nᵀ)L n
drives n to the minimiser of nᵀ L n): in contact the tool never moves along n, so n is the
direction of least motion, the eigenvector of the smallest eigenvalue of a forgetting-weighted
second moment of the in-contact velocities::

    (N2)  Σ_k = λ Σ_{k−1} + (1 − λ) w v_k v_kᵀ,    λ = exp(−Δt / T_m)
    (N3)  Σ = Σᵢ λᵢ eᵢ eᵢᵀ (λ₁ ≤ λ₂ ≤ λ₃, numpy.linalg.eigh),    n_M = ± e₁,
          ρ = λ₁ / λ₂,    c_M = max(0, 1 − ρ / ρ_max) · (1 − c_S) · λ₂ / (λ₂ + v_ref²)

A straight stroke moves along one direction only: λ₂ is then, like λ₁, the velocity noise, e₁
is any direction perpendicular to the stroke, and a tilt about the stroke's axis is invisible.
That rank deficiency is detected by the eigenvalue ratio ρ: c_M = 0 whenever the second
in-plane direction carries less than 1/ρ_max times the variance of the out-of-plane motion. A
stroke's sideways wobble of a few mm/s is motion the compliant contact allows along n as well
(the sponge compressed as the tool leans), so the motion must also span the plane: the factor
1 − c_S of (N1′) takes the motion path out while the second direction carries less than ρ_max
of the first's variance (a straight stroke), and λ₂ / (λ₂ + v_ref²) asks the second direction
to move faster than v_ref.

Combination, sign and filter. The sign of n_M is chosen so that f · n_M > 0 (the surface pushes
the tool, it never pulls: n points out of the surface, towards the tool); n_F has that sign by
construction::

    (N4)  d_k = a_M c_M (n_M − n_{k−1}) + a (1 − c_M) c_F (n_F − n_{k−1}),
          a = Δt / (τ + Δt),    a_M = Δt / (τ_M + Δt),    c = 1 − (1 − c_F)(1 − c_M)
    (N5)  n_k = normalise(n_{k−1} + d_k)
    (N6)  ĉ_k = ĉ_{k−1} + a (c − ĉ_{k−1})

The motion path leads and the force path fills in where the motion is rank deficient (a
straight stroke, the tool at rest). f is the sum of every force on the tool but the robot's:
the motion path is biased only by motion off the plane (the sponge's compression rate), which
contact keeps small, whereas the force path is biased by every force other than the surface's,
above all a person's hand while guiding. Their hand holds the tool against the robot's push, and
in quasi-static equilibrium f balances that push whatever the surface's orientation, so that
while a person guides a straight stroke along the tilt axis the tilt cannot be seen at all
(docs/design.md §9).

(N4)–(N5) is a first-order filter on the unit sphere with one time constant per path: τ / c_F
towards n_F, whose samples carry the force noise, and τ_M / c_M towards n_M, which is already
the eigenvector of a moment averaged over T_m, so that a second slow filter would only delay it.
It holds the estimate when neither path is confident. Before the first contact the estimate is
the initial guess (the robot's ``force_controlled_axis``) with ĉ = 0.

Contact. With the ``in_contact`` input connected, the tool is in contact while that flag is
> ½; unconnected, while f · n_{k−1} ≥ ``contact_threshold``. Out of contact nothing is updated
(Σ, n and ĉ hold). A sample with a non-finite input changes nothing either: the last estimate
is held.

Ports of :class:`SurfaceNormalEstimator` (world frame; all outputs are state outputs, one
period of delay, so a controller that reads them forms no algebraic loop):

========================= ==== ===================================================================
input  ``contact_force``    3   f, the force the surface exerts on the tool [N]
input  ``tool_velocity``    3   v, the tool tip's velocity [m/s]
input  ``in_contact``       1   optional: 1 in contact, 0 not [-]
input  ``angular_velocity`` 3   optional: ω, the tool's angular velocity, for (N0) [rad/s]
output ``normal``           3   n_k of (N5), unit vector out of the surface [-]
output ``confidence``       1   ĉ_k of (N6), in [0, 1] [-]
output ``force_normal``     3   n_F of (N1) at the last in-contact sample [-]
output ``motion_normal``    3   n_M of (N3) at the last in-contact sample [-]
output ``weights``          2   [w c_F, c_M] of (N0)–(N3) at that sample [-]
========================= ==== ===================================================================
"""

import dataclasses
import math
from typing import Any

import numpy as np
import numpy.typing as npt
from pydrake.common.containers import namedview
from pydrake.systems.framework import BasicVector, LeafSystem

from pa_drake.params import Params, check_time_step, param

__all__ = [
    "SurfaceNormalEstimator",
    "SurfaceNormalParams",
    "filter_step",
    "force_normal",
    "motion_normal",
    "rotation_weight",
    "second_moment_step",
    "sliding_velocity",
    "sliding_weight",
]

#: The scalar memory of the estimator (``namedview`` fields).
SCALAR_FIELDS = ["confidence", "force_weight", "motion_weight"]
_Scalars = namedview("SurfaceNormalScalars", SCALAR_FIELDS)
#: Below this λ₂ [m²/s²] the second moment has no in-plane spread at all: c_M = 0.
_TINY_MOMENT = 1e-12


@dataclasses.dataclass
class SurfaceNormalParams(Params):
    """Constants of the surface-normal estimate, (N0)–(N6) of the module docstring, and
    whether the robot estimates the normal at all (``mode``)."""

    mode: str = param(
        "known",
        "-",
        "-",
        "'known': the robot is told the table's normal (the paper's assumption); 'estimated': "
        "it starts from task.force_controlled_axis and follows this estimate",
        source="paper §3.2 (known); the estimate for a surface of unknown orientation",
        choices=("known", "estimated"),
    )

    filter_time_constant: float = param(
        0.4,
        "τ",
        "s",
        "time constant of the filter on the normal towards the force path (N4)–(N5), and of "
        "its confidence (N6)",
        source="chosen: a 30° initial error below 2° in ≈ 1.1 s; the filtered force noise "
        "(0.3 N on 10 N) < 0.1°",
        gt=0,
        le=60,
    )
    motion_filter_time_constant: float = param(
        0.1,
        "τ_M",
        "s",
        "time constant of the filter on the normal towards the motion path (N4)–(N5)",
        source="chosen: on the synthetic planes of benchmarks/surface_normal.py the error after "
        "convergence stays ≤ 0.21° (0.15° with τ_M = τ = 0.4 s, 0.24° with 0.05 s), the first "
        "2° twice as fast (20° circle: 0.45 s against 0.98 s)",
        gt=0,
        le=60,
    )
    motion_memory: float = param(
        1.0,
        "T_m",
        "s",
        "forgetting time of the velocities' second moment (N2)",
        source="chosen: ≈ 2 rad of a 2 rad/s wiping pattern, so that the out-of-plane motion "
        "that follows the pattern averages out, and an old plane forgotten (to 5 %) 3 s after "
        "a tilt (docs/design.md, the unknown surface)",
        gt=0,
        le=60,
    )
    reference_speed: float = param(
        0.01,
        "v_ref",
        "m/s",
        "tool speed at which the force path's confidence is halved (N1), and the RMS speed of "
        "the second direction of motion at which the motion path's confidence is halved (N3)",
        source="chosen: ≈ 3× the velocity noise (3 mm/s), ≈ 10 % of the wiping speed",
        gt=0,
    )
    lean_tolerance: float = param(
        0.035,
        "ε",
        "rad",
        "lean out of the plane that a turning tool can give a sample, r_c ‖ω‖ / ‖v‖, at which "
        "the sample weighs half (N0)",
        source="chosen: tan 2°, the accuracy asked of the estimate: a sample the turn can lean "
        "by 2° weighs half",
        gt=0,
        le=1,
    )
    pressing_cosine: float = param(
        0.6,
        "c_p",
        "-",
        "|v̂ · f̂| at which a sample weighs half (N0): above it the tool moves along the force, "
        "pressed in or lifted off, rather than sliding",
        source="chosen: above μ/√(1 + μ²) = 0.45 of a tool sliding with μ = 0.5 (w_s ≥ 0.91 "
        "there), below the 0.77–0.88 of the sponge pressed in at the first contact",
        gt=0,
        lt=1,
    )
    reference_force: float = param(
        2.0,
        "f_ref",
        "N",
        "normal force at which the force path's confidence is halved (N1)",
        source="chosen: 20 % of f_sp = 10 N, ≈ 7× the force noise (0.3 N)",
        gt=0,
    )
    rank_ratio: float = param(
        0.1,
        "ρ_max",
        "-",
        "eigenvalue ratio λ₁/λ₂ at and above which the motion path is rank deficient (N3), and "
        "λ₂/λ₃ at and above which the motion is not a straight stroke (N1′)",
        source="chosen: a straight stroke gives ρ = 0.85–1.0 (noise on both), a circle or an "
        "ellipse ≤ 0.011",
        gt=0,
        le=1,
    )
    contact_threshold: float = param(
        2.0,
        "-",
        "N",
        "f · n at and above which the tool counts as in contact (without the in_contact input)",
        source="chosen: the force law's contact_threshold (20 % of f_sp)",
        gt=0,
    )


def force_normal(
    force: np.ndarray, velocity: np.ndarray, reference_force: float, reference_speed: float
) -> tuple[np.ndarray, float]:
    """(N1): the contact force with its friction part along v̂ removed, normalised, and its
    confidence c_F in [0, 1). ``force`` [N], ``velocity`` [m/s] (3-vectors, world); references
    f_ref [N], v_ref [m/s]. A zero f_⊥ gives n_F = 0 with c_F = 0."""
    speed2 = float(velocity @ velocity)
    f_perp = force - float(force @ velocity) / speed2 * velocity if speed2 > 0.0 else force
    size = math.sqrt(float(f_perp @ f_perp))
    if size == 0.0:
        return np.zeros(3), 0.0
    x_f = (size / reference_force) ** 2
    x_v = speed2 / reference_speed**2
    return f_perp / size, x_f / (1.0 + x_f) * x_v / (1.0 + x_v)


def rotation_weight(
    angular_velocity: np.ndarray,
    velocity: np.ndarray,
    contact_radius: float,
    lean_tolerance: float,
) -> float:
    """(N0): w_ω = (ε ‖v‖)² / ((ε ‖v‖)² + (r_c ‖ω‖)²) for ω [rad/s] and v [m/s] (3-vectors),
    r_c [m], ε [rad]; 1 when r_c ‖ω‖ = 0."""
    edge2 = contact_radius**2 * float(angular_velocity @ angular_velocity)
    if edge2 == 0.0:
        return 1.0
    allowed2 = lean_tolerance**2 * float(velocity @ velocity)
    return allowed2 / (allowed2 + edge2)


def sliding_weight(force: np.ndarray, velocity: np.ndarray, pressing_cosine: float) -> float:
    """(N0): w_s = 1 / (1 + (|v̂ · f̂| / c_p)⁸), 1 when f or v is zero (3-vectors, world)."""
    ff = float(force @ force)
    vv = float(velocity @ velocity)
    if ff == 0.0 or vv == 0.0:
        return 1.0
    fv = float(force @ velocity)
    x = fv * fv / (ff * vv) / (pressing_cosine * pressing_cosine)
    return 1.0 / (1.0 + x**4)


def second_moment_step(
    moment: np.ndarray, velocity: np.ndarray, forget: float, weight: float
) -> np.ndarray:
    """(N2): Σ ← λ Σ + (1 − λ) w v vᵀ with λ = ``forget`` and w = ``weight`` (w_ω w_s of
    (N0)); Σ 3×3 [m²/s²], v [m/s]."""
    return forget * moment + (1.0 - forget) * weight * np.outer(velocity, velocity)


def motion_normal(
    moment: np.ndarray, force: np.ndarray, rank_ratio: float, reference_speed: float
) -> tuple[np.ndarray, float, np.ndarray, float]:
    """(N3): the direction of least motion of Σ (3×3), signed so that f · n_M ≥ 0, and its
    confidence c_M = max(0, 1 − (λ₁/λ₂)/ρ_max) · (1 − c_S) · λ₂/(λ₂ + v_ref²) (0 when λ₂ ≈ 0:
    no in-plane spread); and for (N1′) the direction of most motion e₃ (unit, its sign
    arbitrary) with the confidence that the motion is a straight stroke,
    c_S = max(0, 1 − (λ₂/λ₃)/ρ_max) (0 when λ₃ ≈ 0)."""
    values, vectors = np.linalg.eigh(moment)
    n_m = vectors[:, 0]
    if force @ n_m < 0.0:
        n_m = -n_m
    c_s = 0.0 if values[2] <= _TINY_MOMENT else max(0.0, 1.0 - values[1] / values[2] / rank_ratio)
    if values[1] <= _TINY_MOMENT:
        return n_m, 0.0, vectors[:, 2], c_s
    c_m = max(0.0, 1.0 - max(values[0], 0.0) / values[1] / rank_ratio) * (1.0 - c_s)
    return n_m, c_m * values[1] / (values[1] + reference_speed**2), vectors[:, 2], c_s


def sliding_velocity(velocity: np.ndarray, stroke: np.ndarray, c_stroke: float) -> np.ndarray:
    """(N1′): u = c_S ‖v‖ σ e₃ + (1 − c_S) v, σ = ±1 the sign of e₃ · v: the velocity whose
    direction (N1) takes as the sliding direction (3-vectors [m/s], e₃ unit)."""
    speed = math.sqrt(float(velocity @ velocity))
    sigma = 1.0 if float(stroke @ velocity) >= 0.0 else -1.0
    return c_stroke * speed * sigma * stroke + (1.0 - c_stroke) * velocity


def filter_step(
    normal: np.ndarray,
    n_force: np.ndarray,
    c_force: float,
    n_motion: np.ndarray,
    c_motion: float,
    a_force: float,
    a_motion: float,
) -> np.ndarray:
    """(N4)–(N5): n_k from n_{k−1} = ``normal``, the motion path first (gain a_M c_M) and the
    force path weighted by what the motion path leaves (a (1 − c_M) c_F); unit 3-vectors."""
    step = (
        normal
        + a_motion * c_motion * (n_motion - normal)
        + a_force * (1.0 - c_motion) * c_force * (n_force - normal)
    )
    return step / math.sqrt(float(step @ step))


class SurfaceNormalEstimator(LeafSystem):
    """The surface's outward unit normal from the contact force and the tool velocity,
    (N0)–(N6) of the module docstring (which lists the ports).

    Discrete at ``time_step`` (the control period). State groups (discrete, in the Context):
    ``normal`` (3), ``force_normal`` (3), ``motion_normal`` (3), ``moment`` (9: Σ of (N2), row
    by row) and ``scalars`` (:data:`SCALAR_FIELDS`: ĉ, c_F, c_M).
    """

    def __init__(
        self,
        initial_normal: npt.ArrayLike = (0.0, 0.0, 1.0),
        params: SurfaceNormalParams | None = None,
        time_step: float = 1e-3,
        contact_radius: float = 0.0,
    ) -> None:
        """
        Args:
            initial_normal: the guess held until the first contact, world frame (normalised
                here; the robot's ``force_controlled_axis``).
            params: the estimate's constants (default :class:`SurfaceNormalParams`).
            time_step: update period Δt [s].
            contact_radius: r_c of (N0), the largest distance from the tool tip to a point of
                the tool's contact face [m] (0: a point tool).
        """
        super().__init__()
        self._dt = check_time_step(time_step)
        guess = np.asarray(initial_normal, dtype=float).reshape(-1)
        norm = float(np.linalg.norm(guess)) if guess.size == 3 else math.nan
        if not (math.isfinite(norm) and norm > 1e-9):
            raise ValueError(
                f"initial_normal = {initial_normal!r} is invalid: must be three finite numbers, "
                "not all zero (the guessed outward normal)"
            )
        self._guess = guess / norm
        if not (math.isfinite(contact_radius) and 0.0 <= contact_radius <= 1.0):
            raise ValueError(
                f"contact_radius = {contact_radius!r} is out of range: must be in [0, 1] m"
            )
        self._radius = float(contact_radius)
        p = (params or SurfaceNormalParams()).validate("surface_normal")
        self._params = p
        self._forget = math.exp(-self._dt / p.motion_memory)
        self._alpha = self._dt / (p.filter_time_constant + self._dt)
        self._alpha_m = self._dt / (p.motion_filter_time_constant + self._dt)

        self._u_force = self.DeclareVectorInputPort("contact_force", 3)
        self._u_vel = self.DeclareVectorInputPort("tool_velocity", 3)
        self._u_contact = self.DeclareVectorInputPort("in_contact", 1)
        self._u_omega = self.DeclareVectorInputPort("angular_velocity", 3)
        self._g_normal = self.DeclareDiscreteState(BasicVector(self._guess))
        self._g_force = self.DeclareDiscreteState(BasicVector(self._guess))
        self._g_motion = self.DeclareDiscreteState(BasicVector(self._guess))
        self._g_moment = self.DeclareDiscreteState(9)
        self._g_scalars = self.DeclareDiscreteState(len(SCALAR_FIELDS))
        self.DeclareStateOutputPort("normal", self._g_normal)
        self.DeclareVectorOutputPort(
            "confidence",
            1,
            self._calc_confidence,
            prerequisites_of_calc={self.discrete_state_ticket(self._g_scalars)},
        )
        self.DeclareStateOutputPort("force_normal", self._g_force)
        self.DeclareStateOutputPort("motion_normal", self._g_motion)
        self.DeclareVectorOutputPort(
            "weights",
            2,
            self._calc_weights,
            prerequisites_of_calc={self.discrete_state_ticket(self._g_scalars)},
        )
        self.DeclarePeriodicDiscreteUpdateEvent(self._dt, 0.0, self._update)

    @property
    def params(self) -> SurfaceNormalParams:
        return self._params

    @property
    def time_step(self) -> float:
        return self._dt

    @property
    def initial_normal(self) -> np.ndarray:
        return self._guess.copy()

    def _scalars(self, context) -> Any:
        return _Scalars(context.get_discrete_state(self._g_scalars).get_value())

    def _calc_confidence(self, context, output) -> None:
        output.SetAtIndex(0, self._scalars(context).confidence)

    def _calc_weights(self, context, output) -> None:
        s = self._scalars(context)
        output.SetFromVector([s.force_weight, s.motion_weight])

    def _update(self, context, discrete_state) -> None:
        p = self._params
        f = np.asarray(self._u_force.Eval(context), dtype=float)
        v = np.asarray(self._u_vel.Eval(context), dtype=float)
        n = context.get_discrete_state(self._g_normal).get_value()
        flag = (
            float(np.asarray(self._u_contact.Eval(context))[0])
            if self._u_contact.HasValue(context)
            else None
        )
        w = (
            np.asarray(self._u_omega.Eval(context), dtype=float)
            if self._u_omega.HasValue(context)
            else np.zeros(3)
        )
        # One sum: NaN or ±inf in any entry (or an overflow) makes it non-finite.
        if not math.isfinite(float(f.sum() + v.sum() + w.sum()) + (flag or 0.0)):
            return  # hold the last estimate
        in_contact = flag > 0.5 if flag is not None else f @ n >= p.contact_threshold
        if not in_contact:
            return
        sliding = sliding_weight(f, v, p.pressing_cosine)
        weight = rotation_weight(w, v, self._radius, p.lean_tolerance) * sliding
        moment = second_moment_step(
            context.get_discrete_state(self._g_moment).get_value().reshape(3, 3),
            v,
            self._forget,
            weight,
        )
        n_m, c_m, stroke, c_s = motion_normal(moment, f, p.rank_ratio, p.reference_speed)
        u = sliding_velocity(v, stroke, c_s)
        n_f, c_f = force_normal(f, u, p.reference_force, p.reference_speed)
        c_f *= weight
        n = filter_step(n, n_f, c_f, n_m, c_m, self._alpha, self._alpha_m)
        c = 1.0 - (1.0 - c_f) * (1.0 - c_m)
        scalars: Any = _Scalars(discrete_state.get_mutable_value(self._g_scalars))
        scalars.confidence += self._alpha * (c - scalars.confidence)
        scalars.force_weight = c_f
        scalars.motion_weight = c_m
        discrete_state.set_value(self._g_moment, moment.reshape(-1))
        discrete_state.set_value(self._g_normal, n)
        if c_f > 0.0:
            discrete_state.set_value(self._g_force, n_f)
        discrete_state.set_value(self._g_motion, n_m)
