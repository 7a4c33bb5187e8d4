"""Visual review of a run in Meshcat: live in the browser, and a replay file that opens offline.

:func:`add_review_visualization` adds to the diagram

* Drake's ``MeshcatVisualizer`` for the arm, the tool and the table (illustration geometry);
* a :class:`ReviewVisualizer` that draws what the method is doing, at ``publish_period``:

  - the person's hand (a translucent sphere on the grip, where the person's hand means to be,
    shown while gripping) and the force it applies to the handle, an arrow from the hand of
    length ‖F_h‖·``force_scale``;
  - the recent path of the tool tip p and the recent path the DMP draws, p_d, as two tubes of
    different colours (the last ``trail_duration`` seconds);
  - the tool coloured by the automation level κ: :data:`PERSON_COLOR` while the person leads
    (κ = 0), :data:`ROBOT_COLOR` when the robot does (κ = 1), blended linearly between;
  - a panel of three gauges, each a glyph, a bar and a seven-segment read-out: κ ∈ [0, 1], the
    common frequency Ω [rad/s] (full bar at ``frequency_full_scale``) and the tank energy [J]
    (full bar at the tank's capacity); in the live page the same values also sit on three sliders.

Everything is drawn with ``SetObject``/``SetTransform``/``SetProperty``, so it is also keyed into
Meshcat's recording (``Meshcat.StartRecording``): a page written by :func:`write_replay` replays
the run with the same drawing (sliders are not part of a replay, the gauges are). Objects are made
to appear and disappear in the replay by animating their ``visible`` property (a path tube is cut
into short pieces, each visible for ``trail_duration`` after it is complete), and colours by
animating the mesh material's ``material.color``.

The drawing reads ports only and never feeds back. It keeps a little visual-only state (the path
points not yet drawn, what was last sent) on the system itself; an initialization event clears it
and redraws the static objects, so a second simulation on the same diagram starts clean.

The replay page accepts ``#t=SECONDS`` (e.g. ``replay.html#t=60``): it then opens paused at that
simulated time instead of playing from the start.
"""

from __future__ import annotations

import dataclasses
import itertools
import math
from collections.abc import Callable, Collection, Iterable
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np
import numpy.typing as npt
from pydrake.common.eigen_geometry import Quaternion
from pydrake.geometry import (
    Box,
    Cylinder,
    Meshcat,
    MeshcatAnimation,
    MeshcatCone,
    MeshcatParams,
    MeshcatVisualizer,
    MeshcatVisualizerParams,
    Rgba,
    Role,
    Sphere,
)
from pydrake.math import RigidTransform, RotationMatrix
from pydrake.systems.framework import DiagramBuilder, LeafSystem, OutputPort

if TYPE_CHECKING:
    from pa_drake.robot.plant import ArmWorld

#: Tool colour while the person leads (κ = 0), RGB.
PERSON_COLOR = (0.80, 0.15, 0.70)
#: Tool colour when the robot leads (κ = 1), RGB.
ROBOT_COLOR = (0.10, 0.45, 0.95)
#: Tube along the recent path of the tool tip p, RGBA.
TOOL_PATH_COLOR = (0.12, 0.12, 0.12, 1.0)
#: Tube along the recent path of the DMP's output p_d, RGBA.
DESIRED_PATH_COLOR = (0.05, 0.70, 0.30, 1.0)
#: The person's hand, RGBA (translucent, so the tool stays visible through it).
HAND_COLOR = (0.93, 0.72, 0.58, 0.55)
#: The force arrow, RGBA.
FORCE_COLOR = (0.85, 0.10, 0.10, 1.0)
#: Gauge bars of Ω and of the tank (κ's bar takes the κ colour), RGBA.
FREQUENCY_COLOR = (0.10, 0.60, 0.60, 1.0)
TANK_COLOR = (0.95, 0.70, 0.05, 1.0)
#: Glyphs, read-outs and the gauges' frames, RGBA.
INK_COLOR = (0.10, 0.10, 0.12, 1.0)
FRAME_COLOR = (0.20, 0.20, 0.25, 0.18)

#: Publishes per update of what only the live page shows (sliders, a new browser's view).
_LIVE_ONLY_EVERY = 8
#: Sizes of the drawing [m].
_HEAD_LENGTH = 0.025
_GLYPH_SIZE = 0.04
_DIGIT_SIZE = 0.04
_DIGIT_PITCH = 0.045
_STROKE = 0.0055
_BAR_LENGTH = 0.20
_BAR_HEIGHT = 0.032
_ROW_PITCH = 0.065
#: The κ bar's own colour (overwritten by the κ colour at every publish).
KAPPA_ROW_COLOR = (*PERSON_COLOR, 1.0)

#: Distance along the grip from the handle point to the drawn hand [m] (the crossbar is 0.16 m).
GRIP_REACH = 0.065

#: Frame rate of a recording [1/s]: half the drawing rate. The replay interpolates poses,
#: scales and colours between frames; a frame keeps the later of its two publishes.
RECORDING_FPS = 16.0

#: With a table, the path tubes are drawn this far along its normal above the points [m]: the
#: tool tip sinks ≈6 mm below the surface as the sponge is pressed.
TABLE_PATH_LIFT = 0.012

#: Root of everything the review visualiser draws.
REVIEW_PREFIX = "/review"
#: Tool visuals left in their own colour (the grip stays dark where the hand holds it).
UNCOLORED_TOOL_VISUALS = ("handle_visual",)


