"""Metrics of a run, per operator segment and for the whole run (``metrics.json``).

Definitions (SI units; a figure that does not apply is ``None``, written as JSON ``null``):

* ``time_to_yield`` — interventions only: time from the segment's start until κ < 0.1.
* ``time_to_automation`` — time from the segment's start until κ ≥ 0.99, counted after the yield
  for an intervention (before it κ is still high from the previous task).
* ``release_time`` — when the person's grip reached zero after letting go; the *autonomous window*
  runs from there to the next segment's start (or the end of the run).
* ``learned_frequency`` — Ω at the start of the autonomous window (at the segment's end if the
  person never let go); ``frequency_error`` its relative error to ``intended_frequency``, the
  person's rhythm then (:func:`person_frequency`: the pattern's frequency, or with a rhythm
  jitter the mean rate of its phase over the two nominal periods before).
* ``frequency_drift`` — |Ω(end) − Ω(start)| / Ω(start) over the autonomous window.
* ``autonomous_path_rms`` — RMS over the autonomous window of the tool tip's distance, in the
  pattern's plane, to the intended closed curve (phase-free).
* ``peak_operator_force`` — largest ‖force the person applied‖ in the segment;
  ``peak_estimated_force`` the largest ‖F_h‖ the robot estimated; ``max_z_deviation`` the
  largest |z − z(0)| of the tool tip in the segment when z is neither learned nor force-controlled.
* run level: ``tank_min``, ``tank_max``, ``max_z_deviation`` (largest |z − z(0)| of the tool tip
  when z is neither learned nor force-controlled), ``sim_time``, ``wall_time``,
  ``real_time_factor``.
* wiping (a force-controlled axis, :func:`wiping_metrics`), over the *autonomous part* (the union
  of the segments' autonomous windows): ``normal_force_mean`` and ``normal_force_rms_error``
  (RMS of f_n − f_sp) of the normal force the robot estimates (f_n = n · F_h, the force law's
  input), ``contact_lost`` (the contact force, as estimated or as the plant reports it, fell
  below the force law's ``contact_threshold`` at some sample), ``min_automation_after_release``
  (smallest κ), and for the record ``surface_force_mean`` (the plant's contact force along n),
  ``in_plane_force_rms``/``_max`` (‖in-plane F_h‖: the friction the robot feels),
  ``in_plane_error_rms``/``_max`` (‖p − p_d‖ on the learned axes), ``contact_time`` (first
  contact) and ``autonomous_path_rms`` (largest over the segments).
* surface normal (a run that logs the normal the robot follows, :func:`normal_metrics`),
  against the table's true normal (turned by its tilts): ``normal_error_deg`` (at the end),
  ``normal_convergence_time`` (first contact → within 2° for good), ``normal_error_max_deg`` (the
  largest after that, outside the 3 s after each tilt) and ``normal_tilt_recovery_times``.
  On such a surface the in-plane figures are taken in the estimated plane, and the path RMS of a
  ``surface`` pattern in the true plane of the table at the start.
* ``safety``, ``safety_events`` — the safety monitor's figures (torque-saturation time, peak
  joint speed against its limit, each breach), :func:`pa_drake.safety.safety_metrics`.
* ``floors_missed`` — the floors of :func:`floors_missed` the run misses, one line each (empty
  when it meets them all).
"""

import math

import numpy as np

from pa_drake.operator import IntendedPath, intended_path
from pa_drake.safety import safety_metrics, safety_summary
from pa_drake.scenario import PatternConfig, Scenario, hinge_normal

AUTOMATED = 0.99
YIELDED = 0.1


def _first(t, mask, after):
    idx = np.flatnonzero(mask & (t >= after))
    return float(t[idx[0]]) if idx.size else None


