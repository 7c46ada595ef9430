"""The explorer's server work per change, beside a brute-force recomputation.

Per change the page needs the spectrum, the metrics, the error on 2048 points and the
attribution (plus the winding class and the paper match, included in quaderr's time).  A
"change" is one slider step: one field of a random distortion with K input harmonics moves.

quaderr: :func:`quaderr.explore.compute` (exact spectrum and metrics, exact error on the grid,
attribution with the exact model).  Baseline: what a competent user writes without the theory,
on the same 2048 points: the signals, ``np.arctan2``, an FFT for the spectrum, metrics from the
samples, and the attribution by atan2 of each cause alone.  Both are timed the same way
(``time.perf_counter`` around the call, median over the changes); the accuracy of each is
printed against the exact model (for quaderr: the grid error against atan2 of the signals).

Run: ``python benchmarks/bench_explore.py [--changes 40] [--json]``.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import platform
import statistics
import time
from typing import Any

import numpy as np

from quaderr import Distortion, error_metrics, error_spectrum
from quaderr.explore import compute

N_POINTS = 2048
N_HARMONICS = 16
TARGET_MS = 50.0
THETA = 2 * np.pi * np.arange(N_POINTS) / N_POINTS
DEG = 180 / math.pi


def random_distortion(rng: np.random.Generator, n_input: int) -> Distortion:
    """Small random offsets, mismatch, phases, common signals and ``n_input`` harmonics."""
    cos_h: dict[int, tuple[float, float]] = {}
    sin_h: dict[int, tuple[float, float]] = {}
    for i in range(n_input):
        target = cos_h if i % 2 == 0 else sin_h
        target[2 + i // 2] = (float(rng.uniform(0.001, 0.02)), float(rng.uniform(-np.pi, np.pi)))
    return Distortion(
        cos_offset=float(rng.normal(0, 0.05)), sin_offset=float(rng.normal(0, 0.05)),
        cos_amplitude=1.0, sin_amplitude=float(rng.uniform(0.9, 1.1)),
        cos_phase=float(rng.normal(0, 0.02)), sin_phase=float(rng.normal(0, 0.02)),
        common_cos=float(rng.normal(0, 0.01)), common_sin=float(rng.normal(0, 0.01)),
        cos_harmonics=cos_h, sin_harmonics=sin_h,
    )


def changes(rng: np.random.Generator, n_input: int, count: int,
            outside: bool = False) -> list[Distortion]:
    """A drag: one scalar field moves by a small step per change."""
    d = random_distortion(rng, n_input)
    if outside:  # origin outside the curve: the error jumps by 360 deg
        d = d.replace(cos_offset=1.3)
    out = []
    for step in range(count):
        d = d.replace(sin_amplitude=float(d.sin_amplitude) + 0.002 * (1 if step % 20 < 10 else -1))
        out.append(d)
    return out


def wrap(x: np.ndarray) -> np.ndarray:
    return np.angle(np.exp(1j * x))


def brute_error(d: Distortion) -> np.ndarray:
    sin, cos = d.signals(THETA)
    return wrap(np.arctan2(sin, cos) - THETA)


def brute_causes(d: Distortion) -> list[Distortion]:
    mean = 0.5 * (float(d.cos_amplitude) + float(d.sin_amplitude))
    ideal = Distortion(cos_amplitude=mean, sin_amplitude=mean)
    out = [ideal.replace(cos_offset=d.cos_offset, sin_offset=d.sin_offset),
           Distortion(cos_amplitude=d.cos_amplitude, sin_amplitude=d.sin_amplitude),
           ideal.replace(cos_phase=d.cos_phase, sin_phase=d.sin_phase),
           ideal.replace(common_cos=d.common_cos, common_sin=d.common_sin)]
    out += [ideal.replace(cos_harmonics={k: t}) for k, t in d.cos_harmonics.items()]
    out += [ideal.replace(sin_harmonics={k: t}) for k, t in d.sin_harmonics.items()]
    return out


def brute_force(d: Distortion) -> dict[str, object]:
    """The page's numbers from samples only: atan2, FFT, sample metrics, per-cause atan2."""
    eps = brute_error(d)
    x = np.fft.rfft(eps) / N_POINTS
    amplitude = np.abs(2j * x[1:N_HARMONICS + 1])
    total = eps - eps.mean()
    power = float(np.mean(total * total))
    shares = [float(np.mean((e - e.mean()) * total)) / power
              for e in (brute_error(c) for c in brute_causes(d))]
    return {"error": eps, "amplitude": amplitude, "dc": float(eps.mean()),
            "peak": float(np.max(np.abs(eps))), "peak_to_peak": float(np.ptp(eps)),
            "rms": float(np.sqrt(np.mean(eps * eps))), "shares": shares}


def timed(fn: object, items: list[Distortion]) -> tuple[float, list[object]]:
    times, results = [], []
    for d in items:
        start = time.perf_counter()
        results.append(fn(d))  # type: ignore[operator]
        times.append(time.perf_counter() - start)
    return statistics.median(times) * 1e3, results


