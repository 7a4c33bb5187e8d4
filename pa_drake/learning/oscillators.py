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
                                   coordinate with ω_i at the phase's rate (``_lock_step``)
=========================== ====== =========================================================
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np
import numpy.typing as npt
from pydrake.common.containers import namedview
from pydrake.systems.framework import Context, LeafSystem

from pa_drake.params import OscillatorParams, check_count, check_time_step, check_vector

TWO_PI = 2.0 * math.pi
MIDRANGE_BLOCK = 0.02  # s, block length of the midrange buffer (max/min kept per block)
_BIG = 1e300  # "no sample yet" marker of a block's running max/min
#: The ``basic_divisor`` state: k of Ω = min ω_i / k, the candidate k and how long it has held [s].
_Divisor = namedview("BasicDivisor", ["divisor", "pending", "held"])


# ------------------------------------------------------------------------------------------
# Numerical core (plain Python floats: m ≤ 3 and M = 1 are far too small for numpy to pay off)
# ------------------------------------------------------------------------------------------


def fourier_estimate(phi: float, alpha: Sequence[float], beta: Sequence[float]) -> float:
    """p̂ of eq. (8) for one axis: Σ_{c=0..M} α_c cos(cφ) + β_c sin(cφ).

    ``alpha`` and ``beta`` have M + 1 entries (index c); ``beta[0]`` is ignored.
    """
    c1 = math.cos(phi)
    s1 = math.sin(phi)
    est = alpha[0]
    ck, sk = c1, s1
    for c in range(1, len(alpha)):
        est += alpha[c] * ck + beta[c] * sk
        ck, sk = ck * c1 - sk * s1, sk * c1 + ck * s1
    return est


def oscillator_axis_step(
    phi: float,
    omega: float,
    alpha: Sequence[float],
    beta: Sequence[float],
    p: float,
    gate: float,
    dt: float,
    coupling: float,
    learning_rate: float,
    literal: bool,
    min_frequency: float,
    max_frequency: float,
    offset_learning_rate: float | None = None,
    frequency_gain: float = 1.0,
    error_limit: float = math.inf,
) -> tuple[float, float, list[float], list[float], float]:
    """One explicit-Euler step of eqs. (5)–(10) for one axis.

    ``gate`` is 1 − κ (already clipped to [0, 1]).  ``coupling`` is the gain k of the pull
    k e sin φ in eq. (5), and eq. (6) is ω̇ = −gate · frequency_gain · k e sin φ: the paper's form
    has k = a, frequency_gain = 1; the normalized form k = ν ω / Â, frequency_gain = (ν_ω / ν) ω,
    ``learning_rate`` η_n ω, and the error in the pull clipped to ±``error_limit`` = ±Â.
    ``alpha``/``beta`` hold α_{0..M}, β_{0..M} (β_0 unused, β_1 pinned to 0).  Returns
    ``(phi, omega, alpha, beta, error)`` after the step: φ wrapped to [0, 2π], ω clamped to
    [min_frequency, max_frequency], new lists for α and β, and the error e = p − p̂ evaluated
    before the step (eq. (7)).
    """
    num_harmonics = len(alpha) - 1
    c1 = math.cos(phi)
    s1 = math.sin(phi)
    # cos(cφ), sin(cφ) for c = 1..M by the angle-addition recurrence.
    cos_c = [1.0] * (num_harmonics + 1)
    sin_c = [0.0] * (num_harmonics + 1)
    est = alpha[0]
    ck, sk = c1, s1
    for c in range(1, num_harmonics + 1):
        cos_c[c] = ck
        sin_c[c] = sk
        est += alpha[c] * ck + beta[c] * sk
        ck, sk = ck * c1 - sk * s1, sk * c1 + ck * s1
    e = p - est
    if not math.isfinite(e):
        e = 0.0
    e_c = e if -error_limit < e < error_limit else math.copysign(error_limit, e)
    pull = coupling * e_c * s1  # a e sin φ
    if literal:
        phi_rate = gate * (omega - pull)  # eq. (5) as printed
    else:
        phi_rate = omega - gate * pull  # coupling-only gating
    omega_next = omega - dt * gate * frequency_gain * pull  # eq. (6)
    if omega_next < min_frequency:
        omega_next = min_frequency
    elif omega_next > max_frequency:
        omega_next = max_frequency
    phi_next = (phi + dt * phi_rate) % TWO_PI
    k = dt * gate * learning_rate * e
    alpha_next = [alpha[c] + k * cos_c[c] for c in range(num_harmonics + 1)]  # eq. (9)
    if offset_learning_rate is not None:  # eq. (9), c = 0
        alpha_next[0] = alpha[0] + dt * gate * offset_learning_rate * e
    beta_next = [0.0] * (num_harmonics + 1)
    for c in range(2, num_harmonics + 1):
        beta_next[c] = beta[c] + k * sin_c[c]  # eq. (10)
    return phi_next, omega_next, alpha_next, beta_next, e


