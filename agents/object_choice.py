"""The paper's own question, per object: one arm or two for this part?

An object's success rate with one arm (and with two) is its mean over the placement grid
of the comparison experiment: the most stable placements (up to 4), every (initial, goal)
cell, random yaws per cell. The predictor's rate is the mean of its per-task success
probabilities over the same tasks; the measured rate is the mean over those tasks of each
mode's share of successful planner seeds. The recommendation reads the two rates:
"dual" when two arms add at least ``GAIN_POINTS`` percentage points, "single" when they add
nothing, and "dual adds less than 5 points" in between.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

GAIN_POINTS = 5.0
RECOMMENDATIONS = ("single", "dual", f"dual adds less than {GAIN_POINTS:g} points")


def recommendation(single_rate: float, dual_rate: float) -> str:
    """The recommendation for an object of success rates (fractions) with one arm and with two."""
    gain = 100.0 * (dual_rate - single_rate)
    # Rates are means of finitely many tasks: a gain within float rounding of a boundary is on it.
    if gain >= GAIN_POINTS - 1e-9:
        return RECOMMENDATIONS[1]
    return RECOMMENDATIONS[0] if gain <= 1e-9 else RECOMMENDATIONS[2]


@dataclass
class ObjectRates:
    """Per object (O objects): its name, tasks, and success rates (O, 2) measured and predicted, mode 0 single."""

    names: list
    tasks: np.ndarray
    measured: np.ndarray
    predicted: np.ndarray


def object_rates(objects: np.ndarray, measured: np.ndarray, predicted: np.ndarray, names=None) -> ObjectRates:
    """Mean rates per object from per-task object indices (N,), measured rates (N, 2) and predicted
    probabilities (N, 2); ``names`` maps an index to its name (default: the index)."""
    ids = np.unique(objects)
    m = np.array([measured[objects == o].mean(axis=0) for o in ids]).reshape(-1, 2)
    p = np.array([predicted[objects == o].mean(axis=0) for o in ids]).reshape(-1, 2)
    label = [str(names[o]) if names is not None else str(o) for o in ids]
    return ObjectRates(label, np.array([(objects == o).sum() for o in ids]), m, p)


def object_metrics(rates: ObjectRates) -> dict:
    """The object-level targets: the mean absolute error (points) of the predicted rates over objects and both
    modes, and the share of objects whose recommendation from the predicted rates is the measured rates' one."""
    if not len(rates.names):
        return {"objects": 0, **dict.fromkeys(("mae_points", "mae_single_points", "mae_dual_points",
                                                "recommendation_accuracy", "dual_gain_accuracy"), float("nan"))}
    right = [recommendation(*p) == recommendation(*m) for p, m in zip(rates.predicted, rates.measured)]
    # The two-way question alone: do two arms add at least GAIN_POINTS?
    two_way = [(recommendation(*p) == RECOMMENDATIONS[1]) == (recommendation(*m) == RECOMMENDATIONS[1])
               for p, m in zip(rates.predicted, rates.measured)]
    return {"objects": len(rates.names), "mae_points": float(100 * np.abs(rates.predicted - rates.measured).mean()),
            "mae_single_points": float(100 * np.abs(rates.predicted[:, 0] - rates.measured[:, 0]).mean()),
            "mae_dual_points": float(100 * np.abs(rates.predicted[:, 1] - rates.measured[:, 1]).mean()),
            "recommendation_accuracy": float(np.mean(right)), "dual_gain_accuracy": float(np.mean(two_way))}


def format_objects(rates: ObjectRates) -> str:
    """Per object: measured and predicted rates and recommendations, as a Markdown table."""
    lines = ["| object | tasks | single measured | single predicted | dual measured | dual predicted | "
             "recommended (measured) | recommended (predicted) |", "|---|---:|---:|---:|---:|---:|---|---|"]
    for name, n, m, p in zip(rates.names, rates.tasks, rates.measured, rates.predicted):
        lines.append(f"| {Path(name).stem} | {n} | {100 * m[0]:.0f}% | {100 * p[0]:.0f}% | {100 * m[1]:.0f}% | "
                     f"{100 * p[1]:.0f}% | {recommendation(*m)} | {recommendation(*p)} |")
    return "\n".join(lines)


def choose_object(model, obj, trials: int = 10, seed: int = 0, max_placements: int = 4) -> dict:
    """The predictor's answer for a whole object (name, mesh path or ObjectModel) over its placement grid.

    The grid is the comparison's (``regrasp_gym.experiment``): the ``max_placements`` most stable
    placements, every (initial, goal) cell, ``trials`` random yaws per cell from ``seed``.
    Returns {"object", "single": {"success_rate"}, "dual": {"success_rate"}, "recommendation",
    "grid": {"placements", "tasks_per_cell", "single", "dual"}} where the grid's "single" and
    "dual" are per-cell predicted rates [initial][goal].
    """
    from regrasp_gym.experiment import CompareConfig, grid_placements, make_trials

    from .features import task_features

    ctx = model.context(obj)
    name = getattr(obj, "name", None) or str(obj)
    config = CompareConfig(objects=(name,), trials=trials, seed=seed, max_placements=max_placements)
    n = len(ctx.prepared.placements)
    if not n:
        raise ValueError(f"{name} has no stable placement: there is no task to choose for")
    tasks = make_trials(name, n, config)
    X = np.array([task_features(ctx, t.init, t.goal, t.init_yaw, t.goal_yaw) for t in tasks])
    r = model.predict_features(X)
    p = np.stack([r["p_single"], r["p_dual"]], axis=1)
    grid = grid_placements(n, config)
    cells = {m: [[float(np.mean([p[k, c] for k, t in enumerate(tasks) if (t.init, t.goal) == (i, j)]))
                  for j in grid] for i in grid] for c, m in enumerate(("single", "dual"))}
    single, dual = (float(p[:, c].mean()) for c in (0, 1))
    return {"object": name, "single": {"success_rate": single}, "dual": {"success_rate": dual},
            "recommendation": recommendation(single, dual),
            "grid": {"placements": grid, "tasks_per_cell": trials, **cells}}


def choice_figure(answer: dict, prepared, out_stem, suffixes=(".png", ".svg")) -> list[Path]:
    """Draw ``choose_object``'s per-cell predicted rates on the object's placement grid, into ``out_stem``
    plus each suffix; the paths."""
    from regrasp_gym.figures import COLOURS, LABELS, grid_figure

    grid = answer["grid"]["placements"]
    texts, shades = {}, {}
    for a, i in enumerate(grid):
        for b, j in enumerate(grid):
            s, d = answer["grid"]["single"][a][b], answer["grid"]["dual"][a][b]
            texts[i, j] = [(f"{LABELS[m]} {100 * v:.0f}%", COLOURS[m]) for m, v in (("single", s), ("dual", d))]
            shades[i, j] = 1 if d - s > 0.05 else -1 if d - s < -0.05 else 0
    title = (f"{Path(answer['object']).stem}: predicted success rate per task "
             f"({answer['grid']['tasks_per_cell']} random yaws per cell); single {100 * answer['single']['success_rate']:.0f}%, "
             f"dual {100 * answer['dual']['success_rate']:.0f}%: {answer['recommendation']}\n"
             "S = single arm, D = dual arm; green: dual predicted better, purple: worse")
    return grid_figure(prepared, grid, texts, shades, title, Path(out_stem), suffixes)
