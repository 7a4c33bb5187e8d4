"""Metrics of a run, per operator segment and for the whole run (``metrics.json``).

Definitions (SI units; a figure that does not apply is ``None``, written as JSON ``null``):

* ``time_to_yield`` — interventions only: time from the segment's start until κ < 0.1.
* ``time_to_automation`` — time from the segment's start until κ ≥ 0.99, counted after the yield
  for an intervention (before it κ is still high from the previous task).
* ``release_time`` — when the person's grip reached zero after letting go; the *autonomous window*
  runs from there to the next segment's start (or the end of the run).
* ``learned_frequency`` — Ω at the start of the autonomous window (at the segment's end if the
  person never let go); ``frequency_error`` its relative error to ``intended_frequency``.
* ``frequency_drift`` — |Ω(end) − Ω(start)| / Ω(start) over the autonomous window.
* ``autonomous_path_rms`` — RMS over the autonomous window of the tool tip's distance, in the
  pattern's plane, to the intended closed curve (phase-free).
* ``peak_operator_force`` — largest ‖force the person applied‖ in the segment; ``peak_estimated_force``
  the largest ‖F_h‖ the robot estimated.
* run level: ``tank_min``, ``tank_max``, ``max_z_deviation`` (largest |z − z(0)| of the tool tip
  when z is not learned), ``sim_time``, ``wall_time``, ``real_time_factor``.
"""

import math

import numpy as np

from pa_drake.operator import IntendedPath
from pa_drake.scenario import PLANES, Scenario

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
        p = points_uv[start:start + 512, None, :]
        s = np.clip(((p - a) * ab).sum(-1) / denom, 0.0, 1.0)
        proj = a + s[..., None] * ab
        d[start:start + 512] = np.sqrt(((p - proj) ** 2).sum(-1)).min(1)
    return d


def segment_metrics(scenario: Scenario, signals: dict) -> list[dict]:
    t = signals["time"]
    kappa = signals["automation_level"][:, 0]
    omega = signals["common_frequency"][:, 0]
    grip = signals["grip"][:, 0]
    pos = signals["tool_position"]
    hand = np.linalg.norm(signals["hand_force"], axis=1)
    fh = np.linalg.norm(signals["external_force"], axis=1)
    t_end = float(t[-1])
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
        a = _first(t, (kappa >= AUTOMATED) & in_seg, auto_from) if math.isfinite(auto_from) else None
        # Release: grip was up during the segment and came back to zero.
        gripped = np.flatnonzero(in_seg & (grip > 0.5))
        release = None
        if gripped.size:
            after = np.flatnonzero(in_seg & (t > t[gripped[-1]]) & (grip <= 0.0))
            if after.size:
                release = float(t[after[0]])
        path = IntendedPath(seg.pattern)
        ax = PLANES[seg.pattern.plane]
        entry = dict(index=i, start=start, shape=seg.pattern.shape,
                     intended_frequency=seg.pattern.frequency, learned_frequency=None,
                     frequency_error=None, time_to_automation=None if a is None else a - start,
                     time_to_yield=yield_t, release_time=release, autonomous_duration=None,
                     autonomous_path_rms=None, frequency_drift=None,
                     peak_operator_force=float(hand[in_seg].max()) if in_seg.any() else None,
                     peak_estimated_force=float(fh[in_seg].max()) if in_seg.any() else None,
                     min_automation_after_release=None)
        if release is not None and stop - release > 0.5:
            win = (t >= release) & (t <= stop)
            w_omega = omega[win]
            entry["autonomous_duration"] = stop - release
            entry["learned_frequency"] = float(w_omega[0])
            entry["frequency_drift"] = float(abs(w_omega[-1] - w_omega[0]) / w_omega[0])
            curve = path.closed_curve(2048)[:, ax]
            d = curve_distance(pos[win][:, ax], curve)
            entry["autonomous_path_rms"] = float(np.sqrt(np.mean(d * d)))
            entry["min_automation_after_release"] = float(kappa[win].min())
        else:
            entry["learned_frequency"] = float(omega[in_seg][-1]) if in_seg.any() else None
        if entry["learned_frequency"] is not None:
            entry["frequency_error"] = (abs(entry["learned_frequency"] - seg.pattern.frequency)
                                        / seg.pattern.frequency)
        out.append(entry)
    return out


