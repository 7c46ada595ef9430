"""The algebraic (Taubin) start of the ellipse fit, from power sums that add up over chunks.

:func:`centred_moments` makes one pass for the working centre, the scale and the 15 moments;
:func:`taubin_conic` solves the Taubin eigenproblem from them and :func:`conic_to_parametric`
turns the conic into offsets, amplitudes and the phase difference.  Used by
:mod:`~quaderr.sensor.ellipse`.
"""

from __future__ import annotations

import math
from collections.abc import Iterable

import numpy as np
import scipy.linalg
import scipy.optimize
from numpy.typing import NDArray

from quaderr._errors import InputError
from quaderr.sensor.lstsq import (
    CHUNK,
)

__all__ = [
    "centred_moments",
    "conic_to_parametric",
    "taubin_conic",
    "taubin_moments",
]

FloatArray = NDArray[np.float64]


def taubin_moments(
    u: FloatArray, v: FloatArray, buffer: FloatArray | None = None
) -> FloatArray:
    """The 15 power sums of centred data that :func:`taubin_conic` needs (additive).

    ``(sum u^4, u^3 v, u^2 v^2, u v^3, v^4, u^3, u^2 v, u v^2, v^3, u^2, uv, v^2, u, v, n)``,
    by dot products over blocks (products held in ``buffer``, shape ``(3, m)``, when given);
    sums of several chunks add up.
    """
    sums = np.zeros(15)
    dot = np.dot
    block = CHUNK if buffer is None else buffer.shape[1]
    for start in range(0, u.size, block):
        uu = u[start:start + block]
        vv = v[start:start + block]
        size = uu.size
        if buffer is None:
            u2, v2, uv = uu * uu, vv * vv, uu * vv
        else:
            u2, v2, uv = buffer[0, :size], buffer[1, :size], buffer[2, :size]
            np.multiply(uu, uu, out=u2)
            np.multiply(vv, vv, out=v2)
            np.multiply(uu, vv, out=uv)
        sums += (
            dot(u2, u2), dot(u2, uv), dot(u2, v2), dot(uv, v2), dot(v2, v2),
            dot(u2, uu), dot(u2, vv), dot(v2, uu), dot(v2, vv),
            u2.sum(), uv.sum(), v2.sum(), uu.sum(), vv.sum(), size,
        )
    return sums


#: Powers ``a + b`` of the 15 moments of :func:`taubin_moments` (``sum u^a v^b``).
_MOMENT_DEGREES = np.array([4, 4, 4, 4, 4, 3, 3, 3, 3, 2, 2, 2, 1, 1, 0])


def taubin_conic(sums: FloatArray) -> FloatArray:
    """Taubin fit of ``a u^2 + b uv + c v^2 + d u + e v + f = 0`` from :func:`taubin_moments`.

    Notes
    -----
    Minimises ``theta^T M theta / theta^T N theta`` with ``M = mean(xi xi^T)``,
    ``xi = (u^2, uv, v^2, u, v, 1)``, and the Taubin matrix
    ``N = mean(xi_u xi_u^T + xi_v xi_v^T)`` (gradients of ``xi``), which removes the
    first-order noise bias of plain algebraic least squares.  ``M`` holds the 14 distinct
    moments up to 4th order (accumulated over chunks, so one pass suffices); ``N`` needs only
    the second-order moments, which are entries of ``M``.
    """
    u4, u3v, u2v2, uv3, v4, u3, u2v, uv2, v3, su2, suv, sv2, su, sv, count = sums
    m = np.array([
        [u4, u3v, u2v2, u3, u2v, su2],
        [u3v, u2v2, uv3, u2v, uv2, suv],
        [u2v2, uv3, v4, uv2, v3, sv2],
        [u3, u2v, uv2, su2, suv, su],
        [u2v, uv2, v3, suv, sv2, sv],
        [su2, suv, sv2, su, sv, count],
    ]) / count
    su2, suv, sv2, su, sv = m[0, 5], m[1, 5], m[2, 5], m[3, 5], m[4, 5]
    t = np.zeros((6, 6))
    t[0, 0] = 4 * su2
    t[0, 1] = t[1, 0] = 2 * suv
    t[0, 3] = t[3, 0] = 2 * su
    t[1, 1] = su2 + sv2
    t[1, 2] = t[2, 1] = 2 * suv
    t[1, 3] = t[3, 1] = sv
    t[1, 4] = t[4, 1] = su
    t[2, 2] = 4 * sv2
    t[2, 4] = t[4, 2] = 2 * sv
    t[3, 3] = 1.0
    t[4, 4] = 1.0
    eigenvalues, vectors = scipy.linalg.eig(m, t)
    lam = eigenvalues.real
    ok = np.isfinite(lam) & (np.abs(eigenvalues.imag) <= 1e-9 * (1 + np.abs(lam)))
    ok &= lam > -1e-9 * max(1.0, float(np.nanmax(np.abs(lam[np.isfinite(lam)]), initial=1.0)))
    if not ok.any():
        raise InputError("ellipse fit failed: the Taubin eigenproblem has no admissible solution")
    best = int(np.flatnonzero(ok)[np.argmin(lam[ok])])
    return np.asarray(vectors[:, best].real, dtype=np.float64)


