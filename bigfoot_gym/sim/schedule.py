"""The field-schedule protocol that the drivers (`simulate`, the Poincaré map) consume.

A schedule is any object with three methods (duck-typed, so users can write their own; the
paper's schemes and other schedules are in `bigfoot_gym.actuation`):

``reset()``
    Called once before a run.
``command(t, y, mode) -> (P_m, phi_m, psi_m, t_until)``
    The field to hold from time ``t`` (s): dimensionless power ``P_m`` and the field angles
    ``phi_m``, ``psi_m`` (rad), until the absolute time ``t_until`` (s) or the next event,
    whichever comes first.
``notify(event, t, y, mode)``
    Called after every stance switch (``event`` = "impact"), entry into and exit from
    double support ("double_support_enter", "double_support_exit"), with the state after it.
"""

from __future__ import annotations

import math


class NoField:
    """No field at any time."""

    def reset(self) -> None:
        """Nothing to reset."""

    def command(self, t, y, mode):
        """Zero field until the end of the run."""
        return 0.0, 0.0, 0.0, math.inf

    def notify(self, event, t, y, mode) -> None:
        """Ignores events."""
