"""Run a fleet: units in batches, serially or on Dask, written as they complete, resumable.

The run writes into its output folder:

- ``parts/part-*.parquet``: the rows of each completed batch, written atomically the moment
  the batch is back (a crash loses at most the batches in flight);
- ``units.parquet``: the whole table, written atomically at the end from the previous table,
  the parts and the new rows (the parts are then removed);
- ``calibrations/``: each ok unit's calibration JSON, written by the task that fitted it.

With ``resume=True`` the rows already in ``units.parquet`` and ``parts/`` are kept and every
input whose sha256 is among them is skipped.  A result is stored under the unit's production
order, once: a batch that Dask runs again after a worker died replaces nothing and adds
nothing twice.
"""

from __future__ import annotations

import math
import os
import secrets
import signal
import threading
from collections.abc import Callable, Iterable, Iterator, Mapping, Sequence
from concurrent.futures import ThreadPoolExecutor
from contextlib import contextmanager
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

import pyarrow as pa
import pyarrow.parquet as pq

from quaderr._atomic import atomic_open, atomic_write_text
from quaderr._errors import InputError
from quaderr.fleet.inputs import expand_inputs
from quaderr.fleet.limits import Limits, apply_limits
from quaderr.fleet.table import to_table
from quaderr.fleet.unit import UnitOptions, calibration_name, process_unit, sha256_of

__all__ = ["WORKER_CONFIG", "FleetError", "FleetProgress", "local_cluster", "process_batch",
           "read_table", "run"]

Row = dict[str, Any]
Batch = list[tuple[int, str, str]]  # (order, path, sha256)


#: Dask settings of the LocalCluster that :func:`run` starts (:func:`local_cluster`), each
#: measured on this project's 2-core machine (``benchmarks/bench_fleet.py``):
#:
#: - ``MALLOC_TRIM_THRESHOLD_`` not set: Dask puts ``MALLOC_TRIM_THRESHOLD_=65536`` into its
#:   workers' environment, which also freezes glibc's mmap threshold at 128 KiB, so every
#:   array above that is mapped afresh and page-faulted in.  On 1000-sample units that is
#:   about 7000 minor page faults and 11-13 ms of system time per unit (20-25 % on top of the
#:   50-60 ms the unit's fits take), which the same code does not pay in a plain Python
#:   process.  The workers keep glibc's default (a dynamic threshold).
#: - the statistical profiler off (it feeds the dashboard, which the fleet does not start),
#:   the event-loop tick and the system and memory monitors slower: an idle cluster of 2
#:   workers then takes 17 ms of CPU per second instead of 90 (client process 38 -> 11,
#:   each worker 25 -> 4), CPU that the units' fits get back.
WORKER_CONFIG: dict[str, Any] = {
    "distributed.nanny.pre-spawn-environ.MALLOC_TRIM_THRESHOLD_": None,
    "distributed.worker.profile.enabled": False,
    "distributed.admin.tick.interval": "500ms",
    "distributed.admin.system-monitor.interval": "2s",
    "distributed.worker.memory.monitor-interval": "500ms",
    # each worker ignores SIGINT (the client stops it) and imports the unit code at start
    "distributed.worker.preload": ["quaderr.fleet.worker"],
}


def local_cluster(workers: int) -> Any:
    """The ``distributed.LocalCluster`` that :func:`run` starts: single-threaded processes.

    No dashboard, and :data:`WORKER_CONFIG`.  Each worker runs one task at a time in its own
    process (the work holds the GIL), with BLAS/OpenMP on one thread (Dask's default for
    workers).  A ``MALLOC_TRIM_THRESHOLD_``
    already in this process's environment is inherited by the workers all the same.
    """
    import dask
    from distributed import LocalCluster

    if not isinstance(workers, int) or isinstance(workers, bool) or workers < 1:
        raise InputError(f"workers must be an integer >= 1, got {workers!r}")
    with dask.config.set(WORKER_CONFIG):
        # the scheduler's HTTP server (health, metrics) starts even without a dashboard, on
        # port 8787 by default, with a warning when another cluster holds that port
        return LocalCluster(n_workers=workers, threads_per_worker=1, processes=True,
                            dashboard_address=None,
                            scheduler_kwargs={"dashboard": False, "dashboard_address": ":0"})


class FleetError(RuntimeError):
    """The run itself could not complete (the cluster failed); completed batches are saved."""


@dataclass(frozen=True)
class FleetProgress:
    """Counts reported to the progress callback after every batch."""

    ok: int
    failed: int
    remaining: int
    total: int


