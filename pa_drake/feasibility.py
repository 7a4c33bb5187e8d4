"""What cannot work, found on the plant before simulating: reach, table clearance, stability.

:func:`check_feasible` raises :class:`~pa_drake.scenario.ScenarioError` (file, field, reason) for
a scenario that validates field by field but cannot run safely on the arm. Every figure is
measured on the MultibodyPlant at the scenario's home pose:

* **Reach.** The tool's orientation is held (eq. (20)), so the wrist centre (link_6's origin) is the
  tool tip plus the constant offset it has at the home pose. Every point of every segment's
  intended curve (held axes at their home value) must put the wrist centre at a distance d from
  the shoulder (link_2's origin) with d_min ≤ d ≤ d_max, where, with the upper arm a = |A2A4|
  and the forearm b = |A4A6| (0.40 and 0.39 m), d² = a² + b² + 2ab cos θ₄ for an elbow bend θ₄:
  d_max at θ₄ = ``MIN_ELBOW_BEND`` (the stretched arm is singular: Λ, and the joint speeds for a
  given tool speed, grow without bound), d_min at the A4 limit θ₄ = 120° (the folded elbow);
  and the tool tip must stay above the mounting plane (z > 0) and within A1's ±170°.
* **Pattern speed.** The intended curve's peak speed (its arc length per period times ω/2π)
  must be ≤ ``MAX_PATTERN_SPEED``.
* **Joint speeds.** At every 10° of the curve's phase, the joints that put the tool there with
  its orientation held (Newton steps from the home pose), and the joint speeds that move it at
  the curve's velocity through the dynamically consistent inverse J^# = M⁻¹JᵀΛ; each must be
  ≤ ``MAX_JOINT_SPEED_FRACTION`` of the fact sheet's limit.
* **Table clearance.** Without force control, the tool tip at the home pose and along every
  segment's curve (its held axes moved by the person's pull: the hand spring in series with the
  held axis's, up to the hand's force limit) must be ≥ ``TABLE_CLEARANCE`` above the table
  (a table above the tool would start the arm inside it); with force control (wiping), the
  approach must reach the table from the home pose: 0 < gap ≤ travel_limit − travel_fade − 2 mm.
* **Sponge compression.** With force control the set-point, held, compresses the sponge by
  f_sp·d_max/(E·A) (:func:`sponge_stiffness`, from its geometry and hydroelastic modulus); that
  must be ≤ ``MAX_SPONGE_COMPRESSION`` of its core d_max.
* **Stability of the sampled loop**: the closed loop ṡ = H(s, F_h) of eq. (22), with H of
  eq. (23) (the arm under eqs. (19)–(21)), linearised at the home pose at rest, with the
  springs at their largest (each translational axis at ``max_stiffness`` plus the person's k_h at
  the handle, the rotation at k_rot/2 per radian) and the damping at its largest (d_p, d_r,
  d_roll, D_n, and the person's d_h). The plant steps semi-implicitly, with the torque computed
  from the state at a tick acting over that tick's step, so with z = (q, q̇)::

      (M + dt B) q̇⁺ = M q̇ + dt τ,   q⁺ = q + dt q̇⁺,   τ = −K_q q − D_q q̇,
      K_q = Jᵀ K J + N K_n + J_hᵀ k_h J_h,   D_q = Jᵀ D J + N D_n Nᵀ + J_hᵀ d_h J_h      (S1)

  (B: the plant's viscous joint damping, implicit in its step; N the dynamically consistent
  null-space projector, K_n the posture spring.) Two bounds: the damping rate
  ρ_d = max eig(M⁻¹ D_q)·dt ≤ ``MAX_DAMPING_RATE`` (a damper alone in (S1) has q̇⁺ = (1 − ρ_d) q̇:
  stable for ρ_d < 2), and the spectral radius of (S1) over its non-integrating modes (the
  integrators of zero-stiffness directions, eigenvalue 1) ≤ ``MAX_SPECTRAL_RADIUS`` (a mode of
  the sampled loop that does not decay grows: the wrist oscillates, the torques saturate). The
  field named is the first of time_step, k_rot, d_r, d_roll, d_p, max_stiffness, d_null,
  k_null, operator.stiffness, operator.damping whose default alone makes the loop pass. A gain
  so large that (S1) overflows the float range counts as unstable.
* **Stability of the DMP's step**: the semi-implicit Euler step of eqs. (12)-(13) about the
  anchor, e = p_d − g, with h = Ω dt at the largest Ω the oscillators allow (max_frequency),
  z⁺ = (1 − hα_y) z − hα_yβ_y e, e⁺ = e + h z⁺ (S3); its spectral radius ≤
  ``MAX_SPECTRAL_RADIUS``. The curves above are scaled about their centre by the DMP's amplitude
  r, which scales the reproduced path (eq. 12).
* **Stability of the safe fallback** (the safety monitor's stop): gravity compensation and the
  joint damping D_f = fallback_damping_rate·diag M(HOME_Q), a damper alone in the same step,
  q̇⁺ = (M + dt B)⁻¹ (M − dt D_f) q̇ (S2); its spectral radius must be ≤ ``MAX_SPECTRAL_RADIUS``
  (a rate of 3000 /s at 1 ms, radius ≈ 2, made the stopped arm oscillate, A7 at 40 rad/s).
"""

