"""The simulated person who holds the handle and teaches the arm.

The person's hand follows an intended periodic path (:func:`intended_path`) and is coupled to the
handle by the human arm's spring-damper; the resulting force, limited in magnitude and scaled by a
smooth grip ramp, is applied to the handle body as an ``ExternallyAppliedSpatialForce``::

    F = g(t) · sat_{F_max}( k_h (h(t) − x) + d_h (ḣ(t) − ẋ) )        [N]

with h the hand's target (the intended tool path plus the constant tool-tip→handle offset), x and
ẋ the handle point's position and velocity, and g ∈ [0, 1] the grip. The person grasps at the start
of each scenario segment and lets go by the segment's release rule (κ held high, a time, never).
On grasping, the hand blends into the new movement over ``transition_time``:
h(τ) = s(τ) path(τ) + (1 − s(τ)) h₀(τ), with s a smooth step from 0 to 1 and h₀ where the hand
comes from: the point where it took the handle for the first segment (and for interventions of
kind ``stop``, which halt the robot first), or the previous movement continuing in time for
interventions of kind ``steer`` (the person moves along with the robot and morphs its movement
into the new one; the force grows as the two part, and κ falls).

The controller never reads this force: it sees only what the arm's joint torques reveal
(:mod:`pa_drake.robot.force_estimate`).
"""

import bisect
import functools
import math

import numpy as np
import numpy.typing as npt
from pydrake.common.value import AbstractValue, Value
from pydrake.math import RigidTransform
from pydrake.multibody.math import SpatialForce, SpatialVelocity
from pydrake.multibody.plant import ExternallyAppliedSpatialForce
from pydrake.multibody.tree import BodyIndex
from pydrake.systems.framework import LeafSystem

from pa_drake.control.surface_frame import surface_rotation
from pa_drake.scenario import PLANES, OperatorParams, PatternConfig, Scenario, SegmentConfig

# Slow variations of a person's rhythm and amplitude: a few sinusoids between 0.05 and 0.3 Hz;
# tremor: between 8 and 12 Hz. Each normalised to unit RMS.
_SLOW_BAND_HZ = (0.05, 0.3)
_TREMOR_BAND_HZ = (8.0, 12.0)
_NUM_COMPONENTS = 4


class _Variability:
    """Deterministic, seeded band-limited signals (sums of sinusoids with unit RMS)."""

    def __init__(self, pattern: PatternConfig):
        rng = np.random.default_rng(pattern.seed)

        def band(lo, hi, n):
            w = 2 * np.pi * rng.uniform(lo, hi, n)
            ph = rng.uniform(0, 2 * np.pi, n)
            amp = np.full(n, math.sqrt(2.0 / n))  # RMS of the sum = 1
            return w, ph, amp

        self.freq = band(*_SLOW_BAND_HZ, _NUM_COMPONENTS)
        self.ampl = band(*_SLOW_BAND_HZ, _NUM_COMPONENTS)
        self.tremor_u = band(*_TREMOR_BAND_HZ, _NUM_COMPONENTS)
        self.tremor_v = band(*_TREMOR_BAND_HZ, _NUM_COMPONENTS)

    @staticmethod
    def value(sig: tuple[np.ndarray, np.ndarray, np.ndarray], t: float) -> float:
        w, ph, amp = sig
        return float(np.dot(amp, np.sin(w * t + ph)))

    @staticmethod
    def integral(sig: tuple[np.ndarray, np.ndarray, np.ndarray], t: float) -> float:
        """∫₀ᵗ of the signal."""
        w, ph, amp = sig
        return float(np.dot(amp / w, np.cos(ph) - np.cos(w * t + ph)))


@functools.lru_cache(maxsize=32)
def _walk_components(seed: int):
    """Rates (× θ), phases and amplitudes of the ``random_walk`` shape: 6 sinusoids per plane
    axis with incommensurate rates in [0.1, 1], unit RMS in sum (seeded, deterministic)."""
    rng = np.random.default_rng((seed, 8))
    rates = rng.uniform(0.1, 1.0, (2, 6))
    phases = rng.uniform(0.0, 2 * np.pi, (2, 6))
    return rates, phases, math.sqrt(2.0 / 6)


