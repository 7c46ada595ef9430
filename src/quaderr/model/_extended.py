"""Extended precision for the few distortions that float64 cannot decide (docs/theory.md 6.9).

A distortion's float64 parameters are exact binary numbers, so its error ``eps(theta)``, its
spectrum and its extremes are defined exactly by them.  Float64 evaluation rounds the Laurent
coefficients ``gamma_k`` (phases through ``e^{i phi}``, sums of terms) by about
``sigma = EPS sum |gamma_k|``; where the curve passes within a few ``sigma`` of the origin (a
cusp) that rounding alone moves ``Arg w`` by ``O(sigma / |w|)``, beyond any tolerance.  This
module rebuilds the coefficients from the parameters in mpmath at ``dps`` decimal digits
(default 40, i.e. a rounding of ``1e-40 sum |gamma_k|``), so that the members the float64 code
flags can be recomputed exactly enough: ``Arg w`` at a point to ``1e-40 sum|gamma| / |w|``.

Only this module imports mpmath (pyproject's ``mpmath-contained`` contract).  Callers import it
lazily, on the escalation path, and work inside ``mpmath.workdps(dps)``: every function here
sets its own precision and returns mpmath numbers that carry it, but arithmetic done by the
caller rounds to the caller's context.
"""

from __future__ import annotations

import inspect
import threading
from contextlib import AbstractContextManager
from dataclasses import dataclass
from typing import Any

import mpmath as mp
import numpy as np
from numpy.typing import NDArray

from quaderr._errors import InputError
from quaderr.model.distortion import SCALAR_FIELDS, Distortion

__all__ = [
    "DEFAULT_DPS",
    "LOCK",
    "ExactSpectrum",
    "argument_mp",
    "coefficient_errors",
    "error_mp",
    "imaginary_part_coefficients_mp",
    "laurent_coefficients_mp",
    "pi_mp",
    "polynomial_roots_mp",
    "precision",
    "resolution_mp",
    "spectrum_mp",
    "stationary_coefficients_mp",
    "w_derivatives_mp",
    "w_mp",
]

#: Decimal digits of the escalation path: 40 digits (a rounding of ``1e-40 sum|gamma|``) leave
#: ``Arg w`` exact to 1e-18 rad wherever the curve stays ``1e-22 sum|gamma|`` from the origin,
#: i.e. far below float64's own resolution of theta (``1.1e-16 |theta|``), so any dip that
#: float64 can place is resolved.
DEFAULT_DPS = 40

#: mpmath's working precision (``mp.prec``) is one process-global setting that ``workdps``
#: changes and restores: two threads escalating at once would round at each other's precision.
#: Callers hold this lock for a whole escalation (``_escalate_peaks``).
LOCK = threading.RLock()

_POLYROOTS_ASC = "asc" in inspect.signature(mp.polyroots).parameters


