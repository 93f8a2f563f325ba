"""Training the arm-count predictor on a dataset and comparing it, on held-out objects, with baselines and oracles.

The objects are split (seeded) into training and held-out test objects. The comparison
puts the predictor beside always-single, always-dual, the rule "single arm when the goal
placement is the initial one" and the oracle that knows both outcomes: accuracy and
balanced accuracy against the oracle's choice (where at least one mode succeeds), the
success rate and the regret in success-rate points and robot seconds. A second oracle
knows each mode's success and number of steps but not its robot time. ``train/train_arm_count.py``
is the command line.

A dataset collected with several planner seeds per task is learned from its success
rates and ties (``agents.tie_oracle``), and gets two more comparisons: against the
tie-aware oracle per task, and per object (``agents.object_choice``): each held-out
object's success rates with one arm and with two, predicted against measured, and the
recommendation they give.
"""

from __future__ import annotations

import numpy as np

from .arm_count import ArmCountPredictor, Outcomes, baselines, evaluate
from .dataset import load_dataset
from .object_choice import ObjectRates, object_metrics, object_rates
from .tie_oracle import SeededOutcomes, evaluate_tie_aware, tie_aware_oracle


def seeded(arrays: dict) -> bool:
    """Whether a dataset has several planner seeds per task (the tie-aware oracle's data)."""
    return "single_success_seeds" in arrays


def outcomes_of(arrays: dict, rows):
    """What the predictor learns from: every planner seed where there are several, else the one plan."""
    return SeededOutcomes.of(arrays, rows) if seeded(arrays) else Outcomes.of(arrays, rows)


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
    losses = model.fit(arrays["features"][train], outcomes_of(arrays, train), epochs=epochs)
    return model, losses, compare(model, arrays, test), (int(train.sum()), int(test.sum()))


def compare_tie_aware(model: ArmCountPredictor, arrays: dict, rows) -> dict:
    """{method: tie-aware metrics} of the predictor, the trivial rules, the one-plan oracle (the first seed's
    outcomes) and the tie-aware oracle on the given tasks."""
    X, out = arrays["features"][rows], SeededOutcomes.of(arrays, rows)
    table = {"predictor": evaluate_tie_aware(model.predict_features(X)["choice"], out)}
    for name, choice in baselines(X).items():
        table[name] = evaluate_tie_aware(choice, out)
    table["one-plan oracle (first seed)"] = evaluate_tie_aware(Outcomes.of(arrays, rows).oracle(), out)
    table["tie-aware oracle"] = evaluate_tie_aware(tie_aware_oracle(out), out)
    return table


ABSTRACT = "abstract plans (both modes, no RRT)"
GATED = (0.1, 0.25, 0.5)  # shares of the tasks given to abstract plans: points of a trade-off, not a tuned cut


def compare_abstract_plans(model: ArmCountPredictor, arrays: dict, rows, seed: int = 0) -> dict:
    """{method: tie-aware metrics} of the abstract-plan rule (``agents.abstract_choice``; with its
    ``seconds_per_task``) and of the predictor handing its least sure GATED shares of the tasks to it. Plans
    every given task with both modes; ValueError for a dataset without the tasks' yaws."""
    from .abstract_choice import dataset_choices, gated_choices

    choices, seconds = dataset_choices(arrays, rows, seed)
    out = SeededOutcomes.of(arrays, rows)
    predicted = model.predict_features(arrays["features"][rows])
    table = {f"predictor, abstract plans for its {100 * q:.0f}% least sure":
             evaluate_tie_aware(gated_choices(predicted, choices, q), out) for q in GATED}
    table[ABSTRACT] = {**evaluate_tie_aware(choices, out), "seconds_per_task": float(seconds.mean())}
    return table


