"""Timing an environment's executed primitives, and pybullet's own calls, shared by the benchmarks."""

from __future__ import annotations

import time
from typing import Any, Callable

import pybullet as pb


class PybulletTimer:
    """Counts and times pybullet's functions (``names``, or every one) while installed: the module's
    attributes are wrapped on ``install`` and put back on ``remove``; ``calls`` and ``seconds`` add up."""

    def __init__(self, names: tuple[str, ...] | None = None):
        self.seconds, self.calls = 0.0, 0
        names = names or [n for n in dir(pb) if not n.startswith("_")]
        self._saved = {n: f for n in names if type(f := getattr(pb, n)).__name__ == "builtin_function_or_method"}

    def _wrap(self, f):
        def timed(*args, **kwargs):
            t = time.perf_counter()
            try:
                return f(*args, **kwargs)
            finally:
                self.seconds += time.perf_counter() - t
                self.calls += 1
        return timed

    def install(self) -> None:
        for name, f in self._saved.items():
            setattr(pb, name, self._wrap(f))

    def remove(self) -> None:
        for name, f in self._saved.items():
            setattr(pb, name, f)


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