def kappa_color(kappa: float) -> np.ndarray:
    """RGBA of the tool at automation level κ: PERSON_COLOR at 0, ROBOT_COLOR at 1, linear."""
    k = min(1.0, max(0.0, float(kappa))) if math.isfinite(kappa) else 0.0
    rgb = (1.0 - k) * np.asarray(PERSON_COLOR) + k * np.asarray(ROBOT_COLOR)
    return np.append(rgb, 1.0)


@dataclasses.dataclass(frozen=True)
class ReviewParams:
    """How the review is drawn.

    Attributes:
        publish_period: drawing period [s] (about 30 Hz; the same as the arm's visualiser).
        trail_duration: length of the recent paths shown [s].
        trail_every: publishes per path sample (2: the paths are sampled at 16 Hz).
        trail_piece: samples per piece of a path tube (a piece appears once it is complete, so
            the replay's tubes lag the tool by up to trail_piece·trail_every publish periods).
        trail_radius: radius of the path tubes [m].
        force_scale: arrow length per newton [m/N].
        min_force: forces below this are not drawn [N].
        frequency_full_scale: Ω at a full gauge bar [rad/s].
        camera_position, camera_target: the initial view (world frame) [m]; None leaves the
            viewer's camera alone.
        camera_fov: vertical field of view of the perspective camera [deg].
        panel_view_position: where the gauge panel's lower-left corner sits in the initial
            view, in units of the view's half height from its centre (x right, y up), at the
            target's distance; (0.35, 0.45) keeps it inside 4:3 and wider windows.
    """

    publish_period: float = 1.0 / 32.0
    trail_duration: float = 4.0
    trail_every: int = 2
    trail_piece: int = 4
    trail_radius: float = 0.0025
    force_scale: float = 0.006
    min_force: float = 0.5
    frequency_full_scale: float = 4.0
    camera_position: tuple | None = (0.81, -0.80, 1.07)
    camera_target: tuple | None = (0.38, 0.0, 0.28)
    camera_fov: float = 45.0
    panel_view_position: tuple = (0.35, 0.45)

    def __post_init__(self):
        for name in (
            "publish_period",
            "trail_duration",
            "trail_radius",
            "force_scale",
            "frequency_full_scale",
            "camera_fov",
        ):
            value = getattr(self, name)
            if not (math.isfinite(value) and value > 0):
                raise ValueError(f"ReviewParams.{name} = {value!r} is out of range: must be > 0")
        for name in ("trail_every", "trail_piece"):
            value = getattr(self, name)
            if not (isinstance(value, int) and value >= 1):
                raise ValueError(
                    f"ReviewParams.{name} = {value!r} is invalid: must be an integer >= 1"
                )
        if not self.min_force >= 0:
            raise ValueError(
                f"ReviewParams.min_force = {self.min_force!r} is out of range: must be >= 0"
            )


# --------------------------------------------------------------------------------------------
# Geometry helpers (plain numpy)
# --------------------------------------------------------------------------------------------


def tube_mesh(
    points: npt.ArrayLike, radius: float, sides: int = 6
) -> tuple[np.ndarray, np.ndarray]:
    """A tube of ``radius`` around the polyline ``points`` (n ≥ 2, 3): (vertices 3×(n·sides),
    faces 3×(2·(n−1)·sides)), open at both ends.

    Each ring lies in the plane normal to the local tangent, its first axis horizontal
    (t × z, or t × x for a vertical tangent); coincident points take the previous tangent.
    """
    p = np.asarray(points, dtype=float).reshape(-1, 3)
    n = len(p)
    if n < 2:
        raise ValueError(f"tube_mesh needs at least 2 points, got {n}")
    t = np.gradient(p, axis=0)
    norms = np.linalg.norm(t, axis=1)
    last = np.array([1.0, 0.0, 0.0])
    for i in range(n):
        if norms[i] > 1e-12:
            last = t[i] / norms[i]
        t[i] = last
    ref = np.tile([0.0, 0.0, 1.0], (n, 1))
    vertical = np.abs(t[:, 2]) > 0.95
    ref[vertical] = [1.0, 0.0, 0.0]
    n1 = np.cross(t, ref)
    n1 /= np.linalg.norm(n1, axis=1, keepdims=True)
    n2 = np.cross(t, n1)
    a = 2.0 * np.pi * np.arange(sides) / sides
    ring = np.cos(a)[None, :, None] * n1[:, None, :] + np.sin(a)[None, :, None] * n2[:, None, :]
    vertices = (p[:, None, :] + radius * ring).reshape(-1, 3)
    i = np.arange(n - 1)[:, None]
    k = np.arange(sides)[None, :]
    v00 = i * sides + k
    v01 = i * sides + (k + 1) % sides
    v10 = v00 + sides
    v11 = v01 + sides
    faces = np.concatenate(
        [np.stack([v00, v01, v11], -1).reshape(-1, 3), np.stack([v00, v11, v10], -1).reshape(-1, 3)]
    )
    return vertices.T.copy(), faces.T.astype(np.int32).copy()


