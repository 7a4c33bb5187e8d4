"""A study's results: ``results.csv`` (one row per run), ``summary.md`` and ``summary.png``.

``results.csv`` columns: ``run_id``, ``case``, ``group``, ``seed``, every overridden path,
``status`` (``ok``, ``failed``, ``invalid``), ``floors_missed`` (``; ``-separated, empty when all
are met), ``error``, ``run_wall_time`` (load, build, simulation and metrics in the worker) [s],
``peak_rss_mb`` (the worker's peak memory) and every scalar metric of ``metrics.json``,
flattened: ``seg1.time_to_automation`` is segment 1's. Floats are written in full precision.

``summary.md`` has one row per group of cases (per case where cases have no group; one row for a
study without cases): runs, finished runs, runs that met every floor, and the median and worst of
the main figures, each a run's worst over its segments (or its last segment's, with
``summary: last``). ``summary.png`` plots each swept parameter against those figures.
"""

import csv
import io
import json
import math
import statistics
from pathlib import Path

import yaml

from pa_drake.sweep.spec import Study, parse_path

#: Per-run figures of the summary: (key, label, unit scale, unit, digits).
MAIN_FIGURES = (
    ("time_to_automation", "κ ≥ 0.99 after", 1.0, "s", 1),
    ("frequency_error", "Ω error", 100.0, "%", 2),
    ("autonomous_path_rms", "path RMS alone", 1e3, "mm", 2),
    ("time_to_yield", "κ < 0.1 after", 1.0, "s", 2),
    ("max_z_deviation", "z deviation", 1e3, "mm", 2),
)
_RECORD = (
    "run_id",
    "case",
    "seed",
    "overrides",
    "scenario_sha256",
    "status",
    "task_time",
    "peak_rss",
    "floors_missed",
)


def flatten_metrics(metrics: dict) -> dict:
    """Every scalar metric of a run, segments as ``seg<i>.<name>``."""
    out = {}
    for key, value in metrics.items():
        if key == "segments":
            for s in value:
                out.update({f"seg{s['index']}.{k}": v for k, v in s.items() if k != "index"})
        elif key not in _RECORD and not isinstance(value, (dict, list)):
            out[key] = value
    return out


def run_figure(metrics: dict, key: str, mode: str = "worst") -> float | None:
    """A run's figure: the worst (largest) of a segment figure over its segments, or the last
    segment's (``mode = "last"``); ``inf`` when a segment that should have it never reached it,
    None when no segment has it."""
    values = []
    segments = metrics["segments"][-1:] if mode == "last" else metrics["segments"]
    for s in segments:
        if key == "time_to_yield" and s["index"] == 0:
            continue
        if key == "autonomous_path_rms" and s["release_time"] is None:
            continue
        v = s.get(key)
        if v is None and key == "max_z_deviation":
            continue
        values.append(math.inf if v is None else v)
    return max(values) if values else None


def _cell(value) -> str:
    if value is None:
        return ""
    if isinstance(value, float):
        return repr(value)
    if isinstance(value, (list, dict)):
        return json.dumps(value)
    return str(value)


def results_rows(study: Study, results: dict[str, dict]) -> list[dict]:
    """One row per planned run (in plan order), for the runs that have a result."""
    rows = []
    for spec in study.runs:
        r = results.get(spec.run_id)
        if r is None:
            continue
        m = r.get("metrics") or {}
        rss = r.get("peak_rss")
        row = dict(run_id=spec.run_id, case=spec.case, group=spec.group, seed=spec.seed)
        row.update({p: spec.overrides.get(p) for p in study.override_paths})
        row.update(
            status=r["status"],
            floors_missed="; ".join(m.get("floors_missed", [])),
            error=r.get("error", ""),
            run_wall_time=r.get("task_time"),
            peak_rss_mb=None if rss is None else rss / 2**20,
        )
        row.update(flatten_metrics(m) if m else {})
        rows.append(row)
    return rows


def results_csv(rows: list[dict]) -> str:
    """The rows as CSV text, columns in order of first appearance."""
    columns = {}
    for row in rows:
        for k in row:
            columns.setdefault(k, None)
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(columns)
    for row in rows:
        w.writerow([_cell(row.get(c)) for c in columns])
    return buf.getvalue()


def _fmt(value, scale, digits):
    if value is None:
        return "—"
    if math.isinf(value):
        return "not reached"
    return f"{value * scale:.{digits}f}"


def summary_markdown(study: Study, results: dict[str, dict]) -> str:
    """Per group (per case where cases have no group): runs, passes, and the median and worst
    of each main figure."""
    groups: dict[str, list] = {}
    for spec in study.runs:
        if spec.run_id in results:
            groups.setdefault(spec.group or spec.case or "(grid)", []).append(results[spec.run_id])
    head = ["case", "runs", "ok", "all floors met"] + [
        f"{label} ({unit}) median / worst" for _, label, _, unit, _ in MAIN_FIGURES
    ]
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for case, rs in groups.items():
        ok = [r["metrics"] for r in rs if r["status"] == "ok"]
        cells = [
            case,
            str(len(rs)),
            str(len(ok)),
            str(sum(1 for m in ok if not m.get("floors_missed"))),
        ]
        for key, _, scale, _, digits in MAIN_FIGURES:
            v = [w for w in (run_figure(m, key, study.config.summary) for m in ok) if w is not None]
            cells.append(
                "—"
                if not v
                else f"{_fmt(statistics.median(v), scale, digits)} / {_fmt(max(v), scale, digits)}"
            )
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"


