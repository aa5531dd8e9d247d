"""Path-following tasks: square, circle and figure-8, sized like the paper's maneuvers.

A path is a polyline in the walking-surface frame (m), starting at the origin heading +x. The
defaults follow the paper's maneuvers with a nominal step of `NOMINAL_STEP` (the 22.5 ms
heel-strike gait's stride per step in this model): a square of 36 steps a side, a circle of
80 steps, and a figure-8 of two such loops turning opposite ways.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from bigfoot_gym.envs._doc import with_base_sections
from bigfoot_gym.envs.tasks import _ProgressTask

#: Nominal forward progress per step (m) used to size the default paths.
NOMINAL_STEP = 6.8e-3


def square_path(side: float = 36 * NOMINAL_STEP, turn: float = 1.0) -> np.ndarray:
    """Closed square, first side along +x, turning left (turn = +1) or right (−1)."""
    pts = [(0.0, 0.0), (side, 0.0), (side, turn * side), (0.0, turn * side), (0.0, 0.0)]
    return np.array(pts)


def circle_path(
    circumference: float = 80 * NOMINAL_STEP, turn: float = 1.0, n: int = 160
) -> np.ndarray:
    """Closed circle through the origin, tangent to +x, turning left (+1) or right (−1)."""
    r = circumference / (2 * math.pi)
    a = np.linspace(0.0, 2 * math.pi, n + 1)
    return np.column_stack([r * np.sin(a), turn * r * (1.0 - np.cos(a))])


def figure8_path(circumference: float = 80 * NOMINAL_STEP, n: int = 160) -> np.ndarray:
    """Two circles through the origin: the first turning left, the second right."""
    left = circle_path(circumference, 1.0, n)
    right = circle_path(circumference, -1.0, n)
    return np.vstack([left, right[1:]])


PATHS = {"square": square_path, "circle": circle_path, "figure8": figure8_path}


@njit(cache=True)
def _project(path, dirs, seg_len, cum, headings, x, y, s_hint, window, out):
    """Nearest point of each position on the segments within ``window`` of its hint.

    Rows of ``out`` (3, n): arc length s, signed cross-track error e (left positive) and the
    direction of the nearest segment (rad).
    """
    n_seg = seg_len.shape[0]
    for i in range(x.shape[0]):
        # lo: the last point with cum <= s - window; hi: the first with cum >= s + window
        a, b = 0, n_seg + 1
        v = s_hint[i] - window
        while a < b:
            mid = (a + b) // 2
            if v < cum[mid]:
                b = mid
            else:
                a = mid + 1
        lo = a - 1
        a, b = 0, n_seg + 1
        v = s_hint[i] + window
        while a < b:
            mid = (a + b) // 2
            if cum[mid] < v:
                a = mid + 1
            else:
                b = mid
        hi = a
        hi = min(max(hi, lo + 1), n_seg)
        lo = max(lo, 0)
        hi = max(hi, lo + 1)  # (only when the hint is before the start)
        best_d, best_s, best_e, best_k = 0.0, 0.0, 0.0, -1
        for k in range(lo, hi):
            rel0 = x[i] - path[k, 0]
            rel1 = y[i] - path[k, 1]
            d0, d1 = dirs[k, 0], dirs[k, 1]
            u = rel0 * d0 + rel1 * d1
            if 0.0 > u:
                u = 0.0
            if seg_len[k] < u:
                u = seg_len[k]
            e = d0 * rel1 - d1 * rel0
            dist = math.hypot(x[i] - (path[k, 0] + u * d0), y[i] - (path[k, 1] + u * d1))
            if best_k < 0 or dist < best_d:
                best_d, best_s, best_k = dist, cum[k] + u, k
                best_e = math.copysign(dist, e) if dist > 0.0 else 0.0
        out[0, i] = best_s
        out[1, i] = best_e
        out[2, i] = headings[best_k]


@with_base_sections
class PathEnv(_ProgressTask):
    """BigFoot-Square / -Circle / -Figure8: follow a path drawn on the walking surface.

    ## Description
    See `BigFootEnv`. The action has a fifth component, the steering angle ψ_d ∈ [−π, π]
    (action value × π): the field azimuth becomes ψ_m → s·ψ_m + ψ_d as in the paper's
    maneuvers, so the paper's scripted maneuvers are expressible (square: ψ_d steps by 90°;
    circle: ψ_d grows by 4° and 5° on alternate steps).

    ## Observation Space
    The 11 entries of `BigFootEnv` (with its sensing options: camera, delay, noise), then:

    | index | observation | unit | bound |
    |---|---|---|---|
    | 11 | cross-track error (left of the path positive) | m | ±0.5 |
    | 12 | heading − path tangent direction | rad | ±π |
    | 13, 14 | sin, cos of the path tangent direction | – | ±1 |
    | 15 | progress along the path / path length | – | 0 – 1 |

    ## Rewards
    - `reward_forward = forward_weight · Δs` (mm of progress along the path);
    - `reward_lateral = −lateral_weight · |e|` (mm of cross-track error after the step);
    - `reward_effort = −effort_weight · P_m · P_L` (ms);
    - `reward_fall = −fall_penalty` on a fall, lift-off or numerical failure.
    Metrics: completion (0–1), mean and max cross-track error (mm) in `info`.

    ## Episode End
    As `BigFootEnv`, plus "completed" (the end of the path reached) and "left_path"
    (|cross-track error| > `max_cross_track`).

    ## Arguments
    `path` ("square", "circle", "figure8" or an (n, 2) array of points in m), `max_cross_track`
    (0.02 m), the reward weights (`lateral_weight` defaults to 0.05 here) and those of
    `BigFootEnv`. Episodes are not limited in time (`episode_time=None`).

    ## Version History
    - v0: first release.
    """

    TASK_KIND = "path"
    STEERING = True
    TASK_TERMINATIONS = ("completed", "left_path")

    def __init__(self, path="square", max_cross_track: float = 0.02, **kwargs):
        """Build the task; keyword arguments as in the class docstring."""
        if isinstance(path, str):
            if path not in PATHS:
                raise ValueError(f"path = {path!r} must be one of {sorted(PATHS)} or an array")
            pts = PATHS[path]()
        else:
            pts = np.asarray(path, dtype=float)
            if pts.ndim != 2 or pts.shape[1] != 2 or len(pts) < 2:
                raise ValueError("path must be an (n >= 2, 2) array of points (m)")
            if not np.all(np.isfinite(pts)):
                raise ValueError("path points must be finite")
        seg = np.diff(pts, axis=0)
        length = np.hypot(seg[:, 0], seg[:, 1])
        if np.any(length <= 0.0):
            raise ValueError("path has repeated consecutive points")
        if not (
            isinstance(max_cross_track, (int, float))
            and math.isfinite(max_cross_track)
            and max_cross_track > 0.0
        ):
            raise ValueError(f"max_cross_track = {max_cross_track!r} m must be > 0")
        self.path = pts
        self._seg = seg
        self._seg_len = length
        self._cum = np.concatenate([[0.0], np.cumsum(length)])
        self._dir = seg / length[:, None]  # unit tangent of each segment
        self._seg_heading = np.array([math.atan2(d[1], d[0]) for d in self._dir.tolist()])
        self.path_length = float(self._cum[-1])
        self.max_cross_track = float(max_cross_track)
        kwargs.setdefault("episode_time", None)
        kwargs.setdefault("lateral_weight", 0.05)
        super().__init__(**kwargs)

    # ------------------------------------------------------------------ geometry
    def project(self, x: float, y: float, s_hint: float = 0.0, window: float = 0.05):
        """Nearest point of the path near ``s_hint``: (arc length s, signed error e, tangent).

        Only segments within ``window`` (m) of arc length of ``s_hint`` are searched, so that
        progress along a closed or self-crossing path does not jump. (`project_many` for
        arrays of positions.)
        """
        s, e, tangent = self.project_many(np.array([x]), np.array([y]), np.array([s_hint]), window)
        return float(s[0]), float(e[0]), float(tangent[0])

    def project_many(self, x, y, s_hint, window: float = 0.05):
        """`project` of arrays (n,) of positions and hints: arrays (s, e, tangent).

        Of the segments in the window, the nearest one wins (the first on a tie); the signed
        error is positive left of the path.
        """
        x, y, s_hint = (np.ascontiguousarray(v, dtype=np.float64) for v in (x, y, s_hint))
        out = np.empty((3, len(x)))
        geometry = (self.path, self._dir, self._seg_len, self._cum, self._seg_heading)
        _project(*geometry, x, y, s_hint, float(window), out)
        return out[0], out[1], out[2]

    # ------------------------------------------------------------------ task hooks
    def _render_geometry(self):
        return self.path, None

    def _task_obs_bounds(self):
        return [-0.5, -math.pi, -1.0, -1.0, 0.0], [0.5, math.pi, 1.0, 1.0, 1.0]

    def _task_state(self, n):
        names = ("s", "e", "tangent", "error_sum", "error_max", "error_n")
        return {k: np.zeros(n) for k in names}

    def _task_reset(self, ts, options):
        for k in ("s", "e", "error_sum", "error_max", "error_n"):
            ts[k][:] = 0.0
        ts["tangent"][:] = math.atan2(self._seg[0, 1], self._seg[0, 0])

    def _task_obs(self, ts, m):
        tangent = ts["tangent"]
        heading_err = (m.heading - tangent + math.pi) % (2 * math.pi) - math.pi
        done = ts["s"] / self.path_length
        done = np.where(done > 0.0, done, 0.0)
        done = np.where(done < 1.0, done, 1.0)
        return np.stack([ts["e"], heading_err, np.sin(tangent), np.cos(tangent), done], axis=1)

    def _task_reward(self, ts, m):
        s_old = ts["s"]
        s, e, ts["tangent"] = self.project_many(m.x, m.y, s_old)
        ts["s"], ts["e"] = s, e
        err = np.abs(e)
        ts["error_sum"] = ts["error_sum"] + err
        ts["error_max"] = np.where(err > ts["error_max"], err, ts["error_max"])
        ts["error_n"] = ts["error_n"] + 1.0
        return {
            "forward": self.forward_weight * 1e3 * (s - s_old),
            "lateral": -self.lateral_weight * 1e3 * err,
            "effort": self._progress_terms(m)[2],
        }

    def _task_termination(self, ts, m):
        done = ts["s"] >= self.path_length - 1e-3
        left = np.abs(ts["e"]) > self.max_cross_track
        codes = self.terminations
        return np.where(done, codes.index("completed"), np.where(left, codes.index("left_path"), 0))

    def _task_info(self, ts):
        n = ts["error_n"]
        done = ts["s"] / self.path_length
        return {
            "completion": np.where(done < 1.0, done, 1.0),
            "cross_track": ts["e"],
            "mean_cross_track_mm": 1e3 * np.where(n > 0, ts["error_sum"] / np.maximum(n, 1.0), 0.0),
            "max_cross_track_mm": 1e3 * ts["error_max"],
        }
