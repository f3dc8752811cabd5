"""The S-curve under a section's limits point by point: a jerk-limited sweep along a path
whose joints bind (docs/motion.md, "The S-curve at points").

Along a Cartesian section every joint moves as y_s v (speed), y_s a + y_ss v^2 (acceleration)
and y_s j + 3 y_ss v a + y_sss v^3 (jerk), with v, a, j the path's speed, acceleration and jerk
and y_s, y_ss, y_sss its derivatives by path length (:mod:`scaractl.motion.limits`, every
0.5 mm, linear between the points). At a state (s, v, a) the joints' and the tool centre
point's limits leave an interval of tangential accelerations and, for the next step, an
interval of jerks; both depend on the state, with signs: braking may cancel the curvature's
part of a joint's acceleration, and a tangential acceleration the coupling's part of its jerk.

The motion is made in steps of :data:`STEP` seconds, each at one jerk (a cubic in time):

- **the stop** from any state: the jerk as low as the limits allow until the acceleration
  reaches a share of the lowest they allow (:data:`SHARES_HELD`), then that acceleration
  followed, and the release (the jerk a^2 / 2v that brings speed and acceleration to zero
  together) once it needs :data:`RELEASE` of the highest jerk the limits allow; a state is
  *safe* where such a stop keeps every limit and stands still before the section's end;
- **the motion**: runs of steps at the highest jerk the limits allow (the acceleration held
  at its own highest), or, riding a boundary of the limits, at the last step's jerk, where
  the state they lead to is safe (a run keeps every limit on its way and leaves a safe stop);
  else one step at the highest safe jerk between the stop's and that one (:func:`_safest`),
  else the stop's; once the stop from the state stands at the section's end, the stop itself.

It is the discrete form of the time-optimal bang-bang control under a state constraint: the
motion is never braked before it must be, and each step keeps every limit at its start. The
joints are held within :data:`SPEED_SHARE`, :data:`ACCEL_SHARE` and :data:`JERK_SHARE` of their
limits at the steps, so that what changes within a step (the state, the rates between two
points) stays within them. The stop lands within :data:`LANDING` of the section's end; the
motion is scaled by the ratio in space (time kept), so the end is reached exactly.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from functools import cached_property

import numpy as np

from scaractl.motion.compiled import kernel, part

#: The shares of each joint's speed, acceleration and jerk limit (and of the TCP's) the
#: steps hold.
SPEED_SHARE, ACCEL_SHARE, JERK_SHARE = 0.999, 0.99, 0.97
#: A step [s].
STEP = 5e-4
#: How far ahead [s at the state's speed] the limits beyond a junction of pieces hold (a
#: step's length at most).
REACH = 5e-4
#: The share of the highest jerk at which the stop releases its deceleration, and the share of
#: that at which the release begins (the fall aims at the first; a margin for the state's
#: change within a step).
RELEASE, RELEASE_FROM = 0.9, 0.9
#: The shares of the lowest acceleration the limits allow that the stop holds, tried in turn:
#: the whole (the fastest stop) or, where following it as the state changes needs more jerk than
#: the limits leave, less.
SHARES_HELD = (0.995, 0.8)
#: Bisection steps for the highest safe jerk of a step.
BISECTIONS = 6
#: Riding a boundary: the share of the way from the last step's jerk to the highest tried next.
RIDE = 0.1
#: The most steps at the last step's jerk taken at once, riding a boundary.
MOST_RIDE = 64
#: The most steps on the stop's jerk, where no higher one was safe, before one is sought again.
MOST_WAIT = 8
#: The most steps at the highest jerk taken at once (before the stop from their end is tried).
MOST_RUN = 64
#: How far short of the end [share of the path to it] the stop may stand: the motion is then
#: the stop, scaled to end there (its limits by as much, at most).
LANDING = 1e-7
#: The most steps of a section's motion and of a stop (bounds: each ends when it stands still;
#: 1 000 s and 50 s), and of all the stops a motion tries (some 0.5 s of CPU; the diagonal of
#: ``bench --toppra`` tries 0.74 million).
MOST_STEPS, STOP_STEPS, MOST_WORK = 2_000_000, 100_000, 10_000_000


#: The rows of the points' array the kernels take (:attr:`JerkPoints.points`): s, then each
#: joint's dy/ds, d2y/ds2 and d3y/ds3, then kappa and |d(kappa n)/ds|.
S, Q1, Q2, Q3, KAPPA, R3 = 0, 1, 5, 9, 13, 14
#: The row of the limits' array (:meth:`JerkPoints.limits_at`) that holds the TCP's: feed,
#: ACCEL, DECEL, JERK (rows 0 to 2: the joints' speed, acceleration and jerk).
TCP = 3


@part
def _cursor(P, k, s):
    """The index k of the points' interval that holds ``s`` (from the guess ``k``)."""
    n = P.shape[1]
    while k < n - 2 and P[S, k + 1] <= s:
        k += 1
    while k > 0 and P[S, k] > s:
        k -= 1
    return k