def conic_to_parametric(theta: FloatArray) -> tuple[float, float, float, float, float]:
    """Parametric form ``(u0, v0, A1, B1, delta)`` of a conic.

    ``u = u0 + A1 cos(t - delta/2)``, ``v = v0 + B1 sin(t + delta/2)``; raises ValueError when
    the conic is no proper ellipse.
    """
    a, b, c, d, e, f = theta
    disc = b * b - 4 * a * c
    if not disc < 0:
        raise InputError(
            "degenerate ellipse: the best-fitting conic is not an ellipse (a line, a parabola "
            "or a hyperbola); the two channels are not in quadrature or do not vary"
        )
    centre = np.linalg.solve(np.array([[2 * a, b], [b, 2 * c]]), -np.array([d, e]))
    u0, v0 = float(centre[0]), float(centre[1])
    f0 = a * u0 * u0 + b * u0 * v0 + c * v0 * v0 + d * u0 + e * v0 + f
    if f0 == 0 or not (a / -f0 > 0):
        raise InputError("degenerate ellipse: the fitted conic is a point or imaginary")
    q11, q12, q22 = a / -f0, 0.5 * b / -f0, c / -f0
    sin_delta = -q12 / math.sqrt(q11 * q22)
    if abs(sin_delta) > 0.9999:
        raise InputError(
            "degenerate ellipse: the channels are almost in phase (phase difference within "
            f"{math.degrees(math.acos(min(abs(sin_delta), 1.0))):.2f} deg of +-90 deg)"
        )
    cos_delta = math.sqrt(1 - sin_delta * sin_delta)
    a1 = 1 / (math.sqrt(q11) * cos_delta)
    b1 = 1 / (math.sqrt(q22) * cos_delta)
    return u0, v0, a1, b1, math.asin(sin_delta)


def centred_moments(
    pairs: Iterable[tuple[FloatArray, FloatArray]],
) -> tuple[int, float, float, float, float, FloatArray]:
    """One pass: ``n``, the working centre and scale, the rms radius and the Taubin moments.

    The working centre is the first chunk's mean (the whole recording's when it is held in
    memory).  The moments are summed about it in blocks (no sample-sized temporaries), the
    rms radius about the global mean follows from them
    (``var = sum u^2 / n - (sum u / n)^2``, likewise ``v``), and scaling the data by the radius
    is applied to the sums afterwards (``sum u^a v^b / s^(a+b)``).  The Taubin fit is invariant
    to translation and scaling; the frame only conditions its eigenproblem.
    """
    n = 0
    cx = cy = 0.0
    moments = np.zeros(15)
    buffer = np.empty((5, CHUNK))
    for x, y in pairs:
        if x.size == 0:
            continue
        if n == 0:
            cx, cy = float(np.mean(x)), float(np.mean(y))
        for start in range(0, x.size, CHUNK):
            stop = min(start + CHUNK, x.size)
            u = buffer[3, : stop - start]
            v = buffer[4, : stop - start]
            np.subtract(x[start:stop], cx, out=u)
            np.subtract(y[start:stop], cy, out=v)
            moments += taubin_moments(u, v, buffer[:3])
        n += x.size
    if n < 16:
        raise InputError(f"at least 16 samples are needed, got {n}")
    mean_u, mean_v = moments[12] / n, moments[13] / n
    variance = moments[9] / n - mean_u**2 + moments[11] / n - mean_v**2
    radius = math.sqrt(max(variance, 0.0) / 2.0)
    scale = radius if radius > 0 else 1.0
    moments = moments / scale**_MOMENT_DEGREES
    return n, cx, cy, scale, radius, moments
