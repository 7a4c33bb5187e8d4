"""The tank-based Cartesian impedance law of paper §2.5 as compiled kernels (eqs. (19)–(21)).

:class:`~pa_drake.control.impedance.TankImpedanceController` makes the Drake queries (pose,
Jacobian, gravity, and the dynamics it refreshes every few ticks) and calls, once per tick:

:func:`impedance_law`: the engagement of the reference per axis (:func:`engagement`), the work
the forces applied over the last period did on the arm and the tank booking with it
(:func:`pa_drake.control.tank.tank_step_work`, eqs. (20)–(21)), the wrench of eq. (19) (with
:func:`orientation_error`) and the joint torque Jᵀ w − N D_n Nᵀ q̇ (+ N K_n (q_0 − q)) − τ_g,
saturated; and the law's memory for the next tick.

The functions are kernels of :mod:`pa_drake.jit` on arrays and floats (SI units); the same
code runs as plain Python under ``NUMBA_DISABLE_JIT=1``.

The law's memory is one vector, entry by entry :data:`MEMORY_FIELDS`: the variable-spring and
damping forces on the arm computed at the last two ticks (F(k−2) is the one that acted over the
last period, the tank books its work), the tool position at the last tick, p_t, the fallback
flag, β_r, the translational damping per axis, and the number of ticks left before the
dynamics are refreshed (0: at the next tick).
"""

import math

import numpy as np

from pa_drake.control.tank import TankConstants, tank_step_work
from pa_drake.jit import kernel

__all__ = [
    "GAINS_FIELDS",
    "MEMORY_FIELDS",
    "engagement",
    "impedance_law",
    "orientation_error",
    "orientation_potential",
    "tool_axis",
]


def _xyz(name: str) -> tuple[str, str, str]:
    return (f"{name}_x", f"{name}_y", f"{name}_z")


#: Names of the memory's entries, in order (``namedview`` fields).
MEMORY_FIELDS = (
    *_xyz("spring_force"),  # β_r K_v (p_d − p), computed at the last tick, N
    *_xyz("spring_force_before"),  # the same, one tick earlier (acted over the last period)
    *_xyz("damping_force"),  # −d u, computed at the last tick, N
    *_xyz("damping_force_before"),
    *_xyz("tool_position"),  # p at the last tick, m
    "energy",  # p_t, J
    "fallback",  # 1 while the safe fallback is in force
    "beta",  # β_r at the last tick
    *_xyz("damping"),  # d per task axis at the last tick, N·s/m
    "refresh_in",  # ticks before the dynamics are refreshed
    "desired_w",  # Q_d applied at the last tick (w, x, y, z)
    "desired_x",
    "desired_y",
    "desired_z",
)
_SPRING = MEMORY_FIELDS.index("spring_force_x")
_SPRING_BEFORE = MEMORY_FIELDS.index("spring_force_before_x")
_DAMPING_FORCE = MEMORY_FIELDS.index("damping_force_x")
_DAMPING_FORCE_BEFORE = MEMORY_FIELDS.index("damping_force_before_x")
_POSITION = MEMORY_FIELDS.index("tool_position_x")
_ENERGY = MEMORY_FIELDS.index("energy")
_FALLBACK = MEMORY_FIELDS.index("fallback")
_BETA = MEMORY_FIELDS.index("beta")
_DAMPING = MEMORY_FIELDS.index("damping_x")
_REFRESH = MEMORY_FIELDS.index("refresh_in")
_DESIRED = MEMORY_FIELDS.index("desired_w")

#: Names of the law's constants in the ``gains`` vector, in order.
GAINS_FIELDS = (
    "max_stiffness",  # cap of K_v, N/m
    "reference_stiffness",  # k_d of the engagement s = √(K/k_d), N/m
    "d_p_min",  # damping of a disengaged axis, N·s/m
    "d_p",  # damping of an engaged axis, N·s/m
    "k_rot",  # rotational stiffness on ε_e, N·m
    "d_r",  # tilt damping, N·m·s/rad
    "d_roll",  # roll damping about the tool axis, N·m·s/rad
    "k_null",  # posture stiffness, N·m/rad (0: off)
    "time_step",  # s
    "orientation_rate",  # fastest turn of Q_d, rad/s
)
_K_CAP, _K_REF, _D_MIN, _D_P, _K_ROT, _D_R, _D_ROLL, _K_NULL, _DT, _W_MAX = range(len(GAINS_FIELDS))


@kernel
def engagement(stiffness: float, reference_stiffness: float) -> float:
    """s = √(min(1, K / k_d)) ∈ [0, 1] of one axis with stiffness K [N/m]: how much of the
    reference's velocity and acceleration the axis is driven along, and where its damping lies
    between d_p,min and d_p."""
    return math.sqrt(min(1.0, stiffness / reference_stiffness))


