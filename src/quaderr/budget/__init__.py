"""Tolerance budgets on the exact metrics: worst case, Monte Carlo yield, sensitivities.

Data flow: :mod:`~quaderr.budget.spec` (the TOML spec: nominal distortion, tolerances, metric,
target; sampling and the mapping onto :class:`~quaderr.model.Distortion`).

This wing uses the exact model (:mod:`quaderr.model`) and only the public surfaces of
:mod:`quaderr.sensor` and :mod:`quaderr.paper`.
"""

from quaderr.budget.spec import METRICS, BudgetSpec, Quantity, Tolerance, load_spec, parse_spec

__all__ = ["METRICS", "BudgetSpec", "Quantity", "Tolerance", "load_spec", "parse_spec"]
