"""Tangencies of the curve to the negative real axis: exact spectrum, no warning (issue 7).

Next to a tangency (a near-double zero of ``Im w`` with ``Re w < 0``) float64 moves the
crossings by ``sigma_f / |f'|`` or cannot tell two crossings from none (docs/theory.md 6.5); its
bound ``JumpPoints.uncertainty`` then exceeds the promise.  Such members are recomputed from their
exact parameters at 40 digits like a cusp (``_escalate_spectrum.spectrum_rows``, 6.9): the DC,
the harmonics and the rms must come out equal to the 30-digit oracle's, with no warning.  The
float64 bound still decides what is escalated, so it must cover the float64 error it stands for.
"""

from __future__ import annotations

import warnings

import numpy as np
import pytest

from edge_population import population
from oracle import Oracle
from quaderr import Distortion, JumpUncertaintyWarning, ParsevalRoundingWarning, error_spectrum
from quaderr.model import error_metrics
from quaderr.model.theory import SPECTRUM_TOL, factorize, harmonic_components, jump_points
from test_trig_isolation import _crossing_distortion

N_HARM = 8


def _tangent(delta: float) -> Distortion:
    """test_edges' tangency: the error's maximum rotated to 180 deg, plus ``delta``."""
    base = Distortion(sin_amplitude=1.2, sin_phase=0.2, cos_harmonics={2: (0.25, 0.4)})
    top = 0.32651890127625427
    return Distortion.from_laurent(base.laurent_coefficients() * np.exp(1j * (np.pi - top + delta)))


TANGENT_DELTAS = [1e-8, 1e-10, 1e-12, 1e-13, 1e-15, 0.0, -1e-15]
POPULATION = [d for family, _, d in population(1) if family == "tangent"]
#: the tangent family of the edge population: rotations 1e-3 .. 1e-13 past the tangency; 8 and
#: 10 (1e-11 and 1e-13) are the two that float64 warned about, 0 and 5 two it did not
POPULATION_PICKS = (0, 5, 8, 10)


def _spectrum_warnings(d: Distortion) -> tuple[float, np.ndarray, float, list[str]]:
    """DC, H_1..H_8 (error_spectrum), rms (error_metrics) and their spectrum warnings."""
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        spec = error_spectrum(d, N_HARM)
        metrics = error_metrics(d)
    messages = [str(w.message) for w in caught
                if issubclass(w.category, (JumpUncertaintyWarning, ParsevalRoundingWarning))]
    return float(spec.dc), np.asarray(spec.harmonics), float(metrics.rms), messages


@pytest.mark.parametrize(
    "d",
    [_tangent(x) for x in TANGENT_DELTAS] + [POPULATION[i] for i in POPULATION_PICKS]
    + [_crossing_distortion(2.04e-10), _crossing_distortion(1e-10)],
    ids=[f"tangent{x:g}" for x in TANGENT_DELTAS]
    + [f"population{i}" for i in POPULATION_PICKS] + ["dense2.04e-10", "dense1e-10"],
)
def test_tangency_spectrum_is_exact_without_warning(d: Distortion) -> None:
    """Float64 warned on each of these but population0 and 5 (bounds 5 .. 4e4 times the
    promise, 3.5e7 for the dense groups of six crossings); escalated, they are exact and
    silent.  A trigger that ignores the jump bound (the cusp's alone, as before) leaves them
    warned again, and float64 off by up to 5e-5 rad (the dense group at 1e-10)."""
    dc, harmonics, rms, messages = _spectrum_warnings(d)
    assert messages == []
    o_dc, o_harm, o_rms = Oracle(d).spectrum(N_HARM)
    assert abs(dc - o_dc) <= SPECTRUM_TOL
    assert np.max(np.abs(harmonics - o_harm)) <= SPECTRUM_TOL
    assert abs(rms - o_rms) <= SPECTRUM_TOL


def _float64_spectrum(d: Distortion) -> tuple[float, np.ndarray, float]:
    """DC and H_1..H_8 of the float64 path alone (no escalation), and its stated bound."""
    fac = factorize(d)
    jumps = jump_points(fac)
    comps = harmonic_components(fac, jumps)
    n = np.arange(1, N_HARM + 1)
    harmonics = np.sum(comps.weight[0][None, :] * comps.base[0][None, :] ** n[:, None], axis=1) / n
    bound = float(jumps.uncertainty) + float(jumps.root_uncertainty)
    return float(comps.dc[0]), harmonics, bound


@pytest.mark.parametrize(
    "d",
    [_tangent(x) for x in (1e-8, -1e-8, 1e-10, 1e-13, 1e-15)]
    + [_crossing_distortion(x) for x in (2.04e-10, 1e-9, 1e-10, 1e-11)],
    ids=["t1e-8", "t-1e-8", "t1e-10", "t1e-13", "t1e-15", "dense2.04e-10", "dense1e-9",
         "dense1e-10", "dense1e-11"],
)
def test_float64_jump_bound_covers_the_float64_error(d: Distortion) -> None:
    """The escalation trusts float64 where its bound is below a quarter of the promise, so the
    bound must hold: the float64 DC and harmonics lie within ``uncertainty + root_uncertainty``
    of the oracle.  Measured it is 11 .. 1600 times the float64 error here (11 for the tangency
    just off the axis at -1e-8 and for the dense group at 1e-10, where float64 is 5.5e-5 rad
    off); a bound cut 100x would wave through members it does not cover."""
    dc, harmonics, bound = _float64_spectrum(d)
    o_dc, o_harm, _ = Oracle(d).spectrum(N_HARM)
    off = max(abs(dc - o_dc), float(np.max(np.abs(harmonics - o_harm))))
    assert off <= max(bound, 4 * np.finfo(float).eps), (off, bound)
