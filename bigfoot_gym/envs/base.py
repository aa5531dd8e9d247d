"""The base Gymnasium environment: one step is one magnetic pulse.

Task environments subclass `BigFootEnv` and override its task hooks (`_task_state`,
`_task_reset`, `_task_obs`, `_task_reward`, `_task_termination`, `_task_info`; see
`tasks.py`, `paths.py`, `maze.py`). The hooks are vectorised: they work on arrays over n robots
at once, the per-robot task state living in a dict of arrays. The environment is a batch of
one; `bigfoot_gym.envs.vector` runs the very same hooks and the same physics
(`bigfoot_gym.envs._kernels.env_step`) for N robots. This shell holds
the state and the RNG.
"""

from __future__ import annotations

import functools
import logging
import math
import numbers
from collections.abc import Sequence
from dataclasses import replace

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from bigfoot_gym.actuation.paper import T_OFF
from bigfoot_gym.envs import _kernels as kernels
from bigfoot_gym.model.params import OPTION_NAMES, BigFootParams
from bigfoot_gym.sim import core
from bigfoot_gym.sim.drive import STATUS
from bigfoot_gym.sim.stepper import Stepper

#: Key of the per-robot state that holds each episode's observation-noise factor.
NOISE_SCALE = "_noise_scale"
_log = logging.getLogger(__name__)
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
#: Info entries read from the step results: (key, column of `bigfoot_gym.envs._kernels` ``out``).
INFO_COLUMNS = (
    ("x", kernels.OUT_X),
    ("y", kernels.OUT_Y),
    ("heading", kernels.OUT_HEADING),
    ("distance", kernels.OUT_X),  # from the start, at the origin
    ("speed", kernels.OUT_SPEED),
    ("step_duration", kernels.OUT_DT),
    ("time", kernels.OUT_T),
)
#: Info entries of a step (not of a reset) on its contacts, and their columns in the results.
CONTACT_COLUMNS = (
    ("min_normal_force", kernels.OUT_N_MIN),
    ("max_friction_ratio", kernels.OUT_RATIO_MAX),
    ("max_normal_impulse", kernels.OUT_IMPULSE_MAX),
    ("airtime", kernels.OUT_AIRTIME),
)


@functools.lru_cache(maxsize=1024)
def contact_states(mask: int) -> tuple[str, ...]:
    """``info["contact_states"]`` of a bitmask of visited contact states (bit k: state k)."""
    return tuple(name for k, name in enumerate(core.MODE_NAMES) if mask >> k & 1)


#: ``info["termination_reason"]`` of a fall, by what it crossed (`kernels.FALL_*`).
FALL_REASONS = {
    kernels.FALL_ROLL: "the robot tipped over a foot's outer edge or lies on its side (|φ| = π/2)",
    kernels.FALL_PITCH_A: "leg A's pitch |θ1| reached pitch_limit (the contact left its sole)",
    kernels.FALL_PITCH_B: "leg B's pitch |θ2| reached pitch_limit (the contact left its sole)",
}
#: The entries of ``info["pulse"]`` and their columns in the step results.
PULSE_COLUMNS = (
    ("P_m", kernels.OUT_P_M),
    ("phi_m", kernels.OUT_PHI_M),
    ("psi_m", kernels.OUT_PSI_M),
    ("pulse_length", kernels.OUT_PULSE_LENGTH),
    ("psi_d", kernels.OUT_PSI_D),
)


def _is_real(v) -> bool:
    """Whether v is a real number (not a bool)."""
    return isinstance(v, numbers.Real) and not isinstance(v, bool)


def _noise_sigma(obs_noise, d: int) -> np.ndarray:
    """The standard deviation (d,) of the noise on each observation entry, from ``obs_noise``.

    A number is that of entries 0–7 (the measured state); a sequence gives every entry's.
    """
    why = (
        f"obs_noise = {obs_noise!r} must be a finite number >= 0 (the standard deviation on "
        f"observation entries 0-7) or a sequence of {d} of them (one per entry)"
    )
    sigma = np.zeros(d)
    if _is_real(obs_noise):
        sigma[:8] = float(obs_noise)
    else:
        if isinstance(obs_noise, (str, bytes)) or not isinstance(obs_noise, (Sequence, np.ndarray)):
            raise ValueError(why)
        values = list(obs_noise) if not isinstance(obs_noise, np.ndarray) else obs_noise.tolist()
        if len(values) != d or not all(_is_real(v) for v in values):
            raise ValueError(why)
        sigma[:] = [float(v) for v in values]
    if not (np.all(np.isfinite(sigma)) and np.all(sigma >= 0.0)):
        raise ValueError(why)
    return sigma


