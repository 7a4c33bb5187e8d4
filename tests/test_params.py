"""Parameter validation of the learning blocks: every bad value names field, value and range."""

import dataclasses
import math

import pytest

from pa_drake.learning import AdaptiveFrequencyOscillators, PeriodicDmp, RoleAllocation
from pa_drake.params import DmpParams, OscillatorParams, ParameterError, RoleAllocationParams


@pytest.mark.parametrize(
    "cls, field, value, range_text",
    [
        (RoleAllocationParams, "k_max", 0.0, "> 0"),
        (RoleAllocationParams, "k_max", -2500.0, "> 0"),
        (RoleAllocationParams, "f_r", 0.0, "> 0"),
        (RoleAllocationParams, "f_min", -0.01, "> 0"),
        (RoleAllocationParams, "lambda_1", 0.0, "> 0"),
        (RoleAllocationParams, "lambda_2", -10.0, "> 0"),
        (RoleAllocationParams, "initial_level", 1.5, ">= 0 and <= 1"),
        (RoleAllocationParams, "initial_level", -0.1, ">= 0 and <= 1"),
        (DmpParams, "num_basis", 0, ">= 1 and <= 1000"),
        (DmpParams, "num_basis", 1001, ">= 1 and <= 1000"),
        (DmpParams, "forgetting", 0.0, "> 0 and <= 1"),
        (DmpParams, "forgetting", 1.0001, "> 0 and <= 1"),
        (DmpParams, "forgetting", -0.5, "> 0 and <= 1"),
        (DmpParams, "forgetting_period", 0.0, "> 0"),
        (DmpParams, "alpha_y", 0.0, "> 0"),
        (DmpParams, "beta_y", -5.0, "> 0"),
        (DmpParams, "basis_width_per_basis", 0.0, "> 0"),
        (DmpParams, "initial_covariance", 0.0, "> 0"),
        (DmpParams, "amplitude", 0.0, "> 0"),
        (OscillatorParams, "coupling", 0.0, "> 0"),
        (OscillatorParams, "learning_rate", -1.0, "> 0"),
        (OscillatorParams, "num_harmonics", 0, ">= 1 and <= 10"),
        (OscillatorParams, "num_harmonics", 11, ">= 1 and <= 10"),
        (OscillatorParams, "min_frequency", 0.0, "> 0"),
    ],
)
def test_out_of_range_value_names_field_value_and_range(cls, field, value, range_text):
    with pytest.raises(ParameterError) as err:
        cls(**{field: value}).validate()
    msg = str(err.value)
    assert f"{cls.__name__}.{field}" in msg
    assert repr(value) in msg
    assert range_text in msg


@pytest.mark.parametrize(
    "cls, field",
    [
        (RoleAllocationParams, "k_max"),
        (RoleAllocationParams, "lambda_2"),
        (DmpParams, "forgetting"),
        (DmpParams, "alpha_y"),
        (OscillatorParams, "coupling"),
        (OscillatorParams, "initial_frequency"),
    ],
)
@pytest.mark.parametrize("value", [math.nan, math.inf, -math.inf])
def test_non_finite_values_are_rejected(cls, field, value):
    with pytest.raises(ParameterError, match=rf"{cls.__name__}\.{field} = {value!r} .*finite"):
        cls(**{field: value}).validate()


@pytest.mark.parametrize("value", ["Coupling", "literal ", "", "gated"])
def test_wrong_gating_string(value):
    with pytest.raises(ParameterError) as err:
        OscillatorParams(gating=value).validate()
    msg = str(err.value)
    assert "OscillatorParams.gating" in msg and repr(value) in msg
    assert "'coupling'" in msg and "'literal'" in msg


@pytest.mark.parametrize(
    "cls, field, value",
    [
        (DmpParams, "num_basis", 2.5),
        (OscillatorParams, "num_harmonics", 1.5),
    ],
)
def test_counts_must_be_whole_numbers(cls, field, value):
    with pytest.raises(ParameterError, match=rf"{cls.__name__}\.{field} = {value!r} .*whole"):
        cls(**{field: value}).validate()


