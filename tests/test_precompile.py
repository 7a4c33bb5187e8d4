"""The first run's kernels compiled on two processes (pa_drake.precompile): same results."""

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

from pa_drake import precompile
from pa_drake.precompile import cache_is_cold

ROOT = Path(__file__).resolve().parents[1]


def _run(tmp_path, name, cache):
    out = tmp_path / name
    env = {**os.environ, "NUMBA_CACHE_DIR": str(cache)}
    cmd = [sys.executable, "-m", "pa_drake.cli", "run", "sims/free_space_short.yaml"]
    cmd += ["--duration", "0.3", "--quiet", "--out", str(out)]
    done = subprocess.run(cmd, cwd=ROOT, env=env, capture_output=True, text=True, timeout=600)
    assert done.returncode == 0, done.stderr
    return json.loads((out / "metrics.json").read_text()), done.stderr


def _results(metrics):
    return {k: v for k, v in metrics.items() if k not in ("run", "wall_time", "real_time_factor")}


def test_a_cold_cache_is_filled_and_the_run_is_the_same_as_a_warm_one(tmp_path):
    cache = tmp_path / "cache"
    assert cache_is_cold(str(cache))
    cold, err = _run(tmp_path, "cold", cache)
    assert "compiling kernels (first run only)" in err
    assert not cache_is_cold(str(cache))
    warm, err = _run(tmp_path, "warm", cache)
    assert "compiling kernels" not in err  # every kernel came from the cache
    assert _results(cold) == _results(warm)


def test_the_child_compiles_the_learners_kernels_and_only_those(tmp_path):
    cache = tmp_path / "cache"
    env = {**os.environ, "NUMBA_CACHE_DIR": str(cache)}
    cmd = [sys.executable, "-P", "-m", "pa_drake.precompile"]
    subprocess.run(cmd, cwd=tmp_path, env=env, check=True, timeout=600)
    names = {p.name.split("-")[0] for p in cache.rglob("*.nbi")}
    assert {"oscillators.oscillators_step", "dmp.dmp_step"} <= names
    assert not any(n.startswith(("law.", "force_estimate.", "safety.")) for n in names), names
    assert not cache_is_cold(str(cache))


def test_nothing_starts_without_the_jit(monkeypatch):
    monkeypatch.setenv("NUMBA_DISABLE_JIT", "1")
    assert precompile.start() is None


def _sleeping_child():
    return subprocess.Popen([sys.executable, "-c", "import time; time.sleep(60)"])


def test_a_child_that_hangs_is_ended_and_reaped(monkeypatch):
    children = []
    monkeypatch.setattr(
        precompile, "start", lambda: children.append(_sleeping_child()) or children[-1]
    )
    monkeypatch.setattr(precompile, "warm", lambda sim, names: None)
    monkeypatch.setattr(precompile, "CHILD_TIMEOUT", 0.2)
    assert precompile.build(lambda: "the diagram") == "the diagram"
    assert children[-1].returncode is not None  # ended and waited for: no zombie

    def fails():
        raise RuntimeError("no diagram")

    with pytest.raises(RuntimeError, match="no diagram"):
        precompile.build(fails)
    assert children[-1].returncode is not None
    precompile.build(lambda: None, in_parallel=False)
    assert len(children) == 2  # no child without in_parallel
