"""Exactness near every boundary of the theory, against the mpmath oracle (issue 7).

The population (tests/edge_population.py) sits at controlled distances from each boundary.  By
default a seeded subset runs; with CI=true (or QUADERR_FULL_EDGES=1) the whole population does.
Targets: pointwise max(1e-9 deg, 1e-13/|z| deg); DC, H_1..H_16 and rms 1e-9 deg; peak and
peak-to-peak 1e-6 deg -- or a QuaderrWarning whose stated bound covers the deviation.
"""

from __future__ import annotations

import os
import re
import warnings
from functools import cache

import numpy as np
import pytest

from edge_population import population
from oracle import Oracle
from quaderr import Distortion, angle_error, error_spectrum, exact_error, wrap
from quaderr._warnings import JumpUncertaintyWarning, PeakUncertaintyWarning, QuaderrWarning
from quaderr.model import error_metrics
from quaderr.model.metrics import _parseval_power
from quaderr.model.theory import factorize, harmonic_components, jump_points

DEG = 180 / np.pi
SPEC_TOL = np.radians(1e-9)
PEAK_TOL = np.radians(1e-6)
N_HARM = 16
FULL = os.environ.get("CI") == "true" or os.environ.get("QUADERR_FULL_EDGES") == "1"
MEMBERS = population(1)
SELECTED = range(len(MEMBERS)) if FULL else range(0, len(MEMBERS), 7)


def _ids(i: int) -> str:
    family, distance, _ = MEMBERS[i]
    return f"{i}-{family}-{distance:.0e}"


@cache
def _oracle(i: int) -> tuple[Oracle, float, np.ndarray, float, float, float]:
    o = Oracle(MEMBERS[i][2])
    dc, harm, rms = o.spectrum(N_HARM)
    sup, inf = o.extrema()
    return o, dc, harm, rms, sup, inf


def _run(fn, *args, exclude: type[Warning] | None = None):  # type: ignore[no-untyped-def]
    """Call fn, collecting QuaderrWarnings (any other warning is an error), but ``exclude``."""
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("error")
        warnings.simplefilter("always", QuaderrWarning)
        out = fn(*args)
    return out, [str(w.message) for w in caught
                 if exclude is None or not issubclass(w.category, exclude)]


def _stated(messages: list[str], pattern: str) -> float:
    """The largest number stated in warnings matching pattern (0 if none)."""
    values = [float(m.group(1)) for text in messages if (m := re.search(pattern, text))]
    return max(values, default=0.0)


@pytest.mark.parametrize("i", SELECTED, ids=_ids)
def test_pointwise_matches_oracle(i: int) -> None:
    o, *_ = _oracle(i)
    d = MEMBERS[i][2]
    rng = np.random.default_rng(i)
    theta = [rng.uniform(0, 2 * np.pi, 24)]
    for t, dist in o.singular:  # right next to every near-singularity
        t = float(t)
        theta.append(t + float(dist) * np.array([-3.0, -1.0, 0.0, 1.0, 3.0]))
    theta.append(np.array([float(t) for t, _ in o.crossings]))
    angles = np.concatenate(theta)
    truth = o.error(angles)
    sin, cos = d.signals(angles)
    # |z| relative to the size of the coefficients (1 for an ideal sensor): the condition
    # number of Arg z under rounding of the signals.
    scale = np.sum(np.abs(d.laurent_coefficients()))
    tol = np.maximum(1e-9, 1e-13 * scale / np.hypot(sin, cos)) / DEG
    for name, value in (("exact_error", exact_error(angles, d)), ("atan2", angle_error(angles, d))):
        dev = np.abs(wrap(value - truth))
        assert np.all(dev <= tol), (name, np.max(dev / tol), angles[np.argmax(dev / tol)])


