"""Write hironx.urdf and hironx.srdf from the facts in hironx.md.

Run from anywhere: ``python assets/robots/hironx/generate.py``. The right arm and the right
gripper are described once; the left ones are their mirror images in the world's y, so the
two can never drift apart. tests/test_urdf.py checks that the committed files equal this
script's output.
"""

from __future__ import annotations

import math
from pathlib import Path

HERE = Path(__file__).resolve().parent

# (name, parent, child, xyz, rpy, axis, lower, upper) for the right side and the trunk,
# exactly as tabulated in hironx.md.
TRUNK = [
    ("CHEST_JOINT0", "WAIST", "CHEST_JOINT0_Link", (0, 0, 0), (0, 0, 0), "z", -2.84489, 2.84489),
    ("HEAD_JOINT0", "CHEST_JOINT0_Link", "HEAD_JOINT0_Link", (0, 0, 0.5695), (0, 0, 0), "z", -1.22173, 1.22173),
    ("HEAD_JOINT1", "HEAD_JOINT0_Link", "HEAD_JOINT1_Link", (0, 0, 0), (0, 0, 0), "y", -0.349066, 1.22173),
]
RIGHT_ARM = [
    ("RARM_JOINT0", "CHEST_JOINT0_Link", "RARM_JOINT0_Link", (0, -0.145, 0.370296), (0.261799, 0, 0), "z", -1.53589, 1.53589),
    ("RARM_JOINT1", "RARM_JOINT0_Link", "RARM_JOINT1_Link", (0, 0, 0), (0, 0, 0), "y", -2.44346, 1.0472),
    ("RARM_JOINT2", "RARM_JOINT1_Link", "RARM_JOINT2_Link", (0, -0.095, -0.25), (0, 0, 0), "y", -2.75762, 0),
    ("RARM_JOINT3", "RARM_JOINT2_Link", "RARM_JOINT3_Link", (-0.03, 0, 0), (0, 0, 0), "z", -2.87979, 1.8326),
    ("RARM_JOINT4", "RARM_JOINT3_Link", "RARM_JOINT4_Link", (0, 0, -0.235), (0, 0, 0), "y", -1.74533, 1.74533),
    ("RARM_JOINT5", "RARM_JOINT4_Link", "RARM_JOINT5_Link", (-0.047, 0, -0.09), (0, 0, 0), "x", -2.84489, 2.84489),
]
JOINT_SPEED = 0.5  # rad/s, every joint (hironx.md)
JOINT_EFFORT = 100.0

# Collision boxes as (xmin, xmax, ymin, ymax, zmin, zmax) in each link's frame, and masses
# in kg. Arm boxes are the tabulated link extents. The WAIST's tabulated extent includes
# the floor base, so it is split into a trunk, a pillar and a base, and the CHEST's into a
# waist-high part and the shoulder housing, narrow enough that the published home pose
# is collision-free (the arms hang inwards from the 15-degree shoulders); the JOINT5 link keeps
# only its flange (x >= -0.053), because the tabulated x range down to -0.199 is the
# original tool, replaced here by the 2F-85-class gripper.
TRUNK_BOXES = {
    "WAIST": ([(-0.16, 0.06, -0.055, 0.055, -0.10, 0.23),
               (-0.16, 0.06, -0.055, 0.055, -0.85, -0.10),
               (-0.477, 0.111, -0.294, 0.294, -0.97, -0.85)], 30.0),
    "CHEST_JOINT0_Link": ([(-0.187, 0.085, -0.13, 0.13, 0.23, 0.40),
                           (-0.187, 0.085, -0.222, 0.223, 0.40, 0.554)], 12.0),
    "HEAD_JOINT0_Link": ([(-0.04, 0.04, -0.04, 0.04, -0.015, 0.0)], 0.5),
    "HEAD_JOINT1_Link": ([(-0.155, 0.084, -0.109, 0.109, -0.02, 0.188)], 2.0),
}
RIGHT_ARM_BOXES = {
    "RARM_JOINT0_Link": ([(-0.045, 0.042, -0.054, 0.039, -0.061, 0.095)], 1.3),
    "RARM_JOINT1_Link": ([(-0.081, 0.036, -0.19, -0.04, -0.285, 0.036)], 1.6),
    "RARM_JOINT2_Link": ([(-0.069, 0.035, -0.084, 0.041, -0.153, 0.035)], 1.0),
    "RARM_JOINT3_Link": ([(-0.036, 0.036, -0.063, 0.036, -0.258, -0.14)], 0.8),
    "RARM_JOINT4_Link": ([(-0.041, 0.033, -0.071, 0.026, -0.116, 0.024)], 0.6),
    "RARM_JOINT5_Link": ([(-0.053, 0.038, -0.055, 0.055, -0.094, 0.035)], 0.4),
}