def laurent_coefficients_mp(d: Distortion, *, dps: int = DEFAULT_DPS) -> list[mp.mpc]:
    """The Laurent coefficients ``gamma_{-K} .. gamma_K`` of one distortion, at ``dps`` digits.

    Parameters
    ----------
    d : Distortion
        A single distortion (``batch_shape == ()``); index a batch first (``d[i]``).
    dps : int
        Decimal digits of the computation.

    Returns
    -------
    list of mpmath.mpc, length ``2K + 1``
        Entry ``j`` is ``gamma_{j-K}`` (the order of :meth:`Distortion.laurent_coefficients`).

    Notes
    -----
    The formulas of :class:`Distortion` (``z = Cos + i Sin = sum_k gamma_k e^{ik theta}``)::

        gamma_0  = A0 + i B0
        gamma_1  = (A1 e^{i phi_c} + B1 e^{i phi_s}) / 2 + (1+i) dc / 2 + (1-i) ds / 2
        gamma_-1 = (A1 e^{-i phi_c} - B1 e^{-i phi_s}) / 2 + (1+i) dc / 2 - (1-i) ds / 2
        gamma_k  = (a_k e^{i alpha_k} + b_k e^{i beta_k}) / 2
        gamma_-k = (a_k e^{-i alpha_k} - b_k e^{-i beta_k}) / 2

    evaluated from the exact float64 parameters with every operation rounded at ``dps`` digits.
    """
    if d.batch_shape != ():
        raise InputError(
            f"laurent_coefficients_mp takes one distortion, got batch shape {d.batch_shape}"
        )
    order = d.max_order
    with mp.workdps(dps):
        p = {name: mp.mpf(float(getattr(d, name))) for name in SCALAR_FIELDS}
        half = mp.mpf(1) / 2
        e_c, e_s = mp.expj(p["cos_phase"]), mp.expj(p["sin_phase"])
        gamma = [mp.mpc(0)] * (2 * order + 1)
        gamma[order] = mp.mpc(p["cos_offset"], p["sin_offset"])
        gamma[order + 1] = (
            half * (p["cos_amplitude"] * e_c + p["sin_amplitude"] * e_s)
            + mp.mpc(half, half) * p["common_cos"]
            + mp.mpc(half, -half) * p["common_sin"]
        )
        gamma[order - 1] = (
            half * (p["cos_amplitude"] * mp.conj(e_c) - p["sin_amplitude"] * mp.conj(e_s))
            + mp.mpc(half, half) * p["common_cos"]
            - mp.mpc(half, -half) * p["common_sin"]
        )
        for k, (amplitude, phase) in d.cos_harmonics.items():
            term = mp.mpf(float(amplitude)) * mp.expj(mp.mpf(float(phase)))
            gamma[order + k] += half * term
            gamma[order - k] += half * mp.conj(term)
        for k, (amplitude, phase) in d.sin_harmonics.items():
            term = mp.mpf(float(amplitude)) * mp.expj(mp.mpf(float(phase)))
            gamma[order + k] += half * term
            gamma[order - k] -= half * mp.conj(term)
    return gamma


def w_mp(gamma: list[mp.mpc], theta: float | mp.mpf, *, dps: int = DEFAULT_DPS) -> mp.mpc:
    """``w(theta) = z(theta) e^{-i theta} = sum_k gamma_k e^{i (k-1) theta}``, at ``dps`` digits.

    ``gamma`` as returned by :func:`laurent_coefficients_mp`; Horner in ``u = e^{i theta}``.
    """
    order = (len(gamma) - 1) // 2
    with mp.workdps(dps):
        u = mp.expj(mp.mpf(theta))
        value = mp.mpc(0)
        for coefficient in reversed(gamma):
            value = value * u + coefficient
        return value * u ** (-(order + 1))


def error_mp(gamma: list[mp.mpc], theta: float | mp.mpf, *, dps: int = DEFAULT_DPS) -> mp.mpf:
    """The wrapped error ``eps(theta) = Arg w(theta)`` in ``(-pi, pi]``, at ``dps`` digits.

    Exact to about ``10^-dps sum|gamma_k| / |w(theta)|`` rad.
    """
    with mp.workdps(dps):
        return mp.arg(w_mp(gamma, theta, dps=dps))


def precision(dps: int) -> AbstractContextManager[Any]:
    """The context in which a caller's own arithmetic on the numbers of this module is exact.

    ``mpmath.workdps(dps)``: inside it, ``+ - * /``, ``abs`` and comparisons of the returned
    mpmath numbers round at ``dps`` digits (outside, at mpmath's default 15).
    """
    return mp.workdps(dps)


def pi_mp(dps: int = DEFAULT_DPS) -> mp.mpf:
    """``pi`` at ``dps`` digits."""
    with mp.workdps(dps):
        return +mp.pi


def resolution_mp(dps: int = DEFAULT_DPS) -> mp.mpf:
    """``10^-dps``: the relative rounding of one operation at ``dps`` digits (to a factor 2)."""
    with mp.workdps(dps):
        return mp.mpf(10) ** (-dps)


def argument_mp(value: mp.mpc, *, dps: int = DEFAULT_DPS) -> mp.mpf:
    """``Arg value`` in ``(-pi, pi]``, at ``dps`` digits."""
    with mp.workdps(dps):
        return mp.arg(value)


