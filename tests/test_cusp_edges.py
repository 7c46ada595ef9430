"""A cusp of the curve (``w' = 0``) next to the origin: exact, or warned with a covering bound.

Since the escalation (model/_escalate_spectrum.py, docs/theory.md 6.9) the members float64
cannot decide are recomputed from their parameters at 40 digits: exact, no warning, down to a
curve ``~1e-38 S`` from the origin; closer, the float64 values and their warning remain.

Issue 7: DC, harmonics and rms are exact to 1e-9 deg, or a package warning states an
uncertainty that covers the error.  Near a cusp ``z`` has a near-double root next to the unit
circle, split by ``delta ~ sqrt(distance)``; the rounding of the coefficients (a few ulps, from
the parameters) moves the pair by ``~ EPS / delta``, which the spectrum feels one root at a time
when the pair straddles the circle (docs/theory.md 6.8).  Each case is checked against the
mpmath oracle (tests/oracle.py): off by at most ``max(1e-9 deg, stated)``.
"""

from __future__ import annotations

import os
import re
import warnings

import mpmath
import numpy as np
import pytest

from oracle import Oracle
from quaderr import (
    Distortion,
    JumpUncertaintyWarning,
    ParsevalRoundingWarning,
    Spectrum,
    error_spectrum,
)
from quaderr.model import _trig, error_metrics
from quaderr.model._clusters import pair_radius
from quaderr.model.theory import SPECTRUM_TOL, jump_points


def _cusp(distance: float, c: complex, theta0: float, psi: float = 0.0) -> Distortion:
    """``w = a + c (1 - cos(theta - theta0))``, ``a = distance sigma_w e^{i psi}``.

    ``sigma_w`` is the rounding bound of ``w`` (``_trig.error_bound``), as in
    tests/test_mutation_edges.py::test_cusp_within_rounding_of_the_origin_is_searched.
    """
    e = np.exp(-1j * theta0)
    gamma = np.array([0, 0, -c / 2 * np.conj(e), c, -c / 2 * e], complex)
    sigma = float(_trig.error_bound(Distortion.from_laurent(gamma).laurent_coefficients()[None])[0])
    gamma[3] += distance * sigma * np.exp(1j * psi)
    return Distortion.from_laurent(gamma)


def _flat(k: int, distance: float, c: complex, theta0: float) -> Distortion:
    """``w = a + c (1 - cos(theta - theta0))^k``, ``a = distance sigma_w``: a contact of order
    ``2k`` with the origin, so ``z`` has a ``2k``-fold root near ``e^{i theta0}`` that the rounding
    spreads over ``~EPS^(1/2k)`` rad."""
    half = np.array([1.0])
    for _ in range(k):
        half = np.convolve(half, [-0.5, 1.0, -0.5])  # 1 - (v + 1/v)/2, v = u e^{-i theta0}
    gamma = np.zeros(2 * k + 3, complex)  # z = u w: powers -k + 1 .. k + 1 of K = k + 1
    gamma[1 : 2 * k + 2] = c * half * np.exp(-1j * theta0) ** np.arange(-k, k + 1)
    gamma = np.roll(gamma, 1)
    sigma = float(_trig.error_bound(Distortion.from_laurent(gamma).laurent_coefficients()[None])[0])
    gamma[k + 2] += distance * sigma
    return Distortion.from_laurent(gamma)


def _pair(delta: float, split: float, theta0: float, extra: tuple[complex, ...]) -> Distortion:
    """``z`` with roots ``e^{i theta0} (1 - delta)(1 -+ split)`` and ``extra`` (a near-double
    root near the circle from offsets, amplitudes and harmonics rather than a built cusp)."""
    r0 = np.exp(1j * theta0) * (1 - delta)
    q = np.poly([r0 * (1 - split), r0 * (1 + split), *extra])[::-1] * 0.8 * np.exp(0.3j)
    return Distortion.from_laurent(q)


