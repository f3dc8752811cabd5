"""Reading the files a user gives (programs, included files, robot files, drawings): whole,
but never more than a limit, so an endless or huge input (``/dev/zero``) is an error found
without reading it all."""

from __future__ import annotations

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


def read_file(path: str | Path, what: str = "") -> bytes:
    """The bytes of the file at ``path`` (at most MAX_INPUT_BYTES); ``what`` names its kind in
    messages ("robot file")."""
    name = f"{what} {path}" if what else str(path)
    try:
        with open(path, "rb") as f:
            return read_limited(f, name)
    except OSError as error:
        raise FileAccessError(f"cannot read {name}: {error.strerror or error}") from None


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
