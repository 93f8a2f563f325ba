"""Train an SB3 agent on a regrasp environment: masked PPO, PPO or DQN, hyperparameters from YAML.

    python train/train_sb3.py --env SingleArmRegrasp-v0 --algo maskable_ppo [--config FILE]
                              [--timesteps N] [--n-envs N] [--seed S] [--out DIR] [--init MODEL]

The hyperparameters are RL Zoo style: ``train/configs/<algo>.yml`` holds one entry per
environment id (``n_timesteps``, ``n_envs``, ``policy``, ``env_kwargs`` and the
algorithm's own arguments); flags override it. The environments run in ``n_envs``
processes (``SubprocVecEnv``). Every ``--eval-freq`` steps a separate environment plays
``--eval-episodes`` seeded episodes and the success rate is printed and logged (masked
PPO is evaluated under the mask); the best model and periodic checkpoints are kept.
TensorBoard logs go to OUT/tb when tensorboard is installed. ``--init`` starts from a saved
model of the same algorithm, such as a behaviour-cloned one (``train/train_bc.py``).

Writes OUT/<algo>_<env>.zip, the best evaluated one as OUT/<algo>_<env>_best.zip,
OUT/checkpoints/, OUT/evaluations.npz and OUT/config.yml (the hyperparameters used).
"""

from __future__ import annotations

import argparse
import importlib.util
import sys
from pathlib import Path

import yaml

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from agents.sb3 import ALGOS, ENV_IDS, algo_class, make_env, make_vec_env  # noqa: E402

CONFIGS = Path(__file__).resolve().parent / "configs"
OWN_KEYS = ("n_timesteps", "n_envs", "policy", "env_kwargs")  # the rest goes to the algorithm


def load_config(algo: str, env_id: str, path=None) -> dict:
    """An environment's hyperparameters for an algorithm from a YAML file (default train/configs/<algo>.yml)."""
    path = Path(path) if path else CONFIGS / f"{algo}.yml"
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


def main(argv=None) -> Path:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--env", required=True, choices=ENV_IDS)
    ap.add_argument("--algo", required=True, choices=ALGOS)
    ap.add_argument("--config", help="a YAML of hyperparameters per environment id (default train/configs/<algo>.yml)")
    ap.add_argument("--timesteps", type=int, help="override n_timesteps")
    ap.add_argument("--n-envs", type=int, help="override n_envs: environments in parallel processes")
    ap.add_argument("--object", help="override env_kwargs.object (a built-in object or a mesh file)")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--out", default="runs/sb3")
    ap.add_argument("--init", help="start from this saved model (for example a behaviour-cloned one)")
    ap.add_argument("--eval-freq", type=int, default=2000, help="environment steps between evaluations")
    ap.add_argument("--eval-episodes", type=int, default=20)
    ap.add_argument("--checkpoint-freq", type=int, default=10000)
    ap.add_argument("--no-progress", action="store_true")
    args = ap.parse_args(argv)
    try:
        config = load_config(args.algo, args.env, args.config)
    except ValueError as e:
        ap.exit(2, f"train_sb3: {e}\n")
    if args.timesteps is not None:
        config["n_timesteps"] = args.timesteps
    if args.n_envs is not None:
        config["n_envs"] = args.n_envs
    if args.object:
        config["env_kwargs"] = {**(config.get("env_kwargs") or {}), "object": args.object}
    train(args.env, args.algo, config, args.out, args.seed, args.eval_freq, args.eval_episodes,
          args.checkpoint_freq, not args.no_progress, args.init)
    path = Path(args.out) / f"{model_name(args.algo, args.env)}.zip"
    print(f"model in {path}")
    return path


if __name__ == "__main__":
    main()
