"""The wiping task (paper §3.2, Fig. 4): schema, wiring, and closed-loop runs with their floors.

The closed-loop runs are marked ``slow``: ``sims/wiping_short.yaml`` (30 s simulated) for the
floors, and ``sims/wiping_fault.yaml`` (44 s) for the surface faults.
"""

from pathlib import Path

import numpy as np
import pytest

from pa_drake.diagram import build_simulation
from pa_drake.metrics import check_wiping_floors, run_metrics, wiping_metrics
from pa_drake.run import simulate
from pa_drake.scenario import ScenarioError, load_scenario, load_scenario_text

SIMS = Path(__file__).resolve().parents[1] / "sims"

WIPING = """
duration: 30.0
task:
  learned_axes: [x, y]
  force_controlled_axis: z
table:
  height: 0.19
segments:
  - start: 5.0
    pattern: {shape: ellipse, center: [0.55, 0.0, 0.184], size: [0.06, 0.03], frequency: 2.0}
"""


# ------------------------------------------------------------------------------------------
# Schema


def test_wiping_scenarios_load():
    for name in ("wiping.yaml", "wiping_short.yaml", "wiping_fault.yaml"):
        s = load_scenario(SIMS / name)
        assert s.task.force_controlled_axis == "z"
        assert s.table is not None and s.table.unit_normal() == [0.0, 0.0, 1.0]
    assert load_scenario(SIMS / "wiping_short.yaml").duration <= 30.0
    s = load_scenario(SIMS / "wiping.yaml")
    assert s.segments[0].start == 5.0
    assert load_scenario_text(WIPING).task.force_axis_index() == 2


@pytest.mark.parametrize(
    "edit, match",
    [
        (
            ("  force_controlled_axis: z", "  force_controlled_axis: w"),
            r"task\.force_controlled_axis = 'w' is invalid",
        ),
        (
            ("  learned_axes: [x, y]", "  learned_axes: [x, y, z]"),
            r"task\.force_controlled_axis = 'z' is invalid: it is also in task\.learned_axes",
        ),
        (
            ("table:\n  height: 0.19\n", ""),
            r"task\.force_controlled_axis = 'z' is invalid: it needs a surface",
        ),
        (
            ("  height: 0.19\n", "  height: 0.19\n  normal: [0.0, 1.0, 0.9]\n"),
            r"table\.normal = \[0\.0, 1\.0, 0\.9\] is out of range: the table's normal is "
            r"48\.0 deg from task\.force_controlled_axis = 'z', at most 45 deg",
        ),
        (
            ("  height: 0.19\n", "  height: 0.19\n  normal: [0.0, 0.0]\n"),
            r"table\.normal = \[0\.0, 0\.0\] is invalid: must be three",
        ),
        (
            ("frequency: 2.0}", "frequency: 2.0, plane: xz}"),
            r"segments\[0\]\.pattern\.plane = 'xz' is invalid: it contains task\.force_controlled",
        ),
        (
            ("  height: 0.19\n", "  height: 0.19\n  drops: [{start: 20.0}, {start: 21.0}]\n"),
            r"table\.drops\[1\]\.start = 21\.0 is invalid: drops must follow one another",
        ),
        (
            ("  height: 0.19\n", "  height: 0.19\n  drops: [{start: 20.0, depth: 0.0}]\n"),
            r"table\.drops\[0\]\.depth = 0\.0 is out of range",
        ),
        (
            (
                "  force_controlled_axis: z\n",
                "  force_control: {k_i: -1.0}\n  force_controlled_axis: z\n",
            ),
            r"task\.force_control\.k_i = -1\.0 is out of range",
        ),
    ],
)
def test_schema_errors_name_the_field(edit, match):
    text = WIPING.replace(*edit)
    assert text != WIPING
    with pytest.raises(ScenarioError, match=match):
        load_scenario_text(text, "wiping.yaml")


