"""quaderr.fleet on real Dask clusters: a LocalCluster of 2 workers (shared by the module), a
scheduler and workers started as separate processes, a worker killed mid-run, and the loop
between the tolerance budget and a simulated fleet."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
import tomllib
from pathlib import Path

import numpy as np
import pyarrow.parquet as pq
import pytest

from fleet_data import FAULTS, make_fleet
from quaderr import error_metrics
from quaderr.cli import main
from quaderr.fleet import parse_limits, run, simulate_spec, summarize
from quaderr.fleet.engine import local_cluster

distributed = pytest.importorskip("distributed")

SRC = str(Path(__file__).resolve().parents[1] / "src")
VOLATILE = ["seconds"]


@pytest.fixture(scope="module")
def client():  # type: ignore[no-untyped-def]
    """One LocalCluster of 2 single-threaded worker processes for the whole module."""
    cluster = local_cluster(2)  # the cluster `quaderr fleet` starts
    with distributed.Client(cluster) as dask_client:
        dask_client.wait_for_workers(2, timeout=60)
        yield dask_client
    cluster.close()


@pytest.fixture(scope="module")
def fleet(tmp_path_factory):  # type: ignore[no-untyped-def]
    folder = tmp_path_factory.mktemp("dask-fleet")
    good, bad = make_fleet(folder, 10, seed=11)
    serial = run([folder], workers=1)
    return folder, good, bad, serial


def test_local_cluster_equals_serial_loop(client, fleet, tmp_path) -> None:  # type: ignore[no-untyped-def]
    folder, good, bad, serial = fleet
    table = run([folder], client=client, out=tmp_path / "o", batch_size=3)
    assert table.num_rows == len(good) + len(bad)
    drop = [*VOLATILE, "calibration"]
    assert table.drop_columns(drop).equals(serial.drop_columns(drop))
    statuses = {r["name"]: r["status"] for r in table.to_pylist()}
    assert all(statuses[name] == "failed" for name in FAULTS)
    assert all(statuses[p.name] == "ok" for p in good)


def test_local_cluster_workers_keep_glibc_malloc_and_no_profiler(monkeypatch) -> None:  # type: ignore[no-untyped-def]
    """Dask's own MALLOC_TRIM_THRESHOLD_=65536 made each unit page-fault its arrays afresh
    (+20-25 % CPU per unit); the profiler feeds a dashboard the fleet does not start."""
    monkeypatch.delenv("MALLOC_TRIM_THRESHOLD_", raising=False)
    cluster = local_cluster(1)
    with distributed.Client(cluster) as dask_client:
        dask_client.wait_for_workers(1, timeout=60)
        seen = dask_client.run(lambda: (os.environ.get("MALLOC_TRIM_THRESHOLD_"),
                                        __import__("dask").config.get(
                                            "distributed.worker.profile.enabled")))
    cluster.close()
    assert list(seen.values()) == [(None, False)]
    with pytest.raises(ValueError, match="workers must be an integer >= 1, got 0"):
        local_cluster(0)


def test_dask_scheduler_and_workers_as_processes(fleet, tmp_path) -> None:  # type: ignore[no-untyped-def]
    """`dask scheduler` + `dask worker` on 127.0.0.1, joined with --scheduler."""
    folder, _, _, serial = fleet
    env = {**os.environ, "PYTHONPATH": SRC + os.pathsep + os.environ.get("PYTHONPATH", "")}
    info = tmp_path / "scheduler.json"
    dask = [sys.executable, "-m", "dask"]  # the `dask` command of this interpreter
    started: list[subprocess.Popen[bytes]] = []
    try:
        started.append(subprocess.Popen(
            [*dask, "scheduler", "--host", "127.0.0.1", "--port", "0", "--no-dashboard",
             "--scheduler-file", str(info)], env=env, stdout=subprocess.DEVNULL,
            stderr=subprocess.DEVNULL, start_new_session=True))
        deadline = time.monotonic() + 60
        while not info.exists() and time.monotonic() < deadline:
            time.sleep(0.2)
        assert info.exists(), "the scheduler did not start"
        address = json.loads(info.read_text())["address"]
        assert address.startswith("tcp://127.0.0.1:")
        started.append(subprocess.Popen(
            [*dask, "worker", address, "--nworkers", "2", "--nthreads", "1", "--host",
             "127.0.0.1", "--no-dashboard"], env=env, stdout=subprocess.DEVNULL,
            stderr=subprocess.DEVNULL, start_new_session=True))
        with distributed.Client(address, timeout="30s") as probe:
            probe.wait_for_workers(2, timeout=60)
        out = tmp_path / "o"
        code = main(["fleet", str(folder), "--out", str(out), "--scheduler", address,
                     "--worst", "0"])
        assert code == 0
        table = pq.read_table(out / "units.parquet")
        drop = [*VOLATILE, "calibration"]
        assert table.drop_columns(drop).equals(serial.drop_columns(drop))
    finally:
        for process in reversed(started):
            if process.poll() is None:
                os.killpg(process.pid, signal.SIGTERM)
        for process in started:
            try:
                process.wait(timeout=20)
            except subprocess.TimeoutExpired:
                os.killpg(process.pid, signal.SIGKILL)
                process.wait(timeout=10)


SPEC = """
metric = "peak_to_peak"
target_deg = 1.4
[nominal]
sin_amplitude = 1.0
[tolerances]
cos_offset = { uniform = [-0.01, 0.01] }
sin_offset = { normal = 0.004 }
sin_amplitude = { normal = 0.01 }
sin_phase_deg = { uniform = [-0.5, 0.5] }
"""


def _loop(client, folder: Path, units: int) -> dict[str, object]:  # type: ignore[no-untyped-def]
    """Simulate ``units`` of SPEC, measure their yield with the fleet, predict it exactly."""
    from quaderr.budget import monte_carlo, parse_spec

    spec = parse_spec(tomllib.loads(SPEC))
    simulate_spec(spec, units, folder, samples=256, noise=1e-5, rng=2026)
    limits = parse_limits(f"[limits]\nerror_before_peak_to_peak_deg = {{ max = "
                          f"{spec.target_deg} }}\n")
    # the spec has no input harmonics: K = 1 (the fit's cost is per fit, not per sample)
    table = run([folder], client=client, limits=limits, harmonics=1)
    summary = summarize(table, limits)
    assert summary["counts"]["ok"] == units
    # The prediction: the budget's Monte Carlo yield (exact metrics) with its 95 % interval,
    # on 20 000 units of an independent seed.
    predicted_mc = monte_carlo(spec, 20_000, rng=99, keep_offsets=False)
    predicted = predicted_mc.yield_fraction
    predicted_ci = predicted_mc.yield_interval
    # the measured per-unit figure agrees with the exact metric of the unit's true distortion
    truth = json.loads((folder / "truth.json").read_text())
    true_d = spec.distortion({k: np.asarray(v) for k, v in truth["offsets"].items()})
    exact = np.degrees(error_metrics(true_d).peak_to_peak)
    measured = np.array([r["error_before_peak_to_peak_deg"] for r in table.to_pylist()])
    return {"summary": summary, "predicted": predicted, "predicted_ci": predicted_ci,
            "exact": exact, "measured": measured}


def _check_loop(result: dict[str, object]) -> None:
    summary = result["summary"]
    assert isinstance(summary, dict)
    lo, hi = summary["yield_ci95"]
    p_lo, p_hi = result["predicted_ci"]  # type: ignore[misc]
    # both intervals overlap, and the prediction lies inside the measured interval
    assert lo <= p_hi, (summary["yield"], result["predicted"])
    assert p_lo <= hi, (summary["yield"], result["predicted"])
    assert lo <= result["predicted"] <= hi  # type: ignore[operator]
    # unit by unit: noise 1e-5 on unit amplitudes moves the sampled peak-to-peak by < 0.01 deg
    difference = np.abs(result["measured"] - result["exact"])  # type: ignore[operator]
    assert np.max(difference) < 0.01


def test_loop_budget_prediction_and_measured_yield(client, tmp_path) -> None:  # type: ignore[no-untyped-def]
    _check_loop(_loop(client, tmp_path / "sim", 160))


@pytest.mark.skipif(os.environ.get("QUADERR_SLOW") != "1",
                    reason="2000-unit loop (6.4 min on the shared 2-core machine): "
                    "set QUADERR_SLOW=1")
def test_loop_2000_units(client, tmp_path) -> None:  # type: ignore[no-untyped-def]
    result = _loop(client, tmp_path / "sim", 2000)
    summary = result["summary"]
    print(f"\nloop: measured yield {summary['yield']:.4f} {summary['yield_ci95']}, "  # type: ignore[index]
          f"predicted {result['predicted']:.4f} {result['predicted_ci']}")
    _check_loop(result)


def test_worker_killed_mid_run_is_retried_and_counted_once(client, fleet, tmp_path) -> None:  # type: ignore[no-untyped-def]
    """SIGKILL one worker process after the first batch: the table is complete, no
    duplicates, equal to the serial run.  (Last in the module: the cluster's nanny restarts
    the worker.)"""
    folder, good, bad, serial = fleet
    before = client.run(os.getpid)
    killed: list[int] = []

    def kill_once(state) -> None:  # type: ignore[no-untyped-def]
        if not killed and state.ok + state.failed >= 2:
            pid = sorted(before.values())[0]
            os.kill(pid, signal.SIGKILL)
            killed.append(pid)

    table = run([folder], client=client, out=tmp_path / "o", batch_size=1,
                progress=kill_once)
    assert killed
    rows = table.to_pylist()
    assert len(rows) == len(good) + len(bad)
    assert len({r["order"] for r in rows}) == len(rows)
    assert len({r["path"] for r in rows}) == len(rows)
    drop = [*VOLATILE, "calibration"]
    assert table.drop_columns(drop).equals(serial.drop_columns(drop))
    client.wait_for_workers(2, timeout=60)
    after = client.run(os.getpid)
    assert killed[0] not in after.values()  # the process really died and was replaced


@pytest.mark.parametrize("workers", ["2", "1"])
def test_one_ctrl_c_stops_the_run_at_once_with_the_batches_saved(tmp_path, workers) -> None:  # type: ignore[no-untyped-def]
    """SIGINT to the whole process group, as a terminal's Ctrl-C: the run stops within
    seconds (it once took > 90 s), exit 1, one line on stderr besides the progress bar, no
    traceback (Dask's workers used to print theirs), and --resume completes the table."""
    folder = tmp_path / "in"
    good, _ = make_fleet(folder, 40, seed=5, samples=1000, faults=False)
    out = tmp_path / "out"
    env = {**os.environ, "PYTHONPATH": SRC + os.pathsep + os.environ.get("PYTHONPATH", "")}
    command = [sys.executable, "-c", "import sys; from quaderr.cli import main; sys.exit(main())",
               "fleet", str(folder), "--out", str(out), "--batch-size", "2",
               "--workers", workers]
    process = subprocess.Popen(command, env=env, stdout=subprocess.PIPE,
                               stderr=subprocess.PIPE, text=True, start_new_session=True)
    try:
        deadline = time.monotonic() + 120
        while not list((out / "parts").glob("part-*.parquet")):
            assert process.poll() is None, process.communicate()
            assert time.monotonic() < deadline, "no batch finished in 120 s"
            time.sleep(0.05)
        os.killpg(process.pid, signal.SIGINT)
        pressed = time.monotonic()
        _, stderr = process.communicate(timeout=60)
        took = time.monotonic() - pressed
    finally:
        if process.poll() is None:
            os.killpg(process.pid, signal.SIGKILL)
            process.communicate()
    assert process.returncode == 1, stderr
    assert took < 20, f"the interrupt took {took:.1f} s"
    assert "Traceback" not in stderr
    lines = [line for line in stderr.splitlines()
             if line.strip() and not line.startswith("units ")]  # the progress bar
    assert len(lines) == 1, stderr
    assert lines[0].startswith("quaderr: interrupted: ")
    assert "rerun with --resume" in lines[0]
    saved = int(lines[0].split(": ")[2].split()[0])
    assert 0 < saved < len(good)
    assert not (out / "units.parquet").exists()
    assert main(["fleet", str(folder), "--out", str(out), "--workers", "1", "--resume"]) == 0
    rows = pq.read_table(out / "units.parquet").to_pylist()
    assert sorted(r["name"] for r in rows) == sorted(p.name for p in good)
    assert all(r["status"] == "ok" for r in rows)
