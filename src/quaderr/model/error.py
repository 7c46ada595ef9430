"""The angle error: by definition (brute force) and in closed form from the roots.

Both functions return ``eps(theta) = wrap(atan2(Sin, Cos) - theta)`` in ``(-pi, pi]`` radians,
with the shape rule of :meth:`quaderr.Distortion.signals`: samples on the last axis of
``theta``, the batch broadcast against its leading axes.

Both work in chunks of ``CHUNK`` samples with preallocated buffers, so memory stays bounded by
the output plus a few chunk-sized temporaries, whatever the number of samples.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from quaderr.model._direct import (
    EPS,
    ROOT_FLOOR,
    Guard,
    direct_error,
    guard,
    long_expand,
    maybe_guarded,
)
from quaderr.model._kernels import compiled
from quaderr.model.distortion import Distortion, _check_theta
from quaderr.model.theory import factorize

__all__ = ["CHUNK", "angle_error", "exact_error", "sincos", "wrap"]

FloatArray = NDArray[np.float64]
IntArray = NDArray[np.int64]

#: Samples per chunk: 2^14 float64 = 128 KiB per buffer, which keeps the working set in L2.
CHUNK = 1 << 14
TWO_PI = 2.0 * np.pi


def wrap(angle: ArrayLike) -> FloatArray:
    """Wrap angles to ``(-pi, pi]`` (radians).

    Notes
    -----
    ``wrap(x) = x - 2 pi round(x / 2 pi)``, then ``-pi`` is mapped to ``+pi``.
    """
    x = np.asarray(angle, dtype=np.float64)
    out = x - TWO_PI * np.round(x / TWO_PI)
    return np.where(out <= -np.pi, out + TWO_PI, out)


def _rows(
    d: Distortion, theta: ArrayLike
) -> tuple[FloatArray, tuple[int, ...], Callable[[ArrayLike], FloatArray]]:
    """Flatten the broadcast of batch and theta to ``(rows, n)``; give a per-row expander.

    The expander maps a value of the batch shape to ``(rows, 1)``, aligned with the rows.
    """
    angles = _check_theta(theta)
    shape = d.output_shape(angles.shape)
    if angles.ndim == 0:
        full = np.broadcast_to(angles, shape)[..., None]
        lead = shape
    else:
        full = np.broadcast_to(angles, shape)
        lead = shape[:-1]
    flat = full.reshape(-1, full.shape[-1])

    def expand(value: ArrayLike) -> FloatArray:
        array = np.asarray(value, dtype=np.float64)
        if not lead and array.ndim == 0:  # one distortion: skip the broadcast (per-call cost)
            return array.reshape(1, 1)
        aligned = np.broadcast_to(array, lead)
        return np.ascontiguousarray(aligned).reshape(-1, 1)

    return flat, shape, expand


def _blocks(rows: int, n: int) -> list[tuple[int, int, int, int]]:
    """Row/column blocks of at most ``CHUNK`` elements covering an ``(rows, n)`` array."""
    if n >= CHUNK:
        return [(r, r + 1, c, min(c + CHUNK, n)) for r in range(rows) for c in range(0, n, CHUNK)]
    step = max(1, CHUNK // n)
    return [(r, min(r + step, rows), 0, n) for r in range(0, rows, step)]


def sincos(theta: FloatArray) -> tuple[FloatArray, FloatArray]:
    """``(cos theta, sin theta)`` from one half-angle tangent.

    Notes
    -----
    With ``t = tan(theta/2)``: ``cos theta = (1 - t^2)/(1 + t^2)``,
    ``sin theta = 2t/(1 + t^2)``.  numpy's float64 ``tan`` is vectorised (SIMD) while ``sin``
    and ``cos`` are not, so this is about 4x faster than ``np.cos`` plus ``np.sin``; the
    results agree with them to 2.2e-16 (one rounding, tested for ``|theta|`` up to 1e6).
    At ``theta = pi`` the tangent is large but finite (``pi`` is not exact) and both
    formulas stay exact to rounding.
    """
    t = np.tan(0.5 * theta)
    t2 = t * t
    inv = 1.0 / (1.0 + t2)
    cos = (1.0 - t2) * inv
    t *= inv
    t *= 2.0
    return cos, t


def _finish_wrap(out: FloatArray) -> None:
    """Map ``-pi`` (from atan2 of ``-0``) to ``+pi`` in place."""
    out[out <= -np.pi] += TWO_PI


#: Highest degree in ``u = tan(theta/2)`` evaluated by :func:`_arg_of_polynomial`.  The
#: polynomials of the fundamental model have degree <= 6; their Horner sums have condition
#: numbers near 1 for small distortions.
_MAX_DEGREE = 6


def _poly_mul(a: NDArray[np.complex128], b: NDArray[np.complex128]) -> NDArray[np.complex128]:
    """Row-wise product of polynomials (coefficients, lowest degree first, on the last axis)."""
    out = np.zeros((a.shape[0], a.shape[1] + b.shape[1] - 1), dtype=np.complex128)
    for k in range(b.shape[1]):
        out[:, k:k + a.shape[1]] += a * b[:, k:k + 1]
    return out


def _horner(u: FloatArray, coef: list[Any], out: FloatArray) -> None:
    """``out = sum_k coef[k] u^k`` in place (Horner); coefficients are floats or columns."""
    degree = len(coef) - 1
    if degree == 0:
        out[...] = coef[0]
        return
    np.multiply(u, coef[degree], out=out)
    for k in range(degree - 1, 0, -1):
        out += coef[k]
        out *= u
    out += coef[0]


def _arg_of_polynomial(
    flat: FloatArray, coef: NDArray[np.complex128], out: FloatArray
) -> None:
    """``out = arg G(tan(theta/2))`` in ``(-pi, pi]`` for a complex polynomial ``G`` per row.

    ``coef`` has shape ``(rows, degree + 1)``, lowest degree first.  One ``tan``, two real
    Horner sums (the real and the imaginary part, ``u`` being real) and one ``arctan2`` per
    sample; a single row uses Python-float coefficients (numpy's fast scalar loops).  ``+0.0``
    turns a ``-0`` imaginary part into ``+0``, so ``arctan2`` never returns ``-pi``.
    """
    rows, n = flat.shape
    needs_zero_fix = bool(np.any(coef[:, 0].imag == 0))
    single = rows == 1
    width = min(n, CHUNK) if n >= CHUNK else n * max(1, min(rows, CHUNK // n))
    u_buf, p_buf, q_buf = np.empty(width), np.empty(width), np.empty(width)
    for r0, r1, c0, c1 in _blocks(rows, n):
        t = flat[r0:r1, c0:c1]
        size = t.size
        u = u_buf[:size].reshape(t.shape)
        p = p_buf[:size].reshape(t.shape)
        q = q_buf[:size].reshape(t.shape)
        np.multiply(t, 0.5, out=u)
        np.tan(u, out=u)
        if single:
            im_k: list[Any] = [float(v) for v in coef[0].imag]
            re_k: list[Any] = [float(v) for v in coef[0].real]
        else:
            im_k = list(np.ascontiguousarray(coef[r0:r1].imag.T)[:, :, None])
            re_k = list(np.ascontiguousarray(coef[r0:r1].real.T)[:, :, None])
        _horner(u, im_k, p)
        _horner(u, re_k, q)
        if needs_zero_fix:
            p += 0.0
        np.arctan2(p, q, out=out[r0:r1, c0:c1])


#: The compiled kernels of this module (numba, optional; see :mod:`quaderr.model._kernels`).
_COMPILED = "quaderr.model._numba_kernels"


def _harmonic_slots(count: int) -> int:
    """Harmonic slots of the compiled angle_error kernel: 0, 2, 6 (zero-padded) or ``count``."""
    return next((slots for slots in (0, 2, 6) if count <= slots), count)


def _harmonic_terms(
    d: Distortion, k: int, expand: Callable[[ArrayLike], FloatArray]
) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray]:
    """Per-row ``(h_ss, h_sc, h_cc, h_cs)`` of input harmonic ``k`` (see :func:`angle_error`)."""
    zero = np.zeros(d.batch_shape)
    bk, betak = d.sin_harmonics.get(k, (zero, zero))
    ak, alphak = d.cos_harmonics.get(k, (zero, zero))
    bk, betak, ak, alphak = map(np.asarray, (bk, betak, ak, alphak))
    return (
        expand(bk * np.cos(betak)),  # times sin kt, into Sin
        expand(bk * np.sin(betak)),  # times cos kt, into Sin
        expand(ak * np.cos(alphak)),  # times cos kt, into Cos
        expand(-ak * np.sin(alphak)),  # times sin kt, into Cos
    )


def angle_error(theta: ArrayLike, d: Distortion) -> FloatArray:
    """The angle error by definition: ``wrap(atan2(Sin, Cos) - theta)`` in ``(-pi, pi]``.

    Parameters
    ----------
    theta : array_like
        True angles (radians); samples on the last axis.
    d : Distortion
        The distortion (or a batch of them, broadcast against the leading axes of theta).

    Returns
    -------
    ndarray
        ``eps`` in radians, shape ``broadcast(batch_shape + (1,), theta.shape)``.

    Notes
    -----
    Evaluated as ``eps = atan2(Sin cos t - Cos sin t, Cos cos t + Sin sin t) = Arg(z e^{-i t})``
    (theory.md section 0), which equals the wrapped difference exactly and needs no wrap step.
    ``sin(t + phi)`` is expanded by the addition theorem and the input harmonics by the
    recurrence ``e^{ikt} = e^{i(k-1)t} e^{it}``, so each chunk needs one ``tan`` (see
    :func:`sincos`) and one ``arctan2``.  With the optional compiled kernels
    (:mod:`quaderr.model._kernels`) the same expression runs in one pass per sample, with
    ``cos t``, ``sin t`` and ``atan2`` of :mod:`quaderr.model._numba_kernels`; the two paths
    agree to a few ulps.
    """
    if not isinstance(d, Distortion):
        raise TypeError(f"d must be a Distortion, got {type(d).__name__}")
    flat, shape, expand = _rows(d, theta)
    rows, n = flat.shape
    # Per-row coefficients: Sin = B0 + p_ss s + p_sc c, Cos = A0 + p_cc c + p_cs s.
    b1, a1 = np.asarray(d.sin_amplitude), np.asarray(d.cos_amplitude)
    ps, pc = np.asarray(d.sin_phase), np.asarray(d.cos_phase)
    dc, ds = np.asarray(d.common_cos), np.asarray(d.common_sin)
    p_ss = expand(b1 * np.cos(ps) + ds)
    p_sc = expand(b1 * np.sin(ps) + dc)
    p_cc = expand(a1 * np.cos(pc) + dc)
    p_cs = expand(ds - a1 * np.sin(pc))
    b0 = expand(np.asarray(d.sin_offset))
    a0 = expand(np.asarray(d.cos_offset))
    order = d.max_order
    fast = compiled(_COMPILED, flat.size)
    if fast is not None:
        fund = np.concatenate([p_ss, p_sc, p_cc, p_cs, b0, a0], axis=1)
        harm_coef = np.zeros((rows, _harmonic_slots(order - 1), 4))
        for k in range(2, order + 1):
            harm_coef[:, k - 2] = np.concatenate(_harmonic_terms(d, k, expand), axis=1)
        out = np.empty((rows, n), dtype=np.float64)
        if fast.angle_error_rows(flat, fund, harm_coef, out) == 0:
            return out.reshape(shape)
    if order <= 1:
        # W = 1 + u^2, u = tan(t/2): W (Cos + i Sin) = g0 + g1 u + g2 u^2 and
        # W e^{-it} = (1 - iu)^2, so W^2 (re + i im) = W (Cos + i Sin) (1 - iu)^2.
        quad = np.concatenate(
            [a0 + p_cc + 1j * (b0 + p_sc), 2.0 * (p_cs + 1j * p_ss),
             a0 - p_cc + 1j * (b0 - p_sc)], axis=1,
        )
        rotation = np.broadcast_to(np.array([[1.0, -2.0j, -1.0]]), (rows, 3))
        out = np.empty((rows, n), dtype=np.float64)
        _arg_of_polynomial(flat, _poly_mul(quad, rotation), out)
        return out.reshape(shape)
    # Harmonic k contributes to Sin: b_k (sin kt cos beta + cos kt sin beta), to Cos:
    # a_k (cos kt cos alpha - sin kt sin alpha).
    harm = {k: _harmonic_terms(d, k, expand) for k in range(2, order + 1)}
    out = np.empty((rows, n), dtype=np.float64)
    for r0, r1, c0, c1 in _blocks(rows, n):
        t = flat[r0:r1, c0:c1]
        c, s = sincos(t)
        sig_s = p_ss[r0:r1] * s
        sig_s += p_sc[r0:r1] * c
        sig_s += b0[r0:r1]
        sig_c = p_cc[r0:r1] * c
        sig_c += p_cs[r0:r1] * s
        sig_c += a0[r0:r1]
        if harm:
            ck, sk = c.copy(), s.copy()
            for k in range(2, order + 1):
                ck, sk = ck * c - sk * s, sk * c + ck * s
                h_ss, h_sc, h_cc, h_cs = harm[k]
                sig_s += h_ss[r0:r1] * sk + h_sc[r0:r1] * ck
                sig_c += h_cc[r0:r1] * ck + h_cs[r0:r1] * sk
        im = sig_s * c
        im -= sig_c * s
        im += 0.0  # -0 -> +0: arctan2 then never returns -pi
        re = sig_c * c
        re += sig_s * s
        np.arctan2(im, re, out=out[r0:r1, c0:c1])
    return out.reshape(shape)


def exact_error(theta: ArrayLike, d: Distortion) -> FloatArray:
    """The angle error from the roots of the signal polynomial (theory.md 3.3), no atan2 of signals.

    Parameters
    ----------
    theta : array_like
        True angles (radians); samples on the last axis.
    d : Distortion
        The distortion or batch.

    Returns
    -------
    ndarray
        ``eps`` in ``(-pi, pi]``, same shape as :func:`angle_error`.

    Notes
    -----
    ``eps = wrap(K_c - m theta + sum_j s_j arg(1 - rho_j e^{-i theta}))`` where
    ``rho_j = r_j, s_j = +1`` for roots inside (or on) the unit circle and
    ``rho_j = conj(1/r_j), s_j = -1`` for roots outside (``arg(1 - e^{i theta}/r)`` is the
    conjugate).  Each term is ``atan2(rho_i c - rho_r s, 1 - rho_r c - rho_i s)`` with a minus sign
    on the imaginary part, ``c, s = cos theta, sin theta``.  It is the paper's series summed in
    closed form: ``sum_n r^n sin(n x)/n = atan2(r sin x, 1 - r cos x)``.  The compiled kernels
    (optional, :mod:`quaderr.model._kernels`) take one ``atan2`` of the product of the factors
    ``1 - rho_j e^{-i theta}`` (conjugated for ``s_j = -1``), ``e^{-i m theta}`` and
    ``e^{i K_c}``: the argument of a product is the sum of the arguments mod ``2 pi``.  The
    factors are multiplied out once per distortion into a polynomial in ``e^{-i theta}`` (the
    roots inside) and one in ``e^{i theta}`` (those outside), evaluated by Horner's rule
    (:func:`_two_sided`).

    Next to the origin the root form rounds relative to its smallest factor, which for large
    high-order coefficients is far below ``|z| / sum|gamma_k|``; in the rows where its rounding
    bound can exceed 0.5e-9 deg, the samples where it does are evaluated by the direct Laurent
    form ``Arg(sum_k gamma_k e^{i (k - 1) theta})`` instead (:mod:`quaderr.model._direct`,
    docs/theory.md 6.10), so the result is within ``max(1e-9 deg, 1e-13 deg sum|gamma| / |z|)``
    and as accurate as atan2 of the float64 signals.
    """
    if not isinstance(d, Distortion):
        raise TypeError(f"d must be a Distortion, got {type(d).__name__}")
    flat, shape, expand = _rows(d, theta)
    rows, n = flat.shape
    fac = factorize(d)
    r = np.asarray(fac.roots)
    inside, outside = fac.inside, fac.outside
    rho = np.where(inside, r, np.where(outside, np.conj(1.0 / np.where(outside, r, 1.0)), 0))
    sign = np.where(inside, 1.0, np.where(outside, -1.0, 0.0))
    n_slots = rho.shape[-1]
    used_slots = [j for j in range(n_slots) if np.any(sign[..., j] != 0)]
    rho_re = {j: expand(rho[..., j].real) for j in used_slots}
    rho_im = {j: expand(rho[..., j].imag) for j in used_slots}
    sgn = {j: expand(sign[..., j]) for j in used_slots}
    const = expand(fac.constant)
    wind = expand(fac.winding.astype(np.float64))
    out = np.empty((rows, n), dtype=np.float64)
    fast = compiled(_COMPILED, flat.size)
    if fast is not None:
        a, b, err_a, err_b = _two_sided(used_slots, rho_re, rho_im, sgn, const, wind,
                                        fast.exact_degrees)
        guarded = _near_origin_guard(fac, expand, (rho, sign), used_slots,
                                     (rho_re, rho_im, sgn), wind, rows, (a, b, err_a, err_b))
        if not guarded.rows.size:
            if fast.exact_error_rows(flat, a, b, out) == 0:
                return out.reshape(shape)
        elif _guard_compiled(fast, flat, a, b, guarded, out) == 0:
            return out.reshape(shape)
    else:
        guarded = _near_origin_guard(fac, expand, (rho, sign), used_slots,
                                     (rho_re, rho_im, sgn), wind, rows)
    max_wind = int(np.max(np.abs(wind))) if wind.size else 0
    if 2 * len(used_slots) + 2 * max_wind <= _MAX_DEGREE and not guarded.rows.size:
        _exact_kernel(flat, used_slots, rho_re, rho_im, sgn, const, wind, max_wind, out)
        return out.reshape(shape)
    watch = np.zeros(rows, dtype=bool)
    watch[guarded.rows] = True
    for r0, r1, c0, c1 in _blocks(rows, n):
        t = flat[r0:r1, c0:c1]
        c, s = sincos(t)
        acc = const[r0:r1] - wind[r0:r1] * t
        re = np.empty_like(c)
        im = np.empty_like(c)
        term = np.empty_like(c)
        check = bool(np.any(watch[r0:r1]))
        # rounding bound: sum_j 1 / |f_j| <= n_c / min |f_j| over the n_c candidate roots, the
        # rest by 1 / (1 - |rho_j|) (guarded.far)
        least = np.full_like(c, np.inf) if check else None  # min |f_j|^2 over the candidates
        square = np.empty_like(c) if check else c
        for slot, j in enumerate(used_slots):
            a, b = rho_re[j][r0:r1], rho_im[j][r0:r1]
            # 1 - rho e^{-it} = (1 - a c - b s) + i (a s - b c)
            np.multiply(a, c, out=re)
            re += b * s
            np.subtract(1.0, re, out=re)
            np.multiply(a, s, out=im)
            im -= b * c
            np.arctan2(im, re, out=term)
            term *= sgn[j][r0:r1]
            acc += term
            if least is not None and np.any(cand := guarded.candidate[r0:r1, slot]):
                np.multiply(re, re, out=square)
                square += im * im
                np.minimum(least, square, out=least, where=cand[:, None])
        # wrap to (-pi, pi]
        block = out[r0:r1, c0:c1]
        np.subtract(acc, TWO_PI * np.round(acc / TWO_PI), out=block)
        _finish_wrap(block)
        if least is not None:
            count = np.sum(guarded.candidate[r0:r1], axis=-1, keepdims=True)
            with np.errstate(divide="ignore"):
                bound = 4.0 * EPS * (guarded.far[r0:r1, None] + count / np.sqrt(least))
            _guard_numpy(t, block, bound, guarded, np.arange(r0, r1), watch[r0:r1])
    return out.reshape(shape)


_NO_GUARD = Guard(rows=np.zeros(0, np.int64), threshold=np.zeros(0),
                  gamma=np.zeros((0, 1), np.complex128), candidate=np.zeros((0, 0), bool),
                  far=np.zeros(0))


def _near_origin_guard(
    fac: Any,
    expand: Callable[[ArrayLike], FloatArray],
    batch_roots: tuple[NDArray[np.complex128], FloatArray],
    used_slots: list[int],
    parts: tuple[dict[int, FloatArray], dict[int, FloatArray], dict[int, FloatArray]],
    wind: FloatArray,
    rows: int,
    expanded: tuple[FloatArray, FloatArray, FloatArray, FloatArray] | None = None,
) -> Guard:
    """The rows of exact_error whose root form may lose digits next to the origin (_direct).

    ``batch_roots`` is ``(rho, sign)`` of the batch (the prefilter runs on the batch, before
    any per-row expansion), ``parts`` the per-row ``(rho_re, rho_im, sgn)``, ``expanded`` the
    compiled path's ``(a, b, E_a, E_b)`` of :func:`_two_sided` (zero padding changes no
    sum), if any.
    """
    none = _NO_GUARD
    rho, _ = batch_roots  # rho is 0 in unused slots
    if not used_slots:
        return none
    size = np.abs(rho).reshape(-1, rho.shape[-1])
    turns = np.abs(np.asarray(fac.winding)).reshape(-1)
    if not maybe_guarded(size, (size > 0).sum(axis=-1) + turns).any():
        return none
    rho_re, rho_im, sgn = parts
    rho_abs = np.concatenate([np.hypot(rho_re[j], rho_im[j]) * (sgn[j] != 0)
                              for j in used_slots], axis=1)
    degree = np.sum(rho_abs > 0, axis=1) + np.abs(wind[:, 0])
    a, b, err_a, err_b = expanded or _two_sided(
        used_slots, rho_re, rho_im, sgn, expand(fac.constant), wind,
        lambda deg_a, deg_b: (deg_a, deg_b))
    size_a, size_b = np.hypot(a[..., 0], a[..., 1]), np.hypot(b[..., 0], b[..., 1])
    sum_a, sum_b = np.sum(size_a, axis=-1), np.sum(size_b, axis=-1)
    dominant = (np.maximum(0.0, 2 * np.max(size_a, axis=-1) - sum_a)
                * np.maximum(0.0, 2 * np.max(size_b, axis=-1) - sum_b))
    gamma = np.asarray(fac.gamma)
    gamma_rows = np.concatenate([expand(gamma[..., k].real) + 1j * expand(gamma[..., k].imag)
                                 for k in range(gamma.shape[-1])], axis=1)
    return guard(gamma_rows, rho_abs, sum_a, sum_b, degree.astype(np.float64), dominant,
                 err_a * sum_b + err_b * sum_a)


def _guard_compiled(fast: Any, flat: FloatArray, a: FloatArray, b: FloatArray, g: Guard,
                    out: FloatArray) -> int:
    """The compiled path with guarded rows: the direct form where ``|AB| < threshold``.

    One pass over every row (``threshold`` is 0 in the unguarded ones, which run the plain
    loop); returns the kernel's count of ``|theta|`` beyond its range (the caller then takes
    numpy).
    """
    bad, index = fast.exact_guarded_rows(flat, a, b, np.square(g.threshold), out)
    if bad:
        return int(bad)
    if index.size:
        row, col = np.divmod(index, flat.shape[1])
        out[row, col] = direct_error(g.gamma[row], flat[row, col])[0]
    return 0


def _guard_numpy(t: FloatArray, block: FloatArray, bound: FloatArray, g: Guard,
                 rows: IntArray, watch: NDArray[np.bool_]) -> None:
    """Guarded rows of the numpy path: the direct form where the root form's bound is large."""
    flagged = watch[:, None] & (bound > ROOT_FLOOR)
    if np.any(flagged):
        row, col = np.nonzero(flagged)
        block[row, col] = direct_error(g.gamma[rows[row]], t[row, col])[0]


