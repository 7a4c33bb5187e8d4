"""Random valid scenarios for the safety property (benchmarks/property_runs.py, CI test).

:func:`scenarios` is a hypothesis strategy of scenario texts over the validated ranges:
segment centre x ∈ [0.45, 0.68] m, y ∈ [−0.2, 0.2] m (around the reach's middle, so that
most cases are simulated rather than refused for reach), sizes [0.01, 0.08] m, shape circle,
ellipse or figure 8, frequency [0.3, 6] rad/s, k_rot [10, 1e4] N·m/rad, d_p [11, 1e4] N·s/m,
d_r [0.1, 10] N·m·s/rad, k_max [500, 5000] N/m, operator stiffness [100, 1e7] N/m, time step
[1e-4, 5e-3] s (log-uniform where the range spans decades). The property: :func:`run_case`
either refuses the scenario before simulating (``refused``: ScenarioError from loading or from
:func:`pa_drake.feasibility.check_feasible`) or simulates it to the end with no safety event
(``complete``); anything else is a counter-example (``breach``, ``failed``).
"""

import math
import time

from hypothesis import strategies as st

from pa_drake.feasibility import check_feasible
from pa_drake.run import simulate
from pa_drake.scenario import ScenarioError, load_scenario_text


def _log_uniform(lo, hi):
    return st.floats(math.log10(lo), math.log10(hi)).map(lambda e: float(f"{10**e:.4g}"))


def _uniform(lo, hi, digits=4):
    return st.floats(lo, hi).map(lambda v: round(v, digits))


@st.composite
def scenarios(draw: st.DrawFn, duration: float = 4.0) -> str:
    shape = draw(st.sampled_from(["circle", "ellipse", "figure8"]))
    center = [draw(_uniform(0.45, 0.68)), draw(_uniform(-0.2, 0.2)) + 0.0, 0.2]
    size = [draw(_uniform(0.01, 0.08)), draw(_uniform(0.01, 0.08))]
    frequency = draw(_uniform(0.3, 6.0, 3))
    k_rot = draw(_log_uniform(10.0, 1e4))
    d_p = draw(_log_uniform(11.0, 1e4))
    d_r = draw(_log_uniform(0.1, 10.0))
    k_max = draw(_uniform(500.0, 5000.0, 1))
    k_h = draw(_log_uniform(100.0, 1e7))
    dt = draw(_log_uniform(1e-4, 5e-3))
    return (
        f"duration: {duration}\n"
        f"task:\n  learned_axes: [x, y]\n  time_step: {dt}\n"
        f"  impedance: {{k_rot: {k_rot}, d_p: {d_p}, d_r: {d_r}}}\n"
        f"  role_allocation: {{k_max: {k_max}}}\n"
        f"operator: {{stiffness: {k_h}}}\n"
        f"segments:\n  - start: 0.0\n    pattern: {{shape: {shape}, center: {center}, "
        f"size: {size}, frequency: {frequency}}}\n"
    )


def run_case(text: str) -> dict:
    """Refuse or simulate one scenario text; return ``outcome`` ('refused', 'complete',
    'breach', 'failed'), ``reason`` (the refusal or the first breach), ``wall`` s."""
    start = time.perf_counter()
    try:
        scenario = load_scenario_text(text, "case")
        check_feasible(scenario, "case")
    except ScenarioError as e:
        return dict(outcome="refused", reason=str(e), wall=time.perf_counter() - start)
    try:
        sim, signals, _ = simulate(scenario, progress=False)
    except Exception as e:  # a crash is a counter-example too
        return dict(
            outcome="failed", reason=f"{type(e).__name__}: {e}", wall=time.perf_counter() - start
        )
    from pa_drake.safety import describe_event, safety_metrics

    m = safety_metrics(signals)
    events = m["safety_events"]
    if sim.status != "complete" or events:
        return dict(
            outcome="breach",
            reason=describe_event(events[0]) if events else sim.status,
            wall=time.perf_counter() - start,
            safety=m["safety"],
        )
    return dict(outcome="complete", reason="", wall=time.perf_counter() - start, safety=m["safety"])
