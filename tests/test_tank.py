"""Energy-tank gates (docs/design.md §1, pa_drake.control.tank): bounds, passivity, a point mass."""

import itertools
import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from pa_drake.control.tank import fall, rise, tank_constants, tank_step_work
from pa_drake.params import ParameterError, TankParams

DEFAULT = tank_constants(TankParams())
CAP = DEFAULT.capacity

energies = st.floats(min_value=-1.0, max_value=CAP + 1.0, allow_nan=False)
params = st.builds(
    lambda cap, band_frac, floor_frac: TankParams(
        capacity=cap,
        initial_energy=cap / 2,
        band=band_frac * cap / 2,
        floor=floor_frac * cap * (1 - band_frac),
    ),
    st.floats(min_value=0.01, max_value=100.0),
    st.floats(min_value=0.01, max_value=0.99),
    st.floats(min_value=0.0, max_value=0.99),
)


def test_rise_fall_are_smooth_steps():
    assert rise(-1.0, 0.0, 1.0) == 0.0 and rise(2.0, 0.0, 1.0) == 1.0
    assert rise(0.5, 0.0, 1.0) == pytest.approx(0.5)
    xs = np.linspace(-0.5, 1.5, 401)
    ys = [rise(x, 0.0, 1.0) for x in xs]
    assert all(b >= a for a, b in itertools.pairwise(ys))  # monotone
    assert max(abs(b - a) for a, b in itertools.pairwise(ys)) < 0.01  # continuous
    assert all(fall(x, 0.0, 1.0) == pytest.approx(1.0 - y) for x, y in zip(xs, ys, strict=False))


@settings(max_examples=400, deadline=None)
@given(energy=energies, p=params)
def test_full_tank_stores_nothing_and_empty_tank_gives_nothing(energy, p):
    c = tank_constants(p)
    energy = min(max(energy, 0.0), c.capacity)
    # Full: neither a charging spring nor the damping adds energy.
    assert tank_step_work(c.capacity, -1.0, 5.0, c)[0] == c.capacity
    # At or below the floor the force computed now gets no stiffness.
    if energy <= c.floor:
        assert tank_step_work(energy, 0.0, 0.0, c)[1] == 0.0


@settings(max_examples=200, deadline=None)
@given(energy=st.floats(min_value=0.0, max_value=CAP))
def test_stiffness_is_cut_only_near_empty(energy):
    _, beta_r = tank_step_work(energy, 0.0, 0.0, DEFAULT)
    if energy >= DEFAULT.floor + DEFAULT.band:
        assert beta_r == 1.0
    if DEFAULT.floor < energy < DEFAULT.floor + DEFAULT.band:
        assert 0.0 < beta_r < 1.0


@settings(max_examples=400, deadline=None)
@given(
    energy=st.floats(min_value=0.0, max_value=CAP),
    work=st.floats(min_value=-50.0, max_value=50.0),
    dissipated=st.floats(min_value=-1.0, max_value=50.0),
    p=params,
)
def test_booking_stays_in_bounds_pays_the_spring_and_never_creates_energy(
    energy, work, dissipated, p
):
    c = tank_constants(p)
    energy = min(energy, c.capacity)
    new, beta_r = tank_step_work(energy, work, dissipated, c)
    assert 0.0 <= new <= c.capacity and 0.0 <= beta_r <= 1.0
    inflow = 0.5 * fall(energy, c.capacity - c.band, c.capacity) * max(0.0, dissipated)
    if work > energy + inflow:
        # Overdraft: the tank cannot pay; it empties and the spring is released.
        assert new == 0.0 and beta_r == 0.0
        return
    # Never more than it held plus half the dissipation, minus the spring's work (what the
    # spring absorbed, −work > 0, is stored at most in full).
    assert new <= energy + inflow - work + 1e-12 * max(1.0, energy)
    # Spring work on the arm is paid in full (unless the level is clamped at p̄_t).
    expected = energy + inflow - max(0.0, work)
    if work > 0 and expected < c.capacity:
        assert new == pytest.approx(expected, abs=1e-12)
    # β_r follows the level after the booking: 1 in the band-free range, 0 at the floor.
    if c.floor + c.band <= new:
        assert beta_r == 1.0
    if new <= c.floor:
        assert beta_r == 0.0


def test_overdraft_empties_the_tank_and_releases_the_spring():
    c = tank_constants(TankParams(capacity=1.0, initial_energy=0.5, band=0.2, floor=0.0))
    assert tank_step_work(0.05, 10.0, 0.0, c) == (0.0, 0.0)  # 10 J of work, 0.05 J held