def run_metrics(scenario: Scenario, signals: dict, wall_time: float) -> dict:
    t = signals["time"]
    tank = signals["tank_energy"][:, 0]
    pos = signals["tool_position"]
    learned = set(int(a) for a in signals["learned_axes"])
    z_dev = float(np.abs(pos[:, 2] - pos[0, 2]).max()) if 2 not in learned else None
    sim_time = float(t[-1])
    return dict(
        segments=segment_metrics(scenario, signals),
        tank_min=float(tank.min()), tank_max=float(tank.max()),
        max_z_deviation=z_dev,
        fallback_steps=int((signals["fallback_active"][:, 0] > 0).sum()),
        sim_time=sim_time, wall_time=float(wall_time),
        real_time_factor=sim_time / wall_time if wall_time > 0 else None,
    )


#: Floors of the free-space experiment (paper §3.1, Fig. 3), checked by ``check_floors``.
FREE_SPACE_FLOORS = dict(frequency_error=0.03, time_to_automation=20.0,
                         autonomous_duration=10.0, circle_path_rms=0.005,
                         figure8_path_rms=0.010, frequency_drift=0.005, time_to_yield=2.0,
                         max_z_deviation=0.002)


def check_floors(metrics: dict, floors: dict = FREE_SPACE_FLOORS,
                 tank_capacity: float = 10.0) -> list[str]:
    """The list of floors a run misses (empty when it meets them all)."""
    fails = []
    for s in metrics["segments"]:
        tag = f"segment {s['index']} ({s['shape']})"
        fe = s["frequency_error"]
        if fe is None or fe > floors["frequency_error"]:
            fails.append(f"{tag}: learned frequency error {fe} > {floors['frequency_error']}")
        tta = s["time_to_automation"]
        if tta is None or tta > floors["time_to_automation"]:
            fails.append(f"{tag}: time to automation {tta} > {floors['time_to_automation']} s")
        if s["index"] > 0:
            tty = s["time_to_yield"]
            if tty is None or tty > floors["time_to_yield"]:
                fails.append(f"{tag}: time to yield {tty} > {floors['time_to_yield']} s")
        if s["release_time"] is not None:
            ad = s["autonomous_duration"]
            if ad is None or ad < floors["autonomous_duration"]:
                fails.append(f"{tag}: autonomous for {ad} s < {floors['autonomous_duration']} s")
            limit = floors["figure8_path_rms"] if s["shape"] == "figure8" else floors[
                "circle_path_rms"]
            rms = s["autonomous_path_rms"]
            if rms is None or rms > limit:
                fails.append(f"{tag}: path RMS {rms} m > {limit} m")
            fd = s["frequency_drift"]
            if fd is None or fd > floors["frequency_drift"]:
                fails.append(f"{tag}: frequency drift {fd} > {floors['frequency_drift']}")
    z = metrics["max_z_deviation"]
    if z is not None and z > floors["max_z_deviation"]:
        fails.append(f"z deviation {z} m > {floors['max_z_deviation']} m")
    if metrics["tank_min"] < 0 or metrics["tank_max"] > tank_capacity:
        fails.append(f"tank left [0, {tank_capacity}] J: [{metrics['tank_min']}, "
                     f"{metrics['tank_max']}]")
    return fails


def _fmt(x, scale=1.0, digits=2):
    return "—" if x is None else f"{x * scale:.{digits}f}"


def summary_text(metrics: dict) -> str:
    """A short human-readable table of the metrics."""
    lines = ["seg shape    ω_int   Ω_learned  err%   t_auto  t_yield  auto_s  path_rms_mm  "
             "drift%  F_peak"]
    for s in metrics["segments"]:
        lines.append(
            f"{s['index']:>3} {s['shape']:<8} {s['intended_frequency']:>5.2f}  "
            f"{_fmt(s['learned_frequency'], 1, 3):>9}  {_fmt(s['frequency_error'], 100):>5}  "
            f"{_fmt(s['time_to_automation'], 1, 1):>6}  {_fmt(s['time_to_yield'], 1, 2):>7}  "
            f"{_fmt(s['autonomous_duration'], 1, 1):>6}  {_fmt(s['autonomous_path_rms'], 1e3):>11}  "
            f"{_fmt(s['frequency_drift'], 100, 3):>6}  {_fmt(s['peak_operator_force'], 1, 1):>6}")
    lines.append(
        f"tank [{metrics['tank_min']:.3f}, {metrics['tank_max']:.3f}] J, max z deviation "
        f"{_fmt(metrics['max_z_deviation'], 1e3)} mm, {metrics['sim_time']:.1f} s simulated in "
        f"{metrics['wall_time']:.1f} s (real-time factor {_fmt(metrics['real_time_factor'])})")
    return "\n".join(lines)
