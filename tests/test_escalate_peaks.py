"""The extremes next to the origin from extended precision (model/_escalate_peaks.py; issue 7).

Peak and peak-to-peak are exact to 1e-6 deg, or, where the supremum is reached only inside a
window narrower than the float64 resolution of theta, a PeakUncertaintyWarning gives the
window's width (docs/theory.md 6.6, 6.6a).  Checked against tests/oracle.py and closed forms.
"""

from __future__ import annotations

import re
import warnings

import mpmath as mp
import numpy as np
import pytest

from oracle import Oracle
from quaderr import Distortion, ParsevalRoundingWarning, PeakUncertaintyWarning
from quaderr.model import error_metrics, metrics
from quaderr.model._escalate_peaks import escalated_extremes
from quaderr.model.metrics import PEAK_TOL, error_extrema

SPACING = float(np.spacing(2 * np.pi))


def _dip(s: float) -> Distortion:
    """``w = (1 + cos theta) - i s e^{-i theta}``: the curve passes ``s`` from the origin at
    ``theta = pi``, exactly so from float64 parameters (all phases 0).

    At ``theta = pi + x``: ``w ~ x^2/2 + s x + i s``, so ``eps`` rises to ``pi/2 + s/2`` at
    ``x = -s`` with ``eps'' = -1/s``: the maximum is reached within ``PEAK_TOL`` only inside a
    window ``2 sqrt(2 PEAK_TOL s)`` wide (3.7e-19 rad at ``s = 1e-30``, 3.7e-11 at ``1e-14``).
    The float64 coefficients are rounded by ~1e-16, far more than ``s``.
    """
    return Distortion(cos_offset=0.5, sin_offset=-s, cos_harmonics={2: (0.5, 0.0)},
                      sin_harmonics={2: (0.5, 0.0)})


def _true_maximum(s: float) -> float:
    """The maximum of ``eps`` of :func:`_dip`, from the signals themselves at 80 digits
    (``Cos = 1/2 + cos t + cos 2t / 2``, ``Sin = -s + sin t + sin 2t / 2``; the oracle's 30
    digits are not enough at ``s = 1e-30``): ``eps' = Im(z'/z) - 1`` changes sign on
    ``[pi - 3s, pi]`` (``+2`` and ``-1`` at the ends), bisected there."""
    with mp.workdps(80):
        def z(t: mp.mpf) -> mp.mpc:
            return mp.mpc(mp.mpf(0.5) + mp.cos(t) + mp.cos(2 * t) / 2,
                          -mp.mpf(s) + mp.sin(t) + mp.sin(2 * t) / 2)

        def slope(t: mp.mpf) -> mp.mpf:
            dz = mp.mpc(-mp.sin(t) - mp.sin(2 * t), mp.cos(t) + mp.cos(2 * t))
            return mp.im(dz / z(t)) - 1

        lo, hi = mp.pi - 3 * mp.mpf(s), +mp.pi
        assert slope(lo) > 0 > slope(hi)
        for _ in range(200):
            mid = (lo + hi) / 2
            lo, hi = (mid, hi) if slope(mid) > 0 else (lo, mid)
        return float(mp.arg(z(lo) * mp.expj(-lo)))


def _peak_warnings(fn, d):  # type: ignore[no-untyped-def]
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        out = fn(d)
    return out, [str(w.message) for w in caught if issubclass(w.category,
                                                              PeakUncertaintyWarning)]


@pytest.mark.parametrize("s", [1e-14, 1e-30])
def test_dip_narrower_than_an_ulp_warns_with_its_width(s: float) -> None:
    d = _dip(s)
    m, peak_warnings = _peak_warnings(error_metrics, d)
    truth = _true_maximum(s)
    assert abs(truth - (np.pi / 2 + s / 2)) <= 1e-15
    # The values are the true suprema either way (main: +-pi, from a pass taken as through
    # the origin, with a warning "uncertain by up to 3.14 rad").
    assert abs(float(m.maximum) - truth) <= 1e-12
    assert abs(float(m.minimum) - (-s / 2)) <= 1e-12
    width = 2 * np.sqrt(2 * PEAK_TOL * s)
    if width >= SPACING:
        assert peak_warnings == []
    else:
        assert len(peak_warnings) == 1
        stated = float(re.search(r"window ([0-9.e+-]+) rad wide", peak_warnings[0]).group(1))
        assert stated == pytest.approx(width, rel=0.01)


def test_precision_is_raised_where_forty_digits_do_not_give_eps() -> None:
    """At 40 digits ``eps`` at ``|w| = 1e-30`` is known to ~1e-9 rad, above ``PEAK_TOL / 100``:
    the escalation must go on to 80 digits (and stop at 40 where that is enough)."""
    far = escalated_extremes(_dip(1e-14), np.array([]), tol=PEAK_TOL)
    near = escalated_extremes(_dip(1e-30), np.array([]), tol=PEAK_TOL)
    assert far.resolved
    assert far.dps == 40
    assert near.resolved
    assert near.dps == 80
    assert abs(near.maximum - _true_maximum(1e-30)) <= 1e-15


def test_exact_pass_through_the_origin_gives_the_limits() -> None:
    """``z = 1 + e^{i theta}`` passes through the origin at ``pi``: ``eps = -theta/2`` on
    ``(-pi, pi)``, so sup and inf are the limits ``+-pi/2`` (main: warned, "uncertain by up to
    3.14 rad", and "inf" from the stationary points)."""
    m, peak_warnings = _peak_warnings(error_metrics, Distortion(cos_offset=1.0))
    assert peak_warnings == []
    assert float(m.maximum) == pytest.approx(np.pi / 2, abs=1e-15)
    assert float(m.minimum) == pytest.approx(-np.pi / 2, abs=1e-15)


