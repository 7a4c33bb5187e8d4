"""The surface-normal estimate (pa_drake.robot.surface_normal) against known planes.

A synthetic contact (benchmarks/surface_normal.py: a flat table of known orientation, a pattern
drawn in its plane, 10 N normal force, Coulomb friction μ = 0.4 opposite the sliding velocity,
0.3 N force noise, 3 mm/s velocity noise) feeds the estimator in a Drake Simulator; the initial
guess is +z. The floors: within 2° of the true normal within 3 s of the first contact for circles
and ellipses, 6 s for a straight stroke, 3 s after a 10° tilt.
"""

import importlib.util
import math
import sys
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import ConstantVectorSource

from pa_drake.params import ParameterError
from pa_drake.robot.surface_normal import (
    SurfaceNormalEstimator,
    SurfaceNormalParams,
    force_normal,
    rotation_weight,
    sliding_weight,
)

_PATH = Path(__file__).resolve().parents[1] / "benchmarks" / "surface_normal.py"
_SPEC = importlib.util.spec_from_file_location("surface_normal_bench", _PATH)
assert _SPEC is not None and _SPEC.loader is not None
bench = importlib.util.module_from_spec(_SPEC)
sys.modules[_SPEC.name] = bench
_SPEC.loader.exec_module(bench)
Case = bench.Case

TILTS = (0.0, 10.0, 20.0, 30.0)


def true_normal(axis, deg: float) -> np.ndarray:
    return bench.rotation(axis, math.radians(deg))[:, 2]


@pytest.mark.parametrize("axis", ["x", "y"])
@pytest.mark.parametrize("tilt", TILTS)
@pytest.mark.parametrize(("shape", "size"), [("circle", (0.05, 0.05)), ("ellipse", (0.06, 0.03))])
def test_closed_patterns_converge_within_3_s(shape, size, axis, tilt):
    case = Case(shape=shape, size=size, tilt_axis=axis, tilt_deg=tilt, duration=5.0)
    run = bench.simulate(case)
    assert run.settle_time(case.contact_start) <= 3.0
    # The end of the run: the estimate is the plane's normal (not only within 2°).
    assert np.degrees(np.arccos(run.normal[-1] @ true_normal(axis, tilt))) < 0.5
    assert np.allclose(np.linalg.norm(run.normal, axis=1), 1.0)
    late = run.times > case.contact_start + 2.0
    assert np.all(run.confidence[late] > 0.9)  # both paths see a closed pattern
    assert np.all((run.confidence >= 0.0) & (run.confidence <= 1.0))


@pytest.mark.parametrize("stroke_axis", [0, 1])
def test_straight_stroke_converges_within_6_s_through_the_force_path(stroke_axis):
    """The motion path is rank deficient on a straight stroke (c_M = 0) and the force path
    alone brings the estimate to the plane's normal, the stroke along the tilt axis included."""
    case = Case(shape="line", size=(0.06, 0.0), tilt_deg=20.0, stroke_axis=stroke_axis)
    case.duration = 7.0
    run = bench.simulate(case)
    assert run.settle_time(case.contact_start) <= 6.0
    in_contact = run.times > case.contact_start + 0.5
    assert np.all(run.weights[in_contact, 1] == 0.0)  # ρ = λ₁/λ₂ ≥ ρ_max: no motion path
    # The sliding direction is the stroke's, e₃ of Σ (N1′), not the measured v̂: at the reversals,
    # where v̂ is the velocity noise and would leave the friction in (n_F tens of degrees off),
    # the friction is removed too.
    raw = np.degrees(np.arccos(np.clip(np.sum(run.force_normal * run.truth, axis=1), -1, 1)))
    assert raw[in_contact].max() < 10.0
    assert run.worst_after(case.contact_start + 6.0) < 2.0


