"""The paper's planners as expert policies acting through ``env.step``, and a random masked policy.

An expert plans the environment's task with its planner (its intermediate yaws are the
environment's place bins, every 45 degrees, and its goal the last bin), turns the plan's primitive steps
into action indices and plays them one per ``predict``. If an action fails in the
environment, or a new episode starts, it plans again from where the object is (a held
object is put down first). Where its planner finds no plan, the expert idles.
"""

from __future__ import annotations

import time

import numpy as np

from planners.registry import make_planner
from planners.tasks import Task

from regrasp_gym.actions import Primitive


class RandomMaskedPolicy:
    """Uniformly random among the feasible actions (any action when none is)."""

    def __init__(self, env, seed: int = 0):
        self.env = env.unwrapped
        self.rng = np.random.default_rng(seed)

    def predict(self, observation=None, state=None, episode_start=None, deterministic: bool = False):
        mask = self.env.action_masks()
        choices = np.flatnonzero(mask) if mask.any() else np.arange(len(mask))
        return int(self.rng.choice(choices)), state


class PlannerExpert:
    """Base of the experts: plan with the planner ``name``, act one primitive at a time (SB3-style predict).

    It works on the environment under any wrappers: it reads the unwrapped environment's
    public state (``object_state``, ``holder``, ``task``, ``action_masks()``).
    """

    name = ""
    needs = ""  # 'single' or 'dual': the environment it needs

    def __init__(self, env, seed: int = 0):
        self.env = env.unwrapped
        self.rng = np.random.default_rng(seed)
        self._planners: dict = {}  # per object of the environment (it may draw one of several per reset)
        self.planner = self._planner()
        self.queue: list[int] = []
        self.plans = 0  # how many times it planned
        self.planning_time = 0.0  # seconds, over every plan
        self.last_plan = None
        self._episode = -1  # the environment's episode the queue was planned for
        self._given_up = False
        self.episode_planned = None

    def _planner(self):
        """The planner for the environment's current object (made the first time it is seen)."""
        key = self.env.object_name
        if key not in self._planners:
            self._planners[key] = self._make_planner()
        return self._planners[key]

    def _make_planner(self):
        env = self.env
        if self.needs == "single" and len(env.arms) != 1:
            raise ValueError(f"{type(self).__name__} needs a single-arm environment")
        if self.needs == "dual" and not env.dual:
            raise ValueError(f"{type(self).__name__} needs the dual-arm environment")
        # The environment's own parameters (yaw bins, IK) and hand-over set, so that plans are its actions.
        return make_planner(self.name, env.prepared, arm=env.arms[0], params=env.planner.params,
                            handovers=env.handovers)

    def predict(self, observation=None, state=None, episode_start=None, deterministic: bool = True):
        """The next action (int) for the environment's current state, and the unchanged state."""
        env = self.env
        new = env.episode != self._episode
        if new or ((env.last_failure or not self.queue) and not self._given_up):
            self._replan(new)
        mask = env.action_masks()
        if self.queue and mask[self.queue[0]]:
            return self.queue.pop(0), state
        self.queue = []
        if self._given_up:
            # No plan from here: idle on an action that leaves the state as it is (a masked-out
            # one) until the episode ends, so that the episode fails as the planner says.
            idle = np.flatnonzero(~mask)
            return int(idle[0]) if len(idle) else 0, state
        return self._fallback(mask), state

    def _replan(self, new_episode: bool) -> None:
        env = self.env
        self._episode = env.episode
        self.queue = []
        if new_episode:
            self._given_up = False
            self.planner = self._planner()
        o = env.object_state
        if env.holder is not None or not o.on_table:
            return  # mid-plan: the fallback puts the object down first
        task = env.task
        t = time.perf_counter()
        plan = self.planner.plan(Task(o.placement, task["goal_placement"], o.yaw, task["goal_yaw"]), self.rng)
        self.planning_time += time.perf_counter() - t
        self.plans += 1
        self.last_plan = plan
        if new_episode:
            self.episode_planned = plan.success  # what the planner alone says of the episode's task
        # A plan that fails from where the object lies fails again from there: wait for a new episode.
        self._given_up = not plan.success
        self.queue = [self._action(s) for s in plan.steps]

    def _action(self, step) -> int:
        """The environment's action index of a plan step."""
        A = self.env.actions
        if step.kind == "pick":
            return A.encode(Primitive("pick", arm=step.arm, grasp=step.grasp))
        if step.kind == "place":
            if step.yaw == self.env.task["goal_yaw"]:
                b = A.yaw_bins  # the goal's yaw
            else:
                b = int(np.round((step.yaw % (2 * np.pi)) / (2 * np.pi / A.yaw_bins))) % A.yaw_bins
            return A.encode(Primitive("place", placement=step.placement, yaw_bin=b))
        if step.kind == "present":
            return A.encode(Primitive("present", handover=step.handover))
        return A.encode(Primitive("receive", grasp=step.grasp))

    def _fallback(self, mask: np.ndarray) -> int:
        """Without a plan: put a held object down (at the goal if it can), else the first feasible action."""
        A = self.env.actions
        goal = A.encode(Primitive("place", placement=self.env.task["goal_placement"], yaw_bin=A.yaw_bins))
        if mask[goal]:
            return goal
        places = np.flatnonzero(mask[A.start("place"):A.start("present")])
        if len(places):
            return int(A.start("place") + places[0])
        feasible = np.flatnonzero(mask)
        return int(feasible[0]) if len(feasible) else 0


