"""Stable-Baselines3 adapter for the batched environments (`bigfoot_gym.envs.vector`).

`BigFootSB3VecEnv` is a ``stable_baselines3.common.vec_env.VecEnv`` over one
`BigFootVectorEnv`, so that SB3's algorithms train on N robots stepped in one numba call::

    from stable_baselines3 import PPO
    from bigfoot_gym.envs.sb3_vec import BigFootSB3VecEnv

    venv = BigFootSB3VecEnv("BigFoot-Speed-v0", num_envs=64, trigger="heel_strike")
    PPO("MlpPolicy", venv).learn(100_000)

It follows SB3's conventions as ``DummyVecEnv`` does over the single environments: a robot
whose episode ends is reset within the same step, its last observation in
``infos[i]["terminal_observation"]``; ``infos[i]["TimeLimit.truncated"]`` says whether the end
was a truncation only; rewards are float32; seeds set with `seed` and options with
`set_options` apply at the next `reset`. (The gymnasium vector environment underneath resets a
robot on the step after its end; the adapter resets it at once through ``reset_mask``.) This is
the only module of the package that imports Stable-Baselines3.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import gymnasium as gym
import numpy as np
from stable_baselines3.common.vec_env import VecEnv

from bigfoot_gym.envs.vector import BigFootVectorEnv


def info_list(infos: dict, n: int) -> list[dict]:
    """Per-robot info dicts from a gymnasium vector info (arrays with ``_key`` masks)."""
    out: list[dict] = [{} for _ in range(n)]
    for k, v in infos.items():
        if k.startswith("_"):
            continue
        rows = np.flatnonzero(infos[f"_{k}"]).tolist()
        values = info_list(v, n) if isinstance(v, dict) else v.tolist()
        for i in rows:
            out[i][k] = values[i]
    return out


class BigFootSB3VecEnv(VecEnv):
    """An SB3 ``VecEnv`` of N BigFoot robots (see the module docstring).

    Args:
        env: a `BigFootVectorEnv`, or a registered BigFoot id to make one with
            ``gymnasium.make_vec(env, num_envs, vectorization_mode="vector_entry_point",
            **kwargs)``.
        num_envs: number of robots when ``env`` is an id.
        **kwargs: the environment's arguments when ``env`` is an id.

    Attributes:
        venv: the gymnasium vector environment.
    """

    def __init__(self, env: BigFootVectorEnv | str, num_envs: int = 1, **kwargs):
        """Wrap ``env`` (or make it from an id); see the class docstring."""
        if isinstance(env, str):
            env = gym.make_vec(
                env, num_envs=num_envs, vectorization_mode="vector_entry_point", **kwargs
            )
        elif kwargs:
            raise ValueError("keyword arguments are for making the environment from an id")
        if not isinstance(env, BigFootVectorEnv):
            raise ValueError(f"env must be a BigFootVectorEnv or a BigFoot id, got {env!r}")
        self.venv = env
        self._actions: np.ndarray | None = None
        super().__init__(env.num_envs, env.single_observation_space, env.single_action_space)

    # ------------------------------------------------------------------ VecEnv API
    def reset(self) -> np.ndarray:
        """Reset every robot with the seeds and options set for this reset (then forget them)."""
        n = self.num_envs
        groups: list[tuple[dict, list[int]]] = []  # robots sharing their reset options
        for i, opts in enumerate(self._options):
            for o, rows in groups:
                if o == opts:
                    rows.append(i)
                    break
            else:
                groups.append((opts, [i]))
        obs = np.empty((n, *self.observation_space.shape), dtype=self.observation_space.dtype)
        for opts, rows in groups:
            options = dict(opts)
            if len(groups) > 1:
                mask = np.zeros(n, dtype=bool)
                mask[rows] = True
                options["reset_mask"] = mask
            o, infos = self.venv.reset(seed=list(self._seeds), options=options or None)
            obs[rows] = o[rows]
            infos = info_list(infos, n)
            for i in rows:
                self.reset_infos[i] = infos[i]
        self._reset_seeds()
        self._reset_options()
        return obs

    def step_async(self, actions: np.ndarray) -> None:
        """Keep the actions for `step_wait`."""
        self._actions = np.asarray(actions)

    def step_wait(self):
        """Step the robots; reset those whose episode ended (SB3's same-step autoreset)."""
        if self._actions is None:
            raise RuntimeError("call step_async() before step_wait()")
        actions, self._actions = self._actions, None
        obs, rewards, terminated, truncated, infos = self.venv.step(actions)
        n = self.num_envs
        dones = terminated | truncated
        infos = info_list(infos, n)
        for i in range(n):
            infos[i]["TimeLimit.truncated"] = bool(truncated[i] and not terminated[i])
        if dones.any():
            for i in np.flatnonzero(dones).tolist():
                infos[i]["terminal_observation"] = obs[i].copy()
            o, reset_infos = self.venv.reset(options={"reset_mask": dones})
            obs[dones] = o[dones]
            reset_infos = info_list(reset_infos, n)
            for i in np.flatnonzero(dones).tolist():
                self.reset_infos[i] = reset_infos[i]
        return obs, rewards.astype(np.float32), dones, infos

    def close(self) -> None:
        """Close the vector environment."""
        self.venv.close()

    def get_attr(self, attr_name: str, indices=None) -> list[Any]:
        """An attribute of the task environment the robots share, once per robot asked."""
        rows = list(self._get_indices(indices))
        if attr_name == "render_mode":
            return [None] * len(rows)
        return [getattr(self.venv.env, attr_name)] * len(rows)

    def set_attr(self, attr_name: str, value: Any, indices=None) -> None:
        """Not supported: the robots share one task environment, set up at creation."""
        raise AttributeError(
            f"cannot set {attr_name!r}: the robots share one task environment; pass its "
            "arguments when making the environment"
        )

    def env_method(self, method_name: str, *method_args, indices=None, **method_kwargs):
        """Call a method of the shared task environment (once per robot asked).

        The task environment holds no robot's episode: use it for its arguments and helpers
        (``pulse_to_action``, ``action_to_pulse``, ...), not for stepping.
        """
        fn = getattr(self.venv.env, method_name)
        return [fn(*method_args, **method_kwargs) for _ in self._get_indices(indices)]

    def env_is_wrapped(self, wrapper_class: type[gym.Wrapper], indices=None) -> list[bool]:
        """No robot is wrapped (the batched environment has no per-robot wrappers)."""
        return [False] * len(list(self._get_indices(indices)))

    def get_images(self) -> Sequence[np.ndarray | None]:
        """No images: the batched environments do not render."""
        return [None] * self.num_envs


__all__ = ["BigFootSB3VecEnv", "info_list"]
