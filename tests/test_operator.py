"""The simulated person: intended paths (geometry and frequency content), grip and release."""

import numpy as np
import pytest
from pydrake.math import RigidTransform
from pydrake.multibody.math import SpatialVelocity
from pydrake.multibody.tree import BodyIndex
from pydrake.systems.analysis import Simulator

from pa_drake.operator import IntendedPath, SimulatedOperator
from pa_drake.params import ParameterError
from pa_drake.scenario import OperatorParams, PatternConfig, SegmentConfig


def _spectrum_peak(x, dt):
    f = np.fft.rfftfreq(len(x), dt)
    a = np.abs(np.fft.rfft(x - x.mean()))
    return 2 * np.pi * f[np.argmax(a)]


def test_circle_has_its_radius_centre_and_frequency():
    p = IntendedPath(
        PatternConfig(shape="circle", center=[0.5, 0.1, 0.3], size=[0.05, 0.05], frequency=2.4)
    )
    t = np.arange(0, 20, 0.01)
    x = np.array([p.position(s) for s in t])
    r = np.linalg.norm(x[:, :2] - [0.5, 0.1], axis=1)
    np.testing.assert_allclose(r, 0.05, atol=1e-12)
    np.testing.assert_allclose(x[:, 2], 0.3)
    # Speed of a circle: r ω.
    v = np.array([p.velocity(s) for s in t])
    np.testing.assert_allclose(np.linalg.norm(v, axis=1), 0.05 * 2.4, rtol=1e-6)


def test_figure8_second_axis_moves_at_twice_the_basic_frequency():
    w = 1.1
    p = IntendedPath(PatternConfig(shape="figure8", size=[0.08, 0.05], frequency=w))
    dt = 0.01
    t = np.arange(0, 2 * np.pi / w * 20, dt)
    x = np.array([p.position(s) for s in t])
    assert _spectrum_peak(x[:, 0], dt) == pytest.approx(w, rel=0.02)
    assert _spectrum_peak(x[:, 1], dt) == pytest.approx(2 * w, rel=0.02)


def test_variability_is_seeded_bounded_and_keeps_the_mean_frequency():
    cfg = dict(
        shape="circle", frequency=2.0, frequency_jitter=0.05, amplitude_jitter=0.1, tremor=0.001
    )
    a = IntendedPath(PatternConfig(**cfg, seed=3))
    b = IntendedPath(PatternConfig(**cfg, seed=3))
    c = IntendedPath(PatternConfig(**cfg, seed=4))
    t = np.linspace(0, 60, 3001)
    xa = np.array([a.position(s) for s in t])
    xb = np.array([b.position(s) for s in t])
    xc = np.array([c.position(s) for s in t])
    np.testing.assert_array_equal(xa, xb)
    assert np.abs(xa - xc).max() > 1e-3
    # The jitter integral is bounded, so the mean frequency over a long run is the nominal one.
    assert a.phase(600.0) / 600.0 == pytest.approx(2.0, rel=0.01)


def test_fourier_shape_matches_its_coefficients():
    p = IntendedPath(
        PatternConfig(
            shape="fourier",
            center=[0, 0, 0],
            frequency=1.0,
            fourier_u=[0.02, 0.0, 0.0, 0.01],
            fourier_v=[0.0, 0.03],
        )
    )
    th = 0.7
    x = p.position(th)
    assert x[0] == pytest.approx(0.02 * np.cos(th) + 0.01 * np.sin(2 * th))
    assert x[1] == pytest.approx(0.03 * np.sin(th))


@pytest.mark.parametrize(
    "shape", ["circle", "ellipse", "figure8", "line", "fourier", "random_walk"]
)
@pytest.mark.parametrize("plane", ["xy", "xz", "yz"])
def test_specialised_plain_path_is_the_general_formula_bit_for_bit(shape, plane):
    # A pattern without variability gets a specialised closure for the 1 kHz update; it must
    # give the same floats as the general formula (shape, phase, variability, plane).
    extra = (
        {"fourier_u": [0.02, 0.0, 0.0, 0.01], "fourier_v": [0.0, 0.03]}
        if shape == "fourier"
        else {}
    )
    config = PatternConfig(
        shape=shape, plane=plane, center=[0.5, 0.1, 0.3], size=[0.05, 0.03], frequency=2.4, **extra
    )
    fast, general = IntendedPath(config), IntendedPath(config)
    general._fast = None
    for t in np.linspace(0.0, 30.0, 301):
        assert fast.point(t) == general.point(t)
        assert fast.point_velocity(t) == general.point_velocity(t)


