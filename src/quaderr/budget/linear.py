"""First-order (linearised) worst case and RSS, from the small-distortion law of the theory.

The first-order law (theory.md section 5, in the general form that ``fit_error`` uses): with
``w = z e^{-i theta} = gamma_1 + sum_{k != 1} gamma_k e^{i (k-1) theta}``,

    eps(theta) ~ arg gamma_1 + Im( sum_{k != 1} (gamma_k / gamma_1) e^{i (k-1) theta} ),

which for ``A1 = B1 = 1`` is section 5's ``B0 cos - A0 sin + ((B1-A1)/2) sin 2theta +
(phi_s+phi_c)/2 + ((phi_s-phi_c)/2) cos 2theta``.  This module linearises that law at the
spec's nominal point, ``eps ~ e_0(theta) + sum_j x_j g_j(theta)``, and stacks the tolerances the
way vendor application notes do.  It is an approximation on purpose: the budget prints it
beside the exact worst case so that its error is visible.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from quaderr.budget.spec import BudgetSpec
from quaderr.model import Distortion

__all__ = ["FirstOrder", "first_order", "first_order_error"]

FloatArray = NDArray[np.float64]

#: Angles on which the (low-degree, smooth) linear waveforms are evaluated.
_GRID = 4096


def first_order_error(d: Distortion, theta: FloatArray) -> FloatArray:
    """The first-order law ``arg gamma_1 + Im(sum_{k != 1} gamma_k/gamma_1 e^{i(k-1)theta})``.

    Parameters
    ----------
    d : Distortion
        Batch shape ``B``.
    theta : ndarray, shape ``(n,)``

    Returns
    -------
    ndarray, shape ``(*B, n)``, radians
    """
    gamma = d.laurent_coefficients()
    order = (gamma.shape[-1] - 1) // 2
    g1 = gamma[..., order + 1]
    out = np.broadcast_to(np.angle(g1)[..., None], (*g1.shape, theta.size)).copy()
    for j in range(gamma.shape[-1]):
        k = j - order
        if k == 1:
            continue
        ratio = gamma[..., j] / g1
        out += np.imag(ratio[..., None] * np.exp(1j * (k - 1) * theta))
    return out


@dataclass(frozen=True)
class FirstOrder:
    """The linearised budget (radians).

    Attributes
    ----------
    worst_case : float
        Worst case of the linear model over the box, for the peak
        ``max_theta |e_c| + sum_j r_j |g_j|``, for the peak-to-peak
        ``max_{a,b} e_c(a) - e_c(b) + sum_j r_j |g_j(a) - g_j(b)|``, for the rms its largest
        value over the corners (it is convex in the offsets).
    rss : float
        ``M(e_c) + sqrt(sum_j M(r_j g_j)^2)``, the root-sum-square of the contributions.
    nominal : float
        Metric of the linear model at the box centre, ``M(e_c)``.
    contributions : dict
        Key -> ``M(r_j g_j)``, each tolerance's first-order contribution.
    """

    worst_case: float
    rss: float
    nominal: float
    contributions: dict[str, float]

    @property
    def worst_case_deg(self) -> float:
        """Linear worst case in degrees."""
        return math.degrees(self.worst_case)

    @property
    def rss_deg(self) -> float:
        """RSS in degrees."""
        return math.degrees(self.rss)


def _metric(wave: FloatArray, metric: str) -> FloatArray:
    if metric == "peak":
        return np.asarray(np.max(np.abs(wave), axis=-1))
    if metric == "peak_to_peak":
        return np.asarray(np.ptp(wave, axis=-1))
    return np.asarray(np.sqrt(np.mean(wave**2, axis=-1)))


def _linear_peak_to_peak(centred: FloatArray, parts: FloatArray, step: int = 4) -> float:
    """``max_s [max e - min e]`` of ``e = e_c + sum_j s_j p_j``, ``|s_j| <= 1``.

    Equal to ``max_{a,b} e_c(a) - e_c(b) + sum_j |p_j(a) - p_j(b)|`` over angle pairs, taken
    on every ``step``-th angle (1024 of the 4096) in blocks of rows.
    """
    e = centred[::step]
    p = parts[:, ::step]
    best = -np.inf
    for start in range(0, e.size, 128):
        rows = slice(start, start + 128)
        value = e[rows, None] - e[None, :]
        value = value + np.sum(np.abs(p[:, rows, None] - p[:, None, :]), axis=0)
        best = max(best, float(value.max()))
    return best


def _linear_rms(centred: FloatArray, parts: FloatArray) -> float:
    """``max_s rms(e_c + sum_j s_j p_j)``, ``|s_j| <= 1``: convex, so at a corner of the box.

    ``rms^2 = c + 2 b.s + s^T Q s`` with the Gram matrix ``Q``; all ``2^m`` corners up to 16
    keys, beyond that the best of 2^16 random corners improved by single flips.
    """
    n = centred.size
    q = parts @ parts.T / n
    b = parts @ centred / n
    c = float(centred @ centred / n)
    m = b.size
    if m <= 16:
        corners = 1.0 - 2.0 * ((np.arange(2**m)[:, None] >> np.arange(m)) & 1)
    else:
        rng = np.random.default_rng(0)
        corners = rng.choice([-1.0, 1.0], size=(2**16, m))
    values = c + 2.0 * corners @ b + np.einsum("ij,jk,ik->i", corners, q, corners)
    s = corners[int(np.argmax(values))].copy()
    best = float(values.max())
    improved = m > 16
    while improved:
        improved = False
        for j in range(m):
            s[j] = -s[j]
            value = c + 2.0 * s @ b + s @ q @ s
            if value > best + 1e-18:
                best, improved = float(value), True
            else:
                s[j] = -s[j]
    return math.sqrt(max(best, 0.0))


def first_order(spec: BudgetSpec) -> FirstOrder:
    """The first-order worst case and RSS of a spec.

    Notes
    -----
    With the box ``x_j in [lo_j, hi_j]``, centre ``c_j`` and half-width ``r_j``, the law above
    is linearised at nominal by central differences, ``g_j = d eps_1 / d x_j`` (exact to
    ~1e-10 for this smooth closed form), and ``e_c = eps_1(0) + sum_j c_j g_j``.  For ``normal``
    the half-width is 3 sigma (as in the exact worst case).  The linear model is a
    trigonometric polynomial of low degree; it is sampled on 4096 angles.
    """
    theta = np.linspace(0.0, 2.0 * np.pi, _GRID, endpoint=False)
    keys = spec.keys
    lo = np.array([spec.tolerances[k].lo for k in keys])
    hi = np.array([spec.tolerances[k].hi for k in keys])
    centre, half = 0.5 * (lo + hi), 0.5 * (hi - lo)
    step = np.maximum(1e-6 * np.maximum(half, 1e-3), 1e-9)
    m = len(keys)
    # rows: nominal, then +step_j and -step_j for each key
    offsets = {k: np.zeros(2 * m + 1) for k in keys}
    for j, k in enumerate(keys):
        offsets[k][1 + j] = step[j]
        offsets[k][1 + m + j] = -step[j]
    waves = first_order_error(spec.distortion(offsets), theta)
    base = waves[0]
    grads = (waves[1 : m + 1] - waves[m + 1 :]) / (2.0 * step[:, None])
    centred = base + centre @ grads
    parts = half[:, None] * grads
    nominal = float(_metric(centred, spec.metric))
    contributions = _metric(parts, spec.metric)
    if spec.metric == "peak":
        worst = float(np.max(np.abs(centred) + np.sum(np.abs(parts), axis=0)))
    elif spec.metric == "peak_to_peak":
        worst = _linear_peak_to_peak(centred, parts)
    else:
        worst = _linear_rms(centred, parts)
    rss = nominal + float(np.sqrt(np.sum(contributions**2)))
    return FirstOrder(
        worst_case=worst,
        rss=rss,
        nominal=nominal,
        contributions={k: float(c) for k, c in zip(keys, contributions, strict=True)},
    )
