"""Collision checking of the HiroNX, the table and objects, batched over configurations.

Shapes come from the same URDF that pybullet loads. Each check runs in three stages:
world-axis bounding boxes of every shape pair over every configuration (numpy), an exact
oriented-box separating-axis test for box pairs (numpy, batched), and python-fcl for every
other pair (cylinders, meshes, the object's convex pieces). ``narrow_phase="fcl"`` sends all
pairs to FCL instead; the tests use it to check the numpy box test against FCL. The first two
stages also run compiled (``planners/collision_kernels.py``, when numba is installed), the
same comparisons on the same values: see ``CollisionModel.FAST_PATH_ROWS``.
"""

from __future__ import annotations

import logging
import math
from dataclasses import dataclass, field
from functools import cached_property, lru_cache

import fcl
import numpy as np

from .cache import cached, library_versions, pieces_digest
from .description import ARMS, check_arm
from .kinematics import RobotModel
from .resources import TABLE_URDF, asset_path
from .urdf import Shape, load_urdf


@dataclass(frozen=True)
class ShapeSet:
    """Collision shapes as arrays: owner, kind, bounding box and pose in the owner frame.

    Every shape is described by a box: the shape itself for kind 'box', its oriented
    bounding box for kind 'fcl' (whose exact test is FCL's, on ``geometry`` expressed in
    that box's frame).
    """

    link: np.ndarray  # (S,) owner name per shape (a link, 'table' or an obstacle name)
    kind: np.ndarray  # (S,) 'box' or 'fcl'
    half: np.ndarray  # (S, 3) half extents of the (bounding) box, metres
    origin: np.ndarray  # (S, 4, 4) the box's pose in its owner's frame
    geometry: list = field(default_factory=list)  # (S,) fcl geometry per shape


@dataclass(frozen=True)
class CollisionResult:
    """Per-configuration verdicts (N,) and, if asked for, the colliding name pairs."""

    collides: np.ndarray
    pairs: list | None = None  # per configuration: sorted list of (name, name) pairs


@dataclass(frozen=True)
class _Pairs:
    """The shape pairs to test, grouped by body so that the broad phase can skip far bodies whole.

    Shapes belong to contiguous groups (a robot shape alone, or all the pieces of one
    object); ``ia``/``ib`` are the pairs sorted by group pair, and group pair k holds the
    pairs ``offsets[k]:offsets[k + 1]`` between groups ``ga[k]`` and ``gb[k]``.
    """

    shapes: ShapeSet
    ia: np.ndarray
    ib: np.ndarray
    starts: np.ndarray  # (G,) first shape of each group
    ga: np.ndarray
    gb: np.ndarray
    offsets: np.ndarray  # (K + 1,)

    @cached_property
    def kernel_args(self) -> tuple:
        """half, box, starts, ga, gb, offsets, ia, ib as ``collision_kernels.candidates`` takes them
        (contiguous, of one dtype each, so that numba compiles one specialisation)."""
        c = np.ascontiguousarray
        i = np.int64
        return (c(self.shapes.half, dtype=float), c(self.shapes.kind == "box", dtype=bool), c(self.starts, dtype=i),
                c(self.ga, dtype=i), c(self.gb, dtype=i), c(self.offsets, dtype=i), c(self.ia, dtype=i),
                c(self.ib, dtype=i))


GROUP_MIN = 8  # a body of at least this many shapes is tested as a whole first


def _body_groups(start: int, count: int) -> list[int]:
    """The group starts of a body's shapes start..start+count-1: one group, or one per shape if few."""
    return [start] if count >= GROUP_MIN else list(range(start, start + count))


def _group_pairs(shapes: ShapeSet, ia, ib, starts) -> _Pairs:
    """Pairs of shapes sorted and indexed by the pair of groups (bodies) they join."""
    ia, ib, starts = np.asarray(ia, dtype=int), np.asarray(ib, dtype=int), np.asarray(starts, dtype=int)
    group = np.searchsorted(starts, np.arange(len(shapes.link)), side="right") - 1
    key = group[ia] * len(starts) + group[ib]
    order = np.argsort(key, kind="stable")
    keys, first = np.unique(key[order], return_index=True)
    return _Pairs(shapes, ia[order], ib[order], starts, keys // len(starts), keys % len(starts),
                  np.append(first, len(order)))


def _fcl_geometry(shape: Shape):
    if shape.kind == "box":
        return fcl.Box(*shape.size)
    if shape.kind == "cylinder":
        return fcl.Cylinder(*shape.size)
    if shape.kind == "capsule":
        return fcl.Capsule(*shape.size)
    if shape.kind == "sphere":
        return fcl.Sphere(*shape.size)
    raise ValueError(f"unsupported collision shape {shape.kind!r}")


