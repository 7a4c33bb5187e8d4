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
* a NaN sample: the role allocation treats it as a maximal intervention (eq 4 in the limit
  ‖F_h‖ → ∞): κ = 0 at that tick; the controller never sees the NaN (it reads K_v = κ k_max,
  finite), so the torques stay finite and the fallback does not engage; the stiffness drop at
  a ≈ 1 mm tracking error changes the torque by 0.76 N·m within 5 ms. But the person has let
  go, so the compliant arm coasts to rest, and with κ ≈ 0 the oscillators learn that: Ω falls
  to its clamp ω_min = 0.5 rad/s within 2.5 s, and κ, growing again from 0 at the rate f_min,
  resumes a task that has lost its frequency. Bounded (Ω ∈ [ω_min, ω_max], weights finite,
  |w| ≤ 5.2 m as before, the arm at rest near the circle), safe (compliant), but the learned
  task is not kept: a single bad sample costs the automation. A tolerance for isolated
  non-finite samples in the role allocation would avoid that; it is not implemented (a safety
  decision: how long may κ be held while the force sensor is blind).
"""

import math
from pathlib import Path

import numpy as np
import pytest
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import ConstantVectorSource

from pa_drake.robot.sensor_faults import ForceSensorFault
from pa_drake.run import simulate
from pa_drake.scenario import load_scenario, load_scenario_text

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
    y = _injector_outputs("{bias: {force: [5, 0, -1], start: 1.0, duration: 2.0}}",
                          [0.5, 1.0, 2.9, 3.0])
    np.testing.assert_allclose(y, [[1, 2, 3], [6, 2, 2], [6, 2, 2], [1, 2, 3]])


def test_injector_noise_rms_and_reproducible():
    times = np.arange(0.0, 5.0, 1e-3)
    y = _injector_outputs("{noise: {rms: 2.0, seed: 3}}", times, force=(0, 0, 0))
    assert np.sqrt(np.mean(y ** 2)) == pytest.approx(2.0, rel=0.03)
    assert abs(y.mean()) < 0.05
    again = _injector_outputs("{noise: {rms: 2.0, seed: 3}}", times[::7], force=(0, 0, 0))
    np.testing.assert_array_equal(again, y[::7])   # a function of (seed, tick) only


def test_injector_dropout_and_single_nan_tick():
    y = _injector_outputs("{dropout: {start: 1.0, duration: 0.5}, nan_at: [2.0]}",
                          [0.999, 1.0, 1.499, 1.5, 1.999, 2.0, 2.001])
    assert np.all(y[1:3] == 0.0) and np.all(y[[0, 3, 4, 6]] == [1, 2, 3])
    assert np.all(np.isnan(y[5]))


@pytest.fixture(scope="module")
def run():
    scenario = load_scenario(SCENARIO)
    sim, signals, _ = simulate(scenario, progress=False)
    context = sim.simulator.get_context()
    dmp = sim.systems["dmp"]
    dmp_context = dmp.GetMyContextFromRoot(context)
    signals["final_weights"] = dmp.weights(dmp_context)
    signals["final_covariance"] = dmp.covariance(dmp_context)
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


@pytest.mark.parametrize("name,start,end", [("bias", 24.0, 26.0), ("noise", 26.5, 28.5),
                                            ("dropout", 29.0, 29.5)])
def test_bias_noise_and_dropout_change_nothing_while_the_robot_leads(run, name, start, end):
    _, signals = run
    before = _window(signals, 23.0, 24.0)
    during = _window(signals, start, end + 0.5)
    kappa = signals["automation_level"][:, 0]
    assert kappa[before].min() >= 0.99             # released: the robot leads
    assert kappa[during].min() >= 0.99             # κ does not fall
    steps = _torque_steps(signals)
    assert steps[during].max() <= 1.5 * steps[before].max() + 0.02
    r = _radius(signals, during)
    assert 0.043 < r.min() and r.max() < 0.052     # the 5 cm circle goes on
    omega = signals["common_frequency"][during, 0]
    assert np.abs(omega - 2.4).max() < 0.03


def test_a_nan_sample_is_an_intervention_bounded_and_without_a_torque_jump(run):
    scenario, signals = run
    t = signals["time"]
    kappa = signals["automation_level"][:, 0]
    after = _window(signals, 30.5, 33.0)
    assert kappa[np.searchsorted(t, 30.51)] < 1e-2    # κ → 0 at the NaN tick
    steps = _torque_steps(signals)
    assert steps[after].max() < 2.0                   # N·m per 5 ms: no jump
    speed = np.linalg.norm(signals["tool_velocity"][after], axis=1)
    assert speed.max() < 0.15                         # no runaway: the arm coasts to rest
    r = _radius(signals, after)
    assert 0.02 < r.min() and r.max() < 0.06          # and stays near the circle
    # Learning stays bounded: Ω within its clamps, weights and P finite.
    osc = scenario.task.oscillators
    omega = signals["common_frequency"][:, 0]
    assert osc.min_frequency <= omega.min() and omega.max() <= osc.max_frequency
    w = signals["final_weights"]
    # (f_d of eq 18 carries a_y ṗ/Ω: a 5 cm circle at 2.4 rad/s learns |w| ≈ 4.9 m; after the
    # coast-down at ω_min the weights measured ≤ 5.0.)
    assert np.all(np.isfinite(w)) and np.abs(w).max() < 10.0
    P = signals["final_covariance"]
    assert np.all(np.isfinite(P)) and P.max() <= scenario.task.dmp.initial_covariance
    assert math.isfinite(signals["offset"][-1].sum())
