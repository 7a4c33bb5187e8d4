"""Adaptive frequency oscillators with a Fourier series, gated by the automation level.

Eqs. (1), (5)–(10) of the paper, one oscillator per learned task coordinate i = 1..m:

* eq. (5)  phase.  Two forms, chosen by ``OscillatorParams.gating``:

  - ``"literal"``   φ̇_i = (1 − κ) (ω_i − a e_i sin φ_i)              (eq. (5) as printed)
  - ``"coupling"``  φ̇_i = ω_i − (1 − κ) a e_i sin φ_i                 (default)

  With 0 < κ < 1 held, the literal form can only stay locked to a signal of frequency ω_true if
  (1 − κ) ω_i = ω_true, so its ω_i settles at ω_true / (1 − κ); the coupling form settles at
  ω_true.  Since Ω = min ω_i drives the DMP, the inflated frequency makes the DMP outrun the
  operator while κ rises (docs/design.md §2); the coupling form is therefore the default.  At
  κ = 1 the literal form stops the phase, the coupling form lets it run at ω_i.
* eq. (6)  frequency  ω̇_i = −(1 − κ) a e_i sin φ_i  (both forms).
* eq. (7)  error      e_i = p_i − p̂_i.
* eq. (8)  estimate   p̂_i = Σ_{c=0..M} α_{i,c} cos(c φ_i) + β_{i,c} sin(c φ_i).
* eq. (9)  α̇_{i,c} = (1 − κ) η cos(c φ_i) e_i
* eq. (10) β̇_{i,c} = (1 − κ) η sin(c φ_i) e_i,  for c ≥ 2.  β_{i,1} is pinned to 0
  (docs/design.md §2): it fixes the phase reference of the fundamental, so the phase locks with
  α_{i,1} > 0, and makes convergence robust over a wide range of initial ω.  (β_{i,0} multiplies
  sin 0 and is absent.)
* eq. (1)  Ω = min_i ω_i (``frequency_average = "none"``, default), or Ω = min_i ω̄_i
  (``"period"``), ω̄_i the mean of ω_i over its last period 2π/ω_i (block sums of the buffer
  below).  With M = 1 the harmonics of a shape stay in e_i and swing ω_i within every period
  about its mean; a moving mean over one period has zero gain at ω_i and all its harmonics.
  With ``basic_frequency = "harmonic"`` the minimum is divided by the smallest k ≤ k_max for
  which every ω_i is a whole multiple of min ω_i / k (:func:`basic_divisor`): eq. (1) assumes the
  slowest coordinate holds one task period, which is false for a 2:3 Lissajous curve (x at 2Ω,
  y at 3Ω: eq. (1) returns 2Ω).  A new k is taken once it has held for one period of the Ω it
  gives; k = 1 whenever the ratios are whole, so circles and figure 8s keep eq. (1).
  With ``frequency_axis_share`` ρ_a > 0, only the axes whose amplitude Â_i (below) is at least
  ρ_a max_j Â_j form Ω (:func:`voting_frequencies`): an axis that carries no task of its own
  locks on whatever is left on it, and eq. (1) would take that ω_i.

Frequency seed (``OscillatorParams.frequency_seed = "crossings"``, :func:`crossing_seed_step`):
the period T_i of each coordinate between upward crossings of p_i minus its low-pass (time
constant 1/ω_min), with hysteresis ±ρ_h E_i (E_i the smaller of its peaks on the two sides);
ω_i ← 2π/T_i when two successive T_i agree within ε_T, the axis is not locked (q_i < 1/2) and
ω_i is more than ε_ω from 2π/T_i, and the phase and the fit's first harmonic are set from the
same crossing.  Eqs. (5)–(6) only capture a frequency inside their locking range, which a small
task's approach can leave.  With ``centre_window = "locked"`` the same crossings run (seeding
only with the seed option) and the centre and amplitude windows span k_c periods of the slower
of the locked ω_i and 2π/T_i once two successive T_i agree within ε_T (:func:`window_frequency`).
With ``harmonic_learning = "at_period"`` eqs. (9)–(10) learn the harmonics c ≥ 2 only while ω_i
is within ε_ω of that steady 2π/T_i (:func:`at_own_period`), and clear them otherwise: with
M ≥ 2 an oscillator at a fraction of a coordinate's frequency fits it by a harmonic and can
settle there.

Compiled (:mod:`pa_drake.jit`): the system calls :func:`oscillators_step` once per tick, which
runs :func:`centre_buffer_step`, :func:`axis_step` per axis, :func:`crossing_seed_step`,
:func:`lock_step` and :func:`divisor_step` on the state groups in place.

Coupling form (``OscillatorParams.coupling_form``).  ``"paper"`` (default) uses a e_i sin φ_i
and η as written above.  In it the pull a e is in metres, so the phase loop's gain a·A/2 (A the
amplitude) and the ripple it leaves in ω scale with the task's size, and its speed in periods
with 1/ω.  ``"normalized"`` writes every law per radian of phase and per unit relative error
r_i = clip(e_i / Â_i, −1, 1), Â_i = max((max − min)/2 of p_i over the last k_c periods,
amplitude_floor):

* eq. (5)  φ̇_i = ω_i (1 − (1 − κ) ν r_i sin φ_i)                  (coupling gating)
* eq. (6)  ω̇_i = −(1 − κ) ν_ω ω_i² r_i sin φ_i,  i.e. d ln ω_i / dφ ≈ −(1 − κ) ν_ω r_i sin φ_i
* eqs. (9), (10) with η = η_n ω_i.

Averaged over a period for p = A cos θ (p̂ locked, ψ = φ − θ), the phase error obeys
ψ'' + (ν/2) ψ' + (ν_ω/2) ψ = 0 in the phase variable: the same dynamics in periods for every
size and frequency (damping ratio ν / (4 √(ν_ω/2)), 0.5 with the defaults).  With ν ≤ 1 and
|r_i| ≤ 1, φ̇_i ≥ (1 − ν) ω_i ≥ 0: a constant error (a centre estimate still off after the task
moved) cannot stall or reverse the phase.  The clip acts only
in the transients (|e_i| < Â_i once p̂ follows p); α and β learn from the unclipped e_i.

Choices where the paper is silent, and known behaviour:

* Discretisation: explicit (forward) Euler at ``time_step``: every right-hand side is evaluated
  with the state and the inputs at t_k.  The phase is wrapped to [0, 2π] after each step (the
  estimate is 2π-periodic, and wrapping keeps full precision over long runs).
* Frequency clamp: after each step ω_i is projected onto [min_frequency, max_frequency] (an
  integrator with saturation: ω cannot wind up beyond the bounds).  The ``frequencies`` output
  is this clamped state, and Ω is the minimum of the clamped values.
* Automation level: κ is clipped to [0, 1] before forming the gate 1 − κ; a non-finite κ gives
  the gate 0 (no learning from a corrupted supervisor).
* A non-finite measured position on an axis suspends learning on that axis for the tick
  (e_i is taken as 0): ω, α, β hold and the phase runs at its uncoupled rate ((1 − κ) ω_i for
  the literal form, ω_i for the coupling form).
* Slow, small signals converge slowly (figures for ``offset_estimator = "dc_law"``): the phase
  loop's natural frequency is about √(a A / 2) (≈ 1.1 rad/s for a 5 cm amplitude A) and the DC
  term learns at η = 1/s, so below ≈ 1.5 rad/s
  the fast phase and the slow adaptation are no longer separated (α_{i,0} follows part of the
  signal).  With the paper's a, η a 5 cm signal at 2.4-4 rad/s settles within 2 % in ≈ 9 s, at
  1.2 rad/s in ≈ 33 s, and at 0.8 rad/s it kept wandering by ±6 %; 10 cm at 0.8 rad/s settles
  in ≈ 35 s (tests/test_oscillators.py).
* DC terms (``OscillatorParams.offset_estimator``).  ``"dc_law"`` learns α_{i,0} by eq. (9) with
  c = 0 at its own rate η₀.  That law reads the error through the phase: when a task is shown
  elsewhere (centre moved by d) the error holds a constant part d; once a d > ω the phase stalls
  at sin φ* = ω/(a d), eq. (6) then drags ω towards its clamp, and the stalled DC law converges
  to mean(p) − α_{i,1} cos φ*, not to the centre, so the stall sustains itself.  The default
  ``"midrange"`` does not use the phase: c_i = (max + min)/2 of p_i over the last
  k_c · 2π/ω_i seconds, which is the centre of any periodic signal (the figure 8's x and y
  included) once the window holds one period, reached in finite time.  p_i is kept as the
  max, min, sum and sample count of blocks of ``MIDRANGE_BLOCK`` s, with the sum of ω_i over each
  block (a ring buffer in the discrete state, long enough for max(k_c, 2) periods at ω_min); the
  windows, c_i, Â_i and ω̄_i are recomputed at the end of each block from ω_i.  α_{i,0}
  follows c_i through two first-order stages of τ_c/2 each, gated by 1 − κ (frozen at κ = 1, and
  the DMP anchor g = α_{·,0} keeps a continuous velocity).  The buffer records p at every κ;
  a non-finite p_i is left out of it (α_{i,0} keeps following the last centre).  ``"mean"``
  replaces the midrange by the mean of p_i with triangular weights over the last two periods
  2π/ω_i (a one-period moving mean applied twice): α_{i,0} of eq. (8) for any periodic signal,
  asymmetric ones included, where the midrange differs from it.
  Measured open-loop (paper form, a = 50, η = 1, ω(0) = 2 rad/s): time until Ω stays within
  3 % for 10 cm at 1.0 / 0.8 rad/s 8.9 / 9.1 s (DC law: 14.7 / 27.7 s), 5 cm at 2.4 rad/s
  6.1 s (5.1 s).
* The DC terms α_{i,0} should start at p_i(0) (docs/design.md §2); the constructor takes a default
  ``initial_offset`` and :meth:`AdaptiveFrequencyOscillators.set_initial_offset` sets it in a
  context at run time.  φ_i(0) = 0, ω_i(0) = initial_frequency, α_{i,c≥1}(0) = β_{i,c}(0) = 0.

Units: p, p̂, α, β in metres, φ in rad, ω and Ω in rad/s, a in 1/(m·s), η in 1/s.

Ports of :class:`AdaptiveFrequencyOscillators` (all outputs are slices of the discrete state
and depend on nothing else, so κ can be fed back without an algebraic loop):

=========================== ====== =========================================================
input ``measured_position``  m     p, the task coordinates to learn [m]
input ``automation_level``   1     κ
output ``frequencies``       m     ω_i, clamped to [min_frequency, max_frequency] [rad/s]
output ``common_frequency``  1     Ω, the basic frequency (eq. (1)) [rad/s]
output ``position_estimate`` m     p̂ of eq. (8) at the current state [m]
output ``offset``            m     the DC terms α_{i,0} [m]
output ``lock_quality``      1     q ∈ [0, 1]: 1 once every oscillator has locked on its
                                   coordinate with ω_i at the phase's rate (:func:`lock_step`)
=========================== ====== =========================================================
"""

