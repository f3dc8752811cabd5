"""Input shaping: a motion convolved with a few impulses that cancel an arm's resonance.

A shaper is impulses ``A_i`` at times ``t_i`` (``A_i > 0``, ``sum A_i = 1``) chosen so that a
lightly damped mode of frequency f and damping ratio zeta, hit by all of them, is left still:
its responses to the impulses cancel. A rest-to-rest motion s(t) becomes

    s_shaped(t) = sum_i A_i s(t - t_i)

a convex combination of time-shifted copies of itself: its speed, acceleration and jerk are
convex combinations of the original's, so every limit the original holds at every instant
(the feed, ACCEL, DECEL, JERK, a joint's speed on a joint move) it still holds, and the motion
lasts the shaper's duration ``t_n`` longer. The shapers (Singhose; as 3D-printer firmware uses
them), with K = exp(-zeta pi / sqrt(1 - zeta^2)) and the damped period Td = 1 / (f sqrt(1 -
zeta^2)):

=====  ==========================================  =======================  ===========
name   amplitudes (before normalizing to sum 1)    times                    duration
=====  ==========================================  =======================  ===========
zv     1, K                                        0, Td/2                  Td / 2
zvd    1, 2K, K^2                                  0, Td/2, Td              Td
mzv    1 - 1/sqrt2, (sqrt2 - 1) K', (1 - 1/sqrt2)  0, 3Td/8, 3Td/4          3 Td / 4
       K'^2, K' = exp(-3/4 zeta pi / sqrt(1-z^2))
ei     (1 + V)/4, (1 - V)/2 K, (1 + V)/4 K^2       0, Td/2, Td              Td
=====  ==========================================  =======================  ===========

(ei: extra-insensitive, V = 5 % left at the design frequency in exchange for a wider band.)

Each rest-to-rest stretch of the plan (from a standstill to the next) is shaped whole, in one
of two ways. A stretch of MOVJ and JUMP moves joint by joint: every joint's profile
convolved, so that the mode is cancelled in every joint (a JUMP's arch is left a little, its
lift, traverse and descent overlapping more); the plan keeps the stretch as it was and holds
its end for the kernel's duration, and the sampler blends the rows (:meth:`Shaping.blend`).
A stretch with a Cartesian move along its path parameter: s(t) convolved, so the shaped
motion stays exactly on the path (a line stays the line); :meth:`Shaping.profile` is then the
shaped :class:`Profile` itself (piecewise quintic still: a sum of shifted quintics is one),
which the sampler evaluates as any other. :class:`Shaping` is the value object: the plan's
profile, the stretches shaped, their kernels and how.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from math import comb

import numpy as np

from scaractl.errors import Diagnostic, ScaraError
from scaractl.kinematics.shaper import SHAPERS, Shaper
from scaractl.motion.profiles.profile import Profile

#: What ``ei`` leaves of the vibration at its design frequency (Klipper's and Singhose's 5 %).
EI_TOLERANCE = 0.05
#: A break at which the path speed is below this share of the plan's peak speed is a rest.
REST_SPEED = 1e-9


@dataclass(frozen=True)
class Impulses:
    """A shaper's kernel: ``amplitudes`` (sum 1) at ``times`` [s] from 0, ascending."""

    amplitudes: np.ndarray
    times: np.ndarray
    label: str = ""

    @property
    def duration(self) -> float:
        """What the shaper adds to a move [s]."""
        return float(self.times[-1])

    def then(self, other: "Impulses") -> "Impulses":
        """The two shapers in series (their convolution): both modes cancelled."""
        a = np.multiply.outer(self.amplitudes, other.amplitudes).ravel()
        t = np.add.outer(self.times, other.times).ravel()
        order = np.argsort(t, kind="stable")
        return Impulses(a[order], t[order], "+".join(x for x in (self.label, other.label) if x))

    def residual(self, frequency_hz, damping: float = 0.0) -> np.ndarray:
        """The vibration left of a mode of ``frequency_hz`` [Hz] (an array too) and
        ``damping`` after all the impulses, over that of one unit impulse at the last one's
        time (1: no reduction, 0: cancelled): the shaper's sensitivity curve."""
        f = np.asarray(frequency_hz, dtype=float)[..., None]
        w = 2 * math.pi * f
        wd = w * math.sqrt(1 - damping ** 2)
        decay = np.exp(-damping * w * (self.times[-1] - self.times))
        c = np.sum(self.amplitudes * decay * np.cos(wd * self.times), axis=-1)
        s = np.sum(self.amplitudes * decay * np.sin(wd * self.times), axis=-1)
        return np.hypot(c, s)


