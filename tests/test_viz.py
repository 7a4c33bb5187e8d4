"""The Meshcat review: drawing helpers, the CLI flags, the recording and the replay page.

The last test opens the replay page in headless Chromium (Debian's ``chromium``; ``.ci/run``
installs it) and reads the screenshots; it is skipped when no Chromium is installed.
"""

import base64
import re
import shutil
import socket
import subprocess
from pathlib import Path

import numpy as np
import pytest
from matplotlib.colors import rgb_to_hsv
from matplotlib.image import imread
from pydrake.systems.framework import DiagramBuilder

from pa_drake import viz
from pa_drake.cli import build_parser
from pa_drake.robot.plant import LINK_NAMES, add_arm_world
from pa_drake.run import run_scenario, simulate
from pa_drake.scenario import load_scenario

#: κ rises from 0 to 1 within ~2 s: one circle, role allocation made quick (f_r, f_min) and
#: tolerant (λ₁, λ₂), so that one short run has the person leading early and the robot late.
QUICK_HANDOVER = """
duration: {duration}
task:
  learned_axes: [x, y]
  role_allocation: {{f_r: 0.5, f_min: 0.05, lambda_1: 0.5, lambda_2: 100.0}}
segments:
  - start: 0.0
    pattern: {{shape: circle, center: [0.50, 0.0, 0.202], size: [0.05, 0.05], frequency: 2.4}}
    release: {{rule: automation, level: 0.99, hold: 2.0}}
"""


def _scenario(tmp_path, duration):
    path = tmp_path / "quick_handover.yaml"
    path.write_text(QUICK_HANDOVER.format(duration=duration))
    return load_scenario(path)


def _commands(html: str) -> list[bytes]:
    """The Meshcat commands embedded in a replay page (msgpack, undecoded)."""
    blobs = re.findall(r'fetch\("data:application/octet-binary;base64,([^"]*)"', html)
    return [base64.b64decode(b) for b in blobs]


# --------------------------------------------------------------------------------------------
# Helpers
# --------------------------------------------------------------------------------------------


def test_kappa_colour_goes_from_the_person_to_the_robot():
    np.testing.assert_allclose(viz.kappa_color(0.0), [*viz.PERSON_COLOR, 1.0])
    np.testing.assert_allclose(viz.kappa_color(1.0), [*viz.ROBOT_COLOR, 1.0])
    mid = 0.5 * (np.asarray(viz.PERSON_COLOR) + np.asarray(viz.ROBOT_COLOR))
    np.testing.assert_allclose(viz.kappa_color(0.5)[:3], mid)
    np.testing.assert_allclose(viz.kappa_color(-3.0), viz.kappa_color(0.0))
    np.testing.assert_allclose(viz.kappa_color(7.0), viz.kappa_color(1.0))
    np.testing.assert_allclose(viz.kappa_color(float("nan")), viz.kappa_color(0.0))


def test_tube_mesh_wraps_the_path_at_its_radius():
    theta = np.linspace(0.0, np.pi, 9)
    points = np.c_[0.5 + 0.05 * np.cos(theta), 0.05 * np.sin(theta), np.full(9, 0.2)]
    points = np.vstack([points, points[-1]])  # a repeated point (the tool at rest)
    vertices, faces = viz.tube_mesh(points, radius=0.003, sides=6)
    assert vertices.shape == (3, len(points) * 6)
    assert faces.shape == (3, 2 * (len(points) - 1) * 6)
    assert faces.min() == 0 and faces.max() == vertices.shape[1] - 1
    rings = vertices.T.reshape(len(points), 6, 3)
    np.testing.assert_allclose(np.linalg.norm(rings - points[:, None, :], axis=2), 0.003)
    assert np.all(np.isfinite(vertices))
    with pytest.raises(ValueError, match="at least 2 points"):
        viz.tube_mesh(points[:1], 0.003)


@pytest.mark.parametrize(
    "value, text",
    [
        (0.874, "0.87"),
        (1.0, "1.00"),
        (2.416, "2.42"),
        (9.996, "10.0"),
        (10.0, "10.0"),
        (123.4, "123"),
        (0.0, "0.00"),
        (-0.2, "0.00"),
        (float("nan"), "0.00"),
        (5000.0, "999"),
    ],
)
def test_readout_shows_three_significant_digits(value, text):
    lit = {segments: ch for ch, segments in viz._DIGITS.items()}
    shown = ""
    for segments, point in viz.readout_segments(value):
        shown += lit[segments] + ("." if point else "")
    assert shown.strip() == text


def test_review_params_are_checked():
    with pytest.raises(ValueError, match="publish_period"):
        viz.ReviewParams(publish_period=0.0)
    with pytest.raises(ValueError, match="trail_piece"):
        viz.ReviewParams(trail_piece=0)


