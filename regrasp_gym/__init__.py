"""Gymnasium environments for single-arm and dual-arm regrasp with a HiroNX in pybullet.

Importing the package registers ``SingleArmRegrasp-v0`` and ``DualArmRegrasp-v0``;
``gymnasium.make("regrasp_gym:SingleArmRegrasp-v0")`` imports it for you.
"""

from gymnasium.envs.registration import register, registry

__all__ = ["Camera", "Contact", "World", "RegraspEnv", "SingleArmRegrasp", "DualArmRegrasp", "RecordVideo"]
from planners import __version__  # noqa: E402  (the one version string)

MAX_EPISODE_STEPS = 16

for _id, _entry in (("SingleArmRegrasp-v0", "regrasp_gym.env:SingleArmRegrasp"),
                    ("DualArmRegrasp-v0", "regrasp_gym.env:DualArmRegrasp")):
    if _id not in registry:
        register(id=_id, entry_point=_entry, max_episode_steps=MAX_EPISODE_STEPS)


def __getattr__(name: str):
    # pybullet is imported on first use, so that commands without a simulator stay quiet and quick.
    if name in ("Camera", "Contact", "World"):
        from . import world

        return getattr(world, name)
    if name in ("RegraspEnv", "SingleArmRegrasp", "DualArmRegrasp"):
        from . import env

        return getattr(env, name)
    if name == "RecordVideo":
        from .video import RecordVideo

        return RecordVideo
    raise AttributeError(f"module 'regrasp_gym' has no attribute {name!r}")
