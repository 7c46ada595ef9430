"""Attribution: shares sum to one, single causes are exact, the dominant cause is named."""

from __future__ import annotations

import numpy as np
import pytest

from quaderr import Distortion, angle_error
from quaderr.sensor.attribution import attribute


def test_single_cause_takes_the_whole_error():
    d = Distortion(cos_offset=0.02, sin_offset=-0.01)
    result = attribute(d)
    assert [c.name for c in result.contributions] == ["offsets", "interaction"]
    assert result["offsets"].share == pytest.approx(1.0, abs=1e-12)
    assert result["interaction"].rms < 1e-14
    # cross-check against brute-force atan2 on the same grid
    brute = angle_error(result.theta, d)
    assert result["offsets"].rms == pytest.approx(np.std(brute), rel=1e-12)
    assert result["offsets"].dominant[0][0] == 1


def test_shares_sum_to_one_and_name_the_largest_cause():
    d = Distortion(cos_offset=1e-3, sin_amplitude=1.002, cos_phase=1e-3,
                   cos_harmonics={3: (0.01, 0.4)}, sin_harmonics={2: (0.002, 1.0)})
    result = attribute(d)
    assert sum(c.share for c in result.contributions) == pytest.approx(1.0, abs=1e-12)
    top = result.ranked()[0]
    assert top.name == "cos_harmonic_3"
    assert top.share > 0.5
    assert result.sentences()[0].endswith("from the 3rd harmonic of Cos")
    # a 3rd harmonic of Cos makes error harmonics 2 and 4 (k - 1 and k + 1)
    assert {n for n, _ in top.dominant[:2]} == {2, 4}


def test_interaction_is_the_rest_of_a_large_combination():
    d = Distortion(cos_offset=0.3, sin_offset=0.2, sin_amplitude=1.4, sin_phase=0.3)
    result = attribute(d)
    total = sum(result.errors[c.name] for c in result.contributions)
    np.testing.assert_allclose(total, result.total, atol=1e-12)
    assert result["interaction"].rms > 1e-3  # large distortions do interact


def test_mean_kept_when_asked():
    d = Distortion(cos_phase=0.02, sin_phase=0.02)  # a pure common phase: a constant error
    assert attribute(d).total_rms < 1e-12
    assert attribute(d, remove_mean=False).total_rms == pytest.approx(0.02, rel=1e-9)


@pytest.mark.parametrize(
    ("kwargs", "error"),
    [({"n_samples": 10}, ValueError), ({"n_harmonics": 0}, ValueError)],
)
def test_bad_arguments(kwargs, error):
    with pytest.raises(error):
        attribute(Distortion(), **kwargs)


def test_batch_and_wrong_type_rejected():
    with pytest.raises(ValueError, match="single Distortion"):
        attribute(Distortion(cos_offset=np.array([0.1, 0.2])))
    with pytest.raises(TypeError, match="Distortion"):
        attribute("x")  # type: ignore[arg-type]
