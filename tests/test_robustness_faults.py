"""Sensor faults in the estimated operator force F_h (pa_drake.robot.sensor_faults).

The unit tests check the injector itself. The closed-loop test runs
``sims/free_space_faults.yaml`` (33 s simulated): a person teaches a 5 cm circle at 2.4 rad/s,
lets go at ≈ 19.4 s when κ ≥ 0.99 has held for 2 s, and then, while the robot leads alone, F_h
suffers in turn a 5 N bias (24-26 s), 2 N RMS white noise (26.5-28.5 s), a dropout to zero
(29-29.5 s) and one NaN sample (30.5 s). What the system does (measured, docs/robustness.md):

* bias, noise, dropout: nothing visible. ‖F_h‖ ≤ 8 N keeps κ_r > 0 in eq (4) (λ₂ = 10 N), so
  κ stays 1, K_v and the torques are unchanged (largest torque change per 5 ms log sample as
  before the faults, 0.047-0.054 N·m), the circle and Ω are unchanged. F_h reaches nothing
  else in free space: the oscillators and the DMP learn from the measured positions.
* non-finite F_h samples (pa_drake.learning.role_allocation): a run of up to
  ``force_hold_time`` = 50 ms is bridged by the last finite sample, so the single NaN sample at
  30.5 s (and one at 10.0 s, while the person still teaches and κ rises) changes nothing: κ, Ω
  and the path go on. A longer run (here 0.5 s of NaN from 31.5 s, appended to the scenario by
  this module) latches the ``sensor_fault`` condition: κ falls linearly to 0 in
  ``fault_fall_time`` = 0.5 s (compliant; the spring force fades, no torque jump), and the
  learning is frozen (the oscillators and the DMP read the learning level 1): the learned Ω
  and the DMP weights do not change while the arm, left alone, coasts to rest. The fault stays
  latched after F_h is finite again. The controller never sees a NaN (K_v is finite): torques
  finite, no fallback.
  Before this (κ = 0 at the first NaN tick, learning open): one NaN sample while the robot led
  alone dropped κ to 0 and the oscillators learned the coasting arm, Ω 2.40 → 0.50 rad/s in
  2.5 s.
"""

from pathlib import Path

import numpy as np
import pytest
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import ConstantVectorSource

from pa_drake.diagram import build_simulation, collect_signals
from pa_drake.robot.sensor_faults import ForceSensorFault
from pa_drake.scenario import load_scenario_text

SCENARIO = Path(__file__).resolve().parents[1] / "sims" / "free_space_faults.yaml"


def _injector_outputs(faults_yaml, times, force=(1.0, 2.0, 3.0)):
    faults = load_scenario_text(f"duration: 100\nfaults: {faults_yaml}").faults
    builder = DiagramBuilder()
    source = builder.AddSystem(ConstantVectorSource(np.asarray(force, float)))
    fault = builder.AddSystem(ForceSensorFault(faults, time_step=1e-3))
    builder.Connect(source.get_output_port(), fault.get_input_port())
    diagram = builder.Build()
    context = diagram.CreateDefaultContext()
    sub = fault.GetMyContextFromRoot(context)
    out = []
    for t in times:
        context.SetTime(t)
        out.append(fault.get_output_port().Eval(sub).copy())
    return np.array(out)


def test_injector_bias_window():
    y = _injector_outputs(
        "{bias: {force: [5, 0, -1], start: 1.0, duration: 2.0}}", [0.5, 1.0, 2.9, 3.0]
    )
    np.testing.assert_allclose(y, [[1, 2, 3], [6, 2, 2], [6, 2, 2], [1, 2, 3]])


def test_injector_noise_rms_and_reproducible():
    times = np.arange(0.0, 5.0, 1e-3)
    y = _injector_outputs("{noise: {rms: 2.0, seed: 3}}", times, force=(0, 0, 0))
    assert np.sqrt(np.mean(y**2)) == pytest.approx(2.0, rel=0.03)
    assert abs(y.mean()) < 0.05
    again = _injector_outputs("{noise: {rms: 2.0, seed: 3}}", times[::7], force=(0, 0, 0))
    np.testing.assert_array_equal(again, y[::7])  # a function of (seed, tick) only


