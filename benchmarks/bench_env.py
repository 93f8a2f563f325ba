"""The environments' speed: reset, expert episodes, and primitive steps per second per execution mode.

    python benchmarks/bench_env.py [--objects box_part ...] [--episodes 10] [--seed 0]

With a warm disk cache (the first construction fills it): ``reset()`` time; an expert
episode's wall time (the expert's planning, then every primitive planned and executed
through ``env.step``); and primitive steps per second in kinematic and physics execution,
counting executed (feasible) primitives chosen by the expert.
"""

from __future__ import annotations

import argparse
import time

import gymnasium as gym
import numpy as np

import regrasp_gym  # noqa: F401
from agents import DualArmExpert, MixedExpert, SingleArmExpert, rollout


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--objects", nargs="+", default=["box_part"])
    ap.add_argument("--episodes", type=int, default=10)
    ap.add_argument("--seed", type=int, default=0)
    args = ap.parse_args()
    print("| object | env | execution | expert | reset median (ms) | episode median (s) | success | "
          "steps/s (executed primitives) | step median (ms) |")
    print("|---|---|---|---|---:|---:|---:|---:|---:|")
    for obj, env_id, expert, execution in ((o, e, x, m) for o in args.objects for e, x in (
            ("SingleArmRegrasp-v0", SingleArmExpert), ("DualArmRegrasp-v0", DualArmExpert),
            ("DualArmRegrasp-v0", MixedExpert)) for m in ("kinematic", "physics")):
        env = gym.make(env_id, object=obj, execution=execution)
        env.reset(seed=args.seed)  # warm: cache loaded, robot model built
        resets = []
        for k in range(20):
            t = time.perf_counter()
            env.reset(seed=args.seed + k)
            resets.append(time.perf_counter() - t)
        policy = expert(env, seed=args.seed)
        step_times: list = []
        inner = env.step

        def timed(action, inner=inner):
            t = time.perf_counter()
            out = inner(action)
            if not out[4]["failure"]:
                step_times.append(time.perf_counter() - t)
            return out

        env.step = timed
        records = rollout(env, policy, args.episodes, seed=args.seed)
        env.close()
        print(f"| {obj} | {env_id} | {execution} | {expert.__name__} | {1000 * np.median(resets):.0f} | "
              f"{np.median([r['wall_time'] for r in records]):.2f} | "
              f"{np.mean([r['success'] for r in records]):.0%} | {len(step_times) / sum(step_times):.1f} | "
              f"{1000 * np.median(step_times):.0f} |", flush=True)


if __name__ == "__main__":
    main()
