"""The motion primitives: pick, place, present and receive, as functions over a scene and a robot state.

Each takes the planning scene, the robot's state and a site (where the object is or goes,
with the grasps' joints solved there), and returns a ``Motion`` (the timed step and the
robot's next state) or a ``Failure`` (why it cannot be done: 'ik' when the straight
approach leaves the arm's reach, 'collision', or 'motion' when RRT-connect finds no path).
The state passed in is never changed. Free motions are RRT-connect paths of one arm with
the rest of the robot still; approaches, retreats, lifts and lowerings follow straight
lines of the TCP.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from .description import ARMS
from .graph import Site
from .motion import ARM_MARGIN, ArmChecker, MotionParams, rrt_connect, time_path
from .scene import PlanningScene
from .tasks import Step


TRANSITS = ("rrt", "jump")


@dataclass(frozen=True)
class PrimitiveParams:
    """The free hand's clearance (m) on straight approaches and retreats, the motion planner's budget, and
    how free motions are made.

    ``transit`` 'rrt' plans every free motion with RRT-connect; 'jump' (abstract execution, for
    learning at speed) checks only its two ends for collision and takes the straight joint-space
    line between them, unchecked. Straight Cartesian segments are planned and checked either way.
    """

    free_margin: float = 0.0015
    # Successful queries here mostly take under 40 iterations; the work is bounded by iterations alone, since a
    # wall-clock limit would make results depend on the machine's load (a query near the cap, under load).
    motion: MotionParams = field(default_factory=lambda: MotionParams(time_limit=math.inf, max_iterations=400))
    transit: str = "rrt"

    def __post_init__(self):
        if self.transit not in TRANSITS:
            raise ValueError(f"transit must be one of {TRANSITS}, got {self.transit!r}")


@dataclass
class RobotState:
    """The robot during realisation: full joints (J,) rad, jaw widths (2,) m, which arm holds the object."""

    q: np.ndarray
    jaw: np.ndarray
    holder: str | None = None

    def copy(self) -> RobotState:
        return RobotState(self.q.copy(), self.jaw.copy(), self.holder)

    def with_jaw(self, arm: str, width: float) -> np.ndarray:
        """Both jaw widths (2,) with an arm's set to ``width``."""
        jaw = self.jaw.copy()
        jaw[ARMS.index(arm)] = width
        return jaw

    def moved(self, columns: np.ndarray, q, arm: str, width: float, holder) -> RobotState:
        """The state with an arm's joints (at ``columns``) at q, its jaw at ``width`` and the given holder."""
        out = RobotState(self.q.copy(), self.with_jaw(arm, width), holder)
        out.q[columns] = q
        return out


@dataclass(frozen=True)
class Motion:
    """A primitive that can be done: its step, and the robot's state after it."""

    step: Step
    state: RobotState


@dataclass(frozen=True)
class Failure:
    """A primitive that cannot be done, and why: 'ik', 'collision' or 'motion'."""

    reason: str


def pick(scene: PlanningScene, state: RobotState, arm: str, site: Site, grasp: int, rng: np.random.Generator,
         params: PrimitiveParams) -> Motion | Failure:
    """From the arm's joints to the pre-grasp, down the approach, close, and up the lift with the object."""
    i = site.slot(arm, grasp)
    width = scene.jaw(grasp)
    scene.put_object(site.T)
    reach = _go_to_grasp(scene, state, arm, site, i, state.with_jaw(arm, scene.opening(grasp)), rng, params)
    if isinstance(reach, Failure):
        return reach
    with scene.holding(arm, grasp):
        lift = _straight(scene, state, arm, site.q_grasp[arm][i], site.q_lift[arm][i], state.with_jaw(arm, width),
                         params, skip_start=True)
    if isinstance(lift, Failure):
        return lift
    traj = np.concatenate([reach, lift[1:]])
    after = state.moved(scene.robot.columns(arm), traj[-1], arm, width, holder=arm)
    return Motion(_step(scene, "pick", arm, grasp, traj, site, len(reach) - 1), after)