class Motion:
    """The step results of n robots as column views (rows of `bigfoot_gym.envs._kernels` ``out``).

    Attributes (arrays (n,), SI): ``x``, ``y``, ``heading`` at the end of the step, ``dx``,
    ``dy``, ``dt`` its displacement and duration, ``P_m`` and ``pulse_length`` its pulse.
    After a reset, the position and heading are the initial ones and the rest is stale.
    ``alive`` (bool): the robots whose step the physics did not end.
    """

    __slots__ = ("out",)

    def __init__(self, out: np.ndarray):
        """Column views of ``out`` (n, N_OUT), made when read."""
        self.out = out

    x = property(lambda self: self.out[:, kernels.OUT_X])
    y = property(lambda self: self.out[:, kernels.OUT_Y])
    heading = property(lambda self: self.out[:, kernels.OUT_HEADING])
    dx = property(lambda self: self.out[:, kernels.OUT_DX])
    dy = property(lambda self: self.out[:, kernels.OUT_DY])
    dt = property(lambda self: self.out[:, kernels.OUT_DT])
    P_m = property(lambda self: self.out[:, kernels.OUT_P_M])
    pulse_length = property(lambda self: self.out[:, kernels.OUT_PULSE_LENGTH])
    alive = property(lambda self: self.out[:, kernels.OUT_TERM] == kernels.TERM_NONE)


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
      comes next. Steps with the same pulse length, one after the other, are the half-periods
      of one wave, timed as `ConstantPulseWave` from the first one's start (so a constant
      action replays `simulate` of that schedule from t0 = 0, bit for bit); a step with
      another pulse length starts a new wave.
    `info["step_duration"]` is the simulated time of the step (s), for discounting by time.

    ## Observation Space
    float32, the Poincaré-section state mirrored into the stance frame (the stance leg first,
    roll and yaw multiplied by s = +1 on A, −1 on B), then task entries:

    | index | observation | unit | bound |
    |---|---|---|---|
    | 0 | θ of the stance leg | rad | ±π |
    | 1 | θ of the swing leg | rad | ±π |
    | 2 | s·φ (roll) | rad | ±π |
    | 3 | s·ψ (yaw), wrapped into [−π, π) | rad | ±π |
    | 4 – 7 | the four rates | rad/s | ±200 |
    | 8 | s (stance: +1 A, −1 B; 0 in double support) | – | ±1 |
    | 9 | slope β | rad | ±π/2 |
    | 10 | pulse phase: next pulse side in period mode (+1/−1), 0 in heel-strike mode | – | ±1 |
    Values outside the bounds are clipped and `info["obs_clipped"]` is True.

    Sensing. By default the observation is the exact state at the end of the step. The
    prototype carries no sensors; the lab watches it with an overhead camera, which these
    options model (all off by default):

    | argument | default | meaning | unit |
    |---|---|---|---|
    | `camera_fps` | None | frame rate of the camera (None: no camera) | Hz |
    | `obs_delay` | 0 | delay of entries 0 – 7 (needs `camera_fps`) | frames |
    | `obs_noise` | 0 | standard deviation of Gaussian noise on the observation | the entry's |

    - `camera_fps` (a finite number > 0): the robot is seen only at the frame times
      t_k = k / `camera_fps` of the episode's simulated clock (t = 0 at the reset: frame 0).
      The observation of a step is built from the last frame at or before the step's end
      instead of the state at the step's end. Entries 0 – 3 are the angles at that frame,
      mirrored into the stance frame of entry 8 (the stance at the step's end, by which the
      next pulse is mirrored), the yaw wrapped into [−π, π). Entries 4 – 7 are then
      estimates, what a camera gives: the backward difference of the angles of that frame and
      of the frame before it, times `camera_fps` (rad/s; the yaw difference wrapped into
      [−π, π)), that is the mean rate over the last frame interval, about half a frame old.
      While no frame precedes it (at the reset, where only frame 0 exists) the rates are 0:
      the robot starts at rest (the initial rates of a `reset_noise_scale` start are not
      seen). The integration stops at every frame time to take the frame (no interpolation),
      which changes the motion only within the integrator's tolerance. Entries 8 – 10
      (stance, slope, pulse phase) and the task's entries are not camera measurements: they
      are those of the step's end, as without a camera.
    - `obs_delay` (an integer ≥ 0): entries 0 – 7 are built from the frame `obs_delay` frames
      before the last one (and the frame before that one, for the rates): what the camera
      showed `obs_delay` frames earlier, in the stance frame of entry 8. While the episode
      has no more than `obs_delay` frames before the last, they are those of frame 0 (the
      starting angles, rates 0).
    - `obs_noise`: zero-mean Gaussian noise with this standard deviation, in each entry's
      unit, is added to the observation before the clipping, at the reset and at every step.
      A number (≥ 0) applies to entries 0 – 7, the measured state; a sequence of the
      observation's length (11 plus the task's entries) gives each entry its own (0: none).
      It is drawn from the environment's `np_random` after the step (or the reset's other
      draws): one standard normal per entry with noise, in entry order. A seed therefore
      reproduces it; the draws also shift those of later resets (`reset_noise_scale`,
      `domain_randomization`, the slope) against a noiseless environment. It works with and
      without the camera.

    ## Rewards
    A dict of named terms times named weights; every `info["reward_<term>"]` sums to the
    reward. Task environments define them (see their docstrings). Common terms:
    `reward_fall = −fall_penalty` on a fall or a numerical failure.

    ## Starting State
    Upright at rest in double support, with uniform noise of half-width `reset_noise_scale`
    (rad, rad/s) on the leg angles and rates. `domain_randomization` (dict: field name ->
    (low, high) relative factors, 0 <= low <= high) rescales model parameters at every reset
    from `np_random` (e.g. `coil_cutoff_hz` of the "prototype" profile); the key "obs_noise"
    rescales the observation noise's standard deviations for the episode.

    ## Episode End
    Termination (`info["termination"]`): "fell", "failed" (numerical, or a flight that did
    not land within the solver's `max_flight`), "stalled" (`max_timeouts` consecutive steps
    without a stance switch), plus task reasons. A lift-off ends nothing: the robot flies
    (or its unloaded foot slides) and lands within the step (`bigfoot_gym.sim.free`).
    A terminating step's info also says why, in words (`info["termination_reason"]`): which
    limit a fall crossed (an outer edge or the side, leg A's or B's pitch limit), what failed
    numerically, how long the robot stalled, or the task's reason.
    Truncation: after `episode_time` simulated seconds (so that summed progress measures
    speed), or `max_episode_steps` of the registration.

    ## Contacts (`info` of every step)
    What the ground did during the step, gathered by the integrator as it goes (no extra
    right-hand side; `bigfoot_gym.sim.contacts.note_step`). N is the normal force of the ground
    on the robot and F_t its tangential part (platform frame), at the end of each accepted
    integrator step; `Trajectory.normal_force` gives the same along a `simulate` run.

    | key | meaning | unit |
    |---|---|---|
    | `min_normal_force` | smallest N in the step's single support (+inf: none) | N |
    | `max_friction_ratio` | largest ‖F_t‖ / N there (0: none) | – |
    | `stance_switches` | number of stance switches in the step (int) | – |
    | `max_normal_impulse` | largest normal impulse of one (0: none) | N·s |
    | `contact_states` | the contact states visited (tuple of names, in code order) | – |
    | `airtime` | time spent in flight during the step | s |

    ‖F_t‖ / N is the friction coefficient that rolling without slip needs. The stance
    switches are impacts and entries into double support (their impulse is that of both
    edges together). A negative normal impulse marks an impact that the plastic no-slip
    map resolves by pulling on the foot (it happens at high spin rates), which a real floor
    could not do. The contact state names are "a", "b" (inner edge of leg A, B), "c", "d"
    (curved sole of leg A, B), "ds" (double support), "flight" and "slide_a" .. "slide_d"
    (a foot sliding without load on the geometry of a..d); the states of the step's start
    and end are among them. The robot weighs m g ≈ 2.9e-3 N: N near 0 is close to lifting
    off. Touchdowns and the sticking of a sliding foot count as stance switches here (their
    impulses too). Where the step had no single support or
    no stance switch the entries hold the values above instead of nan, so that they compare
    equal (Gymnasium's determinism check) and can enter rewards. Reset infos have none of
    these keys.

    ## Arguments
    `profile` ("paper", the default: the paper's model as calibrated, with no slip and
    ideal square pulses; or "prototype": the lab's hardware, with coils of a 5 Hz cut-off and
    a lab-fixed field; `BigFootParams.profile`, `bigfoot params --profile prototype`),
    `params` (BigFootParams; instead of a profile), `trigger`, `t_off` (s), `step_timeout` (s),
    `slope_range_deg`, `action_ranges`, `fall_penalty`, `max_timeouts`, `reset_noise_scale`,
    `domain_randomization`, `solver_opts` (dict for the integrator), `episode_time` (s), the
    sensing options `camera_fps` (Hz), `obs_delay` (frames) and `obs_noise` (the
    observation's units; see Observation Space), and the rendering arguments below.

    ## Rendering
    A frame (RGB uint8, 480 × 640 × 3, lengths in mm) shows the walk from above (trail of the
    shaft centre, the path or maze, the feet and the heading), a front view of the roll φ and a
    side view of both legs' pitch θ (`bigfoot_gym.render.FrameRenderer`).

    | argument | default | meaning |
    |---|---|---|
    | `render_mode` | None | None, "rgb_array", "rgb_array_list" or "human" |
    | `render_fps` | 30 | frames per second of playback (`metadata["render_fps"]`) |
    | `render_slowdown` | 2 | playback slow-motion factor: 1 s of motion lasts this many s |

    - "rgb_array": `render()` returns the frame at the end of the last step.
    - "rgb_array_list": each step samples the motion inside it (from the integrator's own
      steps, interpolated) every 1 / (`render_fps` · `render_slowdown`) s of simulated time on a
      grid from the episode start (about 8 frames per 0.13 s heel-strike step by default), plus
      the final state when the episode ends; `render()` returns the frames since the last call
      or `reset` (which adds the initial frame) and forgets them. Played at `render_fps`, a
      clip runs `render_slowdown` × slower than the robot (a 200-step heel-strike episode, about
      27 s of motion, makes a clip of about 54 s). `bigfoot_gym.render.RecordVideo` writes clips
      (gymnasium's own `RecordVideo` keeps only the last frame of each step).
    - "human": the same frames in a matplotlib window, paced to `render_fps` (one step then
      takes its simulated duration × `render_slowdown` of wall time). Without a display or an
      interactive matplotlib backend (a headless machine) the constructor logs a warning
      (logger `bigfoot_gym.envs.base`) and the environment shows nothing: no window, no
      waiting, no sampling; `render()` returns None.
    Rendering does not change the motion, and with `render_mode=None` nothing is sampled.

    ## Version History
    - v0: first release. (Before any release: the step info reports the contacts
      (`min_normal_force`, `max_friction_ratio`, `stance_switches`, `max_normal_impulse`,
      `contact_states`); the motion is unchanged. The yaw entry is now wrapped into [−π, π); it
      used to be clipped at ±π, which hid the heading once a path had turned the robot round.
      The period trigger now times its pulses as `ConstantPulseWave` does instead of adding
      up pulse and off times step by step: its edges moved by rounding, under 1e-13 s in
      10 s, which changes only gaits whose course turns on round-off.)
    """

    metadata = {"render_modes": ["human", "rgb_array", "rgb_array_list"], "render_fps": 30}
    #: Path tasks add a fifth action component, the steering angle ψ_d (see `PathEnv`).
    STEERING = False
    #: The task's own termination reasons (codes after `bigfoot_gym.sim.kernels.TERM_NAMES`).
    TASK_TERMINATIONS: tuple[str, ...] = ()

    def __init__(
        self,
        params: BigFootParams | None = None,
        trigger: str = "heel_strike",
        t_off: float = T_OFF,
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
        render_fps: float = 30,
        render_slowdown: float = 2.0,
        camera_fps: float | None = None,
        obs_delay: int = 0,
        obs_noise: float | Sequence[float] = 0.0,
        profile: str = "paper",
    ):
        """Build the environment; see the class docstring for the arguments."""
        of_profile = BigFootParams.profile(profile)  # refuses an unknown name
        if params is None:
            params = of_profile
        elif profile != "paper":
            raise ValueError(
                f"give params or profile = {profile!r}, not both (a profile is a set of params: "
                f"BigFootParams.profile({profile!r}, ...) changes it)"
            )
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
            raise ValueError(
                f"render_mode = {render_mode!r} must be None or one of "
                f"{self.metadata['render_modes']}"
            )
        for name, v in (("render_fps", render_fps), ("render_slowdown", render_slowdown)):
            if not (
                isinstance(v, (int, float))
                and not isinstance(v, bool)
                and math.isfinite(v)
                and v > 0.0
            ):
                raise ValueError(f"{name} = {v!r} must be a positive number")
        self._no_display = None  # why "human" shows nothing on this machine, if it does not
        if render_mode == "human":
            from bigfoot_gym.render.human import check_display

            try:
                check_display()
            except ValueError as e:
                self._no_display = str(e)
                _log.warning("%s; %s shows nothing", e, type(self).__name__)
        for k, v in (domain_randomization or {}).items():
            if k not in BigFootParams.__dataclass_fields__ and k != "obs_noise":
                raise ValueError(
                    f"domain_randomization: unknown parameter {k!r} (a BigFootParams field "
                    "or 'obs_noise')"
                )
            if k in OPTION_NAMES:
                raise ValueError(f"domain_randomization: {k!r} is an option, not a number")
            try:
                a, b = (float(x) for x in v)
            except (TypeError, ValueError):
                raise ValueError(
                    f"domain_randomization[{k!r}] = {v!r} must be a pair (low, high) of factors"
                ) from None
            if not (math.isfinite(a) and math.isfinite(b) and 0.0 <= a <= b):
                raise ValueError(
                    f"domain_randomization[{k!r}] = {v!r} must be factors 0 <= low <= high, finite"
                )
        if camera_fps is not None and not (_is_real(camera_fps) and 0.0 < camera_fps < math.inf):
            raise ValueError(
                f"camera_fps = {camera_fps!r} must be None (no camera) or a finite number > 0 "
                "(frames per second)"
            )
        if not (isinstance(obs_delay, numbers.Integral) and not isinstance(obs_delay, bool)):
            raise ValueError(f"obs_delay = {obs_delay!r} must be an integer >= 0 (frames)")
        if obs_delay < 0:
            raise ValueError(f"obs_delay = {obs_delay!r} must be an integer >= 0 (frames)")
        if obs_delay > 0 and camera_fps is None:
            raise ValueError(
                f"obs_delay = {obs_delay!r} counts camera frames: it needs camera_fps "
                "(or obs_delay = 0)"
            )
        self.params = params
        self.profile = profile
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
        try:  # checked now, not at the first reset
            core.make_opts(**self.solver_opts)
        except (TypeError, ValueError) as err:  # an unknown option, or one out of range
            raise ValueError(f"solver_opts: {err}") from None
        self.episode_time = None if episode_time is None else float(episode_time)
        self.render_mode = render_mode
        self.render_slowdown = float(render_slowdown)
        if render_fps != type(self).metadata["render_fps"]:
            self.metadata = {**type(self).metadata, "render_fps": render_fps}
        # frames inside the steps: sampled only in these modes (None: nothing is recorded)
        self._frame_dt = (
            1.0 / (render_fps * self.render_slowdown)
            if render_mode == "rgb_array_list"
            or (render_mode == "human" and self._no_display is None)
            else None
        )
        self._renderer = None  # bigfoot_gym.render.FrameRenderer, made on the first frame
        self._viewer = None  # bigfoot_gym.render.HumanViewer
        self._frames: list = []  # pending samples (t, state (8,), x, y, trail length)
        self._scene = None  # the task geometry drawn, fetched again after each reset
        self._n_action = 5 if self.STEERING else 4
        self.action_space = spaces.Box(-1.0, 1.0, shape=(self._n_action,), dtype=np.float32)
        lo_b, hi_b = self._obs_bounds()
        self.observation_space = spaces.Box(lo_b, hi_b, dtype=np.float32)
        self._obs_lo = lo_b.astype(np.float64)
        self._obs_hi = hi_b.astype(np.float64)
        # sensing: the camera, its delay, the observation noise (see Observation Space)
        self.camera_fps = None if camera_fps is None else float(camera_fps)
        self.obs_delay = int(obs_delay)
        sigma = _noise_sigma(obs_noise, len(lo_b))
        self.obs_noise = obs_noise if _is_real(obs_noise) else tuple(sigma.tolist())
        #: per observation entry: the noise's standard deviation, and the entries that have it
        self._noise_sigma = sigma
        self._noise_rows = np.flatnonzero(sigma > 0.0)
        self._camera_depth = 0 if camera_fps is None else self.obs_delay + 2
        #: termination code -> name (`bigfoot_gym.sim.kernels.TERM_NAMES`, then the task's)
        self.terminations = kernels.TERM_NAMES + tuple(self.TASK_TERMINATIONS)
        self._spec = self._make_spec()
        self._stepper: Stepper | None = None
        self.slope = 0.0
        # this environment as a batch of one: per-robot state between steps, step results
        self._carry = np.zeros((1, kernels.carry_length(self._camera_depth)))
        self._out = np.zeros((1, kernels.N_OUT))
        self._ts = self._state(1)

    # ------------------------------------------------------------------ spaces and helpers
    def _obs_bounds(self):
        lo = [-ANGLE_BOUND] * 4 + [-RATE_BOUND] * 4 + [-1.0, -math.pi / 2, -1.0]
        hi = [ANGLE_BOUND] * 4 + [RATE_BOUND] * 4 + [1.0, math.pi / 2, 1.0]
        tlo, thi = self._task_obs_bounds()
        return (np.array(lo + tlo, dtype=np.float32), np.array(hi + thi, dtype=np.float32))

    def action_to_pulse(self, action) -> dict:
        """Physical pulse (SI) of an action in [-1, 1]^4 (clipped; the step's own decoding).

        Returns the keys of `ACTION_NAMES` (relative to the stance side; ψ_d is not included).
        """
        a = np.zeros(5)
        a[:4] = [float(action[i]) for i in range(4)]
        spec = self._spec.copy()
        spec[kernels.SP_STEERING] = 0.0
        pulse = np.empty(kernels.N_PULSE)
        kernels.decode_action(spec, a, np.zeros(kernels.N_CARRY), pulse)
        return {k: float(pulse[kernels.PULSE_INDEX[k]]) for k in ACTION_NAMES}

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
        return core.stance_of(self._stepper.mode)

    @property
    def psi_d(self) -> float:
        """The steering angle ψ_d (rad) of the last step (0 without steering)."""
        return float(self._carry[0, kernels.CA_PSI_D])

    # ------------------------------------------------------------------ gym API
    def reset(self, *, seed=None, options=None):
        """Start an episode (``options``: "slope" in degrees fixes the slope)."""
        super().reset(seed=seed)
        options = dict(options or {})
        ts = self._ts
        p, self.slope, init = self._draw_episode(self.np_random, options, ts, 0)
        st = self._stepper = Stepper(p, self.slope, **self.solver_opts)
        st.reset(init)
        self._carry[0] = self._carry_start()
        self._steps = 0
        self._trail = [(0.0, 0.0)]
        self._task_reset(ts, options)
        out = self._out
        self._start_out(out[0], self._carry[0], st.y, st.mode, self.slope)
        obs = self._observe(ts, out, self._draw_obs_noise([self.np_random], ts[NOISE_SCALE]))
        self._scene = None
        if self._frame_dt is not None:
            self._frames_reset()
        return obs[0], self._row_info(ts, out[0].tolist(), self.slope)

    def step(self, action):
        """Apply one pulse and integrate to the end of the step."""
        a = np.ascontiguousarray(action, dtype=np.float64).reshape(-1)
        if a.shape != (self._n_action,):
            raise ValueError(f"action must have {self._n_action} components, got shape {a.shape}")
        for v in a.tolist():
            if not math.isfinite(v):
                raise ValueError(f"action contains NaN or inf: {a.tolist()}")
        st = self._stepper
        if st is None:
            raise RuntimeError("call reset() before step()")
        out, ts = self._out, self._ts
        self._step_robot(st, a, self._carry[0], out[0])
        noise = self._draw_obs_noise([self.np_random], ts[NOISE_SCALE])
        obs, reward, code, trunc, terms, clipped = self._finish_step(ts, out, noise)
        self._steps += 1
        row = out[0].tolist()
        self._trail.append((row[kernels.OUT_X], row[kernels.OUT_Y]))
        info = self._row_info(ts, row, self.slope, code.item(0), terms, clipped.item(0))
        terminated, truncated = code.item(0) != kernels.TERM_NONE, trunc.item(0)
        if self._frame_dt is not None:
            self._frames_step(terminated or truncated)
        return obs[0], reward.item(0), terminated, truncated, info

    # ------------------------------------------------------------------ shared with the vector env
    # Everything below works on n robots at once (rows of arrays); the environment calls it with
    # n = 1, `bigfoot_gym.envs.vector.BigFootVectorEnv` with its N robots.
    def _make_spec(self) -> np.ndarray:
        """The constants of a step (`bigfoot_gym.envs._kernels` ``spec``)."""
        s = np.zeros(kernels.N_SPEC)
        s[kernels.SP_HEEL] = 1.0 if self.trigger == "heel_strike" else 0.0
        s[kernels.SP_TIMEOUT] = self.step_timeout
        s[kernels.SP_T_OFF] = self.t_off
        s[kernels.SP_EPISODE_TIME] = math.inf if self.episode_time is None else self.episode_time
        s[kernels.SP_MAX_TIMEOUTS] = self.max_timeouts
        s[kernels.SP_STEERING] = 1.0 if self.STEERING else 0.0
        for k, name in enumerate(ACTION_NAMES):
            s[kernels.SP_RANGES + 2 * k : kernels.SP_RANGES + 2 * k + 2] = self.action_ranges[name]
        s[kernels.SP_CAMERA_FPS] = 0.0 if self.camera_fps is None else self.camera_fps
        s[kernels.SP_OBS_DELAY] = self.obs_delay
        return s

    def _carry_start(self) -> np.ndarray:
        """Per-robot step state at an episode start (`bigfoot_gym.envs._kernels.carry_start`)."""
        return kernels.carry_start(self._camera_depth)

    def _step_robot(self, st: Stepper, action: np.ndarray, carry: np.ndarray, out_row: np.ndarray):
        """One step of the robot of ``st`` (`bigfoot_gym.envs._kernels.run_step`)."""
        kernels.run_step(st, self._spec, action, carry, out_row)

    def _start_out(
        self, out_row: np.ndarray, carry: np.ndarray, y: np.ndarray, mode: int, slope: float
    ) -> None:
        """A robot's results row at an episode start: its position, observation, no step.

        With a camera, frame 0 (of y) goes into ``carry`` (`_carry_start`'s) and the
        observation is the camera's.
        """
        phase = 0.0 if self.trigger == "heel_strike" else 1.0
        kernels.observe(y, mode, 0.0, slope, phase, out_row)
        out_row[kernels.OUT_DT] = 0.0
        if self._camera_depth:
            kernels.camera_start(self._spec, carry, y, mode, out_row)

    def _draw_episode(self, rng: np.random.Generator, options: dict, ts: dict, i: int):
        """Model parameters, slope (rad) and initial state (8,) of robot i's next episode.

        The draws from ``rng`` come in a fixed order (domain randomization, slope, noise), so
        that a seed gives the same episode in the single and the batched environment.
        """
        self._task_pre_reset(ts, i, options)
        p = self.params
        if self.domain_randomization:
            changes = {}
            for k, (a, b) in self.domain_randomization.items():
                factor = float(rng.uniform(a, b))
                if k == "obs_noise":
                    ts[NOISE_SCALE][i] = factor
                else:
                    changes[k] = getattr(p, k) * factor
            if changes:
                p = replace(p, **changes)
        if "slope" in options:
            sl = float(options["slope"])
            if not (math.isfinite(sl) and abs(sl) <= 30.0):
                raise ValueError(f"options['slope'] = {sl!r} deg must be within [-30, 30]")
            slope = sl * DEG
        else:
            slope = float(rng.uniform(*self._slope_range_of(ts, i)))
        init = np.zeros(8)
        if self.reset_noise_scale > 0.0:
            n = rng.uniform(-self.reset_noise_scale, self.reset_noise_scale, 4)
            init[[0, 1, 4, 5]] = n
        return p, slope, init

    def _draw_obs_noise(self, rngs: list, scale: np.ndarray) -> np.ndarray:
        """The observation noise (n, d) of n robots, robot i's drawn from ``rngs[i]``.

        Each robot draws one standard normal per entry with noise, in entry order, times the
        entry's standard deviation and the robot's episode factor ``scale[i]`` (1, or drawn
        by `domain_randomization` of "obs_noise"), so that a seed gives the same noise in the
        single and the batched environment. Without noise: shape (0, d) and no draw.
        """
        d = len(self._noise_sigma)
        rows = self._noise_rows
        if not len(rows):
            return np.empty((0, d))
        noise = np.zeros((len(rngs), d))
        sigma = self._noise_sigma[rows]
        for i, rng in enumerate(rngs):
            noise[i, rows] = rng.standard_normal(len(rows)) * (sigma * scale[i])
        return noise

    def _state(self, n: int) -> dict:
        """The per-robot state of n robots.

        The task's (`_task_state`) and each episode's observation-noise factor (`NOISE_SCALE`).
        """
        ts = self._task_state(n)
        ts[NOISE_SCALE] = np.ones(n)
        return ts

    def _task_obs_array(self, ts: dict, m: Motion) -> np.ndarray:
        task = self._task_obs(ts, m)
        if task is None:
            return np.empty((len(m.out), 0))
        return np.ascontiguousarray(task, dtype=np.float64)

    def _observe(self, ts: dict, out: np.ndarray, noise: np.ndarray) -> np.ndarray:
        """Observations (n, d) float32, with ``noise`` (`_draw_obs_noise`), clipped (at a reset)."""
        obs = np.empty((len(out), len(self._obs_lo)), dtype=np.float32)
        clipped = np.empty(len(out), dtype=bool)
        task = self._task_obs_array(ts, Motion(out))
        kernels.noisy_observations(out, task, noise, self._obs_lo, self._obs_hi, obs, clipped)
        return obs

    def _finish_step(self, ts: dict, out: np.ndarray, noise: np.ndarray):
        """Rewards, terminations, truncations and observations of steps just integrated.

        ``noise`` (`_draw_obs_noise`) is added to the observations before they are clipped.

        Returns:
            (obs (n, d) float32, reward (n,), termination codes (n,) int (index into
            `terminations`; 0 for none), truncated (n,) bool, reward terms {name: (n,)},
            obs clipped (n,) bool). The "fall" term is (values, mask): present where lost.
        """
        n = len(out)
        m = Motion(out)
        terms = self._task_reward(ts, m)
        task_code = self._task_termination(ts, m)
        task_code = np.zeros(n, np.int64) if task_code is None else task_code.astype(np.int64)
        task_obs = self._task_obs_array(ts, m)
        obs = np.empty((n, len(self._obs_lo)), dtype=np.float32)
        reward, code = np.empty(n), np.empty(n, dtype=np.int64)
        trunc, lost, clipped = np.empty((3, n), dtype=bool)
        n_lost = kernels.settle(
            out,
            tuple(terms.values()),
            task_code,
            task_obs,
            noise,
            self.fall_penalty,
            self._obs_lo,
            self._obs_hi,
            obs,
            reward,
            code,
            trunc,
            lost,
            clipped,
        )
        if n_lost:
            terms["fall"] = (np.full(n, -self.fall_penalty), lost)
        self._task_after_step(ts, m, code, trunc)
        return obs, reward, code, trunc, terms, clipped

    def _row_info(self, ts, row: list, slope, code=None, terms=None, clipped=None) -> dict:
        """One robot's info dict (row 0 of the task state; ``row`` its results as a list).

        Without ``code``, the info of a reset. `_info_columns` makes the same entries for n
        robots at once.
        """
        info = {k: row[j] for k, j in INFO_COLUMNS}
        if code is None:
            info["event"] = ""
            info["termination"] = None
            info["slope"] = slope
            info.update({k: v.item(0) for k, v in self._task_info(ts).items()})
            return info
        info["event"] = core.EV_NAMES[int(row[kernels.OUT_EVENT])]
        info["termination"] = self.terminations[code]
        if code:
            info["termination_reason"] = self._reason(code, info["event"], row[kernels.OUT_FALL])
        info["slope"] = slope
        for k, v in terms.items():
            if type(v) is tuple:
                if v[1].item(0):
                    info[f"reward_{k}"] = v[0].item(0)
            else:
                info[f"reward_{k}"] = v.item(0)
        info.update({k: v.item(0) for k, v in self._task_info(ts).items()})
        info["obs_clipped"] = clipped
        info["pulse"] = {k: row[j] for k, j in PULSE_COLUMNS}
        info.update({k: row[j] for k, j in CONTACT_COLUMNS})
        info["stance_switches"] = int(row[kernels.OUT_SWITCHES])
        info["contact_states"] = contact_states(int(row[kernels.OUT_CONTACTS]))
        return info

    def _reason(self, code: int, event: str, fall: float) -> str:
        """The physical (or numerical) reason of termination ``code`` at the step's event."""
        name = self.terminations[code]
        if name == "fell":
            return FALL_REASONS.get(int(fall), "fall")
        if name == "failed":
            return STATUS[event][1] if event in STATUS else event
        if name == "stalled":
            return f"{self.max_timeouts} steps in a row without a stance switch"
        return name  # the task's own reason

    def _info_columns(self, ts, out, slopes, code=None, terms=None, clipped=None) -> dict:
        """The entries of `_row_info` for n robots as columns; without ``code``, at reset.

        A column is an array (every robot has the entry), a pair (values, present mask) or a
        dict of columns (``"pulse"``).
        """
        n = len(out)
        cols = {k: out[:, j] for k, j in INFO_COLUMNS}
        names = np.empty(n, dtype=object)
        reasons = np.empty(n, dtype=object)
        if code is None:
            names[:] = ""
            cols["event"] = names
            cols["termination"] = reasons  # None
            cols["slope"] = slopes
            cols.update(self._task_info(ts))
            return cols
        names[:] = [core.EV_NAMES[e] for e in out[:, kernels.OUT_EVENT].astype(np.int64).tolist()]
        cols["event"] = names
        reasons[:] = [self.terminations[c] for c in code.tolist()]
        cols["termination"] = reasons
        why = np.empty(n, dtype=object)
        why[:] = [
            self._reason(c, e, f) if c else None
            for c, e, f in zip(code.tolist(), names.tolist(), out[:, kernels.OUT_FALL].tolist())
        ]
        cols["termination_reason"] = (why, code != 0)
        cols["slope"] = slopes
        for k, v in terms.items():
            cols[f"reward_{k}"] = v
        cols.update(self._task_info(ts))
        cols["obs_clipped"] = clipped
        cols["pulse"] = {k: out[:, j] for k, j in PULSE_COLUMNS}
        cols.update({k: out[:, j] for k, j in CONTACT_COLUMNS})
        cols["stance_switches"] = out[:, kernels.OUT_SWITCHES].astype(np.int64)
        visited = np.empty(n, dtype=object)
        for i, mask in enumerate(out[:, kernels.OUT_CONTACTS].astype(np.int64).tolist()):
            visited[i] = contact_states(mask)  # one by one: a tuple is one object here
        cols["contact_states"] = visited
        return cols

    # ------------------------------------------------------------------ rendering
    def _frames_reset(self) -> None:
        """Start sampling frames inside the steps: the initial frame, and recording on."""
        st = self._stepper
        st.record()
        self._frame_k = 1  # index of the next frame on the time grid k * _frame_dt
        self._frame_last = (st.t, st.y.copy())
        self._frames = [(st.t, st.y[:8].copy(), st.x, st.lateral, 1)]
        if self.render_mode == "human":
            if self._viewer is not None:
                self._viewer.reopen()
            self.render()

    def _frames_step(self, final: bool) -> None:
        """Sample the step just taken on the frame grid (and its end when the episode ends)."""
        st = self._stepper
        t_rec, y_rec, _ = st.take_records()
        t_prev, y_prev = self._frame_last
        T = np.concatenate([[t_prev], t_rec])
        Y = np.vstack([y_prev, y_rec])
        t1 = st.t
        k0, k1 = self._frame_k, math.floor((t1 + 1e-12) / self._frame_dt)
        n_trail = len(self._trail) - 1  # the trail up to the previous step's end
        if k1 >= k0 and len(T) > 1:
            taus = np.arange(k0, k1 + 1) * self._frame_dt
            i = np.clip(np.searchsorted(T, taus, side="right") - 1, 0, len(T) - 2)
            span = T[i + 1] - T[i]
            w = np.where(span > 0.0, (taus - T[i]) / np.where(span > 0.0, span, 1.0), 1.0)
            S = Y[i] + np.clip(w, 0.0, 1.0)[:, None] * (Y[i + 1] - Y[i])
            for tau, s in zip(taus.tolist(), S, strict=True):
                self._frames.append((tau, s[:8], -s[core.I_X], -s[core.I_Y], n_trail))
            last = taus[-1]
        else:
            last = -math.inf
        self._frame_k = max(k0, k1 + 1)
        if final and last < t1 - 1e-9:
            self._frames.append((t1, st.y[:8].copy(), st.x, st.lateral, n_trail))
        self._frame_last = (t1, st.y.copy())
        if self.render_mode == "human":
            self.render()

    def _draw(self, t: float, state, x: float, y: float, n_trail: int) -> np.ndarray:
        """One frame of the state (8,) at time t and position (x, y) (m)."""
        if self._scene is None:
            from bigfoot_gym.render.topdown import FrameRenderer

            p = self._stepper.params  # this episode's (domain randomization may change it)
            r = self._renderer
            if r is None or (r.L, r.H_B, r.L_G, r.H_G) != (p.L, p.H_B, p.L_G, p.H_G):
                self._renderer = FrameRenderer.from_params(p)
            path, walls = self._render_geometry()
            header = f"{type(self).__name__}   slope {math.degrees(self.slope):.1f}°"
            if self._frame_dt is not None and self.render_slowdown != 1.0:
                header += f"   slow motion ×{self.render_slowdown:g}"
            self._renderer.set_scene(path, walls, header=header)
            self._scene = (path, walls)
        text = f"t = {t:.2f} s   x = {1e3 * x:.1f} mm   y = {1e3 * y:.1f} mm"
        if not (math.isfinite(x) and math.isfinite(y) and np.all(np.isfinite(state))):
            # a numerical failure: draw what is finite rather than fail in the renderer
            state = np.nan_to_num(np.asarray(state, dtype=float), nan=0.0, posinf=0.0, neginf=0.0)
            x, y = self._trail[n_trail - 1] if n_trail > 0 else (0.0, 0.0)
            text += "   (non-finite state)"
        return self._renderer.draw(self._trail[:n_trail], state, (x, y), text=text)

    def render(self):
        """The frames of the render mode (see Rendering in the class docstring).

        Returns:
            "rgb_array": the frame (H, W, 3) uint8 at the end of the last step;
            "rgb_array_list": the frames since the last call or reset, oldest first;
            "human": None (the frames are shown in the window as the steps run, or not at
            all without a display);
            None without a render mode or before `reset`.
        """
        if self.render_mode is None or self._stepper is None:
            return None
        if self.render_mode == "rgb_array":
            st = self._stepper
            return self._draw(st.t, st.state, st.x, st.lateral, len(self._trail) - 1)
        if self._frame_dt is None:  # "human" on a machine without a display
            return None
        pending, self._frames = self._frames, []
        if self.render_mode == "rgb_array_list":
            return [self._draw(*f) for f in pending]
        if self._viewer is None:
            from bigfoot_gym.render.human import HumanViewer

            self._viewer = HumanViewer(self.metadata["render_fps"], title=type(self).__name__)
        for f in pending:
            if self._viewer.closed:
                break
            self._viewer.show(self._draw(*f))
        return None

    def close(self):
        """Close the window of "human" rendering and drop the figure."""
        if self._viewer is not None:
            self._viewer.close()
            self._viewer = None
        self._renderer = self._scene = None

    def __getstate__(self):
        """Pickle without the figure and the window (they are made again when needed)."""
        state = self.__dict__.copy()
        state["_renderer"] = None
        state["_viewer"] = None
        state["_scene"] = None
        return state

    # ------------------------------------------------------------------ task hooks
    # Vectorised over the rows of the task state ``ts`` (a dict of arrays, `_task_state`) and of
    # the step results ``m`` (`Motion`), with no Python loop over robots where it matters.
    def _render_geometry(self):
        """(path (n, 2) or None, walls [(x0, y0, x1, y1)] or None) to draw, in m."""
        return None, None

    def _task_obs_bounds(self):
        return [], []

    def _task_state(self, n: int) -> dict:
        """The task's per-robot state: a dict of arrays of n rows."""
        return {}

    def _task_pre_reset(self, ts: dict, i: int, options: dict) -> None:
        """Before robot i's episode is drawn (its previous episode has ended)."""

    def _slope_range_of(self, ts: dict, i: int) -> tuple[float, float]:
        """Range (rad) robot i's slope is drawn from."""
        return self.slope_range

    def _task_reset(self, ts: dict, options: dict) -> None:
        """Start the task of every row of ``ts`` (the robots are at the origin, heading +x)."""

    def _task_obs(self, ts: dict, m: Motion) -> np.ndarray | None:
        """Task observation entries (n, k), or None for none."""
        return None

    def _task_reward(self, ts: dict, m: Motion) -> dict:
        """Reward terms {name: (n,)} of the step just taken (in the order they are summed)."""
        return {}

    def _task_termination(self, ts: dict, m: Motion) -> np.ndarray | None:
        """Termination codes (n,) of the task (0: none; `terminations` names them), or None.

        Called after `_task_reward`, and used only where the physics ended nothing
        (``m.alive``): the task may change the state of those robots only.
        """
        return None

    def _task_after_step(self, ts: dict, m: Motion, code: np.ndarray, trunc: np.ndarray) -> None:
        """After the step's termination codes and (episode-time) truncations are known."""

    def _task_info(self, ts: dict) -> dict:
        """The task's info entries {name: (n,)}."""
        return {}
