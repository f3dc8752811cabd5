"""Typed, immutable syntax nodes. Each keeps the span of source text it came from.

The parser turns text into a :class:`ProgramAst`: a flat tuple of statements, one a line,
the lines of blocks (``FOR``, ``NEXT``, ...) included; :mod:`scaractl.lang.structure`
matches the blocks. Values are still as written (expressions, numbers with their units);
:mod:`scaractl.lang.expressions` evaluates them and :mod:`scaractl.lang.semantics` checks them.
"""

from __future__ import annotations

from dataclasses import dataclass

from scaractl.errors import Span


# -- expressions --------------------------------------------------------------------------------

@dataclass(frozen=True, slots=True)
class Quantity:
    """A number as written, with its unit (``None`` when bare)."""

    value: float
    unit: str | None
    text: str
    span: Span


@dataclass(frozen=True, slots=True)
class Name:
    """A point or number by name (case-insensitive)."""

    name: str
    span: Span


@dataclass(frozen=True, slots=True)
class Here:
    """``Here``: the target of the last motion (or the start pose)."""

    span: Span


@dataclass(frozen=True, slots=True)
class CartesianLiteral:
    """``(x, y, z, phi)``: each value an expression."""

    values: tuple["Expr", ...]
    span: Span


@dataclass(frozen=True, slots=True)
class JointLiteral:
    """``J(j1, j2, j3, j4)``."""

    values: tuple["Expr", ...]
    span: Span


@dataclass(frozen=True, slots=True)
class Unary:
    """``-x``, ``+x``, ``NOT x``."""

    op: str
    operand: "Expr"
    span: Span


@dataclass(frozen=True, slots=True)
class Chain:
    """Operands joined left to right by operators of one precedence: ``a + b - c``,
    ``a * b / c``, ``a AND b``, ``a < b`` (one comparison)."""

    operands: tuple["Expr", ...]
    ops: tuple[str, ...]
    span: Span


@dataclass(frozen=True, slots=True)
class Function:
    """``sin(x)``, ``atan2(y, x)``, ``Offs(P, dx, dy, dz)``...; name lower case."""

    name: str
    args: tuple["Expr", ...]
    span: Span


@dataclass(frozen=True, slots=True)
class Member:
    """``P1.z``: one coordinate of a point."""

    base: "Expr"
    axis: str
    span: Span
    axis_span: Span


@dataclass(frozen=True, slots=True)
class Replace:
    """``P1 :Z(80)``: the point with one coordinate replaced."""

    base: "Expr"
    axis: str
    value: "Expr"
    span: Span
    axis_span: Span


@dataclass(frozen=True, slots=True)
class PalletPoint:
    """``PALLET(name, i)`` or ``PALLET(name, row, col)``: a point of a pallet."""

    name: str
    args: tuple["Expr", ...]
    span: Span
    name_span: Span


@dataclass(frozen=True, slots=True)
class Framed:
    """``target IN name``: a target written in the user frame ``name`` (motions, START)."""

    target: "Expr"
    frame: str
    span: Span
    frame_span: Span


Expr = (Quantity | Name | Here | CartesianLiteral | JointLiteral | Unary | Chain | Function
        | Member | Replace | PalletPoint | Framed)
Target = Expr


# -- statements ---------------------------------------------------------------------------------

@dataclass(frozen=True, slots=True)
class Word:
    """A bare word in a setting (``quintic``, ``righty``)."""

    text: str
    span: Span


@dataclass(frozen=True, slots=True)
class Option:
    """A per-move option ``NAME=value``; name upper case. A JUMP's ``LIMZ z`` and ``ARCH a,
    b`` are options too (``value`` of ARCH: the two expressions)."""

    name: str
    value: Expr
    span: Span


@dataclass(frozen=True, slots=True)
class Setting:
    """A modal setting: ``CYCLE``, ``PROFILE``, ``ACCEL``, ... ``START``; name upper case.

    ``at`` is the program time of ``SPEED v AT t``.
    """

    name: str
    value: Expr | Word
    span: Span
    at: Expr | None = None


