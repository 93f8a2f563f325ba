"""The regrasp planning library: robot model, kinematics, collision checking, and planners.

numpy, scipy and python-fcl (numba for small IK batches); it never imports a simulator.
"""

from .collision import CollisionModel
from .description import ARMS, RobotDescription
from .dual import DualArmPlanner, MixedPlanner
from .kinematics import ArmKinematics, IKResult, RobotModel, mirror_configuration
from .prepare import prepare_object
from .regrasp import RegraspParams, SingleArmPlanner
from .registry import PLANNERS, Planner, make_planner
from .resources import asset_path, assets_dir
from .scene import PlanningScene
from .tasks import Plan, Step, Task

__all__ = ["ARMS", "PLANNERS", "ArmKinematics", "CollisionModel", "DualArmPlanner", "IKResult", "MixedPlanner", "Plan",
           "Planner", "PlanningScene", "RegraspParams", "RobotDescription", "RobotModel", "SingleArmPlanner", "Step",
           "Task", "asset_path", "assets_dir", "make_planner", "mirror_configuration", "prepare_object"]
__version__ = "0.1.0"