def test_tool_visual_paths_name_the_visualizer_paths():
    world = add_arm_world(DiagramBuilder())
    paths = viz.tool_visual_paths(world)
    assert sorted(p.rsplit("/", 1)[1] for p in paths) == [
        "adapter_visual",
        "plate_visual",
        "sponge_visual",
    ]
    assert all(p.startswith("/drake/visualizer/sponge_tool/tool_body/sponge_tool/") for p in paths)


# --------------------------------------------------------------------------------------------
# Command line and server
# --------------------------------------------------------------------------------------------


def test_run_flags_default_to_no_viewer_and_localhost():
    parser = build_parser()
    args = parser.parse_args(["run", "sims/free_space.yaml"])
    assert (args.meshcat, args.replay, args.host, args.port) == (False, False, "localhost", None)
    args = parser.parse_args(["run", "x.yaml", "--meshcat", "--host", "0.0.0.0", "--port", "7123"])
    assert (args.meshcat, args.host, args.port) == (True, "0.0.0.0", 7123)
    with pytest.raises(SystemExit):
        parser.parse_args(["run", "x.yaml", "--port", "70000"])


def test_meshcat_listens_on_localhost_only():
    meshcat = viz.start_meshcat()
    assert meshcat.web_url().startswith("http://localhost:")
    port = meshcat.port()
    with socket.create_connection(("127.0.0.1", port), timeout=2):
        pass
    try:
        external = socket.gethostbyname(socket.gethostname())
    except OSError:
        external = "127.0.0.1"
    if not external.startswith("127."):
        with pytest.raises(OSError):
            socket.create_connection((external, port), timeout=2).close()


# --------------------------------------------------------------------------------------------
# Recording and replay
# --------------------------------------------------------------------------------------------


def test_run_records_the_review_and_writes_a_self_contained_replay(tmp_path):
    scenario = _scenario(tmp_path, duration=1.5)
    meshcat = viz.start_meshcat()
    result = run_scenario(scenario, tmp_path / "out", progress=False, meshcat=meshcat, plots=False)
    replay = tmp_path / "out" / "replay.html"
    assert replay in result.files
    html = replay.read_text(encoding="utf-8")
    # Self-contained: no element loads anything from elsewhere (the browser test below also
    # renders it with the network cut off).
    assert not re.search(r"<(script|link|img|iframe)\b[^>]*\b(src|href)\s*=", html)
    assert "viewer.animator" in html  # the #t= seek script
    commands = _commands(html)
    animation = [c for c in commands if b"set_animation" in c]
    assert len(animation) == 1
    for path in (
        b"/review/hand",
        b"/review/force",
        b"/review/path/tool/000000",
        b"/review/path/desired/000000",
        b"/review/panel/kappa/fill",
        b"/drake/visualizer/sponge_tool/tool_body/sponge_tool/sponge_visual/<object>",
        b"/drake/visualizer/lwr4plus/link_3",
    ):
        assert path in animation[0], path
    assert b"material.color" in animation[0]

    # The tool's visuals, which the review colours, are where MeshcatVisualizer drew them.
    world = add_arm_world(DiagramBuilder())
    for path in viz.tool_visual_paths(world):
        assert meshcat.HasPath(path), path

    # A second run on the same Meshcat starts clean: the path pieces are numbered from 0 again.
    sim, _, _ = simulate(scenario, progress=False, meshcat=meshcat)
    review = sim.diagram.GetSubsystemByName("review_visualizer")
    tool_pieces, desired_pieces = review.num_path_pieces()
    assert tool_pieces == desired_pieces > 0
    assert meshcat.HasPath(f"/review/path/tool/{tool_pieces - 1:06d}")
    assert not meshcat.HasPath(f"/review/path/tool/{tool_pieces:06d}")


# --------------------------------------------------------------------------------------------
# In a real browser
# --------------------------------------------------------------------------------------------

WIDTH, HEIGHT = 960, 540
#: The arm's links 1-6 (models/lwr4plus.urdf, material lwr_orange).
ARM_ORANGE = (0.95, 0.45, 0.10)


def _chromium() -> str | None:
    for name in ("chromium", "chromium-browser"):
        path = shutil.which(name)
        if path:
            return path
    return None


def _screenshot(browser, page: Path, t: float, png: Path, profile: Path) -> np.ndarray:
    """Render ``page`` paused at simulated time t; return the RGB image (H, W, 3) in [0, 1]."""
    cmd = [
        browser,
        "--headless",
        "--no-sandbox",
        "--disable-gpu",
        "--disable-background-networking",
        "--disable-component-update",
        "--disable-sync",
        "--no-first-run",
        "--disable-quic",
        # No network at all: any http(s) request goes to a closed local port.
        "--proxy-server=http://127.0.0.1:9",
        "--proxy-bypass-list=<-loopback>",
        f"--user-data-dir={profile}",
        "--virtual-time-budget=15000",
        f"--window-size={WIDTH},{HEIGHT}",
        f"--screenshot={png}",
        f"{page.resolve().as_uri()}#t={t:.3f}",
    ]
    subprocess.run(cmd, check=True, capture_output=True, timeout=120)
    return imread(png)[..., :3]


