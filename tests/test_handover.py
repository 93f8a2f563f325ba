"""Hand-over configurations: the position map, the rotations, what each arm reaches, the hand-hand matrix."""

from __future__ import annotations

import numpy as np
import pytest

from planners.collision import CollisionModel
from planners import handover
from planners.handover import (HandoverParams, _fork_context, hand_hand_matrix, handover_map, handover_rotations,
                               handover_set, point_manipulability)
from planners.description import ARMS
from planners.transforms import rotation_angle
from regrasp_gym.world import World


@pytest.fixture(scope="module")
def hmap(robot, cache):
    return handover_map(robot)


@pytest.fixture(scope="module")
def l_block_handovers(handovers):
    return handovers["l_block"]


def test_rotations_are_evenly_spread_proper_rotations():
    R, group = handover_rotations()
    assert R.shape == (336, 3, 3) and len(np.unique(group)) == 42
    np.testing.assert_allclose(R @ np.swapaxes(R, 1, 2), np.tile(np.eye(3), (336, 1, 1)), atol=1e-12)
    np.testing.assert_allclose(np.linalg.det(R), 1.0, atol=1e-12)
    angles = rotation_angle(R[:, None], R[None])
    np.fill_diagonal(angles, np.inf)
    nearest = angles.min(axis=1)
    assert nearest.max() <= 2 * nearest.min()
    assert nearest.min() > 0.3  # no two alike


def test_handover_position_has_the_highest_approachability_by_brute_force(robot, hmap):
    params = HandoverParams()
    # Recount point by point, each point's IK solved on its own.
    counts = []
    for p in hmap.points:
        m = point_manipulability(robot, p[None], params)[0]
        counts.append(sum(int(m[a, r] > params.min_manipulability) for a in range(2) for r in range(m.shape[1])))
    counts = np.array(counts)
    np.testing.assert_array_equal(counts, hmap.approachability)
    assert counts[hmap.best] == counts.max() > 0
    x, y, z = hmap.position
    assert y == 0.0 and params.x_range[0] <= x <= params.x_range[1] and params.z_range[0] <= z <= params.z_range[1]
    # Both arms approach it, about equally often (they are mirror images).
    per_arm = hmap.approachable[hmap.best].sum(axis=1)
    assert per_arm.min() > 0.8 * per_arm.max()


def test_handover_map_command_draws_the_map(tmp_path, cache):
    pytest.importorskip("matplotlib")
    from agents.cli import main

    out = tmp_path / "map.png"
    assert main(["handover-map", "--out", str(out)]) == 0
    assert out.stat().st_size > 10_000 and out.read_bytes()[:4] == b"\x89PNG"


def test_reachable_grasps_reach_without_crossing_or_collision(robot, prepared, l_block_handovers):
    hs = l_block_handovers
    grasps = prepared["l_block"].grasps
    model = CollisionModel(robot)
    assert len(hs.rotation) > 1000
    for a, arm in enumerate(ARMS):
        sel = np.flatnonzero(hs.arm == a)
        target = np.stack([hs.pose(k) for k in hs.rotation[sel]]) @ grasps.poses[hs.grasp[sel]]
        reached = robot.arm(arm).fk(hs.q[sel])
        np.testing.assert_allclose(reached[:, :3, 3], target[:, :3, 3], atol=1e-4)
        assert rotation_angle(reached[:, :3, :3], target[:, :3, :3]).max() < 1e-3
        # No crossing arms: each hand comes from its own side.
        assert np.all((1.0 if arm == "right" else -1.0) * target[:, 1, 0] >= 0)
        full = robot.full(arm, hs.q[sel])
        jaw = np.tile(robot.open_jaws, (len(sel), 1))
        jaw[:, a] = grasps.opening[hs.grasp[sel]]
        assert not model.collides(full, jaw).any()
    # Every configuration has grasps for both hands: its rows of the flat arrays, ascending.
    for k in range(len(hs.rotations)):
        assert len(hs.reachable(k, "right")) and len(hs.reachable(k, "left"))
        for a, arm in enumerate(ARMS):
            np.testing.assert_array_equal(hs.reachable(k, arm), np.flatnonzero((hs.rotation == k) & (hs.arm == a)))
    assert not len(hs.reachable(len(hs.rotations), "right")) and not len(hs.reachable(-1, "left"))


