"""Compiled kernels: numba's ``@njit(cache=True)``, one way for the whole package.

A module that defines kernels imports numba (some 0.3 s in a process), so such modules are
imported only where their work is done (never at the command line's start-up).

Each kernel numba compiles on its own costs a few tenths of a second after an install, however
small it is; a helper (a few lines, or called from one place) is a :func:`part` instead: its
code is put into each kernel that calls it, and it is compiled with them (docs/performance.md,
"Compiled kernels").
"""

from __future__ import annotations

from numba import njit


def kernel(function):
    """``function`` compiled by numba, its machine code cached (beside its module, else in the
    user's cache directory, ``NUMBA_CACHE_DIR``); where neither can be written, compiled
    again in each process."""
    return _compiled(function)


def part(function):
    """A kernel's helper: compiled into each kernel that calls it (numba's
    ``inline="always"``), or, called from Python, as a kernel of its own."""
    return _compiled(function, inline="always")


def _compiled(function, **options):
    try:
        return njit(cache=True, **options)(function)
    except RuntimeError:             # numba: "cannot cache function ...: no locator available"
        return njit(**options)(function)
