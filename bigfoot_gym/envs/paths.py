"""Path-following tasks: square, circle and figure-8, sized like the paper's maneuvers.

A path is a polyline in the walking-surface frame (m), starting at the origin heading +x. The
defaults follow the paper's maneuvers with a nominal step of `NOMINAL_STEP` (the 22.5 ms
heel-strike gait's stride per step in this model): a square of 36 steps a side, a circle of
80 steps, and a figure-8 of two such loops turning opposite ways.
"""

from __future__ import annotations

import math

import numpy as np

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


def _wrap(a: float) -> float:
    return (a + math.pi) % (2 * math.pi) - math.pi


@with_base_sections
class PathEnv(_ProgressTask):
    """BigFoot-Square / -Circle / -Figure8: follow a path drawn on the walking surface.

    ## Description
    See `BigFootEnv`. The action has a fifth component, the steering angle ψ_d ∈ [−π, π]
    (action value × π): the field azimuth becomes ψ_m → s·ψ_m + ψ_d as in the paper's
    maneuvers, so the paper's scripted maneuvers are expressible (square: ψ_d steps by 90°;
    circle: ψ_d grows by 4° and 5° on alternate steps).

    ## Observation Space
    The 11 entries of `BigFootEnv`, then:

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

    STEERING = True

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
        self.path_length = float(self._cum[-1])
        self.max_cross_track = float(max_cross_track)
        kwargs.setdefault("episode_time", None)
        kwargs.setdefault("lateral_weight", 0.05)
        super().__init__(**kwargs)

    # ------------------------------------------------------------------ geometry
    def project(self, x: float, y: float, s_hint: float = 0.0, window: float = 0.05):
        """Nearest point of the path near ``s_hint``: (arc length s, signed error e, tangent).

        Only segments within ``window`` (m) of arc length of ``s_hint`` are searched, so that
        progress along a closed or self-crossing path does not jump.
        """
        lo = np.searchsorted(self._cum, s_hint - window, side="right") - 1
        hi = np.searchsorted(self._cum, s_hint + window, side="left")
        lo, hi = max(lo, 0), min(max(hi, lo + 1), len(self._seg))
        best = None
        for k in range(lo, hi):
            p0 = self.path[k]
            d = self._seg[k] / self._seg_len[k]
            rel = np.array([x - p0[0], y - p0[1]])
            u = min(max(float(rel @ d), 0.0), self._seg_len[k])
            e = float(d[0] * rel[1] - d[1] * rel[0])
            foot = p0 + u * d
            dist = math.hypot(x - foot[0], y - foot[1])
            if best is None or dist < best[0]:
                best = (
                    dist,
                    self._cum[k] + u,
                    math.copysign(dist, e) if dist > 0 else 0.0,
                    math.atan2(d[1], d[0]),
                )
        return best[1], best[2], best[3]

    # ------------------------------------------------------------------ task hooks
    def _render_geometry(self):
        return self.path, None

    def _task_obs_bounds(self):
        return [-0.5, -math.pi, -1.0, -1.0, 0.0], [0.5, math.pi, 1.0, 1.0, 1.0]

    def _task_reset(self, options):
        self._s = 0.0
        self._e = 0.0
        self._tangent = math.atan2(self._seg[0, 1], self._seg[0, 0])
        self._errors = []

    def _task_obs(self):
        heading_err = _wrap(self._stepper.heading - self._tangent)
        return [
            self._e,
            heading_err,
            math.sin(self._tangent),
            math.cos(self._tangent),
            min(1.0, max(0.0, self._s / self.path_length)),
        ]

    def _task_reward(self, dx, dy, dt, pulse):
        st = self._stepper
        s_old = self._s
        self._s, self._e, self._tangent = self.project(st.x, st.lateral, s_old)
        self._errors.append(abs(self._e))
        return {
            "forward": self.forward_weight * 1e3 * (self._s - s_old),
            "lateral": -self.lateral_weight * 1e3 * abs(self._e),
            "effort": -self.effort_weight * pulse["P_m"] * 1e3 * pulse["pulse_length"],
        }

    def _task_termination(self):
        if self._s >= self.path_length - 1e-3:
            return "completed"
        if abs(self._e) > self.max_cross_track:
            return "left_path"
        return None

    def _info(self, terms, event, dt, termination):
        info = super()._info(terms, event, dt, termination)
        errs = self._errors if getattr(self, "_errors", None) else [0.0]
        info["completion"] = min(1.0, getattr(self, "_s", 0.0) / self.path_length)
        info["cross_track"] = getattr(self, "_e", 0.0)
        info["mean_cross_track_mm"] = 1e3 * float(np.mean(errs))
        info["max_cross_track_mm"] = 1e3 * float(np.max(errs))
        return info
