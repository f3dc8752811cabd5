"""The path pieces and the trajectory they make: the values every stage after planning reads
(the sampler, the exports, the viewer), and the few facts of a junction the builder's parts
share.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields

import numpy as np

from scaractl.errors import Diagnostic, ProgramError, Span
from scaractl.geometry import Arc, Line, PolyCurve, Spline
from scaractl.kinematics.robot import Robot
from scaractl.lang.moves import Move, Program
from scaractl.motion.kinds import JOINT_KINDS, in_context
from scaractl.motion.timed import TimedMotion
from scaractl.motion.profiles.plan import Plan


#: Tangent directions closer than this pass a junction without stopping [rad] (0.1 deg).
TANGENT_TOLERANCE = math.radians(0.1)


#: What the notes of a trajectory say (``Diagnostic.code``): a zone shrunk to fit, a corner made
#: an exact stop, a move slowed below its feed by a limit, a junction passed slower.
NOTE_CODES = ("zone-reduced", "exact-stop", "speed-lowered", "junction-capped")


#: The kinds of the errors a plan raises (``Diagnostic.code``): a target beyond the reach or
#: a joint limit, a path that leaves them between its points, a Cartesian move asked to change
#: the elbow or only to turn the tool, a degenerate path, the stretched or folded arm, a
#: JUMP's LIMZ below its ends or ARCH beyond its lift, a section no profile plans, a joint's
#: speed or acceleration beyond its limit in the stream, a stream of more rows than allowed.
#: Each hint names a way out that works (tests/test_hints.py applies them).
ERROR_CODES = ("target-unreachable", "path-unreachable", "path-beyond-limits", "elbow-change",
               "turn-only", "degenerate-path", "singular", "limz-low", "arch-long",
               "unplannable", "joint-rate", "too-long")


@dataclass(frozen=True, eq=False)
class PathPiece:
    """The geometry of one speed section.

    Cartesian pieces: ``curve`` and the tool yaw ``phi0`` -> ``phi1`` [deg], linear in s, or on
    a corner path the quintic ``phi_coeffs`` in s (ascending) that meets its neighbours' yaw
    rates with no step in the rate or its derivative.
    Timed pieces (JUMP): ``timed`` is the joints' motion in time (no curve), of which the
    piece runs the part ``window`` [s]; its section's position is the time in that part.
    Joint pieces (MOVJ): ``curve`` is the line from ``q0`` to ``q0 + dq`` in scaled joint space
    (each joint over its speed limit, :meth:`Robot.joint_scale`), so the path length s is in
    seconds at full joint speed; a MOVJ corner path (JOINT_CORNER) is a curve there. WAIT:
    ``q0``, ``dq`` = 0 and no curve.
    ``move``: index of the program's move; ``s_offset``: where along that move it starts.
    """

    kind: int
    move: int
    curve: Line | Arc | Spline | PolyCurve | None = None
    phi0: float = 0.0
    phi1: float = 0.0
    q0: np.ndarray | None = None
    dq: np.ndarray | None = None
    s_offset: float = 0.0
    hand: str = "lefty"
    j1_start: float = 0.0
    phi_coeffs: tuple[float, ...] | None = None
    corner: bool = False      # a corner path (ZONE), passed through, never started from rest
    tool: tuple[float, float, float, float] = (0.0, 0.0, 0.0, 0.0)   # the move's TCP offset
    jump: str = ""            # a JUMP's part: "lift", "traverse" or "descent"
    arch: tuple[float, bool] | None = None   # a JUMP's arch at the part's end: ARCH [mm of z]
                                             # and whether the program gave it
    joined: bool = False      # continues the piece before it (a JUMP3's part after the first)
    timed: TimedMotion | None = None          # TIMED: the joints' motion in time
    window: tuple[float, float] = (0.0, 0.0)  # TIMED: the part of it this piece runs [s]
    flying: bool = False      # TIMED: entered moving, from the piece before (a blended MOVJ)
    transition: bool = False  # a corner path that joins a tangent junction whose curvature
                              # steps (within TOLERANCE of the path), passed at speed
    smoothed: float = 0.0     # what the transitions at its ends took of it [mm]: its speed
                              # cap's search takes it as that much longer (passed at speed)

    def phi(self, s) -> np.ndarray:
        """Tool yaw at path lengths ``s`` [deg]."""
        s = np.asarray(s, dtype=float)
        if self.phi_coeffs is None:
            return self.phi0 + (self.phi1 - self.phi0) * s / self.length
        return np.polynomial.polynomial.polyval(s, self.phi_coeffs)

    def phi_rate(self, s):
        """d phi / ds at path lengths ``s`` (a float or an array) [deg/mm]."""
        if self.phi_coeffs is None:
            slope = (self.phi1 - self.phi0) / self.length
            return slope if type(s) is float or np.ndim(s) == 0 else np.full(np.shape(s), slope)
        c = self.phi_coeffs
        return c[1] + s * (2 * c[2] + s * (3 * c[3] + s * (4 * c[4] + s * 5 * c[5])))

    def changed(self, **values) -> "PathPiece":
        """This piece with the fields ``values`` changed (``dataclasses.replace`` without its
        call of ``__init__``: a fifth of its cost; pieces are changed once or twice a move)."""
        if not values.keys() <= _FIELDS:
            raise TypeError(f"PathPiece has no field {sorted(values.keys() - _FIELDS)[0]!r}")
        piece = object.__new__(PathPiece)
        piece.__dict__.update(self.__dict__)
        piece.__dict__.update(values)
        return piece

    @property
    def length(self) -> float:
        return self.curve.length if self.curve is not None else 1.0

    @property
    def cartesian(self) -> bool:
        return self.kind not in JOINT_KINDS

    @property
    def duration(self) -> float:
        """A timed piece's duration [s] (0 for the others)."""
        return self.window[1] - self.window[0]


