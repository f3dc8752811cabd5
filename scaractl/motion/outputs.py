"""Digital outputs along a planned motion: when each ``DOUT`` switches, and the ``do``
columns of the stream.

Every switch is an :class:`OutputEvent` at an exact time found on the speed plan (never by
searching sampled rows); the stream's ``do<n>`` column holds the output's state (0 = OFF,
1 = ON; every output starts OFF) and changes on the first row whose time is at or after the
event's time.

- ``DOUT n ON`` between moves switches where the move before it ends: at rest after an
  exact stop, after a WAIT when the WAIT is over, and at the midpoint (half the path length)
  of the corner path when the two moves are blended by a ZONE (the motion does not stop for
  it). Before the first move: at t = 0.
- ``DOUT(n, ON, d mm)`` on a move switches where the move's ``s`` column (the TCP's path
  length from the move's start, as the stream writes it, MOVJ included) reaches ``d``; a
  negative ``d`` is ``L + d`` with L the move's programmed length (from its start point to
  its target, as if it stopped there). The time is the solution of s(t) = d on the plan, by
  bisection on its polynomials (to rounding). A distance inside the corner path the move is
  entered by (before its own rows begin) switches where its rows begin; one inside the
  corner path it leaves by, on that corner path's rows (they are the move's).
- ``DOUT(n, ON, t s)`` switches ``t`` after the move's first row's time (negative: before
  the end of its last row's time, its corner path included).
"""

from __future__ import annotations

import math
import sys
from dataclasses import dataclass, replace
from functools import cached_property
from operator import itemgetter

import numpy as np

from scaractl.errors import Diagnostic, ProgramError, folded, source_lines
from scaractl.kinematics.scara import forward
from scaractl.motion.kinds import in_context

#: Halvings of the bisection: enough to reach the rounding of any time in a plan.
BISECTIONS = 80


@dataclass(frozen=True, slots=True)
class OutputEvent:
    """Output ``output`` set to ``state`` at ``time`` [s] by the statement at ``line``.

    ``where``: what placed it ("between moves", "corner midpoint", "trigger"); ``move``: the
    move index it belongs to (None before the first move); ``distance``: for a trigger, the
    move's ``s`` [mm] at that time (None for a DOUT between moves)."""

    output: int
    state: bool
    time: float
    line: int
    where: str
    move: int | None
    distance: float | None
    text: str

    def as_json(self) -> dict:
        return {"output": self.output, "state": "on" if self.state else "off",
                "time_s": self.time, "line": self.line, "where": self.where,
                "distance_mm": self.distance, "statement": self.text}


@dataclass(frozen=True)
class OutputTimeline:
    """The output events of a trajectory in time order (ties in program order)."""

    events: tuple[OutputEvent, ...]
    used: tuple[int, ...] = ()        # every output the program names (reached or not)
    initial: frozenset[int] = frozenset()   # the outputs ON before the first event (a long
                                            # program's timeline from a row on, :meth:`rest`)

    @property
    def outputs(self) -> tuple[int, ...]:
        """The outputs the program uses, ascending (a plan stopped online before some of its
        switches keeps their columns)."""
        return tuple(sorted({e.output for e in self.events} | set(self.used)))

    @property
    def names(self) -> tuple[str, ...]:
        """The stream's columns for them: ``do1``, ``do3`` ..."""
        return tuple(f"do{n}" for n in self.outputs)

    @cached_property
    def _switches(self) -> list[tuple[str, np.ndarray, np.ndarray]]:
        """Per output: its column's name, its switch times, its states (the initial first)."""
        out = []
        for n in self.outputs:
            mine = [e for e in self.events if e.output == n]
            out.append((f"do{n}", np.array([e.time for e in mine]),
                        np.array([int(n in self.initial)] + [int(e.state) for e in mine],
                                 dtype=np.int8)))
        return out

    def columns(self, t: np.ndarray) -> dict[str, np.ndarray]:
        """Each output's state (0/1, int8) at the row times ``t`` [s], sorted."""
        t = np.asarray(t, dtype=float)
        if not self._switches:
            return {}
        at = _row_times(t)
        out = {}        # the rows are sorted: each switch's first row, the states between
        for name, times, states in self._switches:
            first = np.searchsorted(at, times, side="left")
            out[name] = np.repeat(states, np.diff(first, prepend=0, append=len(t)))
        return out

    def rest(self, t: float) -> "OutputTimeline":
        """The timeline of the rows after a row at time ``t`` [s]: the events that row has
        passed folded into the initial states (a long program's rows, block by block)."""
        at = float(_row_times(np.array([t]))[0])
        on = set(self.initial)
        for e in self.events:
            if e.time <= at:
                (on.add if e.state else on.discard)(e.output)
        return OutputTimeline(tuple(e for e in self.events if e.time > at), self.used,
                              frozenset(on))


