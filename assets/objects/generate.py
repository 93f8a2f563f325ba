"""Write the three objects of "Developing and Comparing Single-arm and Dual-arm Regrasp".

Run from the repository root: ``python assets/objects/generate.py`` (needs manifold3d, for
this script only). For each object it writes ``<name>.stl``, one watertight outward-oriented
mesh made by boolean operations, and ``<name>_convex.obj``, convex pieces (``o piece_<i>``)
whose union is exactly the solid. Units are metres; each object's origin is the centre of the
bottom face of its bounding box, z up. Circles are regular 32-gons with a vertex at angle 0,
so opposite faces are anti-parallel and the extreme vertices give the bounding box exactly.
The script checks every file it writes and fails loudly if a check does not hold.
"""

from __future__ import annotations

from pathlib import Path

import manifold3d
import numpy as np
import trimesh

HERE = Path(__file__).resolve().parent
SEGMENTS = 32  # polygon sides of every circle
EPS = 0.001  # how far bores overshoot the part before subtracting them
SEED = 0
SAMPLES = 20_000

TUBE_LENGTH, TUBE_HEIGHT = 0.090, 0.060  # t_tube: crossbar length, overall height
TUBE_OUTER_R, TUBE_INNER_R = 0.015, 0.013  # crossbar and stem alike
TUBE_AXIS_Z = TUBE_HEIGHT - TUBE_OUTER_R  # crossbar axis height, where the stem ends
L_SECTION, L_BASE, L_HEIGHT = 0.030, 0.080, 0.060  # l_block: square section, overall lengths
BOX_SIZE, BOX_WALL = (0.080, 0.060, 0.040), 0.004  # box_part: outer size, wall/bottom

Frame = tuple[np.ndarray, np.ndarray]  # (origin, columns u, v, w): circle in u-v, axis along w
CROSSBAR: Frame = (np.array([0.0, 0.0, TUBE_AXIS_Z]), np.array([[0.0, 0, 1], [1, 0, 0], [0, 1, 0]]))
STEM: Frame = (np.zeros(3), np.eye(3))
Object = tuple[manifold3d.Manifold, list[np.ndarray], float]  # solid, convex pieces, volume


def hull(points: np.ndarray) -> manifold3d.Manifold:
    """The convex hull of points as a Manifold."""
    return manifold3d.Manifold.hull_points(np.asarray(points, dtype=float))


def box_points(lo: tuple[float, float, float], hi: tuple[float, float, float]) -> np.ndarray:
    """The eight corners of the axis-aligned box lo..hi."""
    return np.array([[x, y, z] for x in (lo[0], hi[0]) for y in (lo[1], hi[1]) for z in (lo[2], hi[2])])


def angle(k: int) -> float:
    """Angle of polygon vertex k."""
    return 2.0 * np.pi * k / SEGMENTS


def ring_points(frame: Frame, radii: tuple[float, ...], ks: range, w0: float, w1: float) -> np.ndarray:
    """Polygon vertices ks of the given radii, at axial positions w0 and w1 of frame."""
    local = [(rho * np.cos(angle(k)), rho * np.sin(angle(k)), w) for w in (w0, w1) for rho in radii for k in ks]
    return frame[0] + np.array(local) @ frame[1].T


def prism(frame: Frame, radius: float, w0: float, w1: float) -> manifold3d.Manifold:
    """A full polygonal cylinder."""
    return hull(ring_points(frame, (radius,), range(SEGMENTS), w0, w1))


def sector(frame: Frame, k: int, w0: float, w1: float) -> np.ndarray:
    """The tube wall between vertices k and k + 1: the annular-sector prism's 8 corners."""
    return ring_points(frame, (TUBE_INNER_R, TUBE_OUTER_R), range(k, k + 2), w0, w1)


def bore_face(frame: Frame, k: int) -> tuple[np.ndarray, float]:
    """(n, d) of the bore's side face k: points with n.x >= d are outside the bore."""
    mid = angle(k) + np.pi / SEGMENTS
    normal = frame[1] @ np.array([np.cos(mid), np.sin(mid), 0.0])
    return normal, TUBE_INNER_R * np.cos(np.pi / SEGMENTS) + normal @ frame[0]