def basic_divisor(
    freqs: Sequence[float], max_divisor: int, tolerance: float, min_frequency: float
) -> int:
    """The smallest k in 1..max_divisor for which every ω_i is a whole multiple n_i ≥ 1 of
    Ω_k = min ω_i / k within |ω_i − n_i Ω_k| ≤ tolerance · ω_i, with Ω_k ≥ min_frequency;
    1 (eq. (1)) if none is.  Ω = min ω_i / k is then the basic frequency: the lowest
    frequency whose period holds one period of every coordinate."""
    w_min = min(freqs)
    for k in range(1, max_divisor + 1):
        cand = w_min / k
        if cand < min_frequency:
            break
        if all(abs(w - max(round(w / cand), 1) * cand) <= tolerance * w for w in freqs):
            return k
    return 1


def gate_from_level(kappa: float) -> float:
    """1 − κ with κ clipped to [0, 1]; a non-finite κ gives 0 (learning off)."""
    if kappa <= 0.0:
        return 1.0
    if kappa < 1.0:
        return 1.0 - kappa
    return 0.0  # κ ≥ 1 or NaN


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
    """

    def __init__(
        self,
        num_axes: int,
        params: OscillatorParams | None = None,
        time_step: float = 1e-3,
        initial_offset: npt.ArrayLike | None = None,
    ) -> None:
        super().__init__()
        m = check_count("num_axes", num_axes)
        self._dt = check_time_step(time_step)
        params = OscillatorParams() if params is None else params
        if not isinstance(params, OscillatorParams):
            raise TypeError(f"params must be an OscillatorParams, got {type(params).__name__}")
        params.validate()
        self._params = params
        self._m = m
        self._M = int(params.num_harmonics)
        self._a = float(params.coupling)
        self._eta = float(params.learning_rate)
        self._eta0 = float(params.offset_learning_rate)
        self._literal = params.gating == "literal"
        self._wmin = float(params.min_frequency)
        self._wmax = float(params.max_frequency)
        self._centre_mode = params.offset_estimator  # "mean", "midrange" or "dc_law"
        self._midrange = self._centre_mode != "dc_law"  # centre from the buffer
        self._normalized = params.coupling_form == "normalized"
        self._averaged = params.frequency_average == "period"
        self._harmonic = params.basic_frequency == "harmonic"
        self._buffered = self._midrange or self._normalized or self._averaged  # buffer runs
        self._nu = float(params.normalized_coupling)
        self._eta_n = float(params.normalized_learning_rate)
        self._nu_w = float(params.normalized_frequency_gain)
        self._amp_min = float(params.amplitude_floor)
        self._k_c = float(params.midrange_window)
        self._tau_c = float(params.midrange_time_constant)
        # Buffer: per axis, max, min, sum and count of p over blocks of ``_block_steps`` ticks
        # (≈ MIDRANGE_BLOCK s), enough blocks for max(k_c, 1) periods at ω_min.
        self._block_steps = max(1, round(MIDRANGE_BLOCK / self._dt))
        self._block = self._block_steps * self._dt
        self._nblocks = math.ceil(max(self._k_c, 2.0) * TWO_PI / self._wmin / self._block) + 2
        self._triangles = {}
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
            (
                "lock",
                np.concatenate(
                    [np.zeros(2 * m), np.full(m, float(params.initial_frequency)), np.zeros(m)]
                ),
            ),
            ("lock_quality", np.zeros(1)),
        ):
            index = self.DeclareDiscreteState(value)
            self._groups[name] = int(index)
            if name not in (
                "internal",
                "midrange_filter",
                "midrange_blocks",
                "basic_divisor",
                "lock",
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
        self._rho0 = float(params.lock_residual)
        self._mu0 = float(params.lock_mismatch)
        self._locked_window = params.centre_window == "locked"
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
        """[c_1..c_m, running max_1..m, running min_1..m, tick count, write index,
        first filter stage s_1..m, running sum_1..m, running count_1..m, Â_1..m, running sum of
        ω_1..m, ω̄_1..m]."""
        m = len(offset0)
        w0 = float(self._params.initial_frequency)
        return np.concatenate(
            [
                offset0,
                np.full(m, -_BIG),
                np.full(m, _BIG),
                [0.0, 0.0],
                offset0,
                np.zeros(2 * m),
                np.full(m, self._amp_min),
                np.zeros(m),
                np.full(m, w0),
            ]
        )

    def _triangle(self, n):
        """Weights min(k + 1, 2n − 1 − k) of the blocks k = 0..2n − 2 back: a moving mean of n
        blocks applied twice (a constant, cached)."""
        tri = self._triangles.get(n)
        if tri is None:
            k = np.arange(2 * n - 1)
            tri = self._triangles[n] = np.minimum(k + 1, 2 * n - 1 - k).astype(float)
        return tri

    def _blocks0(self, offset0):
        """Per axis i (axis-major), five rows of ``_nblocks`` block values: max, min, sum and
        count of p_i, sum of ω_i; every block starts as one sample at p_i(0) and a block at
        ω(0)."""
        nb = self._nblocks
        ws = float(self._params.initial_frequency) * self._block_steps
        return np.concatenate(
            [
                np.concatenate(
                    [np.full(nb, c), np.full(nb, c), np.full(nb, c), np.ones(nb), np.full(nb, ws)]
                )
                for c in offset0
            ]
        )

    def set_initial_offset(self, context: Context, offset: npt.ArrayLike) -> None:
        """Set the DC terms α_{i,0} (and the estimate p̂ consistently) in ``context`` [m].

        Call it with p(0) before a run (docs/design.md §2); the diagram knows p(0) only then.
        """
        offset = check_vector("offset", offset, self._m)
        context.get_mutable_discrete_state(self._g_off).SetFromVector(offset)
        alpha, beta = self.fourier_coefficients(context)
        phi = self.phases(context)
        est = [fourier_estimate(phi[i], alpha[i], beta[i]) for i in range(self._m)]
        context.get_mutable_discrete_state(self._g_est).SetFromVector(est)
        context.get_mutable_discrete_state(self._g_mf).SetFromVector(self._filter0(offset))
        context.get_mutable_discrete_state(self._g_mb).SetFromVector(self._blocks0(offset))

    def _midrange_step(self, discrete_state, p, w, rate_c, w_win):
        """Advance the buffer by one tick (``w``: the ω_i before this tick's update) and the two
        filter stages (``rate_c`` per stage).  At the end of each block, c_i (the mean of p_i
        over the last period 2π/ω_i, or the midrange over the last k_c periods; ω_i of the
        windows is ``w_win``: ω_i, or with ``centre_window = "locked"`` its last locked value) and
        Â_i = max((max − min)/2 over the last k_c periods, Â_min) are recomputed.  Returns
        (second filter stage, which the centres α_{i,0} follow; Â), as lists of m floats.  The
        filter group is read and written once, as a list (cheaper than entry-wise numpy access
        at 1 kHz)."""
        m, nb_all = self._m, self._nblocks
        fv = discrete_state.get_mutable_value(self._g_mf)
        f = fv.tolist()
        ks, kn, ka = 4 * m + 2, 5 * m + 2, 6 * m + 2  # running sum, count, Â
        kw, kb = 7 * m + 2, 8 * m + 2  # running Σω, ω̄
        for i in range(m):
            f[kw + i] += w[i]
            pi = p[i]
            if math.isfinite(pi):
                if pi > f[m + i]:
                    f[m + i] = pi
                if pi < f[2 * m + i]:
                    f[2 * m + i] = pi
                f[ks + i] += pi
                f[kn + i] += 1.0
        f[3 * m] += 1.0
        if f[3 * m] >= self._block_steps:
            buf = discrete_state.get_mutable_value(self._g_mb).reshape(m, 5, nb_all)
            j = int(f[3 * m + 1])
            for i in range(m):
                buf[i, 0, j] = f[m + i]
                buf[i, 1, j] = f[2 * m + i]
                buf[i, 2, j] = f[ks + i]
                buf[i, 3, j] = f[kn + i]
                buf[i, 4, j] = f[kw + i]
                f[kw + i] = 0.0
                f[m + i] = -_BIG
                f[2 * m + i] = _BIG
                f[ks + i] = 0.0
                f[kn + i] = 0.0
            j = (j + 1) % nb_all
            f[3 * m] = 0.0
            f[3 * m + 1] = j
            for i in range(m):
                periods = TWO_PI / w_win[i] / self._block
                n1 = min(max(round(periods), 1), (nb_all - 1) // 2)
                idx1 = (j - 1 - np.arange(n1)) % nb_all
                f[kb + i] = buf[i, 4, idx1].sum() / (n1 * self._block_steps)
                n = min(max(math.ceil(self._k_c * periods), 1), nb_all)
                lo_j = j - n
                hi = max(
                    buf[i, 0, max(lo_j, 0) : j].max(initial=-_BIG),
                    buf[i, 0, lo_j:].max(initial=-_BIG) if lo_j < 0 else -_BIG,
                )
                lo = min(
                    buf[i, 1, max(lo_j, 0) : j].min(initial=_BIG),
                    buf[i, 1, lo_j:].min(initial=_BIG) if lo_j < 0 else _BIG,
                )
                if not (hi > -_BIG and lo < _BIG):
                    continue
                if self._centre_mode == "mean":
                    # Triangular weights over the last two periods (a period-long moving mean
                    # applied twice): zero weight on every harmonic of ω_i, and a mismatch ε
                    # between ω_i and the signal leaks only O(ε²) of the fundamental.
                    idx = (j - 1 - np.arange(2 * n1 - 1)) % nb_all
                    tri = self._triangle(n1)
                    count = tri.dot(buf[i, 3, idx])
                    c = tri.dot(buf[i, 2, idx]) / count if count > 0 else f[i]
                else:
                    c = 0.5 * (hi + lo)
                if math.isfinite(c):
                    f[i] = c
                half = 0.5 * (hi - lo)
                f[ka + i] = half if half > self._amp_min else self._amp_min
        # Two equal first-order stages (τ_c / 2 each): the anchor's velocity stays continuous.
        k = 3 * m + 2
        for i in range(m):
            st = f[k + i]
            st += rate_c * (f[i] - st)
            f[k + i] = st
        fv[:] = f
        return f[k : k + m], f[ka : ka + m], f[kb : kb + m]

    def _lock_step(self, discrete_state, w, pulls, errs, amp) -> None:
        """Lock quality q (``lock_quality``): per axis, a one-period mean (first order, time
        constant 2π/ω_i) of the coupling's pull relative to ω_i, μ_i = ⟨k e sin φ⟩/ω_i (how far
        ω_i is from the rate the phase runs at), and of e_i², whose root over Â_i is the fit's
        relative residual ρ_i; q = min_i clip(2 − max(ρ_i/ρ₀, |μ_i|/μ₀), 0, 1): 1 once every
        oscillator has locked and its ω_i matches, 0 while one has not (read by the role
        allocation's ``rise_gate``), and 0 until the means hold one period.  ρ_i is 0 without
        the Â buffer (``dc_law`` centre)."""
        m, dt = self._m, self._dt
        lk = discrete_state.get_mutable_value(self._g_lock)
        v = lk.tolist()
        q = 1.0
        for i in range(m):
            wi = w[i]
            r = dt * wi / TWO_PI
            v[i] += r * (pulls[i] / wi - v[i])
            v[m + i] += r * (errs[i] * errs[i] - v[m + i])
            rho = math.sqrt(v[m + i]) / amp[i] if amp is not None else 0.0
            qi = 2.0 - max(rho / self._rho0, abs(v[i]) / self._mu0)
            if v[3 * m + i] < TWO_PI:  # the means hold less than one period yet
                v[3 * m + i] += dt * wi
                qi = 0.0
            if not qi >= 0.0:  # also a NaN
                qi = 0.0
            if qi >= 0.5:
                v[2 * m + i] = wi  # the centre window's frequency (centre_window = "locked")
            if qi < q:
                q = qi
        lk[:] = v
        discrete_state.get_mutable_vector(self._g_q)[0] = q

    def _divisor_step(self, discrete_state, freqs, w_min) -> float:
        """The divisor k of Ω = min ω_i / k (``basic_frequency = "harmonic"``): the
        :func:`basic_divisor` of ``freqs`` becomes k once it has been the same for one period
        2π k / min ω_i of the basic frequency it gives (a ratio swept through 3/2 while the
        oscillators converge does not switch it)."""
        d = discrete_state.get_mutable_vector(self._g_div)
        view = _Divisor(d.get_mutable_value())
        p = self._params
        k = basic_divisor(freqs, int(p.harmonic_max_divisor), p.harmonic_tolerance, self._wmin)
        if k == view.divisor:
            view.held = 0.0
        elif k == view.pending:
            view.held += self._dt
            if view.held >= TWO_PI * k / w_min:
                view.divisor, view.held = float(k), 0.0
        else:
            view.pending, view.held = float(k), 0.0
        return view.divisor

    # -- update -----------------------------------------------------------------------------
    def _update(self, context, discrete_state):
        # The DiscreteValues handed to the handler start as a copy of the current state.
        m, M = self._m, self._M
        dt = self._dt
        gate = gate_from_level(self._kappa_port.EvalBasicVector(context)[0])
        p = self._p_port.EvalBasicVector(context)
        x = discrete_state.get_mutable_value(self._g_int)
        s = x.tolist()
        w = discrete_state.get_mutable_vector(self._g_w)
        off = discrete_state.get_mutable_vector(self._g_off)
        est = discrete_state.get_mutable_vector(self._g_est)
        a, eta, eta0, literal = self._a, self._eta, self._eta0, self._literal
        wmin, wmax = self._wmin, self._wmax
        common = wmax
        centre = amp = wbar = None
        if self._buffered:
            rate_c = min(1.0, 2.0 * dt * gate / self._tau_c)
            lk = discrete_state.get_value(self._g_lock)
            w_win = lk[2 * m :].tolist() if self._locked_window else [w[i] for i in range(m)]
            centre, amp, wbar = self._midrange_step(discrete_state, p, w, rate_c, w_win)
        if self._midrange:
            eta0 = 0.0
        else:
            centre = None
        # Gains per axis: the pull k_i e sin φ of eq. (5), ω̇ = −gate g_i k_i e sin φ (eq. (6)) and
        # the learning constant η_i of eqs. (9)–(10).
        if self._normalized:
            nu, eta_n = self._nu, self._eta_n
            k_phi = [nu * w[i] / amp[i] for i in range(m)]
            g_om = [self._nu_w / nu * w[i] for i in range(m)]
            etas = [eta_n * w[i] for i in range(m)]
            e_lim = amp
        else:
            k_phi = [a] * m
            g_om = [1.0] * m
            etas = [eta] * m
            e_lim = [math.inf] * m
        pulls = [0.0] * m
        errs = [0.0] * m
        if M == 1:
            # Specialised M = 1 (the paper's choice): same equations, no lists.
            for i in range(m):
                phi = s[i]
                a1 = s[m + i]
                a0 = off[i]
                omega = w[i]
                c1 = math.cos(phi)
                s1 = math.sin(phi)
                e = p[i] - a0 - a1 * c1
                if not math.isfinite(e):
                    e = 0.0
                lim = e_lim[i]
                e_c = e if -lim < e < lim else math.copysign(lim, e)
                pull = k_phi[i] * e_c * s1
                pulls[i], errs[i] = pull, e
                if literal:
                    phi = phi + dt * (gate * (omega - pull))
                else:
                    phi = phi + dt * (omega - gate * pull)
                omega -= dt * gate * g_om[i] * pull
                if omega < wmin:
                    omega = wmin
                elif omega > wmax:
                    omega = wmax
                phi %= TWO_PI
                k = dt * gate * etas[i] * e
                if centre is None:
                    a0 += dt * gate * eta0 * e
                else:
                    a0 += rate_c * (centre[i] - a0)
                a1 += k * c1
                x[i] = phi
                x[m + i] = a1
                off[i] = a0
                w[i] = omega
                est[i] = a0 + a1 * math.cos(phi)
                if omega < common:
                    common = omega
        else:
            ia = m
            ib = m + m * M
            for i in range(m):
                e_lim_i = e_lim[i]
                alpha = [off[i], *s[ia + i * M : ia + (i + 1) * M]]
                sin_old = math.sin(s[i])
                beta = [0.0, *s[ib + i * M : ib + (i + 1) * M]]
                phi, omega, alpha, beta, e = oscillator_axis_step(
                    s[i],
                    w[i],
                    alpha,
                    beta,
                    p[i],
                    gate,
                    dt,
                    k_phi[i],
                    etas[i],
                    literal,
                    wmin,
                    wmax,
                    eta0,
                    g_om[i],
                    e_lim[i],
                )
                e_c = e if -e_lim_i < e < e_lim_i else math.copysign(e_lim_i, e)
                pulls[i], errs[i] = k_phi[i] * e_c * sin_old, e
                s[i] = phi
                s[ia + i * M : ia + (i + 1) * M] = alpha[1:]
                s[ib + i * M : ib + (i + 1) * M] = beta[1:]
                if centre is not None:
                    alpha[0] = off[i] + rate_c * (centre[i] - off[i])
                off[i] = alpha[0]
                w[i] = omega
                est[i] = fourier_estimate(phi, alpha, beta)
                if omega < common:
                    common = omega
            x[:] = s
        if self._averaged:
            common = min(wbar)  # Ω = min ω̄_i
        self._lock_step(discrete_state, w, pulls, errs, amp)
        if self._harmonic:
            freqs = wbar if self._averaged else [w[i] for i in range(m)]
            common /= self._divisor_step(discrete_state, freqs, common)
        discrete_state.get_mutable_vector(self._g_W)[0] = common
