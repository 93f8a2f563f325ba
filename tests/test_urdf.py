"""The HiroNX URDF: generated from hironx.md's facts, loaded by pybullet and by the planners."""

from __future__ import annotations

import importlib.util
import os
import tempfile

import numpy as np
import pybullet as pb
import pytest

from planners.resources import GRIPPER_URDF, HIRONX_URDF, TABLE_URDF, asset_path, assets_dir
from planners.urdf import URDFError, load_urdf
from planners.transforms import rpy_matrix

# hironx.md's joint table: name, parent, child, xyz, rpy, axis, lower, upper.
HIRONX_TABLE = """
CHEST_JOINT0 WAIST CHEST_JOINT0_Link 0 0 0 0 0 0 z -2.84489 2.84489
HEAD_JOINT0 CHEST_JOINT0_Link HEAD_JOINT0_Link 0 0 0.5695 0 0 0 z -1.22173 1.22173
HEAD_JOINT1 HEAD_JOINT0_Link HEAD_JOINT1_Link 0 0 0 0 0 0 y -0.349066 1.22173
LARM_JOINT0 CHEST_JOINT0_Link LARM_JOINT0_Link 0 0.145 0.370296 -0.261799 0 0 z -1.53589 1.53589
LARM_JOINT1 LARM_JOINT0_Link LARM_JOINT1_Link 0 0 0 0 0 0 y -2.44346 1.0472
LARM_JOINT2 LARM_JOINT1_Link LARM_JOINT2_Link 0 0.095 -0.25 0 0 0 y -2.75762 0
LARM_JOINT3 LARM_JOINT2_Link LARM_JOINT3_Link -0.03 0 0 0 0 0 z -1.8326 2.87979
LARM_JOINT4 LARM_JOINT3_Link LARM_JOINT4_Link 0 0 -0.235 0 0 0 y -1.74533 1.74533
LARM_JOINT5 LARM_JOINT4_Link LARM_JOINT5_Link -0.047 0 -0.09 0 0 0 x -2.84489 2.84489
RARM_JOINT0 CHEST_JOINT0_Link RARM_JOINT0_Link 0 -0.145 0.370296 0.261799 0 0 z -1.53589 1.53589
RARM_JOINT1 RARM_JOINT0_Link RARM_JOINT1_Link 0 0 0 0 0 0 y -2.44346 1.0472
RARM_JOINT2 RARM_JOINT1_Link RARM_JOINT2_Link 0 -0.095 -0.25 0 0 0 y -2.75762 0
RARM_JOINT3 RARM_JOINT2_Link RARM_JOINT3_Link -0.03 0 0 0 0 0 z -2.87979 1.8326
RARM_JOINT4 RARM_JOINT3_Link RARM_JOINT4_Link 0 0 -0.235 0 0 0 y -1.74533 1.74533
RARM_JOINT5 RARM_JOINT4_Link RARM_JOINT5_Link -0.047 0 -0.09 0 0 0 x -2.84489 2.84489
"""
AXES = {"x": [1, 0, 0], "y": [0, 1, 0], "z": [0, 0, 1]}


def _table():
    for line in HIRONX_TABLE.strip().splitlines():
        f = line.split()
        yield f[0], f[1], f[2], np.array(f[3:6], float), np.array(f[6:9], float), f[9], float(f[10]), float(f[11])


@pytest.fixture(scope="module")
def urdf():
    return load_urdf(asset_path(*HIRONX_URDF))


def test_generated_files_match_the_generator():
    spec = importlib.util.spec_from_file_location("gen", assets_dir() / "robots" / "hironx" / "generate.py")
    gen = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(gen)
    assert asset_path(*HIRONX_URDF).read_text() == gen.urdf_text()
    assert asset_path("robots", "hironx", "hironx.srdf").read_text() == gen.srdf_text()
    assert asset_path(*TABLE_URDF).read_text() == gen.table_text()
    assert asset_path(*GRIPPER_URDF).read_text() == gen.gripper_text()


def test_joints_equal_the_hironx_table(urdf):
    # Every revolute joint but the grippers' linkages is tabulated.
    revolute = {n: j for n, j in urdf.joints.items() if j.type == "revolute" and "FINGER" not in n
                and "KNUCKLE" not in n}
    assert sorted(revolute) == sorted(row[0] for row in _table())
    for name, parent, child, xyz, rpy, axis, lower, upper in _table():
        j = urdf.joints[name]
        assert (j.parent, j.child) == (parent, child)
        np.testing.assert_allclose(j.origin[:3, 3], xyz, atol=1e-12)
        np.testing.assert_allclose(j.origin[:3, :3], rpy_matrix(rpy), atol=1e-12)
        np.testing.assert_array_equal(j.axis, AXES[axis])
        assert (j.lower, j.upper) == (lower, upper)
        assert j.velocity == 0.5


