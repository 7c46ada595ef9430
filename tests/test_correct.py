"""Tests of the Calibration: exact inversion, table error, chunking, JSON, fitted recovery."""

from __future__ import annotations

import json
import math
import tracemalloc

import numpy as np
import pytest

from quaderr import Distortion, QuaderrWarning, angle_error, exact_error
from quaderr.sensor.calibration import Calibration
from quaderr.sensor.calibration_schema import CALIBRATION_VERSION
from quaderr.sensor.inverse_table import CHUNK, MAX_TABLE_TOLERANCE
from quaderr.sensor.recording import Recording

TWO_PI = 2.0 * math.pi


def wrapped(x: np.ndarray) -> np.ndarray:
    return (np.asarray(x) + math.pi) % TWO_PI - math.pi


FUNDAMENTAL = {
    "zero": Distortion(),
    "cos offset": Distortion(cos_offset=0.05),
    "sin offset": Distortion(sin_offset=-0.08),
    "amplitude": Distortion(sin_amplitude=1.07),
    "phase": Distortion(cos_phase=0.03, sin_phase=-0.05),
    "common": Distortion(common_cos=0.02, common_sin=-0.015),
    "scaled, all": Distortion(
        cos_offset=0.003,
        sin_offset=-0.002,
        cos_amplitude=0.42,
        sin_amplitude=0.41,
        cos_phase=0.001,
        sin_phase=0.005,
        common_cos=0.001,
    ),
    "reversed orientation": Distortion(sin_amplitude=-0.9, cos_offset=0.1),
}

HARMONIC = {
    "2nd cos": Distortion(cos_harmonics={2: (0.01, 0.4)}),
    "3rd both": Distortion(cos_harmonics={3: (0.006, -1.0)}, sin_harmonics={3: (0.004, 2.0)}),
    "rm44-like": Distortion(
        cos_offset=0.003,
        sin_offset=-0.002,
        cos_amplitude=0.42,
        sin_amplitude=0.41,
        cos_phase=0.001,
        sin_phase=0.005,
        cos_harmonics={2: (0.002, 0.3), 3: (0.0015, -1.0)},
        sin_harmonics={2: (0.0018, 1.2), 3: (0.002, 2.0)},
    ),
    "strong, with offset": Distortion(
        cos_offset=0.2,
        sin_amplitude=0.8,
        cos_harmonics={2: (0.05, 0.0), 5: (0.01, 1.0)},
        sin_harmonics={4: (0.02, -0.5)},
    ),
}


def _frames() -> list[tuple[int, float]]:
    return [(1, 0.0), (-1, 0.0), (1, 2.5), (-1, -1.3)]


# ---------------------------------------------------------------------------- exact inversion
@pytest.mark.parametrize("name", FUNDAMENTAL)
@pytest.mark.parametrize(("direction", "offset"), _frames())
def test_ellipse_inverts_fundamental_exactly(name: str, direction: int, offset: float) -> None:
    d = FUNDAMENTAL[name]
    cal = Calibration.from_distortion(d, direction=direction, reference_offset=offset)
    assert cal.model == "ellipse"
    theta = np.linspace(-7.0, 7.0, 4001)  # even and odd counts are covered by the chunk test
    s, c = d.signals(theta)
    psi = cal.correct(s, c)
    # A handful of roundings of O(1) numbers: 1e-12 rad is generous.
    np.testing.assert_array_less(np.abs(wrapped(psi - direction * (theta - offset))), 1e-12)
    assert np.all(psi > -math.pi)
    assert np.all(psi <= math.pi)


@pytest.mark.parametrize("name", HARMONIC)
@pytest.mark.parametrize(("direction", "offset"), _frames())
def test_harmonic_inverts_model_within_stated_table_error(
    name: str, direction: int, offset: float
) -> None:
    d = HARMONIC[name]
    cal = Calibration.from_distortion(d, direction=direction, reference_offset=offset)
    assert cal.model == "harmonic"
    assert 0 < cal.table_error <= 1e-7 < MAX_TABLE_TOLERANCE
    theta = np.random.default_rng(3).uniform(-4.0, 4.0, 50_000)
    s, c = d.signals(theta)
    psi = cal.correct(s, c)
    err = np.abs(wrapped(psi - direction * (theta - offset)))
    # The stated error must hold on points it was not computed from (plus rounding).
    assert err.max() <= cal.table_error + 1e-12
    # ... and it is a real statement, not a loose bound: the largest error is of its size.
    assert err.max() >= 0.2 * cal.table_error
    assert np.all(psi > -math.pi)
    assert np.all(psi <= math.pi)


