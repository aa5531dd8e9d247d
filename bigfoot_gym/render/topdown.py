"""Top-down drawing of the robot, its trail and the task's geometry (matplotlib, lazy import).

`draw_frame` returns an RGB image (H, W, 3) uint8: the walking surface seen from above with the
trail of the shaft centre, the target path or maze walls, the robot as its two feet on the
shaft axis, and an inset with the front view of its roll.
"""

from __future__ import annotations

import math

import numpy as np


def draw_frame(
    trail: np.ndarray,
    state: np.ndarray,
    *,
    path: np.ndarray | None = None,
    walls: list | None = None,
    extent: tuple | None = None,
    size: tuple[int, int] = (480, 480),
    title: str = "",
    half_spacing: float = 2.5e-3,
) -> np.ndarray:
    """One frame.

    Args:
        trail: (n, 2) positions of the shaft centre (m).
        state: the paper's state (8,) at the frame (θ1, θ2, φ, ψ, rates).
        path: optional (m, 2) target path (m).
        walls: optional list of (x0, y0, x1, y1) rectangles (m).
        extent: (xmin, xmax, ymin, ymax) of the view (m), or None to fit.
        size: image size in pixels (width, height).
        title: text above the plot.
        half_spacing: half the distance between the feet, drawn along the shaft axis (m).
    """
    import matplotlib

    matplotlib.use("Agg", force=False)
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure
    from matplotlib.patches import Rectangle

    w, h = size
    fig = Figure(figsize=(w / 100, h / 100), dpi=100)
    canvas = FigureCanvasAgg(fig)
    ax = fig.add_axes([0.1, 0.08, 0.66, 0.82])
    mm = 1e3
    if walls:
        for x0, y0, x1, y1 in walls:
            ax.add_patch(
                Rectangle((x0 * mm, y0 * mm), (x1 - x0) * mm, (y1 - y0) * mm, color="#b5651d", lw=0)
            )
    if path is not None:
        ax.plot(path[:, 0] * mm, path[:, 1] * mm, "--", color="0.6", lw=1)
    trail = np.asarray(trail, dtype=float).reshape(-1, 2)
    ax.plot(trail[:, 0] * mm, trail[:, 1] * mm, "-", color="tab:blue", lw=1)
    x, y = trail[-1]
    psi = float(state[3])
    # shaft axis j1 in the reporting frame (x = −X, y = −Y) is (sin ψ, −cos ψ)
    jx, jy = math.sin(psi), -math.cos(psi)
    fx, fy = math.cos(psi), math.sin(psi)
    for side, color in ((-1.0, "tab:red"), (1.0, "tab:green")):
        cx, cy = x - side * half_spacing * jx, y - side * half_spacing * jy
        ax.plot([cx * mm], [cy * mm], "o", color=color, ms=4)
    ax.annotate(
        "",
        xy=((x + 4e-3 * fx) * mm, (y + 4e-3 * fy) * mm),
        xytext=(x * mm, y * mm),
        arrowprops={"arrowstyle": "->", "color": "k"},
    )
    if extent is None:
        pts = trail if path is None else np.vstack([trail, path])
        if walls:
            w_arr = np.array(walls, dtype=float)
            pts = np.vstack([pts, w_arr[:, :2], w_arr[:, 2:]])
        lo, hi = pts.min(axis=0), pts.max(axis=0)
        pad = max(0.02, 0.1 * float(np.max(hi - lo)))
        extent = (lo[0] - pad, hi[0] + pad, lo[1] - pad, hi[1] + pad)
    ax.set_xlim(extent[0] * mm, extent[1] * mm)
    ax.set_ylim(extent[2] * mm, extent[3] * mm)
    ax.set_aspect("equal")
    ax.set_xlabel("x (mm)")
    ax.set_ylabel("y (mm)")
    ax.set_title(title, fontsize=9)
    # inset: front view of the roll
    ins = fig.add_axes([0.79, 0.7, 0.19, 0.16])
    phi = float(state[2])
    ins.plot([-1.5, 1.5], [0, 0], color="0.4", lw=1)
    ins.plot([0, math.sin(phi)], [0.2, 0.2 + math.cos(phi)], color="k", lw=2)
    ins.set_xlim(-1.5, 1.5)
    ins.set_ylim(-0.1, 1.4)
    ins.set_xticks([])
    ins.set_yticks([])
    ins.set_title(f"roll {math.degrees(phi):.0f}°", fontsize=7)
    canvas.draw()
    img = np.asarray(canvas.buffer_rgba())[:, :, :3].copy()
    return img