_FAR = (0.3 + 0.1j, 2.5 * np.exp(1j))
CASES = {
    # On main these return the spectrum 2.7e-10 .. 6.5e-10 rad off (DC, H_n) with no warning.
    "cusp 2.5 sigma": _cusp(2.5, 1 + 1j, 0.0),
    "cusp 3 sigma": _cusp(3.0, 1 + 1j, 0.0),
    "cusp 100 sigma": _cusp(100.0, 1 + 1j, 0.0),
    "cusp 30 sigma, complex offset": _cusp(30.0, 1 + 1j, 0.5, 0.7),
    # Tangent to the negative real axis 2 sigma from the origin; main: H_n 6.5e-7 off, stated
    # 6.3e-7 (the tangency's width alone).
    "cusp -2 sigma": _cusp(-2.0, 1 + 1j, 0.0),
    # The curve passes 0.6 a from the origin: the roots are put on the circle; main: rms 6e-8
    # off, no warning.
    "cusp 3 sigma at 143 deg": _cusp(3.0, np.exp(2.5j), 2.0),
    # Two roots put on the circle at one angle; main: a jump correction 2 pi wrong (DC 2.2 rad,
    # H_n 2 rad off, stated 1.2e-6 .. 3.7e-7).
    "pair K=2 both inside": _pair(2e-7, 1e-7, 0.7, _FAR),
    "pair K=3 straddling": _pair(5e-8, 1e-7, 2.9, (*_FAR, -0.5j, 1.7)),
    # The window rule must also keep what the w' rule got right here.
    "pair K=1 straddling": _pair(5e-8, 1e-7, 0.7, ()),
    # A four-fold root on the circle: the rounding spreads it over ~0.03 rad, so pairs reach the
    # 0.1 rad window cap of cusp_corrections (warned, stated 0.09 .. 0.9 rad), also with a simple
    # root on the circle 0.06 rad away inside such a window.
    "four-fold root on the circle": _pair(0.0, 0.0, 0.0, (1.0, 1.0, *_FAR)),
    "four-fold root and a root 0.06 rad off": _pair(0.0, 0.0, 0.0, (1.0, 1.0, np.exp(0.06j),
                                                                     *_FAR, 3.0 - 1j)),
    # Clusters of three or more roots on the circle (the rounding spreads a k-fold root over
    # ~EPS^(1/k) rad): before, each was handled as pairs or, past a 0.1 rad window cap, by the
    # direction rule on rounding noise.  Main: DC 3.76 rad off, stated 0.0078 (three-fold); DC
    # 3.8 off, stated 3.15 (six-fold, issue 7's exact-boundary case); DC 3.09 off, stated 2.95
    # (contact of order 8).  Now within 2.4e-5, 0.048 and 0.052 rad; the flat contact 2 sigma
    # away is 5.6e-4 off with 5.1e-3 stated, nearly all of it the window bound.
    "three-fold root on the circle": _pair(0.0, 0.0, 0.0, (1.0, *_FAR, 3.0 - 1j)),
    "six-fold root and a root 0.06 rad off": _pair(0.0, 0.0, 0.0, (1.0,) * 4 + (
        np.exp(0.06j), *_FAR, 3.0 - 1j)),
    "contact of order 8 at 143 deg": _flat(4, 0.5, np.exp(2.5j), 2.0),
    "contact of order 8, 2 sigma": _flat(4, 2.0, 1 + 1j, 0.0),
}


def _stated(caught: list[warnings.WarningMessage]) -> float:
    found = [float(m.group(1)) for w in caught
             if (m := re.search(r"uncertain by up to ([0-9.e+-]+) rad", str(w.message)))]
    return max(found, default=0.0)


def _spectrum_and_warnings(
    d: Distortion, messages: list[str] | None = None
) -> tuple[Spectrum, float, float]:
    """``error_spectrum(d, 8)``, the rms, and the largest bound stated on them (0: none); the
    JumpUncertaintyWarnings' messages are appended to ``messages``."""
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        spec = error_spectrum(d, 8)
        rms = float(error_metrics(d).rms)
    # Only the spectrum's and the rms's own bounds count: the peak warning next to the origin
    # states the peaks' uncertainty (up to pi), which says nothing about DC, H_n or the rms.
    stated = _stated([w for w in caught
                      if issubclass(w.category, (JumpUncertaintyWarning, ParsevalRoundingWarning))])
    if messages is not None:
        messages += [str(w.message) for w in caught if w.category is JumpUncertaintyWarning]
    return spec, rms, stated


def _off(d: Distortion, spec: Spectrum, rms: float, reference: Distortion | None = None) -> dict:
    dc0, harm0, rms0 = Oracle(reference or d).spectrum(8)
    return {"dc": abs(float(spec.dc) - dc0), "rms": abs(rms - rms0),
            "harmonics": float(np.max(np.abs(spec.harmonics - harm0)))}


