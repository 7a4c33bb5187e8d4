"""Scenario files: typed schema, loading and validation.

A scenario is a YAML file loaded into the :class:`Scenario` dataclass with
``pydrake.common.yaml.yaml_load_typed`` (safe YAML: nothing in the file is executed; unknown keys
and wrong types are rejected), then range-checked by :func:`validate_scenario`. Every error names
the file, the field and the reason, and happens before any simulation is built.

Schema (all units SI: s, m, N, rad/s, J)::

    duration: 120.0                 # simulated time
    task:
      learned_axes: [x, y]          # Cartesian axes whose motion is learned (others held)
      home_joint_positions_deg: [0, -38, 0, 91, 0, -51, 0]
      time_step: 0.001              # control period and plant step
      oscillators: {...}            # OscillatorParams overrides
      dmp: {...}                    # DmpParams overrides
      role_allocation: {...}        # RoleAllocationParams overrides
      tank: {...}                   # TankParams overrides
      impedance: {...}              # ImpedanceParams overrides
      force_controlled_axis: z      # wiping: pressed on the table by eqs. (26)–(27); "" = none
      force_control: {...}          # ForceControlParams overrides
    table: {height: 0.19, normal: [0, 0, 1], drops: [{start: 30, depth: 0.02, duration: 3}]}
    faults:                         # optional sensor faults on the estimated F_h
      bias: {force: [5, 0, 0], start: 12, duration: 3}
      noise: {rms: 2.0, start: 16, duration: 3, seed: 0}
      dropout: {start: 20, duration: 0.5}
      nan_at: [23.0]
    operator: {...}                 # OperatorParams: the person's arm (spring, damper, limits)
    segments:                       # what the person does, in time order
      - start: 0.0
        pattern: {shape: circle, center: [0.55, 0.0, 0.202], size: [0.05, 0.05],
                  frequency: 2.4, plane: xy}
        release: {rule: automation, level: 0.99, hold: 2.0}

See the README for every field.
"""

import dataclasses
import math
import re
import types
import typing
from pathlib import Path

import yaml
from pydrake.common.yaml import yaml_load_data, yaml_load_typed

from pa_drake.params import (
    DmpParams,
    ForceControlParams,
    ImpedanceParams,
    OscillatorParams,
    ParameterError,
    Params,
    RoleAllocationParams,
    TankParams,
    param,
)
from pa_drake.robot.surface_normal import SurfaceNormalParams

AXES = ("x", "y", "z")
PLANES = {"xy": (0, 1), "xz": (0, 2), "yz": (1, 2)}


class ScenarioError(ValueError):
    """A scenario file is malformed; the message names the file and the field."""


@dataclasses.dataclass
class PatternConfig(Params):
    """The movement the person intends, drawn in a plane.

    * ``circle``: radius ``size[0]``;
    * ``ellipse``: semi-axes ``size[0]``, ``size[1]``;
    * ``figure8``: u = size[0] sin(θ), v = size[1] sin(2θ) — the second plane axis moves at twice
      the basic frequency;
    * ``fourier``: u = Σ_k a_k cos(kθ) + b_k sin(kθ) with ``fourier_u = [a_1, b_1, a_2, b_2, ...]``
      (likewise ``fourier_v``); ``size`` is ignored.
    * ``line``: u = size[0] sin(θ), v = 0 — a back-and-forth stroke; at ``frequency`` ≈ 50 rad/s
      (8 Hz) with size[0] ≈ 1 cm, a person shaking the handle (robustness tests);
    * ``random_walk``: u = size[0] Σ_k c sin(r_k θ + φ_k), likewise v with size[1]: six
      sinusoids per axis with seeded incommensurate rates r_k ∈ [0.1, 1] (unit RMS) — a
      wandering, non-periodic movement (robustness tests); ``frequency`` sets its time scale.

    θ advances at ``frequency`` (the basic frequency, rad/s), optionally with jitter.
    """

    shape: str = param(
        "circle",
        "-",
        "-",
        "shape of the intended path",
        source="scenario",
        choices=("circle", "ellipse", "figure8", "fourier", "line", "random_walk"),
    )
    #: Centre of the movement [m]; the default is the tool tip at the home pose, where the robot
    #: holds the axes it does not learn.
    center: list[float] = dataclasses.field(default_factory=lambda: [0.55, 0.0, 0.202])
    size: list[float] = dataclasses.field(default_factory=lambda: [0.05, 0.05])
    plane: str = param(
        "xy",
        "-",
        "-",
        "plane of the path: a world plane, or 'surface', the table's true plane through the "
        "centre (its in-plane axes the force-controlled axis's two others, turned by (F1) of "
        "pa_drake.control.surface_frame)",
        source="scenario",
        choices=(*PLANES, "surface"),
    )
    frequency: float = param(
        2.4,
        "ω",
        "rad/s",
        "basic frequency of the intended movement",
        source="scenario: up to 60 rad/s for an 8 Hz shake",
        gt=0,
        le=60,
    )
    fourier_u: list[float] = dataclasses.field(default_factory=list)
    fourier_v: list[float] = dataclasses.field(default_factory=list)
    frequency_jitter: float = param(
        0.0,
        "-",
        "-",
        "relative RMS of slow frequency variations of the person",
        source="scenario",
        ge=0,
        le=0.2,
    )
    amplitude_jitter: float = param(
        0.0,
        "-",
        "-",
        "relative RMS of slow amplitude variations of the person",
        source="scenario",
        ge=0,
        le=0.5,
    )
    tremor: float = param(
        0.0, "-", "m", "RMS of the hand's 8-12 Hz tremor", source="scenario", ge=0, le=0.01
    )
    seed: int = param(0, "-", "-", "seed of the variability", source="scenario", ge=0)
    #: Velocity [m/s] at which the centre of the person's movement drifts from the segment's
    #: start (e.g. [3.3e-4, 0, 0]: 1 cm over 30 s); at most 0.01 m/s.
    center_drift: list[float] = dataclasses.field(default_factory=lambda: [0.0, 0.0, 0.0])

    def _validate_relations(self, owner):
        if len(self.center) != 3 or not all(math.isfinite(c) for c in self.center):
            raise ParameterError(
                f"{owner}.center = {self.center!r} is invalid: must be three finite numbers (m)"
            )
        d = self.center_drift
        if len(d) != 3 or not all(math.isfinite(c) for c in d) or math.hypot(*d) > 0.01:
            raise ParameterError(
                f"{owner}.center_drift = {d!r} is invalid: must be three finite numbers (m/s) "
                "of norm at most 0.01 m/s"
            )
        if len(self.size) != 2 or not all(math.isfinite(s) and 0 < s <= 0.5 for s in self.size):
            raise ParameterError(
                f"{owner}.size = {self.size!r} is invalid: must be two numbers in (0, 0.5] m"
            )
        if self.shape == "fourier":
            for name in ("fourier_u", "fourier_v"):
                c = getattr(self, name)
                if (
                    len(c) == 0
                    or len(c) % 2
                    or not all(math.isfinite(x) for x in c)
                    or sum(abs(x) for x in c) > 0.5
                ):
                    raise ParameterError(
                        f"{owner}.{name} = {c!r} is invalid: a 'fourier' shape needs an even, "
                        "non-empty list [a_1, b_1, a_2, b_2, ...] of finite amplitudes summing to "
                        "at most 0.5 m"
                    )


