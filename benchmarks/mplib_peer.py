"""MPlib's RRTConnect on bench_motion's queries, run in MPlib's own Python environment.

    /path/to/mplib-venv/bin/python benchmarks/mplib_peer.py JOB.json RESULT.json

MPlib pins numpy<2, so it lives in a virtual environment of its own that does not have
regrasp-gym installed; this script therefore imports only the standard library, numpy and
mplib, and learns everything about the robot and the scene from the job file that
``bench_motion.py`` writes with the project's robot description:

``urdf``, ``srdf``: the robot's files; ``end_link``: the arm's TCP link (MPlib's move
group); ``arm_joints``: the six joints a query moves; ``joint_values``: every joint's value
(name -> rad) while the arm moves (the waist, head, other arm and the fingers, open);
``base_pose``: the robot's root in the world (4x4); ``allowed``: link pairs that may touch
(the SRDF's and every parent and child, as in the project's collision model; MPlib reads
only the SRDF's); ``obstacles``: boxes as ``{"name", "pose" (4x4), "size" (3,)}`` in the
world (the three boxes and the table's top and legs); ``queries``: (n, 2, 6) start and goal
arm joints; ``time_limit`` (s), ``range`` (rad, RRTConnect's longest extension), ``seed``.

The result holds, per query, whether MPlib found an exact solution, the seconds of the
planning call, the joint-space length of its path over the six arm joints, and whether
the start and goal are collision-free in MPlib's own model (its FCL shapes from the URDF,
no clearance), with the link pairs that collide when they are not.
"""

from __future__ import annotations

import json
import sys
import time

import mplib
import numpy as np
from mplib.collision_detection import fcl
from mplib.planning.ompl import FixedJoint


def build_planner(job: dict) -> mplib.Planner:
    """An mplib.Planner for the job's arm, with its obstacles in the planning world and its allowed pairs."""
    planner = mplib.Planner(job["urdf"], job["end_link"], srdf=job["srdf"])
    planner.set_base_pose(mplib.Pose(np.asarray(job["base_pose"], dtype=float)))
    for ob in job["obstacles"]:
        shape = fcl.CollisionObject(fcl.Box(np.asarray(ob["size"], dtype=float)))
        planner.planning_world.add_object(
            fcl.FCLObject(ob["name"], mplib.Pose(np.asarray(ob["pose"], dtype=float)), [shape], [mplib.Pose()]))
    # MPlib's model tests every pair of links its SRDF does not disable, parent and child
    # included; without these entries the arm's joints collide with their own neighbours.
    for a, b in job["allowed"]:
        planner.acm.set_entry(a, b, True)
    return planner


def full_state(planner: mplib.Planner, job: dict, q_arm) -> np.ndarray:
    """MPlib's full qpos (its own joint order): the arm's six joints from q_arm, the rest from the job."""
    names = planner.user_joint_names
    q = np.array([job["joint_values"][n] for n in names], dtype=float)
    for name, value in zip(job["arm_joints"], q_arm):
        q[names.index(name)] = value
    return q


def collisions(planner: mplib.Planner, q: np.ndarray) -> list[str]:
    """The colliding pairs ("a|b") of a full configuration in MPlib's world: self and environment."""
    found = planner.check_for_self_collision(q) + planner.check_for_env_collision(q)
    return sorted({f"{c.link_name1 or c.object_name1}|{c.link_name2 or c.object_name2}" for c in found})


def run(job: dict) -> dict:
    """Plan every query of the job with MPlib's RRTConnect; per-query results and a few notes."""
    mplib.set_global_seed(int(job.get("seed", 0)))
    planner = build_planner(job)
    names = planner.user_joint_names
    group = list(planner.move_group_joint_indices)
    arm_cols = [names.index(n) for n in job["arm_joints"]]
    # MPlib's move group is the chain from the URDF root to the TCP, so it includes the waist;
    # every joint of it that is not one of the arm's six is held where the job puts it.
    fixed = [i for i in group if i not in arm_cols]
    arm_in_group = [group.index(c) for c in arm_cols]
    rows = []
    for s, g in np.asarray(job["queries"], dtype=float):
        start, goal = full_state(planner, job, s), full_state(planner, job, g)
        bad_start, bad_goal = collisions(planner, start), collisions(planner, goal)
        # What plan_qpos does before planning: put the robot at the start (the fixed joints'
        # values come from there). We time the RRTConnect call itself, as the other rows of
        # bench_motion do; plan_qpos would add a TOPP time parametrisation of the path.
        planner.robot.set_qpos(start, True)
        pins = {FixedJoint(0, i, float(start[i])) for i in fixed}
        t = time.perf_counter()
        status, path = planner.planner.plan(start[group], [goal[group]], time=float(job["time_limit"]),
                                            range=float(job["range"]), fixed_joints=pins, simplify=False)
        dt = time.perf_counter() - t
        ok = status == "Exact solution"
        length = None
        if ok:
            arm = np.asarray(path)[:, arm_in_group]
            length = float(np.linalg.norm(np.diff(arm, axis=0), axis=1).sum())
        rows.append({"success": ok, "seconds": dt, "length": length, "status": status,
                     "start_free": not bad_start, "goal_free": not bad_goal,
                     "start_collisions": bad_start, "goal_collisions": bad_goal})
    return {"mplib_version": mplib.__version__, "move_group_joints": [names[i] for i in group],
            "fixed_joints": [names[i] for i in fixed], "rows": rows}


def main() -> None:
    """Read the job file named first on the command line, write the result to the second."""
    if len(sys.argv) != 3:
        sys.exit(f"usage: {sys.argv[0]} JOB.json RESULT.json")
    with open(sys.argv[1]) as f:
        job = json.load(f)
    result = run(job)
    with open(sys.argv[2], "w") as f:
        json.dump(result, f)


if __name__ == "__main__":
    main()
