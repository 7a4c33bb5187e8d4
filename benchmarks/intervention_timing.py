"""How much the time to automation after an intervention depends on *when* the person intervenes.

Runs the first two segments of a scenario (default ``sims/free_space.yaml``: the taught circle,
then the intervention with a larger circle elsewhere) with the intervention's start moved over a
range of times, everything else unchanged, and prints per start time: the time from the
intervention's start until κ ≥ 0.99 (``time_to_automation``), until κ < 0.1 (``time_to_yield``),
the learned Ω and its error, the path RMS after the release, and the largest z deviation of
the tool tip (|z − z(0)|, the run-level metric) from the moved start on. Each run simulates up to
``--after`` seconds past the intervention's start.

The person's circle is a function of the time since the segment started, so moving the start
changes where on the taught circle the robot is (its phase) when the person takes over, and the
phase of the old motion against the new one.

Usage: ``.venv/bin/python benchmarks/intervention_timing.py [--starts 37 37.5 38 38.5 39 39.5]``
"""

from __future__ import annotations

import argparse
import dataclasses
import statistics
import sys
import time
from pathlib import Path

import numpy as np

from pa_drake.metrics import run_metrics
from pa_drake.run import simulate
from pa_drake.scenario import load_scenario, validate_scenario

ROOT = Path(__file__).resolve().parents[1]


def _fmt(value, scale=1.0, digits=1, unit=""):
    """A figure for the table; "—" for one that does not apply (None)."""
    return "—" if value is None else f"{value * scale:.{digits}f}{unit}"


def sweep(scenario_path: Path, segment: int, starts, after: float, stream=sys.stdout):
    base = load_scenario(scenario_path)
    if not 1 <= segment < len(base.segments):
        raise SystemExit(f"--segment = {segment} is out of range: the scenario has "
                         f"{len(base.segments)} segments; give 1..{len(base.segments) - 1}")
    rows = []
    stream.write(f"{scenario_path.name}, segment {segment} "
                 f"({base.segments[segment].pattern.shape} at "
                 f"{base.segments[segment].pattern.frequency} rad/s) started at each time below, "
                 f"{after:g} s simulated after it\n\n")
    stream.write("| start (s) | κ ≥ 0.99 after (s) | κ < 0.1 after (s) | learned Ω (rad/s) | "
                 "Ω error | path RMS alone (mm) | z deviation from the start on (mm) | wall (s) |\n"
                 "|---:|---:|---:|---:|---:|---:|---:|---:|\n")
    for start in starts:
        segments = list(base.segments[:segment + 1])
        segments[segment] = dataclasses.replace(segments[segment], start=float(start))
        scenario = validate_scenario(dataclasses.replace(
            base, segments=segments, duration=float(start) + after))
        t0 = time.perf_counter()
        _, signals, wall = simulate(scenario, progress=False)
        seg = run_metrics(scenario, signals, wall)["segments"][segment]
        rows.append(seg)
        z = signals["tool_position"][:, 2]
        z_dev = float(np.abs(z[signals["time"] >= start] - z[0]).max())

        err = (None if seg["learned_frequency"] is None else
               abs(seg["learned_frequency"] - seg["intended_frequency"])
               / seg["intended_frequency"])
        stream.write(f"| {start:g} | {_fmt(seg['time_to_automation'])} | "
                     f"{_fmt(seg['time_to_yield'], digits=2)} | "
                     f"{_fmt(seg['learned_frequency'], digits=3)} | {_fmt(err, 100, 2, ' %')} | "
                     f"{_fmt(seg['autonomous_path_rms'], 1e3, 2)} | {z_dev * 1e3:.2f} | "
                     f"{time.perf_counter() - t0:.0f} |\n")
        stream.flush()
    times = [r["time_to_automation"] for r in rows]
    done = [t for t in times if t is not None]
    if done:
        stream.write(f"\nκ ≥ 0.99 after: median {statistics.median(done):.1f} s, mean "
                     f"{statistics.mean(done):.1f} s, range {min(done):.1f}–{max(done):.1f} s "
                     f"({len(done)}/{len(times)} automated within the run)\n")
    return rows


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--scenario", type=Path, default=ROOT / "sims" / "free_space.yaml")
    ap.add_argument("--segment", type=int, default=1, help="the intervention to move (index)")
    ap.add_argument("--starts", type=float, nargs="+",
                    default=[37.0, 37.5, 38.0, 38.5, 39.0, 39.5],
                    help="start times of that segment to try, s")
    ap.add_argument("--after", type=float, default=38.0,
                    help="seconds simulated after the moved start")
    args = ap.parse_args(argv)
    sweep(args.scenario, args.segment, args.starts, args.after)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
