"""The planning scene: the robot's collision model with the object in it, on the table or in a hand.

Like MPlib's ``PlanningWorld``, the scene owns what the motion primitives check against:
the robot, the table, the object as an obstacle at a world pose, and the object attached to
a hand at a grasp while it is carried. The primitives move the object through the scene's
methods only; nothing else toggles the collision model.
"""

from __future__ import annotations

from collections.abc import Iterator
from contextlib import contextmanager

import numpy as np

from .collision import CollisionModel
from .kinematics import RobotModel
from .prepare import PreparedObject
from .transforms import invert_pose, make_pose

OBJECT = "object"
AWAY = make_pose(None, (0, 0, 100.0))  # where the object waits while a hand carries it: out of the scene


class PlanningScene:
    """The robot, the table and one prepared object (see the module docstring)."""

    def __init__(self, prepared: PreparedObject, robot: RobotModel):
        self.prepared, self.robot = prepared, robot
        self.model = CollisionModel(robot)
        self.model.add_obstacle(OBJECT, list(prepared.object.pieces))
        self.kin = {a: robot.arm(a) for a in robot.description.arms}
        # Answers of pure functions of joint values (the straight lines' IK, keyed by their ends), kept
        # because the same sites' approach and lift lines come back state after state.
        self.memo: dict = {}

    def remember(self, key: tuple, make):
        """``make()``'s answer for a key, computed once and kept (a bounded store: cleared when full).
        Only for answers that are a pure function of the key."""
        if key not in self.memo:
            if len(self.memo) >= 20000:
                self.memo.clear()
            self.memo[key] = make()
        return self.memo[key]

    def put_object(self, pose: np.ndarray) -> None:
        """The object rests at a world pose (4, 4)."""
        self.model.set_obstacle_pose(OBJECT, pose)

    @contextmanager
    def holding(self, arm: str, grasp: int) -> Iterator[None]:
        """While inside, the object hangs from an arm's TCP at a grasp instead of resting where it was put."""
        self.model.set_obstacle_pose(OBJECT, AWAY)
        self.model.attach("held", OBJECT, self.robot.tcp_link(arm), invert_pose(self.prepared.grasps.poses[grasp]))
        try:
            yield
        finally:
            self.model.detach("held")

    def collides(self, q: np.ndarray, jaw: np.ndarray, **kw) -> np.ndarray:
        """(N,) whether configurations (N, J) with jaw widths (2,) or (N, 2) collide (``CollisionModel.check``'s keywords)."""
        return self.model.collides(q, jaw, **kw)

    def jaw(self, grasp: int) -> float:
        """The jaw width (m) holding the object at a grasp."""
        return float(self.prepared.grasps.jaw[grasp])

    def opening(self, grasp: int) -> float:
        """The free hand's opening (m) approaching or leaving a grasp."""
        return float(self.prepared.grasps.opening[grasp])
