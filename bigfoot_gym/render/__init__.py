"""Drawing the robot and its path, windows and clips (matplotlib and moviepy imported lazily).

- `FrameRenderer`, `draw_frame` (`topdown`): RGB frames with a top-down, a front and a side view;
- `HumanViewer`, `check_display` (`human`): the window of ``render_mode="human"``;
- `RecordVideo` (`video`): gymnasium's video recorder keeping every frame of each step.
"""

from __future__ import annotations

import importlib
from typing import Any

_LAZY = {
    "FrameRenderer": "bigfoot_gym.render.topdown",
    "draw_frame": "bigfoot_gym.render.topdown",
    "HumanViewer": "bigfoot_gym.render.human",
    "check_display": "bigfoot_gym.render.human",
    "RecordVideo": "bigfoot_gym.render.video",
}
__all__ = sorted(_LAZY)


def __getattr__(name: str) -> Any:
    """Import the public names on first access."""
    if name in _LAZY:
        value = getattr(importlib.import_module(_LAZY[name]), name)
        globals()[name] = value
        return value
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


def __dir__() -> list[str]:
    """List the module's names, including the lazily imported ones."""
    return sorted(set(globals()) | set(_LAZY))
