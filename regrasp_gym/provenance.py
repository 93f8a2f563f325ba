"""Where a result was computed: the machine and the numerical libraries, as a plain dict.

The same code and seed give the same table on one machine to the bit, but not always on
another: numpy picks its SIMD kernels by the CPU it finds (on AVX-512 some float64 functions
run Intel's SVML, whose last bits differ from other CPUs': numpy issue #23523), and numba
compiles its kernels for the CPU, so the last bits of a joint value can differ, and a
tolerance or a collision check decided on those bits with them. `regrasp compare` records this
with every run (``config.json``), and ``benchmarks/same_results.py`` shows it beside the
differences it finds.
"""

from __future__ import annotations

import platform

from planners.cache import package_versions

# The libraries whose arithmetic a plan's numbers depend on.
LIBRARIES = ("numpy", "scipy", "numba", "pybullet", "trimesh")


def _cpu_model() -> str:
    """The CPU's model name (Linux's /proc/cpuinfo), else what ``platform`` says, else ''."""
    try:
        with open("/proc/cpuinfo") as f:
            for line in f:
                if line.startswith("model name"):
                    return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor()


def _simd() -> list[str]:
    """The SIMD extensions numpy found on this CPU beyond its baseline (``numpy.show_config``), or [] if it
    cannot say (numpy before 1.25)."""
    import numpy as np

    try:
        found = np.show_config(mode="dicts")["SIMD Extensions"]["found"]
    except (TypeError, KeyError, ValueError):
        return []
    return [str(x) for x in found]


def numerics() -> dict:
    """The machine (platform, CPU model, numpy's SIMD extensions) and the versions of Python and of the
    numerical libraries (None for one not installed)."""
    return {"platform": platform.platform(), "cpu": _cpu_model(), "simd": _simd(),
            "python": platform.python_version(), **package_versions(LIBRARIES)}
