"""The pybullet world: HiroNX, table and objects, owned by one pybullet client.

Every ``World`` connects its own client (DIRECT by default, GUI on request) and passes
its ``physicsClientId`` to every call, so several worlds live side by side in one process.
Poses are 4x4 matrices in metres; quaternions exist only inside this module.
"""

from __future__ import annotations

import math
import os
import sys
import tempfile
from collections import OrderedDict
from collections.abc import Collection, Iterable, Iterator
from dataclasses import dataclass, field
from functools import lru_cache
from pathlib import Path

import numpy as np
import pybullet as pb

from planners.cache import array_digest
from planners.gripper import Gripper
from planners.description import ARMS, check_arm
from planners.kinematics import shared_robot
from planners.resources import GRIPPER_URDF, HIRONX_URDF, TABLE_URDF, asset_path
from planners.transforms import make_pose, matrix_to_quaternion, pose_from_quaternion
from planners.urdf import load_urdf


@dataclass(frozen=True)
class Contact:
    """A contact (or penetration) between two named links of two named bodies.

    ``distance`` is pybullet's signed distance in metres (negative: penetration).
    """

    body_a: str
    link_a: str
    body_b: str
    link_b: str
    distance: float


@dataclass
class Camera:
    """A camera looking at ``target`` (world, metres) from ``distance`` m at yaw/pitch (degrees)."""

    width: int = 320
    height: int = 240
    target: tuple = (0.35, 0.0, 0.95)
    distance: float = 1.6
    yaw: float = 60.0
    pitch: float = -30.0
    fov: float = 50.0
    near: float = 0.05
    far: float = 5.0

    def __post_init__(self):
        if int(self.width) <= 0 or int(self.height) <= 0:
            raise ValueError(f"camera size must be positive, got {self.width}x{self.height}")


@dataclass
class _Body:
    uid: int
    links: dict[str, int] = field(default_factory=dict)  # link name -> pybullet link index (-1: base)
    radius: float = float("inf")  # an object's farthest collision point from its centre of mass (m)
    # link index -> its broadphase (collision group, mask), where this world knows them (else None)
    filters: dict[int, tuple[int, int]] | None = None
    names: dict[int, str] = field(init=False)  # pybullet link index -> link name (contacts name every point)

    def __post_init__(self):
        self.names = {i: n for n, i in self.links.items()}


def _inertia(mesh, mass: float):
    """Centre of mass (3,), principal axes (3, 3) as columns and moments (3,) (kg m^2) of a uniform solid."""
    com = np.asarray(mesh.center_mass, dtype=float)
    if mass <= 0 or mesh.volume <= 0:
        return com, np.eye(3), np.zeros(3)
    inertia = np.asarray(mesh.moment_inertia, dtype=float) * (mass / mesh.volume)  # about the centre of mass
    moments, axes = np.linalg.eigh(0.5 * (inertia + inertia.T))
    if np.linalg.det(axes) < 0:
        axes[:, 0] = -axes[:, 0]
    return com, axes, np.maximum(moments, 1e-12)


# OBJ texts of the meshes loaded so far, by their content's digest: every new simulation of the same
# object (a judge's, a seeded reset's) would otherwise format its vertices again (13 ms for the T tube).
_OBJ_TEXT: OrderedDict[str, str] = OrderedDict()
_OBJ_TEXT_KEPT = 64


def _obj_text(kind: str, meshes, make) -> tuple[str, str]:
    """The digest of the meshes (kind, vertices, faces, vertex colours) and ``make()``, an OBJ text of them,
    made once per process for the same digest."""
    arrays = []
    for m in meshes:
        arrays += [np.asarray(m.vertices, dtype=float), np.asarray(m.faces, dtype=np.int64)]
        visual = getattr(m, "visual", None)
        if getattr(visual, "kind", None) == "vertex":  # the one appearance an OBJ text carries
            arrays.append(np.asarray(visual.vertex_colors))
    key = array_digest(arrays, prefix=kind)
    if key not in _OBJ_TEXT:
        _OBJ_TEXT[key] = make()
        while len(_OBJ_TEXT) > _OBJ_TEXT_KEPT:
            _OBJ_TEXT.popitem(last=False)
    _OBJ_TEXT.move_to_end(key)
    return key, _OBJ_TEXT[key]


def _pieces_obj(pieces) -> str:
    """Convex pieces as one OBJ text, each piece its own object."""
    lines, base = [], 1
    for i, p in enumerate(pieces):
        lines.append(f"o piece_{i}")
        lines += [f"v {x:.9g} {y:.9g} {z:.9g}" for x, y, z in np.asarray(p.vertices)]
        lines += [f"f {a + base} {b + base} {c + base}" for a, b, c in np.asarray(p.faces)]
        base += len(p.vertices)
    return "\n".join(lines) + "\n"


# A free gripper's mount and the linkage's passive joints are stiff: they hold the hand and
# the pads' parallel motion against any grip (N and N m).
MOUNT_FORCE = 2000.0
MIMIC_FORCE = 100.0
GRIP_FORCE = 20.0  # N: the 2F-85's lowest grip force, plenty for light parts (see README)
FRICTION_SOLVER_ITERATIONS = 150


# Penetration (m) below which a reported contact is numerical noise. Objects collide with no
# collision margin: pybullet's default pads convex meshes by 1 mm, so that an object put down
# exactly on the table started inside it, was pushed up and slid by millimetres.
CONTACT_TOLERANCE = 2e-4


def display_available() -> bool:
    """Whether a GUI window can open here (on Linux: DISPLAY is set; pybullet would wait for an X server forever)."""
    return not sys.platform.startswith("linux") or bool(os.environ.get("DISPLAY"))


# Group bits that bodies other than the robot keep: pybullet's defaults for dynamic bodies (the object, free
# grippers: group 1, every bit in their mask) and for static ones (the table, a fixed base: group 2, every
# bit but 2).
_DYNAMIC, _STATIC = 1, 2
_ALL = -1
_DEFAULT_FILTER = {False: (_DYNAMIC, _ALL), True: (_STATIC, _ALL ^ _STATIC)}  # static -> (group, mask)