@dataclasses.dataclass
class ReleaseConfig(Params):
    """When the person lets go of the handle.

    * ``automation``: once κ ≥ ``level`` has held for ``hold`` seconds (the person feels the robot
      is stiff, as in the paper's experiments); in a segment that starts with the robot leading
      (an intervention), only after κ has first fallen below ``operator.relax_from``;
    * ``time``: ``after`` seconds after the segment's start;
    * ``never``: holds on until the next segment (or the end).
    """

    rule: str = param(
        "automation",
        "-",
        "-",
        "release rule",
        source="scenario",
        choices=("automation", "time", "never"),
    )
    level: float = param(
        0.99,
        "κ",
        "-",
        "automation level that counts as 'robot leads'",
        source="scenario",
        gt=0,
        le=1,
    )
    hold: float = param(2.0, "-", "s", "how long κ ≥ level must hold", source="scenario", ge=0)
    after: float = param(
        10.0,
        "-",
        "s",
        "release time after the segment's start (rule 'time')",
        source="scenario",
        gt=0,
    )


@dataclasses.dataclass
class SegmentConfig:
    """One demonstration (the first) or intervention (the others) of the person."""

    start: float = 0.0
    pattern: PatternConfig = dataclasses.field(default_factory=PatternConfig)
    release: ReleaseConfig = dataclasses.field(default_factory=ReleaseConfig)


@dataclasses.dataclass
class OperatorParams(Params):
    """The simulated person's arm: a spring-damper between hand and handle, with smooth grasps."""

    stiffness: float = param(
        1000.0,
        "k_h",
        "N/m",
        "stiffness of the human arm holding the handle",
        source="chosen: within the 300-1500 N/m of measured human arm endpoint stiffness; "
        "upper bound: the sampled loop (S1) at the home pose stable (pa_drake.feasibility), "
        "≤ 2.05e6 with the other defaults",
        gt=0,
    )
    damping: float = param(
        55.0,
        "d_h",
        "N·s/m",
        "damping of the human arm holding the handle",
        source="chosen: damping ratio d_h / (2 √(k_h m)) = 0.50 with k_h = 1000 N/m and the "
        "arm's ≈3 kg Cartesian inertia; upper bound: (S1) stable (pa_drake.feasibility), "
        "≤ 1080 with the other defaults",
        ge=0,
    )
    relaxed_stiffness: float = param(
        300.0,
        "-",
        "N/m",
        "arm stiffness of the person once the robot leads (κ ≥ the release "
        "level): people relax their grip on a partner that takes over",
        source="chosen: relaxed human arm endpoint stiffness is a few hundred N/m; set it equal "
        "to stiffness for a person who never yields",
        gt=0,
    )
    relax_from: float = param(
        0.3,
        "-",
        "-",
        "automation level κ at which the person starts to yield: the arm relaxes "
        "progressively from there to the release level",
        source="chosen: the person feels the robot's growing stiffness",
        ge=0,
        lt=1,
    )
    relax_time: float = param(
        0.5, "-", "s", "time constant of relaxing or stiffening the arm", source="chosen", gt=0
    )
    force_limit: float = param(
        60.0, "-", "N", "largest force the person applies", source="chosen: a firm push", gt=0
    )
    grasp_time: float = param(0.3, "-", "s", "grip ramp-up time", source="chosen", gt=0)
    transition_time: float = param(
        1.0,
        "-",
        "s",
        "after grasping, the hand blends into the new movement over this time",
        source="chosen: a second or two, as a person steers into a new rhythm",
        gt=0,
    )
    intervention: str = param(
        "steer",
        "-",
        "-",
        "how the person takes the handle of a robot that runs the previous "
        "task: 'steer' moves with the old movement and morphs it into the new one; 'stop' holds "
        "the handle where it was taken, then moves into the new one",
        source="chosen",
        choices=("steer", "stop"),
    )
    release_time: float = param(0.5, "-", "s", "grip ramp-down time", source="chosen", gt=0)


