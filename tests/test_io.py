"""Reading recordings: formats, presets, chunked reading, and precise errors on bad files."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from quaderr.sensor.recording import Recording, RecordingError, iter_recording, read_recording

DATA = Path(__file__).parent / "data" / "rm44"


def _write_csv(path: Path, rows: list[str], header: str = "sin,cos,reference") -> Path:
    path.write_text("\n".join([header, *rows]) + "\n")
    return path


def _rows(n: int) -> list[str]:
    t = np.arange(n) / n
    return [f"{np.sin(2 * np.pi * x):.12g},{np.cos(2 * np.pi * x):.12g},{x:.12g}" for x in t]


def test_rm44_preset_reads_the_shared_file_as_it_is():
    rec = read_recording(DATA / "xs_250u.csv", preset="rm44")
    assert rec.n_samples == 1000
    assert rec.skipped == 0
    raw = np.genfromtxt(DATA / "xs_250u.csv", delimiter=",", skip_header=1)
    np.testing.assert_array_equal(rec.sin, raw[:, 7])
    np.testing.assert_array_equal(rec.cos, raw[:, 9])
    np.testing.assert_allclose(rec.reference, 2 * np.pi * raw[:, 1], rtol=1e-15)
    np.testing.assert_allclose(rec.sensor_angle, 2 * np.pi * raw[:, 3], rtol=1e-15)
    np.testing.assert_allclose(rec.time, raw[:, 0] * 1e-3)
    assert rec.metadata["columns"]["sin"] == "y0003"


@pytest.mark.parametrize(
    ("unit", "factor"), [("turns", 2 * np.pi), ("deg", np.pi / 180), ("rad", 1)]
)
def test_reference_unit_conversion(tmp_path, unit, factor):
    path = _write_csv(tmp_path / "r.csv", _rows(32))
    rec = read_recording(path, reference_unit=unit)
    np.testing.assert_allclose(rec.reference, factor * np.arange(32) / 32, rtol=1e-11)


def test_columns_by_name_and_index(tmp_path):
    path = _write_csv(tmp_path / "r.csv", _rows(20), header="a,b,c")
    by_name = read_recording(path, columns={"sin": "a", "cos": "b", "reference": "c"})
    by_index = read_recording(path, columns={"sin": 0, "cos": 1, "reference": 2})
    np.testing.assert_array_equal(by_name.sin, by_index.sin)
    np.testing.assert_array_equal(by_name.reference, by_index.reference)


def test_npz_and_parquet_match_csv(tmp_path):
    pa = pytest.importorskip("pyarrow")
    import pyarrow.parquet as pq

    csv = read_recording(DATA / "xs_000u.csv", preset="rm44")
    arrays = {"y0003": csv.sin, "y0004": csv.cos, "y0000": csv.reference / (2 * np.pi),
              "y0001": csv.sensor_angle / (2 * np.pi), "x0000": csv.time * 1e3}
    np.savez(tmp_path / "r.npz", **arrays)
    pq.write_table(pa.table(arrays), tmp_path / "r.parquet")
    for name in ("r.npz", "r.parquet"):
        other = read_recording(tmp_path / name, preset="rm44")
        np.testing.assert_array_equal(other.sin, csv.sin)
        np.testing.assert_allclose(other.reference, csv.reference, rtol=1e-15)


@pytest.mark.parametrize("suffix", ["csv", "npz", "parquet"])
def test_chunked_reading_equals_whole_file(tmp_path, suffix):
    n = 1003
    rng = np.random.default_rng(0)
    data = {"sin": rng.standard_normal(n), "cos": rng.standard_normal(n),
            "reference": rng.uniform(0, 1, n)}
    path = tmp_path / f"r.{suffix}"
    if suffix == "csv":
        lines = [f"{float(a)!r},{float(b)!r},{float(c)!r}"
                 for a, b, c in zip(*data.values(), strict=True)]
        _write_csv(path, lines)
    elif suffix == "npz":
        np.savez(path, **data)
    else:
        pa = pytest.importorskip("pyarrow")
        import pyarrow.parquet as pq

        pq.write_table(pa.table(data), path)
    chunks = list(iter_recording(path, chunk_size=100))
    assert [c.n_samples for c in chunks] == [100] * 10 + [3]
    assert [c.metadata["first_sample"] for c in chunks] == list(range(0, 1001, 100))
    whole = read_recording(path, chunk_size=100)
    np.testing.assert_array_equal(np.concatenate([c.sin for c in chunks]), data["sin"])
    np.testing.assert_array_equal(whole.cos, data["cos"])


@pytest.mark.parametrize(
    ("rows", "match"),
    [
        (["0.1,0.2,0.3"] * 5 + ["0.1,abc,0.3"] + ["0.1,0.2,0.3"] * 20,
         r"line 7 column 'cos' \(cos\): 'abc' is not a number"),
        (["0.1,0.2,0.3"] * 20 + ["nan,0.2,0.3"],
         r"line 22 column 'sin' \(sin\): 'nan' is not finite"),
        (["0.1,0.2,0.3"] * 20 + ["0.1,inf,0.3"], r"line 22 column 'cos'.*not finite"),
        (["0.1,0.2,0.3"] * 20 + ["0.1,0.2"], r"line 22 column 'reference'.*different lengths"),
        (["0.1,0.2,0.3"] * 20 + ["0.1,,0.3"], r"line 22 column 'cos'.*empty field"),
        (["0.1,0.2,0.3"] * 10, r"10 valid samples; a recording needs at least 16"),
    ],
)
def test_bad_csv_names_file_line_and_column(tmp_path, rows, match):
    path = _write_csv(tmp_path / "bad.csv", rows)
    with pytest.raises(RecordingError, match=match) as info:
        read_recording(path, chunk_size=7)
    assert "bad.csv" in str(info.value)


def test_missing_column_lists_the_columns(tmp_path):
    path = _write_csv(tmp_path / "r.csv", _rows(20))
    with pytest.raises(RecordingError, match=r"missing column 'y0003' for sin .*'sin', 'cos'"):
        read_recording(path, preset="rm44")
    path2 = _write_csv(tmp_path / "s.csv", _rows(20), header="a,b,c")
    with pytest.raises(RecordingError, match="no columns named 'sin' and 'cos'"):
        read_recording(path2)


def test_skip_invalid_counts_what_it_skips(tmp_path):
    rows = _rows(30)
    rows[3] = "0.1,oops,0.2"
    rows[10] = "nan,0.1,0.2"
    path = _write_csv(tmp_path / "r.csv", rows)
    rec = read_recording(path, skip_invalid=True)
    assert rec.n_samples == 28
    assert rec.skipped == 2
    assert rec.metadata["skipped"] == 2


@pytest.mark.parametrize("chunk_size", [1, 2, 3, 1000])
def test_skipped_rows_are_counted_whatever_the_chunk_size(tmp_path, chunk_size):
    rows = _rows(40)
    rows[0:2] = ["x,1,2", "y,1,2"]  # blocks holding only bad rows, before and after kept ones
    rows[20:23] = ["a,1,2", "b,1,2", "c,1,2"]
    rows[-2:] = ["d,1,2", "e,1,2"]
    path = _write_csv(tmp_path / "r.csv", rows)
    rec = read_recording(path, skip_invalid=True, chunk_size=chunk_size)
    assert (rec.n_samples, rec.skipped) == (33, 7)
    chunks = list(iter_recording(path, skip_invalid=True, chunk_size=chunk_size))
    assert sum(c.skipped for c in chunks) == 7
    assert sum(c.n_samples for c in chunks) == 33


def test_npz_errors_name_array_and_sample(tmp_path):
    np.savez(tmp_path / "a.npz", sin=np.ones(20), cos=np.ones(21))
    with pytest.raises(RecordingError, match=r"a\.npz: the arrays have different lengths"):
        read_recording(tmp_path / "a.npz")
    bad = np.ones(20)
    bad[5] = np.inf
    np.savez(tmp_path / "b.npz", sin=np.ones(20), cos=bad)
    with pytest.raises(RecordingError, match=r"b\.npz: sample 5 of array 'cos'"):
        read_recording(tmp_path / "b.npz")


def test_parquet_null_names_the_row(tmp_path):
    pa = pytest.importorskip("pyarrow")
    import pyarrow.parquet as pq

    values = [0.1] * 20
    pq.write_table(pa.table({"sin": values, "cos": [*values[:12], None, *values[13:]]}),
                   tmp_path / "n.parquet")
    with pytest.raises(RecordingError, match=r"row 13 column 'cos'.*missing value"):
        read_recording(tmp_path / "n.parquet")


def test_uncompressed_npz_is_read_in_slices(tmp_path):
    np.savez(tmp_path / "m.npz", sin=np.arange(50.0), cos=np.arange(50.0))
    chunks = list(iter_recording(tmp_path / "m.npz", chunk_size=16))
    assert [c.n_samples for c in chunks] == [16, 16, 16, 2]
    np.savez_compressed(tmp_path / "z.npz", sin=np.arange(50.0), cos=np.arange(50.0))
    assert read_recording(tmp_path / "z.npz").n_samples == 50


def test_bad_options_raise():
    with pytest.raises(ValueError, match="preset must be one of"):
        read_recording(DATA / "xs_000u.csv", preset="nope")
    with pytest.raises(ValueError, match="reference_unit"):
        read_recording(DATA / "xs_000u.csv", preset="rm44", reference_unit="grad")
    with pytest.raises(ValueError, match="unknown role"):
        read_recording(DATA / "xs_000u.csv", columns={"sine": 1, "sin": 2, "cos": 3})
    with pytest.raises(FileNotFoundError):
        read_recording(DATA / "missing.csv")


def test_recording_validates_its_fields():
    with pytest.raises(ValueError, match="reference has 3 samples but sin has 2"):
        Recording(sin=np.ones(2), cos=np.ones(2), reference=np.ones(3))
    with pytest.raises(ValueError, match="must be finite"):
        Recording(sin=np.array([1.0, np.nan]), cos=np.ones(2))


# ----------------------------------------------------------------- the pyarrow fast path
# Fields pyarrow and float() might read differently; each either parses to float()'s value
# or sends the row to the exact parser, which accepts or names it exactly as before.
_TRICKY = [" 1.5", "1.5 ", "+1.5", ".5", "5.", "1E+05", "00012", "-0", "4.9e-324", "1e-400",
           "1_0", "\u0661", "1e", "0x10", "1.5f", "1d5", "NA", "null", "true", "nan", "inf",
           "Infinity", "1e400", '"1.5"', ""]


def _exact(field: str) -> float | None:
    try:
        value = float(field.strip())
    except ValueError:
        return None
    return value if np.isfinite(value) else None


def _slow_only(monkeypatch):
    from quaderr.sensor import recording_csv

    monkeypatch.setattr(recording_csv, "_fast_available", lambda delimiter: False)


@pytest.mark.parametrize("field", _TRICKY)
def test_fast_path_reads_every_field_as_the_exact_parser(tmp_path, field, monkeypatch):
    rows = _rows(300)
    rows[150] = f"0.25,{field},0.5"
    path = _write_csv(tmp_path / "r.csv", rows)
    expected = _exact(field)
    if expected is None:
        with pytest.raises(RecordingError, match=r"line 152 column 'cos' \(cos\)"):
            read_recording(path)
        rec = read_recording(path, skip_invalid=True)
        assert (rec.n_samples, rec.skipped) == (299, 1)
        return
    rec = read_recording(path)
    assert rec.cos[150] == expected
    assert str(rec.cos[150]) == str(expected)  # also the sign of zero
    _slow_only(monkeypatch)
    np.testing.assert_array_equal(read_recording(path).cos, rec.cos)


@pytest.mark.parametrize("block", [64, 200, 1 << 22])
def test_bad_lines_far_into_the_file_are_located_exactly(tmp_path, monkeypatch, block):
    from quaderr.sensor import recording_csv

    monkeypatch.setattr(recording_csv, "_FAST_BLOCK", block)
    rows = _rows(2000)
    bad = {1234: "0.1,0.2,x", 1500: "", 1777: "0.1,0.2", 1800: "nan,0.2,0.3",
           1801: "0.1,0.2,0.3,4"}
    for index, text in bad.items():
        rows[index] = text
    path = _write_csv(tmp_path / "r.csv", rows)
    with pytest.raises(RecordingError, match=r"line 1236 column 'reference'.*'x' is not a"):
        read_recording(path, chunk_size=333)
    fast = read_recording(path, chunk_size=333, skip_invalid=True)
    chunks = list(iter_recording(path, chunk_size=333, skip_invalid=True))
    _slow_only(monkeypatch)
    slow = read_recording(path, chunk_size=333, skip_invalid=True)
    # The extra field of row 1801 is in no used column: both parsers keep that row.
    assert (fast.n_samples, fast.skipped) == (slow.n_samples, slow.skipped) == (1996, 4)
    for role in ("sin", "cos", "reference"):
        np.testing.assert_array_equal(getattr(fast, role), getattr(slow, role))
    assert [c.n_samples for c in chunks] == [333] * 5 + [331]
    assert sum(c.skipped for c in chunks) == 4


def test_blank_line_is_a_sample_error_except_at_the_end(tmp_path, monkeypatch):
    from quaderr.sensor import recording_csv

    rows = _rows(100)
    path = _write_csv(tmp_path / "end.csv", [*rows, ""])
    assert read_recording(path).n_samples == 100
    rows[40] = ""
    path = _write_csv(tmp_path / "mid.csv", rows)
    for block in (64, 1 << 22):
        monkeypatch.setattr(recording_csv, "_FAST_BLOCK", block)
        for chunk_size in (41, 1000):  # the blank line ends a block of the exact parser
            with pytest.raises(RecordingError, match=r"line 42 column 'sin'.*empty field"):
                read_recording(path, chunk_size=chunk_size)


def test_clean_files_never_touch_the_exact_parser(monkeypatch):
    from quaderr.sensor import recording_csv

    def refuse(*args, **kwargs):
        raise AssertionError("the exact parser ran on a clean file")

    monkeypatch.setattr(recording_csv, "_parse_lines", refuse)
    rec = read_recording(DATA / "xs_250u.csv", preset="rm44", chunk_size=64)
    raw = np.genfromtxt(DATA / "xs_250u.csv", delimiter=",", skip_header=1)
    np.testing.assert_array_equal(rec.sin, raw[:, 7])
    np.testing.assert_array_equal(rec.time, raw[:, 0] * 1e-3)


def test_crlf_and_headerless_files_read_the_same_on_both_paths(tmp_path, monkeypatch):
    rows = _rows(50)
    crlf = tmp_path / "crlf.csv"
    crlf.write_bytes(("sin,cos,reference\r\n" + "\r\n".join(rows) + "\r\n").encode())
    bare = tmp_path / "bare.csv"
    bare.write_text("\n".join(rows) + "\n")
    fast = [read_recording(crlf), read_recording(bare, columns={"sin": 0, "cos": 1})]
    _slow_only(monkeypatch)
    slow = [read_recording(crlf), read_recording(bare, columns={"sin": 0, "cos": 1})]
    for a, b in zip(fast, slow, strict=True):
        assert a.n_samples == b.n_samples == 50
        np.testing.assert_array_equal(a.sin, b.sin)
        np.testing.assert_array_equal(a.cos, b.cos)
def test_parquet_errors_are_named_and_other_errors_pass_through(tmp_path, monkeypatch):
    pytest.importorskip("pyarrow")
    import pyarrow.parquet as pq

    fake = tmp_path / "fake.parquet"
    fake.write_bytes(b"not a parquet file\n" * 4)
    with pytest.raises(RecordingError, match=r"fake\.parquet: not a readable Parquet file"):
        read_recording(fake)
    # a file error stays a file error, and a bug stays a bug: neither is relabelled as a
    # bad recording (the reader used to catch every Exception here)
    for exc in (OSError(5, "Input/output error"), ZeroDivisionError("a bug")):

        def failing(*args, error=exc, **kwargs):
            raise error

        monkeypatch.setattr(pq, "ParquetFile", failing)
        with pytest.raises(type(exc)) as caught:
            read_recording(fake)
        assert not isinstance(caught.value, RecordingError)
