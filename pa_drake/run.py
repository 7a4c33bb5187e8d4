"""Run a scenario: simulate with a progress display, then write signals, metrics and plots."""

import dataclasses
import json
import sys
import time
from pathlib import Path

import numpy as np

from pa_drake.diagram import build_simulation, collect_signals
from pa_drake.metrics import run_metrics, summary_text
from pa_drake.scenario import Scenario


@dataclasses.dataclass
class RunResult:
    metrics: dict
    signals: dict
    files: list


def simulate(scenario: Scenario, progress=True, meshcat=None, chunk: float = 1.0,
             stream=sys.stderr):
    """Build and run the scenario's diagram; return (simulation, signals, wall_time)."""
    sim = build_simulation(scenario, meshcat=meshcat)
    simulator = sim.make_simulator()
    ctx = simulator.get_context()
    kappa_port = sim.systems["role_allocation"].GetOutputPort("automation_level")
    omega_port = sim.systems["oscillators"].GetOutputPort("common_frequency")
    role_ctx = sim.systems["role_allocation"].GetMyContextFromRoot(ctx)
    osc_ctx = sim.systems["oscillators"].GetMyContextFromRoot(ctx)
    if meshcat is not None:
        from pa_drake.viz import RECORDING_FPS
        meshcat.StartRecording(frames_per_second=RECORDING_FPS,
                               set_visualizations_while_recording=True)
    t_end = scenario.duration
    wall0 = time.perf_counter()
    t = 0.0
    while t < t_end - 1e-9:
        t = min(t_end, t + chunk)
        simulator.AdvanceTo(t)
        if progress:
            wall = time.perf_counter() - wall0
            frac = t / t_end
            bar = "#" * int(30 * frac)
            stream.write(
                f"\r[{bar:<30}] {t:6.1f}/{t_end:.1f} s  κ={kappa_port.Eval(role_ctx)[0]:.2f} "
                f"Ω={omega_port.Eval(osc_ctx)[0]:.3f} rad/s  {t / wall:4.2f}× real time ")
            stream.flush()
    wall_time = time.perf_counter() - wall0
    if progress:
        stream.write("\n")
    if meshcat is not None:
        meshcat.StopRecording()
        meshcat.PublishRecording()
    return sim, collect_signals(sim), wall_time


def _json_default(x):
    if isinstance(x, (np.floating, np.integer)):
        return x.item()
    raise TypeError(type(x))


def run_scenario(scenario: Scenario, out_dir, progress=True, meshcat=None,
                 plots=True) -> RunResult:
    """Simulate, then write ``metrics.json``, ``signals.npz`` and the plots into ``out_dir``.

    With a ``meshcat``, the run is drawn there and recorded, and ``replay.html``, a page that
    replays it offline, is written too.
    """
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    sim, signals, wall = simulate(scenario, progress=progress, meshcat=meshcat)
    metrics = run_metrics(scenario, signals, wall)
    files = [out / "metrics.json", out / "signals.npz"]
    files[0].write_text(json.dumps(metrics, indent=2, default=_json_default))
    np.savez_compressed(files[1], **signals)
    if plots:
        from pa_drake.plots import write_plots
        files += write_plots(scenario, signals, metrics, out)
    if meshcat is not None:
        from pa_drake.viz import write_replay
        files.append(write_replay(meshcat, out / "replay.html"))
    return RunResult(metrics=metrics, signals=signals, files=files)


def print_summary(result: RunResult, stream=sys.stdout):
    stream.write(summary_text(result.metrics) + "\n")
    for f in result.files:
        stream.write(f"wrote {f}\n")