@kernel
def _within(k, w, v, a, P, L, a_lo, a_hi, u_lo, u_hi, rest):
    """The bounds ``(ok, a_lo, a_hi, u_lo, u_hi, rest)`` narrowed by the TCP's and the joints'
    limits at speed ``v`` and acceleration ``a`` where the rates are those of the points'
    interval ``k`` at the share ``w`` of it."""
    v2 = v * v
    kap = P[KAPPA, k] + w * (P[KAPPA, k + 1] - P[KAPPA, k])
    third = P[R3, k] + w * (P[R3, k + 1] - P[R3, k])
    normal = kap * v2
    if v > L[TCP, 0] or normal > L[TCP, 1] or normal > L[TCP, 2]:
        return False, a_lo, a_hi, u_lo, u_hi, rest
    a_hi = min(a_hi, math.sqrt(L[TCP, 1] * L[TCP, 1] - normal * normal))
    a_lo = max(a_lo, -math.sqrt(L[TCP, 2] * L[TCP, 2] - normal * normal))
    room = L[TCP, 3] - 3.0 * kap * v * abs(a) - third * v2 * v
    if room < 0.0:
        return False, a_lo, a_hi, u_lo, u_hi, rest
    u_lo, u_hi = max(u_lo, -room), min(u_hi, room)
    for j in range(4):
        d1 = P[Q1 + j, k] + w * (P[Q1 + j, k + 1] - P[Q1 + j, k])
        d2 = P[Q2 + j, k] + w * (P[Q2 + j, k + 1] - P[Q2 + j, k])
        d3 = P[Q3 + j, k] + w * (P[Q3 + j, k + 1] - P[Q3 + j, k])
        curve = d2 * v2
        coupled = 3.0 * d2 * v * a + d3 * v2 * v
        if abs(d1) * v > L[0, j]:
            return False, a_lo, a_hi, u_lo, u_hi, rest
        elif abs(d1) > 1e-12:
            lo, hi = (-L[1, j] - curve) / d1, (L[1, j] - curve) / d1
            if d1 < 0.0:
                lo, hi = hi, lo
            a_lo, a_hi = max(a_lo, lo), min(a_hi, hi)
            lo, hi = (-L[2, j] - coupled) / d1, (L[2, j] - coupled) / d1
            if d1 < 0.0:
                lo, hi = hi, lo
            u_lo, u_hi = max(u_lo, lo), min(u_hi, hi)
            rest = min(rest, L[2, j] / abs(d1))
        elif abs(curve) > L[1, j] or abs(coupled) > L[2, j]:
            return False, a_lo, a_hi, u_lo, u_hi, rest
    return True, a_lo, a_hi, u_lo, u_hi, rest


