"""Task environments over `BigFootEnv`: flat-ground speed and uphill walking."""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from bigfoot_gym.envs import _kernels as kernels
from bigfoot_gym.envs._doc import with_base_sections
from bigfoot_gym.envs.base import DEG, BigFootEnv


@njit(cache=True)
def _progress_terms(out, forward_weight, lateral_weight, effort_weight, terms):
    """Rows of ``terms``: w_f · Δx, −w_l · |Δy| (mm) and −w_e · P_m · P_L (ms) of each step."""
    for i in range(out.shape[0]):
        terms[0, i] = forward_weight * 1e3 * out[i, kernels.OUT_DX]
        terms[1, i] = -lateral_weight * 1e3 * abs(out[i, kernels.OUT_DY])
        pm, pl = out[i, kernels.OUT_P_M], out[i, kernels.OUT_PULSE_LENGTH]
        terms[2, i] = -effort_weight * pm * 1e3 * pl


@njit(cache=True)
def _backward(out, x_max, tolerance, backward, code):
    """Furthest x reached (updated where the physics ended nothing) and the backward code."""
    for i in range(out.shape[0]):
        x = out[i, kernels.OUT_X]
        if out[i, kernels.OUT_TERM] == kernels.TERM_NONE and x > x_max[i]:
            x_max[i] = x
        code[i] = backward if x < x_max[i] - tolerance else 0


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

    def _progress_terms(self, m):
        """(3, n): the forward, lateral and effort terms of straight walking (see Rewards)."""
        terms = np.empty((3, len(m.out)))
        _progress_terms(m.out, self.forward_weight, self.lateral_weight, self.effort_weight, terms)
        return terms

    def _task_reward(self, ts, m):
        forward, lateral, effort = self._progress_terms(m)
        return {"forward": forward, "lateral": lateral, "effort": effort}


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

    TASK_KIND = "speed"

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

    TASK_KIND = "uphill"
    TASK_TERMINATIONS = ("backward",)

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
        self._backward_code = self.terminations.index("backward")

    @property
    def curriculum_max(self) -> float:
        """Current top of the curriculum's slope range (rad)."""
        return float(self._ts["curriculum_max"][0])

    @curriculum_max.setter
    def curriculum_max(self, value: float) -> None:
        self._ts["curriculum_max"][0] = value

    def _task_state(self, n):
        return {
            "x_max": np.zeros(n),
            "curriculum_max": np.full(n, self.slope_range[0]),
            "episode_ok": np.zeros(n, dtype=bool),
        }

    def _task_pre_reset(self, ts, i, options):
        if self.curriculum and ts["episode_ok"][i]:
            ts["curriculum_max"][i] = min(
                self.slope_range[1], ts["curriculum_max"][i] + self.curriculum_step
            )
        ts["episode_ok"][i] = False

    def _slope_range_of(self, ts, i):
        if self.curriculum:
            return (self.slope_range[0], float(ts["curriculum_max"][i]))
        return self.slope_range

    def _task_reset(self, ts, options):
        ts["x_max"][:] = 0.0

    def _task_termination(self, ts, m):
        code = np.empty(len(m.out), dtype=np.int64)
        _backward(m.out, ts["x_max"], self.backward_tolerance, self._backward_code, code)
        return code

    def _task_after_step(self, ts, m, code, trunc):
        if not self.curriculum:
            return
        # an episode that ran its time without termination and climbed far enough
        ok = trunc & (code == 0) & (m.x >= self.curriculum_progress)
        ts["episode_ok"] = ts["episode_ok"] | ok


__all__ = ["SpeedEnv", "UphillEnv", "DEG"]
