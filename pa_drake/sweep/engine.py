"""Running a study on Dask: one simulation per task, in worker processes, results as plain data.

Each run is one task (:func:`execute_run`): the worker loads the run's scenario from its YAML
text, builds its own diagram, simulates it without Meshcat and returns the metrics (and, with
``keep_signals``, the signals as ``.npz`` bytes). Only plain data crosses process boundaries.

The tasks run on a ``distributed.LocalCluster`` of single-threaded worker processes, or on an
existing scheduler (``scheduler`` address: a cluster started with ``dask scheduler`` /
``dask worker``, or dask-jobqueue's batch clusters); its workers need pa-drake installed. The
client process writes every file, so the workers need no shared file system:

* ``runs/<run_id>/scenario.yaml`` — the resolved scenario (``pa-drake run`` runs it alone);
* ``runs/<run_id>/metrics.json`` — a finished run's metrics with ``run_id``, ``case``,
  ``seed``, ``overrides``, ``scenario_sha256`` and ``status``; ``failed.json`` instead for a run
  that raised or whose scenario is invalid; ``signals.npz`` with ``keep_signals``.

A run whose ``metrics.json`` holds the same scenario hash is not run again (resume). An exception
inside a run is a ``failed`` result, never the end of the study; a worker process that dies is
restarted by its nanny and its run retried once (the scheduler's ``allowed-failures``).
"""

import contextlib
import dataclasses
import importlib.util
import io
import json
import os
import resource
import signal
import sys
import time
from collections.abc import Iterator
from pathlib import Path
from typing import TYPE_CHECKING, TextIO

import numpy as np

from pa_drake.sigint import set_sigint
from pa_drake.sweep import report
from pa_drake.sweep.spec import RunSpec, Study

if TYPE_CHECKING:
    from distributed import Client

#: Worker deaths a run survives on the cluster this module starts (it is retried once).
ALLOWED_FAILURES = 1


def execute_run(spec: dict, keep_signals: bool = False) -> dict:
    """Simulate one run (in a worker process): plain data in, plain data out.

    Returns ``status`` (``ok``, ``invalid`` for a scenario :func:`check_feasible` refuses, as
    ``pa-drake run`` would, or ``failed``), ``metrics`` (JSON-ready), ``error`` (one line),
    ``task_time`` (load, build, simulate and metrics) [s], ``peak_rss`` of the worker [bytes], and
    ``signals`` (``.npz`` bytes) with ``keep_signals``.
    """
    from pa_drake.feasibility import check_feasible
    from pa_drake.metrics import run_metrics
    from pa_drake.run import json_default, simulate
    from pa_drake.scenario import ScenarioError, load_scenario_text

    t0 = time.perf_counter()
    out = dict(status="ok", metrics=None, error="", signals=None)
    try:
        scenario = load_scenario_text(spec["scenario_yaml"], f"run {spec['run_id']}")
        check_feasible(scenario, f"run {spec['run_id']}")
        _, signals, wall = simulate(scenario, progress=False, compile_in_parallel=False)
        out["metrics"] = json.loads(
            json.dumps(run_metrics(scenario, signals, wall), default=json_default)
        )
        if keep_signals:
            buf = io.BytesIO()
            np.savez_compressed(buf, **signals)
            out["signals"] = buf.getvalue()
    except ScenarioError as e:  # what pa-drake run refuses is an invalid row
        out.update(status="invalid", error=str(e).splitlines()[0])
    except Exception as e:  # one run's failure is a row of the study, not its end
        out.update(status="failed", error=f"{type(e).__name__}: {e}".splitlines()[0])
    out["task_time"] = time.perf_counter() - t0
    out["peak_rss"] = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * 1024
    return out


def write_atomic(path: Path, data: bytes | str) -> None:
    """Write ``path`` under a temporary name, then rename it into place."""
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(f".{path.name}.tmp")
    tmp.write_bytes(data.encode() if isinstance(data, str) else data)
    os.replace(tmp, path)


def _record(spec: RunSpec) -> dict:
    return dict(
        run_id=spec.run_id,
        case=spec.case,
        seed=spec.seed,
        overrides=spec.overrides,
        scenario_sha256=spec.scenario_sha256,
    )