@kernel
def _bounds(s, v, a, k, P, L):
    """The limits at state (s, v, a) (the points' interval ``k`` holding s): ``(ok, a_lo, a_hi,
    u_lo, u_hi, rest)`` (rest: the highest jerk at rest there), ok False where the speed or the
    acceleration is beyond them or no jerk keeps them. ``P``: the points' rates (rows
    :data:`S` ... :data:`R3`); ``L`` (4, 4): the joints' speed, acceleration and jerk (shares
    taken), then the TCP's feed, ACCEL, DECEL, JERK. Where a step from the state may reach a
    junction of pieces (two points at one s: a chain's, whose rates of curvature may step
    there), the limits at the junction's far side hold as well."""
    h = P[S, k + 1] - P[S, k]
    w = (s - P[S, k]) / h if h > 0.0 else 0.0
    w = min(max(w, 0.0), 1.0)
    ok, a_lo, a_hi, u_lo, u_hi, rest = _within(k, w, v, a, P, L, -math.inf, math.inf,
                                               -math.inf, math.inf, L[TCP, 3])
    n = P.shape[1]
    reach = s + v * REACH + abs(a) * REACH * REACH
    m = k + 1
    while ok and m + 1 < n and P[S, m] <= reach:
        if P[S, m + 1] == P[S, m]:             # (a junction: its far side's rates)
            ok, a_lo, a_hi, u_lo, u_hi, rest = _within(m + 1, 0.0, v, a, P, L, a_lo, a_hi,
                                                       u_lo, u_hi, rest)
        m += 1
    ok = ok and a_lo <= a_hi and u_lo <= u_hi and a_lo <= a <= a_hi
    return ok, a_lo, a_hi, u_lo, u_hi, rest


@part
def _advance(s, v, a, u, dt):
    """The state after ``dt`` [s] at jerk ``u``."""
    return (s + dt * (v + dt * (a / 2.0 + dt * u / 6.0)), v + dt * (a + dt * u / 2.0),
            a + dt * u)


@part
def _stop_jerk(v, a, a_lo, u_lo, u_hi, rest, dt, beta):
    """The stop's jerk at state (v, a) and whether it releases (brings v and a to zero
    together, at a^2 / 2v). Before that, the acceleration falls at the lowest jerk to the
    deceleration the limits allow, or to the a_m from which the release at RELEASE of the
    highest jerk ends at rest: from (v, a) down at j1, up at j2,
    a_m^2 (1 / 2 j1 + 1 / 2 j2) = v + a^2 / 2 j1."""
    up = RELEASE * min(u_hi, rest)        # (the release ends at rest: its jerk there too)
    if a < 0.0 and v > 0.0:
        release = a * a / (2.0 * v)
        if release >= RELEASE_FROM * up:   # (the fall below aims at up itself)
            return release, True
    down = max(-u_lo, 1e-300)
    floor = beta * a_lo                      # (a_lo < 0: inside it by the share beta)
    if up > 0.0:
        floor = max(floor, -math.sqrt((max(v, 0.0) + a * a / (2.0 * down))
                                      / (0.5 / down + 0.5 / up)))
    return min(max((floor - a) / dt, u_lo), u_hi), False


@part
def _stop_at(s, v, a, k, end, dt, beta, P, L, out):
    """The stop from state (s, v, a), holding the share ``beta`` of the lowest acceleration:
    (safe, where it stands [mm], its steps); safe where it keeps every limit and stands at or
    before ``end``. Its steps (T, s, v, a, jerk) go into the rows of ``out`` where it has any
    (none: not kept; too few: not safe)."""
    for m in range(STOP_STEPS):
        if v <= 0.0 and a <= 0.0:
            return s <= end, s, m
        k = _cursor(P, k, s)
        ok, a_lo, a_hi, u_lo, u_hi, rest = _bounds(s, v, a, k, P, L)
        if not ok:
            return False, s, m
        u, release = _stop_jerk(v, a, a_lo, u_lo, u_hi, rest, dt, beta)
        if release and u > u_hi:
            return False, s, m
        step = -a / u if release and a + u * dt >= 0.0 else dt    # the last: it stands still
        if out.shape[0] > 0:
            if m == out.shape[0]:
                return False, s, m
            out[m, 0], out[m, 1], out[m, 2], out[m, 3], out[m, 4] = step, s, v, a, u
        s, v, a = _advance(s, v, a, u, step)
        if step < dt:                          # (at rest: v within rounding of zero)
            return s <= end, s, m + 1
        if s > end or v < 0.0:
            return False, s, m + 1
    return False, s, STOP_STEPS


