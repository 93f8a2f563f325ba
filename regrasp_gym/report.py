"""The comparison's outputs: one figure per object (PNG and SVG) and a Markdown report beside them."""

from __future__ import annotations

from collections import Counter
from pathlib import Path

import numpy as np

from planners.objects import load_object
from planners.prepare import prepare_object

from .experiment import RESULTS, CompareConfig, grid_placements, read_config, read_results, wanted_rows
from .figures import comparison_figure
from .stats import CellStats, significant, summarise, verdict, wilson_interval

PAPER_CLAIMS = (
    "dual-arm regrasp performs well in most cells, with a much higher success rate than single-arm regrasp "
    "at an acceptable extra time",
    "dual-arm regrasp does worse in a few cells, mostly simple pick-and-place where the goal placement is "
    "the initial one, because the master's and the slave's grasps overlap and the hands collide",
    "graph search takes under 10 s (single arm), IK and collision at the two ends up to 10 s and hand-over "
    "searches up to 3 minutes (dual arm)",
)


# The cells the paper names as worse for dual-arm regrasp (its purple shade), numbered from 1
# in its own placement order, which it does not list; we read them in ours (most stable first).
PAPER_WORSE = {"l_block": ((1, 1), (4, 4)), "box_part": ((1, 1),), "t_tube": ((2, 2), (2, 3), (2, 4))}


def grasp_overlap(prepared, handovers, i: int, j: int, grown: bool = True) -> float:
    """Share of (initial-placement grasp, goal-placement grasp) pairs whose hands collide at a hand-over.

    The paper's explanation of where dual-arm regrasp fails: the master holds a grasp usable
    at the initial placement, the slave must take one usable at the goal placement, and the
    two grippers cannot be on the object together. ``grown``: with the clearance the hands
    keep in planning, else the real shapes touching. NaN where a placement has no grasp.
    """
    gi, gj = prepared.placements.grasps[i], prepared.placements.grasps[j]
    return handovers.overlap(gi, gj, grown) if len(gi) and len(gj) else float("nan")


def _cell(s: CellStats | None) -> str:
    if s is None:
        return ""
    t = "—" if np.isnan(s.planning_time) else f"{s.planning_time:.2f} s"
    return f"{100 * s.rate:.0f}% [{100 * s.low:.0f}, {100 * s.high:.0f}] · {t}"


def _failures(s: CellStats) -> str:
    return ", ".join(f"{k} {v}" for k, v in s.failures.most_common()) or "none"


def _rejections(s: CellStats) -> str:
    """Why the dual-arm planner passed its hand-over configurations over, over a cell's trials."""
    r = s.rejected
    both = r["hands"] + r["arms"] + s.searched  # tries where each hand had a grasp to use
    total = both + r["grasps"]
    if not total:
        return "no hand-over configuration was tried"
    out = (f"of {total} (hand-over configuration, master arm) tries, {100 * r['grasps'] / total:.0f}% had no grasp "
           "that carries over (from the start in the master hand, or to the goal in the slave's)")
    if both:
        out += (f"; of the {both} where both hands had one, the hands collided in {100 * r['hands'] / both:.0f}% "
                f"(every usable pair of grasps overlaps), the arms in {100 * r['arms'] / both:.0f}%, and "
                f"{100 * s.searched / both:.0f}% were searched")
    return out


def write_outputs(out, command: str | None = None) -> dict:
    """Figures and report.md for the results in folder ``out``; returns what they found (per object)."""
    out = Path(out)
    blob = read_config(out)
    try:
        config = CompareConfig(**blob["config"])
    except TypeError as e:
        raise ValueError(f"{out / 'config.json'} is not a configuration of regrasp compare ({e})") from None
    rows = wanted_rows(read_results(out / RESULTS), config)  # exactly the trials the configuration asks for
    stats = summarise(rows)
    planners = [p for p in config.planners if any(k[3] == p for k in stats)]
    lines = ["# Single-arm against dual-arm regrasp: the comparison", ""]
    lines += _header(config, blob, rows, planners, command)
    found = {}
    body = []
    for name in config.objects:
        prepared = prepare_object(load_object(name))
        grid = grid_placements(len(prepared.placements), config)
        stem = Path(name).stem
        comparison_figure(name, prepared, grid, stats, planners, out / stem)
        handovers = None
        if "dual" in planners or "mixed" in planners:
            from planners.handover import handover_set

            handovers = handover_set(prepared)
        found[name] = _object_section(body, name, stem, prepared, handovers, grid, stats, planners)
    lines += _summary(rows, planners)
    lines += body
    lines += _claims(found, stats, rows, planners)
    (out / "report.md").write_text("\n".join(lines) + "\n")
    return found


