"""Exact summary figures of the wrapped angle error: peak, peak-to-peak, rms and DC."""

from __future__ import annotations

import warnings
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray
from scipy.special import spence

from quaderr._warnings import (
    JumpUncertaintyWarning,
    ParsevalRoundingWarning,
    PeakUncertaintyWarning,
    QuaderrWarning,
)
from quaderr.model._escalate_peaks import escalated_extremes
from quaderr.model._escalate_spectrum import escalate, spectrum_rows
from quaderr.model._isolation import trig_zeros
from quaderr.model._near_origin import near_origin_candidates, near_origin_hidden
from quaderr.model._stationary import (
    _stationary_polynomial,
    _stationary_rounding,
    _undecided_stationary,
    stationary_points,
)
from quaderr.model._trig import EPS
from quaderr.model.distortion import Distortion
from quaderr.model.theory import (
    SPECTRUM_TOL,
    Factorization,
    JumpPoints,
    _eval_laurent,
    factorize,
    harmonic_components,
    jump_points,
    warn_uncertain,
)

__all__ = ["ErrorExtrema", "ErrorMetrics", "error_extrema", "error_metrics", "stationary_points"]

FloatArray = NDArray[np.float64]
ComplexArray = NDArray[np.complex128]
TWO_PI_F = 2.0 * np.pi

#: Accuracy promised for peak and peak-to-peak (1e-6 deg, in radians).  Where the one-sided limit
#: +-pi at a crossing is approached within this only in a window narrower than the float64 spacing
#: of theta there, ``error_metrics`` warns with that window's width (docs/theory.md 6.6).
PEAK_TOL = np.radians(1e-6)


#: Harmonics summed directly (squares after the cancellation inside each ``H_n``) before the
#: remainder ``R(x) = sum_{n>60} x^n / n^2`` of each pair.
DILOG_TERMS = 60
#: Pairs ``x_ab = base_a conj(base_b)`` with ``|x_ab|`` at most this get no remainder.  Bound: it
#: is below ``2^-61 / (61^2 (1 - 1/2)) = 2.3e-22 |c_a c_b|``.  The worst case for the rms is a
#: cluster of nearly cancelling components (a root pair ``r``, ``1/conj r``, whose errors cancel)
#: straddling this threshold with a power far below that: the rms is then off by up to
#: ``sqrt(2.3e-22 / 2) = 1.1e-11 rad``, inside the 1e-9 deg (1.7e-11 rad) promised.  A threshold
#: of 0.539 leaves ``2.5e-20 |c_a c_b|`` and 1.1e-10 rad (tests/test_mutation_edges.py::
#: test_cancelling_root_pair_at_the_pair_threshold).
DILOG_PAIR = 0.5
#: Pairs with ``DILOG_PAIR < |x_ab| <= DILOG_SERIES`` get ``R(x)`` summed as its series, to
#: relative rounding (about 12 EPS of ``sum |x^n| / n^2`` for ``|x| <= 0.9``).  Above it ``R`` is
#: ``Li2(x) - sum_{n<=60} x^n / n^2``, whose rounding ``EPS |Li2(x)|`` is absolute: in a cluster
#: of cancelling components it does not cancel, so it is kept to ``|x|`` near 1 (roots near the
#: circle), where the series would need thousands of terms.
DILOG_SERIES = 0.9
#: The series of ``R(x)`` (``DILOG_PAIR < |x| <= DILOG_SERIES``) stops after the ``count``
#: terms that minimise its own stated bound (:func:`_series_count`): no cut-off constant.
#: Rounding of the closed form ``Li2(x) - sum_{n<=60} x^n / n^2`` for ``|x| <= 1``, in units of
#: ``EPS`` (absolute).  ``spence(1 - x)``: measured at most 3.3 EPS against mpmath on 3000 points
#: with ``0.9 <= |x| <= 1`` (including ``1 - 1e-16``, where the rounding of ``1 - x`` counts),
#: taken as 16 EPS times ``|Li2| <= pi^2/6``; the partial sum: each ``x^n`` carries at most
#: ``3 n EPS`` (``n`` complex products) and the ``n``-th addition ``EPS`` times a partial sum
#: ``<= pi^2/6``, so ``sum_n 3 |x|^n / n + 60 pi^2/6 <= 3 H_60 + 60 pi^2/6``; plus one ulp of each
#: of the subtraction and the product with ``c_a conj(c_b)``.
CLOSED_FORM_ULPS = float((16 + 60) * np.pi**2 / 6 + 3 * np.sum(1.0 / np.arange(1, 61)) + 2)
#: Harmonics summed directly, at most, where the rounding bound of the pair sum exceeds
#: ``SPECTRUM_TOL`` in the rms (near-cancelling clusters of components with ``|x_ab|`` near 1):
#: the direct sum has a first-order error (``sqrt(sum_n e_n^2 / n^2)``, ``e_n`` the rounding of
#: ``n H_n``), not the square root of an absolute one.  2^16 terms reach ``|x| = 0.9993``.
DIRECT_TERMS = 2**16