@pytest.mark.parametrize(
    "cls, field, value",
    [
        (RoleAllocationParams, "k_max", "2500"),
        (DmpParams, "forgetting", None),
        (OscillatorParams, "coupling", True),
    ],
)
def test_non_numbers_are_rejected(cls, field, value):
    with pytest.raises(ParameterError, match=rf"{cls.__name__}\.{field} = .* must be a number"):
        cls(**{field: value}).validate()


def test_frequency_relations():
    with pytest.raises(ParameterError, match=r"max_frequency = 0\.5 .* min_frequency = 0\.5"):
        OscillatorParams(min_frequency=0.5, max_frequency=0.5).validate()
    with pytest.raises(
        ParameterError, match=r"initial_frequency = 0\.3 .* \[min_frequency, max_frequency\]"
    ):
        OscillatorParams(initial_frequency=0.3).validate()


#: The paper's Table 1.
TABLE_1 = {
    "k_max": 2500.0,
    "f_r": 1.0,
    "f_min": 0.01,
    "lambda_1": 0.02,
    "lambda_2": 10.0,
    "coupling": 50.0,
    "learning_rate": 1.0,
    "num_harmonics": 1,
    "num_basis": 30,
    "forgetting": 0.999,
    "alpha_y": 20.0,
    "beta_y": 5.0,
}


def test_defaults_are_table_1_unless_a_documented_choice():
    deviations = []
    for cls in (RoleAllocationParams, DmpParams, OscillatorParams):
        cls().validate()
        for f in dataclasses.fields(cls):
            if f.name not in TABLE_1:
                continue
            if f.default == TABLE_1[f.name]:
                assert f.metadata["source"] == "Table 1", f.name
            else:
                # A deviation from the paper must say so, with the measured reason.
                assert f.metadata["source"].startswith("chosen (Table 1:"), f.name
                deviations.append(f.name)
    assert deviations == ["num_basis", "forgetting"]
    assert DmpParams().basis_width == 2.5 * DmpParams().num_basis
    assert OscillatorParams().gating == "coupling"


@pytest.mark.parametrize(
    "make, params",
    [
        (lambda p: AdaptiveFrequencyOscillators(2, p), OscillatorParams(coupling=-1.0)),
        (lambda p: PeriodicDmp(2, p), DmpParams(num_basis=0)),
        (lambda p: RoleAllocation(2, 3, p), RoleAllocationParams(k_max=0.0)),
    ],
)
def test_constructors_validate_their_parameters(make, params):
    with pytest.raises(ParameterError):
        make(params)


@pytest.mark.parametrize("time_step", [0.0, -1e-3, math.nan, math.inf, "1e-3", None])
@pytest.mark.parametrize(
    "make",
    [
        lambda dt: AdaptiveFrequencyOscillators(2, time_step=dt),
        lambda dt: PeriodicDmp(2, time_step=dt),
        lambda dt: RoleAllocation(2, time_step=dt),
    ],
)
def test_constructors_reject_a_bad_time_step(make, time_step):
    with pytest.raises(ValueError, match=r"time_step = .* must be finite and > 0"):
        make(time_step)


@pytest.mark.parametrize("num_axes", [0, -1, 2.0, True, "3"])
@pytest.mark.parametrize(
    "make",
    [
        lambda m: AdaptiveFrequencyOscillators(m),
        lambda m: PeriodicDmp(m),
        lambda m: RoleAllocation(m),
    ],
)
def test_constructors_reject_a_bad_axis_count(make, num_axes):
    with pytest.raises(ValueError, match=r"num_axes = .* must be an integer >= 1"):
        make(num_axes)


def test_other_constructor_arguments():
    with pytest.raises(ValueError, match=r"force_dim = 0 is invalid"):
        RoleAllocation(2, force_dim=0)
    with pytest.raises(ValueError, match=r"initial_offset = .* must be 2 finite numbers"):
        AdaptiveFrequencyOscillators(2, initial_offset=[0.1, 0.2, 0.3])
    with pytest.raises(ValueError, match=r"initial_offset = .* must be 2 finite numbers"):
        AdaptiveFrequencyOscillators(2, initial_offset=[0.1, math.nan])
    with pytest.raises(ValueError, match=r"initial_position = .* must be 3 finite numbers"):
        PeriodicDmp(3, initial_position=[0.0, 0.0])
    with pytest.raises(TypeError, match="DmpParams"):
        PeriodicDmp(3, OscillatorParams())


