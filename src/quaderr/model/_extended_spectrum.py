"""The DC, harmonics and rms of one distortion at 40 digits, with proven bounds (theory.md 6.9).

The escalation path of the spectrum (:mod:`quaderr.model._escalate_spectrum`): the float64
formulas of :mod:`quaderr.model.theory`, every step from the exact parameters in mpmath, built on
the coefficients, evaluations and root finder of :mod:`quaderr.model._extended`.  It and that
module alone import mpmath (pyproject's ``mpmath-contained`` contract); callers import it lazily.
mpmath's precision is process-global: :func:`spectrum_mp` holds ``_extended.LOCK`` throughout.
"""

from __future__ import annotations

from dataclasses import dataclass

import mpmath as mp
import numpy as np
from numpy.typing import NDArray

from quaderr.model._extended import (
    DEFAULT_DPS,
    LOCK,
    laurent_coefficients_mp,
    polynomial_roots_mp,
    w_mp,
)
from quaderr.model.distortion import SCALAR_FIELDS, Distortion

__all__ = ["COEFF_ULPS", "ExactSpectrum", "coefficient_errors", "spectrum_mp"]


#: Absolute rounding of a Laurent coefficient at ``prec`` bits, in units of ``2^-prec`` times
#: the sum of the magnitudes of its terms (:func:`_term_scales`): ``gamma_+-1`` is a sum of four
#: terms (amplitudes times ``e^{i phi}``: ``expj`` and a complex product, <= 4 ulps of the term;
#: the common signals times ``(1 +- i)/2``, exact), ``gamma_+-k`` of one or two, and each
#: addition rounds by at most an ulp of a partial sum no larger than that sum, so 16 ulps cover
#: every coefficient (``coefficient_errors`` adds an ulp of the value).
COEFF_ULPS = 16


@dataclass(frozen=True)
class ExactSpectrum:
    """DC, harmonics and rms of one distortion from its exact parameters (radians, float64).

    Attributes
    ----------
    dc : float
        ``C0``, rounded to float64 from the extended computation.
    harmonics : complex ndarray, shape ``(n_harmonics,)``
        ``H_n`` (sine convention), rounded to float64.
    rms : float
        ``sqrt(mean eps^2)``.
    bound, rms_bound : float
        Bounds on the error of the extended DC and every ``H_n``, and of the rms, before the
        rounding to float64 (radians).
    undecided : str
        Empty when every root's side of the unit circle, every crossing and its direction were
        decided at ``dps`` digits; else why not (the member is then left to float64).
    distance : float
        ``|w|`` at the argument of the root of ``u^K z`` nearest the unit circle (about how close
        the curve passes to the origin), in units of ``S`` (the parameters' magnitudes).
    """

    dc: float
    harmonics: NDArray[np.complex128]
    rms: float
    bound: float
    rms_bound: float
    undecided: str
    distance: float


def _parameter_scale(d: Distortion) -> mp.mpf:
    """``S``: the magnitudes of the parameters that enter the coefficients (not the phases)."""
    return mp.fsum(_term_scales(d))


def _term_scales(d: Distortion) -> list[mp.mpf]:
    """Per coefficient ``gamma_{j-K}``: the sum of the magnitudes of the terms it is built from.

    Its rounding at ``prec`` bits is at most ``COEFF_ULPS 2^-prec`` times that (the formulas of
    :func:`laurent_coefficients_mp`): ``|A0| + |B0|`` for ``gamma_0``, ``|A1| + |B1| + |dc| +
    |ds|`` for ``gamma_+-1``, ``|a_k| + |b_k|`` for ``gamma_+-k``.
    """
    order = d.max_order
    scales = [mp.mpf(0)] * (2 * order + 1)
    value = {name: abs(float(getattr(d, name))) for name in SCALAR_FIELDS}
    scales[order] = mp.mpf(value["cos_offset"]) + value["sin_offset"]
    first = mp.mpf(value["cos_amplitude"]) + value["sin_amplitude"] + value["common_cos"] + value[
        "common_sin"]
    scales[order + 1] += first
    scales[order - 1] += first
    for harmonics in (d.cos_harmonics, d.sin_harmonics):
        for k, (amplitude, _) in harmonics.items():
            scales[order + k] += abs(float(amplitude))
            scales[order - k] += abs(float(amplitude))
    return scales


