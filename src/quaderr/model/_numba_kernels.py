"""Compiled (numba) kernels of the angle error: one fused, vectorised pass per sample block.

Loaded only through :mod:`quaderr.model._kernels` (the switch and the numpy fallback); this
module imports numba at the top and is never imported when numba is missing or the numpy path
is chosen.  numpy's float64 ``arctan2`` is SIMD here but ``sin``/``cos`` are scalar libm, and a
numba loop that calls ``math.atan2`` or ``math.sin`` is scalar too (the PyPI llvmlite has no
SVML).  So the elementary functions are written out below as branch-free arithmetic (selects,
one division, polynomials) that LLVM vectorises:

* :func:`atan2_kernel`: reduction to ``|t| <= tan(pi/8)`` (one division), ``atan t = t + t^3
  g(t^2)`` with ``g`` a degree-10 Chebyshev fit (its own error 3.2e-17 relative, computed with
  mpmath), then the octant through a double-double multiple of ``pi/4``.  Measured against a
  long-double atan2: within 2.4 ulp (numpy's own: 0.8 ulp).
* :func:`sincos_kernel`: Cody-Waite reduction by ``pi/2`` with a 33-bit head (exact products for
  ``|theta| <= 1e6``), the FreeBSD/fdlibm ``__kernel_sin`` / ``__kernel_cos`` polynomials on
  ``[-pi/4, pi/4]`` and the quadrant by selects.  Absolute error within 2.3e-16 (tested).
  Larger ``|theta|`` (and non-finite ones) are counted and the caller takes the numpy path.

The vector width: on AVX-512 CPUs numba is asked for 512-bit vectors before its first
compilation (:func:`_prefer_512_bit_vectors`, :data:`WIDE_VECTORS`).

:func:`wrapped_spread` (the one-pass statistics of :mod:`quaderr.sensor.assessment`) inlines
both; :func:`exact_guarded_rows` is the blocked exact_error kernel that flags (``nan``) the
samples next to the origin that :mod:`quaderr.model._direct` evaluates by the direct form.

Every kernel is compiled with ``cache=True`` (the first call of a fresh install compiles it,
later processes load it from ``__pycache__``), ``nogil=True`` (threads calling it run in
parallel, as with numpy's ufuncs), ``error_model="numpy"`` (no zero-division checks that would
stop vectorisation) and ``fastmath={"contract"}`` (fused multiply-adds only: no reassociation,
no finite-math assumptions).  numba's cache is keyed on this file alone, which is why every
kernel that inlines ``atan2_kernel`` or ``sincos_kernel`` lives here too.
"""

from __future__ import annotations

import math
from typing import Any

import numba
import numpy as np
from numpy.typing import NDArray

__all__ = [
    "EXACT_DEGREES",
    "SINCOS_LIMIT",
    "WIDE_VECTORS",
    "angle_error_rows",
    "atan2_array",
    "correct_ellipse",
    "correct_table",
    "exact_degrees",
    "exact_error_rows",
    "exact_guarded_rows",
    "sincos_array",
    "wrapped_spread",
]

FloatArray = NDArray[np.float64]


def _prefer_512_bit_vectors() -> bool:
    """Let LLVM vectorise with 512-bit registers on AVX-512 CPUs; whether it was done.

    LLVM's tuning for the AVX-512 Intel cores (``prefer-256-bit``) keeps loops at 256 bits,
    which halves the throughput of these compute-bound kernels (measured on this machine:
    ``exact_error`` with input harmonics 0.50x -> 0.68x bare arctan2, plain 0.59x -> 0.83x).
    numba has one code generator per process, configured from ``numba.config.CPU_FEATURES``
    when it is created (on the first ``@njit``), so this has to run before then.  It leaves
    everything alone if the user chose the features (``NUMBA_CPU_FEATURES`` or
    ``NUMBA_CPU_NAME``), if the CPU has no AVX-512, or if numba's code generator exists
    already (numba code compiled earlier in the process: the kernels then run at 256 bits,
    same results).  Otherwise the host features are used, less ``prefer-256-bit``; the
    features are part of numba's cache key, so the cached kernels match.  The results do not
    depend on the vector width: no reassociation is allowed (``fastmath={"contract"}``).
    """
    from numba.core.registry import cpu_target

    config: Any = numba.config  # its attributes are set at run time (mypy cannot see them)
    if config.CPU_FEATURES is not None or config.CPU_NAME is not None:
        return False
    if "_toplevel_target_context" in vars(cpu_target):
        return False
    try:
        from llvmlite import binding

        features = binding.get_host_cpu_features()
    except (ImportError, RuntimeError):  # pragma: no cover - not on this CPU
        return False
    if not features.get("avx512f"):
        return False  # pragma: no cover - a CPU without AVX-512
    config.CPU_FEATURES = features.flatten() + ",-prefer-256-bit"
    return True


