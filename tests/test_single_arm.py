"""The single-arm regrasp planner: every placement pair of the built-in objects, played back in pybullet."""

from __future__ import annotations

import numpy as np
import pytest

from planners.objects import BUILTIN_OBJECTS
from planners.graph import build_graph
from planners.regrasp import RegraspParams, SingleArmPlanner
from planners.tasks import FAILURES, Task
from regrasp_gym.playback import validate


@pytest.fixture(scope="module", params=BUILTIN_OBJECTS)
def planner(request, prepared):
    return SingleArmPlanner(prepared[request.param])


def test_every_placement_pair_plans_and_plays_back(planner):
    n = len(planner.prepared.placements)
    solved = 0
    for i in range(n):
        for j in range(n):
            task = Task(i, j, init_yaw=0.3 * i, goal_yaw=-0.5 + 0.2 * j)
            plan = planner.plan(task, np.random.default_rng(10 * i + j))
            if not plan.success:
                assert plan.failure in FAILURES and not plan.steps
                if plan.failure == "no_path":
                    # No path was lost to trimming: the graph of every IK- and collision-checked
                    # node of the same poses (same seed) has none either.
                    assert plan.researches == 0
                    sites = planner.task_sites(task, np.random.default_rng(10 * i + j))
                    assert build_graph(sites).shortest_path() is None
                continue
            solved += 1
            assert [s.kind for s in plan.steps] == ["pick", "place"] * (len(plan.steps) // 2)
            assert plan.execution_time > 0 and plan.planning_time > 0
            report = validate(planner.prepared, task, plan)
            assert report.at_goal(), (i, j, report.position_error, np.degrees(report.rotation_error))
            assert report.clean, (i, j, report.contacts[:3])
    # Every pair of placements is solved for the L block and the box; the T tube lying
    # flat has no grasp that clears the table, so only its upright pairs can be.
    if planner.prepared.object.name != "t_tube":
        assert solved == n * n
    else:
        assert solved >= 3


def test_unreachable_start_fails_fast_and_the_time_limit_holds(prepared):
    planner = SingleArmPlanner(prepared["l_block"])
    far = planner.plan(Task(0, 1, spot=(1.4, 0.0)), np.random.default_rng(0))
    assert far.failure == "unreachable_start" and far.timing["motion"] == 0.0
    hurried = SingleArmPlanner(prepared["l_block"], params=RegraspParams(time_limit=1e-9))
    assert hurried.plan(Task(0, 1), np.random.default_rng(0)).failure == "timeout"
    with pytest.raises(ValueError, match="does not exist"):
        planner.plan(Task(0, 99), np.random.default_rng(0))


def test_same_seed_same_plan(prepared):
    planner = SingleArmPlanner(prepared["box_part"])
    task = Task(1, 2, init_yaw=0.4, goal_yaw=1.0)
    a = planner.plan(task, np.random.default_rng(3))
    b = planner.plan(task, np.random.default_rng(3))
    assert a.success and len(a.steps) == len(b.steps)
    for x, y in zip(a.steps, b.steps):
        np.testing.assert_array_equal(x.trajectory, y.trajectory)


def test_intermediate_sites_from_the_disk_cache_equal_solved_ones(prepared, monkeypatch):
    from planners.tasks import WORK_SPOT

    p = prepared["l_block"]
    first = SingleArmPlanner(p).intermediate_sites(WORK_SPOT)  # solved and stored, or read
    again = SingleArmPlanner(p).intermediate_sites(WORK_SPOT)  # read
    monkeypatch.setenv("REGRASP_GYM_CACHE", "off")
    solved = SingleArmPlanner(p).intermediate_sites(WORK_SPOT)
    assert len(first) == len(p.placements) * RegraspParams().yaw_bins
    assert sum(len(s.grasps["right"]) for s in solved) > 0
    for a, b, c in zip(first, again, solved):
        for key in ("grasps", "q_grasp", "q_pre", "q_lift"):
            np.testing.assert_array_equal(getattr(a, key)["right"], getattr(c, key)["right"])
            np.testing.assert_array_equal(getattr(b, key)["right"], getattr(c, key)["right"])