def test_a_stroke_along_the_tilt_axis_is_invisible_to_the_motion_path():
    """The direction of least motion of a stroke along x on a plane tilted about x is any
    direction in the y-z plane: with the force path switched off (f_ref unreachable) the
    estimate stays at the initial guess, 20° off."""
    case = Case(shape="line", size=(0.06, 0.0), tilt_deg=20.0, stroke_axis=0, duration=4.0)
    run = bench.simulate(case, SurfaceNormalParams(reference_force=1e6))
    assert run.error_deg[-1] == pytest.approx(20.0, abs=0.5)
    # On a circle the same motion path alone finds the normal.
    circle = Case(shape="circle", tilt_deg=20.0, duration=4.0)
    run = bench.simulate(circle, SurfaceNormalParams(reference_force=1e6))
    assert run.settle_time(circle.contact_start) <= 3.0


@pytest.mark.parametrize(
    ("shape", "size", "axis"), [("circle", (0.05, 0.05), "x"), ("ellipse", (0.06, 0.03), "y")]
)
def test_a_10_degree_tilt_is_followed_within_3_s(shape, size, axis):
    case = Case(shape=shape, size=size, tilt_axis=axis, tilt_deg=10.0, duration=9.0)
    case.step_start, case.step_deg = 5.0, 10.0
    run = bench.simulate(case)
    before = run.times < case.step_start
    assert run.error_deg[before][-1] < 0.5  # converged on the first plane
    assert run.error_deg[run.times > case.step_start].max() > 5.0  # the step was felt
    assert run.settle_time(case.step_start) <= 3.0
    assert np.degrees(np.arccos(run.normal[-1] @ true_normal(axis, 20.0))) < 0.5


@settings(max_examples=4, deadline=None)
@given(
    azimuth=st.floats(0.0, 2.0 * math.pi),
    tilt=st.floats(0.0, 35.0),
    mu=st.floats(0.3, 0.5),
    seed=st.integers(0, 1000),
)
def test_any_tilted_plane_is_found_within_3_s(azimuth, tilt, mu, seed):
    """A plane tilted about any horizontal axis, an ellipse in it with a random friction
    coefficient and noise seed: the same floor as about x and y."""
    axis = (math.cos(azimuth), math.sin(azimuth), 0.0)
    case = Case(shape="ellipse", size=(0.06, 0.03), tilt_axis=axis, tilt_deg=tilt, mu=mu)
    case.seed, case.duration = seed, 4.5
    run = bench.simulate(case)
    assert run.settle_time(case.contact_start) <= 3.0
    assert np.degrees(np.arccos(run.normal[-1] @ true_normal(axis, tilt))) < 0.5


def test_nan_inputs_hold_the_last_estimate():
    case = Case(shape="circle", tilt_deg=20.0, duration=5.0, nan_times=((3.0, 3.5),))
    run = bench.simulate(case)
    assert np.all(np.isfinite(run.normal)) and np.all(np.isfinite(run.confidence))
    window = (run.times > 3.0 + 1e-9) & (run.times <= 3.5 + 1e-9)
    held = run.normal[window]
    assert np.array_equal(held, np.broadcast_to(held[0], held.shape))
    assert np.all(run.confidence[window] == run.confidence[window][0])
    assert run.settle_time(case.contact_start) <= 3.0  # and on after the NaN samples


def test_the_initial_guess_holds_until_the_first_contact():
    case = Case(shape="circle", tilt_deg=30.0, contact_start=1.0, duration=1.5)
    run = bench.simulate(case)
    before = run.times <= case.contact_start
    assert np.array_equal(run.normal[before], np.tile([0.0, 0.0, 1.0], (before.sum(), 1)))
    assert np.all(run.confidence[before] == 0.0)
    assert run.error_deg[-1] < 30.0 - 5.0  # it moves once in contact


