"""Inputs that cannot work are refused before simulating, with one line: file, field, reason.

Each case is a row of docs/robustness.md's table "Inputs that cannot work" and goes through the
command line: ``pa-drake run bad.yaml --out OUT`` must exit 2, print exactly one line on stderr
that names the file and the field, and leave no output folder behind.
"""

import re
from pathlib import Path

import pytest

from pa_drake.cli import main
from pa_drake.feasibility import check_feasible, loop_figures
from pa_drake.params import ImpedanceParams
from pa_drake.robot.plant import HOME_Q, add_arm_world
from pa_drake.scenario import OperatorParams, load_scenario_text

SEG = "segments:\n  - start: 0\n"


def _seg(pattern):
    return f"segments:\n  - start: 0\n    pattern: {pattern}\n"


#: (id, file contents, text the one-line message must contain)
CASES = [
    (
        "centre_out_of_reach",
        "duration: 5\n" + _seg("{center: [2.5, 0.0, 0.30]}"),
        "segments[0].pattern.center = [2.5, 0.0, 0.3] is out of range: the curve reaches",
    ),
    (
        "centre_at_the_base",
        "duration: 5\n" + _seg("{center: [0.05, 0.0, 0.30]}"),
        "segments[0].pattern.center = [0.05, 0.0, 0.3] is out of range",
    ),
    (
        "pattern_too_fast",
        "duration: 5\n" + _seg("{size: [0.1, 0.1], frequency: 20}"),
        "segments[0].pattern.frequency = 20.0 is out of range: the intended curve's peak speed is "
        "2.00 m/s",
    ),
    (
        "k_rot_unstable",
        "duration: 5\ntask: {impedance: {k_rot: 1.0e+4}}\n" + SEG,
        "task.impedance.k_rot = 10000.0 is out of range: the sampled control loop (S1)",
    ),
    (
        "d_p_unstable",
        "duration: 5\ntask: {impedance: {d_p: 1.0e+4}}\n" + SEG,
        "task.impedance.d_p = 10000.0 is out of range: the sampled control loop (S1)",
    ),
    (
        "time_step_unstable",
        "duration: 5\ntask: {time_step: 0.005}\n" + SEG,
        "task.time_step = 0.005 is out of range: the sampled control loop (S1)",
    ),
    (
        "operator_stiffness_unstable",
        "duration: 5\noperator: {stiffness: 1e9}\n" + SEG,
        "operator.stiffness = 1000000000.0 is out of range: the sampled control loop (S1)",
    ),
    (
        "table_above_the_tool",
        "duration: 5\ntable: {height: 0.5}\n" + SEG,
        "table.height = 0.5 is out of range: the tool tip at the home pose is 297.7 mm below the "
        "table top",
    ),
    (
        "table_under_the_persons_pull",
        "duration: 5\ntable: {height: 0.19}\n" + _seg("{center: [0.55, 0.0, 0.1]}"),
        "segments[0].pattern.center = [0.55, 0.0, 0.1] is out of range: the curve passes 11.7 mm "
        "into the table (held axes at the home pose, moved 24.0 mm by the person's pull",
    ),
    (
        "wiping_table_out_of_reach",
        "duration: 5\ntask: {force_controlled_axis: z}\ntable: {height: 0.1}\n"
        + _seg("{shape: ellipse, center: [0.55, 0.0, 0.1], size: [0.06, 0.03]}"),
        "table.height = 0.1 is out of range: the tool tip at the home pose is 102.3 mm above the "
        "surface; for force-controlled wiping",
    ),
    (
        "centre_off_a_held_axis",
        "duration: 5\ntask: {learned_axes: [y, z]}\n"
        + _seg(
            "{shape: ellipse, plane: yz, center: [0.50, 0.0, 0.202], size: [0.05, 0.025], "
            "frequency: 3.0}"
        ),
        "segments[0].pattern.center = [0.5, 0.0, 0.202] is out of range: the centre is 49.4 mm "
        "from where the robot holds x (0.549 m, x is not in task.learned_axes): the person would "
        "pull the held axis with 35.3 N",
    ),
    (
        "wiping_set_point_unreachable",
        "duration: 5\ntask: {force_controlled_axis: z,"
        " force_control: {set_point: 500, ramp_time: 0}}"
        "\ntable: {height: 0.19}\n"
        + _seg("{shape: ellipse, center: [0.55, 0.0, 0.184], size: [0.06, 0.03]}"),
        "task.force_control.set_point = 500.0 is out of range: must be < max_force = 30.0",
    ),
    (
        "wiping_set_point_crushes_the_sponge",
        "duration: 5\ntask: {force_controlled_axis: z,"
        " force_control: {set_point: 29, ramp_time: 0}}"
        "\ntable: {height: 0.19}\n"
        + _seg("{shape: ellipse, center: [0.55, 0.0, 0.184], size: [0.06, 0.03]}"),
        "task.force_control.set_point = 29.0 is out of range: held at the set-point the sponge "
        "would be compressed by 13.6 mm, 91% of its 15 mm core",
    ),
    (
        "learning_rate_diverges",
        "duration: 5\ntask: {oscillators: {learning_rate: 1e4}}\n" + SEG,
        "task.oscillators.learning_rate = 10000.0 is out of range: the learning step",
    ),
    (
        "duplicate_key",
        "duration: 5\nduration: 6\n" + SEG,
        "duration is given twice (lines 1 and 2)",
    ),
    (
        "duplicate_nested_key",
        "task: {time_step: 0.001, time_step: 0.002}\n" + SEG,
        "task.time_step is given twice",
    ),
    ("octal", "duration: 010\n" + SEG, "duration = 010 is invalid: a leading zero"),
    ("octal_0o", "duration: 0o10\n" + SEG, "duration = 0o10 is invalid: octal numbers"),
    ("sexagesimal", "duration: 1:30\n" + SEG, "duration = 1:30 is invalid: a sexagesimal"),
    (
        "huge_duration",
        "duration: 1.0e+308\n" + SEG,
        "duration = 1e+308 is out of range: must be <= 1800 s",
    ),
    (
        "too_many_segments",
        "duration: 100\nsegments:\n" + "".join(f"  - start: {i}\n" for i in range(10000)),
        "segments is invalid: more than 20 segments, at most 20",
    ),
    (
        "max_stiffness_overflows",
        "duration: 5\ntask: {impedance: {max_stiffness: 1.0e+308}}\n" + SEG,
        "task.impedance.max_stiffness = 1e+308 is out of range: the sampled control loop (S1)",
    ),
    (
        "k_null_unstable",
        "duration: 5\ntask: {impedance: {k_null: 1.0e+6}}\n" + SEG,
        "task.impedance.k_null = 1000000.0 is out of range: the sampled control loop (S1)",
    ),
    (
        "fallback_damping_unstable",
        "duration: 5\ntask: {impedance: {fallback_damping_rate: 300}}\n" + SEG,
        "task.impedance.fallback_damping_rate = 300.0 is out of range: the safe fallback's "
        "damping (S2)",
    ),
    (
        "dmp_alpha_y_diverges",
        "duration: 5\ntask: {dmp: {alpha_y: 1.0e+7}}\n" + SEG,
        "task.dmp.alpha_y = 10000000.0 is out of range: the DMP's integration step (S3) diverges",
    ),
    (
        "dmp_max_frequency_diverges",
        "duration: 5\ntask: {oscillators: {max_frequency: 1.0e+7}}\n" + SEG,
        "task.oscillators.max_frequency = 10000000.0 is out of range: the DMP's integration step "
        "(S3) diverges",
    ),
    (
        "dmp_amplitude_too_large",
        "duration: 5\ntask: {dmp: {amplitude: 1.0e+7}}\n" + SEG,
        "task.dmp.amplitude = 10000000.0 is out of range: the DMP reproduces each curve scaled "
        "by its amplitude r (eq. 12)",
    ),
    (
        "joint_speed_figure8",
        "duration: 5\n"
        + _seg(
            "{shape: figure8, center: [0.5, 0.0, 0.2], size: [0.0528, 0.0499], frequency: 5.71}"
        ),
        "segments[0].pattern.frequency = 5.71 is out of range: following the intended curve "
        "needs joint A3 at 87% of its speed limit",
    ),
    (
        "joint_speed_edge_of_reach",
        "duration: 5\n"
        + _seg(
            "{shape: figure8, center: [0.6763, -0.0968, 0.2], size: [0.066, 0.0246], "
            "frequency: 3.701}"
        ),
        "segments[0].pattern.frequency = 3.701 is out of range: following the intended curve "
        "needs joint A4 at 64% of its speed limit",
    ),
]


