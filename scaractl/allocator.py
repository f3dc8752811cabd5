"""The process's memory allocator, tuned for chunked numpy work (glibc only), and its
cycle collector, tuned for a planner that makes many small objects.

By default glibc serves every allocation above 128 KiB with a fresh ``mmap`` and gives it
back on ``free``, so each chunk-sized numpy temporary (a 65 536-row column is 512 KiB) faults
its pages in anew: measured, a fifth of the sampling time of a 1e5-row stream. Keeping such
blocks in the heap avoids that. The command line calls this once at start; a library user
may too. Memory stays bounded: the blocks are reused chunk after chunk.
"""

from __future__ import annotations

import ctypes
import gc
import sys

_M_TRIM_THRESHOLD, _M_TOP_PAD, _M_MMAP_THRESHOLD = -1, -2, -3
#: glibc's largest mmap threshold on 64-bit systems.
_MMAP_THRESHOLD = 32 << 20


def keep_large_blocks_in_heap() -> bool:
    """Tune glibc's malloc; False where it is not glibc (nothing changes then)."""
    if not sys.platform.startswith("linux"):
        return False
    try:
        libc = ctypes.CDLL("libc.so.6")
        mallopt = libc.mallopt
    except (OSError, AttributeError):
        return False
    return bool(mallopt(_M_MMAP_THRESHOLD, _MMAP_THRESHOLD)
                and mallopt(_M_TRIM_THRESHOLD, 4 * _MMAP_THRESHOLD)
                and mallopt(_M_TOP_PAD, _MMAP_THRESHOLD))


#: The cycle collector's thresholds (Python's are 700, 10, 10): a generation-0 pass per
#: 20 000 new container objects instead of 700. The planner makes a few dozen small objects a
#: move (pieces, sections, notes, their tuples) and few reference cycles; measured on a
#: 30 000-move program run block by block, the default thresholds spend 12 % of its CPU in
#: collections (7.0 s with the collector off against 7.9 s), these about a quarter of that
#: (7.5 s), for a peak a few MB higher (the cycles are freed later: a bounded number of
#: objects). Higher older-generation thresholds save a little more and cost far more memory
#: (50 000, 20, 20: 120 MB more at a million moves).
GC_THRESHOLDS = (20_000, 10, 10)


def collect_cycles_less() -> None:
    """Set the cycle collector's thresholds to :data:`GC_THRESHOLDS` (the command line does,
    once at start; a library user may too)."""
    gc.set_threshold(*GC_THRESHOLDS)
