"""Gymnasium environments for single-arm and dual-arm regrasp with a HiroNX in pybullet."""

__all__ = ["Camera", "Contact", "World"]
__version__ = "0.1.0"


def __getattr__(name: str):
    # pybullet is imported on first use, so that commands without a simulator stay quiet and quick.
    if name in __all__:
        from . import world

        return getattr(world, name)
    raise AttributeError(f"module 'regrasp_gym' has no attribute {name!r}")