#: Whether :func:`_prefer_512_bit_vectors` switched numba to 512-bit vectors in this process.
WIDE_VECTORS = _prefer_512_bit_vectors()

_jit = numba.njit(
    cache=True, nogil=True, error_model="numpy", boundscheck=False, fastmath={"contract"}
)
_inline = numba.njit(inline="always", error_model="numpy", fastmath={"contract"})

#: Samples per block of the blocked kernels: 4 buffers of 512 float64 stay in L1.
BLOCK = 512
#: Samples per block of :func:`correct_table` (two 8 KiB buffers, in L1 beside the table).
_TABLE_BLOCK = 1024
#: Largest ``|theta|`` the 33-bit Cody-Waite reduction keeps exact (``|j| < 2^20``).
SINCOS_LIMIT = 1.0e6

# g(z) = (atan(sqrt z) - sqrt z) / z^1.5 on [0, (1.0005 tan(pi/8))^2], highest degree first
# (Chebyshev fit of degree 10, error 3.2e-17 relative; mpmath.chebyfit at 50 digits).
_G = (
    -0.019162065212984046, 0.03921954950592892, -0.0508503038794087, 0.058580687368012425,
    -0.0666450221335991, 0.07692182534952383, -0.09090904549877533, 0.11111111014560839,
    -0.1428571428465789, 0.1999999999999548, -0.3333333333333333,
)
_G0, _G1, _G2, _G3, _G4, _G5, _G6, _G7, _G8, _G9, _G10 = _G
_TAN_PI_8 = 0.41421356237309503
# multiples of pi/4 as double-double (hi, lo): lo = value - fl(value), mpmath at 40 digits
_PI = math.pi
_PI_LO = 1.2246467991473532e-16
_HALF_PI = math.pi / 2.0
_HALF_PI_LO = 6.123233995736766e-17
_QUARTER_PI = math.pi / 4.0
_QUARTER_PI_LO = 3.061616997868383e-17
_THREE_QUARTER_PI = 3.0 * math.pi / 4.0
_THREE_QUARTER_PI_LO = 9.184850993605148e-17
_TWO_PI = 2.0 * math.pi
_INV_TWO_PI = 1.0 / (2.0 * math.pi)
# Cody-Waite: pi/2 = _P1 + _P1T to ~2^-86, _P1 with 33 significant bits (fdlibm's pio2_1).
_TWO_OVER_PI = 6.36619772367581382433e-01
_P1 = 1.57079632673412561417e00
_P1T = 6.07710050650619224932e-11
# fdlibm __kernel_sin / __kernel_cos (FreeBSD k_sin.c, k_cos.c)
_S1 = -1.66666666666666324348e-01
_S2 = 8.33333333332248946124e-03
_S3 = -1.98412698298579493134e-04
_S4 = 2.75573137070700676789e-06
_S5 = -2.50507602534068634195e-08
_S6 = 1.58969099521155010221e-10
_C1 = 4.16666666666666019037e-02
_C2 = -1.38888888888741095749e-03
_C3 = 2.48015872894767294178e-05
_C4 = -2.75573143513906633035e-07
_C5 = 2.08757232129817482790e-09
_C6 = -1.13596475577881948265e-11


