"""Sampling a trajectory into the joint stream: one row per cycle, in bounded chunks.

Rows are at t = k * Ts; the last is the first row at or after the end of motion, which holds
the end pose. Every quantity is computed vectorized over a chunk of rows; memory stays
bounded whatever the length.
Joint positions, speeds and accelerations are checked against the robot's limits as rows
are made, on every row.
"""

from __future__ import annotations

import functools
import math
from collections import deque
from collections.abc import Iterator
from concurrent.futures import ThreadPoolExecutor
from itertools import islice
from dataclasses import dataclass, field

import numpy as np

from scaractl.errors import Diagnostic, ProgramError
from scaractl.geometry import PolyCurve
from scaractl.kinematics.robot import JOINT_UNITS, JOINTS
from scaractl.kinematics.scara import (HAND_SIGN, forward, has_tool, planar_forward,
                                       planar_inverse, planar_rates, tool_offset, with_tool)
from scaractl.motion.budget import MAX_ROWS
from scaractl.motion.outputs import output_timeline
from scaractl.motion.kinds import (ARC, JOINT, JOINT_CORNER, LINE, SPLINE, TIMED, in_context,
                                   leaves_reach)

#: Kinds of piece whose s, v, a, jerk are the tool's path quantities [mm, mm/s, ...].
CARTESIAN = (LINE, ARC, SPLINE)

#: Columns of the stream, in the contract's order, with their units.
#: s, v, a, jerk are the TCP's arc length along the active move [mm] and its derivatives on
#: every row, joint moves included; ``progress`` is the share of the active move done (0..1).
COLUMNS = ("t", "j1", "j2", "j3", "j4", "x", "y", "z", "phi", "s", "v", "a", "jerk", "segment",
           "line", "progress")
UNITS = {"t": "s", "j1": "deg", "j2": "deg", "j3": "mm", "j4": "deg", "x": "mm", "y": "mm",
         "z": "mm", "phi": "deg", "s": "mm", "v": "mm/s", "a": "mm/s^2", "jerk": "mm/s^3",
         "segment": "", "line": "", "progress": "1"}
#: Nodes of a MOVJ's and of a joint corner path's TCP speed table (:class:`_TcpArc`).
TCP_NODES = 33
TCP_CORNER_NODES = 513
#: Spacing of the nodes of a timed joint motion's TCP speed table (a JUMP) [s].
TCP_TIMED_STEP = 0.0005
CHUNK = 1 << 16
#: Joint values this close beyond a position limit are rounding: they are written as the limit
#: [deg | mm]; anything further is an error.
LIMIT_ROUNDING = 1e-9
#: The smallest chunk a long stream is cut into (smaller ones cost more per row).
MIN_CHUNK = 1 << 14
#: Threads that compute chunks at once.
WORKERS = 2


def sample_times(duration: float, cycle: float, start: int = 0, stop: int | None = None) -> np.ndarray:
    """Rows ``start..stop`` of the sample times: k * Ts, up to the first row at or after the
    end of motion (drives take a fixed period; the end pose is held on that row)."""
    n = sample_count(duration, cycle)
    stop = n if stop is None else min(stop, n)
    return np.arange(start, stop, dtype=float) * cycle


def sample_count(duration: float, cycle: float) -> int:
    """How many rows a motion of ``duration`` [s] has at ``cycle`` [s]: k * Ts for
    k = 0 .. ceil(duration / Ts) (an end within rounding of a row ends on that row)."""
    return math.ceil(duration / cycle - 1e-9 * max(1.0, duration / cycle)) + 1


