"""The values a program computes with, and their checks at the places they are used.

* :class:`Number`: a value in the internal unit of its dimension (a bare number as written).
* :class:`Point`: a Cartesian ``(x, y, z [mm], phi [deg])`` or joint ``(j1, j2 [deg],
  j3 [mm], j4 [deg])`` point, every coordinate within the range of its kind.
* :class:`Measured`: a number where a statement uses it, knowing where and how it was written
  (for the messages).
* :class:`Problem`: what is wrong, as diagnostics at source spans.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from scaractl.errors import Diagnostic, Span
from scaractl.lang import units as u

CARTESIAN_AXES = (("x", u.LENGTH), ("y", u.LENGTH), ("z", u.LENGTH), ("phi", u.ANGLE))
JOINT_AXES = (("j1", u.ANGLE), ("j2", u.ANGLE), ("j3", u.LENGTH), ("j4", u.ANGLE))


def axes_of(frame: str):
    return JOINT_AXES if frame == "joint" else CARTESIAN_AXES


class Problem(Exception):
    """One or more diagnostics about values of one statement."""

    def __init__(self, diagnostics: list[Diagnostic]) -> None:
        super().__init__(diagnostics[0].message if diagnostics else "")
        self.diagnostics = diagnostics

    @classmethod
    def at(cls, span: Span | None, message: str, hint: str | None = None) -> "Problem":
        return cls([Diagnostic(message, span, hint)])


def gather(*steps):
    """Run each step (a function of no arguments); their problems together, or their results."""
    results, found = [], []
    for step in steps:
        try:
            results.append(step())
        except Problem as problem:
            found += problem.diagnostics
    if found:
        raise Problem(found)
    return results


@dataclass(frozen=True, slots=True)
class Number:
    """``value`` in the internal unit of ``dim`` (mm, deg, s, shares 0..1); bare: as written."""

    value: float
    dim: u.Dim = u.BARE

    def describe(self) -> str:
        unit = u.dim_text(self.dim)
        shown = self.value * 100 if unit == "%" else self.value
        return f"{shown:.6g}" + (f" {unit}" if unit else "")


@dataclass(frozen=True, slots=True)
class Point:
    frame: str                                   # "cartesian" | "joint"
    values: tuple[float, float, float, float]

    def describe(self) -> str:
        inner = ", ".join(f"{v:.6g}" for v in self.values)
        return f"J({inner})" if self.frame == "joint" else f"({inner})"


def kind_name(value) -> str:
    if isinstance(value, Point):
        return "a joint point" if value.frame == "joint" else "a Cartesian point"
    return "a number"


class Measured:
    """A number as a statement uses it: its value, and the span and text it was written as.

    ``text`` is the source as written; for a computed value it adds the result
    (``V0 * 2 (= 60 mm/s)``)."""

    __slots__ = ("value", "dim", "span", "node", "source")

    def __init__(self, number: Number, node, source) -> None:
        self.value, self.dim, self.span, self.node, self.source = (
            number.value, number.dim, node.span, node, source)

    @property
    def literal(self) -> bool:
        return hasattr(self.node, "unit")

    @property
    def text(self) -> str:
        if self.literal:
            return self.node.text
        return f"{self.source.text_of(self.span)} (= {Number(self.value, self.dim).describe()})"

    @property
    def unit(self) -> str:
        if self.literal and self.node.unit:
            return self.node.unit
        return u.dim_text(self.dim)


def shown(text: str, most: int = 32) -> str:
    """``text`` as a message shows it: a number of hundreds of digits by its ends and length."""
    return text if len(text) <= most else f"{text[:12]}...{text[-8:]} ({len(text)} characters)"


def written(what: str, text: str) -> str:
    """A value as the program states it: ``ACC=1e308``, ``ACCEL 1e308``, ``x = 1e12``."""
    text = shown(text)
    if what.endswith("="):
        return what + text
    return f"{what} = {text}" if what.islower() else f"{what} {text}"


def in_kind(m: Measured, kind: u.Kind, what: str) -> float:
    """``m`` in the internal unit of ``kind``; errors name the quantity, the units, the range."""
    if m.dim == u.BARE:
        v = m.value * u.bare_factor(kind.dim)
    elif m.dim == kind.dim:
        v = m.value
    else:
        raise Problem.at(m.span, f"{what} is a {kind.name}: unit '{m.unit}' does not fit",
                         f"{what} accepts {kind.accepts()} (a bare number is {kind.default})")
    if not math.isfinite(m.node.value if m.literal else m.value):   # as written: 1e999
        raise Problem.at(m.span, f"{what} must be a finite number, got {shown(m.text)!r}")
    if not abs(v) <= kind.largest:
        raise Problem.at(m.span, f"{written(what, m.text)} is beyond any arm: allowed "
                         f"magnitudes are up to {kind.largest:g} {kind.default}")
    return v


def within_range(values, frame: str, span: Span, text: str) -> None:
    """Every coordinate of a computed point within its kind's range."""
    for v, (axis, kind) in zip(values, axes_of(frame)):
        if not abs(v) <= kind.largest:
            raise Problem.at(span, f"{axis} of {text} = {v:.6g} {kind.default} is beyond any "
                             f"arm: allowed magnitudes are up to {kind.largest:g} {kind.default}")