import dataclasses
import math

import numpy as np
from pydrake.multibody.tree import JacobianWrtVariable
from pydrake.systems.framework import DiagramBuilder

from pa_drake.operator import intended_path
from pa_drake.params import DmpParams, ImpedanceParams, OscillatorParams
from pa_drake.robot.force_estimate import default_joint_damping
from pa_drake.robot.plant import (
    HOME_Q,
    TABLE_VISUAL_CENTER_XY,
    VELOCITY_LIMITS,
    ArmWorld,
    add_arm_world,
)
from pa_drake.scenario import OperatorParams, Scenario, ScenarioError

#: Smallest elbow bend (A4 from straight) at the edge of the reach [deg]. Chosen: at 30° the
#: shoulder–wrist distance is 96.6 % of the stretched 0.79 m; beyond it the arm nears the
#: stretched singularity, where a segment centre out of reach drove A4 to 10 rad/s.
MIN_ELBOW_BEND = 30.0
#: Largest elbow bend: the A4 joint limit (fact sheet, ±120°) [deg].
MAX_ELBOW_BEND = 120.0
#: Largest peak speed of an intended curve [m/s]: below the safety monitor's tool-speed limit
#: (pa_drake.safety, 1.5 m/s), with the margin the hand spring's lag needs; the 8 Hz shake of the
#: robustness tests (1 cm at 50.3 rad/s) is 0.50 m/s.
MAX_PATTERN_SPEED = 1.0
#: Largest joint speed, as a fraction of the fact sheet's limit, that following an intended
#: curve at its frequency may need (:func:`curve_joint_speeds`). The arm moves faster than the
#: intended curve while the person teaches and the learning converges: in the safety property
#: runs the peak joint speed reached up to 1.56 times this prediction (a figure 8 at 3.7 rad/s
#: near the edge of the reach, predicted 64 %, breached A4's limit), so the bound keeps a
#: factor 2 to the limit.
MAX_JOINT_SPEED_FRACTION = 0.5
#: Points along the curve (every 10° of phase) where the joint speeds are computed.
JOINT_SPEED_POINTS = 36
#: Largest static compression of the sponge at the force set-point, as a fraction of its core
#: d_max (:func:`sponge_stiffness`; 31 % at the default 10 N). Measured: 10 N held the tool
#: 4.4 mm into the table (the field predicts 4.7 mm); 29 N with no ramp (91 %) drove it 20 mm in,
#: past the safety monitor's workspace limit, within 1 s.
MAX_SPONGE_COMPRESSION = 0.5
#: Least height of the tool tip above a table it does not press on [m]. Chosen: a margin of a
#: few millimetres over the held axes' position once moved by the person's pull.
TABLE_CLEARANCE = 0.005
#: Bound on the damping rate max eig(M⁻¹ D_q)·dt of (S1): a damper alone is stable for ρ_d < 2
#: (0.55 at the defaults, the person's d_h included).
MAX_DAMPING_RATE = 2.0
#: Bound on the spectral radius of (S1) over its non-integrating modes: every mode decays (0.9961
#: at the defaults). Against simulation of the full diagram (circle at 2.4 rad/s, y and z held):
#: d_p = 700 N·s/m ran stable and 2000 tripped the joint-speed limit within 34 ms, where (S1)
#: puts the bound at 558; k_rot = 1000 ran stable, (S1) puts the bound at 4580.
MAX_SPECTRAL_RADIUS = 1.0


