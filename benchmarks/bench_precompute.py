"""Cold precomputation per object: every stage an object needs before its first plan, into an empty cache.

    python benchmarks/bench_precompute.py [--objects t_tube l_block box_part] [--workers 2 1]

Each object runs in a fresh process with an empty disk cache, so nothing is shared between
objects (the robot-wide hand-over map included) and the numba kernels come from their own
on-disk cache as in any later process. Stages, in the order the environments and planners
first need them: grasps and placements; the hand-over position map (robot-wide, once per
robot); the hand-over tables (the IK of every grasp at every hand-over rotation, and the
hand-hand matrix), in ``--workers`` processes; the tabletop reach of both arms at every
placement and yaw bin (the planners' intermediate poses). Then the same from the warm cache.
The hand-over map belongs to the robot, not to an object: "the object's own" leaves it out.
Each ``--workers`` value is one run of every object; the ratio compares each to the first.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile

from arguments import object_source

STAGES = ("grasps and placements", "hand-over map", "hand-over tables", "tabletop reach")


def _stages(name: str, workers: int) -> dict:
    """Seconds per stage for one object, in this process (its cache set by the caller)."""
    import time

    from planners.description import ARMS
    from planners.handover import handover_map, handover_set
    from planners.objects import load_object
    from planners.prepare import prepare_object
    from planners.registry import make_planner
    from planners.tasks import WORK_SPOT

    out = {}
    t = time.perf_counter()
    prepared = prepare_object(load_object(name))
    out["grasps and placements"] = time.perf_counter() - t
    t = time.perf_counter()
    handover_map()
    out["hand-over map"] = time.perf_counter() - t
    t = time.perf_counter()
    handover_set(prepared, workers=workers)
    out["hand-over tables"] = time.perf_counter() - t
    t = time.perf_counter()
    make_planner("single", prepared).intermediate_sites(WORK_SPOT, arms=ARMS)
    out["tabletop reach"] = time.perf_counter() - t
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--objects", nargs="+", type=object_source, default=["t_tube", "l_block", "box_part"])
    ap.add_argument("--workers", nargs="+", type=int, default=[2, 1],
                    help="processes for the hand-over tables; one run per value (default: 2, then 1)")
    ap.add_argument("--child", nargs=2, metavar=("OBJECT", "WORKERS"), help=argparse.SUPPRESS)
    args = ap.parse_args()
    if args.child:
        print(json.dumps(_stages(args.child[0], int(args.child[1]))))
        return
    if any(w < 1 for w in args.workers):
        ap.error("--workers must be at least 1")
    print("| object | hand-over workers | " + " | ".join(f"{s} (s)" for s in STAGES)
          + " | cold total (s) | the object's own, the map aside (s) | vs first run | warm total (s) |")
    print("|---|---:|" + "---:|" * (len(STAGES) + 4))
    first: dict = {}
    for workers in args.workers:
        for name in args.objects:
            with tempfile.TemporaryDirectory(prefix="regrasp_bench_cache_") as cache:
                env = {**os.environ, "REGRASP_GYM_CACHE": cache, "REGRASP_GYM_QUIET": "1"}
                runs = []
                for _ in range(2):  # cold, then warm from what the first run wrote
                    print(f"{name}: {'warm' if runs else 'cold'} precomputation, {workers} worker(s) ...",
                          file=sys.stderr, flush=True)
                    done = subprocess.run([sys.executable, __file__, "--child", name, str(workers)], env=env,
                                          capture_output=True, text=True)
                    if done.returncode:
                        sys.exit(f"{name}: the precomputation failed:\n{done.stderr.strip()}")
                    runs.append(json.loads(done.stdout.strip().splitlines()[-1]))
            cold, warm = sum(runs[0].values()), sum(runs[1].values())
            first.setdefault(name, cold)
            print(f"| {name} | {workers} | " + " | ".join(f"{runs[0][s]:.2f}" for s in STAGES)
                  + f" | {cold:.1f} | {cold - runs[0]['hand-over map']:.1f} | {cold / first[name]:.2f}x | {warm:.2f} |",
                  flush=True)


if __name__ == "__main__":
    main()
