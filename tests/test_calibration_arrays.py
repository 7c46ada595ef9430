"""Calibration.fit takes arrays (sin, cos[, reference]) or a Recording; options keyword-only."""

from __future__ import annotations

import numpy as np
import pytest

from quaderr import Distortion
from quaderr.sensor import Calibration, Recording

TRUTH = Distortion(
    cos_offset=0.01, sin_offset=-0.02, sin_amplitude=1.03, sin_phase=0.02,
    cos_harmonics={3: (0.004, 0.3)},
)


def _signals(n: int = 4000, seed: int = 3) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    rng = np.random.default_rng(seed)
    theta = np.sort(rng.uniform(-np.pi, np.pi, n))
    s, c = TRUTH.signals(theta)
    return s + 1e-4 * rng.standard_normal(n), c + 1e-4 * rng.standard_normal(n), theta


def test_arrays_and_recording_give_the_same_calibration():
    s, c, ref = _signals()
    from_arrays = Calibration.fit(s, c, ref, harmonics=3)
    from_recording = Calibration.fit(Recording(sin=s, cos=c, reference=ref), harmonics=3)
    assert from_arrays.model == from_recording.model == "harmonic"
    # the same fit on the same samples: identical to the last bit
    assert from_arrays.affine == from_recording.affine
    assert from_arrays.reference_offset == from_recording.reference_offset
    np.testing.assert_array_equal(from_arrays.table()[0], from_recording.table()[0])
    assert from_arrays.info["source"] == "<arrays>"
    # and it corrects: after the fit the residual error is at the noise level (1e-4 rad)
    after = from_arrays.assess(s, c, ref)
    assert after.rms_after < 5e-4 < after.rms_before


def test_arrays_without_reference_fit_the_ellipse():
    s, c, _ = _signals()
    cal = Calibration.fit(s, c)
    assert cal.model == "ellipse"
    assert "no reference angle" in cal.info["model_reason"]


def test_bad_data_arguments_are_refused():
    s, c, _ = _signals(200)
    with pytest.raises(TypeError, match="no cos"):
        Calibration.fit(s)
    with pytest.raises(TypeError, match="not a Recording together"):
        Calibration.fit(Recording(sin=s, cos=c), c)  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="needs a reference angle"):
        Calibration.fit(s, c, model="harmonic")


def test_options_are_keyword_only():
    s, c, ref = _signals(200)
    with pytest.raises(TypeError):
        Calibration.fit(s, c, ref, "harmonic")  # type: ignore[misc]
    with pytest.raises(TypeError):
        Calibration.fit_chunks(lambda: [(s, c, ref)], "harmonic")  # type: ignore[misc]