def _broadphase_pair(a: tuple[int, int], b: tuple[int, int]) -> bool:
    """Whether pybullet's broadphase pairs two shapes of these (group, mask) filters: either's group in the
    other's mask (its default filter mode; ``tests/test_world.py`` checks it)."""
    return bool(a[0] & b[1]) or bool(b[0] & a[1])


@lru_cache(maxsize=8)
def collision_groups(shaped: tuple, parents: tuple, allowed: frozenset) -> tuple | None:
    """A robot's self-collision filter as pybullet collision groups and masks: (link, group, mask) for each
    link with a collision shape, or None if it needs more than the 30 free group bits.

    ``shaped`` are the link indices with collision shapes (-1 the fixed base), ``parents[j]`` link j's
    parent, ``allowed`` the pairs of links (frozensets of indices) that may touch (the SRDF's). pybullet
    pairs two shapes when either's group is in the other's mask, so every mask holds the groups of the
    links it collides with, both ways alike. Links that collide with the same others (and alike among
    themselves) share a bit: the robot's 34 links make 19 such classes, where one bit per link would not
    fit. The fixed base keeps pybullet's static group, as by default, and no static bit in its mask, so
    that it pairs with no static body (the table); the other links' masks hold the static bit where they
    collide with the base, and their groups meet the static bodies' masks. Parent and child never collide
    (``URDF_USE_SELF_COLLISION_EXCLUDE_PARENT``). One pybullet call per link, where pair filters cost one
    call per allowed pair, each far dearer (``benchmarks/bench_world.py`` times the renewed worlds that
    pay them).
    """
    n = len(shaped)

    def parent(i: int) -> int | None:
        return parents[i] if i >= 0 else None

    C = np.array([[i != j and frozenset((i, j)) not in allowed and parent(i) != j and parent(j) != i
                   for j in shaped] for i in shaped], dtype=bool)
    classes: list[list[int]] = []
    for x in range(n):
        if shaped[x] < 0:
            continue  # the fixed base has the static group
        for members in classes:
            alike = all(np.array_equal(np.delete(C[x], [x, y]), np.delete(C[y], [x, y])) for y in members)
            if alike and len({bool(C[a, b]) for a in members + [x] for b in members + [x] if a != b}) <= 1:
                members.append(x)
                break
        else:
            classes.append([x])
    if len(classes) > 30:
        return None
    bit = {x: 1 << (k + 2) for k, members in enumerate(classes) for x in members}
    bit.update({x: _STATIC for x in range(n) if shaped[x] < 0})
    out = []
    for x, link in enumerate(shaped):
        mask = _DYNAMIC
        for y in np.flatnonzero(C[x]):
            mask |= bit[int(y)]
        out.append((link, bit[x], mask))
    return tuple(out)


