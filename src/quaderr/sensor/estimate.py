"""Estimating a :class:`~quaderr.Distortion` from recorded signals, with uncertainties.

Three estimators, from the least to the most information:

* :func:`fit_ellipse` -- signals only (Lissajous figure): offsets, amplitudes and the phase
  difference, by a Taubin algebraic fit on centred and scaled data refined by Gauss-Newton on
  the orthogonal (geometric) distances.
* :func:`fit_harmonic` -- signals and a reference angle: a linear least-squares Fourier model
  per channel (offset plus harmonics 1..K, K chosen by BIC), the counting direction and the
  zero offset of the reference; gives the full Distortion, input harmonics included.
* :func:`fit_error` -- the angle error and a reference only (no signals): nonlinear least
  squares of the exact error model (:func:`quaderr.exact_error`), started from the first-order
  laws.

Every estimator returns a frozen result holding the estimated Distortion, standard errors and
covariance (named parameters), the inferred noise level, the residuals and any warnings.

For recordings too large for memory, :func:`fit_harmonic_chunks` (one pass over an iterable of
chunks) and :func:`fit_ellipse_chunks` (a few passes, each over a fresh iterable) give the same
fits from the same sums in bounded memory; only the per-sample residuals are not kept.  The
module imports only numpy and scipy (and the package's own model).

Conventions
-----------
Angles are radians.  The estimated Distortion has ``common_cos = common_sin = 0``: the common
signals of eqs. (3)-(4) add to the fundamentals exactly like amplitude and phase changes, so no
recording can tell them apart from those.  The common phase (the zero of the angle) is fixed by
the *zero-mean normalisation* ``arg gamma_1 = 0`` (``gamma_1`` the coefficient of
``e^{i theta}`` in ``Cos + i Sin``, see :meth:`quaderr.Distortion.laurent_coefficients`); for
a sensor whose origin lies inside its Lissajous figure this makes the DC of the angle error
``arg gamma_1 = 0`` exactly without input harmonics (theory.md 3.4), and close to zero with
them.  Covariance matrices are over ``parameter_names`` and are singular by one rank where the
normalisation ties two phases together; that is intended.
"""

from __future__ import annotations

import dataclasses
import math
import warnings
from collections.abc import Callable, Iterable, Iterator, Mapping
from dataclasses import dataclass, field
from typing import Literal

import numpy as np
import scipy.linalg
import scipy.optimize
from numpy.typing import ArrayLike, NDArray

from quaderr._warnings import QuaderrWarning
from quaderr.model.distortion import Distortion
from quaderr.model.error import exact_error, wrap

__all__ = [
    "EllipseFit",
    "ErrorFit",
    "HarmonicFit",
    "arc_coverage",
    "distortion_from_laurent",
    "fit_ellipse",
    "fit_ellipse_chunks",
    "fit_error",
    "fit_harmonic",
    "fit_harmonic_chunks",
    "parameter_vector",
]

FloatArray = NDArray[np.float64]
ComplexArray = NDArray[np.complex128]

_CHUNK = 1 << 16
_MAX_HARMONICS = 15
#: A largest gap in angle coverage above this (and above 3 sample spacings) warns "partial arc".
_PARTIAL_GAP = math.radians(10.0)


# =========================================================================== shared helpers
def _as_signal(name: str, value: ArrayLike) -> FloatArray:
    array = np.asarray(value)
    if array.dtype.kind not in "iuf":
        raise TypeError(f"{name} must be real numbers, got dtype {array.dtype}")
    if array.ndim != 1:
        raise ValueError(f"{name} must be one-dimensional (n_samples,), got shape {array.shape}")
    array = array.astype(np.float64, copy=False)
    if not np.all(np.isfinite(array)):
        index = int(np.flatnonzero(~np.isfinite(array))[0])
        raise ValueError(f"{name} must be finite, got {array[index]!r} at sample {index}")
    return array


def _check_lengths(**arrays: FloatArray) -> int:
    sizes = {name: a.size for name, a in arrays.items()}
    if len(set(sizes.values())) != 1:
        raise ValueError(f"the signals must have equal lengths, got {sizes}")
    n = next(iter(sizes.values()))
    if n < 16:
        raise ValueError(f"at least 16 samples are needed, got {n}")
    return n


_ARC_BINS = 3600  # 0.1 deg bins for the coverage of a turn


def _angle_histogram(angles: FloatArray) -> NDArray[np.int64]:
    """Counts of ``angles`` (radians, any range) in the 3600 bins of 0.1 deg of a turn."""
    index = np.floor(np.mod(angles, 2 * np.pi) * (_ARC_BINS / (2 * np.pi))).astype(np.int64)
    np.clip(index, 0, _ARC_BINS - 1, out=index)
    return np.bincount(index, minlength=_ARC_BINS)


def _coverage(histogram: NDArray[np.int64]) -> tuple[float, float]:
    """``(covered, gap)`` of a histogram of :func:`_angle_histogram` (see arc_coverage)."""
    filled = histogram > 0
    if filled.all():
        return 2 * np.pi, 0.0
    # longest circular run of empty bins
    doubled = np.concatenate([filled, filled])
    positions = np.flatnonzero(doubled)
    runs = np.diff(positions) - 1
    gap_bins = int(runs.max()) if runs.size else _ARC_BINS
    gap_bins = min(gap_bins, _ARC_BINS)
    gap = gap_bins * 2 * np.pi / _ARC_BINS
    return 2 * np.pi - gap, gap


def arc_coverage(angles: ArrayLike) -> tuple[float, float]:
    """Covered arc and largest uncovered gap of a set of angles (radians), from 0.1 deg bins.

    Returns
    -------
    covered, gap : float
        ``covered = 2 pi - gap``; ``gap`` is the longest circular run of empty bins.
    """
    return _coverage(_angle_histogram(np.asarray(angles, dtype=np.float64)))


def _partial_arc_warning(
    histogram: NDArray[np.int64], n: int, what: str
) -> tuple[float, str | None]:
    covered, gap = _coverage(histogram)
    threshold = max(_PARTIAL_GAP, 3 * 2 * np.pi / n)
    if gap > threshold:
        return covered, (
            f"{what} covers only {math.degrees(covered):.1f} deg of a turn (largest gap "
            f"{math.degrees(gap):.1f} deg); parameters that need the missing arc are poorly "
            "determined"
        )
    return covered, None


def _emit(messages: list[str]) -> tuple[str, ...]:
    for message in messages:
        warnings.warn(message, QuaderrWarning, stacklevel=3)
    return tuple(messages)


def _phase_diff(a: FloatArray, b: FloatArray, is_phase: NDArray[np.bool_]) -> FloatArray:
    diff = a - b
    diff[is_phase] = wrap(diff[is_phase])
    return diff


def _propagate(
    func: Callable[[FloatArray], FloatArray],
    x: FloatArray,
    cov: FloatArray,
    is_phase: NDArray[np.bool_],
) -> tuple[FloatArray, FloatArray]:
    """Value and covariance of ``func(x)`` by the delta method (central differences).

    ``is_phase`` marks outputs that are angles (differences are wrapped).
    """
    y0 = func(x)
    jac = np.empty((y0.size, x.size))
    scale = max(float(np.max(np.abs(x))), 1e-300)
    for j in range(x.size):
        h = 1e-7 * max(scale, abs(float(x[j])))
        xp = x.copy()
        xm = x.copy()
        xp[j] += h
        xm[j] -= h
        jac[:, j] = _phase_diff(func(xp), func(xm), is_phase) / (2 * h)
    return y0, jac @ cov @ jac.T


def _stderr(names: tuple[str, ...], cov: FloatArray) -> dict[str, float]:
    var = np.clip(np.diag(cov), 0.0, None)
    return {name: float(math.sqrt(v)) for name, v in zip(names, var, strict=True)}


def _ratio_and_difference_stderr(
    to_values: Callable[[FloatArray], FloatArray], x0: FloatArray, cov: FloatArray
) -> dict[str, float]:
    """Standard errors of ``B1/A1`` and ``wrap(phi_s - phi_c)`` (delta method).

    ``to_values`` maps the fitted parameters to Distortion values that begin with
    ``(A0, B0, A1, B1, phi_c, phi_s)``.
    """

    def derived(x: FloatArray) -> FloatArray:
        v = to_values(x)
        return np.array([v[3] / v[2], wrap(v[5] - v[4])])

    _, cov_d = _propagate(derived, x0, cov, np.array([False, True]))
    return {
        "amplitude_ratio": float(math.sqrt(max(cov_d[0, 0], 0.0))),
        "phase_difference": float(math.sqrt(max(cov_d[1, 1], 0.0))),
    }