@_inline
def atan2_kernel(y: float, x: float) -> float:
    """``atan2(y, x)`` in ``[-pi, pi]`` with numpy's signed-zero conventions; branch-free.

    Notes
    -----
    First quadrant, ``a = |x|``, ``b = |y|``: ``atan(b/a)`` where ``b <= tan(pi/8) a``;
    ``pi/2 + atan(-a/b)`` where ``a <= tan(pi/8) b``; ``pi/4 + atan((b - a)/(b + a))`` between.
    Each argument ``t`` lies in ``[-tan(pi/8), tan(pi/8)]``, where ``atan t = t + t^3 g(t^2)``
    (degree-10 fit).  ``x < 0`` (its sign bit) reflects to ``pi - .``; the sign of ``y`` is
    copied last; the multiples of ``pi/4`` enter as double-doubles.  ``0/0`` is replaced by
    ``0/1``.  One division per sample.
    """
    ax = abs(x)
    ay = abs(y)
    low = ay <= _TAN_PI_8 * ax
    high = ax <= _TAN_PI_8 * ay
    num = ay if low else (-ax if high else ay - ax)
    den = ax if low else (ay if high else ay + ax)
    den = den if den != 0.0 else 1.0
    t = num / den
    z = t * t
    p = _G0
    p = p * z + _G1
    p = p * z + _G2
    p = p * z + _G3
    p = p * z + _G4
    p = p * z + _G5
    p = p * z + _G6
    p = p * z + _G7
    p = p * z + _G8
    p = p * z + _G9
    p = p * z + _G10
    a = t + t * z * p
    neg = math.copysign(1.0, x) < 0.0
    if neg:  # pi - (base + a)
        hi = _PI if low else (_HALF_PI if high else _THREE_QUARTER_PI)
        lo = _PI_LO if low else (_HALF_PI_LO if high else _THREE_QUARTER_PI_LO)
        a = -a
    else:
        hi = 0.0 if low else (_HALF_PI if high else _QUARTER_PI)
        lo = 0.0 if low else (_HALF_PI_LO if high else _QUARTER_PI_LO)
    return math.copysign(hi + (a + lo), y)


@_inline
def sincos_kernel(theta: float) -> tuple[float, float]:
    """``(cos theta, sin theta)`` for ``|theta| <= SINCOS_LIMIT``; branch-free.

    Notes
    -----
    ``j = rint(2 theta / pi)``, ``r = (theta - j P1) - j P1t`` (``j P1`` exact), the fdlibm
    polynomials for ``sin r`` and ``cos r``, then ``(cos, sin) = (c, s), (-s, c), (-c, -s),
    (s, -c)`` for ``j mod 4 = 0, 1, 2, 3``.
    """
    j = math.floor(theta * _TWO_OVER_PI + 0.5)
    r = (theta - j * _P1) - j * _P1T
    z = r * r
    w = z * z
    rs = _S2 + z * (_S3 + z * _S4) + z * w * (_S5 + z * _S6)
    s = r + (z * r) * (_S1 + z * rs)
    rc = z * (_C1 + z * (_C2 + z * _C3)) + w * w * (_C4 + z * (_C5 + z * _C6))
    hz = 0.5 * z
    v = 1.0 - hz
    c = v + (((1.0 - v) - hz) + z * rc)
    q = np.int64(j) & 3
    odd = (q & 1) == 1
    cos_v = s if odd else c
    sin_v = c if odd else s
    cos_v = -cos_v if (q == 1 or q == 2) else cos_v
    sin_v = -sin_v if q >= 2 else sin_v
    return cos_v, sin_v


@_jit
def atan2_array(y: FloatArray, x: FloatArray, out: FloatArray) -> None:
    """``out = atan2(y, x)`` elementwise (1-D float64), for tests and benchmarks."""
    for i in range(y.shape[0]):
        out[i] = atan2_kernel(y[i], x[i])


@_jit
def sincos_array(theta: FloatArray, cos: FloatArray, sin: FloatArray) -> int:
    """``cos``, ``sin`` of ``theta`` (1-D); returns how many ``|theta|`` exceed the limit."""
    bad = 0
    for i in range(theta.shape[0]):
        t = theta[i]
        bad += not abs(t) <= SINCOS_LIMIT
        cos[i], sin[i] = sincos_kernel(t)
    return bad


@_inline
def _wrap_pi(v: float) -> float:
    """``-pi`` (atan2 of a negative zero or a tiny negative imaginary part) to ``+pi``."""
    return _PI if v <= -_PI else v


#: Harmonic counts (orders 2..K) of the unrolled angle_error kernels (zero-padded); more go
#: through the blocked kernel.
HARMONIC_COUNTS = (2, 6)


