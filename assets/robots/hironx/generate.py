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

# Gripper: a Robotiq 2F-85 on each wrist. The hand frame sits on the flange (the gripper's
# base), 0.053 m beyond JOINT5 along the tool axis (-x of JOINT5_Link): x along the approach,
# y along the finger closing direction. That is JOINT5_Link turned by pi about its y axis.
# The linkage below is the public robotiq_arg2f_85 description's, in the hand frame (its
# base z is our x, its y our y); every finger part is as wide as the pad (along z).
FLANGE_OFFSET = 0.053
TCP_OFFSET = 0.145  # flange to grasp centre, along the approach (the published planners' value)
STROKE = 0.085  # largest jaw width between the pad faces
PALM_BOX = (0.0, 0.061, -0.045, 0.045, -0.03, 0.03)  # flange to the knuckle pivots, 0.09 across, 0.06 thick
HAND_MASS = 0.9
KNUCKLE_PIVOT = (0.054904, 0.0306011)  # the driven (outer) knuckle's pivot: (along the approach, across)
INNER_KNUCKLE_PIVOT = (0.06142, 0.0127)  # the parallel (inner) knuckle's pivot
BAR = (0.043, 0.0376)  # knuckle pivot to fingertip-joint pivot with the jaw open at joint angle 0
BAR_THICKNESS = 0.010
PAD_CENTRE = (0.03242, -0.0220203)  # the pad's centre from the fingertip joint, parallel to the hand
PAD_LENGTH, PAD_WIDTH, PAD_THICKNESS = 0.0375, 0.022, 0.00635
FINGER_BACKING = 0.008  # the finger body behind the pad, across
FINGER_MASS = 0.05
PART_WIDTH = PAD_WIDTH
GRIP_FORCE_MAX = 235.0  # N, the 2F-85's largest grip force
FINGER_EFFORT = round(GRIP_FORCE_MAX * math.hypot(*BAR), 1)  # N m at the knuckle: that force on the bar's arm
FINGER_SPEED = 1.3  # rad/s at the knuckle: the 2F-85's 150 mm/s of jaw closing, shared by two bars


def pad_half_width(angle: float) -> float:
    """Distance (m) of a pad's face from the hand's centre plane at knuckle angle (rad); 0 is open wide."""
    bar_y = -BAR[0] * math.sin(angle) + BAR[1] * math.cos(angle)
    return KNUCKLE_PIVOT[1] + bar_y + PAD_CENTRE[1] - PAD_THICKNESS / 2


def knuckle_angle(width: float) -> float:
    """The knuckle angle (rad) at which the jaw is ``width`` wide, by bisection (monotone)."""
    lo, hi = 0.0, 1.2
    for _ in range(200):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if 2 * pad_half_width(mid) > width else (lo, mid)
    return 0.5 * (lo + hi)


ANGLE_OPEN, ANGLE_CLOSED = knuckle_angle(STROKE), knuckle_angle(0.0)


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
    """A box's mirror image in y: (x0, x1, y0, y1, z0, z1), or with a yaw about z as a 7th entry."""
    x0, x1, y0, y1, z0, z1, *yaw = b
    return (x0, x1, -y1, -y0, z0, z1, *(-y for y in yaw))


def fmt(v) -> str:
    return " ".join(repr(float(x)) if x != 0 else "0" for x in v)  # shortest exact decimal


def box_inertia(size, mass):
    a, b, c = size
    return (mass * (b * b + c * c) / 12, mass * (a * a + c * c) / 12, mass * (a * a + b * b) / 12)


def _box_frame(b: tuple):
    """Centre (3,), size (3,) and yaw of a box (x0, x1, y0, y1, z0, z1[, yaw]).

    With a yaw the extents are in the link frame turned by yaw about its z axis.
    """
    x0, x1, y0, y1, z0, z1, *yaw = b
    a = yaw[0] if yaw else 0.0
    c = ((x0 + x1) / 2, (y0 + y1) / 2, (z0 + z1) / 2)
    centre = (c[0] * math.cos(a) - c[1] * math.sin(a), c[0] * math.sin(a) + c[1] * math.cos(a), c[2])
    return centre, (x1 - x0, y1 - y0, z1 - z0), a


