"""Video of the robot's motion: Gymnasium's ``RecordVideo`` with every primitive's in-between frames.

Gymnasium's wrapper captures one frame per ``step()``, and one step here is a whole primitive
(a pick can be 20 s of robot motion), so its videos jump from pose to pose. This subclass
has the environment send the frames of each step's motion as it is played
(``RegraspEnv.record_frames``), one every ``speedup / fps`` seconds of robot time, so that the
video, played at ``fps``, runs ``speedup`` times faster than the robot (1.0: real time).
"""

from __future__ import annotations

from gymnasium.wrappers import RecordVideo as GymnasiumRecordVideo


class RecordVideo(GymnasiumRecordVideo):
    """``gymnasium.wrappers.RecordVideo`` (same arguments; needs moviepy: ``pip install 'regrasp-gym[video]'``)
    that records the robot's motion within each step, ``speedup`` times faster than the robot."""

    def __init__(self, env, *args, speedup: float = 1.0, **kwargs):
        super().__init__(env, *args, **kwargs)
        self.speedup = float(speedup)
        env.unwrapped.record_frames(None, self.frames_per_sec, self.speedup)  # checks fps and speedup early

    def step(self, action):
        # Only while recording: a step's frames go to the video being recorded, then its last frame
        # as Gymnasium's wrapper takes it.
        base = self.env.unwrapped
        if self.recording:
            base.record_frames(self.recorded_frames.append, self.frames_per_sec, self.speedup)
        try:
            return super().step(action)
        finally:
            base.record_frames(None)
