"""The jerk-limited speed change under limits that rise as the speed falls (speed bands).

What a path's curvature leaves to the tangential acceleration and jerk grows as the speed
falls (the joints' y_ss v^2 and y_sss v^3 terms shrink), so a section may carry *bands*:
``(speed, accel, decel, jerk)``, each valid for every speed up to its ``speed`` anywhere on
the section, above the last one the section's own limits. A speed change from v0 to v1 with
zero acceleration at both ends is then fastest with the acceleration a(v) as high as these
allow at every speed: in w = a^2 against g = G(v) = integral of J(v) dv,

    w <= A(v)^2,   w <= 2 (g - g0)  (the ramp up from v0),
    w <= W_k + 2 (g_k - g)          (the ramp down to each lower limit ahead, and to 0 at v1),

lines in g inside each band. Their lowest is the motion: in each band at most a ramp up
(jerk +J), a hold at A and a ramp down (jerk -J), each a constant-jerk phase. One band is
ruckig's own time-optimal profile from rest acceleration to rest acceleration. A plan left
mid-way (a feed change, a stop) first brings its acceleration to zero, or, braking to a stop,
goes on braking along the same bounds (:func:`settle`, :func:`stop`).
"""

from __future__ import annotations

import math

import numpy as np

#: A constant-jerk phase: (duration T [s], jerk j, acceleration a, speed v at its start).
Phase = tuple[float, float, float, float]


def levels(lim, side: int) -> list[tuple[float, float, float]]:
    """``(speed, acceleration, jerk)`` of each band of ``lim`` (:class:`Limits`), ascending, the
    last at any speed (the section's own limits); ``side`` 0 speeding up, 1 slowing down.
    Neither the acceleration nor the jerk is taken to rise with the speed (where a band allows
    more than one below it, the lower holds): so the lowest of the bounds above is the motion,
    and the path of a rise grows with its higher speed, as the look-ahead's passes need (with
    a band of higher jerk above one of lower, a rise that ends just inside the higher one
    could take less path than one that ends just below it). (:func:`table` as tuples.)"""
    return list(map(tuple, table(lim, side).tolist()))


def climb(v0: float, v1: float, bands, w0: float = 0.0, w1: float = 0.0) -> list[Phase]:
    """The phases of the fastest speed rise from ``v0`` to ``v1`` > ``v0`` [mm/s] under
    ``bands`` (:func:`levels`, or its :func:`table`), starting with the acceleration
    sqrt(``w0``) and ending with sqrt(``w1``) (both 0: at rest acceleration; within the bands,
    as a state of a plan made under them is). In each band it crosses the lowest of the
    three bounds (the ramp up from v0, A^2, the ramp down to what lies ahead) is the motion
    (:func:`~scaractl.motion.profiles.climbs.climb_phases`, compiled)."""
    from scaractl.motion.profiles.climbs import climb_phases

    phases = climb_phases(float(v0), float(v1), _as_table(bands), float(w0), float(w1))
    return list(map(tuple, phases.tolist()))


def climb_path(v0: float, v1: float, bands, w0: float = 0.0, w1: float = 0.0) -> float:
    """:func:`run` of :func:`climb` [mm], to the same bits, without making the phases."""
    from scaractl.motion.profiles.climbs import climb_length

    return climb_length(float(v0), float(v1), _as_table(bands), float(w0), float(w1))


def table(lim, side: int) -> np.ndarray:
    """:func:`levels` as an array (n, 3), as the compiled climb takes it (both sides made once
    for each ``lim``)."""
    made = lim.tables
    if not made:
        rows = np.vstack([np.array(lim.bands, dtype=float).reshape(-1, 4),
                          [math.inf, lim.accel, lim.decel, lim.jerk]])
        jerks = np.minimum.accumulate(rows[:, 3])
        for k, column in ((0, 1), (1, 2)):
            made[k] = np.column_stack([rows[:, 0], np.minimum.accumulate(rows[:, column]),
                                       jerks])
    return made[side]


