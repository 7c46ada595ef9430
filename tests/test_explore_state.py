"""The explorer's pure state: query string <-> state <-> Distortion, validation, command line."""

from __future__ import annotations

import json
import math
import shlex

import numpy as np
import pytest

from quaderr import Distortion, error_metrics
from quaderr._errors import InputError
from quaderr.cli import main
from quaderr.explore.state import (
    DEFAULTS,
    ExplorerState,
    Harmonic,
    check_value,
    parse_query,
    restore_query,
)

FULL = Distortion(cos_offset=0.02, sin_offset=-0.01, cos_amplitude=0.97, sin_amplitude=1.03,
                  cos_phase=math.radians(-0.7), sin_phase=math.radians(0.5), common_cos=0.01,
                  common_sin=-0.02, cos_harmonics={3: (0.005, math.radians(20.0))},
                  sin_harmonics={2: (0.004, math.radians(-35.0)), 5: (0.001, 0.0)})


def test_default_state_is_the_ideal_sensor_and_an_empty_query() -> None:
    state = ExplorerState()
    assert state.distortion() == Distortion()
    assert state.query() == {}
    assert state.query_string() == ""
    assert parse_query("") == state
    assert parse_query("?") == state


def test_distortion_round_trips_through_the_query() -> None:
    state = ExplorerState.from_distortion(FULL, unit="arcsec", brute_force=True)
    query = state.query_string()
    assert "cos_phase_deg=" in query
    assert "sin_harmonic_2_phase_deg=-35.0" in query
    assert "sin_harmonic_5_phase_deg" not in query  # zero phase left out
    back = parse_query(query)
    assert back == state
    d = back.distortion()
    for name in ("cos_offset", "sin_offset", "cos_amplitude", "sin_amplitude", "common_cos",
                 "common_sin"):
        assert getattr(d, name) == getattr(FULL, name)
    # degrees -> radians -> degrees may move the last bit only
    assert d.cos_phase == pytest.approx(FULL.cos_phase, rel=1e-15)
    assert d.sin_harmonics[2][1] == pytest.approx(FULL.sin_harmonics[2][1], rel=1e-15)
    assert back.unit == "arcsec"
    assert back.brute_force


def test_query_as_a_server_mapping_of_byte_lists() -> None:
    state = parse_query({"cos_offset": [b"0.25"], "sin_harmonic_3_amplitude": [b"0.01"],
                         "unit": [b"arcmin"]})
    assert state.values["cos_offset"] == 0.25
    assert state.harmonics == (Harmonic("sin", 3, 0.01, 0.0),)
    assert state.unit == "arcmin"


@pytest.mark.parametrize(
    ("query", "message"),
    [
        ("?cos_offset=nan", "cos_offset must be finite"),
        ("?sin_phase_deg=inf", "sin_phase_deg must be finite"),
        ("?common_cos=1e999", "common_cos must be finite"),
        ("?cos_offset=abc", "cos_offset must be a number"),
        ("?cos_offset=", "cos_offset must be a number"),
        ("?cos_harmonic_1_amplitude=0.1", "must be an integer >= 2, got '1'"),
        ("?cos_harmonic_0_amplitude=0.1", "must be an integer >= 2"),
        ("?sin_harmonic_-3_amplitude=0.1", "must be an integer >= 2"),
        ("?sin_harmonic_2.5_amplitude=0.1", "must be an integer >= 2"),
        ("?sin_harmonic_21_amplitude=0.1", "must be at most 20"),
        ("?cos_harmonic_3_amplitude=0.1&cos_harmonic_03_amplitude=0.2", "given twice"),
        ("?cos_offset=0.1&cos_offset=0.2", "cos_offset is given twice"),
        ("?cos_harmonic_3_amplitude=nan", "cos_harmonic_3_amplitude must be finite"),
        ("?colour=red", "unknown query parameter 'colour'"),
        ("?unit=rad", "unit must be one of deg, arcmin, arcsec"),
        ("?brute_force=yes", "brute_force must be 0 or 1"),
    ],
)
def test_bad_query_parameters_are_refused_by_name(query: str, message: str) -> None:
    with pytest.raises(InputError) as info:
        parse_query(query)
    assert message in str(info.value)
    state, problems = restore_query(query)
    assert len(problems) == 1
    assert message in problems[0]
    assert isinstance(state, ExplorerState)