@_inline
def _with_harmonics(
    c: float, s: float, vs: float, vc: float, harm: FloatArray, r: int, count: int
) -> float:
    """``arg(z e^{-i t})`` with ``count`` input harmonics of row ``r`` added to ``(vs, vc)``.

    ``count`` is a literal, so the recurrence unrolls and the sample loop vectorises.
    """
    ck = c
    sk = s
    for k in range(count):
        c1 = ck * c - sk * s
        s1 = sk * c + ck * s
        ck = c1
        sk = s1
        vs += harm[r, k, 0] * s1 + harm[r, k, 1] * c1
        vc += harm[r, k, 2] * c1 + harm[r, k, 3] * s1
    return _wrap_pi(atan2_kernel(vs * c - vc * s, vc * c + vs * s))


@_jit
def angle_error_rows(
    theta: FloatArray, fund: FloatArray, harm: FloatArray, out: FloatArray
) -> int:
    """``eps = arg(z e^{-i theta})`` per row of ``theta`` (rows, n); see ``angle_error``.

    ``fund[r] = (p_ss, p_sc, p_cc, p_cs, B0, A0)``: ``Sin = B0 + p_ss s + p_sc c``,
    ``Cos = A0 + p_cc c + p_cs s``; ``harm[r, k - 2] = (h_ss, h_sc, h_cc, h_cs)`` adds
    ``h_ss sin kt + h_sc cos kt`` to Sin and ``h_cc cos kt + h_cs sin kt`` to Cos (the
    angle-addition recurrence for ``cos kt``, ``sin kt``).  2 or 6 harmonic slots (orders
    2-3 or 2-7, zero-padded by the caller) run in one unrolled pass per sample, more in blocks
    of :data:`BLOCK` samples.  Returns the number of ``|theta|`` beyond :data:`SINCOS_LIMIT`
    (the caller then uses the numpy path).
    """
    rows, n = theta.shape
    n_harm = harm.shape[1]
    bad = 0
    if n_harm == 2 or n_harm == 6:
        for r in range(rows):
            p_ss, p_sc, p_cc, p_cs, b0, a0 = (
                fund[r, 0], fund[r, 1], fund[r, 2], fund[r, 3], fund[r, 4], fund[r, 5]
            )
            if n_harm == 2:
                for i in range(n):
                    t = theta[r, i]
                    bad += not abs(t) <= SINCOS_LIMIT
                    c, s = sincos_kernel(t)
                    vs = b0 + p_ss * s + p_sc * c
                    vc = a0 + p_cc * c + p_cs * s
                    out[r, i] = _with_harmonics(c, s, vs, vc, harm, r, 2)
            else:
                for i in range(n):
                    t = theta[r, i]
                    bad += not abs(t) <= SINCOS_LIMIT
                    c, s = sincos_kernel(t)
                    vs = b0 + p_ss * s + p_sc * c
                    vc = a0 + p_cc * c + p_cs * s
                    out[r, i] = _with_harmonics(c, s, vs, vc, harm, r, 6)
        return bad
    cb = np.empty(BLOCK)
    sb = np.empty(BLOCK)
    ck = np.empty(BLOCK)
    sk = np.empty(BLOCK)
    sig_s = np.empty(BLOCK)
    sig_c = np.empty(BLOCK)
    for r in range(rows):
        p_ss, p_sc, p_cc, p_cs, b0, a0 = (
            fund[r, 0], fund[r, 1], fund[r, 2], fund[r, 3], fund[r, 4], fund[r, 5]
        )
        if n_harm == 0:
            for i in range(n):
                t = theta[r, i]
                bad += not abs(t) <= SINCOS_LIMIT
                c, s = sincos_kernel(t)
                vs = b0 + p_ss * s + p_sc * c
                vc = a0 + p_cc * c + p_cs * s
                out[r, i] = _wrap_pi(atan2_kernel(vs * c - vc * s, vc * c + vs * s))
            continue
        for start in range(0, n, BLOCK):
            m = min(BLOCK, n - start)
            for i in range(m):
                t = theta[r, start + i]
                bad += not abs(t) <= SINCOS_LIMIT
                c, s = sincos_kernel(t)
                cb[i] = c
                sb[i] = s
                ck[i] = c
                sk[i] = s
                sig_s[i] = b0 + p_ss * s + p_sc * c
                sig_c[i] = a0 + p_cc * c + p_cs * s
            for k in range(n_harm):
                h_ss, h_sc, h_cc, h_cs = harm[r, k, 0], harm[r, k, 1], harm[r, k, 2], harm[r, k, 3]
                for i in range(m):
                    c1 = ck[i] * cb[i] - sk[i] * sb[i]
                    s1 = sk[i] * cb[i] + ck[i] * sb[i]
                    ck[i] = c1
                    sk[i] = s1
                    sig_s[i] += h_ss * s1 + h_sc * c1
                    sig_c[i] += h_cc * c1 + h_cs * s1
            for i in range(m):
                c = cb[i]
                s = sb[i]
                im = sig_s[i] * c - sig_c[i] * s
                re = sig_c[i] * c + sig_s[i] * s
                out[r, start + i] = _wrap_pi(atan2_kernel(im, re))
    return bad