def _as_table(bands) -> np.ndarray:
    """``bands`` as the kernels take them: a C-ordered float array (one compiled signature)."""
    return np.ascontiguousarray(bands, dtype=float)


def settle(v0: float, a0: float, lim) -> list[Phase]:
    """The phases that bring the acceleration ``a0`` [mm/s^2] at speed ``v0`` [mm/s] to zero
    as fast as the bands allow (the jerk of the band of each speed it passes; the speed rises
    while it speeds up, falls while it slows down): how a plan made under the bands is left
    mid-way (a feed change, a stop)."""
    out, a, v = [], a0, v0
    table = levels(lim, 0 if a0 > 0 else 1)
    while a != 0.0:
        # the band it is in: rising, the first whose speed is above v; falling, at or above
        k = next(i for i, (speed, _, _) in enumerate(table) if v < speed or a < 0 and v == speed)
        edge = table[k][0] if a > 0 else (table[k - 1][0] if k else 0.0)
        room = abs(edge - v)                    # the speed to the band's edge it goes to
        jerk = table[k][2]
        j = -math.copysign(jerk, a)
        if a * a <= 2.0 * jerk * room:
            T = abs(a) / jerk
            out.append((T, j, a, v))
            v, a = v + a * T + j * T * T / 2.0, 0.0
        elif room > 0:
            a_end = math.copysign(math.sqrt(a * a - 2.0 * jerk * room), a)
            out.append((abs(a - a_end) / jerk, j, a, v))
            v, a = edge, a_end
        else:                                   # slowing down at speed 0: not a state of a plan
            break
    return out


def end_of(phases: list[Phase], v: float, a: float) -> tuple[float, float, float]:
    """The path [mm], speed [mm/s] and acceleration [mm/s^2] at the end of ``phases`` (from
    speed ``v`` and acceleration ``a`` where there are none)."""
    if not phases:
        return 0.0, v, a
    T, j, a, v = phases[-1]
    return run(phases), v + a * T + j * T * T / 2.0, a + j * T


def stop(v0: float, a0: float, lim) -> list[Phase] | None:
    """The fastest stop from speed ``v0`` [mm/s] and acceleration ``a0`` [mm/s^2] under the
    bands: speed and acceleration 0 at the end. Slowing down, the fall goes on from ``a0``
    (the rise from rest to (v0, |a0|) backwards in time); speeding up, the acceleration is
    brought to zero first (:func:`settle`)."""
    head = settle(v0, a0, lim) if a0 > 0 else []
    _, v, a = end_of(head, v0, a0)
    if v <= 0.0:
        return head
    braking = backwards(climb(0.0, v, table(lim, 1), w1=a * a))
    if braking and abs(braking[0][2] - a) > 1e-9 * max(1.0, abs(a)):
        return None                 # (v0, a0) is no state of a plan under these bands
    return head + braking


def run(phases: list[Phase]) -> float:
    """The path the ``phases`` take [mm]."""
    return sum(v * T + a * T * T / 2.0 + j * T * T * T / 6.0 for T, j, a, v in phases)


def fall(v0: float, v1: float, bands) -> list[Phase]:
    """The phases of the fastest speed fall from ``v0`` to ``v1`` < ``v0`` [mm/s] under the
    slowing-down ``bands``: the rise from v1 to v0 backwards in time."""
    return backwards(climb(v1, v0, bands))


def backwards(phases: list[Phase]) -> list[Phase]:
    """A rise's ``phases`` run backwards in time, a fall: each phase from its end (speed
    kept, acceleration negated), its jerk unchanged, in reverse order."""
    return [(T, j, -(a + j * T), v + a * T + j * T * T / 2.0) for T, j, a, v in reversed(phases)]


def distance(v0: float, v1: float, lim) -> float:
    """The shortest path of a speed change ``v0`` -> ``v1`` with zero acceleration at both ends
    under ``lim``'s bands [mm]."""
    if v1 == v0:
        return 0.0
    if v1 > v0:
        return climb_path(v0, v1, table(lim, 0))
    return climb_path(v1, v0, table(lim, 1))


