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

from pa_drake.jit import kernel
from pa_drake.learning.oscillators import gate_from_level
from pa_drake.params import DmpParams, check_count, check_time_step, check_vector

TWO_PI = 2.0 * math.pi

#: The constants vector of :func:`dmp_step`, in order.
CONSTANT_FIELDS = (
    "time_step",  # s
    "alpha_y",  # a_y
    "beta_y",  # β_y
    "amplitude",  # r
    "forgetting",  # λ per step (forgetting_basis = "sample")
    "per_phase",  # 1: forgetting_basis = "phase"
    "forgetting_rate",  # dt ln(λ_Φ) / 2π: λ_dt = exp(Ω · forgetting_rate)
)
_DT, _AY, _BY, _R, _LAMBDA, _PER_PHASE, _LAMBDA_RATE = range(len(CONSTANT_FIELDS))


# ------------------------------------------------------------------------------------------
# Kernels (numba, pa_drake.jit): one per equation; the system calls dmp_step per tick
# ------------------------------------------------------------------------------------------


def basis_centres(num_basis: int) -> np.ndarray:
    """c_j = 2π (j − 1) / N, j = 1..N (eq. (14)) [rad]."""
    return TWO_PI * np.arange(num_basis) / num_basis


@kernel
def basis_into(phase: float, centres: np.ndarray, width: float, psi: np.ndarray) -> None:
    """Ψ_j(Φ) = exp(h (cos(Φ − c_j) − 1)) of eq. (14), written into ``psi`` (N)."""
    for j in range(centres.shape[0]):
        psi[j] = math.exp(width * (math.cos(phase - centres[j]) - 1.0))


@kernel
def basis_functions(phase: float, centres: np.ndarray, width: float) -> np.ndarray:
    """Ψ_j(Φ) of eq. (14) as a new array (:func:`basis_into`)."""
    psi = np.empty(centres.shape[0])
    basis_into(phase, centres, width, psi)
    return psi


@kernel
def forcing_into(weights: np.ndarray, psi: np.ndarray, out: np.ndarray) -> None:
    """Σ_j w_j Ψ_j / Σ_j Ψ_j of eq. (12), for weights of shape (m, N), written into ``out``."""
    m, n = weights.shape
    total = 0.0
    for j in range(n):
        total += psi[j]
    for i in range(m):
        acc = 0.0
        for j in range(n):
            acc += weights[i, j] * psi[j]
        out[i] = acc / total


@kernel
def forcing_term(weights: np.ndarray, psi: np.ndarray) -> np.ndarray:
    """The forcing term of eq. (12) as a new (m,) array (:func:`forcing_into`)."""
    out = np.empty(weights.shape[0])
    forcing_into(weights, psi, out)
    return out


@kernel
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


