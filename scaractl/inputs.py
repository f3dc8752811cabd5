"""Reading the files a user gives (programs, included files, robot files, drawings): whole,
but never more than a limit, so a huge input is an error found without reading it all; and
only regular files, so a named pipe, a device or a socket is an error, never a wait for a
writer or an endless read (a program on standard input, ``-``, is the way to pipe one)."""

from __future__ import annotations

import os
import stat
from pathlib import Path

from scaractl.errors import FileAccessError

#: The largest input file read [bytes] (64 MiB: a million program lines of 60 characters).
MAX_INPUT_BYTES = 64 << 20


def read_limited(source, name: str | Path, limit: int | None = None) -> bytes:
    """At most ``limit`` bytes (default MAX_INPUT_BYTES) of the open binary file ``source``
    called ``name`` in messages; a longer one is a :class:`FileAccessError`."""
    limit = MAX_INPUT_BYTES if limit is None else limit
    try:
        data = source.read(limit + 1)
    except (OSError, ValueError) as error:
        raise FileAccessError(f"cannot read {name}: {getattr(error, 'strerror', None) or error}") from None
    if len(data) > limit:
        raise FileAccessError(f"cannot read {name}: it is larger than {limit / 2**20:g} MiB, "
                              "the largest input scaractl reads (split it into several files)")
    return data


#: What a file that is not a regular one is, by its mode.
NOT_REGULAR = ((stat.S_ISFIFO, "a named pipe (FIFO)"), (stat.S_ISCHR, "a character device"),
               (stat.S_ISBLK, "a block device"), (stat.S_ISSOCK, "a socket"),
               (stat.S_ISDIR, "a directory"))


def read_file(path: str | Path, what: str = "") -> bytes:
    """The bytes of the regular file at ``path`` (at most MAX_INPUT_BYTES); ``what`` names its
    kind in messages ("robot file"). A named pipe, a device or a socket is refused before a
    byte is read (opened without waiting for a writer)."""
    name = f"{what} {path}" if what else str(path)
    try:
        fd = os.open(path, os.O_RDONLY | getattr(os, "O_NONBLOCK", 0))
    except OSError as error:
        raise FileAccessError(f"cannot read {name}: {error.strerror or error}") from None
    with open(fd, "rb") as f:
        mode = os.fstat(fd).st_mode
        if not stat.S_ISREG(mode):
            kind = next((k for test, k in NOT_REGULAR if test(mode)), "not a regular file")
            pipe = "" if stat.S_ISDIR(mode) else " (a program may come on standard input: -)"
            raise FileAccessError(f"cannot read {name}: it is {kind}, not a regular file{pipe}")
        return read_limited(f, name)


def read_text(path: str | Path, what: str = "") -> str:
    """:func:`read_file` as UTF-8 text (a BOM dropped); bytes that are not UTF-8 are a
    :class:`FileAccessError`."""
    data = read_file(path, what)
    try:
        return data.decode("utf-8").removeprefix("\ufeff")
    except UnicodeDecodeError as error:
        raise FileAccessError(f"cannot read {what + ' ' if what else ''}{path}: byte "
                              f"0x{data[error.start]:02x} at offset {error.start} is not UTF-8 "
                              "text") from None
