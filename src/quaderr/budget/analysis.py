"""The whole budget of a spec (``quaderr budget``): compute everything, then the JSON form."""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np

from quaderr.budget.allowed import Allowed, allowed_alone, allowed_scale
from quaderr.budget.linear import FirstOrder, first_order
from quaderr.budget.montecarlo import QUANTILE_LEVELS, MonteCarlo, monte_carlo
from quaderr.budget.sensitivity import Sensitivity, sensitivities
from quaderr.budget.spec import BudgetSpec
from quaderr.budget.worst import WorstCase, worst_case
from quaderr.model import exact_error

__all__ = ["WORST_CASE_CONVENTION", "Budget", "error_curve", "run_budget"]

#: Stated with every result: how distributions enter the worst case and the Monte Carlo.
WORST_CASE_CONVENTION = (
    "worst case: normal counts as +-3 sigma, truncnormal as +-limit, uniform as [lo, hi] "
    "(offsets from nominal); Monte Carlo samples normal untruncated"
)

#: ``(stage, units done, units total)`` progress callback.
StageProgress = Callable[[str, int, int], None]


@dataclass(frozen=True)
class Budget:
    """Every figure of a tolerance budget (radians inside; :meth:`to_json` gives degrees)."""

    spec: BudgetSpec
    worst: WorstCase
    linear: FirstOrder
    mc: MonteCarlo
    sensitivity: tuple[Sensitivity, ...]
    allowed: Allowed

    def to_json(self) -> dict[str, Any]:
        """The issue-9 JSON object (degrees for ``_deg`` figures; offsets in spec units)."""
        deg = math.degrees

        def finite_or_none(value: float) -> float | None:
            return float(value) if math.isfinite(value) else None

        mc = self.mc
        return {
            "metric": self.spec.metric,
            "target_deg": self.spec.target_deg,
            "worst_case": {
                "value_deg": deg(self.worst.value),
                "at": {k: self.worst.at[k] for k in self.spec.keys},
                "method": self.worst.method,
                "last_round_improvement_deg": deg(self.worst.last_improvement),
                "convention": WORST_CASE_CONVENTION,
            },
            "first_order": {
                "worst_case_deg": self.linear.worst_case_deg,
                "rss_deg": self.linear.rss_deg,
                "worst_case_relative_error": _relative(self.linear.worst_case, self.worst.value),
                "rss_relative_error": _relative(self.linear.rss, self.worst.value),
            },
            "monte_carlo": {
                "samples": mc.samples,
                "seed": mc.seed,
                "quantiles_deg": {str(p): deg(mc.quantiles[p]) for p in QUANTILE_LEVELS},
                "quantiles_ci95_deg": {
                    str(p): [finite_or_none(deg(v)) for v in mc.quantile_intervals[p]]
                    for p in QUANTILE_LEVELS
                },
                "yield": mc.yield_fraction,
                "yield_ci95": list(mc.yield_interval),
            },
            "sensitivity": [
                {
                    "parameter": s.parameter,
                    "variance_share": s.variance_share,
                    "worst_case_alone_deg": s.worst_case_alone_deg,
                }
                for s in self.sensitivity
            ],
            "allowed": {
                **{k: {"alone": self.allowed.alone[k]} for k in self.spec.keys},
                "scale_all": self.allowed.scale_all,
            },
        }


def _relative(approx: float, exact: float) -> float | None:
    return (approx - exact) / exact if exact != 0 else None


def run_budget(
    spec: BudgetSpec,
    *,
    samples: int = 10_000,
    seed: int | None = 0,
    yield_ci_width: float | None = None,
    rel_tol: float = 1e-3,
    progress: StageProgress | None = None,
) -> Budget:
    """Compute the whole budget: worst case, first order, Monte Carlo, sensitivities, allowed.

    Parameters
    ----------
    spec : BudgetSpec
    samples : int
        Monte Carlo units.
    seed : int or None
        Seed of the Monte Carlo (the searches use seed 0 for reproducibility).
    yield_ci_width : float, optional
        Sample on until the yield's 95 % interval is narrower than this.
    rel_tol : float
        Relative accuracy of the allowed tolerances.
    progress : callable, optional
        ``progress(stage, done, total)`` with stage one of ``"worst case"``,
        ``"monte carlo"``, ``"sensitivity"``, ``"allowed"``.
    """

    def reporter(stage: str, total: int) -> Callable[[int], None]:
        done = [0]

        def tick(n: int) -> None:
            done[0] += n
            if progress is not None:
                progress(stage, done[0], total)

        return tick

    max_rounds = 4
    worst = worst_case(spec, progress=reporter("worst case", 3 + max_rounds),
                       max_rounds=max_rounds)
    if progress is not None:
        progress("worst case", 3 + max_rounds, 3 + max_rounds)
    linear = first_order(spec)
    mc = monte_carlo(spec, samples, rng=seed, yield_ci_width=yield_ci_width,
                     progress=reporter("monte carlo", samples))
    sens = sensitivities(spec, mc, progress=reporter("sensitivity", len(spec.keys)))
    tick = reporter("allowed", len(spec.keys) + 1)
    alone: dict[str, float | None] = {}
    for key in spec.keys:
        alone[key] = allowed_alone(spec, key, rel_tol=rel_tol)
        tick(1)
    scale = allowed_scale(spec, rel_tol=rel_tol)
    tick(1)
    return Budget(spec, worst, linear, mc, sens, Allowed(alone, scale, rel_tol))


def error_curve(
    spec: BudgetSpec, at: dict[str, float], n: int = 2048
) -> tuple[np.ndarray, np.ndarray]:
    """The exact error curve ``(theta, eps)`` (radians) of the distortion at offsets ``at``."""
    theta = np.linspace(0.0, 2.0 * np.pi, n, endpoint=False)
    return theta, exact_error(theta, spec.distortion(at))
