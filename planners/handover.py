"""Hand-over configurations (paper IV-B2): where the hands meet, and how the object is held there.

1. **Position.** A grid on the vertical plane midway between the arms (world y = 0) in
   front of the robot; at each grid point, approach directions pointing at it and
   rotations of the hand about each. An arm *approaches* a rotation when IK reaches it
   with manipulability sqrt(det(J J^T)) above a threshold; a point's approachability is
   how many (arm, rotation) pairs approach it. The hand-over position is the grid point
   of highest approachability (the published code hard-coded one instead).
2. **Rotations.** The object's orientations at the hand-over are evenly spread over SO(3):
   the directions of an icosphere for the object's z axis, times spins about it.
3. **Per object** (cached on disk, they do not depend on the task): at each rotation, the
   grasps each arm reaches (IK of the grasp and its retreat on one branch, no crossing
   arms, free of self and table collisions); and the hand-hand matrix: which pairs of a
   right-hand grasp and a left-hand grasp put the two grippers into each other.
"""

from __future__ import annotations

import hashlib
import os
from dataclasses import asdict, dataclass
from functools import cached_property, lru_cache

import numpy as np
import trimesh

from .cache import cached
from .collision import CollisionModel, compiled_kernels, obb_overlap
from .gripper import Gripper
from .description import ARMS
from .kinematics import RobotModel, shared_robot
from .progress import ticking
from .reachability import reach_grasps
from .transforms import make_pose, rotation_angle

# The hand's approach axis (TCP x) along a rotation's z axis: the hand frame is R @ HAND_AXES.
HAND_AXES = np.array([[0.0, 0.0, -1.0], [0.0, 1.0, 0.0], [1.0, 0.0, 0.0]])


@lru_cache(maxsize=8)
def sphere_directions(subdivisions: int = 1) -> np.ndarray:
    """Unit vectors (D, 3) at the vertices of an icosphere (12, 42, 162, ... of them)."""
    v = np.asarray(trimesh.creation.icosphere(subdivisions=subdivisions).vertices, dtype=float)
    return v / np.linalg.norm(v, axis=1, keepdims=True)


def spun_frames(directions: np.ndarray, spins: int) -> np.ndarray:
    """Rotations (D * spins, 3, 3) whose z axis is each direction, turned by 2 pi k / spins about it."""
    d = np.asarray(directions, dtype=float)
    helper = np.where(np.abs(d[:, :1]) < 0.9, [[1.0, 0, 0]], [[0, 1.0, 0]])
    y = np.cross(d, helper)
    y /= np.linalg.norm(y, axis=1, keepdims=True)
    x = np.cross(y, d)
    base = np.stack([x, y, d], axis=2)  # (D, 3, 3), columns x, y, z
    a = 2 * np.pi * np.arange(spins) / spins
    c, s = np.cos(a), np.sin(a)
    spin = np.zeros((spins, 3, 3))
    spin[:, 0, 0], spin[:, 0, 1], spin[:, 1, 0], spin[:, 1, 1], spin[:, 2, 2] = c, -s, s, c, 1.0
    return (base[:, None] @ spin[None]).reshape(-1, 3, 3)


def handover_rotations(subdivisions: int = 1, spins: int = 8) -> tuple[np.ndarray, np.ndarray]:
    """Object rotations (N, 3, 3) evenly over SO(3), and the direction group (N,) of each.

    42 directions x 8 spins = 336 by default, as the published code (the paper reports 352).
    """
    d = sphere_directions(subdivisions)
    return spun_frames(d, spins), np.repeat(np.arange(len(d)), spins)


