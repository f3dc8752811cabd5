"""Compiled kernels: numba's ``@njit(cache=True)``, one way for the whole package.

A module that defines kernels imports numba (some 0.3 s in a process), so such modules are
imported only where their work is done (never at the command line's start-up).
"""

from __future__ import annotations

from numba import njit


def kernel(function):
    """``function`` compiled by numba, its machine code cached (beside its module, else in the
    user's cache directory, ``NUMBA_CACHE_DIR``); where neither can be written, compiled
    again in each process."""
    try:
        return njit(cache=True)(function)
    except RuntimeError:             # numba: "cannot cache function ...: no locator available"
        return njit(function)