def curve_distance(points_uv: np.ndarray, curve_uv: np.ndarray) -> np.ndarray:
    """Distance of each point to a closed polyline (both (K, 2)) [m]."""
    a = curve_uv
    b = np.roll(curve_uv, -1, axis=0)
    ab = b - a
    denom = np.maximum((ab * ab).sum(1), 1e-30)
    d = np.empty(len(points_uv))
    for start in range(0, len(points_uv), 512):
        p = points_uv[start : start + 512, None, :]
        s = np.clip(((p - a) * ab).sum(-1) / denom, 0.0, 1.0)
        proj = a + s[..., None] * ab
        d[start : start + 512] = np.sqrt(((p - proj) ** 2).sum(-1)).min(1)
    return d


def person_frequency(path: IntendedPath, tau: float) -> float:
    """The person's rhythm at ``tau`` s into the segment: the mean rate of the pattern's phase
    over the two nominal periods before it [rad/s]; the pattern's ``frequency`` when the rhythm
    is steady (no ``frequency_jitter``)."""
    pattern = path.pattern
    span = min(2.0 * 2.0 * math.pi / pattern.frequency, tau)
    if pattern.frequency_jitter <= 0 or span <= 0:
        return float(pattern.frequency)
    return (path.phase(tau) - path.phase(tau - span)) / span


def segment_metrics(scenario: Scenario, signals: dict) -> list[dict]:
    t = signals["time"]
    kappa = signals["automation_level"][:, 0]
    omega = signals["common_frequency"][:, 0]
    grip = signals["grip"][:, 0]
    pos = signals["tool_position"]
    hand = np.linalg.norm(signals["hand_force"], axis=1)
    fh = np.linalg.norm(signals["external_force"], axis=1)
    t_end = float(t[-1])
    learned = set(int(a) for a in signals["learned_axes"])
    z_held = 2 not in learned and scenario.task.force_axis_index() != 2
    out = []
    segs = scenario.segments
    for i, seg in enumerate(segs):
        start = seg.start
        if start > t_end:
            break
        stop = segs[i + 1].start if i + 1 < len(segs) else t_end
        in_seg = (t >= start) & (t <= stop)
        yield_t = None
        auto_from = start
        if i > 0:
            y = _first(t, (kappa < YIELDED) & in_seg, start)
            yield_t = None if y is None else y - start
            auto_from = y if y is not None else math.inf
        a = (
            _first(t, (kappa >= AUTOMATED) & in_seg, auto_from)
            if math.isfinite(auto_from)
            else None
        )
        # Release: grip was up during the segment and came back to zero.
        gripped = np.flatnonzero(in_seg & (grip > 0.5))
        release = None
        if gripped.size:
            after = np.flatnonzero(in_seg & (t > t[gripped[-1]]) & (grip <= 0.0))
            if after.size:
                release = float(t[after[0]])
        path = intended_path(scenario, seg.pattern)
        entry = dict(
            index=i,
            start=start,
            shape=seg.pattern.shape,
            intended_frequency=seg.pattern.frequency,
            learned_frequency=None,
            frequency_error=None,
            time_to_automation=None if a is None else a - start,
            time_to_yield=yield_t,
            release_time=release,
            autonomous_duration=None,
            autonomous_path_rms=None,
            frequency_drift=None,
            peak_operator_force=float(hand[in_seg].max()) if in_seg.any() else None,
            peak_estimated_force=float(fh[in_seg].max()) if in_seg.any() else None,
            min_automation_after_release=None,
            max_z_deviation=float(np.abs(pos[in_seg, 2] - pos[0, 2]).max())
            if z_held and in_seg.any()
            else None,
        )
        if release is not None and stop - release > 0.5:
            win = (t >= release) & (t <= stop)
            w_omega = omega[win]
            entry["autonomous_duration"] = stop - release
            entry["learned_frequency"] = float(w_omega[0])
            entry["frequency_drift"] = float(abs(w_omega[-1] - w_omega[0]) / w_omega[0])
            curve = path.plane_coordinates(path.closed_curve(2048, tau=release - start))
            d = curve_distance(path.plane_coordinates(pos[win]), curve)
            entry["autonomous_path_rms"] = float(np.sqrt(np.mean(d * d)))
            entry["min_automation_after_release"] = float(kappa[win].min())
        else:
            entry["learned_frequency"] = float(omega[in_seg][-1]) if in_seg.any() else None
        if entry["learned_frequency"] is not None:
            at = (release if entry["autonomous_duration"] is not None else stop) - start
            intended = person_frequency(path, at)
            entry["intended_frequency"] = intended
            entry["frequency_error"] = abs(entry["learned_frequency"] - intended) / intended
        out.append(entry)
    return out


