"""The regrasp planners' common part and the single-arm planner (paper V-A).

A planner composes the layers below it: reachability (which grasps each arm reaches at a
site, solved in batches), the regrasp graph (``graph``: sites, nodes, search and trim) and
the motion primitives (``primitives``) over a planning scene (``scene``). ``RegraspPlanner``
makes the sites of a task and realises a graph path as primitives; the single-arm
planner's sites are the initial pose, the goal pose and intermediate poses (every stable
placement x yaw bins at the work spot) for one arm.
"""

from __future__ import annotations

import math
import hashlib
import time
from dataclasses import dataclass, field

import numpy as np

from . import primitives
from .cache import cached
from .description import check_arm
from .graph import Site, build_graph, new_plan, search
from .kinematics import RobotModel, shared_robot
from .motion import ARM_MARGIN, MotionParams
from .prepare import PreparedObject, prepare_object
from .progress import ticking
from .primitives import Failure, PrimitiveParams, RobotState
from .reachability import reach_grasps
from .scene import PlanningScene
from .tasks import Plan, Task, table_pose


@dataclass(frozen=True)
class RegraspParams:
    """Planner parameters: metres, radians, seconds."""

    yaw_bins: int = 8  # intermediate yaws per placement, every 2 pi / yaw_bins
    approach: float = 0.06  # pre-grasp offset back along the approach axis
    lift: float = 0.06  # lift along the table normal after a pick, before a place
    max_branch_jump: float = 0.8  # largest joint change between a grasp and its pre-grasp/lift IK
    ik_seeds: tuple = (2, 4)  # IK seeds per round for the grasps (see ArmKinematics.ik)
    free_margin: float = 0.0015  # clearance of the open hand on straight approach and retreat
    # Successful queries here mostly take under 40 iterations; the work is bounded by iterations alone, since a
    # wall-clock limit would make results depend on the machine's load (a query near the cap, under load).
    motion: MotionParams = field(default_factory=lambda: MotionParams(time_limit=math.inf, max_iterations=400))
    time_limit: float = 30.0
    # 'rrt' plans every free motion; 'jump' takes the straight joint-space line between its checked ends
    # (abstract plans: no RRT, the motions' robot time a little short of the planned one's).
    transit: str = "rrt"

    def __post_init__(self):
        if self.transit not in primitives.TRANSITS:
            raise ValueError(f"transit must be one of {primitives.TRANSITS}, got {self.transit!r}")

    @property
    def primitives(self) -> PrimitiveParams:
        """What the motion primitives take of these."""
        return PrimitiveParams(self.free_margin, self.motion, self.transit)


