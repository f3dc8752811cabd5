"""Sampling a trajectory into the joint stream: one row per cycle, in bounded chunks.

Rows are at t = k * Ts and the last row exactly at the end of motion. Every quantity is
computed vectorized over a chunk of rows; memory stays bounded whatever the length.
Joint speeds and accelerations are checked against the robot's limits as rows are made.
"""

from __future__ import annotations

import math
from collections.abc import Iterator
from dataclasses import dataclass, field

import numpy as np

from scaractl.errors import Diagnostic, ProgramError
from scaractl.kinematics.robot import JOINT_UNITS, JOINTS
from scaractl.kinematics.scara import forward, inverse, joint_rates
from scaractl.planning.profile import derivative_coefficients, horner
from scaractl.trajectory import ARC, JOINT, LINE, SPLINE, Trajectory

#: Columns of the stream, in the contract's order, with their units.
COLUMNS = ("t", "j1", "j2", "j3", "j4", "x", "y", "z", "phi", "s", "v", "a", "jerk", "segment",
           "line")
UNITS = {"t": "s", "j1": "deg", "j2": "deg", "j3": "mm", "j4": "deg", "x": "mm", "y": "mm",
         "z": "mm", "phi": "deg", "s": "mm", "v": "mm/s", "a": "mm/s^2", "jerk": "mm/s^3",
         "segment": "", "line": ""}
CHUNK = 1 << 16


def sample_times(duration: float, cycle: float, start: int = 0, stop: int | None = None) -> np.ndarray:
    """Rows ``start..stop`` of the sample times: k * Ts, then the end of motion exactly."""
    n = sample_count(duration, cycle)
    stop = n if stop is None else min(stop, n)
    k = np.arange(start, stop, dtype=float)
    t = k * cycle
    if stop == n and n > 0:
        t[-1] = duration
    return t


def sample_count(duration: float, cycle: float) -> int:
    """How many rows a motion of ``duration`` [s] has at ``cycle`` [s]."""
    whole = math.floor(duration / cycle + 1e-9)
    on_grid = abs(whole * cycle - duration) <= 1e-9 * max(cycle, duration)
    return whole + 1 + (0 if on_grid else 1)


@dataclass
class _Tables:
    """The pieces packed into arrays, for gathers by section index."""

    kind: np.ndarray
    move: np.ndarray
    line: np.ndarray
    s_offset: np.ndarray
    phi0: np.ndarray
    phi_slope: np.ndarray
    p0: np.ndarray
    e1: np.ndarray
    e2: np.ndarray
    radius: np.ndarray
    q0: np.ndarray
    dq: np.ndarray
    lefty: np.ndarray
    splines: dict = field(default_factory=dict)

    @classmethod
    def of(cls, traj: Trajectory) -> "_Tables":
        n = len(traj.pieces)
        t = cls(np.zeros(n, int), np.zeros(n, int), np.zeros(n, int), np.zeros(n), np.zeros(n),
                np.zeros(n), np.zeros((n, 3)), np.zeros((n, 3)), np.zeros((n, 3)), np.ones(n),
                np.zeros((n, 4)), np.zeros((n, 4)), np.zeros(n, bool))
        moves = traj.program.moves
        for k, p in enumerate(traj.pieces):
            t.kind[k], t.move[k], t.line[k], t.s_offset[k] = p.kind, p.move, moves[p.move].line, p.s_offset
            t.lefty[k] = p.hand == "lefty"
            if p.kind == JOINT:
                t.q0[k], t.dq[k] = p.q0, p.dq
                continue
            t.phi0[k], t.phi_slope[k] = p.phi0, (p.phi1 - p.phi0) / p.length
            c = p.curve
            if p.kind == LINE:
                t.p0[k], t.e1[k] = c.start, c.direction
            elif p.kind == ARC:
                t.p0[k], t.e1[k], t.e2[k], t.radius[k] = c.center, c.e1, c.e2, c.radius
            else:
                t.splines[k] = c
        return t