def _shape_uv(pattern: PatternConfig, theta: float) -> tuple[float, float]:
    """Plane coordinates (u, v) of the shape at phase θ, relative to its centre [m]."""
    a, b = pattern.size
    if pattern.shape == "line":
        return a * math.sin(theta), 0.0
    if pattern.shape == "random_walk":
        rates, phases, amp = _walk_components(pattern.seed)
        u = amp * float(np.sin(rates[0] * theta + phases[0]).sum())
        v = amp * float(np.sin(rates[1] * theta + phases[1]).sum())
        return a * u, b * v
    if pattern.shape == "circle":
        return a * math.cos(theta), a * math.sin(theta)
    if pattern.shape == "ellipse":
        return a * math.cos(theta), b * math.sin(theta)
    if pattern.shape == "figure8":
        return a * math.sin(theta), b * math.sin(2.0 * theta)
    u = v = 0.0
    for k in range(len(pattern.fourier_u) // 2):
        c, s = math.cos((k + 1) * theta), math.sin((k + 1) * theta)
        u += pattern.fourier_u[2 * k] * c + pattern.fourier_u[2 * k + 1] * s
    for k in range(len(pattern.fourier_v) // 2):
        c, s = math.cos((k + 1) * theta), math.sin((k + 1) * theta)
        v += pattern.fourier_v[2 * k] * c + pattern.fourier_v[2 * k + 1] * s
    return u, v


def _fast_point(pattern: PatternConfig, center, axes):
    """For a shape without variability: a function τ ↦ (x, y, z) with the very arithmetic of
    :func:`_shape_uv` and :meth:`IntendedPath.position` (same floats), or None."""
    a, b = (float(c) for c in pattern.size)
    w = float(pattern.frequency)
    cos, sin = math.cos, math.sin
    if pattern.shape == "circle":

        def uv(th):
            return a * cos(th), a * sin(th)
    elif pattern.shape == "ellipse":

        def uv(th):
            return a * cos(th), b * sin(th)
    elif pattern.shape == "figure8":

        def uv(th):
            return a * sin(th), b * sin(2.0 * th)
    elif pattern.shape == "line":

        def uv(th):
            return a * sin(th), 0.0
    else:
        return None
    a0, a1 = axes
    c0, c1 = center[a0], center[a1]
    rest = 3 - a0 - a1
    cr = center[rest]
    if (a0, a1) == (0, 1):

        def point(tau):
            u, v = uv(w * tau)
            return c0 + u, c1 + v, cr
    elif (a0, a1) == (0, 2):

        def point(tau):
            u, v = uv(w * tau)
            return c0 + u, cr, c1 + v
    else:

        def point(tau):
            u, v = uv(w * tau)
            return cr, c0 + u, c1 + v

    return point


class IntendedPath:
    """The path a person intends: position [m] of the tool tip at time τ since the segment start.

    :meth:`point` and :meth:`point_velocity` give them as tuples of Python floats (what the
    operator's 1 kHz update uses); :meth:`position` and :meth:`velocity` as arrays.

    A pattern in the plane ``surface`` is drawn about its centre along the two unit vectors of
    ``surface_basis`` (2×3, world: the table's true in-plane axes, :func:`surface_basis`).
    """

    def __init__(self, pattern: PatternConfig, surface_basis: npt.ArrayLike | None = None):
        self.pattern = pattern
        self.center = np.asarray(pattern.center, dtype=float)
        self.basis: np.ndarray | None = None
        if pattern.plane == "surface":
            if surface_basis is None:
                raise ValueError("a pattern in the plane 'surface' needs the surface's basis")
            self.basis = np.asarray(surface_basis, dtype=float).reshape(2, 3)
            self.axes = (0, 1)
        else:
            self.axes = PLANES[pattern.plane]
        self.var = _Variability(pattern)
        self._center = tuple(float(c) for c in self.center)
        self._drift = tuple(float(c) for c in pattern.center_drift)
        plain = (
            pattern.frequency_jitter <= 0
            and pattern.amplitude_jitter <= 0
            and pattern.tremor <= 0
            and not any(self._drift)
        )
        self._fast = (
            _fast_point(pattern, self._center, self.axes) if plain and self.basis is None else None
        )

    def point(self, tau: float) -> tuple[float, float, float]:
        """:meth:`position` as a tuple of floats."""
        if self._fast is not None:
            return self._fast(tau)
        p = self.pattern
        u, v = _shape_uv(p, self.phase(tau))
        if p.amplitude_jitter > 0:
            s = 1.0 + p.amplitude_jitter * self.var.value(self.var.ampl, tau)
            u, v = s * u, s * v
        if p.tremor > 0:
            u += p.tremor * self.var.value(self.var.tremor_u, tau)
            v += p.tremor * self.var.value(self.var.tremor_v, tau)
        x = [c + d * tau for c, d in zip(self._center, self._drift, strict=True)]
        if self.basis is not None:
            b = self.basis
            return tuple(x[i] + u * b[0, i] + v * b[1, i] for i in range(3))
        a0, a1 = self.axes
        x[a0] += u
        x[a1] += v
        return x[0], x[1], x[2]

    def point_velocity(self, tau: float, h: float = 1e-5) -> tuple[float, float, float]:
        """:meth:`velocity` as a tuple of floats."""
        a = self.point(tau + h)
        b = self.point(tau - h)
        h2 = 2 * h
        return (a[0] - b[0]) / h2, (a[1] - b[1]) / h2, (a[2] - b[2]) / h2

    def phase(self, tau: float) -> float:
        p = self.pattern
        theta = p.frequency * tau
        if p.frequency_jitter > 0:
            theta += p.frequency * p.frequency_jitter * self.var.integral(self.var.freq, tau)
        return theta

    def position(self, tau: float) -> np.ndarray:
        return np.array(self.point(tau))

    def velocity(self, tau: float, h: float = 1e-5) -> np.ndarray:
        """Central difference of :meth:`position` (exact to O(h²·ω³·size))."""
        return np.array(self.point_velocity(tau, h))

    def closed_curve(self, num: int = 720, tau: float = 0.0) -> np.ndarray:
        """The nominal shape (no variability) sampled over one period, (num, 3), about the
        centre at ``tau`` s into the segment (it moves with ``center_drift``)."""
        pts = np.tile(self.center + tau * np.asarray(self._drift), (num, 1))
        for i, th in enumerate(np.linspace(0, 2 * np.pi, num, endpoint=False)):
            u, v = _shape_uv(self.pattern, th)
            if self.basis is not None:
                pts[i] += u * self.basis[0] + v * self.basis[1]
                continue
            pts[i, self.axes[0]] += u
            pts[i, self.axes[1]] += v
        return pts

    def plane_coordinates(self, points: np.ndarray) -> np.ndarray:
        """The two in-plane coordinates of world points (K, 3) → (K, 2) [m]: the plane's two
        world axes, or for ``surface`` the components along its basis."""
        if self.basis is not None:
            return np.asarray(points) @ self.basis.T
        return np.asarray(points)[:, list(self.axes)]


def surface_basis(normal: npt.ArrayLike, normal_axis: int) -> np.ndarray:
    """The in-plane unit vectors (2×3) of a surface of unit ``normal``: the two world axes
    other than ``normal_axis``, in order, turned by (F1) of pa_drake.control.surface_frame."""
    R = surface_rotation(normal_axis, normal)
    return R[:, [i for i in range(3) if i != normal_axis]].T


def intended_path(scenario: Scenario, pattern: PatternConfig) -> IntendedPath:
    """The :class:`IntendedPath` of ``pattern`` in ``scenario`` (a ``surface`` pattern lies in the
    table's true plane at the start of the run)."""
    if pattern.plane != "surface":
        return IntendedPath(pattern)
    axis = scenario.task.force_axis_index()
    assert scenario.table is not None and axis is not None  # validated
    return IntendedPath(pattern, surface_basis(scenario.table.unit_normal(), axis))


def _smoothstep(r: float) -> float:
    return r * r * (3.0 - 2.0 * r)


class SimulatedOperator(LeafSystem):
    """The person: follows the scenario's segments, grasps, pushes and lets go.

    Discrete at ``time_step``; the force applied over one step is computed at the step's start.

    Input ports:
        body_poses: the plant's body poses (abstract, ``std::vector<RigidTransform>``).
        body_spatial_velocities: the plant's body spatial velocities (abstract).
        automation_level: κ (1), for the release rule.
    Output ports:
        spatial_force: ``ExternallyAppliedSpatialForce`` list for the plant's applied-force input.
        hand_force: the force the person applies to the handle, world frame (3) [N].
        intended_position: the tool-tip point the person intends now (3) [m].
        grip: the grip level g ∈ [0, 1] (1).
        segment: index of the active scenario segment (1), −1 before the first starts.

    The person's arm is stiff (``stiffness``) while guiding and yields as the robot takes the
    lead: its stiffness moves towards ``relaxed_stiffness`` in proportion to how far κ has risen
    from ``relax_from`` to the release level (first-order, time constant ``relax_time``), and
    stiffens again when κ falls; the damping scales with the square root of the stiffness.
    A person who takes the handle of a robot that leads (an intervention: κ ≥ ``relax_from`` at
    the grasp) means to lead it elsewhere: the arm stays stiff, and the rule ``automation``
    waits, until κ has fallen below ``relax_from`` in this segment (the robot has given way).  A
    relaxed grip on a robot at κ = 1 that moves near the new path would push a few newtons, κ
    would not fall, and the person would let go after ``hold`` seconds of the old task.

    State (discrete groups): internal [grasped, ramp, hold_timer, grasp point(3), relax,
    yielded], and one group per vector output (segment, hand force, intended position, grip), so
    that those outputs are state output ports (read without a Python call by loggers and the
    review drawing).
    """

    _GRASPED, _RAMP, _HOLD = 0, 1, 2
    _G = slice(3, 6)
    _RELAX = 6
    _YIELDED = 7  # κ < relax_from at some tick since the grasp

    def __init__(
        self,
        segments: list[SegmentConfig],
        params: OperatorParams,
        handle_body_index: BodyIndex,
        handle_point: npt.ArrayLike,
        tip_to_handle: npt.ArrayLike,
        time_step: float = 1e-3,
        surface_basis: npt.ArrayLike | None = None,
    ) -> None:
        """``surface_basis``: the table's in-plane unit vectors (2×3) for patterns in the plane
        ``surface`` (:func:`surface_basis`)."""
        super().__init__()
        if time_step <= 0:
            raise ValueError(f"time_step = {time_step!r} is out of range: must be > 0 s")
        params.validate("operator")
        self._segments = list(segments)
        self._starts = [s.start for s in self._segments]
        # t ≥ start − 1e-12 selects a segment; with increasing starts (as scenarios have them)
        # the last such segment is found by bisection.
        self._thresholds = [st - 1e-12 for st in self._starts]
        self._sorted = all(
            a < b for a, b in zip(self._thresholds, self._thresholds[1:], strict=False)
        )
        self._paths = [IntendedPath(s.pattern, surface_basis) for s in self._segments]
        self._p = params
        self._dt = time_step
        self._body = int(handle_body_index)
        self._handle_point = np.asarray(handle_point, dtype=float).reshape(3)
        self._tip_to_handle = np.asarray(tip_to_handle, dtype=float).reshape(3)
        self._hp = tuple(self._handle_point.tolist())
        # |f|² above which the force limit is checked exactly (below it, |f| < the limit).
        self._limit_guard = params.force_limit**2 * (1.0 - 1e-9)
        self._th = tuple(self._tip_to_handle.tolist())

        # The plant's own pose and velocity outputs: read only on the ticks that need the
        # handle (held or grasped), they reuse the kinematics the plant computes for its step
        # rather than recomputing them from the plant state in a private plant context.
        self._poses = self.DeclareAbstractInputPort("body_poses", Value[list[RigidTransform]]())
        self._vels = self.DeclareAbstractInputPort(
            "body_spatial_velocities", Value[list[SpatialVelocity]]()
        )
        self._kappa = self.DeclareVectorInputPort("automation_level", 1)
        self._g_int = self.DeclareDiscreteState(8)
        self._g_seg = self.DeclareDiscreteState(np.array([-1.0]))
        self._g_force = self.DeclareDiscreteState(3)
        self._g_intended = self.DeclareDiscreteState(
            self._paths[0].position(0.0) if self._paths else np.zeros(3)
        )
        self._g_grip = self.DeclareDiscreteState(1)
        self.DeclarePeriodicDiscreteUpdateEvent(time_step, 0.0, self._update)

        force_template = ExternallyAppliedSpatialForce()
        force_template.body_index = handle_body_index
        force_template.p_BoBq_B = self._handle_point
        self._template = force_template
        self._zero3 = np.zeros(3)
        self.DeclareAbstractOutputPort(
            "spatial_force",
            lambda: AbstractValue.Make([ExternallyAppliedSpatialForce()]),
            self._calc_spatial_force,
            prerequisites_of_calc={self.discrete_state_ticket(self._g_force)},
        )
        self.DeclareStateOutputPort("hand_force", self._g_force)
        self.DeclareStateOutputPort("intended_position", self._g_intended)
        self.DeclareStateOutputPort("grip", self._g_grip)
        self.DeclareStateOutputPort("segment", self._g_seg)

    # -- helpers ------------------------------------------------------------------------------
    def segment_at(self, t: float) -> int:
        """Index of the segment active at time t (−1 before the first)."""
        if self._sorted:
            return bisect.bisect_right(self._thresholds, t) - 1
        k = -1
        for i, s in enumerate(self._starts):
            if t >= s - 1e-12:
                k = i
        return k

    def intended_path(self, index: int) -> IntendedPath:
        return self._paths[index]

    def _handle_state(self, context):
        """Position and velocity of the handle point in world (two tuples of 3 floats)."""
        X = self._poses.Eval(context)[self._body]
        V = self._vels.Eval(context)[self._body]
        (r00, r01, r02, px), (r10, r11, r12, py), (r20, r21, r22, pz) = X.GetAsMatrix34().tolist()
        hx, hy, hz = self._hp
        rx = r00 * hx + r01 * hy + r02 * hz
        ry = r10 * hx + r11 * hy + r12 * hz
        rz = r20 * hx + r21 * hy + r22 * hz
        wx, wy, wz, vx, vy, vz = V.get_coeffs().tolist()
        return (
            (px + rx, py + ry, pz + rz),
            (vx + (wy * rz - wz * ry), vy + (wz * rx - wx * rz), vz + (wx * ry - wy * rx)),
        )

    # -- dynamics -----------------------------------------------------------------------------
    def _update(self, context, discrete_state):
        # Hot path (1 kHz): the state as a list of floats, written back once; 3-vectors as
        # floats. The DiscreteValues handed to the handler start as a copy of the current state.
        t = context.get_time()
        state = discrete_state.get_mutable_value(self._g_int)
        s = state.tolist()
        segment = discrete_state.get_mutable_vector(self._g_seg)
        k = self.segment_at(t)
        if k != int(segment.GetAtIndex(0)):
            segment.SetAtIndex(0, k)
            s[self._GRASPED] = 1.0 if k >= 0 else 0.0
            s[self._HOLD] = 0.0
            s[self._YIELDED] = 0.0
            if k >= 0:
                x, _ = self._handle_state(context)
                th = self._th
                s[3:6] = [x[0] - th[0], x[1] - th[1], x[2] - th[2]]
        if k < 0:
            discrete_state.get_mutable_vector(self._g_force).SetZero()
            state[:] = s
            return
        prm = self._p
        dt = self._dt
        seg = self._segments[k]
        tau = t - seg.start
        kappa = self._kappa.EvalBasicVector(context)[0]
        release = seg.release
        if kappa < prm.relax_from:
            s[self._YIELDED] = 1.0
        if s[self._GRASPED] > 0:
            rule = release.rule
            if rule == "automation" and s[self._YIELDED] > 0:
                s[self._HOLD] = s[self._HOLD] + dt if kappa >= release.level else 0.0
                if s[self._HOLD] >= release.hold:
                    s[self._GRASPED] = 0.0
            elif rule == "time" and tau >= release.after:
                s[self._GRASPED] = 0.0
        lo, hi = prm.relax_from, release.level
        if s[self._YIELDED] == 0.0:
            target = 0.0  # a robot that has not given way yet: the arm stays stiff
        elif kappa >= hi:
            target = 1.0
        else:
            target = max(0.0, (kappa - lo) / (hi - lo)) if hi > lo else 0.0
        s[self._RELAX] += (dt / prm.relax_time) * (target - s[self._RELAX])
        if s[self._GRASPED] > 0:
            s[self._RAMP] = min(1.0, s[self._RAMP] + dt / prm.grasp_time)
        else:
            s[self._RAMP] = max(0.0, s[self._RAMP] - dt / prm.release_time)
        path = self._paths[k]
        tx, ty, tz = path.point(tau)
        tdx, tdy, tdz = path.point_velocity(tau)
        T = prm.transition_time
        if tau < T:
            r = tau / T
            blend, blend_dot = _smoothstep(r), 6.0 * r * (1.0 - r) / T
            if k > 0 and prm.intervention == "steer":
                before = self._paths[k - 1]
                tau_before = t - self._segments[k - 1].start
                ox, oy, oz = before.point(tau_before)
                odx, ody, odz = before.point_velocity(tau_before)
                rest = 1.0 - blend
                tdx = blend * tdx + rest * odx + blend_dot * (tx - ox)
                tdy = blend * tdy + rest * ody + blend_dot * (ty - oy)
                tdz = blend * tdz + rest * odz + blend_dot * (tz - oz)
            else:
                ox, oy, oz = s[3:6]
                rest = (1.0 - blend) * 0.0
                tdx = blend * tdx + rest + blend_dot * (tx - ox)
                tdy = blend * tdy + rest + blend_dot * (ty - oy)
                tdz = blend * tdz + rest + blend_dot * (tz - oz)
            tx = ox + blend * (tx - ox)
            ty = oy + blend * (ty - oy)
            tz = oz + blend * (tz - oz)
        intended = discrete_state.get_mutable_vector(self._g_intended)
        intended.SetAtIndex(0, tx)
        intended.SetAtIndex(1, ty)
        intended.SetAtIndex(2, tz)
        grip = _smoothstep(s[self._RAMP])
        discrete_state.get_mutable_vector(self._g_grip).SetAtIndex(0, grip)
        force = discrete_state.get_mutable_vector(self._g_force)
        if grip > 0.0:
            (x0, x1, x2), (xd0, xd1, xd2) = self._handle_state(context)
            th = self._th
            stiffness = prm.stiffness
            k_h = stiffness + _smoothstep(s[self._RELAX]) * (prm.relaxed_stiffness - stiffness)
            d_h = prm.damping * math.sqrt(k_h / stiffness)
            fx = k_h * (tx + th[0] - x0) + d_h * (tdx - xd0)
            fy = k_h * (ty + th[1] - x1) + d_h * (tdy - xd1)
            fz = k_h * (tz + th[2] - x2) + d_h * (tdz - xd2)
            limit = prm.force_limit
            if fx * fx + fy * fy + fz * fz > self._limit_guard:
                # At (or within rounding of) the limit: the norm exactly as numpy forms it.
                f = np.array((fx, fy, fz))
                n = math.sqrt(float(f @ f))
                if n > limit:
                    c = limit / n
                    fx, fy, fz = fx * c, fy * c, fz * c
            force.SetAtIndex(0, grip * fx)
            force.SetAtIndex(1, grip * fy)
            force.SetAtIndex(2, grip * fz)
        else:
            force.SetZero()
        state[:] = s

    # -- outputs ------------------------------------------------------------------------------
    def _calc_spatial_force(self, context, output):
        # The template (body, point) is scratch: its force is overwritten from the state here.
        force = self._template
        force.F_Bq_W = SpatialForce(
            tau=self._zero3, f=context.get_discrete_state(self._g_force).value()
        )
        output.set_value([force])
