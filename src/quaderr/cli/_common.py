"""Helpers shared by CLI commands: units and output-path safety."""

from __future__ import annotations

import math
from pathlib import Path
from typing import Literal

from quaderr.cli._app import CliError

AngleUnit = Literal["deg", "arcmin", "arcsec", "rad"]

#: Multiply radians by this factor to get the unit.
UNIT_FACTORS: dict[str, float] = {
    "rad": 1.0,
    "deg": 180.0 / math.pi,
    "arcmin": 60.0 * 180.0 / math.pi,
    "arcsec": 3600.0 * 180.0 / math.pi,
}

UNIT_SYMBOLS: dict[str, str] = {"rad": "rad", "deg": "deg", "arcmin": "arcmin", "arcsec": "arcsec"}


def unit_factor(unit: str) -> float:
    """Factor from radians to ``unit``; unknown units raise CliError naming the valid ones."""
    try:
        return UNIT_FACTORS[unit]
    except KeyError:
        raise CliError(
            f"--unit must be one of {', '.join(UNIT_FACTORS)}, got {unit!r}"
        ) from None


def check_output_path(path: Path, *, inputs: tuple[Path, ...] = (), force: bool = False) -> Path:
    """Refuse to overwrite an input, or an existing file without ``force``."""
    resolved = path.resolve()
    for source in inputs:
        if source.exists() and resolved == source.resolve():
            raise CliError(f"output {str(path)!r} would overwrite the input {str(source)!r}")
    if path.exists() and not force:
        raise CliError(f"output {str(path)!r} exists; pass --force to overwrite it")
    return path
