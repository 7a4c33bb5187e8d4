"""Wiping tables of unknown orientation: sims/wiping_tilted.yaml with the table tilted by 10°,
20° and 30° about world x and about world y, the robot estimating the normal.

Each case runs the whole diagram (pa_drake.run.simulate) on the scenario with ``table.normal``
replaced: R_x(θ) z about x, R_y(−θ) z about y (the side away from the arm rises; the table's
contact geometry is a half-space, which tilted the other way would reach the arm's base). Prints
a markdown table of the floors' figures (pa_drake.metrics): the normal estimate's convergence
time after the first contact, its largest error after that and its final error, the normal
force's mean and RMS error and the smallest κ while the robot wipes alone, whether the contact
was lost, the path RMS alone in the surface's plane, and the floors missed.

Usage: ``PYTHONPATH=. .venv/bin/python benchmarks/tilted_tables.py [--angles 10 20 30]
[--axes x y] [--shape ellipse|circle|line] [--profile paper|general] [--set PATH=VALUE]``
(one run after the other, ≈ 1 min of CPU each; ``--profile``/``--set`` as on ``pa-drake run``).
"""

import argparse
import dataclasses
from pathlib import Path

from pa_drake.cli import add_settings_options, settings_from_args
from pa_drake.metrics import check_wiping_floors, run_metrics
from pa_drake.run import simulate
from pa_drake.scenario import ScenarioError, hinge_normal, load_scenario, validate_scenario
from pa_drake.sweep.spec import scenario_with_settings

SCENARIO = Path(__file__).resolve().parents[1] / "sims" / "wiping_tilted.yaml"


def tilted(angle_deg: float, axis: str, shape: str = "ellipse"):
    """sims/wiping_tilted.yaml with its table tilted by ``angle_deg`` about ``axis``; ``shape``
    'line' draws a straight stroke of ±6 cm along the surface's x image instead of the ellipse
    (the floor on the convergence is then 6 s), 'circle' a circle of 4 cm radius."""
    s = load_scenario(SCENARIO)
    if shape != "ellipse":
        segment = s.segments[0]
        size = [0.04, 0.04] if shape == "circle" else segment.pattern.size
        pattern = dataclasses.replace(segment.pattern, shape=shape, size=size)
        s.segments = [dataclasses.replace(segment, pattern=pattern)]
    normal = (
        hinge_normal([0.0, 0.0, 1.0], angle_deg, 0.0)
        if axis == "x"
        else hinge_normal([0.0, 0.0, 1.0], 0.0, -angle_deg)
    )
    s.table = dataclasses.replace(s.table, normal=normal)
    return validate_scenario(s, f"{SCENARIO.name} tilted {angle_deg:g}° about {axis}")


def with_settings(scenario, settings: dict):
    """``scenario`` with the dotted ``settings`` of --profile/--set (unchanged when empty)."""
    if not settings:
        return scenario
    return scenario_with_settings(scenario, settings, f"{SCENARIO.name} (--profile/--set)")[0]


def _f(x, scale=1.0, digits=2):
    return "—" if x is None else f"{x * scale:.{digits}f}"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--angles", type=float, nargs="+", default=[10.0, 20.0, 30.0])
    parser.add_argument("--axes", nargs="+", default=["x", "y"], choices=["x", "y"])
    parser.add_argument("--shape", default="ellipse", choices=["ellipse", "circle", "line"])
    add_settings_options(parser, "every run")
    args = parser.parse_args()
    try:  # a bad --profile/--set is one line, before anything runs
        settings = settings_from_args(args)
        runs = [
            (axis, angle, with_settings(tilted(angle, axis, args.shape), settings))
            for axis in args.axes
            for angle in args.angles
        ]
    except ScenarioError as e:
        parser.error(str(e))
    print(
        "| tilt | normal within 2° for good after contact [s] | largest error after [°] "
        "| final [°] | force mean [N] | force RMS error [N] | min κ alone | contact lost "
        "| path RMS alone [mm] | floors missed |"
    )
    print("|---|---|---|---|---|---|---|---|---|---|")
    for axis, angle, scenario in runs:
        _, signals, wall = simulate(scenario, progress=False)
        m = run_metrics(scenario, signals, wall)
        missed = m["floors_missed"] + [
            f for f in check_wiping_floors(m) if not f.startswith("normal force mean")
        ]
        print(
            f"| {angle:g}° about {axis} | {_f(m['normal_convergence_time'])} "
            f"| {_f(m['normal_error_max_deg'])} | {_f(m['normal_error_deg'])} "
            f"| {_f(m['normal_force_mean'], 1, 3)} | {_f(m['normal_force_rms_error'], 1, 3)} "
            f"| {_f(m['min_automation_after_release'], 1, 3)} | {m['contact_lost']} "
            f"| {_f(m['autonomous_path_rms'], 1e3)} | {'; '.join(missed) or 'none'} |",
            flush=True,
        )


if __name__ == "__main__":
    main()
