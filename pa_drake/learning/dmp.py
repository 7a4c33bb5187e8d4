"""Periodic dynamic movement primitive on a common phase, learned online by recursive least squares.

Eqs. (11)–(18) of the paper, for m task coordinates sharing one phase Φ:

* eq. (11) canonical system   Φ̇ = Ω,  Φ(0) = 0
* eq. (12) ż = Ω ( a_y (β_y (g − p_d) − z) + r Σ_j w_j Ψ_j(Φ) / Σ_j Ψ_j(Φ) )
* eq. (13) ṗ_d = Ω z
* eq. (14) Ψ_j(Φ) = exp( h (cos(Φ − c_j) − 1) ),  c_j = 2π (j − 1) / N,  h = (h/N) · N
* eq. (16) P_j ← P_j / (λ + Ψ_j P_j)     (eq. (16) rearranged: no division by Ψ_j, which underflows)
* eqs. (15), (17) w_j ← w_j + (1 − κ) Ψ_j P_j (f_d − w_j)   (P_j after its update, as in eq. (15))
* eq. (18) f_d = p̈ / Ω² − a_y ( β_y (g − p) − ṗ / Ω )     from the measured p, ṗ, p̈

Since eq. (16) does not depend on the coordinate i, one scalar P_j per kernel serves all m
coordinates (docs/design.md §3).  Eq. (16) is not gated by κ (as in the paper): P_j evolves with the
phase alone, never with the data or κ, also at κ = 1, so learning restarts with the same gains
whenever κ falls again.

Choices where the paper is silent:

* Discretisation at ``time_step`` (t_k = k·dt, inputs sampled at t_k and held):
  the transformation system (eqs. (12)–(13)) is stepped by semi-implicit Euler (z first, then p_d
  with the new z); the phase uses explicit Euler; the RLS pairs the sample f_d(t_k) with Ψ(Φ_k),
  i.e. the phase at the same instant.
* Forgetting in eq. (16) (``DmpParams.forgetting_basis``):

  - ``"phase"``: λ_Φ (``forgetting_per_period``) is the factor per period 2π of the
    phase, λ_dt = λ_Φ^(Ω dt / 2π) = exp(Ω dt ln λ_Φ / 2π) at each tick.  The memory is then
    1 / ln(1/λ_Φ) periods of the task at any frequency, so every kernel keeps the same share of
    its previous passes whether the task is slow or fast.
  - ``"sample"`` (default; the paper's per-sample λ): λ is the factor per reference period
    (``forgetting_period``, 1 ms for the paper's 1 kHz robot), rescaled to the control period,
    λ_dt = λ^(dt / forgetting_period): a memory of ≈ forgetting_period / (1 − λ) seconds,
    independent of ``time_step`` but not of the task's frequency.
* Φ is wrapped to [0, 2π] (Ψ is 2π-periodic; the ``phase`` output is the position on the cycle).
* Anchor g is an input port: the diagram connects the oscillators' DC terms α_{i,0}, which are
  estimated online (the midrange of p by default), freeze at κ = 1 and move when a task is
  demonstrated elsewhere (docs/design.md §3).
* Outputs are stored in the state at the end of each update, so they depend on the discrete
  state only: ``desired_velocity`` = Ω z_{k+1} and ``desired_acceleration`` = Ω ż_{k+1}, with
  ż_{k+1} from eq. (12) evaluated at the new state (z, p_d, Φ, w at k + 1) and Ω, g held from t_k.
  To avoid a second basis evaluation per tick, Ψ(Φ) and the normalised forcing term are kept in
  the internal state group as well (they are functions of Φ and w, recomputed every update).
* The robot starts where it is: p_d(0) is set with :meth:`PeriodicDmp.set_initial_position`
  (default ``initial_position``, zero if omitted); z(0) = 0, w(0) = 0, P_j(0) = P(0),
  initial outputs ṗ_d = p̈_d = 0.
* Learning happens only when it is well defined: with κ ≥ 1 (gate 0) the measured inputs are not
  read at all; a non-finite f_d (e.g. a NaN measurement) skips the weight update for that tick.
  κ is clipped to [0, 1]; a non-finite κ gives the gate 0.  If Ω is not finite and > 0, or g is
  not finite, the tick holds the whole state (time stops for the primitive) and the velocity and
  acceleration outputs read 0.

Units: p, p_d, g in metres; ṗ_d in m/s; p̈_d in m/s²; Ω in rad/s; Φ in rad; z in metres (the
scaled velocity ṗ_d / Ω); w and f_d in metres (eq. (18) divides accelerations by Ω²).

Ports of :class:`PeriodicDmp` (outputs are state output ports):

=============================== ====== ========================================================
input ``common_frequency``        1    Ω [rad/s]
input ``anchor``                  m    g [m]
input ``automation_level``        1    κ
input ``measured_position``       m    p [m]
input ``measured_velocity``       m    ṗ [m/s]
input ``measured_acceleration``   m    p̈ [m/s²]
output ``desired_position``       m    p_d [m]
output ``desired_velocity``       m    ṗ_d = Ω z [m/s]
output ``desired_acceleration``   m    p̈_d = Ω ż [m/s²]
output ``phase``                  1    Φ ∈ [0, 2π] [rad]
output ``weights``              m·N    w, axis-major: entry i·N + j is w_{i,j} [m]
=============================== ====== ========================================================
"""

