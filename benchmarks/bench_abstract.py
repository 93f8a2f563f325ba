"""How often abstract execution agrees with kinematic execution, action by action from the same states.

    python benchmarks/bench_abstract.py [--objects box_part ...] [--episodes 4] [--seed 0]

For each object and environment, the expert and the random masked policy play ``--episodes``
seeded episodes in kinematic execution; before each action the state is copied into an
abstract environment and the same action is taken there too (``agents.agreement``). Printed
per row: the actions taken, how many went through in each mode, and the issue's two shares
(abstract successes that also succeed kinematically, and the reverse), with the wall time.
The defaults are the fixed set ``tests/test_abstract.py`` holds at 98% or more.
"""

from __future__ import annotations

import argparse
import sys
import time

import gymnasium as gym

import regrasp_gym  # noqa: F401
from agents.agreement import agreement
from arguments import object_source

EXPERT = {"SingleArmRegrasp-v0": "single", "DualArmRegrasp-v0": "dual"}


def main(argv=None) -> list[dict]:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--objects", nargs="+", type=object_source, default=["box_part"])
    ap.add_argument("--episodes", type=int, default=4)
    ap.add_argument("--seed", type=int, default=0)
    args = ap.parse_args(argv)
    if args.episodes < 1:
        ap.error("--episodes must be at least 1")
    print("| object | env | policy | actions | kinematic successes | abstract successes | "
          "abstract -> kinematic | kinematic -> abstract | wall (s) |")
    print("|---|---|---|---:|---:|---:|---:|---:|---:|")
    rows = []
    for obj in args.objects:
        for env_id, expert in EXPERT.items():
            kinematic = gym.make(env_id, object=obj)
            abstract = gym.make(env_id, object=obj, execution="abstract")
            try:
                for policy in (expert, "random"):
                    print(f"{obj}, {env_id}, {policy}: {args.episodes} episodes", file=sys.stderr, flush=True)
                    t0 = time.perf_counter()
                    a = agreement(kinematic, abstract, policy, args.episodes, seed=args.seed)
                    row = {"object": obj, "env": env_id, "policy": policy, "actions": len(a.reference),
                           "kinematic": int(a.reference.sum()), "abstract": int(a.other.sum()),
                           "abstract_then_kinematic": a.other_then_reference,
                           "kinematic_then_abstract": a.reference_then_other, "wall_s": time.perf_counter() - t0}
                    rows.append(row)
                    print(f"| {obj} | {env_id} | {policy} | {row['actions']} | {row['kinematic']} | {row['abstract']} | "
                          f"{100 * row['abstract_then_kinematic']:.1f}% | {100 * row['kinematic_then_abstract']:.1f}% | "
                          f"{row['wall_s']:.1f} |", flush=True)
            finally:
                kinematic.close()
                abstract.close()
    return rows


if __name__ == "__main__":
    main()