@dataclass
class _Tables:
    """The pieces packed into arrays, one row per coordinate and one column per piece, so
    that a gather by section index gives contiguous rows (``p0[:, sec]`` is (3, N))."""

    kind: np.ndarray
    move: np.ndarray
    line: np.ndarray
    s_offset: np.ndarray
    phi: np.ndarray           # (6, n): tool yaw in s, ascending [deg, deg/mm, ...]
    hand: np.ndarray          # +1 lefty, -1 righty
    p0: np.ndarray            # (3, n): line start | arc centre
    e1: np.ndarray            # (3, n): line direction | arc start direction
    e2: np.ndarray            # (3, n): arc's second axis
    radius: np.ndarray
    q0: np.ndarray            # (4, n): joint moves
    dq: np.ndarray            # (4, n)
    yaw_poly: np.ndarray      # (n,): the piece's yaw is the polynomial ``phi`` (corner paths)
    progress: np.ndarray = None   # (n,): 1 / the length of the piece's move (its path units)
    cartesian: np.ndarray = None  # (n,): a line, arc or spline (the TCP's path)
    tcp: "_TcpArc" = None         # joint pieces' TCP arc length and speed
    tool: np.ndarray = None       # (4, n): the TCP's offset from the flange (TOOL) [mm, deg]
    tooled: bool = False          # some piece's is not zero
    splines: dict = field(default_factory=dict)   # piece -> its spline (SPLINE moves)
    # corner paths: the batches of their curves, and each piece's batch (-1: none) and curve
    batches: list = field(default_factory=list)
    batch: np.ndarray = None
    curve: np.ndarray = None
    curved_yaw: bool = False  # some piece's is
    timed: dict = field(default_factory=dict)     # piece -> (its TimedMotion, its window's start)

    @classmethod
    def of(cls, traj: Trajectory) -> "_Tables":
        n = len(traj.pieces)
        t = cls(np.zeros(n, np.int8), np.zeros(n, np.int64), np.zeros(n, np.int64), np.zeros(n),
                np.zeros((6, n)), np.ones(n), np.zeros((3, n)), np.zeros((3, n)),
                np.zeros((3, n)), np.ones(n), np.zeros((4, n)), np.zeros((4, n)), np.zeros(n, bool))
        moves = traj.program.moves
        t.batch, t.curve = np.full(n, -1), np.zeros(n, np.int64)
        for k, p in enumerate(traj.pieces):
            if isinstance(p.curve, PolyCurve):
                if not t.batches or t.batches[-1] is not p.curve.batch:
                    t.batches.append(p.curve.batch)
                t.batch[k], t.curve[k] = len(t.batches) - 1, p.curve.k
            t.kind[k], t.move[k], t.line[k], t.s_offset[k] = p.kind, p.move, moves[p.move].line, p.s_offset
            t.hand[k] = HAND_SIGN[p.hand]
            if not p.cartesian:
                if p.kind == TIMED:                    # a JUMP: its motion in time
                    t.timed[k] = p.timed, p.window[0]
                elif p.kind == JOINT_CORNER:
                    pass                                   # a corner path: its batch
                elif p.curve is not None:              # a MOVJ: dq per unit of path
                    t.q0[:, k], t.dq[:, k] = p.q0, p.dq / p.length
                else:                                  # a WAIT
                    t.q0[:, k] = p.q0
                continue
            if p.phi_coeffs is None:
                t.phi[:2, k] = p.phi0, (p.phi1 - p.phi0) / p.length
            else:
                t.phi[:, k] = p.phi_coeffs
                t.yaw_poly[k] = t.curved_yaw = True
            c = p.curve
            if p.kind == LINE:
                t.p0[:, k], t.e1[:, k] = c.start, c.direction
            elif p.kind == ARC:
                t.p0[:, k], t.e1[:, k], t.e2[:, k], t.radius[k] = c.center, c.e1, c.e2, c.radius
            elif not isinstance(c, PolyCurve):
                t.splines[k] = c
        # the move's progress in [0, 1]: path over the move's length
        ends = np.array([p.s_offset + (p.duration if p.kind == TIMED else p.length
                                       if p.curve is not None else 0.0) for p in traj.pieces])
        whole = np.zeros(len(moves))
        np.maximum.at(whole, t.move, ends)
        span = whole[t.move]
        t.progress = np.where(span > 0, 1.0 / np.maximum(span, 1e-300), 0.0)
        t.cartesian = np.isin(t.kind, CARTESIAN)
        t.tcp = _TcpArc.of(traj)
        t.tool = np.array([p.tool for p in traj.pieces], dtype=float).reshape(-1, 4).T
        t.tooled = bool(np.any(t.tool))
        return t

    def joined(self, first: int, tail: "_Tables") -> "_Tables":
        """These tables' first ``first`` pieces followed by ``tail``'s (an online queue's
        plan that kept its first pieces: only the rest are packed again)."""
        def cat(a, b):
            return np.concatenate([a[..., :first], b], axis=-1)

        t = _Tables(*(cat(getattr(self, f), getattr(tail, f)) for f in (
            "kind", "move", "line", "s_offset", "phi", "hand", "p0", "e1", "e2", "radius",
            "q0", "dq", "yaw_poly")))
        t.progress = cat(self.progress, tail.progress)
        t.cartesian = cat(self.cartesian, tail.cartesian)
        t.tcp = self.tcp.joined(first, tail.tcp)
        t.tool = cat(self.tool, tail.tool)
        t.tooled = bool(np.any(t.tool))
        t.splines = {k: c for k, c in self.splines.items() if k < first}
        t.splines.update((k + first, c) for k, c in tail.splines.items())
        t.timed = {k: m for k, m in self.timed.items() if k < first}
        t.timed.update((k + first, m) for k, m in tail.timed.items())
        # the corner paths' batches: those of the first pieces, then the tail's (renumbered)
        head = self.batch[:first]
        used = int(head.max()) + 1 if first and head.max() >= 0 else 0
        t.batches = self.batches[:used] + tail.batches
        t.batch = np.concatenate([head, np.where(tail.batch >= 0, tail.batch + used, -1)])
        t.curve = cat(self.curve, tail.curve)
        t.curved_yaw = bool(t.yaw_poly.any())
        return t


def pack(traj: Trajectory) -> _Tables:
    """The pieces of ``traj`` packed for sampling (:class:`Sampler`'s ``tables``; those of
    the pieces a longer plan kept join them: :meth:`_Tables.joined`)."""
    return _Tables.of(traj)