def _row_times(t: np.ndarray) -> np.ndarray:
    """The row times ``t`` [s] an event's time is compared with: an event a rounding before a
    row's time is on that row (k * Ts vs the exact time)."""
    return t * (1 + 1e-12) + 1e-12


def _statement(source: str | None, span) -> str:
    """The text of the statement at ``span`` (interned: a program's DOUTs repeat a few)."""
    if source is None or span is None or span.source is not None:
        return ""
    lines = source_lines(source)
    if not 0 < span.line <= len(lines):
        return ""
    line = lines[span.line - 1]
    return sys.intern(line[span.column - 1: span.end_column - 1] if span.end_line == span.line
                      else line)


class _Plan:
    """What the events need of a trajectory: each move's sections and their times, and the
    ``s`` column as a function of time."""

    def __init__(self, traj: Trajectory, tcp) -> None:
        self.traj, self.tcp = traj, tcp
        self.profile = traj.plan.profile
        pieces = traj.pieces
        self.times = traj.plan.section_times() if pieces else np.zeros((0, 2))
        self.move_of = np.array([p.move for p in pieces], np.int64)
        self.offset = np.array([p.s_offset for p in pieces])
        self.cartesian = np.array([p.cartesian for p in pieces], bool)
        # done[j]: the plan goes through section j to its end (not so after an online stop
        # that no resume follows: the sections from the one it stops in on are not done)
        self.done = np.zeros(len(pieces), bool)
        prof = self.profile
        if len(prof.coeffs):
            last = int(prof.section[-1])
            self.done[:last] = True
            end = float(prof(np.array([prof.duration]))[0])
            self.done[last] = end >= traj.plan.sections[last].length - 1e-9

    def move_done(self, move: int) -> bool:
        """Whether the plan finishes ``move`` (every section of it and before it done)."""
        mine = np.flatnonzero(self.move_of <= move)
        return bool(self.done[mine[-1]]) if mine.size else True

    def sections(self, move: int) -> np.ndarray:
        """The move's sections that take time, in order."""
        mine = np.flatnonzero(self.move_of == move)
        return mine[~np.isnan(self.times[mine, 0])] if mine.size else mine

    def window(self, move: int) -> tuple[float, float] | None:
        secs = self.sections(move)
        if not secs.size:
            return None
        return float(self.times[secs[0], 0]), float(self.times[secs[-1], 1])

    def s_column(self, t: np.ndarray) -> np.ndarray:
        """The stream's ``s`` at times ``t`` (the piece in force at each)."""
        piece = self.profile.piece(t)
        sec = self.profile.section[piece]
        s = self.profile(t)
        out = s + self.offset[sec]
        joint = ~self.cartesian[sec] & (np.take(self.tcp.rows, sec) >= 0)
        if joint.any():
            zero = np.zeros(int(joint.sum()))
            out[joint] = self.tcp.quantities(sec[joint], s[joint], zero, zero, zero)[0]
        return out

    def first_time(self, lo, hi, reached) -> np.ndarray:
        """The first time in [lo, hi] where ``reached(t)`` (a monotone test, vectorized;
        true at ``hi``), by bisection."""
        lo, hi = np.array(lo, float), np.array(hi, float)
        if not lo.size:
            return lo
        if reached(lo).all():
            return lo
        start_true = reached(lo)
        for _ in range(BISECTIONS):
            mid = 0.5 * (lo + hi)
            ok = reached(mid)
            hi = np.where(ok, mid, hi)
            lo = np.where(ok, lo, mid)
        return np.where(start_true, lo, hi)

    def programmed_length(self, move: int) -> float:
        """The move's length from its start point to its target as the ``s`` column counts
        it, as if it stopped there (its corner paths undone) [mm]."""
        pieces = self.traj.pieces
        secs = np.flatnonzero(self.move_of == move)
        last = pieces[secs[-1]]
        if last.timed is not None:               # a JUMP: the TCP's arc through its motion
            zero = np.zeros(1)
            return float(self.tcp.quantities(secs[-1:], np.array([last.duration]), zero, zero,
                                             zero)[0][0])
        corner = last.corner
        main = [pieces[k] for k in secs if not pieces[k].corner]
        nxt = np.flatnonzero(self.move_of == move + 1) if corner else ()
        tail = pieces[nxt[0]].s_offset if len(nxt) else 0.0
        if last.cartesian:
            end = (last.s_offset if corner else last.s_offset + last.length)
            return end + tail
        # a MOVJ: the TCP's arc length along the whole joint line (Gauss-Legendre)
        scale = self.traj.robot.joint_scale
        if main:
            p = main[0]
            rate = p.dq / p.length                   # joints per unit of scaled path
            head, whole = p.s_offset, p.s_offset + p.length + tail
        else:    # taken whole by its two corner paths: they meet on its line, along it
            head = last.s_offset
            whole = head + tail
            rate = last.curve.tangent(np.array([0.0]))[0] * scale
            p = replace(last, q0=last.curve.point(np.array([0.0]))[0] * scale)
        return _arc_length(self.traj.robot, p.q0 - rate * head, rate * whole)


