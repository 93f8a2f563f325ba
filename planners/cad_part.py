"""A CAD-like part: an injection-moulded open box, as a real part's STL export would give it.

Moulded parts have draft on the faces that slide out of the mould (a few degrees from
parallel), rounded corners, and their CAD exports are finely tessellated and in
millimetres. This one has all of that, so that the whole pipeline (loading with a scale,
the convex decomposition and its cache, grasps across drafted faces, placements, plans)
can be tried on it: ``drafted_box()`` returns the watertight mesh and ``write_cad_part``
writes it as an STL file.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import trimesh


def rounded_rectangle(length: float, width: float, radius: float, per_corner: int) -> np.ndarray:
    """Points (4 * per_corner, 2) around a rectangle with rounded corners, counter-clockwise, centred."""
    radius = min(radius, 0.5 * min(length, width) - 1e-9)
    cx, cy = 0.5 * length - radius, 0.5 * width - radius
    out = []
    for k, (sx, sy) in enumerate(((1, 1), (-1, 1), (-1, -1), (1, -1))):
        a = 0.5 * np.pi * (k + np.linspace(0.0, 1.0, per_corner))
        out.append(np.stack([sx * cx + radius * np.cos(a), sy * cy + radius * np.sin(a)], axis=1))
    return np.concatenate(out)


def drafted_loop(length: float, width: float, fillet: float, draft: float, z: float, inset: float,
                 per_corner: int) -> np.ndarray:
    """Points (4 * per_corner, 3) around a drafted wall's face at height z, counter-clockwise, centred.

    At z = 0 the face is the rounded rectangle ``length`` x ``width`` with corners of radius
    ``fillet``, moved inwards by ``inset``; it leans out by ``draft`` (rad) as z rises. The
    corners' centres stay put, so every point moves along its own normal: the faces between
    two such loops are planar quads (the convex pieces of a drafted wall are exact).
    """
    d = 2 * (z * np.tan(draft) - inset)
    ring = rounded_rectangle(length + d, width + d, max(fillet + d / 2, 0.5), per_corner)
    return np.column_stack([ring, np.full(len(ring), z)])


def drafted_block(length: float, width: float, height: float, draft: float, fillet: float,
                  per_corner: int = 6) -> trimesh.Trimesh:
    """A solid moulded block (millimetres): the rounded rectangle ``length`` x ``width`` (corner radius
    ``fillet``) at its base, its sides leaning out by ``draft`` (rad) up to ``height``. Convex, so it is its
    own convex piece."""
    if not 0 <= draft < np.radians(30) or min(length, width, height) <= 0 or not 0 < fillet < min(length, width) / 2:
        raise ValueError("the block needs positive sizes, corners rounder than zero and smaller than its "
                         "width, and a draft under 30 degrees")
    ends = [drafted_loop(length, width, fillet, draft, z, 0.0, per_corner) for z in (0.0, height)]
    return trimesh.convex.convex_hull(np.concatenate(ends))


def drafted_box_pieces(length: float = 70.0, width: float = 50.0, height: float = 35.0, wall: float = 4.0,
                       floor: float = 4.0, draft: float = np.radians(5.0), fillet: float = 6.0,
                       per_corner: int = 96) -> list[trimesh.Trimesh]:
    """The exact convex pieces of ``drafted_box`` with the same sizes: its floor slab and, between each
    two neighbouring points of the rim, a segment of the wall from the floor to the rim."""
    outer = [drafted_loop(length, width, fillet, draft, z, 0.0, per_corner) for z in (floor, height)]
    inner = [drafted_loop(length, width, fillet, draft, z, wall, per_corner) for z in (floor, height)]
    base = drafted_loop(length, width, fillet, draft, 0.0, 0.0, per_corner)
    pieces = [trimesh.convex.convex_hull(np.concatenate([base, outer[0]]))]
    n = len(base)
    for i in range(n):
        k = [i, (i + 1) % n]
        pieces.append(trimesh.convex.convex_hull(np.concatenate([ring[k] for ring in outer + inner])))
    return pieces


def drafted_box(length: float = 70.0, width: float = 50.0, height: float = 35.0, wall: float = 4.0,
                floor: float = 4.0, draft: float = np.radians(5.0), fillet: float = 6.0, per_corner: int = 96,
                rings: int = 24) -> trimesh.Trimesh:
    """An open-top box (millimetres by default) whose walls have ``draft`` (rad) on both faces.

    The outer walls widen towards the rim and the pocket narrows towards its floor, as a
    part that leaves its mould upwards; ``length`` and ``width`` are the outer size at the
    floor, corners are rounded by ``fillet``. ``per_corner`` points per corner and ``rings``
    rings up each wall set the tessellation (the defaults give about 37,000 triangles).
    """
    if not 0 <= draft < np.radians(30) or min(length, width, height, wall, floor) <= 0 or floor >= height \
            or fillet <= wall:
        raise ValueError("the box needs positive sizes, a floor below its rim, corners rounder than its wall "
                         "is thick and a draft under 30 degrees")

    def loop(z: float, inset: float) -> np.ndarray:
        return drafted_loop(length, width, fillet, draft, z, inset, per_corner)

    n = 4 * per_corner
    # Outer wall from the floor up, rim, pocket wall from the rim down, pocket floor. Both
    # faces of a wall lean out by the draft, so that the part leaves the mould and its core:
    # the wall keeps its thickness.
    outer = [loop(z, 0.0) for z in np.linspace(0.0, height, rings + 1)]
    inner = [loop(z, wall) for z in np.linspace(height, floor, rings + 1)]
    loops = outer + inner
    vertices = [np.concatenate(loops)]
    faces = []
    for k in range(len(loops) - 1):
        a, b = k * n, (k + 1) * n
        i = np.arange(n)
        j = (i + 1) % n
        faces += [np.stack([a + i, a + j, b + j], 1), np.stack([a + i, b + j, b + i], 1)]
    # The two flat ends: the outer floor (facing down) and the pocket floor (facing up).
    base = len(loops) * n
    vertices.append([[0.0, 0.0, 0.0], [0.0, 0.0, floor]])
    i = np.arange(n)
    j = (i + 1) % n
    faces.append(np.stack([np.full(n, base), j, i], 1))
    last = (len(loops) - 1) * n
    faces.append(np.stack([np.full(n, base + 1), last + i, last + j], 1))
    return trimesh.Trimesh(np.concatenate(vertices), np.concatenate(faces), process=True)


def write_cad_part(path, **kw) -> Path:
    """Write ``drafted_box(**kw)`` (millimetres) as a binary STL file; returns the path."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    drafted_box(**kw).export(path)
    return path