def test_the_in_contact_flag_gates_the_update():
    """Connected, the flag decides contact: 0 holds the guess whatever the force says, 1 gives
    the same convergence as the force-based detection."""
    case = Case(shape="circle", tilt_deg=20.0, duration=4.0)
    off = bench.simulate(case, contact_flag=ConstantVectorSource([0.0]))
    assert np.all(off.normal == np.array([0.0, 0.0, 1.0]))
    on = bench.simulate(case, contact_flag=ConstantVectorSource([1.0]))
    assert on.settle_time(case.contact_start) <= 3.0
    nan = bench.simulate(case, contact_flag=ConstantVectorSource([math.nan]))
    assert np.all(nan.normal == np.array([0.0, 0.0, 1.0]))  # a NaN flag is a held sample
    assert np.all(nan.confidence == 0.0)


def test_the_sign_points_out_of_the_surface():
    """A table whose outward normal points down (a ceiling, −z tilted 20°): the force pushes the
    tool down, and the estimate, starting from the guess −z, ends on that downward normal."""
    builder = DiagramBuilder()
    n_true = -true_normal("x", 20.0)
    e1 = np.array([1.0, 0.0, 0.0])
    est = builder.AddSystem(SurfaceNormalEstimator((0.0, 0.0, -1.0)))
    force = builder.AddSystem(ConstantVectorSource(10.0 * n_true - 4.0 * e1))
    velocity = builder.AddSystem(ConstantVectorSource(0.1 * e1))
    builder.Connect(force.get_output_port(), est.GetInputPort("contact_force"))
    builder.Connect(velocity.get_output_port(), est.GetInputPort("tool_velocity"))
    simulator = Simulator(builder.Build())
    simulator.AdvanceTo(3.0)
    ctx = est.GetMyContextFromRoot(simulator.get_context())
    n = est.GetOutputPort("normal").Eval(ctx)
    assert np.degrees(np.arccos(np.clip(n @ n_true, -1, 1))) < 0.5


def _drive(estimator, samples, output="normal"):
    """Feed (f, v, ω) samples to ``estimator`` one update each (ω None: not connected); return
    the ``output`` port's value after each."""
    ctx = estimator.CreateDefaultContext()
    out = []
    for f, v, w in samples:
        estimator.GetInputPort("contact_force").FixValue(ctx, f)
        estimator.GetInputPort("tool_velocity").FixValue(ctx, v)
        if w is not None:
            estimator.GetInputPort("angular_velocity").FixValue(ctx, w)
        state = estimator.EvalUniquePeriodicDiscreteUpdate(ctx)
        ctx.SetDiscreteState(state)
        out.append(estimator.GetOutputPort(output).Eval(ctx).copy())
    return np.array(out)


@given(
    azimuth=st.floats(0.0, 2.0 * math.pi),
    mu=st.floats(0.0, 1.0),
    f_n=st.floats(1.0, 50.0),
    speed=st.floats(1e-3, 1.0),
)
@settings(max_examples=50, deadline=None)
def test_the_sliding_weight_is_the_same_for_every_sliding_direction(azimuth, mu, f_n, speed):
    """Isotropic Coulomb friction: f = f_n n − μ f_n v̂ makes the same angle with every
    in-plane sliding direction, |v̂ · f̂| = μ/√(1 + μ²), so w_s = 1/(1 + (μ²/(1 + μ²)/c_p²)⁴)
    whatever the direction (no bias in (N2)), and ≥ 0.91 for μ ≤ 0.5 at c_p = 0.6."""
    n = true_normal("x", 25.0)
    e1 = bench.rotation("x", math.radians(25.0))[:, 0]
    e2 = np.cross(n, e1)
    v = speed * (math.cos(azimuth) * e1 + math.sin(azimuth) * e2)
    f = f_n * n - mu * f_n * v / speed
    expected = 1.0 / (1.0 + (mu * mu / (1.0 + mu * mu) / 0.36) ** 4)
    assert sliding_weight(f, v, 0.6) == pytest.approx(expected, rel=1e-9, abs=1e-12)
    if mu <= 0.5:
        assert sliding_weight(f, v, 0.6) >= 0.91


