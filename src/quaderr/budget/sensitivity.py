"""Sensitivities: each tolerance's share of the metric's variance, and its worst case alone."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from quaderr._errors import InputError
from quaderr.budget.montecarlo import MonteCarlo
from quaderr.budget.spec import BudgetSpec
from quaderr.budget.worst import worst_case

__all__ = ["Sensitivity", "first_order_indices", "sensitivities"]

FloatArray = NDArray[np.float64]
Progress = Callable[[int], None]


@dataclass(frozen=True)
class Sensitivity:
    """One tolerance's importance.

    Attributes
    ----------
    parameter : str
        The spec key.
    variance_share : float
        First-order Sobol index ``Var(E[M | x_j]) / Var(M)`` from the Monte Carlo sample.
    worst_case_alone : float
        Worst metric (radians) with only this tolerance active, the others at nominal.
    """

    parameter: str
    variance_share: float
    worst_case_alone: float

    @property
    def worst_case_alone_deg(self) -> float:
        """Worst case alone in degrees."""
        return float(np.degrees(self.worst_case_alone))


def first_order_indices(
    x: FloatArray, y: FloatArray, *, bins: int | None = None
) -> FloatArray:
    """First-order Sobol indices from one sample ("given data" binning estimator).

    Parameters
    ----------
    x : ndarray, shape ``(n, m)``
    y : ndarray, shape ``(n,)``
    bins : int, optional
        Equal-count bins per input; default ``clip(sqrt(n) / 2, 4, 64)``.

    Returns
    -------
    ndarray, shape ``(m,)``

    Notes
    -----
    ``S_j = Var(E[y | x_j]) / Var(y)``.  Sorting by ``x_j`` into ``B`` bins of equal count,
    ``V_j = sum_b (n_b/n) (mean_b - mean)^2`` estimates ``Var(E[y | x_j])`` with a positive
    bias of about ``(B - 1)/n`` times the mean within-bin variance, which is subtracted.  The
    estimate needs no extra model runs, and it stays meaningful with correlated inputs (it
    then includes what an input carries of its correlated partners), where Saltelli-type
    pick-freeze estimators assume independence.
    """
    n, m = x.shape
    total = float(np.var(y))
    if n < 16 or total == 0.0:
        return np.zeros(m)
    count = bins if bins is not None else int(np.clip(np.sqrt(n) / 2, 4, 64))
    out = np.empty(m)
    mean = float(np.mean(y))
    for j in range(m):
        order = np.argsort(x[:, j], kind="stable")
        groups = np.array_split(y[order], count)
        sizes = np.array([g.size for g in groups])
        means = np.array([g.mean() for g in groups])
        within = np.array([g.var(ddof=1) if g.size > 1 else 0.0 for g in groups])
        between = float(np.sum(sizes / n * (means - mean) ** 2))
        bias = float(np.sum(sizes / n * within / sizes))
        out[j] = max(0.0, between - bias) / total
    return out


def sensitivities(
    spec: BudgetSpec,
    mc: MonteCarlo,
    *,
    rng: np.random.Generator | int | None = 0,
    progress: Progress | None = None,
) -> tuple[Sensitivity, ...]:
    """Variance shares and worst cases alone, ranked: tighten the first one first.

    The ranking is by variance share, ties broken by the worst case alone.  ``mc`` must have
    kept its offsets.
    """
    if mc.offsets is None:
        raise InputError("mc must keep its offsets (monte_carlo(..., keep_offsets=True))")
    shares = first_order_indices(mc.offsets, mc.values)
    result = []
    for j, key in enumerate(spec.keys):
        alone = worst_case(
            spec.with_tolerances({key: spec.tolerances[key]}),
            rng=rng,
            n_random=256,
            max_rounds=1,
            de_maxiter=30,
        )
        result.append(Sensitivity(key, float(shares[j]), alone.value))
        if progress is not None:
            progress(1)
    result.sort(key=lambda s: (-s.variance_share, -s.worst_case_alone))
    return tuple(result)
