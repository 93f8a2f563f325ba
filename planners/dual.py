"""The dual-arm hand-over planner (paper V-B) and the mixed planner (table regrasps and hand-overs).

Dual arm: the hand-over configurations are rated by angular distance to the goal and
visited round-robin over their approach directions; at each one, and with either arm as
the master, the graph is the master's sub-graph (initial pose to hand-over) and the
slave's (hand-over to goal pose), bridged by bimanual transits between grasp pairs whose
hands do not collide. Each graph is searched, motion-planned and trimmed like the
single-arm one.

Mixed: one graph of both arms' table regrasps (at the initial, goal and intermediate
poses) with the hand-over configurations added one at a time in the same order. Its graph
holds the single-arm graph and each dual-arm graph, so it solves what either solves, and
where the hands' grasps overlap at the hand-over it can change grasp on the table first.
"""

from __future__ import annotations

import time

import numpy as np

from .handover import HandoverParams, HandoverSet, handover_set
from .description import ARMS
from .kinematics import RobotModel
from .motion import ARM_MARGIN
from .graph import RegraspGraph, Site, build_graph, new_plan
from .regrasp import RegraspParams, RegraspPlanner
from .tasks import Plan, Task


class HandoverPlanner(RegraspPlanner):
    """Both arms, and the object's hand-over configurations (computed once, cached on disk)."""

    def __init__(self, prepared, robot: RobotModel | None = None,
                 params: RegraspParams | None = None, handover_params: HandoverParams | None = None,
                 handovers: HandoverSet | None = None):
        super().__init__(prepared, ARMS, robot, params)
        self.handover_params = handover_params or HandoverParams()
        self.handovers = handovers or handover_set(self.prepared, self.robot, self.handover_params)

    def handover_site(self, k: int) -> Site:
        """Hand-over configuration k as a site, with the grasps each arm reaches there."""
        hs = self.handovers
        site = Site(hs.pose(k), False, handover=int(k))
        for arm in ARMS:
            i = hs.reachable(k, arm)
            site.add(arm, hs.grasp[i], hs.q[i], hs.q_pre[i], hs.q[i])
        return site

    def with_pairs(self, site: Site) -> Site:
        """The hand-over site with its pairs marked ``blocked`` where the hands collide, or the arms do.

        Besides the two hands, the arms must be free of each other at the grasp, at the
        receiving hand's pre-grasp and at the giving hand's retreat (the ends of their free
        motions, with the motion planner's clearance), whichever hand gives. All the pairs
        the hands allow are checked in one batch.
        """
        r, l = site.grasps["right"], site.grasps["left"]
        blocked = self.handovers.collide(r, "right", l)
        i, j = np.nonzero(~blocked)
        if len(i):
            qr, ql = site.q_grasp["right"], site.q_grasp["left"]
            pr, pl = site.q_pre["right"], site.q_pre["left"]
            jaw = np.stack([self.prepared.grasps.opening[r[i]], self.prepared.grasps.opening[l[j]]], axis=1)
            bad = np.zeros(len(i), bool)
            for a, b, m in ((qr[i], ql[j], 0.0), (pr[i], ql[j], ARM_MARGIN), (qr[i], pl[j], ARM_MARGIN)):
                both = self.robot.full("left", b, self.robot.full("right", a))
                bad |= self.scene.collides(both, jaw, obstacles=False, margin=m)
            blocked[i[bad], j[bad]] = True
        site.blocked = blocked
        return site

    def _ends(self, task: Task, rng, plan: Plan):
        """The task's end sites for both arms, or None with the failure set."""
        t = time.perf_counter()
        start, goal = self.end_sites(task, rng)
        plan.timing["ik"] += time.perf_counter() - t
        if start.empty:
            plan.failure = "unreachable_start"
            return None
        if goal.empty:
            plan.failure = "unreachable_goal"
            return None
        return start, goal

    def _handovers(self, start: Site, goal: Site, rng, plan: Plan, t_start: float):
        """The dual-arm search: each rated hand-over configuration, either arm as master; steps or None."""
        for k in self.handovers.order(goal.T[:3, :3]):
            site = self.handover_site(k)
            for master, slave in (ARMS, ARMS[::-1]):
                t = time.perf_counter()
                # Only the master's grasps at both the start and the hand-over, and the slave's
                # at both the hand-over and the goal, can lie on a path: build only those.
                a = np.intersect1d(start.grasps[master], site.grasps[master])
                b = np.intersect1d(site.grasps[slave], goal.grasps[slave])
                air = None
                if not len(a) or not len(b):
                    why = "grasps"  # no grasp the master keeps from the start, or the slave to the goal
                elif self.handovers.collide(a, master, b).all():
                    why = "hands"  # every such pair of grasps overlaps: the hands collide
                else:
                    air = self.with_pairs(site.restrict({master: a, slave: b}))
                    why = "arms" if air.blocked.all() else ""
                if why:
                    plan.handovers_rejected[why] = plan.handovers_rejected.get(why, 0) + 1
                    plan.timing["graph"] += time.perf_counter() - t
                    continue
                sites = [start.restrict({master: a}), goal.restrict({slave: b}), air]
                G = build_graph(sites)
                plan.timing["graph"] += time.perf_counter() - t
                plan.handovers_tried += 1
                steps = self.search(G, sites, rng, plan, t_start)
                if steps is not None or plan.failure == "timeout":
                    return steps
            if time.perf_counter() - t_start > self.params.time_limit:
                plan.failure = "timeout"
                return None
        plan.failure = "no_path"
        return None


