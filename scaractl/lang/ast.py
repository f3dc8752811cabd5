"""Typed, immutable syntax nodes. Each keeps the span of source text it came from.

The parser turns text into a :class:`ProgramAst`; nothing downstream sees a Lark tree.
Values are still as written (number and unit); :mod:`scaractl.lang.semantics` resolves them.
"""

from __future__ import annotations

from dataclasses import dataclass

from scaractl.errors import Span


@dataclass(frozen=True)
class Quantity:
    """A number as written, with its unit (``None`` when bare)."""

    value: float
    unit: str | None
    text: str
    span: Span


@dataclass(frozen=True)
class Word:
    """A bare word in a setting (``quintic``, ``righty``)."""

    text: str
    span: Span


@dataclass(frozen=True)
class PointRef:
    name: str
    span: Span


@dataclass(frozen=True)
class CartesianLiteral:
    """``(x, y, z, phi)``."""

    values: tuple[Quantity, ...]
    span: Span


@dataclass(frozen=True)
class JointLiteral:
    """``J(j1, j2, j3, j4)``."""

    values: tuple[Quantity, ...]
    span: Span


Target = PointRef | CartesianLiteral | JointLiteral


@dataclass(frozen=True)
class Option:
    """A per-move option ``NAME=value``; name upper case."""

    name: str
    value: Quantity
    span: Span


@dataclass(frozen=True)
class Setting:
    """A modal setting: ``CYCLE``, ``PROFILE``, ``ACCEL``, ... ``START``; name upper case.

    ``at`` is the program time of ``SPEED v AT t``.
    """

    name: str
    value: Quantity | Word | Target
    span: Span
    at: Quantity | None = None


@dataclass(frozen=True)
class PointDef:
    name: str
    target: Target
    span: Span
    name_span: Span


@dataclass(frozen=True)
class Motion:
    """A motion statement: ``MOVJ``, ``MOVL``, ``MOVC``, ``SPLINE`` (targets) or ``WAIT``."""

    kind: str
    targets: tuple[Target, ...]
    options: tuple[Option, ...]
    span: Span
    duration: Quantity | None = None


Statement = Setting | PointDef | Motion


@dataclass(frozen=True)
class ProgramAst:
    statements: tuple[Statement, ...]
