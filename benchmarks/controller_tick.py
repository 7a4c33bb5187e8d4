"""Cost of the tank impedance controller: one tick, and 20 s of the arm holding still.

Prints

* the cost of one controller tick (median and p99, µs): the controller's periodic discrete
  update evaluated through Drake (``CalcForcedDiscreteVariableUpdate``) with a new arm state
  before every call, as the simulator does at each step; the time to write the new state into
  the input port is measured separately and subtracted;
* the wall time of 20 s simulated of the arm holding still at HOME_Q under this controller
  (κ = 1: 2500 N/m on all axes) versus the same world under Drake's C++
  ``JointStiffnessController`` (gravity compensation plus joint PD), in the same run, and the
  ratio; for reference also under Drake's C++ ``InverseDynamicsController`` (joint PD through
  the full inverse dynamics, M(q) v̇ + C v − τ_g: a model-based controller like this one, which
  also evaluates M). The target ratio is read against the lighter ``JointStiffnessController``.

* the Drake queries per tick (calls into the plant, the tool frame and the input ports),
  counted over the same ticks;
* the compile cost of the kernels (:mod:`pa_drake.jit`): a fresh process with an empty
  ``NUMBA_CACHE_DIR`` builds the controller (with the F_h estimate) and the force law and runs
  their first ticks, then a second process does the same with the cache filled; the
  difference is the compile time (target ≤ 10 s on an idle machine).

Targets: tick ≤ 80 µs median; ratio ≤ 3.0. Other processes sharing the CPU make the figures
noisy (a burst that falls on one run of a pair moves that pair's ratio by 10-20 %); each
measurement is repeated, and the ratio is given as the median of the per-repeat ratios, as the
ratio of the median wall times and as the ratio of the fastest runs of each side (load only
ever adds time).

Usage: ``.venv/bin/python benchmarks/controller_tick.py [--seconds 20] [--ticks 5000]
[--repeats 5] [--no-compile]``
"""

import argparse
import collections
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
from pydrake.multibody.plant import MultibodyPlant
from pydrake.systems.analysis import Simulator
from pydrake.systems.controllers import InverseDynamicsController, JointStiffnessController
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import ConstantVectorSource

from pa_drake.control import TankImpedanceController
from pa_drake.params import ImpedanceParams
from pa_drake.robot import HOME_Q, add_arm_world, home_tool_pose, set_home_pose

K_MAX = 2500.0
ROOT = Path(__file__).resolve().parents[1]


class _Counting:
    """Stands for a Drake object and counts the calls made through it."""

    def __init__(self, target, counts, prefix):
        self._target, self._counts, self._prefix = target, counts, prefix

    def __getattr__(self, name):
        attribute = getattr(self._target, name)
        if not callable(attribute):
            return attribute

        def call(*args, **kwargs):
            self._counts[f"{self._prefix}.{name}"] += 1
            args = [a._target if isinstance(a, _Counting) else a for a in args]
            return attribute(*args, **kwargs)

        return call


def queries_per_tick(n_ticks: int = 2000, estimate: bool = True) -> dict[str, float]:
    """Calls into the plant, the tool frame and the input ports per controller tick (the
    dynamics refresh included, averaged), with the F_h estimate on as in the diagram."""
    world = add_arm_world(DiagramBuilder())
    controller = TankImpedanceController(world, estimate_external_force=estimate)
    context = controller.CreateDefaultContext()
    for name, value in [
        ("desired_position", home_tool_pose(world).translation()),
        ("desired_velocity", np.zeros(3)),
        ("desired_acceleration", np.zeros(3)),
        ("variable_stiffness", np.full(3, K_MAX)),
    ]:
        controller.GetInputPort(name).FixValue(context, value)
    state_port = controller.GetInputPort("robot_state")
    counts = collections.Counter()
    controller._plant = _Counting(controller._plant, counts, "plant")
    controller._frame = _Counting(controller._frame, counts, "frame")
    for attribute in [a for a in vars(controller) if a.startswith("_in_")]:
        setattr(controller, attribute, _Counting(getattr(controller, attribute), counts, "port"))
    rng = np.random.default_rng(0)
    dt = controller.time_step
    for k in range(n_ticks + 1):
        if k == 1:
            counts.clear()  # the first tick has no estimate yet
        context.SetTime(k * dt)
        x = np.concatenate((HOME_Q + 0.01 * rng.standard_normal(7), 0.1 * rng.standard_normal(7)))
        state_port.FixValue(context, x)
        context.SetDiscreteState(controller.EvalUniquePeriodicDiscreteUpdate(context))
    return {name: count / n_ticks for name, count in sorted(counts.items())}


