"""Time as the reference on the 24 RM44 recordings, against the reference-based calibration.

Each file is one turn at roughly constant speed with a reference encoder.  The time-based
calibration (:func:`quaderr.sensor.time_reference.fit_time_reference`, constant speed and
cubic angle) never sees the reference; the reference is used only to measure the corrected
angle's error (rms, direction and zero removed).  Run:
``PYTHONPATH=src python benchmarks/validate_time_reference_rm44.py``.
"""

from __future__ import annotations

import math
import warnings
from pathlib import Path

import numpy as np

from quaderr._warnings import QuaderrWarning
from quaderr.sensor import read_recording
from quaderr.sensor.calibration import Calibration
from quaderr.sensor.time_reference import fit_time_reference

DATA = Path(__file__).resolve().parent.parent / "tests" / "data" / "rm44"


def _rms(psi: np.ndarray, ref: np.ndarray) -> float:
    best = math.inf
    for sign in (1, -1):
        e = np.unwrap(psi - sign * ref)
        best = min(best, float(np.sqrt(np.mean((e - e.mean()) ** 2))))
    return math.degrees(best)


def main() -> None:
    print("| file | motor vs linear (deg) | raw atan2 | reference-based | time, linear | "
          "separation | time, cubic | separation |")
    print("|---|---|---|---|---|---|---|---|")
    rows = []
    for path in sorted(DATA.glob("*.csv")):
        rec = read_recording(path, preset="rm44")
        ref = np.unwrap(rec.reference)
        motor = math.degrees(float(np.std(ref - np.polyval(np.polyfit(rec.time, ref, 1),
                                                             rec.time))))
        raw = _rms(np.arctan2(rec.sin, rec.cos), ref)
        referenced = _rms(Calibration.fit(rec).correct(rec.sin, rec.cos), ref)
        row = [motor, raw, referenced]
        for order in (1, 3):
            with warnings.catch_warnings():
                warnings.simplefilter("ignore", QuaderrWarning)
                fit = fit_time_reference(rec.sin, rec.cos, rec.time, order=order)
                cal = fit.calibration(rec.sin, rec.cos)
            row += [_rms(cal.correct(rec.sin, rec.cos), ref), fit.min_separation]
        rows.append(row)
        print(f"| {path.name} | " + " | ".join(f"{v:.3f}" for v in row) + " |")
    mean = np.mean(np.asarray(rows), axis=0)
    print("| mean | " + " | ".join(f"{v:.3f}" for v in mean) + " |")


if __name__ == "__main__":
    main()