@pytest.mark.parametrize("name", list(CASES))
def test_cusp_next_to_the_origin_is_exact(name: str) -> None:
    """Each case is recomputed from its parameters at 40 digits (model/_escalate_spectrum.py,
    docs/theory.md 6.9): exact to 1e-9 deg against the oracle, and no spectrum or rms warning
    (main before the escalation: off by up to 6.5e-7 rad, warned with 2.5e-8 .. 1.8e-6)."""
    d = CASES[name]
    spec, rms, stated = _spectrum_and_warnings(d)
    off = _off(d, spec, rms)
    assert stated == 0.0, f"{name}: warned ({stated:.3g} rad)"
    assert max(off.values()) <= SPECTRUM_TOL, f"{name}: off by {off}"


_SCAN = [(c, dist, psi) for c in (1 + 1j, 1j, np.exp(2.5j))
         for dist, psi in ((2.0, -1.5), (30.0, 0.7), (1e3, 0.0), (1e5, -1.5), (1e6, 0.7))]


@pytest.mark.parametrize(("c", "dist", "psi"), _SCAN)
def test_cusp_scan_is_exact_without_warning(c: complex, dist: float, psi: float) -> None:
    """Cusps 2 .. 1e6 rounding bounds from the origin in three shapes: float64 alone was off by
    up to 6.8e-7 rad here (the rms at 2 sigma, 1.8e-7 and 6.8e-7 rad beyond its stated
    1.3e-7 and 3.3e-7), and warned to ~1e6 sigma; every member whose float64 root bound
    exceeds ``ESCALATE_FRACTION`` of the promise is recomputed at 40 digits."""
    d = _cusp(dist, c, 0.5, psi)
    spec, rms, stated = _spectrum_and_warnings(d)
    off = _off(d, spec, rms)
    assert stated == 0.0, f"warned ({stated:.3g} rad)"
    assert max(off.values()) <= SPECTRUM_TOL, f"off by {off}"


def _exact_cusp(k: int) -> Distortion:
    """``w = 2^-k + i (1 - cos theta)``: a cusp ``2^-k`` from the origin with exactly binary
    coefficients (phases 0), so that its distance survives any precision of the parameters."""
    return Distortion(cos_offset=2.0**-k, sin_offset=1.0, cos_amplitude=1.0, sin_amplitude=0.0,
                      common_cos=-1.0)


@pytest.mark.parametrize("k", [60, 100, 120])
def test_exact_binary_cusp_below_float64_resolution_is_exact(k: int) -> None:
    """``2^-60 .. 2^-120`` (8.7e-19 .. 7.5e-37) from the origin, far below float64's resolution
    (float64 puts both roots on the circle): 40 digits decide it."""
    d = _exact_cusp(k)
    spec, rms, stated = _spectrum_and_warnings(d)
    assert stated == 0.0
    assert max(_off(d, spec, rms).values()) <= SPECTRUM_TOL


@pytest.mark.parametrize("k", [125, 130, 200, 1000])
def test_cusp_closer_than_forty_digits_warns_with_a_covering_bound(k: int) -> None:
    """Within ``~1e-38 S`` of the origin even 40 digits cannot decide the member (at ``2^-125``
    they decide it, but the rms bound, 1.1e-11 rad, exceeds half the promise; from ``2^-126`` the
    sign of ``Re w`` at the tangency, from ``2^-130`` the root pair's sides are undecided): the
    member keeps its float64 values and a JumpUncertaintyWarning states how close the curve
    passes and the float64 bound (docs/theory.md 6.8), which covers the error.  Reference: the
    oracle at ``2^-100``; the spectra of the two differ by ``O(sqrt(2^-100)) ~ 1e-15``, as the
    curves' errors differ only where ``theta^2 < ~2^-100``."""
    d = _exact_cusp(k)
    messages: list[str] = []
    spec, rms, stated = _spectrum_and_warnings(d, messages)
    assert messages
    assert "closer than even extended precision resolves" in messages[0]
    assert re.search(r"within about [0-9.e-]+ S of the origin", messages[0])
    off = _off(d, spec, rms, reference=_exact_cusp(100))
    assert SPECTRUM_TOL < stated < 1e-5
    assert max(off.values()) <= stated, f"off by {off}, stated {stated:.3g}"