@dataclasses.dataclass
class TableMotionConfig(Params):
    """A surface fault: the table drops by ``depth`` along its normal and comes back."""

    start: float = param(20.0, "-", "s", "when the table starts to drop", source="scenario", ge=0)
    depth: float = param(
        0.02, "-", "m", "how far the table drops along its normal", source="scenario", gt=0, le=0.5
    )
    duration: float = param(3.0, "-", "s", "how long it stays down", source="scenario", gt=0)
    drop_time: float = param(0.05, "-", "s", "time the drop takes", source="scenario", gt=0)
    return_time: float = param(0.5, "-", "s", "time the way back up takes", source="scenario", gt=0)

    @property
    def end(self) -> float:
        """When the table is back at its height [s]."""
        return self.start + self.drop_time + self.duration + self.return_time


#: Largest angle between the table's normal (after its tilts) and the force-controlled axis
#: the robot guesses [deg]: beyond it the sponge (flat at the home pose) would stand on its edge
#: and the arm could not turn the tool flat within its joint ranges around the home pose.
MAX_TABLE_TILT_DEG = 45.0


@dataclasses.dataclass
class TableTiltConfig(Params):
    """The table turns by ``angle`` about a world axis through its centre, smoothly over
    ``duration`` from ``start``, and stays there (the surface's orientation changes)."""

    start: float = param(20.0, "-", "s", "when the tilt starts", source="scenario", ge=0)
    axis: str = param(
        "x", "-", "-", "world axis of the tilt", source="scenario", choices=("x", "y")
    )
    angle: float = param(
        10.0,
        "-",
        "deg",
        "angle of the tilt (right hand about the axis)",
        source="scenario",
        ge=-MAX_TABLE_TILT_DEG,
        le=MAX_TABLE_TILT_DEG,
    )
    duration: float = param(
        0.5, "-", "s", "time the tilt takes (a smooth step)", source="scenario", gt=0, le=60
    )

    @property
    def end(self) -> float:
        """When the tilt is complete [s]."""
        return self.start + self.duration


@dataclasses.dataclass
class TableConfig(Params):
    """The wiping surface: a flat table (a half-space), horizontal by default.

    With ``drops`` the table is a body on a PD-held slide along its normal that follows the
    listed drops (surface faults); with ``tilts`` a body on two PD-held hinges (about world x
    and y through its centre) that follows the listed tilts; without either, it is welded to
    the world. ``normal`` is the world's: the robot is told it only with
    ``task.surface_normal.mode: known``.
    """

    height: float = param(
        0.0, "-", "m", "height of the table top in the world", source="scenario", ge=-0.5, le=1.0
    )
    normal: list[float] = dataclasses.field(default_factory=lambda: [0.0, 0.0, 1.0])
    drops: list[TableMotionConfig] = dataclasses.field(default_factory=list)
    tilts: list[TableTiltConfig] = dataclasses.field(default_factory=list)

    def unit_normal(self) -> list[float]:
        n = math.sqrt(sum(c * c for c in self.normal))
        return [c / n for c in self.normal]

    def _validate_relations(self, owner):
        if (
            len(self.normal) != 3
            or not all(math.isfinite(c) for c in self.normal)
            or math.sqrt(sum(c * c for c in self.normal)) < 1e-6
        ):
            raise ParameterError(
                f"{owner}.normal = {self.normal!r} is invalid: must be three "
                "finite numbers, not all zero (the table's outward normal)"
            )
        for name, events in (("drops", self.drops), ("tilts", self.tilts)):
            previous_end = -math.inf
            for i, event in enumerate(events):
                event.validate(f"{owner}.{name}[{i}]")
                if event.start < previous_end:
                    raise ParameterError(
                        f"{owner}.{name}[{i}].start = {event.start!r} is invalid: {name} must "
                        f"follow one another in time (the previous one ends at {previous_end!r} s)"
                    )
                previous_end = event.end
        if self.drops and self.tilts:
            raise ParameterError(
                f"{owner}.tilts is invalid together with {owner}.drops: the table is either on "
                "a slide or on hinges"
            )


#: "Until the end of the run" for a fault window's duration [s].
UNTIL_END = 1e9


@dataclasses.dataclass
class FaultWindow(Params):
    """A time window [start, start + duration) of a sensor fault."""

    start: float = param(0.0, "-", "s", "when the fault begins", source="scenario", ge=0)
    duration: float = param(
        UNTIL_END, "-", "s", "how long it lasts (default: to the end)", source="scenario", gt=0
    )


@dataclasses.dataclass
class BiasFault(FaultWindow):
    """A constant offset added to the estimated F_h."""

    force: list[float] = dataclasses.field(default_factory=lambda: [5.0, 0.0, 0.0])

    def _validate_relations(self, owner):
        if len(self.force) != 3 or not all(
            math.isfinite(c) and abs(c) <= 100.0 for c in self.force
        ):
            raise ParameterError(
                f"{owner}.force = {self.force!r} is invalid: must be three "
                "finite numbers within ±100 N"
            )


