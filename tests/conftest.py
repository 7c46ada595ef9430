"""Shared fixtures (the seeded random population of the cross-checks) and Hypothesis profiles.

Kernels: the suite runs on the numpy path unless ``QUADERR_KERNELS`` says otherwise (see
below); the ``kernels`` fixture runs a test on both paths.

Hypothesis profile: ``ci`` when the environment variable ``CI`` is set (as ``.ci/run`` and
every CI service do): derandomized, so that a run is reproducible and a failure in CI is the
same failure on a laptop, with a fixed number of examples and no example database.  Otherwise
``dev``: random examples, the same count.  ``HYPOTHESIS_PROFILE=name`` overrides the choice.
"""

from __future__ import annotations

import os
import sys
from pathlib import Path

import pytest
from hypothesis import HealthCheck, settings

sys.path.insert(0, str(Path(__file__).parent))

# The suite runs on the numpy kernels unless told otherwise (QUADERR_KERNELS=numba pytest runs
# it on the compiled ones): in "auto" mode a process switches to the compiled kernels after
# 2^25 samples, so which path a test took would depend on the tests before it.  The compiled
# kernels are checked against the numpy path in tests/test_kernels.py and through the
# ``kernels`` fixture below.
os.environ.setdefault("QUADERR_KERNELS", "numpy")

from population import random_population
from quaderr import Distortion

#: Examples per property test, in CI and locally.
HYPOTHESIS_EXAMPLES = 60

settings.register_profile(
    "ci",
    derandomize=True,
    max_examples=HYPOTHESIS_EXAMPLES,
    deadline=None,
    database=None,
    print_blob=True,
    suppress_health_check=[HealthCheck.too_slow],
)
settings.register_profile("dev", max_examples=HYPOTHESIS_EXAMPLES, deadline=None)
settings.load_profile(
    os.environ.get("HYPOTHESIS_PROFILE") or ("ci" if os.environ.get("CI") else "dev")
)

POPULATION_SIZE = 10_000


@pytest.fixture(scope="session")
def population() -> Distortion:
    """10^4 random combined distortions (all winding classes, input harmonics)."""
    return random_population(POPULATION_SIZE)


@pytest.fixture(params=["numpy", "numba"])
def kernels(request: pytest.FixtureRequest) -> object:
    """Run the test once on the numpy kernels and once on the compiled (numba) ones.

    A test that compares calls of different sizes needs one path for all of them: in the
    default ``"auto"`` mode large calls take the compiled kernels and small ones numpy.
    """
    from quaderr.model._kernels import use_kernels

    if request.param == "numba":
        pytest.importorskip("numba")
    with use_kernels(request.param) as mode:
        yield mode
