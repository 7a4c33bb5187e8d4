"""Typed parameters of the method, with the paper's Table 1 as defaults.

Every parameter is a dataclass field declared with :func:`param`, which records its symbol in the
paper, its unit, its valid range and where its default comes from. That metadata is the single
source of truth for

* validation: :meth:`Params.validate` raises :class:`ParameterError` naming the field, the value and
  the valid range;
* documentation: ``pa-drake params`` prints them as a table (``--markdown``: the table of
  docs/parameters.md).

The dataclasses load from YAML with ``pydrake.common.yaml.yaml_load_typed`` (unknown keys and wrong
types are rejected there); call :meth:`Params.validate` afterwards for the ranges.

Equation numbers refer to Dimeas, Kastritsi, Papageorgiou, Doulgeri, "Progressive Automation of
Periodic Movements".
"""

import dataclasses
import math
import textwrap
from collections.abc import Mapping
from typing import Any, ClassVar, Self

import numpy as np


class ParameterError(ValueError):
    """A parameter is out of its valid range (the message names field, value and range)."""


def param(
    default: Any,
    symbol: str,
    unit: str,
    doc: str,
    *,
    source: str = "Table 1",
    gt: float | None = None,
    ge: float | None = None,
    lt: float | None = None,
    le: float | None = None,
    choices: tuple[str, ...] | None = None,
) -> Any:
    """A dataclass field carrying the paper symbol, unit, range and provenance of a parameter.

    ``source`` is "Table 1" for the paper's values, otherwise a short reason for the choice.
    """
    meta = dict(
        symbol=symbol,
        unit=unit,
        doc=doc,
        source=source,
        gt=gt,
        ge=ge,
        lt=lt,
        le=le,
        choices=choices,
    )
    return dataclasses.field(default=default, metadata=meta)


def _range_text(meta: Mapping[str, Any]) -> str:
    if meta["choices"] is not None:
        return "one of " + ", ".join(repr(c) for c in meta["choices"])
    lo = hi = None
    if meta["gt"] is not None:
        lo = f"> {meta['gt']:g}"
    if meta["ge"] is not None:
        lo = f">= {meta['ge']:g}"
    if meta["lt"] is not None:
        hi = f"< {meta['lt']:g}"
    if meta["le"] is not None:
        hi = f"<= {meta['le']:g}"
    parts = [p for p in (lo, hi) if p]
    return " and ".join(parts) if parts else "any finite value"


def _check_value(owner: str, name: str, value: Any, meta: Mapping[str, Any]) -> None:
    where = f"{owner}.{name}"
    if meta["choices"] is not None:
        if value not in meta["choices"]:
            raise ParameterError(f"{where} = {value!r} is invalid: must be {_range_text(meta)}")
        return
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise ParameterError(f"{where} = {value!r} is invalid: must be a number")
    if not math.isfinite(value):
        raise ParameterError(
            f"{where} = {value!r} is invalid: must be finite and {_range_text(meta)}"
        )
    ok = (
        (meta["gt"] is None or value > meta["gt"])
        and (meta["ge"] is None or value >= meta["ge"])
        and (meta["lt"] is None or value < meta["lt"])
        and (meta["le"] is None or value <= meta["le"])
    )
    if not ok:
        raise ParameterError(f"{where} = {value!r} is out of range: must be {_range_text(meta)}")


class Params:
    """Mixin: range validation and documentation rows from the field metadata."""

    # Set by @dataclasses.dataclass on every subclass; declared so that type checkers accept
    # dataclasses.fields(self).
    __dataclass_fields__: ClassVar[dict[str, dataclasses.Field[Any]]]

    def validate(self, owner: str | None = None) -> Self:
        """Raise :class:`ParameterError` for the first out-of-range field; return ``self``."""
        owner = owner or type(self).__name__
        for f in dataclasses.fields(self):
            value = getattr(self, f.name)
            if isinstance(value, Params):
                value.validate(f"{owner}.{f.name}")
            elif "symbol" in f.metadata:
                _check_value(owner, f.name, value, f.metadata)
        self._validate_relations(owner)
        return self

    def _validate_relations(self, owner: str) -> None:
        """Checks that involve more than one field (override where needed)."""

    @classmethod
    def doc_rows(cls) -> list[dict]:
        """One dict per documented field: name, symbol, default, unit, range, doc, source."""
        rows = []
        for f in dataclasses.fields(cls):
            if "symbol" not in f.metadata:
                continue
            m = f.metadata
            rows.append(
                dict(
                    name=f"{cls.__name__}.{f.name}",
                    symbol=m["symbol"],
                    default=f.default,
                    unit=m["unit"],
                    range=_range_text(m),
                    doc=m["doc"],
                    source=m["source"],
                )
            )
        return rows


# --------------------------------------------------------------------------------------------
# Constructor-argument checks shared by the systems
# --------------------------------------------------------------------------------------------


def check_count(name: str, value: Any) -> int:
    """An integer ≥ 1 (e.g. a number of axes), or ValueError naming ``name`` and the value."""
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < 1:
        raise ValueError(f"{name} = {value!r} is invalid: must be an integer >= 1")
    return int(value)


def check_start_time(value: Any) -> float:
    """A finite time [s] before which a system holds its state, or ValueError naming the value."""
    if (
        isinstance(value, bool)
        or not isinstance(value, (int, float, np.floating))
        or not math.isfinite(value)
    ):
        raise ValueError(f"start_time = {value!r} is invalid: must be finite [s]")
    return float(value)


