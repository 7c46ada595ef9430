"""The front ends on the command line: analyze's options, calibrate/correct on raw signals,
differential columns and `quaderr demodulate`."""

from __future__ import annotations

import csv
import json
import re
from pathlib import Path

import numpy as np
import pytest

from quaderr import Distortion
from quaderr.cli import main
from quaderr.sensor import read_recording

DATA = Path(__file__).parent / "data" / "rm44"


def _write(path: Path, header: str, columns: list[np.ndarray]) -> Path:
    np.savetxt(path, np.column_stack(columns), delimiter=",", header=header, comments="",
               fmt="%.17g")
    return path


def _top_cause(printed: str) -> str:
    return printed.split("mean-square error comes from ", 1)[1]


@pytest.fixture(autouse=True)
def _wide_console(monkeypatch):
    monkeypatch.setenv("COLUMNS", "400")  # Rich wraps table cells at the terminal width


@pytest.fixture(scope="module")
def rm44():
    return read_recording(DATA / "xs_250u.csv", preset="rm44")


def test_rail_referenced_recording_is_centred_and_the_calibration_corrects_raw(
        tmp_path, capsys, rm44):
    turns = rm44.reference / (2 * np.pi)
    rail = _write(tmp_path / "rail.csv", "sin,cos,reference",
                  [rm44.sin + 2.5, rm44.cos + 2.5, turns])
    plain = _write(tmp_path / "plain.csv", "sin,cos,reference", [rm44.sin, rm44.cos, turns])
    assert main(["analyze", str(rail), "-o", str(tmp_path / "a")]) == 0
    printed = " ".join(capsys.readouterr().out.split())
    assert "treated as a front-end bias" in printed
    assert not _top_cause(printed).startswith("the offsets")  # no longer blamed
    facts = json.loads((tmp_path / "a" / "frontend.json").read_text())
    assert facts["bias"]["removed"] is True
    assert facts["bias"]["cos_centre"] == pytest.approx(2.5, abs=0.02)
    assert main(["analyze", str(rail), "-o", str(tmp_path / "b"), "--no-centre"]) == 0
    kept = " ".join(capsys.readouterr().out.split())
    assert _top_cause(kept).startswith("the offsets")  # today's behaviour, kept
    # calibrate + correct on the raw rail signals = the same on the centred recording
    angles = []
    for name, source in (("rail", rail), ("plain", plain)):
        cal = tmp_path / f"{name}.json"
        out = tmp_path / f"{name}_angle.csv"
        assert main(["calibrate", str(source), "-o", str(cal)]) == 0
        said = " ".join(capsys.readouterr().out.split())
        assert ("treated as a front-end bias" in said) == (name == "rail")
        assert ("0.7485 deg rms, 3.168 deg p-p vs reference (bias removed)" in said) == (
            name == "rail")  # the centred raw-atan2 error, as analyze reports it
        assert main(["correct", str(source), "--calibration", str(cal), "-o", str(out),
                     "--unit", "rad"]) == 0
        with out.open() as handle:
            rows = list(csv.DictReader(handle))
        key = next(k for k in rows[0] if "corrected" in k or "angle" in k)
        angles.append(np.array([float(r[key]) for r in rows]))
    assert np.max(np.abs(np.angle(np.exp(1j * (angles[0] - angles[1]))))) < 1e-9


def test_synthetic_0_to_5_volt_12_bit_capture(tmp_path, capsys):
    rng = np.random.default_rng(0)
    theta = np.sort(rng.uniform(-np.pi, np.pi, 8000))
    s, c = Distortion(cos_amplitude=1.1, sin_amplitude=1.1,
                      sin_phase=np.radians(9.0)).signals(theta)
    step = 5.0 / 4096

    def adc(x):
        return np.round((2.4 + x + 2e-3 * rng.standard_normal(x.size)) / step) * step

    path = _write(tmp_path / "scope.csv", "sin,cos,reference",
                  [adc(s), adc(c), theta / (2 * np.pi)])
    assert main(["analyze", str(path), "-o", str(tmp_path / "o")]) == 0
    printed = " ".join(capsys.readouterr().out.split())
    assert "coarse ADC" in printed
    assert "1812 levels" in printed  # 2.2 V of a 5 V, 12-bit range
    assert _top_cause(printed).startswith("the phase shifts")
    assert "100 % of the mean-square error" in printed