@dataclasses.dataclass
class ArmGeometry:
    """The arm at a home pose, measured on the plant (m)."""

    shoulder: np.ndarray  # link_2 origin
    wrist_from_tip: np.ndarray  # link_6 origin − tool tip
    tip: np.ndarray  # tool tip
    upper_arm: float  # |A2 A4|
    forearm: float  # |A4 A6|

    def reach(self) -> tuple[float, float]:
        """(d_min, d_max) of the shoulder–wrist distance [m] (module docstring)."""
        a, b = self.upper_arm, self.forearm

        def dist(bend_deg):
            return math.sqrt(a * a + b * b + 2 * a * b * math.cos(math.radians(bend_deg)))

        return dist(MAX_ELBOW_BEND), dist(MIN_ELBOW_BEND)


def _tool_jacobian(world: ArmWorld, ctx) -> np.ndarray:
    """The tool frame's spatial-velocity Jacobian [ω; v] in world, with respect to v (6 × n)."""
    plant = world.plant
    return plant.CalcJacobianSpatialVelocity(
        ctx,
        JacobianWrtVariable.kV,
        world.tool_frame,
        np.zeros(3),
        plant.world_frame(),
        plant.world_frame(),
    )


def _home_context(world, q_home):
    ctx = world.plant.CreateDefaultContext()
    world.plant.SetPositions(ctx, world.arm, q_home)
    return ctx


def arm_geometry(world: ArmWorld, q_home: np.ndarray) -> ArmGeometry:
    plant = world.plant
    ctx = _home_context(world, q_home)

    def origin(name):
        return plant.GetBodyByName(name, world.arm).EvalPoseInWorld(ctx).translation().copy()

    tip = world.tool_frame.CalcPoseInWorld(ctx).translation().copy()
    s, e, w = origin("link_2"), origin("link_4"), origin("link_6")
    return ArmGeometry(
        shoulder=s,
        wrist_from_tip=w - tip,
        tip=tip,
        upper_arm=float(np.linalg.norm(e - s)),
        forearm=float(np.linalg.norm(w - e)),
    )


def curve_joint_speeds(
    world: ArmWorld,
    q_home: np.ndarray,
    points: np.ndarray,
    velocities: np.ndarray,
    iterations: int = 30,
) -> np.ndarray:
    """Joint speeds |q̇| (rad/s, one row of 7 per point) that carry the tool tip through
    ``points`` (m, in order along a curve) at ``velocities`` (m/s) with its orientation held at
    the home pose's (eq. (20)): the joints at each point by Newton steps q ← q + J^#·e on the 6-D
    error e, warm-started from the previous point, and q̇ = J^#·[0; ṗ], with J^# = M⁻¹Jᵀ Λ the
    dynamically consistent inverse the operational-space law of eq. (19) realises (null-space motion
    damped)."""
    plant = world.plant
    ctx = _home_context(world, q_home)
    R0 = world.tool_frame.CalcPoseInWorld(ctx).rotation()
    q = np.asarray(q_home, dtype=float).copy()
    speeds = np.zeros((len(points), 7))

    def inverse(q):
        plant.SetPositions(ctx, world.arm, q)
        J = _tool_jacobian(world, ctx)
        Minv = np.linalg.inv(plant.CalcMassMatrix(ctx))
        return Minv @ J.T @ np.linalg.inv(J @ Minv @ J.T), world.tool_frame.CalcPoseInWorld(ctx)

    for k, (p, v) in enumerate(zip(points, velocities, strict=True)):
        for _ in range(iterations):
            J_sharp, X = inverse(q)
            turn = (R0 @ X.rotation().inverse()).ToAngleAxis()
            e = np.concatenate([turn.axis() * turn.angle(), p - X.translation()])
            if np.linalg.norm(e) < 1e-8:
                break
            q = q + J_sharp @ e
        J_sharp, _ = inverse(q)
        speeds[k] = np.abs(J_sharp @ np.concatenate([np.zeros(3), v]))
    return speeds