def check_time_step(value: Any) -> float:
    """A finite period > 0 [s], or ValueError naming the value."""
    if (
        isinstance(value, bool)
        or not isinstance(value, (int, float, np.floating))
        or not math.isfinite(value)
        or value <= 0
    ):
        raise ValueError(f"time_step = {value!r} is invalid: must be finite and > 0 [s]")
    return float(value)


def check_vector(name: str, value: Any, size: int) -> np.ndarray:
    """``size`` finite numbers as a float array, or ValueError naming ``name`` and the value."""
    try:
        v = np.asarray(value, dtype=float).reshape(-1)
    except (TypeError, ValueError):
        v = np.empty(0)
    if v.size != size or not np.all(np.isfinite(v)):
        raise ValueError(f"{name} = {value!r} is invalid: must be {size} finite numbers")
    return v


# --------------------------------------------------------------------------------------------
# Learning core (paper §2.2–2.4)
# --------------------------------------------------------------------------------------------


@dataclasses.dataclass
class OscillatorParams(Params):
    """Adaptive frequency oscillators with Fourier series, eqs. (1), (5)–(10)."""

    coupling: float = param(50.0, "a", "1/(m·s)", "coupling constant of eqs. (5)–(6)", gt=0)
    learning_rate: float = param(
        1.0, "η", "1/s", "Fourier amplitude learning constant, eqs. (9)–(10)", gt=0
    )
    offset_learning_rate: float = param(
        0.3,
        "η₀",
        "1/s",
        "learning constant of the DC terms α_{i,0} (eq. (9) with c = 0) if "
        "offset_estimator = 'dc_law'",
        source="chosen: eq. (9) uses η for every c; a DC rate well below the task frequencies "
        "keeps the offset from absorbing the oscillation (docs/design.md §10)",
        gt=0,
    )
    coupling_form: str = param(
        "paper",
        "-",
        "-",
        "form of the coupling in eqs. (5), (6), (9), (10): 'paper' uses a e_i sin φ_i and η as "
        "printed; 'normalized' uses ν ω_i r_i sin φ_i in eq. (5), ν_ω ω_i² r_i sin φ_i in eq. (6) "
        "and η_n ω_i in eqs. (9)–(10), with r_i = e_i/Â_i clipped to [-1, 1] and Â_i the "
        "half-range (max − min)/2 of p_i over the last k_c periods",
        source="chosen: the paper's form by default; a e is in metres, so the phase loop's gain "
        "scales with the task's size, which the normalized form removes (docs/design.md "
        "§10)",
        choices=("paper", "normalized"),
    )
    normalized_coupling: float = param(
        1.0,
        "ν",
        "-",
        "coupling of the normalized form, per radian of phase and unit relative error e_i/Â_i",
        source="chosen: ν ≤ 1 keeps the phase from stalling on a constant relative error "
        "|e/Â| < 1, which is the case whenever the centre estimate lies within the signal's "
        "range; at 5 cm and 2.4 rad/s it equals the paper's a·A/ω = 1.04",
        gt=0,
    )
    normalized_frequency_gain: float = param(
        0.5,
        "ν_ω",
        "-",
        "frequency adaptation of the normalized form, eq. (6): "
        "ω̇_i = −(1 − κ) ν_ω ω_i² r_i sin φ_i, per radian of phase and unit relative error",
        source="chosen: averaged over a period the phase error obeys ψ'' + (ν/2) ψ' + (ν_ω/2) ψ "
        "= 0 per radian of phase; ν_ω = ν/2 gives damping ratio 0.5 (the paper's a = 50 on a 5 "
        "cm circle at 2.4 rad/s gives ν = 1.04, ν_ω = 0.43, damping 0.56)",
        gt=0,
    )
    normalized_learning_rate: float = param(
        0.5,
        "η_n",
        "-",
        "Fourier learning constant of the normalized form, per radian of phase (η = η_n ω_i)",
        source="chosen: η_n ω(0) = 1/s, Table 1's η at the initial frequency",
        gt=0,
    )
    lock_residual: float = param(
        0.25,
        "ρ₀",
        "-",
        "lock quality: the RMS fit error e_i over a period, relative to Â_i, at which q starts "
        "to fall (q = 0 at 2ρ₀)",
        source="chosen: above the residual M = 1 leaves on a curve with 40 % harmonics "
        "(≈ 0.25), far below that of an oscillator that has not locked (1/√2 for a sinusoid)",
        gt=0,
    )
    lock_mismatch: float = param(
        0.03,
        "μ₀",
        "-",
        "lock quality: |1 − ⟨φ̇_i⟩/ω_i| over the last period (how far the ω_i eq. (1) takes, ω̄_i "
        "with frequency_average = 'period', is from the rate the phase actually ran at) at which "
        "q starts to fall (q = 0 at 2μ₀)",
        source="chosen: the 3 % frequency floor of the generalisation suite",
        gt=0,
    )
    frequency_seed: str = param(
        "none",
        "-",
        "-",
        "'crossings': an axis that is not locked (its lock quality < 1/2) has ω_i set to 2π/T_i "
        "when two successive periods T_i between upward crossings of its high-passed coordinate "
        "agree within seed_agreement and ω_i is more than seed_mismatch from 2π/T_i",
        source="chosen: eqs. (5)-(6) only capture a frequency within their locking range, which "
        "for a small task is narrower than the error the approach to it leaves (a 1 cm circle "
        "at 4 rad/s: ω on 0.6-0.8 rad/s for good); the crossings measure the period without "
        "the ω being learned (docs/design.md §8)",
        choices=("none", "crossings"),
    )
    seed_hysteresis: float = param(
        0.3,
        "ρ_h",
        "-",
        "crossing thresholds ±ρ_h E_i, E_i the smaller of the high-passed p_i's peaks above "
        "and below its centre, each released over 2π/ω_min",
        source="chosen: above a tremor of a third of the movement, below the 0.42 a 2nd harmonic "
        "of 40 % leaves between the curve's single maximum and its mean",
        gt=0,
        lt=1,
    )
    seed_agreement: float = param(
        0.1,
        "ε_T",
        "-",
        "largest relative difference of two successive periods for a seed",
        source="chosen: the rhythm of a person varies by up to 10 % (the suite's family 5)",
        gt=0,
        lt=1,
    )
    seed_mismatch: float = param(
        0.25,
        "ε_ω",
        "-",
        "smallest relative distance of ω_i from 2π/T_i that reseeds it",
        source="chosen: well outside the locking range's last 3 %, so that an oscillator that is "
        "converging is left to eqs. (5)-(6)",
        gt=0,
        lt=1,
    )
    amplitude_floor: float = param(
        0.001,
        "Â_min",
        "m",
        "smallest Â_i of the normalized form",
        source="chosen: keeps e/Â finite on an axis that barely moves; below the 5 mm amplitude "
        "of the smallest task (1 cm extent)",
        gt=0,
    )
    offset_estimator: str = param(
        "midrange",
        "-",
        "-",
        "how the DC terms α_{i,0} are found: 'midrange' follows (max + min)/2 of p_i over the last "
        "k_c periods 2π/ω_i, 'mean' the mean of p_i with triangular weights over the last two "
        "periods, both through a filter "
        "of time constant τ_c gated by 1 - κ; 'dc_law' learns them by eq. (9) with c = 0 and rate "
        "η₀",
        source="chosen: neither 'midrange' nor 'mean' depends on the phase, so a task shown "
        "elsewhere cannot stall the phase through a lagging DC term; the mean is α_{i,0} "
        "of eq. (8) also for an asymmetric curve, but it needs two periods where the "
        "midrange needs k_c (docs/design.md §10)",
        choices=("mean", "midrange", "dc_law"),
    )
    midrange_window: float = param(
        1.25,
        "k_c",
        "periods",
        "length of the midrange window, in periods 2π/ω_i of each axis",
        source="chosen: > 1 so that the window holds a full period while ω_i is up to 20 % high",
        gt=0,
    )
    centre_window: str = param(
        "omega",
        "-",
        "-",
        "what the centre and amplitude windows are periods of: 'omega' 2π/ω_i; 'locked' 2π/ω_i "
        "at the last tick the axis was locked (its lock quality ≥ 1/2; ω(0) until then), or the "
        "coordinate's own period between upward crossings (frequency_seed) when that is longer",
        source="chosen: a window of periods of the ω it helps to find grows as a lagging centre "
        "pulls ω_i down, which keeps the centre lagging (docs/design.md §10)",
        choices=("omega", "locked"),
    )
    learning_start: str = param(
        "run",
        "-",
        "-",
        "when eqs. (5)-(10) start: 'run' at t = 0; 'demonstration' at the first segment's start "
        "(the person's first demonstration), the state held before it",
        source="chosen: 'run' by default (the paper learns from its start); before a wiping "
        "demonstration the force law brings the sponge onto the table, a movement that is not "
        "the task (docs/design.md §8)",
        choices=("run", "demonstration"),
    )
    midrange_time_constant: float = param(
        0.3,
        "τ_c",
        "s",
        "time constant of the filter from the midrange to α_{i,0} (gated by 1 - κ)",
        source="chosen: smooths the DMP anchor (two stages of τ_c/2 each, so its velocity is "
        "continuous), short enough that a moved centre does not stall the phase "
        "(docs/design.md §10)",
        gt=0,
    )
    frequency_average: str = param(
        "none",
        "-",
        "-",
        "what eq. (1) takes the minimum of: 'none' Ω = min ω_i as printed; 'period' Ω = min ω̄_i, "
        "ω̄_i the mean of ω_i over its last period 2π/ω_i",
        source="eq. (1) as printed by default; 'period' (with coupling_form = 'normalized'): with "
        "M = 1 the harmonics of a shape stay in e_i and swing ω_i within each period about its "
        "mean, which a moving mean over one period removes (open loop, a closed curve with "
        "24 %/20 % 2nd/3rd harmonics: Ω within -3.0..0 % against -13..+4 % without), but Ω then "
        "keeps moving for a period after κ reaches 1 (Ω drift 0.15 % after the figure 8 of "
        "sims/free_space.yaml)",
        choices=("none", "period"),
    )
    basic_frequency: str = param(
        "min",
        "-",
        "-",
        "how Ω is formed from the ω_i: 'min' Ω = min ω_i (eq. (1)); 'harmonic' the largest "
        "min ω_i / k (k = 1..harmonic_max_divisor) of which every ω_i is a whole multiple",
        source="eq. (1) assumes the slowest coordinate holds one task period; on a 2:3 "
        "Lissajous curve no coordinate does (x at 2Ω, y at 3Ω) and eq. (1) returns 2Ω, a period "
        "in which the curve does not close; 'harmonic' returns min ω_i itself whenever the "
        "ratios are whole (circles, ellipses, figure 8s)",
        choices=("min", "harmonic"),
    )
    frequency_axis_share: float = param(
        0.0,
        "ρ_a",
        "-",
        "share of the largest amplitude max_j Â_j at and above which an axis takes part in "
        "forming Ω (eq. (1)'s minimum and basic_frequency = 'harmonic'); 0: every axis",
        source="0: eq. (1) as printed. An axis that carries no task of its own (a stroke's "
        "second axis in a plane a few degrees off the surface's: 4 % of the stroke's range) "
        "locks on what is left there and eq. (1) takes its ω_i; 0.1 leaves out an axis that "
        "moves less than a tenth of the largest",
        ge=0,
        lt=1,
    )
    harmonic_max_divisor: int = param(
        3,
        "k_max",
        "-",
        "largest divisor k of min ω_i tried by basic_frequency = 'harmonic'",
        source="chosen: k ≤ 3 covers 1:2, 2:3, 1:3 and 3:4 curves; a larger k fits any ratio "
        "within the tolerance",
        ge=1,
        le=6,
    )
    harmonic_tolerance: float = param(
        0.05,
        "ε_h",
        "-",
        "relative tolerance of a whole ratio: |ω_i − n_i Ω| ≤ ε_h ω_i",
        source="chosen: above the oscillators' ripple on a locked curve with harmonics, below "
        "the 1/k_max² spacing of the candidate ratios",
        gt=0,
        lt=0.2,
    )
    num_harmonics: int = param(1, "M", "-", "number of Fourier components in eq. (8)", ge=1, le=10)
    harmonic_learning: str = param(
        "always",
        "",
        "-",
        "when eqs. (9)-(10) learn the harmonics c >= 2: 'always', or 'at_period': only while "
        "ω_i is within seed_mismatch of the coordinate's own steady crossing period 2π/T_i "
        "(cleared otherwise; needs frequency_seed = 'crossings' or centre_window = 'locked')",
        source="'always': eqs. (9)-(10) as printed. With M >= 2 an oscillator at half the "
        "frequency fits a circle by its 2nd harmonic and stays there (docs/design.md §8)",
        choices=("always", "at_period"),
    )
    initial_frequency: float = param(
        2.0,
        "ω(0)",
        "rad/s",
        "initial frequency of every oscillator",
        source="chosen: mid-range of the 0.8-4 rad/s hand movements the method targets",
        gt=0,
    )
    min_frequency: float = param(
        0.5,
        "ω_min",
        "rad/s",
        "lower clamp of each ω before Ω = min ω_i (eq. (1))",
        source="chosen (docs/design.md §2): keeps p̈/Ω² in eq. (18) bounded after a shove",
        gt=0,
    )
    max_frequency: float = param(
        20.0,
        "ω_max",
        "rad/s",
        "upper clamp of each ω",
        source="chosen: above any hand-demonstrated rhythm (≈3 Hz)",
        gt=0,
    )
    gating: str = param(
        "coupling",
        "-",
        "-",
        "where (1 - κ) gates the phase: 'literal' eq. (5) gates the whole phase rate, "
        "'coupling' gates only the coupling term (docs/design.md §2)",
        source="chosen by measurement (see README)",
        choices=("coupling", "literal"),
    )

    def _validate_relations(self, owner):
        if isinstance(self.harmonic_max_divisor, float) and not (
            self.harmonic_max_divisor.is_integer()
        ):
            raise ParameterError(
                f"{owner}.harmonic_max_divisor = {self.harmonic_max_divisor!r} is invalid: "
                f"must be a whole number >= 1 and <= 6"
            )
        if isinstance(self.num_harmonics, float) and not self.num_harmonics.is_integer():
            raise ParameterError(
                f"{owner}.num_harmonics = {self.num_harmonics!r} is invalid: "
                f"must be a whole number >= 1 and <= 10"
            )
        if (
            self.harmonic_learning == "at_period"
            and self.frequency_seed != "crossings"
            and self.centre_window != "locked"
        ):
            raise ParameterError(
                f"{owner}.harmonic_learning = 'at_period' is invalid with frequency_seed = "
                f"{self.frequency_seed!r} and centre_window = {self.centre_window!r}: it reads "
                "the crossing period, which runs with frequency_seed = 'crossings' or "
                "centre_window = 'locked'"
            )
        if self.max_frequency <= self.min_frequency:
            raise ParameterError(
                f"{owner}.max_frequency = {self.max_frequency!r} is out of range: "
                f"must be > min_frequency = {self.min_frequency!r}"
            )
        if not self.min_frequency <= self.initial_frequency <= self.max_frequency:
            raise ParameterError(
                f"{owner}.initial_frequency = {self.initial_frequency!r} is out of range: "
                f"must lie in [min_frequency, max_frequency] = "
                f"[{self.min_frequency!r}, {self.max_frequency!r}]"
            )