def impulses(kind: str, frequency_hz: float, damping: float = 0.0) -> Impulses:
    """The :class:`Impulses` of shaper ``kind`` for a mode of ``frequency_hz`` [Hz] and damping
    ratio ``damping`` (the module's table)."""
    root = math.sqrt(1.0 - damping ** 2)
    td = 1.0 / (frequency_hz * root)
    k = math.exp(-damping * math.pi / root)
    if kind == "zv":
        a, t = [1.0, k], [0.0, td / 2]
    elif kind == "zvd":
        a, t = [1.0, 2 * k, k * k], [0.0, td / 2, td]
    elif kind == "mzv":
        k = math.exp(-0.75 * damping * math.pi / root)
        a1 = 1.0 - 1.0 / math.sqrt(2.0)
        a, t = [a1, (math.sqrt(2.0) - 1.0) * k, a1 * k * k], [0.0, 0.375 * td, 0.75 * td]
    elif kind == "ei":
        v = EI_TOLERANCE
        a, t = [0.25 * (1 + v), 0.5 * (1 - v) * k, 0.25 * (1 + v) * k * k], [0.0, td / 2, td]
    else:
        raise ValueError(f"unknown shaper {kind!r} (one of {', '.join(SHAPERS)})")
    a = np.array(a)
    label = f"{kind} {frequency_hz:.4g} Hz" + (f", damping {damping:.3g}" if damping else "")
    return Impulses(a / a.sum(), np.array(t), label)


@dataclass(frozen=True)
class Stretch:
    """A rest-to-rest part of a plan: its profile pieces ``first`` .. ``last`` (inclusive),
    shaped by ``kernel``; ``begin``, ``end``: its time in the unshaped plan [s]."""

    first: int
    last: int
    begin: float
    end: float
    kernel: Impulses
    joints: bool = False      # shaped joint by joint (MOVJ, JUMP), not along its path


def stretches(profile: Profile) -> list[tuple[int, int]]:
    """The rest-to-rest runs of moving pieces of ``profile``: (first, last) piece indices.
    A run ends where the path speed comes to rest at a break (an exact stop) or before a
    standing piece (a WAIT)."""
    c = profile.coeffs
    if len(c) == 0:
        return []
    T = np.diff(profile.breaks)
    standing = np.all(c[:, 1:] == 0.0, axis=1) & (T > 0)      # a WAIT, a stop's hold
    instant = T == 0                       # a piece of no duration: part of what it is in
    # the speed at each piece's end
    v_end = c[:, 1] + T * (2 * c[:, 2] + T * (3 * c[:, 3] + T * (4 * c[:, 4] + T * 5 * c[:, 5])))
    peak = max(float(np.max(np.abs(v_end))), float(np.max(np.abs(c[:, 1]))), 1e-300)
    at_rest = np.abs(v_end) <= REST_SPEED * peak
    out, start = [], None
    for k in range(len(c)):
        if standing[k]:
            if start is not None:
                out.append((start, k - 1))
                start = None
            continue
        if start is None:
            if instant[k]:
                continue
            start = k
        if at_rest[k]:
            out.append((start, k))
            start = None
    if start is not None:
        out.append((start, len(c) - 1))
    return out


def _shifted(c: np.ndarray, tau: np.ndarray) -> np.ndarray:
    """Coefficients (N, 6) of the polynomials ``c`` (N, 6) about new origins ``tau`` (N,)."""
    n = c.shape[1]
    out = np.zeros_like(c)
    powers = np.stack([tau ** p for p in range(n)], axis=1)
    for k in range(n):
        for m in range(k, n):
            out[:, k] += comb(m, k) * c[:, m] * powers[:, m - k]
    return out


def _derivative(c: np.ndarray) -> np.ndarray:
    """Coefficients (N, 6) of the time derivatives of the polynomials ``c`` (N, 6)."""
    out = np.zeros_like(c)
    out[:, :-1] = c[:, 1:] * np.arange(1, c.shape[1])
    return out


def _eval(c: np.ndarray, tau: np.ndarray) -> np.ndarray:
    out = c[:, -1].copy()
    for k in range(c.shape[1] - 2, -1, -1):
        out = out * tau + c[:, k]
    return out


