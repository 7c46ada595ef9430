"""CLI exit codes: bad input (InputError, file errors) is one line and exit 2; anything else is
a bug, exit 1 with a request for a report, and its traceback only with QUADERR_DEBUG=1."""

from __future__ import annotations

from pathlib import Path

import pytest

import quaderr
from quaderr import InputError
from quaderr.cli import main
from quaderr.sensor import RecordingError
from quaderr.sensor import analysis as analysis_module

DATA = Path(__file__).parent / "data" / "rm44"


def _analyze_raising(monkeypatch: pytest.MonkeyPatch, exc: BaseException) -> None:
    def boom(*args: object, **kwargs: object) -> None:
        raise exc

    monkeypatch.setattr(analysis_module, "analyze_recording", boom)


def test_input_error_is_exported_and_is_a_value_error():
    assert "InputError" in quaderr.__all__
    assert issubclass(InputError, ValueError)
    assert issubclass(RecordingError, InputError)
    assert issubclass(quaderr.paper.DomainError, InputError)


@pytest.mark.parametrize(
    "exc",
    [InputError("harmonics must be >= 1, got 0"), RecordingError("x.csv line 3: bad value"),
     PermissionError(13, "Permission denied", "x.csv"), FileNotFoundError("no such file")],
)
def test_bad_input_and_file_errors_are_one_line_exit_2(monkeypatch, tmp_path, capsys, exc):
    _analyze_raising(monkeypatch, exc)
    code = main(["analyze", str(DATA / "xs_000u.csv"), "--preset", "rm44",
                 "--out", str(tmp_path / "o")])
    err = capsys.readouterr().err
    assert code == 2
    assert len(err.strip().splitlines()) == 1
    assert err.startswith("quaderr: error: ")
    assert "internal error" not in err


@pytest.mark.parametrize(
    "exc", [ValueError("math domain error"), TypeError("unsupported operand"), ZeroDivisionError()]
)
def test_anything_else_is_a_bug_exit_1(monkeypatch, tmp_path, capsys, exc):
    monkeypatch.delenv("QUADERR_DEBUG", raising=False)
    _analyze_raising(monkeypatch, exc)
    code = main(["analyze", str(DATA / "xs_000u.csv"), "--preset", "rm44",
                 "--out", str(tmp_path / "o")])
    err = capsys.readouterr().err
    assert code == 1
    lines = err.strip().splitlines()
    assert len(lines) == 1
    assert "internal error" in lines[0]
    assert type(exc).__name__ in lines[0]
    assert "please report" in lines[0]
    assert "Traceback" not in err


def test_debug_variable_shows_the_traceback(monkeypatch, tmp_path, capsys):
    monkeypatch.setenv("QUADERR_DEBUG", "1")
    _analyze_raising(monkeypatch, ZeroDivisionError("division by zero"))
    code = main(["analyze", str(DATA / "xs_000u.csv"), "--preset", "rm44",
                 "--out", str(tmp_path / "o")])
    err = capsys.readouterr().err
    assert code == 1
    assert "Traceback" in err
    assert "ZeroDivisionError: division by zero" in err


def test_a_real_recording_error_is_exit_2(tmp_path, capsys):
    bad = tmp_path / "bad.csv"
    bad.write_text("sin,cos,reference\n0.1,0.9,0.0\n0.2,oops,0.1\n")
    code = main(["analyze", str(bad), "--columns", "sin=sin,cos=cos,reference=reference",
                 "--out", str(tmp_path / "o")])
    err = capsys.readouterr().err
    assert code == 2
    assert len(err.strip().splitlines()) == 1
    assert "oops" in err or "line 3" in err
