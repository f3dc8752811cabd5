"""The root the profiles' distance laws are inverted by where a jerk bound shapes them."""

from __future__ import annotations

import math


def cubic_root(p: float, q: float) -> float:
    """The positive root w of w^3 + p w = q (p, q >= 0), by Newton's method from an upper
    bound (cbrt(q), and q / p: the cubic is increasing and convex for w > 0, so the iterates
    fall monotonically onto the root)."""
    w = min(math.cbrt(q), q / p) if p > 0 else math.cbrt(q)
    for _ in range(60):
        step = (w * (w * w + p) - q) / (3.0 * w * w + p)
        w -= step
        if step <= 1e-15 * w:
            break
    return w
