"""The semantic pass's result: fully specified moves, ready for the planner.

Every value is resolved: units converted to mm, deg, s (shares 0..1), modal settings
applied, names replaced by their poses. Each move keeps the source span of its statement.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

from scaractl.errors import Span

PROFILES = ("quintic", "trapezoid", "scurve")
HANDS = ("lefty", "righty")
CARTESIAN_KINDS = ("MOVL", "MOVC", "SPLINE", "JUMP3")


@dataclass(frozen=True, slots=True)
class Pose:
    """A target: Cartesian ``(x, y, z [mm], phi [deg])`` or joints ``(j1, j2 [deg], j3 [mm], j4 [deg])``."""

    frame: str                                  # "cartesian" | "joint"
    values: tuple[float, float, float, float]
    span: Span | None = None
    name: str | None = None

    @property
    def is_joint(self) -> bool:
        return self.frame == "joint"


@dataclass(frozen=True, slots=True)
class Move:
    """One motion statement with everything it needs resolved.

    ``targets``: MOVJ / MOVL / JUMP / JUMP3 one pose; MOVC (via, end); SPLINE the points passed;
    WAIT none. Cartesian targets are the TCP's of ``tool``, in the base frame.
    """

    kind: str                       # MOVJ | MOVL | MOVC | SPLINE | JUMP | JUMP3 | WAIT
    targets: tuple[Pose, ...]
    feed: float                     # Cartesian feed [mm/s]
    feed_is_modal: bool             # no V= of its own: follows SPEED v AT t
    joint_speed: float              # MOVJ: share of each joint's speed limit, (0, 1]
    accel: float                    # [mm/s^2]
    decel: float                    # [mm/s^2]
    jerk: float                     # [mm/s^3] (scurve)
    zone: float                     # corner blend radius at this move's end [mm]
    profile: str                    # quintic | trapezoid | scurve
    hand: str | None                # lefty | righty | None (keep the current elbow)
    cycle: float                    # interpolation period [s]
    span: Span                      # of the statement, in its file (span.source: an INCLUDEd one)
    duration: float = 0.0           # WAIT [s]
    context: tuple[str, ...] = ()   # the loops and calls that made it, outermost first:
                                    # ("FOR i = 3 (line 4)", "CALL pick(2) (line 9)")
    triggers: tuple = ()            # DOUT(n, ON, d) along it (scaractl.lang.signals.Trigger)
    wait_input: object = None       # WAIT DIN: its scaractl.lang.signals.InputWait
    tool: tuple[float, float, float, float] = (0.0, 0.0, 0.0, 0.0)   # TCP from the flange
                                    # (x, y, z [mm], phi [deg]); zeros: the flange
    limz: float = math.nan          # JUMP: the TCP's z at the top of its arch [mm]
    arch: tuple[float | None, float | None] = (None, None)   # JUMP: ARCH a, b [mm]; None:
                                    # the default (DEFAULT_ARCH, at most the lift / descent)
    shaper: object = None           # SHAPER in force (scaractl.motion.shaping.Shaper); None: off

    @property
    def line(self) -> int:
        return self.span.line

    @property
    def is_cartesian(self) -> bool:
        return self.kind in CARTESIAN_KINDS

    @property
    def target(self) -> Pose | None:
        return self.targets[-1] if self.targets else None


@dataclass(frozen=True)
class FeedChange:
    """``SPEED v AT t``: at program time ``time`` [s] the feed becomes ``feed`` [mm/s]."""

    time: float
    feed: float
    span: Span


@dataclass(frozen=True)
class Program:
    """A checked program: its moves in order, its timed feed changes, its start pose."""

    moves: tuple[Move, ...]
    feed_changes: tuple[FeedChange, ...]
    start: Pose
    cycle: float                                # [s]
    points: dict[str, Pose] = field(default_factory=dict)
    path: str | None = None
    source: str | None = field(default=None, repr=False)
    files: tuple[str, ...] = ()     # the INCLUDE and POINTS files it read, besides its own
    outputs: tuple = ()             # DOUT n ON|OFF between moves (scaractl.lang.signals.OutputSet)

    def with_overrides(self, profile: str | None = None, cycle: float | None = None) -> "Program":
        """The same program with the command line's ``--profile`` / ``--cycle`` in force."""
        from dataclasses import replace

        moves = self.moves
        if profile is not None:
            moves = tuple(replace(m, profile=profile) for m in moves)
        if cycle is not None:
            moves = tuple(replace(m, cycle=cycle) for m in moves)
        return replace(self, moves=moves, cycle=cycle if cycle is not None else self.cycle)
