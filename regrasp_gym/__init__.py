"""Gymnasium environments for single-arm and dual-arm regrasp with a HiroNX in pybullet."""

from .world import Camera, Contact, World

__all__ = ["Camera", "Contact", "World"]
__version__ = "0.1.0"
