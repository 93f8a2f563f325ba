"""The regrasp graph's search against networkx's, on the single-arm planner's own graphs, one run.

    python benchmarks/bench_graph.py [--tasks 5] [--researches 10] [--seed 0] [--objects t_tube l_block box_part]

For each object, ``--tasks`` random tasks at the work spot; each task's graph is the one
the single-arm planner searches (its initial and goal sites, then every placement at every
yaw bin; grasps, placements and IK loaded from the disk cache). On each graph, search and
trim as the planner runs it: the shortest path from the start hub to the goal hub, then
``--researches`` times one edge of the last path removed and the search repeated (the
edge to remove drawn by the seed), on our graph (``planners.graph.RegraspGraph``: implicit
edges, its nodes numbered on the first search, the search compiled) and on the same graph
built in networkx (``to_networkx``; its bidirectional Dijkstra, ``networkx.shortest_path``),
each path checked equal. Times per graph: building the graph (ours keeps the sites;
networkx adds the nodes and edges, listed beforehand), then all its searches (ours numbers
the nodes on the first). The compiled search is loaded (or compiled) before the first graph.
"""

from __future__ import annotations

import argparse
import sys
import time

import numpy as np

from arguments import object_source
from planners.graph import GOAL, START, build_graph
from planners.objects import BUILTIN_OBJECTS, load_object
from planners.prepare import prepare_object
from planners.regrasp import SingleArmPlanner
from planners.tasks import Task


def _searches(shortest, remove, rng: np.random.Generator, researches: int) -> list:
    """The paths of one search and ``researches`` re-searches, an edge of each path removed in between."""
    paths = []
    for _ in range(researches + 1):
        path = shortest()
        paths.append(path)
        if path is None:
            break
        k = int(rng.integers(len(path) - 1))
        remove(path[k], path[k + 1])
    return paths


def main() -> None:
    import networkx as nx

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--tasks", type=int, default=5)
    ap.add_argument("--researches", type=int, default=10)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--objects", nargs="+", type=object_source, default=list(BUILTIN_OBJECTS))
    args = ap.parse_args()
    if args.tasks < 1 or args.researches < 0:
        ap.error("--tasks must be at least 1 and --researches at least 0")

    def nx_path(G):
        try:
            return nx.shortest_path(G, START, GOAL, weight="weight")
        except nx.NetworkXNoPath:
            return None

    warm = False
    print("| object | graphs | nodes | edges | searches | ours: build (ms) | ours: searches (ms) "
          "| networkx: build (ms) | networkx: searches (ms) | searches speed-up | same paths |")
    print("|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---|")
    for name in args.objects:
        prepared = prepare_object(load_object(name))
        planner = SingleArmPlanner(prepared)
        rng = np.random.default_rng(args.seed)
        n = len(prepared.placements)
        rows, same = [], True
        for k in range(args.tasks):
            print(f"{name}: graph {k + 1}/{args.tasks}", file=sys.stderr, flush=True)
            task = Task(int(rng.integers(n)), int(rng.integers(n)), float(rng.uniform(-np.pi, np.pi)),
                        float(rng.uniform(-np.pi, np.pi)))
            sites = planner.task_sites(task, np.random.default_rng(k))
            draw = int(rng.integers(2**31))
            if not warm:
                build_graph(sites).shortest_path()  # numba's compiled search loaded from its cache
                warm = True
            t0 = time.perf_counter()
            ours = build_graph(sites)
            t1 = time.perf_counter()
            mine = _searches(ours.shortest_path, ours.remove_edge, np.random.default_rng(draw), args.researches)
            t2 = time.perf_counter()
            fresh = build_graph(sites)
            nodes, edges = fresh.nodes(), list(fresh.edges(data=True))
            t3 = time.perf_counter()
            theirs = nx.Graph()
            theirs.add_nodes_from(nodes)
            theirs.add_edges_from(edges)
            t4 = time.perf_counter()
            nxs = _searches(lambda: nx_path(theirs), theirs.remove_edge, np.random.default_rng(draw), args.researches)
            t5 = time.perf_counter()
            same &= mine == nxs
            rows.append((theirs.number_of_nodes(), theirs.number_of_edges(), len(mine), t1 - t0, t2 - t1, t4 - t3,
                         t5 - t4))
        r = np.array(rows, dtype=float)
        m = r.mean(axis=0)
        print(f"| {name} | {len(rows)} | {m[0]:.0f} | {m[1]:.0f} | {int(r[:, 2].sum())} | {m[3] * 1e3:.2f} "
              f"| {m[4] * 1e3:.2f} | {m[5] * 1e3:.0f} | {m[6] * 1e3:.1f} | {r[:, 6].sum() / r[:, 4].sum():.0f}x "
              f"| {'yes' if same else 'NO'} |", flush=True)


if __name__ == "__main__":
    main()