def place(scene: PlanningScene, state: RobotState, arm: str, site: Site, grasp: int, rng: np.random.Generator,
          params: PrimitiveParams, home: bool = False) -> Motion | Failure:
    """Carry the object from the arm's joints to the lift pose over a tabletop site, down, open, and back
    (and on home, if asked: out of the other hand's way)."""
    i = site.slot(arm, grasp)
    held = state.with_jaw(arm, scene.jaw(grasp))
    with scene.holding(arm, grasp):
        carry = _rrt(scene, state, arm, site.q_lift[arm][i], held, rng, params)
        if isinstance(carry, Failure):
            return carry
        lower = _straight(scene, state, arm, site.q_lift[arm][i], site.q_grasp[arm][i], held, params, skip_end=True)
    if isinstance(lower, Failure):
        return lower
    scene.put_object(site.T)
    retreat = _straight(scene, state, arm, site.q_grasp[arm][i], site.q_pre[arm][i],
                        state.with_jaw(arm, scene.opening(grasp)), params)
    if isinstance(retreat, Failure):
        return retreat
    traj = np.concatenate([carry, lower[1:], retreat[1:]])
    columns = scene.robot.columns(arm)
    after = state.moved(columns, traj[-1], arm, scene.opening(grasp), holder=None)
    if home:
        away = _rrt(scene, after, arm, scene.robot.description.arm(arm).home, after.jaw, rng, params)
        if isinstance(away, Failure):
            return away
        after.q[columns] = away[-1]
        traj = np.concatenate([traj, away[1:]])
    return Motion(_step(scene, "place", arm, grasp, traj, site, len(carry) + len(lower) - 2), after)


def present(scene: PlanningScene, state: RobotState, arm: str, site: Site, grasp: int, rng: np.random.Generator,
            params: PrimitiveParams) -> Motion | Failure:
    """Carry the object from the arm's joints to a hand-over configuration."""
    i = site.slot(arm, grasp)
    width = scene.jaw(grasp)
    with scene.holding(arm, grasp):
        carry = _rrt(scene, state, arm, site.q_grasp[arm][i], state.with_jaw(arm, width), rng, params)
    if isinstance(carry, Failure):
        return carry
    after = state.moved(scene.robot.columns(arm), carry[-1], arm, width, holder=arm)
    return Motion(_step(scene, "present", arm, grasp, carry, site, len(carry) - 1), after)


def receive(scene: PlanningScene, state: RobotState, arm: str, given: int, site: Site, grasp: int,
            rng: np.random.Generator, params: PrimitiveParams) -> Motion | Failure:
    """The free arm takes the object at a hand-over from the holder's grasp ``given``; the holder opens,
    backs off and goes home.

    The free hand moves to its pre-grasp and straight in while the other holds still;
    then the giving hand opens, backs off along its approach axis and goes home.
    """
    giver = state.holder
    i, j = site.slot(arm, grasp), site.slot(giver, given)
    with scene.holding(giver, given):
        traj = _go_to_grasp(scene, state, arm, site, i, state.with_jaw(arm, scene.opening(grasp)), rng, params)
    if isinstance(traj, Failure):
        return traj
    after = state.moved(scene.robot.columns(arm), traj[-1], arm, scene.jaw(grasp), holder=arm)
    after.jaw[ARMS.index(giver)] = scene.opening(given)
    columns = scene.robot.columns(giver)
    with scene.holding(arm, grasp):
        back = _straight(scene, after, giver, site.q_grasp[giver][j], site.q_pre[giver][j], after.jaw, params)
        if isinstance(back, Failure):
            return back
        after.q[columns] = back[-1]
        home = _rrt(scene, after, giver, scene.robot.description.arm(giver).home, after.jaw, rng, params)
    if isinstance(home, Failure):
        return home
    retreat = np.concatenate([back, home[1:]])
    after.q[columns] = retreat[-1]
    step = _step(scene, "receive", arm, grasp, traj, site, len(traj) - 1)
    step = Step(**{**step.__dict__, "retreat": retreat,
                   "retreat_times": time_path(retreat, scene.kin[giver].velocity_limit)})
    return Motion(step, after)


# -- checks at the fixed ends, in batches ------------------------------------------------------
def pick_clear(scene: PlanningScene, state: RobotState, arm: str, site: Site, grasps,
               params: PrimitiveParams) -> np.ndarray:
    """(n,) whether picks of ``grasps`` (of the arm's at a tabletop site) pass the collision checks of their
    fixed configurations, in one batch: the pre-grasp where the free motion ends (``ARM_MARGIN``, as
    ``ArmChecker`` keeps) and the grasp where the straight approach ends (``free_margin``), with the hand
    open, the object resting at the site and the rest of the robot as in ``state``.

    These are checks ``pick`` itself makes, so a grasp that fails one fails the pick whatever
    the motion planner does; one that passes can still fail between them. (The site's reach
    keeps other clearances and leaves the object out, so that the same site serves the place.)
    """
    scene.put_object(site.T)
    return _approach_clear(scene, state, arm, site, grasps, params)


