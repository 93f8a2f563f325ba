"""Abstract execution: no RRT and no playback, and it agrees with kinematic execution action by action."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

import regrasp_gym  # noqa: F401
from agents.agreement import agreement
from agents.experts import EXPERTS, rollout
from planners.primitives import PrimitiveParams

ENVS = {"SingleArmRegrasp-v0": "single", "DualArmRegrasp-v0": "dual"}


@pytest.mark.slow
@pytest.mark.parametrize("env_id", ENVS)
def test_abstract_and_kinematic_agree_on_expert_and_random_actions(env_id, prepared, handovers):
    kinematic = gym.make(env_id, object="box_part")
    abstract = gym.make(env_id, object="box_part", execution="abstract")
    try:
        # The measure, on a fixed seeded set: the expert's actions and the random masked policy's.
        a = agreement(kinematic, abstract, ENVS[env_id], 4, seed=0) + agreement(kinematic, abstract, "random", 4, seed=0)
    finally:
        kinematic.close()
        abstract.close()
    assert len(a.reference) >= 60 and a.reference.any() and a.other.any()
    assert a.other_then_reference >= 0.98 and a.reference_then_other >= 0.98, (a.other_then_reference,
                                                                                a.reference_then_other)


def test_an_abstract_episode_jumps_to_each_primitives_end(prepared):
    env = gym.make("SingleArmRegrasp-v0", object="l_block", execution="abstract")
    try:
        u = env.unwrapped
        record = rollout(env, EXPERTS["single"](env, seed=0), 1, seed=0)[0]
        assert record["success"] and record["execution_time"] > 0  # robot time: the steps' joint-space lines
        # Same seed, same episode (the experts' plans are RRT's; the environment's steps are not).
        again = rollout(env, EXPERTS["single"](env, seed=0), 1, seed=0)[0]
        assert {k: v for k, v in again.items() if "time" not in k} == {k: v for k, v in record.items()
                                                                        if "time" not in k}
        # Where a place leaves the object it lies exactly at the place site, with nothing settling.
        env.reset(seed=3)
        expert = EXPERTS["single"](env, seed=0)
        obs = None
        while True:
            action, _ = expert.predict(obs)
            p = u.actions.decode(action)
            obs, _, terminated, truncated, info = env.step(action)
            assert not info["failure"] and info["contacts"] == []
            if p.kind == "place":
                break
        assert u.holder is None and u.object_state.on_table
        np.testing.assert_allclose(obs["achieved_goal"][:3], u.object_state.T[:3, 3], atol=1e-6)
    finally:
        env.close()


def test_jump_transits_check_their_ends_only(prepared):
    from planners import primitives
    from planners.registry import make_planner
    from planners.tasks import WORK_SPOT

    planner = make_planner("single", prepared["l_block"])
    state = planner.start_state()
    site = planner.table_sites("right", [(0, 0.0)], np.random.default_rng(0), WORK_SPOT)[0]
    grasp = int(site.grasps["right"][0])
    jump = PrimitiveParams(transit="jump")
    out = primitives.pick(planner.scene, state, "right", site, grasp, np.random.default_rng(0), jump)
    rrt = primitives.pick(planner.scene, state, "right", site, grasp, np.random.default_rng(0), PrimitiveParams())
    assert isinstance(out, primitives.Motion) and isinstance(rrt, primitives.Motion)
    # The same end and the same straight approach and lift; the free motion is the joint line's two ends.
    np.testing.assert_allclose(out.state.q, rrt.state.q)
    k = out.step.event  # the waypoint where the hand closes: the end of the approach
    np.testing.assert_allclose(out.step.trajectory[k], rrt.step.trajectory[rrt.step.event])
    assert out.step.duration <= rrt.step.duration + 1e-9  # the straight line is the shortest path in time
    with pytest.raises(ValueError, match="transit"):
        PrimitiveParams(transit="teleport")


@pytest.mark.parametrize("env_id", ENVS)
def test_abstract_envs_pass_the_checkers(env_id, prepared, handovers):
    from gymnasium.utils.env_checker import check_env

    env = gym.make(env_id, object="l_block", execution="abstract")
    try:
        check_env(env.unwrapped)
    finally:
        env.close()


def test_async_vector_envs_step_with_their_masks(prepared):
    envs = gym.make_vec("SingleArmRegrasp-v0", num_envs=2, vectorization_mode="async", object="l_block",
                        execution="abstract")
    try:
        _, infos = envs.reset(seed=0)
        masks = infos["action_mask"]
        assert masks.shape == (2, envs.single_action_space.n) and masks.dtype == np.int8
        for _ in range(3):
            actions = np.array([np.flatnonzero(m)[0] if m.any() else 0 for m in masks])
            obs, rewards, terminated, truncated, infos = envs.step(actions)
            masks = infos["action_mask"]
            assert np.isfinite(obs["observation"]).all() and (infos["failure"] == "").all()
    finally:
        envs.close()


def test_the_mask_leaves_out_picks_whose_fixed_configurations_collide(prepared):
    from planners import primitives
    from planners.tasks import WORK_SPOT
    from regrasp_gym.actions import Primitive

    env = gym.make("SingleArmRegrasp-v0", object="l_block", execution="abstract")
    try:
        u = env.unwrapped
        # Lying on placement 2 at yaw 0 (an intermediate site, so the abstract object lies exactly there),
        # three of the grasps the arm reaches bring its wrist within the approach's clearance of the table.
        env.reset(seed=0, options={"init_placement": 2, "init_yaw": 0.0})
        site = u.planner.table_sites("right", [(2, 0.0)], np.random.default_rng(0), WORK_SPOT,
                                     poses=[u.object_state.T])[0]
        g = site.grasps["right"]
        clear = primitives.pick_clear(u.planner.scene, u.planner.start_state(), "right", site, g,
                                      u.planner.params.primitives)
        assert 0 < (~clear).sum() < len(g)
        picks = np.array([u.actions.encode(Primitive("pick", arm="right", grasp=int(x))) for x in g])
        mask = u.action_masks()
        assert mask[picks[clear]].all() and not mask[picks[~clear]].any()
        before = env.unwrapped.get_state()
        obs, reward, terminated, truncated, info = env.step(int(picks[~clear][0]))
        assert info["failure"] == "collision" and reward < -1.0 and not terminated
        assert env.unwrapped.get_state()["robot"][0].tolist() == before["robot"][0].tolist()
        np.testing.assert_array_equal(u.action_masks(), mask)  # nothing changed
    finally:
        env.close()


def test_the_place_mask_keeps_the_yaw_bins_part_across_episodes(prepared, monkeypatch):
    """The mask's place rows equal ``primitives.place_clear`` over every place site of the held grasp. The
    yaw bins' sites are checked once for the grasp; a later episode with another goal yaw checks only the
    goal yaw's sites anew."""
    from planners import primitives
    from regrasp_gym.actions import Primitive

    calls = []
    real = primitives.place_clear
    monkeypatch.setattr(primitives, "place_clear", lambda scene, state, arm, sites, grasp, params: (
        calls.append([s.yaw for s in sites]), real(scene, state, arm, sites, grasp, params))[1])
    env = gym.make("SingleArmRegrasp-v0", object="box_part", execution="abstract")
    try:
        u = env.unwrapped
        B = u.actions.yaw_bins
        pick = u.actions.encode(Primitive("pick", arm="right", grasp=6))
        for goal_yaw in (-3.0, 1.0):
            env.reset(seed=0, options={"init_placement": 1, "init_yaw": 0.0, "goal_placement": 0,
                                       "goal_yaw": goal_yaw})
            calls.clear()
            env.step(pick)
            assert u.holder == "right"
            sites, kept = u._place_sites("right")
            reached = np.flatnonzero([6 in s.grasps["right"] for s in sites])
            np.testing.assert_array_equal(kept, reached)  # the kept yaw bins' part is the sites' own
            at_goal = reached % (B + 1) == B
            assert at_goal.any() and (~at_goal).any()  # places at the yaw bins and at the goal's yaw
            checked = [yaw for call in calls for yaw in call]
            expect = [sites[i].yaw for i in reached] if goal_yaw == -3.0 else [goal_yaw] * int(at_goal.sum())
            np.testing.assert_allclose(checked, expect)
            clear = real(u.planner.scene, u._robot, "right", [sites[i] for i in reached], 6, u._primitive_params)
            rows = [u.actions.encode(Primitive("place", placement=int(i) // (B + 1), yaw_bin=int(i) % (B + 1)))
                    for i in reached]
            np.testing.assert_array_equal(u.action_masks()[rows], clear)
    finally:
        env.close()