_FIRST_TICKS = """
import time
t0 = time.perf_counter()
import numpy as np
from pydrake.systems.framework import DiagramBuilder
from pa_drake.control import TankImpedanceController
from pa_drake.control.force import NormalForceController
from pa_drake.robot import add_arm_world, home_tool_pose
t1 = time.perf_counter()
world = add_arm_world(DiagramBuilder())
for system, inputs in [
    (TankImpedanceController(world, estimate_external_force=True), [
        ("robot_state", np.concatenate((world.plant.GetPositions(
            world.plant.CreateDefaultContext()), np.zeros(7)))),
        ("desired_position", home_tool_pose(world).translation()),
        ("desired_velocity", np.zeros(3)), ("desired_acceleration", np.ones(3)),
        ("variable_stiffness", np.full(3, 2500.0))]),
    (NormalForceController(), [("external_force", np.ones(3)), ("tool_position", np.zeros(3)),
                               ("tool_velocity", np.zeros(3))]),
]:
    context = system.CreateDefaultContext()
    for name, value in inputs:
        system.GetInputPort(name).FixValue(context, value)
    for k in range(3):
        context.SetTime(k * 1e-3)
        context.SetDiscreteState(system.EvalUniquePeriodicDiscreteUpdate(context))
print(t1 - t0, time.perf_counter() - t1, time.process_time())
"""


def compile_seconds() -> tuple[tuple[float, float, float], tuple[float, float, float]]:
    """(import s, first ticks s, process CPU s) with an empty kernel cache, then with the cache
    filled (wall times; the CPU time is what an idle machine would take)."""
    with tempfile.TemporaryDirectory() as cache:
        env = {**os.environ, "NUMBA_CACHE_DIR": cache}
        env.pop("NUMBA_DISABLE_JIT", None)
        runs = []
        for _ in range(2):
            out = subprocess.run(
                [sys.executable, "-c", _FIRST_TICKS],
                capture_output=True,
                text=True,
                env=env,
                cwd=ROOT,
                check=True,
            )
            runs.append([float(x) for x in out.stdout.split()])
    return tuple(runs[0]), tuple(runs[1])


def tick_cost(n_ticks: int, seed: int = 0) -> tuple[float, float, float, float]:
    """(median, p99, mean, input-write median) in µs of one controller tick."""
    builder = DiagramBuilder()
    world = add_arm_world(builder)
    controller = TankImpedanceController(world)
    context = controller.CreateDefaultContext()
    p_home = home_tool_pose(world).translation()
    controller.GetInputPort("desired_position").FixValue(context, p_home)
    controller.GetInputPort("desired_velocity").FixValue(context, np.zeros(3))
    controller.GetInputPort("desired_acceleration").FixValue(context, np.zeros(3))
    controller.GetInputPort("variable_stiffness").FixValue(context, np.full(3, K_MAX))
    state_port = controller.GetInputPort("robot_state")
    rng = np.random.default_rng(seed)
    states = np.concatenate(
        (
            HOME_Q + 0.01 * rng.standard_normal((n_ticks, 7)),
            0.1 * rng.standard_normal((n_ticks, 7)),
        ),
        axis=1,
    )
    clock = time.perf_counter_ns
    write, total = [], []
    dt = controller.time_step
    for k, x in enumerate(states[:200]):  # warm-up
        context.SetTime(k * dt)
        state_port.FixValue(context, x)
        context.SetDiscreteState(controller.EvalUniquePeriodicDiscreteUpdate(context))
    for k, x in enumerate(states):
        context.SetTime((k + 200) * dt)  # ticks advance: the dynamics refresh runs on schedule
        t0 = clock()
        state_port.FixValue(context, x)
        t1 = clock()
        update = controller.EvalUniquePeriodicDiscreteUpdate(context)
        t2 = clock()
        context.SetDiscreteState(update)  # as the simulator does (not timed)
        write.append(t1 - t0)
        total.append(t2 - t1)
    total = np.array(total) / 1e3
    return (
        float(np.median(total)),
        float(np.percentile(total, 99)),
        float(np.mean(total)),
        float(np.median(write) / 1e3),
    )