def process_batch(batch: Sequence[tuple[int, str, str]], options: UnitOptions) -> list[Row]:
    """Run :func:`~quaderr.fleet.unit.process_unit` on each ``(order, path, sha256)``.

    This is the Dask task: it receives paths and loads the data itself.  The units'
    calibration files are written (atomically, each synced to disk) by a thread of their own
    while the next unit is fitted; the batch returns once all of them are on disk.  A sync
    costs about 4-7 ms on this machine's disk, against 50-60 ms for a unit's fits.
    """
    if options.calibrations is None:
        return [process_unit(path, options, order=order, sha256=sha)[0]
                for order, path, sha in batch]
    folder = Path(options.calibrations)
    fit_only = replace(options, calibrations=None)
    rows: list[Row] = []
    with ThreadPoolExecutor(max_workers=1, thread_name_prefix="quaderr-write") as writer:
        written = []
        for order, path, sha in batch:
            row, text = process_unit(path, fit_only, order=order, sha256=sha)
            if text is not None:
                row["calibration"] = calibration_name(path, row["sha256"])
                written.append(writer.submit(atomic_write_text, folder / row["calibration"],
                                             text))
            rows.append(row)
        for future in written:
            future.result()  # a failed write fails the batch, as it would unthreaded
    return rows


def _write_part(folder: Path, name: str, rows: list[Row], limit_names: Sequence[str]) -> None:
    folder.mkdir(parents=True, exist_ok=True)
    with atomic_open(folder / name, "wb") as handle:
        pq.write_table(to_table(rows, limit_names), handle)


def _read_rows(path: Path) -> list[Row]:
    rows: list[Row] = pq.read_table(path).to_pylist()
    return rows


def read_table(out: str | os.PathLike[str]) -> list[Row]:
    """Rows stored in an output folder: ``units.parquet`` and any ``parts/`` of a broken run."""
    folder = Path(out)
    rows: list[Row] = []
    if (folder / "units.parquet").is_file():
        rows.extend(_read_rows(folder / "units.parquet"))
    parts = folder / "parts"
    if parts.is_dir():
        for part in sorted(parts.glob("part-*.parquet")):
            rows.extend(_read_rows(part))
    unique: dict[tuple[str, str], Row] = {}
    for row in rows:  # a part already merged into units.parquet appears twice
        unique.setdefault((str(row["sha256"]), str(row["path"])), row)
    return list(unique.values())


def _resolved(path: str | os.PathLike[str]) -> str:
    return str(Path(path).resolve())


def _hash(order: int, path: Path) -> tuple[Row | None, str | None]:
    try:
        return None, sha256_of(path)
    except OSError as exc:
        return {"order": order, "path": str(path), "name": path.name, "sha256": None,
                "status": "failed", "error": f"cannot read the file: {exc.strerror or exc}"}, None


def _plan(paths: Sequence[Path], previous: Sequence[Row]) -> tuple[list[Row], Batch]:
    """Rows decided without fitting (unreadable, duplicates) and the units still to run.

    ``paths`` are absolute.  An input whose (sha256, path) is in ``previous`` is skipped; one
    whose contents equal those of an earlier unit (here or in ``previous``) is a failed
    "duplicate" row.
    """
    known = {(r.get("sha256"), _resolved(r["path"])) for r in previous}
    first_of: dict[str, str] = {}
    for r in sorted(previous, key=lambda r: int(r["order"])):
        sha = r.get("sha256")
        if sha and not str(r.get("error") or "").startswith("duplicate"):
            first_of.setdefault(str(sha), str(r["path"]))
    decided: list[Row] = []
    todo: Batch = []
    for order, path in enumerate(paths):
        row, sha = _hash(order, path)
        if (sha, str(path)) in known:
            continue
        if row is not None:
            decided.append(row)
            continue
        assert sha is not None
        if sha in first_of:
            decided.append({"order": order, "path": str(path), "name": path.name, "sha256": sha,
                            "status": "failed",
                            "error": f"duplicate: same contents (sha256) as {first_of[sha]!r}"})
            continue
        first_of[sha] = str(path)
        todo.append((order, str(path), sha))
    return decided, todo


def _batches(todo: Batch, size: int) -> list[Batch]:
    return [todo[i:i + size] for i in range(0, len(todo), size)]


def _default_batch(n: int, workers: int) -> int:
    return max(1, min(32, math.ceil(n / (8 * max(workers, 1)))))


