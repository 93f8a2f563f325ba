"""Playing a Plan back in pybullet, and reporting what happened.

Kinematic playback: the arms follow each step's waypoints (densified so that no joint
moves more than ``resolution`` between two); while the hand holds the object, the object
is attached rigidly to the TCP; on each release physics runs until the object settles.
Physics playback drives the joints by position control instead, and holds the object by a
fixed constraint (``grasp="fixed"``) or by friction alone (``grasp="friction"``: the
fingers close under a force limit, and an object that slips from the hand is dropped).
Every waypoint is checked for contacts that should not happen: robot against table,
robot against robot, and robot against object other than the holding gripper.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from planners.description import ARMS
from planners.motion import interpolate
from planners.tasks import Plan
from planners.transforms import invert_pose, rotation_angle

from .world import CONTACT_TOLERANCE, GRIP_FORCE, Contact, World

GRASPS = ("fixed", "friction")
# An object held by friction has slipped when it is this far from where the grasp holds it
# (m, rad): more than the goal's tolerance, so that a slip always spoils the task.
SLIP_DISTANCE = 0.01
SLIP_ANGLE = np.radians(10.0)
CLOSE_STEPS = 72  # physics steps (0.3 s) for the fingers to close on the object and settle
# Waypoints are checked for contacts every 0.04 rad of joint motion: the planner's own check
# already keeps every point of the robot 5 mm clear between its waypoints. One resolution
# for every judge: the environments, `regrasp plan --validate` and `regrasp compare`.
RESOLUTION = 0.04
# How far (m) a settle looks for the robot near the object: a settle moves an object by micrometres,
# and one that moved it farther than the robot's nearest link settles beside the robot.
APART_SEARCH = 0.05


@dataclass
class PlaybackReport:
    """The object's final pose, its error from the goal (m, rad), and every unintended contact."""

    final_pose: np.ndarray
    position_error: float
    rotation_error: float
    contacts: list = field(default_factory=list)  # (step index, waypoint index, Contact)
    dropped: bool = False  # the object slipped from a friction grasp

    def at_goal(self, position_tolerance: float = 0.01, rotation_tolerance: float = np.radians(3)) -> bool:
        return (not self.dropped and self.position_error <= position_tolerance
                and self.rotation_error <= rotation_tolerance)

    @property
    def clean(self) -> bool:
        return not self.contacts

    @property
    def failure(self) -> str:
        """The judge's verdict: '' (at the goal, no unintended contact), 'playback_contact' or 'playback_off_goal'."""
        if not self.clean:
            return "playback_contact"
        return "" if self.at_goal() else "playback_off_goal"


