"""Harmonic spectra of the angle error in the sine convention of the paper's eq. (7).

Convention (used everywhere in quaderr)::

    eps(theta) = dc + sum_{n>=1} amplitude[n-1] * sin(n theta + phase[n-1])

with ``amplitude >= 0`` and ``phase`` in ``(-pi, pi]``, all in radians.  The complex harmonic is
``H_n = amplitude e^{i phase}``.  If ``X_n = (1/2 pi) int eps e^{-i n theta} d theta`` then
``H_n = 2i X_n`` and ``dc = X_0`` (theory.md section 0).  For ``N`` uniform samples the discrete
estimate is ``X = numpy.fft.fft(samples) / N`` (forward transform, normalised by ``1/N``).
"""

from __future__ import annotations

import numbers
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from quaderr._errors import InputError
from quaderr.model.distortion import Distortion, _check_theta
from quaderr.model.theory import exact_harmonics

__all__ = ["Spectrum", "error_spectrum", "spectrum_of"]

FloatArray = NDArray[np.float64]
ComplexArray = NDArray[np.complex128]

#: Amplitudes below this (radians) have no meaningful phase; their phase is reported as 0.
#: The error is an angle, so an absolute floor is the relative one: ``H_n`` is computed from
#: O(1) weights with an absolute rounding of a few ``EPS`` (2.2e-16), and 1e-15 is about 5 EPS.
#: An amplitude above it keeps its phase: ``H_2 = -y^2/2`` of a Sin offset ``y = 1e-7`` is
#: 5e-15 rad with phase pi (tests/test_edges.py::test_tiny_harmonic_keeps_its_phase).
PHASE_FLOOR = 1e-15


def _check_count(name: str, value: object, minimum: int = 0) -> int:
    if isinstance(value, bool | np.bool_) or not isinstance(value, numbers.Integral):
        raise TypeError(f"{name} must be an integer >= {minimum}, got {value!r}")
    if int(value) < minimum:
        raise InputError(f"{name} must be an integer >= {minimum}, got {value!r}")
    return int(value)


def _polar(harmonics: ComplexArray) -> tuple[FloatArray, FloatArray]:
    amplitude = np.abs(harmonics)
    phase = np.angle(harmonics)
    phase = np.where(phase <= -np.pi, np.pi, phase)
    phase = np.where(amplitude < PHASE_FLOOR, 0.0, phase)
    return amplitude, phase


@dataclass(frozen=True)
class Spectrum:
    """DC and harmonics of an angle error, sine convention (radians).

    Attributes
    ----------
    dc : ndarray, shape ``(...)``
        Mean of the error, ``C0``.
    amplitude : ndarray, shape ``(..., n)``
        ``C_n >= 0`` for ``n = 1..n_harmonics``.
    phase : ndarray, shape ``(..., n)``
        ``phi_n`` in ``(-pi, pi]``; 0 where ``C_n < PHASE_FLOOR``.
    """

    dc: FloatArray
    amplitude: FloatArray
    phase: FloatArray

    @classmethod
    def from_complex(cls, dc: ArrayLike, harmonics: ArrayLike) -> Spectrum:
        """Build from the DC and complex harmonics ``H_n = C_n e^{i phi_n}``."""
        amplitude, phase = _polar(np.asarray(harmonics, dtype=np.complex128))
        return cls(dc=np.asarray(dc, dtype=np.float64), amplitude=amplitude, phase=phase)

    @property
    def n_harmonics(self) -> int:
        """Number of harmonics held."""
        return int(self.amplitude.shape[-1])

    @property
    def harmonics(self) -> ComplexArray:
        """Complex harmonics ``H_n = C_n e^{i phi_n}``, shape ``(..., n)``."""
        return self.amplitude * np.exp(1j * self.phase)

    @property
    def orders(self) -> NDArray[np.int64]:
        """The harmonic orders ``1..n``."""
        return np.arange(1, self.n_harmonics + 1)

    def evaluate(self, theta: ArrayLike) -> FloatArray:
        """Sum the truncated series at ``theta`` (radians).

        Samples lie on the last axis of ``theta``; the spectrum's leading shape broadcasts
        against theta's leading axes, as for :meth:`Distortion.signals`.

        Notes
        -----
        ``dc + sum_n C_n sin(n theta + phi_n)``.
        """
        angles = _check_theta(theta)
        expand = (..., None) if angles.ndim else (...,)
        total = np.asarray(self.dc)[expand] + np.zeros_like(angles)
        for n in range(1, self.n_harmonics + 1):
            total = total + self.amplitude[..., n - 1][expand] * np.sin(
                n * angles + self.phase[..., n - 1][expand]
            )
        return np.asarray(total, dtype=np.float64)

    def __getitem__(self, index: Any) -> Spectrum:
        """Select members of a batch."""
        return Spectrum(
            dc=np.asarray(self.dc[index]),
            amplitude=self.amplitude[index],
            phase=self.phase[index],
        )


