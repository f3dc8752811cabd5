"""The SCARA cell's coordinates: user frames, pallets and tool numbers, as the expansion uses them.

* A user frame ``FRAME name = (x, y, z, rot)`` is the frame's origin in the base frame and its
  rotation about the vertical axis [deg]; a Cartesian target written in it is converted to the
  base frame at expansion (:func:`to_base`), so the planner only sees base-frame geometry.
* A pallet ``PALLET name, P1, P2, P3, rows, columns`` is a grid: P1 its first point, P2 the
  last point of its first row, P3 the first point of its last row; points count row by row from
  1 (:meth:`Pallet.point`). Its points are in the frame of the targets that use them.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from scaractl.errors import Span
from scaractl.lang.values import Point, Problem

#: Three pallet corners whose spanned area is below this share of the product of its sides'
#: lengths lie in a line (sin of the angle between the sides).
COLLINEAR = 1e-6
#: A pallet has at most this many points (rows x columns).
MAX_PALLET_POINTS = 1_000_000


@dataclass(frozen=True)
class Frame:
    """A user frame: origin (x, y, z) [mm] in the base frame, rotation ``rot`` [deg] about z."""

    name: str
    x: float
    y: float
    z: float
    rot: float

    def to_base(self, values) -> tuple[float, float, float, float]:
        """A Cartesian point (x, y, z, phi) in this frame -> the base frame."""
        x, y, z, phi = values
        c, s = math.cos(math.radians(self.rot)), math.sin(math.radians(self.rot))
        return (self.x + c * x - s * y, self.y + s * x + c * y, self.z + z, phi + self.rot)

    def from_base(self, values) -> tuple[float, float, float, float]:
        """A Cartesian point in the base frame -> this frame."""
        x, y, z, phi = values
        c, s = math.cos(math.radians(self.rot)), math.sin(math.radians(self.rot))
        dx, dy = x - self.x, y - self.y
        return (c * dx + s * dy, -s * dx + c * dy, z - self.z, phi - self.rot)


def in_frame(point: Point, frame: Frame | None, to_base: bool = True) -> Point:
    """``point`` converted between ``frame`` and the base frame (joint points never are)."""
    if frame is None or point.frame == "joint":
        return point
    return Point(point.frame, frame.to_base(point.values) if to_base
                 else frame.from_base(point.values))


def whole_number(value: float, span: Span, what: str, low: int, high: int | None = None) -> int:
    """``value`` as a whole number in [low, high], else a problem at ``span``."""
    if not (math.isfinite(value) and value == math.floor(value)):
        raise Problem.at(span, f"{what} must be a whole number, got {value:g}")
    if value < low or (high is not None and value > high):
        allowed = f"{low}..{high}" if high is not None else f">= {low}"
        raise Problem.at(span, f"{what} = {value:g} is out of range: allowed {allowed}")
    return int(value)


@dataclass(frozen=True)
class Pallet:
    """A rows x columns grid of points spanned by three corners (Cartesian, one frame)."""

    name: str
    p1: tuple[float, ...]
    p2: tuple[float, ...]
    p3: tuple[float, ...]
    rows: int
    columns: int

    @property
    def count(self) -> int:
        return self.rows * self.columns

    def point(self, row: int, column: int) -> Point:
        """The point at ``row``, ``column`` (from 1): P1 + (column - 1) / (columns - 1)
        (P2 - P1) + (row - 1) / (rows - 1) (P3 - P1), phi too."""
        u = (column - 1) / (self.columns - 1) if self.columns > 1 else 0.0
        v = (row - 1) / (self.rows - 1) if self.rows > 1 else 0.0
        return Point("cartesian", tuple(a + u * (b - a) + v * (c - a)
                                        for a, b, c in zip(self.p1, self.p2, self.p3)))


def make_pallet(name: str, corners: list[Point], spans: list[Span], rows: int,
                columns: int, span: Span) -> Pallet:
    """A checked pallet: Cartesian corners not in a line, at most MAX_PALLET_POINTS points."""
    for p, where, label in zip(corners, spans, ("P1", "P2", "P3")):
        if p.frame != "cartesian":
            raise Problem.at(where, f"PALLET {name}: corner {label} must be a Cartesian point "
                             "(x, y, z, phi), got a joint point")
    if rows * columns > MAX_PALLET_POINTS:
        raise Problem.at(span, f"PALLET {name} has {rows * columns:,} points, more than the "
                         f"{MAX_PALLET_POINTS:,} allowed")
    a, b, c = (p.values[:3] for p in corners)
    u = [y - x for x, y in zip(a, b)]
    v = [y - x for x, y in zip(a, c)]
    cross = (u[1] * v[2] - u[2] * v[1], u[2] * v[0] - u[0] * v[2], u[0] * v[1] - u[1] * v[0])
    lu, lv = math.hypot(*u), math.hypot(*v)
    if lu * lv == 0.0 or math.hypot(*cross) < COLLINEAR * lu * lv:
        raise Problem.at(span, f"PALLET {name}: its corners P1 {_xyz(a)}, P2 {_xyz(b)} and P3 "
                         f"{_xyz(c)} lie in a line: they span no grid",
                         "P1 is the first point, P2 the last of the first row, P3 the first "
                         "of the last row")
    return Pallet(name, corners[0].values, corners[1].values, corners[2].values, rows, columns)


def _xyz(values) -> str:
    return "(" + ", ".join(f"{v:g}" for v in values) + ")"