def _holding_diagram(use_python: bool, baseline: str = "joint_stiffness"):
    """The arm holding HOME_Q under this controller (``use_python``) or under a C++ controller
    of Drake: ``baseline`` "joint_stiffness" or "inverse_dynamics"."""
    builder = DiagramBuilder()
    world = add_arm_world(builder)
    plant: MultibodyPlant = world.plant
    if use_python:
        controller = builder.AddSystem(TankImpedanceController(world))
        builder.Connect(world.state_output_port(), controller.GetInputPort("robot_state"))
        builder.Connect(controller.GetOutputPort("joint_torque"), world.actuation_input_port())
        p_home = home_tool_pose(world).translation()
        for name, value in [
            ("desired_position", p_home),
            ("desired_velocity", np.zeros(3)),
            ("desired_acceleration", np.zeros(3)),
            ("variable_stiffness", np.full(3, K_MAX)),
        ]:
            source = builder.AddSystem(ConstantVectorSource(value))
            builder.Connect(source.get_output_port(), controller.GetInputPort(name))
    else:
        if baseline == "joint_stiffness":
            # Joint gains scaled to the joint inertia at HOME_Q (uniform gains chatter the wrist).
            context = plant.CreateDefaultContext()
            set_home_pose(world, context)
            m = np.diag(plant.CalcMassMatrix(context))
            controller = builder.AddSystem(JointStiffnessController(plant, 400.0 * m, 40.0 * m))
            torque = controller.get_output_port_actuation()
        elif baseline == "inverse_dynamics":
            # v̇_d = kp' (q_d − q) + kd' (v_d − v) through M(q): per-unit-inertia gains.
            controller = builder.AddSystem(
                InverseDynamicsController(
                    plant, np.full(7, 400.0), np.zeros(7), np.full(7, 40.0), False
                )
            )
            torque = controller.get_output_port_control()
        else:
            raise ValueError(f"baseline = {baseline!r}: 'joint_stiffness' or 'inverse_dynamics'")
        builder.Connect(world.state_output_port(), controller.get_input_port_estimated_state())
        builder.Connect(torque, world.actuation_input_port())
        desired = builder.AddSystem(ConstantVectorSource(np.concatenate((HOME_Q, np.zeros(7)))))
        builder.Connect(desired.get_output_port(), controller.get_input_port_desired_state())
    diagram = builder.Build()
    simulator = Simulator(diagram)
    set_home_pose(world, plant.GetMyMutableContextFromRoot(simulator.get_mutable_context()))
    return simulator, world


