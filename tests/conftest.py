"""Shared fixtures: the seeded random population used by the cross-checks."""

from __future__ import annotations

import sys
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).parent))

from population import random_population
from quaderr import Distortion

POPULATION_SIZE = 10_000


@pytest.fixture(scope="session")
def population() -> Distortion:
    """10^4 random combined distortions (all winding classes, input harmonics)."""
    return random_population(POPULATION_SIZE)
