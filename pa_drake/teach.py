"""Teach the simulated arm yourself, live in the browser: ``pa-drake teach``.

The simulated person of :mod:`pa_drake.operator` is replaced by you. The diagram is the one of
:func:`pa_drake.diagram.build_simulation` (learning, role allocation and controller unchanged;
the robot still learns from its own estimate of F_h from the joint torques), with this person::

    Meshcat (Ctrl + left-drag) ──► MeshcatMouseSpring ──┐
    Meshcat.GetGamepad() ────────► GamepadForce ────────┴─► ExternallyAppliedSpatialForce-
                                                            Multiplexer
                                                                  │
                                                                  ▼
                        plant (applied force) ◄── spatial_force ── HandMonitor ── hand_force, grip,
                                                                   segment ──► loggers, review
    Meshcat buttons ──► TeachControls ── requests, recording ──► the session loop (:func:`teach`)

* The mouse: Drake's ``MeshcatMouseSpring`` (added by ``ApplyVisualizationConfig`` with
  ``mouse_interaction_stiffness``) pulls the grabbed point of the body towards the cursor. Its
  mass-normalised stiffness is :data:`HAND_SPRING` divided by the tool body's mass, so a 5 cm
  drag of the handle pulls with 10 N. The hand holds the handle: the force of a drag anywhere
  on the tool acts at the handle's grasp point (a drag on the handle's end does not twist the
  tool about the flange).
* A gamepad (standard mapping): the left stick is the hand's force in the task plane (up: away
  from the camera, right: the camera's right), up to :data:`GAMEPAD_FORCE`; the right trigger
  presses along the plane's normal, towards the table, up to :data:`GAMEPAD_PRESS`.
* Buttons (with keys): reset (R), start/stop recording (Space), free space / wiping (M),
  quit (Q). A stopped recording is written like a ``pa-drake run`` (:func:`write_recording`).

Everything the session remembers while it runs (the hand, the grip, the segments, the button
clicks seen, the recording) lives in the Context's discrete state of the systems below.
"""

from __future__ import annotations

import collections
import dataclasses
import json
import math
import sys
import time
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import TYPE_CHECKING, TextIO

import numpy as np
import numpy.typing as npt
from pydrake.common.value import AbstractValue, Value
from pydrake.lcm import DrakeLcm
from pydrake.math import RigidTransform
from pydrake.multibody.math import SpatialForce
from pydrake.multibody.plant import (
    ExternallyAppliedSpatialForce,
    ExternallyAppliedSpatialForceMultiplexer,
)
from pydrake.multibody.tree import BodyIndex
from pydrake.systems.framework import DiagramBuilder, LeafSystem, OutputPort
from pydrake.visualization import ApplyVisualizationConfig, VisualizationConfig

from pa_drake.params import RoleAllocationParams
from pa_drake.scenario import (
    GENERALIZATION_OPTIONS,
    PLANES,
    PatternConfig,
    ReleaseConfig,
    Scenario,
    SegmentConfig,
    TableConfig,
    TaskConfig,
)

if TYPE_CHECKING:  # annotations only; pa_drake.diagram is imported where it is used
    from pydrake.geometry import Meshcat

    from pa_drake.diagram import Simulation
    from pa_drake.robot.plant import ArmWorld
    from pa_drake.viz import ReviewParams

#: Stiffness of the mouse's spring on the handle [N/m]: 10 N for a 5 cm drag.
HAND_SPRING = 200.0
#: Largest in-plane force of the gamepad's left stick [N].
GAMEPAD_FORCE = 20.0
#: Largest press of the gamepad's right trigger along the task plane's normal [N].
GAMEPAD_PRESS = 15.0
#: Stick deflection below which the stick counts as released.
GAMEPAD_DEADZONE = 0.12
#: Standard-mapping indices: left stick x, y (axes); right trigger (buttons).
GAMEPAD_STICK = (0, 1)
GAMEPAD_TRIGGER = 7
#: Period of reading the gamepad and the buttons [s].
POLL_PERIOD = 0.02
#: A force below this counts as no hand on the handle [N].
GRIP_FORCE = 1e-6
#: The grip ends after the force has been zero this long [s] (a drag that pauses is one grasp).
RELEASE_HOLD = 0.1
#: The session's buttons: name → (label, key code).
BUTTONS = {
    "reset": ("Reset (R)", "KeyR"),
    "record": ("Start/stop recording (Space)", "Space"),
    "mode": ("Free space / wiping (M)", "KeyM"),
    "quit": ("Quit (Q)", "KeyQ"),
}
#: Sliders of the live page that are not the review's: label → (min, max, step).
SLIDERS = {
    "hand force [N]": (0.0, 40.0, 0.1),
    "real-time rate": (0.0, 2.0, 0.01),
    "recording [s]": (0.0, 3600.0, 0.1),
}
#: The teach view: steep enough that a drag in the screen plane is mostly a drag in the table
#: plane [m], [deg].
TEACH_CAMERA = dict(
    camera_position=(0.64, -0.46, 1.18), camera_target=(0.52, 0.0, 0.22), camera_fov=45.0
)
#: When the wiping task's role allocation starts (the sponge is on the table by then) [s].
WIPING_START = 2.0
MODES = ("free space", "wiping")
#: Window of the real-time rate shown [s of wall time].
RATE_WINDOW = 2.0