def test_differential_columns(tmp_path, capsys, rm44):
    cm = 2.5 + 0.01 * np.cos(2 * rm44.reference)  # a ripple on the sin pair
    path = _write(tmp_path / "pairs.csv", "a,b,c,d,ref",
                  [cm + rm44.sin / 2, cm - rm44.sin / 2, 2.5 + rm44.cos / 2,
                   2.5 - rm44.cos / 2, rm44.reference / (2 * np.pi)])
    cols = "sin_p=a,sin_n=b,cos_p=c,cos_n=d,reference=ref"
    assert main(["analyze", str(path), "--columns", cols, "-o", str(tmp_path / "o")]) == 0
    printed = " ".join(capsys.readouterr().out.split())
    assert "sin pair ripples at harmonic(s) 2" in printed
    cal = tmp_path / "cal.json"
    assert main(["calibrate", str(path), "--columns", cols, "-o", str(cal)]) == 0
    assert main(["correct", str(path), "--columns", cols, "--calibration", str(cal),
                 "-o", str(tmp_path / "angle.csv")]) == 0
    assert main(["analyze", str(path), "--columns", "sin_p=a,sin_n=b",
                 "-o", str(tmp_path / "x")]) == 2
    assert "missing cos_p, cos_n" in capsys.readouterr().err


