"""Actuation: the field commands (schedules) that drive the shaft magnets.

The paper's settings and constants are in `bigfoot_gym.actuation.paper`, which imports nothing of
the compiled core; the names below are imported from their modules on first use, so that reading
a constant does not load the schemes.
"""

from __future__ import annotations

from bigfoot_gym._lazy import lazy_attributes

#: The public names of each module.
_NAMES = {
    "bigfoot_gym.actuation.paper": ("PulseSetting", "pulse_height"),
    "bigfoot_gym.actuation.schedules": (
        "ConstantField",
        "HeelStrikePulse",
        "NoField",
        "PiecewiseConstant",
    ),
    "bigfoot_gym.actuation.schemes": (
        "ConstantPulseWave",
        "HeelStrike",
        "coil_voltages",
        "field_from_coils",
        "make_scheme",
    ),
}
_LAZY = {name: module for module, names in _NAMES.items() for name in names}

__all__ = sorted(_LAZY)

__getattr__, __dir__ = lazy_attributes(globals(), _LAZY)
