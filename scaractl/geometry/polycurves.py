"""Polynomial curves by arc length, many at once: a program's corner paths.

Curve k is P_k(u) = sum_j c[k, j] u^j for u in [0, 1] (a quintic corner path, see
``blend.py``), in any dimension (Cartesian [mm] or scaled joint space). Two tables make it a
curve by arc length s:

- the arc-length table, as for splines (``spline.py``): s(u) integrated by 8-point
  Gauss-Legendre on equal intervals of u, its inverse u(s) the cubic Hermite through it with
  slopes du/ds = 1 / |P'(u)|, refined (twice the intervals, up to :data:`MAX_SUB`) until the
  inverse's error at the middle of every interval is below
  :data:`~scaractl.geometry.spline.ARC_TOL`. It gives the lengths, the starting points of
  Newton's method for u(s), and the polynomial's own derivatives where the planner takes
  them (:meth:`PolyCurves.geometry`);
- the evaluation table: equal steps of s, each the quintic Hermite in s through the curve's
  points, unit tangents and curvature vectors at its ends, refined until it is within
  :data:`POINT_TOL` of the curve (:meth:`PolyCurves._by_length`). A point costs a multiply,
  one gather of coefficients and Horner's rule: no search, no inverse map
  (:meth:`PolyCurves.frame`, the sampler's and the reach checks').

All curves' tables are built together, one refinement level at a time for all the curves
that need it, and stored end to end, so that points on many curves evaluate in one pass.
:class:`PolyCurve` is one curve of a batch with the protocol of the other segments
(``point(s)``, ``tangent(s)``, ...).
"""

from __future__ import annotations

import math

import numpy as np

from scaractl.geometry.blend import HERMITE_BASIS
from scaractl.geometry.spline import ARC_TOL

#: Intervals of u a table starts with, and the most it is refined to.
FIRST_SUB, MAX_SUB = 32, 4096
#: How close the evaluation by arc length stays to the curve [mm | path units].
POINT_TOL = 1e-9
_GL_X, _GL_W = np.polynomial.legendre.leggauss(8)
#: Points evaluated in one pass (:meth:`PolyCurves._exact`), so that their temporaries stay a
#: few MB, which the allocator reuses (each point is computed on its own: the split changes
#: nothing).
POINTS_AT_ONCE = 1 << 13


