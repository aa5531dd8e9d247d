"""Task environments over `BigFootEnv`: flat-ground speed and uphill walking."""

from __future__ import annotations

import math

from bigfoot_gym.envs._doc import with_base_sections
from bigfoot_gym.envs.base import DEG, BigFootEnv


class _ProgressTask(BigFootEnv):
    """Reward terms shared by the straight-walking tasks (all lengths in mm)."""

    def __init__(
        self,
        *,
        forward_weight: float = 1.0,
        lateral_weight: float = 0.1,
        effort_weight: float = 0.0,
        **kwargs,
    ):
        """See the task docstrings; remaining arguments go to `BigFootEnv`."""
        for name, v in (
            ("forward_weight", forward_weight),
            ("lateral_weight", lateral_weight),
            ("effort_weight", effort_weight),
        ):
            if not (isinstance(v, (int, float)) and math.isfinite(v) and v >= 0.0):
                raise ValueError(f"{name} = {v!r} must be a finite number >= 0")
        self.forward_weight = float(forward_weight)
        self.lateral_weight = float(lateral_weight)
        self.effort_weight = float(effort_weight)
        super().__init__(**kwargs)

    def _task_reward(self, dx, dy, dt, pulse):
        return {
            "forward": self.forward_weight * 1e3 * dx,
            "lateral": -self.lateral_weight * 1e3 * abs(dy),
            "effort": -self.effort_weight * pulse["P_m"] * 1e3 * pulse["pulse_length"],
        }


@with_base_sections
class SpeedEnv(_ProgressTask):
    """BigFoot-Speed: walk forward as fast as possible on flat ground.

    ## Description
    See `BigFootEnv` for the robot, the actions, the triggers and the observation (11 entries;
    this task adds none). Episodes last `episode_time` simulated seconds (10 s), so the summed
    forward reward is the distance walked, i.e. the mean speed times the episode time.

    ## Rewards
    - `reward_forward = forward_weight · Δx` (mm, forward progress of the shaft centre);
    - `reward_lateral = −lateral_weight · |Δy|` (mm);
    - `reward_effort = −effort_weight · P_m · P_L` (the pulse area in ms);
    - `reward_fall = −fall_penalty` on a fall, lift-off or numerical failure.
    Metric: mean speed in mm/s (`info["speed"]` × 1000).

    ## Arguments
    `forward_weight` (1.0), `lateral_weight` (0.1), `effort_weight` (0.0), and those of
    `BigFootEnv`. The slope is 0.

    ## Version History
    - v0: first release.
    """

    def __init__(self, **kwargs):
        """Build the task; keyword arguments as in the class docstring."""
        kwargs.setdefault("slope_range_deg", (0.0, 0.0))
        super().__init__(**kwargs)


@with_base_sections
class UphillEnv(_ProgressTask):
    """BigFoot-Uphill: walk up a slope drawn per episode.

    ## Description
    See `BigFootEnv`. The slope is drawn uniformly from `slope_range_deg` (default 0–6°) at
    every reset; `reset(options={"slope": deg})` fixes it. The observation's entry 9 is the
    slope. With `curriculum=True` the draw starts at the range's lower end and its upper end
    rises by `curriculum_step_deg` after every episode that ends without termination having
    climbed at least `curriculum_progress` (m).

    ## Rewards
    - `reward_forward = forward_weight · Δx` (mm up the slope);
    - `reward_lateral = −lateral_weight · |Δy|` (mm);
    - `reward_effort = −effort_weight · P_m · P_L` (ms);
    - `reward_fall = −fall_penalty` on a fall, lift-off or numerical failure.
    Evaluation metric: `bigfoot_gym.envs.metrics.uphill_max_slope` (the steepest slope on which
    a policy keeps walking uphill for a set number of strides, in 0.5° steps).

    ## Episode End
    As `BigFootEnv`, and "backward" when the robot has slid back more than
    `backward_tolerance` (m) from the furthest point it reached.

    ## Arguments
    `slope_range_deg` ((0, 6)), `backward_tolerance` (5e-3 m), `curriculum` (False),
    `curriculum_step_deg` (0.5), `curriculum_progress` (0.02 m), the reward weights, and those
    of `BigFootEnv`.

    ## Version History
    - v0: first release.
    """

    def __init__(
        self,
        backward_tolerance: float = 5e-3,
        curriculum: bool = False,
        curriculum_step_deg: float = 0.5,
        curriculum_progress: float = 0.02,
        **kwargs,
    ):
        """Build the task; keyword arguments as in the class docstring."""
        if not (
            isinstance(backward_tolerance, (int, float))
            and math.isfinite(backward_tolerance)
            and backward_tolerance > 0.0
        ):
            raise ValueError(f"backward_tolerance = {backward_tolerance!r} m must be > 0")
        for name, v in (
            ("curriculum_step_deg", curriculum_step_deg),
            ("curriculum_progress", curriculum_progress),
        ):
            if not (isinstance(v, (int, float)) and math.isfinite(v) and v > 0.0):
                raise ValueError(f"{name} = {v!r} must be a positive number")
        self.backward_tolerance = float(backward_tolerance)
        self.curriculum = bool(curriculum)
        self.curriculum_step = float(curriculum_step_deg) * DEG
        self.curriculum_progress = float(curriculum_progress)
        kwargs.setdefault("slope_range_deg", (0.0, 6.0))
        super().__init__(**kwargs)
        self.curriculum_max = self.slope_range[0]
        self._episode_ok = False

    def reset(self, *, seed=None, options=None):
        """Start an episode; with the curriculum, the slope is drawn up to its current top."""
        if self.curriculum and self._episode_ok:
            self.curriculum_max = min(
                self.slope_range[1], self.curriculum_max + self.curriculum_step
            )
        self._episode_ok = False
        if self.curriculum and not (options and "slope" in options):
            full = self.slope_range
            self.slope_range = (full[0], self.curriculum_max)
            try:
                return super().reset(seed=seed, options=options)
            finally:
                self.slope_range = full
        return super().reset(seed=seed, options=options)

    def step(self, action):
        """As `BigFootEnv.step`; also tracks curriculum progress."""
        obs, r, term, trunc, info = super().step(action)
        if trunc and not term and info["distance"] >= self.curriculum_progress:
            self._episode_ok = True
        return obs, r, term, trunc, info

    def _task_reset(self, options):
        self._x_max = 0.0

    def _task_termination(self):
        x = self._stepper.x
        self._x_max = max(self._x_max, x)
        if x < self._x_max - self.backward_tolerance:
            return "backward"
        return None


__all__ = ["SpeedEnv", "UphillEnv", "DEG"]