@kernel
def _stop(s, v, a, k, end, dt, first, P, L, work, out):
    """The stop from state (s, v, a) that is safe, at a share of the lowest acceleration in
    :data:`SHARES_HELD` that keeps every limit (``first`` tried first: the last state's):
    (safe, where it stands [mm], the share, its steps, into ``out`` as :func:`_stop_at` puts
    them); the steps it took to find out added to ``work[0]``."""
    there, steps = s, 0
    for i in range(len(SHARES_HELD) + 1):
        beta = first if i == 0 else SHARES_HELD[i - 1]
        if i > 0 and beta == first:
            continue
        good, there, steps = _stop_at(s, v, a, k, end, dt, beta, P, L, out)
        work[0] += steps
        if good:
            return True, there, beta, steps
    return False, there, first, steps


@part
def _run(s, v, a, k, steps, steady, dt, P, L, out_u):
    """``steps`` steps from (s, v, a), each at the highest jerk the limits allow there (the
    acceleration held at its own highest), or all at the jerk ``steady`` (not NaN), their
    jerks into ``out_u``: (ok, s, v, a, k) after them, ok False where a step starts beyond
    the limits (or its steady jerk is)."""
    for i in range(steps):
        k = _cursor(P, k, s)
        ok, a_lo, a_hi, u_lo, u_hi, rest = _bounds(s, v, a, k, P, L)
        if not ok:
            return False, s, v, a, k
        if steady == steady:
            if not u_lo <= steady <= u_hi:
                return False, s, v, a, k
            u = steady
        else:
            u = min(u_hi, max((a_hi - a) / dt, u_lo))
        out_u[i] = u
        s, v, a = _advance(s, v, a, u, dt)
    return True, s, v, a, k


@kernel
def _safe_run(s, v, a, k, steps, steady, beta, end, dt, P, L, work, out_u, none):
    """A run of :func:`_run` and the stop from where it ends (tried at ``beta`` first; its
    steps put ``none``: an empty array): (safe, where that stop stands, its share)."""
    ok, s1, v1, a1, k1 = _run(s, v, a, k, steps, steady, dt, P, L, out_u)
    if not ok:
        return False, s1, beta
    ok, there, held, _ = _stop(s1, v1, a1, k1, end, dt, beta, P, L, work, none)
    return ok, there, held


@part
def _put(rows, m, step, s, v, a, u):
    """Step ``m`` (``step`` [s] at jerk ``u`` from (s, v, a)) into the motion's ``rows``, grown
    twice as long where full: (rows, m + 1)."""
    if m == rows.shape[0]:
        grown = np.empty((2 * m, 5))
        for i in range(m):                 # (loops: slices compile some seconds longer)
            for c in range(5):
                grown[i, c] = rows[i, c]
        rows = grown
    rows[m, 0], rows[m, 1], rows[m, 2], rows[m, 3], rows[m, 4] = step, s, v, a, u
    return rows, m + 1


@part
def _safest(s, v, a, k, lo, hi, guess, held, end, close, dt, P, L, work, none):
    """The highest jerk of one step from (s, v, a) whose state is safe, between ``lo`` (safe)
    and ``hi`` (not): ``guess`` (the last step's) and a little above it first, where the
    motion rides a boundary of the limits, then :data:`BISECTIONS` halvings; where the stop
    from ``hi`` stands beyond the end (the motion's own stop begins), on until the stop stands
    within ``close`` [mm] of the end. (jerk, where its stop stands, its share held, found)."""
    found, standing, beyond = False, s, False
    phase = 0 if lo < guess < hi else 2      # 0: the guess, 1: a little above it, 2: halvings
    halvings = 0
    while True:
        if phase == 0:
            u = guess
        elif phase == 1:
            u = lo + RIDE * (hi - lo)
        else:
            if halvings >= 4 * BISECTIONS or (
                    halvings >= BISECTIONS and not (beyond and found and end - standing > close)):
                break
            u = 0.5 * (lo + hi)
            halvings += 1
        s1, v1, a1 = _advance(s, v, a, u, dt)
        good, there, beta, _ = _stop(s1, v1, a1, k, end, dt, held, P, L, work, none)
        if phase == 1:
            if good:
                return u, there, beta, True
            if there <= end:
                return lo, standing, held, True
            hi, beyond = u, True
        elif good:
            lo, standing, held, found = u, there, beta, True
        else:
            hi, beyond = u, there > end
        phase = 1 if phase == 0 and good else 2
    return lo, standing, held, found