def _run_cli(tmp_path, content, capsys):
    path = tmp_path / "bad.yaml"
    if isinstance(content, bytes):
        path.write_bytes(content)
    else:
        path.write_text(content)
    out = tmp_path / "out"
    code = main(["run", str(path), "--out", str(out), "--quiet"])
    err = capsys.readouterr().err
    return code, err, out


@pytest.mark.parametrize("content,expected", [pytest.param(c, e, id=i) for i, c, e in CASES])
def test_refused_before_simulating_with_one_line(tmp_path, capsys, content, expected):
    code, err, out = _run_cli(tmp_path, content, capsys)
    assert code == 2
    lines = err.strip().splitlines()
    assert len(lines) == 1, err
    assert lines[0].startswith(f"error: {tmp_path / 'bad.yaml'}: "), lines[0]
    assert expected in lines[0], lines[0]
    assert not out.exists()  # nothing created: refused before anything


def test_a_file_that_is_not_utf8_gets_a_message(tmp_path, capsys):
    code, err, _ = _run_cli(tmp_path, b"duration: 5\xff\nsegments:\n  - start: 0\n", capsys)
    assert code == 2
    assert err.strip().endswith(
        "not UTF-8 text (byte 0xff at offset 11): a scenario is a YAML text file, save it as UTF-8"
    )