def distortion_from_laurent(gamma: Mapping[int, complex]) -> Distortion:
    """The Distortion with Laurent coefficients ``{k: gamma_k}``; see Distortion.from_laurent."""
    return Distortion.from_laurent(gamma)


def _names_for(orders: list[int]) -> tuple[list[str], list[bool]]:
    names = ["cos_offset", "sin_offset", "cos_amplitude", "sin_amplitude", "cos_phase",
             "sin_phase"]
    phase = [False, False, False, False, True, True]
    for k in orders:
        for channel in ("cos", "sin"):
            names += [f"{channel}_harmonic_{k}_amplitude", f"{channel}_harmonic_{k}_phase"]
            phase += [False, True]
    return names, phase


def parameter_vector(d: Distortion) -> tuple[tuple[str, ...], FloatArray]:
    """Named scalar parameters of a single Distortion, in the estimators' order.

    The order is ``cos_offset, sin_offset, cos_amplitude, sin_amplitude, cos_phase,
    sin_phase``, then for each input-harmonic order ``k`` present in either channel
    ``cos_harmonic_k_amplitude, cos_harmonic_k_phase, sin_harmonic_k_amplitude,
    sin_harmonic_k_phase``.  The common signals are not included.
    """
    if d.batch_shape:
        raise ValueError(f"d must be a single Distortion, got batch shape {d.batch_shape}")
    orders = sorted(set(d.cos_harmonics) | set(d.sin_harmonics))
    names, _ = _names_for(orders)
    values = [d.cos_offset, d.sin_offset, d.cos_amplitude, d.sin_amplitude, d.cos_phase,
              d.sin_phase]
    for k in orders:
        values += [*d.cos_harmonics.get(k, (0.0, 0.0)), *d.sin_harmonics.get(k, (0.0, 0.0))]
    return tuple(names), np.array([float(v) for v in values])


def _dist_vector(d: Distortion, orders: list[int]) -> FloatArray:
    values = [d.cos_offset, d.sin_offset, d.cos_amplitude, d.sin_amplitude, d.cos_phase,
              d.sin_phase]
    for k in orders:
        values += [*d.cos_harmonics.get(k, (0.0, 0.0)), *d.sin_harmonics.get(k, (0.0, 0.0))]
    return np.array([float(v) for v in values])


# =========================================================================== results
@dataclass(frozen=True, eq=False)
class _FitResult:
    distortion: Distortion
    stderr: Mapping[str, float]
    covariance: FloatArray
    parameter_names: tuple[str, ...]
    noise_rms: float
    residuals: FloatArray
    warnings: tuple[str, ...]
    undetermined: tuple[str, ...]

    def parameter(self, name: str) -> float:
        """Value of a named parameter (a Distortion field or a derived quantity)."""
        values = self.values()
        if name not in values:
            raise KeyError(f"unknown parameter {name!r}; known: {sorted(values)}")
        return values[name]

    def values(self) -> dict[str, float]:
        """All named parameter values (those with a standard error)."""
        names, vector = parameter_vector(self.distortion)
        out = dict(zip(names, (float(v) for v in vector), strict=True))
        d = self.distortion
        out["amplitude_ratio"] = float(d.sin_amplitude) / float(d.cos_amplitude)
        out["phase_difference"] = float(wrap(float(d.sin_phase) - float(d.cos_phase)))
        out.update(self._extra_values())
        return out

    def _extra_values(self) -> dict[str, float]:
        return {}


@dataclass(frozen=True, eq=False)
class EllipseFit(_FitResult):
    """Result of :func:`fit_ellipse`.

    Attributes
    ----------
    distortion : Distortion
        Offsets, amplitudes (recording units) and phases, with ``common_cos = common_sin = 0``,
        no input harmonics and the zero-mean normalisation ``arg gamma_1 = 0``.
    stderr : dict
        Standard errors of ``parameter_names`` and of the derived ``amplitude_ratio``
        (``B1/A1``) and ``phase_difference`` (``phi_s - phi_c``).
    covariance : ndarray, shape ``(6, 6)``
        Over ``parameter_names`` (rank 5: the phases are tied by the normalisation).
    parameter_names : tuple of str
        ``cos_offset, sin_offset, cos_amplitude, sin_amplitude, cos_phase, sin_phase``.
    noise_rms : float
        Noise per channel (recording units), from the orthogonal residuals with ``N - 5``
        degrees of freedom; the noise normal to the ellipse.
    residuals : ndarray, shape ``(n,)``
        Signed orthogonal distances of the samples from the fitted ellipse; empty, ``(0,)``,
        from :func:`fit_ellipse_chunks` (not kept in streaming mode).
    warnings : tuple of str
        Warnings raised during the fit (also emitted as QuaderrWarning).
    arc_coverage : float
        Arc of the ellipse covered by the samples (radians, ``2 pi`` for a full turn).
    undetermined : tuple of str
        What signals alone cannot determine.
    iterations : int
        Gauss-Newton iterations used.
    """

    arc_coverage: float = 2 * math.pi
    iterations: int = 0

    @property
    def angle_noise_rms(self) -> float:
        """Angle noise (rad rms): the per-channel noise over the mean amplitude."""
        d = self.distortion
        return self.noise_rms / (0.5 * (float(d.cos_amplitude) + float(d.sin_amplitude)))


@dataclass(frozen=True, eq=False)
class HarmonicFit(_FitResult):
    """Result of :func:`fit_harmonic`.

    Attributes
    ----------
    distortion : Distortion
        The full estimated distortion with input harmonics ``2..harmonics`` in both channels,
        ``common_cos = common_sin = 0`` and ``arg gamma_1 = 0``.
    stderr, covariance, parameter_names
        As for :class:`EllipseFit`, with the harmonic parameters
        (``cos_harmonic_k_amplitude`` ...) and ``reference_offset`` added; the covariance has
        rank one less than its size (the normalisation ties ``reference_offset`` to the phases).
    noise_rms : float
        Per-channel noise, ``sqrt((s_sin^2 + s_cos^2)/2)``, each from its channel's residuals
        with ``N - (2K + 1)`` degrees of freedom.
    noise_rms_sin, noise_rms_cos : float
        The two channels' noise.
    residuals : ndarray, shape ``(2, n)``
        Row 0: Sin minus its model, row 1: Cos minus its model; empty, ``(2, 0)``, from
        :func:`fit_harmonic_chunks` (not kept in streaming mode).
    harmonics : int
        Number of signal harmonics ``K`` in the model.
    direction : int
        ``+1`` when ``atan2(Sin, Cos)`` increases with the reference, ``-1`` when it decreases.
    reference_offset : float
        Radians; the true angle is ``theta = direction * reference + reference_offset``.
    criterion : str
        How ``K`` was chosen.
    arc_coverage : float
        Covered arc of the reference (radians).
    bic : dict
        ``{K: BIC}`` for every candidate ``K`` (auto mode only).
    """

    harmonics: int = 1
    direction: int = 1
    reference_offset: float = 0.0
    criterion: str = ""
    noise_rms_sin: float = 0.0
    noise_rms_cos: float = 0.0
    arc_coverage: float = 2 * math.pi
    bic: Mapping[int, float] = field(default_factory=dict)

    @property
    def angle_noise_rms(self) -> float:
        """Angle noise (rad rms): per-channel noise over the mean amplitude."""
        d = self.distortion
        return self.noise_rms / (0.5 * (float(d.cos_amplitude) + float(d.sin_amplitude)))

    def true_angle(self, reference: ArrayLike) -> FloatArray:
        """The true angle ``direction * reference + reference_offset`` (radians)."""
        return self.direction * np.asarray(reference, dtype=np.float64) + self.reference_offset

    def _extra_values(self) -> dict[str, float]:
        return {"reference_offset": self.reference_offset}


@dataclass(frozen=True, eq=False)
class ErrorFit(_FitResult):
    """Result of :func:`fit_error`.

    Attributes
    ----------
    distortion : Distortion
        The identifiable part: ``cos_amplitude`` fixed to 1 (the absolute scale is invisible in
        an angle error), ``arg gamma_1 = 0``, and each error harmonic ``n`` explained by the
        lowest-order cause (``n = 1`` offsets, ``n = 2`` amplitude and phase mismatch,
        ``n >= 3`` an input harmonic of order ``n - 1`` turning against the field); see
        ``confounded``.
    stderr, covariance, parameter_names
        Over the Distortion parameters actually fitted plus ``reference_offset``.
    noise_rms : float
        Angle noise (rad rms) from the residuals with ``N - p`` degrees of freedom.
    residuals : ndarray, shape ``(n,)``
        Measured minus modelled error (radians, wrapped).
    harmonics : int
        Number of error harmonics modelled.
    reference_offset : float
        Radians; the true angle is ``reference + reference_offset``.
    confounded : tuple of str
        Causes that produce the same error to first order, one line per error harmonic.
    criterion : str
        How ``harmonics`` was chosen.
    """

    harmonics: int = 2
    reference_offset: float = 0.0
    confounded: tuple[str, ...] = ()
    criterion: str = ""
    nfev: int = 0

    @property
    def angle_noise_rms(self) -> float:
        """Angle noise (rad rms); the same as ``noise_rms`` here."""
        return self.noise_rms

    def _extra_values(self) -> dict[str, float]:
        return {"reference_offset": self.reference_offset}