def _arc_length(robot, q0: np.ndarray, dq: np.ndarray, parts: int = 64) -> float:
    """The TCP's path length [mm] along the joint line q0 + u dq, u in [0, 1] (16-point
    Gauss-Legendre on ``parts`` intervals, with the TCP's speed from FK's derivative)."""
    x, w = np.polynomial.legendre.leggauss(16)
    edges = np.linspace(0.0, 1.0, parts + 1)
    mid, half = (edges[1:] + edges[:-1]) / 2, (edges[1:] - edges[:-1]) / 2
    u = (mid[:, None] + half[:, None] * x[None, :]).ravel()
    h = 1e-6
    a = forward(robot, q0 + np.clip(u - h, 0, 1)[:, None] * dq)[:, :3]
    b = forward(robot, q0 + np.clip(u + h, 0, 1)[:, None] * dq)[:, :3]
    du = np.clip(u + h, 0, 1) - np.clip(u - h, 0, 1)
    speed = np.linalg.norm(b - a, axis=1) / du
    return float((speed.reshape(parts, 16) * w).sum(axis=1) @ half)


def output_timeline(traj: Trajectory, tcp) -> OutputTimeline:
    """The output events of ``traj`` (``tcp``: the sampler's TCP arc table of its joint
    pieces). A trigger beyond its move's length or duration is a :class:`ProgramError` at
    the trigger (:func:`output_events`)."""
    program = traj.program
    sets = getattr(program, "outputs", ())
    triggered = [(k, m) for k, m in enumerate(program.moves) if getattr(m, "triggers", ())]
    if not sets and not triggered:
        return OutputTimeline(())
    events = output_events(traj, tcp, sets, triggered)
    events.sort(key=event_order)
    used = {st.output for st in sets} | {tr.output for _, m in triggered for tr in m.triggers}
    return OutputTimeline(tuple(e[2] for e in events), tuple(sorted(used)))


#: The order of :func:`output_events`' items: by time, ties in program order.
event_order = itemgetter(0, 1)


