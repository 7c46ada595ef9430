"""Throughput of the periodic and windowed corrections against the static one, same run.

One synthetic recording (``--samples`` samples, K = 3 harmonic model with a reference, noise
1e-3) is corrected, interleaved and repeated (median of ``--repeats``), by

* ``Calibration.correct`` (static harmonic model: affine map, atan2, lookup table), the
  baseline;
* ``PeriodicCalibration.correct`` (N = 16 periods per turn, per-turn mode: the static kernel
  on the electrical angle, the period count, the mechanical Fourier series of 66 orders);
* ``WindowedCalibration.correct`` (10 windows, harmonic model: the interpolated Laurent
  coefficients and an exact Newton inverse per sample).

Printed: samples per second of each, their ratios to the static one, the accuracy of each
against the reference (rms, mean removed), and ``uptime``'s load.

Usage: OPENBLAS_NUM_THREADS=1 python benchmarks/bench_calibration_kinds.py [--samples N]
       [--repeats R]
"""

from __future__ import annotations

import argparse
import os
import statistics
import time

import numpy as np

from quaderr import Distortion
from quaderr.sensor import Calibration, PeriodicCalibration, fit_windows


def _rms(angle: np.ndarray, reference: np.ndarray) -> float:
    e = np.angle(np.exp(1j * (angle - reference)))
    return float(np.sqrt(np.mean((e - e.mean()) ** 2)))


def main() -> None:
    """Run the benchmark and print the table."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--samples", type=int, default=1_000_000)
    parser.add_argument("--repeats", type=int, default=5)
    args = parser.parse_args()
    n = args.samples
    rng = np.random.default_rng(0)
    truth = Distortion(cos_offset=0.02, sin_amplitude=1.04, sin_phase=0.02,
                       cos_harmonics={3: (0.01, 0.3)})
    ref = np.linspace(0, 2 * np.pi * 4, n, endpoint=False)
    s, c = truth.signals(16 * ref)
    s, c = s + 1e-3 * rng.standard_normal(n), c + 1e-3 * rng.standard_normal(n)
    static = Calibration.fit(s, c, 16 * ref, harmonics=3)
    periodic = PeriodicCalibration.fit(s, c, ref, periods_per_turn=16, mode="turn",
                                       harmonics=3)
    fits = fit_windows(s, c, periods_per_window=6, reference=16 * ref,
                       harmonics=3)
    windowed = fits.calibration
    position = np.arange(n, dtype=np.float64)
    runs = {
        "static Calibration.correct": lambda: static.correct(s, c),
        "PeriodicCalibration.correct (N=16, per turn)": lambda: periodic.correct(
            s, c, reference=ref),
        f"WindowedCalibration.correct ({windowed.n_windows} windows)": lambda: windowed.correct(
            s, c, position),
    }
    truth_angle = {"static Calibration.correct": 16 * ref}
    times: dict[str, list[float]] = {name: [] for name in runs}
    outputs = {}
    for _ in range(args.repeats):
        for name, run in runs.items():
            start = time.perf_counter()
            outputs[name] = run()
            times[name].append(time.perf_counter() - start)
    base = statistics.median(times["static Calibration.correct"])
    print(f"{n} samples, median of {args.repeats}; load {os.getloadavg()[0]:.2f}")
    for name in runs:
        t = statistics.median(times[name])
        target = truth_angle.get(name, 16 * ref if "Windowed" in name else ref)
        print(f"{name:48s} {n / t / 1e6:7.2f} M samples/s  {t / base:5.2f}x the static time"
              f"  rms vs reference {_rms(outputs[name], target):.3g} rad")


if __name__ == "__main__":
    main()
