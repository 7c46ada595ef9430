"""The Typer application and the entry point shared by all commands."""

from __future__ import annotations

import os
import sys
import traceback
from collections.abc import Sequence

import typer

from quaderr._errors import InputError

app = typer.Typer(
    name="quaderr",
    help="Exact angle error of atan2 on distorted quadrature signals.",
    add_completion=False,
    pretty_exceptions_enable=False,
    no_args_is_help=True,
)


class CliError(InputError):
    """A problem with the user's input, reported as one line on stderr with exit code 2."""


#: Set to 1 to see the traceback of an internal error instead of the short message.
DEBUG_VARIABLE = "QUADERR_DEBUG"
#: Where an internal error should be reported.
REPORT_TO = "the quaderr issue tracker"


@app.callback()
def _root() -> None:
    """Exact angle error of atan2 on distorted quadrature signals."""


def _one_line(message: str) -> str:
    return " ".join(str(message).split())


def _is_usage_error(exc: BaseException) -> bool:
    """A click usage error (typer vendors click as a private module, so test by duck type)."""
    return hasattr(exc, "format_message") and hasattr(exc, "exit_code")


def _bug(exc: BaseException) -> int:
    """An exception that is not the user's fault: a short report request, exit code 1."""
    if os.environ.get(DEBUG_VARIABLE, "") not in ("", "0"):
        traceback.print_exception(exc, file=sys.stderr)
    else:
        print(
            f"quaderr: internal error ({type(exc).__name__}: {_one_line(str(exc))}); this is a "
            f"bug, please report it to {REPORT_TO} with the command line "
            f"({DEBUG_VARIABLE}=1 shows the traceback)",
            file=sys.stderr,
        )
    return 1


def main(argv: Sequence[str] | None = None) -> int:
    """Run the CLI and return its exit code.

    Exit codes: 0 success; 2 bad input (:class:`quaderr.InputError`, which includes the
    recording reader's errors, a usage error of the command line, or a file that cannot be
    read or written: ``OSError``), reported as one line on stderr; 1 anything else, which is a
    bug: a short message asks for a report, and ``QUADERR_DEBUG=1`` shows the traceback.
    """
    args = list(sys.argv[1:] if argv is None else argv)
    try:
        result = app(args=args, prog_name="quaderr", standalone_mode=False)
    except typer.Exit as exc:
        return int(exc.exit_code)
    except typer.Abort:
        print("quaderr: aborted", file=sys.stderr)
        return 1
    except KeyboardInterrupt:
        print("quaderr: interrupted", file=sys.stderr)
        return 130
    except (InputError, OSError) as exc:
        print(f"quaderr: error: {_one_line(str(exc))}", file=sys.stderr)
        return 2
    except Exception as exc:
        if type(exc).__name__ == "NoArgsIsHelpError":  # typer has already shown the help
            return 0
        if _is_usage_error(exc):
            message = exc.format_message()  # type: ignore[attr-defined]
            print(f"quaderr: error: {_one_line(message)}", file=sys.stderr)
            return 2
        return _bug(exc)
    return int(result) if isinstance(result, int) else 0
