"""Parameter studies (``pa-drake sweep``): the sweep file, its runs, and running them on Dask.

The engine tests run a tiny study (4 runs of 2 s simulated) on real ``distributed`` clusters:
one local worker, two, and an existing scheduler; their metrics must agree to the last digit.
"""

import csv
import json
import re
from pathlib import Path

import pytest

from pa_drake.cli import main
from pa_drake.scenario import ScenarioError
from pa_drake.sweep import load_sweep, run_study
from pa_drake.sweep.spec import (
    canonical_path,
    parse_path,
    parse_setting,
    resolve_run,
    set_path,
)

SIMS = Path(__file__).resolve().parents[1] / "sims"

TINY = f"""
base: {SIMS / "free_space_short.yaml"}
duration: 2.0
grid:
  task.role_allocation.lambda_1: [0.01, 0.02]
  segments[0].pattern.frequency: [1.2, 2.4]
"""

#: Metrics that measure the machine, not the simulation.
TIMING = {"wall_time", "real_time_factor", "task_time", "peak_rss"}


def _write(tmp_path, text, name="sweep.yaml"):
    f = tmp_path / name
    f.write_text(text)
    return f


def _physics(outcome) -> dict:
    return {
        rid: {k: v for k, v in r["metrics"].items() if k not in TIMING}
        for rid, r in outcome.results.items()
        if r["status"] == "ok"
    }


# ------------------------------------------------------------------------------------------
# The sweep file


def test_paths_parse_in_both_spellings():
    assert parse_path("segments[0].pattern.size") == ["segments", 0, "pattern", "size"]
    assert canonical_path("segments.1.pattern.frequency") == "segments[1].pattern.frequency"
    with pytest.raises(ValueError, match="not a dotted path"):
        parse_path("task..dmp")


def test_set_path_checks_the_schema_and_creates_optional_sections():
    data = {"segments": [{"pattern": {}}], "task": {}, "table": None}
    with pytest.raises(ValueError, match="'lambda_9' is not a field of RoleAllocationParams"):
        set_path(data, "task.role_allocation.lambda_9", 1.0)
    with pytest.raises(ValueError, match="index 3 is beyond the base scenario's list of 1"):
        set_path(data, "segments[3].start", 1.0)
    set_path(data, "table.height", 0.19)
    assert data["table"]["height"] == 0.19 and data["table"]["normal"] == [0.0, 0.0, 1.0]


def test_grid_cases_and_seeds_expand_in_order(tmp_path):
    f = _write(
        tmp_path,
        TINY
        + """
cases:
  - {name: slow big, segments.0.pattern.size: [0.12, 0.12], segments.0.pattern.frequency: 0.8}
  - name: dc
    task.oscillators.offset_estimator: dc_law
    grid: {segments.0.start: [0.0, 0.5]}
seeds: [0, 3]
""",
    )
    study = load_sweep(f)
    assert len(study.runs) == (4 + 1 + 2) * 2
    assert [r.run_id for r in study.runs[:2]] == ["0000-s0", "0001-s3"]
    assert study.runs[8].run_id == "0008-slow-big-s0"
    assert study.runs[8].overrides == {
        "segments[0].pattern.size": [0.12, 0.12],
        "segments[0].pattern.frequency": 0.8,
    }
    assert study.runs[13].overrides == {
        "task.oscillators.offset_estimator": "dc_law",
        "segments[0].start": 0.5,
    }
    assert all(not r.error for r in study.runs)
    assert "seed: 3" in study.runs[1].scenario_yaml
    assert len({r.scenario_sha256 for r in study.runs}) == len(study.runs)


