"""Moves -> path pieces + junction caps + speed plan: the builder that runs the stages of
:mod:`~scaractl.motion.pieces` in order (placing, corners, rating, sections), the
trajectory it makes and the growth a longer program extends.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from scaractl.errors import Diagnostic, PlanningError, ProgramError
from scaractl.kinematics.robot import Robot, default_robot
from scaractl.lang.moves import Program
from scaractl.motion.kinds import in_context
from scaractl.motion.timed import TimedMotion
from scaractl.motion.limits import PathRates, PieceLimits, Ladder
from scaractl.motion.profiles.plan import TimedFeed, plan_motion
from scaractl.motion.profiles.section import SpeedSection
from scaractl.motion.pieces.chains import Chains
from scaractl.motion.pieces.corners import Corners, _jump_offsets
from scaractl.motion.pieces.piece import PathPiece, Trajectory
from scaractl.motion.pieces.placing import Placement
from scaractl.motion.pieces.rating import Rating
from scaractl.motion.pieces.sections import Sections


class _Builder(Placement, Corners, Rating, Sections, Chains):
    """Moves -> path pieces, their sections and junction caps: the parts in order (placing,
    corners, rating, sections, chains), sharing the state of one program's build."""

    def __init__(self, program: Program, robot: Robot) -> None:
        self.program, self.robot = program, robot
        self.notes: list[Diagnostic] = []     # reduced zones, forced stops, lowered speeds
        self.rates: dict[int, PathRates] = {}  # id(piece) -> its derivatives at its two ends
        self.caps_of: dict[int, tuple] = {}   # line -> (lowest speed cap, reason, move)
        self.limits: dict[int, PieceLimits] = {}  # id(Cartesian piece) -> its caps and limits
        self.ladders: dict[int, Ladder] = {}      # id(piece) -> its speed ladder
        self.shares: dict[int, tuple[float, float]] = {}  # id(quintic piece or part of its
                                                  # ladder) -> its jerk shares, if not the first
                                                  # of QUINTIC_SHARES
        self.part_caps: dict[int, tuple[float, bool]] = {}  # id(part of a speed ladder) -> its
                                                  # cap [mm/s], and whether it is a rung below
                                                  # the piece's top
        self.capped: list[tuple[int, Diagnostic]] = []   # (junction, its note) of caps()
        self.top_change = max([c.feed for c in program.feed_changes], default=0.0)
        self.smooth_of: dict[int, tuple[int, bool]] = {}   # id(transition) -> (the move
                                                            # after it, shortened by its moves)
        self.passing: dict[tuple, bool] = {}    # (piece, next piece) -> :func:`_passes`
        self.at_rest: set[int] = set()          # id(piece) at rest at both ends (rated())
        self.sweeps: dict[int, float] = {}      # id(piece to try at its points) -> its cap

    def build(self) -> tuple[list[PathPiece], list[SpeedSection], np.ndarray]:
        q = self.start = self.start_joints()
        pieces = self.place(q, deferred=[])
        if pieces is None:          # some move is wrong: again, checking one move at a time
            pieces = self.place(q)
        self.raw, self.end = pieces, self.placed_end
        pieces = self.rated(_jump_offsets(self.blend(pieces)))
        sections = [self.section(p) for p in pieces]
        for speed, reason, move in self.caps_of.values():
            self.note(move, "speed-lowered", f"speed lowered to {speed:.3f} mm/s (feed "
                                             f"{move.feed:g} mm/s) by the {reason} limit")
        caps = self.caps(pieces, sections)
        sections = self.chained(pieces, sections, caps)
        self.notes.sort(key=lambda d: d.span.line if d.span else 0)
        return pieces, sections, caps

    def extend(self, grown: "Growth") -> tuple["Growth", int]:
        """``grown`` (the trajectory of the program's first moves) with the pieces of the
        moves after them, and the index of the first piece that is new or changed: the last
        move's last piece (a JUMP's descent) is trimmed by its corner with the next, and the
        sections and caps from there on are made again; the pieces before stay as they are.
        The new moves are placed as :meth:`build` places them (:meth:`place`)."""
        prog = self.program
        raw = self.place(grown.end, deferred=[], first=grown.moves)
        if raw is None:             # some move is wrong: again, checking one move at a time
            raw = self.place(grown.end, first=grown.moves)
        q = self.placed_end
        if not raw:
            return replace(grown, end=q, moves=len(prog.moves)), len(grown.pieces)
        old = grown.pieces
        cut = grown.last_at if grown.last is not None else len(old)
        if cut:                        # the junction before the first piece made again
            before = old[cut - 1]
            if id(before) in grown.builder.rates:
                self.rates[id(before)] = grown.builder.rates[id(before)]
        if grown.last is not None:
            tail = self.blend([grown.last] + raw, grown.last_head, grown.last_zone,
                              grown.last_entry)
        else:
            tail = self.blend(raw)
        before = old[cut - 1] if cut else None
        if before is not None and id(before) in grown.builder.limits:
            self.limits[id(before)] = grown.builder.limits[id(before)]
        if cut:                        # a JUMP's parts count on from the piece before them
            tail = _jump_offsets([old[cut - 1]] + tail)[1:]
        else:
            tail = _jump_offsets(tail)
        tail = self.rated(tail, before)
        pieces = old[:cut] + tuple(tail)
        sections = grown.sections[:cut] + tuple(self.section(p) for p in tail)
        caps = np.concatenate([grown.caps[:cut], self.caps(pieces, sections, first=cut)[cut:]])
        # a chain that ran on into the piece made again is made again with the new ones
        changed = cut
        if cut and not sections[cut - 1].chain_end:
            changed = cut - 1 - sections[cut - 1].link
            sections = sections[:changed] + tuple(
                replace(s, chain=None, link=0) for s in sections[changed:cut]) + sections[cut:]
        sections = tuple(self.chained(pieces, sections, caps, first=changed))
        return Growth(pieces, sections, caps, grown.start, q, len(prog.moves), raw[-1],
                      self.trims[-1][0], cut + self.starts[-1], self, self.last_zone,
                      self.last_entry, changed), cut