def _project(points, params: viz.ReviewParams) -> np.ndarray:
    """Pixel (column, row) of world points in the replay's initial view."""
    right, forward, up = viz.camera_frame(params.camera_position, params.camera_target)
    d = np.atleast_2d(points) - np.asarray(params.camera_position, float)
    scale = (HEIGHT / 2) / np.tan(np.radians(params.camera_fov) / 2)
    depth = d @ forward
    return np.c_[WIDTH / 2 + scale * (d @ right) / depth, HEIGHT / 2 - scale * (d @ up) / depth]


def _hue_mask(image, hue_deg, tolerance_deg=22.0, min_saturation=0.45, min_value=0.25):
    hsv = rgb_to_hsv(np.clip(image, 0, 1))
    dh = np.abs((hsv[..., 0] * 360.0 - hue_deg + 180.0) % 360.0 - 180.0)
    return (dh < tolerance_deg) & (hsv[..., 1] > min_saturation) & (hsv[..., 2] > min_value)


def _hue(rgb) -> float:
    return float(rgb_to_hsv(np.asarray(rgb, float))[0] * 360.0)


def _window(mask, pixel, radius):
    c, r = round(pixel[0]), round(pixel[1])
    return mask[max(r - radius, 0) : r + radius + 1, max(c - radius, 0) : c + radius + 1]


def test_replay_renders_the_robot_and_the_handover_in_chromium(tmp_path):
    browser = _chromium()
    if browser is None:
        pytest.skip("chromium is not installed (Debian: apt-get install -y chromium)")
    scenario = _scenario(tmp_path, duration=3.5)
    result = run_scenario(
        scenario, tmp_path / "out", progress=False, meshcat=viz.start_meshcat(), plots=False
    )
    page = tmp_path / "out" / "replay.html"
    signals = result.signals
    time, kappa = signals["time"], signals["automation_level"][:, 0]
    early, late = 0.6, 3.2
    assert kappa[np.searchsorted(time, early)] < 0.1  # the person leads
    assert kappa[np.searchsorted(time, late)] > 0.9  # the robot leads

    world = add_arm_world(DiagramBuilder())
    plant = world.plant
    context = plant.CreateDefaultContext()
    params = viz.ReviewParams()
    orange = _hue(ARM_ORANGE)
    person, robot = _hue(viz.PERSON_COLOR), _hue(viz.ROBOT_COLOR)
    tool_counts = {}
    for label, t in (("early", early), ("late", late)):
        image = _screenshot(browser, page, t, tmp_path / f"{label}.png", tmp_path / "profile")
        assert image.shape == (HEIGHT, WIDTH, 3)
        # Not blank: varied content, not one flat colour.
        assert image.std() > 0.05
        assert len(np.unique((image * 255).astype(np.uint8).reshape(-1, 3), axis=0)) > 500

        # The arm's orange is where the arm is: around each orange link (links 1-6) ...
        q = signals["robot_state"][np.searchsorted(time, t), :7]
        plant.SetPositions(context, world.arm, q)
        origins = np.array(
            [
                plant.GetBodyByName(name, world.arm).EvalPoseInWorld(context).translation()
                for name in LINK_NAMES
            ]
        )
        along_arm = 0.5 * (origins[1:7] + origins[2:8])
        is_orange = _hue_mask(image, orange)
        for k, pixel in enumerate(_project(along_arm, params), start=1):
            assert _window(is_orange, pixel, 8).any(), f"no arm colour at link_{k} ({label})"
        # ... and nowhere else: the orange pixels lie within the arm's projected extent.
        corners = _project(origins, params)
        lo, hi = corners.min(axis=0) - 80, corners.max(axis=0) + 80
        rows, cols = np.nonzero(is_orange)
        inside = (cols >= lo[0]) & (cols <= hi[0]) & (rows >= lo[1]) & (rows <= hi[1])
        assert is_orange.sum() > 2000 and inside.mean() > 0.98

        # The tool's κ colour: pixels around the tool (sponge and plate) of either colour.
        X_tool = world.tool_frame.CalcPoseInWorld(context)
        tool_pixel = _project(X_tool.multiply([0.0, 0.0, -0.025]), params)[0]
        tool_counts[label] = {
            name: int(_window(_hue_mask(image, hue), tool_pixel, 22).sum())
            for name, hue in (("person", person), ("robot", robot))
        }
    early_counts, late_counts = tool_counts["early"], tool_counts["late"]
    assert early_counts["person"] > 40 and early_counts["person"] > 5 * early_counts["robot"]
    assert late_counts["robot"] > 40 and late_counts["robot"] > 5 * late_counts["person"]
