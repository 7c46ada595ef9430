"""The Typer application and the entry point shared by all commands."""

from __future__ import annotations

import sys
from collections.abc import Sequence

import typer

app = typer.Typer(
    name="quaderr",
    help="Exact angle error of atan2 on distorted quadrature signals.",
    add_completion=False,
    pretty_exceptions_enable=False,
    no_args_is_help=True,
)


class CliError(Exception):
    """A problem with the user's input, reported as one line on stderr with exit code 2."""


@app.callback()
def _root() -> None:
    """Exact angle error of atan2 on distorted quadrature signals."""


def _one_line(message: str) -> str:
    return " ".join(str(message).split())


def _is_usage_error(exc: BaseException) -> bool:
    """A click usage error (typer vendors click as a private module, so test by duck type)."""
    return hasattr(exc, "format_message") and hasattr(exc, "exit_code")


def main(argv: Sequence[str] | None = None) -> int:
    """Run the CLI; bad input gives one line on stderr and exit code 2, never a traceback."""
    args = list(sys.argv[1:] if argv is None else argv)
    try:
        result = app(args=args, prog_name="quaderr", standalone_mode=False)
    except typer.Exit as exc:
        return int(exc.exit_code)
    except typer.Abort:
        print("quaderr: aborted", file=sys.stderr)
        return 1
    except (CliError, ValueError, TypeError, OSError) as exc:
        print(f"quaderr: error: {_one_line(str(exc))}", file=sys.stderr)
        return 2
    except Exception as exc:
        if type(exc).__name__ == "NoArgsIsHelpError":  # typer has already shown the help
            return 0
        if _is_usage_error(exc):
            message = exc.format_message()  # type: ignore[attr-defined]
            print(f"quaderr: error: {_one_line(message)}", file=sys.stderr)
            return 2
        raise
    return int(result) if isinstance(result, int) else 0
