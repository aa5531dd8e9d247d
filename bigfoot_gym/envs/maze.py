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
from numba import njit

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


@njit(cache=True)
def _is_wall_cell(wall, iy, ix):
    """Whether cell (iy, ix) is a wall (every cell off the grid is)."""
    ny, nx = wall.shape
    return not (0 <= iy < ny and 0 <= ix < nx) or wall[iy, ix]


@njit(cache=True)
def _cell_of(origin, x, y):
    """(finite, iy, ix): the grid cell of a position (m) relative to the start."""
    gx = x + origin[0]
    gy = y + origin[1]
    if not (math.isfinite(gx) and math.isfinite(gy)):
        return False, -1, -1
    return True, int(math.floor(gy / PITCH)), int(math.floor(gx / PITCH))


@njit(cache=True)
def _maze_distances(wall, exits, dist, origin, reach, x, y, out):
    """Per position: the exit distance, the wall clearance and whether it is in an exit cell.

    Rows of ``out`` (3, n): the shortest-path distance to the exit (m; inf in a wall cell),
    the distance to the nearest wall cell within ``reach`` cells (m; inf if none), 1.0 in an
    exit cell. A non-finite position is in a wall (inf, 0, 0).
    """
    for i in range(x.shape[0]):
        ok, iy, ix = _cell_of(origin, x[i], y[i])
        if not ok:
            out[0, i], out[1, i], out[2, i] = math.inf, 0.0, 0.0
            continue
        inside_wall = _is_wall_cell(wall, iy, ix)
        out[0, i] = math.inf if inside_wall else dist[iy, ix]
        gx = x[i] + origin[0]
        gy = y[i] + origin[1]
        best = math.inf
        for jy in range(iy - reach, iy + reach + 1):
            for jx in range(ix - reach, ix + reach + 1):
                if not _is_wall_cell(wall, jy, jx):
                    continue
                cx = gx
                if jx * PITCH > cx:
                    cx = jx * PITCH
                if (jx + 1) * PITCH < cx:
                    cx = (jx + 1) * PITCH
                cy = gy
                if jy * PITCH > cy:
                    cy = jy * PITCH
                if (jy + 1) * PITCH < cy:
                    cy = (jy + 1) * PITCH
                d = math.hypot(gx - cx, gy - cy)
                if d < best:
                    best = d
        out[1, i] = best
        out[2, i] = 1.0 if (not inside_wall and exits[iy, ix]) else 0.0


