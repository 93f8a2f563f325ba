"""Shared fixtures: the robot model, a pybullet world, and the built-in objects' precomputation."""

from __future__ import annotations

import pytest

from planners.kinematics import RobotModel
from regrasp_gym.world import World


@pytest.fixture(scope="session")
def robot() -> RobotModel:
    return RobotModel()


@pytest.fixture(scope="session")
def cache(tmp_path_factory):
    """A fresh disk cache for the whole session, so that nothing is read from the user's."""
    with pytest.MonkeyPatch.context() as mp:
        mp.setenv("REGRASP_GYM_CACHE", str(tmp_path_factory.mktemp("cache")))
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