@_inline
def _horner(c: float, s: float, a: FloatArray, b: FloatArray, r: int, deg_a: int,
            deg_b: int) -> tuple[float, float, float, float]:
    """``(Re, Im)`` of ``A(w)`` and of ``B(v)``, ``w = c - i s``, ``v = c + i s``, by Horner.

    ``a[r, k] = (Re, Im)`` of the coefficients of ``A``, highest degree first (``deg_a + 1``
    of them), ``b[r, k]`` those of ``B``.  Zero leading coefficients (padding) are exact.
    ``deg_a``, ``deg_b`` are literals, so both loops unroll and the sample loop vectorises.
    """
    pr = a[r, 0, 0]
    pi = a[r, 0, 1]
    for k in range(1, deg_a + 1):  # p <- p w + a_k
        v = pr * c + pi * s + a[r, k, 0]
        pi = pi * c - pr * s + a[r, k, 1]
        pr = v
    qr = b[r, 0, 0]
    qi = b[r, 0, 1]
    for k in range(1, deg_b + 1):  # q <- q v + b_k
        v = qr * c - qi * s + b[r, k, 0]
        qi = qi * c + qr * s + b[r, k, 1]
        qr = v
    return pr, pi, qr, qi


@_inline
def _arg_product(pr: float, pi: float, qr: float, qi: float) -> float:
    """``arg((pr + i pi) (qr + i qi))`` in ``(-pi, pi]``: one atan2."""
    return _wrap_pi(atan2_kernel(pr * qi + pi * qr, pr * qr - pi * qi))


@_inline
def _guarded(pr: float, pi: float, qr: float, qi: float, lim: float) -> tuple[float, bool]:
    """:func:`_arg_product`, or ``nan`` (and ``True``) where ``|A|^2 |B|^2 < lim``."""
    small = (pr * pr + pi * pi) * (qr * qr + qi * qi) < lim
    value = _arg_product(pr, pi, qr, qi)
    return (math.nan if small else value), small


@_inline
def _flag(out: FloatArray, r: int, start: int, m: int, index: NDArray[np.int64],
          count: int) -> int:
    """Append the flat indices of the ``nan`` in ``out[r, start:start + m]`` to ``index``."""
    n = out.shape[1]
    for i in range(m):
        if out[r, start + i] != out[r, start + i]:
            index[count] = r * n + start + i
            count += 1
    return count


@_inline
def _exact_rows(theta: FloatArray, a: FloatArray, b: FloatArray, limit2: FloatArray,
                out: FloatArray, index: NDArray[np.int64], deg_a: int,
                deg_b: int) -> tuple[int, int]:
    """The sample loops of the unrolled kernels for literal degrees (see :func:`_exact_blocked`).

    A row with ``limit2[r] > 0`` runs in blocks of :data:`BLOCK` samples, each with a count of
    its flagged samples (a vectorised sum) and, where it is not zero, the scalar pass of
    :func:`_flag`; the others run the plain loop.
    """
    rows, n = theta.shape
    bad = 0
    count = 0
    for r in range(rows):
        lim = limit2[r]
        if lim > 0.0:
            for start in range(0, n, BLOCK):
                m = min(BLOCK, n - start)
                part = out[r, start : start + m]  # views: indexing out[r, start + i] here
                angles = theta[r, start : start + m]  # keeps LLVM from vectorising (9x slower)
                near = 0
                for i in range(m):
                    t = angles[i]
                    bad += not abs(t) <= SINCOS_LIMIT
                    c, s = sincos_kernel(t)
                    pr, pi, qr, qi = _horner(c, s, a, b, r, deg_a, deg_b)
                    part[i], small = _guarded(pr, pi, qr, qi, lim)
                    near += small
                if near:
                    count = _flag(out, r, start, m, index, count)
            continue
        for i in range(n):
            t = theta[r, i]
            bad += not abs(t) <= SINCOS_LIMIT
            c, s = sincos_kernel(t)
            pr, pi, qr, qi = _horner(c, s, a, b, r, deg_a, deg_b)
            out[r, i] = _arg_product(pr, pi, qr, qi)
    return bad, count


