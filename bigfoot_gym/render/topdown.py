"""Frames of the robot: a top-down view of its walk, and front and side views of its rocking.

`FrameRenderer` keeps one matplotlib figure (Agg, off-screen): the static parts (axes, ticks,
path, walls) are drawn once into a background that is redrawn only when the top-down view has to
grow, and each frame restores it and draws the moving parts on top (blitting), which makes a
frame a few milliseconds; `draw_frame` is the one-shot form. matplotlib is
imported on first use only, and never through pyplot: drawing does not touch the user's
backend.

A frame (RGB, uint8, (H, W, 3)) shows, in millimetres:

- left, top-down: the trail of the shaft centre, the target path or maze walls, the feet
  (A red, B green, on the shaft axis) and an arrowhead along the heading (of fixed size on
  screen, so that the robot stays visible when the view is wide);
- right, front view (from behind, looking forward): the shaft rolled by φ and the two spherical
  feet outboard of their inner faces, on the ground line;
- right, side view (along the shaft, forward to the right): the feet's silhouette (the inner-edge
  circle of radius H) and each leg's centre of mass at its pitch θ, over ground marks that move
  with the robot.

Geometry (docs/model.md): the soles are one sphere of radius H_B about the shaft centre D, the
inner faces are at ±L along the shaft axis j2, the legs' centres of mass at ∓L_G j2 − H_G k3/k4.
In the reporting frame (x forward) the heading is ψ, the shaft axis j1 is (sin ψ, −cos ψ) and
foot A is at D − L j1.
"""

from __future__ import annotations

import math

import numpy as np

MM = 1e3
COLOR_A, COLOR_B = "tab:red", "tab:green"
#: Spacing of the moving ground marks of the side view (m).
GROUND_MARK_PITCH = 2e-3
#: The robot's marker in the top-down view: an arrowhead along +x (turned to the heading).
_ARROWHEAD = ((1.0, 0.0), (-0.7, 0.55), (-0.3, 0.0), (-0.7, -0.55), (1.0, 0.0))


