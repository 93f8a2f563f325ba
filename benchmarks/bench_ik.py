"""IK against pybullet's calculateInverseKinematics (and roboticstoolbox's C++ ik_LM), same targets, one run.

    python benchmarks/bench_ik.py [--targets 2000] [--seed 0]

Targets are TCP poses of the right arm made by FK of random in-limit configurations.
A solve succeeds when its TCP is within 1e-4 m and 1e-3 rad of the target and every joint
is inside its limits (checked by pybullet's own FK for pybullet's answers, by ours for the
others'). pybullet solves the whole chain from the base, so its waist moves too; ours is
timed with the waist fixed (the planners' setting) and with the waist free (the same 7
joints as pybullet). pybullet and roboticstoolbox take one target per call; ours is timed
both ways: one target per call (N calls, what the planners' and environments' small calls
cost) and all targets in one batched call, each with the compiled fast path (the default)
and with it turned off (``ArmKinematics.FAST_PATH_ROWS = 0``, the numpy path alone).
roboticstoolbox-python is optional: without it its row is skipped with one line. "ms per
call" is per target for pybullet's repeated calls; throughput ratios are against pybullet's
defaults measured in the same run.

A second table takes the targets the planners really ask about: ``--candidates`` of the box
part's candidate grasps at every placement and yaw bin at the work spot (most of them out
of reach), solved as the tabletop sites solve them (seeds (2, 4) from the home pose), with
the reach shell (the default) and without it (``ArmKinematics.REACH_SHELL = False``), beside
roboticstoolbox's ``ik_LM`` on the same targets.
"""

from __future__ import annotations

import argparse
import copy
import sys
import time
import warnings
from contextlib import contextmanager

import numpy as np
import pybullet as pb

from planners.kinematics import ArmKinematics, RobotModel
from planners.resources import HIRONX_URDF, asset_path
from planners.transforms import invert_pose, matrix_to_quaternion, quaternion_to_matrix, rotation_angle

POS_TOL, ROT_TOL = 1e-4, 1e-3


@contextmanager
def reach_shell(on: bool):
    """Run with IK's reach shell on (the default) or off (every target tried)."""
    saved = ArmKinematics.REACH_SHELL
    ArmKinematics.REACH_SHELL = on
    try:
        yield
    finally:
        ArmKinematics.REACH_SHELL = saved


@contextmanager
def fast_path(on: bool):
    """Run with the compiled IK fast path on (the default) or off (the numpy path alone)."""
    saved = ArmKinematics.FAST_PATH_ROWS
    ArmKinematics.FAST_PATH_ROWS = saved if on else 0
    try:
        yield
    finally:
        ArmKinematics.FAST_PATH_ROWS = saved


def _judge(kin: ArmKinematics, q: np.ndarray, targets: np.ndarray) -> tuple[float, float]:
    """Fractions of answers q (N, dof), radians, on their world-frame targets: within the tolerances and inside
    the joint limits (success), and within the tolerances alone."""
    T = kin.fk(q)
    near = (np.linalg.norm(T[:, :3, 3] - targets[:, :3, 3], axis=1) < POS_TOL) & \
           (rotation_angle(T[:, :3, :3], targets[:, :3, :3]) < ROT_TOL)
    inside = np.all((q >= kin.lower) & (q <= kin.upper), axis=1)
    return float((near & inside).mean()), float(near.mean())


def candidate_targets(robot: RobotModel, n: int, seed: int) -> np.ndarray:
    """TCP poses (n, 4, 4), world, of the box part's candidate grasps at each placement and yaw bin at the work
    spot, for the right arm: a random n of them (the planners' tabletop sites ask for all)."""
    from planners.prepare import prepare_object
    from planners.regrasp import RegraspParams
    from planners.tasks import WORK_SPOT, table_pose

    prepared = prepare_object("box_part", robot=robot)
    p, g = prepared.placements, prepared.grasps
    bins = RegraspParams().yaw_bins
    T = np.concatenate([table_pose(p.poses[k], 2 * np.pi * b / bins, WORK_SPOT) @ g.poses[np.asarray(p.grasps[k], int)]
                        for k in range(len(p.poses)) for b in range(bins)])
    return T[np.sort(np.random.default_rng(seed).choice(len(T), size=min(n, len(T)), replace=False))]


