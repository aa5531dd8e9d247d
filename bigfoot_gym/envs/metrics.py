"""Evaluation metrics of policies on the environments (paper units where they are reported)."""

from __future__ import annotations

import math
from collections.abc import Callable

import gymnasium as gym
import numpy as np

from bigfoot_gym.actuation.paper import SLOPE_STEP_DEG

#: Slowest mean uphill speed (mm/s) at which a ladder rung counts as walking uphill.
MIN_UPHILL_SPEED_MM_S = 1.0


def uphill_max_slope(
    policy: Callable[[np.ndarray], np.ndarray],
    *,
    env_kwargs=None,
    step_deg: float = SLOPE_STEP_DEG,
    max_deg: float = 30.0,
    steps: int = 40,
    seed: int = 0,
    min_speed_mm_s: float = MIN_UPHILL_SPEED_MM_S,
) -> float | None:
    """Steepest slope (deg) on which ``policy`` keeps walking uphill, on the paper's ladder.

    From 0°, in ``step_deg`` steps: one episode of ``steps`` pulses (two pulses a stride) on
    `BigFoot-Uphill-v0` with the slope fixed; the rung counts if the episode did not
    terminate and the robot climbed at a mean uphill speed of at least ``min_speed_mm_s``
    (distance / simulated time; the default 1 mm/s, a few per cent of a walking gait, so that a
    pulse that only creeps does not count as walking). The ladder stops at the first rung that
    fails; None if the first one does.
    """
    if not (math.isfinite(min_speed_mm_s) and min_speed_mm_s >= 0.0):
        raise ValueError(f"min_speed_mm_s = {min_speed_mm_s!r} must be >= 0")
    env = gym.make("BigFoot-Uphill-v0", **(env_kwargs or {}))
    best = None
    k = 0
    while k * step_deg <= max_deg + 1e-9:
        slope = k * step_deg
        obs, info = env.reset(seed=seed, options={"slope": slope})
        ok = True
        for _ in range(steps):
            obs, _, term, trunc, info = env.step(policy(obs))
            if term:
                ok = False
                break
            if trunc:
                break
        speed = 1e3 * info["distance"] / info["time"] if info["time"] > 0.0 else 0.0
        if not ok or info["distance"] <= 0.0 or speed < min_speed_mm_s:
            break
        best = slope
        k += 1
    env.close()
    return best


def constant_policy(action) -> Callable[[np.ndarray], np.ndarray]:
    """A policy that always returns ``action`` (the paper's fixed schemes)."""
    a = np.asarray(action, dtype=np.float32)
    return lambda obs: a


__all__ = ["constant_policy", "uphill_max_slope"]
