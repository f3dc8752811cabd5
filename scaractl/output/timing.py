"""Cycle time per move and per part: when each move starts, how long it takes, the speed it
reached and what limited it; the time of each pass of a loop (``FOR``, ``WHILE``) or call.

The times come from the speed plan: a move runs from the start of its first speed section
to the start of the next move (the last: to the end of motion), so the moves' durations
tile the program's and add up to it. A move the arm is already at takes no time.

What limited a move is read from the planner's own data, on its longest section (what the
move mostly does): the section reached its cruise speed (the plan's speed within
:data:`REACHED` of :meth:`~scaractl.motion.profiles.section.SpeedSection.cruise`) or not.

- reached, at the feed: ``feed`` (a Cartesian move), ``JSPEED 80 %`` (a joint move: the
  slowest joint at that share of its speed limit);
- reached, at a cap below the feed: the limit that set the cap, as the section names it and
  the move's ``speed-lowered`` note says (``j2 speed``, ``TCP acceleration`` on a tight
  curve, ...);
- not reached: ``junction cap`` where a ``junction-capped`` note names the move's line,
  else the move is too short for its feed: ``ACCEL/DECEL`` (Cartesian), ``joint
  acceleration`` (joint moves); a section planned under its limits at points (the
  trapezoid where the joints bind) whose own box keeps less than ACCEL or DECEL names what
  holds its top speed (``j2 acceleration``);
- a ``WAIT``: ``wait``, or ``input 3`` for a ``WAIT DIN 3``;
- a timed joint motion (a JUMP's overlapped axis motions, a MOVJ blended in time: its plan's
  position is its time): ``JSPEED 80 %`` where some joint reached that share of its speed
  limit on it, else ``joint acceleration``.

The passes come from each move's ``context`` (the loops and calls that made it, outermost
first): a pass is a run of consecutive moves with the same context down to its depth.
"""

from __future__ import annotations

import re
from array import array
from dataclasses import asdict, dataclass

import numpy as np

from scaractl.motion.pieces import Trajectory
from scaractl.motion.profiles.profile import derivative_coefficients, horner

#: A section reached its cruise speed if the plan's speed came this close to it (share).
REACHED = 1e-3
#: Points per polynomial piece at which the plan's speed is evaluated for its peak.
SPEED_POINTS = 5
#: Points on a timed joint motion's part at which its joints' speeds are evaluated.
TIMED_POINTS = 257
#: A context entry: the statement's words, then where it is ("(line 4)", "(cell.scr:12)").
_ENTRY = re.compile(r"^(?P<what>.*) \((?P<where>[^()]*)\)$")


@dataclass(frozen=True)
class MoveTime:
    """One move's timing. ``start_s``, ``duration_s`` [s]; ``peak_speed`` the TCP's highest
    speed along it, sampled [mm/s]; ``limit``: what limited it (the module's docstring)."""

    index: int
    line: int
    file: str | None
    kind: str
    start_s: float
    duration_s: float
    peak_speed: float
    limit: str


@dataclass(frozen=True)
class PassTime:
    """One pass of a loop or call: ``what`` ("FOR col = 2", "CALL pick(P1)"), ``loop`` the
    statement it is a pass of ("FOR col", "CALL pick") and ``where`` it is ("line 12",
    "cell.scr:5"), ``depth`` (1: outermost), its moves ``first_move`` .. ``last_move`` and
    its ``start_s``, ``duration_s`` [s]."""

    what: str
    loop: str
    where: str
    depth: int
    first_move: int
    last_move: int
    start_s: float
    duration_s: float


@dataclass(frozen=True)
class LoopTime:
    """The passes of one loop or call statement: how many, and their durations' mean, least
    and most [s] (a FOR around one part each: the cycle time per part)."""

    loop: str
    where: str
    depth: int
    passes: int
    mean_s: float
    min_s: float
    max_s: float


@dataclass(frozen=True)
class Timing:
    """The timing table of a run: ``moves``, ``passes``, ``loops`` and the ``duration_s``.
    ``moves_total``, ``passes_total``: how many there are, where ``moves`` and ``passes``
    are the first of them (a long program's run block by block; None: all are listed)."""

    duration_s: float
    moves: tuple[MoveTime, ...]
    passes: tuple[PassTime, ...]
    loops: tuple[LoopTime, ...]
    moves_total: int | None = None
    passes_total: int | None = None

    def as_json(self) -> dict:
        out = {"duration_s": self.duration_s, "moves": [asdict(m) for m in self.moves],
               "passes": [asdict(p) for p in self.passes],
               "loops": [asdict(lp) for lp in self.loops]}
        for what, rows, total in (("moves", self.moves, self.moves_total),
                                  ("passes", self.passes, self.passes_total)):
            if total is not None and total > len(rows):
                out[f"{what}_omitted"] = total - len(rows)
        return out


