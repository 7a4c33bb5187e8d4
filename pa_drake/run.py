"""Run a scenario: simulate with a progress display, then write signals, metrics and plots.

Outputs are transactional and identifiable (:func:`run_scenario`): the folder is checked
writable before simulating, a folder holding another run's files is refused unless ``force``,
every file is written under a temporary name in a staging folder and renamed into place
(``metrics.json`` last), and ``metrics.json`` records the scenario (text and SHA-256), the
command, the package version, start and end time (UTC, ISO 8601) and the status:

* ``complete`` — the whole duration was simulated and no safety limit was breached;
* ``interrupted`` — stopped by Ctrl-C (SIGINT); what was simulated is written;
* ``failed`` — the safety monitor (pa_drake.safety) stopped the arm; the simulation ran on
  ``SETTLE_AFTER_STOP`` s in the safe fallback, then stopped.
"""

import dataclasses
import datetime
import hashlib
import json
import logging
import math
import os
import shutil
import signal
import sys
import threading
import time
from pathlib import Path
from typing import Any, TextIO

import numpy as np
from pydrake.geometry import Meshcat
from pydrake.systems.framework import EventStatus

from pa_drake import __version__, precompile
from pa_drake.diagram import Simulation, build_simulation, collect_signals
from pa_drake.metrics import run_metrics, summary_text
from pa_drake.scenario import Scenario
from pa_drake.sigint import set_sigint

#: Simulated time kept after a safety stop, to record the arm coming to rest [s].
SETTLE_AFTER_STOP = 1.0
#: The files a run writes (any of them in a folder marks it as holding a run's results).
RUN_FILES = (
    "metrics.json",
    "signals.npz",
    "time_series.png",
    "paths.png",
    "wiping.png",
    "replay.html",
)


class OutputError(OSError):
    """The output folder cannot take the results (the message names the folder and why)."""


@dataclasses.dataclass
class RunResult:
    metrics: dict
    signals: dict
    files: list


class _Interrupt:
    """Ctrl-C while simulating: the first SIGINT sets a flag the simulator's monitor reads (the
    run stops at the next step); a second one raises KeyboardInterrupt as usual. Installed only
    in the main thread (signal handlers cannot be set elsewhere)."""

    def __init__(self):
        self.requested = False
        self._previous = None

    def __enter__(self):
        if threading.current_thread() is threading.main_thread():
            self._previous = set_sigint(self._handle)
        return self

    def _handle(self, signum, frame):
        if self.requested:
            raise KeyboardInterrupt
        self.requested = True

    def __exit__(self, *exc):
        if self._previous is not None:
            signal.signal(signal.SIGINT, self._previous)
        return False


class _DeformableContactNote(logging.Filter):
    """Drops Drake's note, on building a scene with a table, that half spaces take no part in
    deformable contact: no deformable body is simulated, and a run's stderr holds only its own
    lines (a failure is one line)."""

    def filter(self, record: logging.LogRecord) -> bool:
        return not record.getMessage().startswith("Rigid (non-deformable) half spaces")


_DRAKE_NOTE = _DeformableContactNote()


class _Deferred:
    """Ctrl-C (SIGINT) while the block runs is taken when it ends (KeyboardInterrupt then).
    Only in the main thread (signal handlers cannot be set elsewhere)."""

    def __enter__(self):
        self.caught = False
        self._previous = None
        if threading.current_thread() is threading.main_thread():
            self._previous = set_sigint(self._handle)
        return self

    def _handle(self, signum, frame):
        self.caught = True

    def __exit__(self, *exc):
        if self._previous is not None:
            signal.signal(signal.SIGINT, self._previous)
        if self.caught and exc[0] is None:
            raise KeyboardInterrupt
        return False


