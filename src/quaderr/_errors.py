"""Error classes of the package, shared by every wing.

:class:`InputError` is what validation at a public entry point raises: the caller gave an
argument that is not acceptable, and the message names the argument and the value.  The CLI
maps it (and file errors) to one line on stderr and exit code 2; any other exception is a bug.
"""

from __future__ import annotations

__all__ = ["InputError"]


class InputError(ValueError):
    """Bad input to a public function: the message names the argument and the value."""
