"""The budget's metric on batches of units: exact (``error_metrics``), in bounded chunks."""

from __future__ import annotations

import warnings
from collections.abc import Callable, Mapping, Sequence

import numpy as np
from numpy.typing import ArrayLike, NDArray

from quaderr._warnings import JumpUncertaintyWarning
from quaderr.budget.spec import BudgetSpec
from quaderr.model import error_metrics

__all__ = ["DEFAULT_CHUNK", "metric_of", "metric_values"]

FloatArray = NDArray[np.float64]
Progress = Callable[[int], None]

#: Units per call of :func:`~quaderr.model.error_metrics`: large enough to amortise the call,
#: small enough to bound memory (a few MB per chunk).
DEFAULT_CHUNK = 4096


def metric_of(spec: BudgetSpec, offsets: Mapping[str, ArrayLike]) -> FloatArray:
    """The spec's metric (radians) at nominal + ``offsets`` (spec units), exactly.

    Notes
    -----
    ``error_metrics`` gives the peak ``max |eps|``, the peak-to-peak ``sup eps - inf eps`` and
    the rms ``sqrt(mean eps^2)`` of the wrapped error over one turn in closed form (stationary
    points as polynomial roots; Parseval with the dilogarithm), so no angle grid is involved.
    """
    with warnings.catch_warnings():
        if spec.metric != "rms":
            # Uncertain jump positions (near a tangency) affect the DC, harmonics and rms only;
            # peak and peak-to-peak come from the stationary points and are exact regardless.
            # A sweep over a full phase circle passes such tangencies; for rms it is reported.
            warnings.simplefilter("ignore", JumpUncertaintyWarning)
        metrics = error_metrics(spec.distortion(offsets))
    return np.asarray(getattr(metrics, spec.metric), dtype=np.float64)


def metric_values(
    spec: BudgetSpec,
    points: ArrayLike,
    *,
    keys: Sequence[str] | None = None,
    chunk: int = DEFAULT_CHUNK,
    progress: Progress | None = None,
) -> FloatArray:
    """The metric (radians) for many units given as rows of offsets.

    Parameters
    ----------
    spec : BudgetSpec
    points : array_like, shape ``(n, m)``
        Offsets from nominal, column ``j`` for ``keys[j]`` (spec units).
    keys : sequence of str, optional
        The columns' keys; default ``spec.keys``.
    chunk : int
        Units per exact batched evaluation.
    progress : callable, optional
        Called with the number of units finished after each chunk.

    Returns
    -------
    ndarray, shape ``(n,)``
    """
    columns = tuple(spec.keys if keys is None else keys)
    array = np.asarray(points, dtype=np.float64)
    if array.ndim != 2 or array.shape[1] != len(columns):
        raise ValueError(
            f"points must have shape (n, {len(columns)}) for keys {list(columns)}, "
            f"got {array.shape}"
        )
    out = np.empty(array.shape[0])
    for start in range(0, array.shape[0], chunk):
        block = array[start : start + chunk]
        out[start : start + chunk] = metric_of(
            spec, {k: block[:, j] for j, k in enumerate(columns)}
        )
        if progress is not None:
            progress(block.shape[0])
    return out