def test_restore_keeps_the_good_parameters() -> None:
    state, problems = restore_query("?cos_offset=nan&sin_offset=0.2&cos_harmonic_1_amplitude=1"
                                    "&sin_harmonic_4_amplitude=0.01")
    assert len(problems) == 2
    assert state.values["cos_offset"] == 0.0
    assert state.values["sin_offset"] == 0.2
    assert state.harmonics == (Harmonic("sin", 4, 0.01, 0.0),)


@pytest.mark.parametrize("value", [math.nan, math.inf, -math.inf, "nan", "-inf", "1e400", True,
                                   None, [1.0]])
def test_check_value_refuses_non_finite_and_non_numbers(value: object) -> None:
    with pytest.raises(InputError, match=r"^x must be"):
        check_value("x", value)


def test_check_value_accepts_numbers_and_text() -> None:
    assert check_value("x", " -2.5e-3 ") == -2.5e-3
    assert check_value("x", 3) == 3.0
    assert check_value("x", np.float64(0.5)) == 0.5


@pytest.mark.parametrize("order", [1, 0, -2, 2.5, "x", True])
def test_harmonic_order_below_2_or_not_an_integer_is_refused(order: object) -> None:
    with pytest.raises(InputError, match="order must be an integer >= 2"):
        Harmonic("cos", order, 0.1, 0.0)  # type: ignore[arg-type]


def test_harmonic_order_is_capped() -> None:
    assert Harmonic("sin", 20, 0.1).order == 20
    with pytest.raises(InputError, match="sin harmonic order must be at most 20"):
        Harmonic("sin", 21, 0.1)


def test_repeated_harmonic_order_in_one_channel_is_refused() -> None:
    state = ExplorerState()
    with pytest.raises(InputError, match="cos harmonic order 3 is given twice"):
        state.with_harmonics([Harmonic("cos", 3, 0.1), Harmonic("cos", 3, 0.2)])
    # the same order in the two channels is two different harmonics
    both = state.with_harmonics([Harmonic("sin", 3, 0.1), Harmonic("cos", 3, 0.2)])
    assert [h.channel for h in both.harmonics] == ["cos", "sin"]


def test_with_value_validates_and_names_the_field() -> None:
    state = ExplorerState().with_value("sin_phase_deg", "12.5")
    assert state.distortion().sin_phase == pytest.approx(math.radians(12.5), rel=1e-15)
    with pytest.raises(InputError, match="sin_amplitude must be finite"):
        state.with_value("sin_amplitude", math.inf)
    with pytest.raises(InputError, match="unknown field 'sin_phase'"):
        state.with_value("sin_phase", 1.0)
    with pytest.raises(InputError, match="unit must be one of"):
        ExplorerState(unit="rad")  # type: ignore[arg-type]


def test_from_distortion_refuses_a_batch() -> None:
    with pytest.raises(InputError, match="single Distortion"):
        ExplorerState.from_distortion(Distortion(cos_offset=[0.1, 0.2]))


def _run(argv: list[str], capsys: pytest.CaptureFixture[str]) -> dict[str, object]:
    capsys.readouterr()
    assert main([*argv, "--json"]) == 0
    return json.loads(capsys.readouterr().out)


@pytest.mark.parametrize("d", [FULL, Distortion(), Distortion(sin_offset=-0.3),
                               Distortion(cos_phase=-0.2, sin_harmonics={7: (-0.01, -1.0)})])
def test_the_command_line_is_equivalent(d: Distortion,
                                        capsys: pytest.CaptureFixture[str]) -> None:
    state = ExplorerState.from_distortion(d, unit="arcmin")
    args = shlex.split(state.command_line())
    assert args[:2] == ["quaderr", "error"]
    result = _run(args[1:], capsys)
    assert result["example"] is False  # never the documented example in disguise
    m = error_metrics(state.distortion())
    to_arcmin = 60 * 180 / math.pi
    for name in ("peak", "peak_to_peak", "rms", "dc"):
        assert result[name] == float(getattr(m, name)) * to_arcmin


def test_the_json_is_the_distortion_in_radians() -> None:
    state = ExplorerState.from_distortion(FULL)
    data = json.loads(state.distortion_json())
    assert data == state.distortion().describe()
    assert data["sin_harmonics"]["2"][1] == pytest.approx(math.radians(-35.0), rel=1e-15)
    assert set(DEFAULTS) - {"cos_phase_deg", "sin_phase_deg"} <= set(data)
