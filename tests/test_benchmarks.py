"""Smoke tests of the benchmarks: ``benchmarks/run.py --quick --json`` runs and writes every
headline figure as a positive number (no timing thresholds: timings depend on the machine and
its load); ``benchmarks/results.py`` rewrites only its marked blocks."""

import json
import math
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
KEYS = (
    "free_space_ratio",
    "contact_ratio",
    "tick_median_us",
    "tick_p99_us",
    "n_scaling_ratio",
    "dmp_vs_pydmps_ratio",
    "dmp_reproduction_vs_pydmps_ratio",
)


def test_quick_benchmark_writes_its_figures(tmp_path):
    out = tmp_path / "figures.json"
    proc = subprocess.run(
        [sys.executable, str(ROOT / "benchmarks" / "run.py"), "--quick", "--json", str(out)],
        cwd=ROOT,
        capture_output=True,
        text=True,
        timeout=900,
    )
    assert proc.returncode == 0, proc.stdout + proc.stderr
    assert "| free space |" in proc.stdout
    figures = json.loads(out.read_text())
    try:
        import pydmps  # noqa: F401

        optional = ()
    except ImportError:  # the peer row is skipped without the 'bench' extra
        optional = ("dmp_vs_pydmps_ratio", "dmp_reproduction_vs_pydmps_ratio")
        assert "skipped: pydmps is not installed" in proc.stdout
    for key in KEYS:
        assert key in figures, key
        value = figures[key]
        if key in optional:
            assert value is None
            continue
        assert isinstance(value, (int, float)) and math.isfinite(value) and value > 0, (key, value)


def test_results_replace_only_their_marked_blocks(tmp_path):
    # benchmarks/results.py writes its tables between the markers and leaves the text around
    # them (the hand-written causes, the sections it does not generate) as it was.
    sys.path.insert(0, str(ROOT / "benchmarks"))
    try:
        from results import update_blocks
    finally:
        sys.path.pop(0)
    doc = tmp_path / "doc.md"
    text = "intro\n<!-- RESULTS:a -->\nold a\n<!-- /RESULTS:a -->\nmiddle\n"
    text += "<!-- RESULTS:b -->\nold\n<!-- /RESULTS:b -->\nend\n"
    doc.write_text(text)
    assert update_blocks(doc, {"a": "| new a |", "c": "| nowhere |"}) == ["a"]
    assert doc.read_text() == text.replace("old a", "| new a |")