class _TcpArc:
    """The TCP's arc length along joint pieces (MOVJ and their corner paths), as a function
    of the piece's path length s (scaled joint space, ``Robot.joint_scale``).

    The TCP's speed per unit of s, G(s) = |d(x, y, z)/ds|, and its slope G'(s) are exact at
    nodes evenly spaced along each piece (forward kinematics' derivatives: :data:`TCP_NODES`
    on a MOVJ, :data:`TCP_CORNER_NODES` on a corner path, whose G bends more); between nodes
    G is their cubic Hermite, whose integral is the arc length. A MOVJ trimmed by the corner
    path before it keeps its table from the move's start (the arc length counts from there,
    as s does on Cartesian moves); a corner path adds the arc length of its move before it.
    Rows are a gather and two polynomials: with the profile's speed v, acceleration a and
    jerk j along s, the TCP's are G v, G' v^2 + G a and G'' v^3 + 3 G' v a + G j.
    """

    def __init__(self, rows, tables) -> None:
        self.rows = rows              # (pieces,): the piece's table, -1 for none
        # per table: s at its first node, node spacing, its first interval, its intervals
        self.start = np.array([t[0][0] for t in tables])
        self.step = np.array([max(t[0][1] - t[0][0], 1e-300) for t in tables])
        sizes = np.array([len(t[0]) - 1 for t in tables], dtype=np.int64)
        self.base = np.concatenate([[0], np.cumsum(sizes)[:-1]]).astype(np.int64)
        self.last = sizes - 1
        # (4, intervals): G on each interval in ascending powers of x = s - node
        self.coeffs = np.ascontiguousarray(np.concatenate([t[1] for t in tables]).T)
        # (intervals,): arc length from the move's start to each interval's start [mm]
        self.arc0 = np.concatenate([t[2] for t in tables])

    @classmethod
    def of(cls, traj: Trajectory) -> "_TcpArc":
        robot, pieces = traj.robot, traj.pieces
        scale = robot.joint_scale
        joint = [k for k, p in enumerate(pieces) if not p.cartesian and
                 (p.curve is not None or p.kind == TIMED)]
        rows = np.full(len(pieces), -1)
        rows[joint] = np.arange(len(joint))
        if not joint:
            return cls(rows, [(np.zeros(2), np.zeros((1, 4)), np.zeros(1))])
        tables = [None] * len(joint)
        lines = [k for k in joint if pieces[k].kind == JOINT]
        if lines:      # MOVJ: straight lines in joint space, their tables from the move's start
            u = np.linspace(0.0, 1.0, TCP_NODES)
            # (a JUMP's later parts count on from the piece before them: below)
            offset = np.array([0.0 if pieces[k].joined else pieces[k].s_offset for k in lines])
            length = np.array([pieces[k].length for k in lines])
            rate = np.array([pieces[k].dq for k in lines]) / length[:, None]
            grid = -offset[:, None] + u * (length + offset)[:, None]
            q = np.array([pieces[k].q0 for k in lines])[:, None, :] + grid[..., None] * rate[:, None, :]
            dq = np.broadcast_to(rate[:, None, :], q.shape)
            tools = np.array([pieces[k].tool for k in lines])[:, None, :]
            coeffs, arc0 = _hermite(grid, *_tcp_speed(robot, q, dq, np.zeros_like(q), tools))
            for n, k in enumerate(lines):
                tables[rows[k]] = grid[n], coeffs[n], arc0[n]
        u = np.linspace(0.0, 1.0, TCP_CORNER_NODES)
        for k in joint:                        # corner paths: curves in scaled joint space
            p = pieces[k]
            if p.kind == TIMED:                # a JUMP: G is the TCP's speed in time
                tables[rows[k]] = _timed_table(robot, p)
                continue
            if p.kind != JOINT_CORNER:
                if p.joined and rows[k - 1] >= 0:          # a JUMP's traverse or descent
                    grid, coeffs, arc0 = tables[rows[k]]
                    tables[rows[k]] = grid, coeffs, arc0 + _end_arc(tables[rows[k - 1]])
                continue
            grid = u * p.curve.length
            points, tangents = p.curve.frame(grid)
            g, dg = _tcp_speed(robot, points * scale, tangents * scale,
                               p.curve.curvature_vector(grid) * scale, p.tool)
            coeffs, arc0 = _hermite(grid[None], g[None], dg[None])
            if k and pieces[k - 1].move == p.move and rows[k - 1] >= 0:
                arc0 = arc0 + _end_arc(tables[rows[k - 1]])
            tables[rows[k]] = grid, coeffs[0], arc0[0]
        return cls(rows, tables)

    def joined(self, first: int, tail: "_TcpArc") -> "_TcpArc":
        """The tables of the first ``first`` pieces followed by those of ``tail``'s pieces."""
        head = self.rows[:first]
        used = int(head.max()) + 1 if first and head.max() >= 0 else 0
        intervals = int(self.base[used]) if used < len(self.base) else len(self.arc0)
        out = object.__new__(_TcpArc)
        out.rows = np.concatenate([head, np.where(tail.rows >= 0, tail.rows + used, -1)])
        out.start = np.concatenate([self.start[:used], tail.start])
        out.step = np.concatenate([self.step[:used], tail.step])
        out.base = np.concatenate([self.base[:used], tail.base + intervals])
        out.last = np.concatenate([self.last[:used], tail.last])
        out.coeffs = np.ascontiguousarray(np.concatenate([self.coeffs[:, :intervals], tail.coeffs],
                                                         axis=1))
        out.arc0 = np.concatenate([self.arc0[:intervals], tail.arc0])
        return out

    def quantities(self, sec, s, v, a, jerk):
        """TCP arc length along the move [mm], speed [mm/s], acceleration [mm/s^2] and jerk
        [mm/s^3] at rows of joint pieces ``sec`` at path length ``s`` with the profile's
        ``v, a, jerk`` there."""
        table = np.take(self.rows, sec)
        step = np.take(self.step, table)
        x = s - np.take(self.start, table)
        i = np.clip((x / step).astype(np.int64), 0, np.take(self.last, table))
        x -= i * step
        i += np.take(self.base, table)
        c0, c1, c2, c3 = (np.take(row, i) for row in self.coeffs)
        g = ((c3 * x + c2) * x + c1) * x + c0
        dg = (3.0 * c3 * x + 2.0 * c2) * x + c1
        ddg = 6.0 * c3 * x + 2.0 * c2
        arc = np.take(self.arc0, i) + (((c3 / 4.0 * x + c2 / 3.0) * x + c1 / 2.0) * x + c0) * x
        return arc, g * v, dg * v * v + g * a, ddg * v ** 3 + 3.0 * dg * v * a + g * jerk


def _timed_table(robot, piece):
    """The TCP speed table (grid, coeffs, arc0) of a timed piece: nodes every
    :data:`TCP_TIMED_STEP` of its window, G the TCP's speed [mm/s] and G' its rate of change
    from the joints' time derivatives (its position s is time)."""
    lo, hi = piece.window
    grid = np.linspace(0.0, hi - lo, max(2, math.ceil((hi - lo) / TCP_TIMED_STEP)) + 1)
    q, dq, ddq = piece.timed.joints(lo + grid, 3)
    g, dg = _tcp_speed(robot, q.T, dq.T, ddq.T, piece.tool)
    coeffs, arc0 = _hermite(grid[None], g[None], dg[None])
    return grid, coeffs[0], arc0[0]


