"""Stable-Baselines3 on the regrasp environments: the algorithms, their environments, and trained models as policies.

Masked PPO (sb3-contrib) reads the environments' ``action_masks()``; PPO and DQN see the
whole action space and learn from the failure penalty that an infeasible action costs.
A trained model becomes a policy with the experts' ``predict`` (``ModelPolicy``), so that
``agents.experts.rollout`` and ``train/evaluate.py`` treat learned and planned policies alike.
A model trained with RL Zoo preprocessing (``agents.zoo``: env wrappers, VecNormalize,
VecFrameStack) acts through the same preprocessing, read from the files saved beside it.
"""

from __future__ import annotations

import json
import pickle
import zipfile
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:
    import gymnasium as gym
    from stable_baselines3.common.vec_env import VecEnv

from .zoo import Spec, ZooEntry, read_entry, saved_entry, saved_stats, wrap_env

ALGOS = ("maskable_ppo", "ppo", "dqn")
ENV_IDS = ("SingleArmRegrasp-v0", "DualArmRegrasp-v0")


def algo_class(algo: str):
    """The SB3 class of an algorithm name (see ALGOS)."""
    try:
        if algo == "maskable_ppo":
            from sb3_contrib import MaskablePPO as cls
        elif algo == "ppo":
            from stable_baselines3 import PPO as cls
        elif algo == "dqn":
            from stable_baselines3 import DQN as cls
        else:
            raise ValueError(f"unknown algorithm {algo!r}: one of {', '.join(ALGOS)}")
    except ImportError as e:
        raise RuntimeError("training needs stable-baselines3 and sb3-contrib: pip install 'regrasp-gym[train]'") from e
    return cls


def make_env(env_id: str, env_kwargs: dict | None = None, wrappers: tuple[Spec, ...] = ()):
    """One environment by id (registered by regrasp_gym), with its keyword arguments, inside ``wrappers``
    ((dotted class path, kwargs) pairs, imported here, so that they travel to subprocesses as plain data)."""
    import gymnasium as gym

    import regrasp_gym  # noqa: F401  (registers the ids)

    if env_id not in ENV_IDS:
        raise ValueError(f"unknown environment {env_id!r}: one of {', '.join(ENV_IDS)}")
    return wrap_env(gym.make(env_id, **dict(env_kwargs or {})), tuple(wrappers))


def make_vec_env(env_id: str, n_envs: int, seed: int, env_kwargs: dict | None = None, subprocess: bool = True,
                 wrappers: tuple[Spec, ...] = ()):
    """n_envs seeded copies of an environment (inside ``wrappers``, see make_env), each in its own process when
    ``subprocess`` (and n_envs > 1)."""
    from stable_baselines3.common.env_util import make_vec_env as sb3_make_vec_env
    from stable_baselines3.common.vec_env import DummyVecEnv, SubprocVecEnv

    vec_cls = SubprocVecEnv if subprocess and n_envs > 1 else DummyVecEnv
    kw = {"start_method": "spawn"} if vec_cls is SubprocVecEnv else {}
    make_kwargs = {"env_id": env_id, "env_kwargs": env_kwargs, **({"wrappers": tuple(wrappers)} if wrappers else {})}
    return sb3_make_vec_env(make_env, n_envs=n_envs, seed=seed, vec_env_cls=vec_cls, vec_env_kwargs=kw,
                            env_kwargs=make_kwargs)


def preprocess_vec_env(venv: VecEnv, entry: ZooEntry, evaluation: bool = False,
                       stats: str | Path | None = None) -> VecEnv:
    """A VecEnv inside the entry's VecNormalize (statistics loaded from ``stats`` when given) and VecFrameStack,
    in the zoo's order. For evaluation the statistics are frozen and rewards left as they are (SB3's eval
    callbacks copy the training statistics in before every evaluation)."""
    from stable_baselines3.common.vec_env import VecFrameStack, VecNormalize

    if entry.normalize is not None:
        if stats is not None:
            venv = VecNormalize.load(str(stats), venv)
            if evaluation:
                venv.training, venv.norm_reward = False, False
        else:
            kwargs = {**entry.normalize, **({"training": False, "norm_reward": False} if evaluation else {})}
            venv = VecNormalize(venv, **kwargs)
    if entry.frame_stack is not None:
        venv = VecFrameStack(venv, entry.frame_stack)
    return venv


# What tells the algorithms apart in a saved model's data (besides a masked policy class).
ALGO_KEYS = {"ppo": ("clip_range", "n_epochs"), "dqn": ("target_update_interval", "exploration_rate")}


def algo_from_zip(path: str | Path) -> str:
    """The algorithm of a saved SB3 model, read from the zip's ``data`` JSON (nothing is unpickled): a masked
    policy class is maskable_ppo, else PPO's or DQN's own hyperparameters tell; ValueError when they do not."""
    path = Path(path)
    hint = f"cannot tell the algorithm of {path.name}"
    try:
        with zipfile.ZipFile(path) as z:
            data = json.loads(z.read("data"))
    except (zipfile.BadZipFile, KeyError, ValueError, OSError):
        raise ValueError(f"{hint}: it is no SB3 model zip; name it after its algorithm ({', '.join(ALGOS)}_...) "
                         "or pass --algo") from None
    module = str((data.get("policy_class") or {}).get("__module__", "")) if isinstance(data, dict) else ""
    if "maskable" in module.lower():
        return "maskable_ppo"
    found = [a for a, keys in ALGO_KEYS.items() if all(k in data for k in keys)]
    if len(found) != 1:
        raise ValueError(f"{hint} from its data ({module or 'no policy class'}); pass --algo "
                         f"({', '.join(ALGOS)})")
    return found[0]