# =========================================================================== ellipse fit
def _taubin_moments(
    u: FloatArray, v: FloatArray, buffer: FloatArray | None = None
) -> FloatArray:
    """The 15 power sums of centred data that :func:`_taubin_conic` needs (additive).

    ``(sum u^4, u^3 v, u^2 v^2, u v^3, v^4, u^3, u^2 v, u v^2, v^3, u^2, uv, v^2, u, v, n)``,
    by dot products over blocks (products held in ``buffer``, shape ``(3, m)``, when given);
    sums of several chunks add up.
    """
    sums = np.zeros(15)
    dot = np.dot
    block = _CHUNK if buffer is None else buffer.shape[1]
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


#: Powers ``a + b`` of the 15 moments of :func:`_taubin_moments` (``sum u^a v^b``).
_MOMENT_DEGREES = np.array([4, 4, 4, 4, 4, 3, 3, 3, 3, 2, 2, 2, 1, 1, 0])


def _taubin_conic(sums: FloatArray) -> FloatArray:
    """Taubin fit of ``a u^2 + b uv + c v^2 + d u + e v + f = 0`` from :func:`_taubin_moments`.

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
        raise ValueError("ellipse fit failed: the Taubin eigenproblem has no admissible solution")
    best = int(np.flatnonzero(ok)[np.argmin(lam[ok])])
    return np.asarray(vectors[:, best].real, dtype=np.float64)


def _conic_to_parametric(theta: FloatArray) -> tuple[float, float, float, float, float]:
    """Parametric form ``(u0, v0, A1, B1, delta)`` of a conic.

    ``u = u0 + A1 cos(t - delta/2)``, ``v = v0 + B1 sin(t + delta/2)``; raises ValueError when
    the conic is no proper ellipse.
    """
    a, b, c, d, e, f = theta
    disc = b * b - 4 * a * c
    if not disc < 0:
        raise ValueError(
            "degenerate ellipse: the best-fitting conic is not an ellipse (a line, a parabola "
            "or a hyperbola); the two channels are not in quadrature or do not vary"
        )
    centre = np.linalg.solve(np.array([[2 * a, b], [b, 2 * c]]), -np.array([d, e]))
    u0, v0 = float(centre[0]), float(centre[1])
    f0 = a * u0 * u0 + b * u0 * v0 + c * v0 * v0 + d * u0 + e * v0 + f
    if f0 == 0 or not (a / -f0 > 0):
        raise ValueError("degenerate ellipse: the fitted conic is a point or imaginary")
    q11, q12, q22 = a / -f0, 0.5 * b / -f0, c / -f0
    sin_delta = -q12 / math.sqrt(q11 * q22)
    if abs(sin_delta) > 0.9999:
        raise ValueError(
            "degenerate ellipse: the channels are almost in phase (phase difference within "
            f"{math.degrees(math.acos(min(abs(sin_delta), 1.0))):.2f} deg of +-90 deg)"
        )
    cos_delta = math.sqrt(1 - sin_delta * sin_delta)
    a1 = 1 / (math.sqrt(q11) * cos_delta)
    b1 = 1 / (math.sqrt(q22) * cos_delta)
    return u0, v0, a1, b1, math.asin(sin_delta)


def _ellipse_pass(
    chunks: Iterable[tuple[FloatArray, FloatArray]],
    n: int,
    p: FloatArray,
    residuals: FloatArray | None,
    newton_steps: int = 0,
) -> tuple[FloatArray, FloatArray, float, NDArray[np.int64], int]:
    """One Gauss-Newton pass: feet of perpendiculars, ``J^T J``, ``J^T r``, ``sum r^2``.

    ``chunks`` yields ``(cos, sin)`` arrays (float64, ``n`` samples in all); the sums add up
    over them, so a recording of any size takes one pass in bounded memory.  The residuals are
    written into ``residuals`` (shape ``(n,)``) when it is given.

    The foot of sample ``i`` is held as the unit vector ``(cos a_i, sin a_i)``,
    ``a = t - delta/2``, so that no trigonometric function is evaluated per sample:
    ``x(a) = A1 cos a``, ``y(a) = B1 sin(a + delta)``.  It starts from the algebraic inverse
    ``cos a = X/A1``, ``sin a = (Y/B1 - cos a sin delta)/cos delta`` (normalised) and takes
    ``newton_steps`` Newton steps on ``f(a) = (x - X) x' + (y - Y) y'``, each applied as a
    rotation.  The default is none: the algebraic foot is within ``O(sigma)`` of the
    orthogonal one, so ``r = n . (X - x(a))`` differs from the orthogonal distance by
    ``O(kappa sigma^2)`` (about 1e-6 of the amplitude at 1e-3 noise, below the statistical
    error of every parameter even at 10^6 samples; ``benchmarks/bench_ellipse.py`` shows the
    same accuracy with and without the step) and ``dr/dp`` is unchanged to first order.
    The Jacobian columns are ``-n_x, -n_y, -n_x cos a, -n_y sin(a + delta)`` and
    ``-(n_x A1 sin a + n_y B1 cos(a + delta)) / 2`` with the unit normal ``n``; the 15 distinct
    entries of ``J^T J`` are accumulated by dot products over chunks held in one preallocated
    buffer.  Also returns the histogram (:func:`_angle_histogram`) of the foot angles ``t`` of
    every ``stride``-th sample (by global index; at least 65536 samples) and their number.
    """
    a0, b0, a1, b1, delta = (float(v) for v in p)
    sd, cd = math.sin(delta), math.cos(delta)
    acc = np.zeros(21)
    chunk = 1 << 14
    stride = max(1, n // 65536) if n > 4 * chunk else 1
    histogram = np.zeros(_ARC_BINS, dtype=np.int64)
    feet = np.empty(1 << 15)  # foot angles of every stride-th sample, binned when full
    filled = 0
    n_feet = 0
    buffer = np.empty((14, min(chunk, n)))
    dot = np.dot
    inv_a1, inv_b1, inv_cd = 1.0 / a1, 1.0 / b1, 1.0 / cd
    start = 0  # global index of the block's first sample
    for x, y, block_start, block_stop in _blocks(chunks, chunk):
        stop = start + (block_stop - block_start)
        size = stop - start
        dx, dy, ca, sa, t1, t2, cp, sp, nx, ny, r, j2, j3, j4 = (
            buffer[i, :size] for i in range(14)
        )
        np.subtract(x[block_start:block_stop], a0, out=dx)
        np.subtract(y[block_start:block_stop], b0, out=dy)
        np.multiply(dx, inv_a1, out=ca)
        np.multiply(dy, inv_b1, out=sa)
        np.multiply(ca, sd, out=t1)
        sa -= t1
        sa *= inv_cd
        for step in range(newton_steps + 1):
            np.multiply(ca, ca, out=t1)  # normalise (cos a, sin a)
            np.multiply(sa, sa, out=t2)
            t1 += t2
            np.sqrt(t1, out=t1)
            np.divide(1.0, t1, out=t1)
            ca *= t1
            sa *= t1
            np.multiply(ca, cd, out=cp)  # cos(a + delta)
            np.multiply(sa, sd, out=t1)
            cp -= t1
            np.multiply(sa, cd, out=sp)  # sin(a + delta)
            np.multiply(ca, sd, out=t1)
            sp += t1
            if step == newton_steps:
                break
            # Newton on f = ex xp + ey yp with ex = A1 ca - X, ey = B1 sp - Y,
            # xp = -A1 sa, yp = B1 cp; f' = xp^2 + yp^2 - ex A1 ca - ey B1 sp.
            np.multiply(ca, a1, out=nx)
            nx -= dx
            np.multiply(sp, b1, out=ny)
            ny -= dy
            np.multiply(nx, sa, out=t1)
            t1 *= -a1
            np.multiply(ny, cp, out=t2)
            t2 *= b1
            t1 += t2
            np.multiply(sa, sa, out=t2)
            t2 *= a1 * a1
            np.multiply(cp, cp, out=r)
            r *= b1 * b1
            t2 += r
            np.multiply(nx, ca, out=r)
            r *= a1
            t2 -= r
            np.multiply(ny, sp, out=r)
            r *= b1
            t2 -= r
            t1 /= t2  # the Newton step da, applied as a rotation to first order
            np.multiply(sa, t1, out=t2)
            np.multiply(ca, t1, out=r)
            ca += t2
            sa -= r
        np.multiply(cp, b1, out=nx)  # unit normal
        np.multiply(sa, a1, out=ny)
        np.multiply(nx, nx, out=t1)
        np.multiply(ny, ny, out=t2)
        t1 += t2
        np.sqrt(t1, out=t1)
        np.divide(1.0, t1, out=t1)
        nx *= t1
        ny *= t1
        np.multiply(ca, a1, out=t1)  # r = n . (X - x(a))
        np.subtract(dx, t1, out=t1)
        t1 *= nx
        np.multiply(sp, b1, out=t2)
        np.subtract(dy, t2, out=r)
        r *= ny
        r += t1
        np.multiply(nx, ca, out=j2)
        np.multiply(ny, sp, out=j3)
        np.multiply(nx, sa, out=j4)
        j4 *= a1
        np.multiply(ny, cp, out=t1)
        t1 *= b1
        j4 += t1
        j4 *= 0.5
        columns = (nx, ny, j2, j3, j4)  # minus the Jacobian columns
        products = [dot(columns[i], columns[j]) for i in range(5) for j in range(i, 5)]
        products += [-dot(c, r) for c in columns]
        products.append(dot(r, r))
        acc += products
        if residuals is not None:
            residuals[start:stop] = r
        # every `stride`-th foot angle is enough to find gaps of a few degrees
        first = (-start) % stride
        count = len(range(first, size, stride))
        if filled + count > feet.size:
            histogram += _angle_histogram(feet[:filled] + 0.5 * delta)
            filled = 0
        np.arctan2(sa[first::stride], ca[first::stride], out=feet[filled:filled + count])
        filled += count
        n_feet += count
        start = stop
    if start != n:
        raise ValueError(
            f"the chunks changed between passes: {start} samples, the first pass had {n}"
        )
    histogram += _angle_histogram(feet[:filled] + 0.5 * delta)
    jtj = np.empty((5, 5))
    upper = np.triu_indices(5)
    jtj[upper] = acc[:15]
    jtj.T[upper] = acc[:15]
    return jtj, acc[15:20].copy(), float(acc[20]), histogram, n_feet


def _blocks(
    chunks: Iterable[tuple[FloatArray, FloatArray]], size: int
) -> Iterator[tuple[FloatArray, FloatArray, int, int]]:
    """``(x, y, start, stop)`` blocks of at most ``size`` samples of each chunk in turn."""
    for x, y in chunks:
        for start in range(0, x.size, size):
            yield x, y, start, min(start + size, x.size)


def _ellipse_distortion(p: FloatArray) -> FloatArray:
    """``(A0, B0, A1, B1, delta)`` -> Distortion fields with ``arg gamma_1 = 0``."""
    a0, b0, a1, b1, delta = p
    sigma = -np.angle(a1 * np.exp(-0.5j * delta) + b1 * np.exp(0.5j * delta))
    return np.array([a0, b0, a1, b1, wrap(sigma - 0.5 * delta), wrap(sigma + 0.5 * delta)])


def _check_ellipse_options(max_iterations: int, foot_steps: int) -> None:
    if isinstance(max_iterations, bool) or not isinstance(max_iterations, int) or (
        max_iterations < 1
    ):
        raise ValueError(f"max_iterations must be an integer >= 1, got {max_iterations!r}")
    if isinstance(foot_steps, bool) or not isinstance(foot_steps, int) or foot_steps < 0:
        raise ValueError(f"foot_steps must be an integer >= 0, got {foot_steps!r}")


class _PairSource:
    """Passes over ``(sin, cos)`` chunks as float64 ``(cos, sin)`` pairs, checked on the first."""

    def __init__(
        self, make_chunks: Callable[[], Iterable[tuple[ArrayLike, ArrayLike]]], checked: bool
    ) -> None:
        if not callable(make_chunks):
            raise TypeError(
                "make_chunks must be a callable returning a fresh iterable of (sin, cos) "
                f"chunks, got {type(make_chunks).__name__}"
            )
        self._make = make_chunks
        self._checked = checked

    def __call__(self) -> Iterator[tuple[FloatArray, FloatArray]]:
        check = not self._checked
        self._checked = True
        for index, item in enumerate(self._make()):
            try:
                s, c = item
            except (TypeError, ValueError):
                raise TypeError(
                    f"chunk {index} must be a pair (sin, cos) of arrays, got "
                    f"{type(item).__name__}"
                ) from None
            if check:
                y = _as_signal(f"sin (chunk {index})", s)
                x = _as_signal(f"cos (chunk {index})", c)
                if x.size != y.size:
                    raise ValueError(
                        f"chunk {index}: sin and cos must have equal lengths, got {y.size} and "
                        f"{x.size}"
                    )
            else:
                y = np.asarray(s, dtype=np.float64)
                x = np.asarray(c, dtype=np.float64)
            yield x, y


def _centred_moments(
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
    buffer = np.empty((5, _CHUNK))
    for x, y in pairs:
        if x.size == 0:
            continue
        if n == 0:
            cx, cy = float(np.mean(x)), float(np.mean(y))
        for start in range(0, x.size, _CHUNK):
            stop = min(start + _CHUNK, x.size)
            u = buffer[3, : stop - start]
            v = buffer[4, : stop - start]
            np.subtract(x[start:stop], cx, out=u)
            np.subtract(y[start:stop], cy, out=v)
            moments += _taubin_moments(u, v, buffer[:3])
        n += x.size
    if n < 16:
        raise ValueError(f"at least 16 samples are needed, got {n}")
    mean_u, mean_v = moments[12] / n, moments[13] / n
    variance = moments[9] / n - mean_u**2 + moments[11] / n - mean_v**2
    radius = math.sqrt(max(variance, 0.0) / 2.0)
    scale = radius if radius > 0 else 1.0
    moments = moments / scale**_MOMENT_DEGREES
    return n, cx, cy, scale, radius, moments


def _fit_ellipse(
    pairs: Callable[[], Iterable[tuple[FloatArray, FloatArray]]],
    max_iterations: int,
    foot_steps: int,
    residuals: FloatArray | None,
) -> EllipseFit:
    """The ellipse fit over passes of ``pairs()``; warnings are listed, not yet emitted.

    Passes: centre, scale and Taubin moments, then one per Gauss-Newton iteration.
    """
    n, mx, my, scale, radius, moments = _centred_moments(pairs())
    if not radius > 1e-12 * max(1.0, abs(mx), abs(my)):
        raise ValueError("degenerate ellipse: the signals do not vary (all samples equal)")
    conic = _taubin_conic(moments)
    u0, v0, a1, b1, delta = _conic_to_parametric(conic)
    p = np.array([mx + scale * u0, my + scale * v0, scale * a1, scale * b1, delta])
    messages: list[str] = []
    converged = False
    iterations = 0
    jtj = np.eye(5)
    rss = 0.0
    histogram = np.zeros(_ARC_BINS, dtype=np.int64)
    n_feet = n
    for iterations in range(1, max_iterations + 1):  # noqa: B007
        jtj, jtr, rss, histogram, n_feet = _ellipse_pass(pairs(), n, p, residuals, foot_steps)
        try:
            step = scipy.linalg.solve(jtj, jtr, assume_a="pos")
        except (np.linalg.LinAlgError, ValueError):
            raise ValueError(
                "degenerate ellipse: the geometric refinement is singular"
            ) from None
        var = np.diag(np.linalg.pinv(jtj)) * rss / max(n - 5, 1)
        p = p - step
        # Gauss-Newton contracts by about noise/amplitude (~1e-3) per step on this problem
        # (the residual curvature term it neglects is of that relative size), so after a
        # step below one standard error p lies within ~1e-3 standard errors of the optimum.
        # The Taubin start is already first-order efficient, so one pass usually suffices.
        if np.all(np.abs(step) <= np.sqrt(np.maximum(var, 0.0)) + 1e-14 * (1 + np.abs(p))):
            converged = True
            break
    if not converged:
        messages.append(
            f"ellipse refinement did not converge in {max_iterations} Gauss-Newton iterations"
        )
    if not (p[2] > 0 and p[3] > 0 and abs(p[4]) < 0.5 * math.pi):
        raise ValueError("degenerate ellipse: the refined ellipse has collapsed")
    # residuals and J^T J are those of the last pass, within 1e-3 standard errors of p.
    sigma2 = rss / max(n - 5, 1)
    cov5 = np.asarray(np.linalg.pinv(jtj) * sigma2, dtype=np.float64)
    covered, message = _partial_arc_warning(histogram, n_feet, "the recording")
    if message:
        messages.append(message)
    cond = np.linalg.cond(jtj)
    if cond > 1e12:
        messages.append(f"the ellipse fit is ill-conditioned (condition number {cond:.2g})")
    names = ("cos_offset", "sin_offset", "cos_amplitude", "sin_amplitude", "cos_phase",
             "sin_phase")
    is_phase = np.array([False, False, False, False, True, True])
    values, cov = _propagate(_ellipse_distortion, p, cov5, is_phase)

    stderr = _stderr(names, cov)
    stderr.update(_ratio_and_difference_stderr(_ellipse_distortion, p, cov5))
    d = Distortion(
        cos_offset=float(values[0]), sin_offset=float(values[1]),
        cos_amplitude=float(values[2]), sin_amplitude=float(values[3]),
        cos_phase=float(values[4]), sin_phase=float(values[5]),
    )
    return EllipseFit(
        distortion=d,
        stderr=stderr,
        covariance=cov,
        parameter_names=names,
        noise_rms=float(math.sqrt(sigma2)),
        residuals=residuals if residuals is not None else np.empty(0),
        warnings=tuple(messages),
        undetermined=("common_phase", "absolute_scale", "common_cos", "common_sin",
                      "input_harmonics"),
        arc_coverage=float(covered),
        iterations=iterations,
    )


def fit_ellipse(
    sin: ArrayLike,
    cos: ArrayLike,
    *,
    max_iterations: int = 20,
    foot_steps: int = 0,
) -> EllipseFit:
    """Fit the Lissajous ellipse of a sin/cos recording (signals only, no reference).

    Parameters
    ----------
    sin, cos : array_like, shape ``(n,)``
        The two channels, ``n >= 16``.
    max_iterations : int
        Limit of Gauss-Newton iterations.
    foot_steps : int
        Newton steps that move each sample's foot from the algebraic inverse onto the exact
        orthogonal foot.  0 (the default) changes the residuals only by ``O(kappa sigma^2)``;
        see :func:`_ellipse_pass`.

    Returns
    -------
    EllipseFit

    Raises
    ------
    ValueError
        Bad input, or a degenerate ellipse (collinear or constant channels, channels in phase).

    Warns
    -----
    QuaderrWarning
        When the samples cover only part of the ellipse (the covered arc is reported), or when
        the Gauss-Newton refinement does not converge.

    Notes
    -----
    The model (Distortion with ``dc = ds = 0`` and no harmonics) is the ellipse::

        Cos = A0 + A1 cos(t + phi_c),   Sin = B0 + B1 sin(t + phi_s)

    with an unknown angle ``t`` per sample.  The data are centred on their mean and scaled by
    their rms radius; a Taubin fit (see :func:`_taubin_conic`) gives the conic, converted to
    ``(A0, B0, A1, B1, delta = phi_s - phi_c)`` via
    ``X^T Q X = 1``, ``Q = [[1/A1^2, -sin(delta)/(A1 B1)], [., 1/B1^2]] / cos^2(delta)``.
    Gauss-Newton then minimises the sum of squared orthogonal distances ``r_i``: each sample's
    foot ``t_i`` is found by Newton's method and ``dr_i/dp = -n_i . dx/dp`` at fixed ``t_i``
    (variable projection; ``dr/dt = 0`` at the foot).  The covariance is
    ``s^2 (J^T J)^{-1}`` with ``s^2 = sum r^2 / (N - 5)``, propagated to the Distortion fields.

    Signals alone cannot determine: the common phase (the zero of the angle; fixed here by
    ``arg gamma_1 = 0``), the absolute scale (the amplitudes are in recording units and the
    angle error depends only on ratios), the common signals ``Delta_c, Delta_s`` (they look
    like amplitude and phase changes) and the input harmonics (an ellipse has none).
    """
    y = _as_signal("sin", sin)
    x = _as_signal("cos", cos)
    n = _check_lengths(sin=y, cos=x)
    _check_ellipse_options(max_iterations, foot_steps)
    fit = _fit_ellipse(_PairSource(lambda: [(y, x)], checked=True), max_iterations, foot_steps,
                       np.empty(n))
    _emit(list(fit.warnings))
    return fit


def fit_ellipse_chunks(
    make_chunks: Callable[[], Iterable[tuple[ArrayLike, ArrayLike]]],
    *,
    max_iterations: int = 20,
    foot_steps: int = 0,
) -> EllipseFit:
    """:func:`fit_ellipse` over a recording held in chunks, in bounded memory.

    Parameters
    ----------
    make_chunks : callable
        Called once per pass (at least three: centre and scale, Taubin moments, one per
        Gauss-Newton iteration); each call must return a fresh iterable of the same
        ``(sin, cos)`` chunks (1-D arrays of equal length per chunk, any chunk sizes).
    max_iterations, foot_steps : int
        As for :func:`fit_ellipse`.

    Returns
    -------
    EllipseFit
        The same fit as :func:`fit_ellipse` on the concatenated chunks (to rounding), except
        that per-sample ``residuals`` are not kept in streaming mode: an empty ``(0,)`` array.

    Notes
    -----
    Every step of :func:`fit_ellipse` is a sum over samples (the means and rms radius, the 15
    Taubin moments, ``J^T J``, ``J^T r``, ``sum r^2`` and the histogram of the feet for the
    partial-arc check), so the two functions share one implementation that adds the sums up
    chunk by chunk.  Memory is a few chunk-sized buffers.
    """
    _check_ellipse_options(max_iterations, foot_steps)
    fit = _fit_ellipse(_PairSource(make_chunks, checked=False), max_iterations, foot_steps,
                       None)
    _emit(list(fit.warnings))
    return fit


# =========================================================================== harmonic fit
def _normal_equations(
    theta: FloatArray, channels: tuple[FloatArray, ...], order: int
) -> tuple[FloatArray, FloatArray, FloatArray]:
    """``G = X^T X``, ``b = X^T Y``, ``Y^T Y`` for the Fourier design of ``order``, chunked.

    Columns of ``X``: ``1, cos t, sin t, cos 2t, sin 2t, ..., cos Kt, sin Kt``.
    """
    p = 2 * order + 1
    gram = np.zeros((p, p))
    rhs = np.zeros((p, len(channels)))
    yy = np.zeros(len(channels))
    for start in range(0, theta.size, _CHUNK):
        t = theta[start:start + _CHUNK]
        design = _fourier_design(t, order)
        ys = np.stack([c[start:start + _CHUNK] for c in channels], axis=1)
        _add_block(design, ys, gram, rhs, yy)
    return gram, rhs, yy


def _add_block(
    design: FloatArray, ys: FloatArray, gram: FloatArray, rhs: FloatArray, yy: FloatArray
) -> None:
    """Add one block's ``X^T X``, ``X^T Y`` and ``Y^T Y`` to the running sums (in place)."""
    gram += np.einsum("ij,ik->jk", design, design)  # no threaded BLAS on small blocks
    rhs += np.einsum("ij,ik->jk", design, ys)
    yy += np.einsum("ij,ij->j", ys, ys)


