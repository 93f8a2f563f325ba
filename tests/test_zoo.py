"""RL Zoo interoperability: its hyperparameter forms read safely, its preprocessing in training and evaluation,
the algorithm read from a saved zip, and a model trained by rl_zoo3 itself evaluated here."""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import yaml

pytest.importorskip("sb3_contrib")

from agents import sb3, zoo
from agents.sb3 import ModelPolicy, algo_from_zip, load_model
from agents.zoo import read_entry, safe_eval, saved_entry, saved_stats

ENV = "SingleArmRegrasp-v0"


def test_the_zoo_forms_of_policy_kwargs_are_read():
    import torch

    assert safe_eval("dict(net_arch=[256, 256], activation_fn=nn.ReLU, ortho_init=False)") == {
        "net_arch": [256, 256], "activation_fn": torch.nn.ReLU, "ortho_init": False}
    assert safe_eval("dict(net_arch=dict(pi=[64], vf=[64]))") == {"net_arch": {"pi": [64], "vf": [64]}}
    assert safe_eval("dict(optimizer_class=th.optim.RMSprop, activation_fn=torch.nn.Tanh, log_std_init=-2.5)") == {
        "optimizer_class": torch.optim.RMSprop, "activation_fn": torch.nn.Tanh, "log_std_init": -2.5}
    assert safe_eval("{'norm_obs': True, 'norm_reward': False, 'clip_obs': 10.0}") == {
        "norm_obs": True, "norm_reward": False, "clip_obs": 10.0}
    assert safe_eval("dict(net_arch=list([dict(pi=[8], vf=[8])]), pair=tuple([1, 2]), none=None)") == {
        "net_arch": [{"pi": [8], "vf": [8]}], "pair": (1, 2), "none": None}


@pytest.mark.parametrize("text", [
    "__import__('os').system('x')", "os.system('x')", "os.system", "nn.Module.__subclasses__()",
    "nn.Module.__subclasses__", "th.load", "torch.cuda", "().__class__", "dict(**x)", "open('f')", "sys",
    "nn.functional.relu", "lambda: 0", "[c for c in 'ab']", "1 + 2", "dict(a=nn.Foo)", "dict(a=",
])
def test_anything_else_is_a_one_line_error_naming_the_text(text):
    with pytest.raises(ValueError, match="cannot read") as e:
        safe_eval(text)
    assert repr(text) in str(e.value) and "\n" not in str(e.value)


def test_lin_schedules_fall_linearly_to_zero():
    kw = read_entry({"learning_rate": "lin_3e-4", "clip_range": "lin_0.2", "clip_range_vf": 0.5}).algo_kwargs
    assert kw["learning_rate"](1.0) == pytest.approx(3e-4) and kw["learning_rate"](0.5) == pytest.approx(1.5e-4)
    assert kw["clip_range"](1.0) == pytest.approx(0.2) and kw["clip_range"](0.5) == pytest.approx(0.1)
    assert kw["learning_rate"](0.0) == 0.0 and kw["clip_range_vf"] == 0.5  # numbers stay numbers
    with pytest.raises(ValueError, match="learning_rate"):
        read_entry({"learning_rate": "exp_3e-4"})


def test_entries_read_the_zoo_forms():
    e = read_entry({"normalize": "{'norm_obs': True, 'norm_reward': False}", "gamma": 0.9, "frame_stack": 2,
                    "env_wrapper": "gymnasium.wrappers.TimeLimit", "policy_kwargs": "dict(net_arch=[8])",
                    "replay_buffer_kwargs": "dict(n_sampled_goal=4)", "n_envs": 3, "n_timesteps": 50,
                    "env_kwargs": {"object": "l_block"}, "train_freq": [4, "step"]})
    assert e.normalize == {"norm_obs": True, "norm_reward": False, "gamma": 0.9}  # the algorithm's discount, as the zoo
    assert e.frame_stack == 2 and e.env_wrappers == (("gymnasium.wrappers.TimeLimit", {}),)
    assert e.algo_kwargs == {"gamma": 0.9, "policy_kwargs": {"net_arch": [8]}, "train_freq": (4, "step"),
                             "replay_buffer_kwargs": {"n_sampled_goal": 4}}
    assert (e.n_envs, e.n_timesteps, e.env_kwargs) == (3, 50, {"object": "l_block"})
    assert read_entry({"normalize": True}).normalize == {} and read_entry({"normalize": False}).normalize is None
    assert read_entry({"normalize": "dict(norm_reward=False)"}).normalize == {"norm_reward": False}
    assert read_entry({"normalize": {"norm_obs": False}}).normalize == {"norm_obs": False}
    wrappers = read_entry({"env_wrapper": ["gymnasium.wrappers.FlattenObservation",
                                           {"gymnasium.wrappers.TimeLimit": {"max_episode_steps": 8}}],
                           "callback": {"stable_baselines3.common.callbacks.StopTrainingOnMaxEpisodes":
                                        {"max_episodes": 3}}})
    assert wrappers.env_wrappers == (("gymnasium.wrappers.FlattenObservation", {}),
                                     ("gymnasium.wrappers.TimeLimit", {"max_episode_steps": 8}))
    assert wrappers.callbacks == (("stable_baselines3.common.callbacks.StopTrainingOnMaxEpisodes", {"max_episodes": 3}),)
    from stable_baselines3 import HerReplayBuffer

    assert read_entry({"replay_buffer_class": "HerReplayBuffer"}).algo_kwargs["replay_buffer_class"] is HerReplayBuffer
    plain = read_entry(yaml.safe_load((Path(__file__).parents[1] / "train/configs/ppo.yml").read_text())[ENV])
    assert not plain.vec_preprocessing and plain.algo_kwargs["policy_kwargs"] == {"net_arch": [256, 256]}


