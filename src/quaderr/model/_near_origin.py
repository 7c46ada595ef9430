"""Peak candidates and the peak warning where the curve passes close to the origin (a cusp).

Near a cusp next to the origin the slope of ``Im(conj(w) w')`` is below its rounding, so the
stationary point there can be lost; :func:`near_origin_candidates` gives angles that catch it,
:func:`warn_near_origin` says when float64 cannot give the extremes there to the tolerance
(docs/theory.md 6.6a).
"""

from __future__ import annotations

import warnings

import numpy as np
from numpy.typing import NDArray

from quaderr._warnings import QuaderrWarning
from quaderr.model._trig import TWO_PI, error_bound
from quaderr.model.theory import Factorization, _eval_laurent

__all__ = ["near_origin_candidates", "warn_near_origin"]

FloatArray = NDArray[np.float64]
ComplexArray = NDArray[np.complex128]


def near_origin_candidates(
    fac: Factorization, gamma: ComplexArray, order: int
) -> tuple[FloatArray, ComplexArray]:
    """Angles of the roots of ``u^K z`` and of the midpoints of their pairs, and ``w`` there.

    ``nan``-padded ``(B, n)``; the values are ``w`` at those angles (0 where padded).
    """
    roots = fac.roots.reshape(gamma.shape[0], -1)
    count = roots.shape[-1]
    first, second = np.triu_indices(count, 1)
    mids = 0.5 * (roots[:, first] + roots[:, second])
    points = np.concatenate([roots, mids], axis=-1)
    ok = np.isfinite(points) & (points != 0)
    theta = np.where(ok, np.angle(np.where(ok, points, 1.0)), np.nan)
    w = _eval_laurent(gamma, -(order + 1), np.where(ok, theta, 0.0))
    return theta, np.where(ok, w, 0.0)


def warn_near_origin(
    values: FloatArray,
    valid: NDArray[np.bool_],
    w: ComplexArray,
    gamma: ComplexArray,
    maximum: FloatArray,
    minimum: FloatArray,
    skip: NDArray[np.bool_],
    through: NDArray[np.bool_],
    shape: tuple[int, ...],
    caller: str,
    *,
    tol: float,
) -> None:
    """Warn where ``eps`` at an extreme candidate is known only to ``2 sigma_w / |w|``.

    ``sigma_w`` bounds the rounding of ``w`` (and of its coefficients); where the curve passes
    within ``sigma_w / tol`` of the origin, float64 cannot give ``Arg w`` to ``tol``
    (``metrics.PEAK_TOL``) there, so a candidate whose value, within that, may be the maximum or
    the minimum makes both uncertain. The window is the stretch of ``theta`` in which ``|w|``
    stays within twice its value, at least ``2 sqrt(2 |w| / W2)`` wide (``W2 = sum k^2
    |gamma_k|``, ``|w''| <= W2``). Rows with a crossing are skipped (their extremes are the
    limits ``+-pi``); in rows through the origin the gap between the limits ``Arg(+-w')`` and
    the best attained candidate counts too.
    """
    sigma = error_bound(gamma)[:, None]
    size = np.abs(w)
    with np.errstate(divide="ignore", invalid="ignore"):
        unc = np.where(valid, np.minimum(np.pi, 2.0 * sigma / size), 0.0)
    upper = np.max(np.where(valid, values + unc, -np.inf), axis=-1) - maximum
    lower = minimum - np.min(np.where(valid, values - unc, np.inf), axis=-1)
    at_max = np.where(valid & (values == maximum[:, None]), unc, 0.0)
    at_min = np.where(valid & (values == minimum[:, None]), unc, 0.0)
    hidden = np.maximum.reduce(
        [upper, lower, np.max(at_max, axis=-1), np.max(at_min, axis=-1)]
    )
    # A pass through the origin decided within rounding may be a near miss: the limits
    # Arg(+-w') are then not attained, and the extremes lie between them and the best value
    # attained at a candidate.
    top = np.max(np.where(valid, values, -np.inf), axis=-1)
    bottom = np.min(np.where(valid, values, np.inf), axis=-1)
    hidden = np.where(through, np.maximum.reduce([hidden, maximum - top, bottom - minimum]), hidden)
    hidden = np.where(skip, 0.0, np.minimum(hidden, TWO_PI))
    if not np.any(hidden > tol):
        return
    index = int(np.argmax(hidden))
    member = tuple(int(i) for i in np.unravel_index(index, shape))
    where = f" (batch member {member})" if shape else ""
    closest = float(np.min(np.where(valid[index], size[index], np.inf)))
    order = (gamma.shape[-1] - 1) // 2
    k2 = np.arange(-(order + 1), order, dtype=np.float64) ** 2
    w2 = float(np.sum(np.abs(gamma[index]) * k2))
    width = 2.0 * np.sqrt(2.0 * closest / w2) if w2 > 0 else np.inf
    warnings.warn(
        f"{caller}{where}: the curve passes {closest:.3g} from the origin (|w| within twice "
        f"that over a window at least {width:.3g} rad wide), where float64 gives the error only "
        f"to {float(2.0 * sigma[index, 0] / closest):.3g} rad; peak and peak-to-peak are "
        f"uncertain by up to {hidden[index]:.3g} rad",
        QuaderrWarning,
        stacklevel=4,
    )
