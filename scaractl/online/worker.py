"""The planning worker: a process of its own that plans the online queue, and the slim form
in which a plan comes back.

Planning is pure Python for the most part: on a thread of the server's process it holds
the interpreter lock for tens to hundreds of milliseconds at a time (collections of a large
heap, lock hand-over under a busy real-time loop; measured: 300 ms late cycles under a 1 MB
append). In a process of its own it costs the event loop only what crosses the pipe: the
program as one string on the way there; on the way back the arrays the sampler needs (a
plan's pieces, sections and moves as Python objects would take ~100 ms to unpickle for
2000 moves; the arrays take well under a millisecond).

One worker process serves every server of this process (it is spawned once, on first use);
one that dies is replaced on the next request.
"""

from __future__ import annotations

import asyncio
import contextlib
import multiprocessing
import os
import signal
import sys
import threading
import types
from concurrent.futures import ProcessPoolExecutor
from concurrent.futures.process import BrokenProcessPool
from dataclasses import dataclass, replace

import numpy as np

from scaractl.motion.profiles.plan import Plan
from scaractl.motion.sampler import Sampler
from scaractl.motion.pieces import Trajectory
from scaractl.online.lookahead import Moves

#: How much lower the worker's CPU priority is than the server's (``nice``).
NICE = 10
_lock = threading.Lock()
_pool: ProcessPoolExecutor | None = None


def pool() -> ProcessPoolExecutor:
    """The worker process (spawned on first use, with everything imported)."""
    global _pool
    with _lock:
        if _pool is None:
            _pool = ProcessPoolExecutor(1, mp_context=multiprocessing.get_context("spawn"),
                                        initializer=_background)
            # the worker needs nothing of the script that runs the server (spawning would
            # import it again: a script without a ``__main__`` guard would run twice)
            main = sys.modules.get("__main__")
            sys.modules["__main__"] = types.ModuleType("__main__")
            try:
                started = _pool.submit(_warm)        # starts the process
            finally:
                sys.modules["__main__"] = main
            started.result()
        return _pool


def _background() -> None:
    """Planning is background work: the stream's process goes first for the CPU. Ctrl-C in a
    terminal (or SIGTERM to the group) is the server's to handle: it plans the controlled
    stop here, so the worker must outlive the signal."""
    with contextlib.suppress(OSError):
        os.nice(NICE)
    for sig in (signal.SIGINT, signal.SIGTERM):
        signal.signal(sig, signal.SIG_IGN)


def _warm() -> None:
    import scaractl.online.lookahead  # noqa: F401 - the language, planner and sampler, imported once


async def run(fn, *args):
    """``fn(*args)`` in the worker process, awaited; a worker that died is replaced (and the
    call fails with :class:`BrokenProcessPool`)."""
    global _pool
    loop = asyncio.get_running_loop()
    executor = await loop.run_in_executor(None, pool)
    try:
        return await asyncio.wrap_future(executor.submit(fn, *args))
    except BrokenProcessPool:
        with _lock:
            if _pool is executor:
                _pool = None
        raise


@dataclass(frozen=True)
class SlimProgram:
    """A program as the sampler and the session need it after planning."""

    moves: Moves
    path: str | None = None
    source: str | None = None


def slim(traj: Trajectory, sampler: Sampler, moves: Moves | None = None
         ) -> tuple[Trajectory, Sampler]:
    """``traj`` and its ``sampler`` without the Python objects of the plan (pieces, sections,
    moves): what sampling rows needs, as arrays; what a limit message needs of a move
    (``moves``: those arrays made already)."""
    if moves is None:
        moves = traj.program.moves
        moves = Moves(np.array([m.kind for m in moves], dtype=object),
                      np.array([m.line for m in moves], np.int64),
                      np.array([m.feed for m in moves], float))
    program = SlimProgram(moves, traj.program.path)
    light = replace(traj, program=program, pieces=(None,) if traj.pieces else (),
                    plan=Plan(traj.plan.profile, ()), notes=())
    sampler.traj = light
    return light, sampler
