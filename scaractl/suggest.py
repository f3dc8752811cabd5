"""Did-you-mean for the values of command-line options (``--profile quntic``)."""

from __future__ import annotations

import difflib
from collections.abc import Sequence


def closest(value: str, choices: Sequence[str]) -> str | None:
    """The choice ``value`` most likely misspells, or None if none is close."""
    found = difflib.get_close_matches(value.lower(), [c.lower() for c in choices], n=1, cutoff=0.6)
    return found[0] if found else None


def unknown_choice(what: str, value: str, choices: Sequence[str]) -> str:
    """``--profile 'quntic': expected one of trapezoid, quintic, scurve; did you mean 'quintic'?``"""
    guess = closest(value, choices)
    return (f"{what} {value!r}: expected one of {', '.join(choices)}"
            + (f"; did you mean {guess!r}?" if guess else ""))
