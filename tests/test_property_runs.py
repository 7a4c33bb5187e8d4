"""Safety property (pa_drake.property_cases): a random valid scenario is refused before
simulating or runs to the end inside the safety limits. CI runs a few derandomized cases of
2 s; benchmarks/property_runs.py runs 200 (docs/robustness.md)."""

from hypothesis import HealthCheck, example, given, settings

from pa_drake.property_cases import run_case, scenarios


def _case(time_step, k_rot, d_p, d_r, k_max, k_h, pattern):
    return (
        f"duration: 2.0\ntask:\n  learned_axes: [x, y]\n  time_step: {time_step}\n"
        f"  impedance: {{k_rot: {k_rot}, d_p: {d_p}, d_r: {d_r}}}\n"
        f"  role_allocation: {{k_max: {k_max}}}\noperator: {{stiffness: {k_h}}}\n"
        f"segments:\n  - start: 0.0\n    pattern: {pattern}\n"
    )


#: Counter-examples of the 4 s property run (seed 2), each a joint at its speed limit after
#: 1.1, 2.6 and 1.2 s; refused now by the joint-speed bound of pa_drake.feasibility.
REGRESSION_CASES = [
    _case(
        0.0001534,
        150.2,
        27.65,
        2.454,
        4950.8,
        3579.0,
        "{shape: figure8, center: [0.5, 0.0, 0.2], size: [0.0528, 0.0499], frequency: 5.71}",
    ),
    _case(
        0.001536,
        26.96,
        70.89,
        1.0,
        3504.2,
        1282.0,
        "{shape: figure8, center: [0.6763, -0.0968, 0.2], size: [0.066, 0.0246], frequency: 3.701}",
    ),
    _case(
        0.0002371,
        31.62,
        251.2,
        0.7691,
        4120.9,
        351100.0,
        "{shape: figure8, center: [0.68, 0.0, 0.2], size: [0.0645, 0.061], frequency: 5.233}",
    ),
]


@settings(
    max_examples=4,
    deadline=None,
    derandomize=True,
    database=None,
    suppress_health_check=list(HealthCheck),
)
@given(scenarios(duration=2.0))
@example(REGRESSION_CASES[0])
@example(REGRESSION_CASES[1])
@example(REGRESSION_CASES[2])
def test_refused_or_inside_the_limits(text):
    result = run_case(text)
    assert result["outcome"] in ("refused", "complete"), (result["reason"], text)
