"""The regrasp graph: typed nodes and edges over sites, and search-and-trim."""

from __future__ import annotations

import numpy as np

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