# Gripper (2F-85 class). The hand frame sits on the flange, 0.053 m beyond JOINT5 along
# the tool axis (-x of JOINT5_Link). Hand and TCP frames: x along the approach, y along
# the finger closing direction. That is JOINT5_Link turned by pi about its y axis.
FLANGE_OFFSET = 0.053
TCP_OFFSET = 0.145  # flange to grasp centre, along the approach
STROKE = 0.085  # jaw opening, 0 .. STROKE between the finger pads
HAND_BOX = (0.0, 0.10, -0.045, 0.045, -0.03, 0.03)  # 0.10 along x, 0.09 across, 0.06 thick
HAND_MASS = 0.9
PAD_LENGTH = 0.04  # along the approach, centred on the TCP
PAD_WIDTH = 0.022  # along the hand's z
FINGER_THICKNESS = 0.01  # along the closing direction, outward of the pad face
FINGER_MASS = 0.05


def mirror_joint(j: tuple) -> tuple:
    """The left-arm twin of a right-arm joint: mirror image in y."""
    name, parent, child, xyz, rpy, axis, lo, hi = j
    flip = axis in ("x", "z")  # a mirror in y reverses rotations about x and z
    return (
        name.replace("RARM", "LARM"), parent.replace("RARM", "LARM"), child.replace("RARM", "LARM"),
        (xyz[0], -xyz[1], xyz[2]), (-rpy[0], rpy[1], -rpy[2]), axis,
        (-hi if flip else lo), (-lo if flip else hi),
    )


def mirror_box(b: tuple) -> tuple:
    x0, x1, y0, y1, z0, z1 = b
    return (x0, x1, -y1, -y0, z0, z1)


def fmt(v) -> str:
    return " ".join(repr(float(x)) if x != 0 else "0" for x in v)  # shortest exact decimal


def box_inertia(size, mass):
    a, b, c = size
    return (mass * (b * b + c * c) / 12, mass * (a * a + c * c) / 12, mass * (a * a + b * b) / 12)


def link_xml(name: str, boxes: list, mass: float, rgba: str = "0.85 0.85 0.88 1") -> str:
    """A link with one box per collision shape; inertia from the volume-weighted boxes."""
    vols = [(b[1] - b[0]) * (b[3] - b[2]) * (b[5] - b[4]) for b in boxes]
    centres = [((b[0] + b[1]) / 2, (b[2] + b[3]) / 2, (b[4] + b[5]) / 2) for b in boxes]
    total = sum(vols)
    com = [sum(v * c[i] for v, c in zip(vols, centres)) / total for i in range(3)]
    ixx = iyy = izz = 0.0
    for b, v, c in zip(boxes, vols, centres):
        m = mass * v / total
        size = (b[1] - b[0], b[3] - b[2], b[5] - b[4])
        i = box_inertia(size, m)
        d = [c[k] - com[k] for k in range(3)]
        ixx += i[0] + m * (d[1] ** 2 + d[2] ** 2)
        iyy += i[1] + m * (d[0] ** 2 + d[2] ** 2)
        izz += i[2] + m * (d[0] ** 2 + d[1] ** 2)
    out = [f'  <link name="{name}">',
           "    <inertial>",
           f'      <origin xyz="{fmt(com)}" rpy="0 0 0"/>',
           f'      <mass value="{mass:.6g}"/>',
           f'      <inertia ixx="{ixx:.6g}" ixy="0" ixz="0" iyy="{iyy:.6g}" iyz="0" izz="{izz:.6g}"/>',
           "    </inertial>"]
    for tag in ("visual", "collision"):
        for b, c in zip(boxes, centres):
            size = (b[1] - b[0], b[3] - b[2], b[5] - b[4])
            out += [f"    <{tag}>",
                    f'      <origin xyz="{fmt(c)}" rpy="0 0 0"/>',
                    f'      <geometry><box size="{fmt(size)}"/></geometry>']
            if tag == "visual":
                out.append(f'      <material name="{name}_color"><color rgba="{rgba}"/></material>')
            out.append(f"    </{tag}>")
    out.append("  </link>")
    return "\n".join(out)