@dataclass(frozen=True)
class Shaping:
    """A plan's profile with some of its rest-to-rest stretches shaped.

    ``source``: the unshaped profile; ``lengths``: each speed section's path length (its
    position units); ``shaped``: the stretches and their kernels, in time order.
    """

    source: Profile
    lengths: np.ndarray
    shaped: tuple[Stretch, ...]

    @property
    def extra(self) -> float:
        """The time shaping adds to the whole motion [s]."""
        return sum(s.kernel.duration for s in self.shaped)

    def intervals(self) -> np.ndarray:
        """(n, 2): each shaped stretch's start and end in the shaped plan [s]."""
        out, delay = [], 0.0
        for s in self.shaped:
            out.append((s.begin + delay, s.end + delay + s.kernel.duration))
            delay += s.kernel.duration
        return np.array(out, dtype=float).reshape(-1, 2)

    def column(self, t: np.ndarray, cycle: float) -> np.ndarray:
        """The stream's ``shaped`` column at row times ``t`` [s]: 1 on a shaped stretch's rows,
        from its start to the first row at or after its end (the row that holds it), int8."""
        t = np.asarray(t, dtype=float)
        out = np.zeros(len(t), np.int8)
        for a, b in self.intervals():
            out[(t >= a - 1e-12) & (t < b + cycle - 1e-12)] = 1
        return out

    def profile(self) -> Profile:
        """The shaped profile: every shaped stretch convolved with its kernel, everything
        after it later by the kernel's duration."""
        src = self.source
        breaks, coeffs, sections = [], [], []
        delay, k = 0.0, 0
        for s in self.shaped:
            if s.first > k:                              # unshaped pieces before the stretch
                breaks.append(src.breaks[k:s.first] + delay)
                coeffs.append(src.coeffs[k:s.first])
                sections.append(src.section[k:s.first])
            b, c, sec = self._held(s) if s.joints else self._convolved(s)
            breaks.append(b[:-1] + delay)
            coeffs.append(c)
            sections.append(sec)
            delay += s.kernel.duration
            k = s.last + 1
        breaks.append(src.breaks[k:] + delay)
        coeffs.append(src.coeffs[k:])
        sections.append(src.section[k:])
        return Profile(np.concatenate(breaks), np.concatenate(coeffs).reshape(-1, 6),
                       np.concatenate(sections).astype(src.section.dtype))

    def _held(self, s: Stretch):
        """A joint-shaped stretch's pieces: its own, then its end held for the kernel's
        duration (the sampler blends the joints over them: :meth:`blend`)."""
        src = self.source
        pb = src.breaks[s.first:s.last + 2]
        pc = src.coeffs[s.first:s.last + 1]
        end = _eval(pc[-1:], np.array([pb[-1] - pb[-2]]))[0]
        hold = np.zeros((1, 6))
        hold[0, 0] = end
        return (np.append(pb, pb[-1] + s.kernel.duration), np.vstack([pc, hold]),
                np.append(src.section[s.first:s.last + 1], src.section[s.last]))

    @property
    def joint_intervals(self) -> list[tuple[float, float, float, Impulses]]:
        """The joint-shaped stretches: (start, end of their own motion, end shaped, kernel) in
        the shaped plan's time [s]."""
        out, delay = [], 0.0
        for s in self.shaped:
            if s.joints:
                out.append((s.begin + delay, s.end + delay, s.end + delay + s.kernel.duration,
                            s.kernel))
            delay += s.kernel.duration
        return out

    def blend(self, chunk, t: np.ndarray, raw, robot, tool) -> None:
        """Rows ``chunk`` at times ``t`` with the joint-shaped stretches' rows replaced, in
        place, by the kernel's weighted sum of the unshaped rows ``raw(times)`` at t - t_i
        (each copy held at its stretch's start before it and at its end after it): joints
        and joint speeds the weighted sums (each joint's profile convolved), the pose their
        forward kinematics, v the shaped TCP's speed, s, a and jerk the copies' weighted
        means, segment, line and progress the leading copy's. ``tool``: the TCP's offset per
        row (4, N) or None."""
        from scaractl.kinematics.scara import forward
        from scaractl.motion.sampler import _tcp_speed

        cols = chunk.columns
        for start, own_end, end, kernel in self.joint_intervals:
            rows = np.flatnonzero((t >= start - 1e-12) & (t <= end + 1e-12))
            if rows.size == 0:
                continue
            tr = t[rows]
            q = np.zeros((len(tr), 4))
            rates = np.zeros((len(tr), 4))
            mean = {c: np.zeros(len(tr)) for c in ("s", "a", "jerk")}
            for a, ti in zip(kernel.amplitudes, kernel.times):
                copy = raw(np.clip(tr - ti, start, own_end))
                q += a * np.column_stack([copy.columns[c] for c in ("j1", "j2", "j3", "j4")])
                rates += a * np.column_stack(copy.rates)
                for c in mean:
                    mean[c] += a * copy.columns[c]
                if ti == 0.0:
                    lead = copy
            for k, c in enumerate(("j1", "j2", "j3", "j4")):
                cols[c][rows] = q[:, k]
                chunk.rates[k][rows] = rates[:, k]
            t_tool = None if tool is None else tool[:, rows].T
            pose = forward(robot, q, t_tool)
            for k, c in enumerate(("x", "y", "z", "phi")):
                cols[c][rows] = pose[:, k]
            cols["v"][rows] = _tcp_speed(robot, q, rates, np.zeros_like(q), t_tool)[0]
            for c, v in mean.items():
                cols[c][rows] = v
            for c in ("segment", "line", "progress"):
                cols[c][rows] = lead.columns[c]

    def _convolved(self, s: Stretch):
        """The stretch's shaped pieces: breaks (m+1,), coefficients (m, 6) section-local, and
        their sections, from the stretch's start in the unshaped time."""
        src = self.source
        pb = src.breaks[s.first:s.last + 2]
        pc = src.coeffs[s.first:s.last + 1].copy()
        psec = src.section[s.first:s.last + 1]
        # one path parameter along the stretch: each section's own (mm, or a joint move's
        # scaled joint units) times a scale that keeps its speed continuous at every junction,
        # so that the pose's derivative along it is continuous too
        first_sec, last_sec = int(psec[0]), int(psec[-1])
        scale = np.ones(last_sec - first_sec + 1)
        T = np.diff(pb)
        for k in range(1, len(pc)):
            if psec[k] != psec[k - 1]:
                v_left = _eval(_derivative(pc[k - 1:k]), T[k - 1:k])[0]
                v_right = pc[k, 1]
                ratio = v_left / v_right if v_right > 0 and v_left > 0 else 1.0
                scale[psec[k] - first_sec:] = scale[psec[k - 1] - first_sec] * ratio
        lengths = self.lengths[first_sec:last_sec + 1] * scale
        offsets = np.concatenate([[0.0], np.cumsum(lengths)])
        own = psec - first_sec
        pc = pc * scale[own][:, None]
        pc[:, 0] += offsets[own]
        start_s = _eval(pc[:1], np.zeros(1))[0]
        end_s = _eval(pc[-1:], np.array([pb[-1] - pb[-2]]))[0]
        A, tk = s.kernel.amplitudes, s.kernel.times
        grid = np.unique(np.add.outer(tk, pb).ravel())
        grid = grid[(grid >= pb[0]) & (grid <= pb[-1] + tk[-1])]
        lo, hi = grid[:-1], grid[1:]
        keep = hi > lo
        lo, hi = lo[keep], hi[keep]
        mid = 0.5 * (lo + hi)
        total = np.zeros((len(lo), 6))
        for a, ti in zip(A, tk):
            at = mid - ti
            piece = np.clip(np.searchsorted(pb, at, side="right") - 1, 0, len(pc) - 1)
            shifted = _shifted(pc[piece], lo - ti - pb[piece])
            before, after = at < pb[0], at > pb[-1]
            shifted[before] = 0.0
            shifted[before, 0] = start_s
            shifted[after] = 0.0
            shifted[after, 0] = end_s
            total += a * shifted
        # cut the pieces where the path crosses into the next section
        bounds = offsets[1:-1]
        T = hi - lo
        s0 = total[:, 0]
        s1 = _eval(total, T)
        # the boundaries strictly inside each piece's span of path (the path goes forward)
        first = np.searchsorted(bounds, s0, side="right")
        last = np.searchsorted(bounds, s1, side="left")
        out_b, out_c = [], []
        for p in range(len(lo)):
            out_b.append(lo[p])
            out_c.append(total[p])
            for j in range(first[p], last[p]):
                u = _crossing(total[p], bounds[j], float(T[p]))
                out_b.append(lo[p] + u)
                out_c.append(_shifted(total[p:p + 1], np.array([u]))[0])
        out_b.append(hi[-1])
        out_b = np.array(out_b)
        out_c = np.array(out_c).reshape(-1, 6)
        dur = np.diff(out_b)
        mid_s = _eval(out_c, dur / 2)
        sec = np.clip(np.searchsorted(offsets, mid_s, side="right") - 1, 0, len(lengths) - 1)
        sec = np.maximum.accumulate(sec)                # the path goes forward
        out_c[:, 0] -= offsets[sec]
        out_c /= scale[sec][:, None]                    # back to each section's own units
        # a section the shaped path passes in no time (none of length 0 in a stretch, in
        # practice) still gets its place: a piece of no duration at its start
        missing = sorted(set(range(len(lengths))) - set(sec.tolist()))
        if missing:
            out_b, out_c, sec = _with_instants(out_b, out_c, sec, missing, offsets, scale)
        return out_b, out_c, (sec + first_sec).astype(np.int64)


