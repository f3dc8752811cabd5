"""Python's cycle collector paused while a program compiles (:func:`collector_paused`)."""

from __future__ import annotations

import contextlib
import gc


@contextlib.contextmanager
def collector_paused(promote: bool = True):
    """Python's cycle collector paused while a program compiles: the parse trees and the
    AST are many young objects that all survive, so it would run over and over for nothing
    (measured on 10 000 lines: 3.1 s with it, 1.4 s without; what the compile leaves
    behind is freed by reference counting, and the collector resumes after).

    When it resumes, what was made meanwhile (the AST, the moves: a dozen objects a line)
    joins the oldest generation at once (``gc.freeze()`` then ``gc.unfreeze()``, as
    documented), not traversed first by a collection of the youngest one: that would look
    at every one of them for nothing again (0.2 s for 100 000 lines, a fifth of a parse),
    and at the next older one later. The next full collection looks at them as at every
    long-lived object. (Not when the application keeps objects frozen itself: unfreezing
    would undo that.) ``promote`` False: not so, for work that runs again and again in one
    process (a long program's blocks, the online queue's appends), where everything the
    process made meanwhile, its garbage with cycles too, would pile up in the oldest
    generation until a full collection (200 MB more at 100 000 moves run by blocks)."""
    enabled = gc.isenabled()
    gc.disable()
    try:
        yield
    finally:
        if enabled:
            if promote and not gc.get_freeze_count():
                gc.freeze()
                gc.unfreeze()
            gc.enable()
