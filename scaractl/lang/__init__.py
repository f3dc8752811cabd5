"""The robot language front end: text -> AST -> checked moves.

>>> from scaractl.lang import compile_program
>>> program = compile_program("MOVL (300, 0, 50, 0) V=30")
>>> program.moves[0].feed
30.0
"""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

from scaractl.errors import ProgramError
from scaractl.kinematics.robot import Robot, default_robot
from scaractl.lang.collector import collector_paused
from scaractl.lang.moves import FeedChange, Move, Pose, Program
from scaractl.inputs import read_file, read_limited
from scaractl.lang.parser import parse
from scaractl.lang.reading import decode

#: ``progress(phase, done, total)``: how far a long compile is (:func:`compile_program`).
Progress = Callable[[str, int, int], None]

__all__ = ["FeedChange", "Move", "Pose", "Program", "compile_program", "decode", "load_program",
           "parse", "program_from_bytes", "read_file", "read_limited"]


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
        with collector_paused():
            units = load_units(text, path, Path(base) if base is not None else None, progress)
            program = expand(units, robot or default_robot(), progress)
    except ProgramError as error:
        raise error.located(path, text) from None
    from dataclasses import replace

    return replace(program, path=str(path) if path is not None else None, source=text,
                   files=units.files())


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
