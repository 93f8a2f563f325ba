"""The 2F-85 gripper description: read from the URDF, checked against the public 2F-85's
figures, against pybullet, and as the only place its facts live."""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np
import pybullet as pb
import pytest
from conftest import lines_matching

from planners.gripper import Gripper
from planners.kinematics import shared_robot
from planners.resources import GRIPPER_URDF, asset_path
from planners.transforms import invert_pose
from planners.urdf import load_urdf
from regrasp_gym.world import World

HOME = shared_robot().home

ROOT = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="module")
def gripper(robot) -> Gripper:
    return robot.gripper("right")


def test_the_gripper_has_the_2f85s_figures(gripper):
    # The public robotiq_arg2f_85 description, distances along the approach from the gripper's base (the flange).
    flange = gripper.hand_to_tcp[0, 3]
    assert flange == pytest.approx(0.145)  # the published planners' grasp centre
    assert gripper.limits == pytest.approx((0.0, 0.085))
    assert (gripper.pad_length, gripper.pad_width) == pytest.approx((0.0375, 0.022))
    # The linkage carries the pads about 13-14 mm along the approach as the jaw closes.
    assert flange + gripper.pad_centre(0.085) == pytest.approx(0.1308, abs=5e-4)
    assert flange + gripper.pad_centre(0.0) == pytest.approx(0.1442, abs=5e-4)
    assert flange + gripper.fingertip(0.085) == pytest.approx(0.1495, abs=5e-4)
    assert flange + gripper.fingertip(0.0) == pytest.approx(0.1629, abs=5e-4)
    # Deepest near closed, where the knuckles pass square to the approach (by a few tenths of a mm).
    assert gripper.pad_depth.max() - gripper.pad_depth[-1] < 5e-4
    # The palm reaches from the flange to the knuckle pivots, 0.09 m across and 0.06 m thick.
    palm = gripper_shapes(gripper, "rarm_hand")[0]
    np.testing.assert_allclose(palm, [[0.0, 0.061], [-0.045, 0.045], [-0.03, 0.03]], atol=1e-12)


def gripper_shapes(gripper: Gripper, link: str, width: float = 0.085) -> list[np.ndarray]:
    """Each box of a gripper link as its (3, 2) extent in the hand frame at a jaw width."""
    urdf = load_urdf(asset_path(*GRIPPER_URDF))
    pose = gripper.hand_to_tcp @ gripper.link_poses(width)[link][0]
    out = []
    for s in urdf.links[link].shapes:
        T = pose @ s.origin
        corners = np.array([[x, y, z] for x in (-1, 1) for y in (-1, 1) for z in (-1, 1)]) * 0.5 * np.array(s.size)
        c = corners @ T[:3, :3].T + T[:3, 3]
        out.append(np.stack([c.min(0), c.max(0)], axis=1))
    return out


def test_width_and_angle_invert_and_the_torque_is_virtual_work(gripper):
    w = np.linspace(0.0, 0.085, 200)
    np.testing.assert_allclose(gripper.width_at(gripper.angle(w)), w, atol=1e-12)
    # Torque times a small turn equals force times the pad's travel across.
    a = gripper.angle(0.04)
    da = 1e-6
    travel = 0.5 * (gripper.width_at(a) - gripper.width_at(a + da))
    assert gripper.torque(20.0, 0.04) * da == pytest.approx(20.0 * travel, rel=1e-4)


def test_the_grippers_boxes_are_the_collision_models(robot):
    from planners.collision import CollisionModel

    model = CollisionModel(robot)
    for arm in ("right", "left"):
        g = robot.gripper(arm)
        idx, poses = model.gripper_shapes(arm, [0.0, 0.04, 0.085])
        assert tuple(model.robot_shapes.link[idx]) == g.box_links and len(g.box_links) == 11
        np.testing.assert_array_equal(model.robot_shapes.half[idx], g.box_halves)
        # At a jaw width the boxes sit where forward kinematics of the whole robot puts them.
        q = robot.home
        links = robot.link_poses(q, jaw=[0.04, 0.04])
        tcp = links[robot.tcp_link(arm)][0]
        world = np.stack([links[n][0] for n in g.box_links]) @ g.box_origins
        np.testing.assert_allclose(tcp @ g.box_poses(0.04)[0], world, atol=1e-12)