class RegraspPlanner:
    """The part the planners share: a task's sites for some arms, and the realisation of graph paths.

    Subclasses implement ``plan(task, rng) -> Plan`` (the ``Planner`` protocol of
    ``planners.registry``).
    """

    def __init__(self, prepared, arms=("right",), robot: RobotModel | None = None,
                 params: RegraspParams | None = None):
        # A prepared object, or anything prepare_object takes: a built-in name, a mesh path, a trimesh, a model.
        self.prepared = prepared if isinstance(prepared, PreparedObject) else prepare_object(prepared, robot=robot)
        self.arms = tuple(check_arm(a) for a in arms)
        self.robot = robot or shared_robot()
        self.params = params or RegraspParams()
        self.scene = PlanningScene(self.prepared, self.robot)
        self._intermediate: dict[tuple, list[Site]] = {}

    # -- sites -----------------------------------------------------------------------------
    def table_sites(self, arms, wanted: list[tuple[int, float]], rng: np.random.Generator, spot,
                    poses=None, only=None) -> list[Site]:
        """Tabletop sites (placement, yaw) with the grasps an arm (or several) reaches there, in one batch.

        ``poses`` gives the object's world poses instead (as it lies, say), and ``only``
        limits the candidate grasps to those indices. See ``reachability`` for what reaching
        a grasp means: the grasp keeps no clearance, its pre-grasp and lift the motion
        planner's (they end free motions).
        """
        arms = (arms,) if isinstance(arms, str) else tuple(arms)
        p, g = self.prepared.placements, self.prepared.grasps
        Ts = [table_pose(p.poses[k], y, spot) for k, y in wanted] if poses is None else list(poses)
        sites = [Site(T, True, k, -1, y) for (k, y), T in zip(wanted, Ts)]
        idx = [np.asarray(p.grasps[k], dtype=int) for k, _ in wanted]
        if only is not None:
            keep = np.zeros(len(g), bool)
            only = np.asarray(only, dtype=int).ravel()
            keep[only[(only >= 0) & (only < len(g))]] = True
            idx = [i[keep[i]] for i in idx]
        owner = np.concatenate([np.full(len(i), n) for n, i in enumerate(idx)]) if idx else np.zeros(0, int)
        flat = np.concatenate(idx) if idx else np.zeros(0, int)
        # Every arm's rows in one batch: (arm, candidate) arm-major.
        n, A = len(flat), len(arms)
        tcp = np.tile(np.stack(Ts)[owner] @ g.poses[flat], (A, 1, 1)) if n else np.zeros((0, 4, 4))
        P = self.params
        # Unreachable grasps are the common case here, so IK gets few seeds.
        r = reach_grasps(self.robot, self.scene.model, np.repeat(np.array(arms), n), tcp, np.tile(g.opening[flat], A),
                         rng, approach=P.approach, lift=P.lift, max_jump=P.max_branch_jump, seeds=P.ik_seeds,
                         margins=(0.0, ARM_MARGIN, ARM_MARGIN))
        for k, a in enumerate(arms):
            rows = slice(k * n, (k + 1) * n)
            for s, site in enumerate(sites):
                m = r.ok[rows] & (owner == s)
                site.add(a, flat[m], r.q[rows][m], r.q_pre[rows][m], r.q_lift[rows][m])
        return sites

    def end_sites(self, task: Task, rng: np.random.Generator, arms=None) -> tuple[Site, Site]:
        """The task's initial and goal sites, with the grasps of the given arms (default: the planner's)."""
        n = len(self.prepared.placements)
        for k in (task.init_placement, task.goal_placement):
            if not 0 <= k < n:
                raise ValueError(f"placement {k} does not exist: the object has {n} (0..{n - 1})")
        wanted = [(task.init_placement, task.init_yaw), (task.goal_placement, task.goal_yaw)]
        start, goal = self.table_sites(arms or self.arms, wanted, rng, task.spot)
        return start, goal

    def intermediate_sites(self, spot, arms=None, yaw_origin: float = 0.0) -> list[Site]:
        """Every placement at every yaw bin (from ``yaw_origin``, rad) at a spot for the planner's arms.

        They do not depend on the task, only on its spot and yaw origin, so they are solved
        once (with a fixed seed) and kept: a task then costs the IK of its own two poses.
        """
        arms = tuple(arms or self.arms)
        key = tuple(float(x) for x in spot) + arms + (float(yaw_origin),)
        if key not in self._intermediate:
            if len(self._intermediate) > 64:  # yaw origins from many episodes
                self._intermediate.clear()
            bins = yaw_origin + 2 * np.pi * np.arange(self.params.yaw_bins) / self.params.yaw_bins
            wanted = [(k, float(y)) for k in range(len(self.prepared.placements)) for y in bins]
            p = self.prepared.placements
            sites = [Site(table_pose(p.poses[k], y, spot), True, k, -1, y) for k, y in wanted]
            for arm in arms:
                a = self._stored_sites(arm, wanted, spot)
                for n, site in enumerate(sites):
                    m = a["site"] == n
                    site.add(arm, a["grasp"][m], a["q_grasp"][m], a["q_pre"][m], a["q_lift"][m])
            self._intermediate[key] = sites
        return self._intermediate[key]

    def _stored_sites(self, arm: str, wanted: list[tuple[int, float]], spot) -> dict:
        """An arm's grasps at tabletop sites as flat arrays (site, grasp, q_grasp, q_pre, q_lift), cached on disk."""
        def compute() -> dict:
            with ticking(f"{self.prepared.object.name}: {arm} arm's reach at {len(wanted)} tabletop poses "
                         "(cached once done)"):
                sites = self.table_sites(arm, wanted, np.random.default_rng(0), spot)
            return {"site": np.concatenate([np.full(len(s.grasps[arm]), n) for n, s in enumerate(sites)]),
                    "grasp": np.concatenate([s.grasps[arm] for s in sites]),
                    **{k: np.concatenate([getattr(s, k)[arm] for s in sites]) for k in ("q_grasp", "q_pre", "q_lift")}}

        P = self.params
        key = {"arm": arm, "wanted": wanted, "spot": [float(x) for x in spot], "robot": self.robot.digest,
               "approach": P.approach, "lift": P.lift,
               "max_branch_jump": P.max_branch_jump, "ik_seeds": list(P.ik_seeds),
               "grasps": hashlib.sha256(self.prepared.grasps.poses.tobytes()).hexdigest(),
               "placements": hashlib.sha256(self.prepared.placements.poses.tobytes()).hexdigest()}
        return cached("sites", self.prepared.object.digest, key, compute)[0]

    # -- realisation -------------------------------------------------------------------------
    def start_state(self) -> RobotState:
        """Both arms home with open hands, nothing held."""
        return RobotState(self.robot.home, self.robot.open_jaws)

    def search(self, G, sites: list[Site], rng, plan: Plan, t_start: float, removed: set | None = None):
        """``graph.search`` with this planner's realisation and time limit (from ``t_start``)."""
        return search(G, lambda path, memo: self.realise(path, sites, rng, memo), plan,
                      t_start + self.params.time_limit, removed)

    def realise(self, path: list, sites: list[Site], rng, memo: dict | None = None):
        """Motion-plan a graph path; the steps, and None or the first edge that cannot be realised.

        hub -> grasp is a pick; grasp -> grasp of the same arm is a place on the table or a
        present in the air (a hand that put the object down at the first site picks it up
        again first); grasp -> grasp of the other arm is a receive; grasp -> hub was the
        place before it. A hand that puts the object down for the other hand to pick goes
        home out of its way. ``memo`` keeps the realised prefixes of earlier paths: after a
        failure the search mostly replans the path's end.
        """
        scene, P = self.scene, self.params.primitives
        state = self.start_state()
        steps = []
        for k, (u, v) in enumerate(zip(path[:-1], path[1:])):
            if v[0] == "hub":
                continue
            done = memo.get(tuple(path[:k + 2])) if memo is not None else None
            if done is not None:  # this prefix was realised for an earlier path of the search
                steps, state = list(done[0]), done[1].copy()
                continue
            _, sv, arm, grasp = v
            site = sites[sv]
            if u[0] == "hub":
                out = primitives.pick(scene, state, arm, site, grasp, rng, P)
            else:
                if state.holder is None:  # carried on with the grasp it put the object down with
                    again = primitives.pick(scene, state, arm, sites[u[1]], grasp, rng, P)
                    if isinstance(again, Failure):
                        return steps, (u, v)
                    steps.append(again.step)
                    state = again.state
                if u[2] != arm:
                    out = primitives.receive(scene, state, arm, u[3], site, grasp, rng, P)
                elif site.on_table:
                    after = path[k + 3] if k + 3 < len(path) else None
                    home = after is not None and path[k + 2][0] == "hub" and after[2] != arm
                    out = primitives.place(scene, state, arm, site, grasp, rng, P, home=home)
                else:
                    out = primitives.present(scene, state, arm, site, grasp, rng, P)
            if isinstance(out, Failure):
                return steps, (u, v)
            steps.append(out.step)
            state = out.state
            if memo is not None:
                memo[tuple(path[:k + 2])] = (list(steps), state.copy())
        return steps, None