@dataclass
class Chunk:
    """Rows of the stream: ``columns`` name -> array, the joint speeds (N, 4) and a mask of
    the rows of Cartesian moves (whose s, v, a, jerk are path quantities in mm)."""

    columns: dict[str, np.ndarray]
    joint_speed: np.ndarray
    cartesian: np.ndarray

    def __len__(self) -> int:
        return len(self.columns["t"])


class Sampler:
    """Samples a :class:`Trajectory` chunk by chunk; checks the joint speed and acceleration limits."""

    def __init__(self, traj: Trajectory, chunk: int = CHUNK, check_limits: bool = True) -> None:
        self.traj = traj
        self.chunk = chunk
        self.check_limits = check_limits
        self.tables = _Tables.of(traj)
        self.count = sample_count(traj.duration, traj.cycle) if traj.pieces else 1
        prof = traj.plan.profile
        self._derivs = [derivative_coefficients(prof.coeffs, k) for k in range(4)]

    def __iter__(self) -> Iterator[Chunk]:
        prev_j1 = float(self.traj.start[0])
        prev_rate = None
        for begin in range(0, self.count, self.chunk):
            t = sample_times(self.traj.duration, self.traj.cycle, begin, begin + self.chunk) \
                if self.traj.pieces else np.zeros(1)
            chunk = self.rows(t, prev_j1)
            if self.check_limits:
                self._check(chunk, prev_rate)
            prev_j1 = float(chunk.columns["j1"][-1])
            prev_rate = chunk.joint_speed[-1]
            yield chunk

    def rows(self, t: np.ndarray, j1_before: float) -> Chunk:
        traj, tab = self.traj, self.tables
        n = len(t)
        if not traj.pieces:
            q = np.tile(traj.start, (n, 1))
            pose = forward(traj.robot, q)
            cols = _columns(t, q, pose, np.zeros(n), np.zeros(n), np.zeros(n), np.zeros(n),
                            np.zeros(n, int), np.zeros(n, int))
            return Chunk(cols, np.zeros((n, 4)), np.zeros(n, bool))
        prof = traj.plan.profile
        piece = prof.piece(t)
        tau = t - prof.breaks[piece]
        s, v, a, jerk = (horner(d[piece], tau) for d in self._derivs)
        sec = prof.section[piece]
        kind = tab.kind[sec]
        q = np.empty((n, 4))
        rates = np.empty((n, 4))
        pose = np.empty((n, 4))

        jm = kind == JOINT
        if jm.any():
            i = sec[jm]
            u = s[jm, None]
            q[jm] = tab.q0[i] + tab.dq[i] * u
            rates[jm] = tab.dq[i] * v[jm, None]
            pose[jm] = forward(traj.robot, q[jm])
        cm = ~jm
        if cm.any():
            tangent = np.empty((n, 3))
            for code in (LINE, ARC):
                m = kind == code
                if not m.any():
                    continue
                i, sl = sec[m], s[m, None]
                if code == LINE:
                    pose[m, :3] = tab.p0[i] + tab.e1[i] * sl
                    tangent[m] = tab.e1[i]
                else:
                    th = sl / tab.radius[i, None]
                    c, si = np.cos(th), np.sin(th)
                    pose[m, :3] = tab.p0[i] + tab.radius[i, None] * (c * tab.e1[i] + si * tab.e2[i])
                    tangent[m] = -si * tab.e1[i] + c * tab.e2[i]
            for k in np.unique(sec[kind == SPLINE]):
                m = sec == k
                spline = tab.splines[int(k)]
                pose[m, :3] = spline.point(s[m])
                tangent[m] = spline.tangent(s[m])
            pose[cm, 3] = tab.phi0[sec[cm]] + tab.phi_slope[sec[cm]] * s[cm]
            for lefty, hand in ((True, "lefty"), (False, "righty")):
                m = cm & (tab.lefty[sec] == lefty)
                if m.any():
                    q[m], _ = inverse(traj.robot, pose[m], hand, tol=1e-6)
            pose_rate = np.column_stack([tangent[cm] * v[cm, None],
                                         tab.phi_slope[sec[cm]] * v[cm]])
            # j1 continuity: unwrap along the rows, anchored on the row before the chunk
            j1 = np.radians(np.concatenate([[j1_before], q[:, 0]]))
            j1 = np.degrees(np.unwrap(j1))[1:]
            q[cm, 3] += q[cm, 0] - j1[cm]
            q[:, 0] = j1
            rates[cm] = joint_rates(traj.robot, q[cm], pose_rate)
        s_move = np.where(jm, s, tab.s_offset[sec] + s)
        cols = _columns(t, q, pose, s_move, v, a, jerk, tab.move[sec], tab.line[sec])
        return Chunk(cols, rates, cm & (tab.kind[sec] != JOINT))

    def _check(self, chunk: Chunk, prev_rate) -> None:
        robot = self.traj.robot
        rate = chunk.joint_speed
        over = np.abs(rate) > np.asarray(robot.joint_speed) * (1 + 1e-9)
        if over.any():
            self._limit_error(chunk, over, np.abs(rate), robot.joint_speed, "speed", "/s")
        before = rate[:1] if prev_rate is None else prev_rate[None]
        dt = np.diff(chunk.columns["t"], prepend=chunk.columns["t"][0] - self.traj.cycle)
        acc = np.abs(np.diff(rate, axis=0, prepend=before)) / np.maximum(dt, 1e-12)[:, None]
        over = acc > np.asarray(robot.joint_accel) * (1 + 1e-6)
        if over.any():
            self._limit_error(chunk, over, acc, robot.joint_accel, "acceleration", "/s^2")

    def _limit_error(self, chunk, over, value, limit, what, suffix) -> None:
        row, j = np.argwhere(over)[0]
        cols = chunk.columns
        move = self.traj.program.moves[int(cols["segment"][row])]
        unit = JOINT_UNITS[j] + suffix
        where = ", ".join(f"{cols[c][row]:.3f}" for c in ("x", "y", "z"))
        raise ProgramError([Diagnostic(
            f"joint {JOINTS[j]} {what} {value[row, j]:.1f} {unit} exceeds its limit "
            f"{limit[j]:g} {unit} at t = {cols['t'][row]:.4f} s, ({where})", move.span,
            "lower the feed (V=, SPEED) or keep the path away from the stretched (r = "
            f"{self.traj.robot.reach[1]:g} mm) and folded (r = {self.traj.robot.reach[0]:g} mm) arm")],
            self.traj.program.path, self.traj.program.source)


def _columns(t, q, pose, s, v, a, jerk, segment, line) -> dict[str, np.ndarray]:
    return {"t": t, "j1": q[:, 0], "j2": q[:, 1], "j3": q[:, 2], "j4": q[:, 3],
            "x": pose[:, 0], "y": pose[:, 1], "z": pose[:, 2], "phi": pose[:, 3],
            "s": s, "v": v, "a": a, "jerk": jerk,
            "segment": segment.astype(np.int64), "line": line.astype(np.int64)}


def sample(traj: Trajectory, chunk: int = CHUNK, check_limits: bool = True) -> Iterator[Chunk]:
    """The stream of ``traj`` in chunks of at most ``chunk`` rows."""
    return iter(Sampler(traj, chunk, check_limits))


def sample_all(traj: Trajectory, check_limits: bool = True) -> dict[str, np.ndarray]:
    """The whole stream as columns (for tests and short programs)."""
    chunks = [c.columns for c in sample(traj, check_limits=check_limits)]
    return {k: np.concatenate([c[k] for c in chunks]) for k in COLUMNS}