def test_harmonic_table_meets_a_chosen_tolerance_and_size() -> None:
    d = HARMONIC["rm44-like"]
    loose = Calibration.from_distortion(d, table_tolerance=MAX_TABLE_TOLERANCE)
    tight = Calibration.from_distortion(d, table_tolerance=1e-10)
    assert loose.table_size is not None
    assert tight.table_size is not None
    assert loose.table_size < tight.table_size
    assert loose.table_error <= MAX_TABLE_TOLERANCE
    assert tight.table_error <= 1e-10
    fixed = Calibration.from_distortion(d, table_size=1024, table_tolerance=1e-6)
    assert fixed.table_size == 1024
    with pytest.raises(ValueError, match="table_size=64"):
        Calibration.from_distortion(d, table_size=64, table_tolerance=1e-9)


def test_table_is_minus_exact_error_for_a_unit_fundamental() -> None:
    # With A1 = B1 = 1 and no offsets the ellipse map is the identity, so the corrected angle
    # of atan2(Sin, Cos) = theta + eps(theta) must be theta: the table is -eps at the inverse.
    d = HARMONIC["3rd both"]
    cal = Calibration.from_distortion(d)
    theta = np.linspace(-math.pi, math.pi, 3001)
    eps = exact_error(theta, d)
    raw = wrapped(theta + eps)
    psi = cal.correct(np.sin(raw), np.cos(raw))
    assert np.max(np.abs(wrapped(psi - theta))) <= cal.table_error + 1e-12
    np.testing.assert_allclose(eps, angle_error(theta, d), atol=1e-12)


def test_output_stays_in_half_open_interval_at_the_seam() -> None:
    for d in (HARMONIC["rm44-like"], FUNDAMENTAL["phase"]):
        cal = Calibration.from_distortion(d, direction=-1, reference_offset=0.4)
        # Output angles just around +-pi, built from the model itself.
        psi_true = np.concatenate(
            [math.pi - np.logspace(-16, -3, 60), -math.pi + np.logspace(-16, -3, 60), [math.pi]]
        )
        theta = -1 * psi_true + 0.4
        s, c = d.signals(theta)
        psi = cal.correct(s, c)
        assert np.all(psi > -math.pi)
        assert np.all(psi <= math.pi)
        assert np.max(np.abs(wrapped(psi - psi_true))) <= cal.table_error + 1e-12


# ---------------------------------------------------------------------------- chunking / shapes
def test_chunked_correct_matches_elementwise_for_any_shape_and_layout(kernels: str) -> None:
    cal = Calibration.from_distortion(HARMONIC["rm44-like"])
    rng = np.random.default_rng(5)
    n = 3 * CHUNK + 17  # not a multiple of the chunk
    theta = rng.uniform(-math.pi, math.pi, 2 * n)
    s, c = HARMONIC["rm44-like"].signals(theta)
    whole = cal.correct(s, c)
    one_by_one = np.array(
        [cal.correct(s[i : i + 1], c[i : i + 1])[0] for i in range(0, 2 * n, 997)]
    )
    np.testing.assert_array_equal(whole[::997], one_by_one)
    # 2-D and strided (non-contiguous) inputs give the same numbers.
    np.testing.assert_array_equal(
        cal.correct(s.reshape(2, n), c.reshape(2, n)), whole.reshape(2, n)
    )
    np.testing.assert_array_equal(cal.correct(s[::3], c[::3]), whole[::3])
    # float32 and a scalar.
    s32, c32 = s[:100].astype(np.float32), c[:100].astype(np.float32)
    np.testing.assert_array_equal(
        cal.correct(s32, c32), cal.correct(s32.astype(np.float64), c32.astype(np.float64))
    )
    scalar = cal.correct(np.float64(s[7]), np.float64(c[7]))
    assert scalar.shape == ()
    assert scalar == whole[7]
    out = np.empty(2 * n)
    assert cal.correct(s, c, out=out) is out
    assert cal.correct(np.empty(0), np.empty(0)).shape == (0,)