def receive_clear(scene: PlanningScene, state: RobotState, arm: str, site: Site, grasps, given: int,
                  params: PrimitiveParams) -> np.ndarray:
    """(n,) whether the free ``arm`` taking the object with ``grasps`` at a hand-over site, from the other hand
    holding it with ``given``, passes the checks ``receive`` makes at its pre-grasp (``ARM_MARGIN``) and at
    the end of its approach (``free_margin``), the object in the other hand; as ``pick_clear`` does."""
    with scene.holding(state.holder, given):
        return _approach_clear(scene, state, arm, site, grasps, params)


def backoff_reachable(scene: PlanningScene, arm: str, site: Site, grasp: int) -> bool:
    """Whether the hand holding ``grasp`` at a hand-over site can back off along its approach axis once the
    other hand has the object (``receive``'s straight line from its grasp to its pre-grasp stays in the
    arm's reach): if not, no receive there can be done, whichever grasp the other hand takes."""
    i = _rows(site, arm, [grasp])[0]
    return not isinstance(_line(scene, arm, site.q_grasp[arm][i], site.q_pre[arm][i]), Failure)


def present_clear(scene: PlanningScene, state: RobotState, arm: str, q, grasp: int) -> np.ndarray:
    """(n,) whether the arm holding ``grasp`` can end a carry at hand-over configurations ``q`` (n, 6), rad:
    the check ``present`` makes where its free motion ends (``ARM_MARGIN``, the object in the hand, the rest
    of the robot as in ``state``)."""
    q = np.asarray(q, dtype=float).reshape(-1, 6)
    if not len(q):
        return np.zeros(0, bool)
    with scene.holding(arm, grasp):
        return ~scene.collides(scene.robot.full(arm, q, state.q), state.with_jaw(arm, scene.jaw(grasp)),
                               margin=ARM_MARGIN, moving=arm)


def place_clear(scene: PlanningScene, state: RobotState, arm: str, sites: list[Site], grasp: int,
                params: PrimitiveParams) -> np.ndarray:
    """(n,) whether places of the held ``grasp`` at tabletop ``sites`` (each of which the arm reaches with it)
    pass collision checks of their fixed configurations, in one batch: the lift where the carry ends
    (``ARM_MARGIN``, the object in the hand) and the grasp where the retreat starts
    (``free_margin``, the hand open; checked against the table and the robot only, since the object's
    pose differs per site), the rest of the robot as in ``state``.

    As with ``pick_clear``, a site that fails fails the place whatever the motion planner does.
    """
    if not sites:
        return np.zeros(0, bool)
    rows = [_rows(s, arm, [grasp])[0] for s in sites]
    down = np.stack([s.q_grasp[arm][r] for s, r in zip(sites, rows)])
    clear = present_clear(scene, state, arm, np.stack([s.q_lift[arm][r] for s, r in zip(sites, rows)]), grasp)
    clear &= ~scene.collides(scene.robot.full(arm, down, state.q), state.with_jaw(arm, scene.opening(grasp)),
                             obstacles=False, margin=params.free_margin, moving=arm)
    return clear


def _approach_clear(scene: PlanningScene, state: RobotState, arm: str, site: Site, grasps,
                    params: PrimitiveParams) -> np.ndarray:
    """The free hand, open, at the pre-grasps (``ARM_MARGIN``) and the grasps (``free_margin``) of ``grasps``
    at a site, against the scene as it is: (n,) clear of both."""
    rows = _rows(site, arm, grasps)
    jaw = np.tile(state.jaw, (len(rows), 1))
    jaw[:, ARMS.index(arm)] = scene.prepared.grasps.opening[np.asarray(grasps, dtype=int)]
    clear = np.ones(len(rows), bool)
    for q, margin in ((site.q_pre[arm], ARM_MARGIN), (site.q_grasp[arm], params.free_margin)):
        if len(rows):
            clear &= ~scene.collides(scene.robot.full(arm, q[rows], state.q), jaw, margin=margin, moving=arm)
    return clear


def _rows(site: Site, arm: str, grasps) -> np.ndarray:
    """The rows of an arm's grasps in a site's arrays (each must be one the arm reaches there)."""
    have = site.grasps[arm]
    order = np.argsort(have, kind="stable")
    grasps = np.asarray(grasps, dtype=int)
    pos = np.searchsorted(have[order], grasps)
    rows = order[np.minimum(pos, len(have) - 1)] if len(have) else np.zeros(len(grasps), int)
    if len(grasps) and (not len(have) or (have[rows] != grasps).any()):
        raise ValueError(f"the {arm} arm does not reach every one of grasps {grasps.tolist()} at this site")
    return rows


