"""The speed bands' climb as compiled kernels (:func:`~scaractl.motion.profiles.bands.climb`):
the look-ahead asks a banded section for the path of many speed changes (a bisection for
each highest entry or exit speed), each a walk over its bands (up to the 19 of
:data:`~scaractl.motion.limits.BAND_SHARES` and the section's own limits), and each S-curve
piece whose joints bind chooses its shares of their jerk by the time from rest to rest."""

from __future__ import annotations

import math

import numpy as np

from scaractl.motion.compiled import kernel, part


@kernel
def climb_phases(v0, v1, table, w0, w1):
    """The phases ``(T, j, a, v)`` (m, 4) of the fastest rise from ``v0`` to ``v1`` > ``v0``
    [mm/s] under ``table`` (n, 3): each band's speed, acceleration and jerk, ascending, the
    last at any speed; starting with the acceleration sqrt(``w0``), ending with sqrt(``w1``)."""
    n = table.shape[0]
    spans = np.empty((n, 4))                 # (v_lo, v_hi, A, J) of the bands it crosses
    count = 0
    lo = v0
    for i in range(n):
        speed = table[i, 0]
        if speed <= lo:
            continue
        hi = min(speed, v1)
        spans[count, 0], spans[count, 1] = lo, hi
        spans[count, 2], spans[count, 3] = table[i, 1], table[i, 2]
        count += 1
        lo = hi
        if hi >= v1:
            break
    # g at each span's start, and the ramp-down bound W at each span's end
    g_lo = np.empty(count)
    g = 0.0
    for k in range(count):
        g_lo[k] = g
        g += spans[k, 3] * (spans[k, 1] - spans[k, 0])
    ahead = np.full(count, w1)
    for k in range(count - 2, -1, -1):
        lo, hi, accel, jerk = spans[k + 1, 0], spans[k + 1, 1], spans[k + 1, 2], spans[k + 1, 3]
        ahead[k] = min(accel * accel, ahead[k + 1] + 2.0 * jerk * (hi - lo))
    out = np.empty((3 * count, 4))
    m = 0
    ends = np.empty(3)
    jerks = np.empty(3)
    for k in range(count):
        lo, hi, accel, jerk = spans[k, 0], spans[k, 1], spans[k, 2], spans[k, 3]
        ga, w_end = g_lo[k], ahead[k]
        gb = ga + jerk * (hi - lo)
        cap = accel * accel
        meet_up = (cap - w0) / 2.0               # w0 + 2 g = A^2
        meet_down = gb + (w_end - cap) / 2.0     # W + 2 (gb - g) = A^2
        if meet_up <= meet_down:
            turns = 3
            ends[0], jerks[0] = meet_up, jerk
            ends[1], jerks[1] = meet_down, 0.0
            ends[2], jerks[2] = gb, -jerk
        else:
            turns = 2
            ends[0], jerks[0] = (w_end + 2.0 * gb - w0) / 4.0, jerk
            ends[1], jerks[1] = gb, -jerk
        start = ga
        a_start = math.sqrt(max(0.0, min(w0 + 2.0 * ga, cap, w_end + 2.0 * (gb - ga))))
        for t in range(turns):
            end, j = min(max(ends[t], ga), gb), jerks[t]
            if end > start:
                # a^2 at ``end``: the lowest of the span's three bounds there
                a_end = math.sqrt(max(0.0, min(w0 + 2.0 * end, cap, w_end + 2.0 * (gb - end))))
                T = (a_end - a_start) / j if j != 0.0 else (end - start) / (jerk * accel)
                out[m, 0], out[m, 1], out[m, 2] = T, j, a_start
                out[m, 3] = lo + (start - ga) / jerk
                m += 1
                start, a_start = end, a_end
    return out[:m]


@part
def climb_length(v0, v1, table, w0, w1):
    """The path [mm] of :func:`climb_phases` (their sum in their order, as
    :func:`~scaractl.motion.profiles.bands.run` takes it)."""
    return _travel(climb_phases(v0, v1, table, w0, w1), 0.0, 0.0)[1]


@part
def _travel(phases, took, path):
    """``took`` [s] and ``path`` [mm] with the time and the path of ``phases`` (m, 4: T, j, a,
    v) added, one phase after the other."""
    for k in range(phases.shape[0]):
        T, j, a, v = phases[k, 0], phases[k, 1], phases[k, 2], phases[k, 3]
        took += T
        path += v * T + a * T * T / 2.0 + j * T * T * T / 6.0
    return took, path


