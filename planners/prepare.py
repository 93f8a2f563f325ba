"""Per-object precomputation, cached on disk: grasps and placements of an object."""

from __future__ import annotations

from dataclasses import asdict, dataclass

from .cache import cached
from .grasps import GraspParams, GraspSet, plan_grasps
from .kinematics import RobotModel, shared_robot
from .objects import ObjectModel, load_object
from .placements import PlacementParams, PlacementSet, plan_placements
from .progress import ticking


@dataclass(frozen=True)
class PreparedObject:
    """An object with its grasps (object frame) and stable placements."""

    object: ObjectModel
    grasps: GraspSet
    placements: PlacementSet
    loaded: bool  # whether both came from the disk cache


def prepare_object(obj: ObjectModel | str, grasp_params: GraspParams | None = None,
                   placement_params: PlacementParams | None = None, robot: RobotModel | None = None) -> PreparedObject:
    """Grasps and placements of an object (a model, built-in name or mesh path), from the cache when valid.

    The grasps are the robot's gripper's (default: the shared HiroNX model), so its digest is part of the key.
    """
    from .collision import CollisionModel

    if not isinstance(obj, ObjectModel):
        obj = load_object(obj)
    robot = robot or shared_robot()
    gp = grasp_params or GraspParams()
    pp = placement_params or PlacementParams()
    key = {**asdict(gp), "robot": robot.digest}

    def grasps_of() -> dict:
        with ticking(f"{obj.name}: planning grasps ({len(obj.mesh.faces):,} triangles, {len(obj.pieces)} convex "
                     "pieces; cached once done)"):
            return plan_grasps(obj, gp, CollisionModel(robot, table=False)).to_arrays()

    g_arrays, g_loaded = cached("grasps", obj.digest, key, grasps_of)
    grasps = GraspSet.from_arrays(g_arrays)
    p_arrays, p_loaded = cached("placements", obj.digest, {**asdict(pp), **key},
                                lambda: plan_placements(obj, grasps, pp, robot).to_arrays())
    return PreparedObject(obj, grasps, PlacementSet.from_arrays(p_arrays), g_loaded and p_loaded)