@dataclasses.dataclass
class DmpParams(Params):
    """Periodic DMP on a common phase, learned by RLS, eqs. (11)–(18)."""

    num_basis: int = param(
        60,
        "N",
        "-",
        "number of von Mises basis functions, eq. (14)",
        source="chosen (Table 1: 30): the paper notes more basis functions resolve the "
        "common-clock approximation; with online RLS, narrower kernels also shorten the "
        "causal lag of each weight, at the same cost per tick (docs/design.md §10)",
        ge=1,
        le=1000,
    )
    basis_width_per_basis: float = param(
        2.5,
        "h/N",
        "-",
        "basis width h = (h/N)·N of eq. (14)",
        source="chosen: h = 2.5 N, the usual choice for periodic DMPs (docs/design.md §3)",
        gt=0,
    )
    alpha_y: float = param(20.0, "a_y", "-", "transformation-system gain, eqs. (12), (18)", gt=0)
    beta_y: float = param(5.0, "β_y", "-", "transformation-system gain, eqs. (12), (18)", gt=0)
    forgetting: float = param(
        0.9995,
        "λ",
        "-",
        "RLS forgetting factor per reference period, eq. (16), if forgetting_basis = 'sample'",
        source="chosen (Table 1: 0.999): at 1 kHz 0.999 forgets most of a kernel's data between "
        "two passes of the task, and the DMP lags the demonstration; 0.9995 (a 2 s "
        "memory) with N = 60 (docs/design.md §10)",
        gt=0,
        le=1,
    )
    forgetting_period: float = param(
        0.001,
        "-",
        "s",
        "sample period at which λ applies; λ is rescaled to the control period",
        source="chosen: the paper ran at 1 kHz (docs/design.md §3)",
        gt=0,
    )
    forgetting_basis: str = param(
        "sample",
        "-",
        "-",
        "what λ refers to in eq. (16): 'sample' applies forgetting per sample of forgetting_period "
        "s (the paper's per-sample λ); 'phase' applies forgetting_per_period per period 2π of "
        "the phase Φ, λ_dt = λ_Φ^(Ω dt / 2π)",
        source="chosen: 'sample' by default; a per-sample λ is a memory in seconds, so a slow "
        "task forgets most of a kernel's data between two passes, while a memory in "
        "periods also holds the previous task longer after an intervention "
        "(docs/design.md §10)",
        choices=("sample", "phase"),
    )
    forgetting_per_period: float = param(
        0.27,
        "λ_Φ",
        "-",
        "RLS forgetting factor per period of the phase Φ, eq. (16), if forgetting_basis = 'phase'",
        source="chosen: the factor per period that λ = 0.9995 per ms gives at the paper's first "
        "task (2.4 rad/s), so that task keeps its memory (0.76 periods); open loop the DMP lags "
        "a demonstration by 1.3-1.6 % of its size with 0.5, 3.3-3.5 % with 0.2 and 4.3-5.2 % "
        "with 0.05 per period",
        gt=0,
        le=1,
    )
    initial_covariance: float = param(
        1.0,
        "P(0)",
        "-",
        "initial RLS inverse covariance of every kernel, eq. (16)",
        source="chosen (docs/design.md §3)",
        gt=0,
    )
    amplitude: float = param(1.0, "r", "-", "amplitude control parameter of eq. (12)", gt=0)

    @property
    def basis_width(self) -> float:
        """h of eq. (14)."""
        return self.basis_width_per_basis * self.num_basis

    def _validate_relations(self, owner):
        if isinstance(self.num_basis, float) and not self.num_basis.is_integer():
            raise ParameterError(
                f"{owner}.num_basis = {self.num_basis!r} is invalid: "
                f"must be a whole number >= 1 and <= 1000"
            )


