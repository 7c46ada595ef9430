"""The correction kernel of a fitted signal model: the affine frame and the table, applied.

:class:`Inverse` holds the frame and the table of a :class:`~quaderr.sensor.calibration.Calibration`
(built by :meth:`Inverse.build` from the construction in :mod:`~quaderr.sensor.inverse_build`,
whose names this module re-exports) and applies them to samples chunk by chunk
(:meth:`Inverse.apply`), or in one compiled pass when the optional numba kernels are chosen
(:func:`quaderr.model._kernels.compiled`; the kernels ``correct_ellipse`` / ``correct_table``
live in :mod:`quaderr.model._numba_kernels`).  Imports only numpy and scipy (and the package's
own model).
"""

from __future__ import annotations

import math
import warnings
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.linalg.blas import drotm

from quaderr._errors import InputError
from quaderr._warnings import QuaderrWarning
from quaderr.model._kernels import compiled
from quaderr.model.distortion import Distortion
from quaderr.sensor.inverse_build import (
    DEFAULT_TABLE_TOLERANCE,
    MAX_TABLE_TOLERANCE,
    TWO_PI,
    Forward,
    Frame,
    Table,
    build_frame,
    build_table,
    check_finite,
    check_monotone,
    check_table_size,
    check_tolerance,
    forward_grid,
    make_table,
    rotated_frame,
    seam_error,
    table_lookup,
)

__all__ = [
    "CHUNK",
    "DEFAULT_TABLE_TOLERANCE",
    "MAX_TABLE_TOLERANCE",
    "TWO_PI",
    "Forward",
    "Frame",
    "Inverse",
    "Table",
    "build_frame",
    "build_table",
    "check_finite",
    "check_monotone",
    "check_table_size",
    "check_tolerance",
    "forward_grid",
    "make_table",
    "rotated_frame",
    "seam_error",
    "table_lookup",
]

FloatArray = NDArray[np.float64]

#: Samples per chunk in :meth:`Inverse.apply`: 2^14 float64 = 128 KiB per buffer.
CHUNK = 1 << 14
#: The compiled kernel of :meth:`Inverse.apply` (numba, optional; :mod:`quaderr.model._kernels`).
_COMPILED = "quaderr.model._numba_kernels"
#: Above this gain of the correction on angle noise, warn.
_HIGH_GAIN = 4.0


