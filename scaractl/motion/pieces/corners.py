"""The corners between pieces: ZONE's corner paths, the transitions at tangent junctions
whose curvature steps, and joint moves blended in time.
"""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np

from scaractl.geometry import Arc, Line, PolyCurves, corner_paths
from scaractl.geometry.blend import TRANSITION_RATE, TRANSITION_REACH, corner_yaw, transition_paths
from scaractl.kinematics.robot import Robot
from scaractl.kinematics.scara import forward
from scaractl.lang.moves import Move
from scaractl.motion.kinds import JOINT, JOINT_CORNER, SPLINE, TIMED
from scaractl.motion.timed import TimedMotion, stroke, transition, zone_entry
from scaractl.motion.limits import F_JERK_PASS
from scaractl.motion.pieces.piece import (PathPiece, TANGENT_TOLERANCE, _angle, _end_tangent,
                                          _start_tangent, _state)
from scaractl.motion.pieces.placing import JOINT_CHECK_POINTS, Placement


class Corners:
    """The corners between pieces: corner paths, transitions, joint moves blended in time.
    A part of :class:`~scaractl.motion.pieces.builder._Builder`."""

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
                    p = p.changed(smoothed=taken)
            if p.curve is not None or p.kind == TIMED or moves[p.move].kind == "WAIT":
                result.append(p)      # a piece taken whole by its corners leaves them meeting
            if k in curves:
                offset = p.s_offset + (p.length if p.curve is not None else 0.0)
                corner = self.corner_piece(pieces[k], pieces[k + 1], curves[k], zones[k][0],
                                           offset, p)
                if k in smooths:
                    corner = corner.changed(transition=True)
                    self.smooth_of[id(corner)] = pieces[k + 1].move, smooths[k][2]
                result.append(corner)
                corners.append(corner)
        self.check_corners(corners)
        return result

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
                out[k] = pieces[k].changed(kind=TIMED, curve=None, timed=motion,
                                 window=(0.0, motion.duration if ends[k] is None else ends[k]),
                                 flying=flying[k])
        return out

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

    def trimmed(self, p: PathPiece, head: float, tail: float) -> PathPiece:
        """Piece ``p`` without its first ``head`` and last ``tail`` of path (None curve if
        nothing is left)."""
        rest = p.length - head - tail
        curve = p.curve.trimmed(head, tail) if rest > 1e-9 else None
        if not p.cartesian:
            return p.changed(curve=curve, q0=p.q0 + p.dq * (head / p.length),
                           dq=p.dq * (max(rest, 0.0) / p.length), s_offset=p.s_offset + head)
        slope = (p.phi1 - p.phi0) / p.length
        return p.changed(curve=curve, phi0=p.phi0 + slope * head, phi1=p.phi1 - slope * tail,
                       s_offset=p.s_offset + head)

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


#: Corners that turn by more than this are exact stops, whatever the ZONE [rad].
TURN_BACK = math.radians(179.0)


#: A zone shrunk below this is no zone: the corner is an exact stop [mm].
NEGLIGIBLE_ZONE = 1e-3


#: How many lengths a transition at a tangent junction is tried at (:meth:`_Builder.transition_curves`).
TRANSITION_TRIES = 4


#: The share of TOLERANCE a transition may leave the path by at its TRANSITION_POINTS check
#: points: what lies between them (0.004 % farther at most, measured) stays within TOLERANCE.
TRANSITION_KEEP = 0.9999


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


def _still_tcp(builder: Placement, piece: PathPiece, moves) -> bool:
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
            out[k] = p.changed(s_offset=before.s_offset + before.length)
    return out
