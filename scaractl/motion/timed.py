"""Timed joint motions: rest-to-rest joint profiles overlapped in time (JUMP's arch).

A :class:`TimedMotion` is the joints ``q0`` plus a sum of :class:`JointStroke` s, each a
displacement ``dq`` (4,) driven by its own rest-to-rest progress profile u(t - start) in
0..1 (the planning laws' profile of a MOVJ: trapezoid, the paper's quintic, the S-curve).
Strokes on different joints overlap freely: each joint stays within its own limits. This is
how a controller runs a JUMP (:func:`jump`): the lift (j3), the traverse (j1, j2, j4) and the
descent (j3) as separate axis motions, the traverse starting once the lift has passed its
depart height and ending before the descent passes its approach height.

Everything is in motion time [s]; evaluation is vectorized over times.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from scaractl.motion.profiles.plan import plan_motion
from scaractl.motion.profiles.profile import derivative_coefficients, horner
from scaractl.motion.profiles.section import Limits, SpeedSection

#: Bisections of a time where a stroke passes a height (2^-48 of its duration).
BISECTIONS = 48
#: Peaks tried between the lowest allowed and LIMZ when a short traverse would wait at the top.
PEAK_TRIALS = 9


@dataclass(frozen=True, eq=False)
class JointStroke:
    """The joints' displacement ``dq`` (4,) [deg, deg, mm, deg] from time ``start`` [s] on,
    along the progress profile u: ``breaks`` (m+1,) local times [s] from 0, ``coeffs`` (m, 6)
    of u in each piece's local time (ascending powers); u = 0 before, 1 after."""

    start: float
    dq: np.ndarray
    breaks: np.ndarray
    coeffs: np.ndarray
    final: float = 1.0        # u at the end and after (a joint's displacement: its own)

    @property
    def duration(self) -> float:
        return float(self.breaks[-1])

    @property
    def end(self) -> float:
        return self.start + self.duration

    def progress(self, t: np.ndarray, orders: int = 4) -> list[np.ndarray]:
        """u and its first ``orders - 1`` time derivatives at motion times ``t`` (N,)."""
        tau = np.asarray(t, dtype=float) - self.start
        if not len(self.coeffs):
            return [np.where(tau >= 0, self.final, 0.0)] + [np.zeros_like(tau)] * (orders - 1)
        k = np.clip(np.searchsorted(self.breaks, tau, side="right") - 1, 0, len(self.coeffs) - 1)
        before, after = tau < 0.0, tau > self.duration
        # at rest from the end on, and on a row that rounding (of the plan's time) puts just
        # before it: there the polynomial may differ from the displacement by ruckig's landing
        done = tau >= self.duration - 1e-12 * max(1.0, self.duration)
        local = np.clip(tau, 0.0, self.duration) - self.breaks[k]
        c = self.coeffs[k]
        out = []
        for order in range(orders):
            d = derivative_coefficients(c, order)
            value = d[:, -1].copy()
            for i in range(d.shape[1] - 2, -1, -1):
                value *= local
                value += d[:, i]
            if order == 0:      # (the end exactly: the stroke's whole displacement)
                value = np.where(before, 0.0, np.where(done, self.final, value))
            else:
                value = np.where(before | after, 0.0, value)
            out.append(value)
        return out

    def time_at(self, u: float) -> float:
        """The first local time [s] at which the progress reaches ``u`` (0..1; u rises
        monotonically): the piece where it does, then bisection on its polynomial."""
        if u <= 0.0:
            return 0.0
        if u >= 1.0:
            return self.duration
        lengths = np.diff(self.breaks)
        ends = horner(self.coeffs, lengths)                 # u at the end of each piece
        k = min(int(np.searchsorted(ends, u, side="left")), len(ends) - 1)
        c = self.coeffs[k].tolist()
        lo, hi = 0.0, float(lengths[k])
        for _ in range(BISECTIONS):
            mid = 0.5 * (lo + hi)
            value = c[5]
            for coefficient in c[4::-1]:
                value = value * mid + coefficient
            if value >= u:
                hi = mid
            else:
                lo = mid
        return float(self.breaks[k]) + hi

    def last_time_below(self, u: float) -> float:
        """The last local time [s] at which the progress is still at most ``u``."""
        if u >= 1.0:
            return self.duration
        if u <= 0.0:
            return 0.0
        return max(self.time_at(u) - self.duration * 2.0 ** -BISECTIONS, 0.0)

    def at(self, start: float) -> "JointStroke":
        """The same stroke starting at ``start`` [s]."""
        return JointStroke(start, self.dq, self.breaks, self.coeffs, self.final)


