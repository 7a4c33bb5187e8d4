"""Cost of one control tick of the three learning systems inside a Drake Simulator.

Diagram (all at time_step = 1 ms)::

    Sine (p, ṗ, p̈ of a 5 cm circle at 2.4 rad/s, further axes phase-shifted) + 0.5 m offset
        ├─► AdaptiveFrequencyOscillators ──Ω, α₀──► PeriodicDmp ──p_d──► RoleAllocation
        └──────────────── p, ṗ, p̈ ──────────────────┘        κ ◄───────────┘
    ConstantVectorSource (F_h, 3) ──────────────────────────────────────► RoleAllocation

The operator force is held at 12 N (above λ₂ = 10 N), so κ stays 0 and the DMP's RLS update and
the oscillators' adaptation run at full gain on every tick: the most expensive regime (at κ = 1 the
DMP skips the weight update and the measured inputs).

What is measured (nothing is subtracted):

* ``step``: wall time of ``simulator.AdvanceTo(t + dt)``, one call per tick, timed with
  ``time.perf_counter_ns`` around the call.  It includes the Simulator's own stepping and event
  dispatch, the C++ sources and adder, the three Python update handlers, and the Python-side cost of
  the call itself.
* ``chunk``: wall time of ``AdvanceTo`` over ``--chunk`` ticks divided by the number of ticks
  (less call overhead, and the percentile is over chunk means, so it is smoother).
* ``floor``: the same sources driving one do-nothing Python system with a 1 ms periodic discrete
  update (framework cost of a Python handler at all), for reference only.

Python's garbage collector stays enabled.  Run: ``.venv/bin/python benchmarks/learning_tick.py``.
"""

from __future__ import annotations

import argparse
import math
import os
import platform
import time
from importlib.metadata import version

import numpy as np
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder, LeafSystem
from pydrake.systems.primitives import Adder, ConstantVectorSource, Sine

from pa_drake.learning import AdaptiveFrequencyOscillators, PeriodicDmp, RoleAllocation
from pa_drake.params import DmpParams, OscillatorParams, RoleAllocationParams

DT = 1e-3
FREQ = 2.4
AMPLITUDE = 0.05
OFFSET = 0.5


def _sources(builder, m):
    phases = np.array([math.pi / 2 if i % 2 == 0 else 0.0 for i in range(m)]) + 0.3 * np.arange(m)
    sine = builder.AddSystem(Sine(np.full(m, AMPLITUDE), np.full(m, FREQ), phases))
    offset = builder.AddSystem(ConstantVectorSource(np.full(m, OFFSET)))
    adder = builder.AddSystem(Adder(2, m))
    builder.Connect(sine.get_output_port(0), adder.get_input_port(0))
    builder.Connect(offset.get_output_port(), adder.get_input_port(1))
    p0 = OFFSET + AMPLITUDE * np.sin(phases)
    return sine, adder, p0


def build(num_basis: int, m: int):
    """The benchmark diagram and a function that sets its initial conditions."""
    b = DiagramBuilder()
    sine, adder, p0 = _sources(b, m)
    force = b.AddSystem(ConstantVectorSource(np.array([12.0, 0.0, 0.0])))
    osc = b.AddSystem(AdaptiveFrequencyOscillators(m, OscillatorParams(), DT))
    dmp = b.AddSystem(PeriodicDmp(m, DmpParams(num_basis=num_basis), DT))
    role = b.AddSystem(RoleAllocation(m, 3, RoleAllocationParams(), DT))
    kappa = role.GetOutputPort("automation_level")
    b.Connect(adder.get_output_port(), osc.GetInputPort("measured_position"))
    b.Connect(kappa, osc.GetInputPort("automation_level"))
    b.Connect(osc.GetOutputPort("common_frequency"), dmp.GetInputPort("common_frequency"))
    b.Connect(osc.GetOutputPort("offset"), dmp.GetInputPort("anchor"))
    b.Connect(kappa, dmp.GetInputPort("automation_level"))
    b.Connect(adder.get_output_port(), dmp.GetInputPort("measured_position"))
    b.Connect(sine.get_output_port(1), dmp.GetInputPort("measured_velocity"))
    b.Connect(sine.get_output_port(2), dmp.GetInputPort("measured_acceleration"))
    b.Connect(force.get_output_port(), role.GetInputPort("external_force"))
    b.Connect(adder.get_output_port(), role.GetInputPort("measured_position"))
    b.Connect(dmp.GetOutputPort("desired_position"), role.GetInputPort("desired_position"))
    diagram = b.Build()

    def init(root):
        osc.set_initial_offset(osc.GetMyMutableContextFromRoot(root), p0)
        dmp.set_initial_position(dmp.GetMyMutableContextFromRoot(root), p0)

    return diagram, init, (osc, dmp, role)


