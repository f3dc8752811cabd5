"""The online queue's look-ahead: a program planned as it grows, like a CNC controller's
look-ahead buffer.

A :class:`Queue` is a program compiled, built and planned, with what it takes to go on: the
language state (:class:`~scaractl.lang.incremental.Compiled`), the pieces as more moves extend
them (:class:`~scaractl.motion.pieces.Growth`), the exit speed caps of the backward pass and the
pieces packed for sampling. :func:`appended` adds statements at a cost that does not grow with
the queue: only the new statements are compiled, only the new moves' pieces (and the last
move's corner with them) are built, and the speed is planned again only over the sections at
the end that the new ones change (backwards until the exit speed no longer changes, at most
:data:`WINDOW` sections: :func:`~scaractl.motion.profiles.plan.replan_end`); the plan before them, and
so every row already sent, stays as it was.

Where the look-ahead cannot go on from the queue (the new statements change the start, add a
timed feed change, or come before a pause, an abort's stop or a feed change of the plan; the
durations of the WAIT DINs decided so far, ``din``, differ from the queue's: an input ended
one), the queue is planned whole, exactly as ``scaractl run`` plans it.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace

import numpy as np

from scaractl.errors import Span
from scaractl.motion.inputs import with_waits
from scaractl.kinematics.robot import Robot
from scaractl.kinematics.scara import has_tool
from scaractl.lang.incremental import Compiled
from scaractl.lang.moves import Program
from scaractl.motion.profiles.plan import Stop, TimedFeed, exit_caps, plan_motion, replan_end
from scaractl.motion.sampler import pack
from scaractl.motion.pieces import Growth, Trajectory, build_growing, extend, planned


@dataclass(frozen=True)
class MoveInfo:
    """What the loop keeps of a move: its kind, source line and programmed feed [mm/s]."""

    kind: str
    line: int
    feed: float

    @property
    def span(self) -> Span:
        return Span.point(self.line, 1)

    @property
    def context(self) -> tuple[str, ...]:
        """The loops and calls that made the move: none kept (its line says where)."""
        return ()


@dataclass(frozen=True)
class Moves:
    """A plan's moves as three arrays (a sequence of :class:`MoveInfo`)."""

    kinds: np.ndarray
    lines: np.ndarray
    feeds: np.ndarray

    def __len__(self) -> int:
        return len(self.lines)

    def __getitem__(self, k: int) -> MoveInfo:
        return MoveInfo(str(self.kinds[k]), int(self.lines[k]), float(self.feeds[k]))


#: The look-ahead window [speed sections, about one a move, two with ZONE corners]: the most
#: sections at the end of the queue an append plans again.
WINDOW = 256
#: Queues kept for the next request (the last plans, by their text).
KEPT = 4


@dataclass(frozen=True, eq=False)
class Queue:
    """A program planned, and what its look-ahead goes on from."""

    text: str
    robot: Robot
    stops: tuple
    compiled: Compiled
    grown: Growth
    traj: Trajectory
    exits: np.ndarray            # each section's exit speed cap [mm/s]
    tables: object               # the pieces packed (:func:`scaractl.motion.sampler.pack`)
    piece_moves: np.ndarray      # each piece's move
    moves: Moves                 # kinds, lines and feeds of the moves
    windowed: bool = False       # planned by the look-ahead (not whole)
    bounded: bool = False        # ... and cut by the window
    #: each move's end time [s], once the session has timed them (:mod:`scaractl.online.session`)
    move_end: list = field(default_factory=list)
    #: the ``move_end`` of the queue this one went on from, and the first section planned again
    since: tuple = (None, 0)
    #: planned by the look-ahead: (the base's :func:`fingerprint`, its pieces kept, its
    #: profile's pieces kept, the new pieces packed): the plan as a change of the base's
    delta: tuple = ()
    #: the durations of the first WAIT DINs planned (:func:`~scaractl.motion.inputs.with_waits`)
    din: tuple = ()
    waits: int = 0               # the program's WAIT DINs
    triggers: int = 0            # the program's moves with DOUT triggers along them

    @property
    def outputs(self) -> bool:
        """Whether the program switches outputs (between moves or along them)."""
        return bool(self.triggers or getattr(self.program, "outputs", ()))

    @property
    def program(self) -> Program:
        return self.traj.program


