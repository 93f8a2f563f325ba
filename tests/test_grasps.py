"""Grasp planning: known answers on boxes and cubes, and the built-in objects checked in pybullet."""

from __future__ import annotations

import numpy as np
import pybullet as pb
import pytest
import trimesh

from planners.grasps import STROKE, GraspParams, plan_grasps
from planners.objects import BUILTIN_OBJECTS, load_object
from regrasp_gym.world import World

PARAMS = GraspParams()


def _face_of(points: np.ndarray, half: np.ndarray) -> np.ndarray:
    """Which face (axis, side) of an axis-aligned box each point lies on, as axis * 2 + side."""
    rel = np.abs(points) - half
    axis = np.argmax(rel, axis=-1)
    side = (np.take_along_axis(points, axis[..., None], -1)[..., 0] > 0).astype(int)
    return axis * 2 + side


def test_cube_grasps_pair_opposite_faces_only():
    half = np.array([0.025, 0.025, 0.025])
    g = plan_grasps(load_object(trimesh.creation.box(2 * half)))
    assert len(g) > 0
    faces = _face_of(g.contacts, half)
    assert np.all(faces[:, 0] // 2 == faces[:, 1] // 2)  # the same axis...
    assert np.all(faces[:, 0] != faces[:, 1])  # ...opposite sides: never adjacent faces
    np.testing.assert_allclose(g.jaw, 0.05, atol=1e-9)
    assert set(np.unique(faces[:, 0] // 2)) == {0, 1, 2}


def test_box_grasps_across_each_dimension_and_a_big_cube_has_none():
    half = np.array([0.04, 0.025, 0.015])
    g = plan_grasps(load_object(trimesh.creation.box(2 * half)))
    faces = _face_of(g.contacts, half)
    axes = faces[:, 0] // 2
    assert set(np.unique(axes)) == {0, 1, 2}
    for k in range(3):
        np.testing.assert_allclose(g.jaw[axes == k], 2 * half[k], atol=1e-9)
    assert g.jaw.max() <= STROKE
    big = plan_grasps(load_object(trimesh.creation.box((0.1, 0.1, 0.1))))
    assert len(big) == 0 and big.poses.shape == (0, 4, 4)


def test_grasp_frames_follow_the_tcp_convention():
    g = plan_grasps(load_object(trimesh.creation.box((0.05, 0.04, 0.03))))
    R = g.poses[:, :3, :3]
    np.testing.assert_allclose(R @ np.swapaxes(R, 1, 2), np.broadcast_to(np.eye(3), R.shape), atol=1e-12)
    np.testing.assert_allclose(np.linalg.det(R), 1.0, atol=1e-12)
    axis = g.contacts[:, 1] - g.contacts[:, 0]
    axis /= np.linalg.norm(axis, axis=1, keepdims=True)
    np.testing.assert_allclose(np.abs(np.einsum("nk,nk->n", R[:, :, 1], axis)), 1.0, atol=1e-12)  # y: closing
    np.testing.assert_allclose(g.poses[:, :3, 3], g.contacts.mean(1), atol=1e-12)
    # Eight hands about each contact axis at most, 45 degrees apart.
    counts = np.bincount(g.pair)
    assert counts.max() <= PARAMS.rotations


@pytest.fixture(params=BUILTIN_OBJECTS)
def builtin(request, prepared):
    return prepared[request.param]


def test_builtin_grasps_are_sound(builtin):
    obj, g = builtin.object, builtin.grasps
    assert len(g) > 50
    # Contacts on the surface, normals anti-parallel, widths within the stroke, quality kept.
    _, dist, _ = trimesh.proximity.closest_point(obj.mesh, g.contacts.reshape(-1, 3))
    assert dist.max() < 1e-6
    cos = -np.einsum("nk,nk->n", g.normals[:, 0], g.normals[:, 1])
    assert np.all(cos >= np.cos(PARAMS.antipodal_tolerance) - 1e-12)
    assert np.all((g.jaw > 0) & (g.jaw + PARAMS.clearance <= STROKE + 1e-9))
    assert np.all(g.quality >= PARAMS.min_quality)


def test_builtin_hands_are_free_in_pybullet_and_close_on_both_pads(builtin):
    obj, g = builtin.object, builtin.grasps
    rng = np.random.default_rng(0)
    with World(table=False, robot=False) as w:
        pb.setGravity(0, 0, 0, physicsClientId=w.client)
        w.load_object("object", obj.mesh, np.eye(4), pieces=obj.pieces, mass=0.0)
        w.load_gripper("gripper", g.poses[0], g.jaw[0] + PARAMS.clearance)
        # Every hand, open by the clearance, is free of the object (pybullet judges).
        for i in range(len(g)):
            w.set_gripper("gripper", g.poses[i], g.jaw[i] + PARAMS.clearance)
            assert not w.contacts("gripper", "object"), i
        w.remove("object")
        # Closing on the free-floating object touches it with both finger pads.
        for i in rng.choice(len(g), size=min(100, len(g)), replace=False):
            w.load_object("free", obj.mesh, np.eye(4), pieces=obj.pieces, mass=0.05)
            w.set_gripper("gripper", g.poses[i], g.jaw[i] + PARAMS.clearance)
            w.close_gripper("gripper", steps=120)
            touching = {c.link_a for c in w.contacts("gripper", "free", max_distance=1e-3)}
            assert {"rarm_finger0", "rarm_finger1"} <= touching, (i, touching)
            w.remove("free")
