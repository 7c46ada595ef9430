"""Sufficient statistics of a Fourier design in O(K) work per sample.

The harmonic fit regresses the two channels on the Fourier design of order ``K``, whose
columns are ``1, cos t, sin t, cos 2t, sin 2t, ..., cos Kt, sin Kt``.  Its normal equations
need the Gram matrix ``G = X^T X`` and the cross-moments ``b = X^T Y``.  Forming ``X^T X``
from the design costs ``(2K + 1)^2`` products per sample; but a product of two columns is a
single frequency again, so the sums

    C_m = sum_n cos(m t_n),   S_m = sum_n sin(m t_n),   m = 0 .. 2K

give every entry of ``G`` (:func:`gram_from_moments`), and ``b`` needs ``2K + 1`` products per
sample and channel.  The columns up to ``K`` come from the Chebyshev recurrence; the moments
above ``K`` from one more product each (``cos (K + j) t = cos Kt cos jt - sin Kt sin jt``),
all of it one small matrix product per block.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from numpy.typing import NDArray

from quaderr.model._kernels import kernels_mode
from quaderr.sensor import _fourier_kernel as _kernel

__all__ = ["FourierMoments", "fourier_rows", "gram_from_moments", "half_angle"]

FloatArray = NDArray[np.float64]

#: Samples per block: ``2K + 2`` rows of 4096 float64 stay in the L2 cache for K <= 30.
BLOCK = 1 << 12
#: Calls of :meth:`FourierMoments.add` with at least this many samples use the compiled
#: kernel when numba is installed (below it, numba's import would cost more than it saves).
COMPILED_MIN = 1 << 16


def half_angle(t: FloatArray, cos: FloatArray, sin: FloatArray) -> None:
    """``cos t``, ``sin t`` into ``cos`` and ``sin`` from one ``tan(t/2)``, no temporaries.

    numpy's ``tan`` is vectorised, its ``sin`` and ``cos`` are not.
    """
    np.multiply(t, 0.5, out=sin)
    np.tan(sin, out=sin)
    np.multiply(sin, sin, out=cos)
    np.add(cos, 1.0, out=cos)
    np.divide(sin, cos, out=sin)  # u / (1 + u^2)
    np.multiply(sin, 2.0, out=sin)  # sin t = 2u / (1 + u^2)
    # cos t = (1 - u^2) / (1 + u^2) = 2 / (1 + u^2) - 1
    np.divide(2.0, cos, out=cos)
    np.subtract(cos, 1.0, out=cos)


def _pair_rows(t: FloatArray, order: int, out: FloatArray) -> FloatArray:
    """``out[k] = (cos kt, sin kt)`` for ``k = 0..K``, shape ``(K + 1, 2, n)``.

    Notes
    -----
    Chebyshev recurrence on both rows at once: ``e^{ikt} = 2 cos t e^{i(k-1)t} - e^{i(k-2)t}``,
    two operations per order and sample pair; ``cos t`` and ``sin t`` come from one
    half-angle tangent.
    """
    n = t.size
    rows = out[:, :, :n]
    rows[0, 0] = 1.0
    rows[0, 1] = 0.0
    if order == 0:
        return rows
    half_angle(t, rows[1, 0], rows[1, 1])
    if order == 1:
        return rows
    two_c = np.multiply(rows[1, 0], 2.0)
    for k in range(2, order + 1):
        np.multiply(two_c, rows[k - 1], out=rows[k])
        rows[k] -= rows[k - 2]
    return rows


def fourier_rows(t: FloatArray, order: int, out: FloatArray | None = None) -> FloatArray:
    """Rows ``cos kt`` (``k = 0..K``) then ``sin kt`` (``k = 0..K``), shape ``(2K + 2, n)``.

    Notes
    -----
    The Chebyshev recurrence of :func:`_pair_rows`, reordered.
    """
    pairs = _pair_rows(t, order, np.empty((order + 1, 2, t.size)))
    rows = np.empty((2 * order + 2, t.size)) if out is None else out[:, : t.size]
    rows[: order + 1] = pairs[:, 0]
    rows[order + 1 :] = pairs[:, 1]
    return rows


def gram_from_moments(cos_sums: FloatArray, sin_sums: FloatArray, order: int) -> FloatArray:
    """The Gram matrix ``X^T X`` of the Fourier design of ``order`` from its moments.

    Parameters
    ----------
    cos_sums, sin_sums : ndarray, shape ``(>= 2K + 1,)``
        ``C_m = sum cos(m t)`` and ``S_m = sum sin(m t)`` for ``m = 0..2K``.
    order : int
        ``K``; the design columns are ``1, cos t, sin t, ..., cos Kt, sin Kt``.

    Returns
    -------
    ndarray, shape ``(2K + 1, 2K + 1)``

    Notes
    -----
    ``cos jt cos kt = (cos (j-k)t + cos (j+k)t) / 2``,
    ``sin jt sin kt = (cos (j-k)t - cos (j+k)t) / 2``,
    ``cos jt sin kt = (sin (j+k)t - sin (j-k)t) / 2``, with ``C_{-m} = C_m`` and
    ``S_{-m} = -S_m``.
    """
    diff, total, sign, weights = _gram_indices(order)
    # gram = sum of the four terms: w0 C_{|j-k|} + w1 C_{j+k} + w2 sign S_{|j-k|} + w3 S_{j+k}
    gram = weights[0] * cos_sums[diff]
    gram += weights[1] * cos_sums[total]
    gram += weights[2] * (sin_sums[diff] * sign)
    gram += weights[3] * sin_sums[total]
    return gram


_GRAM_INDICES: dict[int, tuple[NDArray[np.intp], NDArray[np.intp], FloatArray, FloatArray]] = {}


def _gram_indices(
    order: int,
) -> tuple[NDArray[np.intp], NDArray[np.intp], FloatArray, FloatArray]:
    """Index and weight arrays of :func:`gram_from_moments` for ``order`` (computed once).

    Entry ``(a, b)`` with frequencies ``j, k`` is ``cc = (C_d + C_t) / 2``,
    ``ss = (C_d - C_t) / 2``, ``cs = (S_t - sign S_d) / 2`` or ``sc = (S_t + sign S_d) / 2``
    (``d = |j - k|``, ``t = j + k``, ``sign = sign(j - k)``) as the columns ``a, b`` are cosines
    or sines; the weights select the combination.
    """
    cached = _GRAM_INDICES.get(order)
    if cached is not None:
        return cached
    p = 2 * order + 1
    index = np.arange(p)
    freq = (index + 1) // 2  # 0, 1, 1, 2, 2, ...
    is_sin = (index % 2 == 0) & (index > 0)
    j, k = freq[:, None], freq[None, :]
    diff, total = np.abs(j - k), j + k
    sign = np.sign(j - k).astype(np.float64)
    a_sin, b_sin = is_sin[:, None], is_sin[None, :]
    weights = np.zeros((4, p, p))
    cc, ss = ~a_sin & ~b_sin, a_sin & b_sin
    cs, sc = ~a_sin & b_sin, a_sin & ~b_sin
    weights[0] = 0.5 * (cc | ss)
    weights[1] = 0.5 * cc - 0.5 * ss
    weights[2] = -0.5 * cs + 0.5 * sc
    weights[3] = 0.5 * (cs | sc)
    cached = (diff, total, sign, weights)
    _GRAM_INDICES[order] = cached
    return cached


class FourierMoments:
    """Running moments ``C_m, S_m`` (``m = 0..2K``) and ``X^T Y`` of a Fourier design.

    Parameters
    ----------
    order : int
        ``K``, at least 1.
    channels : int
        Columns of ``Y``.
    compiled : bool or None
        Accumulate with the numba kernel of :mod:`quaderr.sensor._fourier_kernel` (two
        channels): True, False (numpy), or None to follow the package's kernel switch
        (``QUADERR_KERNELS``: ``"auto"`` uses it when numba is installed and a call adds at
        least :data:`COMPILED_MIN` samples, ``"numpy"`` never, ``"numba"`` always).  Both
        give the same sums to rounding.

    Notes
    -----
    Per block of samples one matrix product ``R W`` gives everything: ``R`` holds the rows
    ``cos kt, sin kt`` (``k = 0..K``) of :func:`fourier_rows`, ``W`` the columns
    ``1, cos Kt, sin Kt`` and the channels.  ``R 1`` are the moments up to ``K``;
    ``C_{K+j} = sum (cos Kt cos jt - sin Kt sin jt)`` and
    ``S_{K+j} = sum (sin Kt cos jt + cos Kt sin jt)`` the moments above; ``R Y`` is ``X^T Y``.
    About ``4K + 5 (2K + 2)`` operations per sample instead of ``(2K + 1)^2``.  The compiled
    kernel instead rotates ``e^{ikt} = e^{i(k-1)t} e^{it}`` in an L1-resident block and sums
    as it goes, one fused pass per order.
    """

    def __init__(self, order: int, channels: int, *, compiled: bool | None = None) -> None:
        if order < 1:
            raise ValueError(f"order must be >= 1, got {order}")
        if compiled and not _kernel.AVAILABLE:
            raise ValueError("compiled=True needs numba (pip install 'quaderr[fast]')")
        self.order = order
        self.channels = channels
        #: True: the numba kernel accumulates two channels; False: numpy; None (default):
        #: the kernel when numba is installed, for calls of at least COMPILED_MIN samples.
        self.compiled = compiled
        self.cos_sums = np.zeros(2 * order + 1)
        self.sin_sums = np.zeros(2 * order + 1)
        self.cross = np.zeros((2 * order + 2, channels))  # rows cos 0..K, sin 0..K
        self.yy = np.zeros(channels)
        self._rows = np.empty((order + 1, 2, BLOCK))
        # W^T, rows contiguous: the channels are computed straight into it (no strided copy)
        self._weights = np.empty((3 + channels, BLOCK))
        self._work = np.empty(BLOCK)

    def uses_compiled(self, n_samples: int) -> bool:
        """Whether :meth:`add` of ``n_samples`` samples runs the compiled kernel."""
        compiled = self.compiled
        if compiled is None:
            # the package-wide switch (QUADERR_KERNELS / set_kernels): "numpy" never,
            # "numba" always, "auto" for large calls
            mode = kernels_mode()
            compiled = _kernel.AVAILABLE and (
                mode == "numba" or (mode == "auto" and n_samples >= COMPILED_MIN))
        return bool(compiled) and self.channels == 2

    def add(
        self,
        t: FloatArray,
        ys: FloatArray | Sequence[FloatArray],
        pilot: FloatArray | None = None,
    ) -> None:
        """Add samples ``t`` (n,) with channel values ``ys`` (n, channels) or 1-D per channel.

        With ``pilot`` (3, channels), the channels enter as ``Y - X_1 pilot`` (``X_1``: the
        columns ``1, cos t, sin t``), subtracted here from the rows already computed.
        """
        k_top = self.order
        columns = [ys[:, j] for j in range(ys.shape[1])] if isinstance(ys, np.ndarray) else ys
        if self.uses_compiled(t.size):
            self._add_compiled(t, columns, pilot)
            return
        for start in range(0, t.size, BLOCK):
            tt = t[start : start + BLOCK]
            m = tt.size
            pairs = _pair_rows(tt, k_top, self._rows)
            rows = pairs.reshape(2 * k_top + 2, m)  # cos 0, sin 0, cos 1, sin 1, ...
            weights = self._weights[:, :m]
            weights[0] = 1.0
            weights[1] = pairs[k_top, 0]
            weights[2] = pairs[k_top, 1]
            term = self._work[:m]
            for j, channel in enumerate(columns):
                work = weights[3 + j]  # Y - X_1 pilot, in place
                if pilot is not None:
                    np.subtract(channel[start : start + m], pilot[0, j], out=work)
                    np.multiply(pairs[1, 0], pilot[1, j], out=term)
                    work -= term
                    np.multiply(pairs[1, 1], pilot[2, j], out=term)
                    work -= term
                else:
                    np.copyto(work, channel[start : start + m])
                self.yy[j] += float(np.dot(work, work))
            prod = rows @ weights.T
            c_rows, s_rows = prod[0::2], prod[1::2]
            self.cos_sums[: k_top + 1] += c_rows[:, 0]
            self.sin_sums[: k_top + 1] += s_rows[:, 0]
            # m = K + j, j = 1..K
            self.cos_sums[k_top + 1 :] += c_rows[1:, 1] - s_rows[1:, 2]
            self.sin_sums[k_top + 1 :] += s_rows[1:, 1] + c_rows[1:, 2]
            self.cross[: k_top + 1] += c_rows[:, 3:]
            self.cross[k_top + 1 :] += s_rows[:, 3:]

    def _add_compiled(
        self, t: FloatArray, columns: Sequence[FloatArray], pilot: FloatArray | None
    ) -> None:
        """:meth:`add` by the compiled kernel: ``cos t, sin t`` by numpy, the rest fused."""
        if not hasattr(self, "_trig"):
            self._trig = np.empty((2, COMPILED_MIN))
        shift = np.zeros((3, self.channels)) if pilot is None else np.ascontiguousarray(pilot)
        y0, y1 = (np.ascontiguousarray(channel, dtype=np.float64) for channel in columns)
        for start in range(0, t.size, COMPILED_MIN):  # 2 x 512 KiB of cos t, sin t in L2
            tt = t[start : start + COMPILED_MIN]
            m = tt.size
            c1, s1 = self._trig[0, :m], self._trig[1, :m]
            half_angle(tt, c1, s1)
            _kernel.accumulate(c1, s1, y0[start : start + m], y1[start : start + m], shift,
                               self.order, self.cos_sums, self.sin_sums, self.cross, self.yy)

    def flip(self) -> None:
        """Turn the moments into those of ``-t``: ``S_m -> -S_m``, the sine rows of ``X^T Y``."""
        self.sin_sums *= -1.0
        self.cross[self.order + 1 :] *= -1.0

    def gram(self, order: int | None = None) -> FloatArray:
        """``X^T X`` of the design of ``order`` (default: all of it)."""
        return gram_from_moments(self.cos_sums, self.sin_sums,
                                 self.order if order is None else order)

    def rhs(self) -> FloatArray:
        """``X^T Y`` in the design's column order, shape ``(2K + 1, channels)``."""
        k_top = self.order
        out = np.empty((2 * k_top + 1, self.channels))
        out[0] = self.cross[0]
        out[1::2] = self.cross[1 : k_top + 1]
        out[2::2] = self.cross[k_top + 2 :]
        return out
