"""The Gymnasium environments: API checks, determinism, robustness, rendering, vectorisation."""

from __future__ import annotations

import gc
import os
import subprocess
import sys

import gymnasium as gym
import numpy as np
import pybullet as pb
import pytest

import regrasp_gym  # noqa: F401  (registers the environments)
from regrasp_gym.env import goal_distances, pose_goal

# Its module fixture is costly: the whole module runs on one test worker.
pytestmark = pytest.mark.xdist_group("test_env")

ENVS = ("SingleArmRegrasp-v0", "DualArmRegrasp-v0")
TIMES = ("planning_time", "execution_time")  # wall-clock seconds: the only info that may differ between runs


@pytest.fixture(scope="module")
def envs(prepared, handovers):
    made = {name: gym.make(name, object="l_block") for name in ENVS}
    yield made
    for env in made.values():
        env.close()


def test_make_without_a_prior_import(cache):
    code = ("import gymnasium as gym, sys; env = gym.make('regrasp_gym:SingleArmRegrasp-v0', object='l_block');"
            "obs, info = env.reset(seed=1); assert 'regrasp_gym' in sys.modules; "
            "print(env.spec.max_episode_steps, env.action_space.n); env.close()")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True, env=os.environ)
    steps, n = out.stdout.split()
    assert int(steps) > 0 and int(n) > 100


@pytest.mark.parametrize("name", ENVS)
@pytest.mark.parametrize("render_mode", [None, "rgb_array"])
def test_gymnasium_and_sb3_checkers_pass(name, render_mode, prepared, handovers, monkeypatch):
    from gymnasium.utils.env_checker import check_env

    monkeypatch.delenv("DISPLAY", raising=False)  # headless, whatever the machine: 'human' must still make an env
    env = gym.make(name, object="l_block", render_mode=render_mode)
    try:
        check_env(env.unwrapped)  # default arguments: every listed render mode is made and rendered
        pytest.importorskip("stable_baselines3")
        from stable_baselines3.common.env_checker import check_env as sb3_check

        sb3_check(env.unwrapped, warn=True)
    finally:
        env.close()


def test_the_info_mask_samples_the_action_space(envs):
    env = envs["SingleArmRegrasp-v0"]
    _, info = env.reset(seed=2)
    mask = info["action_mask"]
    assert mask.dtype == np.int8 and env.unwrapped.action_masks().dtype == bool
    np.testing.assert_array_equal(mask.astype(bool), env.unwrapped.action_masks())
    picks = {int(env.action_space.sample(mask=mask)) for _ in range(20)}
    assert all(env.unwrapped.action_masks()[a] for a in picks)


def test_spaces_and_action_decoding(envs):
    env = envs["DualArmRegrasp-v0"].unwrapped
    A = env.actions
    kinds = [env.actions.decode(a).kind for a in range(A.n)]
    assert kinds.count("pick") == 2 * A.n_grasps and kinds.count("receive") == A.n_grasps
    assert kinds.count("present") == len(env.handovers.rotations) == 336
    assert kinds.count("place") == A.n_placements * (A.yaw_bins + 1)
    for a in (0, A.start("place") + 3, A.start("present") + 5, A.n - 1):
        assert A.encode(A.decode(a)) == a
    assert env.describe_action(A.start("place")) == "place(placement 0, yaw bin 0)"
    with pytest.raises(ValueError, match="outside"):
        A.decode(A.n)


def test_compute_reward_is_vectorised(envs):
    env = envs["SingleArmRegrasp-v0"].unwrapped
    obs, _ = env.reset(seed=3)
    g = np.stack([obs["desired_goal"]] * 5)
    a = g.copy()
    a[1, 0] += 0.02  # 2 cm off
    a[2, 3:9] = pose_goal(np.diag([-1.0, -1.0, 1.0, 1.0]) @ np.eye(4))[3:9]  # turned 180 degrees (from identity)
    a[3, 9] = 0.0  # at the goal pose, but still in a hand
    r = env.compute_reward(a, g, {})
    assert r.shape == (5,) and r[0] == 0.0 and r[1] == -1.0 and r[3] == -1.0 and r[4] == 0.0
    assert g[:, 9].tolist() == [1.0] * 5  # the goal is always the object let go
    pos, rot = goal_distances(a, g)
    assert pos.shape == rot.shape == (5,) and abs(pos[1] - 0.02) < 1e-12
    # A failed action's penalty holds for every goal of a batch that comes with one info.
    failed = env.compute_reward(a, g, {"failure": "ik"})
    np.testing.assert_array_equal(failed, r - env.failure_penalty)
    per_goal = env.compute_reward(a[:2], g[:2], [{"failure": "ik"}, {"failure": ""}])
    np.testing.assert_array_equal(per_goal, r[:2] - env.failure_penalty * np.array([1.0, 0.0]))


def test_the_task_before_reset_says_to_reset(prepared):
    env = gym.make("SingleArmRegrasp-v0", object="l_block")
    try:
        with pytest.raises(gym.error.ResetNeeded, match="reset"):
            env.unwrapped.task
    finally:
        env.close()