def move_timing(traj: Trajectory, move_speed: np.ndarray | None = None) -> Timing:
    """The timing of ``traj``'s moves and passes; ``move_speed``: each move's sampled TCP
    peak speed [mm/s] (:attr:`~scaractl.output.analysis.StreamStats.move_speed`; none: 0)."""
    moves = traj.program.moves
    n = len(moves)
    plan = traj.plan
    times = plan.section_times()
    owner = np.array([p.move for p in traj.pieces], dtype=np.int64)
    start = np.full(n, np.nan)
    if len(owner):
        np.fmin.at(start, owner, times[:, 0])
    later = plan.duration      # a move with no section (already there) starts as the next one
    for i in range(n - 1, -1, -1):
        later = start[i] = later if np.isnan(start[i]) else min(start[i], later)
    end = np.append(start[1:], plan.duration)
    peaks = np.zeros(n)
    if move_speed is not None:
        m = min(n, len(move_speed))
        peaks[:m] = move_speed[:m]
    limits = _limits(traj, owner, times)
    rows = tuple(MoveTime(i, m.line, m.span.source.path if m.span and m.span.source else
                          traj.program.path, m.kind, float(start[i]), float(end[i] - start[i]),
                          float(peaks[i]), limits[i]) for i, m in enumerate(moves))
    passes = _passes(traj, start, end)
    return Timing(plan.duration, rows, passes, _loops(passes))


def _section_peaks(traj: Trajectory) -> np.ndarray:
    """The plan's highest speed in each section (its path units per second)."""
    prof = traj.plan.profile
    peaks = np.zeros(len(traj.plan.sections))
    if not len(prof.coeffs):
        return peaks
    T = np.diff(prof.breaks)
    tau = T[:, None] * np.linspace(0.0, 1.0, SPEED_POINTS)[None, :]
    dv = derivative_coefficients(prof.coeffs, 1)
    v = np.abs(horner(np.repeat(dv[:, None, :], SPEED_POINTS, axis=1), tau)).max(axis=1)
    np.maximum.at(peaks, prof.section, v)
    return peaks


def _limits(traj: Trajectory, owner: np.ndarray, times: np.ndarray) -> list[str]:
    """What limited each move (the module's docstring)."""
    junctions = junction_lines(traj.notes)
    return [limit.of(junctions) for limit in move_limits(traj, range(len(traj.program.moves)),
                                                          owner, times)]


@dataclass(frozen=True)
class Limit:
    """What limited a move, but for the junctions' notes: ``base``, or where the move did not
    reach its cruise speed and a ``junction-capped`` note names its line (``line``, as
    :func:`junction_lines` keys them), "junction cap"; then ``suffix`` (its corner paths' or
    transitions' own caps)."""

    base: str
    suffix: str = ""
    line: tuple | None = None

    def of(self, junctions: set) -> str:
        """The limit, given the lines that junction-capped notes name."""
        return ("junction cap" if self.line in junctions else self.base) + self.suffix


def junction_lines(notes) -> set:
    """The lines that ``junction-capped`` notes name, as :class:`Limit` keys them."""
    return {(id(n.span.source), n.span.line) for n in notes
            if n.code == "junction-capped" and n.span is not None}


def move_limits(traj: Trajectory, indices, owner: np.ndarray, times: np.ndarray) -> list[Limit]:
    """What limited moves ``indices`` of ``traj`` (whose pieces' moves are ``owner`` and
    sections' start and end times ``times``), each move's sections all in ``traj``; the
    junctions' notes are applied by :meth:`Limit.of` (a long program's plan, final a window
    at a time, knows them only at its end)."""
    moves, sections = traj.program.moves, traj.plan.sections
    peaks = _section_peaks(traj)
    took = np.nan_to_num(times[:, 1] - times[:, 0])
    sections_of: dict[int, list[int]] = {}
    for k, i in enumerate(owner.tolist()):
        sections_of.setdefault(i, []).append(k)
    out = []
    for i in indices:
        move = moves[i]
        wait = getattr(move, "wait_input", None)
        if move.kind == "WAIT":
            out.append(Limit(f"input {wait.input}" if wait is not None else "wait"))
            continue
        mine = sections_of.get(i)
        if not mine:
            out.append(Limit("none (already there)"))
            continue
        k = max(mine, key=lambda k: took[k])           # the longest: what the move mostly does
        sec, joint = sections[k], not traj.pieces[k].cartesian
        if traj.pieces[k].timed is not None:           # a JUMP, MOVJs blended in time
            out.append(Limit(_timed_limit(traj, traj.pieces[k], move)))
            continue
        line = None
        if peaks[k] >= sec.cruise() * (1.0 - REACHED):
            if sec.speed_cap < sec.feed * (1.0 - 1e-9):
                limit = sec.limit or "speed cap"
            else:
                limit = f"JSPEED {move.joint_speed * 100:g} %" if joint else "feed"
        elif sec.limits.points is not None and (sec.limits.accel < move.accel
                                                 or sec.limits.decel < move.decel):
            limit = sec.limit or "ACCEL/DECEL"     # (the joints' limits at points held it)
        else:
            limit = "joint acceleration" if joint else "ACCEL/DECEL"
            if move.span is not None:
                line = id(move.span.source), move.line
        # a ZONE's corner path, or the transition at a tangent junction into an arc, slower
        # than the rest of the move, held by a cap of its own
        suffix = ""
        for transition, word in ((False, "zone"), (True, "transition")):
            corners = {sections[c].limit for c in mine if c != k and traj.pieces[c].corner
                       and traj.pieces[c].transition == transition
                       and sections[c].limit and sections[c].speed_cap < sections[c].feed
                       and sections[c].speed_cap < sec.cruise() * (1.0 - REACHED)
                       and peaks[c] >= sections[c].cruise() * (1.0 - REACHED)}
            if corners - {limit}:
                suffix += f"; {word}: " + ", ".join(sorted(corners - {limit}))
        out.append(Limit(limit, suffix, line))
    return out


