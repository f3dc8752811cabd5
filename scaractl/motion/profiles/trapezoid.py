"""The trapezoid: constant acceleration, cruise, constant deceleration (triangular when short).

Acceleration jumps at every phase switch, so its jerk is unbounded; sampled every Ts the
jump shows as A / Ts (the paper's baseline).
"""

from __future__ import annotations

import math

import numpy as np

from scaractl.motion.profiles.section import LimitArrays, Limits

#: A polynomial piece: its duration [s] and its six ascending coefficients (a tuple or an
#: array; the plan packs them into one array).
Piece = tuple[float, "tuple[float, ...] | np.ndarray"]


def ramp(s0: float, v0: float, acc: float, T: float) -> Piece:
    """Constant acceleration ``acc`` for ``T`` seconds from (s0, v0)."""
    return T, (s0, v0, acc / 2.0, 0.0, 0.0, 0.0)


def cruise(s0: float, v: float, T: float) -> Piece:
    return T, (s0, v, 0.0, 0.0, 0.0, 0.0)


def _root_of_rest(v2: float, braking: float) -> float:
    """sqrt(v2 - braking), 0 where the difference is rounding (sqrt would magnify it)."""
    rest = v2 - braking
    return math.sqrt(rest) if rest > 1e-9 * v2 else 0.0


class Trapezoid:
    name = "trapezoid"

    @staticmethod
    def distance(v0: float, v1: float, lim: Limits) -> float:
        """Path length of a speed change v0 -> v1 [mm]."""
        if lim.bands:
            side = 0 if v1 > v0 else 1
            return sum(_run(a, b, acc) for a, b, acc in _spans(min(v0, v1), max(v0, v1),
                                                                 _table(lim, side)))
        a = lim.accel if v1 > v0 else lim.decel
        return abs(v1 * v1 - v0 * v0) / (2.0 * a)

    @staticmethod
    def max_entry(v_exit: float, length: float, lim: Limits) -> float:
        """Highest entry speed that can still brake to ``v_exit`` within ``length``."""
        if lim.bands:
            return _reach(v_exit, length, _table(lim, 1))
        return math.sqrt(v_exit * v_exit + 2.0 * lim.decel * length)

    @staticmethod
    def max_exit(v_entry: float, length: float, lim: Limits) -> float:
        """Highest exit speed reachable by accelerating from ``v_entry`` within ``length``."""
        if lim.bands:
            return _reach(v_entry, length, _table(lim, 0))
        return math.sqrt(v_entry * v_entry + 2.0 * lim.accel * length)

    @staticmethod
    def min_exit(v_entry: float, length: float, lim: Limits, above: float = -1.0) -> float:
        """Lowest exit speed reachable by braking from ``v_entry`` within ``length``
        (``above``: as :meth:`Quintic.min_exit` takes it; not needed here)."""
        if lim.bands:
            for lo, hi, acc in reversed(_spans(0.0, v_entry, _table(lim, 1))):
                need = _run(lo, hi, acc)
                if need >= length:
                    return _root_of_rest(hi * hi, 2.0 * acc * length)
                length -= need
            return 0.0
        return _root_of_rest(v_entry * v_entry, 2.0 * lim.decel * length)

    @staticmethod
    def peak(length: float, v0: float, feed: float, v1: float, lim: Limits) -> float:
        """Cruise speed: the feed, or the lowered peak of a move too short to reach it."""
        a, d = lim.accel, lim.decel
        vx2 = (2.0 * a * d * length + d * v0 * v0 + a * v1 * v1) / (a + d)
        return min(feed, math.sqrt(max(vx2, 0.0)))

    def plan(self, length: float, v0: float, a0: float, feed: float, v1: float, lim: Limits,
             s0: float = 0.0, jerk_ref: float | None = None,
             ceiling: float = 0.0) -> list[Piece] | None:
        """Pieces from (s0, v0) to (s0 + length, v1); ``None`` if the length cannot honour it.

        ``a0`` is ignored: a trapezoid's acceleration may jump. One section of
        :meth:`plan_batch`; with speed bands, :func:`_banded_plan`.
        """
        if lim.bands:
            return _banded_plan(length, v0, feed, v1, lim, s0)
        try:
            _, T, c = self.plan_batch(np.array([length]), np.array([v0]), np.array([feed]),
                                      np.array([v1]), LimitArrays.of([lim]))
        except ValueError:
            return None
        c[:, 0] += s0
        return list(zip(T.tolist(), c))

    @staticmethod
    def plan_batch(length, v0, feed, v1, lim) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """:meth:`plan` for many sections from rest acceleration at once (arrays; ``lim`` a
        :class:`LimitArrays`). Returns (owner, T, coeffs): for each piece, the index of its
        section in the batch, its duration and its coefficients (m, 6), in order.
        Raises ValueError naming the first section whose length cannot honour its speeds."""
        a, d = lim.accel, lim.decel
        vx2 = (2.0 * a * d * length + d * v0 * v0 + a * v1 * v1) / (a + d)
        vp = np.minimum(feed, np.sqrt(np.maximum(vx2, 0.0)))
        acc1 = np.where(vp > v0, a, -d)
        t1 = np.abs(vp - v0) / np.abs(acc1)
        h1 = (v0 + vp) / 2.0 * t1
        acc3 = np.where(v1 < vp, -d, a)
        t3 = np.abs(v1 - vp) / np.abs(acc3)
        h3 = (vp + v1) / 2.0 * t3
        lc = cruise_lengths(length, h1, h3, vp)
        zero = np.zeros(len(length))
        return pack_phases(t1, lc, t3, vp, h1, np.stack([zero, v0, acc1 / 2.0, zero, zero, zero], 1),
                           np.stack([h1 + lc, vp, acc3 / 2.0, zero, zero, zero], 1))


