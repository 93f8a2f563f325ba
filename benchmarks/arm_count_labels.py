"""How repeatable the oracle's "which arm mode is faster" is: the ceiling of any arm-count predictor.

    python benchmarks/arm_count_labels.py --data rollouts/dataset.npz [--tasks 80] [--seeds 4] [--seed 0]

Where both modes succeed, the oracle's choice is the mode of the shorter robot time. The
planners are randomised (IK seeds, RRT), so the same task planned with another seed can
take another time. This re-plans a seeded sample of such tasks (different placements,
both modes successful) with other planner seeds, every plan validated in pybullet as in
the comparison, and reports how often the faster mode is the one the dataset recorded,
by the plans' step counts. No predictor can agree with the recorded label more often
than the label agrees with itself. First it prints the dataset's own robot times of those
tasks by the plans' shapes (``--tasks 0`` prints only that).
"""

from __future__ import annotations

import argparse
import json
from collections import defaultdict

import numpy as np

from agents.dataset import load_dataset
from regrasp_gym.experiment import RESULTS, Trial, TrialRunner, read_results


def shape_of(arrays: dict, t: int) -> str:
    """The step counts of task t's single-arm and dual-arm plans, as "S vs D"."""
    return f"{arrays['single_steps'][t]} vs {arrays['dual_steps'][t]}"


def print_recorded(arrays: dict, tasks: np.ndarray) -> None:
    """The dataset's own robot times on the given tasks, by the shape of the two plans."""
    print("| single vs dual steps | tasks | single robot time (s) | dual robot time (s) | spread of the difference (s) "
          "| dual the faster |")
    print("|---|---:|---:|---:|---:|---:|")
    shapes = np.array([shape_of(arrays, t) for t in tasks])
    for shape in sorted(set(shapes), key=lambda s: tuple(map(int, s.split(" vs ")))):
        t = tasks[shapes == shape]
        single, dual = arrays["single_execution_time"][t], arrays["dual_execution_time"][t]
        print(f"| {shape} | {len(t)} | {single.mean():.1f} | {dual.mean():.1f} | {np.std(single - dual):.1f} | "
              f"{100 * np.mean(dual < single):.0f}% |")
    print()


def main(argv=None) -> dict:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--data", required=True, help="a dataset.npz from train/collect_rollouts.py")
    ap.add_argument("--tasks", type=int, default=80)
    ap.add_argument("--seeds", type=int, default=4)
    ap.add_argument("--seed", type=int, default=0)
    args = ap.parse_args(argv)
    arrays, meta = load_dataset(args.data)
    rows = {(r["object"], r["init"], r["goal"], r["trial"]): r for r in read_results(f"{meta['results']}/{RESULTS}")
            if r["planner"] == "single"}
    both = np.flatnonzero(arrays["single_success"] & arrays["dual_success"] & (arrays["init"] != arrays["goal"]))
    print_recorded(arrays, both)
    s, d = arrays["single_success"], arrays["dual_success"]
    print(f"Both modes succeed on {(s & d).sum()} of the {(s | d).sum()} tasks where some mode does "
          f"({100 * (s & d).sum() / max((s | d).sum(), 1):.0f}%), {np.sum(s & d & (arrays['init'] == arrays['goal']))} "
          f"of them into the same placement.\n")
    pick = np.sort(np.random.default_rng(args.seed).permutation(both)[:args.tasks])
    runner = TrialRunner(planners=("single", "dual"))
    agree, tally = defaultdict(list), defaultdict(int)
    for t in pick:
        name = str(arrays["object_names"][arrays["object"][t]])
        i, j, k = (int(arrays[c][t]) for c in ("init", "goal", "trial"))
        r = rows[(name, i, j, k)]
        recorded = arrays["dual_execution_time"][t] < arrays["single_execution_time"][t]
        shape = shape_of(arrays, t)
        for s in range(args.seeds):
            trial = Trial(name, i, j, k, r["init_yaw"], r["goal_yaw"], int(1_000_003 * (s + 1) + t))
            single, dual = runner.run_one(trial, "single"), runner.run_one(trial, "dual")
            if single["success"] and dual["success"]:
                agree[shape].append((dual["execution_time"] < single["execution_time"]) == recorded)
            else:
                tally["a mode failed with another seed"] += 1
    if not len(pick):
        return {}
    print("| single vs dual steps (recorded) | re-plans | faster mode as recorded |")
    print("|---|---:|---:|")
    for shape in sorted(agree, key=lambda s: tuple(map(int, s.split(" vs ")))):
        print(f"| {shape} | {len(agree[shape])} | {100 * np.mean(agree[shape]):.1f}% |")
    everything = [a for v in agree.values() for a in v]
    print(f"| all | {len(everything)} | {100 * np.mean(everything):.1f}% |")
    for why, n in tally.items():
        print(f"\n{n} re-plans left out: {why}")
    result = {"agreement": float(np.mean(everything)), "by_steps": {k: float(np.mean(v)) for k, v in agree.items()},
              "replans": len(everything), **tally}
    print(json.dumps(result))
    return result


if __name__ == "__main__":
    main()
