"""The dual-arm and mixed planners: every placement pair of the built-in objects, played back in pybullet."""

from __future__ import annotations

import numpy as np
import pytest

from planners.dual import DualArmPlanner, MixedPlanner
from planners.objects import BUILTIN_OBJECTS
from planners.regrasp import SingleArmPlanner
from planners.tasks import FAILURES, Task
from regrasp_gym.playback import validate

# Its module fixture is costly: the whole module runs on one test worker.
pytestmark = pytest.mark.xdist_group("test_dual_arm")


def _tasks(n: int):
    for i in range(n):
        for j in range(n):
            yield (i, j), Task(i, j, init_yaw=0.3 * i, goal_yaw=-0.5 + 0.2 * j), 10 * i + j


@pytest.fixture(scope="module", params=BUILTIN_OBJECTS)
def results(request, prepared, handovers):
    """Every placement pair planned by the single-arm, dual-arm and mixed planners (fixed seeds)."""
    prep, hs = prepared[request.param], handovers[request.param]
    planners = {"single": SingleArmPlanner(prep), "dual": DualArmPlanner(prep, handovers=hs),
                "mixed": MixedPlanner(prep, handovers=hs)}
    out = {}
    for key, task, seed in _tasks(len(prep.placements)):
        out[key] = (task, {name: p.plan(task, np.random.default_rng(seed)) for name, p in planners.items()})
    return prep, out


def test_every_dual_and_mixed_plan_plays_back_to_the_goal(results):
    prep, out = results
    solved = {"dual": 0, "mixed": 0}
    for (i, j), (task, plans) in out.items():
        for name in ("dual", "mixed"):
            plan = plans[name]
            if not plan.success:
                assert plan.failure in FAILURES and not plan.steps
                continue
            solved[name] += 1
            kinds = [s.kind for s in plan.steps]
            if name == "dual":
                assert kinds == ["pick", "present", "receive", "place"], kinds
                assert plan.steps[0].arm != plan.steps[-1].arm and plan.handovers_tried >= 1
            report = validate(prep, task, plan)
            assert report.at_goal(), (name, i, j, report.position_error, np.degrees(report.rotation_error))
            # Robot against robot covers hand against hand and arm against arm at the hand-over.
            assert report.clean, (name, i, j, [s.describe() for s in plan.steps], report.contacts[:3])
    assert solved["dual"] >= 0.5 * len(out) * (prep.object.name != "t_tube") + 2
    assert solved["mixed"] >= solved["dual"]


def test_mixed_solves_whatever_single_or_dual_solves(results):
    _, out = results
    for key, (_, plans) in out.items():
        if plans["single"].success or plans["dual"].success:
            assert plans["mixed"].success, (key, {k: p.failure for k, p in plans.items()})


def test_dual_arm_plan_is_deterministic(prepared, handovers):
    planner = DualArmPlanner(prepared["l_block"], handovers=handovers["l_block"])
    task = Task(0, 1, 0.2, -0.4)
    a, b = (planner.plan(task, np.random.default_rng(5)) for _ in range(2))
    assert a.success and [s.describe() for s in a.steps] == [s.describe() for s in b.steps]
    for x, y in zip(a.steps, b.steps):
        np.testing.assert_array_equal(x.trajectory, y.trajectory)
        if x.retreat is not None:
            np.testing.assert_array_equal(x.retreat, y.retreat)