def test_only_and_set_select_runs_and_change_the_base(tmp_path):
    f = _write(
        tmp_path,
        TINY
        + """
cases:
  - {name: slow big, group: big, segments.0.pattern.frequency: 0.8}
  - {name: dc, task.oscillators.offset_estimator: dc_law}
""",
    )
    whole = load_sweep(f)
    study = load_sweep(f, only="big|^0005", settings={"task.oscillators.offset_estimator": "mean"})
    # Run ids are those of the whole study (results resume); the case's own value wins.
    assert [r.run_id for r in study.runs] == ["0004-slow-big", "0005-dc"]
    assert [r.run_id for r in whole.runs][4:] == ["0004-slow-big", "0005-dc"]
    assert "offset_estimator: mean" in study.runs[0].scenario_yaml
    assert "offset_estimator: dc_law" in study.runs[1].scenario_yaml
    assert parse_setting("task.dmp.num_basis=80") == ("task.dmp.num_basis", 80)
    assert parse_setting("duration=1.5e1") == ("duration", 15.0)
    for kwargs, message in [
        ({"only": "zzz"}, "--only 'zzz' matches no run"),
        ({"only": "("}, "is not a regular expression"),
        ({"settings": {"task.oscillators.nope": 1}}, "'nope' is not a field"),
        ({"settings": {"task.oscillators.gating": "x"}}, "task.oscillators.gating = 'x'"),
    ]:
        with pytest.raises(ScenarioError, match=re.escape(message)):
            load_sweep(f, **kwargs)
    with pytest.raises(ScenarioError, match="expected PATH=VALUE"):
        parse_setting("task.dmp.num_basis")


def test_a_duration_keeps_the_segments_that_start_within_it(tmp_path):
    study = load_sweep(_write(tmp_path, TINY))
    data = resolve_run(
        {
            "duration": 45.0,
            "segments": [{"start": 0.0, "pattern": {}}, {"start": 34.0, "pattern": {}}],
        },
        {},
        None,
        None,
    )
    assert len(data["segments"]) == 2
    assert all("duration: 2.0" in r.scenario_yaml for r in study.runs)
    assert all(r.scenario_yaml.count("- start:") == 1 for r in study.runs)


@pytest.mark.parametrize(
    "text, message",
    [
        (
            TINY + "  task.role_allocation.lambda_9: [1.0]\n",
            "grid: 'task.role_allocation.lambda_9': 'lambda_9' is not a field of "
            "RoleAllocationParams",
        ),
        (TINY + "cases:\n  - {segments.5.start: 1.0}\n", "cases[0]: 'segments[5].start': index 5"),
        (TINY + "seed: [1]\n", "seed is an unknown field of a sweep file"),
        (TINY + "seeds: [1, 1]\n", "a seed is listed twice"),
        (TINY.replace("[0.01, 0.02]", "0.01"), "must be a non-empty list of values"),
        ("base: nowhere.yaml\n", "nowhere.yaml: no such scenario file"),
        ("grid: {a: [1]}\n", "base = None is invalid"),
        (TINY + "cases:\n  - {name: x, segments[0].start: 1.0}\n", "must be quoted"),
    ],
)
def test_a_bad_sweep_file_fails_before_anything_runs(tmp_path, text, message):
    with pytest.raises(ScenarioError, match=message.replace("[", r"\[").replace(".", r"\.")):
        load_sweep(_write(tmp_path, text))


def test_a_sweep_file_that_is_not_text_gets_one_line(tmp_path):
    f = tmp_path / "sweep.yaml"
    f.write_bytes(b"base: \xff\xfe\n")
    with pytest.raises(ScenarioError, match="not UTF-8 text"):
        load_sweep(f)


def test_a_key_given_twice_in_a_sweep_file_is_refused(tmp_path):
    with pytest.raises(ScenarioError, match="is given twice"):
        load_sweep(_write(tmp_path, TINY + "grid:\n  task.dmp.alpha_y: [20.0]\n"))


def test_the_summary_plot_takes_a_path_that_some_runs_lack(tmp_path):
    """A case whose duration drops the segment another case sweeps: the plot still draws."""
    from pa_drake.sweep.report import write_summary_plot

    study = load_sweep(
        _write(
            tmp_path,
            f"""
base: {SIMS / "free_space_short.yaml"}
cases:
  - {{duration: 30.0, grid: {{segments.0.start: [0.0, 1.0]}}}}
  - {{grid: {{segments.1.start: [33.0, 34.0]}}}}
""",
        )
    )
    segments = [
        dict(
            index=0,
            shape="circle",
            time_to_automation=10.0,
            time_to_yield=None,
            frequency_error=0.01,
            autonomous_path_rms=0.002,
            release_time=12.0,
            max_z_deviation=0.001,
        )
    ]
    results = {
        r.run_id: dict(status="ok", metrics=dict(segments=segments, floors_missed=[]))
        for r in study.runs
    }
    write_summary_plot(study, results, tmp_path / "summary.png")
    assert (tmp_path / "summary.png").stat().st_size > 0


