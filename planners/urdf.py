"""A plain URDF reader: links, collision shapes and joints as dataclasses (no simulator)."""

from __future__ import annotations

import xml.etree.ElementTree as ET
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from .transforms import make_pose, rpy_matrix


class URDFError(ValueError):
    """A URDF file that cannot be read or describes an invalid robot."""


@dataclass(frozen=True)
class Shape:
    """One collision shape: kind is box/cylinder/sphere/capsule/mesh, origin in the link frame."""

    kind: str
    origin: np.ndarray  # (4, 4) pose in the link frame
    size: tuple  # box: (x, y, z); cylinder/capsule: (radius, length); sphere: (radius,)
    mesh: str | None = None


@dataclass(frozen=True)
class Link:
    name: str
    mass: float
    inertia: np.ndarray  # (3, 3) about the centre of mass
    com: np.ndarray  # (3,) in the link frame
    shapes: tuple[Shape, ...] = ()


@dataclass(frozen=True)
class Joint:
    name: str
    type: str  # revolute, prismatic, fixed, continuous
    parent: str
    child: str
    origin: np.ndarray  # (4, 4) child frame in the parent frame at zero position
    axis: np.ndarray  # (3,) unit axis in the child frame
    lower: float = -np.inf
    upper: float = np.inf
    velocity: float = np.inf
    mimic: tuple | None = None  # (joint name, multiplier, offset): this joint follows another


@dataclass(frozen=True)
class URDF:
    name: str
    links: dict[str, Link]
    joints: dict[str, Joint]
    root: str
    path: Path | None = field(default=None, compare=False)

    def chain(self, tip: str, base: str | None = None) -> list[Joint]:
        """Joints from base (the root if None) down to the link tip, root first."""
        base = base or self.root
        by_child = {j.child: j for j in self.joints.values()}
        out = []
        link = tip
        while link != base:
            if link not in by_child:
                raise URDFError(f"link {tip!r} is not below {base!r} in {self.name!r}")
            j = by_child[link]
            out.append(j)
            link = j.parent
        return out[::-1]


def _origin(el) -> np.ndarray:
    if el is None:
        return np.eye(4)
    xyz = [float(v) for v in el.get("xyz", "0 0 0").split()]
    rpy = [float(v) for v in el.get("rpy", "0 0 0").split()]
    return make_pose(rpy_matrix(rpy), xyz)


def _shape(el) -> Shape:
    origin = _origin(el.find("origin"))
    g = el.find("geometry")
    if g is None or len(g) == 0:
        raise URDFError("collision element without geometry")
    s = g[0]
    if s.tag == "box":
        return Shape("box", origin, tuple(float(v) for v in s.get("size").split()))
    if s.tag in ("cylinder", "capsule"):
        return Shape(s.tag, origin, (float(s.get("radius")), float(s.get("length"))))
    if s.tag == "sphere":
        return Shape("sphere", origin, (float(s.get("radius")),))
    if s.tag == "mesh":
        scale = tuple(float(v) for v in s.get("scale", "1 1 1").split())
        return Shape("mesh", origin, scale, s.get("filename"))
    raise URDFError(f"unsupported geometry <{s.tag}>")


def load_urdf(path: str | Path) -> URDF:
    """Read a URDF file into plain data (lengths in metres, angles in radians)."""
    path = Path(path)
    try:
        root_el = ET.parse(path).getroot()
    except (OSError, ET.ParseError) as e:
        raise URDFError(f"cannot read URDF {path}: {e}") from e
    links = {}
    for el in root_el.findall("link"):
        inertial = el.find("inertial")
        mass, com, inertia = 0.0, np.zeros(3), np.zeros((3, 3))
        if inertial is not None:
            mass = float(inertial.find("mass").get("value"))
            com = _origin(inertial.find("origin"))[:3, 3]
            i = inertial.find("inertia")
            ixx, ixy, ixz, iyy, iyz, izz = (float(i.get(k, 0)) for k in ("ixx", "ixy", "ixz", "iyy", "iyz", "izz"))
            inertia = np.array([[ixx, ixy, ixz], [ixy, iyy, iyz], [ixz, iyz, izz]])
        shapes = tuple(_shape(c) for c in el.findall("collision"))
        links[el.get("name")] = Link(el.get("name"), mass, inertia, com, shapes)
    joints = {}
    for el in root_el.findall("joint"):
        axis_el = el.find("axis")
        axis = np.array([float(v) for v in (axis_el.get("xyz") if axis_el is not None else "1 0 0").split()])
        if np.linalg.norm(axis) == 0:
            raise URDFError(f"joint {el.get('name')!r} has a zero axis")
        lim = el.find("limit")
        lower, upper, vel = -np.inf, np.inf, np.inf
        if lim is not None:
            lower = float(lim.get("lower", "-inf"))
            upper = float(lim.get("upper", "inf"))
            vel = float(lim.get("velocity", "inf"))
        mim = el.find("mimic")
        mimic = None if mim is None else (mim.get("joint"), float(mim.get("multiplier", "1")),
                                          float(mim.get("offset", "0")))
        j = Joint(el.get("name"), el.get("type"), el.find("parent").get("link"), el.find("child").get("link"),
                  _origin(el.find("origin")), axis / np.linalg.norm(axis), lower, upper, vel, mimic)
        if j.parent not in links or j.child not in links:
            raise URDFError(f"joint {j.name!r} names a missing link")
        joints[j.name] = j
    for j in joints.values():
        if j.mimic is not None and j.mimic[0] not in joints:
            raise URDFError(f"joint {j.name!r} mimics a missing joint {j.mimic[0]!r}")
    children = {j.child for j in joints.values()}
    roots = [n for n in links if n not in children]
    if len(roots) != 1:
        raise URDFError(f"{path} must have exactly one root link, found {roots}")
    return URDF(root_el.get("name"), links, joints, roots[0], path)


def load_srdf_allowed(path: str | Path) -> set[frozenset[str]]:
    """Link pairs listed as <disable_collisions> in an SRDF file."""
    try:
        root_el = ET.parse(path).getroot()
    except (OSError, ET.ParseError) as e:
        raise URDFError(f"cannot read SRDF {path}: {e}") from e
    return {frozenset((e.get("link1"), e.get("link2"))) for e in root_el.findall("disable_collisions")}
