"""The harmonic fit: the full Distortion from the signals and a reference angle, with uncertainties.

A linear least-squares Fourier model per channel (offset plus harmonics 1..K, K chosen by BIC),
the counting direction and the zero offset of the reference; it gives the input harmonics too.
:func:`fit_harmonic` (arrays in memory) and :func:`fit_harmonic_chunks` (one pass over a
recording held in chunks, bounded memory) accumulate the same sufficient statistics
(:class:`~quaderr.sensor.harmonic_sums.HarmonicSums`) and finish with the same code.  Imports
only numpy and scipy (and the package's own model).
"""

from __future__ import annotations

import dataclasses
import math
import warnings
from collections.abc import Callable, Iterable, Mapping
from dataclasses import dataclass, field
from typing import Literal

import numpy as np
import scipy.linalg
from numpy.typing import ArrayLike, NDArray

from quaderr._errors import InputError
from quaderr.sensor.fourier import fourier_rows
from quaderr.sensor.harmonic_sums import RESOLVED, DirectRSS, HarmonicSums
from quaderr.sensor.lstsq import (
    CHUNK,
    FitResult,
    as_signal,
    check_lengths,
    distortion_from_laurent,
    emit_warnings,
    ill_conditioned,
    parameter_names_for,
    partial_arc_warning,
    propagate_batch,
    ratio_and_difference_from,
    residual_sums,
    rss_resolution,
    stderr_of,
)

__all__ = [
    "HarmonicFit",
    "fit_harmonic",
    "fit_harmonic_chunks",
]

FloatArray = NDArray[np.float64]

#: Largest K tried in auto mode by default.
_MAX_HARMONICS = 15


@dataclass(frozen=True, eq=False)
class HarmonicFit(FitResult):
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


# =========================================================================== harmonic fit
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


def _params_of_coefs(rows: FloatArray, order: int) -> FloatArray:
    """Distortion parameters and reference offset of coefficient rows ``(m, 2 (2K + 1))``.

    Each row holds the Sin then the Cos coefficients; the result rows are
    ``distortion_vector(d, [2..K])`` followed by the offset, for
    ``d = distortion_from_laurent({k: gamma_k e^{-i k o}})`` and ``o = arg gamma_1``
    (see :func:`_laurent_from_coefs` and ``Distortion.from_laurent``), for all rows at once.
    """
    p = 2 * order + 1
    s, c = rows[:, :p], rows[:, p:]
    k = np.arange(1, order + 1)
    cc, cs = c[:, 2 * k - 1], c[:, 2 * k]
    sc, ss = s[:, 2 * k - 1], s[:, 2 * k]
    plus = 0.5 * ((cc + ss) + 1j * (sc - cs))  # gamma_k
    minus = 0.5 * ((cc - ss) + 1j * (sc + cs))  # gamma_-k
    offset = np.angle(plus[:, 0])
    turn = np.exp(-1j * k[None, :] * offset[:, None])
    plus = plus * turn
    minus = minus * np.conj(turn)
    a = plus + np.conj(minus)  # cos channel: amplitude and phase
    b = plus - np.conj(minus)  # sin channel
    out = np.empty((rows.shape[0], 4 * order + 3))
    out[:, 0], out[:, 1] = c[:, 0], s[:, 0]
    out[:, 2], out[:, 3] = np.abs(a[:, 0]), np.abs(b[:, 0])
    out[:, 4], out[:, 5] = np.angle(a[:, 0]), np.angle(b[:, 0])
    out[:, 6:-1:4], out[:, 7:-1:4] = np.abs(a[:, 1:]), np.angle(a[:, 1:])
    out[:, 8:-1:4], out[:, 9:-1:4] = np.abs(b[:, 1:]), np.angle(b[:, 1:])
    out[:, -1] = offset
    return out


def _check_harmonic_options(harmonics: Literal["auto"] | int, max_harmonics: int) -> int:
    """Validate the options; return the order at which to accumulate the sums."""
    if isinstance(max_harmonics, bool) or not isinstance(max_harmonics, int) or (
        max_harmonics < 1
    ):
        raise InputError(f"max_harmonics must be an integer >= 1, got {max_harmonics!r}")
    if harmonics != "auto" and (
        isinstance(harmonics, bool) or not isinstance(harmonics, int) or harmonics < 1
    ):
        raise InputError(f"harmonics must be 'auto' or an integer >= 1, got {harmonics!r}")
    return max_harmonics if harmonics == "auto" else int(harmonics)


