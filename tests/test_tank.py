"""Energy-tank gates (method notes §1, pa_drake.control.tank): bounds, passivity, a point mass."""

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from pa_drake.control.tank import fall, gates, rise, tank_constants, tank_step
from pa_drake.params import ParameterError, TankParams

DEFAULT = tank_constants(TankParams())
CAP = DEFAULT.capacity

energies = st.floats(min_value=-1.0, max_value=CAP + 1.0, allow_nan=False)
powers = st.one_of(st.floats(min_value=-1e4, max_value=1e4, allow_nan=False),
                   st.sampled_from([0.0, -0.0, 1e-300, -1e-300]))
params = st.builds(
    lambda cap, band_frac, floor_frac: TankParams(
        capacity=cap, initial_energy=cap / 2, band=band_frac * cap / 2,
        floor=floor_frac * cap * (1 - band_frac)),
    st.floats(min_value=0.01, max_value=100.0),
    st.floats(min_value=0.01, max_value=0.99),
    st.floats(min_value=0.0, max_value=0.99))


def test_rise_fall_are_smooth_steps():
    assert rise(-1.0, 0.0, 1.0) == 0.0 and rise(2.0, 0.0, 1.0) == 1.0
    assert rise(0.5, 0.0, 1.0) == pytest.approx(0.5)
    xs = np.linspace(-0.5, 1.5, 401)
    ys = [rise(x, 0.0, 1.0) for x in xs]
    assert all(b >= a for a, b in zip(ys, ys[1:]))            # monotone
    assert max(abs(b - a) for a, b in zip(ys, ys[1:])) < 0.01  # continuous
    assert all(fall(x, 0.0, 1.0) == pytest.approx(1.0 - y) for x, y in zip(xs, ys))


@settings(max_examples=400, deadline=None)
@given(energy=energies, power=powers, p=params)
def test_gates_bounds_and_passivity(energy, power, p):
    c = tank_constants(p)
    mu, beta, beta_r = gates(energy, power, c)
    for g in (mu, beta, beta_r):
        assert 0.0 <= g <= 1.0
    # The inequality that makes eq (25) hold: the robot never gets more than the tank pays.
    assert (beta_r - beta) * power <= 0.0
    if energy >= c.capacity:
        assert mu == 0.0
        if power < 0:
            assert beta == 0.0  # a full tank stores nothing more
    if energy <= c.floor:
        assert beta_r == 0.0 and beta == 0.0  # an empty tank gives nothing


@settings(max_examples=200, deadline=None)
@given(energy=st.floats(min_value=0.0, max_value=CAP), power=powers)
def test_stiffness_is_cut_only_near_empty(energy, power):
    _, _, beta_r = gates(energy, power, DEFAULT)
    if energy >= DEFAULT.floor + DEFAULT.band:
        assert beta_r == 1.0
    if energy < DEFAULT.floor + DEFAULT.band and energy > DEFAULT.floor:
        assert 0.0 < beta_r < 1.0


@settings(max_examples=400, deadline=None)
@given(energy=st.floats(min_value=0.0, max_value=CAP), power=powers,
       damping=st.floats(min_value=0.0, max_value=1e5),
       dt=st.floats(min_value=1e-5, max_value=0.1), p=params)
def test_tank_step_stays_in_bounds_and_never_overpays(energy, power, damping, dt, p):
    c = tank_constants(p)
    energy = min(energy, c.capacity)
    new, mu, beta, beta_r = tank_step(energy, power, damping, dt, c)
    assert 0.0 <= new <= c.capacity
    assert 0.0 <= mu <= 1.0 and 0.0 <= beta <= 1.0 and 0.0 <= beta_r <= 1.0
    assert (beta_r - beta) * power <= 0.0
    # The tank never ends above what it held plus what flowed in: clamping only dissipates.
    assert new <= energy + dt * (0.5 * mu * damping - beta * power) + 1e-12 * max(1.0, energy)
    # What the robot is allowed to draw (beta_r * power * dt) was paid from the tank.
    if power > 0:
        assert beta_r * power * dt <= energy + dt * 0.5 * mu * damping + 1e-9 * max(1.0, energy)


def test_tank_step_exhausts_exactly_instead_of_going_negative():
    c = tank_constants(TankParams(capacity=1.0, initial_energy=0.5, band=0.2, floor=0.0))
    new, _, beta, beta_r = tank_step(0.05, 1e4, 0.0, 1e-3, c)  # wants 10 J, has 0.05 J
    assert new == 0.0 and beta == beta_r and beta_r * 1e4 * 1e-3 == pytest.approx(0.05)