def _unrolled(deg_a: int, deg_b: int) -> Any:
    """The compiled kernel of one degree pair (numba compiles, and caches, the ones called)."""
    def kernel(theta: FloatArray, a: FloatArray, b: FloatArray, limit2: FloatArray,
               out: FloatArray, index: NDArray[np.int64]) -> tuple[int, int]:
        return _exact_rows(theta, a, b, limit2, out, index, deg_a, deg_b)

    kernel.__name__ = kernel.__qualname__ = f"_exact_{deg_a}_{deg_b}"  # one cache file each
    return _jit(kernel)


#: Degree pairs ``(deg A, deg B)`` of the unrolled exact_error kernels, cheapest first; the
#: typical harmonic distortion of order K has ``(K + 1, K - 1)``.  Larger degrees run blocked.
EXACT_DEGREES = ((2, 0), (2, 2), (3, 1), (4, 2), (4, 4), (6, 4), (8, 8))
_EXACT = {pair: _unrolled(*pair) for pair in EXACT_DEGREES}
_NO_INDEX = np.empty(1, dtype=np.int64)  # the index of unguarded calls (never written)


def exact_degrees(deg_a: int, deg_b: int) -> tuple[int, int]:
    """The degrees to pad ``(deg_a, deg_b)`` to: the cheapest unrolled pair, else themselves."""
    return next(((pa, pb) for pa, pb in EXACT_DEGREES if deg_a <= pa and deg_b <= pb),
                (deg_a, deg_b))


@_jit
def _exact_blocked(theta: FloatArray, a: FloatArray, b: FloatArray, limit2: FloatArray,
                   out: FloatArray, index: NDArray[np.int64]) -> tuple[int, int]:
    """The exact_error kernel for any degrees: each Horner step over a block of samples.

    Returns the number of ``|theta|`` beyond :data:`SINCOS_LIMIT` and the number of samples
    flagged: in a row with ``limit2[r] > 0``, those with ``|A|^2 |B|^2 < limit2[r]`` get
    ``nan`` and their flat indices ``r n + i`` go to ``index`` (its first ``count`` entries).
    """
    rows, n = theta.shape
    deg_a = a.shape[1] - 1
    deg_b = b.shape[1] - 1
    bad = 0
    count = 0
    cb = np.empty(BLOCK)
    sb = np.empty(BLOCK)
    pr = np.empty(BLOCK)
    pi = np.empty(BLOCK)
    qr = np.empty(BLOCK)
    qi = np.empty(BLOCK)
    for r in range(rows):
        a_re, a_im, b_re, b_im = a[r, 0, 0], a[r, 0, 1], b[r, 0, 0], b[r, 0, 1]
        lim = limit2[r]
        for start in range(0, n, BLOCK):
            m = min(BLOCK, n - start)
            for i in range(m):
                t = theta[r, start + i]
                bad += not abs(t) <= SINCOS_LIMIT
                c, s = sincos_kernel(t)
                cb[i] = c
                sb[i] = s
                pr[i] = a_re
                pi[i] = a_im
                qr[i] = b_re
                qi[i] = b_im
            for k in range(1, deg_a + 1):
                k_re, k_im = a[r, k, 0], a[r, k, 1]
                for i in range(m):
                    x = pr[i]
                    y = pi[i]
                    pr[i] = x * cb[i] + y * sb[i] + k_re
                    pi[i] = y * cb[i] - x * sb[i] + k_im
            for k in range(1, deg_b + 1):
                k_re, k_im = b[r, k, 0], b[r, k, 1]
                for i in range(m):
                    x = qr[i]
                    y = qi[i]
                    qr[i] = x * cb[i] - y * sb[i] + k_re
                    qi[i] = y * cb[i] + x * sb[i] + k_im
            if lim > 0.0:
                near = 0
                part = out[r, start : start + m]
                for i in range(m):
                    part[i], small = _guarded(pr[i], pi[i], qr[i], qi[i], lim)
                    near += small
                if near:
                    count = _flag(out, r, start, m, index, count)
                continue
            for i in range(m):
                out[r, start + i] = _arg_product(pr[i], pi[i], qr[i], qi[i])
    return bad, count