@dataclasses.dataclass
class RoleAllocationParams(Params):
    """Automation level κ and variable stiffness, eqs. (2)–(4)."""

    k_max: float = param(2500.0, "k_max", "N/m", "maximum translational stiffness, eq. (2)", gt=0)
    f_r: float = param(1.0, "f_r", "s", "scaling term of the rate, eq. (4)", gt=0)
    f_min: float = param(0.01, "f_min", "1/s", "rate at κ = 0, eq. (4)", gt=0)
    lambda_1: float = param(0.02, "λ₁", "m", "tracking-error scale of eq. (4)", gt=0)
    lambda_2: float = param(10.0, "λ₂", "N", "operator-force scale of eq. (4)", gt=0)
    initial_level: float = param(0.0, "κ(0)", "-", "initial automation level, eq. (3)", ge=0, le=1)
    force_hold_time: float = param(
        0.05,
        "-",
        "s",
        "a non-finite F_h sample is replaced by the last finite one for up to "
        "this long; a longer run of non-finite samples latches the sensor fault",
        source="chosen: bridges isolated bad samples while delaying the reaction to a person's "
        "push by at most 50 ms, against the 0.3 s over which a grasp builds up "
        "(docs/design.md §10)",
        ge=0,
        le=1,
    )
    rise_gate: str = param(
        "none",
        "-",
        "-",
        "'none': eq. (4) as printed; 'lock': eq. (4)'s rise is multiplied by the oscillators' "
        "lock quality q ∈ [0, 1], so κ rises no faster than the task's frequency and shape are "
        "learned (κ falls as in eq. (4))",
        source="chosen: eq. (4) reads only ‖F_h‖ and ‖p̃‖ against absolute λ₁, λ₂, which on a "
        "small task stay small while the oscillators are still far from its frequency "
        "(docs/design.md §10)",
        choices=("none", "lock"),
    )
    force_cutoff: float = param(
        0.0,
        "f_v",
        "Hz",
        "cut-off of the low-pass (two first-order stages) on each component of F_h before "
        "eq. (4) reads its norm; 0: F_h as estimated (the paper); else at least 1 Hz",
        source="chosen: 0 by default (eq. (4) as printed); 3 Hz in the general profile: "
        "above the 3rd harmonic of a 4 rad/s task (1.9 Hz), below physiological tremor "
        "(8-12 Hz), which a person's hand transmits as force without meaning it; at 1 Hz "
        "the stages delay a push by 2/(2π f_v) = 0.32 s, about the time a grasp takes to build "
        "(docs/design.md §8)",
        ge=0,
        lt=100,
    )
    fault_fall_time: float = param(
        0.5,
        "-",
        "s",
        "with the sensor fault latched κ falls linearly from 1 to 0 in this time "
        "(compliant, safe) and the learning is frozen",
        source="chosen: a smooth fall, no torque jump (a one-tick fall of K_v from k_max steps "
        "the force by k_max·|p̃|); as fast as the person's release_time",
        gt=0,
        le=10,
    )

    def _validate_relations(self, owner):
        if 0 < self.force_cutoff < 1:
            raise ParameterError(
                f"{owner}.force_cutoff = {self.force_cutoff!r} is out of range: "
                "must be 0 (no filter) or >= 1 and < 100 Hz"
            )