@pytest.mark.parametrize("model", ["ellipse", "harmonic"])
def test_correct_allocates_no_sample_sized_temporaries(model: str, kernels: str) -> None:
    d = HARMONIC["rm44-like"] if model == "harmonic" else FUNDAMENTAL["scaled, all"]
    cal = Calibration.from_distortion(d)
    n = 2_000_000  # 16 MB per float64 array
    theta = np.linspace(0.0, 40.0, n)
    s, c = d.signals(theta)
    out = np.empty(n)
    cal.correct(s[:10], c[:10])
    tracemalloc.start()
    try:
        cal.correct(s, c, out=out)
        _, peak = tracemalloc.get_traced_memory()
    finally:
        tracemalloc.stop()
    # A few chunk buffers of 128 KiB each; an N-sized temporary would be 16 MB.
    assert peak < 2_000_000


# ---------------------------------------------------------------------------- bad input
def test_bad_input_is_named(kernels: str) -> None:
    cal = Calibration.from_distortion(HARMONIC["rm44-like"])
    ok = np.zeros(5) + 0.4
    with pytest.raises(ValueError, match=r"same shape.*\(5,\).*\(4,\)"):
        cal.correct(ok, ok[:4])
    bad = ok.copy()
    bad[3] = np.nan
    with pytest.raises(ValueError, match=r"sin must be finite.*sample 3"):
        cal.correct(bad, ok)
    bad[3] = np.inf
    with pytest.raises(ValueError, match=r"cos must be finite.*inf.*sample 3"):
        cal.correct(ok, bad)
    big = np.full(CHUNK + 10, 0.3)
    big[CHUNK + 4] = -np.inf
    with pytest.raises(ValueError, match=f"cos must be finite.*sample {CHUNK + 4}"):
        Calibration.from_distortion(Distortion()).correct(np.full(CHUNK + 10, 0.3), big)
    with pytest.raises(TypeError, match="sin must be real"):
        cal.correct(ok.astype(complex), ok)
    with pytest.raises(TypeError, match="out must be a float64"):
        cal.correct(ok, ok, out=np.empty(5, dtype=np.float32))
    with pytest.raises(ValueError, match="model must be"):
        Calibration(model="spline", distortion=Distortion())  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="direction must be"):
        Calibration.from_distortion(Distortion(), direction=2)
    with pytest.raises(ValueError, match="reference_offset must be finite"):
        Calibration.from_distortion(Distortion(), reference_offset=math.nan)
    with pytest.raises(ValueError, match="table_tolerance must be in"):
        Calibration.from_distortion(HARMONIC["2nd cos"], table_tolerance=1e-4)
    with pytest.raises(ValueError, match="single distortion"):
        Calibration.from_distortion(Distortion(cos_offset=np.zeros(3)))
    with pytest.raises(TypeError, match="must be a Distortion"):
        Calibration.from_distortion("d")  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="input harmonics of orders \\[2\\]"):
        Calibration.from_distortion(HARMONIC["2nd cos"], model="ellipse")


def test_degenerate_and_non_invertible_models_raise() -> None:
    with pytest.raises(ValueError, match="degenerate"):
        Calibration.from_distortion(Distortion(sin_amplitude=0.0))
    # A 2nd harmonic of 60 % folds the curve: the angle is not monotone in theta.
    folded = Distortion(cos_harmonics={2: (0.6, 0.0)}, sin_harmonics={2: (0.6, 0.0)})
    with pytest.raises(ValueError, match="not invertible"):
        Calibration.from_distortion(folded)


def test_steep_but_invertible_model_warns() -> None:
    # Harmonics that nearly fold the curve: the correction is valid but amplifies noise.
    # z = u + a u^3 has d(arg z)/d theta = (1 - 3a)/(1 - a) at its slowest: 0.143 for a = 0.3.
    steep = Distortion(cos_harmonics={3: (0.3, 0.0)}, sin_harmonics={3: (0.3, 0.0)})
    with pytest.warns(QuaderrWarning, match="amplifies angle noise"):
        cal = Calibration.from_distortion(steep, table_tolerance=MAX_TABLE_TOLERANCE)
    assert cal.noise_gain == pytest.approx(0.7 / 0.1, rel=0.01)


# ---------------------------------------------------------------------------- JSON
@pytest.mark.parametrize("d", [FUNDAMENTAL["scaled, all"], HARMONIC["rm44-like"]])
def test_json_round_trip_is_exact(d: Distortion) -> None:
    cal = Calibration.from_distortion(d, direction=-1, reference_offset=0.25, info={"k": [1, 2]})
    text = cal.to_json()
    record = json.loads(text)
    assert record["format"] == "quaderr-calibration"
    assert record["version"] == CALIBRATION_VERSION
    again = Calibration.from_json(text)
    assert again.distortion == d
    assert (again.model, again.direction, again.reference_offset, again.table_size) == (
        cal.model,
        -1,
        0.25,
        cal.table_size,
    )
    assert again.info == {"k": [1, 2]}
    theta = np.linspace(-3, 3, 777)
    s, c = d.signals(theta)
    np.testing.assert_array_equal(again.correct(s, c), cal.correct(s, c))
    assert Calibration.from_json(text.encode()).table_error == cal.table_error


