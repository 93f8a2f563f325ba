"""The regrasp graph: typed nodes and edges over sites, and search-and-trim."""

from __future__ import annotations

import numpy as np
import pytest

from planners.graph import GOAL, START, Site, build_graph, new_plan, search
from planners.tasks import Plan


def _site(on_table: bool, grasps: dict, blocked=None) -> Site:
    s = Site(np.eye(4), on_table, placement=0 if on_table else -1, handover=-1 if on_table else 0)
    for arm, g in grasps.items():
        z = np.zeros((len(g), 6))
        s.add(arm, g, z, z, z)
    s.blocked = blocked
    return s


def test_nodes_and_edges_are_typed_as_the_paper_builds_them():
    start = _site(True, {"right": [0, 1]})
    goal = _site(True, {"right": [1], "left": [2]})
    air = _site(False, {"right": [1], "left": [2, 3]}, blocked=np.array([[False, True]]))
    G = build_graph([start, goal, air])
    kinds = {}
    for u, v, d in G.edges(data=True):
        kinds.setdefault(d["kind"], set()).add(frozenset((u, v)))
    # A hub joins each tabletop site's grasps; the air site has no hub.
    assert kinds["transit"] == {frozenset((("hub", 0), ("grasp", 0, "right", 0))),
                                frozenset((("hub", 0), ("grasp", 0, "right", 1))),
                                frozenset((("hub", 1), ("grasp", 1, "right", 1))),
                                frozenset((("hub", 1), ("grasp", 1, "left", 2)))}
    # The same arm's grasp at two sites is a transfer: right 1 at all three, left 2 at the goal and in the air.
    assert kinds["transfer"] == {frozenset((("grasp", 0, "right", 1), ("grasp", 1, "right", 1))),
                                 frozenset((("grasp", 0, "right", 1), ("grasp", 2, "right", 1))),
                                 frozenset((("grasp", 1, "right", 1), ("grasp", 2, "right", 1))),
                                 frozenset((("grasp", 1, "left", 2), ("grasp", 2, "left", 2)))}
    # Hand-overs between the pairs the hands allow: right 1 with left 2 (right 1 with left 3 is blocked).
    assert kinds["handover"] == {frozenset((("grasp", 2, "right", 1), ("grasp", 2, "left", 2)))}
    assert ("hub", 2) not in G


def test_search_removes_each_failing_edge_and_searches_again():
    start, goal = _site(True, {"right": [0, 1, 2]}), _site(True, {"right": [0, 1, 2]})
    G = build_graph([start, goal])
    failing = {0, 1}  # the transfers of grasps 0 and 1 cannot be realised; grasp 2's can
    tried = []

    def realise(path, memo):
        g = path[1][3]
        tried.append(g)
        return ([], (path[1], path[2])) if g in failing else (["steps of grasp 2"], None)

    plan, removed = new_plan(), set()
    assert search(G, realise, plan, deadline=float("inf"), removed=removed) == ["steps of grasp 2"]
    assert plan.failure is None and plan.researches == 2 and sorted(tried) == [0, 1, 2]
    assert {frozenset(e) for e in removed} == {frozenset((("grasp", 0, "right", g), ("grasp", 1, "right", g)))
                                               for g in (0, 1)}
    # With every transfer failing there is no path left.
    plan = new_plan()
    assert search(build_graph([start, goal]), lambda p, m: ([], (p[1], p[2])), plan, float("inf")) is None
    assert plan.failure == "no_path" and plan.researches == 3
    plan = new_plan()
    assert search(build_graph([start, goal]), realise, plan, deadline=0.0) is None and plan.failure == "timeout"
    assert START in G and GOAL in G


def test_a_plan_nobody_planned_has_not_succeeded():
    assert not Plan().success and Plan().failure == "not_planned"


