"""What the input bounds cost: refusing a huge scenario, checking the largest valid one, and
plotting the largest run (pa_drake.scenario MAX_SEGMENTS, MAX_DURATION).

Prints, for each case, the wall time and the peak of Python's traced memory:

* a file of 10 000 segments and one of ``duration: 1.0e+5`` through ``pa-drake run`` (refused,
  exit 2, one line, nothing simulated);
* loading and :func:`pa_drake.feasibility.check_feasible` of the largest valid scenario
  (``MAX_SEGMENTS`` segments over ``MAX_DURATION`` s);
* the plots of a run of that size (signals synthesised at the loggers' period, ``LOG_PERIOD``).

    .venv/bin/python benchmarks/input_bounds.py
"""

import contextlib
import io
import math
import sys
import tempfile
import time
import tracemalloc
from pathlib import Path

import numpy as np


@contextlib.contextmanager
def measured(label):
    tracemalloc.start()
    start = time.perf_counter()
    yield
    wall = time.perf_counter() - start
    peak = tracemalloc.get_traced_memory()[1]
    tracemalloc.stop()
    print(f"{label}: {wall:.2f} s, peak traced memory {peak / 1e6:.1f} MB", flush=True)


def _segments(n, spacing, radius=0.03):
    rows = []
    for i in range(n):
        x = 0.50 + 0.04 * math.cos(i)
        y = 0.04 * math.sin(i)
        rows.append(
            f"  - start: {i * spacing}\n    pattern: {{shape: circle, center: [{x:.3f}, "
            f"{y:.3f}, 0.2], size: [{radius}, {radius}], frequency: 2.0}}\n"
        )
    return "".join(rows)


def _refused(folder, name, text):
    from pa_drake.cli import main

    path = Path(folder) / name
    path.write_text(text)
    err = io.StringIO()
    with measured(f"{name} ({len(text)} bytes) refused"), contextlib.redirect_stderr(err):
        code = main(["run", str(path), "--out", str(Path(folder) / "out"), "--quiet"])
    print(f"  exit {code}: {err.getvalue().strip()[:160]}")


def _synthetic_signals(scenario, period):
    t = np.arange(0.0, scenario.duration, period)
    n = len(t)
    wave = np.sin(2.0 * t)[:, None]
    three = np.hstack([0.5 + 0.03 * wave, 0.03 * np.cos(2.0 * t)[:, None], 0.2 + 0 * wave])
    one = 0.5 + 0.5 * wave
    return dict(
        time=t,
        tool_position=three,
        desired_position=three + 1e-3,
        frequencies=np.hstack([2.0 + 0.1 * wave, 2.0 + 0.1 * wave]),
        common_frequency=2.0 + 0.1 * wave,
        automation_level=one,
        external_force=np.hstack([wave, wave, wave]),
        hand_force=np.hstack([wave, wave, wave]),
        tank_energy=5.0 + wave,
        stiffness_scale=one,
        grip=(np.arange(n) % 2).astype(float)[:, None],
        learned_axes=np.array([0, 1]),
    )


def main(argv=None) -> int:
    import argparse

    from pa_drake.diagram import LOG_PERIOD
    from pa_drake.feasibility import check_feasible
    from pa_drake.plots import plot_paths, plot_time_series
    from pa_drake.scenario import MAX_DURATION, MAX_SEGMENTS, load_scenario_text

    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--segments", type=int, default=MAX_SEGMENTS)
    parser.add_argument("--duration", type=float, default=MAX_DURATION)
    args = parser.parse_args(argv)
    n_seg, duration = args.segments, args.duration
    with tempfile.TemporaryDirectory() as folder:
        starts = "".join(f"  - start: {i}\n" for i in range(10000))
        _refused(folder, "segments_10000.yaml", "duration: 1.0e+4\nsegments:\n" + starts)
        _refused(
            folder,
            "segments_10000_full.yaml",
            "duration: 100\nsegments:\n" + _segments(10000, 0.01),
        )
        _refused(folder, "duration_1e5.yaml", "duration: 1.0e+5\nsegments:\n  - start: 0\n")
        spacing = duration / n_seg
        text = f"duration: {duration}\nsegments:\n" + _segments(n_seg, spacing)
        with measured(f"valid scenario of {n_seg} segments over {duration:g} s loaded"):
            scenario = load_scenario_text(text, "largest")
        with measured("  and checked (check_feasible)"):
            check_feasible(scenario, "largest")
        sig = _synthetic_signals(scenario, LOG_PERIOD)
        print(f"  its signals: {len(sig['time'])} samples per channel at {LOG_PERIOD} s")
        metrics = dict(
            segments=[
                dict(
                    index=i,
                    shape="circle",
                    release_time=seg.start + spacing / 2,
                    autonomous_path_rms=1e-3,
                    learned_frequency=2.0,
                )
                for i, seg in enumerate(scenario.segments)
            ]
        )
        with measured("  time_series.png"):
            plot_time_series(scenario, sig, Path(folder) / "time_series.png")
        with measured(f"  paths.png ({n_seg} panels)"):
            plot_paths(scenario, sig, metrics, Path(folder) / "paths.png")
        for name in ("time_series.png", "paths.png"):
            size = (Path(folder) / name).stat().st_size
            print(f"  {name}: {size / 1e6:.2f} MB")
    return 0


if __name__ == "__main__":
    sys.exit(main())