_kept: list[Queue] = []      # the last first


def kept(text: str, robot: Robot, din: tuple = ()) -> Queue | None:
    """The queue of ``text`` planned last (in this process) with the WAIT DIN durations
    ``din``, if it is kept; else the last of ``text`` with others, if any (an input that
    ended a WAIT DIN: it is planned whole). (Texts are compared, not hashed: a long queue's
    text is a new string in every request.)"""
    found = None
    for queue in _kept:
        if len(queue.text) == len(text) and queue.text == text and queue.robot == robot:
            if queue.din == din:
                return queue
            found = found or queue
    return found


def keep(queue: Queue) -> Queue:
    _kept[:] = [queue] + [q for q in _kept if q.text is not queue.text][:KEPT - 1]
    return queue


def fingerprint(traj: Trajectory, tables) -> tuple:
    """What tells a plan from another of the same queue: its profile's length, its duration
    and its number of pieces."""
    return len(traj.plan.profile.breaks), float(traj.duration), len(tables.kind)


def whole(text: str, robot: Robot, stops=(), compiled: Compiled | None = None,
          din: tuple = ()) -> Queue:
    """``text`` compiled (unless ``compiled`` is given), built and planned whole, its first
    WAIT DINs lasting ``din`` [s]."""
    if compiled is None:
        compiled = Compiled.start(robot).then(text, text)
    program = with_waits(compiled.program, din)
    traj, grown = build_growing(program, robot, stops=stops)
    return _queue(text, robot, stops, compiled, grown, traj, din=tuple(din))


def restopped(queue: Queue, stops) -> Queue:
    """The same program planned whole with other stops (a pause, a resume, an abort)."""
    changes = [TimedFeed(c.time, c.feed) for c in queue.program.feed_changes]
    g = queue.grown
    plan = planned(queue.program, g.pieces,
                   lambda: plan_motion(g.sections, g.caps, changes, tuple(stops)))
    traj = Trajectory(queue.program, queue.robot, g.pieces, plan, g.start, queue.program.cycle)
    return _queue(queue.text, queue.robot, tuple(stops), queue.compiled, g, traj,
                  exits=queue.exits, tables=queue.tables, moves=queue.moves,
                  piece_moves=queue.piece_moves, din=queue.din, waits=queue.waits,
                  triggers=queue.triggers)


