"""Throughput and accuracy of Calibration.correct, side by side with its baselines, in one run.

The calibrations are fitted to the packaged RM44 recording tests/data/rm44/xs_250u.csv (ellipse
and harmonic model); the timed arrays are 10^7 samples of the fitted harmonic signal model plus
noise of the recording's size, so every method sees the same realistic data.

Methods timed on the same arrays (each allocates its output):

* bare ``np.arctan2(sin, cos)``: the baseline of the targets (no correction at all);
* numpy one-liner ellipse correction: the same affine map written as a plain expression
  (N-sized temporaries), then ``np.arctan2``;
* ``Calibration.correct`` with the ellipse model (target >= 0.9x of bare arctan2);
* one-liner ellipse + ``np.interp`` on the same correction table (a common peer approach);
* ``Calibration.correct`` with the harmonic model (target >= 0.8x of bare arctan2).

Accuracy: the maximum error against the exact inverse on noise-free model samples, and the
peak extra memory of each call beyond its output (tracemalloc).  The methods are timed in
interleaved rounds (each once per round); times are medians over rounds and each ratio is the
median of its per-round ratios, so it compares figures of this run only.

Usage: python benchmarks/bench_correct.py [--json] [--quick]
"""

from __future__ import annotations

import argparse
import json
import math
import time
import tracemalloc
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

from quaderr.sensor.calibration import Calibration
from quaderr.sensor.recording import read_recording

DATA = Path(__file__).resolve().parents[1] / "tests" / "data" / "rm44" / "xs_250u.csv"
TARGETS = {"Calibration.correct (ellipse)": 0.9, "Calibration.correct (harmonic)": 0.8}


def peak_extra_bytes(fn: Callable[[], np.ndarray]) -> int:
    tracemalloc.start()
    try:
        out = fn()
        _, peak = tracemalloc.get_traced_memory()
    finally:
        tracemalloc.stop()
    return int(peak - out.nbytes)


def one_liner_ellipse(cal: Calibration) -> Callable[[np.ndarray, np.ndarray], np.ndarray]:
    a0, b0, h11, h21, h12, h22 = cal.affine

    def run(s: np.ndarray, c: np.ndarray) -> np.ndarray:
        x = c - a0
        y = s - b0
        return np.arctan2(h21 * x + h22 * y, h11 * x + h12 * y)

    return run