#: Seven-segment layout of a digit of height 1 and width 0.6: segment → (start, end) in (x, z).
_SEGMENTS = {
    "a": ((0.0, 1.0), (0.6, 1.0)),
    "b": ((0.6, 0.5), (0.6, 1.0)),
    "c": ((0.6, 0.0), (0.6, 0.5)),
    "d": ((0.0, 0.0), (0.6, 0.0)),
    "e": ((0.0, 0.0), (0.0, 0.5)),
    "f": ((0.0, 0.5), (0.0, 1.0)),
    "g": ((0.0, 0.5), (0.6, 0.5)),
}
_DIGITS = {
    "0": "abcdef",
    "1": "bc",
    "2": "abged",
    "3": "abgcd",
    "4": "fgbc",
    "5": "afgcd",
    "6": "afgedc",
    "7": "abc",
    "8": "abcdefg",
    "9": "abcdfg",
    " ": "",
}


def readout_segments(value: float, digits: int = 3) -> list[tuple[str, bool]]:
    """Three significant digits of a non-negative value as (lit segments, decimal point after)
    per digit, e.g. 0.874 → [("abcdef", True), ("abcdefg", False), ("abc", False)]."""
    v = max(0.0, float(value)) if math.isfinite(value) else 0.0
    text = None
    for decimals in range(digits - 1, -1, -1):
        s = f"{v:.{decimals}f}"
        if len(s.replace(".", "")) <= digits:
            text = s
            break
    if text is None:
        text = "9" * digits
    chars = []
    for ch in text:
        if ch == "." and chars:
            chars[-1] = (chars[-1][0], True)
        else:
            chars.append((ch, False))
    chars = [(" ", False)] * (digits - len(chars)) + chars
    return [(_DIGITS[c], dp) for c, dp in chars]


def _polyline_strokes(points) -> list[tuple[tuple[float, float], tuple[float, float]]]:
    return [(tuple(a), tuple(b)) for a, b in itertools.pairwise(points)]


def _arc(cx, cz, r, a0, a1, num):
    return [(cx + r * math.cos(a), cz + r * math.sin(a)) for a in np.linspace(a0, a1, num)]


#: Glyphs of the gauges in a unit box (x right, z up): κ, Ω and a tank (a battery outline).
GLYPHS = {
    "kappa": [((0.15, 0.0), (0.15, 0.7)), ((0.15, 0.28), (0.75, 0.7)), ((0.35, 0.42), (0.8, 0.0))],
    "omega": (
        _polyline_strokes(
            [
                (0.05, 0.0),
                (0.32, 0.0),
                *_arc(0.5, 0.55, 0.38, math.radians(240), math.radians(-60), 9),
                (0.68, 0.0),
                (0.95, 0.0),
            ]
        )
    ),
    "tank": (
        [
            *_polyline_strokes([(0.1, 0.0), (0.9, 0.0), (0.9, 0.8), (0.1, 0.8), (0.1, 0.0)]),
            ((0.35, 0.9), (0.65, 0.9)),
            ((0.2, 0.1), (0.8, 0.1)),
            ((0.2, 0.25), (0.8, 0.25)),
        ]
    ),
}


def _stroke_box(meshcat, path, a, b, width, rgba):
    """A stroke from a to b (x, z in the panel plane) drawn as a thin box."""
    a, b = np.asarray(a, float), np.asarray(b, float)
    d = b - a
    length = float(np.hypot(*d)) + width
    meshcat.SetObject(path, Box(length, width * 0.6, width), rgba)
    angle = math.atan2(d[1], d[0])
    mid = 0.5 * (a + b)
    meshcat.SetTransform(
        path, RigidTransform(RotationMatrix.MakeYRotation(-angle), [mid[0], 0.0, mid[1]])
    )


def _rgba(c) -> Rgba:
    return Rgba(*[float(x) for x in c])


