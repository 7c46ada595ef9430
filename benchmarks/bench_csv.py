"""Reading and writing CSV recordings, side by side with bare pyarrow.csv, in one run.

Reading: ``quaderr.sensor.iter_recording`` (chunks of 10^6 rows, every value checked finite,
units converted, one :class:`Recording` per chunk) against a bare ``pyarrow.csv.open_csv``
loop over the same file that converts the same columns to float64 numpy arrays and does
nothing else (target: >= 0.7x of it).  Both are given the file's used columns only.  The old
path (``numpy.loadtxt`` per block, the exact parser on failure) is timed too.  Files: a
synthetic ``sin,cos,reference`` recording and one in the RM44 layout (11 fields per row with a
trailing comma, 5 used).

Writing: the corrected-angle CSV of ``quaderr correct`` (two columns, ``%.12g`` text, written
block by block to an atomic file) against ``pyarrow.csv.write_csv`` of the same two columns
(shortest round-trip text) into a plain file.

Equality beside time: outside the timed rounds every reader's values are compared with the
bare loop's, role by role (quaderr's reference and sensor angle converted from turns by
``x 2 pi`` and its time by ``x 1e-3``, as documented, applied to the bare loop's values):
``bit_for_bit`` says whether they are the same float64 numbers.  Both written files are read
back whole with ``pyarrow.csv.read_csv`` and compared with the arrays written (max absolute
and relative error; pyarrow's shortest text must give the same numbers bit for bit).

Times are medians of interleaved rounds; ratios are medians of per-round ratios (quaderr's
throughput over the baseline's, so > 1 is faster).  ``--json`` prints the figures with the
README rows (``benchmarks/readme_table.py``).
Usage: python benchmarks/bench_csv.py [--rows N] [--json] [--quick]
"""

from __future__ import annotations

import argparse
import json
import math
import os
import tempfile
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
import pyarrow as pa
import pyarrow.csv as pacsv

from quaderr._atomic import atomic_open
from quaderr.cli.calibrate_cmd import _write_csv_rows
from quaderr.sensor import recording as rec
from quaderr.sensor import recording_csv as rec_csv


def write_synthetic(path: Path, rows: int) -> None:
    rng = np.random.default_rng(3)
    with path.open("w") as handle:
        handle.write("sin,cos,reference\n")
        for start in range(0, rows, 1_000_000):
            m = min(1_000_000, rows - start)
            t = (start + np.arange(m)) * (2 * np.pi / 1000)
            block = np.column_stack([np.sin(t) + 1e-3 * rng.standard_normal(m),
                                     np.cos(t) + 1e-3 * rng.standard_normal(m),
                                     np.mod(t, 2 * np.pi) / (2 * np.pi)])
            np.savetxt(handle, block, fmt="%.10g", delimiter=",")


def write_rm44_like(path: Path, rows: int) -> None:
    rng = np.random.default_rng(4)
    with path.open("w") as handle:
        handle.write(",".join(f"{a}{i:04d}" for i in range(5) for a in "xy") + "\n")
        for start in range(0, rows, 1_000_000):
            m = min(1_000_000, rows - start)
            idx = (start + np.arange(m)).astype(np.float64)
            cols = []
            for _ in range(5):
                cols += [idx, rng.standard_normal(m)]
            block = np.column_stack(cols)
            text = ((",".join(["%.10g"] * 10) + ",\n") * m) % tuple(block.ravel().tolist())
            handle.write(text)


def bare_pyarrow(path: Path, names: list[str], all_names: list[str] | None) -> Callable[[], int]:
    """The bare loop; ``all_names`` names every field (RM44 rows end with a comma, so one
    more field than the header: a competent user names them and skips the header)."""
    read = (pacsv.ReadOptions() if all_names is None
            else pacsv.ReadOptions(column_names=all_names, skip_rows=1))

    def run() -> int:
        reader = pacsv.open_csv(
            path,
            read_options=read,
            convert_options=pacsv.ConvertOptions(
                include_columns=names, column_types={n: pa.float64() for n in names}
            ),
        )
        total = 0
        for batch in reader:
            arrays = [batch.column(i).to_numpy() for i in range(batch.num_columns)]
            total += arrays[0].size
        return total

    return run


def quaderr_reader(path: Path, **options: Any) -> Callable[[], int]:
    def run() -> int:
        return sum(c.n_samples for c in rec.iter_recording(path, **options))

    return run


