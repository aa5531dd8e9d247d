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
from bigfoot_gym.registration import register_all, register_task  # noqa: E402

__version__ = "0.1.0"


register_all()  # the tasks' environments (string entry points: nothing is imported)

__all__ = ["BigFootParams", "Trajectory", "__version__", "register_task", "simulate"]

_LAZY = {"simulate": "bigfoot_gym.sim.simulate", "Trajectory": "bigfoot_gym.sim.simulate"}


__getattr__, __dir__ = lazy_attributes(globals(), _LAZY)
