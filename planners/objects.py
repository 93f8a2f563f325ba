"""Object models: a validated watertight mesh in its own frame, with convex pieces.

An object comes from a built-in name (``t_tube``, ``l_block``, ``box_part``), a mesh file
(STL, OBJ, PLY, GLB, anything trimesh reads) or a ``trimesh.Trimesh``. Metres throughout.
The convex pieces (a decomposition whose union is the solid) are what collision checking
and simulation use; the mesh itself is what grasp planning samples.
"""

from __future__ import annotations

import hashlib
from dataclasses import dataclass, field
from functools import cached_property
from pathlib import Path

import numpy as np
import trimesh

from .cache import cached, library_versions, pieces_digest
from .resources import asset_path

BUILTIN_OBJECTS = ("t_tube", "l_block", "box_part")
# Plausible sizes for a tabletop part handled by a 2F-85-class gripper, metres.
MIN_EXTENT, MAX_EXTENT = 0.005, 1.0
# The most triangles a mesh may have: a judgement (about 2.6 times the CAD part's 38,400, the largest
# mesh prepared in the tests), since the decomposition and the grasp search grow with the triangles.
MAX_FACES = 100_000


class MeshError(ValueError):
    """A mesh that cannot serve as an object model; the message says what is wrong."""


@dataclass(frozen=True, eq=False)
class ObjectModel:
    """A rigid object: its mesh and convex pieces in the object frame (metres)."""

    name: str
    mesh: trimesh.Trimesh
    pieces: tuple = field(default=())
    repairs: tuple = field(default=())  # what validation fixed, for the record

    @cached_property
    def center_mass(self) -> np.ndarray:
        """Centre of mass (3,) in the object frame, uniform density."""
        return np.asarray(self.mesh.center_mass, dtype=float)

    @cached_property
    def convex_hull(self) -> trimesh.Trimesh:
        """The convex hull of the mesh."""
        return self.mesh.convex_hull

    @property
    def extents(self) -> np.ndarray:
        """Axis-aligned bounding box size (3,) in metres."""
        return np.asarray(self.mesh.extents, dtype=float)

    @property
    def volume(self) -> float:
        """Volume in cubic metres."""
        return float(self.mesh.volume)

    @cached_property
    def digest(self) -> str:
        """SHA-256 of the mesh and pieces (vertices and faces bytes): the cache identity."""
        return mesh_digest(self.mesh, *self.pieces)


def mesh_digest(*meshes) -> str:
    """SHA-256 of meshes' vertices and faces, in order."""
    h = hashlib.sha256()
    for m in meshes:
        h.update(np.ascontiguousarray(m.vertices, dtype="<f8").tobytes())
        h.update(np.ascontiguousarray(m.faces, dtype="<i8").tobytes())
    return h.hexdigest()


def load_object(source, *, scale: float = 1.0, name: str | None = None, pieces=None,
                max_faces: int = MAX_FACES) -> ObjectModel:
    """An ObjectModel from a built-in name, a mesh file path or a trimesh.Trimesh.

    ``scale`` multiplies the mesh (0.001 for a mesh in millimetres). A mesh of more than
    ``max_faces`` triangles is refused (MeshError) before any work on it. ``pieces`` may give
    the convex decomposition; by default built-in objects ship theirs, a mesh file
    ``NAME.stl`` takes them from a ``NAME_convex.obj`` beside it, a convex mesh is its own
    single piece, and other meshes are decomposed (coacd).
    """
    if not np.isfinite(scale) or scale <= 0:
        raise MeshError(f"scale must be a positive number, got {scale}")
    if isinstance(source, trimesh.Trimesh):
        mesh, label = source.copy(), name or "mesh"
    elif isinstance(source, str) and source in BUILTIN_OBJECTS:
        mesh = _read(asset_path("objects", f"{source}.stl"))
        label = name or source
        if pieces is None:
            scene = trimesh.load(asset_path("objects", f"{source}_convex.obj"), force="scene", process=False)
            pieces = list(scene.geometry.values())
    else:
        path = Path(source)
        if not path.exists():
            raise MeshError(f"no object {str(source)!r}: not a built-in ({', '.join(BUILTIN_OBJECTS)}) "
                            f"and no such file")
        mesh, label = _read(path), name or path.stem
        beside = path.with_name(f"{path.stem}_convex.obj")  # its convex pieces, as the built-ins ship theirs
        if pieces is None and beside.exists():
            scene = trimesh.load(beside, force="scene", process=False)
            pieces = list(scene.geometry.values())
    if len(mesh.faces) > max_faces:
        raise MeshError(f"{label}: {len(mesh.faces):,} triangles, more than the limit of {max_faces:,} (the convex "
                        "decomposition and the grasp search would take many minutes and gigabytes); simplify it "
                        "first (trimesh's simplify_quadric_decimation, Blender's Decimate) or raise the limit "
                        "(max_faces=, --max-faces)")
    if scale != 1.0:
        # Checked before scaling: trimesh's normals overflow for a scale far off (1e300).
        _check_extent(scale * float(np.max(np.ptp(np.asarray(mesh.vertices, dtype=float), axis=0))), label)
        mesh.apply_scale(scale)
        pieces = [p.copy().apply_scale(scale) for p in pieces] if pieces is not None else None
    mesh, repairs = validate_mesh(mesh, label)
    if pieces is None:
        pieces = [mesh] if _is_convex(mesh) else decompose(mesh, label=label)
    pieces = _check_pieces(pieces, label)
    return ObjectModel(label, mesh, pieces, tuple(repairs))


