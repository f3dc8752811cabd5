"""Corner paths (ZONE): curvature-continuous (G2) quintics that round a corner.

A corner path leaves the incoming curve ``d`` mm before the programmed corner and joins the
outgoing one ``d`` mm after it (arc length along each curve). It is the quintic Hermite
P(u), u in [0, 1], with
  P(0) = p_a, P'(0) = L t_a, P''(0) = L^2 k_a,    P(1) = p_b, P'(1) = L t_b, P''(1) = L^2 k_b,
t the unit tangents and k the curvature vectors (k n) of the neighbours there: so position,
tangent and curvature match at both ends, and the normal acceleration v^2 k never steps.
Between two lines k_a = k_b = 0 and its Bezier points lie on the two lines, so the path
stays in the triangle of the corner. The one free number, the end speed L of the parameter,
is chosen from a few multiples of the chord for the highest speed the path allows,
min(sqrt(A / k_max), cbrt(J / |dk/ds|_max)), among the candidates that stay within ``d`` of
the corner (docs/motion.md). All corners of a program are chosen at once
(:func:`corner_paths`); their arc-length maps are :class:`~scaractl.geometry.polycurves.PolyCurves`.
"""

from __future__ import annotations

import math

import numpy as np


#: The half-length d [mm] of a transition between a line and a tangent arc whose curvature
#: steps by dk [1/mm] at which the quintic Hermite (L = chord) leaves them by a tolerance tol
#: [mm]: d = TRANSITION_REACH sqrt(tol / dk) (its deviation grows as d^2, its largest
#: curvature rate, about 1.1 dk / d, falls as 1 / d; measured, docs/motion.md).
TRANSITION_REACH = 9.6
#: The largest rate of curvature along such a transition, times d / dk.
TRANSITION_RATE = 1.12
#: Points along a transition at which its distance from the programmed path is measured (at
#: 97, the farthest point between two of them was up to 0.1 % farther than the farthest of them;
#: at 481, 0.004 %: 40 random beads, docs/motion.md).
TRANSITION_POINTS = 481
#: Candidate parameter speeds L, as multiples of the chord.
_SCALES = np.geomspace(0.6, 3.0, 7)
#: Points per candidate at which curvature, its rate and the distance to the corner are checked.
_POINTS = 49
#: Corners ranked in one pass: their temporaries (candidates x points each) stay a few MB,
#: which the allocator reuses (all of a long program's at once, tens of MB, were mapped
#: afresh by every operation). Each corner is ranked on its own: the split changes nothing.
CORNERS_AT_ONCE = 256
#: The quintic Hermite basis: row i holds the ascending coefficients of the i-th basis
#: function (p0, p0', p0'', p1, p1', p1'').
HERMITE_BASIS = np.array([[1, 0, 0, -10, 15, -6], [0, 1, 0, -6, 8, -3],
                          [0, 0, .5, -1.5, 1.5, -.5], [0, 0, 0, 10, -15, 6],
                          [0, 0, 0, -4, 7, -3], [0, 0, 0, .5, -1, .5]])


def _derivatives(coeffs: np.ndarray, u: np.ndarray) -> list[np.ndarray]:
    """P, P', P'' of polynomial curves ``coeffs`` (..., 6, dim) at ``u`` (m,): each
    (dim, ..., m), coordinates first. Horner's rule over all curves' rows at once (a matrix
    product this thin costs more: BLAS threads spin, einsum's own loop is generic)."""
    *lead, k, dim = coeffs.shape
    rows = np.ascontiguousarray(np.moveaxis(coeffs, -1, 0)).reshape(-1, k)   # (dim * curves, 6)
    top = k - 1
    out = []
    for n in range(3):      # the n-th derivative's coefficients: j!/(j-n)! c_j for j >= n
        value = (math.perm(top, n) * rows[:, top])[:, None] * u
        for j in range(top - 1, n - 1, -1):
            value += (math.perm(j, n) * rows[:, j])[:, None]
            if j > n:
                value *= u
        out.append(value.reshape(dim, *lead, len(u)))
    return out


def curvature_and_rate(d1: np.ndarray, d2: np.ndarray, u: np.ndarray):
    """Curvature k and its arc-length rate |dk/ds| of curves with derivatives ``d1``, ``d2``
    (dim, ..., m) at the points ``u`` (m,), in any dimension: |P' x P''| =
    sqrt(|P'|^2 |P''|^2 - (P'.P'')^2); the rate by differences along u. [1/mm, 1/mm^2 for
    Cartesian curves]"""
    n1 = sum(x * x for x in d1)
    dot = sum(x * y for x, y in zip(d1, d2))
    area = np.sqrt(np.maximum(n1 * sum(x * x for x in d2) - dot * dot, 0.0))
    kappa = area / n1**1.5
    rate = np.gradient(kappa, u, axis=-1) / np.sqrt(n1)
    return kappa, np.abs(rate)


