"""The robot description: read from the URDF and SRDF, and the only place the robot's names live."""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np
import pytest
from conftest import lines_matching

from planners.description import ARMS, RobotDescription
from planners.resources import HIRONX_SRDF, asset_path
from planners.urdf import URDFError

ROOT = Path(__file__).resolve().parents[1]


def test_the_srdf_groups_give_the_arms(robot):
    d = robot.description
    for arm in ARMS:
        g = d.arm(arm)
        chain = [j.name for j in robot.urdf.chain(g.tcp_link) if j.type == "revolute"]
        assert chain == [d.waist_joint, *g.joints]  # the waist, then the arm's own six joints
        np.testing.assert_array_equal(d.home[g.columns], g.home)
        assert set(robot.gripper(arm).links) <= set(g.links) and set(g.pads) <= set(g.links)
        # Every link the arm moves belongs to it, and no other does.
        assert {n for n in robot.urdf.links if d.part_of(n) == arm} == set(g.links)
    assert sorted(np.concatenate([d.columns(a) for a in ARMS]).tolist()) == list(range(3, 15))
    np.testing.assert_array_equal(robot.full("left", np.ones(6))[0, d.columns("left")], np.ones(6))
    np.testing.assert_array_equal(robot.full("left", np.ones(6))[0, d.columns("right")], d.home[d.columns("right")])


def test_a_broken_srdf_is_one_clear_error(tmp_path):
    text = asset_path(*HIRONX_SRDF).read_text()
    bad = tmp_path / "no_left_arm.srdf"
    bad.write_text(re.sub(r'<group name="left_arm">.*?</group>', "", text))
    with pytest.raises(URDFError, match="no group 'left_arm'"):
        RobotDescription.from_files(srdf=bad)
    with pytest.raises(URDFError, match="cannot read SRDF"):
        RobotDescription.from_files(srdf=tmp_path / "missing.srdf")


def test_no_robot_name_or_joint_column_is_written_outside_the_description():
    # Link and joint names, and configuration columns, come from the URDF/SRDF through
    # planners/description.py; every other module asks it (as MPlib's Planner asks its SRDF).
    names = re.compile(r"\b(RARM|LARM|rarm|larm)_\w+|\b(CHEST|HEAD)_JOINT|[\"']WAIST[\"']|_JOINT\{|"
                       r"\[:?,? *(3:9|9:15|3:15)\]|\bJOINT_ORDER\b|\bHOME\b")
    allowed = {ROOT / "planners" / "description.py", ROOT / "assets" / "robots" / "hironx" / "generate.py"}
    found = lines_matching(names, allowed)
    assert not found, "\n".join(found)
