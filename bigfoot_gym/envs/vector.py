"""Native batched vector environments: N Big Foot robots advanced by one parallel numba call.

``gymnasium.make_vec("BigFoot-Speed-v0", num_envs=64, vectorization_mode="vector_entry_point")``
(and the same for every BigFoot id, with the environment's keyword arguments passed through as
to ``gymnasium.make``) builds one of these. A step integrates every robot's pulse in one call of
`bigfoot_gym.envs._kernels.env_step_batch`, parallel over the cores (``numba.prange``; the
number of threads is numba's, ``NUMBA_NUM_THREADS``), then runs the task's vectorised hooks
once for all robots. The physics and the task code are those of the single environment, so the
results are the same as a `gymnasium.vector.SyncVectorEnv` of the single environments with the
same seeds: observations, rewards, terminations, truncations (``max_episode_steps`` as
gymnasium's ``TimeLimit``), infos (``info[key]`` an array over the robots with its mask
``info["_" + key]``), and the NEXT_STEP autoreset: the step after a robot's episode ends resets
it instead (reward 0, its reset observation and info), its action ignored.

The sensing options (``camera_fps``, ``obs_delay``, ``obs_noise``) work as in the single
environment: each robot takes its camera frames, and draws its observation noise from its own
generator in the single environment's order, so that the observations are the same bit for bit.

Differences from a SyncVectorEnv: no rendering (``render_mode`` must be None), and a NaN or
infinite action raises ``ValueError`` before any robot moves. `bigfoot_gym.envs.sb3_vec` adapts
these environments to Stable-Baselines3.
"""

from __future__ import annotations

import functools
from typing import Any

import numpy as np
from gymnasium.utils import seeding
from gymnasium.vector import AutoresetMode, VectorEnv
from gymnasium.vector.utils import batch_space

from bigfoot_gym.envs import _kernels as kernels
from bigfoot_gym.envs.base import NOISE_SCALE, BigFootEnv
from bigfoot_gym.envs.maze import MazeEnv
from bigfoot_gym.envs.paths import PathEnv
from bigfoot_gym.envs.tasks import SpeedEnv, UphillEnv
from bigfoot_gym.sim import calls, core
from bigfoot_gym.sim.stepper import initial_state


def add_info_columns(infos: dict, cols: dict, rows: np.ndarray, n: int) -> dict:
    """Put the info columns of robots ``rows`` into a vector info dict of n robots.

    As gymnasium's vector environments do: ``infos[key]`` is an array over the robots (zeros,
    or None for objects, where a robot has no entry) and ``infos["_" + key]`` its mask; a
    nested dict is a nested vector info. ``cols`` are those of `BigFootEnv._info_columns`.
    """
    for k, v in cols.items():
        mask = infos.get(f"_{k}")
        if mask is None:
            mask = np.zeros(n, dtype=bool)
        kind = type(v)
        if kind is dict:
            infos[k] = add_info_columns(infos.get(k, {}), v, rows, n)
            mask[rows] = True
        else:
            if kind is tuple:
                values, present = v
                if not present.any():
                    continue
                values, where = values[present], rows[present]
            else:
                values, where = v, rows
            arr = infos.get(k)
            if arr is None:
                if values.dtype == object:
                    arr = np.full(n, None, dtype=object)
                else:
                    arr = np.zeros(n, dtype=values.dtype)
            arr[where] = values
            infos[k] = arr
            mask[where] = True
        infos[f"_{k}"] = mask
    return infos