def finished_result(run_dir: Path, spec: RunSpec) -> dict | None:
    """The stored result of a run already finished with the same scenario, else None."""
    f = run_dir / "metrics.json"
    if not f.is_file():
        return None
    try:
        stored = json.loads(f.read_text())
    except (OSError, ValueError):
        return None
    if stored.get("scenario_sha256") != spec.scenario_sha256 or stored.get("status") != "ok":
        return None
    return dict(
        status="ok",
        metrics=stored,
        error="",
        task_time=stored.get("task_time"),
        peak_rss=stored.get("peak_rss"),
        skipped=True,
    )


def store_result(run_dir: Path, spec: RunSpec, result: dict) -> dict:
    """Write a run's files; return the result with the stored metrics."""
    write_atomic(run_dir / "scenario.yaml", spec.scenario_yaml)
    record = {
        **_record(spec),
        "status": result["status"],
        "task_time": result.get("task_time"),
        "peak_rss": result.get("peak_rss"),
    }
    if result["status"] == "ok":
        metrics = {**record, **result["metrics"]}
        write_atomic(run_dir / "metrics.json", json.dumps(metrics, indent=2))
        (run_dir / "failed.json").unlink(missing_ok=True)
        if result.get("signals") is not None:
            write_atomic(run_dir / "signals.npz", result["signals"])
        return {**result, "metrics": metrics, "signals": None}
    (run_dir / "metrics.json").unlink(missing_ok=True)
    write_atomic(
        run_dir / "failed.json", json.dumps({**record, "error": result["error"]}, indent=2)
    )
    return result


class Progress:
    """One line for the whole study: runs done / total, failures, elapsed time and ETA."""

    def __init__(
        self, total: int, done: int, stream: TextIO = sys.stderr, enabled: bool = True
    ) -> None:
        self.total, self.done, self.failed = total, done, 0
        self.stream, self.enabled = stream, enabled
        self._start, self._new = time.perf_counter(), 0
        self._tty = hasattr(stream, "isatty") and stream.isatty()

    def update(self, run_id: str, status: str) -> None:
        self.done += 1
        self._new += 1
        self.failed += status != "ok"
        if not self.enabled:
            return
        elapsed = time.perf_counter() - self._start
        left = self.total - self.done
        eta = elapsed / self._new * left
        bar = "#" * int(30 * self.done / max(self.total, 1))
        text = (
            f"[{bar:<30}] {self.done}/{self.total} runs, {self.failed} not ok, "
            f"{_clock(elapsed)} elapsed, ETA {_clock(eta)}"
        )
        if self._tty:
            self.stream.write(f"\r{text} ")
            if not left:
                self.stream.write("\n")
        else:
            self.stream.write(f"{text} ({run_id}: {status})\n")
        self.stream.flush()


def _clock(seconds: float) -> str:
    m, s = divmod(round(seconds), 60)
    return f"{m // 60}:{m % 60:02d}:{s:02d}" if m >= 60 else f"{m}:{s:02d}"


@contextlib.contextmanager
def dask_client(workers: int, scheduler: str | None) -> Iterator["Client"]:
    """A ``distributed.Client``: on ``scheduler`` if given, else on a new LocalCluster of
    ``workers`` single-threaded processes (closed on exit)."""
    import dask
    from distributed import Client, LocalCluster

    if scheduler:
        with Client(scheduler, timeout="10s") as client:
            yield client
        return
    # On this machine only; the dashboard's pages need bokeh (without it the HTTP server serves
    # only the health routes), on a free port.
    dashboard = "127.0.0.1:0"
    # Ctrl-C is the client's to handle: the worker processes start with SIGINT ignored (an
    # ignored signal stays ignored in a spawned interpreter), so they do not print tracebacks
    # while the client cancels the study and closes the cluster.
    previous = set_sigint(signal.SIG_IGN)
    try:
        with dask.config.set({"distributed.scheduler.allowed-failures": ALLOWED_FAILURES}):
            cluster = LocalCluster(
                n_workers=workers,
                threads_per_worker=1,
                processes=True,
                host="127.0.0.1",
                dashboard_address=dashboard,
                silence_logs=40,
            )
    finally:
        signal.signal(signal.SIGINT, previous)
    with cluster, Client(cluster) as client:
        yield client


