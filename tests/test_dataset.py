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
                                  "2", "--planner-seeds", "2", "--workers", "1", "--out", str(out), "--no-progress"])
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
    rows = {(r["object"], r["init"], r["goal"], r["trial"], r["repeat"], r["planner"]): r
            for r in read_results(out / "runs" / RESULTS)}
    names = arrays["object_names"]
    assert meta["planner_seeds"] == 2
    for p in ("single", "dual", "mixed"):
        assert arrays[f"{p}_success_seeds"].shape == (n, 2)
        for t in range(n):
            task = (str(names[arrays["object"][t]]), int(arrays["init"][t]), int(arrays["goal"][t]),
                    int(arrays["trial"][t]))
            r = rows[(*task, 0, p)]  # the plain arrays are the first seed's
            assert arrays[f"{p}_success"][t] == r["success"] and arrays[f"{p}_failure"][t] == r["failure"]
            assert (arrays["init_yaw"][t], arrays["goal_yaw"][t]) == (r["init_yaw"], r["goal_yaw"])
            for k in range(2):
                r = rows[(*task, k, p)]
                assert arrays[f"{p}_success_seeds"][t, k] == r["success"]
                assert arrays[f"{p}_execution_time_seeds"][t, k] == r["execution_time"]
                assert arrays[f"{p}_steps_seeds"][t, k] == r["steps"]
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


def test_training_on_planner_seeds_reports_the_tie_aware_and_the_object_tables(collected, tmp_path, train_script,
                                                                                 capsys):
    _, path = collected
    train = train_script("train_arm_count")
    train.main(["--data", str(path), "--test-fraction", "0.5", "--epochs", "5", "--out", str(tmp_path / "m.pt"),
                "--json", "--abstract-plans"])
    report = json.loads(capsys.readouterr().out)
    tie, objects = report["tie_aware"], report["objects"]
    assert tie["tie-aware oracle"]["tie_accuracy"] == 1.0 and tie["tie-aware oracle"]["success_regret"] == 0.0
    rule = tie[train.ABSTRACT]
    assert rule["tasks"] == tie["predictor"]["tasks"] and rule["seconds_per_task"] > 0
    assert 0 <= rule["tie_accuracy"] <= 1 and rule["success_regret"] >= 0
    assert set(tie) >= {"predictor", "always single", "always dual", "single if same placement",
                        "one-plan oracle (first seed)"}
    assert objects["predictor"]["objects"] == 1
    assert 0 <= objects["predictor"]["mae_points"] <= 100
    # The trained model loads and answers for the held-out object as a whole.
    from agents.arm_count import ArmCountPredictor
    from agents.object_choice import choose_object

    arrays, _ = load_dataset(path)
    answer = choose_object(ArmCountPredictor.load(tmp_path / "m.pt"), str(arrays["object_names"][0]), trials=1,
                           max_placements=2)
    assert np.array(answer["grid"]["single"]).shape == (2, 2)
