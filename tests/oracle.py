"""An independent high-precision oracle for the angle error (mpmath, 30 digits; no quaderr.model).

From the float64 parameters of one Distortion (taken exactly) it builds ``w = z e^{-i theta}`` in
mpmath and gives:

* ``error(theta)``: ``Arg w`` at the float angles, the wrapped error by definition;
* ``crossings``: every real zero of ``Im w`` with ``Re w < 0`` (``mp.polyroots`` on the crossing
  polynomial), i.e. the jumps of the wrapped error;
* ``spectrum``: DC, H_1..H_n and rms by Gauss-Legendre quadrature on the pieces between the
  jumps, with breakpoints graded geometrically towards every complex singularity close to the
  real axis (roots of ``u^K z`` near the unit circle, complex zeros of ``Im w`` near it);
* ``extrema``: sup and inf of the wrapped error (+-pi at a crossing, else the quadrature nodes'
  best values refined by ``mp.findroot`` on ``d eps / d theta``).
"""

from __future__ import annotations

import functools
import inspect
import itertools
from dataclasses import dataclass

import mpmath as mp
import numpy as np

from quaderr import Distortion

DPS = 30
GL_POINTS = 24


@functools.cache
def _gauss_legendre(n: int, dps: int) -> tuple[list[mp.mpf], list[mp.mpf]]:
    """Gauss-Legendre nodes and weights on [-1, 1] at ``dps`` digits (computed once)."""
    with mp.workdps(dps):
        x, w = mp.gauss_quadrature(n, "legendre")
        return list(x), list(w)


def _gammas(d: Distortion) -> dict[int, mp.mpc]:
    """Laurent coefficients of z from the float parameters, in mpmath (cf. Distortion docs)."""
    f = {name: mp.mpf(float(getattr(d, name))) for name in (
        "cos_offset", "sin_offset", "cos_amplitude", "sin_amplitude", "cos_phase", "sin_phase",
        "common_cos", "common_sin")}
    half = mp.mpf(1) / 2
    g: dict[int, mp.mpc] = {}
    g[0] = mp.mpc(f["cos_offset"], f["sin_offset"])
    e_c, e_s = mp.expj(f["cos_phase"]), mp.expj(f["sin_phase"])
    one_i, one_mi = mp.mpc(1, 1), mp.mpc(1, -1)
    g[1] = half * (f["cos_amplitude"] * e_c + f["sin_amplitude"] * e_s) + half * one_i * f[
        "common_cos"] + half * one_mi * f["common_sin"]
    g[-1] = half * (f["cos_amplitude"] * mp.conj(e_c) - f["sin_amplitude"] * mp.conj(e_s)) + (
        half * one_i * f["common_cos"] - half * one_mi * f["common_sin"])
    for k, (a, p) in d.cos_harmonics.items():
        term = mp.mpf(float(a)) * mp.expj(mp.mpf(float(p)))
        g[k] = g.get(k, mp.mpc(0)) + half * term
        g[-k] = g.get(-k, mp.mpc(0)) + half * mp.conj(term)
    for k, (b, p) in d.sin_harmonics.items():
        term = mp.mpf(float(b)) * mp.expj(mp.mpf(float(p)))
        g[k] = g.get(k, mp.mpc(0)) + half * term
        g[-k] = g.get(-k, mp.mpc(0)) - half * mp.conj(term)
    return g


_POLYROOTS_ASC = "asc" in inspect.signature(mp.polyroots).parameters
_POLYROOTS_INIT = "roots_init" in inspect.signature(mp.polyroots).parameters


def _rebuilds(coeffs_asc: list[mp.mpc], roots: list[mp.mpc], tol: mp.mpf) -> bool:
    """Whether ``prod (x - r)`` is ``p(x)/lead`` to ``tol`` of the size of its terms
    (``prod (x + |r|)``): true for p's roots with multiplicity; false for a Durand-Kerner fixed
    point with two approximations on one root, which leaves another root out."""
    prod, size = [mp.mpc(1)], [mp.mpf(1)]
    for r in roots:
        prod, size = [mp.mpc(0), *prod], [mp.mpf(0), *size]
        for k in range(len(prod) - 1):
            prod[k] -= r * prod[k + 1]
            size[k] += abs(r) * size[k + 1]
    lead = coeffs_asc[-1]
    return all(abs(a - c / lead) <= tol * (s + abs(c / lead))
               for a, s, c in zip(prod, size, coeffs_asc, strict=True))


