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

import functools
import math

import numpy as np
from pydrake.common.value import AbstractValue, Value
from pydrake.math import RigidTransform
from pydrake.multibody.math import SpatialForce, SpatialVelocity
from pydrake.multibody.plant import ExternallyAppliedSpatialForce
from pydrake.systems.framework import BasicVector, LeafSystem

from pa_drake.scenario import PLANES, OperatorParams, PatternConfig, SegmentConfig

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
    def value(sig, t):
        w, ph, amp = sig
        return float(np.dot(amp, np.sin(w * t + ph)))

    @staticmethod
    def integral(sig, t):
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


class IntendedPath:
    """The path a person intends: position [m] of the tool tip at time τ since the segment start."""

    def __init__(self, pattern: PatternConfig):
        self.pattern = pattern
        self.center = np.asarray(pattern.center, dtype=float)
        self.axes = PLANES[pattern.plane]
        self.var = _Variability(pattern)

    def phase(self, tau: float) -> float:
        p = self.pattern
        theta = p.frequency * tau
        if p.frequency_jitter > 0:
            theta += p.frequency * p.frequency_jitter * self.var.integral(self.var.freq, tau)
        return theta

    def position(self, tau: float) -> np.ndarray:
        p = self.pattern
        u, v = _shape_uv(p, self.phase(tau))
        if p.amplitude_jitter > 0:
            s = 1.0 + p.amplitude_jitter * self.var.value(self.var.ampl, tau)
            u, v = s * u, s * v
        if p.tremor > 0:
            u += p.tremor * self.var.value(self.var.tremor_u, tau)
            v += p.tremor * self.var.value(self.var.tremor_v, tau)
        x = self.center.copy()
        x[self.axes[0]] += u
        x[self.axes[1]] += v
        return x

    def velocity(self, tau: float, h: float = 1e-5) -> np.ndarray:
        """Central difference of :meth:`position` (exact to O(h²·ω³·size))."""
        return (self.position(tau + h) - self.position(tau - h)) / (2 * h)

    def closed_curve(self, num: int = 720) -> np.ndarray:
        """The nominal shape (no variability) sampled over one period, (num, 3)."""
        pts = np.tile(self.center, (num, 1))
        for i, th in enumerate(np.linspace(0, 2 * np.pi, num, endpoint=False)):
            u, v = _shape_uv(self.pattern, th)
            pts[i, self.axes[0]] += u
            pts[i, self.axes[1]] += v
        return pts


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

    State (discrete): [segment, grasped, ramp, hold_timer, force(3), intended(3), grasp point(3),
    relax].
    """

    _SEG, _GRASPED, _RAMP, _HOLD = 0, 1, 2, 3
    _F = slice(4, 7)
    _X = slice(7, 10)
    _G = slice(10, 13)
    _RELAX = 13

    def __init__(self, segments: list[SegmentConfig], params: OperatorParams,
                 handle_body_index, handle_point, tip_to_handle, time_step: float = 1e-3):
        super().__init__()
        if time_step <= 0:
            raise ValueError(f"time_step = {time_step!r} is out of range: must be > 0 s")
        params.validate("operator")
        self._segments = list(segments)
        self._starts = [s.start for s in self._segments]
        self._paths = [IntendedPath(s.pattern) for s in self._segments]
        self._p = params
        self._dt = time_step
        self._body = int(handle_body_index)
        self._handle_point = np.asarray(handle_point, dtype=float).reshape(3)
        self._tip_to_handle = np.asarray(tip_to_handle, dtype=float).reshape(3)

        # The plant's own pose and velocity outputs: read only on the ticks that need the
        # handle (held or grasped), they reuse the kinematics the plant computes for its step
        # (measured 2.9 µs against 4.6 µs for the same from the plant state in a private
        # plant context).
        self._poses = self.DeclareAbstractInputPort("body_poses",
                                                    Value[list[RigidTransform]]())
        self._vels = self.DeclareAbstractInputPort("body_spatial_velocities",
                                                   Value[list[SpatialVelocity]]())
        self._kappa = self.DeclareVectorInputPort("automation_level", 1)
        x0 = np.zeros(14)
        x0[self._SEG] = -1
        if self._paths:
            x0[self._X] = self._paths[0].position(0.0)
        self._xd = self.DeclareDiscreteState(x0)
        self.DeclarePeriodicDiscreteUpdateEvent(time_step, 0.0, self._update)

        force_template = ExternallyAppliedSpatialForce()
        force_template.body_index = handle_body_index
        force_template.p_BoBq_B = self._handle_point
        self._template = force_template
        self.DeclareAbstractOutputPort(
            "spatial_force", lambda: AbstractValue.Make([ExternallyAppliedSpatialForce()]),
            self._calc_spatial_force, prerequisites_of_calc={self.xd_ticket()})
        self.DeclareVectorOutputPort("hand_force", 3, self._calc_force,
                                     prerequisites_of_calc={self.xd_ticket()})
        self.DeclareVectorOutputPort("intended_position", 3, self._calc_intended,
                                     prerequisites_of_calc={self.xd_ticket()})
        self.DeclareVectorOutputPort("grip", 1, self._calc_grip,
                                     prerequisites_of_calc={self.xd_ticket()})
        self.DeclareVectorOutputPort("segment", 1, self._calc_segment,
                                     prerequisites_of_calc={self.xd_ticket()})

    # -- helpers ------------------------------------------------------------------------------
    def segment_at(self, t: float) -> int:
        """Index of the segment active at time t (−1 before the first)."""
        k = -1
        for i, s in enumerate(self._starts):
            if t >= s - 1e-12:
                k = i
        return k

    def intended_path(self, index: int) -> IntendedPath:
        return self._paths[index]

    def _handle_state(self, context):
        X = self._poses.Eval(context)[self._body]
        V = self._vels.Eval(context)[self._body]
        R = X.rotation().matrix()
        r = R @ self._handle_point
        x = X.translation() + r
        w = V.rotational()
        xdot = V.translational() + np.array([w[1] * r[2] - w[2] * r[1],
                                             w[2] * r[0] - w[0] * r[2],
                                             w[0] * r[1] - w[1] * r[0]])
        return x, xdot

    # -- dynamics -----------------------------------------------------------------------------
    def _update(self, context, discrete_state):
        t = context.get_time()
        # The DiscreteValues handed to the handler start as a copy of the current state.
        s = discrete_state.get_mutable_value(0)
        k = self.segment_at(t)
        if k != int(s[self._SEG]):
            s[self._SEG] = k
            s[self._GRASPED] = 1.0 if k >= 0 else 0.0
            s[self._HOLD] = 0.0
            if k >= 0:
                s[self._G] = self._handle_state(context)[0] - self._tip_to_handle
        if k < 0:
            s[self._F] = 0.0
            return
        seg = self._segments[k]
        tau = t - seg.start
        kappa = float(self._kappa.Eval(context)[0])
        if s[self._GRASPED] > 0:
            rule = seg.release.rule
            if rule == "automation":
                s[self._HOLD] = s[self._HOLD] + self._dt if kappa >= seg.release.level else 0.0
                if s[self._HOLD] >= seg.release.hold:
                    s[self._GRASPED] = 0.0
            elif rule == "time" and tau >= seg.release.after:
                s[self._GRASPED] = 0.0
        lo, hi = self._p.relax_from, seg.release.level
        target = 1.0 if kappa >= hi else max(0.0, (kappa - lo) / (hi - lo)) if hi > lo else 0.0
        s[self._RELAX] += (self._dt / self._p.relax_time) * (target - s[self._RELAX])
        if s[self._GRASPED] > 0:
            s[self._RAMP] = min(1.0, s[self._RAMP] + self._dt / self._p.grasp_time)
        else:
            s[self._RAMP] = max(0.0, s[self._RAMP] - self._dt / self._p.release_time)
        path = self._paths[k]
        target = path.position(tau)
        target_dot = path.velocity(tau)
        T = self._p.transition_time
        if tau < T:
            r = tau / T
            blend, blend_dot = _smoothstep(r), 6.0 * r * (1.0 - r) / T
            if k > 0 and self._p.intervention == "steer":
                before = self._paths[k - 1]
                tau_before = t - self._segments[k - 1].start
                origin = before.position(tau_before)
                origin_dot = before.velocity(tau_before)
            else:
                origin, origin_dot = s[self._G], 0.0
            target_dot = (blend * target_dot + (1.0 - blend) * origin_dot
                          + blend_dot * (target - origin))
            target = origin + blend * (target - origin)
        s[self._X] = target
        grip = _smoothstep(s[self._RAMP])
        if grip > 0.0:
            x, xdot = self._handle_state(context)
            h = target + self._tip_to_handle
            hdot = target_dot
            k_h = self._p.stiffness + _smoothstep(s[self._RELAX]) * (
                self._p.relaxed_stiffness - self._p.stiffness)
            d_h = self._p.damping * math.sqrt(k_h / self._p.stiffness)
            f = k_h * (h - x) + d_h * (hdot - xdot)
            n = math.sqrt(float(f @ f))
            if n > self._p.force_limit:
                f *= self._p.force_limit / n
            s[self._F] = grip * f
        else:
            s[self._F] = 0.0

    # -- outputs ------------------------------------------------------------------------------
    def _state(self, context):
        return context.get_discrete_state(0).get_value()

    def _calc_spatial_force(self, context, output):
        f = self._state(context)[self._F]
        force = ExternallyAppliedSpatialForce()
        force.body_index = self._template.body_index
        force.p_BoBq_B = self._handle_point
        force.F_Bq_W = SpatialForce(np.zeros(3), np.array(f))
        output.set_value([force])

    def _calc_force(self, context, output: BasicVector):
        output.SetFromVector(self._state(context)[self._F])

    def _calc_intended(self, context, output: BasicVector):
        output.SetFromVector(self._state(context)[self._X])

    def _calc_grip(self, context, output: BasicVector):
        output.SetAtIndex(0, _smoothstep(self._state(context)[self._RAMP]))

    def _calc_segment(self, context, output: BasicVector):
        output.SetAtIndex(0, self._state(context)[self._SEG])