def _timed_limit(traj: Trajectory, piece, move) -> str:
    """What limited a timed joint motion (a JUMP's overlapped lift, traverse and descent, a
    MOVJ blended in time): its plan's position is its time, so the joints' own speeds tell
    (sampled on :data:`TIMED_POINTS` of the piece's part of the motion): some joint reached
    JSPEED of its speed limit, or none did (``joint acceleration``)."""
    lo, hi = piece.window
    if hi <= lo:
        return "joint acceleration"
    rates = piece.timed.joints(np.linspace(lo, hi, TIMED_POINTS), 2)[1]
    top = move.joint_speed * np.asarray(traj.robot.joint_speed, dtype=float)
    reached = np.max(np.abs(rates), axis=1) >= top * (1.0 - REACHED)
    return f"JSPEED {move.joint_speed * 100:g} %" if reached.any() else "joint acceleration"


def _entry(text: str) -> tuple[str, str, str]:
    """A context entry -> (what, the loop it is a pass of, where)."""
    match = _ENTRY.match(text)
    what, where = (match["what"], match["where"]) if match else (text, "")
    if what.startswith("FOR "):
        loop = what.split(" = ", 1)[0]
    elif what.startswith("WHILE"):
        loop = "WHILE"
    else:
        loop = what.split("(", 1)[0]
    return what, loop, where


def _passes(traj: Trajectory, start: np.ndarray, end: np.ndarray) -> tuple[PassTime, ...]:
    """The passes of every loop and call (not INCLUDEs), in the order they begin."""
    out: list[PassTime] = []
    passes = Passes(out.append)
    for i, move in enumerate(traj.program.moves):
        passes.add(tuple(move.context), float(start[i]))
    passes.finish(float(end[-1]) if len(end) else 0.0)
    out.sort(key=pass_order)
    return tuple(out)


def pass_order(p: PassTime) -> tuple[int, int]:
    """The order passes are listed in: as they begin, the outer first."""
    return p.first_move, p.depth


class Passes:
    """The passes of every loop and call (not INCLUDEs) of moves given one at a time, in
    order, with their contexts and start times: each pass handed to ``emit`` as it ends (the
    inner before the outer, so not in :func:`pass_order`)."""

    def __init__(self, emit) -> None:
        self.emit = emit
        self.open: list[tuple[tuple, int, float]] = []   # per depth: (the context down to
        self.moves = 0                                   # it, first move, its start [s])

    def add(self, context: tuple, start: float) -> None:
        """The next move: its context and start [s] (which ends the move before it)."""
        keep = 0
        while (keep < len(self.open) and keep < len(context)
               and self.open[keep][0] == context[:keep + 1]):
            keep += 1
        self._close(keep, start)
        for d in range(keep, len(context)):
            self.open.append((context[:d + 1], self.moves, start))
        self.moves += 1

    def finish(self, end: float) -> None:
        """The last move ends at ``end`` [s]: every pass still open ends there."""
        self._close(0, end)

    def _close(self, depth: int, end: float) -> None:
        while len(self.open) > depth:
            prefix, first, start = self.open.pop()
            what, loop, where = _entry(prefix[-1])
            if not what.startswith("INCLUDE"):
                self.emit(PassTime(what, loop, where, len(prefix), first, self.moves - 1, start,
                                   float(end - start)))


def _loops(passes: tuple[PassTime, ...]) -> tuple[LoopTime, ...]:
    """Each loop's or call's passes summed up, in the order they first begin."""
    loops = Loops()
    for p in passes:
        loops.add(p)
    return loops.times()


class Loops:
    """Each loop's or call's passes summed up (:class:`LoopTime`), the passes added in any
    order; listed in the order of their first passes (:func:`pass_order`)."""

    def __init__(self) -> None:
        self.groups: dict[tuple, list] = {}   # (loop, where, depth) -> [its first pass's
                                              # order, the passes' durations [s]]

    def add(self, p: PassTime) -> None:
        group = self.groups.setdefault((p.loop, p.where, p.depth), [pass_order(p), array("d")])
        group[0] = min(group[0], pass_order(p))
        group[1].append(p.duration_s)

    def times(self) -> tuple[LoopTime, ...]:
        return tuple(LoopTime(loop, where, depth, len(d), float(np.mean(d)), min(d), max(d))
                     for (loop, where, depth), (_, d)
                     in sorted(self.groups.items(), key=lambda item: item[1][0]))
