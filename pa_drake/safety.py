"""Safety monitor of the arm: the LWR4+'s joint limits, tool speed and workspace.

:class:`SafetyMonitor` watches, at every control tick, what a real arm's controller watches and
latches a stop on the first breach; its ``safety_stop`` output goes to the impedance
controller's ``safety_stop`` input, which then holds the safe fallback (gravity compensation
plus joint damping, :mod:`pa_drake.control.impedance`). The limits (:class:`SafetyLimits`):

* joint position: |q_j| ≤ q_max,j + ``position_tolerance`` (fact sheet: ±170/120 deg; the
  plant's joint-limit constraint is the mechanical stop, the tolerance its compliance, so a
  breach means the stop was overrun);
* joint speed: |q̇_j| ≤ q̇_max,j (fact sheet: 110–204 deg/s);
* joint torque: the command is saturated to τ_max,j by the controller (fact sheet: 38–176 N·m);
  a joint held at its limit for ``saturation_hold`` s without a break is a breach (the arm can
  no longer follow its command);
* tool speed: ‖ṗ‖ ≤ ``tool_speed`` m/s;
* workspace: the tool tip stays on the free side of a floor plane, n·p ≥ ``floor_offset``
  (the mounting plane z = 0 without a table; with a table, its lowest surface over the run less
  ``penetration``).

Every tick also accumulates the time any joint's torque is saturated and the peak |q̇_j| of
each joint and of ‖ṗ‖ (``torque_saturation_time``, ``peak_joint_speed``,
``peak_tool_speed``), reported by every run's metrics.

State (all in the Context; the update is a periodic discrete event at the control period, one
call of the compiled :func:`safety_step`): discrete groups ``stop`` (1: 0 or 1, latched),
``saturated_for`` (7: s each joint has been at its torque limit without a break),
``saturation_time`` (1: s), ``peak_joint_speed`` (7: rad/s), ``peak_tool_speed`` (1: m/s), and
per check of :data:`CHECKS` the time and value of its first breach (``breach_time``, NaN until
then; ``breach_value``).  :meth:`SafetyMonitor.report` lists them as breaches, each a dict
``{time, kind, joint, value, limit, unit}``.  The stop set at a tick reaches the controller at
the next one (1 ms).

Input ports: ``robot_state`` (14: q rad, q̇ rad/s), ``joint_torque`` (7: the command, N·m),
``tool_position`` (3: m), ``tool_velocity`` (3: m/s). Output port: ``safety_stop`` (1), a state
output (no direct feedthrough).
"""

import dataclasses
import math
from typing import TYPE_CHECKING

import numpy as np
from pydrake.systems.framework import Context, LeafSystem

from pa_drake.jit import kernel
from pa_drake.robot.plant import (
    POSITION_LIMITS,
    TABLE_VISUAL_CENTER_XY,
    TABLE_VISUAL_SIZE,
    TORQUE_LIMITS,
    VELOCITY_LIMITS,
)

if TYPE_CHECKING:
    from pa_drake.scenario import Scenario

#: Kinds of breach, as written in ``events`` and metrics.json's ``safety_events``.
KINDS = ("joint_position", "joint_velocity", "joint_torque", "tool_speed", "workspace")
_NJ = 7  # joints of the arm
#: The checks, in the order of the ``breach_time``/``breach_value`` entries: (kind, joint or −1).
CHECKS = (
    *((kind, j) for kind in KINDS[:3] for j in range(_NJ)),
    ("tool_speed", -1),
    ("workspace", -1),
)
_POS, _VEL, _TAU = 0, _NJ, 2 * _NJ
_TOOL, _FLOOR = 3 * _NJ, 3 * _NJ + 1
#: The constants vector of :func:`safety_step`, in order.
CONSTANT_FIELDS = ("time_step", "saturation_hold", "tool_speed", "floor_offset")
_DT, _HOLD, _TOOL_SPEED, _FLOOR_OFFSET = range(len(CONSTANT_FIELDS))


