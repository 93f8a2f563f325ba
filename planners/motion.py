"""Joint-space motion planning: RRT-connect with shortcut smoothing, batched edge checks.

Configurations are arrays of joint values in radians. Validity comes from a callable
``is_free(q (M, d)) -> (M,) bool`` that checks many configurations at once; every edge is
checked at a fixed resolution (the largest joint step between checked waypoints) in one
call. Randomness comes only from the ``numpy.random.Generator`` passed in.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass, field
from functools import cached_property, lru_cache

import numpy as np

from .collision import CollisionModel


@dataclass(frozen=True)
class MotionParams:
    """RRT-connect parameters: radians, iterations and seconds."""

    resolution: float = 0.05  # largest joint step between collision-checked waypoints
    step: float = 1.0  # longest extension of a tree towards a sample (Euclidean, rad)
    max_iterations: int = 20000
    time_limit: float = 5.0
    shortcut_iterations: int = 0  # random shortcuts after the greedy pass
    clock: Callable[[], float] = field(default=time.perf_counter, compare=False, repr=False)

    def __post_init__(self):
        if not (self.resolution > 0 and self.step > 0 and self.max_iterations > 0 and self.time_limit > 0):
            raise ValueError("resolution, step, max_iterations and time_limit must be positive")


@dataclass(frozen=True)
class MotionResult:
    """A planned path (K, d), or None with the reason it failed; counts and time spent."""

    path: np.ndarray | None
    reason: str  # "ok", "start_in_collision", "goal_in_collision", "timeout", "iterations"
    iterations: int
    checks: int  # configurations checked for collision
    seconds: float

    @property
    def success(self) -> bool:
        return self.path is not None


class _Counter:
    """Wraps a validity checker and counts the configurations it sees."""

    def __init__(self, is_free):
        self.is_free = is_free
        self.count = 0
        self.waypoints = getattr(is_free, "waypoints", None)

    def __call__(self, q: np.ndarray) -> np.ndarray:
        self.count += len(q)
        return np.asarray(self.is_free(q), dtype=bool)


def interpolate(a: np.ndarray, b: np.ndarray, resolution: float) -> np.ndarray:
    """Waypoints (K, d) from a to b, both included, no joint stepping more than resolution."""
    n = max(1, int(np.ceil(np.max(np.abs(b - a)) / resolution - 1e-9)))
    t = np.linspace(0.0, 1.0, n + 1)[:, None]
    return a + t * (b - a)


def edge_free(a: np.ndarray, b: np.ndarray, is_free, resolution: float) -> bool:
    """Whether the straight joint-space edge a-b is free, checked in one batch.

    A checker with a ``waypoints(a, b)`` method chooses the waypoints itself (ArmChecker
    spaces them so that no point of the robot moves farther than its clearance between
    two of them); otherwise they are ``resolution`` apart in every joint.
    """
    waypoints = getattr(is_free, "waypoints", None)
    pts = (waypoints(a, b) if waypoints is not None else interpolate(a, b, resolution))[1:]  # a is free
    # Coarse to fine: every eighth waypoint first, so that a blocked edge fails cheaply.
    coarse = np.zeros(len(pts), bool)
    coarse[7::8] = True
    coarse[-1] = True
    if not np.all(is_free(pts[coarse])):
        return False
    return bool(np.all(is_free(pts[~coarse]))) if (~coarse).any() else True


class _Tree:
    """A tree of configurations in preallocated arrays."""

    def __init__(self, root: np.ndarray, capacity: int):
        self.q = np.empty((capacity, len(root)))
        self.parent = np.empty(capacity, dtype=np.int64)
        self.q[0], self.parent[0], self.n = root, -1, 1

    def nearest(self, q: np.ndarray) -> int:
        d = self.q[: self.n] - q
        return int(np.argmin(np.einsum("ij,ij->i", d, d)))

    def add(self, q: np.ndarray, parent: int) -> int:
        if self.n == len(self.q):
            self.q = np.concatenate([self.q, np.empty_like(self.q)])
            self.parent = np.concatenate([self.parent, np.empty_like(self.parent)])
        self.q[self.n], self.parent[self.n] = q, parent
        self.n += 1
        return self.n - 1

    def branch(self, i: int) -> np.ndarray:
        """Configurations from node i up to the root."""
        out = []
        while i >= 0:
            out.append(self.q[i])
            i = self.parent[i]
        return np.array(out)


def _steer(a: np.ndarray, b: np.ndarray, step: float) -> np.ndarray:
    d = b - a
    n = float(np.linalg.norm(d))
    return b if n <= step else a + d * (step / n)


def rrt_connect(start, goal, is_free, lower, upper, rng: np.random.Generator,
                params: MotionParams | None = None) -> MotionResult:
    """A collision-free joint-space path from start to goal by RRT-connect, then shortcut.

    ``lower``/``upper`` bound the sampling (the joint limits). Fails with a reason, never
    raises, when an end is in collision or the time or iteration limit runs out.
    """
    params = params or MotionParams()
    t0 = params.clock()
    start, goal = np.asarray(start, dtype=float), np.asarray(goal, dtype=float)
    lower, upper = np.asarray(lower, dtype=float), np.asarray(upper, dtype=float)
    if start.shape != goal.shape or start.shape != lower.shape or not np.isfinite(np.r_[start, goal]).all():
        raise ValueError("start, goal and the limits must be finite arrays of one length")
    check = _Counter(is_free)
    ends = check(np.stack([start, goal]))

    def result(path, reason, it):
        return MotionResult(path, reason, it, check.count, params.clock() - t0)

    if not ends[0]:
        return result(None, "start_in_collision", 0)
    if not ends[1]:
        return result(None, "goal_in_collision", 0)
    if edge_free(start, goal, check, params.resolution):
        return result(np.stack([start, goal]), "ok", 0)
    trees = [_Tree(start, 1024), _Tree(goal, 1024)]
    start_tree = trees[0]
    for it in range(1, params.max_iterations + 1):
        if params.clock() - t0 > params.time_limit:
            return result(None, "timeout", it)
        a, b = trees
        sample = rng.uniform(lower, upper)
        i = a.nearest(sample)
        q_new = _steer(a.q[i], sample, params.step)
        if edge_free(a.q[i], q_new, check, params.resolution):
            ia = a.add(q_new, i)
            # Connect: grow the other tree straight at the new node until blocked or joined.
            j = b.nearest(q_new)
            while True:
                q_next = _steer(b.q[j], q_new, params.step)
                if not edge_free(b.q[j], q_next, check, params.resolution):
                    break
                j = b.add(q_next, j)
                if np.array_equal(q_next, q_new):
                    path = np.concatenate([a.branch(ia)[::-1], b.branch(j)[1:]])
                    if a is not start_tree:
                        path = path[::-1]
                    path = shortcut(path, check, rng, params)
                    return result(path, "ok", it)
        trees.reverse()
    return result(None, "iterations", params.max_iterations)


def shortcut(path: np.ndarray, is_free, rng: np.random.Generator, params: MotionParams) -> np.ndarray:
    """A shorter path: each kept waypoint joins the farthest later one it sees straight, then
    ``shortcut_iterations`` random pairs of waypoints are joined where the edge is free.

    The greedy pass removes most of RRT's detours at a few edge checks per waypoint; the
    random pairs only polish what it leaves.
    """
    path = np.asarray(path, dtype=float)
    keep, i = [0], 0
    while i < len(path) - 1:
        j = len(path) - 1
        while j > i + 1 and not edge_free(path[i], path[j], is_free, params.resolution):
            j -= 1
        keep.append(j)
        i = j
    path = path[keep]
    for _ in range(params.shortcut_iterations):
        if len(path) <= 2:
            break
        i, j = np.sort(rng.choice(len(path), size=2, replace=False))
        if j - i <= 1:
            continue
        if edge_free(path[i], path[j], is_free, params.resolution):
            path = np.concatenate([path[: i + 1], path[j:]])
    return path


def path_length(path: np.ndarray) -> float:
    """Euclidean joint-space length of a path (rad)."""
    return float(np.linalg.norm(np.diff(path, axis=0), axis=1).sum())


def time_path(path: np.ndarray, velocity_limit) -> np.ndarray:
    """Arrival times (K,) in seconds at each waypoint, every joint within its speed limit (rad/s).

    Each segment takes the time of its slowest joint moving at its limit.
    """
    path = np.asarray(path, dtype=float)
    v = np.broadcast_to(np.asarray(velocity_limit, dtype=float), path.shape[1:])
    seg = np.max(np.abs(np.diff(path, axis=0)) / v, axis=1) if len(path) > 1 else np.zeros(0)
    return np.concatenate([[0.0], np.cumsum(seg)])


def free_configurations(kin, is_free, n: int, rng: np.random.Generator, low, high, batch: int = 200) -> np.ndarray:
    """n free configurations (n, dof) of an arm, by IK of random downward hand poses in a world box (m)."""
    from .kinematics import downward_poses

    out = []
    while len(out) < n:
        ik = kin.ik(downward_poses(rng, batch, low, high), rng)
        q = ik.q[ik.success]
        out += list(q[is_free(q)])
    return np.array(out[:n])


ARM_MARGIN = 0.005  # metres: the clearance every configuration of a free motion keeps (ArmChecker's default)


class ArmChecker:
    """Validity of one arm's configurations (M, 6) in a scene, the rest of the robot held still.

    ``base`` is the full (15,) configuration the other joints keep; ``jaw`` the two jaw
    widths. Every configuration must keep ``margin`` metres between the robot's boxes and
    everything else, and edges are checked at waypoints close enough that no point of the
    arm (or of what it holds) moves more than twice that between two of them: the motion
    along a checked edge then never touches anything (a conservative continuous check).
    """

    def __init__(self, model: CollisionModel, arm: str, base, jaw=None, margin: float = ARM_MARGIN):
        if not margin > 0:
            raise ValueError("margin must be positive")
        self.model = model
        self.arm = arm
        self.columns = model.robot.columns(arm)
        self.base = np.asarray(base, dtype=float).copy()
        self.jaw = None if jaw is None else np.asarray(jaw, dtype=float)
        self.margin = margin

    @cached_property
    def reach(self) -> np.ndarray:
        """Per arm joint, a bound (m) on how far a point it moves is from it (see ``_sweep_radii``);
        worked out on first use, since a jump between two ends never asks for waypoints."""
        return _sweep_radii(self.model, self.arm)

    def __call__(self, q: np.ndarray) -> np.ndarray:
        full = np.broadcast_to(self.base, (len(q), len(self.base))).copy()
        full[:, self.columns] = q
        return ~self.model.collides(full, self.jaw, margin=self.margin, moving=self.arm)

    def waypoints(self, a: np.ndarray, b: np.ndarray) -> np.ndarray:
        """Waypoints (K, 6) from a to b, both included, with no point moving over 2 * margin between two."""
        travel = float(np.abs(b - a) @ self.reach)  # an upper bound on any point's displacement
        n = max(1, int(np.ceil(travel / (2 * self.margin))))
        t = np.linspace(0.0, 1.0, n + 1)[:, None]
        return a + t * (b - a)


def _sweep_radii(model: CollisionModel, arm: str) -> np.ndarray:
    """For each arm joint, a bound (m) on the distance from it to any point that it moves.

    The bound adds the lengths of the joint offsets down to each link and the farthest
    corner of the link's shapes (fingers fully open); held objects count as part of the
    link holding them. It does not depend on the configuration.
    """
    shapes = model.robot_shapes
    corners = np.abs(shapes.origin[:, :3, 3]) + np.einsum("sij,sj->si", np.abs(shapes.origin[:, :3, :3]), shapes.half)
    size = {}
    for name, c in zip(shapes.link, np.linalg.norm(corners, axis=1)):
        size[name] = max(size.get(name, 0.0), float(c))
    for s, link, T in model.attachments():
        far = np.abs(T[:3, :3] @ s.origin[:, :3, 3].T + T[:3, 3:4]).T + np.einsum(
            "ij,sjk,sk->si", np.abs(T[:3, :3]), np.abs(s.origin[:, :3, :3]), s.half)
        size[link] = max(size.get(link, 0.0), float(np.linalg.norm(far, axis=1).max()))
    return np.array([max(length + size.get(link, 0.0) for link, length in below)
                     for below in _links_below(model.robot, arm)])


@lru_cache(maxsize=16)
def _links_below(robot, arm: str) -> tuple:
    """For each of an arm's joints, every link below it with the length (m) of the joint offsets down to it:
    the robot's tree, walked once per robot and arm (the motion planner asks at every free motion)."""
    urdf = robot.urdf
    out = []
    for name in robot.description.arm(arm).joints:
        below, stack = [], [(urdf.joints[name].child, 0.0)]
        while stack:
            link, length = stack.pop()
            below.append((link, length))
            for j in urdf.joints.values():
                if j.parent == link:
                    # A revolute joint keeps its child's offset length; a prismatic one adds its travel.
                    extra = max(abs(j.lower), abs(j.upper)) if j.type == "prismatic" else 0.0
                    stack.append((j.child, length + float(np.linalg.norm(j.origin[:3, 3])) + extra))
        out.append(tuple(below))
    return tuple(out)
