"""The windowed calibration kind: drifting parameters over a long recording, fit and storage."""

from __future__ import annotations

import itertools
import json

import numpy as np
import pytest

from quaderr import Distortion
from quaderr._errors import InputError
from quaderr.sensor import (
    Calibration,
    WindowedCalibration,
    export_c,
    fit_windows,
    load_calibration,
)
from quaderr.sensor.drift_fit import fit_piecewise_linear

SIGMA = 1e-3
N_SAMPLES = 30_000
DURATION = 60.0
PERIODS = 40


def _wrap(x):
    return np.angle(np.exp(1j * np.asarray(x)))


def _drifting(rng, *, sinusoidal=False, sigma=SIGMA, third=0.01):
    """A long run against a reference: cos offset and amplitude drift linearly, sin's phase
    linearly or as a sine; a 3rd harmonic of cos stays put."""
    t = np.linspace(0.0, DURATION, N_SAMPLES)
    ref = 2 * np.pi * PERIODS * t / DURATION
    x = t / DURATION
    truth = {
        "cos_offset": 0.02 + 0.03 * x,
        "cos_amplitude": 1.0 + 0.05 * x,
        "sin_phase": np.radians(3.0) * (np.sin(2 * np.pi * x) if sinusoidal else x),
    }
    cos = truth["cos_offset"] + truth["cos_amplitude"] * np.cos(ref) + third * np.cos(3 * ref + 0.3)
    sin = -0.01 + 1.02 * np.sin(ref + truth["sin_phase"])
    return (t, ref, sin + sigma * rng.standard_normal(t.size),
            cos + sigma * rng.standard_normal(t.size), truth)


def _rms(angle, ref):
    e = _wrap(angle - ref)
    return float(np.sqrt(np.mean((e - e.mean()) ** 2)))


def test_linear_drift_is_recovered_at_the_centres_within_the_standard_errors():
    z = []
    for seed in range(6):
        t, ref, s, c, truth = _drifting(np.random.default_rng(seed))
        fits = fit_windows(s, c, periods_per_window=4, time=t, reference=ref, model="harmonic")
        centres = fits.time
        joint = fit_piecewise_linear(s, c, ref, t, centres, harmonics=fits.harmonics)
        phase = np.interp(centres, t, truth["sin_phase"])
        # Cos = A0 + A1 cos r (+ 3rd): c0, a1; Sin = B0 + B1 (cos ph sin r + sin ph cos r)
        pairs = [
            (joint.cos_coef[:, 0], joint.cos_stderr[:, 0], np.interp(centres, t,
                                                                     truth["cos_offset"])),
            (joint.cos_coef[:, 1], joint.cos_stderr[:, 1], np.interp(centres, t,
                                                                     truth["cos_amplitude"])),
            (joint.sin_coef[:, 1], joint.sin_stderr[:, 1], 1.02 * np.sin(phase)),
            (joint.sin_coef[:, 2], joint.sin_stderr[:, 2], 1.02 * np.cos(phase)),
            (joint.sin_coef[:, 0], joint.sin_stderr[:, 0], np.full(centres.size, -0.01)),
        ]
        for value, stderr, true in pairs:
            z.extend((value - true) / stderr)
        assert {"cos_offset", "cos_amplitude", "phase_difference"} <= set(fits.drifting)
        assert "sin_offset" not in fits.drifting
    z = np.asarray(z)
    assert np.mean(np.abs(z) <= 3) >= 0.95, np.max(np.abs(z))
    assert 0.7 < np.std(z) < 1.3


@pytest.mark.parametrize("sinusoidal", [False, True])
def test_time_varying_correction_reaches_the_noise_where_the_static_one_cannot(sinusoidal):
    t, ref, s, c, _ = _drifting(np.random.default_rng(1), sinusoidal=sinusoidal)
    fits = fit_windows(s, c, periods_per_window=4, time=t, reference=ref)
    assert fits.model == "harmonic"
    assert fits.offered
    cal = fits.calibration
    varying, static = _rms(cal.correct(s, c, t), ref), _rms(fits.static.correct(s, c), ref)
    # angle noise SIGMA / amplitude; the linear interpolation of the sine drift adds ~10 %
    assert varying < 1.15 * SIGMA
    assert static > 10 * varying


def test_without_noise_a_linear_drift_is_corrected_exactly():
    t, ref, s, c, _ = _drifting(np.random.default_rng(2), sigma=1e-7)
    fits = fit_windows(s, c, periods_per_window=4, time=t, reference=ref)
    # only the second-order term of sin's phase is left: B1 e^{i phi(t)} is not linear in t,
    # its linear interpolation is off by up to phi'^2 h^2 / 8 = 3.4e-6 (h = 6 s between
    # centres); the fit spreads it
    assert _rms(fits.calibration.correct(s, c, t), ref) < 1e-6


