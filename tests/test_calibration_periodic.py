"""The periodic calibration kind: per period, per turn, the period count, its file format."""

from __future__ import annotations

import itertools
import json

import numpy as np
import pytest

from quaderr import Distortion
from quaderr._errors import InputError
from quaderr.sensor import Calibration, PeriodicCalibration, export_c, load_calibration

N = 8
SIGMA = 1e-3
TRUTH = Distortion(cos_offset=0.02, sin_offset=-0.01, sin_amplitude=1.05,
                   sin_phase=np.radians(2.0), cos_harmonics={3: (0.01, 0.3)})
#: The mechanical error of the ring (rad): eccentricity (order 1) and a 3-lobed spread.
ECC_COS, ECC_SIN, LOBE_SIN = 3e-4, 2e-4, 1.5e-4


def _ring(rng, *, n=16_000, turns=2, direction=1):
    """``turns`` turns at constant speed: sensor angle = r + e(r), signals of N times it."""
    r = np.linspace(0.0, 2 * np.pi * turns, n, endpoint=False) * direction
    e = ECC_COS * np.cos(r) + ECC_SIN * np.sin(r) + LOBE_SIN * np.sin(3 * r)
    s, c = TRUTH.signals(N * (r + e))
    return r, s + SIGMA * rng.standard_normal(n), c + SIGMA * rng.standard_normal(n)


def _wrap(x):
    return np.angle(np.exp(1j * np.asarray(x)))


def test_eccentricity_and_spread_recovered_within_their_standard_errors():
    z = []
    for seed in range(8):
        r, s, c = _ring(np.random.default_rng(seed))
        cal = PeriodicCalibration.fit(s, c, r, periods_per_turn=N, mode="turn")
        mech = cal.info["mechanical"]
        truth = {("cos", 0): ECC_COS, ("sin", 0): ECC_SIN, ("sin", 2): LOBE_SIN,
                 ("cos", 2): 0.0, ("cos", 4): 0.0}
        z += [(mech[part][k] - value) / mech[f"{part}_stderr"][k]
              for (part, k), value in truth.items()]
        assert mech["eccentricity"] == pytest.approx(np.hypot(ECC_COS, ECC_SIN),
                                                     abs=4 * mech["eccentricity_stderr"])
    # coverage of the 3-sigma interval (40 z-scores), and no gross under/over-estimate
    assert np.mean(np.abs(z) <= 3) >= 0.95
    assert 0.6 < np.std(z) < 1.5
    # the per-turn part leaves the angle noise, SIGMA / N mechanical rad; per period leaves e
    assert mech["rms_after_turn"] < 1.1 * SIGMA / N
    assert mech["rms_after_period"] > 2 * mech["rms_after_turn"]


@pytest.mark.parametrize("direction", [1, -1])
def test_streamed_correction_equals_one_call_and_the_saved_file(direction):
    r, s, c = _ring(np.random.default_rng(11), direction=direction)
    cal = PeriodicCalibration.fit(s, c, r, periods_per_turn=N, mode="turn")
    whole = cal.correct(s, c, reference=r)
    error = _wrap(whole - r)
    assert np.sqrt(np.mean((error - error.mean()) ** 2)) < 1.1 * SIGMA / N
    # chunks of uneven sizes, the count carried across them, from the saved file
    loaded = load_calibration(cal.to_json())
    assert isinstance(loaded, PeriodicCalibration)
    stream = loaded.stream()
    cuts = [0, 1, 7, 1000, 5003, 9999, r.size]
    parts = [stream(s[a:b], c[a:b], r[a:b]) for a, b in itertools.pairwise(cuts)]
    assert np.max(np.abs(np.concatenate(parts) - whole)) <= 1e-12
    assert stream.slips == 0
    assert stream.checked == r.size
    # the start index given explicitly equals the one read from the reference
    k0 = int(np.round((N * r[0] - cal.correct_electrical(s[:1], c[:1])[0]) / (2 * np.pi))) % N
    assert np.max(np.abs(cal.correct(s, c, start_period=k0) - whole)) <= 1e-12


def test_per_period_mode_leaves_the_mechanical_error():
    r, s, c = _ring(np.random.default_rng(5))
    cal = PeriodicCalibration.fit(s, c, r, periods_per_turn=N)
    assert cal.mode == "period"
    assert cal.mechanical_cos.size == 0
    left = _wrap(cal.correct(s, c, reference=r) - r)
    e = ECC_COS * np.cos(r) + ECC_SIN * np.sin(r) + LOBE_SIN * np.sin(3 * r)
    # what remains is the mechanical error itself, plus the angle noise
    assert np.sqrt(np.mean((left - left.mean() - e) ** 2)) < 1.1 * SIGMA / N
    check = cal.assess_chunks(lambda: [(s, c, r)])
    assert check.rms_after == pytest.approx(np.std(left), rel=1e-9)
    assert check.rms_before > 10 * check.rms_after  # raw atan2 counted the same way


