"""Extended precision for the few distortions that float64 cannot decide (docs/theory.md 6.9).

A distortion's float64 parameters are exact binary numbers, so its error ``eps(theta)``, its
spectrum and its extremes are defined exactly by them.  Float64 evaluation rounds the Laurent
coefficients ``gamma_k`` (phases through ``e^{i phi}``, sums of terms) by about
``sigma = EPS sum |gamma_k|``; where the curve passes within a few ``sigma`` of the origin (a
cusp) that rounding alone moves ``Arg w`` by ``O(sigma / |w|)``, beyond any tolerance.  This
module rebuilds the coefficients from the parameters in mpmath at ``dps`` decimal digits
(default 40, i.e. a rounding of ``1e-40 sum |gamma_k|``), so that the members the float64 code
flags can be recomputed exactly enough: ``Arg w`` at a point to ``1e-40 sum|gamma| / |w|``.

The spectrum of such a member at these digits is :mod:`quaderr.model._extended_spectrum`.  Only
these two modules import mpmath (pyproject's ``mpmath-contained`` contract).  Callers import it
lazily, on the escalation path, and work inside ``mpmath.workdps(dps)``: every function here
sets its own precision and returns mpmath numbers that carry it, but arithmetic done by the
caller rounds to the caller's context.
"""

from __future__ import annotations

import inspect
import threading
from contextlib import AbstractContextManager
from typing import Any

import mpmath as mp

from quaderr._errors import InputError
from quaderr.model.distortion import SCALAR_FIELDS, Distortion

__all__ = [
    "DEFAULT_DPS",
    "LOCK",
    "argument_mp",
    "error_mp",
    "imaginary_part_coefficients_mp",
    "laurent_coefficients_mp",
    "pi_mp",
    "polynomial_roots_mp",
    "precision",
    "resolution_mp",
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
#: Callers hold this lock for a whole escalation (``_escalate_peaks``;
#: ``_extended_spectrum.spectrum_mp`` takes it itself).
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
