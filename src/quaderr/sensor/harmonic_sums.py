"""Sufficient statistics of the harmonic fit (:class:`HarmonicSums`), accumulated over chunks.

``X^T X`` from the O(K) Fourier moments, ``X^T Y'`` and ``Y'^T Y'`` about a pilot first-order
fit, the occupancy of the reference angle, and the nested solves of every order from one
Cholesky factor.  Used by :mod:`~quaderr.sensor.harmonic`; imports only numpy and scipy.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
import scipy.linalg
from numpy.typing import NDArray

from quaderr.sensor import _fourier_kernel as _kernel
from quaderr.sensor.fourier import FourierMoments
from quaderr.sensor.lstsq import (
    ARC_BINS,
    CHUNK,
    EPS,
    angle_histogram,
    fourier_design,
    solve_gram,
)

__all__ = ["RESOLVED", "DirectRSS", "HarmonicSums"]

FloatArray = NDArray[np.float64]

#: Safety factor of the rounding bound of the one-pass RSS (see :meth:`HarmonicSums.rss_floor`).
_RSS_ROUNDING = 32.0
#: A one-pass RSS counts as resolved when it is this many times its rounding bound (the
#: bound is itself ~20x the measured rounding, so a resolved RSS is good to about 0.5 %).
RESOLVED = 10.0

#: ``direct_rss(coef, order, direction)``: per-channel RSS from the samples themselves.
DirectRSS = Callable[[FloatArray, int, int], FloatArray]


class HarmonicSums:
    """Sufficient statistics of the harmonic fit against the reference *as recorded*.

    ``G = X^T X``, ``b = X^T Y'`` and ``Y'^T Y'`` for the Fourier design of ``order``
    (columns ``1, cos r, sin r, ..., cos Kr, sin Kr`` of the recorded reference ``r``), both
    channels ``Y = (Sin, Cos)``, and the occupancy of ``r`` for the partial-arc check; every
    lower order's sums are the leading blocks.  ``Y' = Y - X_1 P`` is taken about a *pilot*
    first-order fit ``P`` (offset and fundamental, from the first block whose own first-order
    design is well conditioned), which every candidate model contains: the coefficients are
    ``P + G^{-1} b`` and ``RSS = Y'^T Y' - b^T G^{-1} b`` loses digits only in proportion to
    ``|Y'|^2 / RSS`` (harmonics plus noise over noise) rather than ``|Y|^2 / RSS``.  Blocks
    before the pilot is set are shifted onto it when it is.
    """

    def __init__(self, order: int) -> None:
        p = 2 * order + 1
        self.order = order
        self.moments = FourierMoments(order, 2)
        self._rhs_shift = np.zeros((p, 2))  # moves blocks added before the pilot onto it
        self._yy_shift = np.zeros(2)
        self.pilot = np.zeros((3, 2))
        self.has_pilot = False
        # Occupancy of the 0.1 deg bins of a turn; the counts stop once every bin is filled
        # (all the partial-arc check needs).
        self.histogram = np.zeros(ARC_BINS, dtype=np.int64)
        self._arc_full = False
        self.n = 0
        self.scale = 0.0  # max |Sin|, |Cos|: the size of the samples
        self._cached: tuple[FloatArray, FloatArray] | None = None  # (G, b) until the next change

    def _statistics(self) -> tuple[FloatArray, FloatArray]:
        if self._cached is None:
            self._cached = (self.moments.gram(), self.moments.rhs() + self._rhs_shift)
        return self._cached

    @property
    def gram(self) -> FloatArray:
        """``G = X^T X`` from the moments ``sum cos(m r)``, ``sum sin(m r)`` (O(K) per sample)."""
        return self._statistics()[0]

    @property
    def rhs(self) -> FloatArray:
        """``b = X^T Y'``."""
        return self._statistics()[1]

    @property
    def yy(self) -> FloatArray:
        """``Y'^T Y'`` per channel."""
        return self.moments.yy + self._yy_shift

    def add(self, sin: FloatArray, cos: FloatArray, reference: FloatArray) -> None:
        """Add a chunk of checked float64 samples of equal length."""
        self._cached = None
        for start in range(0, reference.size, CHUNK):
            t = reference[start:start + CHUNK]
            channels = (sin[start:start + CHUNK], cos[start:start + CHUNK])
            for channel in channels:
                if channel.size:  # max |y| without a temporary
                    self.scale = max(self.scale, float(np.max(channel)),
                                     -float(np.min(channel)))
            if not self.has_pilot:
                self._try_pilot(fourier_design(t, 1), np.stack(channels, axis=1))
            self.moments.add(t, channels, self.pilot if self.has_pilot else None)
            if not self._arc_full:  # once every bin is filled, the coverage is complete
                if self.moments.uses_compiled(t.size):  # the same bins, compiled
                    _kernel.add_histogram(np.ascontiguousarray(t), self.histogram)
                else:
                    self.histogram += angle_histogram(t)
                self._arc_full = bool(np.all(self.histogram > 0))
        self.n += reference.size

    def _try_pilot(self, design1: FloatArray, ys: FloatArray) -> None:
        if design1.shape[0] < 8:
            return
        g3 = design1.T @ design1
        if not np.linalg.cond(g3) < 1e4:
            return
        pilot = np.asarray(np.linalg.solve(g3, design1.T @ ys), dtype=np.float64)
        if self.moments.cos_sums[0] > 0:  # shift the sums already accumulated onto Y - X_1 P
            gram, rhs = self.gram, self.rhs
            self._yy_shift += -2.0 * np.einsum("ij,ij->j", pilot, rhs[:3]) + np.einsum(
                "ij,ik,kj->j", pilot, gram[:3, :3], pilot
            )
            self._rhs_shift -= gram[:, :3] @ pilot
        self.pilot = pilot
        self.has_pilot = True
        self._cached = None

    def flip(self) -> None:
        """Turn the sums into those against ``t = -reference`` (in place).

        ``cos kt = cos kr``, ``sin kt = -sin kr``: ``X_t = X D`` with
        ``D = diag(1, 1, -1, 1, -1, ...)``, so ``G -> D G D`` (the moments ``S_m`` change
        sign), ``b -> D b``, ``P -> D P``; ``Y'^T Y'`` and the covered arc do not change.
        """
        d = np.ones(2 * self.order + 1)
        d[2::2] = -1.0
        if self._cached is not None:  # the same change, on the cached G and b
            gram, rhs = self._cached
            self._cached = (gram * d[:, None] * d[None, :], rhs * d[:, None])
        self.moments.flip()
        self._rhs_shift *= d[:, None]
        self.pilot *= d[:3, None]

    def solve(self, p: int) -> tuple[FloatArray, float]:
        """Coefficients ``(p, 2)`` of the model with the first ``p`` columns, and its RSS."""
        rhs = self.rhs[:p]
        relative = solve_gram(self.gram[:p, :p], rhs)
        rss = float(np.sum(self.yy - np.einsum("ij,ij->j", rhs, relative)))
        coef = relative.copy()
        coef[:3] += self.pilot
        return coef, rss

    def channel_rss(self, p: int, coef: FloatArray) -> FloatArray:
        """RSS per channel (Sin, Cos) of the model ``coef`` (from :meth:`solve`)."""
        relative = coef.copy()
        relative[:3] -= self.pilot
        return np.asarray(self.yy - np.einsum("ij,ij->j", self.rhs[:p], relative))

    def rss_floor(
        self, p: int | FloatArray, cond: float | FloatArray | None = None
    ) -> FloatArray:
        """Per channel, the RSS below which :meth:`channel_rss` is rounding, not noise.

        ``p`` and ``cond`` may be columns ``(m, 1)`` of several orders: rows ``(m, 2)``.

        Notes
        -----
        ``RSS = Y'^T Y' - b^T G^{-1} b`` subtracts two numbers of size ``Y'^T Y'``.  With the
        condition number ``kappa`` of ``G`` the solve and the products carry a relative error
        of about ``p kappa eps`` (normal equations; Higham, *Accuracy and Stability*, 20.4),
        so the difference is uncertain by about ``p kappa eps Y'^T Y'``.  The factor
        :data:`_RSS_ROUNDING` = 32 covers the block-wise summation; measured: ``22 eps
        Y'^T Y'`` at ``p = 7``, ``kappa = 2``, against a floor of ``450 eps Y'^T Y'``.
        """
        if cond is None:
            cond = float(np.linalg.cond(self.gram[: int(p), : int(p)]))
        return np.asarray(_RSS_ROUNDING * p * cond * EPS * np.maximum(self.yy, 0.0))

    def block_cond(self, p: int) -> float:
        """Condition number of the leading ``p x p`` block of ``G`` (as :meth:`nested` has it)."""
        values = np.linalg.eigvalsh(self.gram[:p, :p])
        return float(values[-1] / values[0]) if values[0] > 0 else float("inf")

    def cond_bound(self, k_top: int) -> float | None:
        """An upper bound of the condition numbers of the designs of orders ``1..k_top``.

        None unless it is at most 1e10 (then every order is below the cut of the automatic
        choice); the bound holds for the values :meth:`nested` and :meth:`block_cond` compute.

        Notes
        -----
        By Cauchy's interlacing theorem a leading block ``G_p`` of ``G_P`` has
        ``lambda_min(G_P) <= lambda_min(G_p)`` and ``lambda_max(G_p) <= lambda_max(G_P)``, so
        ``cond(G_p) <= cond(G_P)``: one eigendecomposition instead of one per order.  The
        computed eigenvalues carry an error of at most about ``p eps lambda_max`` (a backward
        stable solver); the bound widens both ends by ``delta = 64 p eps lambda_max``, which
        covers the rounding of every block's own computed values.
        """
        p = 2 * k_top + 1
        values = np.linalg.eigvalsh(self.gram[:p, :p])
        low, high = float(values[0]), float(values[-1])
        delta = 64.0 * p * EPS * high
        if not low - delta > 0.0:
            return None
        bound = (high + delta) / (low - delta)
        return bound if bound <= 1e10 else None

    def nested(
        self, k_top: int, cond: FloatArray | None = None
    ) -> tuple[FloatArray, FloatArray | None]:
        """Condition numbers of the designs of orders ``1..k_top`` and their one-pass RSS.

        Returns ``cond`` (``k_top``,) and, per channel, ``RSS_k = Y'^T Y' - |L_k^{-1} b_k|^2``
        (``k_top, 2``) for the orders below the first with ``cond > 1e10``, or None when the
        Cholesky factorisation fails (then :meth:`solve` per order).

        Notes
        -----
        The Cholesky factor of a leading block of ``G`` is the leading block of the factor
        ``L`` of ``G``, and forward substitution is causal, so ``c = L^{-1} b`` holds every
        order at once: ``b_k^T G_k^{-1} b_k = sum_{i < 2k+1} c_i^2``.  The condition numbers
        (``lambda_max / lambda_min`` of each leading block, equal to the 2-norm condition
        number of a positive definite matrix) come from ``eigvalsh`` of each block at its own size
        (``sum p_k^3`` work, about a quarter of one batched call on blocks padded to the top
        size).  ``cond`` given (e.g. bounds from :meth:`cond_bound`) replaces them.
        """
        gram, rhs = self._statistics()
        sizes = 2 * np.arange(1, k_top + 1) + 1
        if cond is None:
            eig = np.empty((k_top, 2))  # (lambda_min, lambda_max) of each leading block
            for i, p in enumerate(sizes):
                values = np.linalg.eigvalsh(gram[:p, :p])
                eig[i] = values[0], values[-1]
            with np.errstate(divide="ignore", invalid="ignore"):
                cond = np.where(eig[:, 0] > 0, eig[:, -1] / eig[:, 0], np.inf)
        good = int(np.argmax(~(cond <= 1e10))) if not np.all(cond <= 1e10) else k_top
        if good == 0:
            return cond, None
        p_good = int(sizes[good - 1])
        try:
            factor = np.linalg.cholesky(gram[:p_good, :p_good])
        except np.linalg.LinAlgError:
            return cond, None
        c = scipy.linalg.solve_triangular(factor, rhs[:p_good], lower=True)
        explained = np.cumsum(c * c, axis=0)[sizes[:good] - 1]
        rss = np.full((k_top, 2), np.nan)
        rss[:good] = self.yy[None, :] - explained
        return cond, rss