@dataclass(frozen=True, eq=False)
class TimedMotion:
    """Joints ``q0`` plus the ``strokes`` overlapped in time; ``duration`` [s] to the end of
    the last one. ``top``: the j3 at the arch's peak [mm] (a JUMP's; NaN otherwise), and
    ``traverse``: when the traverse starts and ends [s] (a JUMP's)."""

    q0: np.ndarray
    strokes: tuple[JointStroke, ...]
    duration: float
    top: float = math.nan
    traverse: tuple[float, float] = (0.0, 0.0)

    @property
    def q1(self) -> np.ndarray:
        """The joints at the end."""
        q = self.q0.copy()
        for s in self.strokes:
            q = q + s.dq
        return q

    def joints(self, t: np.ndarray, orders: int = 4) -> list[np.ndarray]:
        """The joints (4, N) and their first ``orders - 1`` time derivatives at times ``t``."""
        t = np.asarray(t, dtype=float)
        out = [np.repeat(self.q0[:, None], len(t), axis=1)] + [
            np.zeros((4, len(t))) for _ in range(orders - 1)]
        for s in self.strokes:
            u = s.progress(t, orders)
            moving = np.flatnonzero(s.dq != 0.0)
            for order in range(orders):
                for j in moving.tolist():
                    out[order][j] += s.dq[j] * u[order]
        return out


def stroke(robot, dq: np.ndarray, speed_share: float, profile: str,
           start: float = 0.0) -> JointStroke:
    """The rest-to-rest stroke of the joints by ``dq`` (4,) as a MOVJ moves them: a line in
    scaled joint space (each joint over its speed limit) whose slowest joint sets the speed
    (times ``speed_share``, JSPEED), acceleration and jerk, planned by the ``profile``'s
    law. Its duration is the time-optimal synchronized one (the S-curve: ruckig's)."""
    dq = np.asarray(dq, dtype=float)
    scaled = dq / robot.joint_scale
    length = float(np.linalg.norm(scaled))
    if length <= 1e-12:
        return JointStroke(start, dq, np.zeros(1), np.zeros((0, 6)))
    v = a = j = math.inf
    for d, speed, accel, jerk in zip(dq.tolist(), robot.joint_speed, robot.joint_accel,
                                     robot.joint_jerk):
        rate = abs(d) / length
        if rate > 1e-12:
            v, a, j = min(v, speed / rate), min(a, accel / rate), min(j, jerk / rate)
    section = SpeedSection(length, speed_share * v, Limits(a, a, j, robot.k1, robot.k2,
                                                           robot.zone_jerk), profile, speed_cap=v)
    prof = plan_motion([section]).profile
    return JointStroke(start, dq, prof.breaks, prof.coeffs / length)


def jump(robot, q0: np.ndarray, q1: np.ndarray, top: float, depart: float, approach: float,
         speed_share: float, profile: str) -> TimedMotion:
    """A JUMP from joints ``q0`` to ``q1`` as a controller runs it: j3 rises towards ``top``
    (the j3 of LIMZ) and comes down to ``q1``'s, the traverse (j1, j2, j4 together, as a
    MOVJ) starts when j3 has passed ``depart`` and ends before j3 comes down past
    ``approach`` (j3 values [mm]). j3 comes down as soon as the traverse allows; when even a
    full lift would have to wait at the top for a short traverse, the peak is lowered
    (never below ``depart`` nor ``approach``) as far as that saves time. Each stroke is
    rest-to-rest under the profile's law, so every joint keeps its speed, acceleration and
    jerk limits. Never longer than lift, traverse and descent one after the other."""
    q0, q1 = np.asarray(q0, dtype=float), np.asarray(q1, dtype=float)
    z0, z1 = float(q0[2]), float(q1[2])
    across = q1 - q0
    across[2] = 0.0
    traverse = stroke(robot, across, speed_share, profile)
    low = min(max(depart, approach, z0, z1), top)

    def at_peak(h: float):
        lift = stroke(robot, _j3(h - z0), speed_share, profile)
        descent = stroke(robot, _j3(z1 - h), speed_share, profile)
        t_start = lift.time_at((depart - z0) / (h - z0)) if h - z0 > 1e-12 else 0.0
        t_end = t_start + traverse.duration
        # the descent's time before it passes the approach height
        before = (descent.last_time_below((h - approach) / (h - z1)) if h - z1 > 1e-12
                  else descent.duration)
        t_down = max(lift.duration, t_end - before)
        return t_down + descent.duration, (lift, descent, t_start, t_end, t_down)

    best_h = top
    best, parts = at_peak(top)
    lift, descent, t_start, t_end, t_down = parts
    waits = t_down <= lift.duration + 1e-12 and traverse.duration > 0
    if waits and top - low > 1e-6:      # the traverse is short: a lower peak may be sooner
        for h in np.linspace(low, top, PEAK_TRIALS)[:-1].tolist():
            total, candidate = at_peak(h)
            if total < best - 1e-12:
                best, best_h, parts = total, h, candidate
    lift, descent, t_start, t_end, t_down = parts
    strokes = (lift, traverse.at(t_start), descent.at(t_down))
    return TimedMotion(q0, tuple(s for s in strokes if len(s.coeffs)), best, best_h,
                       (t_start, t_end))