@dataclass(frozen=True)
class HandoverParams:
    """Hand-over search parameters: metres (world frame), radians."""

    x_range: tuple = (0.25, 0.55)  # grid along x on the plane y = 0
    z_range: tuple = (1.05, 1.45)  # grid along z (the table top is at 0.915)
    grid_step: float = 0.05
    map_subdivisions: int = 1  # approach directions at each grid point: icosphere vertices
    map_spins: int = 8  # hand rotations about each approach direction
    min_manipulability: float = 0.01  # an IK solution approaches only above this
    subdivisions: int = 1  # the object's rotations at the hand-over: icosphere directions ...
    spins: int = 8  # ... times spins about each
    retreat: float = 0.06  # retreat of the hands along their approach axes, metres
    max_branch_jump: float = 0.8  # largest joint change between a grasp and its retreat IK
    hand_margin: float = 0.002  # the two grippers must stay this far apart (their boxes grow by it)
    position: tuple | None = None  # a fixed hand-over position instead of the grid's best


@dataclass(frozen=True)
class HandoverMap:
    """Manipulability and approachability over the grid (world frame, metres)."""

    points: np.ndarray  # (P, 3) grid points
    shape: tuple  # (nx, nz): points are x-major
    manipulability: np.ndarray  # (P, 2, R): per arm (right, left) and hand rotation; 0 where IK fails
    threshold: float

    @property
    def approachable(self) -> np.ndarray:
        """(P, 2, R) whether each arm approaches each hand rotation at each point."""
        return self.manipulability > self.threshold

    @property
    def approachability(self) -> np.ndarray:
        """(P,) the number of (arm, rotation) pairs that approach each grid point."""
        return self.approachable.sum(axis=(1, 2))

    @property
    def best(self) -> int:
        """The index of the grid point of highest approachability. Raises ValueError when no point is
        approached at all (a threshold above every manipulability), where any choice would be arbitrary."""
        count = self.approachability
        if not count.any():
            raise ValueError(f"no grid point is approached by any (arm, rotation) pair with a manipulability "
                             f"above {self.threshold:g} (the largest is {self.manipulability.max():.3g}): "
                             "lower the threshold")
        return int(np.argmax(count))

    @property
    def position(self) -> np.ndarray:
        """The hand-over position: the grid point of highest approachability."""
        return self.points[self.best]


def grid_points(params: HandoverParams) -> tuple[np.ndarray, tuple]:
    """The grid (P, 3) on the plane y = 0, x-major, and its shape (nx, nz)."""
    xs = np.arange(params.x_range[0], params.x_range[1] + 1e-9, params.grid_step)
    zs = np.arange(params.z_range[0], params.z_range[1] + 1e-9, params.grid_step)
    X, Z = np.meshgrid(xs, zs, indexing="ij")
    return np.stack([X.ravel(), np.zeros(X.size), Z.ravel()], axis=1), (len(xs), len(zs))


def hand_rotations(params: HandoverParams) -> np.ndarray:
    """Hand rotations (R, 3, 3) of the map: approach axes along the directions, spun about them."""
    return spun_frames(sphere_directions(params.map_subdivisions), params.map_spins) @ HAND_AXES


def point_manipulability(robot: RobotModel, points: np.ndarray, params: HandoverParams) -> np.ndarray:
    """(P, 2, R) manipulability of each arm with the TCP at each point in each hand rotation; 0 where IK fails.

    The IK uses only the seed table (no random seeds), so each target's answer does not
    depend on what else is in the batch.
    """
    rot = hand_rotations(params)
    T = np.tile(np.eye(4), (len(points), len(rot), 1, 1))
    T[:, :, :3, :3] = rot[None]
    T[:, :, :3, 3] = points[:, None]
    T = T.reshape(-1, 4, 4)
    out = np.zeros((len(points), 2, len(rot)))
    for a, arm in enumerate(ARMS):
        kin = robot.arm(arm)
        ik = kin.ik(T, seeds_per_round=(1, 6))
        m = np.where(ik.success, kin.manipulability(ik.q), 0.0)
        out[:, a] = m.reshape(len(points), len(rot))
    return out