@pytest.mark.parametrize("entry, message", [
    ({"vec_env_wrapper": "x.Y"}, "vec_env_wrapper is not supported"),
    ({"monitor_kwargs": "dict()"}, "monitor_kwargs is not supported"),
    ({"noise_type": "normal", "noise_std": 0.1}, "noise_type is not supported"),
    ({"frame_stack": 0}, "frame_stack must be a positive integer"),
    ({"normalize": "dict(norm_everything=True)"}, "unknown VecNormalize argument"),
    ({"env_wrapper": "TimeLimit"}, "not a dotted class path"),
    ({"env_wrapper": {"a.B": {}, "c.D": {}}}, "must have one key"),
    ({"policy_kwargs": "[1, 2]"}, "policy_kwargs must be a dict"),
    ({"replay_buffer_class": "MyBuffer"}, "replay_buffer_class"),
])
def test_what_cannot_be_used_is_a_one_line_error(entry, message):
    with pytest.raises(ValueError, match=message) as e:
        read_entry(entry)
    assert "\n" not in str(e.value)


def test_the_command_line_refuses_unknown_hyperparameters_in_one_line(tmp_path, train_script, capsys):
    train_sb3 = train_script("train_sb3")
    for entry, message in [({"n_epochs": 2, "target_update_interval": 5}, "target_update_interval: not "),
                           ({"seed": 3}, "seed: set by the command line"),
                           ({"vec_env_wrapper": "a.B"}, "vec_env_wrapper is not supported"),
                           ({"env_wrapper": "no_such_module.Wrapper"}, "cannot import no_such_module.Wrapper"),
                           ({"policy_kwargs": "dict(a=__import__('os'))"}, "cannot read")]:
        (tmp_path / "c.yml").write_text(yaml.safe_dump({ENV: entry}))
        with pytest.raises(SystemExit) as e:
            train_sb3.main(["--env", ENV, "--algo", "ppo", "--config", str(tmp_path / "c.yml"),
                            "--out", str(tmp_path / "run")])
        err = capsys.readouterr().err
        assert e.value.code == 2 and message in err and err.count("\n") == 1
    assert not (tmp_path / "run").exists()  # refused before anything is written
    from agents.training import check_clone_config

    with pytest.raises(ValueError, match="behaviour cloning takes no normalize"):
        check_clone_config({"normalize": True})


def test_a_default_entry_serves_environments_without_their_own(tmp_path):
    from agents.training import load_config

    (tmp_path / "c.yml").write_text("default: {n_timesteps: 5}\nDualArmRegrasp-v0: {n_timesteps: 7}\n")
    assert load_config(tmp_path / "c.yml", ENV) == {"n_timesteps": 5}
    assert load_config(tmp_path / "c.yml", "DualArmRegrasp-v0") == {"n_timesteps": 7}
    (tmp_path / "c.yml").write_text("- 1\n")
    with pytest.raises(ValueError, match="not a mapping"):
        load_config(tmp_path / "c.yml", ENV)


