"""The fit from the error: the identifiable distortion from an angle-error waveform (no signals).

:func:`fit_error` fits the exact error model (:func:`quaderr.exact_error`) by nonlinear least
squares, started from the first-order laws; the result says which causes are confounded.
Imports only numpy and scipy (and the package's own model).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Literal

import numpy as np
import scipy.linalg
import scipy.optimize
from numpy.typing import ArrayLike, NDArray

from quaderr._errors import InputError
from quaderr.model.distortion import Distortion
from quaderr.model.error import exact_error, wrap
from quaderr.sensor.lstsq import (
    FitResult,
    angle_histogram,
    arc_coverage,
    as_signal,
    check_lengths,
    distortion_from_laurent,
    distortion_vector,
    emit_warnings,
    fourier_fit,
    ill_conditioned,
    parameter_names_for,
    partial_arc_warning,
    propagate,
    ratio_and_difference_stderr,
    stderr_of,
)

__all__ = [
    "ErrorFit",
    "fit_error",
]

FloatArray = NDArray[np.float64]


@dataclass(frozen=True, eq=False)
class ErrorFit(FitResult):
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
    err = as_signal("error", error)
    ref = as_signal("reference", reference)
    n = check_lengths(error=err, reference=ref)
    if harmonics != "auto" and (
        isinstance(harmonics, bool) or not isinstance(harmonics, int) or harmonics < 1
    ):
        raise InputError(f"harmonics must be 'auto' or an integer >= 1, got {harmonics!r}")
    if isinstance(max_harmonics, bool) or not isinstance(max_harmonics, int) or (
        max_harmonics < 1
    ):
        raise InputError(f"max_harmonics must be an integer >= 1, got {max_harmonics!r}")
    messages: list[str] = []
    mean = float(np.angle(np.mean(np.exp(1j * err))))
    centred = wrap(err - mean)
    theta0 = ref + mean
    _, message = partial_arc_warning(angle_histogram(theta0), n, "the reference angle")
    if message:
        messages.append(message)
    if harmonics == "auto":
        top = max(1, min(max_harmonics, n // 20))
        bic: dict[int, float] = {}
        for k in range(1, top + 1):
            try:
                _, rss = fourier_fit(theta0, centred, k)
            except ValueError:
                break  # the reference covers too little of a turn for k harmonics
            bic[k] = n * math.log(rss / n) + (2 * k + 1) * math.log(n)
        if not bic:
            raise InputError(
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
        raise InputError(f"harmonics={n_harm} needs more than {2 * n_harm + 3} samples, got {n}")
    try:
        coef, _ = fourier_fit(theta0, centred, n_harm)
    except ValueError as exc:
        raise InputError(f"reference: {exc} (harmonics={n_harm})") from None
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
        messages.append(ill_conditioned(
            f"the error fit is ill-conditioned (condition number {cond:.2g})"))
    cov_q = np.linalg.pinv(jtj) * s2
    orders = list(range(2, n_harm))
    names_list, phase_list = parameter_names_for(orders)
    names = (*names_list, "reference_offset")
    is_phase = np.array([*phase_list, True])

    def to_params(qq: FloatArray) -> FloatArray:
        d_ = _error_distortion(qq, n_harm)
        return np.append(distortion_vector(d_, orders), wrap(qq[0]))

    values, cov = propagate(to_params, q, cov_q, is_phase)
    d = _error_distortion(q, n_harm)
    stderr = stderr_of(names, cov)
    stderr.update(ratio_and_difference_stderr(to_params, q, cov_q))
    del values
    return ErrorFit(
        distortion=d,
        stderr=stderr,
        covariance=cov,
        parameter_names=names,
        noise_rms=float(math.sqrt(s2)),
        residuals=residuals,
        warnings=emit_warnings(messages),
        undetermined=("absolute_scale", "common_cos", "common_sin"),
        harmonics=n_harm,
        reference_offset=float(wrap(q[0])),
        confounded=_confounded_lines(n_harm),
        criterion=criterion,
        nfev=int(solution.nfev),
    )
