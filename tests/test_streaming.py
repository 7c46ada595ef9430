"""Streaming: chunked fits, calibration and CLI equal the in-memory ones; memory stays bounded."""

from __future__ import annotations

import io
import itertools
import math
import tracemalloc
import warnings
from collections.abc import Iterator
from pathlib import Path

import numpy as np
import pytest

from quaderr import Distortion, QuaderrWarning
from quaderr.cli import calibrate_cmd, main
from quaderr.sensor.calibration import Calibration
from quaderr.sensor.ellipse import fit_ellipse, fit_ellipse_chunks
from quaderr.sensor.harmonic import fit_harmonic, fit_harmonic_chunks
from quaderr.sensor.lstsq import parameter_vector
from quaderr.sensor.recording import Recording, read_recording

DATA = Path(__file__).parent / "data" / "rm44"
FIT = DATA / "xs_250u.csv"
TRUTH = Distortion(
    cos_offset=0.012, sin_offset=-0.008, sin_amplitude=1.03, sin_phase=0.02,
    cos_harmonics={3: (0.004, 0.3)}, sin_harmonics={2: (0.003, -1.1)},
)
CUTS = [0, 1, 8, 307, 1500, 1501, 2999, 4000]  # uneven chunks, some tiny


def _recording(rng_seed: int, n: int = 4000, direction: int = 1, arc: float = 2 * math.pi):
    rng = np.random.default_rng(rng_seed)
    theta = rng.uniform(0.0, arc, n)
    s, c = TRUTH.signals(theta)
    s = s + 1e-3 * rng.standard_normal(n)
    c = c + 1e-3 * rng.standard_normal(n)
    return s, c, direction * theta + 0.7


def _pieces(*arrays: np.ndarray, cuts: list[int] = CUTS) -> list[tuple[np.ndarray, ...]]:
    return [tuple(a[lo:hi] for a in arrays) for lo, hi in itertools.pairwise(cuts)]


def _assert_same_fit(a, b, stderr_rel: float = 1e-8) -> None:
    va, vb = parameter_vector(a.distortion)[1], parameter_vector(b.distortion)[1]
    np.testing.assert_allclose(va, vb, rtol=1e-12, atol=1e-13)
    assert a.parameter_names == b.parameter_names
    assert a.noise_rms == pytest.approx(b.noise_rms, rel=1e-12)
    scale = float(np.max(np.abs(a.covariance)))
    np.testing.assert_allclose(a.covariance, b.covariance, rtol=0, atol=1e-11 * scale)
    # standard errors pass through central differences (step 1e-7): rounding shows at ~1e-9
    for name, value in a.stderr.items():
        assert value == pytest.approx(b.stderr[name], rel=stderr_rel), name
    assert a.arc_coverage == b.arc_coverage
    assert a.warnings == b.warnings


@pytest.mark.parametrize(("direction", "harmonics"), [(1, "auto"), (-1, "auto"), (-1, 3)])
def test_harmonic_chunks_equal_the_array_fit(direction: int, harmonics) -> None:
    s, c, ref = _recording(1, direction=direction)
    whole = fit_harmonic(s, c, ref, harmonics=harmonics)
    chunked = fit_harmonic_chunks(iter(_pieces(s, c, ref)), harmonics=harmonics)
    _assert_same_fit(whole, chunked)
    assert chunked.direction == whole.direction == direction
    assert chunked.harmonics == whole.harmonics
    assert chunked.reference_offset == pytest.approx(whole.reference_offset, abs=1e-13)
    assert chunked.noise_rms_sin == pytest.approx(whole.noise_rms_sin, rel=1e-12)
    assert chunked.criterion == whole.criterion
    assert set(chunked.bic) == set(whole.bic)
    for k, value in whole.bic.items():
        assert chunked.bic[k] == pytest.approx(value, rel=1e-12)
    assert chunked.residuals.shape == (2, 0)
    # the noise from the sums agrees with the explicit residuals of the array fit
    r = whole.residuals
    dof = s.size - (2 * whole.harmonics + 1)
    explicit = math.sqrt(0.5 * float(np.sum(r * r)) / dof)
    assert whole.noise_rms == pytest.approx(explicit, rel=1e-10)


def test_ellipse_chunks_equal_the_array_fit() -> None:
    s, c, _ = _recording(2)
    whole = fit_ellipse(s, c)
    pieces = _pieces(s, c)
    chunked = fit_ellipse_chunks(lambda: iter(pieces))
    _assert_same_fit(whole, chunked)
    assert chunked.iterations == whole.iterations
    assert chunked.residuals.shape == (0,)
    assert whole.residuals.shape == (s.size,)


