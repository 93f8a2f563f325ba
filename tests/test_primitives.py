"""The motion primitives as functions: a state in, a step and the next state out, or a failure; the scene left clean."""

from __future__ import annotations

import numpy as np

from planners import primitives
from planners.graph import Site
from planners.primitives import Failure, Motion
from planners.regrasp import SingleArmPlanner
from planners.tasks import Task


def test_pick_then_place_return_new_states_and_leave_the_given_ones(prepared):
    planner = SingleArmPlanner(prepared["box_part"])
    start, goal = planner.end_sites(Task(1, 1, 0.0, 0.5), np.random.default_rng(0))
    grasp = int(np.intersect1d(start.grasps["right"], goal.grasps["right"])[0])
    scene, params, rng = planner.scene, planner.params.primitives, np.random.default_rng(1)
    state = planner.start_state()
    before = state.copy()
    picked = primitives.pick(scene, state, "right", start, grasp, rng, params)
    assert isinstance(picked, Motion)
    np.testing.assert_array_equal(state.q, before.q)  # the state passed in is not changed
    assert state.holder is None and picked.state.holder == "right"
    cols = planner.robot.columns("right")
    np.testing.assert_array_equal(picked.state.q[cols], picked.step.trajectory[-1])
    assert picked.state.jaw[0] == scene.jaw(grasp) and picked.step.placement == 1 and picked.step.handover == -1
    placed = primitives.place(scene, picked.state, "right", goal, grasp, rng, params)
    assert isinstance(placed, Motion) and placed.state.holder is None
    assert placed.state.jaw[0] == scene.opening(grasp) and placed.step.yaw == 0.5
    assert scene.model.attached == []  # nothing is left hanging from a hand


def test_a_primitive_that_cannot_be_done_says_why_and_leaves_the_scene_clean(prepared):
    planner = SingleArmPlanner(prepared["box_part"])
    start, _ = planner.end_sites(Task(1, 1), np.random.default_rng(0))
    grasp = int(start.grasps["right"][0])
    i = start.slot("right", grasp)
    # A site whose pre-grasp is the home pose: the straight approach from there to the grasp
    # leaves the line the TCP must follow.
    bad = Site(start.T, True, placement=1)
    home = planner.robot.description.arm("right").home
    bad.add("right", [grasp], start.q_grasp["right"][i:i + 1], home[None], start.q_lift["right"][i:i + 1])
    state = planner.start_state()
    out = primitives.pick(planner.scene, state, "right", bad, grasp, np.random.default_rng(0), planner.params.primitives)
    assert isinstance(out, Failure) and out.reason in ("ik", "collision")
    assert planner.scene.model.attached == []
