"""The single-arm regrasp planner (paper V-A): a regrasp graph, searched, motion-planned, trimmed.

Nodes are (tabletop pose, grasp) for the initial pose, the goal pose and intermediate poses
(every stable placement x yaw bins at the work spot); a hub per pose joins its grasps
(transit: the hand lets go and takes another grasp), and the same grasp at two poses is
a transfer (the hand carries the object). IK of every grasp at every pose is solved in
batches, the shortest path is motion-planned edge by edge, and a failing edge is removed
before searching again.
"""

from __future__ import annotations

import time
from contextlib import contextmanager
from dataclasses import dataclass, field

import networkx as nx
import numpy as np

from .collision import CollisionModel
from .kinematics import HOME, JOINT_ORDER, RobotModel, arm_prefix, tcp_link
from .motion import ArmChecker, MotionParams, interpolate, rrt_connect, time_path
from .prepare import PreparedObject
from .tasks import Plan, Step, Task, table_pose
from .transforms import invert_pose, make_pose

OBJECT = "object"


@dataclass(frozen=True)
class RegraspParams:
    """Planner parameters: metres, radians, seconds."""

    yaw_bins: int = 8  # intermediate yaws per placement, every 2 pi / yaw_bins
    approach: float = 0.06  # pre-grasp offset back along the approach axis
    lift: float = 0.06  # lift along the table normal after a pick, before a place
    jaw_clearance: float = 0.005  # the jaw opens this much wider than the grasp
    max_branch_jump: float = 0.8  # largest joint change between a grasp and its pre-grasp/lift IK
    ik_seeds: tuple = (2, 4)  # IK seeds per round for the grasps (see ArmKinematics.ik)
    free_margin: float = 0.0015  # clearance of the open hand on straight approach and retreat
    motion: MotionParams = field(default_factory=lambda: MotionParams(time_limit=2.0))
    time_limit: float = 30.0


@dataclass
class _Pose:
    placement: int
    yaw: float
    T: np.ndarray  # object world pose
    grasps: np.ndarray  # grasp indices feasible here
    q_grasp: np.ndarray  # (G, 6) arm joints at the grasp
    q_pre: np.ndarray  # (G, 6) at the pre-grasp
    q_lift: np.ndarray  # (G, 6) with the object lifted


