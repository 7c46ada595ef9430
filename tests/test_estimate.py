"""Estimators: recovery of known truth, honest uncertainties (3-sigma coverage), bad input."""

from __future__ import annotations

import warnings

import numpy as np
import pytest

from quaderr import Distortion, QuaderrWarning, angle_error, wrap
from quaderr.sensor.ellipse import fit_ellipse
from quaderr.sensor.error_fit import fit_error
from quaderr.sensor.harmonic import fit_harmonic
from quaderr.sensor.lstsq import distortion_from_laurent, parameter_vector

N_SEEDS = 200  # the issue asks for >= 200 seeds
N_SAMPLES = 1000  # small recordings keep 200 fits fast
SIGMA = 1e-3  # per-channel noise, close to the RM44's 7e-4


def _population(rng: np.random.Generator, harmonics: bool) -> Distortion:
    kw = dict(
        cos_offset=rng.uniform(-0.02, 0.02),
        sin_offset=rng.uniform(-0.02, 0.02),
        cos_amplitude=rng.uniform(0.97, 1.03),
        sin_amplitude=rng.uniform(0.97, 1.03),
        cos_phase=rng.uniform(-0.03, 0.03),
        sin_phase=rng.uniform(-0.03, 0.03),
    )
    if harmonics:
        kw["cos_harmonics"] = {k: (rng.uniform(0.002, 0.006), rng.uniform(-np.pi, np.pi))
                               for k in (2, 3)}
        kw["sin_harmonics"] = {k: (rng.uniform(0.002, 0.006), rng.uniform(-np.pi, np.pi))
                               for k in (2, 3)}
    return Distortion(**kw)


def _normalised(d: Distortion) -> tuple[Distortion, float]:
    """The truth in the estimators' convention (arg gamma_1 = 0) and its angle offset."""
    gamma = d.laurent_coefficients()
    order = d.max_order
    g = {k - order: complex(gamma[k]) for k in range(gamma.size)}
    offset = float(np.angle(g[1]))
    return distortion_from_laurent({k: v * np.exp(-1j * k * offset) for k, v in g.items()}), offset


def _record(d: Distortion, rng: np.random.Generator, n: int = N_SAMPLES):
    theta = rng.uniform(0, 2 * np.pi, n)
    s, c = d.signals(theta)
    return theta, s + SIGMA * rng.standard_normal(n), c + SIGMA * rng.standard_normal(n)


def _z_scores(fit, truth: Distortion, extra: dict[str, float], skip=()) -> dict[str, float]:
    names, true_values = parameter_vector(truth)
    true = dict(zip(names, true_values, strict=True))
    true.update(extra)
    est = fit.values()
    out = {}
    for name in fit.parameter_names:
        if name in skip:
            continue
        diff = est[name] - true[name]
        if name.endswith("phase") or name == "reference_offset":
            diff = float(wrap(diff))
        out[name] = diff / fit.stderr[name]
    return out


def _coverage(z: dict[str, list[float]]) -> dict[str, float]:
    return {name: float(np.mean(np.abs(v) <= 3.0)) for name, v in z.items()}


def test_harmonic_fit_uncertainties_are_honest_over_200_seeds():
    z: dict[str, list[float]] = {}
    for seed in range(N_SEEDS):
        rng = np.random.default_rng(seed)
        truth = _population(rng, harmonics=True)
        theta, s, c = _record(truth, rng)
        norm, offset = _normalised(truth)
        fit = fit_harmonic(s, c, theta, harmonics=3)
        for name, value in _z_scores(fit, norm, {"reference_offset": offset}).items():
            z.setdefault(name, []).append(value)
    coverage = _coverage(z)
    assert len(coverage) == 6 + 8 + 1
    # 3-sigma covers 99.7 % of a Gaussian; the bar is 95 % for every parameter.
    assert min(coverage.values()) >= 0.95, coverage
    # and the errors are not inflated: the z-scores have about unit spread
    spread = {name: float(np.std(v)) for name, v in z.items()}
    assert all(0.8 < s < 1.25 for s in spread.values()), spread


def test_ellipse_fit_uncertainties_are_honest_over_200_seeds():
    z: dict[str, list[float]] = {}
    for seed in range(N_SEEDS):
        rng = np.random.default_rng(10_000 + seed)
        truth = _population(rng, harmonics=False)
        _, s, c = _record(truth, rng)
        norm, _ = _normalised(truth)
        fit = fit_ellipse(s, c)
        for name, value in _z_scores(fit, norm, {}).items():
            z.setdefault(name, []).append(value)
    coverage = _coverage(z)
    assert min(coverage.values()) >= 0.95, coverage
    spread = {name: float(np.std(v)) for name, v in z.items()}
    assert all(0.8 < s < 1.25 for s in spread.values()), spread