def test_drops_need_a_force_controlled_axis():
    text = WIPING.replace("  force_controlled_axis: z\n", "").replace(
        "  height: 0.19\n", "  height: 0.19\n  drops: [{start: 20.0}]\n"
    )
    with pytest.raises(ScenarioError, match=r"table\.drops is invalid without task\.force_"):
        load_scenario_text(text)


# ------------------------------------------------------------------------------------------
# Wiring


def test_wiring_zero_normal_stiffness_force_law_and_in_plane_role_allocation():
    s = load_scenario_text(WIPING)
    sim = build_simulation(s)
    ctrl = sim.systems["controller"]
    assert ctrl.fixed_stiffness == (0.0, 0.0, 0.0)  # x, y learned (variable), z: K^Z = 0
    role = sim.systems["role_allocation"]
    assert role.force_dim == 2 and role.num_axes == 2
    select = sim.diagram.GetSubsystemByName("select_in_plane_force")
    np.testing.assert_array_equal(select.D(), [[1, 0, 0], [0, 1, 0]])
    law = sim.systems["force_controller"]
    assert law.normal == (0.0, 0.0, 1.0)
    imp = s.task.impedance
    assert law.normal_damping == pytest.approx(imp.d_p - getattr(imp, "d_p_min", imp.d_p))
    for name in (
        "normal_force",
        "set_point",
        "force_feedforward",
        "force_integral",
        "contact",
        "travel",
        "surface_contact_force",
    ):
        assert name in sim.loggers
    assert sim.world.table_instance is None  # no drops: a welded table
    # The free-space task is untouched: Z held at k_max, F_h in 3-D.
    free = build_simulation(load_scenario(SIMS / "free_space_short.yaml"))
    assert free.systems["controller"].fixed_stiffness[2] == s.task.role_allocation.k_max
    assert free.systems["role_allocation"].force_dim == 3
    assert "force_controller" not in free.systems


def test_a_table_the_approach_cannot_reach_is_rejected():
    for height in (0.15, 0.21):
        s = load_scenario_text(WIPING.replace("height: 0.19", f"height: {height}"))
        with pytest.raises(ValueError, match=r"table\.height = .* is out of range for force"):
            build_simulation(s)


def test_drops_make_the_table_a_pd_held_body():
    sim = build_simulation(load_scenario(SIMS / "wiping_fault.yaml"))
    plant = sim.world.plant
    assert sim.world.table_instance is not None
    assert plant.num_velocities() == 8 and plant.num_velocities(sim.world.arm) == 7
    assert "table_position" in sim.loggers


# ------------------------------------------------------------------------------------------
# Closed loop


def _run(name):
    s = load_scenario(SIMS / name)
    _sim, sig, wall = simulate(s, progress=False)
    return s, sig, run_metrics(s, sig, wall)


@pytest.fixture(scope="module")
def short_run():
    return _run("wiping_short.yaml")


@pytest.fixture(scope="module")
def fault_run():
    return _run("wiping_fault.yaml")


@pytest.mark.slow
def test_short_wiping_meets_the_floors(short_run):
    s, _sig, m = short_run
    assert s.duration <= 30.0
    assert check_wiping_floors(m) == []
    seg = m["segments"][0]
    assert seg["time_to_automation"] is not None and seg["time_to_automation"] <= 20.0
    assert seg["release_time"] is not None and s.duration - seg["release_time"] >= 4.0
    assert seg["autonomous_path_rms"] < 0.005
    assert seg["frequency_error"] < 0.03
    assert abs(m["normal_force_mean"] - 10.0) <= 0.5 and m["normal_force_rms_error"] < 1.5
    assert m["contact_lost"] is False and m["min_automation_after_release"] >= 0.95
    # The robot's estimate matches what the table carries.
    assert abs(m["surface_force_mean"] - m["normal_force_mean"]) < 0.2
    assert m["fallback_steps"] == 0 and 0.0 <= m["tank_min"] and m["tank_max"] <= 10.0