def test_the_command_lines_environment_replaces_the_configured_one_and_a_bad_mode_is_refused(train_script,
                                                                                               capsys):
    from agents.training import with_env_kwargs

    config = {"n_timesteps": 5, "env_kwargs": {"object": "t_tube", "reward_type": "dense"}}
    assert with_env_kwargs(config, object=None, execution="abstract") == {
        "n_timesteps": 5, "env_kwargs": {"object": "t_tube", "reward_type": "dense", "execution": "abstract"}}
    assert with_env_kwargs(config, object="l_block")["env_kwargs"]["object"] == "l_block"
    assert with_env_kwargs(config, object=None, execution=None) is config  # nothing given: as configured
    assert config["env_kwargs"] == {"object": "t_tube", "reward_type": "dense"}  # the given one untouched
    assert with_env_kwargs({"env_kwargs": None}, execution="physics") == {"env_kwargs": {"execution": "physics"}}
    for script, args in (("train_sb3", ["--algo", "ppo"]), ("train_bc", []), ("evaluate", [])):
        with pytest.raises(SystemExit) as e:
            train_script(script).main(["--env", ENV, *args, "--execution", "fast"])
        assert e.value.code == 2 and "invalid choice: 'fast'" in capsys.readouterr().err, script


def test_the_zoos_saved_configuration_is_read_safely(tmp_path):
    from collections import OrderedDict

    path = tmp_path / "config.yml"
    path.write_text(yaml.dump(OrderedDict([("normalize", "dict(norm_reward=False)"), ("frame_stack", 2),
                                           ("env_kwargs", {"object": "l_block"})])))
    assert path.read_text().startswith("!!python/object/apply:collections.OrderedDict")
    assert zoo.load_yaml(path) == {"normalize": "dict(norm_reward=False)", "frame_stack": 2,
                               "env_kwargs": {"object": "l_block"}}
    for evil in ("!!python/object/apply:os.system ['echo x']", "!!python/name:os.system", "!!python/object/new:dict {}"):
        with pytest.raises(yaml.YAMLError):
            yaml.load(evil, Loader=zoo.ZooLoader)  # a SafeLoader subclass


def test_the_algorithm_is_read_from_the_zip(tmp_path):
    import gymnasium as gym
    from sb3_contrib import MaskablePPO
    from stable_baselines3 import A2C, DQN, PPO

    env = gym.make("CartPole-v1")
    for cls, algo in [(MaskablePPO, "maskable_ppo"), (PPO, "ppo"), (DQN, "dqn")]:
        path = tmp_path / f"model_{algo}.zip"  # a name that tells nothing
        cls("MlpPolicy", env, device="cpu").save(path)
        assert algo_from_zip(path) == algo
        assert type(load_model(path)) is cls
        assert type(load_model(path.rename(tmp_path / f"{algo}_named.zip"))) is cls  # the name, as before
    A2C("MlpPolicy", env, device="cpu").save(tmp_path / "other.zip")
    with pytest.raises(ValueError, match="cannot tell the algorithm of other.zip.*pass --algo"):
        load_model(tmp_path / "other.zip")
    PPO("MlpPolicy", env, device="cpu").save(tmp_path / "dqn_misnamed.zip")
    assert type(load_model(tmp_path / "dqn_misnamed.zip", "ppo")) is PPO  # --algo decides over the name
    (tmp_path / "junk.zip").write_bytes(b"not a zip")
    with pytest.raises(ValueError, match="no SB3 model zip"):
        algo_from_zip(tmp_path / "junk.zip")


ZOO_CONFIG = {ENV: {
    "policy": "MultiInputPolicy", "n_timesteps": 128, "n_envs": 1, "n_steps": 64, "batch_size": 32, "n_epochs": 2,
    "learning_rate": "lin_3e-4", "clip_range": "lin_0.2", "gamma": 0.95,
    "normalize": "{'norm_obs': True, 'norm_reward': False}", "frame_stack": 2,
    "env_wrapper": [{"gymnasium.wrappers.TimeLimit": {"max_episode_steps": 8}}],
    "policy_kwargs": "dict(net_arch=dict(pi=[32], vf=[32]), activation_fn=nn.ReLU, ortho_init=False)",
    "env_kwargs": {"object": "l_block"}}}


