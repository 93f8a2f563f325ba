"""Tasks and plans: what to do with an object, and the primitive steps that do it."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from .transforms import make_pose

TABLE_TOP = 0.915  # world z of the table top, metres
WORK_SPOT = (0.40, 0.00)  # world x, y of the initial and goal poses (the paper's comparison)

FAILURES = ("unreachable_start", "unreachable_goal", "no_path", "timeout", "not_planned")


def table_pose(placement_pose: np.ndarray, yaw: float, spot=WORK_SPOT) -> np.ndarray:
    """World pose (4, 4) of an object in a placement (object to placement frame), turned by yaw (rad) at a spot."""
    c, s = np.cos(yaw), np.sin(yaw)
    turn = make_pose(np.array([[c, -s, 0], [s, c, 0], [0, 0, 1.0]]), (spot[0], spot[1], TABLE_TOP))
    return turn @ placement_pose


@dataclass(frozen=True)
class Task:
    """Move an object from its initial pose on the table to a goal pose, with one arm or both.

    Poses are world poses (4, 4) of the object frame; ``init_placement``/``goal_placement``
    index the object's placements (as ``regrasp info`` lists them) and the yaws are radians.
    """

    init_placement: int
    goal_placement: int
    init_yaw: float = 0.0
    goal_yaw: float = 0.0
    spot: tuple = WORK_SPOT
    yaw_origin: float = 0.0  # the intermediate poses' yaw bins start here (rad)


@dataclass(frozen=True)
class Step:
    """One primitive: 'pick', 'place', 'present' or 'receive', with its timed joint trajectory.

    ``trajectory`` (K, 6) is the arm's joints (rad) at ``times`` (K,) (s). ``grasp`` indexes
    the object's GraspSet; ``object_pose`` is the object's world pose where the step ends
    (for a pick: where it was taken from). ``placement`` is the placement index where a pick
    or a place happens on the table, ``handover`` the hand-over configuration of a present
    or a receive (-1 where there is none).
    """

    kind: str
    arm: str
    grasp: int
    trajectory: np.ndarray
    times: np.ndarray
    object_pose: np.ndarray
    jaw: float  # the jaw width (m) while the step holds the object
    placement: int = -1
    handover: int = -1
    yaw: float = 0.0
    event: int = 0  # waypoint where the hand closes (pick, receive: the last) or opens (place)
    # A receive's other arm: after the hand closes it opens, retreats and goes home on these joints.
    retreat: np.ndarray | None = None
    retreat_times: np.ndarray | None = None

    def describe(self) -> str:
        """The primitive as text, e.g. 'place(right, grasp 3, placement 1)'."""
        where = {"place": f", placement {self.placement}", "present": f", hand-over {self.handover}"}
        return f"{self.kind}({self.arm}, grasp {self.grasp}{where.get(self.kind, '')})"

    @property
    def duration(self) -> float:
        own = float(self.times[-1]) if len(self.times) else 0.0
        return own + (float(self.retreat_times[-1]) if self.retreat_times is not None and len(self.retreat_times) else 0.0)


@dataclass
class Plan:
    """A plan's steps, or the reason there is none; costs in seconds."""

    steps: list = field(default_factory=list)
    # None once a planner has found the steps; a plan nobody planned has not succeeded.
    failure: str | None = "not_planned"
    timing: dict = field(default_factory=dict)  # seconds per phase: ik, graph, search, motion
    researches: int = 0
    handovers_tried: int = 0  # hand-over configurations whose graph was searched
    # (hand-over configuration, master arm) tries not searched, by why: 'grasps' (no grasp the
    # master keeps from the start or the slave takes to the goal), 'hands' (every such pair
    # of grasps overlaps), 'arms' (the arms collide for every pair the hands allow).
    handovers_rejected: dict = field(default_factory=dict)

    @property
    def success(self) -> bool:
        return self.failure is None

    @property
    def execution_time(self) -> float:
        """Seconds to play the plan back at the joint speed limits."""
        return float(sum(s.duration for s in self.steps))

    @property
    def planning_time(self) -> float:
        return float(sum(self.timing.values()))

    def summary(self) -> dict:
        return {"success": self.success, "failure": self.failure,
                "steps": [s.describe() for s in self.steps],
                "planning_time_s": {k: round(v, 4) for k, v in self.timing.items()},
                "researches": self.researches, "handovers_tried": self.handovers_tried,
                "handovers_rejected": dict(self.handovers_rejected), "execution_time_s": round(self.execution_time, 3)}
