"""A procedural family of objects for learning: L- and T-shapes, U-channels, boxes, open boxes,
tubes, cylinders, prisms, unions of boxes, and moulded parts (solid blocks and open boxes with
draft angles and rounded corners, as injection-moulded CAD parts have), each drawn from a seed.

Dimensions (metres) are drawn so that some of an object's faces are closer together than
the gripper's stroke and some are not: the hand can take it across its thin sides but not
across its long one, which is what makes the choice of grasps, and of arms, matter.
Every object is a watertight mesh with its exact convex pieces (the boxes of a union, the
segments of a tube), so no decomposition is needed.
"""

from __future__ import annotations

import zlib
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import trimesh

from .kinematics import shared_robot
from .objects import ObjectModel, load_object, write_pieces

KINDS = ("l_shape", "t_shape", "u_channel", "box", "open_box", "tube", "cylinder", "prism", "box_union",
         "moulded_block", "moulded_box")
# Draft of moulded parts: the 1-3 degrees that mould makers give faces that slide out of the mould.
DRAFT_DEGREES = (1.0, 3.0)


@dataclass(frozen=True)
class FamilyObject:
    """One generated object: its name (kind and seed), mesh and convex pieces, metres."""

    name: str
    kind: str
    mesh: trimesh.Trimesh
    pieces: tuple

    def model(self) -> ObjectModel:
        """The validated ObjectModel of this object (what the planners take)."""
        return load_object(self.mesh, name=self.name, pieces=list(self.pieces))


def box_union_mesh(boxes) -> trimesh.Trimesh:
    """The watertight surface of a union of axis-aligned boxes, each (low (3,), high (3,)) corners in metres.

    The union is cut into the cells of the grid of all the boxes' coordinates; a face is
    kept between every filled cell and an empty neighbour, outward. Cells that touch only
    along an edge would make that edge non-manifold: the caller checks ``is_watertight``.
    """
    boxes = [(np.asarray(lo, float), np.asarray(hi, float)) for lo, hi in boxes]
    axes = [np.unique(np.concatenate([[b[0][a], b[1][a]] for b in boxes])) for a in range(3)]
    centres = np.meshgrid(*[(g[:-1] + g[1:]) / 2 for g in axes], indexing="ij")
    filled = np.zeros(centres[0].shape, bool)
    for lo, hi in boxes:
        filled |= np.all([(centres[a] > lo[a]) & (centres[a] < hi[a]) for a in range(3)], axis=0)
    padded = np.pad(filled, 1)
    shape = tuple(len(g) for g in axes)
    index = np.arange(np.prod(shape)).reshape(shape)
    grid = np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1).reshape(-1, 3)
    faces = []
    for a in range(3):
        u, v = (a + 1) % 3, (a + 2) % 3
        lo_cells = np.moveaxis(padded, a, 0)[:-1]  # the cell before each plane along a, padded grid
        hi_cells = np.moveaxis(padded, a, 0)[1:]
        for sign, (inside, outside) in ((1, (lo_cells, hi_cells)), (-1, (hi_cells, lo_cells))):
            plane, *rest = np.nonzero(inside & ~outside)  # plane index along a; padded cell indices
            other = [r - 1 for r in rest]  # back to unpadded cell indices in the remaining axes
            if not len(plane):
                continue
            cell = np.zeros((len(plane), 3), int)
            cell[:, a] = plane  # the plane's grid index along a
            order = [ax for ax in range(3) if ax != a]
            for ax, idx in zip(order, other):
                cell[:, ax] = idx
            corners = []
            for du, dv in ((0, 0), (1, 0), (1, 1), (0, 1)):  # counter-clockwise seen from +a
                c = cell.copy()
                c[:, u] += du
                c[:, v] += dv
                corners.append(index[c[:, 0], c[:, 1], c[:, 2]])
            q = np.stack(corners, axis=1)
            if sign < 0:
                q = q[:, ::-1]
            faces += [q[:, [0, 1, 2]], q[:, [0, 2, 3]]]
    mesh = trimesh.Trimesh(grid, np.concatenate(faces), process=True)
    mesh.remove_unreferenced_vertices()
    return mesh


