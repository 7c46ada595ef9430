"""The budget spec: validation (each bad key named), sampling and the mapping onto Distortion."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
from scipy import stats

from quaderr import _errors
from quaderr.budget import BudgetSpec, load_spec, parse_spec
from quaderr.model import Distortion, error_metrics

ISSUE_SPEC = """
metric = "peak"                   # "peak" | "peak_to_peak" | "rms"
target_deg = 0.5
[nominal]
sin_amplitude = 1.0
cos_harmonic_3_amplitude = 0.002
[tolerances]
cos_offset = { uniform = [-0.01, 0.01] }
sin_amplitude = { normal = 0.005 }
sin_phase_deg = { truncnormal = [0.1, 0.3] }
cos_harmonic_3_phase_deg = { uniform = [-180, 180] }
"""


def _spec(**changes: object) -> dict[str, object]:
    base: dict[str, object] = {
        "metric": "peak",
        "target_deg": 0.5,
        "nominal": {"sin_amplitude": 1.0},
        "tolerances": {"cos_offset": {"uniform": [-0.01, 0.01]}},
    }
    base.update(changes)
    return base


def test_issue_example_loads(tmp_path: Path) -> None:
    path = tmp_path / "spec.toml"
    path.write_text(ISSUE_SPEC)
    spec = load_spec(path)
    assert isinstance(spec, BudgetSpec)
    assert spec.metric == "peak"
    assert spec.target_deg == 0.5
    assert spec.keys == ("cos_offset", "sin_amplitude", "sin_phase_deg", "cos_harmonic_3_phase_deg")
    assert spec.nominal["cos_harmonic_3_amplitude"] == 0.002
    assert spec.nominal["sin_phase_deg"] == 0.0
    assert spec.tolerances["sin_amplitude"].bounds == pytest.approx((-0.015, 0.015))
    assert spec.tolerances["sin_phase_deg"].bounds == (-0.3, 0.3)


@pytest.mark.parametrize(
    ("changes", "named"),
    [
        ({"tolerances": {"cos_ofset": {"uniform": [-1, 1]}}}, "cos_ofset"),
        ({"nominal": {"sin_phase": 0.1}}, "sin_phase"),
        ({"nominal": {"cos_harmonic_1_amplitude": 0.1}}, "cos_harmonic_1_amplitude"),
        ({"tolerances": {"sin_amplitude": {"normal": -0.1}}}, "sin_amplitude"),
        ({"tolerances": {"sin_phase_deg": {"truncnormal": [-0.1, 0.3]}}}, "sin_phase_deg"),
        ({"tolerances": {"sin_phase_deg": {"truncnormal": [0.1, -0.3]}}}, "sin_phase_deg"),
        ({"tolerances": {"cos_offset": {"uniform": [0.1, -0.1]}}}, "cos_offset"),
        ({"tolerances": {"cos_offset": {"uniform": [0.1]}}}, "cos_offset"),
        ({"tolerances": {"cos_offset": {"gauss": 0.1}}}, "gauss"),
        ({"tolerances": {"cos_offset": {"normal": 0.1, "uniform": [0, 1]}}}, "cos_offset"),
        ({"tolerances": {"cos_offset": 0.1}}, "cos_offset"),
        ({"target_deg": 0.0}, "target_deg"),
        ({"target_deg": -1.0}, "target_deg"),
        ({"target_deg": "big"}, "target_deg"),
        ({"metric": "max"}, "metric"),
        ({"tolerance": {}}, "tolerance"),
        ({"correlations": [["cos_offset", "sin_offset", 0.5]]}, "sin_offset"),
        ({"correlations": [["cos_offset", "cos_offset", 0.5]]}, "cos_offset"),
        ({"nominal": {"sin_amplitude": float("nan")}}, "sin_amplitude"),
    ],
)
def test_bad_specs_name_the_key(changes: dict[str, object], named: str) -> None:
    with pytest.raises(_errors.InputError, match=named):
        parse_spec(_spec(**changes))


def test_missing_target_and_empty_tolerances() -> None:
    raw = _spec()
    del raw["target_deg"]
    with pytest.raises(_errors.InputError, match="target_deg"):
        parse_spec(raw)
    with pytest.raises(_errors.InputError, match="tolerances"):
        parse_spec(_spec(tolerances={}))


def test_correlation_must_be_positive_semidefinite() -> None:
    tol = {k: {"normal": 1.0} for k in ("cos_offset", "sin_offset", "common_cos")}
    bad = [["cos_offset", "sin_offset", 0.9], ["cos_offset", "common_cos", 0.9],
           ["sin_offset", "common_cos", -0.9]]
    with pytest.raises(_errors.InputError, match="correlations"):
        parse_spec(_spec(tolerances=tol, correlations=bad))


def test_bad_toml_is_input_error(tmp_path: Path) -> None:
    path = tmp_path / "bad.toml"
    path.write_text("metric = \n")
    with pytest.raises(_errors.InputError, match="TOML"):
        load_spec(path)


def test_distortion_maps_keys_to_fields_in_radians() -> None:
    spec = parse_spec(
        _spec(
            nominal={"sin_amplitude": 0.98, "cos_phase_deg": 1.0, "sin_harmonic_5_amplitude": 0.01,
                     "common_sin": 0.002},
            tolerances={
                "sin_phase_deg": {"uniform": [-1, 1]},
                "cos_harmonic_3_amplitude": {"uniform": [0, 0.01]},
                "cos_harmonic_3_phase_deg": {"uniform": [-180, 180]},
                "sin_harmonic_5_phase_deg": {"normal": 2.0},
            },
        )
    )
    d = spec.distortion({"sin_phase_deg": 0.5, "cos_harmonic_3_amplitude": 0.004,
                         "cos_harmonic_3_phase_deg": 90.0, "sin_harmonic_5_phase_deg": -30.0})
    expected = Distortion(
        sin_amplitude=0.98, cos_phase=math.radians(1.0), sin_phase=math.radians(0.5),
        common_sin=0.002, cos_harmonics={3: (0.004, math.pi / 2)},
        sin_harmonics={5: (0.01, math.radians(-30.0))},
    )
    assert d == expected
    assert spec.distortion() == expected.replace(
        sin_phase=0.0, cos_harmonics={3: (0.0, 0.0)}, sin_harmonics={5: (0.01, 0.0)}
    )


def test_distortion_batches_and_matches_members() -> None:
    spec = parse_spec(
        _spec(
            nominal={"cos_harmonic_3_amplitude": 0.01},
            tolerances={"cos_offset": {"uniform": [-0.01, 0.01]},
                        "cos_harmonic_3_phase_deg": {"uniform": [-180, 180]}},
        )
    )
    offsets = spec.sample(7, rng=3)
    batch = spec.distortion(offsets)
    assert batch.batch_shape == (7,)
    peaks = error_metrics(batch).peak
    for i in range(7):
        single = spec.distortion({k: float(v[i]) for k, v in offsets.items()})
        assert error_metrics(single).peak == pytest.approx(peaks[i], abs=1e-15)
    with pytest.raises(_errors.InputError, match="sin_offset"):
        spec.distortion({"sin_offset": 0.1})


def test_sample_distributions_seeded_and_marginals() -> None:
    spec = parse_spec(
        _spec(
            tolerances={
                "cos_offset": {"uniform": [-0.02, 0.01]},
                "sin_amplitude": {"normal": 0.005},
                "sin_phase_deg": {"truncnormal": [0.1, 0.15]},
            },
        )
    )
    a = spec.sample(20000, rng=11)
    b = spec.sample(20000, rng=11)
    assert all(np.array_equal(a[k], b[k]) for k in spec.keys)
    # KS tests against each marginal; with a fixed seed the p-values are fixed numbers,
    # and a wrong scale or truncation gives p ~ 0
    assert stats.kstest(a["cos_offset"], stats.uniform(-0.02, 0.03).cdf).pvalue > 0.01
    assert stats.kstest(a["sin_amplitude"], stats.norm(0, 0.005).cdf).pvalue > 0.01
    trunc = stats.truncnorm(-1.5, 1.5, scale=0.1)
    assert stats.kstest(a["sin_phase_deg"], trunc.cdf).pvalue > 0.01
    assert np.max(np.abs(a["sin_phase_deg"])) <= 0.15
    assert np.max(np.abs(a["sin_amplitude"])) > 0.015  # normal is not truncated at 3 sigma


def test_correlated_normals_have_the_coefficient() -> None:
    spec = parse_spec(
        _spec(
            tolerances={"cos_offset": {"normal": 1.0}, "sin_offset": {"normal": 2.0},
                        "common_cos": {"uniform": [0, 1]}},
            correlations=[{"pair": ["cos_offset", "sin_offset"], "coefficient": -0.7}],
        )
    )
    s = spec.sample(40000, rng=5)
    r = np.corrcoef(s["cos_offset"], s["sin_offset"])[0, 1]
    assert r == pytest.approx(-0.7, abs=4 / math.sqrt(40000))  # ~4 standard errors
    assert abs(np.corrcoef(s["cos_offset"], s["common_cos"])[0, 1]) < 4 / math.sqrt(40000)
    assert np.std(s["sin_offset"]) == pytest.approx(2.0, rel=0.02)


def test_scaled_and_symmetric_tolerances() -> None:
    spec = parse_spec(_spec(tolerances={"cos_offset": {"uniform": [-0.01, 0.03]},
                                        "sin_amplitude": {"truncnormal": [0.1, 0.2]}}))
    s = spec.tolerances["cos_offset"].scaled(2.0)
    assert s.bounds == (-0.02, 0.06)
    t = spec.tolerances["sin_amplitude"].scaled(0.5)
    assert (t.sigma, t.limit, t.bounds) == (0.05, 0.1, (-0.1, 0.1))
    with pytest.raises(_errors.InputError, match="n must be"):
        spec.sample(-1)
