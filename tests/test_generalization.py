"""A subset of the generalisation suite (sims/sweeps/generalization.yaml) held to its floors.

Twelve runs across the six families, run as ``pa-drake sweep --only ... --set ...`` runs them,
with the forms of the learning laws that generalise best today
(:data:`pa_drake.scenario.GENERALIZATION_OPTIONS`, docs/design.md §8). Each run must meet every
floor of :func:`pa_drake.metrics.floors_missed`. A run known to miss one is a strict expected
failure whose reason is its measured cause (docs/results.md): the test fails the day it starts to
pass, and the tables must then be updated.
"""

from pathlib import Path

import pytest

from pa_drake.scenario import GENERALIZATION_OPTIONS
from pa_drake.sweep import load_sweep, run_study

SUITE = Path(__file__).resolve().parents[1] / "sims" / "sweeps" / "generalization.yaml"

#: Run id prefix → None (meets every floor) or the measured reason it does not.
SUBSET = {
    "0003": None,  # 1: circle 1 cm at 4 rad/s (the frequency seed after the approach)
    "0006": None,  # 1: circle 4 cm at 2.4 rad/s
    "0016": None,  # 1: ellipse 6 x 3 cm at 0.8 rad/s
    "0024": None,  # 1: circle in the xz plane at 1 rad/s
    "0033": None,  # 2: 2nd harmonic 20 % at 2 rad/s (M = 3 once at the coordinate's period)
    "0053": None,  # 4: the task moved 5 cm, 1.8 rad/s
    "0059": None,  # 4: the task moved 15 cm, 1.8 rad/s
    "0083": None,  # 5: a 2 mm tremor (the low-pass on F_h)
    "0093": None,  # 6: wiping a 10 cm circle at 2.4 rad/s
    "0034": "2nd harmonic 40 % at 1 rad/s: Ω 0.991 rad/s, κ never reaches 0.99",
    "0045": "2:3 Lissajous 4 cm, Ω = 1 rad/s: Ω 0.968 (3.2 % low), κ ≥ 0.99 after 26.6 s > 25.1 s",
    "0087": "rhythm 10 %, amplitude 15 %, tremor 2 mm: Ω 2.229 rad/s, 9.0 % off the person's "
    "rhythm, κ never reaches 0.99",
}


@pytest.fixture(scope="module")
def results(tmp_path_factory):
    study = load_sweep(SUITE, only="^(" + "|".join(SUBSET) + ")-", settings=GENERALIZATION_OPTIONS)
    assert len(study.runs) == len(SUBSET)
    outcome = run_study(study, tmp_path_factory.mktemp("generalization"), workers=2, progress=False)
    return {rid[:4]: r for rid, r in outcome.results.items()}


@pytest.mark.parametrize(
    "prefix",
    [
        pytest.param(p, marks=pytest.mark.xfail(strict=True, reason=why)) if why else p
        for p, why in SUBSET.items()
    ],
)
def test_the_run_meets_every_floor(results, prefix):
    result = results[prefix]
    assert result["status"] == "ok", result.get("error")
    assert result["metrics"]["floors_missed"] == []