@dataclass(frozen=True, eq=False)
class Growth:
    """A trajectory's pieces as a longer program can extend them (the online queue's):
    sections, junction caps, the joints where the moves end, and the last move's piece as it
    made it (before the corner with a next one; ``last_head``: what the corner before it takes,
    ``last_at``: where its entries begin in ``pieces``)."""

    pieces: tuple[PathPiece, ...]
    sections: tuple[SpeedSection, ...]
    caps: np.ndarray
    start: np.ndarray
    end: np.ndarray
    moves: int                      # the moves built
    last: PathPiece | None
    last_head: float
    last_at: int
    builder: _Builder               # the rates of the pieces it made
    #: the zone the corner before ``last`` took before any halving (what the corner after it
    #: may take of it: :func:`_room`)
    last_zone: float = 0.0
    #: the timed motion ``last`` runs when it is entered moving, blended in time from the
    #: move before (None: at rest)
    last_entry: TimedMotion | None = None
    #: the first section that :func:`extend` changed: its cut, or the first of a chain that
    #: ran on into it (made again with the new pieces); the plan is made again from there
    replan: int = 0


def build_growing(program: Program, robot: Robot | None = None, profile: str | None = None,
                  cycle: float | None = None, stops=()) -> tuple[Trajectory, Growth]:
    """Program -> :class:`Trajectory` (unshaped: :func:`~scaractl.motion.planned.build`
    applies SHAPER), and the :class:`Growth` that :func:`extend` extends. ``profile`` /
    ``cycle`` override the program's settings; ``stops``: the online interpolator's
    :class:`~scaractl.motion.profiles.plan.Stop` / ``Go`` events."""
    robot = robot or default_robot()
    program = program.with_overrides(profile, cycle)
    builder = _Builder(program, robot)
    try:
        pieces, sections, caps = builder.build()
    except ProgramError as error:
        raise error.located(program.path, program.source) from None
    changes = [TimedFeed(c.time, c.feed) for c in program.feed_changes]
    plan = planned(program, pieces, lambda: plan_motion(sections, caps, changes, stops))
    raw = builder.raw
    grown = Growth(tuple(pieces), tuple(sections), caps, builder.start, builder.end,
                   len(program.moves), raw[-1] if raw else None,
                   builder.trims[-1][0] if raw else 0.0,
                   builder.starts[-1] if raw else len(pieces), builder,
                   builder.last_zone if raw else 0.0, builder.last_entry if raw else None)
    return Trajectory(program, robot, tuple(pieces), plan, builder.start, program.cycle,
                      tuple(builder.notes)), grown


def extend(grown: Growth, program: Program, robot: Robot) -> tuple[Growth, int]:
    """The pieces of ``program``, whose first ``grown.moves`` moves ``grown`` holds: only
    the new moves' pieces are built, and the last one's before them made again (its corner
    with the next); the index of the first piece that changed."""
    try:
        return _Builder(program, robot).extend(grown)
    except ProgramError as error:
        raise error.located(program.path, program.source) from None


def planned(program: Program, pieces, make):
    """``make()``'s plan of ``program``'s ``pieces``; a section that cannot be planned is a
    :class:`ProgramError` at its move."""
    try:
        return make()
    except PlanningError as error:
        if error.section is None:
            raise
        move = program.moves[pieces[error.section].move]
        raise ProgramError([Diagnostic(in_context(move, f"{move.kind} cannot be planned: {error}"
                                                  "; its feed, ACCEL, DECEL or JERK may be too "
                                                  "small or too large for its length"),
                                       move.span, code="unplannable")],
                           program.path, program.source) from None
