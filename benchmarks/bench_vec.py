"""Vectorised environments: primitive steps per second of ``gym.make_vec`` with 1 and N async workers.

    python benchmarks/bench_vec.py [--env SingleArmRegrasp-v0] [--object box_part]
                                   [--execution abstract] [--workers 2] [--steps 400] [--seed 0]

Random masked actions (each sub-environment's ``info["action_mask"]``), as a learner's early
rollouts take them; a warm disk cache. Rows: one environment stepped in this process
(``vectorization_mode="sync"``, 1 env: the baseline), then ``async`` with N workers, each
as steps per second of all environments together and as a ratio to the baseline. The
issue's target for 2 workers is 1.7x; on a 2-core machine anything else running takes from
it.

Gymnasium's async vector env steps in lockstep: each ``step`` waits for the slowest
worker. The "lockstep bound" row says what that alone allows: the baseline's own step
times, taken N at a time as N workers would run them, each group costing its slowest
(no pipes, no other process, no shared caches). Step times vary tenfold (an IK solve at a
new pose, against a cached site), so the bound sits well under N.
"""

from __future__ import annotations

import argparse
import time

import gymnasium as gym
import numpy as np

import regrasp_gym  # noqa: F401
from arguments import object_source


def rate(env_id: str, obj: str, execution: str, mode: str, n: int, steps: int, seed: int) -> tuple[float, list]:
    """Environment steps per second (all sub-environments together) of random masked actions, and
    the wall time (s) of each ``step`` call."""
    envs = gym.make_vec(env_id, num_envs=n, vectorization_mode=mode, object=obj, execution=execution)
    try:
        rng = np.random.default_rng(seed)
        _, infos = envs.reset(seed=seed)
        for _ in range(5):  # warm: the workers' first steps load caches
            _, _, _, _, infos = envs.step(_sample(infos["action_mask"], rng))
        t0, done, times = time.perf_counter(), 0, []
        while done < steps:
            actions = _sample(infos["action_mask"], rng)
            t = time.perf_counter()
            _, _, _, _, infos = envs.step(actions)
            times.append(time.perf_counter() - t)
            done += n
        return done / (time.perf_counter() - t0), times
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
    ap.add_argument("--object", type=object_source, default="box_part")
    ap.add_argument("--execution", default="abstract", choices=["abstract", "kinematic", "physics"])
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--steps", type=int, default=400)
    ap.add_argument("--seed", type=int, default=0)
    args = ap.parse_args()
    if args.workers < 1 or args.steps < 1:
        ap.error("--workers and --steps must be at least 1")
    base, times = rate(args.env, args.object, args.execution, "sync", 1, args.steps, args.seed)
    print(f"| {args.env}, {args.object}, {args.execution} | environments | steps/s | vs one |")
    print("|---|---:|---:|---:|")
    print(f"| sync | 1 | {base:.1f} | 1.0x |", flush=True)
    k = len(times) // args.workers * args.workers
    groups = np.asarray(times[:k]).reshape(-1, args.workers)
    # N steps done in the time of the group's slowest, against N steps one after the other.
    bound = base * args.workers * groups.mean() / groups.max(axis=1).mean()
    print(f"| lockstep bound (the baseline's step times, {args.workers} at a time) | {args.workers} | {bound:.1f} | "
          f"{bound / base:.2f}x |", flush=True)
    fast, _ = rate(args.env, args.object, args.execution, "async", args.workers, args.steps, args.seed)
    print(f"| async | {args.workers} | {fast:.1f} | {fast / base:.2f}x |")


if __name__ == "__main__":
    main()
