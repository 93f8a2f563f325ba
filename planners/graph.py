"""The regrasp graph (paper V): sites, typed nodes and edges, and search-and-trim.

A *site* is where the object can be: a tabletop pose (a placement at a yaw on the table)
or a hand-over configuration (the object in the air between the hands), with the grasps
each arm reaches there. The graph's nodes are typed tuples:

- ``("hub", i)``: tabletop site i, joining its grasps (transit: the hand lets go and takes
  another grasp, or the other hand takes it);
- ``("grasp", i, arm, g)``: the arm holding grasp g at site i.

Edges are typed by ``kind``: ``transit`` (hub to grasp), ``transfer`` (the same arm's grasp
at two sites: the hand carries the object) and ``handover`` (at a hand-over site, a grasp of
one hand and one of the other whose grippers do not collide). ``search`` finds the
shortest path from hub 0 (the start) to hub 1 (the goal), has it realised, and removes the
first edge that cannot be before searching again.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass, field

import networkx as nx
import numpy as np

from .tasks import Plan

START, GOAL = ("hub", 0), ("hub", 1)


@dataclass
class Site:
    """Where the object can be, and what each arm can do there.

    ``grasps[arm]`` are the grasp indices the arm reaches, with its joints (G, 6) at the
    grasp, at the pre-grasp (backed off along the approach axis) and, on the table, with
    the object lifted (in the air the lift is the grasp itself). ``placement`` indexes the
    object's placements on the table; ``handover`` its hand-over configurations in the air.
    """

    T: np.ndarray  # object world pose (4, 4)
    on_table: bool
    placement: int = -1
    handover: int = -1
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
        out = Site(self.T, self.on_table, self.placement, self.handover, self.yaw)
        for a, g in keep.items():
            m = np.isin(self.grasps[a], g)
            out.add(a, self.grasps[a][m], self.q_grasp[a][m], self.q_pre[a][m], self.q_lift[a][m])
        return out

    def slot(self, arm: str, grasp: int) -> int:
        """The row of an arm's grasp in this site's arrays."""
        return int(np.flatnonzero(self.grasps[arm] == grasp)[0])

    @property
    def empty(self) -> bool:
        return not any(len(g) for g in self.grasps.values())


def build_graph(sites: list[Site]) -> nx.Graph:
    """The regrasp graph over sites: hubs per tabletop site, same-grasp transfer cliques per arm,
    and hand-overs at hand-over sites between the grasp pairs not ``blocked``."""
    G = nx.Graph()
    where: dict[tuple, list] = {}
    for i, site in enumerate(sites):
        add_site(G, i, site, where)
    return G


def add_site(G: nx.Graph, i: int, site: Site, where: dict) -> None:
    """Add site i to a graph: its nodes, its hub or hand-overs, and transfers to the sites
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


def new_plan() -> Plan:
    """An empty plan with the planners' timing phases (seconds): ik, graph, search, motion."""
    return Plan(timing={"ik": 0.0, "graph": 0.0, "search": 0.0, "motion": 0.0})


def search(G: nx.Graph, realise: Callable, plan: Plan, deadline: float, removed: set | None = None):
    """Shortest path from the start hub to the goal hub, realised; a failing edge is removed and the search repeated.

    ``realise(path, memo)`` returns (steps, None) or (steps so far, the failing edge);
    ``deadline`` is a ``time.perf_counter()`` value. Returns the steps, or None with
    ``plan.failure`` set ('timeout' or 'no_path'). Removed edges go into ``removed``.
    """
    memo: dict = {}
    while True:
        if time.perf_counter() > deadline:
            plan.failure = "timeout"
            return None
        t = time.perf_counter()
        try:
            path = nx.shortest_path(G, START, GOAL, weight="weight")
        except (nx.NetworkXNoPath, nx.NodeNotFound):
            plan.timing["search"] += time.perf_counter() - t
            plan.failure = "no_path"
            return None
        plan.timing["search"] += time.perf_counter() - t
        t = time.perf_counter()
        steps, bad = realise(path, memo)
        plan.timing["motion"] += time.perf_counter() - t
        if bad is None:
            plan.failure = None
            return steps
        G.remove_edge(*bad)
        if removed is not None:
            removed.add(bad)
        plan.researches += 1