def old_reader(path: Path, **options: Any) -> Callable[[], int]:
    def run() -> int:
        saved = rec_csv._fast_available
        rec_csv._fast_available = lambda delimiter: False  # type: ignore[assignment]
        try:
            return sum(c.n_samples for c in rec.iter_recording(path, **options))
        finally:
            rec_csv._fast_available = saved  # type: ignore[assignment]

    return run


#: Per file layout: role -> (bare column, factor quaderr applies).  Turns -> radians is
#: ``x 2 pi`` and the RM44 sample index -> seconds ``x 1e-3`` (quaderr.sensor.recording).
TURNS = 2.0 * math.pi
ROLES_SYNTHETIC = {"sin": ("sin", 1.0), "cos": ("cos", 1.0), "reference": ("reference", TURNS)}
ROLES_RM44 = {"sin": ("y0003", 1.0), "cos": ("y0004", 1.0), "reference": ("y0000", TURNS),
              "sensor_angle": ("y0001", TURNS), "time": ("x0000", 1e-3)}


def bare_values(path: Path, names: list[str], all_names: list[str] | None
                ) -> dict[str, np.ndarray]:
    """The bare loop's float64 columns, whole (the same options as :func:`bare_pyarrow`)."""
    read = (pacsv.ReadOptions() if all_names is None
            else pacsv.ReadOptions(column_names=all_names, skip_rows=1))
    reader = pacsv.open_csv(path, read_options=read, convert_options=pacsv.ConvertOptions(
        include_columns=names, column_types={n: pa.float64() for n in names}))
    parts: dict[str, list[np.ndarray]] = {n: [] for n in names}
    for batch in reader:
        for name in names:
            parts[name].append(batch.column(name).to_numpy())
    return {name: np.concatenate(arrays) for name, arrays in parts.items()}


def text_values(path: Path, names: list[str], all_names: list[str] | None,
                stride: int) -> tuple[np.ndarray, dict[str, np.ndarray]]:
    """Every ``stride``-th row's fields parsed by Python's ``float`` (correctly rounded),
    independent of pyarrow: the row indices and the columns."""
    with path.open() as handle:
        header = handle.readline().rstrip("\n").split(",")
        fields = all_names if all_names is not None else header
        where = [fields.index(name) for name in names]
        picked: list[list[float]] = []
        index = []
        for i, line in enumerate(handle):
            if i % stride == 0:
                parts = line.split(",")
                picked.append([float(parts[k]) for k in where])
                index.append(i)
    values = np.array(picked, dtype=np.float64).reshape(-1, len(names))
    return np.array(index), {name: values[:, j] for j, name in enumerate(names)}


def quaderr_values(path: Path, roles: list[str], *, old: bool = False,
                   **options: Any) -> dict[str, np.ndarray]:
    """What ``iter_recording`` returns for each role, concatenated (``old``: the loadtxt path)."""
    saved = rec_csv._fast_available
    if old:
        rec_csv._fast_available = lambda delimiter: False  # type: ignore[assignment]
    try:
        chunks = list(rec.iter_recording(path, **options))
    finally:
        rec_csv._fast_available = saved  # type: ignore[assignment]
    return {role: np.concatenate([getattr(c, role) for c in chunks]) for role in roles}


def compare(mine: dict[str, np.ndarray], bare: dict[str, np.ndarray],
            roles: dict[str, tuple[str, float]]) -> dict[str, Any]:
    """Max |difference| per role against the bare values (converted as quaderr converts)."""
    diffs: dict[str, float] = {}
    same = True
    for role, (column, factor) in roles.items():
        expected = bare[column] if factor == 1.0 else bare[column] * factor
        got = mine[role]
        if got.shape != expected.shape:
            raise AssertionError(f"{role}: {got.shape} values, the bare loop {expected.shape}")
        diffs[role] = float(np.max(np.abs(got - expected)))
        same = same and bool(np.array_equal(got.view(np.int64), expected.view(np.int64)))
    return {"bit_for_bit": same, "max_abs_difference": diffs,
            "rows_compared": int(next(iter(mine.values())).size)}


