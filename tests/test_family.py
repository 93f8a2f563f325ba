"""The procedural object family: deterministic, valid, exactly decomposed, graspable on some sides only."""

from __future__ import annotations

import numpy as np
import pytest

from planners.family import KINDS, box_union_mesh, family, generate
from planners.kinematics import shared_robot
from planners.objects import load_object
from agents.cli import main

GRIPPER = shared_robot().gripper("right")


def test_box_unions_have_known_volumes_and_close():
    cube = box_union_mesh([((0, 0, 0), (1, 1, 1))])
    assert cube.is_watertight and len(cube.faces) == 12 and cube.volume == pytest.approx(1.0)
    ell = box_union_mesh([((0, 0, 0), (2, 1, 1)), ((0, 0, 0), (1, 1, 2))])
    assert ell.is_watertight and ell.volume == pytest.approx(3.0)
    # Overlapping boxes count their overlap once; nested ones add nothing.
    two = box_union_mesh([((0, 0, 0), (2, 2, 1)), ((1, 1, 0), (3, 3, 1)), ((0.2, 0.2, 0.2), (0.8, 0.8, 0.8))])
    assert two.is_watertight and two.volume == pytest.approx(7.0)
    assert np.allclose(two.bounds, [[0, 0, 0], [3, 3, 1]])


def test_the_same_seed_gives_the_same_family():
    n = 2 * len(KINDS)
    a, b, c = family(n, seed=4), family(n, seed=4), family(n, seed=5)
    assert [o.kind for o in a] == list(KINDS) * 2
    for x, y in zip(a, b):
        assert x.name == y.name
        np.testing.assert_array_equal(x.mesh.vertices, y.mesh.vertices)
        np.testing.assert_array_equal(x.mesh.faces, y.mesh.faces)
    assert all(not np.array_equal(x.mesh.extents, z.mesh.extents) for x, z in zip(a, c))


@pytest.mark.parametrize("kind", KINDS)
def test_every_generated_mesh_is_a_valid_object(kind):
    for seed in range(6):
        o = generate(kind, seed)
        model = load_object(o.mesh, name=o.name, pieces=list(o.pieces))  # the object validation
        assert model.repairs == ()  # watertight, outward and consistent as generated
        assert o.mesh.is_watertight and o.mesh.volume > 0
        np.testing.assert_allclose(o.mesh.bounds.mean(axis=0), 0, atol=1e-12)
        # Some of its sides fit the gripper's stroke, some do not.
        w = o.mesh.bounding_box_oriented.primitive.extents
        assert (w <= GRIPPER.stroke - GRIPPER.clearance).any() and (w > GRIPPER.stroke).any(), (o.name, w)
        # The convex pieces make up exactly the solid: points inside one are inside the other.
        pts = np.random.default_rng(seed).uniform(*o.mesh.bounds, size=(3000, 3))
        inside = o.mesh.contains(pts)
        in_piece = np.any([p.contains(pts) for p in o.pieces], axis=0)
        assert inside.sum() > 100
        assert (inside == in_piece).mean() > 0.997, o.name  # points on a boundary may go either way
        assert all(p.is_convex for p in o.pieces)


def test_family_objects_plan_grasps_and_placements(cache):
    from planners.prepare import prepare_object

    for o in family(len(KINDS), seed=1):
        p = prepare_object(o.model())
        assert len(p.grasps) > 0 and len(p.placements) > 0, o.name
        assert np.all(p.grasps.opening <= GRIPPER.stroke)


def test_the_objects_command_writes_stl_that_load(tmp_path, capsys):
    assert main(["objects", "--family", "9", "--seed", "2", "--out", str(tmp_path)]) == 0
    stl = sorted(tmp_path.glob("*.stl"))
    assert len(stl) == 9 and len(list(tmp_path.glob("*_convex.obj"))) == 9
    expected = {o.name: o for o in family(9, seed=2)}
    for path in stl:
        model = load_object(path)  # the convex pieces come from NAME_convex.obj beside it
        o = expected[path.stem]
        assert model.mesh.volume == pytest.approx(o.mesh.volume, rel=1e-6)
        assert len(model.pieces) == len(o.pieces)
        assert sum(p.volume for p in model.pieces) == pytest.approx(sum(p.volume for p in o.pieces), rel=1e-6)
    assert main(["objects", "--kinds", "nonagon", "--out", str(tmp_path)]) == 2
    assert "unknown kind" in capsys.readouterr().err