from __future__ import annotations

import math

import numpy as np
import numpy.typing as npt
from pydrake.systems.framework import Context, LeafSystem

from pa_drake.jit import kernel
from pa_drake.params import (
    OscillatorParams,
    check_count,
    check_start_time,
    check_time_step,
    check_vector,
)

TWO_PI = 2.0 * math.pi
MIDRANGE_BLOCK = 0.02  # s, block length of the midrange buffer (max/min kept per block)
_BIG = 1e300  # "no sample yet" marker of a block's running max/min

#: Rows (m entries each) of the ``midrange_filter`` group, then its two counters.
FILTER_ROWS = (
    "centre",  # c_i, the last centre of the window [m]
    "running_max",  # max of p_i over the current block [m]
    "running_min",  # min of p_i over the current block [m]
    "stage",  # first of the two filter stages α_{i,0} follows [m]
    "running_sum",  # Σ p_i over the current block [m]
    "running_count",  # finite samples of p_i in the current block
    "amplitude",  # Â_i [m]
    "running_omega",  # Σ ω_i over the current block [rad/s]
    "mean_omega",  # ω̄_i, the mean of ω_i over its last period [rad/s]
    "running_error_sq",  # Σ e_i² over the current block [m²]
    "phase_total",  # Φ_i, the phase unwrapped since the start [rad]
)
FILTER_COUNTERS = ("tick", "block_index")  # ticks into the current block; the block written next
#: Rows (``_nblocks`` entries each, per axis) of the ``midrange_blocks`` ring buffer.
BLOCK_ROWS = ("max", "min", "sum", "count", "omega_sum", "error_sq_sum", "phase_end")
#: Rows (m entries each) of the ``lock`` group.
LOCK_ROWS = (
    "mismatch",  # μ_i = |1 − ⟨φ̇_i⟩/ω_i| over the last period (ω̄_i if eq. (1) takes it)
    "residual_sq",  # ⟨e_i²⟩ over the last period 2π/ω_i [m²]
    "locked_frequency",  # ω_i at the last tick its q_i was ≥ 0.5 [rad/s]
    "phase_held",  # phase the means have run for, up to 2π [rad]
    "quality",  # q_i of the axis at the last tick
)
#: Rows (m entries each) of the ``crossing`` group (``frequency_seed = "crossings"``).
CROSSING_ROWS = (
    "low_pass",  # first-order low-pass of p_i, time constant 1/ω_min [m]
    "envelope_up",  # E⁺_i, peak of p_i − low_pass above it, released over 2π/ω_min [m]
    "envelope_down",  # E⁻_i, the same below it [m]
    "side",  # −1 below −ρ_h E_i, +1 above +ρ_h E_i, 0 not yet either
    "since_up",  # s since the last upward crossing (−1: none yet)
    "period",  # T_i, the last period between upward crossings [s] (0: none)
    "previous_period",  # the one before [s]
    "since_seed",  # s since the last seed
)
#: The ``basic_divisor`` group: k of Ω = min ω_i / k, the candidate k and how long it held [s].
DIVISOR_FIELDS = ("divisor", "pending", "held")
#: The constants vector of :func:`oscillators_step`, in order.
CONSTANT_FIELDS = (
    "time_step",  # s
    "coupling",  # a, 1/(m·s)
    "learning_rate",  # η, 1/s
    "offset_learning_rate",  # η₀ of the DC law, 1/s (0 with a buffered centre)
    "literal",  # 1: eq. (5) as printed, 0: coupling gating
    "min_frequency",  # rad/s
    "max_frequency",  # rad/s
    "normalized",  # 1: coupling_form = "normalized"
    "normalized_coupling",  # ν
    "normalized_learning_rate",  # η_n
    "normalized_frequency_gain",  # ν_ω
    "amplitude_floor",  # Â_min, m
    "midrange_window",  # k_c, periods
    "midrange_time_constant",  # τ_c, s
    "block_steps",  # ticks per block of the buffer
    "centre_mode",  # 0: midrange, 1: mean, 2: DC law
    "averaged",  # 1: Ω from ω̄ (frequency_average = "period")
    "harmonic",  # 1: basic_frequency = "harmonic"
    "max_divisor",  # k_max
    "harmonic_tolerance",  # relative
    "lock_residual",  # ρ₀
    "lock_mismatch",  # μ₀
    "locked_window",  # 1: centre_window = "locked"
    "frequency_seed",  # 1: frequency_seed = "crossings"
    "seed_hysteresis",  # ρ_h
    "seed_agreement",  # ε_T
    "seed_mismatch",  # ε_ω
    "axis_share",  # ρ_a
    "harmonics_at_period",  # 1: harmonic_learning = "at_period"
)
(
    _DT,
    _A,
    _ETA,
    _ETA0,
    _LITERAL,
    _WMIN,
    _WMAX,
    _NORMALIZED,
    _NU,
    _ETA_N,
    _NU_W,
    _AMP_MIN,
    _K_C,
    _TAU_C,
    _BLOCK_STEPS,
    _CENTRE_MODE,
    _AVERAGED,
    _HARMONIC,
    _MAX_DIVISOR,
    _TOLERANCE,
    _RHO0,
    _MU0,
    _LOCKED_WINDOW,
    _SEED,
    _SEED_HYSTERESIS,
    _SEED_AGREEMENT,
    _SEED_MISMATCH,
    _AXIS_SHARE,
    _HARMONICS_AT_PERIOD,
) = range(len(CONSTANT_FIELDS))
_MIDRANGE, _MEAN, _DC_LAW = 0, 1, 2
(
    _F_CENTRE,
    _F_MAX,
    _F_MIN,
    _F_STAGE,
    _F_SUM,
    _F_COUNT,
    _F_AMP,
    _F_OMEGA,
    _F_MEAN_OMEGA,
    _F_ERROR_SQ,
    _F_PHASE,
) = range(len(FILTER_ROWS))
_B_MAX, _B_MIN, _B_SUM, _B_COUNT, _B_OMEGA, _B_ERROR_SQ, _B_PHASE = range(len(BLOCK_ROWS))
_L_MISMATCH, _L_RESIDUAL, _L_LOCKED, _L_HELD, _L_QUALITY = range(len(LOCK_ROWS))
(
    _C_LOW,
    _C_ENV_UP,
    _C_ENV_DOWN,
    _C_SIDE,
    _C_SINCE_UP,
    _C_PERIOD,
    _C_PREVIOUS,
    _C_SINCE_SEED,
) = range(len(CROSSING_ROWS))
_D_DIVISOR, _D_PENDING, _D_HELD = range(len(DIVISOR_FIELDS))