@dataclass(frozen=True, slots=True)
class Assign:
    """``NAME = expr``: a point or a number."""

    name: str
    value: Expr
    span: Span
    name_span: Span


@dataclass(frozen=True, slots=True)
class Motion:
    """A motion statement: ``MOVJ``, ``MOVL``, ``MOVC``, ``SPLINE``, ``JUMP`` (targets) or
    ``WAIT``."""

    kind: str
    targets: tuple[Expr, ...]
    options: tuple[Option, ...]
    span: Span
    duration: Expr | None = None
    triggers: tuple["Trigger", ...] = ()


# -- digital I/O (scaractl/lang/signals.py) -----------------------------------------------------

@dataclass(frozen=True, slots=True)
class Trigger:
    """``DOUT(n, ON, 5 mm)`` on a motion: output ``n`` switched at a distance (or a time)
    from the move's start; a negative one counts back from its end."""

    output: Expr
    state: Word
    at: Expr
    span: Span


@dataclass(frozen=True, slots=True)
class OutputSet:
    """``DOUT n ON|OFF`` between moves."""

    output: Expr
    state: Word
    span: Span


@dataclass(frozen=True, slots=True)
class InputWait:
    """``WAIT DIN n ON|OFF [TIMEOUT t]``: the arm at rest until input ``n`` is in ``state``."""

    input: Expr
    state: Word
    timeout: Expr | None
    span: Span


@dataclass(frozen=True, slots=True)
class Pallet:
    """``PALLET name, P1, P2, P3, rows, columns``: P1 the first point, P2 the last of the
    first row, P3 the first of the last row."""

    name: str
    corners: tuple[Expr, Expr, Expr]
    rows: Expr
    columns: Expr
    span: Span
    name_span: Span


@dataclass(frozen=True, slots=True)
class CellSetting:
    """``LIMZ z``, ``ARCH a, b`` (modal, for the JUMPs after them), ``TOOL n [= (x, y, z,
    phi)]``, ``FRAME name [= (x, y, z, rot)]``; ``keyword`` upper case. ``key``: the tool's
    number or the frame's name as written (None for LIMZ, ARCH); ``values``: the expressions
    (LIMZ one, ARCH two, a definition one)."""

    keyword: str
    key: str | None
    values: tuple[Expr, ...]
    span: Span
    key_span: Span | None = None


@dataclass(frozen=True, slots=True)
class For:
    """``FOR i = a TO b [STEP k]``."""

    var: str
    start: Expr
    stop: Expr
    step: Expr | None
    span: Span
    var_span: Span


@dataclass(frozen=True, slots=True)
class BlockEnd:
    """A line that closes or splits a block: ``NEXT [i]``, ``WEND``, ``ELSE``, ``ENDIF``,
    ``ENDPROC``; ``keyword`` upper case, ``var`` the name after NEXT."""

    keyword: str
    span: Span
    var: str | None = None


@dataclass(frozen=True, slots=True)
class Condition:
    """``WHILE cond`` or ``IF cond [THEN]``."""

    keyword: str
    cond: Expr
    span: Span


@dataclass(frozen=True, slots=True)
class Proc:
    """``PROC name(a, b)``."""

    name: str
    params: tuple[Name, ...]
    span: Span
    name_span: Span


@dataclass(frozen=True, slots=True)
class Call:
    """``CALL name(args)``."""

    name: str
    args: tuple[Expr, ...]
    span: Span
    name_span: Span


@dataclass(frozen=True, slots=True)
class FileStatement:
    """``INCLUDE "file.scr"`` or ``POINTS "cell.pts"``; ``path`` without the quotes."""

    keyword: str
    path: str
    span: Span
    path_span: Span


Statement = (Setting | Assign | Motion | For | BlockEnd | Condition | Proc | Call
             | FileStatement | OutputSet | InputWait | Pallet | CellSetting)


@dataclass(frozen=True, slots=True)
class ProgramAst:
    statements: tuple[Statement, ...]
