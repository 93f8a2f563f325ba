"""Two checkouts' environment speed, side by side and interleaved in time, on the same episodes.

    git worktree add ../before <commit>
    python benchmarks/ab_trees.py --before ../before [--after .] [--env DualArmRegrasp-v0]
                                  [--object box_part] [--execution abstract] [--policy random]
                                  [--rounds 40] [--episodes 1] [--seed 0]

A machine whose speed drifts by tens of percent from one minute to the next (a shared one)
makes two benchmark runs, one per commit, incomparable. Here each checkout runs in its own
worker process, built and warmed once (the disk cache as it is); the two then take turns, a
few seeded episodes each per round, in the order ABBA, so that both meet the same machine.
Each round times the seeded ``reset`` of each episode, three unseeded ones after them (a
learner's vectorised environments seed only their first), and the executed primitives of
``env.step`` (as ``bench_env.py`` does), and hashes every action, reward and outcome: the two checkouts are
on the same episodes only if the hashes agree, which the last line says. Printed are each
checkout's median over the rounds and the median and quartiles of the per-round ratios
(on a shared machine a round's ratio strays by 20% either way; many short rounds tame it).
"""

from __future__ import annotations

import argparse
import hashlib
import json
import os
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

from arguments import object_source

HERE = Path(__file__).resolve().parent


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--before", type=_checkout, help="the checkout to compare against (required)")
    ap.add_argument("--after", type=_checkout, default=_checkout(str(HERE.parent)))
    ap.add_argument("--env", default="DualArmRegrasp-v0", choices=["SingleArmRegrasp-v0", "DualArmRegrasp-v0"])
    ap.add_argument("--object", type=object_source, default="box_part")
    ap.add_argument("--execution", default="abstract", choices=["abstract", "kinematic", "physics"])
    ap.add_argument("--policy", default="random", choices=["random", "expert"])
    ap.add_argument("--rounds", type=_positive, default=40)
    ap.add_argument("--episodes", type=_positive, default=1, help="episodes per checkout and round")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--worker", type=_checkout, help=argparse.SUPPRESS)  # run as the worker of this checkout
    args = ap.parse_args()
    if args.worker:
        _serve(args)
        return
    if args.before is None:
        ap.error("--before is required: the checkout to compare against")
    workers = {tag: _start(tree, args) for tag, tree in (("before", args.before), ("after", args.after))}
    rows: dict[str, list[dict]] = {"before": [], "after": []}
    try:
        for r in range(args.rounds):
            print(f"round {r + 1}/{args.rounds} ...", file=sys.stderr, flush=True)
            for tag in (("before", "after") if r % 2 == 0 else ("after", "before")):
                rows[tag].append(_ask(workers[tag], r))
    finally:
        for w in workers.values():
            w.stdin.close()
            w.wait()
    # A round whose episodes executed nothing (a task the expert finds impossible) times no step.
    timed = [k for k in range(args.rounds) if rows["before"][k]["steps"] and rows["after"][k]["steps"]]
    if not timed:
        raise SystemExit("no round executed a primitive: nothing to time")
    rate = {tag: np.array([rs[k]["steps"] / rs[k]["step_seconds"] for k in timed]) for tag, rs in rows.items()}
    reset = {tag: np.array([1e3 * np.median(x["resets"]) for x in rs]) for tag, rs in rows.items()}
    unseeded = {tag: np.array([1e3 * np.median(x["unseeded"]) for x in rs]) for tag, rs in rows.items()}
    steps = sum(x["steps"] for x in rows["after"])
    print(f"{args.env}, {args.object}, {args.execution} execution, {args.policy} policy: {args.rounds} rounds of "
          f"{args.episodes} episodes per checkout ({steps} executed primitives each; steps timed in "
          f"{len(timed)} rounds)\n")
    print("| measure | before | after | after vs before: median of the rounds' ratios (quartiles) |")
    print("|---|---:|---:|---:|")
    for name, b, a in (("executed primitives per second", rate["before"], rate["after"]),
                       ("seeded reset median (ms), as speed", 1 / reset["before"], 1 / reset["after"]),
                       ("unseeded reset median (ms), as speed", 1 / unseeded["before"], 1 / unseeded["after"])):
        q1, q2, q3 = np.percentile(a / b, [25, 50, 75])
        shown = (b, a) if name.startswith("executed") else (1 / b, 1 / a)
        print(f"| {name} | {np.median(shown[0]):.1f} | {np.median(shown[1]):.1f} | {q2:.2f}x ({q1:.2f}-{q3:.2f}) |")
    same = all(a["digest"] == b["digest"] for a, b in zip(rows["before"], rows["after"]))
    print(f"\nsame episodes (actions, rewards and outcomes) in every round: {'yes' if same else 'NO'}")


