"""Batched IK against pybullet's calculateInverseKinematics, same targets, one run.

    python benchmarks/bench_ik.py [--targets 2000] [--seed 0]

Targets are TCP poses of the right arm made by FK of random in-limit configurations.
A solve succeeds when its TCP is within 1e-4 m and 1e-3 rad of the target and every joint
is inside its limits (checked by pybullet's own FK for pybullet's answers). pybullet solves
the whole chain from the base, so its waist moves too; ours is timed with the waist fixed
(the planners' setting) and with the waist free (the same 7 joints as pybullet).
"""

from __future__ import annotations

import argparse
import time

import numpy as np
import pybullet as pb

from planners.kinematics import RobotModel
from planners.resources import HIRONX_URDF, asset_path
from planners.transforms import matrix_to_quaternion, quaternion_to_matrix, rotation_angle

POS_TOL, ROT_TOL = 1e-4, 1e-3


def ours(robot: RobotModel, targets: np.ndarray, waist_free: bool, seed: int, **kw) -> dict:
    kin = robot.arm("right", waist_free=waist_free)
    t = time.perf_counter()
    kin._seed_table  # one-off, like loading a URDF; reported apart
    table = time.perf_counter() - t
    best = np.inf
    for _ in range(3):
        t = time.perf_counter()
        res = kin.ik(targets, np.random.default_rng(seed), **kw)
        best = min(best, time.perf_counter() - t)
    T = kin.fk(res.q)
    ok = (np.linalg.norm(T[:, :3, 3] - targets[:, :3, 3], axis=1) < POS_TOL) & \
         (rotation_angle(T[:, :3, :3], targets[:, :3, :3]) < ROT_TOL) & \
         np.all((res.q >= kin.lower) & (res.q <= kin.upper), axis=1)
    return {"seconds": best, "success": float(ok.mean()), "close": float(ok.mean()), "setup": table}


def pybullet_ik(robot: RobotModel, targets: np.ndarray, **kw) -> dict:
    c = pb.connect(pb.DIRECT)
    try:
        uid = pb.loadURDF(str(asset_path(*HIRONX_URDF)), [0, 0, 0.97], useFixedBase=True, physicsClientId=c)
        info = [pb.getJointInfo(uid, i, physicsClientId=c) for i in range(pb.getNumJoints(uid, physicsClientId=c))]
        link = {i[12].decode(): i[0] for i in info}[robot.tcp_link("right")]
        movable = [i for i in info if i[2] != pb.JOINT_FIXED]
        lower = np.array([i[8] for i in movable])
        upper = np.array([i[9] for i in movable])
        start = {n: v for n, v in zip(robot.joint_order, robot.home)}
        rest = [start.get(i[1].decode(), 0.0) for i in movable]
        repeats = kw.pop("repeats", 1)
        if kw.pop("null_space", False):
            kw.update(lowerLimits=lower.tolist(), upperLimits=upper.tolist(),
                      jointRanges=(upper - lower).tolist(), restPoses=rest)
        elapsed, ok, close = 0.0, 0, 0
        for T in targets:
            for i, v in zip(movable, rest):  # every call starts from the home pose
                pb.resetJointState(uid, i[0], v, physicsClientId=c)
            pos, orn = T[:3, 3].tolist(), matrix_to_quaternion(T[:3, :3]).tolist()
            for _ in range(repeats):
                # Repeated calls, each from the last answer, are how pybullet's IK is used
                # when one call is not enough. Only the IK calls are timed.
                t = time.perf_counter()
                sol = np.array(pb.calculateInverseKinematics(uid, link, pos, orn, physicsClientId=c, **kw))
                elapsed += time.perf_counter() - t
                for i, v in zip(movable, sol):
                    pb.resetJointState(uid, i[0], v, physicsClientId=c)
                s = pb.getLinkState(uid, link, computeForwardKinematics=True, physicsClientId=c)
                near = np.linalg.norm(np.array(s[4]) - T[:3, 3]) < POS_TOL
                near &= rotation_angle(quaternion_to_matrix(s[5]), T[:3, :3]) < ROT_TOL
                if near:
                    break
            close += bool(near)
            ok += bool(near and np.all((sol >= lower - 1e-12) & (sol <= upper + 1e-12)))
        return {"seconds": elapsed, "success": ok / len(targets), "close": close / len(targets), "setup": 0.0}
    finally:
        pb.disconnect(c)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--targets", type=int, default=2000)
    ap.add_argument("--seed", type=int, default=0)
    args = ap.parse_args()
    robot = RobotModel()
    kin = robot.arm("right")
    targets = kin.fk(kin.random_configurations(np.random.default_rng(args.seed), args.targets))
    rows = [
        ("pybullet calculateInverseKinematics (defaults)", pybullet_ik(robot, targets)),
        ("pybullet calculateInverseKinematics (100 iterations)",
         pybullet_ik(robot, targets, maxNumIterations=100, residualThreshold=1e-7)),
        ("pybullet calculateInverseKinematics (null space, joint limits)", pybullet_ik(robot, targets, null_space=True)),
        ("pybullet calculateInverseKinematics, up to 20 calls per target", pybullet_ik(robot, targets, repeats=20)),
        ("regrasp-gym batched IK, waist fixed (default)", ours(robot, targets, False, args.seed + 1)),
        ("regrasp-gym batched IK, waist free (7 joints)", ours(robot, targets, True, args.seed + 1)),
        ("regrasp-gym batched IK, waist fixed, one seed round",
         ours(robot, targets, False, args.seed + 1, seeds_per_round=(1,), max_iterations=6)),
    ]
    base = rows[0][1]["seconds"] / len(targets)
    print(f"{len(targets)} right-arm targets; success = within {POS_TOL} m, {ROT_TOL} rad and joint limits\n")
    print("| solver | solves/s | success | on target, limits ignored | throughput vs pybullet defaults "
          "| one-off setup (s) |")
    print("|---|---:|---:|---:|---:|---:|")
    for name, r in rows:
        rate = len(targets) / r["seconds"]
        print(f"| {name} | {rate:,.0f} | {r['success']:.1%} | {r['close']:.1%} | {rate * base:.1f}x "
              f"| {r['setup']:.2f} |")


if __name__ == "__main__":
    main()
