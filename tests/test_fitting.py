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
    assert result.best.family == "linear" or sses[0] <= result.get("linear").sse
    lin = result.get("linear")
    assert isinstance(lin, FamilyFit)
    assert lin.covariance.shape == (2, 2)
    # 4 sigma of the estimator, seeded
    assert np.all(np.abs(lin.parameters - [0.3, 2.0]) < 4 * lin.standard_errors)
    assert ("power", "needs x > 0") in result.skipped


def test_bad_input():
    with pytest.raises(ValueError, match=r"'spline'.*'linear', 'polynomial:d', 'rational:p/q'"):
        fit_course([1, 2, 3, 4], [1, 2, 3, 4], families=["spline"])
    with pytest.raises(ValueError, match="at least 3 points"):
        fit_course([1, 2], [1, 2])
    with pytest.raises(ValueError, match="1-D of equal length"):
        fit_course([1, 2, 3], [1, 2])
