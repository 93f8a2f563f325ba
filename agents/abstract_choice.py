"""The arm-count decision by abstract plans: plan the task with both modes, without RRT, and compare.

The learned predictor (``agents.arm_count``) decides from cheap features, and most of its
wrong choices are races where both modes succeed in the same number of steps: which is faster
turns on the motions. An abstract plan (the planners with ``transit='jump'``: every free
motion the straight joint-space line between its collision-checked ends, no RRT) has the
plan's shape and nearly its robot time, so comparing the two modes' abstract plans decides
most races. The rule: the mode whose abstract plan succeeds, the faster where both do (by
robot time at the joint speed limits), single where neither does. It costs two abstract
plans per task, the inverse kinematics of the task's poses included, where the predictor
costs milliseconds; ``benchmarks/bench_arm_count.py`` measures both against planning the
task with both modes.
"""

from __future__ import annotations

import sys
import time

import numpy as np

from planners.regrasp import RegraspParams
from planners.tasks import Task

from .arm_count import MODES


def abstract_planners(prepared, handovers=None, params: RegraspParams | None = None) -> dict:
    """{mode: planner} of the single-arm and the dual-arm planner with jump transits, for a prepared object
    (the dual one given the object's hand-over set ``handovers``, else computing or loading it)."""
    from dataclasses import replace

    from planners.registry import make_planner

    p = replace(params or RegraspParams(), transit="jump")
    return {m: make_planner(m, prepared, params=p, handovers=handovers if m == "dual" else None) for m in MODES}


def abstract_choice(planners: dict, task: Task, rng: np.random.Generator) -> tuple[int, np.ndarray, np.ndarray]:
    """(choice 0 single / 1 dual, abstract success (2,) bool, abstract robot time (2,) s, NaN where it failed)
    of one task."""
    ok, t = np.zeros(2, bool), np.full(2, np.nan)
    for k, m in enumerate(MODES):
        plan = planners[m].plan(task, rng)
        ok[k] = plan.success
        if plan.success:
            t[k] = plan.execution_time
    if ok.all():
        return int(t[1] < t[0]), ok, t
    return int(ok[1] and not ok[0]), ok, t


def dataset_choices(arrays: dict, rows, seed: int = 0, progress: bool = True) -> tuple[np.ndarray, np.ndarray]:
    """Abstract-plan choices (n,) for a dataset's tasks ``rows`` (a mask or indices), and each task's seconds to
    decide (n,). The dataset must hold the tasks' yaws (datasets built since they were added do)."""
    from planners.objects import load_object
    from planners.prepare import prepare_object

    if "init_yaw" not in arrays:
        raise ValueError("this dataset does not hold its tasks' yaws: build it again from its plans "
                         "(collect_rollouts.py --from-results RUNS_DIR --out DIR)")
    index = np.arange(len(arrays["object"]))[rows]
    choices, seconds = np.zeros(len(index), int), np.zeros(len(index))
    rng = np.random.default_rng(seed)
    names, objects = arrays["object_names"], np.unique(arrays["object"][index])
    for n, o in enumerate(objects):
        prepared = prepare_object(load_object(str(names[o])))
        planners = abstract_planners(prepared) if len(prepared.grasps) else None
        mine = np.flatnonzero(arrays["object"][index] == o)
        if progress:
            print(f"abstract plans: object {n + 1}/{len(objects)}, {len(mine)} tasks",
                  file=sys.stderr, flush=True)
        for k in mine:
            i = index[k]
            task = Task(int(arrays["init"][i]), int(arrays["goal"][i]), float(arrays["init_yaw"][i]),
                        float(arrays["goal_yaw"][i]))
            t0 = time.perf_counter()
            # An object without grasps: no plan in either mode.
            choices[k] = abstract_choice(planners, task, rng)[0] if planners is not None else 0
            seconds[k] = time.perf_counter() - t0
    return choices, seconds


def certainty(predicted: dict) -> np.ndarray:
    """How sure the predictor is of each choice (N,), 0 to 1, from ``ArmCountPredictor.predict_features``: where
    it expects both modes to succeed the choice is the race, |2 p(dual faster) - 1|; elsewhere it is success,
    |p(dual) - p(single)|."""
    both = (predicted["p_single"] >= 0.5) & (predicted["p_dual"] >= 0.5)
    return np.where(both, np.abs(2 * predicted["p_dual_faster"] - 1), np.abs(predicted["p_dual"] - predicted["p_single"]))


def gated_choices(predicted: dict, abstract: np.ndarray, share: float) -> np.ndarray:
    """The predictor's choices, with the ``share`` (0 to 1) of tasks it is least sure of decided by their abstract
    plans ``abstract`` (N,) instead; ties in certainty go by task order."""
    choice = np.asarray(predicted["choice"], dtype=int).copy()
    n = int(round(share * len(choice)))
    doubtful = np.argsort(certainty(predicted), kind="stable")[:n]
    choice[doubtful] = np.asarray(abstract, dtype=int)[doubtful]
    return choice
