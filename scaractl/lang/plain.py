"""Plain lines read without Lark: a strict whitelist of the commonest forms of a long program.

A CAM program is mostly lines like ``MOVL (301.250, -12.500, 50.000, 0.000) V=200``. Lark
reads one at some 100 us; this module reads the whitelisted forms with one regular expression
and builds exactly the AST nodes the grammar's parser builds (spans included), some ten
times faster. The forms:

- a blank line or a comment alone (no statement);
- ``MOVL`` or ``MOVJ`` with one point ``(a, b, c, d)`` or ``J(a, b, c, d)`` of four signed
  numbers (units allowed), then options ``V=``, ``VJ=``, ``ZONE=``, ``ACC=``, ``DEC=`` with
  a signed number each, then an optional comment;
- a setting ``SPEED``, ``JSPEED``, ``ZONE``, ``ACCEL``, ``DECEL``, ``JERK`` or ``CYCLE`` with
  one signed number (no ``AT``), then an optional comment.

Every other line, and every line of these statements written in any other way (a name, an
expression, an unknown option, a fifth value, trailing text...), is left to the grammar
(:mod:`scaractl.lang.parser`): :func:`read_line` answers ``None`` for it. The grammar stays
the language's one definition; tests/test_lang_plain.py checks on generated lines near the
whitelist's edges that every line read here gives the grammar's AST, and that every line
refused here is one the grammar reads otherwise or refuses. The number format is the
grammar's own ``QUANTITY`` terminal, taken from it.
"""

from __future__ import annotations

import dataclasses
import re

from scaractl.errors import Source, Span
from scaractl.lang import ast
from scaractl.lang.units import split_quantity

#: What :func:`read_line` answers for a blank or comment line: no statement.
BLANK = ()

_WS = r"[ \t\f\r]*"           # what the grammar ignores between tokens
_END = _WS + r"(?:[#;].*)?"   # then perhaps a comment, to the end of the line
_WORD_END = r"(?![A-Za-z0-9_])"
_MOTIONS = ("MOVL", "MOVJ")
_OPTIONS = ("VJ", "V", "ZONE", "ACC", "DEC")
_SETTINGS = ("JSPEED", "SPEED", "ZONE", "ACCEL", "DECEL", "JERK", "CYCLE")


_PATTERNS: list[re.Pattern] = []   # made at the first line read (the grammar loaded)


def _patterns() -> list[re.Pattern]:
    from scaractl.lang.parser import grammar

    number = grammar().get_terminal("QUANTITY").pattern.to_regexp()

    def signed(k: str) -> str:   # a signed number: its whole text and the number's token
        return rf"(?P<s{k}>(?P<g{k}>[+-]{_WS})?(?P<q{k}>{number}))"

    values = rf"{_WS},{_WS}".join(signed(str(k)) for k in range(4))
    option = rf"(?i:{'|'.join(_OPTIONS)}){_WORD_END}{_WS}={_WS}(?:[+-]{_WS})?{number}"
    motion = re.compile(
        rf"{_WS}(?P<kw>(?i:{'|'.join(_MOTIONS)})){_WORD_END}{_WS}"
        rf"(?P<point>(?P<j>(?i:J)[ \t]*)?\({_WS}{values}{_WS}\))"
        rf"(?P<opts>(?:{_WS}{option})*){_END}")
    one_option = re.compile(
        rf"{_WS}(?P<name>(?i:{'|'.join(_OPTIONS)})){_WORD_END}{_WS}={_WS}{signed('0')}")
    setting = re.compile(
        rf"{_WS}(?P<kw>(?i:{'|'.join(_SETTINGS)})){_WORD_END}{_WS}{signed('0')}{_END}")
    blank = re.compile(_END)
    assert [motion.groupindex[g] for g in ("point", "s0", "s1", "s2", "s3", "opts")] == [
        _POINT, *_VALUES, _OPTS] and one_option.groupindex["s0"] == setting.groupindex["s0"] == 2
    _PATTERNS[:] = motion, one_option, setting, blank   # twice at once (threads): the same
    return _PATTERNS