def _read(path: Path) -> trimesh.Trimesh:
    try:
        loaded = trimesh.load(path, force="mesh", process=False)
    except Exception as e:  # trimesh raises many kinds for unreadable files
        raise MeshError(f"cannot read mesh {path}: {e}") from e
    if not isinstance(loaded, trimesh.Trimesh) or len(loaded.faces) == 0:
        raise MeshError(f"{path} holds no triangles")
    return loaded


def _check_extent(extent: float, label: str) -> None:
    """MeshError unless a mesh ``extent`` metres across (its bounding box's longest side) is of an object's size."""
    if extent > MAX_EXTENT:
        hint = " It looks like millimetres: load it with scale=0.001." if 5 <= extent <= 1000 else ""
        raise MeshError(f"{label}: implausible scale, the mesh is {extent:g} m across (more than "
                        f"{MAX_EXTENT} m).{hint}")
    if extent < MIN_EXTENT:
        raise MeshError(f"{label}: implausible scale, the mesh is {extent:g} m across (less than {MIN_EXTENT} m)."
                        f" Is it in another unit?")


def validate_mesh(mesh: trimesh.Trimesh, label: str = "mesh") -> tuple[trimesh.Trimesh, list[str]]:
    """A clean copy of the mesh and the repairs made, or MeshError naming what is wrong."""
    v = np.asarray(mesh.vertices, dtype=float)
    if len(v) == 0 or len(mesh.faces) == 0:
        raise MeshError(f"{label}: the mesh is empty")
    bad = ~np.all(np.isfinite(v), axis=1)
    if bad.any():
        raise MeshError(f"{label}: {int(bad.sum())} vertices are NaN or infinite")
    # Before any area or normal is computed, which would overflow for a mesh in the wrong unit.
    _check_extent(float(np.max(np.ptp(v, axis=0))), label)
    mesh = trimesh.Trimesh(v, np.asarray(mesh.faces), process=True)  # merges duplicate vertices
    repairs = []
    areas = mesh.area_faces
    degenerate = areas <= 1e-14
    if degenerate.any():
        raise MeshError(f"{label}: {int(degenerate.sum())} degenerate (zero-area) faces; "
                        f"remove them or re-export the mesh")
    if not mesh.is_watertight:
        fixed = mesh.copy()
        trimesh.repair.fill_holes(fixed)
        if not fixed.is_watertight:
            raise MeshError(f"{label}: the mesh is not watertight (open edges or holes) and "
                            f"could not be repaired")
        mesh = fixed
        repairs.append("filled holes")
    if not mesh.is_winding_consistent:
        trimesh.repair.fix_winding(mesh)
        repairs.append("made the winding consistent")
    if mesh.volume < 0:
        mesh.invert()
        repairs.append("turned the faces outward")
    if not mesh.volume > 1e-12:
        raise MeshError(f"{label}: zero volume (a flat or self-cancelling surface)")
    return mesh, repairs


