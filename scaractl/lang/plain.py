"""Plain lines read without Lark: a strict whitelist of the commonest forms of a long program.

A CAM program is mostly lines like ``MOVL (301.250, -12.500, 50.000, 0.000) V=200``. Lark
reads one at some 100 us; this module reads the whitelisted forms with one regular expression
and builds exactly the AST nodes the grammar's parser builds (spans included; made by
:mod:`scaractl.lang.fastnodes`), some twenty times faster. The forms:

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

import re

from scaractl.errors import Source
from scaractl.lang import fastnodes as make
from scaractl.lang.grammar import grammar
from scaractl.lang.units import split_quantity

#: What :func:`read_line` answers for a blank or comment line: no statement.
BLANK = ()

_WS = r"[ \t\f\r]*+"   # what the grammar ignores between tokens (possessive: what follows
                        # never starts with one of them, and the engine keeps no choices)
_END = _WS + r"(?:[#;].*)?"   # then perhaps a comment, to the end of the line
_WORD_END = r"(?![A-Za-z0-9_])"
_MOTIONS = ("MOVL", "MOVJ")
_OPTIONS = ("VJ", "V", "ZONE", "ACC", "DEC")
_SETTINGS = ("JSPEED", "SPEED", "ZONE", "ACCEL", "DECEL", "JERK", "CYCLE")


_PATTERNS: list[re.Pattern] = []   # made at the first line read (the grammar loaded)


def _patterns() -> list[re.Pattern]:
    number = _unit_guarded(grammar().get_terminal("QUANTITY").pattern.to_regexp())
    signed = rf"(?:[+-]{_WS})?{number}"   # a signed number: a group around it
    values = rf"{_WS},{_WS}".join(f"(?P<v{k}>{signed})" for k in range(4))
    option = rf"(?i:{'|'.join(_OPTIONS)}){_WORD_END}{_WS}={_WS}{signed}"
    motion = re.compile(
        rf"{_WS}(?P<kw>(?i:{'|'.join(_MOTIONS)})){_WORD_END}{_WS}"
        rf"(?P<point>(?:(?i:J)[ \t]*)?\({_WS}{values}{_WS}\))"
        rf"(?P<opts>(?:{_WS}{option})*){_END}")
    one_option = re.compile(
        rf"{_WS}(?P<name>(?i:{'|'.join(_OPTIONS)})){_WORD_END}{_WS}={_WS}(?P<v>{signed})")
    setting = re.compile(
        rf"{_WS}(?P<kw>(?i:{'|'.join(_SETTINGS)})){_WORD_END}{_WS}(?P<v>{signed}){_END}")
    blank = re.compile(_END)
    assert [motion.groupindex[g] for g in ("point", "v0", "v1", "v2", "v3", "opts")] == [
        _POINT, *_VALUES, _OPTS] and one_option.groupindex["v"] == setting.groupindex["v"] == 2
    _PATTERNS[:] = motion, one_option, setting, blank   # twice at once (threads): the same
    return _PATTERNS


def _unit_guarded(number: str) -> str:
    """The number pattern ``number`` (the grammar's) with a look-ahead before its optional
    unit, ``(?:[ \t]*(?ai:mm|deg|...)...)?``, for the letters a unit can start with: the same
    matches, found in some three quarters of the time (most numbers have no unit, and the
    look-ahead refuses them at once). A pattern not of that form is taken as it is."""
    unit = re.search(r"\(\?:\[ \t\]\*\(\?ai:([^()]*)\)", number)
    if unit is None or number.count(unit.group(0)) != 1:
        return number
    firsts = {name.lstrip("\\")[:1] for name in unit.group(1).split("|")}
    if not all(first.isalpha() or first == "%" for first in firsts):
        return number
    letters = "".join(sorted({c for first in firsts for c in (first.lower(), first.upper())}))
    return number.replace(unit.group(0), rf"(?:(?=[ \t]*[{letters}])[ \t]*(?ai:{unit.group(1)})")


def read_line(line: str, number: int, source: Source | None = None):
    """The statement of one plain line (``number``: its line in the file), :data:`BLANK` for
    a blank or comment line, ``None`` for a line the grammar must read."""
    done, rest, _ = read_lines([line], number, source)
    return None if rest else done[0] if done else BLANK


def read_lines(lines: list[str], first: int, source: Source | None = None):
    """``(statements, rest, numbers)``: the statements of the plain lines of ``lines`` (the
    first of them line ``first`` of the file), the other lines (the grammar's) and their
    line numbers. A blank or comment line is in neither."""
    motion, one_option, setting, blank = _PATTERNS or _patterns()
    motion, one_option = motion.fullmatch, one_option.match
    setting, blank = setting.fullmatch, blank.fullmatch
    joints, cartesian, span, option = make.joints, make.cartesian, make.span, make.option
    done, rest, numbers = [], [], []
    for number, line in enumerate(lines, first):
        m = motion(line)
        if m is not None:
            regs = m.regs
            p0, end = regs[_POINT]
            point = (joints if line[p0] in "Jj" else cartesian)(
                _quantities(line, number, source, regs, _VALUES),
                span(number, p0 + 1, number, end + 1, source))
            options = ()
            pos, stop = regs[_OPTS]
            if pos < stop:
                options = []
                while pos < stop:
                    regs_o = one_option(line, pos, stop).regs   # the options the line matched
                    (value,) = _quantities(line, number, source, regs_o, _ONE)
                    n0, n1 = regs_o[1]
                    pos = end = regs_o[0][1]
                    options.append(option(line[n0:n1].upper(), value,
                                          span(number, n0 + 1, number, end + 1, source)))
                options = tuple(options)
            kw0, kw1 = regs[1]
            done.append(make.motion(line[kw0:kw1].upper(), (point,), options,
                                    span(number, kw0 + 1, number, end + 1, source)))
        elif blank(line) is not None:
            pass
        elif (m := setting(line)) is not None:
            regs = m.regs
            (value,) = _quantities(line, number, source, regs, _ONE)
            kw0, kw1 = regs[1]
            done.append(make.setting(line[kw0:kw1].upper(), value,
                                     span(number, kw0 + 1, number, regs[2][1] + 1, source)))
        else:
            rest.append(line)
            numbers.append(number)
    return done, rest, numbers


# the groups of a match: 1 the keyword or option's name, then the point, then each signed
# number (3, 4, 5, 6 in a motion; 2 in an option or a setting), then the options
_POINT, _VALUES, _OPTS, _ONE = 2, (3, 4, 5, 6), 7, (2,)
_SPACE = " \t\f\r"   # _WS's


def _quantities(line: str, number: int, source: Source | None, regs, groups) -> tuple:
    """The signed numbers of the match groups ``groups`` (``regs``: the match's), as the
    grammar's builder makes them: the sign folded into the value and kept in the text as
    written."""
    out = []
    quantity_at = make.quantity_at
    for k in groups:
        start, end = regs[k]
        token = text = line[start:end]
        sign = text[0]
        if sign == "-" or sign == "+":
            token = text[1:].lstrip(_SPACE)
        try:
            value, unit = float(token), None   # no unit: the token is the number
        except ValueError:
            digits, unit = split_quantity(token)
            value = float(digits)
        if sign == "-":
            value = -value
        out.append(quantity_at(value, unit, text, number, start + 1, end + 1, source))
    return tuple(out)