def test_straddling_pair_bound_follows_the_split() -> None:
    """The bound is about ``eta / |r - s|`` per root of the pair (``eta`` the rounding of ``Q`` over
    the rest of its factors), so it falls as ``a^-1/2`` with the cusp's distance ``a`` from the
    origin (to ``a ~ 1e-7``; the warning stops near ``a = 1e-6``); a cusp ``1e-3`` from the
    origin gets none."""
    bound = [float(jump_points(_cusp(a, 1 + 1j, 0.0)).root_uncertainty) for a in (10.0, 1000.0)]
    assert bound[0] / bound[1] == pytest.approx(10.0, rel=0.05)
    sigma = float(_trig.error_bound(_cusp(0.0, 1 + 1j, 0.0).laurent_coefficients()[None])[0])
    far = _cusp(1e-3 / sigma, 1 + 1j, 0.0)
    assert float(jump_points(far).root_uncertainty) < SPECTRUM_TOL / 10
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        error_spectrum(far, 8)


@pytest.mark.parametrize("t", [1e-3, 0.05, 0.3, 0.7, 0.99, 1.5, 4.0, 30.0, 1e3])
def test_pair_radius_is_the_worst_move_of_the_pair(t: float) -> None:
    """``pair_radius`` against the roots of ``(u - r)(u - s) + e``, ``|e| = eta``, at 40 digits
    over a grid of phases of ``e``: it bounds their move and is attained (to 1e-6), for
    ``t = eta / h^2`` on both sides of the switch at ``t = 1`` (docs/theory.md 6.8)."""
    mpmath = pytest.importorskip("mpmath")
    mpmath.mp.dps = 40
    far, lead = 0.4 - 2.1j, 0.8 * np.exp(0.3j)
    r0 = np.exp(0.7j) * (1 - 1e-3)
    # eta of the documented formula for a pair split by 2 h: sigma(|r|) / |lead (r - far)|.
    def eta_of(h: complex) -> tuple[np.ndarray, np.ndarray, float]:
        roots = np.array([r0 + h, r0 - h, far])
        coeffs = lead * np.poly(roots)[::-1]
        sigma = _trig.HORNER_FACTOR * coeffs.size * _trig.EPS * np.sum(
            np.abs(coeffs) * np.abs(roots[0]) ** np.arange(coeffs.size))
        return roots, coeffs, float(sigma / abs(lead * (roots[0] - far)))
    h = 1e-7 * np.exp(0.4j)
    for _ in range(3):  # eta barely depends on h: fix h from the t asked for.
        roots, coeffs, eta = eta_of(h)
        h = np.sqrt(eta / t) * np.exp(0.4j)
    roots, coeffs, eta = eta_of(h)
    radius, partner = pair_radius(coeffs[None], roots[None], np.array([lead]),
                                  np.array([0]))
    assert list(partner[0, :2]) == [1, 0]
    r, s = (mpmath.mpc(complex(x)) for x in roots[:2])
    m, hm = (r + s) / 2, (r - s) / 2
    worst = mpmath.mpf(0)
    for phi in np.linspace(0.0, 2 * np.pi, 721)[:-1]:
        e = mpmath.mpf(eta) * (hm / abs(hm)) ** 2 * mpmath.expj(float(phi))
        root = m + mpmath.sqrt(hm**2 - e)
        a, b = root, 2 * m - root
        worst = max(worst, min(max(abs(a - r), abs(b - s)), max(abs(a - s), abs(b - r))))
    assert float(radius[0, 0]) >= float(worst) * (1 - 1e-9)
    assert float(radius[0, 0]) <= float(worst) * (1 + 1e-6)


_PEAK_FAMILY = [(c, dist, psi) for c in (1 + 1j, 1j, np.exp(2.5j), 0.3 - 1j)
                for dist in (2.0, 5.0, 30.0, 300.0, 1e4) for psi in (-1.5, 0.7, 2.0)]