def _parseval_power(
    weight: NDArray[np.complex128], base: NDArray[np.complex128]
) -> tuple[FloatArray, FloatArray, FloatArray]:
    """``sum_n |H_n|^2`` with ``n H_n = sum_a weight_a base_a^n`` (``|base_a| <= 1``), and bounds.

    The first ``DILOG_TERMS`` harmonics are summed directly (squares after the cancellation
    inside each ``H_n``, so clustered roots cost nothing); the rest in closed form,
    ``sum_{a,b} c_a conj(c_b) R(x_ab)``, ``R(x) = sum_{n>N} x^n / n^2`` (:func:`_dilog_remainder`),
    which only pairs with ``|x_ab| > DILOG_PAIR`` feed (the others are below
    ``2.3e-22 |c_a c_b|``, see ``DILOG_PAIR``).

    Returns the power, a bound on the absolute rounding of its pair sum (which does not cancel
    with the power: ``|c_a c_b|`` times ``CLOSED_FORM_ULPS EPS`` for a closed-form pair, times
    the series' rounding ``(3 (N + count) + count + 4) EPS sum_{n>N} |x|^n / n^2`` for a series
    pair), and a bound on the rounding of the direct terms in the l2 sense,
    ``sqrt(sum_n e_n^2 / n^2)`` with ``|e_n| <= (m + 3 n) EPS sum_a |c_a| |b_a|^n`` (``n``
    complex products for ``b^n``, one for ``c b^n``, ``m`` additions).
    """
    # Components of zero weight add exact zeros: move the used ones of each row to the front
    # (stable) and drop the columns no row uses.  The sum over components runs column by column
    # so that a row's result does not depend on how many columns its batch keeps.
    used = weight != 0
    if not np.all(used):
        order_idx = np.argsort(~used, axis=-1, kind="stable")
        count = int(np.max(np.sum(used, axis=-1), initial=0))
        weight = np.take_along_axis(weight, order_idx, -1)[:, :count]
        base = np.take_along_axis(base, order_idx, -1)[:, :count]
    head = np.zeros(weight.shape[0])
    head_error = np.zeros(weight.shape[0])
    power_n = np.ones_like(base)
    abs_weight, abs_base = np.abs(weight), np.abs(base)
    abs_power = np.ones_like(abs_base)
    width = base.shape[-1]
    for n in range(1, DILOG_TERMS + 1):
        power_n = power_n * base
        term = weight * power_n
        total = term[:, 0].copy() if term.shape[-1] else np.zeros(term.shape[0], complex)
        for j in range(1, term.shape[-1]):
            total += term[:, j]
        head += np.abs(total) ** 2 / (n * n)
        abs_power = abs_power * abs_base
        e_n = (width + 3 * n + 2) * EPS * np.sum(abs_weight * abs_power, axis=-1)
        head_error += (e_n / n) ** 2
    # The pair (b, a) is the conjugate of (a, b) (Li2(conj x) = conj Li2(x)): only a <= b is
    # evaluated, the real part of an off-diagonal pair counted twice.
    pair = base[:, :, None] * np.conj(base[:, None, :])
    coupling = weight[:, :, None] * np.conj(weight[:, None, :])
    upper = np.triu(np.ones((width, width), dtype=bool))
    big = (np.abs(pair) > DILOG_PAIR) & (coupling != 0) & upper
    tail = np.zeros(weight.shape[0])
    tail_error = np.zeros(weight.shape[0])
    if np.any(big):
        x = pair[big]
        rows, first, second = np.nonzero(big)
        twice = np.where(first < second, 2.0, 1.0)
        rest, rounding = _dilog_remainder(x)
        np.add.at(tail, rows, twice * (coupling[big] * rest).real)
        np.add.at(tail_error, rows, twice * np.abs(coupling[big]) * rounding)
    return head + tail, tail_error, np.sqrt(head_error)