class _HarmonicSums:
    """Sufficient statistics of the harmonic fit against the reference *as recorded*.

    ``G = X^T X``, ``b = X^T Y'`` and ``Y'^T Y'`` for the Fourier design of ``order``
    (columns ``1, cos r, sin r, ..., cos Kr, sin Kr`` of the recorded reference ``r``), both
    channels ``Y = (Sin, Cos)``, and the histogram of ``r`` for the partial-arc check; every
    lower order's sums are the leading blocks.  ``Y' = Y - X_1 P`` is taken about a *pilot*
    first-order fit ``P`` (offset and fundamental, from the first block whose own first-order
    design is well conditioned), which every candidate model contains: the coefficients are
    ``P + G^{-1} b`` and ``RSS = Y'^T Y' - b^T G^{-1} b`` loses digits only in proportion to
    ``|Y'|^2 / RSS`` (harmonics plus noise over noise) rather than ``|Y|^2 / RSS``.  Blocks
    before the pilot is set are shifted onto it when it is.
    """

    def __init__(self, order: int) -> None:
        p = 2 * order + 1
        self.order = order
        self.gram = np.zeros((p, p))
        self.rhs = np.zeros((p, 2))
        self.yy = np.zeros(2)
        self.pilot = np.zeros((3, 2))
        self.has_pilot = False
        self.histogram = np.zeros(_ARC_BINS, dtype=np.int64)
        self.n = 0

    def add(self, sin: FloatArray, cos: FloatArray, reference: FloatArray) -> None:
        """Add a chunk of checked float64 samples of equal length."""
        for start in range(0, reference.size, _CHUNK):
            t = reference[start:start + _CHUNK]
            design = _fourier_design(t, self.order)
            ys = np.stack([sin[start:start + _CHUNK], cos[start:start + _CHUNK]], axis=1)
            if not self.has_pilot:
                self._try_pilot(design[:, :3], ys)
            ys -= design[:, :3] @ self.pilot
            _add_block(design, ys, self.gram, self.rhs, self.yy)
            self.histogram += _angle_histogram(t)
        self.n += reference.size

    def _try_pilot(self, design1: FloatArray, ys: FloatArray) -> None:
        if design1.shape[0] < 8:
            return
        g3 = design1.T @ design1
        if not np.linalg.cond(g3) < 1e4:
            return
        pilot = np.asarray(np.linalg.solve(g3, design1.T @ ys), dtype=np.float64)
        # shift the sums already accumulated about 0 onto Y - X_1 P
        g13 = self.gram[:, :3]
        self.yy += -2.0 * np.einsum("ij,ij->j", pilot, self.rhs[:3]) + np.einsum(
            "ij,ik,kj->j", pilot, self.gram[:3, :3], pilot
        )
        self.rhs -= g13 @ pilot
        self.pilot = pilot
        self.has_pilot = True

    def flip(self) -> None:
        """Turn the sums into those against ``t = -reference`` (in place).

        ``cos kt = cos kr``, ``sin kt = -sin kr``: ``X_t = X D`` with
        ``D = diag(1, 1, -1, 1, -1, ...)``, so ``G -> D G D``, ``b -> D b``, ``P -> D P``;
        ``Y'^T Y'`` and the covered arc do not change.
        """
        d = np.ones(self.gram.shape[0])
        d[2::2] = -1.0
        self.gram *= np.outer(d, d)
        self.rhs *= d[:, None]
        self.pilot *= d[:3, None]

    def solve(self, p: int) -> tuple[FloatArray, float]:
        """Coefficients ``(p, 2)`` of the model with the first ``p`` columns, and its RSS."""
        relative = _solve_gram(self.gram[:p, :p], self.rhs[:p])
        rss = float(np.sum(self.yy - np.einsum("ij,ij->j", self.rhs[:p], relative)))
        coef = relative.copy()
        coef[:3] += self.pilot
        return coef, rss

    def channel_rss(self, p: int, coef: FloatArray) -> FloatArray:
        """RSS per channel (Sin, Cos) of the model ``coef`` (from :meth:`solve`)."""
        relative = coef.copy()
        relative[:3] -= self.pilot
        return np.asarray(self.yy - np.einsum("ij,ij->j", self.rhs[:p], relative))