def _header(config: CompareConfig, blob: dict, rows: list, planners, command) -> list[str]:
    runs = blob.get("runs", [])
    wall = sum(r["wall_time"] for r in runs)
    plans = sum(r["plans"] for r in runs)
    cmd = command or (f"regrasp compare --objects {' '.join(config.objects)} --planners {' '.join(config.planners)} "
                      f"--trials {config.trials} --seed {config.seed} --placements {config.placements}"
                      + ("" if config.validate else " --no-validate"))
    out = [f"Made by `{cmd}`.", "",
           f"- Objects: {', '.join(config.objects)}; grid: the {config.max_placements} most stable placements"
           if config.placements == "stable" else f"- Objects: {', '.join(config.objects)}; grid: every placement",
           f"- {config.trials} trials per cell, each with a random yaw at the initial and at the goal pose "
           f"(the work spot fixed), seed {config.seed}; the same trials for every planner.",
           f"- Every plan {'played back in pybullet: a success reaches the goal (0.01 m, 3°) with no unintended contact' if config.validate else 'taken as the planner reports it (no playback)'}.",
           f"- {len(rows)} plans in the table; the runs that made them took {wall:.0f} s of wall time for "
           f"{plans} plans ({plans / wall if wall else float('nan'):.1f} plans per second) on "
           + ", ".join(f"{r['workers']} {r['backend']} worker(s)" for r in runs) + ".", ""]
    out += ["| planner | plans | mean planning (s) | mean playback (s) | plans per second per worker |",
            "|---|---:|---:|---:|---:|"]
    for p in planners:
        rs = [r for r in rows if r["planner"] == p]
        plan_t = float(np.mean([r["planning_time"] for r in rs]))
        val_t = float(np.mean([r["validation_time"] for r in rs]))
        out.append(f"| {p} | {len(rs)} | {plan_t:.3f} | {val_t:.3f} | {1 / (plan_t + val_t):.1f} |")
    return out + [""]


def _summary(rows: list, planners) -> list[str]:
    out = ["## Overall", "", "| planner | trials | success [95% CI] | planning time of successes: mean / median / "
           "max (s) | robot time (s) | failures |", "|---|---:|---|---|---:|---|"]
    for p in planners:
        rs = [r for r in rows if r["planner"] == p]
        ok = [r for r in rs if r["success"]]
        lo, hi = wilson_interval(len(ok), len(rs))
        t = np.array([r["planning_time"] for r in ok]) if ok else np.array([np.nan])
        fails = Counter(r["failure"] for r in rs if not r["success"])
        out.append(f"| {p} | {len(rs)} | {100 * len(ok) / len(rs):.1f}% [{100 * lo:.1f}, {100 * hi:.1f}] | "
                   f"{np.mean(t):.2f} / {np.median(t):.2f} / {np.max(t):.2f} | "
                   f"{np.mean([r['execution_time'] for r in ok]) if ok else float('nan'):.1f} | "
                   + (", ".join(f"{k} {v}" for k, v in fails.most_common()) or "none")
                   + " |")
    return out + [""]


def _object_section(lines: list, name, stem, prepared, handovers, grid, stats, planners) -> dict:
    lines += [f"## {name}", "", f"![{name}]({stem}.png)", "",
              "Each cell: success rate [95% Wilson interval] · mean planning time of the successful trials.", ""]
    head = ("| initial → goal | " + " | ".join(planners) + " | dual vs single | grasp overlap: with the hands' "
            "clearance / touching |")
    lines += [head, "|---|" + "---|" * len(planners) + "---|---:|"]
    worse, better, even = [], [], []
    for i in grid:
        for j in grid:
            single, dual = stats.get((name, i, j, "single")), stats.get((name, i, j, "dual"))
            ov = grasp_overlap(prepared, handovers, i, j) if handovers is not None else float("nan")
            touch = grasp_overlap(prepared, handovers, i, j, False) if handovers is not None else float("nan")
            v = verdict(dual, single) if single is not None and dual is not None else None
            mark = {1: "better", -1: "**worse**", 0: "even", None: ""}[v]
            if v is not None and significant(dual, single):
                mark += " (significant)"
            (worse if v == -1 else better if v == 1 else even).append((i, j, ov))
            lines.append(f"| {i} → {j} | " + " | ".join(_cell(stats.get((name, i, j, p))) for p in planners)
                         + f" | {mark} | {'' if np.isnan(ov) else f'{100 * ov:.0f}% / {100 * touch:.0f}%'} |")
    lines.append("")
    if "single" in planners and "dual" in planners:
        lines += [f"Dual-arm regrasp is better than single-arm in {len(better)} cells, worse in {len(worse)}, "
                  f"even in {len(even)} (a difference of over 5 points counts).", ""]
        if worse:
            lines += ["Where dual-arm regrasp is worse:", ""]
            for i, j, ov in worse:
                s, d = stats[(name, i, j, "single")], stats[(name, i, j, "dual")]
                kind = "pick-and-place into the same placement" if i == j else "a reorientation"
                lines.append(f"- {i} → {j} ({kind}): single {100 * s.rate:.0f}%, dual {100 * d.rate:.0f}%; dual "
                             f"failures: {_failures(d)}; {_rejections(d)}; {100 * ov:.0f}% of the (initial grasp, "
                             "goal grasp) pairs have colliding hands.")
            lines.append("")
    return {"worse": worse, "better": better, "even": even}