def test_error_fit_uncertainties_are_honest_over_200_seeds():
    z: dict[str, list[float]] = {}
    for seed in range(N_SEEDS):
        rng = np.random.default_rng(20_000 + seed)
        truth = _population(rng, harmonics=False)
        theta = rng.uniform(0, 2 * np.pi, N_SAMPLES)
        error = angle_error(theta, truth) + 1e-3 * rng.standard_normal(N_SAMPLES)
        norm, offset = _normalised(truth)
        scale = 1.0 / float(norm.cos_amplitude)
        norm = norm.replace(cos_offset=norm.cos_offset * scale,
                            sin_offset=norm.sin_offset * scale,
                            cos_amplitude=1.0, sin_amplitude=norm.sin_amplitude * scale)
        fit = fit_error(error, theta, harmonics=2)
        # cos_amplitude is fixed to 1 by the normalisation (standard error 0)
        scores = _z_scores(fit, norm, {"reference_offset": offset}, skip=("cos_amplitude",))
        for name, value in scores.items():
            z.setdefault(name, []).append(value)
    coverage = _coverage(z)
    assert min(coverage.values()) >= 0.95, coverage
    # Coverage alone would pass standard errors 1.5x too small (3 of them still cover 2 true
    # sigma: 95.4 %).  The z-scores must have unit spread: the std of 200 unit normals scatters
    # by 1/sqrt(400) = 0.05, so (0.8, 1.25) is 4 of those; measured 0.94 .. 1.01.  Their mean
    # scatters by 1/sqrt(200) = 0.07; |mean| < 0.3 is 4 of those (measured at most 0.15).
    spread = {name: float(np.std(v)) for name, v in z.items()}
    assert all(0.8 < s < 1.25 for s in spread.values()), spread
    bias = {name: float(np.mean(v)) for name, v in z.items()}
    assert all(abs(b) < 0.3 for b in bias.values()), bias


def test_harmonic_fit_detects_direction_offset_and_order():
    rng = np.random.default_rng(7)
    truth = Distortion(cos_offset=0.01, sin_offset=-0.005, sin_amplitude=1.02,
                       cos_harmonics={3: (0.004, 0.3)}, sin_harmonics={2: (0.003, -1.0)})
    theta, s, c = _record(truth, rng, n=4000)
    _norm, offset = _normalised(truth)
    fit = fit_harmonic(s, c, -(theta + offset) + 0.4)  # reversed reference with a zero shift
    assert fit.direction == -1
    assert fit.harmonics == 3, fit.bic
    assert "BIC" in fit.criterion
    true_theta = norm_theta = theta + offset
    assert np.allclose(wrap(fit.true_angle(-(theta + offset) + 0.4) - norm_theta), 0,
                       atol=5 * fit.stderr["reference_offset"])
    # the fitted model reproduces the signals to the noise level
    s_fit, _c_fit = fit.distortion.signals(fit.true_angle(-(true_theta) + 0.4))
    assert np.std(s - s_fit) < 1.1 * SIGMA
    assert abs(fit.noise_rms / SIGMA - 1) < 0.05


def test_ellipse_fit_reports_what_it_cannot_determine():
    rng = np.random.default_rng(1)
    _, s, c = _record(Distortion(cos_offset=0.1, sin_amplitude=0.5), rng)
    fit = fit_ellipse(s, c)
    assert {"common_phase", "absolute_scale"} <= set(fit.undetermined)
    # 1000 random angles leave gaps of about 2 pi ln(N)/N = 0.04 rad
    assert fit.arc_coverage == pytest.approx(2 * np.pi, abs=0.1)
    assert fit.values()["amplitude_ratio"] == pytest.approx(0.5, abs=5 * fit.stderr[
        "amplitude_ratio"])
    assert fit.residuals.shape == (N_SAMPLES,)


def test_partial_arc_warns_and_reports_the_arc():
    rng = np.random.default_rng(2)
    theta = rng.uniform(0, np.pi, 2000)  # half a turn
    s, c = Distortion(cos_offset=0.01).signals(theta)
    s = s + SIGMA * rng.standard_normal(theta.size)
    c = c + SIGMA * rng.standard_normal(theta.size)
    with pytest.warns(QuaderrWarning, match="covers only"):
        fit = fit_ellipse(s, c)
    assert fit.arc_coverage == pytest.approx(np.pi, abs=0.05)
    assert any("covers only" in w for w in fit.warnings)
    with pytest.warns(QuaderrWarning, match="covers only"):
        fit_harmonic(s, c, theta, harmonics=1)


@pytest.mark.parametrize(
    ("sin", "cos", "match"),
    [
        (np.zeros(100), np.zeros(100), "degenerate"),
        (np.linspace(-1, 1, 100), np.linspace(-1, 1, 100), "degenerate"),
        (np.linspace(-1, 1, 100), 2 * np.linspace(-1, 1, 100) + 0.1, "degenerate"),
    ],
)
def test_degenerate_ellipse_raises(sin, cos, match):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", QuaderrWarning)
        with pytest.raises(ValueError, match=match):
            fit_ellipse(sin, cos)


