"""Kinds of path piece, and the messages about a move that every motion module words alike.

Below :mod:`scaractl.motion.pieces`, which builds the pieces, so that the modules that only
read a :class:`~scaractl.motion.pieces.Trajectory` (the sampler, the outputs' timeline) and
input shaping, which :func:`~scaractl.motion.planned.build` applies through the sampler, need
not import the builder (tests/test_layout.py: no import circles).
"""

from __future__ import annotations

import math

from scaractl.kinematics import workspace
from scaractl.kinematics.robot import Robot
from scaractl.kinematics.scara import flange_of
from scaractl.lang.moves import Move

LINE, ARC, SPLINE, JOINT, JOINT_CORNER, TIMED = 0, 1, 2, 3, 4, 5
#: Kinds of piece that move the joints in joint space (MOVJ, its corner paths, WAIT, and the
#: timed joint motions of JUMPs: :mod:`scaractl.motion.timed`).
JOINT_KINDS = (JOINT, JOINT_CORNER, TIMED)


def in_context(move: Move, message: str) -> str:
    """``message`` with the loops and calls that made ``move``, if any
    ("..., in FOR i = 3 (line 4), CALL pick(2) (line 9)")."""
    return f"{message}, in {', '.join(move.context)}" if move.context else message


def leaves_reach(robot: Robot, move: Move, point) -> str:
    """The message for a path that leaves the workspace at ``point`` (x, y, z [mm], phi
    [deg]: the TCP of the move's tool; r is the flange's)."""
    flange = flange_of(point, move.tool) if len(point) == 4 else point
    return (f"{move.kind} leaves the arm's reach at {_fmt(point[:3])}: r = "
            f"{math.hypot(flange[0], flange[1]):.3f} mm" + (" (of the flange)" if any(move.tool)
                                                            and len(point) == 4 else "")
            + f", the arm reaches {workspace.describe_band(robot)}")


def _fmt(values) -> str:
    """``(300.000, 0.000, 50.000)``; magnitudes beyond any arm in ``%g`` form."""
    return "(" + ", ".join(f"{v:.3f}" if abs(v) < 1e7 else f"{v:.6g}" for v in values) + ")"
