"""Programs block by block: compiled, built, planned, sampled and written a block of
lines at a time, with the memory of a block and of the look-ahead behind it, whatever the
program's length (``docs/performance.md``, "Programs block by block").

The program's text is cut at top-level statement boundaries (never inside FOR ... NEXT,
WHILE ... WEND, IF ... ENDIF, PROC ... ENDPROC) into blocks of about :data:`BLOCK_LINES`
lines (a block's moves join the look-ahead window :data:`MOVES_AT_ONCE` at a time: a loop's
many moves too). Each block is compiled with the language state the blocks before it left,
keeping only its own moves (:meth:`~scaractl.lang.incremental.Compiled.then`,
``keep=False``); its moves extend the pieces (:func:`~scaractl.motion.pieces.extend`: the last
move's piece is made again with its corner to the next) and the speed plan is made again
from the end backwards until the exit speeds stop changing
(:func:`~scaractl.motion.profiles.plan.replan_end`), exactly as the whole program's plan.

What is final: the backward pass is run from the first piece of the last move (which the next
block may make again) twice, once as if the motion stopped there and once as if it could go
on at any speed. Where both give a section the same exit cap, no later move can change it, nor
any exit cap before it, and the forward pass is causal: the plan of those sections is the
whole program's. Their rows are sampled (the row grid, j1 and the joint-rate checks go on from
the row before) and written, and their pieces, sections, moves and tables are dropped (from
the start of the move of the last final section: a move's pieces are packed together).

The notes are the whole run's: counted per code, and the first :data:`NOTES_KEPT` in the
whole run's order kept (the rest only counted); a ``WAIT DIN`` takes its input at once and
says so, as a whole run without ``--inputs`` does.

Digital outputs (:mod:`scaractl.motion.outputs`): the stream's ``do<n>`` columns are those of the
outputs the text names (:func:`~scaractl.lang.scan.outputs_named`, a scan of it and of
the files it INCLUDEs: the header is written before the later blocks are compiled). A
``DOUT`` between moves is placed when the plan of the moves before it is final, a move's
triggers when the plan of the move after it is (a distance counts on its path), each on
the window's plan, whose times are the whole run's; rows are made only up to the start of
the move before the first one not final, so that no event can fall on a row made already.
Every event is kept, for the summary (:class:`_Outputs`). What the blocks cannot do exactly
is left to the whole pipeline (:class:`Whole`): timed feed changes (``SPEED ... AT``), input
shaping (its stretches are shaped on the whole plan, :mod:`scaractl.motion.shaping`), an
output that the scan cannot tell (given by an expression, in a file that cannot be read) or
that the text names but no DOUT sets (its column is not in the whole run's stream: found at
the end, then the whole pipeline runs it), a program with no motion, and a block whose
text does not compile (the whole text's errors are then reported, every one with its place;
an error of a block's plan is raised as it is, :func:`~scaractl.pipeline.run.run_text`). A stream
longer than its row limit is found when the plan passes the limit: no rows are made from
there on, the rest is planned for the longest move, and the whole pipeline's refusal is
raised (:class:`TooLong`); a trigger beyond its move stops the rows too, and every such
trigger is the error at the end, as the whole run reports them.
"""

from __future__ import annotations

import heapq
import math
import re
from collections import deque
from collections.abc import Iterator, Sequence
from dataclasses import dataclass, field, replace
from itertools import islice
from pathlib import Path

import numpy as np

from scaractl.output.analysis import StreamStats
from scaractl.errors import Diagnostic, ProgramError, folded
from scaractl.output.export import check_format, check_output, write_stream
from scaractl.motion.inputs import at_once_note
from scaractl.kinematics.robot import Robot
from scaractl.lang.incremental import Compiled
from scaractl.lang.moves import Program
from scaractl.lang.scan import outputs_named
from scaractl.motion.profiles.plan import LAWS, Plan, exit_caps, replan_end
from scaractl.motion.profiles.profile import Profile, derivative_coefficients, horner
from scaractl.motion.outputs import OutputTimeline, event_order, output_events
from scaractl.motion.sampler import (CHUNK, MAX_ROWS, WORKERS, Sampler, _continue_j1, _workers, pack,
                             sample_count, too_long)
from scaractl.motion.pieces import NOTE_CODES, Trajectory, build_growing, extend, in_context, planned
from scaractl.output.timing import (Loops, MoveTime, Passes, Timing, junction_lines, move_limits,
                                   pass_order)

#: Lines of program text per block (at least; a block ends at a top-level statement).
BLOCK_LINES = 2000
#: Notes kept in full (the first of the whole run's order); the rest are counted. As many as
#: a program of 20 000 moves makes (a whole run listed every note of such a program).
NOTES_KEPT = 40_000
#: Moves listed in ``check``'s table (the first ones: a terminal's table of more says little,
#: and Rich takes about 0.6 ms a row to draw it).
MOVES_LISTED = 1000
#: Moves kept for the timing table (the first ones; ``--json`` carries them).
MOVES_KEPT = 20_000
#: Passes of loops and calls kept for the timing table (the first ones; every pass counts in
#: its loop's figures).
PASSES_KEPT = 20_000
#: Moves added to the window at a time: a block's moves in steps of this many, so that a loop
#: that makes many moves (a FOR is one statement: one block) plans with a bounded window.
MOVES_AT_ONCE = 2000

