"""The arm-count predictor: it learns, generalises to unseen objects, saves and loads, refuses other versions."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from agents.arm_count import ArmCountPredictor, Outcomes, baselines, evaluate
from agents.features import FEATURE_VERSION, FEATURES

torch = pytest.importorskip("torch")


def _dataset(path: Path, n_objects: int = 24, tasks: int = 40, seed: int = 0) -> Path:
    """A dataset file with a known rule behind its outcomes (the paper's story, made exact):
    one arm succeeds when some grasp carries over from the initial to the goal placement,
    two arms when the hands' grasps do not all overlap, and one arm is the faster when many
    grasps carry over. No trivial choice gets it right."""
    rng = np.random.default_rng(seed)
    rows = []
    for o in range(n_objects):
        size = rng.uniform(0.03, 0.12, 3)
        for _ in range(tasks):
            same = rng.random() < 0.25
            shared = 1.0 if same else rng.uniform(0, 1) * (rng.random() < 0.5)
            overlap = rng.uniform(0.9, 1.0) if same else rng.uniform(0.5, 1.0)
            f = dict(zip(FEATURES, np.zeros(len(FEATURES))))
            f.update(extent_small=size.min(), extent_mid=np.median(size), extent_large=size.max(),
                     same_placement=float(same), shared_of_fewer=shared, hand_overlap=overlap,
                     reorientation=0.0 if same else rng.uniform(0.5, np.pi), yaw_change=rng.uniform(0, np.pi))
            single, dual = shared > 0.2, overlap < 0.93
            # Regrasping on the table takes longer the fewer grasps carry over; a hand-over about 22 s.
            t_single, t_dual = 12 + 30 * (1 - shared) + rng.normal(0, 1), 22 + rng.normal(0, 1)
            rows.append((o, [f[k] for k in FEATURES], single, dual, t_single, t_dual))
    o, X, s, d, ts, td = (np.array(c) for c in zip(*rows))
    np.savez(path, object=o, features=X, single_success=s, dual_success=d, single_execution_time=ts,
             dual_execution_time=td)
    path.with_suffix(".json").write_text(json.dumps({"feature_version": FEATURE_VERSION, "features": list(FEATURES)}))
    return path


def test_training_falls_and_beats_every_trivial_choice_on_unseen_objects(tmp_path):
    from agents.arm_count_eval import train_and_evaluate

    data = _dataset(tmp_path / "d.npz")
    model, losses, table, (n_train, n_test) = train_and_evaluate(data, epochs=300)
    assert n_test >= 6 * 40 and n_train + n_test == 24 * 40
    assert losses[-1] < 0.5 * losses[0]
    best_trivial = max(table[k]["balanced_accuracy"] for k in ("always single", "always dual",
                                                               "single if same placement"))
    assert table["predictor"]["balanced_accuracy"] >= best_trivial + 0.15
    assert table["predictor"]["success_regret"] <= 5.0
    # The success a choice can reach is that of the tasks some mode solves, counted from the data.
    from agents.arm_count_eval import split_objects
    from agents.dataset import load_dataset

    arrays, _ = load_dataset(data)
    test = split_objects(arrays, 0.25, 0)[1]
    out = Outcomes.of(arrays, test)
    reachable = float(np.mean(out.single_success | out.dual_success))
    assert table["oracle"]["success"] == pytest.approx(reachable)
    assert table["predictor"]["success"] <= reachable + 1e-12


def test_save_and_load_give_the_same_predictions_and_other_versions_are_refused(tmp_path):
    X = np.random.default_rng(1).uniform(0, 1, (50, len(FEATURES)))
    out = Outcomes(X[:, 0] > 0.5, X[:, 1] > 0.3, np.full(50, 20.0), np.full(50, 25.0))
    model = ArmCountPredictor(hidden=16)
    model.fit(X, out, epochs=20)
    model.save(tmp_path / "m.pt")
    again = ArmCountPredictor.load(tmp_path / "m.pt")
    a, b = model.predict_features(X), again.predict_features(X)
    for k in a:
        np.testing.assert_array_equal(a[k], b[k])
    blob = torch.load(tmp_path / "m.pt", weights_only=True)
    torch.save({**blob, "feature_version": FEATURE_VERSION + 1}, tmp_path / "old.pt")
    with pytest.raises(ValueError, match="train it again"):
        ArmCountPredictor.load(tmp_path / "old.pt")
    with pytest.raises(FileNotFoundError):
        ArmCountPredictor.load(tmp_path / "none.pt")


def test_metrics_known_answers():
    out = Outcomes(np.array([1, 1, 0, 0], bool), np.array([1, 0, 1, 0], bool), np.array([10.0, 10, 0, 0]),
                   np.array([20.0, 0, 15, 0]))
    np.testing.assert_array_equal(out.oracle(), [0, 0, 1, 0])
    m = evaluate(np.array([1, 0, 0, 0]), out)  # the slower mode, then right, then the failing one
    assert m["accuracy"] == pytest.approx(1 / 3) and m["balanced_accuracy"] == pytest.approx(0.25)
    assert m["success"] == 0.5 and m["oracle_success"] == 0.75 and m["success_regret"] == pytest.approx(25.0)
    assert m["time_regret"] == pytest.approx(5.0)  # 10 s lost on the first task, none on the second
    same = baselines(np.array([[0.0] * len(FEATURES)] * 2))["single if same placement"]
    np.testing.assert_array_equal(same, [1, 1])


def test_the_shipped_model_answers_regrasp_choose(handovers, capsys):
    from agents.arm_count import SHIPPED
    from agents.cli import main

    assert SHIPPED.is_file()
    assert main(["choose", "box_part", "--init", "0", "--goal", "0", "--json"]) == 0
    r = json.loads(capsys.readouterr().out)
    assert r["choice"] in ("single", "dual") and 0 <= r["p_single"] <= 1 and 0 <= r["p_dual"] <= 1
    assert r["time_single"] > 0 and r["time_dual"] > 0
    assert main(["choose", "box_part", "--init", "0", "--goal", "99"]) == 2
    assert "placement 99 does not exist" in capsys.readouterr().err
    # By abstract plans: into the same placement one arm places once where two hand over.
    assert main(["choose", "box_part", "--init", "0", "--goal", "0", "--goal-yaw", "30", "--abstract-plans",
                 "--json"]) == 0
    r = json.loads(capsys.readouterr().out)
    assert r["choice"] == "single" and r["single"]["success"] and r["dual"]["success"]
    assert 0 < r["single"]["robot_time"] < r["dual"]["robot_time"]
    assert main(["choose", "box_part", "--init", "0", "--goal", "99", "--abstract-plans"]) == 2
    assert "placement 99 does not exist" in capsys.readouterr().err
    assert main(["choose", "box_part", "--abstract-plans"]) == 2
    assert "give --init and --goal" in capsys.readouterr().err


def test_the_predictor_leaves_the_torch_rng_alone_and_is_seeded():
    import torch

    torch.manual_seed(5)
    expected = torch.rand(3)
    torch.manual_seed(5)
    a, b = ArmCountPredictor(seed=1), ArmCountPredictor(seed=1)
    np.testing.assert_array_equal(torch.rand(3).numpy(), expected.numpy())
    for p, q in zip(a.net.parameters(), b.net.parameters()):
        assert torch.equal(p, q)


def test_object_contexts_are_kept_by_what_the_object_is(monkeypatch):
    import agents.arm_count as arm_count
    from planners.objects import load_object

    built = []
    monkeypatch.setattr(arm_count, "object_context", lambda prepared: built.append(prepared.object.name) or
                        prepared.object.name)
    p = ArmCountPredictor()
    assert p.context(load_object("l_block")) == "l_block"
    assert p.context(load_object("l_block")) == "l_block"  # another model of the same mesh: kept
    assert p.context(load_object("box_part")) == "box_part"  # whatever id() the new model has
    assert built == ["l_block", "box_part"]
