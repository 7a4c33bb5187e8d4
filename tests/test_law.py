"""The compiled kernels of the controller against independent oracles written from the formulas.

Oracles: Drake's quaternion product and rotation matrices (orientation error, tool axis), numpy
on whole vectors (eqs. (19)–(21) as written in pa_drake.control.law's docstrings), numpy's
least squares for (E2), the closed-form step response of the low-pass filter; and the kernels
compiled against the same functions run as plain Python (``NUMBA_DISABLE_JIT=1``).
"""

import math
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from pydrake.common.eigen_geometry import Quaternion
from pydrake.math import RotationMatrix

from pa_drake.control.force import normal_force_law, pi_force_step, set_point_at, travel_guard
from pa_drake.control.law import (
    GAINS_FIELDS,
    MEMORY_FIELDS,
    impedance_law,
    orientation_error,
    tool_axis,
)
from pa_drake.control.tank import TankConstants, tank_step_work
from pa_drake.robot.force_estimate import (
    cartesian_force,
    estimate_step,
    external_joint_torque,
    low_pass,
    pack_sample,
    sample_size,
)

ROOT = Path(__file__).resolve().parents[1]
N = 7
GAINS = dict(
    max_stiffness=2500.0,
    reference_stiffness=2500.0,
    d_p_min=20.0,
    d_p=100.0,
    k_rot=30.0,
    d_r=2.0,
    d_roll=0.05,
    k_null=5.0,
    time_step=1e-3,
    orientation_rate=1e9,  # no limit on the set-point's turn (tested on its own below)
)


def _gains(**changes):
    g = {**GAINS, **changes}
    return np.array([g[name] for name in GAINS_FIELDS])


def _unit_quaternion(rng):
    q = rng.normal(size=4)
    return q / np.linalg.norm(q)


def _field(memory, name):
    return memory[MEMORY_FIELDS.index(name)]


def _xyz(memory, name):
    return np.array([_field(memory, f"{name}_{c}") for c in "xyz"])


@pytest.mark.parametrize("seed", range(20))
def test_orientation_error_is_the_vector_part_of_q_times_qd_inverse(seed):
    rng = np.random.default_rng(seed)
    q, q_d = _unit_quaternion(rng), _unit_quaternion(rng)
    error = Quaternion(q).multiply(Quaternion(q_d).inverse()).wxyz()
    if error[0] < 0.0:
        error = -error
    np.testing.assert_allclose(orientation_error(q, q_d), error[1:], atol=1e-14)
    # The same rotation given as −Q_d: the same error.
    np.testing.assert_allclose(orientation_error(q, -q_d), error[1:], atol=1e-14)
    np.testing.assert_allclose(
        tool_axis(q), RotationMatrix(Quaternion(q)).matrix()[:, 2], atol=1e-14
    )


def _law_inputs(rng, accelerating=True, k_null=5.0, turned=True):
    J = rng.normal(size=(6, N))
    x = rng.normal(size=2 * N)
    p = rng.normal(size=3)
    p_d, v_d = rng.normal(size=3), rng.normal(size=3)
    a_d = rng.normal(size=3) if accelerating else np.zeros(3)
    k_v = rng.uniform(-500.0, 3500.0, size=3)
    f_f = rng.normal(size=3)
    A = rng.normal(size=(N, N))
    memory = rng.normal(size=len(MEMORY_FIELDS))
    memory[MEMORY_FIELDS.index("energy")] = rng.uniform(0.0, 10.0)
    return dict(
        J=J,
        x=x,
        gravity=rng.normal(size=N),
        position=p,
        quaternion=_unit_quaternion(rng),
        p_d=p_d,
        v_d=v_d,
        a_d=a_d,
        k_v=k_v,
        f_f=f_f,
        memory=memory,
        lam=rng.normal(size=(6, 3)),
        null_damping=A @ A.T,
        null_space=rng.normal(size=(N, N)),
        posture=rng.normal(size=N),
        torque_limit=np.full(N, 1e6),
        k_fixed=np.array([0.0, 0.0, 2500.0]) * rng.integers(0, 2),
        q_d=_unit_quaternion(rng),
        frame=RotationMatrix(Quaternion(_unit_quaternion(rng))).matrix() if turned else np.eye(3),
        gains=_gains(k_null=k_null),
        tank=TankConstants(10.0, 1.0, 0.5),
    )


