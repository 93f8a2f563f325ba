"""Whether two `regrasp compare` results folders agree row for row, wall-clock columns aside.

    python benchmarks/same_results.py BEFORE_DIR AFTER_DIR [--common]

Rows are matched by (object, cell, trial, planner); every column but the wall-clock times
must be equal (NaN equal to NaN). Prints the differences per column and exits 1 when there
are any: the check that a refactoring left the planners' behaviour as it was. With
``--common`` only the rows both folders hold are compared: a ``--quick`` run (trials 0-9)
against the full table's first trials. The machines and library versions the folders' runs
recorded (``config.json``) are printed where they differ: on another CPU the last bits of
the arithmetic, and a few plans with them, may differ (README, the comparison).
"""

from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path

from regrasp_gym.experiment import KEY, RESULTS, TIMES, read_config, read_results


def differences(before: list[dict], after: list[dict], common: bool = False) -> dict[str, list]:
    """{column: [(row key, before, after), ...]} of every disagreement; '(rows)' for rows only one side has
    (unless ``common``: then those rows are left out)."""
    a, b = by_key(before), by_key(after)
    out: dict[str, list] = {}
    for key in () if common else a.keys() ^ b.keys():
        out.setdefault("(rows)", []).append((key, key in a, key in b))
    for key in a.keys() & b.keys():
        for column, x in a[key].items():
            y = b[key][column]
            if column in TIMES or x == y or (isinstance(x, float) and math.isnan(x) and math.isnan(y)):
                continue
            out.setdefault(column, []).append((key, x, y))
    return out


def by_key(rows: list[dict]) -> dict[tuple, dict]:
    """The rows by their key (object, cell, trial, planner)."""
    return {tuple(r[k] for k in KEY): r for r in rows}


def machines(folder: Path) -> list[dict]:
    """The distinct machine records of a results folder's runs (``provenance.numerics``; {} for a run from before
    they were recorded), in run order; [] without a readable config.json or without runs."""
    try:
        runs = read_config(folder).get("runs", [])
    except ValueError:
        return []
    out: list[dict] = []
    for run in runs if isinstance(runs, list) else []:
        m = run.get("machine", {}) if isinstance(run, dict) else {}
        if m not in out:
            out.append(m)
    return out


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("before", type=Path)
    ap.add_argument("after", type=Path)
    ap.add_argument("--common", action="store_true", help="compare only the rows both folders hold")
    args = ap.parse_args(argv)
    rows = []
    for folder in (args.before, args.after):
        if not (folder / RESULTS).is_file():
            ap.exit(2, f"same_results: {folder} holds no {RESULTS}\n")
        rows.append(read_results(folder / RESULTS))
    where = [machines(folder) for folder in (args.before, args.after)]
    if where[0] != where[1]:
        for name, m in zip(("before", "after"), where):
            print(f"{name} ran on: " + ("; ".join(str(x) if x else "(not recorded)" for x in m) or "(no readable config.json with runs)"))
    diff = differences(*rows, common=args.common)
    shared = len(by_key(rows[0]).keys() & by_key(rows[1]).keys())
    print(f"{len(rows[0])} rows before, {len(rows[1])} after, {shared} in both"
          f"{' (only those compared)' if args.common else ''}; columns compared: every one but {', '.join(TIMES)}")
    for column, items in sorted(diff.items()):
        print(f"  {column}: {len(items)} differ, e.g. {items[:3]}")
        numbers = [(k, x, y) for k, x, y in items if isinstance(x, float) and isinstance(y, float)]
        if numbers:
            # Last-bit rounding against a real change: the largest gap, and the rows beyond 1e-9.
            gap = max(abs(x - y) for _, x, y in numbers)
            beyond = [(k, x, y) for k, x, y in numbers if abs(x - y) > 1e-9]
            print(f"    largest difference {gap:.3g}; {len(beyond)} beyond 1e-9, e.g. {beyond[:3]}")
    print("identical" if not diff else "DIFFERENT")
    return 1 if diff else 0


if __name__ == "__main__":
    sys.exit(main())