@kernel
def orientation_error(q: np.ndarray, q_d: np.ndarray) -> np.ndarray:
    """ε_e, the vector part of Q ⊗ Q_d⁻¹ with the sign that makes its scalar part ≥ 0 (eq. (19));
    ``q`` and ``q_d`` unit quaternions (w, x, y, z). Returns a 3-vector (world frame)."""
    qw, qx, qy, qz = q[0], q[1], q[2], q[3]
    dw, dx, dy, dz = q_d[0], q_d[1], q_d[2], q_d[3]
    ew = qw * dw + qx * dx + qy * dy + qz * dz
    ex = dw * qx - qw * dx - (qy * dz - qz * dy)
    ey = dw * qy - qw * dy - (qz * dx - qx * dz)
    ez = dw * qz - qw * dz - (qx * dy - qy * dx)
    if ew < 0.0:
        return np.array((-ex, -ey, -ez))
    return np.array((ex, ey, ez))


@kernel
def tool_axis(q: np.ndarray) -> np.ndarray:
    """The tool's z axis in world for the orientation ``q`` = (w, x, y, z) (3-vector)."""
    qw, qx, qy, qz = q[0], q[1], q[2], q[3]
    return np.array(
        (
            2.0 * (qx * qz + qw * qy),
            2.0 * (qy * qz - qw * qx),
            1.0 - 2.0 * (qx * qx + qy * qy),
        )
    )


@kernel
def orientation_potential(q: np.ndarray, q_d: np.ndarray, k_rot: float) -> float:
    """The orientation spring's potential 2 k_rot (1 − |η̃|) [J], η̃ the scalar part of
    Q ⊗ Q_d⁻¹ (eq. (24)): the torque −k_rot ε_e of eq. (19) is its negative gradient."""
    ew = q[0] * q_d[0] + q[1] * q_d[1] + q[2] * q_d[2] + q[3] * q_d[3]
    return 2.0 * k_rot * (1.0 - abs(ew))


