"""``pa-drake teach``: the person is a mouse (Meshcat's mouse spring) or a gamepad.

The systems are tested through Meshcat's own websocket messages (what the page sends for a drag,
a gamepad and a button). The last test is a person in a real browser: headless Chromium
(Debian's ``chromium``; ``.ci/run`` installs it), driven over the DevTools protocol, Ctrl-drags
the handle in circles until the robot takes over, lets go, and takes the arm back.
"""

import asyncio
import base64
import json
import math
import os
import shutil
import subprocess
import threading
import time
import urllib.request
from pathlib import Path

import msgpack
import numpy as np
import pytest
from tornado.websocket import websocket_connect

from pa_drake import teach
from pa_drake.cli import build_parser
from pa_drake.viz import start_meshcat, tool_visual_paths

# --------------------------------------------------------------------------------------------
# Pure functions
# --------------------------------------------------------------------------------------------


def test_gamepad_stick_is_the_force_in_the_plane_and_the_trigger_presses():
    right, forward, normal = teach.plane_directions(
        (0.6, -0.5, 1.2), (0.5, 0.0, 0.2), (0.0, 0.0, 1.0)
    )
    for d in (right, forward):
        assert abs(d[2]) < 1e-12 and abs(np.linalg.norm(d) - 1.0) < 1e-12
    assert abs(right @ forward) < 1e-12
    idle = teach.gamepad_force([0.05, -0.05, 0, 0], [0.0] * 17, right, forward, normal)
    np.testing.assert_array_equal(idle, 0.0)  # inside the dead zone
    full_up = teach.gamepad_force([0.0, -1.0, 0, 0], [0.0] * 17, right, forward, normal)
    np.testing.assert_allclose(full_up, teach.GAMEPAD_FORCE * forward, atol=1e-12)
    full_right = teach.gamepad_force([1.0, 0.0], [], right, forward, normal)
    np.testing.assert_allclose(full_right, teach.GAMEPAD_FORCE * right, atol=1e-12)
    buttons = [0.0] * 17
    buttons[teach.GAMEPAD_TRIGGER] = 0.5
    press = teach.gamepad_force([0.0, 0.0], buttons, right, forward, normal)
    np.testing.assert_allclose(press, [0.0, 0.0, -0.5 * teach.GAMEPAD_PRESS], atol=1e-12)


def test_fit_pattern_finds_the_frequency_and_the_curve_of_a_guided_path():
    rng = np.random.default_rng(3)
    t = np.arange(0.0, 9.0, 0.005)
    w = 2.13
    p = np.c_[
        0.50 + 0.04 * np.cos(w * t + 0.3), 0.01 + 0.03 * np.sin(w * t + 0.3), np.full_like(t, 0.202)
    ] + rng.normal(0.0, 3e-4, (len(t), 3))
    pattern = teach.fit_pattern(t, p, "xy", frequency_guess=1.9)
    assert abs(pattern.frequency - w) / w < 0.005
    np.testing.assert_allclose(pattern.center, [0.50, 0.01, 0.202], atol=5e-4)
    from pa_drake.metrics import curve_distance
    from pa_drake.operator import IntendedPath

    curve = IntendedPath(pattern).closed_curve(2048)[:, :2]
    assert np.sqrt(np.mean(curve_distance(p[:, :2], curve) ** 2)) < 1e-3