class PolyCurves:
    """Curves ``coeffs`` (N, degree + 1, D), ascending in u, with their arc-length tables.

    ``valid[k]`` is False for a curve that stops (P' = 0) somewhere: it has no arc-length map
    and must not be used. ``length`` (N,) [mm | path units], ``arc_error`` (N,) how far from
    its arc length the evaluation is, at most, at the middles of its steps."""

    def __init__(self, coeffs) -> None:
        c = np.asarray(coeffs, dtype=float)
        self.coeffs = c
        self._c = np.ascontiguousarray(c.transpose(1, 2, 0))        # (degree + 1, D, N)
        self._end_d1 = (np.arange(c.shape[1])[None, :, None] * c).sum(axis=1)   # P'(1): (N, D)
        n = len(c)
        self.valid = np.ones(n, bool)
        self.length = np.zeros(n)
        self.arc_error = np.zeros(n)
        sizes = np.zeros(n, np.int64)      # intervals of each curve's table
        levels = []                        # per level: (curves, u nodes, s and du/ds at nodes)
        todo, sub = np.arange(n), FIRST_SUB
        while todo.size:
            u, s, slope, error, valid = self._level(todo, sub)
            done = (error <= ARC_TOL) | ~valid | (sub >= MAX_SUB)
            ks = todo[done]
            sizes[ks] = sub
            self.valid[ks], self.arc_error[ks] = valid[done], error[done]
            self.length[ks] = np.where(valid[done], s[done, -1], 0.0)
            levels.append((ks, u, s[done], slope[done]))
            todo, sub = todo[~done], sub * 2
        self._base = np.concatenate([[0], np.cumsum(sizes + 1)[:-1]]).astype(np.int64)
        self._last = self._base + sizes - 1          # each curve's last interval
        self._u, self._s, slope = (np.zeros(int(np.sum(sizes + 1))) for _ in range(3))
        for ks, u, s, du in levels:                  # each curve's table, in curve order
            at = self._base[ks][:, None] + np.arange(len(u))
            self._u[at], self._s[at], slope[at] = u, s, du
        # the joined table for the search: each curve's s shifted past the one before
        self._offset = np.concatenate([[0.0], np.cumsum(self.length + 1.0)[:-1]]) if n else np.zeros(0)
        self._key = self._s + np.repeat(self._offset, sizes + 1)
        # the inverse's cubic on each interval, ascending in ds = s - s_i (as scipy's
        # CubicHermiteSpline): u_i, m_i, c2, c3
        h = np.diff(self._s, append=0.0)
        h = np.where(h > 0, h, 1.0)
        du = np.diff(self._u, append=0.0) / h
        m0, m1 = slope, np.append(slope[1:], 0.0)
        self._inv = np.stack([self._s, self._u, m0, (3.0 * du - 2.0 * m0 - m1) / h,
                              (m0 + m1 - 2.0 * du) / h ** 2])
        self._flat = self._c.reshape(c.shape[1] * c.shape[2], n)     # (6 D, N): one gather per evaluation
        self._sizes = sizes
        self._by_length()

    def _level(self, todo: np.ndarray, sub: int):
        """Tables of curves ``todo`` on ``sub`` intervals: u (sub + 1,), s and du/ds
        (m, sub + 1), the inverse's error at the midpoints (m,), and which curves never stop."""
        c = self.coeffs[todo]
        u = np.linspace(0.0, 1.0, sub + 1)
        half = np.diff(u) / 2.0
        x = (u[:-1] + u[1:])[:, None] / 2.0 + half[:, None] * _GL_X          # (sub, 8)
        arcs = half * _weigh(_speed(c, x))                                  # (m, sub)
        s = np.concatenate([np.zeros((len(todo), 1)), np.cumsum(arcs, axis=1)], axis=1)
        speed = _speed(c, u)                                                  # (m, sub + 1)
        with np.errstate(divide="ignore", invalid="ignore"):
            valid = (np.all(speed > 0, axis=1) & np.all(np.diff(s, axis=1) > 0, axis=1)
                     & np.isfinite(s[:, -1]))
            slope = np.where(speed > 0, 1.0 / speed, 0.0)
            h = np.diff(s, axis=1)
            mid = (s[:, :-1] + s[:, 1:]) / 2.0
            u_mid = (u[:-1] + u[1:]) / 2.0 + h * (slope[:, :-1] - slope[:, 1:]) / 8.0
            hh = (u_mid - u[:-1]) / 2.0
            xx = (u[:-1] + u_mid)[..., None] / 2.0 + hh[..., None] * _GL_X        # (m, sub, 8)
            arc = s[:, :-1] + hh * _weigh(_speed(c, xx, each=True))
            error = np.where(valid, np.max(np.abs(arc - mid), axis=1), np.inf)
        return u, s, slope, error, valid

    def __len__(self) -> int:
        return len(self.coeffs)

    def curve(self, k: int) -> "PolyCurve":
        return PolyCurve(self, k, float(self.length[k]))

    def _by_length(self) -> None:
        """The curves by arc length, for evaluation: each on equal intervals of s, the quintic
        Hermite in x = (s - s_j) / h through the curve's points, unit tangents and curvature
        vectors at the interval's ends (their u solved by a Newton step from the table's
        inverse, so that s is the arc length there and the evaluation's slope by s a unit
        vector), refined (twice the intervals) until, at every interval's middle, it is
        within :data:`POINT_TOL` of the curve's point at that arc length (times the curve's
        length, on curves shorter than one unit, so that slopes keep their digits too;
        ``arc_error``: how far along the curve it is at most)."""
        n, dim = len(self), self.coeffs.shape[2]
        count = np.full(n, FIRST_SUB)
        levels = []                          # per level: (curves, their intervals)
        todo = np.flatnonzero(self.valid)
        while todo.size:
            m = int(count[todo[0]])                           # one level: all the same
            h = self.length[todo] / m
            nodes = h[:, None] * np.arange(m + 1)
            nodes[:, -1] = self.length[todo]
            middle = (nodes[:, :-1] + nodes[:, 1:]) / 2.0
            # the nodes and the middles (where the evaluation is checked) in one pass
            both = self._exact(np.repeat(todo, 2 * m + 1),
                               np.concatenate([nodes, middle], axis=1).ravel(), steps=1)
            both = [x.reshape(dim, len(todo), 2 * m + 1) for x in both]
            p, t, k = (x[..., :m + 1] for x in both)
            exact, tangent = both[0][..., m + 1:], both[1][..., m + 1:]
            hh = h[:, None]
            ends = np.stack([p[..., :-1], t[..., :-1] * hh, k[..., :-1] * hh ** 2,
                             p[..., 1:], t[..., 1:] * hh, k[..., 1:] * hh ** 2])
            seg = np.einsum("ik,i...->k...", HERMITE_BASIS, ends)     # (6, D, curves, m)
            # at the middles: how far from the curve's point there, and how much of it along
            miss = np.einsum("k,kdcm->dcm", 0.5 ** np.arange(6), seg) - exact
            tol = POINT_TOL * np.minimum(1.0, self.length[todo])     # short curves: relative
            done = (np.sqrt(np.max(np.sum(miss * miss, axis=0), axis=1)) <= tol) | (m >= MAX_SUB)
            along = np.max(np.abs(np.sum(miss * tangent, axis=0)), axis=1)
            self.arc_error[todo[done]] = along[done]
            rows = np.flatnonzero(done)
            kept = seg if rows.size == todo.size else np.take(seg, rows, axis=2)
            levels.append((todo[rows], m, kept.reshape(6 * dim, -1)))
            count[todo[~done]] *= 2
            todo = todo[~done]
        sizes = np.where(self.valid, count, 1)           # a curve that stops: one, never used
        self._seg_base = np.concatenate([[0], np.cumsum(sizes)[:-1]]).astype(np.int64)
        if len(levels) == 1 and levels[0][0].size == n:  # all on one level: in curve order
            self._seg = levels[0][2]
        else:
            self._seg = np.zeros((6 * dim, int(np.sum(sizes))))
            for ks, m, seg in levels:                    # each curve's intervals, in curve order
                self._seg[:, (self._seg_base[ks][:, None] + np.arange(m)).ravel()] = seg
        self._seg_last = sizes - 1
        with np.errstate(divide="ignore"):
            self._per_mm = np.where(self.length > 0, sizes / np.maximum(self.length, 1e-300), 0.0)

    def _exact(self, index: np.ndarray, s: np.ndarray, steps: int = 0):
        """Points, unit tangents and curvature vectors (D, M) of the curves themselves at arc
        lengths ``s``: u from the table's inverse (within ARC_TOL of s), then ``steps``
        Newton steps on the exact arc length."""
        if len(index) > POINTS_AT_ONCE:
            cut = range(0, len(index), POINTS_AT_ONCE)
            parts = [self._exact(index[i:i + POINTS_AT_ONCE], s[i:i + POINTS_AT_ONCE], steps)
                     for i in cut]
            return tuple(np.concatenate(x, axis=1) for x in zip(*parts))
        c = self._gather(index)
        p, d1, d2 = _horner(c, self._solve(c, index, s, steps), 2)
        n2 = np.sum(d1 * d1, axis=0)
        return p, d1 / np.sqrt(n2), (d2 - d1 * (np.sum(d1 * d2, axis=0) / n2)) / n2

    def _gather(self, index: np.ndarray) -> np.ndarray:
        """The coefficients of curves ``index``: (6, D, M)."""
        return np.take(self._flat, index, axis=1).reshape(-1, self.coeffs.shape[2], len(index))

    def parameter(self, index: np.ndarray, s: np.ndarray) -> np.ndarray:
        """u at arc lengths ``s`` [mm] (clipped to each curve) of curves ``index`` (Newton's
        method on the exact arc length, from the table's inverse)."""
        return self._solve(self._gather(index), index, s, steps=2)

    def _solve(self, c: np.ndarray, index: np.ndarray, s: np.ndarray, steps: int) -> np.ndarray:
        """u with s(u) = ``s`` for curves ``index`` of coefficients ``c``: the table's cubic
        inverse (within ARC_TOL), then ``steps`` Newton steps."""
        s = np.clip(s, 0.0, np.take(self.length, index))
        i = np.searchsorted(self._key, s + np.take(self._offset, index), side="right") - 1
        base, last = np.take(self._base, index), np.take(self._last, index)
        i = np.clip(i, base, last)
        # the interval by the curve's own arc length: s + offset rounds by the curves before
        # it in the batch, which must not change where a curve is evaluated (a corner path
        # made alone, extending a trajectory online, evaluates as in the whole program's batch)
        i = np.where((i > base) & (s < np.take(self._s, i)), i - 1, i)
        i = np.where((i < last) & (s >= np.take(self._s, np.minimum(i + 1, len(self._s) - 1))),
                     i + 1, i)
        s0, u0, m0, c2, c3 = np.take(self._inv, i, axis=1)
        ds = s - s0
        u = ((c3 * ds + c2) * ds + m0) * ds + u0
        for _ in range(steps):
            speed = np.sqrt(np.sum(_horner(c, u, 1, first=1)[0] ** 2, axis=0))
            u = np.clip(u - (self._arc(c, index, u) - s) / speed, 0.0, 1.0)
        return u

    def _arc(self, c: np.ndarray, index: np.ndarray, u: np.ndarray) -> np.ndarray:
        """Arc length at parameters ``u`` of curves ``index`` (coefficients ``c``): the
        table's node below u and 8-point Gauss-Legendre from there."""
        sizes = np.take(self._sizes, index)
        node = np.take(self._base, index) + np.minimum((u * sizes).astype(np.int64), sizes - 1)
        u0 = np.take(self._u, node)
        half = (u - u0) / 2.0
        x = (u0 + u)[:, None] / 2.0 + half[:, None] * _GL_X                  # (M, 8)
        d = _horner(c[..., None], x, 1, first=1)[0]                           # (D, M, 8)
        return np.take(self._s, node) + half * _weigh(np.sqrt(np.sum(d * d, axis=0)))

    def derivatives(self, index: np.ndarray, u: np.ndarray, order: int = 1) -> list[np.ndarray]:
        """P, P' (and P'' for ``order`` 2) of curves ``index`` at their parameters ``u``:
        each (D, M)."""
        return _horner(self._gather(index), u, order)

    def _pieces(self, index: np.ndarray, s: np.ndarray):
        """The evaluation intervals holding arc lengths ``s`` of curves ``index``, their
        coefficients (6, D, M) and x in [0, 1] there."""
        per_mm = np.take(self._per_mm, index)
        y = np.clip(s, 0.0, np.take(self.length, index)) * per_mm
        j = np.minimum(y.astype(np.int64), np.take(self._seg_last, index))
        dim = self.coeffs.shape[2]
        c = np.take(self._seg, np.take(self._seg_base, index) + j, axis=1)
        return c.reshape(6, dim, len(index)), y - j, per_mm

    def frame(self, index: np.ndarray, s: np.ndarray):
        """Points and tangents (D, M) of curves ``index`` at arc lengths ``s``: the sampler's
        evaluation. The tangent is its derivative by s, unit as exactly as the table maps arc
        length (to about ARC_TOL over a step), so that speeds computed from it are the
        sampled points' own."""
        c, x, per_mm = self._pieces(index, s)
        p, d = _horner(c, x, 1)
        return p, d * per_mm

    def geometry(self, index: np.ndarray, s: np.ndarray):
        """Points, unit tangents and curvature vectors (D, M) [1/mm] at arc lengths ``s``,
        from the polynomials themselves at u from the table's inverse (the derivatives the
        planner's limits are taken from, as exact as the curves)."""
        return self._exact(index, s)

    def arc_length(self, k: int, u) -> np.ndarray:
        """Arc length of curve ``k`` at parameters ``u`` (the exact map, for tests)."""
        u = np.asarray(u, dtype=float).ravel()
        index = np.full(len(u), k)
        return self._arc(self._gather(index), index, u)