class Player:
    """Plays steps on a world's robot one at a time, keeping the joints and which hand holds the object.

    A pick closes the hand at its event waypoint and a place opens it there; a present
    carries the held object; a receive closes the free hand at its last waypoint, then the
    giving hand opens and follows the step's retreat. A free hand opens to the opening of
    the grasp it goes for, as planned. Waypoints are densified so that
    no joint moves more than ``resolution`` (rad) between two; every one is checked for
    contacts that should not happen. With ``grasp="friction"`` (physics only) a hand
    closes with ``grip_force`` (N), its pads grip with Coulomb ``friction``, and ``dropped``
    tells whether the object has slipped.

    ``settle_world``, if given, is a world without the robot (``World(robot=False)``) holding the
    same object under the same name, where the object settles whenever the robot cannot touch
    it meanwhile (see ``settle``), without every link of the robot stepped beside it. At
    ``reset`` the arms are home, far from the object, and Bullet solves bodies without
    contact points between them apart, so the object comes to rest at the same pose to the bit
    (``tests/test_world.py``). A place leaves the open fingers millimetres from the object,
    near enough for Bullet to keep contact points between them that push nothing but join the
    robot's joint motors in one solve, whose tolerance then ends it elsewhere: there the settled
    pose differs within that tolerance (``tests/test_world.py`` bounds it). In physics playback
    only ``reset`` settles apart: the object goes on from its place settles' velocities and
    contacts.
    """

    def __init__(self, world: World, grasps, object_name: str, resolution: float = RESOLUTION, settle_steps: int = 240,
                 physics: bool = False, speed: float = 0.5, grasp: str = "fixed", grip_force: float = GRIP_FORCE,
                 friction: float = 0.5, settle: bool = True, settle_world: World | None = None):
        if grasp not in GRASPS:
            raise ValueError(f"grasp must be one of {GRASPS}, got {grasp!r}")
        if grasp == "friction" and not physics:
            raise ValueError("friction grasps need physics playback (physics=True)")
        self.world, self.grasps, self.object_name = world, grasps, object_name
        self.settle_world = settle_world
        self.resolution, self.settle_steps = resolution, settle_steps
        # Physics: position-controlled joints stepping the simulation at ``speed`` rad/s, the held
        # object on a fixed constraint or in a friction grip; otherwise joints and the held
        # object are set directly.
        self.physics, self.speed, self.grasp, self.grip_force = physics, speed, grasp, grip_force
        self.friction = friction
        self._friction_grasps()
        self.on_waypoint = None  # called after every waypoint (to record frames, say); ``clock`` says when
        self.apart_settles = 0  # settles made in ``settle_world`` so far
        self.clock = 0.0  # robot time (s) played since reset, at the planned joint speeds
        self.reset(settle)  # a caller that resets (and settles) again at once can save the first settle

    def use_object(self, grasps) -> None:
        """Play a new object, loaded into the world under the same name, with its grasps (call ``reset`` next)."""
        self.grasps = grasps
        self._friction_grasps()

    def _friction_grasps(self) -> None:
        """Friction grasps' settings for the object, in every world it settles in (its friction, the solver's
        iterations), so that it settles alike in both."""
        if self.grasp == "friction":
            for world in (self.world, self.settle_world):
                if world is not None:
                    world.enable_friction_grasps(self.object_name, self.friction)

    def reset(self, settle: bool = True, pose: np.ndarray | None = None) -> None:
        """Both arms home with open hands, nothing held; the object, put at ``pose`` (4, 4), world frame, if
        given, settles where it is (see ``settle``; in ``settle_world`` when the robot is clear of it, in
        physics playback too; unless not ``settle``: it stays exactly where it was put)."""
        if pose is not None:
            self.world.set_pose(self.object_name, pose)
        self.q = self.world.robot.home
        self.jaw = np.array([self.world.gripper(a).stroke for a in ARMS])
        self.gripping: set[str] = set()
        self.dropped = False
        self.clock = 0.0
        self._hold(None, -1)
        self.world.set_joint_positions(self.q, jaw=self.jaw)
        if self.physics:
            self.world.drive(self.q, self.jaw, steps=0)
        if settle:
            self._settle_object(apart=True, start=pose)

    def get_state(self) -> dict:
        """What the player keeps between steps: joints (rad), jaws (m), who holds the object with which grasp."""
        return {"q": self.q.copy(), "jaw": self.jaw.copy(), "holder": self.holder, "held_grasp": int(self.held_grasp),
                "dropped": bool(self.dropped)}

    def set_state(self, state: dict) -> None:
        """Put the robot where ``state`` says and hold the object as it says (the object's pose set first)."""
        self.q, self.jaw = np.array(state["q"], dtype=float), np.array(state["jaw"], dtype=float)
        self.dropped, self.gripping = bool(state["dropped"]), set()
        self.world.set_joint_positions(self.q, jaw=self.jaw)
        self._hold(state["holder"], int(state["held_grasp"]))
        if self.physics:
            self.world.drive(self.q, self._targets(), steps=0)

    def _targets(self) -> np.ndarray:
        """Jaw targets (2,) for driving: NaN for a hand that grips by force."""
        return np.array([np.nan if a in self.gripping else w for a, w in zip(ARMS, self.jaw)])

    def _jaw(self, arm: str, width: float) -> None:
        self.jaw[ARMS.index(arm)] = width
        self.gripping.discard(arm)
        if not self.physics:
            self.world.set_jaw(arm, width)
        else:
            self.world.drive(self.q, self._targets(), steps=24)

    def _hold(self, arm: str | None, grasp: int) -> None:
        """The object is held by ``arm`` at a grasp from now on (None: by no hand)."""
        if not self.physics:
            for a in ARMS:  # a hand that does not hold the object collides with it (see _move)
                if a != arm:
                    self.world.set_collision("robot", self.world.gripper(a).links, self.object_name, True)
        self.holder, self.held_grasp = arm, grasp
        if not self.physics:
            return
        if self.grasp == "fixed":
            if arm is None:
                self.world.detach(self.object_name)
            else:
                self.world.attach(self.object_name, self.world.robot.tcp_link(arm), invert_pose(self.grasps.poses[grasp]))
        elif arm is not None:
            self.gripping.add(arm)
            self.world.grip(arm, self.grip_force, width=float(self.grasps.jaw[grasp]))
            self.world.drive(self.q, self._targets(), steps=CLOSE_STEPS)

    def _close(self, arm: str, width: float, grasp: int) -> None:
        """Close a hand on the object at a grasp of jaw width (m), and hold it."""
        if self.grasp == "friction":
            self.jaw[ARMS.index(arm)] = width
        else:
            self._jaw(arm, width)
        self._hold(arm, grasp)

    def settle(self) -> None:
        """Physics until the released object has settled: at rest (1 mm/s, 0.01 rad/s), or settle_steps.

        In kinematic playback with a ``settle_world`` the object settles there, apart from the
        robot, if the robot cannot have touched it meanwhile: no point of the object got as far
        from where it began as the robot's nearest link was from it then. Otherwise it settles
        beside the robot, which stays awake meanwhile, though nothing drives it in kinematic
        playback: Bullet finds no contacts between two sleeping links, and a robot put to sleep
        to save the steps' cost went on through itself unseen afterwards (``tests/test_world.py``).
        """
        self._settle_object(apart=not self.physics)

    def _settle_object(self, apart: bool, start: np.ndarray | None = None) -> None:
        if apart and self.settle_world is not None and self._settle_apart(start):
            return
        self._settle(self.world)
        if not self.physics:
            # Only its joint motors hold a kinematic robot meanwhile, and it sags (by milliradians over a
            # plan's settles): put it back where the playback has it.
            self.world.set_joint_positions(self.q, jaw=self.jaw)

    def _settle_apart(self, start: np.ndarray | None = None) -> bool:
        """Settle the object in ``settle_world`` from its pose here (or ``start``, the pose (4, 4) it was put
        at, to the bit) and put it into this world at rest, its old contact points dropped, if nothing but
        the table can have touched it meanwhile; whether it did (if not, this world is as it was)."""
        name, apart = self.object_name, self.settle_world
        others = [b for b in self.world.bodies if b not in (name, "table")]
        gap = min((self.world.distance(b, name, APART_SEARCH) for b in others), default=APART_SEARCH)
        if gap <= 0.0:
            return False
        apart.set_pose(name, self.world.pose(name) if start is None else start)
        if self._settle(apart, track=True) >= gap:
            return False
        self.world.set_pose(name, apart.pose(name))
        self.world.forget_contacts(name)
        self.apart_settles += 1
        return True

    def _settle(self, world: World, track: bool = False) -> float:
        """Step ``world`` until the object has settled (see ``settle``). With ``track``, also how far (m) a
        point of the object got from where it began, at most (the sum of each dozen steps' most); else 0."""
        name = self.object_name
        world.forget_contacts(name)
        reach = 0.0
        for done in range(0, self.settle_steps, 12):
            reach += world.step(min(12, self.settle_steps - done), track=name if track else None)
            v, w = world.velocity(name)
            if done >= 12 and np.linalg.norm(v) < 1e-3 and np.linalg.norm(w) < 1e-2:
                break
        return reach

    def execute(self, step, k: int = 0) -> list:
        """Play one step; the unintended contacts as (k, waypoint index, Contact). A step after a
        drop does nothing."""
        found = []
        if self.dropped:
            return found
        start = self.clock
        if step.kind in ("pick", "receive"):
            self._jaw(step.arm, float(self.grasps.opening[step.grasp]))
        for i in range(len(step.trajectory) - 1):
            if i == step.event and step.kind == "pick":
                self._close(step.arm, step.jaw, step.grasp)
            elif i == step.event and step.kind == "place":
                self._hold(None, -1)
                self._jaw(step.arm, float(self.grasps.opening[step.grasp]))
                self.settle()
            found += self._move(k, i, step.arm, step.trajectory[i], step.trajectory[i + 1],
                                start + step.times[i], start + step.times[i + 1])
            if self.dropped:
                return found
        if step.kind == "receive":
            giver, given = self.holder, self.held_grasp
            self._close(step.arm, step.jaw, step.grasp)
            self._jaw(giver, float(self.grasps.opening[given]))
            start += step.times[-1]
            for i in range(len(step.retreat) - 1):
                found += self._move(k, len(step.trajectory) + i, giver, step.retreat[i], step.retreat[i + 1],
                                    start + step.retreat_times[i], start + step.retreat_times[i + 1])
                if self.dropped:
                    return found
        return found

    def jump(self, step, q: np.ndarray, jaw: np.ndarray) -> None:
        """Put the world where a step ends without playing it (abstract execution): the robot at joints q
        (J,) rad and jaws (2,) m, the object in the hand that holds it after the step, or where a place
        leaves it on the table (no settling). The clock moves on by the step's duration."""
        holder = None if step.kind == "place" else step.arm
        self.q, self.jaw, self.gripping = np.array(q, dtype=float), np.array(jaw, dtype=float), set()
        self.world.set_joint_positions(self.q, jaw=self.jaw)
        self._hold(holder, step.grasp if holder is not None else -1)
        pose = step.object_pose if holder is None else (self.world.tcp_pose(holder)
                                                        @ invert_pose(self.grasps.poses[step.grasp]))
        self.world.set_pose(self.object_name, pose)
        self.clock += step.duration

    def _move(self, k: int, i: int, arm: str, a: np.ndarray, b: np.ndarray, ta: float, tb: float) -> list:
        """Move an arm from joints a to b (rad), planned from robot time ta to tb (s); the contacts found."""
        cols = self.world.robot.columns(arm)
        found = []
        steps = max(1, int(round(self.resolution / self.speed * 240)))
        points = interpolate(a, b, self.resolution)[1:]
        # Who holds the object does not change within a move; its hand touches it as it should.
        hand = () if self.holder is None else self.world.gripper(self.holder).links
        ignore = tuple((link, self.object_name) for link in hand)
        if not self.physics:
            # The held object, in the moving hand or the other one, is set in that hand at every waypoint. No one
            # asks about that hand's contacts with it (they are ignored), so Bullet need not collide them; kept
            # apart here, not at the grasp, so that an abstract jump pays nothing for it.
            carried = ()
            if self.holder is not None:
                self.world.set_collision("robot", hand, self.object_name, False)
                carried = (self.object_name, invert_pose(self.grasps.poses[self.held_grasp]))
            moves = self.world.follow(arm, points, *carried, held_by=self.holder)
        for j, qa in enumerate(points, 1):
            self.clock = float(ta + (tb - ta) * j / len(points))
            self.q[cols] = qa
            if self.physics:
                self.world.drive(self.q, self._targets(), steps=steps)
            else:
                next(moves)
            found.extend((k, i, c) for c in _unintended(self.world, self.object_name, ignore))
            if self.on_waypoint is not None:
                self.on_waypoint()
            if self.holder in self.gripping and self._slipped():
                self.dropped = True
                return found
        return found

    def _slipped(self) -> bool:
        """Whether the object has left its grasp in the holding hand (SLIP_DISTANCE, SLIP_ANGLE)."""
        expected = self.world.tcp_pose(self.holder) @ invert_pose(self.grasps.poses[self.held_grasp])
        actual = self.world.pose(self.object_name)
        return bool(np.linalg.norm(actual[:3, 3] - expected[:3, 3]) > SLIP_DISTANCE
                    or rotation_angle(actual[:3, :3], expected[:3, :3]) > SLIP_ANGLE)


