"""Train an SB3 agent on a regrasp environment: masked PPO, PPO or DQN, hyperparameters from YAML.

    python train/train_sb3.py --env SingleArmRegrasp-v0 --algo maskable_ppo [--config FILE]
                              [--timesteps N] [--n-envs N] [--object OBJECT] [--execution MODE]
                              [--seed S] [--out DIR] [--init MODEL]

The hyperparameters are RL Zoo style: ``train/configs/<algo>.yml`` holds one entry per
environment id (``n_timesteps``, ``n_envs``, ``policy``, ``env_kwargs`` and the
algorithm's own arguments, and the zoo's ``normalize``, ``frame_stack``, ``env_wrapper``,
``callback``, ``lin_<v>`` schedules and ``policy_kwargs`` strings: see ``agents/zoo.py``);
flags override it (``--object`` and ``--execution`` its ``env_kwargs``: ``--execution abstract``
trains on the cheapest steps, and ``train/evaluate.py`` can then play the model in
kinematic or physics execution). A hyperparameter file the zoo reads works here as it is. The
environments run in ``n_envs`` processes (``SubprocVecEnv``). Every ``--eval-freq`` steps a separate environment plays
``--eval-episodes`` seeded episodes and the success rate is printed and logged (masked
PPO is evaluated under the mask); the best model and periodic checkpoints are kept.
TensorBoard logs go to OUT/tb when tensorboard is installed. ``--init`` starts from a saved
model of the same algorithm, such as a behaviour-cloned one (``train/train_bc.py``).

Writes OUT/<algo>_<env>.zip, the best evaluated one as OUT/<algo>_<env>_best.zip,
OUT/checkpoints/, OUT/evaluations.npz and OUT/config.yml (the hyperparameters used), and with
``normalize`` the VecNormalize statistics OUT/vecnormalize.pkl (the best model's as
OUT/<algo>_<env>_best_vecnormalize.pkl), which evaluation applies.
"""

from __future__ import annotations

import argparse
from pathlib import Path

from agents import arguments as arg
from agents.sb3 import ALGOS, ENV_IDS
from agents.training import check_config, load_config, model_name, train, with_env_kwargs
from regrasp_gym.env import EXECUTIONS

CONFIGS = Path(__file__).resolve().parent / "configs"


def main(argv=None) -> Path:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--env", required=True, choices=ENV_IDS)
    ap.add_argument("--algo", required=True, choices=ALGOS)
    ap.add_argument("--config", help="a YAML of hyperparameters per environment id (default train/configs/<algo>.yml)")
    ap.add_argument("--timesteps", type=arg.count, help="override n_timesteps")
    ap.add_argument("--n-envs", type=arg.count, help="override n_envs: environments in parallel processes")
    ap.add_argument("--object", help="override env_kwargs.object (a built-in object or a mesh file)")
    ap.add_argument("--execution", choices=EXECUTIONS,
                    help="override env_kwargs.execution (abstract: the cheapest steps, see README)")
    ap.add_argument("--seed", type=arg.seed, default=0)
    ap.add_argument("--out", default="runs/sb3")
    ap.add_argument("--init", help="start from this saved model (for example a behaviour-cloned one)")
    ap.add_argument("--eval-freq", type=arg.count, default=2000, help="environment steps between evaluations")
    ap.add_argument("--eval-episodes", type=arg.count, default=20)
    ap.add_argument("--checkpoint-freq", type=arg.count, default=10000)
    ap.add_argument("--no-progress", action="store_true")
    args = ap.parse_args(argv)
    try:
        config = load_config(args.config or CONFIGS / f"{args.algo}.yml", args.env)
        if args.timesteps is not None:
            config["n_timesteps"] = args.timesteps
        if args.n_envs is not None:
            config["n_envs"] = args.n_envs
        config = with_env_kwargs(config, object=args.object, execution=args.execution)
        check_config(args.algo, config)
    except ValueError as e:
        ap.exit(2, f"train_sb3: {e}\n")
    try:
        train(args.env, args.algo, config, args.out, args.seed, args.eval_freq, args.eval_episodes,
              args.checkpoint_freq, not args.no_progress, args.init)
    except (FileNotFoundError, ValueError) as e:  # a model to start from that is missing or not one
        ap.exit(2, f"train_sb3: {e}\n")
    path = Path(args.out) / f"{model_name(args.algo, args.env)}.zip"
    print(f"model in {path}")
    return path


if __name__ == "__main__":
    main()