def test_teach_refuses_a_scenario_the_arm_cannot_run_before_starting(tmp_path, capsys):
    from pa_drake.cli import main

    bad = tmp_path / "bad.yaml"
    bad.write_text("duration: 5\ntask: {impedance: {k_rot: 1.0e+4}}\n")
    assert main(["teach", str(bad), "--out", str(tmp_path / "rec")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "task.impedance.k_rot = 10000.0 is out of range" in err[0]
    assert not (tmp_path / "rec").exists()


def test_teach_command_is_in_the_cli():
    args = build_parser().parse_args(["teach", "sims/wiping.yaml", "--port", "7123"])
    assert args.scenario == "sims/wiping.yaml" and args.port == 7123
    assert args.host == "localhost" and args.realtime_rate == 1.0
    assert build_parser().parse_args(["teach"]).scenario is None


def test_teach_scenarios_validate():
    assert teach.scenario_mode(teach.teach_scenario("free space")) == "free space"
    wiping = teach.teach_scenario("wiping")
    assert teach.scenario_mode(wiping) == "wiping" and wiping.table.height == 0.19
    with pytest.raises(ValueError, match="mode"):
        teach.teach_scenario("juggling")


# --------------------------------------------------------------------------------------------
# The diagram, driven by Meshcat's messages
# --------------------------------------------------------------------------------------------


async def _connect(url, **kwargs):
    return await websocket_connect(url, **kwargs)


class _Page:
    """Meshcat's page as its server sees it: one websocket that sends the page's messages."""

    def __init__(self, meshcat):
        self._loop = asyncio.new_event_loop()
        threading.Thread(target=self._loop.run_forever, daemon=True).start()
        self._conn = self._run(_connect(meshcat.web_url().replace("http", "ws")))

    def _run(self, coro):
        return asyncio.run_coroutine_threadsafe(coro, self._loop).result(30)

    def send(self, *messages):
        async def write(m):
            await self._conn.write_message(msgpack.packb(m), binary=True)

        for m in messages:
            self._run(write(m))
        time.sleep(0.3)  # Meshcat's server thread handles them

    def close(self):
        self._loop.call_soon_threadsafe(self._conn.close)
        self._loop.call_soon_threadsafe(self._loop.stop)


def test_mouse_spring_gamepad_and_buttons_reach_the_plant_and_the_session():
    meshcat = start_meshcat()
    sim = teach.build_teach_simulation(teach.teach_scenario("free space"), meshcat)
    simulator = sim.make_simulator()
    ctx = simulator.get_context()
    monitor = sim.systems["hand_monitor"]
    controls = sim.systems["teach_controls"]

    def out(system, port):
        return system.GetOutputPort(port).Eval(system.GetMyContextFromRoot(ctx)).copy()

    plant_ctx = sim.world.plant.GetMyContextFromRoot(ctx)
    anchor = sim.world.handle_body.EvalPoseInWorld(plant_ctx).multiply(sim.world.handle_point)
    handle = next(
        p
        for p in tool_visual_paths(sim.world, "visualizer", exclude=())
        if p.endswith("handle_visual")
    )
    simulator.AdvanceTo(0.01)
    page = _Page(meshcat)
    _send = page.send
    assert out(monitor, "grip")[0] == 0.0 and out(monitor, "segment")[0] == -1.0

    # A 5 cm drag of the handle, the arm at rest: 10 N (HAND_SPRING).
    _send(
        dict(
            type="mouse_drag",
            name=handle,
            drag_anchor=list(anchor),
            drag_target=list(anchor + np.array([0.0, 0.05, 0.0])),
        )
    )
    simulator.AdvanceTo(0.013)
    f = out(monitor, "hand_force")
    np.testing.assert_allclose(f, [0.0, 10.0, 0.0], atol=0.3)
    assert out(monitor, "grip")[0] == 1.0 and out(monitor, "segment")[0] == 0.0
    # The drag ends: the grip stays RELEASE_HOLD, then ends.
    _send(dict(type="mouse_drag", name="", drag_anchor=[], drag_target=[]))
    t = ctx.get_time()
    simulator.AdvanceTo(t + 0.5 * teach.RELEASE_HOLD)
    assert out(monitor, "grip")[0] == 1.0
    simulator.AdvanceTo(t + 2 * teach.RELEASE_HOLD)
    np.testing.assert_array_equal(out(monitor, "hand_force"), 0.0)
    assert out(monitor, "grip")[0] == 0.0

    # The gamepad's stick pushed fully up: GAMEPAD_FORCE away from the camera, a new grasp.
    buttons = [0.0] * 17
    _send(
        dict(
            type="gamepad",
            name="",
            gamepad=dict(index=0, button_values=buttons, axes=[0.0, -1.0, 0.0, 0.0]),
        )
    )
    simulator.AdvanceTo(ctx.get_time() + 3 * teach.POLL_PERIOD)
    f = out(monitor, "hand_force")
    assert abs(np.linalg.norm(f) - teach.GAMEPAD_FORCE) < 1e-9 and abs(f[2]) < 1e-12
    _, forward, _ = teach.plane_directions(
        teach.TEACH_CAMERA["camera_position"], teach.TEACH_CAMERA["camera_target"], (0, 0, 1.0)
    )
    np.testing.assert_allclose(f, teach.GAMEPAD_FORCE * forward, atol=1e-9)
    assert out(monitor, "segment")[0] == 1.0
    _send(
        dict(
            type="gamepad",
            name="",
            gamepad=dict(index=0, button_values=buttons, axes=[0.0, 0.0, 0.0, 0.0]),
        )
    )

    # Buttons: recording starts and stops; reset, mode and quit are counted.
    labels = {k: v[0] for k, v in teach.BUTTONS.items()}
    _send(dict(type="button", name=labels["record"]))
    simulator.AdvanceTo(ctx.get_time() + 3 * teach.POLL_PERIOD)
    rec = out(controls, "recording")
    assert rec[0] == 1.0 and rec[1] > 0.0
    _send(
        dict(type="button", name=labels["record"]),
        dict(type="button", name=labels["mode"]),
        dict(type="button", name=labels["quit"]),
    )
    simulator.AdvanceTo(ctx.get_time() + 3 * teach.POLL_PERIOD)
    rec = out(controls, "recording")
    assert rec[0] == 0.0 and rec[2] == 1.0 and rec[3] < rec[4]
    np.testing.assert_array_equal(out(controls, "requests"), [0.0, 1.0, 1.0])
    page.close()


# --------------------------------------------------------------------------------------------
# A person in a real browser
# --------------------------------------------------------------------------------------------

WIDTH, HEIGHT = 800, 600
#: The person's circle: centre offset from the handle's home [m], radius [m], rate [rad/s].
CIRCLE_RADIUS = 0.05
CIRCLE_RATE = 2.0
#: The simulation's target real-time rate in the test: the page (software rendering, a few
#: frames per second on a loaded 2-core machine) sends the cursor once per frame, and the
#: person moves by simulated time, so a slower simulation sees a smoother hand.
REALTIME_RATE = 0.5


def _chromium() -> str | None:
    for name in ("chromium", "chromium-browser"):
        path = shutil.which(name)
        if path:
            return path
    return None


class Cdp:
    """A small Chrome DevTools Protocol client: one page's websocket, on its own event loop."""

    def __init__(self, url: str):
        self._loop = asyncio.new_event_loop()
        self._thread = threading.Thread(target=self._loop.run_forever, daemon=True)
        self._thread.start()
        self._next = 0
        self._pending = {}
        self._conn = self._run(_connect(url, max_message_size=64 << 20))
        asyncio.run_coroutine_threadsafe(self._read(), self._loop)

    def _run(self, coro, timeout=30.0):
        return asyncio.run_coroutine_threadsafe(coro, self._loop).result(timeout)

    async def _read(self):
        while True:
            message = await self._conn.read_message()
            if message is None:
                return
            reply = json.loads(message)
            future = self._pending.pop(reply.get("id"), None)
            if future is not None and not future.done():
                future.set_result(reply)

    async def _call(self, method, params):
        self._next += 1
        future = self._loop.create_future()
        self._pending[self._next] = future
        await self._conn.write_message(
            json.dumps(dict(id=self._next, method=method, params=params))
        )
        return await future

    def __call__(self, method, **params):
        reply = self._run(self._call(method, params))
        if "error" in reply:
            raise RuntimeError(f"{method}: {reply['error']}")
        return reply.get("result", {})

    def evaluate(self, expression):
        return self("Runtime.evaluate", expression=expression, returnByValue=True)["result"].get(
            "value"
        )

    def mouse(self, kind, xy, buttons=0, button="none"):
        """A mouse event with Ctrl held; while a button is down, every event names it (as a
        browser reports a drag)."""
        self(
            "Input.dispatchMouseEvent",
            type=kind,
            x=float(xy[0]),
            y=float(xy[1]),
            modifiers=2,
            buttons=buttons,
            button=button,
            clickCount=1 if kind != "mouseMoved" else 0,
            pointerType="mouse",
        )

    def key(self, code, key, key_code):
        for kind in ("keyDown", "keyUp"):
            self(
                "Input.dispatchKeyEvent",
                type=kind,
                code=code,
                key=key,
                windowsVirtualKeyCode=key_code,
                nativeVirtualKeyCode=key_code,
            )

    def close(self):
        self._loop.call_soon_threadsafe(self._conn.close)
        self._loop.call_soon_threadsafe(self._loop.stop)


def _open_page(browser, url, profile):
    """Start headless Chromium on ``url``; return (process, Cdp of the page)."""
    proc = subprocess.Popen(
        [
            browser,
            "--headless",
            "--no-sandbox",
            "--disable-gpu",
            "--disable-quic",
            "--no-first-run",
            "--disable-background-networking",
            "--disable-component-update",
            "--disable-sync",
            "--disable-renderer-backgrounding",
            "--disable-background-timer-throttling",
            "--disable-backgrounding-occluded-windows",
            # Nothing but this machine: any other request goes to a closed local port.
            "--proxy-server=http://127.0.0.1:9",
            f"--user-data-dir={profile}",
            "--remote-debugging-port=0",
            f"--window-size={WIDTH},{HEIGHT}",
            url,
        ],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.PIPE,
        text=True,
    )
    port = None
    deadline = time.monotonic() + 60
    while port is None and time.monotonic() < deadline:
        line = proc.stderr.readline()
        if "DevTools listening on" in line:
            port = int(line.split("127.0.0.1:")[1].split("/")[0])
    assert port is not None, "chromium did not start its DevTools server"
    threading.Thread(target=proc.stderr.read, daemon=True).start()  # keep the pipe drained
    for _ in range(100):
        pages = [
            t
            for t in json.load(urllib.request.urlopen(f"http://127.0.0.1:{port}/json/list"))
            if t["type"] == "page"
        ]
        if pages:
            break
        time.sleep(0.1)
    return proc, Cdp(pages[0]["webSocketDebuggerUrl"])


class _View:
    """The page's projection of world points to pixels (its camera, read once)."""

    def __init__(self, page):
        m, self.rect = page.evaluate(
            "(() => { const m = new MeshCat.THREE.Matrix4().multiplyMatrices("
            "viewer.camera.projectionMatrix, viewer.camera.matrixWorldInverse)"
            ".multiply(viewer.scene.matrixWorld); const r = viewer.renderer.domElement"
            ".getBoundingClientRect(); return [m.elements, [r.left, r.top, r.width, r.height]];"
            " })()"
        )
        self.matrix = np.array(m, float).reshape(4, 4).T  # three.js: column-major

    def __call__(self, point):
        v = self.matrix @ np.r_[np.asarray(point, float), 1.0]
        x, y = v[0] / v[3], v[1] / v[3]
        left, top, width, height = self.rect
        return left + (x + 1) / 2 * width, top + (1 - y) / 2 * height


#: The tool's visuals (all on the tool body, the one the person grabs).
TOOL_VISUALS = ("handle_visual", "adapter_visual", "plate_visual", "sponge_visual")


def _grab_point(page, view, handle, axis):
    """A point on the handle's axis [m] that the page shows unhidden (its first hit under the
    cursor is one of the tool's visuals)."""
    for d in (0.07, -0.07, 0.05, -0.05, 0.03, -0.03, 0.0):
        point = np.asarray(handle, float) + d * np.asarray(axis, float)
        x, y = view(point)
        hit = page.evaluate(
            "(() => { const T = MeshCat.THREE; const r = viewer.renderer.domElement"
            ".getBoundingClientRect(); const c = new T.Raycaster(); c.setFromCamera(new T.Vector2("
            f"({x} - r.left) / r.width * 2 - 1, -({y} - r.top) / r.height * 2 + 1), "
            "viewer.camera); const h = c.intersectObject(viewer.scene_tree.find(['drake'])"
            ".object, true); return h.length ? "
            "h[0].object.name || h[0].object.parent.name : ''; })()"
        )
        if hit in TOOL_VISUALS:
            return point
    raise AssertionError("the handle is hidden in the view")


@pytest.mark.slow
@pytest.mark.skipif(
    not os.environ.get("PA_DRAKE_TEACH_BROWSER"),
    reason="set PA_DRAKE_TEACH_BROWSER=1: it needs Chromium and an otherwise idle machine "
    "(docs/teach.md)",
)
def test_a_person_in_the_browser_teaches_a_circle_and_takes_the_arm_back(tmp_path):
    browser = _chromium()
    if browser is None:
        pytest.skip("chromium is not installed (Debian: apt-get install -y chromium)")
    meshcat = start_meshcat()
    scenario = teach.teach_scenario("free space")
    from pydrake.systems.framework import DiagramBuilder

    from pa_drake.robot.plant import add_arm_world

    world = add_arm_world(DiagramBuilder())
    q_home = np.radians(scenario.task.home_joint_positions_deg)
    tip_to_handle = teach._tip_to_handle(world, q_home)
    context = world.plant.CreateDefaultContext()
    world.plant.SetPositions(context, world.arm, q_home)
    handle_axis = world.handle_body.EvalPoseInWorld(context).rotation().matrix()[:, 1]

    latest = {}
    marks = {}
    lock = threading.Lock()
    log = []  # (phase, status) every step
    phase = ["waiting"]
    failure = []
    done = threading.Event()

    def on_step(status):
        with lock:
            latest["status"] = status
        log.append((phase[0], status))
        if os.environ.get("PA_DRAKE_TEACH_TRACE"):
            print(
                phase[0],
                f"{status.time:.2f} κ={status.kappa:.3f} Ω={status.omega:.3f} "
                f"F={np.linalg.norm(status.hand_force):.1f} p={np.round(status.tool_position, 3)} "
                f"rate={status.realtime_rate:.2f}",
                flush=True,
            )
        # A test that went wrong must not hang: quit after 240 s simulated.
        return not (failure or done.is_set() or status.time > 240.0)

    def now():
        with lock:
            return latest.get("status")

    def wait_until(predicate, timeout):
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            s = now()
            if s is not None and predicate(s):
                return s
            time.sleep(0.02)
        raise AssertionError(f"timed out in phase {phase[0]}: last status {now()}")

    def person():
        proc, page = None, None
        try:
            proc, page = _open_page(browser, url, tmp_path / "profile")
            wait_until(lambda s: s.time > 0.5, 60)
            # The page has the arm (the tool's meshes are there to be grabbed).
            deadline = time.monotonic() + 60
            while time.monotonic() < deadline and not page.evaluate(
                "(() => { let n = 0; viewer.scene.traverse(o => { if (o.isMesh && "
                "o.parent && o.parent.name === 'handle_visual') n += 1; }); return n; })()"
            ):
                time.sleep(0.2)

            time.sleep(1.0)
            view = _View(page)
            # The browser has no GPU here: it draws at a quarter of the resolution while the
            # person works (full resolution again for the screenshot).
            page.evaluate("viewer.renderer.setPixelRatio(0.25); 1")
            page.key("Space", " ", 32)  # start recording
            wait_until(lambda s: s.recording, 20)

            # Grab the handle and draw circles at CIRCLE_RATE (in simulated time).
            phase[0] = "teaching"
            start = now()
            h0 = _grab_point(page, view, start.tool_position + tip_to_handle, handle_axis)
            h0 - (start.tool_position + tip_to_handle)
            center = h0 - [CIRCLE_RADIUS, 0.0, 0.0]
            page.mouse("mouseMoved", view(h0))
            page.mouse("mousePressed", view(h0), buttons=1, button="left")
            assert page.evaluate("mouseDrag.isActive()"), f"no drag at {view(h0)}"
            assert page.evaluate("mouseDrag.path").split("/")[-1] in TOOL_VISUALS, page.evaluate(
                "mouseDrag.path"
            )
            high_since = None
            while True:
                s = now()
                theta = CIRCLE_RATE * (s.time - start.time)
                target = center + CIRCLE_RADIUS * np.array([math.cos(theta), math.sin(theta), 0.0])
                page.mouse("mouseMoved", view(target), buttons=1, button="left")
                if s.kappa >= 0.99 and s.time - start.time > 8.0:
                    high_since = s.time if high_since is None else high_since
                    if s.time - high_since >= 2.0:
                        break
                else:
                    high_since = None
                if s.time - start.time > 90.0:
                    raise AssertionError(f"κ = {s.kappa:.3f} after 90 s of teaching")
            page.mouse("mouseReleased", view(target), button="left")

            # The robot alone.
            released = now().time
            marks["released"] = released
            wait_until(lambda s: s.time > released + 0.5, 30)
            phase[0] = "alone"
            wait_until(lambda s: s.time > released + 5.0, 60)
            page.evaluate("viewer.renderer.setPixelRatio(1); 1")
            page.evaluate("viewer.gui.open(); 1")
            time.sleep(2.0)
            shot = base64.b64decode(page("Page.captureScreenshot", format="png")["data"])
            page.evaluate("viewer.renderer.setPixelRatio(0.25); 1")
            (tmp_path / "teach.png").write_bytes(shot)
            if os.environ.get("PA_DRAKE_TEACH_SCREENSHOT"):
                Path(os.environ["PA_DRAKE_TEACH_SCREENSHOT"]).write_bytes(shot)
            wait_until(lambda s: s.time > released + 12.0, 60)

            # Take the arm back: grab the handle where it is and pull it firmly across the path
            # (through the circle's centre to three radii beyond it).
            phase[0] = "intervening"
            s = now()
            h = _grab_point(page, view, s.tool_position + tip_to_handle, handle_axis)
            page.mouse("mouseMoved", view(h))
            page.mouse("mousePressed", view(h), buttons=1, button="left")
            assert page.evaluate("mouseDrag.isActive()"), f"no drag at {view(h)}"
            grabbed = s.time
            away = (center - h) / np.linalg.norm(center - h)
            across = center + 3 * CIRCLE_RADIUS * away  # 15-20 cm from the handle
            while now().kappa >= 0.1 and now().time < grabbed + 6.0:
                page.mouse("mouseMoved", view(across), buttons=1, button="left")
                time.sleep(0.02)
            wait_until(lambda s: s.time > grabbed + 3.0 or s.kappa < 0.1, 30)
            page.mouse("mouseReleased", view(across), button="left")
            phase[0] = "after"
            after = now().time
            wait_until(lambda s: s.time > after + 1.0, 30)
            page.key("Space", " ", 32)  # stop recording
            wait_until(lambda s: not s.recording, 20)
            page.key("KeyQ", "q", 81)  # quit
        except BaseException as e:  # reported by the main thread
            failure.append(e)
        finally:
            done.set()
            if page is not None:
                page.close()
            if proc is not None:
                proc.terminate()
                proc.wait(30)

    url = meshcat.web_url()  # Meshcat is called from the main thread only
    driver = threading.Thread(target=person, daemon=True)
    driver.start()
    written = teach.teach(
        scenario, meshcat, out_dir=tmp_path / "out", realtime_rate=REALTIME_RATE, on_step=on_step
    )
    done.wait(60)
    if failure:
        raise failure[0]
    assert (tmp_path / "teach.png").stat().st_size > 10_000

    # What the robot did: took over, continued the circle alone, yielded to the person.
    kappa_taught = max(s.kappa for p, s in log if p == "teaching")
    assert kappa_taught >= 0.99
    alone = [s for p, s in log if p == "alone"]
    assert min(s.kappa for s in alone) > 0.95
    assert max(np.linalg.norm(s.hand_force) for s in alone) == 0.0
    omega = np.array([s.omega for s in alone])
    assert np.all(np.abs(omega - CIRCLE_RATE) / CIRCLE_RATE < 0.1), omega
    path = np.array([s.tool_position for s in alone[len(alone) // 4 :]])
    radius = np.linalg.norm(path[:, :2] - path[:, :2].mean(axis=0), axis=1)
    assert radius.mean() > 0.015, "the robot does not circle alone"
    assert min(s.kappa for p, s in log if p in ("intervening", "after")) < 0.1

    # The recording: the files of a run, two grasps (the lesson and the intervention).
    assert len(written) == 1
    folder = written[0]
    for name in ("metrics.json", "signals.npz", "replay.html", "time_series.png", "paths.png"):
        assert (folder / name).is_file(), name
    metrics = json.loads((folder / "metrics.json").read_text())
    first, second = metrics["segments"][:2]
    assert len(metrics["segments"]) == 2
    assert first["time_to_automation"] is not None and first["release_time"] is not None
    assert abs(first["intended_frequency"] - CIRCLE_RATE) / CIRCLE_RATE < 0.1
    assert first["frequency_error"] < 0.1
    assert first["autonomous_path_rms"] < 0.005  # continues the circle it was shown
    assert second["time_to_yield"] is not None and second["time_to_yield"] < 3.0