def frame_link_xml(name: str) -> str:
    """A massless-looking frame link (tiny mass so that simulators accept it)."""
    return "\n".join([
        f'  <link name="{name}">',
        "    <inertial>",
        '      <origin xyz="0 0 0" rpy="0 0 0"/>',
        '      <mass value="0.001"/>',
        '      <inertia ixx="1e-7" ixy="0" ixz="0" iyy="1e-7" iyz="0" izz="1e-7"/>',
        "    </inertial>",
        "  </link>"])


def revolute_xml(j: tuple) -> str:
    name, parent, child, xyz, rpy, axis, lo, hi = j
    ax = {"x": (1, 0, 0), "y": (0, 1, 0), "z": (0, 0, 1)}[axis]
    return "\n".join([
        f'  <joint name="{name}" type="revolute">',
        f'    <parent link="{parent}"/>',
        f'    <child link="{child}"/>',
        f'    <origin xyz="{fmt(xyz)}" rpy="{fmt(rpy)}"/>',
        f'    <axis xyz="{fmt(ax)}"/>',
        f'    <limit lower="{lo!r}" upper="{hi!r}" effort="{JOINT_EFFORT:g}" velocity="{JOINT_SPEED:g}"/>',
        "  </joint>"])


def fixed_xml(name: str, parent: str, child: str, xyz, rpy) -> str:
    return "\n".join([
        f'  <joint name="{name}" type="fixed">',
        f'    <parent link="{parent}"/>',
        f'    <child link="{child}"/>',
        f'    <origin xyz="{fmt(xyz)}" rpy="{fmt(rpy)}"/>',
        "  </joint>"])


def gripper_xml(side: str, mounted: bool = True) -> list[str]:
    """Hand, two prismatic fingers and the TCP frame on one wrist (symmetric in y).

    ``mounted=False`` leaves out the joint to the wrist: the gripper alone, hand as root.
    """
    p = side.upper()  # RARM / LARM
    s = side.lower()
    mount = [fixed_xml(f"{p}_HAND_JOINT", f"{p}_JOINT5_Link", f"{s}_hand", (-FLANGE_OFFSET, 0, 0), (0, math.pi, 0))]
    parts = [
        link_xml(f"{s}_hand", [HAND_BOX], HAND_MASS, "0.2 0.2 0.22 1"),
        *(mount if mounted else []),
        frame_link_xml(f"{s}_tcp"),
        fixed_xml(f"{p}_TCP_JOINT", f"{s}_hand", f"{s}_tcp", (TCP_OFFSET, 0, 0), (0, 0, 0)),
    ]
    # Finger i moves along +-y of the hand; its joint value is its pad's distance from the
    # TCP plane, so the jaw width is the sum of the two joint values.
    x0, x1 = HAND_BOX[1] - TCP_OFFSET, PAD_LENGTH / 2  # finger spans from hand body to pad tip
    for i, sign in enumerate((1, -1)):
        box = (x0, x1, 0.0, FINGER_THICKNESS, -PAD_WIDTH / 2, PAD_WIDTH / 2)
        if sign < 0:
            box = mirror_box(box)
        name = f"{p}_FINGER_JOINT{i}"
        parts.append(link_xml(f"{s}_finger{i}", [box], FINGER_MASS, "0.1 0.1 0.1 1"))
        parts.append("\n".join([
            f'  <joint name="{name}" type="prismatic">',
            f'    <parent link="{s}_hand"/>',
            f'    <child link="{s}_finger{i}"/>',
            f'    <origin xyz="{fmt((TCP_OFFSET, 0, 0))}" rpy="0 0 0"/>',
            f'    <axis xyz="0 {sign} 0"/>',
            f'    <limit lower="0" upper="{STROKE / 2!r}" effort="50" velocity="0.1"/>',
            "  </joint>"]))
    return parts