def _fourier_design(t: FloatArray, order: int) -> FloatArray:
    design = np.empty((t.size, 2 * order + 1))
    design[:, 0] = 1.0
    c1, s1 = np.cos(t), np.sin(t)
    ck, sk = c1.copy(), s1.copy()
    for k in range(1, order + 1):
        design[:, 2 * k - 1] = ck
        design[:, 2 * k] = sk
        ck, sk = ck * c1 - sk * s1, sk * c1 + ck * s1  # angle addition, exact to rounding
    return design


def _solve_gram(gram: FloatArray, rhs: FloatArray) -> FloatArray:
    return np.asarray(scipy.linalg.solve(gram, rhs, assume_a="pos"), dtype=np.float64)


def _laurent_from_coefs(coefs_sin: FloatArray, coefs_cos: FloatArray, order: int) -> dict[
    int, complex
]:
    """Laurent coefficients of ``z = Cos + i Sin`` from per-channel Fourier coefficients.

    Notes
    -----
    With ``Cos = c_0 + sum c_ck cos kt + c_sk sin kt`` and likewise Sin (``s_..``)::

        gamma_0  = c_0 + i s_0
        gamma_k  = (c_ck + s_sk + i (s_ck - c_sk)) / 2
        gamma_-k = (c_ck - s_sk + i (s_ck + c_sk)) / 2
    """
    g = {0: complex(coefs_cos[0], coefs_sin[0])}
    for k in range(1, order + 1):
        cc, cs = coefs_cos[2 * k - 1], coefs_cos[2 * k]
        sc, ss = coefs_sin[2 * k - 1], coefs_sin[2 * k]
        g[k] = complex(cc + ss, sc - cs) / 2
        g[-k] = complex(cc - ss, sc + cs) / 2
    return g