class World:
    """A pybullet simulation of the HiroNX at its table, with optional objects.

    Use as a context manager or call ``close()``; closing twice is harmless.
    """

    def __init__(self, gui: bool = False, table: bool = True, camera: Camera | None = None,
                 time_step: float = 1.0 / 240.0, robot: bool = True):
        self.camera = camera or Camera()
        if gui and not display_available():
            # pybullet would wait for an X server forever.
            raise RuntimeError("the pybullet GUI needs a display (DISPLAY is not set); use render_mode='rgb_array'")
        self._client = pb.connect(pb.GUI if gui else pb.DIRECT)
        if self._client < 0:
            raise RuntimeError("could not connect to pybullet" + (" GUI (is there a display?)" if gui else ""))
        self._closed = False
        self.robot = shared_robot()  # the description the simulated robot is loaded from (read-only)
        self._layout = (table, time_step, robot)
        # Mesh files for the life of the connection: pybullet keeps every mesh file it has read, by name, for
        # as long, renewed worlds included, so each file is named by its content and written once.
        self._tmp = tempfile.TemporaryDirectory(prefix="regrasp_gym_")
        self._build()

    def _build(self) -> None:
        """Everything of a new world after the connection: settings, the robot and the table (``__init__``'s)."""
        table, time_step, robot = self._layout
        self._bodies: dict[str, _Body] = {}
        self._by_uid: dict[int, tuple[str, _Body]] = {}  # pybullet id -> the body's name and record
        self._skips: dict[tuple, set] = {}  # (body, its ignore pairs) -> the (uid, link index) pairs contacts skips
        # body id -> the (other body's id, its link index) pairs that set_collision keeps from colliding
        self._apart: dict[int, set[tuple[int, int]]] = {}
        # (body, arm) -> (gripper description, its joints' pybullet indices by name)
        self._hands: dict[tuple[str, str], tuple[Gripper, dict[str, int]]] = {}
        self._drive_limits: dict[tuple[str, str], dict[str, tuple[float, float]]] = {}
        self._gripper_tcp: dict[str, np.ndarray] = {}
        self._mounts: dict[str, int] = {}  # free gripper -> the constraint that holds it
        self._mimic: dict[tuple[str, str], tuple[int, np.ndarray]] = {}  # (body, arm) -> uid, (joint, source, mult, offset)
        self._constraints: dict[str, int] = {}
        self._inertial: dict[int, tuple[np.ndarray, np.ndarray]] = {}  # uid -> its inertial frame and inverse
        # (uid, uid) -> the link pairs the broadphase never pairs (None: unknown), and their closest points
        self._unpaired: dict[tuple[int, int], tuple | None] = {}
        self._fixed: dict[tuple[int, int, float], list] = {}  # (uid, uid, max_distance) -> closest points
        pb.setGravity(0, 0, -9.81, physicsClientId=self._client)
        pb.setTimeStep(time_step, physicsClientId=self._client)
        self._joint_index: dict[str, int] = {}
        self._arm_joints: dict[str, list[int]] = {}  # arm -> its six joints' pybullet indices
        if robot:
            self._load_robot()
        if table:
            tid = pb.loadURDF(str(asset_path(*TABLE_URDF)), useFixedBase=True, physicsClientId=self._client)
            self._add_body("table", _Body(tid, self._link_map(tid), filters={-1: _DEFAULT_FILTER[True]}))

    def renew(self) -> None:
        """Make this world over as it was made (robot, table, settings), on the same pybullet connection.

        pybullet's ``resetSimulation`` drops every body, constraint and setting with the whole
        dynamics world, contact caches included, and builds a new one: what follows plays as in
        a new World (``tests/test_world.py`` compares them), without a new connection's cost
        (a few to tens of milliseconds: pybullet zero-fills its buffers for every one).
        """
        self._check_open()
        pb.resetSimulation(physicsClientId=self._client)
        self._build()

    def _load_robot(self) -> None:
        base = self.robot.base_pose
        flags = pb.URDF_USE_SELF_COLLISION | pb.URDF_USE_SELF_COLLISION_EXCLUDE_PARENT
        uid = pb.loadURDF(str(asset_path(*HIRONX_URDF)), base[:3, 3].tolist(), [0, 0, 0, 1],
                          useFixedBase=True, flags=flags, physicsClientId=self._client)
        self._add_body("robot", _Body(uid, self._link_map(uid)))
        for i in range(pb.getNumJoints(uid, physicsClientId=self._client)):
            info = pb.getJointInfo(uid, i, physicsClientId=self._client)
            self._joint_index[info[1].decode()] = i
        self._arm_joints = {arm: [self._joint_index[n] for n in self.robot.description.arm(arm).joints] for arm in ARMS}
        # The same allowed pairs as the planners' collision model (SRDF), and the same grippers.
        model = self.robot
        robot = self._bodies["robot"]
        c = self._client
        joints = pb.getNumJoints(uid, physicsClientId=c)
        shaped = tuple(i for i in range(-1, joints) if pb.getCollisionShapeData(uid, i, physicsClientId=c))
        parents = tuple(pb.getJointInfo(uid, i, physicsClientId=c)[16] for i in range(joints))
        allowed = frozenset(frozenset((robot.links[a], robot.links[b])) for a, b in model.allowed)
        groups = collision_groups(shaped, parents, allowed)
        if groups is not None:
            for link, group, mask in groups:
                pb.setCollisionFilterGroupMask(uid, link, group, mask, physicsClientId=c)
            robot.filters = {link: (group, mask) for link, group, mask in groups}
        else:
            # In a fixed order: the order of the filters changes Bullet's contact order, and so the last
            # bits of a simulation (a set's order changes with Python's hash seed, process to process).
            for a, b in sorted(tuple(sorted(pair)) for pair in model.allowed):
                pb.setCollisionFilterPair(uid, uid, robot.links[a], robot.links[b], 0, physicsClientId=c)
        for arm in ARMS:
            self._link_gripper("robot", arm, model.gripper(arm))
        self.set_joint_positions(model.home, jaw=model.open_jaws)

    def _link_gripper(self, body: str, arm: str, gripper: Gripper) -> None:
        """Register a body's gripper. pybullet ignores URDF mimic tags, so each passive linkage
        joint is position-controlled, at every physics step, to follow the joint it mimics."""
        uid = self.body_id(body)
        joints = {pb.getJointInfo(uid, i, physicsClientId=self._client)[1].decode(): i
                  for i in range(pb.getNumJoints(uid, physicsClientId=self._client))}
        mimic = [(joints[j.name], joints[j.mimic[0]], j.mimic[1], j.mimic[2]) for j in gripper.joints
                 if j.type != "fixed" and j.mimic is not None]
        self._hands[(body, arm)] = (gripper, joints)
        # Each drive's effort (N m) and speed (rad/s) limits, as the URDF gives them.
        self._drive_limits[(body, arm)] = {d: pb.getJointInfo(uid, joints[d], physicsClientId=self._client)[10:12]
                                           for d in gripper.drives}
        self._mimic[(body, arm)] = (uid, np.array(mimic, dtype=float).reshape(-1, 4))

    def _follow_mimics(self) -> None:
        """Send every passive linkage joint's motor to where its driven joint puts it."""
        for uid, m in self._mimic.values():
            if not len(m):
                continue
            src = [s[0] for s in pb.getJointStates(uid, m[:, 1].astype(int).tolist(), physicsClientId=self._client)]
            target = m[:, 2] * np.array(src) + m[:, 3]
            pb.setJointMotorControlArray(uid, m[:, 0].astype(int).tolist(), pb.POSITION_CONTROL,
                                         targetPositions=target.tolist(), forces=[MIMIC_FORCE] * len(m),
                                         positionGains=[1.0] * len(m), physicsClientId=self._client)

    # -- lifecycle ---------------------------------------------------------------------
    @property
    def client(self) -> int:
        """The pybullet physicsClientId this world owns."""
        self._check_open()
        return self._client

    def close(self) -> None:
        """Disconnect the pybullet client (idempotent)."""
        if not getattr(self, "_closed", True):
            self._closed = True
            try:
                pb.disconnect(physicsClientId=self._client)
            except pb.error:
                pass
            self._tmp.cleanup()

    @property
    def closed(self) -> bool:
        return self._closed

    def __enter__(self) -> World:
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def __del__(self):
        self.close()

    def _check_open(self) -> None:
        if self._closed:
            raise RuntimeError("this World is closed")

    def _add_body(self, name: str, body: _Body) -> None:
        self._bodies[name] = body
        self._by_uid[body.uid] = (name, body)
        self._skips.clear()  # they name bodies by their ids

    def _link_map(self, uid: int) -> dict[str, int]:
        links = {pb.getBodyInfo(uid, physicsClientId=self._client)[0].decode(): -1}
        for i in range(pb.getNumJoints(uid, physicsClientId=self._client)):
            links[pb.getJointInfo(uid, i, physicsClientId=self._client)[12].decode()] = i
        return links

    # -- bodies ------------------------------------------------------------------------
    @property
    def bodies(self) -> list[str]:
        """Names of the bodies in the world ('robot', 'table', objects...)."""
        return list(self._bodies)

    def body_id(self, name: str) -> int:
        """The pybullet unique id of a named body."""
        self._check_open()
        if name not in self._bodies:
            raise KeyError(f"no body {name!r}; bodies are {self.bodies}")
        return self._bodies[name].uid

    def load_object(self, name: str, mesh, pose=None, pieces=None, mass: float = 0.1,
                    rgba=(0.9, 0.75, 0.2, 1.0), visual: bool = True) -> int:
        """Add an object from a trimesh mesh at a world pose; returns its pybullet id.

        pybullet simulates moving bodies with convex collision shapes only, so the object
        collides as ``pieces`` (a list of convex trimesh meshes in the object frame), or as
        the mesh's convex hull if no pieces are given. ``mass`` 0 makes it static. Without
        ``visual`` it is not drawn (a world that is never rendered saves writing the mesh).
        """
        self._check_open()
        if name in self._bodies:
            raise ValueError(f"a body named {name!r} exists")
        pieces = [mesh.convex_hull] if pieces is None else list(pieces)
        if not pieces:
            raise ValueError("an object needs at least one collision piece")
        # pybullet reads each object ('o') of an OBJ file as one convex hull of a compound.
        pieces_file = self._mesh_file("pieces", pieces, lambda: _pieces_obj(pieces))
        col = pb.createCollisionShape(pb.GEOM_MESH, fileName=pieces_file, physicsClientId=self._client)
        vis = -1
        if visual:
            visual_file = self._mesh_file("mesh", [mesh], lambda: mesh.export(file_type="obj"))
            vis = pb.createVisualShape(pb.GEOM_MESH, fileName=visual_file, rgbaColor=list(rgba),
                                       physicsClientId=self._client)
        # The inertial frame: the mesh's centre of mass and principal axes (uniform density).
        com, axes, moments = _inertia(mesh, mass)
        uid = pb.createMultiBody(baseMass=mass, baseCollisionShapeIndex=col, baseVisualShapeIndex=vis,
                                 baseInertialFramePosition=com.tolist(),
                                 baseInertialFrameOrientation=matrix_to_quaternion(axes).tolist(),
                                 physicsClientId=self._client)
        pb.changeDynamics(uid, -1, collisionMargin=0.0, physicsClientId=self._client)
        if mass > 0:
            pb.changeDynamics(uid, -1, localInertiaDiagonal=moments.tolist(), physicsClientId=self._client)
        radius = max(float(np.linalg.norm(np.asarray(p.vertices, dtype=float) - com, axis=1).max()) for p in pieces)
        self._add_body(name, _Body(uid, {name: -1}, radius, filters={-1: _DEFAULT_FILTER[mass <= 0]}))
        self.set_pose(name, np.eye(4) if pose is None else pose)
        return uid

    def _mesh_file(self, kind: str, meshes, make) -> str:
        """The path of an OBJ file of the meshes in this world's folder, named by their content (pybullet
        caches meshes by file name for the life of the connection: another mesh gets another name, and the
        same mesh loaded again is the one read before)."""
        key, text = _obj_text(kind, meshes, make)
        path = Path(self._tmp.name) / f"{kind}_{key[:32]}.obj"
        if not path.exists():
            path.write_text(text)
        return str(path)

    def load_gripper(self, name: str, tcp_pose=None, jaw: float | None = None) -> int:
        """Add a free gripper (the robot's right one, without the arm) with its TCP at a world pose.

        It is a free body held by a stiff constraint (its mount), so that ``move_gripper``
        can carry it, and whatever it grips, through the physics; ``jaw`` (m) defaults to open.
        """
        self._check_open()
        if name in self._bodies:
            raise ValueError(f"a body named {name!r} exists")
        path = asset_path(*GRIPPER_URDF)
        uid = pb.loadURDF(str(path), useFixedBase=False, physicsClientId=self._client)
        self._add_body(name, _Body(uid, self._link_map(uid)))
        gripper = self.robot.description.gripper("right", load_urdf(path))  # the right hand alone
        self._link_gripper(name, "right", gripper)
        self._gripper_tcp[name] = gripper.hand_to_tcp  # the URDF's root link is the hand
        com = self._inertial_frame(uid)[1]  # the hand frame in its inertial frame
        cid = pb.createConstraint(uid, -1, -1, -1, pb.JOINT_FIXED, [0, 0, 0], com[:3, 3].tolist(), [0, 0, 0],
                                  matrix_to_quaternion(com[:3, :3]).tolist(), physicsClientId=self._client)
        self._mounts[name] = cid
        self.set_gripper(name, np.eye(4) if tcp_pose is None else tcp_pose, gripper.stroke if jaw is None else jaw)
        return uid

    def set_gripper(self, name: str, tcp_pose, jaw: float) -> None:
        """Teleport a free gripper so that its TCP is at a world pose, jaw opened to a width (m)."""
        tcp_pose = np.asarray(tcp_pose, dtype=float)
        self.set_pose(name, tcp_pose @ np.linalg.inv(self._gripper_tcp[name]))
        self.move_gripper(name, tcp_pose)
        self.set_jaw("right", jaw, body=name)

    def move_gripper(self, name: str, tcp_pose) -> None:
        """Send a free gripper's mount to a TCP world pose; the physics carries it there as it steps."""
        hand = np.asarray(tcp_pose, dtype=float) @ np.linalg.inv(self._gripper_tcp[name])
        pb.changeConstraint(self._mounts[name], hand[:3, 3].tolist(), matrix_to_quaternion(hand[:3, :3]).tolist(),
                            maxForce=MOUNT_FORCE, physicsClientId=self._client)

    def close_gripper(self, name: str, force: float = GRIP_FORCE, steps: int = 240,
                      width: float | None = None) -> None:
        """Close a free gripper's fingers under a grip force limit (N), reached at jaw width ``width``
        (m; see ``grip``), for a number of time steps."""
        self.grip("right", force, body=name, width=width)
        self.step(steps)

    # -- grippers ----------------------------------------------------------------------
    def gripper(self, arm: str, body: str = "robot") -> Gripper:
        """The description of a body's gripper (the robot's right or left one, or a free gripper's 'right')."""
        if (body, arm) not in self._hands:
            raise KeyError(f"no {arm} gripper on body {body!r}")
        return self._hands[(body, arm)][0]

    def set_jaw(self, arm: str, width: float, body: str = "robot") -> None:
        """Open a gripper to a jaw width in metres (clipped to its stroke), its linkage set exactly, and hold it."""
        if not np.isfinite(width):
            raise ValueError("jaw width must be finite")
        self._reset_joints(body, self._jaw_joints(body, arm, width))
        self._drive_jaw(body, arm, width)

    def _jaw_joints(self, body: str, arm: str, width: float) -> dict[int, float]:
        """A gripper's joint indices and values (rad) at a jaw width (m)."""
        gripper, joints = self._hands[(body, arm)]
        return {joints[name]: float(v[0]) for name, v in gripper.joint_values(width).items()}

    def _reset_joints(self, body: str, values: dict[int, float]) -> None:
        """Teleport joints (index: value) of a body at rest, in one pybullet call."""
        pb.resetJointStatesMultiDof(self.body_id(body), list(values), targetValues=[[v] for v in values.values()],
                                    targetVelocities=[[0.0]] * len(values), physicsClientId=self._client)

    def _drive_jaw(self, body: str, arm: str, width: float, torque: float | None = None) -> None:
        """Position control of a gripper's driven joints towards a jaw width, up to a torque (N m) each."""
        gripper, joints = self._hands[(body, arm)]
        uid = self.body_id(body)
        a = float(gripper.angle(width))
        for d in gripper.drives:
            effort, speed = self._drive_limits[(body, arm)][d]
            pb.setJointMotorControl2(uid, joints[d], pb.POSITION_CONTROL, targetPosition=a,
                                     force=effort if torque is None else torque, maxVelocity=speed,
                                     physicsClientId=self._client)

    def grip(self, arm: str, force: float = GRIP_FORCE, body: str = "robot", width: float | None = None) -> None:
        """Close a gripper until its pads press with ``force`` (N): the driven joints' torque is
        limited to what gives that pad force through the linkage where the pads meet the object,
        at jaw width ``width`` (m; default: the current opening)."""
        gripper, _ = self._hands[(body, arm)]
        at = self.jaw_width(arm, body) if width is None else float(width)
        self._drive_jaw(body, arm, 0.0, torque=float(gripper.torque(force, at)))

    def set_friction(self, body: str, friction: float, links=None, **dynamics) -> None:
        """Coulomb friction coefficient of a body's links (all, or those named), and other
        ``changeDynamics`` settings. pybullet multiplies the coefficients of two touching
        links, so a pad of mu on a link of 1 grips with mu."""
        if not (np.isfinite(friction) and friction >= 0):
            raise ValueError(f"friction must be a non-negative number, got {friction}")
        if body not in self._bodies:
            raise KeyError(f"no body {body!r}; bodies are {self.bodies}")
        b = self._bodies[body]
        for name, index in b.links.items():
            if links is None or name in links:
                pb.changeDynamics(b.uid, index, lateralFriction=float(friction), physicsClientId=self._client,
                                  **dynamics)

    def enable_friction_grasps(self, body: str, friction: float = 0.5) -> None:
        """Let every gripper hold ``body`` by friction alone, with Coulomb coefficient ``friction``.

        The pads get the coefficient and the body 1 (pybullet multiplies them). Each pad also
        resists twisting about its contact normal as a line contact across its width does
        (uniform pressure along a line of length w: up to friction * w / 4 times the normal
        force); pybullet's few contact points would not. Friction anchors stop the contacts'
        drift, and the solver gets the iterations that static friction needs to hold: at
        pybullet's default 50, parts held well within their friction limits crept by degrees
        per second (measured on the built-in objects' grasps).
        """
        self.set_friction(body, 1.0, frictionAnchor=1)
        for (owner, _), (gripper, _) in self._hands.items():
            self.set_friction(owner, friction, list(gripper.pads), frictionAnchor=1,
                              spinningFriction=friction * gripper.pad_width / 4)
        pb.setPhysicsEngineParameter(numSolverIterations=FRICTION_SOLVER_ITERATIONS, physicsClientId=self._client)

    def jaw_width(self, arm: str, body: str = "robot") -> float:
        """A gripper's current jaw width (m): the mean of what its driven joints' angles give."""
        gripper, joints = self._hands[(body, arm)]
        uid = self.body_id(body)
        angles = [pb.getJointState(uid, joints[d], physicsClientId=self._client)[0] for d in gripper.drives]
        return float(np.mean(gripper.width_at(np.array(angles))))

    def remove(self, name: str) -> None:
        """Remove a body other than the robot."""
        if name == "robot":
            raise ValueError("the robot cannot be removed")
        cid = self._mounts.pop(name, None)
        if cid is not None:
            pb.removeConstraint(cid, physicsClientId=self._client)
        uid = self.body_id(name)
        pb.removeBody(uid, physicsClientId=self._client)
        del self._bodies[name]
        self._by_uid.pop(uid, None)
        self._skips.clear()
        self._apart = {a: {p for p in pairs if p[0] != uid} for a, pairs in self._apart.items() if a != uid}
        self._inertial.pop(uid, None)  # pybullet hands a removed body's id to the next one
        self._forget_fixed(uid)
        self._unpaired = {k: v for k, v in self._unpaired.items() if uid not in k}
        self._hands = {k: v for k, v in self._hands.items() if k[0] != name}
        self._drive_limits = {k: v for k, v in self._drive_limits.items() if k[0] != name}
        self._mimic = {k: v for k, v in self._mimic.items() if k[0] != name}
        self._gripper_tcp.pop(name, None)

    def set_pose(self, name: str, pose) -> None:
        """Teleport a body's frame to a world pose (4, 4) and stop it."""
        pose = np.asarray(pose, dtype=float)
        if pose.shape != (4, 4) or not np.isfinite(pose).all():
            raise ValueError("pose must be a finite 4x4 matrix")
        uid = self.body_id(name)
        self._place(uid, pose, self._inertial_frame(uid)[0])

    def _place(self, uid: int, pose: np.ndarray, inertial_frame: np.ndarray) -> None:
        """Teleport a body to a world pose (4, 4) of its frame, its inertial frame given in it, and stop it."""
        # pybullet places a body by its inertial frame; convert from the body frame.
        inertial = pose @ inertial_frame
        pb.resetBasePositionAndOrientation(uid, inertial[:3, 3].tolist(), matrix_to_quaternion(inertial[:3, :3]).tolist(),
                                           physicsClientId=self._client)
        self._forget_fixed(uid)
        # A reset keeps the old velocity; zero it so that runs stay deterministic.
        pb.resetBaseVelocity(uid, [0, 0, 0], [0, 0, 0], physicsClientId=self._client)

    def _forget_fixed(self, uid: int) -> None:
        """Drop the kept closest points of a body that moved (``_fixed_points``)."""
        if self._fixed:
            self._fixed = {k: v for k, v in self._fixed.items() if uid not in k[:2]}

    def velocity(self, name: str) -> tuple[np.ndarray, np.ndarray]:
        """A body's linear (m/s) and angular (rad/s) velocity, world frame."""
        v, w = pb.getBaseVelocity(self.body_id(name), physicsClientId=self._client)
        return np.array(v), np.array(w)

    def forget_contacts(self, name: str) -> None:
        """Drop the contacts pybullet keeps for a body from before it was teleported.

        Bullet keeps each touching pair's contact points between steps. After a body has
        been moved by hand (an object carried kinematically), the old points reappear at
        the next step in the wrong places and kick the body; clear them before physics resumes.
        """
        pose = self.pose(name)
        self.set_pose(name, make_pose(None, (0.0, 0.0, -100.0)))
        pb.performCollisionDetection(physicsClientId=self._client)
        self.set_pose(name, pose)

    def pose(self, name: str) -> np.ndarray:
        """World pose (4, 4) of a body's frame."""
        uid = self.body_id(name)
        pos, orn = pb.getBasePositionAndOrientation(uid, physicsClientId=self._client)
        return pose_from_quaternion(pos, orn) @ self._inertial_frame(uid)[1]

    def _inertial_frame(self, uid: int) -> tuple[np.ndarray, np.ndarray]:
        """A body's inertial frame (centre of mass, principal axes) in its own frame, and its inverse; read
        once, since pybullet fixes it when the body is made (``changeDynamics`` sets the inertia's diagonal,
        not its frame)."""
        if uid not in self._inertial:
            info = pb.getDynamicsInfo(uid, -1, physicsClientId=self._client)
            frame = pose_from_quaternion(info[3], info[4])
            inverse = np.linalg.inv(frame)
            frame.flags.writeable = inverse.flags.writeable = False
            self._inertial[uid] = frame, inverse
        return self._inertial[uid]

    # -- the robot ---------------------------------------------------------------------
    def set_joint_positions(self, q, jaw=None) -> None:
        """Teleport the robot to q (J,) in the robot's ``joint_order`` (radians) and jaw widths (2,) (m)."""
        order = self.robot.joint_order
        q = np.asarray(q, dtype=float)
        if q.shape != (len(order),) or not np.isfinite(q).all():
            raise ValueError(f"q must be a finite array of {len(order)} joint values")
        values = {self._joint_index[name]: float(v) for name, v in zip(order, q)}
        jaws = () if jaw is None else tuple(zip(ARMS, np.broadcast_to(np.asarray(jaw, dtype=float), (2,))))
        if not all(np.isfinite(w) for _, w in jaws):
            raise ValueError("jaw widths must be finite")
        for arm, w in jaws:
            values.update(self._jaw_joints("robot", arm, w))
        self._reset_joints("robot", values)
        for arm, w in jaws:
            self._drive_jaw("robot", arm, w)

    def set_arm_positions(self, arm: str, q) -> None:
        """Teleport one arm's six joints to q (6,), radians."""
        q = np.asarray(q, dtype=float)
        if q.shape != (6,) or not np.isfinite(q).all():
            raise ValueError("q must be 6 finite joint values")
        self._reset_joints("robot", dict(zip(self._arm_joints[check_arm(arm)], q.tolist())))

    def follow(self, arm: str, points, name: str | None = None, tcp_to_body=None,
               held_by: str | None = None) -> Iterator[int]:
        """Teleport one arm through joint waypoints ``points`` (N, 6), radians, one per iteration (each yields
        its index once the world is there), and the body ``name`` with them to ``tcp_to_body`` (4, 4) in the
        TCP frame of the arm that holds it (``held_by``, by default the moving one): a kinematic playback's
        motion, checked once, not at every waypoint."""
        points = np.asarray(points, dtype=float)
        if points.ndim != 2 or points.shape[1] != 6 or not np.isfinite(points).all():
            raise ValueError("points must be finite joint values (N, 6)")
        uid, joints = self.body_id("robot"), self._arm_joints[check_arm(arm)]
        if name is not None:
            tcp_to_body = np.asarray(tcp_to_body, dtype=float)
            if tcp_to_body.shape != (4, 4) or not np.isfinite(tcp_to_body).all():
                raise ValueError("tcp_to_body must be a finite 4x4 matrix")
            body = self.body_id(name)
            tcp = self._bodies["robot"].links[self.robot.tcp_link(arm if held_by is None else held_by)]
            frame = self._inertial_frame(body)[0]
        still, c = [[0.0]] * len(joints), self._client
        for k, q in enumerate(points.tolist()):
            pb.resetJointStatesMultiDof(uid, joints, targetValues=[[v] for v in q], targetVelocities=still,
                                        physicsClientId=c)
            if name is not None:
                # The reset has just worked out every link's pose: asking pybullet to again gives the same bits.
                self._place(body, self._link_frame(uid, tcp, forward=False) @ tcp_to_body, frame)
            yield k

    def drive(self, q, jaw=None, steps: int = 1, force: float = 200.0) -> None:
        """Drive the joints towards q (J,) (and jaws (2,), m; NaN: leave that gripper) by position control
        for some physics steps."""
        order = self.robot.joint_order
        q = np.asarray(q, dtype=float)
        if q.shape != (len(order),) or not np.isfinite(q).all():
            raise ValueError(f"q must be a finite array of {len(order)} joint values")
        uid = self.body_id("robot")
        if jaw is not None:
            for arm, w in zip(ARMS, np.broadcast_to(np.asarray(jaw, dtype=float), (2,))):
                if np.isfinite(w):  # NaN leaves that gripper's motors as they are (a grip, say)
                    self._drive_jaw("robot", arm, float(w))
        idx = [self._joint_index[n] for n in order]
        pb.setJointMotorControlArray(uid, idx, pb.POSITION_CONTROL, targetPositions=list(q),
                                     forces=[force] * len(idx), physicsClientId=self._client)
        self.step(steps)

    def attach(self, name: str, link: str, link_to_body) -> None:
        """Hold a body rigidly at a pose (4, 4) in a robot link's frame by a fixed constraint (physics)."""
        self.detach(name)
        robot, uid = self.body_id("robot"), self.body_id(name)
        li = self._bodies["robot"].links[link]
        d = pb.getDynamicsInfo(robot, li, physicsClientId=self._client)
        link_com = pose_from_quaternion(d[3], d[4])  # the link's inertial frame in its own frame
        # pybullet joins the two inertial frames: link_com @ parent = body_com @ child, child = identity.
        parent = np.linalg.inv(link_com) @ np.asarray(link_to_body, dtype=float) @ self._inertial_frame(uid)[0]
        cid = pb.createConstraint(robot, li, uid, -1, pb.JOINT_FIXED, [0, 0, 0], parent[:3, 3].tolist(), [0, 0, 0],
                                  matrix_to_quaternion(parent[:3, :3]).tolist(), [0, 0, 0, 1],
                                  physicsClientId=self._client)
        pb.changeConstraint(cid, maxForce=1e4, physicsClientId=self._client)
        self._constraints[name] = cid

    def detach(self, name: str) -> None:
        """Let go of a body held by ``attach`` (no error if it is not held)."""
        cid = self._constraints.pop(name, None)
        if cid is not None:
            pb.removeConstraint(cid, physicsClientId=self._client)

    def joint_positions(self) -> np.ndarray:
        """The robot's joint values (J,) in its ``joint_order``, radians."""
        uid = self.body_id("robot")
        idx = [self._joint_index[n] for n in self.robot.joint_order]
        return np.array([s[0] for s in pb.getJointStates(uid, idx, physicsClientId=self._client)])

    def link_pose(self, link: str, body: str = "robot") -> np.ndarray:
        """World pose (4, 4) of a link's URDF frame."""
        b = self._bodies.get(body)
        if b is None or link not in b.links:
            raise KeyError(f"no link {link!r} on body {body!r}")
        i = b.links[link]
        if i < 0:
            return self.pose(body)
        return self._link_frame(b.uid, i)

    def _link_frame(self, uid: int, link: int, forward: bool = True) -> np.ndarray:
        """World pose (4, 4) of a body's link frame (link >= 0), by pybullet's forward kinematics (not worked out
        again unless ``forward``)."""
        s = pb.getLinkState(uid, link, computeForwardKinematics=forward, physicsClientId=self._client)
        return pose_from_quaternion(s[4], s[5])

    def tcp_pose(self, arm: str) -> np.ndarray:
        """World pose (4, 4) of an arm's TCP (x: approach, y: closing direction)."""
        return self.link_pose(self.robot.tcp_link(arm))

    @property
    def robot_links(self) -> list[str]:
        return list(self._bodies["robot"].links)

    # -- contacts ----------------------------------------------------------------------
    def set_collision(self, body_a: str, links: Iterable[str], body_b: str, enabled: bool) -> None:
        """Keep Bullet from colliding some links of ``body_a`` with every link of ``body_b`` (``enabled`` False), or
        let it again as its collision filters say (True).

        While kept apart, Bullet's broadphase does not pair them, so a collision detection spends nothing on
        them (a hand holding an object kinematically, whose contacts with it are not asked), and ``contacts``
        leaves them out as it leaves out its ``ignore`` pairs. ``renew`` and ``remove`` forget them.
        """
        a, b = self.body_id(body_a), self.body_id(body_b)
        ba, bb = self._bodies[body_a], self._bodies[body_b]
        apart = self._apart.setdefault(a, set())
        for la in self._link_indices(body_a, links, "set_collision"):
            if enabled == ((b, la) not in apart):
                continue  # as asked already
            self._skips.clear()
            for lb in bb.names:
                # Back to what the filters decide (pybullet's pair setting overrides them either way).
                fa, fb = (None if f is None else f.get(k) for f, k in ((ba.filters, la), (bb.filters, lb)))
                pair = bool(enabled) and (fa is None or fb is None or _broadphase_pair(fa, fb))
                pb.setCollisionFilterPair(a, b, la, lb, int(pair), physicsClientId=self._client)
            (apart.discard if enabled else apart.add)((b, la))

    def _name_of(self, uid: int, link: int) -> tuple[str, str]:
        name, body = self._by_uid.get(uid, (None, None))
        if body is not None and link in body.names:
            return name, body.names[link]
        return str(uid), str(link)

    def _skip(self, body_a: str, ignore: tuple) -> set:
        """The (other body's id, link index of body_a) pairs ``contacts`` does not ask about: those of ``ignore``
        ((link, other body) names, checked once) and those ``set_collision`` keeps apart."""
        key = (body_a, ignore)
        if key not in self._skips:
            indices = self._link_indices(body_a, [link for link, _ in ignore], "ignore")
            self._skips[key] = {(self.body_id(n), la) for (_, n), la in zip(ignore, indices)} | self._apart.get(
                self._bodies[body_a].uid, set())
        return self._skips[key]

    def _link_indices(self, body: str, links, what: str) -> list[int]:
        """pybullet's indices of a body's links (names); one KeyError naming every link the body does not have
        (``what`` named them)."""
        known = self._bodies[body].links
        links = list(links)
        unknown = [link for link in links if link not in known]
        if unknown:
            raise KeyError(f"{what} names links that {body!r} does not have: it has no links {unknown}")
        return [known[link] for link in links]

    def contacts(self, body_a: str, body_b: str | None = None, max_distance: float = 0.0,
                 ignore: Collection[tuple[str, str]] = ()) -> list[Contact]:
        """Contacts of body_a with body_b (or with every body, itself included), within max_distance m.

        With ``max_distance`` 0 this lists touching and penetrating link pairs of the
        current state (no simulation step). Pairs between bodies come from pybullet's
        closest-point query, which also sees two fixed bodies; a body's contacts with
        itself (the robot's self-collisions) honour the same allowed pairs as the planners.
        ``ignore`` holds (link of body_a, other body) pairs that are not asked about (a hand
        holding the object, say).
        """
        a = self.body_id(body_a)
        if body_b is not None:
            self.body_id(body_b)  # a clear KeyError for an unknown body
        body = self._bodies[body_a]
        others = [self._bodies[body_b]] if body_b is not None else list(self._bodies.values())
        skip = self._skip(body_a, ignore if type(ignore) is tuple else tuple((link, n) for link, n in ignore))
        c = self._client
        near: dict[int, set] | None = None  # other body -> its link pairs with body_a that have contact points
        if body in others:
            pb.performCollisionDetection(physicsClientId=c)
            near = {}
            for pt in pb.getContactPoints(bodyA=a, physicsClientId=c):
                if pt[2] != a:
                    near.setdefault(pt[2], set()).add((pt[3], pt[4]))
        seen: dict = {}
        for other in others:
            b = other.uid
            if b == a:
                pts = pb.getContactPoints(bodyA=a, bodyB=a, physicsClientId=c)
            else:
                fixed = None if near is None else self._fixed_points(body, other, max_distance)
                if fixed is None:  # every pair, as pybullet asks
                    pts = [p for p in pb.getClosestPoints(a, b, max_distance, physicsClientId=c)
                           if (b, p[3]) not in skip]
                else:
                    pts = [p for la, lb in sorted(near.get(b, ())) if (b, la) not in skip
                           for p in pb.getClosestPoints(a, b, max_distance, linkIndexA=la, linkIndexB=lb,
                                                        physicsClientId=c)]
                    pts += [p for p in fixed if (b, p[3]) not in skip]
            for pt in pts:
                d = pt[8]
                if d > max_distance:
                    continue
                key = (self._name_of(pt[1], pt[3]), self._name_of(pt[2], pt[4]))
                if b == a:
                    key = tuple(sorted(key))
                seen[key] = min(d, seen.get(key, np.inf))
        return [Contact(ka[0], ka[1], kb[0], kb[1], d) for (ka, kb), d in sorted(seen.items())]

    def _fixed_points(self, body_a: _Body, body_b: _Body, max_distance: float) -> list | None:
        """Closest points within max_distance (<= 0) of the link pairs of two bodies that Bullet's broadphase
        never pairs (a fixed base and a static body: they cannot move, so the points are kept until one is
        teleported); None when the distance goes beyond touching or either body's filters are unknown.

        The broadphase pairs every two other shapes whose bounds, widened by its contact threshold, overlap,
        and a collision detection gives such a pair contact points when the shapes are nearer than that
        threshold. So just after one, closest points of the pairs with contact points and of these fixed
        pairs are what a query of every pair of links finds (``tests/test_world.py`` compares them), where
        most of the robot's 36 links are far from the table and the object."""
        if max_distance > 0:
            return None
        a, b, fa, fb = body_a.uid, body_b.uid, body_a.filters, body_b.filters
        if (a, b) not in self._unpaired:
            self._unpaired[(a, b)] = None if fa is None or fb is None else tuple(
                (la, lb) for la, ga in sorted(fa.items()) for lb, gb in sorted(fb.items())
                if not _broadphase_pair(ga, gb))
        pairs = self._unpaired[(a, b)]
        if not pairs:
            return None if pairs is None else []
        key = (a, b, max_distance)
        if key not in self._fixed:
            self._fixed[key] = [p for la, lb in pairs for p in pb.getClosestPoints(
                a, b, max_distance, linkIndexA=la, linkIndexB=lb, physicsClientId=self._client)]
        return self._fixed[key]

    def distance(self, body_a: str, body_b: str, max_distance: float = 0.05) -> float:
        """The smallest signed distance (m) between two bodies' collision shapes (negative: penetration), or
        ``max_distance`` if no pair of their links is nearer: a lower bound of the gap between them."""
        return min(self._closest(body_a, body_b, max_distance), default=float(max_distance))

    def closest_points(self, body_a: str, link_a: str, body_b: str, link_b: str,
                       max_distance: float = 0.05) -> float:
        """Signed distance (m) between two links, or +inf if farther than max_distance."""
        ba, bb = self._bodies[body_a], self._bodies[body_b]
        return min(self._closest(body_a, body_b, max_distance, ba.links[link_a], bb.links[link_b]),
                   default=float("inf"))

    def _closest(self, body_a: str, body_b: str, max_distance: float, *links: int) -> list[float]:
        """pybullet's signed distances (m) of the pairs of two bodies' shapes (of two links, if given) within
        max_distance."""
        pts = pb.getClosestPoints(self.body_id(body_a), self.body_id(body_b), max_distance, *links,
                                  physicsClientId=self._client)
        return [p[8] for p in pts]

    def step(self, n: int = 1, track: str | None = None) -> float:
        """Advance the physics by n time steps. With ``track``, an object loaded by ``load_object``: how far
        (m), at most, a point of it got from where it was when the call began, after any of the steps; else 0."""
        self._check_open()
        if track is not None:
            body = self._bodies[track]
            if not np.isfinite(body.radius):
                raise ValueError(f"{track!r} is not an object loaded by load_object")
            c0, q0 = pb.getBasePositionAndOrientation(body.uid, physicsClientId=self._client)
            minus_q0 = tuple(-x for x in q0)
        reach = 0.0
        for _ in range(int(n)):
            self._follow_mimics()
            pb.stepSimulation(physicsClientId=self._client)
            if track is not None:
                c, q = pb.getBasePositionAndOrientation(body.uid, physicsClientId=self._client)
                # A point r from the centre of mass turned by theta moves 2 r sin(theta / 2) <= 2 r |q - q0|
                # (q0's sign the nearer), the centre's own shift aside.
                turn = min(math.dist(q, q0), math.dist(q, minus_q0))
                reach = max(reach, math.dist(c, c0) + 2.0 * body.radius * turn)
        return reach

    # -- rendering ---------------------------------------------------------------------
    def render(self, camera: Camera | None = None) -> np.ndarray:
        """An RGB image (height, width, 3) uint8 from the camera, by the CPU TinyRenderer."""
        self._check_open()
        c = camera or self.camera
        view = pb.computeViewMatrixFromYawPitchRoll(list(c.target), c.distance, c.yaw, c.pitch, 0.0, 2,
                                                    physicsClientId=self._client)
        proj = pb.computeProjectionMatrixFOV(c.fov, c.width / c.height, c.near, c.far, physicsClientId=self._client)
        _, _, rgba, _, _ = pb.getCameraImage(int(c.width), int(c.height), view, proj, renderer=pb.ER_TINY_RENDERER,
                                             physicsClientId=self._client)
        return np.asarray(rgba, dtype=np.uint8).reshape(int(c.height), int(c.width), 4)[..., :3].copy()
