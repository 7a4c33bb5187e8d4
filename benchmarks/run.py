"""The performance benchmark of issue 7: one command, one table.

In one run, on the same model (``pa_drake.robot.plant.add_arm_world``) and time step (1 ms):

1. **bare plant**: the arm under Drake's C++ ``JointStiffnessController`` (gravity compensation
   plus joint PD, gains scaled to the joint inertia at the home pose), 20 s in free space holding
   the home pose, and 20 s pressing the sponge on the table of ``sims/wiping.yaml`` (the joint
   set-point is the home pose with the tool tip 8 mm below the table top, reached over 2 s; the
   sponge stays pressed, no sliding);
2. **full diagram**: ``pa_drake.diagram.build_simulation`` of the first 20 s of
   ``sims/free_space.yaml`` and of ``sims/wiping.yaml`` (the operator demonstrating), loggers
   included, time to build excluded;
3. **ratio** full / bare, pair by pair (each repetition runs the four simulations back to back),
   median, min and max over the repetitions (wall time; the CPU time of the simulating thread
   is given too, as the machine may be shared);
4. **controller tick per LeafSystem**: every Python system's update and output callbacks are
   wrapped with a clock (``time.thread_time_ns``: CPU time of the thread, so that other
   processes on a shared machine do not count) while the full diagram runs (a separate
   measurement run; the clock's own cost, calibrated at start, is subtracted); per tick and per
   system the callback times are summed, and the table gives the median and p99 over the ticks
   and the median's share of the 1 ms period.
   "all Python systems" is the per-tick sum; it excludes the framework's own dispatch of the
   calls and the plant. The controller's row includes the F_h estimate, which it computes in
   its own tick (``TankImpedanceController(estimate_external_force=True)``; there is no
   separate estimator system in the diagram);
5. **tick growth** with the number of basis functions N and learned axes m: the three learning
   systems in a Simulator, stepped tick by tick (``benchmarks/learning_tick.py``'s diagram and
   timer), median µs per tick;
6. **peer**: the PyPI package ``pydmps`` (``pip install -e .[bench]``; the row is skipped if it is
   missing). Per-step cost of its rhythmic DMP (``DMPs_rhythmic.step``, one sample at a time)
   against this project's DMP step with the same N and axes: the ``PeriodicDmp`` system's update
   (learning, κ = 0) evaluated through Drake with fixed inputs, and the numerical core of
   ``pa_drake.learning.dmp`` without Drake. Accuracy: both learn a figure 8 (x at ω, y at 2ω,
   10 cm × 5 cm, ω = 1.1 rad/s, sampled at 1 kHz) from the same samples; this project's DMP online,
   one sample at a time by RLS over ``--periods`` periods, pydmps in batch
   (``imitate_path``, locally weighted regression) from the same samples (all periods are the same
   curve, so one period carries all of them). Each then runs one period without learning from the
   demonstration's start, and the RMS distance to the figure 8 is reported. The step costs are
   timed alternately, one ``PeriodicDmp`` update then one pydmps step, so that both see the same
   machine conditions. Each package keeps its own gains and basis width (pydmps: a_y = 25,
   b_y = a_y / 4, h = N; this project: ``DmpParams``).

``--json FILE`` writes ``free_space_ratio``, ``contact_ratio`` (medians over the repetitions),
``tick_median_us``, ``tick_p99_us`` (all Python systems per tick, the worse of the two cases),
``n_scaling_ratio`` (learning tick at N = 240 over N = 30, the largest over m) and
``dmp_vs_pydmps_ratio`` (``PeriodicDmp`` update, learning, over ``pydmps`` step, m = 2, N = 60;
null when pydmps is missing) and ``dmp_reproduction_vs_pydmps_ratio`` (the same with the
``PeriodicDmp`` reproducing at κ = 1, like for like with pydmps' step, which does not learn).
``--quick`` runs a reduced version (2 s simulations, fewer cases) in under a
minute; its figures are indicative only.

Usage: ``.venv/bin/python benchmarks/run.py [--quick] [--json FILE] [--repeats 3]``
"""

