"""A chain of sections passed at speed between two stops, planned as one motion by the
S-curve's jerk-limited sweep along all their points (docs/motion.md, "Chains at their
points").

A line into a corner path into a line, each piece planned on its own limits, meets the next at
a junction speed and zero acceleration, and holds on every point the cap of its worst: the
sweep (:mod:`~scaractl.motion.profiles.jerk_points`) along the points of all of them is one
motion from rest to rest that brakes into a corner only as hard and as late as the joints
there need, and speeds up out of it while still in it. Its steps are cut where the sections
meet, so that each section's pieces move along its own length, as every plan's do.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from scaractl.motion.profiles.jerk_points import LANDING, JerkPoints
from scaractl.motion.profiles.profile import derivative_coefficients, horner, shift

#: Bisection steps for the time a step crosses a junction (of 0.5 ms: to 1e-19 s).
CROSSING_BISECTIONS = 52
#: Where inside each step :meth:`ChainPoints.holds` checks the limits [shares of it].
INSIDE = (0.25, 0.5, 0.75, 1.0)
#: The creep that covers what is left where the arm stands so close to the chain's end that
#: the sweep's steps cannot land there (within :data:`CREEP_MOST` [mm] of it): the quintic
#: smoothstep over d [mm] in T = max(CREEP_SHORTEST, cbrt(60 d / CREEP_JERK)) [s], its jerk
#: at most CREEP_JERK [mm/s^3] (a thousandth of the TCP's and of the joints' usual limits).
CREEP_MOST, CREEP_SHORTEST, CREEP_JERK = 0.01, 0.01, 100.0


@dataclass(frozen=True, eq=False)
class ChainPoints:
    """The limits at the points of a chain of sections (``points``, s from the chain's start
    [mm]), where each section starts along it and where it ends (``offsets`` (n + 1,) [mm]),
    and the joints' whole speed, acceleration and jerk limits (``whole`` (3, 4)), which its
    motion keeps inside its steps too (:meth:`holds`)."""

    points: JerkPoints
    offsets: np.ndarray
    whole: np.ndarray

    @property
    def length(self) -> float:
        return float(self.offsets[-1])

    def duration(self, feed: float) -> float:
        """The chain's time [s] from rest to rest under ``feed`` [mm/s] (inf where the sweep
        finds no motion)."""
        return self.points.duration(feed)

    def plan(self, link: int, s_loc: float, feed: float, v0: float = 0.0, a0: float = 0.0):
        """The motion from (``s_loc`` [mm] along the chain's section ``link``, ``v0`` [mm/s],
        ``a0`` [mm/s^2]) to rest at the chain's end under ``feed`` [mm/s]: (links (m,), T (m,)
        [s], coeffs (m, 6), s along each's section), or None."""
        at = float(self.offsets[link]) + s_loc
        left = self.length - at
        rest = v0 == 0.0 and a0 == 0.0
        planned = None if rest and left <= LANDING * self.length else self.points.plan(
            left, v0, a0, feed, at)
        if (planned is None and rest and left <= CREEP_MOST
                and link == len(self.offsets) - 2):
            d = max(left, 0.0)
            T = max(CREEP_SHORTEST, (60.0 * d / CREEP_JERK) ** (1.0 / 3.0))
            c = np.array([[s_loc, 0.0, 0.0, 10.0 * d / T ** 3, -15.0 * d / T ** 4,
                           6.0 * d / T ** 5]])
            return np.array([link]), np.array([T]), c
        return None if planned is None else self.split(planned)

    def stop(self, link: int, s_loc: float, v: float, a: float):
        """The stop from (``s_loc`` along section ``link``, ``v`` [mm/s], ``a`` [mm/s^2]) that
        the sweep keeps safe from its states, as :meth:`plan` gives pieces; None where it does
        not stand within the chain or keep the limits."""
        at = float(self.offsets[link]) + s_loc
        planned = self.points.stop_pieces(self.length - at, v, a, at)
        return None if planned is None else self.split(planned)

    def holds(self, feed: float) -> bool:
        """Whether the motion from rest to rest under ``feed`` [mm/s] keeps every joint's
        speed, acceleration and jerk within its whole limit inside each step as well (the
        sweep takes them within their shares at the steps' starts; along a corner, whose
        rates change fast, a step's jerk may take more of them by its end)."""
        p = self.points
        planned = p.plan(p.length, 0.0, 0.0, feed)
        if planned is None:
            return False
        T = np.array([t for t, _ in planned], float)
        c = np.array([x for _, x in planned], float).reshape(-1, 6)
        whole = self.whole
        for share in INSIDE:
            s, v, a, u = (horner(derivative_coefficients(c, order), share * T)
                          for order in range(4))
            for j in range(4):
                d1, d2, d3 = (np.interp(s, p.s, q[j]) for q in (p.q1, p.q2, p.q3))
                if (np.max(np.abs(d1 * v)) > whole[0, j]
                        or np.max(np.abs(d1 * a + d2 * v * v)) > whole[1, j]
                        or np.max(np.abs(d1 * u + 3.0 * d2 * v * a + d3 * v ** 3)) > whole[2, j]):
                    return False
        return True

    def split(self, planned):
        """The pieces ``[(T, coeffs)]`` along the chain (s from its start) cut where they cross
        a junction, each with its section (its link) and s along it."""
        T = np.array([t for t, _ in planned], float)
        c = np.array([x for _, x in planned], float).reshape(-1, 6)
        for edge in self.offsets[1:-1].tolist():       # (s never falls: one step crosses it)
            k = int(np.searchsorted(c[:, 0], edge, side="left")) - 1
            if k < 0 or not horner(c[k], T[k]) > edge:
                continue
            lo, hi = 0.0, float(T[k])
            for _ in range(CROSSING_BISECTIONS):
                mid = 0.5 * (lo + hi)
                if horner(c[k], mid) < edge:
                    lo = mid
                else:
                    hi = mid
            later = shift(c[k], hi)
            later[0] = horner(c[k], hi)      # (where the first part ends, at or past the edge)
            T = np.insert(T, k + 1, T[k] - hi)
            T[k] = hi
            c = np.insert(c, k + 1, later, axis=0)
        links = np.clip(np.searchsorted(self.offsets, c[:, 0], side="right") - 1, 0,
                        len(self.offsets) - 2)
        c = c.copy()
        c[:, 0] -= self.offsets[links]
        return links, T, c