def _two_sided(
    used_slots: list[int],
    rho_re: dict[int, FloatArray],
    rho_im: dict[int, FloatArray],
    sgn: dict[int, FloatArray],
    const: FloatArray,
    wind: FloatArray,
    degrees: Callable[[int, int], tuple[int, int]],
) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray]:
    """Coefficients of the compiled exact_error kernel (``_numba_kernels.exact_error_rows``).

    Notes
    -----
    With ``w = e^{-i theta}`` and ``v = e^{i theta} = conj(w)``, the product of the closed
    form is ``A(w) B(v)``:
    ``A(w) = e^{i K_c} w^{max(m, 0)} prod_{s_j = +1} (1 - rho_j w)`` (the roots inside) and
    ``B(v) = v^{max(-m, 0)} prod_{s_j = -1} (1 - conj(rho_j) v)`` (the conjugated factors of
    the roots outside; ``e^{-i m theta}`` goes to ``A`` for ``m > 0``, to ``B`` for ``m < 0``).
    Both are expanded here, once per distortion, and returned as ``(rows, degree + 1, 2)``
    arrays of real and imaginary parts, highest degree first, zero-padded at the top to the
    degrees that ``degrees(deg A, deg B)`` chooses (the compiled kernels' pairs); the kernel
    evaluates them by Horner's rule and takes one ``atan2`` of the product.  Also returned:
    the bounds ``E_A``, ``E_B`` of the expansions' rounding beyond an ulp (:func:`long_expand`).
    """
    rows = const.shape[0]
    inside = [sgn[j][:, 0] > 0 for j in used_slots]
    outside = [sgn[j][:, 0] < 0 for j in used_slots]
    m = wind[:, 0].astype(np.int64)
    deg_a_rows = sum((use.astype(np.int64) for use in inside), np.zeros(rows, np.int64))
    deg_b_rows = sum((use.astype(np.int64) for use in outside), np.zeros(rows, np.int64))
    deg_a_rows += np.maximum(m, 0)
    deg_b_rows += np.maximum(-m, 0)
    deg_a, deg_b = degrees(int(np.max(deg_a_rows, initial=0)), int(np.max(deg_b_rows, initial=0)))

    def expand(first: NDArray[np.complex128], degree: int, roots: list[NDArray[np.complex128]],
               shift: NDArray[np.int64]) -> tuple[FloatArray, FloatArray]:
        # lowest degree first: multiply by (1 - x_j w) per root (x_j = 0: the identity)
        low, error = long_expand(first, roots, degree)
        for k in np.unique(shift[shift > 0]):  # times w^shift
            sel = shift == k
            low[sel] = np.concatenate([np.zeros((int(sel.sum()), int(k))), low[sel, :-k]], 1)
        high = low[:, ::-1]
        return np.ascontiguousarray(np.stack([high.real, high.imag], axis=-1)), error

    rho = [rho_re[j][:, 0] + 1j * rho_im[j][:, 0] for j in used_slots]
    roots_a = [np.where(use, x, 0) for use, x in zip(inside, rho, strict=True)]
    roots_b = [np.where(use, np.conj(x), 0) for use, x in zip(outside, rho, strict=True)]
    a, err_a = expand(np.exp(1j * const[:, 0]), deg_a, roots_a, np.maximum(m, 0))
    b, err_b = expand(np.ones(rows, dtype=np.complex128), deg_b, roots_b, np.maximum(-m, 0))
    return a, b, err_a, err_b


