"""A program file's bytes as text: UTF-8, not a binary file."""

from __future__ import annotations

from scaractl.errors import ProgramError, Span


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