@dataclasses.dataclass(frozen=True)
class SafetyLimits:
    """What the monitor checks (SI units).

    Attributes:
        position_limits: |q_j| limits (7), rad (fact sheet).
        velocity_limits: |q̇_j| limits (7), rad/s (fact sheet).
        torque_limits: |τ_j| limits (7), N·m (fact sheet; the controller saturates to them).
        position_tolerance: overrun of a joint's position limit that counts as a breach, rad.
        saturation_hold: longest a joint may stay at its torque limit without a break, s.
        tool_speed: largest tool-tip speed, m/s.
        floor_normal: unit normal of the workspace floor plane (3).
        floor_offset: the tool tip must keep floor_normal·p ≥ floor_offset, m.
    """

    position_limits: tuple = tuple(POSITION_LIMITS)
    velocity_limits: tuple = tuple(VELOCITY_LIMITS)
    torque_limits: tuple = tuple(TORQUE_LIMITS)
    #: 1 deg: the plant's joint-limit constraint lets a joint in by a fraction of a degree when
    #: the person drives the elbow onto its stop with 60 N.
    position_tolerance: float = math.radians(1.0)
    #: 0.1 s: a hundred control periods at the limit; the normal runs never saturate at all.
    saturation_hold: float = 0.1
    #: 1.5 m/s: three times the fastest movement the person teaches in the tests (0.5 m/s, an
    #: 8 Hz shake of 1 cm), above the 0.88 m/s of the elbow folding onto its joint limit
    #: (docs/robustness.md) and below the 2.7 m/s of a tool thrown out by a misplaced table.
    tool_speed: float = 1.5
    floor_normal: tuple = (0.0, 0.0, 1.0)
    floor_offset: float = 0.0
    #: How far below the lowest table surface the tool tip may go (m): the sponge compresses
    #: ≈1 mm at 10 N; 2 cm is what a force law overrunning the table gives.
    penetration: float = 0.02

    @classmethod
    def for_scenario(cls, scenario: "Scenario") -> "SafetyLimits":
        """The limits of a scenario: the floor is its table's lowest surface over the run less
        ``penetration`` (every drop included), else the mounting plane z = 0. A tilting table's
        floor is horizontal, at the lowest corner of its top over its tilts."""
        from pa_drake.scenario import table_normals

        table = getattr(scenario, "table", None)
        if table is None:
            return cls()
        n = np.asarray(table.unit_normal(), dtype=float)
        center = np.array([*TABLE_VISUAL_CENTER_XY, table.height])
        if table.tilts:
            sx, sy, _ = TABLE_VISUAL_SIZE
            corners = [(a * sx / 2, b * sy / 2) for a in (-1, 1) for b in (-1, 1)]
            low = min(
                table.height - (m[0] * dx + m[1] * dy) / m[2]
                for _, m in table_normals(table)
                for dx, dy in corners
            )
            return cls(floor_normal=(0.0, 0.0, 1.0), floor_offset=low - cls.penetration)
        lowest = max((d.depth for d in table.drops), default=0.0)
        # The table top at rest passes through the centre of its top along its normal.
        offset = float(n @ center) - lowest - cls.penetration
        return cls(floor_normal=tuple(float(c) for c in n), floor_offset=offset)


@kernel
def _record(breach_time: np.ndarray, breach_value: np.ndarray, k: int, t: float, v: float) -> None:
    """Entry k of the first breaches: set at its first breach only."""
    if math.isnan(breach_time[k]):
        breach_time[k] = t
        breach_value[k] = v