def interp_peer(cal: Calibration) -> Callable[[np.ndarray, np.ndarray], np.ndarray]:
    """Ellipse one-liner, then np.interp on the calibration's own table nodes."""
    table = cal.table()
    assert table is not None
    assert cal.table_size is not None
    slope, intercept = table
    size = cal.table_size
    nodes = -math.pi + 2 * math.pi * np.arange(size + 1) / size
    values = slope * nodes + intercept  # psi at the nodes
    values[-1] = slope[-2] * nodes[-1] + intercept[-2]
    ellipse = one_liner_ellipse(cal)

    def run(s: np.ndarray, c: np.ndarray) -> np.ndarray:
        return np.interp(ellipse(s, c), nodes, values)

    return run


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--json", action="store_true", help="print JSON instead of a table")
    parser.add_argument("--quick", action="store_true", help="10^6 samples, fewer repeats")
    args = parser.parse_args()
    n = 1_000_000 if args.quick else 10_000_000
    repeats = 5 if args.quick else 9

    recording = read_recording(DATA, preset="rm44")
    harmonic = Calibration.fit(recording, model="harmonic")
    ellipse = Calibration.fit(recording, model="ellipse")
    noise = float(harmonic.info["noise_rms"])

    rng = np.random.default_rng(2024)
    theta = rng.uniform(-math.pi, math.pi, n)
    s, c = harmonic.distortion.signals(theta)
    sin = s + noise * rng.standard_normal(n)
    cos = c + noise * rng.standard_normal(n)
    # Exact truth for accuracy: noise-free model samples and their known angle.
    theta_exact = np.linspace(-math.pi, math.pi, 200_001)
    s_exact, c_exact = harmonic.distortion.signals(theta_exact)
    psi_exact = harmonic.direction * (theta_exact - harmonic.reference_offset)
    ellipse_exact = Calibration.from_distortion(
        harmonic.distortion.replace(cos_harmonics={}, sin_harmonics={}),
        direction=harmonic.direction,
        reference_offset=harmonic.reference_offset,
    )
    s_ell, c_ell = ellipse_exact.distortion.signals(theta_exact)

    one_liner = one_liner_ellipse(ellipse)
    interp = interp_peer(harmonic)
    cases: dict[str, tuple[Callable[[], np.ndarray], Callable[[], float] | None]] = {
        "bare np.arctan2": (lambda: np.arctan2(sin, cos), None),
        "numpy one-liner ellipse": (
            lambda: one_liner(sin, cos),
            lambda: _max_err(one_liner_ellipse(ellipse_exact)(s_ell, c_ell), psi_exact),
        ),
        "Calibration.correct (ellipse)": (
            lambda: ellipse.correct(sin, cos),
            lambda: _max_err(ellipse_exact.correct(s_ell, c_ell), psi_exact),
        ),
        "one-liner ellipse + np.interp table": (
            lambda: interp(sin, cos),
            lambda: _max_err(interp(s_exact, c_exact), psi_exact),
        ),
        "Calibration.correct (harmonic)": (
            lambda: harmonic.correct(sin, cos),
            lambda: _max_err(harmonic.correct(s_exact, c_exact), psi_exact),
        ),
    }
    # What is timed is correct: the one-liner equals the chunked ellipse correction.
    check = np.abs(
        np.angle(
            np.exp(
                1j
                * (one_liner(sin[:10000], cos[:10000]) - ellipse.correct(sin[:10000], cos[:10000]))
            )
        )
    )
    assert float(check.max()) < 1e-12
    # Interleaved rounds: every method is timed once per round, so a change of machine load
    # hits all of them alike; ratios are medians of the per-round ratios.
    for fn, _ in cases.values():
        fn()  # warm up
    times: dict[str, list[float]] = {name: [] for name in cases}
    for _ in range(repeats):
        for name, (fn, _) in cases.items():
            start = time.perf_counter()
            fn()
            times[name].append(time.perf_counter() - start)
    base = np.array(times["bare np.arctan2"])
    rows: dict[str, dict[str, Any]] = {}
    for name, (fn, accuracy) in cases.items():
        seconds = float(np.median(times[name]))
        row: dict[str, Any] = {
            "seconds": seconds,
            "msamples_per_s": n / seconds / 1e6,
            "ratio_vs_arctan2": float(np.median(base / np.array(times[name]))),
            "extra_bytes": peak_extra_bytes(fn),
            "max_error_rad": accuracy() if accuracy is not None else None,
        }
        if name in TARGETS:
            row["target"] = TARGETS[name]
            row["meets_target"] = bool(row["ratio_vs_arctan2"] >= TARGETS[name])
        rows[name] = row
    result = {
        "samples": n,
        "repeats": repeats,
        "harmonics": harmonic.harmonics,
        "table_size": harmonic.table_size,
        "table_error_rad": harmonic.table_error,
        "rows": rows,
    }
    if args.json:
        print(json.dumps(result, indent=2))
        return
    print(
        f"Calibration.correct on {n:.0e} samples (RM44 xs_250u fit: K = {harmonic.harmonics}, "
        f"table {harmonic.table_size} cells, stated table error {harmonic.table_error:.2g} rad); "
        f"medians of {repeats} interleaved rounds"
    )
    print(
        f"{'method':38s} {'Msamples/s':>10s} {'x arctan2':>9s} {'target':>7s} "
        f"{'extra MB':>9s} {'max err [rad]':>14s}"
    )
    for name, row in rows.items():
        target = (
            f"{'>=' + str(row['target']):>5s} {'ok' if row['meets_target'] else 'MISS'}"
            if "target" in row
            else ""
        )
        err = "" if row["max_error_rad"] is None else f"{row['max_error_rad']:.2e}"
        print(
            f"{name:38s} {row['msamples_per_s']:10.1f} {row['ratio_vs_arctan2']:9.2f} "
            f"{target:>7s} {row['extra_bytes'] / 1e6:9.2f} {err:>14s}"
        )
    print("max err: against the exact inverse on noise-free model samples (ellipse rows: on")
    print("the fundamental model, which is all they invert); extra MB: peak beyond the output.")


def _max_err(psi: np.ndarray, truth: np.ndarray) -> float:
    return float(np.max(np.abs((psi - truth + math.pi) % (2 * math.pi) - math.pi)))


if __name__ == "__main__":
    main()