def play(world: World, plan: Plan, grasps, object_name: str, goal_pose: np.ndarray, **kw) -> PlaybackReport:
    """Execute a plan's steps on the world's robot and the object already placed in it (see Player)."""
    player = Player(world, grasps, object_name, **kw)
    found = []
    for k, step in enumerate(plan.steps):
        found += player.execute(step, k)
    player.settle()
    final = world.pose(object_name)
    return PlaybackReport(final, float(np.linalg.norm(final[:3, 3] - goal_pose[:3, 3])),
                          float(rotation_angle(final[:3, :3], goal_pose[:3, :3])), found, player.dropped)


def validate(prepared, task, plan: Plan, gui: bool = False, mass: float = 0.1, **kw) -> PlaybackReport:
    """The judge: play a plan for a task in a new world, the object starting at the task's initial pose.

    Keywords go to the Player (``physics``, ``grasp``...); ``report.failure`` is the verdict.
    ``Judge`` does the same for many plans, its worlds made once and renewed for each."""
    with Judge(gui=gui) as judge:
        return judge(prepared, task, plan, mass=mass, **kw)


class Judge:
    """Plays plans back, each in a world as new: the judge of the environments' plans and the experiment's.

    A new world for every plan: Bullet keeps contact caches that a saved state does not restore,
    and they would make a verdict depend on what was played before. The judge's worlds are
    made on its first plan and renewed (``World.renew``: a new dynamics world on the same
    connection) for each one after. In kinematic playback a second world, without the robot, is
    where the object settles when the robot is clear of it (see ``Player.settle``). Close it
    (or use it as a context manager) to disconnect them.
    """

    def __init__(self, gui: bool = False):
        self.gui = gui
        self._worlds: dict[bool, World] = {}  # with the robot or not -> the world

    def _world(self, robot: bool) -> World:
        world = self._worlds.get(robot)
        if world is None:
            world = self._worlds[robot] = World(gui=self.gui and robot, robot=robot)
        else:
            world.renew()
        return world

    def __call__(self, prepared, task, plan: Plan, mass: float = 0.1, **kw) -> PlaybackReport:
        """The report of a plan for a task (see ``validate``), played from the task's initial pose."""
        from planners.tasks import table_pose

        placements = prepared.placements
        init = table_pose(placements.poses[task.init_placement], task.init_yaw, task.spot)
        goal = table_pose(placements.poses[task.goal_placement], task.goal_yaw, task.spot)
        world = self._world(robot=True)
        apart = None if kw.get("physics") else self._world(robot=False)
        load_played_object((world,) if apart is None else (world, apart), prepared.object, init, mass)
        return play(world, plan, prepared.grasps, "object", goal, settle_world=apart, **kw)

    def close(self) -> None:
        for world in self._worlds.values():
            world.close()
        self._worlds.clear()

    def __enter__(self) -> Judge:
        return self

    def __exit__(self, *exc) -> None:
        self.close()


def load_played_object(worlds, obj, pose: np.ndarray, mass: float) -> None:
    """Load an object model (``planners.objects.ObjectModel``) as "object" at a world pose (4, 4) into a
    playback's worlds: the first one, the simulation, drawn; the others (a ``settle_world``) not."""
    for k, world in enumerate(worlds):
        world.load_object("object", obj.mesh, pose, pieces=obj.pieces, mass=mass, visual=k == 0)


def _unintended(world: World, object_name: str, ignore: tuple) -> list[Contact]:
    """Contacts of the robot with itself, the table, or the object, but for the ``ignore`` pairs (the holding
    hand's links with the object; see ``World.contacts``).

    A penetration of the object within CONTACT_TOLERANCE is numerical noise.
    """
    return [c for c in world.contacts("robot", ignore=ignore) if c.body_b in ("robot", "table")
            or (c.body_b == object_name and c.distance < -CONTACT_TOLERANCE)]