def urdf_text() -> str:
    parts = ['<?xml version="1.0"?>',
             "<!-- Generated by generate.py from hironx.md; do not edit by hand. -->",
             '<robot name="hironx">']
    for name, (boxes, mass) in TRUNK_BOXES.items():
        parts.append(link_xml(name, boxes, mass))
    for j in TRUNK:
        parts.append(revolute_xml(j))
    for side, mirror in (("RARM", False), ("LARM", True)):
        for name, (boxes, mass) in RIGHT_ARM_BOXES.items():
            if mirror:
                name, boxes = name.replace("RARM", "LARM"), [mirror_box(b) for b in boxes]
            parts.append(link_xml(name, boxes, mass))
        for j in RIGHT_ARM:
            parts.append(revolute_xml(mirror_joint(j) if mirror else j))
        parts += gripper_xml(side)
    parts.append("</robot>")
    return "\n".join(parts) + "\n"


# Link pairs allowed to touch beyond parent-child pairs (which always are). Found by
# sampling 20,000 random configurations: the head sits on the chest (overlap in 100% of
# samples), the upper arm turns inside the chest's shoulder housing (96%), and the forearm
# box reaches past the compact wrist into the flange (70%); closed fingers touch.
EXTRA_ALLOWED = [
    ("CHEST_JOINT0_Link", "HEAD_JOINT1_Link"),
    ("CHEST_JOINT0_Link", "RARM_JOINT1_Link"),
    ("RARM_JOINT3_Link", "RARM_JOINT5_Link"),
    ("rarm_finger0", "rarm_finger1"),
]


def srdf_text() -> str:
    pairs = []
    for a, b in EXTRA_ALLOWED:
        pairs.append((a, b))
        la, lb = (x.replace("RARM", "LARM").replace("rarm", "larm") for x in (a, b))
        if (la, lb) != (a, b):
            pairs.append((la, lb))
    lines = ['<?xml version="1.0"?>',
             "<!-- Generated by generate.py; do not edit by hand. Parent-child link pairs are",
             "     always allowed to touch; these are the other pairs that may. -->",
             '<robot name="hironx">']
    lines += [f'  <disable_collisions link1="{a}" link2="{b}" reason="Always"/>' for a, b in pairs]
    lines.append("</robot>")
    return "\n".join(lines) + "\n"


TABLE_TOP = 0.915
TABLE_X = (0.20, 0.80)
TABLE_Y = (-0.60, 0.60)
TABLE_THICKNESS = 0.03
TABLE_LEG = 0.04


def table_text() -> str:
    """A table whose top surface is at z = TABLE_TOP in its own (= world) frame."""
    x0, x1 = TABLE_X
    y0, y1 = TABLE_Y
    boxes = [(x0, x1, y0, y1, TABLE_TOP - TABLE_THICKNESS, TABLE_TOP)]
    h = TABLE_TOP - TABLE_THICKNESS
    for lx in (x0, x1 - TABLE_LEG):
        for ly in (y0, y1 - TABLE_LEG):
            boxes.append((lx, lx + TABLE_LEG, ly, ly + TABLE_LEG, 0.0, h))
    return "\n".join(['<?xml version="1.0"?>',
                      "<!-- Generated by assets/robots/hironx/generate.py; do not edit by hand. -->",
                      '<robot name="table">',
                      link_xml("table", boxes, 20.0, "0.62 0.48 0.35 1"),
                      "</robot>"]) + "\n"


def gripper_text() -> str:
    """The right gripper alone (the left one is identical), for checks of grasps in simulation."""
    return "\n".join(['<?xml version="1.0"?>',
                      "<!-- Generated by generate.py from hironx.md; do not edit by hand. -->",
                      '<robot name="gripper">', *gripper_xml("rarm", mounted=False), "</robot>"]) + "\n"


def main() -> None:
    (HERE / "hironx.urdf").write_text(urdf_text())
    (HERE / "gripper.urdf").write_text(gripper_text())
    (HERE / "hironx.srdf").write_text(srdf_text())
    (HERE.parent.parent / "table" / "table.urdf").write_text(table_text())


if __name__ == "__main__":
    main()
