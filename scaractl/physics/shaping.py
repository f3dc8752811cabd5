"""The arm's ringing mode at a pose, from the ``[dynamics]`` model: what tunes a shaper that
names no frequency (:mod:`scaractl.motion.shaping`)."""

from __future__ import annotations

import functools
from dataclasses import replace

from scaractl.kinematics.robot import Robot
from scaractl.physics.dynamics import DynamicsError, dynamics_from_table
from scaractl.physics.model import Arm, SimulationError, build_arm, modes

#: Modes damped more than this do not ring after a stop (the servo's own, heavily damped
#: modes): the automatic frequency is the lowest mode damped less.
RINGING_DAMPING = 0.5


def ringing_mode(arm: Arm, joints) -> tuple[float, float]:
    """(frequency [Hz], damping ratio) of the lowest mode of the servoed ``arm`` at
    ``joints`` (deg, mm) damped less than :data:`RINGING_DAMPING`."""
    found = [m for m in modes(arm, joints) if m.damping_ratio < RINGING_DAMPING]
    if not found:
        raise SimulationError(f"the arm has no mode damped less than {RINGING_DAMPING:g} at "
                              "this pose: nothing rings")
    return found[0].frequency_hz, found[0].damping_ratio


def file_mode(robot: Robot, joints) -> tuple[float, float]:
    """:func:`ringing_mode` of the robot file's ``[dynamics]`` model (needs MuJoCo)."""
    if not robot.dynamics_table:
        raise DynamicsError(f"the robot file ({robot.name}) has no [dynamics] table to find "
                            "the arm's modes in (docs/physics.md lists its keys)")
    return ringing_mode(_arm(robot), joints)


def with_modes(robot: Robot) -> Robot:
    """``robot`` whose shapers without a frequency are tuned by :func:`file_mode`."""
    return replace(robot, mode_finder=file_mode)


@functools.lru_cache(maxsize=8)
def _arm(robot: Robot) -> Arm:
    table = {k: list(v) if isinstance(v, tuple) else v for k, v in robot.dynamics_table}
    return build_arm(robot, dynamics_from_table(table, robot, f"[dynamics] of {robot.name}"))
