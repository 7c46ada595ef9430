"""Expand the fleet's inputs (files, folders, glob patterns) into an ordered list of files."""

from __future__ import annotations

import glob
import os
from collections.abc import Iterable
from pathlib import Path

from quaderr._errors import InputError

__all__ = ["RECORDING_SUFFIXES", "expand_inputs"]

#: Files of a folder that are taken as recordings.
RECORDING_SUFFIXES = (".csv", ".txt", ".parquet", ".pq", ".npz")


def _folder(path: Path) -> list[Path]:
    return sorted(p for p in path.iterdir()
                  if p.is_file() and p.suffix.lower() in RECORDING_SUFFIXES)


def expand_inputs(inputs: Iterable[str | os.PathLike[str]]) -> list[Path]:
    """The recordings named by ``inputs``, in production order.

    Parameters
    ----------
    inputs : iterable of path-like
        Files (taken as given), folders (their recordings, see :data:`RECORDING_SUFFIXES`,
        sorted by name) and glob patterns (``*``, ``?``, ``[...]``, ``**``; matches sorted by
        name).  The order of the result is the order of ``inputs``, which the fleet takes as
        the production order.

    Returns
    -------
    list of Path
        Each file once (a file named twice keeps its first place).

    Raises
    ------
    InputError
        No inputs, a path that does not exist, or a pattern or folder that matches nothing.
    """
    if isinstance(inputs, str | os.PathLike):
        inputs = [inputs]
    found: list[Path] = []
    items = list(inputs)
    if not items:
        raise InputError("inputs must name at least one file, folder or glob pattern")
    for item in items:
        text = os.fspath(item)
        path = Path(text)
        if path.is_dir():
            matches = _folder(path)
            if not matches:
                raise InputError(f"input folder {text!r} holds no recordings "
                                 f"({', '.join(RECORDING_SUFFIXES)})")
        elif path.exists():
            matches = [path]
        elif glob.has_magic(text):
            matches = sorted(Path(p) for p in glob.glob(text, recursive=True)
                             if Path(p).is_file())
            if not matches:
                raise InputError(f"input pattern {text!r} matches no file")
        else:
            raise InputError(f"input {text!r} does not exist")
        found.extend(matches)
    seen: set[Path] = set()
    unique: list[Path] = []
    for path in found:
        key = path.resolve()
        if key not in seen:
            seen.add(key)
            unique.append(path)
    return unique