def _run_law(a, integrate=True, refresh_in=7.0, law=impedance_law):
    """impedance_law on the inputs ``a``; returns (its result, τ, the tool's twist [ω; ṗ], the new
    memory)."""
    memory = a["memory"].copy()
    torque, velocity, angular = np.full(N, np.nan), np.full(3, np.nan), np.full(3, np.nan)
    result = law(
        a["J"],
        a["x"],
        a["gravity"],
        a["position"],
        a["quaternion"],
        *a["p_d"],
        *a["v_d"],
        *a["a_d"],
        *a["k_v"],
        *a["f_f"],
        memory,
        torque,
        velocity,
        angular,
        a["lam"].ravel(),
        a["null_damping"].ravel(),
        a["null_space"].ravel(),
        a["posture"],
        a["torque_limit"],
        a["k_fixed"],
        a["q_d"],
        a["frame"],
        a["gains"],
        a["tank"],
        integrate,
        refresh_in,
    )
    return result, torque, np.concatenate((angular, velocity)), memory


def _quaternion_field(memory):
    return np.array([_field(memory, f"desired_{c}") for c in "wxyz"])


def _oracle(a, integrate=True):
    """eqs. (19)–(21) on whole vectors, from the formulas of the law's docstring: diagonal
    gains in the task frame R, the orientation set-point moved (and its spring energy booked)
    while β_r of the last tick > 0."""
    g = {**GAINS, "k_null": a["gains"][GAINS_FIELDS.index("k_null")]}
    dt = g["time_step"]
    J, x, memory, R = a["J"], a["x"], a["memory"], a["frame"]
    q, v = x[:N], x[N:]
    V = J @ v
    kv = np.clip(a["k_v"], 0.0, g["max_stiffness"])
    s = np.sqrt(np.minimum(1.0, (kv + a["k_fixed"]) / g["reference_stiffness"]))
    d = g["d_p_min"] + (g["d_p"] - g["d_p_min"]) * s
    e = R.T @ (a["position"] - a["p_d"])
    u = R.T @ V[3:] - s * (R.T @ a["v_d"])
    step = a["position"] - _xyz(memory, "tool_position") - R @ (s * (R.T @ a["v_d"])) * dt
    spring_work = _xyz(memory, "spring_force_before") @ step
    dissipated = -_xyz(memory, "damping_force_before") @ step
    demand = -(kv * e) @ u * dt
    q_old, Q = _quaternion_field(memory), a["quaternion"]
    q_now = q_old
    if _field(memory, "beta") > 0.0 and not np.array_equal(a["q_d"], q_old):
        q_now = np.sign(a["q_d"] @ q_old) * a["q_d"]  # the same rotation, on q_old's side
        potential = 2.0 * g["k_rot"] * (1.0 - np.abs(np.array([Q @ a["q_d"], Q @ q_old])))
        spring_work += potential[0] - potential[1]
    energy = _field(memory, "energy")
    new_energy, beta = tank_step_work.py_func(energy, spring_work, dissipated, a["tank"], demand)
    if not integrate:
        new_energy = energy
    error = Quaternion(Q).multiply(Quaternion(q_now / np.linalg.norm(q_now)).inverse()).wxyz()
    error *= np.linalg.norm(q_now)  # ε of a non-unit q_now scales with it (the law's bilinear form)
    eps = np.sign(error[0]) * error[1:]
    axis = RotationMatrix(Quaternion(Q)).matrix()[:, 2]
    D_r = g["d_r"] * np.eye(3) + (g["d_roll"] - g["d_r"]) * np.outer(axis, axis)
    force = R @ (-d * u - (beta * kv + a["k_fixed"]) * e) - a["f_f"]
    w = np.concatenate((-g["k_rot"] * eps - D_r @ V[:3], force))
    w += a["lam"] @ (R @ (s * (R.T @ a["a_d"])))
    tau = J.T @ w - a["null_damping"] @ v - a["gravity"]
    if g["k_null"] > 0.0:
        tau += a["null_space"] @ (g["k_null"] * (a["posture"] - q))
    tau = np.clip(tau, -a["torque_limit"], a["torque_limit"])
    return dict(tau=tau, V=V, kv=kv, d=d, e=e, u=u, energy=new_energy, beta=beta, q_now=q_now, R=R)


