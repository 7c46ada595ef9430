"""Warning classes of the package."""

from __future__ import annotations

__all__ = ["QuaderrWarning"]


class QuaderrWarning(UserWarning):
    """Numerical trouble that does not stop a computation (partial arc, ill-conditioned fit)."""