def _dilog_remainder(
    x: NDArray[np.complex128],
) -> tuple[NDArray[np.complex128], FloatArray]:
    """``R(x) = sum_{n > DILOG_TERMS} x^n / n^2`` for ``|x| <= 1``, and its absolute rounding.

    For ``|x| <= DILOG_SERIES`` the series itself, ``count`` terms (:func:`_series_count`);
    above it the closed form ``Li2(x) - sum_{n<=N} x^n / n^2``
    (``Li2(x) = spence(1 - x)``).  The rounding bound is ``CLOSED_FORM_ULPS EPS`` for the closed
    form and, for the series, ``(3 (N + count) + count + 4) EPS + |x|^count ((N+1) /
    (N+1+count))^2`` times ``S = |x|^{N+1} / ((N+1)^2 (1 - |x|)) >= sum_{n>N} |x|^n / n^2``:
    ``3 n EPS`` for ``x^n`` (``n`` complex products), 2 for the product with ``1 / n^2``, one
    addition per term (each at most ``EPS S``), 2 spare, and the truncated rest
    ``sum_{n>N+count} |x|^n / n^2 <= |x|^{N+1+count} / ((N+1+count)^2 (1 - |x|))``.
    """
    abs_x = np.abs(x)
    rest = np.zeros_like(x)
    rounding = np.full(x.shape, CLOSED_FORM_ULPS * EPS)
    series = abs_x <= DILOG_SERIES
    if np.any(series):
        xs, top = x[series], float(np.max(abs_x[series]))
        count = _series_count(top)
        px = np.ones_like(xs)
        for _ in range(DILOG_TERMS):
            px = px * xs
        acc = np.zeros_like(xs)
        for n in range(DILOG_TERMS + 1, DILOG_TERMS + 1 + count):
            px = px * xs
            acc += px * (1.0 / (n * n))
        rest[series] = acc
        a = abs_x[series]
        first = DILOG_TERMS + 1
        rest_left = a**count * (first / (first + count)) ** 2  # truncated rest, in units of S
        sum_bound = a**first / (first**2 * (1 - a))
        rounding[series] = ((3 * (DILOG_TERMS + count) + count + 4) * EPS + rest_left) * sum_bound
    closed = ~series
    if np.any(closed):
        xc = x[closed]
        partial = np.zeros_like(xc)
        px = np.ones_like(xc)
        for n in range(1, DILOG_TERMS + 1):
            px = px * xc
            partial += px * (1.0 / (n * n))
        rest[closed] = spence(1.0 - xc) - partial
    return rest, rounding


def _series_count(top: float) -> int:
    """Terms of the remainder series after the first ``DILOG_TERMS``, minimising its bound.

    The count is that of the largest ``|x|`` summed, ``top``.

    Notes
    -----
    The bound of :func:`_dilog_remainder` is ``B(c) S`` with ``B(c) = (3 (N + c) + c + 4) EPS
    + top^c ((N+1) / (N+1+c))^2``: the rounding grows by ``4 EPS`` per term, the truncated rest
    shrinks.  Beyond ``c_max = ceil(log EPS / log top)`` a term removes at most ``top^c <= EPS``
    of rest and adds ``4 EPS`` of rounding, so ``B`` only grows: the minimum over ``0 ..
    c_max`` is the minimum.  Since the rest is part of the bound, no cut-off can make the bound
    dishonest; this one is the count at which it is smallest (276 terms at ``top = 0.9``, 48
    at ``top = 1/2``), with the rest at most 2.7 % of it (the former cut-off ``top^c <= EPS /
    16``, a free constant, summed 369 terms at ``top = 0.9``).
    """
    if not top > 0:
        return 0
    first = DILOG_TERMS + 1
    counts = np.arange(int(np.ceil(np.log(EPS) / np.log(top))) + 1, dtype=np.float64)
    bound = (3 * (DILOG_TERMS + counts) + counts + 4) * EPS + top**counts * (
        first / (first + counts)
    ) ** 2
    return int(np.argmin(bound))


