"""The arm-count decision by abstract plans: the planners without RRT, compared mode against mode."""

from __future__ import annotations

import numpy as np
import pytest

from agents.abstract_choice import MODES, abstract_choice, abstract_planners
from planners.dual import DualArmPlanner
from planners.regrasp import RegraspParams, SingleArmPlanner
from planners.tasks import Task


def test_a_transit_other_than_rrt_or_jump_is_refused():
    with pytest.raises(ValueError, match="transit"):
        RegraspParams(transit="teleport")


def test_abstract_plans_keep_the_plans_shape_and_are_no_slower_than_the_planned_motions(prepared, handovers):
    prep, hs = prepared["box_part"], handovers["box_part"]
    abstract = abstract_planners(prep, hs)
    full = {"single": SingleArmPlanner(prep), "dual": DualArmPlanner(prep, handovers=hs)}
    # Into the same placement, turned: one pick and one place with one arm, a hand-over with two.
    task = Task(0, 0, 0.3, -0.2)
    choice, ok, t = abstract_choice(abstract, task, np.random.default_rng(0))
    assert ok.all() and choice == 0 and t[0] < t[1]
    shapes = {"single": ["pick", "place"], "dual": ["pick", "present", "receive", "place"]}
    compared = 0
    for task in (task, Task(0, 1, 0.2, -0.4), Task(1, 2, -0.6, 0.9)):
        choice, ok, t = abstract_choice(abstract, task, np.random.default_rng(1))
        assert choice == (int(t[1] < t[0]) if ok.all() else int(ok[1] and not ok[0]))
        for k, m in enumerate(MODES):
            a, f = abstract[m].plan(task, np.random.default_rng(2)), full[m].plan(task, np.random.default_rng(2))
            if task.init_placement == task.goal_placement:
                assert [s.kind for s in a.steps] == shapes[m]
            if a.success and f.success and [(s.kind, s.arm, s.grasp) for s in a.steps] == \
                    [(s.kind, s.arm, s.grasp) for s in f.steps]:
                # The same primitives: a straight joint-space line is the quickest motion between two
                # configurations under per-joint speed limits, so no RRT path beats it.
                assert a.execution_time <= f.execution_time + 1e-9
                compared += 1
    assert compared >= 2


def test_the_predictor_hands_its_least_sure_tasks_to_the_abstract_plans():
    from agents.abstract_choice import certainty, gated_choices

    predicted = {"p_single": np.array([0.9, 0.9, 0.2, 0.6]), "p_dual": np.array([0.9, 0.8, 0.9, 0.3]),
                 "p_dual_faster": np.array([0.55, 0.95, 0.5, 0.5]), "choice": np.array([1, 1, 1, 0])}
    # Both likely: the race decides (|2 p - 1|); else success (|p_dual - p_single|).
    np.testing.assert_allclose(certainty(predicted), [0.1, 0.9, 0.7, 0.3])
    abstract = np.array([0, 0, 0, 1])
    np.testing.assert_array_equal(gated_choices(predicted, abstract, 0.0), [1, 1, 1, 0])
    np.testing.assert_array_equal(gated_choices(predicted, abstract, 0.5), [0, 1, 1, 1])  # tasks 0 and 3
    np.testing.assert_array_equal(gated_choices(predicted, abstract, 1.0), abstract)