def link_xml(name: str, boxes: list, mass: float, rgba: str = "0.85 0.85 0.88 1") -> str:
    """A link with one box per collision shape; inertia from the volume-weighted boxes."""
    frames = [_box_frame(b) for b in boxes]
    vols = [s[0] * s[1] * s[2] for _, s, _ in frames]
    total = sum(vols)
    com = [sum(v * c[i] for v, (c, _, _) in zip(vols, frames)) / total for i in range(3)]
    inertia = [[0.0] * 3 for _ in range(3)]
    for v, (c, size, a) in zip(vols, frames):
        m = mass * v / total
        local = box_inertia(size, m)
        R = [[math.cos(a), -math.sin(a), 0.0], [math.sin(a), math.cos(a), 0.0], [0.0, 0.0, 1.0]]
        d = [c[k] - com[k] for k in range(3)]
        dd = sum(x * x for x in d)
        for i in range(3):
            for j in range(3):
                rot = sum(R[i][k] * local[k] * R[j][k] for k in range(3))  # R diag(local) R^T
                inertia[i][j] += rot + m * ((dd if i == j else 0.0) - d[i] * d[j])
    (ixx, ixy, ixz), (_, iyy, iyz), (_, _, izz) = inertia
    out = [f'  <link name="{name}">',
           "    <inertial>",
           f'      <origin xyz="{fmt(com)}" rpy="0 0 0"/>',
           f'      <mass value="{mass:.6g}"/>',
           f'      <inertia ixx="{ixx:.6g}" ixy="{_tiny(ixy):.6g}" ixz="{_tiny(ixz):.6g}" iyy="{iyy:.6g}" '
           f'iyz="{_tiny(iyz):.6g}" izz="{izz:.6g}"/>',
           "    </inertial>"]
    for tag in ("visual", "collision"):
        for c, size, a in frames:
            out += [f"    <{tag}>",
                    f'      <origin xyz="{fmt(c)}" rpy="{fmt((0, 0, a))}"/>',
                    f'      <geometry><box size="{fmt(size)}"/></geometry>']
            if tag == "visual":
                out.append(f'      <material name="{name}_color"><color rgba="{rgba}"/></material>')
            out.append(f"    </{tag}>")
    out.append("  </link>")
    return "\n".join(out)


def _tiny(x: float) -> float:
    """Products of inertia below rounding noise as exact zeros."""
    return 0.0 if abs(x) < 1e-15 else x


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


def gripper_joint_xml(name: str, parent: str, child: str, xyz, axis, lo: float, hi: float,
                      mimic: tuple | None = None) -> str:
    """A revolute joint of the gripper's linkage; ``mimic`` (joint, multiplier) for the passive ones."""
    lines = [f'  <joint name="{name}" type="revolute">',
             f'    <parent link="{parent}"/>',
             f'    <child link="{child}"/>',
             f'    <origin xyz="{fmt(xyz)}" rpy="0 0 0"/>',
             f'    <axis xyz="{fmt(axis)}"/>',
             f'    <limit lower="{lo!r}" upper="{hi!r}" effort="{FINGER_EFFORT:g}" velocity="{FINGER_SPEED:g}"/>']
    if mimic is not None:
        lines.append(f'    <mimic joint="{mimic[0]}" multiplier="{mimic[1]:g}" offset="0"/>')
    lines.append("  </joint>")
    return "\n".join(lines)