from __future__ import annotations

import argparse
import contextlib
import dataclasses
import json
import math
import os
import platform
import statistics
import sys
import time
from importlib.metadata import version
from pathlib import Path

import numpy as np
from pydrake.systems.analysis import Simulator
from pydrake.systems.controllers import JointStiffnessController
from pydrake.systems.framework import DiagramBuilder, LeafSystem
from pydrake.systems.primitives import ConstantVectorSource, TrajectorySource
from pydrake.trajectories import PiecewisePolynomial

sys.path.insert(0, str(Path(__file__).resolve().parent))
import learning_tick

from pa_drake.diagram import build_simulation
from pa_drake.learning import dmp as dmp_core
from pa_drake.learning.dmp import PeriodicDmp
from pa_drake.params import DmpParams
from pa_drake.robot.plant import add_arm_world
from pa_drake.scenario import load_scenario

ROOT = Path(__file__).resolve().parents[1]
FREE_SPACE = ROOT / "sims" / "free_space.yaml"
WIPING = ROOT / "sims" / "wiping.yaml"
DT = 1e-3
#: Depth of the bare plant's joint set-point below the table top (tool tip), m.
PRESS_DEPTH = 0.008
FIGURE8 = dict(size=(0.10, 0.05), frequency=1.1, center=(0.52, 0.06))


# ------------------------------------------------------------------------------------------
# Machine
# ------------------------------------------------------------------------------------------


def machine() -> str:
    cpu = "?"
    with contextlib.suppress(OSError):
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                cpu = line.split(":", 1)[1].strip()
                break
    load = " ".join(f"{x:.2f}" for x in os.getloadavg())
    return (
        f"{os.cpu_count()} CPUs ({cpu}), load average {load}; python "
        f"{platform.python_version()}, drake {version('drake')}, numpy {np.__version__}"
    )


# ------------------------------------------------------------------------------------------
# 1-2: bare plant and full diagram
# ------------------------------------------------------------------------------------------


def _scenario(path: Path, seconds: float):
    return dataclasses.replace(load_scenario(path), duration=seconds)


def _joint_gains(world, q):
    ctx = world.plant.CreateDefaultContext()
    world.plant.SetPositions(ctx, world.arm, q)
    m = np.diag(world.plant.CalcMassMatrix(ctx))
    return 400.0 * m, 40.0 * m


def _pressing_pose(world, q_home, depth):
    """Joint positions with the tool tip ``depth`` below the table top, same orientation
    (a few Gauss-Newton steps on the tip position from the home pose)."""
    plant = world.plant
    ctx = plant.CreateDefaultContext()
    plant.SetPositions(ctx, world.arm, q_home)
    target = world.tool_frame.CalcPoseInWorld(ctx).translation().copy()
    target[2] = world.table_height - depth
    q = q_home.copy()
    from pydrake.multibody.tree import JacobianWrtVariable

    for _ in range(20):
        plant.SetPositions(ctx, world.arm, q)
        p = world.tool_frame.CalcPoseInWorld(ctx).translation()
        J = plant.CalcJacobianSpatialVelocity(
            ctx,
            JacobianWrtVariable.kQDot,
            world.tool_frame,
            np.zeros(3),
            plant.world_frame(),
            plant.world_frame(),
        )
        err = np.concatenate([np.zeros(3), target - p])
        q = q + np.linalg.lstsq(J, err, rcond=None)[0]
    return q