def test_a_seeded_episode_is_the_same_after_other_episodes(prepared):
    # Bullet's contact points and sleep timers outlive a teleport: before a seeded reset made a new
    # simulation, this episode's settled poses came out 1.6e-5 m apart after another episode.
    def episode(env, seed):
        rng = np.random.default_rng(seed)
        obs, _ = env.reset(seed=seed)
        trace = [obs]
        for _ in range(12):
            obs, _, terminated, truncated, _ = env.step(int(rng.choice(np.flatnonzero(env.unwrapped.action_masks()))))
            trace.append(obs)
            if terminated or truncated:
                break
        return trace

    fresh, used = (gym.make("SingleArmRegrasp-v0", object="box_part") for _ in range(2))
    try:
        episode(used, 3)
        for a, b in zip(episode(fresh, 2), episode(used, 2), strict=True):
            for k in a:
                np.testing.assert_array_equal(a[k], b[k])
    finally:
        fresh.close()
        used.close()


@pytest.mark.parametrize("name", ENVS)
def test_same_seed_same_episode(name, prepared, handovers):
    runs = []
    for _ in range(2):
        env = gym.make(name, object="l_block")
        rng = np.random.default_rng(7)
        obs, info = env.reset(seed=11)
        trace = [(obs, info)]
        for _ in range(50):
            mask = env.unwrapped.action_masks()
            a = int(rng.choice(np.flatnonzero(mask))) if mask.any() else 0
            out = env.step(a)
            trace.append(out)
            if out[2] or out[3]:
                trace.append(env.reset())
        env.close()
        runs.append(trace)
    for x, y in zip(*runs):
        assert len(x) == len(y)
        for u, v in zip(x, y):
            if isinstance(u, dict) and "observation" in u:
                for k in u:
                    np.testing.assert_array_equal(u[k], v[k])
            elif isinstance(u, dict):
                assert {k: str(val) for k, val in u.items() if k not in TIMES} == \
                       {k: str(val) for k, val in v.items() if k not in TIMES}
            else:
                assert u == v


def test_random_actions_never_crash_or_give_nan(envs):
    rng = np.random.default_rng(0)
    steps = executed = 0
    for name, env in envs.items():
        env.reset(seed=5)
        for _ in range(1000):
            mask = env.unwrapped.action_masks()
            a = int(rng.integers(env.action_space.n))  # uniformly: mostly masked out, some feasible
            obs, reward, terminated, truncated, info = env.step(a)
            steps += 1
            assert np.isfinite(reward)
            assert env.observation_space.contains(obs), name
            assert all(np.all(np.isfinite(v)) for v in obs.values())
            assert info["failure"] in ("", "invalid", "ik", "collision", "motion", "dropped", "stuck")
            if not mask[a]:
                assert info["failure"] in ("invalid", "ik", "collision") and reward < -1.0
            executed += bool(mask[a]) and not info["failure"]
            if terminated or truncated:
                env.reset()
    assert steps == 2000 and executed > 20
    # Out-of-range and odd actions are invalid, not errors.
    env = envs["SingleArmRegrasp-v0"]
    env.reset(seed=0)
    for bad in (-1, env.action_space.n, 10**12, 2.5, "3", None):
        assert env.unwrapped.step(bad)[4]["failure"] == "invalid", bad
    # A numpy integer is the action of its value.
    results = []
    for a in (3, np.int64(3)):
        env.reset(seed=0)
        obs, reward, *_, info = env.unwrapped.step(a)
        results.append((reward, info["failure"], obs["observation"].tolist()))
    assert results[0] == results[1]


def test_rgb_frames_show_the_scene(prepared):
    env = gym.make("SingleArmRegrasp-v0", object="l_block", render_mode="rgb_array", camera_width=160,
                   camera_height=120)
    try:
        env.reset(seed=2)
        first = env.render()
        assert first.shape == (120, 160, 3) and first.dtype == np.uint8 and first.std() > 10
        u = env.unwrapped
        T = u.world.pose("object")
        T[1, 3] += 0.08  # the object moves 8 cm sideways
        u.world.set_pose("object", T)
        moved = env.render()
        assert np.mean(np.any(moved != first, axis=2)) > 0.002
    finally:
        env.close()
        env.close()  # closing twice is safe


def test_subproc_vec_env_runs_both(prepared, handovers):
    pytest.importorskip("stable_baselines3")
    from stable_baselines3.common.vec_env import SubprocVecEnv

    for name in ENVS:
        # Workers start afresh: the "module:" form of the id imports the package there.
        vec = SubprocVecEnv([lambda name=name: gym.make(f"regrasp_gym:{name}", object="l_block")] * 2)
        try:
            obs = vec.reset()
            masks = np.stack(vec.env_method("action_masks"))
            actions = [int(np.flatnonzero(m)[0]) for m in masks]
            obs, rewards, dones, infos = vec.step(np.array(actions))
            assert obs["observation"].shape == (2, 34) and rewards.shape == (2,)
        finally:
            vec.close()
        vec.close()


def test_make_close_cycles_leak_nothing(prepared):
    import resource

    def connections():
        # pybullet hands out increasing client ids; a leak leaves earlier ones connected.
        return sum(pb.isConnected(physicsClientId=i) for i in range(2000))

    before_conn = connections()
    env = gym.make("SingleArmRegrasp-v0", object="l_block")
    env.close()
    gc.collect()
    rss0 = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
    for _ in range(200):
        env = gym.make("SingleArmRegrasp-v0", object="l_block")
        env.reset(seed=0)
        env.close()
    gc.collect()
    grown_mb = (resource.getrusage(resource.RUSAGE_SELF).ru_maxrss - rss0) / 1024
    assert connections() == before_conn
    assert grown_mb < 50, grown_mb