@pytest.mark.slow
def test_the_approach_presses_with_f_sp_before_the_demonstration(short_run):
    s, sig, m = short_run
    t = sig["time"]
    assert m["contact_time"] < 2.5  # the paper: contact at 2.5 s
    before = (t > 4.0) & (t < s.segments[0].start)
    assert np.abs(sig["normal_force"][before, 0] - 10.0).max() < 0.3
    assert np.all(sig["automation_level"][t < s.segments[0].start, 0] == 0.0)


@pytest.mark.slow
def test_friction_shows_in_plane_and_stays_below_lambda(short_run):
    """Fig. 4e: once the person lets go, the in-plane F_h is the sponge's friction, μ f_n ≈ 3 N;
    λ₂ and λ₁ sit above it and the tracking error it causes."""
    s, _sig, m = short_run
    ra = s.task.role_allocation
    assert 2.5 < m["in_plane_force_rms"] < 3.5
    assert m["in_plane_force_max"] < 0.5 * ra.lambda_2
    assert m["in_plane_error_max"] < 0.25 * ra.lambda_1


def _window(sig, t0, t1):
    t = sig["time"]
    return (t >= t0) & (t <= t1)


@pytest.mark.slow
def test_surface_faults_do_not_make_the_arm_run_away(fault_run):
    s, sig, m = fault_run
    fc = s.task.force_control
    t = sig["time"]
    z = sig["tool_position"][:, 2]
    fn = sig["normal_force"][:, 0]
    integral = sig["force_integral"][:, 0]
    true_fn = sig["surface_contact_force"][:, 2]
    seg = m["segments"][0]
    first = s.table.drops[0]
    assert seg["release_time"] is not None and seg["release_time"] < first.start - 3.0
    pre = _window(sig, first.start - 2.0, first.start)
    z_pre = z[pre].mean()
    assert np.abs(fn[pre] - 10.0).max() < 0.5
    for d in s.table.drops:
        down = _window(sig, d.start, d.start + d.drop_time + d.duration)
        assert (down & (true_fn < 1e-6)).any()  # the contact is lost
        # At most a few centimetres towards where the surface was.
        assert z_pre - z[down].min() < min(d.depth, fc.travel_limit) + 0.015
        # No growing integral while the contact is lost: bounded, and its size never grows
        # while the force law sees no contact.
        assert np.abs(integral).max() <= fc.integral_limit
        lost = down & (sig["contact"][:, 0] == 0.0)
        assert lost.sum() > 10
        mag = np.abs(integral[lost])
        assert np.all(np.diff(mag) <= 1e-12)
        settle = _window(
            sig, d.start + d.drop_time + d.duration - 1.0, d.start + d.drop_time + d.duration
        )
        # The 2 cm drop is within the guard's reach (2 cm of full push beyond the last
        # contact, and the sponge's ≈6 mm); the 10 cm drop ("removed") is not.
        if d.depth <= 0.02:
            # A surface within the guard's reach is found again: f_sp on the lowered table.
            assert abs(fn[settle].mean() - 10.0) < 0.5
        else:
            # Out of reach: the arm holds still near the travel limit, nothing pushes.
            assert np.ptp(z[settle]) < 0.002
            assert np.abs(integral[settle]).max() < 0.05
            assert np.abs(sig["force_feedforward"][settle, 2]).max() < 2.0
        # Back up: the sponge presses with f_sp again.
        after = _window(sig, d.end + 2.0, d.end + 2.9)
        assert abs(fn[after].mean() - 10.0) < 0.5
        assert abs(true_fn[after].mean() - 10.0) < 0.5
    # Stable throughout: the in-plane wiping goes on, nothing saturates or falls back.
    auto = t >= seg["release_time"]
    assert sig["automation_level"][auto, 0].min() >= 0.95
    assert np.abs(sig["tool_velocity"][auto]).max() < 0.5
    assert m["fallback_steps"] == 0
    assert np.all(np.isfinite(sig["joint_torque"]))
    # The metrics say so: contact was lost during the autonomous part.
    assert m["contact_lost"] is True


