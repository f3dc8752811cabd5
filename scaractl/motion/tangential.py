"""The tangential limits that a piece's points leave at given speeds, as a compiled kernel:
:meth:`_Budget.tangential <scaractl.motion.limits._Budget.tangential>` for many speeds at
once (the S-curve's speed bands: a few dozen speeds over every point of a piece), in one
pass over the points instead of numpy's temporaries of bands x groups x points."""

from __future__ import annotations

import math

import numpy as np

from scaractl.motion.compiled import kernel


@kernel
def tangential_limits(vc, m1, m2, m3, up, down, a_lim, j_lim, f_couple, accel, decel, jerk,
                      starts):
    """A_t, D_t, J_t (each (B, P)) of the pieces starting at ``starts`` (P) at the speeds
    ``vc`` (B, N) [mm/s] of their points: the magnitudes ``m1``, ``m2``, ``m3`` (5, N), the
    curvature's parts ``up``, ``down`` (4, N), the groups' acceleration and jerk limits
    ``a_lim``, ``j_lim`` (5, N), the coupling's share, the TCP's ACCEL and DECEL (N) at each
    point and each piece's JERK (P); as :meth:`_Budget.tangential` computes them (to
    rounding)."""
    bands, n = vc.shape
    pieces = starts.shape[0]
    a_t = np.empty((bands, pieces))
    d_t = np.empty((bands, pieces))
    j_t = np.empty((bands, pieces))
    for b in range(bands):
        for p in range(pieces):
            lo, hi = starts[p], starts[p + 1] if p + 1 < pieces else n
            a_low, d_low = math.inf, math.inf
            for k in range(lo, hi):
                v = vc[b, k]
                v2 = v * v
                normal = m2[0, k] * v2
                a_side, d_side, couple = math.inf, math.inf, math.inf
                for g in range(1, 5):
                    if m1[g, k] > 0:
                        a_side = min(a_side, (a_lim[g, k] - up[g - 1, k] * v2) / m1[g, k])
                        d_side = min(d_side, (a_lim[g, k] - down[g - 1, k] * v2) / m1[g, k])
                for g in range(5):
                    if m2[g, k] * v > 0:
                        couple = min(couple, f_couple[k] * j_lim[g, k] / (3.0 * m2[g, k] * v))
                a = min(min(math.sqrt(max(accel[k] * accel[k] - normal * normal, 0.0)),
                            min(a_side, couple)), accel[k])
                d = min(min(math.sqrt(max(decel[k] * decel[k] - normal * normal, 0.0)),
                            min(d_side, couple)), decel[k])
                a_low, d_low = min(a_low, a), min(d_low, d)
            a_t[b, p], d_t[b, p] = a_low, d_low
            most = max(a_low, d_low)
            j_low = math.inf
            for k in range(lo, hi):
                v = vc[b, k]
                for g in range(5):
                    if m1[g, k] > 0:
                        left = (j_lim[g, k] - m3[g, k] * (v * v * v)
                                - 3.0 * m2[g, k] * v * most)
                        j_low = min(j_low, left / m1[g, k])
            j_t[b, p] = min(j_low, jerk[p])
    return a_t, d_t, j_t
