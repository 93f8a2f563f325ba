"""Antipodal grasp planning for the parallel-jaw gripper, in the object frame (paper IV-A).

1. Cluster the mesh into facets (nearly coplanar adjacent triangles).
2. Sample contact points on a grid along each facet's principal axes, away from its edges
   (on a facet too thin for the margin, as far from its edges as the facet allows).
3. Pair each sample with the surface points straight across (ray cast against the mesh)
   whose normal lies within the friction cone about the contact axis (so faces a few
   degrees from parallel, as drafted CAD parts have, still pair) and whose distance fits
   the jaw.
4. Keep pairs that resist torque (the contact axis passes near the centre of mass) and are
   in force closure with Coulomb friction, scored by the epsilon (wrench-space ball) quality.
5. Turn each pair into hands rotated about the contact axis and at several depths along
   it: the contacts may lie anywhere on the pads, from their palm end to the fingertips
   (the pads' position at each jaw width comes from the gripper's linkage). Drop the hands
   that collide with the object (the gripper's own URDF shapes, jaw open by its approach
   clearance) and the duplicates (the jaw is symmetric: a hand turned half a turn about its
   approach is the same hand). The best quality comes first.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass

import numpy as np
from scipy.spatial import ConvexHull, QhullError

from .facets import cluster_facets, plane_basis
from .gripper import Gripper
from .objects import ObjectModel


@dataclass(frozen=True)
class GraspParams:
    """Grasp planning parameters (metres, radians)."""

    step: float = 0.01  # contact sampling grid step (the paper's)
    margin: float = 0.001  # closest a contact may be to its facet's edge, where the facet is wide enough
    facet_tolerance: float = 0.1  # normals within this of a facet's seed merge into it
    friction: float = 0.5  # Coulomb friction coefficient: the friction cone's half angle is atan(friction)
    min_quality: float = 0.02  # smallest epsilon quality kept
    max_torque_ratio: float = 0.6  # contact axis to centre of mass, over the object's radius
    rotations: int = 8  # hands about each contact axis, evenly spaced (the paper's)
    depths: tuple = (0.0, 1.0)  # where on the pads the contacts go: -1 palm end, 0 centre, 1 fingertip end
    collision_margin: float = 0.002  # the open hand must stay this far from the object
    patch_radius: float = 0.004  # radius of each finger's contact patch, for the quality; it stays on the pad
    cone_edges: int = 4  # friction cone discretisation (edges per cone)
    same_position: float = 0.001  # hands nearer than this (m) ...
    same_angle: float = 0.05  # ... and turned less than this (rad) from each other are one hand

    def __post_init__(self):
        positive = ("step", "rotations", "cone_edges", "friction", "same_position", "same_angle")
        for k, v in asdict(self).items():
            if k == "depths":
                d = np.asarray(v, dtype=float)
                if d.ndim != 1 or not len(d) or not np.all(np.isfinite(d)) or np.any(np.abs(d) > 1):
                    raise ValueError(f"grasp parameter depths must be numbers in [-1, 1], got {v}")
            elif not np.isfinite(v) or v < 0 or (k in positive and v <= 0):
                raise ValueError(f"grasp parameter {k} must be a positive number, got {v}")


@dataclass(frozen=True)
class GraspSet:
    """Grasps in the object frame, as arrays over N grasps, the best quality first.

    ``poses`` are TCP poses (x: approach, y: closing direction), ``jaw`` the contact widths
    (m), ``opening`` the width the jaw opens to while the hand approaches or leaves (m),
    ``contacts`` and ``normals`` the two contact points and their outward surface normals,
    ``quality`` the epsilon quality of the contact pair, ``pair`` its index.
    """

    poses: np.ndarray  # (N, 4, 4)
    jaw: np.ndarray  # (N,)
    opening: np.ndarray  # (N,)
    contacts: np.ndarray  # (N, 2, 3)
    normals: np.ndarray  # (N, 2, 3)
    quality: np.ndarray  # (N,)
    pair: np.ndarray  # (N,)

    FIELDS = ("poses", "jaw", "opening", "contacts", "normals", "quality", "pair")

    def __len__(self) -> int:
        return len(self.jaw)

    def to_arrays(self) -> dict[str, np.ndarray]:
        return {f: getattr(self, f) for f in self.FIELDS}

    @classmethod
    def from_arrays(cls, a) -> GraspSet:
        return cls(*(np.asarray(a[f]) for f in cls.FIELDS))

    @classmethod
    def empty(cls) -> GraspSet:
        return cls(np.zeros((0, 4, 4)), np.zeros(0), np.zeros(0), np.zeros((0, 2, 3)), np.zeros((0, 2, 3)),
                   np.zeros(0), np.zeros(0, int))


# -- sampling -------------------------------------------------------------------------------
def sample_contacts(obj: ObjectModel, params: GraspParams, facets=None) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Contact candidates: points (M, 3) on the surface, their facet's normal (M, 3), facet index (M,).

    The facet's normal, not the triangle's, stands for the surface there: on a finely
    tessellated curve it points through the curve's axis, so pairs become diameters.
    A facet narrower than twice the margin (a tube's thin end ring, a fillet's strip) keeps
    the samples at least half as far from its edges as its widest point allows, and one
    that the grid misses altogether is sampled at its triangles' centroids instead, at most
    one per grid step.
    """
    mesh = obj.mesh
    facets = facets or cluster_facets(mesh, params.facet_tolerance)
    tri = mesh.triangles
    pts, nrm, fid = [], [], []
    for k, faces in enumerate(facets.faces):
        n = facets.normals[k]
        corners = mesh.vertices[np.unique(mesh.faces[faces])]
        basis = plane_basis(n, corners)
        o = facets.origins[k]
        uv = (corners - o) @ basis.T
        lo, hi = uv.min(0), uv.max(0)
        ticks = [_ticks(lo[i], hi[i], params.step) for i in range(2)]
        g = np.stack(np.meshgrid(*ticks, indexing="ij"), -1).reshape(-1, 2)
        # Which facet triangle holds each grid point (in the plane), and the surface point.
        t2 = ((tri[faces] - o) @ basis.T)  # (F, 3, 2)
        bary, inside = _barycentric(g, t2)
        hit = inside.any(1)
        edges = (_boundary_edges(mesh, faces) - o) @ basis.T
        centroids = t2.mean(axis=1)
        d_centroid = _segment_distance(centroids, edges)
        if hit.any():
            which = np.argmax(inside, axis=1)[hit]
            p = np.einsum("mk,mkd->md", bary[hit, which], tri[faces][which])
            d = _segment_distance(g[hit], edges)
        else:  # a facet thinner than the grid: its centroids, one per grid cell
            cell = np.floor((centroids - lo) / params.step).astype(np.int64)
            _, first = np.unique(cell, axis=0, return_index=True)
            first = np.sort(first)
            p = tri[faces][first].mean(axis=1)
            d = d_centroid[first]
        widest = max(float(d.max()), float(d_centroid.max()))
        keep = d >= min(params.margin, 0.5 * widest)
        pts.append(p[keep])
        nrm.append(np.broadcast_to(n, (int(keep.sum()), 3)))
        fid.append(np.full(int(keep.sum()), k))
    if not pts:
        return np.zeros((0, 3)), np.zeros((0, 3)), np.zeros(0, int)
    return np.concatenate(pts), np.concatenate(nrm), np.concatenate(fid)


