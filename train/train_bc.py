"""Behaviour cloning from an expert into masked PPO's policy, optionally fine-tuned by masked PPO.

    python train/train_bc.py --env SingleArmRegrasp-v0 [--expert single|dual|mixed] [--episodes 20]
                             [--epochs 200] [--finetune N] [--seed S] [--out DIR]

The expert (the paper's planner for the environment) plays episodes of seeds seed ..
seed + episodes - 1; its feasible steps of successful episodes are the demonstrations
(OUT/demonstrations.npz). The policy is the one masked PPO builds from
``train/configs/maskable_ppo.yml``, trained by cross-entropy on the expert's actions under
the action mask, and saved as OUT/maskable_ppo_bc_<env>.zip. ``--finetune N`` then runs N
steps of masked PPO from it (``train/train_sb3.py --init``) into OUT/finetune/.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
sys.path.insert(0, str(Path(__file__).resolve().parent))

from agents import EXPERTS  # noqa: E402
from agents.bc import behaviour_clone, collect_demonstrations  # noqa: E402
from agents.sb3 import ENV_IDS, make_env  # noqa: E402
from train_sb3 import OWN_KEYS, load_config, train  # noqa: E402


def clone(env_id: str, expert: str, episodes: int, out, seed: int = 0, epochs: int = 200, config: dict | None = None):
    """Collect the expert's demonstrations and clone them; (model, demonstrations, losses)."""
    from sb3_contrib import MaskablePPO

    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    config = config or load_config("maskable_ppo", env_id)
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


def main(argv=None) -> Path:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--env", required=True, choices=ENV_IDS)
    ap.add_argument("--expert", choices=tuple(EXPERTS), help="default: single for the single-arm env, else dual")
    ap.add_argument("--object", help="override env_kwargs.object")
    ap.add_argument("--episodes", type=int, default=20)
    ap.add_argument("--epochs", type=int, default=200)
    ap.add_argument("--finetune", type=int, default=0, help="steps of masked PPO after cloning")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--out", default="runs/bc")
    ap.add_argument("--no-progress", action="store_true")
    args = ap.parse_args(argv)
    expert = args.expert or ("single" if args.env.startswith("Single") else "dual")
    if expert != "single" and args.env.startswith("Single"):
        ap.exit(2, f"train_bc: the {expert} expert needs DualArmRegrasp-v0\n")
    config = load_config("maskable_ppo", args.env)
    if args.object:
        config["env_kwargs"] = {**(config.get("env_kwargs") or {}), "object": args.object}
    model, demos, losses = clone(args.env, expert, args.episodes, args.out, args.seed, args.epochs, config)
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