@pytest.mark.parametrize("seed", range(8))
@pytest.mark.parametrize("accelerating", [False, True])
@pytest.mark.parametrize("k_null", [0.0, 5.0])
def test_impedance_law_is_the_wrench_and_torque_of_eq_19(seed, accelerating, k_null):
    rng = np.random.default_rng(seed)
    a = _law_inputs(rng, accelerating, k_null)
    want = _oracle(a)
    (energy, beta, *damping), tau, velocity, new = _run_law(a, refresh_in=7.0)
    np.testing.assert_allclose(tau, want["tau"], rtol=1e-10, atol=1e-10)
    np.testing.assert_allclose(velocity, want["V"], rtol=1e-12, atol=1e-14)
    assert energy == pytest.approx(want["energy"], rel=1e-12, abs=1e-12)
    assert beta == pytest.approx(want["beta"], rel=1e-12, abs=1e-12)
    np.testing.assert_allclose(damping, want["d"], rtol=1e-14)
    # The memory: forces shifted by one tick, the position, p_t, β_r, d, the refresh count.
    old = a["memory"]
    R = want["R"]
    np.testing.assert_allclose(
        _xyz(new, "spring_force"), R @ (-beta * want["kv"] * want["e"]), rtol=1e-9, atol=1e-9
    )
    np.testing.assert_array_equal(_xyz(new, "spring_force_before"), _xyz(old, "spring_force"))
    np.testing.assert_allclose(
        _xyz(new, "damping_force"), R @ (-want["d"] * want["u"]), rtol=1e-9, atol=1e-9
    )
    np.testing.assert_allclose(_quaternion_field(new), want["q_now"], rtol=1e-12, atol=1e-15)
    np.testing.assert_array_equal(_xyz(new, "damping_force_before"), _xyz(old, "damping_force"))
    np.testing.assert_array_equal(_xyz(new, "tool_position"), a["position"])
    np.testing.assert_allclose(_xyz(new, "damping"), want["d"], rtol=1e-14)
    assert _field(new, "energy") == energy and _field(new, "beta") == beta
    assert _field(new, "fallback") == 0.0 and _field(new, "refresh_in") == 6.0


def test_impedance_law_saturates_and_keeps_the_tank_at_initialization():
    rng = np.random.default_rng(11)
    a = _law_inputs(rng)
    a["torque_limit"] = np.full(N, 0.5)
    want = _oracle(a, integrate=False)
    (energy, _, *_), tau, _, _ = _run_law(a, integrate=False)
    np.testing.assert_allclose(tau, want["tau"], rtol=1e-10, atol=1e-12)
    assert np.all(np.abs(tau) <= 0.5) and np.any(np.abs(tau) == 0.5)
    assert energy == _field(a["memory"], "energy")


@pytest.mark.parametrize("seed", range(10))
def test_cartesian_force_is_the_damped_least_squares_solution(seed):
    rng = np.random.default_rng(seed)
    J, tau, rho = rng.normal(size=(6, N)), rng.normal(size=N), 10.0 ** rng.uniform(-4, -1)
    # argmin ‖Jᵀ F − τ‖² + ρ²‖F‖²: the least squares of [Jᵀ; ρ I] F = [τ; 0].
    stacked = np.vstack((J.T, rho * np.eye(6)))
    want = np.linalg.lstsq(stacked, np.concatenate((tau, np.zeros(6))), rcond=None)[0]
    np.testing.assert_allclose(cartesian_force(J, tau, rho), want, rtol=1e-9, atol=1e-12)


def test_low_pass_step_response_is_geometric():
    alpha = 0.2
    y = np.zeros(3)
    x = np.array([1.0, -2.0, 5.0])
    for k in range(1, 30):
        y = low_pass(y, x, alpha)
        np.testing.assert_allclose(y, x * (1.0 - (1.0 - alpha) ** k), rtol=1e-12)


