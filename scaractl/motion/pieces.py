"""Moves -> path pieces + junction caps + speed plan: everything the stream samples.

Each speed section of the plan moves one path piece: a line, an arc (a MOVC, or a ZONE
blend), a spline, a joint-space move (MOVJ, progress 0..1) or a standstill (WAIT).
Reachability and joint limits are checked here on every piece, before any sampling.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np

from scaractl.errors import Diagnostic, PlanningError, ProgramError, Span, folded
from scaractl.geometry import (Arc, GeometryError, Line, PolyCurve, PolyCurves, Spline,
                               corner_paths)
from scaractl.geometry.polycurves import split
from scaractl.geometry.blend import (TRANSITION_RATE, TRANSITION_REACH, corner_yaw,
                                     transition_paths)
from scaractl.kinematics import workspace
from scaractl.kinematics.robot import Robot, default_robot
from scaractl.kinematics.scara import (HAND_SIGN, flange_of, forward, has_tool, hand_of,
                                       inverse, inverse_point, planar_inverse, reach_error)
from scaractl.lang.moves import Move, Pose, Program
from scaractl.lang.units import SPEED
from scaractl.motion.kinds import (ARC, JOINT, JOINT_CORNER, JOINT_KINDS, LINE, SPLINE, TIMED, _fmt,
                                   in_context, leaves_reach)
from scaractl.motion.timed import TimedMotion, jump, stroke, transition, zone_entry
from scaractl.motion.limits import (CORNER_PART_LENGTH, F_JERK_PASS, RUNG_LENGTH, PathRates,
                                    PieceLimits, RatesBatch, batches, corner_ladder,
                                    joint_path_rates, junction_cap, Ladder, ladder, piece_limits,
                                    pieces_limits, pieces_rates, speed_limit_curves,
                                    worth_a_ladder)
from scaractl.motion.profiles.plan import Plan, TimedFeed, plan_motion, shift
from scaractl.motion.profiles.profile import horner
from scaractl.motion.profiles.quintic import zone_factor
from scaractl.motion.profiles.section import Limits, SpeedSection

#: Tangent directions closer than this pass a junction without stopping [rad] (0.1 deg).
TANGENT_TOLERANCE = math.radians(0.1)
#: Corners that turn by more than this are exact stops, whatever the ZONE [rad].
TURN_BACK = math.radians(179.0)
#: A JUMP's arch without ARCH: this far below LIMZ on the lift and on the descent [mm] (at
#: most all of them).
DEFAULT_ARCH = 30.0
#: A zone shrunk below this is no zone: the corner is an exact stop [mm].
NEGLIGIBLE_ZONE = 1e-3
#: What the notes of a trajectory say (``Diagnostic.code``): a zone shrunk to fit, a corner made
#: an exact stop, a move slowed below its feed by a limit, a junction passed slower.
NOTE_CODES = ("zone-reduced", "exact-stop", "speed-lowered", "junction-capped")
#: How many lengths a transition at a tangent junction is tried at (:meth:`_Builder.transition_curves`).
TRANSITION_TRIES = 4
#: The share of TOLERANCE a transition may leave the path by at its TRANSITION_POINTS check
#: points: what lies between them (0.004 % farther at most, measured) stays within TOLERANCE.
TRANSITION_KEEP = 0.9999
#: The kinds of the errors a plan raises (``Diagnostic.code``): a target beyond the reach or
#: a joint limit, a path that leaves them between its points, a Cartesian move asked to change
#: the elbow or only to turn the tool, a degenerate path, the stretched or folded arm, a
#: JUMP's LIMZ below its ends or ARCH beyond its lift, a section no profile plans, a joint's
#: speed or acceleration beyond its limit in the stream, a stream of more rows than allowed.
#: Each hint names a way out that works (tests/test_hints.py applies them).
ERROR_CODES = ("target-unreachable", "path-unreachable", "path-beyond-limits", "elbow-change",
               "turn-only", "degenerate-path", "singular", "limz-low", "arch-long",
               "unplannable", "joint-rate", "too-long")
#: Spacing of the reachability check along Cartesian pieces [mm].
CHECK_SPACING = 0.5
#: The check runs in batches of this many points and stops at the first that fails, so a path
#: that leaves the workspace costs what its part inside does, whatever its length.
CHECK_BATCH = 1 << 15
#: Points at which a joint-space corner path's joints are checked.
JOINT_CHECK_POINTS = 33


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
            return slope if np.ndim(s) == 0 else np.full(np.shape(s), slope)
        c = self.phi_coeffs
        return c[1] + s * (2 * c[2] + s * (3 * c[3] + s * (4 * c[4] + s * 5 * c[5])))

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


class _Builder:
    def __init__(self, program: Program, robot: Robot) -> None:
        self.program, self.robot = program, robot
        self.notes: list[Diagnostic] = []     # reduced zones, forced stops, lowered speeds
        self.rates: dict[int, PathRates] = {}  # id(piece) -> its derivatives at its two ends
        self.caps_of: dict[int, tuple] = {}   # line -> (lowest speed cap, reason, move)
        self.limits: dict[int, PieceLimits] = {}  # id(Cartesian piece) -> its caps and limits
        self.ladders: dict[int, Ladder] = {}      # id(piece) -> its speed ladder
        self.part_caps: dict[int, tuple[float, bool]] = {}  # id(part of a speed ladder) -> its
                                                  # cap [mm/s], and whether it is a rung below
                                                  # the piece's top
        self.capped: list[tuple[int, Diagnostic]] = []   # (junction, its note) of caps()
        self.top_change = max([c.feed for c in program.feed_changes], default=0.0)
        self.smooth_of: dict[int, tuple[int, bool]] = {}   # id(transition) -> (the move
                                                            # after it, shortened by its moves)
        self.passing: dict[tuple, bool] = {}    # (piece, next piece) -> :func:`_passes`

    def joints_of(self, pose: Pose, hand: str, j1_ref: float, move: Move | None,
                  tool=None) -> np.ndarray:
        """The joints of ``pose`` (the TCP's of the move's tool, or of ``tool``)."""
        if pose.is_joint:
            q = np.asarray(pose.values, dtype=float)
        else:
            tool = move.tool if move is not None else tool
            q, ok = inverse(self.robot, np.array([pose.values]), hand, j1_ref, tool=tool)
            if not ok[0]:
                r = math.hypot(*flange_of(pose.values, tool)[:2])
                message = (f"point {_fmt(pose.values[:3])} is out of reach: r = {r:.3f} mm"
                           + (" (of the flange)" if tool is not None and any(tool) else "")
                           + f", the arm reaches {workspace.describe_band(self.robot)}")
                raise self._target_error(move, message, pose, hand, j1_ref, tool)
            q = q[0]
            joint = workspace.beyond(self.robot, q)
            if joint is not None:
                raise self._target_error(move, workspace.limit_message(
                    self.robot, q, joint, pose.values, hand, tool), pose, hand, j1_ref, tool)
        self.check_limits(q[None], [pose.values], move, pose.span)
        return q

    def _target_error(self, move: Move | None, message: str, pose: Pose, hand: str,
                      j1_ref: float, tool) -> ProgramError:
        """The error of a Cartesian target the arm does not reach within its limits, with a
        way out (:func:`~scaractl.kinematics.workspace.way_out`) where there is one."""
        kind = move.kind if move is not None else "START"
        end = move.targets[-1] if move is not None and move.targets else None
        hint = None if move is None else workspace.way_out(
            self.robot, pose.values, hand, j1_ref, kind, tool,
            None if end is None or end.is_joint else end.values)
        return ProgramError([Diagnostic(in_context(move, message) if move else message,
                                        pose.span or (move.span if move else None), hint,
                                        code="target-unreachable")])

    def check_limits(self, q: np.ndarray, poses, move: Move | None,
                     span: Span | None = None, hint: str | None = None,
                     joints: slice = slice(None)) -> None:
        """Joints ``q`` (N, 4) at ``poses`` within their limits (those of ``joints``), else an
        error at ``span`` (default: the move's) naming the first joint beyond, with ``hint``."""
        if len(q) == 1 and joints == slice(None):     # one target within its limits: fast
            (a1, a2, a3, a4), (b1, b2, b3, b4) = self.robot.joint_min, self.robot.joint_max
            q1, q2, q3, q4 = q[0].tolist()
            if (a1 - 1e-9 <= q1 <= b1 + 1e-9 and a2 - 1e-9 <= q2 <= b2 + 1e-9
                    and a3 - 1e-9 <= q3 <= b3 + 1e-9 and a4 - 1e-9 <= q4 <= b4 + 1e-9):
                return
        lo, hi = self.robot.lower, self.robot.upper
        checked = np.zeros(4, dtype=bool)
        checked[joints] = True
        bad = ((q < lo - 1e-9) | (q > hi + 1e-9)) & checked
        if bad.any():
            row, col = np.argwhere(bad)[0]
            message = workspace.limit_message(
                self.robot, q[row], int(col), np.asarray(poses)[min(row, len(poses) - 1)],
                hand_of(q[row]), move.tool if move is not None else None)
            raise ProgramError([Diagnostic(
                in_context(move, message) if move else message,
                span or (move.span if move else None), hint, code="path-beyond-limits")])

    def start_joints(self) -> np.ndarray:
        """The joints at the program's start (its first move's hand and tool)."""
        prog = self.program
        start_hand = prog.moves[0].hand if prog.moves and prog.moves[0].hand else "lefty"
        return self.joints_of(prog.start, start_hand, self.robot.home[0], None,
                              prog.moves[0].tool if prog.moves else None)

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
        self.notes.sort(key=lambda d: d.span.line if d.span else 0)
        return pieces, sections, caps

    def rated(self, pieces: list[PathPiece], before: PathPiece | None = None) -> list[PathPiece]:
        """``pieces`` with the rates at their ends and the limits of the Cartesian ones, in
        batches, and each that starts or ends slow cut into the parts of its speed ladder
        (:meth:`ladders_of`, :meth:`parts`); ``before``: the piece before the first (None: the
        first starts at rest). The corner paths first, cut where their speed limit curve
        varies (:func:`~scaractl.motion.limits.corner_ladder`): a ladder climbs from the speed
        of the corner part beside it."""
        self.rate([p for p in pieces if p.corner], corners=True)
        pieces = self.parts(pieces)
        ends = self.slow_ends(pieces, before)
        self.rate([p for p in pieces if not p.corner], ends)
        return self.parts(pieces)

    def rate(self, pieces: list[PathPiece], ends: dict | None = None,
             corners: bool = False) -> None:
        """The rates at their ends and the limits of the Cartesian ``pieces``, in batches;
        the ladders of those in ``ends`` (id -> the speeds at their ends, :meth:`slow_ends`),
        or with ``corners`` of the corner paths among them, from the same rates."""
        for run in batches([p for p in pieces if p.cartesian]):
            batch = pieces_rates(self.robot, run)
            self.rates.update(zip(map(id, run), batch.ends()))
            self.limits.update(self.cartesian_limits(run, batch))
            if ends:
                self.ladders_of(run, batch, ends)
            if corners:
                self.corner_ladders_of(run, batch)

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
        return Growth(pieces, sections, caps, grown.start, q, len(prog.moves), raw[-1],
                      self.trims[-1][0], cut + self.starts[-1], self, self.last_zone,
                      self.last_entry), cut

    def place(self, q: np.ndarray, deferred: list | None = None,
              first: int = 0) -> list[PathPiece] | None:
        """The moves' pieces (from move ``first`` on) from the start joints ``q``, each
        checked along its path (reach, joint limits); the joints where they end are left in
        ``placed_end``. With ``deferred`` (a list), the Cartesian pieces are checked after all
        moves are placed, in one pass (:meth:`joints_along`), their end joints solved alone
        on the way; then None if anything is wrong or differs from the check one move at a
        time would give (j1 passing +-180 deg on a path), for the caller to place the moves
        again without ``deferred``, for the errors as they are reported: every wrong move,
        in order."""
        pieces: list[PathPiece] = []
        diagnostics: list[Diagnostic] = []
        for index in range(first, len(self.program.moves)):
            move = self.program.moves[index]
            try:
                q = self.add_move(index, move, q, pieces, deferred)
            except ProgramError as error:
                if deferred is not None:
                    return None
                diagnostics += error.diagnostics
                try:   # go on from the move's target, to report later mistakes too
                    q = self.joints_of(move.target, move.hand or hand_of(q), q[0], move)
                except (ProgramError, TypeError, AttributeError):
                    break
        if diagnostics:
            raise ProgramError(folded(diagnostics))
        if deferred:
            joints, bounds, bad = self.joints_along([p for p, _ in deferred])
            ends = np.array([q_end for _, q_end in deferred])
            if bad.any() or not np.allclose(joints[bounds[1:] - 1], ends, rtol=0.0, atol=1e-9):
                return None
        self.placed_end = q
        return pieces

    def add_move(self, index: int, move: Move, q: np.ndarray, pieces: list[PathPiece],
                 deferred: list | None = None) -> np.ndarray:
        robot = self.robot
        hand = hand_of(q)
        tool = move.tool
        if move.kind == "WAIT":
            pieces.append(PathPiece(JOINT, index, q0=q, dq=np.zeros(4), hand=hand, tool=tool))
            return q
        if move.kind == "MOVJ":
            target = self.joints_of(move.target, move.hand or hand, q[0], move)
            dq = target - q
            if max(map(abs, dq.tolist())) > 1e-12:
                scale = robot.joint_scale
                pieces.append(PathPiece(JOINT, index, Line(q / scale, target / scale), q0=q, dq=dq,
                                        hand=hand, tool=tool))
            return target
        if move.kind == "JUMP":
            return self.add_jump(index, move, q, pieces)
        if move.kind == "JUMP3":
            if move.hand and move.hand != hand:
                raise _error(move, f"JUMP3 cannot change the elbow from {hand} to {move.hand}",
                             "a Cartesian move keeps the hand; change it with a MOVJ or JUMP",
                             code="elbow-change")
            return self.add_jump3(index, move, q, pieces)
        if move.hand and move.hand != hand:
            raise _error(move, f"{move.kind} cannot change the elbow from {hand} to {move.hand}",
                         "a Cartesian move keeps the hand; change it with a MOVJ",
                         code="elbow-change")
        inner, outer = robot.reach
        for p in move.targets:          # a target out of reach is named before its path is built
            if not p.is_joint and not inner - 1e-9 <= math.hypot(
                    *(flange_of(p.values, tool) if any(tool) else p.values)[:2]) <= outer + 1e-9:
                self.joints_of(p, hand, q[0], move)
        here = forward(robot, q, tool)
        poses = [forward(robot, np.asarray(p.values), tool) if p.is_joint
                 else np.asarray(p.values) for p in move.targets]
        try:
            if move.kind == "MOVL":
                curve = Line(here[:3], poses[0][:3])
                if curve.length < 1e-9:
                    if abs(poses[0][3] - here[3]) > 1e-9:
                        raise _error(move, "MOVL does not move the tool, only turns it",
                                     "turn the tool in place with MOVJ", code="turn-only")
                    return q
            elif move.kind == "MOVC":
                curve = Arc.through(here[:3], poses[0][:3], poses[1][:3])
            else:
                curve = Spline([here[:3]] + [p[:3] for p in poses])
        except GeometryError as error:
            raise _error(move, str(error), code="degenerate-path") from None
        piece = PathPiece(LINE if move.kind == "MOVL" else ARC if move.kind == "MOVC" else SPLINE,
                          index, curve, here[3], poses[-1][3], hand=hand, j1_start=q[0],
                          tool=tool)
        n = _check_points(piece) if math.isfinite(piece.length) else 0
        if deferred is None or has_tool(tool) or not 0 < n <= CHECK_BATCH:
            q_end = self.check_piece(piece, move)
        else:       # the end of the check's points alone; the rest later, with the others
            q_end = _end_joints(self.robot, piece, min((n - 1) * (piece.length / (n - 1)),
                                                       piece.length))
            if q_end is None:
                raise _error(move, "out of reach")    # placed again one by one, for the error
            deferred.append((piece, q_end))
        pieces.append(piece)
        return q_end

    def check_piece(self, piece: PathPiece, move: Move) -> np.ndarray:
        """IK along the piece, every CHECK_SPACING mm: reach and joint limits, in batches
        that stop at the first point that fails. Returns the end joints."""
        length = piece.length
        if not math.isfinite(length):
            raise _error(move, f"the path of this {move.kind} is degenerate (its length is not "
                         "a finite number: its points lie too close together or in a line)",
                         code="degenerate-path")
        n = _check_points(piece)
        j1 = piece.j1_start
        for begin in range(0, n, CHECK_BATCH):
            s = np.arange(begin, min(n, begin + CHECK_BATCH)) * (length / (n - 1))
            s[-1] = min(s[-1], length)
            poses = np.column_stack([piece.curve.point(s), piece.phi(s)])
            q, ok = inverse(self.robot, poses, piece.hand, j1, tool=piece.tool)
            if not ok.all():
                radius = piece.curve.radius if piece.kind == ARC else 0.0
                message = leaves_reach(self.robot, move, poses[np.flatnonzero(~ok)[0]])
                if radius > self.robot.reach[1]:
                    message += (f" (the arc through its points has a radius of {radius:.6g} "
                                "mm: they lie nearly in a line)")
                raise _error(move, message, self.path_hint(piece, move), code="path-unreachable")
            if workspace.beyond(self.robot, q.min(axis=0)) is not None or \
                    workspace.beyond(self.robot, q.max(axis=0)) is not None:
                self.check_limits(q, poses, move, hint=self.path_hint(piece, move))
            j1, q_end = float(q[-1, 0]), q[-1]
        if piece.kind == ARC:     # its lowest and highest points, where j3 is extreme: they
            s = piece.curve.extremes(np.array([0.0, 0.0, 1.0]))    # may lie between the checks
            if s.size:
                poses = np.column_stack([piece.curve.point(s), piece.phi(s)])
                q, ok = inverse(self.robot, poses, piece.hand, piece.j1_start, tool=piece.tool)
                self.check_limits(q[ok], poses[ok], move, hint=self.path_hint(piece, move),
                                  joints=slice(2, 3))
        return q_end

    def path_hint(self, piece: PathPiece, move: Move) -> str | None:
        """The way out of a Cartesian piece that leaves the reach or the joint limits between
        its ends: for a corner path a ZONE 0 (an exact stop); for a move whose targets the arm
        reaches within its limits (each is checked here: one beyond them is the error), a
        MOVJ (joint interpolation between two poses within the limits stays within them);
        none for a JUMP's parts."""
        if piece.corner:
            return "ZONE=0 on this move: an exact stop at the corner, no corner path"
        if piece.jump or move.kind not in ("MOVL", "MOVC", "SPLINE"):
            return None
        for pose in move.targets:
            self.joints_of(pose, piece.hand, piece.j1_start, move)
        return (f"get there with MOVJ instead: a joint move between two poses within the "
                f"limits stays within them (the {move.kind}'s path cannot)")

    def blend(self, pieces: list[PathPiece], first_head: float = 0.0,
              first_zone: float = 0.0, first_entry=None) -> list[PathPiece]:
        """Round the corners where the first move's ZONE is > 0, as controllers' zone data do:
        the corner path (:func:`~scaractl.geometry.corner_paths`, curvature-continuous) leaves
        the first move ZONE mm before the corner and joins the second ZONE mm after it. A
        zone is shrunk to what fits (half of each neighbouring piece, and the path within
        the zone); a corner that turns back, or whose zone shrinks to nothing, is an exact
        stop. Both are noted, never refused.

        Between two joint moves the corner path is a curve in scaled joint space
        (:meth:`Robot.joint_scale`), and ZONE is converted into it with the first move's
        ratio of joint-space length to TCP chord. A joint move next to a Cartesian one stops
        at their corner.

        All corners are made at once: their zones decided, then their paths chosen and their
        arc-length maps built in one batch per kind (Cartesian, joint space), the corners
        without a path retried at half the zone; then the corner paths are checked along
        their length, all in one pass.

        ``first_head``, ``first_zone``: what the corner before the first piece takes of it, and
        its zone before any halving (extending a trajectory, :meth:`extend`). Kept for that:
        ``trims`` (head and tail taken of each piece), ``starts`` (where each piece's entries
        begin in the result) and ``last_zone`` (the zone the last corner took before any
        halving).

        Joint moves (MOVJ into MOVJ) are blended in time first (:meth:`time_blend`;
        ``first_entry``: the state the first piece is entered at, extending a trajectory)."""
        moves = self.program.moves
        pieces = self.time_blend(pieces, first_entry)
        said: dict[int, tuple[str, str]] = {}       # corner -> its note (at most one each)
        zones = {}                                  # corner -> [d, by_length, per_mm]
        about = {}                                  # corner -> where, ZONE or ARCH, ...
        smooths = {}                                # tangent junction -> (d, curvature step)
        for k in range(len(pieces) - 1):
            a, b = pieces[k], pieces[k + 1]
            move = moves[a.move]
            arch = a.arch if a.arch is not None and b.move == a.move else None
            zone = arch[0] if arch is not None else move.zone
            if b.flying:
                continue                        # blended in time (time_blend)
            if zone > 0 and a.move != b.move and "JUMP" in (move.kind, moves[b.move].kind) \
                    and TIMED in (a.kind, b.kind):
                said[k] = "exact-stop", (f"exact stop at the corner after line {move.line}: "
                                         "the JUMP and the move beside it cannot overlap in "
                                         "time (a Cartesian move, two JUMPs, j3 moving on "
                                         f"both, or no time saved), ZONE {zone:g} mm not "
                                         "applied")
                continue
            if zone > 0 and a.move != b.move and _still_tcp(self, a, moves):
                said[k] = "exact-stop", (f"exact stop at the corner after line {move.line}: the "
                                         "tool does not move on the joint move before it (it "
                                         f"only turns), ZONE {zone:g} mm not applied")
                continue
            if zone > 0 and a.move != b.move and _movj(a, moves) and _movj(b, moves):
                said[k] = "exact-stop", (f"exact stop at the corner after line {move.line}: the "
                                         f"two MOVJs cannot overlap in time within ZONE {zone:g} "
                                         "mm and the joints' limits, or it would not be faster")
                continue
            if not ((a.move != b.move or arch is not None) and a.curve is not None
                    and b.curve is not None):
                continue
            if arch is None:
                head = zones[k - 1][0] if k - 1 in zones else first_zone if k == 0 else 0.0
                smooth = self.transition_at(a, b, head)
                if smooth is not None:
                    zones[k] = [smooth[0], False, 1.0]
                    smooths[k] = smooth
                    continue
            if not zone > 0:
                continue
            where = (f"the {'lift' if a.jump == 'lift' else 'descent'} corner of the "
                     f"{move.kind} at line {move.line}" if arch is not None else
                     f"the corner after line {move.line}")
            what = "ARCH" if arch is not None else "ZONE"
            if a.cartesian != b.cartesian:
                said[k] = "exact-stop", (f"exact stop at {where}: a joint move and a Cartesian "
                                         f"move meet there, ZONE {move.zone:g} mm not applied")
                continue
            turn = _angle(_end_tangent(a), _start_tangent(b))
            if turn <= TANGENT_TOLERANCE:
                continue
            if turn > TURN_BACK:      # (a JUMP straight up and down: its default arch, quietly)
                if arch is None or arch[1]:
                    said[k] = "exact-stop", (f"exact stop at {where}: the path turns back "
                                             f"({math.degrees(turn):.1f} deg), {what} {zone:g} mm "
                                             "not applied")
                continue
            if arch is not None and not a.cartesian:   # ARCH is along z: mm of j3 on the
                per_mm = 1.0 / self.robot.joint_scale[2]   # lift and the descent
            else:
                per_mm = 1.0 if a.cartesian else self.joint_length_per_mm(a)
            if per_mm == 0.0:
                said[k] = "exact-stop", (f"exact stop at {where}: the tool does not move on the "
                                         f"joint move before it, ZONE {move.zone:g} mm not applied")
                continue
            # what the corner before took of a: its zone before any halving (a JUMP's descent
            # corner may then get less of the traverse than that corner finally left it)
            head = zones[k - 1][0] if k - 1 in zones else first_zone if k == 0 else 0.0
            d, room = _room(a, b, head, zone * per_mm, arch is not None)
            zones[k] = [d, d < zone * per_mm, per_mm]
            about[k] = where, what, zone, arch, room
        n = len(pieces)
        self.last_zone = (zones[n - 2][0] if n - 2 in zones else
                          first_zone if n == 1 else 0.0)        # (before corner_curves halves it)
        curves = self.corner_curves(pieces, {k: z for k, z in zones.items() if k not in smooths})
        curves.update(self.transition_curves(pieces, smooths, zones))
        trims = [[0.0, 0.0] for _ in pieces]
        if pieces:
            trims[0][0] = first_head
        for k, (d, by_length, per_mm) in zones.items():
            if k in smooths:
                if k in curves:
                    trims[k][1] = trims[k + 1][0] = d
                continue
            where, what, zone, arch, room = about[k]
            if k not in curves:
                said[k] = "exact-stop", (f"exact stop at {where}: {what} {zone:g} mm shrinks "
                                         "to nothing there (the corner path cannot stay within it)")
                continue
            if d < zone * per_mm and (arch is None or arch[1]):
                why = room if by_length else "the corner path stays within it"
                said[k] = "zone-reduced", (f"{what} {zone:g} mm reduced to {d / per_mm:.3f} "
                                           f"mm at {where}: {why}")
            trims[k][1] = trims[k + 1][0] = d
        for k in sorted(said):
            self.note(moves[pieces[k].move], *said[k])
        self.trims, self.starts = trims, []
        result, corners = [], []
        for k, p in enumerate(pieces):
            self.starts.append(len(result))
            head, tail = trims[k]
            if head or tail:
                p = self.trimmed(p, head, tail)
                taken = ((head if k - 1 in smooths and k - 1 in curves else 0.0)
                         + (tail if k in smooths and k in curves else 0.0))
                if taken:
                    p = replace(p, smoothed=taken)
            if p.curve is not None or p.kind == TIMED or moves[p.move].kind == "WAIT":
                result.append(p)      # a piece taken whole by its corners leaves them meeting
            if k in curves:
                offset = p.s_offset + (p.length if p.curve is not None else 0.0)
                corner = self.corner_piece(pieces[k], pieces[k + 1], curves[k], zones[k][0],
                                           offset, p)
                if k in smooths:
                    corner = replace(corner, transition=True)
                    self.smooth_of[id(corner)] = pieces[k + 1].move, smooths[k][2]
                result.append(corner)
                corners.append(corner)
        self.check_corners(corners)
        return result

    def slow_ends(self, pieces: list[PathPiece], before: PathPiece | None) -> dict:
        """The pieces that may run on a speed ladder, by ``id``: the speed [mm/s] at each of
        their ends that a ladder climbs from (0 at a stop, a corner path's speed; None where
        the motion passes at the speed of the pieces beside). The corner paths' limits must
        be known."""
        moves = self.program.moves

        def end_speed(a, b, other):
            if other is None or not self.passes(a, b):
                return 0.0
            if not other.corner or id(other) not in self.limits:
                return None
            return min(self.limits[id(other)].speed, self.top_feed(moves[other.move]))

        out = {}
        for k, p in enumerate(pieces):
            if not (p.cartesian and not p.corner and not p.jump and not p.joined
                    and p.phi_coeffs is None and p.curve is not None
                    and p.length >= 2 * RUNG_LENGTH):
                continue
            a = pieces[k - 1] if k else before
            b = pieces[k + 1] if k + 1 < len(pieces) else None
            ends = (end_speed(a, p, a), end_speed(p, b, b))
            if ends != (None, None):
                out[id(p)] = ends
        return out

    def ladders_of(self, run: list[PathPiece], batch: RatesBatch, ends: dict) -> None:
        """The speed ladders (:func:`~scaractl.motion.limits.ladder`) of the pieces of ``run``
        in ``ends``, from their rates ``batch``, into ``ladders``."""
        moves, robot, a = self.program.moves, self.robot, batch.all
        mv = [moves[p.move] for p in run]
        worth = worth_a_ladder(robot, batch, [m.accel for m in mv], [m.decel for m in mv],
                               [_jerk(m) for m in mv], [self.top_feed(m) for m in mv])
        stops = np.append(batch.starts[1:], len(a.s)).tolist()
        for p, lo, hi, may in zip(run, batch.starts.tolist(), stops, worth.tolist()):
            if not may or id(p) not in ends:
                continue
            m = moves[p.move]
            one = PathRates(*(x[..., lo:hi] for x in (a.s, a.r1, a.r2, a.r3, a.q1, a.q2, a.q3)))
            found = ladder(robot, one, m.accel, m.decel, _jerk(m), self.top_feed(m), m.profile,
                           ends[id(p)], (robot.k1, robot.k2), p.length)
            if found is not None:
                self.ladders[id(p)] = found

    def corner_ladders_of(self, run: list[PathPiece], batch: RatesBatch) -> None:
        """The parts (:func:`~scaractl.motion.limits.corner_ladder`) of the corner paths of
        ``run`` (not the transitions at tangent junctions, passed at their neighbours'
        speed), from their rates ``batch``, into ``ladders``."""
        may = [k for k, p in enumerate(run)
               if p.corner and not p.transition and p.length >= 2 * CORNER_PART_LENGTH]
        if not may:
            return
        batch = batch.take(may)                 # (their points alone: most corners are short)
        mv = [self.program.moves[run[k].move] for k in may]
        curve = speed_limit_curves(self.robot, batch, [m.accel for m in mv],
                                   [m.decel for m in mv], [_jerk(m) for m in mv],
                                   [self.top_feed(m) for m in mv])
        s = batch.all.s
        stops = np.append(batch.starts[1:], len(s)).tolist()
        for k, m, lo, hi in zip(may, mv, batch.starts.tolist(), stops):
            found = corner_ladder(s[lo:hi], curve[lo:hi], m.profile)
            if found is not None:
                self.ladders[id(run[k])] = found

    def parts(self, pieces: list[PathPiece]) -> list[PathPiece]:
        """``pieces`` with each that has a speed ladder (``ladders``) cut into its parts, each
        with its cap (``part_caps``), their rates and limits made; ``starts`` (the first piece
        of each raw piece) follows."""
        ladders = {id(p): self.ladders[id(p)] for p in pieces if id(p) in self.ladders}
        if not ladders:
            return pieces
        edges = {k: [0.0, *found.cuts, pieces[k].length] for k, found in
                 ((k, ladders.get(id(p))) for k, p in enumerate(pieces)) if found is not None}
        corners = [k for k in edges if pieces[k].corner]      # their curves cut in one batch
        cut = dict(zip(corners, map(self.corner_parts, [pieces[k] for k in corners],
                                    split([pieces[k].curve for k in corners],
                                          [edges[k] for k in corners]),
                                    [edges[k] for k in corners])))
        out, first, made = [], [], []
        for k, p in enumerate(pieces):
            first.append(len(out))
            found = ladders.get(id(p))
            if found is None:
                out.append(p)
                continue
            at = edges[k]
            parts = cut[k] if k in cut else [self.trimmed(p, a, p.length - b)
                                             for a, b in zip(at, at[1:])]
            for part, cap in zip(parts, found.caps):
                self.part_caps[id(part)] = cap, cap < found.top
                out.append(part)
                made.append(part)
        first.append(len(out))       # a piece its corners took whole starts where they meet
        self.starts = [first[k] for k in self.starts]
        self.rate(made)
        return out

    def time_blend(self, pieces: list[PathPiece], entry: TimedMotion | None = None
                   ) -> list[PathPiece]:
        """Joint moves blended in time at ZONE > 0, as controllers blend PTP moves.

        Into a MOVJ (from a MOVJ, or from a JUMP once its traverse has ended): once the TCP
        is within ZONE mm of the first move's target (not before half of its time), the
        motion goes on from its state there (joints, speeds, accelerations) to rest at the
        MOVJ's target by ruckig's time-optimal synchronized motion
        (:func:`~scaractl.motion.timed.transition`, every joint within its limits).
        Into a JUMP (from a MOVJ that does not move j3): the JUMP's lift starts that early,
        its strokes added to the end of the MOVJ's (different joints: each keeps its limits),
        its traverse never before the MOVJ has ended.
        A blend that would leave the joints' range, or not be faster than the exact stop, is
        not made. The pieces of a chain become timed pieces, one each (the result matches
        ``pieces`` one to one), each the part of its motion up to where the next begins; a
        MOVJ entered at rest keeps its own profile. ``entry``: the motion the first piece
        runs when it is entered moving (extending a trajectory); the last piece's is kept in
        ``last_entry``."""
        moves, robot = self.program.moves, self.robot
        n = len(pieces)
        motions, ends = [None] * n, [None] * n
        flying = [False] * n
        if entry is not None and n:
            motions[0], flying[0] = entry, True
        for k in range(n - 1):
            a, b = pieces[k], pieces[k + 1]
            ma, mb = moves[a.move], moves[b.move]
            if not (ma.zone > 0 and a.move != b.move and _joint_move(a, moves)
                    and _joint_move(b, moves)) or "JUMP" == ma.kind == mb.kind:
                continue
            if _still_tcp(self, a, moves):  # ZONE is the TCP's distance: none to measure, and
                continue                    # the tool's turn is what the move is for
            motion = motions[k] or _alone(robot, a, ma)
            earliest = motion.duration / 2
            if ma.kind == "JUMP":          # not before its traverse has ended
                earliest = max(earliest, motion.traverse[1])
            target = forward(robot, a.q0 + a.dq, a.tool)[:3]
            leave = zone_entry(robot, motion, target, ma.zone, a.tool, earliest)
            if mb.kind == "JUMP":           # its traverse not before the move has ended
                leave = max(leave, motion.duration - b.timed.traverse[0])
            after = _after(robot, motion, leave, b, mb)
            if after is None:
                continue
            if leave + after.duration > motion.duration + _alone(robot, b, mb).duration - 1e-9:
                continue
            motions[k], ends[k] = motion, leave
            motions[k + 1], flying[k + 1] = after, True
        self.last_entry = motions[-1] if n and flying[-1] else None
        out = list(pieces)
        for k, motion in enumerate(motions):
            if motion is not None:
                out[k] = replace(pieces[k], kind=TIMED, curve=None, timed=motion,
                                 window=(0.0, motion.duration if ends[k] is None else ends[k]),
                                 flying=flying[k])
        return out

    def top_feed(self, move: Move) -> float:
        """The highest feed ``move`` may run at [mm/s] (its own, or a later SPEED ... AT)."""
        return max(move.feed, self.top_change) if move.feed_is_modal else move.feed

    def transition_at(self, a: PathPiece, b: PathPiece, head: float):
        """At a tangent junction of a line or arc into a line or arc whose curvature steps
        so much that the junction cap (:func:`~scaractl.motion.limits.junction_cap`, the TCP's)
        would lower the speed below the feed: the longest half-length d [mm] a transition
        may have there (by the first move's TOLERANCE, or its ZONE if longer, at most half of
        each piece, ``head`` taken of a already) and the curvature step [1/mm]; else None
        (also where a transition that long could not pass faster than the cap), and whether
        the pieces' lengths shortened it."""
        if not (a.cartesian and b.cartesian and a.move != b.move
                and isinstance(a.curve, (Line, Arc)) and isinstance(b.curve, (Line, Arc))
                and not (isinstance(a.curve, Line) and isinstance(b.curve, Line))):
            return None
        if (_angle(_end_tangent(a), _start_tangent(b)) > TANGENT_TOLERANCE
                or abs(a.phi_rate(a.length) - b.phi_rate(0.0)) > 1e-9):
            return None
        step = math.dist(_state(a.curve, a.length)[2].tolist(), _state(b.curve, 0.0)[2].tolist())
        if step < 1e-9:
            return None
        moves = self.program.moves
        first, second = moves[a.move], moves[b.move]
        jerk = min(first.jerk, second.jerk)
        cap = math.sqrt(0.5 * jerk * second.cycle / step)
        if cap >= min(self.top_feed(first), self.top_feed(second)):
            return None                     # the step is within the limits: as programmed
        want = max(TRANSITION_REACH * math.sqrt(first.tolerance / step), first.zone)
        d = min(want, a.length / 2, a.length - head, b.length / 2)
        if d < NEGLIGIBLE_ZONE or math.cbrt(F_JERK_PASS * jerk * d / (TRANSITION_RATE * step)) <= cap:
            return None
        return d, step, d < want

    def transition_curves(self, pieces: list[PathPiece], smooths: dict, zones: dict) -> dict:
        """The transitions at the tangent junctions ``smooths`` (junction -> (longest d,
        curvature step)): the quintic of the longest d found that leaves the programmed
        pieces by at most the first move's TOLERANCE (or stays within its ZONE of the
        junction), its d left in ``zones``: junction -> :class:`~scaractl.geometry.PolyCurve`.
        A try that leaves the path by more than TOLERANCE is followed by one shortened by the
        square root of the excess (the distance grows as d^2), at most TRANSITION_TRIES in all;
        a junction with none keeps its step."""
        moves = self.program.moves
        todo = {k: smooth[0] for k, smooth in smooths.items()}
        chosen = {}
        for _ in range(TRANSITION_TRIES):
            if not todo:
                break
            tries = list(todo.items())
            ends = np.array([self.corner_ends(pieces[k], pieces[k + 1], d) for k, d in tries])
            coeffs, points = transition_paths(*ends[:, :6].transpose(1, 0, 2))
            points = points.transpose(1, 2, 0)                       # (tries, points, 3)
            todo = {}
            for n, (k, d) in enumerate(tries):
                move = moves[pieces[k].move]
                off = float(np.minimum(pieces[k].curve.distance(points[n]),
                                       pieces[k + 1].curve.distance(points[n])).max())
                far = float(np.linalg.norm(points[n] - ends[n, 6], axis=1).max())
                if off <= move.tolerance * TRANSITION_KEEP or (
                        move.zone > 0 and far <= move.zone * (1 + 1e-9)):
                    chosen[k] = coeffs[n], d
                elif off > 0:
                    shorter = d * min(0.995 * math.sqrt(move.tolerance * TRANSITION_KEEP / off),
                                      0.995)
                    if shorter >= NEGLIGIBLE_ZONE:
                        todo[k] = shorter
        if not chosen:
            return {}
        batch = PolyCurves(np.array([c for c, _ in chosen.values()]))
        curves = {}
        for i, (k, (_, d)) in enumerate(chosen.items()):
            if batch.valid[i]:
                curves[k] = batch.curve(i)
                zones[k][0] = d
        return curves

    def corner_curves(self, pieces: list[PathPiece], zones: dict) -> dict:
        """The corner paths of the corners ``zones`` (corner -> [d, by_length, per_mm], d
        halved in place where no path stays within it, until one does or the zone is
        negligible): corner -> :class:`~scaractl.geometry.PolyCurve`."""
        moves = self.program.moves
        curves = {}
        todo = [k for k, (d, _, per_mm) in zones.items() if d >= NEGLIGIBLE_ZONE * per_mm]
        while todo:
            retry = []
            for cartesian in (True, False):
                group = [k for k in todo if pieces[k].cartesian == cartesian]
                if not group:
                    continue
                ends = self.corner_ends_of(pieces, group, zones)          # (corners, 7, D)
                limits = np.array([(moves[pieces[k].move].accel, moves[pieces[k].move].jerk)
                                   if cartesian else (1.0, 1.0) for k in group])
                coeffs, ok = corner_paths(*ends.transpose(1, 0, 2), [zones[k][0] for k in group],
                                          limits[:, 0], limits[:, 1])
                found = np.flatnonzero(ok)
                batch = PolyCurves(coeffs[found]) if found.size else None
                for n, row in enumerate(found.tolist()):
                    if batch.valid[n]:
                        curves[group[row]] = batch.curve(n)
                retry += [k for k in group if k not in curves]
            todo = []
            for k in sorted(retry):
                zone = zones[k]
                zone[0], zone[1] = zone[0] / 2, False
                if zone[0] >= NEGLIGIBLE_ZONE * zone[2]:
                    todo.append(k)
        return curves

    def corner_ends_of(self, pieces: list[PathPiece], group: list[int], zones: dict) -> np.ndarray:
        """:meth:`corner_ends` of the corners ``group`` (corners after pieces ``k``, zones
        ``zones[k][0]``): (corners, 7, D). Between two lines, all at once (the same
        arithmetic as :func:`_state`'s, on arrays)."""
        ends = np.empty((len(group), 7, 3 if pieces[group[0]].cartesian else 4))
        straight = []
        for n, k in enumerate(group):
            if isinstance(pieces[k].curve, Line) and isinstance(pieces[k + 1].curve, Line):
                straight.append(n)
            else:                       # arcs, splines, corner paths: one at a time
                ends[n] = self.corner_ends(pieces[k], pieces[k + 1], zones[k][0])
        if straight:
            a = [pieces[group[n]].curve for n in straight]
            b = [pieces[group[n] + 1].curve for n in straight]
            d = np.array([zones[group[n]][0] for n in straight])[:, None]
            length = np.array([c.length for c in a])[:, None]
            start_a, dir_a = np.array([c.start for c in a]), np.array([c.direction for c in a])
            start_b, dir_b = np.array([c.start for c in b]), np.array([c.direction for c in b])
            zero = np.zeros_like(start_a)
            ends[straight] = np.stack([start_a + (length - d) * dir_a, dir_a, zero,
                                       start_b + d * dir_b, dir_b, zero,
                                       start_a + length * dir_a], axis=1)
        return ends

    @staticmethod
    def corner_ends(a: PathPiece, b: PathPiece, d: float) -> list[np.ndarray]:
        """Where the corner path between pieces a and b starts and ends, ``d`` (of path)
        either side of their corner: point, unit tangent and curvature vector on a, the same
        on b, and the corner itself."""
        return [*_state(a.curve, a.length - d), *_state(b.curve, d), _state(a.curve, a.length)[0]]

    def add_jump(self, index: int, move: Move, q: np.ndarray, pieces: list[PathPiece]) -> np.ndarray:
        """A JUMP as a controller runs it (:func:`~scaractl.motion.timed.jump`): j3 lifts
        towards LIMZ, the traverse (j1, j2, j4, as a MOVJ) starts once the tool has passed
        ARCH a mm below LIMZ and ends before it comes down past b mm below LIMZ, j3 coming
        down as soon as the traverse allows; one timed piece."""
        robot, tool = self.robot, move.tool
        hand = hand_of(q)
        target = self.joints_of(move.target, move.hand or hand, q[0], move)
        top = move.limz
        (a, _), (b, _) = _arches(move, float(forward(robot, q, tool)[2]),
                                 float(forward(robot, target, tool)[2]))
        j3_top = top - tool[2] - robot.z_offset
        if max(map(abs, (target - q).tolist())) <= 1e-12 and abs(j3_top - q[2]) <= 1e-12:
            return target
        motion = jump(robot, q, target, j3_top, j3_top - a, j3_top - b, move.joint_speed,
                      move.profile)
        pieces.append(PathPiece(TIMED, index, q0=q, dq=target - q, hand=hand, tool=tool,
                                jump="arch", timed=motion, window=(0.0, motion.duration)))
        return target

    def add_jump3(self, index: int, move: Move, q: np.ndarray, pieces: list[PathPiece]) -> np.ndarray:
        """A JUMP3: the JUMP's lift, traverse and descent as straight lines of the TCP (a
        MOVL each, the tool yaw turning on the traverse), their corners rounded by Cartesian
        corner paths ARCH mm long on the lift and the descent."""
        robot, tool = self.robot, move.tool
        hand = hand_of(q)
        here = forward(robot, q, tool)
        p = move.target
        there = forward(robot, np.asarray(p.values), tool) if p.is_joint else np.asarray(p.values)
        if not p.is_joint:
            self.joints_of(p, hand, q[0], move)       # out of reach: named at the target
        top = move.limz
        arches = _arches(move, float(here[2]), float(there[2]))
        up, down = np.append(here[:3], here[3]), np.append(there[:3], there[3])
        up[2] = down[2] = top
        parts = (("lift", here, up, here[3], here[3], arches[0]),
                 ("traverse", up, down, here[3], there[3], arches[1]),
                 ("descent", down, there, there[3], there[3], None))
        if math.dist(up[:3], down[:3]) < 1e-9 and abs(there[3] - here[3]) > 1e-9:
            raise _error(move, "JUMP3 does not move the tool at LIMZ, only turns it",
                         "turn the tool in place with JUMP or MOVJ", code="turn-only")
        s, joined, j1 = 0.0, False, q[0]
        for part, a, b, phi0, phi1, arch in parts:
            if math.dist(a[:3], b[:3]) < 1e-9:
                continue
            piece = PathPiece(LINE, index, Line(a[:3], b[:3]), phi0, phi1, s_offset=s,
                              hand=hand, j1_start=j1, tool=tool, jump=part, arch=arch,
                              joined=joined)
            q = self.check_piece(piece, move)
            j1 = q[0]
            pieces.append(piece)
            s, joined = s + piece.length, True
        return q

    def joint_length_per_mm(self, piece: PathPiece) -> float:
        """A joint move's length in scaled joint space per mm of its TCP chord (0 if the TCP
        stays where it is: then no zone)."""
        ends = forward(self.robot, np.stack([piece.q0, piece.q0 + piece.dq]), piece.tool)
        chord = float(np.linalg.norm(ends[1, :3] - ends[0, :3]))
        return piece.length / chord if chord > 1e-9 else 0.0

    def trimmed(self, p: PathPiece, head: float, tail: float) -> PathPiece:
        """Piece ``p`` without its first ``head`` and last ``tail`` of path (None curve if
        nothing is left)."""
        rest = p.length - head - tail
        curve = p.curve.trimmed(head, tail) if rest > 1e-9 else None
        if not p.cartesian:
            return replace(p, curve=curve, q0=p.q0 + p.dq * (head / p.length),
                           dq=p.dq * (max(rest, 0.0) / p.length), s_offset=p.s_offset + head)
        slope = (p.phi1 - p.phi0) / p.length
        return replace(p, curve=curve, phi0=p.phi0 + slope * head, phi1=p.phi1 - slope * tail,
                       s_offset=p.s_offset + head)

    @staticmethod
    def corner_parts(p: PathPiece, curves: list[PolyCurve], edges: list[float]) -> list[PathPiece]:
        """Corner path ``p`` cut at ``edges`` [mm along it, from 0 to its length] into
        ``curves`` (:func:`~scaractl.geometry.polycurves.split`), the yaw's polynomial shifted
        to each part's start."""
        out = []
        for curve, a in zip(curves, edges):
            c = tuple(shift(np.asarray(p.phi_coeffs, dtype=float), a).tolist())
            out.append(replace(p, curve=curve, phi_coeffs=c, s_offset=p.s_offset + a,
                               phi0=c[0], phi1=float(np.polynomial.polynomial.polyval(
                                   curve.length, c)), smoothed=0.0))
        return out

    def corner_piece(self, a: PathPiece, b: PathPiece, curve, d: float, offset: float,
                     trimmed_a: PathPiece) -> PathPiece:
        """The corner path between the (untrimmed) pieces a and b as a piece (checked by
        :meth:`check_corners`)."""
        if not a.cartesian:
            return PathPiece(JOINT_CORNER, a.move, curve, s_offset=offset, hand=a.hand,
                             corner=True, tool=a.tool, jump=a.jump, joined=a.move == b.move)
        slope = (a.phi1 - a.phi0) / a.length
        nslope = (b.phi1 - b.phi0) / b.length
        phi_start, phi_end = trimmed_a.phi1, b.phi0 + nslope * d
        return PathPiece(SPLINE, a.move, curve, phi_start, phi_end, s_offset=offset,
                         hand=a.hand, tool=a.tool, jump=a.jump, joined=a.move == b.move,
                         phi_coeffs=corner_yaw(phi_start, slope, phi_end, nslope, curve.length),
                         corner=True)

    def check_corners(self, corners: list[PathPiece]) -> None:
        """Reach and joint limits along the corner paths, all at once (:meth:`joints_along`).
        A corner that fails is checked again on its own, for the error :meth:`check_piece`
        gives."""
        moves, robot = self.program.moves, self.robot
        if not corners:
            return
        for k in np.flatnonzero(self.joints_along(corners)[2]).tolist():
            p = corners[k]
            if p.cartesian:
                self.check_piece(p, moves[p.move])
            else:
                grid = np.linspace(0.0, p.curve.length, JOINT_CHECK_POINTS)
                joints = p.curve.point(grid) * robot.joint_scale
                self.check_limits(joints, forward(robot, joints, p.tool), moves[p.move])

    def joints_along(self, pieces: list[PathPiece]):
        """The joints at the check points of many pieces at once (Cartesian pieces every
        CHECK_SPACING mm, as :meth:`check_piece` places them; joint-space corner paths at
        JOINT_CHECK_POINTS): joints (N, 4) (NaN out of reach), each piece's first row and
        the end (``bounds``), and which pieces need a look of their own: a point out of
        reach or beyond a joint limit, or j1 turning by more than 180 deg between two points
        (:func:`~scaractl.kinematics.scara.inverse` unwraps it there), and every Cartesian
        piece with a tool (whose joints are the flange's: :meth:`check_piece` solves them)."""
        robot = self.robot
        cartesian = np.array([p.cartesian for p in pieces], dtype=bool)
        line = np.array([isinstance(p.curve, Line) for p in pieces], dtype=bool) & cartesian
        length = np.array([p.length for p in pieces], dtype=float)
        counts = np.where(cartesian, np.maximum(16, np.ceil(length / CHECK_SPACING) + 1),
                          JOINT_CHECK_POINTS).astype(np.int64)        # as _check_points
        bounds = np.concatenate([[0], np.cumsum(counts)])
        owner = np.repeat(np.arange(len(pieces)), counts)
        s = (np.arange(bounds[-1]) - bounds[owner]) * (length / (counts - 1))[owner]
        last = bounds[1:] - 1
        s[last] = np.minimum(s[last], length)
        xyz = np.empty((3, len(s)))
        q = np.empty((len(s), 4))
        rows = np.flatnonzero(line[owner])
        if rows.size:
            start = np.array([p.curve.start if line[k] else np.zeros(3) for k, p in enumerate(pieces)])
            direction = np.array([p.curve.direction if line[k] else np.zeros(3)
                                  for k, p in enumerate(pieces)])
            xyz[:, rows] = (start[owner[rows]] + s[rows, None] * direction[owner[rows]]).T
        polys = [p.curve.batch for p in pieces if isinstance(p.curve, PolyCurve)]
        for batch in {id(b): b for b in polys}.values():
            mine = np.flatnonzero(np.repeat([isinstance(p.curve, PolyCurve) and p.curve.batch is batch
                                             for p in pieces], counts))
            index = np.array([p.curve.k if isinstance(p.curve, PolyCurve) else 0
                              for p in pieces])[owner[mine]]
            point = batch.frame(index, s[mine])[0]
            if batch.coeffs.shape[2] == 4:               # joint space: the joints, scaled
                q[mine] = point.T * robot.joint_scale
            else:
                xyz[:, mine] = point
        for k, p in enumerate(pieces):                   # arcs and splines: their own
            if p.cartesian and not line[k] and not isinstance(p.curve, PolyCurve):
                xyz[:, bounds[k]:bounds[k + 1]] = p.curve.point(s[bounds[k]:bounds[k + 1]]).T
        rows = np.flatnonzero(cartesian[owner])
        if rows.size:
            xyz, s_c, own = xyz[:, rows], s[rows], owner[rows]
            phi0 = np.array([p.phi0 for p in pieces])
            slope = np.array([p.phi1 - p.phi0 for p in pieces])      # as PathPiece.phi
            phi = phi0[own] + slope[own] * s_c / length[own]
            curved = np.flatnonzero(np.array([p.phi_coeffs is not None for p in pieces])[own])
            if curved.size:
                yaw = np.array([p.phi_coeffs or (0.0,) * 6 for p in pieces])
                phi[curved] = horner(yaw[own[curved]], s_c[curved])
            hand = np.array([HAND_SIGN[p.hand] for p in pieces])[own]
            ik = planar_inverse(robot, xyz[0], xyz[1], hand)
            ref = np.array([p.j1_start for p in pieces])
            first = np.flatnonzero(np.diff(own, prepend=-1))         # each piece's first row
            shift = np.repeat(360.0 * np.round((ref[own[first]] - ik.j1[first]) / 360.0),
                              np.diff(np.append(first, len(own))))
            j1 = ik.j1 + shift
            q[rows] = np.column_stack([j1, ik.j2, xyz[2] - robot.z_offset, phi - j1 - ik.j2])
            q[rows[reach_error(robot, xyz.T) > 1e-9]] = np.nan
        with np.errstate(invalid="ignore"):
            wrong = ~((q >= robot.lower - 1e-9) & (q <= robot.upper + 1e-9)).all(axis=1)
            wrong[1:] |= (np.abs(np.diff(q[:, 0])) > 180.0) & (owner[1:] == owner[:-1])
        bad = np.logical_or.reduceat(wrong, bounds[:-1]) if len(pieces) else np.zeros(0, bool)
        bad |= cartesian & np.array([has_tool(p.tool) for p in pieces], dtype=bool)
        for k, p in enumerate(pieces):      # an arc's lowest and highest points (j3's extremes)
            if p.kind == ARC and not bad[k]:       # lie between the check points
                s = p.curve.extremes(np.array([0.0, 0.0, 1.0]))
                j3 = p.curve.point(s)[:, 2] - robot.z_offset
                bad[k] = bool(((j3 < robot.lower[2] - 1e-9) | (j3 > robot.upper[2] + 1e-9)).any())
        return q, bounds, bad

    def note(self, move: Move, code: str, message: str) -> None:
        """A change the planner made to honour the limits (one of :data:`NOTE_CODES`)."""
        self.notes.append(Diagnostic(in_context(move, message), move.span, severity="note",
                                     code=code))

    def section(self, p: PathPiece) -> SpeedSection:
        move = self.program.moves[p.move]
        if move.kind == "WAIT":
            return SpeedSection(0.0, 1.0, Limits(1.0, 1.0, 1.0), move.profile, dwell=move.duration)
        r = self.robot
        if p.kind == TIMED:         # its position is its time: the plan only places it
            return SpeedSection(p.duration, 1.0, Limits(1.0, 1.0, 1.0), move.profile,
                                dwell=p.duration, timed=True, flying=p.flying)
        if p.kind == JOINT:
            # a line in scaled joint space: each joint moves dq_i / L per unit of path, so the
            # slowest joint sets the speed, acceleration and jerk
            v = a = j = math.inf
            for d, speed, accel, jerk in zip(p.dq.tolist(), r.joint_speed, r.joint_accel,
                                             r.joint_jerk):
                rate = abs(d) / p.length
                if rate > 1e-12:
                    v, a, j = min(v, speed / rate), min(a, accel / rate), min(j, jerk / rate)
            return SpeedSection(p.length, move.joint_speed * v, Limits(a, a, j, r.k1, r.k2, r.zone_jerk),
                                move.profile, speed_cap=v)
        if p.kind == JOINT_CORNER:
            rates = joint_path_rates(r, p)
            self.rates[id(p)] = rates.ends()
            lim = piece_limits(r, rates, math.inf, math.inf, math.inf, math.inf, search=False)
            return SpeedSection(p.length, move.joint_speed * lim.speed,
                                Limits(lim.accel, lim.decel, lim.jerk, r.k1, r.k2, r.zone_jerk),
                                move.profile, speed_cap=lim.speed)
        lim = self.limits[id(p)]
        speed = self.speed_cap(p)
        lowered = self.lowered_speed(p)
        if lowered is not None:
            self.lowered(move, *lowered)
        limits = Limits(lim.accel, lim.decel, min(lim.jerk, move.jerk),
                        zone_factor(self.robot.k1, move.accel, lim.accel),
                        zone_factor(self.robot.k2, move.decel, lim.decel), self.robot.zone_jerk)
        return SpeedSection(p.length, move.feed, limits, move.profile, move.feed_is_modal, speed,
                            limit=lim.reason)

    def cartesian_limits(self, pieces: list[PathPiece], batch: RatesBatch) -> dict[int, PieceLimits]:
        """The speed caps and tangential limits of a run of Cartesian pieces whose rates are
        ``batch``, in one pass (:func:`~scaractl.motion.limits.pieces_limits`), by ``id`` of the
        piece. A piece through the stretched or folded arm, or so close that the joints allow
        next to no speed, is an error (the first in the run)."""
        moves = self.program.moves
        singular = batch.singular()
        if singular is not None:
            p = pieces[singular[0]]
            raise self.singular_error(p, moves[p.move], singular[1], "there the joints cannot "
                                      "follow a Cartesian path at any speed")
        mv = [moves[p.move] for p in pieces]
        limits = pieces_limits(
            self.robot, batch, [m.accel for m in mv],
            [m.decel for m in mv], [_jerk(m) for m in mv],
            [min(self.top_feed(m), self.part(p)[0])
             for p, m in zip(pieces, mv)],
            [not p.corner and id(p) not in self.part_caps for p in pieces],
            [p.transition for p in pieces],
            [p.length + p.smoothed for p in pieces])
        for p, m, lim in zip(pieces, mv, limits):
            if not lim.speed >= SPEED.smallest:
                raise self.singular_error(p, m, lim.at, f"there the {lim.reason} limit allows "
                                          f"at most {lim.speed:.3g} mm/s")
        return dict(zip(map(id, pieces), limits))

    def singular_error(self, p: PathPiece, move: Move, s: float, why: str) -> ProgramError:
        """A path that passes (next to) the stretched or folded arm, where joint speeds grow
        without bound: an error at ``s`` [mm] along piece ``p``."""
        point = p.curve.point(np.array([s]))[0]
        hint = (f"get there with MOVJ instead (or keep the path off r = {self.robot.reach[0]:g}"
                f" and {self.robot.reach[1]:g} mm)" if move.kind in ("MOVL", "MOVC", "SPLINE")
                and not p.corner else
                "ZONE=0 on this move: an exact stop at the corner, no corner path" if p.corner
                else None)
        return _error(move, f"{move.kind} passes the stretched or folded arm at {_fmt(point)} "
                      f"(r = {math.hypot(point[0], point[1]):.6g} mm): {why}", hint,
                      code="singular")

    def transition_limited(self, p: PathPiece) -> bool:
        """Whether ``p`` is a transition at a tangent junction whose own jerk keeps it below
        its feed (noted as the junction's cap, :meth:`transition_capped`, not as a lowered
        speed: where the acceleration limits it, its arc does too)."""
        if not p.transition:
            return False
        lim = self.limits[id(p)]
        return "jerk" in lim.reason and lim.speed < self.top_feed(self.program.moves[p.move]) * (
            1 - 1e-9)

    def transition_capped(self, p: PathPiece) -> Diagnostic:
        """The note of a transition at a tangent junction that cannot pass at the feed, and
        what would let it: its speed grows as the cube root of its length where a jerk limits
        it, and its length as the square root of TOLERANCE."""
        moves = self.program.moves
        lim = self.limits[id(p)]
        move, (after, short) = moves[p.move], self.smooth_of[id(p)]
        feed = self.top_feed(move)
        message = (f"junction speed capped at {lim.speed:.3f} mm/s where line {move.line} meets "
                   f"line {moves[after].line}: {lim.reason} on its transition (TOLERANCE "
                   f"{move.tolerance:g} mm)")
        if short:
            message += "; the moves beside it are too short for a longer one"
        else:
            message += "; " + _what_keeps(feed / lim.speed, move.tolerance, p.length / 2)
        self.note(move, "junction-capped", message)
        return self.notes[-1]

    def part(self, p: PathPiece) -> tuple[float, bool]:
        """``p``'s cap [mm/s] as a part of a speed ladder and whether it is a rung below the
        piece's top: (inf, False) for a piece that is no part."""
        return self.part_caps.get(id(p), (math.inf, False))

    def speed_cap(self, p: PathPiece) -> float:
        """The speed cap [mm/s] of Cartesian piece ``p``: its limits', or its part's of a
        speed ladder where that is lower."""
        return min(self.limits[id(p)].speed, self.part(p)[0])

    def lowered_speed(self, p: PathPiece) -> tuple[float, str] | None:
        """The speed [mm/s] below its move's feed that the geometry holds Cartesian piece ``p``
        to, and what holds it; None where nothing does, or where another note says so (a
        transition capped by its own jerk, :meth:`transition_limited`, or a line's transition
        into an arc, held by the arc's curvature) or ``p`` is a rung of a speed ladder."""
        move, lim = self.program.moves[p.move], self.limits[id(p)]
        speed, rung = self.speed_cap(p), self.part(p)[1]
        if (speed >= move.feed * (1 - 1e-9) or rung or self.transition_limited(p)
                or (p.transition and move.kind == "MOVL")):
            return None
        return speed, lim.reason

    def lowered(self, move: Move, speed: float, reason: str) -> None:
        """Note the lowest speed a move's geometry allows, once per move."""
        old = self.caps_of.get(move.line)
        if old is None or speed < old[0]:
            self.caps_of[move.line] = speed, reason, move

    def passes(self, a: PathPiece | None, b: PathPiece | None) -> bool:
        """:func:`_passes`, once per junction (:meth:`slow_ends` and :meth:`caps` ask both)."""
        key = a, b
        known = self.passing.get(key)
        if known is None:
            known = self.passing[key] = _passes(a, b)
        return known

    def caps(self, pieces, sections, first: int = 1) -> np.ndarray:
        """Junction speeds: 0 at corners and where the tool's yaw rate would jump; at tangent
        junctions the sections' cruise speeds, and where the curvature steps (a line into an
        arc) what keeps the sampled jerk of the TCP and the joints within their limits.
        (Those before junction ``first`` are left 0.)"""
        caps = np.zeros(len(pieces) + 1)
        moves = self.program.moves
        for k in range(max(first, 1), len(pieces)):
            a, b = pieces[k - 1], pieces[k]
            if not self.passes(a, b):
                continue
            cap = min(sections[k - 1].cruise(), sections[k].cruise())
            if not a.cartesian:         # joint moves meet tangent in joint space (a corner path)
                caps[k] = cap
                continue
            move = moves[b.move]
            if a.corner or b.corner:     # a corner path meets its neighbours G2: no step
                caps[k] = cap
                if self.transition_limited(b):
                    self.capped.append((k, self.transition_capped(b)))
                continue
            step, reason = junction_cap(self.robot, self.rates[id(a)], self.rates[id(b)],
                                        move.cycle, min(move.jerk, moves[a.move].jerk))
            if step < cap:
                message = (f"junction speed capped at {step:.3f} mm/s where line "
                           f"{moves[a.move].line} meets line {move.line}: {reason}")
                if isinstance(a.curve, (Line, Arc)) and isinstance(b.curve, (Line, Arc)):
                    message += "; " + _what_keeps_step(self.rates[id(a)], self.rates[id(b)], cap,
                                                       min(move.jerk, moves[a.move].jerk))
                cap = step
                self.note(move, "junction-capped", message)
                self.capped.append((k, self.notes[-1]))
            caps[k] = cap
        return caps


def _passes(a: PathPiece | None, b: PathPiece | None) -> bool:
    """Whether the motion may pass the junction of ``a`` and ``b`` without stopping: both
    paths or both joint moves, tangent, and (paths) the tool's yaw rate without a step
    (docs/motion.md). A joint move that meets a Cartesian one, a WAIT, or no piece: a stop."""
    if a is None or b is None or a.cartesian != b.cartesian or a.curve is None or b.curve is None:
        return False
    if _angle(_end_tangent(a), _start_tangent(b)) > TANGENT_TOLERANCE:
        return False
    return not a.cartesian or abs(a.phi_rate(a.length) - b.phi_rate(0.0)) <= 1e-9


def _jerk(move: Move) -> float:
    """The TCP jerk limit a move's path limits take [mm/s^3]: its JERK, none for the
    trapezoid (whose acceleration steps by design; its joints' jerk goes free with it)."""
    return math.inf if move.profile == "trapezoid" else move.jerk


def _check_points(piece: PathPiece) -> int:
    """How many points :meth:`_Builder.check_piece` checks along a Cartesian piece."""
    return max(16, int(math.ceil(piece.length / CHECK_SPACING)) + 1)


def _end_joints(robot: Robot, piece: PathPiece, s: float) -> np.ndarray | None:
    """The joints at path length ``s`` of a Cartesian piece without a tool (its end), with j1
    nearest its ``j1_start`` (None out of reach)."""
    curve = piece.curve
    if isinstance(curve, Line):
        x, y, z = (a + s * d for a, d in zip(curve.start.tolist(), curve.direction.tolist()))
    else:
        x, y, z = curve.point(np.array([s]))[0].tolist()
    phi = piece.phi0 + (piece.phi1 - piece.phi0) * s / piece.length
    return inverse_point(robot, x, y, z, phi, piece.hand, piece.j1_start)


def _state(curve, s: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Point, unit tangent and curvature vector of ``curve`` at path length ``s``."""
    if isinstance(curve, Line):
        return curve.start + s * curve.direction, curve.direction, np.zeros_like(curve.start)
    at = np.array([s])
    return curve.point(at)[0], curve.tangent(at)[0], curve.curvature_vector(at)[0]


def _arches(move: Move, start_z: float, end_z: float) -> list[tuple[float, bool]]:
    """A JUMP's two arches (ARCH a on its lift, b on its descent [mm]; whether given) after
    the checks of its LIMZ against the z where it starts and ends (``start_z``, ``end_z``
    [mm]) and of its ARCH against its lift and descent."""
    top, kind = move.limz, move.kind
    for what, z in (("start", start_z), ("target", end_z)):
        if top < z - 1e-9:
            raise _error(move, f"{kind}'s LIMZ {top:g} mm is below its {what}'s z = {z:.3f} "
                         "mm", f"LIMZ {math.ceil(max(start_z, end_z) * 1000 - 1e-6) / 1000:g} "
                         f"or more on this {kind}: LIMZ is the height it lifts the tool to, at "
                         "least the z of where it starts and of its target", code="limz-low")
    arches = []
    rooms = (max(top - start_z, 0.0), max(top - end_z, 0.0))
    for given, room, part in zip(move.arch, rooms, ("lift", "descent")):
        if given is not None and given > room + 1e-9:
            fit = [min(a if a is not None else DEFAULT_ARCH, math.floor(r * 1000 + 1e-6) / 1000)
                   for a, r in zip(move.arch, rooms)]
            raise _error(move, f"ARCH {given:g} mm is longer than the {kind}'s {part} "
                         f"({room:.3f} mm, from z = {top - room:.3f} to LIMZ {top:g} mm)",
                         f"ARCH {fit[0]:g}, {fit[1]:g} on this {kind}: ARCH a, b are heights "
                         "below LIMZ, at most the lift and the descent", code="arch-long")
        arches.append((min(given, room), True) if given is not None
                      else (min(DEFAULT_ARCH, room), False))
    return arches


def _alone(robot: Robot, piece: PathPiece, move: Move) -> TimedMotion:
    """A MOVJ's or a JUMP's piece as the timed motion it is from rest to rest."""
    if piece.timed is not None:
        return piece.timed
    motion = stroke(robot, piece.dq, move.joint_speed, move.profile)
    return TimedMotion(piece.q0, (motion,), motion.duration)


def _after(robot: Robot, motion: TimedMotion, leave: float, b: PathPiece,
           move: Move) -> TimedMotion | None:
    """The motion of the joint move of piece ``b`` started at time ``leave`` [s] of
    ``motion`` (the move before it), or None where that cannot be (see
    :meth:`_Builder.time_blend`)."""
    if leave >= motion.duration * (1 - 1e-9):
        return None
    q, v, acc = (x[:, 0] for x in motion.joints(np.array([leave]), 3))
    if move.kind == "MOVJ":
        return transition(robot, q, v, acc, b.q0 + b.dq, move.joint_speed,
                          move.profile != "trapezoid")
    jump = b.timed                          # a JUMP: its lift under the end of the MOVJ
    tail = [s.at(s.start - leave) for s in motion.strokes if s.end > leave]
    lifting = any(s.dq[2] != 0.0 and np.abs(s.coeffs[:, 1:]).max(initial=0.0) > 0.0
                  for s in tail)
    if lifting or motion.duration - leave > jump.traverse[0]:
        return None                         # j3 still moving, or the traverse would overlap
    base = motion.q0 + sum((s.dq * s.final for s in motion.strokes if s.end <= leave),
                           np.zeros(4))
    return replace(jump, q0=base, strokes=tuple(tail) + jump.strokes)


def _joint_move(piece: PathPiece, moves) -> bool:
    """Whether ``piece`` is a MOVJ's (a line in joint space, or that line blended in time) or
    a JUMP's."""
    return (moves[piece.move].kind == "JUMP" and piece.kind == TIMED) or _movj(piece, moves)


def _still_tcp(builder: "_Builder", piece: PathPiece, moves) -> bool:
    """Whether ``piece`` is a MOVJ's line in joint space whose TCP stays where it is (it only
    turns the tool): no time blend from it, an exact stop."""
    return (moves[piece.move].kind == "MOVJ" and piece.kind == JOINT and piece.curve is not None
            and builder.joint_length_per_mm(piece) == 0.0)


def _movj(piece: PathPiece, moves) -> bool:
    """Whether ``piece`` is a MOVJ's (a line in joint space, or that line blended in time)."""
    return moves[piece.move].kind == "MOVJ" and (piece.kind == JOINT and piece.curve is not None
                                                 or piece.kind == TIMED)


def _room(a: PathPiece, b: PathPiece, head: float, want: float, arch: bool):
    """How much of its neighbours a corner path between pieces a and b may take (``want`` at
    most; ``head``: what the corner before a took of it) and what limits it. A ZONE takes
    at most half of each move; an ARCH all of the lift or the descent, half of the traverse
    (the other half is its other corner's), what the corner before left of a."""
    room_a = a.length - head if arch else min(a.length / 2, a.length - head)
    room_b = b.length if arch and b.jump == "descent" else b.length / 2
    why = ("what is left of the JUMP's lift or traverse" if arch and room_a <= room_b
           else "half of the traverse" if arch else "half of the shorter move beside it")
    return min(want, room_a, room_b), why


def _jump_offsets(pieces: list[PathPiece]) -> list[PathPiece]:
    """The parts of each JUMP (and their corner paths) with ``s_offset`` counted along the
    path actually run, so the move's progress rises steadily through its arch."""
    out = list(pieces)
    for k in range(1, len(out)):
        p, before = out[k], out[k - 1]
        if p.joined and before.move == p.move and before.curve is not None:
            out[k] = replace(p, s_offset=before.s_offset + before.length)
    return out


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


def _what_keeps(ratio: float, tolerance: float, d: float) -> str:
    """What keeps the feed at a tangent junction whose jerk-limited transition of half-length
    ``d`` [mm] (at ``tolerance`` [mm]) allows 1 / ``ratio`` of it: the transition ratio^3
    times as long, so TOLERANCE ratio^6 times as large, or a ZONE of that length."""
    longer = d * ratio ** 3
    wanted = tolerance * ratio ** 6
    if 0.0 < wanted <= 1.0:
        return f"TOLERANCE {wanted:.2g} mm or ZONE {longer:.2g} mm would keep the feed"
    return f"ZONE {longer:.2g} mm would keep the feed"


def _what_keeps_step(before: PathRates, after: PathRates, feed: float, jerk: float) -> str:
    """What would keep ``feed`` [mm/s] at a tangent junction whose curvature steps (the
    pieces' rates ``before`` and ``after`` it) and has no transition: one whose largest
    curvature rate, TRANSITION_RATE dk / d, keeps the TCP's jerk within F_JERK_PASS of
    ``jerk`` [mm/s^3] at the feed, of half-length d = TRANSITION_RATE dk v^3 / (F_JERK_PASS J),
    within TOLERANCE dk (d / TRANSITION_REACH)^2 of the path."""
    step = float(np.linalg.norm(before.r2[:, -1] - after.r2[:, 0]))
    d = TRANSITION_RATE * step * feed ** 3 / (F_JERK_PASS * jerk)
    wanted = step * (d / TRANSITION_REACH) ** 2
    if 0.0 < wanted <= 1.0:
        return f"TOLERANCE {wanted:.2g} mm or ZONE {d:.2g} mm would keep the feed"
    return f"ZONE {d:.2g} mm would keep the feed"
