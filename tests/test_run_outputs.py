"""`pa-drake run`: exit codes, one-line errors, transactional and identifiable outputs, Ctrl-C.

Exit codes: 0 complete, 1 failed run (safety stop, results not writable, unexpected error),
2 bad input (scenario, options, output folder), 130 interrupted.
"""

import errno
import hashlib
import json
import os
import signal
import threading

import pytest

import pa_drake
from pa_drake.cli import main

SCENARIO = (
    "duration: {duration}\ntask: {{learned_axes: [x, y]{extra}}}\nsegments:\n"
    "  - start: 0\n    pattern: {{shape: circle, center: [0.50, 0.0, 0.202], "
    "size: [0.05, 0.05], frequency: 2.4}}\n"
)


def _scenario(tmp_path, duration=1.0, extra=""):
    path = tmp_path / "s.yaml"
    path.write_text(SCENARIO.format(duration=duration, extra=extra))
    return path


def _run(args, capsys):
    code = main(["run", *map(str, args), "--quiet"])
    captured = capsys.readouterr()
    return code, captured.out, captured.err


def test_a_complete_run_records_what_produced_it(tmp_path, capsys):
    path = _scenario(tmp_path)
    out = tmp_path / "out"
    code, stdout, err = _run([path, "--out", out], capsys)
    assert code == 0, err
    m = json.loads((out / "metrics.json").read_text())
    run = m["run"]
    assert run["status"] == "complete"
    assert run["scenario_text"] == path.read_text()
    assert run["scenario_sha256"] == hashlib.sha256(path.read_bytes()).hexdigest()
    assert run["package_version"] == pa_drake.__version__
    assert run["command"][:2] == ["pa-drake", "run"] or run["command"][0] == "pa-drake"
    assert run["start_time"] <= run["end_time"] and run["simulated_time"] == pytest.approx(1.0)
    # Every run reports the torque-saturation time and the peak joint speed against its limit.
    assert m["safety"]["torque_saturation_time"] == 0.0
    assert 0.0 < m["safety"]["peak_joint_speed_ratio"] < 1.0
    assert m["safety_events"] == []
    assert "safety: torque saturated 0.000 s, peak joint speed" in stdout
    assert not [p for p in out.iterdir() if p.name.startswith(".")]  # no staging left


def test_a_folder_with_another_runs_files_is_refused_unless_force(tmp_path, capsys):
    path = _scenario(tmp_path)
    out = tmp_path / "out"
    out.mkdir()
    (out / "replay.html").write_text("an older run")
    (out / "notes.txt").write_text("mine")
    code, _, err = _run([path, "--out", out], capsys)
    assert code == 2
    assert err.strip() == (
        f"error: {out}: holds another run's files (replay.html); choose "
        "another --out or pass --force to replace them"
    )
    code, _, err = _run([path, "--out", out, "--force"], capsys)
    assert code == 0, err
    assert not (out / "replay.html").exists()  # not left beside the new run's files
    assert (out / "notes.txt").read_text() == "mine"
    assert json.loads((out / "metrics.json").read_text())["run"]["status"] == "complete"


def test_an_output_folder_that_cannot_be_created_is_found_before_simulating(tmp_path, capsys):
    path = _scenario(tmp_path)
    blocker = tmp_path / "file"
    blocker.write_text("")
    code, stdout, err = _run([path, "--out", blocker / "out"], capsys)
    assert code == 2
    assert err.startswith(f"error: {blocker / 'out'}: cannot create the output folder")
    assert stdout == ""  # nothing simulated


def test_a_full_disk_loses_nothing_half_written(tmp_path, capsys, monkeypatch):
    import pa_drake.run as run_module

    def full(*args, **kwargs):
        raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))

    monkeypatch.setattr(run_module.np, "savez_compressed", full)
    path = _scenario(tmp_path)
    out = tmp_path / "out"
    code, _, err = _run([path, "--out", out], capsys)
    assert code == 1
    assert err.strip() == (
        f"error: {out}: cannot write the results: No space left on device; "
        "the run's results are lost"
    )
    assert list(out.iterdir()) == []  # no 0-byte metrics.json, no staging


def test_a_safety_stop_exits_1_with_one_line_and_lists_the_events(tmp_path, capsys, monkeypatch):
    import pa_drake.feasibility

    # d_p = 1e4 N·s/m is refused by check_feasible (the sampled loop is unstable); skipped
    # here to see what the monitor does with it.
    monkeypatch.setattr(pa_drake.feasibility, "check_feasible", lambda *a, **k: {})
    path = _scenario(tmp_path, duration=3.0, extra=", impedance: {d_p: 1.0e+4}")
    out = tmp_path / "out"
    code, _, err = _run([path, "--out", out], capsys)
    assert code == 1
    lines = err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith(
        f"error: {path}: the safety monitor stopped the arm (t = "
    ), err
    assert "joint_velocity of joint A" in lines[0]
    m = json.loads((out / "metrics.json").read_text())
    assert m["run"]["status"] == "failed"
    first = m["safety_events"][0]
    assert set(first) == {"time", "kind", "joint", "value", "limit", "unit"}
    assert abs(first["value"]) > first["limit"]
    assert m["run"]["simulated_time"] == pytest.approx(first["time"] + 1.0, abs=2e-3)