def run(
    inputs: str | os.PathLike[str] | Iterable[str | os.PathLike[str]],
    *,
    out: str | os.PathLike[str] | None = None,
    client: Any = None,
    scheduler: str | None = None,
    workers: int | None = None,
    limits: Limits | None = None,
    preset: str | None = None,
    columns: Mapping[str, str | int] | None = None,
    reference_unit: Any = None,
    skip_invalid: bool = False,
    model: Any = "auto",
    harmonics: int | str = "auto",
    folds: int = 5,
    centre: bool = True,
    resume: bool = False,
    batch_size: int | None = None,
    progress: Callable[[FleetProgress], None] | None = None,
) -> pa.Table:
    """Fit, calibrate and judge every unit of a fleet; return the per-unit table.

    Parameters
    ----------
    inputs : path-like or iterable of path-like
        Files, folders and glob patterns (see :func:`quaderr.fleet.inputs.expand_inputs`);
        their order is the production order.
    out : path-like, optional
        Output folder for ``units.parquet``, ``parts/`` and ``calibrations/``.  Without it
        nothing is written and ``resume`` is not possible.
    client : distributed.Client, optional
        Run on this Dask client.
    scheduler : str, optional
        Address of a running Dask scheduler (``tcp://host:8786``); the run connects to it.
    workers : int, optional
        Without ``client`` or ``scheduler``: 1 runs a plain serial loop (no Dask); N > 1 starts
        a ``distributed.LocalCluster`` of N single-threaded worker processes; None starts one
        with a process per core (``os.cpu_count()``).
    limits : Limits, optional
        Pass/fail limits (:func:`quaderr.fleet.load_limits`).
    preset, columns, reference_unit, skip_invalid
        How to read each recording (:func:`quaderr.read_recording`).
    model, harmonics, folds
        Calibration model, signal harmonics, and folds of the out-of-sample assessment
        (:class:`~quaderr.fleet.unit.UnitOptions`).
    centre : bool
        Treat a centre outside the Lissajous curve (or offsets above half the amplitude) as
        a front-end bias and judge each unit on its centred signals (False: as recorded).
    resume : bool
        Keep the rows already in ``out`` and skip inputs whose sha256 is among them.  Failed
        units among the inputs are tried again (a file that was still being written, or was
        unreadable for a moment, may be fine now; one that fails again gets its new row in
        place of the old one).
    batch_size : int, optional
        Units per task (default: about 8 tasks per worker, at most 32 units each).
    progress : callable, optional
        Called with a :class:`FleetProgress` at the start and after every batch.

    Returns
    -------
    pyarrow.Table
        One row per unit, sorted by production order (``order``); the columns are described in
        :mod:`quaderr.fleet.table`.  ``table.to_pandas()`` gives a DataFrame.

    Raises
    ------
    InputError
        Bad inputs or options, or ``out`` holding a table without ``resume``.
    FleetError
        The cluster failed; the completed batches are saved and ``resume`` continues.
    """
    limits = limits or Limits()
    if not isinstance(limits, Limits):
        raise TypeError(f"limits must be a quaderr.fleet.Limits, got {type(limits).__name__}")
    if workers is not None and (not isinstance(workers, int) or workers < 1):
        raise InputError(f"workers must be an integer >= 1, got {workers!r}")
    if batch_size is not None and (not isinstance(batch_size, int) or batch_size < 1):
        raise InputError(f"batch_size must be an integer >= 1, got {batch_size!r}")
    if client is not None and scheduler is not None:
        raise InputError("give either client or scheduler, not both")
    folder = Path(out) if out is not None else None
    options = UnitOptions(preset=preset, columns=columns, reference_unit=reference_unit,
                          skip_invalid=skip_invalid, model=model,
                          harmonics=harmonics,  # type: ignore[arg-type]
                          folds=folds, centre=centre)
    if folder is not None:
        options = replace(options, calibrations=str((folder / "calibrations").resolve()))
    paths = expand_inputs(inputs)  # type: ignore[arg-type]
    previous: list[Row] = []
    if folder is not None:
        if folder.exists() and not folder.is_dir():
            raise InputError(f"out {str(folder)!r} exists and is not a folder")
        previous = read_table(folder)
        if previous and not resume:
            raise InputError(f"out {str(folder)!r} already holds a fleet table; pass resume "
                             "(--resume) to continue it, or choose another folder")
        folder.mkdir(parents=True, exist_ok=True)
    elif resume:
        raise InputError("resume needs an output folder (out)")
    given = {order: str(path) for order, path in enumerate(paths)}
    paths = [path.resolve() for path in paths]  # workers may run elsewhere (--scheduler)
    if previous:  # failed units of the inputs are tried again; their old rows go
        again = {str(path) for path in paths}
        previous = [r for r in previous
                    if r.get("status") != "failed" or _resolved(r["path"]) not in again]
    previous = [apply_limits(dict(r), limits) for r in previous]
    decided, todo = _plan(paths, previous)
    rows: dict[int, Row] = {}
    new: list[Row] = []

    run_id = secrets.token_hex(4)
    counter = [0]

    def store(batch_rows: list[Row]) -> None:
        fresh = []
        for row in batch_rows:
            if int(row["order"]) in rows:  # a batch run twice: count it once
                continue
            apply_limits(row, limits)
            row["given_path"] = given[int(row["order"])]
            rows[int(row["order"])] = row
            fresh.append(row)
        if folder is not None and fresh:
            counter[0] += 1
            _write_part(folder / "parts", f"part-{run_id}-{counter[0]:05d}.parquet", fresh,
                        limits.names)
        new.extend(fresh)
        report()

    total = len(previous) + len(decided) + len(todo)

    def report() -> None:
        if progress is None:
            return
        done = [*previous, *rows.values()]  # rows holds the decided ones too
        ok = sum(1 for r in done if r.get("status") == "ok")
        progress(FleetProgress(ok=ok, failed=len(done) - ok, remaining=total - len(done),
                               total=total))

    store(decided)
    serial = client is None and scheduler is None and workers == 1
    if todo:
        if serial:
            for batch in _batches(todo, batch_size or 16):
                store(process_batch(batch, options))
        else:
            _run_dask(todo, options, client=client, scheduler=scheduler, workers=workers,
                      batch_size=batch_size, store=store)
    else:
        report()
    table = to_table([*previous, *rows.values()], limits.names)
    if folder is not None:
        with atomic_open(folder / "units.parquet", "wb") as handle:
            pq.write_table(table, handle)
        parts = folder / "parts"
        if parts.is_dir():
            for part in parts.glob("part-*.parquet"):
                part.unlink()
            if not any(parts.iterdir()):
                parts.rmdir()
    return table


