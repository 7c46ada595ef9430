"""Tolerances of a budget spec: the three distributions, their boxes, and correlations.

``uniform = [lo, hi]`` (offsets from nominal), ``normal = sigma`` and ``truncnormal =
[sigma, limit]``; for the worst case ``normal`` counts as ``+-3 sigma`` and ``truncnormal`` as
``+-limit``.  Correlations are pairs of keys with a coefficient, the latent correlations of a
Gaussian copula (see :meth:`quaderr.budget.BudgetSpec.sample`).
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any, Literal

import numpy as np
from numpy.typing import NDArray
from scipy import special, stats

from quaderr._errors import InputError

__all__ = ["Kind", "Tolerance", "number", "parse_correlations", "parse_tolerance", "psd_sqrt"]

FloatArray = NDArray[np.float64]
Kind = Literal["uniform", "normal", "truncnormal"]


@dataclass(frozen=True)
class Tolerance:
    """One toleranced key: its distribution, as an offset from nominal in the key's units.

    Attributes
    ----------
    kind : "uniform", "normal" or "truncnormal"
    lo, hi : float
        ``uniform``: the interval; otherwise the worst-case box (``-+3 sigma`` for
        ``normal``, ``-+limit`` for ``truncnormal``).
    sigma : float
        Standard deviation of ``normal`` / ``truncnormal`` (0 for ``uniform``).
    limit : float
        Truncation of ``truncnormal`` (``3 sigma`` for ``normal``, ``max(|lo|, |hi|)`` for
        ``uniform``).
    """

    kind: Kind
    lo: float
    hi: float
    sigma: float = 0.0
    limit: float = 0.0

    @property
    def bounds(self) -> tuple[float, float]:
        """The worst-case interval ``(lo, hi)`` of offsets."""
        return self.lo, self.hi

    def scaled(self, factor: float) -> Tolerance:
        """The tolerance scaled by ``factor`` (``[s lo, s hi]``, ``s sigma``, ``s limit``)."""
        s = float(factor)
        return Tolerance(self.kind, s * self.lo, s * self.hi, s * self.sigma, s * self.limit)

    @classmethod
    def symmetric(cls, half_width: float) -> Tolerance:
        """A uniform tolerance ``[-t, t]``."""
        t = float(half_width)
        return cls("uniform", -t, t, 0.0, t)

    def ppf(self, u: FloatArray) -> FloatArray:
        """Offsets for uniform variates ``u`` in (0, 1): the inverse distribution function."""
        if self.kind == "uniform":
            return self.lo + (self.hi - self.lo) * u
        if self.sigma == 0.0:
            return np.zeros_like(u)
        if self.kind == "normal":
            return self.sigma * special.ndtri(u)
        a = self.limit / self.sigma
        if a == 0.0:
            return np.zeros_like(u)
        return np.asarray(self.sigma * stats.truncnorm.ppf(u, -a, a), dtype=np.float64)

    def describe(self) -> dict[str, Any]:
        """The TOML form: ``{"uniform": [lo, hi]}``, ``{"normal": s}``, ``{"truncnormal": ..}``."""
        if self.kind == "uniform":
            return {"uniform": [self.lo, self.hi]}
        if self.kind == "normal":
            return {"normal": self.sigma}
        return {"truncnormal": [self.sigma, self.limit]}


def number(value: Any, key: str) -> float:
    """A finite real number (not a bool), else InputError naming ``key``."""
    if isinstance(value, bool) or not isinstance(value, int | float):
        raise InputError(f"{key} must be a number, got {value!r}")
    number = float(value)
    if not math.isfinite(number):
        raise InputError(f"{key} must be finite, got {value!r}")
    return number


def parse_tolerance(key: str, raw: Any) -> Tolerance:
    """The :class:`Tolerance` of ``tolerances.<key>`` (InputError naming the key when bad)."""
    where = f"tolerances.{key}"
    if not isinstance(raw, Mapping):
        raise InputError(
            f"{where} must be a table like {{ uniform = [lo, hi] }}, {{ normal = sigma }} or "
            f"{{ truncnormal = [sigma, limit] }}, got {raw!r}"
        )
    kinds = [k for k in raw if k in ("uniform", "normal", "truncnormal")]
    unknown = [k for k in raw if k not in ("uniform", "normal", "truncnormal")]
    if unknown:
        raise InputError(
            f"{where}.{unknown[0]}: unknown distribution; use uniform, normal or truncnormal"
        )
    if len(kinds) != 1:
        raise InputError(f"{where} must give exactly one distribution, got {sorted(raw)}")
    kind = kinds[0]
    value = raw[kind]
    if kind == "normal":
        sigma = number(value, f"{where}.normal")
        if sigma < 0:
            raise InputError(f"{where}.normal: sigma must be >= 0, got {sigma!r}")
        return Tolerance("normal", -3.0 * sigma, 3.0 * sigma, sigma, 3.0 * sigma)
    if not isinstance(value, Sequence) or isinstance(value, str) or len(value) != 2:
        form = "[lo, hi]" if kind == "uniform" else "[sigma, limit]"
        raise InputError(f"{where}.{kind} must be a pair {form}, got {value!r}")
    first = number(value[0], f"{where}.{kind}[0]")
    second = number(value[1], f"{where}.{kind}[1]")
    if kind == "uniform":
        if first > second:
            raise InputError(f"{where}.uniform: lo > hi ({first!r} > {second!r})")
        return Tolerance("uniform", first, second, 0.0, max(abs(first), abs(second)))
    if first < 0:
        raise InputError(f"{where}.truncnormal: sigma must be >= 0, got {first!r}")
    if second < 0:
        raise InputError(f"{where}.truncnormal: limit must be >= 0, got {second!r}")
    return Tolerance("truncnormal", -second, second, first, second)


def parse_correlations(
    raw: Any, keys: tuple[str, ...]
) -> tuple[tuple[tuple[str, str, float], ...], FloatArray | None]:
    """Pairs ``(key, key, coefficient)`` and the correlation matrix over ``keys``.

    Raises InputError for unknown or repeated keys, coefficients outside [-1, 1], or a matrix
    that is not positive semi-definite.
    """
    if raw is None:
        return (), None
    if not isinstance(raw, Sequence) or isinstance(raw, str):
        raise InputError(f"correlations must be a list of [key, key, coefficient], got {raw!r}")
    pairs: list[tuple[str, str, float]] = []
    index = {k: i for i, k in enumerate(keys)}
    matrix = np.eye(len(keys))
    for n, item in enumerate(raw):
        where = f"correlations[{n}]"
        if isinstance(item, Mapping):
            extra = sorted(set(item) - {"pair", "coefficient"})
            if extra:
                raise InputError(f"{where}.{extra[0]}: unknown field; use pair and coefficient")
            pair = item.get("pair")
            coefficient = item.get("coefficient")
            if not isinstance(pair, Sequence) or isinstance(pair, str) or len(pair) != 2:
                raise InputError(f"{where}.pair must be [key, key], got {pair!r}")
            a, b = pair
        elif isinstance(item, Sequence) and not isinstance(item, str) and len(item) == 3:
            a, b, coefficient = item
        else:
            raise InputError(f"{where} must be [key, key, coefficient], got {item!r}")
        for name in (a, b):
            if name not in index:
                raise InputError(
                    f"{where}: {name!r} is not a toleranced key (toleranced: {list(keys)})"
                )
        if a == b:
            raise InputError(f"{where}: a key cannot be correlated with itself ({a!r})")
        rho = number(coefficient, f"{where} coefficient")
        if not -1.0 <= rho <= 1.0:
            raise InputError(f"{where} coefficient must be in [-1, 1], got {rho!r}")
        i, j = index[a], index[b]
        if matrix[i, j] != 0.0:
            raise InputError(f"{where}: the pair ({a!r}, {b!r}) is given twice")
        matrix[i, j] = matrix[j, i] = rho
        pairs.append((str(a), str(b), rho))
    if not pairs:
        return (), None
    eigen = np.linalg.eigvalsh(matrix)
    if eigen.min() < -1e-12:
        raise InputError(
            f"correlations: the correlation matrix is not positive semi-definite "
            f"(smallest eigenvalue {eigen.min():.3g})"
        )
    matrix.setflags(write=False)
    return tuple(pairs), matrix


def psd_sqrt(matrix: FloatArray) -> FloatArray:
    """A square root ``L`` with ``L L^T = matrix`` (Cholesky, or eigen for singular ones)."""
    try:
        return np.asarray(np.linalg.cholesky(matrix), dtype=np.float64)
    except np.linalg.LinAlgError:
        w, v = np.linalg.eigh(matrix)
        return np.asarray(v * np.sqrt(np.clip(w, 0.0, None)), dtype=np.float64)
