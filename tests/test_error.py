"""angle_error and exact_error: definitions, shapes, chunking, invariances, first-order laws."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from quaderr import Distortion, angle_error, exact_error, wrap
from quaderr.model import error
from quaderr.model.error import CHUNK

DEG = 180 / np.pi


def test_ideal_sensor_has_no_error() -> None:
    theta = np.linspace(-10, 10, 1001)
    assert np.max(np.abs(angle_error(theta, Distortion()))) < 1e-15
    assert np.max(np.abs(exact_error(theta, Distortion()))) < 1e-15


def test_angle_error_is_the_definition() -> None:
    d = Distortion(cos_offset=0.3, sin_amplitude=-0.8, sin_phase=0.4, cos_harmonics={2: (0.2, 1)})
    theta = np.linspace(-20, 20, 4001)
    sin, cos = d.signals(theta)
    naive = np.angle(np.exp(1j * (np.arctan2(sin, cos) - theta)))
    np.testing.assert_allclose(angle_error(theta, d), naive, atol=1e-13)


def test_wrap_range_includes_pi_not_minus_pi() -> None:
    assert wrap(-np.pi) == np.pi
    assert wrap(np.pi) == np.pi
    assert wrap(3 * np.pi) == pytest.approx(np.pi)
    # A0 = 2 reaches the negative real axis at theta = pi: eps = -pi must appear as +pi.
    value = angle_error(np.pi, Distortion(cos_offset=-2.0, sin_offset=0.0))
    assert -np.pi < float(value) <= np.pi


def test_chunked_evaluation_matches_unchunked(monkeypatch: pytest.MonkeyPatch) -> None:
    d = Distortion(cos_offset=0.2, sin_phase=0.3, sin_harmonics={3: (0.1, 0.2)})
    theta = np.linspace(0, 50, 3 * CHUNK + 17)
    full = angle_error(theta, d)
    monkeypatch.setattr(error, "CHUNK", 1000)
    np.testing.assert_array_equal(angle_error(theta, d), full)
    np.testing.assert_allclose(exact_error(theta, d), full, atol=1e-13)


def test_batch_shapes() -> None:
    d = Distortion(sin_amplitude=np.linspace(0.5, 1.5, 4), cos_offset=np.array([[0.0], [0.2]]))
    theta = np.linspace(0, 6, 7)
    for fn in (angle_error, exact_error):
        out = fn(theta, d)
        assert out.shape == (2, 4, 7)
        np.testing.assert_allclose(out[1, 2], fn(theta, d[1, 2]), atol=1e-15)
        assert fn(0.7, d).shape == (2, 4)
    rows = np.random.default_rng(0).uniform(0, 6, (2, 4, 5))
    np.testing.assert_allclose(
        exact_error(rows, d)[0, 3], exact_error(rows[0, 3], d[0, 3]), atol=1e-15
    )


def test_bad_arguments() -> None:
    with pytest.raises(ValueError, match="theta must be finite, got inf"):
        angle_error([0.0, np.inf], Distortion())
    with pytest.raises(ValueError, match="theta must be finite"):
        exact_error(np.nan, Distortion())
    with pytest.raises(TypeError, match="d must be a Distortion"):
        angle_error(0.0, {"cos_offset": 1})  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="identically zero"):
        exact_error(0.0, Distortion(cos_amplitude=0.0, sin_amplitude=0.0))


def test_curve_through_origin_jumps_by_pi() -> None:
    # A0 = A1: Cos = 1 + cos(theta) vanishes with Sin at theta = pi; eps jumps by pi there.
    d = Distortion(cos_offset=1.0)
    before, after = exact_error(np.array([np.pi - 1e-6, np.pi + 1e-6]), d)
    assert abs(abs(after - before) - np.pi) < 1e-5


distortions = st.builds(
    Distortion,
    cos_offset=st.floats(-2, 2),
    sin_offset=st.floats(-2, 2),
    cos_amplitude=st.floats(0.1, 2),
    sin_amplitude=st.floats(-2, 2).filter(lambda v: abs(v) > 0.05),
    cos_phase=st.floats(-3, 3),
    sin_phase=st.floats(-3, 3),
    common_cos=st.floats(-0.5, 0.5),
    common_sin=st.floats(-0.5, 0.5),
    sin_harmonics=st.fixed_dictionaries({2: st.tuples(st.floats(0, 0.3), st.floats(-3, 3))}),
)
THETA = np.linspace(0.01, 2 * np.pi, 257)


def _far_from_origin(d: Distortion, theta: np.ndarray) -> np.ndarray:
    sin, cos = d.signals(theta)
    return np.hypot(sin, cos) > 1e-2


@given(distortions, st.floats(0.01, 100))
def test_scaling_both_signals_leaves_error_unchanged(d: Distortion, scale: float) -> None:
    scaled = d.replace(
        cos_offset=scale * d.cos_offset, sin_offset=scale * d.sin_offset,
        cos_amplitude=scale * d.cos_amplitude, sin_amplitude=scale * d.sin_amplitude,
        common_cos=scale * d.common_cos, common_sin=scale * d.common_sin,
        sin_harmonics={k: (scale * a, p) for k, (a, p) in d.sin_harmonics.items()},
    )
    far = _far_from_origin(d, THETA)
    diff = wrap(exact_error(THETA, scaled) - exact_error(THETA, d))
    assert np.max(np.abs(diff[far])) < 1e-9


@given(distortions)
def test_mirroring_theta_mirrors_the_error(d: Distortion) -> None:
    # Sin(-t) with the mirrored distortion: B0 -> -B0, phi_s -> -phi_s, phi_c -> -phi_c,
    # harmonics b_k sin(k t + beta) -> phase -beta; then
    # eps'(t) = -eps(-t).
    # The common signals are excluded: Delta cos t (or Delta sin t) added to *both* channels
    # is not mapped onto itself by the mirror.
    d = d.replace(common_cos=0.0, common_sin=0.0)
    mirrored = d.replace(
        sin_offset=-d.sin_offset, sin_phase=-d.sin_phase, cos_phase=-d.cos_phase,
        sin_harmonics={k: (a, -p) for k, (a, p) in d.sin_harmonics.items()},
    )
    far = _far_from_origin(d, -THETA)
    diff = wrap(exact_error(THETA, mirrored) + exact_error(-THETA, d))
    assert np.max(np.abs(diff[far])) < 1e-9


@given(distortions, st.floats(-np.pi, np.pi))
def test_common_phase_shifts_the_error(d: Distortion, shift: float) -> None:
    # Rotating the signal plane by `shift` (z -> z e^{i shift}) adds `shift` to the error.
    gamma = d.laurent_coefficients() * np.exp(1j * shift)
    theta = THETA
    order = d.max_order
    z = sum(gamma[j] * np.exp(1j * (j - order) * theta) for j in range(2 * order + 1))
    rotated = np.angle(z * np.exp(-1j * theta))
    far = _far_from_origin(d, theta)
    diff = wrap(rotated - exact_error(theta, d) - shift)
    assert np.max(np.abs(diff[far])) < 1e-9


@given(distortions)
def test_error_is_periodic(d: Distortion) -> None:
    far = _far_from_origin(d, THETA)
    diff = wrap(exact_error(THETA + 2 * np.pi, d) - exact_error(THETA, d))
    assert np.max(np.abs(diff[far])) < 1e-9


@pytest.mark.parametrize(
    ("field", "law"),
    [
        ("cos_offset", lambda t, x: -x * np.sin(t)),
        ("sin_offset", lambda t, x: x * np.cos(t)),
        ("sin_amplitude", lambda t, x: (x / 2) * np.sin(2 * t)),
        ("sin_phase", lambda t, x: x / 2 + (x / 2) * np.cos(2 * t)),
        ("cos_phase", lambda t, x: x / 2 - (x / 2) * np.cos(2 * t)),
    ],
)
def test_first_order_laws(field: str, law: object) -> None:
    # theory.md 5: eps = B0 cos t - A0 sin t + ((B1 - A1)/2) sin 2t + (phi_s + phi_c)/2
    #                    + ((phi_s - phi_c)/2) cos 2t + O(delta^2)
    theta = np.linspace(0, 2 * np.pi, 721)
    ratios = []
    for delta in (1e-2, 1e-3, 1e-4):
        value = 1.0 + delta if field == "sin_amplitude" else delta
        d = Distortion(**{field: value})
        residual = np.max(np.abs(exact_error(theta, d) - law(theta, delta)))  # type: ignore[operator]
        ratios.append(residual / delta**2)
    # O(delta^2): the ratio is bounded and settles to a constant.
    assert max(ratios) < 1.0
    assert ratios[-1] == pytest.approx(ratios[-2], rel=0.05)


@pytest.mark.parametrize("scale", [3.2, 100.0, 1e6])
def test_half_angle_sincos_matches_numpy(scale: float) -> None:
    theta = np.random.default_rng(1).uniform(-scale, scale, 200_000)
    theta[:6] = [np.pi, -np.pi, np.pi / 2, 0.0, np.nextafter(np.pi, 0), 3 * np.pi]
    cos, sin = error.sincos(theta)
    assert np.max(np.abs(cos - np.cos(theta))) <= 2.3e-16
    assert np.max(np.abs(sin - np.sin(theta))) <= 2.3e-16


def _root_sum_reference(theta: np.ndarray, d: Distortion) -> np.ndarray:
    """theory.md 3.3 term by term: K_c - m theta + sum_j s_j arg(1 - rho_j e^{-i theta})."""
    from quaderr.model.theory import factorize

    fac = factorize(d)
    total = fac.constant - fac.winding * theta
    for r, inside, outside in zip(fac.roots, fac.inside, fac.outside, strict=True):
        if inside:
            total = total + np.angle(1 - r * np.exp(-1j * theta))
        elif outside:
            total = total - np.angle(1 - np.conj(1 / r) * np.exp(-1j * theta))
    return wrap(total)


@pytest.mark.parametrize(
    "d",
    [
        Distortion(cos_offset=0.01, sin_offset=-0.02, sin_amplitude=1.02, sin_phase=0.01,
                   common_cos=0.01),
        Distortion(cos_offset=1.7, sin_offset=0.4),  # origin outside: winding 1
        Distortion(sin_amplitude=-1.0),  # reversed: winding 2
        Distortion(sin_amplitude=-0.7, cos_offset=0.2, common_sin=0.1),
        Distortion(cos_amplitude=0.3, sin_amplitude=1.9, cos_phase=2.0),
        Distortion(),
    ],
)
def test_product_kernel_equals_the_sum_of_root_arguments(d: Distortion) -> None:
    # The fast kernels (one polynomial in tan(theta/2), one arctan2) against the formula summed
    # term by term with np.angle and complex exponentials; rounding only (1e-13 rad).
    theta = np.concatenate([np.linspace(-40, 40, 20001), [np.pi, -np.pi, 0.0]])
    sin, cos = d.signals(theta)
    far = np.hypot(sin, cos) > 1e-3
    reference = _root_sum_reference(theta, d)
    for fn in (exact_error, angle_error):
        out = fn(theta, d)
        assert np.all((out > -np.pi) & (out <= np.pi))
        assert np.max(np.abs(wrap(out - reference))[far]) < 1e-12
    batch = Distortion(cos_offset=np.array([0.01, 1.7]), sin_amplitude=np.array([1.0, -1.0]))
    rows = exact_error(theta[:500], batch)
    for i in range(2):
        np.testing.assert_allclose(rows[i], exact_error(theta[:500], batch[i]), atol=1e-15)