def _half_extents(shape: Shape) -> np.ndarray:
    """Half extents of a URDF primitive's bounding box in its own frame (axis along z)."""
    if shape.kind == "box":
        return 0.5 * np.array(shape.size, dtype=float)
    if shape.kind in ("cylinder", "capsule"):
        r, length = shape.size
        return np.array([r, r, length / 2 + (r if shape.kind == "capsule" else 0.0)])
    return np.full(3, float(shape.size[0]))


def convex_geometry(vertices, faces):
    """An fcl.Convex of a convex triangle mesh (vertices (V, 3) metres, faces (F, 3))."""
    v = np.asarray(vertices, dtype=float)
    f = np.asarray(faces, dtype=np.int64)
    flat = np.concatenate([np.full((len(f), 1), 3), f], axis=1).ravel()
    return fcl.Convex(v, len(f), flat)


def _mesh_shapes(owner: str, pieces) -> ShapeSet:
    """A ShapeSet of mesh pieces (trimesh objects or (vertices, faces)), each centred on its box."""
    meshes = []
    for piece in pieces:
        v, f = (piece.vertices, piece.faces) if hasattr(piece, "vertices") else piece
        v, f = np.asarray(v, dtype=float), np.asarray(f)
        if v.ndim != 2 or v.shape[1] != 3 or len(v) < 4 or not np.isfinite(v).all():
            raise ValueError(f"obstacle {owner!r}: vertices must be a finite (V >= 4, 3) array")
        if f.ndim != 2 or f.shape[1] != 3 or len(f) < 4 or f.min() < 0 or f.max() >= len(v):
            raise ValueError(f"obstacle {owner!r}: faces must be an (F >= 4, 3) array of vertex indices")
        meshes.append((v, f.astype(np.int64)))
    if not meshes:
        raise ValueError(f"obstacle {owner!r} has no pieces")
    boxes = _piece_boxes(meshes)
    entries = []
    for (v, f), frame, half, convex in zip(meshes, boxes["frame"], boxes["half"], boxes["convex"]):
        local = (v - frame[:3, 3]) @ frame[:3, :3]
        if convex:
            geom = convex_geometry(local, f)
        else:
            geom = fcl.BVHModel()
            geom.beginModel(len(v), len(f))
            geom.addSubModel(local, f)
            geom.endModel()
        entries.append((owner, "fcl", half, frame, geom))
    return _shape_set(entries)


def _piece_boxes(meshes: list[tuple[np.ndarray, np.ndarray]]) -> dict:
    """Each piece's oriented bounding box, its frame (P, 4, 4) and half extents (P, 3) in metres in the pieces'
    frame, and whether the piece is convex (P,): trimesh's, worked out once per set of pieces and kept in the
    disk cache (a T tube's 80 pieces took 0.5 s, in every process that built a collision model)."""
    import trimesh

    def compute() -> dict:
        frames, halves, convex = [], [], []
        for v, f in meshes:
            mesh = trimesh.Trimesh(v, f, process=False)
            # The piece's oriented bounding box frames it: tight boxes keep the cheap tests sharp.
            box = mesh.bounding_box_oriented.primitive
            frames.append(np.asarray(box.transform, dtype=float))
            halves.append(0.5 * np.asarray(box.extents, dtype=float))
            convex.append(bool(mesh.is_convex))
        return {"frame": np.array(frames), "half": np.array(halves), "convex": np.array(convex)}

    # trimesh's algorithm makes the boxes and scipy's qhull the hulls under them: other versions may frame them
    # otherwise.
    return cached("piece_boxes", pieces_digest(meshes), library_versions(), compute)[0]


def _shape_set(entries) -> ShapeSet:
    """ShapeSet from (owner, kind, half, origin, geometry) tuples."""
    if not entries:
        return ShapeSet(np.array([], dtype=object), np.array([], dtype=object), np.zeros((0, 3)),
                        np.zeros((0, 4, 4)), [])
    link, kind, half, origin, geom = zip(*entries)
    return ShapeSet(np.array(link, dtype=object), np.array(kind, dtype=object), np.array(half),
                    np.array(origin), list(geom))


def _concat(sets: list[ShapeSet]) -> ShapeSet:
    """One ShapeSet holding the shapes of several, in order."""
    return ShapeSet(np.concatenate([s.link for s in sets]), np.concatenate([s.kind for s in sets]),
                    np.concatenate([s.half for s in sets]), np.concatenate([s.origin for s in sets]),
                    [g for s in sets for g in s.geometry])