# --------------------------------------------------------------------------------------------
# Tasks
# --------------------------------------------------------------------------------------------


def teach_scenario(mode: str) -> Scenario:
    """The built-in task of a mode: ``free space`` (x, y learned, z held) or ``wiping`` (the
    table of sims/wiping.yaml, z force-controlled), both with the general profile
    (:data:`pa_drake.scenario.GENERALIZATION_OPTIONS`, docs/design.md §8): a person's own
    circles are of any size and rhythm, and with the paper's forms κ rose before Ω was learned
    (Ω 0.81 against 2 rad/s in the browser lesson of tests/test_teach.py)."""
    from pa_drake.sweep.spec import scenario_with_settings

    if mode == "free space":
        scenario = Scenario(
            duration=600.0,
            task=TaskConfig(learned_axes=["x", "y"]),
            segments=[SegmentConfig(start=0.0)],
        )
    elif mode == "wiping":
        task = TaskConfig(
            learned_axes=["x", "y"],
            force_controlled_axis="z",
            role_allocation=RoleAllocationParams(lambda_1=0.0125),
        )
        scenario = Scenario(
            duration=600.0,
            task=task,
            table=TableConfig(height=0.19),
            segments=[SegmentConfig(start=WIPING_START)],
        )
    else:
        raise ValueError(f"mode = {mode!r} is invalid: one of {', '.join(MODES)}")
    return scenario_with_settings(scenario, GENERALIZATION_OPTIONS, f"teach ({mode})")[0]


def scenario_mode(scenario: Scenario) -> str:
    """``wiping`` for a scenario with a table and a force-controlled axis, else ``free space``."""
    return (
        "wiping"
        if scenario.table is not None and scenario.task.force_controlled_axis
        else "free space"
    )


def teach_camera(scenario: Scenario) -> ReviewParams:
    """The review drawing's parameters for the teach view."""
    from pa_drake.viz import ReviewParams

    return ReviewParams(**TEACH_CAMERA)


