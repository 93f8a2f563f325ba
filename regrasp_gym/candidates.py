"""What the observation says of each candidate action, for policies that act on objects they have not seen.

With several objects, an action index means "grasp slot g" or "placement slot p", and the
object behind the slot changes from episode to episode. So the observation describes every
slot, in terms that mean the same on any object, and a policy scores each candidate from
its description with shared weights (``agents.candidate_policy``). Slots past the object's
own candidates are all zeros (their ``present`` flag is 0) and masked out.

- ``grasps`` (grasp slots, 16): present; usable at the goal placement (the hand clears the
  table there); usable where the object lies now; held now; the hand's approach direction
  in the world at the goal pose and at the object's pose now (unit vectors); the jaw opening
  over the stroke; the grasp's epsilon quality; whether the right and the left arm reach it
  at the goal pose (IK and the site's checks, as the planners' goal site has it; 0 for an
  arm the environment does not have); whether the right and the left arm reach it at some
  place site that leads on (below).
- ``placements`` (placement slots, 8): present; the goal placement; the placement the
  object lies in now; its stability (distance to the support polygon's edge over the
  centre of mass's height); the share of the object's grasps usable in it; the share of
  those also usable at the goal placement (what a single arm can carry on from it); whether
  the held grasp is usable in it; the share of its usable grasps that an arm reaches at the
  goal pose.
- ``place_yaws`` (yaw bins + 1, 3): each place bin's yaw against the goal's (cos, sin) and
  whether it is the goal's yaw (the last bin).
- ``place_sites`` (placement slots, yaw bins + 1, 1): whether the place site leads on: at a
  yaw bin, an arm reaches there some grasp that it also reaches at the goal pose (so one
  more pick and place can end the task; the planners' intermediate sites, solved once per
  object); the goal's own site; 0 where not known (the goal's yaw at another placement).
- ``handovers`` (hand-over configurations, 6), dual arm only: for the right and then the
  left arm taking the object at each configuration, the share of the object's grasps it
  reaches there, and the share it reaches that are usable at the goal placement; then, for
  the right and the left arm, the share of those it reaches there that it also reaches at
  the goal pose.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from gymnasium import spaces

from .actions import ActionSet

GRASP_FEATURES, PLACEMENT_FEATURES, YAW_FEATURES, HANDOVER_FEATURES = 16, 8, 3, 6


@dataclass(frozen=True)
class GoalReach:
    """What the arms reach on the way to an episode's goal (rows: the right arm, the left arm).

    ``at_goal`` (2, grasps): the grasps each arm reaches at the goal pose. ``sites``
    (placements, yaw bins): whether an arm reaches, at that placement and yaw bin of the work
    spot, a grasp it also reaches at the goal pose. ``onward`` (2, grasps): the grasps each
    arm reaches at some such site.
    """

    at_goal: np.ndarray
    sites: np.ndarray
    onward: np.ndarray


def candidate_spaces(actions: ActionSet) -> dict:
    """The observation's candidate keys and their Box spaces (float32, within [-1, 1] but stability and quality,
    which are non-negative and bounded by 10 here)."""
    box = lambda *shape: spaces.Box(-10.0, 10.0, shape, np.float32)  # noqa: E731
    out = {"grasps": box(actions.n_grasps, GRASP_FEATURES), "placements": box(actions.n_placements, PLACEMENT_FEATURES),
           "place_yaws": box(actions.yaw_bins + 1, YAW_FEATURES),
           "place_sites": box(actions.n_placements, actions.yaw_bins + 1, 1)}
    if actions.n_handovers:
        out["handovers"] = box(actions.n_handovers, HANDOVER_FEATURES)
    return out


def candidate_features(actions: ActionSet, prepared, reach: np.ndarray | None, T: np.ndarray, goal_T: np.ndarray,
                       goal_yaw: float, goal: int, lying: int, held: int, stroke: float,
                       goal_reach: GoalReach | None = None) -> dict:
    """The candidate keys of an observation (see the module docstring).

    ``T`` and ``goal_T`` are the object's world poses (4, 4) now and at the goal, ``goal_yaw``
    the goal's yaw (rad), ``goal`` its placement, ``lying`` the placement the object lies in
    on the table untouched (-1 when held or in the air), ``held`` the held grasp (-1 for
    none), ``reach`` the hand-over reach (``HandoverSet.reach_table``; None for one arm), ``stroke`` the
    gripper's (m), ``goal_reach`` what the arms reach on the way to the goal (None: nothing known).
    """
    grasps, placements = prepared.grasps, prepared.placements
    G, P = len(grasps), len(placements)
    at_goal = np.zeros(G, bool)
    at_goal[np.asarray(placements.grasps[goal], int)] = True
    g = np.zeros((actions.n_grasps, GRASP_FEATURES), np.float32)
    g[:G, 0] = 1.0
    g[:G, 1] = at_goal
    if lying >= 0:
        g[np.asarray(placements.grasps[lying], int), 2] = 1.0
    if held >= 0:
        g[held, 3] = 1.0
    approach = grasps.poses[:, :3, 0]  # the TCP's x axis: the approach, in the object frame
    g[:G, 4:7] = approach @ goal_T[:3, :3].T
    g[:G, 7:10] = approach @ T[:3, :3].T
    g[:G, 10] = grasps.opening / stroke
    g[:G, 11] = grasps.quality
    reached = np.zeros((2, G), bool) if goal_reach is None else goal_reach.at_goal[:, :G]
    g[:G, 12:14] = reached.T
    if goal_reach is not None:
        g[:G, 14:16] = goal_reach.onward[:, :G].T
    either = reached.any(axis=0)

    p = np.zeros((actions.n_placements, PLACEMENT_FEATURES), np.float32)
    p[:P, 0] = 1.0
    p[goal, 1] = 1.0
    if lying >= 0:
        p[lying, 2] = 1.0
    p[:P, 3] = placements.stability
    for k in range(P):
        usable = np.asarray(placements.grasps[k], int)
        p[k, 4] = len(usable) / max(G, 1)
        p[k, 5] = at_goal[usable].mean() if len(usable) else 0.0
        p[k, 6] = float(held >= 0 and held in usable)
        p[k, 7] = either[usable].mean() if len(usable) else 0.0

    B = actions.yaw_bins
    turn = 2 * np.pi * np.arange(B) / B - goal_yaw
    y = np.zeros((B + 1, YAW_FEATURES), np.float32)
    y[:B, 0], y[:B, 1] = np.cos(turn), np.sin(turn)
    y[B] = (1.0, 0.0, 1.0)
    sites = np.zeros((actions.n_placements, B + 1, 1), np.float32)
    if goal_reach is not None:
        sites[:P, :B, 0] = goal_reach.sites
    sites[goal, B, 0] = 1.0
    out = {"grasps": np.clip(g, -10, 10), "placements": np.clip(p, -10, 10), "place_yaws": y, "place_sites": sites}
    if actions.n_handovers:
        h = np.zeros((actions.n_handovers, HANDOVER_FEATURES), np.float32)
        if reach is not None:
            n = reach.sum(axis=2)  # (2, H)
            h[:, 0], h[:, 2] = n / max(G, 1)
            useful = (reach & at_goal).sum(axis=2)
            h[:, 1], h[:, 3] = useful[0] / np.maximum(n[0], 1), useful[1] / np.maximum(n[1], 1)
            onward = (reach & reached[:, None, :]).sum(axis=2)  # each arm: reached there and at the goal
            h[:, 4], h[:, 5] = onward[0] / np.maximum(n[0], 1), onward[1] / np.maximum(n[1], 1)
        out["handovers"] = h
    return out