_OPEN = frozenset(("FOR", "WHILE", "IF", "PROC"))
_CLOSE = frozenset(("NEXT", "WEND", "ENDIF", "ENDPROC"))
_WORD = re.compile(r"[ \t]*([A-Za-z_][A-Za-z0-9_]*)")
_BLEND = ("zone-reduced", "exact-stop")      # the notes of :meth:`_Builder.blend`


class Whole(Exception):
    """The program needs the whole pipeline (the reason is the message)."""


class TooLong(ProgramError):
    """The stream would have more rows than allowed: the whole pipeline's refusal."""


def blocks(text: str, lines: int = BLOCK_LINES) -> Iterator[str]:
    """``text`` in blocks of at least ``lines`` lines, cut after a top-level statement
    (joined by newlines, they are ``text``). The blocks' depth is told by each line's first
    word; a line it misjudges makes a block that does not compile, and the whole pipeline
    runs the program."""
    start = pos = count = depth = 0
    while True:
        nl = text.find("\n", pos)
        end = nl if nl >= 0 else len(text)
        m = _WORD.match(text, pos, end)
        if m is not None:
            word = m.group(1).upper()
            if word in _OPEN:
                depth += 1
            elif word in _CLOSE:
                depth = max(depth - 1, 0)
        count += 1
        if nl < 0:
            break
        if depth == 0 and count >= lines:
            yield text[start:nl]
            start, count = nl + 1, 0
        pos = nl + 1
    yield text[start:]


class _Moves(Sequence):
    """A program's moves from index ``first`` on (those before are dropped): indexed as in
    the whole program, its length the whole count so far; iterating gives the kept ones."""

    def __init__(self, first: int, items: list) -> None:
        self.first, self.items = first, items

    def __len__(self) -> int:
        return self.first + len(self.items)

    def __getitem__(self, index):
        if isinstance(index, slice):
            raise TypeError("a window of moves takes no slices")
        if index < 0:
            index += len(self)
        if index < self.first:
            raise IndexError(f"move {index} was dropped (the window starts at {self.first})")
        return self.items[index - self.first]

    def __iter__(self):
        return iter(self.items)


@dataclass
class _Notes:
    """The whole run's notes, built as they become final: counts per code and the first
    ``kept`` in its order (by line; at a line the corners' notes, then the speed lowered,
    then the junctions', each in the order of the path)."""

    kept: int
    counts: dict = field(default_factory=lambda: dict.fromkeys(NOTE_CODES, 0))
    first: "_First" = field(init=False)           # by (line, group, seq)
    seq: int = 0
    junctions: set = field(default_factory=set)   # the lines junction-capped notes name (all)

    def __post_init__(self) -> None:
        self.first = _First(self.kept)

    def add(self, group: int, note: Diagnostic) -> None:
        self.counts[note.code] = self.counts.get(note.code, 0) + 1
        self.junctions |= junction_lines([note])
        self.seq += 1
        self.first.add((note.span.line if note.span else 0, group, self.seq), note)

    @property
    def total(self) -> int:
        return sum(self.counts.values())

    def listed(self) -> tuple[Diagnostic, ...]:
        return self.first.items()


class _First:
    """The first ``kept`` of items that come in about, not exactly, their order: each added
    with its key (a tuple of numbers, never twice the same), the latest of those kept on top
    of a heap."""

    def __init__(self, kept: int) -> None:
        self.kept = kept
        self.heap: list = []          # (the key negated, item)

    def add(self, key: tuple, item) -> None:
        entry = (tuple(-k for k in key), item)
        if len(self.heap) < self.kept:
            heapq.heappush(self.heap, entry)
        elif self.kept and entry[0] > self.heap[0][0]:
            heapq.heapreplace(self.heap, entry)

    def items(self) -> tuple:
        """The items kept, in the order of their keys."""
        return tuple(item for _, item in sorted(self.heap, key=lambda e: e[0], reverse=True))


def _lowered_note(speed: float, reason: str, move) -> Diagnostic:
    """The note of :meth:`_Builder.build` for a move slowed below its feed."""
    return Diagnostic(in_context(move, f"speed lowered to {speed:.3f} mm/s (feed "
                                       f"{move.feed:g} mm/s) by the {reason} limit"),
                      move.span, severity="note", code="speed-lowered")