def _direct_power(
    weight: NDArray[np.complex128], base: NDArray[np.complex128], dc: float, rms_floor: float
) -> tuple[float, float]:
    """``sum_n |H_n|^2`` of one row summed directly, and the bound on the rms error it leaves.

    At most ``DIRECT_TERMS`` terms; the bound is ``inf`` where the truncation cannot be bounded.

    The terms are summed until the truncated rest,
    ``T_M = sum_{a,b} |c_a c_b| rho_ab^{M+1} / ((M+1)^2 (1 - rho_ab))`` (``rho_ab = |b_a b_b|``),
    moves the rms by at most ``SPECTRUM_TOL / 4`` (judged with ``rms_floor``, a lower bound of
    the rms; ``dc`` is the row's ``C0``).  The rms error bound is ``E + min(sqrt(T/2),
    T/(2 (rms - E)))``: ``sqrt(C0^2 + sum |H_n|^2 / 2)`` is a Euclidean norm of
    ``(C0, H_n / sqrt 2)``, so the rounding ``e_n`` of ``n H_n`` moves it by at most
    ``E = sqrt(sum_n e_n^2 / (2 n^2))`` (triangle inequality), and the truncation removes
    ``T/2 >= 0`` from the mean square,
    ``|sqrt(A) - sqrt(A - t)| <= min(sqrt t, t / sqrt(A - t))``.
    ``b^n = exp(n log b)``: ``|e_n| <= (m + 4 + 2 n |log b_a|) EPS |c_a| |b_a|^n`` summed over
    the ``m`` components (the rounding of ``log b`` scaled by ``n``, of ``exp``, of the
    products and of the additions).
    """
    keep = weight != 0
    c, b = weight[keep], base[keep]
    abs_c, rho = np.abs(c), np.abs(b)
    if c.size == 0:
        return 0.0, 0.0
    outer = abs_c[:, None] * abs_c[None, :]
    rho_ab = np.minimum(rho[:, None] * rho[None, :], 1.0)
    target = max((SPECTRUM_TOL / 4) ** 2, SPECTRUM_TOL / 4 * rms_floor)

    def rest(m: int) -> float:
        with np.errstate(divide="ignore", invalid="ignore"):
            t = np.where(rho_ab < 1, outer * rho_ab ** (m + 1) / ((m + 1) ** 2 * (1 - rho_ab)),
                         np.inf)
        return float(np.sum(t))

    terms = DILOG_TERMS
    if not np.isfinite(rest(terms)):
        return float("nan"), float("inf")  # a base on the circle (a jump): no direct sum ends
    while terms < DIRECT_TERMS and rest(terms) / 2 > target:
        terms *= 2
    truncation = rest(terms)
    log_b = np.log(b)
    block = 4096
    power = 0.0
    error2 = 0.0
    for lo in range(1, terms + 1, block):
        n = np.arange(lo, min(lo + block, terms + 1), dtype=np.float64)
        powers = np.exp(n[:, None] * log_b[None, :])
        h = powers @ c
        power += float(np.sum(np.abs(h) ** 2 / n**2))
        e_n = EPS * (np.abs(powers) * (c.size + 4 + 2 * n[:, None] * np.abs(log_b))) @ abs_c
        error2 += float(np.sum((e_n / n) ** 2))
    rounding = float(np.sqrt(error2 / 2))
    rms = max(float(np.sqrt(dc * dc + power / 2)) - rounding, 0.0)
    return power, rounding + float(_sqrt_move(truncation / 2, rms))


def _sqrt_move(move: float | FloatArray, rms: float | FloatArray) -> FloatArray:
    """Bound on ``|sqrt(A) - sqrt(A')|`` for ``|A - A'| <= move`` and ``sqrt(A') = rms``.

    ``|sqrt A - sqrt A'| = |A - A'| / (sqrt A + sqrt A')``, at most ``move / rms`` and at most
    ``sqrt(move)`` (the latter for any ``A, A' >= 0``).
    """
    with np.errstate(divide="ignore", invalid="ignore"):
        by_rms = np.where(np.asarray(rms) > 0, np.asarray(move) / np.asarray(rms), np.inf)
    return np.asarray(np.minimum(np.sqrt(move), by_rms), dtype=np.float64)


@dataclass(frozen=True)
class ErrorExtrema:
    """The extremes of the wrapped error ``eps`` over one turn (radians), each of shape ``batch``.

    Attributes
    ----------
    peak : ndarray
        ``max |eps|`` (a supremum: ``pi`` when the error jumps across ``+-pi``).
    peak_to_peak : ndarray
        ``max eps - min eps``.
    maximum, minimum : ndarray
        ``sup eps`` and ``inf eps``.
    """

    peak: FloatArray
    peak_to_peak: FloatArray
    maximum: FloatArray
    minimum: FloatArray


@dataclass(frozen=True)
class ErrorMetrics:
    """Summary of the wrapped error ``eps`` over one turn (radians), each of shape ``batch``.

    Attributes
    ----------
    peak : ndarray
        ``max |eps|`` (a supremum: ``pi`` when the error jumps across ``+-pi``).
    peak_to_peak : ndarray
        ``max eps - min eps`` (suprema, as for ``peak``).
    rms : ndarray
        ``sqrt(mean eps^2)``.
    dc : ndarray
        ``mean eps``.
    maximum, minimum : ndarray
        ``sup eps`` and ``inf eps``.
    """

    peak: FloatArray
    peak_to_peak: FloatArray
    rms: FloatArray
    dc: FloatArray
    maximum: FloatArray
    minimum: FloatArray


