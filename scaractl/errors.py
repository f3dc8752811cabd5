"""One error base class for everything scaractl reports to a user.

* :class:`ProgramError`: the program is wrong (syntax, names, units, ranges,
  reachability, limits). It carries one or more :class:`Diagnostic` s, each with a
  source span. Exit code 2; 3 when one of them is a file the program names (INCLUDE,
  POINTS) that could not be read (code :data:`FILE_UNREADABLE`).
* :class:`FileAccessError`: a file could not be read or written. Exit code 3.
* :class:`ScaraError` itself: anything else the library refuses to do. Exit code 1.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass, field
from pathlib import Path


EXIT_OK = 0
EXIT_OTHER = 1
EXIT_PROGRAM = 2
EXIT_FILE = 3
#: The code of a diagnostic about a file a program names that could not be read (exit 3).
FILE_UNREADABLE = "file-unreadable"
#: A program's errors shown in full in its message; the count of the rest follows.
ERRORS_SHOWN = 50


@dataclass(frozen=True)
class Source:
    """A program text and the file it was read from (an INCLUDEd file, a points file)."""

    path: str | None
    text: str = field(repr=False)


@dataclass(frozen=True, slots=True)
class Span:
    """A range of source text: 1-based line and column, end column exclusive.

    ``source``: the file the span lies in when it is not the program's own (an INCLUDEd
    file); diagnostics at such a span name that file and show its line."""

    line: int
    column: int
    end_line: int
    end_column: int
    source: Source | None = field(default=None, compare=False, repr=False)

    @classmethod
    def point(cls, line: int, column: int, width: int = 1) -> "Span":
        return cls(line, column, line, column + max(width, 1))


class ScaraError(Exception):
    """Base of every error scaractl raises on purpose."""

    exit_code = EXIT_OTHER


class FileAccessError(ScaraError):
    """A file could not be read or written."""

    exit_code = EXIT_FILE


class GeometryError(ScaraError):
    """A path cannot be built (collinear arc points, a corner too sharp to blend...)."""


class PlanningError(ScaraError):
    """The planner could not honour a request (never a user's typo: a limit).

    ``section``: the index of the speed section it concerns, if one (the trajectory builder
    turns it into the line of the move)."""

    def __init__(self, message: str, section: int | None = None) -> None:
        super().__init__(message)
        self.section = section


#: The most characters of a source line a diagnostic shows [characters].
SHOWN = 120


@dataclass(frozen=True)
class Diagnostic:
    """One message about one place of a program."""

    message: str
    span: Span | None
    hint: str | None = None
    severity: str = "error"
    code: str | None = None      # its kind: a note's change ("zone-reduced", ...), a plan's
                                 # error ("target-unreachable", ...: motion.pieces.ERROR_CODES)

    def render(self, path: str | Path | None, source: str | None) -> str:
        """``file:line:col: error: message``, the source line and a caret under the span (of a
        line longer than SHOWN characters, the SHOWN around the span's start)."""
        if self.span is not None and self.span.source is not None:
            path, source = self.span.source.path, self.span.source.text
        where = str(path) if path is not None else "<program>"
        if self.span is None:
            return f"{where}: {self.severity}: {self.message}" + (
                f"\n  hint: {self.hint}" if self.hint else ""
            )
        out = [f"{where}:{self.span.line}:{self.span.column}: {self.severity}: {self.message}"]
        lines = source_lines(source) if source is not None else []
        if 0 < self.span.line <= len(lines):
            text = lines[self.span.line - 1].expandtabs(1)
            start = self.span.column - 1
            end = self.span.end_column - 1 if self.span.end_line == self.span.line else len(text)
            width = max(1, min(end, max(len(text), start + 1)) - start)
            if len(text) > SHOWN:        # a long line: the part around the span, marked "..."
                lo = max(0, min(start - SHOWN // 4, len(text) - SHOWN))
                hi = lo + SHOWN
                head, tail = ("..." if lo else ""), ("..." if hi < len(text) else "")
                text = head + text[lo:hi] + tail
                width = max(1, min(width, hi - start))
                start += len(head) - lo
            out.append("  " + text)
            out.append("  " + " " * start + "^" * width)
        if self.hint:
            out.append(f"  hint: {self.hint}")
        return "\n".join(out)


def repeated(d: Diagnostic, more: int) -> Diagnostic:
    """``d`` told it came ``more`` more times (in other passes of a loop, calls of a PROC)."""
    if not more:
        return d
    return Diagnostic(f"{d.message} (and {more} more time{'s' if more > 1 else ''})", d.span,
                      d.hint, d.severity, d.code)


def folded(diagnostics: list[Diagnostic]) -> list[Diagnostic]:
    """``diagnostics`` with those at one place (the same span of the same file: a move made
    again by each pass of a loop or call of a PROC) folded into the first, which names its
    pass or call and how many more times it came, as the compiler reports its own."""
    found: dict[tuple, list] = {}
    for d in diagnostics:
        key = (id(d.span.source), d.span) if d.span is not None else (None, d.message)
        if key in found:
            found[key][1] += 1
        else:
            found[key] = [d, 0]
    return [repeated(d, more) for d, more in found.values()]


@functools.lru_cache(maxsize=4)
def source_lines(source: str) -> list[str]:
    """``source``'s lines, split once for all that quote it (a program with an error or an
    output switch on each of its lines would otherwise split its text once per line)."""
    return source.splitlines()


@dataclass
class ProgramError(ScaraError):
    """The program is wrong: one or more diagnostics, each naming a source span."""

    diagnostics: list[Diagnostic]
    path: str | Path | None = None
    source: str | None = field(default=None, repr=False)

    @property
    def exit_code(self) -> int:
        """2; 3 if a file the program names could not be read (the README's table)."""
        return EXIT_FILE if any(d.code == FILE_UNREADABLE for d in self.diagnostics) \
            else EXIT_PROGRAM

    def __post_init__(self) -> None:
        super().__init__(self.render())

    @classmethod
    def at(cls, span: Span | None, message: str, hint: str | None = None, **kw) -> "ProgramError":
        return cls([Diagnostic(message, span, hint)], **kw)

    def located(self, path: str | Path | None, source: str | None) -> "ProgramError":
        """The same error, told which file and text it is about."""
        return ProgramError(self.diagnostics, path if path is not None else self.path,
                            source if source is not None else self.source)

    def render(self) -> str:
        """The first :data:`ERRORS_SHOWN` diagnostics, then how many more there are
        (``check --json`` lists them all)."""
        shown = [d.render(self.path, self.source) for d in self.diagnostics[:ERRORS_SHOWN]]
        more = len(self.diagnostics) - ERRORS_SHOWN
        if more > 0:
            shown.append(f"... and {more} more errors (scaractl check --json lists them all)")
        return "\n".join(shown)

    def __str__(self) -> str:
        return self.render()