def coefficient_errors(d: Distortion, gamma: list[mp.mpc]) -> list[mp.mpf]:
    """Bounds on the absolute rounding of each ``gamma_k`` of :func:`laurent_coefficients_mp`.

    ``COEFF_ULPS 2^-prec`` times the sum of the magnitudes of its terms (:func:`_term_scales`),
    plus an ulp of its value, at the current precision (call inside ``mpmath.workdps``).
    """
    unit = mp.mpf(2) ** (-mp.mp.prec)
    return [COEFF_ULPS * unit * t + unit * abs(g)
            for t, g in zip(_term_scales(d), gamma, strict=True)]


def _horner(coeffs: list[mp.mpc], u: mp.mpc) -> mp.mpc:
    value = mp.mpc(0)
    for c in reversed(coeffs):
        value = value * u + c
    return value


def _expand(lead: mp.mpc, roots: list[mp.mpc]) -> list[mp.mpc]:
    """Ascending coefficients of ``lead prod_k (u - roots[k])`` (at the current precision)."""
    coeffs = [lead]
    for r in roots:
        grown = [mp.mpc(0)] * (len(coeffs) + 1)
        for i, c in enumerate(coeffs):
            grown[i + 1] += c
            grown[i] -= c * r
        coeffs = grown
    return coeffs


#: Most steps of the radius iteration of :func:`_roots_and_radii` (each multiplies the radius by
#: at least ``1 + 2^-20``; they converge in 2 .. 5 in every case tried).
RADIUS_STEPS = 60


