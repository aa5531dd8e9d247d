"""Actuation: the field commands (schedules) that drive the shaft magnets."""

from bigfoot_gym.actuation.schedules import (
    ConstantField,
    HeelStrikePulse,
    NoField,
    PiecewiseConstant,
)
from bigfoot_gym.actuation.schemes import (
    ConstantPulseWave,
    HeelStrike,
    coil_voltages,
    field_from_coils,
    pulse_height,
)

__all__ = [
    "ConstantField",
    "ConstantPulseWave",
    "HeelStrike",
    "HeelStrikePulse",
    "NoField",
    "PiecewiseConstant",
    "coil_voltages",
    "field_from_coils",
    "pulse_height",
]