class SingleArmExpert(PlannerExpert):
    """The single-arm regrasp planner (paper V-A) with the environment's arm."""

    name, needs = "single", "single"


class DualArmExpert(PlannerExpert):
    """The dual-arm hand-over planner (paper V-B)."""

    name, needs = "dual", "dual"


class MixedExpert(PlannerExpert):
    """The mixed planner: table regrasps and hand-overs in one graph."""

    name, needs = "mixed", "dual"


EXPERTS = {cls.name: cls for cls in (SingleArmExpert, DualArmExpert, MixedExpert)}  # by planner name
ENV_ARMS = {"SingleArmRegrasp-v0": "single", "DualArmRegrasp-v0": "dual"}  # the environments, by their arms


def check_expert(env_id: str, expert: str) -> None:
    """ValueError unless ``expert`` (single, dual, mixed) can act in the environment ``env_id``."""
    if env_id not in ENV_ARMS:
        raise ValueError(f"unknown environment {env_id!r}; the environments are {list(ENV_ARMS)}")
    if expert not in EXPERTS:
        raise ValueError(f"unknown expert {expert!r}; the experts are {list(EXPERTS)}")
    needs = EXPERTS[expert].needs
    if needs != ENV_ARMS[env_id]:
        raise ValueError(f"the {expert} expert needs the {needs}-arm environment, not {env_id}")


def rollout(env, policy, n_episodes: int, seed: int = 0, options: dict | None = None) -> list[dict]:
    """Run a policy for n episodes (seeds seed, seed + 1, ...); one record per episode.

    Records hold success, steps, failed actions, planning time (the environment's per-step
    planning plus the policy's own, s), execution time (the robot's, at the joint speed
    limits, s), wall time and the arms used. ``policy.predict`` is called without ``deterministic``, so
    each policy acts as it was made: the experts and ``ModelPolicy`` (unless made to sample) take their
    most probable action; a bare SB3 model would sample with torch's global RNG, so wrap it in
    ``agents.sb3.ModelPolicy``.
    """
    records = []
    for k in range(n_episodes):
        obs, info = env.reset(seed=seed + k, options=options)
        before = getattr(policy, "planning_time", 0.0)
        t0 = time.perf_counter()
        steps = failed = 0
        planning = duration = 0.0
        arms: set = set()
        done = False
        while not done:
            action, _ = policy.predict(obs, episode_start=steps == 0)
            obs, reward, terminated, truncated, info = env.step(action)
            steps += 1
            failed += bool(info["failure"])
            planning += info["planning_time"]
            duration += info["duration"]
            p = env.unwrapped.actions.decode(action)
            if not info["failure"] and p.kind in ("pick", "receive"):
                arms |= {p.arm} if p.kind == "pick" else {"right", "left"}
            done = terminated or truncated
        records.append({"seed": seed + k, "object": env.unwrapped.object_name, **env.unwrapped.task, "success": bool(info["is_success"]), "steps": steps,
                        "failed_actions": failed, "final_failure": info["failure"],
                        "planning_time": planning + getattr(policy, "planning_time", 0.0) - before,
                        "execution_time": duration, "wall_time": time.perf_counter() - t0,
                        "arms_used": len(arms), "planned": getattr(policy, "episode_planned", None)})
    return records
