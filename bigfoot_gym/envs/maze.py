"""BigFoot-Maze: walls of LEGO bricks on an 8 mm grid; reach the exit without touching one.

A maze layout is data: a list of equal-length strings, one character per 8 mm cell (the LEGO
stud pitch), first row at the largest y: ``#`` wall, ``.`` floor, ``S`` start (the robot starts
at its centre heading +x), ``E`` exit cells. `DEFAULT_MAZE` is a 56 mm wide corridor of a
straight and two right turns, like the paper's LEGO maze; pass ``maze=`` another layout, or
generate one with `corridor_maze`.
"""

from __future__ import annotations

import math

import numpy as np

from bigfoot_gym.envs._doc import with_base_sections
from bigfoot_gym.envs.tasks import _ProgressTask

#: LEGO stud pitch (m).
PITCH = 8e-3


def corridor_maze(legs=((0, 30), (-1, 20), (-2, 25)), width: int = 7, margin: int = 2):
    """A maze layout carved as a corridor of straight legs.

    Args:
        legs: (direction, length in cells) per leg; directions in quarter turns from +x
            (0 = +x, 1 = +y, -1 = −y, ±2 = −x). The default is the paper-like sequence of a
            straight and two right turns.
        width: corridor width in cells (odd, so the start is centred).
        margin: wall cells around the corridor.

    Returns:
        The layout strings (first row at the largest y), with 'S' at the centre of the
        corridor's first cell and 'E' across its last cells.
    """
    if width < 1 or width % 2 == 0:
        raise ValueError("width must be a positive odd number of cells")
    half = width // 2
    free, x, y = set(), 0, 0
    dirs = {0: (1, 0), 1: (0, 1), -1: (0, -1), 2: (-1, 0), -2: (-1, 0)}
    exits = set()
    for k, (d, n) in enumerate(legs):
        if d not in dirs or n < 1:
            raise ValueError(f"bad leg {(d, n)!r}")
        ux, uy = dirs[d]
        start = -half if k == 0 else 0  # room behind the start, as in front of it
        for i in range(start, n + (half if k < len(legs) - 1 else 0)):
            cx, cy = x + ux * i, y + uy * i
            for j in range(-half, half + 1):
                free.add((cx - uy * j, cy + ux * j))
                if k == len(legs) - 1 and i >= n - 2:
                    exits.add((cx - uy * j, cy + ux * j))
        x, y = x + ux * n, y + uy * n
    xs = [p[0] for p in free]
    ys = [p[1] for p in free]
    x0, x1 = min(xs) - margin, max(xs) + margin
    y0, y1 = min(ys) - margin, max(ys) + margin
    rows = []
    for gy in range(y1, y0 - 1, -1):
        row = []
        for gx in range(x0, x1 + 1):
            if (gx, gy) == (0, 0):
                row.append("S")
            elif (gx, gy) in exits:
                row.append("E")
            elif (gx, gy) in free:
                row.append(".")
            else:
                row.append("#")
        rows.append("".join(row))
    return tuple(rows)


DEFAULT_MAZE = corridor_maze()


def _grid(maze):
    rows = [str(r) for r in maze]
    if not rows or any(len(r) != len(rows[0]) for r in rows):
        raise ValueError("maze rows must be non-empty strings of equal length")
    if any(c not in "#.SE" for r in rows for c in r):
        raise ValueError("maze characters must be '#', '.', 'S' or 'E'")
    if sum(r.count("S") for r in rows) != 1 or not any("E" in r for r in rows):
        raise ValueError("a maze needs exactly one 'S' and at least one 'E'")
    return rows


