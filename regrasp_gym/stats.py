"""Summaries of the comparison's results: per-cell success rates with Wilson intervals, times, failures."""

from __future__ import annotations

from collections import Counter
from dataclasses import dataclass, field

import numpy as np

Z95 = 1.959963984540054  # the standard normal's 97.5% quantile


def wilson_interval(successes: int, n: int, z: float = Z95) -> tuple[float, float]:
    """The Wilson score interval (low, high) of a binomial proportion; (0, 1) when n is 0."""
    if n < 0 or not 0 <= successes <= n:
        raise ValueError(f"need 0 <= successes <= n, got {successes} of {n}")
    if n == 0:
        return 0.0, 1.0
    p = successes / n
    denom = 1.0 + z * z / n
    centre = (p + z * z / (2 * n)) / denom
    half = z * np.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / denom
    # At p = 0 or 1 the bound is exact, not off by rounding.
    return (0.0 if successes == 0 else float(centre - half)), (1.0 if successes == n else float(centre + half))


@dataclass
class CellStats:
    """One planner in one cell: trials, successes, the rate and its 95% interval, times (s), failure counts."""

    n: int
    successes: int
    low: float
    high: float
    planning_time: float  # mean over the successful trials (nan without any)
    planning_time_all: float  # mean over every trial
    execution_time: float  # mean robot time of the successful plans
    failures: Counter = field(default_factory=Counter)
    # Hand-over (configuration, master) tries over the trials: rejected by why, and searched.
    rejected: Counter = field(default_factory=Counter)
    searched: int = 0

    @property
    def rate(self) -> float:
        return self.successes / self.n if self.n else float("nan")


def summarise(rows: list[dict]) -> dict[tuple, CellStats]:
    """CellStats per (object, init, goal, planner) from result rows."""
    groups: dict[tuple, list] = {}
    for r in rows:
        groups.setdefault((r["object"], r["init"], r["goal"], r["planner"]), []).append(r)
    out = {}
    for key, rs in groups.items():
        ok = [r for r in rs if r["success"]]
        k, n = len(ok), len(rs)
        lo, hi = wilson_interval(k, n)
        mean = lambda v: float(np.mean(v)) if len(v) else float("nan")  # noqa: E731
        out[key] = CellStats(n, k, lo, hi, mean([r["planning_time"] for r in ok]),
                             mean([r["planning_time"] for r in rs]), mean([r["execution_time"] for r in ok]),
                             Counter(r["failure"] for r in rs if not r["success"]),
                             Counter({k: sum(r[f"rejected_{k}"] for r in rs) for k in ("grasps", "hands", "arms")}),
                             sum(r["handovers_tried"] for r in rs))
    return out


def verdict(dual: CellStats, single: CellStats, margin: float = 0.05) -> int:
    """+1 where dual-arm regrasp succeeds more often than single-arm by over ``margin``, -1 where less, else 0."""
    d = dual.rate - single.rate
    return 1 if d > margin else -1 if d < -margin else 0


def significant(a: CellStats, b: CellStats) -> bool:
    """Whether two cells' 95% intervals are disjoint."""
    return a.low > b.high or b.low > a.high