@dataclasses.dataclass
class NoiseFault(FaultWindow):
    """White Gaussian noise added to each component of the estimated F_h at every tick."""

    rms: float = param(
        2.0, "-", "N", "RMS of the noise per component", source="scenario", ge=0, le=50
    )
    seed: int = param(0, "-", "-", "seed of the noise", source="scenario", ge=0)


@dataclasses.dataclass
class FaultConfig(Params):
    """Faults injected into the estimated operator force F_h (pa_drake.robot.sensor_faults).

    ``bias``, ``noise`` and ``dropout`` (F_h reads 0) each act in their own window;
    ``nan_at`` lists times at which one control tick of F_h reads NaN.
    """

    bias: BiasFault | None = None
    noise: NoiseFault | None = None
    dropout: FaultWindow | None = None
    nan_at: list[float] = dataclasses.field(default_factory=list)

    def _validate_relations(self, owner):
        for name in ("bias", "noise", "dropout"):
            window = getattr(self, name)
            if window is not None:
                window.validate(f"{owner}.{name}")
        if not isinstance(self.nan_at, list):
            raise ParameterError(
                f"{owner}.nan_at = {self.nan_at!r} is invalid: must be a list "
                "of times (s), e.g. [23.0]"
            )
        for i, t in enumerate(self.nan_at):
            if (
                isinstance(t, bool)
                or not isinstance(t, (int, float))
                or not (math.isfinite(t) and t >= 0)
            ):
                raise ParameterError(
                    f"{owner}.nan_at[{i}] = {t!r} is invalid: must be a finite time >= 0 s"
                )


#: Every option of docs/design.md §8 (the scale-invariant forms of the learning laws and the
#: person's voluntary force), as the dotted scenario paths ``pa-drake sweep --set`` takes: the
#: profile the generalisation suite's tables in docs/results.md and the README are measured with.
GENERALIZATION_OPTIONS = {
    "task.role_allocation.rise_gate": "lock",
    "task.role_allocation.force_cutoff": 3.0,
    "task.oscillators.basic_frequency": "harmonic",
    "task.oscillators.centre_window": "locked",
    "task.oscillators.coupling_form": "normalized",
    "task.oscillators.frequency_average": "period",
    "task.oscillators.frequency_seed": "crossings",
    "task.oscillators.learning_start": "demonstration",
    "task.oscillators.frequency_axis_share": 0.1,
    "task.oscillators.num_harmonics": 3,
    "task.oscillators.harmonic_learning": "at_period",
}

#: The named option sets of ``pa-drake run/sweep --profile``: ``paper`` the paper's forms (the
#: defaults), ``general`` :data:`GENERALIZATION_OPTIONS`.
PROFILES: dict[str, dict[str, object]] = {"paper": {}, "general": GENERALIZATION_OPTIONS}


@dataclasses.dataclass
class TaskConfig:
    """What is learned and with which parameters."""

    learned_axes: list[str] = dataclasses.field(default_factory=lambda: ["x", "y"])
    home_joint_positions_deg: list[float] = dataclasses.field(
        default_factory=lambda: [0.0, -38.0, 0.0, 91.0, 0.0, -51.0, 0.0]
    )
    time_step: float = 0.001
    oscillators: OscillatorParams = dataclasses.field(default_factory=OscillatorParams)
    dmp: DmpParams = dataclasses.field(default_factory=DmpParams)
    role_allocation: RoleAllocationParams = dataclasses.field(default_factory=RoleAllocationParams)
    tank: TankParams = dataclasses.field(default_factory=TankParams)
    impedance: ImpedanceParams = dataclasses.field(default_factory=ImpedanceParams)
    force_control: ForceControlParams = dataclasses.field(default_factory=ForceControlParams)
    surface_normal: SurfaceNormalParams = dataclasses.field(default_factory=SurfaceNormalParams)
    #: Axis pressed on the table by the force law of eqs. (26)–(27) ("z" for wiping), "" for none.
    force_controlled_axis: str = ""

    def learned_axis_indices(self) -> list[int]:
        return [AXES.index(a) for a in self.learned_axes]

    def force_axis_index(self) -> int | None:
        """Index of the force-controlled axis, or None."""
        return AXES.index(self.force_controlled_axis) if self.force_controlled_axis else None


@dataclasses.dataclass
class Scenario:
    """A whole simulated session: the task, the person and what the person does."""

    duration: float = 30.0
    task: TaskConfig = dataclasses.field(default_factory=TaskConfig)
    operator: OperatorParams = dataclasses.field(default_factory=OperatorParams)
    segments: list[SegmentConfig] = dataclasses.field(default_factory=lambda: [SegmentConfig()])
    table: TableConfig | None = None
    #: Sensor faults on the estimated F_h (robustness tests); none by default.
    faults: FaultConfig | None = None


#: Longest simulated duration [s]: the loggers keep ≈ 82 kB per simulated second (the 600 s soak
#: held 49.4 MB of samples), and collecting, saving and plotting copy them about three times, so
#: 1800 s needs ≈ 0.45 GB.
MAX_DURATION = 1800.0
#: Most segments in a scenario: the plots draw one panel per segment, in one row (20 panels
#: are 9 240 px wide at 110 dpi, 100 would be 46 200 px; the time to draw them grows with the
#: panels: docs/robustness.md), and each segment is a demonstration of several periods.
MAX_SEGMENTS = 20
#: Largest scenario file [bytes]: a hundred segments take ≈ 30 kB; 1 MB is far beyond any.
MAX_FILE_BYTES = 1_000_000
#: Bound on the oscillators' Fourier learning step η·dt·(M + 1) (eqs. (9)–(10) by explicit Euler):
#: the estimate p̂ moves by η dt (Σ_c cos² cφ + Σ_c sin² cφ) e ≤ η dt (M + 1) e per step, so at
#: 1 the error e shrinks without overshoot and at 2 it diverges (η = 1e4 gave NaN).
MAX_LEARNING_STEP = 1.0