def w_derivatives_mp(
    gamma: list[mp.mpc], theta: float | mp.mpf, *, dps: int = DEFAULT_DPS
) -> tuple[mp.mpc, mp.mpc, mp.mpc]:
    """``w``, ``dw/dtheta`` and ``d^2 w/dtheta^2`` at ``theta``, at ``dps`` digits.

    ``w = sum_p d_p u^p`` with ``d_p = gamma_{p+1}``, ``p = -(K+1) .. K-1``, ``u = e^{i theta}``:
    ``w' = sum_p i p d_p u^p`` and ``w'' = -sum_p p^2 d_p u^p``.
    """
    order = (len(gamma) - 1) // 2
    with mp.workdps(dps):
        u = mp.expj(mp.mpf(theta))
        power = u ** (-(order + 1))
        w = w1 = w2 = mp.mpc(0)
        for j, coefficient in enumerate(gamma):
            p = j - order - 1
            term = coefficient * power
            w += term
            w1 += mp.mpc(0, p) * term
            w2 -= p * p * term
            power *= u
        return w, w1, w2


def stationary_coefficients_mp(gamma: list[mp.mpc], *, dps: int = DEFAULT_DPS) -> list[mp.mpc]:
    """Laurent coefficients of ``Im(conj(w) w')`` (powers ``-2K .. 2K``), at ``dps`` digits.

    ``d eps / d theta = Im(conj(w) w') / |w|^2``: its real zeros are the stationary points of
    the error.  With ``w = sum_p d_p u^p`` on the circle, ``conj(w) w' = sum_{p,q} conj(d_p)
    i q d_q u^{q-p}``, and ``Im g = (g - conj g) / 2i`` with ``conj(u^m) = u^{-m}`` (the same
    construction as ``metrics._stationary_polynomial`` in float64).
    """
    order = (len(gamma) - 1) // 2
    width = len(gamma)
    with mp.workdps(dps):
        prod = [mp.mpc(0)] * (2 * width - 1)
        for i, left in enumerate(gamma):
            start = width - 1 - i
            conj_left = mp.conj(left)
            for j, right in enumerate(gamma):
                q = j - order - 1
                prod[start + j] += conj_left * mp.mpc(0, q) * right
        return [(prod[m] - mp.conj(prod[-1 - m])) / mp.mpc(0, 2) for m in range(len(prod))]


def imaginary_part_coefficients_mp(
    gamma: list[mp.mpc], *, dps: int = DEFAULT_DPS
) -> list[mp.mpc]:
    """Laurent coefficients of ``Im w`` (powers ``-(K+1) .. K+1``), at ``dps`` digits.

    ``Im w = sum_p c_p u^p`` with ``c_p = (d_p - conj(d_{-p})) / 2i``, ``d_p = gamma_{p+1}``
    (0 outside ``-(K+1) .. K-1``): its real zeros with ``Re w < 0`` are the jumps of ``eps``.
    """
    order = (len(gamma) - 1) // 2
    top = order + 1

    def d(p: int) -> mp.mpc:
        j = p + order + 1
        return gamma[j] if 0 <= j < len(gamma) else mp.mpc(0)

    with mp.workdps(dps):
        return [(d(p) - mp.conj(d(-p))) / mp.mpc(0, 2) for p in range(-top, top + 1)]


def polynomial_roots_mp(
    coeffs_asc: list[mp.mpc],
    *,
    dps: int = DEFAULT_DPS,
    init: list[complex] | None = None,
) -> list[mp.mpc]:
    """All roots of ``sum_j c_j u^j`` (ascending coefficients), at ``dps`` digits.

    Parameters
    ----------
    coeffs_asc : list of mpmath.mpc
        Ascending coefficients; leading zeros (exactly 0) are dropped.
    dps : int
        Decimal digits of the result.
    init : list of complex, optional
        Starting approximations (e.g. the float64 roots), one per root.

    Returns
    -------
    list of mpmath.mpc
        The roots, from ``mpmath.polyroots`` (Durand-Kerner, run until its correction is below
        ``10^-dps``, at ``5 dps`` working digits so that clusters converge too).

    Raises
    ------
    InputError
        For a polynomial of degree below 1, or when the iteration does not converge (the
        message gives the error estimate).
    """
    coeffs = list(coeffs_asc)
    while coeffs and coeffs[-1] == 0:
        coeffs.pop()
    if len(coeffs) < 2:
        raise InputError(f"polynomial_roots_mp needs degree >= 1, got {len(coeffs) - 1}")
    with mp.workdps(dps):
        start = None if init is None else [mp.mpc(complex(r)) for r in init]
        kwargs = {"maxsteps": 400, "extraprec": 4 * dps, "cleanup": False, "roots_init": start}
        try:
            if _POLYROOTS_ASC:  # mpmath >= 1.4 deprecates the descending order
                found = mp.polyroots(coeffs, asc=True, **kwargs)
            else:
                found = mp.polyroots(coeffs[::-1], **kwargs)
        except mp.NoConvergence as exc:
            raise InputError(
                f"polynomial_roots_mp: no convergence at {dps} digits for degree "
                f"{len(coeffs) - 1}: {exc}"
            ) from exc
        return list(found)