# -- motions -----------------------------------------------------------------------------------
def _rrt(scene: PlanningScene, state: RobotState, arm: str, goal, jaw, rng, params: PrimitiveParams):
    """A free joint path of one arm from where it is to goal (the rest of the robot still), or a Failure."""
    kin = scene.kin[arm]
    checker = ArmChecker(scene.model, arm, state.q, jaw)
    if params.transit == "jump":
        # The ends as RRT-connect checks them (same margin, same failure reason); the line between, unchecked.
        ends = np.stack([state.q[scene.robot.columns(arm)], np.asarray(goal, dtype=float)])
        return ends if checker(ends).all() else Failure("collision")
    res = rrt_connect(state.q[scene.robot.columns(arm)], goal, checker, kin.lower, kin.upper, rng, params.motion)
    if not res.success:
        return Failure("collision" if res.reason.endswith("in_collision") else "motion")
    return res.path


def _go_to_grasp(scene: PlanningScene, state: RobotState, arm: str, site: Site, i: int, jaw, rng, params: PrimitiveParams):
    """The free arm from where it is to the pre-grasp of slot i, then straight in to the grasp; or a Failure."""
    transit = _rrt(scene, state, arm, site.q_pre[arm][i], jaw, rng, params)
    if isinstance(transit, Failure):
        return transit
    approach = _straight(scene, state, arm, site.q_pre[arm][i], site.q_grasp[arm][i], jaw, params)
    return approach if isinstance(approach, Failure) else np.concatenate([transit, approach[1:]])


def _straight(scene: PlanningScene, state: RobotState, arm: str, q_from, q_to, jaw, params: PrimitiveParams,
              skip_start: bool = False, skip_end: bool = False):
    """An arm's joint path from q_from to q_to whose TCP follows the straight line, collision-checked; or a Failure.

    IK at points a centimetre apart on the line, each seeded on the joint-space line,
    keeps the TCP on it; the rest of the robot stays at ``state.q``. The skipped end is
    where the held object still rests on the table. Free-hand segments keep
    ``free_margin`` from everything.
    """
    path = _line(scene, arm, q_from, q_to)
    if isinstance(path, Failure):
        return path
    check = path[int(skip_start): len(path) - int(skip_end)]
    margin = 0.0 if (skip_start or skip_end) else params.free_margin
    if scene.collides(scene.robot.full(arm, check, state.q), jaw, margin=margin, moving=arm).any():
        return Failure("collision")
    return path


def _line(scene: PlanningScene, arm: str, q_from, q_to):
    """The joint path (K, 6) of ``_straight`` before any collision check, or Failure('ik'): IK at points a
    centimetre apart on the TCP's line (seeded alike every time, so the answer is a function of the ends,
    and the scene keeps it)."""
    q_from, q_to = np.asarray(q_from, dtype=float), np.asarray(q_to, dtype=float)
    key = ("line", arm, q_from.tobytes(), q_to.tobytes())
    return scene.remember(key, lambda: _solve_line(scene, arm, q_from, q_to))


def _solve_line(scene: PlanningScene, arm: str, q_from: np.ndarray, q_to: np.ndarray):
    kin = scene.kin[arm]
    a, b = kin.fk(q_from), kin.fk(q_to)
    n = max(2, int(np.ceil(np.linalg.norm(b[:3, 3] - a[:3, 3]) / 0.01)) + 1)
    t = np.linspace(0.0, 1.0, n)
    targets = np.repeat(b[None], n, axis=0)
    targets[:, :3, 3] = a[:3, 3] + t[:, None] * (b[:3, 3] - a[:3, 3])
    seeds = q_from + t[:, None] * (q_to - q_from)
    ik = kin.ik(targets, np.random.default_rng(0), q0=seeds, seeds_per_round=(1,))
    if not ik.success[1:-1].all() or np.abs(np.diff(ik.q, axis=0)).max() > 0.2:
        return Failure("ik")
    path = np.concatenate([[q_from], ik.q[1:-1], [q_to]])
    path.flags.writeable = False  # kept and shared by the scene
    return path


def _step(scene: PlanningScene, kind: str, arm: str, grasp: int, traj: np.ndarray, site: Site, event: int) -> Step:
    return Step(kind, arm, int(grasp), traj, time_path(traj, scene.kin[arm].velocity_limit), site.T,
                scene.jaw(grasp), site.placement, site.handover, site.yaw, event)