def test_newton_inverse_equals_the_static_tables_for_constant_windows():
    rng = np.random.default_rng(3)
    d = Distortion(cos_offset=0.02, sin_amplitude=1.05, sin_phase=0.03,
                   cos_harmonics={3: (0.02, 0.3)}, sin_harmonics={2: (0.01, 1.0)})
    r = np.linspace(0, 2 * np.pi, 8000, endpoint=False)
    for sign in (1, -1):
        s, c = d.signals(sign * r + 0.7)
        s, c = s + SIGMA * rng.standard_normal(r.size), c + SIGMA * rng.standard_normal(r.size)
        for model in ("harmonic", "ellipse"):
            static = Calibration.fit(s, c, r, model=model,
                                     harmonics=3 if model == "harmonic" else "auto")
            windows = WindowedCalibration(model, "sample", [0.0, 1.0],
                                          (static.distortion, static.distortion),
                                          static.direction, [static.reference_offset] * 2)
            gap = _wrap(windows.correct(s, c, np.arange(r.size)) - static.correct(s, c))
            # the table's own error bound (zero for the ellipse model), plus rounding
            assert np.max(np.abs(gap)) <= static.table_error + 1e-14, (sign, model)


def test_saved_file_streamed_in_chunks_equals_the_in_memory_correction():
    t, ref, s, c, _ = _drifting(np.random.default_rng(4))
    for time in (t, None):  # centres in seconds, or in samples
        cal = fit_windows(s, c, periods_per_window=4, time=time, reference=ref).calibration
        whole = cal.correct(s, c, t if time is not None else np.arange(t.size))
        loaded = load_calibration(cal.to_json())
        assert isinstance(loaded, WindowedCalibration)
        assert loaded.axis == ("time" if time is not None else "sample")
        stream = loaded.stream()
        cuts = [0, 3, 4096, 17_000, t.size]
        parts = [stream(s[a:b], c[a:b], None if time is None else t[a:b])
                 for a, b in itertools.pairwise(cuts)]
        assert np.max(np.abs(np.concatenate(parts) - whole)) <= 1e-12


def test_ellipse_windows_without_a_reference_follow_the_drift():
    rng = np.random.default_rng(5)
    t, ref, s, c, truth = _drifting(rng, third=0.0)
    fits = fit_windows(s, c, periods_per_window=4, time=t)
    assert fits.model == "ellipse"
    assert fits.calibration.harmonics == 1
    angle = fits.calibration.correct(s, c, t)
    # no reference: the frame is the ellipse's own, cos_phase = -sin_phase, so it turns with
    # half the phase difference (unobservable without a reference); against that frame the
    # joint refit reaches the angle noise
    frame = ref + truth["sin_phase"] / 2
    assert _rms(angle, frame) < 1.1 * SIGMA
    assert _rms(fits.static.correct(s, c), frame) > 8 * SIGMA


def test_round_trip_of_the_format():
    t, ref, s, c, _ = _drifting(np.random.default_rng(6))
    cal = fit_windows(s, c, periods_per_window=8, time=t, reference=ref).calibration
    record = json.loads(cal.to_json())
    assert (record["version"], record["kind"], record["axis"]) == (2, "windowed", "time")
    assert len(record["windows"]) == len(record["centres"]) == cal.n_windows == 5
    assert "linear" in record["interpolation"]
    assert "constant" in record["extrapolation"]
    back = WindowedCalibration.from_dict(record)
    assert back.to_dict() == cal.to_dict()
    assert all(a == b for a, b in zip(back.distortions, cal.distortions, strict=True))


def test_bad_input_is_named():
    t, ref, s, c, _ = _drifting(np.random.default_rng(7))
    with pytest.raises(InputError, match="larger than the recording"):
        fit_windows(s, c, periods_per_window=60, time=t, reference=ref)
    with pytest.raises(InputError, match="too few windows"):
        fit_windows(s, c, periods_per_window=30, time=t, reference=ref)
    cal = fit_windows(s, c, periods_per_window=8, time=t, reference=ref).calibration
    with pytest.raises(InputError, match="time column"):
        cal.stream()(s, c)
    with pytest.raises(InputError, match="at least 2 windows"):
        WindowedCalibration("ellipse", "sample", [0.0], (Distortion(),), 1, [0.0])
    with pytest.raises(InputError, match="strictly increasing"):
        WindowedCalibration("ellipse", "sample", [1.0, 0.0], (Distortion(),) * 2, 1, [0.0] * 2)
    with pytest.raises(InputError, match="equal length"):
        cal.correct(s, c[:-1], t)
    with pytest.raises(InputError, match="kind 'windowed'"):
        export_c(cal)  # type: ignore[arg-type]
    record = cal.to_dict()
    with pytest.raises(InputError, match="unknown field"):
        WindowedCalibration.from_dict({**record, "speed": 1})
    with pytest.raises(InputError, match="kind 'windowed'"):
        Calibration.from_dict(record)
