"""Simulation of the Big Foot millimetre-scale magnetic biped.

The package holds the model parameters (:class:`BigFootParams`, SI units), a symbolic derivation
of the hybrid dynamics, the numba kernels generated from it and a hybrid integrator.
``simulate`` and ``Trajectory`` are imported from :mod:`bigfoot_gym.sim.simulate` on first use, so
that ``import bigfoot_gym`` stays cheap and does not compile anything.
"""

from __future__ import annotations

from bigfoot_gym import _numba_cache
from bigfoot_gym._lazy import lazy_attributes

_numba_cache.check()  # before any kernel is loaded from the cache

from bigfoot_gym.model.params import BigFootParams  # noqa: E402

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


__getattr__, __dir__ = lazy_attributes(globals(), _LAZY)