class _Idle(LeafSystem):
    """A Python system whose 1 ms periodic discrete update does nothing (framework floor)."""

    def __init__(self, m):
        super().__init__()
        self.DeclareVectorInputPort("u", m)
        self.DeclareDiscreteState(1)
        self.DeclarePeriodicDiscreteUpdateEvent(DT, 0.0, self._update)

    def _update(self, context, discrete_state):
        pass


def build_floor(m: int):
    b = DiagramBuilder()
    _, adder, _ = _sources(b, m)
    idle = b.AddSystem(_Idle(m))
    b.Connect(adder.get_output_port(), idle.get_input_port())
    return b.Build(), (lambda root: None), ()


class _Bench:
    """One diagram in a Simulator, advanced tick by tick; keeps the timings of every round."""

    def __init__(self, diagram, init, warmup: int):
        self.sim = Simulator(diagram)
        init(self.sim.get_mutable_context())
        self.sim.Initialize()
        self.t = 0.0
        for _ in range(warmup):
            self.t += DT
            self.sim.AdvanceTo(self.t)
        self.step_us = []
        self.chunk_us = []

    def round(self, steps: int, chunk: int) -> None:
        clock = time.perf_counter_ns
        sim = self.sim
        t = self.t
        per_step = np.empty(steps)
        for k in range(steps):
            t += DT
            t0 = clock()
            sim.AdvanceTo(t)
            per_step[k] = clock() - t0
        per_chunk = np.empty(max(1, steps // chunk))
        for k in range(per_chunk.size):
            t += chunk * DT
            t0 = clock()
            sim.AdvanceTo(t)
            per_chunk[k] = (clock() - t0) / chunk
        self.t = t
        self.step_us.append(per_step / 1e3)
        self.chunk_us.append(per_chunk / 1e3)

    def stats(self):
        step = np.concatenate(self.step_us)
        chunked = np.concatenate(self.chunk_us)
        return (
            float(np.median(step)),
            float(np.percentile(step, 99)),
            float(np.median(chunked)),
            float(np.percentile(chunked, 99)),
        )


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--basis", type=int, nargs="+", default=[15, 30, 60, 120, 240])
    ap.add_argument("--axes", type=int, nargs="+", default=[1, 2, 3])
    ap.add_argument("--steps", type=int, default=6000, help="ticks timed one by one per case")
    ap.add_argument("--chunk", type=int, default=100, help="ticks per chunk")
    ap.add_argument(
        "--rounds",
        type=int,
        default=10,
        help="cases are measured interleaved in this many rounds, so that a slow "
        "spell of the machine spreads over all cases instead of hitting one",
    )
    ap.add_argument("--warmup", type=int, default=500)
    args = ap.parse_args(argv)
    per_round = max(1, args.steps // args.rounds)

    print(
        f"python {platform.python_version()}, drake {version('drake')}, "
        f"numpy {np.__version__}, {platform.machine()}, {os.cpu_count()} CPUs"
    )
    print(
        f"time_step = {DT * 1e3:g} ms; per case {per_round * args.rounds} ticks timed one by "
        f"one and {args.rounds * max(1, per_round // args.chunk)} chunks of {args.chunk} ticks, "
        f"in {args.rounds} interleaved rounds; warm-up {args.warmup} ticks"
    )
    print(
        "µs per tick of the whole diagram (3 learning systems + C++ sources + Simulator "
        "stepping), nothing subtracted"
    )
    print()
    cases = {}
    for m in args.axes:
        floor_diagram, floor_init, _ = build_floor(m)
        cases[("floor", m)] = (_Bench(floor_diagram, floor_init, args.warmup), None)
        for n in args.basis:
            diagram, init, systems = build(n, m)
            cases[(n, m)] = (_Bench(diagram, init, args.warmup), systems[2])
    for _ in range(args.rounds):
        for bench, _ in cases.values():
            bench.round(per_round, args.chunk)

    print(
        "|  N | m | step median | step p99 | chunk median | chunk p99 | "
        "step median / 1 ms | κ at end |"
    )
    print("|---:|--:|---:|---:|---:|---:|---:|---:|")
    medians = {}
    for m in args.axes:
        for key in [(n, m) for n in args.basis] + [("floor", m)]:
            bench, role = cases[key]
            med, p99, cmed, cp99 = bench.stats()
            medians[key] = med
            if role is None:
                kappa = "-"
            else:
                ctx = role.GetMyContextFromRoot(bench.sim.get_context())
                kappa = f"{role.GetOutputPort('automation_level').Eval(ctx)[0]:.2f}"
            label = f"{key[0]:>3}" if key[0] != "floor" else "floor"
            print(
                f"| {label} | {m} | {med:6.1f} | {p99:6.1f} | {cmed:6.1f} | {cp99:6.1f} | "
                f"{med / (DT * 1e6) * 100:4.1f} % | {kappa} |"
            )
    print()
    for m in args.axes:
        if (30, m) in medians and (240, m) in medians:
            print(f"m = {m}: step median N=240 / N=30 = {medians[(240, m)] / medians[(30, m)]:.2f}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