@dataclass
class _Jerk:
    """:meth:`Profile.jerk_bound` of the Cartesian pieces, gathered over the parts of a
    profile in order: the largest acceleration jump between moving pieces, the largest
    acceleration at a piece's start (the jump's scale) and the largest jerk."""

    jump: float = 0.0
    scale: float = 1.0
    jerk: float = 0.0
    before: tuple | None = None      # the last piece of the part before: (coeffs, T, mask)

    def add(self, coeffs: np.ndarray, T: np.ndarray, mask: np.ndarray) -> None:
        if len(T) == 0:
            return
        if self.before is not None:
            coeffs = np.concatenate([self.before[0][None], coeffs])
            T = np.concatenate([[self.before[1]], T])
            mask = np.concatenate([[self.before[2]], mask])
        first = 0 if self.before is None else 1
        T_on = np.where(mask, T, 0.0)
        acc = derivative_coefficients(coeffs, 2)
        self.scale = max(self.scale, float(np.max(np.abs(acc[first:, 0]))))
        moving = T_on > 0
        jumps = np.abs(acc[1:, 0] - horner(acc, T_on)[:-1])[moving[1:] & moving[:-1]]
        if jumps.size:
            self.jump = max(self.jump, float(np.max(jumps)))
        j = derivative_coefficients(coeffs[first:], 3)
        Tj = T_on[first:]
        ends = np.maximum(np.abs(j[:, 0]), np.abs(horner(j, Tj)))
        with np.errstate(divide="ignore", invalid="ignore"):
            tv = np.where(j[:, 2] != 0, -j[:, 1] / (2 * j[:, 2]), -1.0)
        inside = (tv > 0) & (tv < Tj)
        vertex = np.where(inside, np.abs(horner(j, np.where(inside, tv, 0.0))), 0.0)
        self.jerk = max(self.jerk, float(np.max(np.where(Tj > 0, np.maximum(ends, vertex), 0.0))))
        self.before = (coeffs[-1], float(T[-1]), bool(mask[-1]))

    def bound(self, tol: float = 1e-6) -> float:
        return math.inf if self.jump > tol * self.scale else self.jerk


class _Outputs:
    """A long program's output events, placed as their moves' plan becomes final
    (:func:`~scaractl.motion.outputs.output_events` on the window): the DOUTs between moves
    and the moves with triggers not yet placed, every event made (the summary's), and those
    the rows made so far have not passed (the rows' ``do<n>`` columns)."""

    def __init__(self, named: frozenset) -> None:
        self.named = tuple(sorted(named))     # the stream's do<n> columns, from the first row
        self.used: set = set()                # the outputs the run's DOUTs set
        self.sets: deque = deque()            # DOUTs between moves not yet placed
        self.triggered: deque = deque()       # (index, move) of moves with triggers, ditto
        self.events: list = []                # (time [s], place, event): every one made
        self.waiting: list = []               # ... those no row has passed, in their order
        self.initial: frozenset = frozenset()  # the outputs ON at the first row not yet made
        self.before = None                    # (time [s], move): where the last section that
                                              # takes time of those dropped ends
        self.problems: list = []              # triggers beyond their moves (the run's error)

    def add(self, program: Program, new: list, first: int) -> None:
        """A block's DOUTs between moves and its moves ``new`` (from index ``first``)."""
        for st in program.outputs:
            self.named_output(st.output)
            self.sets.append(st)
        for k, m in enumerate(new, first):
            if m.triggers:
                for tr in m.triggers:
                    self.named_output(tr.output)
                self.triggered.append((k, m))

    def named_output(self, output: int) -> None:
        if output not in self.named:         # (the scan of the text cannot miss one)
            raise Whole(f"output {output} is not among those the text names")
        self.used.add(output)

    def place(self, traj: Trajectory, tcp, first: int, final: float) -> None:
        """The events of the DOUTs after the moves before ``final`` and of the triggers of
        the moves before ``final - 1`` (a trigger's distance needs the next move's path),
        placed on the window ``traj`` (its first move ``first``; ``final``: the first move
        whose plan is not final, inf: all are)."""
        sets, triggered = [], []
        while self.sets and self.sets[0].after <= final:
            sets.append(self.sets.popleft())
        while self.triggered and self.triggered[0][0] <= final - 2:
            triggered.append(self.triggered.popleft())
        if not sets and not triggered:
            return
        try:
            events = output_events(traj, tcp, sets, triggered, first, self.before)
        except ProgramError as error:
            self.problems += error.diagnostics
            return
        events.sort(key=event_order)
        self.events += events
        self.waiting = sorted(self.waiting + events, key=event_order)

    def timeline(self) -> OutputTimeline:
        """The events the next rows need (every output in the header)."""
        return OutputTimeline(tuple(e[2] for e in self.waiting), self.named, self.initial)

    def passed(self, timeline: OutputTimeline, t: float) -> None:
        """The rows made up to one at time ``t`` [s] (``timeline``'s)."""
        rest = timeline.rest(t)
        self.initial = rest.initial
        self.waiting = self.waiting[len(self.waiting) - len(rest.events):]

    def result(self) -> OutputTimeline:
        """Every event, in the whole run's order."""
        self.events.sort(key=event_order)
        return OutputTimeline(tuple(e[2] for e in self.events), tuple(sorted(self.used)))


