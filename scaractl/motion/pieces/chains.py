"""The chains: Cartesian pieces passed at speed between two stops, where the joints bind,
planned as one motion by the S-curve's sweep along all their points where that is faster
than their sections one by one (docs/motion.md, "Chains at their points").
"""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np

from scaractl.geometry import Arc, Line, PolyCurve
from scaractl.kinematics.robot import JOINTS
from scaractl.motion.limits import PathRates, RatesBatch, pieces_rates
from scaractl.motion.pieces.rating import _plan_time
from scaractl.motion.pieces.piece import PathPiece
from scaractl.motion.profiles.section import SpeedSection

#: The profiles whose chains are planned at their points.
CHAINED = ("scurve",)
#: How much faster [share] a chain's motion must be than its sections' to be taken, and how
#: much slower than the tool's own optimum over its length (ruckig's under its ACCEL, DECEL,
#: JERK and feed, which no motion along the path beats) its sections' plan must be for the
#: sweep to be tried: a chain's sweep costs 0.05-0.5 s where its sections' plan costs
#: milliseconds, and where that plan is within 10 % (on the random sweep's programs, feeds
#: of 10-200 mm/s, the TCP's curvature holding their corners) chains gained 0.4-3 %.
CHAIN_GAIN, CHAIN_TRY = 1e-3, 0.1
#: The shares of the joints' jerk shares (:data:`~scaractl.motion.profiles.jerk_points.JERK_SHARE`)
#: a chain's sweep takes, in turn, until its motion keeps the whole limits inside its steps
#: too (:meth:`~scaractl.motion.profiles.chain_points.ChainPoints.holds`): along a corner
#: path the rates change fast, and a step's jerk chosen within 0.97 of a joint's at its
#: start took up to 1.04 of it by its end.
CHAIN_JERK_SHARES = (1.0, 0.97, 0.94, 0.9)
#: The share of ACCEL and DECEL a chain's sweep takes: its steps meet them at their starts,
#: and along a corner path the normal acceleration v^2 kappa grows within a step (a random
#: program's row took 1.0006 of ACCEL at 1 ms with the whole).
CHAIN_TCP_SHARE = 0.995
#: The spacing [mm] of a chain's points: a corner path's third rates, taken one-sided at its
#: ends by differences of differences, were 9 % short there at 0.5 mm (where they step to
#: the line's); at 0.1 mm within 0.2 %.
CHAIN_SPACING = 0.1
#: The most pieces of a chain and the most time [s] its sections take one by one (a try of
#: its sweep costs some 0.05-0.15 s of CPU a second of motion): longer runs keep their boxes.
CHAIN_MOST_PIECES, CHAIN_MOST_TIME = 64, 8.0


class Chains:
    """The chains of a program's pieces. A part of
    :class:`~scaractl.motion.pieces.builder._Builder`."""

    def chained(self, pieces: list[PathPiece], sections: list[SpeedSection], caps: np.ndarray,
                first: int = 0) -> list[SpeedSection]:
        """``sections`` with those of each chain from piece ``first`` on (:meth:`chain_runs`;
        ``caps``: the junction caps, 0 at the stops) made its links where its points plan it
        faster (:class:`~scaractl.motion.profiles.chain_points.ChainPoints`)."""
        sections = list(sections)
        for lo, hi in self.chain_runs(pieces, sections, caps, first):
            made = self.chain(pieces[lo:hi], sections[lo:hi], caps[lo:hi + 1])
            if made is not None:
                sections[lo:hi] = made
        return sections

    def chain_runs(self, pieces, sections, caps, first: int) -> list[tuple[int, int]]:
        """The runs ``(lo, hi)`` of two pieces or more from piece ``first`` on that start and
        end at a stop and pass every junction between at speed, each piece a line, an arc or
        a corner path of the same limits and a chained profile, curvature-continuous where
        they meet, some of them held below those limits by the joints."""
        runs, n, k = [], len(pieces), first
        while k < n:
            if caps[k] != 0.0 or not self.chainable(pieces[k], sections[k]):
                k += 1
                continue
            key = self.chain_key(pieces[k])
            h = k + 1
            while (h < n and caps[h] > 0.0 and self.chainable(pieces[h], sections[h])
                   and self.chain_key(pieces[h]) == key and _smooth(pieces[h - 1], pieces[h])):
                h += 1
            if 2 <= h - k <= CHAIN_MOST_PIECES and caps[h] == 0.0 and any(
                    self.binds(pieces[j], sections[j]) for j in range(k, h)):
                runs.append((k, h))
            k = h
        return runs

    def chainable(self, p: PathPiece, sec: SpeedSection) -> bool:
        m = self.program.moves[p.move]
        return (p.cartesian and not p.jump and not p.joined and sec.dwell == 0
                and m.profile in CHAINED and m.shaper is None and sec.limits.points is None
                and isinstance(p.curve, (Line, Arc, PolyCurve)))

    def chain_key(self, p: PathPiece) -> tuple:
        """What the pieces of a chain share: their moves' feed, its modality, ACCEL, DECEL
        and JERK."""
        m = self.program.moves[p.move]
        return m.feed, m.feed_is_modal, m.accel, m.decel, m.jerk

    def binds(self, p: PathPiece, sec: SpeedSection) -> bool:
        """Whether a joint holds piece ``p``'s speed below its move's feed (where the TCP's
        own limits do, at a corner's curvature, the sections' plan is close to a chain's,
        which costs a sweep)."""
        return (sec.speed_cap < self.top_feed(self.program.moves[p.move])
                and sec.limit.startswith(JOINTS))

    def chain(self, pieces, sections, caps):
        """The sections of a chain's ``pieces`` (its ``sections`` and junction ``caps``, stops
        at both ends) planned as one at their points, or None where that is not faster."""
        from scaractl.motion.profiles.chain_points import ChainPoints
        from scaractl.motion.profiles.jerk_points import jerk_points
        from scaractl.motion.profiles.plan import plan_motion

        boxed = plan_motion(sections, caps).duration
        m = self.program.moves[pieces[0].move]
        tool = _plan_time("scurve", float(sum(p.length for p in pieces)), m.feed,
                          self.section_limits(m, None))
        if boxed > CHAIN_MOST_TIME or boxed <= tool * (1.0 + CHAIN_TRY):
            return None
        offsets = np.concatenate([[0.0], np.cumsum([p.length for p in pieces])])
        rates = RatesBatch(_rates_along(pieces_rates(self.robot, pieces, CHAIN_SPACING), pieces,
                                        offsets), np.zeros(1, dtype=int))
        points = jerk_points(rates, self.robot, [CHAIN_TCP_SHARE * m.accel],
                             [CHAIN_TCP_SHARE * m.decel], [m.jerk], [self.top_feed(m)],
                             [math.inf])[0]
        feed = min(m.feed, points.highest)
        whole = np.array([self.robot.joint_speed, self.robot.joint_accel,
                          self.robot.joint_jerk], float)
        for share in CHAIN_JERK_SHARES:
            limits = points.limits * np.array([[1.0], [1.0], [share]])
            chain = ChainPoints(replace(points, limits=limits, made={}), offsets, whole)
            if not chain.duration(feed) < boxed * (1.0 - CHAIN_GAIN):
                return None
            if chain.holds(feed):
                return [replace(sec, chain=chain, link=k) for k, sec in enumerate(sections)]
        return None


