"""``-`` on the command line: a program read from standard input, a stream written to
standard output."""

from __future__ import annotations

import contextlib
import os
import shutil
import stat
import sys
import tempfile
from collections.abc import Iterator
from pathlib import Path

from scaractl.errors import FileAccessError
from scaractl.kinematics.robot import Robot
from scaractl.errors import ProgramError
from scaractl.lang import (Program, decode, load_program, program_from_bytes, read_file,
                           read_limited)

#: What ``-`` stands for in messages (``<stdin>:3:7: error: ...``).
STDIN_NAME = "<stdin>"
#: Bytes copied to standard output at a time.
COPY_BLOCK = 1 << 20


def is_dash(path: str | Path | None) -> bool:
    return path is not None and str(path) == "-"


def is_device(path: str | Path | None) -> bool:
    """Whether ``path`` is a device (``/dev/null``, a terminal, a pipe): written through,
    not replaced by a finished file, in the format ``--format`` names (default csv)."""
    if path is None or is_dash(path):
        return False
    try:
        mode = os.stat(path).st_mode
    except OSError:
        return False
    return stat.S_ISCHR(mode) or stat.S_ISFIFO(mode)


def read_program(path: str | Path, robot: Robot | None = None, progress=None) -> Program:
    """The program at ``path``, or on standard input for ``-`` (its INCLUDE and POINTS files
    relative to the working directory); ``progress``: :func:`scaractl.lang.compile_program`'s."""
    if not is_dash(path):
        return load_program(path, robot, progress)
    return program_from_bytes(read_limited(sys.stdin.buffer, "the program from standard input"),
                              robot, STDIN_NAME, base=Path.cwd(), progress=progress)


def read_source(path: str | Path) -> tuple[str, str, Path | None]:
    """The text of the program at ``path`` (``-``: standard input), its name in messages and
    the directory its INCLUDE and POINTS files are found in (None: the file's own)."""
    if is_dash(path):
        data, name, base = (read_limited(sys.stdin.buffer, "the program from standard input"),
                            STDIN_NAME, Path.cwd())
    else:
        data, name, base = read_file(path), str(path), None
    try:
        return decode(data), name, base
    except ProgramError as error:
        raise error.located(name, None) from None


@contextlib.contextmanager
def stdout_file(fmt: str, device: Path | None = None) -> Iterator[Path]:
    """A temporary file named ``stream.<fmt>`` to write whole; on success its bytes are
    copied to standard output, or to ``device`` (:func:`is_device`), so a failed run writes
    nothing there; then it is removed."""
    where = "standard output" if device is None else str(device)
    with tempfile.TemporaryDirectory(prefix="scaractl-stdout-") as work:
        path = Path(work) / f"stream.{fmt}"
        yield path
        try:
            with open(path, "rb") as f, (contextlib.nullcontext(sys.stdout.buffer)
                                         if device is None else open(device, "wb")) as sink:
                shutil.copyfileobj(f, sink, COPY_BLOCK)
                sink.flush()
        except BrokenPipeError:
            raise FileAccessError(f"{where} was closed before the stream was written") from None
        except OSError as error:
            raise FileAccessError(f"cannot write to {where}: {error}") from None
