"""Moves -> path pieces + junction caps + speed plan: everything the stream samples.

Each speed section of the plan moves one path piece: a line, an arc (a MOVC, or a ZONE
blend), a spline, a joint-space move (MOVJ, progress 0..1) or a standstill (WAIT).
Reachability and joint limits are checked here on every piece, before any sampling.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np

from scaractl.errors import Diagnostic, PlanningError, ProgramError, Span
from scaractl.geometry import Arc, GeometryError, Line, Spline, corner_path
from scaractl.geometry.blend import corner_yaw
from scaractl.kinematics.robot import JOINT_UNITS, JOINTS, Robot, default_robot
from scaractl.kinematics.scara import forward, hand_of, inverse
from scaractl.lang.moves import Move, Pose, Program
from scaractl.lang.units import SPEED
from scaractl.path_limits import (PathRates, PieceLimits, RatesBatch, batches, joint_path_rates,
                                  junction_cap, piece_limits, pieces_limits, pieces_rates)
from scaractl.planning.plan import Plan, TimedFeed, plan_motion
from scaractl.planning.section import Limits, SpeedSection

#: Tangent directions closer than this pass a junction without stopping [rad] (0.1 deg).
TANGENT_TOLERANCE = math.radians(0.1)
#: Corners that turn by more than this are exact stops, whatever the ZONE [rad].
TURN_BACK = math.radians(179.0)
#: A zone shrunk below this is no zone: the corner is an exact stop [mm].
NEGLIGIBLE_ZONE = 1e-3
#: What the notes of a trajectory say (``Diagnostic.code``): a zone shrunk to fit, a corner made
#: an exact stop, a move slowed below its feed by a limit, a junction passed slower.
NOTE_CODES = ("zone-reduced", "exact-stop", "speed-lowered", "junction-capped")
#: Spacing of the reachability check along Cartesian pieces [mm].
CHECK_SPACING = 0.5
#: The check runs in batches of this many points and stops at the first that fails, so a path
#: that leaves the workspace costs what its part inside does, whatever its length.
CHECK_BATCH = 1 << 15

LINE, ARC, SPLINE, JOINT, JOINT_CORNER = 0, 1, 2, 3, 4
#: Kinds of piece that move the joints along a joint-space path (MOVJ, its corner paths, WAIT).
JOINT_KINDS = (JOINT, JOINT_CORNER)


@dataclass(frozen=True, eq=False)
class PathPiece:
    """The geometry of one speed section.

    Cartesian pieces: ``curve`` and the tool yaw ``phi0`` -> ``phi1`` [deg], linear in s, or on
    a corner path the quintic ``phi_coeffs`` in s (ascending) that meets its neighbours' yaw
    rates with no step in the rate or its derivative.
    Joint pieces (MOVJ): ``curve`` is the line from ``q0`` to ``q0 + dq`` in scaled joint space
    (each joint over its speed limit, :meth:`Robot.joint_scale`), so the path length s is in
    seconds at full joint speed; a MOVJ corner path (JOINT_CORNER) is a curve there. WAIT:
    ``q0``, ``dq`` = 0 and no curve.
    ``move``: index of the program's move; ``s_offset``: where along that move it starts.
    """

    kind: int
    move: int
    curve: Line | Arc | Spline | None = None
    phi0: float = 0.0
    phi1: float = 0.0
    q0: np.ndarray | None = None
    dq: np.ndarray | None = None
    s_offset: float = 0.0
    hand: str = "lefty"
    j1_start: float = 0.0
    phi_coeffs: tuple[float, ...] | None = None
    corner: bool = False      # a corner path (ZONE), passed through, never started from rest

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

    @property
    def duration(self) -> float:
        return self.plan.duration

    @property
    def profile(self) -> str:
        """The profile of the moves ("quintic"; "quintic+trapezoid" when a program mixes them)."""
        return "+".join(sorted({m.profile for m in self.program.moves})) or "quintic"


def in_context(move: Move, message: str) -> str:
    """``message`` with the loops and calls that made ``move``, if any
    ("..., in FOR i = 3 (line 4), CALL pick(2) (line 9)")."""
    return f"{message}, in {', '.join(move.context)}" if move.context else message


def _error(move: Move, message: str, hint: str | None = None, span: Span | None = None):
    return ProgramError([Diagnostic(in_context(move, message), span or move.span, hint)])


def leaves_reach(robot: Robot, move: Move, point) -> str:
    """The message for a path that leaves the workspace at ``point`` (x, y, z [mm], ...)."""
    inner, outer = robot.reach
    return (f"{move.kind} leaves the arm's reach at {_fmt(point[:3])}: r = "
            f"{math.hypot(point[0], point[1]):.3f} mm, the arm reaches {inner:g}..{outer:g} mm")


def _fmt(values) -> str:
    """``(300.000, 0.000, 50.000)``; magnitudes beyond any arm in ``%g`` form."""
    return "(" + ", ".join(f"{v:.3f}" if abs(v) < 1e7 else f"{v:.6g}" for v in values) + ")"


class _Builder:
    def __init__(self, program: Program, robot: Robot) -> None:
        self.program, self.robot = program, robot
        self.notes: list[Diagnostic] = []     # reduced zones, forced stops, lowered speeds
        self.rates: dict[int, PathRates] = {}  # id(piece) -> its derivatives at its two ends
        self.caps_of: dict[int, tuple] = {}   # line -> (lowest speed cap, reason, move)
        self.limits: dict[int, PieceLimits] = {}  # id(Cartesian piece) -> its caps and limits

    def joints_of(self, pose: Pose, hand: str, j1_ref: float, move: Move | None) -> np.ndarray:
        if pose.is_joint:
            q = np.asarray(pose.values, dtype=float)
        else:
            q, ok = inverse(self.robot, np.array([pose.values]), hand, j1_ref)
            if not ok[0]:
                inner, outer = self.robot.reach
                r = math.hypot(*pose.values[:2])
                message = (f"point {_fmt(pose.values[:3])} is out of reach: r = {r:.3f} mm, "
                           f"the arm reaches {inner:g}..{outer:g} mm")
                raise ProgramError([Diagnostic(in_context(move, message) if move else message,
                                               pose.span or (move.span if move else None))])
            q = q[0]
        self.check_limits(q[None], [pose.values], move, pose.span)
        return q

    def check_limits(self, q: np.ndarray, poses, move: Move | None,
                     span: Span | None = None) -> None:
        """Joints ``q`` (N, 4) at ``poses`` within their limits, else an error at ``span``
        (default: the move's) naming the first joint beyond."""
        if len(q) == 1:                 # one target within its limits: the usual case, fast
            (a1, a2, a3, a4), (b1, b2, b3, b4) = self.robot.joint_min, self.robot.joint_max
            q1, q2, q3, q4 = q[0].tolist()
            if (a1 - 1e-9 <= q1 <= b1 + 1e-9 and a2 - 1e-9 <= q2 <= b2 + 1e-9
                    and a3 - 1e-9 <= q3 <= b3 + 1e-9 and a4 - 1e-9 <= q4 <= b4 + 1e-9):
                return
        lo, hi = self.robot.lower, self.robot.upper
        bad = (q < lo - 1e-9) | (q > hi + 1e-9)
        if bad.any():
            row, col = np.argwhere(bad)[0]
            limit = lo[col] if q[row, col] < lo[col] else hi[col]
            unit = JOINT_UNITS[col]
            message = (f"joint {JOINTS[col]} = {q[row, col]:.3f} {unit} is beyond its limit "
                       f"{limit:g} {unit} at {_fmt(np.asarray(poses)[min(row, len(poses) - 1)][:3])}")
            raise ProgramError([Diagnostic(
                in_context(move, message) if move else message,
                span or (move.span if move else None),
                "try the other HAND, or a point the arm can reach within its joint limits")])

    def build(self) -> tuple[list[PathPiece], list[SpeedSection], np.ndarray]:
        prog, robot = self.program, self.robot
        start_hand = prog.moves[0].hand if prog.moves and prog.moves[0].hand else "lefty"
        q = self.joints_of(prog.start, start_hand, robot.home[0], None)
        self.start = q
        pieces: list[PathPiece] = []
        diagnostics: list[Diagnostic] = []
        for index, move in enumerate(prog.moves):
            try:
                q = self.add_move(index, move, q, pieces)
            except ProgramError as error:
                diagnostics += error.diagnostics
                try:   # go on from the move's target, to report later mistakes too
                    q = self.joints_of(move.target, move.hand or hand_of(q), q[0], move)
                except (ProgramError, TypeError, AttributeError):
                    break
        if diagnostics:
            raise ProgramError(diagnostics)
        self.raw, self.end = pieces, q
        pieces = self.blend(pieces)
        self.rate(pieces)
        sections = [self.section(p) for p in pieces]
        for speed, reason, move in self.caps_of.values():
            self.note(move, "speed-lowered", f"speed lowered to {speed:.3f} mm/s (feed "
                                             f"{move.feed:g} mm/s) by the {reason} limit")
        caps = self.caps(pieces, sections)
        self.notes.sort(key=lambda d: d.span.line if d.span else 0)
        return pieces, sections, caps

    def rate(self, pieces: list[PathPiece]) -> None:
        """The rates at their ends and the limits of the Cartesian ``pieces``, in batches."""
        for run in batches([p for p in pieces if p.cartesian]):
            batch = pieces_rates(self.robot, run)
            self.rates.update(zip(map(id, run), (r.ends() for r in batch.pieces())))
            self.limits.update(self.cartesian_limits(run, batch))

    def extend(self, grown: "Growth") -> tuple["Growth", int]:
        """``grown`` (the trajectory of the program's first moves) with the pieces of the
        moves after them, and the index of the first piece that is new or changed: the last
        move's piece is trimmed by its corner with the next, and the sections and caps from
        there on are made again; the pieces before stay as they are."""
        prog = self.program
        q, raw, diagnostics = grown.end, [], []
        for index in range(grown.moves, len(prog.moves)):
            move = prog.moves[index]
            try:
                q = self.add_move(index, move, q, raw)
            except ProgramError as error:
                diagnostics += error.diagnostics
                try:   # go on from the move's target, to report later mistakes too
                    q = self.joints_of(move.target, move.hand or hand_of(q), q[0], move)
                except (ProgramError, TypeError, AttributeError):
                    break
        if diagnostics:
            raise ProgramError(diagnostics)
        if not raw:
            return replace(grown, end=q, moves=len(prog.moves), builder=self), len(grown.pieces)
        old = grown.pieces
        cut = grown.last_at if grown.last is not None else len(old)
        if cut:                        # the junction before the first piece made again
            before = old[cut - 1]
            if id(before) in grown.builder.rates:
                self.rates[id(before)] = grown.builder.rates[id(before)]
        tail = self.blend(([grown.last] if grown.last is not None else []) + raw,
                          grown.last_head if grown.last is not None else 0.0)
        self.rate(tail)
        pieces = old[:cut] + tuple(tail)
        sections = grown.sections[:cut] + tuple(self.section(p) for p in tail)
        caps = np.concatenate([grown.caps[:cut], self.caps(pieces, sections, first=cut)[cut:]])
        return Growth(pieces, sections, caps, grown.start, q, len(prog.moves), raw[-1],
                      self.trims[-1][0], cut + self.starts[-1], self), cut

    def add_move(self, index: int, move: Move, q: np.ndarray, pieces: list[PathPiece]) -> np.ndarray:
        robot = self.robot
        hand = hand_of(q)
        if move.kind == "WAIT":
            pieces.append(PathPiece(JOINT, index, q0=q, dq=np.zeros(4), hand=hand))
            return q
        if move.kind == "MOVJ":
            target = self.joints_of(move.target, move.hand or hand, q[0], move)
            dq = target - q
            if max(map(abs, dq.tolist())) > 1e-12:
                scale = robot.joint_scale
                pieces.append(PathPiece(JOINT, index, Line(q / scale, target / scale), q0=q, dq=dq,
                                        hand=hand))
            return target
        if move.hand and move.hand != hand:
            raise _error(move, f"{move.kind} cannot change the elbow from {hand} to {move.hand}",
                         "a Cartesian move keeps the hand; change it with a MOVJ")
        inner, outer = robot.reach
        for p in move.targets:          # a target out of reach is named before its path is built
            if not p.is_joint and not inner - 1e-9 <= math.hypot(*p.values[:2]) <= outer + 1e-9:
                self.joints_of(p, hand, q[0], move)
        here = forward(robot, q)
        poses = [forward(robot, np.asarray(p.values)) if p.is_joint else np.asarray(p.values)
                 for p in move.targets]
        try:
            if move.kind == "MOVL":
                curve = Line(here[:3], poses[0][:3])
                if curve.length < 1e-9:
                    if abs(poses[0][3] - here[3]) > 1e-9:
                        raise _error(move, "MOVL does not move the tool, only turns it",
                                     "turn the tool in place with MOVJ")
                    return q
            elif move.kind == "MOVC":
                curve = Arc.through(here[:3], poses[0][:3], poses[1][:3])
            else:
                curve = Spline([here[:3]] + [p[:3] for p in poses])
        except GeometryError as error:
            raise _error(move, str(error)) from None
        piece = PathPiece(LINE if move.kind == "MOVL" else ARC if move.kind == "MOVC" else SPLINE,
                          index, curve, here[3], poses[-1][3], hand=hand, j1_start=q[0])
        q_end = self.check_piece(piece, move)
        pieces.append(piece)
        return q_end

    def check_piece(self, piece: PathPiece, move: Move) -> np.ndarray:
        """IK along the piece, every CHECK_SPACING mm: reach and joint limits, in batches
        that stop at the first point that fails. Returns the end joints."""
        length = piece.length
        if not math.isfinite(length):
            raise _error(move, f"the path of this {move.kind} is degenerate (its length is not "
                         "a finite number)", "its points lie too close together or in a line")
        n = max(16, int(math.ceil(length / CHECK_SPACING)) + 1)
        j1 = piece.j1_start
        for begin in range(0, n, CHECK_BATCH):
            s = np.arange(begin, min(n, begin + CHECK_BATCH)) * (length / (n - 1))
            s[-1] = min(s[-1], length)
            poses = np.column_stack([piece.curve.point(s), piece.phi(s)])
            q, ok = inverse(self.robot, poses, piece.hand, j1)
            if not ok.all():
                radius = piece.curve.radius if piece.kind == ARC else 0.0
                raise _error(move, leaves_reach(self.robot, move, poses[np.flatnonzero(~ok)[0]]),
                             f"the arc through its points has a radius of {radius:.6g} mm: they "
                             "lie nearly in a line" if radius > self.robot.reach[1] else None)
            self.check_limits(q, poses, move)
            j1 = float(q[-1, 0])
        return q[-1]

    def blend(self, pieces: list[PathPiece], head: float = 0.0) -> list[PathPiece]:
        """Round the corners where the first move's ZONE is > 0, as controllers' zone data do:
        the corner path (:func:`~scaractl.geometry.corner_path`, curvature-continuous) leaves
        the first move ZONE mm before the corner and joins the second ZONE mm after it. A
        zone is shrunk to what fits (half of each neighbouring piece, and the path within
        the zone); a corner that turns back, or whose zone shrinks to nothing, is an exact
        stop. Both are noted, never refused.

        Between two joint moves the corner path is a curve in scaled joint space
        (:meth:`Robot.joint_scale`), and ZONE is converted into it with the first move's
        ratio of joint-space length to TCP chord. A joint move next to a Cartesian one stops
        at their corner.

        ``head``: what the corner before the first piece takes of it (extending a trajectory,
        :meth:`extend`). Kept for that: ``trims`` (head and tail taken of each piece) and
        ``starts`` (where each piece's entries begin in the result)."""
        moves = self.program.moves
        trims = [[0.0, 0.0] for _ in pieces]
        if pieces:
            trims[0][0] = head
        blends = {}
        for k in range(len(pieces) - 1):
            a, b = pieces[k], pieces[k + 1]
            move = moves[a.move]
            if not (move.zone > 0 and a.move != b.move and a.curve is not None
                    and b.curve is not None):
                continue
            where = f"the corner after line {move.line}"
            if a.cartesian != b.cartesian:
                self.note(move, "exact-stop", f"exact stop at {where}: a joint move and a "
                          f"Cartesian move meet there, ZONE {move.zone:g} mm not applied")
                continue
            turn = _angle(_end_tangent(a), _start_tangent(b))
            if turn <= TANGENT_TOLERANCE:
                continue
            if turn > TURN_BACK:
                self.note(move, "exact-stop", f"exact stop at {where}: the path turns back "
                          f"({math.degrees(turn):.1f} deg), ZONE {move.zone:g} mm not applied")
                continue
            per_mm = 1.0 if a.cartesian else self.joint_length_per_mm(a)
            if per_mm == 0.0:
                self.note(move, "exact-stop", f"exact stop at {where}: the tool does not move "
                          f"on the joint move before it, ZONE {move.zone:g} mm not applied")
                continue
            d = min(move.zone * per_mm, a.length / 2, b.length / 2)
            by_length = d < move.zone * per_mm
            curve = None
            while d >= NEGLIGIBLE_ZONE * per_mm and curve is None:
                curve = self.corner_path(a, b, d, move)
                if curve is None:
                    d, by_length = d / 2, False
            if curve is None:
                self.note(move, "exact-stop", f"exact stop at {where}: ZONE {move.zone:g} mm "
                          "shrinks to nothing there (the corner path cannot stay within it)")
                continue
            if d < move.zone * per_mm:
                why = ("half of the shorter move beside it" if by_length
                       else "the corner path stays within it")
                self.note(move, "zone-reduced", f"ZONE {move.zone:g} mm reduced to "
                          f"{d / per_mm:.3f} mm at {where}: {why}")
            trims[k][1] = trims[k + 1][0] = d
            blends[k] = curve, d
        result = []
        self.trims, self.starts = trims, []
        for k, p in enumerate(pieces):
            self.starts.append(len(result))
            head, tail = trims[k]
            if head or tail:
                p = self.trimmed(p, head, tail)
            if p.curve is not None or moves[p.move].kind == "WAIT":
                result.append(p)      # a piece taken whole by its corners leaves them meeting
            if k in blends:
                curve, d = blends[k]
                offset = p.s_offset + (p.length if p.curve is not None else 0.0)
                result.append(self.corner_piece(pieces[k], pieces[k + 1], curve, d, offset, p))
        return result

    def joint_length_per_mm(self, piece: PathPiece) -> float:
        """A joint move's length in scaled joint space per mm of its TCP chord (0 if the TCP
        stays where it is: then no zone)."""
        ends = forward(self.robot, np.stack([piece.q0, piece.q0 + piece.dq]))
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

    def corner_piece(self, a: PathPiece, b: PathPiece, curve, d: float, offset: float,
                     trimmed_a: PathPiece) -> PathPiece:
        """The corner path between the (untrimmed) pieces a and b as a checked piece."""
        move = self.program.moves[a.move]
        if not a.cartesian:
            piece = PathPiece(JOINT_CORNER, a.move, curve, s_offset=offset, hand=a.hand,
                              corner=True)
            grid = np.linspace(0.0, curve.length, 33)
            q = curve.point(grid) * self.robot.joint_scale
            self.check_limits(q, forward(self.robot, q), move)
            return piece
        slope = (a.phi1 - a.phi0) / a.length
        nslope = (b.phi1 - b.phi0) / b.length
        phi_start, phi_end = trimmed_a.phi1, b.phi0 + nslope * d
        piece = PathPiece(SPLINE, a.move, curve, phi_start, phi_end, s_offset=offset,
                          hand=a.hand, phi_coeffs=corner_yaw(phi_start, slope, phi_end, nslope,
                                                            curve.length), corner=True)
        self.check_piece(piece, move)
        return piece

    def corner_path(self, a: PathPiece, b: PathPiece, d: float, move: Move):
        """The corner path ``d`` (of path) either side of the corner between pieces a and b,
        or None. Cartesian corners rank their candidates by ACCEL and JERK, joint-space ones
        (in seconds at full speed) by unit limits."""
        s_a, s_b = np.array([a.length - d]), np.array([d])
        accel, jerk = (move.accel, move.jerk) if a.cartesian else (1.0, 1.0)
        return corner_path(a.curve.point(s_a)[0], a.curve.tangent(s_a)[0],
                           a.curve.curvature_vector(s_a)[0], b.curve.point(s_b)[0],
                           b.curve.tangent(s_b)[0], b.curve.curvature_vector(s_b)[0],
                           a.curve.point(np.array([a.length]))[0], d, accel, jerk)

    def note(self, move: Move, code: str, message: str) -> None:
        """A change the planner made to honour the limits (one of :data:`NOTE_CODES`)."""
        self.notes.append(Diagnostic(in_context(move, message), move.span, severity="note",
                                     code=code))

    def section(self, p: PathPiece) -> SpeedSection:
        move = self.program.moves[p.move]
        if move.kind == "WAIT":
            return SpeedSection(0.0, 1.0, Limits(1.0, 1.0, 1.0), move.profile, dwell=move.duration)
        r = self.robot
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
        if lim.speed < move.feed * (1 - 1e-9):
            self.lowered(move, lim.speed, lim.reason)
        limits = Limits(lim.accel, lim.decel, lim.jerk, self.robot.k1, self.robot.k2,
                        self.robot.zone_jerk)
        return SpeedSection(p.length, move.feed, limits, move.profile, move.feed_is_modal, lim.speed)

    def cartesian_limits(self, pieces: list[PathPiece], batch: RatesBatch) -> dict[int, PieceLimits]:
        """The speed caps and tangential limits of a run of Cartesian pieces whose rates are
        ``batch``, in one pass (:func:`~scaractl.path_limits.pieces_limits`), by ``id`` of the
        piece. A piece through the stretched or folded arm, or so close that the joints allow
        next to no speed, is an error (the first in the run)."""
        moves, changes = self.program.moves, self.program.feed_changes
        top_change = max([c.feed for c in changes], default=0.0)
        singular = batch.singular()
        if singular is not None:
            p = pieces[singular[0]]
            raise self.singular_error(p, moves[p.move], singular[1], "there the joints cannot "
                                      "follow a Cartesian path at any speed")
        mv = [moves[p.move] for p in pieces]
        limits = pieces_limits(
            self.robot, batch, [m.accel for m in mv],
            [m.decel for m in mv], [m.jerk for m in mv],
            [max(m.feed, top_change) if m.feed_is_modal else m.feed for m in mv],
            [not p.corner for p in pieces])
        for p, m, lim in zip(pieces, mv, limits):
            if not lim.speed >= SPEED.smallest:
                raise self.singular_error(p, m, lim.at, f"there the {lim.reason} limit allows "
                                          f"at most {lim.speed:.3g} mm/s")
        return dict(zip(map(id, pieces), limits))

    def singular_error(self, p: PathPiece, move: Move, s: float, why: str) -> ProgramError:
        """A path that passes (next to) the stretched or folded arm, where joint speeds grow
        without bound: an error at ``s`` [mm] along piece ``p``."""
        point = p.curve.point(np.array([s]))[0]
        return _error(move, f"{move.kind} passes the stretched or folded arm at {_fmt(point)} "
                      f"(r = {math.hypot(point[0], point[1]):.6g} mm): {why}",
                      f"keep the path off r = {self.robot.reach[0]:g} and "
                      f"{self.robot.reach[1]:g} mm, or get there with MOVJ")

    def lowered(self, move: Move, speed: float, reason: str) -> None:
        """Note the lowest speed a move's geometry allows, once per move."""
        old = self.caps_of.get(move.line)
        if old is None or speed < old[0]:
            self.caps_of[move.line] = speed, reason, move

    def caps(self, pieces, sections, first: int = 1) -> np.ndarray:
        """Junction speeds: 0 at corners and where the tool's yaw rate would jump; at tangent
        junctions the sections' cruise speeds, and where the curvature steps (a line into an
        arc) what keeps the sampled jerk of the TCP and the joints within their limits.
        (Those before junction ``first`` are left 0.)"""
        caps = np.zeros(len(pieces) + 1)
        moves = self.program.moves
        for k in range(max(first, 1), len(pieces)):
            a, b = pieces[k - 1], pieces[k]
            if a.cartesian != b.cartesian or a.curve is None or b.curve is None:
                continue    # a joint move meets a Cartesian one, or a WAIT: stop
            if _angle(_end_tangent(a), _start_tangent(b)) > TANGENT_TOLERANCE:
                continue
            cap = min(sections[k - 1].cruise(), sections[k].cruise())
            if not a.cartesian:         # joint moves meet tangent in joint space (a corner path)
                caps[k] = cap
                continue
            if abs(a.phi_rate(a.length) - b.phi_rate(0.0)) > 1e-9:
                continue   # the tool's yaw rate would jump: stop (docs/motion.md)
            move = moves[b.move]
            if a.corner or b.corner:     # a corner path meets its neighbours G2: no step
                caps[k] = cap
                continue
            step, reason = junction_cap(self.robot, self.rates[id(a)], self.rates[id(b)],
                                        move.cycle, min(move.jerk, moves[a.move].jerk))
            if step < cap:
                cap = step
                self.note(move, "junction-capped", f"junction speed capped at {cap:.3f} mm/s "
                          f"where line {moves[a.move].line} meets line {move.line}: {reason}")
            caps[k] = cap
        return caps


def _end_tangent(piece: PathPiece) -> np.ndarray:
    curve = piece.curve
    return curve.direction if isinstance(curve, Line) else curve.tangent(np.array([piece.length]))[0]


def _start_tangent(piece: PathPiece) -> np.ndarray:
    curve = piece.curve
    return curve.direction if isinstance(curve, Line) else curve.tangent(np.array([0.0]))[0]


def _angle(u, v) -> float:
    """The angle between two vectors of any dimension [rad]: 2 atan2(|a - b|, |a + b|) of the
    unit vectors a, b (Kahan's form, exact near 0 and near pi)."""
    u, v = u.tolist(), v.tolist()
    nu, nv = math.sqrt(sum(x * x for x in u)), math.sqrt(sum(x * x for x in v))
    a, b = [x / nu for x in u], [x / nv for x in v]
    return 2.0 * math.atan2(math.dist(a, b), math.hypot(*(x + y for x, y in zip(a, b))))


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


def build(program: Program, robot: Robot | None = None, profile: str | None = None,
          cycle: float | None = None, stops=()) -> Trajectory:
    """Program -> :class:`Trajectory`. ``profile`` / ``cycle`` override the program's settings;
    ``stops``: the online interpolator's :class:`~scaractl.planning.plan.Stop` / ``Go`` events."""
    return build_growing(program, robot, profile, cycle, stops)[0]


def build_growing(program: Program, robot: Robot | None = None, profile: str | None = None,
                  cycle: float | None = None, stops=()) -> tuple[Trajectory, Growth]:
    """:func:`build`, and the :class:`Growth` that :func:`extend` extends."""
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
                   builder.starts[-1] if raw else len(pieces), builder)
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
        raise ProgramError([Diagnostic(in_context(move, f"{move.kind} cannot be planned: {error}"),
                                       move.span,
                                       "its feed, ACCEL, DECEL or JERK may be too small or too "
                                       "large for its length")],
                           program.path, program.source) from None
