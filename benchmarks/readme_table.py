"""Write the README's benchmark table from the benchmarks' ``--json`` output (never typed in).

Each benchmark script that supports ``--json`` prints one JSON object; this script collects
the objects of whichever benchmarks have one and rewrites the table between the markers
``<!-- benchmark-table:begin -->`` and ``<!-- benchmark-table:end -->`` in README.md.

The contract with a benchmark: its JSON object holds ``"readme_rows"``, a list of
``{"what": ..., "quaderr": ..., "baseline": ...}`` strings formatted from the figures it has
just measured (so the README quotes a run, with accuracy beside time), plus ``"benchmark"``
(the script's name), ``"date"`` and ``"machine"``.  For a benchmark that prints figures but no
rows (``bench_correct.py``) a formatter in :data:`FORMATTERS` makes the rows from its figures;
any other JSON file without ``readme_rows`` is reported and left out.

Usage::

    python benchmarks/readme_table.py --run           # run every --json benchmark, then write
    python benchmarks/readme_table.py                 # use benchmarks/results/*.json as they are
    python benchmarks/readme_table.py a.json b.json   # use these files
    python benchmarks/readme_table.py --check         # exit 1 if README.md is not up to date

``--run`` runs each entry of :data:`RUNS` (script and options) whose ``--help`` offers
``--json`` and stores its output as ``benchmarks/results/<stem>.json``.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
from pathlib import Path
from typing import Any

from quaderr._atomic import atomic_write_text

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent
RESULTS = HERE / "results"
BEGIN = "<!-- benchmark-table:begin -->"
END = "<!-- benchmark-table:end -->"
#: Thread variables set for ``--run`` (``--blas-threads``): on a shared machine an
#: oversubscribed threaded BLAS spins and makes BLAS-heavy calls 10-20x slower at random.
THREAD_VARIABLES = ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS")
#: What ``--run`` runs, in table order: (script, its options, the stem of its results file).
#: ``benchmarks/results/<stem>.json`` of every stored result is made by one of these.
RUNS: tuple[tuple[str, tuple[str, ...], str], ...] = (
    ("run.py", (), "run"),
    ("bench_ellipse.py", (), "bench_ellipse"),
    ("bench_correct.py", (), "bench_correct"),
    ("bench_large_recording.py", (), "bench_large_recording"),
    ("bench_large_recording.py", ("--format", "parquet"), "bench_large_recording_parquet"),
    ("bench_csv.py", (), "bench_csv"),
    ("bench_unit.py", (), "bench_unit"),
    ("bench_fleet.py", (), "bench_fleet"),
    ("bench_budget.py", (), "bench_budget"),
    ("bench_explore.py", (), "bench_explore"),
)
#: Table order (by the JSON's ``"benchmark"``); other benchmarks with a JSON file follow in
#: name order.
ORDER = tuple(dict.fromkeys(script for script, _, _ in RUNS))


def supports_json(script: Path) -> bool:
    """Whether ``script --help`` lists a ``--json`` option."""
    done = subprocess.run([sys.executable, str(script), "--help"], capture_output=True,
                          text=True, check=False)
    return done.returncode == 0 and "--json" in done.stdout


def run_benchmarks(extra: dict[str, list[str]], threads: int | None) -> list[Path]:
    """Run each benchmark of :data:`RUNS` that supports ``--json``; store its output."""
    RESULTS.mkdir(exist_ok=True)
    env = dict(os.environ)
    if threads is not None:
        env.update({name: str(threads) for name in THREAD_VARIABLES})
    written = []
    for name, options, stem in RUNS:
        script = HERE / name
        if not script.is_file() or not supports_json(script):
            print(f"readme_table: {name} has no --json option; skipped", file=sys.stderr)
            continue
        command = [sys.executable, str(script), "--json", *options, *extra.get(name, [])]
        print(f"readme_table: running {' '.join(command[1:])} ...", file=sys.stderr)
        done = subprocess.run(command, capture_output=True, text=True, check=False, env=env)
        if done.returncode != 0:
            raise SystemExit(f"readme_table: {name} failed:\n{done.stderr}")
        json.loads(done.stdout)  # refuse to store what is not JSON
        target = RESULTS / f"{stem}.json"
        atomic_write_text(target, done.stdout)
        written.append(target)
    return written


def _correct_rows(data: dict[str, Any]) -> list[dict[str, str]]:
    """Rows of ``bench_correct.py``'s JSON (which carries figures, not README rows)."""
    rows = data["rows"]
    bare = rows["bare np.arctan2"]
    out = []
    for model, peer in (("ellipse", "numpy one-liner ellipse"),
                        ("harmonic", "one-liner ellipse + np.interp table")):
        mine = rows[f"Calibration.correct ({model})"]
        other = rows[peer]
        slow = rows.get(f"Calibration.correct ({model}, numpy path)")
        kernel = data.get("kernels", "numpy")
        fallback = ("" if slow is None else
                    f"; numpy path {slow['ratio_vs_arctan2']:.2f}x, max error "
                    f"{slow['max_error_rad']:.1e} rad")
        out.append({
            "what": f"`Calibration.correct` ({model}), {data['samples']:.0e} samples".replace(
                "1e+07", "10^7"),
            "quaderr": f"{mine['msamples_per_s']:.0f} M samples/s = "
                       f"{mine['ratio_vs_arctan2']:.2f}x bare `np.arctan2` "
                       f"({bare['msamples_per_s']:.0f} M/s; {kernel}), max error "
                       f"{mine['max_error_rad']:.1e} rad{fallback}",
            "baseline": f"{peer}: {other['ratio_vs_arctan2']:.2f}x `np.arctan2`, max error "
                        f"{other['max_error_rad']:.1e} rad",
        })
    return out


