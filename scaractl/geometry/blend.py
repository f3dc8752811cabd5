"""Tangent blends that round a corner (ZONE): the fillet arc between two lines, and the
trim of any corner."""

from __future__ import annotations

import numpy as np

from scaractl.geometry import GeometryError
from scaractl.geometry.arc import Arc


def fillet(corner, d_in, d_out, radius: float) -> tuple[Arc, float]:
    """The arc of ``radius`` [mm] tangent to both lines of a corner, and the trim [mm].

    ``d_in`` / ``d_out``: unit directions of the lines into and out of ``corner``. The arc
    starts ``trim`` before the corner on the first line and ends ``trim`` after it on the
    second, with trim = radius * tan(theta / 2), theta the turning angle.
    """
    d_in, d_out = np.asarray(d_in, float), np.asarray(d_out, float)
    cos_t = float(np.clip(d_in @ d_out, -1.0, 1.0))
    theta = float(np.arccos(cos_t))
    trim = corner_trim(d_in, d_out, radius)
    start = np.asarray(corner, float) - trim * d_in
    normal = d_out - cos_t * d_in
    normal /= np.linalg.norm(normal)
    center = start + radius * normal
    return Arc(center, radius, -normal, d_in, theta), float(trim)


def corner_trim(d_in, d_out, radius: float) -> float:
    """How far before and after a corner its blend starts and ends [mm]: radius tan(theta/2),
    theta the angle between the unit tangents ``d_in`` and ``d_out``."""
    cos_t = float(np.clip(np.asarray(d_in, float) @ np.asarray(d_out, float), -1.0, 1.0))
    theta = float(np.arccos(cos_t))
    if theta > np.radians(179.0):
        raise GeometryError(f"the path turns back ({np.degrees(theta):.1f} deg): "
                            "such a corner cannot be rounded")
    return float(radius * np.tan(theta / 2.0))
