"""Vectorised environments: primitive steps per second of ``gym.make_vec`` with 1 and N async workers.

    python benchmarks/bench_vec.py [--env SingleArmRegrasp-v0] [--object box_part]
                                   [--execution abstract] [--workers 2] [--steps 400] [--seed 0]

Random masked actions (each sub-environment's ``info["action_mask"]``), as a learner's early
rollouts take them; a warm disk cache. Rows: one environment stepped in this process
(``vectorization_mode="sync"``, 1 env: the baseline), then ``async`` with N workers, each
as steps per second of all environments together and as a ratio to the baseline. The
issue's target for 2 workers is 1.7x; on a 2-core machine anything else running takes from
it.
"""

from __future__ import annotations

import argparse
import time

import gymnasium as gym
import numpy as np

import regrasp_gym  # noqa: F401


def rate(env_id: str, obj: str, execution: str, mode: str, n: int, steps: int, seed: int) -> float:
    """Environment steps per second (all sub-environments together) of random masked actions."""
    envs = gym.make_vec(env_id, num_envs=n, vectorization_mode=mode, object=obj, execution=execution)
    try:
        rng = np.random.default_rng(seed)
        _, infos = envs.reset(seed=seed)
        for _ in range(5):  # warm: the workers' first steps load caches
            _, _, _, _, infos = envs.step(_sample(infos["action_mask"], rng))
        t0, done = time.perf_counter(), 0
        while done < steps:
            _, _, _, _, infos = envs.step(_sample(infos["action_mask"], rng))
            done += n
        return done / (time.perf_counter() - t0)
    finally:
        envs.close()


def _sample(masks: np.ndarray, rng: np.random.Generator) -> np.ndarray:
    """One feasible action per sub-environment (any action where none is feasible)."""
    out = []
    for m in np.asarray(masks, dtype=bool):
        choices = np.flatnonzero(m)
        out.append(int(rng.choice(choices)) if len(choices) else int(rng.integers(len(m))))
    return np.array(out)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--env", default="SingleArmRegrasp-v0", choices=["SingleArmRegrasp-v0", "DualArmRegrasp-v0"])
    ap.add_argument("--object", default="box_part")
    ap.add_argument("--execution", default="abstract", choices=["abstract", "kinematic", "physics"])
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--steps", type=int, default=400)
    ap.add_argument("--seed", type=int, default=0)
    args = ap.parse_args()
    if args.workers < 1 or args.steps < 1:
        ap.error("--workers and --steps must be at least 1")
    base = rate(args.env, args.object, args.execution, "sync", 1, args.steps, args.seed)
    print(f"| {args.env}, {args.object}, {args.execution} | environments | steps/s | vs one |")
    print("|---|---:|---:|---:|")
    print(f"| sync | 1 | {base:.1f} | 1.0x |", flush=True)
    fast = rate(args.env, args.object, args.execution, "async", args.workers, args.steps, args.seed)
    print(f"| async | {args.workers} | {fast:.1f} | {fast / base:.2f}x |")


if __name__ == "__main__":
    main()