@kernel
def safety_step(
    x: np.ndarray,
    tau: np.ndarray,
    p: np.ndarray,
    pdot: np.ndarray,
    t: float,
    saturated_for: np.ndarray,
    saturation_time: np.ndarray,
    peak_joint_speed: np.ndarray,
    peak_tool_speed: np.ndarray,
    breach_time: np.ndarray,
    breach_value: np.ndarray,
    stop: np.ndarray,
    q_max: np.ndarray,
    v_max: np.ndarray,
    tau_sat: np.ndarray,
    floor_normal: np.ndarray,
    const: np.ndarray,
) -> None:
    """One tick of the monitor, its state groups updated in place: the saturation timers and the
    peaks, then the checks of :class:`SafetyLimits` (a NaN fails every check it enters); on a
    breach, each failed check's first time and value (entries in :data:`CHECKS` order) and the
    latched ``stop``."""
    n = saturated_for.shape[0]
    dt = const[_DT]
    tool_speed = math.sqrt(pdot[0] * pdot[0] + pdot[1] * pdot[1] + pdot[2] * pdot[2])
    height = floor_normal[0] * p[0] + floor_normal[1] * p[1] + floor_normal[2] * p[2]
    total = height + tool_speed
    for value in x:
        total += value
    breach = not math.isfinite(total)
    any_saturated = False
    for j in range(n):
        speed = abs(x[n + j])
        saturated = abs(tau[j]) >= tau_sat[j]
        any_saturated = any_saturated or saturated
        saturated_for[j] = saturated_for[j] + dt if saturated else 0.0
        if speed > peak_joint_speed[j]:
            peak_joint_speed[j] = speed
        if not abs(x[j]) <= q_max[j]:
            breach = True
            _record(breach_time, breach_value, _POS + j, t, x[j])
        if not speed <= v_max[j]:
            breach = True
            _record(breach_time, breach_value, _VEL + j, t, x[n + j])
        if saturated_for[j] > const[_HOLD]:
            breach = True
            _record(breach_time, breach_value, _TAU + j, t, tau[j])
    if any_saturated:
        saturation_time[0] += dt
    if tool_speed > peak_tool_speed[0]:
        peak_tool_speed[0] = tool_speed
    if not tool_speed <= const[_TOOL_SPEED]:
        breach = True
        _record(breach_time, breach_value, _TOOL, t, tool_speed)
    if not height >= const[_FLOOR_OFFSET]:
        breach = True
        _record(breach_time, breach_value, _FLOOR, t, height)
    if breach:
        stop[0] = 1.0


