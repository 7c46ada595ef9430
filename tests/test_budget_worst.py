"""The exact worst case is a true maximum: an independent dense search never beats it."""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest
from scipy.optimize import minimize

from quaderr.budget import BudgetSpec, first_order, parse_spec, worst_case
from quaderr.model import error_metrics

# the pool of keys a random spec draws from, with a half-width range for its tolerance
_POOL = {
    "cos_offset": 0.02,
    "sin_offset": 0.02,
    "cos_amplitude": 0.02,
    "sin_amplitude": 0.02,
    "cos_phase_deg": 1.0,
    "sin_phase_deg": 1.0,
    "common_cos": 0.01,
    "common_sin": 0.01,
    "cos_harmonic_3_amplitude": 0.005,
    "sin_harmonic_2_amplitude": 0.005,
}
_PHASES = {"cos_harmonic_3_phase_deg": 180.0, "sin_harmonic_2_phase_deg": 180.0}


def _random_spec(seed: int, n_keys: int, *, harmonics: bool, metric: str) -> BudgetSpec:
    rng = np.random.default_rng(seed)
    names = [k for k in _POOL if harmonics or "harmonic" not in k]
    chosen = list(rng.choice(names, size=min(n_keys, len(names)), replace=False))
    if harmonics:
        chosen = [k for k in chosen if "harmonic" not in k][: max(n_keys - 2, 0)]
        chosen += list(_PHASES)
    tolerances: dict[str, dict[str, object]] = {}
    for key in chosen:
        width = _PHASES.get(key, _POOL.get(key, 1.0)) * rng.uniform(0.3, 1.0)
        if key in _PHASES:
            tolerances[key] = {"uniform": [-180.0, 180.0]}
        elif rng.random() < 0.5:
            lo = -width * rng.uniform(0.2, 1.0)
            tolerances[key] = {"uniform": [lo, width]}
        else:
            tolerances[key] = {"normal": width / 3}
    nominal: dict[str, float] = {"sin_amplitude": 1.0 + rng.uniform(-0.01, 0.01)}
    if harmonics:
        nominal["cos_harmonic_3_amplitude"] = 0.004
        nominal["sin_harmonic_2_amplitude"] = 0.003
    return parse_spec({"metric": metric, "target_deg": 1.0, "nominal": nominal,
                       "tolerances": tolerances})


def _dense_search(spec: BudgetSpec, n_random: int, seed: int) -> float:
    """Corners, random points and a Nelder-Mead polish: written apart from worst_case."""
    lo = np.array([spec.tolerances[k].lo for k in spec.keys])
    hi = np.array([spec.tolerances[k].hi for k in spec.keys])

    def metric(points: np.ndarray) -> np.ndarray:
        offsets = {k: points[:, j] for j, k in enumerate(spec.keys)}
        return np.asarray(getattr(error_metrics(spec.distortion(offsets)), spec.metric))

    m = lo.size
    corners = np.array(list(itertools.product(*zip(lo, hi, strict=True))))
    rng = np.random.default_rng(seed)
    points = lo + (hi - lo) * rng.random((n_random, m))
    candidates = np.vstack([corners, points])
    values = np.concatenate([metric(candidates[i : i + 8192])
                             for i in range(0, len(candidates), 8192)])
    best = float(values.max())
    for i in np.argsort(values)[::-1][:3]:
        # a derivative-free polish in the box (clipped), independent of the package's ascent
        result = minimize(lambda x: -metric(np.clip(x, lo, hi)[None, :])[0], candidates[i],
                          method="Nelder-Mead",
                          options={"xatol": 1e-9, "fatol": 1e-14, "maxfev": 400})
        best = max(best, -float(result.fun))
    return best


CASES = [
    # (seed, keys, harmonics, metric, random points of the independent search)
    (1, 2, False, "peak", 100_000),
    (2, 4, False, "peak_to_peak", 100_000),
    (3, 6, False, "rms", 100_000),
    (4, 8, False, "peak", 100_000),
    (5, 4, True, "peak", 10_000),
    (6, 6, True, "peak_to_peak", 10_000),
]


