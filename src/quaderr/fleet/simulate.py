"""Synthetic fleets: recordings of units whose distortions are given (or drawn from a spec).

Each unit is a CSV file ``unit-00001.csv`` with the columns ``reference`` (turns), ``sin`` and
``cos``: the reference angles cover one turn evenly from a random start, and the signals are
``distortion.signals(theta)`` plus independent Gaussian noise of rms ``noise`` on each channel.
``truth.json`` beside them holds each unit's true distortion.
"""

from __future__ import annotations

import io
import json
import math
import os
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

from quaderr._atomic import atomic_write_text
from quaderr._errors import InputError
from quaderr.model import Distortion

__all__ = ["simulate_recordings", "simulate_spec", "unit_csv"]


def unit_csv(distortion: Distortion, *, samples: int, noise: float,
             rng: np.random.Generator) -> str:
    """CSV text of one simulated unit (see the module docstring)."""
    start = rng.uniform(0.0, 1.0)
    turns = (start + np.arange(samples) / samples) % 1.0
    sin, cos = distortion.signals(2 * math.pi * turns)
    sin = sin + rng.normal(0.0, noise, samples) if noise > 0 else sin
    cos = cos + rng.normal(0.0, noise, samples) if noise > 0 else cos
    buffer = io.StringIO()
    buffer.write("reference,sin,cos\n")
    np.savetxt(buffer, np.column_stack([turns, sin, cos]), fmt="%.17g", delimiter=",")
    return buffer.getvalue()


def simulate_recordings(
    distortions: Distortion,
    out: str | os.PathLike[str],
    *,
    samples: int = 1000,
    noise: float = 1e-4,
    rng: np.random.Generator | int | None = None,
    truth: dict[str, Any] | None = None,
    progress: Callable[[int], None] | None = None,
) -> list[Path]:
    """Write one recording per distortion of a batch into ``out``.

    Parameters
    ----------
    distortions : Distortion
        A batch of shape ``(n_units,)`` (or a single distortion: one unit).
    out : path-like
        Folder for ``unit-NNNNN.csv`` and ``truth.json``; existing unit files are refused.
    samples : int
        Samples per unit (>= 16).
    noise : float
        Rms of the Gaussian noise on each channel, in signal units (>= 0).
    rng : Generator, int or None
        Seed or generator.
    truth : dict, optional
        Extra facts for ``truth.json`` (e.g. the spec's offsets per unit).
    progress : callable, optional
        Called with the number of units written so far.

    Returns
    -------
    list of Path
        The recordings, in order.
    """
    if not isinstance(distortions, Distortion):
        raise TypeError(f"distortions must be a Distortion, got {type(distortions).__name__}")
    if isinstance(samples, bool) or not isinstance(samples, int) or samples < 16:
        raise InputError(f"samples must be an integer >= 16, got {samples!r}")
    if not (isinstance(noise, int | float) and math.isfinite(noise) and noise >= 0):
        raise InputError(f"noise must be a finite number >= 0, got {noise!r}")
    shape = distortions.batch_shape
    if len(shape) > 1:
        raise InputError(f"distortions must be a 1-d batch, got batch shape {shape}")
    n = shape[0] if shape else 1
    folder = Path(out)
    if folder.exists() and not folder.is_dir():
        raise InputError(f"out {str(folder)!r} exists and is not a folder")
    if folder.is_dir() and any(folder.glob("unit-*.csv")):
        raise InputError(f"out {str(folder)!r} already holds simulated units; choose a new "
                         "folder")
    generator = np.random.default_rng(rng)
    width = max(5, len(str(n)))
    paths = []
    units = []
    for i in range(n):
        d = distortions[i] if shape else distortions
        path = folder / f"unit-{i + 1:0{width}d}.csv"
        atomic_write_text(path, unit_csv(d, samples=samples, noise=noise, rng=generator))
        paths.append(path)
        units.append({"name": path.name, "distortion": d.describe()})
        if progress is not None:
            progress(i + 1)
    record = {"samples": samples, "noise": noise, "units": units, **(truth or {})}
    atomic_write_text(folder / "truth.json", json.dumps(record, indent=1, allow_nan=False))
    return paths


def simulate_spec(
    spec: Any,
    units: int,
    out: str | os.PathLike[str],
    *,
    samples: int = 1000,
    noise: float = 1e-4,
    rng: np.random.Generator | int | None = None,
    progress: Callable[[int], None] | None = None,
) -> list[Path]:
    """Write ``units`` recordings whose distortions are drawn from a tolerance spec.

    Parameters
    ----------
    spec : quaderr.budget.BudgetSpec
        The tolerance spec (:func:`quaderr.budget.load_spec`); its ``sample(n, rng=...)``
        draws the offsets from nominal and ``distortion(offsets)`` makes the batch.
    units : int
        Number of units (>= 1).
    out, samples, noise, rng, progress
        As for :func:`simulate_recordings`; one generator draws the distortions, then the
        reference starts and the noise.

    Returns
    -------
    list of Path
    """
    if isinstance(units, bool) or not isinstance(units, int) or units < 1:
        raise InputError(f"units must be an integer >= 1, got {units!r}")
    generator = np.random.default_rng(rng)
    offsets = spec.sample(units, rng=generator)
    distortions = spec.distortion(offsets)
    truth = {"offsets": {key: np.asarray(value, dtype=float).tolist()
                         for key, value in offsets.items()}}
    return simulate_recordings(distortions, out, samples=samples, noise=noise, rng=generator,
                               truth=truth, progress=progress)
