"""The seed paper's quintic acceleration zones (paper sections 1.1-1.2, eq. 4-12, corrected).

Every speed change is a zone in which the path position is a quintic polynomial of zone
time. From rest acceleration (a0 = 0) the zone lasts T = 2 |dv| / (k A) and is
h = T (v0 + v1) / 2 long; its velocity is the cubic smoothstep, its peak acceleration
0.75 k A and its peak jerk 1.5 (k A)^2 / |dv|. A zone that starts inside another (a feed
change mid-zone, a0 != 0) keeps the acceleration continuous: see :func:`start_zone`.
"""

from __future__ import annotations

import math

import numpy as np

from scaractl.planning.section import Limits
from scaractl.planning.trapezoid import Piece, _root_of_rest, cruise, cruise_lengths, pack_phases


def coefficients(h: float, T: float, v0: float, v1: float, a0: float = 0.0, a1: float = 0.0,
                 s0: float = 0.0) -> tuple[float, ...]:
    """Paper eq. 4 with its printing errors fixed: S(t) = F + E t + D t^2 + C t^3 + B t^4 + A t^5.

    Boundary conditions S(0) = s0, S'(0) = v0, S''(0) = a0, S(T) = s0 + h, S'(T) = v1,
    S''(T) = a1. Returns ascending coefficients ``(F, E, D, C, B, A)``.
    """
    T2 = T * T
    T3 = T2 * T
    A = (12 * h - 6 * (v1 + v0) * T - (a0 - a1) * T2) / (2 * T3 * T2)
    B = (-30 * h + (14 * v1 + 16 * v0) * T + (3 * a0 - 2 * a1) * T2) / (2 * T3 * T)
    C = (20 * h - (8 * v1 + 12 * v0) * T - (3 * a0 - a1) * T2) / (2 * T3)
    return s0, v0, a0 / 2.0, C, B, A


def zone_duration(v0: float, v1: float, lim: Limits) -> float:
    """Paper eq. 5, 8, 9: T = 2 |v1 - v0| / (k A), A the limit of the change's direction [s]."""
    ka = lim.k1 * lim.accel if v1 > v0 else lim.k2 * lim.decel
    return 2.0 * abs(v1 - v0) / ka


def zone(s0: float, v0: float, v1: float, lim: Limits) -> Piece:
    """A zone from rest acceleration: v0 -> v1 in T = 2|dv|/(kA), h = T (v0 + v1) / 2."""
    T = zone_duration(v0, v1, lim)
    return T, coefficients(T * (v0 + v1) / 2.0, T, v0, v1, s0=s0)


def _start_zone_extremes(v0: float, a0: float, v1: float, T: np.ndarray):
    """Exact speed and acceleration ranges and peak jerk of a cubic-velocity zone, per duration.

    The velocity is the cubic Hermite from (v0, a0) to (v1, 0) over ``T``; its length is
    h = T ((v0 + v1) / 2 + a0 T / 12), for which eq. 4 gives A = 0. In zone time tau = t / T
    the acceleration is the quadratic a0 + q1 tau + q2 tau^2, so its extremes lie at the ends or
    at its vertex and the speed's at the ends or at its roots: all evaluated exactly.
    Returns ``(v_min, v_max, a_min, a_max, j_max)``, each shaped like ``T``.
    """
    dv = v1 - v0
    q1 = 6 * dv / T - 4 * a0
    q2 = 3 * a0 - 6 * dv / T
    with np.errstate(divide="ignore", invalid="ignore"):
        vertex = np.where(q2 != 0, -q1 / (2 * q2), 0.0)
        disc = np.sqrt(np.maximum(q1 * q1 - 4 * q2 * a0, 0.0))
        roots = np.where(q2 != 0, (-q1 + np.array([[-1.0], [1.0]]) * disc) / (2 * q2),
                         np.where(q1 != 0, -a0 / q1, 0.0))
    tau = np.clip(np.nan_to_num(np.vstack([np.zeros_like(T), np.ones_like(T), vertex, roots])),
                  0.0, 1.0)
    v = v0 + dv * (3 * tau**2 - 2 * tau**3) + a0 * T * (tau - 2 * tau**2 + tau**3)
    a = a0 + q1 * tau + q2 * tau**2
    j_max = np.maximum(np.abs(q1), np.abs(q1 + 2 * q2)) / T
    return v.min(axis=0), v.max(axis=0), a.min(axis=0), a.max(axis=0), j_max