def bare_simulator(contact: bool, q_home):
    """The arm under the C++ JointStiffnessController, free space or pressing the sponge."""
    builder = DiagramBuilder()
    height = load_scenario(WIPING).table.height if contact else None
    world = add_arm_world(builder, time_step=DT, table_height=height)
    kp, kd = _joint_gains(world, q_home)
    ctrl = builder.AddSystem(JointStiffnessController(world.plant, kp, kd))
    builder.Connect(world.state_output_port(), ctrl.get_input_port_estimated_state())
    builder.Connect(ctrl.get_output_port_actuation(), world.actuation_input_port())
    if contact:
        q_press = _pressing_pose(world, q_home, PRESS_DEPTH)
        samples = np.vstack(
            [
                np.concatenate([q_home, np.zeros(7)]),
                np.concatenate([q_press, np.zeros(7)]),
                np.concatenate([q_press, np.zeros(7)]),
            ]
        ).T
        source = builder.AddSystem(
            TrajectorySource(PiecewisePolynomial.FirstOrderHold([0.0, 2.0, 1e6], samples))
        )
    else:
        source = builder.AddSystem(ConstantVectorSource(np.concatenate([q_home, np.zeros(7)])))
    builder.Connect(source.get_output_port(), ctrl.get_input_port_desired_state())
    diagram = builder.Build()
    sim = Simulator(diagram)
    pc = world.plant.GetMyMutableContextFromRoot(sim.get_mutable_context())
    world.plant.SetPositions(pc, world.arm, q_home)
    sim.Initialize()
    return sim, world


def _advance(simulator, seconds: float) -> tuple[float, float]:
    """(wall s, CPU s of this thread) of ``simulator.AdvanceTo(seconds)``."""
    t0, c0 = time.perf_counter(), time.thread_time()
    simulator.AdvanceTo(seconds)
    return time.perf_counter() - t0, time.thread_time() - c0


def time_bare(contact: bool, seconds: float, q_home) -> tuple[float, float, float]:
    """(wall s, CPU s, final tool-tip height minus table height in m, or nan in free space)."""
    sim, world = bare_simulator(contact, q_home)
    wall, cpu = _advance(sim, seconds)
    pc = world.plant.GetMyContextFromRoot(sim.get_context())
    z = world.tool_frame.CalcPoseInWorld(pc).translation()[2]
    return wall, cpu, (z - world.table_height) if contact else math.nan


def time_full(path: Path, seconds: float) -> tuple[float, float]:
    """(wall s, CPU s) of the full diagram over the first ``seconds`` of a scenario."""
    sim = build_simulation(_scenario(path, seconds))
    return _advance(sim.make_simulator(), seconds)


# ------------------------------------------------------------------------------------------
# 4: per-LeafSystem tick, measured inside the running diagram
# ------------------------------------------------------------------------------------------


class _CallbackTimer:
    """While active, every callback a Python LeafSystem registers (discrete updates, output
    calcs) is wrapped so that its wall time is added to ``per_tick[system][tick]``."""

    _DECLARES = (
        "DeclarePeriodicDiscreteUpdateEvent",
        "DeclarePeriodicUnrestrictedUpdateEvent",
        "DeclareInitializationDiscreteUpdateEvent",
        "DeclareVectorOutputPort",
        "DeclareAbstractOutputPort",
    )

    def __init__(self, dt: float):
        self.dt = dt
        self.per_tick: dict[str, dict[int, int]] = {}
        self.enabled = False
        self._saved = {}
        # What one reading of the clock adds to a timed interval (subtracted from each one).
        clock = time.thread_time_ns
        gaps = [-(clock() - clock()) for _ in range(2000)]
        self.overhead_ns = int(np.median(gaps))

    def _wrap(self, system, fn):
        timer = self
        clock = time.thread_time_ns
        name_cache = []

        def timed(context, *args):
            if not timer.enabled:
                return fn(context, *args)
            t0 = clock()
            result = fn(context, *args)
            elapsed = max(0, clock() - t0 - timer.overhead_ns)
            if not name_cache:
                name_cache.append(system.get_name())
            ticks = timer.per_tick.setdefault(name_cache[0], {})
            k = round(context.get_time() / timer.dt)
            ticks[k] = ticks.get(k, 0) + elapsed
            return result

        return timed

    def __enter__(self):
        for declare in self._DECLARES:
            original = getattr(LeafSystem, declare)
            self._saved[declare] = original
            skip = {1} if declare == "DeclareAbstractOutputPort" else set()

            def patched(system, *args, _original=original, _skip=skip, **kwargs):
                args = [
                    self._wrap(system, a)
                    if callable(a) and i not in _skip and not isinstance(a, type)
                    else a
                    for i, a in enumerate(args)
                ]
                for key in ("calc", "update"):
                    if key in kwargs:
                        kwargs[key] = self._wrap(system, kwargs[key])
                return _original(system, *args, **kwargs)

            setattr(LeafSystem, declare, patched)
        return self

    def __exit__(self, *exc):
        for declare, original in self._saved.items():
            setattr(LeafSystem, declare, original)