def mp_polyroots(coeffs_asc: list[mp.mpc], *, maxsteps: int, extraprec: int) -> list[mp.mpc]:
    """``mp.polyroots`` (Durand-Kerner to the working precision), started at float64 roots.

    The stopping rule is mpmath's own (every correction below the working epsilon), so the
    roots are as accurate as from mpmath's default start; the float64 start only saves steps
    (the oracle's constructor was 0.9 s per member, almost all of it here).  Such a fixed point
    is accepted only if the roots rebuild the polynomial to ``10^(10 - dps)`` of the size of
    its terms (:func:`_rebuilds`); otherwise, or if
    the float64 roots are not finite and distinct, mpmath's default start is used.
    """
    def solve(init: list[mp.mpc] | None) -> list[mp.mpc]:
        options: dict[str, object] = {"maxsteps": maxsteps, "extraprec": extraprec}
        if init is not None:
            options["roots_init"] = init
        if _POLYROOTS_ASC:  # mpmath >= 1.4 deprecates the descending order
            return mp.polyroots(coeffs_asc, asc=True, **options)
        return mp.polyroots(coeffs_asc[::-1], **options)

    if _POLYROOTS_INIT and len(coeffs_asc) > 2:
        lead = coeffs_asc[-1]
        with np.errstate(all="ignore"):
            start = np.polynomial.polynomial.polyroots(
                np.array([complex(c / lead) for c in coeffs_asc]))
        if np.all(np.isfinite(start)) and np.unique(start).size == start.size:
            try:
                roots = solve([mp.mpc(r) for r in start])
            except mp.NoConvergence:
                roots = None
            if roots is not None:
                tol = mp.mpf(10) ** (10 - mp.mp.dps)  # the roots carry the working precision
                with mp.extraprec(extraprec):
                    if _rebuilds(coeffs_asc, roots, tol):
                        return roots
    return solve(None)


def _real_circle_roots(
    coeffs_asc: list[mp.mpc],
) -> tuple[list[mp.mpf], list[tuple[mp.mpf, mp.mpf]]]:
    """Roots of a polynomial: arguments of those on |u| = 1, and (arg, distance) of the rest."""
    while coeffs_asc and coeffs_asc[-1] == 0:
        coeffs_asc = coeffs_asc[:-1]
    lead = 0
    while lead < len(coeffs_asc) and coeffs_asc[lead] == 0:
        lead += 1
    coeffs_asc = coeffs_asc[lead:]
    if len(coeffs_asc) < 2:
        return [], []
    roots = mp_polyroots(coeffs_asc, maxsteps=400, extraprec=120)
    on, off = [], []
    for r in roots:
        dist = abs(abs(r) - 1)
        if dist < mp.mpf(10) ** (-DPS + 8):
            on.append(mp.arg(r) % (2 * mp.pi))
        else:
            off.append((mp.arg(r) % (2 * mp.pi), dist))
    return on, off


