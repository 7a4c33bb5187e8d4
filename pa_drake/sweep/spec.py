"""Sweep files: the typed study description, dotted scenario paths, and its expansion into runs.

A sweep file names a base scenario and what to vary::

    base: ../free_space.yaml          # the scenario every run starts from (relative to this file)
    duration: 40.0                    # optional: every run's simulated time [s]
    grid:                             # Cartesian product of dotted scenario paths
      task.role_allocation.lambda_1: [0.01, 0.02]
      segments[0].pattern.frequency: [1.2, 2.4]
    cases:                            # optional: explicit override sets, each may have a name
      - {name: slow-big, segments.0.pattern.size: [0.12, 0.12], segments.0.pattern.frequency: 0.8}
      - name: dc-law                  # a case may carry a grid of its own, and a group
        group: estimators             # (the summary has a row per group, else per case)
        task.oscillators.offset_estimator: dc_law
        grid: {segments.1.start: [37.0, 37.5, 38.0]}
    seeds: [0, 1, 2]                  # optional: the person's variability seeds
    summary: worst                    # optional: the summary's figure of a run is the worst
                                      # over its segments (worst) or its last segment's (last)

The runs are the points of the top-level grid, then every case (each point of its own grid),
each repeated for every seed (seed s sets every segment's ``pattern.seed`` to s). With neither a
grid nor cases the study is the base scenario alone. A duration (the sweep's, a case's
``duration`` override, or ``pa-drake sweep --duration``) keeps the segments that start within it.

A dotted path names a field of the scenario schema (:class:`pa_drake.scenario.Scenario`):
``name.name`` for fields, ``name[i]`` or ``name.i`` for the i-th entry of a list of the base
scenario. Inside a ``{...}`` flow mapping YAML reads ``[`` as the start of a list, so write such a
key as ``segments.0.pattern.size`` or quote it. A path
that does not exist fails when the file is loaded, before anything runs; a value that makes a
scenario invalid makes that run ``invalid`` (the others still run).
"""

import dataclasses
import hashlib
import itertools
import json
import math
import re
import types
import typing
from pathlib import Path
from typing import Any, NoReturn

import yaml
from pydrake.common.yaml import yaml_load_data

from pa_drake.scenario import (
    Scenario,
    ScenarioError,
    load_scenario,
    load_scenario_text,
    read_scenario_text,
    strict_yaml_text,
)

#: Largest number of runs in one study (a guard against a grid typed by mistake).
MAX_RUNS = 100_000

_STEP = re.compile(r"([A-Za-z_]\w*)((?:\[\d+\])*)$")
_RESERVED = ("name", "group", "grid")


@dataclasses.dataclass
class SweepCase:
    """One explicit override set; ``grid`` expands it over a product of its own."""

    name: str = ""
    group: str = ""
    overrides: dict[str, Any] = dataclasses.field(default_factory=dict)
    grid: dict[str, list] = dataclasses.field(default_factory=dict)


@dataclasses.dataclass
class SweepConfig:
    """A parameter study: a base scenario and the overrides of each run."""

    base: str = ""
    duration: float | None = None
    grid: dict[str, list] = dataclasses.field(default_factory=dict)
    cases: list[SweepCase] = dataclasses.field(default_factory=list)
    seeds: list[int] = dataclasses.field(default_factory=list)
    summary: str = "worst"


#: How the summary reduces a run's segments to one figure.
SUMMARY_MODES = ("worst", "last")


@dataclasses.dataclass
class RunSpec:
    """One run of a study, as plain data (it crosses process boundaries)."""

    run_id: str
    case: str
    group: str
    seed: int | None
    overrides: dict[str, Any]
    scenario_yaml: str = ""
    scenario_sha256: str = ""
    error: str = ""  # non-empty: the overrides make an invalid scenario


@dataclasses.dataclass
class Study:
    """A loaded sweep file: where it is, its base scenario and its runs."""

    path: Path
    config: SweepConfig
    base: Scenario
    runs: list[RunSpec]

    @property
    def override_paths(self) -> list[str]:
        """Every overridden path, in order of first appearance (the results' columns)."""
        seen = {}
        for r in self.runs:
            for k in r.overrides:
                seen.setdefault(k, None)
        return list(seen)


# --------------------------------------------------------------------------------------------
# Dotted paths