def _roots_and_radii(
    coeffs: list[mp.mpc], errors: list[mp.mpf], dps: int
) -> tuple[list[mp.mpc], list[mp.mpf], list[int]]:
    """Roots of ``sum_j coeffs[j] u^j`` (no zero end coefficients), a radius and partner for each.

    Every coefficient ``j`` of the exact polynomial ``q`` is known to ``errors[j]`` (absolute).
    The radii are certified by Rouche's theorem, with no first-order step: the computed roots
    ``r_k`` are the exact roots of ``p~ = lead prod_k (u - r_k)``, whose coefficients differ from
    ``coeffs`` by ``disc_j`` (expanded at ``2 dps`` digits, plus a bound on that expansion's own
    rounding), so ``q = p~ + e`` with ``|e_j| <= E_j = errors[j] + disc_j``.  On the circle
    ``|u - r| = rho`` (``rho`` no root distance ``d_k = |r - r_k|``),
    ``|p~(u)| >= |lead| rho prod_{d_k < rho} (rho - d_k) prod_{d_k > rho} (d_k - rho) = L`` and
    ``|e(u)| <= sum_j E_j (|r| + rho)^j = E``; where ``L > E`` the disk holds as many roots of ``q``
    as of ``p~``.  The radius starts from the pair formula of docs/theory.md 6.8 and grows until
    that holds, the disk holding ``r`` alone (a lone root; radius below half the distance to every
    other root) or ``r`` and its nearest root (a pair, whose two disks must then hold each other's
    root).  The units (lone disks, pairs' unions) must be disjoint: then each holds exactly its
    roots of ``q`` (they are ``n`` in all, the leading coefficient being certified nonzero), which
    pairs every root of ``q`` with a computed root within its radius.

    Raises
    ------
    ArithmeticError
        Where no radius is certified so (three or more roots within reach of each other, or
        overlapping units): the caller leaves the member to float64, with its warning.
    """
    init = None
    values = np.array([complex(c) for c in coeffs])
    if np.all(np.isfinite(values)) and values[-1] != 0 and values[0] != 0:
        start = np.roots(values[::-1])
        if start.size == len(coeffs) - 1 and np.all(np.isfinite(start)):
            init = [complex(r) for r in start]
    roots = polynomial_roots_mp(coeffs, dps=dps, init=init)
    n = len(roots)
    with mp.workdps(2 * dps):
        fine = mp.mpf(2) ** (-mp.mp.prec)
        built = _expand(coeffs[-1], roots)
        sizes = _expand(abs(coeffs[-1]), [-abs(r) for r in roots])
        # each of the n steps rounds a coefficient by <= 2 ulps of its bound in sizes, and the
        # subtraction by one of the value
        total = [e + abs(c - b) + (4 * (n + 1) * fine) * abs(m) + fine * abs(c)
                 for e, c, b, m in zip(errors, coeffs, built, sizes, strict=True)]
    radii: list[mp.mpf] = []
    partners: list[int] = []
    with mp.workdps(dps):
        lead = abs(coeffs[-1])
        if not lead > total[-1]:
            raise ArithmeticError("the leading coefficient is within its rounding of 0")
        margin = 1 + mp.mpf(2) ** (-(mp.mp.prec // 2))  # covers the rounding of L and E
        for j, r in enumerate(roots):
            size = abs(r)
            dist = [abs(r - roots[i]) for i in range(n)]
            if n == 1:
                rho = total[0] / lead  # a first guess
            else:
                k = min((i for i in range(n) if i != j), key=lambda i: dist[i])
                rest = lead
                for i in range(n):
                    if i not in (j, k):
                        rest *= dist[i]
                eta = mp.fsum(e * size**i for i, e in enumerate(total)) / rest
                half = dist[k] / 2
                rho = (eta / (half * (1 + mp.sqrt(1 - eta / half**2))) if eta <= half**2
                       else mp.sqrt(eta))
            rho = max(rho, mp.mpf(2) ** (-2 * mp.mp.prec)) * (1 + mp.mpf(2) ** -20)
            held: list[int] | None = None
            for _ in range(RADIUS_STEPS):
                inner = [i for i in range(n) if i != j and dist[i] < rho]
                if any(dist[i] == rho for i in range(n) if i != j) or len(inner) > 1:
                    break
                low = lead * rho
                for i in range(n):
                    if i != j:
                        low *= abs(rho - dist[i])
                high = mp.fsum(e * (size + rho) ** i for i, e in enumerate(total))
                if low > high * margin:
                    held = inner
                    break
                ratio = high * margin / low if low > 0 else mp.mpf(4)
                rho *= min(max(ratio ** (mp.mpf(1) / (1 + len(inner))), 1 + mp.mpf(2) ** -20),
                           mp.mpf(4))
            if held is None:
                raise ArithmeticError(
                    f"no certified radius for a root at {dps} digits (a cluster of 3+ roots)")
            if not held and n > 1 and not rho < min(dist[i] for i in range(n) if i != j) / 2:
                raise ArithmeticError(f"a root's radius at {dps} digits reaches its neighbour")
            radii.append(rho)
            partners.append(held[0] if held else j)
        for j in range(n):  # a pair's disks hold each other's root; units are disjoint
            k = partners[j]
            if k != j and partners[k] != j:
                raise ArithmeticError(f"an inconsistent root pair at {dps} digits")
            unit_j = {j, k}
            for i in range(n):
                if i in unit_j:
                    continue
                if any(abs(roots[a] - roots[b]) <= radii[a] + radii[b]
                       for a in unit_j for b in {i, partners[i]}):
                    raise ArithmeticError(f"overlapping root disks at {dps} digits")
    return roots, radii, partners


def _mean_square(components: list[tuple[mp.mpf, mp.mpc]], dc: mp.mpf, dps: int) -> mp.mpf:
    """``C0^2 + (1/2) sum_ab c_a conj(c_b) Li2(b_a conj b_b)``, every step at ``dps`` digits."""
    with mp.workdps(dps):
        power = mp.mpf(0)
        for a, (ca, ba) in enumerate(components):
            for b in range(a, len(components)):
                cb, bb = components[b]
                term = (ca * mp.conj(cb) * mp.polylog(2, ba * mp.conj(bb))).real
                power += term if a == b else 2 * term
        return dc**2 + power / 2


def _trim(coeffs: list[mp.mpc]) -> tuple[list[mp.mpc], int]:
    """Drop exactly zero end coefficients: the rest and the multiplicity of the root 0."""
    lo = 0
    while lo < len(coeffs) and coeffs[lo] == 0:
        lo += 1
    hi = len(coeffs)
    while hi > lo and coeffs[hi - 1] == 0:
        hi -= 1
    return coeffs[lo:hi], lo


def spectrum_mp(d: Distortion, n_harmonics: int, *, dps: int = DEFAULT_DPS) -> ExactSpectrum:
    """DC, ``H_1 .. H_n`` and rms of one distortion, computed at ``dps`` digits (theory.md 3.4).

    Thread-safe: mpmath's working precision is one process-global setting, so the whole
    computation holds ``_extended.LOCK`` (an ``RLock``, shared with the peak escalation); a
    thread escalating at other digits waits instead of rounding at this one's precision.

    Parameters
    ----------
    d : Distortion
        One distortion (``batch_shape == ()``).
    n_harmonics : int
        Number of harmonics (0: only the DC and the rms).
    dps : int
        Decimal digits.

    Returns
    -------
    ExactSpectrum

    Notes
    -----
    The float64 formulas of :mod:`quaderr.model.theory`, every step at ``dps`` digits from the
    exact parameters:

    * the roots ``r`` of ``Q = u^K z`` (:func:`polynomial_roots_mp`), each with a radius that
      covers the coefficients' rounding (:func:`_roots_and_radii`); a root whose disk meets the
      unit circle leaves the member undecided;
    * the crossings: roots of ``u^{K+1} Im w`` on the circle (a disk that meets the circle and
      holds one root holds a real zero, the polynomial being self-inversive) with ``Re w < 0``,
      jump ``+2 pi`` where ``Im w`` increases; two overlapping disks that meet the circle (an
      undecidable near-tangency) give at most a pair of opposite jumps as far apart as the
      disks reach, which moves ``H_n`` by at most twice that and the DC by once: they are left
      out and that goes into the bound.  A larger group, or a zero with ``|w|`` within its
      rounding, leaves the member undecided;
    * ``H_n = (1/n)[sum_in conj(r)^n - sum_out r^-n + sum_j (J_j/pi) e^{-i n theta_j}]``;
    * ``C0 = K_c - m (theta_ref + pi) - 2 pi k + sum_j J_j (1 - ((theta_j - theta_ref) mod 2 pi)
      / 2 pi)``, ``k = round((L - Arg w(theta_ref)) / 2 pi)`` with the lift
      ``L = K_c - m theta_ref + g(theta_ref)`` (only its multiple of ``2 pi`` is used);
    * ``mean eps^2 = C0^2 + (1/2) sum_ab c_a conj(c_b) Li2(b_a conj b_b)`` over the components
      ``(1, conj r)`` inside, ``(-1, 1/r)`` outside, ``(J/pi, e^{-i theta_j})``.

    Bounds: a root inside moves ``conj(r)^n / n`` by at most its radius ``delta``, one outside
    ``r^-n / n`` and ``arg(-r)`` by at most ``delta / |r|``; a crossing moved by ``dt`` moves
    ``H_n`` by ``2 dt`` and the DC by ``dt``; the sums' own rounding is added.  For the rms the
    norm ``(C0, H_n / sqrt 2)`` moves by the DC's bound plus ``delta / sqrt(2 (1 - rho^2))`` per
    root (``rho`` the largest modulus of its base within the disk), and the mean square by
    ``2 pi`` times the crossings' moves and the left-out pairs' widths (``|eps^2 - eps'^2| <=
    4 pi^2`` on that set) plus the Parseval rounding, i.e. the rms by ``min(sqrt M, M / rms)``.
    """
    with LOCK:
        return _spectrum_mp(d, n_harmonics, dps)


def _spectrum_mp(d: Distortion, n_harmonics: int, dps: int) -> ExactSpectrum:
    """:func:`spectrum_mp` without the lock."""
    gamma = laurent_coefficients_mp(d, dps=dps)
    order = d.max_order
    with mp.workdps(dps):
        unit = mp.mpf(2) ** (-mp.mp.prec)
        scale = _parameter_scale(d)
        errors = coefficient_errors(d, gamma)
        two_pi = 2 * mp.pi
        empty = np.zeros(n_harmonics, dtype=np.complex128)

        def undecided(reason: str, distance: float) -> ExactSpectrum:
            return ExactSpectrum(float("nan"), empty, float("nan"), float("inf"),
                                 float("inf"), reason, distance)

        if scale == 0:
            return undecided("the signal is zero", 0.0)
        # --- roots of Q and their sides of the circle
        poly, zero_roots = _trim(gamma)
        roots: list[mp.mpc] = []
        radii: list[mp.mpf] = []
        if len(poly) >= 2:
            roots, radii, _ = _roots_and_radii(
                poly, errors[zero_roots : zero_roots + len(poly)], dps)
        lead = poly[-1]
        sigma_w = mp.fsum(errors) + 4 * len(gamma) * unit * mp.fsum(abs(g) for g in gamma)
        inside: list[tuple[mp.mpc, mp.mpf]] = []
        outside: list[tuple[mp.mpc, mp.mpf]] = []
        nearest, distance = mp.inf, mp.inf
        for r, delta in zip(roots, radii, strict=True):
            gap = abs(r) - 1
            if abs(gap) - delta < nearest:
                nearest = abs(gap) - delta
                # |w| is known only to about the coefficients' rounding: never state less
                distance = max(abs(w_mp(gamma, mp.arg(r), dps=dps)), sigma_w) / scale
            if abs(gap) <= delta:
                return undecided(
                    f"a root of u^K z is within its {dps}-digit rounding radius "
                    f"({float(delta):.2g}) of the unit circle", float(distance))
            (inside if gap < 0 else outside).append((r, delta))
        winding = order + 1 - zero_roots - len(inside)
        constant = mp.arg(lead) + sum((mp.arg(-r) for r, _ in outside), mp.mpf(0))
        # arg(lead) in K_c: the DC moves by at most asin(rounding / |lead|).  A root inside
        # moves conj(r)^n / n by at most delta (the segment to the true root stays in its disk,
        # inside the circle); one outside moves r^-n / n by at most delta / (|r| - delta)^(n+1)
        # <= delta / (|r| - delta), and arg(-r) by asin(delta / |r|) <= delta / (|r| - delta)
        # (asin x <= x / sqrt(1 - x^2) <= x / (1 - x)).  No first-order step.
        bound = mp.asin(min(errors[zero_roots + len(poly) - 1] / abs(lead), mp.mpf(1)))
        bound += sum((delta for _, delta in inside), mp.mpf(0))
        bound += sum((delta / (abs(r) - delta) for r, delta in outside), mp.mpf(0))
        l2 = mp.mpf(0)
        for r, delta in inside:
            rho = min(abs(r) + delta, mp.mpf(1))
            l2 += delta / mp.sqrt(2 * (1 - rho**2))
        for r, delta in outside:  # |d(r^-n / n)| <= delta (|r| - delta)^-2 rho^(n-1)
            rho = min(1 / (abs(r) - delta), mp.mpf(1))
            l2 += delta / (abs(r) - delta) ** 2 / mp.sqrt(2 * (1 - rho**2))
        # --- crossings of the negative real axis: real zeros of Im w with Re w < 0
        dpow = {p: (gamma[p + 1 + order] if abs(p + 1) <= order else mp.mpc(0))
                for p in range(-order - 1, order + 2)}
        c = [(dpow[p] - mp.conj(dpow[-p])) / mp.mpc(0, 2) for p in range(-order - 1, order + 2)]
        epow = {p: (errors[p + 1 + order] if abs(p + 1) <= order else mp.mpf(0))
                for p in range(-order - 1, order + 2)}
        c_errors = [(epow[p] + epow[-p]) / 2 + unit * abs(cp)
                    for p, cp in zip(range(-order - 1, order + 2), c, strict=True)]
        f_poly, f_low = _trim(c)
        jumps: list[tuple[mp.mpf, mp.mpf]] = []
        moved = mp.mpf(0)  # sum of the crossings' moves and the left-out pairs' widths
        if len(f_poly) >= 2:
            zeros, zradii, _ = _roots_and_radii(
                f_poly, c_errors[f_low : f_low + len(f_poly)], dps)
            near = [j for j, v in enumerate(zeros) if abs(abs(v) - 1) <= zradii[j]]
            # rounding of f' = d Im w / d theta on the circle (coefficients and evaluation)
            sigma_slope = mp.fsum((abs(q + f_low - order - 1) * (e + 4 * len(c) * unit * abs(cq)))
                                  for q, (e, cq) in enumerate(zip(
                                      c_errors[f_low : f_low + len(f_poly)], f_poly, strict=True)))
            for j in near:
                v, rad = zeros[j], zradii[j]
                group = [k for k in range(len(zeros)) if k != j
                         and abs(zeros[k] - v) <= rad + zradii[k]]
                theta = mp.arg(v) % two_pi
                w = w_mp(gamma, theta, dps=dps)
                # Re w over the disks (the zero may sit anywhere in them): it moves by at most
                # |w'(theta)| span + W2 span^2 / 2, W2 = sum k^2 |gamma_k| (second order, so a
                # cusp's tangency, where w' ~ 0, is not lost to the disks' sqrt(eta) width).
                span = rad + sum((zradii[k] + abs(zeros[k] - v) for k in group), mp.mpf(0))
                # as an angle: a point within span of v is seen within asin(span / |v|) of it
                span = mp.asin(span / abs(v)) if span < abs(v) else mp.pi
                u = mp.expj(theta)
                slope_w = abs(sum((mp.mpc(0, k - order - 1) * g * u ** (k - order - 1)
                                   for k, g in enumerate(gamma)), mp.mpc(0)))
                curvature = sum(((k - order - 1) ** 2 * abs(g) for k, g in enumerate(gamma)),
                                mp.mpf(0))
                drift = slope_w * span + curvature * span**2 / 2
                if abs(w.real) <= sigma_w + drift:
                    return undecided(
                        f"a zero of Im w lies within {dps}-digit rounding of the origin",
                        float(max(abs(w), sigma_w) / scale))
                if w.real > 0:
                    continue  # on the positive real axis: no jump, however it is decided
                if not group:
                    shift = f_low - order - 1  # f_poly[q] is the coefficient of u^(q + shift)
                    slope = sum((mp.mpc(0, q + shift) * cq * u ** (q + shift)
                                 for q, cq in enumerate(f_poly)), mp.mpc(0)).real
                    if abs(slope) <= sigma_slope:
                        return undecided("a crossing's direction is below rounding",
                                         float(max(abs(w), sigma_w) / scale))
                    jumps.append((theta, two_pi if slope > 0 else -two_pi))
                    # the true zero is on the circle within rad of v: its angle within
                    # asin(rad / |v|) of theta
                    turn = mp.asin(rad / abs(v)) if rad < abs(v) else mp.pi
                    moved += turn
                    bound += 2 * turn
                elif len(group) == 1:
                    if group[0] < j and group[0] in near:
                        continue  # counted once, with its partner
                    chord = abs(zeros[group[0]] - v) + rad + zradii[group[0]]
                    # two points of the circle a chord apart are 2 asin(chord / 2) apart
                    width = 2 * mp.asin(chord / 2) if chord < 2 else mp.pi
                    moved += width
                    bound += 2 * width
                else:
                    return undecided("a group of three or more zeros of Im w is undecidable",
                                     float(max(abs(w), sigma_w) / scale))
        # --- harmonics, DC and rms
        components = [(mp.mpf(1), mp.conj(r)) for r, _ in inside]
        components += [(mp.mpf(-1), 1 / r) for r, _ in outside]
        components += [(size / mp.pi, mp.expj(-theta)) for theta, size in jumps]
        harmonics = np.empty(n_harmonics, dtype=np.complex128)
        powers = [b for _, b in components]
        for n in range(1, n_harmonics + 1):
            total = sum((cw * p for (cw, _), p in zip(components, powers, strict=True)),
                        mp.mpc(0))
            harmonics[n - 1] = complex(total / n)
            powers = [p * b for p, (_, b) in zip(powers, components, strict=True)]
        angles = sorted(theta for theta, _ in jumps)
        if angles:
            gaps = [(b - a, a) for a, b in zip(angles, [*angles[1:], angles[0] + two_pi],
                                               strict=True)]
            width, start = max(gaps)
            theta_ref = (start + width / 2) % two_pi
        else:
            theta_ref = mp.mpf(0)
        u_ref = mp.expj(theta_ref)
        lift = constant - winding * theta_ref
        lift += sum((mp.arg(1 - r / u_ref) for r, _ in inside), mp.mpf(0))
        lift += sum((mp.arg(1 - u_ref / r) for r, _ in outside), mp.mpf(0))
        turns = mp.nint((lift - mp.arg(w_mp(gamma, theta_ref, dps=dps))) / two_pi)
        jump_sum = sum((size * (1 - ((theta - theta_ref) % two_pi) / two_pi)
                        for theta, size in jumps), mp.mpf(0))
        dc = constant - winding * (theta_ref + mp.pi) - two_pi * turns + jump_sum
        weights = sum((abs(cw) for cw, _ in components), mp.mpf(0))
        # Parseval at dps and at 2 dps digits: the value from 2 dps, and as the bound on its
        # error the difference of the two (docs/theory.md 6.9: the 2 dps evaluation, with 2^prec
        # times finer rounding and polylog at its own working precision, is assumed to err by
        # at most half as much as the dps one; then |e_2dps| <= |e_dps| / 2 <= |difference|).
        coarse = _mean_square(components, dc, dps)
        mean_square = _mean_square(components, dc, 2 * dps)
        with mp.workdps(2 * dps):
            parseval_error = abs(coarse - mean_square)
        count = len(components) + n_harmonics + len(jumps) + 4
        bound += 8 * count * unit * (weights + 2 * mp.pi * (1 + winding**2))
        rms = mp.sqrt(max(mean_square, mp.mpf(0)))
        square_error = moved * 2 * mp.pi + parseval_error
        norm_move = bound + l2
        low = max(rms - norm_move, mp.mpf(0))
        by_rms = square_error / low if low > 0 else mp.inf
        rms_bound = norm_move + min(mp.sqrt(square_error), by_rms)
        return ExactSpectrum(float(dc), harmonics, float(rms), float(bound), float(rms_bound),
                             "", float(distance))
