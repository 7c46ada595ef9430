"""Monte Carlo: agreement with an independent sampler, interval coverage, sensitivities."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy import stats

from quaderr import _errors
from quaderr.budget import (
    QUANTILE_LEVELS,
    first_order_indices,
    monte_carlo,
    parse_spec,
    quantile_interval,
    sensitivities,
    wilson_interval,
)
from quaderr.model import Distortion, error_metrics

SPEC = {
    "metric": "peak",
    "target_deg": 0.6,
    "tolerances": {
        "cos_offset": {"uniform": [-0.01, 0.015]},
        "sin_amplitude": {"normal": 0.004},
        "sin_phase_deg": {"truncnormal": [0.2, 0.3]},
    },
}


def test_agrees_with_an_independent_sampler() -> None:
    spec = parse_spec(SPEC)
    mc = monte_carlo(spec, 4000, rng=1)
    # independent: scipy.stats samplers, another seed, the Distortion built by hand
    rng = np.random.default_rng(12345)
    n = 40000
    a0 = stats.uniform(-0.01, 0.025).rvs(n, random_state=rng)
    b1 = 1.0 + stats.norm(0, 0.004).rvs(n, random_state=rng)
    phi = np.radians(stats.truncnorm(-1.5, 1.5, scale=0.2).rvs(n, random_state=rng))
    peak = error_metrics(Distortion(cos_offset=a0, sin_amplitude=b1, sin_phase=phi)).peak
    # Each difference is compared with its own standard error: our 95 % half-width / 1.96,
    # and the independent estimate's, smaller by sqrt(n / 4000); |z| < 3.5 fails by chance
    # with probability 5e-4 (checked by mutation: sampling sin_amplitude with a sigma 10 %
    # too large already gives z = 3.6 at the median; a wrong range or truncation far more).
    ratio = math.sqrt(4000 / n)
    for level in QUANTILE_LEVELS[:3]:  # 0.999 needs more than 4000 units to pin down
        lo, hi = mc.quantile_intervals[level]
        se = (hi - lo) / (2 * 1.96) * math.sqrt(1 + ratio**2)
        z = (mc.quantiles[level] - float(np.quantile(peak, level))) / se
        assert abs(z) < 3.5, (level, z)
    reference_yield = float(np.mean(peak <= math.radians(0.6)))
    lo, hi = mc.yield_interval
    se = (hi - lo) / (2 * 1.96) * math.sqrt(1 + ratio**2)
    assert abs(mc.yield_fraction - reference_yield) / se < 3.5
    assert 0.0 < mc.yield_fraction < 1.0
    assert mc.samples == 4000
    assert mc.values.shape == (4000,)


def test_seeded_and_chunk_independent_of_memory() -> None:
    spec = parse_spec(SPEC)
    a = monte_carlo(spec, 500, rng=3, chunk=128)
    b = monte_carlo(spec, 500, rng=3, chunk=128)
    assert np.array_equal(a.values, b.values)
    c = monte_carlo(spec, 500, rng=3, chunk=128, keep_offsets=False)
    assert c.offsets is None
    assert np.array_equal(a.values, c.values)


def test_interval_coverage_over_seeds() -> None:
    # one Cos offset x ~ U(-a, a): peak = asin|x| exactly, so every quantile and the yield
    # are known in closed form: q_p = asin(p a), yield = sin(T) / a
    a = 0.02
    target = 0.6 * math.asin(a)
    spec = parse_spec({"metric": "peak", "target_deg": math.degrees(target),
                       "tolerances": {"cos_offset": {"uniform": [-a, a]}}})
    true_yield = math.sin(target) / a
    reps, n = 300, 300
    hits_yield = 0
    hits_q = dict.fromkeys((0.5, 0.9), 0)
    for seed in range(reps):
        mc = monte_carlo(spec, n, rng=seed, keep_offsets=False)
        lo, hi = mc.yield_interval
        hits_yield += lo <= true_yield <= hi
        for level in hits_q:
            qlo, qhi = mc.quantile_intervals[level]
            hits_q[level] += qlo <= math.asin(level * a) <= qhi
    # 300 repetitions: binomial sd of a 95 % coverage is 1.3 %; +-3 sd around 0.95, and the
    # order-statistic intervals are conservative (>= 95 %) by construction
    assert 0.91 <= hits_yield / reps <= 0.99
    for level, hits in hits_q.items():
        assert 0.93 <= hits / reps <= 0.995, level


def test_wilson_and_order_statistic_intervals() -> None:
    lo, hi = wilson_interval(0, 100)
    assert lo == pytest.approx(0.0, abs=1e-15)
    assert hi == pytest.approx(1.96**2 / (100 + 1.96**2), rel=1e-3)  # z^2 / (n + z^2) at k = 0
    lo, hi = wilson_interval(50, 100)
    assert lo == pytest.approx(0.4038, abs=1e-4)
    assert hi == pytest.approx(0.5962, abs=1e-4)
    values = np.arange(1.0, 101.0)
    lo, hi = quantile_interval(values, 0.5)
    # binomial(100, 0.5): ranks 40 and 61 bracket the median at >= 95 %
    assert (lo, hi) == (40.0, 61.0)
    assert quantile_interval(values, 0.999)[1] == math.inf
    with pytest.raises(_errors.InputError, match="samples"):
        monte_carlo(parse_spec(SPEC), 0)


def test_sampling_until_the_yield_interval_is_narrow() -> None:
    spec = parse_spec(SPEC)
    mc = monte_carlo(spec, 400, rng=2, yield_ci_width=0.05, keep_offsets=False)
    lo, hi = mc.yield_interval
    assert hi - lo < 0.05
    assert mc.samples > 400
    assert mc.samples % 400 == 0


def test_first_order_indices_of_an_additive_model() -> None:
    # y = x1 + 2 x2 + 0 x3 with unit-variance inputs: S = (1/5, 4/5, 0)
    rng = np.random.default_rng(0)
    x = rng.standard_normal((20000, 3))
    y = x[:, 0] + 2 * x[:, 1]
    s = first_order_indices(x, y)
    assert s == pytest.approx([0.2, 0.8, 0.0], abs=0.02)


def test_sensitivities_rank_the_dominant_tolerance_first() -> None:
    spec = parse_spec({"metric": "peak", "target_deg": 0.6, "tolerances": {
        "cos_offset": {"uniform": [-0.02, 0.02]},
        "sin_amplitude": {"uniform": [-0.002, 0.002]},
        "sin_phase_deg": {"uniform": [-0.01, 0.01]}}})
    mc = monte_carlo(spec, 2000, rng=4)
    ranked = sensitivities(spec, mc)
    assert [s.parameter for s in ranked] == ["cos_offset", "sin_amplitude", "sin_phase_deg"]
    assert ranked[0].variance_share > 0.9
    # worst case alone of the offset: asin(0.02)
    assert ranked[0].worst_case_alone == pytest.approx(math.asin(0.02), abs=1e-10)