@pytest.mark.parametrize("seed", range(5))
def test_estimate_step_recovers_the_force_whose_torque_made_the_motion(seed):
    """Build v[k] so that the residual (E1) is exactly Jᵀ F: the estimate returns that τ_ext and
    the F of (E2), filtered once."""
    rng = np.random.default_rng(seed)
    A = rng.normal(size=(N, N))
    M = A @ A.T + N * np.eye(N)
    bias, gravity, tau_cmd = rng.normal(size=N), rng.normal(size=N), rng.normal(size=N)
    damping, J = rng.uniform(0, 1, size=N), rng.normal(size=(6, N))
    v_prev, dt = rng.normal(size=N), 1e-3
    F = rng.normal(size=6)
    # M (v − v_prev)/dt + bias − gravity − τ_cmd + D v = Jᵀ F, solved for v.
    rhs = J.T @ F - bias + gravity + tau_cmd + M @ v_prev / dt
    v_now = np.linalg.solve(M / dt + np.diag(damping), rhs)
    tau_ext = external_joint_torque(M, bias, gravity, tau_cmd, damping, v_prev, v_now, dt)
    np.testing.assert_allclose(tau_ext, J.T @ F, rtol=1e-7, atol=1e-7)
    sample = np.empty(sample_size(N))
    pack_sample(np.asfortranarray(M), bias, gravity, J, v_prev, tau_cmd, sample)
    assert sample[-1] == 1.0
    f_prev, alpha = rng.normal(size=3), 0.3
    tau_step, f = estimate_step(sample, v_now, damping, dt, f_prev, alpha)
    np.testing.assert_array_equal(tau_step, tau_ext)
    wrench = np.linalg.solve(J @ J.T + 1e-6 * np.eye(6), J @ tau_ext)
    np.testing.assert_allclose(f, f_prev + alpha * (wrench[3:] - f_prev), rtol=1e-9, atol=1e-9)


def test_compiled_kernels_are_their_python_source():
    """Each kernel compiled gives what its Python source gives (NUMBA_DISABLE_JIT=1 runs the
    latter)."""
    rng = np.random.default_rng(3)
    a = _law_inputs(rng)
    compiled, plain = _run_law(a), _run_law(a, law=impedance_law.py_func)
    for x, y in zip(compiled[1:], plain[1:], strict=True):
        np.testing.assert_array_equal(x, y)
    np.testing.assert_array_equal(compiled[0], plain[0])
    J = a["J"]
    cases = [
        (orientation_error, (_unit_quaternion(rng), _unit_quaternion(rng))),
        (tank_step_work, (3.0, 0.2, 0.5, TankConstants(10.0, 1.0, 0.5), 0.1)),
        (tank_step_work, (0.9, 0.2, 0.5, TankConstants(10.0, 1.0, 0.5), 0.1)),
        (pi_force_step, (1.0, 8.0, 10.0, 1e-3, 1.0, 1.0, True, 5.0, 1.0, 30.0)),
        (travel_guard, (20.0, 0.025, 0.03, 0.01, 1000.0)),
        (set_point_at, (0.7, 10.0, 2.0)),
        (cartesian_force, (J, rng.normal(size=N), 1e-3)),
        (
            normal_force_law,
            (
                *rng.normal(size=9),
                np.array([0.0, 0.0, 1.0]),
                0.5,
                0.1,
                np.nan,
                (10.0, 2.0, 1e-3, 1.0, 1.0, 1.0, 5.0, 1.0, 30.0, 0.03, 0.01, 1000.0, 80.0),
            ),
        ),
    ]
    for function, args in cases:
        compiled, plain = function(*args), function.py_func(*args)
        if not isinstance(compiled, tuple):
            compiled, plain = (compiled,), (plain,)
        for a, b in zip(compiled, plain, strict=True):
            np.testing.assert_allclose(a, b, rtol=1e-15, atol=0.0, err_msg=function.__name__)


def _python(code: str, env: dict) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, env=env, cwd=ROOT, check=True
    )


def test_kernels_are_cached_in_the_user_cache_folder_with_one_notice(tmp_path):
    """No NUMBA_CACHE_DIR: the cache goes to $XDG_CACHE_HOME/pa-drake/numba; the first run
    prints the notice once, the second loads the cache silently."""
    env = {k: v for k, v in os.environ.items() if k not in ("NUMBA_CACHE_DIR", "NUMBA_DISABLE_JIT")}
    env["XDG_CACHE_HOME"] = str(tmp_path)
    code = (
        "from pa_drake.control.tank import fall, rise\n"
        "from pa_drake.jit import CACHE_DIR\n"
        "print(CACHE_DIR, rise(0.5, 0.0, 1.0), fall(0.5, 0.0, 1.0))\n"
    )
    first = _python(code, env)
    notice = "pa-drake: compiling kernels (first run only)"
    assert first.stderr.count(notice) == 1, first.stderr
    assert first.stdout.split()[0] == str(tmp_path / "pa-drake" / "numba")
    assert any((tmp_path / "pa-drake" / "numba").rglob("*.nbi"))
    second = _python(code, env)
    assert notice not in second.stderr and second.stdout == first.stdout
    # The user's NUMBA_CACHE_DIR is respected.
    env["NUMBA_CACHE_DIR"] = str(tmp_path / "mine")
    third = _python(code, env)
    assert third.stdout.split()[0] == str(tmp_path / "mine")
    assert any((tmp_path / "mine").rglob("*.nbi"))


