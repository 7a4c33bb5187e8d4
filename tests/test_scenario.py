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


#: A wiping task whose surface normal the robot estimates.
W = "task: {force_controlled_axis: z, surface_normal: {mode: estimated}}\n"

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
    (
        "segments: [{start: 0, pattern: {shape: fourier, fourier_u: [0.01]}}]",
        "segments[0].pattern.fourier_u",
    ),
    ("segments: [{start: 0}, {start: 0}]", "segments[1].start"),
    ("duration: 10\nsegments: [{start: 20}]", "segments[0].start"),
    ("segments: [{start: 0, release: {rule: maybe}}]", "segments[0].release.rule"),
    ("segments: [{start: 0, release: {level: 2}}]", "segments[0].release.level"),
    (
        "task: {learned_axes: [z]}\nsegments: [{start: 0, pattern: {plane: xy}}]",
        "segments[0].pattern.plane",
    ),
    ("duration: !!python/object/apply:os.system ['true']", "duration"),
    # A value of the wrong kind is named by its field (the schema walk before typed loading).
    ("segments: [{start: 0, pattern: {center: 3}}]", "segments[0].pattern.center"),
    ("table: {normal: 1}", "table.normal"),
    ("task: {learned_axes: x}", "task.learned_axes"),
    ("duration: abc", "duration"),
    ("segments: {start: 0}", "segments"),
    ("task: {dmp: {num_basis: 1e9}}", "task.dmp.num_basis"),
    ("task: {force_controlled_axis: 3}", "task.force_controlled_axis"),
    ("segments: [{start: 0, release: {rule: true}}]", "segments[0].release.rule"),
    ("table: !!python/object:os.system {a: 1}", "table"),
    ("task: {tank: {initial_energy: 20}}", "task.tank.initial_energy"),
    ("task: {tank: {band: 6}}", "task.tank.band"),
    ("task: {oscillators: {min_frequency: 5, max_frequency: 4}}", "task.oscillators.max_frequency"),
    ("task: {force_controlled_axis: z}", "task.force_controlled_axis"),
    ("table: {drops: [{start: 1}]}", "table.drops"),
    ("duration: 1e400", "duration"),
    # The faults block (pa_drake.robot.sensor_faults).
    ("faults: 1", "faults"),
    ("faults: {spike: 1}", "faults.spike"),
    ("faults: {bias: {force: [1, 2]}}", "faults.bias.force"),
    ("faults: {bias: {force: [1, 2, .inf]}}", "faults.bias.force"),
    ("faults: {noise: {rms: -1}}", "faults.noise.rms"),
    ("faults: {noise: {seed: 1.5}}", "faults.noise.seed"),
    ("faults: {dropout: {duration: 0}}", "faults.dropout.duration"),
    ("faults: {dropout: {start: -1}}", "faults.dropout.start"),
    ("faults: {nan_at: 3}", "faults.nan_at"),
    ("faults: {nan_at: [.nan]}", "faults.nan_at[0]"),
    ("duration: 10\nfaults: {nan_at: [12]}", "faults.nan_at[0]"),
    # A surface of unknown or changing orientation.
    ("task: {force_controlled_axis: z}\ntable: {normal: [0, 0, -1]}", "table.normal"),
    ("task: {force_controlled_axis: z}\ntable: {normal: [1, 0, 0.9]}", "table.normal"),
    ("task: {surface_normal: {mode: guessed}}", "task.surface_normal.mode"),
    ("task: {surface_normal: {mode: estimated}}", "task.surface_normal.mode"),
    ("task: {surface_normal: {motion_memory: 0}}", "task.surface_normal.motion_memory"),
    (W + "table: {tilts: [{angle: 50}]}", "table.tilts[0].angle"),
    (W + "table: {tilts: [{axis: z}]}", "table.tilts[0].axis"),
    (W + "table: {tilts: [{duration: 0}]}", "table.tilts[0].duration"),
    (W + "table: {tilts: [{start: 20}, {start: 20.2}]}", "table.tilts[1].start"),
    (
        W + "table: {tilts: [{start: 20, angle: 30}, {start: 21, angle: 30}]}",
        "table.tilts[1].angle",
    ),
    (W + "table: {tilts: [{}], drops: [{}]}", "table.tilts"),
    ("task: {force_controlled_axis: z}\ntable: {tilts: [{}]}", "task.surface_normal.mode"),
    ("table: {tilts: [{}]}", "table.tilts"),
    (
        "task: {force_controlled_axis: z, learned_axes: [x], surface_normal: {mode: estimated}}\n"
        "table: {height: 0.19}",
        "task.learned_axes",
    ),
    ("segments: [{start: 0, pattern: {plane: surface}}]", "segments[0].pattern.plane"),
]


@pytest.mark.parametrize("text,field", BAD)
def test_bad_input_names_file_and_field(text, field):
    with pytest.raises(ScenarioError) as e:
        load_scenario_text(text, "bad.yaml")
    msg = str(e.value)
    assert msg.startswith("bad.yaml:"), msg
    assert field.split(".")[-1].split("[")[0] in msg, msg


@pytest.mark.parametrize("text,field", [b for b in BAD if "." in b[1] or "[" in b[1]])
def test_bad_input_names_the_full_path(text, field):
    """Nested fields are named by their whole path (e.g. segments[0].pattern.center)."""
    with pytest.raises(ScenarioError) as e:
        load_scenario_text(text, "bad.yaml")
    assert field in str(e.value), str(e.value)


@pytest.mark.parametrize(
    "text,message",
    [
        ("", "empty"),
        ("duration: [1", "not valid YAML"),
        ("- 1\n- 2", "root must be a mapping"),
        ("!!python/object/apply:os.system ['touch /tmp/pa_drake_pwned']", "tags are not allowed"),
    ],
)
def test_malformed_files_fail_clearly(text, message, tmp_path):
    path = tmp_path / "bad.yaml"
    path.write_text(text)
    with pytest.raises(ScenarioError, match=message):
        load_scenario(path)
    assert not Path("/tmp/pa_drake_pwned").exists()


def test_faults_block_loads():
    s = load_scenario_text("""
duration: 30
faults:
  bias: {force: [5, 0, 0], start: 10, duration: 3}
  noise: {rms: 2.0, start: 14}
  dropout: {start: 20, duration: 0.5}
  nan_at: [23.0]
""")
    f = s.faults
    assert f.bias.force == [5.0, 0.0, 0.0] and f.noise.rms == 2.0 and f.noise.start == 14.0
    assert f.dropout.duration == 0.5 and f.nan_at == [23.0]
    assert load_scenario_text("duration: 30").faults is None


def test_missing_file(tmp_path):
    with pytest.raises(ScenarioError, match="no such scenario file"):
        load_scenario(tmp_path / "nope.yaml")
