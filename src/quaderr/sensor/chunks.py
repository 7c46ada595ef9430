"""Chunk plumbing of the calibration: sources of chunks, their items, passes that count.

A *chunk source* is a callable returning a fresh iterable of chunks on every call (one call per
pass); a chunk is a :class:`~quaderr.sensor.recording.Recording` or a tuple ``(sin, cos)`` /
``(sin, cos, reference)``.  :func:`frame_alignment` is the one pass that aligns a
calibration's output frame to a reference angle; :func:`prefetched` reads the next chunk in a
background thread while the caller works on the current one.
"""

from __future__ import annotations

import queue
import threading
from collections.abc import Callable, Iterable, Iterator
from typing import Any, TypeVar

import numpy as np
from numpy.typing import ArrayLike, NDArray

from quaderr._errors import InputError

__all__ = ["ChunkSource", "Counted", "check_source", "frame_alignment", "prefetched", "triple"]

ChunkSource = Callable[[], Iterable[Any]]
T = TypeVar("T")
#: Seconds between the reader thread's checks of the stop flag while its queue is full.
_POLL = 0.05
_END = object()


def triple(item: Any, index: int) -> tuple[Any, Any, Any]:
    """``(sin, cos, reference or None)`` of one chunk: a Recording or a tuple of 2 or 3 arrays."""
    if hasattr(item, "sin") and hasattr(item, "cos"):
        return item.sin, item.cos, getattr(item, "reference", None)
    if isinstance(item, tuple | list) and len(item) in (2, 3):
        return item[0], item[1], item[2] if len(item) == 3 else None
    raise TypeError(
        f"chunk {index} must be a quaderr.sensor.recording.Recording or a tuple "
        f"(sin, cos[, reference]), got "
        f"{type(item).__name__}"
    )


def check_source(make_chunks: Any) -> None:
    """TypeError unless ``make_chunks`` is callable."""
    if not callable(make_chunks):
        raise TypeError(
            "make_chunks must be a callable returning a fresh iterable of chunks, got "
            f"{type(make_chunks).__name__}"
        )


class Counted:
    """Passes over a chunk source as triples, counting the samples of the last pass."""

    def __init__(self, make_chunks: ChunkSource, need_reference: bool) -> None:
        self._make = make_chunks
        self._need_reference = need_reference
        self.n = 0

    def triples(self) -> Iterator[tuple[Any, Any, Any]]:
        """One pass as ``(sin, cos, reference or None)``."""
        self.n = 0
        for index, item in enumerate(self._make()):
            s, c, r = triple(item, index)
            if self._need_reference and r is None:
                raise InputError(f"chunk {index} has no reference angle, the first one had")
            self.n += int(np.size(s))
            yield s, c, r

    def pairs(self) -> Iterator[tuple[Any, Any]]:
        """One pass as ``(sin, cos)``."""
        for s, c, _ in self.triples():
            yield s, c


def frame_alignment(
    correct: Callable[[ArrayLike, ArrayLike], NDArray[np.float64]], make_chunks: ChunkSource
) -> tuple[int, complex, float]:
    """``(direction, mean, coherence)`` of a corrected angle ``phi`` against the reference.

    One pass of the sums of ``exp(i (phi - ref))`` and ``exp(i (phi + ref))``: the direction is
    the sign ``s`` that maximises ``|mean exp(i (phi - s ref))|``, ``mean`` is that mean and
    the coherence its modulus (1 when ``phi`` follows the reference exactly).
    """
    same_sum = flipped_sum = 0j
    count = 0
    for index, item in enumerate(make_chunks()):
        s, c, r = triple(item, index)
        phi = correct(s, c)
        ref = np.asarray(r, dtype=np.float64)
        same_sum += complex(np.sum(np.exp(1j * (phi - ref))))
        flipped_sum += complex(np.sum(np.exp(1j * (phi + ref))))
        count += phi.size
    same, flipped = same_sum / count, flipped_sum / count
    direction = 1 if abs(same) >= abs(flipped) else -1
    return direction, same if direction == 1 else flipped, max(abs(same), abs(flipped))


class _Failed:
    """The exception the reader thread met, to raise again in the consuming thread."""

    def __init__(self, error: BaseException) -> None:
        self.error = error


def prefetched(items: Iterable[T], *, depth: int = 1) -> Iterator[T]:
    """The items of ``items`` in order, read by a background thread up to ``depth`` ahead.

    Parameters
    ----------
    items : iterable
        E.g. :func:`~quaderr.sensor.recording.iter_recording`; it is iterated (and, when it is
        a generator, closed) in the reader thread only.
    depth : int
        Items held ready beyond the one being read and the one the caller works on, so memory
        is ``depth + 2`` items at most.

    Notes
    -----
    Decoding a chunk (pyarrow's Parquet reader, file reads, numpy conversions) releases the
    GIL, so on two cores reading chunk ``i + 1`` overlaps the caller's work on chunk ``i``:
    the wall time of a pass is about ``max(read, compute)`` instead of their sum.  The CPU time
    is the same.  An exception of the reader is raised in the caller at the item where it
    happened; when the caller stops early (``break``, ``close()``, an exception of its own)
    the reader stops at its next item and is joined before this generator returns.
    """
    if isinstance(depth, bool) or not isinstance(depth, int) or depth < 1:
        raise InputError(f"depth must be an integer >= 1, got {depth!r}")
    ready: queue.Queue[Any] = queue.Queue(maxsize=depth)
    stop = threading.Event()

    def offer(item: Any) -> bool:
        while not stop.is_set():
            try:
                ready.put(item, timeout=_POLL)
                return True
            except queue.Full:
                continue
        return False

    def read() -> None:
        iterator = iter(items)
        try:
            for item in iterator:
                if not offer(item):
                    return
            offer(_END)
        except BaseException as exc:  # handed to the consumer, raised there
            offer(_Failed(exc))
        finally:
            close = getattr(iterator, "close", None)
            if close is not None:
                close()

    reader = threading.Thread(target=read, name="quaderr-prefetch", daemon=True)
    reader.start()
    try:
        while True:
            item = ready.get()
            if item is _END:
                return
            if isinstance(item, _Failed):
                raise item.error
            yield item
    finally:
        stop.set()
        reader.join()
