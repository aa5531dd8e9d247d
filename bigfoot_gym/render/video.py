"""Recording clips with every frame of each step (``render_mode="rgb_array_list"``).

One environment step spans a whole magnetic pulse and the rocking after it, so the environments'
``rgb_array_list`` mode returns several frames per step. gymnasium's own
`gymnasium.wrappers.RecordVideo` (1.x) keeps only the *last* frame of that list after each step,
which makes a clip of one frame per step; `RecordVideo` here is the same wrapper (same triggers,
file names and arguments) keeping every frame. Writing the file needs moviepy
(``pip install "bigfoot-gym[video]"``). Without a wrapper, ``env.render()`` after an episode
returns all its frames, for `gymnasium.utils.save_video.save_video` or any writer.
"""

from __future__ import annotations

import numpy as np
from gymnasium import logger
from gymnasium.wrappers import RecordVideo as _GymRecordVideo


class RecordVideo(_GymRecordVideo):
    """`gymnasium.wrappers.RecordVideo` that keeps every frame ``render()`` returns.

    Use it on an environment made with ``render_mode="rgb_array_list"``; the clip then plays at
    the environment's ``render_fps`` with its ``render_slowdown``. ``video_length`` counts
    frames. With ``render_mode="rgb_array"`` it behaves as gymnasium's wrapper.
    """

    def _capture_frame(self):
        assert self.recording, "Cannot capture a frame, recording wasn't started."
        out = self.env.render()
        frames = out if isinstance(out, list) else [out]
        for frame in frames:
            if not isinstance(frame, np.ndarray):
                self.stop_recording()
                logger.warn(
                    "Recording stopped: expected the frames returned by render to be numpy "
                    f"arrays, got {type(frame)}."
                )
                return
        if isinstance(out, list):
            # kept for a later wrapper.render(), as gymnasium does; a step shorter than one
            # frame interval legitimately brings no frame
            self.render_history += frames
        self.recorded_frames += frames