def run_metrics(scenario: Scenario, signals: dict, wall_time: float) -> dict:
    t = signals["time"]
    tank = signals["tank_energy"][:, 0]
    pos = signals["tool_position"]
    learned = set(int(a) for a in signals["learned_axes"])
    force_axis = scenario.task.force_axis_index()
    z_dev = (
        float(np.abs(pos[:, 2] - pos[0, 2]).max()) if 2 not in learned and force_axis != 2 else None
    )
    sim_time = float(t[-1])
    segments = segment_metrics(scenario, signals)
    out = dict(
        segments=segments,
        tank_min=float(tank.min()),
        tank_max=float(tank.max()),
        max_z_deviation=z_dev,
        fallback_steps=int((signals["fallback_active"][:, 0] > 0).sum()),
        sim_time=sim_time,
        wall_time=float(wall_time),
        real_time_factor=sim_time / wall_time if wall_time > 0 else None,
    )
    if force_axis is not None and "normal_force" in signals:
        out.update(wiping_metrics(scenario, signals, segments))
    if "surface_normal" in signals:
        contact = out.get("contact_time")
        out.update(
            normal_metrics(scenario, signals, contact if isinstance(contact, float) else None)
        )
    out.update(safety_metrics(signals))
    out["floors_missed"] = floors_missed(scenario, out)
    return out


def autonomous_mask(scenario: Scenario, signals: dict, segments: list[dict]) -> np.ndarray:
    """Samples in the autonomous windows: from each release to the next segment (or the end)."""
    t = signals["time"]
    mask = np.zeros(len(t), dtype=bool)
    for s in segments:
        if s["release_time"] is None:
            continue
        i = s["index"]
        stop = scenario.segments[i + 1].start if i + 1 < len(scenario.segments) else t[-1]
        mask |= (t >= s["release_time"]) & (t <= stop)
    return mask


