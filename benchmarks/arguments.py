"""Command-line values the benchmarks share, checked when parsed: a bad one is one line from argparse."""

from __future__ import annotations

import argparse
from pathlib import Path

from planners.objects import BUILTIN_OBJECTS


def object_source(value: str) -> str:
    """An ``--object``/``--objects`` value: a built-in object's name, or a mesh file that exists."""
    if value in BUILTIN_OBJECTS or Path(value).is_file():
        return value
    raise argparse.ArgumentTypeError(f"{value!r} is neither a built-in object ({', '.join(BUILTIN_OBJECTS)}) "
                                     f"nor a mesh file")