def appended(queue: Queue, text: str, stops=()) -> Queue:
    """``queue`` with the statements ``text`` after it (lines numbered on from its own),
    planned by the look-ahead where it can be, else whole. A program error raises
    :class:`~scaractl.errors.ProgramError` (spans numbered in the whole queue)."""
    full = queue.text + "\n" + text
    compiled = queue.compiled.then(text, full)
    program, old = compiled.program, queue.program
    stops = tuple(stops)
    if queue.din:            # the WAIT DINs decided (all among the queue's moves) as they were
        if queue.waits < len(queue.din):
            return whole(full, queue.robot, stops, compiled, queue.din)
        program = replace(program, moves=old.moves + program.moves[len(old.moves):])
    if (stops != queue.stops or program.start != old.start or program.cycle != old.cycle
            or program.feed_changes != old.feed_changes):
        return whole(full, queue.robot, stops, compiled, queue.din)
    # the start's joints are the first move's (its HAND, its TOOL's flange): the first moves
    # of a queue that had none with either are planned whole
    if not old.moves and program.moves and (program.moves[0].hand or has_tool(
            program.moves[0].tool)):
        return whole(full, queue.robot, stops, compiled, queue.din)
    # the look-ahead goes on after every event of the plan, and not from a stop
    if stops and isinstance(stops[-1], Stop):
        return whole(full, queue.robot, stops, compiled, queue.din)
    events = [c.time for c in program.feed_changes] + [e.time for e in stops]
    grown, cut = extend(queue.grown, program, queue.robot)
    old_plan = queue.traj.plan
    if cut == len(queue.grown.pieces) and len(grown.pieces) == cut:    # no new pieces
        traj = Trajectory(program, queue.robot, grown.pieces, old_plan, grown.start,
                          program.cycle)
        return _queue(full, queue.robot, stops, compiled, grown, traj, exits=queue.exits,
                      tables=queue.tables, piece_moves=queue.piece_moves, windowed=True,
                      before=queue, din=queue.din)
    again = planned(program, grown.pieces, lambda: replan_end(
        old_plan, queue.exits, grown.sections, grown.caps, min(cut, grown.replan),
        _override(program), max(events, default=-np.inf), WINDOW))
    if again is None:
        return whole(full, queue.robot, stops, compiled, queue.din)
    traj = Trajectory(program, queue.robot, grown.pieces, again.plan, grown.start, program.cycle)
    first = min(cut, len(queue.grown.pieces))
    # packed again from the first piece of the move the cut falls in: a move's progress spans
    # all its pieces, and a JUMP's parts count their TCP arc on from the part before
    first = int(np.searchsorted(queue.piece_moves[:first], grown.pieces[first].move, "left"))
    tail = pack(replace(traj, pieces=traj.pieces[first:]))
    kept_profile = int(np.searchsorted(old_plan.profile.section, again.first, side="left"))
    return _queue(full, queue.robot, stops, compiled, grown, traj, exits=again.exits,
                  tables=queue.tables.joined(first, tail),
                  delta=(fingerprint(queue.traj, queue.tables), first, kept_profile, tail),
                  piece_moves=np.concatenate([queue.piece_moves[:first], np.array(
                      [p.move for p in grown.pieces[first:]], np.int64)]),
                  windowed=True, bounded=again.bounded, before=queue,
                  since=(queue.move_end, again.first), din=queue.din)


def _override(program: Program) -> float | None:
    """The feed of the program's last feed change [mm/s] (None: none)."""
    if not program.feed_changes:     # of two at one time the later one (as plan_motion)
        return None
    return sorted(program.feed_changes, key=lambda c: c.time)[-1].feed


def _queue(text, robot, stops, compiled, grown, traj, exits=None, tables=None, moves=None,
           piece_moves=None, windowed=False, bounded=False, before: Queue | None = None,
           since=(None, 0), delta=(), din=(), waits=None, triggers=0) -> Queue:
    program = traj.program
    if exits is None:
        exits = exit_caps(grown.sections, grown.caps, _override(program))
    if tables is None:
        tables = pack(traj)
    if piece_moves is None:
        piece_moves = np.array([p.move for p in grown.pieces], np.int64)
    if moves is None:
        done = len(before.moves) if before is not None else 0
        new = program.moves[done:]
        fresh = Moves(np.array([m.kind for m in new], dtype=object),
                      np.array([m.line for m in new], np.int64),
                      np.array([m.feed for m in new], float))
        moves = fresh if before is None else Moves(
            *(np.concatenate([a, b]) for a, b in zip(
                (before.moves.kinds, before.moves.lines, before.moves.feeds),
                (fresh.kinds, fresh.lines, fresh.feeds))))
    if waits is None:        # the WAIT DINs and triggers: those before and the new moves'
        done = len(before.moves) if before is not None else 0
        new = program.moves[done:]
        waits = (before.waits if before is not None else 0) + sum(
            getattr(m, "wait_input", None) is not None for m in new)
        triggers = (before.triggers if before is not None else 0) + sum(
            bool(getattr(m, "triggers", ())) for m in new)
    else:
        triggers = before.triggers if before is not None else triggers
    return keep(Queue(text, robot, tuple(stops), compiled, grown, traj, exits, tables,
                      piece_moves, moves, windowed, bounded, since=since, delta=delta,
                      din=tuple(din), waits=waits, triggers=triggers))
