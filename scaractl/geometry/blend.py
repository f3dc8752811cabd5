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
the corner (docs/motion.md).
"""

from __future__ import annotations

import numpy as np

from scaractl.geometry.spline import Spline

#: Candidate parameter speeds L, as multiples of the chord.
_SCALES = np.geomspace(0.6, 3.0, 7)
#: Points per candidate at which curvature, its rate and the distance to the corner are checked.
_POINTS = 49
#: The quintic Hermite basis: row i holds the ascending coefficients of the i-th basis
#: function (p0, p0', p0'', p1, p1', p1'').
HERMITE_BASIS = np.array([[1, 0, 0, -10, 15, -6], [0, 1, 0, -6, 8, -3],
                          [0, 0, .5, -1.5, 1.5, -.5], [0, 0, 0, 10, -15, 6],
                          [0, 0, 0, -4, 7, -3], [0, 0, 0, .5, -1, .5]])


def _derivatives(coeffs: np.ndarray, u: np.ndarray) -> list[np.ndarray]:
    """P, P', P'' of polynomial curves ``coeffs`` (..., 6, dim) at ``u`` (m,): each
    (..., m, dim)."""
    out = []
    c = coeffs
    for _ in range(3):
        out.append((u[:, None] ** np.arange(c.shape[-2])) @ c)
        c = c[..., 1:, :] * np.arange(1, c.shape[-2])[:, None]
    return out


def curvature_and_rate(d1: np.ndarray, d2: np.ndarray, u: np.ndarray):
    """Curvature k and its arc-length rate |dk/ds| of curves with derivatives ``d1``, ``d2``
    (..., m, dim) at the points ``u`` (m,), in any dimension: |P' x P''| =
    sqrt(|P'|^2 |P''|^2 - (P'.P'')^2); the rate by differences along u. [1/mm, 1/mm^2 for
    Cartesian curves]"""
    n1 = np.sum(d1 * d1, axis=-1)
    dot = np.sum(d1 * d2, axis=-1)
    area = np.sqrt(np.maximum(n1 * np.sum(d2 * d2, axis=-1) - dot * dot, 0.0))
    kappa = area / n1**1.5
    rate = np.gradient(kappa, u, axis=-1) / np.sqrt(n1)
    return kappa, np.abs(rate)


def corner_yaw(phi_a: float, rate_a: float, phi_b: float, rate_b: float, length: float):
    """The tool yaw along a corner path of ``length`` [mm]: the quintic in s from ``phi_a``
    [deg] at rate ``rate_a`` [deg/mm] to ``phi_b`` at ``rate_b``, with d2phi/ds2 = 0 at both
    ends (so j4's speed and acceleration stay continuous). Ascending coefficients in s."""
    u = HERMITE_BASIS.T @ np.array([phi_a, rate_a * length, 0.0, phi_b, rate_b * length, 0.0])
    return tuple((u / length ** np.arange(6)).tolist())


def corner_path(p_a, t_a, k_a, p_b, t_b, k_b, corner, d: float, accel: float, jerk: float):
    """The G2 corner path from ``p_a`` (tangent ``t_a``, curvature vector ``k_a``) to ``p_b``,
    within ``d`` [mm] of ``corner``: a :class:`Spline`, or None if no candidate stays there.
    ``accel`` [mm/s^2] and ``jerk`` [mm/s^3] rank the candidates by the speed they allow."""
    p_a, t_a, k_a, p_b, t_b, k_b, corner = (np.asarray(x, float) for x in
                                            (p_a, t_a, k_a, p_b, t_b, k_b, corner))
    chord = float(np.linalg.norm(p_b - p_a))
    if chord < 1e-9:
        return None
    L = (_SCALES * chord)[:, None]
    # about p_a: the coefficients are then of the corner's size, not of the workspace's, and
    # the end derivatives keep their digits on a corner a few micrometres wide
    zero = np.zeros_like(p_a)
    ends = np.stack(np.broadcast_arrays(zero, L * t_a, L * L * k_a, p_b - p_a, L * t_b, L * L * k_b),
                    axis=1)
    coeffs = np.einsum("ik,nix->nkx", HERMITE_BASIS, ends)      # (candidates, 6, dim) ascending
    coeffs[:, 0] += p_a
    u = np.linspace(0.0, 1.0, _POINTS)
    points, d1, d2 = _derivatives(coeffs, u)
    inside = np.max(np.linalg.norm(points - corner, axis=-1), axis=-1) <= d * (1 + 1e-9) + 1e-12
    if not inside.any():
        return None
    kappa, rate = curvature_and_rate(d1, d2, u)
    with np.errstate(divide="ignore"):
        speed = np.minimum(np.sqrt(accel / kappa.max(axis=-1)), np.cbrt(jerk / rate.max(axis=-1)))
    best = int(np.argmax(np.where(inside, speed, -1.0)))
    return Spline.polynomial(coeffs[best])
