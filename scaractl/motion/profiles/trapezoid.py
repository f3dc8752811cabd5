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
        a = lim.accel if v1 > v0 else lim.decel
        return abs(v1 * v1 - v0 * v0) / (2.0 * a)

    @staticmethod
    def max_entry(v_exit: float, length: float, lim: Limits) -> float:
        """Highest entry speed that can still brake to ``v_exit`` within the last ``length``
        of the section (under its limits at points where it has them)."""
        if lim.points is not None:
            return math.sqrt(lim.points.tail(length).fall(v_exit * v_exit)[0])
        return math.sqrt(v_exit * v_exit + 2.0 * lim.decel * length)

    @staticmethod
    def max_exit(v_entry: float, length: float, lim: Limits) -> float:
        """Highest exit speed reachable by accelerating from ``v_entry`` within the last
        ``length`` of the section."""
        if lim.points is not None:
            return math.sqrt(lim.points.tail(length).rise(v_entry * v_entry)[-1])
        return math.sqrt(v_entry * v_entry + 2.0 * lim.accel * length)

    @staticmethod
    def min_exit(v_entry: float, length: float, lim: Limits, above: float = -1.0) -> float:
        """Lowest exit speed reachable by braking from ``v_entry`` within the last ``length``
        of the section (``above``: as :meth:`Quintic.min_exit` takes it; not needed here)."""
        if lim.points is not None:
            return math.sqrt(max(lim.points.tail(length).stop(v_entry * v_entry)[-1], 0.0))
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
        :meth:`plan_batch`, or under its limits at points where it has them
        (:meth:`~scaractl.motion.profiles.pointwise.PointLimits.plan`, the last ``length``).
        """
        if lim.points is not None:
            planned = lim.points.tail(length).plan(v0, feed, v1, s0)
            return None if planned is None else list(zip(planned[0].tolist(), planned[1]))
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