def test_json_old_minimal_file_gets_documented_defaults() -> None:
    d = HARMONIC["2nd cos"]
    minimal = {
        "format": "quaderr-calibration",
        "version": 1,
        "model": "harmonic",
        "distortion": {"cos_harmonics": {"2": [0.01, 0.4]}},
    }
    cal = Calibration.from_json(json.dumps(minimal))
    assert cal.direction == 1
    assert cal.reference_offset == 0.0
    assert cal.info == {}
    assert cal.distortion == d
    assert cal.table_error <= 1e-7


@pytest.mark.parametrize(
    ("record", "message"),
    [
        ({"format": "other", "version": 1}, "not a quaderr calibration"),
        (
            {"format": "quaderr-calibration", "version": 99, "model": "ellipse", "distortion": {}},
            "version 99 is newer",
        ),
        ({"format": "quaderr-calibration", "version": 0}, "version must be an integer >= 1"),
        (
            {"format": "quaderr-calibration", "version": 1, "distortion": {}},
            "required field 'model'",
        ),
        (
            {
                "format": "quaderr-calibration",
                "version": 1,
                "model": "ellipse",
                "distortion": {},
                "colour": "red",
            },
            "unknown field",
        ),
        (
            {
                "format": "quaderr-calibration",
                "version": 1,
                "model": "ellipse",
                "distortion": {"gain": 2},
            },
            "unknown field",
        ),
        ([1, 2], "JSON object"),
    ],
)
def test_json_bad_files_raise_clearly(record: object, message: str) -> None:
    with pytest.raises(ValueError, match=message):
        Calibration.from_json(json.dumps(record))


def test_json_invalid_text() -> None:
    with pytest.raises(ValueError, match="not valid JSON"):
        Calibration.from_json("{")


# ---------------------------------------------------------------------------- fitted recovery
def _sensor_population(count: int, rng: np.random.Generator) -> list[Distortion]:
    sensors = []
    for _ in range(count):
        amp = 0.42 * (1 + 0.02 * rng.standard_normal())
        sensors.append(
            Distortion(
                cos_offset=0.01 * rng.standard_normal(),
                sin_offset=0.01 * rng.standard_normal(),
                cos_amplitude=amp,
                sin_amplitude=amp * (1 + 0.03 * rng.standard_normal()),
                cos_phase=math.radians(1.0) * rng.standard_normal(),
                sin_phase=math.radians(1.0) * rng.standard_normal(),
                cos_harmonics={
                    k: (amp * rng.uniform(0.001, 0.008), rng.uniform(-math.pi, math.pi))
                    for k in (2, 3)
                },
                sin_harmonics={
                    k: (amp * rng.uniform(0.001, 0.008), rng.uniform(-math.pi, math.pi))
                    for k in (2, 3)
                },
            )
        )
    return sensors


def _record(
    d: Distortion, n: int, sigma: float, direction: int, offset: float, rng: np.random.Generator
) -> tuple[Recording, np.ndarray]:
    reference = np.sort(rng.uniform(0.0, 3 * TWO_PI, n)) % TWO_PI  # three turns, as recorded
    theta = direction * reference + offset
    s, c = d.signals(theta)
    s = s + sigma * rng.standard_normal(n)
    c = c + sigma * rng.standard_normal(n)
    return Recording(sin=s, cos=c, reference=reference), theta


def _noise_floor(d: Distortion, theta: np.ndarray, sigma: float) -> float:
    # Cramer-Rao bound of the angle from two channels with white noise sigma each:
    # var = sigma^2 / |z'(theta)|^2; the floor is its rms over the recording.
    gamma = d.laurent_coefficients()
    order = (gamma.size - 1) // 2
    k = np.arange(-order, order + 1)
    dz = (1j * k * gamma) @ np.exp(1j * np.outer(k, theta))
    return float(sigma * np.sqrt(np.mean(1.0 / np.abs(dz) ** 2)))


