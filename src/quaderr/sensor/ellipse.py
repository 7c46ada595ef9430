"""The ellipse fit: a Distortion from the signals alone (the Lissajous figure), with uncertainties.

:func:`fit_ellipse` (arrays in memory) and :func:`fit_ellipse_chunks` (a few passes over a
recording held in chunks, bounded memory) share one implementation: every step is a sum over
samples.  The algebraic start (Taubin moments and conic) is in :mod:`~quaderr.sensor.taubin`,
the shared least-squares helpers in :mod:`~quaderr.sensor.lstsq`.  Imports only numpy and scipy
(and the package's own model).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Iterable, Iterator
from dataclasses import dataclass

import numpy as np
import scipy.linalg
import scipy.optimize
from numpy.typing import ArrayLike, NDArray

from quaderr._errors import InputError
from quaderr.model.distortion import Distortion
from quaderr.model.error import wrap
from quaderr.sensor.lstsq import (
    ARC_BINS,
    FitResult,
    angle_histogram,
    as_signal,
    check_lengths,
    emit_warnings,
    ill_conditioned,
    partial_arc_warning,
    propagate,
    ratio_and_difference_stderr,
    stderr_of,
)
from quaderr.sensor.taubin import centred_moments, conic_to_parametric, taubin_conic

__all__ = [
    "EllipseFit",
    "fit_ellipse",
    "fit_ellipse_chunks",
]

FloatArray = NDArray[np.float64]


@dataclass(frozen=True, eq=False)
class EllipseFit(FitResult):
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
    bias_corrected : bool
        Whether the estimated ``O(sigma^2)`` bias was subtracted (see :func:`fit_ellipse`).
    """

    arc_coverage: float = 2 * math.pi
    iterations: int = 0
    bias_corrected: bool = False

    @property
    def angle_noise_rms(self) -> float:
        """Angle noise (rad rms): the per-channel noise over the mean amplitude."""
        d = self.distortion
        return self.noise_rms / (0.5 * (float(d.cos_amplitude) + float(d.sin_amplitude)))


