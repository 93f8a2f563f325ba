"""Shared fixtures: the robot model, a pybullet world, and the built-in objects' precomputation."""

from __future__ import annotations

import os

# Parallel workers each get one core: numpy's and torch's own threads would only contend.
if os.environ.get("PYTEST_XDIST_WORKER"):
    for var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
        os.environ.setdefault(var, "1")

import runpy  # noqa: E402
from pathlib import Path  # noqa: E402
from types import SimpleNamespace  # noqa: E402

import pytest  # noqa: E402

from planners.kinematics import RobotModel  # noqa: E402
from regrasp_gym.world import World  # noqa: E402


def lines_matching(pattern, allowed=(), code_only: bool = False) -> list[str]:
    """'path:line: text' of every line of the project's code (planners, regrasp_gym, agents, train, benchmarks)
    matching a compiled regex, outside the ``allowed`` files; ``code_only`` ignores comments."""
    root = Path(__file__).resolve().parents[1]
    found = []
    for folder in ("planners", "regrasp_gym", "agents", "train", "benchmarks"):
        for path in (root / folder).rglob("*.py"):
            if path in set(allowed):
                continue
            for n, line in enumerate(path.read_text().splitlines(), 1):
                if pattern.search(line.split("#")[0] if code_only else line):
                    found.append(f"{path.relative_to(root)}:{n}: {line.strip()}")
    return found


@pytest.fixture(scope="session")
def train_script():
    """``train_script(name)``: a script of train/ as a namespace (its ``main`` and constants), loaded, not run."""
    def load(name: str) -> SimpleNamespace:
        path = Path(__file__).resolve().parents[1] / "train" / f"{name}.py"
        return SimpleNamespace(**runpy.run_path(str(path), run_name=f"train_{name}"))

    return load


@pytest.fixture(scope="session")
def robot() -> RobotModel:
    return RobotModel()


@pytest.fixture(scope="session", autouse=True)
def cache(tmp_path_factory):
    """A fresh disk cache for the whole session, every test's, so that nothing is read from the user's or
    written there (loading a mesh and building a collision model use it too).

    Parallel workers (pytest-xdist) share one, so that what one computes the others load
    (the cache writes each entry atomically).
    """
    root = tmp_path_factory.getbasetemp()
    if os.environ.get("PYTEST_XDIST_WORKER"):
        root = root.parent
    folder = root / "cache"
    folder.mkdir(exist_ok=True)
    with pytest.MonkeyPatch.context() as mp:
        mp.setenv("REGRASP_GYM_CACHE", str(folder))
        yield


@pytest.fixture(scope="session")
def prepared(cache):
    """The built-in objects with their grasps and placements, planned once into the fresh cache."""
    from planners.objects import BUILTIN_OBJECTS, load_object
    from planners.prepare import prepare_object

    return {name: prepare_object(load_object(name)) for name in BUILTIN_OBJECTS}


@pytest.fixture(scope="session")
def handovers(robot, prepared):
    """The built-in objects' hand-over configurations, computed once into the fresh cache."""
    from planners.handover import handover_set

    return {name: handover_set(p, robot) for name, p in prepared.items()}


@pytest.fixture(scope="module")
def world():
    w = World()
    yield w
    w.close()