@pytest.mark.parametrize("i", SELECTED, ids=_ids)
def test_spectrum_and_rms_match_oracle(i: int) -> None:
    _, dc, harm, rms, _, _ = _oracle(i)
    d = MEMBERS[i][2]
    spec, msgs = _run(error_spectrum, d, N_HARM)
    # The peak warnings (PeakUncertaintyWarning) say nothing about DC, H_n or the rms: only the
    # spectrum's and the rms's own bounds are an allowance here.
    metrics, msgs2 = _run(error_metrics, d, exclude=PeakUncertaintyWarning)
    allowed = max(SPEC_TOL, _stated(msgs + msgs2, r"uncertain by up to ([0-9.e+-]+) rad"))
    assert abs(float(spec.dc) - dc) <= allowed
    assert np.max(np.abs(spec.harmonics - harm)) <= allowed
    assert abs(float(metrics.rms) - rms) <= max(allowed, 1e-14)
    assert abs(float(metrics.dc) - dc) <= allowed


@pytest.mark.parametrize("i", SELECTED, ids=_ids)
def test_peaks_match_oracle(i: int) -> None:
    _, _, _, _, sup, inf = _oracle(i)
    d = MEMBERS[i][2]
    metrics, msgs = _run(error_metrics, d)
    window = _stated(msgs, r"window ([0-9.e+-]+) rad wide")
    if window:  # the supremum hides in a sub-ulp window: it must still be the true one
        assert window < np.spacing(2 * np.pi)
    assert abs(float(metrics.maximum) - sup) <= PEAK_TOL
    assert abs(float(metrics.minimum) - inf) <= PEAK_TOL
    peak = max(abs(sup), abs(inf))
    assert abs(float(metrics.peak) - peak) <= PEAK_TOL
    assert abs(float(metrics.peak_to_peak) - (sup - inf)) <= PEAK_TOL


# ---------------------------------------------------------------- the reported failures
def test_offset_just_beyond_amplitude_is_not_snapped() -> None:
    d = Distortion(cos_offset=1 + 5e-13)
    theta = np.array([np.pi, np.pi - 1e-12, np.pi + 1e-12, 1.0])
    truth = Oracle(d).error(theta)
    assert np.max(np.abs(wrap(exact_error(theta, d) - truth))) * DEG < 1e-9
    with pytest.warns(QuaderrWarning, match="window"):
        metrics = error_metrics(d)
    assert float(metrics.peak) == np.pi  # the supremum, 180 deg (was 90 deg)


def _tangent(delta: float) -> Distortion:
    base = Distortion(sin_amplitude=1.2, sin_phase=0.2, cos_harmonics={2: (0.25, 0.4)})
    top = 0.32651890127625427  # max of its error, refined with mpmath below
    return Distortion.from_laurent(base.laurent_coefficients() * np.exp(1j * (np.pi - top + delta)))


@pytest.mark.parametrize("delta", [1e-6, -1e-6, 1e-8, -1e-8])
def test_split_tangency_against_oracle(delta: float) -> None:
    d = _tangent(delta)
    o = Oracle(d)
    assert len(o.crossings) == (2 if delta > 0 else 0)
    spec, msgs = _run(error_spectrum, d, N_HARM)
    metrics, _ = _run(error_metrics, d)
    dc, harm, _ = o.spectrum(N_HARM)
    # At 1e-8 the float64 bound (about 1e-10 rad) exceeds 1e-9 deg: the member is recomputed at
    # 40 digits (docs/theory.md 6.9) and comes out exact, with no warning, like the others.
    assert not msgs
    assert abs(float(spec.dc) - dc) < SPEC_TOL
    assert np.max(np.abs(spec.harmonics - harm)) < SPEC_TOL
    sup, inf = o.extrema()
    assert abs(float(metrics.peak_to_peak) - (sup - inf)) < PEAK_TOL


