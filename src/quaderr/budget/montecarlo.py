"""Monte Carlo over the tolerances: quantiles and yield with 95 % intervals, in chunks.

Units are drawn with :meth:`BudgetSpec.sample` (``normal`` untruncated) chunk by chunk from one
seeded generator, and their metric is computed exactly with ``error_metrics``; memory is
bounded by the chunk size plus the ``n`` metric values kept for the quantiles (and the offsets,
if asked for, for the sensitivities).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray
from scipy import stats

from quaderr._errors import InputError
from quaderr.budget.evaluate import metric_values
from quaderr.budget.spec import BudgetSpec

__all__ = [
    "QUANTILE_LEVELS",
    "MonteCarlo",
    "monte_carlo",
    "quantile_interval",
    "wilson_interval",
]

FloatArray = NDArray[np.float64]
Progress = Callable[[int], None]

#: The quantile levels the budget reports.
QUANTILE_LEVELS: tuple[float, ...] = (0.5, 0.9, 0.99, 0.999)


def wilson_interval(successes: int, n: int, *, confidence: float = 0.95) -> tuple[float, float]:
    """Wilson score interval for a binomial proportion.

    Notes
    -----
    With ``p = k/n`` and ``z = Phi^{-1}((1 + c)/2)``::

        (p + z^2/(2n) -+ z sqrt(p(1-p)/n + z^2/(4n^2))) / (1 + z^2/n)

    Its coverage is close to ``c`` for every ``p`` (unlike the Wald interval), and it stays
    inside [0, 1] with a positive width at ``k = 0`` or ``k = n``.
    """
    if n <= 0:
        raise InputError(f"n must be > 0, got {n!r}")
    z = float(stats.norm.ppf(0.5 + confidence / 2.0))
    p = successes / n
    denominator = 1.0 + z * z / n
    centre = (p + z * z / (2 * n)) / denominator
    half = z * math.sqrt(p * (1.0 - p) / n + z * z / (4.0 * n * n)) / denominator
    return max(0.0, centre - half), min(1.0, centre + half)


def quantile_interval(
    sorted_values: FloatArray, level: float, *, confidence: float = 0.95
) -> tuple[float, float]:
    """Distribution-free interval for the ``level`` quantile from order statistics.

    Notes
    -----
    The number of units below the true quantile ``q_p`` is ``Binomial(n, p)``, so with
    ``l = B^{-1}(a/2)`` and ``u = B^{-1}(1 - a/2) + 1`` (``B`` the binomial distribution
    function) the order statistics ``[x_(l), x_(u)]`` (1-based) cover ``q_p`` with probability
    ``>= 1 - a`` for a continuous metric.  A rank outside ``1..n`` gives an infinite end
    (too few units for that quantile).
    """
    n = sorted_values.size
    alpha = 1.0 - confidence
    lower_rank = int(stats.binom.ppf(alpha / 2.0, n, level))
    upper_rank = int(stats.binom.ppf(1.0 - alpha / 2.0, n, level)) + 1
    lo = float(sorted_values[lower_rank - 1]) if lower_rank >= 1 else -math.inf
    hi = float(sorted_values[upper_rank - 1]) if upper_rank <= n else math.inf
    return lo, hi


@dataclass(frozen=True)
class MonteCarlo:
    """A Monte Carlo run (radians).

    Attributes
    ----------
    samples : int
    seed : int or None
    values : ndarray, shape ``(samples,)``
        The metric of every unit.
    offsets : ndarray or None, shape ``(samples, m)``
        Their offsets (columns in ``spec.keys`` order), when kept.
    quantiles : dict
        Level -> quantile of the metric (``numpy.quantile``, linear interpolation).
    quantile_intervals : dict
        Level -> 95 % order-statistic interval (:func:`quantile_interval`).
    yield_fraction : float
        Fraction of units with metric <= target.
    yield_interval : tuple
        95 % Wilson interval of the yield.
    target : float
        The target (radians).
    """

    samples: int
    seed: int | None
    values: FloatArray
    offsets: FloatArray | None
    quantiles: dict[float, float]
    quantile_intervals: dict[float, tuple[float, float]]
    yield_fraction: float
    yield_interval: tuple[float, float]
    target: float


def monte_carlo(
    spec: BudgetSpec,
    samples: int,
    *,
    rng: int | None = None,
    chunk: int = 4096,
    keep_offsets: bool = True,
    yield_ci_width: float | None = None,
    max_samples: int = 10_000_000,
    progress: Progress | None = None,
) -> MonteCarlo:
    """Sample units, compute their exact metric, and summarise with 95 % intervals.

    Parameters
    ----------
    spec : BudgetSpec
    samples : int
        Units to draw (>= 1); with ``yield_ci_width`` the first batch.
    rng : int or None
        Seed (recorded in the result).
    chunk : int
        Units per sampling and evaluation chunk.
    keep_offsets : bool
        Keep the offsets (needed for the sensitivities); False keeps memory at the values.
    yield_ci_width : float, optional
        Keep drawing batches of ``samples`` units until the yield's 95 % interval is narrower
        than this (or ``max_samples`` is reached).
    max_samples : int
        Cap on the total with ``yield_ci_width``.
    progress : callable, optional
        Called with the units finished after each chunk.

    Returns
    -------
    MonteCarlo
    """
    if isinstance(samples, bool) or not isinstance(samples, int) or samples < 1:
        raise InputError(f"samples must be an integer >= 1, got {samples!r}")
    if isinstance(chunk, bool) or not isinstance(chunk, int) or chunk < 1:
        raise InputError(f"chunk must be an integer >= 1, got {chunk!r}")
    if yield_ci_width is not None and not 0.0 < yield_ci_width < 1.0:
        raise InputError(f"yield_ci_width must be in (0, 1), got {yield_ci_width!r}")
    if rng is not None and (isinstance(rng, bool) or not isinstance(rng, int)):
        raise InputError(f"rng must be an integer seed or None, got {rng!r}")
    generator = np.random.default_rng(rng)
    target = spec.target
    values_parts: list[FloatArray] = []
    offset_parts: list[FloatArray] = []
    total = 0
    passed = 0

    def draw(count: int) -> None:
        nonlocal total, passed
        for start in range(0, count, chunk):
            size = min(chunk, count - start)
            drawn = spec.sample(size, rng=generator)
            block = np.column_stack([drawn[k] for k in spec.keys])
            values = metric_values(spec, block, chunk=chunk)
            values_parts.append(values)
            if keep_offsets:
                offset_parts.append(block)
            total += size
            passed += int(np.count_nonzero(values <= target))
            if progress is not None:
                progress(size)

    draw(samples)
    if yield_ci_width is not None:
        while total < max_samples:
            lo, hi = wilson_interval(passed, total)
            if hi - lo < yield_ci_width:
                break
            draw(min(samples, max_samples - total))
    values = np.concatenate(values_parts)
    ordered = np.sort(values)
    quantiles = {p: float(np.quantile(ordered, p)) for p in QUANTILE_LEVELS}
    intervals = {p: quantile_interval(ordered, p) for p in QUANTILE_LEVELS}
    return MonteCarlo(
        samples=total,
        seed=rng,
        values=values,
        offsets=np.vstack(offset_parts) if keep_offsets else None,
        quantiles=quantiles,
        quantile_intervals=intervals,
        yield_fraction=passed / total,
        yield_interval=wilson_interval(passed, total),
        target=target,
    )
