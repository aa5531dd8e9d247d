"""The base Gymnasium environment: one step is one magnetic pulse.

Task environments subclass `BigFootEnv` and override `_task_reset`, `_task_obs` and
`_task_reward` (see `speed.py`, `uphill.py`). The physics is the numba core through
`bigfoot_gym.sim.stepper.Stepper`; this shell holds the state and the RNG.
"""

from __future__ import annotations

import math
from dataclasses import replace

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from bigfoot_gym.model.params import BigFootParams
from bigfoot_gym.sim import core
from bigfoot_gym.sim.stepper import TERMINAL_EVENTS, Stepper, lost_status

DEG = math.pi / 180.0
#: Default physical ranges of the action components (SI: rad, rad, -, s).
DEFAULT_ACTION_RANGES = {
    "phi_m": (0.0, 90.0 * DEG),
    "psi_m": (-90.0 * DEG, 90.0 * DEG),
    "P_m": (0.0, 4.0),
    "pulse_length": (1e-3, 0.3),
}
ACTION_NAMES = ("phi_m", "psi_m", "P_m", "pulse_length")
#: Observation bounds: angles (rad) and rates (rad/s).
ANGLE_BOUND = math.pi
RATE_BOUND = 200.0


class BigFootEnv(gym.Env):
    """Big Foot under one magnetic pulse per step (base class; see the task environments).

    ## Description
    The millimetre-scale biped rocks onto one foot and then the other; a uniform magnetic field
    pulse on its shaft magnets drives the rocking and the yaw that make it walk. Each step
    applies one square pulse (φ_m, ψ_m, P_m, P_L), mirrored by the current stance as in the
    paper: standing on leg A the field is (P_m, +φ_m, +ψ_m + ψ_d), on leg B
    (P_m, −φ_m, −ψ_m + ψ_d). A constant action therefore replays the paper's schemes.

    ## Action Space
    `Box(-1, 1, (4,), float32)`, mapped affinely to the physical ranges `action_ranges`
    (defaults below); values outside [-1, 1] are clipped; NaN or inf raise `ValueError`.
    `action_to_pulse` and `pulse_to_action` convert both ways.

    | index | name | default range | unit |
    |---|---|---|---|
    | 0 | φ_m, field elevation | 0 – 90 | deg |
    | 1 | ψ_m, field azimuth relative to the stance | −90 – 90 | deg |
    | 2 | P_m, pulse height | 0 – 4 | – |
    | 3 | P_L, pulse length | 1 – 300 | ms |

    ## Triggers (`trigger`)
    - `"heel_strike"`: the pulse starts at the step's start (a stance switch); the step ends at
      the next stance switch, or `step_timeout` seconds after the pulse began if none comes.
    - `"period"`: the pulse, then `t_off` seconds off; no sensing. Its direction alternates
      (A, B, A, ...) like the paper's constant pulse wave; the observation carries which half
      comes next.
    `info["step_duration"]` is the simulated time of the step (s), for discounting by time.

    ## Observation Space
    float32, the Poincaré-section state mirrored into the stance frame (the stance leg first,
    roll and yaw multiplied by s = +1 on A, −1 on B), then task entries:

    | index | observation | unit | bound |
    |---|---|---|---|
    | 0 | θ of the stance leg | rad | ±π |
    | 1 | θ of the swing leg | rad | ±π |
    | 2 | s·φ (roll) | rad | ±π |
    | 3 | s·ψ (yaw) | rad | ±π |
    | 4 – 7 | the four rates | rad/s | ±200 |
    | 8 | s (stance: +1 A, −1 B; 0 in double support) | – | ±1 |
    | 9 | slope β | rad | ±π/2 |
    | 10 | pulse phase: next pulse side in period mode (+1/−1), 0 in heel-strike mode | – | ±1 |
    Values outside the bounds are clipped and `info["obs_clipped"]` is True.

    ## Rewards
    A dict of named terms times named weights; every `info["reward_<term>"]` sums to the
    reward. Task environments define them (see their docstrings). Common terms:
    `reward_fall = −fall_penalty` on a fall, lift-off or numerical failure.

    ## Starting State
    Upright at rest in double support, with uniform noise of half-width `reset_noise_scale`
    (rad, rad/s) on the leg angles and rates. `domain_randomization` (dict: field name ->
    (low, high) relative factors) rescales model parameters at every reset from `np_random`.

    ## Episode End
    Termination (`info["termination"]`): "fell", "lifted", "failed" (numerical),
    "stalled" (`max_timeouts` consecutive steps without a stance switch), plus task reasons.
    Truncation: after `episode_time` simulated seconds (so that summed progress measures
    speed), or `max_episode_steps` of the registration.

    ## Arguments
    `params` (BigFootParams), `trigger`, `t_off` (s), `step_timeout` (s), `slope_range_deg`,
    `action_ranges`, `fall_penalty`, `max_timeouts`, `reset_noise_scale`,
    `domain_randomization`, `solver_opts` (dict for the integrator), `episode_time` (s),
    `render_mode` (None or "rgb_array": a top-down frame of the trail, the path or maze and the
    robot, with a front-view inset of its roll; one frame per step for now).

    ## Version History
    - v0: first release.
    """

    metadata = {"render_modes": ["rgb_array"], "render_fps": 30}
    #: Path tasks add a fifth action component, the steering angle ψ_d (see `PathEnv`).
    STEERING = False

    def __init__(
        self,
        params: BigFootParams | None = None,
        trigger: str = "heel_strike",
        t_off: float = 0.06,
        step_timeout: float = 0.5,
        slope_range_deg: tuple[float, float] = (0.0, 0.0),
        action_ranges: dict | None = None,
        fall_penalty: float = 100.0,
        max_timeouts: int = 3,
        reset_noise_scale: float = 0.0,
        domain_randomization: dict | None = None,
        solver_opts: dict | None = None,
        episode_time: float | None = 10.0,
        render_mode: str | None = None,
    ):
        """Build the environment; see the class docstring for the arguments."""
        if params is None:
            params = BigFootParams()
        if not isinstance(params, BigFootParams):
            raise ValueError("params must be a BigFootParams")
        if trigger not in ("heel_strike", "period"):
            raise ValueError(f"trigger = {trigger!r} must be 'heel_strike' or 'period'")
        for name, v, lo in (
            ("t_off", t_off, 0.0),
            ("step_timeout", step_timeout, 1e-3),
            ("fall_penalty", fall_penalty, 0.0),
            ("reset_noise_scale", reset_noise_scale, 0.0),
        ):
            if not (isinstance(v, (int, float)) and math.isfinite(v) and v >= lo):
                raise ValueError(f"{name} = {v!r} must be a finite number >= {lo}")
        if episode_time is not None and not (
            isinstance(episode_time, (int, float))
            and math.isfinite(episode_time)
            and episode_time > 0.0
        ):
            raise ValueError(f"episode_time = {episode_time!r} s must be positive or None")
        if not (isinstance(max_timeouts, int) and max_timeouts >= 1):
            raise ValueError(f"max_timeouts = {max_timeouts!r} must be an integer >= 1")
        lo, hi = (float(v) for v in slope_range_deg)
        if not (math.isfinite(lo) and math.isfinite(hi) and -30.0 <= lo <= hi <= 30.0):
            raise ValueError(f"slope_range_deg = {slope_range_deg!r} must be within [-30, 30]")
        ranges = dict(DEFAULT_ACTION_RANGES)
        for k, v in (action_ranges or {}).items():
            if k not in ranges:
                raise ValueError(f"action_ranges: unknown component {k!r}")
            a, b = (float(x) for x in v)
            if not (math.isfinite(a) and math.isfinite(b) and a < b):
                raise ValueError(f"action_ranges[{k!r}] = {v!r} must be finite with low < high")
            ranges[k] = (a, b)
        if ranges["P_m"][0] < 0.0 or ranges["pulse_length"][0] <= 0.0:
            raise ValueError("action_ranges: P_m must be >= 0 and pulse_length > 0")
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ValueError(f"render_mode = {render_mode!r} is not supported")
        for k in domain_randomization or {}:
            if k not in BigFootParams.__dataclass_fields__:
                raise ValueError(f"domain_randomization: unknown parameter {k!r}")
        self.params = params
        self.trigger = trigger
        self.t_off = float(t_off)
        self.step_timeout = float(step_timeout)
        self.slope_range = (lo * DEG, hi * DEG)
        self.action_ranges = ranges
        self.fall_penalty = float(fall_penalty)
        self.max_timeouts = max_timeouts
        self.reset_noise_scale = float(reset_noise_scale)
        self.domain_randomization = dict(domain_randomization or {})
        self.solver_opts = dict(solver_opts or {})
        self.episode_time = None if episode_time is None else float(episode_time)
        self.render_mode = render_mode
        self._n_action = 5 if self.STEERING else 4
        self.action_space = spaces.Box(-1.0, 1.0, shape=(self._n_action,), dtype=np.float32)
        lo_b, hi_b = self._obs_bounds()
        self.observation_space = spaces.Box(lo_b, hi_b, dtype=np.float32)
        self._obs_lo = [float(v) for v in lo_b]
        self._obs_hi = [float(v) for v in hi_b]
        self._stepper: Stepper | None = None
        self.slope = 0.0
        self.psi_d = 0.0

    # ------------------------------------------------------------------ spaces and helpers
    def _obs_bounds(self):
        lo = [-ANGLE_BOUND] * 4 + [-RATE_BOUND] * 4 + [-1.0, -math.pi / 2, -1.0]
        hi = [ANGLE_BOUND] * 4 + [RATE_BOUND] * 4 + [1.0, math.pi / 2, 1.0]
        tlo, thi = self._task_obs_bounds()
        return (np.array(lo + tlo, dtype=np.float32), np.array(hi + thi, dtype=np.float32))

    def action_to_pulse(self, action) -> dict:
        """Physical pulse (SI) of an action in [-1, 1]^4 (clipped)."""
        out = {}
        for i, k in enumerate(ACTION_NAMES):
            v = float(action[i])
            v = -1.0 if v < -1.0 else (1.0 if v > 1.0 else v)
            lo, hi = self.action_ranges[k]
            out[k] = lo + 0.5 * (v + 1.0) * (hi - lo)
        return out

    def pulse_to_action(
        self, phi_m: float, psi_m: float, P_m: float, pulse_length: float
    ) -> np.ndarray:
        """Action in [-1, 1]^4 of a physical pulse (SI); out-of-range values are clipped."""
        vals = (phi_m, psi_m, P_m, pulse_length)
        a = np.empty(4, dtype=np.float32)
        for i, (k, v) in enumerate(zip(ACTION_NAMES, vals, strict=True)):
            lo, hi = self.action_ranges[k]
            a[i] = np.clip(2.0 * (v - lo) / (hi - lo) - 1.0, -1.0, 1.0)
        return a

    @property
    def stance(self) -> float:
        """+1 standing on A, −1 on B, 0 in double support."""
        m = self._stepper.mode
        return 1.0 if m in (core.MODE_A, core.MODE_C) else (-1.0 if m in (1, 3) else 0.0)

    def _obs(self):
        st = self._stepper
        y = st.y
        s = self.stance
        if s >= 0.0:
            th_st, th_sw, d_st, d_sw = y[0], y[1], y[4], y[5]
        else:
            th_st, th_sw, d_st, d_sw = y[1], y[0], y[5], y[4]
        m = -1.0 if s < 0.0 else 1.0
        phase = 0.0 if self.trigger == "heel_strike" else self._next_side
        vals = [
            th_st,
            th_sw,
            m * y[2],
            m * y[3],
            d_st,
            d_sw,
            m * y[6],
            m * y[7],
            s,
            self.slope,
            phase,
        ]
        vals += list(self._task_obs())
        # clip into the documented bounds (plain Python on a dozen floats: no numpy overhead)
        clipped = False
        for i, v in enumerate(vals):
            lo, hi = self._obs_lo[i], self._obs_hi[i]
            if not lo <= v <= hi:  # also catches NaN
                clipped = True
                vals[i] = 0.0 if v != v else (lo if v < lo else hi)
        return np.array(vals, dtype=np.float32), clipped

    # ------------------------------------------------------------------ gym API
    def reset(self, *, seed=None, options=None):
        """Start an episode (``options``: "slope" in degrees fixes the slope)."""
        super().reset(seed=seed)
        options = dict(options or {})
        p = self.params
        if self.domain_randomization:
            changes = {}
            for k, (a, b) in self.domain_randomization.items():
                changes[k] = getattr(p, k) * float(self.np_random.uniform(a, b))
            p = replace(p, **changes)
        if "slope" in options:
            sl = float(options["slope"])
            if not (math.isfinite(sl) and abs(sl) <= 30.0):
                raise ValueError(f"options['slope'] = {sl!r} deg must be within [-30, 30]")
            self.slope = sl * DEG
        else:
            self.slope = float(self.np_random.uniform(*self.slope_range))
        self._stepper = Stepper(p, self.slope, **self.solver_opts)
        init = np.zeros(8)
        if self.reset_noise_scale > 0.0:
            n = self.np_random.uniform(-self.reset_noise_scale, self.reset_noise_scale, 4)
            init[[0, 1, 4, 5]] = n
        self._stepper.reset(init)
        self._next_side = 1.0
        self._timeouts = 0
        self._steps = 0
        self._x0 = 0.0
        self.psi_d = 0.0
        self._trail = [(0.0, 0.0)]
        self._task_reset(options)
        obs, _ = self._obs()
        return obs, self._info({}, "", 0.0, None)

    def step(self, action):
        """Apply one pulse and integrate to the end of the step."""
        a = np.asarray(action, dtype=float).reshape(-1)
        if a.shape != (self._n_action,):
            raise ValueError(f"action must have {self._n_action} components, got shape {a.shape}")
        if not np.all(np.isfinite(a)):
            raise ValueError(f"action contains NaN or inf: {a.tolist()}")
        if self._stepper is None:
            raise RuntimeError("call reset() before step()")
        pulse = self.action_to_pulse(a)
        if self.STEERING:
            v = min(1.0, max(-1.0, float(a[4])))
            self.psi_d = math.pi * v
        st = self._stepper
        x_before, y_before, t0 = st.x, st.lateral, st.t
        if self.trigger == "heel_strike":
            side = self.stance if self.stance != 0.0 else self._next_side
        else:
            side = self._next_side
        self._next_side = -side
        fm, pm = side * pulse["phi_m"], side * pulse["psi_m"] + self.psi_d
        t_on_end = t0 + pulse["pulse_length"]
        if self.trigger == "heel_strike":
            t_end = t0 + max(self.step_timeout, pulse["pulse_length"])
        else:
            t_end = t_on_end + self.t_off
        if self.episode_time is not None:
            t_end = min(t_end, max(self.episode_time, t0 + 1e-6))
        event, switched = "time", False
        while st.t < t_end - 1e-12:
            if st.t < t_on_end - 1e-12:
                ev = st.advance(min(t_on_end, t_end), pulse["P_m"], fm, pm)
            else:
                ev = st.advance(t_end)
            if ev in TERMINAL_EVENTS:
                event = ev
                break
            if ev == "impact" and self.trigger == "heel_strike":
                event, switched = ev, True
                break
            if ev == "impact":
                switched = True
        self._steps += 1
        termination = None
        if event in TERMINAL_EVENTS:
            termination = lost_status(event)
        if self.trigger == "heel_strike":
            self._timeouts = 0 if switched else self._timeouts + 1
            if termination is None and self._timeouts >= self.max_timeouts:
                termination = "stalled"
        dt = st.t - t0
        dx, dy = st.x - x_before, st.lateral - y_before
        self._trail.append((st.x, st.lateral))
        terms = self._task_reward(dx, dy, dt, pulse)
        if termination is None:
            termination = self._task_termination()
        if termination in ("fell", "lifted", "failed"):
            terms["fall"] = -self.fall_penalty
        reward = float(sum(terms.values()))
        obs, clipped = self._obs()
        info = self._info(terms, event, dt, termination)
        info["obs_clipped"] = clipped
        info["pulse"] = {
            "P_m": pulse["P_m"],
            "phi_m": fm,
            "psi_m": pm,
            "pulse_length": pulse["pulse_length"],
            "psi_d": self.psi_d,
        }
        truncated = (
            termination is None
            and self.episode_time is not None
            and st.t >= self.episode_time - 1e-12
        )
        return obs, reward, termination is not None, truncated, info

    def _info(self, terms, event, dt, termination):
        st = self._stepper
        info = {
            "x": st.x,
            "y": st.lateral,
            "heading": st.heading,
            "distance": st.x - self._x0,
            "speed": (st.x - self._x0) / st.t if st.t > 0 else 0.0,
            "step_duration": dt,
            "time": st.t,
            "event": event,
            "termination": termination,
            "slope": self.slope,
        }
        for k, v in terms.items():
            info[f"reward_{k}"] = float(v)
        return info

    def render(self):
        """An RGB frame (H, W, 3) uint8 of the walk so far (``render_mode="rgb_array"``)."""
        if self.render_mode != "rgb_array" or self._stepper is None:
            return None
        from bigfoot_gym.render.topdown import draw_frame

        path, walls = self._render_geometry()
        st = self._stepper
        title = (
            f"{type(self).__name__}  t = {st.t:.2f} s  x = {1e3 * st.x:.1f} mm  "
            f"slope {math.degrees(self.slope):.1f}°"
        )
        return draw_frame(
            np.array(self._trail),
            st.state,
            path=path,
            walls=walls,
            title=title,
            half_spacing=self.params.L,
        )

    # ------------------------------------------------------------------ task hooks
    def _render_geometry(self):
        """(path (n, 2) or None, walls [(x0, y0, x1, y1)] or None) to draw, in m."""
        return None, None

    def _task_obs_bounds(self):
        return [], []

    def _task_obs(self):
        return []

    def _task_reset(self, options: dict) -> None:
        pass

    def _task_reward(self, dx: float, dy: float, dt: float, pulse: dict) -> dict:
        return {}

    def _task_termination(self) -> str | None:
        return None