def wiping_metrics(
    scenario: Scenario, signals: dict, segments: list[dict], mask: np.ndarray | None = None
) -> dict:
    """The normal-force and friction figures of the wiping task over the autonomous part
    (or over ``mask``); see the module docstring."""
    t = signals["time"]
    fc = scenario.task.force_control
    n = true_normals(scenario, signals)
    axes = [int(a) for a in signals["learned_axes"]]
    if mask is None:
        mask = autonomous_mask(scenario, signals, segments)
    fn = signals["normal_force"][:, 0]
    contact = signals["contact"][:, 0]
    hit = np.flatnonzero(contact > 0.5)
    out = dict(
        normal_force_mean=None,
        normal_force_rms_error=None,
        normal_force_min=None,
        normal_force_max=None,
        contact_lost=None,
        min_automation_after_release=None,
        surface_force_mean=None,
        in_plane_force_rms=None,
        in_plane_force_max=None,
        in_plane_error_rms=None,
        in_plane_error_max=None,
        contact_time=float(t[hit[0]]) if hit.size else None,
        autonomous_path_rms=None,
        autonomous_time=float(mask.sum()) * (float(t[1] - t[0]) if len(t) > 1 else 0.0),
    )
    rms = [s["autonomous_path_rms"] for s in segments if s["autonomous_path_rms"] is not None]
    if rms:
        out["autonomous_path_rms"] = float(max(rms))
    if not mask.any():
        return out
    f = fn[mask]
    nm = n[mask]
    true_fn = np.einsum("ij,ij->i", signals["surface_contact_force"][mask], nm)
    fh = signals["external_force"][mask]
    # ‖F_h − (F_h · n) n‖: the in-plane part (the world's plane axes for a level table).
    f_xy = np.linalg.norm(fh - np.einsum("ij,ij->i", fh, nm)[:, None] * nm, axis=1)
    if scenario.task.surface_normal.mode == "known" and not scenario.table.tilts:
        plane = [k for k in range(3) if k != scenario.task.force_axis_index()]
        if np.allclose(n[0], np.eye(3)[scenario.task.force_axis_index()]):
            f_xy = np.linalg.norm(fh[:, plane], axis=1)
    gap = signals["tool_position"][mask] - signals["desired_position"][mask]
    if "surface_normal" in signals:  # ‖p − p_d‖ in the estimated plane
        ne = signals["surface_normal"][mask]
        err = np.linalg.norm(gap - np.einsum("ij,ij->i", gap, ne)[:, None] * ne, axis=1)
    else:
        err = np.linalg.norm(gap[:, axes], axis=1)
    out.update(
        normal_force_mean=float(f.mean()),
        normal_force_rms_error=float(np.sqrt(np.mean((f - fc.set_point) ** 2))),
        normal_force_min=float(f.min()),
        normal_force_max=float(f.max()),
        contact_lost=bool(f.min() < fc.contact_threshold or true_fn.min() < fc.contact_threshold),
        min_automation_after_release=float(signals["automation_level"][mask, 0].min()),
        surface_force_mean=float(true_fn.mean()),
        in_plane_force_rms=float(np.sqrt(np.mean(f_xy**2))),
        in_plane_force_max=float(f_xy.max()),
        in_plane_error_rms=float(np.sqrt(np.mean(err**2))),
        in_plane_error_max=float(err.max()),
    )
    return out


#: Floors of the paper's free-space experiment (§3.1, Fig. 3), stricter than ``TASK_FLOORS``
#: where the paper's figure allows (z held within 2 mm, Ω frozen, 10 s alone).
FREE_SPACE_FLOORS = dict(
    frequency_error=0.03,
    time_to_automation=20.0,
    autonomous_duration=10.0,
    circle_path_rms=0.005,
    figure8_path_rms=0.010,
    frequency_drift=0.005,
    time_to_yield=2.0,
    max_z_deviation=0.002,
)

#: Floors of the paper's wiping experiment (§3.2, Fig. 4) over the autonomous part, checked by
#: ``check_wiping_floors`` (the free-space floors apply too: κ ≥ 0.99 within 20 s of the
#: demonstration's start, 5 mm path RMS for a non-figure-8 shape).
WIPING_FLOORS = dict(
    set_point=10.0,
    normal_force_mean_error=0.5,
    normal_force_rms_error=1.5,
    min_automation_after_release=0.95,
)


def check_wiping_floors(metrics: dict, floors: dict = WIPING_FLOORS) -> list[str]:
    """The wiping floors a run misses (empty when it meets them all)."""
    fails = []
    mean = metrics.get("normal_force_mean")
    if mean is None or abs(mean - floors["set_point"]) > floors["normal_force_mean_error"]:
        fails.append(
            f"normal force mean {mean} N not within {floors['normal_force_mean_error']}"
            f" N of {floors['set_point']} N"
        )
    rms = metrics.get("normal_force_rms_error")
    if rms is None or rms >= floors["normal_force_rms_error"]:
        fails.append(f"normal force RMS error {rms} N >= {floors['normal_force_rms_error']} N")
    if metrics.get("contact_lost") is not False:
        fails.append(f"contact lost during autonomous wiping: {metrics.get('contact_lost')}")
    k = metrics.get("min_automation_after_release")
    if k is None or k < floors["min_automation_after_release"]:
        fails.append(f"κ after release fell to {k} < {floors['min_automation_after_release']}")
    return fails