def test_parameters_are_validated():
    with pytest.raises(ParameterError, match="initial_energy"):
        tank_constants(TankParams(initial_energy=11.0))
    with pytest.raises(ParameterError, match="band"):
        tank_constants(TankParams(band=6.0))


def _point_mass_run(seed, tank: TankParams, steps=20000, dt=1e-3, mass=2.0, d_p=100.0,
                    gate=True):
    """A 3-D point mass under the tank impedance (eqs 19-21), driven hard: random operator
    force up to 60 N and a stiffness schedule jumping between 0 and 5000 N/m every 0.1-0.5 s.

    Returns the tank trace, the passivity residual V(t) − V(0) − ∫F·ṽ dt + ∫½d_p|ṽ|²dt,
    where V = ½ m |ṽ|² + p_t (eq 24 without rotation), and the discretisation allowance.
    Semi-implicit Euler with the force on the sampled state: the spring's work over a step is
    −β_r K x_k · v_{k+1} dt while the tank books the sampled power −β_r K x_k · v_k dt; the
    allowance sums the magnitude of that difference (O(dt²) per step). Every other term of the
    discrete energy balance is dissipative (½ m |Δv|² per step), so gates and clamps that are
    exactly passive keep the residual below the allowance.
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
    supply = dissipation = allowance = 0.0
    allowances = np.empty(steps)
    f_op = np.zeros(3)
    for i in range(steps):
        t = i * dt
        if t >= next_switch:
            k = rng.choice([0.0, 500.0, 2500.0, 5000.0], size=3)
            f_op = rng.uniform(-60.0, 60.0, size=3) * rng.choice([0.0, 1.0])
            next_switch = t + rng.uniform(0.1, 0.5)
        power = -float(np.sum(x * k * v))
        energy, _, _, beta_r = tank_step(energy, power, d_p * float(v @ v), dt, c)
        if not gate:
            beta_r = 1.0
        force = -d_p * v - beta_r * k * x + f_op
        v_new = v + dt * force / mass
        x_new = x + dt * v_new
        supply += float(f_op @ (x_new - x))
        dissipation += 0.5 * d_p * float(v @ v) * dt
        allowance += dt * beta_r * abs(float(np.sum(k * x * (v_new - v))))
        x, v = x_new, v_new
        trace[i] = energy
        residual[i] = 0.5 * mass * v @ v + energy - v0 - supply + dissipation
        allowances[i] = allowance
    return trace, residual, allowances


@pytest.mark.parametrize("seed", [0, 1, 2])
@pytest.mark.parametrize("tank", [TankParams(),
                                  TankParams(capacity=0.5, initial_energy=0.0, band=0.1,
                                             floor=0.01)],
                         ids=["paper-tank", "small-empty-tank"])
def test_point_mass_driven_hard_keeps_tank_in_bounds(seed, tank):
    trace, residual, allowance = _point_mass_run(seed, tank)
    assert trace.min() >= 0.0
    assert trace.max() <= tank.capacity
    # Passive up to the sampling mismatch of the spring's work (1e-6 J for rounding).
    assert np.all(residual <= allowance + 1e-6)
    # The schedule really drove the tank to its bounds.
    assert trace.max() > tank.capacity - tank.band or trace.min() < tank.floor + tank.band


def test_point_mass_check_detects_an_ungated_spring():
    """Without β_r the same run injects energy: the residual check above can fail."""
    tank = TankParams(capacity=0.5, initial_energy=0.0, band=0.1, floor=0.01)
    _, residual, allowance = _point_mass_run(0, tank, gate=False)
    assert np.max(residual - allowance) > 0.5
    assert math.isfinite(residual.max())


def test_fast_path_is_the_general_step_bit_for_bit():
    from pa_drake.control.tank import tank_step_general
    c = tank_constants(TankParams())
    rng = np.random.default_rng(7)
    for _ in range(20000):
        e = rng.uniform(-0.5, 10.5)
        p = rng.normal() * rng.choice([1e-3, 1.0, 100.0, 1e4])
        d = abs(rng.normal()) * rng.choice([1e-3, 1.0, 100.0])
        assert tank_step(e, p, d, 1e-3, c) == tank_step_general(e, p, d, 1e-3, c)