def _fail(where: str, message: str):
    raise ScenarioError(f"{where}: {message}")


def validate_scenario(scenario: Scenario, where: str = "scenario") -> Scenario:
    """Range-check a loaded scenario; raise :class:`ScenarioError` naming ``where`` and a field."""
    try:
        _validate(scenario)
    except ParameterError as e:
        _fail(where, str(e))
    return scenario


def _validate(s: Scenario) -> None:
    if not (math.isfinite(s.duration) and s.duration > 0):
        raise ParameterError(f"duration = {s.duration!r} is out of range: must be > 0 s")
    if s.duration > MAX_DURATION:
        raise ParameterError(
            f"duration = {s.duration!r} is out of range: must be <= "
            f"{MAX_DURATION:g} s (the logged signals of a longer run do not fit "
            "in memory)"
        )
    if len(s.segments) > MAX_SEGMENTS:
        raise ParameterError(
            f"segments is invalid: {len(s.segments)} segments, at most "
            f"{MAX_SEGMENTS} (the plots draw one panel each)"
        )
    t = s.task
    if (
        not t.learned_axes
        or len(set(t.learned_axes)) != len(t.learned_axes)
        or any(a not in AXES for a in t.learned_axes)
    ):
        raise ParameterError(
            f"task.learned_axes = {t.learned_axes!r} is invalid: must be 1 to 3 "
            "distinct names from 'x', 'y', 'z'"
        )
    if len(t.home_joint_positions_deg) != 7 or not all(
        math.isfinite(q) and abs(q) <= 170 for q in t.home_joint_positions_deg
    ):
        raise ParameterError(
            f"task.home_joint_positions_deg = {t.home_joint_positions_deg!r} is "
            "invalid: must be 7 finite angles within ±170 deg"
        )
    if not (math.isfinite(t.time_step) and 1e-4 <= t.time_step <= 5e-3):
        raise ParameterError(
            f"task.time_step = {t.time_step!r} is out of range: must be in [0.0001, 0.005] s"
        )
    for name in (
        "oscillators",
        "dmp",
        "role_allocation",
        "tank",
        "impedance",
        "force_control",
        "surface_normal",
    ):
        getattr(t, name).validate(f"task.{name}")
    _check_learning_step(t.oscillators, t.time_step)
    s.operator.validate("operator")
    if s.table is not None:
        s.table.validate("table")
    if s.faults is not None:
        s.faults.validate("faults")
        for i, when in enumerate(s.faults.nan_at):
            if when >= s.duration:
                raise ParameterError(
                    f"faults.nan_at[{i}] = {when!r} is out of range: must be "
                    f"before the end of the run, duration = {s.duration!r} s"
                )
    fa = t.force_controlled_axis
    if fa:
        if fa not in AXES:
            raise ParameterError(
                f"task.force_controlled_axis = {fa!r} is invalid: must be '' "
                "(none) or one of 'x', 'y', 'z'"
            )
        if fa in t.learned_axes:
            raise ParameterError(
                f"task.force_controlled_axis = {fa!r} is invalid: it is also in "
                f"task.learned_axes = {t.learned_axes!r} (a force-controlled axis is not learned)"
            )
        if s.table is None:
            raise ParameterError(
                f"task.force_controlled_axis = {fa!r} is invalid: it needs a "
                "surface to press on (add a 'table')"
            )
        # The table's normal (and after each tilt) within MAX_TABLE_TILT_DEG of the guessed
        # axis: the robot starts from that guess and turns the sponge flat on the surface.
        for what, n in table_normals(s.table):
            tilt = math.degrees(math.acos(max(-1.0, min(1.0, n[AXES.index(fa)]))))
            if tilt > MAX_TABLE_TILT_DEG:
                raise ParameterError(
                    f"{what} is out of range: the table's normal is {tilt:.1f} deg from "
                    f"task.force_controlled_axis = {fa!r}, at most {MAX_TABLE_TILT_DEG:g} deg "
                    "(a normal pointing down or sideways cannot be wiped)"
                )
    if s.table is not None and s.table.tilts and not fa:
        raise ParameterError(
            "table.tilts is invalid without task.force_controlled_axis: a tilting table "
            "tests the force-controlled wiping task"
        )
    if t.surface_normal.mode == "estimated" and not fa:
        raise ParameterError(
            "task.surface_normal.mode = 'estimated' is invalid without "
            "task.force_controlled_axis: the estimate is of the surface the robot wipes"
        )
    if s.table is not None and s.table.tilts and t.surface_normal.mode != "estimated":
        raise ParameterError(
            f"task.surface_normal.mode = {t.surface_normal.mode!r} is invalid with table.tilts: "
            "a known normal is constant; a tilting table needs 'estimated'"
        )
    if fa and s.table is not None and (s.table.tilts or t.surface_normal.mode == "estimated"):
        if len(t.learned_axes) != 2:
            raise ParameterError(
                f"task.learned_axes = {t.learned_axes!r} is invalid on a surface of unknown or "
                "changing orientation: the two axes other than the force-controlled one (the "
                "surface's plane)"
            )
    if s.table is not None and s.table.drops and not fa:
        raise ParameterError(
            "table.drops is invalid without task.force_controlled_axis: a "
            "surface fault tests the force-controlled wiping task"
        )
    if not s.segments:
        raise ParameterError("segments = [] is invalid: a scenario needs at least one segment")
    previous = -math.inf
    for i, seg in enumerate(s.segments):
        w = f"segments[{i}]"
        if not (math.isfinite(seg.start) and 0 <= seg.start < s.duration):
            raise ParameterError(
                f"{w}.start = {seg.start!r} is out of range: must be in "
                f"[0, duration = {s.duration!r}) s"
            )
        if seg.start <= previous:
            raise ParameterError(
                f"{w}.start = {seg.start!r} is invalid: segments must start in "
                f"increasing time order (previous starts at {previous!r} s)"
            )
        previous = seg.start
        seg.pattern.validate(f"{w}.pattern")
        seg.release.validate(f"{w}.release")
        if seg.pattern.plane == "surface":
            if not fa:
                raise ParameterError(
                    f"{w}.pattern.plane = 'surface' is invalid without a table and "
                    "task.force_controlled_axis (the pattern lies on the table)"
                )
            continue
        plane_axes = {AXES[k] for k in PLANES[seg.pattern.plane]}
        if not plane_axes & set(t.learned_axes):
            raise ParameterError(
                f"{w}.pattern.plane = {seg.pattern.plane!r} is invalid: it shares no axis with "
                f"task.learned_axes = {t.learned_axes!r}"
            )
        if fa and fa in plane_axes:
            raise ParameterError(
                f"{w}.pattern.plane = {seg.pattern.plane!r} is invalid: it contains "
                f"task.force_controlled_axis = {fa!r} (the pattern lies on the surface)"
            )


