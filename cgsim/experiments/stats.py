"""Confidence intervals for sweep reports: Wilson for rates, Student t or bootstrap for means."""

from __future__ import annotations

import math
from dataclasses import dataclass
from enum import StrEnum

import numpy as np
from scipy import stats as _stats


class MeanMethod(StrEnum):
    """How :func:`mean_interval` makes the interval of a mean."""

    T = "t"
    """Student t: symmetric, assumes a roughly normal mean."""
    BOOTSTRAP = "bootstrap"
    """Seeded percentile bootstrap: stays inside the values' range (an SPL in [0, 1])."""


@dataclass(frozen=True)
class Estimate:
    """A point estimate with a two-sided confidence interval over ``n`` samples."""

    value: float
    low: float
    high: float
    n: int

    def format(self, digits: int = 2, percent: bool = False) -> str:
        """'0.73 [0.52, 0.87]' (or '73% [52, 87]'); a dash when there are no samples."""
        if self.n == 0 or not math.isfinite(self.value):
            return "–"
        if percent:
            return f"{100 * self.value:.0f}% [{100 * self.low:.0f}, {100 * self.high:.0f}]"
        return f"{self.value:.{digits}f} [{self.low:.{digits}f}, {self.high:.{digits}f}]"

    def to_dict(self) -> dict[str, float | int]:
        return {"value": self.value, "low": self.low, "high": self.high, "n": self.n}


EMPTY = Estimate(math.nan, math.nan, math.nan, 0)


def wilson_interval(successes: int, n: int, confidence: float = 0.95) -> Estimate:
    """Wilson score interval of a binomial rate; well behaved at 0 and n successes."""
    if n == 0:
        return EMPTY
    if not 0 <= successes <= n:
        raise ValueError(f"successes must lie in [0, n={n}], got {successes}")
    z = float(_stats.norm.ppf(0.5 + confidence / 2))
    p = successes / n
    denom = 1 + z * z / n
    centre = (p + z * z / (2 * n)) / denom
    half = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / denom
    return Estimate(p, max(0.0, centre - half), min(1.0, centre + half), n)


def mean_interval(
    values: np.ndarray | list[float],
    confidence: float = 0.95,
    method: str = MeanMethod.T,
    n_boot: int = 2000,
    seed: int = 0,
) -> Estimate:
    """Mean with a t interval (``method="t"``) or a seeded percentile bootstrap ("bootstrap").

    Non-finite values are dropped (an unreachable goal's inf shortest path, a missing metric).
    """
    x = np.asarray(values, dtype=float)
    x = x[np.isfinite(x)]
    n = int(x.size)
    if n == 0:
        return EMPTY
    mean = float(x.mean())
    if n == 1:
        return Estimate(mean, mean, mean, 1)
    if method == "t":
        half = (
            float(_stats.t.ppf(0.5 + confidence / 2, n - 1)) * float(x.std(ddof=1)) / math.sqrt(n)
        )
        return Estimate(mean, mean - half, mean + half, n)
    if method == "bootstrap":
        rng = np.random.default_rng(seed)
        means = x[rng.integers(0, n, size=(n_boot, n))].mean(axis=1)
        alpha = (1 - confidence) / 2
        low, high = np.quantile(means, [alpha, 1 - alpha])
        return Estimate(mean, float(low), float(high), n)
    raise ValueError(f"method must be 't' or 'bootstrap', got {method!r}")
