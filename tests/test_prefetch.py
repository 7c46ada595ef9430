"""The reader thread of the streaming CLI (QUADERR_PREFETCH=1): order, errors, early stops."""

from __future__ import annotations

import threading
import time
from collections.abc import Iterator
from pathlib import Path

import pytest

from quaderr import InputError
from quaderr.cli import calibrate_cmd, main
from quaderr.sensor.chunks import prefetched

DATA = Path(__file__).parent / "data" / "rm44"
FIT = DATA / "xs_250u.csv"


def _readers() -> int:
    return sum(t.name == "quaderr-prefetch" for t in threading.enumerate())


def test_items_arrive_in_order_and_the_reader_is_joined() -> None:
    assert list(prefetched(iter(range(50)))) == list(range(50))
    assert list(prefetched([], depth=3)) == []
    assert _readers() == 0


def test_the_reader_runs_ahead_by_depth_items_at_most() -> None:
    made: list[int] = []

    def items() -> Iterator[int]:
        for i in range(10):
            made.append(i)
            yield i

    seen = prefetched(items(), depth=2)
    assert next(seen) == 0
    time.sleep(0.3)  # the reader fills the queue, then waits
    # one handed out, two queued, one read and waiting for room: depth + 2 alive at most
    assert len(made) == 4
    seen.close()
    assert _readers() == 0


def test_an_error_of_the_reader_is_raised_at_its_item() -> None:
    def items() -> Iterator[int]:
        yield 1
        yield 2
        raise InputError("chunk 2 is bad")

    got: list[int] = []

    def consume() -> None:
        for item in prefetched(items()):
            got.append(item)

    with pytest.raises(InputError, match="chunk 2 is bad"):
        consume()
    assert got == [1, 2]
    assert _readers() == 0


def test_stopping_early_closes_the_source_in_the_reader() -> None:
    closed: list[str] = []

    def items() -> Iterator[int]:
        try:
            yield from range(1000)
        finally:
            closed.append(threading.current_thread().name)

    for item in prefetched(items()):
        if item == 3:
            break
    assert closed == ["quaderr-prefetch"]
    assert _readers() == 0


@pytest.mark.parametrize("depth", [0, -1, 1.5, True, None])
def test_bad_depth_is_refused(depth: object) -> None:
    with pytest.raises(InputError, match="depth must be an integer >= 1"):
        next(prefetched([1, 2], depth=depth))  # type: ignore[arg-type]


def test_cli_streaming_reports_a_bad_row_of_a_later_chunk(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    # the error comes from the reader thread; the CLI still prints one line and exits 2
    lines = FIT.read_text().splitlines()
    row = len(lines) - 20
    lines[row] = lines[row].replace(lines[row].split(",")[7], "oops", 1)
    bad = tmp_path / "bad.csv"
    bad.write_text("\n".join(lines) + "\n")
    monkeypatch.setattr(calibrate_cmd, "_STREAM_BYTES", 0)
    monkeypatch.setattr(calibrate_cmd, "_CHUNK_SAMPLES", 50)
    monkeypatch.setenv("QUADERR_PREFETCH", "1")
    assert main(["calibrate", str(bad), "--preset", "rm44", "-o", str(tmp_path / "c.json")]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1
    assert "oops" in err
    assert str(bad) in err
    assert "Traceback" not in err
    assert not (tmp_path / "c.json").exists()
    assert _readers() == 0



def test_cli_gives_the_same_files_with_and_without_the_reader_thread(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.setattr(calibrate_cmd, "_STREAM_BYTES", 0)
    monkeypatch.setattr(calibrate_cmd, "_CHUNK_SAMPLES", 97)
    outputs = []
    started = []
    monkeypatch.setattr(calibrate_cmd, "prefetched",
                        lambda items: started.append(1) or prefetched(items))
    for flag in ("1", "0"):
        monkeypatch.setenv("QUADERR_PREFETCH", flag)
        cal = tmp_path / f"c{flag}.json"
        assert main(["calibrate", str(FIT), "--preset", "rm44", "-o", str(cal)]) == 0
        outputs.append((cal.read_text(), capsys.readouterr().out.replace(cal.name, "c.json")))
        if flag == "1":
            count = len(started)
            assert count >= 2  # the fit pass and the assessment pass
    assert outputs[0] == outputs[1]
    assert len(started) == count  # QUADERR_PREFETCH=0: no reader thread
    monkeypatch.delenv("QUADERR_PREFETCH")
    assert main(["calibrate", str(FIT), "--preset", "rm44", "-o", str(tmp_path / "d.json")]) == 0
    assert len(started) == count  # off by default
