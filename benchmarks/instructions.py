"""Instructions per simulated step (callgrind), the load-independent figure of benchmarks/run.py.

Four cases on the same model and 1 ms step: the bare plant under Drake's C++
``JointStiffnessController`` in free space and pressing the sponge on the table
(``benchmarks/run.py``'s ``bare_simulator``), and the full diagram of ``sims/free_space.yaml``
(the person demonstrating) and of ``sims/wiping.yaml`` (the person wiping on the table). Each case
runs in its own process under ``valgrind --tool=callgrind`` with instrumentation off; after the
warm-up (``--warmup`` s simulated: the bare contact case has pressed the sponge, the wiping
diagram is on the table) the process switches instrumentation on (``callgrind_control -i on``)
and the instructions executed inside ``Simulator::AdvanceTo`` over ``--steps`` steps are
counted: plant, C++ systems, Python callbacks, the framework's dispatch, loggers.

Prints instructions per step per case and the ratios full / bare, free space and contact.
A case takes one to three minutes (valgrind's start-up dominates; the first run on a machine also
compiles the numba kernels for valgrind's CPU, which takes longer once).

Usage: ``.venv/bin/python benchmarks/instructions.py [--steps 300] [--json FILE]``
"""

from __future__ import annotations

import argparse
import json
import os
import re
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent
CASES = {
    "bare_free": ("bare", False, 1.0),
    "bare_contact": ("bare", True, 3.0),
    "full_free": ("full", ROOT / "sims" / "free_space.yaml", 1.0),
    "full_contact": ("full", ROOT / "sims" / "wiping.yaml", 8.0),
}


def child(case: str, steps: int) -> None:
    """Build the case, warm up, switch callgrind's instrumentation on, run ``steps`` steps."""
    sys.path.insert(0, str(HERE))
    import numpy as np
    import run as bench

    kind, arg, warmup = CASES[case]
    if kind == "bare":
        q_home = np.radians(bench.load_scenario(bench.FREE_SPACE).task.home_joint_positions_deg)
        simulator, _ = bench.bare_simulator(arg, q_home)
    else:
        simulator = bench.build_simulation(bench._scenario(arg, warmup + 1.0)).make_simulator()
    simulator.AdvanceTo(warmup)
    subprocess.run(["callgrind_control", "-i", "on", str(os.getpid())], capture_output=True)
    time.sleep(1.0)  # callgrind polls its command file
    simulator.AdvanceTo(warmup + steps * bench.DT)


def measure(case: str, steps: int) -> int:
    """Instructions inside Simulator::AdvanceTo over ``steps`` steps of ``case``."""
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp) / "callgrind.out"
        cmd = [
            "valgrind",
            "--tool=callgrind",
            "--instr-atstart=no",
            "--collect-atstart=no",
            "--toggle-collect=*Simulator<double>::AdvanceTo*",
            f"--callgrind-out-file={out}",
            sys.executable,
            str(Path(__file__).resolve()),
            "--child",
            case,
            "--steps",
            str(steps),
        ]
        subprocess.run(cmd, check=True, capture_output=True, cwd=ROOT)
        match = re.search(r"^summary:\s*(\d+)", out.read_text(), re.MULTILINE)
        if match is None:
            raise RuntimeError(f"no summary line in callgrind's output for {case}")
        return int(match.group(1))


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--steps", type=int, default=300, help="counted steps per case")
    ap.add_argument("--json", type=Path, help="write the figures to this file")
    ap.add_argument("--child", choices=sorted(CASES), help=argparse.SUPPRESS)
    args = ap.parse_args(argv)
    if args.child:
        child(args.child, args.steps)
        return 0
    if shutil.which("valgrind") is None or shutil.which("callgrind_control") is None:
        print("valgrind (callgrind) is not installed", file=sys.stderr)
        return 2
    per_step = {}
    for case in CASES:
        t0 = time.perf_counter()
        per_step[case] = measure(case, args.steps) / args.steps
        print(
            f"{case}: {per_step[case] / 1e6:.3f} M instructions per step "
            f"({time.perf_counter() - t0:.0f} s)",
            flush=True,
        )
    ratios = {
        "free_space_instruction_ratio": per_step["full_free"] / per_step["bare_free"],
        "contact_instruction_ratio": per_step["full_contact"] / per_step["bare_contact"],
    }
    print("\n| case | bare plant (C++ control) | full diagram | ratio |\n|---|---:|---:|---:|")
    for label, bare, full, key in (
        ("free space", "bare_free", "full_free", "free_space_instruction_ratio"),
        ("contact", "bare_contact", "full_contact", "contact_instruction_ratio"),
    ):
        print(
            f"| {label} | {per_step[bare] / 1e6:.3f} M | {per_step[full] / 1e6:.3f} M "
            f"| {ratios[key]:.2f} |"
        )
    if args.json:
        args.json.write_text(json.dumps({"per_step": per_step, **ratios}, indent=2) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
