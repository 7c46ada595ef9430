"""Calibration of a sensor with many signal periods per turn: per period, or per turn.

With ``N`` periods per mechanical turn the signals follow the electrical angle
``theta_e = N theta_m``.  A :class:`PeriodicCalibration` holds

* the *electrical* (per-period) calibration, a :class:`~quaderr.sensor.calibration.Calibration`
  fitted against ``N`` times the reference, whose output ``psi_e`` is the electrical angle in
  the reference's frame, wrapped;
* in ``"turn"`` mode, the *mechanical* correction ``e(m)``: a Fourier series of the mechanical
  angle (orders ``1..M``) of the error left per turn, which holds the eccentricity (order 1)
  and the period-to-period spread.

Correcting needs the period index ``k`` of every sample (which of the ``N`` periods of the turn
it lies in).  :class:`PeriodStream` counts it by unwrapping the electrical angle from sample to
sample, with the count carried from chunk to chunk; the index of the first sample comes from
an explicit ``start_period`` or, failing that, from the reference angle of the first chunk.
Without either it raises :class:`~quaderr._errors.InputError` naming ``start_period``: the
index is never guessed.  Pure computation.
"""

from __future__ import annotations

import json
import math
import warnings
from collections.abc import Callable, Iterator, Mapping
from dataclasses import dataclass, field
from typing import Any, ClassVar, Literal

import numpy as np
from numpy.typing import ArrayLike, NDArray

from quaderr._errors import InputError
from quaderr._warnings import QuaderrWarning
from quaderr.sensor import calibration_schema as schema
from quaderr.sensor.assessment import CorrectionAssessment, assess_chunks
from quaderr.sensor.calibration import Calibration
from quaderr.sensor.chunks import ChunkSource, check_source, triple
from quaderr.sensor.inverse_table import DEFAULT_TABLE_TOLERANCE
from quaderr.sensor.period_count import PeriodStream, RawElectrical

__all__ = ["PeriodStream", "PeriodicCalibration"]

FloatArray = NDArray[np.float64]
PeriodMode = Literal["period", "turn"]
TWO_PI = 2.0 * math.pi


def _check_periods(n: Any) -> int:
    if isinstance(n, bool | np.bool_) or not isinstance(n, int | np.integer) or n < 1:
        raise InputError(f"periods_per_turn must be an integer >= 1, got {n!r}")
    return int(n)


def _check_mode(mode: Any) -> PeriodMode:
    if mode not in ("period", "turn"):
        raise InputError(f"mode must be 'period' or 'turn', got {mode!r}")
    return mode


def _series(m: FloatArray, cos_coef: FloatArray, sin_coef: FloatArray) -> FloatArray:
    """``sum_k a_k cos(k m) + b_k sin(k m)``, ``k = 1..M`` (by the Chebyshev recurrence)."""
    out = np.zeros(m.shape)
    if cos_coef.size == 0:
        return out
    c1, s1 = np.cos(m), np.sin(m)
    ck, sk = c1.copy(), s1.copy()
    for k in range(cos_coef.size):
        out += cos_coef[k] * ck + sin_coef[k] * sk
        ck, sk = ck * c1 - sk * s1, sk * c1 + ck * s1
    return out


#: Bound on the mechanical table's own interpolation error, radians.
MECHANICAL_TABLE_TOLERANCE = 1e-10
_MAX_MECHANICAL_TABLE = 1 << 20