def test_the_weights_at_their_reference_points():
    # The tool pressed straight in: |v̂ · f̂| = 1, w_s = 1/(1 + (1/c_p)⁸).
    pressed = sliding_weight(np.array([0.0, 0.0, 10.0]), np.array([0.0, 0.0, -0.01]), 0.6)
    assert pressed == pytest.approx(1.0 / (1.0 + 0.6**-8))
    assert pressed < 0.02
    # |v̂ · f̂| = c_p: the weight is ½.
    c = 0.6
    v = np.array([math.sqrt(1.0 - c * c), 0.0, -c])
    assert sliding_weight(np.array([0.0, 0.0, 10.0]), 0.1 * v, c) == pytest.approx(0.5)
    assert sliding_weight(np.zeros(3), np.array([0.1, 0.0, 0.0]), 0.6) == 1.0
    # r_c ‖ω‖ = ε ‖v‖: the turn can lean the sample by ε, the weight is ½.
    v = np.array([0.1, 0.0, 0.0])
    assert rotation_weight(np.array([0.0, 0.0875, 0.0]), v, 0.04, 0.035) == pytest.approx(0.5)
    assert rotation_weight(np.array([3.0, 0.0, 0.0]), v, 0.0, 0.035) == 1.0  # a point tool
    assert rotation_weight(np.zeros(3), np.zeros(3), 0.04, 0.035) == 1.0  # not turning


def _circle_on_level_plane(t, rock=(0.0, 0.0), radius=0.04):
    """A 5 cm circle at 2 rad/s on the plane z = 0 (n = +z), 10 N, μ = 0.3; between the times
    ``rock`` the tool also rocks about x at 1 rad/s on the edge of its face ``radius`` away, in
    step with the pattern, so the tip moves along n by ω × r."""
    v_c = 0.1 * np.array([-math.sin(2.0 * t), math.cos(2.0 * t), 0.0])
    f = np.array([0.0, 0.0, 10.0]) - 3.0 * v_c / 0.1
    w = np.array([math.cos(2.0 * t), 0.0, 0.0]) if rock[0] <= t < rock[1] else np.zeros(3)
    v_tip = v_c + np.cross(w, np.array([0.0, radius, 0.0]))
    return f, v_tip, w


def test_a_rocking_tool_does_not_tilt_the_motion_path():
    """For one second the tool rocks on its face's edge in step with the pattern (the tip's
    least-motion direction 22° off the normal): given ω and r_c, (N0) leaves those samples
    out and the estimate stays on the plane's normal; a point tool's estimator (r_c = 0)
    reads the tip's motion and leans."""
    samples = [_circle_on_level_plane(k * 1e-3, rock=(2.0, 3.0)) for k in range(4000)]
    up = np.array([0.0, 0.0, 1.0])
    told = _drive(SurfaceNormalEstimator(up, contact_radius=0.04 * math.sqrt(2.0)), samples)
    point = _drive(SurfaceNormalEstimator(up), samples)
    error = np.degrees(np.arccos(np.clip(told @ up, -1.0, 1.0)))
    leaned = np.degrees(np.arccos(np.clip(point @ up, -1.0, 1.0)))
    assert error.max() < 2.0
    assert leaned.max() > 5.0


def test_pressing_into_the_surface_does_not_count_as_motion():
    """The sponge compressed at the first contact: the tool moves along the force (2 mm in
    0.5 s) before it slides. That motion is left out of (N2): the least-motion direction of the
    circle that follows is the plane's normal at once, as without the pressing."""
    press = [
        (np.array([0.0, 0.0, 2.0 + 16.0 * k / 500]), np.array([0.0, 0.0, -4e-3]), None)
        for k in range(500)
    ]
    slide = [_circle_on_level_plane(k * 1e-3)[:2] + (None,) for k in range(800)]
    tilted = true_normal("y", 20.0)
    pressed = _drive(SurfaceNormalEstimator(tilted), press + slide)[-1]
    plain = _drive(SurfaceNormalEstimator(tilted), slide)[-1]
    assert np.degrees(np.arccos(np.clip(pressed @ plain, -1.0, 1.0))) < 0.5


