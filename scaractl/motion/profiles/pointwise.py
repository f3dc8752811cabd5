"""The trapezoid under a section's limits point by point: the time-optimal speed along a path
whose joints bind.

Along a Cartesian section every joint moves as y_s v (speed) and y_s a + y_ss v^2
(acceleration), with v, a the path speed and acceleration and y_s, y_ss its derivatives by
path length (:mod:`scaractl.motion.limits`). With x = v^2, at each of the section's points
s_k (its rates' points, every 0.5 mm at most) the bounds are, for every joint j,

    x <= x_max_k                          (the speed the joints allow, and at a = 0 their
                                           acceleration and the TCP's normal k v^2)
    a <= c_jk - b_jk x,   -a <= c_jk + b_jk x,     c = A_j / |y_s|, b = sign(y_s) y_ss / |y_s|

and for the tool centre point a^2 + (kappa x)^2 <= ACCEL^2 (DECEL^2 slowing down). Between two
points the acceleration is constant (x linear in s: the trapezoid's own motion), held within
the bounds of both. The fastest motion from v0 to v1 under a feed is then the lowest of the
forward sweep from v0 at the highest acceleration each step allows, the backward sweep to v1
at the highest deceleration, x_max and the feed: the numerical integration of time-optimal
path parameterization (Bobrow; Pfeiffer and Johanni), in one dimension the reachability sets
of TOPP-RA. Each step's acceleration is solved exactly (the joint bounds are linear in it, the
TCP's quadratic). The sweeps are compiled kernels (numba): a section has hundreds of points
and the look-ahead sweeps each several times.

The joints are held within :data:`SPEED_SHARE` and :data:`ACCEL_SHARE` of their limits at the
points, so that what the path does between two points stays within them.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from scaractl.motion.compiled import kernel

#: The shares of each joint's speed and acceleration limit the points hold (the motion
#: between two points, whose y_s and y_ss vary, keeps the rest).
SPEED_SHARE, ACCEL_SHARE = 0.999, 0.99
#: How far [share of v^2, and (mm/s)^2] a plan's end speeds may lie beyond what its sweeps
#: reach (rounding: a 1e-7 share of v^2 over a step of 0.5 mm is some 1e-4 mm/s^2 more).
ROUNDING = 1e-7


@kernel
def _joint_rate(x, c, b, side, k, h2):
    """The highest rate [mm/s^2] that the joint bounds of point ``k`` allow a step from x:
    ``side`` 1 speeding up (a <= c - b x), -1 slowing down (d <= c + b x); at the step's
    start (``h2`` 0) or at its end, where x has become x + h2 times the rate."""
    best = math.inf
    for j in range(c.shape[0]):
        cj, bj = c[j, k], side * b[j, k]
        if not cj < math.inf:
            continue
        den = 1.0 + h2 * bj
        if den > 0.0:
            best = min(best, (cj - bj * x) / den)
    return best


@kernel
def _tcp_rate(x, kappa, limit, h2):
    """The highest tangential rate [mm/s^2] within rate^2 + (kappa x)^2 <= limit^2, at the
    step's start (``h2`` 0) or at its end, where x has become x + h2 times the rate. Where no
    rate keeps it (x beyond what the curvature allows there): none at the start; at the end
    no bound, the sweep's x_max bringing x down (the other sweep then slows it in time)."""
    if kappa == 0.0:
        return limit
    q = 1.0 + h2 * h2 * kappa * kappa
    disc = limit * limit * q - kappa * kappa * x * x
    if disc < 0.0:
        return 0.0 if h2 == 0.0 else math.inf
    return (-h2 * kappa * kappa * x + math.sqrt(disc)) / q