def read_line(line: str, number: int, source: Source | None = None):
    """The statement of one plain line (``number``: its line in the file), :data:`BLANK` for
    a blank or comment line, ``None`` for a line the grammar must read."""
    motion, one_option, setting, blank = _PATTERNS or _patterns()
    m = motion.fullmatch(line)
    if m is not None:
        regs = m.regs
        values = _quantities(line, number, source, regs, _VALUES)
        p0, end = regs[_POINT]
        point = (_make_joints if regs[_POINT + 1][0] >= 0 else _make_cartesian)(
            values, _span(number, p0 + 1, number, end + 1, source))
        options = []
        pos, stop = regs[_OPTS]
        while pos < stop:
            o = one_option.match(line, pos, stop)
            if o is None:   # pragma: no cover - the whole line matched these options
                return None
            regs_o = o.regs
            (value,) = _quantities(line, number, source, regs_o, _ONE)
            options.append(ast.Option(o.group(1).upper(), value, _span(
                number, regs_o[1][0] + 1, number, regs_o[0][1] + 1, source)))
            pos = end = regs_o[0][1]
        kw0, kw1 = regs[1]
        return _make_motion(kind=line[kw0:kw1].upper(), targets=(point,), options=tuple(options),
                            span=_span(number, regs[1][0] + 1, number, end + 1, source))
    if blank.fullmatch(line) is not None:
        return BLANK
    m = setting.fullmatch(line)
    if m is not None:
        regs = m.regs
        (value,) = _quantities(line, number, source, regs, _ONE)
        return ast.Setting(m.group(1).upper(), value,
                           _span(number, regs[1][0] + 1, number, regs[2][1] + 1, source))
    return None


# the groups of a match: 1 the keyword or option's name, then the point and its J, then per
# signed number three groups (its text, its sign, its number's token: 4, 7, 10, 13 in a
# motion; 2 in an option or a setting), then the options
_POINT, _VALUES, _OPTS, _ONE = 2, (4, 7, 10, 13), 16, (2,)


def _quantities(line: str, number: int, source: Source | None, regs, starts) -> tuple:
    """The signed numbers whose groups start at ``starts`` (``regs``: a match's), as the
    grammar's builder makes them: the sign folded into the value and kept in the text as
    written."""
    out = []
    for k in starts:
        q0, q1 = regs[k + 2]
        token = line[q0:q1]
        try:
            value, unit = float(token), None   # no unit: the token is the number
        except ValueError:
            digits, unit = split_quantity(token)
            value = float(digits)
        start, end = regs[k]
        if regs[k + 1][0] >= 0:   # signed
            if line[start] == "-":
                value = -value
            token = line[start:end]
        out.append(_make_quantity(value, unit, token,
                                  _span(number, start + 1, number, end + 1, source)))
    return tuple(out)


# -- nodes made fast ---------------------------------------------------------------------------
# A frozen dataclass's __init__ is a Python call that sets each field through
# object.__setattr__, some 0.7 us a node; a plain move line makes a dozen. The nodes of a
# move (Span, Quantity, the point, Motion) are made by setting the same fields on a new
# object without the call: the same object, as small (its fields stay inline, no __dict__
# is made), made in half the time; the differential test compares them with the grammar's.
# Should a class change (its fields, a __post_init__), its own constructor is used (a Motion
# is made with keywords: a field added with a default takes its default).

_new = object.__new__
_set = object.__setattr__


def _fast_span(line, column, end_line, end_column, source):
    span = _new(Span)
    _set(span, "line", line)
    _set(span, "column", column)
    _set(span, "end_line", end_line)
    _set(span, "end_column", end_column)
    _set(span, "source", source)
    return span


def _fast_quantity(value, unit, text, span):
    quantity = _new(ast.Quantity)
    _set(quantity, "value", value)
    _set(quantity, "unit", unit)
    _set(quantity, "text", text)
    _set(quantity, "span", span)
    return quantity


def _fast_point(cls):
    def make(values, span):
        point = _new(cls)
        _set(point, "values", values)
        _set(point, "span", span)
        return point
    return make


def _fast_motion(kind, targets, options, span):
    motion = _new(ast.Motion)
    _set(motion, "kind", kind)
    _set(motion, "targets", targets)
    _set(motion, "options", options)
    _set(motion, "span", span)
    _set(motion, "duration", None)
    _set(motion, "triggers", ())
    return motion


def _maker(cls, fast, names: tuple[str, ...]):
    same = (tuple(f.name for f in dataclasses.fields(cls)) == names
            and not hasattr(cls, "__post_init__"))
    return fast if same else cls


_span = _maker(Span, _fast_span, ("line", "column", "end_line", "end_column", "source"))
_make_quantity = _maker(ast.Quantity, _fast_quantity, ("value", "unit", "text", "span"))
_make_cartesian = _maker(ast.CartesianLiteral, _fast_point(ast.CartesianLiteral), ("values", "span"))
_make_joints = _maker(ast.JointLiteral, _fast_point(ast.JointLiteral), ("values", "span"))
_make_motion = _maker(ast.Motion, _fast_motion, ("kind", "targets", "options", "span", "duration",
                                                  "triggers"))