def test_harmonic_calibration_reaches_the_noise_floor_on_a_seeded_population() -> None:
    rng = np.random.default_rng(20260412)
    sigma = 7e-4  # as on the RM44 (about 0.1 deg of angle)
    for index, d in enumerate(_sensor_population(6, rng)):
        direction = 1 if index % 2 else -1
        offset = rng.uniform(-math.pi, math.pi)
        fit_rec, _ = _record(d, 8000, sigma, direction, offset, rng)
        cal = Calibration.fit(fit_rec)
        assert cal.model == "harmonic"
        assert cal.direction == direction
        assert cal.harmonics >= 3  # the true model has harmonics 2 and 3
        # Apply to an independent recording of the same sensor.
        test_rec, theta = _record(d, 8000, sigma, direction, offset, rng)
        residual = wrapped(cal.correct(test_rec.sin, test_rec.cos) - test_rec.reference)
        rms = float(np.sqrt(np.mean(residual**2)))  # mean NOT removed: the frame is fitted too
        floor = _noise_floor(d, theta, sigma)
        assert rms <= 1.2 * floor, (index, rms, floor)
        check = cal.assess(test_rec.sin, test_rec.cos, test_rec.reference)
        assert check.rms_after <= 1.2 * floor
        assert check.improvement > 2.0


def test_ellipse_calibration_reaches_the_noise_floor_without_harmonics() -> None:
    rng = np.random.default_rng(7)
    sigma = 1e-3
    for d in _sensor_population(3, rng):
        d = d.replace(cos_harmonics={}, sin_harmonics={})
        rec, theta = _record(d, 6000, sigma, -1, 0.8, rng)
        signals_only = Recording(sin=rec.sin, cos=rec.cos)
        cal = Calibration.fit(signals_only)
        assert cal.model == "ellipse"
        assert cal.direction == 1
        assert cal.reference_offset == 0.0
        assert "no reference" in cal.info["model_reason"]
        # Aligned to the reference when there is one.
        aligned = Calibration.fit(rec, model="ellipse")
        assert aligned.direction == -1
        test_rec, theta = _record(d, 6000, sigma, -1, 0.8, rng)
        residual = wrapped(aligned.correct(test_rec.sin, test_rec.cos) - test_rec.reference)
        assert float(np.sqrt(np.mean(residual**2))) <= 1.2 * _noise_floor(d, theta, sigma)


def test_fit_model_choice_and_errors() -> None:
    rng = np.random.default_rng(11)
    d = _sensor_population(1, rng)[0]
    rec, _ = _record(d, 3000, 5e-4, 1, 0.0, rng)
    assert "reference angle" in Calibration.fit(rec).info["model_reason"]
    fixed = Calibration.fit(rec, model="harmonic", harmonics=3)
    assert fixed.harmonics == 3
    assert fixed.info["harmonics"] == 3
    with pytest.raises(ValueError, match="needs a reference angle"):
        Calibration.fit(Recording(sin=rec.sin, cos=rec.cos), model="harmonic")
    with pytest.raises(ValueError, match="model must be"):
        Calibration.fit(rec, model="best")  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="no harmonics to choose"):
        Calibration.fit(rec, model="ellipse", harmonics=3)
    with pytest.raises(TypeError, match="harmonics must be"):
        Calibration.fit(rec, harmonics=2.5)  # type: ignore[arg-type]
    with pytest.raises(TypeError, match="Recording"):
        Calibration.fit(np.zeros(3))  # type: ignore[arg-type]


def test_from_json_names_non_utf8_bytes() -> None:
    with pytest.raises(ValueError, match="text must be UTF-8 encoded JSON; byte 0 is 0xff"):
        Calibration.from_json(b"\xff\xfe{}")


def test_from_fit_equals_fit_without_refitting() -> None:
    from quaderr import Recording, fit_harmonic

    d = HARMONIC["rm44-like"]
    rng = np.random.default_rng(3)
    theta = np.linspace(0, 2 * np.pi, 2000, endpoint=False)
    s, c = d.signals(theta)
    s = s + 7e-4 * rng.standard_normal(theta.size)
    c = c + 7e-4 * rng.standard_normal(theta.size)
    rec = Recording(sin=s, cos=c, reference=-theta)
    whole = Calibration.fit(rec, model="harmonic")
    given = Calibration.from_fit(fit_harmonic(s, c, -theta), n_samples=theta.size)
    np.testing.assert_allclose(given.correct(s, c), whole.correct(s, c), atol=1e-10)
    assert given.direction == whole.direction == -1
    with pytest.raises(TypeError, match="fitted must be a HarmonicFit or an EllipseFit"):
        Calibration.from_fit(d, n_samples=1)
