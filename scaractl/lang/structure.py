"""Flat statements -> blocks: each FOR meets its NEXT, WHILE its WEND, IF its ELSE and ENDIF,
PROC its ENDPROC, within one file.

The grammar keeps every statement on a line of its own (so any line can be parsed alone);
this pass matches them. Unmatched lines are errors naming both lines; all are reported.
"""

from __future__ import annotations

from dataclasses import dataclass

from scaractl.errors import Diagnostic
from scaractl.lang import ast
from scaractl.lang.values import Problem

#: Blocks nest at most this deep (FOR in WHILE in IF ...): deeper is an error.
MAX_DEPTH = 32

_OPENS = {"FOR": "NEXT", "WHILE": "WEND", "IF": "ENDIF", "PROC": "ENDPROC"}


@dataclass(frozen=True)
class Loop:
    """``FOR ... NEXT``."""

    head: ast.For
    body: tuple
    end: ast.BlockEnd


@dataclass(frozen=True)
class WhileLoop:
    head: ast.Condition
    body: tuple
    end: ast.BlockEnd


@dataclass(frozen=True)
class Branch:
    """``IF ... [ELSE ...] ENDIF``."""

    head: ast.Condition
    then: tuple
    otherwise: tuple
    end: ast.BlockEnd


@dataclass(frozen=True)
class Procedure:
    head: ast.Proc
    body: tuple
    end: ast.BlockEnd


Block = Loop | WhileLoop | Branch | Procedure


def _keyword(st) -> str | None:
    if isinstance(st, ast.For):
        return "FOR"
    if isinstance(st, ast.Condition):
        return st.keyword
    if isinstance(st, ast.Proc):
        return "PROC"
    return None


def _title(st) -> str:
    if isinstance(st, ast.For):
        return f"FOR {st.var}"
    if isinstance(st, ast.Proc):
        return f"PROC {st.name}"
    return _keyword(st)


class _Open:
    """A block being read: its head, its statements so far, and an ELSE if one came."""

    __slots__ = ("head", "body", "otherwise", "else_")

    def __init__(self, head) -> None:
        self.head, self.body, self.otherwise, self.else_ = head, [], [], None

    def add(self, node) -> None:
        (self.otherwise if self.else_ is not None else self.body).append(node)


def structure(statements) -> tuple:
    """The statements of one file as a tuple of statements and blocks.

    Raises :class:`Problem` with every unmatched line (and every PROC, INCLUDE or POINTS
    inside a block)."""
    found: list[Diagnostic] = []
    top: list = []
    stack: list[_Open] = []

    def add(node) -> None:
        (stack[-1].add if stack else top.append)(node)

    for st in statements:
        opener = _keyword(st)
        if opener is not None:
            if stack and opener == "PROC":
                found.append(Diagnostic(f"PROC {st.name} inside {_title(stack[-1].head)} (line "
                                        f"{stack[-1].head.span.line}): a PROC is defined at the "
                                        "top level of a file", st.span))
            elif len(stack) == MAX_DEPTH:     # once, where the depth is crossed
                found.append(Diagnostic(f"blocks nest more than {MAX_DEPTH} deep here", st.span,
                                        "move the inner part into a PROC"))
            stack.append(_Open(st))
            continue
        if isinstance(st, ast.FileStatement) and stack:
            head = stack[-1].head
            found.append(Diagnostic(f"{st.keyword} inside {_title(head)} (line {head.span.line}): "
                                    f"{st.keyword} belongs at the top level of a file", st.span))
            continue
        if not isinstance(st, ast.BlockEnd):
            add(st)
            continue
        closed = _close(st, stack, found)
        if closed is not None:
            add(closed)
    for block in reversed(stack):
        head = block.head
        want = _OPENS[_keyword(head)]
        found.append(Diagnostic(f"{_title(head)} has no {want}", head.span,
                                f"close it with {want} before the end of the file"))
    if found:
        raise Problem(sorted(found, key=lambda d: (d.span.line, d.span.column)))
    return tuple(top)


def _close(end: ast.BlockEnd, stack: list[_Open], found: list[Diagnostic]):
    """The block that ``end`` closes (or None: ELSE, or an error recorded)."""
    word = end.keyword
    if not stack:
        opener = {"NEXT": "FOR", "WEND": "WHILE", "ELSE": "IF", "ENDIF": "IF",
                  "ENDPROC": "PROC"}[word]
        found.append(Diagnostic(f"{word} without {opener}", end.span,
                                f"no {opener} is open here"))
        return None
    block = stack[-1]
    head = block.head
    opened = _keyword(head)
    if word == "ELSE":
        if opened != "IF":
            found.append(Diagnostic(f"ELSE inside {_title(head)} (line {head.span.line}): ELSE "
                                    "belongs to an IF", end.span))
        elif block.else_ is not None:
            found.append(Diagnostic(f"a second ELSE for the IF of line {head.span.line}", end.span,
                                    f"its ELSE is at line {block.else_.span.line}"))
        else:
            block.else_ = end
        return None
    if _OPENS[opened] != word:
        found.append(Diagnostic(f"{word} cannot close {_title(head)} (line {head.span.line}): "
                                f"it needs {_OPENS[opened]}", end.span))
        if not any(_OPENS[_keyword(b.head)] == word for b in stack):
            return None
        while _OPENS[_keyword(stack[-1].head)] != word:   # close the blocks left open
            inner = stack.pop().head
            found.append(Diagnostic(f"{_title(inner)} has no {_OPENS[_keyword(inner)]}",
                                    inner.span, f"{word} at line {end.span.line} closes an "
                                    "outer block"))
        block = stack[-1]
        head = block.head
    stack.pop()
    if word == "NEXT" and end.var is not None and end.var.upper() != head.var.upper():
        found.append(Diagnostic(f"NEXT {end.var} does not match FOR {head.var} (line "
                                f"{head.span.line})", end.span))
    if word == "NEXT":
        return Loop(head, tuple(block.body), end)
    if word == "WEND":
        return WhileLoop(head, tuple(block.body), end)
    if word == "ENDIF":
        return Branch(head, tuple(block.body), tuple(block.otherwise), end)
    return Procedure(head, tuple(block.body), end)
