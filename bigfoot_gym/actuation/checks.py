"""Range checks of the actuation's arguments, with messages that name the argument and its unit.

Kept apart from the schemes so that `bigfoot_gym.actuation.paper` validates its settings without
importing the compiled core.
"""

from __future__ import annotations

import math


def check_range(
    name: str, value: float, lo: float, hi: float, unit: str, *, open_lo: bool = False
) -> float:
    """``value`` as a float, checked to be finite and within [lo, hi] (or (lo, hi]).

    Args:
        name: the argument's name, for the message.
        value: the value to check.
        lo: lower bound.
        hi: upper bound (included).
        unit: the argument's unit, for the message.
        open_lo: exclude the lower bound.

    Raises:
        ValueError: the value is not finite or outside the bounds.
    """
    v = float(value)
    if not math.isfinite(v) or v > hi or (v <= lo if open_lo else v < lo):
        bound = f"({lo}, {hi}]" if open_lo else f"[{lo}, {hi}]"
        raise ValueError(f"{name} = {value!r} {unit} is outside {bound}")
    return v


__all__ = ["check_range"]
