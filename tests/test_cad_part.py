"""A CAD-like part (a moulded box: 5 degrees of draft, fillets, tens of thousands of triangles,
millimetres) through the whole pipeline: loading with a scale, the cached decomposition,
grasps across its drafted walls on its most stable placements, and a mixed plan played back."""

from __future__ import annotations

import numpy as np
import pytest

from planners import MixedPlanner, Task, prepare_object
from planners.cad_part import drafted_box, write_cad_part
from planners.objects import load_object
from agents.cli import main
from regrasp_gym.playback import validate

# One worker takes the whole module: its fixture's decomposition (coacd, minutes on a slow machine) is then
# made once, where a second worker would sit waiting on the cache's lock for it.
pytestmark = [pytest.mark.slow, pytest.mark.xdist_group("test_cad_part")]


@pytest.fixture(scope="module")
def part(tmp_path_factory, cache):
    path = write_cad_part(tmp_path_factory.mktemp("cad") / "cad_box.stl")
    return path, load_object(path, scale=0.001)


def test_the_part_is_a_drafted_millimetre_export():
    mesh = drafted_box()
    assert len(mesh.faces) > 20_000 and mesh.is_watertight
    assert 50 < mesh.extents.max() < 100  # millimetres
    # The outer side walls lean out by 5 degrees from the vertical.
    sides = np.abs(mesh.face_normals[:, 2]) < 0.5
    tilt = np.degrees(np.arcsin(np.abs(mesh.face_normals[sides, 2])))
    assert np.median(tilt) == pytest.approx(5.0, abs=0.01)


def test_the_decomposition_is_cached(part, monkeypatch):
    path, first = part
    assert len(first.pieces) > 1 and all(p.is_convex for p in first.pieces)
    import coacd

    def refuse(*a, **k):
        raise AssertionError("coacd ran again")

    monkeypatch.setattr(coacd, "run_coacd", refuse)
    again = load_object(path, scale=0.001)
    assert again.digest == first.digest


def test_grasps_across_the_drafted_walls_on_the_most_stable_placements(part):
    _, obj = part
    p = prepare_object(obj)
    assert len(p.placements) >= 2
    for k in (0, 1):
        assert len(p.placements.grasps[k]) >= 8, k
    # Some grasps pair the drafted outer walls (10 degrees from parallel).
    cos = -np.einsum("nk,nk->n", p.grasps.normals[:, 0], p.grasps.normals[:, 1])
    assert np.any(np.abs(np.degrees(np.arccos(np.clip(cos, -1, 1))) - 10.0) < 0.5)


def test_a_mixed_plan_turns_the_part_over_and_plays_back(part):
    _, obj = part
    p = prepare_object(obj)
    task = Task(0, 1, 0.3, -0.6)
    plan = MixedPlanner(p).plan(task, np.random.default_rng(0))
    assert plan.success, plan.failure
    report = validate(p, task, plan)
    assert report.at_goal() and report.clean, (report.position_error, report.rotation_error, report.contacts[:3])


def test_the_cli_reads_it_in_millimetres(part, capsys):
    path, _ = part
    assert main(["info", str(path), "--scale", "0.001", "--json"]) == 0
    assert '"grasps"' in capsys.readouterr().out
