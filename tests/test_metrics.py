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
