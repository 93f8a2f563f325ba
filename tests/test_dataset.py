"""Rollout collection over the object family, and the arm-count predictor's dataset."""

from __future__ import annotations

import json

import numpy as np
import pytest

from agents.dataset import load_dataset
from agents.features import FEATURES
from regrasp_gym.experiment import RESULTS, read_results

# Its module fixture is costly: the whole module runs on one test worker (and in the slow tier).
pytestmark = [pytest.mark.slow, pytest.mark.xdist_group("test_dataset")]


@pytest.fixture(scope="module")
def collected(tmp_path_factory, cache, train_script):
    collect_rollouts = train_script("collect_rollouts")
    out = tmp_path_factory.mktemp("rollouts")
    path = collect_rollouts.main(["--family", "2", "--trials", "1", "--placements", "stable", "--max-placements",
                                  "2", "--workers", "1", "--out", str(out), "--no-progress"])
    return out, path


def test_collection_stores_every_task_with_its_features_and_outcomes(collected):
    out, path = collected
    arrays, meta = load_dataset(path)
    n = 2 * 2 * 2  # objects x cells x trials
    assert meta["tasks"] == n and meta["features"] == list(FEATURES)
    assert arrays["features"].shape == (n, len(FEATURES)) and np.isfinite(arrays["features"]).all()
    assert len(list((out / "objects").glob("*.stl"))) == 2
    f = {name: arrays["features"][:, k] for k, name in enumerate(FEATURES)}
    same = arrays["init"] == arrays["goal"]
    np.testing.assert_array_equal(f["same_placement"], same)
    # Into the same placement every grasp carries over and nothing turns.
    np.testing.assert_allclose(f["shared_grasps"][same], f["init_grasps"][same])
    np.testing.assert_allclose(f["reorientation"][same], 0.0, atol=1e-9)
    assert np.all((f["reorientation"] >= 0) & (f["reorientation"] <= np.pi + 1e-9))
    assert np.all((f["hand_overlap"] >= 0) & (f["hand_overlap"] <= 1))
    # The outcomes are the results table's.
    rows = {(r["object"], r["init"], r["goal"], r["trial"], r["planner"]): r for r in read_results(out / "runs" / RESULTS)}
    names = arrays["object_names"]
    for p in ("single", "dual", "mixed"):
        for t in range(n):
            r = rows[(str(names[arrays["object"][t]]), int(arrays["init"][t]), int(arrays["goal"][t]),
                      int(arrays["trial"][t]), p)]
            assert arrays[f"{p}_success"][t] == r["success"] and arrays[f"{p}_failure"][t] == r["failure"]
    # Each placement's cloud stands on the table (z from 0 up), centred in x and y.
    clouds = arrays["clouds"]
    assert clouds.shape[1:] == (256, 3)
    np.testing.assert_allclose(clouds[:, :, 2].min(axis=1), 0.0, atol=2e-3)
    np.testing.assert_allclose(clouds[:, :, :2].mean(axis=1), 0.0, atol=1e-6)


def test_a_dataset_of_another_feature_version_is_refused(collected, tmp_path):
    _, path = collected
    meta = json.loads(path.with_suffix(".json").read_text())
    other = tmp_path / "old.npz"
    other.write_bytes(path.read_bytes())
    other.with_suffix(".json").write_text(json.dumps({**meta, "feature_version": 0}))
    with pytest.raises(ValueError, match="version 0"):
        load_dataset(other)


def test_the_reach_table_is_the_ik_at_its_yaws_and_features_read_the_nearest(prepared, handovers):
    from agents.features import REACH_BINS, object_context, task_features
    from planners.regrasp import RegraspPlanner
    from planners.tasks import WORK_SPOT

    p = prepared["t_tube"]
    ctx = object_context(p, handovers["t_tube"])
    planner = RegraspPlanner(p)
    step = 2 * np.pi / REACH_BINS
    for k in range(len(p.placements)):
        allowed = np.isin(np.arange(len(p.grasps)), p.placements.grasps[k])
        assert not (ctx.reach[:, k] & ~allowed).any()  # only the placement's own grasps
        for b in (0, 7, 20):
            site = planner.table_sites(("right", "left"), [(k, b * step)], np.random.default_rng(3), WORK_SPOT)[0]
            for a, arm in enumerate(("right", "left")):
                np.testing.assert_array_equal(np.flatnonzero(ctx.reach[a, k, b]), np.sort(site.grasps[arm]))
    f = lambda *task: dict(zip(FEATURES, task_features(ctx, *task)))  # noqa: E731
    G = len(p.grasps)
    # A yaw reads its nearest bin, and a pose into itself carries every reachable grasp over.
    near, at = f(3, 3, 7 * step + 0.4 * step, 7 * step - 0.4 * step), f(3, 3, 7 * step, 7 * step)
    looked_up = FEATURES[FEATURES.index("init_right"):FEATURES.index("first_handover")]
    assert [near[k] for k in looked_up] == [at[k] for k in looked_up]
    assert at["direct_right"] == at["init_right"] == ctx.reach[0, 3, 7].sum() / G > 0
    assert at["direct_left"] == at["init_left"] == ctx.reach[1, 3, 7].sum() / G
    # Lying on its side the tube is grasped near the fingertips: each arm reaches some grasps there.
    lying = f(0, 3, 0.0, 0.0)
    assert lying["init_right"] > 0 and lying["init_left"] > 0
    # At the table's own yaws a hand-over feature of 0 is exact: the dual planner then has no path, and where it
    # plans one the feature says some hand-over fits.
    from planners.dual import DualArmPlanner
    from planners.tasks import Task

    dual, planned = DualArmPlanner(p, handovers=handovers["t_tube"]), 0
    for i, j in ((2, 3), (3, 2), (0, 3), (2, 2)):
        for b in (0, 9, 22):
            x = f(i, j, b * step, (b + 5) * step)
            plan = dual.plan(Task(i, j, b * step, (b + 5) * step), np.random.default_rng(b))
            fits = x["handover_right"] > 0 or x["handover_left"] > 0
            if not fits:  # every hand-over is then turned down before its graph is searched
                assert plan.failure == "no_path" and plan.handovers_tried == 0, (i, j, b, plan.summary())
            planned += plan.success
    assert planned >= 3