def parse_path(path: str) -> list[str | int]:
    """``"segments[0].pattern.size"`` (or ``"segments.0.pattern.size"``) →
    ``["segments", 0, "pattern", "size"]``."""
    steps: list[str | int] = []
    for part in path.split("."):
        if part.isdigit() and steps:
            steps.append(int(part))
            continue
        m = _STEP.match(part)
        if not m:
            raise ValueError(f"'{path}' is not a dotted path (name.name[i]...)")
        steps.append(m.group(1))
        steps += [int(i) for i in re.findall(r"\[(\d+)\]", m.group(2))]
    return steps


def format_path(steps: list[str | int]) -> str:
    """The canonical spelling of a parsed path: ``segments[0].pattern.size``."""
    out = ""
    for step in steps:
        out += f"[{step}]" if isinstance(step, int) else (f".{step}" if out else step)
    return out


def canonical_path(path: str) -> str:
    """``segments.0.pattern`` → ``segments[0].pattern`` (ValueError if not a dotted path)."""
    return format_path(parse_path(path))


def _unwrap_optional(tp):
    if typing.get_origin(tp) in (typing.Union, types.UnionType):
        args = [a for a in typing.get_args(tp) if a is not type(None)]
        if len(args) == 1:
            return args[0]
    return tp


def set_path(data: dict, path: str, value: Any) -> None:
    """Set ``path`` in the plain-data form of a scenario, checked against the schema.

    An optional section that the base scenario leaves out (``table``, ``faults``) is created with
    its defaults. Raises ValueError naming the path when it is not a field of the schema or an
    index is beyond the base scenario's list.
    """
    steps = parse_path(path)
    tp: Any = Scenario
    node: Any = data
    for k, step in enumerate(steps):
        where = path if k == len(steps) - 1 else ".".join(str(s) for s in steps[: k + 1])
        last = k == len(steps) - 1
        tp = _unwrap_optional(tp)
        if isinstance(step, int):
            if typing.get_origin(tp) is not list:
                raise ValueError(f"'{path}': {where!r} indexes a field that is not a list")
            if step >= len(node):
                raise ValueError(
                    f"'{path}': index {step} is beyond the base scenario's list of {len(node)}"
                )
            tp = typing.get_args(tp)[0]
        else:
            if not dataclasses.is_dataclass(tp):
                raise ValueError(f"'{path}': {step!r} is not a field (its parent is a value)")
            hints = {k: v for k, v in typing.get_type_hints(tp).items() if not k.startswith("_")}
            if step not in hints:
                raise ValueError(
                    f"'{path}': {step!r} is not a field of {tp.__name__} "
                    f"(fields: {', '.join(hints)})"
                )
            tp = hints[step]
            inner = _unwrap_optional(tp)
            if not last and node.get(step) is None and dataclasses.is_dataclass(inner):
                node[step] = dataclasses.asdict(inner())
        if last:
            node[step] = value
        else:
            node = node[step]


# --------------------------------------------------------------------------------------------
# Loading the sweep file


def _fail(where: object, message: str) -> NoReturn:
    raise ScenarioError(f"{where}: {message}")


def _paths(raw: dict, where) -> dict:
    """The mapping with every key in canonical path spelling (a key given twice fails)."""
    out = {}
    for key, value in raw.items():
        try:
            path = canonical_path(str(key))
        except ValueError as e:
            _fail(where, str(e))
        if path in out:
            _fail(where, f"'{key}' names {path} a second time")
        out[path] = value
    return out


def _grid(raw, where) -> dict[str, list]:
    if raw is None:
        return {}
    if not isinstance(raw, dict):
        _fail(where, f"= {raw!r} is invalid: must be a mapping of dotted paths to lists of values")
    for key, values in raw.items():
        if not isinstance(values, list) or not values:
            _fail(f"{where}.{key}", f"= {values!r} is invalid: must be a non-empty list of values")
    return _paths(raw, where)


def _case(raw, where) -> SweepCase:
    if not isinstance(raw, dict):
        _fail(where, f"= {raw!r} is invalid: must be a mapping of dotted paths to values")
    name, group = raw.get("name", ""), raw.get("group", "")
    for key, value in (("name", name), ("group", group)):
        if not isinstance(value, str):
            _fail(f"{where}.{key}", f"= {value!r} is invalid: must be a string")
    grid = _grid(raw.get("grid"), f"{where}.grid")
    overrides = _paths({k: v for k, v in raw.items() if k not in _RESERVED}, where)
    for key in overrides.keys() & grid.keys():
        _fail(where, f"{key} is both set and swept in its grid")
    return SweepCase(name=name, group=group, grid=grid, overrides=overrides)


