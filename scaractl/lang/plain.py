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

import re

from scaractl.errors import Source
from scaractl.lang import fastnodes as make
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
        p0, end = regs[_POINT]
        point = (make.joints if regs[_POINT + 1][0] >= 0 else make.cartesian)(
            _quantities(line, number, source, regs, _VALUES),
            make.span(number, p0 + 1, number, end + 1, source))
        options = ()
        pos, stop = regs[_OPTS]
        if pos < stop:
            options = []
            while pos < stop:
                o = one_option.match(line, pos, stop)
                if o is None:   # pragma: no cover - the whole line matched these options
                    return None
                regs_o = o.regs
                (value,) = _quantities(line, number, source, regs_o, _ONE)
                n0, n1 = regs_o[1]
                pos = end = regs_o[0][1]
                options.append(make.option(line[n0:n1].upper(), value,
                                           make.span(number, n0 + 1, number, end + 1, source)))
            options = tuple(options)
        kw0, kw1 = regs[1]
        return make.motion(line[kw0:kw1].upper(), (point,), options,
                           make.span(number, kw0 + 1, number, end + 1, source))
    if blank.fullmatch(line) is not None:
        return BLANK
    m = setting.fullmatch(line)
    if m is not None:
        regs = m.regs
        (value,) = _quantities(line, number, source, regs, _ONE)
        kw0, kw1 = regs[1]
        return make.setting(line[kw0:kw1].upper(), value,
                            make.span(number, kw0 + 1, number, regs[2][1] + 1, source))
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
    quantity, span = make.quantity, make.span
    for k in starts:
        start, end = regs[k]
        q0, q1 = regs[k + 2]
        token = line[q0:q1]
        try:
            value, unit = float(token), None   # no unit: the token is the number
        except ValueError:
            digits, unit = split_quantity(token)
            value = float(digits)
        if q0 != start:   # signed
            if line[start] == "-":
                value = -value
            token = line[start:end]
        out.append(quantity(value, unit, token, span(number, start + 1, number, end + 1, source)))
    return tuple(out)
