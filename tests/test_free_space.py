"""Closed loop in free space (paper §3.1): a simulated person teaches a circle, the arm takes
over and runs alone, then the person intervenes with a new task.

Runs ``sims/free_space_short.yaml`` (45 s simulated: one demonstration, release, one
intervention) and checks the floors of the free-space experiment that fit in it.
"""

from pathlib import Path

import numpy as np
import pytest

from pa_drake.metrics import FREE_SPACE_FLOORS as FLOORS
from pa_drake.metrics import run_metrics
from pa_drake.run import simulate
from pa_drake.scenario import load_scenario

SCENARIO = Path(__file__).resolve().parents[1] / "sims" / "free_space_short.yaml"


@pytest.fixture(scope="module")
def run():
    scenario = load_scenario(SCENARIO)
    assert scenario.duration <= 45.0
    _, signals, wall = simulate(scenario, progress=False)
    return scenario, signals, run_metrics(scenario, signals, wall)


def test_first_demonstration_is_learned_and_automated(run):
    _scenario, _, metrics = run
    first = metrics["segments"][0]
    assert first["frequency_error"] <= FLOORS["frequency_error"], first
    assert first["time_to_automation"] <= FLOORS["time_to_automation"], first


def test_the_arm_runs_alone_after_release(run):
    _, _, metrics = run
    first = metrics["segments"][0]
    assert first["release_time"] is not None, first
    assert first["autonomous_duration"] >= FLOORS["autonomous_duration"], first
    assert first["autonomous_path_rms"] <= FLOORS["circle_path_rms"], first
    assert first["frequency_drift"] <= FLOORS["frequency_drift"], first
    assert first["min_automation_after_release"] >= 0.99, first


def test_an_intervention_takes_the_lead_back(run):
    _, _, metrics = run
    second = metrics["segments"][1]
    assert second["time_to_yield"] is not None
    assert second["time_to_yield"] <= FLOORS["time_to_yield"], second


def test_z_is_held_and_the_tank_stays_in_bounds(run):
    scenario, _signals, metrics = run
    assert metrics["max_z_deviation"] <= FLOORS["max_z_deviation"]
    capacity = scenario.task.tank.capacity
    assert 0.0 <= metrics["tank_min"] and metrics["tank_max"] <= capacity
    assert metrics["fallback_steps"] == 0


def test_the_estimated_operator_force_is_what_the_person_applied(run):
    """F_h comes from joint torques only; in free space it must match the person's force."""
    _, signals, _ = run
    err = signals["external_force"] - signals["hand_force"]
    # The estimate trails the applied force by the 30 Hz filter and one control period.
    assert np.sqrt(np.mean(np.sum(err**2, axis=1))) < 0.5
