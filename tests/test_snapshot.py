"""Snapshots of an environment: get_state/set_state, pickling and deepcopy restore the observation, mask and future."""

from __future__ import annotations

import copy
import pickle

import gymnasium as gym
import numpy as np
import pytest

import regrasp_gym  # noqa: F401
from agents import SingleArmExpert

pytestmark = pytest.mark.slow  # expert episodes, replayed


def _play(env, actions) -> list:
    out = []
    for a in actions:
        obs, reward, terminated, truncated, info = env.step(a)
        out.append((obs["observation"].copy(), reward, terminated, info["failure"], info["action_mask"].copy()))
    return out


def _same(a: list, b: list) -> None:
    assert len(a) == len(b)
    for x, y in zip(a, b):
        np.testing.assert_allclose(x[0], y[0], atol=1e-4)  # a released object settles by physics (contact caches)
        assert x[1:4] == y[1:4]
        np.testing.assert_array_equal(x[4], y[4])


@pytest.mark.parametrize("name", ["SingleArmRegrasp-v0", "DualArmRegrasp-v0"])
def test_a_snapshot_restores_the_observation_the_mask_and_the_future(name, prepared, handovers):
    env = gym.make(name, object="box_part")
    try:
        obs, _ = env.reset(seed=7, options={"init_placement": 0, "goal_placement": 1})
        expert = SingleArmExpert(env) if name.startswith("Single") else None
        first = [expert.predict(obs)[0]] if expert else [int(np.flatnonzero(env.unwrapped.action_masks())[0])]
        held_obs = _play(env, first)[-1][0]  # into the episode: the object in a hand
        u = env.unwrapped
        snap, mask = u.get_state(), u.action_masks()
        rng = np.random.default_rng(0)
        actions = [int(rng.choice(np.flatnonzero(u.action_masks())))] + list(rng.integers(0, u.actions.n, 2))
        ahead = _play(env, actions)
        u.set_state(snap)
        np.testing.assert_array_equal(u.action_masks(), mask)
        np.testing.assert_allclose(u.step(-1)[0]["observation"], held_obs, atol=1e-12)  # an invalid action: no change
        u.set_state(snap)
        _same(_play(env, actions), ahead)
        # A pickled copy and a deep copy, taken at the snapshot, have the same future too.
        u.set_state(snap)
        for twin in (pickle.loads(pickle.dumps(env)), copy.deepcopy(env)):
            try:
                assert twin.unwrapped.spec.id == name
                np.testing.assert_array_equal(twin.unwrapped.action_masks(), mask)
                _same(_play(twin, actions), ahead)
            finally:
                twin.close()
    finally:
        env.close()