def spectrum_of(samples: ArrayLike, n_harmonics: int) -> Spectrum:
    """Spectrum of samples taken uniformly over exactly one period (no duplicated endpoint).

    Parameters
    ----------
    samples : array_like, shape ``(..., N)``
        ``samples[..., k]`` is the value at ``theta_k = 2 pi k / N``.
    n_harmonics : int
        Number of harmonics; must satisfy ``n_harmonics < N / 2`` (the Nyquist bin cannot be
        split into sine and cosine parts).

    Returns
    -------
    Spectrum

    Notes
    -----
    ``X = fft(samples) / N``; ``dc = Re X_0``; ``H_n = 2i X_n``.  Exact for trigonometric
    polynomials of degree ``< N/2``; otherwise aliased (a jump makes the error ``O(1/N)``).
    """
    count = _check_count("n_harmonics", n_harmonics)
    values = np.asarray(samples)
    if values.dtype.kind not in "iuf":
        raise TypeError(f"samples must be real numbers, got dtype {values.dtype}")
    values = values.astype(np.float64, copy=False)
    if values.ndim == 0 or values.shape[-1] < 1:
        raise InputError(
            f"samples must have at least one sample on the last axis, got shape {values.shape}"
        )
    if not np.all(np.isfinite(values)):
        raise InputError("samples must be finite, got nan or inf")
    size = values.shape[-1]
    if 2 * count >= size:
        raise InputError(
            f"n_harmonics must be < N/2 = {size / 2:g} for N = {size} samples, got {count}"
        )
    x = np.fft.rfft(values, axis=-1) / size
    return Spectrum.from_complex(x[..., 0].real, 2j * x[..., 1 : count + 1])


def error_spectrum(d: Distortion, n_harmonics: int = 15) -> Spectrum:
    """The exact spectrum of the wrapped angle error (theory.md 3.4).

    Parameters
    ----------
    d : Distortion
        A distortion or a batch of them.
    n_harmonics : int
        Number of harmonics ``n = 1..n_harmonics``.

    Returns
    -------
    Spectrum
        ``dc`` of shape ``batch_shape``, ``amplitude`` and ``phase`` of shape
        ``(*batch_shape, n_harmonics)``.

    Notes
    -----
    ``C_n e^{i phi_n} = (1/n) [sum_{|r|<=1} conj(r)^n - sum_{|r|>1} r^{-n}
    + sum_j (J_j/pi) e^{-i n theta_j}]`` with the roots ``r`` of ``u^K z(u)`` and the jumps
    ``J_j`` of the wrapped error at ``theta_j``.  The DC follows the general rule of
    docs/theory.md 3.4.  Where rounding makes the jump positions uncertain beyond 1e-9 deg
    (a crossing next to a tangency, docs/theory.md 6.5) a QuaderrWarning states the bound.
    Members next to a cusp of the curve, where the rounding of the coefficients alone moves
    the float64 spectrum beyond 1e-9 deg, are recomputed from their parameters at 40 digits
    (docs/theory.md 6.9); only a curve within about 1e-38 of the origin still warns.
    Correct in every winding class, input harmonics included.
    """
    if not isinstance(d, Distortion):
        raise TypeError(f"d must be a Distortion, got {type(d).__name__}")
    count = _check_count("n_harmonics", n_harmonics)
    dc, harmonics = exact_harmonics(d, count)
    return Spectrum.from_complex(dc, harmonics)
