"""The exact root-based theory of the atan2 error (theory.md section 3).

Put ``u = e^{i theta}`` and ``z = Cos + i Sin = sum_{k=-K}^{K} gamma_k u^k``.  The error is
``eps = Arg w`` with ``w = z e^{-i theta}``.  Factor ``Q(u) = u^K z(u) = gamma_D prod_j (u - r_j)``;
then, with principal values throughout (theory.md eq. in 3.3 and 3.6)::

    eps = wrap(K_c - m theta + g(theta))
    K_c = arg gamma_D + sum_{|r|>1} arg(-r)
    m   = K + 1 - #{|r| <= 1}                      (the winding class)
    g   = sum_{|r|<=1} arg(1 - r e^{-i theta}) + sum_{|r|>1} arg(1 - e^{i theta} / r)

and the harmonics in the sine convention ``H_n = C_n e^{i phi_n}`` are (theory.md 3.4)::

    H_n = (1/n) [ sum_{|r|<=1} conj(r)^n - sum_{|r|>1} r^{-n} + sum_j (J_j / pi) e^{-i n theta_j} ]

where ``theta_j`` are the points at which the wrapped error jumps by ``J_j`` (``+-2 pi`` where
``w`` crosses the negative real axis; a correction of ``-2 pi`` or ``0`` where the curve passes
through the origin).  Everything here is vectorised over a batch of distortions; roots are stored
in fixed-size padded arrays with a validity mask; they come from the polynomial root solver
:func:`quaderr.model._polyroots.polynomial_roots`.

Every statement was checked against brute-force atan2 (see ``tests/test_theory.py``).
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass
from typing import TypeVar

import numpy as np
from numpy.typing import NDArray

from quaderr._errors import InputError
from quaderr._warnings import JumpUncertaintyWarning
from quaderr.model._clusters import cusp_corrections, straddle_uncertainty
from quaderr.model._escalate_spectrum import escalate, spectrum_rows
from quaderr.model._isolation import trig_zeros
from quaderr.model._polyroots import NEGLIGIBLE, polynomial_roots
from quaderr.model._trig import EPS, error_bound, horner, may_reach_left_half_plane
from quaderr.model.distortion import Distortion

__all__ = [
    "Factorization",
    "JumpPoints",
    "crossing_points",
    "exact_harmonics",
    "factorize",
    "harmonic_components",
    "jump_points",
    "roots",
    "unit_circle_roots",
    "winding_class",
]

FloatArray = NDArray[np.float64]
ComplexArray = NDArray[np.complex128]
BoolArray = NDArray[np.bool_]
IntArray = NDArray[np.int64]
_T = TypeVar("_T", bound=np.generic)

TWO_PI = 2.0 * np.pi

#: Half-width, in units of the rounding bound ``sigma`` of ``z`` (see ``_trig.error_bound``), of
#: the band in which the float64 curve is taken to pass *through* the origin: a root ``r`` is put
#: on the unit circle when ``|z(arg r)| <= ORIGIN_FACTOR * sigma_z``, and a zero of ``Im w`` with
#: ``|w| <= ORIGIN_FACTOR * sigma_w`` is that passage, not a crossing.  Inside the band the side on
#: which the curve passes the origin is below float64 resolution (docs/theory.md 6.4); outside it
#: the root keeps its computed modulus, so a curve 1e-13 from the origin is not snapped.
ORIGIN_FACTOR = 2.0
#: Accuracy promised for the DC and the harmonics (1e-9 deg, in radians); where the rounding of
#: ``Im w`` moves the jump points by more (a crossing next to a tangency), a warning says so.
SPECTRUM_TOL = np.radians(1e-9)
#: Half-widths ``h`` tried for the window beside a passage through the origin in which the
#: error itself fixes the passage's jump correction (:func:`_settle_passages`): ``1e-12 4^k``
#: up to ``1.1`` rad.  Not a tolerance: the smallest at which ``Arg w`` is decided at both ends
#: is taken, and any such ``h`` gives the same correction.
PASSAGE_HALF_WIDTHS = 1e-12 * 4.0 ** np.arange(21)


# ----------------------------------------------------------------- trigonometric polynomials
def _eval_laurent(coeffs: ComplexArray, lowest_power: int, theta: FloatArray) -> ComplexArray:
    """Evaluate ``sum_j coeffs[:, j] e^{i (j + lowest_power) theta}`` at ``theta`` ``(B, P)``.

    Horner's scheme in ``u = e^{i theta}``: one complex exponential per point.
    """
    u = np.exp(1j * theta)
    value = np.zeros(theta.shape, dtype=np.complex128)
    for j in range(coeffs.shape[-1] - 1, -1, -1):
        value = value * u + coeffs[:, j, None]
    return value * u**lowest_power


def unit_circle_roots(coeffs: ComplexArray, lowest_power: int) -> tuple[FloatArray, BoolArray]:
    """Every real zero of the real trigonometric polynomial ``f = sum_p c_p e^{i p theta}``.

    Parameters
    ----------
    coeffs : complex ndarray, shape ``(B, 2P + 1)``
        Hermitian Laurent coefficients (``c_{-p} = conj(c_p)``) of powers ``-P .. P``.
    lowest_power : int
        Power of ``coeffs[..., 0]``; must be ``-P``.

    Returns
    -------
    theta : ndarray, shape ``(B, 2P)``
        Zeros in ``[0, 2 pi)``, padded with ``nan``.
    valid : bool ndarray
        Mask of real zeros.

    Notes
    -----
    Certified isolation of the roots of the half-angle polynomial, see
    :func:`quaderr.model._isolation.trig_zeros` and docs/theory.md 6.2.
    """
    half = (coeffs.shape[-1] - 1) // 2
    if lowest_power != -half:
        raise ValueError(f"lowest_power must be -{half} for {coeffs.shape[-1]} coefficients")
    zeros = trig_zeros(coeffs)
    return zeros.angle, np.isfinite(zeros.angle)


# ----------------------------------------------------------------------------- factorisation
@dataclass(frozen=True)
class Factorization:
    """Roots and winding structure of ``Q(u) = u^K z(u)`` for a batch of distortions.

    Attributes
    ----------
    roots : complex ndarray, shape ``(*batch, 2K)``
        Finite nonzero roots ``r_j`` of ``Q`` (``nan`` where absent: root at 0 or infinity).
    inside, outside, on_circle : bool ndarray, shape ``(*batch, 2K)``
        ``|r| < 1``, ``|r| > 1`` and ``|r| = 1`` (within ``UNIT_CIRCLE_TOL``; those are put
        exactly on the circle).  ``inside`` includes ``on_circle``.
    zero_roots : int ndarray, shape ``(*batch,)``
        Multiplicity of the root ``u = 0``.
    winding : int ndarray, shape ``(*batch,)``
        The class ``m = K + 1 - #{|r| <= 1}``; the lift of ``eps`` winds ``-m`` times a turn.
    constant : ndarray, shape ``(*batch,)``
        ``K_c = arg gamma_D + sum_{|r|>1} arg(-r)`` (not wrapped).
    order : int
        ``K``, the highest harmonic order of the signals.
    gamma : complex ndarray, shape ``(*batch, 2K + 1)``
        The Laurent coefficients of ``z``.
    """

    roots: ComplexArray
    inside: BoolArray
    outside: BoolArray
    on_circle: BoolArray
    zero_roots: IntArray
    winding: IntArray
    constant: FloatArray
    order: int
    gamma: ComplexArray

    @property
    def batch_shape(self) -> tuple[int, ...]:
        """Shape of the batch."""
        return self.winding.shape


def factorize(d: Distortion) -> Factorization:
    """Factor ``u^K z(u)`` into its roots and derive the winding class (theory.md 3.1-3.3, 3.6).

    Raises
    ------
    ValueError
        If a member's signal is identically zero (it has no angle).
    """
    gamma = d.laurent_coefficients()
    shape = gamma.shape[:-1]
    flat = gamma.reshape(-1, gamma.shape[-1])
    scale = np.max(np.abs(flat), axis=-1)
    if np.any(scale == 0):
        index = int(np.flatnonzero(scale == 0)[0])
        where = f" (batch member {np.unravel_index(index, shape)})" if shape else ""
        raise InputError(
            f"the signal is identically zero{where}: Sin = Cos = 0 for every angle, so "
            "atan2 defines no angle"
        )
    order = (flat.shape[-1] - 1) // 2
    r, valid, zero_roots = polynomial_roots(flat)
    modulus = np.abs(np.where(valid, r, 0))
    # On the circle: the float64 curve passes through the origin at theta = arg r, i.e. |z| there
    # is within ORIGIN_FACTOR rounding bounds of 0 (relative, not a fixed distance).
    direction = np.angle(np.where(valid, r, 1.0))
    z_there = np.abs(horner(flat, -order, direction) + 1j * horner(-1j * flat, -order, direction))
    sigma_z = error_bound(flat)[:, None]
    on_circle = valid & (z_there <= ORIGIN_FACTOR * sigma_z)
    r = np.where(on_circle, r / np.where(on_circle, modulus, 1.0), r)
    inside = valid & ((modulus < 1.0) | on_circle)
    outside = valid & ~inside
    n_inside = np.sum(inside, axis=-1) + zero_roots
    winding = (order + 1 - n_inside).astype(np.int64)
    normalized = flat / scale[:, None]
    nonzero = np.abs(normalized) > NEGLIGIBLE
    top = normalized.shape[-1] - 1 - np.argmax(nonzero[:, ::-1], axis=-1)
    lead = normalized[np.arange(flat.shape[0]), top]
    constant = np.angle(lead) + np.sum(np.where(outside, np.angle(-np.where(outside, r, 1)), 0), -1)
    return Factorization(
        roots=r.reshape(*shape, -1),
        inside=inside.reshape(*shape, -1),
        outside=outside.reshape(*shape, -1),
        on_circle=on_circle.reshape(*shape, -1),
        zero_roots=zero_roots.reshape(shape),
        winding=winding.reshape(shape),
        constant=constant.reshape(shape),
        order=order,
        gamma=gamma,
    )


def roots(d: Distortion) -> ComplexArray:
    """Finite nonzero roots ``r_j`` of ``u^K z(u)``, shape ``(*batch, 2K)``, ``nan``-padded."""
    return factorize(d).roots


def winding_class(d: Distortion) -> IntArray:
    """Winding class ``m`` (0: origin inside, 1: outside, 2: reversed), theory.md 3.2."""
    return factorize(d).winding


def lift_terms(fac: Factorization, theta: FloatArray) -> FloatArray:
    """``g(theta)`` of theory.md 3.3 at angles ``theta`` of shape ``(B, P)`` (flat batch).

    ``g = sum_in arg(1 - r e^{-i theta}) - sum_out arg(1 - conj(1/r) e^{-i theta})``.
    """
    r = fac.roots.reshape(-1, fac.roots.shape[-1])
    inside = fac.inside.reshape(r.shape)
    outside = fac.outside.reshape(r.shape)
    rho = np.where(inside, r, np.where(outside, np.conj(1.0 / np.where(outside, r, 1.0)), 0))
    sign = np.where(inside, 1.0, np.where(outside, -1.0, 0.0))
    factor = 1.0 - rho[:, None, :] * np.exp(-1j * theta)[..., None]
    return np.sum(sign[:, None, :] * np.angle(factor), axis=-1)


# ----------------------------------------------------------------------------- jumps
@dataclass(frozen=True)
class JumpPoints:
    """Points where the wrapped error jumps, relative to the continuous lift.

    Attributes
    ----------
    angle : ndarray, shape ``(*batch, J)``
        Angles ``theta_j`` in ``[0, 2 pi)``, ``nan`` where unused.
    size : ndarray, shape ``(*batch, J)``
        ``J_j``: ``+-2 pi`` at a crossing of the negative real axis, ``-2 pi`` or ``0`` at a
        passage through the origin (the correction to the lift's own ``+pi``); 0 where unused.
    through_origin : bool ndarray, shape ``(*batch, J)``
        Whether the point is a passage of the curve through the origin.
    slope : ndarray, shape ``(*batch, J)``
        ``d eps / d theta`` just beside a crossing (``nan`` elsewhere): the one-sided limits
        ``+-pi`` are approached within ``tol`` only in a window ``tol / |slope|`` wide.
    uncertainty : ndarray, shape ``(*batch,)``
        Bound (radians) on the error that float64 rounding of ``Im w`` causes in the DC and in
        every harmonic through the jump positions, docs/theory.md 6.5:
        ``2 (sum_j sigma_f / |f'(theta_j)| + sum of the widths of the undecidable
        tangencies of Im w that are not on the positive real axis)``.
    root_uncertainty : ndarray, shape ``(*batch,)``
        Bound (radians) on the error that the rounding of ``z`` causes in the DC and in every
        harmonic through roots whose side of the unit circle matters one by one (a cusp of
        the curve next to the origin, docs/theory.md 6.8; ``_clusters.straddle_uncertainty``),
        and through the windows of clusters of roots on the circle (``_clusters.cusp_corrections``).
    window_square : ndarray, shape ``(*batch,)``
        Bound on what those windows move the mean square of ``eps`` (for the rms bound of
        :func:`quaderr.model.metrics.error_metrics`).
    """

    angle: FloatArray
    size: FloatArray
    through_origin: BoolArray
    slope: FloatArray
    uncertainty: FloatArray
    root_uncertainty: FloatArray
    window_square: FloatArray


def crossing_points(fac: Factorization) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray]:
    """Crossings of ``w`` over the negative real axis and their jumps ``+-2 pi`` (flat batch).

    Returns
    -------
    angle, size, slope : ndarray, shape ``(B, 2K + 2)``
        Crossing angles (``nan``-padded), jumps, and ``d eps / d theta`` there.
    uncertainty : ndarray, shape ``(B,)``
        See :class:`JumpPoints`.

    Notes
    -----
    ``Im w = sum_p c_p u^p`` with ``c_p = (d_p - conj(d_{-p})) / (2i)`` and ``d_p = gamma_{p+1}``
    (docs/theory.md 3.4, 3.6).  All its real zeros are found by certified isolation
    (:func:`quaderr.model._isolation.trig_zeros`); those with ``Re w < 0`` are the crossings, and
    the jump is ``+2 pi`` where ``Im w`` goes from negative to positive.  A zero with ``|w|`` within
    ``ORIGIN_FACTOR`` rounding bounds of 0 is a passage through the origin (handled by
    :func:`jump_points`).  A near-tangency is decided by the sign of ``Im w`` at its extremum.
    """
    gamma = fac.gamma.reshape(-1, fac.gamma.shape[-1])
    batch, width = gamma.shape
    order = fac.order
    # d_p for p = -K-1 .. K+1 (pad with zeros at p = K, K+1).
    d = np.zeros((batch, width + 2), dtype=np.complex128)
    d[:, :width] = gamma
    c = (d - np.conj(d[:, ::-1])) / 2j  # powers -(K+1) .. K+1
    # The coefficients of Im w are rounded themselves: fl(a - b) = (a - b)(1 + delta) in each
    # real component with |delta| <= EPS / 2, so |fl(a - b) - (a - b)| <= (EPS / 2)|a - b|, and
    # the division by 2i is exact (a swap and a halving); hence the exact c_p is within
    # (EPS / 2) |c_p| / (1 - EPS / 2) <= EPS |c_p| of the computed one.  That joins the
    # rounding of the evaluation in every decision of the isolation and in the shift of each
    # crossing (it is below 1 / (4 n) of error_bound(c), 4 n EPS sum |c_p|).
    c_error = EPS * np.abs(c)
    sigma_w = error_bound(gamma)[:, None]
    # Where Re w > 0 is certified beyond its rounding no zero of Im w is a crossing (nor is a
    # near-tangency on the positive real axis uncertain): only the other rows are searched.
    rows = may_reach_left_half_plane(d, sigma_w[:, 0])
    # A curve on the real axis within rounding (sum |c_p| <= ORIGIN_FACTOR sigma_w bounds |Im w|
    # on the whole circle: Im w = 0 in float64, e.g. all gamma real): the sign of Im w is noise
    # everywhere, so its zeros are no crossings; eps is 0 or pi and jumps only where the curve
    # passes through the origin, which jump_points handles (the convention Arg(-1) = pi).
    on_axis = np.sum(np.abs(c), axis=-1) <= ORIGIN_FACTOR * sigma_w[:, 0]
    rows = rows[~on_axis[rows]]
    theta = np.full((batch, 2 * order + 2), np.nan)
    direction = np.zeros((batch, 2 * order + 2))
    unresolved = np.zeros(batch)
    if rows.size:
        zeros = trig_zeros(c[rows], c_error[rows])
        theta[rows] = zeros.angle
        direction[rows] = zeros.direction
        # An undecidable near-tangency matters where one of its zeros may lie on the negative
        # real axis (a possible pair of jumps, or one jump beside a passage through the origin)
        # or within rounding of the origin; one wholly on the positive axis makes no jump
        # whichever way float64 would decide it.  Its zeros lie within its width ``h`` of the
        # extremum ``e``, where Re w >= Re w(e) - |Re w'(e)| h - W2 h^2 / 2 (|w''| <= W2 = sum
        # k^2 |gamma_k|): a tangency 1e-13 right of the origin reaches Re w < 0 within 1e-7 rad.
        at = zeros.undecided_angle
        has = np.isfinite(at)
        where = np.where(has, at, 0.0)
        w_at = _eval_laurent(gamma[rows], -(order + 1), where)
        powers = np.arange(-(order + 1), order, dtype=np.float64)
        dw_at = _eval_laurent(1j * powers * gamma[rows], -(order + 1), where)
        w2 = np.sum(powers**2 * np.abs(gamma[rows]), axis=-1)[:, None]
        reach = zeros.undecided_width
        low_re = w_at.real - np.abs(dw_at.real) * reach - 0.5 * w2 * reach**2
        matters = has & (low_re <= ORIGIN_FACTOR * sigma_w[rows])
        unresolved[rows] = np.sum(np.where(matters, zeros.undecided_width, 0.0), axis=-1)
    ok = np.isfinite(theta)
    safe = np.where(ok, theta, 0.0)
    w = _eval_laurent(gamma, -(order + 1), safe)
    sigma_f = (error_bound(c) + np.sum(c_error, axis=-1))[:, None]
    slope_f = horner(c, -(order + 1), safe, 1)
    crossing = ok & (w.real < 0) & (np.abs(w) > ORIGIN_FACTOR * sigma_w)
    sizes = np.where(crossing, direction * TWO_PI, 0.0)
    angles = np.where(crossing, theta, np.nan)
    # d eps / d theta = d Im w / d theta / Re w on the negative real axis (Im w = 0 there).
    slopes = np.where(crossing, slope_f / np.where(crossing, w.real, 1.0), np.nan)
    with np.errstate(divide="ignore", invalid="ignore"):
        shift = np.where(crossing, sigma_f / np.abs(slope_f), 0.0)
    uncertainty = 2.0 * (np.sum(shift, axis=-1) + unresolved)
    return angles, sizes, slopes, uncertainty


def _leading(fac: Factorization) -> tuple[ComplexArray, IntArray]:
    """``lead`` and ``zero`` of ``Q = u^K z = lead u^zero prod (u - r_j)`` (scaled to max 1)."""
    gamma = fac.gamma.reshape(-1, fac.gamma.shape[-1])
    normalized = gamma / np.max(np.abs(gamma), axis=-1, keepdims=True)
    nonzero = np.abs(normalized) > NEGLIGIBLE
    top = normalized.shape[-1] - 1 - np.argmax(nonzero[:, ::-1], axis=-1)
    return normalized[np.arange(gamma.shape[0]), top], fac.zero_roots.reshape(-1)


def _root_uncertainty(fac: Factorization) -> FloatArray:
    """Bound on the move of the DC and of every harmonic through the roots (flat batch).

    The rounding of ``z`` moves them through roots whose side of the unit circle matters one by
    one (a cusp next to the origin).  See :func:`quaderr.model._clusters.straddle_uncertainty` and
    docs/theory.md 6.8; roots in a group on one side enter through power sums and are not
    counted.
    """
    gamma = fac.gamma.reshape(-1, fac.gamma.shape[-1])
    batch = gamma.shape[0]
    lead, zero = _leading(fac)
    return straddle_uncertainty(
        gamma / np.max(np.abs(gamma), axis=-1, keepdims=True),
        fac.roots.reshape(batch, -1),
        fac.inside.reshape(batch, -1),
        fac.outside.reshape(batch, -1),
        fac.on_circle.reshape(batch, -1),
        lead,
        zero,
    )


def _cusp_corrections(
    fac: Factorization,
    on_circle: BoolArray,
    theta0: FloatArray,
    undecided: BoolArray,
    cross_angle: FloatArray,
    cross_size: FloatArray,
    origin_size: FloatArray,
) -> tuple[FloatArray, FloatArray]:
    """Jump corrections of a cusp within rounding of the origin, in place (flat batch).

    Returns the bounds on what the clusters' windows move the DC and the harmonics, and the
    mean square, shape ``(B,)`` each.  See :func:`quaderr.model._clusters.cusp_corrections`
    (docs/theory.md 6.8).
    """
    lead, zero = _leading(fac)
    batch = lead.shape[0]
    return cusp_corrections(
        fac.gamma.reshape(batch, -1), fac.roots.reshape(batch, -1), lead, zero, on_circle,
        fac.inside.reshape(batch, -1), fac.outside.reshape(batch, -1),
        fac.winding.reshape(batch), theta0, undecided,
        ORIGIN_FACTOR * error_bound(fac.gamma.reshape(batch, -1)), cross_angle, cross_size,
        origin_size,
    )


def _settle_passages(
    fac: Factorization,
    on_circle: BoolArray,
    theta0: FloatArray,
    cross_angle: FloatArray,
    cross_size: FloatArray,
    origin_size: FloatArray,
) -> None:
    """Fix the jump correction of each passage through the origin by the error beside it.

    In place in ``origin_size`` (flat batch).  The direction rule of :func:`jump_points` reads
    ``Arg w'`` at the passage alone; where the curve is tangent to the real axis within rounding
    of the origin (``w = sin theta + i c (1 - cos theta)``, ``c`` within a few hundred ulp of
    ``1/2``) the root is put on the circle while the exact curve passes just below the origin,
    with a crossing of the negative real axis some ``sqrt(|w(theta_0)| / |Im w''|)`` (1e-8 ..
    1e-7 rad) before it.  The crossing is real, and :func:`crossing_points` finds it; with the
    passage's own ``-pi`` it made a jump ``-2 pi`` too many, a DC off by ``pi`` (the
    tangency's ``Arg w'`` says nothing about which side of the origin the curve passes).
    Instead, as for a cluster (:func:`quaderr.model._clusters.cusp_corrections`), the sum of the
    jumps in a window ``[theta_0 - h, theta_0 + h]`` is read off the error itself: ``D = eps -
    L`` (``L`` the continuous lift, with its ``+pi`` at the root) is a step function whose steps
    are the corrections and the crossings, so the passage's correction is ``D(theta_0 + h) -
    D(theta_0 - h)`` (rounded to a multiple of ``2 pi``) less the crossings found inside.  ``h``
    is the smallest of ``1e-12 4^k`` at which ``Arg w`` is decided at both ends: ``Re w`` or
    ``|Im w|`` above ``ORIGIN_FACTOR sigma_w``, beyond the rounding of ``w`` (so ``eps`` is
    known to well within ``pi`` there and ``D`` exactly), and less than half the gap to the
    next passage; where no such ``h`` exists the direction rule stands.  This moves no jump:
    the crossings stay where :func:`crossing_points` put them, with their uncertainty; the
    passage gets the remainder (docs/theory.md 6.4).
    """
    batch = on_circle.shape[0]
    rows = np.flatnonzero(np.any(on_circle, axis=-1))
    if rows.size == 0:
        return
    order = fac.order
    gamma = fac.gamma.reshape(batch, -1)
    band = ORIGIN_FACTOR * error_bound(gamma)
    for b in rows.tolist():
        members = np.flatnonzero(on_circle[b])
        t = theta0[b, members]
        apart = np.abs(np.mod(t[:, None] - t[None, :] + np.pi, TWO_PI) - np.pi)
        np.fill_diagonal(apart, np.inf)
        gap = np.min(apart, axis=-1)
        ends = t[:, None, None] + PASSAGE_HALF_WIDTHS[None, :, None] * np.array([-1.0, 1.0])
        w = _eval_laurent(gamma[b : b + 1], -(order + 1), ends.reshape(1, -1)).reshape(ends.shape)
        decided = np.all((w.real > band[b]) | (np.abs(w.imag) > band[b]), axis=-1)
        decided &= PASSAGE_HALF_WIDTHS[None, :] < gap[:, None] / 2
        if not np.any(decided):
            continue
        pick = np.argmax(decided, axis=-1)
        settled = np.flatnonzero(np.any(decided, axis=-1))
        at = np.arange(t.size)
        edge = ends[at, pick]  # (R, 2)
        w_edge = w[at, pick]
        sub = _row(fac, b)
        lift = (sub.constant[0] - float(sub.winding[0]) * edge
                + lift_terms(sub, edge.reshape(1, -1)).reshape(edge.shape))
        steps = np.angle(w_edge[:, 1]) - np.angle(w_edge[:, 0]) - (lift[:, 1] - lift[:, 0])
        for i in settled.tolist():
            low, high = edge[i]
            inner = np.isfinite(cross_angle[b]) & (
                np.mod(cross_angle[b] - low, TWO_PI) <= high - low)
            origin_size[b, members[i]] = TWO_PI * np.round(steps[i] / TWO_PI) - float(
                np.sum(cross_size[b, inner]))


def _row(fac: Factorization, b: int) -> Factorization:
    """Member ``b`` of the flat batch of ``fac`` as a batch of one."""
    lead = len(fac.batch_shape)
    return Factorization(
        roots=_pick(fac.roots, lead, b), inside=_pick(fac.inside, lead, b),
        outside=_pick(fac.outside, lead, b), on_circle=_pick(fac.on_circle, lead, b),
        zero_roots=_pick(fac.zero_roots, lead, b), winding=_pick(fac.winding, lead, b),
        constant=_pick(fac.constant, lead, b), order=fac.order, gamma=_pick(fac.gamma, lead, b))


def _pick(a: NDArray[_T], lead: int, b: int) -> NDArray[_T]:
    """Row ``b`` of ``a`` with its ``lead`` batch axes flattened, keeping a batch axis of 1."""
    return a.reshape(-1, *a.shape[lead:])[b : b + 1]


def jump_points(d: Distortion | Factorization) -> JumpPoints:
    """All jump points of the wrapped error (docs/theory.md 3.4), shape ``(*batch, J)``.

    Notes
    -----
    At a passage of the curve through the origin at ``theta_0`` (a root ``r = e^{i theta_0}``),
    the lift jumps by ``+pi`` (the term ``arg(1 - r e^{-i theta})``) while the wrapped error
    jumps by ``Arg(w') - Arg(-w')``, i.e. ``+pi`` if ``Arg w'(theta_0) > 0`` and ``-pi``
    otherwise.  The difference, ``0`` or ``-2 pi``, is recorded as the jump correction.
    """
    fac = d if isinstance(d, Factorization) else factorize(d)
    shape = fac.batch_shape
    gamma = fac.gamma.reshape(-1, fac.gamma.shape[-1])
    batch = gamma.shape[0]
    order = fac.order
    cross_angle, cross_size, cross_slope, uncertainty = crossing_points(fac)
    r = fac.roots.reshape(batch, -1)
    on_circle = fac.on_circle.reshape(batch, -1)
    theta0 = np.mod(np.angle(np.where(on_circle, r, 1.0)), TWO_PI)
    powers = np.arange(-(order + 1), order).astype(np.float64)
    dw = _eval_laurent(1j * powers * gamma, -(order + 1), theta0)
    # The direction rule reads the sign of Im w'; it is undecidable where |Im w'| is within the
    # rounding of w' (error_bound of its coefficients) plus what the root's angle error moves
    # it: the root is put on the circle where |z| <= ORIGIN_FACTOR sigma_z, so its angle is off
    # by up to that over |w'|, and |w''| <= sum k^2 |gamma_k|.  There (a curve running along the
    # real axis, e.g. Im w = 0) w' is taken as real, and Arg in (-pi, pi] gives +pi for w' < 0:
    # exact for a real curve; such passages are grouped into clusters, whose window checks the
    # choice and bounds what a curve just off the axis would change (_clusters.cusp_corrections).
    derivative = 1j * powers * gamma
    sigma_dw = error_bound(derivative)[:, None]
    curvature = np.sum(powers**2 * np.abs(gamma), axis=-1)[:, None]
    with np.errstate(divide="ignore", invalid="ignore"):
        drift = curvature * ORIGIN_FACTOR * error_bound(gamma)[:, None] / np.abs(dw)
    undecided = on_circle & ~(np.abs(dw.imag) > ORIGIN_FACTOR * (sigma_dw + drift))
    actual = np.where(np.where(undecided, dw.real < 0, np.angle(dw) > 0), np.pi, -np.pi)
    origin_size = np.where(on_circle, actual - np.pi, 0.0)
    _settle_passages(fac, on_circle, theta0, cross_angle, cross_size, origin_size)
    window, window_square = _cusp_corrections(
        fac, on_circle, theta0, undecided, cross_angle, cross_size, origin_size)
    origin_angle = np.where(on_circle, theta0, np.nan)
    angle = np.concatenate([cross_angle, origin_angle], axis=-1)
    size = np.concatenate([cross_size, origin_size], axis=-1)
    slope = np.concatenate([cross_slope, np.full(origin_angle.shape, np.nan)], axis=-1)
    through = np.concatenate([np.zeros_like(cross_size, dtype=bool), on_circle], axis=-1)
    return JumpPoints(
        angle=angle.reshape(*shape, -1),
        size=size.reshape(*shape, -1),
        through_origin=through.reshape(*shape, -1),
        slope=slope.reshape(*shape, -1),
        uncertainty=uncertainty.reshape(shape),
        root_uncertainty=(_root_uncertainty(fac) + window).reshape(shape),
        window_square=window_square.reshape(shape),
    )


# ----------------------------------------------------------------------------- harmonics
@dataclass(frozen=True)
class HarmonicComponents:
    """``H_n = (1/n) sum_a weight_a * base_a^n`` and the exact DC, for a flat batch."""

    weight: ComplexArray
    base: ComplexArray
    dc: FloatArray


def harmonic_components(fac: Factorization, jumps: JumpPoints) -> HarmonicComponents:
    """Geometric components of the harmonics and the DC (theory.md 3.4, general DC rule).

    Notes
    -----
    Components: ``(1, conj r)`` for roots inside or on the circle, ``(-1, 1/r)`` for roots
    outside, ``(J_j/pi, e^{-i theta_j})`` for jumps.  The DC is::

        C0 = K_c - m (theta_ref + pi) - (L - wrap(L))
             + sum_j J_j (1 - ((theta_j - theta_ref) mod 2 pi) / 2 pi)

    with ``L = K_c - m theta_ref + g(theta_ref)`` and ``theta_ref`` the midpoint of the largest
    gap between jump points (so the lift is continuous and away from a wrap there).
    """
    batch = int(np.prod(fac.batch_shape, dtype=np.int64))
    r = fac.roots.reshape(batch, -1)
    inside = fac.inside.reshape(batch, -1)
    outside = fac.outside.reshape(batch, -1)
    angle = jumps.angle.reshape(batch, -1)
    size = jumps.size.reshape(batch, -1)
    used = np.isfinite(angle)
    safe_r = np.where(inside | outside, r, 1.0)
    weight = np.concatenate(
        [
            np.where(inside, 1.0, 0.0) + np.where(outside, -1.0, 0.0),
            np.where(used, size / np.pi, 0.0),
        ],
        axis=-1,
    ).astype(np.complex128)
    base = np.concatenate(
        [
            np.where(inside, np.conj(safe_r), np.where(outside, 1.0 / safe_r, 0.0)),
            np.where(used, np.exp(-1j * np.where(used, angle, 0.0)), 0.0),
        ],
        axis=-1,
    )
    # Reference angle: midpoint of the largest circular gap between all jump points.
    points = np.sort(np.where(used, angle, np.inf), axis=-1)
    count = np.sum(used, axis=-1)
    theta_ref = np.zeros(batch)
    has = count > 0
    if np.any(has):
        p = points[has]
        n = count[has]
        first = p[:, 0]
        last = p[np.arange(p.shape[0]), n - 1]
        finite = np.isfinite(p)
        gaps = np.diff(np.where(finite, p, 0.0), axis=-1)
        gaps = np.where(finite[:, 1:], gaps, -np.inf)
        wrap_gap = first + TWO_PI - last
        best_inner = np.argmax(gaps, axis=-1) if p.shape[-1] > 1 else np.zeros(p.shape[0], int)
        inner = (
            np.take_along_axis(gaps, best_inner[:, None], -1)[:, 0]
            if p.shape[-1] > 1
            else np.full(p.shape[0], -np.inf)
        )
        start = np.take_along_axis(p, best_inner[:, None], -1)[:, 0]
        mid_inner = start + 0.5 * inner
        mid_wrap = last + 0.5 * wrap_gap
        theta_ref[has] = np.mod(np.where(inner > wrap_gap, mid_inner, mid_wrap), TWO_PI)
    m = fac.winding.reshape(batch).astype(np.float64)
    constant = fac.constant.reshape(batch)
    lift = constant - m * theta_ref + lift_terms(fac, theta_ref[:, None])[:, 0]
    wrapped = lift - TWO_PI * np.round(lift / TWO_PI)
    wrapped = np.where(wrapped <= -np.pi, wrapped + TWO_PI, wrapped)
    rel = np.mod(np.where(used, angle, 0.0) - theta_ref[:, None], TWO_PI)
    jump_sum = np.sum(np.where(used, size * (1.0 - rel / TWO_PI), 0.0), axis=-1)
    dc = constant - m * (theta_ref + np.pi) - (lift - wrapped) + jump_sum
    return HarmonicComponents(weight=weight, base=base, dc=dc)


def warn_uncertain(jumps: JumpPoints, caller: str) -> None:
    """A JumpUncertaintyWarning where the jumps or the roots leave more than ``SPECTRUM_TOL``.

    The stated bound is ``jumps.uncertainty + jumps.root_uncertainty`` of the worst member; the
    message names the larger of the two causes.
    """
    jump = np.asarray(jumps.uncertainty)
    root = np.asarray(jumps.root_uncertainty)
    uncertainty = jump + root
    bad = uncertainty > SPECTRUM_TOL
    if np.any(bad):
        index = int(np.argmax(np.where(bad, uncertainty, -np.inf)))
        shape = uncertainty.shape
        member = tuple(int(i) for i in np.unravel_index(index, shape))
        where = f" (batch member {member})" if shape else ""
        if root.reshape(-1)[index] > jump.reshape(-1)[index]:
            cause = (
                "the curve has a cusp next to the origin (a near-double root of z on both "
                "sides of the unit circle) that float64 cannot resolve"
            )
        else:
            cause = (
                "a crossing of the negative real axis lies next to a tangency that float64 "
                "barely resolves"
            )
        warnings.warn(
            f"{caller}{where}: {cause}; the DC, harmonics and rms are uncertain by up to "
            f"{uncertainty.reshape(-1)[index]:.3g} rad",
            JumpUncertaintyWarning,
            stacklevel=3,
        )


def exact_harmonics(d: Distortion, n_harmonics: int) -> tuple[FloatArray, ComplexArray]:
    """Exact DC and complex harmonics ``H_n = C_n e^{i phi_n}``, ``n = 1..n_harmonics`` (radians).

    Returns
    -------
    dc : ndarray, shape ``(*batch,)``
    harmonics : complex ndarray, shape ``(*batch, n_harmonics)``

    Notes
    -----
    theory.md 3.4:
    ``H_n = (1/n)[sum_in conj(r)^n - sum_out r^{-n} + sum_j (J_j/pi) e^{-i n theta_j}]``.
    The powers are computed by repeated multiplication.  Members whose float64 bound exceeds the
    promise (a cusp next to the origin, or a crossing next to a tangency) are recomputed from
    their parameters at 40 digits (:mod:`quaderr.model._escalate_spectrum`, docs/theory.md 6.9).
    """
    fac = factorize(d)
    jumps = jump_points(fac)
    exact = escalate(
        d, spectrum_rows(jumps, SPECTRUM_TOL), n_harmonics, tol=SPECTRUM_TOL,
        float_bound=jumps.uncertainty + jumps.root_uncertainty, caller="error_spectrum",
        stacklevel=4,
    )
    warn_uncertain(exact.settle(jumps), "error_spectrum")
    comps = harmonic_components(fac, jumps)
    shape = fac.batch_shape
    batch = comps.dc.shape[0]
    harmonics = np.empty((batch, n_harmonics), dtype=np.complex128)
    # Move the used components of each row to the front and drop columns no row uses.
    used = comps.weight != 0
    order_idx = np.argsort(~used, axis=-1, kind="stable")
    count = int(np.max(np.sum(used, axis=-1), initial=0))
    weight = np.take_along_axis(comps.weight, order_idx, -1)[:, :count]
    base = np.take_along_axis(comps.base, order_idx, -1)[:, :count]
    power = np.ones_like(base)
    for n in range(1, n_harmonics + 1):
        power *= base
        harmonics[:, n - 1] = np.einsum("bj,bj->b", weight, power) / n
    dc = comps.dc.copy()
    dc[exact.rows] = exact.dc
    harmonics[exact.rows] = exact.harmonics
    return dc.reshape(shape), harmonics.reshape(*shape, n_harmonics)
