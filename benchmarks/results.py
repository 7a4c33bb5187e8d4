"""Regenerate the result tables of the README and docs/results.md from the runs' metrics.

Runs the studies below with ``pa-drake sweep``'s engine into ``--out`` (a finished run with the
same scenario is not run again), then writes each table from the runs' ``metrics.json`` and the
studies' summaries between ``<!-- RESULTS:name -->`` and ``<!-- /RESULTS:name -->`` markers, in
both files; the text around the markers is left as it is.

* ``free_space``: ``sims/sweeps/paper_free_space.yaml``, the paper's free-space experiment
  (Fig. 3), its default case;
* ``wiping``: ``sims/sweeps/paper_wiping.yaml``, the wiping experiment (Fig. 4);
* ``intervention_timing``: ``sims/sweeps/intervention_timing.yaml``, the interventions started
  at six times each (``--skip-intervention-timing`` to leave it out);
* ``generalization``: ``sims/sweeps/generalization.yaml``, the generalisation suite with the
  general profile (``pa_drake.scenario.GENERALIZATION_OPTIONS``; ``--skip-generalization`` to
  leave it out).

Usage: ``.venv/bin/python benchmarks/results.py [--out out/results] [--workers 2]``
"""

import argparse
import json
import re
import sys
from pathlib import Path

from pa_drake.metrics import FREE_SPACE_FLOORS, WIPING_FLOORS
from pa_drake.scenario import GENERALIZATION_OPTIONS
from pa_drake.sweep import load_sweep, run_study
from pa_drake.sweep.report import summary_markdown

ROOT = Path(__file__).resolve().parents[1]
STUDIES = ("paper_free_space", "paper_wiping", "intervention_timing", "generalization")


def _f(x, scale=1.0, digits=2, unit=""):
    return "—" if x is None else f"{x * scale:.{digits}f}{unit}"


def segment_table(metrics: dict) -> str:
    """Per segment of one run: Ω, times to automation and yield, time alone, path error."""
    rows = [
        "| segment | intended ω (rad/s) | learned Ω (rad/s) | error | κ ≥ 0.99 after (s) | "
        "κ < 0.1 after (s) | alone for (s) | path RMS alone (mm) | Ω drift | peak force (N) |",
        "|---|---|---|---|---|---|---|---|---|---|",
    ]
    for s in metrics["segments"]:
        rows.append(
            f"| {s['index']} {s['shape']} | {s['intended_frequency']:.2f} | "
            f"{_f(s['learned_frequency'], digits=3)} | {_f(s['frequency_error'], 100, 2, ' %')} | "
            f"{_f(s['time_to_automation'], digits=1)} | {_f(s['time_to_yield'])} | "
            f"{_f(s['autonomous_duration'], digits=1)} | {_f(s['autonomous_path_rms'], 1e3)} | "
            f"{_f(s['frequency_drift'], 100, 3, ' %')} | "
            f"{_f(s['peak_operator_force'], digits=1)} |"
        )
    return "\n".join(rows)