@kernel
def _motion(s0, v0, a0, end, dt, P, L):
    """The motion from (s0, v0, a0) to rest at ``end``: (its steps (m, 5): T, s, v, a, jerk;
    m; where it stands); m = -1 where no motion from that state keeps the limits.

    Steps are taken in runs whose end state is safe (a run keeps every limit on its way and
    leaves a safe stop): at the highest jerk, or, riding a boundary, at the last step's jerk;
    a run that is safe is followed by one twice as long (:data:`MOST_RUN` at most), one that
    is not by a single step. A single step takes the highest safe jerk (:func:`_safest`), else
    the stop's; once the stop stands at the end, the stop itself."""
    rows = np.empty((1024, 5))
    run_u = np.empty(MOST_RUN)
    m = 0
    s, v, a = s0, v0, a0
    k = _cursor(P, np.int64(0), s)     # (an int64, not a literal: one compiled signature)
    close = LANDING * (end - s0)       # the stop stands at the end
    work = np.zeros(1)                 # the steps of the stops tried
    none = np.empty((0, 5))            # where the stops tried put their steps: nowhere
    safe, standing, beta, _ = _stop(s, v, a, k, end, dt, SHARES_HELD[0], P, L, work, none)
    if not safe:
        return rows, -1, s
    run, ride, u_last = np.int64(1), np.int64(0), 0.0   # ride: the steady run's length
    rested = -math.inf                 # where it last came to rest before the end
    wait = waiting = 0                 # steps on the stop before a higher jerk is sought again
    for _ in range(MOST_STEPS):
        if work[0] > MOST_WORK:            # a piece this costly keeps its box
            return rows, -1, s
        if v <= 0.0 and a <= 0.0 and m > 0:
            if end - s <= close:
                return rows, m, s
            if s <= rested:                    # at rest again, where it stood: stuck
                return rows, -1, s
            v, a, standing, beta, rested = 0.0, 0.0, s, SHARES_HELD[0], s   # at rest: on
        k = _cursor(P, k, s)
        ok, a_lo, a_hi, u_lo, u_hi, rest = _bounds(s, v, a, k, P, L)
        if not ok:
            return rows, -1, s
        u_stop, release = _stop_jerk(v, a, a_lo, u_lo, u_hi, rest, dt, beta)
        following = end - standing <= close
        count, step, stopping = 1, dt, True   # steps now (their jerks in run_u): the stop's
        run_u[0] = u_stop
        if waiting > 0:                     # (no safe jerk above the stop's lately: on it)
            waiting -= 1
        elif not following:
            # the highest jerk for ``run`` steps; riding a boundary, the last step's for ``ride``
            count = run
            ok, there, held = _safe_run(s, v, a, k, count, math.nan, beta, end, dt, P, L, work,
                                        run_u, none)
            if not ok and run > 1:                   # one step at a time from here
                run = 1
                continue
            if not ok and ride > 1:
                count = ride
                ok, there, held = _safe_run(s, v, a, k, count, u_last, beta, end, dt, P, L,
                                            work, run_u, none)
                ride = min(2 * ride, MOST_RIDE) if ok else 0
            elif ok:
                run = min(2 * run, MOST_RUN)
            if not ok:                               # one step at the highest safe jerk
                count = 1
                top = min(u_hi, max((a_hi - a) / dt, u_lo))
                u, there, held, ok = _safest(s, v, a, k, u_stop, top, u_last, beta, end,
                                             close, dt, P, L, work, none)
                if ok:
                    run_u[0], ride, wait = u, 2, 0
                else:                                # else the stop's
                    run_u[0] = u_stop
                    wait = min(2 * wait + 1, MOST_WAIT)
                    waiting = wait
            if ok:
                standing, beta, stopping = there, held, False
        if stopping and release and a + u_stop * dt >= 0.0:
            step = -a / u_stop                         # it stands still within this step
        for i in range(count):
            last = step if i == count - 1 else dt
            rows, m = _put(rows, m, last, s, v, a, run_u[i])
            s, v, a = _advance(s, v, a, run_u[i], last)
        u_last = run_u[count - 1]
        if stopping:
            ride = 0
        if step < dt:
            return rows, m, s
    return rows, -1, s


