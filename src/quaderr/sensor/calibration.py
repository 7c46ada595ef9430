"""Correction of a distorted quadrature sensor: fit once, correct streams, assess, store.

A :class:`Calibration` turns raw ``(sin, cos)`` samples into a corrected angle.  It is built from
a fitted :class:`~quaderr.Distortion` (:meth:`Calibration.fit` runs the estimators of
:mod:`~quaderr.sensor.harmonic` and :mod:`~quaderr.sensor.ellipse` on a recording;
:meth:`Calibration.from_distortion` takes a known one) plus the frame of the output angle
(counting direction and zero of the reference).

Two models:

``"ellipse"``
    Removes the offsets and maps the fitted fundamental ellipse exactly onto the unit circle
    (Heydemann's ellipse inversion, written as one affine map), then takes ``atan2``.  Exact for
    signals that follow the fundamental model; input harmonics are not corrected.
``"harmonic"``
    The same affine map, then a lookup table that removes what the signal harmonics leave.  The
    table is the exact inverse of the fitted signal model, tabulated on a uniform grid of the
    ellipse-corrected angle and interpolated linearly.  Its own interpolation error is computed
    when it is built (:attr:`Calibration.table_error`) and is kept below a tolerance
    (default ``1e-7`` rad, far below the required ``1e-3`` deg).

The pieces live beside this module: the frame, the table and the correction kernel in
:mod:`~quaderr.sensor.inverse_table`, the model choice, fit facts and frame alignment in
:mod:`~quaderr.sensor.calibration_fit`, the chunk plumbing in :mod:`~quaderr.sensor.chunks`, the
before/after statistics in :mod:`~quaderr.sensor.assessment`, the JSON file format and its
migrations in :mod:`~quaderr.sensor.calibration_schema`, the C header in
:mod:`~quaderr.sensor.export_c`.

Output convention
-----------------
:meth:`Calibration.correct` returns radians wrapped to ``(-pi, pi]``, in the frame of the
reference the calibration was fitted against: ``psi = direction * (theta - reference_offset)``
where ``theta`` is the angle of the signal model (``distortion.signals(theta)`` reproduces the
samples).  Without a reference (an ellipse fit of the signals alone) ``direction = +1`` and
``reference_offset = 0``: the output is the angle ``theta`` of the fitted model itself.

This module imports only numpy and scipy (the pure numerical core).
"""

from __future__ import annotations

import json
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any, Literal

import numpy as np
from numpy.typing import ArrayLike, NDArray

from quaderr._errors import InputError
from quaderr.model.distortion import Distortion
from quaderr.sensor import calibration_schema
from quaderr.sensor.assessment import CorrectionAssessment, assess_chunks
from quaderr.sensor.calibration_fit import (
    CalibrationModel,
    aligned_frame,
    choose_model,
    fit_info,
)
from quaderr.sensor.chunks import ChunkSource, Counted, check_source, triple
from quaderr.sensor.ellipse import EllipseFit, fit_ellipse_chunks
from quaderr.sensor.harmonic import HarmonicFit, fit_harmonic_chunks
from quaderr.sensor.inverse_table import (
    DEFAULT_TABLE_TOLERANCE,
    Inverse,
    check_finite,
    check_table_size,
    check_tolerance,
)

if TYPE_CHECKING:  # pragma: no cover - typing only
    from quaderr.sensor.recording import Recording

__all__ = ["Calibration"]

FloatArray = NDArray[np.float64]


def _single(d: Distortion, name: str = "distortion") -> Distortion:
    if not isinstance(d, Distortion):
        raise TypeError(f"{name} must be a Distortion, got {type(d).__name__}")
    if d.batch_shape != ():
        raise InputError(
            f"{name} must be a single distortion, got a batch of shape {d.batch_shape}"
        )
    return d


def _check_direction(direction: Any) -> int:
    if isinstance(direction, bool | np.bool_) or direction not in (1, -1):
        raise InputError(f"direction must be +1 or -1, got {direction!r}")
    return int(direction)