def corner_yaw(phi_a: float, rate_a: float, phi_b: float, rate_b: float, length: float):
    """The tool yaw along a corner path of ``length`` [mm]: the quintic in s from ``phi_a``
    [deg] at rate ``rate_a`` [deg/mm] to ``phi_b`` at ``rate_b``, with d2phi/ds2 = 0 at both
    ends (so j4's speed and acceleration stay continuous). Ascending coefficients in s."""
    u = HERMITE_BASIS.T @ np.array([phi_a, rate_a * length, 0.0, phi_b, rate_b * length, 0.0])
    return tuple((u / length ** np.arange(6)).tolist())


def hermite(p_a, t_a, k_a, p_b, t_b, k_b, L) -> np.ndarray:
    """The quintic Hermite curves from ``p_a`` (unit tangent ``t_a``, curvature vector
    ``k_a``) to ``p_b`` (``t_b``, ``k_b``) at parameter speed ``L`` at both ends: (..., 6, D),
    ascending in u (the arrays (..., D), ``L`` (..., 1)). Built about p_a: the coefficients
    are then of the curve's size, not of the workspace's, and the end derivatives keep their
    digits on a curve a few micrometres wide."""
    ends = np.stack(np.broadcast_arrays(np.zeros_like(p_a), L * t_a, L * L * k_a, p_b - p_a,
                                        L * t_b, L * L * k_b), axis=-2)
    coeffs = np.einsum("ik,...ix->...kx", HERMITE_BASIS, ends)
    coeffs[..., 0, :] += p_a
    return coeffs


def corner_paths(p_a, t_a, k_a, p_b, t_b, k_b, corner, d, accel, jerk):
    """The G2 corner paths of many corners at once: from ``p_a`` (tangent ``t_a``, curvature
    vector ``k_a``) to ``p_b`` (``t_b``, ``k_b``), each within ``d`` [mm] of its ``corner``
    (points and vectors (N, D), ``d`` (N,)). ``accel`` [mm/s^2] and ``jerk`` [mm/s^3] (N,)
    rank each corner's candidates by the speed they allow. Returns the coefficients
    (N, 6, D), ascending in u, and a mask of the corners that have one (a candidate stays
    within the zone)."""
    if len(p_a) > CORNERS_AT_ONCE:
        given = [np.asarray(x, float) for x in (p_a, t_a, k_a, p_b, t_b, k_b, corner, d, accel,
                                                 jerk)]
        parts = [corner_paths(*(x[i:i + CORNERS_AT_ONCE] for x in given))
                 for i in range(0, len(p_a), CORNERS_AT_ONCE)]
        return np.concatenate([p[0] for p in parts]), np.concatenate([p[1] for p in parts])
    p_a, t_a, k_a, p_b, t_b, k_b, corner = (np.asarray(x, float) for x in
                                            (p_a, t_a, k_a, p_b, t_b, k_b, corner))
    d, accel, jerk = (np.asarray(x, float)[:, None] for x in (d, accel, jerk))
    chord = np.linalg.norm(p_b - p_a, axis=1)
    coeffs = hermite(p_a[:, None], t_a[:, None], k_a[:, None], p_b[:, None], t_b[:, None],
                     k_b[:, None], (chord[:, None] * _SCALES)[..., None])  # (N, candidates, 6, D)
    u = np.linspace(0.0, 1.0, _POINTS)
    points, d1, d2 = _derivatives(coeffs, u)
    far = np.sqrt(np.max(sum((x - c[:, None, None]) ** 2 for x, c in zip(points, corner.T)),
                         axis=-1))
    inside = far <= d * (1 + 1e-9) + 1e-12
    with np.errstate(divide="ignore", invalid="ignore"):
        kappa, rate = curvature_and_rate(d1, d2, u)
        speed = np.minimum(np.sqrt(accel / kappa.max(axis=-1)), np.cbrt(jerk / rate.max(axis=-1)))
    best = np.argmax(np.where(inside, speed, -1.0), axis=1)
    ok = inside.any(axis=1) & (chord >= 1e-9)
    return coeffs[np.arange(len(best)), best], ok


def transition_paths(p_a, t_a, k_a, p_b, t_b, k_b):
    """The G2 transitions at tangent junctions: the quintic Hermite from ``p_a`` (on the
    incoming curve) to ``p_b`` (on the outgoing one) with parameter speed L = the chord,
    which is (nearly) the one that turns its curvature slowest (docs/motion.md). Arrays (N,
    D); returns the coefficients (N, 6, D) and their points at TRANSITION_POINTS even steps
    of u, (D, N, TRANSITION_POINTS), where the caller measures how far they leave the path."""
    p_a, t_a, k_a, p_b, t_b, k_b = (np.asarray(x, float) for x in (p_a, t_a, k_a, p_b, t_b, k_b))
    chord = np.linalg.norm(p_b - p_a, axis=1)[:, None]
    coeffs = hermite(p_a, t_a, k_a, p_b, t_b, k_b, chord)
    return coeffs, _derivatives(coeffs, np.linspace(0.0, 1.0, TRANSITION_POINTS))[0]
