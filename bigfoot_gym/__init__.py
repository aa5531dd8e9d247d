"""Simulation of the Big Foot millimetre-scale magnetic biped.

The package holds the model parameters (:class:`BigFootParams`, SI units), a symbolic derivation
of the hybrid dynamics, the numba kernels generated from it and a hybrid integrator.
``simulate`` and ``Trajectory`` are imported from :mod:`bigfoot_gym.sim.simulate` on first use, so
that ``import bigfoot_gym`` stays cheap and does not compile anything.
"""

from __future__ import annotations

import importlib
from typing import Any

from bigfoot_gym.model.params import BigFootParams

__version__ = "0.1.0"


def _register_envs() -> None:
    """Register the environments with Gymnasium (string entry points: nothing is imported)."""
    from gymnasium.envs.registration import register, registry

    specs = {
        "BigFoot-Speed-v0": ("tasks:SpeedEnv", "SpeedVectorEnv", {}, 400),
        "BigFoot-Uphill-v0": ("tasks:UphillEnv", "UphillVectorEnv", {}, 400),
        "BigFoot-Square-v0": ("paths:PathEnv", "PathVectorEnv", {"path": "square"}, 1000),
        "BigFoot-Circle-v0": ("paths:PathEnv", "PathVectorEnv", {"path": "circle"}, 1000),
        "BigFoot-Figure8-v0": ("paths:PathEnv", "PathVectorEnv", {"path": "figure8"}, 1000),
        "BigFoot-Maze-v0": ("maze:MazeEnv", "MazeVectorEnv", {}, 1000),
    }
    for env_id, (entry, vector, kwargs, steps) in specs.items():
        if env_id not in registry:
            register(
                id=env_id,
                entry_point=f"bigfoot_gym.envs.{entry}",
                vector_entry_point=f"bigfoot_gym.envs.vector:{vector}",
                kwargs=kwargs,
                max_episode_steps=steps,
            )


_register_envs()

__all__ = ["BigFootParams", "Trajectory", "__version__", "simulate"]

_LAZY = {"simulate": "bigfoot_gym.sim.simulate", "Trajectory": "bigfoot_gym.sim.simulate"}


def __getattr__(name: str) -> Any:
    """Import the simulator's public names on first access."""
    if name in _LAZY:
        value = getattr(importlib.import_module(_LAZY[name]), name)
        globals()[name] = value
        return value
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


def __dir__() -> list[str]:
    """List the module's names, including the lazily imported ones."""
    return sorted(set(globals()) | set(_LAZY))