class BigFootVectorEnv(VectorEnv):
    """N robots of one BigFoot task, stepped together (base class; see the subclasses).

    Args:
        num_envs: number of robots N.
        max_episode_steps: truncate each episode after this many steps (the registration's,
            as gymnasium's ``TimeLimit``), or None.
        **kwargs: the task environment's arguments (see its docstring); ``render_mode`` must
            be None.

    Attributes:
        env: the task environment these robots share (its arguments, spaces and task
            geometry); its own episode state is unused.
    """

    ENV: type[BigFootEnv] | None = None
    metadata = {"autoreset_mode": AutoresetMode.NEXT_STEP, "render_modes": []}

    def __init__(self, num_envs: int = 1, max_episode_steps: int | None = None, **kwargs):
        """Build N robots; see the class docstring."""
        if self.ENV is None:
            raise ValueError("use a task's vector environment, e.g. SpeedVectorEnv")
        if not (isinstance(num_envs, int) and not isinstance(num_envs, bool) and num_envs >= 1):
            raise ValueError(f"num_envs = {num_envs!r} must be an integer >= 1")
        if max_episode_steps is not None and not (
            isinstance(max_episode_steps, int)
            and not isinstance(max_episode_steps, bool)
            and max_episode_steps >= 1
        ):
            raise ValueError(f"max_episode_steps = {max_episode_steps!r} must be an integer >= 1")
        if kwargs.get("render_mode") is not None:
            raise ValueError(
                f"{type(self).__name__} does not render (render_mode = "
                f"{kwargs['render_mode']!r}); use vectorization_mode='sync' to render"
            )
        self.env = env = self.ENV(**kwargs)
        self._opts = core.make_opts(**env.solver_opts)  # checked by the task environment
        n = self.num_envs = num_envs
        self.max_episode_steps = max_episode_steps
        self.render_mode = None
        self.single_observation_space = env.observation_space
        self.single_action_space = env.action_space
        self.observation_space = batch_space(env.observation_space, n)
        self.action_space = batch_space(env.action_space, n)
        self._mask = core.STOP_DEFAULT
        self._Y = np.zeros((n, core.N_Y))
        self._Y_pre = np.zeros((n, core.N_Y))
        self._S = np.zeros((n, core.N_SOLVER))
        self._modes = np.full(n, core.MODE_DS, dtype=np.int64)
        self._t = np.zeros(n)
        self._params = [env.params] * n
        self._P = np.tile(env.params.to_array(), (n, 1))
        self._betas = np.zeros(n)
        self._C = np.tile(env._carry_start(), (n, 1))
        self._OUT = np.zeros((n, kernels.N_OUT))
        self._A = np.zeros((n, env.action_space.shape[0]))
        self._ts = env._state(n)
        self._rngs: list[np.random.Generator | None] = [None] * n
        self._elapsed = np.zeros(n, dtype=np.int64)
        self._autoreset = np.zeros(n, dtype=bool)
        self._ready = np.zeros(n, dtype=bool)
        self._obs = np.zeros((n, env.observation_space.shape[0]), dtype=np.float32)

    # ------------------------------------------------------------------ gymnasium API
    def reset(
        self, *, seed: int | list[int | None] | None = None, options: dict[str, Any] | None = None
    ):
        """Reset every robot, or those of ``options["reset_mask"]`` (bool array (N,)).

        ``seed``: None, an int (robot i gets seed + i) or a list of N seeds or None; other
        ``options`` (e.g. ``"slope"`` in degrees) go to every robot reset.
        """
        n = self.num_envs
        if seed is None:
            seeds = [None] * n
        elif isinstance(seed, (int, np.integer)):
            seeds = [int(seed) + i for i in range(n)]
        else:
            seeds = list(seed)
            if len(seeds) != n:
                raise ValueError(f"seed must be None, an int or a list of {n} seeds")
        options = dict(options or {})
        mask = options.pop("reset_mask", None)
        if mask is None:
            rows = np.arange(n)
        else:
            if not (isinstance(mask, np.ndarray) and mask.dtype == np.bool_ and mask.shape == (n,)):
                raise ValueError(f"options['reset_mask'] must be a bool array of shape ({n},)")
            if not mask.any():
                raise ValueError("options['reset_mask'] resets no robot")
            rows = np.flatnonzero(mask)
        obs, cols = self._reset_rows(rows, [seeds[i] for i in rows], options)
        self._obs[rows] = obs
        self._autoreset[rows] = False
        self._ready[rows] = True
        return self._obs.copy(), add_info_columns({}, cols, rows, n)

    def step(self, actions: np.ndarray):
        """Step every robot; a robot whose episode ended at the previous step is reset instead."""
        if not self._ready.all():
            raise RuntimeError("call reset() before step()")
        n, env = self.num_envs, self.env
        a = np.asarray(actions, dtype=np.float64)
        if a.shape != self._A.shape:
            raise ValueError(f"actions must have shape {self._A.shape}, got {a.shape}")
        active = ~self._autoreset
        if not np.isfinite(a[active]).all():
            bad = np.flatnonzero(active & ~np.isfinite(a).all(axis=1)).tolist()
            raise ValueError(f"actions contain NaN or inf (robots {bad})")
        self._A[:] = a
        kernels.env_step_batch(
            kernels.step_address(),
            calls.advance_address(),
            kernels.camera_address() if env.camera_fps is not None else 0,
            self._Y,
            self._modes,
            self._t,
            self._S,
            self._Y_pre,
            self._P,
            self._betas,
            self._opts,
            self._mask,
            env._spec,
            self._A,
            self._C,
            self._OUT,
            active,
        )
        obs = np.empty_like(self._obs)
        rewards = np.zeros(n)
        terminated = np.zeros(n, dtype=bool)
        truncated = np.zeros(n, dtype=bool)
        infos: dict = {}
        rows = np.flatnonzero(active)
        if len(rows):
            if len(rows) == n:
                ts, out = self._ts, self._OUT
            else:
                ts, out = {k: v[rows] for k, v in self._ts.items()}, self._OUT[rows]
            noise = env._draw_obs_noise([self._rngs[i] for i in rows.tolist()], ts[NOISE_SCALE])
            o, r, code, trunc, terms, clipped = env._finish_step(ts, out, noise)
            cols = env._info_columns(ts, out, self._betas[rows], code, terms, clipped)
            add_info_columns(infos, cols, rows, n)
            if len(rows) < n:
                for k, v in ts.items():
                    self._ts[k][rows] = v
            self._elapsed[rows] += 1
            if self.max_episode_steps is not None:
                trunc = trunc | (self._elapsed[rows] >= self.max_episode_steps)
            obs[rows] = o
            rewards[rows] = r
            terminated[rows] = code != kernels.TERM_NONE
            truncated[rows] = trunc
        resets = np.flatnonzero(~active)
        if len(resets):
            o, cols = self._reset_rows(resets, [None] * len(resets), {})
            obs[resets] = o
            add_info_columns(infos, cols, resets, n)
        self._autoreset = terminated | truncated
        self._obs = obs.copy()
        return obs, rewards, terminated, truncated, infos

    def render(self):
        """Nothing: these environments do not render (see the module docstring)."""
        return None

    def close_extras(self, **kwargs: Any) -> None:
        """Close the task environment."""
        self.env.close()

    # ------------------------------------------------------------------ internals
    def _reset_rows(self, rows: np.ndarray, seeds: list, options: dict):
        """Start new episodes of robots ``rows``: (their observations, their info columns)."""
        env = self.env
        ts = {k: v[rows] for k, v in self._ts.items()}
        for j, i in enumerate(rows.tolist()):
            if seeds[j] is not None or self._rngs[i] is None:
                self._rngs[i] = seeding.np_random(seeds[j])[0]
            p, slope, init = env._draw_episode(self._rngs[i], options, ts, j)
            y, mode = initial_state(init, p)
            if p is not self._params[i]:
                self._params[i] = p
                self._P[i] = p.to_array()
            self._Y[i] = y
            self._Y_pre[i] = 0.0
            self._S[i] = core.new_solver_state()
            self._modes[i] = mode
            self._t[i] = 0.0
            self._betas[i] = slope
            self._C[i] = env._carry_start()
            env._start_out(self._OUT[i], self._C[i], self._Y[i], mode, slope)
        self._elapsed[rows] = 0
        env._task_reset(ts, options)
        out = self._OUT[rows]
        noise = env._draw_obs_noise([self._rngs[i] for i in rows.tolist()], ts[NOISE_SCALE])
        obs = env._observe(ts, out, noise)
        cols = env._info_columns(ts, out, self._betas[rows])
        for k, v in ts.items():
            self._ts[k][rows] = v
        return obs, cols

    @property
    def params(self) -> list:
        """Each robot's model parameters in its current episode (`BigFootParams`)."""
        return list(self._params)

    @property
    def slopes(self) -> np.ndarray:
        """Each robot's slope in its current episode (rad)."""
        return self._betas.copy()