from __future__ import annotations

import math

import numpy as np
import numpy.typing as npt
from pydrake.systems.framework import Context, LeafSystem

from pa_drake.params import DmpParams, check_count, check_time_step, check_vector

TWO_PI = 2.0 * math.pi

_mul, _add, _sub, _div, _exp, _dot = (np.multiply, np.add, np.subtract, np.divide, np.exp, np.dot)
_reduce = np.add.reduce


# ------------------------------------------------------------------------------------------
# Numerical core (numpy arrays; usable without Drake)
# ------------------------------------------------------------------------------------------


def basis_centres(num_basis: int) -> np.ndarray:
    """c_j = 2π (j − 1) / N, j = 1..N (eq. (14)) [rad]."""
    return TWO_PI * np.arange(num_basis) / num_basis


def basis_functions(phase: float, centres: np.ndarray, width: float) -> np.ndarray:
    """Ψ_j(Φ) = exp(h (cos(Φ − c_j) − 1)) of eq. (14)."""
    return np.exp(width * (np.cos(phase - centres) - 1.0))


def basis_coefficients(centres: np.ndarray, width: float) -> np.ndarray:
    """(3, N) matrix C with [cos Φ, sin Φ, 1] · C = h (cos(Φ − c_j) − 1) for all j.

    Lets the exponent of eq. (14) be formed by one small matrix product instead of a cosine per
    kernel (used by :class:`PeriodicDmp`; identical to :func:`basis_functions` up to rounding).
    """
    return np.vstack(
        [width * np.cos(centres), width * np.sin(centres), np.full(centres.shape, -width)]
    )


def forcing_term(weights: np.ndarray, psi: np.ndarray) -> np.ndarray:
    """Σ_j w_j Ψ_j / Σ_j Ψ_j of eq. (12), for weights of shape (m, N) → (m,)."""
    return weights.dot(psi) / psi.sum()


def shape_target(
    p: np.ndarray | float,
    pdot: np.ndarray | float,
    pddot: np.ndarray | float,
    anchor: np.ndarray | float,
    frequency: float,
    alpha_y: float,
    beta_y: float,
) -> np.ndarray | float:
    """f_d = p̈/Ω² − a_y (β_y (g − p) − ṗ/Ω) of eq. (18) (arrays or floats; Ω > 0)."""
    return pddot / (frequency * frequency) - alpha_y * (beta_y * (anchor - p) - pdot / frequency)


def rls_update(
    weights: np.ndarray,
    covariance: np.ndarray,
    psi: np.ndarray,
    f_d: np.ndarray,
    gate: float,
    forgetting: float,
) -> None:
    """One RLS step of eqs. (15)–(17), in place.

    ``weights`` (m, N), ``covariance`` (N,) with one scalar P_j per kernel, ``psi`` (N,) the basis
    at the phase of the sample, ``f_d`` (m,) the target of eq. (18), ``gate`` = 1 − κ
    (eq. (17)), and ``forgetting`` the per-step λ.
    """
    covariance /= forgetting + psi * covariance  # eq. (16)
    if gate > 0.0:
        gain = gate * psi * covariance  # (1 − κ) Ψ_j P_j
        weights += gain * (np.reshape(f_d, (-1, 1)) - weights)  # eqs. (15), (17)


