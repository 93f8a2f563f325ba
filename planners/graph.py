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
from heapq import heappop, heappush
from itertools import count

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


class RegraspGraph:
    """The regrasp graph over sites, its edges implied by the sites rather than stored one by one.

    A grasp held at a site has a transfer to every other site where the same arm reaches the
    same grasp: cliques of thousands of edges, most never looked at. So a graph keeps, per
    (arm, grasp), the sites that have it, and the search asks for a node's neighbours only
    when it reaches the node. Nodes and edges are those of the module docstring; ``edges``
    lists them, and ``to_networkx`` builds the same graph in networkx to draw or inspect.

    Neighbours come in the order networkx's adjacency would hold them had the sites been
    added one by one, in increasing index, as edges: the hub; the transfers to earlier
    sites; the site's hand-overs; the transfers to later sites. ``shortest_path`` is
    networkx's bidirectional Dijkstra on that order, so both find the same path among
    equally light ones (``tests/test_graph.py`` checks it against networkx).
    """

    def __init__(self, sites: list[Site] | None = None):
        self.sites: dict[int, Site] = {}
        self._where: dict[tuple, list[int]] = {}  # (arm, grasp) -> the recorded sites that have it, in order
        self._linked: dict[int, dict[tuple, list[int]]] = {}  # site -> its transfers' sites when not recorded
        self._partners: dict[tuple, list[tuple]] = {}  # grasp node -> its hand-over partners, in order
        self._removed: dict[tuple, set] = {}  # node -> neighbours whose edge was removed
        for i, site in enumerate(sites or []):
            self.add_site(i, site)

    def add_site(self, i: int, site: Site, record: bool = True) -> None:
        """Add site i (greater than every site's index so far): its nodes, its hub or hand-overs,
        and transfers to the sites already recorded. A site added with ``record`` False is not
        recorded for others and must stay the last until removed (the mixed planner tries
        hand-over sites one at a time at one index)."""
        if self.sites and i <= max(self.sites):
            raise ValueError(f"site {i} does not come after the sites already in the graph")
        if self._linked:
            raise ValueError("a site added with record=False must be the last one (remove it first)")
        self.sites[i] = site
        keys = [(arm, int(g)) for arm, grasps in site.grasps.items() for g in grasps]
        if record:
            for key in keys:
                self._where.setdefault(key, []).append(i)
        else:
            self._linked[i] = {key: list(self._where.get(key, ())) for key in keys}
        if site.blocked is not None:
            r, l = site.grasps["right"], site.grasps["left"]
            for x, y in zip(*np.nonzero(~site.blocked)):
                a, b = ("grasp", i, "right", int(r[x])), ("grasp", i, "left", int(l[y]))
                self._partners.setdefault(a, []).append(b)
                self._partners.setdefault(b, []).append(a)

    def sites_with(self, arm: str, grasp: int) -> list[int]:
        """The recorded sites where the arm reaches the grasp, in increasing index."""
        return list(self._where.get((arm, int(grasp)), ()))

    def remove_site(self, i: int) -> None:
        """Remove site i, its nodes and every edge to them (only a site added with ``record`` False)."""
        if i not in self._linked:
            raise ValueError(f"site {i} was recorded: only a site added with record=False can be removed")
        site = self.sites.pop(i)
        del self._linked[i]
        for arm, grasps in site.grasps.items():
            for g in grasps:
                node = ("grasp", i, arm, int(g))
                self._partners.pop(node, None)
                for other in self._removed.pop(node, ()):
                    self._removed.get(other, set()).discard(node)

    def remove_edge(self, u: tuple, v: tuple) -> None:
        """Remove the edge u-v (it is not checked to exist)."""
        self._removed.setdefault(u, set()).add(v)
        self._removed.setdefault(v, set()).add(u)

    def __contains__(self, node) -> bool:
        if not isinstance(node, tuple) or not node or node[0] not in ("hub", "grasp"):
            return False
        site = self.sites.get(node[1])
        if site is None:
            return False
        if node[0] == "hub":
            return len(node) == 2 and site.on_table
        return len(node) == 4 and node[2] in site.grasps and bool(np.any(site.grasps[node[2]] == node[3]))

    def neighbours(self, node: tuple):
        """(neighbour, weight, kind) of a node, in networkx's adjacency order (see the class)."""
        gone = self._removed.get(node, ())
        if node[0] == "hub":
            site = self.sites[node[1]]
            for arm, grasps in site.grasps.items():
                for g in grasps:
                    u = ("grasp", node[1], arm, int(g))
                    if u not in gone:
                        yield u, 0.5, "transit"
            return
        _, i, arm, g = node
        site = self.sites[i]
        if site.on_table and ("hub", i) not in gone:
            yield ("hub", i), 0.5, "transit"
        linked = self._linked.get(i)
        sites = linked[(arm, g)] if linked is not None else self._where[(arm, g)]
        later = []
        for j in sites:
            if j == i:
                continue
            u = ("grasp", j, arm, g)
            if j > i:
                later.append(u)
            elif u not in gone:
                yield u, 1.0, "transfer"
        for u in self._partners.get(node, ()):
            if u not in gone:
                yield u, 1.0, "handover"
        if linked is None:
            # Sites added without being recorded come after every recorded one.
            later += [("grasp", h, arm, g) for h, at in self._linked.items() if (arm, g) in at]
        for u in later:
            if u not in gone:
                yield u, 1.0, "transfer"

    def nodes(self):
        """Every node: each tabletop site's hub, then its grasp nodes, site by site."""
        for i, site in self.sites.items():
            if site.on_table:
                yield ("hub", i)
            for arm, grasps in site.grasps.items():
                for g in grasps:
                    yield ("grasp", i, arm, int(g))

    def edges(self, data: bool = False):
        """Every edge once, as (u, v) or with ``data`` (u, v, {"weight": w, "kind": k})."""
        seen = set()
        for u in self.nodes():
            seen.add(u)
            for v, w, kind in self.neighbours(u):
                if v not in seen:
                    yield (u, v, {"weight": w, "kind": kind}) if data else (u, v)

    def to_networkx(self):
        """The same graph as a ``networkx.Graph`` (edge attributes ``weight`` and ``kind``)."""
        import networkx as nx

        G = nx.Graph()
        G.add_nodes_from(self.nodes())
        G.add_edges_from(self.edges(data=True))
        return G

    def shortest_path(self, source: tuple = START, target: tuple = GOAL) -> list | None:
        """The lightest path from source to target (nodes), or None when there is none.

        Bidirectional Dijkstra, step for step as ``networkx.shortest_path`` runs it (the
        forward and backward searches take turns; ties go to the node pushed first), so the
        path among equally light ones is networkx's.
        """
        if source not in self or target not in self:
            return None
        if source == target:
            return [source]
        dists: list[dict] = [{}, {}]
        preds: list[dict] = [{source: None}, {target: None}]
        seen: list[dict] = [{source: 0.0}, {target: 0.0}]
        c = count()
        fringe: list[list] = [[(0.0, next(c), source)], [(0.0, next(c), target)]]
        final, meet, direction = None, None, 1
        while fringe[0] and fringe[1]:
            direction = 1 - direction
            d, _, v = heappop(fringe[direction])
            if v in dists[direction]:
                continue
            dists[direction][v] = d
            if v in dists[1 - direction]:
                forward, node = [], meet
                while node is not None:
                    forward.append(node)
                    node = preds[0][node]
                node = preds[1][meet]
                backward = []
                while node is not None:
                    backward.append(node)
                    node = preds[1][node]
                return forward[::-1] + backward
            mine, theirs = seen[direction], seen[1 - direction]
            for u, w, _ in self.neighbours(v):
                du = d + w
                if u in dists[direction]:
                    continue
                if u not in mine or du < mine[u]:
                    mine[u] = du
                    heappush(fringe[direction], (du, next(c), u))
                    preds[direction][u] = v
                    if u in theirs and (final is None or final > du + theirs[u]):
                        final, meet = du + theirs[u], u
        return None


def build_graph(sites: list[Site]) -> RegraspGraph:
    """The regrasp graph over sites: hubs per tabletop site, same-grasp transfer cliques per arm,
    and hand-overs at hand-over sites between the grasp pairs not ``blocked``."""
    return RegraspGraph(sites)


def new_plan() -> Plan:
    """An empty plan with the planners' timing phases (seconds): ik, graph, search, motion."""
    return Plan(timing={"ik": 0.0, "graph": 0.0, "search": 0.0, "motion": 0.0})


def search(G: RegraspGraph, realise: Callable, plan: Plan, deadline: float, removed: set | None = None):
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
        path = G.shortest_path(START, GOAL)
        plan.timing["search"] += time.perf_counter() - t
        if path is None:
            plan.failure = "no_path"
            return None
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
