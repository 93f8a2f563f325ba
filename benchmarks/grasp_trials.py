"""Grasps tried in pybullet with a free gripper, held by friction alone (regrasp_gym.grasp_check).

    python benchmarks/grasp_trials.py --grasps 100

Per built-in object, grasps drawn evenly over its 4 most stable placements' usable grasps,
the object on the table at a random yaw: the open hand comes down its approach, closes
under the 2F-85's lowest grip force (20 N), lifts the object 0.10 m in half a second and
holds it for a second. Each trial ends held, or by what went wrong.
"""

from __future__ import annotations

import argparse
import time

import numpy as np
from tqdm import tqdm

from planners.objects import BUILTIN_OBJECTS
from planners.prepare import prepare_object
from regrasp_gym.grasp_check import CAUSES, sample_grasps, try_grasps


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--grasps", type=int, default=100, help="grasps per object")
    ap.add_argument("--friction", type=float, default=0.5, help="the pads' Coulomb coefficient")
    ap.add_argument("--seed", type=int, default=0)
    args = ap.parse_args()
    rows = []
    for name in BUILTIN_OBJECTS:
        p = prepare_object(name)
        rng = np.random.default_rng(args.seed)
        trials = sample_grasps(p, args.grasps, rng)
        t = time.perf_counter()
        with tqdm(total=len(trials), desc=f"{name}: grasps tried") as bar:
            out = try_grasps(p, trials, rng, friction=args.friction, progress=bar.update)
        rows.append((name, out, time.perf_counter() - t))
    print("| object | grasps tried | " + " | ".join(CAUSES) + " | share held | largest slip of the held (mm, deg) "
          "| seconds |")
    print("|---|---:|" + "---:|" * len(CAUSES) + "---:|---|---:|")
    for name, out, s in rows:
        c = out.counts()
        held = out.held
        worst = (f"{1e3 * out.slip[held].max():.1f}, {np.degrees(out.turn[held].max()):.1f}" if held.any() else "-")
        print(f"| {name} | {len(out.cause)} | " + " | ".join(str(c[k]) for k in CAUSES)
              + f" | {100 * held.mean():.0f}% | {worst} | {s:.0f} |")
    print("\nThe grasps that did not hold (rank: by epsilon quality, best 0):\n")
    for name, out, _ in rows:
        g = prepare_object(name).grasps  # from the cache
        for i in np.flatnonzero(~out.held):
            k = out.grasp[i]
            axis = np.diff(g.contacts[k], axis=0)[0]
            axis /= np.linalg.norm(axis)
            lean = np.degrees(np.arccos(np.clip(np.abs(g.normals[k] @ axis), 0.0, 1.0))).max()
            print(f"- {name}: {out.cause[i]}, grasp {k} of {len(g)}, quality {g.quality[k]:.3f}, contacts "
                  f"{1e3 * g.jaw[k]:.1f} mm apart, a contact normal {lean:.1f} deg from the closing axis; "
                  f"moved {1e3 * out.slip[i]:.1f} mm, {np.degrees(out.turn[i]):.1f} deg in the hand")


if __name__ == "__main__":
    main()