def test_a_wrong_start_period_is_seen_as_slips_by_the_reference():
    r, s, c = _ring(np.random.default_rng(2), n=4000)
    cal = PeriodicCalibration.fit(s, c, r, periods_per_turn=N, mode="turn")
    stream = cal.stream(start_period=(3 + int(np.round(N * r[0] / (2 * np.pi)))) % N)
    stream(s, c, r)
    assert stream.slips == r.size


def test_round_trip_of_the_format():
    r, s, c = _ring(np.random.default_rng(3), n=4000)
    cal = PeriodicCalibration.fit(s, c, r, periods_per_turn=N, mode="turn")
    record = json.loads(cal.to_json())
    assert (record["version"], record["kind"], record["periods_per_turn"]) == (2, "periodic", N)
    assert record["electrical"]["model"] == "harmonic"
    assert len(record["mechanical"]["cos"]) == record["mechanical"]["orders"] == 4 * N + 2
    back = PeriodicCalibration.from_dict(record)
    assert back.electrical.distortion == cal.electrical.distortion
    np.testing.assert_array_equal(back.mechanical_sin, cal.mechanical_sin)
    assert back.to_dict() == cal.to_dict()


def test_bad_input_is_named():
    r, s, c = _ring(np.random.default_rng(4), n=4000)
    cal = PeriodicCalibration.fit(s, c, r, periods_per_turn=N, mode="turn")
    with pytest.raises(InputError, match="start_period"):
        cal.correct(s, c)  # no period index source: never guessed
    with pytest.raises(InputError, match=r"start_period must be an integer in 0\.\.7"):
        cal.correct(s, c, start_period=N)
    with pytest.raises(InputError, match="periods_per_turn"):
        PeriodicCalibration.fit(s, c, r, periods_per_turn=0)
    with pytest.raises(InputError, match="mode"):
        PeriodicCalibration.fit(s, c, r, periods_per_turn=N, mode="mechanical")  # type: ignore[arg-type]
    with pytest.raises(InputError, match="no reference"):
        PeriodicCalibration.fit_chunks(lambda: [(s, c)], periods_per_turn=N)
    with pytest.raises(InputError, match="kind 'periodic'"):
        export_c(cal)  # type: ignore[arg-type]
    record = cal.to_dict()
    with pytest.raises(InputError, match="unknown field"):
        PeriodicCalibration.from_dict({**record, "extra": 1})
    with pytest.raises(InputError, match="'mechanical'"):
        PeriodicCalibration.from_dict({**record, "mechanical": {"cos": [0.0]}})
    with pytest.raises(InputError, match="kind 'periodic'"):
        Calibration.from_dict(record)


def test_fit_over_chunks_equals_the_fit_in_memory():
    r, s, c = _ring(np.random.default_rng(9), n=9000)
    whole = PeriodicCalibration.fit(s, c, r, periods_per_turn=N, mode="turn")
    cuts = [0, 2000, 2001, 6500, r.size]
    parts = PeriodicCalibration.fit_chunks(
        lambda: [(s[a:b], c[a:b], r[a:b]) for a, b in itertools.pairwise(cuts)],
        periods_per_turn=N, mode="turn")
    # the same sufficient statistics summed in another order: equal to rounding
    np.testing.assert_allclose(parts.mechanical_cos, whole.mechanical_cos, rtol=0, atol=1e-12)
    np.testing.assert_allclose(parts.mechanical_sin, whole.mechanical_sin, rtol=0, atol=1e-12)
    gap = parts.correct(s, c, reference=r) - whole.correct(s, c, reference=r)
    assert np.max(np.abs(gap)) < 1e-10


def test_the_mechanical_table_is_within_its_bound_of_the_series():
    r, s, c = _ring(np.random.default_rng(12), n=6000)
    cal = PeriodicCalibration.fit(s, c, r, periods_per_turn=N, mode="turn")
    m = np.random.default_rng(13).uniform(-20.0, 20.0, 50_000)  # any turn, either sign
    gap = np.abs(cal.mechanical_lookup(m) - cal.mechanical_error(m))
    assert 0 < cal.mechanical_table_error <= 1e-10
    assert np.max(gap) <= cal.mechanical_table_error
