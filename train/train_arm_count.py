"""Train the arm-count predictor on a collected dataset and evaluate it on objects it never saw.

    python train/train_arm_count.py --data rollouts/dataset.npz [--test-fraction 0.25] [--seed 0]
                                    [--epochs 100] [--out model.pt] [--plot results.png]
                                    [--test-data other/dataset.npz ...]

The objects are split (seeded) into training and held-out test objects. The table
compares, on the test objects, the predictor with always-single, always-dual, the rule
"single arm when the goal placement is the initial one" and the oracle that knows both
outcomes: accuracy and balanced accuracy against the oracle's choice (where at least one
mode succeeds), the success rate and the regret in success-rate points and robot seconds.
A second oracle knows each mode's success and number of steps but not its robot time; its
balanced accuracy is about what features that foresee the plans' shapes can reach.
"""

from __future__ import annotations

import argparse
import json

import numpy as np

from agents.arm_count import ArmCountPredictor, Outcomes, baselines, evaluate
from agents.dataset import load_dataset


def split_objects(arrays: dict, test_fraction: float, seed: int) -> tuple[np.ndarray, np.ndarray]:
    """Task masks (train, test), the test tasks on objects none of the training tasks has."""
    objects = np.unique(arrays["object"])
    n_test = max(1, int(round(test_fraction * len(objects))))
    test_objects = np.random.default_rng(seed).permutation(objects)[:n_test]
    test = np.isin(arrays["object"], test_objects)
    return ~test, test


def knows_steps(arrays: dict, rows) -> np.ndarray | None:
    """The choices of an oracle that knows whether each mode succeeds and how many steps its plan has, but not
    the robot times: the mode that succeeds, else the one of fewer steps, else dual (the more often faster then).
    None for a dataset without step counts."""
    if "single_steps" not in arrays:
        return None
    out, s, d = Outcomes.of(arrays, rows), arrays["single_steps"][rows], arrays["dual_steps"][rows]
    fewer = np.where(s < d, 0, 1)
    return np.where(out.single_success & out.dual_success, fewer, (~out.single_success).astype(int))


def compare(model: ArmCountPredictor, arrays: dict, rows) -> dict:
    """{method: metrics} of the predictor, the trivial baselines and the oracles on the given tasks."""
    X, out = arrays["features"][rows], Outcomes.of(arrays, rows)
    table = {"predictor": evaluate(model.predict_features(X)["choice"], out)}
    for name, choice in baselines(X).items():
        table[name] = evaluate(choice, out)
    steps = knows_steps(arrays, rows)
    if steps is not None:
        table["oracle of outcomes and steps"] = evaluate(steps, out)
    table["oracle"] = evaluate(out.oracle(), out)
    return table


def train_and_evaluate(data, test_fraction: float = 0.25, seed: int = 0, epochs: int = 100, hidden: int = 64):
    """The trained predictor, its losses, and the metrics table {method: metrics} on the test objects."""
    arrays, _ = load_dataset(data)
    train, test = split_objects(arrays, test_fraction, seed)
    model = ArmCountPredictor(hidden=hidden, seed=seed)
    losses = model.fit(arrays["features"][train], Outcomes.of(arrays, train), epochs=epochs)
    return model, losses, compare(model, arrays, test), (int(train.sum()), int(test.sum()))


def print_table(table: dict) -> None:
    print("| method | accuracy | balanced accuracy | success | success regret (points) | time regret (s) |")
    print("|---|---:|---:|---:|---:|---:|")
    for name, m in table.items():
        print(f"| {name} | {100 * m['accuracy']:.1f}% | {100 * m['balanced_accuracy']:.1f}% | "
              f"{100 * m['success']:.1f}% | {m['success_regret']:.1f} | {m['time_regret']:.2f} |")


def plot(table: dict, path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    names = list(table)
    fig, axes = plt.subplots(1, 2, figsize=(10, 3.6))
    for ax, key, label in ((axes[0], "balanced_accuracy", "balanced accuracy vs the oracle"),
                           (axes[1], "success_regret", "success-rate regret (points)")):
        ax.barh(names, [table[n][key] * (100 if key == "balanced_accuracy" else 1) for n in names],
                color=["#1e8449" if n == "predictor" else "#95a5a6" for n in names])
        ax.set_title(label, fontsize=10)
        ax.invert_yaxis()
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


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
    ap.add_argument("--json", action="store_true")
    args = ap.parse_args(argv)
    model, losses, table, (n_train, n_test) = train_and_evaluate(args.data, args.test_fraction, args.seed,
                                                                 args.epochs, args.hidden)
    model.save(args.out)
    if args.plot:
        plot(table, args.plot)
    if args.json:
        print(json.dumps({"train_tasks": n_train, "test_tasks": n_test, "loss": [losses[0], losses[-1]],
                          "table": table}, indent=2))
        return table
    print(f"{n_train} training tasks, {n_test} test tasks on held-out objects; loss {losses[0]:.3f} -> "
          f"{losses[-1]:.3f}; model in {args.out}\n")
    print_table(table)
    for extra in args.test_data or []:
        arrays, _ = load_dataset(extra)
        print(f"\n{extra}: {len(arrays['object'])} tasks on objects never trained on\n")
        print_table(compare(model, arrays, slice(None)))
    return table


if __name__ == "__main__":
    main()
