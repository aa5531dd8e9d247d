"""Registering a task: its single environment and its batched vector environment, in one call.

`register_task` registers a `bigfoot_gym.envs.base.BigFootEnv` subclass with Gymnasium under
an id, with the batched N-robot environment as its vector entry point
(`bigfoot_gym.envs.vector.vector_env_class`), so that ``gym.make(id)`` and
``gym.make_vec(id, num_envs=N, vectorization_mode="vector_entry_point")`` both work. Nothing is
imported until an environment is made. The package registers its own tasks with it
(`TASKS`); a task of another package registers itself the same way.
"""

from __future__ import annotations

import functools

#: The package's tasks: id -> (env class as "module:Class", default arguments, episode steps).
TASKS = {
    "BigFoot-Speed-v0": ("bigfoot_gym.envs.tasks:SpeedEnv", {}, 400),
    "BigFoot-Uphill-v0": ("bigfoot_gym.envs.tasks:UphillEnv", {}, 400),
    "BigFoot-Square-v0": ("bigfoot_gym.envs.paths:PathEnv", {"path": "square"}, 1000),
    "BigFoot-Circle-v0": ("bigfoot_gym.envs.paths:PathEnv", {"path": "circle"}, 1000),
    "BigFoot-Figure8-v0": ("bigfoot_gym.envs.paths:PathEnv", {"path": "figure8"}, 1000),
    "BigFoot-Maze-v0": ("bigfoot_gym.envs.maze:MazeEnv", {}, 1000),
}


def make_vector(entry_point: str, **kwargs):
    """The batched vector environment of the task class at ``entry_point`` ("module:Class").

    ``kwargs`` are those `gymnasium.make_vec` passes (``num_envs``, ``max_episode_steps`` and
    the task's arguments).
    """
    from gymnasium.envs.registration import load_env_creator

    from bigfoot_gym.envs.vector import vector_env_class

    return vector_env_class(load_env_creator(entry_point))(**kwargs)


def register_task(
    env_id: str, entry_point: str, kwargs: dict | None = None, max_episode_steps: int | None = None
) -> None:
    """Register a task environment and its batched vector environment with Gymnasium.

    Args:
        env_id: the Gymnasium id, e.g. ``"BigFoot-Stairs-v0"``.
        entry_point: the `BigFootEnv` subclass as ``"module:Class"`` (imported when made).
        kwargs: default arguments of the environment.
        max_episode_steps: truncation of the registration (gymnasium's ``TimeLimit``).

    An id that is already registered is left as it is.
    """
    from gymnasium.envs.registration import register, registry

    if env_id in registry:
        return
    register(
        id=env_id,
        entry_point=entry_point,
        vector_entry_point=functools.partial(make_vector, entry_point),
        kwargs=dict(kwargs or {}),
        max_episode_steps=max_episode_steps,
    )


def register_all() -> None:
    """Register every task of `TASKS`."""
    for env_id, (entry_point, kwargs, steps) in TASKS.items():
        register_task(env_id, entry_point, kwargs, steps)