def _rates_along(batch: RatesBatch, pieces, offsets: np.ndarray) -> PathRates:
    """The rates of a chain's ``pieces`` (``batch``) along it (s from its start, the pieces'
    at ``offsets``): the parts of one piece (a speed ladder's) joined into one run of points
    whose derivatives are taken across their junctions (the tangent's and the joints' first
    rates are exact, their derivatives differences: one-sided at a part's ends they would
    be less exact where nothing steps); at the junctions of different pieces, where the rate
    of curvature may step, each side's own (two points at one s)."""
    a = batch.all
    counts = np.diff(np.append(batch.starts, len(a.s)))
    along = a.s + np.repeat(offsets[:-1], counts)
    keep = np.ones(len(along), bool)
    runs, lo = [], 0
    for k in range(1, len(pieces) + 1):
        if k < len(pieces) and _parts(pieces[k - 1], pieces[k]):
            keep[batch.starts[k]] = False             # (the same point as the one before)
            continue
        runs.append((lo, batch.starts[k] if k < len(pieces) else len(along)))
        lo = batch.starts[k] if k < len(pieces) else len(along)
    q2, q3, r3 = np.empty_like(a.q2), np.empty_like(a.q3), np.empty_like(a.r3)
    for lo, hi in runs:
        i = np.flatnonzero(keep[lo:hi]) + lo
        if len(i) == hi - lo:           # (a piece alone: its own rates)
            q2[:, i], q3[:, i], r3[:, i] = a.q2[:, i], a.q3[:, i], a.r3[:, i]
            continue
        s = along[i]
        q2[:, i] = np.gradient(a.q1[:, i], s, axis=1, edge_order=2)
        q3[:, i] = np.gradient(q2[:, i], s, axis=1, edge_order=2)
        r3[:, i] = np.gradient(a.r2[:, i], s, axis=1, edge_order=2)
    return PathRates(along[keep], a.r1[:, keep], a.r2[:, keep], r3[:, keep], a.q1[:, keep],
                     q2[:, keep], q3[:, keep])


def _parts(a: PathPiece, b: PathPiece) -> bool:
    """Whether ``a`` and ``b`` are parts of one piece, one after the other (a speed ladder's
    cut)."""
    return (a.move == b.move and type(a.curve) is type(b.curve) and a.corner == b.corner
            and abs(a.s_offset + a.length - b.s_offset) <= 1e-9 * max(a.length, b.length, 1.0))


def _smooth(a: PathPiece, b: PathPiece) -> bool:
    """Whether pieces ``a`` and ``b`` meet curvature-continuous: a corner path (or a
    transition) at either side, two lines, or two parts of one circle."""
    if a.corner or b.corner:
        return True
    if isinstance(a.curve, Line) and isinstance(b.curve, Line):
        return True
    if isinstance(a.curve, Arc) and isinstance(b.curve, Arc):
        ca, cb = a.curve, b.curve
        return (abs(ca.radius - cb.radius) <= 1e-9 * ca.radius
                and np.allclose(ca.center, cb.center, rtol=0.0, atol=1e-9 * ca.radius)
                and np.allclose(np.cross(ca.e1, ca.e2), np.cross(cb.e1, cb.e2), atol=1e-12))
    return False
