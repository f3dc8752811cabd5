"""The jerk-limited time-optimal profile, planned by the ruckig library on the path parameter.

Ruckig (Berscheid & Kroeger, RSS 2021) gives the time-optimal motion under speed,
acceleration and jerk limits from any state. Its seven phases (plus a brake pre-phase when
the start violates the limits) are constant-jerk pieces, turned here into polynomials.
A section with speed bands (higher limits at lower speeds) is planned by
:mod:`~scaractl.motion.profiles.bands` instead (ruckig's profile where it has one band): its
states need the bands' jerk, which the section's own limits may not allow, so a change of plan
mid-way (a feed change, a stop) is planned under the bands too.
"""

from __future__ import annotations

import math

import ruckig

from scaractl.motion.profiles import bands
from scaractl.motion.profiles.roots import cubic_root
from scaractl.motion.profiles.section import Limits
from scaractl.motion.profiles.trapezoid import Piece


class SCurve:
    name = "scurve"

    @staticmethod
    def distance(v0: float, v1: float, lim: Limits) -> float:
        """Shortest length of a jerk-limited speed change v0 -> v1 with a = 0 at both ends."""
        if _banded(lim, min(v0, v1)):
            return bands.distance(v0, v1, lim)
        return _distance(v0, v1, lim)

    def _invert(self, v_known: float, length: float, lim: Limits, upward: bool) -> float:
        """The higher speed of a change that uses exactly ``length`` (the distance law solved
        in closed form, :func:`_higher`; with speed bands, :func:`bands.highest` on theirs)."""
        if length <= 0:
            return v_known
        if _banded(lim, v_known):
            most = max([lim.accel, lim.decel, *(max(b[1], b[2]) for b in lim.bands)])
            return bands.highest(bands.rise_law(v_known, lim, upward), v_known,
                                 v_known + math.sqrt(2 * most * length) + 1.0, length)
        return _higher(v_known, length, lim.accel if upward else lim.decel, lim.jerk)

    def max_entry(self, v_exit: float, length: float, lim: Limits) -> float:
        return self._invert(v_exit, length * (1 - 1e-9), lim, upward=False)

    def max_exit(self, v_entry: float, length: float, lim: Limits) -> float:
        return self._invert(v_entry, length * (1 - 1e-9), lim, upward=True)

    def min_exit(self, v_entry: float, length: float, lim: Limits, above: float = -1.0) -> float:
        """Lowest exit speed reachable by braking from ``v_entry`` within ``length``; with
        ``above`` (>= 0: the speed the caller wants to reach, as :meth:`Quintic.min_exit`
        takes it), a speed at or below ``above`` only where braking to ``above`` fits
        (``above`` itself under speed bands), else the lowest reachable speed above it. The
        path of a fall need not grow as its end speed falls (from rest acceleration to rest
        acceleration a longer change can be shorter; with speed bands its last ramp may end in
        a band of higher jerk): a stop that fits does not mean that braking to ``above``
        does."""
        banded = _banded(lim, above if above >= 0 else 0.0)
        fall = (bands.fall_law(v_entry, lim) if banded
                else lambda v: _distance(v_entry, v, lim))
        if banded:
            return _lowest_exit(fall, v_entry, length, above)
        if _distance(v_entry, 0.0, lim) <= length * (1 + 1e-9):
            lowest = 0.0
        else:
            lo, hi = 0.0, v_entry
            for _ in range(60):
                mid = 0.5 * (lo + hi)
                if _distance(v_entry, mid, lim) <= length * (1 - 1e-9):
                    hi = mid
                else:
                    lo = mid
            lowest = hi
        if 0.0 <= above < v_entry and lowest <= above and fall(above) > length * (1 + 1e-9):
            return _lowest_exit(fall, v_entry, length, above)
        return lowest

    @staticmethod
    def peak(length: float, v0: float, feed: float, v1: float, lim: Limits) -> float:
        return feed

    def plan(self, length: float, v0: float, a0: float, feed: float, v1: float, lim: Limits,
             s0: float = 0.0, jerk_ref: float | None = None,
             ceiling: float = 0.0) -> list[Piece] | None:
        """Ruckig's time-optimal pieces from (s0, v0, a0) to (s0 + length, v1, 0); a section
        with limits at its points (a piece from rest to rest whose joints bind) to rest by the
        jerk-limited sweep under them (:mod:`~scaractl.motion.profiles.jerk_points`), where it
        finds a motion from that state (else under its own limits, up to their cap)."""
        if length <= 0 and v0 == v1 and a0 == 0:
            return []
        if lim.points is not None and v1 == 0.0:
            planned = lim.points.plan(length, v0, a0, feed, s0)
            if planned is not None:
                return planned
            feed = min(feed, lim.points.box)     # (the limits hold up to their own cap)
        if lim.bands and v1 <= feed and (a0 != 0 or _banded(lim, min(v0, v1))):
            phases = bands.plan(length, v0, feed, v1, lim, a0)
            if phases is None:
                return None
            return _pieces(_land_exactly(_placed(phases), length, lim), s0)
        inp = ruckig.InputParameter(1)
        inp.current_position, inp.current_velocity, inp.current_acceleration = [0.0], [v0], [a0]
        inp.target_position, inp.target_velocity, inp.target_acceleration = [length], [v1], [0.0]
        inp.min_velocity = [0.0]
        inp.max_acceleration, inp.min_acceleration = [lim.accel], [-lim.decel]
        inp.max_jerk = [lim.jerk]
        # entering above the feed (a change came too late to brake before the junction), the
        # feed is first approached with ruckig's brake phase; if that does not fit, brake along
        trajectory = None
        for top in dict.fromkeys((max(feed, v1), max(feed, v1, v0))):
            inp.max_velocity = [top]
            trajectory = _calculate(inp)
            if trajectory is not None:
                break
        if trajectory is None:
            return None
        phases = _land_exactly(_phases(trajectory), length, lim)
        return _pieces(phases, s0)