def _end_arc(table) -> float:
    """The arc length [mm] at the last node of a TCP table (grid, coeffs, arc0)."""
    grid, coeffs, arc0 = table
    c, h = coeffs[-1], grid[-1] - grid[-2]
    return float(arc0[-1] + c @ (h ** np.arange(1, 5) / np.arange(1, 5)))


def _hermite(grid, g, dg):
    """Cubic Hermites of G through nodes ``grid`` (tables, nodes) with values ``g`` and slopes
    ``dg``: their coefficients (tables, nodes - 1, 4) in x = s - node, ascending, and the
    integral of G from the first node to each interval's start (tables, nodes - 1)."""
    h = np.diff(grid, axis=1)
    safe = np.where(h > 0, h, 1.0)
    g0, g1, d0, d1 = g[:, :-1], g[:, 1:], dg[:, :-1] * h, dg[:, 1:] * h
    coeffs = np.stack([g0, d0 / safe, (3 * (g1 - g0) - 2 * d0 - d1) / safe**2,
                       (2 * (g0 - g1) + d0 + d1) / safe**3], axis=-1)
    coeffs[h <= 0] = 0.0
    powers = np.arange(1, 5)
    arcs = (coeffs * h[..., None] ** powers / powers).sum(axis=-1)
    return coeffs, np.concatenate([np.zeros((len(grid), 1)), np.cumsum(arcs[:, :-1], axis=1)], axis=1)


def _tcp_speed(robot, q, dq, ddq, tool=None):
    """G = |d(x, y, z)/ds| [mm per unit of s] and dG/ds of the TCP from joints ``q`` and their
    first and second derivatives in s, each (..., 4) (j1, j2, j4 in deg, j3 in mm); ``tool``
    (4,) or (..., 4): the TCP's offset from the flange, which turns with j1 + j2 + j4."""
    rad = np.pi / 180.0
    a1, a12 = q[..., 0] * rad, (q[..., 0] + q[..., 1]) * rad
    w1, w12 = dq[..., 0] * rad, (dq[..., 0] + dq[..., 1]) * rad
    e1, e12 = ddq[..., 0] * rad, (ddq[..., 0] + ddq[..., 1]) * rad
    l1, l2 = robot.l1, robot.l2
    s1, c1, s12, c12 = np.sin(a1), np.cos(a1), np.sin(a12), np.cos(a12)
    gx = -l1 * s1 * w1 - l2 * s12 * w12
    gy = l1 * c1 * w1 + l2 * c12 * w12
    gz = dq[..., 2]
    hx = -l1 * (c1 * w1 * w1 + s1 * e1) - l2 * (c12 * w12 * w12 + s12 * e12)
    hy = -l1 * (s1 * w1 * w1 - c1 * e1) - l2 * (s12 * w12 * w12 - c12 * e12)
    hz = ddq[..., 2]
    if has_tool(tool):
        yaw = q[..., 0] + q[..., 1] + q[..., 3]
        w, e = (dq[..., 0] + dq[..., 1] + dq[..., 3]) * rad, (ddq[..., 0] + ddq[..., 1] + ddq[..., 3]) * rad
        ox, oy = tool_offset(tool, yaw)
        gx, gy = gx - oy * w, gy + ox * w
        hx, hy = hx - oy * e - ox * w * w, hy + ox * e - oy * w * w
    g = np.sqrt(gx * gx + gy * gy + gz * gz)
    dg = np.where(g > 1e-12, (gx * hx + gy * hy + gz * hz) / np.maximum(g, 1e-300), 0.0)
    return g, dg


@dataclass(frozen=True)
class _Runs:
    """Rows that fall in runs of one section each (time is sorted): the runs' sections
    ``sec`` and their row ``counts``. Per-section values reach the rows by repeating them
    over their runs (``np.repeat``, about 1 ns a value) instead of a gather row by row."""

    sec: np.ndarray
    counts: np.ndarray

    @classmethod
    def of(cls, sec: np.ndarray) -> "_Runs":
        """The runs of rows of sections ``sec`` (each row's, in runs)."""
        starts = np.concatenate([[0], np.flatnonzero(sec[1:] != sec[:-1]) + 1])
        return cls(sec[starts], np.diff(np.append(starts, len(sec))))

    def spread(self, values: np.ndarray) -> np.ndarray:
        """Per-section ``values`` (..., sections) on the rows (..., rows)."""
        return np.repeat(np.take(values, self.sec, axis=-1), self.counts, axis=-1)


@dataclass
class Chunk:
    """Rows of the stream: ``columns`` name -> array, the four joint speeds (one array each)
    and a mask of the rows of Cartesian moves (whose s, v, a, jerk are path quantities in mm)."""

    columns: dict[str, np.ndarray]
    rates: tuple[np.ndarray, ...]
    cartesian: np.ndarray

    def __len__(self) -> int:
        return len(self.columns["t"])

    def __getitem__(self, rows: slice) -> "Chunk":
        """The rows ``rows`` (a slice) as a chunk of their own."""
        return Chunk({c: v[rows] for c, v in self.columns.items()},
                     tuple(r[rows] for r in self.rates), self.cartesian[rows])

    @property
    def joint_speed(self) -> np.ndarray:
        """(N, 4) [deg/s, deg/s, mm/s, deg/s]."""
        return np.column_stack(self.rates)


def evaluate(c: np.ndarray, tau: np.ndarray):
    """Position, speed, acceleration and jerk of quintics ``c`` (6, N) at local times ``tau``."""
    c0, c1, c2, c3, c4, c5 = c
    t5 = c5 * tau
    jerk = (60.0 * t5 + 24.0 * c4) * tau + 6.0 * c3
    a = ((20.0 * t5 + 12.0 * c4) * tau + 6.0 * c3) * tau + 2.0 * c2
    v = (((5.0 * t5 + 4.0 * c4) * tau + 3.0 * c3) * tau + 2.0 * c2) * tau + c1
    s = ((((t5 + c4) * tau + c3) * tau + c2) * tau + c1) * tau + c0
    return s, v, a, jerk


