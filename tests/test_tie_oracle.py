"""The tie-aware oracle and the object-level metrics of the arm-count decision, on constructed cases."""

from __future__ import annotations

import json

import numpy as np
import pytest

from agents.object_choice import RECOMMENDATIONS, object_metrics, object_rates, recommendation
from agents.tie_oracle import SeededOutcomes, evaluate_tie_aware, tie_aware_oracle

NAN = np.nan


def _case() -> SeededOutcomes:
    """Six tasks of four planner seeds per mode (single, dual), each a rule of the oracle:
    A a tie within the spread, B single faster by more than it, C dual alone succeeds,
    D single more reliable but dual faster, E neither succeeds, F equally reliable and level."""
    single = [[20, 21, 19, 20], [20] * 4, [NAN] * 4, [30] * 4, [NAN] * 4, [20, 22, 24, NAN]]
    dual = [[20.5, 21.5, 19.5, 20.5], [25] * 4, [22, 22, NAN, NAN], [20, 20, 20, NAN], [NAN] * 4, [23, 23, 23, NAN]]
    time = np.stack([np.array(single, float), np.array(dual, float)], axis=1)
    return SeededOutcomes(~np.isnan(time), np.nan_to_num(time))


def test_the_tie_aware_oracle_on_a_constructed_case():
    out = _case()
    np.testing.assert_allclose(out.rates(), [[1, 1], [1, 1], [0, 0.5], [1, 0.75], [0, 0], [0.75, 0.75]])
    np.testing.assert_allclose(out.mean_time()[[0, 1, 3, 5]], [[20, 20.5], [20, 25], [30, 20], [22, 23]])
    assert np.isnan(out.mean_time()[2, 0]) and np.isnan(out.mean_time()[4]).all()
    # The spread: the larger standard deviation of the two modes (sample, over successful seeds).
    np.testing.assert_allclose(out.spread(), [np.std([20, 21, 19, 20], ddof=1), 0, 0, 0, 0, 2.0])
    np.testing.assert_array_equal(out.right(), [[1, 1], [1, 0], [0, 1], [1, 0], [1, 1], [1, 1]])
    np.testing.assert_array_equal(out.decidable(), [1, 1, 1, 1, 0, 1])
    np.testing.assert_array_equal(tie_aware_oracle(out), [0, 0, 1, 0, 0, 0])
    labels = out.labels()
    np.testing.assert_array_equal(labels.race, [1, 1, 0, 1, 0, 1])
    np.testing.assert_array_equal(labels.dual_faster[[0, 1, 3, 5]], [0.5, 0, 0, 0.5])


def test_tie_aware_metrics_known_answers():
    out = _case()
    m = evaluate_tie_aware(np.array([1, 1, 0, 1, 0, 0]), out)
    assert m["decidable"] == 5
    assert m["tie_accuracy"] == pytest.approx(2 / 5)  # right on A (a tie) and F; wrong on B, C and D
    assert m["success"] == pytest.approx(3.5 / 6) and m["oracle_success"] == pytest.approx(4.25 / 6)
    assert m["success_regret"] == pytest.approx(100 * 0.75 / 6)
    # Where both modes succeed somewhere (A, B, D, F): 0.5, 5, 0 and 0 s above the faster.
    assert m["time_regret"] == pytest.approx(5.5 / 4)
    best = evaluate_tie_aware(tie_aware_oracle(out), out)
    assert best["tie_accuracy"] == 1.0


def test_a_one_seed_dataset_is_refused_with_the_way_out():
    with pytest.raises(ValueError, match="--planner-seeds 4"):
        SeededOutcomes.of({"single_success": np.ones(3, bool)})


def test_object_level_metrics_known_answers():
    objects = np.array([0, 0, 1, 1])
    measured = np.array([[1, 1], [0, 1], [1, 1], [1, 1]], float)
    predicted = np.array([[0.9, 0.9], [0.1, 0.8], [1.0, 0.9], [0.9, 0.95]])
    rates = object_rates(objects, measured, predicted, names=np.array(["a", "b"]))
    assert rates.names == ["a", "b"] and list(rates.tasks) == [2, 2]
    np.testing.assert_allclose(rates.measured, [[0.5, 1.0], [1.0, 1.0]])
    np.testing.assert_allclose(rates.predicted, [[0.5, 0.85], [0.95, 0.925]])
    m = object_metrics(rates)
    assert m["mae_points"] == pytest.approx(100 * (0 + 0.15 + 0.05 + 0.075) / 4)
    assert m["mae_single_points"] == pytest.approx(2.5) and m["mae_dual_points"] == pytest.approx(11.25)
    assert m["recommendation_accuracy"] == 1.0  # a: dual (measured +50, predicted +35); b: single
    assert m["dual_gain_accuracy"] == 1.0
    assert recommendation(0.5, 1.0) == "dual" and recommendation(1.0, 1.0) == "single"
    assert recommendation(0.9, 0.93) == RECOMMENDATIONS[2] == "dual adds less than 5 points"
    assert recommendation(0.90, 0.95) == "dual" and recommendation(0.95, 0.9) == "single"
    wrong = object_rates(objects, measured, predicted[:, ::-1])
    # a: predicted single (-35 points) against dual; b: predicted +2.5 points against single.
    assert object_metrics(wrong)["recommendation_accuracy"] == 0.0
    assert object_metrics(wrong)["dual_gain_accuracy"] == 0.5  # b: neither says dual adds 5 points


def test_regrasp_choose_answers_for_a_whole_object(handovers, capsys, tmp_path):
    from agents.cli import main

    assert main(["choose", "box_part", "--trials", "1", "--json", "--plot", str(tmp_path / "cells.png")]) == 0
    r = json.loads(capsys.readouterr().out)
    assert r["object"] == "box_part" and r["recommendation"] in RECOMMENDATIONS
    grid = r["grid"]
    n = len(grid["placements"])
    assert n == 4 and grid["tasks_per_cell"] == 1
    for mode in ("single", "dual"):
        cells = np.array(grid[mode])
        assert cells.shape == (n, n) and ((cells >= 0) & (cells <= 1)).all()
        # The object's rate is the mean over its tasks, one per cell here.
        assert r[mode]["success_rate"] == pytest.approx(cells.mean())
    assert recommendation(r["single"]["success_rate"], r["dual"]["success_rate"]) == r["recommendation"]
    assert (tmp_path / "cells.png").stat().st_size > 10_000
    # The same seed, the same answer.
    assert main(["choose", "box_part", "--trials", "1", "--json"]) == 0
    again = json.loads(capsys.readouterr().out)
    assert again["grid"] == grid
    # Half a task is refused, in one line.
    assert main(["choose", "box_part", "--init", "0"]) == 2
    assert "both --init and --goal" in capsys.readouterr().err
