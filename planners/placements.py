"""Stable placements on a table and the grasps usable at each (paper IV-B1).

A placement is a facet of the object's convex hull standing on the table. It is stable when
the centre of mass projects inside the facet, with a margin: the distance from the
projection to the facet's boundary over the centre of mass's height must reach a
threshold. Each placement keeps the grasps whose gripper stays above the table.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.spatial import ConvexHull

from .facets import cluster_facets, plane_basis
from .grasps import GraspSet
from .gripper import Gripper
from .kinematics import shared_robot
from .objects import ObjectModel


@dataclass(frozen=True)
class PlacementParams:
    """Placement planning parameters."""

    min_stability: float = 0.1  # distance to the facet boundary / centre-of-mass height
    facet_tolerance: float = 1e-3  # radians; hull facets are planar, so merge only coplanar faces
    table_clearance: float = 0.002  # metres the gripper must stay above the table


@dataclass(frozen=True)
class PlacementSet:
    """Stable placements as arrays over P placements, most stable first.

    ``poses`` map the object frame into the placement frame: the table top is z = 0 and
    the centre of mass lies above the origin, so a yaw about z turns the object in place.
    ``grasps[k]`` indexes the GraspSet entries usable at placement k.
    """

    poses: np.ndarray  # (P, 4, 4)
    stability: np.ndarray  # (P,)
    normals: np.ndarray  # (P, 3) the standing facet's outward normal, object frame
    grasps: tuple  # (P,) arrays of grasp indices

    def __len__(self) -> int:
        return len(self.stability)

    def grasp_poses(self, k: int, grasps: GraspSet) -> np.ndarray:
        """TCP poses (G, 4, 4) of placement k's grasps, in the placement frame."""
        return self.poses[k] @ grasps.poses[self.grasps[k]]

    def to_arrays(self) -> dict[str, np.ndarray]:
        counts = np.array([len(g) for g in self.grasps], dtype=np.int64)
        flat = np.concatenate(self.grasps) if len(self.grasps) else np.zeros(0, np.int64)
        return {"poses": self.poses, "stability": self.stability, "normals": self.normals,
                "grasp_counts": counts, "grasp_index": flat.astype(np.int64)}

    @classmethod
    def from_arrays(cls, a) -> PlacementSet:
        counts = np.asarray(a["grasp_counts"])
        flat = np.asarray(a["grasp_index"])
        if counts.sum() != len(flat) or np.any(counts < 0):
            raise ValueError("placement arrays are inconsistent")
        splits = np.split(flat, np.cumsum(counts)[:-1]) if len(counts) else []
        return cls(np.asarray(a["poses"]), np.asarray(a["stability"]), np.asarray(a["normals"]), tuple(splits))


def stable_placements(obj: ObjectModel, params: PlacementParams | None = None):
    """Candidate placements from the hull: (poses (P, 4, 4), stability (P,), normals (P, 3)), all facets."""
    params = params or PlacementParams()
    hull = obj.convex_hull
    facets = cluster_facets(hull, params.facet_tolerance)
    com = obj.center_mass
    poses, scores, normals = [], [], []
    for k, faces in enumerate(facets.faces):
        n = facets.normals[k]
        pts = hull.vertices[np.unique(hull.faces[faces])]
        o = facets.origins[k]
        height = float((com - o) @ -n)
        if height <= 0:
            continue
        basis = plane_basis(n, pts)
        uv = (pts - o) @ basis.T
        c = (com - o) @ basis.T
        poly = ConvexHull(uv)
        # Inside a convex polygon every edge's half-plane holds the point; the distance to
        # the boundary is the smallest of those edge distances.
        dist = -float((poly.equations[:, :2] @ c + poly.equations[:, 2]).max())
        poses.append(_placement_pose(n, basis, com, o))
        scores.append(dist / height)
        normals.append(n)
    return np.array(poses), np.array(scores), np.array(normals)


def _placement_pose(n, basis, com, origin) -> np.ndarray:
    """Object frame to placement frame: facet down on z = 0, centre of mass over the origin."""
    # Rows: the new x, y, z axes in object coordinates. The facet's first principal axis
    # becomes x and its outward normal -z.
    R = np.stack([basis[0], np.cross(-n, basis[0]), -n])
    T = np.eye(4)
    T[:3, :3] = R
    p = R @ com
    T[:3, 3] = [-p[0], -p[1], -(R @ origin)[2]]
    return T


def gripper_corners(poses: np.ndarray, jaw: np.ndarray, gripper: Gripper) -> np.ndarray:
    """Corners (N, 8 * S, 3) of the gripper's box shapes at TCP poses (N, 4, 4) with jaw widths (N,)."""
    local = gripper.box_poses(jaw)
    half = gripper.box_halves  # (S, 3)
    signs = np.array([[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)], float)
    corners = np.einsum("sk,ck->sck", half, signs)  # (S, 8, 3) in each shape's frame
    shape_poses = poses[:, None] @ local  # (N, S, 4, 4)
    world = np.einsum("nsij,scj->nsci", shape_poses[..., :3, :3], corners) + shape_poses[:, :, None, :3, 3]
    return world.reshape(len(poses), -1, 3)


def plan_placements(obj: ObjectModel, grasps: GraspSet, params: PlacementParams | None = None,
                    robot=None) -> PlacementSet:
    """Stable placements, most stable first, each with the grasps that clear the table.

    The gripper must clear it both open for the approach (the grasp's opening) and closed on
    the object: the linkage carries the fingertips deeper as the jaw closes.
    """
    params = params or PlacementParams()
    poses, scores, normals = stable_placements(obj, params)
    if not len(scores):
        return PlacementSet(np.zeros((0, 4, 4)), np.zeros(0), np.zeros((0, 3)), ())
    keep = scores >= params.min_stability
    poses, scores, normals = poses[keep], scores[keep], normals[keep]
    # Most stable first; ties in a fixed order (by normal) so that results are reproducible.
    order = np.lexsort((normals[:, 2], normals[:, 1], normals[:, 0], -np.round(scores, 9)))
    poses, scores, normals = poses[order], scores[order], normals[order]
    gripper = (robot or shared_robot()).gripper("right")  # the hands are alike
    usable = []
    for T in poses:
        if not len(grasps):
            usable.append(np.zeros(0, np.int64))
            continue
        low = np.minimum(*(gripper_corners(T @ grasps.poses, jaw, gripper)[..., 2].min(1)
                           for jaw in (grasps.opening, grasps.jaw)))
        usable.append(np.flatnonzero(low >= params.table_clearance))
    return PlacementSet(poses, scores, normals, tuple(usable))
