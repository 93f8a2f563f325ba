"""Our RRT-connect against OMPL's RRTConnect: same scene, same collision checker, same queries.

    pip install ompl && python benchmarks/bench_motion.py [--queries 100] [--time-limit 5]

The scene: the HiroNX, its table and three boxes around the work spot. Queries join two
collision-free right-arm configurations with the hand over the table (IK of random poses).
Both planners see one validity checker: ArmChecker, which demands a 5 mm clearance and
spaces the waypoints of an edge so that nothing moves more than 10 mm between two checked
ones. "OMPL + our edge check" hands OMPL that checker as its motion validator (edges
checked in one batch, as ours are); "OMPL, per state" lets OMPL's own discrete motion
validator call the checker one state at a time at the same average spacing. Both planners
extend 1 rad at most (our default). Ours includes shortcut smoothing in its time; OMPL's path is
taken as it comes, unsimplified.

"MPlib RRTConnect (its own collision checking)" is an optional peer: MPlib pins numpy<2, so
it runs in a Python environment of its own (``--mplib-python PATH``, default the
``MPLIB_PYTHON`` environment variable; without either the row is skipped), where
``mplib_peer.py`` plans the same queries in the same scene (boxes and table as boxes, the
other joints held at home, fingers open), range 1 rad, unsimplified, timing MPlib's RRTConnect
call. MPlib checks with its own model (FCL on the URDF's shapes, no clearance, its own edge
checking), so the row is the same queries, not the same checker; queries whose start or goal
MPlib finds in collision count as failures, and their number is printed under the table.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import tempfile
import time
from pathlib import Path

import numpy as np
import trimesh

from planners.collision import CollisionModel
from planners.description import ARMS
from planners.kinematics import RobotModel
from planners.motion import ArmChecker, MotionParams, free_configurations, path_length, rrt_connect
from planners.resources import HIRONX_SRDF, HIRONX_URDF, asset_path
from planners.transforms import make_pose

BOXES = [((0.38, -0.12, 1.05), (0.06, 0.06, 0.26)), ((0.50, -0.32, 1.00), (0.10, 0.05, 0.16)),
         ((0.30, -0.40, 1.20), (0.05, 0.20, 0.05))]
STEP = MotionParams().step


def scene():
    robot = RobotModel()
    model = CollisionModel(robot)
    for k, (centre, size) in enumerate(BOXES):
        model.add_obstacle(f"box{k}", [trimesh.creation.box(size)], make_pose(None, centre))
    return robot, ArmChecker(model, "right", robot.home)


def queries(robot, checker, n: int, seed: int) -> np.ndarray:
    """n (start, goal) pairs of free right-arm configurations with the hand over the table."""
    return free_configurations(robot.arm("right"), checker, 2 * n, np.random.default_rng(seed),
                               [0.25, -0.45, 0.98], [0.55, 0.05, 1.25]).reshape(n, 2, 6)


def ours(checker, kin, qs, time_limit):
    rows = []
    for i, (s, g) in enumerate(qs):
        r = rrt_connect(s, g, checker, kin.lower, kin.upper, np.random.default_rng(i),
                        MotionParams(step=STEP, time_limit=time_limit))
        rows.append((r.success, r.seconds, path_length(r.path) if r.success else np.nan))
    return rows


def ompl_rows(checker, kin, qs, time_limit, batched: bool):
    from ompl import base as ob
    from ompl import geometric as og
    from ompl import util as ou

    ou.setLogLevel(ou.LOG_NONE)
    space = ob.RealVectorStateSpace(6)
    bounds = ob.RealVectorBounds(6)
    for k in range(6):
        bounds.setLow(k, float(kin.lower[k]))
        bounds.setHigh(k, float(kin.upper[k]))
    space.setBounds(bounds)

    def vec(s):
        return np.array([s[k] for k in range(6)])

    rows = []
    for i, (s, g) in enumerate(qs):
        ou.RNG.setSeed(i + 1)
        ss = og.SimpleSetup(space)
        si = ss.getSpaceInformation()
        ss.setStateValidityChecker(lambda st: bool(checker(vec(st)[None])[0]))
        if batched:
            class Edge(ob.MotionValidator):
                def checkMotion(self, a, b, *rest):
                    pts = checker.waypoints(vec(a), vec(b))[1:]
                    return bool(np.all(checker(pts)))

            validator = Edge(si)
            si.setMotionValidator(validator)
        else:
            # The same average waypoint spacing as the batched check, in OMPL's terms.
            spacing = 2 * checker.margin / float(np.mean(checker.reach))
            si.setStateValidityCheckingResolution(spacing / space.getMaximumExtent())
        start, goal = space.allocState(), space.allocState()
        for k in range(6):
            start[k], goal[k] = float(s[k]), float(g[k])
        ss.setStartAndGoalStates(start, goal)
        planner = og.RRTConnect(si)
        planner.setRange(STEP)
        ss.setPlanner(planner)
        t = time.perf_counter()
        solved = ss.solve(time_limit)
        dt = time.perf_counter() - t
        ok = bool(solved) and ss.haveExactSolutionPath()
        length = ss.getSolutionPath().length() if ok else np.nan
        rows.append((ok, dt, length))
    return rows


def mplib_job(robot, checker, qs, time_limit) -> dict:
    """The job for mplib_peer.py: the robot, the scene and the queries, every name from the project's description."""
    model = checker.model
    values = dict(zip(robot.joint_order, map(float, checker.base)))
    # The fingers, open as ArmChecker (jaw=None) has them; MPlib plans them as ordinary joints.
    for a, width in zip(ARMS, robot.open_jaws):
        fingers = robot.gripper(a).joint_values(width)
        values.update({n: float(np.asarray(v).reshape(-1)[0]) for n, v in fingers.items()})
    table = model.table_shapes
    obstacles = [{"name": f"{name}{k}", "pose": T.tolist(), "size": (2 * h).tolist()}
                 for k, (name, T, h) in enumerate(zip(table.link, table.origin, table.half))]
    obstacles += [{"name": f"box{k}", "pose": make_pose(None, c).tolist(), "size": list(size)}
                  for k, (c, size) in enumerate(BOXES)]
    return {"urdf": str(asset_path(*HIRONX_URDF)), "srdf": str(asset_path(*HIRONX_SRDF)),
            "end_link": robot.tcp_link(checker.arm),
            "arm_joints": list(robot.description.arm(checker.arm).joints), "joint_values": values,
            "base_pose": robot.base_pose.tolist(), "allowed": sorted(sorted(p) for p in model.allowed),
            "obstacles": obstacles, "queries": np.asarray(qs).tolist(), "time_limit": time_limit,
            "range": STEP, "seed": 1}  # OMPL warns on a seed of 0 and uses 1