def holding_wall_time(
    use_python: bool, seconds: float, baseline: str = "joint_stiffness"
) -> tuple[float, float, float]:
    """(wall time in s, CPU time in s, max joint deviation from HOME_Q in rad) of ``seconds``
    simulated."""
    simulator, world = _holding_diagram(use_python, baseline)
    simulator.Initialize()
    t0, c0 = time.perf_counter(), time.process_time()
    simulator.AdvanceTo(seconds)
    wall, cpu = time.perf_counter() - t0, time.process_time() - c0
    plant_context = world.plant.GetMyContextFromRoot(simulator.get_context())
    deviation = float(np.max(np.abs(world.plant.GetPositions(plant_context) - HOME_Q)))
    return wall, cpu, deviation


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--seconds", type=float, default=20.0)
    parser.add_argument("--ticks", type=int, default=5000)
    parser.add_argument("--repeats", type=int, default=5)
    parser.add_argument("--no-compile", action="store_true", help="skip the compile-cost row")
    args = parser.parse_args()

    if not args.no_compile:
        (cold_import, cold_ticks, cold_cpu), (warm_import, warm_ticks, warm_cpu) = compile_seconds()
        print("kernels: first process with an empty cache, then with the cache filled, s")
        print(
            f"  import {cold_import:.2f} / {warm_import:.2f}, first ticks {cold_ticks:.2f} / "
            f"{warm_ticks:.2f}: compile {cold_import + cold_ticks - warm_import - warm_ticks:.2f}"
            f" s wall, {cold_cpu - warm_cpu:.2f} s CPU (target <= 10 s idle)"
        )
    queries = queries_per_tick()
    print("Drake queries per tick (F_h estimate on, dynamics refresh averaged in)")
    for name, per_tick in queries.items():
        print(f"  {name:48s} {per_tick:6.2f}")
    print(f"  {'total':48s} {sum(queries.values()):6.2f}")

    ticks = [tick_cost(args.ticks, seed) for seed in range(args.repeats)]
    medians = [t[0] for t in ticks]
    p99s = [t[1] for t in ticks]
    means = [t[2] for t in ticks]
    write = statistics.median(t[3] for t in ticks)

    rows = []
    cpu_ratios = []
    idc_ratios = []
    for _ in range(args.repeats):
        cpp, cpp_cpu, dev_cpp = holding_wall_time(False, args.seconds)
        idc, _, _ = holding_wall_time(False, args.seconds, "inverse_dynamics")
        py, py_cpu, dev_py = holding_wall_time(True, args.seconds)
        rows.append((cpp, py, py / cpp, dev_cpp, dev_py))
        cpu_ratios.append(py_cpu / cpp_cpu)
        idc_ratios.append((idc, py / idc))
    ratios = [r[2] for r in rows]

    print(f"controller tick ({args.ticks} ticks x {args.repeats} repeats), µs")
    print(f"  {'':32s} {'median':>8s} {'p99':>8s} {'mean':>8s}")
    print(
        f"  {'median of repeats':32s} {statistics.median(medians):8.1f} "
        f"{statistics.median(p99s):8.1f} {statistics.median(means):8.1f}"
    )
    print(f"  {'best repeat':32s} {min(medians):8.1f} {min(p99s):8.1f} {min(means):8.1f}")
    print(
        f"  (every {ImpedanceParams().dynamics_update_ticks}th tick also refreshes M, Λ and N: "
        "the p99)"
    )
    print(f"  (writing the new state into the input port, not included: {write:.1f} µs)")
    print(f"holding still for {args.seconds:g} s simulated (1 ms plant, SAP), wall s")
    print(
        f"  {'repeat':>6s} {'C++ JointStiffness':>19s} {'TankImpedance':>14s} {'ratio':>6s}"
        f" {'max |q-q_home| C++/Py, rad':>28s}"
    )
    for i, (cpp, py, ratio, dev_cpp, dev_py) in enumerate(rows):
        print(f"  {i:6d} {cpp:19.2f} {py:14.2f} {ratio:6.2f} {dev_cpp:14.1e} {dev_py:13.1e}")
    steps = args.seconds / 1e-3
    extra = statistics.median((r[1] - r[0]) / steps * 1e6 for r in rows)
    print(
        f"  per step: C++ {statistics.median(r[0] for r in rows) / steps * 1e6:.1f} µs, "
        f"the Python controller adds {extra:.1f} µs (its tick runs slower between plant "
        "steps than in isolation: caches)"
    )
    print(
        f"  median ratio {statistics.median(ratios):.2f}, ratio of the medians "
        f"{statistics.median(r[1] for r in rows) / statistics.median(r[0] for r in rows):.2f}, "
        f"of the fastest runs {min(r[1] for r in rows) / min(r[0] for r in rows):.2f} "
        f"(load only adds time), per repeat {min(ratios):.2f}-{max(ratios):.2f} "
        f"(target <= 3.0); process CPU-time ratio median {statistics.median(cpu_ratios):.2f}"
    )
    print(
        f"  for reference, Drake's C++ InverseDynamicsController: "
        f"{statistics.median(r[0] for r in idc_ratios):.2f} s, TankImpedance / it: median "
        f"{statistics.median(r[1] for r in idc_ratios):.2f} "
        f"({min(r[1] for r in idc_ratios):.2f}-{max(r[1] for r in idc_ratios):.2f})"
    )
    print("  tick target <= 80 µs median")


if __name__ == "__main__":
    main()
