"""The environments' speed: reset, episodes, and primitive steps per second per execution mode.

    python benchmarks/bench_env.py [--objects box_part ...] [--executions kinematic abstract physics]
                                   [--episodes 10] [--seed 0]

With a warm disk cache (the first construction fills it): ``reset()`` time, seeded and
unseeded (a learner's vectorised environments seed only their first reset); an episode's
wall time (an expert's planning, then every primitive planned and executed through
``env.step``); and primitive steps per second in each execution mode, counting the executed
(feasible) primitives of ``env.step`` alone, for the experts and for the random masked
policy (a learner's early actions), each as a ratio to kinematic execution in the same run.
"""

from __future__ import annotations

import argparse
import time

import gymnasium as gym
import numpy as np

import regrasp_gym  # noqa: F401
from agents import DualArmExpert, MixedExpert, RandomMaskedPolicy, SingleArmExpert, rollout
from step_timing import time_executed_steps
from arguments import object_source


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--objects", nargs="+", type=object_source, default=["box_part"])
    ap.add_argument("--executions", nargs="+", default=["kinematic", "abstract", "physics"],
                    choices=["abstract", "kinematic", "physics"])
    ap.add_argument("--episodes", type=int, default=10)
    ap.add_argument("--seed", type=int, default=0)
    args = ap.parse_args()
    print("| object | env | execution | policy | seeded reset median (ms) | unseeded reset median (ms) | "
          "episode median (s) | success | steps/s (executed primitives) | vs kinematic | step median (ms) |")
    print("|---|---|---|---|---:|---:|---:|---:|---:|---:|---:|")
    for obj, (env_id, policies) in ((o, e) for o in args.objects for e in (
            ("SingleArmRegrasp-v0", (SingleArmExpert, RandomMaskedPolicy)),
            ("DualArmRegrasp-v0", (DualArmExpert, MixedExpert, RandomMaskedPolicy)))):
        for policy_cls in policies:
            # Every mode first, so that each row's ratio has the kinematic rate of the same run.
            rows = {execution: _measure(env_id, obj, execution, policy_cls, args.episodes, args.seed)
                    for execution in args.executions}
            for execution, row in rows.items():
                r = row["rate"] / rows["kinematic"]["rate"] if "kinematic" in rows else None
                ratio = "-" if r is None else f"{r:.2f}x" if r < 1 else f"{r:.1f}x"
                print(f"| {obj} | {env_id} | {execution} | {policy_cls.__name__} | {row['reset']:.1f} | {row['unseeded']:.1f} | "
                      f"{row['episode']:.2f} | {row['success']:.0%} | {row['rate']:.1f} | {ratio} | "
                      f"{row['step']:.1f} |", flush=True)


def _measure(env_id: str, obj: str, execution: str, policy_cls, episodes: int, seed: int) -> dict:
    """Seeded and unseeded reset medians (ms), episode median (s), success rate, executed steps per second and step median (ms)."""
    env = gym.make(env_id, object=obj, execution=execution)
    env.reset(seed=seed)  # warm: cache loaded, robot model built
    resets, unseeded = [], []
    for k in range(20):
        t = time.perf_counter()
        env.reset(seed=seed + k)
        resets.append(time.perf_counter() - t)
        t = time.perf_counter()
        env.reset()
        unseeded.append(time.perf_counter() - t)
    policy = policy_cls(env, seed=seed)
    step_times: list = []
    time_executed_steps(env, lambda seconds, out, _: step_times.append(seconds))
    records = rollout(env, policy, episodes, seed=seed)
    env.close()
    return {"reset": 1000 * np.median(resets), "unseeded": 1000 * np.median(unseeded), "episode": np.median([r["wall_time"] for r in records]),
            "success": np.mean([r["success"] for r in records]), "rate": len(step_times) / sum(step_times),
            "step": 1000 * np.median(step_times)}


if __name__ == "__main__":
    main()