def test_tangency_float64_cannot_decide_is_exact_without_warning() -> None:
    # Float64 cannot tell two crossings from none here (bound 2.8e-7 rad, it warned); the
    # parameters decide it, and 40 digits read them (docs/theory.md 6.9).
    d = _tangent(0.0)
    spec, msgs = _run(error_spectrum, d, N_HARM)
    assert not msgs
    dc, harm, _ = Oracle(d).spectrum(N_HARM)
    assert abs(float(spec.dc) - dc) < SPEC_TOL
    assert np.max(np.abs(spec.harmonics - harm)) < SPEC_TOL


# ---------------------------------------------------------------- completeness, clamps, phases
def test_crowded_stationary_points_of_high_orders() -> None:
    rng = np.random.default_rng(3)
    for _ in range(3):
        d = Distortion(
            cos_harmonics={15: (0.05, rng.uniform(-3, 3)), 11: (0.04, rng.uniform(-3, 3))},
            sin_harmonics={13: (0.05, rng.uniform(-3, 3))},
        )
        sup, inf = Oracle(d).extrema()
        m = error_metrics(d)
        assert abs(float(m.maximum) - sup) < 1e-12
        assert abs(float(m.minimum) - inf) < 1e-12


def test_parseval_clamp_on_an_error_free_curve() -> None:
    # w = |u - r|^2 > 0: amplitude modulation only, the error is 0 everywhere.  The root pair
    # r, 1/conj r cancels in every H_n, and the computed Parseval sum comes out -1.2e-29: the
    # clamp at 0 (docs/theory.md 6.7) gives rms 0, not nan.
    r = 0.8
    d = Distortion.from_laurent(np.array([0, 0, -r, 1 + r * r, -r]))
    fac = factorize(d)
    comps = harmonic_components(fac, jump_points(fac))
    assert _parseval_power(comps.weight, comps.base)[0][0] < 0
    _, _, rms = Oracle(d).spectrum(1)
    assert rms < 1e-15
    assert abs(float(error_metrics(d).rms) - rms) <= SPEC_TOL


def _cancelling(radius: float, lean: float) -> Distortion:
    """``w ~ |u - r|^2 (1 + lean)``: a root pair ``r``, ``(1 + lean)/conj r`` next to the circle,
    whose components cancel in every ``H_n`` up to ``lean`` (0: an error-free curve)."""
    r1 = radius * np.exp(0.4j)
    r2 = np.exp(0.4j) * (1 + lean) / radius
    lead = -np.conj(r1)
    return Distortion.from_laurent(np.array([0, 0, lead * r1 * r2, -lead * (r1 + r2), lead]))


def _rms_and_warnings(d: Distortion) -> tuple[float, list[str]]:
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        rms = float(error_metrics(d).rms)
    # Next to the circle the pair is also a cusp next to the origin: its (separate) warning on
    # the spectrum is not the subject here.  The peaks there (the curve passes |w| ~
    # (1 - radius)^2 from the origin, where float64 gives eps only to 2 sigma_w / |w|) come
    # from extended precision and must not warn either.
    return rms, [str(w.message) for w in caught if w.category is not JumpUncertaintyWarning]


def _count_escalations(monkeypatch: pytest.MonkeyPatch) -> list[int]:
    """Record every member sent to ``_extended_spectrum.spectrum_mp`` (the list grows)."""
    from quaderr.model import _extended_spectrum

    calls: list[int] = []
    real = _extended_spectrum.spectrum_mp

    def spy(d: Distortion, n_harmonics: int, **kwargs: object) -> object:
        calls.append(n_harmonics)
        return real(d, n_harmonics, **kwargs)  # type: ignore[arg-type]

    monkeypatch.setattr(_extended_spectrum, "spectrum_mp", spy)
    return calls


