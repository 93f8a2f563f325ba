"""The tie-aware oracle of the arm-count decision: which modes are right for a task planned with K seeds.

One plan per mode makes a coin toss of many labels: the planners are randomised (IK seeds,
RRT), and where both modes succeed the faster one often changes with the seed. So every
task is planned with K planner seeds per mode (``regrasp compare --planner-seeds K``), and a
mode is a right answer when

1. it succeeds at least as often as the other mode over the K seeds (it succeeds
   whenever the other does), and
2. its mean robot time over its successful seeds is no worse than the other's by more
   than the seed spread: the larger of the two modes' standard deviations of robot time
   over their successful seeds (zero for a mode with fewer than two).

Both modes can be right (a tie). Where neither is (one succeeds more often, the other is
faster by more than the spread) success comes first, as in the one-plan oracle: the mode
that succeeds more often is right. Where neither mode ever succeeds the task is not
decidable, and both are right.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .arm_count import MODES, Labels


@dataclass
class SeededOutcomes:
    """Both modes' outcomes on N tasks, each planned with K planner seeds: success (N, 2, K) bool and robot
    time (N, 2, K) s (meaningful where successful). Mode 0 single, 1 dual."""

    success: np.ndarray
    time: np.ndarray

    @classmethod
    def of(cls, arrays: dict, rows=slice(None)) -> SeededOutcomes:
        """From a dataset's ``{mode}_success_seeds`` and ``{mode}_execution_time_seeds`` arrays."""
        if f"{MODES[0]}_success_seeds" not in arrays:
            raise ValueError("this dataset has one planner seed per task; the tie-aware oracle needs several: "
                             "collect it with --planner-seeds 4")
        return cls(np.stack([arrays[f"{m}_success_seeds"][rows] for m in MODES], axis=1).astype(bool),
                   np.stack([arrays[f"{m}_execution_time_seeds"][rows] for m in MODES], axis=1).astype(float))

    @property
    def seeds(self) -> int:
        return int(self.success.shape[2])

    def rates(self) -> np.ndarray:
        """Each mode's share of successful seeds (N, 2)."""
        return self.success.mean(axis=2)

    def mean_time(self) -> np.ndarray:
        """Each mode's mean robot time (N, 2) s over its successful seeds; NaN where it never succeeds."""
        n = self.success.sum(axis=2)
        total = np.where(self.success, self.time, 0.0).sum(axis=2)
        return np.where(n > 0, total / np.maximum(n, 1), np.nan)

    def spread(self) -> np.ndarray:
        """The seed spread (N,) s: the larger of the two modes' sample standard deviations of robot time over
        their successful seeds (a mode with fewer than two counts zero)."""
        n = self.success.sum(axis=2)
        mean = np.nan_to_num(self.mean_time())[:, :, None]
        ss = np.where(self.success, (self.time - mean) ** 2, 0.0).sum(axis=2)
        std = np.where(n > 1, np.sqrt(ss / np.maximum(n - 1, 1)), 0.0)
        return std.max(axis=1)

    def right(self) -> np.ndarray:
        """(N, 2) bool: whether each mode is a right answer (see the module's rules)."""
        r, t = self.rates(), self.mean_time()
        as_often = r >= r[:, ::-1]
        both = (r > 0).all(axis=1)
        in_time = ~both[:, None] | (t <= t[:, ::-1] + self.spread()[:, None])
        right = as_often & in_time
        # A trade-off (more reliable against faster): success comes first.
        return np.where(right.any(axis=1)[:, None], right, as_often)

    def decidable(self) -> np.ndarray:
        """Tasks where some mode succeeds on some seed (N,)."""
        return self.success.any(axis=(1, 2))

    def labels(self) -> Labels:
        """Success rates as probabilities; the race where both modes succeed: 1 when only dual is right,
        0 when only single is, 0.5 for a tie."""
        right = self.right()
        r = self.rates()
        faster = np.where(right[:, 0] & right[:, 1], 0.5, right[:, 1].astype(float))
        return Labels(r, np.nan_to_num(self.mean_time()), faster, (r > 0).all(axis=1).astype(float))


def evaluate_tie_aware(choice: np.ndarray, out: SeededOutcomes) -> dict:
    """A choice per task (N,) of 0 single, 1 dual, against the tie-aware oracle.

    ``tie_accuracy``: the share of decidable tasks where the choice is a right answer.
    ``success``: the chosen modes' mean success rate; ``success_regret``: how many points it
    is below the better mode's per task. ``time_regret``: over the tasks where both modes
    succeed on some seed, the mean robot seconds the choice's mean time is above the faster
    mode's.
    """
    choice = np.asarray(choice, dtype=int)
    rows = np.arange(len(choice))
    right, d, r, t = out.right(), out.decidable(), out.rates(), out.mean_time()
    chosen = r[rows, choice]
    both = (r > 0).all(axis=1)
    lost = t[rows, choice][both] - t[both].min(axis=1)
    return {"tasks": int(len(choice)), "decidable": int(d.sum()),
            "tie_accuracy": float(right[rows, choice][d].mean()) if d.any() else float("nan"),
            "success": float(chosen.mean()), "oracle_success": float(r.max(axis=1).mean()),
            "success_regret": float(100 * (r.max(axis=1) - chosen).mean()),
            "time_regret": float(lost.mean()) if both.any() else 0.0}


def tie_aware_oracle(out: SeededOutcomes) -> np.ndarray:
    """A choice per task (N,) that is always right: dual where only dual is, else single."""
    right = out.right()
    return (right[:, 1] & ~right[:, 0]).astype(int)
