"""The joint fit of a signal model whose parameters move linearly between window centres.

Fitting each window on its own with constant parameters is biased when the parameters drift
inside the window: the drift is a ramp in time, and a ramp over whole periods projects onto
the fundamental.  :func:`fit_piecewise_linear` fits instead the model that the windowed
calibration uses, the Fourier coefficients of both channels interpolated linearly between the
centres (the "hat" functions of linear interpolation), to all samples at once by linear least
squares against a known angle.  The normal equations are block-tridiagonal (each sample
touches two neighbouring centres) and are accumulated segment by segment.  Pure computation.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.linalg import LinAlgError, cho_factor, cho_solve

from quaderr._errors import InputError

__all__ = ["PiecewiseLinearFit", "fit_piecewise_linear", "segments"]

FloatArray = NDArray[np.float64]
ComplexArray = NDArray[np.complex128]

#: Samples per block of the accumulation.
_BLOCK = 1 << 15


def segments(
    position: ArrayLike, centres: FloatArray, reach: float
) -> tuple[NDArray[np.int64], FloatArray]:
    """Segment ``j`` and weight ``w`` of every position: ``(1 - w)`` on ``j``, ``w`` on ``j+1``.

    ``w`` is clipped to ``[-reach, 1 + reach]``: the end segments continue linearly for
    ``reach`` times their spacing, then hold.
    """
    t = np.asarray(position, dtype=np.float64).ravel()
    j = np.clip(np.searchsorted(centres, t, side="right") - 1, 0, centres.size - 2)
    w = np.clip((t - centres[j]) / (centres[j + 1] - centres[j]), -reach, 1.0 + reach)
    return j.astype(np.int64), np.asarray(w)


def _basis(theta: FloatArray, order: int) -> FloatArray:
    """Columns ``1, cos theta, sin theta, ..., cos K theta, sin K theta``."""
    out = np.empty((theta.size, 2 * order + 1))
    out[:, 0] = 1.0
    c1, s1 = np.cos(theta), np.sin(theta)
    ck, sk = c1, s1
    for k in range(1, order + 1):
        out[:, 2 * k - 1], out[:, 2 * k] = ck, sk
        ck, sk = ck * c1 - sk * s1, sk * c1 + ck * s1
    return out


@dataclass(frozen=True, eq=False)
class PiecewiseLinearFit:
    """Result of :func:`fit_piecewise_linear`.

    Attributes
    ----------
    laurent : ndarray, complex, shape ``(w, 2K + 1)``
        Laurent coefficients ``gamma_{-K..K}`` of ``Cos + i Sin`` against the angle, per centre.
    cos_coef, sin_coef : ndarray, shape ``(w, 2K + 1)``
        Fourier coefficients ``[c0, a1, b1, ..., aK, bK]`` of each channel per centre.
    cos_stderr, sin_stderr : ndarray, shape ``(w, 2K + 1)``
        Their standard errors.
    noise_rms : tuple of float
        Residual rms of (Sin, Cos).
    """

    laurent: ComplexArray
    cos_coef: FloatArray
    sin_coef: FloatArray
    cos_stderr: FloatArray
    sin_stderr: FloatArray
    noise_rms: tuple[float, float]


def fit_piecewise_linear(
    sin: ArrayLike,
    cos: ArrayLike,
    angle: ArrayLike,
    position: ArrayLike,
    centres: ArrayLike,
    *,
    harmonics: int,
    reach: float = 0.5,
) -> PiecewiseLinearFit:
    """Least-squares fit of per-centre Fourier coefficients interpolated linearly in position.

    Parameters
    ----------
    sin, cos : array_like, shape ``(n,)``
    angle : array_like, shape ``(n,)``
        The angle ``theta`` the model is a function of (the reference, or an estimate).
    position : array_like, shape ``(n,)``
        Sample position (index or time) on the axis of ``centres``.
    centres : array_like, shape ``(w,)``
        Strictly increasing, ``w >= 2``.
    harmonics : int
        ``K``.
    reach : float
        Extrapolation of the end segments (see :func:`segments`).

    Notes
    -----
    Each channel is modelled as ``y(t) = sum_j h_j(t) sum_b c_{j,b} B_b(theta)`` with ``h_j``
    the hat functions (``h_j = 1 - w``, ``h_{j+1} = w`` on segment ``j``) and ``B_b`` the Fourier
    basis of order ``K``; the normal matrix ``X^T X`` has the blocks
    ``sum (1-w)^2 B^T B``, ``sum w (1-w) B^T B`` and ``sum w^2 B^T B`` of each segment.
    Standard errors are ``s sqrt(diag((X^T X)^-1))`` with ``s^2`` the residual variance of the
    channel on ``n - w (2K + 1)`` degrees of freedom.  The Laurent coefficients follow from
    ``gamma_0 = c0 + i s0``, ``gamma_{+-k} = ((a_k +- d_k) + i (c_k -+ b_k)) / 2`` with
    ``Cos = ... + a_k cos k theta + b_k sin k theta`` and ``Sin = ... + c_k cos + d_k sin``.
    """
    s = np.asarray(sin, dtype=np.float64).ravel()
    c = np.asarray(cos, dtype=np.float64).ravel()
    theta = np.asarray(angle, dtype=np.float64).ravel()
    nodes = np.asarray(centres, dtype=np.float64).ravel()
    k = int(harmonics)
    b = 2 * k + 1
    size = nodes.size * b
    j, w = segments(position, nodes, reach)
    if not (s.size == c.size == theta.size == j.size):
        raise InputError("sin, cos, angle and position must have equal lengths")
    if s.size <= size:
        raise InputError(f"{s.size} samples are too few for {nodes.size} windows of "
                         f"{b} coefficients per channel")
    gram = np.zeros((size, size))
    moment = np.zeros((size, 2))
    square = np.zeros(2)
    order = np.argsort(j, kind="stable")
    bounds = np.searchsorted(j[order], np.arange(nodes.size))
    for seg in range(nodes.size - 1):
        rows = order[bounds[seg]:bounds[seg + 1]]
        lo, hi = seg * b, (seg + 2) * b
        for start in range(0, rows.size, _BLOCK):
            pick = rows[start:start + _BLOCK]
            basis = _basis(theta[pick], k)
            weight = w[pick][:, None]
            design = np.concatenate([(1.0 - weight) * basis, weight * basis], axis=1)
            values = np.stack([s[pick], c[pick]], axis=1)
            gram[lo:hi, lo:hi] += design.T @ design
            moment[lo:hi] += design.T @ values
            square += np.sum(values * values, axis=0)
    try:
        factor = cho_factor(gram)
    except LinAlgError:
        raise InputError("the windows' joint fit is singular: a window holds too few samples "
                         "or too little of the turn") from None
    coef = cho_solve(factor, moment)
    inverse_diag = np.diag(cho_solve(factor, np.eye(size)))
    dof = max(s.size - size, 1)
    variance = np.maximum(square - np.sum(coef * moment, axis=0), 0.0) / dof
    stderr = np.sqrt(np.outer(inverse_diag, variance))
    sin_coef = coef[:, 0].reshape(nodes.size, b)
    cos_coef = coef[:, 1].reshape(nodes.size, b)
    laurent = np.zeros((nodes.size, b), dtype=np.complex128)
    laurent[:, k] = cos_coef[:, 0] + 1j * sin_coef[:, 0]
    for m in range(1, k + 1):
        a_, b_ = cos_coef[:, 2 * m - 1], cos_coef[:, 2 * m]
        c_, d_ = sin_coef[:, 2 * m - 1], sin_coef[:, 2 * m]
        laurent[:, k + m] = 0.5 * ((a_ + d_) + 1j * (c_ - b_))
        laurent[:, k - m] = 0.5 * ((a_ - d_) + 1j * (c_ + b_))
    return PiecewiseLinearFit(
        laurent=laurent, cos_coef=cos_coef, sin_coef=sin_coef,
        cos_stderr=stderr[:, 1].reshape(nodes.size, b),
        sin_stderr=stderr[:, 0].reshape(nodes.size, b),
        noise_rms=(math.sqrt(float(variance[0])), math.sqrt(float(variance[1]))),
    )