class SingleArmPlanner:
    """Plans single-arm regrasp for one prepared object; tasks say where on the table."""

    def __init__(self, prepared: PreparedObject, arm: str = "right", robot: RobotModel | None = None,
                 params: RegraspParams | None = None):
        self.prepared = prepared
        self.arm = arm
        self.robot = robot or RobotModel()
        self.kin = self.robot.arm(arm)
        self.params = params or RegraspParams()
        self.model = CollisionModel(self.robot)
        self.model.add_obstacle(OBJECT, list(prepared.object.pieces))
        self.columns = np.array([JOINT_ORDER.index(f"{arm_prefix(arm)}_JOINT{i}") for i in range(6)])
        self.home = HOME[self.columns]
        self._intermediate: dict[tuple, list[_Pose]] = {}

    # -- poses and IK --------------------------------------------------------------------
    def _jaw(self, width) -> np.ndarray:
        """Jaw widths (2,) or (N, 2): this arm's at width (m), the other's open."""
        w = np.asarray(width, dtype=float)
        jaw = np.full(w.shape + (2,), 0.085)
        jaw[..., 0 if self.arm == "right" else 1] = w
        return jaw

    def _full(self, q: np.ndarray) -> np.ndarray:
        full = np.tile(HOME, (len(q), 1))
        full[:, self.columns] = q
        return full

    def _poses(self, wanted: list[tuple[int, float]], rng: np.random.Generator, spot) -> list[_Pose]:
        """Tabletop poses (placement, yaw) with their feasible grasps, all solved in one batch.

        A grasp is feasible at a pose when IK reaches its grasp, pre-grasp and lift poses on
        one solution branch, and those configurations are free of self and table collisions
        (the ends of free motions with the motion planner's clearance). Collisions with the
        object are left to the approach check, where they are rare.
        """
        p, g = self.prepared.placements, self.prepared.grasps
        Ts = [table_pose(p.poses[k], y, spot) for k, y in wanted]
        idx = [np.asarray(p.grasps[k], dtype=int) for k, _ in wanted]
        owner = np.concatenate([np.full(len(i), n) for n, i in enumerate(idx)]) if idx else np.zeros(0, int)
        flat = np.concatenate(idx) if idx else np.zeros(0, int)
        if not len(flat):
            return [_Pose(k, y, T, i, np.zeros((0, 6)), np.zeros((0, 6)), np.zeros((0, 6)))
                    for (k, y), T, i in zip(wanted, Ts, idx)]
        tcp = np.stack(Ts)[owner] @ g.poses[flat]
        pre = tcp @ make_pose(None, (-self.params.approach, 0, 0))
        lift = make_pose(None, (0, 0, self.params.lift)) @ tcp
        # Unreachable grasps are the common case here, so IK gets few seeds; the pre-grasp
        # and lift start from the grasp's solution, to stay on its branch.
        ik = self.kin.ik(tcp, rng, q0=self.home, seeds_per_round=self.params.ik_seeds)
        ik_pre = self.kin.ik(pre, rng, q0=ik.q, seeds_per_round=(1,))
        ik_lift = self.kin.ik(lift, rng, q0=ik.q, seeds_per_round=(1,))
        ok = ik.success & ik_pre.success & ik_lift.success
        ok &= np.max(np.abs(ik_pre.q - ik.q), axis=1) <= self.params.max_branch_jump
        ok &= np.max(np.abs(ik_lift.q - ik.q), axis=1) <= self.params.max_branch_jump
        jaw = self._jaw(g.jaw[flat] + self.params.jaw_clearance)
        margin = ArmChecker(self.model, self.arm, HOME).margin
        for q, m in ((ik.q, 0.0), (ik_pre.q, margin), (ik_lift.q, margin)):
            sel = np.flatnonzero(ok)
            if len(sel):
                ok[sel[self.model.collides(self._full(q[sel]), jaw[sel], obstacles=False, margin=m)]] = False
        out = []
        for n, ((k, y), T) in enumerate(zip(wanted, Ts)):
            m = ok & (owner == n)
            out.append(_Pose(k, y, T, flat[m], ik.q[m], ik_pre.q[m], ik_lift.q[m]))
        return out

    # -- graph -----------------------------------------------------------------------------
    @staticmethod
    def build_graph(poses: list[_Pose]) -> nx.Graph:
        """The regrasp graph over poses: hubs per pose (transit) and same-grasp cliques (transfer)."""
        G = nx.Graph()
        by_grasp: dict[int, list] = {}
        for i, pose in enumerate(poses):
            G.add_node(("hub", i))
            for g in pose.grasps:
                G.add_edge(("hub", i), ("grasp", i, int(g)), weight=0.5, kind="transit")
                by_grasp.setdefault(int(g), []).append(i)
        for g, where in by_grasp.items():
            for a in range(len(where)):
                for b in range(a + 1, len(where)):
                    G.add_edge(("grasp", where[a], g), ("grasp", where[b], g), weight=1.0, kind="transfer")
        return G

    # -- planning --------------------------------------------------------------------------
    def task_poses(self, task: Task, rng: np.random.Generator) -> list[_Pose]:
        """The task's poses: initial, goal, then every placement at every yaw bin at the task's spot.

        The intermediate poses do not depend on the task, only on its spot, so they are
        solved once and kept: a task then costs the IK of its own two poses.
        """
        n = len(self.prepared.placements)
        for k in (task.init_placement, task.goal_placement):
            if not 0 <= k < n:
                raise ValueError(f"placement {k} does not exist: the object has {n} (0..{n - 1})")
        ends = self._poses([(task.init_placement, task.init_yaw), (task.goal_placement, task.goal_yaw)], rng,
                           task.spot)
        return ends + self.intermediate_poses(task.spot)

    def intermediate_poses(self, spot) -> list[_Pose]:
        """Every placement at every yaw bin at a spot, solved once per spot (with a fixed seed)."""
        key = tuple(float(x) for x in spot)
        if key not in self._intermediate:
            bins = 2 * np.pi * np.arange(self.params.yaw_bins) / self.params.yaw_bins
            wanted = [(k, float(y)) for k in range(len(self.prepared.placements)) for y in bins]
            self._intermediate[key] = self._poses(wanted, np.random.default_rng(0), spot)
        return self._intermediate[key]

    def plan(self, task: Task, rng: np.random.Generator) -> Plan:
        """A plan for a task (init and goal placements and yaws), or a failure reason."""
        t_start = time.perf_counter()
        plan = Plan(timing={"ik": 0.0, "graph": 0.0, "search": 0.0, "motion": 0.0})
        t = time.perf_counter()
        start, goal, *mids = self.task_poses(task, rng)
        plan.timing["ik"] += time.perf_counter() - t
        if not len(start.grasps):
            plan.failure = "unreachable_start"
            return plan
        if not len(goal.grasps):
            plan.failure = "unreachable_goal"
            return plan
        poses = [start, goal] + mids
        t = time.perf_counter()
        G = self.build_graph(poses)
        plan.timing["graph"] += time.perf_counter() - t
        while True:
            if time.perf_counter() - t_start > self.params.time_limit:
                plan.failure = "timeout"
                return plan
            t = time.perf_counter()
            try:
                path = nx.shortest_path(G, ("hub", 0), ("hub", 1), weight="weight")
            except (nx.NetworkXNoPath, nx.NodeNotFound):
                plan.timing["search"] += time.perf_counter() - t
                plan.failure = "no_path"
                return plan
            plan.timing["search"] += time.perf_counter() - t
            t = time.perf_counter()
            steps, bad = self._realise(path, poses, rng)
            plan.timing["motion"] += time.perf_counter() - t
            if bad is None:
                plan.steps = steps
                return plan
            G.remove_edge(*bad)
            plan.researches += 1

    def _realise(self, path: list, poses: list[_Pose], rng):
        """Motion-plan a graph path; the steps, or the first edge that cannot be realised.

        A hub-to-grasp edge is a pick (free motion to the pre-grasp, straight approach,
        close, straight lift); a grasp-to-grasp edge is a place at the other pose (carry,
        straight down, open, straight back), and if the path carries on with the same grasp
        the hand picks the object up again there.
        """
        q = self.home.copy()
        steps = []
        holding = False
        for u, v in zip(path[:-1], path[1:]):
            if v[0] == "hub":
                continue  # the place before it has already let go
            _, pv, grasp = v
            if u[0] == "hub" or not holding:
                picked = self._pick(q, poses[pv], grasp, rng)
                if picked is None:
                    return steps, (u, v)
                traj, event = picked
                steps.append(self._step("pick", grasp, traj, poses[pv], event))
                holding = True
                q = traj[-1]
            if u[0] == "grasp":
                placed = self._place(q, poses[pv], grasp, rng)
                if placed is None:
                    return steps, (u, v)
                traj, event = placed
                steps.append(self._step("place", grasp, traj, poses[pv], event))
                holding = False
                q = traj[-1]
        return steps, None

    def _index(self, pose: _Pose, grasp: int) -> int:
        return int(np.flatnonzero(pose.grasps == grasp)[0])

    def _pick(self, q, pose: _Pose, grasp: int, rng):
        """Joints from q to the pre-grasp, down the approach, and up the lift with the object, and
        the waypoint where the hand closes; or None."""
        i = self._index(pose, grasp)
        width = float(self.prepared.grasps.jaw[grasp])
        open_jaw = self._jaw(width + self.params.jaw_clearance)
        self.model.set_obstacle_pose(OBJECT, pose.T)
        transit = rrt_connect(q, pose.q_pre[i], ArmChecker(self.model, self.arm, HOME, open_jaw),
                              self.kin.lower, self.kin.upper, rng, self.params.motion)
        if not transit.success:
            return None
        approach = self._straight(pose.q_pre[i], pose.q_grasp[i], open_jaw)
        if approach is None:
            return None
        with self._holding(grasp):
            lift = self._straight(pose.q_grasp[i], pose.q_lift[i], self._jaw(width), skip_start=True)
        if lift is None:
            return None
        return np.concatenate([transit.path, approach[1:], lift[1:]]), len(transit.path) + len(approach) - 2

    def _place(self, q, pose: _Pose, grasp: int, rng):
        """Joints carrying the object from q to the lift pose over a tabletop pose, down, and back, and
        the waypoint where the hand opens; or None."""
        i = self._index(pose, grasp)
        width = float(self.prepared.grasps.jaw[grasp])
        with self._holding(grasp):
            held = ArmChecker(self.model, self.arm, HOME, self._jaw(width))
            carry = rrt_connect(q, pose.q_lift[i], held, self.kin.lower, self.kin.upper, rng, self.params.motion)
            if not carry.success:
                return None
            lower = self._straight(pose.q_lift[i], pose.q_grasp[i], self._jaw(width), skip_end=True)
        if lower is None:
            return None
        self.model.set_obstacle_pose(OBJECT, pose.T)
        retreat = self._straight(pose.q_grasp[i], pose.q_pre[i], self._jaw(width + self.params.jaw_clearance))
        if retreat is None:
            return None
        return np.concatenate([carry.path, lower[1:], retreat[1:]]), len(carry.path) + len(lower) - 2

    @contextmanager
    def _holding(self, grasp: int):
        """While inside, the object hangs from the hand at a grasp instead of resting on the table."""
        self.model.set_obstacle_pose(OBJECT, make_pose(None, (0, 0, 100.0)))  # out of the scene
        self.model.attach("held", list(self.prepared.object.pieces), tcp_link(self.arm),
                          invert_pose(self.prepared.grasps.poses[grasp]))
        try:
            yield
        finally:
            self.model.detach("held")

    def _straight(self, q_from, q_to, jaw, skip_start: bool = False, skip_end: bool = False):
        """A joint path from q_from to q_to whose TCP follows the straight line, collision-checked; or None.

        IK at points a centimetre apart on the line, each seeded on the joint-space line,
        keeps the TCP on it; the skipped end is where the held object still rests on the
        table. Free-hand segments keep ``free_margin`` from everything.
        """
        a, b = self.kin.fk(q_from), self.kin.fk(q_to)
        n = max(2, int(np.ceil(np.linalg.norm(b[:3, 3] - a[:3, 3]) / 0.01)) + 1)
        t = np.linspace(0.0, 1.0, n)
        targets = np.repeat(b[None], n, axis=0)
        targets[:, :3, 3] = a[:3, 3] + t[:, None] * (b[:3, 3] - a[:3, 3])
        seeds = q_from + t[:, None] * (q_to - q_from)
        ik = self.kin.ik(targets, np.random.default_rng(0), q0=seeds, seeds_per_round=(1,))
        if not ik.success[1:-1].all() or np.abs(np.diff(ik.q, axis=0)).max() > 0.2:
            return None
        path = np.concatenate([[q_from], ik.q[1:-1], [q_to]])
        check = path[int(skip_start): len(path) - int(skip_end)]
        margin = 0.0 if (skip_start or skip_end) else self.params.free_margin
        return path if not self.model.collides(self._full(check), jaw, margin=margin).any() else None

    def _step(self, kind: str, grasp: int, traj: np.ndarray, pose: _Pose, event: int) -> Step:
        return Step(kind, self.arm, int(grasp), traj, time_path(traj, self.kin.velocity_limit), pose.T,
                    float(self.prepared.grasps.jaw[grasp]), pose.placement, pose.yaw, event)
