"""Fleets: many recordings, one per unit, fitted, calibrated and judged in parallel on Dask.

Data flow: inputs (files, folders, globs; :mod:`~quaderr.fleet.inputs`) -> one task per batch
of units, each given *paths* (:mod:`~quaderr.fleet.unit`: read, fit, calibrate, assess in and
out of sample) -> limits (:mod:`~quaderr.fleet.limits`) -> the per-unit table
(:mod:`~quaderr.fleet.table`, written in batches by :mod:`~quaderr.fleet.engine`) -> the lot's
summary (:mod:`~quaderr.fleet.summary`).  :mod:`~quaderr.fleet.report` presents it (HTML and
figures); no compute module imports it.  :mod:`~quaderr.fleet.simulate` writes synthetic fleets.

This wing uses the sensor wing's public surface (and the budget wing's, for simulated fleets)
and never imports typer or rich: progress is a callback.
"""

from quaderr.fleet.engine import FleetError, FleetProgress, read_table, run
from quaderr.fleet.inputs import expand_inputs
from quaderr.fleet.limits import Limit, Limits, load_limits, parse_limits, valid_names
from quaderr.fleet.simulate import simulate_recordings, simulate_spec
from quaderr.fleet.summary import clopper_pearson, summarize, summary_json
from quaderr.fleet.unit import UnitOptions, error_figures, process_unit

__all__ = [
    "FleetError",
    "FleetProgress",
    "Limit",
    "Limits",
    "UnitOptions",
    "clopper_pearson",
    "error_figures",
    "expand_inputs",
    "load_limits",
    "parse_limits",
    "process_unit",
    "read_table",
    "run",
    "simulate_recordings",
    "simulate_spec",
    "summarize",
    "summary_json",
    "valid_names",
]
