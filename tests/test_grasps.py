"""Grasp planning: known answers on boxes, drafted faces, thin rims and low parts, and the
built-in objects' grasps checked in pybullet (free of the object, closing on both pads)."""

from __future__ import annotations

import numpy as np
import pybullet as pb
import pytest
import trimesh

from planners.grasps import GraspParams, distinct, plan_grasps, sample_contacts
from planners.kinematics import shared_robot
from planners.objects import BUILTIN_OBJECTS, load_object
from planners.placements import plan_placements
from planners.transforms import axis_angle_matrix
from regrasp_gym.world import World

PARAMS = GraspParams()
GRIPPER = shared_robot().gripper("right")


def _face_of(points: np.ndarray, half: np.ndarray) -> np.ndarray:
    """Which face (axis, side) of an axis-aligned box each point lies on, as axis * 2 + side."""
    rel = np.abs(points) - half
    axis = np.argmax(rel, axis=-1)
    side = (np.take_along_axis(points, axis[..., None], -1)[..., 0] > 0).astype(int)
    return axis * 2 + side


def _contacts_in_tcp(g) -> np.ndarray:
    """The contact midpoints (N, 3) in each grasp's TCP frame."""
    mid = g.contacts.mean(1) - g.poses[:, :3, 3]
    return np.einsum("nki,nk->ni", g.poses[:, :3, :3], mid)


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
    assert np.all(g.opening <= GRIPPER.stroke + 1e-12)
    np.testing.assert_allclose(g.opening, g.jaw + GRIPPER.clearance)  # parallel faces: the clearance alone
    big = plan_grasps(load_object(trimesh.creation.box((0.1, 0.1, 0.1))))
    assert len(big) == 0 and big.poses.shape == (0, 4, 4)


def test_grasp_frames_put_the_contacts_on_the_pads():
    g = plan_grasps(load_object(trimesh.creation.box((0.05, 0.04, 0.03))))
    R = g.poses[:, :3, :3]
    np.testing.assert_allclose(R @ np.swapaxes(R, 1, 2), np.broadcast_to(np.eye(3), R.shape), atol=1e-12)
    np.testing.assert_allclose(np.linalg.det(R), 1.0, atol=1e-12)
    axis = g.contacts[:, 1] - g.contacts[:, 0]
    axis /= np.linalg.norm(axis, axis=1, keepdims=True)
    np.testing.assert_allclose(np.abs(np.einsum("nk,nk->n", R[:, :, 1], axis)), 1.0, atol=1e-12)  # y: closing
    # The contacts' midpoint is on the TCP's approach axis, at the pads' centre (as the
    # linkage puts it at that jaw width) or as near the fingertip as the contact patch allows.
    local = _contacts_in_tcp(g)
    np.testing.assert_allclose(local[:, 1:], 0.0, atol=1e-12)
    offset = local[:, 0] - GRIPPER.pad_centre(g.jaw)
    reach = 0.5 * GRIPPER.pad_length - PARAMS.patch_radius
    assert set(np.round(offset / reach, 9)) == set(PARAMS.depths)
    # The hands of a contact pair turn about its contact axis in steps of 360 / rotations
    # degrees (45): their approach axes are that far apart. No two hands are alike.
    step = 2 * np.pi / PARAMS.rotations
    for p in np.unique(g.pair):
        x = R[g.pair == p][:, :, 0]
        angle = np.arccos(np.clip(x @ x.T, -1.0, 1.0))
        np.testing.assert_allclose(np.round(angle / step) * step, angle, atol=1e-6)
    assert len(distinct(g.poses, PARAMS)) == len(g)
    # Ranked: the best quality first.
    assert np.all(np.diff(g.quality) <= 0)


def test_equal_hands_are_one_the_jaw_being_symmetric():
    g = plan_grasps(load_object(trimesh.creation.box((0.05, 0.04, 0.03))))
    flipped = g.poses.copy()
    flipped[:, :3, :3] = g.poses[:, :3, :3] @ axis_angle_matrix(np.array([1.0, 0, 0]), np.pi)  # half a turn
    nudged = g.poses.copy()
    nudged[:, :3, 3] += 0.0003
    both = np.concatenate([g.poses, flipped, nudged])
    np.testing.assert_array_equal(distinct(both, PARAMS), np.arange(len(g)))


def _drafted_block(draft: float) -> trimesh.Trimesh:
    """A 40 x 40 x 30 mm block whose four sides lean in by ``draft`` (rad) towards the top."""
    b, t = 0.02, 0.02 - 0.03 * np.tan(draft)
    v = [[-b, -b, 0], [b, -b, 0], [b, b, 0], [-b, b, 0], [-t, -t, 0.03], [t, -t, 0.03], [t, t, 0.03], [-t, t, 0.03]]
    return trimesh.convex.convex_hull(np.array(v))


