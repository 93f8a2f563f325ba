"""Placements: known answers on boxes, and every placement and its grasps checked in pybullet."""

from __future__ import annotations

import numpy as np
import pytest
import trimesh

from planners.grasps import plan_grasps
from planners.objects import BUILTIN_OBJECTS, load_object
from planners.placements import PlacementParams, plan_placements
from planners.transforms import make_pose, rotation_angle
from regrasp_gym.world import World

TABLE_TOP = 0.915
SPOT = make_pose(None, (0.5, 0.0, TABLE_TOP))


def test_cube_has_six_equally_stable_placements():
    obj = load_object(trimesh.creation.box((0.05, 0.05, 0.05)))
    p = plan_placements(obj, plan_grasps(obj))
    assert len(p) == 6
    np.testing.assert_allclose(p.stability, p.stability[0])
    assert p.stability[0] == pytest.approx(1.0)  # 0.025 to the edge over 0.025 high
    np.testing.assert_allclose(np.abs(p.normals).sum(1), 1.0)
    assert len({tuple(n) for n in np.round(p.normals, 6)}) == 6


def test_box_placements_come_in_three_pairs():
    obj = load_object(trimesh.creation.box((0.08, 0.05, 0.03)))
    p = plan_placements(obj, plan_grasps(obj))
    assert len(p) == 6
    s = p.stability
    np.testing.assert_allclose(s[0::2], s[1::2])
    assert s[0] > s[2] > s[4]  # largest face down is the most stable
    np.testing.assert_allclose(s[[0, 2, 4]], [0.025 / 0.015, 0.015 / 0.025, 0.015 / 0.04])
    # The placement frame: standing facet on z = 0, centre of mass over the origin.
    for T, n in zip(p.poses, p.normals):
        v = (T @ np.c_[obj.mesh.vertices, np.ones(8)].T).T
        assert v[:, 2].min() == pytest.approx(0.0, abs=1e-12)
        np.testing.assert_allclose((T @ np.r_[obj.center_mass, 1])[:2], 0.0, atol=1e-12)
        np.testing.assert_allclose(T[:3, :3] @ n, [0, 0, -1], atol=1e-12)


def test_margin_threshold_drops_tippy_placements():
    # A tall thin block: standing on its small end is within the margin at 0.1 but not at 0.3.
    obj = load_object(trimesh.creation.box((0.02, 0.02, 0.08)))
    g = plan_grasps(obj)
    loose = plan_placements(obj, g, PlacementParams(min_stability=0.1))
    strict = plan_placements(obj, g, PlacementParams(min_stability=0.3))
    assert len(loose) == 6 and len(strict) == 4
    assert strict.stability.min() >= 0.3


@pytest.fixture(params=BUILTIN_OBJECTS)
def builtin(request, prepared):
    return prepared[request.param]


def test_builtin_placements_are_physically_stable(builtin):
    obj, p = builtin.object, builtin.placements
    assert len(p) >= 2
    with World() as w:
        for k, T in enumerate(p.poses):
            start = SPOT @ make_pose(None, (0, 0, 1e-4)) @ T  # a tenth of a millimetre above the table
            w.load_object("object", obj.mesh, start, pieces=obj.pieces, mass=0.05)
            w.step(240)  # one second
            turned = rotation_angle(w.pose("object")[:3, :3], start[:3, :3])
            assert np.degrees(turned) < 2.0, (k, np.degrees(turned))
            w.remove("object")


def test_builtin_placement_grasps_clear_the_table_in_pybullet(builtin):
    g, p = builtin.grasps, builtin.placements
    with World() as w:
        w.load_gripper("gripper")
        assert sum(len(idx) for idx in p.grasps) > 0
        for k in range(len(p)):
            idx = p.grasps[k]
            poses = SPOT @ p.grasp_poses(k, g)
            for i, T in zip(idx, poses):
                for jaw in (g.opening[i], g.jaw[i]):  # open for the approach, and closed on the object
                    w.set_gripper("gripper", T, jaw)
                    assert not w.contacts("gripper", "table"), (k, i, jaw)
            # And the ones dropped do touch the table, or come within its clearance.
            dropped = np.setdiff1d(np.arange(len(g)), idx)
            for i in dropped[:: max(1, len(dropped) // 20)]:
                near = False
                for jaw in (g.opening[i], g.jaw[i]):
                    w.set_gripper("gripper", SPOT @ p.poses[k] @ g.poses[i], jaw)
                    # bullet rounds a box's edges and corners by its 1 mm collision margin, so
                    # they come up to (sqrt(3) - 1) mm farther than the exact boxes' corners.
                    near |= bool(w.contacts("gripper", "table", max_distance=PlacementParams().table_clearance
                                            + (np.sqrt(3) - 1) * 1e-3 + 1e-6))
                assert near, (k, i)
