"""Forward and inverse kinematics of the SCARA arm, vectorized over rows of poses.

Conventions (docs/motion.md): joints ``(j1 [deg], j2 [deg], j3 [mm], j4 [deg])``;
pose ``(x, y, z [mm], phi [deg])`` with
  x = L1 cos j1 + L2 cos(j1 + j2), y = L1 sin j1 + L2 sin(j1 + j2),
  z = z_offset + j3, phi = j1 + j2 + j4.
The elbow: ``lefty`` is j2 > 0 (the forearm turns counter-clockwise seen from above),
``righty`` is j2 < 0.

A tool (``tool = (tx, ty, tz [mm], tphi [deg])``, the tool centre point in the flange's frame,
which turns with the flange's yaw j1 + j2 + j4) makes the pose the TCP's:
  (x, y) = flange (x, y) + R(j1 + j2 + j4) (tx, ty),  z = flange z + tz,  phi = j1 + j2 + j4 + tphi.
No tool (None, or all zeros) is the flange itself.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from scaractl.kinematics.robot import Robot

HAND_SIGN = {"lefty": 1.0, "righty": -1.0}


def hand_of(joints) -> str:
    """The elbow configuration of a joint vector."""
    return "lefty" if float(np.asarray(joints)[1]) >= 0 else "righty"


def planar_forward(robot: Robot, j1, j2) -> tuple[np.ndarray, np.ndarray]:
    """x, y [mm] of the flange for arrays of j1, j2 [deg]."""
    a, b = np.radians(j1), np.radians(j1 + j2)
    return robot.l1 * np.cos(a) + robot.l2 * np.cos(b), robot.l1 * np.sin(a) + robot.l2 * np.sin(b)


def has_tool(tool) -> bool:
    """Whether ``tool`` (None, a 4-vector, or rows of them) moves the TCP off the flange."""
    if tool is None:
        return False
    if type(tool) is tuple:              # a move's tool: the usual case, without numpy
        return any(tool)
    return bool(np.any(np.asarray(tool, dtype=float)))


def tool_offset(tool, yaw) -> tuple[np.ndarray, np.ndarray]:
    """The TCP's planar offset from the flange [mm] for a ``tool`` (4,) or (N, 4) at flange
    yaws ``yaw`` [deg]: R(yaw) (tx, ty)."""
    t = np.asarray(tool, dtype=float)
    a = np.radians(yaw)
    c, s = np.cos(a), np.sin(a)
    return c * t[..., 0] - s * t[..., 1], s * t[..., 0] + c * t[..., 1]


def with_tool(flange, tool) -> np.ndarray:
    """Flange poses (..., 4) -> the TCP's poses of ``tool``."""
    p = np.array(flange, dtype=float)
    if not has_tool(tool):
        return p
    t = np.asarray(tool, dtype=float)
    ox, oy = tool_offset(t, p[..., 3])
    p[..., 0] += ox
    p[..., 1] += oy
    p[..., 2] += t[..., 2]
    p[..., 3] += t[..., 3]
    return p


def flange_of(poses, tool) -> np.ndarray:
    """The TCP's poses (..., 4) of ``tool`` -> the flange's."""
    p = np.array(poses, dtype=float)
    if not has_tool(tool):
        return p
    t = np.asarray(tool, dtype=float)
    p[..., 3] -= t[..., 3]
    ox, oy = tool_offset(t, p[..., 3])
    p[..., 0] -= ox
    p[..., 1] -= oy
    p[..., 2] -= t[..., 2]
    return p


def forward(robot: Robot, joints, tool=None) -> np.ndarray:
    """Joints (..., 4) -> poses (..., 4): x, y, z [mm], phi [deg] of the flange, or of the TCP
    of ``tool`` (tx, ty, tz, tphi)."""
    q = np.asarray(joints, dtype=float)
    out = np.empty(q.shape)
    out[..., 0], out[..., 1] = planar_forward(robot, q[..., 0], q[..., 1])
    out[..., 2] = robot.z_offset + q[..., 2]
    out[..., 3] = q[..., 0] + q[..., 1] + q[..., 3]
    return with_tool(out, tool) if has_tool(tool) else out


def reach_error(robot: Robot, poses) -> np.ndarray:
    """How far each pose lies outside the planar workspace [mm] (0 inside)."""
    p = np.asarray(poses, dtype=float)
    r = np.hypot(p[..., 0], p[..., 1])
    inner, outer = robot.reach
    return np.maximum(np.maximum(inner - r, r - outer), 0.0)


class PlanarIK(NamedTuple):
    """The planar inverse kinematics of points x, y: j1 in (-180, 180] and j2 [deg], with
    cos j1, sin j1 and sin j2 kept for the Jacobian, and ``c2``, cos j2 before it is clipped
    to [-1, 1] (beyond, the point is out of reach)."""

    j1: np.ndarray
    j2: np.ndarray
    cos1: np.ndarray
    sin1: np.ndarray
    sin2: np.ndarray
    c2: np.ndarray


