"""The Typer application and the entry point shared by all commands."""

from __future__ import annotations

import sys
from collections.abc import Sequence

import click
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


def main(argv: Sequence[str] | None = None) -> int:
    """Run the CLI; bad input gives one line on stderr and exit code 2, never a traceback."""
    args = list(sys.argv[1:] if argv is None else argv)
    try:
        result = app(args=args, prog_name="quaderr", standalone_mode=False)
    except click.exceptions.NoArgsIsHelpError as exc:
        click.echo(exc.ctx.get_help() if exc.ctx else str(exc))
        return 0
    except click.exceptions.UsageError as exc:
        print(f"quaderr: error: {_one_line(exc.format_message())}", file=sys.stderr)
        return 2
    except click.exceptions.Abort:
        print("quaderr: aborted", file=sys.stderr)
        return 1
    except click.exceptions.Exit as exc:
        return int(exc.exit_code)
    except (CliError, ValueError, TypeError, OSError) as exc:
        print(f"quaderr: error: {_one_line(str(exc))}", file=sys.stderr)
        return 2
    return int(result) if isinstance(result, int) else 0