def _crossing(c: np.ndarray, level: float, T: float) -> float:
    """The local time in [0, T] where the rising polynomial ``c`` reaches ``level``."""
    lo, hi = 0.0, T
    for _ in range(80):
        m = 0.5 * (lo + hi)
        if _eval(c[None], np.array([m]))[0] < level:
            lo = m
        else:
            hi = m
    return 0.5 * (lo + hi)


def _with_instants(b, c, sec, missing, offsets, scale):
    """Pieces of no duration for the sections in ``missing`` (at their start)."""
    b, c, sec = list(b), list(c), list(sec)
    for m in missing:
        k = next((i for i, x in enumerate(sec) if x > m), len(sec) - 1)
        piece = np.array(c[k]) * scale[sec[k]]
        piece[0] += offsets[sec[k]] - offsets[m]
        piece /= scale[m]
        b.insert(k, b[k])
        c.insert(k, piece)
        sec.insert(k, m)
    return np.array(b), np.array(c), np.array(sec)


def shape(profile: Profile, lengths, kernels: dict[int, Impulses],
          joints: frozenset = frozenset()) -> Shaping:
    """The :class:`Shaping` of ``profile`` whose rest-to-rest stretches (:func:`stretches`,
    counted from 0) in ``kernels`` are shaped by their kernels; ``lengths``: the sections'
    path lengths; ``joints``: the stretches shaped joint by joint (the rest along the path)."""
    runs = stretches(profile)
    shaped = tuple(Stretch(a, b, float(profile.breaks[a]), float(profile.breaks[b + 1]),
                           kernels[i], i in joints)
                   for i, (a, b) in enumerate(runs) if i in kernels)
    return Shaping(profile, np.asarray(lengths, dtype=float), shaped)