def test_drafted_sides_pair_within_the_friction_cone_only():
    block = load_object(_drafted_block(np.radians(5.0)))
    sides = lambda g: np.abs(g.normals[:, 0, 2]) < 0.5  # noqa: E731 (contacts on the leaning sides)
    g = plan_grasps(block)
    across = sides(g)
    assert across.sum() > 20  # the sides are 10 degrees from parallel, well inside atan(0.5)
    angle = np.degrees(np.arccos(-np.einsum("nk,nk->n", g.normals[across, 0], g.normals[across, 1])))
    np.testing.assert_allclose(angle, 10.0, atol=1e-6)
    # The jaw opens wider than across the contacts by what the sides gain under the pads.
    assert np.all(g.opening[across] > g.jaw[across] + GRIPPER.clearance)
    # A cone narrower than the draft (mu = 0.05: 2.9 degrees) pairs the parallel faces only.
    slick = plan_grasps(block, GraspParams(friction=0.05, min_quality=0.0))
    assert len(slick) > 0 and not sides(slick).any()


def test_a_thin_rim_is_still_sampled():
    # A tube whose end rings are 2 mm wide: a 1 mm margin on a 10 mm grid would leave them empty.
    ring = trimesh.creation.annulus(r_min=0.013, r_max=0.015, height=0.05, sections=64)
    obj = load_object(ring)
    points, normals, _ = sample_contacts(obj, PARAMS)
    ends = np.abs(normals[:, 2]) > 0.99
    assert ends.sum() >= 8 and np.all(np.abs(np.abs(points[ends, 2]) - 0.025) < 1e-9)
    r = np.linalg.norm(points[ends, :2], axis=1)
    assert np.all((r > 0.013) & (r < 0.015))


def test_a_low_part_is_grasped_near_the_fingertips():
    # A 16 mm thick plate lying flat, lower than half a pad: only contacts near the fingertips keep
    # the hand above the table.
    plate = load_object(trimesh.creation.box((0.06, 0.05, 0.016)))
    g = plan_grasps(plate)
    p = plan_placements(plate, g)
    flat = int(np.argmax(np.abs(p.normals[:, 2])))
    usable = p.grasps[flat]
    assert len(usable) >= 8
    offset = _contacts_in_tcp(g)[usable, 0] - GRIPPER.pad_centre(g.jaw[usable])
    np.testing.assert_allclose(offset, 0.5 * GRIPPER.pad_length - PARAMS.patch_radius, atol=1e-9)


@pytest.fixture(params=BUILTIN_OBJECTS)
def builtin(request, prepared):
    return prepared[request.param]


def test_builtin_grasps_are_sound(builtin):
    obj, g = builtin.object, builtin.grasps
    assert len(g) > 50
    # Contacts on the surface, normals within the friction cone of the contact axis, widths
    # within the stroke, quality kept.
    _, dist, _ = trimesh.proximity.closest_point(obj.mesh, g.contacts.reshape(-1, 3))
    assert dist.max() < 1e-6
    axis = g.contacts[:, 1] - g.contacts[:, 0]
    axis /= np.linalg.norm(axis, axis=1, keepdims=True)
    cone = 1 / np.hypot(1, PARAMS.friction)
    assert np.all(-np.einsum("nk,nk->n", g.normals[:, 0], axis) >= cone - 1e-9)
    assert np.all(np.einsum("nk,nk->n", g.normals[:, 1], axis) >= cone - 1e-9)
    assert np.all((g.jaw > 0) & (g.opening <= GRIPPER.stroke + 1e-9) & (g.opening >= g.jaw + GRIPPER.clearance - 1e-12))
    assert np.all(g.quality >= PARAMS.min_quality)


def test_builtin_hands_are_free_in_pybullet_and_close_on_both_pads(builtin):
    obj, g = builtin.object, builtin.grasps
    rng = np.random.default_rng(0)
    with World(table=False, robot=False) as w:
        pb.setGravity(0, 0, 0, physicsClientId=w.client)
        w.load_object("object", obj.mesh, np.eye(4), pieces=obj.pieces, mass=0.0)
        w.load_gripper("gripper", g.poses[0], g.opening[0])
        # Every hand, open for its approach, is free of the object (pybullet judges).
        for i in range(len(g)):
            w.set_gripper("gripper", g.poses[i], g.opening[i])
            assert not w.contacts("gripper", "object"), i
        w.remove("object")
        # Closing on the free-floating object touches it with both pads.
        for i in rng.choice(len(g), size=min(60, len(g)), replace=False):
            w.load_object("free", obj.mesh, np.eye(4), pieces=obj.pieces, mass=0.05)
            w.enable_friction_grasps("free")
            w.set_gripper("gripper", g.poses[i], g.opening[i])
            w.close_gripper("gripper", steps=120)
            touching = {c.link_a for c in w.contacts("gripper", "free", max_distance=1e-3)}
            assert set(GRIPPER.pads) <= touching, (i, touching)
            w.remove("free")