def read_back(path: Path, columns: dict[str, np.ndarray]) -> dict[str, Any]:
    """A written CSV read back whole with pyarrow, against the arrays that were written."""
    table = pacsv.read_csv(path, convert_options=pacsv.ConvertOptions(
        column_types={name: pa.float64() for name in columns}))
    worst_abs = worst_rel = 0.0
    same = table.num_rows == next(iter(columns.values())).size
    for name, wanted in columns.items():
        got = table.column(name).to_numpy()
        if got.shape != wanted.shape:
            raise AssertionError(f"{path.name}: {got.size} rows of {name}, {wanted.size} written")
        error = np.abs(got - wanted)
        worst_abs = max(worst_abs, float(error.max()))
        nonzero = wanted != 0
        worst_rel = max(worst_rel, float(np.max(error[nonzero] / np.abs(wanted[nonzero]))))
        same = same and bool(np.array_equal(got.view(np.int64), wanted.view(np.int64)))
    return {"bit_for_bit": same, "max_abs_error_deg": worst_abs, "max_rel_error": worst_rel,
            "file_mb": path.stat().st_size / 1e6}


def rounds(cases: dict[str, Callable[[], Any]], repeats: int) -> dict[str, list[float]]:
    times: dict[str, list[float]] = {name: [] for name in cases}
    for _ in range(repeats):
        for name, fn in cases.items():
            start = time.perf_counter()
            fn()
            times[name].append(time.perf_counter() - start)
    return times


def summarize(times: dict[str, list[float]], base: str, rows: int, size: int) -> dict[str, Any]:
    ref = np.array(times[base])
    return {
        name: {
            "seconds": float(np.median(t)),
            "mrows_per_s": rows / float(np.median(t)) / 1e6,
            "mb_per_s": size / float(np.median(t)) / 1e6,
            "ratio_vs_bare_pyarrow": float(np.median(ref / np.array(t))),
        }
        for name, t in times.items()
    }


def _count(n: int) -> str:
    """``3*10^6`` for 3000000 (the README's style), else the number with separators."""
    digits = str(n).rstrip("0")
    exponent = len(str(n)) - len(digits)
    if n > 0 and exponent >= 4 and len(digits) == 1:
        return f"10^{exponent}" if digits == "1" else f"{digits}*10^{exponent}"
    return f"{n:,}"


def _every(stride: int) -> str:
    if stride == 1:
        return "every row"
    suffix = {1: "st", 2: "nd", 3: "rd"}.get(stride % 10 if stride % 100 not in (11, 12, 13)
                                              else 0, "th")
    return f"every {stride}{suffix} row"


def _check_text(check: dict[str, Any], what: str = "the bare loop") -> str:
    if check["bit_for_bit"]:
        return f"same values as {what} bit for bit"
    worst = max(check["max_abs_difference"].items(), key=lambda kv: kv[1])
    return f"values differ from {what}: max difference {worst[1]:.1e} ({worst[0]})"


