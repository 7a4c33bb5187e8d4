"""How a study scales with local workers: wall time of ``pa-drake sweep`` with 1 and 2 workers.

Runs ``sims/sweeps/scaling.yaml`` (16 runs of 10 s simulated) ``--repeats`` times with each worker
count, alternating, each into a fresh folder, and prints the wall time of the whole command
(median, min–max), the speedup of the medians, and from ``results.csv``: the worker's peak memory
and the start-up overhead per run (``run_wall_time`` − the simulation's ``wall_time``: loading the
scenario, building the diagram, the metrics), and what the command spends outside the runs
(cluster start, imports, writing the outputs).

Usage: ``.venv/bin/python benchmarks/sweep_scaling.py [--repeats 3] [--workers 1 2]``
"""

import argparse
import csv
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
STUDY = ROOT / "sims" / "sweeps" / "scaling.yaml"


def run_once(workers: int, out: Path) -> tuple[float, list[dict]]:
    shutil.rmtree(out, ignore_errors=True)
    t0 = time.perf_counter()
    subprocess.run(
        [
            sys.executable,
            "-m",
            "pa_drake.cli",
            "sweep",
            str(STUDY),
            "--out",
            str(out),
            "--workers",
            str(workers),
            "--quiet",
        ],
        check=True,
        cwd=ROOT,
        stdout=subprocess.DEVNULL,
    )
    wall = time.perf_counter() - t0
    return wall, list(csv.DictReader((out / "results.csv").open()))


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--workers", type=int, nargs="+", default=[1, 2])
    args = ap.parse_args(argv)
    walls = {w: [] for w in args.workers}
    rows = {w: [] for w in args.workers}
    with tempfile.TemporaryDirectory() as tmp:
        for r in range(args.repeats):
            for w in args.workers:
                wall, result = run_once(w, Path(tmp) / f"w{w}")
                walls[w].append(wall)
                rows[w] += result
                print(f"repeat {r + 1}, {w} worker(s): {wall:.1f} s", flush=True)
    print(f"\n{STUDY.relative_to(ROOT)}: {len(rows[args.workers[0]]) // args.repeats} runs\n")
    print(
        "| workers | study wall (s) median (min–max) | speedup | peak RSS per worker (MB) | "
        "overhead per run (s) | outside the runs (s) |"
    )
    print("|---:|---:|---:|---:|---:|---:|")
    base = statistics.median(walls[args.workers[0]])
    for w in args.workers:
        med = statistics.median(walls[w])
        rss = max(float(x["peak_rss_mb"]) for x in rows[w])
        over = statistics.median(float(x["run_wall_time"]) - float(x["wall_time"]) for x in rows[w])
        busy = sum(float(x["run_wall_time"]) for x in rows[w]) / args.repeats
        print(
            f"| {w} | {med:.1f} ({min(walls[w]):.1f}–{max(walls[w]):.1f}) | "
            f"{base / med:.2f} | {rss:.0f} | {over:.2f} | {med - busy / w:.1f} |"
        )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