def _grown(S: ShapeSet, margin: float, count: int) -> ShapeSet:
    """The shapes with the first ``count`` boxes grown by margin metres on every side."""
    if margin < 0 or not np.isfinite(margin):
        raise ValueError(f"margin must be a non-negative distance, got {margin}")
    if margin == 0:
        return S
    grow = (np.arange(len(S.link)) < count) & (S.kind == "box")
    half = S.half + margin * grow[:, None]
    geometry = [fcl.Box(*(2 * h)) if g else geom for h, g, geom in zip(half, grow, S.geometry)]
    return ShapeSet(S.link, S.kind, half, S.origin, geometry)


def _urdf_entries(urdf, links=None) -> list:
    out = []
    for name, link in urdf.links.items():
        if links is not None and name not in links:
            continue
        for s in link.shapes:
            out.append((name, "box" if s.kind == "box" else "fcl", _half_extents(s), s.origin, _fcl_geometry(s)))
    return out


@lru_cache(maxsize=1)
def compiled_kernels():
    """The compiled collision kernels (``planners.collision_kernels``: the broad phase and box tests), or None
    when numba is missing.

    Imported on first use, not with this module: numba's import costs a few tenths of a
    second that a process which never checks a collision should not pay.
    """
    try:
        from . import collision_kernels
    except ImportError:
        logging.getLogger(__name__).info("numba is not installed: collision checks run on the numpy path only")
        return None
    return collision_kernels


def _mounted_numpy(links: np.ndarray, slot: np.ndarray, origin: np.ndarray, fixed: np.ndarray) -> np.ndarray:
    """``collision_kernels.shape_poses`` in numpy: world poses (N, M + F, 4, 4) of the M shapes at ``origin``
    (M, 4, 4) in link slots ``slot`` of ``links`` (L, N, 4, 4), then the F ``fixed`` ones (F, 4, 4)."""
    poses = np.ascontiguousarray(links[slot].transpose(1, 0, 2, 3)) @ origin[None]
    if len(fixed):
        poses = np.concatenate([poses, np.broadcast_to(fixed[None], (len(poses),) + fixed.shape)], axis=1)
    return poses


_NEXT = np.array([1, 2, 0])
_PREV = np.array([2, 0, 1])


def obb_overlap(cA, RA, hA, cB, RB, hB, chunk: int = 8192) -> np.ndarray:
    """Whether oriented boxes overlap (M,), by the separating-axis test over all 15 axes.

    Centres (M, 3) and rotations (M, 3, 3) in a common frame, half extents (M, 3), metres.
    Boxes that only touch count as overlapping.
    """
    if len(cA) > chunk:  # in pieces that stay in cache
        return np.concatenate([obb_overlap(cA[s:s + chunk], RA[s:s + chunk], hA[s:s + chunk], cB[s:s + chunk],
                                           RB[s:s + chunk], hB[s:s + chunk], chunk)
                               for s in range(0, len(cA), chunk)])
    # Batch-last layout: every product below runs over contiguous rows of M, and the sums
    # run over the first axis, which numpy does fastest.
    RA, RB = np.ascontiguousarray(RA.transpose(1, 2, 0)), np.ascontiguousarray(RB.transpose(1, 2, 0))
    a, b, d = np.ascontiguousarray(hA.T), np.ascontiguousarray(hB.T), np.ascontiguousarray((cB - cA).T)
    R = (RA[:, :, None] * RB[:, None, :]).sum(0)  # [i, j] = A_i . B_j
    t = (RA * d[:, None]).sum(0)  # the centre offset in A's frame
    absR = np.abs(R) + 1e-12  # the epsilon keeps near-parallel edge axes from false separations
    sep = (np.abs(t) > a + (absR * b[None]).sum(1)).any(0)  # A's face normals
    sep |= (np.abs((R * t[:, None]).sum(0)) > (absR * a[:, None]).sum(0) + b).any(0)  # B's
    # Edge-edge axes A_i x B_j, all nine at once ([i, j, m]).
    i1, i2 = _NEXT, _PREV
    t, a, b = t[:, None], a[:, None], b[None]
    lhs = np.abs(t[i2] * R[i1] - t[i1] * R[i2])
    rhs = a[i1] * absR[i2] + a[i2] * absR[i1] + b[:, i1] * absR[:, i2] + b[:, i2] * absR[:, i1]
    sep |= (lhs > rhs).reshape(9, -1).any(0)
    return ~sep