def camera_frame(
    position: npt.ArrayLike, target: npt.ArrayLike
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(right, forward, up) unit vectors of a camera at ``position`` looking at ``target`` with
    its up as close to +z as possible (as ``Meshcat.SetCameraPose`` orients it)."""
    forward = np.asarray(target, float) - np.asarray(position, float)
    forward /= np.linalg.norm(forward)
    right = np.cross(forward, [0.0, 0.0, 1.0])
    right /= np.linalg.norm(right)
    return right, forward, np.cross(right, forward)


def panel_pose(params: ReviewParams) -> RigidTransform:
    """World pose of the gauge panel: facing the camera, its lower-left corner at
    ``panel_view_position`` in the initial view (x right, z up in the view)."""
    if params.camera_position is None or params.camera_target is None:
        return RigidTransform([0.0, 0.6, 0.6])
    right, forward, up = camera_frame(params.camera_position, params.camera_target)
    target = np.asarray(params.camera_target, float)
    distance = np.linalg.norm(target - np.asarray(params.camera_position, float))
    half = distance * math.tan(math.radians(params.camera_fov) / 2.0)
    a, b = params.panel_view_position
    origin = target + half * (a * right + b * up)
    return RigidTransform(RotationMatrix(np.column_stack([right, forward, up])), origin)


# --------------------------------------------------------------------------------------------
# Live + recorded properties
# --------------------------------------------------------------------------------------------


class _Channel:
    """One drawn quantity: sent live when it changes, and keyed into Meshcat's recording.

    For interpolated quantities (colours, scales, poses), a value held unchanged over several
    publishes is keyed again at the last publish before it changes, so the replay does not blend
    across the pause.
    """

    def __init__(
        self,
        send: Callable[[np.ndarray], object],
        key: Callable[[MeshcatAnimation, int, np.ndarray], object],
        tolerance: float = 1e-4,
    ) -> None:
        self._send = send  # value → None (live)
        self._key = key  # (animation, frame, value) → None (recording)
        self._tol = tolerance
        self.reset()

    def reset(self) -> None:
        self._last = None
        self._held_frame = None

    def update(
        self, animation: MeshcatAnimation, frame: int, value: npt.ArrayLike, force: bool = False
    ) -> None:
        v = np.atleast_1d(np.asarray(value, dtype=float))
        if (
            not force
            and self._last is not None
            and self._last.shape == v.shape
            and np.max(np.abs(v - self._last)) <= self._tol
        ):
            self._held_frame = frame
            return
        if self._held_frame is not None and self._last is not None:
            self._key(animation, self._held_frame, self._last)
        self._send(v)
        self._key(animation, frame, v)
        self._last = v
        self._held_frame = None


def _pose_vector(X: RigidTransform) -> np.ndarray:
    return np.concatenate([X.translation(), X.rotation().ToQuaternion().wxyz()])


def _pose_from_vector(v) -> RigidTransform:
    q = Quaternion(wxyz=np.asarray(v[3:7]) / np.linalg.norm(v[3:7]))
    return RigidTransform(q, np.asarray(v[:3]))


class _Trail:
    """A recent-path tube cut into pieces; each piece is visible for ``duration`` once complete."""

    def __init__(
        self,
        meshcat: Meshcat,
        path: str,
        rgba: tuple[float, ...],
        radius: float,
        piece: int,
        duration: float,
    ) -> None:
        self._meshcat = meshcat
        self._path = path
        self._rgba = _rgba(rgba)
        self._radius = radius
        self._piece = piece
        self._duration = duration
        self.reset()

    def reset(self) -> None:
        self._points = []
        self._pieces = []  # (path, time it expires), in order
        self.num_pieces = 0

    def add(self, animation: MeshcatAnimation, frame: int, t: float, point: npt.ArrayLike) -> None:
        mc = self._meshcat
        self._points.append(np.asarray(point, dtype=float).copy())
        if len(self._points) > self._piece:
            path = f"{self._path}/{self.num_pieces:06d}"
            v, f = tube_mesh(self._points, self._radius)
            mc.SetTriangleMesh(path, v, f, self._rgba)
            animation.SetProperty(0, path, "visible", False)
            animation.SetProperty(frame, path, "visible", True)
            self._pieces.append((path, t + self._duration))
            self.num_pieces += 1
            self._points = self._points[-1:]
        while self._pieces and self._pieces[0][1] < t:
            path, _ = self._pieces.pop(0)
            mc.SetProperty(path, "visible", False)
            animation.SetProperty(frame, path, "visible", False)


# --------------------------------------------------------------------------------------------
# The system
# --------------------------------------------------------------------------------------------


class ReviewVisualizer(LeafSystem):
    """Draws the person, the force, the paths, κ on the tool and the κ/Ω/tank gauges in Meshcat.

    A publish-only system (no state in the Context; see the module notes on visual state).

    Input ports (all vectors):
        tool_position (3): the tool tip p, world [m].
        desired_position (3): the DMP's p_d embedded in 3-D (held axes at home), world [m].
        intended_position (3): the tool-tip point the person intends, world [m]; the hand is
            drawn at this point plus ``tip_to_handle`` plus ``hand_offset``.
        hand_force (3): the force the person applies to the handle, world [N].
        grip (1): the person's grip g ∈ [0, 1]; the hand is shown while g > 0.02.
        automation_level (1): κ.
        common_frequency (1): Ω [rad/s].
        tank_energy (1): the tank's energy [J].

    Args:
        meshcat: the ``Meshcat`` to draw in.
        tool_paths: Meshcat paths of the tool visuals to colour by κ.
        tip_to_handle: offset from the tool tip to the handle point, world frame [m].
        hand_offset: where the hand is drawn relative to the handle point, world frame [m]
            (along the grip, so that the hand does not hide inside the tool); the force arrow
            starts there too.
        path_offset: added to the points of both path tubes, world frame [m] (lifts them off
            a table the sponge presses into).
        tank_capacity: the tank's upper limit (a full bar) [J].
        params: :class:`ReviewParams`.
        prefix: root path of the drawing.
    """

    def __init__(
        self,
        meshcat: Meshcat,
        tool_paths: Iterable[str],
        tip_to_handle: npt.ArrayLike,
        tank_capacity: float,
        params: ReviewParams = ReviewParams(),
        prefix: str = REVIEW_PREFIX,
        hand_offset: npt.ArrayLike = (0.0, 0.0, 0.0),
        path_offset: npt.ArrayLike = (0.0, 0.0, 0.0),
    ) -> None:
        super().__init__()
        if not (math.isfinite(tank_capacity) and tank_capacity > 0):
            raise ValueError(f"tank_capacity = {tank_capacity!r} is out of range: must be > 0 J")
        self._meshcat = meshcat
        self._tool_paths = list(tool_paths)
        self._tip_to_handle = np.asarray(tip_to_handle, dtype=float).reshape(3)
        self._hand_offset = np.asarray(hand_offset, dtype=float).reshape(3)
        self._path_offset = np.asarray(path_offset, dtype=float).reshape(3)
        self._capacity = float(tank_capacity)
        self._params = params
        self._prefix = prefix.rstrip("/")

        self._u_p = self.DeclareVectorInputPort("tool_position", 3)
        self._u_pd = self.DeclareVectorInputPort("desired_position", 3)
        self._u_intended = self.DeclareVectorInputPort("intended_position", 3)
        self._u_force = self.DeclareVectorInputPort("hand_force", 3)
        self._u_grip = self.DeclareVectorInputPort("grip", 1)
        self._u_kappa = self.DeclareVectorInputPort("automation_level", 1)
        self._u_omega = self.DeclareVectorInputPort("common_frequency", 1)
        self._u_tank = self.DeclareVectorInputPort("tank_energy", 1)
        self.DeclareInitializationPublishEvent(self._initialize)
        self.DeclarePeriodicPublishEvent(params.publish_period, 0.0, self._publish)

        self._build_channels()

    # -- paths --------------------------------------------------------------------------------
    def _p(self, *parts) -> str:
        return "/".join((self._prefix, *parts))

    # -- channels -----------------------------------------------------------------------------
    def _build_channels(self):
        mc = self._meshcat
        p = self._p

        def prop(path, name, live_name=None, key_path=None, key_name=None, boolean=False, tol=1e-4):
            live_name = live_name or name
            key_path = key_path or path
            key_name = key_name or name

            def convert(v):
                if boolean:
                    return bool(v[0] > 0.5)
                return [float(x) for x in v]

            return _Channel(
                lambda v: mc.SetProperty(path, live_name, convert(v)),
                lambda a, f, v: a.SetProperty(f, key_path, key_name, convert(v)),
                tolerance=tol,
            )

        def pose(path, tol=1e-5):
            return _Channel(
                lambda v: mc.SetTransform(path, _pose_from_vector(v)),
                lambda a, f, v: a.SetTransform(f, path, _pose_from_vector(v)),
                tolerance=tol,
            )

        self._hand_pose = pose(p("hand"))
        self._hand_visible = prop(p("hand"), "visible", boolean=True)
        self._arrow_pose = pose(p("force"))
        self._arrow_visible = prop(p("force"), "visible", boolean=True)
        self._shaft_scale = prop(p("force", "shaft"), "scale", tol=1e-4)
        self._head_position = prop(p("force", "head"), "position", tol=1e-5)
        self._head_scale = prop(p("force", "head"), "scale", tol=1e-3)
        # κ colour: the live viewer takes "color" on a node (all materials below it); the
        # recording animates the mesh's material directly.
        self._colors = [
            prop(path, "color", key_path=path + "/<object>", key_name="material.color", tol=2e-3)
            for path in [*self._tool_paths, p("panel", "kappa", "fill", "bar")]
        ]
        self._bars = {
            name: prop(p("panel", name, "fill"), "scale", tol=1e-3)
            for name in ("kappa", "omega", "tank")
        }
        self._segments = {}
        for name in ("kappa", "omega", "tank"):
            for i in range(3):
                for s in "abcdefg" + ".":
                    seg = "dp" if s == "." else s
                    path = p("panel", name, "readout", f"digit{i}", seg)
                    self._segments[(name, i, s)] = prop(path, "visible", boolean=True)
        r, piece, dur = (
            self._params.trail_radius,
            self._params.trail_piece,
            self._params.trail_duration,
        )
        self._trails = [
            _Trail(mc, p("path", "tool"), TOOL_PATH_COLOR, r, piece, dur),
            _Trail(mc, p("path", "desired"), DESIRED_PATH_COLOR, r, piece, dur),
        ]
        self._sliders = {
            "kappa": "κ automation level",
            "omega": "Ω common frequency [rad/s]",
            "tank": "tank energy [J]",
        }
        self._slider_values = {}
        self._readouts = {}
        self._publishes = 0
        self._connections = 0

    def _all_channels(self):
        return [
            self._hand_pose,
            self._hand_visible,
            self._arrow_pose,
            self._arrow_visible,
            self._shaft_scale,
            self._head_position,
            self._head_scale,
            *self._colors,
            *list(self._bars.values()),
            *list(self._segments.values()),
        ]

    # -- events -------------------------------------------------------------------------------
    def _initialize(self, context):
        mc = self._meshcat
        prm = self._params
        mc.Delete(self._prefix)
        for ch in self._all_channels():
            ch.reset()
        for trail in self._trails:
            trail.reset()
        self._slider_values = {}
        self._readouts = {}
        self._publishes = 0
        self._connections = mc.GetNumActiveConnections()
        self._set_camera()

        # The hand and the force arrow (shaft: a unit cylinder scaled along z; head: a cone).
        mc.SetObject(self._p("hand"), Sphere(0.03), _rgba(HAND_COLOR))
        mc.SetProperty(self._p("hand"), "visible", False)
        shaft = self._p("force", "shaft", "cylinder")
        mc.SetObject(shaft, Cylinder(0.005, 1.0), _rgba(FORCE_COLOR))
        mc.SetTransform(shaft, RigidTransform([0.0, 0.0, 0.5]))
        cone = self._p("force", "head", "cone")
        mc.SetObject(cone, MeshcatCone(_HEAD_LENGTH, 0.013, 0.013), _rgba(FORCE_COLOR))
        mc.SetTransform(
            cone, RigidTransform(RotationMatrix.MakeXRotation(math.pi), [0.0, 0.0, _HEAD_LENGTH])
        )
        mc.SetProperty(self._p("force"), "visible", False)

        self._draw_panel()
        for key, label in self._sliders.items():
            if label not in mc.GetSliderNames():
                top = {
                    "kappa": 1.0,
                    "omega": 2.0 * prm.frequency_full_scale,
                    "tank": self._capacity,
                }[key]
                mc.AddSlider(label, 0.0, top, 1e-3, 0.0)

    def _set_camera(self):
        prm = self._params
        if prm.camera_position is not None and prm.camera_target is not None:
            self._meshcat.SetCamera(Meshcat.PerspectiveCamera(fov=prm.camera_fov))
            self._meshcat.SetCameraPose(
                np.asarray(prm.camera_position, float), np.asarray(prm.camera_target, float)
            )

    def _draw_panel(self):
        """The gauge panel: rows (κ, Ω, tank) of glyph, frame + bar, read-out, facing the camera
        (x to the right of the view, z up in the view)."""
        mc = self._meshcat
        prm = self._params
        mc.SetTransform(self._p("panel"), panel_pose(prm))
        rows = (("kappa", KAPPA_ROW_COLOR), ("omega", FREQUENCY_COLOR), ("tank", TANK_COLOR))
        for row, (name, color) in enumerate(rows):
            z0 = (2 - row) * _ROW_PITCH
            base = self._p("panel", name)
            mc.SetTransform(base, RigidTransform([0.0, 0.0, z0]))
            for j, (a, b) in enumerate(GLYPHS[name]):
                a = (a[0] * _GLYPH_SIZE, a[1] * _GLYPH_SIZE)
                b = (b[0] * _GLYPH_SIZE, b[1] * _GLYPH_SIZE)
                _stroke_box(mc, f"{base}/glyph/{j}", a, b, _STROKE, _rgba(INK_COLOR))
            x0 = _GLYPH_SIZE + 0.03
            frame = f"{base}/frame"
            mc.SetObject(
                frame, Box(_BAR_LENGTH + 0.01, 0.012, _BAR_HEIGHT + 0.01), _rgba(FRAME_COLOR)
            )
            mc.SetTransform(frame, RigidTransform([x0 + _BAR_LENGTH / 2, 0.0, _BAR_HEIGHT / 2]))
            fill = f"{base}/fill"
            mc.SetTransform(fill, RigidTransform([x0, 0.0, 0.0]))
            mc.SetObject(f"{fill}/bar", Box(_BAR_LENGTH, 0.016, _BAR_HEIGHT), _rgba(color))
            mc.SetTransform(f"{fill}/bar", RigidTransform([_BAR_LENGTH / 2, 0.0, _BAR_HEIGHT / 2]))
            mc.SetProperty(fill, "scale", [1e-3, 1.0, 1.0])
            x_digits = x0 + _BAR_LENGTH + 0.035
            for i in range(3):
                digit = f"{base}/readout/digit{i}"
                mc.SetTransform(digit, RigidTransform([x_digits + i * _DIGIT_PITCH, 0.0, 0.0]))
                for s, (a, b) in _SEGMENTS.items():
                    a = (a[0] * _DIGIT_SIZE, a[1] * _DIGIT_SIZE)
                    b = (b[0] * _DIGIT_SIZE, b[1] * _DIGIT_SIZE)
                    _stroke_box(mc, f"{digit}/{s}", a, b, _STROKE, _rgba(INK_COLOR))
                    mc.SetProperty(f"{digit}/{s}", "visible", False)
                dp = f"{digit}/dp"
                mc.SetObject(dp, Box(_STROKE * 1.8, _STROKE * 0.6, _STROKE * 1.8), _rgba(INK_COLOR))
                gap = _DIGIT_PITCH - 0.6 * _DIGIT_SIZE
                mc.SetTransform(dp, RigidTransform([0.6 * _DIGIT_SIZE + 0.5 * gap, 0.0, 0.0]))
                mc.SetProperty(dp, "visible", False)

    def _publish(self, context):
        mc = self._meshcat
        prm = self._params
        t = context.get_time()
        animation = mc.get_mutable_recording()
        frame = animation.frame(max(t, animation.start_time()))
        force = self._publishes < 2  # the first publishes of a run always go out
        self._publishes += 1

        p = self._u_p.Eval(context)
        pd = self._u_pd.Eval(context)
        hand = self._u_intended.Eval(context) + self._tip_to_handle + self._hand_offset
        f = self._u_force.Eval(context)
        grip = float(self._u_grip.Eval(context)[0])
        kappa = float(self._u_kappa.Eval(context)[0])
        omega = float(self._u_omega.Eval(context)[0])
        energy = float(self._u_tank.Eval(context)[0])

        if (self._publishes - 1) % prm.trail_every == 0:
            for trail, point in zip(self._trails, (p, pd), strict=False):
                if np.all(np.isfinite(point)):
                    trail.add(animation, frame, t, point + self._path_offset)

        self._hand_visible.update(animation, frame, [float(grip > 0.02)], force)
        if grip > 0.02:
            self._hand_pose.update(animation, frame, _pose_vector(RigidTransform(hand)), force)

        f_norm = float(np.linalg.norm(f)) if np.all(np.isfinite(f)) else 0.0
        shown = f_norm > max(prm.min_force, 1e-9)
        self._arrow_visible.update(animation, frame, [float(shown)], force)
        if shown:
            length = f_norm * prm.force_scale
            head = min(1.0, length / (2.0 * _HEAD_LENGTH))
            shaft = max(length - head * _HEAD_LENGTH, 1e-4)
            R = RotationMatrix.MakeFromOneVector(f / f_norm, 2)
            self._arrow_pose.update(
                animation,
                frame,
                _pose_vector(RigidTransform(R, p + self._tip_to_handle + self._hand_offset)),
                force,
            )
            self._shaft_scale.update(animation, frame, [1.0, 1.0, shaft], force)
            self._head_position.update(animation, frame, [0.0, 0.0, shaft], force)
            self._head_scale.update(animation, frame, [head, head, head], force)

        rgba = kappa_color(kappa)
        for ch in self._colors:
            ch.update(animation, frame, rgba, force)

        values = {"kappa": kappa, "omega": omega, "tank": energy}
        full = {"kappa": 1.0, "omega": prm.frequency_full_scale, "tank": self._capacity}
        for name, v in values.items():
            fraction = min(1.0, max(1e-3, v / full[name])) if math.isfinite(v) else 1e-3
            self._bars[name].update(animation, frame, [fraction, 1.0, 1.0], force)
            readout = readout_segments(v)
            if force or readout != self._readouts.get(name):
                self._readouts[name] = readout
                for i, (lit, dp) in enumerate(readout):
                    for s in "abcdefg":
                        self._segments[(name, i, s)].update(
                            animation, frame, [float(s in lit)], force
                        )
                    self._segments[(name, i, ".")].update(animation, frame, [float(dp)], force)
        if (self._publishes - 1) % _LIVE_ONLY_EVERY == 0:
            self._update_live_page(values)

    def _update_live_page(self, values):
        """The sliders, and the view for a browser that connected since (Meshcat does not
        send a new browser the camera's target)."""
        mc = self._meshcat
        connections = mc.GetNumActiveConnections()
        if connections > self._connections:
            self._set_camera()
        self._connections = connections
        for name, v in values.items():
            shown_value = round(v, 3) if math.isfinite(v) else 0.0
            if self._slider_values.get(name) != shown_value:
                mc.SetSliderValue(self._sliders[name], shown_value)
                self._slider_values[name] = shown_value

    # -- inspection ---------------------------------------------------------------------------
    def num_path_pieces(self) -> tuple[int, int]:
        """Pieces drawn so far of the tool's and the DMP's path tubes."""
        return self._trails[0].num_pieces, self._trails[1].num_pieces


# --------------------------------------------------------------------------------------------
# Diagram and files
# --------------------------------------------------------------------------------------------


def tool_visual_paths(
    world: ArmWorld,
    visualizer_prefix: str = "visualizer",
    exclude: Collection[str] = UNCOLORED_TOOL_VISUALS,
) -> list[str]:
    """Meshcat paths under which ``MeshcatVisualizer`` draws the tool's illustration geometry
    (``/drake/<prefix>/<frame name>/<geometry name>``, with ``::`` read as ``/``)."""
    inspector = world.scene_graph.model_inspector()
    frame_id = world.plant.GetBodyFrameIdOrThrow(world.handle_body.index())
    frame = inspector.GetName(frame_id).replace("::", "/")
    paths = []
    for gid in inspector.GetGeometries(frame_id, Role.kIllustration):
        name = inspector.GetName(gid)
        if name.split("::")[-1] in exclude:
            continue
        paths.append(f"/drake/{visualizer_prefix}/{frame}/{name.replace('::', '/')}")
    return paths


def add_review_visualization(
    builder: DiagramBuilder,
    meshcat: Meshcat,
    world: ArmWorld,
    *,
    tool_position: OutputPort,
    desired_position: OutputPort,
    intended_position: OutputPort,
    hand_force: OutputPort,
    grip: OutputPort,
    automation_level: OutputPort,
    common_frequency: OutputPort,
    tank_energy: OutputPort,
    tip_to_handle: npt.ArrayLike,
    tank_capacity: float,
    handle_axis: npt.ArrayLike | None = None,
    params: ReviewParams = ReviewParams(),
) -> ReviewVisualizer:
    """Add the arm's ``MeshcatVisualizer`` and a connected :class:`ReviewVisualizer`.

    The keyword arguments other than ``tip_to_handle``, ``tank_capacity``, ``handle_axis`` and
    ``params`` are the output ports feeding the review's input ports of the same names.
    ``handle_axis`` is the grip's direction in world at the home pose: the hand is drawn
    :data:`GRIP_REACH` along it from the handle point, on the camera's side. With a table, the
    path tubes are drawn :data:`TABLE_PATH_LIFT` above the points along the table's normal.
    Returns the ReviewVisualizer (named ``review_visualizer``).
    """
    hand_offset = np.zeros(3)
    if handle_axis is not None:
        axis = np.asarray(handle_axis, dtype=float).reshape(3)
        axis /= np.linalg.norm(axis)
        if params.camera_position is not None and params.camera_target is not None:
            toward_camera = np.asarray(params.camera_position, float) - np.asarray(
                params.camera_target, float
            )
            if np.dot(axis, toward_camera) < 0:
                axis = -axis
        hand_offset = GRIP_REACH * axis
    path_offset = np.zeros(3)
    if getattr(world, "table_height", None) is not None:
        normal = getattr(world, "table_normal", None)
        normal = np.array([0.0, 0.0, 1.0]) if normal is None else np.asarray(normal, float)
        path_offset = TABLE_PATH_LIFT * normal / np.linalg.norm(normal)
    vis_params = MeshcatVisualizerParams(publish_period=params.publish_period)
    MeshcatVisualizer.AddToBuilder(builder, world.scene_graph, meshcat, vis_params)
    review = builder.AddNamedSystem(
        "review_visualizer",
        ReviewVisualizer(
            meshcat,
            tool_visual_paths(world, vis_params.prefix),
            tip_to_handle,
            tank_capacity,
            params,
            hand_offset=hand_offset,
            path_offset=path_offset,
        ),
    )
    for name, port in (
        ("tool_position", tool_position),
        ("desired_position", desired_position),
        ("intended_position", intended_position),
        ("hand_force", hand_force),
        ("grip", grip),
        ("automation_level", automation_level),
        ("common_frequency", common_frequency),
        ("tank_energy", tank_energy),
    ):
        builder.Connect(port, review.GetInputPort(name))
    return review


#: Longest wait for the host name to resolve [s].
HOST_RESOLVE_TIMEOUT = 5.0


class MeshcatHostError(ValueError):
    """The Meshcat host is empty, does not resolve, or does not resolve in time."""


def resolve_host(host: str, timeout: float = HOST_RESOLVE_TIMEOUT) -> list[str]:
    """The addresses ``host`` resolves to, within ``timeout`` s (the lookup runs in a daemon
    thread, so Ctrl-C interrupts the wait); raise :class:`MeshcatHostError`."""
    import socket
    import threading

    if not isinstance(host, str) or not host.strip():
        raise MeshcatHostError(
            "the host is empty (it would serve on every interface): name "
            "one, e.g. localhost, or 0.0.0.0 for every interface"
        )
    result: dict = {}

    def lookup():
        try:
            result["infos"] = socket.getaddrinfo(host, None, type=socket.SOCK_STREAM)
        except OSError as e:
            result["error"] = e

    worker = threading.Thread(target=lookup, daemon=True)
    worker.start()
    worker.join(timeout)
    if worker.is_alive():
        raise MeshcatHostError(f"the host {host!r} did not resolve within {timeout:g} s")
    if "error" in result:
        raise MeshcatHostError(f"the host {host!r} does not resolve: {result['error']}")
    return sorted({info[4][0] for info in result["infos"]})


def is_local(addresses: Iterable[str]) -> bool:
    """Whether every address is a loopback one (only this machine can connect)."""
    import ipaddress

    return all(ipaddress.ip_address(a.split("%")[0]).is_loopback for a in addresses)


def start_meshcat(
    host: str = "localhost", port: int | None = None, warn: Callable[[str], None] | None = None
) -> Meshcat:
    """A Meshcat server on ``host`` (localhost by default, not every network interface) and
    ``port`` (None: the first free port from 7000).

    An empty host is refused; the host must resolve within ``HOST_RESOLVE_TIMEOUT`` s
    (:class:`MeshcatHostError`); a host that is not loopback (e.g. 0.0.0.0, every interface) is
    served as named, with a warning through ``warn`` (default: a line on stderr).
    """
    addresses = resolve_host(host)
    if not is_local(addresses):
        message = (
            f"warning: Meshcat serves on {host} ({', '.join(addresses)}), which is not "
            "this machine only: anyone who can reach it on the network can open the page"
        )
        if warn is None:
            import sys

            print(message, file=sys.stderr, flush=True)
        else:
            warn(message)
    params = MeshcatParams()
    # A name other than localhost is served at the address just resolved (Meshcat would look it
    # up again, without a timeout).
    params.host = host if host == "localhost" or host in addresses else addresses[0]
    if port is not None:
        params.port = int(port)
    return Meshcat(params)


#: Appended to the replay page: ``#t=SECONDS`` opens the replay paused at that simulated time.
_SEEK_SCRIPT = """
<script>
// pa-drake: open the replay paused at a simulated time, e.g. replay.html#t=60
(function () {
  var match = /(?:^|[#&?])t=([0-9.eE+-]+)/.exec(location.hash.slice(1) + "&" +
                                                 location.search.slice(1));
  if (!match) { return; }
  var t = parseFloat(match[1]);
  var tries = 0;
  function seek() {
    var animator = viewer.animator;
    if (animator.actions.length === 0 && tries++ < 500) { setTimeout(seek, 20); return; }
    animator.pause();
    animator.seek(t);
    animator.display_progress(t);
    if (tries < 1000) { tries = 1000; setTimeout(seek, 200); }  // once more, late commands
  }
  seek();
})();
</script>
"""


def write_replay(meshcat: Meshcat, path: str | Path) -> Path:
    """Write Meshcat's current scene and recording as one self-contained HTML page.

    Call after ``StopRecording()``/``PublishRecording()``. The page needs no server and no
    network; it plays the run from the start, or opens paused at ``#t=SECONDS``.
    """
    html = meshcat.StaticHtml()
    end = html.rfind("</body>")
    html = html[:end] + _SEEK_SCRIPT + html[end:] if end >= 0 else html + _SEEK_SCRIPT
    path = Path(path)
    path.write_text(html, encoding="utf-8")
    return path
