"""Shared fixtures: the robot model and a pybullet world."""

from __future__ import annotations

import pytest

from planners.kinematics import RobotModel
from regrasp_gym.world import World


@pytest.fixture(scope="session")
def robot() -> RobotModel:
    return RobotModel()


@pytest.fixture(scope="module")
def world():
    w = World()
    yield w
    w.close()