def _networkx_graph(sites: list, unrecorded: Site | None = None):
    """The graph built edge by edge in networkx, as release 0.1 built it: the oracle for RegraspGraph."""
    nx = pytest.importorskip("networkx")
    G, where = nx.Graph(), {}

    def add(i, site, where):
        if site.on_table:
            G.add_node(("hub", i))
        for arm, grasps in site.grasps.items():
            for g in grasps:
                node = ("grasp", i, arm, int(g))
                G.add_node(node)
                if site.on_table:
                    G.add_edge(("hub", i), node, weight=0.5, kind="transit")
                at = where.setdefault((arm, int(g)), [])
                G.add_edges_from(((("grasp", j, arm, int(g)), node) for j in at), weight=1.0, kind="transfer")
                at.append(i)
        if site.blocked is not None:
            r, l = site.grasps["right"], site.grasps["left"]
            a, b = np.nonzero(~site.blocked)
            G.add_edges_from(((("grasp", i, "right", int(r[x])), ("grasp", i, "left", int(l[y])))
                              for x, y in zip(a, b)), weight=1.0, kind="handover")

    for i, site in enumerate(sites):
        add(i, site, where)
    if unrecorded is not None:
        add(len(sites), unrecorded, {k: list(v) for k, v in where.items()})
    return G


def _random_sites(rng, n_table: int, n_air: int, n_grasps: int = 12) -> list:
    sites = []
    for k in range(n_table + n_air):
        grasps = {arm: np.sort(rng.choice(n_grasps, rng.integers(1, n_grasps), replace=False))
                  for arm in ("right", "left") if k >= n_table or rng.random() < 0.7}
        if k >= n_table:
            blocked = rng.random((len(grasps["right"]), len(grasps["left"]))) < 0.6
        sites.append(_site(k < n_table, grasps, blocked if k >= n_table else None))
    return sites


@pytest.mark.parametrize("seed", range(40))
def test_the_implicit_graph_is_networkx_graph_and_finds_its_paths(seed):
    nx = pytest.importorskip("networkx")
    rng = np.random.default_rng(seed)
    sites = _random_sites(rng, int(rng.integers(2, 7)), int(rng.integers(0, 3)), n_grasps=int(rng.integers(3, 25)))
    extra = _random_sites(rng, 0, 1)[0] if seed % 2 else None  # the mixed planner's unrecorded hand-over
    ours = build_graph(sites)
    if extra is not None:
        ours.add_site(len(sites), extra, record=False)
    theirs = _networkx_graph(sites, extra)

    def edge(u, v, d):
        return frozenset((u, v)), d["kind"], d["weight"]

    assert {edge(*e) for e in ours.edges(data=True)} == {edge(*e) for e in theirs.edges(data=True)}
    assert ours.nodes() == list(theirs.nodes) and all(n in ours for n in theirs.nodes)
    # Neighbours in networkx's adjacency order: the order its search breaks ties in.
    for node in theirs.nodes:
        assert [u for u, _, _ in ours.neighbours(node)] == list(theirs.adj[node])
    for arm in ("right", "left"):
        for g in range(-1, 26):
            assert ours.sites_with(arm, g) == [i for i in range(len(sites)) if ("grasp", i, arm, g) in theirs]
    # Search and trim: the same path every time (ties included), until both have none.
    for _ in range(40):
        try:
            expected = nx.shortest_path(theirs, START, GOAL, weight="weight")
        except nx.NetworkXNoPath:
            expected = None
        assert ours.shortest_path(START, GOAL) == expected
        if expected is None:
            break
        k = int(rng.integers(len(expected) - 1))
        ours.remove_edge(expected[k], expected[k + 1])
        theirs.remove_edge(expected[k], expected[k + 1])
    if extra is not None:  # the hand-over leaves no node or edge behind
        ours.remove_site(len(sites))
        theirs.remove_nodes_from([n for n in list(theirs.nodes) if n[1] == len(sites)])
        assert {edge(*e) for e in ours.edges(data=True)} == {edge(*e) for e in theirs.edges(data=True)}


def test_the_search_runs_as_python_where_numba_is_missing(monkeypatch):
    """The compiled search's own Python (what runs without numba) finds the same paths."""
    from planners import graph_search

    compiled = {}
    for seed in range(6):
        G = build_graph(_random_sites(np.random.default_rng(seed), 5, 2))
        compiled[seed] = []
        while (path := G.shortest_path()) is not None:
            compiled[seed].append(path)
            G.remove_edge(path[1], path[2])
    for name in ("bidirectional_dijkstra", "neighbours", "_gone"):
        kernel = getattr(graph_search, name)
        monkeypatch.setattr(graph_search, name, getattr(kernel, "py_func", kernel))
    for seed, paths in compiled.items():
        G = build_graph(_random_sites(np.random.default_rng(seed), 5, 2))
        python = []
        while (path := G.shortest_path()) is not None:
            python.append(path)
            G.remove_edge(path[1], path[2])
        assert python == paths
    assert sum(len(p) for p in compiled.values()) >= 6
