"""The stationary-point search of the peaks at its edges (issue 7), against the mpmath oracle.

``error_metrics`` takes the extremes from ``eps`` at every real zero of ``f = Im(conj(w) w')``
(``model._isolation.trig_zeros``), at samples across the windows where float64 cannot decide
them (``metrics._undecided_stationary``), and at the near-origin candidates.  The cases here:

* the near-triple family of tests/test_trig_isolation.py, whose ``f`` has rounding-level top
  harmonics: main warned "uncertain by up to inf rad" for 11 of 60 members although the peak
  is exact (the companion matrix's tight cluster at ``t = +-i`` gave disks over 3.2 rad);
* rows with a crossing, whose extremes are the limits ``+-pi`` whatever the stationary points;
* a near-cusp whose extremes are *not* at a root angle or root-pair midpoint (the near-origin
  candidates), so only the stationary search finds them: a curve almost on a ray from the
  origin, ``w = e^{i psi} (r + 1 - cos x + i delta h(x))``, whose extremes lie at about
  ``x = +-sqrt(2 r)``, where ``|f| ~ delta r`` is far below the rounding of ``f``'s own
  coefficients (``EPS |w| |w'|``): main took the zeros of that noise as certain and was off by
  1.1x PEAK_TOL without a warning.
"""

from __future__ import annotations

import re
import warnings

import numpy as np
import pytest

from edge_population import population
from oracle import Oracle
from quaderr import Distortion, JumpUncertaintyWarning, ParsevalRoundingWarning
from quaderr.model import error_metrics
from quaderr.model.metrics import PEAK_TOL
from test_trig_isolation import _stationary_distortion

STATIONARY = "stationary points of the error"


def _run(d: Distortion) -> tuple[object, list[warnings.WarningMessage]]:
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        m = error_metrics(d)
    return m, list(caught)


def _stated(caught: list[warnings.WarningMessage], text: str = "") -> float:
    """Largest "uncertain by up to" of the peak warnings (not the spectrum's or rms's)."""
    found = [float(m.group(1)) for w in caught
             if not issubclass(w.category, (JumpUncertaintyWarning, ParsevalRoundingWarning))
             and text in str(w.message)
             if (m := re.search(r"uncertain by up to ([0-9.e+-]+|inf) rad", str(w.message)))]
    return max(found, default=0.0)


def _off(m: object, d: Distortion) -> float:
    """Largest error of maximum, minimum, peak and peak-to-peak against the refined oracle."""
    high, low = Oracle(d).extrema()
    return max(abs(float(m.maximum) - high), abs(float(m.minimum) - low),  # type: ignore[attr-defined]
               abs(float(m.peak) - max(abs(high), abs(low))),  # type: ignore[attr-defined]
               abs(float(m.peak_to_peak) - (high - low)))  # type: ignore[attr-defined]


# Members that warned on main ("... uncertain by up to inf rad"), and one that did not.
@pytest.mark.parametrize("eps", [8.227241341700457e-09, 1.7269832906594325e-09,
                                 3.1622776601683794e-11, 2.868316813342009e-11,
                                 2.758531617629187e-12, 2.6529484644318945e-13, 1e-12])
def test_near_triple_stationary_points_are_exact_without_a_warning(eps: float) -> None:
    """_isolation negligible top harmonics (NEGLIGIBLE_TOP): exact, and no peak warning.

    ``f`` has top harmonics 1e-19 of the others (rounding of ``Im(conj w w')`` whose top terms
    cancel); left out of the approximations, the dense groups of the near-triple clusters stay
    narrow.  With ``NEGLIGIBLE_TOP`` 100x smaller they are not left out and the warning is back.
    """
    d = _stationary_distortion(eps)
    m, caught = _run(d)
    assert not [w for w in caught if STATIONARY in str(w.message)]
    assert _off(m, d) <= PEAK_TOL


@pytest.mark.parametrize(("family", "distance", "order"), [("roots", 1e-13, 6),
                                                            ("origin", 1e-12, 14)])
