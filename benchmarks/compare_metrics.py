"""Compare two runs' metrics.json: the largest relative difference over their numeric results.

Every number in the two files is paired by its path (``segments[1].time_to_automation``); the
run block (file names, times, command), the timing fields (``wall_time``,
``real_time_factor``) and a sweep run's ``task_time`` and ``peak_rss`` are left out, since they
describe the run, not its results. The relative
difference of a pair is |a − b| / max(|a|, |b|) (0 when both are 0); a number, ``null`` or key
present in one file only is reported as a mismatch.

Prints the largest relative difference and where it occurs, and exits 1 when it exceeds
``--tolerance`` (default 1e-9) or anything is mismatched.

Usage: ``.venv/bin/python benchmarks/compare_metrics.py BEFORE/metrics.json AFTER/metrics.json``
"""

import argparse
import json
import math
import sys

SKIPPED = {"run", "wall_time", "real_time_factor", "task_time", "peak_rss"}


def leaves(value, path=""):
    """(path, value) of every scalar in a JSON value, skipping the keys in ``SKIPPED``."""
    if isinstance(value, dict):
        for key, item in value.items():
            if key not in SKIPPED:
                yield from leaves(item, f"{path}.{key}" if path else key)
    elif isinstance(value, list):
        for i, item in enumerate(value):
            yield from leaves(item, f"{path}[{i}]")
    else:
        yield path, value


def relative_difference(a, b) -> float:
    if a == b:
        return 0.0
    if isinstance(a, bool) or isinstance(b, bool):
        return math.inf
    if not (isinstance(a, (int, float)) and isinstance(b, (int, float))):
        return math.inf
    if not (math.isfinite(a) and math.isfinite(b)):
        return math.inf
    return abs(a - b) / max(abs(a), abs(b))


def compare(before: dict, after: dict) -> tuple[float, str, int, list[str]]:
    """(largest relative difference, its path, numbers compared, mismatched paths)."""
    a, b = dict(leaves(before)), dict(leaves(after))
    mismatched = sorted(set(a) ^ set(b))
    worst, where = 0.0, ""
    for path in sorted(set(a) & set(b)):
        d = relative_difference(a[path], b[path])
        if d == math.inf:
            mismatched.append(path)
        elif d > worst:
            worst, where = d, path
    return worst, where, len(set(a) & set(b)), mismatched


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("before")
    parser.add_argument("after")
    parser.add_argument("--tolerance", type=float, default=1e-9)
    args = parser.parse_args()
    with open(args.before, encoding="utf-8") as f:
        before = json.load(f)
    with open(args.after, encoding="utf-8") as f:
        after = json.load(f)
    worst, where, count, mismatched = compare(before, after)
    print(
        f"{count} numbers compared; largest relative difference {worst:.3e}"
        + (f" at {where}" if where else "")
    )
    for path in mismatched:
        print(f"  mismatch: {path}")
    return 0 if worst <= args.tolerance and not mismatched else 1


if __name__ == "__main__":
    sys.exit(main())