def output_events(traj: Trajectory, tcp, sets, triggered, first: int = 0,
                  before: tuple[float, int] | None = None) -> list[tuple]:
    """The events of the DOUTs between moves ``sets`` and of the triggers of the
    ``triggered`` moves ((index, move) pairs) on ``traj``, unordered: (time [s], place in
    program order, :class:`OutputEvent`). ``first``: the index of ``traj``'s first move (a
    long program's window, whose moves before are dropped); ``before``: where the last
    section that takes time before it ends (time [s], move), None if there is none. A
    trigger beyond its move's length or duration is a :class:`ProgramError` (every one at
    once). The events that need solving are solved at once (one vectorized bisection for
    the corner midpoints, one for the distances)."""
    program = traj.program
    moves = program.moves
    count = len(moves) - first                           # the moves of ``traj``
    plan = _Plan(traj, tcp)
    prof = plan.profile
    timed = ~np.isnan(plan.times[:, 0]) if len(plan.move_of) else np.zeros(0, bool)
    # last_of[k - first]: the last section that takes time of the moves before move k (-1: none)
    latest = np.full(count, -1)
    np.maximum.at(latest, plan.move_of[timed] - first, np.flatnonzero(timed))
    last_of = np.concatenate([[-1], np.maximum.accumulate(latest)]) if count else \
        np.full(1, -1)
    events: list[tuple[float, float, OutputEvent]] = []   # (time, place in program order, ...)
    corners = []                                          # (event index, section, half length)
    for st in sets:
        time, where, move = 0.0, "before the first move", None
        j = int(last_of[st.after - first]) if 0 <= st.after - first <= count else -1
        if st.after and not plan.move_done(st.after - 1):
            continue                    # a plan stopped before the move's end (online)
        if j >= 0:
            move = int(plan.move_of[j])
            piece = traj.pieces[j]
            if piece.corner and move == st.after - 1:
                corners.append((len(events), j, piece.length / 2))
                where = "corner midpoint"
            else:
                time, where = float(plan.times[j, 1]), "between moves"
        elif before is not None and st.after:
            (time, move), where = before, "between moves"
        events.append((time, st.after - 0.5, OutputEvent(
            st.output, st.state, time, st.span.line, where, move, None,
            _statement(program.source, st.span))))
    if corners:     # the corner path's midpoint: its section-local s reaches half its length
        index, sec, half = (np.array(v) for v in zip(*corners))

        def reached(t):
            return (t >= plan.times[sec, 1]) | ((prof.section[prof.piece(t)] == sec)
                                                & (prof(t) >= half))
        found = plan.first_time(plan.times[sec, 0], plan.times[sec, 1], reached)
        for i, t in zip(index.tolist(), found.tolist()):
            events[i] = (t, events[i][1], replace(events[i][2], time=t))
    problems: list[Diagnostic] = []
    solve = []                                            # (move, target, trigger)
    timed_triggers = []                                   # events of triggers by time
    first_of = {}
    for j in np.flatnonzero(timed)[::-1]:
        first_of[int(plan.move_of[j])] = int(j)
    has_pieces = set(plan.move_of.tolist())
    for k, m in triggered:
        for tr in m.triggers:
            text = _statement(program.source, tr.span)
            if k not in has_pieces:
                problems.append(Diagnostic(in_context(m, f"{m.kind} has no path to switch "
                                                      f"output {tr.output} on"), tr.span,
                                           "its target is where the arm already is"))
                continue
            if k not in first_of:       # a plan stopped before the move (online): not reached
                continue
            start = float(plan.times[first_of[k], 0])
            end = float(plan.times[last_of[k + 1 - first], 1])
            done = plan.move_done(k)
            if tr.time is not None and not done and (tr.time < 0 or start + tr.time > end):
                continue                # the plan stops before (online): not reached
            if tr.time is not None:
                duration = end - start
                if abs(tr.time) > duration * (1 + 1e-12):
                    problems.append(Diagnostic(in_context(
                        m, f"DOUT's time {tr.offset_text} is beyond the {m.kind}'s duration "
                        f"({duration:.6g} s)"), tr.span,
                        "a time counts from the move's start, or back from its end when negative"))
                    continue
                time = start + tr.time if tr.time >= 0 else end + tr.time
                events.append((time, k, OutputEvent(tr.output, tr.state, time, tr.span.line,
                                                    "trigger", k, None, text)))
                timed_triggers.append(len(events) - 1)
                continue
            length = plan.programmed_length(k)
            if abs(tr.distance) > length * (1 + 1e-12) + 1e-12:
                problems.append(Diagnostic(in_context(
                    m, f"DOUT's distance {tr.offset_text} is beyond the {m.kind}'s length "
                    f"({length:.6g} mm)"), tr.span,
                    "a distance counts from the move's start, or back from its end when "
                    "negative"))
                continue
            target = tr.distance if tr.distance >= 0 else length + tr.distance
            solve.append((k, start, end, target, tr, text, done))
    if problems:
        raise ProgramError(folded(problems), program.path, program.source)
    if solve:       # the move's s column reaches the distance, on the move's own rows
        move, lo, hi, target = (np.array(v) for v in zip(*[row[:4] for row in solve]))

        def reached(t):
            mine = plan.move_of[prof.section[prof.piece(t)]] == move
            return (t >= hi) | (mine & (plan.s_column(t) >= target))
        found = plan.first_time(lo, hi, reached)
        for (k, _, end, d, tr, text, done), t in zip(solve, found.tolist()):
            if t >= end and not done:   # the plan stops before the distance (online)
                continue
            events.append((t, k, OutputEvent(tr.output, tr.state, t, tr.span.line, "trigger",
                                             k, d, text)))
    if timed_triggers:     # where along its move a trigger by time switches: the s there
        at = np.array([events[i][0] for i in timed_triggers])
        inside = plan.move_of[prof.section[prof.piece(at)]] == np.array(
            [events[i][2].move for i in timed_triggers])
        s_there = np.where(inside, plan.s_column(at), np.nan)
        for i, s in zip(timed_triggers, s_there.tolist()):
            events[i] = (events[i][0], events[i][1],
                         replace(events[i][2], distance=None if math.isnan(s) else s))
    return events
