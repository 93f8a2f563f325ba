"""Bad input gets one clear line and loses nothing: the command line's arguments and the environments' inputs."""

from __future__ import annotations

import re

import gymnasium as gym
import numpy as np
import pytest
import trimesh

import regrasp_gym  # noqa: F401
from agents import SingleArmExpert
from agents.cli import main


@pytest.fixture(scope="module")
def sphere(tmp_path_factory):
    """A mesh that cannot rest on the table: no stable placement."""
    path = tmp_path_factory.mktemp("meshes") / "ball.stl"
    trimesh.creation.icosphere(subdivisions=2, radius=0.03).export(path)
    return path


TICKER = re.compile(r": \d\d:\d\d$")  # a progress line of long work (planners.progress), not a message


def _one_line(capsys) -> str:
    """The one line a failure printed on stderr (progress lines and pybullet's banner aside)."""
    err = "\n".join(line for line in capsys.readouterr().err.replace("\r", "\n").splitlines()
                    if line.strip() and not line.startswith("pybullet build time") and not TICKER.search(line))
    assert "Traceback" not in err and len(err.strip().splitlines()) == 1, err
    return err.strip()


def test_an_object_without_placements_is_one_line_everywhere(sphere, capsys, prepared):
    for argv in (["info", str(sphere)], ["info", str(sphere), "--json"], ["plan", str(sphere), "--init", "0", "--goal", "0"],
                 ["demo", "--object", str(sphere)],
                 ["compare", "--objects", str(sphere), "--out", str(sphere.parent / "out"), "--no-progress"]):
        assert main(argv) == 2, argv
        assert "no stable placement" in capsys.readouterr().err, argv
    with pytest.raises(ValueError, match="no stable placement"):
        gym.make("SingleArmRegrasp-v0", object=str(sphere))


@pytest.mark.parametrize("argv,says", [
    (["demo", "--object", "no_such_object"], "no object 'no_such_object'"),
    (["plan", "l_block", "--init", "0", "--goal", "1", "--seed", "-5"], "--seed: must be a non-negative integer"),
    (["demo", "--seed", "-5"], "--seed: must be a non-negative integer"),
    (["plan", "l_block", "--init", "0", "--goal", "1", "--seed", "1.5"], "--seed: must be a non-negative integer"),
    (["plan", "l_block", "--init", "0", "--goal", "1", "--init-yaw", "nan"], "--init-yaw: must be a finite number"),
    (["plan", "l_block", "--init", "0", "--goal", "1", "--goal-yaw", "inf"], "--goal-yaw: must be a finite number"),
    (["choose", "l_block", "--init", "0", "--goal", "1", "--goal-yaw=-inf"], "--goal-yaw: must be a finite number"),
    (["plan", "l_block", "--init", "0", "--goal", "1", "--scale", "0"], "--scale: must be positive"),
    (["compare", "--trials", "0"], "--trials: must be a positive integer"),
    (["compare", "--out", ""], "--out: must not be empty"),
    (["objects", "--out", ""], "--out: must not be empty"),
    (["objects", "--out", "/proc/regrasp/objects"], "cannot use"),
    (["handover-map", "--out", "/proc/regrasp/map.png"], "no folder /proc/regrasp"),
    # Figures are checked before the work that fills them, not after it.
    (["handover-map", "--out", "/proc/map.png"], "cannot be written"),
    (["handover-map", "--out", "map.xyz"], "must end in one of"),
    (["handover-map", "--threshold", "1e9"], "no grid point is approached"),
    (["choose", "l_block", "--plot", "/proc/cells.png"], "cannot be written"),
    (["choose", "l_block", "--plot", "cells.xyz"], "must end in one of"),
    (["plan", "l_block", "--init", "0", "--goal", "1", "--max-faces", "10"], "more than the limit of 10"),
    (["info", "box_part", "--max-faces", "10"], "raise the limit"),
    (["plan", "l_block", "--planner", "quad", "--init", "0", "--goal", "1"], "invalid choice"),
    # A video path that cannot be written is refused before the episode, not after (imageio's
    # ffmpeg writer only reports it on stderr, and the demo used to say it had written it).
    (["demo", "--object", "l_block", "--video", "/proc/regrasp_demo.mp4"], "cannot be written"),
    (["demo", "--object", "l_block", "--video", "demo.xyz"], "must end in one of .mp4"),
    (["demo", "--object", "l_block", "--video", "."], "must end in one of"),
])
def test_bad_arguments_are_one_line_and_exit_2(argv, says, capsys, prepared):
    assert main(argv) == 2
    assert says in _one_line(capsys)


@pytest.mark.filterwarnings("error")  # numpy's overflow warnings, which used to come before the message
@pytest.mark.parametrize("scale,says", [("1e300", "8e+298 m across (more than"), ("1e-300", "8e-302 m across (less than")])
def test_a_scale_far_off_is_one_line_without_warnings(scale, says, capsys, prepared):
    assert main(["info", "box_part", "--scale", scale]) == 2
    assert says in _one_line(capsys)


