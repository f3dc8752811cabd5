"""What a drive sees, measured on the sampled stream: the TCP's and every joint's speed,
acceleration and jerk by differences of the rows, against the limits in force (shared by the
smoothness tests)."""

from __future__ import annotations

import numpy as np

from scaractl.kinematics.robot import Robot


def differences(t: np.ndarray, values: np.ndarray) -> list[np.ndarray]:
    """First, second and third divided differences (times 1, 2, 6): speed, acceleration,
    jerk of sampled ``values`` (N, k) at times ``t``, rows 1.., 2.., 3.. ."""
    out, d = [], values
    for order in (1, 2, 3):
        d = np.diff(d, axis=0) / (t[order:] - t[:-order])[:, None]
        out.append(d * (1, 2, 6)[order - 1])
    return out


def stream_ratios(traj, cols, robot: Robot) -> dict[str, float]:
    """Peaks over limits: ``tcp_accel`` / ``tcp_jerk`` over the Cartesian rows (windows of
    rows of Cartesian moves only) against each move's ACCEL / DECEL and JERK; ``joint_speed``,
    ``joint_accel``, ``joint_jerk``: the worst joint against the robot's limits, all rows."""
    t = cols["t"]
    moves = traj.program.moves
    seg = cols["segment"].astype(int)
    cart = np.array([m.is_cartesian for m in moves] + [False])[seg]
    accel = np.array([max(m.accel, m.decel) for m in moves] + [np.inf])[seg]
    jerk = np.array([m.jerk for m in moves] + [np.inf])[seg]
    xyz = np.column_stack([cols["x"], cols["y"], cols["z"]])
    q = np.column_stack([cols[c] for c in ("j1", "j2", "j3", "j4")])
    _, a, j = differences(t, xyz)
    out = {}
    for name, value, lim, width in (("tcp_accel", a, accel, 3), ("tcp_jerk", j, jerk, 4)):
        n = len(value)
        inside = np.all([cart[k:k + n] for k in range(width)], axis=0)
        worst = np.max([lim[k:k + n] for k in range(width)], axis=0)
        norm = np.linalg.norm(value, axis=1)
        out[name] = float(np.max(norm[inside] / worst[inside], initial=0.0))
    for name, value, lim in zip(("joint_speed", "joint_accel", "joint_jerk"),
                                differences(t, q),
                                (robot.joint_speed, robot.joint_accel, robot.joint_jerk)):
        out[name] = float(np.max(np.abs(value) / np.asarray(lim), initial=0.0))
    return out
