"""Grasp and placement planning per object: counts, cold planning time, cached load time.

    python benchmarks/bench_grasps.py

The built-in objects and the CAD-like part (``regrasp objects --cad-part``, millimetres,
loaded with scale 0.001). Mesh load: reading the mesh and its convex pieces and validating
them; for the CAD part the first load includes coacd's decomposition, the second takes it
from the disk cache. Cold: grasps and placements planned from scratch into an empty cache.
Cached: the same call again, loading the entries from disk (the best of five loads).
"""

from __future__ import annotations

import os
import tempfile
import time
from pathlib import Path

import numpy as np

from planners.cad_part import write_cad_part
from planners.objects import BUILTIN_OBJECTS, load_object
from planners.prepare import prepare_object


def main() -> None:
    print("| object | triangles | grasps | contact pairs | placements | grasps at the 4 most stable | mesh load (s) "
          "| second load (s) | cold planning (s) | cached load (ms) |")
    print("|---|---:|---:|---:|---:|---|---:|---:|---:|---:|")
    with tempfile.TemporaryDirectory() as cache:
        os.environ["REGRASP_GYM_CACHE"] = cache
        cad = write_cad_part(Path(cache) / "cad_box.stl")
        for name in (*BUILTIN_OBJECTS, str(cad)):
            scale = 0.001 if name == str(cad) else 1.0
            t = time.perf_counter()
            obj = load_object(name, scale=scale)
            load_s = time.perf_counter() - t
            t = time.perf_counter()
            load_object(name, scale=scale)
            again_s = time.perf_counter() - t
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
            top = ", ".join(str(len(g)) for g in cold.placements.grasps[:4])
            print(f"| {obj.name} | {len(obj.mesh.faces):,} | {len(cold.grasps)} | {pairs} | {len(cold.placements)} | "
                  f"{top} | {load_s:.2f} | {again_s:.2f} | {cold_s:.2f} | {min(loads) * 1e3:.1f} |")


if __name__ == "__main__":
    main()