def _distance(v0: float, v1: float, lim: Limits) -> float:
    """:meth:`SCurve.distance` under the section's own limits alone (no bands) [mm]."""
    return _change(v0, v1, lim.accel if v1 > v0 else lim.decel, lim.jerk)


def _change(v0: float, v1: float, a: float, j: float) -> float:
    """The path [mm] of the speed change v0 -> v1 at the acceleration ``a``, jerk ``j``."""
    dv = abs(v1 - v0)
    if dv >= a * a / j:
        return (v0 + v1) / 2.0 * (dv / a + a / j)
    return (v0 + v1) * math.sqrt(dv / j)


def _higher(v: float, length: float, a: float, j: float) -> float:
    """The speed v + d [mm/s] whose change from ``v`` (either way) at the acceleration ``a``
    and jerk ``j`` takes exactly ``length`` [mm] (:func:`_distance` inverted): where the ramps
    reach ``a`` (d >= a^2 / j), the root of the quadratic (2 v + d) (d / a + a / j) = 2 L;
    below, d = w^2 with w^3 + 2 v w = L sqrt(j), by Newton's method from an upper bound (the
    cubic is increasing and convex for w > 0, so the iterates fall onto the root). Never a
    speed whose path, as :func:`_distance` computes it, exceeds ``length``."""
    knee = a * a / j                         # the change whose ramps just reach ``a``
    if length >= (2.0 * v + knee) * a / j:
        b, c = a / j + 2.0 * v / a, 2.0 * (v * a / j - length)      # d^2 / a + b d + c = 0
        found = v + 2.0 * -c / (b + math.sqrt(b * b - 4.0 * c / a))
    else:
        w = cubic_root(2.0 * v, length * math.sqrt(j))
        found = v + w * w
    for _ in range(4):      # rounding: the root's path can come out an ulp or two over
        if _change(v, found, a, j) <= length:
            return found
        found = math.nextafter(found, v)
    # (a change within a few ulps of ``v``): the highest speed whose path, as _distance
    # computes it, is within ``length``, by bisection below the root
    lo, hi = v, found
    for _ in range(60):
        mid = 0.5 * (lo + hi)
        if _change(v, mid, a, j) <= length:
            lo = mid
        else:
            hi = mid
    return lo


def _banded(lim: Limits, low: float) -> bool:
    """Whether a speed change whose lowest speed is ``low`` [mm/s] reaches into ``lim``'s
    speed bands (above the highest, the section's own limits are all there is: the plain law,
    as fast and to the same bits as a section without bands)."""
    return bool(lim.bands) and low < lim.bands[-1][0]


