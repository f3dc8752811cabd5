"""The rates and limits of the Cartesian pieces: their derivatives along the path in batches,
the speed caps and tangential limits these leave, and the speed ladders that cut a piece
(or a corner path) where its speed limit curve varies.
"""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np

from scaractl.errors import ProgramError
from scaractl.geometry import Arc, Line, PolyCurve
from scaractl.geometry.polycurves import split
from scaractl.lang.moves import Move
from scaractl.lang.units import SPEED
from scaractl.motion.kinds import _fmt
from scaractl.kinematics.robot import JOINTS
from scaractl.motion.limits import (BANDED, QUINTIC_SHARES, RUNG_LENGTH, PieceLimits,
                                    RatesBatch, batches, corner_ladder, corner_parts, ladder,
                                    ladder_time, pieces_limits, pieces_rates, point_limits,
                                    quintic_ladder, quintic_ladder_time, speed_limit_curves,
                                    worth_a_ladder)
from scaractl.motion.profiles.profile import shift
from scaractl.motion.pieces.piece import PathPiece, _error


class Rating:
    """The rates and limits of the Cartesian pieces, and their speed ladders' parts.
    A part of :class:`~scaractl.motion.pieces.builder._Builder`."""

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
        self.at_rest = {id(p) for k, p in enumerate(pieces)
                        if not self.passes(pieces[k - 1] if k else before, p)
                        and not self.passes(p, pieces[k + 1] if k + 1 < len(pieces) else None)}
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
            self.pointwise(run, batch)
            if ends:
                self.ladders_of(run, batch, ends)
            self.swept(run, batch)
            if corners:
                self.corner_ladders_of(run, batch)

    def pointwise(self, run: list[PathPiece], batch: RatesBatch) -> None:
        """The limits at their points of the pieces of ``run`` where the joints or the
        curvature hold them below the program's ACCEL, DECEL, JERK or feed (elsewhere the
        section's own limits are exact), into their :class:`PieceLimits`: the trapezoid's
        (:func:`~scaractl.motion.limits.point_limits`), which it plans point by point; and
        the S-curve's and the quintic's lines and arcs from rest to rest (the quintic's under
        its jerk-limited zones; a feed change inside one holds after it, ``plan_motion``),
        their own caps into ``sweeps``: their points are made and tried by :meth:`swept` (a
        spline's sweep cost 0.1-0.3 s). Not under a SHAPER: a shaped motion mixes the plan's
        states at several times, which keeps the limits only where they are one box for the
        whole piece (:mod:`~scaractl.motion.shaping`)."""
        moves = self.program.moves
        pick, sweep = [], []
        for k, p in enumerate(run):
            m, lim = moves[p.move], self.limits[id(p)]
            if m.shaper is not None or p.curve is None:
                continue
            binds = lim.accel < m.accel or lim.decel < m.decel or lim.speed < self.top_feed(m)
            if m.profile == "trapezoid" and binds:
                pick.append(k)
            elif (m.profile in SWEPT and (binds or lim.jerk < m.jerk) and not p.corner
                  and isinstance(p.curve, (Line, Arc)) and id(p) in self.at_rest
                  and (m.profile == "scurve" or self.robot.zone_jerk)):
                sweep.append(k)
        if pick:
            found = point_limits(self.robot, batch.take(pick),
                                 [moves[run[k].move].accel for k in pick],
                                 [moves[run[k].move].decel for k in pick])
            for k, points in zip(pick, found):
                self.limits[id(run[k])] = replace(self.limits[id(run[k])], points=points)
        for k in sweep:                  # (their own cap, as their points are to keep it)
            self.sweeps[id(run[k])] = self.limits[id(run[k])].speed

    def swept(self, run: list[PathPiece], batch: RatesBatch) -> None:
        """The S-curve's and the quintic's pieces of ``run`` to be tried at their points
        (``sweeps``, :meth:`pointwise`) that these plan faster than their own limits do (their
        speed ladder, :meth:`ladders_of`, or one section): their limits at their points
        (:func:`~scaractl.motion.profiles.jerk_points.jerk_points`; the quintic's zones,
        :class:`~scaractl.motion.profiles.zone_points.ZonePoints`) into their
        :class:`PieceLimits`, and no ladder. (Where the joints hardly bind, the box is exact
        (the S-curve's: ruckig's profile) and the points' margins make them the slower.) They
        are not tried where the box is within SWEEP_TRY of the tool's own optimum (its profile
        under the move's ACCEL, DECEL, JERK and the points' highest speed), which they cannot
        beat: a sweep costs milliseconds where a box costs microseconds, and up to a second on
        a slow move whose stops are long. (The points are made only for pieces whose box is
        not within SWEEP_TRY of the tool's optimum at the feed itself: a program whose pieces
        all are imports no numba.)"""
        moves = self.program.moves
        tried = []
        for k, p in enumerate(run):
            if id(p) not in self.sweeps:
                continue
            m, lim = moves[p.move], self.limits[id(p)]
            if id(p) in self.ladders:
                boxed = self.ladder_time(p, m, batch.part(k, k + 1).all)
            else:
                boxed = _plan_time(m.profile, p.length, min(m.feed, lim.speed),
                                   self.section_limits(m, lim))
            # (the tool's optimum at the feed itself is the fastest any plan could be; inf:
            # none found, tried)
            tool = _plan_time(m.profile, p.length, m.feed, self.section_limits(m, None))
            if not boxed * (1.0 - SWEEP_TRY) <= tool < math.inf:
                tried.append((k, boxed, tool))
        if not tried:
            return
        from scaractl.motion.profiles.jerk_points import jerk_points
        from scaractl.motion.profiles.zone_points import ZonePoints

        mv = [moves[run[k].move] for k, _, _ in tried]
        found = jerk_points(batch.take([k for k, _, _ in tried]), self.robot,
                            [m.accel for m in mv], [m.decel for m in mv], [m.jerk for m in mv],
                            [self.top_feed(m) for m in mv],
                            [self.sweeps[id(run[k])] for k, _, _ in tried])
        for (k, boxed, tool), m, points in zip(tried, mv, found):
            p = run[k]
            if m.profile == "quintic":
                points = ZonePoints(points, self.robot.k1, self.robot.k2)
            feed = min(m.feed, points.highest)
            if feed != m.feed:              # (below the feed: the tool's optimum at the points')
                tool = _plan_time(m.profile, p.length, feed, self.section_limits(m, None))
            if boxed * (1.0 - SWEEP_TRY) <= tool < math.inf:
                continue
            if points.duration(feed) < boxed * (1.0 - SWEEP_GAIN):
                self.limits[id(p)] = replace(self.limits[id(p)], points=points)
                self.ladders.pop(id(p), None)

    def ladder_time(self, p: PathPiece, m: Move, rates) -> float:
        """The time [s] of piece ``p`` (move ``m``) from rest to rest on its speed ladder, by
        its profile's law (the quintic under its jerk shares, ``shares``)."""
        found = self.ladders[id(p)]
        if m.profile == "quintic":
            return quintic_ladder_time(self.robot, rates, found, m.accel, m.decel, m.jerk,
                                       self.top_feed(m), (self.robot.k1, self.robot.k2),
                                       p.length, self.shares.get(id(p), QUINTIC_SHARES[0]))
        return ladder_time(self.robot, rates, found, m.accel, m.decel, m.jerk, p.length)

    def slow_ends(self, pieces: list[PathPiece], before: PathPiece | None) -> dict:
        """The pieces that may run on a speed ladder, by ``id``: the speed [mm/s] at each of
        their ends that a ladder climbs from (0 at a stop, a corner path's speed; None where
        the motion passes at the speed of the pieces beside). The corner paths' limits must
        be known."""
        moves = self.program.moves

        def outwards(k, step):
            """The pieces from ``pieces[k]`` on, ``step`` at a time (at k = -1: ``before``)."""
            if k < 0:
                yield from () if before is None else (before,)
                return
            while 0 <= k < len(pieces):
                yield pieces[k]
                k += step

        def end_speed(p, beside, braking):
            """The speed at the end of ``p`` next to ``beside`` (the pieces outwards from it;
            ``braking``: those after it): 0 at a stop, None where the one next to it is no
            corner path, else the fastest the corner's parts (:meth:`parts`) let it be: each
            part's cap, reached from there at the parts' D_t (braking) or A_t."""
            other = next(beside, None)
            if other is None or not (self.passes(p, other) if braking else self.passes(other, p)):
                return 0.0
            if not other.corner or id(other) not in self.limits:
                return None
            speed, room, part = math.inf, 0.0, other
            while part is not None and part.corner and id(part) in self.limits:
                lim = self.limits[id(part)]
                cap = min(lim.speed, self.part(part)[0], self.top_feed(moves[part.move]))
                speed = min(speed, math.sqrt(cap * cap + room) if room else cap)
                room += 2.0 * (lim.decel if braking else lim.accel) * part.length
                if id(part) not in self.part_caps or speed * speed <= room:
                    break
                part = next(beside, None)
            return speed

        out = {}
        for k, p in enumerate(pieces):
            if not (p.cartesian and not p.corner and not p.jump and not p.joined
                    and p.phi_coeffs is None and p.curve is not None
                    and p.length >= 2 * RUNG_LENGTH):
                continue
            ends = (end_speed(p, outwards(k - 1, -1), False),
                    end_speed(p, outwards(k + 1, 1), True))
            if ends != (None, None):
                out[id(p)] = ends
        return out

    def ladders_of(self, run: list[PathPiece], batch: RatesBatch, ends: dict) -> None:
        """The speed ladders (:func:`~scaractl.motion.limits.ladder`) of the pieces of ``run``
        in ``ends``, from their rates ``batch``, into ``ladders``; a quintic piece whose cap a
        joint sets takes the shares of the joints' jerk that plan it fastest
        (:func:`~scaractl.motion.limits.quintic_ladder`, into ``shares`` where they are not
        the first; its limits made again with them where it takes no ladder)."""
        moves, robot = self.program.moves, self.robot
        mv = [moves[p.move] for p in run]
        worth = worth_a_ladder(robot, batch, [m.accel for m in mv], [m.decel for m in mv],
                               [_jerk(m) for m in mv], [self.top_feed(m) for m in mv],
                               [m.profile in BANDED for m in mv])
        again = []                 # pieces without a ladder whose jerk shares changed
        for k, (p, may) in enumerate(zip(run, worth.tolist())):
            if not may or id(p) not in ends or self.limits[id(p)].points is not None:
                continue
            m = moves[p.move]
            one = batch.part(k, k + 1).all
            if m.profile == "quintic" and self.limits[id(p)].reason.startswith(JOINTS):
                shares, found = quintic_ladder(robot, one, m.accel, m.decel, _jerk(m),
                                               self.top_feed(m), ends[id(p)],
                                               (robot.k1, robot.k2), p.length)
                if shares != QUINTIC_SHARES[0]:
                    self.shares[id(p)] = shares
                    if found is None:
                        again.append(k)
            else:
                found = ladder(robot, one, m.accel, m.decel, _jerk(m), self.top_feed(m),
                               m.profile, ends[id(p)], (robot.k1, robot.k2), p.length)
            if found is not None:
                self.ladders[id(p)] = found
        if again:
            self.limits.update(self.cartesian_limits([run[k] for k in again], batch.take(again)))

    def corner_ladders_of(self, run: list[PathPiece], batch: RatesBatch) -> None:
        """The parts (:func:`~scaractl.motion.limits.corner_ladder`) of the corner paths of
        ``run`` (not the transitions at tangent junctions, passed at their neighbours'
        speed), from their rates ``batch``, into ``ladders``."""
        moves = self.program.moves
        may = [k for k, p in enumerate(run) if p.corner and not p.transition
               and p.length >= 2 * corner_parts(moves[p.move].profile)[1]
               and self.limits[id(p)].points is None]
        if not may:
            return
        batch = batch.take(may)                 # (their points alone: most corners are short)
        mv = [moves[run[k].move] for k in may]
        curve = speed_limit_curves(self.robot, batch, [m.accel for m in mv],
                                   [m.decel for m in mv], [_jerk(m) for m in mv],
                                   [self.top_feed(m) for m in mv],
                                   [m.profile in BANDED for m in mv])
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
                if id(p) in self.shares:
                    self.shares[id(part)] = self.shares[id(p)]
                out.append(part)
                made.append(part)
        first.append(len(out))       # a piece its corners took whole starts where they meet
        self.starts = [first[k] for k in self.starts]
        self.rate(made)
        return out

    @staticmethod
    def corner_parts(p: PathPiece, curves: list[PolyCurve], edges: list[float]) -> list[PathPiece]:
        """Corner path ``p`` cut at ``edges`` [mm along it, from 0 to its length] into
        ``curves`` (:func:`~scaractl.geometry.polycurves.split`), the yaw's polynomial shifted
        to each part's start."""
        out = []
        for curve, a in zip(curves, edges):
            c = tuple(shift(np.asarray(p.phi_coeffs, dtype=float), a).tolist())
            out.append(p.changed(curve=curve, phi_coeffs=c, s_offset=p.s_offset + a,
                               phi0=c[0], phi1=float(np.polynomial.polynomial.polyval(
                                   curve.length, c)), smoothed=0.0))
        return out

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
            # limits chosen for the piece's own time: its cap (SHARES) where it is no corner
            # path or ladder's part (passed at their neighbours' speed); under speed bands the
            # shares of the joints' jerk (BANDED_SHARES) for every piece
            [m.profile in BANDED or not (p.corner or id(p) in self.part_caps)
             for p, m in zip(pieces, mv)],
            [p.transition for p in pieces],
            [p.length + p.smoothed for p in pieces],
            [m.profile in BANDED for m in mv],
            [self.shares.get(id(p)) for p in pieces])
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


#: How much faster [share] the sweep must plan a piece than its own limits to be taken, and
#: how far the box must be from the tool's own optimum for the sweep to be tried.
SWEEP_GAIN, SWEEP_TRY = 1e-3, 0.02
#: The profiles planned at their points from rest to rest where the joints bind: the S-curve
#: by the jerk-limited sweep, the quintic by zones checked along the path.
SWEPT = ("scurve", "quintic")


def _plan_time(profile: str, length: float, feed: float, limits) -> float:
    """The time [s] of one section of ``length`` [mm] from rest to rest under ``feed`` [mm/s]
    and its ``limits`` by ``profile``'s law (inf where it does not fit)."""
    from scaractl.motion.profiles.plan import LAWS

    planned = LAWS[profile].plan(length, 0.0, 0.0, feed, 0.0, limits)
    return math.inf if planned is None else sum(T for T, _ in planned)


def _jerk(move: Move) -> float:
    """The TCP jerk limit a move's path limits take [mm/s^3]: its JERK, none for the
    trapezoid (whose acceleration steps by design; its joints' jerk goes free with it)."""
    return math.inf if move.profile == "trapezoid" else move.jerk