@pytest.mark.parametrize("radius", [0.9, 0.95, 0.97, 0.99, 0.999])
@pytest.mark.parametrize("lean", [0.0, 1e-12])
def test_cancelling_root_pair_next_to_the_circle(
    radius: float, lean: float, monkeypatch: pytest.MonkeyPatch
) -> None:
    # docs/theory.md 6.7: the closed-form Li2 pairs round by ~EPS |c_a c_b| absolutely, which
    # gave an rms of 1.05e-8 rad for the error-free curve at |r| = 0.95.  The rounding bound
    # sends such rows to the direct sum, whose error is first order: exact, no warning.
    # The Parseval sum of these the float64 path decides itself: none is sent to the
    # extended-precision escalation for its rms bound (which would hide a loosened rounding
    # bound or a shortened direct sum behind 40 digits); at |r| = 0.999 the straddling pair's
    # root bound sends it there (a cusp's trigger, docs/theory.md 6.8), and only that.
    from quaderr.model._escalate_spectrum import root_rows

    d = _cancelling(radius, lean)
    by_roots = root_rows(jump_points(d).root_uncertainty, SPEC_TOL).size
    escalated = _count_escalations(monkeypatch)
    rms, messages = _rms_and_warnings(d)
    assert messages == []
    assert len(escalated) == by_roots
    _, _, exact = Oracle(d).spectrum(1)
    assert abs(rms - exact) <= SPEC_TOL


def test_parseval_rounding_bound_holds_on_cancelling_pairs() -> None:
    # The stated bound of the pair sum's rounding (metrics.CLOSED_FORM_ULPS) must hold where it
    # matters, on cancelling root pairs next to the circle, against the direct sum (first-order
    # error, ~1e-30 here).  It is a worst case: 70x .. 1000x the rounding seen (median 280x).
    from quaderr.model.metrics import _direct_power

    rng = np.random.default_rng(7)
    tightest = np.inf
    for _ in range(60):
        radius = 1 - 10 ** rng.uniform(-3.5, np.log10(0.05))
        d = _cancelling(radius, 0.0) if rng.uniform() < 0.5 else _cancelling(radius, 1e-9)
        fac = factorize(d)
        comps = harmonic_components(fac, jump_points(fac))
        power, tail_error, _ = _parseval_power(comps.weight, comps.base)
        direct, _ = _direct_power(comps.weight[0], comps.base[0], float(comps.dc[0]), 0.0)
        off = abs(float(power[0]) - direct)
        assert off <= tail_error[0]
        tightest = min(tightest, tail_error[0] / off)
    assert tightest < 100, tightest


def test_parseval_series_rounding_bound_holds_on_cancelling_pairs() -> None:
    # The stated rounding of the remainder series (metrics._dilog_remainder, pairs with
    # DILOG_PAIR < |x_ab| <= DILOG_SERIES) must hold on cancelling root pairs, whose pair terms
    # cancel while their roundings do not, against the same pair sum in mpmath (40 digits) from
    # the same float64 bases and weights.  A worst case: 20x .. 7000x the rounding seen (median
    # 76x), so the bound /100 fails here.
    import mpmath as mp

    from quaderr.model.metrics import DILOG_PAIR, DILOG_SERIES, DILOG_TERMS, _dilog_remainder

    rng = np.random.default_rng(7)
    tightest = np.inf
    with mp.workdps(40):
        for _ in range(24):
            d = _cancelling(np.sqrt(rng.uniform(0.6, 0.9)), [0.0, 1e-14, 1e-9][rng.integers(3)])
            fac = factorize(d)
            comps = harmonic_components(fac, jump_points(fac))
            keep = comps.weight[0] != 0
            c, b = comps.weight[0][keep], comps.base[0][keep]
            tail, bound, exact = 0.0, 0.0, mp.mpf(0)
            for i in range(c.size):
                for j in range(i, c.size):
                    x = b[i] * np.conj(b[j])
                    assert abs(x) <= DILOG_SERIES  # the series, not the closed form
                    if abs(x) <= DILOG_PAIR:
                        continue
                    twice, coupling = (2.0 if i < j else 1.0), c[i] * np.conj(c[j])
                    rest, rounding = _dilog_remainder(np.array([x]))
                    tail += twice * float((coupling * rest[0]).real)
                    bound += twice * abs(coupling) * float(rounding[0])
                    xm = mp.mpc(b[i]) * mp.conj(mp.mpc(b[j]))
                    r_exact = mp.polylog(2, xm) - mp.fsum(
                        xm**n / n**2 for n in range(1, DILOG_TERMS + 1))
                    exact += twice * mp.re(mp.mpc(coupling) * r_exact)
            off = abs(tail - float(exact))
            assert off <= bound, (off, bound)
            tightest = min(tightest, bound / off)
    assert tightest < 100, tightest