def test_rows_with_a_crossing_do_not_warn_about_stationary_points(
    family: str, distance: float, order: int
) -> None:
    """Edge-population members with a crossing and an undecided stationary window (0.7 and 0.3
    urad wide): their extremes are the limits ``+-pi`` whatever the stationary points, yet main
    warned "uncertain by up to inf rad"."""
    members = [d for f, dist, d in population(2)
               if (f, dist) == (family, distance) and d.max_order == order]
    assert members
    for d in members:
        m, caught = _run(d)
        assert not [w for w in caught if STATIONARY in str(w.message)]
        if float(m.maximum) == np.pi:  # type: ignore[attr-defined]
            assert float(m.minimum) == -np.pi  # type: ignore[attr-defined]
            assert Oracle(d).crossings


def _ray(r: float, delta: float, asymmetric: bool = False) -> Distortion:
    """``w = e^{0.7 i} (r + 1 - cos x + i delta h)``, ``h = sin 2x`` (or, asymmetric, ``+ 0.6
    (cos 3x - 1) + 0.4 sin 3x``): within ``r`` of the origin at ``x = 0`` (``w' ~ 0`` there, a
    near-cusp), with the extremes of ``eps`` at about ``x = +-sqrt(2 r)``."""
    e = np.exp(0.7j)
    w = {0: e * (r + 1), 1: -e / 2, -1: -e / 2, 2: e * delta / 2, -2: -e * delta / 2}
    if asymmetric:
        w[0] -= 0.6j * e * delta
        w[3] = e * 1j * delta * (0.3 - 0.2j)
        w[-3] = e * 1j * delta * (0.3 + 0.2j)
    return Distortion.from_laurent({p + 1: v for p, v in w.items()})


@pytest.mark.parametrize(("r", "delta", "asymmetric"), [
    (1.5e-6, 1e-11, False),  # main: off by 1.1x PEAK_TOL, no warning
    (2e-6, 1e-11, False),  # main: 1.1x, no warning
    (1.5e-6, 3e-11, False),  # a pair too wide for one extremum: 4x, no warning, if not dense
    (1e-6, 3e-11, True),  # main: 0.57x
    (2e-6, 3e-12, True),  # main: 0.55x
])
def test_near_cusp_extremes_off_the_root_angles_are_exact(
    r: float, delta: float, asymmetric: bool
) -> None:
    """metrics._stationary_rounding, _isolation wide pairs, metrics window samples.

    ``f``'s coefficients are ``delta``-sized with rounding ``EPS |w| |w'|``, so near the cusp
    ``f ~ delta r`` is below its own coefficients' rounding: the stationary points there are
    undecided (not the zeros of noise) and the samples across their window find the extremes.
    """
    d = _ray(r, delta, asymmetric)
    m, caught = _run(d)
    # Exact, so no stationary-point warning (the window samples must be fine enough to show
    # it); the near-origin warning of the asymmetric case at r = 1e-6 (2 sigma_w / |w| =
    # 1.8e-8) is allowed for.
    assert not [w for w in caught if STATIONARY in str(w.message)]
    assert _off(m, d) <= max(PEAK_TOL / 10, _stated(caught))


def test_uncertain_stationary_window_still_warns(monkeypatch: pytest.MonkeyPatch) -> None:
    """Closer to the origin (``r = 1e-9``) no float64 step across the window bounds ``eps``:
    float64 alone is off by 4.4x PEAK_TOL, and the stationary-point warning says so with a
    bound that covers it (the near-origin warning fires too).  error_metrics sends such a
    member to extended precision (model/_escalate_peaks.py), exact and silent; withheld, the
    float64 path must still warn."""
    from quaderr.model import metrics
    from quaderr.model._escalate_peaks import EscalatedExtremes

    d = _ray(1e-9, 1e-12)
    m, caught = _run(d)
    assert _off(m, d) <= PEAK_TOL
    assert not [w for w in caught if STATIONARY in str(w.message)]

    def withheld(*args: object, **kwargs: object) -> EscalatedExtremes:
        return EscalatedExtremes(np.nan, np.nan, 0.0, False, 160, 1e-300, reason="withheld")

    monkeypatch.setattr(metrics, "escalated_extremes", withheld)
    m, caught = _run(d)
    off = _off(m, d)
    assert off > PEAK_TOL
    assert off <= _stated(caught, STATIONARY)
