"""The quintic under a section's limits point by point: the paper's zones between speed levels,
each checked along a path whose joints bind (docs/motion.md, "The quintic at points").

A quintic motion is a chain of the paper's zones (rest acceleration to rest acceleration: the
cubic smoothstep of the speed, v0 -> v1 in T) and cruises between them. Under the box of a
section's limits (one cap, one tangential acceleration and jerk for a piece or a part of it,
taken where its joints are worst) every zone is as slow as the worst point asks. Here each zone
and each cruise is checked where it runs instead: its states every :data:`STEP` seconds
against every joint's speed, acceleration and jerk and the tool's limits at the point it
passes (the rates and limits of
:class:`~scaractl.motion.profiles.jerk_points.JerkPoints`, with its shares of the joints'
limits). A zone is never faster than the paper's rate (T >= 2 |dv| / (k A): k1 ACCEL
speeding up, k2 DECEL slowing down) nor its jerk rule (T >= sqrt(6 |dv| / J)).

Two motions are made and the faster taken. The first is the box's shape at its points: one
climb to a peak, a cruise and the *landing* (the zone to rest that ends exactly at the end),
over :data:`PEAKS` peaks, the cruise as long as a landing from its end keeps the limits. The
second is a ladder of levels, made forwards, every state where one of its zones or cruises
ends *safe*: a stop (one zone to rest) from there keeps every limit and stands at or before
the section's end. From a state it takes, in turn:

- **a climb**: the zone to the highest speed (bisected) whose shortest duration keeps the
  limits and ends safe;
- **a cruise**, up to :data:`CRUISE` of the section at a time, as far as the joints allow the
  speed and the state stays safe;
- where it cannot go on at its speed, **the landing** (the zone to rest ending exactly at
  the end) where it keeps the limits, else **a descent** to the highest speed that ends safe,
  else the stop itself (at rest before the end, the motion climbs again).

The searches look at the states every :data:`COARSE` steps; a zone taken is checked at every
step (and made longer until it keeps the limits there). A pause or an abort stops by a zone
from the state it is in (the general quintic from (v, a) to rest, checked in the same way),
else at the end of the zone or cruise it is in (safe: a stop exists there).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from functools import cached_property

import numpy as np

from scaractl.motion.compiled import kernel
from scaractl.motion.profiles.jerk_points import (JERK_SHARE, S, STEP, JerkPoints, _bounds,
                                                  _cursor, made_once)
from scaractl.motion.profiles.quintic import coefficients

#: The searches check a zone's states every COARSE steps (a zone taken: every step).
COARSE = 4
#: Bisections of a zone's target speed, of its duration and of a cruise's reach.
BISECTIONS = 8
#: A zone's duration is searched from its shortest up by this factor, then bisected.
GROW = 1.3
#: The longest zone tried [multiple of its shortest].
LONGEST = 200.0
#: A climb is taken where it raises the speed by at least this share.
CLIMB_GAIN = 0.01
#: The longest cruise between two tries of a climb [share of the section].
CRUISE = 1.0 / 16.0
#: The most zones and cruises of one motion (a piece this busy keeps its box).
MOST_PIECES = 600
#: A zone found in the searches and checked at every step is made longer by up to GROW in
#: this many steps where it must.
FINE_TRIES = 8
#: The most states a zone or a cruise is checked at (a longer one is not tried: 500 s).
MOST_STATES = 1_000_000
#: The peak speeds tried for the motion of one climb, a cruise and the landing (evenly up to
#: the highest the points allow).
PEAKS = 12


@kernel
def _piece_fits(c, T, n, P, L):
    """Whether the piece of coefficients ``c`` (6: s = c0 + c1 t + ... + c5 t^5) over ``T``
    [s] keeps every limit at ``n`` states evenly in time, both ends included: the joints' and
    the tool's (``P``, ``L``: the points' rates and the limits, as the sweep's kernels take
    them); none beyond the last point or backwards."""
    k = np.int64(0)
    last = P[S, P.shape[1] - 1]
    for i in range(n):
        t = T * i / (n - 1)
        s = c[0] + t * (c[1] + t * (c[2] + t * (c[3] + t * (c[4] + t * c[5]))))
        v = c[1] + t * (2.0 * c[2] + t * (3.0 * c[3] + t * (4.0 * c[4] + t * 5.0 * c[5])))
        a = 2.0 * c[2] + t * (6.0 * c[3] + t * (12.0 * c[4] + t * 20.0 * c[5]))
        j = 6.0 * c[3] + t * (24.0 * c[4] + t * 60.0 * c[5])
        if s > last * (1.0 + 1e-12) + 1e-9 or v < -1e-9 * max(1.0, abs(c[1])):
            return False
        k = _cursor(P, k, s)
        ok, a_lo, a_hi, u_lo, u_hi, rest = _bounds(s, v, a, k, P, L)
        if not ok or j < u_lo or j > u_hi:
            return False
    return True


def _bisected(good: float, bad: float, holds, steps: int = BISECTIONS) -> float:
    """The good end of a bracket after ``steps`` halvings: ``holds(good)``, not ``holds(bad)``
    (either may be the larger)."""
    for _ in range(steps):
        mid = 0.5 * (good + bad)
        if holds(mid):
            good = mid
        else:
            bad = mid
    return good


@dataclass(frozen=True, eq=False)
class ZonePoints:
    """A section's limits at its points for the quintic's zones: ``points`` (the jerk-limited
    sweep's: the joints' rates and limits), the zone factors ``k1``, ``k2``."""

    points: JerkPoints
    k1: float
    k2: float
    #: plans made: feed [mm/s] -> (T, coeffs) or None (a piece is tried, then planned)
    made: dict = field(default_factory=dict, compare=False, repr=False)
    #: the last stop's duration [s] at each speed (its log to 0.01): the next search's start
    hints: dict = field(default_factory=dict, compare=False, repr=False)
    #: the kernels' arrays at the last feed
    arrays: dict = field(default_factory=dict, compare=False, repr=False)

    #: What the planner reads of the points themselves: the section's length [mm], its own
    #: cap (its limits' box, for a motion the points do not give), the highest and lowest
    #: speeds [mm/s] they allow a cruise, and what sets the lowest ("j2 acceleration").
    SHARED = ("length", "box", "highest", "lowest", "reason")

    def __getattr__(self, name: str):
        if name in ZonePoints.SHARED:
            return getattr(self.points, name)
        raise AttributeError(name)

    # -- checks -------------------------------------------------------------------------------

    def _zone_fits(self, s0: float, v0: float, v1: float, T: float, feed: float,
                   every: int = COARSE) -> bool:
        """Whether the zone v0 -> v1 in ``T`` [s] from ``s0`` keeps every limit under ``feed``
        [mm/s]: its states every ``every`` steps, both ends included."""
        c = np.array(coefficients(T * (v0 + v1) / 2.0, T, v0, v1, s0=s0))
        return self._piece_fits(c, T, feed, T / (every * STEP))

    def _cruise_fits(self, s0: float, s1: float, v: float, feed: float) -> bool:
        """Whether a cruise at ``v`` from ``s0`` to ``s1`` keeps every limit (its states a
        step apart at most, and at most a quarter of the points' spacing)."""
        if not s1 > s0:
            return False
        apart = min(v * STEP, max(self.spacing, 1e-9) / 4.0)
        return self._piece_fits(np.array([s0, v, 0.0, 0.0, 0.0, 0.0]), (s1 - s0) / v, feed,
                                (s1 - s0) / apart)

    def _piece_fits(self, c: np.ndarray, T: float, feed: float, states: float) -> bool:
        """Whether the piece of coefficients ``c`` over ``T`` [s] keeps every limit under
        ``feed`` [mm/s] at ``states`` states evenly in time (rounded up; both ends, three at
        least); False where that is more than :data:`MOST_STATES`."""
        if not 0.0 < states <= MOST_STATES:
            return False
        return bool(_piece_fits(c, T, max(int(math.ceil(states)) + 1, 3), *self._given(feed)))

    @cached_property
    def spacing(self) -> float:
        """The points' least spacing [mm]."""
        return float(np.min(np.diff(self.points.s)))

    def _given(self, feed: float) -> tuple:
        """The kernels' arrays under ``feed`` [mm/s] (the last feed's kept)."""
        if self.arrays.get("feed") != feed:
            self.arrays.update(feed=feed, given=self.points._given(feed))
        return self.arrays["given"]

    def _paper(self, v0: float, v1: float) -> float:
        """The shortest zone v0 -> v1 that the paper's rate and its jerk rule allow [s]."""
        p, dv = self.points, abs(v1 - v0)
        rate = self.k1 * p.accel if v1 > v0 else self.k2 * p.decel
        return max(2.0 * dv / rate, math.sqrt(6.0 * dv / (JERK_SHARE * p.jerk)), 1e-9)

    def _shortest(self, s0: float, v0: float, v1: float, feed: float,
                  longest: float = math.inf, refine: bool = True,
                  guess: float = 0.0) -> float | None:
        """The shortest duration [s] of a zone v0 -> v1 from ``s0`` that keeps every limit, at
        most ``longest`` (to the bisections' precision; without ``refine``, to a factor of
        :data:`GROW`), searched from ``guess`` (down or up by GROW) where it is given; None
        where none does."""
        paper = self._paper(v0, v1)
        longest = min(longest, LONGEST * paper)
        if paper > longest:
            return None
        T = min(max(paper, guess), longest)
        lo = 0.0                                   # (a duration known not to fit, or 0)
        if self._zone_fits(s0, v0, v1, T, feed):
            while T > paper:                       # down from the guess
                shorter = max(T / GROW, paper)
                if not self._zone_fits(s0, v0, v1, shorter, feed):
                    lo = shorter
                    break
                T = shorter
        else:
            while True:                            # up
                if T >= longest:
                    return None
                lo, T = T, min(T * GROW, longest)
                if self._zone_fits(s0, v0, v1, T, feed):
                    break
        if lo == 0.0 or not refine:
            return T
        return _bisected(T, lo, lambda x: self._zone_fits(s0, v0, v1, x, feed))

    def _fine(self, s0: float, v0: float, v1: float, T: float, feed: float) -> float | None:
        """The zone v0 -> v1 found in the searches (``T`` [s]) checked at every step: ``T``, or
        a little longer (up to GROW times) where that keeps every limit there; else None."""
        for _ in range(FINE_TRIES):
            if self._zone_fits(s0, v0, v1, T, feed, 1):
                return T
            T *= GROW ** (1.0 / FINE_TRIES)
        return None

    def _stop(self, s: float, v: float, feed: float, refine: bool = False) -> float | None:
        """The duration [s] of a zone to rest from cruise (``s``, ``v``) that keeps every limit
        and stands at or before the end (with ``refine`` the shortest; None: the state is not
        safe). The last stop found at about that speed is tried first."""
        if v <= 0.0:
            return 0.0
        longest = 2.0 * (self.length - s) / v
        key = round(math.log(v), 2)
        guess = self.hints.get(key, 0.0)
        T = None
        if 0.0 < guess <= longest and not refine:
            T = guess if self._zone_fits(s, v, 0.0, guess, feed) else None
        if T is None:
            T = self._shortest(s, v, 0.0, feed, longest, refine, guess)
        if T is not None:
            self.hints[key] = T
        return T

    def _safe(self, s: float, v: float, feed: float) -> bool:
        return self._stop(s, v, feed) is not None

    def _landing(self, s: float, v: float, feed: float, every: int = COARSE) -> float | None:
        """The duration [s] of the zone from cruise (``s``, ``v``) to rest exactly at the end,
        where it keeps every limit (its states every ``every`` steps); else None."""
        T = 2.0 * (self.length - s) / v
        if (T < self._paper(v, 0.0) * (1.0 - 1e-12)
                or not self._zone_fits(s, v, 0.0, T, feed, every)):
            return None
        return T

    # -- the motion ---------------------------------------------------------------------------

    def _zone_to(self, s: float, v: float, top: float, feed: float, up: bool):
        """The zone from cruise (s, v) to the highest speed (``up``: at most ``top``; else
        below ``v``) that keeps every limit and ends safe: (v1, T), or None."""
        last = [0.0, 0.0]                     # the last zone found: its speed change, duration

        def works(v1, refine=False):
            guess = last[1] * math.sqrt(abs(v1 - v) / last[0]) if last[0] > 0 else 0.0
            T = self._shortest(s, v, v1, feed, refine=refine, guess=guess)
            if T is None:
                return None
            last[:] = abs(v1 - v), T
            return T if self._safe(s + T * (v + v1) / 2.0, v1, feed) else None

        best = (top, works(top)) if up else (None, None)
        if best[1] is None:
            best = None, None
            lo, hi = (v, top) if up else (0.0, v)
            for _ in range(BISECTIONS):
                mid = 0.5 * (lo + hi)
                T = works(mid)
                if T is None:
                    hi = mid
                else:
                    lo, best = mid, (mid, T)
        speed, T = best
        if speed is None or (up and speed < v * (1.0 + CLIMB_GAIN)):
            return None
        return speed, works(speed, True) or T          # (the shortest, where it ends safe)

    def _cruise_end(self, s: float, v: float, feed: float) -> float:
        """Where a cruise at ``v`` from ``s`` ends: the farthest point, at most :data:`CRUISE`
        of the section on, to which it keeps every limit and after which the state is safe
        (bisected; ``s`` where none is farther)."""
        end = min(self.length, s + CRUISE * self.length)
        if self._cruise_fits(s, end, v, feed) and self._safe(end, v, feed):
            return end
        return _bisected(s, end, lambda x: self._cruise_fits(s, x, v, feed)
                         and self._safe(x, v, feed))

    def _plan(self, feed: float, start: float = 0.0):
        """The motion from rest to rest over the section under ``feed`` [mm/s] as arrays
        (T, coeffs), the end reached exactly: the faster of :meth:`_ladder` and
        :meth:`_single`; None where the points give neither."""
        found = [x for x in (self._ladder(feed, start), self._single(feed, start))
                 if x is not None]
        return min(found, key=lambda x: float(np.sum(x[0]))) if found else None

    def _single(self, feed: float, start: float = 0.0):
        """The fastest motion of one climb, a cruise and the landing (as the box plans it),
        over :data:`PEAKS` peak speeds up to the highest: (T, coeffs), or None."""
        end, best = self.length, None
        top = min(feed, self.highest)
        for peak in np.linspace(top, top / PEAKS, PEAKS).tolist():
            T1 = self._shortest(start, 0.0, peak, feed)
            T1 = None if T1 is None else self._fine(start, 0.0, peak, T1, feed)
            if T1 is None:
                continue
            s1 = start + T1 * peak / 2.0
            if s1 >= end:
                continue
            reach = self._reach(s1, peak, feed)
            starts = np.linspace(s1, reach, 17)
            fits = [self._landing(x, peak, feed) is not None for x in starts.tolist()]
            if not any(fits):
                continue
            i = len(fits) - 1 - fits[::-1].index(True)
            lo = float(starts[i])
            if i + 1 < len(starts):                  # the latest start that lands
                lo = _bisected(lo, float(starts[i + 1]),
                               lambda x: self._landing(x, peak, feed) is not None)
            T3 = self._landing(lo, peak, feed, 1)
            if T3 is None:
                continue
            total = T1 + (lo - s1) / peak + T3
            if best is None or total < best[0]:
                best = total, [(T1, coefficients(s1 - start, T1, 0.0, peak, s0=start)),
                               ((lo - s1) / peak, (s1, peak, 0.0, 0.0, 0.0, 0.0)),
                               (T3, coefficients(end - lo, T3, peak, 0.0, s0=lo))]
        if best is None:
            return None
        pieces = [(T, c) for T, c in best[1] if T > 0.0]
        return np.array([T for T, _ in pieces]), np.array([c for _, c in pieces], dtype=float)

    def _reach(self, s: float, v: float, feed: float) -> float:
        """How far [mm] a cruise at ``v`` from ``s`` keeps every limit (bisected; the end at
        most)."""
        if self._cruise_fits(s, self.length, v, feed):
            return self.length
        return _bisected(s, self.length, lambda x: self._cruise_fits(s, x, v, feed),
                         BISECTIONS + 4)

    def _ladder(self, feed: float, start: float = 0.0):
        """The motion of climbs, cruises and descents (the module's), as arrays (T, coeffs),
        or None."""
        end = self.length
        top = min(feed, self.highest)
        s, v, rested = start, 0.0, -1.0
        T_out, c_out = [], []

        def zone(v1, T):
            """The zone v -> v1 in about T, checked at every step: False where it does not
            keep the limits there."""
            nonlocal s, v
            T = self._fine(s, v, v1, T, feed)
            if T is None:
                return False
            h = T * (v + v1) / 2.0
            T_out.append(T)
            c_out.append(coefficients(h, T, v, v1, s0=s))
            s, v = s + h, v1
            return True

        while len(T_out) < MOST_PIECES:
            if v <= 0.0:
                if s <= rested or end - s <= 1e-9 * end:
                    return None                 # at rest again where it stood: stuck
                rested = s
            climb = self._zone_to(s, v, top, feed, True) if v < top * (1 - CLIMB_GAIN) else None
            if climb is not None:
                if not zone(*climb):
                    return None
                continue
            if v <= 0.0:
                return None                     # no zone from rest keeps the limits
            farther = self._cruise_end(s, v, feed)
            if farther > s + 1e-9 * end:
                T_out.append((farther - s) / v)
                c_out.append((s, v, 0.0, 0.0, 0.0, 0.0))
                s = farther
                continue
            T = self._landing(s, v, feed)
            T = None if T is None else self._landing(s, v, feed, 1)
            if T is not None:
                T_out.append(T)
                c_out.append(coefficients(end - s, T, v, 0.0, s0=s))
                return np.array(T_out), np.array(c_out, dtype=float)
            down = self._zone_to(s, v, top, feed, False)
            if down is not None:
                if not zone(*down):
                    return None
                continue
            T = self._stop(s, v, feed, refine=True)
            if T is None:
                return None
            if not zone(0.0, T):
                return None
        return None

    # -- what the planner asks ----------------------------------------------------------------

    def plan(self, length: float, v0: float, a0: float, feed: float, s0: float = 0.0):
        """The pieces ``[(T, coeffs)]`` of the motion from rest with ``length`` [mm] of the
        section to go (``s0`` along the path there) to rest at its end under ``feed`` [mm/s];
        None from a moving state, or where the points give none."""
        start = self.length - length
        if v0 != 0.0 or a0 != 0.0 or not 0.0 <= start < self.length:
            return None
        return made_once(self.made, (start, feed), lambda: self._plan(feed, start), s0 - start)

    def duration(self, feed: float) -> float:
        """The duration [s] of the motion from rest to rest under ``feed`` [mm/s] (inf where
        the points give none)."""
        planned = self.plan(self.length, 0.0, 0.0, feed)
        return math.inf if planned is None else sum(T for T, _ in planned)

    def _zone_stop(self, s: float, v: float, a: float, feed: float, s0: float):
        """The shortest zone to rest from (``s``, v, a) (the general quintic, its speed the
        cubic from (v, a) to (0, 0)) that keeps every limit at every step and stands within the
        section, searched up from the paper's duration: its pieces (positions from ``s0``), or
        None."""
        def stop(T):
            h = T * (v / 2.0 + a * T / 12.0)
            if not 0.0 < h <= (self.length - s) * (1.0 + 1e-12):
                return None
            c = np.array(coefficients(h, T, v, 0.0, a, 0.0, s0=s))
            return c if self._piece_fits(c, T, feed, T / STEP) else None

        lo, T = 0.0, self._paper(v, 0.0)
        longest = LONGEST * T
        while T <= longest and T * (v / 2.0 + a * T / 12.0) <= self.length - s:
            if stop(T) is not None:
                if lo:                                        # the shortest, bisected
                    T = _bisected(T, lo, lambda x: stop(x) is not None)
                c = stop(T)
                c[0] += s0 - s
                return [(T, c)]
            lo, T = T, T * GROW
        return None

    def stop_pieces(self, length: float, v: float, a: float, s0: float = 0.0):
        """The pieces of a stop from (v, a) with ``length`` [mm] of the section to go (``s0``
        along it): the shorter of the shortest zone to rest from there (the general quintic
        from (v, a), its speed the cubic from (v, a) to (0, 0)) and the jerk-limited sweep's
        stop from there (a zone under way brakes sooner so: its acceleration falls at the
        jerk's limit first), each where it keeps every limit at every step and stands within
        the section; else the rest of the plan's zone or cruise it is in, then the shortest
        zone to rest from where that ends (safe: one is there); None where none is found."""
        from scaractl.motion.profiles.profile import shift

        s = self.length - length
        feed = next(iter(self.made), (0.0, self.highest))[1]
        if v <= 0.0 and a <= 0.0:
            return []
        found = [x for x in (self._zone_stop(s, v, a, feed, s0),
                             self.points.stop_pieces(length, v, a, s0)) if x]
        if found:
            return min(found, key=lambda pieces: sum(T for T, _ in pieces))
        planned = next(iter(self.made.values()), None)
        if planned is None:
            return None
        times, coeffs = planned
        k = int(np.searchsorted(coeffs[:, 0], s, side="right")) - 1
        if k < 0:
            return None
        c, T = coeffs[k], float(times[k])
        lo = _bisected(0.0, T, lambda x: np.polynomial.polynomial.polyval(x, c) <= s,
                       50)                       # the time within that piece at s
        rest = shift(c, lo)
        pieces = [(T - lo, rest)]
        end = float(np.polynomial.polynomial.polyval(T - lo, rest))
        speed = float(np.polynomial.polynomial.polyval(T - lo, np.polynomial.polynomial.polyder(
            rest)))
        if speed > 1e-9 * max(1.0, speed):
            stop = self._stop(end, speed, feed, refine=True)
            stop = None if stop is None else self._fine(end, speed, 0.0, stop, feed)
            if stop is None:
                return None
            pieces.append((stop, np.array(coefficients(stop * speed / 2.0, stop, speed, 0.0,
                                                       s0=end))))
        return [(T, np.concatenate([[c[0] + s0 - s], c[1:]])) for T, c in pieces]