SPACING = float(np.spacing(2 * np.pi))
# By default one psi per (c, distance), rotating (20 cases, including a sub-ulp jump window);
# with CI=true (or QUADERR_FULL_EDGES=1) all 60.
_FULL = os.environ.get("CI") == "true" or os.environ.get("QUADERR_FULL_EDGES") == "1"
_PEAK_CASES = [case for i, case in enumerate(_PEAK_FAMILY) if _FULL or (i + i // 3 + 1) % 3 == 0]


@pytest.mark.parametrize(("c", "dist", "psi"), _PEAK_CASES)
def test_cusp_peak_is_exact(c: complex, dist: float, psi: float) -> None:
    """Issue 7 for the peaks: near a cusp next to the origin float64 knows ``eps`` only to
    ``2 sigma_w / |w|`` and the slope ``Im(conj(w) w')`` is below its rounding (main, before
    the near-origin candidates: ``cusp 30 sigma, complex offset`` gave the minimum 0.785 for
    0.70 silently; with them, 55 of 60 of these cases warned "uncertain by up to" 2e-4 ..
    3.1 rad, and 2 were 1.46 rad off).  The members are recomputed in extended precision
    (model/_escalate_peaks.py): exact to PEAK_TOL against the mpmath oracle's extrema and
    ``eps`` at the cusp's angle (``eps`` along ``a + c t^2 / 2`` is monotone in ``t^2``), with
    no peak warning -- except where the oracle finds jumps next to the origin whose window
    ``PEAK_TOL |Re w| / |d Im w / d theta|`` (docs/theory.md 6.6) is narrower than the float64
    spacing of theta: then one warning, giving that width."""
    from quaderr._warnings import PeakUncertaintyWarning
    from quaderr.model.metrics import PEAK_TOL

    d = _cusp(dist, c, 0.5, psi)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        m = error_metrics(d)
    peak_warnings = [str(w.message) for w in caught
                     if issubclass(w.category, PeakUncertaintyWarning)]
    oracle = Oracle(d)
    high, low = oracle.extrema()
    widest = np.inf
    with mpmath.workdps(30):
        if not oracle.crossings:
            at_cusp = float(oracle.eps(mpmath.mpf(0.5)))
            high, low = max(high, at_cusp), min(low, at_cusp)
        else:
            windows = []
            for t, _ in oracle.crossings:
                slope = abs(mpmath.diff(oracle.im_w, t) / mpmath.re(oracle.w(t)))
                gap = min((abs(t - u) for u, _ in oracle.crossings if u != t), default=mpmath.inf)
                windows.append(float(min(PEAK_TOL / slope, gap)))
            widest = max(windows)
    off = max(abs(float(m.maximum) - high), abs(float(m.minimum) - low),
              abs(float(m.peak_to_peak) - (high - low)))
    assert off <= PEAK_TOL, f"off by {off:.3g}"
    if widest >= SPACING:
        assert peak_warnings == []
    else:
        assert len(peak_warnings) == 1, peak_warnings
        stated = float(re.search(r"window ([0-9.e+-]+) rad wide", peak_warnings[0]).group(1))
        assert stated == pytest.approx(widest, rel=0.01)


@pytest.mark.parametrize("dist", [1.5e5, 2e5])
def test_cusp_far_beyond_the_rounding_is_still_exact(dist: float) -> None:
    """``1.5e5 .. 2e5`` rounding bounds from the origin float64 alone is still off by 4e-8 ..
    7e-8 rad at the dip (more than PEAK_TOL), while the bound ``2 sigma_w / |w|`` that sends a
    member to extended precision is 1e-5 .. 1.3e-5 rad (it is a worst case, 200x .. 400x the
    error seen): such members must be recomputed too."""
    from quaderr.model.metrics import PEAK_TOL

    d = _cusp(dist, 1 + 1j, 0.5, 0.7)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", JumpUncertaintyWarning)  # the spectrum's (6.8)
        m = error_metrics(d)
    oracle = Oracle(d)
    high, low = oracle.extrema()
    with mpmath.workdps(30):
        low = min(low, float(oracle.eps(mpmath.mpf(0.5))))
    assert abs(float(m.maximum) - high) <= PEAK_TOL
    assert abs(float(m.minimum) - low) <= PEAK_TOL


def _cancelling_terms(d: Distortion, common: float) -> Distortion:
    """The same ``gamma`` (to float64 rounding) built with a common signal ``common`` that the
    amplitudes cancel in ``gamma_+-1``: the coefficients' rounding is then that of terms ~100x
    larger than they are (``_extended_spectrum.coefficient_errors`` counts the terms, not the
    value)."""
    g = d.laurent_coefficients()
    order = d.max_order
    g1 = g[order + 1] - (1 + 1j) * common / 2
    gm1 = g[order - 1] - (1 + 1j) * common / 2
    a, b = g1 + np.conj(gm1), g1 - np.conj(gm1)
    return Distortion(cos_offset=g[order].real, sin_offset=g[order].imag, cos_amplitude=abs(a),
                      cos_phase=float(np.angle(a)), sin_amplitude=abs(b),
                      sin_phase=float(np.angle(b)), common_cos=common)


def test_forty_digit_root_radii_cover_the_roots() -> None:
    """The radius of every 40-digit root of ``u^K z`` (``_extended_spectrum._roots_and_radii``: the
    coefficients' rounding, ``_extended_spectrum.coefficient_errors``, and the residual) covers its
    distance to the root of the 120-digit coefficients, on cusps 1 .. 1e6 sigma from the origin
    in random shapes and phases, half with a third harmonic and half with their first-order
    coefficients built from terms 100x larger (:func:`_cancelling_terms`).  Measured: at most
    0.032 of the radius (``COEFF_ULPS / 100`` fails here)."""
    mpmath = pytest.importorskip("mpmath")
    from quaderr.model import _extended, _extended_spectrum

    rng = np.random.default_rng(1)
    worst = 0.0
    for _ in range(16):
        c = np.exp(1j * rng.uniform(-3, 3)) * rng.uniform(0.5, 2)
        d = _cusp(10 ** rng.uniform(0, 6), c, rng.uniform(-3, 3), rng.uniform(-3, 3))
        if rng.uniform() < 0.5:
            d = Distortion(**{name: getattr(d, name) for name in (
                "cos_offset", "sin_offset", "cos_amplitude", "sin_amplitude", "cos_phase",
                "sin_phase")}, cos_harmonics={3: (0.01, rng.uniform(-3, 3))})
        else:
            d = _cancelling_terms(d, 100.0)
        gamma = _extended.laurent_coefficients_mp(d)
        with mpmath.workdps(40):
            errors = _extended_spectrum.coefficient_errors(d, gamma)
        poly, low = _extended_spectrum._trim(gamma)
        roots, radii, _ = _extended_spectrum._roots_and_radii(
            poly, errors[low : low + len(poly)], 40)
        fine, _ = _extended_spectrum._trim(_extended.laurent_coefficients_mp(d, dps=120))
        exact = _extended.polynomial_roots_mp(fine, dps=120, init=[complex(r) for r in roots])
        with mpmath.workdps(120):
            for r, radius in zip(roots, radii, strict=True):
                worst = max(worst, float(min(abs(r - x) for x in exact) / radius))
    assert worst <= 1.0, worst


def test_escalated_member_of_a_batch_matches_it_alone() -> None:
    """In a ``(2, 2)`` batch only the cusp members are recomputed; every member's DC, harmonics
    and rms equal those of the member alone, and the batch raises no spectrum warning."""
    from quaderr.model.distortion import SCALAR_FIELDS

    members = [CASES["cusp 3 sigma"], Distortion(cos_offset=0.1, sin_phase=0.02),
               CASES["cusp 3 sigma at 143 deg"], Distortion(sin_amplitude=0.9)]
    def stack(values: list) -> np.ndarray:
        return np.array([float(v) for v in values]).reshape(2, 2)

    fields = {name: stack([getattr(m, name) for m in members]) for name in SCALAR_FIELDS}
    for kind in ("cos_harmonics", "sin_harmonics"):
        orders = sorted({k for m in members for k in getattr(m, kind)})
        fields[kind] = {k: tuple(stack([getattr(m, kind).get(k, (0.0, 0.0))[i] for m in members])
                                 for i in (0, 1)) for k in orders}
    batch = Distortion(**fields)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        spec = error_spectrum(batch, 8)
        metrics = error_metrics(batch)
    assert not [w for w in caught
                if issubclass(w.category, (JumpUncertaintyWarning, ParsevalRoundingWarning))]
    for index, member in zip(np.ndindex(2, 2), members, strict=True):
        alone, alone_rms, _ = _spectrum_and_warnings(member)
        assert float(spec.dc[index]) == float(alone.dc)
        np.testing.assert_array_equal(spec.harmonics[index], alone.harmonics)
        assert float(metrics.rms[index]) == alone_rms
        assert float(metrics.dc[index]) == float(alone.dc)


@pytest.mark.parametrize("distance", [-1.5, 0.5, 1.5, 10.0, 1e6])
def test_curve_on_the_real_axis_is_exact_or_warned(distance: float) -> None:
    """``w = 1 - a + cos(theta)`` with every ``gamma`` real, so ``Im w = 0`` exactly: ``eps`` is
    ``pi`` (``Arg(-1)``) on the dip ``|theta - pi| < s``, ``cos s = 1 - a``, and 0 elsewhere, so
    ``C0 = s``, ``H_n = 2i (-1)^n sin(n s)/n`` and ``rms = sqrt(pi s)`` (in mpmath from the float
    parameters).  ``a = distance sigma_w``: 1.5 rounding bounds is issue 7's exact-boundary case.
    Main: the noise of ``Im w`` gave crossings and the sign of ``Arg w'`` at the passages, rms
    5.4e-4 .. 7.2e-4 rad off within 2 sigma (stated 5e-7), DC 3.3e-7 off at 1.5 sigma (stated
    1.4e-7), DC 3.1 and rms 3.6 off at 1e6 sigma (stated 1.6e-10).  Now exact to 1e-12; the
    stated bound (a curve just off the axis could turn the dip's sign) is 2e-3 .. 0.09 rad."""
    mpmath = pytest.importorskip("mpmath")
    sigma = float(_trig.error_bound(Distortion.from_laurent(
        np.array([0, 0, 0.5, 1.0, 0.5], complex)).laurent_coefficients()[None])[0])
    d = Distortion.from_laurent(np.array([0, 0, 0.5, 1.0 - distance * sigma, 0.5], complex))
    g = d.laurent_coefficients()
    assert np.all(g.imag == 0)
    assert g[2] == g[4] == 0.5
    with mpmath.workdps(40):
        # gamma_1 = (A_c + A_s) / 2 = 1 - a (phases and common signals 0)
        a = 1 - (mpmath.mpf(float(d.cos_amplitude)) + mpmath.mpf(float(d.sin_amplitude))) / 2
        s = mpmath.pi - mpmath.acos(a - 1) if a > 0 else mpmath.mpf(0)
        dc0, rms0 = float(s), float(mpmath.sqrt(mpmath.pi * s))
        harm0 = np.array([complex(2j * (-1) ** n * mpmath.sin(n * s) / n) for n in range(1, 9)])
    spec, rms, stated = _spectrum_and_warnings(d)
    off = {"dc": abs(float(spec.dc) - dc0), "rms": abs(rms - rms0),
           "harmonics": float(np.max(np.abs(spec.harmonics - harm0)))}
    assert max(off.values()) <= max(SPECTRUM_TOL, stated), f"off by {off}, stated {stated:.3g}"


@pytest.mark.parametrize(("modulus", "angle", "extra"), [
    (0.99, 0.4, (-1.5, 0.3)),
    (0.999, 2.0, (-1.2 + 0.5j, 0.2j)),
    (0.9999, 0.4, (2.0j, -0.5, 0.1, 3.0)),
    (0.9999, 2.0, (-1.2 + 0.5j, 0.2j)),
])
def test_cancelling_pair_with_a_jump_matches_the_oracle(
    modulus: float, angle: float, extra: tuple[complex, ...]
) -> None:
    """A cancelling root pair ``r, 1/conj(r)`` next to the circle (the curve passes about
    ``(1 - |r|)^2`` from the origin) together with a crossing of the negative real axis (the
    ``extra`` roots give one), the case that docs/theory.md 6.7 leaves to a warning.  Against the
    mpmath oracle: DC, H_1..H_8 and rms off by at most ``max(SPECTRUM_TOL, stated)``, the
    extremes by at most PEAK_TOL.  Measured: <= 2.8e-13 rad up to ``|r| = 0.999`` with no warning
    of the spectrum; at 0.9999 4.3e-11 rad with 4.3e-10 .. 6.3e-10 stated (the straddling pair's
    ``root_uncertainty``); extremes exact."""
    from quaderr.model.metrics import PEAK_TOL

    r = modulus * np.exp(1j * angle)
    d = Distortion.from_laurent(np.poly([r, 1 / np.conj(r), *extra])[::-1] * (0.8 * np.exp(0.3j)))
    assert int(np.sum(np.isfinite(jump_points(d).angle) & ~jump_points(d).through_origin)) == 1
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        spec = error_spectrum(d, 8)
    # DC and harmonics against the spectrum's own bound only (the rms's Parseval bound, 3.75e-9
    # at |r| = 0.9999, says nothing about them).
    stated_spectrum = _stated(caught)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        m = error_metrics(d)
    stated_rms = _stated([w for w in caught
                          if issubclass(w.category, (JumpUncertaintyWarning,
                                                     ParsevalRoundingWarning))])
    oracle = Oracle(d)
    dc0, harm0, rms0 = oracle.spectrum(8)
    off = max(abs(float(spec.dc) - dc0), float(np.max(np.abs(spec.harmonics - harm0))))
    assert off <= max(SPECTRUM_TOL, stated_spectrum), f"off by {off:.3g}, {stated_spectrum:.3g}"
    off_rms = abs(float(m.rms) - rms0)
    assert off_rms <= max(SPECTRUM_TOL, stated_rms), f"rms off by {off_rms:.3g}, {stated_rms:.3g}"
    high, low = oracle.extrema()
    assert abs(float(m.maximum) - high) <= PEAK_TOL
    assert abs(float(m.minimum) - low) <= PEAK_TOL


@pytest.mark.parametrize("tilt", [1e-13, -3e-12])
def test_curve_just_off_the_real_axis_keeps_its_crossings(tilt: float) -> None:
    """``w = -1 + cos(theta)/2 + i tilt sin(theta)``: far from the origin, within ``1e-13`` of the
    real axis, but not on it beyond rounding (``sum |c_p| = |tilt|`` against ``2 sigma_w =
    2e-14``), so its two crossings (``theta = 0, pi``, jumps of ``2 pi``) are real and
    ``eps ~ +-pi`` flips between the halves of the turn.  Against the oracle: exact.  Taken for
    a curve on the axis (the bound of ``crossing_points`` 100x looser) its crossings would be
    dropped and the DC pi off."""
    gamma = np.array([0, 0, 0.25 - tilt / 2, -1.0, 0.25 + tilt / 2], complex)
    d = Distortion.from_laurent(gamma)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        spec = error_spectrum(d, 8)
        rms = float(error_metrics(d).rms)
    dc0, harm0, rms0 = Oracle(d).spectrum(8)
    off = max(abs(float(spec.dc) - dc0), abs(rms - rms0),
              float(np.max(np.abs(spec.harmonics - harm0))))
    assert off <= SPECTRUM_TOL, f"off by {off:.3g}"


@pytest.mark.parametrize("level", [0.3125, 0.4375])
def test_real_curve_with_two_dips_is_exact(level: float) -> None:
    """``w = level + cos(2 theta)/2``: ``Cos = (level + 1/4) cos t + cos(3t)/4``, ``Sin = (level -
    1/4) sin t + sin(3t)/4``, every ``gamma`` real and ``d_2 = d_-2`` exactly (checked in mpmath
    at 50 digits from the float parameters; ``Distortion.from_laurent`` would leave ``d_2 - d_-2
    = 3e-17``, a curve just off the axis).  ``eps = pi`` on the measure ``M = 2 (pi - acos(-2
    level))`` where ``w < 0``, so ``C0 = M / 2`` and ``rms = sqrt(pi M / 2)``.  Main: DC 1.79 and
    4.46 rad off, no spectrum warning; now exact to 2.2e-15, with the bound for a curve just off
    the axis stated (9.2 and 4.7 rad)."""
    mpmath = pytest.importorskip("mpmath")
    from oracle import _gammas

    d = Distortion(cos_amplitude=level + 0.25, sin_amplitude=level - 0.25,
                   cos_harmonics={3: (0.25, 0.0)}, sin_harmonics={3: (0.25, 0.0)})
    with mpmath.workdps(50):
        exact = _gammas(d)
        assert {k: v for k, v in exact.items() if v != 0} == {1: level, -1: 0.25, 3: 0.25}
        measure = 2 * (mpmath.pi - mpmath.acos(-2 * mpmath.mpf(level)))
        dc0, rms0 = float(measure / 2), float(mpmath.sqrt(mpmath.pi * measure / 2))
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # stated bounds: the real-axis test above checks them
        dc, rms = float(error_spectrum(d, 4).dc), float(error_metrics(d).rms)
    assert abs(dc - dc0) <= SPECTRUM_TOL
    assert abs(rms - rms0) <= SPECTRUM_TOL