def test_partial_arc_is_reported_the_same_way_in_chunks() -> None:
    s, c, ref = _recording(3, arc=math.pi)
    with pytest.warns(QuaderrWarning, match="covers only"):
        whole = fit_ellipse(s, c)
    with pytest.warns(QuaderrWarning, match="covers only"):
        chunked = fit_ellipse_chunks(lambda: iter(_pieces(s, c)))
    assert chunked.arc_coverage == whole.arc_coverage
    with pytest.warns(QuaderrWarning, match="covers only"):
        h_whole = fit_harmonic(s, c, ref, harmonics=2)
    with pytest.warns(QuaderrWarning, match="covers only"):
        h_chunked = fit_harmonic_chunks(_pieces(s, c, ref), harmonics=2)
    assert h_chunked.arc_coverage == h_whole.arc_coverage == pytest.approx(math.pi, abs=0.05)


def test_bad_chunks_raise_naming_the_chunk() -> None:
    s, c, ref = _recording(4, n=100)
    with pytest.raises(TypeError, match="make_chunks must be a callable"):
        fit_ellipse_chunks([(s, c)])  # type: ignore[arg-type]
    with pytest.raises(ValueError, match=r"chunk 1: the signals must have equal lengths"):
        fit_harmonic_chunks([(s, c, ref), (s[:5], c[:4], ref[:5])])
    bad = s.copy()
    bad[3] = np.nan
    with pytest.raises(ValueError, match=r"sin \(chunk 0\) must be finite"):
        fit_ellipse_chunks(lambda: [(bad, c)])
    with pytest.raises(ValueError, match="at least 16 samples"):
        fit_harmonic_chunks([(s[:10], c[:10], ref[:10])])
    # pass 1: centre, scale and Taubin moments; pass 2: Gauss-Newton (fewer samples)
    changing = iter([[(s, c)], [(s[:50], c[:50])]])
    with pytest.raises(ValueError, match="chunks changed between passes"):
        fit_ellipse_chunks(lambda: next(changing))


@pytest.mark.parametrize("model", ["harmonic", "ellipse"])
def test_calibration_fit_and_assess_chunks_equal_the_array_ones(model: str) -> None:
    s, c, ref = _recording(5, direction=-1)
    rec = Recording(sin=s, cos=c, reference=ref)
    whole = Calibration.fit(rec, model=model)  # type: ignore[arg-type]
    pieces = _pieces(s, c, ref)
    chunked = Calibration.fit_chunks(lambda: iter(pieces), model=model)  # type: ignore[arg-type]
    np.testing.assert_allclose(
        parameter_vector(chunked.distortion)[1], parameter_vector(whole.distortion)[1],
        rtol=1e-12, atol=1e-13,
    )
    assert chunked.direction == whole.direction == -1
    assert chunked.reference_offset == pytest.approx(whole.reference_offset, abs=1e-12)
    assert chunked.info["n_samples"] == whole.info["n_samples"] == s.size
    a, b = whole.assess(s, c, ref), chunked.assess_chunks(lambda: iter(pieces))
    for name in ("mean_before", "mean_after", "rms_before", "rms_after",
                 "peak_to_peak_before", "peak_to_peak_after"):
        assert getattr(b, name) == pytest.approx(getattr(a, name), rel=1e-9, abs=1e-15), name
    assert a.n_samples == b.n_samples == s.size


def test_assess_chunks_takes_a_second_pass_when_errors_wrap() -> None:
    s, c, ref = _recording(6)
    cal = Calibration.fit(Recording(sin=s, cos=c, reference=ref))
    wild = np.random.default_rng(0).uniform(-math.pi, math.pi, ref.size)  # errors everywhere
    passes = []

    def make() -> Iterator[tuple[np.ndarray, ...]]:
        passes.append(1)
        return iter(_pieces(s, c, wild))

    chunked = cal.assess_chunks(make)
    whole = cal.assess(s, c, wild)
    assert len(passes) == 2
    assert chunked.rms_after == pytest.approx(whole.rms_after, rel=1e-12)
    assert chunked.peak_to_peak_before == pytest.approx(whole.peak_to_peak_before, rel=1e-12)


def _old_csv(path: Path, cal: Calibration, unit_factor: float) -> str:
    """The output of `quaderr correct` before streaming: whole arrays, numpy.savetxt."""
    rec = read_recording(path, preset="rm44")
    assert rec.reference is not None
    block = np.column_stack([cal.correct(rec.sin, rec.cos) * unit_factor,
                             rec.reference * unit_factor])
    buffer = io.StringIO()
    np.savetxt(buffer, block, fmt="%.12g", delimiter=",")
    return "corrected_angle,reference_angle\n" + buffer.getvalue()


