"""Where an environment's time goes: cProfile of seeded episodes, as shares of the whole.

    python benchmarks/profile_env.py [--env SingleArmRegrasp-v0] [--object box_part]
                                     [--execution kinematic] [--episodes 10] [--top 12]
                                     [--policy single|dual|mixed|random] [--env-only]

With a warm cache, a policy (the env's expert by default, or the random masked policy)
plays seeded episodes under cProfile; printed are the wall time and the functions that
take the most time including their callees, as shares. ``--env-only`` profiles only the
environment's ``reset`` and ``step``, leaving out the policy's own planning: the cost a
learner pays.
"""

from __future__ import annotations

import argparse
import cProfile
import pstats
import sys
import time

import gymnasium as gym

import regrasp_gym  # noqa: F401
from agents import EXPERTS, RandomMaskedPolicy, rollout
from arguments import object_source


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--env", default="SingleArmRegrasp-v0", choices=["SingleArmRegrasp-v0", "DualArmRegrasp-v0"])
    ap.add_argument("--object", type=object_source, default="box_part")
    ap.add_argument("--execution", default="kinematic", choices=["abstract", "kinematic", "physics"])
    ap.add_argument("--policy", "--expert", dest="expert", default=None,
                    help=f"one of {sorted(EXPERTS) + ['random']} (default: the env's own expert)")
    ap.add_argument("--env-only", action="store_true", help="profile only the environment's reset and step")
    ap.add_argument("--episodes", type=int, default=10)
    ap.add_argument("--top", type=int, default=12)
    args = ap.parse_args()
    if args.episodes < 1 or args.top < 1:
        ap.error("--episodes and --top must be at least 1")
    expert = args.expert or ("single" if args.env.startswith("Single") else "dual")
    if expert not in EXPERTS and expert != "random":
        ap.error(f"--policy must be one of {sorted(EXPERTS) + ['random']}")
    env = gym.make(args.env, object=args.object, execution=args.execution)
    try:
        env.reset(seed=0)  # warm: cache loaded, robot model built
        policy = (RandomMaskedPolicy if expert == "random" else EXPERTS[expert])(env, seed=0)
        print(f"profiling {args.episodes} episodes ...", file=sys.stderr)
        profile = cProfile.Profile()
        if args.env_only:
            env = _Profiled(env, profile)
        t = time.perf_counter()
        if not args.env_only:
            profile.enable()
        rollout(env, policy, args.episodes, seed=0)
        profile.disable()
        wall = time.perf_counter() - t
    finally:
        env.close()
    stats = pstats.Stats(profile).stats  # {(file, line, name): (calls, prims, tottime, cumtime, callers)}
    total = sum(v[2] for v in stats.values())
    rows = sorted(stats.items(), key=lambda kv: -kv[1][3])
    print(f"{args.env}, {args.object}, {args.execution}, {expert} policy: {args.episodes} episodes, "
          f"{wall:.1f} s wall" + (", the environment's reset and step alone profiled" if args.env_only else "")
          + f", {total:.2f} s profiled\n")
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


class _Profiled(gym.Wrapper):
    """Turns the profiler on only inside the environment's reset and step."""

    def __init__(self, env: gym.Env, profile: cProfile.Profile):
        super().__init__(env)
        self.profile = profile

    def reset(self, **kwargs):
        self.profile.enable()
        try:
            return self.env.reset(**kwargs)
        finally:
            self.profile.disable()

    def step(self, action):
        self.profile.enable()
        try:
            return self.env.step(action)
        finally:
            self.profile.disable()


if __name__ == "__main__":
    main()
