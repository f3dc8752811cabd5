"""The robot language front end: text -> AST -> checked moves.

>>> from scaractl.lang import compile_program
>>> program = compile_program("MOVL (300, 0, 50, 0) V=30")
>>> program.moves[0].feed
30.0
"""

from __future__ import annotations

import contextlib
import gc
from collections.abc import Callable
from pathlib import Path

from scaractl.errors import ProgramError, Span
from scaractl.kinematics.robot import Robot, default_robot
from scaractl.lang.moves import FeedChange, Move, Pose, Program
from scaractl.inputs import read_file, read_limited
from scaractl.lang.parser import parse

#: ``progress(phase, done, total)``: how far a long compile is (:func:`compile_program`).
Progress = Callable[[str, int, int], None]

__all__ = ["FeedChange", "Move", "Pose", "Program", "compile_program", "decode", "load_program",
           "parse", "program_from_bytes", "read_file", "read_limited"]


def decode(data: bytes) -> str:
    """Program bytes -> text. Binary files and bytes that are not UTF-8 are program errors."""
    nul = data.find(b"\x00")
    if nul >= 0:
        line = data.count(b"\n", 0, nul) + 1
        col = nul - (data.rfind(b"\n", 0, nul) + 1) + 1
        raise ProgramError.at(Span.point(line, col), "this is a binary file, not a program",
                              "program files are UTF-8 text, one statement per line")
    try:
        text = data.decode("utf-8")
    except UnicodeDecodeError as error:
        bad = error.start
        line = data.count(b"\n", 0, bad) + 1
        col = len(data[data.rfind(b"\n", 0, bad) + 1: bad].decode("utf-8", "replace")) + 1
        raise ProgramError.at(Span.point(line, col),
                              f"byte 0x{data[bad]:02x} is not UTF-8 text",
                              "save the program as UTF-8") from None
    return text.removeprefix("\ufeff")


def compile_program(text: str, robot: Robot | None = None, path: str | Path | None = None,
                    base: str | Path | None = None, progress: Progress | None = None) -> Program:
    """Text -> checked :class:`Program`. Errors carry the file name and source for rendering.

    INCLUDE and POINTS files are found relative to ``base``, by default the directory of
    ``path`` when that is a file's path (not ``None``, ``-`` or ``<...>``); without one they
    are errors (a program sent over the network reads no files).

    ``progress(phase, done, total)``: told how far the long phases are: ``"parsing"`` (lines
    of the program's own file), then ``"expanding"`` (its top-level statements)."""
    from scaractl.lang.expand import expand
    from scaractl.lang.files import is_file_path, load_units

    if base is None and is_file_path(path):
        base = Path(path).parent
    try:
        with _collector_paused():
            units = load_units(text, path, Path(base) if base is not None else None, progress)
            program = expand(units, robot or default_robot(), progress)
    except ProgramError as error:
        raise error.located(path, text) from None
    from dataclasses import replace

    return replace(program, path=str(path) if path is not None else None, source=text,
                   files=units.files())


@contextlib.contextmanager
def _collector_paused(promote: bool = True):
    """Python's cycle collector paused while a program compiles: the parse trees and the
    AST are many young objects that all survive, so it would run over and over for nothing
    (measured on 10 000 lines: 3.1 s with it, 1.4 s without; what the compile leaves
    behind is freed by reference counting, and the collector resumes after).

    When it resumes, what was made meanwhile (the AST, the moves: a dozen objects a line)
    joins the oldest generation at once (``gc.freeze()`` then ``gc.unfreeze()``, as
    documented), not traversed first by a collection of the youngest one: that would look
    at every one of them for nothing again (0.2 s for 100 000 lines, a fifth of a parse),
    and at the next older one later. The next full collection looks at them as at every
    long-lived object. (Not when the application keeps objects frozen itself: unfreezing
    would undo that.) ``promote`` False: not so, for work that runs again and again in one
    process (a long program's blocks, the online queue's appends), where everything the
    process made meanwhile, its garbage with cycles too, would pile up in the oldest
    generation until a full collection (200 MB more at 100 000 moves run by blocks)."""
    enabled = gc.isenabled()
    gc.disable()
    try:
        yield
    finally:
        if enabled:
            if promote and not gc.get_freeze_count():
                gc.freeze()
                gc.unfreeze()
            gc.enable()


def program_from_bytes(data: bytes, robot: Robot | None, name: str | Path,
                       base: str | Path | None = None, progress: Progress | None = None) -> Program:
    """The checked program of ``data`` (UTF-8 text) called ``name`` in its messages; its
    INCLUDE and POINTS files relative to ``base`` (:func:`compile_program`)."""
    try:
        text = decode(data)
    except ProgramError as error:
        raise error.located(name, None) from None
    return compile_program(text, robot, name, base, progress)


def load_program(path: str | Path, robot: Robot | None = None,
                 progress: Progress | None = None) -> Program:
    """Read and check the program file at ``path`` (at most MAX_INPUT_BYTES, scaractl.inputs)."""
    return program_from_bytes(read_file(path), robot, path, progress=progress)