def _lowest_exit(fall, v_entry: float, length: float, above: float) -> float:
    """The lowest speed v, at least ``above`` (where that is >= 0), whose fall from
    ``v_entry`` (path ``fall(v)`` [mm]) fits ``length``. The path need not shrink as v rises
    (:meth:`SCurve.min_exit`), so the fitting speeds are searched on a grid first, then the
    lowest fitting one refined (:func:`bands.bracket`)."""
    low = min(max(above, 0.0), v_entry)
    if fall(low) <= length * (1 + 1e-9):   # (the passes' highest entries leave 1e-9 of it)
        return low
    length *= 1 - 1e-9
    grid = [low + (v_entry - low) * k / 32 for k in range(33)]
    k = next(i for i, v in enumerate(grid) if fall(v) <= length)
    # between grid[k - 1], which does not fit, and grid[k], which does
    return bands.bracket(lambda v: -fall(v), grid[k - 1], grid[k], -length)[1]


def brake(s0: float, v0: float, a0: float, lim: Limits) -> list[Piece]:
    """The fastest jerk-limited stop from (s0, v0, a0): speed and acceleration 0 at the end
    (under the section's speed bands where it has them, :func:`bands.stop`)."""
    phases = bands.stop(v0, a0, lim) if lim.bands else None
    if phases is not None:
        return _pieces(_placed(phases), s0)
    inp = ruckig.InputParameter(1)
    inp.control_interface = ruckig.ControlInterface.Velocity
    inp.current_position, inp.current_velocity, inp.current_acceleration = [0.0], [v0], [a0]
    inp.target_velocity, inp.target_acceleration = [0.0], [0.0]
    inp.max_velocity, inp.min_velocity = [max(v0, 1e-9)], [0.0]
    inp.max_acceleration, inp.min_acceleration = [lim.accel], [-lim.decel]
    inp.max_jerk = [lim.jerk]
    trajectory = _calculate(inp)
    if trajectory is None:
        raise RuntimeError(f"ruckig cannot stop from {v0} mm/s, {a0} mm/s^2")
    return _pieces(_phases(trajectory), s0)


def _phases(trajectory) -> list[tuple]:
    """The constant-jerk phases ``(T, j, a, v, p)`` of ruckig's profile, brake phase first."""
    prof = trajectory.profiles[0][0]
    phases = []
    if prof.brake.duration > 0:
        phases += list(zip(prof.brake.t, prof.brake.j, prof.brake.a, prof.brake.v, prof.brake.p))
    phases += list(zip(prof.t, prof.j, prof.a, prof.v, prof.p))
    return [ph for ph in phases if ph[0] > 0]


def _placed(phases: list[bands.Phase]) -> list[tuple]:
    """Phases ``(T, j, a, v)`` of :mod:`bands` as ruckig's ``(T, j, a, v, p)``, p from 0."""
    out, p = [], 0.0
    for T, j, a, v in phases:
        out.append((T, j, a, v, p))
        p += v * T + a * T * T / 2.0 + j * T ** 3 / 6.0
    return out


def _pieces(phases, s0: float) -> list[Piece]:
    return [(T, (s0 + p, v, a / 2.0, j / 6.0, 0.0, 0.0)) for T, j, a, v, p in phases]


def _land_exactly(phases: list[tuple], length: float, lim: Limits) -> list[tuple]:
    """Ruckig's phases ``(T, j, a, v, p)`` corrected to end at exactly ``length``.

    Ruckig lands within about 1e-8 of its target. The error is taken up by lengthening or
    shortening a cruise phase, which keeps every limit and every continuity exact; a profile
    without a cruise (which then peaks below the feed) is scaled by ``length / end`` instead.
    """
    if not phases:
        return phases
    T, j, a, v, p = phases[-1]
    error = length - (p + v * T + a * T * T / 2.0 + j * T**3 / 6.0)
    if error == 0.0:
        return phases
    for k, (T, j, a, v, p) in enumerate(phases):
        if j == 0 and abs(a) <= 1e-12 * lim.accel and v > 0 and T + error / v > 0:
            head = phases[:k] + [(T + error / v, j, a, v, p)]
            return head + [(T2, j2, a2, v2, p2 + error) for T2, j2, a2, v2, p2 in phases[k + 1:]]
    f = length / (length - error)
    return [(T, j * f, a * f, v * f, p * f) for T, j, a, v, p in phases]


def _calculate(inp: ruckig.InputParameter) -> ruckig.Trajectory | None:
    trajectory = ruckig.Trajectory(1)
    try:
        result = ruckig.Ruckig(1).calculate(inp, trajectory)
    except (RuntimeError, ruckig.RuckigError):
        return None
    return trajectory if result in (ruckig.Result.Working, ruckig.Result.Finished) else None