# ----------------------------------------------------------------------------- the spectrum
#: Absolute rounding of a Laurent coefficient at ``prec`` bits, in units of ``2^-prec`` times
#: the sum of the magnitudes of its terms (:func:`_term_scales`): ``gamma_+-1`` is a sum of four
#: terms (amplitudes times ``e^{i phi}``: ``expj`` and a complex product, <= 4 ulps of the term;
#: the common signals times ``(1 +- i)/2``, exact), ``gamma_+-k`` of one or two, and each
#: addition rounds by at most an ulp of a partial sum no larger than that sum, so 16 ulps cover
#: every coefficient (``coefficient_errors`` adds an ulp of the value).
COEFF_ULPS = 16
#: Rounding of the Parseval sum ``sum_ab c_a conj(c_b) Li2(x_ab)`` at ``prec`` bits, in ulps of
#: ``(sum |c_a|)^2 pi^2 / 6``: ``polylog`` to a few ulps (mpmath works at extra precision), the
#: product with ``c_a conj(c_b)`` (2 ulps) and one addition each (<= 1 ulp of the partial sum).
PARSEVAL_ULPS = 32


@dataclass(frozen=True)
class ExactSpectrum:
    """DC, harmonics and rms of one distortion from its exact parameters (radians, float64).

    Attributes
    ----------
    dc : float
        ``C0``, rounded to float64 from the extended computation.
    harmonics : complex ndarray, shape ``(n_harmonics,)``
        ``H_n`` (sine convention), rounded to float64.
    rms : float
        ``sqrt(mean eps^2)``.
    bound, rms_bound : float
        Bounds on the error of the extended DC and every ``H_n``, and of the rms, before the
        rounding to float64 (radians).
    undecided : str
        Empty when every root's side of the unit circle, every crossing and its direction were
        decided at ``dps`` digits; else why not (the member is then left to float64).
    distance : float
        ``|w|`` at the argument of the root of ``u^K z`` nearest the unit circle (about how close
        the curve passes to the origin), in units of ``S`` (the parameters' magnitudes).
    """

    dc: float
    harmonics: NDArray[np.complex128]
    rms: float
    bound: float
    rms_bound: float
    undecided: str
    distance: float


def _parameter_scale(d: Distortion) -> mp.mpf:
    """``S``: the magnitudes of the parameters that enter the coefficients (not the phases)."""
    return mp.fsum(_term_scales(d))


def _term_scales(d: Distortion) -> list[mp.mpf]:
    """Per coefficient ``gamma_{j-K}``: the sum of the magnitudes of the terms it is built from.

    Its rounding at ``prec`` bits is at most ``COEFF_ULPS 2^-prec`` times that (the formulas of
    :func:`laurent_coefficients_mp`): ``|A0| + |B0|`` for ``gamma_0``, ``|A1| + |B1| + |dc| +
    |ds|`` for ``gamma_+-1``, ``|a_k| + |b_k|`` for ``gamma_+-k``.
    """
    order = d.max_order
    scales = [mp.mpf(0)] * (2 * order + 1)
    value = {name: abs(float(getattr(d, name))) for name in SCALAR_FIELDS}
    scales[order] = mp.mpf(value["cos_offset"]) + value["sin_offset"]
    first = mp.mpf(value["cos_amplitude"]) + value["sin_amplitude"] + value["common_cos"] + value[
        "common_sin"]
    scales[order + 1] += first
    scales[order - 1] += first
    for harmonics in (d.cos_harmonics, d.sin_harmonics):
        for k, (amplitude, _) in harmonics.items():
            scales[order + k] += abs(float(amplitude))
            scales[order - k] += abs(float(amplitude))
    return scales