def _table(lim: Limits, side: int) -> list[tuple[float, float]]:
    """``(speed, acceleration)`` of each speed band of ``lim``, ascending, the last the
    section's own at any speed; ``side`` 0 speeding up, 1 slowing down. A band holds between
    the speed of the one below and its own (the acceleration may step between them)."""
    return [(b[0], b[2] if side else b[1]) for b in lim.bands] + [
        (math.inf, lim.decel if side else lim.accel)]


def _spans(lo: float, hi: float, table) -> list[tuple[float, float, float]]:
    """The bands a speed change between ``lo`` and ``hi`` [mm/s] crosses: ``(v_lo, v_hi,
    acceleration)`` each, ascending."""
    out = []
    for speed, accel in table:
        if speed <= lo:
            continue
        top = min(speed, hi)
        out.append((lo, top, accel))
        lo = top
        if top >= hi:
            break
    return out


def _run(lo: float, hi: float, accel: float) -> float:
    """The path of a speed change from ``lo`` to ``hi`` at ``accel`` [mm]."""
    return (hi * hi - lo * lo) / (2.0 * accel)


def _reach(v_known: float, length: float, table) -> float:
    """The highest speed a rise from ``v_known`` [mm/s] reaches within ``length`` [mm] at the
    acceleration of each band in turn."""
    v = v_known
    for speed, accel in table:
        if speed <= v:
            continue
        need = _run(v, speed, accel)
        if need >= length:
            return math.sqrt(v * v + 2.0 * accel * length)
        length -= need
        v = speed
    return v


def _banded_plan(length: float, v0: float, feed: float, v1: float, lim: Limits,
                 s0: float) -> list[Piece] | None:
    """The trapezoid of a section with speed bands: up from ``v0`` at each band's
    acceleration to the highest peak whose rise and fall fit (at most ``feed``, or ``v0``
    where it enters faster: then down to the feed first where that fits), a cruise, down to
    ``v1``; None where the speed change does not fit."""
    up, down = _table(lim, 0), _table(lim, 1)

    def path(lo, hi, table):
        return sum(_run(a, b, acc) for a, b, acc in _spans(lo, hi, table))

    def ramps(lo, hi, table, rising):
        spans = _spans(lo, hi, table)
        if rising:
            return [((b - a) / acc, acc, a) for a, b, acc in spans]
        return [((b - a) / acc, -acc, b) for a, b, acc in reversed(spans)]

    head = []
    if v0 > feed:                      # entered faster than the feed: down to it first
        if feed >= v1 and path(feed, v0, down) + path(v1, feed, down) <= length * (1 + 1e-9):
            head = ramps(feed, v0, down, rising=False)
            length, v0 = max(length - path(feed, v0, down), 0.0), feed    # (rounding: >= 0)
        else:
            feed = v0
    low = max(v0, v1)
    if path(v0, low, up) + path(v1, low, down) > length * (1 + 1e-9) + 1e-12:
        return None
    if feed > low:
        v2 = lambda v: path(v0, v, up) + path(v1, v, down)    # noqa: E731 - rises with v
        lo, hi = low, feed
        if v2(hi) <= length:
            lo = hi
        for _ in range(200):
            if hi - lo <= 1e-12 * hi:
                break
            mid = 0.5 * (lo + hi)
            lo, hi = (mid, hi) if v2(mid) <= length else (lo, mid)
        peak = lo
    else:
        peak = low
    rest = length - path(v0, peak, up) - path(v1, peak, down)
    cruise = [(rest / peak, 0.0, peak)] if rest > 0 and peak > 0 else []
    out, s = [], s0
    for T, acc, v in head + ramps(v0, peak, up, True) + cruise + ramps(v1, peak, down, False):
        if T > 0:
            out.append((T, (s, v, acc / 2.0, 0.0, 0.0, 0.0)))
            s += v * T + acc * T * T / 2.0
    return out


#: How far the speed changes of a section planned in a batch may overrun its length, rounding
#: [mm] (besides 1e-12 of the length): a change between speeds that differ by 1e-9 of
#: themselves has a length known to about 1e-7 of itself (measured: 1.1e-12 mm over a
#: section of 3e-5 mm, at 19 mm/s less 2e-8 mm/s). Only the batch planners take it: there an
#: overrun is an error; the searches of ``plan`` use the strict test to choose a peak speed.
OVERRUN = 1e-10


def cruise_lengths(length, h1, h3, vp) -> np.ndarray:
    """What is left to cruise after the two speed changes; ValueError(index) where nothing is
    (the first section whose length cannot honour its speeds, beyond :data:`OVERRUN`)."""
    lc = length - h1 - h3
    bad = (lc < -np.maximum(1e-12 * np.maximum(1.0, length), OVERRUN)) | ((lc > 0) & (vp <= 0))
    if bad.any():
        raise ValueError(int(np.argmax(bad)))
    return np.maximum(lc, 0.0)


def pack_phases(t1, lc, t3, vp, h1, first, last):
    """Sections of (speed change, cruise, speed change) as pieces: (owner, T, coeffs (m, 6)),
    the phases of zero duration left out. ``first`` / ``last``: the changes' coefficients."""
    n = len(t1)
    T = np.stack([t1, np.divide(lc, vp, out=np.zeros(n), where=lc > 0), t3], axis=1)
    zero = np.zeros(n)
    c = np.stack([first, np.stack([h1, vp, zero, zero, zero, zero], axis=1), last], axis=1)
    keep = T > 0
    return np.repeat(np.arange(n), 3)[keep.ravel()], T[keep], c[keep]