def transformation_step(
    p_d: np.ndarray,
    z: np.ndarray,
    anchor: np.ndarray | float,
    forcing: np.ndarray | float,
    frequency: float,
    dt: float,
    alpha_y: float,
    beta_y: float,
    amplitude: float = 1.0,
) -> tuple[np.ndarray, np.ndarray]:
    """Semi-implicit Euler step of eqs. (12)–(13); returns new (p_d, z) arrays."""
    zdot = frequency * (alpha_y * (beta_y * (anchor - p_d) - z) + amplitude * forcing)
    z_next = z + dt * zdot
    return p_d + dt * frequency * z_next, z_next


def _gate_from_level(kappa: float) -> float:
    """1 − κ with κ clipped to [0, 1]; a non-finite κ gives 0 (learning off)."""
    if kappa <= 0.0:
        return 1.0
    if kappa < 1.0:
        return 1.0 - kappa
    return 0.0  # κ ≥ 1 or NaN


# ------------------------------------------------------------------------------------------
# Drake system
# ------------------------------------------------------------------------------------------


class PeriodicDmp(LeafSystem):
    """m periodic DMPs on one phase, learned online by RLS and gated by κ (eqs. (11)–(18)).

    See the module docstring for the equations, the choices and the port list.

    Discrete state groups (``state_group(name)`` gives the index): ``desired_position`` (m),
    ``desired_velocity`` (m), ``desired_acceleration`` (m), ``phase`` (1), ``weights`` (m·N) and
    ``internal`` = [z (m), forcing term at Φ (m), P (N), Ψ(Φ) (N)].

    The system keeps a few numpy scratch buffers (overwritten before every use inside one update,
    so they never carry state between ticks or contexts); two contexts of one instance must
    therefore not be updated concurrently from different threads.
    """

    def __init__(
        self,
        num_axes: int,
        params: DmpParams | None = None,
        time_step: float = 1e-3,
        initial_position: npt.ArrayLike | None = None,
    ) -> None:
        super().__init__()
        m = check_count("num_axes", num_axes)
        self._dt = check_time_step(time_step)
        params = DmpParams() if params is None else params
        if not isinstance(params, DmpParams):
            raise TypeError(f"params must be a DmpParams, got {type(params).__name__}")
        params.validate()
        self._params = params
        N = int(params.num_basis)
        self._m, self._N = m, N
        self._ay = float(params.alpha_y)
        self._by = float(params.beta_y)
        self._r = float(params.amplitude)
        self._lam = float(params.forgetting) ** (self._dt / float(params.forgetting_period))
        # Per-period forgetting: λ_dt = exp(Ω · _lam_rate), _lam_rate = dt ln(λ_Φ) / 2π.
        self._per_phase = params.forgetting_basis == "phase"
        self._lam_rate = self._dt * math.log(float(params.forgetting_per_period)) / TWO_PI
        self._centres = basis_centres(N)
        self._width = float(params.basis_width)
        self._coef = basis_coefficients(self._centres, self._width)
        p0 = (
            np.zeros(m)
            if initial_position is None
            else check_vector("initial_position", initial_position, m)
        )

        self._u_freq = self.DeclareVectorInputPort("common_frequency", 1)
        self._u_anchor = self.DeclareVectorInputPort("anchor", m)
        self._u_kappa = self.DeclareVectorInputPort("automation_level", 1)
        self._u_p = self.DeclareVectorInputPort("measured_position", m)
        self._u_v = self.DeclareVectorInputPort("measured_velocity", m)
        self._u_a = self.DeclareVectorInputPort("measured_acceleration", m)

        internal0 = np.concatenate(
            [
                np.zeros(2 * m),
                np.full(N, float(params.initial_covariance)),
                basis_functions(0.0, self._centres, self._width),
            ]
        )
        self._groups = {}
        for name, value in (
            ("desired_position", p0.copy()),
            ("desired_velocity", np.zeros(m)),
            ("desired_acceleration", np.zeros(m)),
            ("phase", np.zeros(1)),
            ("weights", np.zeros(m * N)),
            ("internal", internal0),
        ):
            index = self.DeclareDiscreteState(value)
            self._groups[name] = int(index)
            if name != "internal":
                self.DeclareStateOutputPort(name, index)
        self._g_pos = self._groups["desired_position"]
        self._g_vel = self._groups["desired_velocity"]
        self._g_acc = self._groups["desired_acceleration"]
        self._g_phase = self._groups["phase"]
        self._g_w = self._groups["weights"]
        self._g_int = self._groups["internal"]

        # Scratch buffers: overwritten before every use within one update, never carry state.
        self._consts = (m, N, self._dt, self._ay, self._by, self._r)
        self._lam0 = np.array(self._lam)
        self._gate0 = np.array(1.0)
        self._trig = np.ones(3)
        self._tmp = np.empty(N)
        self._gain = np.empty(N)
        self._fd = np.empty((m, 1))
        self._fd_flat = self._fd.reshape(-1)
        self._diff = np.empty((m, N))
        # Everything the update needs, unpacked in one go.
        self._hot = (
            m,
            N,
            self._dt,
            self._ay,
            self._by,
            self._r,
            self._lam0,
            self._tmp,
            self._gain,
            self._fd,
            self._fd_flat,
            self._diff,
            self._trig,
            self._coef,
            self._u_freq,
            self._u_anchor,
            self._u_kappa,
            self._u_p,
            self._u_v,
            self._u_a,
            self._g_pos,
            self._g_vel,
            self._g_acc,
            self._g_phase,
            self._g_w,
            self._g_int,
            range(m),
        )
        self.DeclarePeriodicDiscreteUpdateEvent(self._dt, 0.0, self._update)

    # -- inspection -------------------------------------------------------------------------
    @property
    def num_axes(self) -> int:
        return self._m

    @property
    def num_basis(self) -> int:
        return self._N

    @property
    def time_step(self) -> float:
        return self._dt

    @property
    def params(self) -> DmpParams:
        return self._params

    def forgetting_per_step(self, frequency: float) -> float:
        """λ_dt, the factor of eq. (16) used at an update with Ω = ``frequency`` [rad/s]:
        λ_Φ^(Ω dt / 2π) (``forgetting_basis = "phase"``) or λ^(dt / forgetting_period)."""
        if self._per_phase:
            return math.exp(frequency * self._lam_rate)
        return self._lam

    @property
    def centres(self) -> np.ndarray:
        return self._centres.copy()

    @property
    def width(self) -> float:
        return self._width

    def state_group(self, name: str) -> int:
        """Index of the discrete state group ``name`` (see the class docstring)."""
        return self._groups[name]

    def weights(self, context: Context) -> np.ndarray:
        """w as an (m, N) array (a copy)."""
        return context.get_discrete_state(self._g_w).value().reshape(self._m, self._N).copy()

    def covariance(self, context: Context) -> np.ndarray:
        """P_j, j = 1..N (a copy)."""
        m, N = self._m, self._N
        return context.get_discrete_state(self._g_int).value()[2 * m : 2 * m + N].copy()

    # -- initial conditions -----------------------------------------------------------------
    def set_initial_position(self, context: Context, p0: npt.ArrayLike) -> None:
        """p_d(0) = p0 [m] in ``context`` (the robot starts where it is); z, ṗ_d, p̈_d are 0."""
        p0 = check_vector("p0", p0, self._m)
        context.get_mutable_discrete_state(self._g_pos).SetFromVector(p0)
        context.get_mutable_discrete_state(self._g_vel).SetFromVector(np.zeros(self._m))
        context.get_mutable_discrete_state(self._g_acc).SetFromVector(np.zeros(self._m))
        internal = context.get_discrete_state(self._g_int).value().copy()
        internal[: self._m] = 0.0
        context.get_mutable_discrete_state(self._g_int).SetFromVector(internal)

    # -- update -----------------------------------------------------------------------------
    def _update(self, context, discrete_state):
        # The DiscreteValues handed to the handler start as a copy of the current state, so a
        # group that is not written keeps its value.  Hot path: m-vectors as Python floats read
        # and written entry by entry (exporting a numpy view of a small vector costs more),
        # N-vectors with preallocated numpy calls (positional ``out``; scalars as 0-d arrays).
        (
            m,
            N,
            dt,
            ay,
            by,
            r,
            lam0,
            tmp,
            gain,
            fd_col,
            fd,
            diff,
            trig,
            coef,
            u_freq,
            u_anchor,
            u_kappa,
            u_p,
            u_v,
            u_a,
            g_pos,
            g_vel,
            g_acc,
            g_phase,
            g_w,
            g_int,
            axes,
        ) = self._hot
        freq = u_freq.EvalBasicVector(context).GetAtIndex(0)
        gv = u_anchor.EvalBasicVector(context)
        g = [gv.GetAtIndex(i) for i in axes]
        if not (freq > 0.0 and math.isfinite(freq) and math.isfinite(sum(g))):
            discrete_state.get_mutable_vector(g_vel).SetZero()
            discrete_state.get_mutable_vector(g_acc).SetZero()
            return
        kappa = u_kappa.EvalBasicVector(context).GetAtIndex(0)
        gate = 1.0 if kappa <= 0.0 else (1.0 - kappa if kappa < 1.0 else 0.0)  # NaN → 0

        internal = discrete_state.get_mutable_value(g_int)
        zf = internal[: 2 * m].tolist()
        cov = internal[2 * m : 2 * m + N]
        psi = internal[2 * m + N :]
        pos = discrete_state.get_mutable_vector(g_pos)
        phase_vec = discrete_state.get_mutable_vector(g_phase)

        # Transformation system, eqs. (12)–(13): semi-implicit Euler with Ψ(Φ_k) and w_k.
        wdt = dt * freq
        pd = [0.0] * m
        for i in axes:
            zi = zf[i]
            pdi = pos.GetAtIndex(i)
            zi += wdt * (ay * (by * (g[i] - pdi) - zi) + r * zf[m + i])
            pd[i] = pdi + wdt * zi
            zf[i] = zi
        # Canonical system, eq. (11).
        phase = (phase_vec.GetAtIndex(0) + wdt) % TWO_PI

        # RLS, eqs. (15)–(17): the sample at t_k paired with Ψ(Φ_k).
        if self._per_phase:
            lam0[()] = math.exp(freq * self._lam_rate)
        _mul(psi, cov, tmp)
        _add(tmp, lam0, tmp)
        _div(cov, tmp, cov)  # eq. (16)
        weights = discrete_state.get_mutable_value(g_w).reshape(m, N)
        if gate > 0.0:
            pv = u_p.EvalBasicVector(context)
            vv = u_v.EvalBasicVector(context)
            av = u_a.EvalBasicVector(context)
            inv_f = 1.0 / freq
            inv_f2 = inv_f * inv_f
            total = 0.0
            for i in axes:
                fdi = av.GetAtIndex(i) * inv_f2 - ay * (
                    by * (g[i] - pv.GetAtIndex(i)) - vv.GetAtIndex(i) * inv_f
                )  # eq. (18)
                fd[i] = fdi
                total += fdi
            if math.isfinite(total):
                _mul(psi, cov, gain)
                if gate < 1.0:
                    gate0 = self._gate0
                    gate0[()] = gate
                    _mul(gain, gate0, gain)  # (1 − κ) Ψ_j P_j
                _sub(fd_col, weights, diff)
                _mul(diff, gain, diff)
                _add(weights, diff, weights)  # eqs. (15), (17)

        # Basis (eq. (14)) and forcing term at the new phase, for the outputs and the next step.
        trig[0] = math.cos(phase)
        trig[1] = math.sin(phase)
        _dot(trig, coef, psi)
        _exp(psi, psi)
        inv_sum = 1.0 / _reduce(psi)
        wpsi = weights.dot(psi).tolist()
        vel = discrete_state.get_mutable_vector(g_vel)
        acc = discrete_state.get_mutable_vector(g_acc)
        ww = freq * freq
        for i in axes:
            fi = wpsi[i] * inv_sum
            zi = zf[i]
            pdi = pd[i]
            pos.SetAtIndex(i, pdi)
            vel.SetAtIndex(i, freq * zi)
            acc.SetAtIndex(i, ww * (ay * (by * (g[i] - pdi) - zi) + r * fi))  # Ω ż, eq. (12)
            zf[m + i] = fi
        internal[: 2 * m] = zf
        phase_vec.SetAtIndex(0, phase)
