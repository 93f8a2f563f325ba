"""Stable-Baselines3 on the regrasp environments: the algorithms, their environments, and trained models as policies.

Masked PPO (sb3-contrib) reads the environments' ``action_masks()``; PPO and DQN see the
whole action space and learn from the failure penalty that an infeasible action costs.
A trained model becomes a policy with the experts' ``predict`` (``ModelPolicy``), so that
``agents.experts.rollout`` and ``train/evaluate.py`` treat learned and planned policies alike.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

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


def make_env(env_id: str, env_kwargs: dict | None = None):
    """One environment by id (registered by regrasp_gym), with its keyword arguments."""
    import gymnasium as gym

    import regrasp_gym  # noqa: F401  (registers the ids)

    if env_id not in ENV_IDS:
        raise ValueError(f"unknown environment {env_id!r}: one of {', '.join(ENV_IDS)}")
    return gym.make(env_id, **dict(env_kwargs or {}))


def make_vec_env(env_id: str, n_envs: int, seed: int, env_kwargs: dict | None = None, subprocess: bool = True):
    """n_envs seeded copies of an environment, each in its own process when ``subprocess`` (and n_envs > 1)."""
    from stable_baselines3.common.env_util import make_vec_env as sb3_make_vec_env
    from stable_baselines3.common.vec_env import DummyVecEnv, SubprocVecEnv

    vec_cls = SubprocVecEnv if subprocess and n_envs > 1 else DummyVecEnv
    kw = {"start_method": "spawn"} if vec_cls is SubprocVecEnv else {}
    return sb3_make_vec_env(make_env, n_envs=n_envs, seed=seed, vec_env_cls=vec_cls, vec_env_kwargs=kw,
                            env_kwargs={"env_id": env_id, "env_kwargs": env_kwargs})


def load_model(path, algo: str | None = None):
    """A saved SB3 model; the algorithm is read from ``algo`` or from the file name's prefix (``maskable_ppo_...``)."""
    path = Path(path)
    if not path.exists():
        raise FileNotFoundError(f"no model at {path}")
    if algo is None:
        algo = next((a for a in sorted(ALGOS, key=len, reverse=True) if path.name.startswith(a)), None)
        if algo is None:
            raise ValueError(f"cannot tell the algorithm of {path.name}: its name must start with one of "
                             f"{', '.join(ALGOS)}")
    return algo_class(algo).load(path, device="cpu")


class ModelPolicy:
    """A trained SB3 model acting in one environment; masked models are given the environment's mask."""

    def __init__(self, model, env, deterministic: bool = True):
        self.model, self.env, self.deterministic = model, env.unwrapped, deterministic
        self.masked = "Maskable" in type(model.policy).__name__

    def predict(self, observation, state=None, episode_start=None, deterministic: bool | None = None):
        """The model's action (int) for an observation, and the unchanged state."""
        det = self.deterministic if deterministic is None else deterministic
        kw = {"action_masks": self.env.action_masks()} if self.masked else {}
        action, _ = self.model.predict(observation, deterministic=det, **kw)
        return int(np.asarray(action).reshape(-1)[0]), state