def coefficient_errors(d: Distortion, gamma: list[mp.mpc]) -> list[mp.mpf]:
    """Bounds on the absolute rounding of each ``gamma_k`` of :func:`laurent_coefficients_mp`.

    ``COEFF_ULPS 2^-prec`` times the sum of the magnitudes of its terms (:func:`_term_scales`),
    plus an ulp of its value, at the current precision (call inside ``mpmath.workdps``).
    """
    unit = mp.mpf(2) ** (-mp.mp.prec)
    return [COEFF_ULPS * unit * t + unit * abs(g)
            for t, g in zip(_term_scales(d), gamma, strict=True)]


def _horner(coeffs: list[mp.mpc], u: mp.mpc) -> mp.mpc:
    value = mp.mpc(0)
    for c in reversed(coeffs):
        value = value * u + c
    return value


def _roots_and_radii(
    coeffs: list[mp.mpc], errors: list[mp.mpf], dps: int
) -> tuple[list[mp.mpc], list[mp.mpf], list[int]]:
    """Roots of ``sum_j coeffs[j] u^j`` (no zero end coefficients), a radius and partner for each.

    The radius bounds how far the exact polynomial's root is from the computed one when every
    coefficient ``j`` is known to ``errors[j]`` (absolute): with ``s`` the nearest other root,
    ``h = (r - s)/2``, ``eta = (sum_j errors[j] |r|^j + |p(r)|) / |lead prod_{k != r, s}(r - r_k)|``
    (the residual evaluated at ``2 dps`` digits covers the root finder), the roots of
    ``(u - r)(u - s) + e``, ``|e| <= eta``, move by at most ``|h| - sqrt(|h|^2 - eta)`` if
    ``eta <= |h|^2`` and by ``sqrt(eta)`` otherwise (``_clusters.pair_radius``, docs/theory.md
    6.8; to first order in the rest of the polynomial).  A lone root moves by ``eta``.
    """
    init = None
    values = np.array([complex(c) for c in coeffs])
    if np.all(np.isfinite(values)) and values[-1] != 0 and values[0] != 0:
        start = np.roots(values[::-1])
        if start.size == len(coeffs) - 1 and np.all(np.isfinite(start)):
            init = [complex(r) for r in start]
    roots = polynomial_roots_mp(coeffs, dps=dps, init=init)
    n = len(roots)
    radii: list[mp.mpf] = []
    partners: list[int] = []
    with mp.workdps(dps):
        lead = abs(coeffs[-1])
        for j, r in enumerate(roots):
            size = abs(r)
            with mp.workdps(2 * dps):
                residual = abs(_horner(coeffs, r))
            sigma = mp.fsum(e * size**k for k, e in enumerate(errors)) + residual
            if n == 1:
                radii.append(sigma / lead)
                partners.append(j)
                continue
            k = min((i for i in range(n) if i != j), key=lambda i: abs(r - roots[i]))
            rest = lead
            for i in range(n):
                if i not in (j, k):
                    rest *= abs(r - roots[i])
            eta = sigma / rest
            half = abs(r - roots[k]) / 2
            if eta <= half**2:
                radii.append(eta / (half * (1 + mp.sqrt(1 - eta / half**2))))
            else:
                radii.append(mp.sqrt(eta))
            partners.append(k)
    return roots, radii, partners


def _trim(coeffs: list[mp.mpc]) -> tuple[list[mp.mpc], int]:
    """Drop exactly zero end coefficients: the rest and the multiplicity of the root 0."""
    lo = 0
    while lo < len(coeffs) and coeffs[lo] == 0:
        lo += 1
    hi = len(coeffs)
    while hi > lo and coeffs[hi - 1] == 0:
        hi -= 1
    return coeffs[lo:hi], lo