def loop_figures(
    world: ArmWorld,
    q_home: np.ndarray,
    dt: float,
    imp: ImpedanceParams,
    operator: OperatorParams,
    k_rot_scale: float = 0.5,
) -> dict:
    """ρ_d and the spectral radius of the sampled loop (S1) at ``q_home`` (module docstring).

    Returns ``damping_rate`` (-), ``spectral_radius`` (-), ``fastest`` (largest ω·dt of the
    undamped modes of M, K_q), ``fallback_radius`` (-, the spectral radius of the safe
    fallback's velocity map (S2)); all ``inf`` when a gain overflows the float range.
    """
    plant = world.plant
    ctx = _home_context(world, q_home)
    M = plant.CalcMassMatrix(ctx)
    J = _tool_jacobian(world, ctx)
    J_h = plant.CalcJacobianTranslationalVelocity(
        ctx,
        JacobianWrtVariable.kV,
        world.handle_body.body_frame(),
        world.handle_point,
        plant.world_frame(),
        plant.world_frame(),
    )
    z = world.tool_frame.CalcPoseInWorld(ctx).rotation().matrix()[:, 2]
    K = np.zeros((6, 6))
    K[:3, :3] = k_rot_scale * imp.k_rot * np.eye(3)
    K[3:, 3:] = imp.max_stiffness * np.eye(3)
    D = np.zeros((6, 6))
    D[:3, :3] = imp.d_r * (np.eye(3) - np.outer(z, z)) + imp.d_roll * np.outer(z, z)
    D[3:, 3:] = imp.d_p * np.eye(3)
    Minv = np.linalg.inv(M)
    lam = np.linalg.inv(J @ Minv @ J.T)
    N = np.eye(7) - J.T @ (Minv @ J.T @ lam).T
    n = 7
    # The plant's joint damping B, implicit in its step: (M + dt B) q̇⁺ = M q̇ + dt τ.
    B = np.diag(default_joint_damping(plant, world.arm))
    S = np.linalg.inv(M + dt * B)
    # The safe fallback (gravity compensation, τ = g − D_f q̇, D_f = rate·diag M(HOME_Q)): a
    # damper alone, q̇⁺ = S (M − dt D_f) q̇.
    ctx_ref = _home_context(world, HOME_Q)
    with np.errstate(all="ignore"):  # a gain near the float range overflows: unstable
        D_f = imp.fallback_damping_rate * np.diag(np.diag(plant.CalcMassMatrix(ctx_ref)))
        Kq = J.T @ K @ J + imp.k_null * N + operator.stiffness * J_h.T @ J_h
        Dq = J.T @ D @ J + imp.d_null * N @ N.T + operator.damping * J_h.T @ J_h
        A_v = S @ (M - dt * Dq)
        A_q = -dt * S @ Kq
        A = np.block([[np.eye(n) + dt * A_q, dt * A_v], [A_q, A_v]])
        A_f = S @ (M - dt * D_f)
        MK = Minv @ Kq
        MD = Minv @ Dq
    fallback = float(np.max(np.abs(np.linalg.eigvals(A_f)))) if np.isfinite(A_f).all() else math.inf
    if not (np.isfinite(A).all() and np.isfinite(MK).all() and np.isfinite(MD).all()):
        inf = math.inf
        return dict(damping_rate=inf, spectral_radius=inf, fastest=inf, fallback_radius=fallback)
    rate = float(np.max(np.linalg.eigvals(MD).real) * dt)
    eig = np.linalg.eigvals(A)
    moving = eig[np.abs(eig - 1.0) > 1e-9]  # the integrators of zero-stiffness directions
    radius = float(np.max(np.abs(moving)))
    w2 = np.linalg.eigvals(MK).real
    return dict(
        damping_rate=rate,
        spectral_radius=radius,
        fastest=float(math.sqrt(max(w2.max(), 0.0)) * dt),
        fallback_radius=fallback,
    )


