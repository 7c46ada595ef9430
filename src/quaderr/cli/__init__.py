"""Command-line interface: ``quaderr <command>``.

The Typer application lives in :mod:`quaderr.cli._app`; each group of commands is a module of
this package that registers itself on import.  :func:`main` is the console entry point: it turns
every usage error and every package error into one line on stderr and exit code 2.
"""

from __future__ import annotations

from quaderr.cli import budget_cmd as _budget_cmd  # noqa: F401  (registers `quaderr budget`)
from quaderr.cli import calibrate_cmd as _calibrate_cmd  # noqa: F401
from quaderr.cli import error_cmd as _error_cmd  # noqa: F401  (registers `quaderr error`)
from quaderr.cli import explore_cmd as _explore_cmd  # noqa: F401  (Panel imported lazily)
from quaderr.cli import fleet_cmd as _fleet_cmd  # noqa: F401  (`quaderr fleet`, `simulate`)
from quaderr.cli import frontend_cmd as _frontend_cmd  # noqa: F401  (`quaderr demodulate`)
from quaderr.cli import paper_cmd as _paper_cmd  # noqa: F401
from quaderr.cli import sensor_cmd as _sensor_cmd  # noqa: F401  (registers `quaderr analyze`)
from quaderr.cli._app import app, main

__all__ = ["app", "main"]