def test_handover_set_is_cached(robot, prepared, tmp_path, monkeypatch):
    monkeypatch.setenv("REGRASP_GYM_CACHE", str(tmp_path))
    params = HandoverParams(subdivisions=0, spins=2)  # 24 rotations: quick
    first = handover_set(prepared["l_block"], robot, params)
    again = handover_set(prepared["l_block"], robot, params)
    assert again.loaded and not first.loaded
    np.testing.assert_array_equal(again.q, first.q)
    np.testing.assert_array_equal(again.hand_hand_exact, first.hand_hand_exact)


def test_order_is_nearest_first_round_robin_over_directions(l_block_handovers):
    hs = l_block_handovers
    goal = hs.rotations[17] @ np.array([[1, 0, 0], [0, 0.6, -0.8], [0, 0.8, 0.6]])
    order = hs.order(goal)
    assert sorted(order) == list(range(len(hs.rotations)))
    dist = rotation_angle(hs.rotations, np.broadcast_to(goal, hs.rotations.shape))
    assert order[0] == np.argmin(dist)
    groups = len(np.unique(hs.direction))
    assert len(set(hs.direction[order[:groups]])) == groups  # one of each direction first


def test_hand_hand_matrix_agrees_with_pybullet(robot, prepared, l_block_handovers):
    grasps = prepared["l_block"].grasps
    M = l_block_handovers.hand_hand  # boxes grown by the hands' margin, jaws open for the grasps
    E = l_block_handovers.hand_hand_exact
    margin = HandoverParams().hand_margin
    assert np.all(M >= E) and 0 < E.sum() < M.sum()
    rng = np.random.default_rng(0)
    pairs = np.concatenate([np.argwhere(M)[rng.choice(M.sum(), 150, replace=False)],
                            np.argwhere(~M)[rng.choice((~M).sum(), 150, replace=False)]])
    with World(robot=False, table=False) as world:
        world.load_gripper("right")
        world.load_gripper("left")
        for i, j in pairs:
            world.set_gripper("right", grasps.poses[i], grasps.opening[i])
            world.set_gripper("left", grasps.poses[j], grasps.opening[j])
            near = world.contacts("right", "left", max_distance=0.02)
            # Boxes grown by the margin per side overlap when the true gap is under twice it
            # face to face, and up to 2 sqrt(3) times it corner to corner; untouched ones never
            # touch; the real shapes' matrix is what pybullet sees.
            gap = min((c.distance for c in near), default=np.inf)
            if M[i, j]:
                assert gap <= 2 * margin * np.sqrt(3) + 1e-4, (i, j, gap)
            else:
                assert gap > 0.0, (i, j, gap)
            # bullet rounds a box's edges and corners by its 1 mm collision margin: boxes whose
            # edges or corners just meet are up to (sqrt(3) - 1) mm apart there.
            assert (gap <= (np.sqrt(3) - 1) * 1e-3 + 1e-4) if E[i, j] else (gap > -1e-4), (i, j, gap)


@pytest.mark.parametrize("margin", [0.002, 0.0])
def test_the_compiled_hand_hand_matrix_equals_the_numpy_paths(robot, prepared, margin, monkeypatch):
    pytest.importorskip("numba")
    grasps = prepared["l_block"].grasps
    rows = np.arange(0, len(grasps.poses), 7)
    compiled = hand_hand_matrix(robot, grasps.poses, grasps.opening, margin, rows=rows)
    monkeypatch.setattr(handover, "compiled_kernels", lambda: None)
    numpy_path = hand_hand_matrix(robot, grasps.poses, grasps.opening, margin, rows=rows)
    for a, b in zip(compiled, numpy_path):
        np.testing.assert_array_equal(a, b)
    grown, exact = compiled
    assert np.all(grown >= exact) and 0 < exact.sum() <= grown.sum() < grown.size  # both outcomes, in both
    assert (exact.sum() < grown.sum()) == (margin > 0)


def test_the_tables_are_the_same_in_any_number_of_processes(robot, prepared, monkeypatch):
    monkeypatch.setenv("REGRASP_GYM_CACHE", "off")
    params = HandoverParams(subdivisions=0, spins=2)  # 24 rotations: quick
    assert _fork_context() is not None  # so that two workers do run in two processes
    one = handover_set(prepared["t_tube"], robot, params, workers=1)
    two = handover_set(prepared["t_tube"], robot, params, workers=2)
    assert len(one.q) > 0
    for f in ("rotation", "arm", "grasp", "q", "q_pre", "hand_hand", "hand_hand_exact"):
        np.testing.assert_array_equal(getattr(one, f), getattr(two, f), err_msg=f)
