"""A window for ``render_mode="human"``: frames shown in one matplotlib figure, paced in time.

`check_display` is called when an environment is built with ``render_mode="human"``: on a
machine without a display (no ``DISPLAY`` / ``WAYLAND_DISPLAY`` on Linux) or without an
interactive matplotlib backend it raises a `ValueError` that says what to use instead (the
environments turn it into a logged warning and show nothing, so that a headless run, or
gymnasium's `check_env` trying every render mode, neither fails nor hangs). `HumanViewer` opens the
window on its first frame and updates one image in place; each frame is held until 1/fps
seconds of wall time after the previous one (no catching up when drawing is slower). Closing the
window skips the display (and its pacing) until `HumanViewer.reopen`.
"""

from __future__ import annotations

import math
import os
import sys
import time

import numpy as np

_HEADLESS_HINT = (
    "use render_mode='rgb_array_list' and bigfoot_gym.render.RecordVideo (or "
    "gymnasium.utils.save_video.save_video) to write a clip instead"
)


def _interactive_backends() -> set[str]:
    try:
        from matplotlib.backends import BackendFilter, backend_registry

        names = backend_registry.list_builtin(BackendFilter.INTERACTIVE)
    except ImportError:  # matplotlib < 3.9
        from matplotlib import rcsetup

        names = rcsetup.interactive_bk
    return {n.lower() for n in names}


def check_display() -> str:
    """The interactive matplotlib backend that a window would use, or a `ValueError`.

    Raises:
        ValueError: (naming ``render_mode``) no display is set on Linux/BSD, or matplotlib has
            no interactive backend (it fell back to a file backend such as "agg").
    """
    if sys.platform.startswith(("linux", "freebsd", "openbsd", "netbsd")) and not (
        os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY")
    ):
        raise ValueError(
            "render_mode='human' needs a display, and neither DISPLAY nor WAYLAND_DISPLAY is "
            f"set (a headless machine); {_HEADLESS_HINT}"
        )
    import matplotlib

    backend = str(matplotlib.get_backend())  # resolves matplotlib's automatic choice
    if not (backend.lower().startswith("module://") or backend.lower() in _interactive_backends()):
        raise ValueError(
            f"render_mode='human' needs an interactive matplotlib backend, and matplotlib "
            f"uses {backend!r} (install tkinter or PyQt, or set MPLBACKEND=TkAgg/QtAgg); "
            f"{_HEADLESS_HINT}"
        )
    return backend


class HumanViewer:
    """Show RGB frames in one window at a given frame rate.

    Args:
        fps: frames per second of wall time (> 0).
        title: the window title.
    """

    def __init__(self, fps: float, title: str = "Big Foot"):
        """Prepare the viewer; the window opens with the first frame."""
        if not (isinstance(fps, (int, float)) and math.isfinite(fps) and fps > 0.0):
            raise ValueError(f"fps = {fps!r} must be a positive number")
        self.period = 1.0 / float(fps)
        self.title = title
        self._fig = None
        self._image = None
        self._due: float | None = None
        self.closed = False  # the user closed the window
        self.shown = 0  # frames shown

    def show(self, frame: np.ndarray) -> None:
        """Display one frame (H, W, 3) uint8, waiting until its time is due."""
        if self.closed:
            return
        import matplotlib.pyplot as plt

        if self._fig is None:
            h, w = frame.shape[:2]
            self._fig = plt.figure(self.title, figsize=(w / 100, h / 100), dpi=100)
            ax = self._fig.add_axes([0.0, 0.0, 1.0, 1.0])
            ax.set_axis_off()
            self._image = ax.imshow(frame, interpolation="nearest")
            plt.show(block=False)
        elif not plt.fignum_exists(self._fig.number):
            self.closed = True
            self._fig = self._image = None
            return
        else:
            self._image.set_data(frame)
        self._fig.canvas.draw_idle()
        now = time.perf_counter()
        if self._due is None or self._due < now - self.period:
            self._due = now  # first frame, or drawing fell behind: do not catch up
        # pause runs the window's event loop (so it stays responsive) while it waits
        plt.pause(max(self._due - now, 1e-3))
        self._due += self.period
        self.shown += 1

    def reopen(self) -> None:
        """Show frames again after the user closed the window (a new window opens)."""
        self.closed = False
        self._due = None

    def close(self) -> None:
        """Close the window."""
        if self._fig is not None:
            import matplotlib.pyplot as plt

            plt.close(self._fig)
        self._fig = self._image = None