class _Timing:
    """A program's timing block by block (:mod:`scaractl.output.timing`), as its moves' plan
    becomes final: each move's start, the rows of the first ``kept`` moves (what limited
    each, but for the junctions' notes, which count at the end: a note on a later pass of a
    loop names the line of the earlier ones too), every pass of every loop and call summed
    up into its loop's figures, and the first ``kept_passes`` passes."""

    def __init__(self, kept: int, kept_passes: int) -> None:
        self.kept = kept
        self.next = 0                 # the first move not yet timed
        self.rows: list = []          # [move, start [s], end [s], Limit] of the first kept moves
        self.passes = _First(kept_passes)     # by (first move, depth, count)
        self.count = 0                # every pass
        self.loops = Loops()
        self.builder = Passes(self.passed)
        self.before = None            # the last move timed (its end is the next one's start)

    def passed(self, p) -> None:
        self.count += 1
        self.passes.add((*pass_order(p), self.count), p)
        self.loops.add(p)

    def add(self, traj: Trajectory, stop: int, later: float) -> None:
        """The moves before ``stop`` (whole-program numbering) of the window ``traj``, each
        with its sections in it and final, and the start of move ``stop`` (from its sections
        there that are final; ``later``: where those that are not begin [s], the end of
        motion at the last)."""
        if stop <= self.next:
            return
        moves = traj.program.moves
        owner = np.array([p.move for p in traj.pieces], dtype=np.int64)
        times = traj.plan.section_times()
        first = self.next
        start = np.full(stop + 1 - first, np.nan)
        mine = (owner >= first) & (owner <= stop)
        if mine.any():
            np.fmin.at(start, owner[mine] - first, times[mine, 0])
        for i in range(len(start) - 1, -1, -1):  # a move already there starts as the next one
            later = start[i] = later if np.isnan(start[i]) else min(start[i], later)
        shown = range(first, min(stop, self.kept))
        limits = move_limits(traj, shown, owner, times) if len(shown) else []
        for i, limit in zip(shown, limits):
            self.rows.append([moves[i], float(start[i - first]), None, limit])
        for i in range(first, stop):
            if self.before is not None and self.before < self.kept:
                self.rows[self.before][2] = float(start[i - first])
            self.builder.add(tuple(moves[i].context), float(start[i - first]))
            self.before = i
        self.next = stop

    def timing(self, path: str | None, duration: float, move_speed: np.ndarray,
               junctions: set) -> Timing:
        """The run's timing: every loop's figures, the first moves and passes (``junctions``:
        the lines the whole run's junction-capped notes name,
        :func:`~scaractl.output.timing.junction_lines`)."""
        self.builder.finish(duration)
        if self.before is not None and self.before < self.kept:
            self.rows[self.before][2] = duration
        self.before = None
        peaks = np.zeros(len(self.rows))
        known = min(len(peaks), len(move_speed))
        peaks[:known] = move_speed[:known]
        moves = tuple(MoveTime(i, m.line, m.span.source.path if m.span and m.span.source else path,
                               m.kind, start, end - start, float(peaks[i]), limit.of(junctions))
                      for i, (m, start, end, limit) in enumerate(self.rows))
        return Timing(duration, moves, self.passes.items(), self.loops.times(), self.next,
                      self.count)


@dataclass
class BlockedRun:
    """A program run block by block: its summary, its stats and its notes (the first
    :data:`NOTES_KEPT`; ``note_counts``: all of them), as :class:`~scaractl.pipeline.run.RunResult`
    gives them. ``trajectory`` is a stand-in with the program's path, source and notes."""

    summary_data: dict
    stats: StreamStats
    notes: tuple[Diagnostic, ...]
    note_counts: dict
    notes_total: int
    duration: float
    moves: int
    program: Program                   # path, source, cycle and the last block's moves
    kinds: dict                        # move kind -> count
    blocks: int = 0
    widest: int = 0                    # the most pieces the window held
    first_moves: tuple = ()            # the first :data:`MOVES_LISTED` moves
    outputs: OutputTimeline = field(default_factory=lambda: OutputTimeline(()))
    timed: Timing | None = None        # the first MOVES_KEPT moves' and PASSES_KEPT passes'

    @property
    def trajectory(self):
        return self

    def timing(self) -> Timing:
        """The run's timing table (:mod:`scaractl.output.timing`), as a whole run gives it
        but for its length: every loop's and call's figures, the first :data:`MOVES_KEPT`
        moves and :data:`PASSES_KEPT` passes (``Timing.moves_total``, ``passes_total``: all
        of them)."""
        return self.timed

    @property
    def profile(self) -> str:
        return self.summary_data["profile"]

    def summary(self) -> dict:
        return dict(self.summary_data)


