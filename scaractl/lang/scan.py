"""The outputs a program's text names, found by a scan of the text and of the files it
INCLUDEs, without compiling it (:func:`outputs_named`)."""

from __future__ import annotations

import os
import re
from pathlib import Path

from scaractl.errors import ScaraError
from scaractl.inputs import read_file
from scaractl.lang.files import MAX_INCLUDE_DEPTH
from scaractl.lang.reading import decode

# the lines a scan of a program's text looks at: those with a "dout" or an "include" (any case;
# spelt out by letter case rather than re.I: 4x faster over a CAM program's 100 000 lines)
_CANDIDATE = re.compile(r"[dDiI](?:(?<=[dD])[oO][uU][tT]|(?<=[iI])[nN][cC][lL][uU][dD][eE])")
# what the scan stops at on them: a string, a comment, the words DOUT and INCLUDE
_SCANNED = re.compile(r'"[^"\n]*"|[#;][^\n]*|(?<![A-Za-z0-9_])(DOUT|INCLUDE)(?![A-Za-z0-9_])', re.I)
# DOUT's output as a whole number: ``DOUT 3 ON`` (the state, then the line's end) or
# ``DOUT(3, ...`` (a trigger)
_NUMBERED = re.compile(r'[ \t]+(\d+)[ \t]+[A-Za-z_][A-Za-z0-9_]*[ \t]*(?=[#;\r\n]|\Z)'
                       r'|[ \t]*\([ \t]*(\d+)[ \t]*,')
_NAMED_FILE = re.compile(r'[ \t]+"([^"\n]*)"')


def outputs_named(text: str, base: Path | None, chain: tuple[str, ...] = ()) -> frozenset | None:
    """Every output a ``DOUT`` of ``text`` or of the files it INCLUDEs (relative to ``base``)
    names, found in the text without compiling it (a long program's stream needs its
    ``do<n>`` columns before its first row); None where a scan cannot tell: an output given
    by an expression, an INCLUDEd file that cannot be read. The outputs a run sets are among
    them (a DOUT that never runs is named too)."""
    found: set[int] = set()
    done = 0                                 # the lines before are scanned
    for hit in _CANDIDATE.finditer(text):
        if hit.start() < done:
            continue
        start = text.rfind("\n", 0, hit.start()) + 1
        done = text.find("\n", hit.end())
        done = len(text) if done < 0 else done
        if not _scan_line(text, start, done, base, chain, found):
            return None
    return frozenset(found)


def _scan_line(text: str, start: int, end: int, base, chain, found: set) -> bool:
    """:func:`outputs_named` on the line ``text[start:end]``: its outputs added to ``found``;
    False where it cannot tell."""
    for m in _SCANNED.finditer(text, start, end):
        word = m.group(1)
        if word is None:                     # a string or a comment
            continue
        if word.upper() == "DOUT":
            number = _NUMBERED.match(text, m.end(), end)
            if number is None:
                return False
            found.add(int(number.group(1) or number.group(2)))
            continue
        name = _NAMED_FILE.match(text, m.end(), end)
        if name is None or base is None or len(chain) >= MAX_INCLUDE_DEPTH:
            return False
        target = base / name.group(1)
        key = os.path.realpath(target)
        if key in chain:
            return False
        try:
            inner = outputs_named(decode(read_file(target)), target.parent, (*chain, key))
        except ScaraError:
            return False
        if inner is None:
            return False
        found |= inner
    return True