@functools.cache
def vector_env_class(env_class: type[BigFootEnv]) -> type[BigFootVectorEnv]:
    """The batched vector environment of a task environment class (made once per class).

    Every `BigFootEnv` subclass gets one: its N robots step through the same physics and run
    the same vectorised task hooks (`BigFootVectorEnv`).
    """
    if not (isinstance(env_class, type) and issubclass(env_class, BigFootEnv)):
        raise TypeError(f"{env_class!r} is not a BigFootEnv subclass")
    name = env_class.__name__.removesuffix("Env") + "VectorEnv"
    doc = f"{env_class.__name__} for N robots at once (see it and `BigFootVectorEnv`)."
    return type(
        name, (BigFootVectorEnv,), {"ENV": env_class, "__doc__": doc, "__module__": __name__}
    )


SpeedVectorEnv = vector_env_class(SpeedEnv)
UphillVectorEnv = vector_env_class(UphillEnv)
PathVectorEnv = vector_env_class(PathEnv)
MazeVectorEnv = vector_env_class(MazeEnv)


__all__ = [
    "BigFootVectorEnv",
    "MazeVectorEnv",
    "PathVectorEnv",
    "SpeedVectorEnv",
    "UphillVectorEnv",
    "add_info_columns",
    "vector_env_class",
]