class _Run:
    """The state of a blocked run (see the module's docstring)."""

    def __init__(self, text: str, robot: Robot, path, base, profile, cycle, max_rows,
                 block_lines: int, notes_kept: int) -> None:
        self.text, self.robot, self.path, self.base = text, robot, path, base
        self.profile, self.cycle_override = profile, cycle
        self.max_rows, self.block_lines = max_rows, block_lines
        self.notes = _Notes(notes_kept)
        self.stats: StreamStats | None = None
        self.jerk = _Jerk()
        self.grown = None            # the window's Growth (pieces from ``base_piece`` on)
        self.plan: Plan | None = None
        self.exits = None
        self.base_piece = 0          # the window's first piece in the whole program
        self.first_move = 0          # ... and first move
        self.window: list = []       # the moves from ``first_move`` on
        self.moves = 0
        self.kinds: dict = {}
        self.profiles: set = set()
        self.start_pose = None
        self.cycle = None
        self.start_joints = None
        self.next_row = 0            # the first row not yet made
        self.j1 = 0.0                # j1 on the row before it [deg]
        self.rate = None             # the joint rates on the row before it
        self.pending_caps: dict = {}  # junction (whole program) -> its note, not yet final
        self.lowered_at: dict = {}   # piece (whole program) -> (speed, reason), not yet final
        self.lowered: dict = {}      # line -> (speed, reason, move), as _Builder.caps_of
        self.open_line = None        # the line of the last final move that may be flushed
        self.flushed = False
        self.blocks = 0
        self.counted = 0             # the window's profile pieces the jerk bound has seen
        self.widest = 0              # the most pieces the window held
        self.first_moves: list = []  # the first MOVES_LISTED moves
        self.timing = _Timing(MOVES_KEPT, PASSES_KEPT)   # the moves' times, as they are final
        self.output = None           # the file the stream is written to
        self.progress = None         # progress(phase, lines done, lines) after each block
        self.too_long = False        # the plan passed max_rows rows: no more rows are made
        self.longest = (-1.0, None)  # the longest final section [s] and its move
        # the outputs the text names (None: a scan cannot tell), and their events
        self.named = outputs_named(text, base)
        self.outputs = _Outputs(self.named) if self.named else None

    # -- the blocks ---------------------------------------------------------------------------

    def chunks(self) -> Iterator[dict]:
        compiled = Compiled.start(self.robot, self.path)
        program = None
        total, done = self.text.count("\n") + 1, 0
        for block in blocks(self.text, self.block_lines):
            self.blocks += 1
            done += block.count("\n") + 1
            if self.progress is not None:
                self.progress("block by block", done, total)
            try:
                compiled = compiled.then(block, None, self.base, keep=False)
            except ProgramError:     # a block's text wrong: the whole text's errors, all of
                raise Whole("a block's text does not compile") from None   # them (or none:
            program = compiled.program                 # a CALL of a later block's PROC)
            self.supported(program)
            if self.output is not None and program.files:
                check_output(self.output, *program.files)   # nor over an INCLUDEd file
            new = list(program.moves)
            if self.profile is not None or self.cycle_override is not None:
                new = list(Program(tuple(new), (), program.start, program.cycle)
                           .with_overrides(self.profile, self.cycle_override).moves)
            cycle = self.cycle_override if self.cycle_override is not None else program.cycle
            for m in new:
                self.kinds[m.kind] = self.kinds.get(m.kind, 0) + 1
                self.profiles.add(m.profile)
            if self.outputs is not None:
                self.outputs.add(program, new, self.moves)
            for m in new:
                if m.wait_input is not None:   # (run_text runs --inputs whole)
                    self.notes.add(3, at_once_note(m))
            self.moves += len(new)
            if len(self.first_moves) < MOVES_LISTED:
                self.first_moves += new[:MOVES_LISTED - len(self.first_moves)]
            if self.grown is not None and (program.start != self.start_pose
                                           or cycle != self.cycle):
                raise Whole("the start or the cycle changed after the first motion")
            for at in range(0, len(new), MOVES_AT_ONCE):    # (a loop's moves, a step at a
                step = new[at:at + MOVES_AT_ONCE]           # time: the window stays bounded)
                if self.grown is None:
                    self.first(program, step, cycle)
                else:
                    self.extend(program, step)
                yield from self.final()
        if self.grown is None:
            raise Whole("no motion")
        if self.outputs is not None and self.outputs.used != set(self.outputs.named):
            raise Whole("an output the text names is never set (its column would stay out)")
        self.program = self.window_program(program)
        yield from self.final(last=True)

    def supported(self, program: Program) -> None:
        if program.feed_changes:
            raise Whole("timed feed changes (SPEED ... AT)")
        if any(m.shaper is not None for m in program.moves):
            raise Whole("input shaping (SHAPER, or the robot file's [shaping])")
        if self.outputs is None and (program.outputs or any(m.triggers for m in program.moves)):
            raise Whole("digital outputs whose numbers a scan of the text cannot tell")
        if program.files and self.flushed:
            raise Whole("an INCLUDE after notes were made final")

    def window_program(self, program: Program | None = None) -> Program:
        """The window's moves as a program (numbered as in the whole program)."""
        return Program(_Moves(self.first_move, self.window), (), self.start_pose, self.cycle,
                       path=self.path, source=self.text,
                       files=program.files if program is not None else ())

    def first(self, program: Program, new: list, cycle: float) -> None:
        """The first block with moves: built and planned as a whole program is."""
        self.start_pose, self.cycle = program.start, cycle
        self.window = new
        self.stats = StreamStats(cycle)
        traj, grown = build_growing(self.window_program(program), self.robot)
        self.start_joints = traj.start
        self.j1 = float(traj.start[0])
        self.grown, self.plan = grown, traj.plan
        self.exits = exit_caps(grown.sections, grown.caps)
        self.noted(grown, 0)

    def extend(self, program: Program, new: list) -> None:
        """The window extended by a block's moves, and planned again from its end backwards
        until the exit speeds stop changing."""
        self.window = self.window + new
        window = self.window_program(program)
        old = self.grown
        grown, cut = extend(old, window, self.robot)
        if cut == len(old.pieces) and len(grown.pieces) == cut:      # no new pieces
            self.grown = grown
            return
        sections = grown.sections
        again = planned(window, grown.pieces, lambda: replan_end(
            self.plan, self.exits, sections, grown.caps, min(cut, grown.replan), None, -np.inf,
            len(sections) + 1))
        if again is None or again.bounded or (again.first == 0 and self.base_piece > 0
                                              and sections[0].chain is None):
            raise Whole("the look-ahead did not settle within the window")   # (a bug)
        self.grown, self.plan, self.exits = grown, again.plan, again.exits
        self.noted(grown, cut)

    def noted(self, grown, cut: int) -> None:
        """The notes of the pieces made from ``cut`` on (window index) by their builder:
        the corners' are final, the junctions' wait until no later block makes them
        again, the lowered speeds until their pieces are final."""
        b, base = grown.builder, self.base_piece
        for note in b.notes:
            if note.code in _BLEND:
                self.notes.add(0, note)
        for k in [k for k in self.pending_caps if k >= base + cut]:
            del self.pending_caps[k]
        for k, note in b.capped:
            if k >= cut:
                self.pending_caps[base + k] = note
        for k in [k for k in self.lowered_at if k >= base + cut]:
            del self.lowered_at[k]
        for k in range(cut, len(grown.pieces)):
            p = grown.pieces[k]
            if not p.cartesian:
                continue
            lowered = b.lowered_speed(p)
            if lowered is not None:
                self.lowered_at[base + k] = lowered

    # -- what is final ------------------------------------------------------------------------

    def settled(self) -> int | None:
        """The last section (window index) whose exit cap no later move can change, or None."""
        g = self.grown
        if g.last is None:
            return None
        pieces, sections, caps = g.pieces, g.sections, g.caps
        L = min(g.last_at, len(pieces))
        while L > 0 and pieces[L - 1].move == g.last.move:
            L -= 1
        low, high = 0.0, math.inf          # the speed at junction L: a stop, or anything
        for j in range(L - 1, -1, -1):
            sec = sections[j]
            feed = sec.cruise()
            cap_low, cap_high = min(low, feed), min(high, feed)
            if cap_low == cap_high and sec.chain_end:    # (a chain is final whole, or not)
                return j
            law = LAWS[sec.profile]
            if j > 0:
                before = sections[j - 1].cruise()
                low = min(caps[j], min(feed, law.max_entry(cap_low, sec.length, sec.limits)),
                          before)
                high = min(caps[j], min(feed, law.max_entry(cap_high, sec.length, sec.limits)),
                           before)
        return None

    def final(self, last: bool = False) -> Iterator[dict]:
        """The rows of the final sections, then those sections dropped."""
        g, plan, cycle = self.grown, self.plan, self.cycle
        prof = plan.profile
        self.widest = max(self.widest, len(g.pieces))
        if last:
            if len(prof.coeffs) == 0 and self.next_row == 0:
                raise Whole("no motion")
            j = len(g.pieces) - 1
            end_piece = len(prof.coeffs)
            self.too_long |= self.over(prof.duration)
            rows = sample_count(prof.duration, cycle)
            traj, tables = self.trajectory()
            if self.outputs is not None:
                self.outputs.place(traj, tables.tcp, self.first_move, math.inf)
        else:
            j = self.settled()
            if j is None:
                return
            traj, tables = self.trajectory()
            if self.outputs is not None:
                j = self.placed(j, traj, tables)
                if j < 0:
                    return
            end_piece = int(np.searchsorted(prof.section, j + 1, side="left"))
            if end_piece >= len(prof.coeffs):
                return
            t_final = float(prof.breaks[end_piece])
            if not t_final < prof.duration - 2e-9 * max(cycle, prof.duration):
                return          # (too close to the window's end: its last row is held)
            self.too_long |= self.over(t_final)
            if self.outputs is not None:    # (a switch at t_final may be on a row a rounding
                t_final -= 2e-9 * max(cycle, t_final)       # before it: that row waits)
            rows = max(int(math.ceil(t_final / cycle)), 0)
            while float(rows) * cycle < t_final:
                rows += 1
            while rows > 0 and float(rows - 1) * cycle >= t_final:
                rows -= 1
        problems = self.outputs.problems if self.outputs is not None else ()
        if rows > self.next_row and not self.too_long and not problems:
            yield from self.sample(traj, self.next_row, rows, tables)
            self.next_row = rows
        # the analytic jerk bound and the longest section of the final pieces
        cart = np.array([p.cartesian for p in g.pieces], dtype=bool)
        part = slice(self.counted, end_piece)
        T = np.diff(prof.breaks)[part]
        self.jerk.add(prof.coeffs[part], T, cart[prof.section[part]])
        if len(T):
            first = int(prof.section[part][0])
            durations = np.bincount(prof.section[part] - first, weights=T)
            k = int(np.argmax(durations))
            if durations[k] > self.longest[0]:
                self.longest = (float(durations[k]),
                                _Moves(self.first_move, self.window)[g.pieces[first + k].move])
        self.counted = end_piece
        if last and self.too_long:      # the whole pipeline's refusal, naming the longest move
            error = too_long(traj, prof.duration / cycle, self.max_rows, self.longest[1],
                             self.longest[0])
            raise TooLong(error.diagnostics, error.path, error.source)
        if last and problems:           # the whole pipeline's error: every trigger beyond
            raise ProgramError(folded(problems), self.path, self.text)
        self.finish_notes(j, last)
        if last:
            self.timing.add(traj, self.moves, prof.duration)
            return
        # the moves before the one of section j + 1, which starts there
        self.timing.add(traj, g.pieces[j + 1].move, float(prof.breaks[end_piece]))
        if self.outputs is not None:        # (the first row not made: its section is kept)
            at = prof.piece(np.array([float(rows) * cycle]))[0]
            j = min(j, int(prof.section[at]))
        self.drop(j, end_piece)

    def trajectory(self) -> tuple[Trajectory, object]:
        """The window as a trajectory, and its pieces packed for the sampler (None for a
        program without outputs: the sampler packs them)."""
        traj = Trajectory(self.window_program(), self.robot, self.grown.pieces, self.plan,
                          self.start_joints, self.cycle)
        return traj, (pack(traj) if self.outputs is not None else None)

    def placed(self, j: int, traj: Trajectory, tables) -> int:
        """The output events that the plan up to section ``j`` (window index) makes final
        placed; returns the last section whose rows can be made: the one before the move
        before the first move not final (a trigger of that move waits for the next move's
        path, and its events may come before the end of section ``j``)."""
        pieces = self.grown.pieces
        final = pieces[min(j + 1, len(pieces) - 1)].move
        self.outputs.place(traj, tables.tcp, self.first_move, final)
        k = j + 1
        while k > 0 and pieces[k - 1].move >= final - 1:
            k -= 1
        return k - 1

    def over(self, t: float) -> bool:
        """Whether rows up to time ``t`` [s] pass the row limit (as :class:`Sampler`
        refuses a stream: the refusal comes at the end, with the whole plan's longest move)."""
        return self.max_rows is not None and not t / self.cycle < self.max_rows

    def sample(self, traj: Trajectory, begin: int, end: int, tables=None) -> Iterator[dict]:
        """Rows ``begin`` to ``end`` of the stream, from the window's trajectory (``tables``:
        its pieces packed, or None), in chunks computed by the sampler's worker threads; j1,
        the limit checks and the outputs' states go on from the row before."""
        outputs = self.outputs.timeline() if self.outputs is not None else OutputTimeline(())
        sampler = Sampler(traj, max_rows=None, tables=tables, outputs=outputs)
        cycle = traj.cycle
        starts = iter(range(begin, end, CHUNK))
        pool = _workers()

        def rows(b):
            return sampler.rows(np.arange(b, min(b + CHUNK, end), dtype=float) * cycle)

        pending = deque(pool.submit(rows, b) for b in islice(starts, WORKERS))
        try:
            while pending:
                chunk = pending.popleft().result()
                for b in islice(starts, 1):
                    pending.append(pool.submit(rows, b))
                _continue_j1(chunk, self.j1)
                sampler._positions(chunk)
                sampler._check(chunk, self.rate)
                self.j1 = float(chunk.columns["j1"][-1])
                self.rate = [r[-1] for r in chunk.rates]
                self.stats.add(chunk)
                yield chunk.columns
            if self.outputs is not None:
                self.outputs.passed(outputs, float(end - 1) * cycle)
        finally:
            for job in pending:
                job.cancel()

    def finish_notes(self, j: int, last: bool) -> None:
        """The notes of the pieces up to ``j`` (window index) made final."""
        base = self.base_piece
        for k in sorted(k for k in self.pending_caps if k <= base + j):
            self.notes.add(2, self.pending_caps.pop(k))
        moves = _Moves(self.first_move, self.window)
        for k in sorted(k for k in self.lowered_at if k <= base + j):
            speed, reason = self.lowered_at.pop(k)
            move = moves[self.grown.pieces[k - base].move]
            self.lower(move, speed, reason)
        if last:
            for line in list(self.lowered):
                self.flush(line)

    def lower(self, move, speed: float, reason: str) -> None:
        """:meth:`_Builder.lowered`: the lowest speed per line. A line of a top-level
        statement of the program's own file comes once: its note is made when the next
        such line's is begun (the others wait for the end)."""
        line = move.line
        alone = not move.context and (move.span is None or move.span.source is None)
        if alone and self.open_line is not None and line != self.open_line:
            self.flush(self.open_line)
        old = self.lowered.get(line)
        if old is None or speed < old[0]:
            self.lowered[line] = speed, reason, move
        self.open_line = line if alone else self.open_line

    def flush(self, line) -> None:
        speed, reason, move = self.lowered.pop(line)
        self.notes.add(1, _lowered_note(speed, reason, move))
        self.flushed = True
        if line == self.open_line:
            self.open_line = None

    def drop(self, j: int, end_piece: int) -> None:
        """Pieces, sections, moves and profile before the move of section ``j`` dropped."""
        g, plan = self.grown, self.plan
        D = j
        while D > 0 and g.pieces[D - 1].move == g.pieces[j].move:
            D -= 1
        if D == 0:
            return
        prof = plan.profile
        keep = int(np.searchsorted(prof.section, D, side="left"))
        if keep and self.outputs is not None:     # where the last section dropped ends
            self.outputs.before = (float(prof.breaks[keep]),
                                   g.pieces[int(prof.section[keep - 1])].move)
        self.grown = replace(g, pieces=g.pieces[D:], sections=g.sections[D:], caps=g.caps[D:],
                             last_at=g.last_at - D)
        self.plan = Plan(Profile(prof.breaks[keep:], prof.coeffs[keep:], prof.section[keep:] - D),
                         self.grown.sections, (), plan.entry[D:])
        self.exits = self.exits[D:]
        self.counted = max(self.counted - keep, 0)
        self.base_piece += D
        first = self.grown.pieces[0].move
        self.window = self.window[first - self.first_move:]
        self.first_move = first

    # -- the result -------------------------------------------------------------------------

    def result(self) -> BlockedRun:
        st = self.stats
        notes = self.notes.listed()
        path = self.path
        summary = {
            "program": path or "<program>",
            "profile": "+".join(sorted(self.profiles)) or "quintic",
            "cycle_s": self.cycle,
            "duration_s": self.plan.duration,
            "samples": st.samples,
            "moves": self.moves,
            "segments": self.base_piece + len(self.grown.pieces),
            "note_counts": {code: self.notes.counts[code] for code in NOTE_CODES},
            "notes": [{"file": (n.span.source.path if n.span and n.span.source else path),
                       "line": n.span.line if n.span else None,
                       "column": n.span.column if n.span else None,
                       "code": n.code, "message": n.message} for n in notes],
            "path_speed_peak": st.path_speed,
            "path_accel_peak": st.path_accel,
            "path_jerk_peak": st.path_jerk_sampled,
            "path_jerk_peak_analytic": (None if math.isinf(self.jerk.bound()) else
                                        max(self.jerk.bound(), st.path_jerk)),
            "tcp_jerk_peak": st.tcp_jerk,
            "joint_jerk_peak": [float(v) for v in st.joint_jerk],
            "joint_speed_peak": [float(v) for v in st.joint_speed],
        }
        outputs = self.outputs.result() if self.outputs is not None else OutputTimeline(())
        summary["output_columns"] = list(outputs.names)
        summary["output_events"] = [e.as_json() for e in outputs.events]
        if self.notes.total > len(notes):
            summary["notes_omitted"] = self.notes.total - len(notes)
        timed = self.timing.timing(path, self.plan.duration, st.move_speed, self.notes.junctions)
        return BlockedRun(summary, st, notes, dict(self.notes.counts), self.notes.total,
                          self.plan.duration, self.moves, self.program, dict(self.kinds),
                          self.blocks, self.widest, tuple(self.first_moves), outputs, timed)


