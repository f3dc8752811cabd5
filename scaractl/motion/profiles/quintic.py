"""The seed paper's quintic acceleration zones (paper sections 1.1-1.2, eq. 4-12, corrected).

Every speed change is a zone in which the path position is a quintic polynomial of zone
time. From rest acceleration (a0 = 0) the paper's zone lasts T = 2 |dv| / (k A) and is
h = T (v0 + v1) / 2 long; its velocity is the cubic smoothstep, its peak acceleration
1.5 |dv| / T = 0.75 k A and its peak jerk 6 |dv| / T^2 = 1.5 (k A)^2 / |dv|. That jerk grows
without bound as |dv| shrinks, so under a jerk limit J the zone lasts
T = max(2 |dv| / (k A), sqrt(6 |dv| / J)) (``Limits.zone_jerk`` False: the paper's rule).
A zone that starts inside another (a feed change mid-zone, a0 != 0) keeps the acceleration
continuous: see :func:`start_zone`.
"""

from __future__ import annotations

import math

import numpy as np

from scaractl.motion.profiles.roots import cubic_root
from scaractl.motion.profiles.section import Limits
from scaractl.motion.profiles.trapezoid import Piece, _root_of_rest, cruise, cruise_lengths, pack_phases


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


#: The largest zone factor k: the zone's peak acceleration 0.75 k A is then A.
K_MAX = 4.0 / 3.0


def zone_factor(k, written, allowed):
    """The factor k a section's zones take [1] when its tangential limit ``allowed``
    [mm/s^2] (what the path's joints and curvature leave) is below the program's ``written``
    ACCEL or DECEL: the zones keep the paper's rate k A = k ``written`` as far as the
    section allows, and are never slower than a peak of ``allowed`` (k A_t = 4/3 A_t, whose
    peak 0.75 k A_t is A_t itself). Where ``allowed`` is ``written`` (the program's own limit
    binds), k itself. Floats or arrays."""
    return np.minimum(K_MAX, np.maximum(k, k * written / allowed))


def _rate(v0, v1, lim):
    """k A of a change v0 -> v1: k1 ACCEL speeding up, k2 DECEL slowing down [mm/s^2]."""
    return np.where(v1 > v0, lim.k1 * lim.accel, lim.k2 * lim.decel)


def durations(dv, ka, jerk):
    """Zone durations for speed changes ``|dv|`` [mm/s] (arrays or floats): the paper's
    2 |dv| / (k A), or sqrt(6 |dv| / J) where that is longer, so that the zone's peak jerk
    6 |dv| / T^2 stays within J (``jerk`` inf: the paper's pure rule) [s]."""
    dv = np.abs(dv)
    return np.maximum(2.0 * dv / ka, np.sqrt(6.0 * dv / jerk))


def duration(dv: float, ka: float, jerk: float) -> float:
    """:func:`durations` of one speed change, in floats (the same operations, no arrays:
    a tenth of the cost in a scalar loop) [s]."""
    dv = abs(dv)
    return max(2.0 * dv / ka, math.sqrt(6.0 * dv / jerk))


def zone_duration(v0: float, v1: float, lim: Limits) -> float:
    """Paper eq. 5, 8, 9 under a jerk limit: T = max(2 |dv| / (k A), sqrt(6 |dv| / J)) [s]."""
    return float(durations(v1 - v0, _rate(v0, v1, lim), lim.quintic_jerk))


def zone_length(v0, v1, lim) -> np.ndarray:
    """Paper eq. 6, 7: a zone from rest acceleration is T (v0 + v1) / 2 long [mm]."""
    return durations(v1 - v0, _rate(v0, v1, lim), lim.quintic_jerk) * (v0 + v1) / 2.0


def gain(v: float, length: float, ka: float, jerk: float) -> float:
    """The largest speed change d >= 0 from (or, braking, down to) speed ``v`` [mm/s] whose
    zone fits in ``length`` [mm]: T(d) (2 v + d) / 2 = length, T as :func:`durations`.

    Where the paper's rule holds (d >= 1.5 (kA)^2 / J) d = sqrt(v^2 + kA L) - v. Below, the
    jerk rule gives, with d = w^2, w^3 + 2 v w = 2 L sqrt(J / 6): one positive root, found by
    Newton's method from an upper bound (the cubic is increasing and convex for w > 0, so the
    iterates fall monotonically onto the root).
    """
    length = max(length, 0.0)
    d = ka * length / (math.sqrt(v * v + ka * length) + v + 1e-300)
    if d >= 1.5 * ka * ka / jerk or length == 0.0:
        return d
    w = cubic_root(2.0 * v, 2.0 * length * math.sqrt(jerk / 6.0))
    return w * w


