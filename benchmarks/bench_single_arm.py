"""Single-arm regrasp planning time and success over all placement pairs with random yaws.

    python benchmarks/bench_single_arm.py [--yaws 20] [--seed 0] [--objects t_tube l_block box_part]

For each object and each (initial placement, goal placement) pair, ``--yaws`` tasks with
random initial and goal yaws at the work spot; planning time includes IK, graph building,
search and motion planning (grasps and placements come from the disk cache, as they do
for every task after the first). The paper reports up to 10 s for its graph search alone.
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from planners.objects import BUILTIN_OBJECTS, load_object
from planners.prepare import prepare_object
from planners.regrasp import SingleArmPlanner
from planners.tasks import Task
from arguments import object_source


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--yaws", type=int, default=20)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--objects", nargs="+", type=object_source, default=list(BUILTIN_OBJECTS))
    args = ap.parse_args()
    print("| object | tasks | solved | median (s) | p95 (s) | median IK (s) | median motion (s) | failures |")
    print("|---|---:|---:|---:|---:|---:|---:|---|")
    everything = []
    for name in args.objects:
        prepared = prepare_object(load_object(name))
        planner = SingleArmPlanner(prepared)
        rng = np.random.default_rng(args.seed)
        n = len(prepared.placements)
        rows = []
        for i in range(n):
            for j in range(n):
                for _ in range(args.yaws):
                    task = Task(i, j, float(rng.uniform(-np.pi, np.pi)), float(rng.uniform(-np.pi, np.pi)))
                    t = time.perf_counter()
                    plan = planner.plan(task, np.random.default_rng(rng.integers(2**31)))
                    rows.append((plan.success, time.perf_counter() - t, plan.timing["ik"], plan.timing["motion"],
                                 plan.failure))
        everything += rows
        ok = np.array([r[0] for r in rows])
        t = np.array([r[1] for r in rows])
        fails = {}
        for r in rows:
            if r[4]:
                fails[r[4]] = fails.get(r[4], 0) + 1
        print(f"| {name} | {len(rows)} | {ok.mean():.0%} | {np.median(t):.2f} | {np.percentile(t, 95):.2f} | "
              f"{np.median([r[2] for r in rows]):.2f} | {np.median([r[3] for r in rows]):.2f} | "
              f"{', '.join(f'{k} {v}' for k, v in sorted(fails.items())) or '-'} |")
    t = np.array([r[1] for r in everything])
    print(f"\nall: {len(t)} tasks, median {np.median(t):.2f} s, p95 {np.percentile(t, 95):.2f} s")


if __name__ == "__main__":
    main()