def _j3(d: float) -> np.ndarray:
    return np.array([0.0, 0.0, d, 0.0])


# -- joint moves blended in time (ZONE between MOVJs) -------------------------------------------

#: Nodes on which the TCP's distance to a move's target is first looked at (then bisection).
ZONE_NODES = 257
#: Nodes on which a transition's joints are checked against their position limits.
CHECK_NODES = 513
#: How far ruckig may land from the target before the transition is refused [deg | mm].
LANDING = 1e-6


def transition(robot, q: np.ndarray, v: np.ndarray, a: np.ndarray, target: np.ndarray,
               speed_share: float, jerk: bool) -> TimedMotion | None:
    """The time-optimal motion from joints ``q`` moving at ``v`` with acceleration ``a`` (4,
    each, per second) to rest at ``target``: ruckig's, time-synchronized, every joint within
    its speed (times ``speed_share``), acceleration and (``jerk``) jerk limits, as one stroke
    per joint; None if ruckig finds none, or it would leave the joints' position limits."""
    import ruckig

    q, v, a, target = (np.asarray(x, dtype=float) for x in (q, v, a, target))
    inp = ruckig.InputParameter(4)
    inp.current_position = [0.0] * 4
    inp.current_velocity = v.tolist()
    inp.current_acceleration = a.tolist() if jerk else [0.0] * 4
    inp.target_position = (target - q).tolist()
    inp.max_velocity = [speed_share * s for s in robot.joint_speed]
    inp.max_acceleration = list(robot.joint_accel)
    inp.max_jerk = list(robot.joint_jerk) if jerk else [math.inf] * 4
    trajectory = ruckig.Trajectory(4)
    try:
        result = ruckig.Ruckig(4).calculate(inp, trajectory)
    except (RuntimeError, ruckig.RuckigError):
        return None
    if result not in (ruckig.Result.Working, ruckig.Result.Finished):
        return None
    strokes = []
    for j in range(4):
        prof = trajectory.profiles[0][j]
        phases = list(zip(prof.brake.t, prof.brake.j, prof.brake.a, prof.brake.v, prof.brake.p))
        phases = [ph for ph in phases if ph[0] > 0] + list(zip(prof.t, prof.j, prof.a, prof.v,
                                                               prof.p))
        T = np.array([ph[0] for ph in phases])
        coeffs = np.array([(p, vel, acc / 2.0, jk / 6.0, 0.0, 0.0)
                           for _, jk, acc, vel, p in phases]).reshape(-1, 6)
        end = coeffs[-1, :4] @ T[-1] ** np.arange(4) if len(T) else 0.0
        if abs(end - (target[j] - q[j])) > LANDING:
            return None
        unit = np.zeros(4)
        unit[j] = 1.0
        strokes.append(JointStroke(0.0, unit, np.concatenate([[0.0], np.cumsum(T)]), coeffs,
                                   float(target[j] - q[j])))
    motion = TimedMotion(q, tuple(strokes), max(s.duration for s in strokes))
    grid = np.linspace(0.0, motion.duration, CHECK_NODES)
    path = motion.joints(grid, 1)[0]
    if ((path < np.asarray(robot.lower)[:, None] - 1e-9).any()
            or (path > np.asarray(robot.upper)[:, None] + 1e-9).any()):
        return None
    return motion


def zone_entry(robot, motion: TimedMotion, target_xyz: np.ndarray, zone: float, tool,
               earliest: float) -> float:
    """The earliest time [s], not before ``earliest``, from which the TCP of ``motion`` stays
    within ``zone`` [mm] of ``target_xyz`` to the motion's end (its duration if only there)."""
    from scaractl.kinematics.scara import forward

    end = motion.duration
    grid = np.linspace(earliest, end, ZONE_NODES)

    def outside(t):
        q = motion.joints(np.atleast_1d(t), 1)[0].T
        return np.linalg.norm(forward(robot, q, tool)[:, :3] - target_xyz, axis=1) > zone

    out = np.flatnonzero(outside(grid))
    if not out.size:
        return earliest
    k = int(out[-1])
    if k == len(grid) - 1:
        return end
    lo, hi = float(grid[k]), float(grid[k + 1])
    for _ in range(BISECTIONS):
        mid = 0.5 * (lo + hi)
        if outside(mid)[0]:
            lo = mid
        else:
            hi = mid
    return hi