def readme_rows(result: dict[str, Any]) -> list[dict[str, str]]:
    """The README table's rows, formatted from the figures just measured."""
    rows = []
    count = _count(result["rows"])
    load = (f"1-min load {result['machine']['load_1min_start']:.1f}-"
            f"{result['machine']['load_1min']:.1f}")
    for label, block in result["read"].items():
        table = block["rows"]
        mine, bare = table["quaderr iter_recording"], table["bare pyarrow.csv.open_csv loop"]
        old = table.get("old loadtxt path") or table.get("old loadtxt path (first rows)")
        old_text = ""
        if old is not None:
            where = "" if "rows" not in old else f" on the first {_count(old['rows'])} rows"
            old_text = (f"; the old `loadtxt` path {old['ratio_vs_bare_pyarrow']:.2f}x"
                        f"{where}, {_check_text(old['check'])}")
        rows.append({
            "what": f"CSV read, `iter_recording`, {count} rows, {label} ({block['file_mb']:.0f} "
                    "MB; bench_csv.py)",
            "quaderr": f"{mine['mrows_per_s']:.2f} M rows/s = "
                       f"{mine['ratio_vs_bare_pyarrow']:.2f}x the bare loop (target >= "
                       f"{result['target_read']}x), {_check_text(mine['check'])} "
                       f"({', '.join(block['roles'])}){old_text}",
            "baseline": f"bare `pyarrow.csv.open_csv` loop to float64 numpy, same used columns: "
                        f"{bare['mrows_per_s']:.2f} M rows/s, "
                        f"{_check_text(bare['check'], 'Python float() of the text')} ("
                        f"{_every(bare['check']['stride'])}); {load}",
        })
    write = result["write"]
    mine = write["quaderr correct writer (%.12g)"]
    arrow = write["pyarrow.csv.write_csv"]

    def back(row: dict[str, Any]) -> str:
        check = row["read_back"]
        if check["bit_for_bit"]:
            return "reads back bit for bit"
        return (f"reads back to max relative error {check['max_rel_error']:.1e} (max "
                f"{check['max_abs_error_deg']:.1e} deg)")

    rows.append({
        "what": f"CSV write of the corrected angle (`quaderr correct`'s writer: 2 columns, "
                f"`%.12g`, streamed, atomic), {count} rows (bench_csv.py)",
        "quaderr": f"{mine['mrows_per_s']:.2f} M rows/s = "
                   f"{mine['ratio_vs_bare_pyarrow']:.2f}x `write_csv`, {back(mine)} "
                   f"({mine['read_back']['file_mb']:.0f} MB)",
        "baseline": f"`pyarrow.csv.write_csv` of the same table (shortest round-trip text), "
                    f"{arrow['mrows_per_s']:.2f} M rows/s, {back(arrow)} "
                    f"({arrow['read_back']['file_mb']:.0f} MB); {load}",
    })
    return rows


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--rows", type=int, default=3_000_000)
    parser.add_argument("--json", action="store_true", help="print JSON (with README rows)")
    parser.add_argument("--quick", action="store_true", help="3*10^5 rows, 3 rounds")
    args = parser.parse_args()
    rows = 300_000 if args.quick else args.rows
    repeats = 3 if args.quick else 5
    started, load_start = time.time(), os.getloadavg()[0]
    result: dict[str, Any] = {
        "benchmark": "bench_csv.py",
        "rows": rows, "repeats": repeats, "target_read": 0.7,
    }
    with tempfile.TemporaryDirectory() as folder:
        synth, rm44 = Path(folder) / "synthetic.csv", Path(folder) / "rm44_like.csv"
        write_synthetic(synth, rows)
        write_rm44_like(rm44, rows)
        reads: dict[str, Any] = {}
        rm44_names = [f"{a}{i:04d}" for i in range(5) for a in "xy"] + ["trailing"]
        for label, path, names, all_names, options, roles in (
            ("synthetic `sin,cos,reference`", synth, ["sin", "cos", "reference"], None,
             {"reference_unit": "turns"}, ROLES_SYNTHETIC),
            ("RM44 layout (11 fields, 5 used; preset rm44)", rm44,
             ["x0000", "y0000", "y0001", "y0003", "y0004"], rm44_names, {"preset": "rm44"},
             ROLES_RM44),
        ):
            cases = {
                "bare pyarrow.csv.open_csv loop": bare_pyarrow(path, names, all_names),
                "quaderr iter_recording": quaderr_reader(path, **options),
            }
            counts = {name: fn() for name, fn in cases.items()}  # warm up, same row count
            assert len(set(counts.values())) == 1, counts
            times = rounds(cases, repeats)
            old_rows = min(rows, 300_000)
            if old_rows == rows:
                times["old loadtxt path"] = rounds({"old": old_reader(path, **options)},
                                                   1)["old"]
            table = summarize(times, "bare pyarrow.csv.open_csv loop", rows,
                              path.stat().st_size)
            if old_rows != rows:  # the old path is slow: time it on its first rows only
                small = Path(folder) / "head.csv"
                with path.open() as src, small.open("w") as dst:
                    for _ in range(old_rows + 1):
                        dst.write(src.readline())
                seconds = rounds({"old": old_reader(small, **options)}, 1)["old"][0]
                table["old loadtxt path (first rows)"] = {
                    "seconds": seconds, "rows": old_rows,
                    "mrows_per_s": old_rows / seconds / 1e6,
                    "ratio_vs_bare_pyarrow": (old_rows / seconds)
                    / (rows / table["bare pyarrow.csv.open_csv loop"]["seconds"]),
                }
            # Equality, outside the timed rounds: the bare loop against Python's float() of
            # the text (every stride-th row), every reader against the bare loop's values.
            bare = bare_values(path, names, all_names)
            stride = max(1, rows // 300_000)
            index, text = text_values(path, names, all_names, stride)
            raw = {name: (name, 1.0) for name in names}
            table["bare pyarrow.csv.open_csv loop"]["check"] = {
                **compare(text, {name: bare[name][index] for name in names}, raw),
                "against": "Python float() of the text", "stride": stride}
            table["quaderr iter_recording"]["check"] = {
                **compare(quaderr_values(path, list(roles), **options), bare, roles),
                "against": "the bare loop, every row"}
            old_path = path if old_rows == rows else Path(folder) / "head.csv"
            old_bare = bare if old_rows == rows else bare_values(old_path, names, all_names)
            old_key = "old loadtxt path" if old_rows == rows else "old loadtxt path (first rows)"
            table[old_key]["check"] = {
                **compare(quaderr_values(old_path, list(roles), old=True, **options), old_bare,
                          roles),
                "against": "the bare loop, every row"}
            del bare, old_bare
            reads[label] = {"file_mb": path.stat().st_size / 1e6, "roles": list(roles),
                            "rows": table}
        result["read"] = reads

        rng = np.random.default_rng(5)
        angle = rng.uniform(-180, 180, rows)
        reference = rng.uniform(-180, 180, rows)
        out_quaderr, out_arrow = Path(folder) / "q.csv", Path(folder) / "a.csv"

        def write_quaderr() -> None:
            with atomic_open(out_quaderr, "w") as handle:
                handle.write("corrected_angle,reference_angle\n")
                for start in range(0, rows, 1_000_000):
                    _write_csv_rows(handle, [angle[start:start + 1_000_000],
                                             reference[start:start + 1_000_000]])

        def write_arrow() -> None:
            pacsv.write_csv(pa.table({"corrected_angle": angle, "reference_angle": reference}),
                            out_arrow)

        times = rounds({"pyarrow.csv.write_csv": write_arrow,
                        "quaderr correct writer (%.12g)": write_quaderr}, repeats)
        table = summarize(times, "pyarrow.csv.write_csv", rows, out_quaderr.stat().st_size)
        written = {"corrected_angle": angle, "reference_angle": reference}
        table["quaderr correct writer (%.12g)"]["read_back"] = read_back(out_quaderr, written)
        table["pyarrow.csv.write_csv"]["read_back"] = read_back(out_arrow, written)
        result["write"] = table
    result["date"] = time.strftime("%Y-%m-%d %H:%M UTC", time.gmtime(started))
    result["machine"] = {"cpus": os.cpu_count(), "numpy": np.__version__,
                         "pyarrow": pa.__version__,
                         "blas_threads": os.environ.get("OPENBLAS_NUM_THREADS"),
                         "load_1min_start": load_start, "load_1min": os.getloadavg()[0]}
    result["readme_rows"] = readme_rows(result)
    if args.json:
        print(json.dumps(result, indent=2))
        return
    print(f"CSV reading, {rows} rows; medians of {repeats} interleaved rounds; 1-min load "
          f"{load_start:.1f} -> {result['machine']['load_1min']:.1f}")
    for label, block in result["read"].items():
        print(f"  {label} ({block['file_mb']:.0f} MB)")
        for name, row in block["rows"].items():
            check = row["check"]
            same = ("bit for bit" if check["bit_for_bit"] else "max |diff| " + ", ".join(
                f"{k} {v:.1e}" for k, v in check["max_abs_difference"].items()))
            print(f"    {name:38s} {row['mrows_per_s']:8.2f} M rows/s  "
                  f"{row['ratio_vs_bare_pyarrow']:6.2f}x bare pyarrow  values: {same}")
    print("  target: quaderr >= 0.7x bare pyarrow; values compared with the bare loop's "
          "(quaderr's unit conversions applied to them)")
    print(f"CSV writing of the corrected angle (2 columns), {rows} rows")
    for name, row in result["write"].items():
        check = row["read_back"]
        same = ("bit for bit" if check["bit_for_bit"] else
                f"max rel error {check['max_rel_error']:.1e}, max abs "
                f"{check['max_abs_error_deg']:.1e} deg")
        print(f"    {name:38s} {row['mrows_per_s']:8.2f} M rows/s  "
              f"{row['ratio_vs_bare_pyarrow']:6.2f}x pyarrow.write_csv  read back: {same}")


if __name__ == "__main__":
    main()
