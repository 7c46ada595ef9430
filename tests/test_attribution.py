"""Attribution: each cause is its own brute-force error, shares are the power fractions they
should be, the interaction is second order, and the dominant cause is named.

The references are computed here with plain numpy (signals written out, atan2), not with
quaderr's kernels, so that the checks do not hold by construction.
"""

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


def _brute(cos: np.ndarray, sin: np.ndarray, theta: np.ndarray) -> np.ndarray:
    """Mean-removed wrapped error of atan2 on hand-written signals."""
    e = np.arctan2(sin * np.cos(theta) - cos * np.sin(theta),
                   cos * np.cos(theta) + sin * np.sin(theta))
    return e - e.mean()


A0, B0, A1, B1, PC, PS = 2e-3, -1e-3, 1.0, 1.004, 1e-3, -2e-3
H4, P4, H7, P7 = 3e-3, 0.4, 2e-3, -1.1


def _hand_written_causes(t: np.ndarray, scale: float = 1.0) -> dict[str, np.ndarray]:
    """Each cause alone on the ideal sensor of amplitude m = (A1 + B1)/2 (amplitude: A1, B1)."""
    m = 0.5 * (A1 + scale * (B1 - A1) + A1)
    c, s = m * np.cos(t), m * np.sin(t)
    return {
        "offsets": _brute(scale * A0 + c, scale * B0 + s, t),
        "amplitude": _brute(A1 * np.cos(t), (A1 + scale * (B1 - A1)) * np.sin(t), t),
        "phase": _brute(m * np.cos(t + scale * PC), m * np.sin(t + scale * PS), t),
        "cos_harmonic_4": _brute(c + scale * H4 * np.cos(4 * t + P4), s, t),
        "sin_harmonic_7": _brute(c, s + scale * H7 * np.sin(7 * t + P7), t),
    }


def _combined(scale: float = 1.0) -> Distortion:
    return Distortion(cos_offset=scale * A0, sin_offset=scale * B0, cos_amplitude=A1,
                      sin_amplitude=A1 + scale * (B1 - A1), cos_phase=scale * PC,
                      sin_phase=scale * PS, cos_harmonics={4: (scale * H4, P4)},
                      sin_harmonics={7: (scale * H7, P7)})


def test_each_cause_is_its_own_brute_force_error():
    result = attribute(_combined())
    t = result.theta
    expected = _hand_written_causes(t)
    assert [c.name for c in result.contributions] == [*expected, "interaction"]
    for name, e in expected.items():
        np.testing.assert_allclose(result.errors[name], e, atol=1e-15, err_msg=name)
        assert result[name].rms == pytest.approx(float(np.std(e)), rel=1e-12)
    d = _combined()
    s, c = d.signals(t)
    np.testing.assert_allclose(result.total, _brute(c, s, t), atol=1e-15)


def test_shares_of_causes_with_disjoint_spectra_are_their_power_fractions():
    # offsets -> error harmonic 1, cos harmonic 4 -> 3 and 5, sin harmonic 7 -> 6 and 8: the
    # errors are orthogonal, so each share is rms_j^2 / rms_total^2 up to the interaction,
    # which is second order (relative size ~ 1e-3 here).
    d = Distortion(cos_offset=A0, sin_offset=B0, cos_harmonics={4: (H4, P4)},
                   sin_harmonics={7: (H7, P7)})
    result = attribute(d)
    t = result.theta
    hand = _hand_written_causes(t)
    power = float(np.mean(result.total**2))
    for name in ("offsets", "cos_harmonic_4", "sin_harmonic_7"):
        fraction = float(np.mean(hand[name] ** 2)) / power
        assert result[name].share == pytest.approx(fraction, abs=1e-2), name
        assert 0.1 < fraction < 0.9
    assert abs(result["interaction"].share) < 1e-2


def test_interaction_is_second_order():
    # Every cause scaled by 2: each single-cause error doubles, the interaction quadruples.
    small = attribute(_combined(1.0))["interaction"].rms
    large = attribute(_combined(2.0))["interaction"].rms
    assert 1e-9 < small < 1e-4
    assert large / small == pytest.approx(4.0, rel=0.1)


def test_the_largest_cause_is_named():
    d = Distortion(cos_offset=1e-3, sin_amplitude=1.002, cos_phase=1e-3,
                   cos_harmonics={3: (0.01, 0.4)}, sin_harmonics={2: (0.002, 1.0)})
    result = attribute(d)
    top = result.ranked()[0]
    assert top.name == "cos_harmonic_3"
    assert top.share > 0.5
    assert result.sentences()[0].endswith("from the 3rd harmonic of Cos")
    # a 3rd harmonic of Cos makes error harmonics 2 and 4 (k - 1 and k + 1)
    assert {n for n, _ in top.dominant[:2]} == {2, 4}


def test_large_distortions_interact():
    d = Distortion(cos_offset=0.3, sin_offset=0.2, sin_amplitude=1.4, sin_phase=0.3)
    result = attribute(d)
    s, c = d.signals(result.theta)
    np.testing.assert_allclose(result.total, _brute(c, s, result.theta), atol=1e-14)
    assert result["interaction"].rms > 1e-3  # the causes do not add up on their own
    assert abs(result["interaction"].share) > 1e-3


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
