"""What bounds physics execution: pybullet steps per primitive, and what one step costs.

    python benchmarks/physics_floor.py [--objects box_part] [--episodes 5] [--seed 0]

The experts play seeded episodes of both environments with ``execution="physics"`` (warm
cache). Every ``pybullet.stepSimulation`` call is counted and timed while ``env.step`` runs.
Printed per environment: executed primitives, robot time per primitive (s, at the joint
speed limit the plans are timed with), simulation steps per primitive, the cost of one step
(us), the share of ``env.step``'s time spent inside pybullet's step, the primitive steps per
second measured, and the ceiling: the rate if everything but pybullet's own steps took no
time at all (1 / (steps per primitive x cost per step)).
"""

from __future__ import annotations

import argparse
import sys

import gymnasium as gym
import numpy as np

import regrasp_gym  # noqa: F401
from agents import DualArmExpert, SingleArmExpert, rollout
from step_timing import PybulletTimer, time_executed_steps
from arguments import object_source


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--objects", nargs="+", type=object_source, default=["box_part"])
    ap.add_argument("--episodes", type=int, default=5)
    ap.add_argument("--seed", type=int, default=0)
    args = ap.parse_args()
    if args.episodes < 1:
        ap.error("--episodes must be at least 1")
    print("| object | env | primitives | robot time per primitive (s) | sim steps per primitive | "
          "us per sim step | share of step time in pybullet's step | steps/s measured | steps/s ceiling |")
    print("|---|---|---:|---:|---:|---:|---:|---:|---:|")
    for obj in args.objects:
        for env_id, expert in (("SingleArmRegrasp-v0", SingleArmExpert), ("DualArmRegrasp-v0", DualArmExpert)):
            print(f"{obj}, {env_id}: {args.episodes} physics episodes of the expert ...", file=sys.stderr, flush=True)
            env = gym.make(env_id, object=obj, execution="physics")
            env.reset(seed=args.seed)  # warm: cache loaded, robot model built
            counter = PybulletTimer(("stepSimulation",))
            stats = {"steps": 0, "wall": 0.0, "sim": 0, "sim_s": 0.0, "robot": 0.0}

            def record(seconds, out, before, counter=counter, stats=stats):
                stats["wall"] += seconds
                stats["steps"] += 1
                stats["sim"] += counter.calls - before[0]
                stats["sim_s"] += counter.seconds - before[1]
                stats["robot"] += out[4]["duration"]

            time_executed_steps(env, record, before=lambda counter=counter: (counter.calls, counter.seconds))
            counter.install()
            try:
                rollout(env, expert(env, seed=args.seed), args.episodes, seed=args.seed)
            finally:
                counter.remove()
                env.close()
            n = max(stats["steps"], 1)
            per_step = stats["sim_s"] / max(stats["sim"], 1)
            ceiling = 1.0 / (stats["sim"] / n * per_step) if stats["sim"] else np.inf
            print(f"| {obj} | {env_id} | {stats['steps']} | {stats['robot'] / n:.1f} | {stats['sim'] / n:.0f} | "
                  f"{1e6 * per_step:.0f} | {stats['sim_s'] / max(stats['wall'], 1e-12):.0%} | "
                  f"{stats['steps'] / max(stats['wall'], 1e-12):.2f} | {ceiling:.2f} |", flush=True)


if __name__ == "__main__":
    main()