@dataclass(frozen=True, eq=False)
class Inverse:
    """The correction kernel: the affine frame, and the table of the harmonic model (or None)."""

    frame: Frame
    table: Table | None

    def __post_init__(self) -> None:
        # BLAS drotm with flag -1 applies the full matrix [[h11, h12], [h21, h22]].
        object.__setattr__(self, "_drotm", np.array([-1.0, *self.frame.matrix]))
        frame = self.frame
        affine = np.array([frame.cos_offset, frame.sin_offset, *frame.matrix])
        object.__setattr__(self, "_affine", affine)
        if self.table is not None:  # (G_0, H_0, G_1, H_1, ...) for the compiled kernel
            pairs = np.stack([self.table.slope, self.table.intercept], axis=1).ravel()
            object.__setattr__(self, "_pairs", pairs)

    @classmethod
    def build(
        cls,
        d: Distortion,
        direction: int,
        reference_offset: float,
        *,
        harmonic: bool,
        size: int | None,
        tolerance: float,
    ) -> Inverse:
        """The inverse of ``d`` in the output frame ``psi = direction * (theta - offset)``.

        The harmonic model rotates the atan2 frame so that its seam ``phi = +-pi`` maps onto
        ``psi = +-pi``, checks that the corrected angle winds once, builds the table and warns
        (QuaderrWarning) when the correction amplifies angle noise more than 4-fold.
        """
        if not harmonic:
            return cls(build_frame(d, direction, reference_offset, 0.0), None)
        frame0 = build_frame(d, direction, reference_offset, 0.0)
        frame = rotated_frame(frame0, seam_error(frame0))
        # d phi / d psi on a grid of at least 2^12 points, 512 per harmonic (up to 2^14)
        order = (frame.laurent.size - 1) // 2
        samples = min(1 << 14, max(1 << 12, 512 * order))
        forward = forward_grid(frame, samples)
        if forward.through_origin:
            check_monotone(frame, samples)  # raises: the model passes through the origin
        min_slope = check_monotone(frame, samples, forward)
        table = make_table(frame, size, tolerance, forward)
        gain = max(table.max_gain, 1.0 / min_slope)
        if gain > _HIGH_GAIN:
            warnings.warn(
                "the harmonic correction is steep: it amplifies angle noise up to "
                f"{gain:.1f}-fold where the model's angle "
                "changes slowly",
                QuaderrWarning,
                stacklevel=4,
            )
        table.slope.setflags(write=False)
        table.intercept.setflags(write=False)
        return cls(frame, table)

    def apply(self, sin: ArrayLike, cos: ArrayLike, out: FloatArray | None) -> FloatArray:
        """Corrected angles of ``(sin, cos)`` (see :meth:`Calibration.correct`), in chunks."""
        s_arr = np.asarray(sin)
        c_arr = np.asarray(cos)
        for name, arr in (("sin", s_arr), ("cos", c_arr)):
            if arr.dtype.kind not in "iuf":
                raise TypeError(f"{name} must be real numbers, got dtype {arr.dtype}")
        if s_arr.shape != c_arr.shape:
            raise InputError(
                f"sin and cos must have the same shape, got {s_arr.shape} and {c_arr.shape}"
            )
        if out is None:
            result = np.empty(s_arr.shape, dtype=np.float64)
        else:
            if not isinstance(out, np.ndarray) or out.dtype != np.float64:
                raise TypeError("out must be a float64 numpy array")
            if out.shape != s_arr.shape:
                raise InputError(f"out must have shape {s_arr.shape}, got {out.shape}")
            result = out
        if s_arr.size == 0:
            return result
        s2 = s_arr.reshape(1, -1) if s_arr.ndim <= 1 else s_arr
        c2 = c_arr.reshape(1, -1) if c_arr.ndim <= 1 else c_arr
        o2 = result.reshape(1, -1) if result.ndim <= 1 else result
        fast = compiled(_COMPILED, s_arr.size)
        if fast is not None:
            for row in np.ndindex(s2.shape[:-1]):
                self._apply_compiled(fast, s2[row], c2[row], o2[row])
            return result
        n = s2.shape[-1]
        width = min(CHUNK, n)
        x = np.empty(width)
        y = np.empty(width)
        index = np.empty(width, dtype=np.intp) if self.table is not None else None
        for row in np.ndindex(s2.shape[:-1]):
            s_row, c_row, o_row = s2[row], c2[row], o2[row]
            for start in range(0, n, width):
                stop = min(start + width, n)
                self._apply_chunk(
                    s_row[start:stop], c_row[start:stop], o_row[start:stop], x, y, index, start
                )
        return result

    def _apply_compiled(
        self, fast: Any, s: NDArray[Any], c: NDArray[Any], o: FloatArray
    ) -> None:
        """One row by the compiled kernel: whole if float64 and contiguous, else in chunks."""
        table = self.table
        affine = self._affine  # type: ignore[attr-defined]

        def run(s_part: FloatArray, c_part: FloatArray, o_part: FloatArray) -> int:
            if table is None:
                return int(fast.correct_ellipse(s_part, c_part, affine, o_part))
            pairs = self._pairs  # type: ignore[attr-defined]
            return int(fast.correct_table(s_part, c_part, affine, pairs, o_part))

        plain = all(
            a.dtype == np.float64 and a.flags.c_contiguous for a in (s, c, o)
        )
        if plain:
            if run(s, c, o):
                _raise_non_finite(s, c, 0)
            return
        n = s.shape[0]
        width = min(CHUNK, n)
        s_buf, c_buf, o_buf = np.empty(width), np.empty(width), np.empty(width)
        for start in range(0, n, width):
            stop = min(start + width, n)
            m = stop - start
            np.copyto(s_buf[:m], s[start:stop], casting="unsafe")
            np.copyto(c_buf[:m], c[start:stop], casting="unsafe")
            if run(s_buf[:m], c_buf[:m], o_buf[:m]):
                _raise_non_finite(s[start:stop], c[start:stop], start)
            o[start:stop] = o_buf[:m]

    def _apply_chunk(
        self,
        s: NDArray[Any],
        c: NDArray[Any],
        o: FloatArray,
        x_buf: FloatArray,
        y_buf: FloatArray,
        index_buf: NDArray[np.intp] | None,
        start: int,
    ) -> None:
        frame = self.frame
        m = o.shape[0]
        x, y = x_buf[:m], y_buf[:m]
        np.subtract(c, frame.cos_offset, out=x, dtype=np.float64)
        np.subtract(s, frame.sin_offset, out=y, dtype=np.float64)
        x, y = drotm(x, y, self._drotm, overwrite_x=True, overwrite_y=True)  # type: ignore[attr-defined]
        # Any NaN or inf input makes x NaN or inf (0 * inf is NaN): one reduction detects it.
        if not math.isfinite(float(np.add.reduce(x))):
            _raise_non_finite(s, c, start)
        np.arctan2(y, x, out=o)
        table = self.table
        if table is None or index_buf is None:
            # atan2 gives -pi for y = -0 or y tiny negative with x < 0: map it to +pi.
            if np.minimum.reduce(o) <= -math.pi:
                o[o <= -math.pi] = math.pi
            return
        i = index_buf[:m]
        np.multiply(o, table.size / TWO_PI, out=x)
        np.add(x, table.size / 2.0, out=x)
        np.copyto(i, x, casting="unsafe")
        np.take(table.slope, i, out=y, mode="clip")
        np.multiply(o, y, out=o)
        np.take(table.intercept, i, out=x, mode="clip")
        np.add(o, x, out=o)


def _raise_non_finite(s: NDArray[Any], c: NDArray[Any], start: int) -> None:
    for name, arr in (("sin", s), ("cos", c)):
        bad = np.flatnonzero(~np.isfinite(arr))
        if bad.size:
            raise InputError(
                f"{name} must be finite, got {arr[bad[0]]!r} at sample {start + int(bad[0])}"
            )
    raise InputError(  # pragma: no cover - finite inputs cannot overflow for sane signals
        f"sin/cos near sample {start} are too large to correct (overflow)"
    )