def test_periods_window_and_wavelength(tmp_path, capsys):
    rng = np.random.default_rng(1)
    n, periods = 6000, 8
    m = np.sort(rng.uniform(0, 2 * np.pi, n))
    s, c = Distortion(cos_offset=0.02).signals(periods * (m + 1e-3 * np.sin(m)))
    path = _write(tmp_path / "ring.csv", "sin,cos,reference",
                  [s + 1e-3 * rng.standard_normal(n), c, m / (2 * np.pi)])
    assert main(["analyze", str(path), "--periods-per-turn", "8", "-o", str(tmp_path / "p")]) == 0
    printed = " ".join(capsys.readouterr().out.split())
    assert "N = 8" in printed
    assert "eccentricity 0.057" in printed  # 1e-3 rad
    # its standard error in significant digits (it printed "+- 0.0000")
    found = re.search(r"eccentricity 0\.057\d \+- (\S+),", printed)
    assert found, printed
    facts = json.loads((tmp_path / "p" / "frontend.json").read_text())["periods"]
    assert float(found.group(1)) == pytest.approx(np.degrees(facts["eccentricity_stderr"]),
                                                  rel=0.05)
    assert (tmp_path / "p" / "periods.png").read_bytes()[:4] == b"\x89PNG"
    # per-period calibration: correct counts the periods with the reference
    cal = tmp_path / "ring.json"
    assert main(["calibrate", str(path), "--periods-per-turn", "8", "-o", str(cal)]) == 0
    angle_csv = tmp_path / "ring_angle.csv"
    assert main(["correct", str(path), "--periods-per-turn", "8", "--calibration", str(cal),
                 "--unit", "rad", "-o", str(angle_csv)]) == 0
    assert "mechanical angle" in " ".join(capsys.readouterr().out.split())
    table = np.loadtxt(angle_csv, delimiter=",", skiprows=1)
    np.testing.assert_allclose(table[:, 1], m, atol=1e-12)
    left = np.angle(np.exp(1j * (table[:, 0] - m)))  # wrapped output; the per-period model
    # leaves the eccentricity, 1e-3 rad
    assert np.std(left) == pytest.approx(1e-3 / np.sqrt(2), rel=0.05)
    # an interferometer: 60 periods, a drifting offset, no reference
    t = np.linspace(0, 6, 9000)
    phase = 2 * np.pi * 10 * t
    s, c = np.sin(phase) + 0.05 * t / 6, np.cos(phase)
    path = _write(tmp_path / "ifo.csv", "sin,cos,time",
                  [s + 1e-3 * rng.standard_normal(t.size), c, t])
    out = tmp_path / "w"
    assert main(["analyze", str(path), "--window", "10", "--wavelength", "633",
                 "-o", str(out)]) == 0
    printed = " ".join(capsys.readouterr().out.split())
    assert "sin_offset drift" in printed
    assert "`quaderr calibrate --window 10` writes it" in printed
    rows = (out / "displacement.csv").read_text().splitlines()
    assert rows[0] == "time,displacement"
    assert float(rows[-1].split(",")[1]) == pytest.approx(60 * 633 / 2, rel=1e-3)
    assert len((out / "windows.csv").read_text().splitlines()) == 7
    assert (out / "drift.png").read_bytes()[:4] == b"\x89PNG"
    assert json.loads((out / "frontend.json").read_text())["windows"]["drifting"] == [
        "sin_offset"]
    single = tmp_path / "single"
    assert main(["analyze", str(path), "--wavelength", "633", "--single-pass",
                 "-o", str(single)]) == 0
    rows = (single / "displacement.csv").read_text().splitlines()
    assert float(rows[-1].split(",")[1]) == pytest.approx(60 * 633, rel=1e-3)
    assert main(["analyze", str(path), "--periods-per-turn", "4", "-o", str(tmp_path / "z")]) == 2
    assert "needs a reference" in capsys.readouterr().err
    # --single-pass alone did nothing, silently (exit 0)
    assert main(["analyze", str(path), "--single-pass", "-o", str(tmp_path / "sp")]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1, err
    assert "--single-pass needs --wavelength" in err, err


def test_time_as_the_reference(tmp_path, capsys):
    out = tmp_path / "t"
    assert main(["analyze", str(DATA / "xs_325u.csv"), "--preset", "rm44",
                 "--time-reference", "1", "-o", str(out)]) == 0
    printed = " ".join(capsys.readouterr().out.split())
    assert "separated partly over 1.00 turns" in printed
    assert "noise floor with ADC" in printed
    facts = json.loads((out / "frontend.json").read_text())["time_reference"]
    # the motor deviates ~0.21 deg from constant speed: the time-based result is near that
    assert 0.2 < np.degrees(facts["rms_time_based"]) < 0.25
    assert np.degrees(facts["rms_reference_based"]) < 0.1
    spline = tmp_path / "s"
    assert main(["analyze", str(DATA / "xs_325u.csv"), "--preset", "rm44",
                 "--time-reference", "spline:1", "-o", str(spline)]) == 0
    assert json.loads((spline / "frontend.json").read_text())["time_reference"]["basis"] == (
        "spline")
    capsys.readouterr()
    assert main(["analyze", str(DATA / "xs_325u.csv"), "--preset", "rm44",
                 "--time-reference", "fourier:2", "-o", str(tmp_path / "f")]) == 2
    assert "--time-reference must be" in capsys.readouterr().err
    no_time = _write(tmp_path / "nt.csv", "sin,cos", [np.ones(100), np.ones(100)])
    assert main(["analyze", str(no_time), "--time-reference", "1",
                 "-o", str(tmp_path / "u")]) == 2
    assert "needs a time column" in capsys.readouterr().err


def test_demodulate_command(tmp_path, capsys):
    rate, carrier = 150_000.0, 10_000.0
    t = np.arange(15_000) / rate
    theta = 2 * np.pi * 20 * t
    wave = np.cos(2 * np.pi * carrier * t + 0.5)
    path = _write(tmp_path / "res.csv", "s,c,e",
                  [np.sin(theta) * wave, np.cos(theta) * wave, np.cos(2 * np.pi * carrier * t)])
    out = tmp_path / "base.csv"
    assert main(["demodulate", str(path), "--sin", "s", "--cos", "c", "--excitation", "e",
                 "--sample-rate", "150000", "-o", str(out)]) == 0
    printed = " ".join(capsys.readouterr().out.split())
    assert "28.648 deg" in printed  # 0.5 rad
    assert "Butterworth" in printed
    base = read_recording(out, columns={"sin": "sin", "cos": "cos", "time": "time"})
    np.testing.assert_allclose(base.sin, np.sin(2 * np.pi * 20 * base.time), atol=1e-4)
    assert main(["demodulate", str(path), "--sin", "s", "--cos", "c", "--excitation", "e",
                 "-o", str(tmp_path / "x.csv")]) == 2
    assert "--sample-rate" in capsys.readouterr().err
    # a missing excitation column names --excitation, not the sin role it is read in
    assert main(["demodulate", str(path), "--sin", "s", "--cos", "c", "--excitation", "zz",
                 "--sample-rate", "150000", "-o", str(tmp_path / "y.csv")]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1, err
    assert "--excitation" in err, err
    assert "'zz' for the excitation" in err, err


def test_streamed_calibrate_names_the_rail_bias(tmp_path, capsys, monkeypatch):
    # a file above 64 MiB is streamed (no recording in memory): the bias line was dropped
    from quaderr.cli import calibrate_cmd

    rng = np.random.default_rng(4)
    theta = np.linspace(0, 20 * 2 * np.pi, 8000, endpoint=False)
    s = 2.4 + 1.1 * np.sin(theta + 0.1) + 1e-3 * rng.standard_normal(theta.size)
    c = 2.45 + 1.07 * np.cos(theta) + 1e-3 * rng.standard_normal(theta.size)
    path = _write(tmp_path / "scope.csv", "ch1,ch2", [s, c])
    monkeypatch.setattr(calibrate_cmd, "_STREAM_BYTES", 0)
    cal = tmp_path / "scope.json"
    assert main(["calibrate", str(path), "--columns", "sin=ch1,cos=ch2", "-o", str(cal)]) == 0
    printed = " ".join(capsys.readouterr().out.split())
    assert "front end: centre (cos 2.45, sin 2.4) treated as a front-end bias" in printed
    assert "the calibration includes it" in printed


def test_periods_main_analysis_is_electrical_not_eccentricity(tmp_path, capsys):
    """With N periods per turn the main analysis is that of one period: the eccentricity and
    the period spread (mechanical, fitted by the periods analysis) are moved into the
    reference, not counted as noise.  Against N times the bare reference the floor here would
    be the eccentricity's 8 x 2e-3 rad, not the 1e-3 rad of the noise."""
    rng = np.random.default_rng(3)
    n, periods = 24_000, 8
    r = np.linspace(0, 6 * np.pi, n, endpoint=False)
    mechanical = 2e-3 * np.cos(r + 0.3) + 5e-4 * np.sin(3 * r)
    s, c = Distortion(cos_offset=0.02, sin_amplitude=1.03).signals(periods * (r + mechanical))
    noise = 1e-3
    path = _write(tmp_path / "ring.csv", "sin,cos,reference",
                  [s + noise * rng.standard_normal(n), c + noise * rng.standard_normal(n), r])
    for reversed_ in (False, True):
        data = path if not reversed_ else _write(
            tmp_path / "reversed.csv", "sin,cos,reference",
            [s + noise * rng.standard_normal(n), c + noise * rng.standard_normal(n), -r])
        out = tmp_path / ("rev" if reversed_ else "fwd")
        assert main(["analyze", str(data), "--periods-per-turn", str(periods),
                     "--reference-unit", "rad", "-o", str(out)]) == 0
        capsys.readouterr()
        results = json.loads((out / "results.json").read_text())
        # floor: the noise projected onto the angle (amplitude ~1), within 5 %
        assert results["noise_floor_rad"] == pytest.approx(noise, rel=0.05), reversed_
        fit = results["harmonic_fit"]
        z = (fit["values"]["amplitude_ratio"] - 1.03) / fit["stderr"]["amplitude_ratio"]
        assert abs(z) < 4, (reversed_, z)
        after = results["error_after_out_of_sample_rad"]["rms"]
        assert after == pytest.approx(noise, rel=0.05), reversed_
