"""The online interpolator: a queue of statements, planned and sampled as the stream goes.

The session keeps the program received so far as text and plans it exactly as ``scaractl
run`` would (same language, planner, kinematics and sampler), with look-ahead over
everything queued; the plan always ends at rest at the end of the queue. Every change comes
at the stream's current time and only changes what follows it:

- ``append``: the program with the new statements is planned; if it agrees with the rows
  already sent (position, speed and acceleration of the last two), it replaces the plan and
  the new moves join without a stop. If the arm has already begun braking for the end of the
  queue (or has stopped there), the new statements follow a ``WAIT`` for the time until the
  next row: the arm ends its stop and goes on from rest. A program that does not compile or
  cannot be planned is refused with its diagnostics and nothing queued changes.
- ``feed``: ``SPEED v AT t`` with t the next row's time: exactly the offline feed change.
- ``pause`` / ``resume``: a controlled stop along the path (the profile's own speed change)
  and the motion going on from where it stands. ``abort``: the fastest jerk-limited stop; the
  rest of the queue is dropped, and later statements start from where the arm stands.

Times here are stream times [s]: rows are at k * Ts.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace

import numpy as np

from scaractl.errors import ProgramError, ScaraError
from scaractl.kinematics.robot import Robot
from scaractl.lang import compile_program
from scaractl.lang.parser import MOTIONS
from scaractl.planning.plan import Go, Stop
from scaractl.stream import COLUMNS, Chunk, Sampler
from scaractl.trajectory import Trajectory, build

_MOTION_WORDS = (*MOTIONS, "WAIT", "START")


class OnlineError(ScaraError):
    """A request the session cannot honour now (e.g. resume while nothing is paused)."""


@dataclass
class _Epoch:
    """A stretch of the stream planned as one program (a new one begins after an abort)."""

    lines: list[str]                 # the program's statements
    offset: int                      # stream row index of the epoch's row 0
    stops: list = field(default_factory=list)
    traj: Trajectory | None = None
    sampler: Sampler | None = None


class OnlineSession:
    """Statements in, rows out. Not thread-safe: one owner calls it (the server's loop)."""

    def __init__(self, robot: Robot, cycle: float = 0.002) -> None:
        self.robot = robot
        self.cycle = cycle
        self.epoch = _Epoch([f"CYCLE {cycle * 1e3:.12g} ms"], 0)
        self.row = 0                 # the next row to send, in the epoch's numbering
        self.sent = 0                # rows sent in all
        self.paused = False
        self._aborted = False
        self._last: Chunk | None = None      # the last rows sent (two at most)

    # -- state ----------------------------------------------------------------------------
    @property
    def time(self) -> float:
        """Stream time of the next row [s]."""
        return (self.epoch.offset + self.row) * self.cycle

    def _local(self) -> float:
        return self.row * self.cycle

    @property
    def moving(self) -> bool:
        """Whether rows of the plan are still to come (the end of the queue not reached)."""
        traj = self.epoch.traj
        if traj is None:
            return False
        if self._last is None:
            return True
        return self._last_local() < traj.duration - 1e-12

    def _last_local(self) -> float:
        return float(self._last.columns["t"][-1]) - self.epoch.offset * self.cycle

    def state(self) -> dict:
        traj = self.epoch.traj
        last = self._last.columns if self._last is not None else None
        return {"time_s": self.time, "rows_sent": self.sent, "moving": self.moving,
                "paused": self.paused, "queued_moves": len(traj.program.moves) if traj else 0,
                "end_of_queue_s": (self.epoch.offset * self.cycle + traj.duration) if traj else None,
                "pose": None if last is None else [float(last[c][-1]) for c in ("x", "y", "z", "phi")],
                "joints": None if last is None else [float(last[c][-1]) for c in ("j1", "j2", "j3", "j4")]}

    # -- requests -------------------------------------------------------------------------
    def append(self, text: str) -> int:
        """Queue statements (one or many lines); returns how many moves they add. A program
        that does not compile or cannot be planned raises :class:`ProgramError`, its lines
        numbered as in ``text``, and nothing queued changes."""
        new = text.splitlines()
        if not any(line.strip() for line in new):
            return 0
        before = len(self.epoch.traj.program.moves) if self.epoch.traj else 0
        lines = self.epoch.lines + new
        try:
            traj = self._plan(lines, self.epoch.stops)
            if not self._agrees(traj):
                done = self.epoch.traj.duration if self.epoch.traj else 0.0
                lines = self.epoch.lines + [f"WAIT {max(0.0, self._local() - done):.17g} s"] + new
                traj = self._plan(lines, self.epoch.stops)
                before += 1
                if not self._agrees(traj):   # pragma: no cover - a WAIT always joins at rest
                    raise OnlineError("the new moves cannot join the motion under way")
        except ProgramError as error:
            raise _numbered_as_sent(error, text, len(lines) - len(new)) from None
        self._adopt(lines, self.epoch.stops, traj)
        return len(traj.program.moves) - before

    def feed(self, value: float) -> None:
        """The feed of the motion under way and of later moves without ``V=`` [mm/s], now."""
        self._change(f"SPEED {value:.17g} AT {self._local():.17g} s")

    def pause(self) -> None:
        if not self.moving or self.paused:
            raise OnlineError("nothing to pause: the arm is not moving")
        self._stop(Stop(self._local()))
        self.paused = True

    def resume(self) -> None:
        if not self.paused:
            raise OnlineError("nothing to resume: the motion is not paused")
        self._stop(Go(self._local()))
        self.paused = False

    def abort(self) -> None:
        """Stop as fast as the limits allow; drop the rest of the queue."""
        if self.epoch.traj is None:
            return
        self._stop(Stop(self._local(), fast=True))
        self.paused = False
        self._aborted = True

    # -- rows -----------------------------------------------------------------------------
    def take(self, count: int) -> Chunk | None:
        """Up to ``count`` next rows of the stream, or None when the arm stands at the end of
        the queue (or paused and stopped)."""
        if self._aborted and not self.moving:
            self._new_epoch()
        ep = self.epoch
        if not self.moving:
            return None
        end = min(self.row + count, ep.sampler.count)
        before = self._last
        j1 = float(before.columns["j1"][-1]) if before is not None else float(ep.traj.start[0])
        rate = [r[-1] for r in before.rates] if before is not None else None
        chunk = ep.sampler.rows_between(self.row, end, j1, rate)
        # the next row is the next one on the cycle grid (the last row of a plan is at its
        # exact end, which may fall between two)
        self.row = int(np.floor(chunk.columns["t"][-1] / self.cycle + 1e-9)) + 1
        chunk.columns["t"] = chunk.columns["t"] + ep.offset * self.cycle
        self.sent += len(chunk)
        self._last = chunk[-2:]
        return chunk

    def hold(self, count: int) -> Chunk:
        """``count`` rows standing where the arm is (real-time pacing while nothing moves)."""
        if self._last is None:      # nothing sent yet: stand at the program's start pose
            traj = self._plan([ln for ln in self.epoch.lines
                               if _keyword(ln) not in (*MOTIONS, "WAIT")], [])
            self._last = Sampler(traj).rows_between(0, 1, float(traj.start[0]))
        cols = {c: np.repeat(v[-1:], count) for c, v in self._last.columns.items()}
        cols["t"] = (self.epoch.offset + self.row + np.arange(count)) * self.cycle
        for c in ("v", "a", "jerk"):
            cols[c] = np.zeros(count)
        zero = np.zeros(count)
        chunk = Chunk(cols, (zero,) * 4, np.repeat(self._last.cartesian[-1:], count))
        self.row += count
        self.sent += count
        self._last = chunk[-2:]
        return chunk

    # -- inside ---------------------------------------------------------------------------
    def _plan(self, lines: list[str], stops) -> Trajectory:
        program = compile_program("\n".join(lines) + "\n", self.robot, path="<queue>")
        return build(program, self.robot, stops=tuple(stops))

    def _agrees(self, traj: Trajectory) -> bool:
        """Whether ``traj`` gives the last rows sent (pose, path speed and acceleration, to
        1e-9): then it can take over without a jump."""
        if self._last is None or self._last_local() < 0:   # nothing sent in this epoch yet
            return True
        sampler = Sampler(traj, check_limits=False)
        if self.row > sampler.count:
            return False
        mine = sampler.rows(self._last.columns["t"] - self.epoch.offset * self.cycle).columns
        return all(np.allclose(mine[c], self._last.columns[c], atol=1e-9, rtol=0)
                   for c in ("x", "y", "z", "phi", "v", "a"))

    def _adopt(self, lines, stops, traj) -> None:
        self.epoch.lines, self.epoch.stops = lines, list(stops)
        self.epoch.traj, self.epoch.sampler = traj, Sampler(traj)

    def _change(self, line: str) -> None:
        if self.epoch.traj is None:
            lines = self.epoch.lines + [line]
            self._plan(lines, self.epoch.stops)
            self.epoch.lines = lines
            return
        lines = self.epoch.lines + [line]
        self._adopt(lines, self.epoch.stops, self._plan(lines, self.epoch.stops))

    def _stop(self, event) -> None:
        stops = self.epoch.stops + [event]
        self._adopt(self.epoch.lines, stops, self._plan(self.epoch.lines, stops))

    def _new_epoch(self) -> None:
        """After an abort: the settings and points go on, the moves start where the arm is."""
        self._aborted = False
        joints = self._last.columns
        start = "START J(" + ", ".join(f"{float(joints[c][-1]):.17g}"
                                       for c in ("j1", "j2", "j3", "j4")) + ")"
        keep = [line for line in self.epoch.lines
                if _keyword(line) not in _MOTION_WORDS and " AT " not in line.upper()]
        self.epoch = _Epoch(keep + [start], self.epoch.offset + self.row)
        self.row = 0


def _numbered_as_sent(error: ProgramError, text: str, offset: int) -> ProgramError:
    """The diagnostics of the queued program, with the lines of the message that was sent."""
    diagnostics = []
    for d in error.diagnostics:
        span = d.span
        if span is not None and span.line > offset:
            span = replace(span, line=span.line - offset, end_line=span.end_line - offset)
        elif span is not None:
            d = replace(d, message=f"{d.message} (at a move queued before)")
            span = None
        diagnostics.append(replace(d, span=span))
    return ProgramError(diagnostics, "<message>", text)


def _keyword(line: str) -> str:
    """A statement's first word, upper case ("" for a blank line)."""
    words = line.split(maxsplit=1)
    return words[0].upper() if words else ""


__all__ = ["COLUMNS", "OnlineError", "OnlineSession"]