#: The floors every run is held to (``floors_missed``), scaled with the task where the task sets
#: the scale: the time to automation with the basic period, the path error with the extent.
TASK_FLOORS = dict(
    frequency_error=0.03,
    time_to_automation=20.0,
    automation_periods=4.0,
    path_rms=0.003,
    path_rms_per_extent=0.03,
    time_to_yield=2.0,
    normal_force_mean_error=0.5,
    normal_convergence=3.0,
    normal_convergence_line=6.0,
    normal_tilt_recovery=3.0,
)


def pattern_extent(pattern: PatternConfig) -> float:
    """Largest extent of the intended closed curve along either axis of its plane [m] (the
    same in any orthonormal basis of a ``surface`` plane)."""
    path = IntendedPath(pattern, surface_basis=np.eye(3)[:2])
    curve = path.plane_coordinates(path.closed_curve(2048))
    return float(np.ptp(curve, axis=0).max())


def true_normals(scenario: Scenario, signals: dict) -> np.ndarray:
    """The table's true unit normal at each sample (K, 3): ``table.normal``, turned by the
    hinges' logged angles for a tilting table (pa_drake.scenario.hinge_normal)."""
    n0 = scenario.table.unit_normal()
    k = len(signals["time"])
    if not scenario.table.tilts or "table_position" not in signals:
        return np.tile(np.asarray(n0, dtype=float), (k, 1))
    angles = np.degrees(signals["table_position"][:, :2])
    return np.array([hinge_normal(n0, ax, ay) for ax, ay in angles])


