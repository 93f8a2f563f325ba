"""What the arm-count predictor sees of a task: cheap geometric statistics and point clouds.

A task is an object (a prepared mesh with its grasps and placements), an initial and a goal
placement and a yaw for each. The statistics are the paper's explanation put in numbers:
how many grasps each placement leaves usable, how many carry over from one to the other (a
single arm can then place directly), and how often the hands' grasps overlap (dual-arm
hand-overs then fail). Version 2 adds what each arm reaches at the task's own poses, looked
up in a per-object table of every placement at 32 yaws (IK solved once, cached on disk), and
what that leaves of the planners' graphs: a direct transfer, a transfer through one
intermediate placement, and the hand-overs where a grasp of the giving arm at the start and
one of the taking arm at the goal fit together. The point clouds show the object standing in
each placement, for a learned shape encoder.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from planners.transforms import rotation_angle

FEATURE_VERSION = 2
REACH_BINS = 32  # yaws of the reach table: every 11.25 degrees
FEATURES = ("extent_small", "extent_mid", "extent_large", "size", "solidity", "grasps", "placements",
            "init_stability", "goal_stability", "same_placement", "reorientation", "init_grasps", "goal_grasps",
            "shared_grasps", "shared_of_fewer", "hand_overlap", "yaw_change",
            # version 2: reach at the task's poses, and the graphs it leaves
            "init_right", "init_left", "goal_right", "goal_left", "direct_right", "direct_left",
            "via_one_right", "handover_right", "handover_left", "first_handover", "handover_turn")


@dataclass
class ObjectContext:
    """Per object, what the features of its tasks read: the prepared object, its hand-over set, and
    reach tables: ``reach`` (arm, placement, yaw bin, grasp) and ``hand_reach`` (arm, configuration, grasp),
    arm 0 right and 1 left."""

    prepared: object
    handovers: object
    reach: np.ndarray
    hand_reach: np.ndarray
    planner_bins: np.ndarray  # the reach table's bins that are the single-arm planner's intermediate yaws


def object_context(prepared, handovers=None) -> ObjectContext:
    """An object's reach tables at the comparison's work spot (from the disk cache after the first time)."""
    from planners.handover import handover_set
    from planners.kinematics import ARMS
    from planners.regrasp import RegraspParams, RegraspPlanner
    from planners.tasks import WORK_SPOT

    handovers = handovers if handovers is not None else handover_set(prepared)
    planner = RegraspPlanner(prepared, ARMS, params=RegraspParams(yaw_bins=REACH_BINS))
    P, G = len(prepared.placements), len(prepared.grasps)
    reach = np.zeros((2, P, REACH_BINS, G), bool)
    for n, site in enumerate(planner.intermediate_sites(WORK_SPOT)):  # placement-major, then yaw
        for a, arm in enumerate(ARMS):
            reach[a, n // REACH_BINS, n % REACH_BINS, site.grasps[arm]] = True
    hand_reach = handovers.reach_table(G)
    step = REACH_BINS // RegraspParams().yaw_bins
    return ObjectContext(prepared, handovers, reach, hand_reach, np.arange(0, REACH_BINS, step))


def yaw_bin(yaw: float) -> int:
    """The reach table's bin nearest a yaw (rad)."""
    return int(np.round(yaw / (2 * np.pi / REACH_BINS))) % REACH_BINS


def _handovers(ctx: ObjectContext, giver: int, give: np.ndarray, take: np.ndarray) -> np.ndarray:
    """(configurations,) where a grasp of ``give`` by the giving arm (0 right, 1 left) and one of ``take`` by the
    other arm are both reached at the configuration and their hands do not collide."""
    if not len(give) or not len(take):
        return np.zeros(ctx.hand_reach.shape[1], bool)
    hand_hand = ctx.handovers.hand_hand if giver == 0 else ctx.handovers.hand_hand.T  # giver's grasp by taker's
    free = ~hand_hand[np.ix_(give, take)]
    a, b = ctx.hand_reach[giver][:, give], ctx.hand_reach[1 - giver][:, take]
    return ((a.astype(np.float32) @ free.astype(np.float32)) * b).any(axis=1)