def peaks(length, v0, feed, v1, lim):
    """The highest speed <= ``feed`` that a section of ``length`` can reach between the speeds
    v0 and v1 (arrays): paper eq. 11 where its zones are long enough for the paper's rule,
    else the root of h_up(vp) + h_down(vp) = length (increasing in vp), by bisection. Speeds
    equal up to rounding need no zone (:func:`_same`)."""
    ka, kd = lim.k1 * lim.accel, lim.k2 * lim.decel
    vx2 = (ka * kd * length + kd * v0 * v0 + ka * v1 * v1) / (ka + kd)
    vp = np.minimum(feed, np.sqrt(np.maximum(vx2, 0.0)))
    vp = np.where(_same(vp, v0), v0, np.where(_same(vp, v1), v1, vp))
    jerk = lim.quintic_jerk

    def used(top):
        up = np.where(_same(top, v0), 0.0, durations(top - v0, _rate(v0, top, lim), jerk) * (v0 + top))
        down = np.where(_same(top, v1), 0.0, durations(top - v1, _rate(top, v1, lim), jerk) * (top + v1))
        return (up + down) / 2.0

    over = used(vp) > length * (1 + 1e-12)
    if not np.any(over):
        return vp
    lo = np.maximum(v0, v1)
    hi = np.maximum(vp, lo)
    for _ in range(64):
        mid = 0.5 * (lo + hi)
        fits = used(mid) <= length
        lo, hi = np.where(fits, mid, lo), np.where(fits, hi, mid)
    # entered above a lowered feed: two short zones (down to the feed, on to v1) can be longer
    # than one, so where they do not fit the section brakes to v1 in one zone (then cruises
    # at v1), or cruises at v0 before braking to a stop
    brake = np.where(v1 > 0, v1, v0)
    return np.where(over, np.where(vp < v0, brake, lo), vp)