def _check_harmonic_options(harmonics: Literal["auto"] | int, max_harmonics: int) -> int:
    """Validate the options; return the order at which to accumulate the sums."""
    if isinstance(max_harmonics, bool) or not isinstance(max_harmonics, int) or (
        max_harmonics < 1
    ):
        raise ValueError(f"max_harmonics must be an integer >= 1, got {max_harmonics!r}")
    if harmonics != "auto" and (
        isinstance(harmonics, bool) or not isinstance(harmonics, int) or harmonics < 1
    ):
        raise ValueError(f"harmonics must be 'auto' or an integer >= 1, got {harmonics!r}")
    return max_harmonics if harmonics == "auto" else int(harmonics)


def _fit_harmonic(
    sums: _HarmonicSums, harmonics: Literal["auto"] | int, max_harmonics: int
) -> tuple[HarmonicFit, FloatArray]:
    """The harmonic fit from its sums; warnings are listed, not yet emitted.

    Also returns the coefficients ``(2K + 1, 2)`` against ``t = direction * reference``
    (columns Sin, Cos).
    """
    n = sums.n
    if n < 16:
        raise ValueError(f"at least 16 samples are needed, got {n}")
    k_cap = max(1, min(max_harmonics, n // 20))
    if harmonics != "auto" and 2 * harmonics + 1 > n - 2:
        raise ValueError(
            f"harmonics={harmonics} needs more than {2 * harmonics + 3} samples, got {n}"
        )
    messages: list[str] = []

    # direction from a first-order fit against the reference as recorded
    try:
        c1, _ = sums.solve(3)
    except (np.linalg.LinAlgError, ValueError):
        raise ValueError(
            "the reference angle does not vary enough to fit the signals against it"
        ) from None
    g1 = _laurent_from_coefs(c1[:, 0], c1[:, 1], 1)
    direction = 1 if abs(g1[1]) >= abs(g1[-1]) else -1
    # The fundamental ellipse against the reference has semi-axes |g_1| +- |g_-1|.  A minor
    # semi-axis below the per-channel noise of this first-order fit (angle noise > 1 rad) means
    # the signals do not trace an ellipse as the reference turns: a constant channel, equal
    # channels, or a reference that is not this sensor's angle (wrong column or unit).
    _, rss1 = sums.solve(3)
    noise1 = math.sqrt(max(rss1, 0.0) / (2 * max(n - 3, 1)))
    major = abs(g1[1]) + abs(g1[-1])
    minor = abs(abs(g1[1]) - abs(g1[-1]))
    if not (minor > noise1 and minor > 1e-9 * major):
        raise ValueError(
            "the signals do not follow the reference angle: their first-order ellipse against "
            f"it has semi-axes {major:.3g} and {minor:.3g}, the fit residual is {noise1:.3g} "
            "rms per channel (a constant channel, sin equal to cos, or a reference that is not "
            "this sensor's angle: check its column and unit)"
        )
    if direction == -1:
        sums.flip()
    covered, message = _partial_arc_warning(sums.histogram, n, "the reference angle")
    if message:
        messages.append(message)

    k_top = min(k_cap, sums.order) if harmonics == "auto" else int(harmonics)
    gram = sums.gram
    bic: dict[int, float] = {}
    if harmonics == "auto":
        for k in range(1, k_top + 1):
            p = 2 * k + 1
            if np.linalg.cond(gram[:p, :p]) > 1e10:
                break
            _, rss = sums.solve(p)
            rss = max(rss, 1e-300)
            bic[k] = 2 * n * math.log(rss / (2 * n)) + 2 * p * math.log(2 * n)
        order = min(bic, key=lambda k: bic[k])
        criterion = (
            f"BIC over K = 1..{max(bic)}: 2N ln(RSS/2N) + 2(2K+1) ln(2N), both channels; "
            f"minimum at K = {order}"
        )
    else:
        order = int(harmonics)
        criterion = f"fixed by the caller: K = {order}"
    p = 2 * order + 1
    gram_k = gram[:p, :p]
    cond = float(np.linalg.cond(gram_k))
    if cond > 1e8:
        messages.append(
            f"the harmonic design is ill-conditioned (condition number {cond:.2g}); the "
            "reference covers too little of a turn for K = {order}"
        )
    try:
        coef, _ = sums.solve(p)
    except (np.linalg.LinAlgError, ValueError):
        raise ValueError(
            f"the harmonic model with K = {order} is singular for this reference angle"
        ) from None
    design_inv = np.linalg.inv(gram_k)
    dof = max(n - p, 1)
    rss_sin, rss_cos = (max(float(v), 0.0) for v in sums.channel_rss(p, coef))
    s2_sin = rss_sin / dof
    s2_cos = rss_cos / dof
    cov_coef = scipy.linalg.block_diag(design_inv * s2_sin, design_inv * s2_cos)
    orders = list(range(2, order + 1))
    names_list, phase_list = _names_for(orders)
    names = (*names_list, "reference_offset")
    is_phase = np.array([*phase_list, True])

    def to_params(c: FloatArray) -> FloatArray:
        g = _laurent_from_coefs(c[:p], c[p:], order)
        offset = float(np.angle(g[1]))
        rotated = {k: v * np.exp(-1j * k * offset) for k, v in g.items()}
        d_ = distortion_from_laurent(rotated)
        return np.append(_dist_vector(d_, orders), offset)

    x0 = np.concatenate([coef[:, 0], coef[:, 1]])
    values, cov = _propagate(to_params, x0, cov_coef, is_phase)
    offset = float(values[-1])
    g = _laurent_from_coefs(coef[:, 0], coef[:, 1], order)
    d = distortion_from_laurent({k: v * np.exp(-1j * k * offset) for k, v in g.items()})
    stderr = _stderr(names, cov)
    stderr.update(_ratio_and_difference_stderr(to_params, x0, cov_coef))
    fit = HarmonicFit(
        distortion=d,
        stderr=stderr,
        covariance=cov,
        parameter_names=names,
        noise_rms=float(math.sqrt(0.5 * (s2_sin + s2_cos))),
        residuals=np.empty((2, 0)),
        warnings=tuple(messages),
        undetermined=("absolute_scale", "common_cos", "common_sin"),
        harmonics=order,
        direction=direction,
        reference_offset=offset,
        criterion=criterion,
        noise_rms_sin=float(math.sqrt(s2_sin)),
        noise_rms_cos=float(math.sqrt(s2_cos)),
        arc_coverage=float(covered),
        bic=bic,
    )
    return fit, coef


def fit_harmonic(
    sin: ArrayLike,
    cos: ArrayLike,
    reference: ArrayLike,
    *,
    harmonics: Literal["auto"] | int = "auto",
    max_harmonics: int = _MAX_HARMONICS,
) -> HarmonicFit:
    """Fit a Fourier model per channel against a reference angle: the full Distortion.

    Parameters
    ----------
    sin, cos : array_like, shape ``(n,)``
        The channels.
    reference : array_like, shape ``(n,)``
        Reference angle in radians, as recorded (either counting direction, any zero).
    harmonics : "auto" or int
        Number of signal harmonics ``K >= 1`` (1 = offsets, amplitudes and phases only);
        ``"auto"`` chooses it by BIC.
    max_harmonics : int
        Largest ``K`` tried in auto mode (also capped so that ``n >= 20 K``).

    Returns
    -------
    HarmonicFit

    Warns
    -----
    QuaderrWarning
        Partial coverage of a turn, or an ill-conditioned design.

    Notes
    -----
    With ``t = direction * reference`` each channel is fitted by linear least squares::

        Sin(t) = s_0 + sum_{k=1..K} (s_ck cos kt + s_sk sin kt)      (likewise Cos)

    The direction is the sign for which ``|gamma_1| > |gamma_-1|`` in a first-order fit (the
    Lissajous figure turns with the reference or against it).  The coefficients become the
    Laurent coefficients ``gamma'_k`` (see :func:`_laurent_from_coefs`); the reference offset
    is ``o = arg gamma'_1`` and ``gamma_k = gamma'_k e^{-i k o}``, so that
    ``theta = t + o`` and ``arg gamma_1 = 0``; :func:`distortion_from_laurent` gives the
    Distortion.  Covariances ``s_c^2 (X^T X)^{-1}`` per channel (``s_c^2 = RSS_c/(N - 2K - 1)``)
    are propagated by the delta method.  The auto criterion is the BIC of both channels
    together, ``2N ln(RSS/(2N)) + 2(2K + 1) ln(2N)``, minimised over ``K = 1..Kmax``.
    """
    y_sin = _as_signal("sin", sin)
    y_cos = _as_signal("cos", cos)
    ref = _as_signal("reference", reference)
    n = _check_lengths(sin=y_sin, cos=y_cos, reference=ref)
    top = _check_harmonic_options(harmonics, max_harmonics)
    if harmonics == "auto":
        top = max(1, min(top, n // 20))
    sums = _HarmonicSums(top)
    sums.add(y_sin, y_cos, ref)
    fit, coef = _fit_harmonic(sums, harmonics, max_harmonics)
    residuals = np.empty((2, n))
    for start in range(0, n, _CHUNK):
        design = _fourier_design(fit.direction * ref[start:start + _CHUNK], fit.harmonics)
        model = np.einsum("ij,jk->ki", design, coef)
        residuals[0, start:start + _CHUNK] = y_sin[start:start + _CHUNK] - model[0]
        residuals[1, start:start + _CHUNK] = y_cos[start:start + _CHUNK] - model[1]
    _emit(list(fit.warnings))
    return dataclasses.replace(fit, residuals=residuals)


def fit_harmonic_chunks(
    chunks: Iterable[tuple[ArrayLike, ArrayLike, ArrayLike]],
    *,
    harmonics: Literal["auto"] | int = "auto",
    max_harmonics: int = _MAX_HARMONICS,
) -> HarmonicFit:
    """:func:`fit_harmonic` over a recording held in chunks: one pass, bounded memory.

    Parameters
    ----------
    chunks : iterable of (sin, cos, reference)
        1-D arrays of equal length per chunk (any chunk sizes), read once.
    harmonics, max_harmonics
        As for :func:`fit_harmonic`; the sums are accumulated at ``max_harmonics`` in auto
        mode (at ``harmonics`` otherwise), the cap ``n >= 20 K`` applied at the end.

    Returns
    -------
    HarmonicFit
        The same fit as :func:`fit_harmonic` on the concatenated chunks (to rounding), except
        that per-sample ``residuals`` are not kept in streaming mode: an empty ``(2, 0)`` array.

    Notes
    -----
    Both functions accumulate the same sufficient statistics (:class:`_HarmonicSums`) and
    finish with the same code; memory is one block of the design matrix, ``65536 x (2K + 1)``.
    """
    top = _check_harmonic_options(harmonics, max_harmonics)
    sums = _HarmonicSums(top)
    for index, item in enumerate(chunks):
        try:
            s, c, r = item
        except (TypeError, ValueError):
            raise TypeError(
                f"chunk {index} must be a triple (sin, cos, reference) of arrays, got "
                f"{type(item).__name__}"
            ) from None
        y_sin = _as_signal(f"sin (chunk {index})", s)
        y_cos = _as_signal(f"cos (chunk {index})", c)
        ref = _as_signal(f"reference (chunk {index})", r)
        if not y_sin.size == y_cos.size == ref.size:
            raise ValueError(
                f"chunk {index}: the signals must have equal lengths, got sin {y_sin.size}, "
                f"cos {y_cos.size}, reference {ref.size}"
            )
        sums.add(y_sin, y_cos, ref)
    fit, _ = _fit_harmonic(sums, harmonics, max_harmonics)
    _emit(list(fit.warnings))
    return fit


# =========================================================================== error-only fit
def _error_gamma(q: FloatArray, n_harm: int) -> dict[int, complex]:
    """Laurent coefficients from the error-model parameters ``q[1:]`` (``gamma_1 = 1``).

    Error harmonic ``n`` is carried by ``gamma_{1-n}``: ``n = 1`` -> ``gamma_0`` (offsets),
    ``n = 2`` -> ``gamma_-1`` (amplitude and phase mismatch), ``n >= 3`` -> ``gamma_{1-n}``.
    """
    g: dict[int, complex] = {1: 1.0 + 0j}
    for n in range(1, n_harm + 1):
        g[1 - n] = complex(q[2 * n - 1], q[2 * n])
    return g


def _error_distortion(q: FloatArray, n_harm: int) -> Distortion:
    d = distortion_from_laurent(_error_gamma(q, n_harm))
    # cos_amplitude = |1 + conj(gamma_-1)| is not exactly 1; rescale (the error is scale-free)
    return _scaled(d, 1.0 / float(d.cos_amplitude))


def _scaled(d: Distortion, factor: float) -> Distortion:
    return d.replace(
        cos_offset=d.cos_offset * factor,
        sin_offset=d.sin_offset * factor,
        cos_amplitude=d.cos_amplitude * factor,
        sin_amplitude=d.sin_amplitude * factor,
        cos_harmonics={k: (a * factor, ph) for k, (a, ph) in d.cos_harmonics.items()},
        sin_harmonics={k: (a * factor, ph) for k, (a, ph) in d.sin_harmonics.items()},
    )


def _fourier_fit(t: FloatArray, y: FloatArray, order: int) -> tuple[FloatArray, float]:
    gram, rhs, yy = _normal_equations(t, (y,), order)
    cond = float(np.linalg.cond(gram))
    if not cond < 1e10:
        raise ValueError(
            f"a Fourier fit of {order} harmonic(s) is singular for these angles (condition "
            f"number {cond:.2g}): they cover too little of a turn"
        )
    coef = _solve_gram(gram, rhs)
    rss = float(yy[0] - rhs[:, 0] @ coef[:, 0])
    return coef[:, 0], max(rss, 1e-300)


def _confounded_lines(n_harm: int) -> tuple[str, ...]:
    lines = [
        "error harmonic 1: Cos/Sin offsets (modelled) ~ 2nd input harmonics turning with the "
        "field, gamma_2",
        "error harmonic 2: amplitude mismatch and phase difference (modelled) ~ 3rd input "
        "harmonics turning with the field, gamma_3",
    ]
    for n in range(3, n_harm + 1):
        lines.append(
            f"error harmonic {n}: {n - 1}th-order input harmonic turning against the field, "
            f"gamma_{1 - n} (modelled) ~ {n + 1}th-order harmonic turning with it, gamma_{n + 1}"
        )
    return tuple(lines[:n_harm])


def fit_error(
    error: ArrayLike,
    reference: ArrayLike,
    *,
    harmonics: Literal["auto"] | int = "auto",
    max_harmonics: int = 8,
) -> ErrorFit:
    """Fit the identifiable distortion parameters to an angle-error waveform (no signals).

    Parameters
    ----------
    error : array_like, shape ``(n,)``
        ``wrap(sensor_angle - reference)`` in radians, both counting the same way.
    reference : array_like, shape ``(n,)``
        Reference angle (radians).
    harmonics : "auto" or int
        Number of error harmonics ``n = 1..harmonics`` to model (>= 1; 2 models offsets,
        amplitude and phase mismatch).  ``"auto"`` chooses it by BIC of a Fourier fit.
    max_harmonics : int
        Largest number tried in auto mode.

    Returns
    -------
    ErrorFit

    Notes
    -----
    The model is ``error = wrap(o + eps_d(reference + o))`` with ``eps_d`` the exact error
    (:func:`quaderr.exact_error`) and ``d`` built from ``gamma_1 = 1`` and one complex Laurent
    coefficient per error harmonic: to first order
    ``eps ~ sum_n Im((gamma_{1+n} - conj(gamma_{1-n})) e^{i n theta})``, so ``gamma_{1+n}``
    and ``gamma_{1-n}`` are confounded and only ``gamma_{1-n}`` is fitted (see
    ``ErrorFit.confounded``).  Start values: ``o`` = mean error, and from a linear Fourier fit
    ``error - o ~ sum P_n cos n theta + Q_n sin n theta`` the first-order law
    ``gamma_{1-n} = -Q_n + i P_n`` (e.g. ``A0 = -Q_1``, ``B0 = P_1``, theory.md 5).  Then
    Levenberg-Marquardt on the exact model; covariance ``s^2 (J^T J)^{-1}`` with
    ``s^2 = RSS/(N - p)``, propagated to the Distortion fields (``cos_amplitude = 1``).
    """
    err = _as_signal("error", error)
    ref = _as_signal("reference", reference)
    n = _check_lengths(error=err, reference=ref)
    if harmonics != "auto" and (
        isinstance(harmonics, bool) or not isinstance(harmonics, int) or harmonics < 1
    ):
        raise ValueError(f"harmonics must be 'auto' or an integer >= 1, got {harmonics!r}")
    if isinstance(max_harmonics, bool) or not isinstance(max_harmonics, int) or (
        max_harmonics < 1
    ):
        raise ValueError(f"max_harmonics must be an integer >= 1, got {max_harmonics!r}")
    messages: list[str] = []
    mean = float(np.angle(np.mean(np.exp(1j * err))))
    centred = wrap(err - mean)
    theta0 = ref + mean
    _, message = _partial_arc_warning(_angle_histogram(theta0), n, "the reference angle")
    if message:
        messages.append(message)
    if harmonics == "auto":
        top = max(1, min(max_harmonics, n // 20))
        bic: dict[int, float] = {}
        for k in range(1, top + 1):
            try:
                _, rss = _fourier_fit(theta0, centred, k)
            except ValueError:
                break  # the reference covers too little of a turn for k harmonics
            bic[k] = n * math.log(rss / n) + (2 * k + 1) * math.log(n)
        if not bic:
            raise ValueError(
                "reference covers too little of a turn to fit even one error harmonic "
                f"(covered arc {math.degrees(arc_coverage(theta0)[0]):.1f} deg)"
            )
        top = max(bic)
        n_harm = max(min(bic, key=lambda k: bic[k]), 2 if top >= 2 else 1)
        criterion = (
            f"BIC of a Fourier fit of the error over 1..{top} harmonics (at least 2): "
            f"N ln(RSS/N) + (2n+1) ln N; chosen {n_harm}"
        )
    else:
        n_harm = int(harmonics)
        criterion = f"fixed by the caller: {n_harm} error harmonics"
    if 2 * n_harm + 1 >= n - 2:
        raise ValueError(f"harmonics={n_harm} needs more than {2 * n_harm + 3} samples, got {n}")
    try:
        coef, _ = _fourier_fit(theta0, centred, n_harm)
    except ValueError as exc:
        raise ValueError(f"reference: {exc} (harmonics={n_harm})") from None
    q0 = np.empty(2 * n_harm + 1)
    q0[0] = mean + coef[0]
    for k in range(1, n_harm + 1):
        p_n, q_n = coef[2 * k - 1], coef[2 * k]
        q0[2 * k - 1] = -q_n
        q0[2 * k] = p_n

    def model(q: FloatArray) -> FloatArray:
        d_ = distortion_from_laurent(_error_gamma(q, n_harm))
        return np.asarray(wrap(q[0] + exact_error(ref + q[0], d_)), dtype=np.float64)

    def resid(q: FloatArray) -> FloatArray:
        return np.asarray(wrap(err - model(q)), dtype=np.float64)

    solution = scipy.optimize.least_squares(resid, q0, method="lm", x_scale="jac")
    if not solution.success:
        messages.append(f"the error fit did not converge: {solution.message}")
    q = solution.x
    residuals = resid(q)
    p_count = q.size
    dof = max(n - p_count, 1)
    s2 = float(residuals @ residuals) / dof
    jac = solution.jac
    jtj = jac.T @ jac
    cond = float(np.linalg.cond(jtj))
    if cond > 1e12:
        messages.append(f"the error fit is ill-conditioned (condition number {cond:.2g})")
    cov_q = np.linalg.pinv(jtj) * s2
    orders = list(range(2, n_harm))
    names_list, phase_list = _names_for(orders)
    names = (*names_list, "reference_offset")
    is_phase = np.array([*phase_list, True])

    def to_params(qq: FloatArray) -> FloatArray:
        d_ = _error_distortion(qq, n_harm)
        return np.append(_dist_vector(d_, orders), wrap(qq[0]))

    values, cov = _propagate(to_params, q, cov_q, is_phase)
    d = _error_distortion(q, n_harm)
    stderr = _stderr(names, cov)
    stderr.update(_ratio_and_difference_stderr(to_params, q, cov_q))
    del values
    return ErrorFit(
        distortion=d,
        stderr=stderr,
        covariance=cov,
        parameter_names=names,
        noise_rms=float(math.sqrt(s2)),
        residuals=residuals,
        warnings=_emit(messages),
        undetermined=("absolute_scale", "common_cos", "common_sin"),
        harmonics=n_harm,
        reference_offset=float(wrap(q[0])),
        confounded=_confounded_lines(n_harm),
        criterion=criterion,
        nfev=int(solution.nfev),
    )
