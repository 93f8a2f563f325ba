"""The distribution: every asset reachable from the installed packages, and the console script."""

from __future__ import annotations

import importlib.metadata
import json
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import agents
import planners
import regrasp_gym
from planners.resources import asset_path, assets_dir
from agents.cli import main

REPO_ASSETS = Path(__file__).resolve().parent.parent / "assets"


def test_every_asset_is_found_through_the_package():
    files = [p.relative_to(REPO_ASSETS) for p in REPO_ASSETS.rglob("*") if p.is_file() and "__pycache__" not in p.parts]
    assert files
    for rel in files:
        assert asset_path(*rel.parts).is_file(), rel
    with pytest.raises(FileNotFoundError, match="no asset"):
        asset_path("robots", "nothing.urdf")


def test_a_regular_install_ships_the_assets_inside_the_wheel():
    dist = importlib.metadata.distribution("regrasp-gym")
    direct = dist.read_text("direct_url.json")
    editable = direct is not None and json.loads(direct).get("dir_info", {}).get("editable", False)
    if editable:
        pytest.skip("editable install: assets are read from the checkout")
    shipped = {str(f) for f in dist.files or []}
    for p in REPO_ASSETS.rglob("*"):
        if p.is_file() and "__pycache__" not in p.parts:
            assert f"planners/assets/{p.relative_to(REPO_ASSETS).as_posix()}" in shipped
    assert assets_dir() == Path(planners.__file__).resolve().parent / "assets"


def test_the_three_packages_import():
    for pkg in (planners, regrasp_gym, agents):
        assert pkg.__version__ == importlib.metadata.version("regrasp-gym")


def test_the_version_is_written_once():
    import re

    root = Path(__file__).resolve().parents[1]
    files = [root / "pyproject.toml", *(p for d in ("planners", "regrasp_gym", "agents") for p in (root / d).rglob("*.py"))]
    written = [f.relative_to(root).as_posix() for f in files
               if re.search(r"^(__version__|version)\s*=\s*\"\d", f.read_text(), re.M)]
    assert written == ["planners/__init__.py"], written
    assert re.search(r'^dynamic = \["version"\]', (root / "pyproject.toml").read_text(), re.M)


