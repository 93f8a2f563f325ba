"""Timing an environment's executed primitives, shared by the step benchmarks."""

from __future__ import annotations

import time
from typing import Any, Callable


def time_executed_steps(env: Any, record: Callable[[float, tuple, Any], None],
                        before: Callable[[], Any] = lambda: None) -> None:
    """Wrap ``env.step`` so that every executed primitive (``info["failure"]`` empty) calls
    ``record(seconds, step output, before())``: its wall time in seconds, what ``step``
    returned, and what ``before`` said just before it ran (counters to take differences of).
    Refused actions are not recorded: they cost a mask lookup, not an execution."""
    inner = env.step

    def timed(action):
        state = before()
        t = time.perf_counter()
        out = inner(action)
        if not out[4]["failure"]:
            record(time.perf_counter() - t, out, state)
        return out

    env.step = timed
