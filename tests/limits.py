"""What a drive sees, measured on the sampled stream: the TCP's and every joint's speed,
acceleration and jerk by differences of the rows, against the limits in force (shared by the
smoothness, cell, stream and online tests).

The TCP's acceleration (tangential and normal together) is held to ACCEL while the tool
speeds up and to DECEL while it slows down (docs/language.md, docs/motion.md: "ACCEL (DECEL
when braking)"); which of the two applies is read from the rows themselves: a second
difference over rows k, k+1, k+2 is speeding up when the chord speeds (mean speeds between
rows) grow on each step from row k - 1 to row k + 3, slowing down when they fall on each; where
the tool changes from one to the other within those rows (a stop at a corner, the end of a
zone) the difference mixes both phases and the larger limit holds."""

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


def phases(t: np.ndarray, xyz: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """For each second difference (rows k, k+1, k+2): whether the tool speeds up, and whether
    it slows down, on every step of rows k - 1 .. k + 3 (neither where it changes)."""
    chord = np.linalg.norm(np.diff(xyz, axis=0), axis=1) / np.diff(t)
    step = np.sign(np.diff(chord))
    padded = np.concatenate([[0.0], step, [0.0]])
    n = len(step)
    near = np.array([padded[k:k + n] for k in range(3)])
    return np.all(near > 0, axis=0), np.all(near < 0, axis=0)


def row_ratios(t, xyz, q, robot: Robot, cart, accel, decel, jerk) -> dict[str, float]:
    """Peaks over limits of rows at times ``t`` [s] with TCP positions ``xyz`` (N, 3) [mm] and
    joints ``q`` (N, 4): ``tcp_accel`` against ``accel`` [mm/s^2] where the tool speeds up,
    ``decel`` where it slows down (``phases``), the larger where it changes; ``tcp_jerk``
    against ``jerk`` [mm/s^3] (per-row arrays, the largest over each difference's rows); on
    the windows of rows where ``cart`` holds;
    ``joint_speed``, ``joint_accel``, ``joint_jerk``: the worst joint against the robot's
    limits, all rows."""
    _, a, j = differences(t, xyz)
    up, down = phases(t, xyz)
    out = {}
    for name, value, width in (("tcp_accel", a, 3), ("tcp_jerk", j, 4)):
        n = len(value)
        inside = np.all([cart[k:k + n] for k in range(width)], axis=0)
        if name == "tcp_accel":
            a_lim, d_lim = (np.max([x[k:k + n] for k in range(width)], axis=0)
                            for x in (accel, decel))
            lim = np.where(up, a_lim, np.where(down, d_lim, np.maximum(a_lim, d_lim)))
        else:
            lim = np.max([jerk[k:k + n] for k in range(width)], axis=0)
        norm = np.linalg.norm(value, axis=1)
        out[name] = float(np.max(norm[inside] / lim[inside], initial=0.0))
    for name, value, lim in zip(("joint_speed", "joint_accel", "joint_jerk"),
                                differences(t, q),
                                (robot.joint_speed, robot.joint_accel, robot.joint_jerk)):
        out[name] = float(np.max(np.abs(value) / np.asarray(lim), initial=0.0))
    return out


def _rows(cols):
    return (np.column_stack([cols["x"], cols["y"], cols["z"]]),
            np.column_stack([cols[c] for c in ("j1", "j2", "j3", "j4")]))


def stream_ratios(traj, cols, robot: Robot) -> dict[str, float]:
    """Peaks over limits of a run's stream: the TCP on the rows of Cartesian moves against
    each move's ACCEL (speeding up) / DECEL (slowing down) and JERK; the joints on all rows
    (``row_ratios``)."""
    moves = traj.program.moves
    seg = cols["segment"].astype(int)
    per_move = lambda f, last: np.array([f(m) for m in moves] + [last])[seg]  # noqa: E731
    xyz, q = _rows(cols)
    return row_ratios(cols["t"], xyz, q, robot, per_move(lambda m: m.is_cartesian, False),
                      per_move(lambda m: m.accel, np.inf), per_move(lambda m: m.decel, np.inf),
                      per_move(lambda m: m.jerk, np.inf))


def limited_ratios(cols, robot: Robot, accel: float, decel: float, jerk: float) -> dict:
    """``row_ratios`` of rows all under one set of Cartesian limits [mm/s^2, mm/s^3] (an
    online stream of straight Cartesian moves: its stops and aborts)."""
    xyz, q = _rows(cols)
    n = len(cols["t"])
    return row_ratios(cols["t"], xyz, q, robot, np.ones(n, bool), np.full(n, float(accel)),
                      np.full(n, float(decel)), np.full(n, float(jerk)))


def paused_ratios(program, robot: Robot, profile: str, rng, fast: bool, resume_after: float,
                  times: int = 8) -> list[tuple[float, dict]]:
    """``program`` under ``profile`` at 1 ms, paused (``fast``: aborted) at ``times`` random
    times and resumed ``resume_after`` [s] later: each run never slower than the whole, its
    stream never running backwards and ending where the whole ends; (time, its
    ``stream_ratios``) per run."""
    import pytest

    from scaractl.motion.planned import build
    from scaractl.motion.profiles.plan import Go, Stop
    from scaractl.motion.sampler import sample_all

    whole = build(program, robot, profile=profile, cycle=0.001)
    end = sample_all(whole)
    out = []
    for t in rng.uniform(0.05, whole.duration - 0.05, times).tolist():
        traj = build(program, robot, profile=profile, cycle=0.001,
                     stops=[Stop(t, fast=fast), Go(t + resume_after)])
        assert traj.duration >= whole.duration - 1e-9, t
        cols = sample_all(traj)
        assert np.all(cols["v"] >= -1e-9), t
        assert (cols["x"][-1], cols["y"][-1]) == pytest.approx((end["x"][-1], end["y"][-1]),
                                                                abs=1e-9)
        out.append((t, stream_ratios(traj, cols, robot)))
    return out