# ------------------------------------------------------------------------------------------
# Kernels (numba, pa_drake.jit): one per equation; the system calls oscillators_step per tick
# ------------------------------------------------------------------------------------------


@kernel
def gate_from_level(kappa: float) -> float:
    """1 − κ with κ clipped to [0, 1]; a non-finite κ gives 0 (learning off)."""
    if kappa <= 0.0:
        return 1.0
    if kappa < 1.0:
        return 1.0 - kappa
    return 0.0  # κ ≥ 1 or NaN


@kernel
def fourier_estimate(phi: float, alpha: np.ndarray, beta: np.ndarray) -> float:
    """p̂ of eq. (8) for one axis: Σ_{c=0..M} α_c cos(cφ) + β_c sin(cφ).

    ``alpha`` and ``beta`` have M + 1 entries (index c); ``beta[0]`` is ignored.
    """
    c1 = math.cos(phi)
    s1 = math.sin(phi)
    est = alpha[0]
    ck, sk = c1, s1
    for c in range(1, alpha.shape[0]):
        est += alpha[c] * ck + beta[c] * sk
        ck, sk = ck * c1 - sk * s1, sk * c1 + ck * s1
    return est


@kernel
def axis_step(
    phi: float,
    omega: float,
    alpha: np.ndarray,
    beta: np.ndarray,
    p: float,
    gate: float,
    dt: float,
    coupling: float,
    learning_rate: float,
    literal: bool,
    min_frequency: float,
    max_frequency: float,
    offset_learning_rate: float,
    frequency_gain: float,
    error_limit: float,
    harmonics: bool = True,
) -> tuple[float, float, float]:
    """One explicit-Euler step of eqs. (5)–(10) for one axis; ``alpha``, ``beta`` (α_{0..M},
    β_{0..M}: β_0 unused, β_1 pinned to 0) are updated in place.

    ``gate`` is 1 − κ (already clipped to [0, 1]).  ``coupling`` is the gain k of the pull
    k e sin φ in eq. (5), and eq. (6) is ω̇ = −gate · frequency_gain · k e sin φ: the paper's form
    has k = a, frequency_gain = 1; the normalized form k = ν ω / Â, frequency_gain = (ν_ω / ν) ω,
    ``learning_rate`` η_n ω, and the error in the pull clipped to ±``error_limit`` = ±Â.
    α_0 learns by eq. (9) with c = 0 at ``offset_learning_rate`` (0: held).  Returns
    ``(phi, omega, error)``: φ after the step wrapped to [0, 2π], ω clamped to
    [min_frequency, max_frequency] and e = p − p̂ evaluated before the step (eq. (7); 0 if not
    finite).  With ``harmonics`` False only c ≤ 1 learn (α_c, β_c for c ≥ 2 are left as they
    are).
    """
    c1 = math.cos(phi)
    s1 = math.sin(phi)
    e = p - fourier_estimate(phi, alpha, beta)
    if not math.isfinite(e):
        e = 0.0
    e_c = e if -error_limit < e < error_limit else math.copysign(error_limit, e)
    pull = coupling * e_c * s1  # a e sin φ
    if literal:
        phi_rate = gate * (omega - pull)  # eq. (5) as printed
    else:
        phi_rate = omega - gate * pull  # coupling-only gating
    omega_next = omega - dt * gate * frequency_gain * pull  # eq. (6)
    omega_next = min(max(omega_next, min_frequency), max_frequency)
    phi_next = (phi + dt * phi_rate) % TWO_PI
    k = dt * gate * learning_rate * e
    alpha[0] += dt * gate * offset_learning_rate * e  # eq. (9), c = 0
    ck, sk = c1, s1
    for c in range(1, alpha.shape[0] if harmonics else min(2, alpha.shape[0])):
        alpha[c] += k * ck  # eq. (9)
        if c >= 2:
            beta[c] += k * sk  # eq. (10)
        ck, sk = ck * c1 - sk * s1, sk * c1 + ck * s1
    return phi_next, omega_next, e


