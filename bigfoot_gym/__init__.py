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
        "BigFoot-Speed-v0": "bigfoot_gym.envs.tasks:SpeedEnv",
        "BigFoot-Uphill-v0": "bigfoot_gym.envs.tasks:UphillEnv",
    }
    for env_id, entry in specs.items():
        if env_id not in registry:
            register(id=env_id, entry_point=entry, max_episode_steps=400)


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
