"""Safety property over random valid scenarios (pa_drake.property_cases).

Each case either is refused before simulating or runs to the end inside the safety limits.
Prints one JSON line per case (``--log``) and the counts; exits 1 on a counter-example.

    nice .venv/bin/python benchmarks/property_runs.py --cases 200 --seed 1 --duration 1 \\
        --log results/property_runs.jsonl

Breaches that build up (a joint reaching its speed limit as the learning converges) show only in
longer cases: ``--seed 2 --duration 4`` found two within its first 5 cases (docs/robustness.md).
"""

import argparse
import collections
import json
import sys
import time
from pathlib import Path

from hypothesis import HealthCheck, given, settings
from hypothesis import seed as hypothesis_seed

from pa_drake.property_cases import run_case, scenarios


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--cases", type=int, default=200)
    parser.add_argument("--seed", type=int, default=1)
    parser.add_argument("--duration", type=float, default=1.0, help="simulated s per case")
    parser.add_argument("--log", default=None, help="JSON lines, one per case")
    args = parser.parse_args(argv)
    counts = collections.Counter()
    log = None
    if args.log:
        Path(args.log).parent.mkdir(parents=True, exist_ok=True)
        log = open(Path(args.log), "w")
    wall0 = time.perf_counter()

    @hypothesis_seed(args.seed)
    @settings(
        max_examples=args.cases,
        deadline=None,
        database=None,
        phases=["generate"],
        suppress_health_check=list(HealthCheck),
    )
    @given(scenarios(duration=args.duration))
    def case(text):
        result = run_case(text)
        counts[result["outcome"]] += 1
        line = dict(n=sum(counts.values()), text=text, **result)
        if log:
            log.write(json.dumps(line) + "\n")
            log.flush()
        if result["outcome"] not in ("refused", "complete"):
            print(f"counter-example: {result['reason']}\n{text}", flush=True)

    try:
        case()
    finally:
        if log:
            log.close()
    total = sum(counts.values())
    print(
        f"{total} cases in {time.perf_counter() - wall0:.0f} s: "
        f"{counts['complete']} complete inside the limits, {counts['refused']} refused before "
        f"simulating, {counts['breach']} breached a limit, {counts['failed']} failed"
    )
    return 0 if counts["breach"] == counts["failed"] == 0 else 1


if __name__ == "__main__":
    sys.exit(main())
