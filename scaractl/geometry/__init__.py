"""Path segments with one vectorized protocol.

Every segment has ``length`` [mm] and evaluates arrays of path lengths ``s`` [mm]:
``point(s)`` -> (N, 3) [mm], ``tangent(s)`` -> (N, 3) unit vectors, ``curvature(s)`` -> (N,)
[1/mm]. Segments are immutable values.
"""

from scaractl.errors import ScaraError


class GeometryError(ScaraError):
    """A path cannot be built (collinear arc points, a corner too sharp to blend...)."""


from scaractl.geometry.arc import Arc  # noqa: E402
from scaractl.geometry.blend import corner_paths  # noqa: E402
from scaractl.geometry.line import Line  # noqa: E402
from scaractl.geometry.polycurves import PolyCurve, PolyCurves  # noqa: E402
from scaractl.geometry.spline import Spline  # noqa: E402

__all__ = ["Arc", "GeometryError", "Line", "PolyCurve", "PolyCurves", "Spline", "corner_paths"]