def clip(points: np.ndarray, normal: np.ndarray, offset: float) -> np.ndarray:
    """Points whose hull is hull(points) cut to normal.x >= offset."""
    s = points @ normal - offset
    cuts = [points[i] + s[i] / (s[i] - s[j]) * (points[j] - points[i])
            for i in range(len(points)) for j in range(i + 1, len(points)) if s[i] * s[j] < 0]
    return np.vstack([points[s >= 0], *cuts])


def polygon_area(radius: float) -> float:
    """Area of the regular polygon of that circumradius."""
    return SEGMENTS / 2 * radius**2 * np.sin(2 * np.pi / SEGMENTS)


def half_tee_volume(radius: float) -> float:
    """Volume shared by a crossbar prism and a stem prism up to the axis: 2 * integral w(y)^2 dy."""
    th = np.linspace(-np.pi / 2, np.pi / 2, SEGMENTS // 2 + 1)
    y, w = radius * np.sin(th), radius * np.cos(th)  # w(y) is linear between these vertices
    return 2 * float(np.sum(np.diff(y) * (w[:-1] ** 2 + w[:-1] * w[1:] + w[1:] ** 2) / 3))


def t_tube() -> Object:
    """T pipe fitting. Pieces: the crossbar's upper wall sectors whole; each lower crossbar
    sector cut by the stem-bore face over the same y strip, and each stem sector cut by the
    crossbar-bore face over the same y strip (crossbar face k meets stem faces N/4-k-1, N/4+k)."""
    half, axis, n = TUBE_LENGTH / 2, TUBE_AXIS_Z, SEGMENTS
    solid = (prism(CROSSBAR, TUBE_OUTER_R, -half, half) + prism(STEM, TUBE_OUTER_R, 0.0, axis)
             - prism(CROSSBAR, TUBE_INNER_R, -half - EPS, half + EPS) - prism(STEM, TUBE_INNER_R, -EPS, axis))
    pieces = [sector(CROSSBAR, k, -half, half) for k in range(n // 2)]
    pairs = [(k, i % n) for k in range(n // 2, n) for i in (n // 4 - k - 1, n // 4 + k)]
    assert sorted(i for _, i in pairs) == list(range(n))
    pieces += [clip(sector(CROSSBAR, k, -half, half), *bore_face(STEM, i)) for k, i in pairs]
    pieces += [clip(sector(STEM, i, 0.0, axis), *bore_face(CROSSBAR, k)) for k, i in pairs]
    outer, inner = (polygon_area(r) * (TUBE_LENGTH + axis) - half_tee_volume(r)
                    for r in (TUBE_OUTER_R, TUBE_INNER_R))
    return solid, pieces, outer - inner


def l_block() -> Object:
    """Solid L: the base leg along x, the upright leg at its -x end."""
    a, x0 = L_SECTION, -L_BASE / 2
    base = box_points((x0, -a / 2, 0), (-x0, a / 2, a))
    upright = box_points((x0, -a / 2, a), (x0 + a, a / 2, L_HEIGHT))
    return hull(base) + hull(upright), [base, upright], a * a * (L_BASE + L_HEIGHT - a)


def box_part() -> Object:
    """Open-top box: bottom plate, two long walls and two short walls between them."""
    (x, y), z, t = (BOX_SIZE[0] / 2, BOX_SIZE[1] / 2), BOX_SIZE[2], BOX_WALL
    cavity = box_points((t - x, t - y, t), (x - t, y - t, z + EPS))
    solid = hull(box_points((-x, -y, 0), (x, y, z))) - hull(cavity)
    pieces = [box_points((-x, -y, 0), (x, y, t)),
              box_points((-x, -y, t), (x, t - y, z)), box_points((-x, y - t, t), (x, y, z)),
              box_points((-x, t - y, t), (t - x, y - t, z)), box_points((x - t, t - y, t), (x, y - t, z))]
    return solid, pieces, 2 * x * 2 * y * z - (2 * x - 2 * t) * (2 * y - 2 * t) * (z - t)


def write_obj(pieces: list[np.ndarray], path: Path) -> None:
    """Each piece's convex hull as its own OBJ object and material, coordinates written exactly."""
    lines, offset = ["# convex pieces; generated by generate.py"], 1
    for i, points in enumerate(pieces):
        piece = trimesh.convex.convex_hull(points)
        lines += [f"o piece_{i}", f"usemtl piece_{i}"]  # trimesh splits an OBJ by material
        lines += [f"v {x!r} {y!r} {z!r}" for x, y, z in piece.vertices.tolist()]
        lines += [f"f {a + offset} {b + offset} {c + offset}" for a, b, c in piece.faces.tolist()]
        offset += len(piece.vertices)
    path.write_text("\n".join(lines) + "\n")


def winding_inside(mesh: trimesh.Trimesh, points: np.ndarray) -> np.ndarray:
    """Points inside the mesh by generalized winding number (no rtree needed)."""
    inside = []
    for chunk in np.array_split(points, max(1, len(points) // 500)):
        a, b, c = (mesh.triangles[None, :, j] - chunk[:, None] for j in range(3))
        la, lb, lc = (np.linalg.norm(v, axis=2) for v in (a, b, c))
        det = (a * np.cross(b, c)).sum(axis=2)
        den = la * lb * lc + (a * b).sum(axis=2) * lc + (b * c).sum(axis=2) * la + (c * a).sum(axis=2) * lb
        inside.append(np.arctan2(det, den).sum(axis=1) / (2 * np.pi) > 0.5)
    return np.concatenate(inside)


def in_pieces(pieces: list[trimesh.Trimesh], points: np.ndarray, tol: float) -> np.ndarray:
    """Points inside or on (within tol) the union of convex pieces, by their face planes."""
    inside = np.zeros(len(points), dtype=bool)
    for p in pieces:
        heights = np.einsum("pfi,fi->pf", points[:, None] - p.triangles[None, :, 0], p.face_normals)
        inside |= np.all(heights <= tol, axis=1)
    return inside


def require(ok: bool, message: str) -> None:
    if not ok:
        raise SystemExit(f"check failed: {message}")


def check(name: str, volume: float, n_pieces: int, extents: tuple[float, float, float], out: Path = HERE) -> str:
    """Reload both files and check them; return a one-line summary."""
    mesh = trimesh.load(out / f"{name}.stl")
    require(mesh.is_watertight and mesh.is_winding_consistent and mesh.volume > 0, "mesh not a solid")
    require(abs(mesh.volume / volume - 1) < 0.02, f"volume {mesh.volume} vs analytic {volume}")
    lo, hi = mesh.bounds
    require(np.allclose(np.append((lo + hi)[:2], lo[2]), 0, atol=1e-7), "origin not at the bottom centre")
    require(np.allclose(hi - lo, extents, atol=1e-7), f"extents {hi - lo}, expected {extents}")
    scene = trimesh.load(out / f"{name}_convex.obj", force="scene", process=False)
    pieces = list(scene.geometry.values())
    require(len(pieces) == n_pieces <= 100, f"{len(pieces)} pieces loaded, {n_pieces} written")
    require(all(p.is_convex and p.is_watertight for p in pieces), "a piece is not convex and closed")
    require(bool(in_pieces(pieces, mesh.vertices, 1e-6).all()), "a mesh vertex lies outside the pieces")
    samples = np.random.default_rng(SEED).uniform(lo, hi, (SAMPLES, 3))
    disagree = int(np.sum(winding_inside(mesh, samples) != in_pieces(pieces, samples, 0.0)))
    require(disagree == 0, f"pieces and mesh disagree on {disagree} of {SAMPLES} samples")
    return (f"{name}: volume {mesh.volume:.6e} m^3 (analytic {volume:.6e}), {len(mesh.faces)} triangles, "
            f"{len(pieces)} pieces, extents {np.round(hi - lo, 6).tolist()}, {disagree}/{SAMPLES} samples disagree")


def main(out: Path = HERE) -> list[Path]:
    """Write every object's mesh and convex pieces into a folder (this one by default)."""
    objects = (("t_tube", t_tube, (TUBE_LENGTH, 2 * TUBE_OUTER_R, TUBE_HEIGHT)),
               ("l_block", l_block, (L_BASE, L_SECTION, L_HEIGHT)), ("box_part", box_part, BOX_SIZE))
    for name, build, extents in objects:
        solid, pieces, volume = build()
        m = solid.to_mesh64()
        mesh = trimesh.Trimesh(np.asarray(m.vert_properties)[:, :3], np.asarray(m.tri_verts))
        mesh.export(out / f"{name}.stl")
        write_obj(pieces, out / f"{name}_convex.obj")
        print(check(name, volume, len(pieces), extents, out))
    return sorted(out.glob("*.stl")) + sorted(out.glob("*_convex.obj"))


if __name__ == "__main__":
    main()