class CollisionModel:
    """Robot self-collision, arm vs arm, robot vs table and robot vs objects, batched.

    Configurations are (N, J) arrays in the robot's ``joint_order`` (radians) with optional jaw widths
    (N, 2) (right, left; metres). Obstacles (an object mesh as convex pieces) are added by
    name with a world pose and can be moved or removed.
    """

    # Checks of at most this many configurations run the broad phase and the box test compiled
    # (planners/collision_kernels.py), with the same verdicts and pairs; FCL's narrow phase for
    # the other pairs stays in Python, and numpy is the fallback without numba. The compiled test
    # is ahead at every batch size measured, 3-5x from 2,048 to 32,768 configurations
    # (``python benchmarks/bench_fast_path.py``, README), so it takes them all.
    # 0 turns the compiled path off (tests compare the two).
    FAST_PATH_ROWS = math.inf

    def __init__(self, robot: RobotModel | None = None, table: bool = True, narrow_phase: str = "auto"):
        if narrow_phase not in ("auto", "fcl"):
            raise ValueError("narrow_phase must be 'auto' or 'fcl'")
        self.robot = robot or RobotModel()
        self.narrow_phase = narrow_phase
        urdf = self.robot.urdf
        self.robot_shapes = _shape_set(_urdf_entries(urdf))
        self.table_shapes = _shape_set(_urdf_entries(load_urdf(asset_path(*TABLE_URDF))) if table else [])
        allowed = {frozenset((j.parent, j.child)) for j in urdf.joints.values()}
        allowed |= self.robot.allowed
        self.allowed = allowed
        self.groups = {name: self.robot.description.part_of(name) for name in urdf.links}
        S = len(self.robot_shapes.link)
        ia, ib = np.triu_indices(S, 1)
        la, lb = self.robot_shapes.link[ia], self.robot_shapes.link[ib]
        keep = np.array([a != b and frozenset((a, b)) not in allowed for a, b in zip(la, lb)], bool)
        self._self_pairs = (ia[keep], ib[keep])
        # Group starts of the robot's shapes for the broad phase: one group per gripper (its
        # shapes are contiguous in the URDF and often far from everything), else one per shape.
        links = self.robot_shapes.link
        first = {int(np.flatnonzero(np.isin(links, self.robot.gripper(a).links))[0]) for a in ARMS}
        inside = set(np.flatnonzero(np.isin(links, [k for a in ARMS for k in self.robot.gripper(a).links])))
        self._robot_groups = [i for i in range(S) if i in first or i not in inside]
        self._obstacles: dict[str, tuple[ShapeSet, np.ndarray]] = {}
        self._attached: dict[str, tuple[ShapeSet, str, np.ndarray]] = {}
        # Shape pairs per kind of check and layout of held objects. Holding changes every primitive,
        # so layouts are kept side by side rather than the cache cleared at each attach; the shape
        # sets named by id in the keys are kept alive beside them, so that no id is reused.
        self._pair_cache: dict = {}
        self._pair_shapes: dict[int, ShapeSet] = {}
        # The static shapes' world poses per (table, obstacle names), and the shapes hanging from links
        # (slots, poses in their links): kept until an obstacle moves or a hand takes or lets go.
        self._fixed: dict[tuple, np.ndarray] = {}
        self._mount: tuple[np.ndarray, np.ndarray] | None = None

    # -- obstacles ---------------------------------------------------------------------
    def add_obstacle(self, name: str, pieces, pose=None) -> None:
        """Add (or replace) an obstacle made of mesh pieces at a world pose (4, 4).

        ``pieces`` is a list of meshes in the obstacle's frame, metres: trimesh.Trimesh
        objects or (vertices (V, 3), faces (F, 3)) pairs. Convex pieces collide as solids;
        a non-convex piece collides by its surface (FCL's triangle-mesh test), so give a
        concave object as its convex parts when solid behaviour matters.
        """
        if name in ("table",) or name in self.robot.urdf.links:
            raise ValueError(f"obstacle name {name!r} is taken")
        self._obstacles[name] = (_mesh_shapes(name, pieces), np.eye(4))
        self._clear_pairs()
        self._fixed.clear()
        self.set_obstacle_pose(name, np.eye(4) if pose is None else pose)

    def attach(self, name: str, pieces, link: str, link_to_object) -> None:
        """Attach an object (convex pieces in its frame) rigidly to a robot link at a pose (4, 4).

        It then moves with the link in every check. It may touch the links of the gripper
        that holds it (when attached to a TCP or hand), and nothing else. ``pieces`` may be
        the name of an obstacle, whose shapes are then reused (they take a while to build).
        """
        if link not in self.robot.urdf.links:
            raise ValueError(f"no robot link {link!r}")
        if name in self._obstacles or name in self.robot.urdf.links or name == "table":
            raise ValueError(f"name {name!r} is taken")
        T = np.array(link_to_object, dtype=float)  # a copy: the poses worked out from it are kept
        if T.shape != (4, 4) or not np.isfinite(T).all():
            raise ValueError("link_to_object must be a finite 4x4 matrix")
        shapes = self._obstacles[pieces][0] if isinstance(pieces, str) else _mesh_shapes(name, pieces)
        self._attached[name] = (shapes, link, T)
        self._mount = None

    def detach(self, name: str) -> None:
        """Let go of an attached object (no error if absent)."""
        self._attached.pop(name, None)
        self._mount = None

    @property
    def attached(self) -> list[str]:
        return list(self._attached)

    def attachments(self) -> list[tuple[ShapeSet, str, np.ndarray]]:
        """Each attached object's shapes (in its frame), the link holding it and its pose (4, 4) in that link."""
        return list(self._attached.values())

    def set_obstacle_pose(self, name: str, pose) -> None:
        """Move an obstacle to a world pose (4, 4)."""
        pose = np.array(pose, dtype=float)  # a copy: the poses worked out from it are kept
        if pose.shape != (4, 4) or not np.isfinite(pose).all():
            raise ValueError("obstacle pose must be a finite 4x4 matrix")
        shapes, old = self._obstacles[name]
        self._obstacles[name] = (shapes, pose)
        if not np.array_equal(old, pose):  # only the static poses with this obstacle among them have moved
            self._fixed = {key: v for key, v in self._fixed.items() if name not in key[1]}

    def remove_obstacle(self, name: str) -> None:
        """Remove an obstacle (no error if absent)."""
        self._obstacles.pop(name, None)
        self._clear_pairs()
        self._fixed.clear()

    @property
    def obstacles(self) -> list[str]:
        return list(self._obstacles)

    # -- queries -----------------------------------------------------------------------
    def shape_poses(self, q, jaw=None) -> np.ndarray:
        """World poses (N, S, 4, 4) of every robot collision shape."""
        return self._mounted_poses(self.robot.link_pose_array(q, jaw), self._shape_slot,
                                   np.ascontiguousarray(self.robot_shapes.origin, dtype=float), np.zeros((0, 4, 4)))[0]

    @cached_property
    def _link_slot(self) -> dict[str, int]:
        """Each link's slot in ``RobotModel.link_pose_array``."""
        return {name: i for i, name in enumerate(self.robot.link_names)}

    @cached_property
    def _shape_slot(self) -> np.ndarray:
        """(S,) the slot of each robot shape's link in ``RobotModel.link_pose_array``."""
        return np.array([self._link_slot[name] for name in self.robot_shapes.link], dtype=np.int64)

    def _mounted_poses(self, links: np.ndarray, slot: np.ndarray, origin: np.ndarray,
                       fixed: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """World poses (N, M + F, 4, 4): M shapes at ``origin`` (M, 4, 4) in link slots ``slot`` (M,) of ``links``
        (L, N, 4, 4), then F ``fixed`` (F, 4, 4) ones, the same in every configuration; and (M + F,) which
        shapes' poses may differ between configurations (the compiled path tells; numpy's says all)."""
        if links.shape[1] <= self.FAST_PATH_ROWS and self._shape_kernel is not None:
            return self._shape_kernel.shape_poses(links, slot, origin, fixed)
        poses = _mounted_numpy(links, slot, origin, fixed)
        return poses, np.ones(poses.shape[1], bool)

    @cached_property
    def _shape_kernel(self):
        """``collision_kernels`` for ``shape_poses``, or None: without numba, or where its poses are not
        bit-identical to the numpy path's at random configurations (a BLAS that rounds otherwise)."""
        kernels = compiled_kernels()
        if kernels is None:
            return None
        rng = np.random.default_rng(0)
        robot = self.robot
        links = robot.link_pose_array(rng.uniform(robot.lower, robot.upper, (64, len(robot.lower))),
                                      rng.uniform(0.0, robot.open_jaws.max(), (64, 2)))
        args = (links, self._shape_slot, np.ascontiguousarray(self.robot_shapes.origin, dtype=float),
                np.ascontiguousarray(self.table_shapes.origin, dtype=float))
        if not np.array_equal(kernels.shape_poses(*args)[0], _mounted_numpy(*args)):
            logging.getLogger(__name__).warning("compiled shape poses differ from numpy's here: using numpy only")
            return None
        return kernels

    def check(self, q, jaw=None, *, self_collision: bool = True, table: bool = True,
              obstacles: bool | list[str] = True, return_pairs: bool = False, margin: float = 0.0,
              moving: str | None = None) -> CollisionResult:
        """Which configurations (N, 15) collide: self (incl. arm vs arm), table, obstacles.

        ``margin`` (m) grows the robot's boxes on every side, to demand a clearance.
        ``moving`` ('right' or 'left') says that only that arm's joints differ between the
        configurations and a state already checked: then only the pairs with a shape of that
        arm (or of an object it holds) are tested, since the others cannot have changed.
        """
        if moving is not None:
            check_arm(moving)
        q = np.asarray(q, dtype=float)
        single = q.ndim == 1
        q2 = q[None] if single else q
        names = self.obstacles if obstacles is True else (list(obstacles) if obstacles else [])
        pairs = self._pairs(self_collision, table, tuple(names), moving)
        if margin:
            key = ("grown", self_collision, table, tuple(names), margin, moving, self._layout())
            if key not in self._pair_cache:
                grown = _grown(pairs.shapes, margin, len(self.robot_shapes.link))
                self._pair_cache[key] = _Pairs(grown, *(getattr(pairs, f) for f in
                                                        ("ia", "ib", "starts", "ga", "gb", "offsets")))
            pairs = self._pair_cache[key]
        shapes = pairs.shapes
        links = self.robot.link_pose_array(q2, jaw)
        n = len(q2)
        # The robot's shapes and the held objects' hang from links; static shapes have one pose
        # for every configuration.
        poses, vary = self._mounted_poses(links, *self._hanging(), self._static_poses(table, tuple(names)))
        cfg, a, b = self._test(poses, pairs, first_only=not return_pairs, vary=vary)
        collides = np.zeros(n, bool)
        collides[cfg] = True
        out_pairs = None
        if return_pairs:
            pairs = [set() for _ in range(n)]
            for c, x, y in zip(cfg, shapes.link[a], shapes.link[b]):
                pairs[c].add(tuple(sorted((x, y))))
            out_pairs = [sorted(p) for p in pairs]
        if single:
            return CollisionResult(collides[:1], out_pairs[:1] if return_pairs else None)
        return CollisionResult(collides, out_pairs)

    def _hanging(self) -> tuple[np.ndarray, np.ndarray]:
        """The shapes that hang from links, the robot's then each held object's: their link slots (M,) in
        ``RobotModel.link_pose_array`` and their poses (M, 4, 4) in those links."""
        if self._mount is None:
            slot, origin = self._shape_slot, self.robot_shapes.origin
            held = list(self._attached.values())
            if held:
                slot = np.concatenate([slot] + [np.full(len(s.link), self._link_slot[link], dtype=np.int64)
                                                for s, link, _ in held])
                origin = np.concatenate([origin] + [T @ s.origin for s, _, T in held])
            self._mount = (slot, np.ascontiguousarray(origin, dtype=float))
        return self._mount

    def _static_poses(self, table: bool, names: tuple) -> np.ndarray:
        """World poses (F, 4, 4) of the static shapes, the table's (if ``table``) then the named obstacles'."""
        key = (table, names)
        if key not in self._fixed:
            static = ([(self.table_shapes, np.eye(4))] if table and len(self.table_shapes.link) else [])
            static += [self._obstacles[name] for name in names]
            self._fixed[key] = (np.ascontiguousarray(np.concatenate([pose @ s.origin for s, pose in static]))
                                if static else np.zeros((0, 4, 4)))
        return self._fixed[key]

    def _pairs(self, self_collision: bool, table: bool, names: tuple, moving: str | None = None) -> _Pairs:
        """All shapes (robot, then held objects, the table and the named obstacles) and the pairs to test
        (with ``moving``, only those with a shape that moves with that arm)."""
        key = (self_collision, table, names, moving, self._layout())
        if key not in self._pair_cache:
            if len(self._pair_cache) > 256:  # objects attached from ever new pieces
                self._clear_pairs()
            held = list(self._attached.values())
            self._pair_shapes.update((id(sh), sh) for sh, _, _ in held)
            static = ([self.table_shapes] if table and len(self.table_shapes.link) else [])
            static += [self._obstacles[name][0] for name in names]
            shapes = _concat([self.robot_shapes] + [s for s, _, _ in held] + static)
            S = len(self.robot_shapes.link)
            # Each robot shape is a group of its own, but for each gripper's shapes, which form one
            # group; so is each shape of a body of few shapes (the table), where testing the body
            # first would cost more than it saves. A body of many shapes (an object's convex
            # pieces) is one group.
            starts = list(self._robot_groups)
            ia, ib = (list(self._self_pairs[0]), list(self._self_pairs[1])) if self_collision else ([], [])
            start = S
            for s, link, _ in held:  # a held object against the robot, but the hand holding it
                grip = self._holding_links(link)
                mine = np.arange(start, start + len(s.link))
                robot = np.flatnonzero(~np.isin(self.robot_shapes.link, list(grip)))
                ia += list(np.repeat(robot, len(mine)))
                ib += list(np.tile(mine, len(robot)))
                starts += _body_groups(start, len(s.link))
                start += len(s.link)
            M = start  # robot and held objects, against every static shape
            for s in static:
                O = len(s.link)
                ia += list(np.repeat(np.arange(M), O))
                ib += list(start + np.tile(np.arange(O), M))
                starts += _body_groups(start, O)
                start += O
            if moving is not None:
                owner = list(self.robot_shapes.link) + [link for s, link, _ in held for _ in s.link]
                moves = np.zeros(len(shapes.link), bool)
                moves[:M] = [self.groups[o] == moving for o in owner]
                ia, ib = np.asarray(ia, dtype=int), np.asarray(ib, dtype=int)
                keep = moves[ia] | moves[ib]
                ia, ib = ia[keep], ib[keep]
            self._pair_cache[key] = _group_pairs(shapes, ia, ib, starts)
        return self._pair_cache[key]

    def _layout(self) -> tuple:
        """What of the held objects the shape pairs depend on: each one's name, link and shape set."""
        return tuple((name, link, id(shapes)) for name, (shapes, link, _) in self._attached.items())

    def _clear_pairs(self) -> None:
        self._pair_cache.clear()
        self._pair_shapes.clear()

    def _holding_links(self, link: str) -> set[str]:
        """The links a held object may touch: the gripper of the arm it hangs from."""
        for arm in ARMS:
            grip = set(self.robot.gripper(arm).links)
            if link in grip:
                return grip
        return {link}

    def collides(self, q, jaw=None, **kw) -> np.ndarray:
        """Boolean (N,) verdicts of ``check``."""
        return self.check(q, jaw, **kw).collides

    def _test(self, P: np.ndarray, pairs: _Pairs, first_only: bool = False, vary: np.ndarray | None = None):
        """Colliding (config, shape a, shape b) triples among shape pairs over all configurations.

        P (N, S, 4, 4) holds every shape's world pose in every configuration. With
        ``first_only`` a configuration's FCL tests stop at its first hit (enough for a verdict).
        ``vary`` (S,) may say which shapes' poses differ between configurations (default: all);
        the compiled broad phase then tests the others' pairs once.
        """
        S = pairs.shapes
        kernels = compiled_kernels() if P.shape[0] <= self.FAST_PATH_ROWS else None
        if kernels is not None:
            # Few configurations: the broad phase and the box test below pay numpy's overhead per
            # operation, so the same comparisons on the same values run compiled instead.
            found = kernels.candidates(np.ascontiguousarray(P, dtype=float), *pairs.kernel_args,
                                       bool(first_only and self.narrow_phase == "auto"),
                                       np.ones(P.shape[1], bool) if vary is None else vary)
            cfg, a, b = found[:, 0], found[:, 1], found[:, 2]
            if not len(found):  # most checks: nothing near anything
                return cfg, a, b
            return self._narrow(P, S, cfg, a, b, np.ones(len(cfg), bool), first_only)
        # World-axis bounding boxes of every shape's box, (3, S, N) with the batch last, and
        # of every group: two bodies whose boxes are apart in a configuration skip all their
        # shape pairs there (an object of 80 convex pieces is mostly far from most links).
        A = np.abs(P[..., :3, :3])
        c = np.ascontiguousarray(P[..., :3, 3].transpose(2, 1, 0))
        e = np.stack([(A[..., i, 0] * S.half[:, 0] + A[..., i, 1] * S.half[:, 1] + A[..., i, 2] * S.half[:, 2]).T
                      for i in range(3)])
        lo, hi = c - e, c + e
        if len(pairs.starts) < len(S.link):
            glo, ghi = np.minimum.reduceat(lo, pairs.starts, axis=1), np.maximum.reduceat(hi, pairs.starts, axis=1)
        else:
            glo, ghi = lo, hi
        near = None
        for i in range(3):  # axis by axis, gathering along the first axis: cheap
            lo_i, hi_i = glo[i], ghi[i]
            ok = (lo_i[pairs.ga] <= hi_i[pairs.gb]) & (lo_i[pairs.gb] <= hi_i[pairs.ga])
            near = ok if near is None else near & ok
        gp, cfg = np.nonzero(near)  # (group pair, configuration), K x N
        counts = pairs.offsets[gp + 1] - pairs.offsets[gp]
        # A pair of single shapes is settled by its groups' test; larger groups go shape by shape.
        one = counts == 1
        many = np.flatnonzero(~one)
        n = counts[many]
        k = np.repeat(pairs.offsets[gp[many]] - (np.cumsum(n) - n), n) + np.arange(n.sum())
        cm = np.repeat(cfg[many], n)
        am, bm = pairs.ia[k], pairs.ib[k]
        keep = ((lo[:, am, cm] <= hi[:, bm, cm]) & (lo[:, bm, cm] <= hi[:, am, cm])).all(0)
        k1 = pairs.offsets[gp[one]]
        cfg = np.concatenate([cfg[one], cm[keep]])
        a, b = np.concatenate([pairs.ia[k1], am[keep]]), np.concatenate([pairs.ib[k1], bm[keep]])
        # The exact box test settles box pairs, and prunes the others before FCL.
        hit = obb_overlap(P[cfg, a, :3, 3], P[cfg, a, :3, :3], S.half[a], P[cfg, b, :3, 3], P[cfg, b, :3, :3], S.half[b])
        return self._narrow(P, S, cfg, a, b, hit, first_only)

    def _narrow(self, P: np.ndarray, S: ShapeSet, cfg, a, b, hit, first_only: bool):
        """The colliding triples among the candidates (cfg, a, b) whose boxes overlap (``hit``): box
        pairs are settled, the others go to FCL (with ``first_only``, not in a configuration that
        collides already)."""
        if self.narrow_phase == "auto":
            exact = (S.kind[a] == "box") & (S.kind[b] == "box")
        else:
            exact = np.zeros(len(cfg), bool)
        req = fcl.CollisionRequest()
        settled = np.zeros(P.shape[0], bool)
        if first_only:
            settled[cfg[hit & exact]] = True
        for i in np.flatnonzero(hit & ~exact):
            ci, x, y = cfg[i], a[i], b[i]
            if settled[ci]:
                hit[i] = False
                continue
            oa = fcl.CollisionObject(S.geometry[x], fcl.Transform(P[ci, x, :3, :3], P[ci, x, :3, 3]))
            ob = fcl.CollisionObject(S.geometry[y], fcl.Transform(P[ci, y, :3, :3], P[ci, y, :3, 3]))
            hit[i] = fcl.collide(oa, ob, req, fcl.CollisionResult()) > 0
            settled[ci] = first_only and hit[i]
        return cfg[hit], a[hit], b[hit]

    def gripper_collides(self, tcp_poses, jaw, obstacle: str, arm: str = "right",
                         return_pairs: bool = False, margin: float = 0.0):
        """Whether a free-floating gripper at TCP poses (N, 4, 4) with jaw widths (N,) (m) hits an obstacle.

        The palm and the fingers' linkage are the URDF's own box shapes of that arm's gripper
        (the rest of the robot is left out), grown by ``margin`` metres on every side so
        that a clearance can be demanded. Returns (N,) booleans, and the colliding link
        names per pose if asked.
        """
        T = np.asarray(tcp_poses, dtype=float)
        single = T.ndim == 2
        T = T[None] if single else T
        if T.shape[1:] != (4, 4) or not np.isfinite(T).all():
            raise ValueError(f"tcp_poses must be finite (N, 4, 4) poses, got shape {np.shape(tcp_poses)}")
        n = len(T)
        width = np.broadcast_to(np.asarray(jaw, dtype=float), (n,))
        if not np.isfinite(width).all():
            raise ValueError("jaw widths contain NaN or infinite values")
        if obstacle not in self._obstacles:
            raise KeyError(f"no obstacle {obstacle!r}; obstacles are {self.obstacles}")
        idx, local = self.gripper_shapes(arm, width)
        grip = self.robot_shapes
        hand = _grown(ShapeSet(grip.link[idx], grip.kind[idx], grip.half[idx], grip.origin[idx],
                               [grip.geometry[i] for i in idx]), margin, len(idx))
        obs, pose = self._obstacles[obstacle]
        shapes = _concat([hand, obs])
        fixed = pose @ obs.origin
        poses = np.concatenate([T[:, None] @ local, np.broadcast_to(fixed[None], (n,) + fixed.shape)], axis=1)
        G, O = len(idx), len(obs.link)
        pairs = _group_pairs(shapes, np.repeat(np.arange(G), O), G + np.tile(np.arange(O), G),
                             [0] + _body_groups(G, O))
        cfg, a, b = self._test(poses, pairs, first_only=not return_pairs)
        out = np.zeros(n, bool)
        out[cfg] = True
        if return_pairs:
            names = [sorted({shapes.link[x] for c, x in zip(cfg, a) if c == i}) for i in range(n)]
            return (out[0], names[0]) if single else (out, names)
        return out[0] if single else out

    def gripper_shapes(self, arm: str, jaw) -> tuple[np.ndarray, np.ndarray]:
        """The gripper's shape indices (K,) and their poses (N, K, 4, 4) in the TCP frame at jaw widths (N,) (m)."""
        gripper = self.robot.gripper(arm)
        key = ("gripper", arm)
        if key not in self._pair_cache:
            self._pair_cache[key] = np.flatnonzero(np.isin(self.robot_shapes.link, gripper.links))
        return self._pair_cache[key], gripper.box_poses(jaw)
