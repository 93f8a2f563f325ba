"""Dual-arm and mixed regrasp: offline precomputation per object, and online planning per task.

    python benchmarks/bench_dual_arm.py [--yaws 20] [--seed 0] [--objects t_tube l_block box_part]
                                        [--planners single dual mixed] [--offline]

Offline, per object, in a fresh cache: grasps, placements and hand-over configurations
(the robot-wide hand-over position map is timed once, first), then the same again from the
disk cache, with the share of (right-hand grasp, left-hand grasp) pairs whose hands collide,
grown by the hand margin and as they are (``--offline``: this table only). Online, for each
(initial placement, goal placement) pair, ``--yaws`` tasks with
random initial and goal yaws at the work spot, the same tasks for every planner; planning
time includes IK at the two ends, graph building, search and motion planning. The paper
reports up to 10 s for IK and collision at the initial and goal placements and up to 3
minutes of hand-over graph search.
"""

from __future__ import annotations

import argparse
import os
import tempfile
import time

import numpy as np

from planners.dual import DualArmPlanner, MixedPlanner
from planners.handover import handover_map, handover_set
from planners.objects import BUILTIN_OBJECTS, load_object
from planners.prepare import prepare_object
from planners.regrasp import SingleArmPlanner
from planners.tasks import Task
from arguments import object_source


def offline(names: list[str]) -> dict:
    """Cold and cached precomputation seconds per object, in a fresh cache folder."""
    with tempfile.TemporaryDirectory() as cache:
        os.environ["REGRASP_GYM_CACHE"] = cache
        t = time.perf_counter()
        handover_map()
        print(f"hand-over position map (robot-wide, once): {time.perf_counter() - t:.1f} s cold")
        out = {}
        for name in names:
            row = []
            for _ in range(2):  # cold, then cached
                t = time.perf_counter()
                prepared = prepare_object(load_object(name))
                hs = handover_set(prepared)
                row.append(time.perf_counter() - t)
            assert prepared.loaded and hs.loaded
            out[name] = (row, prepared, hs)
        del os.environ["REGRASP_GYM_CACHE"]
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--yaws", type=int, default=20)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--objects", nargs="+", type=object_source, default=list(BUILTIN_OBJECTS))
    ap.add_argument("--planners", nargs="+", default=["single", "dual", "mixed"])
    ap.add_argument("--offline", action="store_true", help="the offline table only")
    args = ap.parse_args()
    pre = offline(args.objects)
    print("\n| object | grasps | hand-over (rotation, arm, grasp) reachable | hand pairs colliding: grown / exact "
          "| offline cold (s) | offline cached (s) |")
    print("|---|---:|---:|---|---:|---:|")
    for name, ((cold, warm), prepared, hs) in pre.items():
        print(f"| {name} | {len(prepared.grasps)} | {len(hs.rotation)} | {hs.hand_hand.mean():.1%} / "
              f"{hs.hand_hand_exact.mean():.1%} | {cold:.1f} | {warm:.3f} |")
    if args.offline:
        return
    print("\n| object | planner | tasks | solved | median (s) | p95 (s) | median motion (s) | hand-overs tried (mean) | failures |")
    print("|---|---|---:|---:|---:|---:|---:|---:|---|")
    overall: dict = {p: [] for p in args.planners}
    for name, (_, prepared, hs) in pre.items():
        make = {"single": lambda: SingleArmPlanner(prepared), "dual": lambda: DualArmPlanner(prepared, handovers=hs),
                "mixed": lambda: MixedPlanner(prepared, handovers=hs)}
        rng = np.random.default_rng(args.seed)
        n = len(prepared.placements)
        tasks = [(Task(i, j, float(rng.uniform(-np.pi, np.pi)), float(rng.uniform(-np.pi, np.pi))),
                  int(rng.integers(2**31))) for i in range(n) for j in range(n) for _ in range(args.yaws)]
        for which in args.planners:
            planner = make[which]()
            rows = []
            for task, seed in tasks:
                t = time.perf_counter()
                plan = planner.plan(task, np.random.default_rng(seed))
                rows.append((plan.success, time.perf_counter() - t, plan.timing["motion"], plan.handovers_tried,
                             plan.failure))
            overall[which] += rows
            ok = np.array([r[0] for r in rows])
            t = np.array([r[1] for r in rows])
            fails: dict = {}
            for r in rows:
                if r[4]:
                    fails[r[4]] = fails.get(r[4], 0) + 1
            print(f"| {name} | {which} | {len(rows)} | {ok.mean():.0%} | {np.median(t):.2f} | {np.percentile(t, 95):.2f} | "
                  f"{np.median([r[2] for r in rows]):.2f} | {np.mean([r[3] for r in rows]):.1f} | "
                  f"{', '.join(f'{k} {v}' for k, v in sorted(fails.items())) or '-'} |", flush=True)
    print()
    for which, rows in overall.items():
        t = np.array([r[1] for r in rows])
        print(f"{which}: {len(t)} tasks, {np.mean([r[0] for r in rows]):.0%} solved, "
              f"median {np.median(t):.2f} s, p95 {np.percentile(t, 95):.2f} s")


if __name__ == "__main__":
    main()
