"""Metrics of a sampled stream, accumulated chunk by chunk (motion-model.md section 5)."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from scaractl.stream import Chunk


@dataclass
class StreamStats:
    """Peaks of a stream. Path quantities in mm, s; joint quantities per joint (j3 in mm).

    ``path_jerk_sampled``: max |a[k] - a[k-1]| / Ts, the paper's method.
    """

    cycle: float
    samples: int = 0
    duration: float = 0.0
    path_speed: float = 0.0
    path_accel: float = 0.0
    path_jerk: float = 0.0
    path_jerk_sampled: float = 0.0
    joint_speed: np.ndarray = field(default_factory=lambda: np.zeros(4))
    _last_a: float | None = None

    def add(self, chunk: Chunk) -> None:
        c = chunk.columns
        n = len(c["t"])
        if n == 0:
            return
        self.samples += n
        self.duration = float(c["t"][-1])
        cart = chunk.cartesian
        path_a = np.where(cart, c["a"], 0.0)       # joint moves have no path quantities
        if cart.any():
            self.path_speed = max(self.path_speed, float(np.max(np.abs(c["v"][cart]))))
            self.path_accel = max(self.path_accel, float(np.max(np.abs(path_a))))
            self.path_jerk = max(self.path_jerk, float(np.max(np.abs(c["jerk"][cart]))))
        a = path_a if self._last_a is None else np.concatenate([[self._last_a], path_a])
        if len(a) > 1:   # the paper's method divides by Ts, also for a last, shorter step
            self.path_jerk_sampled = max(self.path_jerk_sampled,
                                         float(np.max(np.abs(np.diff(a)))) / self.cycle)
        self._last_a = float(path_a[-1])
        self.joint_speed = np.maximum(self.joint_speed, np.max(np.abs(chunk.joint_speed), axis=0))
