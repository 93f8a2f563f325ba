"""SB3 training on both environments, behaviour cloning from the experts, evaluation, and saved policies."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("sb3_contrib")

from agents.evaluation import evaluate  # noqa: E402
from agents.sb3 import ModelPolicy, load_model  # noqa: E402
from agents.training import load_config  # noqa: E402
from regrasp_gym.env import goal_distances  # noqa: E402

pytestmark = pytest.mark.slow  # minutes of episodes and training


@pytest.mark.parametrize("env_id", ["SingleArmRegrasp-v0", "DualArmRegrasp-v0"])
@pytest.mark.parametrize("algo", ["maskable_ppo", "ppo", "dqn"])
def test_each_algorithm_trains_saves_loads_and_evaluates_on_both_envs(env_id, algo, tmp_path, cache, train_script):
    train_sb3, evaluate_script = train_script("train_sb3"), train_script("evaluate")
    # Two environment processes for masked PPO on the single-arm env: the SubprocVecEnv path.
    n_envs = 2 if (algo, env_id) == ("maskable_ppo", "SingleArmRegrasp-v0") else 1
    config = []
    if algo == "dqn":  # its shipped config waits 500 steps before learning: learn within the test's 300
        import yaml

        table = yaml.safe_load((Path(train_sb3.CONFIGS) / "dqn.yml").read_text())
        table[env_id]["learning_starts"] = 50
        (tmp_path / "dqn.yml").write_text(yaml.safe_dump(table))
        config = ["--config", str(tmp_path / "dqn.yml")]
    # Masked PPO trains as README advises, in abstract execution (its every action is feasible, so each step
    # plans); the evaluation below plays the model in kinematic execution. PPO and DQN train kinematically.
    execution = "abstract" if algo == "maskable_ppo" else "kinematic"
    path = train_sb3.main(["--env", env_id, "--algo", algo, "--timesteps", "300", "--n-envs", str(n_envs),
                           "--eval-freq", "100", "--eval-episodes", "2", "--checkpoint-freq", "100",
                           "--execution", execution, "--out", str(tmp_path / "run"), "--no-progress", *config])
    tmp_path = tmp_path / "run"  # the run's folder from here on
    assert path.is_file() and (tmp_path / "config.yml").is_file()
    used = load_config(tmp_path / "config.yml", env_id)
    assert used["env_kwargs"]["execution"] == execution and used["env_kwargs"]["object"] == "t_tube"
    assert load_model(tmp_path / f"{algo}_{env_id}_best.zip").num_timesteps > 0
    assert list((tmp_path / "checkpoints").glob("*.zip"))
    with np.load(tmp_path / "evaluations.npz") as z:  # evaluations with the success rate of every episode
        assert z["successes"].shape[1] == 2 and len(z["timesteps"]) >= 1
    model = load_model(path)
    assert model.num_timesteps >= 300
    # It learned, not only acted: gradient steps moved the weights from the first checkpoint's.
    first = min((tmp_path / "checkpoints").glob("*.zip"), key=lambda p: int(p.stem.split("_")[-2]))
    early, late = load_model(first).policy.state_dict(), model.policy.state_dict()
    assert any(not np.allclose(early[k].cpu().numpy(), late[k].cpu().numpy()) for k in late)
    table = evaluate_script.main(["--env", env_id, "--episodes", "2", "--policies", f"mine={path}", "random"])
    s = table["mine"]
    assert s["episodes"] == 2 and 0 <= s["low"] <= s["success"] <= s["high"] <= 1
    assert 1 <= s["steps"] <= 16 and np.isfinite(s["planning_time"]) and s["execution_time"] >= 0
    assert sum(n for _, n in s["cells"].values()) == 2 and sum(k for k, _ in s["cells"].values()) == s["successes"]


def test_a_config_without_the_env_is_refused(tmp_path, train_script):
    train_sb3 = train_script("train_sb3")
    bad = tmp_path / "c.yml"
    bad.write_text("OtherEnv-v0: {n_timesteps: 10}\n")
    with pytest.raises(SystemExit) as e:
        train_sb3.main(["--env", "SingleArmRegrasp-v0", "--algo", "ppo", "--config", str(bad), "--out", str(tmp_path)])
    assert e.value.code == 2
    with pytest.raises(ValueError, match="cannot tell the algorithm"):
        load_model(bad)


def test_behaviour_cloning_matches_the_expert_on_its_tasks_and_beats_random_on_new_ones(tmp_path, cache, train_script):
    train_bc = train_script("train_bc")

    # Cloned from the expert's episodes in abstract execution, as README advises, and played on the same tasks
    # in kinematic execution, every motion planned and played back.
    path = train_bc.main(["--env", "SingleArmRegrasp-v0", "--episodes", "20", "--execution", "abstract",
                          "--out", str(tmp_path)])
    trained = evaluate("SingleArmRegrasp-v0", ["expert", f"bc={path}"], 20, 0, {"object": "t_tube"})
    expert, bc = trained["expert"], trained["bc"]
    assert expert["successes"] >= 4  # the expert solves some of the 20 training tasks
    assert bc["success"] >= 0.8 * expert["success"]
    held_out = evaluate("SingleArmRegrasp-v0", ["random", f"bc={path}"], 40, 1000,
                        {"object": "t_tube", "execution": "abstract"})
    assert held_out["bc"]["success"] > held_out["random"]["success"]

    # The saved policy acts as the trained one did, observation by observation, under the same masks.
    from agents.bc import Demonstrations
    from sb3_contrib import MaskablePPO

    demos = Demonstrations.load(tmp_path / "demonstrations.npz")
    again = MaskablePPO.load(path, device="cpu")
    for t in range(len(demos)):
        obs = {k: v[t] for k, v in demos.observations.items()}
        a, _ = again.predict(obs, deterministic=True, action_masks=demos.masks[t])
        b, _ = load_model(path).predict(obs, deterministic=True, action_masks=demos.masks[t])
        assert int(a) == int(b) and demos.masks[t][int(a)]
    # On its own demonstrations the clone takes the expert's action.
    agree = [int(again.predict({k: v[t] for k, v in demos.observations.items()}, deterministic=True,
                               action_masks=demos.masks[t])[0]) == demos.actions[t] for t in range(len(demos))]
    assert np.mean(agree) >= 0.9


def test_model_policy_passes_the_mask_only_to_masked_models(tmp_path, cache):
    import gymnasium as gym
    from sb3_contrib import MaskablePPO
    from stable_baselines3 import PPO

    import regrasp_gym  # noqa: F401

    env = gym.make("SingleArmRegrasp-v0", object="t_tube")
    try:
        obs, _ = env.reset(seed=3)
        masked = ModelPolicy(MaskablePPO("MultiInputPolicy", env, seed=0, device="cpu"), env)
        plain = ModelPolicy(PPO("MultiInputPolicy", env, seed=0, device="cpu"), env)
        assert masked.masked and not plain.masked
        for _ in range(20):  # a masked policy never picks an infeasible action
            assert env.unwrapped.action_masks()[masked.predict(obs, deterministic=False)[0]]
        assert 0 <= plain.predict(obs)[0] < env.action_space.n
    finally:
        env.close()


def test_a_sampling_model_policy_draws_from_its_masked_distribution_reproducibly(cache):
    import gymnasium as gym
    import torch
    from sb3_contrib import MaskablePPO
    from stable_baselines3 import DQN

    import regrasp_gym  # noqa: F401

    env = gym.make("SingleArmRegrasp-v0", object="t_tube")
    try:
        obs, _ = env.reset(seed=3)
        mask = env.unwrapped.action_masks()
        model = MaskablePPO("MultiInputPolicy", env, seed=0, device="cpu")
        with torch.no_grad():
            probs = model.policy.get_distribution(model.policy.obs_to_tensor(obs)[0],
                                                  action_masks=mask).distribution.probs[0].numpy()

        def draws(seed, n=3000):
            policy = ModelPolicy(model, env, deterministic=False, seed=seed)
            return np.array([policy.predict(obs)[0] for _ in range(n)])

        a = draws(7)
        np.testing.assert_array_equal(a, draws(7))  # the same seed, the same actions
        assert not np.array_equal(a, draws(8))
        assert mask[a].all()
        # Frequencies follow the masked distribution (binomial 4-sigma bounds per action).
        freq = np.bincount(a, minlength=len(mask)) / len(a)
        assert np.all(np.abs(freq - probs) <= 4 * np.sqrt(probs * (1 - probs) / len(a)) + 1e-9)
        # The argmax policy is unchanged by a seed.
        greedy = ModelPolicy(model, env)
        assert greedy.predict(obs)[0] == int(np.argmax(np.where(mask, probs, -1)))
        with pytest.raises(ValueError, match="no action distribution"):
            ModelPolicy(DQN("MultiInputPolicy", env, seed=0, device="cpu", buffer_size=100), env,
                        deterministic=False).predict(obs)
    finally:
        env.close()


def test_a_cloned_policy_is_fine_tuned_by_masked_ppo(tmp_path, cache, train_script):
    train_bc = train_script("train_bc")

    path = train_bc.main(["--env", "SingleArmRegrasp-v0", "--episodes", "6", "--epochs", "5", "--finetune", "128",
                          "--execution", "abstract", "--out", str(tmp_path), "--no-progress"])
    assert path == tmp_path / "finetune" / "maskable_ppo_SingleArmRegrasp-v0.zip" and path.is_file()
    used = load_config(tmp_path / "finetune" / "config.yml", "SingleArmRegrasp-v0")
    assert used["env_kwargs"]["execution"] == "abstract"  # the fine-tuning's environments too
    cloned = load_model(tmp_path / "maskable_ppo_bc_SingleArmRegrasp-v0.zip")
    tuned = load_model(path)
    assert tuned.num_timesteps >= cloned.num_timesteps + 128  # it went on learning from the clone


def test_demonstration_returns_are_the_discounted_rewards(cache):
    import gymnasium as gym

    import regrasp_gym  # noqa: F401
    from agents import SingleArmExpert
    from agents.bc import collect_demonstrations

    env = gym.make("SingleArmRegrasp-v0", object="t_tube")
    try:
        d = collect_demonstrations(env, SingleArmExpert(env), range(8), gamma=0.5)
    finally:
        env.close()
    assert d.success.sum() >= 1 and set(d.episode) == set(np.flatnonzero(d.success))
    for e in np.unique(d.episode):
        r = d.returns[d.episode == e]
        # Sparse reward: -1 after every step short of the goal, 0 on reaching it; the expert's feasible steps.
        T = len(r)
        np.testing.assert_allclose(r, [-(1 - 0.5 ** (T - 1 - t)) / (1 - 0.5) for t in range(T)], atol=1e-6)
    assert d.masks[np.arange(len(d)), d.actions].all()


@pytest.mark.parametrize("copy_info_dict", [False, True])
def test_her_relabels_goals_as_the_episode_scores_them(cache, copy_info_dict):
    import gymnasium as gym
    from stable_baselines3 import DQN, HerReplayBuffer

    import regrasp_gym  # noqa: F401

    class Infos(gym.Wrapper):  # the step infos, in the order the buffer stores the transitions
        def step(self, action):
            out = super().step(action)
            seen.append(out[4])
            return out

    seen: list[dict] = []
    env = Infos(gym.make("SingleArmRegrasp-v0", object="l_block"))
    try:
        # SB3's default (copy_info_dict=False) gives compute_reward empty infos: the release must be in the goals.
        model = DQN("MultiInputPolicy", env, replay_buffer_class=HerReplayBuffer, learning_starts=10**6,
                    replay_buffer_kwargs={"n_sampled_goal": 4, "goal_selection_strategy": "future",
                                          "copy_info_dict": copy_info_dict},
                    exploration_initial_eps=1.0, seed=0, device="cpu")
        model.learn(total_timesteps=150)  # transitions only: no gradient step before learning_starts
        buf, u = model.replay_buffer, env.unwrapped
        n = buf.pos
        achieved, desired = buf.next_observations["achieved_goal"][:n, 0], buf.next_observations["desired_goal"][:n, 0]
        infos = seen[:n]
        held = [i for i in range(n) if not infos[i]["released"]]
        assert held and len(held) < n  # some transitions end with the object in a hand, some with it put down
        np.testing.assert_array_equal(achieved[:, 9], [float(i["released"]) for i in infos])
        # The stored step rewards are compute_reward's on the real goals ...
        np.testing.assert_allclose(buf.rewards[:n, 0], u.compute_reward(achieved, desired, infos))
        # ... and a goal relabelled to where the object ended is reached only where the hand let go, as
        # is_success says, whether or not the infos come with it.
        penalty = u.failure_penalty * np.array([i["failure"] in ("invalid", "ik", "collision", "motion") for i in infos])
        let_go = np.array([0.0 if i["released"] else -1.0 for i in infos])
        relabelled = np.array([u.compute_reward(achieved[t], np.r_[achieved[t, :9], 1.0], infos[t]) for t in range(n)])
        np.testing.assert_array_equal(relabelled + penalty, let_go)
        np.testing.assert_array_equal(u.compute_reward(achieved, np.c_[achieved[:, :9], np.ones(n)], [{}] * n), let_go)
        # What HER samples: a sampled goal, real or relabelled, scores as reached exactly where its pose is
        # reached with the object let go.
        batch = buf.sample(256, env=None)
        a = batch.next_observations["achieved_goal"].numpy()
        d = batch.next_observations["desired_goal"].numpy()
        r = batch.rewards.numpy().ravel()
        assert (d[:, 9] == 0.0).any()  # some relabelled goals are poses the object had in a hand: never reached
        pos, rot = goal_distances(a, d)
        reached = (pos <= 0.01) & (rot <= np.radians(3.0)) & (a[:, 9] == 1.0)
        p = u.failure_penalty  # a failed action's penalty: in the stored real rewards, and relabelled with the infos
        assert np.isin(r[reached], [0.0, -p]).all() and np.isin(r[~reached], [-1.0, -1.0 - p]).all()
        assert reached.any() and not reached.all()  # the future strategy hits some goals and misses some
    finally:
        env.close()
