"""Seeded distortions at controlled distances from every boundary of the exact theory (issue 7).

Each member is ``(family, distance, Distortion)``; ``distance`` is the controlled parameter
(root distance from the unit circle, rotation past a tangency, amplitude of a small harmonic,
distance of the curve from the origin).
"""

from __future__ import annotations

import numpy as np

from quaderr import Distortion, angle_error


def _rotate(d: Distortion, angle: float) -> Distortion:
    return Distortion.from_laurent(d.laurent_coefficients() * np.exp(1j * angle))


def _base(rng: np.random.Generator, order: int) -> Distortion:
    return Distortion(
        cos_offset=rng.normal(0, 0.1), sin_offset=rng.normal(0, 0.1),
        sin_amplitude=rng.uniform(0.8, 1.2), sin_phase=rng.normal(0, 0.2),
        cos_harmonics={order: (rng.uniform(0.05, 0.3), rng.uniform(-np.pi, np.pi))},
    )


def from_roots(rng: np.random.Generator, order: int, n_inside: int, distance: float) -> Distortion:
    """``u^K z = (u - r0)(u^a - c1)(u^b - c2)``, ``a + b = 2K - 1``: one root ``distance`` from
    the unit circle, ``a`` roots evenly spread inside (modulus 0.3..0.8), ``b`` outside
    (1.3..2).  Sparse factors keep the coefficients O(1) and the curve O(1) away from r0."""
    inside_r0 = n_inside > 0 and (n_inside > 2 * order - 1 or rng.random() < 0.5)
    a = n_inside - (1 if inside_r0 else 0)
    b = 2 * order - 1 - a
    r0 = (1.0 + (-distance if inside_r0 else distance)) * np.exp(1j * rng.uniform(0, 2 * np.pi))
    c1 = rng.uniform(0.3, 0.8) ** a * np.exp(1j * rng.uniform(0, 2 * np.pi))
    c2 = rng.uniform(1.3, 2.0) ** b * np.exp(1j * rng.uniform(0, 2 * np.pi))
    poly = np.polynomial.polynomial
    f1 = np.zeros(a + 1, complex)
    f1[0], f1[-1] = -c1, 1.0
    f2 = np.zeros(b + 1, complex)
    f2[0], f2[-1] = -c2, 1.0
    coeffs = poly.polymul(poly.polymul([-r0, 1.0], f1), f2)
    coeffs = coeffs / np.max(np.abs(coeffs)) * rng.uniform(0.5, 2.0)
    return Distortion.from_laurent(coeffs)


def population(
    per_point: int, seed: int = 20261215, max_order: int = 15
) -> list[tuple[str, float, Distortion]]:
    rng = np.random.default_rng(seed)
    out: list[tuple[str, float, Distortion]] = []
    root_distances = [10.0**-k for k in range(1, 14)]
    for delta in root_distances:
        for _ in range(per_point):
            psi = rng.uniform(0, 2 * np.pi)
            s = rng.choice([-1.0, 1.0])
            r = 1 + s * delta
            offset = Distortion(cos_offset=r * np.cos(psi), sin_offset=r * np.sin(psi))
            out.append(("offset", delta, offset))
            out.append(("common", delta, Distortion(common_cos=-(1 + s * delta))))
            order = int(rng.integers(1, max_order + 1))
            n_in = order + 1 - int(rng.integers(0, 3))  # classes m = 0, 1, 2
            n_in = min(max(n_in, 1), 2 * order)
            out.append(("roots", delta, from_roots(rng, order, n_in, delta)))
    for j in range(6, 16):
        for _ in range(per_point):
            k = int(rng.integers(2, max_order + 1))
            base = _base(rng, 2)
            amp = 10.0**-j * rng.uniform(1, 9)
            harm = dict(base.sin_harmonics)
            harm[k] = (amp, rng.uniform(-np.pi, np.pi))
            out.append(("small harmonic", amp, base.replace(sin_harmonics=harm)))
    theta = np.linspace(0, 2 * np.pi, 1 << 16, endpoint=False)
    for j in range(3, 14):
        for _ in range(per_point):
            order = int(rng.integers(2, max_order + 1))
            base = _base(rng, order)
            e = angle_error(theta, base)
            i = int(np.argmax(e))
            # refine the maximum by a parabola through three samples
            y0, y1, y2 = angle_error(theta[[i - 1, i, (i + 1) % theta.size]], base)
            top = y1 + (y0 - y2) ** 2 / (8 * (2 * y1 - y0 - y2))
            s = rng.choice([-1.0, 1.0])
            out.append(("tangent", s * 10.0**-j, _rotate(base, np.pi - top + s * 10.0**-j)))
    for j in range(3, 13):
        for _ in range(per_point):
            order = int(rng.integers(2, max_order + 1))
            base = _base(rng, order)
            t0 = rng.uniform(0, 2 * np.pi)
            s0, c0 = base.signals(np.array(t0))
            psi = rng.uniform(0, 2 * np.pi)
            dist = 10.0**-j
            out.append(("origin", dist, base.replace(
                cos_offset=base.cos_offset - float(c0) + dist * np.cos(psi),
                sin_offset=base.sin_offset - float(s0) + dist * np.sin(psi))))
    # Orders 15 .. 31: the stationary polynomial Im(conj w w') then has degree 4K >= 60, where
    # the binomials of the half-angle transform pass 2^53 (docs/theory.md 6.2); a tiny top
    # harmonic next to order-one terms lost a stationary point there.  Then every winding class
    # at K = 15 (the "roots" family above draws only m = 0, 1, 2).  From a generator of their
    # own, so that the members above keep their draws and their indices.
    extra = np.random.default_rng(seed + 1)
    for j in range(4, 16):
        for _ in range(per_point):
            k = int(extra.integers(15, 32))
            base = _base(extra, 2)
            amp = 10.0**-j * extra.uniform(1, 9)
            channel = str(extra.choice(["cos", "sin"]))
            harm = dict(getattr(base, f"{channel}_harmonics"))
            harm[k] = (amp, extra.uniform(-np.pi, np.pi))
            out.append(("high small harmonic", amp, base.replace(**{f"{channel}_harmonics": harm})))
    distances = (0.2, 1e-4, 1e-9)
    for n_in in range(0, 2 * 15 + 1):
        for rep in range(per_point):
            dist = distances[(n_in + rep) % len(distances)]
            out.append(("winding K=15", dist, from_roots(extra, 15, n_in, dist)))
    return out
