"""Shared fixtures: the robot model and a pybullet world."""

from __future__ import annotations

import pytest

from planners.kinematics import RobotModel
from regrasp_gym.world import World


@pytest.fixture(scope="session")
def robot() -> RobotModel:
    return RobotModel()


@pytest.fixture(scope="session")
def prepared(tmp_path_factory):
    """The built-in objects with their grasps and placements, planned once into a fresh cache."""
    from planners.objects import BUILTIN_OBJECTS, load_object
    from planners.prepare import prepare_object

    with pytest.MonkeyPatch.context() as mp:
        mp.setenv("REGRASP_GYM_CACHE", str(tmp_path_factory.mktemp("cache")))
        return {name: prepare_object(load_object(name)) for name in BUILTIN_OBJECTS}


@pytest.fixture(scope="module")
def world():
    w = World()
    yield w
    w.close()