def gripper_xml(side: str, mounted: bool = True) -> list[str]:
    """A 2F-85 on one wrist: palm, TCP frame and two four-bar fingers (symmetric in y).

    Each finger is a knuckle (``*_FINGER_JOINT<i>``, 0 rad is wide open, positive closes), a
    parallel inner knuckle that turns with it, and a fingertip that turns back by the same
    angle so that the pad stays parallel to the palm; the pad is a link of its own. One
    actuator drives both fingers: every joint but ``*_FINGER_JOINT0`` mimics that one.
    ``mounted=False`` leaves out the joint to the wrist: the gripper alone, hand as root.
    """
    p = side.upper()  # RARM / LARM
    s = side.lower()
    mount = [fixed_xml(f"{p}_HAND_JOINT", f"{p}_JOINT5_Link", f"{s}_hand", (-FLANGE_OFFSET, 0, 0), (0, math.pi, 0))]
    parts = [
        link_xml(f"{s}_hand", [PALM_BOX], HAND_MASS, "0.2 0.2 0.22 1"),
        *(mount if mounted else []),
        frame_link_xml(f"{s}_tcp"),
        fixed_xml(f"{p}_TCP_JOINT", f"{s}_hand", f"{s}_tcp", (TCP_OFFSET, 0, 0), (0, 0, 0)),
    ]
    length = math.hypot(*BAR)
    t, w = BAR_THICKNESS / 2, PART_WIDTH / 2
    bar = (-t, length + t, -t, t, -w, w, math.atan2(BAR[1], BAR[0]))  # along the bar, in its own turn
    pad_x0, pad_x1 = PAD_CENTRE[0] - PAD_LENGTH / 2, PAD_CENTRE[0] + PAD_LENGTH / 2
    face, back = PAD_CENTRE[1] - PAD_THICKNESS / 2, PAD_CENTRE[1] + PAD_THICKNESS / 2
    # The fingertip link: the body from its pivot down to the pad's top, and behind the pad.
    tip = [(-0.006, pad_x0, face, 0.006, -w, w), (pad_x0, pad_x1, back, back + FINGER_BACKING, -w, w)]
    pad = (-PAD_LENGTH / 2, PAD_LENGTH / 2, -PAD_THICKNESS / 2, PAD_THICKNESS / 2, -PAD_WIDTH / 2, PAD_WIDTH / 2)
    drive = f"{p}_FINGER_JOINT0"  # one actuator drives both fingers, symmetrically
    for i, sign in enumerate((1, -1)):
        mirror = (lambda b: b) if sign > 0 else mirror_box
        axis = (0, 0, -sign)  # a positive angle turns the finger inwards
        parts += [
            link_xml(f"{s}_knuckle{i}", [mirror(bar)], 0.02, "0.1 0.1 0.1 1"),
            gripper_joint_xml(f"{p}_FINGER_JOINT{i}", f"{s}_hand", f"{s}_knuckle{i}",
                              (KNUCKLE_PIVOT[0], sign * KNUCKLE_PIVOT[1], 0), axis, ANGLE_OPEN, ANGLE_CLOSED,
                              mimic=None if i == 0 else (drive, 1)),
            link_xml(f"{s}_inner_knuckle{i}", [mirror(bar)], 0.02, "0.1 0.1 0.1 1"),
            gripper_joint_xml(f"{p}_INNER_KNUCKLE_JOINT{i}", f"{s}_hand", f"{s}_inner_knuckle{i}",
                              (INNER_KNUCKLE_PIVOT[0], sign * INNER_KNUCKLE_PIVOT[1], 0), axis, ANGLE_OPEN,
                              ANGLE_CLOSED, mimic=(drive, 1)),
            link_xml(f"{s}_finger{i}", [mirror(b) for b in tip], FINGER_MASS, "0.1 0.1 0.1 1"),
            gripper_joint_xml(f"{p}_FINGERTIP_JOINT{i}", f"{s}_knuckle{i}", f"{s}_finger{i}",
                              (BAR[0], sign * BAR[1], 0), axis, -ANGLE_CLOSED, -ANGLE_OPEN, mimic=(drive, -1)),
            link_xml(f"{s}_pad{i}", [pad], 0.01, "0.35 0.35 0.35 1"),
            fixed_xml(f"{p}_PAD_JOINT{i}", f"{s}_finger{i}", f"{s}_pad{i}", (PAD_CENTRE[0], sign * PAD_CENTRE[1], 0),
                      (0, 0, 0)),
        ]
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
# box reaches past the compact wrist into the flange (70%).
EXTRA_ALLOWED = [
    ("CHEST_JOINT0_Link", "HEAD_JOINT1_Link"),
    ("CHEST_JOINT0_Link", "RARM_JOINT1_Link"),
    ("RARM_JOINT3_Link", "RARM_JOINT5_Link"),
]
# The gripper is one mechanism: its linkage's parts touch each other by design (the inner
# knuckle ends in the fingertip's second pivot, a closed jaw's pads meet), so no pair of
# its links is checked, in planning or in pybullet.
GRIPPER_LINKS = ["rarm_hand", "rarm_tcp"] + [f"rarm_{part}{i}" for i in (0, 1)
                                             for part in ("knuckle", "inner_knuckle", "finger", "pad")]
EXTRA_ALLOWED += [(a, b) for k, a in enumerate(GRIPPER_LINKS) for b in GRIPPER_LINKS[k + 1:]]


# The configuration's joint order and the published home pose (hironx.md), in degrees.
BODY_JOINTS = ["CHEST_JOINT0", "HEAD_JOINT0", "HEAD_JOINT1"] + [f"{p}_JOINT{i}" for p in ("RARM", "LARM")
                                                                 for i in range(6)]
HOME_DEG = [0, 0, 0, -15, 0, -143, 0, 0, 0, 15, 0, -143, 0, 0, 0]


def groups_xml() -> list[str]:
    """MoveIt-style planning groups: the torso, each arm's chain to its TCP, each hand and its pads,
    the body (every joint of a configuration, in order) and its home state."""
    lines = ['  <group name="torso"><joint name="CHEST_JOINT0"/></group>']
    for side, p in (("right", "rarm"), ("left", "larm")):
        lines.append(f'  <group name="{side}_arm"><chain base_link="CHEST_JOINT0_Link" tip_link="{p}_tcp"/></group>')
        links = [f"{p}_hand"] + [f"{p}_{part}{i}" for i in (0, 1) for part in ("knuckle", "inner_knuckle", "finger",
                                                                              "pad")]
        lines.append(f'  <group name="{side}_hand">' + "".join(f'<link name="{n}"/>' for n in links) + "</group>")
        lines.append(f'  <group name="{side}_pads"><link name="{p}_pad0"/><link name="{p}_pad1"/></group>')
        lines.append(f'  <end_effector name="{side}_gripper" parent_link="{p}_tcp" group="{side}_hand" '
                     f'parent_group="{side}_arm"/>')
    lines.append('  <group name="body">' + "".join(f'<joint name="{j}"/>' for j in BODY_JOINTS) + "</group>")
    lines.append('  <group_state name="home" group="body">' + "".join(
        f'<joint name="{j}" value="{math.radians(v)!r}"/>' for j, v in zip(BODY_JOINTS, HOME_DEG)) + "</group_state>")
    return lines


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
    lines += groups_xml()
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