@dataclass
class Oracle:
    """High-precision reference for one distortion."""

    d: Distortion

    def __post_init__(self) -> None:
        assert self.d.batch_shape == ()
        with mp.workdps(DPS):
            self.g = _gammas(self.d)
            self.order = max(abs(k) for k in self.g)
            k_max = self.order
            # Im w = sum_p c_p u^p, c_p = (d_p - conj d_-p)/(2i), d_p = gamma_{p+1}.
            dcoef = {p: self.g.get(p + 1, mp.mpc(0)) for p in range(-k_max - 1, k_max + 2)}
            self.c = {p: (dcoef[p] - mp.conj(dcoef[-p])) / mp.mpc(0, 2)
                      for p in range(-k_max - 1, k_max + 2)}
            on, off = _real_circle_roots([self.c[p] for p in range(-k_max - 1, k_max + 2)])
            self.crossings: list[tuple[mp.mpf, int]] = []
            for t in on:
                t = mp.findroot(lambda x: self.im_w(x), t)
                w = self.w(t)
                if mp.re(w) < 0:
                    slope = mp.diff(self.im_w, t)
                    self.crossings.append((t % (2 * mp.pi), 1 if slope > 0 else -1))
            self.crossings.sort()
            z_on, z_off = _real_circle_roots(
                [self.g.get(k, mp.mpc(0)) for k in range(-k_max, k_max + 1)])
            assert not z_on, "the oracle does not handle curves exactly through the origin"
            self.singular = [(t, dist) for t, dist in off + z_off if dist < 0.1]
            self.min_root_distance = min([dist for _, dist in z_off], default=mp.inf)

    # -------------------------------------------------------------- pointwise
    def w(self, theta: mp.mpf) -> mp.mpc:
        """Horner in u = e^{i theta}: w = u^{-K-1} sum_k gamma_k u^{k+K}."""
        u = mp.expj(theta)
        value = mp.mpc(0)
        for k in range(self.order, -self.order - 1, -1):
            value = value * u + self.g.get(k, 0)
        return value * mp.expj(-(self.order + 1) * theta)

    def im_w(self, theta: mp.mpf) -> mp.mpf:
        return mp.im(self.w(theta))

    def eps(self, theta: mp.mpf) -> mp.mpf:
        return mp.arg(self.w(theta))

    def error(self, theta: np.ndarray) -> np.ndarray:
        """Wrapped error at float64 angles, rounded to float64 at the end."""
        with mp.workdps(DPS):
            return np.array([float(self.eps(mp.mpf(float(t)))) for t in np.ravel(theta)])

    # -------------------------------------------------------------- quadrature
    def _breakpoints(self) -> list[mp.mpf]:
        two_pi = 2 * mp.pi
        points = [two_pi * j / 32 for j in range(32)]
        points += [t for t, _ in self.crossings]
        for t, dist in self.singular:
            points.append(t)
            step = max(dist, mp.mpf(10) ** (-DPS + 5))
            while step < 0.1:
                points += [(t + step) % two_pi, (t - step) % two_pi]
                step *= 4
        points = sorted(set(p % two_pi for p in points))
        return points

    @functools.cached_property
    def _quadrature(self) -> tuple[list[mp.mpf], list[mp.mpf], list[mp.mpf]]:
        """Nodes, weights and ``eps`` at the nodes (computed once; spectrum and extrema use
        the same ones)."""
        with mp.workdps(DPS):
            nodes, weights = self._nodes()
            return nodes, weights, [self.eps(t) for t in nodes]

    def _nodes(self) -> tuple[list[mp.mpf], list[mp.mpf]]:
        x, wts = _gauss_legendre(GL_POINTS, DPS)
        points = self._breakpoints()
        ends = [*points, points[0] + 2 * mp.pi]
        nodes, weights = [], []
        for a, b in itertools.pairwise(ends):
            if b - a <= 0:
                continue
            half = (b - a) / 2
            mid = (a + b) / 2
            nodes += [mid + half * xi for xi in x]
            weights += [half * wi for wi in wts]
        return nodes, weights

    def spectrum(self, n_harmonics: int) -> tuple[float, np.ndarray, float]:
        """DC, H_1..H_n (sine convention, complex) and rms, to ~1e-20 rad."""
        with mp.workdps(DPS):
            nodes, weights, values = self._quadrature
            dc = mp.mpf(0)
            ms = mp.mpf(0)
            x_n = [mp.mpc(0)] * n_harmonics
            for t, wt, e in zip(nodes, weights, values, strict=True):
                dc += wt * e
                ms += wt * e * e
                rot = mp.expj(-t)
                p = wt * e
                for n in range(n_harmonics):
                    p *= rot
                    x_n[n] += p
            scale = 1 / (2 * mp.pi)
            harm = np.array([complex(mp.mpc(0, 2) * v * scale) for v in x_n])
            return float(dc * scale), harm, float(mp.sqrt(ms * scale))

    # -------------------------------------------------------------- extrema
    def extrema(self) -> tuple[float, float]:
        """(sup eps, inf eps) of the wrapped error."""
        with mp.workdps(DPS):
            if self.crossings:
                return float(mp.pi), float(-mp.pi)
            nodes, _, values = self._quadrature
            order = np.argsort(np.array([float(v) for v in values]))

            def slope(t: mp.mpf) -> mp.mpf:
                return mp.diff(self.eps, t)

            out = []
            for picks in (order[::-1][:4], order[:4]):
                best = [values[i] for i in picks]
                for i in picks:
                    try:
                        bracket = (nodes[max(i - 1, 0)], nodes[min(i + 1, len(nodes) - 1)])
                        t = mp.findroot(slope, bracket, solver="anderson")
                        best.append(self.eps(t))
                    except (ValueError, ZeroDivisionError):
                        pass
                out.append(best)
            return float(max(out[0])), float(min(out[1]))
