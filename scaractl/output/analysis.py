"""Metrics of a sampled stream, accumulated chunk by chunk (motion-model.md section 5)."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from scaractl.motion.sampler import Chunk

_TCP = ("x", "y", "z")
_JOINTS = ("j1", "j2", "j3", "j4")


def sampled_jerk(t: np.ndarray, values: np.ndarray) -> np.ndarray:
    """Jerk of sampled positions ``values`` (N, k) at times ``t`` (N,): rows N - 3.

    Six times the third divided difference: on a uniform grid exactly the paper's third
    difference over Ts^3, and still right for the last, shorter step of a stream.
    """
    d = values
    for order in (1, 2, 3):
        d = np.diff(d, axis=0) / (t[order:] - t[:-order])[:, None]
    return 6.0 * d


@dataclass
class StreamStats:
    """Peaks of a stream. Path quantities in mm and s; joint quantities per joint
    (j1, j2, j4 in deg, j3 in mm).

    The path quantities are the TCP's along its path on every row, joint moves (MOVJ, JUMP)
    included (the stream's v, a, jerk columns): ``path_speed`` max |v| [mm/s], ``path_accel``
    max |a| [mm/s^2]; ``path_jerk``: max |jerk| at the samples [mm/s^3], analytic (on
    Cartesian moves the plan's S''', whose bound over the whole plan is
    :meth:`Profile.jerk_bound`); ``path_jerk_sampled``: max |a[k] - a[k-1]| / Ts, the
    paper's method; ``tcp_jerk``: norm of the third difference of the sampled x, y, z over
    Ts^3; ``joint_jerk``: the same per joint coordinate. ``move_speed``: max |v| of each
    move (by the ``segment`` column) [mm/s].
    """

    cycle: float
    samples: int = 0
    duration: float = 0.0
    path_speed: float = 0.0
    path_accel: float = 0.0
    path_jerk: float = 0.0
    path_jerk_sampled: float = 0.0
    tcp_jerk: float = 0.0
    joint_speed: np.ndarray = field(default_factory=lambda: np.zeros(4))
    joint_jerk: np.ndarray = field(default_factory=lambda: np.zeros(4))
    move_speed: np.ndarray = field(default_factory=lambda: np.zeros(0))
    _last_a: float | None = None
    _tail: np.ndarray | None = None        # the last 3 rows of (t, x, y, z, j1..j4)

    def add(self, chunk: Chunk) -> None:
        c = chunk.columns
        n = len(c["t"])
        if n == 0:
            return
        self.samples += n
        self.duration = float(c["t"][-1])
        v, a = np.abs(c["v"]), c["a"]
        self.path_speed = max(self.path_speed, float(np.max(v)))
        self.path_accel = max(self.path_accel, float(np.max(np.abs(a))))
        self.path_jerk = max(self.path_jerk, float(np.max(np.abs(c["jerk"]))))
        self._last_a, a = float(a[-1]), (a if self._last_a is None
                                          else np.concatenate([[self._last_a], a]))
        if len(a) > 1:   # the paper's method divides by Ts, also for a last, shorter step
            self.path_jerk_sampled = max(self.path_jerk_sampled,
                                         float(np.max(np.abs(np.diff(a)))) / self.cycle)
        self._move_peaks(c["segment"], v)
        self.joint_speed = np.maximum(self.joint_speed, np.max(np.abs(chunk.joint_speed), axis=0))

        rows = np.column_stack([c[k] for k in ("t", *_TCP, *_JOINTS)])
        if self._tail is not None:
            rows = np.concatenate([self._tail, rows])
        if len(rows) > 3:
            jerk = sampled_jerk(rows[:, 0], rows[:, 1:])
            self.tcp_jerk = max(self.tcp_jerk, float(np.max(np.linalg.norm(jerk[:, :3], axis=1))))
            self.joint_jerk = np.maximum(self.joint_jerk, np.max(np.abs(jerk[:, 3:]), axis=0))
        self._tail = rows[-3:]

    def _move_peaks(self, segment: np.ndarray, v: np.ndarray) -> None:
        """``move_speed`` over these rows (in the moves' order: a run of rows per move)."""
        seg = segment.astype(np.int64)
        starts = np.flatnonzero(np.diff(seg, prepend=-1))
        moves = seg[starts]
        if moves.max() >= len(self.move_speed):
            grown = np.zeros(max(int(moves.max()) + 1, 2 * len(self.move_speed)))
            grown[:len(self.move_speed)] = self.move_speed
            self.move_speed = grown
        np.maximum.at(self.move_speed, moves, np.maximum.reduceat(v, starts))