def test_stiffness_is_capped_by_what_the_tank_can_pay_next():
    # Half full, but the unscaled spring would do 1 J over the next period: with two forces in
    # flight, the force computed now may draw at most half of the 0.5 J left.
    c = tank_constants(TankParams(capacity=1.0, initial_energy=0.5, band=0.2, floor=0.0))
    new, beta_r = tank_step_work(0.5, 0.0, 0.0, c, demand=1.0)
    assert new == 0.5 and beta_r == pytest.approx(0.25)
    assert tank_step_work(0.5, 0.0, 0.0, c, demand=1e-4) == (0.5, 1.0)


def test_parameters_are_validated():
    with pytest.raises(ParameterError, match="initial_energy"):
        tank_constants(TankParams(initial_energy=11.0))
    with pytest.raises(ParameterError, match="band"):
        tank_constants(TankParams(band=6.0))


def _point_mass_run(seed, tank: TankParams, steps=20000, dt=1e-3, mass=2.0, d_p=100.0, gate=True):
    """A 3-D point mass under the tank impedance (eqs 19-21), driven hard: random operator
    force up to 60 N and a stiffness schedule jumping between 0 and 5000 N/m every 0.1-0.5 s.

    As in the controller, the forces computed at a step act over the next one, and the tank
    books, one step later, the work they did over the displacement. Semi-implicit Euler
    (v' = v + dt F/m, x' = x + dt v') changes the kinetic energy by exactly F·Δx − ½ m |Δv|²,
    so with V = ½ m |v|² + p_t (eq 24 without rotation) the discrete balance
    V(t) − V(0) ≤ Σ F_op·Δx − ½ Σ F_d·Δx holds with no allowance (rounding only).
    Returns the tank trace and that residual (V(t) − V(0) − supply + ½ dissipation).
    """
    rng = np.random.default_rng(seed)
    c = tank_constants(tank)
    x = np.zeros(3)
    v = np.zeros(3)
    energy = tank.initial_energy
    k = np.zeros(3)
    next_switch = 0.0
    trace = np.empty(steps)
    residual = np.empty(steps)
    v0 = 0.5 * mass * v @ v + energy
    supply = dissipation = 0.0
    f_op = np.zeros(3)
    f_spring = np.zeros(3)
    f_damp = np.zeros(3)
    dx = np.zeros(3)
    for i in range(steps):
        t = i * dt
        # Book the last step's forces over the last step's displacement.
        energy, beta_r = tank_step_work(
            energy, float(f_spring @ dx), -float(f_damp @ dx), c, -float((k * x) @ v) * dt
        )
        if not gate:
            beta_r = 1.0
        if i > 0:
            trace[i - 1] = energy
            residual[i - 1] = 0.5 * mass * v @ v + energy - v0 - supply + 0.5 * dissipation
        if t >= next_switch:
            k = rng.choice([0.0, 500.0, 2500.0, 5000.0], size=3)
            f_op = rng.uniform(-60.0, 60.0, size=3) * rng.choice([0.0, 1.0])
            next_switch = t + rng.uniform(0.1, 0.5)
        f_spring = -beta_r * k * x
        f_damp = -d_p * v
        v_new = v + dt * (f_spring + f_damp + f_op) / mass
        x_new = x + dt * v_new
        dx = x_new - x
        supply += float(f_op @ dx)
        dissipation += -float(f_damp @ dx)
        x, v = x_new, v_new
    return trace[:-1], residual[:-1]


@pytest.mark.parametrize("seed", [0, 1, 2])
@pytest.mark.parametrize(
    "tank",
    [TankParams(), TankParams(capacity=0.5, initial_energy=0.0, band=0.1, floor=0.01)],
    ids=["paper-tank", "small-empty-tank"],
)
def test_point_mass_driven_hard_keeps_tank_in_bounds(seed, tank):
    trace, residual = _point_mass_run(seed, tank)
    assert trace.min() >= 0.0
    assert trace.max() <= tank.capacity
    # Passive in discrete time: no allowance, rounding only.
    assert np.all(residual <= 1e-9)
    # The schedule really drove the tank to its bounds.
    assert trace.max() > tank.capacity - tank.band or trace.min() < tank.floor + tank.band


def test_point_mass_check_detects_an_ungated_spring():
    """Without β_r the same run injects energy: the residual check above can fail."""
    tank = TankParams(capacity=0.5, initial_energy=0.0, band=0.1, floor=0.01)
    _, residual = _point_mass_run(0, tank, gate=False)
    assert np.max(residual) > 0.5
    assert math.isfinite(residual.max())