def test_cli_streams_with_tiny_chunks_and_gives_the_same_files(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    cal_mem, cal_stream = tmp_path / "mem.json", tmp_path / "stream.json"
    assert main(["calibrate", str(FIT), "--preset", "rm44", "-o", str(cal_mem)]) == 0
    text_mem = capsys.readouterr().out
    out_mem = tmp_path / "mem.csv"
    assert main(["correct", str(FIT), "--preset", "rm44", "--calibration", str(cal_mem),
                 "-o", str(out_mem)]) == 0
    correct_mem = capsys.readouterr().out

    monkeypatch.setattr(calibrate_cmd, "_STREAM_BYTES", 0)
    monkeypatch.setattr(calibrate_cmd, "_CHUNK_SAMPLES", 7)
    assert main(["calibrate", str(FIT), "--preset", "rm44", "-o", str(cal_stream)]) == 0
    text_stream = capsys.readouterr().out
    out_stream = tmp_path / "stream.csv"
    assert main(["correct", str(FIT), "--preset", "rm44", "--calibration", str(cal_mem),
                 "-o", str(out_stream)]) == 0
    correct_stream = capsys.readouterr().out

    expected = _old_csv(FIT, Calibration.from_json(cal_mem.read_text()), 180 / math.pi)
    assert out_mem.read_text() == expected
    assert out_stream.read_bytes() == out_mem.read_bytes()
    # same sample count and assessment figures
    assert correct_stream.replace("stream.csv", "mem.csv") == correct_mem
    a = Calibration.from_json(cal_mem.read_text())
    b = Calibration.from_json(cal_stream.read_text())
    assert (a.model, a.harmonics, a.direction) == (b.model, b.harmonics, b.direction)
    np.testing.assert_allclose(parameter_vector(b.distortion)[1],
                               parameter_vector(a.distortion)[1], rtol=1e-11, atol=1e-13)
    assert text_stream.splitlines()[0] == text_mem.splitlines()[0]
    assert "1000" in text_stream
    assert sorted(p.name for p in tmp_path.iterdir()) == [
        "mem.csv", "mem.json", "stream.csv", "stream.json"
    ]


def test_cli_streaming_counts_skipped_rows_and_keeps_signals_only(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    lines = FIT.read_text().splitlines()
    lines[5] = lines[5].replace(lines[5].split(",")[7], "oops", 1)
    broken = tmp_path / "broken.csv"
    broken.write_text("\n".join(lines) + "\n")
    monkeypatch.setattr(calibrate_cmd, "_STREAM_BYTES", 0)
    monkeypatch.setattr(calibrate_cmd, "_CHUNK_SAMPLES", 50)
    cal = tmp_path / "e.json"
    assert main(["calibrate", str(broken), "--columns", "sin=y0003,cos=y0004",
                 "--skip-invalid", "-o", str(cal)]) == 0
    text = capsys.readouterr().out
    assert "model: ellipse" in text
    assert "999 (1 invalid rows skipped)" in text
    out = tmp_path / "e.csv"
    assert main(["correct", str(broken), "--columns", "sin=y0003,cos=y0004", "--skip-invalid",
                 "--calibration", str(cal), "--unit", "rad", "-o", str(out)]) == 0
    assert "corrected 999 samples" in capsys.readouterr().out
    rows = out.read_text().splitlines()
    assert rows[0] == "corrected_angle"
    assert len(rows) == 1000
    assert main(["correct", str(broken), "--columns", "sin=y0003,cos=y0004",
                 "--calibration", str(cal), "-o", str(out)]) == 2  # refuses to overwrite
    assert "exists" in capsys.readouterr().err


def _traced_peak(run, n_chunks: int) -> int:
    def chunks() -> Iterator[tuple[np.ndarray, np.ndarray, np.ndarray]]:
        rng = np.random.default_rng(7)
        for _ in range(n_chunks):
            theta = rng.uniform(0.0, 2 * math.pi, 5000)
            s, c = TRUTH.signals(theta)
            yield s, c, theta

    tracemalloc.start()
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", QuaderrWarning)
            run(chunks)
        return tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()


@pytest.mark.parametrize("what", ["harmonic", "ellipse", "assess"])
def test_memory_does_not_grow_with_the_number_of_chunks(what: str) -> None:
    cal = Calibration.from_distortion(TRUTH)

    def run(chunks) -> None:
        if what == "harmonic":
            fit_harmonic_chunks(chunks(), harmonics=3)
        elif what == "ellipse":
            fit_ellipse_chunks(lambda: ((s, c) for s, c, _ in chunks()))
        else:
            cal.assess_chunks(chunks)

    few, many = _traced_peak(run, 4), _traced_peak(run, 40)
    assert many < 1.25 * few + 200_000, (few, many)
