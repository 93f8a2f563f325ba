"""Which grasps an arm reaches at an object pose: batched IK of the grasp, its pre-grasp and its lift.

One implementation serves the tabletop sites of the regrasp graphs and the hand-over
tables. A grasp is reachable when IK reaches its TCP pose and the poses backed off along
the approach axis (the pre-grasp) and, on the table, lifted along the world's z; the
backed-off and lifted solutions start from the grasp's, so that they stay on its branch,
and may not jump from it by more than ``max_jump``; and every one of those configurations
is free of self and table collisions (the free-motion ends with the motion planner's
clearance). Collisions with the object itself are left to the straight approach check.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .collision import CollisionModel
from .description import ARMS
from .kinematics import IKResult, RobotModel
from .transforms import make_pose


@dataclass(frozen=True)
class Reach:
    """Per candidate row: joints (N, 6) rad at the grasp, the pre-grasp and the lift, and whether all hold.

    Rows that are not ok hold no solution: use only ``q[ok]``, ``q_pre[ok]`` and ``q_lift[ok]``.
    """

    q: np.ndarray
    q_pre: np.ndarray
    q_lift: np.ndarray
    ok: np.ndarray


def reach_grasps(robot: RobotModel, model: CollisionModel, arms: np.ndarray, tcp: np.ndarray, width: np.ndarray,
                 rng: np.random.Generator, *, approach: float, lift: float | None, max_jump: float,
                 seeds: tuple, margins: tuple = (0.0, 0.0, 0.0), mirror_batch: bool = True) -> Reach:
    """Reach of candidate grasps: row i is arm ``arms[i]`` with its TCP at ``tcp[i]`` (world, 4x4).

    ``width`` (N,) is the jaw opening (m) the free hand has there; ``approach`` the pre-grasp's
    back-off along the TCP's x and ``lift`` the rise along world z (m; None: no lift, the
    lift joints are the grasp's). The IK starts from each arm's home with ``seeds`` per
    round (see ``ArmKinematics.ik``). ``margins`` (m) are the clearances the grasp, the
    pre-grasp and the lift configurations keep. With ``mirror_batch`` the left arm's rows go
    through ``RobotModel.ik`` (as the right arm's mirror image, one batch); otherwise each
    arm's rows are solved on the arm's own chain.
    """
    arms = np.asarray(arms)
    n = len(arms)
    if not n:
        z = np.zeros((0, 6))
        return Reach(z, z.copy(), z.copy(), np.zeros(0, bool))
    names, which = np.unique(arms, return_inverse=True)
    home = np.stack([robot.description.arm(str(a)).home for a in names])[which.ravel()]

    def solve(rows_arm, targets, q0, per_round) -> IKResult:
        if mirror_batch or len(set(rows_arm.tolist())) > 1:
            return robot.ik(rows_arm, targets, rng, q0=q0, seeds_per_round=per_round)
        return robot.arm(str(rows_arm[0])).ik(targets, rng, q0=q0, seeds_per_round=per_round)

    ik = solve(arms, tcp, home, seeds)
    # Only the grasps IK reached go on to their pre-grasp and lift (most candidates are unreachable);
    # the other rows keep the grasp's joints there and are not ok. Each row's Newton steps are its
    # own and seed-only rounds draw nothing from rng, so the reached rows come out the same.
    good = np.flatnonzero(ik.success)
    m = len(good)
    q_pre, q_lift, ok = ik.q.copy(), ik.q.copy(), ik.success.copy()
    if m:
        pre = tcp[good] @ make_pose(None, (-approach, 0, 0))
        if lift is None:
            near = solve(arms[good], pre, ik.q[good], (1,))
            q_pre[good] = near.q
            ok[good] &= near.success
        else:
            up = make_pose(None, (0, 0, lift)) @ tcp[good]
            near = solve(np.tile(arms[good], 2), np.concatenate([pre, up]), np.concatenate([ik.q[good], ik.q[good]]),
                         (1,))
            q_pre[good], q_lift[good] = near.q[:m], near.q[m:]
            ok[good] &= near.success[:m] & near.success[m:]
            ok &= np.max(np.abs(q_lift - ik.q), axis=1) <= max_jump
        ok &= np.max(np.abs(q_pre - ik.q), axis=1) <= max_jump
    # The configurations that keep one clearance are checked in one batch (a row's verdict is its own).
    checks = [([ik.q], margins[0])]
    if lift is None:
        checks.append(([q_pre], margins[1]))
    elif margins[1] == margins[2]:
        checks.append(([q_pre, q_lift], margins[1]))
    else:
        checks += [([q_pre], margins[1]), ([q_lift], margins[2])]
    for batch, margin in checks:
        for a in ARMS:  # one arm moves from home in each row
            sel = np.flatnonzero(ok & (arms == a))
            if len(sel):
                jaw = np.tile(robot.open_jaws, (len(sel) * len(batch), 1))
                jaw[:, ARMS.index(a)] = np.tile(width[sel], len(batch))
                hit = model.collides(robot.full(a, np.concatenate([qs[sel] for qs in batch])), jaw, obstacles=False,
                                     margin=margin, moving=a)
                ok[sel[hit.reshape(len(batch), -1).any(axis=0)]] = False
    return Reach(ik.q, q_pre, q_lift, ok)