def plane_directions(
    camera_position: npt.ArrayLike, camera_target: npt.ArrayLike, normal: npt.ArrayLike
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Unit vectors in the task plane (normal ``normal``): the camera's right and its forward
    direction, each projected onto the plane (3 each)."""
    from pa_drake.viz import camera_frame

    n = np.asarray(normal, float) / np.linalg.norm(normal)
    right, forward, _ = camera_frame(camera_position, camera_target)
    out = []
    for d in (right, forward):
        d = d - (d @ n) * n
        out.append(d / np.linalg.norm(d))
    return out[0], out[1], n


def gamepad_force(
    axes: Sequence[float],
    button_values: Sequence[float],
    right: npt.ArrayLike,
    forward: npt.ArrayLike,
    normal: npt.ArrayLike,
) -> np.ndarray:
    """The hand's force from a gamepad's state (standard mapping) [N] (3).

    Left stick: ``GAMEPAD_FORCE`` · (x · right − y · forward) (the stick's y is +1 pulled
    down), zero inside ``GAMEPAD_DEADZONE`` of its deflection; right trigger:
    −``GAMEPAD_PRESS`` · value · normal.
    """
    f = np.zeros(3)
    if len(axes) > max(GAMEPAD_STICK):
        x, y = float(axes[GAMEPAD_STICK[0]]), float(axes[GAMEPAD_STICK[1]])
        r = math.hypot(x, y)
        if r > GAMEPAD_DEADZONE:
            scale = min(1.0, (r - GAMEPAD_DEADZONE) / (1.0 - GAMEPAD_DEADZONE)) / r
            f += GAMEPAD_FORCE * scale * (x * np.asarray(right) - y * np.asarray(forward))
    if len(button_values) > GAMEPAD_TRIGGER:
        f -= (
            GAMEPAD_PRESS
            * min(1.0, max(0.0, float(button_values[GAMEPAD_TRIGGER])))
            * np.asarray(normal)
        )
    return f


# --------------------------------------------------------------------------------------------
# Systems
# --------------------------------------------------------------------------------------------


class GamepadForce(LeafSystem):
    """The hand's force from the first gamepad connected to Meshcat's page.

    Reads ``Meshcat.GetGamepad()`` every ``period`` and holds :func:`gamepad_force` in its state.

    Output ports:
        spatial_force: one ``ExternallyAppliedSpatialForce`` on the handle point [N].
        force: the same force, world frame (3) [N].
    """

    def __init__(
        self,
        meshcat: Meshcat,
        handle_body_index: BodyIndex,
        handle_point: npt.ArrayLike,
        right: npt.ArrayLike,
        forward: npt.ArrayLike,
        normal: npt.ArrayLike,
        period: float = POLL_PERIOD,
    ) -> None:
        super().__init__()
        self._meshcat = meshcat
        self._dirs = (
            np.asarray(right, float),
            np.asarray(forward, float),
            np.asarray(normal, float),
        )
        self._force = self.DeclareDiscreteState(3)
        self.DeclarePeriodicDiscreteUpdateEvent(period, 0.0, self._update)
        self._body = handle_body_index
        self._point = np.asarray(handle_point, float).reshape(3)
        self.DeclareAbstractOutputPort(
            "spatial_force",
            lambda: AbstractValue.Make([ExternallyAppliedSpatialForce()]),
            self._calc_spatial_force,
            prerequisites_of_calc={self.discrete_state_ticket(self._force)},
        )
        self.DeclareStateOutputPort("force", self._force)

    def _update(self, context, discrete_state):
        pad = self._meshcat.GetGamepad()
        f = (
            np.zeros(3)
            if pad.index is None
            else gamepad_force(pad.axes, pad.button_values, *self._dirs)
        )
        discrete_state.get_mutable_vector(self._force).SetFromVector(f)

    def _calc_spatial_force(self, context, output):
        force = ExternallyAppliedSpatialForce()
        force.body_index = self._body
        force.p_BoBq_B = self._point
        force.F_Bq_W = SpatialForce(
            tau=np.zeros(3), f=context.get_discrete_state(self._force).value()
        )
        output.set_value([force])


class HandMonitor(LeafSystem):
    """The hand on the handle: the forces of the mouse and the gamepad, summed at the handle's
    grasp point, as the plant, the review drawing and the recording see them.

    Discrete at ``time_step`` (the force applied over one step is the one sampled at its start).
    Input ports:
        applied_force: the hand's forces (``ExternallyAppliedSpatialForce`` list); those on the
            handle's body are moved to the grasp point, those on other bodies (a drag on a link)
            are applied where they act.
        body_poses: the plant's body poses (abstract).
    Output ports:
        spatial_force: the forces for the plant's applied-force input (list).
        hand_force (state): the sum of the forces, world frame (3) [N].
        intended_position: the tool-tip point under the handle (3) [m].
        grip: 1 while a force is applied, 0 once it has been zero for ``RELEASE_HOLD`` (1).
        segment: number of grasps so far − 1 (−1 before the first) (1).
    """

    def __init__(
        self,
        handle_body_index: BodyIndex,
        handle_point: npt.ArrayLike,
        tip_to_handle: npt.ArrayLike,
        time_step: float,
    ) -> None:
        super().__init__()
        self._forces = self.DeclareAbstractInputPort(
            "applied_force", Value[list[ExternallyAppliedSpatialForce]]()
        )
        self._poses = self.DeclareAbstractInputPort("body_poses", Value[list[RigidTransform]]())
        self._body = int(handle_body_index)
        self._body_index = handle_body_index
        self._point = np.asarray(handle_point, float).reshape(3)
        self._tip_to_handle = np.asarray(tip_to_handle, float).reshape(3)
        self._dt = time_step
        self._g_force = self.DeclareDiscreteState(3)
        self._g_intended = self.DeclareDiscreteState(3)
        self._g_grip = self.DeclareDiscreteState(1)
        self._g_segment = self.DeclareDiscreteState(np.array([-1.0]))
        self._g_idle = self.DeclareDiscreteState(1)  # time the force has been zero [s]
        # Forces on other bodies: body index, point in the body (3), force (3) [m], [N].
        self._g_other = self.DeclareAbstractState(AbstractValue.Make(()))
        self.DeclarePeriodicUnrestrictedUpdateEvent(time_step, 0.0, self._update)
        self.DeclareAbstractOutputPort(
            "spatial_force",
            lambda: AbstractValue.Make([ExternallyAppliedSpatialForce()]),
            self._calc_spatial_force,
            prerequisites_of_calc={self.all_state_ticket()},
        )
        self.DeclareStateOutputPort("hand_force", self._g_force)
        self.DeclareStateOutputPort("intended_position", self._g_intended)
        self.DeclareStateOutputPort("grip", self._g_grip)
        self.DeclareStateOutputPort("segment", self._g_segment)

    def _update(self, context, state):
        discrete_state = state.get_mutable_discrete_state()
        f = np.zeros(3)
        handle = np.zeros(3)
        other = []
        for applied in self._forces.Eval(context):
            force = applied.F_Bq_W.translational()
            f += force
            if int(applied.body_index) == self._body:
                handle += force
            elif float(force @ force) > 0.0:
                other.append(
                    (
                        int(applied.body_index),
                        tuple(applied.p_BoBq_B),
                        tuple(applied.F_Bq_W.get_coeffs()),
                    )
                )
        state.get_mutable_abstract_state(int(self._g_other)).set_value(
            (tuple(handle.tolist()), tuple(other))
        )
        X = self._poses.Eval(context)[self._body]
        discrete_state.get_mutable_vector(self._g_force).SetFromVector(f)
        discrete_state.get_mutable_vector(self._g_intended).SetFromVector(
            X.multiply(self._point) - self._tip_to_handle
        )
        grip = context.get_discrete_state(self._g_grip).GetAtIndex(0)
        idle = context.get_discrete_state(self._g_idle).GetAtIndex(0)
        if float(f @ f) > GRIP_FORCE**2:
            idle = 0.0
            if grip == 0.0:
                grip = 1.0
                segment = discrete_state.get_mutable_vector(self._g_segment)
                segment.SetAtIndex(0, segment.GetAtIndex(0) + 1.0)
        else:
            idle += self._dt
            if idle >= RELEASE_HOLD - 1e-9:
                grip = 0.0
        discrete_state.get_mutable_vector(self._g_grip).SetAtIndex(0, grip)
        discrete_state.get_mutable_vector(self._g_idle).SetAtIndex(0, idle)

    def _calc_spatial_force(self, context, output):
        held = context.get_abstract_state(int(self._g_other)).get_value()
        handle, other = held if held else ((0.0, 0.0, 0.0), ())
        forces = []
        force = ExternallyAppliedSpatialForce()
        force.body_index = self._body_index
        force.p_BoBq_B = self._point
        force.F_Bq_W = SpatialForce(tau=np.zeros(3), f=np.asarray(handle))
        forces.append(force)
        for body, point, coeffs in other:
            force = ExternallyAppliedSpatialForce()
            force.body_index = BodyIndex(body)
            force.p_BoBq_B = np.asarray(point)
            force.F_Bq_W = SpatialForce(np.asarray(coeffs))
            forces.append(force)
        output.set_value(forces)


class TeachControls(LeafSystem):
    """The session's buttons (:data:`BUTTONS`), read every ``period``.

    Output ports (state):
        requests: clicks of reset, mode and quit since the context was initialised (3).
        recording: [recording (0/1), its start [s], recordings finished, the last finished
            recording's start [s] and end [s]] (5).
    """

    _SEEN = slice(0, 4)

    def __init__(self, meshcat: Meshcat, period: float = POLL_PERIOD) -> None:
        super().__init__()
        self._meshcat = meshcat
        self._names = [BUTTONS[k][0] for k in ("reset", "record", "mode", "quit")]
        self._seen = self.DeclareDiscreteState(4)
        self._requests = self.DeclareDiscreteState(3)
        self._recording = self.DeclareDiscreteState(np.array([0.0, 0.0, 0.0, -1.0, -1.0]))
        self.DeclareInitializationDiscreteUpdateEvent(self._initialize)
        self.DeclarePeriodicDiscreteUpdateEvent(period, 0.0, self._update)
        self.DeclareStateOutputPort("requests", self._requests)
        self.DeclareStateOutputPort("recording", self._recording)

    def _clicks(self):
        return np.array([float(self._meshcat.GetButtonClicks(n)) for n in self._names])

    def _initialize(self, context, discrete_state):
        discrete_state.get_mutable_vector(self._seen).SetFromVector(self._clicks())

    def _update(self, context, discrete_state):
        clicks = self._clicks()
        seen = context.get_discrete_state(self._seen).value()
        new = np.maximum(clicks - seen, 0.0)
        if not new.any():
            return
        discrete_state.get_mutable_vector(self._seen).SetFromVector(clicks)
        requests = discrete_state.get_mutable_vector(self._requests)
        for i, k in ((0, 0), (1, 2), (2, 3)):
            requests.SetAtIndex(i, requests.GetAtIndex(i) + new[k])
        rec = discrete_state.get_mutable_vector(self._recording)
        t = context.get_time()
        for _ in range(int(new[1])):
            if rec.GetAtIndex(0) > 0:
                rec.SetFromVector(
                    [0.0, rec.GetAtIndex(1), rec.GetAtIndex(2) + 1.0, rec.GetAtIndex(1), t]
                )
            else:
                rec.SetAtIndex(0, 1.0)
                rec.SetAtIndex(1, t)


# --------------------------------------------------------------------------------------------
# Diagram
# --------------------------------------------------------------------------------------------


def add_controls(meshcat: Meshcat) -> None:
    """The session's buttons and sliders on the live page (kept if already there)."""
    buttons = set(meshcat.GetButtonNames())
    for label, key in BUTTONS.values():
        if label not in buttons:
            meshcat.AddButton(label, key)
    sliders = set(meshcat.GetSliderNames())
    for label, (lo, hi, step) in SLIDERS.items():
        if label not in sliders:
            meshcat.AddSlider(label, lo, hi, step, lo)


def make_person(
    meshcat: Meshcat, review_params: ReviewParams, home_joint_positions: npt.ArrayLike
) -> Callable[[DiagramBuilder, ArmWorld, OutputPort], dict[str, OutputPort]]:
    """The ``person`` of :func:`pa_drake.diagram.build_simulation` for a teach session: the
    mouse spring and the gamepad joined by a multiplexer into the plant's applied force, the
    hand monitor, and the session's controls (named ``teach_controls``)."""

    def person(builder, world, automation_level):
        plant = world.plant
        mass = world.handle_body.default_mass()
        config = VisualizationConfig()
        config.publish_illustration = False  # the review adds the arm's visualiser
        config.publish_proximity = False
        config.publish_contacts = False
        config.publish_inertia = False
        config.enable_alpha_sliders = False
        config.mouse_interaction_stiffness = HAND_SPRING / mass
        ApplyVisualizationConfig(
            config,
            builder,
            plant=plant,
            scene_graph=world.scene_graph,
            meshcat=meshcat,
            lcm=DrakeLcm("memq://null"),
        )
        spring = next(s for s in builder.GetSystems() if s.get_name() == "meshcat_mouse_spring")
        spring_out = spring.GetOutputPort("applied_spatial_force")
        builder.Disconnect(spring_out, plant.get_applied_spatial_force_input_port())
        normal = (
            np.asarray(world.table_normal, float)
            if getattr(world, "table_normal", None) is not None
            else np.array([0, 0, 1.0])
        )
        right, forward, n = plane_directions(
            review_params.camera_position, review_params.camera_target, normal
        )
        pad = builder.AddNamedSystem(
            "gamepad_force",
            GamepadForce(meshcat, world.handle_body.index(), world.handle_point, right, forward, n),
        )
        mux = builder.AddNamedSystem("hand_forces", ExternallyAppliedSpatialForceMultiplexer(2))
        builder.Connect(spring_out, mux.get_input_port(0))
        builder.Connect(pad.GetOutputPort("spatial_force"), mux.get_input_port(1))
        q0 = np.asarray(home_joint_positions, float)
        monitor = builder.AddNamedSystem(
            "hand_monitor",
            HandMonitor(
                world.handle_body.index(),
                world.handle_point,
                _tip_to_handle(world, q0),
                time_step=plant.time_step(),
            ),
        )
        builder.Connect(mux.get_output_port(), monitor.GetInputPort("applied_force"))
        builder.Connect(plant.get_body_poses_output_port(), monitor.GetInputPort("body_poses"))
        builder.Connect(
            monitor.GetOutputPort("spatial_force"), plant.get_applied_spatial_force_input_port()
        )
        builder.AddNamedSystem("teach_controls", TeachControls(meshcat))
        return {
            name: monitor.GetOutputPort(name)
            for name in ("hand_force", "intended_position", "grip", "segment")
        }

    return person


def _tip_to_handle(world, q) -> np.ndarray:
    """Offset from the tool tip to the handle point, world frame, at joint positions q [m]."""
    ctx = world.plant.CreateDefaultContext()
    world.plant.SetPositions(ctx, world.arm, q)
    p_handle = world.handle_body.EvalPoseInWorld(ctx).multiply(world.handle_point)
    return p_handle - world.tool_frame.CalcPoseInWorld(ctx).translation()


def build_teach_simulation(scenario: Scenario, meshcat: Meshcat) -> Simulation:
    """The teach diagram of a scenario's task (its segments are not used)."""
    from pa_drake import precompile
    from pa_drake.diagram import build_simulation

    params = teach_camera(scenario)
    add_controls(meshcat)
    sim = precompile.build(  # a first session's kernels, on two processes
        lambda: build_simulation(
            scenario,
            meshcat=meshcat,
            person=make_person(meshcat, params, np.radians(scenario.task.home_joint_positions_deg)),
            review_params=params,
        )
    )
    find = {s.get_name(): s for s in sim.diagram.GetSystems()}
    for name in ("hand_monitor", "teach_controls", "gamepad_force"):
        sim.systems[name] = find[name]
    return sim


# --------------------------------------------------------------------------------------------
# Recording → the files of a run
# --------------------------------------------------------------------------------------------


def fit_pattern(
    t: npt.ArrayLike,
    points: npt.ArrayLike,
    plane: str,
    frequency_guess: float | None,
    harmonics: int = 3,
) -> PatternConfig:
    """The periodic pattern that best explains a guided path: a ``fourier`` shape in ``plane``
    whose basic frequency [rad/s] minimises the least-squares residual of a ``harmonics``-term
    Fourier series over [0.7, 1.4] × ``frequency_guess`` (over [0.5, 6] rad/s without a guess);
    its centre is the series' constant term (the mean for the axis off the plane) [m]."""
    t = np.asarray(t, float)
    points = np.asarray(points, float)
    a0, a1 = PLANES[plane]
    uv = points[:, [a0, a1]]
    if frequency_guess is not None and math.isfinite(frequency_guess) and frequency_guess > 0:
        grid = np.linspace(0.7, 1.4, 281) * frequency_guess
    else:
        grid = np.linspace(0.5, 6.0, 551)
    tau = t - t[0]

    def design(w):
        cols = [np.ones_like(tau)]
        for k in range(1, harmonics + 1):
            cols += [np.cos(k * w * tau), np.sin(k * w * tau)]
        return np.column_stack(cols)

    best = None
    for w in grid:
        A = design(w)
        coef, *_ = np.linalg.lstsq(A, uv, rcond=None)
        r = float(((A @ coef - uv) ** 2).sum())
        if best is None or r < best[0]:
            best = (r, w, coef)
    _, w, coef = best
    center = points.mean(axis=0)
    center[a0], center[a1] = coef[0]
    # The series in τ from the window's start; the pattern's θ = ω τ from the segment's start
    # differs by a phase, which the path metrics do not see (they are phase-free).
    fu = [float(c) for c in coef[1:, 0]]
    fv = [float(c) for c in coef[1:, 1]]
    return PatternConfig(
        shape="fourier",
        center=[float(c) for c in center],
        plane=plane,
        frequency=float(w),
        fourier_u=fu,
        fourier_v=fv,
    )


def recorded_segments(signals: dict, plane: str, periods: float = 3.0) -> list[SegmentConfig]:
    """Segments of a recording: one per grasp (grip rising), each with the pattern
    :func:`fit_pattern` finds in the tool's path over its last ``periods`` periods (at the
    learned Ω) before the release (or over the whole grasp if shorter)."""
    t = signals["time"]
    grip = signals["grip"][:, 0] > 0.5
    omega = signals["common_frequency"][:, 0]
    pos = signals["tool_position"]
    rises = np.flatnonzero(grip & ~np.r_[False, grip[:-1]])
    segments = []
    for k, i in enumerate(rises):
        end = rises[k + 1] if k + 1 < len(rises) else len(t)
        held = np.flatnonzero(~grip[i:end])
        j = i + (held[0] if held.size else end - i)  # release (or the segment's end)
        guess = float(omega[max(j - 1, i)])
        span = periods * 2 * math.pi / guess if guess > 0 else t[j - 1] - t[i]
        win = (t >= max(t[i], t[j - 1] - span)) & (t <= t[j - 1]) & (np.arange(len(t)) >= i)
        if win.sum() < 8:
            win = np.zeros(len(t), bool)
            win[i : max(j, i + 8)] = True
        pattern = fit_pattern(t[win], pos[win], plane, guess)
        # The segment starts at the last sample before the grasp (the grip is 0 there, as it is
        # at the start of a simulated person's segment).
        segments.append(
            SegmentConfig(
                start=float(t[max(i - 1, 0)]), pattern=pattern, release=ReleaseConfig(rule="never")
            )
        )
    return segments


def slice_signals(sim: Simulation, signals: dict, start: float, end: float) -> dict:
    """The logged signals between ``start`` and ``end`` [s], times counted from ``start``."""
    t = signals["time"]
    keep = (t >= start - 1e-9) & (t <= end + 1e-9)
    out = dict(signals)
    for name in sim.loggers:
        out[name] = signals[name][keep]
    out["time"] = t[keep] - start
    return out


def write_recording(
    sim: Simulation,
    signals: dict,
    out_dir: str | Path,
    meshcat: Meshcat | None = None,
    wall_time: float = 0.0,
    plots: bool = True,
) -> dict:
    """Write a recording as ``pa-drake run`` writes a run: ``metrics.json``, ``signals.npz``,
    the plots and (with a ``meshcat`` holding the recording) ``replay.html``; return the
    metrics. The scenario's segments are the grasps of :func:`recorded_segments`; without a
    grasp, the metrics have no segments."""
    from pa_drake.metrics import run_metrics
    from pa_drake.plots import write_plots
    from pa_drake.run import json_default
    from pa_drake.viz import write_replay

    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    axes = sim.learned_axes
    plane = "".join("xyz"[a] for a in axes) if len(axes) == 2 else "xy"
    segments = recorded_segments(signals, plane)
    duration = float(signals["time"][-1]) if len(signals["time"]) else 0.0
    scenario = dataclasses.replace(sim.scenario, duration=max(duration, 1e-3), segments=segments)
    metrics = run_metrics(scenario, signals, wall_time)
    if not segments:
        metrics["floors_missed"] = []
    metrics["teach"] = dict(
        segments_from="grasp and release of the hand (grip)",
        pattern=(
            "fourier series fitted to the tool's path over the last 3 periods of each "
            "grasp; intended_frequency: its best-fitting basic frequency"
        ),
        patterns=[dataclasses.asdict(s.pattern) for s in segments],
    )
    files = []
    with open(out / "signals.npz", "wb") as f:
        np.savez_compressed(f, **signals)
    files.append(out / "signals.npz")
    if plots and segments:
        files += [Path(p) for p in write_plots(scenario, signals, metrics, out)]
    if meshcat is not None:
        files.append(Path(write_replay(meshcat, out / "replay.html")))
    (out / "metrics.json").write_text(
        json.dumps(metrics, indent=2, default=json_default), encoding="utf-8"
    )
    files.append(out / "metrics.json")
    metrics["files"] = [str(f) for f in files]
    return metrics


# --------------------------------------------------------------------------------------------
# The session
# --------------------------------------------------------------------------------------------


@dataclasses.dataclass
class TeachStatus:
    """What the session loop shows after each step: simulated time [s], κ, Ω [rad/s], the tool
    tip [m] and the hand's force [N], the actual real-time rate, recording or not, mode."""

    time: float
    kappa: float
    omega: float
    tool_position: np.ndarray
    hand_force: np.ndarray
    realtime_rate: float
    recording: bool
    mode: str


def teach(
    scenario: Scenario | None,
    meshcat: Meshcat,
    out_dir: str | Path = "out/teach",
    realtime_rate: float = 1.0,
    step: float = 0.05,
    on_step: Callable[[TeachStatus], bool | None] | None = None,
    stream: TextIO = sys.stderr,
    log_window: float = 60.0,
) -> list[Path]:
    """Run a teach session until Quit (or ``on_step`` returns False); return the folders of
    the recordings written (``out_dir``/recording-NNN).

    ``scenario``: the task to start with (None: free space); Free space / wiping switches to
    the other built-in task (:func:`teach_scenario`). The simulator runs at ``realtime_rate``
    (0: as fast as it can), in steps of ``step`` s of simulated time; after each,
    ``on_step(status)`` gets a :class:`TeachStatus`. Outside a recording, the loggers keep
    at most the last ``log_window`` s.
    """
    from pa_drake.diagram import collect_signals
    from pa_drake.viz import RECORDING_FPS

    scenario = scenario if scenario is not None else teach_scenario("free space")
    mode = scenario_mode(scenario)
    written = []
    quit_session = False
    while not quit_session:
        sim = build_teach_simulation(scenario, meshcat)
        simulator = sim.make_simulator()
        simulator.set_target_realtime_rate(realtime_rate)
        ctx = simulator.get_context()
        controls = sim.systems["teach_controls"]
        controls_ctx = controls.GetMyContextFromRoot(ctx)
        ports = dict(
            kappa=sim.systems["role_allocation"].GetOutputPort("automation_level"),
            omega=sim.systems["oscillators"].GetOutputPort("common_frequency"),
            tool=sim.systems["controller"].GetOutputPort("tool_position"),
            force=sim.systems["hand_monitor"].GetOutputPort("hand_force"),
        )
        contexts = dict(
            kappa=sim.systems["role_allocation"],
            omega=sim.systems["oscillators"],
            tool=sim.systems["controller"],
            force=sim.systems["hand_monitor"],
        )
        contexts = {k: s.GetMyContextFromRoot(ctx) for k, s in contexts.items()}
        finished = 0
        recording = False
        log_start = ctx.get_time()
        rates = collections.deque([(time.perf_counter(), ctx.get_time())])
        stream.write(f"teach: {mode}\n")
        stream.flush()
        while True:
            simulator.AdvanceTo(ctx.get_time() + step)
            t = ctx.get_time()
            requests = controls.GetOutputPort("requests").Eval(controls_ctx)
            rec = controls.GetOutputPort("recording").Eval(controls_ctx)
            now = time.perf_counter()
            rates.append((now, t))
            while len(rates) > 2 and now - rates[1][0] >= RATE_WINDOW:
                rates.popleft()
            rate = (t - rates[0][1]) / (now - rates[0][0]) if now > rates[0][0] else 0.0
            status = TeachStatus(
                time=t,
                kappa=float(ports["kappa"].Eval(contexts["kappa"])[0]),
                omega=float(ports["omega"].Eval(contexts["omega"])[0]),
                tool_position=np.array(ports["tool"].Eval(contexts["tool"])),
                hand_force=np.array(ports["force"].Eval(contexts["force"])),
                realtime_rate=rate,
                recording=recording,
                mode=mode,
            )
            meshcat.SetSliderValue(
                "hand force [N]", round(float(np.linalg.norm(status.hand_force)), 1)
            )
            meshcat.SetSliderValue("real-time rate", round(rate, 2))
            meshcat.SetSliderValue("recording [s]", round(t - rec[1], 1) if recording else 0.0)
            leave = (on_step is not None and on_step(status) is False) or bool(requests.any())
            if rec[0] > 0 and not recording and not leave:  # a recording starts
                recording = True
                for logger in sim.loggers.values():
                    logger.FindMutableLog(ctx).Clear()
                meshcat.DeleteRecording()
                meshcat.StartRecording(
                    frames_per_second=RECORDING_FPS, set_visualizations_while_recording=True
                )
                meshcat.get_mutable_recording().set_start_time(t)
                rec_wall = now
            if recording and (rec[2] > finished or leave):  # a recording ends
                begin, end = (rec[3], rec[4]) if rec[2] > finished else (rec[1], t)
                finished = int(rec[2])
                recording = False
                meshcat.StopRecording()
                meshcat.PublishRecording()
                folder = Path(out_dir) / f"recording-{len(written) + 1:03d}"
                while folder.exists():
                    folder = folder.with_name(f"{folder.name}+")
                signals = slice_signals(sim, collect_signals(sim), begin, end)
                metrics = write_recording(
                    sim, signals, folder, meshcat=meshcat, wall_time=now - rec_wall
                )
                written.append(folder)
                stream.write(
                    f"teach: recording of {end - begin:.1f} s written to {folder} "
                    f"({len(metrics['segments'])} segments)\n"
                )
                stream.flush()
                log_start = t
            if not recording and t - log_start > log_window:
                for logger in sim.loggers.values():
                    logger.FindMutableLog(ctx).Clear()
                log_start = t
            if leave:
                break
        if requests[2] > 0 or not requests.any():  # quit (or on_step said so)
            quit_session = True
        elif requests[1] > 0:  # the other task
            mode = MODES[1 - MODES.index(mode)]
            scenario = teach_scenario(mode)
        # else reset: the same task anew
    return written
