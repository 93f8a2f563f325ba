"""Video of the motion: every primitive's in-between frames at render_fps of robot time (or a speed-up)."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

pytest.importorskip("moviepy")
imageio = pytest.importorskip("imageio.v2")
imageio_ffmpeg = pytest.importorskip("imageio_ffmpeg")

import gymnasium as gym  # noqa: E402

import regrasp_gym  # noqa: E402
from agents.experts import EXPERTS, rollout  # noqa: E402


def _frames_expected(robot_time: float, fps: float, speedup: float) -> int:
    """Motion frames of an episode: one at robot time 0 and one every speedup / fps seconds after."""
    return math.floor(robot_time * fps / speedup + 1e-6) + 1


def test_record_video_has_the_motion_at_render_fps(cache, tmp_path):
    env = gym.make("SingleArmRegrasp-v0", object="l_block", render_mode="rgb_array", camera_width=64, camera_height=48)
    env = regrasp_gym.RecordVideo(env, str(tmp_path), episode_trigger=lambda e: True, speedup=2.0)
    try:
        record = rollout(env, EXPERTS["single"](env, seed=0), 1, seed=0)[0]
    finally:
        env.close()
    assert record["success"] and record["execution_time"] > 5.0
    fps = regrasp_gym.RegraspEnv.metadata["render_fps"]
    (video,) = tmp_path.glob("*.mp4")
    frames, _ = imageio_ffmpeg.count_frames_and_secs(str(video))
    # Gymnasium's own frames (after reset and after each step) and the motion's, at fps / speedup of robot time.
    expected = 1 + record["steps"] + _frames_expected(record["execution_time"], fps, 2.0)
    assert abs(frames - expected) <= 1, (frames, expected)
    assert frames > 10 * (1 + record["steps"])  # not one frame per primitive


def test_frames_are_rendered_only_while_recorded(cache):
    env = gym.make("SingleArmRegrasp-v0", object="l_block", render_mode="rgb_array", camera_width=32, camera_height=24)
    base = env.unwrapped
    try:
        seen: list = []
        env.reset(seed=0)
        expert = EXPERTS["single"](env, seed=0)
        obs, *_ = env.step(expert.predict(None)[0])  # no sink: nothing recorded
        base.record_frames(seen.append, fps=5, speedup=1.0)
        _, _, _, _, info = env.step(expert.predict(obs)[0])
        assert not info["failure"]
        assert len(seen) == _frames_expected(info["duration"], 5, 1.0)
        assert all(f.shape == (24, 32, 3) and f.dtype == np.uint8 for f in seen)
        base.record_frames(None)
        with pytest.raises(ValueError, match="positive"):
            base.record_frames(seen.append, fps=0)
    finally:
        env.close()
    blind = gym.make("SingleArmRegrasp-v0", object="l_block")
    try:
        with pytest.raises(ValueError, match="rgb_array"):
            blind.unwrapped.record_frames([].append)
    finally:
        blind.close()


def test_demo_writes_a_gif_of_the_motion(cache, tmp_path, capsys):
    from agents.cli import main

    gif = tmp_path / "demo.gif"
    assert main(["demo", "--env", "SingleArmRegrasp-v0", "--object", "l_block", "--video", str(gif), "--size", "48x36",
                 "--fps", "5", "--speedup", "4", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["frames"] == _frames_expected(out["execution_time"], 5, 4.0)
    frames = imageio.mimread(str(gif))
    assert len(frames) == out["frames"] and frames[0].shape[:2] == (36, 48)
    assert main(["demo", "--video", str(gif), "--size", "48by36"]) == 2