@kernel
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
    (eq. (17)), and ``forgetting`` the per-step λ.  P_j always evolves (eq. (16)); the weights
    only with ``gate`` > 0.
    """
    m, n = weights.shape
    for j in range(n):
        covariance[j] /= forgetting + psi[j] * covariance[j]  # eq. (16)
    if gate > 0.0:
        for j in range(n):
            gain = psi[j] * covariance[j] * gate  # (1 − κ) Ψ_j P_j
            for i in range(m):
                weights[i, j] += (f_d[i] - weights[i, j]) * gain  # eqs. (15), (17)


@kernel
def forgetting_factor(frequency: float, const: np.ndarray) -> float:
    """λ of eq. (16) for one tick at Ω = ``frequency``: λ_Φ^(Ω dt / 2π) per period of phase, or
    the fixed per-sample factor (``const``: :data:`CONSTANT_FIELDS`)."""
    if const[_PER_PHASE] != 0.0:
        return math.exp(frequency * const[_LAMBDA_RATE])
    return const[_LAMBDA]


@kernel
def transformation_step(
    p_d: np.ndarray | float,
    z: np.ndarray | float,
    anchor: np.ndarray | float,
    forcing: np.ndarray | float,
    frequency: float,
    dt: float,
    alpha_y: float,
    beta_y: float,
    amplitude: float = 1.0,
) -> tuple[np.ndarray | float, np.ndarray | float]:
    """Semi-implicit Euler step of eqs. (12)–(13) (arrays or floats); returns new (p_d, z)."""
    zdot = transformation_rate(p_d, z, anchor, forcing, frequency, alpha_y, beta_y, amplitude)
    z_next = z + dt * zdot
    return p_d + dt * frequency * z_next, z_next


@kernel
def transformation_rate(
    p_d: np.ndarray | float,
    z: np.ndarray | float,
    anchor: np.ndarray | float,
    forcing: np.ndarray | float,
    frequency: float,
    alpha_y: float,
    beta_y: float,
    amplitude: float = 1.0,
) -> np.ndarray | float:
    """ż = Ω (a_y (β_y (g − p_d) − z) + r f) of eq. (12) (arrays or floats)."""
    return frequency * (alpha_y * (beta_y * (anchor - p_d) - z) + amplitude * forcing)


@kernel
def dmp_step(
    freq: float,
    g: np.ndarray,
    gate: float,
    p: np.ndarray,
    v: np.ndarray,
    a: np.ndarray,
    pos: np.ndarray,
    vel: np.ndarray,
    acc: np.ndarray,
    phase: np.ndarray,
    weights: np.ndarray,
    internal: np.ndarray,
    centres: np.ndarray,
    width: float,
    const: np.ndarray,
) -> None:
    """One tick of the m DMPs (eqs. (11)–(18)), the state groups updated in place: ``pos``,
    ``vel``, ``acc`` (p_d, ṗ_d, p̈_d), ``phase`` (Φ, 1), ``weights`` (m N, axis-major),
    ``internal`` = [z (m), forcing term at Φ (m), P (N), Ψ(Φ) (N)]; ``const`` is
    :data:`CONSTANT_FIELDS`.  The transformation system steps with Ψ(Φ_k) and w_k, the RLS pairs
    the sample f_d(t_k) (from ``p``, ``v``, ``a``, read only with ``gate`` > 0) with Ψ(Φ_k); Ψ and
    the forcing term are then evaluated at Φ_{k+1} for the outputs and the next tick.  A
    non-finite or non-positive Ω, or a non-finite g, holds the state and zeroes ṗ_d, p̈_d."""
    m = pos.shape[0]
    n = centres.shape[0]
    anchor_sum = 0.0
    for i in range(m):
        anchor_sum += g[i]
    if not (freq > 0.0 and math.isfinite(freq) and math.isfinite(anchor_sum)):
        for i in range(m):
            vel[i] = 0.0
            acc[i] = 0.0
        return
    dt, ay, by, r = const[_DT], const[_AY], const[_BY], const[_R]
    z = internal[:m]
    forcing = internal[m : 2 * m]
    cov = internal[2 * m : 2 * m + n]
    psi = internal[2 * m + n :]
    # Eqs. (12)-(13) with Ψ(Φ_k) and w_k (the forcing term kept from the last tick).
    for i in range(m):
        pos[i], z[i] = transformation_step(pos[i], z[i], g[i], forcing[i], freq, dt, ay, by, r)
    phase[0] = (phase[0] + dt * freq) % TWO_PI  # eq. (11)
    lam = forgetting_factor(freq, const)
    w = weights.reshape(m, n)
    f_d = np.zeros(m)
    gain = gate
    if gate > 0.0:
        for i in range(m):
            f_d[i] = shape_target(p[i], v[i], a[i], g[i], freq, ay, by)  # eq. (18)
            if not math.isfinite(f_d[i]):
                gain = 0.0  # a non-finite sample: P evolves, the weights hold
    rls_update(w, cov, psi, f_d, gain, lam)
    basis_into(phase[0], centres, width, psi)
    forcing_into(w, psi, forcing)
    for i in range(m):
        vel[i] = freq * z[i]
        acc[i] = freq * transformation_rate(pos[i], z[i], g[i], forcing[i], freq, ay, by, r)


# ------------------------------------------------------------------------------------------
# Drake system
# ------------------------------------------------------------------------------------------


class PeriodicDmp(LeafSystem):
    """m periodic DMPs on one phase, learned online by RLS and gated by κ (eqs. (11)–(18)).

    See the module docstring for the equations, the choices and the port list.

    Discrete state groups (``state_group(name)`` gives the index): ``desired_position`` (m),
    ``desired_velocity`` (m), ``desired_acceleration`` (m), ``phase`` (1), ``weights`` (m·N) and
    ``internal`` = [z (m), forcing term at Φ (m), P (N), Ψ(Φ) (N)].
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
        self._centres = basis_centres(N)
        self._width = float(params.basis_width)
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

        constants = {
            "time_step": self._dt,
            "alpha_y": params.alpha_y,
            "beta_y": params.beta_y,
            "amplitude": params.amplitude,
            "forgetting": params.forgetting ** (self._dt / params.forgetting_period),
            "per_phase": params.forgetting_basis == "phase",
            # Per-period forgetting: λ_dt = exp(Ω · rate), rate = dt ln(λ_Φ) / 2π.
            "forgetting_rate": self._dt * math.log(params.forgetting_per_period) / TWO_PI,
        }
        self._const = np.array([float(constants[name]) for name in CONSTANT_FIELDS])
        self._no_sample = np.zeros(m)  # p, ṗ, p̈ when the gate is closed (not read)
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
        return forgetting_factor(frequency, self._const)

    @property
    def kernel_constants(self) -> np.ndarray:
        """The constants vector :func:`dmp_step` takes (:data:`CONSTANT_FIELDS`; a copy)."""
        return self._const.copy()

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
        # The DiscreteValues handed to the handler start as a copy of the current state; the
        # kernel rewrites the groups in place.  The measured inputs are evaluated only while
        # the gate is open (at κ = 1 nothing upstream of them is computed for the DMP).
        ds = discrete_state
        gate = gate_from_level(self._u_kappa.EvalBasicVector(context).GetAtIndex(0))
        if gate > 0.0:
            p = self._u_p.EvalBasicVector(context).value()
            v = self._u_v.EvalBasicVector(context).value()
            a = self._u_a.EvalBasicVector(context).value()
        else:
            p = v = a = self._no_sample
        dmp_step(
            self._u_freq.EvalBasicVector(context).GetAtIndex(0),
            self._u_anchor.EvalBasicVector(context).value(),
            gate,
            p,
            v,
            a,
            ds.get_mutable_value(self._g_pos),
            ds.get_mutable_value(self._g_vel),
            ds.get_mutable_value(self._g_acc),
            ds.get_mutable_value(self._g_phase),
            ds.get_mutable_value(self._g_w),
            ds.get_mutable_value(self._g_int),
            self._centres,
            self._width,
            self._const,
        )
