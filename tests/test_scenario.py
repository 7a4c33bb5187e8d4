"""Scenario files: typed loading, and every kind of bad input rejected with the field named."""

from pathlib import Path

import pytest

from pa_drake.scenario import ScenarioError, load_scenario, load_scenario_text

SIMS = Path(__file__).resolve().parents[1] / "sims"


@pytest.mark.parametrize("name", sorted(p.name for p in SIMS.glob("*.yaml")))
def test_shipped_scenarios_load(name):
    s = load_scenario(SIMS / name)
    assert s.duration > 0 and s.segments


def test_overrides_reach_the_parameters():
    s = load_scenario_text("""
duration: 60.0
task:
  learned_axes: [x, y]
  dmp: {num_basis: 60, forgetting: 0.9999}
  role_allocation: {lambda_2: 12.0}
segments:
  - start: 0.0
    pattern: {shape: figure8, frequency: 1.1, size: [0.08, 0.05]}
  - start: 30.0
    pattern: {shape: circle, frequency: 2.4}
    release: {rule: time, after: 5.0}
""")
    assert s.task.dmp.num_basis == 60 and s.task.dmp.forgetting == 0.9999
    assert s.task.role_allocation.lambda_2 == 12.0
    assert s.task.oscillators.coupling == 50.0  # untouched default (Table 1)
    assert s.segments[1].release.rule == "time"


BAD = [
    ("duration: -1", "duration"),
    ("foo: 1", "foo"),
    ("task: {dmp: {num_basis: 0}}", "task.dmp.num_basis"),
    ("task: {dmp: {num_basis: 2.5}}", "num_basis"),
    ("task: {dmp: {forgetting: 1.5}}", "task.dmp.forgetting"),
    ("task: {role_allocation: {k_max: 0}}", "task.role_allocation.k_max"),
    ("task: {learned_axes: [x, x]}", "task.learned_axes"),
    ("task: {learned_axes: [w]}", "task.learned_axes"),
    ("task: {time_step: 0.05}", "task.time_step"),
    ("task: {oscillators: {gating: sometimes}}", "task.oscillators.gating"),
    ("task: {home_joint_positions_deg: [0, 0, 0]}", "task.home_joint_positions_deg"),
    ("operator: {stiffness: .nan}", "operator.stiffness"),
    ("segments: []", "segments"),
    ("segments: [{start: 0, pattern: {frequency: -2}}]", "segments[0].pattern.frequency"),
    ("segments: [{start: 0, pattern: {shape: star}}]", "segments[0].pattern.shape"),
    ("segments: [{start: 0, pattern: {size: [0.05]}}]", "segments[0].pattern.size"),
    ("segments: [{start: 0, pattern: {shape: fourier, fourier_u: [0.01]}}]",
     "segments[0].pattern.fourier_u"),
    ("segments: [{start: 0}, {start: 0}]", "segments[1].start"),
    ("duration: 10\nsegments: [{start: 20}]", "segments[0].start"),
    ("segments: [{start: 0, release: {rule: maybe}}]", "segments[0].release.rule"),
    ("segments: [{start: 0, release: {level: 2}}]", "segments[0].release.level"),
    ("task: {learned_axes: [z]}\nsegments: [{start: 0, pattern: {plane: xy}}]",
     "segments[0].pattern.plane"),
    ("duration: !!python/object/apply:os.system ['true']", "duration"),
]


@pytest.mark.parametrize("text,field", BAD)
def test_bad_input_names_file_and_field(text, field):
    with pytest.raises(ScenarioError) as e:
        load_scenario_text(text, "bad.yaml")
    msg = str(e.value)
    assert msg.startswith("bad.yaml:"), msg
    assert field.split(".")[-1].split("[")[0] in msg, msg


def test_missing_file(tmp_path):
    with pytest.raises(ScenarioError, match="no such scenario file"):
        load_scenario(tmp_path / "nope.yaml")