@dataclass(frozen=True, eq=False)
class JerkPoints:
    """A section's limits at its points for the jerk-limited sweep: ``s`` (n,) [mm from its
    start], the joints' signed rates ``q1``, ``q2``, ``q3`` (4, n) [deg/mm, deg/mm^2, deg/mm^3;
    j3 mm/mm...], the TCP's curvature ``kappa`` (n,) [1/mm] and |d(kappa n)/ds| ``r3`` (n,)
    [1/mm^2], the joints' ``limits`` (3, 4) (speed, acceleration, jerk, shares taken) and the
    TCP's ``accel``, ``decel`` [mm/s^2] and ``jerk`` [mm/s^3]. ``highest``, ``lowest``: the
    highest and lowest speed [mm/s] the points allow at rest acceleration (the jerk's room
    left: y_sss v^3 within the limit); ``reason``: what sets the lowest."""

    s: np.ndarray
    q1: np.ndarray
    q2: np.ndarray
    q3: np.ndarray
    kappa: np.ndarray
    r3: np.ndarray
    limits: np.ndarray
    accel: float
    decel: float
    jerk: float
    highest: float
    lowest: float
    reason: str = ""
    #: the section's own cap [mm/s] (its limits' box), for a motion the sweep does not find
    box: float = math.inf
    #: plans made: (length, v0, a0, feed) -> their pieces (a piece is tried, then planned)
    made: dict = field(default_factory=dict, compare=False, repr=False)

    @property
    def length(self) -> float:
        return float(self.s[-1])

    @cached_property
    def points(self) -> np.ndarray:
        """The points' rates as the kernels take them (15, n): the rows :data:`S` ...
        :data:`R3`."""
        return np.vstack([self.s, self.q1, self.q2, self.q3, self.kappa, self.r3])

    def _given(self, feed: float) -> tuple:
        """The kernels' arrays: the points' rates, and the joints' limits with the TCP's
        (``feed`` [mm/s], ACCEL, DECEL, JERK at its share)."""
        return self.points, np.vstack([self.limits, [feed, self.accel, self.decel,
                                                     JERK_SHARE * self.jerk]])

    def plan(self, length: float, v0: float, a0: float, feed: float, s0: float = 0.0):
        """The pieces ``[(T, coeffs)]`` of the motion from (v0, a0) with ``length`` [mm] of the
        section to go (``s0`` along it) to rest at its end under ``feed`` [mm/s], the end
        reached exactly; None where no motion from that state keeps the limits."""
        if length <= 0.0:
            return [] if v0 == 0.0 and a0 == 0.0 else None
        return made_once(self.made, (length, v0, a0, feed),
                         lambda: self._plan(length, v0, a0, feed), s0)

    def duration(self, feed: float) -> float:
        """The duration [s] of the motion from rest to rest under ``feed`` [mm/s] (inf where
        the sweep finds none)."""
        planned = self.plan(self.length, 0.0, 0.0, feed)
        return math.inf if planned is None else sum(T for T, _ in planned)

    def _plan(self, length: float, v0: float, a0: float, feed: float):
        """:meth:`plan` from s0 = 0, as arrays (T, coeffs), or None."""
        start = self.length - length
        rows, m, stands = _motion(float(start), float(v0), float(a0), self.length, STEP,
                                  *self._given(feed))
        covered = stands - start
        if m < 0 or covered < length * (1.0 - LANDING):
            return None
        T, coeffs = _pieces(rows[:m], start)
        f = length / covered
        coeffs[:, 0] *= f
        coeffs[:, 1:] *= f
        return T, coeffs

    def stop_pieces(self, length: float, v: float, a: float, s0: float = 0.0):
        """The pieces of the stop from (v, a) with ``length`` [mm] of the section to go (``s0``
        along it): the hardest the points allow (the one the motion keeps safe); None where
        it does not stand within the section or keep the limits."""
        start = self.length - length
        out = np.empty((STOP_STEPS, 5))
        good, _, _, m = _stop(float(start), float(v), float(a), 0, self.length, STEP,
                              SHARES_HELD[0], *self._given(max(v, self.highest)), np.zeros(1),
                              out)
        if not good:
            return None
        T, coeffs = _pieces(out[:m], start)
        coeffs[:, 0] += s0
        return list(zip(T.tolist(), coeffs))


