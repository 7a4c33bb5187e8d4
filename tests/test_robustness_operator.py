"""A person who misbehaves: the arm stays stable and bounded, and κ does not trust garbage.

Each case is a short free-space scenario (learned axes x, y; z held by the fixed k_max spring):

* ``shake``: the person shakes the handle at 8 Hz (a ``line`` stroke of 1 cm at 50.3 rad/s).
  The hand spring then pulls with up to ≈ 20 N, above λ₂ = 10 N, so κ stays ≈ 0 (eq 4): the
  robot never takes over. 8 Hz is above the oscillators' clamp ω_max = 20 rad/s: they do not
  lock onto it, Ω drifts down to ω_min = 0.5 rad/s (measured), and nothing reads Ω to raise κ.
* ``random_walk``: a wandering, non-periodic movement (six incommensurate sinusoids per axis,
  5 cm, time scale 2.4 rad/s). The oscillators do report a frequency (measured 0.5-3.7 rad/s
  over 20 s): eq (1) always gives some Ω. The role allocation does not read Ω; it trusts the DMP
  only through eq (4): κ grows only while ‖F_h‖ < λ₂ and ‖p̃‖ < λ₁ (2 cm), and a primitive that
  does not reproduce the movement loses κ as soon as the person's path leaves it by λ₁. Measured:
  κ ≤ 0.49 over 20 s and back to 0.12 at the end (the person never lets go). That is the bound:
  κ_r ≤ (κ/f_r + f_min)(1 − ‖p̃‖/λ₁), so κ can only settle high where the DMP tracks the person
  within λ₁ with little force, i.e. where the movement is (locally) reproduced.
* ``joint_limit``: the person pulls the tool towards the robot's base with the full 60 N (a
  target 5 cm from the base axis): the elbow folds faster than A4's speed limit (2.24 against
  2.23 rad/s at 0.30 s): the safety monitor (pa_drake.safety) stops the arm in the
  controller's fallback, and the person pulls a compliant arm onto its joint limit, which the
  plant's limit stops; torques finite and within the limits. (``pa-drake run`` refuses this
  scenario before simulating: the target is out of the arm's reach.)
* ``singularity``: the person pulls the tool out to x = 1.0 m, beyond the reach (stretched arm):
  the arm stops at x ≈ 0.81 m, torques ≤ 37 % of the limits, finite (Λ is regularised).
* ``let_go``: the person lets go 5 s into the first demonstration, with κ still ≈ 0.04. The
  compliant arm coasts, the oscillators and the DMP (gate 1 − κ ≈ 1) learn the coasting, and
  with no force and a small p̃ eq (4) raises κ to 1 (measured by 14 s): the robot automates the
  decayed movement (radius 0.7-3 cm instead of 5 cm, Ω 0.93 rad/s instead of 2.4). Stable and
  bounded (speed ≤ 0.18 m/s, torques ≤ 21 % of the limits), but eq (4) cannot tell "the person
  let go" from "the robot does what the person wants": both are zero force and small error.

The CI profile runs short versions of ``shake``, ``joint_limit`` and ``random_walk``; set
PA_DRAKE_ROBUSTNESS_FULL=1 for all five at the durations the figures above were measured with.
"""

import os

import numpy as np
import pytest

from pa_drake.robot.plant import POSITION_LIMITS, TORQUE_LIMITS
from pa_drake.run import simulate
from pa_drake.safety import safety_metrics
from pa_drake.scenario import load_scenario_text

FULL = os.environ.get("PA_DRAKE_ROBUSTNESS_FULL", "0") != "0"

PATTERNS = {
    "shake": "{shape: line, center: [0.50, 0.0, 0.202], size: [0.01, 0.01], frequency: 50.3}",
    "random_walk": "{shape: random_walk, center: [0.50, 0.0, 0.202], size: [0.05, 0.05], "
    "frequency: 2.4, seed: 3}",
    "joint_limit": "{shape: circle, center: [0.05, 0.0, 0.202], size: [0.01, 0.01], "
    "frequency: 2.4}",
    "singularity": "{shape: circle, center: [1.00, 0.0, 0.202], size: [0.01, 0.01], "
    "frequency: 2.4}",
    "let_go": "{shape: circle, center: [0.50, 0.0, 0.202], size: [0.05, 0.05], frequency: 2.4}",
}
RELEASE = {"let_go": "{rule: time, after: 5.0}"}
#: (CI duration, full duration) in s; None: not in CI.
DURATIONS = {
    "shake": (3.0, 8.0),
    "random_walk": (8.0, 20.0),
    "joint_limit": (4.0, 8.0),
    "singularity": (None, 8.0),
    "let_go": (None, 14.0),
}


