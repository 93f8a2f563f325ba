"""The pybullet world: HiroNX, table and objects, owned by one pybullet client.

Every ``World`` connects its own client (DIRECT by default, GUI on request) and passes
its ``physicsClientId`` to every call, so several worlds live side by side in one process.
Poses are 4x4 matrices in metres; quaternions exist only inside this module.
"""

from __future__ import annotations

import tempfile
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pybullet as pb

from planners.kinematics import ARMS, HOME, JOINT_ORDER, default_base_pose, gripper_joints, tcp_link
from planners.resources import HIRONX_SRDF, HIRONX_URDF, TABLE_URDF, asset_path
from planners.transforms import make_pose, matrix_to_quaternion, quaternion_to_matrix
from planners.urdf import load_srdf_allowed, load_urdf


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


class World:
    """A pybullet simulation of the HiroNX at its table, with optional objects.

    Use as a context manager or call ``close()``; closing twice is harmless.
    """

    def __init__(self, gui: bool = False, table: bool = True, camera: Camera | None = None,
                 time_step: float = 1.0 / 240.0):
        self.camera = camera or Camera()
        self._client = pb.connect(pb.GUI if gui else pb.DIRECT)
        if self._client < 0:
            raise RuntimeError("could not connect to pybullet" + (" GUI (is there a display?)" if gui else ""))
        self._closed = False
        self._tmp = tempfile.TemporaryDirectory(prefix="regrasp_gym_")
        self._bodies: dict[str, _Body] = {}
        pb.setGravity(0, 0, -9.81, physicsClientId=self._client)
        pb.setTimeStep(time_step, physicsClientId=self._client)
        base = default_base_pose()
        flags = pb.URDF_USE_SELF_COLLISION | pb.URDF_USE_SELF_COLLISION_EXCLUDE_PARENT
        uid = pb.loadURDF(str(asset_path(*HIRONX_URDF)), base[:3, 3].tolist(), [0, 0, 0, 1],
                          useFixedBase=True, flags=flags, physicsClientId=self._client)
        self._bodies["robot"] = _Body(uid, self._link_map(uid))
        self._joint_index = {}
        for i in range(pb.getNumJoints(uid, physicsClientId=self._client)):
            info = pb.getJointInfo(uid, i, physicsClientId=self._client)
            self._joint_index[info[1].decode()] = i
        # The same allowed pairs as the planners' collision model (SRDF).
        robot = self._bodies["robot"]
        for pair in load_srdf_allowed(asset_path(*HIRONX_SRDF)):
            a, b = sorted(pair)
            pb.setCollisionFilterPair(uid, uid, robot.links[a], robot.links[b], 0, physicsClientId=self._client)
        if table:
            tid = pb.loadURDF(str(asset_path(*TABLE_URDF)), useFixedBase=True, physicsClientId=self._client)
            self._bodies["table"] = _Body(tid, self._link_map(tid))
        self.set_joint_positions(HOME)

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
                    rgba=(0.9, 0.75, 0.2, 1.0)) -> int:
        """Add an object from a trimesh mesh at a world pose; returns its pybullet id.

        pybullet simulates moving bodies with convex collision shapes only, so the object
        collides as ``pieces`` (a list of convex trimesh meshes in the object frame), or as
        the mesh's convex hull if no pieces are given. ``mass`` 0 makes it static.
        """
        self._check_open()
        if name in self._bodies:
            raise ValueError(f"a body named {name!r} exists")
        pieces = [mesh.convex_hull] if pieces is None else list(pieces)
        if not pieces:
            raise ValueError("an object needs at least one collision piece")
        visual_file = Path(self._tmp.name) / f"{name}_visual.obj"
        mesh.export(visual_file)
        col_ids = []
        for i, piece in enumerate(pieces):
            col_ids.append(pb.createCollisionShape(pb.GEOM_MESH, vertices=np.asarray(piece.vertices).tolist(),
                                                   physicsClientId=self._client))
        vis = pb.createVisualShape(pb.GEOM_MESH, fileName=str(visual_file), rgbaColor=list(rgba),
                                   physicsClientId=self._client)
        if len(col_ids) == 1:
            col = col_ids[0]
        else:
            col = pb.createCollisionShapeArray([pb.GEOM_MESH] * len(pieces),
                                               vertices=[np.asarray(p.vertices).tolist() for p in pieces],
                                               physicsClientId=self._client)
        uid = pb.createMultiBody(baseMass=mass, baseCollisionShapeIndex=col, baseVisualShapeIndex=vis,
                                 physicsClientId=self._client)
        self._bodies[name] = _Body(uid, {name: -1})
        self.set_pose(name, np.eye(4) if pose is None else pose)
        return uid

    def remove(self, name: str) -> None:
        """Remove a body other than the robot."""
        if name == "robot":
            raise ValueError("the robot cannot be removed")
        pb.removeBody(self.body_id(name), physicsClientId=self._client)
        del self._bodies[name]

    def set_pose(self, name: str, pose) -> None:
        """Teleport a body's frame to a world pose (4, 4) and stop it."""
        pose = np.asarray(pose, dtype=float)
        if pose.shape != (4, 4) or not np.all(np.isfinite(pose)):
            raise ValueError("pose must be a finite 4x4 matrix")
        uid = self.body_id(name)
        # pybullet places a body by its centre of mass; convert from the body frame.
        com = np.array(pb.getDynamicsInfo(uid, -1, physicsClientId=self._client)[3])
        com_pose = pose @ make_pose(None, com)
        pb.resetBasePositionAndOrientation(uid, com_pose[:3, 3].tolist(), matrix_to_quaternion(pose[:3, :3]).tolist(),
                                           physicsClientId=self._client)
        # A reset keeps the old velocity; zero it so that runs stay deterministic.
        pb.resetBaseVelocity(uid, [0, 0, 0], [0, 0, 0], physicsClientId=self._client)

    def pose(self, name: str) -> np.ndarray:
        """World pose (4, 4) of a body's frame."""
        uid = self.body_id(name)
        pos, orn = pb.getBasePositionAndOrientation(uid, physicsClientId=self._client)
        com = np.array(pb.getDynamicsInfo(uid, -1, physicsClientId=self._client)[3])
        T = make_pose(quaternion_to_matrix(orn), pos)
        return T @ make_pose(None, -com)

    # -- the robot ---------------------------------------------------------------------
    def set_joint_positions(self, q, jaw=None) -> None:
        """Teleport the robot to q (15,) in JOINT_ORDER (radians) and jaw widths (2,) (m)."""
        q = np.asarray(q, dtype=float)
        if q.shape != (len(JOINT_ORDER),) or not np.all(np.isfinite(q)):
            raise ValueError(f"q must be a finite array of {len(JOINT_ORDER)} joint values")
        uid = self.body_id("robot")
        for name, v in zip(JOINT_ORDER, q):
            pb.resetJointState(uid, self._joint_index[name], float(v), 0.0, physicsClientId=self._client)
        if jaw is not None:
            for arm, w in zip(ARMS, np.broadcast_to(np.asarray(jaw, dtype=float), (2,))):
                self.set_jaw(arm, w)

    def set_jaw(self, arm: str, width: float) -> None:
        """Open one gripper to a jaw width in metres (clipped to the stroke)."""
        uid = self.body_id("robot")
        if not np.isfinite(width):
            raise ValueError("jaw width must be finite")
        for j in gripper_joints(arm):
            info = pb.getJointInfo(uid, self._joint_index[j], physicsClientId=self._client)
            v = float(np.clip(width / 2, info[8], info[9]))
            pb.resetJointState(uid, self._joint_index[j], v, 0.0, physicsClientId=self._client)

    def joint_positions(self) -> np.ndarray:
        """The robot's 15 joint values in JOINT_ORDER, radians."""
        uid = self.body_id("robot")
        idx = [self._joint_index[n] for n in JOINT_ORDER]
        return np.array([s[0] for s in pb.getJointStates(uid, idx, physicsClientId=self._client)])

    def link_pose(self, link: str, body: str = "robot") -> np.ndarray:
        """World pose (4, 4) of a link's URDF frame."""
        b = self._bodies.get(body)
        if b is None or link not in b.links:
            raise KeyError(f"no link {link!r} on body {body!r}")
        i = b.links[link]
        if i < 0:
            return self.pose(body) if body != "robot" else self._base_frame()
        s = pb.getLinkState(b.uid, i, computeForwardKinematics=True, physicsClientId=self._client)
        return make_pose(quaternion_to_matrix(s[5]), s[4])

    def _base_frame(self) -> np.ndarray:
        return self.pose("robot")

    def tcp_pose(self, arm: str) -> np.ndarray:
        """World pose (4, 4) of an arm's TCP (x: approach, y: closing direction)."""
        return self.link_pose(tcp_link(arm))

    @property
    def robot_links(self) -> list[str]:
        return list(self._bodies["robot"].links)

    # -- contacts ----------------------------------------------------------------------
    def _name_of(self, uid: int, link: int) -> tuple[str, str]:
        for name, b in self._bodies.items():
            if b.uid == uid:
                for ln, li in b.links.items():
                    if li == link:
                        return name, ln
        return str(uid), str(link)

    def contacts(self, body_a: str, body_b: str | None = None, max_distance: float = 0.0,
                 detect: bool = True) -> list[Contact]:
        """Contacts of body_a with body_b (or with everything), within max_distance metres.

        With ``max_distance`` 0 this lists touching and penetrating pairs, from pybullet's
        collision detection run on the current state (no simulation step). Robot
        self-contacts honour the same allowed pairs as the planners.
        """
        self._check_open()
        if detect:
            pb.performCollisionDetection(physicsClientId=self._client)
        a = self.body_id(body_a)
        if body_b is None:
            pts = pb.getContactPoints(bodyA=a, physicsClientId=self._client)
        else:
            pts = pb.getContactPoints(bodyA=a, bodyB=self.body_id(body_b), physicsClientId=self._client)
        seen = {}
        for pt in pts:
            d = pt[8]
            if d > max_distance:
                continue
            ka = self._name_of(pt[1], pt[3])
            kb = self._name_of(pt[2], pt[4])
            key = (ka, kb)
            if key not in seen or d < seen[key]:
                seen[key] = d
        return [Contact(ka[0], ka[1], kb[0], kb[1], d) for (ka, kb), d in sorted(seen.items())]

    def closest_points(self, body_a: str, link_a: str, body_b: str, link_b: str,
                       max_distance: float = 0.05) -> float:
        """Signed distance (m) between two links, or +inf if farther than max_distance."""
        ba, bb = self._bodies[body_a], self._bodies[body_b]
        pts = pb.getClosestPoints(ba.uid, bb.uid, max_distance, ba.links[link_a], bb.links[link_b],
                                  physicsClientId=self._client)
        return min((p[8] for p in pts), default=float("inf"))

    def step(self, n: int = 1) -> None:
        """Advance the physics by n time steps."""
        self._check_open()
        for _ in range(int(n)):
            pb.stepSimulation(physicsClientId=self._client)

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