@pytest.mark.parametrize(
    ("call", "match"),
    [
        (lambda: fit_ellipse(np.ones(10), np.ones(10)), "at least 16"),
        (lambda: fit_ellipse(np.ones(20), np.ones(21)), "equal lengths"),
        (lambda: fit_ellipse(np.full(20, np.nan), np.ones(20)), "sin must be finite"),
        (lambda: fit_harmonic(np.ones(20), np.ones(20), np.ones(20), harmonics=0), "harmonics"),
        (lambda: fit_error(np.ones(20), np.ones(20), harmonics="x"), "harmonics"),
    ],
)
def test_bad_input_names_the_argument(call, match):
    with pytest.raises(ValueError, match=match):
        call()


def test_error_fit_lists_confounded_causes_and_recovers_offsets():
    rng = np.random.default_rng(3)
    truth = Distortion(cos_offset=0.02, sin_offset=-0.01, sin_amplitude=1.01)
    theta = np.sort(rng.uniform(0, 2 * np.pi, 3000))
    error = angle_error(theta, truth) + 5e-4 * rng.standard_normal(theta.size)
    fit = fit_error(error, theta, harmonics=3)
    assert len(fit.confounded) == 3
    assert "offsets" in fit.confounded[0]
    assert fit.distortion.cos_offset == pytest.approx(0.02, abs=5 * fit.stderr["cos_offset"])
    assert fit.distortion.sin_offset == pytest.approx(-0.01, abs=5 * fit.stderr["sin_offset"])
    assert fit.noise_rms == pytest.approx(5e-4, rel=0.1)


@pytest.mark.parametrize(
    "case", ["constant sin", "sin equals cos", "random reference", "reference in wrong unit"]
)
def test_harmonic_fit_refuses_signals_that_do_not_follow_the_reference(case):
    rng = np.random.default_rng(4)
    theta = np.linspace(0, 2 * np.pi, 1000, endpoint=False)
    s, c = Distortion().signals(theta)
    s = s + SIGMA * rng.standard_normal(theta.size)
    c = c + SIGMA * rng.standard_normal(theta.size)
    reference = theta
    if case == "constant sin":
        s = np.full(theta.size, 0.3)
    elif case == "sin equals cos":
        s = c
    elif case == "random reference":
        reference = rng.uniform(0, 2 * np.pi, theta.size)
    else:  # degrees read as radians
        reference = np.degrees(theta)
    with pytest.raises(ValueError, match="do not follow the reference"):
        fit_harmonic(s, c, reference)


def test_error_fit_on_a_partial_arc_is_a_clear_error_or_a_warning():
    rng = np.random.default_rng(5)
    arc = np.linspace(0, np.radians(30), 300)
    error = 1e-3 * np.sin(2 * arc) + 1e-4 * rng.standard_normal(arc.size)
    with pytest.warns(QuaderrWarning, match="covers only"):
        fit = fit_error(error, arc)  # auto order stops where the design is still regular
    assert 1 <= fit.harmonics <= 2
    with pytest.raises(ValueError, match="reference covers too little of a turn"):
        fit_error(error, np.zeros(arc.size))


@pytest.mark.parametrize("order", [1, 2, 6])
def test_batched_parameter_map_equals_the_distortion_route(order: int) -> None:
    # _params_of_coefs (all rows at once) against Distortion.from_laurent row by row.
    from quaderr.sensor.harmonic import _laurent_from_coefs, _params_of_coefs
    from quaderr.sensor.lstsq import distortion_from_laurent, distortion_vector

    rng = np.random.default_rng(order)
    p = 2 * order + 1
    rows = 0.05 * rng.standard_normal((9, 2 * p))
    rows[:, 2] += 1.0  # Sin ~ sin t
    rows[:, p + 1] += 1.0  # Cos ~ cos t
    fast = _params_of_coefs(rows, order)
    for row, got in zip(rows, fast, strict=True):
        g = _laurent_from_coefs(row[:p], row[p:], order)
        offset = float(np.angle(g[1]))
        d = distortion_from_laurent({k: v * np.exp(-1j * k * offset) for k, v in g.items()})
        expected = np.append(distortion_vector(d, list(range(2, order + 1))), offset)
        np.testing.assert_allclose(got, expected, rtol=1e-13, atol=1e-15)
def test_ill_conditioning_warning_names_the_order():
    # 120 deg of a turn with K = 4: condition number ~6e8, above the 1e8 warning level
    rng = np.random.default_rng(0)
    theta = np.linspace(0, np.radians(120), 2000)
    s, c = Distortion(cos_harmonics={3: (0.004, 0.3)}).signals(theta)
    s = s + 1e-4 * rng.standard_normal(theta.size)
    c = c + 1e-4 * rng.standard_normal(theta.size)
    with pytest.warns(QuaderrWarning) as record:
        fit_harmonic(s, c, theta, harmonics=4)
    messages = [str(w.message) for w in record if "ill-conditioned" in str(w.message)]
    assert messages
    assert "too little of a turn for K = 4" in messages[0]
    assert "{order}" not in messages[0]