def tick_breakdown(path: Path, seconds: float, warmup: float = 0.5):
    """{system: array of µs per tick} and the per-tick total, for the first ``seconds``."""
    timer = _CallbackTimer(DT)
    with timer:
        sim = build_simulation(_scenario(path, seconds))
    simulator = sim.make_simulator()
    simulator.AdvanceTo(warmup)
    timer.enabled = True
    simulator.AdvanceTo(seconds)
    timer.enabled = False
    first = round(warmup / DT) + 1
    last = round(seconds / DT)
    per_system = {}
    total = np.zeros(last - first + 1)
    for name, ticks in timer.per_tick.items():
        a = np.zeros(last - first + 1)
        for k, ns in ticks.items():
            if first <= k <= last:
                a[k - first] = ns / 1e3
        per_system[name] = a
        total += a
    return per_system, total


# ------------------------------------------------------------------------------------------
# 5: tick growth with N and m
# ------------------------------------------------------------------------------------------


def scaling(basis, axes, steps: int, rounds: int):
    """{(N, m): median µs per tick} of the learning systems, measured interleaved."""
    cases = {}
    for m in axes:
        for n in basis:
            diagram, init, _ = learning_tick.build(n, m)
            cases[(n, m)] = learning_tick._Bench(diagram, init, warmup=300)
    per_round = max(1, steps // rounds)
    for _ in range(rounds):
        for bench in cases.values():
            bench.round(per_round, chunk=per_round)
    return {key: bench.stats()[0] for key, bench in cases.items()}


# ------------------------------------------------------------------------------------------
# 6: the peer, pydmps
# ------------------------------------------------------------------------------------------


def figure8(t):
    """Demonstrated figure 8 in the x-y plane (m, axes), at times t (s): (len(t), m) for m ≤ 3."""
    a, b = FIGURE8["size"]
    w = FIGURE8["frequency"]
    cx, cy = FIGURE8["center"]
    x = cx + a * np.sin(w * t)
    y = cy + b * np.sin(2 * w * t)
    z = 0.202 + 0.02 * np.sin(w * t + 0.5)
    return np.stack([x, y, z], axis=1)


def _figure8_derivatives(t):
    a, b = FIGURE8["size"]
    w = FIGURE8["frequency"]
    v = np.stack(
        [a * w * np.cos(w * t), 2 * b * w * np.cos(2 * w * t), 0.02 * w * np.cos(w * t + 0.5)],
        axis=1,
    )
    acc = np.stack(
        [
            -a * w * w * np.sin(w * t),
            -4 * b * w * w * np.sin(2 * w * t),
            -0.02 * w * w * np.sin(w * t + 0.5),
        ],
        axis=1,
    )
    return v, acc


def project_dmp_stepper(n_basis: int, m: int, steps: int, kappa: float = 0.0):
    """A function that runs one ``PeriodicDmp`` update through Drake with fixed inputs and returns
    its duration in ns (the phase advances; the measured inputs follow the figure 8, set before
    the timed call, as the diagram does before a tick). κ = 0: learning (RLS weight update);
    κ = 1: reproducing (eq 16 still runs, the weights are not updated), like pydmps' step."""
    w = FIGURE8["frequency"]
    system = PeriodicDmp(m, DmpParams(num_basis=n_basis), DT)
    ctx = system.CreateDefaultContext()
    t = np.arange(steps) * DT
    p = figure8(t)[:, :m]
    v, a = (d[:, :m] for d in _figure8_derivatives(t))
    system.GetInputPort("common_frequency").FixValue(ctx, [w])
    system.GetInputPort("anchor").FixValue(ctx, p.mean(axis=0))
    system.GetInputPort("automation_level").FixValue(ctx, [kappa])
    ports = [
        system.GetInputPort(n)
        for n in ("measured_position", "measured_velocity", "measured_acceleration")
    ]
    clock = time.perf_counter_ns
    counter = [0]

    def step() -> int:
        k = counter[0] % steps
        counter[0] += 1
        for port, value in zip(ports, (p[k], v[k], a[k]), strict=False):
            port.FixValue(ctx, value)
        t0 = clock()
        update = system.EvalUniquePeriodicDiscreteUpdate(ctx)
        elapsed = clock() - t0
        ctx.SetDiscreteState(update)
        return elapsed

    return step


class _CoreDmp:
    """This project's DMP without Drake: the kernel the ``PeriodicDmp`` system calls per tick
    (``pa_drake.learning.dmp.dmp_step``) on plain arrays; one :meth:`step` is one sample."""

    def __init__(self, n_basis: int, m: int, anchor):
        self.system = PeriodicDmp(m, DmpParams(num_basis=n_basis), DT)
        self.context = self.system.CreateDefaultContext()
        self.groups = [
            self.context.get_discrete_state(self.system.state_group(name)).value().copy()
            for name in (
                "desired_position",
                "desired_velocity",
                "desired_acceleration",
                "phase",
                "weights",
                "internal",
            )
        ]
        self.anchor = np.asarray(anchor, dtype=float)
        self.none = np.zeros(m)
        self.constants = self.system.kernel_constants

    def restart(self, position, velocity, omega):
        """Φ = 0, p_d = ``position``, z = ``velocity`` / Ω; Ψ and the forcing term at Φ = 0."""
        pos, _, _, phase, weights, internal = self.groups
        m, n = len(pos), self.system.num_basis
        pos[:], phase[0] = position, 0.0
        internal[:m] = np.asarray(velocity) / omega
        psi = dmp_core.basis_functions(0.0, self.system.centres, self.system.width)
        internal[2 * m + n :] = psi
        internal[m : 2 * m] = dmp_core.forcing_term(weights.reshape(m, n), psi)

    def step(self, omega, p=None, v=None, a=None, gate=1.0):
        sample = (p, v, a) if gate > 0.0 else (self.none,) * 3
        dmp_core.dmp_step(
            omega,
            self.anchor,
            gate,
            *sample,
            *self.groups,
            self.system.centres,
            self.system.width,
            self.constants,
        )
        return self.groups[0]


def peer(n_basis: int, m: int, periods: int, steps: int):
    """Per-step µs and accuracy (RMS mm) of this project's DMP and of pydmps' rhythmic DMP."""
    try:
        from pydmps.dmp_rhythmic import DMPs_rhythmic
    except ImportError as err:
        return None, f"pydmps is not installed ({err}); pip install -e .[bench]"
    w = FIGURE8["frequency"]
    period = 2 * math.pi / w
    n_demo = round(periods * period / DT)
    t = np.arange(n_demo) * DT
    p = figure8(t)[:, :m]
    v, a = (d[:, :m] for d in _figure8_derivatives(t))
    anchor = p.mean(axis=0)
    n_period = round(period / DT)
    t_check = np.arange(n_period) * DT
    truth = figure8(t_check)[:, :m]

    # This project: online RLS over every sample, then one period without learning.
    core = _CoreDmp(n_basis, m, anchor)
    core.restart(p[0], np.zeros(m), w)
    learn_times = np.empty(n_demo)
    clock = time.perf_counter_ns
    for k in range(n_demo):
        t0 = clock()
        core.step(w, p[k], v[k], a[k], gate=1.0)
        learn_times[k] = clock() - t0
    # Reproduce from the demonstration's start: phase 0, p_d = p(0), z = ṗ(0)/Ω.
    core.restart(p[0], v[0], w)
    out = np.empty((n_period, m))
    repro_times = np.empty(n_period)
    for k in range(n_period):
        out[k] = core.groups[0]
        t0 = clock()
        core.step(w, gate=0.0)
        repro_times[k] = clock() - t0
    ours_rms = float(np.sqrt(np.mean(np.sum((out - truth) ** 2, axis=1))))

    # pydmps: batch fit on one period of the same samples (every period is the same curve).
    peer_dmp = DMPs_rhythmic(n_dmps=m, n_bfs=n_basis, dt=DT)
    # Its canonical system runs one period in 2π time units: tau = ω maps it onto ours.
    t0 = clock()
    peer_dmp.imitate_path(y_des=p[:n_period].T.copy())
    fit_ns = clock() - t0
    peer_dmp.reset_state()
    peer_dmp.y = p[0].copy()
    peer_dmp.dy = v[0].copy()  # its dy is the velocity in real time
    out_peer = np.empty((n_period, m))
    for k in range(n_period):
        out_peer[k] = peer_dmp.y
        peer_dmp.step(tau=w)
    peer_rms = float(np.sqrt(np.mean(np.sum((out_peer - truth) ** 2, axis=1))))
    # Step costs, the two DMPs alternately sample by sample (same machine conditions for both);
    # pydmps keeps running its learned figure 8.
    # The reproducing update (κ = 1) is timed in the same alternation: like for like with
    # pydmps' step, which does not learn either.
    system_step = project_dmp_stepper(n_basis, m, steps)
    repro_step = project_dmp_stepper(n_basis, m, steps, kappa=1.0)
    for _ in range(200):
        system_step()
        repro_step()
        peer_dmp.step(tau=w)
    system_times = np.empty(steps)
    repro_system_times = np.empty(steps)
    peer_times = np.empty(steps)
    for k in range(steps):
        system_times[k] = system_step()
        t0 = clock()
        peer_dmp.step(tau=w)
        peer_times[k] = clock() - t0
        repro_system_times[k] = repro_step()
    system_us = float(np.median(system_times) / 1e3)
    return dict(
        system_us=system_us,
        system_repro_us=float(np.median(repro_system_times) / 1e3),
        peer_fit_us_per_sample=fit_ns / 1e3 / n_period,
        core_learn_us=float(np.median(learn_times) / 1e3),
        core_repro_us=float(np.median(repro_times) / 1e3),
        peer_us=float(np.median(peer_times) / 1e3),
        ours_rms_mm=ours_rms * 1e3,
        peer_rms_mm=peer_rms * 1e3,
        samples=n_demo,
        version=version("pydmps"),
    ), None


# ------------------------------------------------------------------------------------------
# Table
# ------------------------------------------------------------------------------------------


def _stats(xs):
    return statistics.median(xs), min(xs), max(xs)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--quick", action="store_true", help="reduced version, under a minute")
    ap.add_argument("--json", type=Path, help="write the headline figures to this file")
    ap.add_argument("--repeats", type=int, default=None, help="repetitions of the four runs")
    ap.add_argument("--seconds", type=float, default=None, help="simulated seconds per run")
    args = ap.parse_args(argv)
    quick = args.quick
    seconds = args.seconds or (2.0 if quick else 20.0)
    repeats = args.repeats or (1 if quick else 3)
    tick_seconds = min(seconds, 2.0 if quick else 10.0)
    basis = [30, 240] if quick else [15, 30, 60, 120, 240]
    axes = [2] if quick else [1, 2, 3]
    scale_steps, scale_rounds = (600, 2) if quick else (4000, 8)
    periods = 3 if quick else 10
    dmp_steps = 1000 if quick else 5000
    out = sys.stdout

    out.write(f"machine: {machine()}\n")
    out.write(
        f"{'quick run: indicative only; ' if quick else ''}time step {DT * 1e3:g} ms, "
        f"{seconds:g} s simulated per run, {repeats} repetition(s)\n\n"
    )

    q_home = np.radians(load_scenario(FREE_SPACE).task.home_joint_positions_deg)
    free, contact, press, cpu = [], [], [], {"free": [], "contact": []}
    for _ in range(repeats):
        bf, bf_cpu, _ = time_bare(False, seconds, q_home)
        ff, ff_cpu = time_full(FREE_SPACE, seconds)
        bc, bc_cpu, gap = time_bare(True, seconds, q_home)
        fc, fc_cpu = time_full(WIPING, seconds)
        free.append((bf, ff))
        contact.append((bc, fc))
        cpu["free"].append(ff_cpu / bf_cpu)
        cpu["contact"].append(fc_cpu / bc_cpu)
        press.append(gap)
    out.write("## Full diagram vs bare plant (wall s; ratio pair by pair)\n\n")
    out.write(
        "| case | bare plant (C++ control) | full diagram | ratio median | min | max |"
        " real time, full | CPU-time ratio median |\n"
        "|---|---:|---:|---:|---:|---:|---:|---:|\n"
    )
    ratios = {}
    for label, key, pairs, cpus in (
        ("free space", "free_space_ratio", free, cpu["free"]),
        ("contact (sponge on table)", "contact_ratio", contact, cpu["contact"]),
    ):
        rs = [f / b for b, f in pairs]
        med, lo, hi = _stats(rs)
        ratios[key] = med
        bare_med = statistics.median(b for b, _ in pairs)
        full_med = statistics.median(f for _, f in pairs)
        out.write(
            f"| {label} | {bare_med:.2f} | {full_med:.2f} | {med:.2f} | {lo:.2f} | "
            f"{hi:.2f} | {seconds / full_med:.1f}× | {statistics.median(cpus):.2f} |\n"
        )
    out.write(
        f"\nbare contact run: tool tip {-1e3 * statistics.median(press):.1f} mm below the "
        "table top at the end (sponge pressed)\n\n"
    )

    out.write(
        f"## Controller tick per LeafSystem (µs, callbacks timed inside the running "
        f"diagram, {tick_seconds:g} s after 0.5 s warm-up)\n\n"
    )
    breakdown = {}
    for label, path in (("free space", FREE_SPACE), ("contact", WIPING)):
        breakdown[label] = tick_breakdown(path, tick_seconds)
    names = sorted(
        {n for per, _ in breakdown.values() for n in per},
        key=lambda n: -np.median(breakdown["free space"][0].get(n, np.zeros(1))),
    )
    out.write(
        "| system | free median | free p99 | free share of 1 ms | contact median | "
        "contact p99 | contact share |\n|---|---:|---:|---:|---:|---:|---:|\n"
    )
    tick_med, tick_p99 = [], []
    for name in [*names, "all Python systems"]:
        cells = []
        for label in ("free space", "contact"):
            per, total = breakdown[label]
            a = total if name == "all Python systems" else per.get(name)
            if a is None:
                cells.append("- | - | -")
                continue
            med, p99 = float(np.median(a)), float(np.percentile(a, 99))
            if name == "all Python systems":
                tick_med.append(med)
                tick_p99.append(p99)
            cells.append(f"{med:.1f} | {p99:.1f} | {med / (DT * 1e6) * 100:.1f} %")
        out.write(f"| {name} | {' | '.join(cells)} |\n")
    per_step_full = statistics.median(f for _, f in free) / (seconds / DT) * 1e6
    per_step_bare = statistics.median(b for b, _ in free) / (seconds / DT) * 1e6
    out.write(
        f"\nwhole step, free space: full diagram {per_step_full:.0f} µs, bare plant "
        f"{per_step_bare:.0f} µs (Simulator, plant, C++ systems, loggers and the Python "
        "systems' dispatch included)\n\n"
    )

    out.write(
        "## Tick growth with N and m (three learning systems in a Simulator, median µs "
        "per tick, benchmarks/learning_tick.py)\n\n"
    )
    sc = scaling(basis, axes, scale_steps, scale_rounds)
    out.write("| m | " + " | ".join(f"N={n}" for n in basis) + " | N=240 / N=30 |\n")
    out.write("|---:|" + "---:|" * (len(basis) + 1) + "\n")
    n_ratio = []
    for m in axes:
        r = sc[(240, m)] / sc[(30, m)]
        n_ratio.append(r)
        out.write(f"| {m} | " + " | ".join(f"{sc[(n, m)]:.1f}" for n in basis) + f" | {r:.2f} |\n")

    out.write("\n## Peer: pydmps' rhythmic DMP vs this project's DMP (m = 2, N = 60)\n\n")
    result, why = peer(60, 2, periods, dmp_steps)
    dmp_ratio = None
    if result is None:
        out.write(f"skipped: {why}\n")
    else:
        dmp_ratio = result["system_us"] / result["peer_us"]
        repro_ratio = result["system_repro_us"] / result["peer_us"]
        out.write(
            "| DMP | µs per step (median) | RMS error over one period after "
            f"{result['samples']} samples ({periods} periods) |\n|---|---:|---:|\n"
        )
        out.write(
            f"| pydmps {result['version']} DMPs_rhythmic.step (batch fit, imitate_path) | "
            f"{result['peer_us']:.1f} | {result['peer_rms_mm']:.2f} mm |\n"
        )
        out.write(
            f"| PeriodicDmp update through Drake (online RLS, learning) | "
            f"{result['system_us']:.1f} | {result['ours_rms_mm']:.2f} mm |\n"
        )
        out.write(
            f"| PeriodicDmp update through Drake, reproducing (κ = 1: no weight update, "
            f"like pydmps' step) | {result['system_repro_us']:.1f} | (same) |\n"
        )
        out.write(
            f"| pa_drake.learning.dmp core, learning step / reproduction step | "
            f"{result['core_learn_us']:.1f} / {result['core_repro_us']:.1f} | (same) |\n"
        )
        out.write(
            f"\nPeriodicDmp update / pydmps step = {dmp_ratio:.2f} learning, "
            f"{repro_ratio:.2f} reproducing. pydmps learns in batch from the whole "
            f"demonstration (imitate_path on one period: "
            f"{result['peer_fit_us_per_sample']:.1f} µs per sample, not in its step); this "
            "project's DMP learns online, one sample at a time (its error includes the "
            "RLS's forgetting and causal lag).\n"
        )

    figures = dict(
        free_space_ratio=ratios["free_space_ratio"],
        contact_ratio=ratios["contact_ratio"],
        tick_median_us=max(tick_med),
        tick_p99_us=max(tick_p99),
        n_scaling_ratio=max(n_ratio),
        dmp_vs_pydmps_ratio=dmp_ratio,
        dmp_reproduction_vs_pydmps_ratio=None if result is None else repro_ratio,
    )
    out.write(
        "\n"
        + ", ".join(f"{k} = {'n/a' if v is None else f'{v:.2f}'}" for k, v in figures.items())
        + "\n"
    )
    out.write(f"load average at the end: {' '.join(f'{x:.2f}' for x in os.getloadavg())}\n")
    if args.json:
        args.json.write_text(json.dumps(figures, indent=2) + "\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