def test_pybullet_reads_the_same_joints(urdf):
    c = pb.connect(pb.DIRECT)
    try:
        uid = pb.loadURDF(str(asset_path(*HIRONX_URDF)), useFixedBase=True, physicsClientId=c)
        seen = {}
        for i in range(pb.getNumJoints(uid, physicsClientId=c)):
            info = pb.getJointInfo(uid, i, physicsClientId=c)
            seen[info[1].decode()] = info
        for name, *_, axis, lower, upper in _table():
            info = seen[name]
            assert info[2] == pb.JOINT_REVOLUTE
            assert (info[8], info[9]) == pytest.approx((lower, upper), abs=1e-12)
            np.testing.assert_allclose(info[13], AXES[axis], atol=1e-12)
            assert info[11] == pytest.approx(0.5)
    finally:
        pb.disconnect(c)


def _captured_load(path: str) -> str:
    """Everything pybullet prints (at the C level) while loading a URDF."""
    with tempfile.TemporaryFile(mode="w+") as out:
        saved = os.dup(1), os.dup(2)
        os.dup2(out.fileno(), 1)
        os.dup2(out.fileno(), 2)
        try:
            c = pb.connect(pb.DIRECT)
            pb.loadURDF(path, useFixedBase=True, physicsClientId=c)
            pb.disconnect(c)
        finally:
            os.dup2(saved[0], 1)
            os.dup2(saved[1], 2)
            os.close(saved[0])
            os.close(saved[1])
        out.seek(0)
        return out.read()


@pytest.mark.parametrize("parts", [HIRONX_URDF, TABLE_URDF, GRIPPER_URDF])
def test_urdf_loads_in_pybullet_without_warnings(parts):
    printed = _captured_load(str(asset_path(*parts)))
    assert "warn" not in printed.lower() and "error" not in printed.lower(), printed


def test_links_have_convex_primitive_shapes_and_plausible_inertia(urdf):
    for link in urdf.links.values():
        assert link.mass > 0, link.name
        assert np.all(np.linalg.eigvalsh(link.inertia) > 0), link.name
        for s in link.shapes:
            assert s.kind in ("box", "cylinder", "capsule", "sphere"), (link.name, s.kind)
    # Every arm link and gripper part collides.
    for side in ("RARM", "LARM"):
        for i in range(6):
            assert urdf.links[f"{side}_JOINT{i}_Link"].shapes
        s = side.lower()
        for part in ("hand", "knuckle0", "knuckle1", "inner_knuckle0", "inner_knuckle1", "finger0", "finger1",
                     "pad0", "pad1"):
            assert urdf.links[f"{s}_{part}"].shapes


def test_gripper_stroke_and_tcp_convention(robot):
    assert robot.jaw_limits == pytest.approx((0.0, 0.085))
    for arm in ("right", "left"):
        p = arm[0]
        for jaw in (0.0, 0.04, 0.085):
            L = robot.link_poses(np.zeros(15), jaw=[jaw, jaw])
            tcp = L[f"{p}arm_tcp"][0]
            j5 = L[f"{p.upper()}ARM_JOINT5_Link"][0]
            # The TCP lies 0.053 + 0.145 m along the tool axis, -x of JOINT5_Link,
            # and its x axis (approach) is that tool axis.
            np.testing.assert_allclose(tcp[:3, 3], j5[:3, 3] - 0.198 * j5[:3, 0], atol=1e-12)
            np.testing.assert_allclose(tcp[:3, 0], -j5[:3, 0], atol=1e-12)
            # The pads stay parallel to the palm and face each other across the TCP's y axis, jaw apart.
            inner = []
            for k in (0, 1):
                pad = np.linalg.inv(tcp) @ L[f"{p}arm_pad{k}"][0]
                np.testing.assert_allclose(pad[:3, :3], np.eye(3), atol=1e-12)
                half = 0.5 * robot.urdf.links[f"{p}arm_pad{k}"].shapes[0].size[1]
                inner.append(pad[1, 3] - half if pad[1, 3] > 0 else pad[1, 3] + half)
            assert sorted(inner) == pytest.approx([-jaw / 2, jaw / 2], abs=1e-9)


def test_bad_urdf_is_reported(tmp_path):
    bad = tmp_path / "bad.urdf"
    bad.write_text("<robot name='x'><link name='a'/><joint name='j' type='fixed'>")
    with pytest.raises(URDFError, match="cannot read URDF"):
        load_urdf(bad)
    two_roots = tmp_path / "roots.urdf"
    two_roots.write_text("<robot name='x'><link name='a'/><link name='b'/></robot>")
    with pytest.raises(URDFError, match="exactly one root"):
        load_urdf(two_roots)