def handover_map(robot: RobotModel | None = None, params: HandoverParams | None = None) -> HandoverMap:
    """The manipulability/approachability map over the grid, cached on disk."""
    robot = robot or shared_robot()
    params = params or HandoverParams()
    points, shape = grid_points(params)
    keep = ("x_range", "z_range", "grid_step", "map_subdivisions", "map_spins")
    def compute() -> dict:
        with ticking(f"hand-over map ({len(points)} grid points; cached once done)"):
            return {"manipulability": point_manipulability(robot, points, params)}

    arrays, _ = cached("handover_map", robot.digest, {k: asdict(params)[k] for k in keep}, compute)
    return HandoverMap(points, shape, arrays["manipulability"], params.min_manipulability)


def handover_position(robot: RobotModel | None = None, params: HandoverParams | None = None) -> np.ndarray:
    """The hand-over position (3,), world frame: the fixed one if given, else the map's best."""
    params = params or HandoverParams()
    if params.position is not None:
        return np.asarray(params.position, dtype=float)
    return handover_map(robot, params).position


# -- hand-hand ------------------------------------------------------------------------------
def gripper_boxes(gripper: Gripper, tcp_poses: np.ndarray, jaw: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """A gripper's boxes at TCP poses (G, 4, 4) and jaw widths (G,) (m): their poses (G, K, 4, 4), in the frame
    of ``tcp_poses``, and half sizes (K, 3)."""
    return tcp_poses[:, None] @ gripper.box_poses(jaw), gripper.box_halves


def hand_hand_matrix(robot: RobotModel, grasp_poses: np.ndarray, jaw: np.ndarray,
                     margin: float = 0.002, rows=None) -> tuple[np.ndarray, np.ndarray]:
    """(G, G) booleans, object frame: [i, j] when the right hand at grasp i and the left at grasp j collide.

    Both jaws open at ``jaw`` (G,) (m). Returns the matrix with every box grown by
    ``margin`` (what planning uses: the hands keep that clearance) and the one of the real
    shapes. Bounding spheres of the whole hands, then of each box pair, prune the pairs;
    the rest go through the exact box test (compiled, ``collision_kernels.hand_pairs``; in
    numpy batches without numba). ``rows`` (indices of right-hand grasps) computes only those
    rows, (R, G).
    """
    G = len(grasp_poses)
    rows = np.arange(G) if rows is None else np.asarray(rows, dtype=int)
    grown, exact = np.zeros((len(rows), G), bool), np.zeros((len(rows), G), bool)
    if not G or not len(rows):
        return grown, exact
    Pi, hi = gripper_boxes(robot.gripper("right"), grasp_poses[rows], jaw[rows])
    Pj, hj = gripper_boxes(robot.gripper("left"), grasp_poses, jaw)
    (ci, Ri), (cj, Rj) = (Pi[..., :3, 3], Pi[..., :3, :3]), (Pj[..., :3, 3], Pj[..., :3, :3])
    K = ci.shape[1]
    radius = [np.linalg.norm(h + margin, axis=1) for h in (hi, hj)]  # (K,) per arm, of the grown boxes
    # Whole hands: a sphere about each hand's mean box centre holding all its (grown) boxes.
    mi, mj = ci.mean(axis=1), cj.mean(axis=1)
    ri = (np.linalg.norm(ci - mi[:, None], axis=-1) + radius[0]).max(axis=1)
    rj = (np.linalg.norm(cj - mj[:, None], axis=-1) + radius[1]).max(axis=1)
    near_i, near_j = np.nonzero(np.linalg.norm(mi[:, None] - mj[None], axis=-1) <= ri[:, None] + rj[None])
    kernels = compiled_kernels()
    if kernels is not None:
        # The same tests pair by pair, compiled: the loop below pays numpy's overhead per box pair.
        c = np.ascontiguousarray
        return kernels.hand_pairs(c(Pi), c(Pj), c(hi), c(hj), c(hi + margin), c(hj + margin), c(radius[0]),
                                  c(radius[1]), near_i, near_j, float(margin))
    for a in range(K):
        for b in range(K):
            d = np.linalg.norm(ci[near_i, a] - cj[near_j, b], axis=-1)
            sel = (d <= radius[0][a] + radius[1][b]) & ~exact[near_i, near_j]
            i, j = near_i[sel], near_j[sel]
            if not len(i):
                continue
            args = (ci[i, a], Ri[i, a], cj[j, b], Rj[j, b])
            hit = obb_overlap(args[0], args[1], np.broadcast_to(hi[a] + margin, (len(i), 3)),
                              args[2], args[3], np.broadcast_to(hj[b] + margin, (len(i), 3)))
            grown[i[hit], j[hit]] = True
            if margin > 0 and hit.any():
                k = np.flatnonzero(hit)
                real = obb_overlap(args[0][k], args[1][k], np.broadcast_to(hi[a], (len(k), 3)),
                                   args[2][k], args[3][k], np.broadcast_to(hj[b], (len(k), 3)))
                exact[i[k[real]], j[k[real]]] = True
            elif margin == 0:
                exact[i[hit], j[hit]] = True
    return grown, exact


# -- per object -------------------------------------------------------------------------------
@dataclass(frozen=True)
class HandoverSet:
    """An object's hand-over configurations: its rotations at one position and what each arm reaches.

    The reachable (rotation, arm, grasp) triples are flat arrays, with the arm's joints
    (rad) at the grasp and at its retreat (``approach`` back along the approach axis).
    """

    position: np.ndarray  # (3,) world
    rotations: np.ndarray  # (N, 3, 3) the object's world rotation at each configuration
    direction: np.ndarray  # (N,) direction group of each rotation, for the round-robin
    rotation: np.ndarray  # (M,) which configuration
    arm: np.ndarray  # (M,) 0 right, 1 left
    grasp: np.ndarray  # (M,) grasp index
    q: np.ndarray  # (M, 6)
    q_pre: np.ndarray  # (M, 6)
    hand_hand: np.ndarray  # (G, G) right grasp i vs left grasp j collide, with the hands' clearance
    hand_hand_exact: np.ndarray  # (G, G) the same for the real shapes, no clearance
    loaded: bool = False

    def pose(self, k: int) -> np.ndarray:
        """World pose (4, 4) of the object at configuration k."""
        return make_pose(self.rotations[k], self.position)

    def reach_table(self, n_grasps: int) -> np.ndarray:
        """(2, configurations, n_grasps) bool: which grasps each arm (0 right, 1 left) reaches at each
        configuration."""
        out = np.zeros((2, len(self.rotations), n_grasps), bool)
        out[self.arm, self.rotation, self.grasp] = True
        return out

    def reachable(self, k: int, arm: str) -> np.ndarray:
        """Indices into the flat arrays of configuration k's grasps for an arm (ascending)."""
        a = ARMS.index(arm)
        if not 0 <= k < len(self.rotations):
            return np.zeros(0, dtype=np.intp)
        order, starts = self._groups
        return order[starts[2 * k + a]: starts[2 * k + a + 1]].copy()

    @cached_property
    def _groups(self) -> tuple[np.ndarray, np.ndarray]:
        """The flat rows grouped by (configuration, arm): a stable order of them (so ascending within a group)
        and where each group starts in it. Masks over every row cost a hand-over site 0.3 ms."""
        key = self.rotation.astype(np.int64) * 2 + self.arm
        order = np.argsort(key, kind="stable")
        return order, np.searchsorted(key[order], np.arange(2 * len(self.rotations) + 1))

    def collide(self, grasps_a: np.ndarray, arm_a: str, grasps_b: np.ndarray, grown: bool = True) -> np.ndarray:
        """(A, B) whether arm_a's hand at grasps_a and the other hand at grasps_b collide.

        ``grown`` with the hands' clearance (what planning uses), else the real shapes touching.
        """
        M = self.hand_hand if grown else self.hand_hand_exact
        M = M if arm_a == "right" else M.T
        return M[np.ix_(grasps_a, grasps_b)]

    def overlap(self, grasps_a, grasps_b, grown: bool = True) -> float:
        """Share of (a, b) grasp pairs whose hands collide, either hand holding a: the paper's "overlap";
        1 where either set is empty (no pair can hand over). ``grown`` as in ``collide``."""
        a, b = np.asarray(grasps_a, int), np.asarray(grasps_b, int)
        if not len(a) or not len(b):
            return 1.0
        return float(0.5 * (self.collide(a, "right", b, grown).mean() + self.collide(a, "left", b, grown).mean()))

    def order(self, goal_rotation: np.ndarray) -> np.ndarray:
        """Configurations by angular distance to a goal rotation, visited round-robin over directions.

        Each direction group is sorted by distance; the groups take turns, the group with the
        nearest configuration first (the paper's loop over the second discretization level).
        """
        dist = rotation_angle(self.rotations, np.broadcast_to(goal_rotation, self.rotations.shape))
        groups = [np.flatnonzero(self.direction == g) for g in np.unique(self.direction)]
        groups = [g[np.argsort(dist[g], kind="stable")] for g in groups]
        groups.sort(key=lambda g: dist[g[0]])
        width = max(len(g) for g in groups)
        return np.array([g[r] for r in range(width) for g in groups if r < len(g)], dtype=int)


def handover_set(prepared, robot: RobotModel | None = None, params: HandoverParams | None = None,
                 model: CollisionModel | None = None, seed: int = 0, workers: int | None = None) -> HandoverSet:
    """An object's hand-over configurations and hand-hand matrix, cached on disk per object.

    Computing them (tens of seconds, once per object) runs in ``workers`` processes (default:
    one per core this process may use, at most 4); the result does not depend on how many.
    """
    if workers is None:
        cores = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else (os.cpu_count() or 1)
        workers = min(4, cores)
    workers = max(1, int(workers))
    robot = robot or shared_robot()
    params = params or HandoverParams()
    model = model or CollisionModel(robot)
    position = handover_position(robot, params)
    rotations, direction = handover_rotations(params.subdivisions, params.spins)
    keep = {k: v for k, v in asdict(params).items() if not k.startswith("map_") and k != "min_manipulability"}
    keep["position"] = position.tolist()
    keep["robot"] = robot.digest
    digest = prepared.object.digest + hashlib.sha256(prepared.grasps.poses.tobytes()).hexdigest()[:16]

    def compute() -> dict:
        g = prepared.grasps
        with ticking(f"{prepared.object.name}: hand-over tables ({len(rotations)} rotations x {len(g)} grasps x 2 "
                     f"arms, and the hand-hand matrix, {workers} process(es); cached once done)"):
            return _tables(g, robot, model, position, rotations, params, seed, workers)

    a, loaded = cached("handover", digest, keep, compute)
    return HandoverSet(position, rotations, direction, a["rotation"], a["arm"], a["grasp"], a["q"], a["q_pre"],
                       a["hand_hand"], a["hand_hand_exact"], loaded)


CHUNKS = 8  # the rotations are solved in this many parts, in any number of processes
_JOB: tuple = ()  # what forked workers compute from (it holds FCL objects, which do not pickle)


def _tables(grasps, robot: RobotModel, model: CollisionModel, position, rotations, params: HandoverParams,
            seed: int, workers: int) -> dict:
    """The reachable (rotation, arm, grasp) triples and the hand-hand matrices, in parts, in parallel if asked.

    Each part has its own seed from (seed, part), so the result is the same in any number of processes.
    """
    global _JOB
    G = len(grasps.poses)
    parts = [("reach", k, rows) for k, rows in enumerate(np.array_split(np.arange(len(rotations)), CHUNKS))]
    parts += [("hands", k, rows) for k, rows in enumerate(np.array_split(np.arange(G), CHUNKS))]
    _JOB = (grasps, robot, model, position, rotations, params, seed)
    try:
        context = _fork_context() if workers > 1 else None
        if context is None:
            done = [_part(p) for p in parts]
        else:
            for arm in ARMS:  # build the IK seed tables once, before the workers inherit them
                robot.arm(arm).ik(np.eye(4)[None], seeds_per_round=(1,))
            with context.Pool(workers, initializer=_own_stderr) as pool:
                done = pool.map(_part, parts, chunksize=1)
    finally:
        _JOB = ()
    reach = [d for p, d in zip(parts, done) if p[0] == "reach"]
    out = {k: np.concatenate([r[k] for r in reach]) for k in ("rotation", "arm", "grasp", "q", "q_pre")}
    order = np.lexsort((out["grasp"], out["rotation"], out["arm"]))  # arm, then rotation, then grasp
    out = {k: v[order] for k, v in out.items()}
    hands = [d for p, d in zip(parts, done) if p[0] == "hands"]
    out["hand_hand"] = np.concatenate([h[0] for h in hands]) if hands else np.zeros((0, 0), bool)
    out["hand_hand_exact"] = np.concatenate([h[1] for h in hands]) if hands else np.zeros((0, 0), bool)
    return out


def _own_stderr() -> None:
    """A forked worker's own stderr: the parent's progress thread may have held the old one's
    lock at the fork, and no thread of the child would ever release it. Ctrl-C is left to the
    parent, which stops the pool."""
    import signal
    import sys

    signal.signal(signal.SIGINT, signal.SIG_IGN)
    sys.stderr = open(2, "w", closefd=False)  # noqa: SIM115 - lives as long as the worker


def _fork_context():
    """A process context that forks (the workers then share the robot and the collision model), or None
    where this process may not (no fork on the platform, or a daemonic pool worker itself)."""
    import multiprocessing

    if multiprocessing.current_process().daemon:
        return None
    try:
        return multiprocessing.get_context("fork")
    except ValueError:
        return None


def _part(part) -> object:
    kind, k, rows = part
    grasps, robot, model, position, rotations, params, seed = _JOB
    if kind == "hands":
        return hand_hand_matrix(robot, grasps.poses, grasps.opening, params.hand_margin, rows=rows)
    out = _reach_table(grasps, robot, model, position, rotations[rows], params, np.random.default_rng([seed, k]))
    out["rotation"] = rows[out["rotation"]] if len(rows) else out["rotation"]
    return out


def _reach_table(grasps, robot: RobotModel, model: CollisionModel, position, rotations, params: HandoverParams,
           rng: np.random.Generator) -> dict:
    """The reachable (rotation, arm, grasp) triples with their joints, batched over all of them."""
    N, G = len(rotations), len(grasps.poses)
    obj = np.tile(np.eye(4), (N, 1, 1))
    obj[:, :3, :3] = rotations
    obj[:, :3, 3] = position
    tcp = (obj[:, None] @ grasps.poses[None]).reshape(-1, 4, 4)  # (N * G, 4, 4)
    rot_i = np.repeat(np.arange(N), G)
    grasp_i = np.tile(np.arange(G), N)
    out = {k: [] for k in ("rotation", "arm", "grasp", "q", "q_pre")}
    for a, arm in enumerate(ARMS):
        # No crossing arms: the right hand comes from the right (its approach axis points
        # to +y, towards the plane between the arms), the left hand from the left.
        side = 1.0 if arm == "right" else -1.0
        cand = np.flatnonzero(side * tcp[:, 1, 0] >= 0.0)
        # In the air the retreat is the only motion end besides the grasp, and neither keeps a clearance.
        r = reach_grasps(robot, model, np.full(len(cand), arm), tcp[cand], grasps.opening[grasp_i[cand]], rng,
                         approach=params.retreat, lift=None, max_jump=params.max_branch_jump, seeds=(2, 4),
                         mirror_batch=False)
        keep = cand[r.ok]
        out["rotation"].append(rot_i[keep])
        out["arm"].append(np.full(len(keep), a))
        out["grasp"].append(grasp_i[keep])
        out["q"].append(r.q[r.ok])
        out["q_pre"].append(r.q_pre[r.ok])
    return {k: np.concatenate(v) if v else np.zeros(0) for k, v in out.items()}