def _fit_harmonic(
    sums: HarmonicSums,
    harmonics: Literal["auto"] | int,
    max_harmonics: int,
    direct_rss: DirectRSS | None = None,
) -> tuple[HarmonicFit, FloatArray]:
    """The harmonic fit from its sums; warnings are listed, not yet emitted.

    Also returns the coefficients ``(2K + 1, 2)`` against ``t = direction * reference``
    (columns Sin, Cos).  ``direct_rss`` (the samples are in memory) replaces a one-pass RSS
    that the sums do not resolve (:meth:`HarmonicSums.rss_floor`); without it such an RSS is
    replaced by its rounding bound, an upper bound, and a warning says so.
    """
    n = sums.n
    if n < 16:
        raise InputError(f"at least 16 samples are needed, got {n}")
    k_cap = max(1, min(max_harmonics, n // 20))
    if harmonics != "auto" and 2 * harmonics + 1 > n - 2:
        raise InputError(
            f"harmonics={harmonics} needs more than {2 * harmonics + 3} samples, got {n}"
        )
    messages: list[str] = []

    # direction from a first-order fit against the reference as recorded
    try:
        c1, rss1 = sums.solve(3)
    except (np.linalg.LinAlgError, ValueError):
        raise InputError(
            "the reference angle does not vary enough to fit the signals against it"
        ) from None
    g1 = _laurent_from_coefs(c1[:, 0], c1[:, 1], 1)
    direction = 1 if abs(g1[1]) >= abs(g1[-1]) else -1
    # The fundamental ellipse against the reference has semi-axes |g_1| +- |g_-1|.  A minor
    # semi-axis below the per-channel noise of this first-order fit (angle noise > 1 rad) means
    # the signals do not trace an ellipse as the reference turns: a constant channel, equal
    # channels, or a reference that is not this sensor's angle (wrong column or unit).
    noise1 = math.sqrt(max(rss1, 0.0) / (2 * max(n - 3, 1)))
    major = abs(g1[1]) + abs(g1[-1])
    minor = abs(abs(g1[1]) - abs(g1[-1]))
    if not (minor > noise1 and minor > 1e-9 * major):
        raise InputError(
            "the signals do not follow the reference angle: their first-order ellipse against "
            f"it has semi-axes {major:.3g} and {minor:.3g}, the fit residual is {noise1:.3g} "
            "rms per channel (a constant channel, sin equal to cos, or a reference that is not "
            "this sensor's angle: check its column and unit)"
        )
    if direction == -1:
        sums.flip()
    covered, message = partial_arc_warning(sums.histogram, n, "the reference angle")
    if message:
        messages.append(message)

    k_top = min(k_cap, sums.order) if harmonics == "auto" else int(harmonics)
    gram = sums.gram
    unresolved: list[int] = []

    def resolved_rss(
        k: int,
        coef_k: FloatArray | None,
        cond_k: float | None = None,
        one_pass_k: FloatArray | None = None,
        bounded: bool = False,
    ) -> FloatArray:
        """Per-channel RSS of order ``k``: one-pass if resolved, else direct or its bound.

        ``coef_k`` (from :meth:`HarmonicSums.solve`) is computed here when None and needed;
        ``one_pass_k`` and ``cond_k`` may come from :meth:`HarmonicSums.nested`.  With
        ``bounded``, ``cond_k`` is an upper bound (:meth:`HarmonicSums.cond_bound`): the floor
        grows with the condition number, so an RSS resolved against the bound is resolved
        against the exact value too; otherwise the exact value decides.
        """
        p_k = 2 * k + 1
        if one_pass_k is None:
            if coef_k is None:
                coef_k, _ = sums.solve(p_k)
            one_pass_k = sums.channel_rss(p_k, coef_k)
        one_pass = np.maximum(one_pass_k, 0.0)
        floor = sums.rss_floor(p_k, cond_k)
        if np.all(one_pass > RESOLVED * floor):
            return one_pass
        if bounded:
            floor = sums.rss_floor(p_k, sums.block_cond(p_k))
            if np.all(one_pass > RESOLVED * floor):
                return one_pass
        if direct_rss is not None:
            if coef_k is None:
                coef_k, _ = sums.solve(p_k)
            return np.asarray(direct_rss(coef_k, k, direction))
        unresolved.append(k)
        return np.maximum(one_pass, floor)

    bic: dict[int, float] = {}
    chosen_rss: dict[int, FloatArray] = {}
    conds: FloatArray | None = None
    bounded = False
    if harmonics == "auto":
        # One eigendecomposition bounds every order's condition number (interlacing); the
        # exact values only where a decision needs them (see resolved_rss), else per order.
        bound = sums.cond_bound(k_top)
        bounded = bound is not None
        conds, nested_rss = sums.nested(
            k_top, None if bound is None else np.full(k_top, bound)
        )
        # The test of resolved_rss for every order at once (the same operations per element):
        # an order resolved here returns its one-pass RSS there too; the others go through it.
        resolved: NDArray[np.bool_] | None = None
        if nested_rss is not None:
            one_pass_all = np.maximum(nested_rss, 0.0)
            p_all = np.arange(3, 2 * k_top + 2, 2, dtype=np.float64)
            floor_all = sums.rss_floor(p_all[:, None], conds[:, None])
            with np.errstate(invalid="ignore"):  # NaN rows (orders past the cut) are False
                resolved = np.all(one_pass_all > RESOLVED * floor_all, axis=1)
        # An RSS that enters the logarithm is never below what float64 residuals resolve
        # (an exact fit scores as rounding, not as log 0).
        resolution = rss_resolution(2 * n, sums.scale)
        for k in range(1, k_top + 1):
            p = 2 * k + 1
            if conds[k - 1] > 1e10:
                break
            if resolved is not None and resolved[k - 1]:
                per_channel = one_pass_all[k - 1]
            else:
                per_channel = resolved_rss(
                    k, None, float(conds[k - 1]),
                    None if nested_rss is None else nested_rss[k - 1], bounded,
                )
            chosen_rss[k] = per_channel
            rss = max(float(np.sum(per_channel)), resolution)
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
    if bounded:
        cond = sums.block_cond(p)
    else:
        cond = float(conds[order - 1]) if conds is not None else float(np.linalg.cond(gram_k))
    arc = f"{math.degrees(covered):.1f} deg"
    if cond > 1e8:
        messages.append(ill_conditioned(
            f"the harmonic design is ill-conditioned (condition number {cond:.2g}); the "
            f"reference covers only {arc}, too little of a turn for K = {order}"
        ))
    # LAPACK flags a design singular to float64 with a LinAlgWarning: that is this error.
    with warnings.catch_warnings():
        warnings.simplefilter("error", scipy.linalg.LinAlgWarning)
        try:
            coef, _ = sums.solve(p)
        except (np.linalg.LinAlgError, ValueError, scipy.linalg.LinAlgWarning):
            raise InputError(
                f"the harmonic model with K = {order} is singular for this reference angle: "
                f"it covers {arc} of a turn and the design's condition number is "
                f"{cond:.2g}; fit fewer harmonics (harmonics='auto' stops where the condition "
                "number passes 1e10)"
            ) from None
    design_inv = np.linalg.inv(gram_k)
    dof = max(n - p, 1)
    final_rss = chosen_rss[order] if order in chosen_rss else resolved_rss(order, coef, cond)
    rss_sin, rss_cos = (float(v) for v in final_rss)
    if unresolved:
        messages.append(
            "the noise is close to or below what the one-pass sums resolve (residual sum of "
            f"squares known only to +-{float(np.max(sums.rss_floor(p, cond))):.2g} per channel, "
            f"found {max(rss_sin, rss_cos):.2g}): noise_rms and the standard errors are "
            "uncertain, an upper bound where the noise is below that"
            + (", and K is chosen among orders the sums cannot tell apart"
               if harmonics == "auto" else "")
            + "; fit_harmonic on the arrays computes the residuals directly"
        )
    s2_sin = rss_sin / dof
    s2_cos = rss_cos / dof
    cov_coef = np.zeros((2 * p, 2 * p))
    cov_coef[:p, :p] = design_inv * s2_sin
    cov_coef[p:, p:] = design_inv * s2_cos
    orders = list(range(2, order + 1))
    names_list, phase_list = parameter_names_for(orders)
    names = (*names_list, "reference_offset")
    is_phase = np.array([*phase_list, True])

    x0 = np.concatenate([coef[:, 0], coef[:, 1]])
    values, cov, _ = propagate_batch(
        lambda rows: _params_of_coefs(rows, order), x0, cov_coef, is_phase
    )
    offset = float(values[-1])
    g = _laurent_from_coefs(coef[:, 0], coef[:, 1], order)
    d = distortion_from_laurent({k: v * np.exp(-1j * k * offset) for k, v in g.items()})
    stderr = stderr_of(names, cov)
    stderr.update(ratio_and_difference_from(values, cov))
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
    y_sin = as_signal("sin", sin)
    y_cos = as_signal("cos", cos)
    ref = as_signal("reference", reference)
    n = check_lengths(sin=y_sin, cos=y_cos, reference=ref)
    top = _check_harmonic_options(harmonics, max_harmonics)
    if harmonics == "auto":
        top = max(1, min(top, n // 20))
    sums = HarmonicSums(top)
    sums.add(y_sin, y_cos, ref)

    def direct(coef_k: FloatArray, order: int, direction: int) -> FloatArray:
        return residual_sums(direction * ref, (y_sin, y_cos), order, coef_k)

    fit, coef = _fit_harmonic(sums, harmonics, max_harmonics, direct)
    residuals = np.empty((2, n))
    k = fit.harmonics
    weights = np.zeros((2, 2 * k + 2))  # coefficients on the rows cos 0..K, sin 0..K
    weights[:, 0] = coef[0]
    weights[:, 1 : k + 1] = coef[1::2].T
    weights[:, k + 2 :] = coef[2::2].T
    for start in range(0, n, CHUNK):
        rows = fourier_rows(fit.direction * ref[start:start + CHUNK], k)
        model = weights @ rows
        residuals[0, start:start + CHUNK] = y_sin[start:start + CHUNK] - model[0]
        residuals[1, start:start + CHUNK] = y_cos[start:start + CHUNK] - model[1]
    emit_warnings(list(fit.warnings))
    return dataclasses.replace(fit, residuals=residuals)


def fit_harmonic_chunks(
    chunks: Iterable[tuple[ArrayLike, ArrayLike, ArrayLike]],
    *,
    harmonics: Literal["auto"] | int = "auto",
    max_harmonics: int = _MAX_HARMONICS,
    rescan: Callable[[], Iterable[tuple[ArrayLike, ArrayLike, ArrayLike]]] | None = None,
) -> HarmonicFit:
    """:func:`fit_harmonic` over a recording held in chunks: one pass, bounded memory.

    Parameters
    ----------
    chunks : iterable of (sin, cos, reference)
        1-D arrays of equal length per chunk (any chunk sizes), read once.
    harmonics, max_harmonics
        As for :func:`fit_harmonic`; the sums are accumulated at ``max_harmonics`` in auto
        mode (at ``harmonics`` otherwise), the cap ``n >= 20 K`` applied at the end.
    rescan : callable, optional
        Returns the same chunks again.  Used only when the noise is so small against the
        signals that the one-pass sums cannot resolve the residual sum of squares (about 1e-8
        of the signal amplitude): a second pass then computes the residuals directly.
        Without it such a fit warns and reports noise and standard errors as upper bounds.

    Returns
    -------
    HarmonicFit
        The same fit as :func:`fit_harmonic` on the concatenated chunks (to rounding), except
        that per-sample ``residuals`` are not kept in streaming mode: an empty ``(2, 0)`` array.

    Notes
    -----
    Both functions accumulate the same sufficient statistics (:class:`HarmonicSums`) and
    finish with the same code; memory is one block of the design matrix, ``65536 x (2K + 1)``.
    """
    top = _check_harmonic_options(harmonics, max_harmonics)
    sums = HarmonicSums(top)
    for index, item in enumerate(chunks):
        try:
            s, c, r = item
        except (TypeError, ValueError):
            raise TypeError(
                f"chunk {index} must be a triple (sin, cos, reference) of arrays, got "
                f"{type(item).__name__}"
            ) from None
        y_sin = as_signal(f"sin (chunk {index})", s)
        y_cos = as_signal(f"cos (chunk {index})", c)
        ref = as_signal(f"reference (chunk {index})", r)
        if not y_sin.size == y_cos.size == ref.size:
            raise InputError(
                f"chunk {index}: the signals must have equal lengths, got sin {y_sin.size}, "
                f"cos {y_cos.size}, reference {ref.size}"
            )
        sums.add(y_sin, y_cos, ref)
    direct: DirectRSS | None = None
    if rescan is not None:
        again = rescan

        def direct(coef_k: FloatArray, order: int, direction: int) -> FloatArray:
            total = np.zeros(2)
            for s, c, r in again():
                channels = (as_signal("sin", s), as_signal("cos", c))
                total += residual_sums(direction * as_signal("reference", r), channels, order,
                                       coef_k)
            return total

    fit, _ = _fit_harmonic(sums, harmonics, max_harmonics, direct)
    emit_warnings(list(fit.warnings))
    return fit