def made_once(made: dict, key, make, s0: float):
    """The pieces ``[(T, coeffs)]`` of the plan ``make()`` gives as arrays (T, coeffs), or None,
    made once for ``key`` (``made`` keeps the last: a piece is tried, then planned), ``s0``
    [mm] added to their positions."""
    if key not in made:
        made.clear()
        made[key] = make()
    planned = made[key]
    if planned is None:
        return None
    T, coeffs = planned
    coeffs = coeffs.copy()
    coeffs[:, 0] += s0
    return list(zip(T.tolist(), coeffs))


def _pieces(rows: np.ndarray, start: float) -> tuple:
    """The durations and coefficients (T (m,), coeffs (m, 6)) of the kernels' steps ``rows``
    (m, 5: T, s, v, a, jerk), s from ``start``."""
    T, s, v, a, u = rows.T
    return T.copy(), np.column_stack([s - start, v, a / 2.0, u / 6.0, np.zeros(len(T)),
                                      np.zeros(len(T))])


def jerk_points(batch, robot, accel, decel, jerk, feeds, boxes) -> list[JerkPoints]:
    """The :class:`JerkPoints` of each piece of the rates ``batch``
    (:class:`~scaractl.motion.limits.RatesBatch`) whose TCP may use ``accel``, ``decel``
    [mm/s^2], ``jerk`` [mm/s^3] and ``feeds`` [mm/s], their own limits' caps ``boxes``
    [mm/s] (one each per piece)."""
    from scaractl.kinematics.robot import JOINTS

    a = batch.all
    starts = batch.starts
    stops = np.append(starts[1:], len(a.s))
    limits = np.array([SPEED_SHARE * np.asarray(robot.joint_speed, float),
                       ACCEL_SHARE * np.asarray(robot.joint_accel, float),
                       JERK_SHARE * np.asarray(robot.joint_jerk, float)])
    m1, m2, m3, _ = a.magnitudes()          # (TCP, j1..j4) x points
    kappa, r3 = m2[0], m3[0]
    with np.errstate(divide="ignore", invalid="ignore"):
        caps = np.vstack([np.where(m > 0, root(lim[:, None] / m), np.inf) for m, lim, root in
                          ((m1[1:], limits[0], np.asarray), (m2[1:], limits[1], np.sqrt),
                           (m3[1:], limits[2], np.cbrt))])
    which = np.argmin(caps, axis=0)
    cap = caps[which, np.arange(len(which))]
    reasons = [f"{j} {kind}" for kind in ("speed", "acceleration", "jerk") for j in JOINTS]
    out = []
    for k, (lo, hi) in enumerate(zip(starts.tolist(), stops.tolist())):
        low = lo + int(np.argmin(cap[lo:hi]))
        top = min(float(feeds[k]), float(np.max(cap[lo:hi])))
        out.append(JerkPoints(a.s[lo:hi] - a.s[lo], *(np.ascontiguousarray(x[:, lo:hi])
                                                       for x in (a.q1, a.q2, a.q3)),
                              kappa[lo:hi].copy(), r3[lo:hi].copy(), limits,
                              float(accel[k]), float(decel[k]), float(jerk[k]), top,
                              min(float(feeds[k]), float(cap[low])),
                              reasons[which[low]] if np.isfinite(cap[low]) else "",
                              float(boxes[k])))
    return out