def _weigh(values: np.ndarray) -> np.ndarray:
    """The Gauss-Legendre sum over the last axis of ``values`` (..., 8). (einsum's own loop:
    BLAS threads would spin on such small products.)"""
    return np.einsum("...k,k->...", values, _GL_W)


def _horner(c: np.ndarray, x: np.ndarray, order: int, first: int = 0) -> list[np.ndarray]:
    """Polynomials with ascending coefficients ``c`` (k, D, M) at ``x`` (M,) and their
    derivatives, from the ``first``-th up to the ``order``-th: each (D, M)."""
    top = len(c) - 1
    out = []
    for n in range(first, order + 1):   # the n-th derivative's coefficients: j!/(j-n)! c_j
        value = math.perm(top, n) * c[top] * x          # broadcast once, then in place
        for j in range(top - 1, n - 1, -1):
            value += c[j] if n == 0 else math.perm(j, n) * c[j]
            if j > n:
                value *= x
        out.append(value)
    return out


def _speed(c: np.ndarray, x: np.ndarray, each: bool = False) -> np.ndarray:
    """|P'(x)| of curves ``c`` (m, degree + 1, D): at points ``x`` shared by all, (...) ->
    (m, ...), or with ``each`` at points of each curve, ``x`` (m, ...) -> (m, ...)."""
    m, top, dim = len(c), c.shape[1] - 1, c.shape[2]
    x = np.asarray(x) if each else np.broadcast_to(x, (m,) + np.shape(x))
    lift = (m,) + (1,) * (x.ndim - 1)
    total = 0.0
    for axis in range(dim):             # one coordinate at a time: contiguous arrays
        value = (top * c[:, top, axis]).reshape(lift) * x + ((top - 1) * c[:, top - 1, axis]).reshape(lift)
        for j in range(top - 2, 0, -1):
            value *= x
            value += (j * c[:, j, axis]).reshape(lift)
        total = total + value * value
    return np.sqrt(total)