def run_tasks(
    results: dict[str, dict],
    out: Path,
    specs: list[RunSpec],
    workers: int,
    scheduler: str | None,
    keep_signals: bool,
    progress: Progress,
    stream: TextIO = sys.stderr,
) -> dict[str, dict]:
    """Run ``specs`` on Dask; store each result as it arrives, into its files and into
    ``results`` (by run id), which is returned.

    On Ctrl-C the pending runs are cancelled and the finished ones are kept (``KeyboardInterrupt``
    is raised again once they are stored).
    """
    from distributed import as_completed

    if not specs:
        return results
    by_key = {}
    with dask_client(workers, scheduler) as client:
        if "dashboard" in client.scheduler_info().get("services", {}) and (
            scheduler or importlib.util.find_spec("bokeh")
        ):
            stream.write(f"Dask dashboard: {client.dashboard_link}\n")
            stream.flush()
        futures = []
        for spec in specs:
            f = client.submit(
                execute_run,
                dataclasses.asdict(spec),
                keep_signals,
                key=f"pa-drake-{spec.run_id}-{spec.scenario_sha256[:16]}",
                pure=False,
            )
            by_key[f.key] = spec
            futures.append(f)
        try:
            for future in as_completed(futures):
                spec = by_key[future.key]
                try:
                    result = future.result()
                except Exception as e:  # the task could not run: a worker died twice, ...
                    result = dict(
                        status="failed",
                        metrics=None,
                        task_time=None,
                        peak_rss=None,
                        error=f"{type(e).__name__}: {e}".splitlines()[0],
                    )
                results[spec.run_id] = store_result(out / "runs" / spec.run_id, spec, result)
                progress.update(spec.run_id, result["status"])
        except KeyboardInterrupt:
            client.cancel(futures)
            raise
    return results


@dataclasses.dataclass
class StudyOutcome:
    """What a study produced: results by run id, the files written, and whether Ctrl-C cut it."""

    results: dict[str, dict]
    files: list[Path]
    skipped: int
    interrupted: bool

    def count(self, status: str) -> int:
        return sum(1 for r in self.results.values() if r["status"] == status)

    @property
    def floors_met(self) -> int:
        return sum(
            1
            for r in self.results.values()
            if r["status"] == "ok" and not r["metrics"].get("floors_missed")
        )


def check_writable(out: Path) -> None:
    """Create ``out`` and prove it writable before anything runs (OSError otherwise)."""
    out.mkdir(parents=True, exist_ok=True)
    probe = out / ".pa-drake-write-test"
    probe.write_bytes(b"")
    probe.unlink()


def run_study(
    study: Study,
    out: str | os.PathLike[str],
    workers: int = 1,
    scheduler: str | None = None,
    keep_signals: bool = False,
    progress: bool = True,
    stream: TextIO = sys.stderr,
) -> StudyOutcome:
    """Run every run of ``study`` not yet finished, then write ``results.csv``, ``summary.md``
    and ``summary.png`` into ``out`` (also after Ctrl-C, for the runs finished by then)."""
    out = Path(out)
    check_writable(out)
    results: dict[str, dict] = {}
    todo = []
    for spec in study.runs:
        run_dir = out / "runs" / spec.run_id
        if spec.error:
            results[spec.run_id] = store_result(
                run_dir,
                spec,
                dict(
                    status="invalid", metrics=None, error=spec.error, task_time=None, peak_rss=None
                ),
            )
        elif (done := finished_result(run_dir, spec)) is not None:
            results[spec.run_id] = done
        else:
            todo.append(spec)
    skipped = len(study.runs) - len(todo)
    bar = Progress(len(study.runs), skipped, stream, enabled=progress)
    bar.failed = sum(1 for r in results.values() if r["status"] != "ok")
    interrupted = False
    try:
        run_tasks(results, out, todo, workers, scheduler, keep_signals, bar, stream)
    except KeyboardInterrupt:
        interrupted = True
    rows = report.results_rows(study, results)
    files = [out / "results.csv", out / "summary.md", out / "summary.png"]
    write_atomic(files[0], report.results_csv(rows))
    write_atomic(files[1], report.summary_markdown(study, results))
    tmp = out / ".summary.png.tmp.png"
    report.write_summary_plot(study, results, tmp)
    os.replace(tmp, files[2])
    return StudyOutcome(results=results, files=files, skipped=skipped, interrupted=interrupted)