def exact_error_rows(theta: FloatArray, a: FloatArray, b: FloatArray, out: FloatArray) -> int:
    """``eps = arg(A(e^{-i theta}) B(e^{i theta}))`` per row of ``theta`` (rows, n).

    ``a`` (rows, deg A + 1, 2) and ``b`` (rows, deg B + 1, 2) hold the real and imaginary
    parts of the coefficients, highest degree first (see ``exact_error``: ``A`` carries the
    roots inside the unit circle, ``B`` the conjugated ones outside).  Degree pairs in
    :data:`EXACT_DEGREES` run unrolled, one pass per sample; others in blocks of
    :data:`BLOCK` samples.  Returns the number of ``|theta|`` beyond :data:`SINCOS_LIMIT`.
    """
    kernel = _EXACT.get((a.shape[1] - 1, b.shape[1] - 1), _exact_blocked)
    return int(kernel(theta, a, b, np.zeros(theta.shape[0]), out, _NO_INDEX)[0])


def exact_guarded_rows(theta: FloatArray, a: FloatArray, b: FloatArray, limit2: FloatArray,
                       out: FloatArray) -> tuple[int, NDArray[np.int64]]:
    """:func:`exact_error_rows`, ``nan`` where ``|A|^2 |B|^2 < limit2[r]`` (rows with ``> 0``).

    The rows of ``exact_error`` whose root form may lose digits next to the origin
    (:mod:`quaderr.model._direct`): the caller evaluates the flagged samples, whose flat
    indices (``r n + i``, ascending) are returned with the out-of-range count, by the direct
    form.  Rows with ``limit2[r] = 0`` run the plain loop; the flag is a select per sample,
    so the guarded loops still vectorise.
    """
    kernel = _EXACT.get((a.shape[1] - 1, b.shape[1] - 1), _exact_blocked)
    index = np.empty(theta.size if np.any(limit2 > 0.0) else 1, dtype=np.int64)
    bad, count = kernel(theta, a, b, limit2, out, index)
    return int(bad), index[:count]


# ---------------------------------------------------------------- Calibration.correct
# The kernels of quaderr.sensor.inverse_table.Inverse.apply (its numpy code is the reference).
# They live here, beside atan2_kernel, because numba's cache is keyed on the source file of
# the compiled function only: a kernel in another file would keep a stale inlined atan2.
# Per sample they do what the numpy chunks do in six passes: the offsets, the 2x2 map, atan2,
# and for the harmonic model the table cell ``j = trunc(phi N / 2 pi + N / 2)`` (clipped to
# ``[0, N]``) and ``psi = G_j phi + H_j``.  Non-finite samples are counted (``x * 0`` is NaN for
# NaN and inf, and an infinite input makes ``x`` NaN or infinite whatever the matrix) and the
# caller reports them with the numpy path's message.


@_jit
def correct_ellipse(
    sin: FloatArray, cos: FloatArray, frame: FloatArray, out: FloatArray
) -> int:
    """``out = atan2(y, x)`` of the affine map ``frame = (A0, B0, h11, h21, h12, h22)``.

    Returns the number of samples whose mapped ``x`` is not finite.
    """
    a0, b0, h11, h21, h12, h22 = frame[0], frame[1], frame[2], frame[3], frame[4], frame[5]
    bad = 0
    for i in range(sin.shape[0]):
        xc = cos[i] - a0
        ys = sin[i] - b0
        x = h11 * xc + h12 * ys
        y = h21 * xc + h22 * ys
        bad += not x * 0.0 == 0.0
        phi = atan2_kernel(y, x)
        out[i] = _PI if phi <= -_PI else phi
    return bad