# ------------------------------------------------------------------------------------------
# pa-drake params [FILTER] [--markdown]
# ------------------------------------------------------------------------------------------


def _documented_fields(cls):
    return [f.name for f in dataclasses.fields(cls) if "symbol" in f.metadata]


def _params(capsys, *argv):
    from pa_drake.cli import main

    code = main(["params", *argv])
    out, err = capsys.readouterr()
    return code, out, err


def _table_rows(out):
    """(system, parameter) of each row of the text table (continuation lines start blank)."""
    body = out.splitlines()[2:]
    return [tuple(line.split()[:2]) for line in body if line and not line[0].isspace()]


def test_params_table_lists_every_documented_field_once_within_100_columns(capsys):
    from pa_drake.params import parameter_systems

    code, out, err = _params(capsys)
    assert code == 0 and err == ""
    assert max(len(line) for line in out.splitlines()) <= 100
    expected = [
        (system, name)
        for system, cls in parameter_systems().items()
        for name in _documented_fields(cls)
    ]
    assert _table_rows(out) == expected
    assert out.splitlines()[0].split() == [
        "system",
        "parameter",
        "symbol",
        "default",
        "unit",
        "valid",
        "range",
    ]


@pytest.mark.parametrize("name", ["dmp", "DMP", "Oscillators", "impedance", "force-control"])
def test_params_filter_by_system_any_case(capsys, name):
    from pa_drake.params import parameter_systems

    system = name.lower().replace("-", "_")
    code, out, _ = _params(capsys, name)
    assert code == 0
    rows = _table_rows(out)
    assert {s for s, _ in rows} == {system}
    assert [p for _, p in rows] == _documented_fields(parameter_systems()[system])


def test_params_filter_by_name_substring(capsys):
    code, out, _ = _params(capsys, "Damping")
    assert code == 0
    rows = _table_rows(out)
    assert ("operator", "damping") in rows
    assert ("impedance", "fallback_damping_rate") in rows
    assert all("damping" in p for _, p in rows)


def test_params_row_shows_symbol_default_unit_and_range(capsys):
    code, out, _ = _params(capsys, "k_max")
    assert code == 0
    (row,) = [line for line in out.splitlines() if line.startswith("role_allocation")]
    assert row.split() == ["role_allocation", "k_max", "k_max", "2500.0", "N/m", ">", "0"]


def test_params_long_range_wraps_inside_its_column(capsys):
    from pa_drake.params import select_rows, text_table

    text = text_table(select_rows("offset_estimator"), width=60)
    lines = text.splitlines()
    assert max(len(line) for line in lines) <= 60
    column = lines[0].index("valid range")
    body = lines[2:]
    assert len(body) > 1 and all(line[:column].strip() == "" for line in body[1:])
    joined = " ".join(line[column:].strip() for line in body)
    assert joined == "one of 'mean', 'midrange', 'dc_law'"


@pytest.mark.parametrize("pattern", ["nosuchthing", "dmpx"])
def test_params_unknown_filter_is_one_line_with_the_systems(capsys, pattern):
    from pa_drake.params import parameter_systems

    code, out, err = _params(capsys, pattern)
    assert code == 2 and out == ""
    assert len(err.splitlines()) == 1
    assert repr(pattern) in err
    assert all(system in err for system in parameter_systems())


def test_params_markdown_has_a_row_per_field_with_doc_and_source(capsys):
    from pa_drake.params import DmpParams

    code, out, _ = _params(capsys, "dmp", "--markdown")
    assert code == 0
    lines = out.splitlines()
    assert lines[0].startswith("| parameter | symbol | default | unit | valid range |")
    rows = [line for line in lines if line.startswith("| `")]
    assert [r.split("`")[1] for r in rows] == [
        f"DmpParams.{n}" for n in _documented_fields(DmpParams)
    ]
    assert all(r.count(" | ") == 6 for r in rows)


def test_harmonics_at_the_period_need_the_crossings():
    with pytest.raises(ParameterError) as err:
        OscillatorParams(harmonic_learning="at_period").validate()
    msg = str(err.value)
    assert "OscillatorParams.harmonic_learning = 'at_period'" in msg and "\n" not in msg
    assert "frequency_seed = 'none'" in msg
    OscillatorParams(harmonic_learning="at_period", frequency_seed="crossings").validate()