# -- the planner's hook: which stretches are shaped, for which mode --------------------------

#: The moves whose stretches are shaped joint by joint.
JOINT_MOTIONS = ("MOVJ", "JUMP")


class ShapingError(ScaraError):
    """A shaper cannot be tuned (no frequency and no dynamics model to find one)."""


def shaped_plan(traj, shaper: Shaper | None = None, modes=None, scale: float = 1.0):
    """``traj`` (a :class:`~scaractl.motion.pieces.Trajectory`) with every rest-to-rest stretch
    whose last move has a shaper (``Move.shaper``: SHAPER, or the robot file's [shaping])
    shaped, and a note per shaped stretch with the time it adds; ``traj`` itself when no
    move has one (the same plan, bit for bit). ``shaper``: this one on every stretch instead
    (``simulate``'s ``trapezoid+zvd``); ``modes``: joints (deg, mm) -> (frequency [Hz],
    damping ratio) of the ringing mode that tunes a shaper without a frequency (default: the
    robot's ``mode_finder``); ``scale``: the tuned frequency times this (a shaper tuned off the
    mode, ``simulate``'s ``+zvd@r``)."""
    from scaractl.motion.pieces import in_context

    moves = traj.program.moves
    if shaper is None and not any(m.shaper is not None for m in moves):
        return traj
    prof = traj.plan.profile
    runs = stretches(prof)
    kernels, notes = {}, []
    # joint moves and JUMPs: each joint's profile convolved (the exact cancellation of the
    # mode in every joint); Cartesian paths: their path parameter (the path kept exactly)
    joints = frozenset(i for i, (a, b) in enumerate(runs) if all(
        moves[traj.pieces[int(k)].move].kind in JOINT_MOTIONS for k in prof.section[a:b + 1]))
    sampler = _sampler(traj)               # the pieces packed once, for every trial below
    for i, (a, b) in enumerate(runs):
        move = moves[traj.pieces[int(prof.section[b])].move]
        chosen = shaper or move.shaper
        if chosen is None:
            continue
        kernel = _kernel(chosen, move, sampler, float(prof.breaks[b + 1]), modes, scale)
        refused = _exceeds(sampler, i, kernel, joints)
        if refused:
            message = f"not shaped ({kernel.label}): the shaped motion would {refused}"
        else:
            kernels[i] = kernel
            message = (f"shaped ({kernel.label}): the motion to here lasts "
                       f"{kernel.duration * 1e3:.1f} ms longer")
        notes.append(Diagnostic(in_context(move, message), move.span, severity="note",
                                code="shaped"))
    if not kernels:
        return traj
    shaping = shape(prof, [s.length for s in traj.plan.sections], kernels, joints)
    plan = replace(traj.plan, profile=shaping.profile())
    return replace(traj, plan=plan, notes=traj.notes + tuple(notes), shaping=shaping)


