"""The Hypothesis profile follows the CI environment variable (see tests/conftest.py)."""

from __future__ import annotations

import os

from hypothesis import settings

from conftest import HYPOTHESIS_EXAMPLES


def test_profile_is_chosen_by_the_environment():
    current = settings()
    assert current.max_examples == HYPOTHESIS_EXAMPLES
    assert current.deadline is None
    chosen = os.environ.get("HYPOTHESIS_PROFILE") or ("ci" if os.environ.get("CI") else "dev")
    if chosen == "ci":
        # reproducible: the same examples on every run, nothing read from or written to a database
        assert current.derandomize is True
        assert current.database is None
    elif chosen == "dev":
        assert current.derandomize is False
