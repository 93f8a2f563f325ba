"""Policies that carry to objects they never saw: behaviour cloning, then masked PPO, over an object family.

    python train/train_multi_object.py [--env SingleArmRegrasp-v0] [--family 44] [--held-out 11]
                                       [--episodes 120] [--epochs 60] [--finetune 4000]
                                       [--eval-episodes 60] [--eval-execution kinematic] [--seed 0]
                                       [--out runs/multi-object]

The family (``planners.family``, the kinds in turn) is written to OUT/objects; its last
``--held-out`` objects (one of each kind with the defaults) are never trained on. The
environment draws one training object per reset, in abstract execution, with grasp and
placement slots for the largest object of the whole family, so that the held-out objects fit
the same spaces. The expert (the environment's planner) plays ``--episodes`` episodes; the
shared-weight candidate policy (``agents.candidate_policy``, hyperparameters in
``train/configs/candidate_ppo.yml``) is cloned from its feasible steps, then fine-tuned by
``--finetune`` steps of masked PPO. The expert, the random masked policy and both learned
policies then play the same seeded episodes on the held-out objects (and on the training
objects, for reference) in ``--eval-execution`` mode, each learned policy both taking its
most probable action and sampling its action (seeded): success rates with Wilson 95%
intervals, and each policy's success as a share of the expert's. OUT/results.json
holds the tables.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

from agents import arguments as arg
from agents.evaluation import evaluate, format_table, parse_spec
from agents.sb3 import ENV_IDS
from agents.training import check_clone_config, clone, load_config, train
from planners.family import family, write_family

CONFIGS = Path(__file__).resolve().parent / "configs"


def slots(paths: list[str]) -> dict:
    """Grasp and placement slots for the largest of the objects (prepared here, from the disk cache after the
    first time)."""
    from planners.objects import load_object
    from planners.prepare import prepare_object

    G = P = 0
    for k, path in enumerate(paths):
        print(f"preparing object {k + 1}/{len(paths)}: {Path(path).stem}", file=sys.stderr, flush=True)
        p = prepare_object(load_object(path))
        G, P = max(G, len(p.grasps)), max(P, len(p.placements))
    return {"grasp_slots": G, "placement_slots": P}


def main(argv=None) -> dict:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--env", default="SingleArmRegrasp-v0", choices=ENV_IDS)
    ap.add_argument("--family", type=arg.count, default=44, help="objects in the family, held-out ones included")
    ap.add_argument("--held-out", type=arg.count, default=11, help="the family's last objects, never trained on")
    ap.add_argument("--episodes", type=arg.count, default=120, help="expert episodes to clone from")
    ap.add_argument("--epochs", type=arg.count, default=60)
    ap.add_argument("--finetune", type=arg.natural, default=4000, help="steps of masked PPO after cloning (0: none)")
    ap.add_argument("--eval-episodes", type=arg.count, default=60)
    ap.add_argument("--eval-execution", default="kinematic", choices=["abstract", "kinematic", "physics"])
    ap.add_argument("--seed", type=arg.seed, default=0)
    ap.add_argument("--out", default="runs/multi-object")
    ap.add_argument("--no-progress", action="store_true")
    args = ap.parse_args(argv)
    if not 1 <= args.held_out < args.family:
        ap.error("--held-out must be at least 1 and leave some of --family to train on")
    out = Path(args.out)
    try:
        (out / "objects").mkdir(parents=True, exist_ok=True)
    except OSError as e:
        ap.exit(2, f"train_multi_object: cannot write into --out {out}: {e.strerror or e}\n")
    started = time.perf_counter()
    paths = [str(p) for p in write_family(family(args.family, args.seed), out / "objects")]
    train_objects, held_out = paths[:-args.held_out], paths[-args.held_out:]
    room = slots(paths)
    expert = "single" if args.env.startswith("Single") else "dual"
    try:
        config = load_config(CONFIGS / "candidate_ppo.yml", args.env)
        config["env_kwargs"] = {**(config.get("env_kwargs") or {}), "objects": train_objects, **room}
        check_clone_config(config)
    except ValueError as e:
        ap.exit(2, f"train_multi_object: {e}\n")
    print(f"cloning the {expert} expert on {len(train_objects)} objects ({args.episodes} episodes)", file=sys.stderr,
          flush=True)
    model, demos, losses = clone(args.env, expert, args.episodes, out, config, args.seed, args.epochs)
    policies = ["expert", "random", f"BC={out / f'maskable_ppo_bc_{args.env}.zip'}"]
    if args.finetune:
        config["n_timesteps"] = args.finetune
        train(args.env, "maskable_ppo", config, out / "finetune", args.seed + 1, progress=not args.no_progress,
              init=out / f"maskable_ppo_bc_{args.env}.zip", verbose=0)
        policies.append(f"BC + masked PPO={out / 'finetune' / f'maskable_ppo_{args.env}.zip'}")
    # Each learned policy twice: its most probable action, and sampled. A failed action leaves the state
    # as it was, so the argmax policy takes it again until the episode ends, where a sampled one moves on.
    learned = [parse_spec(p) for p in policies[2:]]
    policies += [f"{label}, sampled={path}" for label, path in learned]
    sampled = [f"{label}, sampled" for label, _ in learned]
    results = {"env": args.env, "train_objects": train_objects, "held_out": held_out, **room,
               "demonstrations": len(demos), "expert_successes": int(demos.success.sum()),
               "bc_loss": [losses[0], losses[-1]], "tables": {}}
    for name, objects in (("held-out objects", held_out), ("training objects", train_objects)):
        print(f"evaluating on the {name} ({args.eval_execution})", file=sys.stderr, flush=True)
        kwargs = {"objects": objects, "execution": args.eval_execution, **room}
        table = evaluate(args.env, policies, args.eval_episodes, 1000 + args.seed, kwargs, sampled=sampled)
        for row in table.values():
            row["of_expert"] = row["success"] / table["expert"]["success"] if table["expert"]["success"] else None
        results["tables"][name] = table
        print(f"\n{args.env}, {len(objects)} {name}, {args.eval_execution} execution, {args.eval_episodes} episodes "
              f"from seed {1000 + args.seed}\n")
        print(format_table(table))
        print("\nshare of the expert's success: " + ", ".join(
            f"{k} {100 * v['of_expert']:.0f}%" for k, v in table.items() if v["of_expert"] is not None))
    results["wall_time_s"] = time.perf_counter() - started
    (out / "results.json").write_text(json.dumps(results, indent=2))
    print(f"\n{results['wall_time_s']:.0f} s in all; tables in {out / 'results.json'}")
    return results


if __name__ == "__main__":
    main()