def test_centre_drift_moves_the_whole_path_at_its_velocity():
    drift = [4e-4, -2e-4, 1e-4]
    still = IntendedPath(PatternConfig(shape="figure8", frequency=1.3))
    moving = IntendedPath(PatternConfig(shape="figure8", frequency=1.3, center_drift=drift))
    for tau in (0.0, 3.7, 41.0):
        np.testing.assert_allclose(
            np.subtract(moving.point(tau), still.point(tau)), np.multiply(drift, tau), atol=1e-15
        )
        np.testing.assert_allclose(
            moving.closed_curve(64, tau=tau) - still.closed_curve(64),
            np.tile(np.multiply(drift, tau), (64, 1)),
            atol=1e-15,
        )
    np.testing.assert_allclose(moving.velocity(2.0) - still.velocity(2.0), drift, atol=1e-9)
    with pytest.raises(ParameterError, match=r"center_drift = \[0.02, 0.0, 0.0\] is invalid"):
        PatternConfig(center_drift=[0.02, 0.0, 0.0]).validate()


def _person_holding(kappa_levels):
    """A SimulatedOperator alone, its handle held still 10 mm from the start of a slow circle,
    κ fixed in turn to each (duration, level) of ``kappa_levels``.  Returns, at the end of each,
    (grip, hand force / hand-to-handle distance [N/m]), and the person's parameters."""
    # 0.01 rad/s: the hand all but still, so that its force is the spring's alone.
    pattern = PatternConfig(
        shape="circle", center=[0.5, 0.0, 0.2], size=[0.05, 0.05], frequency=0.01
    )
    params = OperatorParams()
    person = SimulatedOperator(
        [SegmentConfig(start=0.0, pattern=pattern)],
        params,
        BodyIndex(1),
        handle_point=np.zeros(3),
        tip_to_handle=np.zeros(3),
    )
    context = person.CreateDefaultContext()
    start = IntendedPath(pattern).position(0.0)
    handle = start + np.array([0.0, 0.0, 0.01])
    poses = [RigidTransform(), RigidTransform(handle)]
    person.get_input_port(0).FixValue(context, poses)
    person.get_input_port(1).FixValue(context, [SpatialVelocity.Zero()] * 2)
    simulator = Simulator(person, context)
    out = []
    t = 0.0
    for duration, level in kappa_levels:
        person.get_input_port(2).FixValue(context, [level])
        t += duration
        simulator.AdvanceTo(t)
        grip = person.GetOutputPort("grip").Eval(context)[0]
        force = np.linalg.norm(person.GetOutputPort("hand_force").Eval(context))
        gap = np.linalg.norm(person.GetOutputPort("intended_position").Eval(context) - handle)
        out.append((grip, force / gap))
    return out, params


def test_a_person_who_takes_a_leading_robot_holds_firm_until_it_yields():
    # Taken at κ = 1 (an intervention), the arm stays at its full stiffness and the release
    # rule (κ ≥ 0.99 for 2 s) waits: 5 s later the person still holds, with the full k_h.
    (held,), params = _person_holding([(5.0, 1.0)])
    assert held == (1.0, pytest.approx(params.stiffness, rel=0.01))


def test_a_person_lets_go_of_a_robot_that_yielded_and_took_over():
    # κ below relax_from first (the robot gave way), then κ = 1: the arm relaxes to
    # relaxed_stiffness within a few relax_time, and the person lets go after hold + release_time.
    (low, high), params = _person_holding([(1.0, 0.1), (2.0 + 0.5 + 0.1, 1.0)])
    assert low == (1.0, pytest.approx(params.stiffness, rel=0.01))
    assert high == (0.0, 0.0)
    (_, relaxed), _ = _person_holding([(1.0, 0.1), (1.9, 1.0)])
    assert relaxed == (1.0, pytest.approx(params.relaxed_stiffness, rel=0.02))
