"""The comparison experiment's wall time and throughput per planner, validated and not.

    python benchmarks/bench_compare.py [--trials 100] [--workers 2] [--out DIR] [--objects ...]

Runs ``regrasp compare`` (resuming DIR if it holds part of the same run) on the three
objects' 4 x 4 grids with the single-arm, dual-arm and mixed planners, every plan played
back in pybullet, and prints the wall time of all the runs that made the table, plans per
second overall and, per planner, the mean planning and playback seconds and plans per
second per worker. ``--compare-unvalidated N`` also times N trials per cell with playback
off, side by side. The full experiment (100 trials: 14,400 plans) targets <= 30 minutes on
2 cores.
"""

from __future__ import annotations

import argparse
import json
import tempfile
from pathlib import Path

import numpy as np

from planners.objects import BUILTIN_OBJECTS
from regrasp_gym.experiment import CONFIG, RESULTS, CompareConfig, read_results, run_compare
from arguments import object_source


def summary(out: Path, label: str) -> None:
    blob = json.loads((out / CONFIG).read_text())
    rows = read_results(out / RESULTS)
    wall = sum(r["wall_time"] for r in blob["runs"])
    workers = blob["runs"][-1]["workers"]
    print(f"\n{label}: {len(rows)} plans in {wall:.0f} s wall ({wall / 60:.1f} min) on {workers} workers: "
          f"{len(rows) / wall:.1f} plans per second\n")
    print("| planner | plans | success | mean planning (s) | mean playback (s) | plans per second per worker |")
    print("|---|---:|---:|---:|---:|---:|")
    for p in blob["config"]["planners"]:
        rs = [r for r in rows if r["planner"] == p]
        plan_t, val_t = np.mean([r["planning_time"] for r in rs]), np.mean([r["validation_time"] for r in rs])
        print(f"| {p} | {len(rs)} | {np.mean([r['success'] for r in rs]):.1%} | {plan_t:.3f} | {val_t:.3f} | "
              f"{1 / (plan_t + val_t):.1f} |")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--trials", type=int, default=100)
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--objects", nargs="+", type=object_source, default=list(BUILTIN_OBJECTS))
    ap.add_argument("--out", help="the validated run's results folder, resumed if there (default: a temporary one)")
    ap.add_argument("--compare-unvalidated", type=int, default=0, metavar="N",
                    help="also run N trials per cell without playback")
    args = ap.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(args.out) if args.out else Path(tmp) / "validated"
        run_compare(CompareConfig(objects=tuple(args.objects), trials=args.trials), out, workers=args.workers)
        summary(out, "validated")
        if args.compare_unvalidated:
            plain = Path(tmp) / "unvalidated"
            run_compare(CompareConfig(objects=tuple(args.objects), trials=args.compare_unvalidated, validate=False),
                        plain, workers=args.workers)
            summary(plain, "not validated")


if __name__ == "__main__":
    main()
