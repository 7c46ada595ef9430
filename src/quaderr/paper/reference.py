"""The references a printed formula is compared with, and the comparison itself.

:func:`brute_force_coefficients` is a jump-aware FFT of brute-force atan2 (independent of the
exact theory); :func:`lift_coefficients` the Fourier coefficients of the continuous lift.
:func:`pointwise_deviation` and :func:`series_coefficients` evaluate a registry entry against
them.  The constants fix the test resolution and the pass threshold :data:`PASS_DEG`.  Shared
by :mod:`~quaderr.paper.verification` and :mod:`~quaderr.paper.diagnosis`.
"""

from __future__ import annotations

import math
from collections.abc import Mapping

import numpy as np
from numpy.typing import NDArray

from quaderr._errors import InputError
from quaderr.model.distortion import Distortion
from quaderr.model.error import angle_error, wrap
from quaderr.model.spectrum import spectrum_of
from quaderr.paper.formula import PaperEquation, SeriesCoefficients

__all__ = [
    "ANGLE_PARAMS",
    "DEG",
    "N_BRUTE",
    "N_DIAG",
    "N_ORDERS",
    "N_THETA",
    "PASS_DEG",
    "POINTWISE_RATIO",
    "TOL",
    "batch_distortion",
    "brute_force_coefficients",
    "fmt_value",
    "geometric_terms",
    "lift_coefficients",
    "pointwise_deviation",
    "series_coefficients",
    "subset",
]

FloatArray = NDArray[np.float64]
ComplexArray = NDArray[np.complex128]

DEG = 180.0 / math.pi
#: Verdict threshold: PASS below this deviation, in degrees.
PASS_DEG = 1e-8
TOL = PASS_DEG / DEG
#: Angles of the pointwise test (midpoints, so no sample sits on a jump at 0, 90°, 180° ...).
N_THETA = 512
#: Harmonic orders compared in the coefficient test (by default).
N_ORDERS = 64
#: Samples per period of the jump-aware brute-force FFT.
N_BRUTE = 2**14
#: Geometric series with a ratio above this are tested by coefficients instead.
POINTWISE_RATIO = 0.99
#: Terms of the diagnosis (term ratios printed / true).
N_DIAG = 8
_MAX_AUTO_TERMS = 6000


# ================================================================= brute-force reference
def brute_force_coefficients(
    d: Distortion,
    n_orders: int,
    *,
    n_samples: int = N_BRUTE,
    offset: float = 0.3183098861837907,
) -> tuple[FloatArray, ComplexArray]:
    """DC and harmonics ``H_1..H_n`` of the wrapped error by a jump-aware FFT of atan2.

    Parameters
    ----------
    d : Distortion
        A batch of shape ``(P,)`` or a single distortion.
    n_orders : int
        Highest harmonic order.
    n_samples : int
        Samples per period; must exceed ``8 * n_orders``.
    offset : float
        Grid shift in grid steps (keeps samples off the simple jump points 0, 90°, ...).

    Returns
    -------
    dc : ndarray, shape ``batch_shape``
    harmonics : ndarray, complex, shape ``(*batch_shape, n_orders)``

    Notes
    -----
    theory.md section 0: sample ``eps = angle_error`` on ``theta_k = (k + offset) 2 pi / N``;
    where consecutive samples differ by more than ``0.75 pi`` locate the jump by 60 bisection
    steps on atan2 itself; its size ``J`` is the sample difference rounded to a multiple of
    ``pi``.  Subtract ``(J / 2 pi)(pi - ((theta - theta_j) mod 2 pi))``, FFT the smooth rest
    (``X = fft/N``, ``H_n = 2i X_n e^{-i n offset 2 pi/N}``) and add back the sawtooth's series
    ``H_n += (J / pi) e^{-i n theta_j} / n``.
    """
    if n_samples < 8 * n_orders:
        raise InputError(f"n_samples must be >= 8 * n_orders = {8 * n_orders}, got {n_samples}")
    single = d.batch_shape == ()
    batch = d if not single else d.replace(cos_offset=np.atleast_1d(d.cos_offset))
    count = int(np.prod(batch.batch_shape))
    flat = batch.replace(
        **{
            name: np.broadcast_to(getattr(batch, name), batch.batch_shape).reshape(count)
            for name in ("cos_offset", "sin_offset", "cos_amplitude", "sin_amplitude",
                         "cos_phase", "sin_phase", "common_cos", "common_sin")
        },
        cos_harmonics={
            k: tuple(np.broadcast_to(v, batch.batch_shape).reshape(count) for v in pair)
            for k, pair in batch.cos_harmonics.items()
        },
        sin_harmonics={
            k: tuple(np.broadcast_to(v, batch.batch_shape).reshape(count) for v in pair)
            for k, pair in batch.sin_harmonics.items()
        },
    )
    step = 2 * math.pi / n_samples
    theta = step * (np.arange(n_samples) + offset)
    orders = np.arange(1, n_orders + 1)
    dc_out = np.empty(count)
    h_out = np.empty((count, n_orders), dtype=np.complex128)
    for row in range(count):
        member = flat[row]
        eps = angle_error(theta, member)
        diff = np.diff(np.concatenate([eps, eps[:1]]))
        idx = np.flatnonzero(np.abs(diff) > 0.75 * math.pi)
        sizes = math.pi * np.round(diff[idx] / math.pi)
        lo = theta[idx].copy()
        hi = lo + step
        left = eps[idx]
        right = eps[(idx + 1) % n_samples]
        for _ in range(60):
            if not idx.size:
                break
            mid = 0.5 * (lo + hi)
            value = angle_error(mid, member)
            go_right = np.abs(value - left) < np.abs(value - right)
            lo = np.where(go_right, mid, lo)
            hi = np.where(go_right, hi, mid)
        jumps = 0.5 * (lo + hi)
        smooth = eps.copy()
        for theta_j, size in zip(jumps, sizes, strict=True):
            x = np.mod(theta - theta_j, 2 * math.pi)
            smooth -= size / (2 * math.pi) * (math.pi - x)
        spectrum = np.fft.rfft(smooth) / n_samples
        harmonics = 2j * spectrum[1 : n_orders + 1] * np.exp(-1j * orders * offset * step)
        for theta_j, size in zip(jumps, sizes, strict=True):
            harmonics += size / math.pi * np.exp(-1j * orders * theta_j) / orders
        dc_out[row] = spectrum[0].real
        h_out[row] = harmonics
    shape = batch.batch_shape
    if single:
        return dc_out[0].reshape(()), h_out[0]
    return dc_out.reshape(shape), h_out.reshape((*shape, n_orders))