@pytest.mark.parametrize(
    "text,value", [("1e-3", 1e-3), ("1.5e3", 1500.0), ("2E1", 20.0), ("1.0e+2", 100.0), (".5", 0.5)]
)
def test_yaml_1_2_numbers_are_numbers(text, value):
    scenario = load_scenario_text(f"duration: {text}\n" + SEG.replace("start: 0", "start: 0"))
    assert scenario.duration == pytest.approx(value)


def test_a_quoted_leading_zero_is_a_string_not_a_number():
    with pytest.raises(ValueError, match=r"duration = '010' is invalid: must be a number"):
        load_scenario_text("duration: '010'\n" + SEG)


def test_the_sampled_loop_is_stable_at_the_defaults_and_the_bound_is_where_simulation_breaks():
    """(S1) at HOME_Q: the defaults are inside (spectral radius < 1); d_p = 500 passes and
    d_p = 2000 does not, as in simulation (tests/test_safety.py runs 2000 and trips)."""
    from pydrake.systems.framework import DiagramBuilder

    world = add_arm_world(DiagramBuilder())
    fig = loop_figures(world, HOME_Q, 1e-3, ImpedanceParams(), OperatorParams())
    assert fig["spectral_radius"] < 1.0 and fig["damping_rate"] < 2.0
    assert (
        loop_figures(world, HOME_Q, 1e-3, ImpedanceParams(d_p=500.0), OperatorParams())[
            "spectral_radius"
        ]
        < 1.0
    )
    assert (
        loop_figures(world, HOME_Q, 1e-3, ImpedanceParams(d_p=2000.0), OperatorParams())[
            "spectral_radius"
        ]
        > 1.0
    )
    # The damper alone: q̇⁺ = (1 − ρ_d) q̇, so the damping rate is linear in d and dt.
    doubled = loop_figures(world, HOME_Q, 2e-3, ImpedanceParams(), OperatorParams())
    assert doubled["damping_rate"] == pytest.approx(2 * fig["damping_rate"])


def test_the_shipped_scenarios_are_feasible():
    for path in sorted(Path("sims").glob("*.yaml")):
        from pa_drake.scenario import load_scenario

        check_feasible(load_scenario(path), str(path))


def test_the_reach_is_the_elbow_triangle_of_the_fact_sheet():
    from pydrake.systems.framework import DiagramBuilder

    from pa_drake.feasibility import arm_geometry

    geo = arm_geometry(add_arm_world(DiagramBuilder()), HOME_Q)
    assert geo.upper_arm == pytest.approx(0.40, abs=1e-6)
    assert geo.forearm == pytest.approx(0.39, abs=1e-6)
    d_min, d_max = geo.reach()
    # A4 at its 120° limit: d² = a² + b² − ab; the 30° bend: d² = a² + b² + √3 ab.
    assert d_min == pytest.approx((0.16 + 0.1521 - 0.156) ** 0.5)
    assert d_max == pytest.approx((0.16 + 0.1521 + 3**0.5 * 0.156) ** 0.5)
    # The home pose itself is inside.
    d_home = float(((geo.tip + geo.wrist_from_tip - geo.shoulder) ** 2).sum() ** 0.5)
    assert d_min < d_home < d_max


