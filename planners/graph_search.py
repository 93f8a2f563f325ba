"""The regrasp graph's shortest path over integer arrays: networkx's bidirectional Dijkstra, compiled.

One job: ``RegraspGraph.shortest_path`` numbers the graph's nodes and hands the search to
``bidirectional_dijkstra`` here, which runs it in machine code (numba), where the Python
search paid a generator step, a tuple and a few dict lookups per edge it looked at (tens of
thousands per search on the single-arm planner's graph). The algorithm is networkx's, step
for step (the two searches take turns; ties in the heap go to the node pushed first), on
the neighbours in ``RegraspGraph.neighbours``' order, so it finds the same path among
equally light ones: the weights are 0.5 and 1, whose sums are exact in floating point.
``tests/test_graph.py`` checks it against networkx. Without numba the same function runs as
Python.

The graph, as ``RegraspGraph`` numbers it (n nodes: each site's hub, if it is on the table,
then its grasp nodes arm by arm, sites in increasing index; a site added without being
recorded last):

- ``node_site`` (n,): the node's site index; ``node_key`` (n,): -1 for a hub, else its
  (arm, grasp) key; ``site_hub`` (n,): the hub of the node's site, or -1;
- a hub's neighbours are the grasp nodes ``hub + 1 .. hub + hub_count[hub]``;
- ``key_start`` (K + 1,), ``key_nodes``: per key, the recorded grasp nodes that have it in
  increasing site order (CSR), and ``key_sites`` their sites; ``extra_of_key`` (K,): the
  unrecorded site's node with that key, or -1; nodes from ``n_recorded`` on are unrecorded;
- ``partner_start`` (n + 1,), ``partner_nodes``: each grasp node's hand-over partners (CSR);
- ``removed``: the removed edges as sorted codes ``u * n + v`` (both directions), and
  ``has_removed`` (n,) whether a node has any.
"""

from __future__ import annotations

from heapq import heappop, heappush

import numpy as np

try:
    from numba import njit
except ImportError:  # the same search, run as Python
    def njit(**_):
        return lambda f: f

HUB_WEIGHT, EDGE_WEIGHT = 0.5, 1.0  # transit; transfer and hand-over


@njit(cache=True)
def _gone(v, u, n, removed, has_removed):
    """Whether the edge v-u was removed."""
    if not has_removed[v]:
        return False
    code = v * n + u
    k = np.searchsorted(removed, code)
    return k < len(removed) and removed[k] == code


@njit(cache=True)
def neighbours(v, node_site, node_key, site_hub, hub_count, key_start, key_nodes, key_sites, extra_of_key,
                n_recorded, partner_start, partner_nodes, removed, has_removed, out_u, out_w):
    """Fill out_u, out_w with v's neighbours and edge weights, in ``RegraspGraph.neighbours``' order; their number."""
    n = len(node_site)
    k = 0
    key = node_key[v]
    if key < 0:  # a hub: its site's grasp nodes
        for u in range(v + 1, v + 1 + hub_count[v]):
            if not _gone(v, u, n, removed, has_removed):
                out_u[k], out_w[k] = u, HUB_WEIGHT
                k += 1
        return k
    i = node_site[v]
    h = site_hub[v]
    if h >= 0 and not _gone(v, h, n, removed, has_removed):
        out_u[k], out_w[k] = h, HUB_WEIGHT
        k += 1
    lo, hi = key_start[key], key_start[key + 1]
    for a in range(lo, hi):  # transfers to earlier sites
        if key_sites[a] < i:
            u = key_nodes[a]
            if not _gone(v, u, n, removed, has_removed):
                out_u[k], out_w[k] = u, EDGE_WEIGHT
                k += 1
    for a in range(partner_start[v], partner_start[v + 1]):  # hand-overs
        u = partner_nodes[a]
        if not _gone(v, u, n, removed, has_removed):
            out_u[k], out_w[k] = u, EDGE_WEIGHT
            k += 1
    for a in range(lo, hi):  # transfers to later sites
        if key_sites[a] > i:
            u = key_nodes[a]
            if not _gone(v, u, n, removed, has_removed):
                out_u[k], out_w[k] = u, EDGE_WEIGHT
                k += 1
    if v < n_recorded:  # the unrecorded site comes after every recorded one
        u = extra_of_key[key]
        if u >= 0 and not _gone(v, u, n, removed, has_removed):
            out_u[k], out_w[k] = u, EDGE_WEIGHT
            k += 1
    return k


@njit(cache=True)
def bidirectional_dijkstra(source, target, node_site, node_key, site_hub, hub_count, key_start, key_nodes, key_sites,
                           extra_of_key, n_recorded, partner_start, partner_nodes, removed, has_removed):
    """The lightest path (node numbers, source first) from source to target, or an empty array if there is none
    (source != target). The graph's arrays are described in the module docstring."""
    n = len(node_site)
    done = np.zeros((2, n), np.bool_)
    seen = np.full((2, n), np.inf)  # the tentative distances
    pred = np.full((2, n), -1, np.int64)
    out_u = np.empty(n, np.int64)
    out_w = np.empty(n, np.float64)
    seen[0, source] = 0.0
    seen[1, target] = 0.0
    forward = [(0.0, 0, source)]
    backward = [(0.0, 1, target)]
    pushed = 2
    final, meet, direction = np.inf, -1, 1
    while len(forward) > 0 and len(backward) > 0:
        direction = 1 - direction
        fringe = forward if direction == 0 else backward
        d, _, v = heappop(fringe)
        if done[direction, v]:
            continue
        done[direction, v] = True
        if done[1 - direction, v]:
            length = 0
            node = meet
            while node >= 0:
                length += 1
                node = pred[0, node]
            node = pred[1, meet]
            while node >= 0:
                length += 1
                node = pred[1, node]
            path = np.empty(length, np.int64)
            node, k = meet, 0
            while node >= 0:
                k += 1
                node = pred[0, node]
            node, j = meet, k - 1
            while node >= 0:
                path[j] = node
                j -= 1
                node = pred[0, node]
            node = pred[1, meet]
            while node >= 0:
                path[k] = node
                k += 1
                node = pred[1, node]
            return path
        m = neighbours(v, node_site, node_key, site_hub, hub_count, key_start, key_nodes, key_sites, extra_of_key,
                        n_recorded, partner_start, partner_nodes, removed, has_removed, out_u, out_w)
        other = 1 - direction
        for a in range(m):
            u = out_u[a]
            du = d + out_w[a]
            if done[direction, u]:
                continue
            if du < seen[direction, u]:
                seen[direction, u] = du
                heappush(fringe, (du, pushed, u))
                pushed += 1
                pred[direction, u] = v
                if seen[other, u] < np.inf and final > du + seen[other, u]:
                    final, meet = du + seen[other, u], u
    return np.empty(0, np.int64)