def ours(robot: RobotModel, targets: np.ndarray, waist_free: bool, seed: int, fast: bool = True, per_call: int = 0,
         shell: bool = True, **kw) -> dict:
    """Our IK on all targets in one batched call (``per_call=0``) or ``per_call`` targets a call, best of 3 runs.

    The one-off setup is the seed table (built once per arm) plus, on the compiled path, the
    first call's extra cost: loading the kernels from numba's cache, or compiling them.
    """
    print(f"timing our IK on {len(targets)} targets, {per_call or len(targets)} a call ...", file=sys.stderr, flush=True)
    kin = robot.arm("right", waist_free=waist_free)
    t = time.perf_counter()
    kin.prepare()  # one-off, like loading a URDF; reported apart
    table = time.perf_counter() - t
    size = per_call or len(targets)
    with fast_path(fast), reach_shell(shell):
        # The first call's extra cost over a second one: the kernels' loading or compiling.
        t = time.perf_counter()
        kin.ik(targets[:1], np.random.default_rng(seed), **kw)
        first = time.perf_counter() - t
        t = time.perf_counter()
        kin.ik(targets[:1], np.random.default_rng(seed), **kw)
        first = max(first - (time.perf_counter() - t), 0.0) if fast else 0.0
        best = np.inf
        for _ in range(3):
            rng = np.random.default_rng(seed)
            q = []
            t = time.perf_counter()
            for i in range(0, len(targets), size):
                q.append(kin.ik(targets[i:i + size], rng, **kw).q)
            best = min(best, time.perf_counter() - t)
    ok, close = _judge(kin, np.concatenate(q), targets)
    return {"seconds": best, "success": ok, "close": close, "setup": table + first}


def pybullet_ik(robot: RobotModel, targets: np.ndarray, **kw) -> dict:
    print(f"timing pybullet's IK on {len(targets)} targets ...", file=sys.stderr, flush=True)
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