def wiping_table(metrics: dict) -> str:
    """The wiping figures over the autonomous part, against their floors (``pa_drake.metrics``)."""
    s = metrics["segments"][0]
    w, f = WIPING_FLOORS, FREE_SPACE_FLOORS
    rows = [
        f"| during autonomous wiping ({_f(metrics['autonomous_time'], digits=1)} s) | measured "
        "| floor |",
        "|---|---|---|",
        f"| normal force mean (`normal_force_mean`) | {_f(metrics['normal_force_mean'], digits=3)}"
        f" N | {w['set_point']:g} ± {w['normal_force_mean_error']:g} N |",
        "| normal force RMS error (`normal_force_rms_error`) | "
        f"{_f(metrics['normal_force_rms_error'], digits=3)} N (range "
        f"{_f(metrics['normal_force_min'])}–{_f(metrics['normal_force_max'])} N) | "
        f"< {w['normal_force_rms_error']:g} N |",
        f"| contact lost (`contact_lost`) | {str(metrics['contact_lost']).lower()} | false |",
        "| κ after release (`min_automation_after_release`) | "
        f"{_f(metrics['min_automation_after_release'], digits=3)} | "
        f"≥ {w['min_automation_after_release']:g} |",
        f"| in-plane path RMS | {_f(metrics['autonomous_path_rms'], 1e3)} mm | "
        f"< {f['circle_path_rms'] * 1e3:g} mm |",
        "| κ ≥ 0.99 after the demonstration's start | "
        f"{_f(s['time_to_automation'], digits=1)} s | ≤ {f['time_to_automation']:g} s |",
        f"| learned Ω (intended {s['intended_frequency']:.1f} rad/s) | "
        f"{_f(s['learned_frequency'], digits=3)} rad/s | — |",
        "| friction seen in the in-plane F_h | "
        f"{_f(metrics['in_plane_force_rms'], digits=1)} N RMS | < λ₂ = 10 N |",
    ]
    return "\n".join(rows)


def _metrics(out: Path, run_id: str) -> dict:
    return json.loads((out / "runs" / run_id / "metrics.json").read_text())


def run_all(out: Path, workers: int, names) -> dict:
    """Run (or resume) each study; return name → (study, outcome)."""
    done = {}
    for name in names:
        settings = GENERALIZATION_OPTIONS if name == "generalization" else None
        study = load_sweep(ROOT / "sims" / "sweeps" / f"{name}.yaml", settings=settings)
        print(f"{name}: {len(study.runs)} runs", flush=True)
        done[name] = (study, run_study(study, out / name, workers=workers))
    return done


def result_blocks(done: dict, out: Path) -> dict:
    """The generated tables by block name (``<!-- RESULTS:name -->`` in the README and
    docs/results.md)."""
    blocks = {}
    fs_study, _ = done["paper_free_space"]
    for spec in fs_study.runs:
        if spec.case == "default":
            blocks["free_space"] = segment_table(_metrics(out / "paper_free_space", spec.run_id))
    ws, _ = done["paper_wiping"]
    blocks["wiping"] = wiping_table(_metrics(out / "paper_wiping", ws.runs[0].run_id))
    for name in ("intervention_timing", "generalization"):
        if name in done:
            study, outcome = done[name]
            blocks[name] = summary_markdown(study, outcome.results).strip()
    if "generalization" in done:
        study, outcome = done["generalization"]
        blocks["generalization"] += (
            f"\n\n{outcome.floors_met} of {len(study.runs)} runs meet every floor."
        )
    return blocks


def update_blocks(path: Path, blocks: dict) -> list[str]:
    """Replace the text between ``<!-- RESULTS:name -->`` and ``<!-- /RESULTS:name -->`` in
    ``path`` for every block it has; the rest of the file is left as it is. Returns the names
    replaced."""
    text = path.read_text()
    done = []
    for name, table in blocks.items():
        pattern = re.compile(rf"(<!-- RESULTS:{name} -->\n).*?(\n<!-- /RESULTS:{name} -->)", re.S)
        if pattern.search(text):
            text = pattern.sub(lambda m, table=table: m.group(1) + table + m.group(2), text)
            done.append(name)
    path.write_text(text)
    return done


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--out", type=Path, default=ROOT / "out" / "results")
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--skip-generalization", action="store_true")
    ap.add_argument("--skip-intervention-timing", action="store_true")
    args = ap.parse_args(argv)
    names = [
        n
        for n in STUDIES
        if not (n == "generalization" and args.skip_generalization)
        and not (n == "intervention_timing" and args.skip_intervention_timing)
    ]
    done = run_all(args.out, args.workers, names)
    blocks = result_blocks(done, args.out)
    for path in (ROOT / "README.md", ROOT / "docs" / "results.md"):
        names = update_blocks(path, blocks)
        print(f"{path.relative_to(ROOT)}: wrote {', '.join(names) or 'no block'}", file=sys.stderr)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