@contextmanager
def _sigint_held() -> Iterator[None]:
    """Hold a Ctrl-C back while a cluster starts, then deliver it.

    A ``KeyboardInterrupt`` raised inside ``LocalCluster(...)`` would leave a half-started
    cluster that nothing stops but the interpreter's exit handlers (10 s and more).  Held back,
    the interrupt arrives a moment later, when the cluster is known and is stopped at once.
    Only in the main thread, and only when the handler in place is a Python one.
    """
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    pressed: list[int] = []
    previous = signal.getsignal(signal.SIGINT)
    if not callable(previous):
        yield
        return
    signal.signal(signal.SIGINT, lambda signum, frame: pressed.append(signum))
    try:
        yield
    finally:
        signal.signal(signal.SIGINT, previous)
        if pressed:
            signal.raise_signal(signal.SIGINT)


def _stop_now(client: Any, cluster: Any) -> None:
    """Stop an interrupted run at once: kill our own workers, close without waiting.

    A graceful close waits for the batches that are running (up to a minute and more on a
    loaded machine); their results are not wanted any more.  The nannies are told first that
    the end is intended, so that they do not start the killed workers again.
    """
    for nanny in list(getattr(cluster, "workers", {}).values()):
        try:
            nanny.close_gracefully(reason="quaderr-fleet-interrupted")
            pid = nanny.pid
            if pid:
                os.kill(pid, signal.SIGKILL)
        except (AttributeError, OSError):  # an older distributed, or already gone
            pass
    for item in (client, cluster):
        if item is not None:
            try:
                item.close(timeout=2)
            except Exception:  # closing what is being torn down anyway
                pass


def _run_dask(todo: Batch, options: UnitOptions, *, client: Any, scheduler: str | None,
              workers: int | None, batch_size: int | None,
              store: Callable[[list[Row]], None]) -> None:
    from distributed import Client, as_completed

    own_client = client is None
    cluster = None
    futures: list[Any] = []
    try:
        if client is None:
            if scheduler is not None:
                try:
                    client = Client(scheduler, timeout="3s")
                except (OSError, TimeoutError, ValueError) as exc:
                    raise FleetError(f"cannot connect to the Dask scheduler {scheduler!r}: "
                                     f"{' '.join(str(exc).split())}") from None
            else:
                with _sigint_held():
                    cluster = local_cluster(workers or os.cpu_count() or 1)
                    client = Client(cluster)
        count = max(1, len(client.scheduler_info().get("workers", {})))
        size = batch_size or _default_batch(len(todo), count)
        batches = _batches(todo, size)
        token = secrets.token_hex(4)
        futures = [client.submit(process_batch, batch, options, pure=False,
                                 key=f"quaderr-fleet-{token}-{i}")
                   for i, batch in enumerate(batches)]
        for future in as_completed(futures):
            try:
                result = future.result()
            except Exception as exc:  # a worker died too often, or the cluster went away
                raise FleetError(f"the Dask run failed ({type(exc).__name__}: {exc}); "
                                 "completed batches are saved: rerun with --resume") from exc
            store(result)
            future.release()
    except KeyboardInterrupt:
        if own_client:
            _stop_now(client, cluster)
        elif futures:  # someone else's cluster: only our tasks go
            client.cancel([f for f in futures if not f.done()])
        raise
    except BaseException:
        if futures:  # one call, not one per future
            client.cancel([f for f in futures if not f.done()])
        if own_client:
            _close(client, cluster)
        raise
    if own_client:
        _close(client, cluster)


def _close(client: Any, cluster: Any) -> None:
    for item in (client, cluster):
        if item is not None:
            item.close()
