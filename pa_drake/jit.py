"""Compiled kernels: numba's ``njit`` with its cache in the user's cache folder.

The numerical kernels of the learners (:mod:`pa_drake.learning.oscillators`,
:mod:`pa_drake.learning.dmp`, :mod:`pa_drake.learning.role_allocation`), the controller
(:mod:`pa_drake.control.law`, :mod:`pa_drake.control.tank`, :mod:`pa_drake.control.force`,
:mod:`pa_drake.robot.force_estimate`) and the safety monitor (:mod:`pa_drake.safety`) are
module-level functions decorated with :func:`kernel`,
i.e. ``numba.njit(cache=True)``: compiled to machine code at their first call, and the machine
code kept on disk so that later runs load it instead of compiling again.

* Cache folder: ``NUMBA_CACHE_DIR`` if the user set it, else ``$XDG_CACHE_HOME/pa-drake/numba``
  (``~/.cache/pa-drake/numba``), never the source tree. It must be chosen before numba is
  imported, which is why every kernel module imports numba through this one.
* A compilation (a cache miss: first run, or a kernel's source changed) prints one line to
  standard error, ``pa-drake: compiling kernels (first run only)``, once per process.
* ``NUMBA_DISABLE_JIT=1`` runs the same functions as plain Python (debugging, coverage).
"""

import os
import sys
from collections.abc import Callable
from pathlib import Path
from typing import TYPE_CHECKING, Any

__all__ = ["CACHE_DIR", "kernel"]


def _cache_dir() -> str:
    given = os.environ.get("NUMBA_CACHE_DIR")
    if given:
        return given
    base = os.environ.get("XDG_CACHE_HOME") or str(Path.home() / ".cache")
    return str(Path(base) / "pa-drake" / "numba")


#: Where numba keeps the compiled kernels.
CACHE_DIR = _cache_dir()
os.environ.setdefault("NUMBA_CACHE_DIR", CACHE_DIR)

import numba  # noqa: E402  (after NUMBA_CACHE_DIR is set)
from numba.core import event  # noqa: E402

if TYPE_CHECKING:
    from numba.core.dispatcher import Dispatcher


class _CompileNotice(event.Listener):
    """Prints the compile notice once, at the first compilation of a pa_drake kernel."""

    shown = False

    def on_start(self, event_: event.Event) -> None:
        if _CompileNotice.shown:
            return
        dispatcher = (event_.data or {}).get("dispatcher")
        module = getattr(getattr(dispatcher, "py_func", None), "__module__", "") or ""
        if module.startswith("pa_drake"):
            _CompileNotice.shown = True
            print("pa-drake: compiling kernels (first run only)", file=sys.stderr, flush=True)

    def on_end(self, event_: event.Event) -> None:
        pass


event.register("numba:compile", _CompileNotice())


def kernel[F: Callable[..., Any]](function: F) -> "Dispatcher[F]":
    """``numba.njit(cache=True)``: ``function`` compiled at its first call, cached on disk."""
    return numba.njit(cache=True)(function)
