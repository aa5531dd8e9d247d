"""Actuation: the field commands (schedules) that drive the shaft magnets.

The paper's settings and constants are in `bigfoot_gym.actuation.paper`, which imports nothing of
the compiled core; the names below are imported from their modules on first use, so that reading
a constant does not load the schemes.
"""

from __future__ import annotations

from bigfoot_gym._lazy import lazy_attributes

_LAZY = {
    "ConstantField": "bigfoot_gym.actuation.schedules",
    "ConstantPulseWave": "bigfoot_gym.actuation.schemes",
    "HeelStrike": "bigfoot_gym.actuation.schemes",
    "HeelStrikePulse": "bigfoot_gym.actuation.schedules",
    "NoField": "bigfoot_gym.actuation.schedules",
    "PiecewiseConstant": "bigfoot_gym.actuation.schedules",
    "PulseSetting": "bigfoot_gym.actuation.paper",
    "coil_voltages": "bigfoot_gym.actuation.schemes",
    "field_from_coils": "bigfoot_gym.actuation.schemes",
    "make_scheme": "bigfoot_gym.actuation.schemes",
    "pulse_height": "bigfoot_gym.actuation.paper",
}

__all__ = sorted(_LAZY)

__getattr__, __dir__ = lazy_attributes(globals(), _LAZY)
