"""Behaviour cloning from an expert into masked PPO's policy, optionally fine-tuned by masked PPO.

    python train/train_bc.py --env SingleArmRegrasp-v0 [--expert single|dual|mixed] [--episodes 20]
                             [--epochs 200] [--finetune N] [--object OBJECT] [--execution MODE]
                             [--seed S] [--out DIR]

The expert (the paper's planner for the environment) plays episodes of seeds seed ..
seed + episodes - 1; its feasible steps of successful episodes are the demonstrations
(OUT/demonstrations.npz). The policy is the one masked PPO builds from
``train/configs/maskable_ppo.yml``, trained by cross-entropy on the expert's actions under
the action mask, and saved as OUT/maskable_ppo_bc_<env>.zip. ``--finetune N`` then runs N
steps of masked PPO from it (``train/train_sb3.py --init``) into OUT/finetune/. ``--object`` and
``--execution`` override the configuration's ``env_kwargs`` for both: with ``--execution abstract``
the expert's episodes and the fine-tuning take the cheapest steps, and ``train/evaluate.py``
can then play the model in kinematic or physics execution.
"""

from __future__ import annotations

import argparse
from pathlib import Path

from agents import EXPERTS
from agents import arguments as arg
from agents.sb3 import ENV_IDS
from agents.training import check_clone_config, clone, load_config, train, with_env_kwargs
from regrasp_gym.env import EXECUTIONS

CONFIGS = Path(__file__).resolve().parent / "configs"


def main(argv=None) -> Path:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--env", required=True, choices=ENV_IDS)
    ap.add_argument("--expert", choices=tuple(EXPERTS), help="default: single for the single-arm env, else dual")
    ap.add_argument("--object", help="override env_kwargs.object")
    ap.add_argument("--execution", choices=EXECUTIONS,
                    help="override env_kwargs.execution for the expert's episodes and any fine-tuning")
    ap.add_argument("--episodes", type=arg.count, default=20)
    ap.add_argument("--epochs", type=arg.count, default=200)
    ap.add_argument("--finetune", type=arg.natural, default=0, help="steps of masked PPO after cloning")
    ap.add_argument("--seed", type=arg.seed, default=0)
    ap.add_argument("--out", default="runs/bc")
    ap.add_argument("--no-progress", action="store_true")
    args = ap.parse_args(argv)
    expert = args.expert or ("single" if args.env.startswith("Single") else "dual")
    if expert != "single" and args.env.startswith("Single"):
        ap.exit(2, f"train_bc: the {expert} expert needs DualArmRegrasp-v0\n")
    try:
        config = load_config(CONFIGS / "maskable_ppo.yml", args.env)
        config = with_env_kwargs(config, object=args.object, execution=args.execution)
        check_clone_config(config)
    except ValueError as e:
        ap.exit(2, f"train_bc: {e}\n")
    model, demos, losses = clone(args.env, expert, args.episodes, args.out, config, args.seed, args.epochs)
    path = Path(args.out) / f"maskable_ppo_bc_{args.env}.zip"
    print(f"{len(demos)} expert steps from {int(demos.success.sum())} of {len(demos.seeds)} successful episodes; "
          f"loss {losses[0]:.3f} -> {losses[-1]:.3f}; model in {path}")
    if args.finetune:
        config["n_timesteps"] = args.finetune
        train(args.env, "maskable_ppo", config, Path(args.out) / "finetune", args.seed + 1, progress=not args.no_progress,
              init=path)
        path = Path(args.out) / "finetune" / f"maskable_ppo_{args.env}.zip"
        print(f"fine-tuned model in {path}")
    return path


if __name__ == "__main__":
    main()