def _cancelling(radius: float) -> Distortion:
    """An error-free curve ``w = |u - r|^2`` with the root pair ``r``, ``1/conj r``."""
    r1 = radius * np.exp(0.4j)
    r2 = np.exp(0.4j) / radius
    lead = -np.conj(r1)
    return Distortion.from_laurent(np.array([0, 0, lead * r1 * r2, -lead * (r1 + r2), lead]))


@pytest.mark.parametrize("radius", [0.99, 0.999, 0.9999])
def test_cancelling_pair_next_to_the_circle_gives_exact_peaks_without_warning(
    radius: float,
) -> None:
    """The curve passes ``(1 - |r|)^2`` from the origin; float64 knows ``eps`` there to
    ``2 sigma_w / |w|`` (main: a peak warning, 3.5e-8 rad stated at 0.999): now exact."""
    d = _cancelling(radius)
    m, peak_warnings = _peak_warnings(error_extrema, d)
    assert peak_warnings == []
    high, low = Oracle(d).extrema()
    assert abs(float(m.maximum) - high) <= PEAK_TOL / 100
    assert abs(float(m.minimum) - low) <= PEAK_TOL / 100


# ---------------------------------------------------------------- the warnings point at the caller
def _unresolved(*args, **kwargs):  # type: ignore[no-untyped-def]
    from quaderr.model._escalate_peaks import EscalatedExtremes

    return EscalatedExtremes(np.nan, np.nan, 0.0, False, 160, 1e-300, reason="forced")


@pytest.mark.parametrize("fn", [error_metrics, error_extrema])
def test_peak_warnings_point_at_the_callers_line(fn, monkeypatch) -> None:  # type: ignore[no-untyped-def]
    cases = [
        (Distortion(cos_offset=1 + 1e-9), "window"),  # +-pi in a sub-ulp window (6.6)
        (_dip(1e-30), "window"),  # a sub-ulp dip (6.6a)
    ]
    for d, text in cases:
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            fn(d)
        mine = [w for w in caught if issubclass(w.category, PeakUncertaintyWarning)]
        assert mine
        assert text in str(mine[0].message)
        assert {w.filename for w in mine} == {__file__}
    # the near-origin fallback (the extended path did not decide) and the stationary points
    monkeypatch.setattr(metrics, "escalated_extremes", _unresolved)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        fn(_dip(1e-14))
    mine = [w for w in caught if issubclass(w.category, PeakUncertaintyWarning)]
    assert len(mine) == 1
    assert "did not decide" in str(mine[0].message)
    assert mine[0].filename == __file__
    monkeypatch.setattr(metrics, "_undecided_stationary", lambda gamma, f, zeros: np.ones(
        f.shape[0]))
    with pytest.warns(PeakUncertaintyWarning, match="stationary points") as record:
        fn(Distortion(sin_amplitude=0.9))
    assert {w.filename for w in record} == {__file__}


def test_rms_warning_points_at_the_callers_line() -> None:
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        error_metrics(_cancelling(0.9999))
    mine = [w for w in caught if w.category is ParsevalRoundingWarning]
    assert len(mine) == 1
    assert mine[0].filename == __file__


def _pass(beta: float) -> Distortion:
    """``w ~ i beta + (1 + i) delta t + t^2 / 2`` at ``theta = t`` near 0 (``delta = 1e-9``),
    from exact float64 parameters: a regular pass ``beta`` from the origin (0: through it)."""
    return Distortion(cos_offset=-0.5, sin_offset=beta, cos_amplitude=1.0, sin_amplitude=1.0,
                      common_sin=1e-9, cos_harmonics={2: (-0.5, 0.0)},
                      sin_harmonics={2: (-0.5, 0.0)})


@pytest.mark.parametrize(("beta", "dps"), [(1e-39, 80), (1e-100, 160), (0.0, 160)])
def test_pass_next_to_the_origin_is_decided_or_taken_at_full_precision(
    beta: float, dps: int
) -> None:
    """Which side of the origin the curve passes decides whether it crosses the negative real
    axis there: a miss by ``beta`` gives a jump at ``t = -beta/delta`` (``Re w = -beta``), so
    ``+-pi`` within a window ``PEAK_TOL beta / delta``; a pass through the origin gives the
    limits ``Arg(+-w') = pi/4, -3 pi/4``, approached within a window ``2 PEAK_TOL |w'| / |w''|
    = 4.9e-17``.  A miss below the rounding at 40 digits must not be taken for a pass."""
    d = _pass(beta)
    found = escalated_extremes(d, np.array([]), tol=PEAK_TOL)
    assert found.resolved
    assert found.dps == dps
    m, peak_warnings = _peak_warnings(error_metrics, d)
    stated = float(re.search(r"window ([0-9.e+-]+) rad wide", peak_warnings[0]).group(1))
    if beta:
        assert (float(m.maximum), float(m.minimum)) == (np.pi, -np.pi)
        assert stated == pytest.approx(PEAK_TOL * beta / 1e-9, rel=1e-3)
    else:
        assert float(m.maximum) == pytest.approx(np.pi / 4, abs=1e-15)
        assert float(m.minimum) == pytest.approx(-3 * np.pi / 4, abs=1e-15)
        assert stated == pytest.approx(2 * PEAK_TOL * np.sqrt(2) * 1e-9, rel=1e-3)