def _config(raw, where) -> SweepConfig:
    fields = [f.name for f in dataclasses.fields(SweepConfig)]
    if not isinstance(raw, dict):
        _fail(where, "the sweep file must be a mapping with at least 'base'")
    for key in raw:
        if key not in fields:
            _fail(where, f"{key} is an unknown field of a sweep file (fields: {', '.join(fields)})")
    base = raw.get("base")
    if not isinstance(base, str) or not base:
        _fail(where, f"base = {base!r} is invalid: must be the path of a scenario file")
    duration = raw.get("duration")
    if duration is not None and (
        isinstance(duration, bool)
        or not isinstance(duration, (int, float))
        or not (math.isfinite(duration) and duration > 0)
    ):
        _fail(where, f"duration = {duration!r} is invalid: must be a number > 0 (s)")
    cases = raw.get("cases") or []
    if not isinstance(cases, list):
        _fail(where, f"cases = {cases!r} is invalid: must be a list of override mappings")
    seeds = raw.get("seeds") or []
    if not isinstance(seeds, list) or not all(
        isinstance(s, int) and not isinstance(s, bool) and s >= 0 for s in seeds
    ):
        _fail(where, f"seeds = {seeds!r} is invalid: must be a list of integers >= 0")
    if len(set(seeds)) != len(seeds):
        _fail(where, f"seeds = {seeds!r} is invalid: a seed is listed twice")
    summary = raw.get("summary", "worst")
    if summary not in SUMMARY_MODES:
        _fail(
            where,
            f"summary = {summary!r} is invalid: must be one of "
            + ", ".join(repr(m) for m in SUMMARY_MODES),
        )
    return SweepConfig(
        base=base,
        duration=None if duration is None else float(duration),
        grid=_grid(raw.get("grid"), f"{where}: grid"),
        cases=[_case(c, f"{where}: cases[{i}]") for i, c in enumerate(cases)],
        seeds=list(seeds),
        summary=summary,
    )


def _points(grid: dict[str, list]) -> list[dict[str, Any]]:
    keys = list(grid)
    return [
        dict(zip(keys, combo, strict=False))
        for combo in itertools.product(*(grid[k] for k in keys))
    ]


def _slug(text: str) -> str:
    return re.sub(r"[^A-Za-z0-9._-]+", "-", text).strip("-")[:40]


def _plan(cfg: SweepConfig) -> list[tuple[str, str, dict[str, Any]]]:
    """(case name, group, overrides) of every run before seeds, in order."""
    plan = []
    if cfg.grid or not cfg.cases:
        plan += [("", "", p) for p in _points(cfg.grid)]
    for case in cfg.cases:
        plan += [(case.name, case.group, {**case.overrides, **p}) for p in _points(case.grid)]
    return plan


def resolve_run(
    base_data: dict, overrides: dict[str, Any], duration: float | None, seed: int | None
) -> dict:
    """The plain-data scenario of one run: the base with the overrides and the seed; a
    ``duration`` given here (``--duration``) wins over the base's and the overrides'."""
    data = json.loads(json.dumps(base_data))
    for path, value in overrides.items():
        set_path(data, path, value)
    if seed is not None:
        for seg in data["segments"]:
            seg["pattern"]["seed"] = seed
    if duration is not None:
        data["duration"] = duration
    d = data["duration"]
    if isinstance(d, (int, float)) and not isinstance(d, bool):
        kept = [g for g in data["segments"] if not g["start"] >= d]
        data["segments"] = kept or data["segments"][:1]
    return data


def scenario_hash(data: dict) -> str:
    """SHA-256 of a resolved scenario's canonical JSON: what a finished run is recognised by."""
    return hashlib.sha256(json.dumps(data, sort_keys=True).encode()).hexdigest()


def _spec(run_id, case, group, seed, overrides, base_data, duration, where) -> RunSpec:
    spec = RunSpec(run_id=run_id, case=case, group=group, seed=seed, overrides=overrides)
    data = resolve_run(base_data, overrides, duration, seed)
    spec.scenario_yaml = yaml.safe_dump(data, sort_keys=False, allow_unicode=True)
    spec.scenario_sha256 = scenario_hash(data)
    try:
        load_scenario_text(spec.scenario_yaml, f"{where}: run {run_id}")
    except ScenarioError as e:
        spec.error = str(e)
    return spec