class SafetyMonitor(LeafSystem):
    """Latches a stop on the first breach of :class:`SafetyLimits` and records every first
    breach (time s, kind, joint index or -1, value, limit, unit); see the module docstring."""

    def __init__(self, limits: SafetyLimits | None = None, time_step: float = 1e-3):
        super().__init__()
        if not (time_step > 0 and math.isfinite(time_step)):
            raise ValueError(f"time_step = {time_step!r} is out of range: must be > 0 s")
        self._limits = limits or SafetyLimits()
        lim = self._limits
        self._dt = float(time_step)
        self._q_max = np.asarray(lim.position_limits, dtype=float) + lim.position_tolerance
        self._v_max = np.asarray(lim.velocity_limits, dtype=float)
        # The controller clips to exactly τ_max; 1e-9 relative absorbs the rounding of the clip.
        self._tau_sat = np.asarray(lim.torque_limits, dtype=float) * (1.0 - 1e-9)
        self._n = np.asarray(lim.floor_normal, dtype=float)
        constants = {
            "time_step": self._dt,
            "saturation_hold": lim.saturation_hold,
            "tool_speed": lim.tool_speed,
            "floor_offset": lim.floor_offset,
        }
        self._const = np.array([float(constants[name]) for name in CONSTANT_FIELDS])
        self._inputs = [
            self.DeclareVectorInputPort("robot_state", 2 * _NJ),
            self.DeclareVectorInputPort("joint_torque", _NJ),
            self.DeclareVectorInputPort("tool_position", 3),
            self.DeclareVectorInputPort("tool_velocity", 3),
        ]
        self._g_stop = self.DeclareDiscreteState(1)
        self._groups = [
            self.DeclareDiscreteState(_NJ),  # saturated_for
            self.DeclareDiscreteState(1),  # saturation_time
            self.DeclareDiscreteState(_NJ),  # peak_joint_speed
            self.DeclareDiscreteState(1),  # peak_tool_speed
            self.DeclareDiscreteState(np.full(len(CHECKS), np.nan)),  # breach_time
            self.DeclareDiscreteState(np.zeros(len(CHECKS))),  # breach_value
            self._g_stop,
        ]
        (
            self._g_saturated_for,
            self._g_saturation_time,
            self._g_peak_joint_speed,
            self._g_peak_tool_speed,
            self._g_breach_time,
            self._g_breach_value,
            _,
        ) = self._groups
        self.DeclareStateOutputPort("safety_stop", self._g_stop)
        self.DeclarePeriodicDiscreteUpdateEvent(self._dt, 0.0, self._update)

    @property
    def limits(self) -> SafetyLimits:
        return self._limits

    def _update(self, context, discrete_state):
        # The DiscreteValues handed to the handler start as a copy of the current state.
        safety_step(
            *(port.EvalBasicVector(context).value() for port in self._inputs),
            context.get_time(),
            *(discrete_state.get_mutable_value(g) for g in self._groups),
            self._q_max,
            self._v_max,
            self._tau_sat,
            self._n,
            self._const,
        )

    def _events(self, context: Context) -> list[dict]:
        """The first breaches in this context, by time (and :data:`CHECKS` order at one time)."""
        times = context.get_discrete_state(self._g_breach_time).value()
        values = context.get_discrete_state(self._g_breach_value).value()
        lim = self._limits
        limits = {
            "joint_position": (self._q_max, "rad"),
            "joint_velocity": (self._v_max, "rad/s"),
            "joint_torque": (np.asarray(lim.torque_limits, dtype=float), "N·m"),
            "tool_speed": (np.array([lim.tool_speed]), "m/s"),
            "workspace": (np.array([lim.floor_offset]), "m"),
        }
        events = []
        for k in sorted(np.flatnonzero(~np.isnan(times)), key=lambda k: (times[k], k)):
            kind, joint = CHECKS[k]
            bound, unit = limits[kind]
            events.append(
                dict(
                    time=float(times[k]),
                    kind=kind,
                    joint=joint,
                    value=float(values[k]),
                    limit=float(bound[max(joint, 0)]),
                    unit=unit,
                )
            )
        return events

    # Reading a context ----------------------------------------------------------------------

    def stopped(self, context: Context) -> bool:
        """Whether the stop is latched in this (the monitor's) context."""
        return context.get_discrete_state(self._g_stop).GetAtIndex(0) != 0.0

    def report(self, context: Context) -> dict:
        """The monitor's figures in this context: ``stopped``, ``events`` (list of dicts),
        ``torque_saturation_time`` (s), ``peak_joint_speed`` (7, rad/s), ``joint_speed_limit``
        (7, rad/s), ``peak_joint_speed_ratio`` (largest peak/limit), ``peak_tool_speed`` (m/s)
        and ``tool_speed_limit`` (m/s)."""
        peak = context.get_discrete_state(self._g_peak_joint_speed).value().copy()
        return dict(
            stopped=self.stopped(context),
            events=self._events(context),
            torque_saturation_time=float(
                context.get_discrete_state(self._g_saturation_time).GetAtIndex(0)
            ),
            peak_joint_speed=[float(s) for s in peak],
            joint_speed_limit=[float(s) for s in self._v_max],
            peak_joint_speed_ratio=float(np.max(peak / self._v_max)),
            peak_tool_speed=float(
                context.get_discrete_state(self._g_peak_tool_speed).GetAtIndex(0)
            ),
            tool_speed_limit=float(self._limits.tool_speed),
        )


def describe_event(event: dict) -> str:
    """One line for a breach, e.g. ``t = 3.214 s: joint_velocity of joint A4 = 2.61 rad/s,
    limit 2.23 rad/s``."""
    what = event["kind"] + (f" of joint A{event['joint'] + 1}" if event["joint"] >= 0 else "")
    return (
        f"t = {event['time']:.3f} s: {what} = {event['value']:.4g} {event['unit']}, "
        f"limit {event['limit']:.4g} {event['unit']}"
    )


