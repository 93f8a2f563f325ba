"""Collect the arm-count predictor's dataset: the planners on many tasks over a procedural object family.

    python train/collect_rollouts.py [--family 18] [--seed 0] [--trials 5] [--placements all]
                                     [--workers 2] [--backend local|ray] [--out rollouts]

Writes the family as STL (with convex pieces) into OUT/objects, runs the single-arm,
dual-arm and mixed planners on every (initial, goal) placement pair of every object with
``--trials`` random yaws each, every plan played back in pybullet (the comparison
experiment's runner: parallel workers or Ray, a progress bar, and resumable: run it again
to go on), then writes OUT/dataset.npz and OUT/dataset.json (see agents.dataset).
``--from-results DIR`` makes the dataset of a finished ``regrasp compare`` run instead (the
paper's three objects, say).
"""

from __future__ import annotations

import argparse
from pathlib import Path

from agents.dataset import build_dataset
from planners.family import family, write_family
from planners.registry import PLANNERS
from regrasp_gym.experiment import CompareConfig, run_compare


def main(argv=None) -> Path:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--family", type=int, default=18, help="objects in the family (the kinds in turn)")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--trials", type=int, default=5, help="random-yaw tasks per placement pair")
    ap.add_argument("--planner-seeds", type=int, default=1,
                    help="plans per task and planner, each with its own planner seed (the tie-aware oracle needs 4)")
    ap.add_argument("--planners", nargs="+", default=list(PLANNERS), choices=PLANNERS)
    ap.add_argument("--placements", choices=["stable", "all"], default="all")
    ap.add_argument("--max-placements", type=int, default=4)
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--backend", choices=["local", "ray"], default="local")
    ap.add_argument("--no-validate", action="store_true")
    ap.add_argument("--no-progress", action="store_true")
    ap.add_argument("--cloud-points", type=int, default=256)
    ap.add_argument("--out", default="rollouts")
    ap.add_argument("--from-results", metavar="DIR",
                    help="no collecting: the dataset of a finished comparison run (regrasp compare --out DIR)")
    args = ap.parse_args(argv)
    if min(args.family, args.trials, args.planner_seeds, args.workers, args.max_placements, args.cloud_points) < 1:
        ap.error("--family, --trials, --planner-seeds, --workers, --max-placements and --cloud-points must be "
                 "at least 1")
    out = Path(args.out)
    if args.from_results:
        arrays = build_dataset(args.from_results, out / "dataset.npz", cloud_points=args.cloud_points)
        print(f"{len(arrays['object'])} tasks from {args.from_results} in {out / 'dataset.npz'}")
        return out / "dataset.npz"
    paths = write_family(family(args.family, args.seed), out / "objects")
    config = CompareConfig(objects=tuple(str(p) for p in paths), planners=tuple(args.planners), trials=args.trials,
                           seed=args.seed, planner_seeds=args.planner_seeds,
                           placements=args.placements, max_placements=args.max_placements,
                           validate=not args.no_validate)
    log = run_compare(config, out / "runs", workers=args.workers, backend=args.backend,
                      progress=not args.no_progress)
    arrays = build_dataset(out / "runs", out / "dataset.npz", cloud_points=args.cloud_points)
    print(f"{log.plans} plans run now ({log.skipped} before) in {log.wall_time:.0f} s; "
          f"{len(arrays['object'])} tasks in {out / 'dataset.npz'}")
    return out / "dataset.npz"


if __name__ == "__main__":
    main()
