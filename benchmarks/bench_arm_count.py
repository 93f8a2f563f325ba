"""The arm-count predictor's inference time per task, beside abstract plans and what the oracle pays.

    python benchmarks/bench_arm_count.py [--model agents/models/arm_count.pt] [--repeats 20]

For every (initial, goal) pair of the three built-in objects' 4 most stable placements at
yaw 0 (their precomputation loaded from the disk cache first): the predictor's time per
task (features and network); the abstract plans of both modes (``agents.abstract_choice``:
the planners without RRT), which decide the races the predictor cannot; and the single-arm
plus dual-arm planners' time on the same task, which is what knowing both outcomes costs.
Target: inference <= 5 ms per task.
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from agents.abstract_choice import abstract_choice, abstract_planners
from agents.arm_count import SHIPPED, ArmCountPredictor
from planners.dual import DualArmPlanner
from planners.handover import handover_set
from planners.objects import BUILTIN_OBJECTS, load_object
from planners.prepare import prepare_object
from planners.regrasp import SingleArmPlanner
from planners.tasks import Task


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--model", default=str(SHIPPED))
    ap.add_argument("--repeats", type=int, default=20)
    args = ap.parse_args()
    model = ArmCountPredictor.load(args.model)
    print("| object | tasks | predictor per task (ms) | abstract plans per task (ms) | "
          "single + dual planning per task (ms) | predictor speed-up | abstract plans speed-up |")
    print("|---|---:|---:|---:|---:|---:|---:|")
    for name in BUILTIN_OBJECTS:
        prepared = prepare_object(load_object(name))
        pairs = [(i, j) for i in range(min(4, len(prepared.placements))) for j in range(min(4, len(prepared.placements)))]
        model.predict(prepared, 0, 0)  # loads the hand-over set once
        t = time.perf_counter()
        for _ in range(args.repeats):
            for i, j in pairs:
                model.predict(prepared, i, j)
        infer = (time.perf_counter() - t) / (args.repeats * len(pairs))
        handovers = handover_set(prepared)
        abstract = abstract_planners(prepared, handovers)
        t = time.perf_counter()
        for i, j in pairs:
            abstract_choice(abstract, Task(i, j, 0.0, 0.0), np.random.default_rng(0))
        rule = (time.perf_counter() - t) / len(pairs)
        single, dual = SingleArmPlanner(prepared), DualArmPlanner(prepared, handovers=handovers)
        t = time.perf_counter()
        for i, j in pairs:
            task = Task(i, j, 0.0, 0.0)
            single.plan(task, np.random.default_rng(0))
            dual.plan(task, np.random.default_rng(0))
        both = (time.perf_counter() - t) / len(pairs)
        print(f"| {name} | {len(pairs)} | {1000 * infer:.2f} | {1000 * rule:.0f} | {1000 * both:.0f} | "
              f"{both / infer:.0f}x | {both / rule:.1f}x |", flush=True)


if __name__ == "__main__":
    main()
