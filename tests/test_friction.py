"""Friction grasps in pybullet: sampled grasps lift and hold the object by friction alone, an
expert episode succeeds with friction grasps, and a slippery grip drops the object."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

import regrasp_gym  # noqa: F401  (registers the environments)
from agents import SingleArmExpert, rollout
from planners.objects import BUILTIN_OBJECTS
from regrasp_gym.grasp_check import sample_grasps, try_grasps

pytestmark = pytest.mark.slow


@pytest.mark.parametrize("name", BUILTIN_OBJECTS)
def test_sampled_grasps_lift_and_hold_the_object(prepared, name):
    p = prepared[name]
    rng = np.random.default_rng(0)
    trials = try_grasps(p, sample_grasps(p, 100, rng), rng)
    counts = trials.counts()
    print(name, counts)
    assert len(trials.cause) == 100
    # The open hand comes down its approach touching neither the table nor the object, and
    # closes with both pads on the object: what the planners promise.
    assert counts["touches_table"] == counts["touches_object"] == counts["pads_miss"] == 0, counts
    assert trials.held.mean() >= 0.9, counts


@pytest.mark.parametrize("name", BUILTIN_OBJECTS)
def test_an_expert_episode_succeeds_with_friction_grasps(prepared, name):
    env = gym.make("regrasp_gym:SingleArmRegrasp-v0", object=name, execution="physics", grasp="friction")
    try:
        record = rollout(env, SingleArmExpert(env), n_episodes=1, seed=3)[0]
    finally:
        env.close()
    assert record["success"], record


def test_a_slippery_grip_drops_the_object(prepared):
    # Pads of mu = 0.05 hold a 0.1 kg block with at most 2 N against its 1 N weight: the
    # first carry shakes it loose, and the episode ends there.
    env = gym.make("regrasp_gym:SingleArmRegrasp-v0", object="l_block", execution="physics", grasp="friction",
                   friction=0.05)
    try:
        record = rollout(env, SingleArmExpert(env), n_episodes=1, seed=3)[0]
    finally:
        env.close()
    assert not record["success"] and record["final_failure"] == "dropped", record
