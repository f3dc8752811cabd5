"""Moves -> path pieces + junction caps + speed plan: everything the stream samples.

Each speed section of the plan moves one path piece: a line, an arc (a MOVC, or a ZONE
blend), a spline, a joint-space move (MOVJ, progress 0..1) or a standstill (WAIT).
Reachability and joint limits are checked here on every piece, before any sampling.

The builder (:mod:`.builder`) runs four parts in order, one module each:

- :mod:`.placing`: each move's pieces from the joints it starts at, checked along their paths;
- :mod:`.corners`: ZONE's corner paths, transitions at tangent junctions whose curvature
  steps, joint moves blended in time;
- :mod:`.rating`: the Cartesian pieces' rates along the path, the caps and tangential limits
  they leave, and the speed ladders that cut a piece where its speed limit curve varies;
- :mod:`.sections`: the speed sections and the speeds at their junctions, with the notes.

:mod:`.piece` holds the values they make: :class:`PathPiece` and :class:`Trajectory`.
"""

from scaractl.motion.kinds import SPLINE, TIMED, in_context
from scaractl.motion.pieces.builder import Growth, _Builder, build_growing, extend, planned
from scaractl.motion.pieces.piece import ERROR_CODES, NOTE_CODES, PathPiece, Trajectory

__all__ = ["ERROR_CODES", "NOTE_CODES", "SPLINE", "TIMED", "Growth", "PathPiece", "Trajectory",
           "_Builder", "build_growing", "extend", "in_context", "planned"]
