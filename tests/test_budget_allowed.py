"""Allowed tolerances are tight: within the target at t, above it at 1.01 t."""

from __future__ import annotations

import math

import pytest

from quaderr.budget import Tolerance, allowed_alone, allowed_scale, parse_spec, worst_case

SPEC = {
    "metric": "peak",
    "target_deg": 0.5,
    "nominal": {"cos_harmonic_2_amplitude": 0.001},
    "tolerances": {
        "cos_offset": {"uniform": [-0.004, 0.006]},
        "sin_amplitude": {"normal": 0.003},
        "sin_phase_deg": {"truncnormal": [0.1, 0.2]},
        "cos_harmonic_2_phase_deg": {"uniform": [-180, 180]},
    },
}


@pytest.mark.parametrize("key", ["cos_offset", "sin_amplitude", "sin_phase_deg"])
def test_alone_is_tight(key: str) -> None:
    spec = parse_spec(SPEC)
    t = allowed_alone(spec, key)
    assert t is not None
    assert t > 0
    target = spec.target

    def worst(half: float) -> float:
        return worst_case(spec.with_tolerances({key: Tolerance.symmetric(half)})).value

    assert worst(t) <= target
    assert worst(1.01 * t) > target


def test_alone_offset_has_the_closed_form() -> None:
    # a Cos offset alone gives peak asin(|x|) (the others at nominal: no distortion)
    spec = parse_spec({"metric": "peak", "target_deg": 0.5,
                       "tolerances": {"cos_offset": {"uniform": [-0.01, 0.01]}}})
    t = allowed_alone(spec, "cos_offset")
    assert t is not None
    exact = math.sin(math.radians(0.5))
    assert exact / 1.001 <= t <= exact


def test_full_circle_phase_is_unbounded() -> None:
    spec = parse_spec(SPEC)
    # a 0.001 harmonic alone cannot reach 0.5 deg at any phase: null
    assert allowed_alone(spec, "cos_harmonic_2_phase_deg") is None


def test_nominal_beyond_target_gives_zero() -> None:
    spec = parse_spec({"metric": "peak", "target_deg": 0.5, "nominal": {"cos_offset": 0.02},
                       "tolerances": {"sin_offset": {"uniform": [-0.01, 0.01]}}})
    assert allowed_alone(spec, "sin_offset") == 0.0
    assert allowed_scale(spec) == 0.0


def test_scale_all_is_tight() -> None:
    spec = parse_spec(SPEC)
    s = allowed_scale(spec)
    assert s is not None
    assert s > 0

    def worst(factor: float) -> float:
        scaled = {k: spec.tolerances[k].scaled(factor) for k in spec.keys}
        return worst_case(spec.with_tolerances(scaled)).value

    assert worst(s) <= spec.target
    assert worst(1.01 * s) > spec.target