class Sampler:
    """Samples a :class:`Trajectory` chunk by chunk; checks the joint speed and acceleration limits.

    Every quantity of a chunk is a handful of whole-array operations: the profile by Horner
    on gathered coefficients, the path by the pieces' closed forms (splines per piece, on
    their contiguous rows), and the planar IK with its Jacobian in closed form (one arccos
    and two arctan2 per row; the rest is algebra).
    """

    def __init__(self, traj: Trajectory, chunk: int = CHUNK, check_limits: bool = True,
                 max_rows: float | None = MAX_ROWS, tables: _Tables | None = None,
                 outputs=None) -> None:
        """``max_rows``: refuse (a :class:`ProgramError` naming the longest move) a stream
        longer than this; None: any length. ``tables``: the pieces packed already
        (:func:`pack`); ``outputs``: the plan's output timeline made already (a plan that
        crossed from another process as a change, whose ``traj`` holds no moves)."""
        self.traj = traj
        self.check_limits = check_limits
        self.moving = rows_of(traj, max_rows) > 0      # a WAIT 0 s alone does not move
        self.tables = tables if tables is not None else _Tables.of(traj)
        # the do<n> columns (``outputs``: made already, of the same plan)
        self.outputs = outputs if outputs is not None else output_timeline(traj, self.tables.tcp)
        self.count = sample_count(traj.duration, traj.cycle) if self.moving else 1
        # a short stream is cut in one chunk per worker (smaller chunks cost more per row)
        self.chunk = min(chunk, max(MIN_CHUNK, -(-self.count // WORKERS)))
        self._coeffs = np.ascontiguousarray(traj.plan.profile.coeffs.T)     # (6, pieces)

    def __iter__(self) -> Iterator[Chunk]:
        """The chunks in order. Two worker threads compute successive chunks at once (numpy
        releases the GIL in its loops); j1 continuity and the limit checks run in order."""
        prev_j1 = float(self.traj.start[0])
        prev_rate = None
        begins = iter(range(0, self.count, self.chunk))
        pool = _workers()
        pending = deque(pool.submit(self._chunk_at, b) for b in islice(begins, WORKERS))
        try:
            while pending:
                chunk = pending.popleft().result()
                for b in islice(begins, 1):
                    pending.append(pool.submit(self._chunk_at, b))
                _continue_j1(chunk, prev_j1)
                self._positions(chunk)
                if self.check_limits:
                    self._check(chunk, prev_rate)
                prev_j1 = float(chunk.columns["j1"][-1])
                prev_rate = [r[-1] for r in chunk.rates]
                yield chunk
        finally:                      # a consumer that stops early: drop the chunks not begun
            for job in pending:
                job.cancel()

    def rows_between(self, begin: int, end: int, j1_before: float, rate_before=None) -> Chunk:
        """Rows ``begin`` to ``end`` (exclusive) of the stream, continued from a row before
        them (its j1 and joint speeds), with the limit checks (the online interpolator)."""
        chunk = self.rows(sample_times(self.traj.duration, self.traj.cycle, begin, end))
        _continue_j1(chunk, j1_before)
        self._positions(chunk)
        if self.check_limits:
            self._check(chunk, rate_before)
        return chunk

    def _chunk_at(self, begin: int) -> Chunk:
        if not self.moving:
            return self.rows(np.zeros(1))
        return self.rows(sample_times(self.traj.duration, self.traj.cycle, begin,
                                      begin + self.chunk))

    def rows(self, t: np.ndarray) -> Chunk:
        """The rows at times ``t`` (sorted) [s]; j1 as IK gives it, in (-180, 180] deg."""
        chunk = self._rows(t)
        shaping = self.traj.shaping
        if shaping is not None and shaping.joint_intervals:   # MOVJ, JUMP shaped joint-wise
            sec = self.traj.plan.profile.section[self.traj.plan.profile.piece(t)]
            shaping.blend(chunk, t, self._rows, self.traj.robot,
                          np.take(self.tables.tool, sec, axis=1) if self.tables.tooled else None)
        return chunk

    def _rows(self, t: np.ndarray) -> Chunk:
        """:meth:`rows` before input shaping's joint-wise blend."""
        traj, tab, robot = self.traj, self.tables, self.traj.robot
        n = len(t)
        if not self.moving:
            q = np.tile(traj.start, (n, 1))
            pose = forward(robot, q, traj.pieces[0].tool if traj.pieces else None)
            zeros = np.zeros(n)
            cols = _columns(t, q.T, pose.T, zeros, zeros, zeros, zeros,
                            np.zeros(n, np.int64), np.zeros(n, np.int64), zeros)
            cols.update(self.outputs.columns(t))
            return Chunk(cols, (zeros,) * 4, np.zeros(n, bool))
        # the rows fall into runs of polynomial pieces (t is sorted): per-piece quantities are
        # repeated over their runs instead of gathered row by row
        prof = traj.plan.profile
        breaks, last = prof.breaks, len(prof.coeffs) - 1
        # a row within rounding of a break is the later piece's (as the last row is the end's,
        # below): a trapezoid's acceleration steps there, and a plan extended past it (an
        # append after a stop) must give the rows it gave
        grace = 1e-12 * max(traj.cycle, prof.duration)
        p0 = min(int(np.searchsorted(breaks, t[0] + grace, side="right")) - 1, last)
        p1 = min(int(np.searchsorted(breaks, t[-1] + grace, side="right")) - 1, last)
        starts = np.searchsorted(t, breaks[p0 + 1:p1 + 1] - grace, side="left")
        counts = np.diff(np.concatenate([[0], starts, [n]]))
        psec = prof.section[p0:p1 + 1]
        # from the end of motion on, the end pose at rest: rows at or after it, and the last
        # row when the end falls within rounding after it (sample_count's rule)
        end = prof.duration
        held = t >= end - 1e-9 * max(traj.cycle, end)
        tau = np.where(held, end, t) - np.repeat(breaks[p0:p1 + 1], counts)
        s, v, a, jerk = evaluate(np.repeat(self._coeffs[:, p0:p1 + 1], counts, axis=1), tau)
        if held[-1]:
            v[held] = a[held] = jerk[held] = 0.0
        sec = np.repeat(psec, counts)
        kind = np.repeat(tab.kind[psec], counts)
        cart = np.repeat(tab.cartesian[psec], counts)
        edges = np.flatnonzero(cart[1:] != cart[:-1]) + 1
        if edges.size == 0:              # the usual chunk: all joint or all Cartesian rows
            q, pose, rates = (self._cartesian_rows if cart[0] else self._joint_rows)(
                sec, kind, s, v, _Runs(psec, counts))
        else:
            q, pose, rates = np.empty((4, n)), np.empty((4, n)), np.empty((4, n))
            bounds = np.concatenate([[0], edges, [n]])
            for lo, hi in zip(bounds[:-1], bounds[1:]):
                part = (self._cartesian_rows if cart[lo] else self._joint_rows)(
                    sec[lo:hi], kind[lo:hi], s[lo:hi], v[lo:hi], _Runs.of(sec[lo:hi]))
                for whole, values in zip((q, pose, rates), part):
                    for row, value in zip(whole, values):
                        row[lo:hi] = value
        s_move = s + np.repeat(tab.s_offset[psec], counts)
        progress = s_move * np.repeat(tab.progress[psec], counts)
        if not cart.all():       # joint pieces: the TCP's arc length and its derivatives
            moving = ~cart & (np.repeat(tab.tcp.rows[psec], counts) >= 0)
            if moving.all():     # the usual chunk of joint moves: no masks
                s_move, v, a, jerk = tab.tcp.quantities(sec, s, v, a, jerk)
            else:
                if moving.any():
                    s_move[moving], v[moving], a[moving], jerk[moving] = tab.tcp.quantities(
                        sec[moving], s[moving], v[moving], a[moving], jerk[moving])
                waits = ~cart & ~moving                # WAIT: standing still, no path
                s_move[waits] = v[waits] = a[waits] = jerk[waits] = 0.0
        cols = _columns(t, q, pose, s_move, v, a, jerk,
                        np.repeat(tab.move[psec], counts), np.repeat(tab.line[psec], counts),
                        progress)
        cols.update(self.outputs.columns(t))
        if traj.shaping is not None:          # which rows input shaping made (0/1)
            cols["shaped"] = traj.shaping.column(t, traj.cycle)
        return Chunk(cols, tuple(rates), cart)

    def _joint_rows(self, sec, kind, s, v, runs: _Runs):
        """Joint moves: q = q0 + dq s, rates dq s' (dq per unit of path); their corner paths
        are curves in scaled joint space (``Robot.joint_scale``); the pose by FK. Each result
        a 4-tuple of rows. ``runs``: the rows' sections in runs."""
        tab, robot = self.tables, self.traj.robot
        dq = runs.spread(tab.dq)
        q = runs.spread(tab.q0) + dq * s
        rates = dq * v
        corner = np.flatnonzero(kind == JOINT_CORNER)
        if corner.size:
            scale = robot.joint_scale[:, None]
            points, tangents = np.empty((4, corner.size)), np.empty((4, corner.size))
            self._curve_rows(sec[corner], s[corner], points, tangents)
            q[:, corner] = points * scale
            rates[:, corner] = tangents * scale * v[corner]
        if tab.timed:                 # JUMPs: their motions at their times (s is the time)
            for k in np.flatnonzero(np.isin(runs.sec, list(tab.timed))).tolist():
                lo = int(runs.counts[:k].sum())
                rows = slice(lo, lo + int(runs.counts[k]))
                motion, start = tab.timed[int(runs.sec[k])]
                q[:, rows], rates[:, rows] = motion.joints(start + s[rows], 2)
        pose = (*planar_forward(robot, q[0], q[1]), robot.z_offset + q[2], q[0] + q[1] + q[3])
        if tab.tooled:                          # the TCP: the flange pose and the tool's offset
            pose = tuple(with_tool(np.stack(pose, axis=-1), np.take(tab.tool, sec, axis=1).T).T)
        return tuple(q), pose, tuple(rates)

    def _path_rows(self, sec, kind, s, runs: _Runs):
        """Points and unit tangents (3, N) of lines, arcs and splines at path lengths ``s``:
        the line's closed form on every row (most rows are lines), then the arcs' and the
        curves' rows written over it."""
        tab = self.tables
        one = int(kind[0]) if kind[0] == kind[-1] and np.all(kind == kind[0]) else None
        if one is None or one == LINE:
            tangent = runs.spread(tab.e1)
            xyz = runs.spread(tab.p0) + tangent * s
            if one == LINE:
                return xyz, tangent
        for code in (ARC, SPLINE):
            if one is not None and one != code:
                continue
            rows = slice(None) if one == code else np.flatnonzero(kind == code)
            if one is None and rows.size == 0:
                continue
            i, sl = sec[rows], s[rows]
            if code == ARC:
                r = np.take(tab.radius, i)
                th = sl / r
                c, si = np.cos(th), np.sin(th)
                e1, e2 = np.take(tab.e1, i, axis=1), np.take(tab.e2, i, axis=1)
                part = np.take(tab.p0, i, axis=1) + r * (c * e1 + si * e2), c * e2 - si * e1
            else:
                part = np.empty((3, len(i))), np.empty((3, len(i)))
                self._curve_rows(i, sl, *part)
            if one == code:
                return part
            for d in range(3):        # one coordinate at a time: twice as fast as (3, N)
                xyz[d, rows], tangent[d, rows] = part[0][d], part[1][d]
        return xyz, tangent

    def _curve_rows(self, sec, s, points, tangents) -> None:
        """Points and unit tangents (D, N) of corner paths and splines at path lengths ``s``,
        into ``points`` and ``tangents``: the corner paths of a batch in one evaluation, the
        splines one by one (the rows of a piece are contiguous, in time order)."""
        tab = self.tables
        which = np.take(tab.batch, sec)
        for b, batch in enumerate(tab.batches):
            rows = np.flatnonzero(which == b)
            if rows.size == len(sec):                  # the usual case: all rows of one batch
                points[:], tangents[:] = batch.frame(np.take(tab.curve, sec), s)
                return
            if rows.size:
                points[:, rows], tangents[:, rows] = batch.frame(np.take(tab.curve, sec[rows]),
                                                                 s[rows])
        rest = np.flatnonzero(which < 0)
        i = sec[rest]
        for k in np.unique(i):
            lo, hi = np.searchsorted(i, [k, k + 1])
            rows = rest[lo:hi]
            point, tangent = tab.splines[int(k)].frame(s[rows])
            points[:, rows], tangents[:, rows] = point.T, tangent.T

    def _cartesian_rows(self, sec, kind, s, v, runs: _Runs):
        """Pose and pose rate on the path, then the planar IK and its Jacobian in closed form
        (:func:`~scaractl.kinematics.scara.planar_inverse`). Each result a 4-tuple of rows.
        ``runs``: the rows' sections in runs."""
        tab, robot = self.tables, self.traj.robot
        (x, y, z), (tx, ty, tz) = self._path_rows(sec, kind, s, runs)
        slope = runs.spread(tab.phi[1])
        phi = runs.spread(tab.phi[0]) + slope * s
        if tab.curved_yaw:              # corner paths: their quintic yaw, on their rows only
            rows = np.flatnonzero(runs.spread(tab.yaw_poly))
            if rows.size:
                c, at = np.take(tab.phi, sec[rows], axis=1), s[rows]    # (6, M): rows contiguous
                value, rate = c[5].copy(), 5.0 * c[5]
                for k in range(4, -1, -1):
                    value *= at
                    value += c[k]
                    if k:
                        rate *= at
                        rate += k * c[k]
                phi[rows], slope[rows] = value, rate
        tcp = x, y, z, phi
        if tab.tooled:                    # the path is the TCP's: IK of the flange under it
            x, y, z, phi, tx, ty = _flange_path(tab, sec, x, y, z, phi, tx, ty, slope)
        ik = planar_inverse(robot, x, y, runs.spread(tab.hand))
        if ik.c2.max() > 1.0 + 1e-9 or ik.c2.min() < -1.0 - 1e-9:   # off the reach between checks
            self._reach_error(sec, np.stack(tcp[:3]), np.abs(ik.c2) > 1.0 + 1e-9)
        w1, w2 = planar_rates(robot, ik, x, y, tx * v, ty * v)
        q1, q2 = ik.j1, ik.j2
        q = (q1, q2, z - robot.z_offset, phi - q1 - q2)
        return q, tcp, (w1, w2, tz * v, slope * v - w1 - w2)

    def _check(self, chunk: Chunk, prev_rate) -> None:
        """Joint speeds and accelerations (difference of speeds over the step) within limits."""
        robot = self.traj.robot
        t = chunk.columns["t"]
        for j, rate in enumerate(chunk.rates):
            vmax, amax = robot.joint_speed[j] * (1 + 1e-9), robot.joint_accel[j] * (1 + 1e-6)
            if rate.max() > vmax or rate.min() < -vmax:
                self._limit_error(chunk, j, np.abs(rate), robot.joint_speed[j], "speed", "/s")
            step = np.diff(rate, prepend=rate[0] if prev_rate is None else prev_rate[j])
            # every step is one cycle, except perhaps the last (the end of motion)
            if step.max() > amax * self.traj.cycle or step.min() < -amax * self.traj.cycle or (
                    len(t) > 1 and abs(step[-1]) > amax * (t[-1] - t[-2])):
                dt = np.maximum(np.diff(t, prepend=t[0] - self.traj.cycle), 1e-12)
                self._limit_error(chunk, j, np.abs(step) / dt, robot.joint_accel[j],
                                  "acceleration", "/s^2")

    def _positions(self, chunk: Chunk) -> None:
        """Joint positions within their limits on every row: values within LIMIT_ROUNDING
        beyond a limit are set to it (in place), further ones are an error (with
        ``check_limits``)."""
        robot, cols = self.traj.robot, chunk.columns
        for j, (name, lo, hi) in enumerate(zip(JOINTS, robot.joint_min, robot.joint_max)):
            q = cols[name]
            low, high = q.min(), q.max()
            if low >= lo and high <= hi:
                continue
            if low >= lo - LIMIT_ROUNDING and high <= hi + LIMIT_ROUNDING:
                cols[name] = np.clip(q, lo, hi)
                continue
            if self.check_limits:
                row = int(np.argmax((q < lo - LIMIT_ROUNDING) | (q > hi + LIMIT_ROUNDING)))
                limit = lo if q[row] < lo else hi
                move = self.traj.program.moves[int(cols["segment"][row])]
                unit = JOINT_UNITS[j]
                where = ", ".join(f"{cols[c][row]:.3f}" for c in ("x", "y", "z"))
                raise ProgramError([Diagnostic(in_context(
                    move, f"joint {name} = {q[row]:.6g} {unit} is beyond its limit {limit:g} "
                    f"{unit} at t = {cols['t'][row]:.4f} s, ({where}): the path passes beyond "
                    "the joint's range between its points"), move.span,
                    "get there with MOVJ instead: a joint move between two poses within the "
                    "limits stays within them" if move.kind in ("MOVL", "MOVC", "SPLINE") else None,
                    code="path-beyond-limits")],
                    self.traj.program.path, self.traj.program.source)

    def _reach_error(self, sec, xyz, outside) -> None:
        row = int(np.argmax(outside))
        move = self.traj.program.moves[int(self.tables.move[sec[row]])]
        raise ProgramError([Diagnostic(in_context(move, leaves_reach(self.traj.robot, move,
                                                                     xyz[:, row])), move.span,
                                       code="path-unreachable")],
                           self.traj.program.path, self.traj.program.source)

    def _limit_error(self, chunk, j, value, limit, what, suffix) -> None:
        over = value > limit * (1 + (1e-9 if what == "speed" else 1e-6))
        row = int(np.argmax(over))
        cols = chunk.columns
        move = self.traj.program.moves[int(cols["segment"][row])]
        unit = JOINT_UNITS[j] + suffix
        where = ", ".join(f"{cols[c][row]:.3f}" for c in ("x", "y", "z"))
        raise ProgramError([Diagnostic(in_context(
            move, f"joint {JOINTS[j]} {what} {value[row]:.1f} {unit} exceeds its limit "
            f"{limit:g} {unit} at t = {cols['t'][row]:.4f} s, ({where}): lower the feed (V=, "
            "SPEED) or keep the path away from the stretched (r = "
            f"{self.traj.robot.reach[1]:g} mm) and folded (r = {self.traj.robot.reach[0]:g} mm) "
            "arm"), move.span, code="joint-rate")],
            self.traj.program.path, self.traj.program.source)


def rows_of(traj: Trajectory, max_rows: float | None = MAX_ROWS) -> float:
    """The rows of ``traj``'s stream, as a count of cycles (0: it does not move); more than
    ``max_rows`` is a :class:`ProgramError` naming the longest move (None: any count)."""
    if not len(traj.plan.profile.coeffs):
        return 0.0
    rows = traj.duration / traj.cycle
    if max_rows is not None and not rows < max_rows:
        prof = traj.plan.profile
        durations = np.bincount(prof.section, weights=np.diff(prof.breaks),
                                minlength=len(traj.pieces))
        longest = int(np.argmax(durations))
        raise too_long(traj, rows, max_rows, traj.program.moves[traj.pieces[longest].move],
                       float(durations[longest]))
    return rows


def too_long(traj: Trajectory, rows: float, max_rows: float, move, longest: float) -> ProgramError:
    """The error for a stream of ``rows`` rows, more than ``max_rows``, whose longest section
    (``longest`` [s]) is of ``move``."""
    return ProgramError([Diagnostic(
        f"the stream would have {rows:.3g} rows ({traj.duration:.6g} s of motion at a "
        f"{traj.cycle * 1e3:g} ms cycle), more than the {max_rows:.3g} allowed",
        move.span, f"this {move.kind} is the longest part ({longest:.6g} s); "
        "to write longer streams, raise the limit (--max-rows)", code="too-long")],
        traj.program.path, traj.program.source)


def _flange_path(tab: _Tables, sec, x, y, z, phi, tx, ty, slope):
    """The flange's x, y, z, yaw and planar tangent under a TCP path (x, y, z, phi, its unit
    tangent tx, ty and yaw rate ``slope`` [deg/mm]) of the pieces' tools: the flange is the TCP
    less R(yaw) (tool x, y), and the tool's turning adds to its tangent."""
    tool = np.take(tab.tool, sec, axis=1)
    yaw = phi - tool[3]
    ox, oy = tool_offset(tool.T, yaw)
    turn = np.radians(slope)
    return x - ox, y - oy, z - tool[2], yaw, tx + oy * turn, ty - ox * turn


@functools.lru_cache(maxsize=1)
def _workers() -> ThreadPoolExecutor:
    """The worker threads, started once per process: their memory stays warm from one
    stream to the next (new threads of a new pool made short streams a third slower)."""
    return ThreadPoolExecutor(max_workers=WORKERS, thread_name_prefix="scaractl-sampler")


def _continue_j1(chunk: Chunk, j1_before: float) -> None:
    """j1 without 360-degree jumps, in place: IK angles are moved by whole turns next to the
    row before (the chunk's first row next to ``j1_before``); j4 takes the opposite turn, so
    phi stays."""
    cols = chunk.columns
    step = np.diff(cols["j1"], prepend=j1_before)
    if np.abs(step).max(initial=0.0) <= 180.0:
        return
    turns = 360.0 * np.round(step / 360.0)
    shift = -np.cumsum(np.where(chunk.cartesian, turns, 0.0))
    cols["j1"] = cols["j1"] + shift
    cols["j4"] = cols["j4"] - shift


def _columns(t, q, pose, s, v, a, jerk, segment, line, progress) -> dict[str, np.ndarray]:
    """The contract's columns from joints ``q`` and poses ``pose`` (4 rows each)."""
    return {"t": t, "j1": q[0], "j2": q[1], "j3": q[2], "j4": q[3],
            "x": pose[0], "y": pose[1], "z": pose[2], "phi": pose[3],
            "s": s, "v": v, "a": a, "jerk": jerk, "segment": segment, "line": line,
            "progress": progress}


def sample(traj: Trajectory, chunk: int = CHUNK, check_limits: bool = True,
           max_rows: float | None = MAX_ROWS) -> Iterator[Chunk]:
    """The stream of ``traj`` in chunks of at most ``chunk`` rows."""
    return iter(Sampler(traj, chunk, check_limits, max_rows))


def sample_all(traj: Trajectory, check_limits: bool = True) -> dict[str, np.ndarray]:
    """The whole stream as columns (for tests and short programs)."""
    chunks = [c.columns for c in sample(traj, check_limits=check_limits)]
    return {k: np.concatenate([c[k] for c in chunks]) for k in chunks[0]}
