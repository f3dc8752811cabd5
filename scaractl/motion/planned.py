"""Program -> the planned trajectory, shaped: the path pieces and their speed plan
(:mod:`scaractl.motion.pieces`), then the moves' input shaping (:mod:`scaractl.motion.shaping`).
"""

from __future__ import annotations

from scaractl.kinematics.robot import Robot
from scaractl.lang.moves import Program
from scaractl.motion.pieces import Trajectory, build_growing
from scaractl.motion.shaping import shaped_plan


def build(program: Program, robot: Robot | None = None, profile: str | None = None,
          cycle: float | None = None, stops=()) -> Trajectory:
    """Program -> :class:`~scaractl.motion.pieces.Trajectory`. ``profile`` / ``cycle``
    override the program's settings; ``stops``: the online interpolator's
    :class:`~scaractl.motion.profiles.plan.Stop` / ``Go`` events. The moves' input shaping
    (SHAPER) is applied here, to the whole plan: not to the plans that grow
    (:func:`~scaractl.motion.pieces.build_growing`, :func:`~scaractl.motion.pieces.extend`:
    the online queue, long runs block by block)."""
    return shaped_plan(build_growing(program, robot, profile, cycle, stops)[0])
