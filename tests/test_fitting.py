"""fit_course(): families, ranking, covariance, and the paper's statements recovered."""

import numpy as np
import pytest

from quaderr import fit_course, sweep
from quaderr.paper.fitting import FamilyFit


def test_recovers_the_papers_families_from_exact_sweeps():
    k = np.geomspace(0.1, 10, 40)
    c1 = sweep("sin_amplitude / cos_amplitude", k, n_harmonics=2).course("sin", 2)
    best = fit_course(k, c1).best
    assert best.family == "rational:1/1"
    np.testing.assert_allclose(best.parameters, [-1, 1, 1], atol=1e-9)  # (k-1)/(k+1)
    phi = np.radians(np.linspace(1, 89, 40))
    res = sweep("sin_phase", phi, n_harmonics=2)
    assert fit_course(phi, res.dc).best.family == "linear"
    assert fit_course(phi, res.course("amplitude", 2)).best.family == "tangent"
    dc = np.linspace(-0.9, 5, 40)
    assert fit_course(dc, sweep("common_cos", dc, n_harmonics=2).dc).best.family == "arctangent"


def test_ranking_covariance_and_seeded_noise():
    rng = np.random.default_rng(7)
    x = np.linspace(0, 1, 200)
    sigma = 1e-3
    y = 0.3 + 2.0 * x + rng.normal(0, sigma, x.size)
    result = fit_course(x, y, families=["linear", "polynomial:3", "power"])
    sses = [f.sse for f in result.fits]
    assert sses == sorted(sses)  # ranked by SSE
    lin = result.get("linear")
    cubic = result.get("polynomial:3")
    # Noisy data: the cubic contains the line and fits the noise a little better, by a drop
    # that is sigma^2 chi^2 with 2 degrees of freedom (< 18.4 with probability 1 - 1e-4).
    # The line's SSE is sigma^2 chi^2 with 198: 198 +- 4 sqrt(2 * 198) = 198 +- 80.
    assert result.best.family == "polynomial:3"
    assert 0 < (lin.sse - cubic.sse) / sigma**2 < 18.4
    assert 118 < lin.sse / sigma**2 < 278
    assert isinstance(lin, FamilyFit)
    assert lin.covariance.shape == (2, 2)
    # 4 sigma of the estimator, seeded
    assert np.all(np.abs(lin.parameters - [0.3, 2.0]) < 4 * lin.standard_errors)
    assert ("power", "needs x > 0") in result.skipped


def test_exact_course_goes_to_the_family_with_fewer_parameters():
    # Without noise the line and the cubic (which contains it) both fit to rounding: the tie
    # rule must report the line, whatever the order the families are given in.
    x = np.linspace(0, 1, 50)
    y = 0.3 + 2.0 * x
    for families in (["polynomial:3", "linear"], ["linear", "polynomial:3"]):
        result = fit_course(x, y, families=families)
        assert result.best.family == "linear"
        np.testing.assert_allclose(result.best.parameters, [0.3, 2.0], atol=1e-12)
    # and a genuine cubic is not squeezed into the line
    cubic = fit_course(x, y + 0.5 * x**3, families=["linear", "polynomial:3"]).best
    assert cubic.family == "polynomial:3"
    np.testing.assert_allclose(cubic.parameters, [0.3, 2.0, 0.0, 0.5], atol=1e-10)


def test_bad_input():
    with pytest.raises(ValueError, match=r"'spline'.*'linear', 'polynomial:d', 'rational:p/q'"):
        fit_course([1, 2, 3, 4], [1, 2, 3, 4], families=["spline"])
    with pytest.raises(ValueError, match="at least 3 points"):
        fit_course([1, 2], [1, 2])
    with pytest.raises(ValueError, match="1-D of equal length"):
        fit_course([1, 2, 3], [1, 2])
