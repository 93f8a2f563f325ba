"""The planners as experts acting through env.step, on 30 seeded episodes per built-in object."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

import regrasp_gym  # noqa: F401
from agents import DualArmExpert, MixedExpert, RandomMaskedPolicy, SingleArmExpert, rollout
from planners.objects import BUILTIN_OBJECTS

pytestmark = pytest.mark.slow  # minutes of expert episodes

EPISODES = 30
CASES = [("SingleArmRegrasp-v0", SingleArmExpert), ("DualArmRegrasp-v0", DualArmExpert),
         ("DualArmRegrasp-v0", MixedExpert)]


@pytest.mark.parametrize("obj", BUILTIN_OBJECTS)
@pytest.mark.parametrize("env_id,expert", CASES, ids=["single", "dual", "mixed"])
def test_expert_succeeds_where_its_planner_does(env_id, expert, obj, prepared, handovers):
    env = gym.make(env_id, object=obj)
    try:
        policy = expert(env, seed=0)
        records = rollout(env, policy, EPISODES, seed=100)
    finally:
        env.close()
    solvable = [r for r in records if r["planned"]]
    # The planner alone, on each episode's task from its start, said whether it can be done;
    # the expert through env.step must then do it, and cannot do what the planner cannot.
    assert sum(r["success"] for r in solvable) >= 0.95 * len(solvable)
    assert not any(r["success"] for r in records if not r["planned"])
    if obj != "t_tube":  # the T tube lying flat is out of reach; the others mostly are not
        assert len(solvable) >= EPISODES // 2
    for r in records:
        assert r["steps"] >= 1 and np.isfinite(r["planning_time"]) and r["execution_time"] >= 0


def test_random_masked_policy_acts_only_within_the_mask(prepared):
    env = gym.make("SingleArmRegrasp-v0", object="l_block")
    try:
        policy = RandomMaskedPolicy(env, seed=1)
        acted = 0
        for seed in range(3):
            obs, info = env.reset(seed=seed)
            done = False
            while not done:
                mask = env.unwrapped.action_masks()
                a, _ = policy.predict(obs)
                assert mask[a] or not mask.any()  # within the mask whenever it holds an action
                obs, _, terminated, truncated, info = env.step(a)
                # A masked-in action's preconditions and IK hold: only its motion planning may fail.
                assert info["failure"] in ("", "collision", "motion", "stuck"), info["failure"]
                acted += 1
                done = terminated or truncated
        assert acted >= 3
    finally:
        env.close()


def test_expert_needs_its_kind_of_environment(prepared):
    env = gym.make("SingleArmRegrasp-v0", object="l_block")
    try:
        with pytest.raises(ValueError, match="dual-arm"):
            DualArmExpert(env)
    finally:
        env.close()


def test_an_expert_works_under_extra_wrappers(prepared):
    # It reads only the unwrapped environment's public state, so wrappers change nothing.
    plain = gym.make("SingleArmRegrasp-v0", object="box_part")
    wrapped = gym.wrappers.RecordEpisodeStatistics(gym.wrappers.ClipReward(
        gym.make("SingleArmRegrasp-v0", object="box_part"), -10.0, 10.0))
    try:
        a = rollout(plain, SingleArmExpert(plain, seed=0), 2, seed=5)
        b = rollout(wrapped, SingleArmExpert(wrapped, seed=0), 2, seed=5)
    finally:
        plain.close()
        wrapped.close()
    keys = ("success", "steps", "failed_actions", "arms_used", "planned")
    assert [{k: r[k] for k in keys} for r in a] == [{k: r[k] for k in keys} for r in b]
    assert any(r["success"] for r in a)