def task_features(ctx: ObjectContext, init: int, goal: int, init_yaw: float, goal_yaw: float) -> np.ndarray:
    """The statistics (len(FEATURES),) of a task, in metres, radians and fractions (see FEATURES)."""
    from planners.tasks import table_pose

    prepared, handovers = ctx.prepared, ctx.handovers
    mesh, p = prepared.object.mesh, prepared.placements
    G = max(len(prepared.grasps), 1)
    e = np.sort(mesh.extents)
    gi, gj = np.asarray(p.grasps[init], int), np.asarray(p.grasps[goal], int)
    shared = np.intersect1d(gi, gj)
    overlap = handovers.overlap(gi, gj)
    turn = rotation_angle(p.poses[init, :3, :3], p.poses[goal, :3, :3])  # between the two placements
    dyaw = float(np.abs(np.angle(np.exp(1j * (goal_yaw - init_yaw)))))
    base = [e[0], e[1], e[2], float(np.cbrt(mesh.volume)), float(mesh.volume / mesh.convex_hull.volume),
            np.log1p(len(prepared.grasps)), len(p), p.stability[init], p.stability[goal],
            float(init == goal), float(turn), len(gi) / G, len(gj) / G, len(shared) / G,
            len(shared) / max(min(len(gi), len(gj)), 1), float(overlap), dyaw]

    # What each arm reaches at the two poses (0 right, 1 left), from the nearest yaw of the table.
    (r0, l0), (r1, l1) = ctx.reach[:, init, yaw_bin(init_yaw)], ctx.reach[:, goal, yaw_bin(goal_yaw)]
    # Single arm through one intermediate pose: a grasp from the start and one to the goal both work there.
    inter = ctx.reach[0][:, ctx.planner_bins]
    inter = inter.reshape(inter.shape[0] * inter.shape[1], inter.shape[2])  # (poses, grasps), also of no grasps
    via = (inter[:, r0].any(axis=1) & inter[:, r1].any(axis=1)).mean() if r0.any() and r1.any() else 0.0
    # Hand-overs, either arm giving: the giver keeps a start grasp, the taker takes one it can place.
    R0, L0, R1, L1 = (np.flatnonzero(x) for x in (r0, l0, r1, l1))
    right_gives = _handovers(ctx, 0, R0, L1)
    left_gives = _handovers(ctx, 1, L0, R1)
    goal_R = table_pose(p.poses[goal], goal_yaw)[:3, :3]
    order = handovers.order(goal_R)
    ok = (right_gives | left_gives)[order]
    if ok.any():
        first = int(np.argmax(ok))
        k = order[first]
        init_R = table_pose(p.poses[init], init_yaw)[:3, :3]
        hand_turn = rotation_angle(init_R, handovers.rotations[k]) + rotation_angle(handovers.rotations[k], goal_R)
        first_rank = first / len(order)
    else:
        first_rank, hand_turn = 1.0, 2 * np.pi
    reach = [r0.sum() / G, l0.sum() / G, r1.sum() / G, l1.sum() / G, (r0 & r1).sum() / G, (l0 & l1).sum() / G,
             float(via), right_gives.mean(), left_gives.mean(), first_rank, float(hand_turn)]
    return np.array(base + reach, dtype=float)


def placement_cloud(prepared, k: int, n: int = 256, seed: int = 0) -> np.ndarray:
    """n surface points (n, 3) float32 of the object standing in placement k, metres.

    The frame is the placement's: z up from the table, x and y centred on the object.
    """
    import trimesh

    pts, _ = trimesh.sample.sample_surface(prepared.object.mesh, n, seed=seed)  # uniform by area
    T = prepared.placements.poses[k]
    out = pts @ T[:3, :3].T + T[:3, 3]
    out[:, :2] -= out[:, :2].mean(axis=0)
    return out.astype(np.float32)
