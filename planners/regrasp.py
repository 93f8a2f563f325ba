"""Regrasp graphs (paper V), searched, motion-planned and trimmed; the single-arm planner (V-A).

A graph's *sites* are where the object can be: tabletop poses (a placement at a yaw on the
table) and hand-over configurations (the object in the air between the hands). Nodes are
(site, arm, grasp). A hub per tabletop site joins its grasps (transit: the hand lets go
and takes another grasp, or the other hand takes it); the same arm's grasp at two sites is
a transfer (the hand carries the object); at a hand-over site, a grasp of one hand and a
grasp of the other whose grippers do not collide are joined by a bimanual transit (one
hand receives, the other lets go). IK of every grasp at every site is solved in batches,
the shortest path is motion-planned edge by edge, and a failing edge is removed before
searching again.

The single-arm planner's sites are the initial pose, the goal pose and intermediate poses
(every stable placement x yaw bins at the work spot) for one arm.
"""

from __future__ import annotations

import hashlib
import time
from contextlib import contextmanager
from dataclasses import dataclass, field

import networkx as nx
import numpy as np

from .cache import cached
from .collision import CollisionModel
from .description import ARMS, check_arm
from .kinematics import RobotModel, shared_robot
from .motion import ARM_MARGIN, ArmChecker, MotionParams, rrt_connect, time_path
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
    max_branch_jump: float = 0.8  # largest joint change between a grasp and its pre-grasp/lift IK
    ik_seeds: tuple = (2, 4)  # IK seeds per round for the grasps (see ArmKinematics.ik)
    free_margin: float = 0.0015  # clearance of the open hand on straight approach and retreat
    # Successful queries here take under 40 iterations; a budget in iterations keeps runs deterministic.
    motion: MotionParams = field(default_factory=lambda: MotionParams(time_limit=10.0, max_iterations=400))
    time_limit: float = 30.0


@dataclass
class Site:
    """Where the object can be, and what each arm can do there.

    ``grasps[arm]`` are the grasp indices the arm reaches, with its joints (G, 6) at the
    grasp, at the pre-grasp (backed off along the approach axis) and, on the table, with
    the object lifted (in the air the lift is the grasp itself).
    """

    T: np.ndarray  # object world pose (4, 4)
    on_table: bool
    index: int  # placement index on the table, hand-over configuration index in the air
    yaw: float = 0.0
    grasps: dict = field(default_factory=dict)
    q_grasp: dict = field(default_factory=dict)
    q_pre: dict = field(default_factory=dict)
    q_lift: dict = field(default_factory=dict)
    # In the air: (R, L) True where the right hand's grasp R and the left's L cannot hand over.
    blocked: np.ndarray | None = None

    def add(self, arm: str, grasps, q_grasp, q_pre, q_lift) -> None:
        self.grasps[arm], self.q_grasp[arm], self.q_pre[arm], self.q_lift[arm] = (
            np.asarray(grasps, dtype=int), q_grasp, q_pre, q_lift)

    def restrict(self, keep: dict) -> Site:
        """The same site with, per arm, only the grasps in ``keep[arm]``."""
        out = Site(self.T, self.on_table, self.index, self.yaw)
        for a, g in keep.items():
            m = np.isin(self.grasps[a], g)
            out.add(a, self.grasps[a][m], self.q_grasp[a][m], self.q_pre[a][m], self.q_lift[a][m])
        return out

    def slot(self, arm: str, grasp: int) -> int:
        return int(np.flatnonzero(self.grasps[arm] == grasp)[0])

    @property
    def empty(self) -> bool:
        return not any(len(g) for g in self.grasps.values())


@dataclass
class RobotState:
    """The robot during realisation: full joints (15,), jaw widths (2,), which arm holds the object."""

    q: np.ndarray
    jaw: np.ndarray
    holder: str | None = None