@kernel
def _sweep(s, x_max, c, b, kappa, limit, x_first, side, forward, falling):
    """x = v^2 [(mm/s)^2] at every point of a sweep from ``x_first`` at the first point
    (``forward``) or at the last, each step at the highest rate its two points allow: ``side``
    1 speeding up (under ``limit`` = ACCEL), -1 slowing down (DECEL); ``falling``: x falls along
    the sweep (a stop, forward at -1), else it grows (forward at 1, backward at -1). Never
    above ``x_max``; a stop leaves, at the first point past where it stands, the x its step's
    rate would reach there (< 0), and 0 after."""
    n = s.shape[0]
    x = np.empty(n)
    step = 1 if forward else -1
    k = 0 if forward else n - 1
    x[k] = x_first
    for _ in range(n - 1):
        nxt = k + step
        h2 = 2.0 * abs(s[nxt] - s[k]) * (-1.0 if falling else 1.0)
        xa = x[k]
        rate = min(_joint_rate(xa, c, b, side, k, 0.0), _joint_rate(xa, c, b, side, nxt, h2),
                   _tcp_rate(xa, kappa[k], limit, 0.0), _tcp_rate(xa, kappa[nxt], limit, h2))
        xb = min(xa + h2 * rate, x_max[nxt])
        if xb <= 0.0 and falling:     # it stops within the step: x < 0 there, 0 after
            x[nxt] = xb
            for m in range(nxt + 1, n):
                x[m] = 0.0
            break
        x[nxt] = max(xb, 0.0)
        k = nxt
    return x


@dataclass(frozen=True, eq=False)
class PointLimits:
    """A section's limits at its points: ``s`` (n,) [mm from its start], ``x_max`` (n,) the
    highest v^2 [(mm/s)^2] each allows, the joints' bounds ``c`` (4, n) [mm/s^2] and ``b`` (4, n)
    [1/mm] (a <= c - b x speeding up, -a <= c + b x slowing down; c inf where a joint does not
    move), the TCP's curvature ``kappa`` (n,) [1/mm] and its ``accel``, ``decel`` [mm/s^2]
    (tangential and normal parts together). ``reason``: what sets the lowest x_max, where
    the path allows least ("j2 acceleration")."""

    s: np.ndarray
    x_max: np.ndarray
    c: np.ndarray
    b: np.ndarray
    kappa: np.ndarray
    accel: float
    decel: float
    reason: str = ""

    @property
    def length(self) -> float:
        return float(self.s[-1])

    @property
    def lowest(self) -> float:
        """The lowest speed the points allow [mm/s]: where the path allows least."""
        return math.sqrt(float(np.min(self.x_max)))

    @property
    def highest(self) -> float:
        """The highest speed the points allow [mm/s]."""
        return math.sqrt(float(np.max(self.x_max)))

    def tail(self, length: float) -> "PointLimits":
        """The limits of the last ``length`` [mm] (from a point inside the section: each bound
        there interpolated between its neighbours), its ``s`` from 0; at least three points
        (a stop, or a motion from rest to rest, within what was one step takes two)."""
        start = self.length - length
        if start <= 1e-12 * max(1.0, self.length):
            return self
        k = int(np.searchsorted(self.s, start, side="right"))      # s[k - 1] <= start < s[k]
        k = min(max(k, 1), len(self.s) - 1)
        w = (start - self.s[k - 1]) / (self.s[k] - self.s[k - 1])
        keep = np.arange(k, len(self.s))
        if len(keep) < 2:                # the last step alone: its middle too
            at = np.array([k - 1 + w, k - 0.5 * (1.0 - w), k])
        else:
            at = np.concatenate([[k - 1 + w], keep])
        return self._at(at, start)

    def _at(self, at: np.ndarray, start: float) -> "PointLimits":
        """These limits at the fractional point indices ``at`` (ascending), each bound
        interpolated between its neighbours (beside an inf, the lower), ``s`` from ``start``."""
        lo = np.floor(at).astype(int)
        hi = np.minimum(lo + 1, len(self.s) - 1)
        w = at - lo

        def cut(a):
            a_lo, a_hi = a[..., lo], a[..., hi]
            with np.errstate(invalid="ignore"):
                return np.where(np.isfinite(a_lo) & np.isfinite(a_hi), a_lo + w * (a_hi - a_lo),
                                np.where(w == 0, a_lo, np.minimum(a_lo, a_hi)))

        return PointLimits(cut(self.s) - start, cut(self.x_max), cut(self.c), cut(self.b),
                           cut(self.kappa), self.accel, self.decel, self.reason)

    def rise(self, x_first: float) -> np.ndarray:
        """v^2 at each point speeding up as fast as the points allow from v^2 = ``x_first``
        (at most the first point's x_max)."""
        return _sweep(self.s, self.x_max, self.c, self.b, self.kappa, self.accel,
                      min(float(x_first), float(self.x_max[0])), 1, True, False)

    def fall(self, x_last: float) -> np.ndarray:
        """v^2 at each point of the fastest slowing down that ends at v^2 = ``x_last`` (at most
        the last point's x_max), swept backwards from the end."""
        return _sweep(self.s, self.x_max, self.c, self.b, self.kappa, self.decel,
                      min(float(x_last), float(self.x_max[-1])), -1, False, False)

    def stop(self, x_first: float) -> np.ndarray:
        """v^2 at each point braking as hard as the points allow from v^2 = ``x_first``: at the
        first point past where it stands, what x the step's deceleration would have reached
        there (< 0), then 0."""
        return _sweep(self.s, self.x_max, self.c, self.b, self.kappa, self.decel,
                      float(x_first), -1, True, True)

    def stop_pieces(self, v: float, s0: float = 0.0):
        """The pieces ``[(T, coeffs)]`` of the hardest stop from ``v`` [mm/s] at the start
        (``s0`` along the section), or None where it does not stop within these points."""
        if v <= 0.0:
            return []
        x = self.stop(v * v)
        past = np.flatnonzero(x <= 0.0)
        if not past.size:
            return None
        k = int(past[0])                 # it stands still between point k - 1 and point k
        x_a, x_b, h = float(x[k - 1]), float(x[k]), float(self.s[k] - self.s[k - 1])
        head = pieces(self.s[:k], x[:k], s0) if k > 1 else (np.zeros(0), np.zeros((0, 6)))
        if head is None:
            return None
        decel = (x_a - x_b) / (2.0 * h)
        v_a = math.sqrt(x_a)
        return list(zip(head[0].tolist(), head[1])) + [
            (v_a / decel, np.array([s0 + self.s[k - 1], v_a, -decel / 2.0, 0.0, 0.0, 0.0]))]

    def plan(self, v0: float, feed: float, v1: float, s0: float = 0.0):
        """The trapezoid's pieces from ``v0`` to ``v1`` [mm/s] under ``feed``, as arrays
        ``(T (m,), coeffs (m, 6))``: constant acceleration between points, the lowest of the
        rise from v0, the fall to v1, the points' x_max and the feed (cruises at the feed
        joined into one piece; entered above the feed, the hardest braking to it). None if v0
        cannot brake to v1 or v1 cannot be reached, beyond :data:`ROUNDING` (the look-ahead's
        passes sweep the same points from other states: where the points' x_max holds both,
        the sweeps they join agree to about 1e-8)."""
        x0, x1 = v0 * v0, v1 * v1
        up, down = self.rise(x0), self.fall(x1)
        if up[-1] < x1 * (1 - ROUNDING) - ROUNDING or down[0] < x0 * (1 - ROUNDING) - ROUNDING:
            return None
        # entered above the feed (a late feed change), it brakes to it as hard as it can
        top = feed * feed if v0 <= feed else np.maximum(feed * feed, self.stop(x0))
        x = np.minimum(np.minimum(up, down), np.maximum(top, x1))
        x[0], x[-1] = x0, x1
        return pieces(self.s, x, s0)