def _exact_kernel(
    flat: FloatArray,
    used_slots: list[int],
    rho_re: dict[int, FloatArray],
    rho_im: dict[int, FloatArray],
    sgn: dict[int, FloatArray],
    const: FloatArray,
    wind: FloatArray,
    max_wind: int,
    out: FloatArray,
) -> None:
    """:func:`exact_error` as the argument of one polynomial in ``u = tan(theta/2)``.

    Notes
    -----
    With ``W = 1 + u^2``, ``W (1 - rho e^{-i theta}) = (1 - rho) + 2 i rho u + (1 + rho) u^2``
    and ``W e^{-i theta} = (1 - iu)^2``.  The sum of arguments is the argument of the product
    (mod 2 pi, which the wrap discards anyway), the factor ``s_j = -1`` enters conjugated,
    ``K_c`` as the rotation ``e^{i K_c}`` and ``-m theta`` as ``(1 -+ iu)^{2|m|}``; the
    positive powers of ``W`` do not change the argument.  So
    ``eps = arg(e^{i K_c} (1 - iu)^{2m} prod_j f_j(u)^{(s_j)})``, wrapped to ``(-pi, pi]`` by
    ``arctan2`` itself.
    """
    rows = flat.shape[0]
    poly = np.ones((rows, 1), dtype=np.complex128) * np.exp(1j * const)
    one = np.zeros((rows, 3), dtype=np.complex128)
    one[:, 0] = 1.0
    for j in used_slots:
        rho = (rho_re[j] + 1j * rho_im[j])[:, 0]
        sign = sgn[j][:, 0]
        factor = np.stack([1.0 - rho, 2j * rho, 1.0 + rho], axis=1)
        factor = np.where((sign < 0)[:, None], np.conj(factor), factor)
        poly = _poly_mul(poly, np.where((sign == 0)[:, None], one, factor))
    if max_wind:
        m = wind[:, 0].astype(np.int64)
        turn = np.zeros((rows, 2 * max_wind + 1), dtype=np.complex128)
        for index in range(rows):
            base = np.array([1.0, -1j if m[index] > 0 else 1j])
            term = np.ones(1, dtype=np.complex128)
            for _ in range(2 * abs(int(m[index]))):
                term = np.convolve(term, base)
            turn[index, :term.size] = term
        poly = _poly_mul(poly, turn)
    _arg_of_polynomial(flat, poly, out)