def _is_convex(mesh: trimesh.Trimesh) -> bool:
    return abs(mesh.convex_hull.volume - mesh.volume) <= 1e-6 * mesh.volume + 1e-15


def _check_pieces(pieces, label: str) -> tuple[trimesh.Trimesh, ...]:
    """The convex pieces as trimesh objects, each one that is not convex replaced by its hull; MeshError for
    a piece that is no finite solid. Which pieces are convex is kept in the disk cache: the hulls of a T
    tube's 80 pieces took 0.3 s in every process that loaded it."""
    checked = []
    for i, piece in enumerate(pieces):
        piece = piece if isinstance(piece, trimesh.Trimesh) else trimesh.Trimesh(*piece, process=False)
        if not np.all(np.isfinite(piece.vertices)) or len(piece.vertices) < 4:
            raise MeshError(f"{label}: convex piece {i} is not a finite solid")
        checked.append(piece)
    convex = cached("convex_pieces", pieces_digest((p.vertices, p.faces) for p in checked), library_versions(),
                    lambda: {"convex": np.array([_is_convex(p) for p in checked], dtype=bool)})[0]["convex"]
    return tuple(p if ok else p.convex_hull for p, ok in zip(checked, convex))


def write_pieces(pieces, path) -> None:
    """Write convex pieces (trimesh objects, metres) to an OBJ file, one object and material each.

    trimesh reads such a file back as one geometry per piece; coordinates are written exactly.
    """
    lines, offset = ["# convex pieces"], 1
    for i, piece in enumerate(pieces):
        lines += [f"o piece_{i}", f"usemtl piece_{i}"]  # trimesh splits an OBJ by material
        lines += [f"v {x!r} {y!r} {z!r}" for x, y, z in np.asarray(piece.vertices).tolist()]
        lines += [f"f {a + offset} {b + offset} {c + offset}" for a, b, c in np.asarray(piece.faces).tolist()]
        offset += len(piece.vertices)
    Path(path).write_text("\n".join(lines) + "\n")


def decompose(mesh: trimesh.Trimesh, threshold: float = 0.02, seed: int = 0, label: str = "mesh") -> list[trimesh.Trimesh]:
    """Convex pieces of a non-convex mesh by approximate convex decomposition (coacd), cached on disk.

    ``threshold`` is coacd's concavity tolerance, relative to the object's size. The pieces
    are stored in the disk cache under the mesh's digest, the parameters and coacd's version,
    so that only the first load of a mesh waits for coacd (tens of seconds on a fine CAD
    export); while it runs, a line on stderr counts the seconds.
    """
    from .cache import cached
    from .progress import ticking

    try:
        import coacd
    except ImportError as e:  # an optional dependency
        raise MeshError("this mesh is not convex; install coacd (pip install coacd) to decompose it, "
                        "or pass its convex pieces with pieces=[...]") from e
    version = getattr(coacd, "__version__", "")

    def compute() -> dict:
        coacd.set_log_level("error")
        with ticking(f"{label}: decomposing {len(mesh.faces):,} triangles into convex pieces (coacd, once per mesh)"):
            parts = coacd.run_coacd(coacd.Mesh(mesh.vertices, mesh.faces), threshold=threshold, seed=seed)
        if not parts:
            raise MeshError(f"{label}: coacd returned no convex pieces; pass them with pieces=[...]")
        hulls = [trimesh.Trimesh(v, f, process=False).convex_hull for v, f in parts]
        return {"vertices": np.concatenate([h.vertices for h in hulls]),
                "faces": np.concatenate([h.faces for h in hulls]),
                "vertex_counts": np.array([len(h.vertices) for h in hulls]),
                "face_counts": np.array([len(h.faces) for h in hulls])}

    a, _ = cached("decomposition", mesh_digest(mesh), {"threshold": threshold, "seed": seed, "coacd": version},
                  compute)
    v_split = np.cumsum(a["vertex_counts"])[:-1]
    f_split = np.cumsum(a["face_counts"])[:-1]
    return [trimesh.Trimesh(v, f, process=False)
            for v, f in zip(np.split(a["vertices"], v_split), np.split(a["faces"], f_split))]
