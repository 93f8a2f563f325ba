"""Whether two `regrasp compare` results folders agree row for row, wall-clock columns aside.

    python benchmarks/same_results.py BEFORE_DIR AFTER_DIR

Rows are matched by (object, cell, trial, planner); every column but the wall-clock times
must be equal (NaN equal to NaN). Prints the differences per column and exits 1 when there
are any: the check that a refactoring left the planners' behaviour as it was.
"""

from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path

from regrasp_gym.experiment import KEY, RESULTS, TIMES, read_results


def differences(before: list[dict], after: list[dict]) -> dict[str, list]:
    """{column: [(row key, before, after), ...]} of every disagreement; '(rows)' for rows only one side has."""
    a = {tuple(r[k] for k in KEY): r for r in before}
    b = {tuple(r[k] for k in KEY): r for r in after}
    out: dict[str, list] = {}
    for key in a.keys() ^ b.keys():
        out.setdefault("(rows)", []).append((key, key in a, key in b))
    for key in a.keys() & b.keys():
        for column, x in a[key].items():
            y = b[key][column]
            if column in TIMES or x == y or (isinstance(x, float) and math.isnan(x) and math.isnan(y)):
                continue
            out.setdefault(column, []).append((key, x, y))
    return out


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("before", type=Path)
    ap.add_argument("after", type=Path)
    args = ap.parse_args(argv)
    rows = []
    for folder in (args.before, args.after):
        if not (folder / RESULTS).is_file():
            ap.exit(2, f"same_results: {folder} holds no {RESULTS}\n")
        rows.append(read_results(folder / RESULTS))
    diff = differences(*rows)
    print(f"{len(rows[0])} rows before, {len(rows[1])} after; columns compared: every one but {', '.join(TIMES)}")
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