def test_a_bad_mesh_and_a_file_for_a_folder_are_one_line(tmp_path, capsys, prepared):
    garbage = tmp_path / "broken.stl"
    garbage.write_bytes(b"solid nothing\nendsolid\n")
    assert main(["demo", "--object", str(garbage)]) == 2
    assert "broken" in _one_line(capsys)
    (tmp_path / "a_file").write_text("x")
    for argv in (["compare", "--objects", "l_block", "--out", str(tmp_path / "a_file")],
                 ["objects", "--family", "1", "--out", str(tmp_path / "a_file")]):
        assert main(argv) == 2
        _one_line(capsys)


def test_a_file_that_is_not_an_arm_count_model_is_one_line(tmp_path, capsys):
    import torch

    empty, text, other = tmp_path / "empty.pt", tmp_path / "text.pt", tmp_path / "list.pt"
    empty.write_bytes(b"")
    text.write_text("not a model")
    torch.save([1, 2], other)
    for path in (empty, text, other, tmp_path):
        assert main(["choose", "l_block", "--init", "0", "--goal", "1", "--model", str(path)]) == 2, path
        assert "is not an arm-count model" in _one_line(capsys), path


@pytest.mark.parametrize("script,argv,says", [
    ("train_sb3", ["--env", "SingleArmRegrasp-v0", "--algo", "ppo", "--n-envs", "0"], "--n-envs: must be a positive"),
    ("train_sb3", ["--env", "SingleArmRegrasp-v0", "--algo", "ppo", "--timesteps", "-5"], "--timesteps: must be a"),
    ("train_sb3", ["--env", "SingleArmRegrasp-v0", "--algo", "ppo", "--eval-freq", "0"], "--eval-freq: must be a"),
    ("train_bc", ["--env", "SingleArmRegrasp-v0", "--finetune", "-1"], "--finetune: must be a non-negative"),
    ("evaluate", ["--env", "SingleArmRegrasp-v0", "--episodes", "-1"], "--episodes: must be a positive"),
    ("train_multi_object", ["--epochs", "0"], "--epochs: must be a positive"),
])
def test_the_training_scripts_refuse_bad_counts(train_script, script, argv, says, capsys):
    with pytest.raises(SystemExit) as e:
        train_script(script).main(argv)
    assert e.value.code == 2 and says in capsys.readouterr().err


def test_evaluation_outputs_are_checked_before_the_episodes(train_script, tmp_path, capsys, monkeypatch):
    import agents.evaluation

    def refuse(*a, **k):
        raise AssertionError("the episodes ran before the outputs were checked")

    main_ = train_script("evaluate").main
    # The script's own name for evaluate, as it imported it.
    monkeypatch.setitem(main_.__globals__, "evaluate", refuse)
    assert agents.evaluation.evaluate is not refuse
    for argv, says in ((["--json", "/proc/regrasp_table.json"], "cannot be written"),
                       (["--plot", str(tmp_path / "table.xyz")], "must end in one of"),
                       (["--plot", str(tmp_path / "nowhere" / "table.png")], "no folder")):
        with pytest.raises(SystemExit) as e:
            main_(["--env", "SingleArmRegrasp-v0", "--episodes", "1", *argv])
        assert e.value.code == 2 and says in capsys.readouterr().err, argv
    assert not list(tmp_path.iterdir())  # and nothing was left behind


def test_a_model_to_start_from_that_is_not_one_is_one_line_and_writes_nothing(train_script, tmp_path, capsys):
    for init, says in ((tmp_path / "missing.zip", "no model at"), (tmp_path, "no model at")):
        with pytest.raises(SystemExit) as e:
            train_script("train_sb3").main(["--env", "SingleArmRegrasp-v0", "--algo", "ppo", "--object", "l_block",
                                            "--init", str(init), "--out", str(tmp_path / "run")])
        assert e.value.code == 2 and says in capsys.readouterr().err
    assert not (tmp_path / "run").exists()


@pytest.mark.parametrize("kwargs,says", [
    ({"failure_penalty": float("inf")}, "failure_penalty"), ({"failure_penalty": float("nan")}, "failure_penalty"),
    ({"failure_penalty": -1.0}, "failure_penalty"), ({"mass": float("nan")}, "mass"), ({"mass": -1.0}, "mass"),
    ({"mass": 0}, "mass"), ({"max_placements": 0}, "max_placements"), ({"yaw_bins": 0}, "yaw_bins"),
    ({"yaw_bins": 2.5}, "yaw_bins"), ({"handover_spins": 0}, "handover_spins"), ({"camera_width": 0}, "camera_width"),
])
def test_bad_constructor_arguments_raise_value_error_naming_them(kwargs, says):
    # A non-finite penalty would make rewards NaN (inf times a zero), a bad count an empty grid deep inside.
    with pytest.raises(ValueError, match=says):
        gym.make("SingleArmRegrasp-v0", object="l_block", execution="abstract", **kwargs)