@_jit
def correct_table(
    sin: FloatArray, cos: FloatArray, frame: FloatArray, table: FloatArray, out: FloatArray
) -> int:
    """:func:`correct_ellipse`, then ``psi = G_j phi + H_j``; ``table = (G_0, H_0, G_1, ...)``.

    The table has ``size + 1`` cells, interleaved so that one lookup reads one cache line.
    Blocks of :data:`_TABLE_BLOCK` samples: the first loop (offsets, map, atan2, cell index) is
    vectorised, the second (the table reads, which LLVM does not gather on this CPU) is scalar.
    """
    a0, b0, h11, h21, h12, h22 = frame[0], frame[1], frame[2], frame[3], frame[4], frame[5]
    size = table.shape[0] // 2 - 1
    top = float(size)
    scale = size / (2.0 * _PI)
    shift = size / 2.0
    bad = 0
    n = sin.shape[0]
    phi_buf = np.empty(_TABLE_BLOCK)
    cell = np.empty(_TABLE_BLOCK, dtype=np.int64)
    for start in range(0, n, _TABLE_BLOCK):
        m = min(_TABLE_BLOCK, n - start)
        s_part = sin[start : start + m]
        c_part = cos[start : start + m]
        for k in range(m):
            xc = c_part[k] - a0
            ys = s_part[k] - b0
            x = h11 * xc + h12 * ys
            y = h21 * xc + h22 * ys
            bad += not x * 0.0 == 0.0
            phi = atan2_kernel(y, x)
            phi_buf[k] = phi
            f = phi * scale + shift
            f = f if f > 0.0 else 0.0  # also maps NaN to cell 0
            f = f if f < top else top
            cell[k] = 2 * np.int64(f)
        o_part = out[start : start + m]
        for k in range(m):
            j = cell[k]
            o_part[k] = phi_buf[k] * table[j] + table[j + 1]
    return bad


# ---------------------------------------------------------------- assessment statistics
# The kernel of quaderr.sensor.assessment._Spread (its numpy code is the reference): per sample
# the error e, c = wrap(e - centre) and the sums of cos c, sin c, c, c^2 with min and max c,
# where the numpy path spends some fifteen passes over its blocks.


@_inline
def _wrapped(d: float) -> float:
    """``d`` minus the nearest multiple of ``2 pi``, in ``[-pi, pi)``."""
    c = d - _TWO_PI * math.floor(d * _INV_TWO_PI + 0.5)
    c = c - _TWO_PI if c >= _PI else c
    return c + _TWO_PI if c < -_PI else c


@_jit
def wrapped_spread(
    first: FloatArray,
    second: FloatArray,
    ref: FloatArray,
    offset: float,
    scale: float,
    centre: float,
    sums: FloatArray,
) -> int:
    """Add the sums of ``c = wrap(e - centre)`` into ``sums``; ``e = scale (a - offset) - ref``.

    ``a = atan2(first, second)`` (the raw angle of ``(sin, cos)``) when ``second`` has the
    length of ``first``, else ``a = first``.  ``sums = (sum cos c, sum sin c, sum c, sum c^2,
    min c, max c)``, with ``c`` in ``[-pi, pi)``; ``cos c`` and ``sin c`` by
    :func:`sincos_kernel` (``|c| <= pi``).  Returns the number of non-finite ``c`` (the caller
    then takes the numpy path).  Blocks of :data:`BLOCK` samples: the first loop (error, wrap,
    atan2, sincos) is vectorised, the others (the finiteness count and the reductions, in
    block-local sums added to ``sums``) are scalar.
    """
    n = first.shape[0]
    with_atan2 = second.shape[0] == n
    c_buf = np.empty(BLOCK)
    cos_buf = np.empty(BLOCK)
    sin_buf = np.empty(BLOCK)
    bad = 0
    for start in range(0, n, BLOCK):
        m = min(BLOCK, n - start)
        a_part = first[start : start + m]
        r_part = ref[start : start + m]
        if with_atan2:
            b_part = second[start : start + m]
            for k in range(m):
                a = atan2_kernel(a_part[k], b_part[k])
                c = _wrapped(scale * (a - offset) - r_part[k] - centre)
                c_buf[k] = c
                cos_buf[k], sin_buf[k] = sincos_kernel(c)
        else:
            for k in range(m):
                c = _wrapped(scale * (a_part[k] - offset) - r_part[k] - centre)
                c_buf[k] = c
                cos_buf[k], sin_buf[k] = sincos_kernel(c)
        for k in range(m):
            bad += not c_buf[k] * 0.0 == 0.0
        cos_sum = 0.0
        sin_sum = 0.0
        s1 = 0.0
        s2 = 0.0
        low = sums[4]
        high = sums[5]
        for k in range(m):
            c = c_buf[k]
            cos_sum += cos_buf[k]
            sin_sum += sin_buf[k]
            s1 += c
            s2 += c * c
            low = c if c < low else low
            high = c if c > high else high
        sums[0] += cos_sum
        sums[1] += sin_sum
        sums[2] += s1
        sums[3] += s2
        sums[4] = low
        sums[5] = high
    return bad