@dataclass(frozen=True, eq=False)
class Calibration:
    """A correction ``(sin, cos) -> angle`` built from a fitted signal model.

    Build one with :meth:`fit` (from arrays or a recording), :meth:`fit_chunks` (from a
    recording too large for memory, in chunks) or :meth:`from_distortion`; apply it with
    :meth:`correct`; check it with :meth:`assess` or :meth:`assess_chunks`; store it with
    :meth:`to_json` / :meth:`from_json`; export it to C with :func:`~quaderr.export_c`.

    Parameters
    ----------
    model : {"ellipse", "harmonic"}
        ``"ellipse"``: exact inversion of the fundamental ellipse (offsets, amplitudes, phases,
        common terms), then atan2.  ``"harmonic"``: the same, then a lookup table that inverts
        the input harmonics of ``distortion`` exactly (to :attr:`table_error`).
    distortion : Distortion
        The fitted signal model: ``distortion.signals(theta)`` reproduces the samples.
    direction : {+1, -1}
        Counting direction of the output frame: ``theta = direction * reference + offset``.
    reference_offset : float
        ``offset`` above, radians.
    table_tolerance : float
        Bound on the lookup table's own error, radians (harmonic model); at most 1e-3 deg.
    table_size : int or None
        Number of table cells; ``None`` chooses the smallest power of two that meets
        ``table_tolerance``.
    info : mapping
        Facts about the fit (estimator, noise, chosen K, standard errors, source); JSON-safe
        values only.  Not used by the correction.

    Attributes
    ----------
    table_error : float
        The lookup table's own interpolation error, radians (0 for the ellipse model): the
        larger of the maximum deviation from the exact inverse at three points in every cell and
        the bound ``h^2/8 max|T''|``.
    noise_gain : float
        Maximum of ``d psi / d phi`` (1 for the ellipse model): the worst-case gain of the
        table on angle noise of the ellipse-corrected angle.

    Notes
    -----
    Per sample, the ellipse model computes ``x = h11 (Cos - A0) + h12 (Sin - B0)``,
    ``y = h21 (Cos - A0) + h22 (Sin - B0)`` and ``psi = atan2(y, x)``; the harmonic model
    then computes ``j = floor((psi + pi) N / 2 pi)`` and returns ``G_j psi + H_j``.

    The class is about 430 lines, above the house limit of ~250, because it is the public face
    of correction: half of it (about 210 lines) is the docstrings of its constructors and
    methods, and every method body delegates in a few lines to the modules named in the module
    docstring (the inverse, the fit decisions, chunks, assessment, schema).  Splitting it
    further would split one user-facing object across types.
    """

    model: CalibrationModel
    distortion: Distortion
    direction: int = 1
    reference_offset: float = 0.0
    table_tolerance: float = DEFAULT_TABLE_TOLERANCE
    table_size: int | None = None
    info: Mapping[str, Any] = field(default_factory=dict)
    _inverse: Inverse = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        if self.model not in ("ellipse", "harmonic"):
            raise InputError(f"model must be 'ellipse' or 'harmonic', got {self.model!r}")
        d = _single(self.distortion)
        direction = _check_direction(self.direction)
        offset = check_finite("reference_offset", self.reference_offset)
        tolerance = check_tolerance(self.table_tolerance)
        size = check_table_size(self.table_size)
        if self.model == "ellipse" and d.max_order > 1:
            raise InputError(
                "model='ellipse' inverts the fundamental ellipse only, but the distortion has "
                f"input harmonics of orders {sorted({*d.cos_harmonics, *d.sin_harmonics})}; "
                "use model='harmonic'"
            )
        inverse = Inverse.build(
            d, direction, offset, harmonic=self.model == "harmonic", size=size,
            tolerance=tolerance,
        )
        object.__setattr__(self, "direction", direction)
        object.__setattr__(self, "reference_offset", offset)
        object.__setattr__(self, "table_tolerance", tolerance)
        size = None if inverse.table is None else inverse.table.size
        object.__setattr__(self, "table_size", size)
        object.__setattr__(self, "info", dict(self.info))
        object.__setattr__(self, "_inverse", inverse)

    # ------------------------------------------------------------------ constructors
    @classmethod
    def from_distortion(
        cls,
        distortion: Distortion,
        *,
        model: CalibrationModel | None = None,
        direction: int = 1,
        reference_offset: float = 0.0,
        table_tolerance: float = DEFAULT_TABLE_TOLERANCE,
        table_size: int | None = None,
        info: Mapping[str, Any] | None = None,
    ) -> Calibration:
        """Calibration that inverts a known distortion.

        Parameters
        ----------
        distortion : Distortion
            The signal model, ``distortion.signals(theta)``.
        model : {"ellipse", "harmonic"} or None
            ``None``: ``"harmonic"`` if the distortion has input harmonics, else ``"ellipse"``.
        direction, reference_offset : int, float
            Output frame ``psi = direction * (theta - reference_offset)``.
        table_tolerance, table_size : float, int or None
            See :class:`Calibration`.
        info : mapping, optional
            Facts to carry along (JSON-safe).
        """
        d = _single(distortion)
        if model is None:
            model = "harmonic" if d.max_order > 1 else "ellipse"
        return cls(
            model=model,
            distortion=d,
            direction=direction,
            reference_offset=reference_offset,
            table_tolerance=table_tolerance,
            table_size=table_size,
            info=dict(info or {}),
        )

    @classmethod
    def fit(
        cls,
        sin: Recording | ArrayLike,
        cos: ArrayLike | None = None,
        reference: ArrayLike | None = None,
        *,
        model: Literal["auto", "ellipse", "harmonic"] = "auto",
        harmonics: int | Literal["auto"] = "auto",
        table_tolerance: float = DEFAULT_TABLE_TOLERANCE,
        table_size: int | None = None,
    ) -> Calibration:
        """Fit a calibration to a recording: arrays ``(sin, cos[, reference])`` or a Recording.

        Parameters
        ----------
        sin, cos : array_like, shape ``(n,)``, or a Recording and None
            The two channels; or a :class:`~quaderr.sensor.recording.Recording` as the only
            data argument, whose ``sin``, ``cos`` and ``reference`` (if any) are used.
        reference : array_like, shape ``(n,)``, optional
            Reference angle in radians, as recorded (either counting direction, any zero).
        model : {"auto", "ellipse", "harmonic"}
            ``"auto"`` picks the model the data support best: ``"harmonic"`` with an automatic
            number of harmonics when there is a reference angle, ``"ellipse"`` when there is
            none (the reason is stored in ``info["model_reason"]``).  ``"harmonic"`` needs a
            reference angle.
        harmonics : int or "auto"
            Highest harmonic order K of the harmonic model (``"auto"``: chosen by
            :func:`~quaderr.fit_harmonic`).  The ellipse model takes ``"auto"`` or 1.
        table_tolerance, table_size : float, int or None
            See :class:`Calibration`.

        Returns
        -------
        Calibration

        Raises
        ------
        TypeError
            ``sin`` is neither a Recording nor an array with ``cos`` given.

        Notes
        -----
        Harmonic: :func:`~quaderr.fit_harmonic` gives the distortion, the direction and the
        reference offset (``theta = direction * reference + offset``).  Ellipse:
        :func:`~quaderr.fit_ellipse` gives the distortion from the signals alone; with a
        reference the output frame is then aligned to it: the direction is the sign ``s`` that
        maximises ``|mean exp(i (phi - s ref))|`` and the offset is that mean's argument, where
        ``phi`` is the ellipse-corrected angle.  This runs the same code as :meth:`fit_chunks`
        with the data as a single chunk (the chunked estimators
        :func:`~quaderr.fit_harmonic_chunks` and :func:`~quaderr.fit_ellipse_chunks`, equal to
        the array ones to rounding).
        """
        chunk: Any
        if hasattr(sin, "sin") and hasattr(sin, "cos"):
            if cos is not None or reference is not None:
                raise TypeError(
                    "give either a Recording alone or the arrays (sin, cos[, reference]), not a "
                    "Recording together with cos or reference"
                )
            chunk = sin
            has_reference = getattr(sin, "reference", None) is not None
            source = str(getattr(sin, "source", "<memory>"))
        elif cos is None:
            raise TypeError(
                "Calibration.fit takes arrays (sin, cos[, reference]) or a "
                f"quaderr.sensor.recording.Recording; got {type(sin).__name__} for sin and "
                "no cos"
            )
        else:
            chunk = (sin, cos) if reference is None else (sin, cos, reference)
            has_reference = reference is not None
            source = "<arrays>"
        return _fit_chunks(
            lambda: [chunk],
            has_reference,
            model,
            harmonics,
            table_tolerance,
            table_size,
            source,
        )

    @classmethod
    def fit_chunks(
        cls,
        make_chunks: ChunkSource,
        *,
        model: Literal["auto", "ellipse", "harmonic"] = "auto",
        harmonics: int | Literal["auto"] = "auto",
        table_tolerance: float = DEFAULT_TABLE_TOLERANCE,
        table_size: int | None = None,
        source: str = "<chunks>",
    ) -> Calibration:
        """:meth:`fit` over a recording held in chunks, in bounded memory.

        Parameters
        ----------
        make_chunks : callable
            Returns a fresh iterable of the recording's chunks on every call, e.g.
            ``lambda: quaderr.sensor.recording.iter_recording(path)``.  A chunk is a
            :class:`~quaderr.sensor.recording.Recording` or a tuple ``(sin, cos)`` / ``(sin, cos,
            reference)``; the first chunk decides whether there is a reference angle.
            Passes: one to look at the first chunk, one for the harmonic model (at least three
            for the ellipse model, plus one to align it to a reference).
        model, harmonics, table_tolerance, table_size
            As for :meth:`fit`.
        source : str
            Stored as ``info["source"]``.

        Returns
        -------
        Calibration
            The same calibration as :meth:`fit` on the concatenated chunks, to rounding:
            both run :func:`~quaderr.fit_harmonic_chunks` or
            :func:`~quaderr.fit_ellipse_chunks` and the same alignment.
        """
        check_source(make_chunks)
        first = next(iter(make_chunks()), None)
        if first is None:
            raise InputError("make_chunks returned no chunks: the recording is empty")
        has_reference = triple(first, 0)[2] is not None
        return _fit_chunks(
            make_chunks, has_reference, model, harmonics, table_tolerance, table_size, source
        )

    @classmethod
    def from_fit(
        cls,
        fitted: Any,
        *,
        n_samples: int,
        reason: str = "built from a given fit",
        source: str = "<memory>",
        table_tolerance: float = DEFAULT_TABLE_TOLERANCE,
        table_size: int | None = None,
    ) -> Calibration:
        """Calibration from a fit already made (no second fit of the same data).

        Parameters
        ----------
        fitted : quaderr.HarmonicFit or quaderr.EllipseFit
            A harmonic fit gives the harmonic model in the reference's frame
            (``theta = direction * reference + offset``); an ellipse fit gives the ellipse model
            in its own frame (use :meth:`fit` to align it to a reference).
        n_samples : int
            Samples the fit used (stored in ``info``).
        reason, source : str
            Stored as ``info["model_reason"]`` and ``info["source"]``.
        table_tolerance, table_size : float, int or None
            See :class:`Calibration`.
        """
        if isinstance(fitted, HarmonicFit):
            model: CalibrationModel = "harmonic"
            direction, offset = int(fitted.direction), float(fitted.reference_offset)
        elif isinstance(fitted, EllipseFit):
            model, direction, offset = "ellipse", 1, 0.0
        else:
            raise TypeError(
                f"fitted must be a HarmonicFit or an EllipseFit, got {type(fitted).__name__}"
            )
        return cls(
            model=model,
            distortion=fitted.distortion,
            direction=direction,
            reference_offset=offset,
            table_tolerance=table_tolerance,
            table_size=table_size,
            info=fit_info(fitted, n_samples, reason, source),
        )

    # ------------------------------------------------------------------ properties
    @property
    def harmonics(self) -> int:
        """Highest harmonic order of the inverted model (1 for the ellipse model)."""
        return self.distortion.max_order if self.model == "harmonic" else 1

    @property
    def table_error(self) -> float:
        """The lookup table's own error bound, radians (0 for the ellipse model)."""
        table = self._inverse.table
        return 0.0 if table is None else table.error

    @property
    def noise_gain(self) -> float:
        """Largest slope ``d psi / d phi`` of the table: its gain on angle noise (1: ellipse)."""
        table = self._inverse.table
        return 1.0 if table is None else table.max_gain

    @property
    def affine(self) -> tuple[float, float, float, float, float, float]:
        """``(A0, B0, h11, h21, h12, h22)`` of the map before atan2 (see Notes of the class)."""
        frame = self._inverse.frame
        return (frame.cos_offset, frame.sin_offset, *frame.matrix)

    def table(self) -> tuple[FloatArray, FloatArray] | None:
        """Copies of the table ``(G, H)``, each ``(table_size + 1,)``; None for the ellipse."""
        table = self._inverse.table
        return None if table is None else (table.slope.copy(), table.intercept.copy())

    # ------------------------------------------------------------------ correction
    def correct(
        self, sin: ArrayLike, cos: ArrayLike, *, out: FloatArray | None = None
    ) -> FloatArray:
        """Corrected angle of samples ``(sin, cos)``, radians in ``(-pi, pi]``.

        Parameters
        ----------
        sin, cos : array_like, same shape
            The raw channels (any real dtype; not copied, converted chunk by chunk).
        out : ndarray, optional
            float64 array of the same shape to write into.

        Returns
        -------
        ndarray, float64, shape of ``sin``
            ``psi = direction * (theta - reference_offset)`` wrapped to ``(-pi, pi]``, where
            ``theta`` is the model angle that produces the samples.

        Notes
        -----
        Works in chunks of :data:`quaderr.sensor.inverse_table.CHUNK` samples with preallocated
        buffers (:meth:`quaderr.sensor.inverse_table.Inverse.apply`); apart from the output,
        memory use is a few chunk-sized buffers whatever the input size.  The ellipse model
        costs two subtractions, one fused 2x2 map (BLAS ``drotm``) and one ``atan2`` per
        sample; the harmonic model adds two table reads, a multiply and an add.  With the
        optional compiled kernels (``pip install "quaderr[fast]"``, see
        :mod:`quaderr.model._kernels`) all of it runs in one pass per sample; the result
        agrees with the numpy path to a few ulps.
        """
        return self._inverse.apply(sin, cos, out)

    def assess(self, sin: ArrayLike, cos: ArrayLike, reference: ArrayLike) -> CorrectionAssessment:
        """Angle error against ``reference`` (radians, as recorded) before and after correction.

        See :class:`~quaderr.sensor.assessment.CorrectionAssessment` for the definitions.
        """
        return self.assess_chunks(lambda: [(sin, cos, reference)])

    def assess_chunks(
        self,
        make_chunks: ChunkSource,
        *,
        on_chunk: Callable[[Any, FloatArray], None] | None = None,
    ) -> CorrectionAssessment:
        """:meth:`assess` over a recording held in chunks, in bounded memory.

        Parameters
        ----------
        make_chunks : callable
            Returns a fresh iterable of chunks (a :class:`~quaderr.sensor.recording.Recording`
            or a tuple ``(sin, cos, reference)``) on every call; called once, and a second time
            only when the errors spread so widely that the one-pass statistics cannot be exact
            (see :class:`quaderr.sensor.assessment._Spread`).
        on_chunk : callable, optional
            Called on the first pass as ``on_chunk(chunk, corrected)`` with each chunk and its
            corrected angle (radians), e.g. to write the corrected angles out.

        Returns
        -------
        CorrectionAssessment
            The same figures as :meth:`assess` on the concatenated chunks, to rounding.
        """
        return assess_chunks(
            self.correct, self.direction, self.reference_offset, make_chunks, on_chunk=on_chunk,
            reuse_output=True,
        )

    # ------------------------------------------------------------------ persistence
    def to_dict(self) -> dict[str, Any]:
        """JSON-ready dictionary (format ``quaderr-calibration``, kind ``"static"``)."""
        return calibration_schema.to_record(self)

    def to_json(self) -> str:
        """The calibration as JSON text (see :meth:`from_json` for the format)."""
        return json.dumps(self.to_dict(), indent=2, allow_nan=False) + "\n"

    @classmethod
    def from_json(cls, text: str | bytes) -> Calibration:
        """Load a calibration written by :meth:`to_json`, of this or an older format version.

        Notes
        -----
        The file is a JSON object with ``"format": "quaderr-calibration"`` and an integer
        ``"version"``; older versions are upgraded step by step through the migration table of
        :mod:`~quaderr.sensor.calibration_schema`, and a version newer than this quaderr knows
        raises ``ValueError``, as does a file of another kind (``"periodic"``, ``"windowed"``:
        read those with :func:`quaderr.sensor.load_calibration`).  Required fields: ``model``,
        ``distortion``.  Missing optional fields take these defaults: ``direction = 1``,
        ``reference_offset = 0.0``, ``table_size = None`` (chosen again from the tolerance),
        ``table_tolerance = 1e-7`` rad, ``info = {}``.  ``table_error``, ``harmonics`` and the
        other informational fields are recomputed.
        """
        return cls.from_dict(calibration_schema.decode_json(text))

    @classmethod
    def from_dict(cls, data: Mapping[str, Any]) -> Calibration:
        """Build from the dictionary of :meth:`to_dict` (any supported version)."""
        return cls(**calibration_schema.from_record(data))

    def __repr__(self) -> str:
        table = (
            f", table_size={self.table_size}, table_error={self.table_error:.2g}"
            if self.model == "harmonic"
            else ""
        )
        return (
            f"Calibration(model={self.model!r}, harmonics={self.harmonics}, "
            f"direction={self.direction:+d}, reference_offset={self.reference_offset:.6g}{table})"
        )


