"""Training agents on the regrasp environments: SB3 algorithms from a configuration, and behaviour cloning.

Configurations are RL Zoo style: a YAML file holds one entry per environment id
(``n_timesteps``, ``n_envs``, ``policy``, ``env_kwargs`` and the algorithm's own arguments,
and the zoo's ``normalize``, ``frame_stack``, ``env_wrapper`` and ``callback``, read by
``agents.zoo``). ``train`` runs the environments in ``n_envs`` processes, evaluates a separate
environment every ``eval_freq`` steps (masked PPO under the mask), keeps the best model and
periodic checkpoints, and logs to TensorBoard when it is installed. ``clone`` has an expert
play seeded episodes and trains masked PPO's policy on its actions. ``train/train_sb3.py``
and ``train/train_bc.py`` are the command lines.
"""

from __future__ import annotations

import importlib.util
import inspect
from pathlib import Path

import yaml

from .bc import behaviour_clone, collect_demonstrations
from .experts import EXPERTS
from .sb3 import algo_class, make_env, make_vec_env, preprocess_vec_env
from .zoo import OWN_KEYS, ZooEntry, read_entry, resolve, saved_stats

__all__ = ["OWN_KEYS", "check_algo_kwargs", "check_clone_config", "check_config", "clone", "load_config", "model_name",
           "train", "with_env_kwargs"]
SET_BY_US = ("env", "seed", "device", "verbose", "tensorboard_log")  # arguments train() gives the algorithm itself


def load_config(path, env_id: str) -> dict:
    """An environment's hyperparameters from a YAML file of entries per environment id (RL Zoo style; as in the
    zoo, a ``default`` entry serves the ids without one)."""
    path = Path(path)
    try:
        table = yaml.safe_load(path.read_text()) or {}
    except (OSError, yaml.YAMLError) as e:
        raise ValueError(f"cannot read the configuration {path}: {e}") from e
    if not isinstance(table, dict):
        raise ValueError(f"{path} is not a mapping of environment ids to entries")  # noqa: TRY004  (one-line error)
    if env_id not in table and isinstance(table.get("default"), dict):
        return dict(table["default"])  # the zoo's entry for environments without their own
    if env_id not in table:
        raise ValueError(f"{path} has no entry for {env_id} (it has {', '.join(table) or 'none'})")
    return dict(table[env_id])


def with_env_kwargs(config: dict, **values) -> dict:
    """The configuration with ``env_kwargs`` entries given on a command line (``object``, ``execution``...) in
    place of the configured ones; a value of None leaves that entry as configured."""
    given = {k: v for k, v in values.items() if v is not None}
    if not given:
        return config
    return {**config, "env_kwargs": {**(config.get("env_kwargs") or {}), **given}}


def model_name(algo: str, env_id: str) -> str:
    """The file name (without .zip) of a trained model: algorithm first, so that it can be loaded by name."""
    return f"{algo}_{env_id}"


def check_algo_kwargs(cls: type, kwargs: dict) -> None:
    """A one-line ValueError for hyperparameters the algorithm's constructor does not take (or that train()
    sets itself), rather than a TypeError from inside SB3."""
    params = inspect.signature(cls.__init__).parameters
    if any(p.kind is inspect.Parameter.VAR_KEYWORD for p in params.values()):
        return
    ours = sorted(set(kwargs) & set(SET_BY_US))
    if ours:
        raise ValueError(f"{', '.join(ours)}: set by the command line, not the configuration")
    unknown = sorted(set(kwargs) - set(params) - {"self", "policy"})
    if unknown:
        raise ValueError(f"{', '.join(unknown)}: not hyperparameter(s) of {cls.__name__}")


def check_config(algo: str, config: dict) -> ZooEntry:
    """The configuration read (agents.zoo.read_entry) and checked against the algorithm's arguments; a
    one-line ValueError for what cannot be used."""
    entry = read_entry(config)
    check_algo_kwargs(algo_class(algo), entry.algo_kwargs)
    for path, _ in entry.callbacks + entry.env_wrappers:
        resolve(path)  # importable
    return entry


def check_clone_config(config: dict) -> ZooEntry:
    """check_config for behaviour cloning into masked PPO, which also refuses normalize and frame_stack (the
    demonstrations are the environment's own observations)."""
    entry = check_config("maskable_ppo", config)
    if entry.vec_preprocessing:
        raise ValueError("behaviour cloning takes no normalize or frame_stack: the demonstrations are the "
                         "environment's own observations")
    return entry


def _stats_saver(path: Path):
    """A callback (for EvalCallback's callback_on_new_best) saving the training VecNormalize statistics to path."""
    from stable_baselines3.common.callbacks import BaseCallback

    class SaveStats(BaseCallback):
        def _on_step(self) -> bool:
            stats = self.model.get_vec_normalize_env()
            if stats is not None:
                stats.save(str(path))
            return True

    return SaveStats()


