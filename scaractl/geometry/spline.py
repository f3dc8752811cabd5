"""Splines through listed points, mapped by arc length so the feed is the real speed.

The curve is scipy's C2 cubic spline (not-a-knot ends) in the cumulative chord length u.
Arc length s(u) is integrated by 8-point Gauss-Legendre on sub-intervals of each span, and
the inverse u(s) is a cubic Hermite in s through that table with slopes du/ds = 1 / |C'(u)|.
The table is refined (twice the sub-intervals) until the inverse's error, measured at the
middle of every table interval against the exact integral, is below :data:`ARC_TOL`; so
evaluating the curve by arc length costs three polynomial evaluations per point.
"""

from __future__ import annotations

import copy
import math

import numpy as np

from scaractl.errors import GeometryError

_SUB = 32
#: Consecutive spline points must be at least this far apart [mm] (1 um).
MIN_CHORD = 1e-3
#: The arc-length error the inverse map is refined to [mm] (the contract asks below 1 um).
ARC_TOL = 1e-7
_MAX_SUB = 4096
_GL_X, _GL_W = np.polynomial.legendre.leggauss(8)


class Spline:
    """A C2 cubic spline through ``points`` (K, 3) [mm], evaluated by arc length.

    :meth:`trimmed` is the same curve without a head and a tail. (Corner paths, polynomials,
    are :class:`~scaractl.geometry.polycurves.PolyCurves`.)
    """

    def __init__(self, points) -> None:
        from scipy.interpolate import CubicSpline      # (scipy only for programs with splines)

        pts = np.asarray(points, dtype=float)
        chords = np.linalg.norm(np.diff(pts, axis=0), axis=1)
        if len(pts) < 2 or np.any(chords < 1e-9):
            raise GeometryError("spline points repeat: consecutive points must differ")
        if np.any(chords < MIN_CHORD):
            k = int(np.argmax(chords < MIN_CHORD))
            raise GeometryError(f"spline points {k + 1} and {k + 2} (counting from where the tool "
                                f"is) are {chords[k]:.3g} mm apart: consecutive points must be at "
                                f"least {MIN_CHORD:g} mm apart")
        u = np.concatenate([[0.0], np.cumsum(chords)])
        self._setup(pts, u, CubicSpline(u, pts, bc_type="not-a-knot" if len(pts) > 3 else "natural"))

    def _setup(self, points, knots, curve) -> None:
        self.points = points
        self.curve = curve
        self.d1 = curve.derivative(1)
        self.d2 = curve.derivative(2)
        self._knots = knots
        self._head = 0.0                # arc length cut off the start by trimmed()
        sub = _SUB
        while True:
            self._table(sub)
            mid = (self._s[:-1] + self._s[1:]) / 2.0
            self.arc_error = float(np.max(np.abs(self.arc_length(self._inverse(mid)) - mid)))
            if self.arc_error <= ARC_TOL or sub >= _MAX_SUB:
                break
            sub *= 2
        self._length = float(self._s[-1])

    def trimmed(self, head: float, tail: float) -> "Spline":
        """The same curve without its first ``head`` and last ``tail`` millimetres."""
        out = copy.copy(self)
        out._head = self._head + head
        out._length = self._length - head - tail
        return out

    def _table(self, sub: int) -> None:
        """Arc length at ``sub`` points per span, and its cubic-Hermite inverse."""
        from scipy.interpolate import CubicHermiteSpline

        u = self._knots
        uu = np.concatenate([np.linspace(u[k], u[k + 1], sub + 1)[:-1] for k in range(len(u) - 1)]
                            + [u[-1:]])
        self._u = uu
        self._s = np.concatenate([[0.0], np.cumsum(self._integral(uu[:-1], uu[1:]))])
        speed = np.linalg.norm(self.d1(uu), axis=1)
        if not (np.all(speed > 0) and np.all(np.diff(self._s) > 0) and np.isfinite(self._s[-1])):
            raise GeometryError("the spline through these points stops and turns back (a cusp): "
                                "it has no tangent there")
        self._inverse = CubicHermiteSpline(self._s, uu, 1.0 / speed)

    def _integral(self, a, b) -> np.ndarray:
        """Arc length from ``a`` to ``b`` (arrays of u) by 8-point Gauss-Legendre."""
        half = (b - a) / 2.0
        x = (a + b)[:, None] / 2.0 + half[:, None] * _GL_X
        speed = np.linalg.norm(self.d1(x.ravel()), axis=1).reshape(x.shape)
        return half * (speed @ _GL_W)

    @property
    def length(self) -> float:
        return self._length

    def even_in_parameter(self, spacing: float, least: int, most: int) -> np.ndarray:
        """Arc lengths [mm], from this curve's start, of points evenly spaced in the curve's
        parameter, so many that no two are more than ``spacing`` [mm] apart (``least`` to
        ``most`` of them): they crowd where the parameter runs slowly, where a spline turns
        sharply."""
        u0, u1 = self.parameter(np.array([0.0, self._length]))
        inside = self._u[(self._u > u0) & (self._u < u1)]
        fastest = float(np.max(np.linalg.norm(self.d1(np.concatenate([[u0, u1], inside])), axis=-1)))
        n = int(min(most, max(least, math.ceil((u1 - u0) * fastest / spacing) + 1)))
        s = self.arc_length(np.linspace(u0, u1, n)) - self._head
        s[0], s[-1] = 0.0, self._length
        return np.maximum.accumulate(np.clip(s, 0.0, self._length))

    def parameter(self, s) -> np.ndarray:
        """The curve parameter u at arc lengths ``s`` [mm] (error below ``arc_error``)."""
        return self._inverse(np.clip(np.asarray(s, dtype=float), 0.0, self._length) + self._head)

    def arc_length(self, u) -> np.ndarray:
        """Arc length at curve parameters ``u`` (the exact map, for tests)."""
        u = np.asarray(u, dtype=float).ravel()
        k = np.clip(np.searchsorted(self._u, u, side="right") - 1, 0, len(self._u) - 2)
        return self._s[k] + self._integral(self._u[k], u)

    def point(self, s) -> np.ndarray:
        return self.curve(self.parameter(s))

    def frame(self, s) -> tuple[np.ndarray, np.ndarray]:
        """Points and unit tangents at arc lengths ``s``, with one inverse map."""
        u = self.parameter(s)
        d = self.d1(u)
        return self.curve(u), d / np.linalg.norm(d, axis=-1, keepdims=True)

    def tangent(self, s) -> np.ndarray:
        d = self.d1(self.parameter(s))
        return d / np.linalg.norm(d, axis=-1, keepdims=True)

    def curvature_vector(self, s) -> np.ndarray:
        """Curvature times the unit normal, (N, 3) [1/mm]: C'' without its tangential part,
        over |C'|^2."""
        u = self.parameter(s)
        d1, d2 = self.d1(u), self.d2(u)
        n2 = np.sum(d1 * d1, axis=-1, keepdims=True)
        return (d2 - d1 * np.sum(d1 * d2, axis=-1, keepdims=True) / n2) / n2

    def curvature(self, s) -> np.ndarray:
        u = self.parameter(s)
        d1, d2 = self.d1(u), self.d2(u)
        n = np.linalg.norm(d1, axis=-1)
        return np.linalg.norm(np.cross(d1, d2), axis=-1) / n**3