def _cancelling_components(
    radius: float, lean: float
) -> tuple[np.ndarray, np.ndarray, float]:
    """Weights, bases (the used ones) and DC of the components of ``_cancelling(radius, lean)``."""
    fac = factorize(_cancelling(radius, lean))
    comps = harmonic_components(fac, jump_points(fac))
    keep = comps.weight[0] != 0
    return comps.weight[0][keep], comps.base[0][keep], float(comps.dc[0])


def test_parseval_head_rounding_bound_holds_on_cancelling_pairs() -> None:
    # The stated rounding of the first DILOG_TERMS harmonics in _parseval_power,
    # sqrt(sum_n e_n^2 / n^2) with |e_n| <= (m + 3 n + 2) EPS sum |c_a| |b_a|^n, must hold on
    # cancelling root pairs (each n H_n cancels to ~0, its rounding does not), against n H_n in
    # mpmath (40 digits) from the same float64 bases and weights, the float64 sum computed as
    # _parseval_power does.  A worst case: 45x .. 150x the rounding seen, so /100 fails here.
    import mpmath as mp

    from quaderr.model.metrics import DILOG_TERMS

    rng = np.random.default_rng(11)
    tightest = np.inf
    with mp.workdps(40):
        for _ in range(12):
            c, b, _ = _cancelling_components(np.sqrt(rng.uniform(0.6, 0.99)),
                                             [0.0, 1e-14, 1e-9][rng.integers(3)])
            cm, bm = [mp.mpc(x) for x in c], [mp.mpc(x) for x in b]
            err2 = mp.mpf(0)
            power_n = np.ones_like(b)
            for n in range(1, DILOG_TERMS + 1):
                power_n = power_n * b
                term = c * power_n
                total = term[0]
                for j in range(1, term.size):
                    total += term[j]
                exact = mp.fsum(ci * bi**n for ci, bi in zip(cm, bm, strict=True))
                err2 += abs(mp.mpc(total) - exact) ** 2 / n**2
            _, _, head_error = _parseval_power(c[None], b[None])
            off = float(mp.sqrt(err2))
            assert off <= head_error[0], (off, head_error[0])
            tightest = min(tightest, head_error[0] / off)
    assert tightest < 100, tightest


def test_direct_sum_rounding_bound_holds_on_cancelling_pairs() -> None:
    # metrics._direct_power's stated bound on the rms (rounding of b^n = exp(n log b) and of the
    # sums, plus the truncation) must hold on cancelling root pairs against the rms of the same
    # float64 components in mpmath (40 digits; sum_{a,b} c_a conj(c_b) Li2(b_a conj(b_b))).
    # A worst case: 23x .. 1e4x the error seen, so the rounding part /100 fails here.
    import mpmath as mp

    from quaderr.model.metrics import _direct_power

    rng = np.random.default_rng(12)
    tightest = np.inf
    with mp.workdps(40):
        for _ in range(12):
            c, b, dc = _cancelling_components(np.sqrt(rng.uniform(0.3, 0.95)),
                                              [0.0, 1e-14, 1e-9][rng.integers(3)])
            power, bound = _direct_power(c, b, dc, 0.0)
            cm, bm = [mp.mpc(x) for x in c], [mp.mpc(x) for x in b]
            pairs = mp.fsum(ci * mp.conj(cj) * mp.polylog(2, bi * mp.conj(bj))
                            for ci, bi in zip(cm, bm, strict=True)
                            for cj, bj in zip(cm, bm, strict=True))
            exact = float(mp.sqrt(mp.mpf(dc) ** 2 + mp.re(pairs) / 2))
            off = abs(float(np.sqrt(dc * dc + power / 2)) - exact)
            assert off <= bound, (off, bound)
            tightest = min(tightest, bound / off)
    assert tightest < 100, tightest


