"""The sensor's fit warnings carry their class: a partial arc and an ill-conditioned design can
be told apart from other trouble without reading the message's wording."""

from __future__ import annotations

import pickle
import warnings

import numpy as np
import pytest

from quaderr._warnings import IllConditionedWarning, PartialArcWarning, QuaderrWarning
from quaderr.sensor import Calibration, Recording, fit_ellipse, fit_harmonic


def _arc(degrees: float, n: int = 400) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    theta = np.linspace(0.0, np.radians(degrees), n)
    noise = 1e-4 * np.random.default_rng(1).normal(size=(2, n))
    return np.sin(theta) + noise[0], np.cos(theta) + noise[1], theta


def _classes(call) -> list[type[Warning]]:  # type: ignore[no-untyped-def]
    with warnings.catch_warnings(record=True) as seen:
        warnings.simplefilter("always")
        call()
    return [w.category for w in seen]


def test_partial_arc_and_ill_conditioned_fits_warn_by_class() -> None:
    s, c, theta = _arc(60.0)
    assert PartialArcWarning in _classes(lambda: fit_ellipse(s, c))
    classes = _classes(lambda: fit_harmonic(s, c, theta, harmonics=4))
    assert PartialArcWarning in classes
    assert IllConditionedWarning in classes
    recording = Recording(sin=s, cos=c, reference=theta)
    assert PartialArcWarning in _classes(lambda: Calibration.fit(recording, model="ellipse"))
    assert issubclass(PartialArcWarning, IllConditionedWarning)
    assert issubclass(IllConditionedWarning, QuaderrWarning)


def test_a_full_turn_has_none_and_fit_warnings_stay_plain_text() -> None:
    s, c, theta = _arc(360.0)
    assert not [k for k in _classes(lambda: fit_harmonic(s, c, theta, harmonics=3))
                if issubclass(k, IllConditionedWarning)]
    s, c, _ = _arc(60.0)
    with pytest.warns(PartialArcWarning, match="covers only"):
        fit = fit_ellipse(s, c)
    assert all(isinstance(w, str) for w in fit.warnings)
    assert any("covers only" in w for w in fit.warnings)
    again = pickle.loads(pickle.dumps(fit.warnings))  # a Dask task returns them pickled
    with pytest.warns(PartialArcWarning):
        warnings.warn(again[0], getattr(again[0], "category", QuaderrWarning), stacklevel=1)
