"""Set-up of the Dask worker processes that the fleet starts (a Dask preload module).

:func:`quaderr.fleet.engine.local_cluster` names this module in
``distributed.worker.preload``, so every worker process of the fleet's own cluster (also one
that its nanny restarts after a crash) runs :func:`dask_setup` once, before its first task:

- it ignores SIGINT.  A Ctrl-C in a terminal goes to the whole process group, workers
  included; a worker would die of it with a ``KeyboardInterrupt`` traceback on the terminal
  while the client is still deciding what to do.  The client process handles the interrupt
  and stops the workers itself (:func:`quaderr.fleet.engine.run`);
- it imports the per-unit code, so that the first task does not pay for the imports.
"""

from __future__ import annotations

import signal
import threading
from typing import Any

__all__ = ["dask_setup"]


def dask_setup(worker: Any) -> None:
    """Called by Dask with the worker once its process has started."""
    del worker
    if threading.current_thread() is threading.main_thread():
        signal.signal(signal.SIGINT, signal.SIG_IGN)
    import quaderr.fleet.unit  # noqa: F401  (the imports of the first task, done now)