def sponge_stiffness(world: ArmWorld) -> tuple[float, float]:
    """(E·A/d_max in N/m, d_max in m) of the sponge pressed flat on a table: Drake's pressure
    field of a compliant hydroelastic box is p = E·d/d_max (d: depth inside the box, d_max: half
    its smallest size), so a face of area A pressed by δ carries F = E·A·δ/d_max, up to δ = d_max
    (the box compressed to its core)."""
    inspector = world.scene_graph.model_inspector()
    box = inspector.GetShape(world.sponge_geometry)
    modulus = inspector.GetProximityProperties(world.sponge_geometry).GetProperty(
        "hydroelastic", "hydroelastic_modulus"
    )
    sizes = sorted((box.width(), box.depth(), box.height()))
    d_max = sizes[0] / 2.0
    return float(modulus * sizes[1] * sizes[2] / d_max), float(d_max)


def dmp_step_radius(alpha_y: float, beta_y: float, frequency: float, dt: float) -> float:
    """Spectral radius of the DMP's semi-implicit Euler step of eqs. (12)-(13) about its anchor,
    with h = Ω·dt: z⁺ = (1 − hα_y) z − hα_yβ_y e, e⁺ = e + h z⁺ (S3)."""
    h = frequency * dt
    with np.errstate(all="ignore"):
        A = np.array(
            [
                [1.0 - h * h * alpha_y * beta_y, h * (1.0 - h * alpha_y)],
                [-h * alpha_y * beta_y, 1.0 - h * alpha_y],
            ]
        )
    if not np.isfinite(A).all():
        return math.inf
    return float(np.max(np.abs(np.linalg.eigvals(A))))


def _loop_ok(fig) -> bool:
    return fig["damping_rate"] <= MAX_DAMPING_RATE and fig["spectral_radius"] <= MAX_SPECTRAL_RADIUS


def approach_gap(scenario: Scenario, tip: np.ndarray) -> float:
    """How far the tool tip ``tip`` [m] must travel to reach the table along the normal the
    force law presses on [m]: the table's with ``task.surface_normal.mode: known``, else the
    guessed ``task.force_controlled_axis`` e_a, (n · (p − c)) / (n · e_a), c the table's centre."""
    table = scenario.table
    assert table is not None
    n = np.asarray(table.unit_normal())
    surface = np.array([*TABLE_VISUAL_CENTER_XY, table.height])
    gap = float(n.dot(tip - surface))
    axis = scenario.task.force_axis_index()
    if scenario.task.surface_normal.mode == "estimated" and axis is not None:
        gap /= float(n[axis])
    return gap


def _where(scenario_where, field, value, reason):
    return ScenarioError(f"{scenario_where}: {field} = {value!r} is out of range: {reason}")


