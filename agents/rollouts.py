"""Rollouts of a policy on a task, and the task metrics in the paper's units.

One evaluator serves baselines (`bigfoot_agents.baselines`) and trained PPO agents
(`bigfoot_agents.ppo`): any object with SB3's ``predict(obs, state, episode_start,
deterministic)`` and an ``env_kwargs`` attribute. Metrics, in the paper's units (the library
works in SI):

- Speed: ``speed_mm_s``, the mean over the episodes of distance / episode time (10 s); an
  episode that ends early (a fall) counts the distance it reached. Also ``mean_distance_mm``.
- Uphill: ``max_slope_deg``, the steepest rung of the 0.5° slope ladder walked uphill
  (`bigfoot_gym.envs.metrics.uphill_max_slope`: 40 pulses a rung from rest, up to
  ``ladder_max_deg``, stopping at the first rung that fails); null when even 0° fails. Also
  ``top_rung_speed_mm_s``, the climbing speed over that rung's 40 pulses (a creep of a
  fraction of a millimetre passes a rung), and ``speed_mm_s`` on the episodes' random slopes
  (0–6°).
- Square, Circle, Figure8: ``completion`` (0–1 of the path length, mean over the episodes),
  ``mean_cross_track_mm`` (mean over the episodes), ``max_cross_track_mm`` (the largest).
- Maze: ``success_rate`` (fraction of the episodes that reach an exit) and ``progress`` (the
  fraction of the start's distance to the exit covered, 1 on success).

Every result also holds the episodes, seed, policy (with its description), mean and standard
deviation of the return, mean episode length (steps), the terminations and the wall time.
Episodes reset with seeds ``seed, seed + 1, ...``; the environments' default starting state has
no noise, so a deterministic policy gives the same episode every time unless ``env_kwargs`` add
reset noise or random slopes (Uphill draws its slope from the seed).
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from bigfoot_agents.envs import task_kind
from bigfoot_agents.policies import describe
from bigfoot_gym.actuation.paper import SLOPE_STEP_DEG

#: Metric name of each task kind.
METRIC_NAMES = {
    "speed": "speed_mm_s",
    "uphill": "max_slope_deg",
    "path": "completion",
    "maze": "success_rate",
}
#: The slope ladder of the Uphill metric (the paper's protocol: 0.5° rungs).
LADDER_STEP_DEG = SLOPE_STEP_DEG
LADDER_PULSES = 40
LADDER_MAX_DEG = 30.0


@dataclass
class Episode:
    """One evaluated episode."""

    ret: float
    length: int
    info: dict
    first_info: dict
    trail: list = field(default_factory=list)


def run_episode(policy, env, seed: int | None, options: dict | None = None) -> Episode:
    """Roll out one episode of ``policy`` in ``env`` (deterministic actions)."""
    obs, info = env.reset(seed=seed, options=options)
    first = dict(info)
    trail = [(info["x"], info["y"])]
    state, start = None, np.ones(1, dtype=bool)
    total, n = 0.0, 0
    while True:
        action, state = policy.predict(obs, state=state, episode_start=start, deterministic=True)
        start = np.zeros(1, dtype=bool)
        obs, r, term, trunc, info = env.step(action)
        total += float(r)
        n += 1
        trail.append((info["x"], info["y"]))
        if term or trunc:
            return Episode(total, n, dict(info), first, trail)


def ladder_rung(policy, slope_deg: float, seed: int, env_kwargs: dict | None = None) -> dict:
    """One rung of the slope ladder: ``LADDER_PULSES`` pulses from rest on a fixed slope.

    ``env_kwargs`` are added to the policy's environment arguments.

    Returns:
        pulses (survived without termination), termination (or None), distance_mm, time_s.
    """
    env = policy.make_env(**(env_kwargs or {}))
    obs, info = env.reset(seed=seed, options={"slope": slope_deg})
    n, term = 0, False
    for _ in range(LADDER_PULSES):
        obs, _, term, trunc, info = env.step(policy(obs))
        if term:
            break
        n += 1
        if trunc:
            break
    env.close()
    return {
        "pulses": n,
        "termination": info["termination"] if term else None,
        "distance_mm": 1e3 * info["distance"],
        "time_s": info["time"],
    }


def _maze_progress(e: Episode) -> float:
    """Fraction of the start's distance to the exit covered (1 on success)."""
    if e.info["success"]:
        return 1.0
    d0, d1 = e.first_info["exit_distance_mm"], e.info["exit_distance_mm"]
    if not (math.isfinite(d0) and math.isfinite(d1) and d0 > 0.0):
        return 0.0
    return max(0.0, 1.0 - d1 / d0)


