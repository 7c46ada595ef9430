"""fit_harmonic on a short arc: quaderr reports the conditioning, never scipy (issue 7)."""

from __future__ import annotations

import numpy as np
import pytest

from quaderr import InputError
from quaderr._warnings import QuaderrWarning
from quaderr.sensor import fit_harmonic


def _arc(degrees: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    rng = np.random.default_rng(0)
    theta = np.linspace(0, np.radians(degrees), 2000)
    noise = 1e-3 * rng.normal(size=(2, theta.size))
    return np.sin(theta) + noise[0], np.cos(theta) + noise[1], theta


def test_singular_design_on_a_45_deg_arc_is_an_input_error() -> None:
    # K = 4 on 45 deg: condition number ~6e15, singular to float64 (scipy's LinAlgWarning before;
    # pytest runs with filterwarnings=error, so any leaked warning fails here too).
    with pytest.raises(InputError, match=r"K = 4 is singular.*45\.1 deg of a turn.*condition"):
        fit_harmonic(*_arc(45), harmonics=4)


def test_ill_conditioned_design_warns_with_arc_and_condition() -> None:
    with pytest.warns(QuaderrWarning) as record:
        fit_harmonic(*_arc(45), harmonics=3)
    texts = [str(w.message) for w in record]
    assert any("condition number" in t and "only 45.1 deg" in t for t in texts), texts
