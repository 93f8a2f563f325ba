"""Grasp and placement planning per built-in object: counts, cold planning time, cached load time.

    python benchmarks/bench_grasps.py

Mesh load: reading the shipped mesh and convex pieces and validating them. Cold: grasps
and placements planned from scratch into an empty cache. Cached: the same call again,
loading the entries from disk (the best of five loads).
"""

from __future__ import annotations

import os
import tempfile
import time

import numpy as np

from planners.objects import BUILTIN_OBJECTS, load_object
from planners.prepare import prepare_object


def main() -> None:
    print("| object | grasps | contact pairs | placements | mesh load and checks (ms) | cold planning (s) "
          "| cached load (ms) |")
    print("|---|---:|---:|---:|---:|---:|---:|")
    with tempfile.TemporaryDirectory() as cache:
        os.environ["REGRASP_GYM_CACHE"] = cache
        for name in BUILTIN_OBJECTS:
            t = time.perf_counter()
            obj = load_object(name)
            load_s = time.perf_counter() - t
            t = time.perf_counter()
            cold = prepare_object(obj)
            cold_s = time.perf_counter() - t
            assert not cold.loaded
            loads = []
            for _ in range(5):
                t = time.perf_counter()
                warm = prepare_object(obj)
                loads.append(time.perf_counter() - t)
                assert warm.loaded
            pairs = len(np.unique(cold.grasps.pair))
            print(f"| {name} | {len(cold.grasps)} | {pairs} | {len(cold.placements)} | {load_s * 1e3:.0f} | {cold_s:.2f} | "
                  f"{min(loads) * 1e3:.1f} |")


if __name__ == "__main__":
    main()