class DualArmPlanner(HandoverPlanner):
    """Plans dual-arm regrasp: pick with one hand, hand over to the other, place (paper V-B)."""

    def plan(self, task: Task, rng: np.random.Generator) -> Plan:
        """A plan for a task, trying the rated hand-over configurations with either arm as master."""
        t_start = time.perf_counter()
        plan = new_plan()
        ends = self._ends(task, rng, plan)
        if ends is not None:
            plan.steps = self._handovers(*ends, rng, plan, t_start) or []
        return plan


class MixedPlanner(HandoverPlanner):
    """Plans with table regrasps by either arm and hand-overs, in one graph.

    The search goes in three phases: the table-regrasp graph of both arms (which holds
    the single-arm graph); the dual-arm sub-graphs one hand-over at a time (the dual-arm
    planner's search); then the whole graph with each hand-over added in turn, where a
    table regrasp can change the grasp before or after a hand-over.
    """

    def plan(self, task: Task, rng: np.random.Generator) -> Plan:
        """A plan for a task, or the failure of the last phase."""
        t_start = time.perf_counter()
        plan = new_plan()
        ends = self._ends(task, rng, plan)
        if ends is None:
            return plan
        start, goal = ends
        sites = [start, goal] + self.intermediate_sites(task.spot, yaw_origin=task.yaw_origin)
        t = time.perf_counter()
        G = RegraspGraph(sites)
        plan.timing["graph"] += time.perf_counter() - t
        steps = self.search(G, sites, rng, plan, t_start)
        if steps is None and plan.failure != "timeout":
            steps = self._handovers(start, goal, rng, plan, t_start)
        if steps is not None or plan.failure == "timeout":
            plan.steps = steps or []
            return plan
        h = len(sites)
        for k in self.handovers.order(goal.T[:3, :3]):
            t = time.perf_counter()
            # A hand-over grasp that no tabletop site has is a dead end.
            site = self.handover_site(k)
            site = site.restrict({a: [g for g in site.grasps[a] if G.sites_with(a, int(g))] for a in ARMS})
            if not all(len(site.grasps[a]) for a in ARMS):
                plan.timing["graph"] += time.perf_counter() - t
                continue
            # Transfers to the hand-over from every tabletop site; the next hand-over takes its place.
            G.add_site(h, self.with_pairs(site), record=False)
            plan.timing["graph"] += time.perf_counter() - t
            plan.handovers_tried += 1
            steps = self.search(G, sites + [site], rng, plan, t_start)
            if steps is not None or plan.failure == "timeout":
                plan.steps = steps or []
                return plan
            G.remove_site(h)
        plan.failure = "no_path"
        return plan
