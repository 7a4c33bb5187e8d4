"""Regenerate docs/results.md and the README's result tables from the runs' metrics.

Runs the studies below with ``pa-drake sweep``'s engine into ``--out`` (a finished run with the
same scenario is not run again), then writes every table from the runs' ``metrics.json`` and the
studies' summaries: nothing in the tables is typed by hand.

* ``sims/sweeps/paper_free_space.yaml`` — the paper's free-space experiment (Fig. 3) with each
  form of the oscillators' laws;
* ``sims/sweeps/paper_wiping.yaml`` — the wiping experiment (Fig. 4);
* ``sims/sweeps/intervention_timing.yaml`` — the interventions started at six times each;
* ``sims/sweeps/generalization.yaml`` — the generalisation suite with every scale-invariant option
  (``pa_drake.scenario.SCALE_INVARIANT_OPTIONS``; ``--skip-generalization`` to
  leave it out).

The README carries the default free-space table, the wiping table and the generalisation summary
between ``<!-- RESULTS:name -->`` and ``<!-- /RESULTS:name -->`` markers.

Usage: ``.venv/bin/python benchmarks/results.py [--out out/results] [--workers 2]``
"""

import argparse
import json
import re
import sys
from pathlib import Path

from pa_drake.metrics import pattern_extent
from pa_drake.scenario import SCALE_INVARIANT_OPTIONS
from pa_drake.sweep import load_sweep, run_study
from pa_drake.sweep.report import summary_markdown

ROOT = Path(__file__).resolve().parents[1]
STUDIES = ("paper_free_space", "paper_wiping", "intervention_timing", "generalization")


def _f(x, scale=1.0, digits=2, unit=""):
    return "—" if x is None else f"{x * scale:.{digits}f}{unit}"