def start_zone(s0: float, v0: float, a0: float, v1: float, lim: Limits,
               jerk_ref: float, ceiling: float = 0.0) -> Piece | None:
    """A zone from (v0, a0 != 0) to (v1, 0): the general quintic of a feed change mid-zone.

    The duration is the paper's T = 2 |dv| / (k A) or longer: the shortest for which the
    acceleration stays within [-DECEL, ACCEL], the speed stays within [0, max(v0, v1,
    ``ceiling``)] (``ceiling``: the feed in force before the change), and the jerk
    stays below both the zone's own nominal peak and ``jerk_ref`` (the jerk of the zone
    that was interrupted). ``None`` if no duration can satisfy the limits.
    """
    dv = v1 - v0
    speeding_up = dv > 0 or (dv == 0 and a0 < 0)
    ka = lim.k1 * lim.accel if speeding_up else lim.k2 * lim.decel
    t_paper = 2.0 * abs(dv) / ka
    t_unwind = abs(a0) / jerk_ref if jerk_ref > 0 else 0.0
    lo = max(t_paper, 1e-3 * t_unwind, 1e-9)
    T = np.geomspace(lo, max(lo, t_paper, t_unwind) * 1e3, 600)
    v_min, v_max, a_min, a_max, j = _start_zone_extremes(v0, a0, v1, T)
    ok = (a_max <= lim.accel * (1 + 1e-9)) & (a_min >= -lim.decel * (1 + 1e-9))
    ok &= v_min >= -1e-9
    ok &= v_max <= max(v0, v1, ceiling) * (1 + 1e-9) + 1e-9
    if not ok.any():
        return None
    j_allowed = max(1.5 * ka * ka / abs(dv) if dv else 0.0, jerk_ref)
    best = np.flatnonzero(ok & (j <= j_allowed * (1 + 1e-9)))
    i = best[0] if best.size else np.flatnonzero(ok)[np.argmin(j[ok])]
    Ti = float(T[i])
    h = Ti * ((v0 + v1) / 2.0 + a0 * Ti / 12.0)
    return Ti, coefficients(h, Ti, v0, v1, a0, 0.0, s0)


def _advance(T: float, c) -> float:
    """How far a piece moves in its duration ``T``: S(T) - S(0)."""
    c0, c1, c2, c3, c4, c5 = c
    return ((((c5 * T + c4) * T + c3) * T + c2) * T + c1) * T


def _same(v, target):
    """Whether speeds (floats or arrays) are equal up to rounding: 1e-9 relative, at least
    1e-9 mm/s (a zone between them would last ~0 s and have unbounded coefficients)."""
    return np.abs(v - target) <= 1e-9 * np.maximum(1.0, np.abs(target))


def _snap(v: float, *targets: float) -> float:
    """``v``, or the first target it equals up to rounding."""
    for target in targets:
        if _same(v, target):
            return target
    return v


