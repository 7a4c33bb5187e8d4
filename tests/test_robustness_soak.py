"""The DMP's RLS covariance P stays bounded without excitation (the CI part of the soak).

Eq (16), P_j ← P_j / (λ + Ψ_j(Φ) P_j), depends on the phase alone (not on the data or κ). Away
from its kernel (Ψ_j ≈ 0) P_j grows like λ^(−t/dt); when the phase passes the kernel, P_j falls
back towards (1 − λ)/Ψ_j. So P is bounded as long as the phase turns, i.e. as long as Ω > 0 — and
Ω ≥ ω_min is guaranteed by the oscillators' clamp (a non-finite Ω holds the whole DMP state,
P included). The worst case is the slowest phase, Ω = ω_min = 0.5 rad/s: P_j then grows by
λ^(−2π/(ω_min dt)) ≈ e^6.3 between passes and is periodic once every kernel has been passed.
No upper bound P_max is needed (none is added to the DMP).

The full soak (10 min of simulated alternation of demonstration and autonomy, P, tank, shape
and memory) is ``benchmarks/soak.py``; see docs/robustness.md for its figures.
"""

import numpy as np
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import ConstantVectorSource

from pa_drake.learning.dmp import PeriodicDmp
from pa_drake.params import DmpParams, OscillatorParams


def test_covariance_bounded_and_periodic_at_the_slowest_phase():
    """κ = 0 (learning at full gain, zero data); P does not depend on κ or the data."""
    kappa = 0.0
    omega = OscillatorParams().min_frequency
    params = DmpParams()
    builder = DiagramBuilder()
    dmp = builder.AddSystem(PeriodicDmp(1, params, time_step=1e-3))
    inputs = {
        "common_frequency": [omega],
        "anchor": [0.0],
        "automation_level": [kappa],
        "measured_position": [0.0],
        "measured_velocity": [0.0],
        "measured_acceleration": [0.0],
    }
    for name, value in inputs.items():
        source = builder.AddSystem(ConstantVectorSource(np.asarray(value, float)))
        builder.Connect(source.get_output_port(), dmp.GetInputPort(name))
    diagram = builder.Build()
    simulator = Simulator(diagram)
    context = dmp.GetMyContextFromRoot(simulator.get_mutable_context())
    period = 2 * np.pi / omega
    samples = []
    for k in range(1, 41):  # 40 samples per cycle over 4 cycles (50 s)
        simulator.AdvanceTo(k * period / 10)
        samples.append(dmp.covariance(context))
    P = np.array(samples)
    assert np.all(np.isfinite(P)) and P.min() > 0
    lam = dmp.forgetting_per_step(omega)
    growth = lam ** (-period / 1e-3)  # the most a kernel can grow in one cycle
    assert P.max() <= params.initial_covariance * growth
    # Periodic after the first cycle: the last cycle repeats the one before it (to the
    # sub-tick misalignment of the sampling instants, < 1 %).
    np.testing.assert_allclose(P[30:40], P[20:30], rtol=0.02)
    assert np.all(np.isfinite(dmp.weights(context)))
