"""Actuation: the field commands (schedules) that drive the shaft magnets."""

from bigfoot_gym.actuation.schedules import (
    ConstantField,
    HeelStrikePulse,
    NoField,
    PiecewiseConstant,
)

__all__ = ["ConstantField", "HeelStrikePulse", "NoField", "PiecewiseConstant"]