# --------------------------------------------------------------------------------------------
# Controller (paper §2.5, §3.2)
# --------------------------------------------------------------------------------------------


@dataclasses.dataclass
class TankParams(Params):
    """Energy tank of eqs. (20)–(21) with the gates of docs/design.md §1."""

    capacity: float = param(10.0, "p̄_t", "J", "upper limit of the tank energy", gt=0)
    initial_energy: float = param(
        5.0,
        "p_t(0)",
        "J",
        "initial tank energy",
        source="chosen: half full, so the tank can both give and take (docs/design.md §1)",
        ge=0,
    )
    band: float = param(
        0.5,
        "δ_p",
        "J",
        "width of the smooth gates near the bounds",
        source="chosen (docs/design.md §1)",
        gt=0,
    )
    floor: float = param(
        0.1,
        "ε",
        "J",
        "energy below which draining is cut",
        source="chosen (docs/design.md §1)",
        ge=0,
    )

    def _validate_relations(self, owner):
        if self.initial_energy > self.capacity:
            raise ParameterError(
                f"{owner}.initial_energy = {self.initial_energy!r} is out of range: "
                f"must be <= capacity = {self.capacity!r}"
            )
        if self.floor + 2 * self.band > self.capacity:
            raise ParameterError(
                f"{owner}.band = {self.band!r} is out of range: floor + 2·band must be <= "
                f"capacity = {self.capacity!r}"
            )