def _cases():
    for name, (ci, full) in DURATIONS.items():
        duration = full if FULL else ci
        if duration is not None:
            yield pytest.param(name, duration, id=name)


def _run(name, duration):
    text = (
        f"duration: {duration}\ntask: {{learned_axes: [x, y]}}\nsegments:\n"
        f"  - start: 0\n    pattern: {PATTERNS[name]}\n"
        f"    release: {RELEASE.get(name, '{rule: never}')}\n"
    )
    scenario = load_scenario_text(text, name)
    sim, signals, _ = simulate(scenario, progress=False, stop_after_breach=None)
    dmp = sim.systems["dmp"]
    signals["final_weights"] = dmp.weights(dmp.GetMyContextFromRoot(sim.simulator.get_context()))
    return scenario, signals


@pytest.mark.parametrize("name,duration", list(_cases()))
def test_misbehaving_person(name, duration):
    scenario, s = _run(name, duration)
    t = s["time"]
    tau = s["joint_torque"]
    q = s["robot_state"][:, :7]
    kappa = s["automation_level"][:, 0]
    omega = s["common_frequency"][:, 0]
    speed = np.linalg.norm(s["tool_velocity"], axis=1)
    tool = s["tool_position"]
    # Stable and bounded, whatever the person does.
    assert np.all(np.isfinite(tau)) and np.all(np.isfinite(s["robot_state"]))
    assert np.all(np.abs(tau) <= TORQUE_LIMITS + 1e-9)
    events = safety_metrics(s)["safety_events"]
    if name == "joint_limit":
        # The elbow folding onto its stop is faster than A4's 128 deg/s: the safety monitor
        # stops the arm (the controller's fallback) and the person's pull meets a compliant arm.
        assert events and {e["kind"] for e in events} <= {"joint_velocity", "joint_position"}
        assert s["fallback_active"].max() == 1.0
    else:
        assert events == [] and s["fallback_active"].max() == 0.0
    assert np.all(np.abs(q) <= POSITION_LIMITS + np.radians(0.5))
    e = s["tank_energy"]
    assert e.min() >= 0.0 and e.max() <= scenario.task.tank.capacity
    assert speed.max() < 1.5
    # z held by the impedance (up to a safety stop: the fallback holds no pose).
    held = t < events[0]["time"] if events else np.ones_like(t, dtype=bool)
    assert np.abs(tool[held, 2] - tool[0, 2]).max() < 0.02
    osc = scenario.task.oscillators
    assert osc.min_frequency <= omega.min() and omega.max() <= osc.max_frequency
    assert np.all(np.isfinite(s["final_weights"]))
    # What κ does.
    if name in ("shake", "joint_limit", "singularity"):
        assert kappa.max() < 0.05  # the person's force keeps the robot compliant
    if name == "shake":
        assert omega[t > 2.0].max() < 2.0  # no lock onto 8 Hz (above ω_max)
    if name == "random_walk":
        assert kappa.max() < 0.6  # never handed over (measured ≤ 0.49 in 20 s)
    if name == "let_go":
        after = t > 7.0
        r = np.linalg.norm(tool[after, :2] - [0.50, 0.0], axis=1)
        assert r.max() < 0.06  # bounded near the circle (measured ≤ 3 cm)
        assert kappa[-1] > 0.9  # and automated (see the module docstring)


def test_line_and_random_walk_shapes():
    from pa_drake.operator import IntendedPath
    from pa_drake.scenario import PatternConfig

    line = IntendedPath(
        PatternConfig(shape="line", center=[0, 0, 0], size=[0.01, 0.02], frequency=50.3)
    )
    taus = np.linspace(0.0, 1.0, 2001)
    xy = np.array([line.position(t)[:2] for t in taus])
    assert np.abs(xy[:, 1]).max() == 0.0 and np.abs(xy[:, 0]).max() == pytest.approx(0.01, 1e-3)
    walk = IntendedPath(
        PatternConfig(
            shape="random_walk", center=[0, 0, 0], size=[0.05, 0.05], frequency=2.4, seed=3
        )
    )
    period = 2 * np.pi / 2.4
    a = np.array([walk.position(t)[:2] for t in taus * 10])
    b = np.array([walk.position(t + period)[:2] for t in taus * 10])
    assert np.sqrt(np.mean(a**2)) == pytest.approx(0.05, rel=0.5)  # ≈ size RMS
    assert np.abs(a - b).max() > 0.02  # not periodic at 2π/ω
