"""Evaluating policies and the experts on the same seeded episodes: summaries, a table and a plot.

A policy is ``expert`` (the environment's planner: single arm, or ``dual`` / ``mixed`` on the
dual-arm environment; ``expert`` there means dual), ``random`` (uniform among the feasible
actions), or a saved SB3 model (its algorithm given, or read from the file name, as
``agents.training`` writes them, or else from the zip; masked PPO acts under the mask; a model
trained with env wrappers, VecNormalize or frame stacking acts through them, as saved beside
it); ``LABEL=POLICY`` names it. Every policy plays
episodes of seeds seed .. seed + episodes - 1. Per policy: success rate with its Wilson 95%
interval, mean steps, planning time (the environment's per-step planning plus the policy's
own) and robot execution time per episode, and the steps and robot time of its successful
episodes. ``train/evaluate.py`` is the command line.
"""

from __future__ import annotations

from collections.abc import Collection
from pathlib import Path

import numpy as np

from regrasp_gym.stats import wilson_interval

from .experts import EXPERTS, RandomMaskedPolicy, rollout
from .sb3 import ModelPolicy, make_env


def make_policy(spec: str, env, seed: int = 0, algo: str | None = None, sample: bool = False):
    """A policy from its name: expert, single, dual, mixed, random, or a model file (of algorithm ``algo``, or
    as load_model tells it), with the preprocessing saved beside it; run a model's in its ``rollout_env``. A
    model takes its most probable action, or with ``sample`` draws one from its distribution (seeded)."""
    named = {**EXPERTS, "expert": EXPERTS["dual" if env.unwrapped.dual else "single"], "random": RandomMaskedPolicy}
    if spec in named:
        return named[spec](env, seed=seed)
    return ModelPolicy.load(spec, env, algo, deterministic=not sample, seed=seed)


def summarise(records: list[dict]) -> dict:
    """Success rate with its 95% interval, mean steps, planning and execution time (s) of episode records, the
    mean steps and execution time of the successful ones, and [successes, episodes] per task cell "init->goal"."""
    n, k = len(records), int(sum(r["success"] for r in records))
    low, high = wilson_interval(k, n)

    def mean(key, rows=records):  # None (JSON null) where there is nothing to average
        return float(np.mean([r[key] for r in rows])) if rows else None

    won = [r for r in records if r["success"]]
    cells: dict[str, list] = {}
    for r in records:
        c = cells.setdefault(f"{r['init_placement']}->{r['goal_placement']}", [0, 0])
        c[0] += int(r["success"])
        c[1] += 1
    return {"episodes": n, "successes": k, "success": k / n if n else None, "low": low, "high": high,
            "steps": mean("steps"), "planning_time": mean("planning_time"), "execution_time": mean("execution_time"),
            "success_steps": mean("steps", won), "success_execution_time": mean("execution_time", won),
            "cells": dict(sorted(cells.items()))}


def parse_spec(spec: str) -> tuple[str, str]:
    """(label, policy) of a LABEL=POLICY or POLICY argument; a model's label is its file name."""
    label, _, policy = spec.rpartition("=")
    return label or Path(policy).name.removesuffix(".zip"), policy


def evaluate(env_id: str, policies: list[str], episodes: int, seed: int, env_kwargs: dict | None = None,
             algo: str | None = None, sampled: Collection[str] = ()) -> dict:
    """{label: summary} of every policy (LABEL=POLICY or POLICY) on the same seeded episodes; ``algo`` is the
    saved models' algorithm when their file names do not tell it (default: read from the zips). The models
    labelled in ``sampled`` sample their actions (see make_policy), the others take their most probable."""
    env = make_env(env_id, env_kwargs)
    try:
        table = {}
        for label, spec in map(parse_spec, policies):
            policy = make_policy(spec, env, seed, algo, sample=label in sampled)
            played = policy.rollout_env if isinstance(policy, ModelPolicy) else env  # inside the model's wrappers
            table[label] = {"policy": spec, **summarise(rollout(played, policy, episodes, seed))}
        return table
    finally:
        env.close()


def format_table(table: dict) -> str:
    """The summaries as a Markdown table, a row per policy."""
    lines = ["| policy | success [95% CI] | steps | planning (s) | robot time (s) | steps, successes | "
             "robot time, successes (s) |", "|---|---:|---:|---:|---:|---:|---:|"]

    def num(x, spec: str) -> str:
        return "-" if x is None else format(x, spec)

    for name, s in table.items():
        lines.append(f"| {name} | {num(None if s['success'] is None else 100 * s['success'], '.0f')}% [{100 * s['low']:.0f}, "
              f"{100 * s['high']:.0f}] | {num(s['steps'], '.1f')} | {num(s['planning_time'], '.2f')} | "
              f"{num(s['execution_time'], '.1f')} | {num(s['success_steps'], '.1f')} | "
              f"{num(s['success_execution_time'], '.1f')} |")
    return "\n".join(lines)


def plot(table: dict, path, title: str = "") -> None:
    """Success rates with their 95% intervals, a bar per policy, into an image file."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    names = list(table)
    s = np.array([[v["success"], v["low"], v["high"]] for v in table.values()]) * 100
    fig, ax = plt.subplots(figsize=(7, 0.5 * len(names) + 1.2))
    ax.barh(names, s[:, 0], xerr=[s[:, 0] - s[:, 1], s[:, 2] - s[:, 0]], color="#2e86c1", capsize=3)
    ax.set_xlim(0, 100)
    ax.set_xlabel("success rate (%), 95% interval")
    ax.set_title(title, fontsize=10)
    ax.invert_yaxis()
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