def check_feasible(
    scenario: Scenario, where: str = "scenario", world: ArmWorld | None = None
) -> dict:
    """Raise :class:`ScenarioError` for a scenario the arm cannot run (module docstring);
    return the measured figures (``reach``, ``damping_rate``, ``spectral_radius``)."""
    task = scenario.task
    dt = task.time_step
    q_home = np.radians(task.home_joint_positions_deg)
    if world is None:
        world = add_arm_world(DiagramBuilder(), time_step=dt)
    geo = arm_geometry(world, q_home)
    d_min, d_max = geo.reach()
    learned = task.learned_axis_indices()
    force_axis = task.force_axis_index()

    # Table clearance / approach at the start.
    table = scenario.table
    if table is not None:
        n = np.asarray(table.unit_normal())
        surface = np.array([*TABLE_VISUAL_CENTER_XY, table.height])
        gap = float(n.dot(geo.tip - surface))
        if force_axis is not None:
            # The approach runs along the normal the robot uses: the true one when it is told
            # it, else its guess (the force-controlled axis), which meets a tilted plane
            # 1/cos(tilt) further away.
            gap = approach_gap(scenario, geo.tip)
        if force_axis is None:
            if gap < TABLE_CLEARANCE:
                raise _where(
                    where,
                    "table.height",
                    table.height,
                    f"the tool tip at the home pose is {abs(gap) * 1e3:.1f} mm "
                    f"{'above' if gap >= 0 else 'below'} the table top; without force "
                    f"control it must start >= {TABLE_CLEARANCE * 1e3:g} mm above it "
                    "(a table above the tool would throw it out)",
                )
        else:
            fc = task.force_control
            k_sponge, core = sponge_stiffness(world)
            compression = fc.set_point / k_sponge / core
            if compression > MAX_SPONGE_COMPRESSION:
                raise _where(
                    where,
                    "task.force_control.set_point",
                    fc.set_point,
                    f"held at the set-point the sponge would be compressed by "
                    f"{fc.set_point / k_sponge * 1e3:.1f} mm, {compression:.0%} of its "
                    f"{core * 1e3:g} mm core (E·A/d_max = {k_sponge:.0f} N/m); it must be "
                    f"<= {MAX_SPONGE_COMPRESSION:.0%}, a set-point <= "
                    f"{MAX_SPONGE_COMPRESSION * k_sponge * core:.1f} N",
                )
            reach = fc.travel_limit - fc.travel_fade - 0.002
            if not 0.0 < gap <= reach:
                raise _where(
                    where,
                    "table.height",
                    table.height,
                    f"the tool tip at the home pose is {abs(gap) * 1e3:.1f} mm "
                    f"{'above' if gap >= 0 else 'below'} the surface; for force-controlled wiping "
                    "it "
                    "must start above it and "
                    f"within {reach * 1e3:.1f} mm (task.force_control.travel_limit - "
                    "travel_fade, less 2 mm for the sponge to feel the contact)",
                )

    # The DMP reproduces the taught curve scaled by its amplitude r about the anchor (eq. 12):
    # with r != 1 the curves are checked as taught, then as reproduced.
    r = task.dmp.amplitude
    blame = None

    def fail(field, value, reason):
        if blame is not None:
            field, value = blame
            reason = f"the DMP reproduces each curve scaled by its amplitude r (eq. 12): {reason}"
        return _where(where, field, value, reason)

    for scale in (1.0,) if r == 1.0 else (1.0, r):
        blame = None if scale == 1.0 else ("task.dmp.amplitude", r)
        for i, seg in enumerate(scenario.segments):
            pat = seg.pattern
            curve = intended_path(scenario, pat).closed_curve(720)
            if scale != 1.0:
                with np.errstate(all="ignore"):
                    curve = np.asarray(pat.center) + scale * (curve - np.asarray(pat.center))
                if not np.isfinite(curve).all():
                    raise fail("", None, "the scaled curve overflows the float range")
            pts = np.tile(geo.tip, (len(curve), 1))
            pts[:, learned] = curve[:, learned]
            step = np.linalg.norm(np.diff(np.vstack([curve, curve[:1]]), axis=0), axis=1)
            speed = float(step.max() * len(curve) * pat.frequency / (2 * math.pi))
            field = f"segments[{i}].pattern"
            if speed > MAX_PATTERN_SPEED:
                raise fail(
                    f"{field}.frequency",
                    pat.frequency,
                    f"the intended curve's peak speed is {speed:.2f} m/s (size × "
                    f"frequency); it must be <= {MAX_PATTERN_SPEED:g} m/s",
                )
            wrist = pts + geo.wrist_from_tip
            d = np.linalg.norm(wrist - geo.shoulder, axis=1)
            azimuth = np.degrees(np.abs(np.arctan2(pts[:, 1], pts[:, 0])))
            worst = int(np.argmax(np.maximum(d - d_max, d_min - d)))
            if d.max() > d_max or d.min() < d_min:
                p = pts[worst]
                raise fail(
                    f"{field}.center",
                    pat.center,
                    f"the curve reaches ({p[0]:.3f}, {p[1]:.3f}, {p[2]:.3f}) m, where the "
                    f"wrist would be {d[worst]:.3f} m from the shoulder; the arm reaches "
                    f"{d_min:.3f}-{d_max:.3f} m (elbow bent {MIN_ELBOW_BEND:g}-"
                    f"{MAX_ELBOW_BEND:g} deg)",
                )
            if pts[:, 2].min() <= 0.0 or azimuth.max() > 170.0:
                raise fail(
                    f"{field}.center",
                    pat.center,
                    "the curve leaves the workspace: the tool tip must stay above the "
                    "mounting plane (z > 0) and within A1's ±170 deg",
                )
            # Joint speeds along the curve (36 points, every 10° of phase).
            sub = slice(0, len(curve), len(curve) // JOINT_SPEED_POINTS)
            vel = np.gradient(np.vstack([curve[-1:], curve, curve[:1]]), axis=0)[1:-1]
            vel *= len(curve) * pat.frequency / (2 * math.pi)
            tool_vel = np.zeros_like(vel)
            tool_vel[:, learned] = vel[:, learned]
            ratio = curve_joint_speeds(world, q_home, pts[sub], tool_vel[sub]) / np.asarray(
                VELOCITY_LIMITS
            )
            if ratio.max() > MAX_JOINT_SPEED_FRACTION:
                k, j = np.unravel_index(int(np.argmax(ratio)), ratio.shape)
                raise fail(
                    f"{field}.frequency",
                    pat.frequency,
                    f"following the intended curve needs joint A{j + 1} at {ratio[k, j]:.0%} of "
                    f"its speed limit ({ratio[k, j] * VELOCITY_LIMITS[j]:.2f} of "
                    f"{VELOCITY_LIMITS[j]:.2f} rad/s, at ({pts[sub][k][0]:.3f}, "
                    f"{pts[sub][k][1]:.3f}, {pts[sub][k][2]:.3f}) m); it must be <= "
                    f"{MAX_JOINT_SPEED_FRACTION:.0%} (a slower or smaller pattern, or one nearer "
                    "the middle of the reach)",
                )
            # The person's hand follows the whole curve (held axes at the centre's value) and
            # pulls the tool off its held home value: the hand spring k_h against the held
            # axis's spring k_held = min(k_max, max_stiffness), in series, the pull capped at
            # the hand's force_limit.
            held = [k for k in range(3) if k not in learned and k != force_axis]
            offset = np.zeros(3)
            offset[held] = np.asarray(pat.center)[held] - geo.tip[held]
            gap = float(np.linalg.norm(offset))
            k_held = min(task.role_allocation.k_max, task.impedance.max_stiffness)
            op = scenario.operator
            pull = min(gap * op.stiffness * k_held / (op.stiffness + k_held), op.force_limit)
            if table is not None and force_axis is None:
                n = np.asarray(table.unit_normal())
                surface = np.array([*TABLE_VISUAL_CENTER_XY, table.height])
                moved = offset * (pull / k_held / gap) if gap > 0.0 else offset
                low = float(((pts + moved - surface) @ n).min())
                if low < TABLE_CLEARANCE:
                    raise fail(
                        f"{field}.center",
                        pat.center,
                        f"the curve passes {-low * 1e3:.1f} mm into the table (held axes "
                        f"at the home pose, moved {np.linalg.norm(moved) * 1e3:.1f} mm by the "
                        f"person's pull towards the centre); it must stay >= "
                        f"{TABLE_CLEARANCE * 1e3:g} mm above it",
                    )
            # Pulled all the time at ‖F_h‖ ≥ λ₂, eq. (4) can no longer raise κ.
            if pull >= task.role_allocation.lambda_2:
                k = int(np.argmax(np.abs(offset)))
                axis = "xyz"[k]
                raise fail(
                    f"{field}.center",
                    pat.center,
                    f"the centre is {abs(offset[k]) * 1e3:.1f} mm from where the "
                    f"robot holds {axis} ({geo.tip[k]:.3f} m, {axis} is not in "
                    f"task.learned_axes): the person would pull the held axis with {pull:.1f} N, "
                    f">= λ₂ = {task.role_allocation.lambda_2:g} N, and κ could never rise; centre "
                    f"the pattern on the held axis or learn {axis}",
                )

    imp, op = task.impedance, scenario.operator
    fig = loop_figures(world, q_home, dt, imp, op)
    if not _loop_ok(fig):
        defaults_imp, defaults_op = ImpedanceParams(), OperatorParams()
        candidates = [("task.time_step", "time_step", dt)]
        candidates += [
            (f"task.impedance.{k}", k, getattr(imp, k))
            for k in ("k_rot", "d_r", "d_roll", "d_p", "max_stiffness", "d_null", "k_null")
        ]
        candidates += [(f"operator.{k}", k, getattr(op, k)) for k in ("stiffness", "damping")]
        blamed = None
        for field, name, value in candidates:
            if field == "task.time_step":
                trial = loop_figures(world, q_home, 1e-3, imp, op)
            elif field.startswith("operator."):
                trial = loop_figures(
                    world,
                    q_home,
                    dt,
                    imp,
                    dataclasses.replace(op, **{name: getattr(defaults_op, name)}),
                )
            else:
                trial = loop_figures(
                    world,
                    q_home,
                    dt,
                    dataclasses.replace(imp, **{name: getattr(defaults_imp, name)}),
                    op,
                )
            if _loop_ok(trial):
                blamed = (field, value)
                break
        field, value = blamed or ("task.impedance", "(these gains together)")
        raise _where(
            where,
            field,
            value,
            f"the sampled control loop (S1) at the home pose is unstable: damping "
            f"rate max eig(M⁻¹D)·dt = {fig['damping_rate']:.2f} (must be <= "
            f"{MAX_DAMPING_RATE:g}), spectral radius {fig['spectral_radius']:.4f} "
            f"(must be <= {MAX_SPECTRAL_RADIUS:g}), fastest mode ω·dt = "
            f"{fig['fastest']:.2f}",
        )
    if fig["fallback_radius"] > MAX_SPECTRAL_RADIUS:
        default_rate = ImpedanceParams().fallback_damping_rate
        trial = loop_figures(
            world, q_home, dt, dataclasses.replace(imp, fallback_damping_rate=default_rate), op
        )
        field, value = (
            ("task.impedance.fallback_damping_rate", imp.fallback_damping_rate)
            if trial["fallback_radius"] <= MAX_SPECTRAL_RADIUS
            else ("task.time_step", dt)
        )
        raise _where(
            where,
            field,
            value,
            f"the safe fallback's damping (S2) at the home pose is unstable: spectral radius "
            f"{fig['fallback_radius']:.4f} of its velocity map (must be <= "
            f"{MAX_SPECTRAL_RADIUS:g}; a stopped arm would oscillate)",
        )
    dmp, osc = task.dmp, task.oscillators
    radius = dmp_step_radius(dmp.alpha_y, dmp.beta_y, osc.max_frequency, dt)
    if radius > MAX_SPECTRAL_RADIUS:
        current = dict(alpha_y=dmp.alpha_y, beta_y=dmp.beta_y, frequency=osc.max_frequency)
        field, value = "task.time_step", dt
        for name, key, default in (
            ("task.dmp.alpha_y", "alpha_y", DmpParams().alpha_y),
            ("task.dmp.beta_y", "beta_y", DmpParams().beta_y),
            ("task.oscillators.max_frequency", "frequency", OscillatorParams().max_frequency),
        ):
            if dmp_step_radius(dt=dt, **{**current, key: default}) <= MAX_SPECTRAL_RADIUS:
                field, value = name, current[key]
                break
        raise _where(
            where,
            field,
            value,
            f"the DMP's integration step (S3) diverges at the largest frequency the oscillators "
            f"allow (max_frequency = {osc.max_frequency:g} rad/s): spectral radius {radius:.4f} "
            f"(must be <= {MAX_SPECTRAL_RADIUS:g})",
        )
    return dict(reach=(d_min, d_max), dmp_radius=radius, **fig)


__all__ = [
    "arm_geometry",
    "check_feasible",
    "curve_joint_speeds",
    "dmp_step_radius",
    "loop_figures",
    "sponge_stiffness",
]
