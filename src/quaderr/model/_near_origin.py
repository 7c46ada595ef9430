"""Peak candidates and the peak warning where the curve passes close to the origin (a cusp).

Near a cusp next to the origin the slope of ``Im(conj(w) w')`` is below its rounding, so the
stationary point there can be lost; :func:`near_origin_candidates` gives angles that catch it,
:func:`near_origin_hidden` says how far float64 may be off at the extremes there; the rows
where that exceeds the tolerance are recomputed in extended precision
(:mod:`quaderr.model._escalate_peaks`; docs/theory.md 6.6a).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from quaderr.model._trig import TWO_PI, error_bound
from quaderr.model.theory import Factorization, _eval_laurent

__all__ = ["NearOrigin", "near_origin_candidates", "near_origin_hidden"]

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


@dataclass(frozen=True)
class NearOrigin:
    """How far float64 may be off at the extremes next to the origin, per row (flat batch).

    Attributes
    ----------
    hidden : ndarray
        Bound on the error of the maximum or minimum (radians; 0 where none).
    closest : ndarray
        The smallest ``|w|`` at an extreme candidate.
    width : ndarray
        Lower bound ``2 sqrt(2 closest / W2)`` of the window in which ``|w|`` stays within
        twice ``closest``.
    rounding : ndarray
        ``2 sigma_w / closest``: how well float64 knows ``eps`` there.
    """

    hidden: FloatArray
    closest: FloatArray
    width: FloatArray
    rounding: FloatArray

    def message(self, caller: str, where: str, index: int) -> str:
        """The warning's text for row ``index`` (``where`` names the batch member)."""
        return (
            f"{caller}{where}: the curve passes {self.closest[index]:.3g} from the origin (|w| "
            f"within twice that over a window at least {self.width[index]:.3g} rad wide), "
            f"where float64 gives the error only to {self.rounding[index]:.3g} rad and the "
            f"extended-precision path did not decide; peak and peak-to-peak are uncertain by "
            f"up to {self.hidden[index]:.3g} rad"
        )


def near_origin_hidden(
    values: FloatArray,
    valid: NDArray[np.bool_],
    w: ComplexArray,
    gamma: ComplexArray,
    maximum: FloatArray,
    minimum: FloatArray,
    skip: NDArray[np.bool_],
    through: NDArray[np.bool_],
) -> NearOrigin:
    """How far the extremes may be off where ``eps`` at a candidate is known to ``2 sigma_w/|w|``.

    ``sigma_w`` bounds the rounding of ``w`` (and of its coefficients); where the curve passes
    within ``sigma_w / tol`` of the origin, float64 cannot give ``Arg w`` to ``tol``
    (``metrics.PEAK_TOL``) there, so a candidate whose value, within that, may be the maximum or
    the minimum makes both uncertain. The window is the stretch of ``theta`` in which ``|w|``
    stays within twice its value, at least ``2 sqrt(2 |w| / W2)`` wide (``W2 = sum k^2
    |gamma_k|``, ``|w''| <= W2``). Rows with a crossing are skipped (their extremes are the
    limits ``+-pi``); in rows through the origin the gap between the limits ``Arg(+-w')`` and
    the best attained candidate counts too.  Rows whose ``hidden`` exceeds the tolerance go to
    the extended-precision path (:mod:`quaderr.model._escalate_peaks`).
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
    closest = np.min(np.where(valid, size, np.inf), axis=-1, initial=np.inf)
    order = (gamma.shape[-1] - 1) // 2
    k2 = np.arange(-(order + 1), order, dtype=np.float64) ** 2
    w2 = np.sum(np.abs(gamma) * k2, axis=-1)
    with np.errstate(divide="ignore", invalid="ignore"):
        width = np.where(w2 > 0, 2.0 * np.sqrt(2.0 * closest / w2), np.inf)
        rounding = 2.0 * sigma[:, 0] / closest
    return NearOrigin(hidden=hidden, closest=closest, width=width, rounding=rounding)