def simulate(
    scenario: Scenario,
    progress: bool = True,
    meshcat: Meshcat | None = None,
    chunk: float = 1.0,
    stream: TextIO | None = None,
    stop_after_breach: float | None = SETTLE_AFTER_STOP,
    compile_in_parallel: bool = True,
) -> tuple[Simulation, dict, float]:
    """Build and run the scenario's diagram; return (simulation, signals, wall_time).

    With ``compile_in_parallel`` a first run on the machine compiles its kernels on two
    processes (:mod:`pa_drake.precompile`); a sweep's workers, which run side by side, do not.

    The returned simulation carries ``status`` ('complete', 'interrupted' or 'failed') and
    ``end_time`` (the simulated time reached, s). After a safety stop the run goes on for
    ``stop_after_breach`` s (None: to the end).
    """
    stream = stream or sys.stderr
    logging.getLogger("drake").addFilter(_DRAKE_NOTE)  # once: a filter is added only once
    sim = precompile.build(
        lambda: build_simulation(scenario, meshcat=meshcat), in_parallel=compile_in_parallel
    )
    simulator = sim.make_simulator()
    ctx = simulator.get_context()
    kappa_port = sim.systems["role_allocation"].GetOutputPort("automation_level")
    omega_port = sim.systems["oscillators"].GetOutputPort("common_frequency")
    role_ctx = sim.systems["role_allocation"].GetMyContextFromRoot(ctx)
    osc_ctx = sim.systems["oscillators"].GetMyContextFromRoot(ctx)
    monitor = sim.systems.get("safety_monitor")
    monitor_ctx = monitor.GetMyContextFromRoot(ctx) if monitor is not None else None
    if meshcat is not None:
        from pa_drake.viz import RECORDING_FPS

        meshcat.StartRecording(
            frames_per_second=RECORDING_FPS, set_visualizations_while_recording=True
        )
    t_end = scenario.duration
    wall0 = time.perf_counter()
    # The simulator's monitor (every step): stop on Ctrl-C, and stop_after_breach s after the
    # safety monitor latched its stop.
    stop = dict(at=None, reason=None)

    def watch(root_context):
        if interrupt.requested:
            stop["reason"] = "interrupted"
            return EventStatus.ReachedTermination(sim.diagram, "interrupted")
        if stop["at"] is None:
            if monitor is not None and monitor.stopped(monitor_ctx):
                stop["reason"] = "failed"
                stop["at"] = (
                    math.inf
                    if stop_after_breach is None
                    else root_context.get_time() + stop_after_breach
                )
        elif root_context.get_time() >= stop["at"] - 1e-9:
            return EventStatus.ReachedTermination(sim.diagram, "safety stop")
        return EventStatus.DidNothing()

    t = 0.0
    with _Interrupt() as interrupt:
        simulator.set_monitor(watch)
        try:
            while t < t_end - 1e-9:
                simulator.AdvanceTo(min(t_end, t + chunk))
                t = ctx.get_time()
                if stop["reason"] == "interrupted" or (
                    stop["at"] is not None and t >= stop["at"] - 1e-9
                ):
                    break
                if progress:
                    wall = time.perf_counter() - wall0
                    frac = t / t_end
                    bar = "#" * int(30 * frac)
                    stream.write(
                        f"\r[{bar:<30}] {t:6.1f}/{t_end:.1f} s  "
                        f"κ={kappa_port.Eval(role_ctx)[0]:.2f} "
                        f"Ω={omega_port.Eval(osc_ctx)[0]:.3f} rad/s  {t / wall:4.2f}× real time "
                    )
                    stream.flush()
        finally:
            simulator.clear_monitor()
    status = stop["reason"] or "complete"
    wall_time = time.perf_counter() - wall0
    if progress:
        stream.write("\n")
    if meshcat is not None:
        meshcat.StopRecording()
        meshcat.PublishRecording()
    sim.status = status
    sim.end_time = float(ctx.get_time())
    return sim, collect_signals(sim), wall_time


def json_default(x: Any) -> Any:
    """numpy scalars and arrays as JSON values (``json.dumps(..., default=json_default)``)."""
    if isinstance(x, (np.floating, np.integer)):
        return x.item()
    if isinstance(x, np.ndarray):
        return x.tolist()
    raise TypeError(type(x))


def _now() -> str:
    return datetime.datetime.now(datetime.UTC).isoformat(timespec="seconds")


def prepare_output(out_dir: str | Path, force: bool = False) -> Path:
    """Create ``out_dir`` if needed and check, before anything is simulated, that it is a
    writable folder that holds no other run's files (:data:`RUN_FILES`), unless ``force``
    (then those files are removed when the new ones are in place). Raise :class:`OutputError`."""
    out = Path(out_dir)
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as e:
        raise OutputError(f"{out}: cannot create the output folder: {e.strerror or e}") from None
    if not out.is_dir():
        raise OutputError(f"{out}: not a folder")
    probe = out / f".pa-drake-write-test-{os.getpid()}"
    try:
        probe.write_bytes(b"0")
        probe.unlink()
    except OSError as e:
        raise OutputError(f"{out}: the output folder is not writable: {e.strerror or e}") from None
    old = [name for name in RUN_FILES if (out / name).exists()]
    if old and not force:
        raise OutputError(
            f"{out}: holds another run's files ({', '.join(old)}); choose another "
            "--out or pass --force to replace them"
        )
    return out