def test_a_value_out_of_range_makes_that_run_invalid(tmp_path):
    study = load_sweep(_write(tmp_path, TINY + "cases:\n  - {task.dmp.alpha_y: -1.0}\n"))
    bad = [r for r in study.runs if r.error]
    assert len(bad) == 1 and "task.dmp.alpha_y = -1.0 is out of range: must be > 0" in bad[0].error


def test_a_run_the_arm_cannot_do_is_an_invalid_row_not_a_simulation():
    # Valid by the schema, refused by the feasibility checks (as pa-drake run refuses it): a
    # centre 2 m away. The worker neither simulates it nor fails.
    from pa_drake.sweep.engine import execute_run

    text = (SIMS / "free_space_short.yaml").read_text()
    text = text.replace("center: [0.50, 0.0, 0.202]", "center: [2.5, 0.0, 0.202]", 1)
    result = execute_run({"run_id": "far", "scenario_yaml": text})
    assert result["status"] == "invalid" and result["metrics"] is None
    assert "segments[0].pattern.center = [2.5, 0.0, 0.202] is out of range" in result["error"]


# ------------------------------------------------------------------------------------------
# Running on Dask


@pytest.fixture(scope="module")
def serial(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("sweep")
    study = load_sweep(_write(tmp, TINY))
    return study, tmp / "serial", run_study(study, tmp / "serial", workers=1, progress=False)


def test_one_and_two_workers_give_the_same_metrics(serial, tmp_path):
    study, out, one = serial
    two = run_study(study, tmp_path / "two", workers=2, progress=False)
    assert one.count("ok") == two.count("ok") == 4
    assert _physics(one) == _physics(two)
    with (out / "results.csv").open() as f:
        rows = list(csv.DictReader(f))
    assert [r["run_id"] for r in rows] == [r.run_id for r in study.runs]
    assert {
        "task.role_allocation.lambda_1",
        "segments[0].pattern.frequency",
        "status",
        "floors_missed",
        "run_wall_time",
        "seg0.time_to_automation",
    } <= set(rows[0])
    m = json.loads((out / "runs" / "0000" / "metrics.json").read_text())
    assert m["status"] == "ok" and m["overrides"]["segments[0].pattern.frequency"] == 1.2
    assert float(rows[0]["seg0.learned_frequency"]) == m["segments"][0]["learned_frequency"]
    assert (out / "summary.png").stat().st_size > 0
    assert "| (grid) | 4 | 4 |" in (out / "summary.md").read_text()


def test_resume_skips_finished_runs_and_reruns_a_changed_one(serial, tmp_path):
    study, out, first = serial
    again = run_study(study, out, workers=1, progress=False)
    assert again.skipped == 4 and _physics(again) == _physics(first)
    changed = load_sweep(_write(tmp_path, TINY.replace("[1.2, 2.4]", "[1.2, 2.5]")))
    redo = run_study(changed, out, workers=1, progress=False)
    assert redo.skipped == 2 and redo.count("ok") == 4


def test_an_existing_scheduler_runs_the_study_and_a_failed_run_is_recorded(serial, tmp_path):
    """A real LocalCluster started here, used through its address (as --scheduler); one run is
    made to raise inside its worker, and the study still finishes."""
    from distributed import Client, LocalCluster

    study, _, one = serial
    inject = (
        "import pa_drake.run as r\n_simulate = r.simulate\n"
        "def simulate(scenario, **kw):\n"
        "    if scenario.task.role_allocation.lambda_1 == 0.02 and "
        "scenario.segments[0].pattern.frequency == 2.4:\n"
        "        raise RuntimeError('injected failure')\n"
        "    return _simulate(scenario, **kw)\n"
        "r.simulate = simulate\n"
    )
    with (
        LocalCluster(n_workers=2, threads_per_worker=1, dashboard_address="127.0.0.1:0") as cluster,
        Client(cluster) as client,
    ):
        client.run(exec, inject, {})
        out = run_study(
            study, tmp_path / "remote", scheduler=cluster.scheduler_address, progress=False
        )
    assert out.count("ok") == 3 and out.count("failed") == 1
    failed = out.results["0003"]
    assert failed["error"] == "RuntimeError: injected failure"
    assert (
        json.loads((tmp_path / "remote" / "runs" / "0003" / "failed.json").read_text())["status"]
        == "failed"
    )
    good = _physics(out)
    assert all(good[k] == _physics(one)[k] for k in ("0000", "0001", "0002"))


def test_a_worker_that_dies_is_retried_once(tmp_path):
    """The first worker process exits in the middle of the run; its nanny restarts it and the run
    is retried on the fresh process."""
    import dask
    from distributed import Client, LocalCluster

    study = load_sweep(
        _write(tmp_path, TINY.replace("[0.01, 0.02]", "[0.01]").replace("[1.2, 2.4]", "[2.4]"))
    )
    kill = "import os, pa_drake.run as r\nr.simulate = lambda *a, **k: os._exit(1)\n"
    with (
        dask.config.set({"distributed.scheduler.allowed-failures": 1}),
        LocalCluster(n_workers=1, threads_per_worker=1, dashboard_address="127.0.0.1:0") as cluster,
        Client(cluster) as client,
    ):
        client.run(exec, kill, {})
        out = run_study(study, tmp_path / "o", scheduler=cluster.scheduler_address, progress=False)
    assert out.count("ok") == 1


def test_the_command_line_reports_and_exits_by_outcome(tmp_path, capsys):
    f = _write(
        tmp_path,
        TINY.replace("[0.01, 0.02]", "[0.01]").replace("[1.2, 2.4]", "[2.4]")
        + "cases:\n  - {name: bad, task.dmp.alpha_y: -1.0}\n",
    )
    code = main(
        [
            "sweep",
            str(f),
            "--out",
            str(tmp_path / "o"),
            "--workers",
            "1",
            "--duration",
            "1.0",
            "--quiet",
        ]
    )
    printed = capsys.readouterr().out
    assert code == 1, printed
    assert "2 runs (1 invalid)" in printed and "1 ok" in printed and "1 invalid" in printed
    assert "duration: 1.0" in (tmp_path / "o" / "runs" / "0000" / "scenario.yaml").read_text()
    assert main(["sweep", str(tmp_path / "missing.yaml")]) == 2


def test_ctrl_c_keeps_the_finished_runs_and_the_same_command_resumes(tmp_path):
    import signal
    import subprocess
    import sys
    import time

    f = _write(tmp_path, TINY + "seeds: [0, 1, 2]\n")  # 12 runs: some are left at the signal
    out = tmp_path / "o"
    # As from a terminal: SIGINT raises KeyboardInterrupt in the child even when this process
    # was started with SIGINT ignored (a background job of a non-interactive shell), which the
    # child would inherit.
    from_a_terminal = (
        "import runpy, signal; signal.signal(signal.SIGINT, signal.default_int_handler); "
        "runpy.run_module('pa_drake.cli', run_name='__main__', alter_sys=True)"
    )
    cmd = [
        sys.executable,
        "-c",
        from_a_terminal,
        "sweep",
        str(f),
        "--out",
        str(out),
        "--workers",
        "1",
        "--quiet",
    ]
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    deadline = time.monotonic() + 120
    while not list(out.glob("runs/*/metrics.json")) and time.monotonic() < deadline:
        time.sleep(0.2)
    proc.send_signal(signal.SIGINT)
    stdout, stderr = proc.communicate(timeout=60)
    assert proc.returncode == 130, stdout + stderr
    assert "interrupted: the same command runs the rest" in stderr
    assert "Traceback" not in stderr
    with (out / "results.csv").open() as f:
        done = len(list(csv.DictReader(f)))
    assert 1 <= done < 12
    again = subprocess.run(cmd, capture_output=True, text=True, timeout=300)
    assert again.returncode == 0 and f"({done} finished before)" in again.stdout