def tilt_rotation(axis: str, angle_deg: float) -> list[list[float]]:
    """The rotation matrix (3×3, rows) of ``angle_deg`` about the world ``axis`` 'x' or 'y'."""
    c, s = math.cos(math.radians(angle_deg)), math.sin(math.radians(angle_deg))
    if axis == "x":
        return [[1.0, 0.0, 0.0], [0.0, c, -s], [0.0, s, c]]
    return [[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]]


def table_tilt_angles(table: TableConfig) -> list[tuple[float, float, float]]:
    """(time [s], angle about x [deg], angle about y [deg]) of the table's hinges at the start
    and end of each tilt (a tilt about x adds to the first hinge, about y to the second)."""
    ax = ay = 0.0
    out = [(0.0, 0.0, 0.0)]
    for tilt in table.tilts:
        out.append((tilt.start, ax, ay))
        if tilt.axis == "x":
            ax += tilt.angle
        else:
            ay += tilt.angle
        out.append((tilt.start + tilt.duration, ax, ay))
    return out


def hinge_normal(normal: list[float], angle_x_deg: float, angle_y_deg: float) -> list[float]:
    """The table's unit normal with its hinges at these angles: R_x(θ_x) R_y(θ_y) n (the hinge
    about x carries the one about y, pa_drake.robot.plant)."""
    rx, ry = tilt_rotation("x", angle_x_deg), tilt_rotation("y", angle_y_deg)
    m = [[sum(rx[i][k] * ry[k][j] for k in range(3)) for j in range(3)] for i in range(3)]
    return [sum(m[i][j] * normal[j] for j in range(3)) for i in range(3)]


def table_normals(table: TableConfig) -> list[tuple[str, list[float]]]:
    """(field, unit normal) of the table at the start and after each of its tilts."""
    n = table.unit_normal()
    out = [(f"table.normal = {table.normal!r}", n)]
    angles = table_tilt_angles(table)
    for i, _tilt in enumerate(table.tilts):
        _, ax, ay = angles[2 + 2 * i]
        out.append((f"table.tilts[{i}].angle = {table.tilts[i].angle!r}", hinge_normal(n, ax, ay)))
    return out


def _check_learning_step(osc, dt: float) -> None:
    """η·dt·(M + 1) ≤ MAX_LEARNING_STEP, with η the Fourier learning constant the oscillators
    use: ``learning_rate`` in the paper's form, η_n ω_max in the normalized form."""
    M = int(osc.num_harmonics)
    if getattr(osc, "coupling_form", "paper") == "normalized":
        eta = osc.normalized_learning_rate * osc.max_frequency
        field, value, what = (
            "normalized_learning_rate",
            osc.normalized_learning_rate,
            "η_n·max_frequency",
        )
    else:
        eta, field, value, what = osc.learning_rate, "learning_rate", osc.learning_rate, "η"
    step = eta * dt * (M + 1)
    if step > MAX_LEARNING_STEP:
        raise ParameterError(
            f"task.oscillators.{field} = {value!r} is out of range: the learning step "
            f"{what}·time_step·(num_harmonics + 1) = {step:.3g} must be <= "
            f"{MAX_LEARNING_STEP:g} (eqs 9-10 by explicit Euler diverge above 2)"
        )
    if osc.learning_rate * dt * (M + 1) > MAX_LEARNING_STEP:
        raise ParameterError(
            f"task.oscillators.learning_rate = {osc.learning_rate!r} is out of range: the "
            f"learning step η·time_step·(num_harmonics + 1) = "
            f"{osc.learning_rate * dt * (M + 1):.3g} must be <= {MAX_LEARNING_STEP:g} (eqs 9-10 "
            "by explicit Euler diverge above 2)"
        )


