"""Random programs for the tests (seeded): one statement a line."""

import numpy as np


def statements(seed: int, count: int) -> list[str]:
    """A random program of every kind of move, ZONEs and settings, one statement a line."""
    rng = np.random.default_rng(seed)
    out = []
    for _ in range(count):
        x, y, z = 240 + 50 * rng.random(), -70 + 140 * rng.random(), 45 + 10 * rng.random()
        kind = rng.choice(["MOVL"] * 5 + ["ZONE", "MOVC", "MOVJ", "WAIT", "SPEED", "SPLINE"])
        if kind == "MOVL":
            out.append(f"MOVL ({x:.3f}, {y:.3f}, {z:.3f}, {20 * rng.random():.3f})")
        elif kind == "ZONE":
            out.append(f"ZONE {rng.choice([0, 1, 3, 6])}")
        elif kind == "MOVC":
            out.append("MOVC Here + (4, 3, 0, 0) Here + (0, 7, 0, 0)")
        elif kind == "MOVJ":
            out.append(f"MOVJ ({x:.3f}, {y:.3f}, {z:.3f}, 0) VJ={rng.choice([30, 80])}%")
        elif kind == "WAIT":
            out.append(f"WAIT {rng.choice([0, 0.02])} s")
        elif kind == "SPEED":
            out.append(f"SPEED {rng.choice([60, 120, 200])}")
        else:
            out.append(f"SPLINE ({x:.3f}, {y:.3f}, {z:.3f}, 0) "
                       f"({x + 6:.3f}, {y + 5:.3f}, {z:.3f}, 0)")
    return out