def planar_inverse(robot: Robot, x, y, hand) -> PlanarIK:
    """Closed form for arrays of x, y [mm]; ``hand`` +1 (lefty) or -1 (righty), or an array.

    cos j1 and sin j1 come from x, y and the elbow by algebra, so a point costs one arccos
    and one arctan2.
    """
    l1, l2 = robot.l1, robot.l2
    r2 = x * x + y * y
    c2 = (r2 - (l1 * l1 + l2 * l2)) / (2.0 * l1 * l2)
    cos2 = np.clip(c2, -1.0, 1.0)
    sin2 = hand * np.sqrt(1.0 - cos2 * cos2)
    k1, k2 = l1 + l2 * cos2, l2 * sin2
    with np.errstate(divide="ignore", invalid="ignore"):     # r = 0: on the shoulder axis
        cos1, sin1 = (k1 * x + k2 * y) / r2, (k1 * y - k2 * x) / r2
    return PlanarIK(np.degrees(np.arctan2(sin1, cos1)), hand * np.degrees(np.arccos(cos2)),
                    cos1, sin1, sin2, c2)


def planar_rates(robot: Robot, ik: PlanarIK, x, y, xd, yd) -> tuple[np.ndarray, np.ndarray]:
    """j1', j2' [deg/s] for flange speeds xd, yd [mm/s] at the points x, y of ``ik``: the
    planar Jacobian inverted in closed form (inf at the singularity, sin j2 = 0)."""
    radial = x * xd + y * yd
    with np.errstate(divide="ignore", invalid="ignore"):
        det = np.radians(robot.l1 * robot.l2 * ik.sin2)
        return ((radial - robot.l1 * (ik.cos1 * xd + ik.sin1 * yd)) / det, -radial / det)


def inverse_point(robot: Robot, x: float, y: float, z: float, phi: float, hand: str,
                  j1_ref: float, tol: float = 1e-9) -> np.ndarray | None:
    """:func:`inverse` of one flange pose (x, y, z [mm], phi [deg]) in floats, without
    numpy's per-call cost (a move's end, solved as moves are placed): joints (4,) with j1
    nearest ``j1_ref``, or None beyond ``tol`` mm outside the reach."""
    l1, l2 = robot.l1, robot.l2
    r = math.hypot(x, y)
    inner, outer = robot.reach
    if max(inner - r, r - outer, 0.0) > tol:
        return None
    r2 = x * x + y * y
    cos2 = min(max((r2 - (l1 * l1 + l2 * l2)) / (2.0 * l1 * l2), -1.0), 1.0)
    sign = HAND_SIGN[hand]
    sin2 = sign * math.sqrt(1.0 - cos2 * cos2)
    k1, k2 = l1 + l2 * cos2, l2 * sin2
    j1 = math.degrees(math.atan2((k1 * y - k2 * x) / r2, (k1 * x + k2 * y) / r2))
    j2 = sign * math.degrees(math.acos(cos2))
    j1 += 360.0 * round((j1_ref - j1) / 360.0)
    return np.array([j1, j2, z - robot.z_offset, phi - j1 - j2])


def inverse(robot: Robot, poses, hand: str, j1_ref: float | None = None,
            tol: float = 1e-9, tool=None) -> tuple[np.ndarray, np.ndarray]:
    """Poses (N, 4) -> joints (N, 4) with the elbow ``hand``; and a mask of reachable rows.
    With ``tool`` the poses are its TCP's (the flange's reach and joints are solved for).

    j1 is unwrapped along the rows (no 360-degree jumps) and placed nearest ``j1_ref``;
    j4 = phi - j1 - j2 follows phi as written, so it is continuous too.
    Unreachable rows (beyond ``tol`` mm outside the reach) get NaN joints.
    """
    p = np.atleast_2d(np.asarray(poses, dtype=float))
    if has_tool(tool):
        p = flange_of(p, tool)
    ik = planar_inverse(robot, p[:, 0], p[:, 1], HAND_SIGN[hand])
    ok = reach_error(robot, p) <= tol
    q1d = ik.j1
    if len(q1d) > 1 and np.abs(np.diff(q1d)).max() > 180.0:
        q1d = np.degrees(np.unwrap(np.radians(q1d)))
    if j1_ref is not None and len(q1d):
        q1d = q1d + 360.0 * np.round((j1_ref - q1d[0]) / 360.0)
    q = np.stack([q1d, ik.j2, p[:, 2] - robot.z_offset, p[:, 3] - q1d - ik.j2], axis=1)
    q[~ok] = np.nan
    return q, ok