def _truncated(scenario: Scenario, end_time: float) -> Scenario:
    """The scenario as far as it was simulated (for the metrics of a stopped run)."""
    if end_time >= scenario.duration - 1e-9:
        return scenario
    kept = [g for g in scenario.segments if g.start < end_time] or scenario.segments[:1]
    return dataclasses.replace(scenario, duration=max(end_time, 1e-3), segments=kept)


def run_record(
    scenario_text: str | None,
    source: str | None,
    command: list | None,
    start: str,
    end: str,
    status: str,
    end_time: float,
    duration: float,
) -> dict:
    """The ``run`` block of metrics.json (module docstring)."""
    text = scenario_text if scenario_text is not None else ""
    return dict(
        status=status,
        scenario_file=source,
        scenario_text=scenario_text,
        scenario_sha256=hashlib.sha256(text.encode("utf-8")).hexdigest()
        if scenario_text is not None
        else None,
        command=command,
        package_version=__version__,
        start_time=start,
        end_time=end,
        simulated_time=end_time,
        scenario_duration=duration,
    )


def run_scenario(
    scenario: Scenario,
    out_dir: str | Path,
    progress: bool = True,
    meshcat: Meshcat | None = None,
    plots: bool = True,
    *,
    force: bool = False,
    scenario_text: str | None = None,
    source: str | None = None,
    command: list | None = None,
) -> RunResult:
    """Simulate, then write ``metrics.json``, ``signals.npz`` and the plots into ``out_dir``.

    With a ``meshcat``, the run is drawn there and recorded, and ``replay.html``, a page that
    replays it offline, is written too. The folder is checked before simulating
    (:func:`prepare_output`); ``metrics.json`` carries a ``run`` block (module docstring).
    Raise :class:`OutputError` if the results cannot be written (nothing half-written is left).
    """
    out = prepare_output(out_dir, force=force)
    start = _now()
    sim, signals, wall = simulate(scenario, progress=progress, meshcat=meshcat)
    measured = _truncated(scenario, sim.end_time)
    metrics = run_metrics(measured, signals, wall)
    metrics["run"] = run_record(
        scenario_text, source, command, start, _now(), sim.status, sim.end_time, scenario.duration
    )
    files = write_outputs(out, measured, signals, metrics, meshcat=meshcat, plots=plots)
    return RunResult(metrics=metrics, signals=signals, files=files)


def write_outputs(
    out: Path,
    scenario: Scenario,
    signals: dict,
    metrics: dict,
    meshcat: Meshcat | None = None,
    plots: bool = True,
) -> list:
    """Write every file into a staging folder inside ``out``, then rename each into place,
    ``metrics.json`` last; files of an earlier run that this one does not write are removed.
    Raise :class:`OutputError` (the staging folder removed) if a write fails."""
    stage = out / f".pa-drake-staging-{os.getpid()}"
    try:
        stage.mkdir(exist_ok=True)
        names = ["signals.npz"]
        with open(stage / "signals.npz", "wb") as f:
            np.savez_compressed(f, **signals)
            f.flush()
            os.fsync(f.fileno())
        if plots:
            from pa_drake.plots import write_plots

            names += [Path(p).name for p in write_plots(scenario, signals, metrics, stage)]
        if meshcat is not None:
            from pa_drake.viz import write_replay

            names.append(Path(write_replay(meshcat, stage / "replay.html")).name)
        text = json.dumps(metrics, indent=2, default=json_default)
        with open(stage / "metrics.json", "w", encoding="utf-8") as f:
            f.write(text)
            f.flush()
            os.fsync(f.fileno())
        names.append("metrics.json")
        with _Deferred():  # the folder holds one run's files: all the new ones or the old ones
            for name in names:
                os.replace(stage / name, out / name)
            for name in RUN_FILES:
                if name not in names and (out / name).exists():
                    (out / name).unlink()
    except OSError as e:
        raise OutputError(f"{out}: cannot write the results: {e.strerror or e}") from None
    finally:
        shutil.rmtree(stage, ignore_errors=True)
    return [out / name for name in names]


def print_summary(result: RunResult, stream: TextIO | None = None) -> None:
    stream = stream or sys.stdout
    stream.write(summary_text(result.metrics) + "\n")
    for f in result.files:
        stream.write(f"wrote {f}\n")
