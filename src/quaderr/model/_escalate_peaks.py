"""Extremes of the error from the parameters in extended precision (docs/theory.md 6.6a, 6.9).

Where a curve passes within about ``1e6`` rounding bounds of the origin, float64 knows ``eps``
at the extreme candidates there only to ``2 sigma_w / |w|`` (the rounding of the Laurent
coefficients alone), and the stationary point of the dip may be lost.  For those members
(:func:`quaderr.model._near_origin.near_origin_hidden` flags them) :func:`escalated_extremes`
recomputes the extremes from the exact float64 parameters with :mod:`quaderr.model._extended`
(mpmath, imported lazily on this path only):

* every stationary point: the arguments of the roots of ``Im(conj(w) w')`` on the unit circle,
  found at ``dps`` digits (complete by construction: every real zero is such a root; the
  double root at a pass through the origin is divided out first);
* every jump: the real zeros of ``Im w`` with ``Re w < 0``, decided by the sign of ``Im w`` at
  points between the candidate roots where it is larger than its rounding;
* every pass through the origin (a root of ``u^K z`` at which ``|w|`` is below the rounding):
  the precision is raised, and only at ``MAX_DPS`` is it taken as a pass, with the one-sided
  limits ``Arg(+-w')``;

and ``eps`` at each of them and at the float64 candidates, each known to ``2 sigma / |w|``
with ``sigma = (2K + 6) 10^-dps sum|gamma|`` (a bound of the rounding at ``dps`` digits).
A value is used only where that is below ``tol / 100``; where one is not, or a sign cannot be
decided, the precision is doubled (40, 80, 160 digits).  Every value is ``eps`` at a real
angle (or a limit of it), so none can pass the supremum, and the stationary points are all
there: the result is the supremum and infimum.  The width of the window in which each is
reached within ``tol`` is returned with them (``2 sqrt(2 tol / |eps''|)`` at a stationary
point, ``tol / |eps'|`` at a jump, ``2 tol |w'| / |w''|`` for a limit at the origin), for the
caller's warning when it is below the float64 resolution of ``theta``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from types import ModuleType
from typing import Any

import numpy as np
from numpy.typing import NDArray

from quaderr._errors import InputError
from quaderr.model._trig import EPS, error_bound
from quaderr.model.distortion import Distortion
from quaderr.model.theory import _eval_laurent

__all__ = ["MAX_DPS", "EscalatedExtremes", "escalated_extremes"]

FloatArray = NDArray[np.float64]

#: Highest precision tried (decimal digits; 40, 80, 160).  At 160 digits ``eps`` is known to
#: ``tol / 100`` wherever ``|w| >= ~1e-148 sum|gamma|``; a dip closer to the origin than that
#: is ``2 sqrt(2 tol |w| / |w''|) < 1e-77`` rad wide, far below any float64 resolution, and is
#: left to the caller's warning.
MAX_DPS = 160
#: A value of ``eps`` is used where its rounding bound ``2 sigma / |w|`` is at most ``tol`` times
#: this (so the extremes are exact to ``tol / 100``); elsewhere the precision is raised.
VALUE_SHARE = 0.01
#: ``sigma = SIGMA_TERMS(K) 10^-dps sum|gamma|`` bounds the rounding of ``w`` (and of ``Im w``) at
#: ``dps`` digits: mpmath carries ``prec >= 3.32 dps`` bits, a unit roundoff ``u <= 10^-dps / 8``;
#: each coefficient is a sum of at most 6 terms of at most 3 rounded operations, whose moduli
#: are bounded by ``sum|gamma|`` (``A e^{i phi} = gamma_1 + conj gamma_-1`` and the like), so it
#: is off by ``<= 24 u sum|gamma|``; Horner over ``2K + 1`` coefficients adds ``<= (2K + 1) 4 u
#: sum|gamma|`` (a complex product and sum per step, ``|u| = 1``).  In all ``(8K + 28) u <=
#: (K + 4) 10^-dps sum|gamma|``; the factor ``2K + 6`` keeps a margin of at least 1.6.  A sign
#: of ``Im w`` or of ``Re w`` is trusted where its modulus exceeds ``sigma``; ``|w| <= sigma`` is
#: a pass through the origin within the precision.


def sigma_terms(order: int) -> int:
    """The factor ``2K + 6`` of ``sigma`` (see above)."""
    return 2 * order + 6



@dataclass(frozen=True)
class EscalatedExtremes:
    """The extremes of one member from extended precision.

    Attributes
    ----------
    maximum, minimum : float
        ``sup eps`` and ``inf eps`` (radians), exact to ``tol / 100`` where ``resolved``.
    window : float
        Width (radians) of the narrower of the windows in which ``eps`` comes within ``tol`` of
        the maximum or of the minimum (``inf`` where not narrow).
    resolved : bool
        False where even ``MAX_DPS`` digits did not decide (``reason`` says what); the caller
        keeps its float64 values and warns.
    dps : int
        The precision that decided.
    closest : float
        The smallest ``|w|`` met at a candidate (for the caller's message).
    jumps : bool
        Whether the error jumps across ``+-pi`` (the extremes are then ``+-pi``).
    reason : str
        Empty where resolved.
    """

    maximum: float
    minimum: float
    window: float
    resolved: bool
    dps: int
    closest: float
    jumps: bool = False
    reason: str = ""


def escalated_extremes(d: Distortion, theta: FloatArray, *, tol: float) -> EscalatedExtremes:
    """Supremum and infimum of ``eps`` of one distortion, recomputed at up to ``MAX_DPS`` digits.

    Parameters
    ----------
    d : Distortion
        One member (``batch_shape == ()``).
    theta : ndarray
        The float64 extreme candidates of that member (angles; ``nan`` entries are skipped):
        their values are recomputed too, a guard, where float64 cannot show them more than
        ``tol`` inside the extremes (:func:`_may_matter`).
    tol : float
        The peak tolerance (``metrics.PEAK_TOL``).

    Returns
    -------
    EscalatedExtremes
    """
    from quaderr.model import _extended as ext  # mpmath only on this path

    dps = ext.DEFAULT_DPS
    with ext.LOCK:  # mpmath's precision is process-global: one escalation at a time
        while True:
            result = _extremes_at(ext, d, np.asarray(theta, dtype=np.float64), tol, dps)
            if result.resolved or dps >= MAX_DPS:
                return result
            dps *= 2


def _roots(ext: ModuleType, coeffs: list[Any], dps: int) -> list[Any] | None:
    """All roots of ``sum_j c_j u^j`` at ``dps`` digits (None: no convergence).

    Exact zeros at either end are stripped first (roots at 0 or infinity).
    """
    lo, hi = 0, len(coeffs)
    while hi > lo and coeffs[hi - 1] == 0:
        hi -= 1
    while lo < hi and coeffs[lo] == 0:
        lo += 1
    coeffs = coeffs[lo:hi]
    if len(coeffs) < 2:
        return []
    floats = np.array([complex(c) for c in coeffs[::-1]])
    with np.errstate(all="ignore"):
        init = np.roots(floats) if np.all(np.isfinite(floats)) else np.array([])
    init = init[np.isfinite(init)]
    try:
        roots = ext.polynomial_roots_mp(coeffs, dps=dps, init=list(init))
    except InputError:
        return None
    return list(roots)


def _deflate(ext: ModuleType, coeffs: list[Any], roots: list[Any], dps: int) -> list[Any]:
    """``sum_j c_j u^j`` (ascending) divided by ``(u - a)^2``, ``a = r / |r|`` for each ``r``.

    Synthetic division at ``dps`` digits.  At a pass through the origin (``|w| <= sigma`` at
    ``a``) ``f = Im(conj(w) w')`` and ``f' = Im(conj(w) w'')`` both vanish within the precision,
    so the remainders are ``O(sigma)`` and dropping them moves the other roots by ``O(sigma)``
    over their distance to the pass.
    """
    with ext.precision(dps):
        out = list(coeffs)
        for r in roots:
            root = r / abs(r)
            for _ in range(2):
                quotient = [out[-1]]
                for c in out[-2:0:-1]:
                    quotient.append(c + root * quotient[-1])
                out = quotient[::-1]
        return out


def _may_matter(
    gamma: list[Any], theta: FloatArray, known: list[float], margin: float
) -> FloatArray:
    """The float64 candidates ``theta`` whose ``eps`` may pass the range of ``known``.

    The candidates are a guard: real values of ``eps``, never beyond the supremum, which the
    stationary points and limits (``known``) already give, and their windows are 0, so one
    changes the result only where its value passes ``max(known)`` or ``min(known)``.  Each
    costs a ``dps``-digit evaluation (about 1 ms; a pass through the origin brings thousands of
    window samples), so those that float64 shows to stay inside by more than their bound plus
    ``margin`` (the rounding of their ``dps``-digit value) are not recomputed, and the result
    is the same.  ``w`` from ``gamma`` rounded to float64 (``<= EPS sum|gamma|``) by Horner
    (``error_bound``), ``sigma`` the sum of both, is within ``sigma`` of the exact ``w``, so
    ``eps`` is within ``arcsin(sigma / |w|)`` of its float64 value where ``|w| > sigma`` (the
    widest angle the disk of radius ``sigma`` about ``w`` subtends; else the candidate is kept).
    """
    theta = theta[np.isfinite(theta)]
    if theta.size == 0 or not known:
        return theta
    coeffs = np.array([complex(c) for c in gamma])[None]
    order = (coeffs.shape[-1] - 1) // 2
    w = _eval_laurent(coeffs, -(order + 1), theta[None])[0]
    sigma = float(error_bound(coeffs)[0] + EPS * np.sum(np.abs(coeffs)))
    size = np.abs(w)
    with np.errstate(divide="ignore", invalid="ignore"):
        bound = np.where(size > sigma, np.arcsin(np.minimum(sigma / size, 1.0)), np.inf)
    value = np.angle(w)
    keep = ((value + bound + margin >= max(known)) | (value - bound - margin <= min(known))
            | (np.abs(value) + bound + margin >= np.pi))
    return theta[keep]


def _extremes_at(
    ext: ModuleType, d: Distortion, theta: FloatArray, tol: float, dps: int
) -> EscalatedExtremes:
    """One attempt at ``dps`` digits (``resolved=False`` where that is not enough)."""
    gamma = ext.laurent_coefficients_mp(d, dps=dps)
    order = (len(gamma) - 1) // 2

    def unresolved(reason: str, closest: float = math.nan) -> EscalatedExtremes:
        return EscalatedExtremes(math.nan, math.nan, 0.0, False, dps, closest, reason=reason)

    with ext.precision(dps):
        scale = sum(abs(g) for g in gamma)
        sigma = sigma_terms(order) * scale * ext.resolution_mp(dps)
    # Each set of roots only once the previous step has decided (a pass through the origin,
    # then the jumps, then the stationary points): clusters make mpmath's iteration slow.
    no_roots = unresolved(f"no convergence of the roots at {dps} digits")
    z_roots = _roots(ext, gamma, dps)
    if z_roots is None:
        return no_roots

    # ------------------------------------------------------------ passes through the origin
    # A root of u^K z at which |w| <= sigma: the curve meets the origin within the precision.
    # A near miss there decides on which side the curve passes, and so whether it crosses the
    # negative real axis next to the origin (extremes +-pi, in a window ~ tol |w| / |w'|), so
    # the precision is raised; only at MAX_DPS is it taken as a pass, with the one-sided limits
    # Arg(+-w') (a curve through the origin to 160 digits: exactly on that boundary).  Where w'
    # is 0 within its own rounding there too (a cusp through the origin), nothing is decided.
    limits: list[tuple[float, float]] = []  # (value, window)
    passes: list[Any] = []
    pass_roots: list[Any] = []  # the roots of u^K z at the passes, and |w| there
    pass_sizes: list[Any] = []
    with ext.precision(dps):
        for r in z_roots:
            angle = ext.argument_mp(r, dps=dps)
            w, w1, w2 = ext.w_derivatives_mp(gamma, angle, dps=dps)
            if abs(w) > sigma:
                continue
            if dps < MAX_DPS:
                return unresolved(f"a pass within {dps} digits of the origin", float(abs(w)))
            if abs(w1) <= (order + 1) * sigma:
                return unresolved(f"a cusp through the origin within {dps} digits",
                                  float(abs(w)))
            passes.append(angle)
            pass_roots.append(r)
            pass_sizes.append(abs(w))
            span = float(2 * tol * abs(w1) / abs(w2)) if w2 != 0 else math.inf
            for sign in (1, -1):
                limits.append((float(ext.argument_mp(sign * w1, dps=dps)), span))

    # ------------------------------------------------------------ jumps (crossings)
    # Every real zero of Im w is a root on the circle, so the candidates' arguments, sorted,
    # have at most one between two midpoints at which the sign of Im w is decided (|Im w|
    # clears sigma); a sign change across a candidate is a zero of odd multiplicity
    # there, a jump where Re w < 0.  An undecided midpoint (a tangency or a pair of zeros closer
    # than the rounding resolves) asks for more digits.
    crossing_windows: list[float] = []
    im_roots = _roots(ext, ext.imaginary_part_coefficients_mp(gamma, dps=dps), dps)
    if im_roots is None:
        return no_roots
    with ext.precision(dps):
        two_pi = 2 * ext.pi_mp(dps)
        angles = sorted(ext.argument_mp(r, dps=dps) % two_pi for r in im_roots)
        count = len(angles)
        signs: list[int] = []
        for k in range(count):
            nxt = angles[k + 1] if k + 1 < count else angles[0] + two_pi
            value = ext.w_mp(gamma, (angles[k] + nxt) / 2, dps=dps).imag
            if abs(value) <= sigma:
                return unresolved(f"the sign of Im w is below the rounding at {dps} digits")
            signs.append(1 if value > 0 else -1)
        zeros = [k for k in range(count) if signs[k - 1] != signs[k]]
        for k in zeros:
            w, w1, _ = ext.w_derivatives_mp(gamma, angles[k], dps=dps)
            if abs(w) <= sigma and passes:
                continue  # the pass through the origin, not a jump
            if abs(w.real) <= sigma:
                return unresolved(f"a zero of Im w at the origin within {dps} digits")
            if w.real < 0:
                # eps is within tol of +-pi for tol / |eps'| either side, up to the next zero
                gap = min((min((angles[k] - angles[j]) % two_pi, (angles[j] - angles[k]) % two_pi)
                           for j in zeros if j != k), default=math.inf)
                slope = abs(w1.imag / w.real)
                crossing_windows.append(min(float(tol / slope), float(gap)))
    closest = min((float(size) for size in pass_sizes), default=math.inf)
    if crossing_windows:
        return EscalatedExtremes(math.pi, -math.pi, max(crossing_windows), True, dps, closest,
                                 jumps=True)

    # ------------------------------------------------------------ stationary points and values
    f_coeffs = ext.stationary_coefficients_mp(gamma, dps=dps)
    if passes:
        # Each pass is a double zero of f = Im(conj(w) w') (f and f' vanish where w does):
        # divided out, the iteration converges quadratically instead of linearly on that pair
        # (1.9 s -> 0.08 s for a pass at order 2).  The two roots taken out are the pass
        # itself, whose limits stand in for it (they were skipped below, |w| <= sigma).
        f_coeffs = _deflate(ext, f_coeffs, pass_roots, dps)
    f_roots = _roots(ext, f_coeffs, dps)
    if f_roots is None:
        return no_roots
    usable = (sigma, 2 * sigma / (VALUE_SHARE * tol))
    values: list[tuple[float, float]] = []  # (value, window)
    with ext.precision(dps):
        for r in f_roots:
            angle = ext.argument_mp(r, dps=dps)
            w, w1, w2 = ext.w_derivatives_mp(gamma, angle, dps=dps)
            size = abs(w)
            closest = min(closest, float(size))
            if size < usable[1]:
                if passes and size <= usable[0]:
                    continue  # the pass itself: its limits stand in
                return unresolved(f"eps next to the origin at {dps} digits", float(size))
            q = w1 / w
            curvature = float((w2 / w - q * q).imag)
            window = math.inf if curvature == 0 else 2 * math.sqrt(2 * tol / abs(curvature))
            values.append((float(ext.argument_mp(w, dps=dps)), window))
        known = [math.pi if v <= -math.pi else v for v, _ in values + limits]
        for t in _may_matter(gamma, theta, known, VALUE_SHARE * tol):
            w = ext.w_mp(gamma, float(t), dps=dps)
            if abs(w) >= usable[1]:
                values.append((float(ext.argument_mp(w, dps=dps)), 0.0))
    values += limits
    if not values:
        return unresolved(f"no usable extreme candidate at {dps} digits", closest)
    values = [(math.pi if v <= -math.pi else v, s) for v, s in values]
    top = max(v for v, _ in values)
    bottom = min(v for v, _ in values)
    # The supremum's window: the widest among the stationary points (and limits) within tol of
    # it; the float64 candidates (window 0) never widen it.
    high = max(s for v, s in values if v >= top - tol)
    low = max(s for v, s in values if v <= bottom + tol)
    return EscalatedExtremes(top, bottom, min(high, low), True, dps, closest)
