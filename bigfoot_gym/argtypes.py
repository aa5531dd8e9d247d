"""Argparse ``type`` functions shared by the command lines: numbers checked on parsing.

A value out of range fails as argparse's own errors do (``argparse.ArgumentTypeError``), so that
each command line reports it on one line with the option's name.
"""

from __future__ import annotations

import argparse
import math
from collections.abc import Callable


def real(
    unit: str,
    *,
    positive: bool = False,
    max_abs: float | None = None,
    low: float | None = None,
    high: float | None = None,
) -> Callable[[str], float]:
    """An argparse ``type`` that parses a finite float and checks its range.

    Args:
        unit: unit of the option, for messages.
        positive: require a value strictly greater than zero.
        max_abs: largest allowed absolute value, if any.
        low: smallest allowed value, if any.
        high: largest allowed value, if any.
    """

    def parse(text: str) -> float:
        try:
            value = float(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{text!r} is not a number ({unit})") from None
        if not math.isfinite(value):
            raise argparse.ArgumentTypeError(f"{text!r} is not a finite number ({unit})")
        if positive and not value > 0.0:
            raise argparse.ArgumentTypeError(f"{value:g} {unit} must be > 0")
        if max_abs is not None and abs(value) > max_abs:
            raise argparse.ArgumentTypeError(
                f"{value:g} {unit} is outside [{-max_abs:g}, {max_abs:g}] {unit}"
            )
        lo = -math.inf if low is None else low
        hi = math.inf if high is None else high
        if not lo <= value <= hi:
            raise argparse.ArgumentTypeError(f"{value:g} {unit} must be within [{lo:g}, {hi:g}]")
        return value

    return parse


def integer(minimum: int | None = None) -> Callable[[str], int]:
    """An argparse ``type`` that parses an integer of at least ``minimum``."""

    def parse(text: str) -> int:
        try:
            value = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{text!r} is not an integer") from None
        if minimum is not None and value < minimum:
            raise argparse.ArgumentTypeError(f"{value} must be >= {minimum}")
        return value

    return parse


__all__ = ["integer", "real"]