def error_metrics(d: Distortion) -> ErrorMetrics:
    """Exact peak, peak-to-peak, rms and DC of the wrapped error of ``d``.

    Returns
    -------
    ErrorMetrics
        Arrays of the batch shape, radians.

    Notes
    -----
    * Extrema: ``eps`` at every stationary point (:func:`stationary_points`), plus the one-sided
      limits at each jump: ``+-pi`` at a crossing of the negative real axis, ``Arg(+-w')`` where
      the curve passes through the origin, and at the arguments of the roots of ``u^K z`` and
      of the midpoints of their pairs (a cusp next to the origin, whose stationary point is lost
      in rounding).  Members where float64 knows ``eps`` at an extreme only to
      ``2 sigma_w / |w| > PEAK_TOL`` are recomputed from their parameters in extended
      precision (every stationary point, jump and pass through the origin; docs/theory.md
      6.6a).
    * rms: Parseval with the exact harmonics ``H_n = (1/n) sum_a c_a z_a^n``:
      ``mean eps^2 = C0^2 + (1/2) sum_n |H_n|^2``, the first 60 terms summed directly and the
      rest pair by pair, ``sum_{n>60} x^n / n^2`` as a series or with the dilogarithm
      ``Li2(x) = spence(1 - x)`` near ``|x| = 1``; pairs with ``|x| <= 1/2`` are left out (below
      ``2.3e-22 |c_a c_b|``).  The pair sum's rounding is absolute; where its bound moves the rms
      by more than ``SPECTRUM_TOL`` (nearly cancelling components next to the unit circle) the
      row is summed directly, up to ``DIRECT_TERMS`` harmonics (docs/theory.md 6.7).
    * Members whose float64 DC or rms is still uncertain beyond ``SPECTRUM_TOL`` (a cusp next to
      the origin, or a Parseval sum the direct sum does not settle) are recomputed from their
      parameters at 40 digits (:mod:`quaderr.model._escalate_spectrum`, docs/theory.md 6.9).

    Warns
    -----
    ParsevalRoundingWarning
        Where the rms is still uncertain by more than ``SPECTRUM_TOL`` (1e-9 deg), with the
        bound (only where even 40 digits cannot decide the member).
    JumpUncertaintyWarning
        Where the jump positions (a crossing next to a tangency) leave the DC and rms uncertain
        beyond it, or a cusp lies closer to the origin than even 40 digits resolve.
    PeakUncertaintyWarning
        Where the supremum or infimum is reached within ``PEAK_TOL`` only inside a window
        narrower than the float64 spacing of theta (with its width), or the peaks are
        uncertain beyond ``PEAK_TOL`` (with the bound).
    """
    if not isinstance(d, Distortion):
        raise TypeError(f"d must be a Distortion, got {type(d).__name__}")
    fac = factorize(d)
    jumps = jump_points(fac)
    comps = harmonic_components(fac, jumps)
    shape = fac.batch_shape

    # rms via Parseval + dilogarithm
    weight, base = comps.weight, comps.base
    # The clamp needs no tolerance and hides nothing: every base has |base| <= 1 (conj r for
    # |r| < 1 or on the circle, 1/r for |r| >= 1, e^{-i theta_j} for jumps; each to an ulp), so
    # the exact sum is sum_n |sum_a weight_a base_a^n|^2 / n^2 >= 0 for ANY weights, and
    # max(power, 0) is never farther from it than the computed power.  Nor would a check of the
    # sign catch inconsistent roots or jumps: wrong weights keep the sum of squares, and a root
    # on the wrong side (|base| > 1) gave positive sums in every case tried (roots 1e-1 .. 1e-12
    # inside the circle, one flipped), so a negative power is rounding (docs/theory.md 6.7).
    power, tail_error, head_error = _parseval_power(weight, base)
    dc = comps.dc.reshape(-1)
    rms = np.sqrt(dc**2 + 0.5 * np.maximum(power, 0.0))
    # Bound on the rms error (docs/theory.md 6.7): the direct terms move the norm
    # sqrt(C0^2 + sum |H_n|^2 / 2) by at most head_error / sqrt 2 (triangle inequality); the pair
    # sum's absolute rounding t = tail_error / 2 of the mean square by min(sqrt t, t / rms).  The
    # clamp above only moves the power towards the exact one, so it keeps the bound.
    head_move = head_error / np.sqrt(2.0)
    bound = head_move + _sqrt_move(0.5 * tail_error, np.maximum(rms - head_move, 0.0))
    for i in np.flatnonzero(bound > SPECTRUM_TOL):
        # Near-cancelling components with |x_ab| near 1: sum the row directly instead.
        floor = max(abs(float(dc[i])), float(rms[i] - bound[i]), 0.0)
        direct, direct_bound = _direct_power(weight[i], base[i], float(dc[i]), floor)
        if direct_bound < bound[i]:
            power[i], bound[i] = direct, direct_bound
            rms[i] = np.sqrt(dc[i] ** 2 + 0.5 * max(direct, 0.0))
    # Members float64 cannot decide (a cusp or a tangency: the root and jump bounds; or a
    # Parseval sum still over the promise) are recomputed from their parameters at 40 digits
    # (docs/theory.md 6.9); only those even that cannot decide are warned about there.
    flat_jump = (jumps.uncertainty + jumps.root_uncertainty).reshape(-1)
    rows = np.union1d(spectrum_rows(jumps, SPECTRUM_TOL),
                      np.flatnonzero(bound > SPECTRUM_TOL))
    exact = escalate(d, rows, 0, tol=SPECTRUM_TOL, float_bound=flat_jump + bound,
                     caller="error_metrics", stacklevel=3)
    warn_uncertain(exact.settle(jumps), "error_metrics")
    dc = dc.copy()
    dc[exact.rows], rms[exact.rows] = exact.dc, exact.rms
    bound[exact.rows] = exact.rms_bound
    bound[np.setdiff1d(exact.attempted, exact.rows)] = 0.0  # warned by escalate
    _warn_window_rms(jumps, rms, shape, settled=exact.rows)
    _warn_worst(
        np.where(bound > SPECTRUM_TOL, bound, 0.0), shape,
        lambda index, where: (
            f"error_metrics{where}: the rms rests on a Parseval sum of nearly cancelling "
            f"components next to the unit circle, whose float64 rounding leaves it uncertain "
            f"by up to {bound[index]:.3g} rad"
        ),
        ParsevalRoundingWarning, stacklevel=2,
    )

    extrema = _extrema(d, fac, jumps, "error_metrics")
    return ErrorMetrics(
        peak=extrema.peak,
        peak_to_peak=extrema.peak_to_peak,
        rms=rms.reshape(shape),
        dc=dc.reshape(shape),
        maximum=extrema.maximum,
        minimum=extrema.minimum,
    )