def _fit_chunks(
    make_chunks: ChunkSource,
    has_reference: bool,
    model: Literal["auto", "ellipse", "harmonic"],
    harmonics: int | Literal["auto"],
    table_tolerance: float,
    table_size: int | None,
    source: str,
) -> Calibration:
    """:meth:`Calibration.fit` and :meth:`Calibration.fit_chunks`: choose, fit, align."""
    chosen, reason = choose_model(model, harmonics, has_reference, source)
    counted = Counted(make_chunks, need_reference=chosen == "harmonic")
    fitted: HarmonicFit | EllipseFit
    if chosen == "harmonic":
        # rescan: a second pass over the chunks, only if the noise is too small for the sums
        fitted = fit_harmonic_chunks(
            counted.triples(), harmonics=harmonics, rescan=Counted(make_chunks, True).triples
        )
    else:
        fitted = fit_ellipse_chunks(counted.pairs)
    calibration = Calibration.from_fit(
        fitted,
        n_samples=counted.n,
        reason=reason,
        source=source,
        table_tolerance=table_tolerance,
        table_size=table_size,
    )
    if chosen == "ellipse" and has_reference:
        calibration = _aligned_to_chunks(calibration, make_chunks)
    return calibration


def _aligned_to_chunks(calibration: Calibration, make_chunks: ChunkSource) -> Calibration:
    """Same correction with the output frame aligned to a reference (ellipse fits)."""
    direction, offset, info = aligned_frame(calibration, make_chunks)
    return Calibration(
        model=calibration.model,
        distortion=calibration.distortion,
        direction=direction,
        reference_offset=offset,
        table_tolerance=calibration.table_tolerance,
        table_size=calibration.table_size,
        info=info,
    )