def _checkout(value: str) -> Path:
    path = Path(value).resolve()
    if not all((path / pkg / "__init__.py").is_file() for pkg in ("planners", "regrasp_gym", "agents")):
        raise argparse.ArgumentTypeError(f"{value!r} is not a regrasp-gym checkout (no planners/, regrasp_gym/, agents/)")
    return path


def _positive(value: str) -> int:
    n = int(value)
    if n < 1:
        raise argparse.ArgumentTypeError(f"must be at least 1, got {value}")
    return n


def _start(tree: Path, args) -> subprocess.Popen:
    """A worker process running this script with ``tree``'s packages first on its path."""
    cmd = [sys.executable, str(Path(__file__).resolve()), "--worker", str(tree), "--env", args.env,
           "--object", args.object, "--execution", args.execution, "--policy", args.policy,
           "--episodes", str(args.episodes), "--seed", str(args.seed)]
    env = dict(os.environ, PYTHONPATH=os.pathsep.join([str(tree), os.environ.get("PYTHONPATH", "")]))
    return subprocess.Popen(cmd, cwd=tree, env=env, stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True)


def _ask(worker: subprocess.Popen, round_: int) -> dict:
    worker.stdin.write(f"{round_}\n")
    worker.stdin.flush()
    line = worker.stdout.readline()
    if not line:
        raise SystemExit(f"a worker stopped (exit code {worker.wait()}); its error is above")
    return json.loads(line)


def _serve(args) -> None:
    """Worker: build and warm the env, then run the episodes of each round number read from stdin."""
    sys.path.insert(0, str(args.worker))  # this checkout's packages, before any installed copy
    import gymnasium as gym

    import regrasp_gym  # noqa: F401
    from agents import EXPERTS, RandomMaskedPolicy

    where = Path(regrasp_gym.__file__).resolve().parents[1]
    if where != args.worker:
        raise SystemExit(f"the worker for {args.worker} imported regrasp_gym from {where}")
    print(f"worker: regrasp_gym from {where}", file=sys.stderr, flush=True)
    env = gym.make(args.env, object=args.object, execution=args.execution)
    env.reset(seed=args.seed)  # warm: the cache loaded, the robot model built, the kernels compiled
    if args.policy == "random":
        policy = RandomMaskedPolicy(env, seed=args.seed)
    else:
        policy = EXPERTS["single" if args.env.startswith("Single") else "dual"](env, seed=args.seed)
    out = sys.stdout
    sys.stdout = sys.stderr  # only the answers go to the pipe
    for line in sys.stdin:
        first = args.seed + 1 + int(line) * args.episodes
        digest, resets, seconds, steps = hashlib.sha256(), [], 0.0, 0
        for seed in range(first, first + args.episodes):
            t = time.perf_counter()
            obs, info = env.reset(seed=seed)
            resets.append(time.perf_counter() - t)
            done, start = False, True
            while not done:
                action, _ = policy.predict(obs, episode_start=start)
                start = False
                t = time.perf_counter()
                obs, reward, terminated, truncated, info = env.step(action)
                dt = time.perf_counter() - t
                if not info["failure"]:
                    seconds += dt
                    steps += 1
                digest.update(f"{int(action)} {float(reward)!r} {info['failure']} ".encode())
                done = terminated or truncated
        unseeded = []
        for _ in range(3):  # after the hashed episodes: the next round's seeded reset starts afresh
            t = time.perf_counter()
            env.reset()
            unseeded.append(time.perf_counter() - t)
        out.write(json.dumps({"steps": steps, "step_seconds": seconds, "resets": resets, "unseeded": unseeded,
                              "digest": digest.hexdigest()}) + "\n")
        out.flush()
    env.close()


if __name__ == "__main__":
    main()