def _finite(v):
    if v is None:
        return None
    v = float(v)
    return v if math.isfinite(v) else None


def evaluate(
    policy,
    env_id: str,
    *,
    episodes: int = 1,
    seed: int = 0,
    max_steps: int | None = None,
    ladder_max_deg: float = LADDER_MAX_DEG,
    keep_trails: bool = False,
    env_kwargs: dict | None = None,
    ladders: int = 1,
) -> dict:
    """Evaluate ``policy`` on ``env_id``; returns the result dict (JSON-able, no NaN).

    Args:
        policy: a baseline or a `PPOPolicy` (or anything with ``predict`` and ``env_kwargs``).
        env_id: registered environment id.
        episodes: number of episodes (>= 1), reset with seeds seed, seed + 1, ...
        seed: first reset seed (>= 0).
        max_steps: cap on the steps of an episode (the registration's limit otherwise).
        ladder_max_deg: top of the Uphill slope ladder (deg).
        keep_trails: add each episode's (x, y) trail (mm) under ``"trails"``.
        env_kwargs: environment arguments added to the policy's (SI units), e.g. reset noise
            or domain randomization for a robustness test; recorded under ``"env_kwargs"``.
        ladders: Uphill: slope ladders, reset with seeds seed, seed + 1, ...; with more than
            one, ``max_slope_deg`` is their mean (a ladder that fails at 0° counts as 0°),
            ``ladder["max_slopes_deg"]`` lists each and ``top_rung_speed_mm_s`` is the first
            ladder's.
    """
    if env_kwargs is not None and not isinstance(env_kwargs, dict):
        raise ValueError(f"env_kwargs must be a dict, not {type(env_kwargs).__name__}")
    env_kwargs = dict(env_kwargs or {})
    if not (isinstance(episodes, int) and episodes >= 1):
        raise ValueError(f"episodes = {episodes!r} must be an integer >= 1")
    if not (isinstance(ladders, int) and ladders >= 1):
        raise ValueError(f"ladders = {ladders!r} must be an integer >= 1")
    if not (isinstance(seed, int) and seed >= 0):
        raise ValueError(f"seed = {seed!r} must be an integer >= 0")
    if max_steps is not None and not (isinstance(max_steps, int) and max_steps >= 1):
        raise ValueError(f"max_steps = {max_steps!r} must be an integer >= 1")
    if not (math.isfinite(ladder_max_deg) and 0.0 <= ladder_max_deg <= 30.0):
        raise ValueError(f"ladder_max_deg = {ladder_max_deg!r} deg must be within [0, 30]")
    kind = task_kind(env_id)
    t0 = time.perf_counter()
    extra = dict(env_kwargs)
    if max_steps is not None:
        extra["max_episode_steps"] = max_steps
    try:
        env = policy.make_env(**extra)
    except TypeError as err:  # an unknown keyword
        raise ValueError(f"{env_id} rejects env_kwargs {env_kwargs}: {err}") from None
    eps = [run_episode(policy, env, seed + i) for i in range(episodes)]
    base = env.unwrapped
    out: dict[str, Any] = {"env": env_id, "policy": policy.name, "description": describe(policy)}
    rets = np.array([e.ret for e in eps])
    if kind == "speed":
        horizon = base.episode_time
        speeds = [1e3 * e.info["distance"] / (horizon or e.info["time"]) for e in eps]
        out["speed_mm_s"] = float(np.mean(speeds))
        out["mean_distance_mm"] = float(np.mean([1e3 * e.info["distance"] for e in eps]))
    elif kind == "uphill":
        from bigfoot_gym.envs.metrics import uphill_max_slope

        if getattr(policy, "stateful", False):
            raise ValueError(
                f"{policy.name} keeps a step count; the slope ladder needs a memoryless policy"
            )
        tops = [
            _finite(
                uphill_max_slope(
                    policy,
                    env_kwargs={**policy.env_kwargs, **env_kwargs},
                    step_deg=LADDER_STEP_DEG,
                    max_deg=ladder_max_deg,
                    steps=LADDER_PULSES,
                    seed=seed + i,
                )
            )
            for i in range(ladders)
        ]
        if ladders == 1 or all(v is None for v in tops):
            out["max_slope_deg"] = tops[0] if ladders == 1 else None
        else:  # a ladder that fails at 0° counts as 0°
            out["max_slope_deg"] = float(np.mean([v or 0.0 for v in tops]))
        out["ladder"] = {
            "step_deg": LADDER_STEP_DEG,
            "pulses_per_rung": LADDER_PULSES,
            "max_deg": ladder_max_deg,
            "ladders": ladders,
            "max_slopes_deg": tops,
        }
        # how well it climbs on its steepest rung (the ladder counts from 1 mm/s); with several
        # ladders, on the first one's (their mean need not be a rung)
        top = None
        if tops[0] is not None:
            rung = ladder_rung(policy, tops[0], seed, env_kwargs)
            top = rung["distance_mm"] / rung["time_s"] if rung["time_s"] > 0 else 0.0
        out["top_rung_speed_mm_s"] = top
        horizon = base.episode_time
        out["speed_mm_s"] = float(
            np.mean([1e3 * e.info["distance"] / (horizon or e.info["time"]) for e in eps])
        )
        out["slopes_deg"] = [math.degrees(e.info["slope"]) for e in eps]
    elif kind == "path":
        out["completion"] = float(np.mean([e.info["completion"] for e in eps]))
        out["mean_cross_track_mm"] = float(np.mean([e.info["mean_cross_track_mm"] for e in eps]))
        out["max_cross_track_mm"] = float(np.max([e.info["max_cross_track_mm"] for e in eps]))
        out["path_length_mm"] = 1e3 * base.path_length
    else:
        out["success_rate"] = float(np.mean([bool(e.info["success"]) for e in eps]))
        prog = [_maze_progress(e) for e in eps]
        out["progress"] = float(np.mean(prog))
    env.close()
    out["metric_name"] = METRIC_NAMES[kind]
    out["metric"] = out[METRIC_NAMES[kind]]
    terms: dict[str, int] = {}
    for e in eps:
        key = e.info["termination"] or "truncated"
        terms[key] = terms.get(key, 0) + 1
    out.update(
        episodes=episodes,
        seed=seed,
        max_steps=max_steps,
        env_kwargs=env_kwargs,
        mean_return=float(rets.mean()),
        std_return=float(rets.std()),
        mean_length=float(np.mean([e.length for e in eps])),
        terminations=terms,
        wall_time_s=time.perf_counter() - t0,
    )
    if keep_trails:
        out["trails"] = [[[1e3 * x, 1e3 * y] for x, y in e.trail] for e in eps]
    return out


def format_metric(result: dict) -> str:
    """The metric of a result in words and paper units."""
    name, v = result["metric_name"], result["metric"]
    if name == "speed_mm_s":
        return f"{v:.1f} mm/s"
    if name == "max_slope_deg":
        return "none (0° fails)" if v is None else f"{v:.1f}°"
    if name == "completion":
        return (
            f"{100 * v:.0f}% (cross-track mean {result['mean_cross_track_mm']:.1f} mm, "
            f"max {result['max_cross_track_mm']:.1f} mm)"
        )
    return f"{100 * v:.0f}% success (progress {100 * result['progress']:.0f}%)"


__all__ = [
    "Episode",
    "LADDER_MAX_DEG",
    "LADDER_PULSES",
    "LADDER_STEP_DEG",
    "METRIC_NAMES",
    "evaluate",
    "format_metric",
    "ladder_rung",
    "run_episode",
]