@pytest.mark.parametrize("radius", [0.9999, 0.99999])
def test_cancelling_root_pair_beyond_the_direct_sum_is_exact(radius: float) -> None:
    # |r| = 0.9999: 2^16 direct terms do not reach, and the float64 pair sum's bound is 3.75e-9
    # rad (true error 2.8e-12); such a member is recomputed from its parameters at 40 digits
    # (docs/theory.md 6.9, model/_escalate_spectrum.py): exact, no warning.
    d = _cancelling(radius, 0.0)
    rms, messages = _rms_and_warnings(d)
    assert messages == []
    _, _, exact = Oracle(d).spectrum(1)
    assert abs(rms - exact) <= SPEC_TOL


def test_tiny_harmonic_keeps_its_phase() -> None:
    # Sin offset y: H_n = (i y)^n / n, so H_2 = -y^2/2 (phase pi) even at 5e-15 rad.
    spec = error_spectrum(Distortion(sin_offset=1e-7), 3)
    assert spec.amplitude[1] == pytest.approx(5e-15, rel=1e-6)
    assert spec.phase[1] == pytest.approx(np.pi)


@pytest.mark.parametrize("amplitude", [1e-300, 1e-30, 1e-17, 1e-12, 1e-9])
@pytest.mark.parametrize("order", [2, 7, 15])
def test_tiny_harmonic_next_to_order_one(amplitude: float, order: int) -> None:
    # Roots lost by the eigenvalue solver for wide coefficient ranges (Aberth fallback) and the
    # rms of a tiny error (Parseval summed after the cancellation, not before).
    for base in ({"cos_amplitude": 2.0}, {}, {"sin_amplitude": -0.5}):
        d = Distortion(sin_harmonics={order: (amplitude, 0.3)}, **base)
        plain = Distortion(**base)
        theta = np.linspace(0.1, 6.0, 9)
        change = np.abs(exact_error(theta, d) - exact_error(theta, plain))
        assert np.max(change) <= 3 * amplitude + 1e-14
        h, h0 = error_spectrum(d, 6).harmonics, error_spectrum(plain, 6).harmonics
        assert np.max(np.abs(h - h0)) <= 3 * amplitude + 1e-14
    if amplitude >= 1e-12:
        d = Distortion(sin_harmonics={order: (amplitude, 0.3)})
        _, _, rms = Oracle(d).spectrum(2)
        assert float(error_metrics(d).rms) == pytest.approx(rms, rel=1e-6)


def test_peak_window_warning_threshold() -> None:
    # A0 = 1 + delta: eps -> 180 deg at theta = pi with slope ~ 1/delta, so |eps| is within
    # 1e-6 deg of 180 deg only in a window of about PEAK_TOL * delta.
    with pytest.warns(QuaderrWarning, match="window") as record:
        m = error_metrics(Distortion(cos_offset=1 + 1e-9))
    width = float(re.search(r"window ([0-9.e+-]+) rad", str(record[0].message)).group(1))
    assert width == pytest.approx(PEAK_TOL * 1e-9, rel=0.01)
    assert float(m.peak) == np.pi
    metrics, msgs = _run(error_metrics, Distortion(cos_offset=1 + 1e-6))  # 1.7e-14 rad: visible
    assert not msgs
    assert float(metrics.peak) == np.pi