def test_both_arms_have_the_same_gripper(robot):
    # The gripper is symmetric about its closing plane, so the left arm's, in its own TCP
    # frame, is the right arm's (and the left arm the right one's mirror image, see test_kinematics).
    right, left = robot.gripper("right"), robot.gripper("left")
    np.testing.assert_allclose(left.widths, right.widths, atol=1e-15)
    np.testing.assert_allclose(left.pad_depth, right.pad_depth, atol=1e-15)
    for w in (0.0, 0.03, 0.085):
        lp, rp = left.link_poses(w), right.link_poses(w)
        for name, T in rp.items():
            np.testing.assert_allclose(lp[name.replace("rarm", "larm")], T, atol=1e-12)


def test_pybullet_sees_the_same_linkage(robot, gripper):
    # Jaw widths set in pybullet put every gripper link where the description says, and the
    # pads' faces that far apart.
    with World(table=False) as world:
        for w in (0.0, 0.012, 0.03, 0.06, 0.085):
            world.set_joint_positions(HOME, jaw=[w, w])
            tcp = world.tcp_pose("right")
            expected = gripper.link_poses(w)
            for link in gripper.links:
                local = invert_pose(tcp) @ world.link_pose(link)
                np.testing.assert_allclose(local, expected[link][0], atol=2e-6, err_msg=f"{link} at {w}")
            pads = [invert_pose(tcp) @ world.link_pose(p) for p in gripper.pads]
            thickness = robot.urdf.links[gripper.pads[0]].shapes[0].size[1]
            assert pads[0][1, 3] - pads[1][1, 3] - thickness == pytest.approx(w, abs=2e-6)


def test_the_linkage_keeps_the_pads_parallel_under_a_grip(gripper):
    # The passive joints follow the driven one in the physics too: closing on a 30 mm block
    # under the grip force leaves the pads parallel and on its faces.
    import trimesh

    block = trimesh.creation.box((0.03, 0.03, 0.03))
    with World(table=False, robot=False) as world:
        pb.setGravity(0, 0, 0, physicsClientId=world.client)
        world.load_object("block", block, np.eye(4), pieces=[block], mass=0.05)
        tcp = np.eye(4)
        tcp[:3, 3] = (-gripper.pad_centre(0.03), 0.0, 0.0)  # the block's centre between the pad centres
        world.load_gripper("g", tcp, 0.04)
        world.enable_friction_grasps("block")
        world.close_gripper("g", steps=240)
        pads = [invert_pose(world.link_pose("rarm_tcp", "g")) @ world.link_pose(p, "g") for p in gripper.pads]
        for pad in pads:
            angle = np.degrees(np.arccos(np.clip((np.trace(pad[:3, :3]) - 1) / 2, -1, 1)))
            assert angle < 1.0
        assert pads[0][1, 3] - pads[1][1, 3] - 0.00635 == pytest.approx(0.03, abs=1e-3)
        assert world.jaw_width("right", "g") == pytest.approx(0.03, abs=1e-3)


def test_no_gripper_fact_is_written_twice():
    # The stroke, the TCP offset and the approach clearance live in the URDF generator and
    # the gripper description; every other module asks the description.
    facts = re.compile(r"(?<![\d.])(0\.085|0\.145|0\.053)(?!\d)|jaw_clearance")
    allowed = {ROOT / "assets" / "robots" / "hironx" / "generate.py", ROOT / "planners" / "gripper.py"}
    found = lines_matching(facts, allowed, code_only=True)
    assert not found, "\n".join(found)