def load_model(path, algo: str | None = None):
    """A saved SB3 model; the algorithm is ``algo``, else the file name's prefix (``maskable_ppo_...``), else read
    from the zip (``algo_from_zip``)."""
    path = Path(path)
    if not path.exists():
        raise FileNotFoundError(f"no model at {path}")
    if algo is None:
        algo = next((a for a in sorted(ALGOS, key=len, reverse=True) if path.name.startswith(a)), None)
    if algo is None:
        algo = algo_from_zip(path)
    return algo_class(algo).load(path, device="cpu")


class ModelPolicy:
    """A trained SB3 model acting in one environment; masked models are given the environment's mask.

    ``env_wrappers`` ((dotted class path, kwargs) pairs) wrap the environment the policy must be run in,
    ``rollout_env``. Observations are normalised by ``normalizer`` (a VecNormalize, which need not have
    a VecEnv) and stacked ``frame_stack`` deep as SB3's VecFrameStack stacks them (zeros before the
    episode's first), so that the model sees what it saw in training. ``ModelPolicy.load`` reads all
    of that from the files saved with a model.
    """

    def __init__(self, model, env: gym.Env, deterministic: bool = True, normalizer=None,
                 frame_stack: int | None = None, env_wrappers: tuple[Spec, ...] = (), seed: int = 0):
        self.rollout_env = wrap_env(env, tuple(env_wrappers))
        self.model, self.env, self.deterministic = model, env.unwrapped, deterministic
        # Sampled actions come from this generator, not torch's global one: the same seed, the same episodes.
        self.rng = np.random.default_rng(seed)
        # Masked PPO's policies (its own, or one built on them, such as the candidate policy) take the mask.
        self.masked = any("Maskable" in c.__name__ for c in type(model.policy).__mro__)
        self.normalizer = normalizer
        self.stack = None
        if frame_stack is not None:
            from stable_baselines3.common.vec_env.stacked_observations import (
                StackedObservations,
            )

            self.stack = StackedObservations(1, frame_stack, self.rollout_env.observation_space)
        self.episode = None  # the environment's episode the stack holds

    @classmethod
    def load(cls, path: str | Path, env: gym.Env, algo: str | None = None, deterministic: bool = True,
             seed: int = 0) -> ModelPolicy:
        """A saved model (see load_model) as a policy in ``env``, with the preprocessing it was trained with: the
        entry saved beside it (OUT/config.yml, or the zoo's <run>/<env_id>/config.yml) and its VecNormalize
        statistics (see agents.zoo.saved_stats)."""
        path = Path(path)
        model = load_model(path, algo)
        spec = env.spec or env.unwrapped.spec
        env_id = spec.id if spec is not None else ""
        raw = saved_entry(path, env_id)
        entry = read_entry(raw) if raw is not None else ZooEntry()
        stats = saved_stats(path, env_id)
        normalizer = None
        if stats is not None and (raw is None or entry.normalize is not None):  # the entry says, when there is one
            with open(stats, "rb") as f:
                normalizer = pickle.load(f)  # as VecNormalize.load does, without a VecEnv to attach
        elif entry.normalize is not None:
            raise FileNotFoundError(f"{path.name} was trained with normalize but no vecnormalize.pkl is beside it")
        return cls(model, env, deterministic, normalizer, entry.frame_stack, entry.env_wrappers, seed)

    def preprocess(self, observation, episode_start: bool | None = None):
        """The observation as the model sees it: normalised, and stacked with the episode's earlier ones (a new
        stack when ``episode_start``, or, when that is not given, when the environment has begun an episode)."""
        if self.normalizer is not None:
            observation = self.normalizer.normalize_obs(observation)
        if self.stack is None:
            return observation
        batch = {k: np.asarray(v)[None] for k, v in observation.items()} if isinstance(observation, dict) \
            else np.asarray(observation)[None]
        episode = getattr(self.env, "episode", None)
        new = episode_start if episode_start is not None else (self.episode is None or episode != self.episode)
        if new:
            stacked = self.stack.reset(batch)
        else:
            stacked, _ = self.stack.update(batch, np.zeros(1, bool), [{}])
        self.episode = episode
        return {k: v[0].copy() for k, v in stacked.items()} if isinstance(stacked, dict) else stacked[0].copy()

    def predict(self, observation, state=None, episode_start=None, deterministic: bool | None = None):
        """The model's action (int) for an observation, and the unchanged state."""
        det = self.deterministic if deterministic is None else deterministic
        kw = {"action_masks": self.env.action_masks()} if self.masked else {}
        start = None if episode_start is None else bool(np.asarray(episode_start).reshape(-1)[0])
        observation = self.preprocess(observation, start)
        if not det:
            return self._sample(observation, kw.get("action_masks")), state
        action, _ = self.model.predict(observation, deterministic=True, **kw)
        return int(np.asarray(action).reshape(-1)[0]), state

    def _sample(self, observation, mask) -> int:
        import torch

        policy = self.model.policy
        if not hasattr(policy, "get_distribution"):
            raise ValueError(f"{type(self.model).__name__}'s policy has no action distribution to sample; "
                             f"evaluate it deterministically")
        with torch.no_grad():
            obs, _ = policy.obs_to_tensor(observation)
            dist = policy.get_distribution(obs, action_masks=mask) if mask is not None else policy.get_distribution(obs)
            probs = dist.distribution.probs[0].double().cpu().numpy()
        return int(self.rng.choice(len(probs), p=probs / probs.sum()))