class RegraspPlanner:
    """The machinery shared by the planners: sites, graphs, search-and-trim, and the motions of each primitive."""

    def __init__(self, prepared: PreparedObject, arms=("right",), robot: RobotModel | None = None,
                 params: RegraspParams | None = None):
        self.prepared = prepared
        self.arms = tuple(arms)
        for a in self.arms:
            check_arm(a)
        self.robot = robot or shared_robot()
        self.params = params or RegraspParams()
        self.model = CollisionModel(self.robot)
        self.model.add_obstacle(OBJECT, list(prepared.object.pieces))
        self.kin = {a: self.robot.arm(a) for a in ARMS}
        self.columns = {a: self.robot.columns(a) for a in ARMS}
        self.home = {a: self.robot.description.arm(a).home for a in ARMS}
        self._intermediate: dict[tuple, list[Site]] = {}
        self.failure = ""  # why the last primitive could not be planned: 'ik', 'collision' or 'motion'

    # -- sites and IK ----------------------------------------------------------------------
    def _full(self, arm: str, q: np.ndarray, base=None) -> np.ndarray:
        """Full configurations (N, J): an arm's joints q (N, 6), the rest from base (J,) or (N, J) (default home)."""
        return self.robot.full(arm, q, base)

    def table_sites(self, arms, wanted: list[tuple[int, float]], rng: np.random.Generator, spot,
                    poses=None, only=None) -> list[Site]:
        """Tabletop sites (placement, yaw) with the feasible grasps of an arm (or of several), in one batch.

        ``poses`` gives the object's world poses instead (as it lies, say), and ``only``
        limits the candidate grasps to those indices.

        A grasp is feasible at a pose when IK reaches its grasp, pre-grasp and lift poses on
        one solution branch, and those configurations are free of self and table collisions
        (the ends of free motions with the motion planner's clearance). Collisions with the
        object are left to the approach check, where they are rare.
        """
        arms = (arms,) if isinstance(arms, str) else tuple(arms)
        p, g = self.prepared.placements, self.prepared.grasps
        Ts = [table_pose(p.poses[k], y, spot) for k, y in wanted] if poses is None else list(poses)
        sites = [Site(T, True, k, y) for (k, y), T in zip(wanted, Ts)]
        idx = [np.asarray(p.grasps[k], dtype=int) for k, _ in wanted]
        if only is not None:
            idx = [i[np.isin(i, only)] for i in idx]
        owner = np.concatenate([np.full(len(i), n) for n, i in enumerate(idx)]) if idx else np.zeros(0, int)
        flat = np.concatenate(idx) if idx else np.zeros(0, int)
        # Every arm's rows in one batch: (arm, candidate) arm-major.
        n, A = len(flat), len(arms)
        arm_of = np.repeat(np.array(arms), n)
        tcp = np.tile(np.stack(Ts)[owner] @ g.poses[flat], (A, 1, 1)) if n else np.zeros((0, 4, 4))
        q = np.zeros((A * n, 6))
        q_pre, q_lift, ok = q.copy(), q.copy(), np.zeros(A * n, bool)
        if n:
            pre = tcp @ make_pose(None, (-self.params.approach, 0, 0))
            lift = make_pose(None, (0, 0, self.params.lift)) @ tcp
            home = np.concatenate([np.tile(self.home[a], (n, 1)) for a in arms])
            # Unreachable grasps are the common case here, so IK gets few seeds; the pre-grasp
            # and lift start from the grasp's solution, to stay on its branch.
            ik = self.robot.ik(arm_of, tcp, rng, q0=home, seeds_per_round=self.params.ik_seeds)
            near = self.robot.ik(np.tile(arm_of, 2), np.concatenate([pre, lift]), rng,
                                 q0=np.concatenate([ik.q, ik.q]), seeds_per_round=(1,))
            q, q_pre, q_lift = ik.q, near.q[:A * n], near.q[A * n:]
            ok = ik.success & near.success[:A * n] & near.success[A * n:]
            ok &= np.max(np.abs(q_pre - q), axis=1) <= self.params.max_branch_jump
            ok &= np.max(np.abs(q_lift - q), axis=1) <= self.params.max_branch_jump
            width = np.tile(g.opening[flat], A)
            for qs, m in ((q, 0.0), (q_pre, ARM_MARGIN), (q_lift, ARM_MARGIN)):
                for a in arms:  # one arm moves from home in each row
                    sel = np.flatnonzero(ok & (arm_of == a))
                    if len(sel):
                        jaw = np.tile(self.robot.open_jaws, (len(sel), 1))
                        jaw[:, ARMS.index(a)] = width[sel]
                        ok[sel[self.model.collides(self._full(a, qs[sel]), jaw, obstacles=False, margin=m,
                                                   moving=a)]] = False
        for k, a in enumerate(arms):
            rows = slice(k * n, (k + 1) * n)
            for s, site in enumerate(sites):
                m = ok[rows] & (owner == s)
                site.add(a, flat[m], q[rows][m], q_pre[rows][m], q_lift[rows][m])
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
            sites = [Site(table_pose(p.poses[k], y, spot), True, k, y) for k, y in wanted]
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

    # -- graph -------------------------------------------------------------------------------
    @staticmethod
    def build_graph(sites: list[Site]) -> nx.Graph:
        """The regrasp graph over sites: hubs per tabletop site, same-grasp transfer cliques per arm,
        and bimanual transits at hand-over sites between the grasp pairs not ``blocked``."""
        G = nx.Graph()
        where: dict[tuple, list] = {}
        for i, site in enumerate(sites):
            RegraspPlanner.add_site(G, i, site, where)
        return G

    @staticmethod
    def add_site(G: nx.Graph, i: int, site: Site, where: dict) -> None:
        """Add site i to a graph: its nodes, its hub or bimanual transits, and transfers to the sites
        already in ``where`` ((arm, grasp) -> site indices, updated)."""
        if site.on_table:
            G.add_node(("hub", i))
        for arm, grasps in site.grasps.items():
            for g in grasps:
                g = int(g)
                node = ("grasp", i, arm, g)
                G.add_node(node)
                if site.on_table:
                    G.add_edge(("hub", i), node, weight=0.5, kind="transit")
                at = where.setdefault((arm, g), [])
                G.add_edges_from(((("grasp", j, arm, g), node) for j in at), weight=1.0, kind="transfer")
                at.append(i)
        if site.blocked is not None:
            r, l = site.grasps["right"], site.grasps["left"]
            a, b = np.nonzero(~site.blocked)
            G.add_edges_from(((("grasp", i, "right", int(r[x])), ("grasp", i, "left", int(l[y])))
                              for x, y in zip(a, b)), weight=1.0, kind="handover")

    def search(self, G: nx.Graph, sites: list[Site], rng, plan: Plan, t_start: float, removed: set | None = None):
        """Shortest path from hub 0 to hub 1, realised; a failing edge is removed and the search repeated.

        Returns the steps, or None with ``plan.failure`` set. Removed edges go into ``removed``.
        """
        memo: dict = {}
        while True:
            if time.perf_counter() - t_start > self.params.time_limit:
                plan.failure = "timeout"
                return None
            t = time.perf_counter()
            try:
                path = nx.shortest_path(G, ("hub", 0), ("hub", 1), weight="weight")
            except (nx.NetworkXNoPath, nx.NodeNotFound):
                plan.timing["search"] += time.perf_counter() - t
                plan.failure = "no_path"
                return None
            plan.timing["search"] += time.perf_counter() - t
            t = time.perf_counter()
            steps, bad = self._realise(path, sites, rng, memo)
            plan.timing["motion"] += time.perf_counter() - t
            if bad is None:
                plan.failure = None
                return steps
            G.remove_edge(*bad)
            if removed is not None:
                removed.add(bad)
            plan.researches += 1

    @staticmethod
    def new_plan() -> Plan:
        return Plan(timing={"ik": 0.0, "graph": 0.0, "search": 0.0, "motion": 0.0})

    # -- realisation -------------------------------------------------------------------------
    def _realise(self, path: list, sites: list[Site], rng, memo: dict | None = None):
        """Motion-plan a graph path; the steps, or the first edge that cannot be realised.

        hub -> grasp is a pick; grasp -> grasp of the same arm is a place on the table or a
        present in the air (a hand that put the object down at the first site picks it up
        again first); grasp -> grasp of the other arm is a receive; grasp -> hub was the
        place before it. A hand that puts the object down for the other hand to pick goes
        home out of its way. ``memo`` keeps the realised prefixes of earlier paths: after a
        failure the search mostly replans the path's end.
        """
        state = RobotState(self.robot.home, self.robot.open_jaws)
        steps = []
        for k, (u, v) in enumerate(zip(path[:-1], path[1:])):
            if v[0] == "hub":
                continue
            done = memo.get(tuple(path[:k + 2])) if memo is not None else None
            if done is not None:  # this prefix was realised for an earlier path of the search
                steps, state = list(done[0]), RobotState(done[1].q.copy(), done[1].jaw.copy(), done[1].holder)
                continue
            _, sv, arm, grasp = v
            site = sites[sv]
            if u[0] == "hub":
                step = self.pick(state, arm, site, grasp, rng)
            else:
                if state.holder is None:  # carried on with the grasp it put the object down with
                    again = self.pick(state, arm, sites[u[1]], grasp, rng)
                    if again is None:
                        return steps, (u, v)
                    steps.append(again)
                if u[2] != arm:
                    step = self.receive(state, arm, u[3], site, grasp, rng)
                elif site.on_table:
                    after = path[k + 3] if k + 3 < len(path) else None
                    home = after is not None and path[k + 2][0] == "hub" and after[2] != arm
                    step = self.place(state, arm, site, grasp, rng, home=home)
                else:
                    step = self.present(state, arm, site, grasp, rng)
            if step is None:
                return steps, (u, v)
            steps.append(step)
            if memo is not None:
                memo[tuple(path[:k + 2])] = (list(steps), RobotState(state.q.copy(), state.jaw.copy(), state.holder))
        return steps, None

    def _rrt(self, state: RobotState, arm: str, goal, jaw, rng) -> np.ndarray | None:
        """A free joint path of one arm from where it is to goal (the rest of the robot still), or None."""
        checker = ArmChecker(self.model, arm, state.q, jaw)
        res = rrt_connect(state.q[self.columns[arm]], goal, checker, self.kin[arm].lower, self.kin[arm].upper,
                          rng, self.params.motion)
        if not res.success:
            self.failure = "collision" if res.reason.endswith("in_collision") else "motion"
        return res.path if res.success else None

    def _width(self, grasp: int) -> float:
        return float(self.prepared.grasps.jaw[grasp])

    def _opening(self, grasp: int) -> float:
        return float(self.prepared.grasps.opening[grasp])

    def pick(self, state: RobotState, arm: str, site: Site, grasp: int, rng) -> Step | None:
        """From the arm's joints to the pre-grasp, down the approach, close, and up the lift with the object."""
        i = site.slot(arm, grasp)
        width = self._width(grasp)
        self.model.set_obstacle_pose(OBJECT, site.T)
        reach = self._reach(state, arm, site, i, self._with_jaw(state, arm, self._opening(grasp)), rng)
        if reach is None:
            return None
        with self._holding(arm, grasp):
            lift = self._straight(state, arm, site.q_grasp[arm][i], site.q_lift[arm][i],
                                  self._with_jaw(state, arm, width), skip_start=True)
        if lift is None:
            return None
        traj = np.concatenate([reach, lift[1:]])
        self._commit(state, arm, traj[-1], width, holder=arm)
        return self._step("pick", arm, grasp, traj, site, len(reach) - 1)

    def _reach(self, state: RobotState, arm: str, site: Site, i: int, jaw, rng) -> np.ndarray | None:
        """The free arm from where it is to the pre-grasp of slot i, then straight in to the grasp; or None."""
        transit = self._rrt(state, arm, site.q_pre[arm][i], jaw, rng)
        if transit is None:
            return None
        approach = self._straight(state, arm, site.q_pre[arm][i], site.q_grasp[arm][i], jaw)
        return None if approach is None else np.concatenate([transit, approach[1:]])

    def place(self, state: RobotState, arm: str, site: Site, grasp: int, rng, home: bool = False) -> Step | None:
        """Carry the object from the arm's joints to the lift pose over a tabletop site, down, open, and back
        (and on home, if asked)."""
        i = site.slot(arm, grasp)
        width = self._width(grasp)
        held = self._with_jaw(state, arm, width)
        with self._holding(arm, grasp):
            carry = self._rrt(state, arm, site.q_lift[arm][i], held, rng)
            if carry is None:
                return None
            lower = self._straight(state, arm, site.q_lift[arm][i], site.q_grasp[arm][i], held, skip_end=True)
        if lower is None:
            return None
        self.model.set_obstacle_pose(OBJECT, site.T)
        retreat = self._straight(state, arm, site.q_grasp[arm][i], site.q_pre[arm][i],
                                 self._with_jaw(state, arm, self._opening(grasp)))
        if retreat is None:
            return None
        traj = np.concatenate([carry, lower[1:], retreat[1:]])
        self._commit(state, arm, traj[-1], self._opening(grasp), holder=None)
        if home:
            away = self._rrt(state, arm, self.home[arm], state.jaw, rng)
            if away is None:
                return None
            state.q[self.columns[arm]] = away[-1]
            traj = np.concatenate([traj, away[1:]])
        return self._step("place", arm, grasp, traj, site, len(carry) + len(lower) - 2)

    def present(self, state: RobotState, arm: str, site: Site, grasp: int, rng) -> Step | None:
        """Carry the object from the arm's joints to a hand-over configuration."""
        i = site.slot(arm, grasp)
        width = self._width(grasp)
        with self._holding(arm, grasp):
            carry = self._rrt(state, arm, site.q_grasp[arm][i], self._with_jaw(state, arm, width), rng)
        if carry is None:
            return None
        self._commit(state, arm, carry[-1], width, holder=arm)
        return self._step("present", arm, grasp, carry, site, len(carry) - 1)

    def receive(self, state: RobotState, arm: str, given: int, site: Site, grasp: int, rng) -> Step | None:
        """The free arm takes the object at a hand-over; the other opens, backs off and goes home.

        The free hand moves to its pre-grasp and straight in while the other holds still;
        then the giving hand opens, backs off along its approach axis and goes home.
        """
        giver = state.holder
        i, j = site.slot(arm, grasp), site.slot(giver, given)
        width = self._width(grasp)
        with self._holding(giver, given):
            traj = self._reach(state, arm, site, i, self._with_jaw(state, arm, self._opening(grasp)), rng)
        if traj is None:
            return None
        after = RobotState(state.q.copy(), state.jaw.copy(), arm)
        self._commit(after, arm, traj[-1], width, holder=arm)
        after.jaw[ARMS.index(giver)] = self._opening(given)
        with self._holding(arm, grasp):
            back = self._straight(after, giver, site.q_grasp[giver][j], site.q_pre[giver][j], after.jaw)
            if back is None:
                return None
            after.q[self.columns[giver]] = back[-1]
            home = self._rrt(after, giver, self.home[giver], after.jaw, rng)
        if home is None:
            return None
        retreat = np.concatenate([back, home[1:]])
        after.q[self.columns[giver]] = retreat[-1]
        state.q, state.jaw, state.holder = after.q, after.jaw, after.holder
        step = self._step("receive", arm, grasp, traj, site, len(traj) - 1)
        return Step(**{**step.__dict__, "retreat": retreat,
                       "retreat_times": time_path(retreat, self.kin[giver].velocity_limit)})

    def _with_jaw(self, state: RobotState, arm: str, width: float) -> np.ndarray:
        jaw = state.jaw.copy()
        jaw[ARMS.index(arm)] = width
        return jaw

    def _commit(self, state: RobotState, arm: str, q, width: float, holder) -> None:
        state.q = state.q.copy()
        state.q[self.columns[arm]] = q
        state.jaw = self._with_jaw(state, arm, width)
        state.holder = holder

    @contextmanager
    def _holding(self, arm: str, grasp: int):
        """While inside, the object hangs from an arm's hand at a grasp instead of resting on the table."""
        self.model.set_obstacle_pose(OBJECT, make_pose(None, (0, 0, 100.0)))  # out of the scene
        self.model.attach("held", OBJECT, self.robot.tcp_link(arm),
                          invert_pose(self.prepared.grasps.poses[grasp]))
        try:
            yield
        finally:
            self.model.detach("held")

    def _straight(self, state: RobotState, arm: str, q_from, q_to, jaw, skip_start: bool = False,
                  skip_end: bool = False):
        """An arm's joint path from q_from to q_to whose TCP follows the straight line, collision-checked; or None.

        IK at points a centimetre apart on the line, each seeded on the joint-space line,
        keeps the TCP on it; the rest of the robot stays at ``state.q``. The skipped end is
        where the held object still rests on the table. Free-hand segments keep
        ``free_margin`` from everything.
        """
        kin = self.kin[arm]
        a, b = kin.fk(q_from), kin.fk(q_to)
        n = max(2, int(np.ceil(np.linalg.norm(b[:3, 3] - a[:3, 3]) / 0.01)) + 1)
        t = np.linspace(0.0, 1.0, n)
        targets = np.repeat(b[None], n, axis=0)
        targets[:, :3, 3] = a[:3, 3] + t[:, None] * (b[:3, 3] - a[:3, 3])
        seeds = q_from + t[:, None] * (q_to - q_from)
        ik = kin.ik(targets, np.random.default_rng(0), q0=seeds, seeds_per_round=(1,))
        if not ik.success[1:-1].all() or np.abs(np.diff(ik.q, axis=0)).max() > 0.2:
            self.failure = "ik"
            return None
        path = np.concatenate([[q_from], ik.q[1:-1], [q_to]])
        check = path[int(skip_start): len(path) - int(skip_end)]
        margin = 0.0 if (skip_start or skip_end) else self.params.free_margin
        if self.model.collides(self._full(arm, check, state.q), jaw, margin=margin, moving=arm).any():
            self.failure = "collision"
            return None
        return path

    def _step(self, kind: str, arm: str, grasp: int, traj: np.ndarray, site: Site, event: int) -> Step:
        return Step(kind, arm, int(grasp), traj, time_path(traj, self.kin[arm].velocity_limit), site.T,
                    self._width(grasp), site.index, site.yaw, event)


class SingleArmPlanner(RegraspPlanner):
    """Plans single-arm regrasp (paper V-A) for one prepared object; tasks say where on the table."""

    def __init__(self, prepared: PreparedObject, arm: str = "right", robot: RobotModel | None = None,
                 params: RegraspParams | None = None):
        super().__init__(prepared, (arm,), robot, params)
        self.arm = arm

    def task_sites(self, task: Task, rng: np.random.Generator) -> list[Site]:
        """The task's sites: initial, goal, then every placement at every yaw bin at the task's spot."""
        return list(self.end_sites(task, rng)) + self.intermediate_sites(task.spot, yaw_origin=task.yaw_origin)

    def plan(self, task: Task, rng: np.random.Generator) -> Plan:
        """A plan for a task (init and goal placements and yaws), or a failure reason."""
        t_start = time.perf_counter()
        plan = self.new_plan()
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
        G = self.build_graph(sites)
        plan.timing["graph"] += time.perf_counter() - t
        plan.steps = self.search(G, sites, rng, plan, t_start) or []
        return plan
