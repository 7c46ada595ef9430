"""The Distortion value object: validation, batches and the forward model."""

from __future__ import annotations

import math
from dataclasses import fields

import numpy as np
import pytest

from quaderr import Distortion
from quaderr._errors import InputError
from quaderr.model.distortion import SCALAR_FIELDS


def test_defaults_are_the_ideal_sensor() -> None:
    theta = np.linspace(0, 2 * np.pi, 9)
    sin, cos = Distortion().signals(theta)
    np.testing.assert_allclose(sin, np.sin(theta), atol=1e-15)
    np.testing.assert_allclose(cos, np.cos(theta), atol=1e-15)


def test_signal_model_terms_as_written() -> None:
    d = Distortion(
        cos_offset=0.1, sin_offset=-0.2, cos_amplitude=1.1, sin_amplitude=0.9, cos_phase=0.05,
        sin_phase=-0.03, common_cos=0.02, common_sin=-0.04,
        cos_harmonics={3: (0.01, 0.3)}, sin_harmonics={2: (0.02, np.pi / 2)},
    )
    t = np.linspace(-3, 3, 11)
    sin, cos = d.signals(t)
    expected_sin = (
        -0.2 + 0.9 * np.sin(t - 0.03) + 0.02 * np.cos(t) - 0.04 * np.sin(t)
        + 0.02 * np.cos(2 * t)  # sin(2t + pi/2) = cos(2t): the example
    )
    expected_cos = (
        0.1 + 1.1 * np.cos(t + 0.05) + 0.02 * np.cos(t) - 0.04 * np.sin(t)
        + 0.01 * np.cos(3 * t + 0.3)
    )
    np.testing.assert_allclose(sin, expected_sin, atol=1e-15)
    np.testing.assert_allclose(cos, expected_cos, atol=1e-15)


def test_laurent_coefficients_reproduce_signals() -> None:
    d = Distortion(
        cos_offset=0.1, sin_offset=-0.2, sin_amplitude=0.7, cos_phase=0.2, sin_phase=-0.4,
        common_cos=0.3, common_sin=-0.1, cos_harmonics={2: (0.1, 0.5)},
        sin_harmonics={4: (0.05, -1.0)},
    )
    gamma = d.laurent_coefficients()
    order = d.max_order
    t = np.linspace(0, 7, 13)
    z = sum(gamma[j] * np.exp(1j * (j - order) * t) for j in range(2 * order + 1))
    sin, cos = d.signals(t)
    np.testing.assert_allclose(z.real, cos, atol=1e-15)
    np.testing.assert_allclose(z.imag, sin, atol=1e-15)


def test_batches_broadcast_and_index() -> None:
    d = Distortion(sin_amplitude=np.array([1.0, 1.1, 1.2]), cos_offset=np.array([[0.0], [0.1]]))
    assert d.batch_shape == (2, 3)
    sin, cos = d.signals(np.linspace(0, 1, 5))
    assert sin.shape == cos.shape == (2, 3, 5)
    member = d[1, 2]
    assert member.batch_shape == ()
    assert member.sin_amplitude == 1.2
    assert member.cos_offset == 0.1
    # the member's signals are that row of the batch's, and the model written out by hand
    t = np.linspace(0, 1, 5)
    member_sin, member_cos = member.signals(t)
    np.testing.assert_array_equal(member_sin, sin[1, 2])
    np.testing.assert_array_equal(member_cos, cos[1, 2])
    np.testing.assert_allclose(member_cos, 0.1 + np.cos(t), atol=1e-15)
    np.testing.assert_allclose(member_sin, 1.2 * np.sin(t), atol=1e-15)
    per_row = d.signals(np.zeros((2, 3, 4)))
    assert per_row[0].shape == (2, 3, 4)
    assert d.signals(0.5)[0].shape == (2, 3)


def test_replace_and_equality() -> None:
    d = Distortion(cos_offset=0.1)
    assert d.replace(cos_offset=0.1) == d
    assert d.replace(sin_offset=0.2) != d
    with pytest.raises(TypeError, match="unknown Distortion field"):
        d.replace(cos_offst=1.0)