def _still_inputs(beta, q_old, q_d):
    """The arm at rest at the reference, no variable stiffness, the memory's forces zero: the only
    energy that moves is the orientation set-point's."""
    rng = np.random.default_rng(5)
    a = _law_inputs(rng, accelerating=False, k_null=0.0, turned=False)
    a["x"] = np.concatenate((rng.normal(size=N), np.zeros(N)))
    a["p_d"] = a["position"].copy()
    a["v_d"] = np.zeros(3)
    a["k_v"] = np.zeros(3)
    a["f_f"] = np.zeros(3)
    memory = np.zeros(len(MEMORY_FIELDS))
    for i, c in enumerate("xyz"):
        memory[MEMORY_FIELDS.index(f"tool_position_{c}")] = a["position"][i]
    memory[MEMORY_FIELDS.index("energy")] = 5.0
    memory[MEMORY_FIELDS.index("beta")] = beta
    for i, c in enumerate("wxyz"):
        memory[MEMORY_FIELDS.index(f"desired_{c}")] = q_old[i]
    a["memory"] = memory
    a["quaternion"] = np.array(q_old)
    a["q_d"] = np.array(q_d)
    return a


@pytest.mark.parametrize("angle_deg", [5.0, 20.0])
def test_the_tank_pays_the_orientation_springs_energy_when_the_set_point_moves(angle_deg):
    """Q = Q_d,old; Q_d turned by θ: the spring stores 2 k_rot (1 − cos(θ/2)), which the tank
    pays (the tank's gates are 1 between floor + band and capacity − band)."""
    half = math.radians(angle_deg) / 2.0
    q_d = (math.cos(half), math.sin(half), 0.0, 0.0)
    a = _still_inputs(1.0, (1.0, 0.0, 0.0, 0.0), q_d)
    (energy, *_), _, _, new = _run_law(a)
    assert energy == pytest.approx(5.0 - 2.0 * GAINS["k_rot"] * (1.0 - math.cos(half)), rel=1e-12)
    np.testing.assert_allclose(_quaternion_field(new), q_d, atol=1e-15)


def test_the_orientation_set_point_turns_at_most_at_its_rate():
    """A 20° target with ω_d,max = 0.5 rad/s: one tick turns Q_d by 0.5 mrad about the same
    axis, and the tank pays the spring energy of that turn only."""
    rate, dt, half = 0.5, GAINS["time_step"], math.radians(20.0) / 2.0
    a = _still_inputs(1.0, (1.0, 0.0, 0.0, 0.0), (math.cos(half), 0.0, 0.0, math.sin(half)))
    a["gains"] = _gains(k_null=0.0, orientation_rate=rate)
    (energy, *_), _, _, new = _run_law(a)
    step = rate * dt / 2.0
    np.testing.assert_allclose(
        _quaternion_field(new), [math.cos(step), 0.0, 0.0, math.sin(step)], atol=1e-15
    )
    assert energy == pytest.approx(5.0 - 2.0 * GAINS["k_rot"] * (1.0 - math.cos(step)), rel=1e-9)


def test_the_orientation_set_point_waits_while_the_tank_is_empty():
    half = math.radians(10.0) / 2.0
    q_old = (1.0, 0.0, 0.0, 0.0)
    a = _still_inputs(0.0, q_old, (math.cos(half), 0.0, math.sin(half), 0.0))
    (energy, *_), tau, _, new = _run_law(a)
    assert energy == 5.0
    np.testing.assert_array_equal(_quaternion_field(new), q_old)
    # No orientation error acts: Q is the held Q_d (the torque is −τ_g only, the arm at rest).
    np.testing.assert_allclose(tau, -a["gravity"], atol=1e-12)
