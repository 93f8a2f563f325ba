"""Object models: loading from names, files and meshes, and clear errors for bad meshes."""

from __future__ import annotations

import numpy as np
import pytest
import trimesh

from planners.objects import BUILTIN_OBJECTS, MeshError, load_object


def test_box_from_a_mesh_and_from_a_file(tmp_path):
    box = trimesh.creation.box((0.08, 0.05, 0.03))
    a = load_object(box, name="box")
    np.testing.assert_allclose(a.extents, [0.08, 0.05, 0.03])
    assert a.volume == pytest.approx(0.08 * 0.05 * 0.03)
    np.testing.assert_allclose(a.center_mass, 0, atol=1e-12)
    assert len(a.pieces) == 1 and a.convex_hull.is_convex
    for ext in ("stl", "obj", "ply", "glb"):
        path = tmp_path / f"box.{ext}"
        box.export(path)
        b = load_object(path)
        assert b.name == "box" and b.volume == pytest.approx(a.volume)
        assert b.digest == load_object(path).digest  # the same bytes, the same identity


@pytest.mark.parametrize("name", BUILTIN_OBJECTS)
def test_builtin_objects_are_watertight_with_convex_pieces(name):
    obj = load_object(name)
    assert obj.mesh.is_watertight and obj.volume > 0 and not obj.repairs
    assert len(obj.pieces) > 1 and all(p.is_convex for p in obj.pieces)
    # The pieces cover the solid: points inside the mesh are inside some piece.
    rng = np.random.default_rng(0)
    pts = rng.uniform(obj.mesh.bounds[0], obj.mesh.bounds[1], size=(4000, 3))
    inside = obj.mesh.contains(pts)
    covered = np.zeros(len(pts), bool)
    for p in obj.pieces:
        covered |= np.all(pts @ p.face_normals.T - np.einsum("fk,fk->f", p.face_normals, p.triangles[:, 0]) <= 1e-9,
                          axis=1)
    assert (inside == covered).mean() > 0.99


def test_builtin_dimensions():
    np.testing.assert_allclose(load_object("t_tube").extents, [0.090, 0.030, 0.060], atol=1e-6)
    np.testing.assert_allclose(load_object("l_block").extents, [0.080, 0.030, 0.060], atol=1e-6)
    np.testing.assert_allclose(load_object("box_part").extents, [0.080, 0.060, 0.040], atol=1e-6)


def test_generated_files_match_the_generator(tmp_path):
    import importlib.util

    from planners.resources import assets_dir

    spec = importlib.util.spec_from_file_location("objgen", assets_dir() / "objects" / "generate.py")
    gen = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(gen)
    # Every shipped file is what the committed generator writes from its parameters.
    written = gen.main(tmp_path)
    assert len(written) == 6
    for path in written:
        assert path.read_bytes() == (assets_dir() / "objects" / path.name).read_bytes(), path.name


def test_holes_are_repaired_or_refused():
    box = trimesh.creation.box((0.05, 0.05, 0.05))
    holed = trimesh.Trimesh(box.vertices, box.faces[:-1])  # one triangle missing
    fixed = load_object(holed)
    assert fixed.mesh.is_watertight and "filled holes" in fixed.repairs
    can = trimesh.creation.cylinder(radius=0.02, height=0.05, sections=16)
    open_can = trimesh.Trimesh(can.vertices, can.faces[can.face_normals[:, 2] < 0.99])  # no lid: a 16-edge hole
    with pytest.raises(MeshError, match="not watertight"):
        load_object(open_can)


@pytest.mark.parametrize("make, message", [
    (lambda b: trimesh.Trimesh(np.where(np.arange(8)[:, None] == 3, np.nan, b.vertices), b.faces, process=False),
     "NaN or infinite"),
    (lambda b: trimesh.Trimesh(b.vertices * 1000.0, b.faces), "millimetres"),
    (lambda b: trimesh.Trimesh(b.vertices * 1e-4, b.faces), "less than"),
    (lambda b: trimesh.Trimesh(b.vertices, np.vstack([b.faces, [[0, 0, 1]]]), process=False), "degenerate"),
    (lambda b: trimesh.Trimesh(np.c_[b.vertices[:, :2], np.zeros(8)], b.faces, process=False), "zero volume|degenerate"),
])
def test_bad_meshes_say_what_is_wrong(make, message):
    box = trimesh.creation.box((0.05, 0.05, 0.05))
    with pytest.raises(MeshError, match=message):
        load_object(make(box))


def test_inside_out_meshes_are_turned(tmp_path):
    box = trimesh.creation.box((0.05, 0.05, 0.05))
    inverted = trimesh.Trimesh(box.vertices, box.faces[:, ::-1])
    obj = load_object(inverted)
    assert obj.volume > 0 and "turned the faces outward" in obj.repairs


def test_unreadable_and_missing_files(tmp_path):
    bad = tmp_path / "junk.stl"
    bad.write_bytes(b"\x00\x01 not a mesh")
    with pytest.raises(MeshError, match="cannot read|no triangles"):
        load_object(bad)
    with pytest.raises(MeshError, match="not a built-in"):
        load_object(tmp_path / "missing.stl")
    with pytest.raises(MeshError, match="scale"):
        load_object("l_block", scale=-1.0)


def test_a_piece_that_is_not_convex_becomes_its_hull_with_or_without_the_cache(tmp_path, monkeypatch):
    box = trimesh.creation.box((0.08, 0.05, 0.03))
    bent = trimesh.util.concatenate([trimesh.creation.box((0.04, 0.01, 0.03)),
                                     trimesh.creation.box((0.01, 0.04, 0.03))])  # an L: not convex
    assert not bent.is_convex
    import planners.objects as objects

    for k, where in enumerate((tmp_path, tmp_path, "off")):
        monkeypatch.setenv("REGRASP_GYM_CACHE", str(where))
        with monkeypatch.context() as m:
            if k == 1:  # the second time the flags come from disk: checking the pieces again fails
                m.setattr(objects, "_is_convex", lambda mesh: 1 / 0)
            obj = load_object(box, name="box", pieces=[box, bent])
        assert all(p.is_convex for p in obj.pieces)
        assert obj.pieces[0] is box  # convex: kept as it is
        assert obj.pieces[1] is not bent and obj.pieces[1].volume == pytest.approx(bent.convex_hull.volume)
    assert len(list(tmp_path.glob("convex_pieces-*.npz"))) == 1
    with pytest.raises(MeshError, match="convex piece 1 is not a finite solid"):
        load_object(box, name="box", pieces=[box, (np.zeros((3, 3)), np.array([[0, 1, 2]]))])
