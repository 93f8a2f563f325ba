"""Command-line input checked up front: argparse types for numbers and paths, and output files that must be
writable before the long work that fills them, so that a bad argument costs one line and loses nothing."""

from __future__ import annotations

import argparse
import math
from pathlib import Path


def check_output_file(path: str, suffixes: tuple[str, ...] = ()) -> Path:
    """The path of a file about to be written, once it is known that it can be: its folder exists, it is not a
    folder itself, its suffix is one of ``suffixes`` (any if empty, case-insensitive) and the file opens for
    writing. An existing file is left as it is, a new one is not left behind. Raises ValueError saying why not."""
    p = Path(path)
    if suffixes and p.suffix.lower() not in suffixes:
        raise ValueError(f"{path}: the file must end in one of {', '.join(suffixes)}")
    if p.is_dir():
        raise ValueError(f"{path} is a folder, not a file")
    if not p.parent.is_dir():
        raise ValueError(f"{path}: no folder {p.parent}")
    existed = p.exists()
    try:
        with open(p, "ab"):
            pass
    except OSError as e:
        raise ValueError(f"{path} cannot be written ({e.strerror or e})") from None
    if not existed:
        p.unlink()
    return p


def integer_at_least(low: int, what: str):
    """An argparse type: an integer of at least ``low``, named ``what`` in its error."""
    def parse(text: str) -> int:
        try:
            value = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"must be a {what}, got {text!r}") from None
        if value < low:
            raise argparse.ArgumentTypeError(f"must be a {what}, got {value}")
        return value

    return parse


seed = natural = integer_at_least(0, "non-negative integer")  # a random seed; a count that may be 0
count = integer_at_least(1, "positive integer")  # trials, workers, objects, faces


def finite(text: str) -> float:
    """A finite number."""
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"must be a number, got {text!r}") from None
    if not math.isfinite(value):
        raise argparse.ArgumentTypeError(f"must be a finite number, got {text}")
    return value


def positive(text: str) -> float:
    value = finite(text)
    if value <= 0:
        raise argparse.ArgumentTypeError(f"must be positive, got {text}")
    return value


def output_path(text: str) -> str:
    """An output path: not empty."""
    if not text.strip():
        raise argparse.ArgumentTypeError("must not be empty")
    return text


def figure_suffixes() -> tuple[str, ...]:
    """The file suffixes matplotlib draws into (.png, .pdf, .svg...)."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg

    return tuple(f".{k}" for k in FigureCanvasAgg.get_supported_filetypes())
