"""The speed sections of the pieces and the speeds at their junctions, with the notes that
say where the geometry holds the motion below its feed.
"""

from __future__ import annotations

import math

import numpy as np

from scaractl.errors import Diagnostic
from scaractl.geometry import Arc, Line
from scaractl.geometry.blend import TRANSITION_RATE, TRANSITION_REACH
from scaractl.lang.moves import Move
from scaractl.motion.kinds import JOINT, JOINT_CORNER, TIMED, in_context
from scaractl.motion.limits import (F_JERK_PASS, PathRates, joint_path_rates, junction_cap,
                                    piece_limits)
from scaractl.motion.profiles.quintic import zone_factor
from scaractl.motion.profiles.section import Limits, SpeedSection
from scaractl.motion.pieces.piece import PathPiece, _passes


class Sections:
    """The pieces' speed sections and the speeds at their junctions, with their notes.
    A part of :class:`~scaractl.motion.pieces.builder._Builder`."""

    def top_feed(self, move: Move) -> float:
        """The highest feed ``move`` may run at [mm/s] (its own, or a later SPEED ... AT)."""
        return max(move.feed, self.top_change) if move.feed_is_modal else move.feed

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
        return SpeedSection(p.length, move.feed, self.section_limits(move, lim, lim.points),
                            move.profile, move.feed_is_modal, speed,
                            limit=lim.reason if lim.points is None else lim.points.reason)

    def section_limits(self, move: Move, lim, points=None) -> Limits:
        """The section limits of a Cartesian piece of ``move`` under its piece limits ``lim``
        (a :class:`~scaractl.motion.limits.PieceLimits`; None: the tool's own, the move's
        ACCEL, DECEL and JERK), with its limits at its ``points`` where it has them: the
        quintic's zone factors from the program's ACCEL and DECEL over the piece's."""
        r = self.robot
        if lim is None:
            return Limits(move.accel, move.decel, move.jerk, r.k1, r.k2, r.zone_jerk)
        return Limits(lim.accel, lim.decel, min(lim.jerk, move.jerk),
                      zone_factor(r.k1, move.accel, lim.accel),
                      zone_factor(r.k2, move.decel, lim.decel), r.zone_jerk, lim.bands, points)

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
        speed ladder where that is lower; with limits at its points, the highest they allow
        (each point its own)."""
        lim = self.limits[id(p)]
        if lim.points is not None:
            return lim.points.highest
        return min(lim.speed, self.part(p)[0])

    def lowered_speed(self, p: PathPiece) -> tuple[float, str] | None:
        """The speed [mm/s] below its move's feed that the geometry holds Cartesian piece ``p``
        to (with limits at its points: where they allow least), and what holds it; None where
        nothing does, or where another note says so (a transition capped by its own jerk,
        :meth:`transition_limited`, or a line's transition into an arc, held by the arc's
        curvature) or ``p`` is a rung of a speed ladder."""
        move, lim = self.program.moves[p.move], self.limits[id(p)]
        speed, rung = self.speed_cap(p), self.part(p)[1]
        if lim.points is not None:       # where its points allow least, and what holds it
            speed, lim = lim.points.lowest, lim.points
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
        junctions what the sections' geometry allows (their speed caps: the feeds in force
        are the planner's to add, so that a ``SPEED ... AT`` lifts a junction with its
        sections), and where the curvature steps (a line into an arc) what keeps the sampled
        jerk of the TCP and the joints within their limits. (Those before junction ``first``
        are left 0.)"""
        caps = np.zeros(len(pieces) + 1)
        moves = self.program.moves
        for k in range(max(first, 1), len(pieces)):
            a, b = pieces[k - 1], pieces[k]
            if not self.passes(a, b):
                continue
            geometry = min(sections[k - 1].speed_cap, sections[k].speed_cap)
            cap = min(sections[k - 1].cruise(), sections[k].cruise())    # (at the feeds written)
            if not a.cartesian:         # joint moves meet tangent in joint space (a corner path)
                caps[k] = geometry
                continue
            move = moves[b.move]
            if a.corner or b.corner:     # a corner path meets its neighbours G2: no step
                caps[k] = geometry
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
                self.note(move, "junction-capped", message)
                self.capped.append((k, self.notes[-1]))
            caps[k] = min(step, geometry)
        return caps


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
