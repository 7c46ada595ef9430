"""Resolvers: synchronous demodulation of carrier-modulated sin/cos with the excitation.

A resolver's windings give ``u_s(t) = k S(theta(t)) cos(w t + phi)`` and
``u_c(t) = k C(theta(t)) cos(w t + phi)``, where ``cos(w t)`` is the excitation, ``k`` the
transformation ratio and ``phi`` the carrier phase shift of the windings.  :func:`demodulate`
turns them into the baseband ``k S(theta)`` and ``k C(theta)`` that every other part of the
package reads.  Pure computation (numpy and scipy).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy import signal

from quaderr._errors import InputError
from quaderr.sensor.lstsq import as_signal

__all__ = ["Demodulation", "demodulate"]

FloatArray = NDArray[np.float64]


@dataclass(frozen=True, eq=False)
class Demodulation:
    """Result of :func:`demodulate`.

    Attributes
    ----------
    sin, cos : ndarray, shape ``(m,)``
        The baseband signals ``k S(theta)``, ``k C(theta)`` at the output samples.
    time : ndarray, shape ``(m,)``
        Output sample times (s).
    index : ndarray of int, shape ``(m,)``
        Input sample each output sample is taken at.
    carrier_frequency : float
        Excitation frequency (Hz), from the slope of its unwrapped phase.
    phase_shift : float
        Carrier phase shift ``phi`` of the windings relative to the excitation (rad), in
        ``(-pi/2, pi/2]`` (a shift by ``pi`` is a sign of both channels, a half-turn of the
        angle, and is not observable).
    quadrature_rms : float
        rms of the demodulated component in quadrature to the carrier after the shift,
        relative to the rms of the in-phase one: 0 for an ideal resolver; a large value means
        the two windings have different phase shifts or the excitation is not the carrier.
    cutoff : float
        Cut-off of the low-pass filter (Hz).
    filter : str
        The filter, stated in words.
    """

    sin: FloatArray
    cos: FloatArray
    time: FloatArray
    index: NDArray[np.int64]
    carrier_frequency: float
    phase_shift: float
    quadrature_rms: float
    cutoff: float
    filter: str


def demodulate(
    sin: ArrayLike,
    cos: ArrayLike,
    excitation: ArrayLike,
    *,
    sample_rate: float,
    cutoff: float | None = None,
    order: int = 4,
    decimate: int | None = None,
) -> Demodulation:
    """Synchronous demodulation of a resolver's windings with its excitation.

    Parameters
    ----------
    sin, cos : array_like, shape ``(n,)``
        The modulated windings.
    excitation : array_like, shape ``(n,)``
        The excitation (carrier) signal, any amplitude and offset.
    sample_rate : float
        Samples per second.
    cutoff : float, optional
        Low-pass cut-off (Hz); default a quarter of the carrier frequency.
    order : int
        Butterworth order (applied forwards and backwards: zero phase, twice the order).
    decimate : int, optional
        Keep every ``decimate``-th sample; default ``round(sample_rate / (2 cutoff))``, the
        filter's Nyquist rate, so that the output noise is close to white and the standard
        errors of the fits that read it hold (a denser output has correlated noise).

    Returns
    -------
    Demodulation

    Notes
    -----
    The excitation's unit phasor ``p(t) = e_a(t) / |e_a(t)|`` (``e_a`` the analytic signal of
    the mean-removed excitation, by the FFT Hilbert transform) is ``e^{i w t}``.  Each
    winding ``u`` gives ``z(t) = 2 LP[u(t) conj(p(t))] = k S(theta) e^{i phi}``, with ``LP``
    the zero-phase Butterworth low-pass (``scipy.signal.sosfiltfilt``); the ``2 w`` product
    is rejected by the filter.  ``z`` of both windings lies on the line ``e^{i phi}``
    (``S`` and ``C`` change sign), so ``phi = arg(sum z^2) / 2`` and the baseband is
    ``Re(z e^{-i phi})``.  The samples within ``6 / cutoff`` seconds of either end, where the
    Hilbert transform and the filter ring, are dropped.  The carrier frequency is the
    least-squares slope of ``unwrap(arg p)``.
    """
    s = as_signal("sin", sin)
    c = as_signal("cos", cos)
    e = as_signal("excitation", excitation)
    if not (s.size == c.size == e.size):
        raise InputError(f"sin, cos and excitation must have equal lengths, got {s.size}, "
                         f"{c.size}, {e.size}")
    if not (isinstance(sample_rate, int | float) and math.isfinite(sample_rate)
            and sample_rate > 0):
        raise InputError(f"sample_rate must be a positive finite number, got {sample_rate!r}")
    if isinstance(order, bool) or not isinstance(order, int) or not 1 <= order <= 10:
        raise InputError(f"order must be an integer 1..10, got {order!r}")
    if s.size < 64:
        raise InputError(f"a resolver recording needs at least 64 samples, got {s.size}")
    centred = e - e.mean()
    if not np.any(centred):
        raise InputError("excitation is constant; it must be the carrier")
    analytic = signal.hilbert(centred)
    magnitude = np.abs(analytic)
    if np.min(magnitude) <= 1e-12 * np.max(magnitude):
        raise InputError("excitation has no carrier at some samples (its envelope is zero)")
    phasor = analytic / magnitude
    t = np.arange(s.size) / float(sample_rate)
    phase = np.unwrap(np.angle(phasor))
    carrier = float(np.polyfit(t, phase, 1)[0]) / (2 * math.pi)
    if not carrier > 0:
        raise InputError("excitation does not turn; it must be a carrier oscillation")
    per_period = float(sample_rate) / carrier
    if per_period < 4:
        raise InputError(f"the carrier ({carrier:.4g} Hz) is sampled {per_period:.2f} times per "
                         "period; synchronous demodulation needs at least 4 (10-20 is usual)")
    if cutoff is None:
        cutoff = carrier / 4.0
    if not (isinstance(cutoff, int | float) and 0 < cutoff < min(carrier, sample_rate / 2)):
        raise InputError(f"cutoff must be between 0 and the carrier frequency "
                         f"({carrier:.4g} Hz), got {cutoff!r}")
    if decimate is None:
        decimate = max(1, round(sample_rate / (2.0 * cutoff)))
    if isinstance(decimate, bool) or not isinstance(decimate, int) or decimate < 1:
        raise InputError(f"decimate must be an integer >= 1, got {decimate!r}")
    sos = signal.butter(order, cutoff, btype="low", fs=float(sample_rate), output="sos")
    z = [2.0 * (signal.sosfiltfilt(sos, u * phasor.real) - 1j * signal.sosfiltfilt(
        sos, u * phasor.imag)) for u in (s, c)]
    edge = math.ceil(6.0 / cutoff * sample_rate)
    if s.size <= 2 * edge + 16 * decimate:
        raise InputError(f"{s.size} samples are too few: {edge} are dropped at each end "
                         "(6 / cutoff), and the rest must hold at least 16 output samples")
    keep = np.arange(edge, s.size - edge, decimate)
    zs, zc = z[0][keep], z[1][keep]
    total = np.sum(zs * zs) + np.sum(zc * zc)
    shift = 0.5 * float(np.angle(total))
    rotate = np.exp(-1j * shift)
    inphase = np.concatenate([(zs * rotate).real, (zc * rotate).real])
    quadrature = np.concatenate([(zs * rotate).imag, (zc * rotate).imag])
    return Demodulation(
        sin=np.ascontiguousarray((zs * rotate).real),
        cos=np.ascontiguousarray((zc * rotate).real),
        time=t[keep],
        index=keep.astype(np.int64),
        carrier_frequency=carrier,
        phase_shift=shift,
        quadrature_rms=float(np.sqrt(np.mean(quadrature**2) / np.mean(inphase**2))),
        cutoff=float(cutoff),
        filter=(f"Butterworth low-pass, order {order}, cut-off {cutoff:.4g} Hz, forwards and "
                "backwards (zero phase); the excitation's Hilbert phasor as the carrier"),
    )
