"""Path segments with one vectorized protocol.

Every segment has ``length`` [mm] and evaluates arrays of path lengths ``s`` [mm]:
``point(s)`` -> (N, 3) [mm], ``tangent(s)`` -> (N, 3) unit vectors, ``curvature(s)`` -> (N,)
[1/mm]. Segments are immutable values.
"""

from scaractl.errors import GeometryError
from scaractl.geometry.arc import Arc
from scaractl.geometry.blend import corner_paths
from scaractl.geometry.line import Line
from scaractl.geometry.polycurves import PolyCurve, PolyCurves
from scaractl.geometry.spline import Spline

__all__ = ["Arc", "GeometryError", "Line", "PolyCurve", "PolyCurves", "Spline", "corner_paths"]
