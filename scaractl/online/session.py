"""The online interpolator: a queue of statements, planned and sampled as the stream goes.

The session keeps the program received so far as text and plans it as ``scaractl run``
would (same language, planner, kinematics and sampler); the plan always ends at rest at the
end of the queue. Where it planned the queue last, an append goes on from that plan
(:mod:`scaractl.online.lookahead`: only the new statements compiled, only the new moves built, the
speed planned again over a window at the end), else the queue is planned whole. Every change
comes at the stream's current time and only changes what follows it:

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

Phases (:attr:`OnlineSession.phase`) and what each request does in each (every other pair
is refused with :class:`OnlineError`, nothing changed):

============  ==============  ============  ==========  ==========  ===========
phase         append          feed          pause       resume      abort
============  ==============  ============  ==========  ==========  ===========
``idle``      -> moving       next moves    refused     refused     no change
``moving``    joins           now           -> pausing  refused     -> aborting
``pausing``   queued          now           refused     -> moving   -> aborting
``paused``    queued          on resume     refused     -> moving   -> idle
``aborting``  after the stop  after stop    refused     refused     drops those
============  ==============  ============  ==========  ==========  ===========

(``pausing`` / ``aborting`` end at rest: ``paused`` / ``idle``; a resume with nothing left
after the pause: ``idle``. A resume while still
braking ends the stop and goes on at once; an abort while aborting drops what was queued
for after the stop.)

A request is done in three steps so that planning can run away from the stream (the server
runs :func:`plan` in a worker process, :mod:`scaractl.online.worker`): :meth:`OnlineSession.propose`
(cheap: what to plan, a :class:`Job` of text and arrays), :func:`plan` (checks, compiles,
plans and makes the sampler: the costly part, touches no session state) and
:meth:`OnlineSession.commit` (cheap: takes the plan over if the stream has not moved past
the time it acts at; else it says what to plan instead). The plain methods (``append``,
``pause`` ...) do the three in a row.

Times here are stream times [s]: rows are at k * Ts. Line numbers of rows (``line``) are the
clients' own: the lines of all accepted appends in order, as one program (0 for the lines
the server adds: the ``CYCLE``, ``WAIT`` s before late appends, ``START`` after an abort).
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field, replace

import numpy as np

from scaractl.online import lookahead
from scaractl.errors import Diagnostic, ProgramError, ScaraError, Span
from scaractl.kinematics.robot import Robot
from scaractl.kinematics.scara import forward
from scaractl.lang import compile_program
from scaractl.lang import units as u
from scaractl.lang.collector import collector_paused
from scaractl.lang.parser import MOTIONS
from scaractl.motion.profiles.plan import Go, Plan, Stop
from scaractl.motion.profiles.profile import Profile
from scaractl.motion.sampler import COLUMNS, Chunk, Sampler, _continue_j1
from scaractl.motion.pieces import Trajectory
from scaractl.motion.planned import build
from scaractl.motion.inputs import input_waits
from scaractl.motion.outputs import OutputTimeline
from scaractl.online.worker import slim

_MOTION_WORDS = (*MOTIONS, "WAIT", "START", "DOUT")
#: Statements (non-blank lines) accepted in one append.
MAX_APPEND = 10_000
#: Statements queued in one stretch of planning (until an abort starts a new one).
MAX_QUEUE = 50_000
#: Diagnostics returned for a refused append (the rest are counted).
MAX_DIAGNOSTICS = 20
#: A resume while braking goes on this long after the stop's end [s].
GO_AFTER_S = 1e-9
#: Plans of one request before it gives up (the stream moving on while it plans).
ATTEMPTS = 4
#: A feed in percent of the programmed one: (0, 1e6] %, at least 1e-4 % (the range of the
#: language's VJ= shares, above 100 % too); the feed it gives must be within SPEED's range.
FEED_PERCENT = u.Kind("share", "%", {"%": 1.0}, largest=1e6, smallest=1e-4)
PHASES = ("idle", "moving", "pausing", "paused", "aborting", "waiting")


class OnlineError(ScaraError):
    """A request the session cannot honour now (e.g. resume while nothing is paused)."""


@dataclass
class RefusedProgram(ProgramError):
    """A refused request's first :data:`MAX_DIAGNOSTICS` diagnostics, rendered once (where
    it was planned); ``count``: all of them."""

    count: int = 0
    text: str | None = None

    def __post_init__(self) -> None:
        if self.text is None:
            more = self.count - len(self.diagnostics)
            self.text = ProgramError.render(self) + (
                f"\n... and {more} more errors" if more > 0 else "")
        Exception.__init__(self, self.text)

    def render(self) -> str:
        return self.text

    def __reduce__(self):
        return RefusedProgram, (self.diagnostics, self.path, None, self.count, self.text)


@dataclass(eq=False)
class _Epoch:
    """A stretch of the stream planned as one program (a new one begins after an abort)."""

    text: str                        # the program: its statements, joined by newlines
    owners: np.ndarray               # each line's number as the clients sent it (0: the server's)
    start_q: np.ndarray              # joints where the epoch begins, before any plan
    offset: int = 0                  # stream row index of the epoch's row 0
    statements: int = 1              # non-blank lines
    stops: list = field(default_factory=list)
    traj: Trajectory | None = None   # slim (:func:`scaractl.online.worker.slim`)
    sampler: Sampler | None = None
    move_end: np.ndarray | None = None   # each move's end time (inf: not reached yet) [s]
    mine: np.ndarray | None = None       # each move: whether a client's (not a server's WAIT)
    line_map: np.ndarray | None = None   # program line -> the clients' line number
    din: tuple = ()                      # the durations of the WAIT DINs decided so far [s]
    din_waits: tuple = ()                # each WAIT DIN of the plan (Planned.din_waits)

    @property
    def lines(self) -> int:
        return len(self.owners)


@dataclass
class Job:
    """What :func:`plan` plans: text, numbers and arrays only (it crosses to a process)."""

    op: str                          # append | feed | pause | resume | abort
    base: str                        # the epoch's program so far
    owners: np.ndarray
    statements: int
    stops: tuple
    cycle: float
    new: str = ""                    # append: the text sent
    first_line: int = 1              # append: the clients' number of its first line
    server_line: str | None = None   # a line of the server's after the base (WAIT, SPEED AT)
    din: tuple = ()                  # the durations of the WAIT DINs decided so far [s]
    #: the :func:`~scaractl.online.lookahead.fingerprint` of the epoch's plan, when an append planned
    #: by the look-ahead may come back as a change of it (:attr:`Planned.delta`)
    base_plan: tuple | None = None


@dataclass
class Proposal:
    """A change to plan: the job, the epoch it changes and the row it acts at."""

    op: str
    args: dict
    epoch: _Epoch
    job: Job
    at_row: int                      # the stream's next row must not be past this at commit
    result: dict = field(default_factory=dict)


@dataclass
class Planned:
    """A :class:`Job` planned (by :func:`plan`), or the reason it cannot be."""

    text: str = ""                   # the program planned
    owners: np.ndarray | None = None
    statements: int = 0
    new_lines: int = 0               # append: lines of the text sent
    traj: Trajectory | None = None
    sampler: Sampler | None = None
    move_end: np.ndarray | None = None
    mine: np.ndarray | None = None
    line_map: np.ndarray | None = None
    after: tuple | None = None       # an abort: (text, owners, joints) of the epoch after it
    din_waits: tuple = ()            # each WAIT DIN: (start [s], input, state, timeout, line)
    windowed: bool = False           # planned by the look-ahead (:mod:`scaractl.online.lookahead`)
    bounded: bool = False            # ... cut by its window
    #: the plan as a change of the job's base plan: (its pieces kept, its profile's pieces
    #: kept, the new pieces packed); ``traj``'s profile holds only the new pieces, no sampler
    delta: tuple | None = None
    error: ScaraError | None = None
    seconds: float = 0.0             # how long planning took [s]


def plan(job: Job, robot: Robot) -> Planned:
    """The costly step of a request: check and compile the proposed program, plan it and
    make its sampler (in any thread or process). Refusals come back in
    :attr:`Planned.error`, program errors numbered as the client sent them."""
    began = time.perf_counter()
    out, added = Planned(), 0
    try:
        out.text, out.owners, out.statements, added = _program(job, out)
        # the collector paused: a plan makes many objects that all survive, and the queue's
        # long tuples would be traversed in every young collection (25 % of an append's
        # time at 10 000 queued moves)
        with collector_paused(promote=False):
            queue = _queue(job, out.text, robot)
        traj = queue.traj
        # each WAIT DIN's start in the new plan (none: nothing to time)
        out.din_waits = input_waits(queue.program, traj) if queue.waits else ()
        # (no output switched: no timeline to make, whatever the queue's length)
        sampler = Sampler(traj, tables=queue.tables,
                          outputs=None if queue.outputs else OutputTimeline(()))
        stopped = bool(job.stops) and isinstance(job.stops[-1], Stop)
        known, first = queue.since
        out.move_end = _move_ends(traj, stopped, queue.piece_moves,
                                  known[0] if known else None, first)
        queue.move_end[:] = [out.move_end]
        out.line_map = np.concatenate([[0], out.owners]).astype(np.int64)
        out.mine = out.line_map[queue.moves.lines] > 0
        out.windowed, out.bounded = queue.windowed, queue.bounded
        if job.op == "abort":
            q = _end_joints(sampler, traj)
            lines, owners = _kept(out.text, out.owners)
            start = "START J(" + ", ".join(f"{v:.17g}" for v in q) + ")"
            out.after = ("\n".join(lines + [start]), np.append(owners, 0), q)
        out.traj, out.sampler = slim(traj, sampler, queue.moves)
        if job.base_plan is not None and queue.delta and queue.delta[0] == job.base_plan:
            # what crosses back to the session grows with the new moves, not with the queue
            _, first, keep, tail = queue.delta
            prof = traj.plan.profile
            out.traj = replace(out.traj, plan=Plan(Profile(
                prof.breaks[keep:], prof.coeffs[keep:], prof.section[keep:]), ()))
            # (and the plan's output switches, made from its moves, which do not cross)
            out.sampler, out.delta = None, (first, keep, tail, sampler.outputs)
    except RefusedProgram as error:
        out.error = error
    except ProgramError as error:
        out.error = _numbered_as_sent(error, job.new, added) if job.op == "append" else \
            _bounded(error)
    except ScaraError as error:
        out.error = error
    out.seconds = time.perf_counter() - began
    return out


def _queue(job: Job, text: str, robot: Robot) -> lookahead.Queue:
    """The queue ``text`` planned: from the queue of the job's base if this process planned
    it last with the same WAIT DIN durations (a pause, resume or abort plans its pieces again
    with the new stop; an append or a feed goes on from it), else whole (an input that ends
    a WAIT DIN changes a move before the end: planned whole)."""
    din = tuple(job.din)
    base = lookahead.kept(job.base, robot, din)
    if base is None:
        return lookahead.whole(text, robot, job.stops, din=din)
    if base.din != din:          # an earlier WAIT DIN's duration changed: planned whole
        return lookahead.whole(text, robot, job.stops,
                               base.compiled if text == job.base else None, din)
    if text == job.base:
        return base if base.stops == tuple(job.stops) else lookahead.restopped(base, job.stops)
    return lookahead.appended(base, text[len(job.base) + 1:], job.stops)


def _program(job: Job, out: Planned) -> tuple[str, np.ndarray, int, int]:
    """The program a job plans: its text, line owners, statements, and the lines before the
    new ones (append); an append is checked first (its size, no CYCLE)."""
    if job.op not in ("append", "feed"):
        return job.base, job.owners, job.statements, 0
    server = [job.server_line] if job.server_line else []
    new = job.new.splitlines() if job.op == "append" else []
    statements = sum(1 for line in new if line.strip())
    if statements > MAX_APPEND:
        raise OnlineError(f"append of {statements} statements: at most {MAX_APPEND} in one "
                          "append (send the rest in further appends)")
    if job.statements + statements > MAX_QUEUE:
        raise OnlineError(f"the queue would hold {job.statements + statements} statements: "
                          f"at most {MAX_QUEUE} until an abort starts afresh")
    for k, line in enumerate(new, 1):
        word, column = _keyword(line), len(line) - len(line.lstrip()) + 1
        if word == "CYCLE":
            raise RefusedProgram([Diagnostic(
                f"CYCLE cannot be appended: the stream's cycle is the server's "
                f"({job.cycle * 1e3:g} ms, set by --cycle)", Span.point(k, column, 5))],
                "<message>", job.new, count=1)
        if word == "SHAPER" and [w.lower() for w in line.split()[1:2]] != ["off"]:
            raise RefusedProgram([Diagnostic(
                "SHAPER cannot be appended: the online stream is not shaped (a stretch is "
                "shaped on its whole plan, which grows here as moves come)",
                Span.point(k, column, 6),
                "shape the program offline: scaractl run shapes every stretch")],
                "<message>", job.new, count=1)
    out.new_lines = len(new)
    owners = np.concatenate([job.owners, np.zeros(len(server), np.int64),
                             np.arange(job.first_line, job.first_line + len(new), dtype=np.int64)])
    text = "\n".join([job.base, *server, *new])
    return text, owners, job.statements + statements + len(server), len(job.owners) + len(server)


def _kept(text: str, owners: np.ndarray) -> tuple[list[str], np.ndarray]:
    """The lines of a program that outlive its moves, and their owners: the state the next
    epoch starts from, never a replay of what ran. Top-level definitions (names, points,
    TOOL / FRAME / PALLET definitions, whole PROCs) are kept; of each modal setting (SPEED,
    ZONE, HAND, TOOL n, FRAME f ...) the last; motions, WAITs, DOUTs, feed changes (times in
    the plan), CALLs and whole FOR / WHILE / IF blocks are dropped (they made moves, and a
    name they assign ends with them). So what an abort carries over is the state, its size
    independent of how much was queued and how often it was aborted."""
    lines = text.splitlines()
    keep, last, depth, in_proc = [], {}, 0, False
    for k, line in enumerate(lines):
        word = _keyword(line)
        if word in _OPENERS:
            if depth == 0:
                in_proc = word == "PROC"
            depth += 1
        elif word in _CLOSERS and depth:
            depth -= 1
            if depth == 0 and in_proc:
                keep.append(k)
            continue
        if depth:
            if in_proc:
                keep.append(k)
            continue
        if (not word or word.startswith("#") or word in _MOTION_WORDS or word == "CALL"
                or " AT " in line.upper()):
            continue
        if word in _MODAL and "=" not in line:
            last[word] = k                   # the last of each modal setting
            continue
        keep.append(k)
    keep = sorted(keep + list(last.values()))
    return [lines[k] for k in keep], np.asarray(owners)[keep]


#: Block openers and closers (a block nests in another of any kind).
_OPENERS = ("FOR", "WHILE", "IF", "PROC")
_CLOSERS = ("NEXT", "WEND", "ENDIF", "ENDPROC")
#: Settings in force until the next of their kind (with no ``=``: a TOOL or FRAME selected).
_MODAL = ("CYCLE", "PROFILE", "ACCEL", "DECEL", "JERK", "SPEED", "JSPEED", "HAND", "ZONE",
          "LIMZ", "ARCH", "TOOL", "FRAME")


class OnlineSession:
    """Statements in, rows out. Not thread-safe: one owner calls it (the server's loop);
    only :func:`plan` may run elsewhere."""

    def __init__(self, robot: Robot, cycle: float = 0.002) -> None:
        self.robot = robot
        self.cycle = cycle
        first = f"CYCLE {cycle * 1e3:.12g} ms"
        home = build(compile_program(first + "\n", robot, path="<queue>"), robot).start
        self.epoch = _Epoch(first, np.zeros(1, np.int64), np.asarray(home, float))
        self.after: _Epoch | None = None     # after an abort: the epoch that follows the stop
        self._after_base: tuple | None = None   # what that epoch began with
        self.row = 0                 # the next row to send, in the epoch's numbering
        self.sent = 0                # rows sent in all
        self.paused = False
        self.lines_received = 0      # lines of the accepted appends (the clients' numbering)
        self.plan_s = 0.0            # how long the last plan took [s]
        self._last: Chunk | None = None      # the last rows sent (two at most)
        self.inputs: dict[int, bool] = {}    # the digital inputs as the clients last said
        self.waiting: dict | None = None     # the WAIT DIN the arm stands at, if any
        self.notices: list[str] = []         # timeouts for the server to tell every client
        self.clock = time.monotonic          # a paced stream's timeouts run in wall time
        #: plans of appends come back as changes of the plan held (set where they cross to
        #: another process: ``scaractl serve``)
        self.deltas = False

    # -- state ----------------------------------------------------------------------------
    @property
    def time(self) -> float:
        """Stream time of the next row [s]."""
        return (self.epoch.offset + self.row) * self.cycle

    def _local(self, row: int | None = None) -> float:
        return (self.row if row is None else row) * self.cycle

    @property
    def moving(self) -> bool:
        """Whether rows of the plan are still to come (the end of the queue not reached)."""
        ep = self.epoch
        return ep.traj is not None and ep.traj.duration > 0 and self.row < ep.sampler.count

    @property
    def phase(self) -> str:
        """One of :data:`PHASES` (see the module's table)."""
        if self.after is not None:
            return "aborting"
        if self.waiting is not None:
            return "waiting"
        if self.paused:
            return "pausing" if self.moving else "paused"
        return "moving" if self.moving else "idle"

    def _last_local(self) -> float:
        return float(self._last.columns["t"][-1]) - self.epoch.offset * self.cycle

    def queued_moves(self) -> int:
        """Moves the clients queued that have not finished (the one under way included)."""
        count = 0
        done = self._last_local() if self._last is not None else -math.inf
        for ep, now in ((self.epoch, done), (self.after, -math.inf)):
            if ep is None or ep.traj is None:
                continue
            ends = ep.move_end
            if ep is self.epoch and self.after is not None:
                ends = np.where(np.isinf(ends), -np.inf, ends)     # dropped by the abort
            count += int(np.count_nonzero(ep.mine & (ends > max(now, 0.0) + 1e-12)))
        return count

    def state(self) -> dict:
        traj = self.epoch.traj
        last = self._last.columns if self._last is not None else None
        end = None if traj is None else self.epoch.offset * self.cycle + traj.duration
        return {"time_s": self.time, "rows_sent": self.sent, "phase": self.phase,
                "moving": self.moving, "paused": self.paused,
                "queued_moves": self.queued_moves(), "lines_received": self.lines_received,
                "waiting_for": None if self.waiting is None else {
                    k: v for k, v in self.waiting.items() if not k.startswith("_")},
                "end_of_queue_s": end,
                "pose": None if last is None else [float(last[c][-1]) for c in ("x", "y", "z", "phi")],
                "joints": None if last is None else [float(last[c][-1]) for c in ("j1", "j2", "j3", "j4")]}

    # -- requests, in one go ---------------------------------------------------------------
    def append(self, text: str):
        """Queue statements (one or many lines); returns how many moves they add. A program
        that does not compile or cannot be planned raises :class:`ProgramError`, its lines
        numbered as in ``text``, and nothing queued changes."""
        return self.request("append", text=text)["moves"]

    def feed(self, value: float | None = None, percent: float | None = None) -> float:
        """The feed of the motion under way and of later moves without ``V=``, now: ``value``
        [mm/s], or ``percent`` of the feed programmed for the move under way (the next one
        when the arm stands). Returns the feed set [mm/s]."""
        return self.request("feed", value=value, percent=percent)["feed_mm_s"]

    def pause(self) -> None:
        self.request("pause")

    def resume(self) -> None:
        self.request("resume")

    def abort(self) -> None:
        """Stop as fast as the limits allow; drop the rest of the queue."""
        self.request("abort")

    def request(self, op: str, lead_rows: int = 0, **args) -> dict:
        """``op`` proposed, planned here and committed; its result."""
        step = self.propose(op, lead_rows, **args)
        for _ in range(ATTEMPTS):
            if not isinstance(step, Proposal):
                return step
            step = self.commit(step, plan(step.job, self.robot), lead_rows)
        return gave_up(step)

    # -- requests, in three steps ----------------------------------------------------------
    def propose(self, op: str, lead_rows: int = 0, **args) -> Proposal | dict:
        """What ``op`` needs planned, acting ``lead_rows`` rows after the next one (the
        time planning takes in real time); or its result when nothing needs planning.
        Refusals raise :class:`OnlineError`."""
        if op not in ("append", "feed", "pause", "resume", "abort", "input"):
            raise OnlineError(f"unknown request {op!r}")
        return getattr(self, f"_propose_{op}")(lead_rows, **args)

    def commit(self, p: Proposal, planned: Planned, lead_rows: int = 0) -> Proposal | dict:
        """Take ``planned`` (the plan of ``p``) over; its result. If the stream has moved past
        the row it acts at (or an append no longer joins), the :class:`Proposal` to plan
        instead. A refusal raises (:class:`OnlineError`, :class:`ProgramError`)."""
        self.plan_s = planned.seconds
        if planned.error is not None:
            raise planned.error
        if planned.delta is not None:
            planned = self._joined(p, planned)
            if planned is None:          # the epoch's plan is not the one it changes
                return replace(p, job=replace(p.job, base_plan=None))
        current = p.epoch is self.epoch
        if not (current or p.epoch is self.after):
            return self.propose(p.op, lead_rows, **p.args)          # the abort's stop ended
        if p.op == "append":
            # it joins if it gives the rows sent meanwhile; else (the arm has begun to brake,
            # or the stream has gone past the WAIT's end) it follows a WAIT until later
            if current and not self._agrees(planned):
                return self._after_wait(p, lead_rows)
        elif current and self.row > p.at_row:
            return self.propose(p.op, lead_rows, **p.args)          # the stream moved on
        ep = p.epoch
        ep.text, ep.owners, ep.statements = planned.text, planned.owners, planned.statements
        ep.stops = list(p.job.stops)
        ep.traj, ep.sampler, ep.move_end = planned.traj, planned.sampler, planned.move_end
        ep.mine, ep.line_map = planned.mine, planned.line_map
        ep.din, ep.din_waits = tuple(p.job.din), planned.din_waits
        if p.op == "input":
            self.waiting = None
        result = dict(p.result)
        if p.op != "append":             # the stream time it acts at [s]
            result["acts_at_s"] = (ep.offset + p.at_row) * self.cycle if current else None
        if p.op == "append":
            result = {"moves": int(np.count_nonzero(planned.mine)) - p.result["_before"],
                      "first_line": self.lines_received + 1}
            self.lines_received += planned.new_lines
        elif p.op == "pause":
            self.paused = True
        elif p.op == "resume":
            self.paused = False
        elif p.op == "abort":
            self.paused = False
            text, owners, q = planned.after
            self._after_base = planned.after
            self.after = _Epoch(text, owners, q, statements=len(owners))
            if not self.moving:                  # stopped already: the next epoch is now
                self._next_epoch()
        return result

    def _target(self) -> _Epoch:
        """The epoch new statements go to: after an abort, the one after the stop."""
        return self.after if self.after is not None else self.epoch

    def _job(self, op: str, ep: _Epoch, stops=None, **kw) -> Job:
        kw.setdefault("din", tuple(ep.din))
        if self.deltas and op == "append" and ep.traj is not None:
            kw["base_plan"] = lookahead.fingerprint(ep.traj, ep.sampler.tables)
        return Job(op, ep.text, ep.owners, ep.statements,
                   tuple(ep.stops if stops is None else stops), self.cycle, **kw)

    def _joined(self, p: Proposal, planned: Planned) -> Planned | None:
        """A plan that came back as a change of the epoch's (:attr:`Planned.delta`), whole;
        None if the epoch holds another plan than the one it changes."""
        ep = p.epoch
        if ep.traj is None or lookahead.fingerprint(ep.traj, ep.sampler.tables) != p.job.base_plan:
            return None
        first, keep, tail, outputs = planned.delta
        old, new = ep.traj.plan.profile, planned.traj.plan.profile
        traj = replace(planned.traj, plan=Plan(Profile(
            np.concatenate([old.breaks[:keep], new.breaks]),
            np.concatenate([old.coeffs[:keep], new.coeffs]),
            np.concatenate([old.section[:keep], new.section])), ()))
        sampler = Sampler(traj, tables=ep.sampler.tables.joined(first, tail), outputs=outputs)
        return replace(planned, traj=traj, sampler=sampler, delta=None)

    def _propose_append(self, lead_rows: int, text: str) -> Proposal | dict:
        if not isinstance(text, str):
            raise OnlineError("append needs \"text\": one statement or a whole program")
        if not text.strip():
            first = self.lines_received + 1
            self.lines_received += len(text.splitlines())
            return {"moves": 0, "first_line": first}
        ep = self._target()
        before = int(np.count_nonzero(ep.mine)) if ep.traj is not None else 0
        job = self._job("append", ep, new=text, first_line=self.lines_received + 1)
        p = Proposal("append", {"text": text}, ep, job, self.row + lead_rows,
                     result={"_before": before})
        if self.phase == "idle" and self._last is not None and self._last_local() >= 0:
            return self._after_wait(p, lead_rows)    # at rest at the end of the queue
        return p

    def _after_wait(self, p: Proposal, lead_rows: int) -> Proposal:
        """The append ``p`` after a WAIT until the row it acts at: the arm ends its stop."""
        ep = p.epoch
        done = ep.traj.duration if ep.traj else 0.0
        at = self.row + lead_rows
        wait = f"WAIT {max(0.0, self._local(at) - done):.17g} s"
        return replace(p, job=replace(p.job, server_line=wait), at_row=at)

    def _propose_feed(self, lead_rows: int, value=None, percent=None) -> Proposal:
        ep = self._target()
        at = 0 if ep is self.after else self.row + lead_rows
        if percent is not None:
            wrong = FEED_PERCENT.problem(percent, "feed percent", positive=True)
            if wrong:
                raise OnlineError(wrong)
            base = self._programmed_feed(ep, self._local(at))
            value = base * float(percent) / 100.0
            wrong = u.SPEED.problem(value, f"feed: {float(percent):g} % of {base:g} mm/s",
                                    positive=True)
        else:
            wrong = u.SPEED.problem(value, "feed value", positive=True)
        if wrong:                     # the range of SPEED in the language
            raise OnlineError(wrong)
        value = float(value)
        line = f"SPEED {value:.17g} AT {self._local(at):.17g} s"
        return Proposal("feed", {"value": None if percent is not None else value,
                                 "percent": percent}, ep,
                        self._job("feed", ep, server_line=line), at,
                        result={"feed_mm_s": float(value)})

    def _programmed_feed(self, ep: _Epoch, local: float) -> float:
        """The feed programmed (``V=`` or ``SPEED``) for the move under way at ``local`` [s]
        (the next one when the arm stands, else the last one) [mm/s]."""
        moves = ep.traj.program.moves if ep.traj is not None else ()
        if not len(moves):
            raise OnlineError("feed in percent needs a move queued (its programmed feed is "
                              "the 100 %); give \"value\" in mm/s instead")
        ahead = np.flatnonzero(ep.move_end > local + 1e-12)
        return float(moves[int(ahead[0]) if ahead.size else len(moves) - 1].feed)

    def _propose_pause(self, lead_rows: int) -> Proposal:
        phase = self.phase
        if phase != "moving":
            raise OnlineError({"pausing": "already pausing", "paused": "already paused",
                               "aborting": "the arm is stopping after an abort",
                               "waiting": "the arm stands at a WAIT DIN (abort drops the "
                                          "queue)"}.get(
                phase, "nothing to pause: the arm is not moving"))
        return self._with_stop("pause", Stop, lead_rows)

    def _propose_resume(self, lead_rows: int) -> Proposal:
        if self.phase not in ("pausing", "paused"):
            raise OnlineError("nothing to resume: the motion is not paused")
        # the planner resumes from rest: while still braking, the arm ends its stop (the
        # plan, stopped, ends there) and goes on at once; a go at the very end of the stop
        # may be taken as before it (and ignored), hence a nanosecond after
        end = self.epoch.traj.duration + GO_AFTER_S
        return self._with_stop("resume", lambda t: Go(max(t, end)), lead_rows)

    def _propose_input(self, lead_rows: int, input: int, state: bool) -> Proposal | dict:
        """A digital input's new level; the WAIT DIN the arm stands at, if it is for this
        level, ends at the row the request acts at."""
        if not 1 <= input <= self.robot.inputs:
            raise OnlineError(f"input {input} is out of range: the robot has inputs "
                              f"1..{self.robot.inputs} ([io] inputs)")
        self.inputs[int(input)] = bool(state)
        w = self.waiting
        if w is None or w["input"] != input or w["state"] != ("on" if state else "off"):
            return {"resumes": False}
        if w["timed_out"]:
            raise OnlineError(f"the WAIT DIN at line {w['line']} has timed out: the queue stays "
                              "stopped; abort drops it")
        ep, at = self.epoch, self.row + lead_rows
        duration = max(0.0, self._local(at) - w["_start"])
        return Proposal("input", {"input": input, "state": state}, ep,
                        self._job("input", ep, din=ep.din + (duration,)), at,
                        result={"resumes": True, "waited_s": duration})

    def _propose_abort(self, lead_rows: int) -> Proposal | dict:
        if self.waiting is not None:         # standing at a WAIT DIN: nothing to brake
            rest = self._rest_row(self._last)
            self._last = Chunk({**rest.columns, "t": self._last.columns["t"][-1:]}, rest.rates,
                               rest.cartesian)
            self.halt()
            return {}
        if self.phase == "aborting":         # what was queued for after the stop goes too
            text, owners, q = self._after_base
            self.after = _Epoch(text, owners, q, statements=len(owners))
            return {}
        if self.phase == "idle":
            return {}
        return self._with_stop("abort", lambda t: Stop(t, fast=True), lead_rows)

    def _with_stop(self, op: str, event, lead_rows: int) -> Proposal:
        ep, at = self.epoch, self.row + lead_rows
        return Proposal(op, {}, ep, self._job(op, ep, stops=ep.stops + [event(self._local(at))]),
                        at)

    # -- rows -----------------------------------------------------------------------------
    def take(self, count: int) -> Chunk | None:
        """Up to ``count`` next rows of the stream, or None when the arm stands at the end of
        the queue (or paused and stopped)."""
        if self.after is not None and not self.moving:
            self._next_epoch()
        ep = self.epoch
        stop = self._wait_row()              # also notes a wait reached at the queue's end
        if not self.moving:
            return None
        end = min(self.row + count, ep.sampler.count, stop)
        if end <= self.row:                  # standing at a WAIT DIN
            return None
        before = self._last
        j1 = float(before.columns["j1"][-1]) if before is not None else float(ep.traj.start[0])
        rate = [r[-1] for r in before.rates] if before is not None else None
        chunk = ep.sampler.rows_between(self.row, end, j1, rate)
        self.row = end
        chunk.columns["t"] = chunk.columns["t"] + ep.offset * self.cycle
        chunk.columns["line"] = ep.line_map[chunk.columns["line"]]
        self.sent += len(chunk)
        self._last = chunk[-2:]
        if self.after is not None and not self.moving:    # the abort's stop is over
            self._next_epoch()
        return chunk

    def _wait_row(self) -> int:
        """The row after which the stream stops for the next WAIT DIN not yet over (a big
        number if none): rows are sent up to its start, at rest; there the input is looked
        at (the clients' last word), and the arm waits for it, or the TIMEOUT runs out."""
        ep = self.epoch
        while len(ep.din) < len(ep.din_waits):
            start, number, state, timeout, line = ep.din_waits[len(ep.din)]
            row = math.floor(start / self.cycle + 1e-9) + 1
            if self.row < row:
                return row
            if self.waiting is None:
                if self.inputs.get(number, False) == state:
                    ep.din = ep.din + (0.0,)      # the input is there already: no wait
                    continue
                self.waiting = {"input": number, "state": "on" if state else "off",
                                "line": int(ep.line_map[line]) if ep.line_map is not None
                                else line, "since_s": ep.offset * self.cycle + start,
                                "timeout_s": timeout, "timed_out": False, "_start": start,
                                "_row": self.row, "_wall": self.clock()}
            self._check_timeout()
            return self.row
        return 1 << 62

    def _rest_row(self, last: Chunk) -> Chunk:
        """The row where the arm stands at the WAIT DIN: the plan's pose at the wait's start
        (the last row sent came a fraction of a cycle before it)."""
        w = self.waiting
        if "_rest" not in w:
            chunk = self.epoch.sampler.rows(np.array([w["_start"]]))
            _continue_j1(chunk, float(last.columns["j1"][-1]))
            for name in chunk.columns:       # the outputs as they were: the wait is not over
                if name.startswith("do"):
                    chunk.columns[name] = last.columns.get(name, chunk.columns[name] * 0)[-1:]
            w["_rest"] = chunk
        return w["_rest"]

    def _check_timeout(self) -> None:
        w = self.waiting
        if w is None or w["timed_out"] or w["timeout_s"] is None:
            return
        waited = max((self.row - w["_row"]) * self.cycle, self.clock() - w["_wall"])
        if waited >= w["timeout_s"]:
            w["timed_out"] = True
            self.notices.append(
                f"WAIT DIN {w['input']} {w['state'].upper()} (line {w['line']}) timed out after "
                f"{w['timeout_s']:g} s: input {w['input']} did not come {w['state'].upper()}; "
                "the arm stays at rest, the rest of the queue is not run (abort drops it)")

    def hold(self, count: int) -> Chunk:
        """``count`` rows standing where the arm is (real-time pacing while nothing moves)."""
        if self.after is not None and not self.moving:
            self._next_epoch()
        self._check_timeout()
        last = self._last if self._last is not None else self._standing()
        if self.waiting is not None:
            last = self._rest_row(last)
        cols = {c: np.repeat(v[-1:], count) for c, v in last.columns.items()}
        cols["t"] = (self.epoch.offset + self.row + np.arange(count)) * self.cycle
        for c in ("v", "a", "jerk"):
            cols[c] = np.zeros(count)
        zero = np.zeros(count)
        chunk = Chunk(cols, (zero,) * 4, np.repeat(last.cartesian[-1:], count))
        self.row += count
        self.sent += count
        self._last = chunk[-2:]
        return chunk

    def halt(self) -> None:
        """The emergency stop: the rest of the queue is dropped and the arm stands where the
        last row sent left it (no rows of a braking profile: for when sampling has failed)."""
        ep = self.epoch
        last = self._last if self._last is not None else self._standing()
        q = np.array([float(last.columns[c][-1]) for c in ("j1", "j2", "j3", "j4")])
        lines, owners = _kept(ep.text, ep.owners)
        start = "START J(" + ", ".join(f"{v:.17g}" for v in q) + ")"
        self.after = None
        self.paused = False
        self.waiting = None
        self.epoch = _Epoch("\n".join(lines + [start]), np.append(owners, 0), q,
                            offset=ep.offset + self.row, statements=len(lines) + 1)
        self.row = 0
        # held: the next motion starts from rest there, not from the speeds of the last row
        # (the rows' joint acceleration check would take the stop for one of the next move)
        self._last = Chunk(last.columns, tuple(np.zeros_like(r) for r in last.rates),
                           last.cartesian)

    # -- inside ---------------------------------------------------------------------------
    def _standing(self) -> Chunk:
        """One row standing at the pose the epoch begins at (nothing sent yet)."""
        ep = self.epoch
        q = np.asarray(ep.traj.start if ep.traj is not None else ep.start_q, float)[None, :]
        tool = ep.traj.pieces[0].tool if ep.traj is not None and ep.traj.pieces else None
        pose = forward(self.robot, q, tool)
        zero = np.zeros(1)
        cols = {c: zero.copy() for c in COLUMNS}
        for k, c in enumerate(("j1", "j2", "j3", "j4")):
            cols[c] = q[:, k].copy()
        for k, c in enumerate(("x", "y", "z", "phi")):
            cols[c] = pose[:, k].copy()
        cols["segment"] = cols["line"] = np.zeros(1, np.int64)
        cols["t"] = np.array([(ep.offset + self.row) * self.cycle])
        return Chunk(cols, (zero,) * 4, np.zeros(1, bool))

    def _agrees(self, planned: Planned) -> bool:
        """Whether the plan gives the last rows sent (pose, path speed and acceleration, to
        1e-9): then it can take over without a jump."""
        if self._last is None or self._last_local() < 0:   # nothing sent in this epoch yet
            return True
        if self.waiting is not None:     # standing at a WAIT DIN: the plan to it is kept
            k = len(self.epoch.din)
            return len(planned.din_waits) > k and abs(
                planned.din_waits[k][0] - self.waiting["_start"]) <= 1e-9
        sampler = planned.sampler
        if self.row > sampler.count or planned.traj.duration <= 0:
            return False
        mine = sampler.rows(self._last.columns["t"] - self.epoch.offset * self.cycle).columns
        return all(np.allclose(mine[c], self._last.columns[c], atol=1e-9, rtol=0)
                   for c in ("x", "y", "z", "phi", "v", "a"))

    def _next_epoch(self) -> None:
        """After an abort's stop: the settings and points go on, the moves start where the
        arm stands (the epoch prepared by the abort, with what came since)."""
        self.after.offset = self.epoch.offset + self.row
        self.epoch, self.after = self.after, None
        self.row = 0


def gave_up(step: Proposal | dict) -> dict:
    """The result of a request after its last attempt (raises if it is still unplanned)."""
    if isinstance(step, Proposal):
        raise OnlineError(f"{step.op}: the stream moved on while it was planned "
                          f"{ATTEMPTS} times; nothing changed, send it again")
    return step


def _move_ends(traj: Trajectory, stopped: bool, piece_moves: np.ndarray,
               before: np.ndarray | None = None, first: int = 0) -> np.ndarray:
    """Each move's end time in the plan [s]; a move the plan does not finish (at or after a
    stop not followed by a go, ``stopped``) ends at inf, one without pieces (taken whole by
    its neighbours' corners) at -inf, one of no duration (WAIT 0) where the next begins.
    ``before``: the ends in a plan whose sections (one a piece) before ``first`` are this
    one's, not stopped: only the moves from the one section ``first`` belongs to are timed
    again (an append planned by the look-ahead)."""
    ends = np.full(len(traj.program.moves), -np.inf)
    if not traj.pieces:
        return ends
    prof, k = traj.plan.profile, 0
    if before is not None and 0 < first < len(piece_moves) and not stopped:
        move = int(piece_moves[first])
        ends[:move] = before[:move]
        k = int(np.searchsorted(piece_moves, move, side="left"))
    # each section's start and end time (NaN: no duration); a section's pieces are a run
    at = int(np.searchsorted(prof.section, k, side="left"))
    counts = np.bincount(prof.section[at:] - k, minlength=len(piece_moves) - k)
    last, has = np.cumsum(counts), counts > 0
    times = np.full((len(counts), 2), np.nan)
    times[has, 0] = prof.breaks[at + (last - counts)[has]]
    times[has, 1] = prof.breaks[at + last[has]]
    ends_of = times[:, 1].copy()
    # a section of no duration ends where the next one with a time begins
    later = np.where(np.isnan(times[:, 0]), np.inf, times[:, 0])
    later = np.minimum.accumulate(later[::-1])[::-1]
    tail = np.inf if stopped else traj.duration
    ends_of = np.where(np.isnan(ends_of), np.where(np.isinf(later), tail, later), ends_of)
    if stopped:       # the move the stop came in goes on after a go
        ends_of[ends_of >= traj.duration - 1e-9] = np.inf
    moves = piece_moves[k:k + len(times)]        # in order: a move's pieces are a run
    if len(moves):
        runs = np.flatnonzero(np.concatenate([[True], moves[1:] != moves[:-1]]))
        ends[moves[runs]] = np.maximum.reduceat(ends_of[:len(moves)], runs)
    return ends


def _end_joints(sampler: Sampler, traj: Trajectory) -> np.ndarray:
    """The joints where a plan ends (its last row) [deg, deg, mm, deg]."""
    if traj.duration <= 0:
        return np.asarray(traj.start, float)
    row = sampler.rows_between(sampler.count - 1, sampler.count, float(traj.start[0]))
    return np.array([float(row.columns[c][-1]) for c in ("j1", "j2", "j3", "j4")])


def _bounded(error: ProgramError) -> RefusedProgram:
    return RefusedProgram(error.diagnostics[:MAX_DIAGNOSTICS], error.path, error.source,
                          count=len(error.diagnostics))


def _numbered_as_sent(error: ProgramError, text: str, offset: int) -> RefusedProgram:
    """The first diagnostics of the queued program, with the lines of the message sent."""
    diagnostics = []
    for d in error.diagnostics[:MAX_DIAGNOSTICS]:
        span = d.span
        if span is not None and span.line > offset:
            span = replace(span, line=span.line - offset, end_line=span.end_line - offset)
        elif span is not None:
            d = replace(d, message=f"{d.message} (at a move queued before)")
            span = None
        diagnostics.append(replace(d, span=span))
    return RefusedProgram(diagnostics, "<message>", text, count=len(error.diagnostics))


def _keyword(line: str) -> str:
    """A statement's first word, upper case ("" for a blank line)."""
    words = line.split(maxsplit=1)
    return words[0].upper() if words else ""


__all__ = ["COLUMNS", "MAX_APPEND", "MAX_DIAGNOSTICS", "MAX_QUEUE", "OnlineError",
           "OnlineSession", "Planned", "Proposal", "RefusedProgram", "gave_up", "plan"]
