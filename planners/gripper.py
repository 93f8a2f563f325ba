"""The parallel-jaw gripper as the URDF describes it: links, linkage, pads and TCP.

Every fact about the hand that planning needs (the stroke, where the pads are at each
opening, which links belong to it, the TCP frame) is read here from the robot's URDF, so
that the grasp planner, the collision model, the hand-over tables and the simulator all
see one gripper.

The 2F-85's fingers are four-bar linkages: a driven knuckle, a parallel inner knuckle and a
fingertip that turns back by the knuckle's angle, so that the pad stays parallel to the
palm while it swings in an arc. The pad therefore moves along the approach as the jaw
closes (about 13 mm between wide open and closed). The URDF writes the linkage out joint
by joint (the passive joints as ``<mimic>``); this module tabulates the jaw width and the
pad's depth against the knuckle angle by forward kinematics of that linkage, and inverts it.

Frames: the hand frame sits on the flange (x along the approach, y along the closing
direction); the TCP frame is the hand frame moved along x. Metres and radians.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from .transforms import axis_angle_matrix
from .urdf import URDF, Joint

# The free hand opens this much wider than the object it goes for (2.5 mm each side), and
# as much when it lets go: the pads then pass the surface with the grasp planner's 2 mm
# collision margin to spare for IK and tracking error.
APPROACH_CLEARANCE = 0.005


@dataclass(frozen=True, eq=False)
class Gripper:
    """One arm's parallel-jaw gripper, tabulated from the URDF (see the module docstring).

    ``widths`` (K,) are the jaw widths between the pad faces at the driven joints'
    ``angles`` (K,), from wide open to closed; ``pad_depth`` (K,) is where the pad centre
    then lies along the TCP's x axis (TCP frame: positive beyond the TCP, away from the palm).
    """

    arm: str
    hand: str  # the palm link, root of the gripper
    tcp: str  # the TCP frame's link
    links: tuple  # every link of the gripper, hand first
    pads: tuple  # the two pad links
    drives: tuple  # the driven (actuated) joints; every other movable joint mimics one
    joints: tuple  # every joint under the hand, parents first
    hand_to_tcp: np.ndarray  # (4, 4) TCP pose in the hand frame
    angles: np.ndarray
    widths: np.ndarray
    pad_depth: np.ndarray
    pad_length: float  # along the approach
    pad_width: float  # across the jaw (the TCP's z)
    box_links: tuple  # the link of each collision box of the gripper, in the URDF's order
    box_origins: np.ndarray  # (K, 4, 4) each box in its link's frame
    box_halves: np.ndarray  # (K, 3) half extents, metres
    clearance: float = APPROACH_CLEARANCE

    @classmethod
    def from_urdf(cls, urdf: URDF, arm: str, hand: str, tcp: str, pads: tuple, clearance: float = APPROACH_CLEARANCE,
                  samples: int = 2001) -> Gripper:
        """The gripper of an arm from a URDF, given its palm, TCP and pad links (the robot description's).

        The driven joints are the gripper's movable joints that mimic no other (they share
        one range); a passive joint follows its ``<mimic>``. The table has ``samples``
        entries over the drives' range.
        """
        pads = tuple(pads)
        for link in (hand, tcp, *pads):
            if link not in urdf.links:
                raise ValueError(f"the URDF has no gripper link {link!r}")
        below, joints, frontier = [hand], [], [hand]
        while frontier:
            link = frontier.pop(0)
            for j in urdf.joints.values():
                if j.parent == link:
                    joints.append(j)
                    below.append(j.child)
                    frontier.append(j.child)
        moving = [j for j in joints if j.type != "fixed"]
        drives = tuple(j.name for j in moving if j.mimic is None)
        if not drives or any(urdf.joints[d].type != "revolute" for d in drives):
            raise ValueError(f"the {arm} gripper must have driven revolute finger joints (not mimics), found {drives}")
        lo, hi = urdf.joints[drives[0]].lower, urdf.joints[drives[0]].upper
        angles = np.linspace(lo, hi, samples)
        poses = _forward(joints, hand, {d: angles for d in drives}, samples)
        hand_to_tcp = poses[tcp][0]
        # The pads' inner faces (nearest the closing plane y = 0) give the jaw width; their
        # centres give the depth along the approach.
        faces, centres, extent = [], [], []
        for k, pad in enumerate(pads):
            shape = urdf.links[pad].shapes[0]
            half = 0.5 * np.asarray(shape.size, dtype=float)
            corners = np.array([[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)]) * half
            P = poses[pad] @ shape.origin
            world = np.einsum("kij,cj->kci", P[:, :3, :3], corners) + P[:, None, :3, 3]
            y = world[..., 1] * (1 if k == 0 else -1)
            faces.append(y.min(axis=1))
            centres.append(P[:, :3, 3])
            extent.append(np.ptp(world[0], axis=0))
        widths = faces[0] + faces[1]
        if not np.all(np.diff(widths) < 0):
            raise ValueError(f"the {arm} gripper's jaw must close monotonically over its drive range")
        depth = 0.5 * (centres[0][:, 0] + centres[1][:, 0]) - hand_to_tcp[0, 3]
        boxes = [(name, s) for name in urdf.links if name in below for s in urdf.links[name].shapes]
        if any(s.kind != "box" for _, s in boxes):
            raise ValueError(f"the {arm} gripper's collision shapes must be boxes")
        return cls(arm, hand, tcp, tuple(below), pads, drives, tuple(joints), hand_to_tcp, angles, widths, depth,
                   float(extent[0][0]), float(extent[0][2]), tuple(n for n, _ in boxes),
                   np.array([s.origin for _, s in boxes]).reshape(-1, 4, 4),
                   np.array([0.5 * np.asarray(s.size, dtype=float) for _, s in boxes]).reshape(-1, 3), clearance)

    # -- the linkage -----------------------------------------------------------------------
    @property
    def stroke(self) -> float:
        """The widest jaw (m)."""
        return float(self.widths[0])

    @property
    def limits(self) -> tuple[float, float]:
        """Smallest and largest jaw width (m)."""
        return float(self.widths[-1]), float(self.widths[0])

    def angle(self, width: ArrayLike) -> np.ndarray:
        """The driven joints' angle (rad) at jaw widths (m), clipped to the stroke."""
        return np.interp(np.asarray(width, dtype=float), self.widths[::-1], self.angles[::-1])

    def width_at(self, angle: ArrayLike) -> np.ndarray:
        """The jaw width (m) at driven-joint angles (rad)."""
        return np.interp(np.asarray(angle, dtype=float), self.angles, self.widths)

    def torque(self, force: ArrayLike, width: ArrayLike) -> np.ndarray:
        """The torque (N m) on each driven joint with which its pad presses with ``force`` (N) at jaw
        widths (m): by virtual work, the force times the pad's travel across per radian there."""
        lever = -0.5 * np.gradient(self.widths, self.angles)
        return np.asarray(force, dtype=float) * np.interp(np.asarray(width, dtype=float), self.widths[::-1],
                                                          lever[::-1])

    def pad_centre(self, width: ArrayLike) -> np.ndarray:
        """Depth (m) of the pads' centre along the TCP's x axis at jaw widths (m)."""
        return np.interp(np.asarray(width, dtype=float), self.widths[::-1], self.pad_depth[::-1])

    def fingertip(self, width: ArrayLike) -> np.ndarray:
        """Depth (m) of the fingertips (the pads' far ends) along the TCP's x axis at jaw widths (m)."""
        return self.pad_centre(width) + 0.5 * self.pad_length

    def joint_values(self, width: ArrayLike) -> dict[str, np.ndarray]:
        """Every movable gripper joint's value (N,) (rad, or m for a prismatic one) at jaw widths (N,) (m): drives, then mimics."""
        a = self.angle(np.atleast_1d(width))
        out = {}
        for j in self.joints:
            if j.type == "fixed":
                continue
            if j.mimic is None:
                out[j.name] = a
            else:
                src, mult, offset = j.mimic
                out[j.name] = mult * out[src] + offset
        return out

    def box_poses(self, width: ArrayLike) -> np.ndarray:
        """Poses (N, K, 4, 4) of the gripper's collision boxes in the TCP frame at jaw widths (N,) (m), clipped to
        the stroke; their half extents are ``box_halves``."""
        links = self.link_poses(np.clip(np.atleast_1d(np.asarray(width, dtype=float)), *self.limits))
        return np.stack([links[name] for name in self.box_links], axis=1) @ self.box_origins

    def link_poses(self, width: ArrayLike) -> dict[str, np.ndarray]:
        """Poses (N, 4, 4) of every gripper link in the TCP frame at jaw widths (N,) (m)."""
        width = np.atleast_1d(np.asarray(width, dtype=float))
        values = self.joint_values(width)
        poses = _forward(self.joints, self.hand, values, len(width))
        inv = np.linalg.inv(self.hand_to_tcp)
        return {k: inv @ v for k, v in poses.items()}


def _forward(joints: tuple | list, root: str, values: dict, n: int) -> dict[str, np.ndarray]:
    """Poses (n, 4, 4) of the links under root, in root's frame; ``values`` (n,) per movable joint."""
    out = {root: np.broadcast_to(np.eye(4), (n, 4, 4))}
    for j in joints:
        T = out[j.parent] @ j.origin
        if j.type in ("revolute", "continuous"):
            v = _value(j, values, n)
            T[:, :3, :3] = T[:, :3, :3] @ axis_angle_matrix(np.broadcast_to(j.axis, (n, 3)), v)
        elif j.type == "prismatic":
            T[:, :3, 3] += (T[:, :3, :3] @ j.axis) * _value(j, values, n)[:, None]
        out[j.child] = T
    return out


def _value(j: Joint, values: dict, n: int) -> np.ndarray:
    """A joint's values (n,): given, or following the joint it mimics."""
    if j.name in values:
        return np.broadcast_to(np.asarray(values[j.name], dtype=float), (n,))
    if j.mimic is not None and j.mimic[0] in values:
        src, mult, offset = j.mimic
        return mult * np.broadcast_to(np.asarray(values[src], dtype=float), (n,)) + offset
    raise ValueError(f"no value for gripper joint {j.name!r}")
