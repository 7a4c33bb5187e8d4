"""A subset of the generalisation suite (sims/sweeps/generalization.yaml) held to its floors.

Twelve runs across the six families, run as ``pa-drake sweep --only ... --set ...`` runs them,
with the forms of the learning laws that generalise best today (:data:`PROFILE`, docs/design.md
§8). Each run must meet every floor of :func:`pa_drake.metrics.floors_missed`. A run known to miss
one is a strict expected failure whose reason is its measured cause (docs/results.md): the test
fails the day it starts to pass, and the tables must then be updated.
"""

from pathlib import Path

import pytest

from pa_drake.sweep import load_sweep, run_study

SUITE = Path(__file__).resolve().parents[1] / "sims" / "sweeps" / "generalization.yaml"

#: The options the subset runs with (``--set`` of docs/results.md).
PROFILE = {
    "task.role_allocation.rise_gate": "lock",
    "task.oscillators.basic_frequency": "harmonic",
    "task.oscillators.centre_window": "locked",
}

#: Run id prefix → None (meets every floor) or the measured reason it does not.
SUBSET = {
    "0006": None,  # 1: circle 4 cm at 2.4 rad/s
    "0025": None,  # 1: circle in the xz plane at 3 rad/s
    "0031": None,  # 1: ellipse in the yz plane at 3 rad/s
    "0053": None,  # 4: the task moved 5 cm, 1.8 rad/s
    "0093": None,  # 6: wiping a 10 cm circle at 2.4 rad/s
    "0003": "1 cm circle at 4 rad/s: after the 5 cm approach ω_x falls to 0.6-0.8 rad/s and "
    "never locks on; the lock gate keeps κ at 0 (Ω 0.78 rad/s)",
    "0033": "2nd harmonic 20 % at 2 rad/s: Ω 1.81 rad/s (9.6 % low), κ never reaches 0.99",
    "0034": "2nd harmonic 40 % at 1 rad/s: Ω 0.94 rad/s (6.1 % low), κ never reaches 0.99",
    "0045": "2:3 Lissajous 4 cm, Ω = 1 rad/s: Ω 1.07 (7.1 % high), κ ≥ 0.99 after 35.8 s > 25.1 s",
    "0059": "the task moved 15 cm: Ω right (1.782 rad/s) but κ ≥ 0.99 only after 28.7 s > 20 s",
    "0087": "rhythm 10 %, amplitude 15 %, tremor 2 mm: Ω 1.64 against 2.4 rad/s",
    "0089": "the centre drifting 1 cm with 5 % rhythm jitter: Ω right (2.422 rad/s) but κ ≥ 0.99 "
    "only after 31.9 s > 20 s",
}


@pytest.fixture(scope="module")
def results(tmp_path_factory):
    study = load_sweep(SUITE, only="^(" + "|".join(SUBSET) + ")-", settings=PROFILE)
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
