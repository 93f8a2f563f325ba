"""The planner protocol, and the planners by name.

Every planner plans a ``Task`` with a random generator and returns a ``Plan`` (its steps,
or why there are none). ``make_planner`` builds one by name for a prepared object; the
command line, the experiment, the experts and the environments all choose planners
through it.
"""

from __future__ import annotations

from typing import Protocol, runtime_checkable

import numpy as np

from .dual import DualArmPlanner, MixedPlanner
from .handover import HandoverParams, HandoverSet
from .kinematics import RobotModel
from .prepare import PreparedObject
from .regrasp import RegraspParams, SingleArmPlanner
from .tasks import Plan, Task

PLANNERS = ("single", "dual", "mixed")


@runtime_checkable
class Planner(Protocol):
    """What a planner does: a plan for a task (placements and yaws at a spot), drawing on ``rng``."""

    def plan(self, task: Task, rng: np.random.Generator) -> Plan: ...


def make_planner(name: str, prepared: PreparedObject | str, *, arm: str = "right", robot: RobotModel | None = None,
                 params: RegraspParams | None = None, handover_params: HandoverParams | None = None,
                 handovers: HandoverSet | None = None) -> Planner:
    """A planner by name: 'single' (one arm, ``arm``, paper V-A), 'dual' (hand-overs, V-B) or 'mixed' (both),
    for a prepared object or anything ``prepare_object`` takes (a built-in name, a mesh path, a trimesh).

    The dual and mixed planners take the object's hand-over set ``handovers`` if given
    (several planners may share one), else compute or load it with ``handover_params``.
    """
    if name == "single":
        return SingleArmPlanner(prepared, arm=arm, robot=robot, params=params)
    if name in ("dual", "mixed"):
        kind = DualArmPlanner if name == "dual" else MixedPlanner
        return kind(prepared, robot=robot, params=params, handover_params=handover_params, handovers=handovers)
    raise ValueError(f"planner must be one of {PLANNERS}, got {name!r}")
