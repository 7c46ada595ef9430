"""Compiled kernel of :class:`~quaderr.sensor.fourier.FourierMoments` (optional, numba).

One fused loop per block of samples: the channels about the pilot, ``Y'^T Y'``, the moments
``C_m, S_m`` (``m = 0..2K``) and the cross-moments ``X^T Y'``, with ``e^{ikt}`` by complex
rotation kept in a block-sized buffer (L1-resident) instead of ``2K + 2`` rows of numpy
temporaries.  ``cos t`` and ``sin t`` come from numpy (vectorised) before the call.  Measured
on 10^6 samples at K = 15: 37 ns/sample against 75 for the numpy path.

:data:`AVAILABLE` is False when numba is not installed (the ``fast`` extra); the numpy path of
:mod:`~quaderr.sensor.fourier` is then used, and it is the tested reference of this one (equal
to 1e-12 relative, both checked against the direct design products).  Setting the environment
variable ``QUADERR_NO_NUMBA=1`` selects the numpy path even with numba installed.
"""

from __future__ import annotations

import importlib.util
import math
from typing import Any

import numpy as np
from numpy.typing import NDArray

__all__ = ["AVAILABLE", "accumulate", "add_histogram"]

FloatArray = NDArray[np.float64]

#: Samples per inner block: four float64 buffers of 512 stay in the L1 cache.
_INNER = 512


def _wanted() -> bool:
    """Whether numba is installed (the ``fast`` extra)."""
    return importlib.util.find_spec("numba") is not None


#: Whether the compiled kernel can be used (numba installed).  numba is imported and the
#: kernel compiled (or loaded from numba's cache) only on first use.  Whether it IS used is
#: the switch of :mod:`quaderr.model._kernels` (``QUADERR_KERNELS``), as for every kernel.
AVAILABLE = _wanted()
_COMPILED: list[Any] = []


def _compile() -> Any:
    import numba

    @numba.njit(cache=True, nogil=True, fastmath={"reassoc", "contract"})
    def kernel(  # pragma: no cover - compiled; covered through accumulate()
        cos1: FloatArray,
        sin1: FloatArray,
        y0: FloatArray,
        y1: FloatArray,
        pilot: FloatArray,
        order: int,
        cos_sums: FloatArray,
        sin_sums: FloatArray,
        cross: FloatArray,
        yy: FloatArray,
    ) -> None:
        # two channels y0, y1; one pass per order over an L1-resident inner block
        n = cos1.size
        top = 2 * order + 1
        re = np.empty(_INNER)
        im = np.empty(_INNER)
        w0 = np.empty(_INNER)
        w1 = np.empty(_INNER)
        a0, b0, c0 = pilot[0, 0], pilot[1, 0], pilot[2, 0]
        a1, b1, c1 = pilot[0, 1], pilot[1, 1], pilot[2, 1]
        for start in range(0, n, _INNER):
            m = min(_INNER, n - start)
            q0 = 0.0
            q1 = 0.0
            for i in range(m):
                c = cos1[start + i]
                s = sin1[start + i]
                v0 = y0[start + i] - a0 - b0 * c - c0 * s
                v1 = y1[start + i] - a1 - b1 * c - c1 * s
                w0[i] = v0
                w1[i] = v1
                q0 += v0 * v0
                q1 += v1 * v1
                re[i] = 1.0
                im[i] = 0.0
            yy[0] += q0
            yy[1] += q1
            for k in range(order + 1):
                sc = 0.0
                ss = 0.0
                x0c = 0.0
                x0s = 0.0
                x1c = 0.0
                x1s = 0.0
                for i in range(m):
                    a = re[i]
                    b = im[i]
                    sc += a
                    ss += b
                    x0c += w0[i] * a
                    x0s += w0[i] * b
                    x1c += w1[i] * a
                    x1s += w1[i] * b
                    c = cos1[start + i]
                    s = sin1[start + i]
                    re[i] = a * c - b * s  # e^{i(k+1)t} = e^{ikt} e^{it}
                    im[i] = b * c + a * s
                cos_sums[k] += sc
                sin_sums[k] += ss
                cross[k, 0] += x0c
                cross[k, 1] += x1c
                cross[order + 1 + k, 0] += x0s
                cross[order + 1 + k, 1] += x1s
            for k in range(order + 1, top):
                sc = 0.0
                ss = 0.0
                for i in range(m):
                    a = re[i]
                    b = im[i]
                    sc += a
                    ss += b
                    c = cos1[start + i]
                    s = sin1[start + i]
                    re[i] = a * c - b * s
                    im[i] = b * c + a * s
                cos_sums[k] += sc
                sin_sums[k] += ss

    @numba.njit(cache=True, nogil=True, error_model="numpy")
    def histogram(  # pragma: no cover - compiled; covered through add_histogram()
        angles: FloatArray, scale: float, bins: int, counts: NDArray[np.int64]
    ) -> None:
        # the numpy path of angle_histogram: floor(a * scale) mod bins, counted
        for i in range(angles.size):
            j = np.int64(math.floor(angles[i] * scale))
            if j < 0 or j >= bins:  # the integer modulo only off the first turn: it is slow
                j = j % bins
            counts[j] += 1

    return kernel, histogram


def add_histogram(angles: FloatArray, counts: NDArray[np.int64]) -> None:
    """Add the :func:`~quaderr.sensor.lstsq.angle_histogram` of ``angles`` to ``counts``.

    ``angles``: 1-D float64, finite; ``counts``: int64 (ARC_BINS,), in place.  One compiled
    loop, the same bins as the numpy path (the same product, floor and modulo).
    """
    if not AVAILABLE:  # pragma: no cover - callers check AVAILABLE
        raise RuntimeError("the compiled histogram needs numba")
    if not _COMPILED:
        _COMPILED.append(_compile())
    bins = counts.size
    _COMPILED[0][1](angles, bins / (2 * math.pi), bins, counts)


def accumulate(
    cos1: FloatArray,
    sin1: FloatArray,
    y0: FloatArray,
    y1: FloatArray,
    pilot: FloatArray,
    order: int,
    cos_sums: FloatArray,
    sin_sums: FloatArray,
    cross: FloatArray,
    yy: FloatArray,
) -> None:
    """Add a block to the sums in place (see :class:`~quaderr.sensor.fourier.FourierMoments`).

    ``cos1, sin1``: ``cos t, sin t`` (n,); ``y0, y1``: the two channels (n,), contiguous;
    ``pilot`` (3, 2), zeros for none; ``cross`` (2K + 2, 2), rows ``cos 0..K`` then
    ``sin 0..K``; ``yy`` (2,).
    """
    if not AVAILABLE:  # pragma: no cover - callers check AVAILABLE
        raise RuntimeError("the compiled Fourier kernel needs numba")
    if not _COMPILED:
        _COMPILED.append(_compile())
    _COMPILED[0][0](cos1, sin1, y0, y1, pilot, order, cos_sums, sin_sums, cross, yy)