@dataclasses.dataclass
class ForceControlParams(Params):
    """PI normal-force law with feed-forward, eqs. (26)–(27), and its safeguards
    (:mod:`pa_drake.control.force`)."""

    set_point: float = param(
        10.0,
        "f_sp",
        "N",
        "desired normal contact force, eq. (27)",
        source="paper §3.2; upper bound: < max_force, the feed-forward's saturation",
        ge=0,
    )
    k_p: float = param(1.0, "k_P", "-", "proportional gain of eq. (27)", source="paper §3.2", ge=0)
    k_i: float = param(1.0, "k_I", "1/s", "integral gain of eq. (27)", source="paper §3.2", ge=0)
    integral_limit: float = param(
        10.0,
        "-",
        "N·s",
        "bound on |∫(f_sp - f_n) dt| (anti-windup)",
        source="chosen: caps the integral's share of the force at k_I·10 = 10 N",
        gt=0,
    )
    contact_threshold: float = param(
        2.0,
        "-",
        "N",
        "measured normal force below which the contact counts as lost: the "
        "integral stops and leaks away, the travel guard takes its reference from the last "
        "contact",
        source="chosen: 20 % of f_sp, well above the estimate's noise (< 0.1 N)",
        gt=0,
    )
    integral_leak_rate: float = param(
        2.0,
        "-",
        "1/s",
        "decay rate of the integral while the contact is lost",
        source="chosen: a lost contact forgets the integral in ≈0.5 s",
        ge=0,
    )
    max_force: float = param(
        30.0,
        "-",
        "N",
        "saturation of the feed-forward |F_f| (the integral stops in the saturated direction)",
        source="chosen: 3 f_sp",
        gt=0,
    )
    ramp_time: float = param(
        2.0,
        "-",
        "s",
        "the set-point rises smoothly from 0 to f_sp over this time from t = 0 "
        "(the approach phase)",
        source="chosen: the set-point is reached after the approach to the table and before the "
        "demonstration at 5 s (docs/design.md §10)",
        ge=0,
    )
    travel_limit: float = param(
        0.03,
        "-",
        "m",
        "largest travel into the surface beyond the last contact point: the "
        "pressing force fades to zero at this travel (and a spring holds the tool there)",
        source="chosen: a few cm, more than the 2 cm surface drop the guard must follow",
        gt=0,
    )
    travel_fade: float = param(
        0.01,
        "-",
        "m",
        "width over which the pressing force fades before travel_limit",
        source="chosen",
        gt=0,
    )
    guard_stiffness: float = param(
        1000.0,
        "-",
        "N/m",
        "spring that pulls the tool back beyond travel_limit",
        source="chosen: with the table removed the tool stops a few centimetres below it and "
        "rests at the limit (docs/design.md §10)",
        ge=0,
    )

    def _validate_relations(self, owner):
        if self.travel_fade > self.travel_limit:
            raise ParameterError(
                f"{owner}.travel_fade = {self.travel_fade!r} is out of range: must be <= "
                f"travel_limit = {self.travel_limit!r}"
            )
        if self.set_point >= self.max_force:
            raise ParameterError(
                f"{owner}.set_point = {self.set_point!r} is out of range: must be < max_force = "
                f"{self.max_force!r} (the feed-forward saturates at max_force: the law could "
                "never press harder than the set-point to correct a deficit)"
            )
        if self.set_point > 0 and self.contact_threshold >= self.set_point:
            raise ParameterError(
                f"{owner}.contact_threshold = {self.contact_threshold!r} is out of range: must "
                f"be < set_point = {self.set_point!r}"
            )


