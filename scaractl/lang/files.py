"""A program's files: the program, the files it INCLUDEs and its POINTS files, each parsed and
structured once.

INCLUDE and POINTS name a file relative to the file that names them. A program that was not
read from a file (text given directly, a queue of the online interpolator) has no directory:
there both are errors unless the caller names a ``base`` directory. Include cycles, a chain
deeper than :data:`MAX_INCLUDE_DEPTH` and more than :data:`MAX_FILES` files are refused.
"""

from __future__ import annotations

import os
from dataclasses import dataclass, field, replace
from pathlib import Path

from scaractl.errors import FILE_UNREADABLE, Diagnostic, FileAccessError, ProgramError, Source, Span
from scaractl.inputs import read_file
from scaractl.lang import ast
from scaractl.lang.parser import parse
from scaractl.lang.reading import decode
from scaractl.lang.structure import structure
from scaractl.lang.values import Problem

MAX_INCLUDE_DEPTH = 16
MAX_FILES = 256


@dataclass
class SourceFile:
    """One file's text; ``source`` is None for the program's own file (its spans carry none)."""

    path: str | None
    text: str
    source: Source | None = None
    _lines: list[str] | None = field(default=None, repr=False)
    first_line: int = 1        # the number of its first line (a later piece of an online queue)

    def text_of(self, span: Span) -> str:
        """The source text of ``span`` (to the end of its first line if it runs on)."""
        if self._lines is None:
            self._lines = self.text.splitlines()
        index = span.line - self.first_line
        if not 0 <= index < len(self._lines):
            return "?"
        line = self._lines[index]
        end = span.end_column - 1 if span.end_line == span.line else len(line)
        return line[span.column - 1:end]

    def where(self) -> str:
        return self.path or "<program>"


@dataclass
class Unit:
    """A parsed, structured file and the files its top-level INCLUDE / POINTS name
    (by ``id`` of the statement)."""

    file: SourceFile
    body: tuple
    included: dict[int, "Unit"] = field(default_factory=dict)
    points: dict[int, "Unit"] = field(default_factory=dict)

    def files(self) -> tuple[str, ...]:
        """The paths of every file this one INCLUDEs or reads POINTS from, recursively."""
        out: list[str] = []
        for child in (*self.included.values(), *self.points.values()):
            out += [child.file.path, *child.files()]
        return tuple(dict.fromkeys(p for p in out if p))


def is_file_path(path) -> bool:
    return path is not None and not str(path).startswith("<") and str(path) != "-"


def load_units(text: str, path, base: Path | None, progress=None,
               first_line: int = 1) -> Unit:
    """The program ``text`` (read from ``path``) and every file it names, recursively; its
    lines numbered from ``first_line``. Raises :class:`ProgramError` with every problem of
    every file. ``progress(phase, done, total)``: told the lines parsed of ``text``
    (:func:`scaractl.lang.compile_program`)."""
    loader = _Loader()
    main = SourceFile(str(path) if path is not None else None, text, first_line=first_line)
    unit = loader.unit(main, base, (), progress)
    if loader.diagnostics:
        raise ProgramError(loader.diagnostics)
    return unit


def _parse_unit(file: SourceFile, progress=None) -> tuple:
    told = None if progress is None else (lambda done, total: progress("parsing", done, total))
    return structure(parse(file.text, file.source, progress=told,
                           first_line=file.first_line).statements)


class _Loader:
    def __init__(self) -> None:
        self.diagnostics: list[Diagnostic] = []
        self.cache: dict[str, SourceFile] = {}

    def unit(self, file: SourceFile, base: Path | None, chain: tuple[str, ...],
             progress=None) -> Unit:
        try:
            body = _parse_unit(file, progress)
        except (ProgramError, Problem) as error:
            self.diagnostics += error.diagnostics
            return Unit(file, ())
        unit = Unit(file, body)
        for st in body:
            if isinstance(st, ast.FileStatement):
                child = self.named(st, file, base, chain)
                if child is not None:
                    (unit.included if st.keyword == "INCLUDE" else unit.points)[id(st)] = child
        return unit

    def named(self, st: ast.FileStatement, file: SourceFile, base: Path | None,
              chain: tuple[str, ...]) -> Unit | None:
        def fail(message: str, hint: str | None = None, code: str | None = None) -> None:
            self.diagnostics.append(Diagnostic(message, st.path_span, hint, code=code))

        if base is None:
            return fail(f"{st.keyword} needs the program's own file to find {st.path!r} (this "
                        "program was not read from a file)",
                        "run the program from its file")
        if not st.path:
            return fail(f"{st.keyword} needs a file name")
        target = base / st.path
        key = os.path.realpath(target)
        if st.keyword == "INCLUDE" and key in chain:
            names = " -> ".join(os.path.basename(c) for c in (*chain, key))
            return fail(f"INCLUDE cycle: {names}", "a file may not include itself, even through "
                        "others")
        if len(chain) >= MAX_INCLUDE_DEPTH:
            return fail(f"INCLUDE nests more than {MAX_INCLUDE_DEPTH} files deep")
        child = self.cache.get(key)
        if child is None:
            if len(self.cache) >= MAX_FILES:
                return fail(f"a program may read at most {MAX_FILES} files")
            try:
                text = decode(read_file(target))
            except FileAccessError as error:
                return fail(f"{st.keyword} file {st.path!r}: {error}", code=FILE_UNREADABLE)
            except ProgramError as error:
                d = error.diagnostics[0]
                return fail(f"{st.keyword} file {st.path!r}, line {d.span.line}: {d.message}")
            shown = os.path.normpath(target)       # as the program's own path is shown
            child = SourceFile(shown, text, Source(shown, text))
            self.cache[key] = child
        if st.keyword == "POINTS":
            return Unit(child, _points_of(child, self.diagnostics))
        before = len(self.diagnostics)
        unit = self.unit(child, target.parent, (*chain, key))
        # the file's own problems (its syntax errors) name the INCLUDE that read it, outermost
        # first, as the expansion names its loops and calls
        frame = f"INCLUDE {st.path!r} ({os.path.basename(file.where())}:{st.span.line})"
        for i in range(before, len(self.diagnostics)):
            d = self.diagnostics[i]
            head, inner, rest = d.message.partition(", in INCLUDE ")
            self.diagnostics[i] = replace(d, message=f"{head}, in {frame}"
                                          + (f", INCLUDE {rest}" if inner else ""))
        return unit


def _points_of(file: SourceFile, diagnostics: list[Diagnostic]) -> tuple:
    """The point definitions of a points file: ``NAME = (x, y, z, phi)`` or ``NAME = J(...)``,
    one a line, numbers only."""
    try:
        from scaractl.lang.parser import parse

        statements = parse(file.text, file.source).statements
    except ProgramError as error:
        diagnostics += error.diagnostics
        return ()
    good = []
    for st in statements:
        literal = isinstance(st, ast.Assign) and isinstance(
            st.value, (ast.CartesianLiteral, ast.JointLiteral))
        if literal and all(isinstance(v, ast.Quantity) for v in st.value.values):
            good.append(st)
        else:
            diagnostics.append(Diagnostic(
                "a points file holds named points, one a line", st.span,
                "write NAME = (x, y, z, phi) or NAME = J(j1, j2, j3, j4), with numbers"))
    return tuple(good)