class Quintic:
    name = "quintic"

    @staticmethod
    def distance(v0: float, v1: float, lim: Limits) -> float:
        """Paper eq. 6, 7: zone length |v1^2 - v0^2| / (k A) [mm]."""
        ka = lim.k1 * lim.accel if v1 > v0 else lim.k2 * lim.decel
        return abs(v1 * v1 - v0 * v0) / ka

    @staticmethod
    def max_entry(v_exit: float, length: float, lim: Limits) -> float:
        return math.sqrt(v_exit * v_exit + lim.k2 * lim.decel * length)

    @staticmethod
    def max_exit(v_entry: float, length: float, lim: Limits) -> float:
        return math.sqrt(v_entry * v_entry + lim.k1 * lim.accel * length)

    @staticmethod
    def min_exit(v_entry: float, length: float, lim: Limits) -> float:
        return _root_of_rest(v_entry * v_entry, lim.k2 * lim.decel * length)

    @staticmethod
    def peak(length: float, v0: float, feed: float, v1: float, lim: Limits) -> float:
        """Paper eq. 11 solved: Vx^2 = (k1A k2D L + k2D v0^2 + k1A v1^2) / (k1A + k2D)."""
        a, d = lim.k1 * lim.accel, lim.k2 * lim.decel
        vx2 = (a * d * length + d * v0 * v0 + a * v1 * v1) / (a + d)
        return min(feed, math.sqrt(max(vx2, 0.0)))

    def plan(self, length: float, v0: float, a0: float, feed: float, v1: float, lim: Limits,
             s0: float = 0.0, jerk_ref: float | None = None, ceiling: float = 0.0) -> list[Piece] | None:
        """Zone to the peak speed, cruise, zone to ``v1``; ``None`` if ``length`` is too short."""
        if abs(a0) > 1e-9 * lim.accel:
            return self._plan_from_zone(length, v0, a0, feed, v1, lim, s0, jerk_ref or 0.0, ceiling)
        vp = _snap(self.peak(length, v0, feed, v1, lim), v0, v1)
        first = zone(s0, v0, vp, lim) if _snap(vp, v0) != v0 else None
        return self._assemble(length, first, vp, v1, lim, s0)

    def _assemble(self, length, first: Piece | None, vp, v1, lim, s0) -> list[Piece] | None:
        h1 = _advance(*first) if first else 0.0
        h3 = abs(vp * vp - v1 * v1) / (lim.k1 * lim.accel if v1 > vp else lim.k2 * lim.decel)
        lc = length - h1 - h3
        if lc < -1e-12 * max(1.0, length):
            return None
        lc = max(lc, 0.0)
        pieces = [first] if first else []
        if lc > 0:
            if vp <= 0:
                return None
            pieces.append(cruise(s0 + h1, vp, lc / vp))
        if _snap(vp, v1) != v1:     # speeds equal up to rounding need no zone
            pieces.append(zone(s0 + h1 + lc, vp, v1, lim))
        return pieces

    @staticmethod
    def plan_batch(length, v0, feed, v1, lim) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """:meth:`plan` for many sections from rest acceleration at once: the same zones,
        cruise and rounding rules, as arrays (``lim`` a :class:`LimitArrays`). Returns
        (owner, T, coeffs) per piece, in order; raises ValueError(index) for a section
        whose length cannot honour its speeds."""
        ka, kd = lim.k1 * lim.accel, lim.k2 * lim.decel
        vx2 = (ka * kd * length + kd * v0 * v0 + ka * v1 * v1) / (ka + kd)
        vp = np.minimum(feed, np.sqrt(np.maximum(vx2, 0.0)))
        vp = np.where(_same(vp, v0), v0, np.where(_same(vp, v1), v1, vp))   # as _snap
        first, last = ~_same(vp, v0), ~_same(vp, v1)     # speeds equal up to rounding: no zone
        t1 = np.where(first, 2.0 * np.abs(vp - v0) / np.where(vp > v0, ka, kd), 0.0)
        h1 = t1 * (v0 + vp) / 2.0
        t3 = np.where(last, 2.0 * np.abs(v1 - vp) / np.where(v1 > vp, ka, kd), 0.0)
        h3 = t3 * (vp + v1) / 2.0
        lc = cruise_lengths(length, h1, h3, vp)
        safe1, safe3 = np.where(t1 > 0, t1, 1.0), np.where(t3 > 0, t3, 1.0)
        first = np.stack(np.broadcast_arrays(*coefficients(h1, safe1, v0, vp, s0=0.0 * v0)), 1)
        last = np.stack(np.broadcast_arrays(*coefficients(h3, safe3, vp, v1, s0=h1 + lc)), 1)
        return pack_phases(t1, lc, t3, vp, h1, first, last)

    def _plan_from_zone(self, length, v0, a0, feed, v1, lim, s0, jerk_ref, ceiling):
        """From inside a zone: pick the highest peak speed whose zones fit the length."""
        def attempt(vp):
            vp = _snap(vp, v1)
            first = start_zone(s0, v0, a0, vp, lim, jerk_ref, ceiling)
            return None if first is None else self._assemble(length, first, vp, v1, lim, s0)

        grid = np.linspace(0.0, feed, 49)[::-1]
        for k, vp in enumerate(grid):
            plan = attempt(float(vp))
            if plan is None:
                continue
            if k == 0:
                return plan
            lo, hi = float(vp), float(grid[k - 1])   # lo fits, hi does not
            for _ in range(40):
                mid = 0.5 * (lo + hi)
                trial = attempt(mid)
                if trial is None:
                    hi = mid
                else:
                    lo, plan = mid, trial
            return plan
        return None
