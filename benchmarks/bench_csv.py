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

Times are medians of interleaved rounds; ratios are medians of per-round ratios.
Usage: python benchmarks/bench_csv.py [--rows N] [--json] [--quick]
"""

from __future__ import annotations

import argparse
import json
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


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--rows", type=int, default=3_000_000)
    parser.add_argument("--json", action="store_true")
    parser.add_argument("--quick", action="store_true", help="3*10^5 rows, 3 rounds")
    args = parser.parse_args()
    rows = 300_000 if args.quick else args.rows
    repeats = 3 if args.quick else 5
    result: dict[str, Any] = {"rows": rows, "repeats": repeats, "target_read": 0.7}
    with tempfile.TemporaryDirectory() as folder:
        synth, rm44 = Path(folder) / "synthetic.csv", Path(folder) / "rm44_like.csv"
        write_synthetic(synth, rows)
        write_rm44_like(rm44, rows)
        reads: dict[str, Any] = {}
        rm44_names = [f"{a}{i:04d}" for i in range(5) for a in "xy"] + ["trailing"]
        for label, path, names, all_names, options in (
            ("synthetic sin,cos,reference", synth, ["sin", "cos", "reference"], None,
             {"reference_unit": "turns"}),
            ("RM44 layout (preset rm44)", rm44, ["x0000", "y0000", "y0001", "y0003", "y0004"],
             rm44_names, {"preset": "rm44"}),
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
            reads[label] = {"file_mb": path.stat().st_size / 1e6, "rows": table}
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
        back = np.loadtxt(out_quaderr, delimiter=",", skiprows=1, max_rows=1000)
        table["quaderr correct writer (%.12g)"]["max_rel_text_error"] = float(
            np.max(np.abs(back[:, 0] - angle[:1000]) / np.abs(angle[:1000])))
        result["write"] = table
    if args.json:
        print(json.dumps(result, indent=2))
        return
    print(f"CSV reading, {rows} rows; medians of {repeats} interleaved rounds")
    for label, block in result["read"].items():
        print(f"  {label} ({block['file_mb']:.0f} MB)")
        for name, row in block["rows"].items():
            print(f"    {name:38s} {row['mrows_per_s']:8.2f} M rows/s  "
                  f"{row['ratio_vs_bare_pyarrow']:6.2f}x bare pyarrow")
    print("  target: quaderr >= 0.7x bare pyarrow")
    print(f"CSV writing of the corrected angle (2 columns), {rows} rows")
    for name, row in result["write"].items():
        print(f"    {name:38s} {row['mrows_per_s']:8.2f} M rows/s  "
              f"{row['ratio_vs_bare_pyarrow']:6.2f}x pyarrow.write_csv")


if __name__ == "__main__":
    main()