@pytest.mark.slow
def test_fault_run_matches_the_short_run_before_the_fault(short_run, fault_run):
    """The movable (PD-held) table does not change the task: the floors over the autonomous
    part before the first drop are met as in the short run."""
    s, sig, m = fault_run
    first = s.table.drops[0]
    seg = m["segments"][0]
    mask = _window(sig, seg["release_time"], first.start)
    w = wiping_metrics(s, sig, m["segments"], mask)
    assert check_wiping_floors(w) == []
    short = short_run[2]["segments"][0]["time_to_automation"]
    assert abs(seg["time_to_automation"] - short) < 2.0


def test_wiping_metrics_on_synthetic_signals():
    s = load_scenario_text(WIPING)
    t = np.arange(0.0, 30.0, 0.005)
    k = len(t)
    sig = dict(
        time=t,
        learned_axes=np.array([0, 1]),
        normal_force=np.full((k, 1), 10.0),
        contact=np.ones((k, 1)),
        surface_contact_force=np.tile([0.0, 0.0, 10.0], (k, 1)),
        external_force=np.tile([3.0, 0.0, 10.0], (k, 1)),
        tool_position=np.zeros((k, 3)),
        desired_position=np.zeros((k, 3)),
        automation_level=np.ones((k, 1)),
    )
    sig["normal_force"][t > 25.0] = 11.0
    segments = [dict(index=0, release_time=20.0, autonomous_path_rms=0.002)]
    w = wiping_metrics(s, sig, segments)
    assert w["normal_force_mean"] == pytest.approx(10.5, abs=0.01)
    assert w["normal_force_rms_error"] == pytest.approx(np.sqrt(0.5), abs=0.01)
    assert w["contact_lost"] is False
    assert w["in_plane_force_rms"] == pytest.approx(3.0)
    assert w["autonomous_time"] == pytest.approx(10.0, abs=0.01)
    sig["surface_contact_force"][t > 28.0] = 0.0
    assert wiping_metrics(s, sig, segments)["contact_lost"] is True
    assert check_wiping_floors(wiping_metrics(s, sig, segments)) != []


def test_role_allocation_holds_kappa_until_its_start_time():
    from pydrake.systems.analysis import Simulator
    from pydrake.systems.framework import DiagramBuilder
    from pydrake.systems.primitives import ConstantVectorSource, LogVectorOutput

    from pa_drake.learning.role_allocation import RoleAllocation

    builder = DiagramBuilder()
    role = builder.AddSystem(RoleAllocation(2, force_dim=2, start_time=1.0))
    for name in ("external_force", "measured_position", "desired_position"):
        src = builder.AddSystem(ConstantVectorSource(np.zeros(2)))
        builder.Connect(src.get_output_port(), role.GetInputPort(name))
    log = LogVectorOutput(role.GetOutputPort("automation_level"), builder, 0.01)
    sim = Simulator(builder.Build())
    sim.AdvanceTo(3.0)
    data = log.FindLog(sim.get_context())
    t, kappa = data.sample_times(), data.data()[0]
    assert np.all(kappa[t <= 1.0] == 0.0)
    # Then eq (4) with no force and no error: κ = f_r f_min (e^{(t − 1)/f_r} − 1).
    late = t >= 2.0
    np.testing.assert_allclose(kappa[late], 0.01 * (np.exp(t[late] - 1.0) - 1.0), rtol=0.01)


def test_the_force_estimate_sees_the_contact_on_a_movable_table():
    """The estimator selects the arm's coordinates when the plant also holds the table's slide:
    pressing with 10 N after the approach, the estimate and the plant's contact force agree."""
    s = load_scenario_text(
        WIPING.replace("  height: 0.19\n", "  height: 0.19\n  drops: [{start: 20.0}]\n")
    )
    s.duration = 3.0
    sim, sig, _ = simulate(s, progress=False)
    assert sim.world.table_instance is not None
    t = sig["time"]
    late = t > 2.5
    assert np.abs(sig["normal_force"][late, 0] - 10.0).max() < 0.2
    assert np.abs(sig["surface_contact_force"][late, 2] - 10.0).max() < 0.2
    assert np.abs(sig["table_position"][late, 0]).max() < 1e-4  # the PD holds it