def run_blocked(text: str, robot: Robot, path: str | None = None, base: Path | None = None,
                profile: str | None = None, cycle: float | None = None,
                output: str | Path | None = None, max_rows: float | None = MAX_ROWS,
                block_lines: int | None = None, notes_kept: int | None = None,
                progress=None) -> BlockedRun:
    """Plan and sample the program ``text`` block by block (``path``: its name in messages;
    ``base``: where its INCLUDE and POINTS files are); write the stream to ``output`` if
    given (atomically: an error leaves no file). Raises :class:`Whole` for what needs the
    whole pipeline, a program's errors as :class:`~scaractl.errors.ProgramError`
    (:func:`~scaractl.pipeline.run.run_text` then runs the whole pipeline, for its messages),
    and :class:`TooLong` for a stream beyond ``max_rows`` (the whole pipeline's refusal).
    ``block_lines``, ``notes_kept``: by default :data:`BLOCK_LINES`, :data:`NOTES_KEPT`;
    ``progress(phase, done, total)``: told the lines read at each block
    (:class:`~scaractl.cli.render.PhaseProgress`)."""
    if output is not None:
        check_format(Path(output))
    run = _Run(text, robot, path, base, profile, cycle, max_rows, block_lines or BLOCK_LINES,
               NOTES_KEPT if notes_kept is None else notes_kept)
    run.output, run.progress = output, progress
    if output is None:
        for _ in run.chunks():
            pass
    else:
        write_stream(run.chunks(), output)
    return run.result()
