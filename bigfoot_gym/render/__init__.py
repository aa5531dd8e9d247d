"""Drawing the robot and its path, windows and clips (matplotlib and moviepy imported lazily).

- `FrameRenderer`, `draw_frame` (`topdown`): RGB frames with a top-down, a front and a side view;
- `HumanViewer`, `check_display` (`human`): the window of ``render_mode="human"``;
- `RecordVideo` (`video`): gymnasium's video recorder keeping every frame of each step.
"""

from __future__ import annotations

from bigfoot_gym._lazy import lazy_attributes

_LAZY = {
    "FrameRenderer": "bigfoot_gym.render.topdown",
    "draw_frame": "bigfoot_gym.render.topdown",
    "HumanViewer": "bigfoot_gym.render.human",
    "check_display": "bigfoot_gym.render.human",
    "RecordVideo": "bigfoot_gym.render.video",
}
__all__ = sorted(_LAZY)


__getattr__, __dir__ = lazy_attributes(globals(), _LAZY)
