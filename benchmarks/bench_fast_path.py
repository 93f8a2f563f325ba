"""Where the compiled kernels pay: IK and collision checks per batch size, compiled against numpy.

    python benchmarks/bench_fast_path.py [--sizes 1 16 256 2048 8192 32768] [--seed 0]

The numbers behind ``FAST_PATH_ROWS`` (``ArmKinematics``, ``RobotModel``, ``CollisionModel``):
for each batch size, the same call with the compiled kernels on (every batch) and off
(``FAST_PATH_ROWS = 0``, the numpy path). IK: right-arm targets that are the forward
kinematics of random in-limit configurations, solved cold (pose-table and random seeds, the
planners' (2, 4) seeds per round); collision: random configurations of both arms against the
table (about 80% collide). Each cell is the best of three calls; per row in microseconds.
"""

from __future__ import annotations

import argparse
import math
import sys
import time

import numpy as np

from planners.collision import CollisionModel
from planners.kinematics import ArmKinematics, RobotModel


def _best(call, repeats: int = 3) -> float:
    out = math.inf
    for _ in range(repeats):
        t = time.perf_counter()
        call()
        out = min(out, time.perf_counter() - t)
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--sizes", nargs="+", type=int, default=[1, 16, 256, 2048, 8192, 32768])
    ap.add_argument("--seed", type=int, default=0)
    args = ap.parse_args()
    if any(n < 1 for n in args.sizes):
        ap.error("--sizes must be at least 1")
    robot = RobotModel()
    kin = robot.arm("right")
    rng = np.random.default_rng(args.seed)
    n_max = max(args.sizes)
    targets = kin.fk(kin.random_configurations(rng, n_max))
    q = np.tile(robot.home, (n_max, 1))
    for arm in ("right", "left"):
        q[:, robot.columns(arm)] = robot.arm(arm).random_configurations(rng, n_max)
    model = CollisionModel(robot)
    kin.ik(targets[:1])  # the pose table and the kernels, built and compiled before timing
    model.check(q[:1])
    shipped = (ArmKinematics.FAST_PATH_ROWS, RobotModel.FAST_PATH_ROWS, CollisionModel.FAST_PATH_ROWS)
    print("| batch | IK compiled (us/target) | IK numpy (us/target) | numpy / compiled | "
          "collision compiled (us/config) | collision numpy (us/config) | numpy / compiled |")
    print("|---:|---:|---:|---:|---:|---:|---:|")
    try:
        for n in args.sizes:
            print(f"batch of {n:,}: IK and collision, compiled and numpy, best of three ...", file=sys.stderr, flush=True)
            cells = []
            for compiled in (True, False):
                ArmKinematics.FAST_PATH_ROWS = shipped[0] if compiled else 0
                cells.append(_best(lambda: kin.ik(targets[:n], np.random.default_rng(0), seeds_per_round=(2, 4))))
            for compiled in (True, False):
                RobotModel.FAST_PATH_ROWS = shipped[1] if compiled else 0
                CollisionModel.FAST_PATH_ROWS = shipped[2] if compiled else 0
                cells.append(_best(lambda: model.check(q[:n])))
            us = [1e6 * c / n for c in cells]
            print(f"| {n:,} | {us[0]:.1f} | {us[1]:.1f} | {us[1] / us[0]:.1f}x | {us[2]:.1f} | {us[3]:.1f} | "
                  f"{us[3] / us[2]:.1f}x |", flush=True)
    finally:
        ArmKinematics.FAST_PATH_ROWS, RobotModel.FAST_PATH_ROWS, CollisionModel.FAST_PATH_ROWS = shipped


if __name__ == "__main__":
    main()