def zone(s0: float, v0: float, v1: float, lim: Limits) -> Piece:
    """A zone from rest acceleration: v0 -> v1 in T (:func:`zone_duration`), h = T (v0 + v1) / 2."""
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

    The duration is the zone's own T (:func:`zone_duration`) or longer: the shortest for which
    the acceleration stays within [-DECEL, ACCEL], the speed stays within [0, max(v0, v1,
    ``ceiling``)] (``ceiling``: the feed in force before the change), and the jerk
    stays below both the zone's own nominal peak and ``jerk_ref`` (the jerk of the zone
    that was interrupted), and within JERK. ``None`` if no duration can satisfy the limits.
    """
    dv = v1 - v0
    speeding_up = dv > 0 or (dv == 0 and a0 < 0)
    ka = lim.k1 * lim.accel if speeding_up else lim.k2 * lim.decel
    jerk = lim.quintic_jerk
    t_zone = float(durations(dv, ka, jerk))
    t_unwind = max(abs(a0) / jerk_ref if jerk_ref > 0 else 0.0, abs(a0) / jerk)
    lo = max(t_zone, 1e-3 * t_unwind, 1e-9)
    T = np.geomspace(lo, max(lo, t_zone, t_unwind) * 1e3, 600)
    v_min, v_max, a_min, a_max, j = _start_zone_extremes(v0, a0, v1, T)
    ok = (a_max <= lim.accel * (1 + 1e-9)) & (a_min >= -lim.decel * (1 + 1e-9))
    ok &= v_min >= -1e-9
    ok &= v_max <= max(v0, v1, ceiling) * (1 + 1e-9) + 1e-9
    ok &= j <= jerk * (1 + 1e-9)
    if not ok.any():
        return None
    j_allowed = min(max(6.0 * abs(dv) / t_zone**2 if dv else 0.0, jerk_ref), jerk)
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
        """Paper eq. 6, 7 under the jerk limit: zone length T (v0 + v1) / 2 [mm]."""
        return float(zone_length(v0, v1, lim))

    @staticmethod
    def max_entry(v_exit: float, length: float, lim: Limits) -> float:
        return v_exit + gain(v_exit, length, lim.k2 * lim.decel, lim.quintic_jerk)

    @staticmethod
    def max_exit(v_entry: float, length: float, lim: Limits) -> float:
        return v_entry + gain(v_entry, length, lim.k1 * lim.accel, lim.quintic_jerk)

    @staticmethod
    def min_exit(v_entry: float, length: float, lim: Limits, above: float = -1.0) -> float:
        """The lowest exit speed a zone from ``v_entry`` reaches within ``length``. Under the
        jerk rule a zone's length need not grow with the speed change (a stop is shorter than
        a partial braking), so the feasible changes are searched on a grid and refined.
        ``above``: a speed the caller only compares the result with; a reachable exit speed
        at or below it is returned as soon as the grid finds one (no refinement)."""
        kd, jerk = lim.k2 * lim.decel, lim.quintic_jerk
        paper = _root_of_rest(v_entry * v_entry, kd * length)
        if v_entry - paper >= 1.5 * kd * kd / jerk:        # the paper's rule holds there
            return paper
        if paper == 0.0 and zone_length(v_entry, 0.0, lim) <= length * (1 + 1e-9):
            return 0.0                                       # a full stop fits
        d = np.linspace(0.0, v_entry, 513)
        h = durations(d, kd, jerk) * (2.0 * v_entry - d) / 2.0
        fits = np.flatnonzero(h <= length)
        k = int(fits[-1])
        if k == len(d) - 1:
            return 0.0
        if v_entry - d[k] <= above:
            return float(v_entry - d[k])
        lo, hi = float(d[k]), float(d[k + 1])
        two_v, sqrt = 2.0 * v_entry, math.sqrt
        for _ in range(60):        # (duration(mid, kd, jerk), mid >= 0, written out: its call
            mid = 0.5 * (lo + hi)  # was half of min_exit's cost)
            if max(2.0 * mid / kd, sqrt(6.0 * mid / jerk)) * (two_v - mid) / 2.0 <= length:
                lo = mid
            else:
                hi = mid
        return v_entry - lo

    @staticmethod
    def peak(length: float, v0: float, feed: float, v1: float, lim: Limits) -> float:
        """Paper eq. 11 solved, Vx^2 = (k1A k2D L + k2D v0^2 + k1A v1^2) / (k1A + k2D), or
        lower where the jerk limit lengthens the zones (:func:`peaks`)."""
        return float(peaks(length, v0, feed, v1, lim))

    def plan(self, length: float, v0: float, a0: float, feed: float, v1: float, lim: Limits,
             s0: float = 0.0, jerk_ref: float | None = None, ceiling: float = 0.0) -> list[Piece] | None:
        """Zone to the peak speed, cruise, zone to ``v1``; ``None`` if ``length`` is too short.
        A section with limits at its points (a piece from rest to rest whose joints bind) is
        planned from rest to rest by zones checked along its path
        (:mod:`~scaractl.motion.profiles.zone_points`), where they give a motion (else under
        its own limits, up to their cap)."""
        if lim.points is not None and v1 == 0.0:
            planned = lim.points.plan(length, v0, a0, feed, s0)
            if planned is not None:
                return planned
            feed = min(feed, lim.points.box)     # (the limits hold up to their own cap)
        if abs(a0) > 1e-9 * lim.accel:
            return self._plan_from_zone(length, v0, a0, feed, v1, lim, s0, jerk_ref or 0.0, ceiling)
        vp = _snap(self.peak(length, v0, feed, v1, lim), v0, v1)
        first = zone(s0, v0, vp, lim) if _snap(vp, v0) != v0 else None
        return self._assemble(length, first, vp, v1, lim, s0)

    def _assemble(self, length, first: Piece | None, vp, v1, lim, s0) -> list[Piece] | None:
        h1 = _advance(*first) if first else 0.0
        last = _snap(vp, v1) != v1      # speeds equal up to rounding need no zone
        h3 = float(zone_length(vp, v1, lim)) if last else 0.0
        lc = length - h1 - h3
        if lc < -1e-12 * max(1.0, length):
            return None
        lc = max(lc, 0.0)
        pieces = [first] if first else []
        if lc > 0:
            if vp <= 0:
                return None
            pieces.append(cruise(s0 + h1, vp, lc / vp))
        if last:
            pieces.append(zone(s0 + h1 + lc, vp, v1, lim))
        return pieces

    @staticmethod
    def plan_batch(length, v0, feed, v1, lim) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """:meth:`plan` for many sections from rest acceleration at once: the same zones,
        cruise and rounding rules, as arrays (``lim`` a :class:`LimitArrays`). Returns
        (owner, T, coeffs) per piece, in order; raises ValueError(index) for a section
        whose length cannot honour its speeds."""
        vp = peaks(length, v0, feed, v1, lim)
        vp = np.where(_same(vp, v0), v0, np.where(_same(vp, v1), v1, vp))   # as _snap
        first, last = ~_same(vp, v0), ~_same(vp, v1)     # speeds equal up to rounding: no zone
        t1 = np.where(first, durations(vp - v0, _rate(v0, vp, lim), lim.quintic_jerk), 0.0)
        h1 = t1 * (v0 + vp) / 2.0
        t3 = np.where(last, durations(v1 - vp, _rate(vp, v1, lim), lim.quintic_jerk), 0.0)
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