@kernel
def _smallest(values: np.ndarray) -> float:
    """The smallest entry of a non-empty vector."""
    low = values[0]
    for v in values:
        low = min(low, v)
    return low


@kernel
def voting_frequencies(freqs: np.ndarray, amp: np.ndarray, share: float) -> np.ndarray:
    """The entries of ``freqs`` whose axis moves with an amplitude Â_i at least ``share`` of
    the largest Â_j (``frequency_axis_share``): the axes that form Ω (never empty)."""
    return freqs[amp >= share * amp.max()]


@kernel
def basic_divisor(
    freqs: np.ndarray, max_divisor: int, tolerance: float, min_frequency: float
) -> int:
    """The smallest k in 1..max_divisor for which every ω_i is a whole multiple n_i ≥ 1 of
    Ω_k = min ω_i / k within |ω_i − n_i Ω_k| ≤ tolerance · ω_i, with Ω_k ≥ min_frequency;
    1 (eq. (1)) if none is.  Ω = min ω_i / k is then the basic frequency: the lowest
    frequency whose period holds one period of every coordinate."""
    w_min = _smallest(freqs)
    for k in range(1, max_divisor + 1):
        cand = w_min / k
        if cand < min_frequency:
            break
        whole = True
        for w in freqs:
            if abs(w - max(round(w / cand), 1) * cand) > tolerance * w:
                whole = False
        if whole:
            return k
    return 1


@kernel
def _window_extremes(row_max, row_min, j, n):
    """Max of ``row_max`` and min of ``row_min`` over the n ring-buffer blocks before j."""
    nb = row_max.shape[0]
    hi, lo = -_BIG, _BIG
    for k in range(n):
        b = (j - 1 - k) % nb
        hi = max(hi, row_max[b])
        lo = min(lo, row_min[b])
    return hi, lo


@kernel
def _triangular_mean(row_sum, row_count, j, n1, fallback):
    """Σ t_k sum_k / Σ t_k count_k over the 2 n1 − 1 blocks before j, t_k = min(k + 1,
    2 n1 − 1 − k): a moving mean of n1 blocks applied twice (``fallback`` if no sample)."""
    nb = row_sum.shape[0]
    total = count = 0.0
    for k in range(2 * n1 - 1):
        b = (j - 1 - k) % nb
        t = min(k + 1, 2 * n1 - 1 - k)
        total += t * row_sum[b]
        count += t * row_count[b]
    return total / count if count > 0.0 else fallback


@kernel
def _block_mean(row, j, n):
    """Mean of ``row`` over the n ring-buffer blocks before j."""
    nb = row.shape[0]
    total = 0.0
    for k in range(n):
        total += row[(j - 1 - k) % nb]
    return total / n


@kernel
def _lock_statistics(lock, buf, i, j, n, frequency, block_steps, dt):
    """Axis i's lock statistics over the n blocks before block j, into the ``lock`` rows
    (:func:`lock_step`): μ_i = |1 − ⟨φ̇_i⟩/``frequency``| and ⟨e_i²⟩."""
    nb, m = buf.shape[2], buf.shape[0]
    v = lock.reshape(len(LOCK_ROWS), m)
    v[_L_RESIDUAL, i] = _block_mean(buf[i, _B_ERROR_SQ], j, n) / block_steps
    rate = (buf[i, _B_PHASE, (j - 1) % nb] - buf[i, _B_PHASE, (j - 1 - n) % nb]) / (
        n * block_steps * dt
    )
    v[_L_MISMATCH, i] = abs(1.0 - rate / frequency)


@kernel
def steady_period(cross, i, m, agreement):
    """T_i, axis i's last period between upward crossings, if the one before agrees with it
    within ``agreement`` (relative); 0 otherwise (fewer than two periods yet, or unsteady)."""
    period = cross[_C_PERIOD * m + i]
    previous = cross[_C_PREVIOUS * m + i]
    if period > 0.0 and previous > 0.0 and abs(period - previous) <= agreement * period:
        return period
    return 0.0