@dataclasses.dataclass
class ImpedanceParams(Params):
    """Cartesian impedance of eq. (19) on the 7-DoF arm: the gains the paper leaves open.

    Each default's reason is its ``source`` (docs/parameters.md); the damping ratios and rates
    they give on the arm's Cartesian inertia at HOME_Q are in docs/design.md §4.
    """

    k_rot: float = param(
        100.0,
        "k_rot",
        "N·m/rad",
        "rotational stiffness on the quaternion error ε_e, eq. (20) "
        "(torque −k_rot ε_e; k_rot/2 per radian for small angles)",
        source="paper §3; upper "
        "bound: the sampled loop (S1) at the home pose stable (pa_drake.feasibility), k_rot ≤ "
        "4580 with the other defaults",
        gt=0,
    )
    d_p: float = param(
        100.0,
        "d_p",
        "N·s/m",
        "translational damping on the error velocity, eqs. (19), (21)",
        source="chosen: ζ = 0.53/0.53/0.34 at k_max with Λ at HOME_Q; the coupled damping "
        "rate stays ≤ 0.5/dt; upper bound: the sampled loop (S1) at the home pose stable "
        "(pa_drake.feasibility), d_p ≤ 558 with the other defaults",
        gt=0,
    )
    d_p_min: float = param(
        10.0,
        "d_p,min",
        "N·s/m",
        "translational damping at zero stiffness: each axis is damped "
        "with d = d_p,min + (d_p − d_p,min)·√(K/k_d), K its total stiffness",
        source="chosen: a constant d_p on ṗ − ṗ_d lets a DMP still learning drag a freely guided "
        "arm; the √K law keeps the damping ratio of eq. (19) at stiff axes "
        "(docs/design.md §10)",
        gt=0,
    )
    damping_reference_stiffness: float = param(
        2500.0,
        "k_d",
        "N/m",
        "stiffness at and above which an axis gets the full d_p",
        source="chosen: k_max of Table 1",
        gt=0,
    )
    d_r: float = param(
        1.5,
        "d_r",
        "N·m·s/rad",
        "rotational damping about the axes normal to the tool axis",
        source="chosen: largest with the coupled damping rate ≤ 0.5/dt (the wrist joints' "
        "small inertia sets the limit); ζ ≈ 0.2-0.4 in the tilt modes at k_rot; upper bound: "
        "(S1) stable (pa_drake.feasibility), d_r ≤ 15.5 with the other defaults",
        gt=0,
    )
    d_roll: float = param(
        0.1,
        "d_roll",
        "N·m·s/rad",
        "rotational damping about the tool axis",
        source="chosen: roll inertia 5.5e-4 kg·m² gives rate 0.18/dt; ζ = 0.30 at k_rot/2, "
        "0.76 with joint 7's viscous damping; upper bound: (S1) stable (pa_drake.feasibility), "
        "d_roll ≤ 1.10 with the other defaults",
        gt=0,
    )
    orientation_rate: float = param(
        1.0,
        "ω_d,max",
        "rad/s",
        "fastest turn of the desired orientation Q_d when it follows a surface normal",
        source="chosen: a 20° turn in 0.35 s, so that a swing of the normal's estimate cannot "
        "whip the wrist past its speed limits; slower delays the convergence (docs/design.md, "
        "the unknown surface)",
        gt=0,
    )
    d_null: float = param(
        2.0,
        "D_n",
        "N·m·s/rad",
        "passive null-space damping −N D_n Nᵀ q̇ (dynamically consistent N)",
        source="chosen: self-motion inertia ≈ 0.056 kg·m² at HOME_Q, "
        "decay time ≈ 28 ms, rate 0.04/dt (docs/design.md §4)",
        ge=0,
    )
    k_null: float = param(
        0.0,
        "K_n",
        "N·m/rad",
        "null-space posture spring N K_n (q_0 − q); off by default",
        source="chosen: a posture spring is not passive without a tank (docs/design.md §4)",
        ge=0,
    )
    max_stiffness: float = param(
        5000.0,
        "-",
        "N/m",
        "upper clamp of each variable and fixed translational stiffness",
        source="chosen: 2·k_max; at HOME_Q the fastest translational mode then has "
        "√(K/Λ)·dt = 0.13 (the roll mode at k_rot: 0.30); upper bound: (S1) stable "
        "(pa_drake.feasibility), ≤ 9.2e5 with the other defaults",
        gt=0,
    )
    fallback_damping_rate: float = param(
        50.0,
        "-",
        "1/s",
        "joint damping of the safe fallback per unit joint inertia, d_j = rate·M_jj(HOME_Q)",
        source="chosen: velocity time constant 20 ms, rate·dt = 0.05",
        gt=0,
    )
    dynamics_update_ticks: int = param(
        16,
        "-",
        "ticks",
        "period, in control ticks, of refreshing M, Λ and the null-space "
        "projector N (the Jacobian, pose and gravity are evaluated every tick)",
        source="chosen: M changes little within 16 ms along the tasks, and enters only the "
        "null-space terms and the Λ p̈_d feed-forward (docs/design.md §10)",
        ge=1,
        le=50,
    )
    fallback_mode: str = param(
        "latch",
        "-",
        "-",
        "after a non-finite input: 'latch' stays in the fallback until the "
        "context is reset, 'resume' returns to impedance control once all inputs are finite",
        source="chosen: a non-finite signal means a broken upstream system",
        choices=("latch", "resume"),
    )