def _ticks(lo: float, hi: float, step: float) -> np.ndarray:
    """Grid values every step, centred on [lo, hi]."""
    k = int(np.floor((hi - lo) / step / 2 + 1e-9))
    return 0.5 * (lo + hi) + step * np.arange(-k, k + 1)


def _barycentric(p: np.ndarray, t: np.ndarray):
    """Barycentric coordinates (M, F, 3) of 2D points p (M, 2) in triangles t (F, 3, 2), and insideness."""
    a, b, c = t[:, 0], t[:, 1], t[:, 2]
    v0, v1 = b - a, c - a
    den = v0[:, 0] * v1[:, 1] - v1[:, 0] * v0[:, 1]
    den = np.where(np.abs(den) < 1e-18, 1e-18, den)
    v2 = p[:, None, :] - a[None]
    l1 = (v2[..., 0] * v1[:, 1] - v1[:, 0] * v2[..., 1]) / den
    l2 = (v0[:, 0] * v2[..., 1] - v2[..., 0] * v0[:, 1]) / den
    bary = np.stack([1 - l1 - l2, l1, l2], -1)
    return bary, np.all(bary >= -1e-9, axis=-1)


def _boundary_edges(mesh, faces: np.ndarray) -> np.ndarray:
    """(E, 2, 3) edges of a facet that border faces outside it (or nothing)."""
    e = np.sort(mesh.faces[faces][:, [[0, 1], [1, 2], [2, 0]]].reshape(-1, 2), axis=1)
    uniq, count = np.unique(e, axis=0, return_counts=True)
    return mesh.vertices[uniq[count == 1]]


