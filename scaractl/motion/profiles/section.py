"""What the planner plans: speed sections (one per path piece) and their limits."""

from __future__ import annotations

import math
from dataclasses import dataclass, field


@dataclass(frozen=True)
class Limits:
    """Limits of one section. Units follow the section's length unit (mm for paths).

    ``accel`` / ``decel`` [mm/s^2] bound speeding up / slowing down; ``jerk`` [mm/s^3] bounds
    the S-curve and the quintic zones alike; ``k1`` / ``k2`` are the paper's tuning factors of
    the quintic zones (zone duration T = max(2 |dv| / (k A), sqrt(6 |dv| / J))).
    ``zone_jerk``: False keeps the paper's pure rule T = 2 |dv| / (k A), whose peak jerk
    grows without bound as |dv| shrinks (for reproducing the paper). ``bands``: higher limits
    at lower speeds, ``(speed [mm/s], accel, decel, jerk)`` each valid up to its speed, in
    ascending speed, below the section's own (which hold at any speed); the S-curve plans
    under them (:mod:`~scaractl.motion.profiles.bands`). ``points``: the section's limits at
    the points of its path (a :class:`~scaractl.motion.profiles.pointwise.PointLimits`), which
    the trapezoid plans under instead of ``accel`` and ``decel`` where the joints bind.
    """

    accel: float
    decel: float
    jerk: float
    k1: float = 1.0
    k2: float = 1.0
    zone_jerk: bool = True
    bands: tuple[tuple[float, float, float, float], ...] = ()
    points: object = field(default=None, compare=False, repr=False)
    #: the bands' tables as the S-curve's kernels take them, made once (by side)
    tables: dict = field(default_factory=dict, init=False, compare=False, repr=False)

    @property
    def quintic_jerk(self) -> float:
        """The jerk bound of the quintic zones [mm/s^3] (inf under the paper's pure rule)."""
        return self.jerk if self.zone_jerk else math.inf

    def __post_init__(self) -> None:
        inf = math.inf
        if not (0 < self.accel < inf and 0 < self.decel < inf and 0 < self.jerk < inf
                and 0 < self.k1 < inf and 0 < self.k2 < inf):
            for name in ("accel", "decel", "jerk", "k1", "k2"):
                value = getattr(self, name)
                if not 0 < value < math.inf:
                    raise ValueError(f"limit {name} must be a finite number > 0, got {value}")
        # (a sum of numbers > 0 is finite only where each is: one test for all of them)
        if self.bands and not (min(map(min, self.bands)) > 0
                               and math.isfinite(sum(map(sum, self.bands)))):
            for band in self.bands:
                if not all(0 < x < math.inf for x in band):
                    raise ValueError(f"a speed band's speed and limits must be finite numbers "
                                     f"> 0, got {band}")


@dataclass(frozen=True)
class SpeedSection:
    """A stretch of path planned as one speed profile.

    ``length`` [mm] (joint moves: progress 0..1), ``feed`` the requested speed [mm/s],
    ``speed_cap`` what the geometry allows inside the section (curvature) [mm/s];
    ``follows_feed_changes``: the feed is modal and ``SPEED v AT t`` changes it;
    ``dwell`` [s]: a standstill (WAIT), with ``length`` 0; ``timed``: a timed joint motion
    (a JUMP, :mod:`scaractl.motion.timed`) of ``dwell`` [s], whose position is its time
    (``length`` = ``dwell``): the plan only places it, at rest before and after, or
    ``flying``: entered moving from the timed section before it (MOVJs blended in time);
    ``limit``: what set ``speed_cap`` below the feed ("j2 speed", "TCP acceleration"; "" if
    nothing did); ``chain``: the sections passed at speed between two stops that are planned
    as one motion at their points (a :class:`~scaractl.motion.profiles.chain_points.ChainPoints`),
    this one the ``link``-th of them.
    """

    length: float
    feed: float
    limits: Limits
    profile: str = "quintic"
    follows_feed_changes: bool = False
    speed_cap: float = math.inf
    dwell: float = 0.0
    timed: bool = False
    flying: bool = False
    limit: str = ""
    chain: object = field(default=None, compare=False, repr=False)
    link: int = 0

    def cruise(self, feed: float | None = None) -> float:
        """The speed this section may cruise at under ``feed`` [mm/s] (in a chain: the highest
        its points allow, above its own cap)."""
        cap = self.speed_cap if self.chain is None else self.chain.points.highest
        return min(self.feed if feed is None else feed, cap)

    @property
    def chain_end(self) -> bool:
        """Whether no section of its chain follows this one (it has none, or is its last)."""
        return self.chain is None or self.link == len(self.chain.offsets) - 2


@dataclass(frozen=True)
class LimitArrays:
    """The limits of many sections as arrays (for the planners' batch paths)."""

    accel: "np.ndarray"
    decel: "np.ndarray"
    jerk: "np.ndarray"
    k1: "np.ndarray"
    k2: "np.ndarray"
    quintic_jerk: "np.ndarray"

    @classmethod
    def of(cls, limits) -> "LimitArrays":
        import numpy as np

        rows = np.array([(m.accel, m.decel, m.jerk, m.k1, m.k2, m.quintic_jerk) for m in limits],
                        dtype=float)
        rows = rows.reshape(-1, 6)
        return cls(*rows.T)

    def __getitem__(self, index) -> "LimitArrays":
        return LimitArrays(self.accel[index], self.decel[index], self.jerk[index],
                           self.k1[index], self.k2[index], self.quintic_jerk[index])
