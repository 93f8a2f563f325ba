"""RRT-connect: collision-free paths in a cluttered scene, re-checked finer; seeds; limits."""

from __future__ import annotations

import numpy as np
import pytest
import trimesh

from planners.collision import CollisionModel
from planners.kinematics import RobotModel, shared_robot
from planners.motion import (ArmChecker, MotionParams, free_configurations, interpolate, path_length, rrt_connect,
                             shortcut, time_path)
from planners.transforms import make_pose

HOME = shared_robot().home

BOXES = [((0.38, -0.12, 1.05), (0.06, 0.06, 0.26)), ((0.50, -0.32, 1.00), (0.10, 0.05, 0.16)),
         ((0.30, -0.40, 1.20), (0.05, 0.20, 0.05))]


@pytest.fixture(scope="module")
def scene():
    robot = RobotModel()
    model = CollisionModel(robot)
    for k, (centre, size) in enumerate(BOXES):
        model.add_obstacle(f"box{k}", [trimesh.creation.box(size)], make_pose(None, centre))
    return robot, model, ArmChecker(model, "right", HOME)


def _queries(robot, checker, n: int, seed: int) -> np.ndarray:
    """n (start, goal) pairs of free right-arm configurations with the hand over the table."""
    return free_configurations(robot.arm("right"), checker, 2 * n, np.random.default_rng(seed),
                               [0.25, -0.45, 0.98], [0.55, 0.05, 1.25]).reshape(n, 2, 6)


def test_paths_are_free_when_rechecked_four_times_finer(scene):
    robot, model, checker = scene
    kin = robot.arm("right")
    queries = _queries(robot, checker, 100, seed=0)
    solved = 0
    for i, (start, goal) in enumerate(queries):
        res = rrt_connect(start, goal, checker, kin.lower, kin.upper, np.random.default_rng(i))
        if not res.success:
            assert res.reason == "timeout"
            continue
        solved += 1
        path = res.path
        np.testing.assert_array_equal(path[0], start)
        np.testing.assert_array_equal(path[-1], goal)
        assert np.all((path >= kin.lower) & (path <= kin.upper))
        # Four times more waypoints than the planner checked, with no clearance demanded.
        fine = np.concatenate([interpolate(a, b, np.abs(b - a).max() / (4 * (len(checker.waypoints(a, b)) - 1)))
                               for a, b in zip(path[:-1], path[1:])])
        assert not model.collides(shared_robot().full("right", fine)).any(), i
    assert solved >= 97, solved


def test_same_seed_same_path(scene):
    robot, _, checker = scene
    kin = robot.arm("right")
    start, goal = _queries(robot, checker, 1, seed=1)[0]
    a = rrt_connect(start, goal, checker, kin.lower, kin.upper, np.random.default_rng(5))
    b = rrt_connect(start, goal, checker, kin.lower, kin.upper, np.random.default_rng(5))
    c = rrt_connect(start, goal, checker, kin.lower, kin.upper, np.random.default_rng(6))
    assert a.success and b.success
    np.testing.assert_array_equal(a.path, b.path)
    assert a.checks == b.checks
    assert c.success and path_length(c.path) > 0


def test_ends_in_collision_and_limits_are_reported(scene):
    robot, model, checker = scene
    kin = robot.arm("right")
    start, goal = _queries(robot, checker, 1, seed=2)[0]
    inside = kin.ik(make_pose(np.array([[0, 0, 1], [0, 1, 0], [-1, 0, 0.0]]), BOXES[0][0]), np.random.default_rng(0))
    assert inside.success and not checker(inside.q[None])[0]
    r = rrt_connect(inside.q, goal, checker, kin.lower, kin.upper, np.random.default_rng(0))
    assert not r.success and r.reason == "start_in_collision" and r.path is None
    r = rrt_connect(start, inside.q, checker, kin.lower, kin.upper, np.random.default_rng(0))
    assert r.reason == "goal_in_collision"
    # The time limit, on a clock that advances a second a call: the planner stops on time.
    ticks = iter(range(10**6))
    params = MotionParams(time_limit=3.0, clock=lambda: float(next(ticks)))
    hard = rrt_connect(start, goal, _EndsOnly(), kin.lower, kin.upper, np.random.default_rng(0), params)
    assert hard.reason == "timeout" and hard.iterations <= 4
    r = rrt_connect(start, goal, _EndsOnly(), kin.lower, kin.upper, np.random.default_rng(0),
                    MotionParams(max_iterations=50))
    assert r.reason == "iterations" and r.iterations == 50


class _EndsOnly:
    """A world where the two ends are free and everything else is blocked."""

    def __init__(self):
        self.calls = 0

    def __call__(self, q):
        self.calls += 1
        return np.full(len(q), self.calls == 1)


def test_time_parametrisation_respects_the_speed_limit():
    path = np.array([[0.0, 0, 0], [0.5, -0.25, 0], [0.5, 0.75, 0.1]])
    t = time_path(path, 0.5)
    np.testing.assert_allclose(t, [0.0, 1.0, 3.0])
    speeds = np.abs(np.diff(path, axis=0)) / np.diff(t)[:, None]
    assert speeds.max() <= 0.5 + 1e-12


def test_held_object_moves_with_the_hand():
    robot = RobotModel()
    model = CollisionModel(robot)
    # A 0.05 m box held in the right hand: near the home pose it is free, but swinging the
    # hand down through the table top the box hits the table before the hand does.
    box = trimesh.creation.box((0.05, 0.05, 0.05))
    model.attach("held", [box], "rarm_tcp", make_pose(None, (0.0, 0.0, 0.0)))
    try:
        checker = ArmChecker(model, "right", HOME, jaw=[0.05, 0.085])
        assert checker(HOME[None, shared_robot().columns("right")])[0]
        kin = robot.arm("right")
        low = kin.ik(make_pose(np.array([[0, 0, 1], [0, 1, 0], [-1, 0, 0.0]]), (0.45, -0.3, 0.915 + 0.02)),
                     np.random.default_rng(0))
        assert low.success
        r = model.check(shared_robot().full("right", low.q), [0.05, 0.085], return_pairs=True)
        assert ("held", "table") in r.pairs[0]
        assert not any("rarm" in a and "table" in b for a, b in r.pairs[0])
        assert checker.reach[0] > ArmChecker(CollisionModel(robot), "right", HOME).reach[0] - 1e-12
    finally:
        model.detach("held")


def test_the_greedy_shortcut_joins_what_it_sees():
    # In free space every waypoint sees every other: a zig-zag path becomes its two ends.
    # Behind a wall that only the middle waypoint clears, that waypoint stays.
    zigzag = np.array([[0, 0], [1, 1], [2, -1], [3, 1], [4, 0.0]])
    params = MotionParams(resolution=0.01)
    rng = np.random.default_rng(0)
    np.testing.assert_array_equal(shortcut(zigzag, lambda q: np.ones(len(q), bool), rng, params), zigzag[[0, 4]])
    wall = lambda q: ~((np.abs(q[:, 0] - 2) < 0.2) & (q[:, 1] < 0.9))  # noqa: E731
    path = np.array([[0, 0], [1, 0.5], [2, 1], [3, 0.5], [4, 0.0]])
    np.testing.assert_array_equal(shortcut(path, wall, rng, params), path[[0, 2, 4]])