@pytest.mark.parametrize(
    ("kwargs", "error", "pattern"),
    [
        ({"cos_offset": math.nan}, ValueError, "cos_offset must be finite, got nan"),
        ({"sin_phase": np.array([0.0, np.inf])}, ValueError, "sin_phase must be finite"),
        ({"sin_amplitude": "1"}, TypeError, "sin_amplitude must be a real number"),
        ({"common_cos": True}, TypeError, "common_cos"),
        ({"cos_harmonics": {1: (0.1, 0.0)}}, ValueError, "order must be an integer >= 2, got 1"),
        ({"sin_harmonics": {2.5: (0.1, 0.0)}}, TypeError, "got 2.5"),
        ({"sin_harmonics": {2: 0.1}}, TypeError, r"sin_harmonics\[2\] must be a pair"),
        ({"cos_harmonics": {3: (math.nan, 0.0)}}, ValueError, r"cos_harmonics\[3\] amplitude"),
        ({"cos_harmonics": [(2, 0.1)]}, TypeError, "must be a mapping"),
        (
            {"cos_offset": np.zeros(3), "sin_offset": np.zeros(4)},
            ValueError,
            "must broadcast to one batch shape",
        ),
    ],
)
def test_bad_fields_are_named(kwargs: dict, error: type[Exception], pattern: str) -> None:
    with pytest.raises(error, match=pattern):
        Distortion(**kwargs)


def test_bad_theta() -> None:
    d = Distortion()
    with pytest.raises(ValueError, match="theta must be finite, got nan"):
        d.signals([0.0, np.nan])
    with pytest.raises(TypeError, match="theta must be real"):
        d.signals(np.array([1j]))
    batch = Distortion(cos_offset=np.zeros(3))
    with pytest.raises(ValueError, match="does not broadcast"):
        batch.signals(np.zeros((4, 5)))


def test_fields_are_read_only() -> None:
    d = Distortion(cos_offset=np.array([0.0, 1.0]))
    with pytest.raises(ValueError, match="read-only"):
        d.cos_offset[0] = 5.0  # type: ignore[index]
    with pytest.raises(AttributeError):
        d.cos_offset = 1.0  # type: ignore[misc]


def test_from_laurent_inverts_laurent_coefficients() -> None:
    d = Distortion(
        cos_offset=0.1, sin_offset=-0.2, cos_amplitude=1.1, sin_amplitude=0.7, cos_phase=0.3,
        sin_phase=-0.5, cos_harmonics={3: (0.05, 1.0)}, sin_harmonics={2: (0.02, -2.0)},
    )
    gamma = d.laurent_coefficients()
    for given in (gamma, {k - 3: g for k, g in enumerate(gamma)}):
        back = Distortion.from_laurent(given)
        np.testing.assert_allclose(back.laurent_coefficients(), gamma, atol=1e-15)
    with pytest.raises(ValueError, match="odd length"):
        Distortion.from_laurent(np.zeros(4))


def test_from_laurent_fields_equal_the_validated_constructor_and_refuse_non_finite() -> None:
    gamma = np.array([0.01 + 0.02j, 0.0, 0.1 - 0.05j, 0.02 + 0.01j, 1.0 + 0.1j, 0.0, 0.03j])
    back = Distortion.from_laurent(gamma)
    again = Distortion(**{f.name: getattr(back, f.name) for f in fields(back)})
    assert back == again
    assert back.batch_shape == again.batch_shape == ()
    assert list(back.cos_harmonics) == [2, 3]
    assert back.max_order == 3
    for name in ("cos_offset", "cos_amplitude", "sin_phase"):
        assert type(getattr(back, name)) is float
    for bad in (np.nan, np.inf):
        broken = gamma.copy()
        broken[5] = bad
        with pytest.raises(InputError, match="finite"):
            Distortion.from_laurent(broken)


def test_single_laurent_coefficients_equal_the_batch_formula() -> None:
    d = Distortion(
        cos_offset=0.1, sin_offset=-0.2, cos_amplitude=1.1, sin_amplitude=0.7, cos_phase=0.3,
        sin_phase=-0.5, common_cos=0.01, common_sin=-0.02, cos_harmonics={3: (0.05, 1.0)},
        sin_harmonics={2: (0.02, -2.0), 3: (0.01, 0.5)},
    )
    batch = Distortion(**{f.name: (np.array([getattr(d, f.name)]) if f.name in SCALAR_FIELDS
                                   else {k: (np.array([a]), np.array([p]))
                                         for k, (a, p) in getattr(d, f.name).items()})
                          for f in fields(d)})
    np.testing.assert_allclose(d.laurent_coefficients(), batch.laurent_coefficients()[0],
                               rtol=0, atol=1e-16)
