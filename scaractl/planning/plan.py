"""A whole motion: speed sections in a row, look-ahead across them, timed feed changes.

:func:`plan_motion` chooses the entry and exit speed of every section by a backward and a
forward pass with each profile's own distance law, so that no later junction cap is ever
overshot (O(number of sections)), builds each section's profile, and applies the feed
changes of ``SPEED v AT t`` at exactly their time, from whatever state the motion is in.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from math import comb

import numpy as np

from scaractl.errors import PlanningError
from scaractl.planning.profile import Profile, derivative_coefficients, horner
from scaractl.planning.quintic import Quintic
from scaractl.planning.scurve import SCurve
from scaractl.planning.section import SpeedSection
from scaractl.planning.trapezoid import Trapezoid

LAWS = {"trapezoid": Trapezoid(), "quintic": Quintic(), "scurve": SCurve()}


@dataclass(frozen=True)
class TimedFeed:
    """At program time ``time`` [s] the feed of feed-following sections becomes ``feed`` [mm/s]."""

    time: float
    feed: float


@dataclass(frozen=True)
class Plan:
    """The speed plan of a motion: one profile over all sections, in program time."""

    profile: Profile
    sections: tuple[SpeedSection, ...]
    feed_changes: tuple[TimedFeed, ...] = ()

    @property
    def duration(self) -> float:
        return self.profile.duration

    def section_times(self) -> np.ndarray:
        """(n_sections, 2): start and end time of each section [s]."""
        p = self.profile
        n = len(self.sections)
        start = np.full(n, np.nan)
        end = np.full(n, np.nan)
        idx = p.section
        first = np.searchsorted(idx, np.arange(n), side="left")
        last = np.searchsorted(idx, np.arange(n), side="right")
        has = last > first
        start[has] = p.breaks[first[has]]
        end[has] = p.breaks[last[has]]
        return np.stack([start, end], axis=1)


def shift(c: np.ndarray, tau: float) -> np.ndarray:
    """Coefficients of the same polynomial about a new origin ``tau`` (Taylor shift)."""
    n = len(c)
    out = np.zeros(n)
    for k in range(n):
        out[k] = sum(comb(m, k) * c[m] * tau ** (m - k) for m in range(k, n))
    return out


def _piece_jerk(c: np.ndarray, T: float) -> float:
    j = derivative_coefficients(c, 3)
    ts = np.linspace(0.0, T, 9)
    return float(np.max(np.abs(horner(np.broadcast_to(j, (9, 3)), ts))))


class _Planner:
    def __init__(self, sections, caps) -> None:
        self.sections = sections
        self.caps = caps
        self.n = len(sections)

    def speeds(self, feeds, i, length_i, v0):
        """Backward pass: the highest exit speed of each section from ``i`` on."""
        n, secs, caps = self.n, self.sections, self.caps
        exit_cap = np.zeros(n)
        nxt = caps[n]
        for j in range(n - 1, i - 1, -1):
            exit_cap[j] = min(nxt, feeds[j])
            law = LAWS[secs[j].profile]
            length = length_i if j == i else secs[j].length
            entry = min(feeds[j], law.max_entry(exit_cap[j], length, secs[j].limits))
            if j > 0:
                nxt = min(caps[j], entry, feeds[j - 1])
        return exit_cap

    def plan_from(self, feeds, i, s_loc, v0, a0, jerk_ref, head=None, ceiling=0.0):
        """Pieces ``(section, T, coeffs)`` from a state inside section ``i`` to the end."""
        secs = self.sections
        out = []
        length_i = secs[i].length - s_loc
        exit_cap = self.speeds(feeds, i, length_i, v0)
        v_in = v0
        for j in range(i, self.n):
            sec = secs[j]
            if j == i and head is not None:
                # the section keeps its plan, unless that now runs too fast into what follows
                T, c = head[-1]
                v_in = float(horner(derivative_coefficients(c, 1)[None], np.array([T]))[0])
                pieces = None
                if v_in > exit_cap[j] * (1 + 1e-9) + 1e-9:
                    law = LAWS[sec.profile]
                    v_out = max(exit_cap[j], law.min_exit(v0, length_i, sec.limits)
                                if a0 == 0 else 0.0)
                    pieces = law.plan(length_i, v0, a0, feeds[j], v_out, sec.limits, s0=s_loc,
                                      jerk_ref=jerk_ref, ceiling=ceiling)
                if pieces is None:
                    out += [(j, T, c) for T, c in head]
                else:
                    out += [(j, T, c) for T, c in pieces]
                    v_in = v_out
                continue
            if sec.dwell > 0 or sec.length == 0:
                if sec.dwell > 0:
                    out.append((j, sec.dwell, np.zeros(6)))
                continue
            law = LAWS[sec.profile]
            length = length_i if j == i else sec.length
            start_a = a0 if j == i else 0.0
            v_out = min(exit_cap[j], law.max_exit(v_in, length, sec.limits))
            # a late feed change may leave too little room to brake to it: brake as hard as the
            # limits allow, and the next section goes on braking (caps were met by the old plan)
            lowest = law.min_exit(v_in, length, sec.limits) if start_a == 0 else 0.0
            if lowest > v_out * (1 + 1e-9) + 1e-9:
                v_out = lowest
            pieces = law.plan(length, v_in, start_a, max(feeds[j], v_out), v_out, sec.limits,
                              s0=s_loc if j == i else 0.0, jerk_ref=jerk_ref,
                              ceiling=ceiling if j == i else 0.0)
            if pieces is None:
                if j == i:
                    return None
                raise PlanningError(
                    f"section {j}: cannot go from {v_in:.6g} to {v_out:.6g} mm/s within "
                    f"{length:.6g} mm under its limits")
            out += [(j, T, c) for T, c in pieces]
            v_in = v_out
        return out


def plan_motion(sections, caps=None, feed_changes=()) -> Plan:
    """Plan sections in a row.

    ``caps``: shape (n+1,), the speed allowed at each junction [mm/s] (``caps[0]`` at the
    start, ``caps[n]`` at the end; both 0 for a motion that starts and ends at rest).
    ``feed_changes``: :class:`TimedFeed` s, in any order.
    """
    sections = tuple(sections)
    n = len(sections)
    caps = np.zeros(n + 1) if caps is None else np.asarray(caps, dtype=float).copy()
    if caps.shape != (n + 1,):
        raise ValueError(f"caps must have shape ({n + 1},), got {caps.shape}")
    caps[0] = caps[-1] = 0.0
    planner = _Planner(sections, caps)
    changes = sorted(feed_changes, key=lambda c: c.time)
    override: float | None = None
    committed: list[tuple[int, float, np.ndarray]] = []
    if n == 0:
        return Plan(Profile(np.zeros(1), np.zeros((0, 6)), np.zeros(0, dtype=int)), sections)

    def feeds_now():
        return [s.cruise(override) if s.follows_feed_changes and override is not None
                else s.cruise() for s in sections]

    i, s_loc, v, a, jref, head, fallback, t_now = 0, 0.0, 0.0, 0.0, 0.0, None, None, 0.0
    ceiling = 0.0
    for change in changes + [None]:
        tentative = planner.plan_from(feeds_now(), i, s_loc, v, a, jref, head, ceiling)
        if tentative is None:   # the remaining length cannot honour the change: keep the old plan
            if fallback is None:
                raise PlanningError("the motion cannot be planned from rest under its limits")
            tentative = planner.plan_from(feeds_now(), i, s_loc, v, a, jref, fallback)
        if change is None:
            committed += tentative
            break
        te = change.time
        t = t_now
        cut = None
        for k, (j, T, c) in enumerate(tentative):
            if t + T > te:
                cut = k
                break
            t += T
        if cut is None:     # this change and all later ones come after the end of motion
            committed += tentative
            break
        committed += tentative[:cut]
        j, T, c = tentative[cut]
        tau = te - t
        if tau > 0:
            committed.append((j, tau, c))
        rest = shift(c, tau)
        fallback = [(T - tau, rest)] + [(T2, c2) for j2, T2, c2 in tentative[cut + 1:] if j2 == j]
        sec = sections[j]
        s_loc, v, a = float(rest[0]), float(rest[1]), float(2 * rest[2])
        jref = _piece_jerk(c, T)
        i, t_now = j, te
        head = None if (sec.follows_feed_changes and sec.dwell == 0) else fallback
        ceiling = feeds_now()[j]          # the feed in force before the change
        override = change.feed

    T = np.array([p[1] for p in committed])
    breaks = np.concatenate([[0.0], np.cumsum(T)])
    coeffs = np.array([p[2] for p in committed]).reshape(-1, 6)
    section = np.array([p[0] for p in committed], dtype=int)
    return Plan(Profile(breaks, coeffs, section), sections,
                tuple(TimedFeed(c.time, c.feed) for c in changes))