def test_the_gui_without_a_display_is_one_line(capsys, monkeypatch, prepared):
    monkeypatch.delenv("DISPLAY", raising=False)
    assert main(["plan", "l_block", "--init", "0", "--goal", "1", "--validate", "--gui"]) == 2
    assert "needs a display" in _one_line(capsys)


# -- the environment ----------------------------------------------------------------------------
@pytest.fixture(scope="module")
def env(prepared):
    e = gym.make("SingleArmRegrasp-v0", object="l_block")
    # A first reset that succeeds: Gymnasium's passive checker (gym.make's) fails its first step otherwise.
    e.reset(seed=0)
    yield e
    e.close()


@pytest.mark.parametrize("options,key", [
    ({"goal_yaw": float("inf")}, "goal_yaw"), ({"init_yaw": float("nan")}, "init_yaw"),
    ({"init_placement": 1.7}, "init_placement"), ({"goal_placement": True}, "goal_placement"),
    ({"goal_placement": "1"}, "goal_placement"), ({"init_placement": 99}, "init_placement"),
    ({"init_yaw": "0"}, "init_yaw"), ({"goal": 1}, "goal"),
    ({"init_yaw": 2 ** 1100}, "init_yaw"),  # an int too large for a float
])
def test_bad_reset_options_raise_value_error_naming_the_key(env, options, key):
    with pytest.raises(ValueError, match=key):
        env.reset(seed=0, options=options)
    obs, _ = env.reset(seed=0, options={"init_placement": np.int64(1), "goal_yaw": np.float32(0.5)})
    assert env.observation_space.contains(obs)


def test_actions_that_are_not_integers_of_the_space_are_invalid(env):
    env.reset(seed=0)
    for bad in (2.7, True, np.float64(3.0), np.array([1, 2]), "1"):
        assert env.unwrapped.step(bad)[4]["failure"] == "invalid", bad


def test_a_step_after_the_end_changes_nothing_and_says_so(env):
    expert = SingleArmExpert(env, seed=0)
    obs, _ = env.reset(seed=3, options={"init_placement": 0, "goal_placement": 0})
    terminated = False
    for _ in range(16):
        obs, _, terminated, truncated, info = env.step(expert.predict(obs)[0])
        if terminated or truncated:
            break
    assert terminated and info["is_success"]
    # Nothing is feasible once the episode has ended, and a saved ended state says so too.
    assert not info["action_mask"].any() and not env.unwrapped.action_masks().any()
    state = env.unwrapped.get_state()
    pose = env.unwrapped.world.pose("object")
    for a in range(3):
        with pytest.warns(UserWarning, match="after the episode ended"):
            after, reward, term, trunc, info = env.unwrapped.step(a)
        assert info["failure"] == "episode_ended" and reward == 0.0 and term and not trunc
        assert not info["action_mask"].any()
        np.testing.assert_array_equal(after["observation"], obs["observation"])
    np.testing.assert_array_equal(env.unwrapped.world.pose("object"), pose)
    env.reset(seed=4)  # and reset() starts afresh
    assert env.unwrapped.action_masks().any()
    env.unwrapped.set_state(state)
    assert not env.unwrapped.action_masks().any()
    env.reset(seed=4)
    assert env.unwrapped.step(0)[4]["failure"] != "episode_ended"


def test_train_arm_count_refuses_a_missing_dataset_in_one_line(tmp_path, train_script, capsys):
    script = train_script("train_arm_count")
    with pytest.raises(SystemExit) as e:
        script.main(["--data", str(tmp_path / "none.npz"), "--out", str(tmp_path / "m.pt")])
    assert e.value.code == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "cannot read --data" in err[0]
    assert not (tmp_path / "m.pt").exists()  # nothing written


@pytest.mark.parametrize("script,flag", [
    ("bench_abstract", "--objects"), ("bench_compare", "--objects"), ("bench_dual_arm", "--objects"),
    ("bench_env", "--objects"), ("bench_precompute", "--objects"), ("bench_single_arm", "--objects"),
    ("physics_floor", "--objects"), ("bench_vec", "--object"), ("profile_env", "--object"),
    ("ab_trees", "--object")])
def test_a_benchmark_given_an_unknown_object_says_so_in_one_line(script, flag, capsys, monkeypatch):
    import runpy
    from pathlib import Path

    folder = Path(__file__).resolve().parent.parent / "benchmarks"
    monkeypatch.syspath_prepend(str(folder))  # the scripts import their sibling modules
    monkeypatch.setattr("sys.argv", [f"{script}.py", flag, "no_such_object"])
    with pytest.raises(SystemExit) as out:
        runpy.run_path(str(folder / f"{script}.py"), run_name="__main__")
    assert out.value.code == 2
    # argparse's usage, then the one line that says what is wrong (and nothing was run).
    err = capsys.readouterr().err
    assert "Traceback" not in err
    said = [line for line in err.splitlines() if "error:" in line]
    assert len(said) == 1 and "'no_such_object' is neither a built-in object" in said[0], err