@kernel
def clear_harmonics(internal, i, m):
    """α_{i,c} and β_{i,c} for c = 2..M set to 0 in ``internal`` (the layout of
    :func:`oscillators_step`)."""
    M = (internal.shape[0] // m - 1) // 2
    for c in range(2, M + 1):
        internal[m + i * M + c - 1] = 0.0
        internal[m + m * M + i * M + c - 1] = 0.0


@kernel
def window_frequency(lock, cross, i, m, agreement):
    """The frequency axis i's centre and amplitude windows are periods of with
    ``centre_window = "locked"``: the ω_i of the last tick it was locked, or the coordinate's own
    crossing period 2π/T_i when that is slower and steady (the last two periods agree within
    ``agreement``): a window shorter than the period it has to hold gives a centre that moves
    with the signal, and a transient (the task moved) makes one long period."""
    locked = lock[_L_LOCKED * m + i]
    period = steady_period(cross, i, m, agreement)
    return min(locked, TWO_PI / period) if period > 0.0 else locked


@kernel
def centre_buffer_step(filt, blocks, lock, cross, p, w, rate_c, const):
    """Advance the centre buffer by one tick (``w``: ω_i before this tick's update) and the two
    filter stages (``rate_c`` per stage), in place.  ``filt`` is the ``midrange_filter`` group
    (:data:`FILTER_ROWS` × m, then :data:`FILTER_COUNTERS`), ``blocks`` the ring buffer (per axis
    :data:`BLOCK_ROWS` × blocks).  At the end of each block, per axis: ω̄_i (the mean of ω_i over
    its last period), c_i (the midrange over the last k_c periods, or the triangular mean over the
    last two periods 2π/ω_i) and Â_i = max((max − min)/2 over the last k_c periods, Â_min),
    with the windows at :func:`window_frequency` (ω_i itself unless ``centre_window =
    "locked"``); and over the same last period the lock statistics of
    :func:`lock_step` into ``lock``: ⟨φ̇_i⟩, the phase's advance over the period divided by its
    length, against the ω_i eq. (1) takes (ω̄_i with ``frequency_average``), and ⟨e_i²⟩."""
    m = p.shape[0]
    f = filt[: len(FILTER_ROWS) * m].reshape(len(FILTER_ROWS), m)
    nb = blocks.shape[0] // (len(BLOCK_ROWS) * m)
    buf = blocks.reshape(m, len(BLOCK_ROWS), nb)
    tick = len(FILTER_ROWS) * m
    for i in range(m):
        f[_F_OMEGA, i] += w[i]
        if math.isfinite(p[i]):
            f[_F_MAX, i] = max(f[_F_MAX, i], p[i])
            f[_F_MIN, i] = min(f[_F_MIN, i], p[i])
            f[_F_SUM, i] += p[i]
            f[_F_COUNT, i] += 1.0
    filt[tick] += 1.0
    if filt[tick] >= const[_BLOCK_STEPS]:
        j = int(filt[tick + 1])
        for i in range(m):  # the finished block into the ring; a new block starts empty
            buf[i, _B_MAX, j], f[_F_MAX, i] = f[_F_MAX, i], -_BIG
            buf[i, _B_MIN, j], f[_F_MIN, i] = f[_F_MIN, i], _BIG
            buf[i, _B_SUM, j], f[_F_SUM, i] = f[_F_SUM, i], 0.0
            buf[i, _B_COUNT, j], f[_F_COUNT, i] = f[_F_COUNT, i], 0.0
            buf[i, _B_OMEGA, j], f[_F_OMEGA, i] = f[_F_OMEGA, i], 0.0
            buf[i, _B_ERROR_SQ, j], f[_F_ERROR_SQ, i] = f[_F_ERROR_SQ, i], 0.0
            buf[i, _B_PHASE, j] = f[_F_PHASE, i]
        j = (j + 1) % nb
        filt[tick] = 0.0
        filt[tick + 1] = j
        block = const[_BLOCK_STEPS] * const[_DT]
        for i in range(m):
            w_win = w[i]
            if const[_LOCKED_WINDOW] != 0.0:
                w_win = window_frequency(lock, cross, i, m, const[_SEED_AGREEMENT])
            periods = TWO_PI / w_win / block
            n1 = min(max(round(periods), 1), (nb - 1) // 2)
            steps = const[_BLOCK_STEPS]
            f[_F_MEAN_OMEGA, i] = _block_mean(buf[i, _B_OMEGA], j, n1) / steps
            used = f[_F_MEAN_OMEGA, i] if const[_AVERAGED] != 0.0 else w[i]  # eq. (1) takes it
            _lock_statistics(lock, buf, i, j, n1, used, steps, const[_DT])
            n = min(max(math.ceil(const[_K_C] * periods), 1), nb)
            hi, lo = _window_extremes(buf[i, _B_MAX], buf[i, _B_MIN], j, n)
            if not (hi > -_BIG and lo < _BIG):
                continue
            if const[_CENTRE_MODE] == _MEAN:
                c = _triangular_mean(buf[i, _B_SUM], buf[i, _B_COUNT], j, n1, f[_F_CENTRE, i])
            else:
                c = 0.5 * (hi + lo)
            if math.isfinite(c):
                f[_F_CENTRE, i] = c
            f[_F_AMP, i] = max(0.5 * (hi - lo), const[_AMP_MIN])
    # Two equal first-order stages (τ_c / 2 each): the anchor's velocity stays continuous.
    for i in range(m):
        f[_F_STAGE, i] += rate_c * (f[_F_CENTRE, i] - f[_F_STAGE, i])


@kernel
def lock_step(lock, w, amp, dt, rho0, mu0):
    """Lock quality q (the ``lock_quality`` output), ``lock`` (:data:`LOCK_ROWS` × m) updated in
    place.  Per axis, from the statistics of the last period (the centre buffer's, updated at the
    end of each block): μ_i = |1 − ⟨φ̇_i⟩/ω_i|, how far the ω_i eq. (1) takes (ω̄_i with the
    period mean) is from the rate the phase actually ran at, and ρ_i = √⟨e_i²⟩/Â_i, the fit's
    relative residual; q = min_i clip(2 − max(ρ_i/ρ₀, μ_i/μ₀), 0, 1): 1 once every oscillator has
    locked and its ω_i matches, 0 while one has not, and 0 until the axis has run one period
    since the start (or since a seed of :func:`crossing_seed_step`)."""
    m = w.shape[0]
    v = lock.reshape(len(LOCK_ROWS), m)
    q = 1.0
    for i in range(m):
        wi = w[i]
        rho = math.sqrt(v[_L_RESIDUAL, i]) / amp[i]
        qi = 2.0 - max(rho / rho0, v[_L_MISMATCH, i] / mu0)
        if v[_L_HELD, i] < TWO_PI:  # less than one period of statistics yet
            v[_L_HELD, i] += dt * wi
            qi = 0.0
        if not qi >= 0.0:  # also a NaN
            qi = 0.0
        if qi >= 0.5:
            v[_L_LOCKED, i] = wi  # the centre window's frequency (centre_window = "locked")
        v[_L_QUALITY, i] = qi
        q = min(q, qi)
    return min(q, 1.0)


@kernel
def divisor_step(div, freqs, dt, max_divisor, tolerance, min_frequency):
    """The divisor k of Ω = min ω_i / k (``basic_frequency = "harmonic"``), ``div``
    (:data:`DIVISOR_FIELDS`) updated in place: the :func:`basic_divisor` of ``freqs`` becomes k
    once it has been the same for one period 2π k / min ω_i of the basic frequency it gives (a
    ratio swept through 3/2 while the oscillators converge does not switch it)."""
    k = basic_divisor(freqs, max_divisor, tolerance, min_frequency)
    if k == div[_D_DIVISOR]:
        div[_D_HELD] = 0.0
    elif k == div[_D_PENDING]:
        div[_D_HELD] += dt
        if div[_D_HELD] >= TWO_PI * k / _smallest(freqs):
            div[_D_DIVISOR] = k
            div[_D_HELD] = 0.0
    else:
        div[_D_PENDING] = k
        div[_D_HELD] = 0.0
    return div[_D_DIVISOR]


@kernel
def at_own_period(cross, w, i, m, const):
    """Whether ω_i is at axis i's own period (``harmonic_learning = "at_period"``): its last two
    crossing periods T_i agree within ε_T and |ω_i T_i / 2π − 1| ≤ ε_ω.  An oscillator at a
    fraction of the coordinate's frequency (ω_i ≈ 2π/(2 T_i)) fits the movement by a harmonic
    c ≥ 2 as well as at 2π/T_i by c = 1; without crossings yet, the harmonics wait."""
    period = steady_period(cross, i, m, const[_SEED_AGREEMENT])
    return period > 0.0 and abs(w[i] * period / TWO_PI - 1.0) <= const[_SEED_MISMATCH]


@kernel
def crossing_seed_step(cross, p, w, internal, amp, lock, const):
    """The period of each coordinate from its own crossings (with ``frequency_seed =
    "crossings"`` or ``centre_window = "locked"``), and the seed of ω_i from it (with the
    former only); ``cross`` (:data:`CROSSING_ROWS` × m), ``w``, ``internal`` (the layout of
    :func:`oscillators_step`) and ``lock`` updated in place; ``amp`` is Â.

    Per axis: d_i = p_i − LP(p_i), LP a first-order low-pass with time constant 1/ω_min (the
    coordinate's centre whatever its period, for periods up to 2π/ω_min); the peaks on either
    side, E⁺_i = max(d_i, E⁺_i r) and E⁻_i = max(−d_i, E⁻_i r), r = 1 − dt ω_min / 2π, and
    E_i = min(E⁺_i, E⁻_i): a movement swings to both sides of its centre, a one-sided transient
    (the hand's approach, a task moved elsewhere: the low-pass catching up) only to one, so it
    does not raise the hysteresis above what the movement itself can cross.  An upward crossing
    is d_i rising above +ρ_h E_i after it was below −ρ_h E_i, at least 2π/ω_max after the last
    one (a faster one is chatter at the threshold, not a period), and T_i the time between two
    of them.  When two successive T_i agree within ε_T, the axis is not locked (q_i < 1/2),
    |ω_i T_i / 2π − 1| > ε_ω and no seed was made in the last two periods: ω_i ← 2π/T_i
    (clamped), and the axis's lock quality waits one period again.

    The seed also sets the phase, which the crossing measures as well: with p_i − c_i = A cos θ,
    d_i = A_d cos θ_d leads it by δ = atan(ω_min/ω_i) (the high-pass p − LP(p)) and crosses
    +ρ_h E_i ≈ ρ_h A_d rising at θ_d = asin(ρ_h) − π/2.  So φ_i ← asin(ρ_h) − π/2 − δ, the
    fit's first harmonic α_{i,1} cos φ_i ← Â_i cos φ_i (in phase with p_i, at its half-range),
    and the harmonics c ≥ 2 are cleared.  Left as they were, the phase and the fit of the old
    frequency (which also absorbed whatever moved p_i meanwhile: 3.5 Â after a 5 cm approach to
    a 5 mm circle) leave a residual whose pull drives ω_i away from the seed again within a
    period."""
    m = w.shape[0]
    M = (internal.shape[0] // m - 1) // 2
    dt, w_min, w_max = const[_DT], const[_WMIN], const[_WMAX]
    c = cross.reshape(len(CROSSING_ROWS), m)
    v = lock.reshape(len(LOCK_ROWS), m)
    decay = 1.0 - dt * w_min / TWO_PI
    for i in range(m):
        if not math.isfinite(p[i]):
            continue
        c[_C_LOW, i] += dt * w_min * (p[i] - c[_C_LOW, i])
        d = p[i] - c[_C_LOW, i]
        c[_C_ENV_UP, i] = max(d, c[_C_ENV_UP, i] * decay)
        c[_C_ENV_DOWN, i] = max(-d, c[_C_ENV_DOWN, i] * decay)
        h = const[_SEED_HYSTERESIS] * min(c[_C_ENV_UP, i], c[_C_ENV_DOWN, i])
        since_up = c[_C_SINCE_UP, i]
        if since_up >= 0.0:
            since_up += dt
            c[_C_SINCE_UP, i] = since_up
        c[_C_SINCE_SEED, i] += dt
        if d > h and c[_C_SIDE, i] < 0.0:
            c[_C_SIDE, i] = 1.0
            if since_up < 0.0:
                c[_C_SINCE_UP, i] = 0.0
            elif since_up * w_max >= TWO_PI:
                c[_C_PREVIOUS, i] = c[_C_PERIOD, i]
                c[_C_PERIOD, i] = since_up
                c[_C_SINCE_UP, i] = 0.0
        elif d < -h:
            c[_C_SIDE, i] = -1.0
        if c[_C_SINCE_UP, i] != 0.0 or const[_SEED] == 0.0:
            continue  # a seed only at an upward crossing (without the seed option: windows only)
        period = steady_period(cross, i, m, const[_SEED_AGREEMENT])
        if period == 0.0:
            continue
        seed = min(max(TWO_PI / period, w_min), w_max)
        off = abs(w[i] / seed - 1.0) > const[_SEED_MISMATCH]
        if off and v[_L_QUALITY, i] < 0.5 and c[_C_SINCE_SEED, i] >= 2.0 * period:
            w[i] = seed
            c[_C_SINCE_SEED, i] = 0.0
            v[_L_HELD, i] = 0.0
            theta = math.asin(const[_SEED_HYSTERESIS]) - 0.5 * math.pi - math.atan(w_min / seed)
            internal[i] = theta % TWO_PI
            internal[m + i * M] = amp[i]  # α_{i,1}
            clear_harmonics(internal, i, m)


@kernel
def oscillators_step(p, kappa, internal, w, offset, est, filt, blocks, lock, div, cross, const):
    """One tick of the m oscillators (eqs. (1), (5)–(10)), every state group updated in place:
    ``internal`` = [φ (m), α_{·,1..M} (m M), β_{·,1..M} (m M)], ``w`` = ω, ``offset`` = α_{·,0},
    ``est`` = p̂ at the new state, ``filt``/``blocks`` the centre buffer, ``lock``, ``div``,
    ``cross`` (the crossings of :func:`crossing_seed_step`, with ``frequency_seed``);
    ``const`` is :data:`CONSTANT_FIELDS`.  Returns (Ω, q)."""
    m = w.shape[0]
    M = (internal.shape[0] // m - 1) // 2
    dt = const[_DT]
    gate = gate_from_level(kappa)
    normalized = const[_NORMALIZED] != 0.0
    dc_law = const[_CENTRE_MODE] == _DC_LAW
    amp = filt[_F_AMP * m : (_F_AMP + 1) * m]  # Â (read after the buffer's step)
    rate_c = min(1.0, 2.0 * dt * gate / const[_TAU_C])
    centre_buffer_step(filt, blocks, lock, cross, p, w, rate_c, const)
    eta0 = const[_ETA0] if dc_law else 0.0
    alpha = np.zeros(M + 1)
    beta = np.zeros(M + 1)
    ia, ib = m, m + m * M  # where α_{·,1..M} and β_{·,1..M} start in ``internal``
    for i in range(m):
        # Gains: the pull k e sin φ of eq. (5), ω̇ = −gate g k e sin φ (eq. (6)), η of (9)–(10).
        if normalized:
            k_phi = const[_NU] * w[i] / amp[i]
            g_om = const[_NU_W] / const[_NU] * w[i]
            eta = const[_ETA_N] * w[i]
            e_lim = amp[i]
        else:
            k_phi, g_om, eta, e_lim = const[_A], 1.0, const[_ETA], math.inf
        harmonics = const[_HARMONICS_AT_PERIOD] == 0.0 or at_own_period(cross, w, i, m, const)
        if not harmonics:  # the fit is the first harmonic until ω_i is at the axis's period
            clear_harmonics(internal, i, m)
        alpha[0] = offset[i]
        for c in range(1, M + 1):
            alpha[c] = internal[ia + i * M + c - 1]
            beta[c] = internal[ib + i * M + c - 1] if c >= 2 else 0.0
        phi, omega, err = axis_step(
            internal[i],
            w[i],
            alpha,
            beta,
            p[i],
            gate,
            dt,
            k_phi,
            eta,
            const[_LITERAL] != 0.0,
            const[_WMIN],
            const[_WMAX],
            eta0,
            g_om,
            e_lim,
            harmonics,
        )
        if not dc_law:  # α_{i,0} follows the buffer's second stage
            stage = filt[_F_STAGE * m + i]
            alpha[0] = offset[i] + rate_c * (stage - offset[i])
        filt[_F_ERROR_SQ * m + i] += err * err
        filt[_F_PHASE * m + i] += (phi - internal[i] + math.pi) % TWO_PI - math.pi
        internal[i] = phi
        for c in range(1, M + 1):
            internal[ia + i * M + c - 1] = alpha[c]
            internal[ib + i * M + c - 1] = beta[c]
        offset[i] = alpha[0]
        w[i] = omega
        est[i] = fourier_estimate(phi, alpha, beta)
    if (const[_SEED] != 0.0 or const[_LOCKED_WINDOW] != 0.0) and gate > 0.0:
        crossing_seed_step(cross, p, w, internal, amp, lock, const)
    freqs = w  # Ω = min ω_i (eq. (1)), or min ω̄_i
    if const[_AVERAGED] != 0.0:
        freqs = filt[_F_MEAN_OMEGA * m : (_F_MEAN_OMEGA + 1) * m]
    if const[_AXIS_SHARE] > 0.0:
        freqs = voting_frequencies(freqs, amp, const[_AXIS_SHARE])
    common = _smallest(freqs)
    q = lock_step(lock, w, amp, dt, const[_RHO0], const[_MU0])
    if const[_HARMONIC] != 0.0:
        k = divisor_step(div, freqs, dt, int(const[_MAX_DIVISOR]), const[_TOLERANCE], const[_WMIN])
        common /= k
    return common, q


# ------------------------------------------------------------------------------------------
# Drake system
# ------------------------------------------------------------------------------------------


class AdaptiveFrequencyOscillators(LeafSystem):
    """m adaptive frequency oscillators with Fourier series, gated by κ (eqs. (1), (5)–(10)).

    See the module docstring for the equations, the choices and the port list.

    Discrete state groups (``state_group(name)`` gives the index): ``frequencies`` (ω, m),
    ``common_frequency`` (Ω, 1), ``position_estimate`` (p̂, m), ``offset`` (α_{·,0}, m) and
    ``internal`` = [φ_1..φ_m, then per axis i: α_{i,1..M}, β_{i,1..M}] (m (1 + 2M)).
    Ω and p̂ are stored (recomputed at the end of every step from the new state) so that every
    output is a plain state output port, computed without calling into Python.

    ``start_time`` [s]: before it the state holds (eqs. (5)–(10) start there), e.g. while the
    force law brings the sponge onto the table before a wiping demonstration
    (``OscillatorParams.learning_start = "demonstration"``).
    """

    def __init__(
        self,
        num_axes: int,
        params: OscillatorParams | None = None,
        time_step: float = 1e-3,
        initial_offset: npt.ArrayLike | None = None,
        *,
        start_time: float = 0.0,
    ) -> None:
        super().__init__()
        m = check_count("num_axes", num_axes)
        self._dt = check_time_step(time_step)
        self._start = check_start_time(start_time)
        params = OscillatorParams() if params is None else params
        if not isinstance(params, OscillatorParams):
            raise TypeError(f"params must be an OscillatorParams, got {type(params).__name__}")
        params.validate()
        self._params = params
        self._m = m
        self._M = int(params.num_harmonics)
        self._amp_min = float(params.amplitude_floor)
        normalized = params.coupling_form == "normalized"
        averaged = params.frequency_average == "period"
        # Buffer: per axis, max, min, sum and count of p over blocks of ``_block_steps`` ticks
        # (≈ MIDRANGE_BLOCK s), enough blocks for k_c periods at ω_min (the midrange and Â), or
        # two (the mean centre's triangular window, ω̄'s one period at half the buffer).
        self._block_steps = max(1, round(MIDRANGE_BLOCK / self._dt))
        block = self._block_steps * self._dt
        k_c, w_min = float(params.midrange_window), float(params.min_frequency)
        periods = max(k_c, 2.0) if params.offset_estimator == "mean" or averaged else k_c
        self._nblocks = math.ceil(periods * TWO_PI / w_min / block) + 2
        centre_mode = {"midrange": _MIDRANGE, "mean": _MEAN, "dc_law": _DC_LAW}
        constants = {
            "time_step": self._dt,
            "coupling": params.coupling,
            "learning_rate": params.learning_rate,
            "offset_learning_rate": params.offset_learning_rate,
            "literal": params.gating == "literal",
            "min_frequency": w_min,
            "max_frequency": params.max_frequency,
            "normalized": normalized,
            "normalized_coupling": params.normalized_coupling,
            "normalized_learning_rate": params.normalized_learning_rate,
            "normalized_frequency_gain": params.normalized_frequency_gain,
            "amplitude_floor": self._amp_min,
            "midrange_window": k_c,
            "midrange_time_constant": params.midrange_time_constant,
            "block_steps": self._block_steps,
            "centre_mode": centre_mode[params.offset_estimator],
            "averaged": averaged,
            "harmonic": params.basic_frequency == "harmonic",
            "max_divisor": params.harmonic_max_divisor,
            "harmonic_tolerance": params.harmonic_tolerance,
            "lock_residual": params.lock_residual,
            "lock_mismatch": params.lock_mismatch,
            "locked_window": params.centre_window == "locked",
            "frequency_seed": params.frequency_seed == "crossings",
            "seed_hysteresis": params.seed_hysteresis,
            "seed_agreement": params.seed_agreement,
            "seed_mismatch": params.seed_mismatch,
            "axis_share": params.frequency_axis_share,
            "harmonics_at_period": params.harmonic_learning == "at_period",
        }
        self._const = np.array([float(constants[name]) for name in CONSTANT_FIELDS])
        offset0 = (
            np.zeros(m)
            if initial_offset is None
            else check_vector("initial_offset", initial_offset, m)
        )

        self._p_port = self.DeclareVectorInputPort("measured_position", m)
        self._kappa_port = self.DeclareVectorInputPort("automation_level", 1)

        w0 = float(params.initial_frequency)
        internal0 = np.zeros(m * (1 + 2 * self._M))
        self._groups = {}
        for name, value in (
            ("frequencies", np.full(m, w0)),
            ("common_frequency", np.array([w0])),
            ("position_estimate", offset0.copy()),
            ("offset", offset0.copy()),
            ("internal", internal0),
            ("midrange_filter", self._filter0(offset0)),
            ("midrange_blocks", self._blocks0(offset0)),
            ("basic_divisor", np.array([1.0, 1.0, 0.0])),
            ("lock", self._lock0(m)),
            ("lock_quality", np.zeros(1)),
            ("crossing", self._crossing0(offset0)),
        ):
            index = self.DeclareDiscreteState(value)
            self._groups[name] = int(index)
            if name not in (
                "internal",
                "midrange_filter",
                "midrange_blocks",
                "basic_divisor",
                "lock",
                "crossing",
            ):
                self.DeclareStateOutputPort(name, index)
        self._g_w = self._groups["frequencies"]
        self._g_W = self._groups["common_frequency"]
        self._g_est = self._groups["position_estimate"]
        self._g_off = self._groups["offset"]
        self._g_int = self._groups["internal"]
        self._g_mf = self._groups["midrange_filter"]
        self._g_mb = self._groups["midrange_blocks"]
        self._g_div = self._groups["basic_divisor"]
        self._g_lock = self._groups["lock"]
        self._g_q = self._groups["lock_quality"]
        self._g_cross = self._groups["crossing"]
        self.DeclarePeriodicDiscreteUpdateEvent(self._dt, 0.0, self._update)

    # -- inspection -------------------------------------------------------------------------
    @property
    def num_axes(self) -> int:
        return self._m

    @property
    def time_step(self) -> float:
        return self._dt

    @property
    def params(self) -> OscillatorParams:
        return self._params

    def state_group(self, name: str) -> int:
        """Index of the discrete state group ``name`` (see the class docstring)."""
        return self._groups[name]

    def phases(self, context: Context) -> np.ndarray:
        """φ_i [rad] held in ``context``."""
        return context.get_discrete_state(self._g_int).value()[: self._m].copy()

    def fourier_coefficients(self, context: Context) -> tuple[np.ndarray, np.ndarray]:
        """(α, β) as (m, M + 1) arrays; column c is harmonic c (β[:, 0] ≡ 0, β[:, 1] ≡ 0)."""
        m, M = self._m, self._M
        x = context.get_discrete_state(self._g_int).value()
        alpha = np.empty((m, M + 1))
        beta = np.zeros((m, M + 1))
        alpha[:, 0] = context.get_discrete_state(self._g_off).value()
        alpha[:, 1:] = x[m : m + m * M].reshape(m, M)
        beta[:, 1:] = x[m + m * M :].reshape(m, M)
        return alpha, beta

    # -- initial conditions -----------------------------------------------------------------
    def _filter0(self, offset0):
        """The ``midrange_filter`` group (:data:`FILTER_ROWS` × m, then :data:`FILTER_COUNTERS`):
        centre and first stage at p(0), empty running block, Â = Â_min, ω̄ = ω(0)."""
        m = len(offset0)
        rows = np.zeros((len(FILTER_ROWS), m))
        rows[_F_CENTRE] = rows[_F_STAGE] = offset0
        rows[_F_MAX], rows[_F_MIN] = -_BIG, _BIG
        rows[_F_AMP] = self._amp_min
        rows[_F_MEAN_OMEGA] = float(self._params.initial_frequency)
        return np.concatenate([rows.ravel(), np.zeros(len(FILTER_COUNTERS))])

    def _lock0(self, m):
        """The ``lock`` group (:data:`LOCK_ROWS` × m): no statistics yet, ω locked at ω(0)."""
        rows = np.zeros((len(LOCK_ROWS), m))
        rows[_L_LOCKED] = float(self._params.initial_frequency)
        return rows.ravel()

    def _crossing0(self, offset0):
        """The ``crossing`` group (:data:`CROSSING_ROWS` × m): the low-pass at p(0), no crossing
        yet, no seed for long."""
        rows = np.zeros((len(CROSSING_ROWS), len(offset0)))
        rows[_C_LOW] = offset0
        rows[_C_SINCE_UP] = -1.0
        rows[_C_SINCE_SEED] = _BIG
        return rows.ravel()

    def _blocks0(self, offset0):
        """The ring buffer (per axis :data:`BLOCK_ROWS` × ``_nblocks``): every block starts as one
        sample at p_i(0), a block at ω(0), no error and the phase at 0."""
        buf = np.empty((len(offset0), len(BLOCK_ROWS), self._nblocks))
        for i, c in enumerate(offset0):
            buf[i, _B_MAX] = buf[i, _B_MIN] = buf[i, _B_SUM] = c
        buf[:, _B_COUNT] = 1.0
        buf[:, _B_OMEGA] = float(self._params.initial_frequency) * self._block_steps
        buf[:, _B_ERROR_SQ] = buf[:, _B_PHASE] = 0.0
        return buf.ravel()

    def set_initial_offset(self, context: Context, offset: npt.ArrayLike) -> None:
        """Set the DC terms α_{i,0} (and the estimate p̂ consistently) in ``context`` [m].

        Call it with p(0) before a run (docs/design.md §2); the diagram knows p(0) only then.
        """
        offset = check_vector("offset", offset, self._m)
        context.get_mutable_discrete_state(self._g_off).SetFromVector(offset)
        alpha, beta = self.fourier_coefficients(context)
        phi = self.phases(context)
        est = [fourier_estimate(float(phi[i]), alpha[i], beta[i]) for i in range(self._m)]
        context.get_mutable_discrete_state(self._g_est).SetFromVector(est)
        context.get_mutable_discrete_state(self._g_mf).SetFromVector(self._filter0(offset))
        context.get_mutable_discrete_state(self._g_mb).SetFromVector(self._blocks0(offset))
        context.get_mutable_discrete_state(self._g_cross).SetFromVector(self._crossing0(offset))

    # -- update -----------------------------------------------------------------------------
    def _update(self, context, discrete_state):
        # The DiscreteValues handed to the handler start as a copy of the current state; the
        # kernel rewrites the groups in place.
        if context.get_time() < self._start - 1e-9:
            return  # before ``start_time`` the state holds
        ds = discrete_state
        common, q = oscillators_step(
            self._p_port.EvalBasicVector(context).value(),
            self._kappa_port.EvalBasicVector(context).GetAtIndex(0),
            ds.get_mutable_value(self._g_int),
            ds.get_mutable_value(self._g_w),
            ds.get_mutable_value(self._g_off),
            ds.get_mutable_value(self._g_est),
            ds.get_mutable_value(self._g_mf),
            ds.get_mutable_value(self._g_mb),
            ds.get_mutable_value(self._g_lock),
            ds.get_mutable_value(self._g_div),
            ds.get_mutable_value(self._g_cross),
            self._const,
        )
        ds.get_mutable_vector(self._g_W).SetAtIndex(0, common)
        ds.get_mutable_vector(self._g_q).SetAtIndex(0, q)