#: Benchmarks whose JSON holds figures but no ``readme_rows``: how to turn them into rows.
FORMATTERS = {"bench_correct": _correct_rows}


def load(paths: list[Path]) -> list[dict[str, Any]]:
    """The JSON objects that carry README rows (or have a formatter), in table order."""
    found = []
    for path in paths:
        data = json.loads(path.read_text(encoding="utf-8"))
        if isinstance(data, dict) and "readme_rows" not in data and path.stem in FORMATTERS:
            try:
                data["readme_rows"] = FORMATTERS[path.stem](data)
            except (KeyError, TypeError, ValueError) as exc:
                print(f"readme_table: {path} is not in the expected form ({exc!r}); left out",
                      file=sys.stderr)
                continue
        if not isinstance(data, dict) or not isinstance(data.get("readme_rows"), list):
            print(f"readme_table: {path} has no 'readme_rows'; left out", file=sys.stderr)
            continue
        data.setdefault("benchmark", path.stem + ".py")
        data["_file"] = path
        found.append(data)
    rank = {name: i for i, name in enumerate(ORDER)}
    return sorted(found, key=lambda d: (rank.get(d["benchmark"], len(ORDER)), d["benchmark"]))


def table(results: list[dict[str, Any]]) -> str:
    """The Markdown block that goes between the markers."""
    lines = [
        "| what | quaderr | baseline (same run, same timing) |",
        "|---|---|---|",
    ]
    for data in results:
        for row in data["readme_rows"]:
            cells = [str(row.get(key, "")).replace("|", "\\|") for key in
                     ("what", "quaderr", "baseline")]
            lines.append("| " + " | ".join(cells) + " |")
    sources = []
    for data in results:
        machine = data.get("machine", {})
        where = f"{machine.get('cpus', '?')} CPUs" if machine else "machine not recorded"
        if machine.get("blas_threads"):
            where += f", BLAS threads {machine['blas_threads']}"
        load = machine.get("load_1min", (machine.get("load_average") or [None])[0])
        if load is not None:
            where += f", 1-min load {load:.1f}"
        rel = Path(data["_file"]).resolve()
        shown = rel.relative_to(ROOT) if rel.is_relative_to(ROOT) else rel
        sources.append(f"`{shown}` ({data.get('date', 'undated')}, {where})")
    lines += [
        "",
        "Generated by `python benchmarks/readme_table.py` from " + ", ".join(sources) + ".",
    ]
    return "\n".join(lines)


def rewrite(readme: Path, block: str) -> str:
    """README text with ``block`` between the markers (which must exist, once each)."""
    text = readme.read_text(encoding="utf-8")
    if text.count(BEGIN) != 1 or text.count(END) != 1 or text.index(BEGIN) > text.index(END):
        raise SystemExit(f"readme_table: {readme} needs one {BEGIN} ... {END} pair")
    head, rest = text.split(BEGIN)
    _, tail = rest.split(END)
    return f"{head}{BEGIN}\n{block}\n{END}{tail}"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("files", nargs="*", type=Path, help="JSON files (default: results/)")
    parser.add_argument("--run", action="store_true", help="run the --json benchmarks first")
    parser.add_argument("--quick", action="store_true",
                        help="with --run: run.py and bench_csv.py --quick")
    parser.add_argument("--blas-threads", type=int, default=1,
                        help="with --run: BLAS/OpenMP threads of every benchmark (0: leave as is)")
    parser.add_argument("--readme", type=Path, default=ROOT / "README.md")
    parser.add_argument("--check", action="store_true",
                        help="do not write; exit 1 if the README table is out of date")
    args = parser.parse_args()
    if args.run:
        paths = run_benchmarks({"run.py": ["--quick"], "bench_csv.py": ["--quick"]}
                               if args.quick else {},
                               args.blas_threads or None)
    else:
        paths = args.files or sorted(RESULTS.glob("*.json"))
    if not paths:
        raise SystemExit("readme_table: no benchmark JSON found (use --run or give files)")
    results = load(paths)
    if not results:
        raise SystemExit("readme_table: none of the JSON files has README rows")
    new = rewrite(args.readme, table(results))
    if args.check:
        same = new == args.readme.read_text(encoding="utf-8")
        print("README benchmark table is " + ("up to date" if same else "out of date"))
        raise SystemExit(0 if same else 1)
    atomic_write_text(args.readme, new)
    print(f"readme_table: wrote the table of {len(results)} benchmark(s) into {args.readme}")


if __name__ == "__main__":
    main()
