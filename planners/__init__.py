"""The regrasp planning library: robot model, kinematics, collision checking, and planners.

Pure numpy/scipy/python-fcl; it never imports a simulator.
"""

from .collision import CollisionModel
from .kinematics import ArmKinematics, IKResult, RobotModel, mirror_configuration
from .resources import asset_path, assets_dir

__all__ = ["ArmKinematics", "CollisionModel", "IKResult", "RobotModel", "asset_path", "assets_dir",
           "mirror_configuration"]
__version__ = "0.1.0"
