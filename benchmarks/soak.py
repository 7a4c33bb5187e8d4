"""Soak: a long alternation of demonstration and autonomy (docs/robustness.md, issue 8).

The person teaches the same 5 cm circle at 2.4 rad/s, lets go when the robot leads (κ ≥ 0.99 for
2 s), and takes the handle again every ``--period`` seconds ("stop" interventions: the person
holds the handle where it was taken, then moves into the circle again), for ``--duration``
seconds of simulated time (default 600 s: ten cycles). Every ``--chunk`` seconds it records the
DMP's RLS covariance P (min, max), the tank energy, κ, Ω, the process RSS and the number of
Python objects tracked by the garbage collector. At the end it reports, per cycle, the learned
frequency and the radius and RMS path error of the autonomous circle (drift of the learned
shape), and writes everything to ``--out`` (JSON).

Memory: the signal loggers of the diagram keep every sample (5 ms period), so RSS grows by the
logged bytes; the report gives that expected growth next to the measured one.

Run (≈ 25 min on one shared core for 600 s):

    .venv/bin/python benchmarks/soak.py --duration 600 --out results/soak.json
"""

from __future__ import annotations

import argparse
import gc
import json
import sys
import time
from pathlib import Path

import numpy as np

from pa_drake.diagram import build_simulation, collect_signals
from pa_drake.metrics import run_metrics
from pa_drake.scenario import load_scenario_text

CENTER = (0.50, 0.0)
RADIUS = 0.05


def soak_scenario(duration: float, period: float):
    starts = np.arange(0.0, duration - 1.0, period)
    segments = "\n".join(
        f"  - start: {s:.1f}\n"
        f"    pattern: {{shape: circle, center: [{CENTER[0]}, {CENTER[1]}, 0.202], "
        f"size: [{RADIUS}, {RADIUS}], frequency: 2.4}}\n"
        "    release: {rule: automation, level: 0.99, hold: 2.0}"
        for s in starts
    )
    text = (
        f"duration: {duration}\ntask:\n  learned_axes: [x, y]\n"
        f"operator: {{intervention: stop}}\nsegments:\n{segments}\n"
    )
    return load_scenario_text(text, "soak")


def rss_mb() -> float:
    for line in Path("/proc/self/status").read_text().splitlines():
        if line.startswith("VmRSS:"):
            return int(line.split()[1]) / 1024.0
    return float("nan")


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--duration", type=float, default=600.0)
    ap.add_argument("--period", type=float, default=60.0)
    ap.add_argument("--chunk", type=float, default=5.0)
    ap.add_argument("--out", type=Path, default=Path("results/soak.json"))
    args = ap.parse_args(argv)

    scenario = soak_scenario(args.duration, args.period)
    sim = build_simulation(scenario)
    simulator = sim.make_simulator()
    context = simulator.get_context()
    dmp = sim.systems["dmp"]
    dmp_context = dmp.GetMyContextFromRoot(context)
    controller = sim.systems["controller"]
    ctrl_context = controller.GetMyContextFromRoot(context)
    kappa_port = sim.systems["role_allocation"].GetOutputPort("automation_level")
    role_context = sim.systems["role_allocation"].GetMyContextFromRoot(context)

    trace = []
    wall0 = time.perf_counter()
    t = 0.0
    while t < args.duration - 1e-9:
        t = min(args.duration, t + args.chunk)
        simulator.AdvanceTo(t)
        P = dmp.covariance(dmp_context)
        w = dmp.weights(dmp_context)
        trace.append(
            dict(
                t=t,
                P_min=float(P.min()),
                P_max=float(P.max()),
                w_max=float(np.abs(w).max()),
                w_finite=bool(np.isfinite(w).all()),
                tank=float(controller.GetOutputPort("tank_energy").Eval(ctrl_context)[0]),
                kappa=float(kappa_port.Eval(role_context)[0]),
                rss_mb=rss_mb(),
                gc_objects=len(gc.get_objects()),
                wall=time.perf_counter() - wall0,
            )
        )
        sys.stderr.write(
            f"\r{t:7.1f}/{args.duration:.0f} s  P_max={P.max():.3g}  "
            f"RSS={trace[-1]['rss_mb']:.0f} MB  {trace[-1]['wall']:.0f} s wall"
        )
        sys.stderr.flush()
    sys.stderr.write("\n")
    wall = time.perf_counter() - wall0
    signals = collect_signals(sim)
    metrics = run_metrics(scenario, signals, wall)

    # Per cycle: the autonomous circle (from release to the next grasp).
    time_s = signals["time"]
    pos = signals["tool_position"][:, :2]
    omega = signals["common_frequency"][:, 0]
    cycles = []
    for seg in metrics["segments"]:
        rel = seg.get("release_time")
        if rel is None:
            cycles.append(dict(index=seg["index"], released=False))
            continue
        nxt = seg["index"] + 1
        end = scenario.segments[nxt].start if nxt < len(scenario.segments) else args.duration
        m = (time_s >= rel + 2.0) & (time_s < end)
        r = np.linalg.norm(pos[m] - CENTER, axis=1)
        cycles.append(
            dict(
                index=seg["index"],
                released=True,
                release_time=rel,
                omega_mean=float(omega[m].mean()),
                omega_std=float(omega[m].std()),
                radius_mean=float(r.mean()),
                radius_rms_error=float(np.sqrt(np.mean((r - RADIUS) ** 2))),
                time_to_automation=seg.get("time_to_automation"),
            )
        )
    logged = sum(v.nbytes for k, v in signals.items() if isinstance(v, np.ndarray))
    report = dict(
        duration=args.duration,
        period=args.period,
        wall_time=wall,
        tank_min=metrics["tank_min"],
        tank_max=metrics["tank_max"],
        capacity=scenario.task.tank.capacity,
        fallback_steps=metrics["fallback_steps"],
        P_max=max(r["P_max"] for r in trace),
        P_min=min(r["P_min"] for r in trace),
        P0=scenario.task.dmp.initial_covariance,
        rss_first_mb=trace[0]["rss_mb"],
        rss_last_mb=trace[-1]["rss_mb"],
        logged_mb=logged / 2**20,
        gc_objects_first=trace[0]["gc_objects"],
        gc_objects_last=trace[-1]["gc_objects"],
        torque_finite=bool(np.isfinite(signals["joint_torque"]).all()),
        cycles=cycles,
        trace=trace,
    )
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(json.dumps(report, indent=1))
    summary = {k: v for k, v in report.items() if k not in ("trace", "cycles")}
    print(json.dumps(summary, indent=1))
    for c in cycles:
        print(c)
    return report


if __name__ == "__main__":
    main()