# --------------------------------------------------------------------------------------------
# The parameter table of ``pa-drake params``
# --------------------------------------------------------------------------------------------


def parameter_systems() -> dict[str, type[Params]]:
    """The documented parameter sets by their scenario key (``task.<key>``, ``operator``)."""
    from pa_drake.robot.surface_normal import SurfaceNormalParams  # imports this module
    from pa_drake.scenario import OperatorParams  # scenario.py imports this module

    return {
        "role_allocation": RoleAllocationParams,
        "oscillators": OscillatorParams,
        "dmp": DmpParams,
        "tank": TankParams,
        "impedance": ImpedanceParams,
        "force_control": ForceControlParams,
        "surface_normal": SurfaceNormalParams,
        "operator": OperatorParams,
    }


def select_rows(pattern: str | None = None) -> list[dict]:
    """:meth:`Params.doc_rows` of every system, each with its ``system`` key and ``field`` name.

    With ``pattern``, only the rows whose system key or field name contains it, ignoring case
    (``-`` and spaces read as ``_``, so ``force-control`` names the system ``force_control``).
    An empty list means nothing matched.
    """
    key = None if pattern is None else pattern.strip().lower().replace("-", "_").replace(" ", "_")
    rows = []
    for system, cls in parameter_systems().items():
        for row in cls.doc_rows():
            field = row["name"].split(".", 1)[1]
            if key is None or key in system or key in field.lower():
                rows.append(dict(row, system=system, field=field))
    return rows


def markdown_table(rows: list[dict]) -> str:
    """The rows as the Markdown table of docs/parameters.md."""
    lines = [
        "| parameter | symbol | default | unit | valid range | what it does | source |",
        "|---|---|---|---|---|---|---|",
    ]
    for r in rows:
        lines.append(
            f"| `{r['name']}` | {r['symbol']} | {r['default']} | {r['unit']} | {r['range']} "
            f"| {r['doc']} | {r['source']} |"
        )
    return "\n".join(lines)


#: Columns of :func:`text_table`: (row key, heading); the last one wraps to fit the width.
TEXT_COLUMNS = (
    ("system", "system"),
    ("field", "parameter"),
    ("symbol", "symbol"),
    ("default", "default"),
    ("unit", "unit"),
    ("range", "valid range"),
)


def _clip(text: str, width: int) -> str:
    return text if len(text) <= width else text[: max(width - 1, 0)] + "…"


def text_table(rows: list[dict], width: int = 100) -> str:
    """The rows as an aligned plain-text table at most ``width`` characters wide.

    Every column is as wide as its longest entry; the valid range takes what is left (at least
    12 characters) and wraps onto continuation lines; a column that still does not fit is cut
    with "…". The description and source of each parameter are in ``--markdown``.
    """
    gap = "  "
    cells = [[str(r[k]) for k, _ in TEXT_COLUMNS] for r in rows]
    heads = [h for _, h in TEXT_COLUMNS]
    widths = [max([len(h)] + [len(c[i]) for c in cells]) for i, h in enumerate(heads)]
    fixed = sum(widths[:-1]) + len(gap) * (len(widths) - 1)
    last = max(12, width - fixed)
    if fixed + last > width:  # even the fixed columns are too wide: cut the widest of them
        excess = fixed + last - width
        i = max(range(len(widths) - 1), key=lambda k: widths[k])
        widths[i] = max(len(heads[i]), widths[i] - excess)
    widths[-1] = min(widths[-1], last)

    def line(values: list[str]) -> str:
        return gap.join(_clip(v, w).ljust(w) for v, w in zip(values, widths, strict=True)).rstrip()

    out = [line(heads), line(["-" * w for w in widths])]
    for c in cells:
        wrapped = textwrap.wrap(c[-1], widths[-1], break_on_hyphens=False) or [""]
        out.append(line(c[:-1] + [wrapped[0]]))
        out.extend(line([""] * (len(c) - 1) + [w]) for w in wrapped[1:])
    return "\n".join(out)
