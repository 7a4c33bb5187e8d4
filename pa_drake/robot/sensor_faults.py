"""Fault injection on the estimated operator force F_h (robustness tests).

:class:`ForceSensorFault` sits between the force estimator
(:class:`~pa_drake.robot.force_estimate.ExternalForceEstimator`) and the systems that read F_h
(the role allocation and, for wiping, the normal-force law) when a scenario has
a ``faults`` block (:class:`pa_drake.scenario.FaultConfig`). It passes the estimate
through, modified in time windows:

* bias: a constant force vector added (e.g. a torque-sensor offset: 5 N);
* noise: white Gaussian noise of the given RMS per component, per control tick, reproducible
  (a function of the seed and the tick index only; drawn in blocks of 1000 ticks);
* dropout: the estimate reads exactly zero (a lost sensor stream held at 0);
* NaN samples: one control tick reading NaN on every component at each listed time.

The output is a direct function of the input and the time (no state), so inserting it adds no
delay. The estimator's output is a discrete state, so no algebraic loop is formed.

Ports: input ``external_force`` (n), output ``external_force`` (n), n = 3 by default.
"""

import math
from typing import TYPE_CHECKING

import numpy as np
from pydrake.systems.framework import LeafSystem

if TYPE_CHECKING:
    from pa_drake.scenario import FaultConfig

__all__ = ["ForceSensorFault"]

_BLOCK = 1000


class ForceSensorFault(LeafSystem):
    """F_h with the faults of a :class:`pa_drake.scenario.FaultConfig` applied."""

    def __init__(self, faults: "FaultConfig", time_step: float = 1e-3, size: int = 3) -> None:
        super().__init__()
        if not time_step > 0:
            raise ValueError(f"time_step = {time_step!r} must be > 0")
        self._dt = float(time_step)
        self._n = int(size)
        bias = faults.bias
        self._bias = None
        if bias is not None:
            self._bias = (
                np.asarray(bias.force, dtype=float).reshape(self._n),
                float(bias.start),
                float(bias.start + bias.duration),
            )
        noise = faults.noise
        self._noise = None
        if noise is not None and noise.rms > 0:
            self._noise = (
                float(noise.rms),
                int(noise.seed),
                float(noise.start),
                float(noise.start + noise.duration),
            )
        drop = faults.dropout
        self._dropout = (
            None if drop is None else (float(drop.start), float(drop.start + drop.duration))
        )
        self._nan_ticks = frozenset(round(t / self._dt) for t in faults.nan_at)
        self._block_index = None
        self._block = None
        self.DeclareVectorInputPort("external_force", self._n)
        self.DeclareVectorOutputPort("external_force", self._n, self._calc)

    def _noise_sample(self, tick: int, rms: float, seed: int) -> np.ndarray:
        index = tick // _BLOCK
        if index != self._block_index:  # a cache of a pure function of (seed, tick)
            rng = np.random.default_rng((seed, index))
            self._block = rng.normal(0.0, rms, (_BLOCK, self._n))
            self._block_index = index
        return self._block[tick % _BLOCK]

    def _calc(self, context, output):
        t = context.get_time()
        tick = round(t / self._dt)
        if tick in self._nan_ticks:
            output.SetFromVector(np.full(self._n, math.nan))
            return
        if self._dropout is not None and self._dropout[0] <= t < self._dropout[1]:
            output.SetFromVector(np.zeros(self._n))
            return
        f = self.get_input_port(0).Eval(context).copy()
        if self._bias is not None and self._bias[1] <= t < self._bias[2]:
            f += self._bias[0]
        if self._noise is not None:
            rms, seed, start, end = self._noise
            if start <= t < end:
                f += self._noise_sample(tick, rms, seed)
        output.SetFromVector(f)
