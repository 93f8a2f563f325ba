"""What bounds the comparison experiment: planning, the judge, and pybullet's own calls within the judge.

    python benchmarks/judge_floor.py [--objects t_tube l_block box_part] [--trials 2] [--workers 2] [--seed 0]

The comparison's own trials (``regrasp compare``'s grid and seeds, ``--trials`` per cell) are
planned and judged one by one in this process, as a worker does, with a warm cache. Every
pybullet function is timed while they run; the planners never call pybullet, so what is
timed is the judge's. Printed per object and planner: the plans, the mean planning and
judging seconds per plan, pybullet's share of the judge, and pybullet calls per plan. Then
the full experiment (100 trials per cell on every object: 14,400 plans) on ``--workers``
perfectly parallel workers, at these means: the time pybullet's calls alone would take, the
judge alone, and planning plus judge, against the issue's 10 minutes.
"""

from __future__ import annotations

import argparse
import sys
from collections import defaultdict

import numpy as np

from arguments import object_source
from planners.objects import BUILTIN_OBJECTS, load_object
from planners.prepare import prepare_object
from regrasp_gym.experiment import CompareConfig, TrialRunner, make_trials
from step_timing import PybulletTimer

FULL_TRIALS = 100  # the full experiment's trials per cell


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--objects", nargs="+", type=object_source, default=list(BUILTIN_OBJECTS))
    ap.add_argument("--trials", type=int, default=2, help="trials per cell (the full experiment has 100)")
    ap.add_argument("--workers", type=int, default=2, help="workers the full experiment is projected on")
    ap.add_argument("--seed", type=int, default=0)
    args = ap.parse_args()
    if args.trials < 1 or args.workers < 1:
        ap.error("--trials and --workers must be at least 1")
    config = CompareConfig(objects=tuple(args.objects), trials=args.trials, seed=args.seed)
    runner = TrialRunner(config.planners)
    timer = PybulletTimer()
    rows = defaultdict(list)  # (object, planner) -> (planning s, judge s, pybullet s, pybullet calls)
    try:
        for obj in config.objects:
            trials = make_trials(obj, len(prepare_object(load_object(obj)).placements), config)
            print(f"{obj}: {len(trials)} trials x {len(config.planners)} planners ...", file=sys.stderr, flush=True)
            for trial in trials:
                for name in config.planners:
                    s, c = timer.seconds, timer.calls
                    timer.install()
                    try:
                        row = runner.run_one(trial, name)
                    finally:
                        timer.remove()
                    rows[(obj, name)].append((row["planning_time"], row["validation_time"], timer.seconds - s,
                                              timer.calls - c))
    finally:
        runner.close()
    print("| object | planner | plans | planning (s/plan) | judge (s/plan) | pybullet in the judge (s/plan) | "
          "pybullet's share of the judge | pybullet calls per plan |")
    print("|---|---|---:|---:|---:|---:|---:|---:|")
    for (obj, name), r in rows.items():
        plan_t, judge_t, pb_t, calls = np.mean(np.array(r), axis=0)
        print(f"| {obj} | {name} | {len(r)} | {plan_t:.3f} | {judge_t:.3f} | {pb_t:.3f} | "
              f"{pb_t / max(judge_t, 1e-12):.0%} | {calls:.0f} |")
    every = np.array([x for r in rows.values() for x in r])
    full = FULL_TRIALS * len(every) / args.trials  # the full experiment's plans on these objects
    minutes = lambda per_plan: full * per_plan / args.workers / 60  # noqa: E731
    plan_t, judge_t, pb_t, _ = every.mean(axis=0)
    print(f"\nThe full experiment ({full:,.0f} plans) on {args.workers} perfectly parallel workers, at these means: "
          f"pybullet's calls in the judge alone {minutes(pb_t):.1f} min, the judge alone {minutes(judge_t):.1f} min, "
          f"planning and judge {minutes(plan_t + judge_t):.1f} min (the issue's target: 10 min)")


if __name__ == "__main__":
    main()