def test_docs_table_lists_every_case():
    doc = Path("docs/robustness.md").read_text()
    section = doc.split("### Inputs that cannot work", 1)[1]
    for case_id, _, _ in CASES:
        assert re.search(rf"`{case_id}`", section), case_id


@pytest.mark.parametrize("frequency,decays", [(50.0, True), (100.0, False)])
def test_the_dmp_step_bound_s3_is_where_its_euler_step_diverges(frequency, decays):
    """(S3) against the DMP's own step (pa_drake.learning.dmp.transformation_step, no forcing):
    α_y = 20, β_y = 5 at 1 ms, radius 0.75 at Ω = 50 rad/s and 1.62 at 100; an offset from the
    anchor decays in the first case and grows in the second."""
    import numpy as np

    from pa_drake.feasibility import dmp_step_radius
    from pa_drake.learning.dmp import transformation_step

    radius = dmp_step_radius(20.0, 5.0, frequency, 1e-3)
    assert (radius < 1.0) == decays
    p, z = np.array([0.01]), np.zeros(1)
    for _ in range(200):
        p, z = transformation_step(p, z, 0.0, 0.0, frequency, 1e-3, 20.0, 5.0)
    grown = float(np.hypot(p[0], z[0]) / 0.01)
    assert grown < 1e-3 if decays else grown > 1e3
    assert grown ** (1 / 200) == pytest.approx(radius, rel=0.05)


def test_the_sponge_field_predicts_how_far_the_tool_presses_into_the_table():
    """sponge_stiffness (E·A/d_max of the hydroelastic box) against the plant's contact in the
    default wiping run: once the set-point is reached, the measured contact force over the
    tool tip's depth below the table top is that stiffness within 10 %."""
    import numpy as np

    from pa_drake.feasibility import sponge_stiffness
    from pa_drake.run import simulate

    text = "duration: 3.0\ntask: {force_controlled_axis: z}\ntable: {height: 0.19}\n" + _seg(
        "{shape: ellipse, center: [0.55, 0.0, 0.184], size: [0.06, 0.03]}"
    )
    scenario = load_scenario_text(text, "wiping")
    from pydrake.systems.framework import DiagramBuilder

    k, core = sponge_stiffness(add_arm_world(DiagramBuilder()))
    assert core == pytest.approx(0.015)  # the 3 cm thick sponge of models/sponge_tool.sdf
    _, s, _ = simulate(scenario, progress=False)
    late = s["time"] > 2.5
    depth = 0.19 - s["tool_position"][late, 2]
    force = s["surface_contact_force"][late, 2]
    assert depth.min() > 0.002
    assert float(np.median(force / depth)) == pytest.approx(k, rel=0.1)


@pytest.mark.parametrize(
    "setting,expected",
    [
        ("task.dmp.num_basiss=70", "'num_basiss' is not a field of DmpParams (fields: num_basis,"),
        ("task.dmp.num_basis=-3", "task.dmp.num_basis = -3 is out of range: must be >= 1"),
        ("task.role_allocation.force_cutoff=500", "force_cutoff = 500"),
    ],
)
def test_a_bad_set_on_run_is_refused_with_one_line(tmp_path, capsys, setting, expected):
    out = tmp_path / "out"
    code = main(["run", "sims/free_space_short.yaml", "--set", setting, "--out", str(out)])
    lines = capsys.readouterr().err.strip().splitlines()
    assert code == 2
    assert len(lines) == 1 and expected in lines[0], lines
    assert not out.exists()


def test_the_general_profile_is_recorded_in_the_run(tmp_path, capsys):
    # The options reach the run's scenario (metrics.json keeps the text that ran); --set wins.
    import json

    from pa_drake.scenario import GENERALIZATION_OPTIONS, load_scenario_text

    out = tmp_path / "out"
    args = ["run", "sims/free_space_short.yaml", "--profile", "general", "--duration", "0.01"]
    code = main([*args, "--set", "task.oscillators.frequency_seed=none", "--out", str(out)])
    assert code == 0, capsys.readouterr().err
    text = json.loads((out / "metrics.json").read_text())["run"]["scenario_text"]
    task = load_scenario_text(text, "recorded").task
    for key, value in GENERALIZATION_OPTIONS.items():
        section, field = key.split(".")[1:]
        expected = "none" if field == "frequency_seed" else value
        assert getattr(getattr(task, section), field) == expected, key