def rtb_ik(robot: RobotModel, targets: np.ndarray, **kw) -> dict | None:
    """roboticstoolbox-python's C++ Levenberg-Marquardt ``ik_LM`` (defaults: 30 iterations, 100 restarts, residual
    tolerance 1e-6 on 0.5 |e|^2), with the keywords ``kw``; or None when it is not installed.

    Its ETS of the right arm, from the parent joint of the arm's first link to the TCP, keeps the whole
    robot's joint indices (3..8), with which the C++ solver fails every target without a
    word; the joints are renumbered 0..5 and the ETS rebuilt. Its base is the chest frame
    at the waist angle 0 (z = 0), ours the world (the WAIST at z = 0.97): targets are
    turned into the chest frame before the (untimed) call.
    """
    try:
        import roboticstoolbox as rtb
    except ImportError:
        return None
    print(f"timing roboticstoolbox's ik_LM on {len(targets)} targets ...", file=sys.stderr, flush=True)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # Robot.URDF's deprecation notice
        urdf = rtb.Robot.URDF(str(asset_path(*HIRONX_URDF)))
    kin = robot.arm("right")
    first_link = robot.urdf.joints[kin.joint_names[0]].child  # the ETS starts with the joint into it
    chest_link = robot.urdf.joints[robot.description.waist_joint].child
    joints = iter(range(kin.dof))
    ets = []
    for et in urdf.ets(start=first_link, end=kin.tip):
        et = copy.deepcopy(et)
        if et.isjoint:
            et.jindex = next(joints)
        ets.append(et)
    ets = rtb.ETS(ets)
    chest = kin.link_poses(np.zeros(kin.dof))[chest_link][0]  # the chest in the world at waist angle 0
    local = invert_pose(chest) @ targets
    if np.abs(ets.eval(np.zeros(kin.dof)) - invert_pose(chest) @ kin.fk(np.zeros(kin.dof))).max() > 1e-9:
        raise RuntimeError("roboticstoolbox's chain does not match ours")
    elapsed, q = 0.0, np.zeros((len(targets), kin.dof))
    for i, T in enumerate(local):
        t = time.perf_counter()
        sol = ets.ik_LM(T, **kw)
        elapsed += time.perf_counter() - t
        q[i] = sol.q
    ok, close = _judge(kin, q, targets)
    return {"seconds": elapsed, "success": ok, "close": close, "setup": 0.0}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--targets", type=int, default=2000)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--candidates", type=int, default=2000,
                    help="candidate grasp targets for the second table (0: skip it)")
    args = ap.parse_args()
    if args.targets < 1 or args.candidates < 0:
        ap.error("--targets must be at least 1 and --candidates at least 0")
    robot = RobotModel()
    kin = robot.arm("right")
    targets = kin.fk(kin.random_configurations(np.random.default_rng(args.seed), args.targets))
    n = len(targets)
    rows = [
        ("pybullet calculateInverseKinematics (defaults)", 1, pybullet_ik(robot, targets)),
        ("pybullet calculateInverseKinematics (100 iterations)", 1,
         pybullet_ik(robot, targets, maxNumIterations=100, residualThreshold=1e-7)),
        ("pybullet calculateInverseKinematics (null space, joint limits)", 1,
         pybullet_ik(robot, targets, null_space=True)),
        ("pybullet calculateInverseKinematics, up to 20 calls per target", 1, pybullet_ik(robot, targets, repeats=20)),
    ]
    peer = rtb_ik(robot, targets)
    if peer is None:
        print("roboticstoolbox-python is not installed: its ik_LM rows are skipped")
    else:
        # Its default tolerance (0.5 |e|^2 < 1e-6) stops about 1e-3 off; 1e-10 (|e| < 1.4e-5) meets ours.
        rows += [("roboticstoolbox-python ik_LM (C++, defaults)", 1, peer),
                 ("roboticstoolbox-python ik_LM (C++, tol=1e-10)", 1, rtb_ik(robot, targets, tol=1e-10))]
    rows += [
        ("regrasp-gym IK, one target per call (compiled fast path, default)", 1,
         ours(robot, targets, False, args.seed + 1, per_call=1)),
        ("regrasp-gym IK, one target per call, numpy path only", 1,
         ours(robot, targets, False, args.seed + 1, fast=False, per_call=1)),
        ("regrasp-gym IK, 10 targets per call (compiled fast path)", 10,
         ours(robot, targets, False, args.seed + 1, per_call=10)),
        ("regrasp-gym batched IK, waist fixed (default)", n, ours(robot, targets, False, args.seed + 1)),
        ("regrasp-gym batched IK, waist fixed, numpy path only", n,
         ours(robot, targets, False, args.seed + 1, fast=False)),
        ("regrasp-gym batched IK, waist free (7 joints)", n, ours(robot, targets, True, args.seed + 1)),
        ("regrasp-gym batched IK, waist fixed, one seed round", n,
         ours(robot, targets, False, args.seed + 1, seeds_per_round=(1,), max_iterations=6)),
    ]
    base = rows[0][2]["seconds"] / n
    print(f"{n} right-arm targets; success = within {POS_TOL} m, {ROT_TOL} rad and joint limits\n")
    print("| solver | targets per call | solves/s | ms per call | success | on target, limits ignored "
          "| throughput vs pybullet defaults | one-off setup (s) |")
    print("|---|---:|---:|---:|---:|---:|---:|---:|")
    for name, per_call, r in rows:
        rate = n / r["seconds"]
        ms = r["seconds"] / -(-n // per_call) * 1e3
        print(f"| {name} | {per_call:,} | {rate:,.0f} | {ms:,.3f} | {r['success']:.1%} | {r['close']:.1%} "
              f"| {rate * base:.1f}x | {r['setup']:.2f} |")
    if args.candidates:
        _candidates(robot, args)


def _candidates(robot: RobotModel, args) -> None:
    """The second table: candidate grasps at tabletop poses, the tabletop sites' IK with and without the shell."""
    targets = candidate_targets(robot, args.candidates, args.seed)
    n = len(targets)
    home = robot.home[robot.columns("right")]
    kw = dict(seeds_per_round=(2, 4), q0=home)
    rows = [("regrasp-gym batched IK, seeds (2, 4), reach shell (default)", n,
             ours(robot, targets, False, args.seed + 1, **kw)),
            ("regrasp-gym batched IK, seeds (2, 4), no reach shell", n,
             ours(robot, targets, False, args.seed + 1, shell=False, **kw)),
            ("regrasp-gym IK, one target per call, seeds (2, 4), reach shell", 1,
             ours(robot, targets, False, args.seed + 1, per_call=1, **kw)),
            ("regrasp-gym IK, one target per call, seeds (2, 4), no reach shell", 1,
             ours(robot, targets, False, args.seed + 1, per_call=1, shell=False, **kw))]
    peer = rtb_ik(robot, targets, tol=1e-10)
    if peer is not None:
        rows.append(("roboticstoolbox-python ik_LM (C++, tol=1e-10)", 1, peer))
    shell_off = rows[1][2]["seconds"]
    out = (~robot.arm("right").within_reach_shell(targets)).mean()
    print(f"\n{n} candidate grasps of the box part at its placements and yaw bins (right arm); "
          f"{out:.1%} of them outside the reach shell\n")
    print("| solver | targets per call | targets settled/s | ms per call | reached | time vs batched, no shell |")
    print("|---|---:|---:|---:|---:|---:|")
    for name, per_call, r in rows:
        print(f"| {name} | {per_call:,} | {n / r['seconds']:,.0f} | {r['seconds'] / -(-n // per_call) * 1e3:,.3f} "
              f"| {r['success']:.1%} | {r['seconds'] / shell_off:.2f}x |")


if __name__ == "__main__":
    main()