class PolyCurve:
    """Curve ``k`` of a :class:`PolyCurves` batch, evaluated by arc length like the other
    segments: ``point(s)`` (N, D), ``tangent(s)``, ``frame(s)``, ``curvature_vector(s)``,
    ``curvature(s)``, ``parameter(s)``; ``points``: its two ends."""

    def __init__(self, batch: PolyCurves, k: int, length: float) -> None:
        self.batch, self.k, self.length = batch, k, length

    @property
    def arc_error(self) -> float:
        return float(self.batch.arc_error[self.k])

    @property
    def points(self) -> np.ndarray:
        c = self.batch.coeffs[self.k]
        return np.stack([c[0], c.sum(axis=0)])

    @property
    def start_direction(self) -> np.ndarray:
        """The unit tangent at the start, P'(0) / |P'(0)|."""
        d = self.batch.coeffs[self.k, 1]
        return d / np.linalg.norm(d)

    @property
    def end_direction(self) -> np.ndarray:
        """The unit tangent at the end, P'(1) / |P'(1)|."""
        d = self.batch._end_d1[self.k]
        return d / np.linalg.norm(d)

    def _at(self, s) -> tuple[np.ndarray, np.ndarray]:
        s = np.asarray(s, dtype=float).ravel()
        return np.full(len(s), self.k), s

    def parameter(self, s) -> np.ndarray:
        return self.batch.parameter(*self._at(s))

    def arc_length(self, u) -> np.ndarray:
        return self.batch.arc_length(self.k, u)

    def _polynomial(self, u, order: int) -> np.ndarray:
        """The ``order``-th derivative of the curve's polynomial at parameters ``u``: (D,)
        for a number, (N, D) for an array."""
        uu = np.asarray(u, dtype=float)
        value = self.batch.derivatives(np.full(uu.size, self.k), uu.ravel(), order)[order].T
        return value[0] if uu.ndim == 0 else value

    def curve(self, u) -> np.ndarray:
        """P(u), the curve at its own parameter u in [0, 1]."""
        return self._polynomial(u, 0)

    def d1(self, u) -> np.ndarray:
        return self._polynomial(u, 1)

    def d2(self, u) -> np.ndarray:
        return self._polynomial(u, 2)

    def stretches(self, edges) -> np.ndarray:
        """The coefficients (len(edges) - 1, degree + 1, D) of the curve on its stretches
        between arc lengths ``edges`` (ascending, from 0 to its length [mm]): the same
        polynomial on each stretch of u, P(u_a + (u_b - u_a) w) for w in [0, 1]
        (:func:`split`)."""
        edges = np.asarray(edges, dtype=float)
        u = self.batch.parameter(np.full(len(edges), self.k), edges)
        u[0], u[-1] = 0.0, 1.0
        c = self.batch.coeffs[self.k]                                   # (degree + 1, D)
        n = len(c)
        j, k = np.arange(n)[:, None], np.arange(n)[None, :]
        binom = np.array([[math.comb(b, a) if b >= a else 0 for b in range(n)] for a in range(n)])
        # Q_j = (b - a)^j sum_k C(k, j) c_k a^(k - j): the Taylor shift to a, then the scale
        return np.array([(binom * np.where(k >= j, a ** np.maximum(k - j, 0), 0.0)
                          * (b - a) ** j) @ c for a, b in zip(u[:-1], u[1:])])

    def point(self, s) -> np.ndarray:
        return self.frame(s)[0]

    def frame(self, s) -> tuple[np.ndarray, np.ndarray]:
        p, t = self.batch.frame(*self._at(s))
        return p.T, t.T

    def tangent(self, s) -> np.ndarray:
        return self.frame(s)[1]

    def curvature_vector(self, s) -> np.ndarray:
        return self.batch.geometry(*self._at(s))[2].T

    def curvature(self, s) -> np.ndarray:
        return np.linalg.norm(self.curvature_vector(s), axis=1)


def split(curves: list[PolyCurve], edges: list) -> list[list[PolyCurve]]:
    """Each of ``curves`` cut at its arc lengths ``edges`` (per curve: ascending, from 0 to
    its length [mm]) into curves of their own, all in one new batch
    (:meth:`PolyCurve.stretches`): their points, tangents and curvature are the curve's there
    (to rounding), and their arc lengths count from the cuts."""
    parts = [c.stretches(e) for c, e in zip(curves, edges)]
    if not parts:
        return []
    batch = PolyCurves(np.concatenate(parts))
    first = np.concatenate([[0], np.cumsum([len(x) for x in parts])])
    return [[batch.curve(i) for i in range(a, b)] for a, b in zip(first[:-1], first[1:])]
