"""SingleArmRegrasp-v0 and DualArmRegrasp-v0: reorient an object on the table with primitive actions.

Each action is one primitive (see ``regrasp_gym.actions``). A feasible one is planned by the
planners' motion primitives (IK, straight approach and retreat, RRT-connect) from the
robot's current joints and executed in pybullet; an infeasible or masked-out one leaves the
state as it was, costs ``failure_penalty`` and says why in ``info["failure"]``. The mask
(``action_masks()`` as booleans, ``info["action_mask"]`` as int8) holds the actions whose preconditions hold,
whose IK is solved and whose fixed configurations pass the primitive's own collision checks
(``planners.primitives.pick_clear``, ``place_clear``, ``present_clear`` and ``receive_clear``); the
motions between them can still fail. Once the episode has ended, the mask is empty, since ``step``
then changes nothing.

Observations are a Dict: ``observation`` (object pose, which hand holds it with which grasp,
whether it is at a hand-over, both arms' joints), ``achieved_goal`` and ``desired_goal``
(object position, m, the first two columns of its rotation matrix, and 1 when no hand holds
the object; the desired goal always wants it let go).

With ``objects`` (a list of objects), one is drawn per reset. The action space is then
fixed across them: ``grasp_slots`` grasps and ``placement_slots`` placements, each object's
own candidates first and the rest masked out. The observation adds what describes the
candidates (``regrasp_gym.candidates``), so that a policy scoring each candidate with
shared weights can act on objects it has not seen.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import dataclass, replace

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from planners.description import ARMS, check_arm
from planners.objects import load_object
from planners.prepare import prepare_object
from planners import primitives
from planners.primitives import Failure, RobotState
from planners.handover import HandoverParams
from planners.regrasp import RegraspParams
from planners.registry import make_planner
from planners.tasks import TABLE_TOP, WORK_SPOT, table_pose

from .actions import ActionSet, Primitive
from .candidates import GoalReach, candidate_features, candidate_spaces
from .playback import GRASPS, Player, load_played_object
from .world import Camera, World, display_available

POSITION_TOLERANCE = 0.01  # m
ROTATION_TOLERANCE = np.radians(3.0)
PENALISED = ("invalid", "ik", "collision", "motion")  # failures of the action itself
EXECUTIONS = ("kinematic", "physics", "abstract")


def pose_goal(T: np.ndarray) -> np.ndarray:
    """(..., 9) goal vector of poses (..., 4, 4): position (m), then the rotation's first two columns."""
    T = np.asarray(T, dtype=float)
    return np.concatenate([T[..., :3, 3], T[..., :3, 0], T[..., :3, 1]], axis=-1)


def goal_vector(T: np.ndarray, released: np.ndarray | float) -> np.ndarray:
    """(..., 10) goal vector: ``pose_goal(T)`` and 1.0 where the object is let go (no hand holds it), else 0.0."""
    pose = pose_goal(T)
    flag = np.broadcast_to(np.asarray(released, dtype=float), pose.shape[:-1])[..., None]
    return np.concatenate([pose, flag], axis=-1)


