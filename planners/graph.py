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
    same grasp: cliques of thousands of edges, most never looked at. So a graph keeps its
    sites, numbers their nodes when first asked (``_Numbered``: per (arm, grasp), the nodes
    that have it), and a search looks at a node's neighbours only when it reaches the node.
    Nodes and edges are those of the module docstring; ``edges`` lists them, and
    ``to_networkx`` builds the same graph in networkx to draw or inspect.

    Neighbours come in the order networkx's adjacency would hold them had the sites been
    added one by one, in increasing index, as edges: the hub; the transfers to earlier
    sites; the site's hand-overs; the transfers to later sites. ``shortest_path`` is
    networkx's bidirectional Dijkstra on that order, so both find the same path among
    equally light ones (``tests/test_graph.py`` checks it against networkx).
    """

    def __init__(self, sites: list[Site] | None = None):
        self.sites: dict[int, Site] = {}
        self._unrecorded: int | None = None  # the site added without being recorded, if any
        self._removed: dict[tuple, set] = {}  # node -> neighbours whose edge was removed
        self._numbering: _Numbered | None = None  # the nodes numbered, until a site is added or removed
        for i, site in enumerate(sites or []):
            self.add_site(i, site)

    def add_site(self, i: int, site: Site, record: bool = True) -> None:
        """Add site i (greater than every site's index so far): its nodes, its hub or hand-overs,
        and transfers to the sites already recorded. A site added with ``record`` False is not
        recorded for others and must stay the last until removed (the mixed planner tries
        hand-over sites one at a time at one index)."""
        if self.sites and i <= next(reversed(self.sites)):
            raise ValueError(f"site {i} does not come after the sites already in the graph")
        if self._unrecorded is not None:
            raise ValueError("a site added with record=False must be the last one (remove it first)")
        self.sites[i] = site
        if not record:
            self._unrecorded = i
        self._numbering = None

    def sites_with(self, arm: str, grasp: int) -> list[int]:
        """The recorded sites where the arm reaches the grasp, in increasing index."""
        return self._numbered().sites_with(arm, int(grasp))

    def remove_site(self, i: int) -> None:
        """Remove site i, its nodes and every edge to them (only a site added with ``record`` False)."""
        if i != self._unrecorded:
            raise ValueError(f"site {i} was recorded: only a site added with record=False can be removed")
        del self.sites[i]
        self._unrecorded, self._numbering = None, None
        for node in [u for u in self._removed if u[1] == i]:
            for other in self._removed.pop(node):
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

    def neighbours(self, node: tuple) -> list[tuple]:
        """(neighbour, weight, kind) of a node, in networkx's adjacency order (see the class)."""
        ix = self._numbered()
        us, ws = ix.neighbours(ix.node_id(node), *self._removed_codes(ix))
        # A hub's edges weigh 0.5; a grasp's other edges go to its own site (hand-overs) or another (transfers).
        return [(ix.node(u), w, "transit" if w == 0.5 else "handover" if int(ix.node_site[u]) == node[1] else "transfer")
                for u, w in zip(us.tolist(), ws.tolist())]

    def nodes(self) -> list[tuple]:
        """Every node: each tabletop site's hub, then its grasp nodes, site by site."""
        ix = self._numbered()
        return [ix.node(k) for k in range(ix.n)]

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
        path among equally light ones is networkx's. It runs compiled, over the nodes numbered
        (``planners.graph_search``).
        """
        if source not in self or target not in self:
            return None
        if source == target:
            return [source]
        ix = self._numbered()
        path = ix.search(ix.node_id(source), ix.node_id(target), *self._removed_codes(ix))
        return [ix.node(k) for k in path.tolist()] if len(path) else None

    def _numbered(self) -> _Numbered:
        if self._numbering is None:
            self._numbering = _Numbered(self.sites, self._unrecorded)
        return self._numbering

    def _removed_codes(self, ix: _Numbered) -> tuple[np.ndarray, np.ndarray]:
        return ix.removed_codes((u, v) for u, vs in self._removed.items() if u in self for v in vs if v in self)


class _Numbered:
    """A graph's nodes numbered, and its edges as the arrays ``planners.graph_search`` reads (see there).

    Nodes are numbered in ``RegraspGraph.nodes``' order: per site (increasing index) its hub, if
    it is on the table, then its grasp nodes arm by arm in the site's order. Keys number (arm,
    grasp) pairs: arm index times ``width`` (the largest grasp + 1) plus the grasp.
    """

    def __init__(self, sites: dict, unrecorded: int | None):
        from . import graph_search

        self._kernels = graph_search
        self._sites = sites
        self.arms: list[str] = []
        self.first: dict[int, int] = {}  # site -> its first node
        self.arm_first: dict[tuple, int] = {}  # (site, arm) -> its first grasp node
        n, n_recorded = 0, None
        chunks = [np.zeros((4, 0), np.int64)]  # rows: site, arm index (-1: hub), grasp, the site's hub
        hubs = []
        for i, site in sites.items():
            if i == unrecorded:
                n_recorded = n
            self.first[i] = n
            hub = n if site.on_table else -1
            if site.on_table:
                chunks.append(np.array([[i], [-1], [-1], [-1]]))
                n += 1
            for arm, grasps in site.grasps.items():
                if arm not in self.arms:
                    self.arms.append(arm)
                self.arm_first[(i, arm)] = n
                grasps = np.asarray(grasps, dtype=np.int64)
                chunks.append(np.stack([np.full(len(grasps), i), np.full(len(grasps), self.arms.index(arm)),
                                        grasps, np.full(len(grasps), hub)]))
                n += len(grasps)
            hubs.append((hub, n - hub - 1))
        self.n = n
        self.n_recorded = n if n_recorded is None else n_recorded
        self.node_site, self.node_arm, self.node_grasp, site_hub = np.concatenate(chunks, axis=1).astype(np.int64)
        hub_count = np.zeros(n, np.int64)
        for hub, count in hubs:
            if hub >= 0:
                hub_count[hub] = count
        self.width = int(self.node_grasp.max()) + 1 if n else 1
        keys = max(len(self.arms), 1) * self.width
        grasp_nodes = self.node_arm >= 0
        node_key = np.where(grasp_nodes, self.node_arm * self.width + self.node_grasp, -1)
        recorded = np.flatnonzero(grasp_nodes[:self.n_recorded])
        key_nodes = recorded[np.argsort(node_key[recorded], kind="stable")]
        self.key_sites = self.node_site[key_nodes]
        self.key_start = np.concatenate([[0], np.cumsum(np.bincount(node_key[recorded], minlength=keys))])
        extra_of_key = np.full(keys, -1, np.int64)
        extra = np.flatnonzero(grasp_nodes[self.n_recorded:]) + self.n_recorded
        extra_of_key[node_key[extra]] = extra
        # Hand-over partners: a right grasp's in the left's order, a left grasp's in the right's (as networkx
        # adds the edges, row by row of the site's blocked pairs).
        pairs = [np.zeros((2, 0), np.int64)]
        for i, site in sites.items():
            if site.blocked is not None:
                x, y = np.nonzero(~site.blocked)
                r, l = self.arm_first[(i, "right")] + x, self.arm_first[(i, "left")] + y
                pairs += [np.stack([r, l]), np.stack([l, r])]
        pairs = np.concatenate(pairs, axis=1)
        partner_nodes = np.ascontiguousarray(pairs[1][np.argsort(pairs[0], kind="stable")])
        partner_start = np.concatenate([[0], np.cumsum(np.bincount(pairs[0], minlength=n))])
        self.arrays = (self.node_site, node_key, site_hub, hub_count, self.key_start, key_nodes, self.key_sites,
                       extra_of_key, self.n_recorded, partner_start, partner_nodes)

    def search(self, source: int, target: int, removed: np.ndarray, has_removed: np.ndarray) -> np.ndarray:
        """The lightest path between two nodes (numbers), empty if there is none."""
        return self._kernels.bidirectional_dijkstra(source, target, *self.arrays, removed, has_removed)

    def neighbours(self, v: int, removed: np.ndarray, has_removed: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Node v's neighbours (numbers) and the edges' weights, in the search's order."""
        out_u, out_w = np.empty(self.n, np.int64), np.empty(self.n)
        k = self._kernels.neighbours(v, *self.arrays, removed, has_removed, out_u, out_w)
        return out_u[:k], out_w[:k]

    def sites_with(self, arm: str, grasp: int) -> list[int]:
        """The recorded sites where the arm reaches the grasp, in increasing index."""
        if arm not in self.arms or not 0 <= grasp < self.width:
            return []
        key = self.arms.index(arm) * self.width + grasp
        return self.key_sites[self.key_start[key]:self.key_start[key + 1]].tolist()

    def node_id(self, node: tuple) -> int:
        """The number of a node of the graph."""
        if node[0] == "hub":
            return self.first[node[1]]
        _, i, arm, g = node
        return self.arm_first[(i, arm)] + self._sites[i].slot(arm, g)

    def node(self, k: int) -> tuple:
        """The node numbered k."""
        i = int(self.node_site[k])
        if self.node_arm[k] < 0:
            return ("hub", i)
        return ("grasp", i, self.arms[int(self.node_arm[k])], int(self.node_grasp[k]))

    def removed_codes(self, pairs) -> tuple[np.ndarray, np.ndarray]:
        """Removed edges (pairs of nodes of the graph, both directions) as sorted codes u * n + v, and which
        nodes have any (n,)."""
        codes = np.array(sorted(self.node_id(u) * self.n + self.node_id(v) for u, v in pairs), dtype=np.int64)
        has = np.zeros(self.n, np.bool_)
        has[codes // max(self.n, 1)] = True
        return codes, has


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