def _type_name(tp) -> str:
    if dataclasses.is_dataclass(tp):
        return f"a mapping ({tp.__name__})"
    origin = typing.get_origin(tp)
    if origin is list:
        return "a list"
    return {float: "a number", int: "an integer", str: "a string", bool: "true or false"}.get(
        tp, getattr(tp, "__name__", str(tp))
    )


def _check_raw(value, tp, where: str) -> None:
    """Check the raw YAML ``value`` against the schema type ``tp``; raise ParameterError naming
    ``where`` (the field's path) for a wrong kind of value, an unknown field or a YAML tag.

    yaml_load_typed does the same checks, but some of its messages do not name the field (a
    number where a list is expected, a string that is not a number); this walk runs first.
    """
    if typing.get_origin(tp) in (typing.Union, types.UnionType):
        args = [a for a in typing.get_args(tp) if a is not type(None)]
        if value is None and len(args) < len(typing.get_args(tp)):
            return
        tp = args[0]
    if isinstance(value, dict) and "_tag" in value:
        raise ParameterError(
            f"{where} has the YAML tag {value['_tag']!r}: tags are not allowed in a scenario file"
        )
    if dataclasses.is_dataclass(tp):
        if not isinstance(value, dict):
            raise ParameterError(f"{where} = {value!r} is invalid: must be {_type_name(tp)}")
        hints = typing.get_type_hints(tp)
        for key, item in value.items():
            if key not in hints:
                path = f"{where}.{key}" if where else str(key)
                raise ParameterError(
                    f"{path} is an unknown field of {tp.__name__} (fields: {', '.join(hints)})"
                )
            _check_raw(item, hints[key], f"{where}.{key}" if where else str(key))
        return
    if typing.get_origin(tp) is list:
        if not isinstance(value, list):
            raise ParameterError(f"{where} = {value!r} is invalid: must be a list")
        (item_type,) = typing.get_args(tp)
        for i, item in enumerate(value):
            _check_raw(item, item_type, f"{where}[{i}]")
        return
    ok = {
        float: lambda v: isinstance(v, (int, float)) and not isinstance(v, bool),
        int: lambda v: isinstance(v, int) and not isinstance(v, bool),
        str: lambda v: isinstance(v, str),
        bool: lambda v: isinstance(v, bool),
    }.get(tp, lambda v: True)
    if not ok(value):
        raise ParameterError(f"{where} = {value!r} is invalid: must be {_type_name(tp)}")


#: YAML 1.2 (core schema) floats; PyYAML resolves YAML 1.1's, which need a dot and a signed
#: exponent, so ``1e-3`` and ``1.5e3`` would be read as strings.
_FLOAT_12 = re.compile(r"^[-+]?(\.[0-9]+|[0-9]+(\.[0-9]*)?)([eE][-+]?[0-9]+)?$")
#: YAML 1.1 forms that YAML 1.2 reads differently, refused: octal (``010`` is 8 in 1.1 and 10
#: in 1.2; ``0o10``), binary, sexagesimal (``1:30`` is 90 in 1.1) and digit separators.
_AMBIGUOUS = (
    (
        re.compile(r"^[-+]?0[0-9_]+$"),
        "a leading zero makes it octal in YAML 1.1 (010 = 8) and "
        "decimal in YAML 1.2: write it without the leading zero",
    ),
    (re.compile(r"^[-+]?0o[0-7_]+$"), "octal numbers are not accepted: write it in decimal"),
    (re.compile(r"^[-+]?0b[01_]+$"), "binary numbers are not accepted: write it in decimal"),
    (
        re.compile(r"^[-+]?[0-9][0-9_]*(:[0-5]?[0-9])+(\.[0-9_]*)?$"),
        "a sexagesimal number in YAML 1.1 (1:30 = 90): write the value in decimal",
    ),
    (
        re.compile(r"^[-+]?[0-9][0-9]*(_[0-9]+)+(\.[0-9_]*)?$"),
        "digit separators (_) are not accepted: write the number without them",
    ),
)
_FLOAT_TAG = "tag:yaml.org,2002:float"


def _float_text(value: float) -> str:
    """``value`` as a YAML 1.1 float (a dot in the mantissa, a signed exponent)."""
    if math.isinf(value):
        return ".inf" if value > 0 else "-.inf"
    text = repr(float(value))
    mantissa, _, exponent = text.partition("e")
    if "." not in mantissa:
        mantissa += ".0"
    if exponent and exponent[0] not in "+-":
        exponent = "+" + exponent
    return mantissa + ("e" + exponent if exponent else "")


def _too_many_segments(text: str) -> bool:
    """Whether the root's ``segments`` list has more than MAX_SEGMENTS items, read from the
    YAML event stream and stopped at the first item beyond (composing a long file first takes
    seconds); a syntax error is left to the composer to report."""
    stack = []  # per open collection: [is a mapping, next node is a key, is the segments list]
    key_is_segments = False
    count = 0
    try:
        for event in yaml.parse(text, Loader=yaml.SafeLoader):
            if isinstance(event, (yaml.MappingEndEvent, yaml.SequenceEndEvent)):
                stack.pop()
                continue
            if not isinstance(event, (yaml.NodeEvent, yaml.CollectionStartEvent)):
                continue
            parent = stack[-1] if stack else None
            if parent is not None and parent[2]:
                count += 1
                if count > MAX_SEGMENTS:
                    return True
            is_key = parent is not None and parent[0] and parent[1]
            value_of_segments = key_is_segments and not is_key and len(stack) == 1
            if parent is not None and parent[0]:
                parent[1] = not parent[1]
            key_is_segments = bool(
                is_key
                and len(stack) == 1
                and isinstance(event, yaml.ScalarEvent)
                and event.value == "segments"
            )
            if isinstance(event, yaml.MappingStartEvent):
                stack.append([True, True, False])
            elif isinstance(event, yaml.SequenceStartEvent):
                stack.append([False, False, value_of_segments])
    except yaml.YAMLError:
        return False
    return False