def _swept(study) -> list[str]:
    """Overridden paths with more than one value, and ``group`` or ``case`` if there are
    several."""
    out = []
    if len({s.group for s in study.runs}) > 1:
        out.append("group")
    elif len({s.case for s in study.runs}) > 1:
        out.append("case")
    for p in study.override_paths:
        if len({json.dumps(s.overrides.get(p)) for s in study.runs}) > 1:
            out.append(p)
    if len({s.seed for s in study.runs}) > 1:
        out.append("seed")
    return out


def write_summary_plot(study: Study, results: dict[str, dict], path: str | Path) -> None:
    """Each swept parameter (columns, its value in each run's scenario) against the main figures
    (rows, those some run has); ● all floors met, ▲ some floor missed, ○ at the top of the panel:
    never reached (the figure's segment did not get there)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    specs = [s for s in study.runs if results.get(s.run_id, {}).get("status") == "ok"]
    figures = {
        key: [run_figure(results[s.run_id]["metrics"], key, study.config.summary) for s in specs]
        for key, *_ in MAIN_FIGURES
    }
    rows = [f for f in MAIN_FIGURES if any(v is not None for v in figures[f[0]])] or [
        MAIN_FIGURES[0]
    ]
    params = _swept(study)[:6] or ["run"]
    fig, axes = plt.subplots(
        len(rows),
        len(params),
        squeeze=False,
        sharey="row",
        figsize=(3.2 * len(params) + 1.2, 2.3 * len(rows) + 0.6),
    )
    for col, p in enumerate(params):
        xs = _x_values(specs, p)
        ticks = sorted(set(xs), key=_sort_key)
        numeric = all(isinstance(x, (int, float)) and not isinstance(x, bool) for x in ticks)
        for row, (key, label, scale, unit, _) in enumerate(rows):
            ax = axes[row][col]
            finite = [f * scale for f in figures[key] if f is not None and math.isfinite(f)]
            top = max(finite) * 1.15 if finite else 1.0
            for s, x, f in zip(specs, xs, figures[key], strict=False):
                if f is None:
                    continue
                met = not results[s.run_id]["metrics"].get("floors_missed")
                xv = x if numeric else ticks.index(x)
                if math.isinf(f):
                    ax.plot(xv, top, "o", mfc="none", color="tab:red")
                else:
                    ax.plot(
                        xv,
                        f * scale,
                        "o" if met else "^",
                        color="tab:green" if met else "tab:orange",
                        alpha=0.8,
                    )
            if not finite:
                ax.set_yticks([top], ["not reached"], fontsize=7)
            if not numeric:
                ax.set_xticks(
                    range(len(ticks)),
                    [str(t)[:24] for t in ticks],
                    rotation=30,
                    ha="right",
                    fontsize=7,
                )
            if col == 0:
                ax.set_ylabel(f"{label} ({unit})", fontsize=9)
            if row == len(rows) - 1:
                ax.set_xlabel(p, fontsize=8)
            ax.grid(alpha=0.3)
    n_bad = sum(
        1 for s in study.runs if results.get(s.run_id, {}).get("status") not in (None, "ok")
    )
    fig.suptitle(
        f"{study.path.name}: {len(specs)} runs "
        f"(● all floors met, ▲ a floor missed, ○ never reached)"
        + (f", {n_bad} failed or invalid" if n_bad else ""),
        fontsize=10,
    )
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def _value_at(data, path: str):
    """The value of ``path`` in a run's plain-data scenario, None where the run has no such
    entry (e.g. a segment its duration dropped)."""
    try:
        for step in parse_path(path):
            data = data[step]
    except (KeyError, IndexError, TypeError):
        return None
    return data


def _x_values(specs, p):
    """Each run's value of ``p``: its case, group, seed or id, or the value of that scenario path
    in the run's resolved scenario (numbers as numbers, anything else as its JSON text)."""
    if p == "case":
        return [s.case or "(grid)" for s in specs]
    if p == "group":
        return [s.group for s in specs]
    if p == "seed":
        return [s.seed for s in specs]
    if p == "run":
        return [s.run_id for s in specs]
    vals = [_value_at(yaml.safe_load(s.scenario_yaml), p) for s in specs]
    return [
        v if isinstance(v, (int, float, str)) and not isinstance(v, bool) else json.dumps(v)
        for v in vals
    ]


def _sort_key(x):
    return (0, x, "") if isinstance(x, (int, float)) else (1, 0, str(x))