def goal_distances(a: np.ndarray, b: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Position (m) and rotation (rad) distances between the poses of goal vectors (..., 9 or 10), batched."""
    a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    pos = np.linalg.norm(a[..., :3] - b[..., :3], axis=-1)

    def frame(v):
        x, y = v[..., 3:6], v[..., 6:9]
        f = np.empty(v.shape[:-1] + (3, 3))  # columns x, y and x cross y
        f[..., 0], f[..., 1] = x, y
        # the products and differences np.cross makes, without its per-call overhead (a step's reward pays it
        # twice)
        f[..., 0, 2] = x[..., 1] * y[..., 2] - x[..., 2] * y[..., 1]
        f[..., 1, 2] = x[..., 2] * y[..., 0] - x[..., 0] * y[..., 2]
        f[..., 2, 2] = x[..., 0] * y[..., 1] - x[..., 1] * y[..., 0]
        return f

    # trace(Ra^T Rb) = 1 + 2 cos(angle), summed elementwise so that batches stay (N,).
    c = (np.sum(frame(a) * frame(b), axis=(-2, -1)) - 1.0) / 2.0
    return pos, np.arccos(np.clip(c, -1.0, 1.0))


RESET_OPTIONS = ("init_placement", "goal_placement", "init_yaw", "goal_yaw", "object")


def _check_options(options, n_placements: int | None) -> dict:
    """Reset options checked: known keys, integer placements that exist (of ``n_placements``; None: not yet
    known, any index), finite yaws (rad); ValueError naming the key. (``object`` is checked by the environment,
    which knows its objects.)"""
    options = dict(options or {})
    unknown = sorted(set(options) - set(RESET_OPTIONS))
    if unknown:
        raise ValueError(f"unknown reset option(s) {unknown}; the options are {list(RESET_OPTIONS)}")
    for key in ("init_placement", "goal_placement"):
        if key in options:
            k = options[key]
            if isinstance(k, (bool, np.bool_)) or not isinstance(k, (int, np.integer)):
                raise ValueError(f"reset option {key} must be an integer placement index, got {k!r}")
            if n_placements is not None and not 0 <= k < n_placements:
                raise ValueError(f"reset option {key}: placement {k} does not exist; the object has {n_placements} "
                                 f"(0..{n_placements - 1})")
    for key in ("init_yaw", "goal_yaw"):
        if key in options:
            y = options[key]
            if not _finite_number(y):
                raise ValueError(f"reset option {key} must be a finite angle in radians, got {y!r}")
    return options


def _finite_number(x) -> bool:
    """Whether ``x`` is a real number (not a bool) that is finite as a float (a Python int too large for one is not)."""
    if isinstance(x, (bool, np.bool_)) or not isinstance(x, (int, float, np.integer, np.floating)):
        return False
    try:
        return math.isfinite(float(x))
    except OverflowError:
        return False


def _action_index(action) -> int | None:
    """The index of an action given as an integer (Python or numpy, or a one-element integer array); None otherwise."""
    a = np.asarray(action) if isinstance(action, np.ndarray) else action
    if isinstance(a, np.ndarray):
        if a.size != 1 or a.dtype.kind not in "iu":
            return None
        a = a.reshape(()).item()
    if isinstance(a, (bool, np.bool_)) or not isinstance(a, (int, np.integer)):
        return None
    return int(a)


@dataclass(frozen=True)
class ObjectState:
    """Where the object is: on the table (placement, yaw in rad, world pose) or in a hand (at hand-over k, or -1)."""

    T: np.ndarray
    on_table: bool = True
    placement: int = -1
    yaw: float = 0.0
    handover: int = -1


@dataclass
class ObjectSetup:
    """What the environment keeps per object: the prepared object, the planner whose sites and primitives
    the actions use, its hand-over set (dual arm), the task placements, and the sites kept for it."""

    name: str
    prepared: object
    planner: object = None
    handovers: object = None
    task_placements: np.ndarray = None
    fixed_sites: dict = None
    site_cache: dict = None
    reach: np.ndarray = None  # (2, hand-overs, grasps): which grasps each arm reaches at each hand-over


class RegraspEnv(gym.Env):
    """Regrasp an object from an initial to a goal pose on the table (see the module docstring).

    ``object`` is a built-in name or a mesh file, multiplied by ``scale`` (0.001 for a mesh in
    millimetres); ``mass`` is in kg. ``arms`` ('right',), ('left',) or both; with both, hand-overs are actions too.
    ``placements`` 'stable' draws tasks among the ``max_placements`` most stable placements
    (the paper's comparison grid), 'all' among every one. ``execution`` 'kinematic' plans every
    motion and plays it back joint by joint; 'abstract' (for learning at speed) checks free
    motions at their ends only and jumps to each primitive's end, with nothing played back;
    'physics' drives the plans in the simulation. With ``execution='physics'``,
    ``grasp='friction'`` holds the object by the fingers alone (closing under the gripper's
    grip force, the pads' Coulomb coefficient ``friction``) instead of a fixed constraint;
    an object that slips from the hand ends the episode with ``info['failure'] == 'dropped'``.

    ``objects`` (a list of built-in names or mesh files, instead of ``object``) draws one per
    reset, or the reset option ``object`` (its index or name) picks it. Actions have room
    for ``grasp_slots`` grasps and ``placement_slots`` placements (default: the most any
    object has; an object with more is refused), and observations describe the candidates.
    """

    metadata = {"render_modes": ["human", "rgb_array"], "render_fps": 30}

    def __init__(self, object: str = "t_tube", arms=("right",), execution: str = "kinematic",
                 reward_type: str = "sparse", render_mode: str | None = None, camera_width: int = 320,
                 camera_height: int = 240, yaw_bins: int = 8, handover_subdivisions: int = 1,
                 handover_spins: int = 8, placements: str = "stable", max_placements: int = 4,
                 failure_penalty: float = 1.0, mass: float = 0.1, grasp: str = "fixed", friction: float = 0.5,
                 scale: float = 1.0, objects=None, grasp_slots: int | None = None,
                 placement_slots: int | None = None):
        # What rebuilds this environment (pickling, deepcopy): its own arguments.
        self._init_kwargs = {k: v for k, v in locals().items() if k not in ("self", "__class__")}
        if execution not in EXECUTIONS:
            raise ValueError(f"execution must be one of {EXECUTIONS}, got {execution!r}")
        if grasp not in GRASPS:
            raise ValueError(f"grasp must be one of {GRASPS}, got {grasp!r}")
        if grasp == "friction" and execution != "physics":
            raise ValueError("grasp='friction' needs execution='physics'")
        if reward_type not in ("sparse", "dense"):
            raise ValueError("reward_type must be 'sparse' or 'dense'")
        if render_mode not in (None, "human", "rgb_array"):
            raise ValueError(f"render_mode must be None, 'human' or 'rgb_array', got {render_mode!r}")
        if placements not in ("stable", "all"):
            raise ValueError("placements must be 'stable' or 'all'")
        for name, value in (("yaw_bins", yaw_bins), ("max_placements", max_placements),
                            ("handover_subdivisions", handover_subdivisions), ("handover_spins", handover_spins),
                            ("camera_width", camera_width), ("camera_height", camera_height)):
            if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < 1:
                raise ValueError(f"{name} must be a whole number of at least 1, got {value!r}")
        # A non-finite penalty would make rewards infinite or NaN (inf * 0 in compute_reward).
        if not (_finite_number(failure_penalty) and failure_penalty >= 0):
            raise ValueError(f"failure_penalty must be a finite number of at least 0, got {failure_penalty!r}")
        if not (_finite_number(mass) and mass > 0):
            raise ValueError(f"mass must be a finite number of kilograms above 0, got {mass!r}")
        self.arms = tuple(arms)
        for a in self.arms:
            check_arm(a)
        self.execution, self.reward_type, self.render_mode = execution, reward_type, render_mode
        self.failure_penalty = float(failure_penalty)
        self.multi = objects is not None
        names = [str(o) for o in objects] if self.multi else [object]
        if not names:
            raise ValueError("objects is empty: name at least one object")
        self._setups = [ObjectSetup(n, prepare_object(load_object(n, scale=scale))) for n in dict.fromkeys(names)]
        for setup in self._setups:
            if not len(setup.prepared.placements):
                raise ValueError(f"{setup.prepared.object.name} has no stable placement on the table: no task can "
                                 "be set")
        self._task_grid = (placements, max_placements)
        self._params = RegraspParams(yaw_bins=yaw_bins)
        self._handover_params = HandoverParams(subdivisions=handover_subdivisions, spins=handover_spins)
        self._mass = mass
        self.dual = len(self.arms) == 2
        self._current = -1
        self._setup(0)  # the first object's planner: the hand-over count and the rest follow from it
        G = max(len(o.prepared.grasps) for o in self._setups) if grasp_slots is None else int(grasp_slots)
        P = max(len(o.prepared.placements) for o in self._setups) if placement_slots is None else int(placement_slots)
        for o in self._setups:
            for what, have, room in (("grasps", len(o.prepared.grasps), G), ("placements", len(o.prepared.placements), P)):
                if have > room:
                    raise ValueError(f"{o.name} has {have} {what}, more than the {room} the actions have room for: "
                                     f"raise {what[:-1]}_slots")
        n_handovers = 0 if self.handovers is None else len(self.handovers.rotations)
        self.actions = ActionSet(self.arms, G, P, yaw_bins, n_handovers)
        self.action_space = spaces.Discrete(self.actions.n)
        box = lambda n, lim: spaces.Box(-lim, lim, (n,), np.float64)  # noqa: E731
        self.observation_space = spaces.Dict({"observation": box(34, 10.0), "achieved_goal": box(10, 10.0),
                                              "desired_goal": box(10, 10.0),
                                              **(candidate_spaces(self.actions) if self.multi else {})})
        gui = render_mode == "human"
        if gui and not display_available():
            # Headless machines (CI, clusters) still make 'human' envs, as Gymnasium's checker does: no window.
            gym.logger.warn("render_mode='human' needs a display (DISPLAY is not set): running without a window")
            gui = False
        self._gui, self._grasp, self._friction = gui, grasp, friction
        self._new_world(Camera(width=camera_width, height=camera_height))
        self._frames = None  # (sink, period in robot seconds) while frames are recorded
        self._next_frame = 0.0  # robot time (s) of the next frame, kept across steps so that none repeats
        self._robot = self.planner.start_state()
        self._object = ObjectState(np.eye(4))
        self._held = -1
        self._goal = (0, 0.0, np.eye(4))
        self._mask = np.zeros(self.actions.n, bool)
        self._clash = np.zeros(self.actions.n, bool)
        self._task: dict | None = None  # set by reset()
        self._ended = False  # the episode has terminated: step() changes nothing until reset()
        self._sites: dict = {}
        self._episode_sites: dict = {}
        self._plan_rng = np.random.default_rng(0)
        self.episode = 0  # resets so far, so that policies see a new episode
        self.last_failure = ""

    # -- objects ------------------------------------------------------------------------------
    def _setup(self, k: int, load: bool = True) -> None:
        """Make object k the current one: its planner (built on first use), sites and candidates, and (if
        ``load``; not when a new simulation follows, which loads it) its body in the simulation."""
        o = self._setups[k]
        if o.planner is None:
            o.planner = make_planner("dual" if self.dual else "single", o.prepared, arm=self.arms[0],
                                     params=self._params, handover_params=self._handover_params)
            o.handovers = getattr(o.planner, "handovers", None)
            if o.handovers is not None:
                o.reach = o.handovers.reach_table(len(o.prepared.grasps))
            placements, max_placements = self._task_grid
            P = len(o.prepared.placements)
            o.task_placements = np.arange(P) if placements == "all" else np.arange(min(P, max_placements))
            # Sites that depend only on where the object is, (kind, key) -> Site: kept for the states that
            # come back to them (bounded, since poses differ per episode), and fixed ones never dropped.
            o.site_cache, o.fixed_sites = {}, {}
            if self.execution == "abstract":
                # A jump puts the object exactly at a place site; at the yaw bins these are the planners' own
                # intermediate sites, solved once (and cached on disk) for every grasp of every arm.
                for site in o.planner.intermediate_sites(WORK_SPOT, arms=self.arms):
                    o.fixed_sites[("pick", site.T.tobytes())] = site
            if self._current >= 0 and o.handovers is not None and \
                    len(o.handovers.rotations) != self.actions.n_handovers:
                raise ValueError(f"{o.name} has {len(o.handovers.rotations)} hand-over configurations, the "
                                 f"first object {self.actions.n_handovers}")
        self.prepared, self.planner, self.handovers = o.prepared, o.planner, o.handovers
        self.task_placements, self._fixed_sites, self._site_cache = o.task_placements, o.fixed_sites, o.site_cache
        # Abstract execution checks free motions at their ends only (no RRT) and plays nothing back.
        self._primitive_params = replace(self.planner.params.primitives,
                                         transit="jump" if self.execution == "abstract" else "rrt")
        switched = self._current not in (-1, k)
        self._current = k
        if switched and load:
            for world in self._worlds:
                world.remove("object")
            self._load_body()
            self.player.use_object(self.prepared.grasps)

    def _new_world(self, camera: Camera | None = None) -> None:
        """A new simulation with the current object loaded, and its player: the worlds made (with ``camera``)
        or, if there are some, made over on their connections (``World.renew``)."""
        if getattr(self, "world", None) is None or self.world.closed:
            self.world = World(gui=self._gui, camera=camera or self.world.camera)
            # Where kinematic resets settle the object, without the robot (see Player). Not in physics execution,
            # where the object goes on from its settle's velocities and contacts, which the settled pose alone
            # does not carry over (the same seeded episodes came out otherwise); abstract execution settles nothing.
            self._settle_world = World(robot=False) if self.execution == "kinematic" else None
        else:
            for world in self._worlds:
                world.renew()
        self._load_body()
        # Every reset settles the object where its task puts it: nothing to settle before.
        self.player = Player(self.world, self.prepared.grasps, "object", physics=self.execution == "physics",
                             grasp=self._grasp, friction=self._friction, settle=False,
                             settle_world=self._settle_world)
        self.player.on_waypoint = self._motion_frame

    @property
    def _worlds(self) -> tuple[World, ...]:
        """The simulation, and the world where resets settle the object if there is one."""
        return (self.world,) if self._settle_world is None else (self.world, self._settle_world)

    def _load_body(self) -> None:
        load_played_object(self._worlds, self.prepared.object, table_pose(self.prepared.placements.poses[0], 0.0),
                           self._mass)

    @property
    def object_names(self) -> list[str]:
        """The environment's objects, as given (one, or the ``objects`` list)."""
        return [o.name for o in self._setups]

    @property
    def object_name(self) -> str:
        """The current episode's object."""
        return self._setups[self._current].name

    def _object_option(self, want) -> int:
        """The index of the reset option ``object`` (an index or a name of the environment's objects)."""
        names = self.object_names
        if not self.multi:
            raise ValueError("reset option object needs an environment made with objects=[...]")
        if isinstance(want, str) and want in names:
            return names.index(want)
        if isinstance(want, (int, np.integer)) and not isinstance(want, (bool, np.bool_)) and 0 <= want < len(names):
            return int(want)
        raise ValueError(f"reset option object must be one of the environment's {len(names)} objects, by index "
                         f"(0..{len(names) - 1}) or name, got {want!r}")

    # -- gymnasium API ----------------------------------------------------------------------
    def reset(self, *, seed: int | None = None, options: dict | None = None):
        # Every option is checked before anything changes: a bad one leaves the episode as it was.
        options = dict(options or {})
        chosen = self._object_option(options.pop("object")) if "object" in options else None
        known = chosen if chosen is not None else (None if self.multi else 0)  # a drawn object: checked once drawn
        options = _check_options(options, None if known is None else len(self._setups[known].prepared.placements))
        super().reset(seed=seed)
        rng = self.np_random
        # Bullet keeps contact points and sleep timers that a teleport does not clear, and the
        # settles replay them: a seeded episode after others drifted by 1e-5 m from the same
        # episode in a new environment. A new simulation (``World.renew``: a new dynamics world on the
        # same connection) makes the seed the whole story; unseeded resets, which go on from the
        # episodes before, keep theirs.
        fresh = seed is not None and self.execution != "abstract" and not self._gui
        if self.multi:
            k = int(rng.integers(len(self._setups)))  # drawn whatever the option, so that a seed gives the same rest
            k = k if chosen is None else chosen
            options = _check_options(options, len(self._setups[k].prepared.placements))
            self._setup(k, load=not fresh)
        if fresh:
            self._new_world()
        self.episode += 1
        self.last_failure = ""
        self._ended = False
        for _ in range(100):  # tasks whose start offers some action (the T tube lying flat has none)
            # Every draw is made whatever the options say, so that a seed gives the same rest.
            drawn = {"init_placement": rng.choice(self.task_placements), "goal_placement": rng.choice(self.task_placements),
                     "init_yaw": rng.uniform(-np.pi, np.pi), "goal_yaw": rng.uniform(-np.pi, np.pi)}
            drawn.update(options)
            init, goal = int(drawn["init_placement"]), int(drawn["goal_placement"])
            init_yaw, goal_yaw = float(drawn["init_yaw"]), float(drawn["goal_yaw"])
            self._plan_rng = np.random.default_rng(rng.integers(2**63))
            self._start(init, init_yaw, goal, goal_yaw)
            if self._mask.any() or any(k in options for k in ("init_placement", "init_yaw")):
                break
        return self._observation(), self._info()

    def step(self, action):
        if self._ended:
            # Gymnasium leaves a step past the end undefined and asks for reset(): this one changes nothing.
            gym.logger.warn("step() after the episode ended changes nothing; call reset()")
            info = self._info(failure="episode_ended")
            return self._observation(), 0.0, True, False, info
        t0 = time.perf_counter()
        failure, planning, execution, contacts, duration, step = "", 0.0, 0.0, [], 0.0, None
        index = _action_index(action)
        try:
            p = self.actions.decode(index) if index is not None else None
        except ValueError:
            p = None
        if p is None:
            failure = "invalid"
        elif not self._mask[index]:
            failure = "invalid" if not self._precondition(p) else "collision" if self._clash[index] else "ik"
        if not failure:
            step, failure = self._plan(p)
            planning = time.perf_counter() - t0
            if step is not None:
                t1 = time.perf_counter()
                contacts = self._execute(p, step)
                execution = time.perf_counter() - t1
                duration = step.duration
        obs = self._observation()
        pos, rot = goal_distances(obs["achieved_goal"], obs["desired_goal"])
        success = bool(self._robot.holder is None and pos <= POSITION_TOLERANCE and rot <= ROTATION_TOLERANCE)
        dropped = self._dropped()
        if dropped:
            failure = "dropped"
        if step is not None:  # the state changed
            self._end_or_update_mask(success or dropped)
        self.last_failure = failure
        info = self._info(failure=failure, planning_time=planning, execution_time=execution, contacts=contacts,
                          is_success=success, duration=duration, primitive=str(p) if p is not None else "")
        reward = float(self.compute_reward(obs["achieved_goal"], obs["desired_goal"], info))
        stuck = not (success or dropped or self._mask.any())  # no feasible action is left
        if stuck and not failure:
            info["failure"] = "stuck"
        self._ended = success or dropped or stuck
        return obs, reward, self._ended, False, info

    def compute_reward(self, achieved_goal, desired_goal, info) -> np.ndarray | float:
        """Sparse: 0 at the goal (0.01 m, 3 degrees) with the object let go, else -1. Dense: minus the
        distance (m + rad / pi), and minus 1 more while a hand still holds the object.

        Batched over goal vectors (N, 10) with ``info`` a dict or a sequence of N dicts. Whether the
        object is let go is the achieved goal's last component, so the reward is a function of the goals
        alone, as HER needs (SB3's ``HerReplayBuffer`` passes empty infos unless
        ``copy_info_dict=True``), and the sparse reward agrees with ``is_success``. An action that
        could not be done (``info["failure"]`` in PENALISED) costs ``failure_penalty`` more; that
        part is in relabelled rewards only where the infos are passed.
        """
        achieved_goal, desired_goal = np.asarray(achieved_goal, dtype=float), np.asarray(desired_goal, dtype=float)
        pos, rot = goal_distances(achieved_goal, desired_goal)
        # A goal is reached only with the object let go, as is_success says, also where HER relabels the
        # desired goal to a pose the object had while held (a goal no episode can succeed at).
        released = achieved_goal[..., 9] >= 0.5
        failed = self._info_column(info, "failure", "", np.shape(pos))
        if self.reward_type == "sparse":
            reward = np.where((pos <= POSITION_TOLERANCE) & (rot <= ROTATION_TOLERANCE) & released, 0.0, -1.0)
        else:
            reward = -(pos + rot / np.pi) - (~released)
        # Element by element: np.isin sorts object arrays, which cost more than the step's own reward.
        penalised = np.fromiter((f in PENALISED for f in failed.flat), bool, failed.size).reshape(failed.shape)
        reward = reward - self.failure_penalty * penalised
        return float(reward) if np.ndim(reward) == 0 else reward

    @staticmethod
    def _info_column(info, key: str, default, shape: tuple) -> np.ndarray:
        """One info key over a batch of goals: from one dict for all, or from N dicts (else the default)."""
        if isinstance(info, dict):
            return np.full(shape, info.get(key, default), dtype=object)
        infos = [] if info is None else list(info)
        if len(infos) != int(np.prod(shape)):
            return np.full(shape, default, dtype=object)
        return np.array([i.get(key, default) for i in infos], dtype=object).reshape(shape)

    def action_masks(self) -> np.ndarray:
        """Feasible actions (n,) booleans: preconditions hold, IK is solved and the fixed configurations are
        clear (see the module docstring; sb3-contrib's convention)."""
        return self._mask.copy()

    def describe_action(self, a: int) -> str:
        """The primitive of an action index, as text."""
        return str(self.actions.decode(a))

    def render(self):
        if self.render_mode == "rgb_array":
            return self.world.render()
        return None

    def record_frames(self, sink: Callable[[np.ndarray], object] | None, fps: float | None = None,
                      speedup: float = 1.0) -> None:
        """Send the motion of every step to ``sink`` as rgb_array frames (H, W, 3) uint8, one every
        ``speedup / fps`` seconds of robot time (at the planned joint speeds; ``fps`` defaults to
        ``metadata["render_fps"]``), so that a video played at ``fps`` runs ``speedup`` times faster
        than the robot. ``None`` stops. Frames are rendered only while a sink is set, so training
        with ``render_mode="rgb_array"`` pays nothing for it. ``regrasp_gym.RecordVideo`` uses it.
        """
        fps = float(self.metadata["render_fps"] if fps is None else fps)
        if not (np.isfinite(fps) and fps > 0 and np.isfinite(speedup) and speedup > 0):
            raise ValueError(f"fps and speedup must be positive, got {fps} and {speedup}")
        if sink is None:
            self._frames = None
            return
        if self.render_mode != "rgb_array":
            raise ValueError(f"recording frames needs render_mode='rgb_array', not {self.render_mode!r}")
        self._frames = (sink, speedup / fps)
        self._next_frame = max(self._next_frame, self.player.clock)  # nothing for time played unrecorded

    def _motion_frame(self) -> None:
        """After each played waypoint: the frames due by the robot's clock (a frame repeats where waypoints
        are further apart than frames, so that the video keeps the robot's timing)."""
        if self._frames is None or self.player.clock + 1e-9 < self._next_frame:
            return
        sink, period = self._frames
        frame = self.render()
        while self._next_frame <= self.player.clock + 1e-9:
            sink(frame)
            self._next_frame += period

    def close(self) -> None:
        for world in (getattr(self, "world", None), getattr(self, "_settle_world", None)):
            if world is not None:
                world.close()

    # -- task and state ---------------------------------------------------------------------
    # -- snapshots ----------------------------------------------------------------------------
    def get_state(self) -> dict:
        """The episode's whole state, for ``set_state``: the task, both random generators, the robot, the
        object and what holds it. Plain numpy and Python values (it pickles)."""
        if self._task is None:
            raise gym.error.ResetNeeded("there is no state before reset(); call env.reset() first")
        o = self._object
        return {"object_index": self._current,
                "task": dict(self._task), "goal": (int(self._goal[0]), float(self._goal[1]), self._goal[2].copy()),
                "episode": self.episode, "last_failure": self.last_failure, "ended": self._ended,
                "np_random": self.np_random.bit_generator.state, "plan_rng": self._plan_rng.bit_generator.state,
                "robot": (self._robot.q.copy(), self._robot.jaw.copy(), self._robot.holder), "held": int(self._held),
                "object": (o.T.copy(), o.on_table, o.placement, o.yaw, o.handover),
                "object_pose": self.world.pose("object"), "player": self.player.get_state()}

    def set_state(self, state: dict) -> None:
        """Restore a ``get_state`` snapshot: the same observation and mask, and the same future in every
        discrete outcome (plans, failures, rewards, masks).

        Poses, joints and grips are restored, not the simulator's velocities and contact caches:
        where physics runs (a released object settling, or physics execution), poses agree to
        the simulator's precision (about 1e-5 m here), not to the bit.
        """
        self._setup(int(state.get("object_index", 0)))
        self._task, (k, yaw, T) = dict(state["task"]), state["goal"]
        self._goal = (int(k), float(yaw), np.array(T, dtype=float))
        self.episode, self.last_failure, self._ended = int(state["episode"]), state["last_failure"], state["ended"]
        self.np_random, self._plan_rng = _generator(state["np_random"]), _generator(state["plan_rng"])
        q, jaw, holder = state["robot"]
        self._robot = RobotState(np.array(q, dtype=float), np.array(jaw, dtype=float), holder)
        self._held = int(state["held"])
        T, on_table, placement, yaw, handover = state["object"]
        self._object = ObjectState(np.array(T, dtype=float), on_table, placement, yaw, handover)
        self.world.set_pose("object", np.array(state["object_pose"], dtype=float))
        self.player.set_state(state["player"])
        self._episode_sites = {}
        self._end_or_update_mask(self._ended)

    def __reduce__(self):
        # Rebuilt from its arguments and its state: the simulator and collision objects do not pickle.
        return _rebuild, (type(self), self._init_kwargs, self.get_state() if self._task is not None else None,
                          self.spec)

    @property
    def object_state(self) -> ObjectState:
        """Where the object is now (as the last reset or step left it)."""
        return self._object

    @property
    def holder(self) -> str | None:
        """Which arm holds the object, or None."""
        return self._robot.holder

    @property
    def task(self) -> dict:
        """The episode's task: initial and goal placement and yaw (rad), and the goal pose."""
        if self._task is None:
            raise gym.error.ResetNeeded("there is no task before reset(); call env.reset() first")
        return dict(self._task)

    def _start(self, init: int, init_yaw: float, goal: int, goal_yaw: float) -> None:
        T = table_pose(self.prepared.placements.poses[init], init_yaw, WORK_SPOT)
        self._task = {"init_placement": init, "init_yaw": init_yaw, "goal_placement": goal, "goal_yaw": goal_yaw}
        self._goal = (goal, goal_yaw, table_pose(self.prepared.placements.poses[goal], goal_yaw, WORK_SPOT))
        self._episode_sites = {}
        # Abstract execution plays no physics: the object stays exactly at its stable placement's pose.
        self.player.reset(settle=self.execution != "abstract", pose=T)
        self._next_frame = 0.0  # the robot's clock starts again
        self._robot = self.planner.start_state()
        self._held = -1
        self._object = self._classify(self.world.pose("object"))
        self._update_mask()

    def _classify(self, T: np.ndarray) -> ObjectState:
        """The placement and yaw of an object pose lying on the table: the placement whose
        standing direction matches, turned about the vertical."""
        P = self.prepared.placements.poses  # (P, 4, 4) object frame to placement frame
        up = T[:3, :3].T @ np.array([0.0, 0.0, 1.0])  # the world's up in the object frame
        k = int(np.argmax(np.einsum("pj,j->p", P[:, 2, :3], up)))
        R = T[:3, :3] @ P[k, :3, :3].T
        return ObjectState(T, True, k, float(np.arctan2(R[1, 0], R[0, 0])))

    def _precondition(self, p: Primitive) -> bool:
        """Whether the state allows the primitive at all (before IK)."""
        o, holder = self._object, self._robot.holder
        # Slots past this object's own grasps and placements (several objects) are no candidates.
        if p.grasp >= len(self.prepared.grasps) or p.placement >= len(self.prepared.placements):
            return False
        if p.kind == "pick":
            return holder is None and o.on_table
        if p.kind in ("place", "present"):
            return holder is not None
        return holder is not None and not o.on_table and o.handover >= 0  # receive

    def _update_mask(self) -> None:
        """Recompute the feasible actions of the current state: IK and the collision checks of each primitive's
        fixed configurations, in batches (no motion planning)."""
        A, m, clash = self.actions, np.zeros(self.actions.n, bool), np.zeros(self.actions.n, bool)
        o, holder, rng = self._object, self._robot.holder, np.random.default_rng(0)
        scene, params = self.planner.scene, self._primitive_params
        self._sites = {}
        if holder is None and o.on_table:
            # IK of every grasp where the object lies. An object put down by a jump lies exactly at its
            # site, so the same pose recurs and its (deterministic) solution is kept.
            self._sites["pick"] = site = self._cached(("pick", o.T.tobytes()), lambda: self.planner.table_sites(
                self.arms, [(o.placement, o.yaw)], rng, WORK_SPOT, poses=[o.T])[0])
            for k, arm in enumerate(self.arms):
                g, first = site.grasps[arm], A.start("pick") + k * A.n_grasps
                clear = self._cached(("pick_clear", o.T.tobytes()) + self._rest_of_robot(arm),
                                     lambda: primitives.pick_clear(scene, self._robot, arm, site, g, params))
                m[first + g[clear]] = True
                clash[first + g[~clear]] = True
        elif holder is not None:
            sites, reached = self._place_sites(holder)
            self._sites["place"] = sites
            rows = A.start("place") + reached
            m[rows] = self._place_clear(holder, sites, reached)
            clash[rows] = ~m[rows]
            if self.dual:
                hs = self.handovers
                rows = self._cached(("present_rows", holder, self._held), lambda: np.flatnonzero(
                    (hs.arm == ARMS.index(holder)) & (hs.grasp == self._held)))
                clear = self._cached(("present_clear", self._held) + self._rest_of_robot(holder),
                                     lambda: primitives.present_clear(scene, self._robot, holder, hs.q[rows],
                                                                      self._held))
                m[A.start("present") + hs.rotation[rows[clear]]] = True
                clash[A.start("present") + hs.rotation[rows[~clear]]] = True
                if not o.on_table and o.handover >= 0:
                    other = ARMS[1 - ARMS.index(holder)]
                    site = self._cached(("receive", o.handover, holder, self._held),
                                        lambda: self._receive_site(o.handover, holder, other))
                    self._sites["receive"] = site
                    free = ~site.blocked[0] if holder == "right" else ~site.blocked[:, 0]
                    g = site.grasps[other][free]
                    if not self._cached(("backoff", o.handover, holder, self._held),
                                        lambda: primitives.backoff_reachable(scene, holder, site, self._held)):
                        g = g[:0]  # the giving hand cannot leave: every receive here fails on IK
                    clear = self._cached(("receive_clear", o.handover, self._held) + self._rest_of_robot(other),
                                         lambda: primitives.receive_clear(scene, self._robot, other, site, g,
                                                                          self._held, params))
                    m[A.start("receive") + g[clear]] = True
                    clash[A.start("receive") + g[~clear]] = True
        self._mask, self._clash = m, clash  # clash: IK solved, but a fixed configuration collides

    def _end_or_update_mask(self, ended: bool) -> None:
        """The mask of a new state: none in an ended episode (``step`` then changes nothing), else
        ``_update_mask``'s. An episode ends at the goal with the IK of every grasp at a pose seen for the
        first time, which no action would use."""
        if ended:
            self._mask, self._sites = np.zeros(self.actions.n, bool), {}
            self._clash = self._mask.copy()
        else:
            self._update_mask()

    def _place_clear(self, holder: str, sites: list, reached: np.ndarray) -> np.ndarray:
        """``primitives.place_clear`` of the held grasp at ``sites[reached]`` (``_place_sites`` order), kept in two
        parts: the yaw bins' sites, which every episode shares, and the goal yaw's, which are the episode's own.
        One batch checks whichever parts are not kept yet."""
        rest = self._rest_of_robot(holder)
        at_bin = reached % (self.actions.yaw_bins + 1) < self.actions.yaw_bins
        keys = {True: ("place_clear", self._held) + rest, False: ("place_clear", self._held, self._goal[1]) + rest}
        kept = {part: self._kept(key) for part, key in keys.items()}
        todo = [part for part, clear in kept.items() if clear is None]
        if todo:
            new = np.isin(at_bin, todo)
            clear = primitives.place_clear(self.planner.scene, self._robot, holder,
                                           [sites[i] for i in reached[new]], self._held, self._primitive_params)
            for part in todo:
                kept[part] = self._cached(keys[part], lambda: clear[at_bin[new] == part])
        out = np.zeros(len(reached), bool)
        for part, clear in kept.items():
            out[at_bin == part] = clear
        return out

    def _rest_of_robot(self, arm: str) -> tuple:
        """What of the robot's state a check of the arm's candidate configurations depends on (the other joints
        and the other jaw), as a key: the arm's own joints and jaw are the candidates'."""
        q, jaw = self._robot.q.copy(), self._robot.jaw.copy()
        q[self.planner.robot.columns(arm)] = 0.0
        jaw[ARMS.index(arm)] = 0.0
        return arm, q.tobytes(), jaw.tobytes()

    def _receive_site(self, k: int, holder: str, other: str):
        """Hand-over k as a site where ``other`` takes the held grasp from ``holder``, its blocked pairs marked."""
        air = self.planner.handover_site(k)
        return self.planner.with_pairs(air.restrict({holder: [self._held], other: air.grasps[other]}))

    def _kept(self, key: tuple):
        """The fixed or kept site of a key, or None."""
        site = self._fixed_sites.get(key)
        return self._site_cache.get(key) if site is None else site

    def _cached(self, key: tuple, make):
        """The site of a key: a fixed one, a kept one, or ``make()`` (kept). Sites are pure functions of
        their keys (IK seeded alike every time), so keeping them changes no result."""
        site = self._kept(key)
        if site is None:
            if len(self._site_cache) >= 4096:
                self._site_cache.clear()
            site = self._site_cache[key] = make()
        return site

    def _place_sites(self, arm: str) -> tuple[list, np.ndarray]:
        """Every place target (placement-major, yaw bins then the goal's yaw) for the arm's held grasp, and the
        indices of those where the arm reaches it.

        The bins every 45 degrees do not depend on the task: they are the planners' own
        intermediate poses, solved once per environment for every grasp; the goal's yaw is
        solved once per episode and held grasp.
        """
        fixed = self.planner.intermediate_sites(WORK_SPOT, arms=(arm,))
        key = (arm, self._held)
        if key not in self._episode_sites:
            wanted = [(k, self._goal[1]) for k in range(len(self.prepared.placements))]
            self._episode_sites[key] = self.planner.table_sites(arm, wanted, np.random.default_rng(0), WORK_SPOT,
                                                               only=[self._held])
        goal = self._episode_sites[key]
        B, P = self.actions.yaw_bins, len(self.prepared.placements)
        at_bins = self._cached(("bins_reached", arm, self._held),
                               lambda: np.array([self._held in s.grasps[arm] for s in fixed]).reshape(P, B))
        at_goal = np.array([[self._held in s.grasps[arm]] for s in goal]).reshape(P, 1)
        sites = [fixed[k * B + b] if b < B else goal[k] for k in range(P) for b in range(B + 1)]
        return sites, np.flatnonzero(np.hstack([at_bins, at_goal]))

    def _plan(self, p: Primitive):
        """The planned Step of a feasible primitive, or None and why not."""
        state, rng = self._robot, self._plan_rng
        scene, params = self.planner.scene, self._primitive_params
        if p.kind == "pick":
            out = primitives.pick(scene, state, p.arm, self._sites["pick"], p.grasp, rng, params)
        elif p.kind == "place":
            site = self._sites["place"][p.placement * (self.actions.yaw_bins + 1) + p.yaw_bin]
            out = primitives.place(scene, state, state.holder, site, self._held, rng, params, home=self.dual)
        elif p.kind == "present":
            out = primitives.present(scene, state, state.holder, self.planner.handover_site(p.handover), self._held,
                                     rng, params)
        else:
            out = primitives.receive(scene, state, ARMS[1 - ARMS.index(state.holder)], self._held,
                                     self._sites["receive"], p.grasp, rng, params)
        if isinstance(out, Failure):
            return None, out.reason
        self._next_robot = out.state
        return out.step, ""

    def _execute(self, p: Primitive, step) -> list:
        """Play a planned step in pybullet (or, abstract, put the world where it ends) and take the new state
        from the world."""
        if self.execution == "abstract":
            self.player.jump(step, self._next_robot.q, self._next_robot.jaw)
            contacts = []
        else:
            contacts = self.player.execute(step)
        self._robot = self._next_robot
        self._robot.q = self.player.q.copy()
        if p.kind == "place":
            self._held = -1
            # Abstract: exactly where the jump put it (the simulator's pose is rounded through a quaternion).
            self._object = self._classify(step.object_pose if self.execution == "abstract"
                                          else self.world.pose("object"))
        else:
            # In a hand: lifted off the table after a pick, at hand-over k after a present or receive.
            self._held = step.grasp
            self._object = ObjectState(self.world.pose("object"), False, -1, 0.0,
                                        step.handover)
        return contacts

    def _dropped(self) -> bool:
        """Whether the object has slipped from a friction grasp, or left the table top (fallen off, or below it)."""
        if self.player.dropped:
            return True
        if self._robot.holder is not None:
            return False
        x, y, z = self.world.pose("object")[:3, 3]
        return bool(z < TABLE_TOP - 0.05 or not (0.20 <= x <= 0.80 and -0.60 <= y <= 0.60))

    def _observation(self) -> dict:
        T = self.world.pose("object")
        holder = np.zeros(3)
        holder[0 if self._robot.holder is None else 1 + ARMS.index(self._robot.holder)] = 1.0
        grasp = pose_goal(self.prepared.grasps.poses[self._held]) if self._held >= 0 else np.zeros(9)
        at_handover = float(not self._object.on_table and self._object.handover >= 0)
        q = self._robot.q[self.planner.robot.description.arm_columns] / np.pi
        obs = np.concatenate([pose_goal(T), holder, grasp, [at_handover], q])
        achieved = goal_vector(T, self._robot.holder is None)
        out = {"observation": np.clip(np.nan_to_num(obs), -10, 10),
               "achieved_goal": np.clip(np.nan_to_num(achieved), -10, 10),
               "desired_goal": goal_vector(self._goal[2], 1.0)}
        if self.multi:
            o = self._object
            lying = o.placement if o.on_table and self._robot.holder is None else -1
            out.update(candidate_features(self.actions, self.prepared, self._setups[self._current].reach, T,
                                          self._goal[2], self._goal[1], self._goal[0], lying, self._held,
                                          self.planner.robot.gripper(self.arms[0]).stroke, self._goal_reach()))
        return out

    def _goal_reach(self) -> GoalReach:
        """What the arms reach on the way to the goal (``candidates.GoalReach``): IK and the site's checks at the
        goal pose (seeded alike every time), and the intermediate sites' grasps, worked out once per goal."""
        goal, yaw, _ = self._goal

        def solve() -> GoalReach:
            G, P, B = len(self.prepared.grasps), len(self.prepared.placements), self.actions.yaw_bins
            site = self.planner.table_sites(self.arms, [(goal, yaw)], np.random.default_rng(0), WORK_SPOT)[0]
            at_goal, onward = np.zeros((2, G), bool), np.zeros((2, G), bool)
            for arm in self.arms:
                at_goal[ARMS.index(arm), site.grasps[arm]] = True
            between = self.planner.intermediate_sites(WORK_SPOT, arms=self.arms)  # placement-major, as the bins
            on = np.array([any(at_goal[ARMS.index(a), s.grasps[a]].any() for a in self.arms) for s in between])
            for s in (s for s, leads in zip(between, on) if leads):
                for arm in self.arms:
                    onward[ARMS.index(arm), s.grasps[arm]] = True
            return GoalReach(at_goal, on.reshape(P, B), onward)

        return self._cached(("goal_reach", goal, yaw), solve)

    def _info(self, **kw) -> dict:
        # int8, as Gymnasium's Discrete.sample(mask=...) takes it (Taxi-v3's convention); action_masks() stays bool.
        info = {"action_mask": self._mask.astype(np.int8), "released": self._robot.holder is None, "is_success": False, "failure": "", "planning_time": 0.0,
                "execution_time": 0.0, "duration": 0.0, "primitive": ""}
        if self.multi:
            info["object"] = self.object_name
        info.update(kw)
        return info


def _generator(state: dict) -> np.random.Generator:
    """A numpy generator in a saved bit-generator state."""
    rng = np.random.default_rng()
    rng.bit_generator.state = state
    return rng


def _rebuild(cls: type, kwargs: dict, state: dict | None, spec=None) -> RegraspEnv:
    """An environment made again from its arguments, then put in a snapshot's state (unpickling, deepcopy)."""
    env = cls.__new__(cls)
    RegraspEnv.__init__(env, **kwargs)
    env.spec = spec
    if state is not None:
        env.set_state(state)
    return env


class SingleArmRegrasp(RegraspEnv):
    """Single-arm regrasp: pick and place with one arm (``arm`` 'right' or 'left')."""

    def __init__(self, arm: str = "right", **kw):
        super().__init__(arms=(arm,), **kw)


class DualArmRegrasp(RegraspEnv):
    """Dual-arm regrasp: picks and places with either arm, and hand-overs between them."""

    def __init__(self, **kw):
        super().__init__(arms=ARMS, **kw)
