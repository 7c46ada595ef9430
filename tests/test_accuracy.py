"""Cross-checks of independent methods on 10^4 random distortions plus the degenerate cases.

* exact_error (roots) against angle_error (atan2): 1e-10 deg.
* error_spectrum (power sums + jumps) against a jump-aware brute-force FFT: 1e-10 deg for the
  DC and the first 40 harmonics.
"""

from __future__ import annotations

import numpy as np
import pytest

from population import DEGENERATE
from quaderr import Distortion, angle_error, error_spectrum, exact_error, theory, wrap
from reference import converged_reference_spectrum, jump_aware_fft

DEG = 180 / np.pi
TOL_DEG = 1e-10


def test_population_covers_every_winding_class(population: Distortion) -> None:
    counts = np.bincount(theory.winding_class(population), minlength=3)
    assert counts.size == 3
    assert np.all(counts >= 500), counts
    assert population.max_order == 3


def test_exact_error_matches_atan2_on_population(population: Distortion) -> None:
    rng = np.random.default_rng(7)
    theta = rng.uniform(-4 * np.pi, 4 * np.pi, (population.batch_shape[0], 32))
    brute = angle_error(theta, population)
    closed = exact_error(theta, population)
    deviation = np.abs(wrap(closed - brute)) * DEG
    # A curve passing within 1e-3 of the origin loses digits in atan2 itself (the relative
    # rounding of w = z e^{-i theta} becomes eps/|w|); those samples get a looser bound.
    sin, cos = population.signals(theta)
    near_origin = np.hypot(sin, cos) < 1e-3
    assert np.max(deviation[~near_origin]) < TOL_DEG
    assert np.all(deviation[near_origin] < 1e-6)
    # both lie in (-pi, pi]
    for eps in (brute, closed):
        assert np.all(eps > -np.pi)
        assert np.all(eps <= np.pi)


def test_spectrum_matches_jump_aware_fft_on_population(population: Distortion) -> None:
    spectrum = error_spectrum(population, 40)
    dc, harmonics = converged_reference_spectrum(population, 40)
    assert np.max(np.abs(spectrum.dc - dc)) * DEG < TOL_DEG
    assert np.max(np.abs(spectrum.harmonics - harmonics)) * DEG < TOL_DEG


@pytest.mark.parametrize("name", sorted(DEGENERATE))
def test_degenerate_cases(name: str) -> None:
    d = DEGENERATE[name]
    spectrum = error_spectrum(d, 40)
    dc, harmonics = jump_aware_fft(d, 40, n_samples=2**16)
    assert abs(float(spectrum.dc) - dc) * DEG < TOL_DEG
    assert np.max(np.abs(spectrum.harmonics - harmonics)) * DEG < TOL_DEG
    theta = np.linspace(0.001, 2 * np.pi, 2001)
    deviation = np.abs(wrap(exact_error(theta, d) - angle_error(theta, d))) * DEG
    sin, cos = d.signals(theta)
    # Through-origin cases: atan2 near the zero loses digits (see above).
    far = np.hypot(sin, cos) > 1e-3
    assert np.max(deviation[far]) < TOL_DEG


def test_classes_of_named_cases() -> None:
    assert int(theory.winding_class(Distortion())) == 0
    assert int(theory.winding_class(Distortion(cos_offset=3.0))) == 1
    assert int(theory.winding_class(Distortion(sin_amplitude=-0.5))) == 2
    assert int(theory.winding_class(Distortion(sin_phase=2.0))) == 2


def test_jump_points_of_offset_beyond_amplitude() -> None:
    # A0 = 2: the single crossing lies at theta* = 180 deg with J = +2 pi (theory.md 3.5).
    jumps = theory.jump_points(Distortion(cos_offset=2.0))
    used = np.isfinite(jumps.angle)
    assert used.sum() == 1
    assert jumps.angle[used][0] == pytest.approx(np.pi, abs=1e-12)
    assert jumps.size[used][0] == pytest.approx(2 * np.pi)
    # A0 = -2: theta* = 0
    jumps = theory.jump_points(Distortion(cos_offset=-2.0))
    used = np.isfinite(jumps.angle)
    assert np.angle(np.exp(1j * jumps.angle[used][0])) == pytest.approx(0.0, abs=1e-12)


def test_third_harmonic_example_dc_is_not_arg_gamma_d() -> None:
    # theory.md 3.6: with 3rd harmonics in both inputs there can be roots outside with m = 0;
    # the DC is then arg(gamma_D) + sum_out arg(-rho), not arg(gamma_D).
    d = Distortion(cos_harmonics={3: (0.6, 0.4)}, sin_harmonics={3: (0.3, -1.0)})
    fac = theory.factorize(d)
    n_out = int(np.sum(fac.outside))
    dc, _ = jump_aware_fft(d, 8, n_samples=2**16)
    assert float(error_spectrum(d, 8).dc) == pytest.approx(dc, abs=1e-13)
    if n_out and int(fac.winding) == 0:
        lead = d.laurent_coefficients()[-1]
        assert abs(np.angle(lead) - dc) > 1e-6
