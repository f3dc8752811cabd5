"""The time-optimal duration of a planned path under the joint limits alone (TOPP-RA).

A :class:`~scaractl.motion.pieces.Trajectory` moves the tool along a Cartesian path at a speed
our planner chose: each path piece gets one speed cap and tangential limits that keep every
joint's speed, acceleration and jerk within the robot's limits on the whole piece
(``scaractl/motion/limits.py``). This module asks TOPP-RA (the ``toppra`` package, 0.6.x) for
the fastest motion along the *same* geometric path that keeps every joint's speed and
acceleration within the robot's limits, starting and ending at rest. Its duration is a lower
bound for ours: our plan obeys the same speed and acceleration limits on the same path, and
also the joints' jerk limits (``robot.joint_jerk``), which TOPP-RA does not know.

Method. The whole path is sampled by path length (every ``spacing`` mm, 0.5 by default,
pieces concatenated), the joints come from the inverse kinematics with each piece's elbow
and j1 branch, and TOPP-RA gets a cubic spline through them (``SplineInterpolator``), the
joint speed and acceleration constraints, and ``gridpoints`` evenly spaced along the path.
The gridpoints are doubled until the duration changes by less than ``tol`` (relative); the
duration of the finer grid is reported (it converges from above, about as 1 / gridpoints).
Where the joint path has a corner (the tool's tangent or yaw rate steps: an exact stop) every
motion must stop, so the path is cut there and the rest-to-rest durations are added.

Units. Path length s [mm]; joints j1, j2, j4 [deg] and j3 [mm]; the limits are the robot's
``joint_speed`` [deg/s | mm/s] and ``joint_accel`` [deg/s^2 | mm/s^2]; durations [s]; path
speeds [mm/s]. TOPP-RA itself is given the path parameter u = s / S with S [mm] chosen so that
du/dt <= 1 1/s (its solver caps (du/dt)^2 at 1e4).
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass

import numpy as np

from scaractl.errors import ScaraError
from scaractl.kinematics.robot import Robot
from scaractl.kinematics.scara import inverse

#: Spacing of the joint samples along the path [mm].
SPACING = 0.5
#: Gridpoints of TOPP-RA's first solve of a stretch, and the most it is doubled to.
GRID_START, GRID_MAX = 400, 51_200
#: Relative change of the duration between a grid and its double that counts as converged.
TOLERANCE = 1e-3
#: A relative step of the joints' rates by path length (in seconds per mm of each joint's
#: speed limit) above which the joint path has a corner: every motion stops there.
CORNER = 1e-3
#: Step [mm] of the one-sided differences that take the joint rates at piece ends.
_H = 1e-3


class ToppError(ScaraError):
    """The time-optimal comparison could not be made."""


class ToppUnsupported(ToppError):
    """The program has moves the comparison does not handle (only MOVL, MOVC and SPLINE,
    with ZONE corner paths, are)."""


class ToppraMissing(ToppError):
    """The ``toppra`` package is not installed."""


class ToppraFailed(ToppError):
    """TOPP-RA found no parameterization (or the path is not continuous in joint space)."""


def require_toppra():
    """The ``toppra`` module, or :class:`ToppraMissing` with how to install it."""
    try:
        import toppra
    except ImportError as error:
        raise ToppraMissing(f"the time-optimal comparison needs the toppra package ({error}): "
                            "pip install toppra  (or pip install 'scaractl[bench]')") from None
    return toppra


@dataclass(frozen=True)
class JointPath:
    """One rest-to-rest stretch of a path: path length ``s`` (n,) [mm] from 0 and the
    joints ``q`` (n, 4) [deg, deg, mm, deg] there."""

    s: np.ndarray
    q: np.ndarray

    @property
    def length(self) -> float:
        return float(self.s[-1])


@dataclass(frozen=True)
class ToppResult:
    """TOPP-RA's optimum along a trajectory's path.

    ``duration`` [s]; ``stretches``: rest-to-rest stretches solved (1 unless the path has
    exact stops); ``gridpoints``: of the reported solves, added over the stretches;
    ``change``: the largest relative change of a stretch's duration at its last doubling;
    ``peak_speed``: the highest path speed [mm/s]; ``length`` [mm]; ``solve_s``: wall time
    of all solves [s]; ``speed_share``, ``accel_share``: the highest joint speed and
    acceleration of the result as shares of their limits (the worst joint; sampled).
    """

    duration: float
    stretches: int
    gridpoints: int
    change: float
    peak_speed: float
    length: float
    solve_s: float
    speed_share: float = math.nan
    accel_share: float = math.nan


def _joints(robot: Robot, piece, s: np.ndarray) -> np.ndarray:
    poses = np.column_stack([piece.curve.point(s), piece.phi(s)])
    q, ok = inverse(robot, poses, piece.hand, piece.j1_start, tool=piece.tool)
    if not ok.all():
        raise ToppraFailed(f"the path leaves the arm's reach at s = {s[~ok][0]:.3f} mm of a piece")
    return q


def _end_rates(robot: Robot, piece) -> tuple[np.ndarray, np.ndarray]:
    """The joints' rates by path length at the start and the end of a piece [deg/mm | mm/mm]
    (second-order one-sided differences)."""
    h = min(_H, piece.length / 4.0)
    q = _joints(robot, piece, np.array([0.0, h, 2 * h, piece.length - 2 * h,
                                        piece.length - h, piece.length]))
    start = (-3.0 * q[0] + 4.0 * q[1] - q[2]) / (2.0 * h)
    end = (3.0 * q[5] - 4.0 * q[4] + q[3]) / (2.0 * h)
    return start, end


def joint_paths(traj, robot: Robot | None = None, spacing: float = SPACING) -> list[JointPath]:
    """The trajectory's path in joint space, sampled every ``spacing`` mm (at most), cut into
    rest-to-rest stretches where the joint path has a corner."""
    robot = robot or traj.robot
    for piece in traj.pieces:
        if not piece.cartesian or piece.curve is None:
            kinds = sorted({m.kind for m in traj.program.moves if not m.is_cartesian})
            raise ToppUnsupported(
                "the time-optimal comparison takes programs of Cartesian moves only (MOVL, "
                f"MOVC, SPLINE, with ZONE corner paths); this one has {', '.join(kinds)}")
    if not traj.pieces:
        raise ToppUnsupported("the program has no motion")
    per_speed = 1.0 / np.asarray(robot.joint_speed)      # rates in s/mm at each joint's limit
    stretches: list[JointPath] = []
    s_parts: list[np.ndarray] = []
    q_parts: list[np.ndarray] = []
    offset, last_end = 0.0, None
    for piece in traj.pieces:
        n = max(3, math.ceil(piece.length / spacing) + 1)
        s = np.linspace(0.0, piece.length, n)
        q = _joints(robot, piece, s)
        start_rate, end_rate = _end_rates(robot, piece)
        if s_parts:
            gap = np.abs(q[0] - q_parts[-1][-1]).max()
            if gap > 1e-6:
                raise ToppraFailed(f"the joint path jumps by {gap:.3g} between two pieces")
            a, b = last_end * per_speed, start_rate * per_speed
            if np.abs(a - b).max() > CORNER * max(np.abs(a).max(), np.abs(b).max()):
                stretches.append(JointPath(np.concatenate(s_parts), np.concatenate(q_parts)))
                s_parts, q_parts, offset = [], [], 0.0
            else:
                s, q = s[1:], q[1:]
        s_parts.append(s + offset)
        q_parts.append(q)
        offset += piece.length
        last_end = end_rate
    stretches.append(JointPath(np.concatenate(s_parts), np.concatenate(q_parts)))
    return stretches


def _solve(ta, stretch: JointPath, robot: Robot, gridpoints: int):
    """One TOPP-RA solve of a stretch, rest to rest: duration [s], peak path speed [mm/s],
    and the joint trajectory."""
    from toppra import algorithm, constraint

    vlim = np.asarray(robot.joint_speed, dtype=float)
    alim = np.asarray(robot.joint_accel, dtype=float)
    rates = np.abs(np.gradient(stretch.q, stretch.s, axis=0))          # [deg/mm | mm/mm]
    with np.errstate(divide="ignore"):
        bound = np.min(np.where(rates > 0, vlim / rates, np.inf), axis=1)  # [mm/s]
    finite = bound[np.isfinite(bound)]
    scale = max(stretch.length, float(finite.max()) if finite.size else 0.0)   # S [mm]
    path = ta.SplineInterpolator(stretch.s / scale, stretch.q)
    velocity = constraint.JointVelocityConstraint(np.column_stack([-vlim, vlim]))
    accel = constraint.JointAccelerationConstraint(np.column_stack([-alim, alim]))
    grid = np.linspace(0.0, stretch.length / scale, gridpoints + 1)
    instance = algorithm.TOPPRA([velocity, accel], path, gridpoints=grid,
                                parametrizer="ParametrizeConstAccel")
    result = instance.compute_trajectory(0.0, 0.0)
    if result is None:
        code = instance.problem_data.return_code
        raise ToppraFailed(f"TOPP-RA found no parameterization of a {stretch.length:.3f} mm "
                           f"stretch at {gridpoints} gridpoints: {getattr(code, 'value', code)}")
    peak = float(np.max(instance.problem_data.sd_vec)) * scale
    return float(result.duration), peak, result


def _shares(result, robot: Robot, points: int = 10_001) -> tuple[float, float]:
    """The highest joint speed and acceleration of a TOPP-RA result, as shares of the limits."""
    t = np.linspace(0.0, result.duration, points)
    v = np.abs(result(t, 1)).max(axis=0) / np.asarray(robot.joint_speed)
    a = np.abs(result(t, 2)).max(axis=0) / np.asarray(robot.joint_accel)
    return float(v.max()), float(a.max())


def toppra_result(traj, robot: Robot | None = None, spacing: float = SPACING,
                  tol: float = TOLERANCE, gridpoints: int = GRID_START) -> ToppResult:
    """TOPP-RA's optimum along ``traj``'s path under ``robot``'s (default: the trajectory's)
    joint speed and acceleration limits, rest to rest, its gridpoints doubled from
    ``gridpoints`` until the duration changes by less than ``tol``."""
    robot = robot or traj.robot
    stretches = joint_paths(traj, robot, spacing)      # refuses other programs before importing
    ta = require_toppra()
    start = time.perf_counter()
    total, grids, change, peak, v_share, a_share = 0.0, 0, 0.0, 0.0, 0.0, 0.0
    for stretch in stretches:
        n = gridpoints
        coarse, _, _ = _solve(ta, stretch, robot, n)
        while True:
            n *= 2
            fine, top, result = _solve(ta, stretch, robot, n)
            step = abs(coarse - fine) / fine
            if step <= tol or n >= GRID_MAX:
                break
            coarse = fine
        total, grids = total + fine, grids + n
        change, peak = max(change, step), max(peak, top)
        v, a = _shares(result, robot)
        v_share, a_share = max(v_share, v), max(a_share, a)
    return ToppResult(total, len(stretches), grids, change, peak,
                      float(sum(s.length for s in stretches)), time.perf_counter() - start,
                      v_share, a_share)


def toppra_duration(traj, robot: Robot | None = None, **options) -> float:
    """The time-optimal duration [s] of ``traj``'s path under the joint speed and
    acceleration limits (see :func:`toppra_result` for the options)."""
    return toppra_result(traj, robot, **options).duration


__all__ = ["JointPath", "ToppError", "ToppResult", "ToppUnsupported", "ToppraFailed",
           "ToppraMissing", "joint_paths", "require_toppra", "toppra_duration", "toppra_result"]