def lift_coefficients(d: Distortion, n_orders: int, n_samples: int = 1024) -> tuple[
    FloatArray, ComplexArray
]:
    """Fourier coefficients of the continuous lift (unwrapped error), batch ``(P,)``.

    Used by the diagnosis at pointwise-tested points, where every root is inside the unit
    circle and the lift is periodic; the DC is compared modulo 2 pi.
    """
    theta = 2 * math.pi * np.arange(n_samples) / n_samples
    lift = np.unwrap(angle_error(theta, d), axis=-1)
    spectrum = spectrum_of(lift, n_orders)
    return np.asarray(spectrum.dc), np.asarray(spectrum.harmonics)


ANGLE_PARAMS = {"phi_s", "phi_c"}


def fmt_value(value: float) -> str:
    """A grid value in 4 significant digits."""
    return f"{value:.4g}"


def subset(params: Mapping[str, FloatArray], mask: NDArray[np.bool_]) -> dict[str, FloatArray]:
    """The parameter sets selected by ``mask``."""
    return {k: v[mask] for k, v in params.items()}


def geometric_terms(ratio: float) -> int:
    """Terms of a geometric series of ``ratio`` until they fall below 1e-18 (capped)."""
    if ratio <= 0:
        return 1
    # r^n / n < 1e-18  (with a margin of a few terms)
    return min(_MAX_AUTO_TERMS, math.ceil(math.log(1e-18) / math.log(ratio)) + 5)


def pointwise_deviation(
    entry: PaperEquation,
    kind: str,
    params: dict[str, FloatArray],
    n_terms: int,
    theta: FloatArray,
    refs: tuple[FloatArray, FloatArray],
) -> tuple[FloatArray, FloatArray]:
    """Per-set max |wrap(formula - reference)| against (exact, brute)."""
    evaluate = entry.printed if kind == "printed" else entry.corrected
    with np.errstate(all="ignore"):
        values = evaluate(theta, params or None, n_terms)
    values = np.broadcast_to(values, refs[0].shape)
    out = []
    for ref in refs:
        with np.errstate(invalid="ignore"):
            dev = np.abs(wrap(np.where(np.isfinite(values), values, 0.0) - ref))
        dev = np.where(np.isfinite(values), dev, np.inf)
        out.append(np.max(dev, axis=-1))
    return out[0], out[1]


def series_coefficients(
    entry: PaperEquation, kind: str, params: dict[str, FloatArray], n_terms: int
) -> SeriesCoefficients:
    """DC and harmonics of the ``kind`` (printed or corrected) series of ``entry``."""
    getter = entry.printed_coefficients if kind == "printed" else entry.corrected_coefficients
    with np.errstate(all="ignore"):
        return getter(params or None, n_terms)


def batch_distortion(entry: PaperEquation, params: dict[str, FloatArray], count: int) -> Distortion:
    """The distortion of ``entry`` at ``params`` as a batch of ``count`` (a limit: repeated)."""
    d = entry.distortion(params or None)
    if d.batch_shape == ():
        d = d.replace(cos_offset=np.full(count, float(d.cos_offset)))
    return d


