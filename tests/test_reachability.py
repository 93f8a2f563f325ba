"""Which grasps an arm reaches at an object pose: every configuration of a reached grasp keeps its clearance."""

from __future__ import annotations

import numpy as np

from planners.collision import CollisionModel
from planners.description import ARMS
from planners.motion import ARM_MARGIN
from planners.reachability import reach_grasps
from planners.regrasp import SingleArmPlanner
from planners.tasks import WORK_SPOT, table_pose
from planners.transforms import make_pose, rotation_angle


def test_a_grasp_is_reached_when_ik_holds_and_each_configuration_keeps_its_clearance(robot, prepared):
    # A row is ok exactly when IK reached the grasp, its pre-grasp and its lift within the branch jump, and none
    # of the three collides with its own margin.
    prep = prepared["box_part"]
    P = SingleArmPlanner(prep).params
    model = CollisionModel(robot)
    g = prep.grasps
    margins = (0.0, ARM_MARGIN, ARM_MARGIN)
    seen = {"ok": 0, "collides": 0}
    for k in range(len(prep.placements)):
        T = table_pose(prep.placements.poses[k], 0.4 * k, WORK_SPOT)
        rows = np.asarray(prep.placements.grasps[k], dtype=int)
        arms = np.array([ARMS[i % 2] for i in range(len(rows))])
        tcp = T @ g.poses[rows]
        r = reach_grasps(robot, model, arms, tcp, g.opening[rows], np.random.default_rng(0),
                         approach=P.approach, lift=P.lift, max_jump=P.max_branch_jump, seeds=P.ik_seeds,
                         margins=margins)
        goals = (tcp, tcp @ make_pose(None, (-P.approach, 0, 0)), make_pose(None, (0, 0, P.lift)) @ tcp)
        for i in range(len(rows)):
            arm = str(arms[i])
            qs = (r.q[i], r.q_pre[i], r.q_lift[i])
            # IK held: each configuration puts the TCP on its pose (IK's tolerances), and the backed-off and lifted
            # ones stay within the branch jump of the grasp's.
            at = [robot.arm(arm).fk(q) for q in qs]
            solved = all(rotation_angle(F[:3, :3], goal[i, :3, :3]) <= 1e-4
                         and np.linalg.norm(F[:3, 3] - goal[i, :3, 3]) <= 1e-5 for F, goal in zip(at, goals))
            solved &= max(np.abs(qs[1] - qs[0]).max(), np.abs(qs[2] - qs[0]).max()) <= P.max_branch_jump
            if not solved:
                assert not r.ok[i]
                continue
            jaw = robot.open_jaws.copy()
            jaw[ARMS.index(arm)] = g.opening[rows[i]]
            hits = [bool(model.collides(robot.full(arm, q[None]), jaw, obstacles=False, margin=m)[0])
                    for q, m in zip(qs, margins)]
            assert r.ok[i] == (not any(hits)), (k, i, hits)
            seen["collides" if any(hits) else "ok"] += 1
    assert seen["ok"] > 50 and seen["collides"] > 0, seen