def pieces(s: np.ndarray, x: np.ndarray, s0: float = 0.0):
    """Constant-acceleration pieces ``(T (m,), coeffs (m, 6))`` through v^2 = ``x`` at the
    points ``s`` [mm] (from ``s0``), runs at one speed joined into one cruise; None where two
    points in a row stand still."""
    T, coeffs, m = _pieces(s, x, float(s0))
    return None if m < 0 else (T[:m], coeffs[:m])


@kernel
def _pieces(s, x, s0):
    """:func:`pieces` as a kernel: (T, coeffs, m), the first m rows filled (m = -1: two
    points in a row stand still)."""
    n = s.shape[0]
    T = np.empty(max(n - 1, 0))
    coeffs = np.zeros((max(n - 1, 0), 6))
    m = 0
    for k in range(n - 1):
        h = s[k + 1] - s[k]
        if not h > 0.0:
            continue
        v_a, v_b = math.sqrt(max(x[k], 0.0)), math.sqrt(max(x[k + 1], 0.0))
        if not v_a + v_b > 0.0:
            return T, coeffs, -1
        step = 2.0 * h / (v_a + v_b)
        acc = (v_b - v_a) / step
        # a run of steps at one speed (a cruise) is one piece
        if m > 0 and acc == 0.0 and coeffs[m - 1, 2] == 0.0 and coeffs[m - 1, 1] == v_a:
            T[m - 1] += step
            continue
        T[m] = step
        coeffs[m, 0], coeffs[m, 1], coeffs[m, 2] = s0 + s[k], v_a, acc / 2.0
        m += 1
    return T, coeffs, m