def _mechanical_table(cos_coef: FloatArray, sin_coef: FloatArray) -> tuple[FloatArray, float]:
    """``e`` on a uniform grid of ``[0, 2 pi)`` and its interpolation bound.

    Linear interpolation on cells of width ``h`` is off by at most ``h^2 / 8 max|e''|`` and
    ``max|e''| <= sum_k k^2 (|a_k| + |b_k|)``; the grid is the smallest power of two (from
    2^10, and above twice the highest order) that keeps this below
    :data:`MECHANICAL_TABLE_TOLERANCE`.
    """
    k = np.arange(1, cos_coef.size + 1)
    curvature = float(np.sum(k * k * (np.abs(cos_coef) + np.abs(sin_coef))))
    size = 1 << 10
    while size < 2 * (cos_coef.size + 1):  # the grid resolves every order of the series
        size *= 2
    while size < _MAX_MECHANICAL_TABLE and (
            (TWO_PI / size) ** 2 / 8 * curvature > MECHANICAL_TABLE_TOLERANCE):
        size *= 2
    # the series on the grid 2 pi j / size, exactly, by one inverse real FFT:
    # irfft(X)[j] = (X_0 + 2 sum_k Re(X_k e^{2 pi i k j / size})) / size, X_k = (a_k - i b_k) size/2
    spectrum = np.zeros(size // 2 + 1, dtype=np.complex128)
    spectrum[1:cos_coef.size + 1] = (cos_coef - 1j * sin_coef) * (size / 2)
    return np.fft.irfft(spectrum, n=size), (TWO_PI / size) ** 2 / 8 * curvature


def _design(r: FloatArray, orders: int) -> FloatArray:
    """Columns ``1, cos r, sin r, ..., cos M r, sin M r`` (shape ``(n, 2 M + 1)``)."""
    columns = [np.ones_like(r)]
    for k in range(1, orders + 1):
        columns += [np.cos(k * r), np.sin(k * r)]
    return np.stack(columns, axis=1)


@dataclass(frozen=True, eq=False)
class PeriodicCalibration:
    """Correction ``(sin, cos) -> mechanical angle`` of a sensor with ``N`` periods per turn.

    Parameters
    ----------
    electrical : Calibration
        The per-period calibration: its output is the electrical angle ``psi_e``, ``N`` times
        the reference angle, wrapped to ``(-pi, pi]``.
    periods_per_turn : int
        ``N``.
    mode : {"period", "turn"}
        ``"turn"`` also subtracts the mechanical correction ``e(m)``.
    mechanical_cos, mechanical_sin : array_like, shape ``(M,)``
        Coefficients ``a_k, b_k`` of ``e(m) = sum_k a_k cos(k m) + b_k sin(k m)`` (mechanical
        radians); empty in ``"period"`` mode.
    info : mapping
        Facts about the fit (JSON-safe); not used by the correction.

    Attributes
    ----------
    mechanical_table_error : float
        Bound on the error of the table of ``e`` that the correction reads (rad, <= 1e-10).

    Notes
    -----
    With ``k`` the period index, the mechanical angle is ``m = (psi_e + 2 pi k) / N`` and the
    output ``wrap(m - e(m))`` (``e = 0`` in ``"period"`` mode), radians in ``(-pi, pi]`` in the
    reference's frame.

    The class is about 310 lines, above the house limit of ~250, for the reason
    :class:`~quaderr.sensor.calibration.Calibration` gives: it is the public face of this kind,
    more than half of it docstrings, and its methods delegate to :class:`PeriodStream`
    (:mod:`~quaderr.sensor.period_count`), :func:`_mechanical_fit` and :func:`_from_record`.
    """

    kind: ClassVar[str] = "periodic"

    electrical: Calibration
    periods_per_turn: int
    mode: PeriodMode
    mechanical_cos: FloatArray = field(default_factory=lambda: np.zeros(0))
    mechanical_sin: FloatArray = field(default_factory=lambda: np.zeros(0))
    info: Mapping[str, Any] = field(default_factory=dict)

    def __post_init__(self) -> None:
        if not isinstance(self.electrical, Calibration):
            raise TypeError(
                f"electrical must be a Calibration, got {type(self.electrical).__name__}"
            )
        object.__setattr__(self, "periods_per_turn", _check_periods(self.periods_per_turn))
        _check_mode(self.mode)
        cos_coef = np.array(self.mechanical_cos, dtype=np.float64).ravel()
        sin_coef = np.array(self.mechanical_sin, dtype=np.float64).ravel()
        if cos_coef.shape != sin_coef.shape:
            raise InputError(
                f"mechanical_cos and mechanical_sin must have equal lengths, got "
                f"{cos_coef.size} and {sin_coef.size}"
            )
        if not (np.all(np.isfinite(cos_coef)) and np.all(np.isfinite(sin_coef))):
            raise InputError("the mechanical correction's coefficients must be finite")
        if self.mode == "period" and cos_coef.size:
            raise InputError("a 'period' mode calibration has no mechanical correction")
        cos_coef.flags.writeable = sin_coef.flags.writeable = False
        object.__setattr__(self, "mechanical_cos", cos_coef)
        object.__setattr__(self, "mechanical_sin", sin_coef)
        table, bound = _mechanical_table(cos_coef, sin_coef)
        object.__setattr__(self, "_table", table)
        object.__setattr__(self, "_table_grid", TWO_PI * np.arange(table.size) / table.size)
        object.__setattr__(self, "mechanical_table_error", bound)

    # ------------------------------------------------------------------ fitting
    @classmethod
    def fit(
        cls,
        sin: ArrayLike,
        cos: ArrayLike,
        reference: ArrayLike,
        *,
        periods_per_turn: int,
        mode: PeriodMode = "period",
        harmonics: int | Literal["auto"] = "auto",
        max_order: int | None = None,
        table_tolerance: float = DEFAULT_TABLE_TOLERANCE,
        electrical: Calibration | None = None,
    ) -> PeriodicCalibration:
        """Fit to arrays; see :meth:`fit_chunks` (the data as a single chunk)."""
        return cls.fit_chunks(
            lambda: [(sin, cos, reference)],
            periods_per_turn=periods_per_turn,
            mode=mode,
            harmonics=harmonics,
            max_order=max_order,
            table_tolerance=table_tolerance,
            source="<arrays>",
            electrical=electrical,
        )

    @classmethod
    def fit_chunks(
        cls,
        make_chunks: ChunkSource,
        *,
        periods_per_turn: int,
        mode: PeriodMode = "period",
        harmonics: int | Literal["auto"] = "auto",
        max_order: int | None = None,
        table_tolerance: float = DEFAULT_TABLE_TOLERANCE,
        source: str = "<chunks>",
        electrical: Calibration | None = None,
    ) -> PeriodicCalibration:
        """Fit the per-period calibration and (``"turn"`` mode) the mechanical correction.

        Parameters
        ----------
        make_chunks : callable
            A fresh iterable of chunks ``(sin, cos, reference)`` (or Recordings with a
            reference) on every call; the reference is the mechanical angle (rad), resolving
            the turn.
        periods_per_turn : int
            ``N``.
        mode : {"period", "turn"}
        harmonics : int or "auto"
            Signal harmonics of the electrical (harmonic) model.
        max_order : int, optional
            Highest mechanical order ``M``; default ``4 N + 2``, capped so that
            ``2 M + 1 <= n / 8``.
        table_tolerance : float
            As for :class:`~quaderr.sensor.calibration.Calibration`.
        source : str
            Stored in ``info``.
        electrical : Calibration, optional
            A per-period calibration already fitted against ``N`` times the reference (then
            only the mechanical pass runs).

        Notes
        -----
        The electrical calibration is :meth:`Calibration.fit_chunks` with the harmonic model
        against ``N r`` (``r`` the reference).  One more pass computes the per-period mechanical
        angle ``m = (psi_e + 2 pi k) / N`` with ``k = round((N r - psi_e) / 2 pi)`` and
        accumulates the normal equations of ``m - r = c0 + sum_k a_k cos(k r) + b_k sin(k r)``;
        the standard errors are ``s sqrt(diag((X^T X)^-1))`` with ``s^2`` the residual variance
        on ``n - (2 M + 1)`` degrees of freedom.  ``c0`` (the zero of the reference) is dropped.
        """
        check_source(make_chunks)
        n_per = _check_periods(periods_per_turn)
        _check_mode(mode)

        def electrical_chunks() -> Iterator[tuple[Any, Any, Any]]:
            for index, item in enumerate(make_chunks()):
                s, c, r = triple(item, index)
                if r is None:
                    raise InputError(
                        f"chunk {index} has no reference angle: a calibration with "
                        "periods_per_turn needs the mechanical reference"
                    )
                yield s, c, n_per * np.asarray(r, dtype=np.float64)

        if electrical is None:
            electrical = Calibration.fit_chunks(
                electrical_chunks,
                model="harmonic",
                harmonics=harmonics,
                table_tolerance=table_tolerance,
                source=source,
            )
        elif not isinstance(electrical, Calibration):
            raise TypeError(f"electrical must be a Calibration, got {type(electrical).__name__}")
        n_samples = int(electrical.info.get("n_samples", 0))
        top = 4 * n_per + 2 if max_order is None else max_order
        if isinstance(top, bool) or not isinstance(top, int) or top < 1:
            raise InputError(f"max_order must be an integer >= 1, got {max_order!r}")
        top = min(top, (n_samples // 8 - 1) // 2)
        if top < 1:
            raise InputError(f"{n_samples} samples are too few for a mechanical correction")
        fitted = _mechanical_fit(electrical, n_per, top, make_chunks)
        info = {
            **dict(electrical.info),
            "periods_per_turn": n_per,
            "mode": mode,
            "mechanical": fitted,
        }
        cos_coef = np.asarray(fitted["cos"]) if mode == "turn" else np.zeros(0)
        sin_coef = np.asarray(fitted["sin"]) if mode == "turn" else np.zeros(0)
        return cls(electrical, n_per, mode, cos_coef, sin_coef, schema.json_safe(info))

    # ------------------------------------------------------------------ correction
    def mechanical_error(self, angle: ArrayLike) -> FloatArray:
        """``e(m)`` at mechanical angles ``m`` (rad), the series itself; zeros in "period" mode."""
        m = np.asarray(angle, dtype=np.float64)
        return _series(m, self.mechanical_cos, self.mechanical_sin)

    def mechanical_lookup(self, angle: ArrayLike) -> FloatArray:
        """``e(m)`` from its periodic table, what the correction subtracts.

        Within :attr:`mechanical_table_error` (at most 1e-10 rad) of :meth:`mechanical_error`.
        """
        m = np.asarray(angle, dtype=np.float64)
        grid, table = self._table_grid, self._table  # type: ignore[attr-defined]
        return np.asarray(np.interp(m, grid, table, period=TWO_PI))

    def stream(self, *, start_period: int | None = None) -> PeriodStream:
        """A :class:`PeriodStream` that corrects consecutive chunks of one recording."""
        return PeriodStream(self, start_period=start_period)

    def correct(
        self,
        sin: ArrayLike,
        cos: ArrayLike,
        *,
        reference: ArrayLike | None = None,
        start_period: int | None = None,
    ) -> FloatArray:
        """Mechanical angle (rad, ``(-pi, pi]``, the reference's frame) of consecutive samples.

        Parameters
        ----------
        sin, cos : array_like, shape ``(n,)``
            Consecutive samples of one recording (the period count unwraps over them).
        reference : array_like, shape ``(n,)``, optional
            Mechanical reference angle; its first sample gives the period index when
            ``start_period`` is not given (and every sample checks the count).
        start_period : int, optional
            Period index ``0..N-1`` of the first sample: its mechanical angle is
            ``(psi_e + 2 pi start_period) / N``.

        Raises
        ------
        InputError
            Neither ``start_period`` nor ``reference`` is given.
        """
        return self.stream(start_period=start_period)(sin, cos, reference)

    def correct_coarse(self, sin: ArrayLike, cos: ArrayLike, coarse: ArrayLike) -> FloatArray:
        """Mechanical angle (rad) of samples in any order, each with a coarse angle.

        Parameters
        ----------
        sin, cos : array_like
        coarse : array_like
            A coarse mechanical angle per sample that tells its period (a counter, or the
            reference); it must be right to within half a period, ``pi / N``.

        Returns
        -------
        ndarray
            Not wrapped: on the branch of ``coarse``.  With ``k = round((N coarse - psi_e) /
            2 pi)`` per sample, ``m = (psi_e + 2 pi k) / N`` and the result ``m - e(m)``.
        """
        n = self.periods_per_turn
        psi = self.electrical.correct(sin, cos)
        k = np.round((n * np.asarray(coarse, dtype=np.float64) - psi) / TWO_PI)
        m = (psi + TWO_PI * k) / n
        return np.asarray(m - self.mechanical_lookup(m)) if self.mode == "turn" else m

    def correct_electrical(self, sin: ArrayLike, cos: ArrayLike) -> FloatArray:
        """The per-period (electrical) angle ``psi_e`` alone: no period index needed."""
        return self.electrical.correct(sin, cos)

    def assess_chunks(
        self,
        make_chunks: ChunkSource,
        *,
        start_period: int | None = None,
        on_chunk: Callable[[Any, FloatArray], None] | None = None,
        stream: PeriodStream | None = None,
    ) -> CorrectionAssessment:
        """Mechanical angle error against the reference before and after correction.

        "Before" is the raw ``atan2`` angle counted into the mechanical angle the same way
        (``m = (direction (atan2 - reference_offset) + 2 pi k) / N``, same period count);
        "after" is :meth:`correct`.  See
        :class:`~quaderr.sensor.assessment.CorrectionAssessment`.  ``stream``, if given, is
        the :class:`PeriodStream` of "after" (read its ``slips`` afterwards).
        """
        check_source(make_chunks)
        raw = RawElectrical(self.electrical)
        after = self.stream(start_period=start_period) if stream is None else stream
        before = PeriodStream(self, start_period=start_period, electrical=raw, per_turn=False)
        state: dict[str, Any] = {}

        def items() -> Iterator[_Item]:
            after.reset()
            before.reset()
            for index, item in enumerate(make_chunks()):
                s, c, r = triple(item, index)
                state["reference"] = r
                yield _Item(item, s, c, r)

        def on_item(item: Any, angle: FloatArray) -> None:
            if on_chunk is not None:
                on_chunk(item.item, angle)

        return assess_chunks(
            lambda s, c: after(s, c, state["reference"]), 1, 0.0, items, on_chunk=on_item,
            before=lambda s, c: before(s, c, state["reference"]),
        )

    # ------------------------------------------------------------------ persistence
    def to_dict(self) -> dict[str, Any]:
        """JSON-ready dictionary (format ``quaderr-calibration``, kind ``"periodic"``)."""
        body = schema.static_body(self.electrical)
        return {
            **schema.header(self.kind),
            "periods_per_turn": self.periods_per_turn,
            "mode": self.mode,
            "angle_unit": "rad",
            "output": "mechanical angle wrap(m - e(m)), m = (psi_e + 2 pi k) / N: psi_e the "
            "electrical calibration's angle, k the period index (0..N-1 at the first sample, "
            "counted by unwrapping psi_e); e = 0 in 'period' mode",
            "electrical": body,
            "mechanical": {
                "definition": "e(m) = sum_k cos[k-1] cos(k m) + sin[k-1] sin(k m), k = 1..M, "
                "mechanical rad",
                "orders": int(self.mechanical_cos.size),
                "cos": self.mechanical_cos.tolist(),
                "sin": self.mechanical_sin.tolist(),
            },
            "info": schema.json_safe(self.info),
        }

    def to_json(self) -> str:
        """The calibration as JSON text."""
        return json.dumps(self.to_dict(), indent=2, allow_nan=False) + "\n"

    @classmethod
    def from_dict(cls, data: Mapping[str, Any]) -> PeriodicCalibration:
        """Build from :meth:`to_dict`'s dictionary (InputError naming a bad field)."""
        return _from_record(cls, data)

    def __repr__(self) -> str:
        return (f"PeriodicCalibration(periods_per_turn={self.periods_per_turn}, "
                f"mode={self.mode!r}, orders={self.mechanical_cos.size}, "
                f"electrical={self.electrical!r})")


@dataclass(frozen=True)
class _Item:
    """A chunk with its arrays, passed through :func:`assess_chunks`."""

    item: Any
    sin: Any
    cos: Any
    reference: Any


def _from_record(cls: type[PeriodicCalibration], data: Mapping[str, Any]) -> PeriodicCalibration:
    """:meth:`PeriodicCalibration.from_dict`: check the fields, build the parts."""
    record = schema.upgrade(data)
    if record["kind"] != cls.kind:
        raise InputError(f"calibration is of kind {record['kind']!r}, not 'periodic'")
    known = {"format", "version", "kind", "quaderr_version", "periods_per_turn", "mode",
             "angle_unit", "output", "electrical", "mechanical", "info"}
    unknown = sorted(set(record) - known)
    if unknown:
        raise InputError(f"periodic calibration has unknown field(s) {unknown}")
    for name in ("periods_per_turn", "mode", "electrical", "mechanical"):
        if name not in record:
            raise InputError(f"periodic calibration lacks the required field {name!r}")
    mechanical = record["mechanical"]
    if not isinstance(mechanical, Mapping) or not {"cos", "sin"} <= set(mechanical):
        raise InputError(
            "periodic calibration 'mechanical' must be an object with 'cos' and 'sin' lists"
        )
    try:
        cos_coef = np.asarray(mechanical["cos"], dtype=np.float64)
        sin_coef = np.asarray(mechanical["sin"], dtype=np.float64)
    except (TypeError, ValueError):
        raise InputError(
            "periodic calibration 'mechanical.cos' and '.sin' must be lists of numbers"
        ) from None
    electrical = Calibration(
        **schema.static_arguments(record["electrical"], "periodic calibration 'electrical'")
    )
    return cls(electrical, record["periods_per_turn"], record["mode"], cos_coef, sin_coef,
               record.get("info", {}) or {})


def _mechanical_fit(
    electrical: Calibration, n: int, top: int, make_chunks: ChunkSource
) -> dict[str, Any]:
    """The per-turn Fourier fit of ``m - r`` (see :meth:`PeriodicCalibration.fit_chunks`)."""
    size = 2 * top + 1
    gram = np.zeros((size, size))
    moment = np.zeros(size)
    total = square = 0.0
    count = 0
    for index, item in enumerate(make_chunks()):
        s, c, r = triple(item, index)
        ref = np.asarray(r, dtype=np.float64)
        psi = electrical.correct(s, c)
        k = np.round((n * ref - psi) / TWO_PI)
        left = (psi + TWO_PI * k) / n - ref
        design = _design(ref, top)
        gram += design.T @ design
        moment += design.T @ left
        total += float(np.sum(left))
        square += float(np.dot(left, left))
        count += left.size
    try:
        inverse = np.linalg.inv(gram)
    except np.linalg.LinAlgError:
        raise InputError(
            "the reference does not cover the turn: the mechanical correction is undetermined"
        ) from None
    coef = inverse @ moment
    dof = count - size
    residual = max(square - float(coef @ moment), 0.0) / max(dof, 1)
    stderr = np.sqrt(residual * np.diag(inverse))
    mean = total / count
    before = math.sqrt(max(square / count - mean * mean, 0.0))
    cos_coef, sin_coef = coef[1::2], coef[2::2]
    a1, b1 = float(cos_coef[0]), float(sin_coef[0])
    ecc = math.hypot(a1, b1)
    ecc_se = (math.hypot(a1 * stderr[1], b1 * stderr[2]) / ecc) if ecc > 0 else float(stderr[1])
    if count < 4 * size:
        warnings.warn(
            f"the mechanical correction has {size} coefficients for {count} samples; its "
            "standard errors are large", QuaderrWarning, stacklevel=3)
    return {
        "orders": top,
        "cos": cos_coef.tolist(),
        "sin": sin_coef.tolist(),
        "cos_stderr": stderr[1::2].tolist(),
        "sin_stderr": stderr[2::2].tolist(),
        "eccentricity": ecc,
        "eccentricity_stderr": ecc_se,
        "rms_after_period": before,
        "rms_after_turn": math.sqrt(residual * dof / count) if count else 0.0,
        "n_samples": count,
    }
