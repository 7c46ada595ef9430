"""Seeded random populations of combined distortions for the cross-checks."""

from __future__ import annotations

import numpy as np

from quaderr import Distortion


def random_population(size: int, seed: int = 20261212) -> Distortion:
    """Combined distortions covering all three winding classes, with input harmonics.

    Offsets are occasionally large (origin outside: m = 1), the amplitude ratio is negative or
    the phase difference beyond 90 deg for some members (m = 2), and every member carries a 2nd
    harmonic in Sin and a 3rd in Cos (some of them large).
    """
    rng = np.random.default_rng(seed)
    big = rng.random(size) < 0.3
    return Distortion(
        cos_offset=rng.normal(0, 0.15, size) + big * rng.normal(0, 1.2, size),
        sin_offset=rng.normal(0, 0.15, size) + big * rng.normal(0, 1.2, size),
        cos_amplitude=rng.uniform(0.4, 1.6, size),
        sin_amplitude=rng.uniform(0.4, 1.6, size) * np.where(rng.random(size) < 0.2, -1, 1),
        cos_phase=rng.uniform(-0.8, 0.8, size),
        sin_phase=rng.uniform(-0.8, 0.8, size) + np.where(rng.random(size) < 0.1, 2.0, 0.0),
        common_cos=rng.normal(0, 0.1, size),
        common_sin=rng.normal(0, 0.1, size),
        sin_harmonics={2: (rng.uniform(0, 0.25, size), rng.uniform(-np.pi, np.pi, size))},
        cos_harmonics={3: (rng.uniform(0, 0.25, size), rng.uniform(-np.pi, np.pi, size))},
    )


#: Degenerate cases: the list of docs/theory.md 6.1 (a root on |r| = 1, i.e. the curve through
#: the origin; a vanishing coefficient; a constant signal) and the cases its sections 3.2, 3.5 and
#: 4 name (reversed orientation, the DC near 180 deg).  Near-degenerate cases at controlled
#: distances from these boundaries are in tests/edge_population.py.
DEGENERATE: dict[str, Distortion] = {
    "segment (phi_s - phi_c = 90 deg)": Distortion(sin_phase=np.pi / 2),
    "phase difference -90 deg": Distortion(sin_phase=-0.3, cos_phase=np.pi / 2 - 0.3),
    "A1 = 0": Distortion(cos_amplitude=0.0),
    "B1 = 0": Distortion(sin_amplitude=0.0),
    "A0 = A1": Distortion(cos_offset=1.0),
    "A0 = -A1": Distortion(cos_offset=-1.0),
    "B0 = B1": Distortion(sin_offset=1.0),
    "B0 = -B1": Distortion(sin_offset=-1.0),
    "A0 = B0 = A1/sqrt(2)": Distortion(cos_offset=2**-0.5, sin_offset=2**-0.5),
    "|alpha| = |beta| with offset": Distortion(sin_amplitude=0.0, cos_offset=0.3),
    "DC near 180 deg": Distortion(sin_phase=np.radians(175), cos_phase=np.radians(175)),
    "k < 0": Distortion(sin_amplitude=-0.5),
    "k = -1": Distortion(sin_amplitude=-1.0),
    "constant signal": Distortion(
        cos_amplitude=0.0, sin_amplitude=0.0, cos_offset=0.3, sin_offset=-0.2
    ),
    "Delta_c = -2 A1": Distortion(common_cos=-2.0),
    "Delta_c = -A1": Distortion(common_cos=-1.0),
    "Delta_s = -A1": Distortion(common_sin=-1.0),
    "harmonic curve through origin": Distortion(cos_offset=-0.5, cos_harmonics={2: (0.5, 0.0)}),
    "A0 = 3 A1 (origin outside)": Distortion(cos_offset=3.0),
    "pure 3rd harmonic in both": Distortion(
        cos_amplitude=0.0, sin_amplitude=0.0, cos_harmonics={3: (1.0, 0.0)},
        sin_harmonics={3: (1.0, 0.0)},
    ),
}
