"""The arm-count predictor's dataset: per task, what the predictor sees and how each planner did.

Built from a comparison run's results table (``regrasp_gym.experiment``): one row per task
(object, initial placement, goal placement, trial) and its yaws (rad), with the task's features
(``agents.features``), an index into per-(object, placement) point clouds, and for each
planner its success, planning time, robot time, failure reason and number of steps. Stored as one NPZ
beside a JSON of its configuration and the feature version.

A run with several planner seeds per task (``regrasp compare --planner-seeds K``) also gives,
per planner, ``{planner}_success_seeds``, ``_execution_time_seeds`` and ``_steps_seeds`` of
shape (tasks, K); the plain arrays are those of the first seed, as a one-seed run has them.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from planners.objects import load_object
from planners.prepare import prepare_object

from .features import FEATURE_VERSION, FEATURES, object_context, placement_cloud, task_features

TASK_KEY = ("object", "init", "goal", "trial")


def build_dataset(results_dir, out, cloud_points: int = 256) -> dict:
    """Write the dataset of a comparison run's results to ``out`` (.npz, with a .json beside it); its arrays."""
    from regrasp_gym.experiment import CONFIG, RESULTS, read_results

    results_dir, out = Path(results_dir), Path(out)
    config = json.loads((results_dir / CONFIG).read_text())["config"]
    rows = read_results(results_dir / RESULTS)
    planners = list(config["planners"])
    objects = list(config["objects"])
    seeds = int(config.get("planner_seeds", 1))
    runs: dict[tuple, dict] = {}  # task -> (planner, repeat) -> row
    for r in rows:
        runs.setdefault(tuple(r[k] for k in TASK_KEY), {})[(r["planner"], r["repeat"])] = r
    # Complete tasks only: every planner with every seed.
    keys = sorted(k for k, v in runs.items() if all((p, s) in v for p in planners for s in range(seeds)))
    tasks = {k: {p: runs[k][(p, 0)] for p in planners} for k in keys}
    clouds, cloud_index, features = [], {}, []
    prepared = {}
    for name in objects:
        prepared[name] = prepare_object(load_object(name))
    contexts = {name: object_context(p) for name, p in prepared.items()}
    for key in keys:
        name, i, j, _ = key
        for k in (i, j):
            if (name, k) not in cloud_index:
                cloud_index[(name, k)] = len(clouds)
                clouds.append(placement_cloud(prepared[name], k, cloud_points, seed=k))
        r = tasks[key][planners[0]]
        features.append(task_features(contexts[name], i, j, r["init_yaw"], r["goal_yaw"]))
    arrays = {
        "object": np.array([objects.index(k[0]) for k in keys], dtype=np.int64),
        "init": np.array([k[1] for k in keys], dtype=np.int64),
        "goal": np.array([k[2] for k in keys], dtype=np.int64),
        "trial": np.array([k[3] for k in keys], dtype=np.int64),
        "init_yaw": np.array([tasks[k][planners[0]]["init_yaw"] for k in keys], dtype=np.float64),
        "goal_yaw": np.array([tasks[k][planners[0]]["goal_yaw"] for k in keys], dtype=np.float64),
        "features": np.array(features, dtype=np.float64).reshape(len(keys), len(FEATURES)),
        "init_cloud": np.array([cloud_index[(k[0], k[1])] for k in keys], dtype=np.int64),
        "goal_cloud": np.array([cloud_index[(k[0], k[2])] for k in keys], dtype=np.int64),
        "clouds": np.array(clouds, dtype=np.float32).reshape(len(clouds), cloud_points, 3),
        "object_names": np.array(objects, dtype=str),
        "planners": np.array(planners, dtype=str),
    }
    for p in planners:
        arrays[f"{p}_success"] = np.array([tasks[k][p]["success"] for k in keys], dtype=bool)
        arrays[f"{p}_planning_time"] = np.array([tasks[k][p]["planning_time"] for k in keys])
        arrays[f"{p}_execution_time"] = np.array([tasks[k][p]["execution_time"] for k in keys])
        arrays[f"{p}_failure"] = np.array([tasks[k][p]["failure"] for k in keys], dtype=str)
        arrays[f"{p}_steps"] = np.array([tasks[k][p]["steps"] for k in keys], dtype=np.int64)
        if seeds > 1:
            for column, kind in (("success", bool), ("execution_time", np.float64), ("steps", np.int64)):
                arrays[f"{p}_{column}_seeds"] = np.array(
                    [[runs[k][(p, s)][column] for s in range(seeds)] for k in keys], dtype=kind).reshape(-1, seeds)
    out.parent.mkdir(parents=True, exist_ok=True)
    np.savez_compressed(out, **arrays)
    meta = {"feature_version": FEATURE_VERSION, "features": list(FEATURES), "cloud_points": cloud_points,
            "tasks": len(keys), "planner_seeds": seeds, "results": str(results_dir), "config": config}
    out.with_suffix(".json").write_text(json.dumps(meta, indent=2))
    return arrays


def load_dataset(path) -> tuple[dict, dict]:
    """The arrays and the metadata of a dataset; refuses one of another feature version."""
    path = Path(path)
    meta = json.loads(path.with_suffix(".json").read_text())
    if meta.get("feature_version") != FEATURE_VERSION:
        raise ValueError(f"{path} holds features of version {meta.get('feature_version')}, this code reads "
                         f"version {FEATURE_VERSION}: collect it again")
    with np.load(path, allow_pickle=False) as z:
        return {k: z[k] for k in z.files}, meta