@pytest.mark.parametrize(("seed", "n_keys", "harmonics", "metric", "n_random"), CASES)
def test_worst_case_is_never_beaten(
    seed: int, n_keys: int, harmonics: bool, metric: str, n_random: int
) -> None:
    spec = _random_spec(seed, n_keys, harmonics=harmonics, metric=metric)
    result = worst_case(spec)
    dense = _dense_search(spec, n_random, seed + 100)
    # the bound: the independent search may not exceed the reported value by 1e-6 deg
    assert math.degrees(dense) <= result.value_deg + 1e-6
    # and the reported value is attained: the metric recomputed at `at` equals it
    again = getattr(error_metrics(spec.distortion(result.at)), metric)
    assert math.degrees(float(again)) == pytest.approx(result.value_deg, abs=1e-12)
    assert set(result.at) == set(spec.keys)
    for key in spec.keys:
        lo, hi = spec.tolerances[key].bounds
        assert lo - 1e-12 <= result.at[key] <= hi + 1e-12
    assert result.last_improvement >= 0.0
    assert result.rounds[-1][1] == result.value


def test_twelve_parameters_with_phases() -> None:
    keys = {k: {"uniform": [-v, v]} for k, v in _POOL.items()}
    keys.update({k: {"uniform": [-180.0, 180.0]} for k in _PHASES})
    spec = parse_spec({"metric": "peak", "target_deg": 1.0, "tolerances": keys,
                       "nominal": {"cos_harmonic_3_amplitude": 0.003}})
    assert len(spec.keys) == 12
    result = worst_case(spec, max_rounds=1)
    assert "all 4096 corners" in result.method
    dense = _dense_search(spec, 10_000, 7)
    assert math.degrees(dense) <= result.value_deg + 1e-6


def test_interior_maximum_of_a_phase() -> None:
    # a harmonic phase makes the maximum interior: the corners alone (phase -180 or 180,
    # the same point) miss it, the search must not
    spec = parse_spec({"metric": "peak", "target_deg": 1.0,
                       "nominal": {"cos_harmonic_3_amplitude": 0.01, "sin_amplitude": 1.02},
                       "tolerances": {"cos_harmonic_3_phase_deg": {"uniform": [-180, 180]}}})
    result = worst_case(spec)
    corners = [float(error_metrics(spec.distortion({"cos_harmonic_3_phase_deg": p})).peak)
               for p in (-180.0, 180.0)]
    grid = np.linspace(-180, 180, 4001)
    dense = error_metrics(spec.distortion({"cos_harmonic_3_phase_deg": grid})).peak
    assert result.value > 1.9 * max(corners)  # ~1.00 deg inside against ~0.50 at the ends
    assert result.value >= float(dense.max()) - 1e-12
    assert -170 < result.at["cos_harmonic_3_phase_deg"] < 170


@pytest.mark.parametrize("metric", ["peak", "peak_to_peak", "rms"])
def test_first_order_matches_exact_for_small_tolerances(metric: str) -> None:
    # offset, mismatch and quadrature error: the linear worst case is exact to first order
    def spec_at(t: float) -> BudgetSpec:
        return parse_spec({"metric": metric, "target_deg": 1.0, "tolerances": {
            "cos_offset": {"uniform": [-t, t]}, "sin_amplitude": {"uniform": [-t, t]},
            "sin_phase_deg": {"uniform": [-math.degrees(t), math.degrees(t)]}}})

    errors = []
    for t in (1e-2, 1e-3):
        spec = spec_at(t)
        exact = worst_case(spec).value
        linear = first_order(spec)
        errors.append(abs(linear.worst_case - exact) / exact)
        assert linear.rss <= linear.worst_case + 1e-15
    assert errors[1] < 2e-3
    # the relative error falls with t (first order correct, error O(t))
    assert errors[1] < errors[0] / 5


def test_first_order_fails_for_a_full_phase_range() -> None:
    spec = parse_spec({"metric": "peak", "target_deg": 1.0,
                       "nominal": {"cos_harmonic_3_amplitude": 0.01},
                       "tolerances": {"cos_harmonic_3_phase_deg": {"uniform": [-180, 180]}}})
    exact = worst_case(spec).value
    linear = first_order(spec)
    # linearising a phase over the whole circle overstates the worst case badly
    assert linear.worst_case > 2.5 * exact  # 1.88 deg against the exact 0.573 deg
