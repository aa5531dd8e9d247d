"""The paper's open-loop maneuvers as steering-angle scripts, and the maze plan.

A script gives the steering angle ψ_d (degrees) of step k (one step is one pulse), the fifth
action component of the path and maze tasks (action value ψ_d / 180°, wrapped into (−180°, 180°]).
The paper's maneuvers (its "Miscellaneous Maneuvers" section):

- square: 36 forward steps, then ψ_d += 90°; repeated (ψ_d(k) = 90° · floor(k / 36)).
  Positive ψ_d turns the robot to the left, as the default square path does.
- circle: 80 steps with ψ_d += 4° and ψ_d += 5° on alternate steps (360° a loop);
  ψ_d(0) = 0, ψ_d(1) = 4°, ψ_d(2) = 9°, ... ψ_d(80) = 360°; repeated.
- figure-8: one such loop adding, the next subtracting (period 160 steps).
- maze: straight walks and right turns (ψ_d −= 90°). The straight lengths come from the maze
  layout (`maze_legs`: the corridor's centre line from the start cell to each corner centre)
  and from the measured stride of the pulse scheme (`measure_turn`: on an open floor, the
  progress after n steps from rest, the progress along the new direction n steps after a 90°
  turn, and the overshoot along the old direction that a turn carries). The steps of a leg
  are the n whose predicted position at the corner is nearest the corner centre; the last leg
  walks on until the episode ends.

All scripts are open loop: nothing is sensed, so every error of stride or heading accumulates.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from bigfoot_agents.baselines import Pulse
from bigfoot_agents.envs import STEERING_KINDS, check_env_id, make_env, task_kind
from bigfoot_agents.policies import Policy

#: The paper's square: steps per side and turn (deg).
SQUARE_SIDE_STEPS = 36
SQUARE_TURN_DEG = 90.0
#: The paper's circle: steps per loop and alternating increments (deg).
CIRCLE_STEPS = 80
CIRCLE_INCREMENTS_DEG = (4.0, 5.0)
#: Maze turns (deg): right turns.
MAZE_TURN_DEG = -90.0


def wrap_deg(a: float) -> float:
    """An angle in degrees wrapped into (−180, 180]."""
    w = math.fmod(a + 180.0, 360.0)
    if w < 0.0:
        w += 360.0
    w -= 180.0
    return 180.0 if w == -180.0 else w


@dataclass(frozen=True)
class SquareScript:
    """ψ_d(k) = turn_deg · floor(k / side_steps): the paper's square."""

    side_steps: int = SQUARE_SIDE_STEPS
    turn_deg: float = SQUARE_TURN_DEG

    def __call__(self, k: int) -> float:
        """ψ_d (deg) of step k."""
        return self.turn_deg * (k // self.side_steps)


@dataclass(frozen=True)
class CircleScript:
    """ψ_d grows by the alternating increments, one per step: the paper's circle."""

    increments: tuple[float, float] = CIRCLE_INCREMENTS_DEG
    sign: float = 1.0

    def __call__(self, k: int) -> float:
        """ψ_d (deg) of step k: the sum of the increments of the steps before it."""
        a, b = self.increments
        return self.sign * ((k // 2) * (a + b) + (a if k % 2 else 0.0))


@dataclass(frozen=True)
class Figure8Script:
    """One circle loop adding to ψ_d, the next subtracting: the paper's figure-8."""

    loop_steps: int = CIRCLE_STEPS
    increments: tuple[float, float] = CIRCLE_INCREMENTS_DEG

    def __call__(self, k: int) -> float:
        """ψ_d (deg) of step k (period 2 · loop_steps)."""
        circle = CircleScript(self.increments)
        j = k % (2 * self.loop_steps)
        if j <= self.loop_steps:
            return circle(j)
        return circle(self.loop_steps) - circle(j - self.loop_steps)


@dataclass(frozen=True)
class LegsScript:
    """Straight legs with a turn after each: ``legs`` = ((steps, turn_deg), ...).

    ψ_d(k) is the sum of the turns of the legs that ended at or before step k; after the last
    leg it stays where it is.
    """

    legs: tuple[tuple[int, float], ...]

    def __call__(self, k: int) -> float:
        """ψ_d (deg) of step k."""
        psi, end = 0.0, 0
        for steps, turn in self.legs:
            end += steps
            if k < end:
                break
            psi += turn
        return psi


SCRIPTS = {"square": SquareScript, "circle": CircleScript, "figure8": Figure8Script}


def script_sequence(script, n: int) -> np.ndarray:
    """ψ_d (deg, wrapped into (−180, 180]) of steps 0 … n−1."""
    return np.array([wrap_deg(script(k)) for k in range(n)])


class ScriptedPolicy(Policy):
    """A constant pulse with a steering-angle script (stateful: the state is the step count)."""

    stateful = True

    def __init__(self, name, env_id, env_kwargs, pulse_action, script, info=None):
        """See `Policy`; ``pulse_action`` are the 4 pulse components, ``script`` ψ_d(k) in deg."""
        super().__init__(name, env_id, env_kwargs, info)
        self.pulse_action = np.asarray(pulse_action, dtype=np.float32).copy()
        self.script = script

    def psi_d_deg(self, step: int) -> float:
        """The steering angle (deg, wrapped) of a step."""
        return wrap_deg(self.script(step))

    def _act(self, step: int) -> np.ndarray:
        return np.append(self.pulse_action, np.float32(self.psi_d_deg(step) / 180.0))


# ------------------------------------------------------------------------------ maze layout
@dataclass(frozen=True)
class Leg:
    """One straight of a corridor maze: heading (quarter turns from +x), length (m), turn after.

    ``turn_deg`` is None for the last leg (the one that reaches the exit).
    """

    direction: int
    length: float
    turn_deg: float | None


_DIRS = ((1, 0), (0, 1), (-1, 0), (0, -1))  # quarter turns from +x, counter-clockwise


def maze_legs(maze, pitch: float | None = None) -> list[Leg]:
    """The centre line of a corridor maze as straight legs, from the layout strings.

    From the start cell heading +x: the free cells straight ahead are counted up to the wall;
    the corner centre lies half a corridor width before that wall (the half width is measured
    at the start, perpendicular to the heading). At the corner the corridor continues to the
    right or to the left (whichever side is open beyond the half width); a straight on which
    an exit cell lies, or that ends at a dead end, is the last leg.

    Args:
        maze: layout strings as in `bigfoot_gym.envs.maze` (first row at the largest y).
        pitch: cell size (m); the LEGO pitch by default.

    Raises:
        ValueError: a layout that is not a corridor of straight legs.
    """
    from bigfoot_gym.envs.maze import PITCH

    pitch = PITCH if pitch is None else pitch
    rows = [str(r) for r in maze][::-1]  # rows[iy], y up
    ny, nx = len(rows), len(rows[0]) if rows else 0
    start = next(((iy, r.index("S")) for iy, r in enumerate(rows) if "S" in r), None)
    if not rows or any(len(r) != nx for r in rows) or start is None:
        raise ValueError("maze: equal-length rows with a start cell 'S' are needed")
    sy, sx = start

    def free(ix, iy):
        return 0 <= iy < ny and 0 <= ix < nx and rows[iy][ix] != "#"

    def run(ix, iy, d):
        n = 0
        while free(ix + (n + 1) * d[0], iy + (n + 1) * d[1]):
            n += 1
        return n

    left, right = _DIRS[1], _DIRS[3]
    half_l, half_r = run(sx, sy, left), run(sx, sy, right)
    if half_l != half_r:
        raise ValueError(
            f"maze: the start is not centred in its corridor ({half_l} free cells to the "
            f"left, {half_r} to the right)"
        )
    half = half_l
    legs: list[Leg] = []
    x, y, h = sx, sy, 0
    for _ in range(64):
        d = _DIRS[h % 4]
        ahead = run(x, y, d)
        exit_at = next(
            (n for n in range(1, ahead + 1) if rows[y + n * d[1]][x + n * d[0]] == "E"), None
        )
        n_corner = ahead - half
        turn = None
        if exit_at is None and n_corner > 0:
            cx, cy = x + n_corner * d[0], y + n_corner * d[1]
            r = _DIRS[(h - 1) % 4]
            lft = _DIRS[(h + 1) % 4]
            if run(cx, cy, r) > half:
                turn = -90.0
            elif run(cx, cy, lft) > half:
                turn = 90.0
        if turn is None:
            # last leg: to the exit's first cell (or the dead end)
            n_end = exit_at - 0.5 if exit_at is not None else float(ahead)
            legs.append(Leg(h % 4, n_end * pitch, None))
            if exit_at is None:
                raise ValueError("maze: the corridor ends without reaching an exit cell")
            return legs
        legs.append(Leg(h % 4, n_corner * pitch, turn))
        x, y = x + n_corner * d[0], y + n_corner * d[1]
        h += 1 if turn > 0 else -1
    raise ValueError("maze: more than 64 legs; not a corridor maze")


# ------------------------------------------------------------------------------ stride data
@dataclass(frozen=True)
class TurnProfile:
    """Measured on an open floor with one pulse scheme (all lengths in m).

    Attributes:
        from_rest: forward position after n steps from rest, n = 0 … len − 1.
        after_turn: progress along the new heading n steps after the step that turns it
            (n = 0 … len − 1), the turn of ``turn_deg`` taken after ``lead_steps`` steps.
        overshoot: how far the turning robot carries on along its old heading (m).
        stride: steady progress per step (m), the mean of the last ten straight steps.
        turn_deg: the turn measured (deg).
        lead_steps: straight steps from rest before the turn.
    """

    from_rest: tuple[float, ...]
    after_turn: tuple[float, ...]
    overshoot: float
    stride: float
    turn_deg: float
    lead_steps: int = 40

    def steps_to(self, length: float, profile: str, carry: float = 0.0) -> int:
        """Steps n whose predicted progress (plus ``carry``) is nearest ``length`` (m)."""
        p = np.array(self.from_rest if profile == "from_rest" else self.after_turn)
        n_max = max(len(p) - 1, int(math.ceil(length / self.stride)) + 5)
        ext = np.concatenate([p, p[-1] + self.stride * np.arange(1, n_max - len(p) + 2)])
        return int(np.argmin(np.abs(ext + carry - length)))


def measure_turn(
    pulse: Pulse,
    env_kwargs: dict,
    turn_deg: float = MAZE_TURN_DEG,
    lead_steps: int = 40,
    after_steps: int = 60,
) -> TurnProfile:
    """Measure a pulse scheme's stride and its response to a turn on an open floor.

    A path environment with a straight path far longer than the walk and a 5 m cross-track
    allowance is the open floor: ``lead_steps`` straight steps from rest, then ψ_d = turn_deg
    for ``after_steps`` steps.

    Raises:
        ValueError: the scheme does not walk (it falls, stalls or makes no progress).
    """
    key = (
        pulse,
        tuple(sorted((k, repr(v)) for k, v in env_kwargs.items())),
        turn_deg,
        lead_steps,
        after_steps,
    )
    if key not in _PROFILES:
        if len(_PROFILES) >= 64:
            _PROFILES.clear()
        _PROFILES[key] = _measure(pulse, env_kwargs, turn_deg, lead_steps, after_steps)
    return _PROFILES[key]


#: Measured profiles, keyed by the pulse, the keyword arguments' reprs and the turn.
_PROFILES: dict = {}


def _measure(pulse, env_kwargs, turn_deg, lead_steps, after_steps):
    import inspect

    from bigfoot_gym.envs.base import BigFootEnv
    from bigfoot_gym.envs.paths import PathEnv

    # the robot's and the pulse's arguments only (not the task's: maze layout, weights, ...)
    own = set(inspect.signature(BigFootEnv.__init__).parameters) - {"self", "render_mode"}
    kwargs = {k: v for k, v in env_kwargs.items() if k in own}
    env = PathEnv(path=np.array([[0.0, 0.0], [50.0, 0.0]]), max_cross_track=5.0, **kwargs)
    a = pulse.action(env)
    env.reset(seed=0)
    xs, pts = [0.0], []
    stop = None
    for k in range(lead_steps + after_steps):
        psi = 0.0 if k < lead_steps else turn_deg
        _, _, term, trunc, info = env.step(np.append(a, np.float32(psi / 180.0)))
        if k < lead_steps:
            xs.append(info["x"])
        if k == lead_steps - 1:
            p0 = np.array([info["x"], info["y"]])
        if k >= lead_steps - 1:
            pts.append([info["x"], info["y"]])
        if term or trunc:
            stop = info["termination"] or "truncated"
            break
    env.close()
    if stop is not None or xs[-1] <= 0.0 or np.mean(np.diff(xs[-11:])) < 1e-4:
        raise ValueError(
            f"the scheme does not walk on an open floor ({stop or 'no forward progress'}); "
            "no maze plan can be derived from its stride"
        )
    rel = np.array(pts) - p0
    t = math.radians(turn_deg)
    along = rel @ np.array([math.cos(t), math.sin(t)])
    old = rel @ np.array([1.0, 0.0])
    stride = float(np.mean(np.diff(xs[-11:])))
    # the old-heading component settles once the turn is done: its value after the first
    # quarter of the record (heading errors make it drift slowly afterwards)
    overshoot = float(old[min(len(old) - 1, max(5, after_steps // 4))])
    return TurnProfile(tuple(xs), tuple(along), overshoot, stride, turn_deg, lead_steps)


def maze_script(maze, pulse: Pulse, env_kwargs: dict) -> tuple[LegsScript, dict]:
    """The maze maneuver: steps per leg from the layout and the scheme's measured stride.

    Returns:
        (script, plan): the steering script and a JSON-able description of how it was derived.
    """
    legs = maze_legs(maze)
    prof = measure_turn(pulse, env_kwargs, MAZE_TURN_DEG)
    plan_legs, steps_legs = [], []
    for i, leg in enumerate(legs):
        if leg.turn_deg is None:
            plan_legs.append({"length_mm": 1e3 * leg.length, "steps": None, "turn_deg": None})
            break
        if leg.turn_deg != MAZE_TURN_DEG:
            raise ValueError("maze: the scripted maze run makes right turns only")
        n = prof.steps_to(leg.length, "from_rest" if i == 0 else "after_turn", carry=prof.overshoot)
        steps_legs.append((n, leg.turn_deg))
        plan_legs.append({"length_mm": 1e3 * leg.length, "steps": n, "turn_deg": leg.turn_deg})
    plan = {
        "legs": plan_legs,
        "stride_mm": 1e3 * prof.stride,
        "turn_overshoot_mm": 1e3 * prof.overshoot,
    }
    return LegsScript(tuple(steps_legs)), plan


def scripted_policy(
    env_id: str, pulse: Pulse, env_kwargs: dict, *, name: str, info: dict | None = None
) -> ScriptedPolicy:
    """The scripted maneuver of ``env_id``'s path or maze, with a constant ``pulse``.

    Args:
        env_id: a path task (its ``path`` is "square", "circle" or "figure8") or the maze.
        pulse: the pulse (SI) of every step.
        env_kwargs: environment keyword arguments (trigger, ...).
        name: the policy's name.
        info: extra description entries.

    Raises:
        ValueError: the task has no scripted maneuver (a straight task, or a path given as points).
    """
    check_env_id(env_id)
    kind = task_kind(env_id)
    if kind not in STEERING_KINDS:
        raise ValueError(f"{env_id} has no steering: scripted maneuvers need a path or maze task")
    env = make_env(env_id, **env_kwargs)
    try:
        a = pulse.action(env)
        desc = dict(info or {})
        if kind == "maze":
            script, plan = maze_script(env.unwrapped.maze, pulse, env_kwargs)
            desc["maneuver"] = {"name": "maze", **plan}
        else:
            path = env.spec.kwargs.get("path")
            if not isinstance(path, str) or path not in SCRIPTS:
                raise ValueError(
                    f"{env_id}: a scripted maneuver exists for the paths {sorted(SCRIPTS)}, "
                    "not for a path given as points"
                )
            script = SCRIPTS[path]()
            desc["maneuver"] = {"name": path, **_script_doc(script)}
    finally:
        env.close()
    return ScriptedPolicy(name, env_id, env_kwargs, a, script, desc)


def _script_doc(script) -> dict:
    if isinstance(script, SquareScript):
        return {"side_steps": script.side_steps, "turn_deg": script.turn_deg}
    if isinstance(script, CircleScript):
        return {"increments_deg": list(script.increments)}
    return {"loop_steps": script.loop_steps, "increments_deg": list(script.increments)}


__all__ = [
    "CircleScript",
    "Figure8Script",
    "Leg",
    "LegsScript",
    "ScriptedPolicy",
    "SquareScript",
    "TurnProfile",
    "maze_legs",
    "maze_script",
    "measure_turn",
    "script_sequence",
    "scripted_policy",
    "wrap_deg",
]
