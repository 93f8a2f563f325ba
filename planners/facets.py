"""Facet clustering: a mesh's nearly coplanar adjacent triangles merged into facets."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import trimesh


@dataclass(frozen=True)
class Facets:
    """Facets of a mesh as arrays: member faces, area-weighted unit normal, area (m^2)."""

    faces: list  # (K,) arrays of face indices
    normals: np.ndarray  # (K, 3) outward unit normals
    areas: np.ndarray  # (K,) square metres
    origins: np.ndarray  # (K, 3) area-weighted centroid of each facet


def cluster_facets(mesh: trimesh.Trimesh, tolerance: float) -> Facets:
    """Merge adjacent faces whose normals are within ``tolerance`` radians of a facet's seed.

    Region growing from the largest remaining face keeps every facet within the tolerance
    of one direction, so a finely tessellated curved surface becomes strips, not one
    facet. Facets come sorted by area, largest first.
    """
    normals = np.asarray(mesh.face_normals)
    areas = np.asarray(mesh.area_faces)
    neighbours = [[] for _ in range(len(mesh.faces))]
    for a, b in mesh.face_adjacency:
        neighbours[a].append(b)
        neighbours[b].append(a)
    cos_tol = np.cos(tolerance)
    label = np.full(len(mesh.faces), -1)
    groups = []
    for seed in np.lexsort((np.arange(len(areas)), -areas)):
        if label[seed] >= 0:
            continue
        k = len(groups)
        label[seed] = k
        members, frontier = [seed], [seed]
        while frontier:
            f = frontier.pop()
            for g in neighbours[f]:
                if label[g] < 0 and normals[g] @ normals[seed] >= cos_tol:
                    label[g] = k
                    members.append(g)
                    frontier.append(g)
        groups.append(np.array(sorted(members)))
    centroids = mesh.triangles_center
    n = np.array([(normals[g] * areas[g, None]).sum(0) for g in groups])
    n /= np.linalg.norm(n, axis=1, keepdims=True)
    area = np.array([areas[g].sum() for g in groups])
    origin = np.array([(centroids[g] * areas[g, None]).sum(0) / areas[g].sum() for g in groups])
    order = np.lexsort((np.arange(len(groups)), -area))
    return Facets([groups[i] for i in order], n[order], area[order], origin[order])


def plane_basis(normal: np.ndarray, points: np.ndarray) -> np.ndarray:
    """(2, 3) orthonormal in-plane axes of a facet: its points' principal axes, deterministic signs."""
    centred = points - points.mean(0)
    flat = centred - np.outer(centred @ normal, normal)
    _, _, vt = np.linalg.svd(flat, full_matrices=True)
    e1 = vt[0] - (vt[0] @ normal) * normal
    if np.linalg.norm(e1) < 1e-9:  # degenerate: any perpendicular
        e1 = np.cross(normal, [1.0, 0, 0] if abs(normal[0]) < 0.9 else [0, 1.0, 0])
    e1 /= np.linalg.norm(e1)
    # Fix the sign so that the axes do not depend on the SVD's arbitrary choice.
    k = int(np.argmax(np.abs(e1)))
    e1 *= np.sign(e1[k])
    e2 = np.cross(normal, e1)
    return np.stack([e1, e2])
