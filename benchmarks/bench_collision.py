"""Batched collision checks against pybullet's contact queries, same configurations, one run.

    python benchmarks/bench_collision.py [--configs 2000] [--seed 0]

The scene: the HiroNX, its table and a 0.06 m x 0.08 m cylinder at the work spot. Each
configuration sets both arms at random within their limits (waist within +-0.5 rad, jaws
anywhere in the stroke). pybullet's time per configuration is setting the joints plus
its contact queries (the robot's self-contacts after collision detection, closest points
against the table and the object); ours is one batched call, at several batch sizes (a
motion planner checks an edge's waypoints in one call). Our checks run the compiled
link_poses and broad phase (planners/collision_kernels.py) unless a row says "numpy path"
(``FAST_PATH_ROWS = 0`` on the robot and the collision model): the small batches the
planners make (1 and 10 configurations a call) are timed both ways. "ms per call" is a
call's time (pybullet: one configuration's).
"""

from __future__ import annotations

import argparse
import time

import numpy as np
import trimesh

from planners.collision import CollisionModel
from planners.kinematics import RobotModel
from planners.transforms import make_pose
from regrasp_gym.world import World


def configurations(robot: RobotModel, n: int, seed: int):
    rng = np.random.default_rng(seed)
    q = np.tile(robot.home, (n, 1))
    waist = robot.joint_order.index(robot.description.waist_joint)
    arms = robot.description.arm_columns
    q[:, waist] = rng.uniform(-0.5, 0.5, n)
    q[:, arms] = rng.uniform(robot.lower[arms], robot.upper[arms], size=(n, len(arms)))
    return q, rng.uniform(*robot.jaw_limits, size=(n, 2))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--configs", type=int, default=2000)
    ap.add_argument("--seed", type=int, default=0)
    args = ap.parse_args()
    robot = RobotModel()
    obj = trimesh.creation.cylinder(radius=0.03, height=0.08, sections=24)
    pose = make_pose(None, (0.40, -0.10, 0.955))
    q, jaw = configurations(robot, args.configs, args.seed)

    with World() as world:
        world.load_object("object", obj, pose, mass=0.0)
        theirs = np.zeros(len(q), bool)
        t = time.perf_counter()
        for i in range(len(q)):
            world.set_joint_positions(q[i], jaw[i])
            theirs[i] = bool(world.contacts("robot", max_distance=0.0))
        pb_time = time.perf_counter() - t

    rows = [("pybullet: set joints + contact queries (self, table, object)", pb_time, theirs, len(q))]
    for phase, compiled, batches in (("auto", True, (len(q), 64, 10, 1)), ("auto", False, (len(q), 10, 1)),
                                     ("fcl", True, (len(q),))):
        model = CollisionModel(robot, narrow_phase=phase)
        model.add_obstacle("object", [obj], pose)
        # The instances' limits switch the compiled paths off for the numpy rows (the class's stay).
        model.FAST_PATH_ROWS = CollisionModel.FAST_PATH_ROWS if compiled else 0
        robot.FAST_PATH_ROWS = RobotModel.FAST_PATH_ROWS if compiled else 0
        label = "box test + FCL" if phase == "auto" else "box prune, then FCL for every pair left"
        if not compiled:
            label += ", numpy path"
        for batch in batches:
            model.check(q[:batch], jaw[:batch])  # warm up (and compile)
            verdict = np.zeros(len(q), bool)
            t = time.perf_counter()
            for s in range(0, len(q), batch):
                verdict[s:s + batch] = model.check(q[s:s + batch], jaw[s:s + batch]).collides
            rows.append((f"regrasp-gym ({label}), batches of {batch}", time.perf_counter() - t, verdict,
                         -(-len(q) // batch)))
    del robot.FAST_PATH_ROWS
    print(f"{len(q)} configurations, {theirs.mean():.1%} of them in collision (pybullet)\n")
    print("| checker | configs/s | ms per call | vs pybullet | verdicts equal to pybullet's |")
    print("|---|---:|---:|---:|---:|")
    for name, sec, verdict, calls in rows:
        print(f"| {name} | {len(q) / sec:,.0f} | {1e3 * sec / calls:.3f} | {pb_time / sec:.1f}x | "
              f"{(verdict == theirs).mean():.2%} |")


if __name__ == "__main__":
    main()