def readme_rows(data: dict[str, Any]) -> list[dict[str, str]]:
    """The README table's row, formatted from the figures just measured."""
    rows = data["rows"]

    def span(values: list[float], fmt: str) -> str:
        low, high = f"{min(values):{fmt}}", f"{max(values):{fmt}}"
        return low if low == high else f"{low}-{high}"

    def ms(pick: list[dict[str, Any]]) -> str:
        return span([r["quaderr_ms"] for r in pick], ".0f")

    plain = [r for r in rows if r["input_harmonics"] == 0]
    inside = [r for r in rows if r["input_harmonics"] > 0 and not r["origin_outside"]]
    outside = [r for r in rows if r["origin_outside"]]
    under = sum(r["under_target"] for r in rows)
    return [{
        "what": f"explorer work per change ({data['points']} points, spectrum, metrics, "
                f"attribution; median of {data['changes']} changes)",
        "quaderr": f"{ms(plain)} ms without input harmonics, {ms(inside)} ms with 2-10 "
                   f"(origin inside), {ms(outside)} ms with 2-10 and the origin outside; "
                   f"{under} of {len(rows)} settings under {data['target_ms']:.0f} ms; grid "
                   f"error {max(r['quaderr_grid_vs_atan2_deg'] for r in rows):.0e} deg",
        "baseline": f"brute force on the same points (atan2, FFT, sample metrics): "
                    f"{span([1 / r['ratio'] for r in rows], '.0f')}x faster, peak off by up to "
                    f"{max(r['brute_peak_error_deg'] for r in rows):.2g} deg, spectrum by "
                    f"{max(r['brute_spectrum_error_deg'] for r in rows):.0e} deg",
    }]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--changes", type=int, default=40)
    parser.add_argument("--json", action="store_true")
    args = parser.parse_args()
    rng = np.random.default_rng(20261215)
    load_start = os.getloadavg()[0]
    rows = []
    for n_input, outside in ((0, False), (2, False), (5, False), (10, False), (2, True),
                             (10, True)):
        items = changes(rng, n_input, args.changes, outside)
        compute(items[0])  # warm-up (first call imports and caches)
        brute_force(items[0])
        q_ms, snaps = timed(compute, items)
        b_ms, brutes = timed(brute_force, items)
        grid = max(float(np.max(np.abs(wrap(s.error - brute_error(s.distortion))))) for s in snaps)
        peak_gap = rms_gap = spec_gap = 0.0
        for d, b in zip(items, brutes, strict=True):
            m = error_metrics(d)
            spec = error_spectrum(d, N_HARMONICS)
            peak_gap = max(peak_gap, abs(b["peak"] - float(m.peak)))  # type: ignore[operator]
            rms_gap = max(rms_gap, abs(b["rms"] - float(m.rms)))  # type: ignore[operator]
            spec_gap = max(spec_gap, float(np.max(np.abs(b["amplitude"] - spec.amplitude))))
        rows.append({"input_harmonics": n_input, "origin_outside": outside, "quaderr_ms": q_ms,
                     "brute_force_ms": b_ms,
                     "ratio": b_ms / q_ms, "quaderr_grid_vs_atan2_deg": grid * DEG,
                     "brute_peak_error_deg": peak_gap * DEG, "brute_rms_error_deg": rms_gap * DEG,
                     "brute_spectrum_error_deg": spec_gap * DEG,
                     "under_target": q_ms < TARGET_MS})
    if args.json:
        data: dict[str, Any] = {
            "benchmark": "bench_explore.py",
            "date": time.strftime("%Y-%m-%d %H:%M UTC", time.gmtime()),
            "machine": {"platform": platform.platform(), "cpus": os.cpu_count(),
                        "numpy": np.__version__, "load_1min_start": load_start,
                        "load_1min_end": os.getloadavg()[0]},
            "changes": args.changes, "points": N_POINTS, "harmonics": N_HARMONICS,
            "target_ms": TARGET_MS, "rows": rows,
        }
        data["readme_rows"] = readme_rows(data)
        print(json.dumps(data, indent=2))
        return
    print(f"server work per change, median of {args.changes} changes, {N_POINTS} points, "
          f"{N_HARMONICS} error harmonics (target < {TARGET_MS:.0f} ms)")
    print(f"{'K':>3} {'class':>5} {'quaderr ms':>11} {'brute ms':>9} {'brute/q':>8} "
          f"{'q grid err':>11} "
          f"{'bf peak err':>12} {'bf rms err':>11} {'bf C_n err':>11}")
    for r in rows:
        print(f"{r['input_harmonics']:>3} {'m=1' if r['origin_outside'] else 'm=0':>5} "
              f"{r['quaderr_ms']:>11.2f} {r['brute_force_ms']:>9.2f} "
              f"{r['ratio']:>8.2f} {r['quaderr_grid_vs_atan2_deg']:>11.1e} "
              f"{r['brute_peak_error_deg']:>12.1e} {r['brute_rms_error_deg']:>11.1e} "
              f"{r['brute_spectrum_error_deg']:>11.1e}")
    print("errors in deg: quaderr's grid error against atan2 of the signals; the brute force's "
          "peak, rms and C_n against the exact metrics and spectrum")


if __name__ == "__main__":
    main()
