"""Tolerance budgets on the exact metrics: worst case, Monte Carlo yield, sensitivities.

Data flow: :mod:`~quaderr.budget.spec` (the TOML spec: nominal distortion, tolerances, metric,
target; sampling and the mapping onto :class:`~quaderr.model.Distortion`) ->
:mod:`~quaderr.budget.evaluate` (the exact metric in chunks) -> :mod:`~quaderr.budget.worst`
(exact worst case), :mod:`~quaderr.budget.linear` (first order, RSS),
:mod:`~quaderr.budget.montecarlo` (quantiles, yield), :mod:`~quaderr.budget.sensitivity`,
:mod:`~quaderr.budget.allowed` -> :mod:`~quaderr.budget.analysis` (the whole budget, its
JSON).  :mod:`~quaderr.budget.report` and :mod:`~quaderr.budget.plots` present it; no compute
module imports them.

This wing uses the exact model (:mod:`quaderr.model`) and only the public surfaces of
:mod:`quaderr.sensor` and :mod:`quaderr.paper`.
"""

from quaderr.budget.allowed import Allowed, allowed_alone, allowed_scale, allowed_tolerances
from quaderr.budget.analysis import WORST_CASE_CONVENTION, Budget, run_budget
from quaderr.budget.evaluate import metric_of, metric_values
from quaderr.budget.linear import FirstOrder, first_order, first_order_error
from quaderr.budget.montecarlo import (
    QUANTILE_LEVELS,
    MonteCarlo,
    monte_carlo,
    quantile_interval,
    wilson_interval,
)
from quaderr.budget.sensitivity import Sensitivity, first_order_indices, sensitivities
from quaderr.budget.spec import METRICS, BudgetSpec, Quantity, Tolerance, load_spec, parse_spec
from quaderr.budget.worst import WorstCase, worst_case

__all__ = [
    "METRICS",
    "QUANTILE_LEVELS",
    "WORST_CASE_CONVENTION",
    "Allowed",
    "Budget",
    "BudgetSpec",
    "FirstOrder",
    "MonteCarlo",
    "Quantity",
    "Sensitivity",
    "Tolerance",
    "WorstCase",
    "allowed_alone",
    "allowed_scale",
    "allowed_tolerances",
    "first_order",
    "first_order_error",
    "first_order_indices",
    "load_spec",
    "metric_of",
    "metric_values",
    "monte_carlo",
    "parse_spec",
    "quantile_interval",
    "run_budget",
    "sensitivities",
    "wilson_interval",
    "worst_case",
]
