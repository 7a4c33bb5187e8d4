"""Wiping a surface whose orientation the robot does not know, in closed loop: the table of
``sims/wiping_tilted.yaml`` (20° about x), the robot starting from its guess z and following its
estimate of the normal (pa_drake.robot.surface_normal), held to the floors of the issue: the
normal within 2° of the truth within 3 s of the first contact and within 2° after that; while
the robot wipes alone the normal force 10 ± 0.5 N with an RMS error < 1.5 N, κ ≥ 0.95, the
contact never lost, the path RMS in the surface's plane < 5 mm. 24 s simulated (≈ 45 s of CPU):
the run to the release (≈ 18 s) and 6 s of wiping alone.
"""

import dataclasses
from pathlib import Path

import numpy as np
import pytest

from pa_drake.diagram import tool_pose_at
from pa_drake.metrics import check_wiping_floors, run_metrics, true_normals
from pa_drake.run import simulate
from pa_drake.scenario import load_scenario

SIMS = Path(__file__).resolve().parents[1] / "sims"


@pytest.fixture(scope="module")
def tilted_run():
    scenario = dataclasses.replace(load_scenario(SIMS / "wiping_tilted.yaml"), duration=24.0)
    sim, signals, wall = simulate(scenario, progress=False)
    return scenario, signals, run_metrics(scenario, signals, wall), sim


@pytest.mark.slow
def test_the_normal_of_a_20_degree_table_is_found_and_held(tilted_run):
    _, _, m, _ = tilted_run
    assert m["contact_time"] is not None
    assert m["normal_convergence_time"] is not None
    assert m["normal_error_max_deg"] <= 2.0
    assert m["normal_error_deg"] <= 2.0


@pytest.mark.slow
def test_the_normal_is_found_within_3_s_of_the_first_contact(tilted_run):
    assert tilted_run[2]["normal_convergence_time"] <= 3.0


@pytest.mark.slow
def test_the_robot_wipes_the_tilted_table_alone_within_the_floors(tilted_run):
    m = tilted_run[2]
    assert m["autonomous_time"] >= 5.0
    assert check_wiping_floors(m) == []  # 10 ± 0.5 N, RMS < 1.5 N, contact kept, κ ≥ 0.95
    assert m["autonomous_path_rms"] < 0.005
    assert m["floors_missed"] == []
    assert not m["safety_events"]


@pytest.mark.slow
def test_the_sponge_is_turned_flat_on_the_tilted_surface(tilted_run):
    """At the home pose the tool's z axis points down (−z); wiping alone it points into the
    tilted surface, −n, within 3°."""
    scenario, signals, _, sim = tilted_run
    n = true_normals(scenario, signals)[-1]
    alone = signals["time"] >= signals["time"][-1] - 4.0
    for x in signals["robot_state"][alone][::100]:
        axis = tool_pose_at(sim.world, x[:7]).rotation().matrix()[:, 2]
        assert float(axis @ -n) > np.cos(np.radians(3.0))