def _warn_window_rms(
    jumps: JumpPoints, rms: FloatArray, shape: tuple[int, ...], *, settled: NDArray[np.int64]
) -> None:
    """A JumpUncertaintyWarning where a cluster window leaves the rms beyond the stated bound.

    Inside the window of a cluster of roots on the circle (``_clusters.cusp_corrections``) the
    mean square moves by at most ``jumps.window_square``, so the rms by ``min(sqrt t, t / rms)``
    (:func:`_sqrt_move`).  For a small rms that is far more than the DC's and the harmonics'
    bound ``W S / pi`` (an error-free curve that dips through the origin within rounding gives
    an rms of ``pi sqrt(W / 2 pi)`` or 0), so it is stated where it exceeds both that and
    ``SPECTRUM_TOL`` (docs/theory.md 6.8).
    """
    square = np.asarray(jumps.window_square).reshape(-1).copy()
    square[settled] = 0.0  # recomputed from the parameters in extended precision
    if not np.any(square > 0):
        return
    move = _sqrt_move(square, rms)
    stated = (np.asarray(jumps.uncertainty) + np.asarray(jumps.root_uncertainty)).reshape(-1)
    bad = (move > SPECTRUM_TOL) & (move > stated)
    if np.any(bad):
        index = int(np.argmax(np.where(bad, move, -np.inf)))
        member = tuple(int(i) for i in np.unravel_index(index, shape))
        where = f" (batch member {member})" if shape else ""
        warnings.warn(
            f"error_metrics{where}: the curve passes through the origin within rounding at a "
            f"cluster of roots of z; the rms is uncertain by up to {move[index]:.3g} rad",
            JumpUncertaintyWarning,
            stacklevel=3,
        )


def error_extrema(d: Distortion) -> ErrorExtrema:
    """Exact peak, peak-to-peak, maximum and minimum of the wrapped error of ``d``, alone.

    The same values as :func:`error_metrics` (the same code computes them), without the DC and
    the rms: where only the extremes are wanted (a tolerance budget on the peak) this skips the
    harmonic components and the Parseval sum.  Jump positions enter only as the one-sided
    limits ``+-pi``, so their uncertainty near a tangency (which :func:`error_metrics` warns
    about for the DC and rms) does not concern these figures.

    Returns
    -------
    ErrorExtrema
        Arrays of the batch shape, radians.

    Warns
    -----
    PeakUncertaintyWarning
        As :func:`error_metrics`.
    """
    if not isinstance(d, Distortion):
        raise TypeError(f"d must be a Distortion, got {type(d).__name__}")
    fac = factorize(d)
    return _extrema(d, fac, jump_points(fac), "error_extrema")


