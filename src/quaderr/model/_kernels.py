"""Which kernels run: the compiled (numba) ones of the optional ``fast`` extra, or numpy.

The numpy code of each function is the reference and the fallback; the compiled kernels
(:mod:`quaderr.model._numba_kernels`, :mod:`quaderr.sensor._numba_correct`) compute the same
values in one fused pass per sample block and are used when

* numba is importable (``pip install "quaderr[fast]"``; the ``test`` extra pulls it in), and
* the switch allows it: the environment variable ``QUADERR_KERNELS`` (read at import) or
  :func:`set_kernels` at run time, one of

  ``"auto"`` (default)
      compiled kernels for calls of at least :data:`MIN_SAMPLES` samples, numpy below; and
      numba is imported only once such calls have brought :data:`LOAD_SAMPLES` samples in
      this process (or one call that many), or at once when numba is imported already
      (e.g. by the fit's Fourier kernel).  Importing numba and loading the cached kernels
      costs about 0.4-1 s once per process (a first compilation, without a cache, 2-4 s);
      the numpy path takes about that long for 2^25 samples, so a process never spends more
      than about twice the time of the better choice in hindsight, and short runs (the CLI on
      a small file, a fleet of small units) never import numba;
  ``"numpy"``
      numpy only;
  ``"numba"``
      compiled kernels for every size (tests use it to check both paths on small arrays); an
      ImportError if numba is missing.

numba is imported lazily, on the first call that wants it, so ``import quaderr`` stays light.
Nothing else here is stateful: the switch only chooses between two implementations of the same
numbers (they agree to a few ulps; tests/test_kernels.py checks both).
"""

from __future__ import annotations

import importlib
import os
import sys
from types import ModuleType
from typing import Literal

from quaderr._errors import InputError

__all__ = [
    "LOAD_SAMPLES",
    "MIN_SAMPLES",
    "Mode",
    "available",
    "compiled",
    "kernels_mode",
    "set_kernels",
]

Mode = Literal["auto", "numpy", "numba"]
_MODES = ("auto", "numpy", "numba")

#: ``"auto"`` uses the compiled kernels from this many samples per call on.
MIN_SAMPLES = 1 << 15
#: ``"auto"`` imports numba after this many samples in calls of at least MIN_SAMPLES.
LOAD_SAMPLES = 1 << 25

_state: dict[str, object] = {}


def _check(mode: object, where: str) -> Mode:
    if mode not in _MODES:
        raise InputError(f"{where} must be one of {', '.join(_MODES)}; got {mode!r}")
    return mode  # type: ignore[return-value]


def set_kernels(mode: Mode) -> Mode:
    """Choose the kernels (see the module docstring); returns the previous mode."""
    previous = kernels_mode()
    _state["mode"] = _check(mode, "kernels mode")
    return previous


def kernels_mode() -> Mode:
    """The current mode: ``"auto"``, ``"numpy"`` or ``"numba"``."""
    mode = _state.get("mode")
    if mode is None:
        mode = _check(os.environ.get("QUADERR_KERNELS", "auto"), "QUADERR_KERNELS")
        _state["mode"] = mode
    return mode  # type: ignore[return-value]


def compiled(module: str, n_samples: int) -> ModuleType | None:
    """The compiled kernel module ``module`` if the switch and ``n_samples`` ask for it.

    ``module`` is a dotted name (``"quaderr.model._numba_kernels"``).  In ``"auto"`` mode a
    missing numba (or one that fails to import) means numpy, silently: the numpy path computes
    the same values.  In ``"numba"`` mode the import error is raised.
    """
    mode = kernels_mode()
    if mode == "numpy" or (mode == "auto" and n_samples < MIN_SAMPLES):
        return None
    key = f"module:{module}"
    if key not in _state:
        if mode == "auto":
            seen = int(_state.get("seen", 0)) + n_samples  # type: ignore[call-overload]
            _state["seen"] = seen
            if seen < LOAD_SAMPLES and not _numba_imported():
                return None
        try:
            _state[key] = importlib.import_module(module)
        except ImportError as exc:
            _state[key] = exc
    loaded = _state[key]
    if isinstance(loaded, ImportError):
        if mode == "numba":
            raise ImportError(
                f"QUADERR_KERNELS=numba but the compiled kernels cannot be loaded ({loaded}); "
                'install the extra: pip install "quaderr[fast]"'
            ) from loaded
        return None
    assert isinstance(loaded, ModuleType)
    return loaded


def _numba_imported() -> bool:
    """Whether numba is imported already (its import, the cost LOAD_SAMPLES defers, is paid)."""
    return "numba" in sys.modules


def available(module: str = "quaderr.model._numba_kernels") -> bool:
    """Whether the compiled kernels can be loaded (imports numba; for benchmarks and reports)."""
    previous = set_kernels("numba")
    try:
        return compiled(module, 1) is not None
    except ImportError:
        return False
    finally:
        set_kernels(previous)
