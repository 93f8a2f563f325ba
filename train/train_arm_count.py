"""Train the arm-count predictor on a collected dataset and evaluate it on objects it never saw.

    python train/train_arm_count.py --data rollouts/dataset.npz [--test-fraction 0.25] [--seed 0]
                                    [--epochs 100] [--out model.pt] [--plot results.png]
                                    [--test-data other/dataset.npz ...] [--abstract-plans]

The objects are split (seeded) into training and held-out test objects. The table
compares, on the test objects, the predictor with always-single, always-dual, the rule
"single arm when the goal placement is the initial one" and the oracle that knows both
outcomes: accuracy and balanced accuracy against the oracle's choice (where at least one
mode succeeds), the success rate and the regret in success-rate points and robot seconds.
A second oracle knows each mode's success and number of steps but not its robot time; its
balanced accuracy is about what features that foresee the plans' shapes can reach.

A dataset with several planner seeds per task (``collect_rollouts.py --planner-seeds 4``)
adds the tie-aware table (``agents.tie_oracle``) and the per-object one
(``agents.object_choice``): predicted against measured success rates of each held-out
object, and the recommendation they give. ``--abstract-plans`` adds to the tie-aware table
the rule that plans each test task with both modes without RRT (``agents.abstract_choice``)
and the seconds it takes per task, and the predictor handing its 10, 25 and 50% least sure
tasks to that rule.
"""

from __future__ import annotations

import argparse
import json

import numpy as np

from agents.arm_count_eval import (ABSTRACT, compare, compare_abstract_plans, compare_objects, compare_tie_aware,
                                   format_object_metrics, format_table, format_tie_table, mean_object_rates, plot,
                                   seeded, split_objects, tie_diagnostics, train_and_evaluate)
from agents.dataset import load_dataset
from agents.object_choice import format_objects


def main(argv=None) -> dict:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--data", required=True)
    ap.add_argument("--test-fraction", type=float, default=0.25)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--epochs", type=int, default=100)
    ap.add_argument("--hidden", type=int, default=64)
    ap.add_argument("--out", default="arm_count.pt")
    ap.add_argument("--plot", help="draw the comparison into this image")
    ap.add_argument("--test-data", nargs="+", help="more datasets to evaluate on, whole (other objects)")
    ap.add_argument("--abstract-plans", action="store_true",
                    help="also decide the test tasks by abstract plans of both modes (plans them: minutes)")
    ap.add_argument("--json", action="store_true")
    args = ap.parse_args(argv)
    try:
        arrays, _ = load_dataset(args.data)
    except (OSError, ValueError) as e:
        ap.exit(2, f"train_arm_count: cannot read --data {args.data}: {e}\n")
    if args.abstract_plans and not (seeded(arrays) and "init_yaw" in arrays):
        ap.exit(2, "train_arm_count: --abstract-plans needs a dataset of several planner seeds per task that holds "
                   "the tasks' yaws (collect_rollouts.py --planner-seeds 4; an older one: --from-results again)\n")
    model, losses, table, (n_train, n_test) = train_and_evaluate(args.data, args.test_fraction, args.seed,
                                                                 args.epochs, args.hidden)
    model.save(args.out)
    if args.plot:
        plot(table, args.plot)
    train, test = split_objects(arrays, args.test_fraction, args.seed)
    tie, objects = None, None
    prior = mean_object_rates(arrays, train)
    if seeded(arrays):
        tie = compare_tie_aware(model, arrays, test)
        if args.abstract_plans:
            tie = {"predictor": tie.pop("predictor"), **compare_abstract_plans(model, arrays, test, args.seed), **tie}
        rates, objects = compare_objects(model, arrays, test, prior)
    if args.json:
        print(json.dumps({"train_tasks": n_train, "test_tasks": n_test, "loss": [losses[0], losses[-1]],
                          "table": table, "tie_aware": tie, "objects": objects}, indent=2))
        return table
    print(f"{n_train} training tasks, {n_test} test tasks on {len(np.unique(arrays['object'][test]))} held-out "
          f"objects; loss {losses[0]:.3f} -> {losses[-1]:.3f}; model in {args.out}\n")
    print(format_table(table))
    if tie is not None:
        print(f"\nAgainst the tie-aware oracle ({arrays['single_success_seeds'].shape[1]} planner seeds per task "
              "and mode):\n")
        print(format_tie_table(tie))
        if ABSTRACT in tie:
            print(f"\nThe abstract plans took {tie[ABSTRACT]['seconds_per_task']:.3f} s per task (both modes).")
        fit = compare_tie_aware(model, arrays, train)["predictor"]["tie_accuracy"]
        why = tie_diagnostics(model, arrays, test)
        print(f"\nOn its own training tasks the predictor's tie-aware accuracy is {100 * fit:.1f}%. Of the "
              f"{why['decidable']} decidable test tasks {why['ties']} are ties; its {why['wrong']} wrong choices by "
              "the first seed's plans (single vs dual steps): "
              + ", ".join(f"{k}: {v}" for k, v in why["wrong_by_steps"].items()))
        print("\nPer held-out object:\n")
        print(format_object_metrics(objects))
        print()
        print(format_objects(rates))
    for extra in args.test_data or []:
        other, _ = load_dataset(extra)
        print(f"\n{extra}: {len(other['object'])} tasks on objects never trained on\n")
        print(format_table(compare(model, other, slice(None))))
        rates, metrics = compare_objects(model, other, np.ones(len(other["object"]), bool), prior)
        print(f"\nPer object ({'every planner seed' if seeded(other) else 'one plan per task'}):\n")
        print(format_object_metrics(metrics))
        print()
        print(format_objects(rates))
    return table


if __name__ == "__main__":
    main()
