"""Metric helpers against geometry that has a closed form."""

import numpy as np
import pytest

from pa_drake.metrics import curve_distance


def test_distance_to_a_circle_is_radial():
    th = np.linspace(0, 2 * np.pi, 4096, endpoint=False)
    circle = 0.05 * np.c_[np.cos(th), np.sin(th)]
    rng = np.random.default_rng(0)
    ang = rng.uniform(0, 2 * np.pi, 200)
    rad = rng.uniform(0.0, 0.1, 200)
    pts = np.c_[rad * np.cos(ang), rad * np.sin(ang)]
    d = curve_distance(pts, circle)
    np.testing.assert_allclose(d, np.abs(rad - 0.05), atol=1e-6)


def test_points_on_the_curve_have_zero_distance():
    th = np.linspace(0, 2 * np.pi, 512, endpoint=False)
    curve = np.c_[0.08 * np.sin(th), 0.05 * np.sin(2 * th)]
    assert curve_distance(curve[::7], curve).max() == pytest.approx(0.0, abs=1e-12)


def test_person_frequency_is_the_mean_rhythm_of_the_last_two_periods():
    import math

    from pa_drake.metrics import person_frequency
    from pa_drake.operator import IntendedPath
    from pa_drake.scenario import PatternConfig

    steady = IntendedPath(PatternConfig(shape="circle", frequency=2.4))
    assert person_frequency(steady, 30.0) == 2.4
    jittery = IntendedPath(PatternConfig(shape="circle", frequency=2.4, frequency_jitter=0.1))
    # The mean of the instantaneous rate dθ/dt (central differences) over the two periods.
    span = 2 * 2 * math.pi / 2.4
    tau = np.linspace(30.0 - span, 30.0, 20001)
    h = 1e-6
    rate = [(jittery.phase(x + h) - jittery.phase(x - h)) / (2 * h) for x in tau]
    assert person_frequency(jittery, 30.0) == pytest.approx(np.trapezoid(rate, tau) / span, 1e-6)
    assert person_frequency(jittery, 30.0) != pytest.approx(2.4, 1e-3)
