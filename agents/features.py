"""What the arm-count predictor sees of a task: cheap geometric statistics and point clouds.

A task is an object (a prepared mesh with its grasps and placements), an initial and a goal
placement and the yaw between them. The statistics are the paper's explanation put in
numbers: how many grasps each placement leaves usable, how many carry over from one to the
other (a single arm can then place directly), and how often the hands' grasps overlap
(dual-arm hand-overs then fail). The point clouds show the object standing in each
placement, for a learned shape encoder.
"""

from __future__ import annotations

import numpy as np

from planners.transforms import rotation_angle

FEATURE_VERSION = 1
FEATURES = ("extent_small", "extent_mid", "extent_large", "size", "solidity", "grasps", "placements",
            "init_stability", "goal_stability", "same_placement", "reorientation", "init_grasps", "goal_grasps",
            "shared_grasps", "shared_of_fewer", "hand_overlap", "yaw_change")


def task_features(prepared, handovers, init: int, goal: int, init_yaw: float, goal_yaw: float) -> np.ndarray:
    """The statistics (len(FEATURES),) of a task, in metres, radians and fractions (see FEATURES).

    ``handovers`` is the object's HandoverSet (for the hand-hand overlap of its grasps).
    """
    mesh, p = prepared.object.mesh, prepared.placements
    G = max(len(prepared.grasps), 1)
    e = np.sort(mesh.extents)
    gi, gj = np.asarray(p.grasps[init], int), np.asarray(p.grasps[goal], int)
    shared = np.intersect1d(gi, gj)
    overlap = handovers.overlap(gi, gj)
    turn = rotation_angle(p.poses[init, :3, :3], p.poses[goal, :3, :3])  # between the two placements
    dyaw = float(np.abs(np.angle(np.exp(1j * (goal_yaw - init_yaw)))))
    return np.array([e[0], e[1], e[2], float(np.cbrt(mesh.volume)), float(mesh.volume / mesh.convex_hull.volume),
                     np.log1p(len(prepared.grasps)), len(p), p.stability[init], p.stability[goal],
                     float(init == goal), float(turn), len(gi) / G, len(gj) / G, len(shared) / G,
                     len(shared) / max(min(len(gi), len(gj)), 1), float(overlap), dyaw])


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
