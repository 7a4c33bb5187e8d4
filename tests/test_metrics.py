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


def _tilted_scenario(tilts=""):
    from pa_drake.scenario import load_scenario_text

    return load_scenario_text(
        "duration: 20\n"
        "task: {force_controlled_axis: z, surface_normal: {mode: estimated}}\n"
        f"table: {{height: 0.19, normal: [0.0, -0.3420201433256687, 0.9396926207859084]{tilts}}}\n"
        "segments: [{start: 2, pattern: {center: [0.55, 0, 0.184], plane: surface}}]\n"
    )


def test_normal_metrics_of_an_estimate_that_turns_onto_the_truth_exponentially():
    """θ(t) = 20° e^(−(t − t_c)/τ) after the contact at t_c, turning about x: below 2° at
    t_c + τ ln 10; the largest error after that is 2°, the final one 20° e^(−(T − t_c)/τ)."""
    from pa_drake.metrics import normal_metrics

    scenario = _tilted_scenario()
    t = np.arange(0.0, 10.0, 0.005)
    t_c, tau = 0.7, 0.8
    theta = np.radians(20.0) * np.exp(-np.clip(t - t_c, 0.0, None) / tau)
    # The truth is R_x(20°) z; the estimate R_x(20° − θ) z.
    a = np.radians(20.0) - theta
    signals = dict(time=t, surface_normal=np.stack([0 * a, -np.sin(a), np.cos(a)], axis=1))
    m = normal_metrics(scenario, signals, t_c)
    want = tau * np.log(10.0)
    assert m["normal_convergence_time"] == pytest.approx(want, abs=0.006)
    assert m["normal_error_max_deg"] == pytest.approx(2.0, abs=0.02)
    assert m["normal_error_deg"] == pytest.approx(20.0 * np.exp(-(t[-1] - t_c) / tau), rel=1e-6)
    assert m["normal_tilt_recovery_times"] is None


def test_the_normal_converges_when_it_stays_within_2_degrees_not_when_it_first_passes():
    """An estimate that passes within 2° 1 s after the contact, swings out to 4° and stays
    within 2° from 2.5 s after the contact converged at 2.5 s; the largest error after that is
    the 1.5° it then holds."""
    from pa_drake.metrics import normal_metrics

    scenario = _tilted_scenario()
    t = np.arange(0.0, 10.0, 0.005)
    t_c = 0.7
    theta = np.select(
        [t < t_c + 1.0, t < t_c + 2.5], [20.0, np.where(t < t_c + 1.5, 1.0, 4.0)], 1.5
    )
    a = np.radians(20.0 - theta)
    signals = dict(time=t, surface_normal=np.stack([0 * a, -np.sin(a), np.cos(a)], axis=1))
    m = normal_metrics(scenario, signals, t_c)
    assert m["normal_convergence_time"] == pytest.approx(2.5, abs=0.006)
    assert m["normal_error_max_deg"] == pytest.approx(1.5, abs=1e-6)


def test_normal_metrics_leave_out_the_window_after_a_tilt_and_time_the_recovery():
    """A 10° tilt about y at 5 s (0.5 s long) that the estimate follows 1.5 s after its end: the
    error inside the window does not count; the recovery is 1.5 s."""
    from pa_drake.metrics import normal_metrics

    scenario = _tilted_scenario(", tilts: [{start: 5.0, axis: y, angle: -10.0, duration: 0.5}]")
    t = np.arange(0.0, 12.0, 0.005)
    truth_y = np.where(t < 5.5, 0.0, -10.0)  # the hinge's angle (step: enough for the metric)
    est_y = np.where(t < 7.0, 0.0, -10.0)
    from pa_drake.scenario import hinge_normal

    n0 = scenario.table.unit_normal()
    signals = dict(
        time=t,
        table_position=np.stack([0 * t, np.radians(truth_y), 0 * t, 0 * t], axis=1),
        surface_normal=np.array([hinge_normal(n0, 0.0, y) for y in est_y]),
    )
    m = normal_metrics(scenario, signals, 0.7)
    assert m["normal_convergence_time"] == pytest.approx(0.0, abs=1e-9)
    assert m["normal_tilt_recovery_times"][0] == pytest.approx(1.5, abs=0.006)
    assert m["normal_error_max_deg"] == pytest.approx(0.0, abs=1e-6)