def spectrum_mp(d: Distortion, n_harmonics: int, *, dps: int = DEFAULT_DPS) -> ExactSpectrum:
    """DC, ``H_1 .. H_n`` and rms of one distortion, computed at ``dps`` digits (theory.md 3.4).

    Parameters
    ----------
    d : Distortion
        One distortion (``batch_shape == ()``).
    n_harmonics : int
        Number of harmonics (0: only the DC and the rms).
    dps : int
        Decimal digits.

    Returns
    -------
    ExactSpectrum

    Notes
    -----
    The float64 formulas of :mod:`quaderr.model.theory`, every step at ``dps`` digits from the
    exact parameters:

    * the roots ``r`` of ``Q = u^K z`` (:func:`polynomial_roots_mp`), each with a radius that
      covers the coefficients' rounding (:func:`_roots_and_radii`); a root whose disk meets the
      unit circle leaves the member undecided;
    * the crossings: roots of ``u^{K+1} Im w`` on the circle (a disk that meets the circle and
      holds one root holds a real zero, the polynomial being self-inversive) with ``Re w < 0``,
      jump ``+2 pi`` where ``Im w`` increases; two overlapping disks that meet the circle (an
      undecidable near-tangency) give at most a pair of opposite jumps as far apart as the
      disks reach, which moves ``H_n`` by at most twice that and the DC by once: they are left
      out and that goes into the bound.  A larger group, or a zero with ``|w|`` within its
      rounding, leaves the member undecided;
    * ``H_n = (1/n)[sum_in conj(r)^n - sum_out r^-n + sum_j (J_j/pi) e^{-i n theta_j}]``;
    * ``C0 = K_c - m (theta_ref + pi) - 2 pi k + sum_j J_j (1 - ((theta_j - theta_ref) mod 2 pi)
      / 2 pi)``, ``k = round((L - Arg w(theta_ref)) / 2 pi)`` with the lift
      ``L = K_c - m theta_ref + g(theta_ref)`` (only its multiple of ``2 pi`` is used);
    * ``mean eps^2 = C0^2 + (1/2) sum_ab c_a conj(c_b) Li2(b_a conj b_b)`` over the components
      ``(1, conj r)`` inside, ``(-1, 1/r)`` outside, ``(J/pi, e^{-i theta_j})``.

    Bounds: a root inside moves ``conj(r)^n / n`` by at most its radius ``delta``, one outside
    ``r^-n / n`` and ``arg(-r)`` by at most ``delta / |r|``; a crossing moved by ``dt`` moves
    ``H_n`` by ``2 dt`` and the DC by ``dt``; the sums' own rounding is added.  For the rms the
    norm ``(C0, H_n / sqrt 2)`` moves by the DC's bound plus ``delta / sqrt(2 (1 - rho^2))`` per
    root (``rho`` the largest modulus of its base within the disk), and the mean square by
    ``2 pi`` times the crossings' moves and the left-out pairs' widths (``|eps^2 - eps'^2| <=
    4 pi^2`` on that set) plus the Parseval rounding, i.e. the rms by ``min(sqrt M, M / rms)``.
    """
    gamma = laurent_coefficients_mp(d, dps=dps)
    order = d.max_order
    with mp.workdps(dps):
        unit = mp.mpf(2) ** (-mp.mp.prec)
        scale = _parameter_scale(d)
        errors = coefficient_errors(d, gamma)
        two_pi = 2 * mp.pi
        empty = np.zeros(n_harmonics, dtype=np.complex128)

        def undecided(reason: str, distance: float) -> ExactSpectrum:
            return ExactSpectrum(float("nan"), empty, float("nan"), float("inf"),
                                 float("inf"), reason, distance)

        if scale == 0:
            return undecided("the signal is zero", 0.0)
        # --- roots of Q and their sides of the circle
        poly, zero_roots = _trim(gamma)
        roots: list[mp.mpc] = []
        radii: list[mp.mpf] = []
        if len(poly) >= 2:
            roots, radii, _ = _roots_and_radii(
                poly, errors[zero_roots : zero_roots + len(poly)], dps)
        lead = poly[-1]
        sigma_w = mp.fsum(errors) + 4 * len(gamma) * unit * mp.fsum(abs(g) for g in gamma)
        inside: list[tuple[mp.mpc, mp.mpf]] = []
        outside: list[tuple[mp.mpc, mp.mpf]] = []
        nearest, distance = mp.inf, mp.inf
        for r, delta in zip(roots, radii, strict=True):
            gap = abs(r) - 1
            if abs(gap) - delta < nearest:
                nearest = abs(gap) - delta
                # |w| is known only to about the coefficients' rounding: never state less
                distance = max(abs(w_mp(gamma, mp.arg(r), dps=dps)), sigma_w) / scale
            if abs(gap) <= delta:
                return undecided(
                    f"a root of u^K z is within its {dps}-digit rounding radius "
                    f"({float(delta):.2g}) of the unit circle", float(distance))
            (inside if gap < 0 else outside).append((r, delta))
        winding = order + 1 - zero_roots - len(inside)
        constant = mp.arg(lead) + sum((mp.arg(-r) for r, _ in outside), mp.mpf(0))
        # arg(lead) in K_c: the DC moves by the lead's rounding over its modulus
        bound = errors[zero_roots + len(poly) - 1] / abs(lead)
        bound += sum((delta for _, delta in inside), mp.mpf(0))
        bound += sum((delta / abs(r) for r, delta in outside), mp.mpf(0))
        l2 = mp.mpf(0)
        for r, delta in inside:
            rho = min(abs(r) + delta, mp.mpf(1))
            l2 += delta / mp.sqrt(2 * (1 - rho**2))
        for r, delta in outside:
            rho = min(1 / (abs(r) - delta), mp.mpf(1))
            l2 += delta / abs(r) ** 2 / mp.sqrt(2 * (1 - rho**2))
        # --- crossings of the negative real axis: real zeros of Im w with Re w < 0
        dpow = {p: (gamma[p + 1 + order] if abs(p + 1) <= order else mp.mpc(0))
                for p in range(-order - 1, order + 2)}
        c = [(dpow[p] - mp.conj(dpow[-p])) / mp.mpc(0, 2) for p in range(-order - 1, order + 2)]
        epow = {p: (errors[p + 1 + order] if abs(p + 1) <= order else mp.mpf(0))
                for p in range(-order - 1, order + 2)}
        c_errors = [(epow[p] + epow[-p]) / 2 + unit * abs(cp)
                    for p, cp in zip(range(-order - 1, order + 2), c, strict=True)]
        f_poly, f_low = _trim(c)
        jumps: list[tuple[mp.mpf, mp.mpf]] = []
        moved = mp.mpf(0)  # sum of the crossings' moves and the left-out pairs' widths
        if len(f_poly) >= 2:
            zeros, zradii, _ = _roots_and_radii(
                f_poly, c_errors[f_low : f_low + len(f_poly)], dps)
            near = [j for j, v in enumerate(zeros) if abs(abs(v) - 1) <= zradii[j]]
            # rounding of f' = d Im w / d theta on the circle (coefficients and evaluation)
            sigma_slope = mp.fsum((abs(q + f_low - order - 1) * (e + 4 * len(c) * unit * abs(cq)))
                                  for q, (e, cq) in enumerate(zip(
                                      c_errors[f_low : f_low + len(f_poly)], f_poly, strict=True)))
            for j in near:
                v, rad = zeros[j], zradii[j]
                group = [k for k in range(len(zeros)) if k != j
                         and abs(zeros[k] - v) <= rad + zradii[k]]
                theta = mp.arg(v) % two_pi
                w = w_mp(gamma, theta, dps=dps)
                # Re w over the disks (the zero may sit anywhere in them): it moves by at most
                # |w'(theta)| span + W2 span^2 / 2, W2 = sum k^2 |gamma_k| (second order, so a
                # cusp's tangency, where w' ~ 0, is not lost to the disks' sqrt(eta) width).
                span = rad + sum((zradii[k] + abs(zeros[k] - v) for k in group), mp.mpf(0))
                u = mp.expj(theta)
                slope_w = abs(sum((mp.mpc(0, k - order - 1) * g * u ** (k - order - 1)
                                   for k, g in enumerate(gamma)), mp.mpc(0)))
                curvature = sum(((k - order - 1) ** 2 * abs(g) for k, g in enumerate(gamma)),
                                mp.mpf(0))
                drift = slope_w * span + curvature * span**2 / 2
                if abs(w.real) <= sigma_w + drift:
                    return undecided(
                        f"a zero of Im w lies within {dps}-digit rounding of the origin",
                        float(max(abs(w), sigma_w) / scale))
                if w.real > 0:
                    continue  # on the positive real axis: no jump, however it is decided
                if not group:
                    shift = f_low - order - 1  # f_poly[q] is the coefficient of u^(q + shift)
                    slope = sum((mp.mpc(0, q + shift) * cq * u ** (q + shift)
                                 for q, cq in enumerate(f_poly)), mp.mpc(0)).real
                    if abs(slope) <= sigma_slope:
                        return undecided("a crossing's direction is below rounding",
                                         float(max(abs(w), sigma_w) / scale))
                    jumps.append((theta, two_pi if slope > 0 else -two_pi))
                    moved += rad
                    bound += 2 * rad
                elif len(group) == 1:
                    if group[0] < j and group[0] in near:
                        continue  # counted once, with its partner
                    width = abs(zeros[group[0]] - v) + rad + zradii[group[0]]
                    moved += width
                    bound += 2 * width
                else:
                    return undecided("a group of three or more zeros of Im w is undecidable",
                                     float(max(abs(w), sigma_w) / scale))
        # --- harmonics, DC and rms
        components = [(mp.mpf(1), mp.conj(r)) for r, _ in inside]
        components += [(mp.mpf(-1), 1 / r) for r, _ in outside]
        components += [(size / mp.pi, mp.expj(-theta)) for theta, size in jumps]
        harmonics = np.empty(n_harmonics, dtype=np.complex128)
        powers = [b for _, b in components]
        for n in range(1, n_harmonics + 1):
            total = sum((cw * p for (cw, _), p in zip(components, powers, strict=True)),
                        mp.mpc(0))
            harmonics[n - 1] = complex(total / n)
            powers = [p * b for p, (_, b) in zip(powers, components, strict=True)]
        angles = sorted(theta for theta, _ in jumps)
        if angles:
            gaps = [(b - a, a) for a, b in zip(angles, [*angles[1:], angles[0] + two_pi],
                                               strict=True)]
            width, start = max(gaps)
            theta_ref = (start + width / 2) % two_pi
        else:
            theta_ref = mp.mpf(0)
        u_ref = mp.expj(theta_ref)
        lift = constant - winding * theta_ref
        lift += sum((mp.arg(1 - r / u_ref) for r, _ in inside), mp.mpf(0))
        lift += sum((mp.arg(1 - u_ref / r) for r, _ in outside), mp.mpf(0))
        turns = mp.nint((lift - mp.arg(w_mp(gamma, theta_ref, dps=dps))) / two_pi)
        jump_sum = sum((size * (1 - ((theta - theta_ref) % two_pi) / two_pi)
                        for theta, size in jumps), mp.mpf(0))
        dc = constant - winding * (theta_ref + mp.pi) - two_pi * turns + jump_sum
        power = mp.mpf(0)
        weights = sum((abs(cw) for cw, _ in components), mp.mpf(0))
        for a, (ca, ba) in enumerate(components):
            for b in range(a, len(components)):
                cb, bb = components[b]
                term = (ca * mp.conj(cb) * mp.polylog(2, ba * mp.conj(bb))).real
                power += term if a == b else 2 * term
        mean_square = dc**2 + power / 2
        count = len(components) + n_harmonics + len(jumps) + 4
        bound += 8 * count * unit * (weights + 2 * mp.pi * (1 + winding**2))
        rms = mp.sqrt(max(mean_square, mp.mpf(0)))
        square_error = moved * 2 * mp.pi + (
            PARSEVAL_ULPS * unit * (weights**2 * mp.pi**2 / 6 + 2 * dc**2))
        norm_move = bound + l2
        low = max(rms - norm_move, mp.mpf(0))
        by_rms = square_error / low if low > 0 else mp.inf
        rms_bound = norm_move + min(mp.sqrt(square_error), by_rms)
        return ExactSpectrum(float(dc), harmonics, float(rms), float(bound), float(rms_bound),
                             "", float(distance))