def _box(lo, hi) -> trimesh.Trimesh:
    lo, hi = np.asarray(lo, float), np.asarray(hi, float)
    return trimesh.creation.box(hi - lo, trimesh.transformations.translation_matrix((lo + hi) / 2))


def _tube(r_out: float, r_in: float, height: float, sections: int) -> tuple[trimesh.Trimesh, list]:
    """A polygonal tube along z and its convex pieces: one trapezoid prism per section."""
    t = 2 * np.pi * np.arange(sections) / sections
    ring = np.stack([np.cos(t), np.sin(t)], axis=1)
    v = np.concatenate([np.c_[r * ring, np.full(sections, z)] for z in (0.0, height) for r in (r_out, r_in)])
    ob, ib, ot, it = (np.arange(sections) + k * sections for k in range(4))  # outer/inner, bottom/top
    n = np.roll(np.arange(sections), -1)
    quads = [np.c_[ob, ob[n], ot[n], ot],  # outer wall, outward
             np.c_[ib, it, it[n], ib[n]],  # inner wall, facing the axis
             np.c_[ot, ot[n], it[n], it],  # top ring, up
             np.c_[ob, ib, ib[n], ob[n]]]  # bottom ring, down
    q = np.concatenate(quads)
    mesh = trimesh.Trimesh(v, np.concatenate([q[:, [0, 1, 2]], q[:, [0, 2, 3]]]), process=True)
    pieces = [trimesh.convex.convex_hull(v[[ob[i], ob[n[i]], ib[i], ib[n[i]], ot[i], ot[n[i]], it[i], it[n[i]]]])
              for i in range(sections)]
    return mesh, pieces


def _draw(kind: str, rng: np.random.Generator):
    """A mesh and its convex pieces of one kind, dimensions from rng (metres)."""
    U = rng.uniform
    if kind == "box":
        d = np.array([U(0.025, 0.07), U(0.025, 0.07), U(0.095, 0.15)])
        boxes = [(-d / 2, d / 2)]
    elif kind == "l_shape":
        t1, t2, w, a, b = U(0.02, 0.04), U(0.02, 0.04), U(0.025, 0.07), U(0.09, 0.13), U(0.06, 0.11)
        boxes = [((0, 0, 0), (a, w, t1)), ((0, 0, 0), (t2, w, b))]
    elif kind == "t_shape":
        t1, t2, w, a, b = U(0.02, 0.04), U(0.02, 0.04), U(0.025, 0.07), U(0.09, 0.13), U(0.05, 0.1)
        boxes = [((-a / 2, 0, 0), (a / 2, w, t1)), ((-t2 / 2, 0, -b), (t2 / 2, w, t1 / 2))]
    elif kind == "u_channel":
        W, D, H, t = U(0.09, 0.13), U(0.03, 0.07), U(0.04, 0.07), U(0.01, 0.02)
        boxes = [((0, 0, 0), (W, D, t)), ((0, 0, 0), (t, D, H)), ((W - t, 0, 0), (W, D, H))]
    elif kind == "open_box":
        # Narrow enough to take across its width (through the centre of mass), too long to take lengthwise.
        W, L, H, t = U(0.05, 0.075), U(0.095, 0.13), U(0.03, 0.06), U(0.008, 0.015)
        boxes = [((0, 0, 0), (W, L, t)), ((0, 0, 0), (t, L, H)), ((W - t, 0, 0), (W, L, H)),
                 ((0, 0, 0), (W, t, H)), ((0, L - t, 0), (W, L, H))]
    elif kind == "tube":
        r = U(0.015, 0.035)
        return _tube(r, r - U(0.004, 0.01), U(0.09, 0.14), 2 * int(rng.integers(6, 13)))
    elif kind in ("cylinder", "prism"):
        # An even number of sides: each side has an opposite one, parallel, for the fingers.
        sections = 2 * int(rng.integers(10, 17)) if kind == "cylinder" else int(rng.choice([6, 8]))
        mesh = trimesh.creation.cylinder(radius=U(0.015, 0.035), height=U(0.09, 0.15), sections=sections)
        return mesh, [mesh]
    elif kind in ("moulded_block", "moulded_box"):
        return _moulded(kind, rng)
    elif kind == "box_union":
        lo = np.zeros(3)
        hi = np.array([U(0.02, 0.06), U(0.02, 0.06), U(0.02, 0.06)])
        boxes = [(lo, hi)]
        for _ in range(int(rng.integers(2, 4))):  # each box overlaps the one before
            plo, phi = boxes[-1]
            size = np.array([U(0.02, 0.06), U(0.02, 0.06), U(0.02, 0.06)])
            size[rng.integers(3)] = U(0.05, 0.1)
            start = plo + rng.uniform(0.25, 0.75, 3) * (phi - plo) - size * rng.uniform(0.0, 0.5, 3)
            boxes.append((start, start + size))
    else:
        raise ValueError(f"unknown kind {kind!r}; the kinds are {KINDS}")
    return box_union_mesh(boxes), [_box(lo, hi) for lo, hi in boxes]