def test_ctrl_c_stops_the_simulation_and_keeps_what_was_simulated(tmp_path, capsys):
    path = _scenario(tmp_path, duration=60.0)
    out = tmp_path / "out"
    timer = threading.Timer(3.0, os.kill, (os.getpid(), signal.SIGINT))
    timer.start()
    try:
        code, _, err = _run([path, "--out", out], capsys)
    finally:
        timer.cancel()
    assert code == 130
    assert "interrupted at t = " in err
    m = json.loads((out / "metrics.json").read_text())
    assert m["run"]["status"] == "interrupted"
    assert 0.0 < m["run"]["simulated_time"] < 60.0
    assert (out / "signals.npz").exists()


def test_an_unexpected_error_is_one_line_and_a_traceback_only_with_debug(
    tmp_path, capsys, monkeypatch
):
    import pa_drake.run as run_module

    def broken(*args, **kwargs):
        raise RuntimeError("something inside broke")

    monkeypatch.setattr(run_module, "run_scenario", broken)
    path = _scenario(tmp_path)
    code, _, err = _run([path, "--out", tmp_path / "out"], capsys)
    assert code == 1
    assert err.strip() == (
        "error: RuntimeError: something inside broke (run with --debug for the traceback)"
    )
    with pytest.raises(RuntimeError, match="something inside broke"):
        main(["run", str(path), "--out", str(tmp_path / "out2"), "--quiet", "--debug"])


@pytest.mark.parametrize("option", [["--duration", "nan"], ["--duration", "-1"], ["--port", "0"]])
def test_bad_options_exit_2(tmp_path, option, capsys):
    with pytest.raises(SystemExit) as e:
        main(["run", str(_scenario(tmp_path)), *option])
    assert e.value.code == 2


def test_a_wiping_run_writes_nothing_else_on_stderr(tmp_path):
    """A scene with a table makes Drake note that half spaces take no part in deformable
    contact; that note is not the run's, so a run's stderr (and a failure's one line) holds
    only pa-drake's own lines. Run as a user would, in a process of its own."""
    import subprocess
    import sys

    path = tmp_path / "w.yaml"
    path.write_text(
        "duration: 0.2\ntask: {force_controlled_axis: z}\ntable: {height: 0.19}\n"
        "segments:\n  - start: 0\n    pattern: {shape: ellipse, center: [0.55, 0.0, 0.184], "
        "size: [0.06, 0.03]}\n"
    )
    proc = subprocess.run(
        [sys.executable, "-m", "pa_drake.cli", "run", str(path), "--out", str(tmp_path / "o")]
        + ["--quiet"],
        capture_output=True,
        text=True,
        env={**os.environ, "MPLBACKEND": "Agg"},
        timeout=300,
    )
    assert proc.returncode == 0, proc.stderr
    assert proc.stderr == ""


def test_ctrl_c_while_the_files_are_renamed_leaves_one_runs_files(tmp_path, capsys, monkeypatch):
    """Ctrl-C between two renames of the new files into a folder of an older run: the renames
    finish first (the folder holds the new run's files, none of the old one's), then the
    command stops as interrupted."""
    import pa_drake.run

    path = _scenario(tmp_path, duration=0.2)
    out = tmp_path / "out"
    out.mkdir()
    (out / "replay.html").write_text("an older run's")
    real = os.replace
    calls = []

    def replace(src, dst):
        calls.append(dst)
        if len(calls) == 1:
            os.kill(os.getpid(), signal.SIGINT)
        real(src, dst)

    monkeypatch.setattr(pa_drake.run.os, "replace", replace)
    code, _, err = _run([path, "--out", out, "--force"], capsys)
    assert code == 130, err
    assert len(calls) >= 2  # every file renamed after the Ctrl-C of the first rename
    assert (out / "metrics.json").exists() and not (out / "replay.html").exists()
    assert json.loads((out / "metrics.json").read_text())["run"]["status"] == "complete"


def test_a_sigint_handler_set_outside_python_gives_way_to_the_default_on_exit(monkeypatch):
    # signal.signal returns None when the previous handler was not set from Python (an embedding
    # C program); that None cannot be installed back, so the default handler is restored instead
    # of leaving the run's own handler behind.
    import signal

    from pa_drake.run import _Deferred, _Interrupt

    real = signal.signal
    original = signal.getsignal(signal.SIGINT)
    try:
        for block in (_Deferred, _Interrupt):
            calls = []

            def installed_from_c(signum, handler, calls=calls):
                previous = real(signum, handler)
                calls.append(handler)
                return None if len(calls) == 1 else previous

            monkeypatch.setattr(signal, "signal", installed_from_c)
            with block():
                assert signal.getsignal(signal.SIGINT) not in (original, signal.SIG_DFL)
            assert signal.getsignal(signal.SIGINT) is signal.SIG_DFL
            monkeypatch.setattr(signal, "signal", real)
    finally:
        signal.signal(signal.SIGINT, original)