def _warn_worst(
    bound: FloatArray,
    shape: tuple[int, ...],
    message_fn: Callable[[int, str], str],
    category: type[QuaderrWarning],
    stacklevel: int,
) -> None:
    """One warning for the batch member with the largest ``bound`` (flat), if any is above 0.

    ``message_fn(index, where)`` gives its text; ``where`` names the member (empty for a single
    distortion).  ``stacklevel`` as for :func:`warnings.warn` seen from the caller (this
    function adds its own frame), so that the warning points at the user's line.
    """
    if not np.any(bound > 0):
        return
    index = int(np.argmax(bound))
    member = tuple(int(i) for i in np.unravel_index(index, shape))
    where = f" (batch member {member})" if shape else ""
    warnings.warn(message_fn(index, where), category, stacklevel=stacklevel + 1)


def _extrema(
    d: Distortion, fac: Factorization, jumps: JumpPoints, caller: str
) -> ErrorExtrema:
    """Extremes from the stationary points and the one-sided limits at the jumps.

    Members whose extremes float64 cannot give to ``PEAK_TOL`` next to the origin are
    recomputed from their parameters in extended precision (docs/theory.md 6.6a).
    """
    shape = fac.batch_shape
    batch = int(np.prod(shape, dtype=np.int64))
    gamma = fac.gamma.reshape(batch, -1)
    order = fac.order
    f = _stationary_polynomial(d)
    f_error = _stationary_rounding(d)
    zeros = trig_zeros(f, f_error)
    theta = zeros.angle
    ok = np.isfinite(theta)
    # Where float64 cannot decide the stationary points (a near-multiple zero of f within
    # rounding), eps at the window's angle stands in for them (a real value of eps, never
    # beyond the supremum); a warning says when the window may hide more than PEAK_TOL.
    # Samples across each window (real values of eps, never beyond the supremum) stand in for
    # them; a warning says when eps between the samples may pass the extremes by PEAK_TOL.
    extra, reach = _undecided_stationary(gamma, f, zeros, f_error, tol=PEAK_TOL)
    has_extra = np.isfinite(extra)
    candidates = np.concatenate(
        [np.where(ok, theta, 0.0), np.where(has_extra, extra, 0.0), np.zeros((batch, 1))],
        axis=-1,
    )
    values = np.angle(_eval_laurent(gamma, -(order + 1), candidates))
    values = np.where(values <= -np.pi, np.pi, values)
    valid = np.concatenate([ok, has_extra, np.ones((batch, 1), dtype=bool)], axis=-1)
    window_values = values[:, ok.shape[-1] : ok.shape[-1] + extra.shape[-1]]
    angle = jumps.angle.reshape(batch, -1)
    size = jumps.size.reshape(batch, -1)
    origin = jumps.through_origin.reshape(batch, -1)
    crossing = np.isfinite(angle) & ~origin & (size != 0)
    has_crossing = np.any(crossing, axis=-1)
    # Where the curve passes close to the origin (a cusp, w' ~ 0, or a near-double root of z next
    # to the circle) the slope Im(conj(w) w') is below its rounding and the stationary point can
    # be lost: the arguments of the roots of u^K z and the midpoints of every pair of them (a
    # near-double root's midpoint is the cusp's angle) are added as candidates, real values of
    # eps that can never exceed the supremum (issue 7).
    near, near_w = near_origin_candidates(fac, gamma, order)
    near_ok = np.isfinite(near)
    near_values = np.angle(near_w)
    near_values = np.where(near_values <= -np.pi, np.pi, near_values)
    values = np.concatenate([values, near_values], axis=-1)
    valid = np.concatenate([valid, near_ok], axis=-1)
    maximum = np.max(np.where(valid, values, -np.inf), axis=-1)
    minimum = np.min(np.where(valid, values, np.inf), axis=-1)
    w_all = np.concatenate(
        [_eval_laurent(gamma, -(order + 1), candidates), near_w], axis=-1
    )
    # How far eps between the window samples may pass the extremes; a row with a crossing has
    # the extremes +-pi (the one-sided limits) whatever its stationary points (as in
    # warn_near_origin).
    hidden = np.maximum(
        np.max(np.where(has_extra, window_values + reach, -np.inf), axis=-1, initial=-np.inf)
        - maximum,
        minimum
        - np.min(np.where(has_extra, window_values - reach, np.inf), axis=-1, initial=np.inf),
    )
    hidden = np.where(has_crossing | ~np.any(has_extra, axis=-1), 0.0, np.maximum(hidden, 0.0))
    maximum = np.where(has_crossing, np.pi, maximum)
    minimum = np.where(has_crossing, -np.pi, minimum)
    # With a jump the extremes are the limits +-pi, whatever the stationary points do.
    hidden = np.where(has_crossing, 0.0, hidden)
    at_jump = has_crossing
    # Width of the window in which a crossing's limit +-pi is approached within PEAK_TOL.
    slope = np.abs(jumps.slope.reshape(batch, -1))
    with np.errstate(divide="ignore", invalid="ignore"):
        window = np.where(crossing, PEAK_TOL / slope, 0.0)
    widest = np.where(has_crossing, np.max(window, axis=-1, initial=0.0), np.inf)
    if np.any(origin):
        theta0 = np.where(origin, angle, 0.0)
        powers = np.arange(-(order + 1), order).astype(np.float64)
        dw = _eval_laurent(1j * powers * gamma, -(order + 1), theta0)
        for limit in (np.angle(dw), np.angle(-dw)):
            maximum = np.maximum(maximum, np.max(np.where(origin, limit, -np.inf), axis=-1))
            minimum = np.minimum(minimum, np.min(np.where(origin, limit, np.inf), axis=-1))
    # After the limits Arg(+-w'): a pass through the origin decided within rounding (the exact
    # curve may miss it by a few sigma_w) is flagged too, not silently given the limits.
    near_origin = near_origin_hidden(
        values, valid, w_all, gamma, maximum, minimum, has_crossing, np.any(origin, axis=-1)
    )
    unresolved = near_origin.hidden
    rows = np.flatnonzero(unresolved > PEAK_TOL)
    if rows.size:
        # Recompute these members from their exact parameters in extended precision: every
        # stationary point, jump and pass through the origin at 40+ digits, and eps there
        # (docs/theory.md 6.6a, 6.9).
        unresolved, hidden = unresolved.copy(), hidden.copy()
        maximum, minimum, widest = maximum.copy(), minimum.copy(), widest.copy()
        at_jump = at_jump.copy()
        angles = np.concatenate(
            [np.where(valid[:, : candidates.shape[-1]], candidates, np.nan), near], axis=-1
        )
        for i in rows:
            member = d[np.unravel_index(int(i), shape)] if shape else d
            found = escalated_extremes(member, angles[i], tol=PEAK_TOL)
            if found.resolved:
                maximum[i], minimum[i], widest[i] = found.maximum, found.minimum, found.window
                at_jump[i] = found.jumps
                unresolved[i] = hidden[i] = 0.0  # every stationary point was found at 40+ digits
    _warn_worst(
        np.where(hidden > PEAK_TOL, hidden, 0.0), shape,
        lambda index, where: (
            f"{caller}{where}: stationary points of the error inside a window "
            f"{float(np.max(zeros.undecided_width[index])):.3g} rad wide are undecidable in "
            f"float64; peak and peak-to-peak are uncertain by up to {hidden[index]:.3g} rad"
        ),
        PeakUncertaintyWarning, stacklevel=3,
    )
    # A supremum reached within PEAK_TOL only inside a window narrower than the float64 spacing
    # of theta (docs/theory.md 6.6): exact, but no sample can show it.
    spacing = np.spacing(TWO_PI_F)
    with np.errstate(divide="ignore"):
        narrow = np.where(widest < spacing, spacing / widest, 0.0)
    _warn_worst(
        narrow, shape,
        lambda index, where: (
            f"{caller}{where}: the error reaches its "
            f"{'+-180 deg' if at_jump[index] else 'maximum or minimum'} only inside a "
            f"window {widest[index]:.3g} rad wide, below the float64 resolution of theta "
            f"({spacing:.3g} rad); peak and peak-to-peak are suprema no sample can show"
        ),
        PeakUncertaintyWarning, stacklevel=3,
    )
    _warn_worst(
        np.where(unresolved > PEAK_TOL, unresolved, 0.0), shape,
        lambda index, where: near_origin.message(caller, where, index),
        PeakUncertaintyWarning, stacklevel=3,
    )
    peak = np.maximum(np.abs(maximum), np.abs(minimum))
    return ErrorExtrema(
        peak=peak.reshape(shape),
        peak_to_peak=(maximum - minimum).reshape(shape),
        maximum=maximum.reshape(shape),
        minimum=minimum.reshape(shape),
    )
