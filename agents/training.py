"""Training agents on the regrasp environments: SB3 algorithms from a configuration, and behaviour cloning.

Configurations are RL Zoo style: a YAML file holds one entry per environment id
(``n_timesteps``, ``n_envs``, ``policy``, ``env_kwargs`` and the algorithm's own arguments).
``train`` runs the environments in ``n_envs`` processes, evaluates a separate environment
every ``eval_freq`` steps (masked PPO under the mask), keeps the best model and periodic
checkpoints, and logs to TensorBoard when it is installed. ``clone`` has an expert play
seeded episodes and trains masked PPO's policy on its actions. ``train/train_sb3.py`` and
``train/train_bc.py`` are the command lines.
"""

from __future__ import annotations

import importlib.util
from pathlib import Path

import yaml

from .bc import behaviour_clone, collect_demonstrations
from .experts import EXPERTS
from .sb3 import algo_class, make_env, make_vec_env

OWN_KEYS = ("n_timesteps", "n_envs", "policy", "env_kwargs")  # the rest goes to the algorithm


def load_config(path, env_id: str) -> dict:
    """An environment's hyperparameters from a YAML file of entries per environment id (RL Zoo style)."""
    path = Path(path)
    try:
        table = yaml.safe_load(path.read_text()) or {}
    except (OSError, yaml.YAMLError) as e:
        raise ValueError(f"cannot read the configuration {path}: {e}") from e
    if env_id not in table:
        raise ValueError(f"{path} has no entry for {env_id} (it has {', '.join(table) or 'none'})")
    return dict(table[env_id])


def model_name(algo: str, env_id: str) -> str:
    """The file name (without .zip) of a trained model: algorithm first, so that it can be loaded by name."""
    return f"{algo}_{env_id}"


def train(env_id: str, algo: str, config: dict, out, seed: int = 0, eval_freq: int = 2000,
          eval_episodes: int = 20, checkpoint_freq: int = 10000, progress: bool = True, init=None,
          verbose: int = 1):
    """Train as configured; the model (also saved as OUT/<algo>_<env>.zip)."""
    from stable_baselines3.common.callbacks import CheckpointCallback, EvalCallback
    from stable_baselines3.common.monitor import Monitor

    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    config = dict(config)
    (out / "config.yml").write_text(yaml.safe_dump({env_id: config}, sort_keys=False))
    n_envs, timesteps = int(config.get("n_envs", 1)), int(config.get("n_timesteps", 10000))
    env_kwargs = config.get("env_kwargs") or {}
    kwargs = {k: v for k, v in config.items() if k not in OWN_KEYS}
    env = make_vec_env(env_id, n_envs, seed, env_kwargs)
    cls = algo_class(algo)
    tb = str(out / "tb") if importlib.util.find_spec("tensorboard") else None
    if init is not None:
        if not Path(init).exists():
            raise FileNotFoundError(f"no model at {init}")
        # Loaded with the new environments: the saved model may have run another number of them.
        model = cls.load(init, env=env, device="cpu", tensorboard_log=tb)
    else:
        model = cls(config.get("policy", "MultiInputPolicy"), env, seed=seed, device="cpu", verbose=0,
                    tensorboard_log=tb, **kwargs)
    eval_env = Monitor(make_env(env_id, env_kwargs))
    eval_env.reset(seed=seed + 10_000)  # episodes apart from the training ones
    if algo == "maskable_ppo":
        from sb3_contrib.common.maskable.callbacks import MaskableEvalCallback as Eval
    else:
        Eval = EvalCallback
    every = max(1, eval_freq // n_envs)  # callbacks count vectorised steps
    callbacks = [Eval(eval_env, n_eval_episodes=eval_episodes, eval_freq=every, best_model_save_path=str(out),
                      log_path=str(out), deterministic=True, verbose=verbose),
                 CheckpointCallback(max(1, checkpoint_freq // n_envs), str(out / "checkpoints"),
                                    name_prefix=model_name(algo, env_id))]
    try:
        model.learn(total_timesteps=timesteps, callback=callbacks, progress_bar=progress,
                    reset_num_timesteps=init is None)
    finally:
        env.close()
        eval_env.close()
    model.save(out / model_name(algo, env_id))
    best = out / "best_model.zip"
    if best.exists():  # named like the others, so that it loads by name
        best.replace(out / f"{model_name(algo, env_id)}_best.zip")
    return model


def clone(env_id: str, expert: str, episodes: int, out, config: dict, seed: int = 0, epochs: int = 200):
    """Collect the expert's demonstrations and clone them into masked PPO's policy built with ``config``
    (masked PPO's hyperparameters); (model, demonstrations, losses). Writes OUT/demonstrations.npz and
    OUT/maskable_ppo_bc_<env>.zip."""
    from sb3_contrib import MaskablePPO

    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    env = make_env(env_id, config.get("env_kwargs"))
    try:
        demos = collect_demonstrations(env, EXPERTS[expert](env, seed=seed), range(seed, seed + episodes),
                                       gamma=float(config.get("gamma", 0.99)))
        demos.save(out / "demonstrations.npz")
        kwargs = {k: v for k, v in config.items() if k not in OWN_KEYS}
        model = MaskablePPO(config.get("policy", "MultiInputPolicy"), env, seed=seed, device="cpu", **kwargs)
        losses = behaviour_clone(model, demos, epochs=epochs, seed=seed)
    finally:
        env.close()
    model.save(out / f"maskable_ppo_bc_{env_id}")
    return model, demos, losses
