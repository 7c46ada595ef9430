"""export_c: the generated header compiles with the system's cc and matches Python to a few ulp."""

from __future__ import annotations

import math
import os
import shutil
import subprocess
from pathlib import Path

import numpy as np
import pytest

from quaderr import Distortion
from quaderr.sensor.calibration import Calibration
from quaderr.sensor.export_c import export_c
from quaderr.sensor.recording import read_recording

DATA = Path(__file__).parent / "data" / "rm44"
CC = shutil.which("cc")
# CI runs on a machine with cc: there a missing compiler is a failure, not a skip.
if CC is None and os.environ.get("CI"):
    raise RuntimeError("CI needs a C compiler `cc` on PATH for the export_c tests")
needs_cc = pytest.mark.skipif(CC is None, reason="no C compiler `cc` on PATH")

DRIVER = r"""
#include <stdio.h>
#include "{header}"

int main(void)
{{
    double s, c;
    while (scanf("%lf %lf", &s, &c) == 2) {{
        printf("%.17g\n", {prefix}_correct(s, c));
    }}
    return 0;
}}
"""


def _run_c(
    tmp_path: Path, header: str, prefix: str, sin: np.ndarray, cos: np.ndarray
) -> np.ndarray:
    assert CC is not None
    (tmp_path / "calibration.h").write_text(header)
    (tmp_path / "driver.c").write_text(DRIVER.format(header="calibration.h", prefix=prefix))
    exe = tmp_path / "driver"
    subprocess.run(
        [
            CC,
            "-O2",
            "-std=c99",
            "-Wall",
            "-Wextra",
            "-pedantic",
            "-Werror",
            "-o",
            str(exe),
            str(tmp_path / "driver.c"),
            "-lm",
        ],
        check=True,
        capture_output=True,
        text=True,
        timeout=120,
    )
    # repr() of a float round-trips exactly through scanf("%lf").
    lines = "\n".join(f"{float(s)!r} {float(c)!r}" for s, c in zip(sin, cos, strict=True))
    result = subprocess.run(
        [str(exe)], input=lines, check=True, capture_output=True, text=True, timeout=120
    )
    return np.array(result.stdout.split(), dtype=np.float64)


#: Largest C - Python difference accepted, in units in the last place of pi (4.4e-16 rad).
MAX_ULPS = 4


def _compare(c_out: np.ndarray, py_out: np.ndarray) -> None:
    assert c_out.shape == py_out.shape
    # The same operations in the same order: only the last bits of atan2 (libm against numpy)
    # and of the 2x2 map (BLAS drotm may fuse multiply-adds) may differ; a difference moves
    # the output by a few ulp, or, where it moves phi across a cell edge, by the table's
    # continuity error, which the seam nudge keeps at a few ulp too.  Anything else -- a
    # different cell index (rounding instead of truncation), a coefficient not round-tripped
    # -- moves it by up to the table error (1e-8 .. 1e-7 rad), millions of ulp.
    diff = np.abs(c_out - py_out)
    assert np.max(diff) <= MAX_ULPS * np.spacing(math.pi), (
        f"C and Python differ by {np.max(diff) / np.spacing(math.pi):.3g} ulp"
    )
    assert np.all(c_out > -math.pi)
    assert np.all(c_out <= math.pi)


@needs_cc
@pytest.mark.parametrize("model", ["ellipse", "harmonic"])
def test_header_matches_python_on_rm44_recording(tmp_path: Path, model: str) -> None:
    recording = read_recording(DATA / "xs_250u.csv", preset="rm44")
    cal = Calibration.fit(recording, model=model)
    # The recording itself plus exact model samples through the seam at +-pi.
    theta = np.linspace(-4.0, 4.0, 3001)
    s_model, c_model = cal.distortion.signals(theta)
    sin = np.concatenate([recording.sin, s_model])
    cos = np.concatenate([recording.cos, c_model])
    _compare(_run_c(tmp_path, export_c(cal), "quaderr", sin, cos), cal.correct(sin, cos))


@needs_cc
def test_header_with_prefix_and_reversed_frame(tmp_path: Path) -> None:
    d = Distortion(
        cos_offset=0.02,
        sin_amplitude=0.97,
        sin_phase=0.01,
        cos_harmonics={2: (0.01, 0.5)},
        sin_harmonics={5: (0.004, -2.0)},
    )
    cal = Calibration.from_distortion(d, direction=-1, reference_offset=1.0)
    header = export_c(cal, prefix="axis2")
    assert "axis2_correct" in header
    assert "AXIS2_CALIBRATION_H" in header
    assert f"{cal.table_size} cells" in header
    rng = np.random.default_rng(1)
    theta = rng.uniform(-math.pi, math.pi, 4000)
    sin, cos = d.signals(theta)
    sin = sin + 1e-3 * rng.standard_normal(theta.size)
    _compare(_run_c(tmp_path, header, "axis2", sin, cos), cal.correct(sin, cos))


def test_export_c_rejects_bad_arguments() -> None:
    cal = Calibration.from_distortion(Distortion())
    with pytest.raises(ValueError, match="prefix must be a C identifier"):
        export_c(cal, prefix="2bad")
    with pytest.raises(TypeError, match="must be a Calibration"):
        export_c("cal")  # type: ignore[arg-type]


def test_header_states_the_table_and_round_trips_every_number() -> None:
    d = Distortion(cos_harmonics={3: (0.01, 0.2)})
    cal = Calibration.from_distortion(d)
    header = export_c(cal)
    table = cal.table()
    assert table is not None
    slope_text = header.split("quaderr_slope[QUADERR_TABLE_SIZE + 1] = {")[1].split("};")[0]
    values = np.array([float(v) for v in slope_text.replace("\n", " ").split(",") if v.strip()])
    np.testing.assert_array_equal(values, table[0])  # 17 digits: exact
    assert f"{cal.table_error:.3g} rad" in header
