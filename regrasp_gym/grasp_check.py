"""Grasps tried in pybullet with a free gripper: approach, close by force, lift and hold.

For each sampled grasp the object lies on the table in one of its placements; the open hand
comes down its approach from the pre-grasp to the grasp (every 5 mm checked for contacts
with the table and the object), closes under the grip force, lifts the object 0.10 m in
half a second and holds it for a second, held by friction alone (``World.enable_friction_grasps``).
A grasp holds when both pads touch the object after closing and the object ends lifted
and within SLIP_DISTANCE and SLIP_ANGLE of where the grasp held it.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from planners.regrasp import RegraspParams
from planners.tasks import WORK_SPOT, table_pose
from planners.transforms import invert_pose, make_pose, rotation_angle

from .playback import CLOSE_STEPS, SLIP_ANGLE, SLIP_DISTANCE
from .world import GRIP_FORCE, World

CAUSES = ("held", "touches_table", "touches_object", "pads_miss", "slipped", "fell")
LIFT = 0.10  # m
APPROACH = RegraspParams().approach  # m, the planners' pre-grasp distance


@dataclass(frozen=True)
class GraspTrials:
    """Outcomes of grasps tried in pybullet, as arrays over trials."""

    placement: np.ndarray  # (T,) placement index
    grasp: np.ndarray  # (T,) grasp index
    cause: np.ndarray  # (T,) one of CAUSES
    slip: np.ndarray  # (T,) the object's displacement in the hand after the hold (m)
    turn: np.ndarray  # (T,) and its turn (rad)

    @property
    def held(self) -> np.ndarray:
        return self.cause == "held"

    def counts(self) -> dict[str, int]:
        """How many trials ended each way."""
        return {c: int(np.sum(self.cause == c)) for c in CAUSES}


def sample_grasps(prepared, n: int, rng: np.random.Generator, max_placements: int = 4) -> list[tuple[int, int]]:
    """n (placement, grasp) pairs drawn evenly over the most stable placements' usable grasps."""
    pool = [(k, int(i)) for k in range(min(max_placements, len(prepared.placements)))
            for i in prepared.placements.grasps[k]]
    if not pool:
        return []
    pick = rng.choice(len(pool), size=min(n, len(pool)), replace=False)
    return [pool[i] for i in np.sort(pick)]


def try_grasps(prepared, trials: list[tuple[int, int]], rng: np.random.Generator, friction: float = 0.5,
               grip_force: float = GRIP_FORCE, mass: float = 0.1, progress=None) -> GraspTrials:
    """Approach, close, lift and hold each (placement, grasp) at a random yaw at the work spot (see the module doc)."""
    obj, g = prepared.object, prepared.grasps
    causes, slips, turns = [], [], []
    with World(robot=False) as w:
        for k, i in trials:
            T = table_pose(prepared.placements.poses[k], float(rng.uniform(-np.pi, np.pi)), WORK_SPOT)
            w.load_object("object", obj.mesh, T, pieces=obj.pieces, mass=mass)
            grasp = T @ g.poses[i]
            pre = grasp @ make_pose(None, (-APPROACH, 0.0, 0.0))
            w.load_gripper("gripper", pre, float(g.opening[i]))
            w.enable_friction_grasps("object", friction)
            cause, slip, turn = _trial(w, g, i, pre, grasp, grip_force)
            causes.append(cause)
            slips.append(slip)
            turns.append(turn)
            w.remove("gripper")
            w.remove("object")
            if progress is not None:
                progress()
    k, i = (np.array(v, dtype=int) for v in zip(*trials)) if trials else (np.zeros(0, int), np.zeros(0, int))
    return GraspTrials(k, i, np.array(causes, dtype=object), np.array(slips), np.array(turns))


def _trial(w: World, g, i: int, pre: np.ndarray, grasp: np.ndarray, grip_force: float) -> tuple[str, float, float]:
    steps = max(2, int(np.ceil(APPROACH / 0.005)) + 1)
    for t in np.linspace(0.0, 1.0, steps):
        at = grasp.copy()
        at[:3, 3] = (1 - t) * pre[:3, 3] + t * grasp[:3, 3]
        w.set_gripper("gripper", at, float(g.opening[i]))
        touched = {c.body_b for c in w.contacts("gripper")} & {"table", "object"}
        if "table" in touched:
            return "touches_table", np.nan, np.nan
        if "object" in touched:
            return "touches_object", np.nan, np.nan
    start = w.pose("object")
    w.forget_contacts("object")
    w.grip("right", grip_force, body="gripper", width=float(g.jaw[i]))
    w.step(CLOSE_STEPS)
    hand = w.gripper("right", "gripper")
    if not set(hand.pads) <= {c.link_a for c in w.contacts("gripper", "object", max_distance=1e-3)}:
        return "pads_miss", np.nan, np.nan
    held = invert_pose(w.link_pose(hand.tcp, "gripper")) @ w.pose("object")
    lift_steps = 120  # 0.2 m/s
    for t in np.arange(1, lift_steps + 1) / lift_steps:
        up = grasp.copy()
        up[2, 3] += LIFT * t
        w.move_gripper("gripper", up)
        w.step(1)
    w.step(240)
    now = invert_pose(w.link_pose(hand.tcp, "gripper")) @ w.pose("object")
    slip = float(np.linalg.norm(now[:3, 3] - held[:3, 3]))
    turn = float(rotation_angle(now[:3, :3], held[:3, :3]))
    if w.pose("object")[2, 3] - start[2, 3] < 0.5 * LIFT:
        return "fell", slip, turn
    if slip > SLIP_DISTANCE or turn > SLIP_ANGLE:
        return "slipped", slip, turn
    return "held", slip, turn
