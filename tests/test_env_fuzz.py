"""A property-based fuzz of the environments: any reset options and any actions, and the env stays well."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

hypothesis = pytest.importorskip("hypothesis")
from hypothesis import HealthCheck, given, settings  # noqa: E402
from hypothesis import strategies as st  # noqa: E402

import regrasp_gym  # noqa: E402, F401

pytestmark = pytest.mark.slow  # 500 examples of episodes

ANY_NUMBER = st.one_of(st.integers(-3, 12), st.floats(allow_nan=True, allow_infinity=True), st.booleans(),
                       st.just("1"), st.none(), st.integers(-3, 12).map(np.int64))
OPTIONS = st.dictionaries(st.sampled_from(["init_placement", "goal_placement", "init_yaw", "goal_yaw", "speed"]),
                          ANY_NUMBER, max_size=3)


@pytest.fixture(scope="module")
def env(prepared):
    e = gym.make("DualArmRegrasp-v0", object="l_block")
    e.reset(seed=0)  # see test_bad_input: Gymnasium's passive checker wants a first reset that succeeds
    yield e
    e.close()


def _play(env, actions: list, masked: list) -> None:
    """Arbitrary actions, then some the mask allows (those that plan and move the robot), each leaving it well."""
    done = False
    for a in actions + [None] * len(masked):
        if done:
            break
        if a is None:
            feasible = np.flatnonzero(env.unwrapped.action_masks())
            if not len(feasible):
                break
            a = int(feasible[masked.pop() % len(feasible)])
        obs, reward, terminated, truncated, info = env.step(a)
        _well(env, obs, reward)
        done = terminated or truncated


def _well(env, obs, reward=0.0) -> None:
    assert env.observation_space.contains(obs)
    assert all(np.all(np.isfinite(v)) for v in obs.values()) and np.isfinite(reward)


@settings(max_examples=500, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture],
          derandomize=True)
@given(seed=st.integers(0, 2**31 - 1), options=OPTIONS,
       actions=st.lists(st.one_of(st.integers(-2, 3000), st.floats(allow_nan=True), st.booleans(),
                                  st.integers(0, 3000).map(np.int64)), max_size=4),
       masked=st.lists(st.integers(0, 10**6), max_size=3))
def test_any_options_and_actions_leave_the_env_well(env, seed, options, actions, masked):
    try:
        obs, info = env.reset(seed=seed, options=options)
    except ValueError:  # the documented refusal of bad options: the env stays usable
        obs, info = env.reset(seed=seed)
    _well(env, obs)
    _play(env, actions, masked)


@pytest.fixture(scope="module")
def multi_env(prepared):
    e = gym.make("SingleArmRegrasp-v0", objects=["l_block", "box_part"], execution="abstract")
    e.reset(seed=0)
    yield e
    e.close()


@settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture],
          derandomize=True)
@given(seed=st.integers(0, 2**31 - 1), obj=st.one_of(ANY_NUMBER, st.sampled_from(["l_block", "box_part", "x"])),
       actions=st.lists(st.one_of(st.integers(-2, 3000), st.integers(0, 3000).map(np.int64)), max_size=4),
       masked=st.lists(st.integers(0, 10**6), max_size=3))
def test_any_object_option_and_actions_leave_a_multi_object_env_well(multi_env, seed, obj, actions, masked):
    env = multi_env
    try:
        obs, info = env.reset(seed=seed, options={"object": obj})
    except ValueError:
        obs, info = env.reset(seed=seed)
    _well(env, obs)
    assert info["object"] in ("l_block", "box_part")
    _play(env, actions, masked)
