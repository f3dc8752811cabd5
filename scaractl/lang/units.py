"""Units of the language: which kinds of quantity exist and what each accepts.

Internal units are mm, deg, s, mm/s, mm/s^2, mm/s^3 and shares (0..1). A bare number
takes the unit its place expects; a unit of another kind is an error.

Expressions multiply and divide units, so every value carries its dimension: the powers of
length, angle, time and share (``%``) in it, e.g. ``(1, 0, -1, 0)`` for mm/s.
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass


#: A dimension: the powers of (length, angle, time, share).
Dim = tuple[int, int, int, int]
BARE: Dim = (0, 0, 0, 0)
_BASES = ("mm", "deg", "s", "%")

#: Each unit a number may carry: its factor to the internal unit and its dimension.
UNITS: dict[str, tuple[float, Dim]] = {
    "mm": (1.0, (1, 0, 0, 0)),
    "deg": (1.0, (0, 1, 0, 0)),
    "rad": (180.0 / math.pi, (0, 1, 0, 0)),
    "s": (1.0, (0, 0, 1, 0)),
    "ms": (1e-3, (0, 0, 1, 0)),
    "mm/s": (1.0, (1, 0, -1, 0)),
    "mm/s^2": (1.0, (1, 0, -2, 0)),
    "mm/s^3": (1.0, (1, 0, -3, 0)),
    "deg/s": (1.0, (0, 1, -1, 0)),
    "%": (0.01, (0, 0, 0, 1)),
}
_NAMES = {dim: unit for unit, (factor, dim) in UNITS.items() if factor == 1.0 or unit == "%"}


def dim_text(dim: Dim) -> str:
    """The unit of a dimension as a program writes it: ``mm/s^2``, ``mm^2``, ``1/s``; bare: ``''``."""
    if dim in _NAMES:
        return _NAMES[dim]
    if dim == BARE:
        return ""
    up = [b + (f"^{p}" if p > 1 else "") for b, p in zip(_BASES, dim) if p > 0]
    down = [b + (f"^{-p}" if p < -1 else "") for b, p in zip(_BASES, dim) if p < 0]
    return "*".join(up or ["1"]) + "".join("/" + d for d in down)


def bare_factor(dim: Dim) -> float:
    """What a bare number is multiplied by to take the unit of ``dim`` (a share: 0.01)."""
    return 0.01 if dim == (0, 0, 0, 1) else 1.0


@dataclass(frozen=True)
class Kind:
    """A kind of quantity: its name for messages, its default unit, the units it accepts and
    the magnitudes it may take in its default unit: ``|value| <= largest``, and a value that
    must be positive at least ``smallest`` (what no arm can use is an error, never clamped)."""

    name: str
    default: str
    factors: dict[str, float]
    largest: float = math.inf
    smallest: float = 0.0

    @property
    def dim(self) -> Dim:
        return UNITS[self.default][1]

    def accepts(self) -> str:
        return ", ".join(self.factors)

    def range_text(self, lowest: float | None = None) -> str:
        """``[0.001, 1e+06] mm/s``: the allowed range of a positive value (or from ``lowest``)."""
        low = self.smallest if lowest is None else lowest
        return f"[{low:g}, {self.largest:g}] {self.default}"

    def problem(self, value, what: str, positive: bool = False,
                largest: float | None = None) -> str | None:
        """What is wrong with ``value`` (a number from outside a program: a client's, a file's,
        an option's; an int of any size) in this kind's default unit, as the language says it
        of a written one; None if it is within range (``positive``: > 0 and at least
        ``smallest``; ``largest``: a bound tighter than the kind's)."""
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            return f"{what} must be a number in {self.default}, got {_short(value)}"
        text = _short(value)
        said = f"{what} {text}" if what.startswith("-") else f"{what} = {text}"   # --z 1e+308
        try:
            v = float(value)
        except OverflowError:                 # an int of hundreds of digits
            v = math.inf if value > 0 else -math.inf
        if math.isnan(v) or (isinstance(value, float) and math.isinf(v)):
            return f"{what} must be a finite number, got {text}"
        top = self.largest if largest is None else largest
        if not abs(v) <= top:
            return (f"{said} {self.default} is beyond any arm: allowed magnitudes are "
                    f"up to {top:g} {self.default}")
        if positive and not v > 0:
            return f"{what} must be > 0 {self.default}, got {text}"
        if positive and v < self.smallest:
            return (f"{said} {self.default} is too small: allowed "
                    f"[{self.smallest:g}, {top:g}] {self.default}")
        return None


def _short(value) -> str:
    """A value in a message: a number of hundreds of digits by its ends and length."""
    try:
        text = repr(value)
    except ValueError:                        # an int of more digits than str() writes
        return "an integer of thousands of digits"
    return text if len(text) <= 32 else f"{text[:12]}...{text[-8:]} ({len(text)} characters)"


# the ranges are a few orders of magnitude beyond any SCARA (reach < 2 m, feeds < 10 m/s,
# accelerations < 100 m/s^2), so no real program meets them; they keep every later product
# and quotient finite and every count of rows sizeable
LENGTH = Kind("length", "mm", {"mm": 1.0}, largest=1e6)
ANGLE = Kind("angle", "deg", {"deg": 1.0, "rad": 180.0 / math.pi}, largest=1e6)
TIME = Kind("time", "s", {"s": 1.0, "ms": 1e-3}, largest=1e9)
SPEED = Kind("speed", "mm/s", {"mm/s": 1.0}, largest=1e6, smallest=1e-3)
ACCELERATION = Kind("acceleration", "mm/s^2", {"mm/s^2": 1.0}, largest=1e8, smallest=1e-3)
JERK = Kind("jerk", "mm/s^3", {"mm/s^3": 1.0}, largest=1e11, smallest=1e-3)
#: A share of a limit: written in % (bare numbers too), stored as 0..1.
PERCENT = Kind("share", "%", {"%": 0.01}, smallest=1e-6)

ALL_UNITS = ("mm", "deg", "rad", "s", "ms", "mm/s", "mm/s^2", "mm/s^3", "deg/s", "%")


_QUANTITY = re.compile(r"([+-]?(?:\d+(?:\.\d*)?|\.\d+)(?:[eE][+-]?\d+)?)\s*(.*)", re.S)


def split_quantity(text: str) -> tuple[str, str | None]:
    """``"30 mm/s"`` -> ``("30", "mm/s")``; ``"30"`` -> ``("30", None)``."""
    m = _QUANTITY.fullmatch(text.strip())
    if m is None:
        return text, None
    return m.group(1), (m.group(2).lower() or None)
