"""Straight lines."""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import cached_property

import numpy as np


@dataclass(frozen=True, eq=False)
class Line:
    """The straight line from ``start`` to ``end`` (3-vectors [mm]; or joint-space vectors)."""

    start: np.ndarray
    end: np.ndarray

    @cached_property
    def length(self) -> float:
        return math.dist(self.start.tolist(), self.end.tolist())

    @cached_property
    def direction(self) -> np.ndarray:
        return (self.end - self.start) / self.length

    def point(self, s) -> np.ndarray:
        s = np.asarray(s, dtype=float)
        return self.start + s[..., None] * self.direction

    def tangent(self, s) -> np.ndarray:
        s = np.asarray(s, dtype=float)
        return np.broadcast_to(self.direction, s.shape + self.direction.shape).copy()

    def curvature_vector(self, s) -> np.ndarray:
        """Curvature times the unit normal, (N, 3) [1/mm]: zero on a line."""
        return np.zeros(np.shape(s) + self.start.shape)

    def curvature(self, s) -> np.ndarray:
        return np.zeros(np.shape(s))

    def distance(self, points) -> np.ndarray:
        """How far points (N, 3) are from the line between its ends [mm]."""
        along = np.clip((np.asarray(points) - self.start) @ self.direction, 0.0, self.length)
        return np.linalg.norm(points - self.point(along), axis=-1)

    def trimmed(self, head: float, tail: float) -> "Line":
        """The same line without its first ``head`` and last ``tail`` millimetres."""
        d = self.direction
        return Line(self.start + head * d, self.end - tail * d)