def test_a_stroke_s_wobble_leaning_off_the_plane_does_not_tilt_the_estimate():
    """A ±6 cm stroke along x at 2 rad/s on a plane tilted 10° about x, the estimate starting on
    its normal, Coulomb friction μ = 0.4 along the sliding velocity. The tool wobbles sideways in
    the plane at 5 mm/s RMS and the compliant contact lets 30 % of the wobble out along n: the
    least-motion direction leans 17° and λ₁/λ₂ ≈ 0.08 < ρ_max passes the ratio test. The factor
    1 − c_S of (N3) keeps that motion path out on a stroke, and the force path (exact here)
    holds the estimate within 2° (without the factor it leaned by up to 10°)."""
    rng = np.random.default_rng(3)
    n = true_normal("x", 10.0)
    side = np.cross(n, [1.0, 0.0, 0.0])
    samples = []
    for k in range(6000):
        v = np.array([0.12 * math.cos(2e-3 * k), 0.0, 0.0])
        v = v + rng.normal(0.0, 0.005) * (side + 0.3 * n)
        sliding = v - (v @ n) * n
        samples.append((10.0 * n - 4.0 * sliding / np.linalg.norm(sliding), v, None))
    motion = _drive(SurfaceNormalEstimator(n), samples, "motion_normal")[-1]
    assert np.degrees(np.arccos(abs(motion @ n))) > 10.0  # the lean is there
    est = _drive(SurfaceNormalEstimator(n), samples)
    assert np.degrees(np.arccos(np.clip(est @ n, -1.0, 1.0))).max() < 2.0


def test_a_stroke_s_sliding_direction_is_its_own_not_the_compression_s():
    """A stroke along x on the level plane while the sponge is compressed and released at twice
    the stroke's rate (the tip's v_z 4 mm/s) and the tool wobbles sideways (3 mm/s noise on y):
    n_F from the measured v̂ leans by the angle of v out of the plane; from the stroke's
    direction e₃ of Σ (N1′) it does not."""
    rng = np.random.default_rng(1)
    samples = []
    for k in range(4000):
        t = k * 1e-3
        v = np.array([0.12 * math.cos(2.0 * t), rng.normal(0.0, 3e-3), 4e-3 * math.sin(4.0 * t)])
        sliding = np.array([math.copysign(1.0, v[0]), 0.0, 0.0])
        samples.append((np.array([0.0, 0.0, 10.0]) - 3.0 * sliding, v, None))
    up = np.array([0.0, 0.0, 1.0])
    stroke = _drive(SurfaceNormalEstimator(up), samples, "force_normal") @ up
    measured = np.array([force_normal(f, v, 2.0, 0.01)[0] @ up for f, v, _ in samples])
    # Away from the reversals (where c_F is small anyway), in the second half of the run.
    keep = np.array([abs(v[0]) > 0.03 for _, v, _ in samples]) & (np.arange(len(samples)) >= 2000)
    assert np.degrees(np.arccos(measured[keep].min())) > 3.0
    assert np.degrees(np.arccos(stroke[keep].min())) < 1.5


@pytest.mark.parametrize(
    ("kwargs", "field"),
    [
        (dict(initial_normal=(0.0, 0.0, 0.0)), "initial_normal"),
        (dict(initial_normal=(0.0, math.nan, 1.0)), "initial_normal"),
        (dict(initial_normal=(0.0, 1.0)), "initial_normal"),
        (dict(time_step=0.0), "time_step"),
        (dict(params=SurfaceNormalParams(filter_time_constant=-1.0)), "filter_time_constant"),
        (dict(params=SurfaceNormalParams(rank_ratio=1.5)), "rank_ratio"),
        (dict(params=SurfaceNormalParams(motion_memory=math.inf)), "motion_memory"),
        (dict(contact_radius=-0.1), "contact_radius"),
        (dict(contact_radius=math.nan), "contact_radius"),
    ],
)
def test_bad_constructor_input_names_the_field(kwargs, field):
    with pytest.raises((ValueError, ParameterError), match=field) as info:
        SurfaceNormalEstimator(**kwargs)
    assert "\n" not in str(info.value)