def strict_yaml_text(text: str, where: str) -> str:
    """Compose ``text`` (nothing is constructed: tags execute nothing), refuse duplicate keys
    and the YAML 1.1 number forms of ``_AMBIGUOUS`` (naming the field), read YAML 1.2 floats
    as numbers, and return the YAML to load."""
    if _too_many_segments(text):
        raise ScenarioError(
            f"{where}: segments is invalid: more than {MAX_SEGMENTS} segments, at most "
            f"{MAX_SEGMENTS} (the plots draw one panel each)"
        )
    try:
        root = yaml.compose(text, Loader=yaml.SafeLoader)
    except Exception as e:
        raise ScenarioError(f"{where}: not valid YAML: {e}") from None
    if root is None:
        return text

    def walk(node, path):
        if isinstance(node, yaml.MappingNode):
            seen = {}
            for key, value in node.value:
                name = key.value if isinstance(key, yaml.ScalarNode) else str(key)
                sub = f"{path}.{name}" if path else str(name)
                if isinstance(key, yaml.ScalarNode):
                    if name in seen:
                        line = key.start_mark.line + 1
                        raise ScenarioError(
                            f"{where}: {sub} is given twice (lines {seen[name]} and {line}): a "
                            "key may appear only once in a mapping"
                        )
                    seen[name] = key.start_mark.line + 1
                walk(value, sub)
        elif isinstance(node, yaml.SequenceNode):
            for i, item in enumerate(node.value):
                walk(item, f"{path}[{i}]")
        elif isinstance(node, yaml.ScalarNode) and node.style is None:
            for pattern, reason in _AMBIGUOUS:
                if pattern.match(node.value):
                    raise ScenarioError(
                        f"{where}: {path or 'the root'} = {node.value} is invalid: {reason}"
                    )
            if (
                node.tag != _FLOAT_TAG
                and node.tag.startswith("tag:yaml.org,2002:str")
                and _FLOAT_12.match(node.value)
            ):
                node.value = _float_text(float(node.value))
                node.tag = _FLOAT_TAG

    walk(root, "")
    return yaml.serialize(root)


def _load(text, where: str) -> Scenario:
    """Safe YAML (no tag constructs anything), the schema walk, then typed loading."""
    if len(text) > MAX_FILE_BYTES:
        _fail(
            where,
            f"the file is {len(text)} characters long, at most {MAX_FILE_BYTES} (a "
            "scenario is a short YAML text)",
        )
    text = strict_yaml_text(text, where)
    try:
        raw = yaml_load_data(text)
    except yaml.constructor.ConstructorError as e:
        raise ScenarioError(
            f"{where}: a YAML tag is used where it cannot be (tags are not "
            f"allowed; nothing in a scenario file is executed): {e}"
        ) from None
    except Exception as e:
        raise ScenarioError(f"{where}: not valid YAML: {e}") from None
    if raw is None:
        _fail(where, "the scenario is empty: it needs at least 'segments'")
    try:
        _check_raw(raw, Scenario, "")
    except ParameterError as e:
        _fail(
            where,
            str(e)
            if isinstance(raw, dict)
            else f"the root must be a mapping of fields, got {type(raw).__name__} {raw!r}",
        )
    try:
        scenario = yaml_load_typed(schema=Scenario, data=text)
    except Exception as e:  # yaml_load_typed reports unknown keys / wrong types as RuntimeError
        raise ScenarioError(f"{where}: {e}") from None
    return validate_scenario(scenario, where)


def load_scenario(path: str | Path) -> Scenario:
    """Load and validate a scenario file (safe YAML; typed; ranges checked)."""
    path = Path(path)
    return _load(read_scenario_text(path), str(path))


def read_scenario_text(path: str | Path) -> str:
    """The text of a scenario file: UTF-8, at most ``MAX_FILE_BYTES``; else ScenarioError."""
    path = Path(path)
    if not path.is_file():
        raise ScenarioError(
            f"{path}: no such scenario file" if not path.exists() else f"{path}: not a file"
        )
    try:
        size = path.stat().st_size
        if size > MAX_FILE_BYTES:
            raise ScenarioError(
                f"{path}: the file is {size} bytes long, at most "
                f"{MAX_FILE_BYTES} (a scenario is a short YAML text)"
            )
        data = path.read_bytes()
    except OSError as e:
        raise ScenarioError(f"{path}: cannot be read: {e.strerror or e}") from None
    try:
        text = data.decode("utf-8")
    except UnicodeDecodeError as e:
        raise ScenarioError(
            f"{path}: not UTF-8 text (byte 0x{data[e.start]:02x} at offset "
            f"{e.start}): a scenario is a YAML text file, save it as UTF-8"
        ) from None
    if "\x00" in text:
        raise ScenarioError(f"{path}: not a text file (it contains NUL bytes)")
    return text.removeprefix("\ufeff")


def load_scenario_text(text: str, where: str = "<string>") -> Scenario:
    """Like :func:`load_scenario`, from YAML text."""
    return _load(text, where)
