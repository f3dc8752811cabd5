"""Circular arcs in any plane of space."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from scaractl.errors import GeometryError

_EPS = 1e-9     # [mm] points closer than this are the same point


@dataclass(frozen=True, eq=False)
class Arc:
    """Points ``center + radius (cos(s/R) e1 + sin(s/R) e2)`` for s in [0, radius * sweep].

    ``e1`` points from the center to the start, ``e2`` is the start's tangent (orthonormal).
    """

    center: np.ndarray
    radius: float           # [mm]
    e1: np.ndarray
    e2: np.ndarray
    sweep: float            # [rad], in (0, 2 pi)

    @classmethod
    def through(cls, start, via, end) -> "Arc":
        """The arc from ``start`` through ``via`` to ``end``."""
        a, b, c = (np.asarray(p, dtype=float) for p in (start, via, end))
        u, w = b - a, c - a
        if min(np.linalg.norm(u), np.linalg.norm(c - b), np.linalg.norm(w)) < _EPS:
            raise GeometryError("arc points repeat: start, via and end must be three distinct points")
        n = np.cross(u, w)
        nn = float(n @ n)
        if np.sqrt(nn) < 1e-9 * np.linalg.norm(u) * np.linalg.norm(w):   # sin(angle) ~ 0
            raise GeometryError("arc points are collinear: no circle passes through them")
        center = a + (np.cross(n, u) * (w @ w) + np.cross(w, n) * (u @ u)) / (2.0 * nn)
        radius = float(np.linalg.norm(a - center))
        e1 = (a - center) / radius
        e2 = np.cross(n / np.sqrt(nn), e1)
        d = c - center
        sweep = float(np.arctan2(d @ e2, d @ e1)) % (2 * np.pi)
        return cls(center, radius, e1, e2, sweep)

    @property
    def length(self) -> float:
        return self.radius * self.sweep

    def extremes(self, direction: np.ndarray) -> np.ndarray:
        """Path lengths [mm] at which the arc's extent along the unit ``direction`` is
        greatest or least, where that lies inside the arc (0, 1 or 2 of them): the angles
        atan2(e2.d, e1.d) and that plus pi."""
        a, b = float(self.e1 @ direction), float(self.e2 @ direction)
        if abs(a) < 1e-15 and abs(b) < 1e-15:          # the arc's plane is normal to it
            return np.zeros(0)
        top = np.arctan2(b, a) % (2 * np.pi)
        angles = np.array([top, (top + np.pi) % (2 * np.pi)])
        return np.sort(angles[(angles > 0.0) & (angles < self.sweep)]) * self.radius

    def _angle(self, s) -> np.ndarray:
        return np.asarray(s, dtype=float)[..., None] / self.radius

    def point(self, s) -> np.ndarray:
        th = self._angle(s)
        return self.center + self.radius * (np.cos(th) * self.e1 + np.sin(th) * self.e2)

    def tangent(self, s) -> np.ndarray:
        th = self._angle(s)
        return -np.sin(th) * self.e1 + np.cos(th) * self.e2

    def curvature_vector(self, s) -> np.ndarray:
        """Curvature times the unit normal, (N, 3) [1/mm]: towards the centre, 1 / R long."""
        return (self.center - self.point(s)) / self.radius**2

    def curvature(self, s) -> np.ndarray:
        return np.full(np.shape(s), 1.0 / self.radius)

    def distance(self, points) -> np.ndarray:
        """How far points (N, 3) are from the arc [mm]: from its circle where they lie over
        the arc's sweep, else from its nearer end."""
        d = np.asarray(points) - self.center
        x, y = d @ self.e1, d @ self.e2
        angle = np.arctan2(y, x) % (2 * np.pi)
        height = d - np.outer(x, self.e1) - np.outer(y, self.e2)
        ring = np.hypot(np.hypot(x, y) - self.radius, np.linalg.norm(height, axis=-1))
        ends = np.minimum(*(np.linalg.norm(points - self.point(s), axis=-1)
                            for s in (0.0, self.length)))
        return np.where(angle <= self.sweep, ring, ends)

    def trimmed(self, head: float, tail: float) -> "Arc":
        """The same arc without its first ``head`` and last ``tail`` millimetres."""
        th = head / self.radius
        e1 = np.cos(th) * self.e1 + np.sin(th) * self.e2
        e2 = -np.sin(th) * self.e1 + np.cos(th) * self.e2
        return Arc(self.center, self.radius, e1, e2, self.sweep - (head + tail) / self.radius)