def _eval_env(env_id: str, entry: ZooEntry, seed: int):
    """The evaluation environment: a seeded Monitor'ed env (in the entry's env wrappers), or, when the entry
    normalises or stacks, a seeded one-env VecEnv of it inside VecNormalize (frozen) and VecFrameStack."""
    from stable_baselines3.common.monitor import Monitor

    if not entry.vec_preprocessing:
        env = Monitor(make_env(env_id, entry.env_kwargs, entry.env_wrappers))
        env.reset(seed=seed)
        return env
    from stable_baselines3.common.vec_env import DummyVecEnv

    venv = DummyVecEnv([lambda: Monitor(make_env(env_id, entry.env_kwargs, entry.env_wrappers))])
    venv.seed(seed)
    return preprocess_vec_env(venv, entry, evaluation=True)


def train(env_id: str, algo: str, config: dict, out, seed: int = 0, eval_freq: int = 2000,
          eval_episodes: int = 20, checkpoint_freq: int = 10000, progress: bool = True, init=None,
          verbose: int = 1):
    """Train as configured; the model (also saved as OUT/<algo>_<env>.zip, with OUT/vecnormalize.pkl when the
    configuration normalises). ValueError (one line) for a configuration that cannot be read."""
    from stable_baselines3.common.callbacks import CheckpointCallback, EvalCallback

    out = Path(out)
    config = dict(config)
    entry = check_config(algo, config)
    cls = algo_class(algo)
    if init is not None and not Path(init).is_file():
        raise FileNotFoundError(f"no model at {init}")
    extra = [resolve(path)(**kwargs) for path, kwargs in entry.callbacks]
    out.mkdir(parents=True, exist_ok=True)
    (out / "config.yml").write_text(yaml.safe_dump({env_id: config}, sort_keys=False))  # as given
    n_envs, timesteps = entry.n_envs, entry.n_timesteps
    env = make_vec_env(env_id, n_envs, seed, entry.env_kwargs, wrappers=entry.env_wrappers)
    # Fine-tuning a normalising run goes on from its statistics.
    env = preprocess_vec_env(env, entry, stats=saved_stats(init, env_id) if init is not None else None)
    tb = str(out / "tb") if importlib.util.find_spec("tensorboard") else None
    if init is not None:
        # Loaded with the new environments: the saved model may have run another number of them.
        try:
            model = cls.load(init, env=env, device="cpu", tensorboard_log=tb)
        except ValueError as e:  # SB3's word for a file that is not one of its zips, or of other spaces
            env.close()
            raise ValueError(f"{init} cannot start this run: {e}") from None
    else:
        model = cls(entry.policy, env, seed=seed, device="cpu", verbose=0, tensorboard_log=tb, **entry.algo_kwargs)
    eval_env = _eval_env(env_id, entry, seed + 10_000)  # episodes apart from the training ones
    if algo == "maskable_ppo":
        from sb3_contrib.common.maskable.callbacks import MaskableEvalCallback as Eval
    else:
        Eval = EvalCallback
    every = max(1, eval_freq // n_envs)  # callbacks count vectorised steps
    name = model_name(algo, env_id)
    on_best = _stats_saver(out / f"{name}_best_vecnormalize.pkl") if entry.normalize is not None else None
    callbacks = [Eval(eval_env, n_eval_episodes=eval_episodes, eval_freq=every, best_model_save_path=str(out),
                      log_path=str(out), deterministic=True, verbose=verbose, callback_on_new_best=on_best),
                 CheckpointCallback(max(1, checkpoint_freq // n_envs), str(out / "checkpoints"),
                                    name_prefix=name, save_vecnormalize=True),
                 *extra]
    try:
        model.learn(total_timesteps=timesteps, callback=callbacks, progress_bar=progress,
                    reset_num_timesteps=init is None)
    finally:
        env.close()
        eval_env.close()
    model.save(out / name)
    if entry.normalize is not None:  # beside the model, as the zoo keeps it
        model.get_vec_normalize_env().save(str(out / "vecnormalize.pkl"))
    best = out / "best_model.zip"
    if best.exists():  # named like the others, so that it loads by name
        best.replace(out / f"{name}_best.zip")
    return model


def clone(env_id: str, expert: str, episodes: int, out, config: dict, seed: int = 0, epochs: int = 200):
    """Collect the expert's demonstrations and clone them into masked PPO's policy built with ``config``
    (masked PPO's hyperparameters; env wrappers apply, VecNormalize and frame stacking are refused);
    (model, demonstrations, losses). Writes OUT/demonstrations.npz and OUT/maskable_ppo_bc_<env>.zip."""
    from sb3_contrib import MaskablePPO

    entry = check_clone_config(config)
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    env = make_env(env_id, entry.env_kwargs, entry.env_wrappers)
    try:
        demos = collect_demonstrations(env, EXPERTS[expert](env, seed=seed), range(seed, seed + episodes),
                                       gamma=float(config.get("gamma", 0.99)))
        demos.save(out / "demonstrations.npz")
        model = MaskablePPO(entry.policy, env, seed=seed, device="cpu", **entry.algo_kwargs)
        losses = behaviour_clone(model, demos, epochs=epochs, seed=seed)
    finally:
        env.close()
    model.save(out / f"maskable_ppo_bc_{env_id}")
    return model, demos, losses