def load_sweep(
    path: str | Path,
    duration: float | None = None,
    only: str | None = None,
    settings: dict[str, Any] | None = None,
) -> Study:
    """Load a sweep file, its base scenario and every run (checked before anything runs).

    ``duration`` (``pa-drake sweep --duration``) overrides every run's duration. ``only``
    (``--only``), a regular expression, keeps the runs whose case name, group or run id it
    matches (run ids stay those of the whole study, so results resume). ``settings``
    (``--set PATH=VALUE``) are dotted paths set in the base scenario before the cases' own
    values. Raises
    :class:`ScenarioError` naming the file and the field for a malformed file, a base scenario
    that does not load, or a dotted path that is not in the schema.
    """
    path = Path(path)
    if not path.is_file():
        raise ScenarioError(f"{path}: no such sweep file")
    # Read and checked as a scenario file is: UTF-8, size, duplicate keys, number forms.
    try:
        text = strict_yaml_text(read_scenario_text(path), str(path))
    except ScenarioError as e:
        if "flow mapping" not in str(e):
            raise
        raise ScenarioError(
            f"{path}: not valid YAML (a key like segments[0].x inside {{...}} "
            f"must be quoted, or written segments.0.x): "
            f"{' '.join(str(e).split())}"
        ) from None
    try:
        raw = yaml_load_data(text)
    except Exception as e:
        hint = (
            " (a key like segments[0].x inside {...} must be quoted, or written segments.0.x)"
            if "flow mapping" in str(e)
            else ""
        )
        first = " ".join(str(e).split())
        raise ScenarioError(f"{path}: not valid YAML{hint}: {first}") from None
    cfg = _config(raw, str(path))
    base = load_scenario(path.parent / cfg.base)
    base_data = dataclasses.asdict(base)
    if cfg.duration is not None:
        base_data["duration"] = cfg.duration
    apply_settings(base_data, settings or {}, str(path))
    if settings:
        try:
            checked = resolve_run(base_data, {}, duration, None)
            load_scenario_text(yaml.safe_dump(checked, sort_keys=False), f"{path}: --set")
        except ScenarioError as e:
            raise ScenarioError(str(e)) from None
    pattern = _only_pattern(path, only)
    plan = _plan(cfg)
    seeds: list[int | None] = list(cfg.seeds) or [None]
    if len(plan) * len(seeds) > MAX_RUNS:
        _fail(path, f"{len(plan) * len(seeds)} runs is too many: at most {MAX_RUNS}")
    sections = [("grid", cfg.grid)] + [
        (f"cases[{i}]", {**c.overrides, **c.grid}) for i, c in enumerate(cfg.cases)
    ]
    for where, keys in sections:
        for key in keys:
            try:
                set_path(json.loads(json.dumps(base_data)), key, None)
            except ValueError as e:
                _fail(path, f"{where}: {e}")
    runs = []
    for i, ((case, group, overrides), seed) in enumerate(itertools.product(plan, seeds)):
        run_id = "-".join(
            p for p in (f"{i:04d}", _slug(case), "" if seed is None else f"s{seed}") if p
        )
        if pattern is not None and not any(pattern.search(x) for x in (case, group, run_id)):
            continue
        runs.append(_spec(run_id, case, group, seed, overrides, base_data, duration, path))
    if not runs:
        _fail(path, f"--only {only!r} matches no run (case names, groups, run ids)")
    return Study(path=path, config=cfg, base=base, runs=runs)


def apply_settings(data: dict, settings: dict[str, Any], source: str) -> None:
    """Set each dotted path of ``settings`` (``--profile``, ``--set``) in the plain-data form
    of a scenario; ScenarioError names ``source`` and the path that is not in the schema."""
    for key, value in settings.items():
        try:
            set_path(data, key, value)
        except ValueError as e:
            raise ScenarioError(f"{source}: --set {e}") from None


def scenario_with_settings(
    scenario: Scenario, settings: dict[str, Any], source: str
) -> tuple[Scenario, str]:
    """``scenario`` with ``settings`` (dotted paths) set, checked, and its YAML text."""
    data = dataclasses.asdict(scenario)
    apply_settings(data, settings, source)
    text = yaml.safe_dump(data, sort_keys=False)
    return load_scenario_text(text, source), text


def parse_setting(text: str) -> tuple[str, Any]:
    """``PATH=VALUE`` of ``pa-drake sweep --set`` → (path, value); VALUE is read as YAML."""
    key, sep, value = text.partition("=")
    if not sep or not key.strip():
        raise ScenarioError(f"--set {text!r}: expected PATH=VALUE, e.g. task.dmp.num_basis=80")
    data = yaml_load_data(strict_yaml_text(f"value: {value}\n", f"--set {key.strip()}"))
    return key.strip(), data["value"]


def _only_pattern(path, only: str | None) -> re.Pattern | None:
    if only is None:
        return None
    try:
        return re.compile(only)
    except re.error as e:
        _fail(path, f"--only {only!r} is not a regular expression: {e}")