class SingleArmPlanner(RegraspPlanner):
    """Plans single-arm regrasp (paper V-A) for one prepared object; tasks say where on the table."""

    def __init__(self, prepared, arm: str = "right", robot: RobotModel | None = None,
                 params: RegraspParams | None = None):
        super().__init__(prepared, (arm,), robot, params)
        self.arm = arm

    def task_sites(self, task: Task, rng: np.random.Generator) -> list[Site]:
        """The task's sites: initial, goal, then every placement at every yaw bin at the task's spot."""
        return list(self.end_sites(task, rng)) + self.intermediate_sites(task.spot, yaw_origin=task.yaw_origin)

    def plan(self, task: Task, rng: np.random.Generator) -> Plan:
        """A plan for a task (init and goal placements and yaws), or a failure reason."""
        t_start = time.perf_counter()
        plan = new_plan()
        t = time.perf_counter()
        sites = self.task_sites(task, rng)
        plan.timing["ik"] += time.perf_counter() - t
        if sites[0].empty:
            plan.failure = "unreachable_start"
            return plan
        if sites[1].empty:
            plan.failure = "unreachable_goal"
            return plan
        t = time.perf_counter()
        G = build_graph(sites)
        plan.timing["graph"] += time.perf_counter() - t
        plan.steps = self.search(G, sites, rng, plan, t_start) or []
        return plan
