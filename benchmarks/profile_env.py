"""Where an environment's time goes: cProfile of expert episodes, as shares of the whole.

    python benchmarks/profile_env.py [--env SingleArmRegrasp-v0] [--object box_part]
                                     [--execution kinematic] [--episodes 10] [--top 12]

With a warm cache, the expert plays seeded episodes under cProfile; printed are the wall
time and the functions that take the most time including their callees, as shares.
"""

from __future__ import annotations

import argparse
import cProfile
import pstats
import sys
import time

import gymnasium as gym

import regrasp_gym  # noqa: F401
from agents import EXPERTS, rollout


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--env", default="SingleArmRegrasp-v0", choices=["SingleArmRegrasp-v0", "DualArmRegrasp-v0"])
    ap.add_argument("--object", default="box_part")
    ap.add_argument("--execution", default="kinematic", choices=["kinematic", "physics"])
    ap.add_argument("--expert", default=None, help=f"one of {sorted(EXPERTS)} (default: the env's own)")
    ap.add_argument("--episodes", type=int, default=10)
    ap.add_argument("--top", type=int, default=12)
    args = ap.parse_args()
    if args.episodes < 1 or args.top < 1:
        ap.error("--episodes and --top must be at least 1")
    expert = args.expert or ("single" if args.env.startswith("Single") else "dual")
    if expert not in EXPERTS:
        ap.error(f"--expert must be one of {sorted(EXPERTS)}")
    env = gym.make(args.env, object=args.object, execution=args.execution)
    try:
        env.reset(seed=0)  # warm: cache loaded, robot model built
        policy = EXPERTS[expert](env, seed=0)
        print(f"profiling {args.episodes} episodes ...", file=sys.stderr)
        profile = cProfile.Profile()
        t = time.perf_counter()
        profile.enable()
        rollout(env, policy, args.episodes, seed=0)
        profile.disable()
        wall = time.perf_counter() - t
    finally:
        env.close()
    stats = pstats.Stats(profile).stats  # {(file, line, name): (calls, prims, tottime, cumtime, callers)}
    total = sum(v[2] for v in stats.values())
    rows = sorted(stats.items(), key=lambda kv: -kv[1][3])
    print(f"{args.env}, {args.object}, {args.execution}, {expert} expert: {args.episodes} episodes, "
          f"{wall:.1f} s under the profiler\n")
    print("| function | calls | share of the time, with callees |")
    print("|---|---:|---:|")
    shown = 0
    for (path, line, name), (calls, _, _, cum, _) in rows:
        if "site-packages/gymnasium" in path or name in ("rollout", "<module>") or path == "~" and "method" not in name:
            continue  # wrappers and the whole
        where = f"{path.rsplit('/', 2)[-2]}/{path.rsplit('/', 1)[-1]}:{name}" if path != "~" else name
        print(f"| {where} | {calls} | {cum / total:.0%} |")
        shown += 1
        if shown == args.top:
            break


if __name__ == "__main__":
    main()
