"""Forward and inverse kinematics of the SCARA arm, vectorized over rows of poses.

Conventions (docs/motion.md): joints ``(j1 [deg], j2 [deg], j3 [mm], j4 [deg])``;
pose ``(x, y, z [mm], phi [deg])`` with
  x = L1 cos j1 + L2 cos(j1 + j2), y = L1 sin j1 + L2 sin(j1 + j2),
  z = z_offset + j3, phi = j1 + j2 + j4.
The elbow: ``lefty`` is j2 > 0 (the forearm turns counter-clockwise seen from above),
``righty`` is j2 < 0.
"""

from __future__ import annotations

import numpy as np

from scaractl.kinematics.robot import Robot

HAND_SIGN = {"lefty": 1.0, "righty": -1.0}


def hand_of(joints) -> str:
    """The elbow configuration of a joint vector."""
    return "lefty" if float(np.asarray(joints)[1]) >= 0 else "righty"


def forward(robot: Robot, joints) -> np.ndarray:
    """Joints (..., 4) -> poses (..., 4): x, y, z [mm], phi [deg]."""
    q = np.asarray(joints, dtype=float)
    q1, q12 = np.radians(q[..., 0]), np.radians(q[..., 0] + q[..., 1])
    out = np.empty(q.shape)
    out[..., 0] = robot.l1 * np.cos(q1) + robot.l2 * np.cos(q12)
    out[..., 1] = robot.l1 * np.sin(q1) + robot.l2 * np.sin(q12)
    out[..., 2] = robot.z_offset + q[..., 2]
    out[..., 3] = q[..., 0] + q[..., 1] + q[..., 3]
    return out


def reach_error(robot: Robot, poses) -> np.ndarray:
    """How far each pose lies outside the planar workspace [mm] (0 inside)."""
    p = np.asarray(poses, dtype=float)
    r = np.hypot(p[..., 0], p[..., 1])
    inner, outer = robot.reach
    return np.maximum(np.maximum(inner - r, r - outer), 0.0)


def inverse(robot: Robot, poses, hand: str, j1_ref: float | None = None,
            tol: float = 1e-9) -> tuple[np.ndarray, np.ndarray]:
    """Poses (N, 4) -> joints (N, 4) with the elbow ``hand``; and a mask of reachable rows.

    j1 is unwrapped along the rows (no 360-degree jumps) and placed nearest ``j1_ref``;
    j4 = phi - j1 - j2 follows phi as written, so it is continuous too.
    Unreachable rows (beyond ``tol`` mm outside the reach) get NaN joints.
    """
    p = np.atleast_2d(np.asarray(poses, dtype=float))
    l1, l2 = robot.l1, robot.l2
    x, y = p[:, 0], p[:, 1]
    c2 = (x * x + y * y - l1 * l1 - l2 * l2) / (2 * l1 * l2)
    ok = reach_error(robot, p) <= tol
    q2 = HAND_SIGN[hand] * np.arccos(np.clip(c2, -1.0, 1.0))
    q1 = np.arctan2(y, x) - np.arctan2(l2 * np.sin(q2), l1 + l2 * np.cos(q2))
    if len(q1) > 1 and np.abs(np.diff(q1)).max() > np.pi:
        q1 = np.unwrap(q1)
    q1d, q2d = np.degrees(q1), np.degrees(q2)
    if j1_ref is not None and len(q1d):
        q1d += 360.0 * np.round((j1_ref - q1d[0]) / 360.0)
    q = np.stack([q1d, q2d, p[:, 2] - robot.z_offset, p[:, 3] - q1d - q2d], axis=1)
    q[~ok] = np.nan
    return q, ok


def joint_rates(robot: Robot, joints, pose_rates) -> np.ndarray:
    """Joint speeds (N, 4) for Cartesian speeds (N, 4) [mm/s, deg/s] at ``joints`` (N, 4).

    Inverts the planar Jacobian; at the singularity (j2 = 0, 180 deg) the result is inf.
    """
    q = np.asarray(joints, dtype=float)
    pr = np.asarray(pose_rates, dtype=float)
    q1, q12 = np.radians(q[:, 0]), np.radians(q[:, 0] + q[:, 1])
    l1, l2 = robot.l1, robot.l2
    det = l1 * l2 * np.sin(np.radians(q[:, 1]))
    xd, yd = pr[:, 0], pr[:, 1]
    with np.errstate(divide="ignore", invalid="ignore"):
        w1 = (l2 * np.cos(q12) * xd + l2 * np.sin(q12) * yd) / det
        w2 = (-(l1 * np.cos(q1) + l2 * np.cos(q12)) * xd
              - (l1 * np.sin(q1) + l2 * np.sin(q12)) * yd) / det
    w1d, w2d = np.degrees(w1), np.degrees(w2)
    return np.stack([w1d, w2d, pr[:, 2], pr[:, 3] - w1d - w2d], axis=1)
