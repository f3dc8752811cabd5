"""Placing the moves: each move's path pieces from the joints it starts at, checked along
their paths (reach, joint limits) before anything is planned on them.
"""

from __future__ import annotations

import math

import numpy as np

from scaractl.errors import Diagnostic, ProgramError, Span, folded
from scaractl.geometry import Arc, GeometryError, Line, PolyCurve, Spline
from scaractl.kinematics import workspace
from scaractl.kinematics.robot import Robot
from scaractl.kinematics.scara import (HAND_SIGN, flange_of, forward, has_tool, hand_of, inverse,
                                       inverse_point, planar_inverse, reach_error)
from scaractl.lang.moves import Move, Pose
from scaractl.motion.kinds import ARC, JOINT, LINE, SPLINE, TIMED, _fmt, in_context, leaves_reach
from scaractl.motion.timed import jump
from scaractl.motion.profiles.profile import horner
from scaractl.motion.pieces.piece import PathPiece, _error


class Placement:
    """Placing the moves: each move's pieces from the joints it starts at, checked along
    their paths (reach, joint limits).
    A part of :class:`~scaractl.motion.pieces.builder._Builder`."""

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


#: A JUMP's arch without ARCH: this far below LIMZ on the lift and on the descent [mm] (at
#: most all of them).
DEFAULT_ARCH = 30.0


#: Spacing of the reachability check along Cartesian pieces [mm].
CHECK_SPACING = 0.5


#: The check runs in batches of this many points and stops at the first that fails, so a path
#: that leaves the workspace costs what its part inside does, whatever its length.
CHECK_BATCH = 1 << 15


#: Points at which a joint-space corner path's joints are checked.
JOINT_CHECK_POINTS = 33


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