@with_base_sections
class MazeEnv(_ProgressTask):
    """BigFoot-Maze: walk from the start cell to an exit cell between LEGO walls.

    ## Description
    See `BigFootEnv`; as in the path tasks the action has a fifth component, the steering
    angle ψ_d. The robot is
    a disc of radius `robot_radius` (default 6 mm, about the feet's horizontal extent) on the
    floor; touching a wall cell ends the episode. Progress is measured along the shortest
    path through the free cells (a breadth-first distance field on the 8 mm grid).

    ## Observation Space
    The 11 entries of `BigFootEnv`, then: the distance to the nearest wall along 8 directions
    relative to the heading (m, up to 0.1 m), and the direction of steepest descent of the
    distance field relative to the heading (sin, cos).

    ## Rewards
    - `reward_forward = forward_weight · Δd` (mm by which the distance to the exit shrank);
    - `reward_lateral = −lateral_weight · max(0, clearance_margin − nearest wall)` (mm);
    - `reward_effort`, `reward_fall` as in `BigFootEnv`.
    Metric: success (reaching an exit), in `info["success"]`.

    ## Episode End
    "completed" (an exit reached), "hit_wall", and those of `BigFootEnv`.

    ## Arguments
    `maze` (layout strings), `robot_radius` (m), `clearance_margin` (m), the reward weights
    and those of `BigFootEnv`.

    ## Version History
    - v0: first release.
    """

    STEERING = True
    N_RAYS = 8
    RAY_RANGE = 0.1

    def __init__(
        self,
        maze=DEFAULT_MAZE,
        robot_radius: float = 6e-3,
        clearance_margin: float = 6e-3,
        **kwargs,
    ):
        """Build the task; keyword arguments as in the class docstring."""
        rows = _grid(maze)
        for name, v in (("robot_radius", robot_radius), ("clearance_margin", clearance_margin)):
            if not (isinstance(v, (int, float)) and math.isfinite(v) and v >= 0.0):
                raise ValueError(f"{name} = {v!r} m must be a finite number >= 0")
        self.maze = tuple(rows)
        self.robot_radius = float(robot_radius)
        self.clearance_margin = float(clearance_margin)
        ny, nx = len(rows), len(rows[0])
        self._wall = np.array([[c == "#" for c in r] for r in rows])[::-1]  # [iy, ix], y up
        self._exit = np.array([[c == "E" for c in r] for r in rows])[::-1]
        sy, sx = [(iy, r.index("S")) for iy, r in enumerate(rows[::-1]) if "S" in r][0]
        self._origin = np.array([(sx + 0.5) * PITCH, (sy + 0.5) * PITCH])
        self._dist = self._distance_field(nx, ny)
        if not np.isfinite(self._dist[sy, sx]):
            raise ValueError("no exit is reachable from the start")
        kwargs.setdefault("episode_time", None)
        kwargs.setdefault("lateral_weight", 0.05)
        super().__init__(**kwargs)

    # ------------------------------------------------------------------ grid geometry
    _NEIGHBOURS = tuple((dy, dx) for dy in (-1, 0, 1) for dx in (-1, 0, 1) if dy or dx)

    def _passable(self, iy, ix, dy, dx):
        """A move to a neighbour; a diagonal needs both orthogonal cells free."""
        if self._is_wall(iy + dy, ix + dx):
            return False
        return not (dy and dx) or not (self._is_wall(iy + dy, ix) or self._is_wall(iy, ix + dx))

    def _distance_field(self, nx, ny):
        """Shortest-path distance (m) to the exit through free cells (8-connected Dijkstra)."""
        import heapq

        d = np.full((ny, nx), np.inf)
        heap = []
        for iy, ix in zip(*np.nonzero(self._exit), strict=True):
            d[iy, ix] = 0.0
            heap.append((0.0, int(iy), int(ix)))
        heapq.heapify(heap)
        while heap:
            dist, iy, ix = heapq.heappop(heap)
            if dist > d[iy, ix]:
                continue
            for dy, dx in self._NEIGHBOURS:
                if not self._passable(iy, ix, dy, dx):
                    continue
                nd = dist + PITCH * math.hypot(dy, dx)
                if nd < d[iy + dy, ix + dx]:
                    d[iy + dy, ix + dx] = nd
                    heapq.heappush(heap, (nd, iy + dy, ix + dx))
        return d

    def _cell(self, x, y):
        """Grid cell (iy, ix) of a position in the env frame (start at the origin)."""
        gx, gy = x + self._origin[0], y + self._origin[1]
        return int(math.floor(gy / PITCH)), int(math.floor(gx / PITCH))

    def _is_wall(self, iy, ix):
        ny, nx = self._wall.shape
        return not (0 <= iy < ny and 0 <= ix < nx) or bool(self._wall[iy, ix])

    def exit_distance(self, x, y) -> float:
        """Shortest-path distance (m) from a position to the exit through free cells."""
        iy, ix = self._cell(x, y)
        if self._is_wall(iy, ix):
            return math.inf
        return float(self._dist[iy, ix])

    def wall_clearance(self, x, y) -> float:
        """Distance (m) from a position to the nearest wall cell (0 inside one)."""
        iy, ix = self._cell(x, y)
        gx, gy = x + self._origin[0], y + self._origin[1]
        best = math.inf
        r = int(math.ceil(self.RAY_RANGE / PITCH))
        for jy in range(iy - r, iy + r + 1):
            for jx in range(ix - r, ix + r + 1):
                if not self._is_wall(jy, jx):
                    continue
                cx = min(max(gx, jx * PITCH), (jx + 1) * PITCH)
                cy = min(max(gy, jy * PITCH), (jy + 1) * PITCH)
                best = min(best, math.hypot(gx - cx, gy - cy))
        return best

    def _ray(self, x, y, angle) -> float:
        step = PITCH / 4
        for k in range(1, int(self.RAY_RANGE / step) + 1):
            d = k * step
            if self._is_wall(*self._cell(x + d * math.cos(angle), y + d * math.sin(angle))):
                return d
        return self.RAY_RANGE

    # ------------------------------------------------------------------ task hooks
    def _render_geometry(self):
        walls = []  # runs of wall cells along each row, one rectangle per run
        ny, nx = self._wall.shape
        for iy in range(ny):
            ix = 0
            while ix < nx:
                if not self._wall[iy, ix]:
                    ix += 1
                    continue
                start = ix
                while ix < nx and self._wall[iy, ix]:
                    ix += 1
                x0, y0 = start * PITCH - self._origin[0], iy * PITCH - self._origin[1]
                walls.append((x0, y0, ix * PITCH - self._origin[0], y0 + PITCH))
        return None, walls

    def _task_obs_bounds(self):
        return ([0.0] * self.N_RAYS + [-1.0, -1.0], [self.RAY_RANGE] * self.N_RAYS + [1.0, 1.0])

    def _task_reset(self, options):
        self._d = self.exit_distance(0.0, 0.0)
        self._clear = self.wall_clearance(0.0, 0.0)
        self._success = False

    def _descent_direction(self, x, y):
        """Direction (rad) in which the distance to the exit falls fastest.

        The cell's neighbours' improvements per metre, summed as vectors.
        """
        iy, ix = self._cell(x, y)
        if self._is_wall(iy, ix):
            return 0.0
        here = self._dist[iy, ix]
        gx = gy = 0.0
        for dy, dx in self._NEIGHBOURS:
            if not self._passable(iy, ix, dy, dx):
                continue
            n = math.hypot(dy, dx)
            gain = (here - self._dist[iy + dy, ix + dx]) / (PITCH * n)
            if gain > 0.0:
                gx += gain * dx / n
                gy += gain * dy / n
        return math.atan2(gy, gx) if (gx or gy) else 0.0

    def _task_obs(self):
        st = self._stepper
        x, y, h = st.x, st.lateral, st.heading
        rays = [self._ray(x, y, h + k * 2 * math.pi / self.N_RAYS) for k in range(self.N_RAYS)]
        rel = self._descent_direction(x, y) - h
        return rays + [math.sin(rel), math.cos(rel)]

    def _task_reward(self, dx, dy, dt, pulse):
        st = self._stepper
        d_old = self._d
        self._d = self.exit_distance(st.x, st.lateral)
        self._clear = self.wall_clearance(st.x, st.lateral)
        gain = d_old - self._d if math.isfinite(self._d) else 0.0
        shortfall = max(0.0, self.clearance_margin - self._clear)
        return {
            "forward": self.forward_weight * 1e3 * gain,
            "lateral": -self.lateral_weight * 1e3 * shortfall,
            "effort": -self.effort_weight * pulse["P_m"] * 1e3 * pulse["pulse_length"],
        }

    def _task_termination(self):
        if self._clear < self.robot_radius:
            return "hit_wall"
        iy, ix = self._cell(self._stepper.x, self._stepper.lateral)
        if not self._is_wall(iy, ix) and self._exit[iy, ix]:
            self._success = True
            return "completed"
        return None

    def _info(self, terms, event, dt, termination):
        info = super()._info(terms, event, dt, termination)
        info["success"] = bool(getattr(self, "_success", False))
        info["exit_distance_mm"] = 1e3 * getattr(self, "_d", math.nan)
        info["wall_clearance_mm"] = 1e3 * getattr(self, "_clear", math.nan)
        return info
