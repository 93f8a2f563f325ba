"""A judge's worlds: made on a new pybullet connection, or renewed on the same one, side by side.

    python benchmarks/bench_world.py [--object box_part] [--worlds 30] [--plans 12] [--rounds 3]
                                     [--renews 300] [--seed 0]

First the worlds alone, alternating in one process: ``World()`` made and closed (a new
pybullet connection, as pybullet's examples and most projects make a simulation) against
``World.renew()`` (``resetSimulation`` on the same connection), with the robot and without
it (the settle world); per way the median milliseconds and the page faults per world. Then
the judge: ``--plans`` seeded single-arm plans of the object, each played back by
``validate`` (new worlds for every plan) and by one ``Judge`` (its worlds renewed), in
``--rounds`` alternating rounds; the median seconds per plan of each, and whether every
report agrees to the bit. First of all, ``--renews`` renewals of a world without the robot,
the object loaded again into each as the judge and seeded resets do, and the process's resident
memory before and after them: what every renewal leaves behind. A warm cache is assumed (the plans
are made first, untimed).
"""

from __future__ import annotations

import argparse
import resource
import sys
import time

import numpy as np

from arguments import object_source
from planners.objects import load_object
from planners.prepare import prepare_object
from planners.registry import make_planner
from planners.tasks import Task
from regrasp_gym.playback import Judge, validate
from regrasp_gym.world import World


def _faults() -> int:
    return resource.getrusage(resource.RUSAGE_SELF).ru_minflt


def _resident_mb() -> float:
    """This process's resident memory now (MB), from /proc (Linux); elsewhere its peak so far."""
    try:
        with open("/proc/self/statm") as f:
            return int(f.read().split()[1]) * resource.getpagesize() / 2**20
    except OSError:
        return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024


def _time_worlds(n: int, robot: bool) -> dict[str, tuple[float, float]]:
    """Per way ('new', 'renew'): median ms and page faults per world, the two ways alternating."""
    times: dict[str, list] = {"new": [], "renew": []}
    faults = {"new": 0, "renew": 0}
    kept = World(robot=robot)
    try:
        for _ in range(n):
            f, t = _faults(), time.perf_counter()
            World(robot=robot).close()
            times["new"].append(time.perf_counter() - t)
            faults["new"] += _faults() - f
            f, t = _faults(), time.perf_counter()
            kept.renew()
            times["renew"].append(time.perf_counter() - t)
            faults["renew"] += _faults() - f
    finally:
        kept.close()
    return {k: (float(np.median(v)) * 1e3, faults[k] / n) for k, v in times.items()}


def _reports_digest(reports) -> list:
    return [(r.final_pose.tobytes(), repr(r.contacts), r.dropped) for r in reports]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--object", type=object_source, default="box_part")
    ap.add_argument("--worlds", type=int, default=30)
    ap.add_argument("--plans", type=int, default=12)
    ap.add_argument("--rounds", type=int, default=3)
    ap.add_argument("--renews", type=int, default=300)
    ap.add_argument("--seed", type=int, default=0)
    args = ap.parse_args()
    if min(args.worlds, args.plans, args.rounds, args.renews) < 1:
        ap.error("--worlds, --plans, --rounds and --renews must be at least 1")
    # First, while the process is young: memory freed by later parts would hide what renewals keep.
    obj = load_object(args.object)
    print(f"renewing a world {args.renews} times, the object loaded into each ...", file=sys.stderr)
    with World(robot=False) as world:
        world.load_object("object", obj.mesh, pieces=obj.pieces)
        before = _resident_mb()
        for _ in range(args.renews):
            world.renew()
            world.load_object("object", obj.mesh, pieces=obj.pieces)
        after = _resident_mb()
    print(f"{args.renews} renewals with the object loaded again: resident memory {before:.0f} -> {after:.0f} MB "
          f"({round((after - before) / args.renews * 1e3)} kB per renewal)")
    print(f"timing {args.worlds} new and {args.worlds} renewed worlds, with the robot and without ...", file=sys.stderr)
    print("| world | new connection (ms) | renewed (ms) | new / renewed | page faults per world, new / renewed |")
    print("|---|---:|---:|---:|---:|")
    for robot in (True, False):
        r = _time_worlds(args.worlds, robot)
        print(f"| {'robot and table' if robot else 'table only (settle world)'} | {r['new'][0]:.1f} | "
              f"{r['renew'][0]:.1f} | {r['new'][0] / r['renew'][0]:.2f}x | {r['new'][1]:.0f} / {r['renew'][1]:.0f} |")

    prepared = prepare_object(obj)
    planner = make_planner("single", prepared)
    rng = np.random.default_rng(args.seed)
    n = min(len(prepared.placements), 4)
    jobs = []
    print(f"planning {args.plans} tasks ...", file=sys.stderr)
    for k in range(args.plans * 4):  # some tasks fail to plan; they are skipped
        task = Task(int(rng.integers(n)), int(rng.integers(n)), float(rng.uniform(-np.pi, np.pi)),
                    float(rng.uniform(-np.pi, np.pi)))
        plan = planner.plan(task, np.random.default_rng([args.seed, k]))
        if plan.success:
            jobs.append((task, plan))
        if len(jobs) == args.plans:
            break
    per_plan: dict[str, list] = {"validate": [], "judge": []}
    same = True
    with Judge() as judge:
        for i in range(args.rounds):
            print(f"round {i + 1}/{args.rounds} ...", file=sys.stderr)
            out = {}
            for way in (("validate", "judge") if i % 2 == 0 else ("judge", "validate")):
                t = time.perf_counter()
                out[way] = [(validate if way == "validate" else judge)(prepared, task, plan) for task, plan in jobs]
                per_plan[way].append((time.perf_counter() - t) / len(jobs))
            same &= _reports_digest(out["validate"]) == _reports_digest(out["judge"])
    v, j = (float(np.median(per_plan[w])) for w in ("validate", "judge"))
    print(f"\n{args.object}, {len(jobs)} single-arm plans, {args.rounds} rounds: validate (new worlds) "
          f"{v * 1e3:.1f} ms per plan, Judge (renewed worlds) {j * 1e3:.1f} ms per plan: {v / j:.2f}x; "
          f"the same reports to the bit: {'yes' if same else 'NO'}")


if __name__ == "__main__":
    main()
