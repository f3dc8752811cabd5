"""The speed profile value object: a piecewise polynomial in time, evaluated vectorized."""

from __future__ import annotations

from dataclasses import dataclass
from math import comb

import numpy as np

DEGREE = 5
_ORDER_NAMES = ("position [mm]", "speed [mm/s]", "acceleration [mm/s^2]", "jerk [mm/s^3]")


def derivative_coefficients(coeffs: np.ndarray, order: int) -> np.ndarray:
    """Coefficients (ascending powers, last axis) of the ``order``-th time derivative."""
    c = np.asarray(coeffs, dtype=float)
    for _ in range(order):
        n = c.shape[-1]
        c = c[..., 1:] * np.arange(1, n, dtype=float)
    return c


def horner(coeffs: np.ndarray, tau: np.ndarray) -> np.ndarray:
    """Evaluate rows of ascending-power coefficients ``(N, k)`` at ``tau (N,)``."""
    out = np.array(coeffs[..., -1], dtype=float, copy=True)
    for i in range(coeffs.shape[-1] - 2, -1, -1):
        out *= tau
        out += coeffs[..., i]
    return out


def shift(c: np.ndarray, tau: float) -> np.ndarray:
    """Coefficients of the same polynomial about a new origin ``tau`` (Taylor shift)."""
    n = len(c)
    out = np.zeros(n)
    for k in range(n):
        out[k] = sum(comb(m, k) * c[m] * tau ** (m - k) for m in range(k, n))
    return out


@dataclass(frozen=True)
class Profile:
    """Path position as a piecewise polynomial in program time.

    ``breaks``: shape (n+1,), piece boundaries [s], increasing (zero-length pieces allowed).
    ``coeffs``: shape (n, 6), ascending powers of the piece's local time ``t - breaks[i]``.
    ``section``: shape (n,), which speed section (path piece) each polynomial piece moves.
    Positions are section-local path lengths [mm] (or move progress for joint moves).
    """

    breaks: np.ndarray
    coeffs: np.ndarray
    section: np.ndarray

    def __post_init__(self) -> None:
        if self.coeffs.ndim != 2 or self.coeffs.shape[1] != DEGREE + 1:
            raise ValueError(f"coeffs must have shape (n, {DEGREE + 1}), got {self.coeffs.shape}")
        if self.breaks.shape != (self.coeffs.shape[0] + 1,):
            raise ValueError("breaks must have one more entry than coeffs has rows")
        if np.any(np.diff(self.breaks) < 0):
            raise ValueError("breaks must not decrease")

    @property
    def duration(self) -> float:
        """End of motion [s]."""
        return float(self.breaks[-1])

    def piece(self, t: np.ndarray) -> np.ndarray:
        """Index of the piece that is in force at each time (the last piece at the end)."""
        idx = np.searchsorted(self.breaks, t, side="right") - 1
        return np.clip(idx, 0, len(self.coeffs) - 1)

    def __call__(self, t, order: int = 0) -> np.ndarray:
        """Position (order 0) or its ``order``-th derivative at times ``t`` (any shape) [s]."""
        t = np.asarray(t, dtype=float)
        flat = t.ravel()
        idx = self.piece(flat)
        c = derivative_coefficients(self.coeffs, order)[idx]
        if c.shape[-1] == 0:
            return np.zeros_like(t)
        return horner(c, flat - self.breaks[idx]).reshape(t.shape)

    def state(self, t: float) -> tuple[float, float, float, float]:
        """(s, v, a, jerk) at one time."""
        ts = np.array([t])
        return tuple(float(self(ts, k)[0]) for k in range(4))

    def jerk_bound(self, pieces: np.ndarray | None = None, tol: float = 1e-6) -> float:
        """max |jerk| over the plan [mm/s^3]; ``inf`` where the acceleration jumps.

        ``pieces``: a boolean mask of the pieces to consider (default all).
        """
        if len(self.coeffs) == 0:
            return 0.0
        T = np.diff(self.breaks)
        if pieces is not None:
            T = np.where(pieces, T, 0.0)
        acc = derivative_coefficients(self.coeffs, 2)
        a_start = acc[:, 0]
        a_end = horner(acc, T)
        scale = max(1.0, float(np.max(np.abs(acc[:, 0]))))
        moving = T > 0
        jumps = np.abs(a_start[1:] - a_end[:-1])[moving[1:] & moving[:-1]]
        if jumps.size and np.max(jumps) > tol * scale:
            return float("inf")
        j = derivative_coefficients(self.coeffs, 3)   # j0 + j1 t + j2 t^2
        ends = np.maximum(np.abs(j[:, 0]), np.abs(horner(j, T)))
        with np.errstate(divide="ignore", invalid="ignore"):
            tv = np.where(j[:, 2] != 0, -j[:, 1] / (2 * j[:, 2]), -1.0)
        inside = (tv > 0) & (tv < T)
        vertex = np.where(inside, np.abs(horner(j, np.where(inside, tv, 0.0))), 0.0)
        return float(np.max(np.where(moving, np.maximum(ends, vertex), 0.0)))
