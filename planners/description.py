"""The robot description: joints, arm groups, grippers and allowed contacts, read from the URDF and SRDF.

This is the one place that knows the robot's names. The SRDF's planning groups say which
joints make a configuration and in which order (``body``), its home state, each arm's chain
to its TCP (``<side>_arm``), each hand's links and pads (``<side>_hand``, ``<side>_pads``)
and the waist (``torso``); the URDF says the rest. Everything else asks this module for a
joint column, a link name or a gripper, as MPlib's ``Planner(urdf, srdf, move_group=...)``
does: the planners, the collision model and the simulator are generic over it.

Configurations are (N, J) arrays in ``joint_order`` (radians); arms are named ``ARMS``.
"""

from __future__ import annotations

import xml.etree.ElementTree as ET
from dataclasses import dataclass, field
from functools import cached_property
from pathlib import Path

import numpy as np

from .gripper import Gripper
from .resources import HIRONX_SRDF, HIRONX_URDF, asset_path
from .transforms import make_pose
from .urdf import URDF, URDFError, load_urdf

ARMS = ("right", "left")  # the arms' order in every per-arm array (jaw widths, say)
WAIST_HEIGHT = 0.97  # the robot's root frame above the floor, metres (hironx.md)


def default_base_pose() -> np.ndarray:
    """The robot's root frame in the world: 0.97 m above the floor, axes aligned."""
    return make_pose(None, (0.0, 0.0, WAIST_HEIGHT))


def check_arm(arm: str) -> str:
    """The arm name itself when it is one of ``ARMS``; raises ValueError otherwise."""
    if arm not in ARMS:
        raise ValueError(f"arm must be 'right' or 'left', got {arm!r}")
    return arm


@dataclass(frozen=True, eq=False)
class ArmGroup:
    """One arm as a planning group: its joints and their columns in a configuration, its chain and TCP.

    ``home`` (6,) is the arm's joints (rad) in the robot's home state; ``links`` every link
    its joints move (its chain below ``base_link`` and its gripper).
    """

    name: str
    joints: tuple  # the arm's six revolute joints, base first
    columns: np.ndarray  # (6,) their indices in a configuration
    base_link: str  # the link the arm hangs from (the waist's child, shared with the other arm)
    tcp_link: str
    hand: str  # the gripper's palm link
    pads: tuple  # the gripper's two pad links
    home: np.ndarray
    links: tuple


@dataclass(frozen=True, eq=False)
class RobotDescription:
    """The robot as the URDF and SRDF describe it (see the module docstring)."""

    urdf: URDF
    joint_order: tuple  # every joint of a configuration, in column order
    home: np.ndarray  # (J,) rad
    waist_joint: str  # the joint both arms' chains share, at the root
    arms: dict = field(default_factory=dict)  # name -> ArmGroup
    allowed: set = field(default_factory=set)  # link pairs that may touch beyond parent and child

    @classmethod
    def from_files(cls, urdf: str | Path | URDF | None = None, srdf: str | Path | None = None) -> RobotDescription:
        """Read a description (default: the shipped HiroNX) from a URDF (path or parsed) and an SRDF path."""
        urdf = urdf if isinstance(urdf, URDF) else load_urdf(urdf or asset_path(*HIRONX_URDF))
        path = srdf or asset_path(*HIRONX_SRDF)
        try:
            root = ET.parse(path).getroot()
        except (OSError, ET.ParseError) as e:
            raise URDFError(f"cannot read SRDF {path}: {e}") from e
        groups = {g.get("name"): g for g in root.findall("group")}

        def group(name: str):
            if name not in groups:
                raise URDFError(f"SRDF {path} has no group {name!r}")
            return groups[name]

        order = tuple(j.get("name") for j in group("body").findall("joint"))
        missing = [n for n in order if n not in urdf.joints]
        if missing:
            raise URDFError(f"the URDF lacks the joints {missing} of the SRDF's body group")
        state = next((s for s in root.findall("group_state") if s.get("name") == "home"), None)
        if state is None:
            raise URDFError(f"SRDF {path} has no 'home' group_state")
        values = {j.get("name"): float(j.get("value")) for j in state.findall("joint")}
        home = np.array([values.get(n, 0.0) for n in order])
        waist = group("torso").find("joint").get("name")
        arms = {}
        for arm in ARMS:
            chain = group(f"{arm}_arm").find("chain")
            base, tip = chain.get("base_link"), chain.get("tip_link")
            joints = [j for j in urdf.chain(tip, base) if j.type in ("revolute", "continuous")]
            names = tuple(j.name for j in joints)
            if len(names) != 6 or any(n not in order for n in names):
                raise URDFError(f"the {arm} arm's chain {base} -> {tip} must have 6 joints of the body group")
            hand = group(f"{arm}_hand").find("link").get("name")
            pads = tuple(link.get("name") for link in group(f"{arm}_pads").findall("link"))
            columns = np.array([order.index(n) for n in names])
            below = _links_below(urdf, urdf.joints[names[0]].child)
            arms[arm] = ArmGroup(arm, names, columns, base, tip, hand, pads, home[columns], tuple(below))
        allowed = {frozenset((e.get("link1"), e.get("link2"))) for e in root.findall("disable_collisions")}
        return cls(urdf, order, home, waist, arms, allowed)

    def arm(self, arm: str) -> ArmGroup:
        """An arm's group; raises ValueError for a name not in ``ARMS``."""
        return self.arms[check_arm(arm)]

    def columns(self, arm: str) -> np.ndarray:
        """(6,) an arm's joint columns in a configuration."""
        return self.arm(arm).columns

    def tcp_link(self, arm: str) -> str:
        return self.arm(arm).tcp_link

    @cached_property
    def arm_columns(self) -> np.ndarray:
        """(12,) both arms' joint columns, right arm first."""
        return np.concatenate([self.columns(a) for a in ARMS])

    def full(self, arm: str, q, base=None) -> np.ndarray:
        """Configurations (N, J): an arm's joints q (N, 6) (rad), the rest from base (J,) or (N, J) (default home)."""
        q = np.atleast_2d(np.asarray(q, dtype=float))
        base = self.home if base is None else np.asarray(base, dtype=float)
        if base.ndim == 2:
            out = base.copy()
        else:
            out = np.empty((len(q), len(base)))
            out[:] = base
        out[:, self.columns(arm)] = q
        return out

    def gripper(self, arm: str, urdf: URDF | None = None) -> Gripper:
        """An arm's gripper read from the robot's URDF, or from ``urdf`` (a lone hand with the same link names)."""
        g = self.arm(arm)
        return Gripper.from_urdf(urdf or self.urdf, arm, hand=g.hand, tcp=g.tcp_link, pads=g.pads)

    def part_of(self, link: str) -> str:
        """Which part of the robot a link belongs to: an arm's name, or 'body' for the rest."""
        return self._part.get(link, "body")

    @cached_property
    def _part(self) -> dict:
        return {link: a for a in ARMS for link in self.arms[a].links}


def _links_below(urdf: URDF, link: str) -> list[str]:
    """A link and every link under it in the URDF's tree, parents first."""
    out, frontier = [link], [link]
    while frontier:
        parent = frontier.pop(0)
        for j in urdf.joints.values():
            if j.parent == parent:
                out.append(j.child)
                frontier.append(j.child)
    return out