class _GlyphLine:
    """Fast text for the line that changes every frame.

    matplotlib's text costs milliseconds per string; this rasterises each character of a
    monospace font once (at an integer pixel position, black on white) and writes a string by
    blending those cells into the image with numpy. Characters outside `CHARS` are blanks.
    """

    CHARS = "0123456789+-.,:=()%°× abcdefghijklmnopqrstuvwxyzABCDEFGHIJKLMNOPQRSTUVWXYZ"

    def __init__(self, fontsize: float):
        """Rasterise the characters (imports matplotlib)."""
        from matplotlib.backends.backend_agg import FigureCanvasAgg
        from matplotlib.figure import Figure
        from matplotlib.font_manager import FontProperties

        prop = FontProperties(family="DejaVu Sans Mono", size=fontsize)
        px = fontsize * 100 / 72  # the em in pixels at 100 dpi
        self.w = max(2, math.ceil(0.61 * px))  # DejaVu Sans Mono advances 0.602 em
        self.h = math.ceil(1.5 * px)
        n = len(self.CHARS)
        W, H = self.w * n, self.h
        fig = Figure(figsize=(W / 100, H / 100), dpi=100)
        canvas = FigureCanvasAgg(fig)
        for i, c in enumerate(self.CHARS):
            fig.text(
                i * self.w / W, 0.3, c, fontproperties=prop, color="k", ha="left", va="baseline"
            )
        canvas.draw()
        gray = np.asarray(canvas.buffer_rgba())[:H, :W, 0].astype(np.float32)
        alpha = 1.0 - gray / 255.0
        self._cells = {c: alpha[:, i * self.w : (i + 1) * self.w] for i, c in enumerate(self.CHARS)}

    def paste(self, img: np.ndarray, text: str, left: int, top: int) -> None:
        """Write ``text`` in black into ``img`` (H, W, 3) uint8, top-left corner at (left, top)."""
        if not text:
            return
        H, W = img.shape[:2]
        cells = [self._cells.get(c) for c in text]
        n = min(len(cells), max(0, (W - left) // self.w))
        h = min(self.h, H - top)
        if n <= 0 or h <= 0 or left < 0 or top < 0:
            return
        alpha = np.zeros((h, n * self.w), dtype=np.float32)
        for i, cell in enumerate(cells[:n]):
            if cell is not None:
                alpha[:, i * self.w : (i + 1) * self.w] = cell[:h]
        region = img[top : top + h, left : left + n * self.w]
        region[...] = (region * (1.0 - alpha[:, :, None])).astype(np.uint8)


def _roll_height(phi: float, L: float, H: float, H_B: float) -> float:
    """Height of the shaft centre above the ground at roll φ (m), from the contact states."""
    alpha = math.asin(L / H_B)
    if abs(phi) < alpha:
        return L * abs(math.sin(phi)) + H * math.cos(phi)
    return H_B


class FrameRenderer:
    """Draw frames of one robot into a reused off-screen figure.

    Args:
        L: half the distance between the feet's inner faces (m).
        H_B: radius of the sole sphere (m).
        L_G: lateral offset of the legs' centres of mass from the shaft centre (m).
        H_G: distance of the legs' centres of mass below the shaft axis (m).
        size: image size in pixels (width, height).
    """

    def __init__(
        self,
        L: float = 2.456e-3,
        H_B: float = 8e-3,
        L_G: float = 3.295e-3,
        H_G: float = 4.94e-3,
        size: tuple[int, int] = (640, 480),
    ):
        """Build the figure and its artists (imports matplotlib)."""
        w, h = (int(v) for v in size)
        if not (w >= 64 and h >= 64):
            raise ValueError(f"size = {size!r} must be at least (64, 64) pixels")
        if not (0.0 < L < H_B and L_G > 0.0 and H_G > 0.0):
            raise ValueError("geometry must satisfy 0 < L < H_B and L_G, H_G > 0 (m)")
        from matplotlib.backends.backend_agg import FigureCanvasAgg
        from matplotlib.figure import Figure

        self.L, self.H_B, self.L_G, self.H_G = L, H_B, L_G, H_G
        self.H = math.sqrt(H_B * H_B - L * L)
        self.size = (w, h)
        fig = Figure(figsize=(w / 100, h / 100), dpi=100)
        self._fig, self._canvas = fig, FigureCanvasAgg(fig)
        # text is the dearest part of a frame: only the short clock line changes per frame
        self._header = fig.text(0.5, 0.985, "", ha="center", va="top", fontsize=9)
        self._clock = _GlyphLine(fontsize=8)
        self._clock_at = (int(0.09 * w), int(round(0.06 * h)))  # left, top (pixels)
        # ---- top-down view
        box = (0.09, 0.09, 0.56, 0.8)
        ax = fig.add_axes(box)
        self._box_ratio = (box[3] * h) / (box[2] * w)  # height / width of the view in pixels
        ax.set_xlabel("x (mm)", fontsize=8)
        ax.set_ylabel("y (mm)", fontsize=8)
        ax.tick_params(labelsize=7)
        (self._path,) = ax.plot([], [], "--", color="0.6", lw=1)
        (self._trail,) = ax.plot([], [], "-", color="tab:blue", lw=1)
        # an arrowhead of fixed size in pixels, so that the robot stays visible on a long walk
        (self._marker,) = ax.plot([], [], ls="", mfc="none", mec="k", ms=11, mew=1.2)
        (self._foot_a,) = ax.plot([], [], "o", color=COLOR_A, ms=4)
        (self._foot_b,) = ax.plot([], [], "o", color=COLOR_B, ms=4)
        self._top = ax
        self._walls: list = []
        self._scene_pts = np.empty((0, 2))
        # ---- front view: one polygon per foot, the shaft, the ground
        r = 1.15 * H_B * MM
        fr = fig.add_axes([0.70, 0.52, 0.28, 0.37])
        fr.plot([-r, r], [0.0, 0.0], color="0.35", lw=1)
        (self._poly_a,) = fr.fill([0.0], [0.0], color=COLOR_A, alpha=0.55, lw=1, label="A")
        (self._poly_b,) = fr.fill([0.0], [0.0], color=COLOR_B, alpha=0.55, lw=1, label="B")
        (self._shaft,) = fr.plot([], [], "-", color="k", lw=2)
        fr.set_xlim(-r, r)
        fr.set_ylim(-0.1 * H_B * MM, 2.1 * H_B * MM)
        fr.set_aspect("equal")
        fr.set_xticks([])
        fr.set_yticks([])
        fr.legend(loc="upper left", fontsize=6, frameon=False, handlelength=1)
        fr.set_title("front view: roll φ", fontsize=7)
        u = np.linspace(-1.0, 1.0, 25)
        ca = L / H_B
        # the arc of the sole outboard of foot A's face: cos(a) <= -L/H_B (body frame j2, k2)
        a_max = math.acos(ca)
        self._arc = np.pi - a_max * u  # angles of foot A's arc; foot B's is pi - that
        # ---- side view: the feet's silhouette, the legs, the moving ground marks
        sd = fig.add_axes([0.70, 0.09, 0.28, 0.37])
        sd.plot([-r, r], [0.0, 0.0], color="0.35", lw=1)
        (self._marks,) = sd.plot([], [], "|", color="0.35", ms=5)
        t = np.linspace(0.0, 2.0 * math.pi, 49)
        self._circle = (np.cos(t), np.sin(t))
        (self._disc,) = sd.plot([], [], "-", color="0.3", lw=1)
        (self._leg_a,) = sd.plot([], [], "-o", color=COLOR_A, lw=2, ms=4, markevery=[1])
        (self._leg_b,) = sd.plot([], [], "-o", color=COLOR_B, lw=2, ms=4, markevery=[1])
        sd.set_xlim(-r, r)
        sd.set_ylim(-0.1 * H_B * MM, 2.1 * H_B * MM)
        sd.set_aspect("equal")
        sd.set_xticks([])
        sd.set_yticks([])
        sd.set_title("side view: leg pitch θ", fontsize=7)
        self._moving = [
            self._trail,
            self._marker,
            self._foot_a,
            self._foot_b,
            self._poly_a,
            self._poly_b,
            self._shaft,
            self._marks,
            self._disc,
            self._leg_a,
            self._leg_b,
        ]
        for a in self._moving:
            a.set_animated(True)
        self._extent: tuple | None = None
        self._background = None

    @classmethod
    def from_params(cls, params, size: tuple[int, int] = (640, 480)) -> FrameRenderer:
        """A renderer with the geometry of a `BigFootParams`."""
        return cls(L=params.L, H_B=params.H_B, L_G=params.L_G, H_G=params.H_G, size=size)

    def set_scene(
        self, path: np.ndarray | None = None, walls: list | None = None, header: str = ""
    ) -> None:
        """The static parts: a target path (m, 2), wall rectangles (x0, y0, x1, y1) and a header."""
        from matplotlib.patches import Rectangle

        self._header.set_text(header)

        for patch in self._walls:
            patch.remove()
        self._walls = []
        pts = [np.empty((0, 2))]
        if path is not None:
            path = np.asarray(path, dtype=float).reshape(-1, 2)
            self._path.set_data(path[:, 0] * MM, path[:, 1] * MM)
            pts.append(path)
        else:
            self._path.set_data([], [])
        for x0, y0, x1, y1 in walls or []:
            rect = Rectangle(
                (x0 * MM, y0 * MM), (x1 - x0) * MM, (y1 - y0) * MM, color="#b5651d", lw=0
            )
            self._top.add_patch(rect)
            self._walls.append(rect)
            pts.append(np.array([[x0, y0], [x1, y1]], dtype=float))
        self._scene_pts = np.vstack(pts)
        self._background = None
        self._extent = None

    def _fit(self, xmin: float, xmax: float, ymin: float, ymax: float) -> tuple:
        """Widen (xmin, xmax, ymin, ymax) to the view's aspect ratio (equal scales)."""
        w, h = xmax - xmin, ymax - ymin
        if h < self._box_ratio * w:
            c = 0.5 * (ymin + ymax)
            h = self._box_ratio * w
            ymin, ymax = c - 0.5 * h, c + 0.5 * h
        else:
            c = 0.5 * (xmin + xmax)
            w = h / self._box_ratio
            xmin, xmax = c - 0.5 * w, c + 0.5 * w
        return (xmin, xmax, ymin, ymax)

    def _auto_extent(self, trail: np.ndarray) -> tuple:
        """The current view if it still holds everything with a margin, else a wider one."""
        pts = np.vstack([trail, self._scene_pts])
        lo, hi = pts.min(axis=0), pts.max(axis=0)
        margin = max(0.005, 0.05 * float(np.max(hi - lo)))
        ext = self._extent
        if ext is not None and (
            lo[0] - margin >= ext[0]
            and hi[0] + margin <= ext[1]
            and lo[1] - margin >= ext[2]
            and hi[1] + margin <= ext[3]
        ):
            return ext
        pad = max(0.03, 0.5 * float(np.max(hi - lo)))
        return self._fit(lo[0] - pad, hi[0] + pad, lo[1] - pad, hi[1] + pad)

    def draw(
        self,
        trail: np.ndarray,
        state: np.ndarray,
        position: tuple[float, float] | None = None,
        *,
        text: str = "",
        extent: tuple | None = None,
    ) -> np.ndarray:
        """One frame, RGB (H, W, 3) uint8.

        Args:
            trail: (n, 2) earlier positions of the shaft centre (m).
            state: the paper's state (θ1, θ2, φ, ψ, ...) at the frame (rad).
            position: (x, y) of the shaft centre at the frame (m); None = the trail's last point.
            text: the short line that changes per frame (time, position), above the top view.
            extent: (xmin, xmax, ymin, ymax) of the top-down view (m), widened to equal scales,
                or None to fit (the view then grows in jumps as the robot walks out of it).
        """
        trail = np.asarray(trail, dtype=float).reshape(-1, 2)
        if position is None:
            if len(trail) == 0:
                raise ValueError("trail is empty and no position was given")
            x, y = (float(v) for v in trail[-1])
        else:
            x, y = float(position[0]), float(position[1])
            trail = np.vstack([trail, [[x, y]]])
        th1, th2, phi, psi = (float(v) for v in state[:4])
        if not all(math.isfinite(v) for v in (x, y, th1, th2, phi, psi)):
            raise ValueError("state and position must be finite")
        # ---- top-down
        self._trail.set_data(trail[:, 0] * MM, trail[:, 1] * MM)
        jx, jy = math.sin(psi), -math.cos(psi)
        fx, fy = math.cos(psi), math.sin(psi)  # the heading
        hs = self.L
        self._foot_a.set_data([(x - hs * jx) * MM], [(y - hs * jy) * MM])
        self._foot_b.set_data([(x + hs * jx) * MM], [(y + hs * jy) * MM])
        self._marker.set_data([x * MM], [y * MM])
        self._marker.set_marker([(fx * u - fy * v, fy * u + fx * v) for u, v in _ARROWHEAD])
        if extent is None:
            extent = self._auto_extent(trail)
        else:
            e = tuple(float(v) for v in extent)
            if not (len(e) == 4 and all(map(math.isfinite, e)) and e[0] < e[1] and e[2] < e[3]):
                raise ValueError(f"extent = {extent!r} must be finite (xmin < xmax, ymin < ymax)")
            extent = self._fit(*e)
        # ---- front view: body coordinates (along j2, along k2) -> (right, up)
        h = _roll_height(phi, self.L, self.H, self.H_B)
        c, s = math.cos(phi), math.sin(phi)
        R = self.H_B * MM
        for poly, arc in ((self._poly_a, self._arc), (self._poly_b, np.pi - self._arc)):
            u, v = R * np.cos(arc), R * np.sin(arc)
            poly.set_xy(np.column_stack([c * u - s * v, s * u + c * v + h * MM]))
        e = self.L_G * MM
        self._shaft.set_data([-c * e, c * e], [h * MM - s * e, h * MM + s * e])
        # ---- side view: forward to the right; a leg's centre of mass is at −H_G k3
        hc = h * MM
        Hm = self.H * MM
        self._disc.set_data(Hm * self._circle[0], hc + Hm * self._circle[1])
        g = self.H_G * MM
        for line, th in ((self._leg_a, th1), (self._leg_b, th2)):
            line.set_data([0.0, g * math.sin(th)], [hc, hc - g * math.cos(th) * c])
        r = 1.15 * R
        p = GROUND_MARK_PITCH * MM
        first = math.ceil((-r + x * MM) / p)
        xs = np.arange(first, first + int(2 * r / p) + 1) * p - x * MM
        self._marks.set_data(xs, np.zeros_like(xs))
        canvas = self._canvas
        if self._background is None or extent != self._extent:
            self._extent = extent
            self._top.set_xlim(extent[0] * MM, extent[1] * MM)
            self._top.set_ylim(extent[2] * MM, extent[3] * MM)
            canvas.draw()  # the static parts only: the moving ones are animated
            self._background = canvas.copy_from_bbox(self._fig.bbox)
        else:
            canvas.restore_region(self._background)
        for a in self._moving:
            self._fig.draw_artist(a)
        img = np.asarray(self._canvas.buffer_rgba())[:, :, :3].copy()
        self._clock.paste(img, text, *self._clock_at)
        return img


def draw_frame(
    trail: np.ndarray,
    state: np.ndarray,
    *,
    path: np.ndarray | None = None,
    walls: list | None = None,
    extent: tuple | None = None,
    size: tuple[int, int] = (640, 480),
    title: str = "",
    half_spacing: float = 2.456e-3,
) -> np.ndarray:
    """One frame with a fresh renderer (see `FrameRenderer` to draw many).

    Args:
        trail: (n, 2) positions of the shaft centre (m); the last one is the robot's.
        state: the paper's state (8,) at the frame (θ1, θ2, φ, ψ, rates).
        path: optional (m, 2) target path (m).
        walls: optional list of (x0, y0, x1, y1) rectangles (m).
        extent: (xmin, xmax, ymin, ymax) of the top-down view (m), or None to fit.
        size: image size in pixels (width, height).
        title: the header above the views.
        half_spacing: half the distance between the feet's inner faces, L (m).
    """
    r = FrameRenderer(L=half_spacing, size=size)
    r.set_scene(path, walls, header=title)
    return r.draw(trail, state, extent=extent)