def test_injector_dropout_and_single_nan_tick():
    y = _injector_outputs(
        "{dropout: {start: 1.0, duration: 0.5}, nan_at: [2.0]}",
        [0.999, 1.0, 1.499, 1.5, 1.999, 2.0, 2.001],
    )
    assert np.all(y[1:3] == 0.0) and np.all(y[[0, 3, 4, 6]] == [1, 2, 3])
    assert np.all(np.isnan(y[5]))


#: The 0.5 s NaN block appended to sims/free_space_faults.yaml (one NaN tick per 1 ms).
NAN_BLOCK = (31.5, 32.0)
DURATION = 34.5
#: Times at which the learned state is read during the run.
SNAPSHOTS = (9.9, 30.4, 31.45, 31.6, 32.0, DURATION)


@pytest.fixture(scope="module")
def run():
    text = SCENARIO.read_text()
    block = [
        round(NAN_BLOCK[0] + k * 1e-3, 6)
        for k in range(round((NAN_BLOCK[1] - NAN_BLOCK[0]) / 1e-3))
    ]
    text = text.replace("duration: 33.0", f"duration: {DURATION}").replace(
        "nan_at: [30.5]", "nan_at: [10.0, 30.5, " + ", ".join(map(str, block)) + "]"
    )
    scenario = load_scenario_text(text)
    assert len(scenario.faults.nan_at) == 502
    sim = build_simulation(scenario)
    simulator = sim.make_simulator()
    context = simulator.get_context()
    dmp, osc = sim.systems["dmp"], sim.systems["oscillators"]
    role = sim.systems["role_allocation"]
    snapshots = {}
    for t in SNAPSHOTS:
        simulator.AdvanceTo(t)
        snapshots[t] = dict(
            weights=dmp.weights(dmp.GetMyContextFromRoot(context)).copy(),
            omega=osc.GetOutputPort("common_frequency")
            .Eval(osc.GetMyContextFromRoot(context))
            .copy(),
            fault=role.sensor_fault(role.GetMyContextFromRoot(context)),
        )
    signals = collect_signals(sim)
    dmp_context = dmp.GetMyContextFromRoot(context)
    signals["final_weights"] = dmp.weights(dmp_context)
    signals["final_covariance"] = dmp.covariance(dmp_context)
    signals["snapshots"] = snapshots
    return scenario, signals


def _window(signals, start, end):
    t = signals["time"]
    return (t >= start) & (t < end)


def _torque_steps(signals):
    """Largest change of any joint torque between consecutive log samples (5 ms), per sample."""
    tau = signals["joint_torque"]
    return np.concatenate(([0.0], np.abs(np.diff(tau, axis=0)).max(axis=1)))


def _radius(signals, mask):
    p = signals["tool_position"][mask, :2]
    return np.linalg.norm(p - [0.50, 0.0], axis=1)


def test_no_fault_reaches_the_torques(run):
    scenario, signals = run
    assert np.all(np.isfinite(signals["joint_torque"]))
    assert signals["fallback_active"].max() == 0.0
    e = signals["tank_energy"]
    assert e.min() >= 0.0 and e.max() <= scenario.task.tank.capacity
    # The faults were injected (the NaN sample is on a log tick).
    f = signals["sensed_force"]
    assert np.isnan(f).any() and not np.isnan(signals["external_force"]).any()


@pytest.mark.parametrize(
    "name,start,end", [("bias", 24.0, 26.0), ("noise", 26.5, 28.5), ("dropout", 29.0, 29.5)]
)
def test_bias_noise_and_dropout_change_nothing_while_the_robot_leads(run, name, start, end):
    _, signals = run
    before = _window(signals, 23.0, 24.0)
    during = _window(signals, start, end + 0.5)
    kappa = signals["automation_level"][:, 0]
    assert kappa[before].min() >= 0.99  # released: the robot leads
    assert kappa[during].min() >= 0.99  # κ does not fall
    steps = _torque_steps(signals)
    assert steps[during].max() <= 1.5 * steps[before].max() + 0.02
    r = _radius(signals, during)
    assert 0.043 < r.min() and r.max() < 0.052  # the 5 cm circle goes on
    omega = signals["common_frequency"][during, 0]
    omega_before = signals["common_frequency"][before, 0][-1]
    assert np.abs(omega - omega_before).max() < 1e-3  # the fault does not move Ω
    assert np.abs(omega - 2.4).max() < 0.03 * 2.4  # learned within the 3 % floor