_FIELDS = frozenset(f.name for f in fields(PathPiece))


@dataclass(frozen=True, eq=False)
class Trajectory:
    """A program made ready to sample: pieces, their speed plan, the start pose."""

    program: Program
    robot: Robot
    pieces: tuple[PathPiece, ...]
    plan: Plan
    start: np.ndarray        # joints at t = 0
    cycle: float             # [s]
    notes: tuple[Diagnostic, ...] = ()   # reduced zones, forced stops, lowered speeds
    shaping: object = None   # the plan's input shaping (scaractl.motion.shaping.Shaping)

    @property
    def duration(self) -> float:
        return self.plan.duration

    @property
    def profile(self) -> str:
        """The profile of the moves ("quintic"; "quintic+trapezoid" when a program mixes them)."""
        return "+".join(sorted({m.profile for m in self.program.moves})) or "quintic"


def _error(move: Move, message: str, hint: str | None = None, span: Span | None = None,
           code: str | None = None):
    return ProgramError([Diagnostic(in_context(move, message), span or move.span, hint,
                                    code=code)])


def _passes(a: PathPiece | None, b: PathPiece | None) -> bool:
    """Whether the motion may pass the junction of ``a`` and ``b`` without stopping: both
    paths or both joint moves, tangent, and (paths) the tool's yaw rate without a step
    (docs/motion.md). A joint move that meets a Cartesian one, a WAIT, or no piece: a stop."""
    if a is None or b is None or a.cartesian != b.cartesian or a.curve is None or b.curve is None:
        return False
    if _angle(_end_tangent(a), _start_tangent(b)) > TANGENT_TOLERANCE:
        return False
    return not a.cartesian or abs(a.phi_rate(a.length) - b.phi_rate(0.0)) <= 1e-9


def _state(curve, s: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Point, unit tangent and curvature vector of ``curve`` at path length ``s``."""
    if isinstance(curve, Line):
        return curve.start + s * curve.direction, curve.direction, np.zeros_like(curve.start)
    at = np.array([s])
    return curve.point(at)[0], curve.tangent(at)[0], curve.curvature_vector(at)[0]


def _end_tangent(piece: PathPiece) -> np.ndarray:
    curve = piece.curve
    if isinstance(curve, (Line, PolyCurve)):
        return curve.direction if isinstance(curve, Line) else curve.end_direction
    return curve.tangent(np.array([piece.length]))[0]


def _start_tangent(piece: PathPiece) -> np.ndarray:
    curve = piece.curve
    if isinstance(curve, (Line, PolyCurve)):
        return curve.direction if isinstance(curve, Line) else curve.start_direction
    return curve.tangent(np.array([0.0]))[0]


def _angle(u, v) -> float:
    """The angle between two vectors of any dimension [rad]: 2 atan2(|a - b|, |a + b|) of the
    unit vectors a, b (Kahan's form, exact near 0 and near pi)."""
    u, v = u.tolist(), v.tolist()
    nu, nv = math.sqrt(sum([x * x for x in u])), math.sqrt(sum([x * x for x in v]))
    a, b = [x / nu for x in u], [x / nv for x in v]
    return 2.0 * math.atan2(math.dist(a, b), math.hypot(*[x + y for x, y in zip(a, b)]))
