"""analyze_recording's figures: the noise floor's projection, out-of-sample error, prediction."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from quaderr import Distortion, error_metrics, exact_error
from quaderr.sensor import Recording, read_recording
from quaderr.sensor.analysis import PredictedError, analyze_recording
from quaderr.sensor.report import noise_floor_text, results_dict, to_markdown

DATA = Path(__file__).parent / "data" / "rm44"

DISTORTION = Distortion(
    cos_offset=0.02,
    sin_offset=-0.01,
    sin_amplitude=0.97,
    sin_phase=0.02,
    cos_harmonics={3: (0.01, 0.3)},
)
N = 2000


def _theta() -> np.ndarray:
    return -math.pi + 2 * math.pi * (np.arange(N) + 0.5) / N


def test_noise_across_the_curve_does_not_raise_the_floor():
    # Common-mode gain noise g: (Sin, Cos) * (1 + g) moves the samples across the curve only
    # (radially about the centre; the model's offsets make it 2 % off radial).  The angle
    # does not move, so the floor is ~0 while the per-channel figure is ~sigma.
    rng = np.random.default_rng(4)
    theta = _theta()
    s, c = DISTORTION.signals(theta)
    g = 1e-3 * rng.standard_normal(N)
    rec = Recording(sin=s + (s - DISTORTION.sin_offset) * g,
                    cos=c + (c - DISTORTION.cos_offset) * g, reference=theta)
    a = analyze_recording(rec, harmonics=3)
    assert a.noise.isotropic_angle_rms == pytest.approx(1e-3 / math.sqrt(2), rel=0.1)
    # left along the curve: the ellipse is not a circle (3 % mismatch, 1 % 3rd harmonic),
    # so centre-radial noise has a tangential part of order 1e-3 * 0.03
    assert a.noise.angle_rms < 0.1 * a.noise.isotropic_angle_rms
    assert a.out_of_sample is not None
    # the corrected error follows the projected floor, not the per-channel figure
    assert a.out_of_sample.rms_out_of_sample == pytest.approx(a.noise.angle_rms, rel=0.15)
    assert a.noise.along_curve_rms is not None
    assert a.noise.across_curve_rms is not None
    assert a.noise.along_curve_rms < 0.1 * a.noise.across_curve_rms


def test_noise_along_the_curve_is_the_floor():
    # Reference jitter: the samples are taken at theta + j, the reference says theta.  All of
    # it is along the curve, so the floor is the jitter (sigma_j = 1e-3 rad); the per-channel
    # figure sees only half the power in each channel: sigma_j / sqrt(2).
    rng = np.random.default_rng(5)
    theta = _theta()
    jitter = 1e-3 * rng.standard_normal(N)
    s, c = DISTORTION.signals(theta + jitter)
    a = analyze_recording(Recording(sin=s, cos=c, reference=theta), harmonics=3)
    # 1/sqrt(2N) = 1.6 % sampling spread of an rms over 2000 samples; 5 % is 3 spreads
    assert a.noise.angle_rms == pytest.approx(1e-3, rel=0.05)
    assert a.noise.isotropic_angle_rms == pytest.approx(1e-3 / math.sqrt(2), rel=0.07)
    assert a.noise.along_curve_rms is not None
    assert a.noise.across_curve_rms is not None
    assert a.noise.across_curve_rms < 0.1 * a.noise.along_curve_rms
    assert a.out_of_sample is not None
    # K = 3, p = 7: in sample sqrt(1 - 7/2000), out of sample sqrt(1 + 7/1600) times the floor
    assert a.out_of_sample.rms_in_sample == pytest.approx(a.noise.angle_rms, rel=0.01)
    assert a.out_of_sample.rms_out_of_sample == pytest.approx(a.noise.angle_rms, rel=0.02)


def test_isotropic_noise_gives_one_floor_either_way():
    rng = np.random.default_rng(6)
    theta = _theta()
    s, c = DISTORTION.signals(theta)
    sigma = 1e-3
    rec = Recording(sin=s + sigma * rng.standard_normal(N), cos=c + sigma * rng.standard_normal(N),
                    reference=theta)
    a = analyze_recording(rec, harmonics=3)
    assert a.noise.angle_rms == pytest.approx(a.noise.isotropic_angle_rms, rel=0.05)
    assert a.noise.angle_rms == pytest.approx(sigma, rel=0.06)  # amplitude ~1


def test_packaged_recording_figures():
    a = analyze_recording(read_recording(DATA / "xs_250u.csv", preset="rm44"))
    cv = a.out_of_sample
    assert cv is not None
    assert cv.folds == 5
    deg = math.degrees
    # measured when this was written: floor 0.0841, in sample 0.0834, out of sample 0.0839,
    # per-channel figure 0.0967 deg
    assert deg(a.noise.angle_rms) == pytest.approx(0.0841, abs=5e-4)
    assert deg(a.noise.isotropic_angle_rms) == pytest.approx(0.0967, abs=5e-4)
    assert deg(cv.rms_in_sample) == pytest.approx(0.0834, abs=5e-4)
    assert cv.rms_in_sample < cv.rms_out_of_sample
    # the in-sample error sits below the floor by the fit's own share, sqrt((N - p)/N)
    expected_in = a.noise.angle_rms * math.sqrt((1000 - 13) / 1000)
    assert cv.rms_in_sample == pytest.approx(expected_in, rel=0.01)
    assert a.improvement == pytest.approx(a.before.rms / cv.rms_out_of_sample)
    assert a.improvement < a.improvement_in_sample
    text = noise_floor_text(a)
    assert "along the model curve" in text
    assert "overstates" in text
    results = results_dict(a)
    assert results["error_after_out_of_sample_rad"]["folds"] == 5
    assert results["error_after_out_of_sample_rad"]["rms"] == cv.rms_out_of_sample
    assert "interleaved 5-fold" in to_markdown(a)


def test_predicted_error_is_exact_and_about_its_mean():
    p = PredictedError.of(DISTORTION)
    theta = np.linspace(-math.pi, math.pi, 200_001)
    e = exact_error(theta, DISTORTION)
    m = error_metrics(DISTORTION)
    assert p.dc == pytest.approx(float(m.dc), abs=1e-15)
    # dense sampling reaches the exact extrema and rms to ~ (2 pi / 2e5)^2 * |e''| ~ 1e-11
    assert p.rms == pytest.approx(float(np.std(e[:-1])), abs=1e-9)
    assert p.peak == pytest.approx(float(np.max(np.abs(e - p.dc))), abs=1e-9)
    assert p.peak_to_peak == pytest.approx(float(np.ptp(e)), abs=1e-9)


def test_without_a_reference_the_predicted_error_is_stated():
    theta = _theta()
    s, c = DISTORTION.signals(theta)
    d = Distortion(cos_offset=0.02, sin_offset=-0.01, sin_amplitude=0.97, sin_phase=0.02)
    s, c = d.signals(theta)
    a = analyze_recording(Recording(sin=s, cos=c))
    assert a.out_of_sample is None
    assert a.improvement is None
    # the ellipse fit of noise-free signals recovers d up to the angle's zero: same error
    truth = PredictedError.of(d)
    assert a.predicted_exact.rms == pytest.approx(truth.rms, rel=1e-6)
    assert a.predicted_exact.peak == pytest.approx(truth.peak, rel=1e-6)
    assert "not observable" in a.noise.method or "cannot be seen" in a.noise.method
    markdown = to_markdown(a)
    assert f"{math.degrees(truth.peak):.4f} deg peak" in markdown


def test_error_figure_legend_has_a_fixed_place():
    # loc="best" scans every sample: 8-15 s and a UserWarning on a 3.2 M-sample capture
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from quaderr.sensor.plots import plot_error

    s, c = DISTORTION.signals(_theta())
    ax = plot_error(analyze_recording(Recording(sin=s, cos=c, reference=_theta())))
    legend = ax.get_legend()
    assert legend is not None
    assert legend._loc != 0  # 0 is matplotlib's code for "best"
    plt.close(ax.get_figure(root=True))


def test_analysis_passes_warnings_on_with_their_class(monkeypatch: pytest.MonkeyPatch) -> None:
    # analyze_recording collects the wings' warnings and re-emits them once each: a subclass
    # (here a PeakUncertaintyWarning raised inside the ellipse fit) must keep its class, so
    # that callers (the fleet, tests) can tell the kinds apart.
    import warnings

    from quaderr import PeakUncertaintyWarning, QuaderrWarning
    from quaderr.sensor import analysis

    real = analysis.fit_ellipse

    def noisy_fit(*args: object, **kwargs: object) -> object:
        warnings.warn("peaks uncertain (injected)", PeakUncertaintyWarning, stacklevel=2)
        warnings.warn("plain (injected)", QuaderrWarning, stacklevel=2)
        return real(*args, **kwargs)  # type: ignore[arg-type]

    monkeypatch.setattr(analysis, "fit_ellipse", noisy_fit)
    d = Distortion(cos_offset=0.01, sin_amplitude=0.98)
    s, c = d.signals(_theta())
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        result = analyze_recording(Recording(sin=s, cos=c))
    kinds = {str(w.message): w.category for w in caught}
    assert kinds["peaks uncertain (injected)"] is PeakUncertaintyWarning
    assert kinds["plain (injected)"] is QuaderrWarning
    assert "peaks uncertain (injected)" in result.warnings