@pytest.mark.slow  # a short training run and a few episodes
def test_a_zoo_style_run_evaluates_through_its_preprocessing(tmp_path, cache, train_script):
    from agents.evaluation import evaluate
    from agents.experts import rollout
    from agents.sb3 import make_env

    (tmp_path / "zoo.yml").write_text(yaml.safe_dump(ZOO_CONFIG))
    path = train_script("train_sb3").main(["--env", ENV, "--algo", "ppo", "--config", str(tmp_path / "zoo.yml"),
                                           "--eval-freq", "64", "--eval-episodes", "1", "--checkpoint-freq", "64",
                                           "--out", str(tmp_path / "run"), "--no-progress"])
    run = tmp_path / "run"
    assert yaml.safe_load((run / "config.yml").read_text()) == ZOO_CONFIG  # the entry as given
    assert (run / "vecnormalize.pkl").is_file() and (run / "ppo_SingleArmRegrasp-v0_best_vecnormalize.pkl").is_file()
    assert list((run / "checkpoints").glob("*_vecnormalize_*_steps.pkl"))
    model = load_model(path)
    assert model.learning_rate(0.5) == pytest.approx(1.5e-4) and model.observation_space["observation"].shape == (68,)
    assert saved_stats(path, ENV) == run / "vecnormalize.pkl" and saved_entry(path, ENV) == ZOO_CONFIG[ENV]

    # Renamed so that the name does not tell the algorithm: read from the zip; the run's files still apply.
    renamed = run / "mine.zip"
    shutil.copy(path, renamed)
    s = evaluate(ENV, [f"mine={renamed}"], 2, 1000, {"object": "l_block"})["mine"]
    assert s["episodes"] == 2 and 1 <= s["steps"] <= 8  # inside the TimeLimit wrapper of 8 steps

    # The policy sees what the VecEnv pipeline of training gives on the same seed: normalised, stacked 2 deep.
    entry = read_entry(ZOO_CONFIG[ENV])
    env = make_env(ENV, {"object": "l_block"})
    try:
        policy = ModelPolicy.load(renamed, env)
        seen, acted = [], []
        predict = policy.model.predict

        def spy(obs, **kw):
            seen.append(obs)
            action = predict(obs, **kw)
            acted.append(int(np.asarray(action[0]).reshape(-1)[0]))
            return action

        policy.model.predict = spy
        lengths = [r["steps"] for r in rollout(policy.rollout_env, policy, 2, seed=1000)]
    finally:
        env.close()
    assert len(seen) == sum(lengths)
    venv = sb3.make_vec_env(ENV, 1, 1000, {"object": "l_block"}, subprocess=False, wrappers=entry.env_wrappers)
    venv = sb3.preprocess_vec_env(venv, entry, evaluation=True, stats=run / "vecnormalize.pkl")
    try:
        t = 0
        for episode, length in enumerate(lengths):  # each episode from its seed, the second on a new stack
            venv.seed(1000 + episode)
            obs = venv.reset()
            for _ in range(length):
                assert set(seen[t]) == set(obs)
                for key in obs:
                    np.testing.assert_allclose(seen[t][key], obs[key][0], rtol=0, atol=1e-6, err_msg=f"{key} at {t}")
                obs, _, done, _ = venv.step(np.array([acted[t]]))
                t += 1
            assert done[0]  # the same episode, to its end
    finally:
        venv.close()
    first = seen[0]["observation"]
    assert first.shape == (68,) and not first[:34].any() and first[34:].any()  # zeros before the first observation
    if len(seen) > 1:
        np.testing.assert_array_equal(seen[1]["observation"][:34], first[34:])  # then the previous one


@pytest.mark.slow  # rl_zoo3 in a subprocess, then an evaluation
def test_rl_zoo3_trains_on_the_shipped_config_and_its_model_evaluates_here(tmp_path, cache, train_script):
    pytest.importorskip("rl_zoo3")
    # The shipped file as it is, with the zoo's own overrides: one env, a short rollout, and its
    # normalisation and frame stacking, so that the zoo's layout of saved files is read back.
    cmd = [sys.executable, "-m", "rl_zoo3.train", "--algo", "ppo", "--env", ENV, "--gym-packages", "regrasp_gym",
           "--conf-file", str(Path(__file__).parents[1] / "train/configs/ppo.yml"), "-n", "128", "--eval-freq", "-1",
           "--seed", "0", "--device", "cpu", "--num-threads", "1", "--verbose", "0", "-f", str(tmp_path / "logs"),
           "--hyperparams", "n_envs:1", "n_steps:64", "n_epochs:2", "normalize:True", "frame_stack:2",
           "--env-kwargs", "object:'l_block'"]
    done = subprocess.run(cmd, cwd=tmp_path, capture_output=True, text=True, timeout=600, check=False,
                          env={**os.environ, "OMP_NUM_THREADS": "1"})
    assert done.returncode == 0, done.stderr[-2000:]
    run = tmp_path / "logs" / "ppo" / f"{ENV}_1"
    zipped = run / f"{ENV}.zip"
    assert zipped.is_file() and (run / ENV / "vecnormalize.pkl").is_file()
    assert algo_from_zip(zipped) == "ppo"  # the zoo names it after the environment
    assert saved_entry(zipped, ENV)["frame_stack"] == 2 and saved_stats(zipped, ENV) == run / ENV / "vecnormalize.pkl"
    table = train_script("evaluate").main(["--env", ENV, "--object", "l_block", "--episodes", "2",
                                           "--policies", f"zoo={zipped}"])
    s = table["zoo"]
    assert s["episodes"] == 2 and 1 <= s["steps"] <= 16 and 0 <= s["low"] <= s["success"] <= s["high"] <= 1