def tie_diagnostics(model: ArmCountPredictor, arrays: dict, rows) -> dict:
    """Where the predictor's choices go wrong against the tie-aware oracle on the given tasks: decidable tasks,
    ties, wrong choices, and the wrong ones by the shape of the first seed's plans ("S vs D" steps)."""
    out = SeededOutcomes.of(arrays, rows)
    choice = model.predict_features(arrays["features"][rows])["choice"]
    right, d = out.right(), out.decidable()
    wrong = d & ~right[np.arange(len(choice)), choice]
    shapes: dict[str, int] = {}
    for s, t in zip(arrays["single_steps"][rows][wrong], arrays["dual_steps"][rows][wrong]):
        shapes[f"{s} vs {t}"] = shapes.get(f"{s} vs {t}", 0) + 1
    return {"decidable": int(d.sum()), "ties": int((d & right.all(axis=1)).sum()), "wrong": int(wrong.sum()),
            "wrong_by_steps": dict(sorted(shapes.items(), key=lambda kv: -kv[1]))}


def mean_object_rates(arrays: dict, rows) -> np.ndarray:
    """The mean over the given tasks' objects of their measured success rates (2,): single, dual."""
    measured = outcomes_of(arrays, rows).rates()
    return object_rates(arrays["object"][rows], measured, measured).measured.mean(axis=0)


def compare_objects(model: ArmCountPredictor, arrays: dict, rows, prior: np.ndarray) -> tuple[ObjectRates, dict]:
    """Per object of the given tasks, predicted against measured success rates; and {method: object metrics}
    of the predictor and of ``prior`` (the training objects' mean rates, ``mean_object_rates``) given to every
    object."""
    r = model.predict_features(arrays["features"][rows])
    rates = object_rates(arrays["object"][rows], outcomes_of(arrays, rows).rates(),
                         np.stack([r["p_single"], r["p_dual"]], axis=1), arrays.get("object_names"))
    constant = ObjectRates(rates.names, rates.tasks, rates.measured, np.tile(prior, (len(rates.names), 1)))
    return rates, {"predictor": object_metrics(rates), "training objects' mean rates": object_metrics(constant)}


def format_tie_table(table: dict) -> str:
    """Tie-aware metrics as a Markdown table, a row per method."""
    lines = ["| method | tie-aware accuracy | success | success regret (points) | time regret (s) |",
             "|---|---:|---:|---:|---:|"]
    for name, m in table.items():
        lines.append(f"| {name} | {100 * m['tie_accuracy']:.1f}% | {100 * m['success']:.1f}% | "
                     f"{m['success_regret']:.2f} | {m['time_regret']:.2f} |")
    return "\n".join(lines)


def format_object_metrics(table: dict) -> str:
    """Object-level metrics as a Markdown table, a row per method."""
    lines = ["| method | objects | mean absolute error (points) | single | dual | recommendation right | "
             "\"dual adds 5 points or more\" right |", "|---|---:|---:|---:|---:|---:|---:|"]
    for name, m in table.items():
        lines.append(f"| {name} | {m['objects']} | {m['mae_points']:.1f} | {m['mae_single_points']:.1f} | "
                     f"{m['mae_dual_points']:.1f} | {100 * m['recommendation_accuracy']:.0f}% | "
                     f"{100 * m['dual_gain_accuracy']:.0f}% |")
    return "\n".join(lines)


def format_table(table: dict) -> str:
    """The metrics as a Markdown table, a row per method."""
    lines = ["| method | accuracy | balanced accuracy | success | success regret (points) | time regret (s) |",
             "|---|---:|---:|---:|---:|---:|"]
    for name, m in table.items():
        lines.append(f"| {name} | {100 * m['accuracy']:.1f}% | {100 * m['balanced_accuracy']:.1f}% | "
              f"{100 * m['success']:.1f}% | {m['success_regret']:.1f} | {m['time_regret']:.2f} |")
    return "\n".join(lines)


def plot(table: dict, path) -> None:
    """Balanced accuracy and success regret per method, into an image file."""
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
