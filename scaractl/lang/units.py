"""Units of the language: which kinds of quantity exist and what each accepts.

Internal units are mm, deg, s, mm/s, mm/s^2, mm/s^3 and shares (0..1). A bare number
takes the unit its place expects; a unit of another kind is an error.
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass


@dataclass(frozen=True)
class Kind:
    """A kind of quantity: its name for messages, its default unit and the units it accepts."""

    name: str
    default: str
    factors: dict[str, float]

    def accepts(self) -> str:
        return ", ".join(self.factors)


LENGTH = Kind("length", "mm", {"mm": 1.0})
ANGLE = Kind("angle", "deg", {"deg": 1.0, "rad": 180.0 / math.pi})
TIME = Kind("time", "s", {"s": 1.0, "ms": 1e-3})
SPEED = Kind("speed", "mm/s", {"mm/s": 1.0})
ACCELERATION = Kind("acceleration", "mm/s^2", {"mm/s^2": 1.0})
JERK = Kind("jerk", "mm/s^3", {"mm/s^3": 1.0})
#: A share of a limit: written in % (bare numbers too), stored as 0..1.
PERCENT = Kind("share", "%", {"%": 0.01})

ALL_UNITS = ("mm", "deg", "rad", "s", "ms", "mm/s", "mm/s^2", "mm/s^3", "deg/s", "%")


_QUANTITY = re.compile(r"([+-]?(?:\d+(?:\.\d*)?|\.\d+)(?:[eE][+-]?\d+)?)\s*(.*)", re.S)


def split_quantity(text: str) -> tuple[str, str | None]:
    """``"30 mm/s"`` -> ``("30", "mm/s")``; ``"30"`` -> ``("30", None)``."""
    m = _QUANTITY.fullmatch(text.strip())
    if m is None:
        return text, None
    return m.group(1), (m.group(2).lower() or None)
