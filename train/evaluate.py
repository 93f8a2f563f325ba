"""Evaluate trained policies and the experts on the same seeded episodes: a table and a plot.

    python train/evaluate.py --env SingleArmRegrasp-v0 [--object t_tube] [--execution MODE] [--episodes 50]
                             [--seed 1000] [--policies expert random MODEL.zip ...] [--algo ALGO] [--sample]
                             [--plot FILE] [--json FILE]

A policy is ``expert`` (the environment's planner: single arm, or ``dual`` / ``mixed`` on the
dual-arm environment; ``expert`` there means dual), ``random`` (uniform among the feasible
actions), or a saved SB3 model (its algorithm read from the file name, as train_sb3.py and
train_bc.py write them, else from the zip, or given by ``--algo``; masked PPO acts under the
mask; the env wrappers, observation normalisation and frame stacking it was trained with,
saved beside it by train_sb3.py or by the RL Zoo, apply); ``LABEL=POLICY`` names it in the
table. Every policy plays episodes of seeds seed .. seed + episodes - 1. Per policy: success
rate with its Wilson 95% interval, mean steps, planning time (the environment's per-step
planning plus the policy's own) and robot execution time per episode, and the steps and
robot time of its successful episodes. Models take their most probable action, or with
``--sample`` draw it from their distribution under the mask (seeded by ``--seed``).
``--execution`` plays the episodes in abstract, kinematic (the default) or physics execution,
whatever the models were trained in: the spaces are the same.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from agents import arguments as arg
from agents.evaluation import evaluate, format_table, parse_spec, plot
from agents.sb3 import ALGOS, ENV_IDS
from regrasp_gym.env import EXECUTIONS


def main(argv=None) -> dict:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--env", required=True, choices=ENV_IDS)
    ap.add_argument("--object", default="t_tube")
    ap.add_argument("--execution", choices=EXECUTIONS, help="the environment's execution (default: kinematic)")
    ap.add_argument("--episodes", type=arg.count, default=50)
    ap.add_argument("--seed", type=arg.seed, default=1000, help="first episode seed (training uses 0 up)")
    ap.add_argument("--policies", nargs="+", default=["expert", "random"])
    ap.add_argument("--algo", choices=ALGOS, help="the saved models' algorithm (default: from the file name or zip)")
    ap.add_argument("--sample", action="store_true", help="models sample their actions (default: most probable)")
    ap.add_argument("--plot", type=arg.output_path, help="draw the table into this figure file")
    ap.add_argument("--json", type=arg.output_path, help="write the table to this JSON file")
    args = ap.parse_args(argv)
    try:
        # Before the episodes, which a path that cannot be written would waste.
        if args.plot:
            arg.check_output_file(args.plot, arg.figure_suffixes())
        if args.json:
            arg.check_output_file(args.json)
        env_kwargs = {"object": args.object} | ({"execution": args.execution} if args.execution else {})
        table = evaluate(args.env, args.policies, args.episodes, args.seed, env_kwargs, args.algo,
                         sampled=[parse_spec(p)[0] for p in args.policies] if args.sample else ())
    except (FileNotFoundError, ValueError) as e:
        ap.exit(2, f"evaluate: {e}\n")
    mode = f", {args.execution} execution" if args.execution else ""
    print(f"{args.env}, {args.object}{mode}: {args.episodes} episodes from seed {args.seed}\n")
    print(format_table(table))
    if args.plot:
        plot(table, args.plot, f"{args.env}, {args.object}{mode}, {args.episodes} episodes")
    if args.json:
        Path(args.json).write_text(json.dumps(table, indent=2))
    return table


if __name__ == "__main__":
    main()