def _at(signals, t):
    return int(np.searchsorted(signals["time"], t))


def test_single_nan_samples_change_nothing(run):
    _, signals = run
    kappa = signals["automation_level"][:, 0]
    omega = signals["common_frequency"][:, 0]
    steps = _torque_steps(signals)
    # While the person teaches (κ rising, 0 < κ < 1): κ goes on through the NaN tick at 10.0 s.
    i = _at(signals, 10.0)
    assert 0.0 < kappa[i - 1] < 1.0
    slope = kappa[i - 1] - kappa[i - 2]  # per 5 ms log sample
    assert abs(kappa[i + 1] - (kappa[i - 1] + 2 * slope)) < 1e-3
    assert abs(omega[i + 1] - omega[i - 1]) < 1e-3
    # While the robot leads alone: κ stays 1, Ω and the circle go on, no torque change.
    after = _window(signals, 30.5, 31.5)
    assert kappa[after].min() > 1.0 - 1e-3
    assert signals["sensor_fault"][_window(signals, 0.0, NAN_BLOCK[0]), 0].max() == 0.0
    assert np.abs(omega[after] - omega[_at(signals, 30.45)]).max() < 1e-3
    before = _window(signals, 29.6, 30.5)
    assert steps[after].max() <= 1.5 * steps[before].max() + 0.02
    r = _radius(signals, after)
    assert 0.043 < r.min() and r.max() < 0.052


def test_a_long_nan_run_latches_the_fault_kappa_falls_and_learning_is_frozen(run):
    scenario, signals = run
    t = signals["time"]
    kappa = signals["automation_level"][:, 0]
    fault = signals["sensor_fault"][:, 0]
    role = scenario.task.role_allocation
    start = NAN_BLOCK[0]
    latch = start + role.force_hold_time
    # Bridged for the hold window, then latched (and latched to the end).
    assert fault[_window(signals, start, latch - 0.002)].max() == 0.0
    assert fault[_window(signals, latch + 0.003, DURATION)].min() == 1.0
    assert signals["learning_level"][_window(signals, latch + 0.003, DURATION), 0].min() == 1.0
    # κ falls linearly from 1 to 0 in fault_fall_time: compliant, the safe side.
    for when in (0.1, 0.25, 0.4):
        expected = 1.0 - when / role.fault_fall_time
        assert kappa[_at(signals, latch + when)] == pytest.approx(expected, abs=0.015)
    assert kappa[_window(signals, latch + role.fault_fall_time + 0.01, DURATION)].max() == 0.0
    # No torque jump, no runaway: the arm, left alone, coasts to rest near the circle.
    during = _window(signals, start, DURATION)
    steps = _torque_steps(signals)
    assert np.all(np.isfinite(signals["joint_torque"]))
    assert signals["fallback_active"].max() == 0.0
    assert steps[during].max() < 1.0  # N·m per 5 ms
    speed = np.linalg.norm(signals["tool_velocity"][during], axis=1)
    assert speed.max() < 0.15
    assert speed[t[during] >= DURATION - 0.5].max() < 0.01  # at rest
    r = _radius(signals, during)
    assert 0.03 < r.min() and r.max() < 0.06
    # Learning frozen: Ω and the DMP weights as learned before the fault, to the last bit.
    snaps = signals["snapshots"]
    for when in (31.6, 32.0, DURATION):
        np.testing.assert_array_equal(snaps[when]["weights"], snaps[31.6]["weights"])
        np.testing.assert_array_equal(snaps[when]["omega"], snaps[31.45]["omega"])
    assert snaps[DURATION]["fault"] and not snaps[31.45]["fault"]
    omega = signals["common_frequency"][_window(signals, start, DURATION), 0]
    assert np.abs(omega - 2.4).max() < 0.03 * 2.4  # learned within the 3 % floor
    # (Weights at 31.45 s vs 31.6 s: 50 ms of the bridged hold at κ = 1, gate 0: equal too.)
    np.testing.assert_array_equal(snaps[31.45]["weights"], snaps[31.6]["weights"])
    w = signals["final_weights"]
    assert np.all(np.isfinite(w)) and np.abs(w).max() < 10.0
    P = signals["final_covariance"]
    assert np.all(np.isfinite(P)) and P.max() <= scenario.task.dmp.initial_covariance