@kernel
def impedance_law(
    J: np.ndarray,
    x: np.ndarray,
    gravity: np.ndarray,
    position: np.ndarray,
    quaternion: np.ndarray,
    pdx: float,
    pdy: float,
    pdz: float,
    vdx: float,
    vdy: float,
    vdz: float,
    adx: float,
    ady: float,
    adz: float,
    kvx: float,
    kvy: float,
    kvz: float,
    ffx: float,
    ffy: float,
    ffz: float,
    memory: np.ndarray,
    torque: np.ndarray,
    velocity: np.ndarray,
    angular_velocity: np.ndarray,
    lam: np.ndarray,
    null_damping: np.ndarray,
    null_space: np.ndarray,
    posture: np.ndarray,
    torque_limit: np.ndarray,
    k_fixed: np.ndarray,
    q_d: np.ndarray,
    frame: np.ndarray,
    gains: np.ndarray,
    tank: TankConstants,
    integrate: bool,
    refresh_in: float,
) -> tuple[float, float, float, float, float]:
    """One tick of the tank-based impedance law (eqs. (19)–(21)); writes ``torque``,
    ``velocity``, ``angular_velocity`` and ``memory`` in place.

    The translational stiffness and damping are diagonal in the task frame R = ``frame``
    (3×3, its columns the task axes in world; the identity for axis-aligned gains): with
    ẽ = Rᵀ (p − p_d), ṽ_d = Rᵀ ṗ_d, ṽ = Rᵀ ṗ, per task axis i: K_v,i clamped to
    [0, max_stiffness], s_i = √(min(1, K_i / k_d)) with K_i = K_v,i + K_f,i,
    d_i = d_p,min + (d_p − d_p,min) s_i, u_i = ṽ_i − s_i ṽ_d,i; the force on the arm is
    R (−d ⊙ u − (β_r K_v + K_f) ⊙ ẽ) − F_f. The tank (:func:`pa_drake.control.tank.tank_step_work`)
    books, in world, the work F(k−2) · (Δp − R (s ⊙ ṽ_d) Δt) of the spring force (paid) and of
    the damping force (half of it stored), with the demand −K_v ẽ · u Δt, and gives β_r; with
    ``integrate`` False (the initialization) p_t is kept.

    Orientation: ``q_d`` is the target Q_d. The law turns the applied Q_d towards it, by at most
    ω_d,max Δt per tick (``orientation_rate``, a slerp), only while the tank can pay
    (β_r of the last tick > 0; else the Q_d of the last tick is held) and books the energy the
    move puts into the orientation spring, V(Q, Q_d,new) − V(Q, Q_d,old) with
    V = 2 k_rot (1 − |η̃|) (:func:`orientation_potential`), with the spring work (0 for a
    constant Q_d). Then the wrench
    w = [−k_rot ε_e − D_r ω; R (−d ⊙ u − (β_r K_v + K_f) ⊙ ẽ) − F_f] (+ Λ[:, 3:] R (s ⊙ Rᵀ p̈_d)
    when p̈_d ≠ 0), D_r = d_r I + (d_roll − d_r) a aᵀ with a the tool axis, and
    τ = Jᵀ w − S q̇ (+ N K_n (q_0 − q)) − τ_g, saturated to ±``torque_limit``.

    Arguments: ``J`` (6×n, rows [ω; v]) the tool tip's Jacobian; ``x`` = [q; q̇] (2n);
    ``gravity`` τ_g, Drake's gravity generalized force (n); ``position`` p and ``quaternion``
    Q = (w, x, y, z) of the tool tip; p_d, ṗ_d, p̈_d and F_f (eqs. (26)–(27)) per world axis
    and K_v per task axis (floats, m, m/s, m/s², N, N/m); ``memory`` the law's memory
    (:data:`MEMORY_FIELDS`); ``torque`` (n), ``velocity`` (3, ṗ in world) and
    ``angular_velocity`` (3, the tool's ω in world) written here; ``lam`` Λ[:, 3:] (6×3),
    ``null_damping`` S = D_n N Nᵀ and ``null_space`` N (n×n; read only with k_null > 0),
    flattened row by row; ``posture`` q_0; ``torque_limit`` (n, N·m);
    ``k_fixed`` K_f per task axis (3, N/m); ``q_d`` the target Q_d; ``frame`` R;
    ``gains`` (:data:`GAINS_FIELDS`); ``tank`` (p̄_t, δ_p, ε); ``refresh_in`` the ticks before
    the next dynamics refresh.

    Returns (p_t, β_r, d_1, d_2, d_3) after this tick (d per task axis).
    """
    n = x.shape[0] // 2
    k_cap, k_ref = gains[_K_CAP], gains[_K_REF]
    d_min, d_span, dt = gains[_D_MIN], gains[_D_P] - gains[_D_MIN], gains[_DT]
    R = frame
    p_d = (pdx, pdy, pdz)
    v_d = (vdx, vdy, vdz)
    a_d = (adx, ady, adz)
    k_in = (kvx, kvy, kvz)
    f_f = (ffx, ffy, ffz)
    V = np.empty(6)
    for i in range(6):
        acc = 0.0
        for j in range(n):
            acc += J[i, j] * x[n + j]
        V[i] = acc
    # Task-frame components (Rᵀ · ): the error, the velocity and the reference's velocity.
    et = np.empty(3)
    vt = np.empty(3)
    vdt = np.empty(3)
    for i in range(3):
        et[i] = (
            R[0, i] * (position[0] - p_d[0])
            + R[1, i] * (position[1] - p_d[1])
            + R[2, i] * (position[2] - p_d[2])
        )
        vt[i] = R[0, i] * V[3] + R[1, i] * V[4] + R[2, i] * V[5]
        vdt[i] = R[0, i] * v_d[0] + R[1, i] * v_d[1] + R[2, i] * v_d[2]
    kv = np.empty(3)
    s = np.empty(3)
    d = np.empty(3)
    u = np.empty(3)
    sv = np.empty(3)  # s ⊙ ṽ_d
    demand = 0.0
    for i in range(3):
        k = k_in[i]
        k = 0.0 if k < 0.0 else (k_cap if k > k_cap else k)
        kv[i] = k
        s[i] = engagement(k + k_fixed[i], k_ref)
        d[i] = d_min + d_span * s[i]
        sv[i] = s[i] * vdt[i]
        u[i] = vt[i] - sv[i]
        demand += k * et[i] * u[i]
    spring_work = 0.0
    dissipated = 0.0
    for i in range(3):
        # Displacement of the error coordinates over the last period (world): the arm's, less
        # the reference's as the law is told it moves (R (s ⊙ ṽ_d), as in u).
        step = (
            position[i]
            - memory[_POSITION + i]
            - (R[i, 0] * sv[0] + R[i, 1] * sv[1] + R[i, 2] * sv[2]) * dt
        )
        spring_work += memory[_SPRING_BEFORE + i] * step
        dissipated += memory[_DAMPING_FORCE_BEFORE + i] * step
    # The orientation set-point: moved to the target while the tank can pay, its energy booked.
    k_rot, d_r = gains[_K_ROT], gains[_D_R]
    q_now = np.empty(4)
    for i in range(4):
        q_now[i] = memory[_DESIRED + i]
    moved = 0.0
    if memory[_BETA] > 0.0 and (
        q_d[0] != q_now[0] or q_d[1] != q_now[1] or q_d[2] != q_now[2] or q_d[3] != q_now[3]
    ):
        # Towards the target by at most ω_d,max Δt (slerp on the half angle).
        dot = q_d[0] * q_now[0] + q_d[1] * q_now[1] + q_d[2] * q_now[2] + q_d[3] * q_now[3]
        sign = 1.0 if dot >= 0.0 else -1.0
        half = math.acos(min(1.0, abs(dot)))
        limit = 0.5 * gains[_W_MAX] * dt
        a, b = 0.0, sign
        if half > limit:
            a = math.sin(half - limit) / math.sin(half)
            b = sign * math.sin(limit) / math.sin(half)
        q_new = np.empty(4)
        for i in range(4):
            q_new[i] = a * q_now[i] + b * q_d[i]
        moved = orientation_potential(quaternion, q_new, k_rot) - orientation_potential(
            quaternion, q_now, k_rot
        )
        for i in range(4):
            q_now[i] = q_new[i]
    energy = memory[_ENERGY]
    new_energy, beta = tank_step_work(energy, spring_work + moved, -dissipated, tank, -demand * dt)
    if not integrate:
        new_energy = energy

    eps = orientation_error(quaternion, q_now)
    axis = tool_axis(quaternion)
    roll = (gains[_D_ROLL] - d_r) * (axis[0] * V[0] + axis[1] * V[1] + axis[2] * V[2])
    ft = np.empty(3)  # the spring-damper force per task axis
    sp = np.empty(3)  # the variable spring's force per task axis
    dp = np.empty(3)  # the damping force per task axis
    for i in range(3):
        dp[i] = -d[i] * u[i]
        sp[i] = -beta * kv[i] * et[i]
        ft[i] = dp[i] - (beta * kv[i] + k_fixed[i]) * et[i]
    w = np.empty(6)
    for i in range(3):
        w[i] = -k_rot * eps[i] - d_r * V[i] - roll * axis[i]
        w[3 + i] = (R[i, 0] * ft[0] + R[i, 1] * ft[1] + R[i, 2] * ft[2]) - f_f[i]
    if adx != 0.0 or ady != 0.0 or adz != 0.0:  # + Λ [0; R (s ⊙ Rᵀ p̈_d)]
        sa = np.empty(3)
        for i in range(3):
            sa[i] = s[i] * (R[0, i] * a_d[0] + R[1, i] * a_d[1] + R[2, i] * a_d[2])
        a0 = R[0, 0] * sa[0] + R[0, 1] * sa[1] + R[0, 2] * sa[2]
        a1 = R[1, 0] * sa[0] + R[1, 1] * sa[1] + R[1, 2] * sa[2]
        a2 = R[2, 0] * sa[0] + R[2, 1] * sa[1] + R[2, 2] * sa[2]
        for i in range(6):
            w[i] += lam[3 * i] * a0 + lam[3 * i + 1] * a1 + lam[3 * i + 2] * a2
    k_null = gains[_K_NULL]
    for j in range(n):
        acc = 0.0
        for i in range(6):
            acc += w[i] * J[i, j]
        damp = 0.0
        for k in range(n):
            damp += null_damping[j * n + k] * x[n + k]
        t = acc - damp
        if k_null > 0.0:
            spring = 0.0
            for k in range(n):
                spring += null_space[j * n + k] * (k_null * (posture[k] - x[k]))
            t += spring
        t -= gravity[j]
        limit = torque_limit[j]
        torque[j] = min(max(t, -limit), limit)

    for i in range(3):
        velocity[i] = V[3 + i]
        angular_velocity[i] = V[i]
        memory[_SPRING_BEFORE + i] = memory[_SPRING + i]
        memory[_SPRING + i] = R[i, 0] * sp[0] + R[i, 1] * sp[1] + R[i, 2] * sp[2]
        memory[_DAMPING_FORCE_BEFORE + i] = memory[_DAMPING_FORCE + i]
        memory[_DAMPING_FORCE + i] = R[i, 0] * dp[0] + R[i, 1] * dp[1] + R[i, 2] * dp[2]
        memory[_DAMPING + i] = d[i]
        memory[_POSITION + i] = position[i]
    for i in range(4):
        memory[_DESIRED + i] = q_now[i]
    memory[_ENERGY] = new_energy
    memory[_FALLBACK] = 0.0
    memory[_BETA] = beta
    memory[_REFRESH] = refresh_in - 1.0
    return new_energy, beta, d[0], d[1], d[2]
