"""The budget's metric on batches of units: exact (``error_metrics``), in bounded chunks."""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence

import numpy as np
from numpy.typing import ArrayLike, NDArray

from quaderr.budget.spec import BudgetSpec
from quaderr.model import Distortion, error_metrics
from quaderr.model.metrics import error_extrema

__all__ = ["DEFAULT_CHUNK", "exact_metric", "metric_of", "metric_values"]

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
    return exact_metric(spec.distortion(offsets), spec.metric)


def exact_metric(d: Distortion, metric: str) -> FloatArray:
    """``metric`` (peak, peak_to_peak or rms; radians) of the distortion(s) ``d``, exactly.

    The peaks come from :func:`~quaderr.model.metrics.error_extrema` (the same code as
    ``error_metrics``, without the harmonic components and the Parseval sum it does not need),
    the rms from :func:`~quaderr.model.error_metrics`.
    """
    if metric == "rms":
        return np.asarray(error_metrics(d).rms, dtype=np.float64)
    return np.asarray(getattr(error_extrema(d), metric), dtype=np.float64)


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