@part
def rest_to_rest(length, cap, up, down):
    """The time [s] of the fastest motion over ``length`` [mm] from rest to rest no faster
    than ``cap`` [mm/s] under the bands ``up`` (speeding up) and ``down`` (slowing down), as
    :func:`~scaractl.motion.profiles.bands.plan` makes it: a rise to the highest peak whose
    rise and fall fit, a cruise there, a fall (the peak to 1e-12 of the cap).

    The highest peak whose path fits: regula falsi on the path's excess over the length (it
    grows with the peak), the Illinois way (the end kept twice in a row counts half), a
    bisection wherever a step falls outside the bracket: the method of bands.bracket, which
    the law's own plan takes, written here for the compiled path (a kernel cannot call that
    one's Python function). The cap is tried first."""
    lo, hi = 0.0, cap
    over_lo, over_hi, kept = -length, 0.0, 0
    for i in range(101):
        if i == 0:
            peak = cap
        else:
            if hi - lo <= 1e-12 * cap:
                break
            peak = hi - over_hi * (hi - lo) / (over_hi - over_lo)
            if not lo < peak < hi:
                peak = 0.5 * (lo + hi)
        path = 0.0                           # the rise to the peak and the fall from it
        for table in (up, down):
            path += _travel(climb_phases(0.0, peak, table, 0.0, 0.0), 0.0, 0.0)[1]
        over = path - length
        if i == 0:
            if over <= 0.0:
                lo = cap
                break
            over_hi = over
        elif over <= 0.0:
            lo, over_lo = peak, over
            if kept == -1:
                over_hi *= 0.5
            kept = -1
        else:
            hi, over_hi = peak, over
            if kept == 1:
                over_lo *= 0.5
            kept = 1
    if lo <= 0.0:
        return math.inf
    took = path = 0.0                        # the rise and the fall at the peak found
    for table in (up, down):
        took, path = _travel(climb_phases(0.0, lo, table, 0.0, 0.0), took, path)
    return took + max(length - path, 0.0) / lo


@part
def banded_rest_to_rest(length, cap, bands, accel, decel, jerk):
    """:func:`rest_to_rest` under the bands ``bands`` (n, 4: speed, accel, decel, jerk,
    ascending) below the limits ``accel``, ``decel``, ``jerk``: the tables of both sides made
    here (each limit no higher than the bands' below it), as
    :func:`~scaractl.motion.profiles.bands.table` makes them (numpy's few-row calls there cost
    more than this climb)."""
    n = bands.shape[0]
    up, down = np.empty((n + 1, 3)), np.empty((n + 1, 3))
    lowest_a, lowest_d, least = math.inf, math.inf, math.inf
    for i in range(n + 1):
        if i < n:
            speed, a, d, j = bands[i, 0], bands[i, 1], bands[i, 2], bands[i, 3]
        else:
            speed, a, d, j = math.inf, accel, decel, jerk
        lowest_a, lowest_d, least = min(lowest_a, a), min(lowest_d, d), min(least, j)
        up[i, 0], up[i, 1], up[i, 2] = speed, lowest_a, least
        down[i, 0], down[i, 1], down[i, 2] = speed, lowest_d, least
    return rest_to_rest(length, cap, up, down)


@kernel
def pieces_rest_to_rest(length, cap, accel, decel, jerk, bands, first):
    """:func:`banded_rest_to_rest` of many pieces at once [s]: piece k over ``length[k]``
    [mm] under ``cap[k]`` [mm/s], its limits ``accel[k]``, ``decel[k]``, ``jerk[k]`` and its
    bands ``bands[first[k]:first[k + 1]]`` (rows of speed, accel, decel, jerk); inf where a
    cap or a limit is not finite and > 0."""
    out = np.empty(length.shape[0])
    for k in range(length.shape[0]):
        c, a, d, j = cap[k], accel[k], decel[k], jerk[k]
        if not (0.0 < c < math.inf and 0.0 < a < math.inf and 0.0 < d < math.inf
                and 0.0 < j < math.inf):
            out[k] = math.inf
        else:
            out[k] = banded_rest_to_rest(length[k], c, bands[first[k]:first[k + 1]], a, d, j)
    return out

