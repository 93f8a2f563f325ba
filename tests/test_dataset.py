"""Rollout collection over the object family, and the arm-count predictor's dataset."""

from __future__ import annotations

import json
import sys
from pathlib import Path

import numpy as np
import pytest

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "train"))

from agents.dataset import load_dataset  # noqa: E402
from agents.features import FEATURES  # noqa: E402
from regrasp_gym.experiment import RESULTS, read_results  # noqa: E402


@pytest.fixture(scope="module")
def collected(tmp_path_factory, cache):
    import collect_rollouts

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