def report_signals(report: dict) -> dict:
    """A :meth:`SafetyMonitor.report` as arrays for the signals (``signals.npz``):
    ``safety_events`` (K × 5: time s, kind index into KINDS, joint or -1, value, limit),
    ``safety_peak_joint_speed`` and ``safety_joint_speed_limit`` (7, rad/s),
    ``safety_torque_saturation_time`` (1, s), ``safety_peak_tool_speed`` and
    ``safety_tool_speed_limit`` (1, m/s)."""
    events = np.array(
        [
            [e["time"], KINDS.index(e["kind"]), e["joint"], e["value"], e["limit"]]
            for e in report["events"]
        ],
        dtype=float,
    ).reshape(-1, 5)
    return dict(
        safety_events=events,
        safety_peak_joint_speed=np.asarray(report["peak_joint_speed"]),
        safety_joint_speed_limit=np.asarray(report["joint_speed_limit"]),
        safety_torque_saturation_time=np.array([report["torque_saturation_time"]]),
        safety_peak_tool_speed=np.array([report["peak_tool_speed"]]),
        safety_tool_speed_limit=np.array([report["tool_speed_limit"]]),
    )


_UNITS = {
    "joint_position": "rad",
    "joint_velocity": "rad/s",
    "joint_torque": "N·m",
    "tool_speed": "m/s",
    "workspace": "m",
}


def safety_metrics(signals: dict) -> dict:
    """The run's safety figures from its signals (:func:`report_signals`):

    * ``safety``: ``torque_saturation_time`` (s any joint's torque was at its limit),
      ``peak_joint_speed`` and ``joint_speed_limit`` (7, rad/s), ``peak_joint_speed_ratio``
      (largest peak/limit, -), ``peak_tool_speed``, ``tool_speed_limit`` (m/s), ``stopped``;
    * ``safety_events``: each breach ``{time, kind, joint (A1 = 0, -1: none), value, limit,
      unit}``.

    Both ``None`` when the signals carry no monitor.
    """
    if "safety_peak_joint_speed" not in signals:
        return dict(safety=None, safety_events=None)
    peak = np.asarray(signals["safety_peak_joint_speed"], dtype=float)
    limit = np.asarray(signals["safety_joint_speed_limit"], dtype=float)
    events = [
        dict(
            time=float(r[0]),
            kind=KINDS[int(r[1])],
            joint=int(r[2]),
            value=float(r[3]),
            limit=float(r[4]),
            unit=_UNITS[KINDS[int(r[1])]],
        )
        for r in np.asarray(signals["safety_events"], dtype=float).reshape(-1, 5)
    ]
    return dict(
        safety=dict(
            torque_saturation_time=float(signals["safety_torque_saturation_time"][0]),
            peak_joint_speed=peak.tolist(),
            joint_speed_limit=limit.tolist(),
            peak_joint_speed_ratio=float(np.max(peak / limit)),
            peak_tool_speed=float(signals["safety_peak_tool_speed"][0]),
            tool_speed_limit=float(signals["safety_tool_speed_limit"][0]),
            stopped=bool(events),
        ),
        safety_events=events,
    )


def safety_summary(metrics: dict) -> str:
    """One line: torque-saturation time, peak joint speed against its limit, peak tool speed,
    and the breaches (none, or the first)."""
    s = metrics["safety"]
    peak = np.asarray(s["peak_joint_speed"])
    limit = np.asarray(s["joint_speed_limit"])
    j = int(np.argmax(peak / limit))
    events = metrics.get("safety_events") or []
    tail = f"{len(events)} breach(es), first {describe_event(events[0])}" if events else "no breach"
    return (
        f"safety: torque saturated {s['torque_saturation_time']:.3f} s, peak joint speed "
        f"{100 * s['peak_joint_speed_ratio']:.0f} % of its limit (A{j + 1} {peak[j]:.2f} of "
        f"{limit[j]:.2f} rad/s), peak tool speed {s['peak_tool_speed']:.2f} m/s (limit "
        f"{s['tool_speed_limit']:g}); {tail}"
    )
