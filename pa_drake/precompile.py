"""The first run's kernel compilation, on two processes.

A kernel (:mod:`pa_drake.jit`) is compiled at its first call and cached on disk; on a machine
whose cache is empty the first run compiles every kernel of its diagram, one after the other.
:func:`build` splits that work: a child process builds the learners of :data:`CHILD_SYSTEMS`
alone (default parameters: a kernel's machine code depends on the types of its arguments, not
on the parameters' values) and runs two of their updates, which compiles and caches their
kernels, while this process builds the diagram and does the same for the others
(:func:`warm`, on a throwaway context, so the run itself is unchanged). :func:`build` then
waits for the child, so the run's first tick loads the child's kernels from the cache.

Nothing happens when the cache already holds the kernels (:func:`cache_is_cold`), under
``NUMBA_DISABLE_JIT=1``, or when the child cannot start (the run then compiles everything
itself, as without this module).
"""

from __future__ import annotations

import os
import subprocess
import sys
from collections.abc import Callable
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from pa_drake.jit import CACHE_DIR

if TYPE_CHECKING:
    from pa_drake.diagram import Simulation

__all__ = ["CHILD_SYSTEMS", "KERNEL_SYSTEMS", "build", "cache_is_cold", "start", "warm"]

#: The diagram's systems whose updates call kernels (``Simulation.systems`` names).
KERNEL_SYSTEMS = (
    "controller",
    "force_controller",
    "safety_monitor",
    "role_allocation",
    "dmp",
    "oscillators",
)
#: Those whose kernels the child compiles: the oscillators' step with its callees and the DMP's
#: step take about as long to compile as the controller's law, F_h estimate and the rest.
CHILD_SYSTEMS = ("oscillators", "dmp")

#: Longest wait for the child [s]; past it the run goes on (and compiles what is missing).
CHILD_TIMEOUT = 120.0


def cache_is_cold(cache_dir: str = CACHE_DIR) -> bool:
    """Whether the kernel cache lacks this source's oscillators' step: numba's index file of
    ``oscillators_step`` (named after its module, name, line and Python version) newer than the
    source file (numba recompiles a kernel whose source changed)."""
    from pa_drake.learning import oscillators

    code = oscillators.oscillators_step.py_func.__code__
    source = Path(code.co_filename)
    name = (
        f"{source.stem}.{code.co_name}-{code.co_firstlineno}"
        f".py{sys.version_info.major}{sys.version_info.minor}.nbi"
    )
    stamp = source.stat().st_mtime
    return not any(f.stat().st_mtime >= stamp for f in Path(cache_dir).rglob(name))


def start() -> subprocess.Popen | None:
    """On a cold cache, the child that compiles the kernels of :data:`CHILD_SYSTEMS`
    (module docstring); None when there is nothing to do or it cannot start."""
    if os.environ.get("NUMBA_DISABLE_JIT", "0") not in ("", "0") or not cache_is_cold():
        return None
    try:
        return subprocess.Popen(
            [sys.executable, "-P", "-m", "pa_drake.precompile"],  # -P: not the cwd's sources
            stdin=subprocess.DEVNULL,
            stdout=subprocess.DEVNULL,
            stderr=subprocess.DEVNULL,
            env={**os.environ, "NUMBA_CACHE_DIR": CACHE_DIR},
        )
    except OSError:
        return None


def build(make: Callable[[], Simulation], in_parallel: bool = True) -> Simulation:
    """``make()`` (a diagram's builder), with a first run's kernels compiled meanwhile: with
    ``in_parallel`` and a child started (:func:`start`), this process then warms the systems not
    in :data:`CHILD_SYSTEMS` (:func:`warm`) and waits for the child, at most
    :data:`CHILD_TIMEOUT`. The child is ended and reaped whatever happens (``make`` failing,
    Ctrl-C)."""
    child = start() if in_parallel else None
    try:
        sim = make()
        if child is not None:
            warm(sim, [name for name in KERNEL_SYSTEMS if name not in CHILD_SYSTEMS])
            child.wait(timeout=CHILD_TIMEOUT)
    except subprocess.TimeoutExpired:
        pass
    finally:
        if child is not None and child.poll() is None:
            child.kill()
            child.wait()
    return sim


def _two_updates(system, context) -> None:
    """Two periodic updates of ``system`` (the second from the state the first computed)."""
    for _ in range(2):
        values = system.EvalUniquePeriodicDiscreteUpdate(context)
        context.SetDiscreteState(values)


def warm(sim, names) -> None:
    """Two periodic updates of each system ``names`` of ``sim``, on a throwaway context at the
    scenario's initial conditions (compiles their kernels)."""
    try:
        root = sim.diagram.CreateDefaultContext()
        sim.set_initial_conditions(root)
        for name in names:
            system = sim.systems.get(name)
            if system is not None and system.GetUniquePeriodicDiscreteUpdateAttribute():
                _two_updates(system, system.GetMyMutableContextFromRoot(root))
    except Exception:
        return  # the run compiles what is left at its first tick (and meets the error there)


def _warm_learners() -> None:
    """The child: each system of :data:`CHILD_SYSTEMS` alone, its inputs fixed, two updates."""
    from pa_drake.learning.dmp import PeriodicDmp
    from pa_drake.learning.oscillators import AdaptiveFrequencyOscillators

    for system in (AdaptiveFrequencyOscillators(2), PeriodicDmp(2)):
        context = system.CreateDefaultContext()
        for i in range(system.num_input_ports()):
            port = system.get_input_port(i)
            port.FixValue(context, np.full(port.size(), 0.5))
        _two_updates(system, context)


if __name__ == "__main__":
    _warm_learners()
