"""The registered Big Foot environments as the agents see them: ids, task kinds, construction.

Every module of this package builds its environments through `make_env` and checks an id with
`check_env_id`; `task_kind` reads the kind an environment class declares (``TASK_KIND``).
"""

from __future__ import annotations

import difflib
from typing import Any

#: The kinds of task an environment class can declare as its ``TASK_KIND``.
TASK_KINDS = ("speed", "uphill", "path", "maze")
#: The kinds whose action has a fifth component, the steering angle ψ_d.
STEERING_KINDS = ("path", "maze")


def make_env(env_id: str, **kwargs: Any):
    """``gym.make(env_id, **kwargs)`` after registering the Big Foot ids (for worker processes)."""
    import gymnasium as gym

    import bigfoot_gym  # noqa: F401  (registers the environment ids)

    return gym.make(env_id, **kwargs)


def registered_ids() -> list[str]:
    """The registered BigFoot environment ids."""
    import gymnasium as gym

    import bigfoot_gym  # noqa: F401

    return sorted(k for k in gym.registry if k.startswith("BigFoot-"))


def check_env_id(env_id: str) -> None:
    """Raise ValueError naming the closest and the known ids unless ``env_id`` is registered."""
    ids = registered_ids()
    if env_id not in ids:
        close = difflib.get_close_matches(str(env_id), ids, n=1)
        hint = f"did you mean {close[0]!r}? " if close else ""
        raise ValueError(
            f"unknown environment id {env_id!r}, not a registered environment ({hint}known: "
            f"{', '.join(ids)})"
        )


def task_kind(env_id: str) -> str:
    """The kind of task of an environment id: its class's ``TASK_KIND`` (one of `TASK_KINDS`)."""
    import gymnasium as gym
    from gymnasium.envs.registration import load_env_creator

    check_env_id(env_id)
    entry = gym.spec(env_id).entry_point
    cls = load_env_creator(entry) if isinstance(entry, str) else entry
    kind = getattr(cls, "TASK_KIND", None)
    if kind not in TASK_KINDS:
        raise ValueError(
            f"{env_id!r} declares no known task kind (TASK_KIND = {kind!r}; one of {TASK_KINDS})"
        )
    return kind


__all__ = [
    "STEERING_KINDS",
    "TASK_KINDS",
    "check_env_id",
    "make_env",
    "registered_ids",
    "task_kind",
]