def _hands_share(stats: dict, found: dict, kind: str) -> float:
    """Percentage of the dual planner's hand-over tries with a grasp for each hand that the hands' collision
    ruled out, over the cells of a kind ('worse', 'better', 'even')."""
    both = hands = 0
    for name, f in found.items():
        for i, j, _ in f[kind]:
            d = stats[(name, i, j, "dual")]
            both += d.rejected["hands"] + d.rejected["arms"] + d.searched
            hands += d.rejected["hands"]
    return 100 * hands / both if both else float("nan")


def _named_cells(found: dict, stats: dict) -> list[str]:
    """The paper's named worse cells, as they come out here."""
    out = []
    for name, cells in PAPER_WORSE.items():
        if name not in found:
            continue
        for r, c in cells:
            s, d = stats.get((name, r - 1, c - 1, "single")), stats.get((name, r - 1, c - 1, "dual"))
            if s is None or d is None:
                out.append(f"{name} ({r}, {c}): not in the grid")
                continue
            v = verdict(d, s)
            word = {1: "dual better", -1: "dual worse, as the paper found", 0: "even"}[v]
            out.append(f"{name} ({r}, {c}) = {r - 1} → {c - 1}: single {100 * s.rate:.0f}%, dual {100 * d.rate:.0f}%, "
                       f"{word}")
    return out


def _claims(found: dict, stats: dict, rows: list, planners) -> list[str]:
    out = ["## Against the paper's claims", ""]
    if "single" not in planners or "dual" not in planners:
        return out + ["The claims compare single-arm with dual-arm regrasp: run both planners to check them.", ""]
    better = sum(len(f["better"]) for f in found.values())
    worse = sum(len(f["worse"]) for f in found.values())
    even = sum(len(f["even"]) for f in found.values())
    total = better + worse + even
    out.append(f"1. *\"{PAPER_CLAIMS[0]}\"*. Here dual-arm regrasp is better in {better} of {total} cells, "
               f"worse in {worse} and even in {even}: "
               + ("the claim holds." if better > total / 2 else "it holds in fewer than half the cells, not in most.")
               + " Cells where both planners solve every trial count as even.")
    diag = sum(1 for f in found.values() for i, j, _ in f["worse"] if i == j)
    ov_worse = [ov for f in found.values() for *_, ov in f["worse"] if not np.isnan(ov)]
    ov_rest = [ov for f in found.values() for k in ("better", "even") for *_, ov in f[k] if not np.isnan(ov)]
    if worse:
        out.append(f"2. *\"{PAPER_CLAIMS[1]}\"*. {diag} of the {worse} cells where dual-arm regrasp is worse are "
                   f"pick-and-place into the same placement. In those {worse} cells, "
                   f"{100 * np.mean(ov_worse):.0f}% of the (initial grasp, goal grasp) pairs have colliding hands, "
                   f"against {100 * np.mean(ov_rest) if ov_rest else float('nan'):.0f}% in the other cells: "
                   + ("overlapping grasps go with dual-arm failures, as the paper says."
                      if ov_rest and np.mean(ov_worse) > np.mean(ov_rest) else
                      "the overlap does not explain them here.")
                   + " Of the dual-arm planner's hand-over tries in those cells where each hand had a grasp "
                   f"to use, the hands' collision ruled out {_hands_share(stats, found, 'worse'):.0f}% "
                   f"(against {_hands_share(stats, found, 'better'):.0f}% in the cells where dual-arm regrasp is "
                   f"better and {_hands_share(stats, found, 'even'):.0f}% where even).")
    else:
        out.append(f"2. *\"{PAPER_CLAIMS[1]}\"*. No cell has dual-arm regrasp worse than single-arm here.")
    named = _named_cells(found, stats)
    if named:
        out.append("   The cells the paper names as worse (its numbering from 1, read in our placement order, "
                   "most stable first: its (r, c) is our r - 1 → c - 1): " + "; ".join(named) + ".")
    times = {p: [r["planning_time"] for r in rows if r["planner"] == p] for p in planners}
    out.append(f"3. *\"{PAPER_CLAIMS[2]}\"*. Here the whole plan (IK, graph, search and motion planning) takes "
               + "; ".join(f"{p} {np.mean(t):.2f} s on average and {np.max(t):.2f} s at most" for p, t in times.items())
               + ".")
    if "mixed" in planners:
        short = [(k[0], k[1], k[2]) for k, s in stats.items() if k[3] == "mixed"
                 and s.rate + 0.05 < max(stats[(k[0], k[1], k[2], p)].rate for p in ("single", "dual"))]
        out.append(f"4. Beyond the paper: the mixed planner (table regrasps and hand-overs in one graph) is within 5 "
                   f"points of the better of the two in {sum(1 for k in stats if k[3] == 'mixed') - len(short)} of "
                   f"{sum(1 for k in stats if k[3] == 'mixed')} cells"
                   + (f"; short of it in {', '.join(f'{o} {i} → {j}' for o, i, j in short)}." if short else "."))
    return out + [""]