def _sampler(traj):
    """A sampler of ``traj`` with no outputs (what the trials below need of it)."""
    from scaractl.motion.outputs import OutputTimeline
    from scaractl.motion.sampler import Sampler

    return Sampler(traj, check_limits=True, max_rows=None, outputs=OutputTimeline(()))


def _exceeds(base, index: int, kernel: Impulses, joints=frozenset()) -> str:
    """What limit the ``index``-th stretch of ``traj`` would exceed shaped by ``kernel`` (its
    rows' joint positions, speeds and accelerations, as the stream checks them): '' if none.
    A convex combination keeps the profile's own limits; where the path bends (a JUMP's
    arch, a corner path) the shaped speed meets the bend's cap with copies that were faster,
    and its joints may accelerate beyond theirs: that stretch is left unshaped."""
    from scaractl.errors import ProgramError
    from scaractl.motion.sampler import Sampler

    traj = base.traj
    prof = traj.plan.profile
    one = shape(prof, [s.length for s in traj.plan.sections], {index: kernel}, joints)
    trial = replace(traj, plan=replace(traj.plan, profile=one.profile()), shaping=one)
    (a, b), = one.intervals()
    t = np.arange(math.floor(a / traj.cycle), math.ceil(b / traj.cycle) + 1) * traj.cycle
    sampler = Sampler(trial, max_rows=None, tables=base.tables, outputs=base.outputs)
    try:
        chunk = sampler.rows(np.clip(t, 0.0, trial.duration))
        sampler._positions(chunk)
        sampler._check(chunk, None)
    except ProgramError as error:
        text = error.diagnostics[0].message if getattr(error, "diagnostics", None) else str(error)
        return "exceed a limit: " + text.split("error: ")[-1].split(" at t =")[0]
    return ""


def _kernel(shaper: Shaper, move, sampler, t_end: float, modes, scale: float) -> Impulses:
    """The impulses of ``shaper`` for ``move``'s stretch, which ends at ``t_end`` (unshaped;
    ``sampler``: of the unshaped plan)."""
    if shaper.frequency_hz is not None:
        return impulses(shaper.kind, shaper.frequency_hz * scale, shaper.damping or 0.0)
    cols = sampler.rows(np.array([t_end])).columns
    joints = tuple(float(cols[c][0]) for c in ("j1", "j2", "j3", "j4"))
    robot = sampler.traj.robot
    if modes is None and robot.mode_finder is None:
        raise ShapingError(
            f"{move.kind} at line {move.line}: SHAPER {shaper.kind} has no frequency, and the "
            "arm's modes are not known here: they come from the robot file's [dynamics] model "
            "(the command line reads it, with MuJoCo; in Python, "
            "scaractl.physics.shaping.with_modes(robot)); or give one (SHAPER zvd 12.5)")
    try:
        frequency, damping = (modes(joints) if modes is not None
                              else robot.mode_finder(robot, joints))
    except ScaraError as error:
        raise ShapingError(f"{move.kind} at line {move.line}: a SHAPER without a frequency "
                           f"takes the arm's mode from its dynamics model: {error}; or give "
                           "the frequency (SHAPER zvd 12.5)") from None
    return impulses(shaper.kind, frequency * scale,
                    damping if shaper.damping is None else shaper.damping)