def _moulded(kind: str, rng: np.random.Generator) -> tuple[trimesh.Trimesh, list]:
    """A moulded part and its exact convex pieces, metres (drawn in millimetres, as CAD is, then scaled)."""
    from .cad_part import drafted_block, drafted_box, drafted_box_pieces

    U = rng.uniform
    draft = np.radians(U(*DRAFT_DEGREES))
    if kind == "moulded_block":
        mesh = drafted_block(U(95, 140), U(25, 60), U(25, 60), draft, U(3, 8))
        pieces = [mesh]
    else:
        wall = U(4, 8)
        size = dict(length=U(95, 130), width=U(50, 75), height=U(30, 60), wall=wall, floor=U(4, 8), draft=draft,
                    fillet=U(wall + 2, 12), per_corner=4)
        mesh, pieces = drafted_box(**size, rings=1), drafted_box_pieces(**size)
    scale = np.diag([1e-3, 1e-3, 1e-3, 1.0])
    return mesh.copy().apply_transform(scale), [p.copy().apply_transform(scale) for p in pieces]


def _fits_some_but_not_all(mesh: trimesh.Trimesh) -> bool:
    """Whether some but not all of the object's box-aligned widths fit the gripper's stroke (with its
    approach clearance to spare)."""
    gripper = shared_robot().gripper("right")
    w = mesh.bounding_box_oriented.primitive.extents
    return bool(np.any(w <= gripper.stroke - gripper.clearance) and np.any(w > gripper.stroke))


def generate(kind: str, seed: int) -> FamilyObject:
    """One object of a kind from a seed: the same seed, the same object."""
    if kind not in KINDS:
        raise ValueError(f"unknown kind {kind!r}; the kinds are {KINDS}")
    rng = np.random.default_rng([zlib.crc32(kind.encode()), seed])
    for _ in range(100):  # a draw whose union has an edge-only contact, or no thin side, is drawn again
        mesh, pieces = _draw(kind, rng)
        if mesh.is_watertight and mesh.volume > 0 and _fits_some_but_not_all(mesh):
            break
    else:  # pragma: no cover - the ranges above make this practically impossible
        raise RuntimeError(f"no valid {kind} in 100 draws from seed {seed}")
    # Centre the object on its bounding box, the pieces with it.
    shift = -mesh.bounds.mean(axis=0)
    mesh = mesh.copy().apply_translation(shift)  # a convex mesh is its own piece: move copies
    pieces = tuple(p.copy().apply_translation(shift) for p in pieces)
    return FamilyObject(f"{kind}_{seed}", kind, mesh, pieces)


def family(n: int, seed: int = 0) -> list[FamilyObject]:
    """n objects, the kinds in turn, each from its own seed derived from ``seed``."""
    if n < 0:
        raise ValueError("n must be non-negative")
    seeds = np.random.default_rng(seed).integers(2**31, size=n)
    return [generate(KINDS[i % len(KINDS)], int(s)) for i, s in enumerate(seeds)]


def write_family(objects: list[FamilyObject], out) -> list[Path]:
    """Write each object as ``NAME.stl`` and its convex pieces as ``NAME_convex.obj`` in folder out."""
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    paths = []
    for o in objects:
        path = out / f"{o.name}.stl"
        o.mesh.export(path)
        write_pieces(o.pieces, out / f"{o.name}_convex.obj")
        paths.append(path)
    return paths
