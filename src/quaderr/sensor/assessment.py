"""How well a calibration corrects: the angle error before and after, over chunks in one pass.

:func:`assess_chunks` runs the correction over a chunk source and returns a
:class:`CorrectionAssessment`; the one-pass circular statistics are in :class:`_Spread` (a
second pass only when the errors spread too widely for them to be exact).  With the compiled
kernels (the ``fast`` extra, :mod:`quaderr.model._kernels`) each chunk's sums come from one
fused pass per statistic (:func:`quaderr.model._numba_kernels.wrapped_spread`: the error, its
wrap, ``atan2`` and ``sincos``); the numpy blocks are the reference and agree to 1e-12.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from quaderr._errors import InputError
from quaderr.model import _kernels
from quaderr.sensor.chunks import ChunkSource, check_source, triple

__all__ = ["CorrectionAssessment", "assess_chunks"]

FloatArray = NDArray[np.float64]
TWO_PI = 2.0 * math.pi
#: Samples per block of the one-pass statistics (64 KiB buffers, reused).
_BLOCK = 1 << 13
_NO_SAMPLES = np.empty(0)


@dataclass(frozen=True)
class CorrectionAssessment:
    """Angle error against a reference before and after correction (radians).

    Attributes
    ----------
    n_samples : int
        Number of samples compared.
    mean_before, mean_after : float
        Circular mean of the wrapped error.
    rms_before, rms_after : float
        Rms of the wrapped error about its circular mean.
    peak_to_peak_before, peak_to_peak_after : float
        Peak-to-peak of the wrapped error about its circular mean.
    improvement : float
        ``rms_before / rms_after``.

    Notes
    -----
    ``before = wrap(direction (atan2(Sin, Cos) - reference_offset) - reference)`` is the raw
    atan2 angle in the calibration's output frame; ``after = wrap(correct(Sin, Cos) - reference)``.
    The mean is removed because a constant is indistinguishable from the reference's zero.
    """

    n_samples: int
    mean_before: float
    mean_after: float
    rms_before: float
    rms_after: float
    peak_to_peak_before: float
    peak_to_peak_after: float
    improvement: float


class _Spread:
    """Circular mean of a wrapped error, and its rms and peak-to-peak about it, over chunks.

    Notes
    -----
    One pass accumulates ``sum exp(i e)`` and, for ``c = wrap(e - m0)`` about a provisional
    centre ``m0`` (the first block's circular mean, or ``centre``), ``sum c``, ``sum c^2``,
    ``min c`` and ``max c``.  With the final mean ``m`` and ``s = wrap(m - m0)``,
    ``wrap(e - m) = c - s`` for every sample when ``min c - s >= -pi`` and
    ``max c - s < pi``; then ``mean((c - s)^2) = mean(c^2) - 2 s mean(c) + s^2`` and the
    peak-to-peak is ``max c - min c``.  Otherwise :meth:`result` returns None and a second pass
    about ``m`` (``s = 0``) is exact.  A single chunk gives ``s = 0`` at once.
    """

    def __init__(self, centre: float | None = None) -> None:
        self.centre = centre
        self.total = 0j
        self.n = 0
        self.s1 = 0.0
        self.s2 = 0.0
        self.low = math.inf
        self.high = -math.inf

    def add(self, error: FloatArray) -> None:
        """Add a chunk of errors (radians), block by block in preallocated buffers."""
        for start in range(0, error.size, _BLOCK):
            self._add_block(error[start:start + _BLOCK])

    def compiled_sums(
        self, kernels: Any, first: FloatArray, second: FloatArray, ref: FloatArray,
        offset: float, scale: float,
    ) -> tuple[float, FloatArray] | None:
        """``(centre, sums)`` of the errors ``scale (a - offset) - ref`` of a chunk, compiled.

        ``a = atan2(first, second)`` when ``second`` has the length of ``first``, else
        ``first``; ``sums`` as in :func:`quaderr.model._numba_kernels.wrapped_spread`, about
        this spread's centre (or, for the first chunk, the first block's circular mean, as on
        the numpy path).  Adds nothing (:meth:`add_sums` does); None when an error is not
        finite (the numpy path then takes the chunk).
        """
        centre = self.centre
        if centre is None:
            head = min(first.size, _BLOCK)
            probe = _empty_sums()
            if kernels.wrapped_spread(first[:head], second[:head] if second.size else second,
                                      ref[:head], offset, scale, 0.0, probe):
                return None
            centre = math.atan2(probe[1], probe[0])
        sums = _empty_sums()
        if kernels.wrapped_spread(first, second, ref, offset, scale, centre, sums):
            return None
        return centre, sums

    def add_sums(self, centre: float, sums: FloatArray, m: int) -> None:
        """Add the :meth:`compiled_sums` of ``m`` errors."""
        self.centre = centre
        self._accumulate(float(sums[0]), float(sums[1]), float(sums[2]), float(sums[3]),
                         float(sums[4]), float(sums[5]), m)

    def _buffers(self, m: int) -> tuple[FloatArray, FloatArray, FloatArray]:
        if not hasattr(self, "_buf"):
            self._buf = np.empty((3, _BLOCK))
        return self._buf[0, :m], self._buf[1, :m], self._buf[2, :m]

    def _add_block(self, error: FloatArray) -> None:
        m = error.size
        if m == 0:
            return
        centred, work, other = self._buffers(m)
        if self.centre is None:
            sin_sum, cos_sum = _exp_sums(error, work, other)
            self.centre = math.atan2(sin_sum, cos_sum)
        # wrap(e - m0) in [-pi, pi): subtract the nearest multiple of 2 pi, then +pi -> -pi
        np.subtract(error, self.centre, out=centred)
        np.multiply(centred, 1.0 / TWO_PI, out=work)
        np.rint(work, out=work)
        work *= TWO_PI
        centred -= work
        high, low = float(np.max(centred)), float(np.min(centred))
        if high >= math.pi or low < -math.pi:  # ties and rounding at +-pi
            centred[centred >= math.pi] -= TWO_PI
            centred[centred < -math.pi] += TWO_PI
            high, low = float(np.max(centred)), float(np.min(centred))
        sin_sum, cos_sum = _exp_sums(centred, work, other)
        self._accumulate(cos_sum, sin_sum, float(np.sum(centred)),
                         float(np.dot(centred, centred)), low, high, m)

    def _accumulate(self, cos_sum: float, sin_sum: float, s1: float, s2: float, low: float,
                    high: float, m: int) -> None:
        """Add the sums of ``m`` centred errors ``c`` (``cos_sum = sum cos c`` ...)."""
        assert self.centre is not None
        # sum exp(i e) = exp(i m0) sum exp(i c)
        self.total += complex(math.cos(self.centre), math.sin(self.centre)) * complex(
            cos_sum, sin_sum)
        self.s1 += s1
        self.s2 += s2
        self.low = min(self.low, low)
        self.high = max(self.high, high)
        self.n += m

    def mean(self) -> float:
        return float(np.angle(self.total / self.n))

    def result(self) -> tuple[float, float, float] | None:
        """``(mean, rms, peak_to_peak)``, or None when a second pass about the mean is needed."""
        mean = self.mean()
        shift = (mean - (self.centre or 0.0) + math.pi) % TWO_PI - math.pi
        if not (self.low - shift >= -math.pi and self.high - shift < math.pi):
            return None
        square = self.s2 / self.n - 2.0 * shift * self.s1 / self.n + shift * shift
        return mean, math.sqrt(max(square, 0.0)), self.high - self.low


def _empty_sums() -> FloatArray:
    """``(sum cos c, sum sin c, sum c, sum c^2, min c, max c)`` of no samples."""
    return np.array([0.0, 0.0, 0.0, 0.0, math.inf, -math.inf])


def _exp_sums(angle: FloatArray, work: FloatArray, other: FloatArray) -> tuple[float, float]:
    """``(sum sin a, sum cos a)`` from one half-angle tangent, in the buffers given.

    Notes
    -----
    With ``u = tan(a/2)`` and ``r = 1 / (1 + u^2)``: ``sin a = 2 u r`` and
    ``cos a = 2 r - 1``, so ``sum sin a = 2 u . r`` and ``sum cos a = 2 sum r - n``.
    """
    np.multiply(angle, 0.5, out=work)
    np.tan(work, out=work)
    np.multiply(work, work, out=other)
    other += 1.0
    np.divide(1.0, other, out=other)
    return 2.0 * float(np.dot(work, other)), 2.0 * float(np.sum(other)) - angle.size


def assess_chunks(
    correct: Callable[..., FloatArray],
    direction: int,
    reference_offset: float,
    make_chunks: ChunkSource,
    *,
    on_chunk: Callable[[Any, FloatArray], None] | None = None,
    before: Callable[[ArrayLike, ArrayLike], FloatArray] | None = None,
    reuse_output: bool = False,
) -> CorrectionAssessment:
    """The assessment of :meth:`Calibration.assess_chunks` for a correction ``correct``.

    ``before = wrap(direction (atan2(Sin, Cos) - reference_offset) - reference)``,
    ``after = wrap(correct(Sin, Cos) - reference)``; see :class:`CorrectionAssessment`.
    A callable ``before(Sin, Cos)`` replaces the raw angle of "before" (used by the kinds
    whose raw angle needs more than atan2, e.g. a period count).
    With ``reuse_output=True``, ``correct(sin, cos, out=...)`` writes into one chunk-sized
    buffer reused for every chunk (fresh chunk-sized arrays cost page faults), so
    ``on_chunk`` must use the corrected angles before it returns.
    """
    check_source(make_chunks)

    before_buf, after_buf = np.empty(_BLOCK), np.empty(_BLOCK)
    corrected_buf: list[FloatArray] = []  # one chunk-sized output, reused chunk after chunk

    def add_blocks(spreads: tuple[_Spread, _Spread], s: Any, c: Any, ref: FloatArray,
                   corrected: FloatArray, raw: FloatArray | None) -> None:
        # numpy: blocks of preallocated buffers, no chunk-sized temporaries (their page
        # faults cost as much as the arithmetic)
        s_arr, c_arr = np.asarray(s), np.asarray(c)
        for start in range(0, ref.size, _BLOCK):
            stop = min(start + _BLOCK, ref.size)
            earlier, after = before_buf[: stop - start], after_buf[: stop - start]
            if raw is not None:
                np.subtract(raw[start:stop], ref[start:stop], out=earlier)
            else:
                np.arctan2(s_arr[start:stop], c_arr[start:stop], out=earlier, dtype=np.float64)
                earlier -= reference_offset
                if direction != 1:
                    earlier *= direction
                earlier -= ref[start:stop]
            np.subtract(corrected[start:stop], ref[start:stop], out=after)
            spreads[0].add(earlier)
            spreads[1].add(after)

    def add_compiled(kernels: Any, spreads: tuple[_Spread, _Spread], s: Any, c: Any,
                     ref: FloatArray, corrected: FloatArray, raw: FloatArray | None) -> bool:
        # one compiled pass per spread over the whole chunk (the same sums, to rounding)
        if raw is not None:
            first, second, offset, scale = _float64(raw), _NO_SAMPLES, 0.0, 1.0
        else:
            first, second = _float64(s), _float64(c)
            offset, scale = float(reference_offset), float(direction)
        ref = _float64(ref)
        before_sums = spreads[0].compiled_sums(kernels, first, second, ref, offset, scale)
        after_sums = spreads[1].compiled_sums(kernels, _float64(corrected), _NO_SAMPLES, ref,
                                              0.0, 1.0)
        if before_sums is None or after_sums is None:
            return False
        spreads[0].add_sums(*before_sums, ref.size)
        spreads[1].add_sums(*after_sums, ref.size)
        return True

    def one_pass(spreads: tuple[_Spread, _Spread], first: bool) -> None:
        for index, item in enumerate(make_chunks()):
            s, c, r = triple(item, index)
            ref = _checked_reference(s, r)
            if reuse_output:
                if not corrected_buf or corrected_buf[0].size < ref.size:
                    corrected_buf[:] = [np.empty(ref.size)]
                corrected = correct(s, c, out=corrected_buf[0][: ref.size])
            else:
                corrected = correct(s, c)
            raw = None if before is None else before(s, c)
            if first and on_chunk is not None:
                on_chunk(item, corrected)
            kernels = _kernels.compiled("quaderr.model._numba_kernels", ref.size)
            if kernels is None or not add_compiled(kernels, spreads, s, c, ref, corrected, raw):
                add_blocks(spreads, s, c, ref, corrected, raw)

    spreads = (_Spread(), _Spread())
    one_pass(spreads, True)
    if spreads[0].n == 0:
        raise InputError("make_chunks returned no samples to assess")
    results = [spread.result() for spread in spreads]
    if results[0] is None or results[1] is None:
        spreads = (_Spread(spreads[0].mean()), _Spread(spreads[1].mean()))
        one_pass(spreads, False)
        results = [spread.result() for spread in spreads]
    # on the second pass s = 0 exactly, so both results exist
    assert results[0] is not None
    assert results[1] is not None
    (mb, rb, pb), (ma, ra, pa) = results[0], results[1]
    return CorrectionAssessment(
        n_samples=spreads[0].n,
        mean_before=mb,
        mean_after=ma,
        rms_before=rb,
        rms_after=ra,
        peak_to_peak_before=pb,
        peak_to_peak_after=pa,
        improvement=rb / ra if ra > 0 else math.inf,
    )


def _float64(values: Any) -> FloatArray:
    """``values`` as a contiguous float64 array (no copy when it is one already)."""
    return np.ascontiguousarray(values, dtype=np.float64)


def _checked_reference(sin: Any, reference: Any) -> FloatArray:
    if reference is None:
        raise InputError("reference must be an array of angles, got None")
    ref = np.asarray(reference)
    if ref.dtype.kind not in "iuf":
        raise TypeError(f"reference must be real numbers, got dtype {ref.dtype}")
    ref = ref.astype(np.float64, copy=False)
    shape = np.shape(sin)
    if ref.shape != shape:
        raise InputError(f"reference must have the shape of sin {shape}, got {ref.shape}")
    # a finite sum proves every value finite; only otherwise look elementwise
    if not math.isfinite(float(np.add.reduce(ref, axis=None))) and not np.all(np.isfinite(ref)):
        raise InputError("reference must be finite")
    return ref