def segment_table(metrics: dict) -> str:
    """Per segment of one run: Ω, times to automation and yield, time alone, path error."""
    rows = [
        "| segment | intended ω (rad/s) | learned Ω (rad/s) | Ω error | κ ≥ 0.99 after (s) | "
        "κ < 0.1 after (s) | alone for (s) | path RMS alone (mm) | Ω drift | peak force (N) "
        "| z deviation (mm) |",
        "|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for s in metrics["segments"]:
        rows.append(
            f"| {s['index']} {s['shape']} | {s['intended_frequency']:.2f} | "
            f"{_f(s['learned_frequency'], digits=3)} | {_f(s['frequency_error'], 100, 2, ' %')} | "
            f"{_f(s['time_to_automation'], digits=1)} | {_f(s['time_to_yield'])} | "
            f"{_f(s['autonomous_duration'], digits=1)} | {_f(s['autonomous_path_rms'], 1e3)} | "
            f"{_f(s['frequency_drift'], 100, 3, ' %')} | "
            f"{_f(s['peak_operator_force'], digits=1)} | "
            f"{_f(s.get('max_z_deviation'), 1e3)} |"
        )
    floors = metrics["floors_missed"]
    rows.append("")
    rows.append(
        f"Tank {metrics['tank_min']:.2f}–{metrics['tank_max']:.2f} J; "
        f"{metrics['sim_time']:.0f} s simulated; floors: "
        + ("all met." if not floors else "missed: " + "; ".join(floors) + ".")
    )
    return "\n".join(rows)


def wiping_table(metrics: dict) -> str:
    """The wiping figures over the autonomous part."""
    s = metrics["segments"][0]
    rows = [
        f"| during autonomous wiping ({_f(metrics['autonomous_time'], digits=1)} s) | measured |",
        "|---|---|",
        f"| normal force mean | {_f(metrics['normal_force_mean'], digits=3)} N |",
        f"| normal force RMS error | {_f(metrics['normal_force_rms_error'], digits=3)} N "
        f"(range {_f(metrics['normal_force_min'])}–{_f(metrics['normal_force_max'])} N) |",
        f"| contact lost | {str(metrics['contact_lost']).lower()} |",
        f"| smallest κ after release | {_f(metrics['min_automation_after_release'], digits=3)} |",
        f"| in-plane path RMS | {_f(metrics['autonomous_path_rms'], 1e3)} mm |",
        f"| κ ≥ 0.99 after the demonstration's start | {_f(s['time_to_automation'], digits=1)} s |",
        f"| learned Ω (intended {s['intended_frequency']:.1f} rad/s) | "
        f"{_f(s['learned_frequency'], digits=3)} rad/s |",
        f"| friction seen in the in-plane F_h | {_f(metrics['in_plane_force_rms'], digits=1)} N "
        "RMS |",
        f"| floors missed | {'; '.join(metrics['floors_missed']) or 'none'} |",
    ]
    return "\n".join(rows)


def _metrics(out: Path, run_id: str) -> dict:
    return json.loads((out / "runs" / run_id / "metrics.json").read_text())


def run_all(out: Path, workers: int, names) -> dict:
    """Run (or resume) each study; return name → (study, outcome)."""
    done = {}
    for name in names:
        settings = SCALE_INVARIANT_OPTIONS if name == "generalization" else None
        study = load_sweep(ROOT / "sims" / "sweeps" / f"{name}.yaml", settings=settings)
        print(f"{name}: {len(study.runs)} runs", flush=True)
        done[name] = (study, run_study(study, out / name, workers=workers))
    return done


def results_markdown(done: dict, out: Path) -> tuple[str, dict]:
    """docs/results.md, and the README's blocks by name."""
    blocks = {}
    fs_study, _ = done["paper_free_space"]
    parts = [
        "# Results",
        "",
        "Every table below is written by `benchmarks/results.py` from the runs' metrics "
        "(`metrics.json`, the studies' `summary.md`); the runs are the studies in "
        "`sims/sweeps/`. Definitions of the figures: [scenarios.md](scenarios.md#metrics).",
        "",
    ]
    parts += ["## Free space (paper §3.1, Fig. 3): `sims/free_space.yaml`", ""]
    for spec in fs_study.runs:
        table = segment_table(_metrics(out / "paper_free_space", spec.run_id))
        parts += [f"### {spec.case}", "", table, ""]
        if spec.case == "default":
            blocks["free_space"] = table
    ws, _ = done["paper_wiping"]
    table = wiping_table(_metrics(out / "paper_wiping", ws.runs[0].run_id))
    blocks["wiping"] = table
    parts += ["## Wiping (paper §3.2, Fig. 4): `sims/wiping.yaml`", "", table, ""]
    if "intervention_timing" in done:
        study, outcome = done["intervention_timing"]
        parts += [
            "## When the person intervenes: `sims/sweeps/intervention_timing.yaml`",
            "",
            "Each intervention of `sims/free_space.yaml` started at six times over 2.5 s; "
            "the figures are the moved intervention's (median / worst over the six "
            "starts).",
            "",
            summary_markdown(study, outcome.results),
        ]
        blocks["intervention_timing"] = summary_markdown(study, outcome.results).strip()
    if "generalization" in done:
        study, outcome = done["generalization"]
        md = summary_markdown(study, outcome.results)
        blocks["generalization"] = md.strip()
        parts += [
            "## Generalisation: `sims/sweeps/generalization.yaml`",
            "",
            "One row per family; each figure is a run's worst over its segments (median / "
            "worst over the family's runs).",
            "",
            md,
            "",
            "Runs that miss a floor:",
            "",
        ]
        for spec in study.runs:
            r = outcome.results.get(spec.run_id)
            if r is None or (r["status"] == "ok" and not r["metrics"]["floors_missed"]):
                continue
            why = r["error"] if r["status"] != "ok" else "; ".join(r["metrics"]["floors_missed"])
            extent = pattern_extent_of(spec)
            parts.append(f"* `{spec.run_id}` ({spec.case}{extent}): {why}")
        parts.append("")
    return "\n".join(parts), blocks


def pattern_extent_of(spec) -> str:
    from pa_drake.scenario import load_scenario_text

    s = load_scenario_text(spec.scenario_yaml)
    return f", extent {pattern_extent(s.segments[-1].pattern) * 100:.1f} cm"


def update_readme(blocks: dict) -> None:
    readme = ROOT / "README.md"
    text = readme.read_text()
    for name, table in blocks.items():
        pattern = re.compile(rf"(<!-- RESULTS:{name} -->\n).*?(\n<!-- /RESULTS:{name} -->)", re.S)
        text = pattern.sub(lambda m, table=table: m.group(1) + table + m.group(2), text)
    readme.write_text(text)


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
    text, blocks = results_markdown(done, args.out)
    (ROOT / "docs" / "results.md").write_text(text)
    update_readme(blocks)
    print("wrote docs/results.md and the README's result blocks", file=sys.stderr)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