def _segment_distance(p: np.ndarray, seg: np.ndarray, block: int = 1 << 20) -> np.ndarray:
    """Smallest distance (M,) from 2D points (M, 2) to 2D segments (E, 2, 2), same units.

    Points go in chunks of about ``block`` point-segment pairs, so that a finely tessellated
    facet (tens of thousands of triangles and edges) stays within tens of megabytes.
    """
    if len(seg) == 0:
        return np.full(len(p), np.inf)
    a, b = seg[:, 0], seg[:, 1]
    ab = b - a
    den = np.maximum((ab * ab).sum(1), 1e-18)
    out = np.empty(len(p))
    step = max(1, block // len(seg))
    for s in range(0, len(p), step):
        m = p[s:s + step, None]  # (m, 1, 2)
        t = np.clip(np.einsum("med,ed->me", m - a, ab) / den, 0, 1)
        out[s:s + step] = np.sqrt(((m - (a + t[..., None] * ab)) ** 2).sum(-1)).min(1)
    return out


def cast_rays(triangles: np.ndarray, origins: np.ndarray, directions: np.ndarray, chunk: int = 256):
    """All hits of rays on triangles (Moller-Trumbore): (ray index, triangle index, distance) arrays."""
    v0 = triangles[:, 0]
    e1, e2 = triangles[:, 1] - v0, triangles[:, 2] - v0
    out_r, out_t, out_d = [], [], []
    for s in range(0, len(origins), chunk):
        o, d = origins[s:s + chunk], directions[s:s + chunk]
        pv = np.cross(d[:, None], e2[None])
        det = np.einsum("rtk,tk->rt", pv, e1)
        ok = np.abs(det) > 1e-15
        inv = np.where(ok, 1.0 / np.where(ok, det, 1.0), 0.0)
        tv = o[:, None] - v0[None]
        u = np.einsum("rtk,rtk->rt", tv, pv) * inv
        qv = np.cross(tv, e1[None])
        v = np.einsum("rk,rtk->rt", d, qv) * inv
        dist = np.einsum("tk,rtk->rt", e2, qv) * inv
        hit = ok & (u >= -1e-12) & (v >= -1e-12) & (u + v <= 1 + 1e-12) & (dist > 1e-7)
        r, t = np.nonzero(hit)
        out_r.append(r + s)
        out_t.append(t)
        out_d.append(dist[r, t])
    return np.concatenate(out_r), np.concatenate(out_t), np.concatenate(out_d)


def antipodal_pairs(obj: ObjectModel, params: GraspParams, points, normals, stroke: float, facets=None):
    """Contact pairs (P, 2, 3), their facet normals (P, 2, 3) and widths (P,) from sampled points.

    Each sample's ray goes straight into the solid along its inward normal; where it leaves
    the solid, the surface there must face back along the ray within the friction cone
    (half angle atan(friction)), and the two contacts must fit a jaw of ``stroke`` (m).
    """
    mesh = obj.mesh
    facets = facets or cluster_facets(mesh, params.facet_tolerance)
    facet_of = np.empty(len(mesh.faces), int)
    for k, faces in enumerate(facets.faces):
        facet_of[faces] = k
    d = -normals
    ray, face, dist = cast_rays(mesh.triangles, points - 1e-9 * normals, d)
    fn = facets.normals[facet_of[face]]
    # Exits from the solid along the ray, facing the first contact within the cone, and within the jaw.
    exit_ = np.einsum("mk,mk->m", fn, d[ray]) >= 1.0 / np.hypot(1.0, params.friction)
    fits = dist <= stroke + 1e-9
    sel = exit_ & fits
    ray, face, dist = ray[sel], face[sel], dist[sel]
    # A ray through an edge or a vertex hits every face there: keep one hit per place.
    _, first = np.unique(np.stack([ray, np.round(dist / 1e-7)], 1), axis=0, return_index=True)
    ray, face, dist = ray[first], face[first], dist[first]
    p = points[ray]
    q = p + d[ray] * dist[:, None]
    contacts = np.stack([p, q], 1)
    nrm = np.stack([normals[ray], fn[sel][first]], 1)
    return contacts, nrm, dist


# -- quality ----------------------------------------------------------------------------------
def torque_ratio(obj: ObjectModel, contacts: np.ndarray) -> np.ndarray:
    """Distance (P,) from the centre of mass to each contact axis, over the object's radius."""
    com = obj.center_mass
    radius = np.linalg.norm(obj.mesh.vertices - com, axis=1).max()
    a = contacts[:, 1] - contacts[:, 0]
    a /= np.linalg.norm(a, axis=1, keepdims=True)
    r = com - contacts[:, 0]
    perp = r - np.einsum("pk,pk->p", r, a)[:, None] * a
    return np.linalg.norm(perp, axis=1) / radius


def epsilon_quality(obj: ObjectModel, contacts: np.ndarray, normals: np.ndarray, params: GraspParams) -> np.ndarray:
    """Epsilon quality (P,): radius of the largest origin-centred ball in the grasp wrench space.

    Each finger presses a small patch (points on a circle of ``patch_radius`` about the
    contact) with unit normal force; each patch point carries a friction cone of
    ``friction``, discretised into ``cone_edges`` edges. Torques are about the centre of
    mass, divided by the object's radius so that forces and torques weigh alike.
    A pair that is not in force closure scores 0.
    """
    com = obj.center_mass
    radius = np.linalg.norm(obj.mesh.vertices - com, axis=1).max()
    phi = 2 * np.pi * np.arange(params.cone_edges) / params.cone_edges
    psi = 2 * np.pi * np.arange(4) / 4
    out = np.zeros(len(contacts))
    for i in range(len(contacts)):
        wrenches = []
        for c, n in zip(contacts[i], normals[i]):
            inward = -n / np.linalg.norm(n)
            t1 = np.cross(inward, [1.0, 0, 0] if abs(inward[0]) < 0.9 else [0, 1.0, 0])
            t1 /= np.linalg.norm(t1)
            t2 = np.cross(inward, t1)
            pts = c + params.patch_radius * (np.cos(psi)[:, None] * t1 + np.sin(psi)[:, None] * t2)
            f = inward + params.friction * (np.cos(phi)[:, None] * t1 + np.sin(phi)[:, None] * t2)
            f /= np.linalg.norm(f, axis=1, keepdims=True)
            for pt in pts:
                tau = np.cross(pt - com, f) / radius
                wrenches.append(np.concatenate([f, tau], 1))
        w = np.concatenate(wrenches)
        try:
            hull = ConvexHull(w, qhull_options="QJ")  # joggled input: the cones' symmetry slows exact qhull
        except QhullError:  # degenerate (flat) wrench set: no closure
            continue
        offsets = hull.equations[:, -1]
        if np.all(offsets < 0):
            out[i] = float(-offsets.max())
    return out


# -- hands ------------------------------------------------------------------------------------
def hand_poses(contacts: np.ndarray, rotations: int) -> np.ndarray:
    """TCP poses (P, rotations, 4, 4): centred between the contacts, closing along them."""
    y = contacts[:, 1] - contacts[:, 0]
    y /= np.linalg.norm(y, axis=1, keepdims=True)
    ref = np.where(np.abs(y[:, [0]]) < 0.9, [[1.0, 0, 0]], [[0, 1.0, 0]])
    u = np.cross(y, ref)
    u /= np.linalg.norm(u, axis=1, keepdims=True)
    v = np.cross(y, u)
    ang = 2 * np.pi * np.arange(rotations) / rotations
    x = np.cos(ang)[None, :, None] * u[:, None] + np.sin(ang)[None, :, None] * v[:, None]
    yy = np.broadcast_to(y[:, None], x.shape)
    z = np.cross(x, yy)
    T = np.zeros(x.shape[:2] + (4, 4))
    T[..., :3, 0], T[..., :3, 1], T[..., :3, 2] = x, yy, z
    T[..., :3, 3] = 0.5 * (contacts[:, 0] + contacts[:, 1])[:, None]
    T[..., 3, 3] = 1.0
    return T


def pad_offsets(gripper: Gripper, params: GraspParams) -> np.ndarray:
    """Where on the pads the contacts go (D,): metres from the pad centre towards the fingertip.

    ``params.depths`` are fractions of the farthest a contact patch can go and stay on the pad.
    """
    reach = max(0.5 * gripper.pad_length - params.patch_radius, 0.0)
    return reach * np.asarray(params.depths, dtype=float)


def deepen(poses: np.ndarray, width: np.ndarray, gripper: Gripper, offsets: np.ndarray) -> np.ndarray:
    """TCP poses (N, D, 4, 4) that put the contact midpoint of centred poses (N, 4, 4) at pad offsets (D,).

    Closed on the object at width (N,) m, the pads' centre lies ``pad_centre(width)`` along
    the TCP's x axis; the hand backs off so that the contacts sit ``offsets`` beyond it.
    """
    shift = gripper.pad_centre(width)[:, None] + offsets[None]  # (N, D)
    out = np.repeat(poses[:, None], len(offsets), axis=1)
    out[..., :3, 3] -= shift[..., None] * poses[:, None, :3, 0]
    return out


def openings(width: np.ndarray, contacts: np.ndarray, normals: np.ndarray, offsets: np.ndarray,
             gripper: Gripper) -> np.ndarray:
    """How wide (N, D) the jaw opens to pass contact pairs (N,) of width (N,) m, with the contacts at pad offsets (D,).

    The gripper's clearance beyond the contacts, and on a face at an angle to the closing
    axis (a drafted side) as much again as the face rises under the pad: up to the pad's
    far end it gains its distance times the tangent of that angle. At most the stroke.
    """
    axis = contacts[:, 1] - contacts[:, 0]
    axis /= np.linalg.norm(axis, axis=1, keepdims=True)
    cos = np.abs(np.einsum("nck,nk->nc", normals, axis)).clip(1e-9, 1.0)
    rise = (np.sqrt(1.0 - cos ** 2) / cos).sum(axis=1)  # tan of each face's angle, both faces
    reach = 0.5 * gripper.pad_length + np.abs(offsets)  # from the contact to the pad's farther end
    return np.minimum(width[:, None] + gripper.clearance + rise[:, None] * reach[None], gripper.stroke)


def distinct(poses: np.ndarray, params: GraspParams) -> np.ndarray:
    """Indices of the first of each group of equal hands among TCP poses (N, 4, 4), in order.

    The jaw is symmetric, so a hand and its half turn about the approach are one hand: the
    closing axis is compared up to its sign. Equal means within ``same_position`` and ``same_angle``.
    """
    from scipy.spatial import cKDTree

    if len(poses) < 2:
        return np.arange(len(poses))
    y = poses[:, :3, 1]
    y = y * np.where(y @ np.array([0.267, 0.535, 0.802]) < 0, -1.0, 1.0)[:, None]  # a generic direction fixes the sign
    key = np.concatenate([poses[:, :3, 3] / params.same_position, poses[:, :3, 0] / params.same_angle,
                          y / params.same_angle], axis=1)
    pairs = cKDTree(key).query_pairs(1.0, output_type="ndarray")
    keep = np.ones(len(poses), bool)
    for i, j in pairs[np.lexsort((pairs[:, 1], pairs[:, 0]))]:
        if keep[i] and keep[j]:
            keep[j] = False
    return np.flatnonzero(keep)


def plan_grasps(obj: ObjectModel, params: GraspParams | None = None, collision=None,
                gripper: Gripper | None = None) -> GraspSet:
    """Collision-free, force-closure grasps of an object, in its frame, best first (see the module doc).

    ``gripper`` defaults to the collision model's right gripper (the left one is the same hand).
    """
    from .collision import CollisionModel

    params = params or GraspParams()
    model = collision or CollisionModel(table=False)
    gripper = gripper or model.robot.gripper("right")
    facets = cluster_facets(obj.mesh, params.facet_tolerance)
    points, normals, _ = sample_contacts(obj, params, facets)
    if not len(points):
        return GraspSet.empty()
    contacts, nrm, width = antipodal_pairs(obj, params, points, normals, gripper.stroke - gripper.clearance, facets)
    if not len(width):
        return GraspSet.empty()
    keep = torque_ratio(obj, contacts) <= params.max_torque_ratio
    contacts, nrm, width = contacts[keep], nrm[keep], width[keep]
    if not len(width):
        return GraspSet.empty()
    # Collision first: it is batched, and it settles most pairs before the costlier quality.
    R = params.rotations
    offsets = pad_offsets(gripper, params)
    centred = hand_poses(contacts, R).reshape(-1, 4, 4)
    pair = np.repeat(np.arange(len(width)), R * len(offsets))
    poses = deepen(centred, np.repeat(width, R), gripper, offsets).reshape(-1, 4, 4)
    opening = np.repeat(openings(width, contacts, nrm, offsets, gripper), R, axis=0).reshape(-1)
    # Equal hands come from both ends of one pair (or from pairs a grid step apart); they
    # have the same contacts and quality, so keeping the first loses nothing.
    first = distinct(poses, params)
    poses, pair, opening = poses[first], pair[first], opening[first]
    model.add_obstacle("_grasp_object", list(obj.pieces))
    try:
        free = ~model.gripper_collides(poses, opening, "_grasp_object", margin=params.collision_margin)
    finally:
        model.remove_obstacle("_grasp_object")
    live = np.unique(pair[free])
    quality = np.zeros(len(width))
    quality[live] = epsilon_quality(obj, contacts[live], nrm[live], params)
    idx = np.flatnonzero(free & (quality[pair] >= params.min_quality))
    idx = idx[np.argsort(-quality[pair[idx]], kind="stable")]  # ranked: the best first
    if not len(idx):
        return GraspSet.empty()
    poses, pair, opening = poses[idx], pair[idx], opening[idx]
    # Renumber pairs so that they index the surviving ones only.
    _, p = np.unique(pair, return_inverse=True)
    return GraspSet(poses, width[pair], opening, contacts[pair], nrm[pair], quality[pair], p)