def rise_law(v_known: float, lim, upward: bool):
    """The path [mm] of the speed change from ``v_known`` up to v (``upward``), or from v
    down to it, as a function of v (the bands' table made once)."""
    bands = table(lim, 0 if upward else 1)
    return lambda v: climb_path(v_known, v, bands) if v > v_known else 0.0


def fall_law(v_high: float, lim):
    """The path [mm] of the speed fall from ``v_high`` down to v, as a function of v."""
    bands = table(lim, 1)
    return lambda v: climb_path(v, v_high, bands) if v < v_high else 0.0


def highest(f, lo: float, hi: float, target: float) -> float:
    """The highest x in [lo, hi] with f(x) <= target, f increasing and continuous, f(lo) <=
    target (:func:`bracket`'s lower end)."""
    return bracket(f, lo, hi, target)[0]


def bracket(f, lo: float, hi: float, target: float) -> tuple[float, float]:
    """Where increasing, continuous f crosses ``target`` in [lo, hi]: (x, y) 1e-12 of hi apart
    at most with f(x) <= target < f(y) (both hi where f(hi) <= target; f(lo) <= target), by
    the Illinois method (regula falsi that halves the stale end's weight)."""
    f_lo, f_hi = f(lo) - target, f(hi) - target
    if f_hi <= 0:
        return hi, hi
    side = 0
    for _ in range(100):
        if hi - lo <= 1e-12 * hi:
            break
        mid = hi - f_hi * (hi - lo) / (f_hi - f_lo)
        if not lo < mid < hi:
            mid = 0.5 * (lo + hi)
        f_mid = f(mid) - target
        if f_mid <= 0:
            lo, f_lo = mid, f_mid
            if side < 0:
                f_hi /= 2.0
            side = -1
        else:
            hi, f_hi = mid, f_mid
            if side > 0:
                f_lo /= 2.0
            side = 1
    return lo, hi


def plan(length: float, v0: float, feed: float, v1: float, lim,
         a0: float = 0.0) -> list[Phase] | None:
    """The fastest motion over ``length`` [mm] from ``v0`` to ``v1`` [mm/s], zero acceleration
    at both ends, no faster than ``feed`` (or than ``v0``, entered faster: then down to the
    feed first where that fits, else along at ``v0``): a rise to a peak, a cruise there, a
    fall; None if the speed change does not fit. Entered at an acceleration ``a0`` (a change
    of plan mid-way): that is brought to zero first (:func:`settle`)."""
    if a0 != 0.0:
        head = settle(v0, a0, lim)
        took, v, _ = end_of(head, v0, a0)
        rest = plan(length - took, v, feed, v1, lim) if took <= length else None
        return None if rest is None else head + rest
    if v0 > feed:
        head = fall(v0, feed, table(lim, 1))
        took = run(head)
        rest = (plan(max(length - took, 0.0), feed, feed, v1, lim)        # (rounding: >= 0)
                if feed >= v1 and took <= length * (1 + 1e-9) else None)
        return head + rest if rest is not None else plan(length, v0, v0, v1, lim)
    up, down = table(lim, 0), table(lim, 1)

    def rise(v):
        return climb(v0, v, up) if v > v0 else []

    def drop(v):
        return fall(v, v1, down) if v > v1 else []

    def need(v):
        return (climb_path(v0, v, up) if v > v0 else 0.0) + (climb_path(v1, v, down) if v > v1
                                                                  else 0.0)

    low = max(v0, v1)
    if need(low) > length * (1 + 1e-9):
        return None
    peak = highest(need, low, feed, length) if feed > low else low
    head, tail = rise(peak), drop(peak)
    rest = length - run(head) - run(tail)
    cruise = [(rest / peak, 0.0, 0.0, peak)] if rest > 0 and peak > 0 else []
    return head + cruise + tail