@njit(cache=True)
def _maze_obs(wall, dist, origin, ray_angles, ray_d, ray_range, nb, nb_len, x, y, heading, out):
    """Per position: the wall distances along the rays, then sin, cos of the descent direction.

    Row i of ``out`` (n, rays + 2): for each ray (at ``ray_angles`` from the heading) the first
    of the sample distances ``ray_d`` whose point is in a wall (m; ``ray_range`` if none); the
    direction in which the distance field falls fastest (its neighbours' gains per metre summed
    as vectors; 0 in a wall cell or where nothing improves), relative to the heading.
    """
    n_rays = ray_angles.shape[0]
    for i in range(x.shape[0]):
        h = heading[i]
        for k in range(n_rays):
            angle = h + ray_angles[k]
            c = math.cos(angle)
            s = math.sin(angle)
            r = ray_range
            for d in ray_d:
                ok, iy, ix = _cell_of(origin, x[i] + d * c, y[i] + d * s)
                if not ok or _is_wall_cell(wall, iy, ix):
                    r = d
                    break
            out[i, k] = r
        direction = 0.0
        ok, iy, ix = _cell_of(origin, x[i], y[i])
        if ok and not _is_wall_cell(wall, iy, ix):
            here = dist[iy, ix]
            gx = 0.0
            gy = 0.0
            for j in range(nb.shape[0]):
                dy, dx, n = nb[j, 0], nb[j, 1], nb_len[j]
                if _is_wall_cell(wall, iy + dy, ix + dx):
                    continue
                if dy != 0 and dx != 0:
                    if _is_wall_cell(wall, iy + dy, ix) or _is_wall_cell(wall, iy, ix + dx):
                        continue
                gain = (here - dist[iy + dy, ix + dx]) / (PITCH * n)
                if gain > 0.0:
                    gx += gain * dx / n
                    gy += gain * dy / n
            if gx != 0.0 or gy != 0.0:
                direction = math.atan2(gy, gx)
        rel = direction - h
        out[i, n_rays] = math.sin(rel)
        out[i, n_rays + 1] = math.cos(rel)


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
    The 11 entries of `BigFootEnv` (with its sensing options: camera, delay, noise), then: the
    distance to the nearest wall along 8 directions relative to the heading (m, up to 0.1 m),
    and the direction of steepest descent of the distance field relative to the heading (sin,
    cos).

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

    TASK_KIND = "maze"
    STEERING = True
    TASK_TERMINATIONS = ("completed", "hit_wall")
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
        self._wall = np.array([[c == "#" for c in r] for r in rows[::-1]])  # [iy, ix], y up
        self._exit = np.array([[c == "E" for c in r] for r in rows[::-1]])
        sy, sx = [(iy, r.index("S")) for iy, r in enumerate(rows[::-1]) if "S" in r][0]
        self._origin = np.array([(sx + 0.5) * PITCH, (sy + 0.5) * PITCH])
        self._dist = self._distance_field(nx, ny)
        if not np.isfinite(self._dist[sy, sx]):
            raise ValueError("no exit is reachable from the start")
        # tables of the geometry kernels: the rays' directions and sample distances, the
        # neighbours of a cell and their distances (cells)
        self._reach = int(math.ceil(self.RAY_RANGE / PITCH))
        self._ray_angles = np.array([k * 2 * math.pi / self.N_RAYS for k in range(self.N_RAYS)])
        step = PITCH / 4
        self._ray_d = np.array([k * step for k in range(1, int(self.RAY_RANGE / step) + 1)])
        self._nb = np.array(self._NEIGHBOURS, dtype=np.int64)
        self._nb_len = np.array([math.hypot(dy, dx) for dy, dx in self._NEIGHBOURS])
        start = self._distances(np.zeros(1), np.zeros(1))
        self._d_start, self._clear_start = float(start[0, 0]), float(start[1, 0])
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

    def _is_wall(self, iy, ix):
        ny, nx = self._wall.shape
        return not (0 <= iy < ny and 0 <= ix < nx) or bool(self._wall[iy, ix])

    def exit_distance(self, x, y) -> float:
        """Shortest-path distance (m) from a position to the exit through free cells."""
        return float(self._distances(np.array([x]), np.array([y]))[0, 0])

    def wall_clearance(self, x, y) -> float:
        """Distance (m) from a position to the nearest wall cell (0 inside one)."""
        return float(self._distances(np.array([x]), np.array([y]))[1, 0])

    def _distances(self, x, y) -> np.ndarray:
        """(3, n): exit distance, wall clearance and in-exit flag of arrays of positions."""
        x, y = (np.ascontiguousarray(v, dtype=np.float64) for v in (x, y))
        out = np.empty((3, len(x)))
        _maze_distances(self._wall, self._exit, self._dist, self._origin, self._reach, x, y, out)
        return out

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

    def _task_state(self, n):
        return {
            "d": np.zeros(n),
            "clear": np.zeros(n),
            "at_exit": np.zeros(n, dtype=bool),
            "success": np.zeros(n, dtype=bool),
        }

    def _task_reset(self, ts, options):
        ts["d"][:] = self._d_start
        ts["clear"][:] = self._clear_start
        ts["at_exit"][:] = False
        ts["success"][:] = False

    def _task_obs(self, ts, m):
        x, y, h = (np.ascontiguousarray(v) for v in (m.x, m.y, m.heading))
        out = np.empty((len(x), self.N_RAYS + 2))
        rays = (self._ray_angles, self._ray_d, self.RAY_RANGE)
        _maze_obs(self._wall, self._dist, self._origin, *rays, self._nb, self._nb_len, x, y, h, out)
        return out

    def _task_reward(self, ts, m):
        d_old = ts["d"]
        d, clear, at_exit = self._distances(m.x, m.y)
        ts["d"], ts["clear"], ts["at_exit"] = d, clear, at_exit != 0.0
        with np.errstate(invalid="ignore"):  # inf - inf: left a wall cell (masked)
            gain = np.where(np.isfinite(d), d_old - d, 0.0)
        shortfall = self.clearance_margin - clear
        return {
            "forward": self.forward_weight * 1e3 * gain,
            "lateral": -self.lateral_weight * 1e3 * np.where(shortfall > 0.0, shortfall, 0.0),
            "effort": self._progress_terms(m)[2],
        }

    def _task_termination(self, ts, m):
        hit = ts["clear"] < self.robot_radius
        done = ~hit & ts["at_exit"]
        ts["success"] = ts["success"] | (m.alive & done)
        codes = self.terminations
        return np.where(hit, codes.index("hit_wall"), np.where(done, codes.index("completed"), 0))

    def _task_info(self, ts):
        return {
            "success": ts["success"],
            "exit_distance_mm": 1e3 * ts["d"],
            "wall_clearance_mm": 1e3 * ts["clear"],
        }