def test_console_script_help_and_demo(capsys, tmp_path, handovers):
    # The installed entry point beside this interpreter, as a user runs it.
    exe = Path(sys.executable).parent / "regrasp"
    cmd = [str(exe)] if exe.exists() else [shutil.which("regrasp") or "regrasp"]
    out = subprocess.run(cmd + ["--help"], capture_output=True, text=True, check=True)
    assert "usage: regrasp" in out.stdout and "demo" in out.stdout
    assert main(["demo", "--env", "SingleArmRegrasp-v0", "--object", "l_block", "--json"]) == 0
    report = json.loads(capsys.readouterr().out)
    assert report["success"] and report["expert"] == "single" and report["plan"][0].startswith("pick")
    assert main(["demo", "--env", "SingleArmRegrasp-v0", "--expert", "dual"]) == 2
    assert "dual-arm environment" in capsys.readouterr().err
    try:
        import imageio  # noqa: F401
    except ImportError:
        return
    video = tmp_path / "demo.gif"
    assert main(["demo", "--object", "l_block", "--video", str(video), "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["frames"] > 10 and video.stat().st_size > 10_000


def test_info_command(capsys, tmp_path, monkeypatch):
    monkeypatch.setenv("REGRASP_GYM_CACHE", str(tmp_path / "cache"))
    assert main(["info", "l_block", "--json"]) == 0
    report = json.loads(capsys.readouterr().out)
    assert report["object"] == "l_block" and report["extents_m"] == [0.08, 0.03, 0.06]
    assert report["grasps"] > 0 and len(report["placements"]) >= 2 and not report["from_cache"]
    stabilities = [p["stability"] for p in report["placements"]]
    assert stabilities == sorted(stabilities, reverse=True)
    assert main(["info", "l_block"]) == 0
    text = capsys.readouterr().out
    assert "stable placements (cached" in text and "l_block: 0.0800 x 0.0300 x 0.0600 m" in text
    # A big cube has no grasps, said plainly; a millimetre mesh gets a hint; nothing raises.
    import trimesh

    trimesh.creation.box((0.1, 0.1, 0.1)).export(tmp_path / "cube.stl")
    assert main(["info", str(tmp_path / "cube.stl")]) == 0
    assert "no grasps" in capsys.readouterr().out
    trimesh.creation.box((80.0, 50.0, 30.0)).export(tmp_path / "mm.stl")
    assert main(["info", str(tmp_path / "mm.stl")]) == 2
    assert "scale=0.001" in capsys.readouterr().err
    assert main(["info", str(tmp_path / "mm.stl"), "--scale", "0.001"]) == 0


def test_plan_command(capsys, tmp_path, monkeypatch):
    monkeypatch.setenv("REGRASP_GYM_CACHE", str(tmp_path / "cache"))
    assert main(["plan", "l_block", "--init", "0", "--goal", "2", "--init-yaw", "20", "--validate", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["success"] and out["steps"][0].startswith("pick")
    assert out["validation"]["at_goal"] and out["validation"]["unintended_contacts"] == 0
    assert main(["plan", "l_block", "--init", "0", "--goal", "42"]) == 2
    assert "has 6 placements" in capsys.readouterr().err


def test_plan_command_hands_over(capsys, handovers):
    # The session cache already holds the hand-over configurations (the handovers fixture).
    assert main(["plan", "l_block", "--planner", "dual", "--init", "0", "--goal", "1", "--validate", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert [s.split("(")[0] for s in out["steps"]] == ["pick", "present", "receive", "place"]
    assert out["handovers_tried"] >= 1
    assert out["validation"]["at_goal"] and out["validation"]["unintended_contacts"] == 0
    # The tube on its side is picked and put back turned: one hand, no hand-over needed.
    assert main(["plan", "t_tube", "--planner", "mixed", "--init", "0", "--goal", "0", "--goal-yaw", "90"]) == 0
    out = capsys.readouterr().out
    assert "placement 0 -> 0: plan found" in out and "pick(" in out and "place(" in out


def test_the_project_files_are_there_and_say_the_same():
    tomllib = pytest.importorskip("tomllib")  # Python 3.11+
    root = Path(__file__).resolve().parents[1]
    meta = tomllib.loads((root / "pyproject.toml").read_text())["project"]
    assert meta["license"] == "MIT" and "MIT License" in (root / "LICENSE").read_text()
    assert not any("Robot Framework" in c for c in meta["classifiers"])  # a test-automation tool, not us
    assert "Typing :: Typed" in meta["classifiers"] and meta["urls"]["Paper"].endswith("1509.02302")
    for package in ("planners", "regrasp_gym", "agents"):
        assert (root / package / "py.typed").is_file()
    yaml = pytest.importorskip("yaml")
    cff = yaml.safe_load((root / "CITATION.cff").read_text())
    paper = cff["preferred-citation"]
    assert paper["title"] == "Developing and Comparing Single-arm and Dual-arm Regrasp"
    assert [a["family-names"] for a in paper["authors"]] == ["Wan", "Harada"]
    from planners import __version__

    assert cff["version"] == __version__ and f"## {__version__}" in (root / "CHANGELOG.md").read_text()


def test_a_bare_regrasp_is_usage_and_exit_2(capsys):
    assert main([]) == 2
    err = capsys.readouterr().err
    assert err.startswith("usage: regrasp") and "a COMMAND is needed" in err


def test_prepare_fills_the_cache_ahead_of_time(capsys, prepared, handovers):
    assert main(["prepare", "l_block"]) == 0
    assert main(["prepare", "l_block", "box_part"]) == 0  # now everything is read back
    out = capsys.readouterr().out.splitlines()
    assert out[-2].startswith("l_block: ") and "all from the cache" in out[-2] and out[-1].startswith("box_part: ")


def test_every_command_naming_a_mesh_takes_a_scale_and_says_its_units(capsys, tmp_path, prepared):
    from agents.cli import build_parser
    from regrasp_gym.experiment import CompareConfig

    def help_of(*command: str) -> str:
        with pytest.raises(SystemExit) as done:
            build_parser().parse_args([*command, "--help"])
        assert done.value.code == 0
        return capsys.readouterr().out

    assert "angles on the command line in degrees" in " ".join(help_of().split())
    for name in ("demo", "info", "plan", "compare", "choose", "prepare", "export-minari"):
        text = " ".join(help_of(name).split())
        assert "--scale" in text and "millimetres" in text, name
        if name in ("plan", "choose"):
            assert "yaw about the vertical, in degrees" in text
    # A millimetre copy of the L block, read with --scale 0.001, is the L block.
    import trimesh

    from planners.objects import load_object

    block = load_object("l_block")
    block.mesh.copy().apply_scale(1000.0).export(tmp_path / "block_mm.stl")
    trimesh.Scene([p.copy().apply_scale(1000.0) for p in block.pieces]).export(tmp_path / "block_mm_convex.obj")
    answers = []
    for argv in (["l_block"], [str(tmp_path / "block_mm.stl"), "--scale", "0.001"]):
        assert main(["choose", *argv, "--init", "0", "--goal", "1", "--json"]) == 0
        answers.append(json.loads(capsys.readouterr().out))
    assert answers[0]["choice"] == answers[1]["choice"]
    # Scaling by 1000 and back moves vertices by float rounding, so the grasps may differ in the last digits.
    np.testing.assert_allclose(answers[0]["p_single"], answers[1]["p_single"], atol=0.01)
    # A comparison at scale 1 has the identity it had before there was a scale (so old folders resume).
    assert "scale" not in CompareConfig().identity() and CompareConfig(scale=0.001).identity()["scale"] == 0.001
    with pytest.raises(ValueError, match="scale"):
        CompareConfig(scale=0.0)