# =========================================================================== ellipse fit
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
    buffer.  Also returns the histogram (:func:`angle_histogram`) of the foot angles ``t`` of
    every ``stride``-th sample (by global index; at least 65536 samples) and their number.
    """
    a0, b0, a1, b1, delta = (float(v) for v in p)
    sd, cd = math.sin(delta), math.cos(delta)
    acc = np.zeros(21)
    chunk = 1 << 14
    stride = max(1, n // 65536) if n > 4 * chunk else 1
    histogram = np.zeros(ARC_BINS, dtype=np.int64)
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
            histogram += angle_histogram(feet[:filled] + 0.5 * delta)
            filled = 0
        np.arctan2(sa[first::stride], ca[first::stride], out=feet[filled:filled + count])
        filled += count
        n_feet += count
        start = stop
    if start != n:
        raise InputError(
            f"the chunks changed between passes: {start} samples, the first pass had {n}"
        )
    histogram += angle_histogram(feet[:filled] + 0.5 * delta)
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


def _bias_step(
    p: FloatArray,
    jtj: FloatArray,
    histogram: NDArray[np.int64],
    n: int,
    n_feet: int,
    sigma2: float,
    exact_foot: bool,
) -> FloatArray:
    """The estimated ``O(sigma^2)`` bias of the geometric fit at ``p`` (see :func:`fit_ellipse`).

    Returns ``b = -(J^T J)^{-1} sum_i E[r_i J_i]``; the sum over samples is taken over the
    histogram of the feet (0.1 deg bins, the coefficients are smooth in the foot angle).
    """
    a1, b1, delta = (float(v) for v in p[2:])
    sd, cd = math.sin(delta), math.cos(delta)
    t = (np.arange(ARC_BINS) + 0.5) * (2 * math.pi / ARC_BINS)
    a = t - 0.5 * delta
    ca, sa = np.cos(a), np.sin(a)
    cp, sp = np.cos(a + delta), np.sin(a + delta)
    xp, yp = -a1 * sa, b1 * cp  # x'(a)
    xpp, ypp = -a1 * ca, -b1 * sp  # x''(a)
    speed2 = xp * xp + yp * yp
    speed = np.sqrt(speed2)
    nx, ny = yp / speed, -xp / speed  # outward unit normal
    kappa = (xp * ypp - yp * xpp) / (speed2 * speed)

    def jacobian(ca: FloatArray, sa: FloatArray, cp: FloatArray) -> FloatArray:
        sp_ = sa * cd + ca * sd
        xp_, yp_ = -a1 * sa, b1 * cp
        s_ = np.sqrt(xp_ * xp_ + yp_ * yp_)
        mx, my = yp_ / s_, -xp_ / s_
        return -np.array([mx, my, mx * ca, my * sp_, 0.5 * (mx * a1 * sa + my * b1 * cp)])

    jac = jacobian(ca, sa, cp)
    mean_r = 0.5 * kappa * sigma2  # E[r] at the exact foot: e_n + kappa e_t^2 / 2
    h = jac * mean_r
    if not exact_foot:
        # algebraic foot a = arg M^{-1}(X - centre), M = [[A1, 0], [B1 sin d, B1 cos d]]:
        # a - a0 = w . e with w = M^{-T} u_perp, the exact foot moves by x' . e / s^2.
        ux, uy = -sa, ca
        wx = ux / a1 - uy * sd / (a1 * cd)
        wy = uy / (b1 * cd)
        dx, dy = wx - xp / speed2, wy - yp / speed2
        mean_r = mean_r - 0.5 * kappa * speed2 * sigma2 * (dx * dx + dy * dy)
        step = 1e-5
        jp = jacobian(np.cos(a + step), np.sin(a + step), np.cos(a + delta + step))
        jm = jacobian(np.cos(a - step), np.sin(a - step), np.cos(a + delta - step))
        h = jac * mean_r + (jp - jm) / (2 * step) * (sigma2 * (wx * nx + wy * ny))
    total = h @ histogram.astype(np.float64) * (n / max(n_feet, 1))
    return -np.asarray(scipy.linalg.solve(jtj, total, assume_a="pos"), dtype=np.float64)


def _check_ellipse_options(max_iterations: int, foot_steps: int, bias_correction: bool) -> None:
    if not isinstance(bias_correction, (bool, np.bool_)):
        raise TypeError(f"bias_correction must be a bool, got {bias_correction!r}")
    if isinstance(max_iterations, bool) or not isinstance(max_iterations, int) or (
        max_iterations < 1
    ):
        raise InputError(f"max_iterations must be an integer >= 1, got {max_iterations!r}")
    if isinstance(foot_steps, bool) or not isinstance(foot_steps, int) or foot_steps < 0:
        raise InputError(f"foot_steps must be an integer >= 0, got {foot_steps!r}")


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
                y = as_signal(f"sin (chunk {index})", s)
                x = as_signal(f"cos (chunk {index})", c)
                if x.size != y.size:
                    raise InputError(
                        f"chunk {index}: sin and cos must have equal lengths, got {y.size} and "
                        f"{x.size}"
                    )
            else:
                y = np.asarray(s, dtype=np.float64)
                x = np.asarray(c, dtype=np.float64)
            yield x, y


def _fit_ellipse(
    pairs: Callable[[], Iterable[tuple[FloatArray, FloatArray]]],
    max_iterations: int,
    foot_steps: int,
    residuals: FloatArray | None,
    bias_correction: bool = True,
) -> EllipseFit:
    """The ellipse fit over passes of ``pairs()``; warnings are listed, not yet emitted.

    Passes: centre, scale and Taubin moments, then one per Gauss-Newton iteration.
    """
    n, mx, my, scale, radius, moments = centred_moments(pairs())
    if not radius > 1e-12 * max(1.0, abs(mx), abs(my)):
        raise InputError("degenerate ellipse: the signals do not vary (all samples equal)")
    conic = taubin_conic(moments)
    u0, v0, a1, b1, delta = conic_to_parametric(conic)
    p = np.array([mx + scale * u0, my + scale * v0, scale * a1, scale * b1, delta])
    messages: list[str] = []
    converged = False
    iterations = 0
    jtj = np.eye(5)
    rss = 0.0
    histogram = np.zeros(ARC_BINS, dtype=np.int64)
    n_feet = n
    for iterations in range(1, max_iterations + 1):  # noqa: B007
        jtj, jtr, rss, histogram, n_feet = _ellipse_pass(pairs(), n, p, residuals, foot_steps)
        try:
            step = scipy.linalg.solve(jtj, jtr, assume_a="pos")
        except (np.linalg.LinAlgError, ValueError):
            raise InputError(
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
        raise InputError("degenerate ellipse: the refined ellipse has collapsed")
    # residuals and J^T J are those of the last pass, within 1e-3 standard errors of p.
    sigma2 = rss / max(n - 5, 1)
    cov5 = np.asarray(np.linalg.pinv(jtj) * sigma2, dtype=np.float64)
    if bias_correction:
        p = p - _bias_step(p, jtj, histogram, n, n_feet, sigma2, foot_steps > 0)
    covered, message = partial_arc_warning(histogram, n_feet, "the recording")
    if message:
        messages.append(message)
    cond = np.linalg.cond(jtj)
    if cond > 1e12:
        messages.append(ill_conditioned(
            f"the ellipse fit is ill-conditioned (condition number {cond:.2g})"))
    names = ("cos_offset", "sin_offset", "cos_amplitude", "sin_amplitude", "cos_phase",
             "sin_phase")
    is_phase = np.array([False, False, False, False, True, True])
    values, cov = propagate(_ellipse_distortion, p, cov5, is_phase)

    stderr = stderr_of(names, cov)
    stderr.update(ratio_and_difference_stderr(_ellipse_distortion, p, cov5))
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
        bias_corrected=bool(bias_correction),
    )


def fit_ellipse(
    sin: ArrayLike,
    cos: ArrayLike,
    *,
    max_iterations: int = 20,
    foot_steps: int = 0,
    bias_correction: bool = True,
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
    bias_correction : bool
        Subtract the estimated ``O(sigma^2)`` bias of the geometric fit (default; see Notes).
        ``EllipseFit.bias_corrected`` states whether it was applied.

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
    their rms radius; a Taubin fit (see :func:`~quaderr.sensor.taubin.taubin_conic`) gives the
    conic, converted to ``(A0, B0, A1, B1, delta = phi_s - phi_c)`` via
    ``X^T Q X = 1``, ``Q = [[1/A1^2, -sin(delta)/(A1 B1)], [., 1/B1^2]] / cos^2(delta)``.
    Gauss-Newton then minimises the sum of squared orthogonal distances ``r_i``: each sample's
    foot ``t_i`` is found by Newton's method and ``dr_i/dp = -n_i . dx/dp`` at fixed ``t_i``
    (variable projection; ``dr/dt = 0`` at the foot).  The covariance is
    ``s^2 (J^T J)^{-1}`` with ``s^2 = sum r^2 / (N - 5)``, propagated to the Distortion fields.

    The geometric fit is biased by ``O(sigma^2)`` (per-sample angles are nuisance parameters,
    so the bias does not shrink with ``N``; its size over the standard error grows like
    ``sigma sqrt(N)``).  With ``bias_correction`` the estimated first-order bias is subtracted
    (the idea of Kanatani's hyper-accurate correction, derived for this parametrisation).  The
    fit solves ``sum_i r_i J_i = 0``; to second order in the noise ``e = e_n n + e_t T``
    (isotropic, variance ``sigma^2`` per channel) at the true parameters::

        b = -(J^T J)^{-1} sum_i E[r_i J_i],      p_corrected = p - b
        exact foot:      r = e_n + kappa e_t^2 / 2,   E[r J] = J kappa sigma^2 / 2
        algebraic foot:  a - a_0 = w . e,  w = M^{-T} u_perp,  M = [[A1, 0], [B1 sin d, B1 cos d]]
                         r = e_n + kappa (e_t^2 - s^2 ((w - x'/s^2) . e)^2) / 2
                         E[r J] = J kappa sigma^2 (1 - s^2 |w - x'/s^2|^2) / 2
                                  + (dJ/da) sigma^2 (w . n)

    with the curvature ``kappa = (x' y'' - y' x'') / s^3``, the speed ``s = |x'(a)|``, the
    outward normal ``n``, ``u_perp = (-sin a, cos a)`` and ``sigma^2 = s^2`` (the noise
    estimate above).  For a circle this is the known ``b_R = sigma^2 / (2 R)``.  The sum over
    samples is taken over the histogram of the feet (0.1 deg bins); the terms neglected are
    ``O(sigma^4)`` and ``O(sigma^2 / N)``.  The covariance is unchanged (the correction moves
    ``p`` by a deterministic ``O(sigma^2)``).  It assumes noise independent of the signal with
    equal variance in both channels (any distribution: only second moments enter); unequal
    channel noise, or an undithered coarse ADC whose error is a deterministic function of the
    signal, leave errors it does not remove.

    Signals alone cannot determine: the common phase (the zero of the angle; fixed here by
    ``arg gamma_1 = 0``), the absolute scale (the amplitudes are in recording units and the
    angle error depends only on ratios), the common signals ``Delta_c, Delta_s`` (they look
    like amplitude and phase changes) and the input harmonics (an ellipse has none).
    """
    y = as_signal("sin", sin)
    x = as_signal("cos", cos)
    n = check_lengths(sin=y, cos=x)
    _check_ellipse_options(max_iterations, foot_steps, bias_correction)
    fit = _fit_ellipse(_PairSource(lambda: [(y, x)], checked=True), max_iterations, foot_steps,
                       np.empty(n), bias_correction)
    emit_warnings(list(fit.warnings))
    return fit


def fit_ellipse_chunks(
    make_chunks: Callable[[], Iterable[tuple[ArrayLike, ArrayLike]]],
    *,
    max_iterations: int = 20,
    foot_steps: int = 0,
    bias_correction: bool = True,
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
    bias_correction : bool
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
    _check_ellipse_options(max_iterations, foot_steps, bias_correction)
    fit = _fit_ellipse(_PairSource(make_chunks, checked=False), max_iterations, foot_steps,
                       None, bias_correction)
    emit_warnings(list(fit.warnings))
    return fit