def mplib_rows(python: str, robot, checker, qs, time_limit):
    """MPlib's rows, planned by mplib_peer.py under another Python (MPlib's own venv), and its result."""
    with tempfile.TemporaryDirectory() as tmp:
        job, out = Path(tmp, "job.json"), Path(tmp, "result.json")
        job.write_text(json.dumps(mplib_job(robot, checker, qs, time_limit)))
        subprocess.run([python, str(Path(__file__).with_name("mplib_peer.py")), str(job), str(out)],
                       check=True, stdout=subprocess.DEVNULL)  # MPlib prints per-call chatter
        result = json.loads(out.read_text())
    rows = [(r["success"], r["seconds"], np.nan if r["length"] is None else r["length"]) for r in result["rows"]]
    return rows, result


def summary(name, rows):
    ok = np.array([r[0] for r in rows])
    t = np.array([r[1] for r in rows])
    length = np.array([r[2] for r in rows])
    return (name, ok.mean(), float(np.median(t)), float(np.percentile(t, 95)), float(np.nanmedian(length)), len(rows))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--queries", type=int, default=100)
    ap.add_argument("--per-state-queries", type=int, default=20, help="OMPL per-state checking is slow")
    ap.add_argument("--time-limit", type=float, default=5.0)
    ap.add_argument("--mplib-python", default=os.environ.get("MPLIB_PYTHON"),
                    help="a Python with mplib installed (default: $MPLIB_PYTHON); adds MPlib's row")
    args = ap.parse_args()
    robot, checker = scene()
    kin = robot.arm("right")
    qs = queries(robot, checker, args.queries, seed=0)
    results = [summary("regrasp-gym RRT-connect (+ shortcut)", ours(checker, kin, qs, args.time_limit)),
               summary("OMPL RRTConnect + our edge check", ompl_rows(checker, kin, qs, args.time_limit, True)),
               summary("OMPL RRTConnect, per state", ompl_rows(checker, kin, qs[: args.per_state_queries],
                                                               args.time_limit, False))]
    notes = []
    if args.mplib_python:
        rows, result = mplib_rows(args.mplib_python, robot, checker, qs, args.time_limit)
        results.append(summary("MPlib RRTConnect (its own collision checking)", rows))
        bad = [r for r in result["rows"] if not (r["start_free"] and r["goal_free"])]
        pairs = sorted({p for r in bad for p in r["start_collisions"] + r["goal_collisions"]})
        notes.append(f"MPlib {result['mplib_version']}: {len(bad)} of {len(rows)} queries have a start or goal "
                     f"in collision in MPlib's own model" + (f" ({', '.join(pairs)})" if pairs else ""))
    else:
        notes.append("MPlib row skipped: pass --mplib-python PATH or set MPLIB_PYTHON to a Python with mplib")
    base = results[1]
    print(f"{args.queries} queries, right arm, time limit {args.time_limit} s each\n")
    print("| planner | queries | success | median time (s) | p95 time (s) | median path length (rad) "
          "| median time vs OMPL + our check |")
    print("|---|---:|---:|---:|---:|---:|---:|")
    for name, ok, med, p95, length, n in results:
        print(f"| {name} | {n} | {ok:.0%} | {med:.3f} | {p95:.3f} | {length:.2f} | {med / base[2]:.2f}x |")
    print()
    for note in notes:
        print(note)


if __name__ == "__main__":
    main()