def _angle_deg(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Angle between the rows of a and b (unit vectors) [deg], robust near 0."""
    cross = np.linalg.norm(np.cross(a, b), axis=1)
    return np.degrees(np.arctan2(cross, np.einsum("ij,ij->i", a, b)))


#: The estimate counts as converged while within this angle of the true normal [deg].
NORMAL_TOLERANCE_DEG = 2.0
#: After a tilt's end, the time the estimate has to follow it before its error counts again [s]
#: (the floor on the recovery).
TILT_WINDOW = 3.0


def _settled(t: np.ndarray, ok: np.ndarray, start: float, stop: float) -> float | None:
    """First time in [start, stop] from which ``ok`` holds until ``stop`` (None if never)."""
    win = (t >= start) & (t <= stop)
    idx = np.flatnonzero(win)
    if not idx.size:
        return None
    bad = idx[~ok[idx]]
    if not bad.size:
        return float(t[idx[0]])
    after = idx[idx > bad[-1]]
    return float(t[after[0]]) if after.size else None


def normal_metrics(scenario: Scenario, signals: dict, contact_time: float | None) -> dict:
    """The surface-normal estimate against the table's true normal (angles in degrees).

    ``normal_error_deg``: the angle at the end of the run; ``normal_convergence_time``: from the
    first contact to the first sample from which the error stays within
    :data:`NORMAL_TOLERANCE_DEG` until the first tilt starts (or the end; None when never);
    ``normal_error_max_deg``: the largest error after that, leaving out each tilt's window, from
    its start to :data:`TILT_WINDOW` s after its end; ``normal_tilt_recovery_times``: per tilt,
    from its end to the first sample from which the error stays within the tolerance until the
    next tilt (or the end; None when never).
    """
    t = signals["time"]
    err = _angle_deg(signals["surface_normal"], true_normals(scenario, signals))
    ok = err <= NORMAL_TOLERANCE_DEG
    tilts = scenario.table.tilts
    end = float(t[-1])
    out: dict = dict(
        normal_error_deg=float(err[-1]),
        normal_convergence_time=None,
        normal_error_max_deg=None,
        normal_tilt_recovery_times=[None] * len(tilts) if tilts else None,
    )
    if contact_time is None:
        return out
    settled = _settled(t, ok, contact_time, tilts[0].start if tilts else end)
    if settled is None:
        return out
    out["normal_convergence_time"] = settled - contact_time
    keep = t >= settled
    for i, tilt in enumerate(tilts):
        tilt_end = tilt.start + tilt.duration
        stop = tilts[i + 1].start if i + 1 < len(tilts) else end
        back = _settled(t, ok, tilt_end, stop)
        out["normal_tilt_recovery_times"][i] = None if back is None else back - tilt_end
        keep &= ~((t >= tilt.start) & (t <= tilt_end + TILT_WINDOW))
    out["normal_error_max_deg"] = float(err[keep].max()) if keep.any() else None
    return out


def floors_missed(scenario: Scenario, metrics: dict, floors: dict = TASK_FLOORS) -> list[str]:
    """The floors a run misses, one line each (empty when it meets them all).

    Per segment: learned Ω within 3 % of the basic frequency; κ ≥ 0.99 within
    max(20 s, 4 basic periods) of the segment's start; for an intervention, κ < 0.1 within 2 s of
    its start; while the robot runs alone, path RMS ≤ 3 mm + 3 % of the pattern's largest extent.
    The run: tank energy within [0, p̄]; wiping, the normal force mean over the autonomous part
    within 0.5 N of the set-point and no contact lost.
    """
    fails = []
    for s in metrics["segments"]:
        seg = scenario.segments[s["index"]]
        tag = f"segment {s['index']} ({s['shape']})"
        fe = s["frequency_error"]
        if fe is None or fe > floors["frequency_error"]:
            fails.append(
                f"{tag}: learned frequency error {_fmt(fe, 100)} % > "
                f"{floors['frequency_error'] * 100:g} %"
                if fe is not None
                else f"{tag}: no learned frequency"
            )
        limit = max(
            floors["time_to_automation"],
            floors["automation_periods"] * 2 * math.pi / seg.pattern.frequency,
        )
        tta = s["time_to_automation"]
        if tta is None or tta > limit:
            fails.append(
                f"{tag}: time to automation {_fmt(tta, 1, 1)} s > {limit:.1f} s"
                if tta is not None
                else f"{tag}: κ never reached {AUTOMATED:g}"
            )
        if s["index"] > 0:
            tty = s["time_to_yield"]
            if tty is None or tty > floors["time_to_yield"]:
                fails.append(
                    f"{tag}: time to yield {_fmt(tty)} s > {floors['time_to_yield']:g} s"
                    if tty is not None
                    else f"{tag}: κ never fell below {YIELDED:g}"
                )
        rms = s["autonomous_path_rms"]
        if rms is not None:
            limit = floors["path_rms"] + floors["path_rms_per_extent"] * pattern_extent(seg.pattern)
            if rms > limit:
                fails.append(f"{tag}: path RMS alone {rms * 1e3:.2f} mm > {limit * 1e3:.2f} mm")
    capacity = scenario.task.tank.capacity
    if metrics["tank_min"] < 0 or metrics["tank_max"] > capacity:
        fails.append(
            f"tank left [0, {capacity:g}] J: [{metrics['tank_min']:.3f}, "
            f"{metrics['tank_max']:.3f}] J"
        )
    if "normal_force_mean" in metrics:
        set_point = scenario.task.force_control.set_point
        mean = metrics["normal_force_mean"]
        if mean is None or abs(mean - set_point) > floors["normal_force_mean_error"]:
            fails.append(
                f"normal force mean {_fmt(mean, 1, 3)} N not within "
                f"{floors['normal_force_mean_error']:g} N of {set_point:g} N"
            )
        if metrics.get("contact_lost") is not False:
            fails.append(f"contact lost while the robot wiped alone: {metrics.get('contact_lost')}")
    if "normal_error_deg" in metrics:
        fails.extend(_normal_floors(scenario, metrics, floors))
    return fails


def _normal_floors(scenario: Scenario, metrics: dict, floors: dict) -> list[str]:
    """The surface-normal estimate's floors: within 2° of the truth for good (until the first
    tilt) within 3 s of the first contact (6 s when the first pattern is a straight stroke),
    after that within 2° except in the 3 s that follow a tilt, and within 2° for good 3 s after
    each tilt."""
    fails = []
    tol = NORMAL_TOLERANCE_DEG
    line = scenario.segments[0].pattern.shape == "line"
    limit = floors["normal_convergence_line" if line else "normal_convergence"]
    tc = metrics["normal_convergence_time"]
    if tc is None or tc > limit:
        fails.append(
            f"surface normal within {tol:g} deg for good after {_fmt(tc, 1, 1)} s of contact "
            f"> {limit:g} s"
            if tc is not None
            else f"surface normal never within {tol:g} deg of the truth"
        )
    worst = metrics["normal_error_max_deg"]
    if worst is not None and worst > tol:
        fails.append(f"surface normal error after convergence {worst:.2f} deg > {tol:g} deg")
    for i, rec in enumerate(metrics.get("normal_tilt_recovery_times") or []):
        if rec is None or rec > floors["normal_tilt_recovery"]:
            fails.append(
                f"tilt {i}: surface normal within {tol:g} deg {_fmt(rec, 1, 1)} s after the tilt "
                f"> {floors['normal_tilt_recovery']:g} s"
                if rec is not None
                else f"tilt {i}: surface normal never back within {tol:g} deg"
            )
    return fails


def _fmt(x, scale=1.0, digits=2):
    return "—" if x is None else f"{x * scale:.{digits}f}"


def summary_text(metrics: dict) -> str:
    """A short human-readable table of the metrics."""
    lines = [
        "seg shape    ω_int   Ω_learned  err%   t_auto  t_yield  auto_s  path_rms_mm  "
        "drift%  F_peak"
    ]
    for s in metrics["segments"]:
        lines.append(
            f"{s['index']:>3} {s['shape']:<8} {s['intended_frequency']:>5.2f}  "
            f"{_fmt(s['learned_frequency'], 1, 3):>9}  {_fmt(s['frequency_error'], 100):>5}  "
            f"{_fmt(s['time_to_automation'], 1, 1):>6}  {_fmt(s['time_to_yield'], 1, 2):>7}  "
            f"{_fmt(s['autonomous_duration'], 1, 1):>6}  "
            f"{_fmt(s['autonomous_path_rms'], 1e3):>11}  "
            f"{_fmt(s['frequency_drift'], 100, 3):>6}  {_fmt(s['peak_operator_force'], 1, 1):>6}"
        )
    lines.append(
        f"tank [{metrics['tank_min']:.3f}, {metrics['tank_max']:.3f}] J, max z deviation "
        f"{_fmt(metrics['max_z_deviation'], 1e3)} mm, {metrics['sim_time']:.1f} s simulated in "
        f"{metrics['wall_time']:.1f} s (real-time factor {_fmt(metrics['real_time_factor'])})"
    )
    if "normal_force_mean" in metrics:
        m = metrics
        lines.append(
            f"wiping (autonomous part, {_fmt(m['autonomous_time'], 1, 1)} s): normal force mean "
            f"{_fmt(m['normal_force_mean'], 1, 3)} N, RMS error "
            f"{_fmt(m['normal_force_rms_error'], 1, 3)} N, range "
            f"[{_fmt(m['normal_force_min'])}, {_fmt(m['normal_force_max'])}] N, contact lost "
            f"{m['contact_lost']}, min κ {_fmt(m['min_automation_after_release'], 1, 4)}, "
            f"in-plane F_h RMS {_fmt(m['in_plane_force_rms'])} N (max "
            f"{_fmt(m['in_plane_force_max'])}), in-plane error RMS "
            f"{_fmt(m['in_plane_error_rms'], 1e3)} mm (max {_fmt(m['in_plane_error_max'], 1e3)})"
            f", first contact at {_fmt(m['contact_time'], 1, 3)} s"
        )
    if metrics.get("safety") is not None:
        lines.append(safety_summary(metrics))
    return "\n".join(lines)
