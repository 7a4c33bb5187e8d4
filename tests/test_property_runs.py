"""Safety property (pa_drake.property_cases): a random valid scenario is refused before
simulating or runs to the end inside the safety limits. CI runs a few derandomized cases of
2 s; benchmarks/property_runs.py runs 200 (docs/robustness.md)."""

from hypothesis import HealthCheck, given, settings

from pa_drake.property_cases import run_case, scenarios


@settings(
    max_examples=4,
    deadline=None,
    derandomize=True,
    database=None,
    suppress_health_check=list(HealthCheck),
)
@given(scenarios(duration=2.0))
def test_refused_or_inside_the_limits(text):
    result = run_case(text)
    assert result["outcome"] in ("refused", "complete"), (result["reason"], text)
