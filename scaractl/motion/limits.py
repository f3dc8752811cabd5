"""What a path piece allows: the speed cap and the tangential limits that keep the tool centre
point and every joint within their limits on the whole piece.

Along a Cartesian piece every coordinate y (the TCP's position, each joint) is a function of
the path length s, so with the path speed v, acceleration a and jerk j (time derivatives of s)
  y'   = y_s v
  y''  = y_ss v^2 + y_s a
  y''' = y_sss v^3 + 3 y_ss v a + y_s j
(subscripts: derivatives by s). For the TCP, y_s is the unit tangent, y_ss the curvature
vector k n (normal to it) and y_sss = k' n - k^2 t + k tau b; for the joints they come from
the inverse kinematics (the Jacobian, in closed form, then differences along s).

The piece is given a speed cap v_c and tangential limits A_t, J_t such that every bound holds
at every point for any speed plan within them (triangle inequality, except the TCP's
acceleration, whose parts are orthogonal):
  v_c:  |y_s| v_c <= V,   |y_ss| v_c^2 <= F_ACCEL A,   |y_sss| v_c^3 <= F_JERK J
  A_t:  |y_ss| v_c^2 + |y_s| A_t <= A  (TCP: sqrt(A_t^2 + (k v_c^2)^2) <= A),
        3 |y_ss| v_c A_t <= F_COUPLE J
  J_t:  |y_sss| v_c^3 + 3 |y_ss| v_c A_t + |y_s| J_t <= J
On a straight line the TCP terms vanish and the plan keeps the program's ACCEL and JERK.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from scaractl.geometry import Line, PolyCurve, Spline
from scaractl.kinematics.robot import JOINTS, Robot
from scaractl.kinematics.scara import HAND_SIGN, planar_inverse, planar_rates, tool_offset
from scaractl.motion.profiles.quintic import zone_factor

#: Shares of a group's acceleration / jerk limit that the path's own curvature may use at the
#: cap speed; the rest is left to the tangential speed changes (where the joints bind, a piece
#: may take another pair of the jerk's shares: QUINTIC_SHARES, BANDED_SHARES).
F_ACCEL, F_JERK, F_COUPLE = 0.6, 0.4, 0.3
#: The coupling's share for a piece with speed bands (the S-curve's): each band takes its own
#: at its speed, so more of the jerk may go to the acceleration the coupling allows (on
#: ``bench --toppra``'s paths 0.4 against 0.3: the line 1.62 -> 1.53 of TOPP-RA, the arc
#: 1.94 -> 1.83, the diagonal 2.110 -> 2.116; 0.45 and above slow the square and diagonal).
F_COUPLE_BANDED = 0.4
#: The acceleration's share for the path's own y_ss v^2 at the cap of a piece with speed bands:
#: its climb takes each speed's own acceleration from the bands, so the cap may leave less to
#: the tangential change than the quintic's 0.6 (on 322 fast S-curve programs 0.9 against 0.6:
#: 1.0 % less motion; `bench --toppra`'s diagonal 2.08 -> 2.03 of TOPP-RA).
F_ACCEL_BANDED = 0.9
#: The acceleration's share for a piece without a jerk limit (the trapezoid's): no jerk budget
#: asks for room, and its speed ladders give the tangential changes their acceleration at
#: lower speeds.
F_ACCEL_FREE = 0.85
#: The same on a transition at a tangent junction (passed at its neighbours' speed, with next
#: to no tangential change): its curvature may use nearly all of the jerk limit (0.97: the
#: 20 mm half circles of ``bench --toppra``'s bead pass at 97 % of its 100 mm/s, at 0.9 and
#: a coupling of 0.05 at 95 %).
F_ACCEL_PASS, F_JERK_PASS, F_COUPLE_PASS = 0.8, 0.97, 0.02
#: Points along a piece at which its derivatives are taken: at most this spacing [mm] ...
SPACING = 0.5
#: ... and at least / at most this many; on curves, steps that turn the tangent by at most
#: this [rad].
MIN_POINTS, MAX_POINTS = 33, 4097
TURN = 0.05
GROUPS = ("TCP", *JOINTS)
#: Points of the pieces whose rates and limits are computed at once (memory: some 400 B each).
BATCH_POINTS = 1 << 17
#: Points whose limits are computed in one pass: a batch is cut into runs of whole pieces of
#: about this many, whose temporaries (shares x groups x points) stay small enough for the
#: allocator to reuse (each piece is computed on its own, so the cut changes nothing).
POINTS_AT_ONCE = 1 << 14
#: The caps a piece is tried at, as shares of the highest its path allows.
SHARES = np.array([1.0, 0.85, 0.7, 0.55, 0.4, 0.3, 0.2])
#: The speeds of a piece's speed bands (:class:`PieceLimits`), as shares of its cap: below
#: each the curvature leaves more of every limit to the tangential speed changes.
BAND_SHARES = np.arange(1, 20) / 20
#: A piece gets speed bands where its lowest allows more than this share above its own
#: limits (at a slow feed, or where the joints hardly bind, they would cost the planner
#: without saving time).
BAND_GAIN = 0.05
#: The shares of each joint's jerk a piece with speed bands (the S-curve's) may give the
#: path's own y_sss v^3 at its cap (F_JERK) and the coupling 3 |y_ss| v a (F_COUPLE_BANDED):
#: where its joints bind, each pair is tried and the one whose limits plan the piece fastest
#: from rest to rest by the S-curve's law taken (the first unless another is LADDER_GAIN
#: faster). The bands leave the cruise and the climbs different needs: a long fast line
#: gains from the coupling's larger share, a path whose joints bind in jerk from the
#: cruise's.
BANDED_SHARES = ((F_JERK, F_COUPLE_BANDED), (0.4, 0.3), (0.4, 0.5), (0.4, 0.55), (0.5, 0.4))
#: The pairs of shares (cruise F_JERK, coupling F_COUPLE) of each joint's jerk that a quintic
#: piece on a speed ladder chooses among (:func:`quintic_ladder`), the first the default: the
#: coupling's share lets the zones accelerate harder, the cruise's raises the caps. (Each
#: costs the piece a ladder: seven, with (0.35, 0.5), (0.35, 0.3) and (0.5, 0.3), planned 100
#: fast moves in 6.6x the time of one pair for 0.4 % more of motion saved than these four.)
QUINTIC_SHARES = ((F_JERK, F_COUPLE), (0.25, 0.5), (0.4, 0.4), (0.25, 0.3))
#: The bands each pair of :data:`BANDED_SHARES` is tried with (the one taken gets all of
#: :data:`BAND_SHARES`): enough to see the climbs' limits rise as the speed falls.
TRIAL_BAND_SHARES = np.array([0.2, 0.5, 0.8])


@dataclass(frozen=True)
class PathRates:
    """Derivatives by path length at points ``s`` [mm] of a piece: the TCP's (3, n) ``r1``
    (unit tangent), ``r2`` (curvature vector) [1/mm], ``r3`` [1/mm^2]; the joints' (4, n)
    ``q1``, ``q2``, ``q3`` [deg/mm, deg/mm^2, deg/mm^3; j3 mm/mm...]."""

    s: np.ndarray
    r1: np.ndarray
    r2: np.ndarray
    r3: np.ndarray
    q1: np.ndarray
    q2: np.ndarray
    q3: np.ndarray

    def singular(self) -> int | None:
        """The first point whose joint rates are not finite (the arm stretched or folded
        there: no joint motion follows the path), or None."""
        for q in (self.q1, self.q2, self.q3):     # differences spread it to the neighbours
            bad = ~np.isfinite(q).all(axis=0)
            if bad.any():
                return int(np.argmax(bad))
        return None

    def ends(self) -> "PathRates":
        """The rates at the first and the last point only (what a junction needs: a copy, so
        the piece's whole arrays can be freed)."""
        pick = [0, -1]
        return PathRates(self.s[pick], self.r1[:, pick], self.r2[:, pick], self.r3[:, pick],
                         self.q1[:, pick], self.q2[:, pick], self.q3[:, pick])

    def magnitudes(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """|y_s|, |y_ss|, |y_sss| per group (TCP, j1..j4): each (5, n); and the joints'
        y_ss along y_s, sign(y_s) y_ss (4, n): where it is positive, the path's curvature adds
        to a joint's acceleration when the TCP speeds up and takes from it when it slows
        down (:meth:`_Budget._accelerations`)."""
        norm = lambda r: np.linalg.norm(r, axis=0)[None]
        return (np.vstack([norm(self.r1), np.abs(self.q1)]),
                np.vstack([norm(self.r2), np.abs(self.q2)]),
                np.vstack([norm(self.r3), np.abs(self.q3)]),
                np.sign(self.q1) * self.q2)


def batches(pieces, most: int = BATCH_POINTS):
    """``pieces`` in consecutive runs of about ``most`` points of :func:`_grid` at most (a
    piece's count estimated from its length), so that rates and limits of any number of
    pieces take bounded memory."""
    run, size = [], 0
    for p in pieces:
        n = _points(p.length)
        if run and size + n > most:
            yield run
            run, size = [], 0
        run.append(p)
        size += n
    if run:
        yield run


@dataclass(frozen=True)
class RatesBatch:
    """The :class:`PathRates` of several pieces, their points concatenated (``all``);
    ``starts``: the index of each piece's first point."""

    all: PathRates
    starts: np.ndarray

    def ends(self) -> list[PathRates]:
        """Each piece's rates at its first and last point only (:meth:`PathRates.ends`, for
        all pieces in one gather)."""
        a = self.all
        pick = np.stack([self.starts, np.append(self.starts[1:], len(a.s)) - 1], axis=1).ravel()
        s, r1, r2, r3, q1, q2, q3 = (x[..., pick] for x in (a.s, a.r1, a.r2, a.r3, a.q1, a.q2, a.q3))
        return [PathRates(s[i:i + 2], r1[:, i:i + 2], r2[:, i:i + 2], r3[:, i:i + 2],
                          q1[:, i:i + 2], q2[:, i:i + 2], q3[:, i:i + 2])
                for i in range(0, len(pick), 2)]

    def part(self, first: int, stop: int) -> "RatesBatch":
        """The rates of pieces ``first`` to ``stop`` - 1 alone."""
        a = self.all
        lo = self.starts[first]
        hi = self.starts[stop] if stop < len(self.starts) else len(a.s)
        rates = (x[..., lo:hi] for x in (a.s, a.r1, a.r2, a.r3, a.q1, a.q2, a.q3))
        return RatesBatch(PathRates(*rates), self.starts[first:stop] - lo)

    def take(self, pieces: list[int]) -> "RatesBatch":
        """The rates of pieces ``pieces`` (indices, ascending) alone, their points
        concatenated."""
        a = self.all
        stops = np.append(self.starts[1:], len(a.s))
        points = np.concatenate([np.arange(self.starts[k], stops[k]) for k in pieces]
                                or [np.zeros(0, dtype=int)])
        counts = (stops - self.starts)[pieces]
        return RatesBatch(PathRates(*(x[..., points] for x in (a.s, a.r1, a.r2, a.r3, a.q1, a.q2,
                                                                 a.q3))),
                          np.concatenate([[0], np.cumsum(counts)[:-1]]).astype(int))

    def runs(self, most: int) -> list[tuple[int, int]]:
        """Consecutive runs of whole pieces, ``(first, stop)``, of about ``most`` points."""
        cuts, first = [0], 0
        for k, start in enumerate(self.starts.tolist()):
            if start - first >= most:
                cuts.append(k)
                first = start
        return list(zip(cuts, cuts[1:] + [len(self.starts)]))

    def singular(self) -> tuple[int, float] | None:
        """The first piece with a singular point (:meth:`PathRates.singular`) and where
        along it that point is [mm], or None."""
        at = self.all.singular()
        if at is None:
            return None
        k = int(np.searchsorted(self.starts, at, side="right")) - 1
        return k, float(self.all.s[at])


@np.errstate(divide="ignore", invalid="ignore", over="ignore")   # singular poses: PathRates.singular
def pieces_rates(robot: Robot, pieces, spacing: float = SPACING) -> RatesBatch:
    """The derivatives of Cartesian pieces' TCP and joints by path length, in one pass: their
    points concatenated, the inverse kinematics and the differences along s over all of them
    at once (second-order differences, one-sided at each piece's ends, as ``np.gradient``),
    at most ``spacing`` [mm] apart.

    Lines, arcs and corner paths (smooth quintics) are sampled every :data:`SPACING` mm.
    Splines through the program's points are sampled evenly in their parameter, at most
    :data:`SPACING` mm apart: the points crowd
    where the curve turns sharply (a near-cusp whose curvature peaks within a fraction of a
    millimetre); their differences take the (smoothly) uneven spacing."""
    if not pieces:
        empty = np.zeros((0,))
        return RatesBatch(PathRates(empty, *(np.zeros((k, 0)) for k in (3, 3, 3, 4, 4, 4))),
                          np.zeros(0, dtype=int))
    corners = _corner_geometry([p for p in pieces if isinstance(p.curve, PolyCurve)], spacing)
    line = np.array([isinstance(p.curve, Line) for p in pieces])
    length = np.array([p.length for p in pieces])
    grids = [None if line[k] else corners[id(p)][0] if id(p) in corners else _grid(p, spacing)
             for k, p in enumerate(pieces)]
    counts = np.array([_points(length[k], spacing) if line[k] else len(g)
                       for k, g in enumerate(grids)])
    bounds = np.concatenate([[0], np.cumsum(counts)])
    total = int(bounds[-1])
    owner = np.repeat(np.arange(len(pieces)), counts)
    s = (np.arange(total) - bounds[owner]) * (length / np.maximum(counts - 1, 1))[owner]
    s[bounds[1:][line] - 1] = length[line]          # lines: np.linspace(0, length, count)
    xyz, r1, r2 = np.empty((3, total)), np.empty((3, total)), np.zeros((3, total))
    rows = np.flatnonzero(line[owner])
    if rows.size:
        start = np.array([p.curve.start if line[k] else np.zeros(3) for k, p in enumerate(pieces)])
        direction = np.array([p.curve.direction if line[k] else np.zeros(3)
                              for k, p in enumerate(pieces)])
        r1[:, rows] = direction[owner[rows]].T
        xyz[:, rows] = start[owner[rows]].T + r1[:, rows] * s[rows]
    uneven = []
    for k in np.flatnonzero(~line).tolist():
        lo, hi = bounds[k], bounds[k + 1]
        p = pieces[k]
        s[lo:hi] = grids[k]
        if id(p) in corners:
            _, xyz[:, lo:hi], r1[:, lo:hi], r2[:, lo:hi] = corners[id(p)]
        else:
            sk = s[lo:hi]
            xyz[:, lo:hi], r1[:, lo:hi] = p.curve.point(sk).T, p.curve.tangent(sk).T
            r2[:, lo:hi] = p.curve.curvature_vector(sk).T
            if isinstance(p.curve, Spline):
                uneven.append(k)
    yaw = _yaw_rates(pieces, owner, s)
    tooled = any(any(p.tool) for p in pieces)
    if tooled:                                       # the flange's yaw under the TCP
        heading = np.zeros(total)
        for k, p in enumerate(pieces):
            if any(p.tool):
                lo, hi = bounds[k], bounds[k + 1]
                heading[lo:hi] = p.phi(s[lo:hi]) - p.tool[3]
    h = np.diff(s, append=0.0)
    h[bounds[1:] - 1] = h[bounds[1:] - 2]
    first, last = np.zeros(total, bool), np.zeros(total, bool)
    first[bounds[:-1]], last[bounds[1:] - 1] = True, True

    def differences(f):
        out = _differences(f, h, first, last)
        for k in uneven:
            lo, hi = bounds[k], bounds[k + 1]
            out[:, lo:hi] = np.gradient(f[:, lo:hi], s[lo:hi], axis=1, edge_order=2)
        return out

    r3 = differences(r2)
    hand = np.array([HAND_SIGN[p.hand] for p in pieces])[owner]
    fx, fy, tx, ty = xyz[0], xyz[1], r1[0], r1[1]
    if tooled:      # the path is the TCP's: the joints follow the flange under it (TOOL)
        ox, oy = tool_offset(np.array([p.tool for p in pieces], dtype=float)[owner], heading)
        turn = np.radians(yaw)
        fx, fy, tx, ty = fx - ox, fy - oy, tx + oy * turn, ty - ox * turn
    ik = planar_inverse(robot, fx, fy, hand)
    w1, w2 = planar_rates(robot, ik, fx, fy, tx, ty)       # [deg/mm]
    q1 = np.vstack([w1, w2, r1[2], yaw - w1 - w2])
    q2 = differences(q1)
    q3 = differences(q2)
    return RatesBatch(PathRates(s, r1, r2, r3, q1, q2, q3), bounds[:-1])


def _yaw_rates(pieces, owner: np.ndarray, s: np.ndarray) -> np.ndarray:
    """d phi / ds [deg/mm] of pieces at their path lengths ``s`` (each point's piece
    ``owner``), as :meth:`PathPiece.phi_rate` gives it."""
    yaw = np.array([(p.phi1 - p.phi0) / p.length if p.phi_coeffs is None else 0.0
                    for p in pieces])[owner]
    curved = [k for k, p in enumerate(pieces) if p.phi_coeffs is not None]
    if curved:
        rows = np.flatnonzero(np.isin(owner, curved))
        c = np.array([p.phi_coeffs or (0.0,) * 6 for p in pieces])[owner[rows]].T
        x = s[rows]
        yaw[rows] = c[1] + x * (2 * c[2] + x * (3 * c[3] + x * (4 * c[4] + x * 5 * c[5])))
    return yaw


def _points(length: float, spacing: float = SPACING) -> int:
    """How many evenly spaced points a piece of ``length`` [mm] is sampled at, ``spacing``
    [mm] apart at most (MIN_POINTS to MAX_POINTS)."""
    return int(min(MAX_POINTS, max(MIN_POINTS, math.ceil(length / spacing) + 1)))


def _grid(piece, spacing: float = SPACING) -> np.ndarray:
    """The path lengths [mm] at which a piece's derivatives are taken (see :func:`pieces_rates`),
    ``spacing`` [mm] apart: on curves, refined (twice at most) until no step turns the tangent
    by more than :data:`TURN` rad, so a curvature peak narrower than the spacing is not stepped
    over."""
    for _ in range(3):
        if isinstance(piece.curve, Spline):
            s = piece.curve.even_in_parameter(spacing, MIN_POINTS, MAX_POINTS)
        else:
            s = np.linspace(0.0, piece.length, _points(piece.length, spacing))
        if not isinstance(piece.curve, Spline) or len(s) >= MAX_POINTS:
            return s
        kappa = float(np.max(np.linalg.norm(piece.curve.curvature_vector(s), axis=1)))
        step = float(np.max(np.diff(s)))
        if kappa * step <= TURN:
            return s
        spacing = TURN / kappa
    return s


def _corner_geometry(pieces, spacing: float = SPACING) -> dict:
    """The grids of :func:`_grid` on corner paths (curves of
    :class:`~scaractl.geometry.PolyCurves` batches) and the curves' points, unit tangents
    and curvature vectors there (each (3, n)), all corners at once and refined as
    :func:`_grid` refines (at most twice, until no step turns the tangent by more than TURN):
    id(piece) -> (s, xyz, r1, r2)."""
    out = {}
    todo = list(pieces)
    spacing = np.full(len(todo), spacing)
    for attempt in range(3):
        if not todo:
            break
        length = np.array([p.length for p in todo])
        counts = np.minimum(MAX_POINTS, np.maximum(MIN_POINTS, np.ceil(length / spacing) + 1)
                            ).astype(np.int64)
        bounds = np.concatenate([[0], np.cumsum(counts)])
        owner = np.repeat(np.arange(len(todo)), counts)
        s = (np.arange(bounds[-1]) - bounds[owner]) * (length / (counts - 1))[owner]   # linspace
        s[bounds[1:] - 1] = length
        xyz, r1, r2 = np.empty((3, len(s))), np.empty((3, len(s))), np.empty((3, len(s)))
        for batch in {id(p.curve.batch): p.curve.batch for p in todo}.values():
            mine = np.flatnonzero(np.repeat([p.curve.batch is batch for p in todo], counts))
            index = np.array([p.curve.k for p in todo])[owner[mine]]
            xyz[:, mine], r1[:, mine], r2[:, mine] = batch.geometry(index, s[mine])
        kappa = np.maximum.reduceat(np.sqrt(np.sum(r2 * r2, axis=0)), bounds[:-1])
        step = np.maximum.reduceat(np.diff(s, append=s[-1]), bounds[:-1])   # a run's last: <= 0
        fine = (counts >= MAX_POINTS) | (kappa * step <= TURN) | (attempt == 2)
        for k in np.flatnonzero(fine).tolist():
            lo, hi = bounds[k], bounds[k + 1]
            out[id(todo[k])] = s[lo:hi], xyz[:, lo:hi], r1[:, lo:hi], r2[:, lo:hi]
        spacing = TURN / kappa[~fine]
        todo = [todo[k] for k in np.flatnonzero(~fine).tolist()]
    return out


def _differences(f: np.ndarray, h: np.ndarray, first: np.ndarray, last: np.ndarray):
    """d f / ds of rows ``f`` (k, N) made of runs (``first`` / ``last`` mark each run's ends)
    of even spacing ``h`` (N,): central differences inside, one-sided second-order ones at
    the ends (each run has at least three points)."""
    out = np.empty_like(f)
    out[:, 1:-1] = (f[:, 2:] - f[:, :-2]) / (2.0 * h[1:-1])   # both ends: a run's, below
    i = np.flatnonzero(first)
    out[:, i] = (-3.0 * f[:, i] + 4.0 * f[:, i + 1] - f[:, i + 2]) / (2.0 * h[i])
    j = np.flatnonzero(last)
    out[:, j] = (3.0 * f[:, j] - 4.0 * f[:, j - 1] + f[:, j - 2]) / (2.0 * h[j])
    return out


def joint_path_rates(robot: Robot, piece) -> PathRates:
    """The derivatives of a joint-space corner path's joints by its path length (in scaled
    joint space, :meth:`Robot.joint_scale`); the TCP is not constrained on joint moves."""
    s = np.linspace(0.0, piece.length, 2 * MIN_POINTS - 1)
    scale = robot.joint_scale[:, None]
    q1 = piece.curve.tangent(s).T * scale
    q2 = piece.curve.curvature_vector(s).T * scale
    q3 = np.gradient(q2, s[1] - s[0], axis=1, edge_order=2)
    zero = np.zeros((3, len(s)))
    return PathRates(s, zero, zero, zero, q1, q2, q3)


@dataclass(frozen=True)
class PieceLimits:
    """``speed`` cap [mm/s], tangential ``accel`` / ``decel`` [mm/s^2] and ``jerk`` [mm/s^3];
    ``reason``: what set the cap ("" if nothing did), e.g. "j2 speed", "TCP acceleration";
    ``at``: where along the piece the path allows least [mm]; ``bands``: the higher limits at
    lower speeds, ``(speed, accel, decel, jerk)`` each valid up to its speed, ascending (those
    that differ from the band above; :class:`~scaractl.motion.profiles.section.Limits`);
    ``points``: its limits at its points (:func:`point_limits`, the trapezoid's where the
    joints bind), or None."""

    speed: float
    accel: float
    decel: float
    jerk: float
    reason: str = ""
    at: float = 0.0
    bands: tuple = ()
    points: object = field(default=None, compare=False, repr=False)


def piece_limits(robot: Robot, rates: PathRates, accel: float, decel: float, jerk: float,
                 top: float, search: bool = True) -> PieceLimits:
    """The limits of one piece (:func:`pieces_limits` of one)."""
    return pieces_limits(robot, RatesBatch(rates, np.zeros(1, dtype=int)), [accel], [decel],
                         [jerk], [top], [search])[0]


def pieces_limits(robot: Robot, batch: RatesBatch, accel, decel, jerk, top,
                  search, passing=None, lengths=None, banded=None,
                  shares=None) -> list[PieceLimits]:
    """The limits of pieces whose TCP may use ``accel``, ``decel`` [mm/s^2] and ``jerk``
    [mm/s^3] (the program's, one per piece), their joints the robot's; ``top``: the highest
    feed each may be given [mm/s] (a cap above it costs nothing, so the budgets are taken at
    the lower). All pieces at once: their points concatenated, each bound evaluated on every
    point, then reduced per piece.

    A lower cap leaves more of each limit to the tangential speed changes, so the cap is
    chosen among :data:`SHARES` of the highest one for the shortest time the piece would take
    from rest to rest, L / v + v / (2 A_t) + v / (2 D_t) + A_t / J_t, with v the cap or the
    highest speed its length allows. ``search`` False (a corner path, always passed through
    at the speed of its neighbours): the highest cap. A piece with speed bands (``banded``)
    takes its highest cap; where ``search`` and its path takes a share of a limit, the pair
    of shares of the joints' jerk among :data:`BANDED_SHARES` that plans it fastest from
    rest to rest (:func:`_banded_shares`). (In runs of about
    :data:`POINTS_AT_ONCE` points.) ``passing`` True (a transition at a tangent junction):
    the shares F_ACCEL_PASS, F_JERK_PASS, F_COUPLE_PASS instead, the highest cap. ``lengths``:
    the L of each piece's time estimate [mm] (default: its own length; a piece shortened by the
    transitions at its ends, passed at speed, takes its length before them, so a transition
    does not lower its neighbours' caps). ``banded`` True: the piece's speed bands too, at
    :data:`BAND_SHARES` of the speed its limits are taken at (the S-curve's). ``shares``: per
    piece, None or the pair (F_JERK, F_COUPLE) of each joint's jerk its cap and coupling take
    instead (a quintic piece on a speed ladder, :func:`quintic_ladder`)."""
    passing = [False] * len(search) if passing is None else passing
    lengths = [math.nan] * len(search) if lengths is None else lengths
    banded = [False] * len(search) if banded is None else banded
    shares = [None] * len(search) if shares is None else shares
    runs = batch.runs(POINTS_AT_ONCE)
    if len(runs) > 1:
        given = [list(x) for x in (accel, decel, jerk, top, search, passing, lengths, banded,
                                   shares)]
        return [lim for i, j in runs for lim in _pieces_limits(robot, batch.part(i, j),
                                                                *(x[i:j] for x in given))]
    return _pieces_limits(robot, batch, accel, decel, jerk, top, search, passing, lengths,
                          banded, shares)


def _pieces_limits(robot: Robot, batch: RatesBatch, accel, decel, jerk, top,
                   search, passing, lengths, banded, shares) -> list[PieceLimits]:
    """:func:`pieces_limits` of one run of pieces."""
    starts = batch.starts
    if not len(starts):
        return []
    s = batch.all.s
    counts = np.diff(np.append(starts, len(s)))
    own = np.repeat(np.arange(len(starts)), counts)
    magnitudes = batch.all.magnitudes()
    accel, decel, jerk, top = (np.asarray(x, dtype=float) for x in (accel, decel, jerk, top))
    passing = np.asarray(passing, dtype=bool)
    banded = np.asarray(banded, dtype=bool) & ~passing
    own_time = np.asarray(search, dtype=bool) & ~passing
    search = own_time & ~banded
    chosen = [k for k, pair in enumerate(shares) if pair is not None]
    own_jerk, own_couple = np.full(len(starts), F_JERK), np.full(len(starts), F_COUPLE)
    if chosen:
        own_jerk[chosen], own_couple[chosen] = np.array([shares[k] for k in chosen]).T
    f_couple = np.where(passing, F_COUPLE_PASS, np.where(banded, F_COUPLE_BANDED, own_couple))
    budget = _Budget(robot, *magnitudes, own, starts, accel, decel, jerk, f_couple, banded)
    f_accel = np.where(passing[own], F_ACCEL_PASS, budget.f_accel)
    f_jerk = (np.where(passing, F_JERK_PASS, own_jerk)[own] if passing.any() or chosen
              else F_JERK)
    v, which, first = _lowest_caps(budget, f_accel, f_jerk, len(s))
    v_c = np.minimum(v, top)
    a_t, d_t, j_t = budget.tangential(v_c[own])
    binds = np.isfinite(v_c) & ((a_t < accel) | (d_t < decel) | (j_t < jerk))  # a share taken
    shared = np.flatnonzero(search & binds)
    cap, taken = v.copy(), v_c.copy()            # taken: the speed the limits hold up to
    if shared.size:
        sub = _some_pieces(robot, magnitudes, own, shared, accel, decel, jerk, f_couple)
        tries = v_c[shared] * SHARES[:, None]                # (shares, pieces)
        # the first share is the cap itself, whose budgets are those above
        lower = sub.tangential(tries[1:, sub.own])
        a_k, d_k, j_k = (np.vstack([x[shared], y]) for x, y in zip((a_t, d_t, j_t), lower))
        length = s[starts[shared] + counts[shared] - 1]
        given = np.asarray(lengths, dtype=float)[shared]
        length = np.where(np.isfinite(given), given, length)
        best = _best_cap(tries, length, a_k, d_k, j_k)
        cols = np.arange(shared.size)
        a_t[shared], d_t[shared], j_t[shared] = a_k[best, cols], d_k[best, cols], j_k[best, cols]
        cap[shared] = np.where(best == 0, v[shared], tries[best, cols])
        taken[shared] = tries[best, cols]
    choose = np.flatnonzero(own_time & banded & binds & (v > 0))
    chosen = {}                  # the pieces that take another pair of shares than the first
    if choose.size:
        length = np.asarray(lengths, dtype=float)[choose]
        length = np.where(np.isfinite(length), length, s[starts[choose] + counts[choose] - 1])
        chosen = _banded_shares(robot, magnitudes, own, starts, choose, accel, decel, jerk, top,
                                length)
    first_pair = banded.copy()
    first_pair[list(chosen)] = False
    bands = _bands(robot, magnitudes, own, accel, decel, jerk, f_couple, taken,
                   (a_t, d_t, j_t), first_pair)
    for k, made in chosen.items():
        v[k], which[k], first[k], a_t[k], d_t[k], j_t[k], bands[k] = made
        cap[k] = v[k]
    kinds = ("speed", "acceleration", "jerk")
    reasons = [f"{group} {kind}" for kind in kinds for group in GROUPS]   # as ``which`` counts
    return [PieceLimits(c, a, d, j, reasons[w] if math.isfinite(highest) else "", at, b)
            for c, a, d, j, w, highest, at, b in zip(cap.tolist(), a_t.tolist(), d_t.tolist(),
                                                      j_t.tolist(), which.tolist(), v.tolist(),
                                                      s[first].tolist(), bands)]


@np.errstate(divide="ignore", invalid="ignore")
def _best_cap(tries, length, a, d, j):
    """Which of the caps ``tries`` [mm/s] (along the first axis; pieces along the rest) plans a
    piece of ``length`` [mm] fastest from rest to rest by the estimate L / v + v / (2 A_t) +
    v / (2 D_t) + A_t / J_t, its tangential limits ``a``, ``d``, ``j`` at each cap and v the cap
    or the highest speed the length allows."""
    speed = np.minimum(tries, np.sqrt(2.0 * length * a * d / (a + d)))
    took = length / speed + speed / (2 * a) + speed / (2 * d) + a / j
    return np.argmin(np.where(np.isfinite(took), took, np.inf), axis=0)


def _lowest_caps(budget: "_Budget", f_accel, f_jerk, n: int):
    """Each piece's cap [mm/s] (the lowest its points allow with no tangential speed change,
    at the shares ``f_accel``, ``f_jerk``), which of the 15 kind x group bounds sets it, and
    the index of the point where it is lowest."""
    starts, own = budget.starts, budget.own
    caps = budget.caps(f_accel, f_jerk).reshape(15, -1)     # (kind x group, N)
    per = np.minimum.reduceat(caps, starts, axis=1)         # (15, P)
    which = np.argmin(per, axis=0)
    v = per[which, np.arange(len(starts))]
    lowest = caps[which[own], np.arange(n)]                  # where along each piece it is lowest
    first = np.minimum.reduceat(np.where(lowest == v[own], np.arange(n), n), starts)
    return v, which, first


def _banded_shares(robot: Robot, magnitudes, own, starts, pick, accel, decel, jerk, top,
                   length) -> dict[int, tuple]:
    """For the banded pieces ``pick`` (whose paths take a share of a limit; lengths ``length``
    [mm]) the pair of :data:`BANDED_SHARES` whose limits plan the piece fastest from rest to
    rest by the S-curve's law (:func:`~scaractl.motion.profiles.climbs.rest_to_rest`): for
    each piece that takes another than the first, by its index, ``(cap, which, first point,
    A_t, D_t, J_t, bands)``. Each pair is tried on :data:`ESTIMATE_POINTS` of each piece's
    points with the bands at :data:`TRIAL_BAND_SHARES`; the one taken is made again on all of
    them, with all bands."""
    from scaractl.motion.profiles.climbs import pieces_rest_to_rest

    tcp = accel[pick], decel[pick], jerk[pick]
    ends = np.append(starts[1:], len(own))
    points = np.concatenate([np.unique(np.linspace(starts[k], ends[k] - 1, ESTIMATE_POINTS)
                                       .round().astype(int)) for k in pick.tolist()])
    few = tuple(m[:, points] for m in magnitudes), np.searchsorted(pick, own[points])
    everywhere = np.arange(len(pick))

    def limits_of(mags, owners, cols, shares):
        """The cap, what sets it, where, and the tangential limits at it of the pieces
        ``cols`` of points ``mags`` (their owners ``owners``) under ``shares``."""
        f_jerk, f_couple = shares
        sub = _some_pieces(robot, mags, owners, cols, *tcp, np.full(len(pick), f_couple))
        v, which, first = _lowest_caps(sub, F_ACCEL_BANDED, f_jerk, sub.m1.shape[1])
        taken = np.minimum(v, top[pick][cols])
        return sub, v, which, first, taken, _compiled_tangential(sub, taken[sub.own])

    times = []
    for shares in BANDED_SHARES:
        sub, _, _, _, taken, limits = limits_of(*few, everywhere, shares)
        pieces, found, kept = _band_rows(sub, taken, limits, *tcp, TRIAL_BAND_SHARES)
        col, band = np.nonzero(kept.T)                       # each piece's, ascending
        counts = np.zeros(len(pick), dtype=np.int64)
        counts[pieces] = kept.sum(axis=0)
        times.append(pieces_rest_to_rest(
            *(np.ascontiguousarray(x, dtype=float) for x in (length, taken, *limits)),
            np.ascontiguousarray(found[:, band, col].T), np.append(0, np.cumsum(counts))))
    times = np.array(times)                                  # (pairs, pieces)
    best = np.zeros(len(pick), dtype=int)
    for i in range(1, len(times)):
        best = np.where(times[i] < times[best, everywhere] * (1 - LADDER_GAIN), i, best)
    out = {}
    for i in np.unique(best[best > 0]).tolist():       # each pair made again where taken
        cols = np.flatnonzero(best == i)
        mine = np.isin(own, pick[cols])
        sub, v, which, first, taken, limits = limits_of(
            tuple(m[:, mine] for m in magnitudes), np.searchsorted(pick, own[mine]), cols,
            BANDED_SHARES[i])
        made = _bands_of(sub, taken, limits, *(x[cols] for x in tcp))
        at = np.flatnonzero(mine)[first]
        for n, col in enumerate(cols.tolist()):
            out[int(pick[col])] = (float(v[n]), int(which[n]), int(at[n]),
                                   *(float(x[n]) for x in limits), made[n])
    return out


def _bands(robot, magnitudes, own, accel, decel, jerk, f_couple, taken, limits,
           banded) -> list[tuple]:
    """The speed bands of each piece (``()`` for those not ``banded``, or whose path leaves
    every limit whole): the tangential limits its points leave at :data:`BAND_SHARES` of
    ``taken`` (the speed its ``limits``, A_t, D_t, J_t, hold up to), ascending, each kept where
    it allows more of a limit than the band above it; none where the lowest band allows at
    most :data:`BAND_GAIN` more than the piece's own limits."""
    out = [()] * len(taken)
    a_t, d_t, j_t = limits
    pick = np.flatnonzero(banded & np.isfinite(taken) & (taken > 0) & (
        (a_t < accel) | (d_t < decel) | (j_t < jerk)))
    if pick.size:
        sub = _some_pieces(robot, magnitudes, own, pick, accel, decel, jerk, f_couple)
        for k, found in zip(pick.tolist(), _bands_of(sub, taken[pick], [x[pick] for x in limits],
                                                     accel[pick], decel[pick], jerk[pick])):
            out[k] = found
    return out


def _bands_of(sub: "_Budget", taken, limits, accel, decel, jerk,
              shares: np.ndarray | None = None) -> list[tuple]:
    """:func:`_bands` of the pieces of ``sub`` (a :class:`_Budget` of them alone), whose
    limits ``limits`` (A_t, D_t, J_t) hold up to ``taken`` [mm/s], their TCP's ``accel``,
    ``decel``, ``jerk``; the bands at ``shares`` of ``taken`` (default :data:`BAND_SHARES`)."""
    out = [()] * len(taken)
    pick, found, kept = _band_rows(sub, taken, limits, accel, decel, jerk, shares)
    for col, k in enumerate(pick.tolist()):
        out[k] = tuple(map(tuple, found[:, kept[:, col], col].T.tolist()))
    return out


def _band_rows(sub: "_Budget", taken, limits, accel, decel, jerk,
               shares: np.ndarray | None = None):
    """:func:`_bands_of` as arrays: the pieces with bands (indices into ``taken``), their
    candidate bands ``found`` (4, bands, pieces: speed, A_t, D_t, J_t) and which are kept
    (bands, pieces)."""
    shares = BAND_SHARES if shares is None else shares
    none = np.zeros(0, dtype=int), np.zeros((4, len(shares), 0)), np.zeros((len(shares), 0), bool)
    if not len(shares):
        return none
    a_t, d_t, j_t = limits
    pick = np.flatnonzero(np.isfinite(taken) & (taken > 0) & (
        (a_t < accel) | (d_t < decel) | (j_t < jerk)))
    if pick.size:       # the lowest band allows most: the pieces where it gains BAND_GAIN
        speeds = np.zeros(len(taken))
        speeds[pick] = taken[pick] * shares[0]
        low = _compiled_tangential(sub, speeds[sub.own])
        gain = np.max([x[pick] / y[pick] for x, y in zip(low, limits)], axis=0)
        pick = pick[gain > 1 + BAND_GAIN]
    if not pick.size:
        return none
    speeds = np.zeros((len(shares), len(taken)))
    speeds[:, pick] = taken[pick] * shares[:, None]                 # (bands, pieces)
    found = np.stack([speeds, *sub.tangential(speeds[:, sub.own], compiled=True)])
    # from the top band down: a band is kept where it allows more of a limit than the kept
    # one above it (the section's own limits above the first); the first band that is not
    # finite and > 0 ends the piece's bands
    found = found[:, :, pick]
    above = np.stack([a_t[pick], d_t[pick], j_t[pick]])
    alive = np.ones(len(pick), dtype=bool)
    kept = np.zeros(found.shape[1:], dtype=bool)
    for b in range(len(shares) - 1, -1, -1):
        alive &= np.all((found[:, b] > 0) & (found[:, b] < math.inf), axis=0)
        kept[b] = alive & np.any(found[1:, b] > above, axis=0)
        above = np.where(kept[b], found[1:, b], above)
    return pick, found, kept


def _compiled_tangential(budget: "_Budget", vc: np.ndarray):
    """:meth:`_Budget.tangential` at one speed per point ``vc`` (N,) by its kernel (the
    speed bands' computations, which load the kernels anyway): A_t, D_t, J_t per piece."""
    return tuple(x[0] for x in budget.tangential(vc[None], compiled=True))


def _some_pieces(robot, magnitudes, own, pick, accel, decel, jerk, f_couple) -> "_Budget":
    """The :class:`_Budget` of the pieces ``pick`` (indices, ascending) alone, from the
    points' ``magnitudes`` (m1, m2, m3, along) and owners ``own`` of a run and its pieces'
    TCP limits and coupling shares."""
    mine = np.isin(own, pick)
    m1, m2, m3, along = (m[:, mine] for m in magnitudes)
    return _Budget(robot, m1, m2, m3, along, np.searchsorted(pick, own[mine]),
                   np.searchsorted(own[mine], pick), accel[pick], decel[pick], jerk[pick],
                   f_couple[pick])


class _Budget:
    """The bounds of concatenated pieces' points: magnitudes (5, N) and the joints' y_ss
    along y_s (4, N) (:meth:`PathRates.magnitudes`), ``own`` (N,) the piece of each point,
    ``starts`` the first point of each piece, the TCP's limits per piece; ``banded`` (per
    piece, None: none) the pieces with speed bands, whose caps give the curvature
    :data:`F_ACCEL_BANDED` of the acceleration."""

    def __init__(self, robot: Robot, m1, m2, m3, along, own, starts, accel, decel, jerk,
                 f_couple, banded=None) -> None:
        self.m1, self.m2, self.m3, self.own, self.starts = m1, m2, m3, own, starts
        # the curvature's part of each joint's acceleration that speeding up (slowing down)
        # adds to: y_ss v^2 where it has the sign of y_s a, a > 0 (a < 0)
        self.up, self.down = np.maximum(along, 0.0), np.maximum(-along, 0.0)
        self.f_couple = f_couple[own]           # each point's piece's share (F_COUPLE...)
        shares = F_ACCEL if banded is None else np.where(banded, F_ACCEL_BANDED, F_ACCEL)
        self.f_accel = np.where(np.isinf(jerk), F_ACCEL_FREE, shares)[own]   # (F_ACCEL...)
        self.accel, self.decel, self.jerk = accel, decel, jerk
        n = m1.shape[1]
        self.a_lim = np.vstack([np.minimum(accel, decel)[own],
                                np.repeat(np.asarray(robot.joint_accel, float)[:, None], n, 1)])
        # a piece without a jerk limit (JERK inf: the trapezoid's, whose acceleration steps by
        # design) leaves its joints' jerk free too
        joint_jerk = np.asarray(robot.joint_jerk, float)[:, None]
        self.j_lim = np.vstack([jerk[own], np.where(np.isinf(jerk)[own], np.inf, joint_jerk)])
        self.v_lim = np.array([math.inf, *robot.joint_speed])[:, None]

    @np.errstate(divide="ignore", invalid="ignore", over="ignore")
    def caps(self, f_accel, f_jerk) -> np.ndarray:
        """(3, 5, N): the speed [mm/s] each point allows each group (TCP, j1..j4) by its
        speed, by its acceleration at the share ``f_accel`` and by its jerk at ``f_jerk`` of
        the limit (shares: a number, or one per point), with no tangential speed change."""
        m1, m2, m3 = self.m1, self.m2, self.m3
        return np.stack([np.where(m1 > 0, self.v_lim / m1, np.inf),
                         np.where(m2 > 0, np.sqrt(f_accel * self.a_lim / m2), np.inf),
                         np.where(m3 > 0, np.cbrt(f_jerk * self.j_lim / m3), np.inf)])

    def point_tangential(self, vc: float):
        """A_t and D_t [mm/s^2] that each point leaves at speed ``vc`` [mm/s] (not reduced per
        piece): the acceleration bounds of :meth:`tangential`, point by point."""
        a_t, d_t, _ = self._accelerations(np.full(self.m1.shape[1], float(vc)))
        return a_t, d_t

    @np.errstate(divide="ignore", invalid="ignore", over="ignore")
    def _accelerations(self, vc: np.ndarray):
        """A_t and D_t (each (..., N)) that each point leaves at its speed ``vc`` (..., N),
        and the coupling 3 |y_ss| v (..., 5, N), the jerk per unit of tangential acceleration.

        The TCP's acceleration parts are orthogonal: A_t^2 + (kappa v^2)^2 <= ACCEL^2. A
        joint's add up, y_s a + y_ss v^2 with signs: over every speed up to ``vc`` and every
        tangential acceleration a in [-D_t, A_t] its extremes are |y_s| A_t + up v^2 and
        |y_s| D_t + down v^2 (``up``, ``down``: the curvature's part along y_s a for a > 0,
        a < 0), each within the joint's limit; where the curvature works against speeding
        up (or slowing down) it leaves that side the whole limit."""
        m1, m2, own = self.m1, self.m2, self.own
        v = vc[..., None, :]                                         # against the groups (5, N)
        normal = m2[0] * vc ** 2
        moves = m1[1:] > 0
        joint = [np.where(moves, (self.a_lim[1:] - part * v ** 2) / m1[1:], np.inf).min(axis=-2)
                 for part in (self.up, self.down)]
        coupling = 3.0 * m2 * v
        couple = np.where(m2 * v > 0, self.f_couple * self.j_lim / coupling,
                          np.inf).min(axis=-2)
        a_t, d_t = (np.minimum(np.minimum(np.sqrt(np.maximum(lim * lim - normal * normal, 0.0)),
                                          np.minimum(side, couple)), lim)
                    for lim, side in zip((self.accel[own], self.decel[own]), joint))
        return a_t, d_t, coupling

    @np.errstate(divide="ignore", invalid="ignore", over="ignore")
    def tangential(self, vc: np.ndarray, compiled: bool = False):
        """A_t, D_t, J_t per piece (each (..., P)) that the points leave at the caps ``vc``
        (..., N), each point its piece's (:meth:`_accelerations`, then the least of each
        piece's points). Leading axes of ``vc``: several sets of caps at once. ``compiled``
        (``vc`` (B, N): many speeds at once, the speed bands): by the kernel
        :func:`~scaractl.motion.tangential.tangential_limits` (numba), the same values."""
        m1, m3, own, starts = self.m1, self.m3, self.own, self.starts
        if compiled:
            from scaractl.motion.tangential import tangential_limits

            # (C-ordered float arrays: one compiled signature, whatever views the budget holds)
            given = (vc, m1, self.m2, m3, self.up, self.down, self.a_lim, self.j_lim,
                     self.f_couple, self.accel[own], self.decel[own], self.jerk)
            return tangential_limits(*(np.ascontiguousarray(x, dtype=float) for x in given),
                                     np.ascontiguousarray(starts, dtype=np.int64))
        low = lambda x: np.minimum.reduceat(x, starts, axis=-1)     # noqa: E731 - per piece
        a_point, d_point, coupling = self._accelerations(vc)
        a_t, d_t = low(a_point), low(d_point)
        v = vc[..., None, :]
        left = self.j_lim - m3 * v ** 3 - coupling * np.maximum(a_t, d_t)[..., None, own]
        j_t = np.minimum(low(np.where(m1 > 0, left / m1, np.inf).min(axis=-2)), self.jerk)
        return a_t, d_t, j_t


def junction_cap(robot: Robot, before: PathRates, after: PathRates, cycle: float,
                 jerk: float) -> tuple[float, str]:
    """The speed [mm/s] at a tangent junction whose curvature (or joint curvature) steps, so
    that the acceleration step v^2 |dy_ss| shows as at most half the jerk limit in one cycle
    of ``cycle`` [s] (the sampled jerk); and what set it ("" if nothing did)."""
    step = np.concatenate([[np.linalg.norm(before.r2[:, -1] - after.r2[:, 0])],
                           np.abs(before.q2[:, -1] - after.q2[:, 0])])
    j_lim = np.array([jerk, *robot.joint_jerk])
    with np.errstate(divide="ignore"):
        caps = np.where(step > 1e-12, np.sqrt(0.5 * j_lim * cycle / step), np.inf)
    k = int(np.argmin(caps))
    return float(caps[k]), (f"{GROUPS[k]} jerk at the curvature step" if np.isfinite(caps[k]) else "")


#: The most rungs of a speed ladder per profile (fewer where the estimate says faster): the
#: trapezoid's ramps meet at any acceleration, so a rung costs it nothing; the quintic's
#: zones take a time in proportion to their speed change where the acceleration bounds them,
#: so its rungs cost little more than the jerk-bound ones' sqrt(6 dv / J). The S-curve's
#: sections meet at zero acceleration (a rung would cost it a ramp's two ends, A / J): its
#: ladders are parts without rungs (:func:`_banded_ladder`), its entry only turns them on.
RUNGS = {"trapezoid": 8, "scurve": 3, "quintic": 8}
#: The profiles whose sections carry speed bands (:func:`pieces_limits`, ``banded``): within
#: each part the limits rise as the speed falls, so their ladders are parts without rungs
#: (cut where the speed limit curve varies), and their pieces take the highest cap (the
#: bands make the climb to it as fast as lower caps' limits would).
BANDED = {"scurve"}
#: The ratios by which a banded ladder's parts may let the speed limit curve vary (each tried,
#: the fastest taken).
BANDED_RATIOS = (2.0, 1.5, 1.25)
#: The trapezoid's rungs above the top c (where the speed limit curve lets it go faster):
#: each this factor above the one before.
RUNG_RATIO = 1.05
#: No rung shorter than this [mm].
RUNG_LENGTH = 0.5
#: The points of a piece its ladder's estimate is taken on, at most.
ESTIMATE_POINTS = 65
#: A ladder is used where its estimate is at least this share faster than one cap.
LADDER_GAIN = 0.002
#: Between its rungs a ladder's piece is cut where the speed its points allow varies by more
#: than this ratio within a part (the trapezoid's; the others' :data:`CURVE_RATIO`) ...
PART_RATIO = 1.2
CURVE_RATIO = 1.5
#: ... into parts of at least this length [mm].
PART_LENGTH = 5.0


@dataclass(frozen=True)
class Ladder:
    """The parts of a piece that starts or ends slow: ``cuts`` [mm along it] between
    parts whose speed caps are ``caps`` [mm/s] (one more than the cuts); ``top``: the cap
    the piece cruises at (the others are rungs on the way up or down)."""

    cuts: tuple[float, ...]
    caps: tuple[float, ...]
    top: float


def _point_caps(budget: "_Budget", f_jerk: float = F_JERK) -> np.ndarray:
    """The highest speed [mm/s] at each point with no tangential speed change: every group's
    speed, acceleration and jerk at the shares F_ACCEL (F_ACCEL_FREE, F_ACCEL_BANDED),
    ``f_jerk`` (the speed limit curve at share 1)."""
    return budget.caps(budget.f_accel, f_jerk).min(axis=(0, 1))


def worth_a_ladder(robot: Robot, batch: RatesBatch, accel, decel, jerk, top,
                   banded=None) -> np.ndarray:
    """For each piece of ``batch`` (with its TCP limits and highest feed, one each), whether a
    ladder may save time: not where its tangential limits hardly fall between rest and its
    highest cap and its speed limit curve is flat (a slow feed, whose ACCEL and DECEL hold
    everywhere). All pieces at once, before :func:`ladder` looks at each."""
    starts = batch.starts
    if not len(starts):
        return np.zeros(0, dtype=bool)
    budget = _batch_budget(robot, batch, accel, decel, jerk, banded)
    own, top = budget.own, np.asarray(top, dtype=float)
    caps = _point_caps(budget)
    highest = np.minimum(np.minimum.reduceat(caps, starts), top)
    peak = np.minimum(np.maximum.reduceat(caps, starts), top)
    rest = budget.tangential(np.zeros(len(caps)))
    cruise = budget.tangential(np.where(np.isfinite(highest), highest, 0.0)[own])
    falls = ((cruise[0] < rest[0] * (1 - LADDER_GAIN)) | (cruise[1] < rest[1] * (1 - LADDER_GAIN)))
    return np.isfinite(highest) & (highest > 0) & (falls | (peak > PART_RATIO * highest))


@np.errstate(divide="ignore", invalid="ignore", over="ignore")
def ladder(robot: Robot, rates: PathRates, accel: float, decel: float, jerk: float, top: float,
           profile: str, ends: tuple[float | None, float | None],
           k: tuple[float, float] = (1.0, 1.0), length: float | None = None,
           shares: tuple[float, float] = (F_JERK, F_COUPLE)) -> Ladder | None:
    """A speed ladder for a piece that starts at the speed ``ends[0]`` [mm/s] (0: at rest; a
    corner path's cap) and ends at ``ends[1]`` (None: passed at the cruise speed of the pieces
    beside it, no ladder there), or None where one cap for the whole piece is as fast.

    What a joint's or the TCP's acceleration leaves to the tangential one falls with the speed
    (A_t = (A - |y_ss| v^2) / |y_s|, the tool's curvature ...): one cap for the whole piece
    takes A_t at the cruise speed all the way from rest. A ladder cuts the stretch from a slow
    end into rungs of caps c sqrt(k / K), k = 1..K (those above the end's speed; the
    trapezoid's on above c, :data:`RUNG_RATIO` apart, as far as the speed limit curve goes),
    each as long as its speed change takes at the least A_t of the points it covers
    (:func:`_rungs`), so the speed rises at what the limits allow at each speed, as the
    time-optimal motion does, in steps. The top c (among :data:`SHARES` of the highest cap)
    and K on each side (up to :data:`RUNGS`) are those of the shortest estimated time end to
    end: per rung dv / A_t for the trapezoid, dv / A_t + A_t / J_t for the S-curve,
    max(2 dv / (k A_t), sqrt(6 dv / J_t)) for the quintic zones (``k``: k1, k2), the cruise at
    c between. Between the rungs the piece is cut where the speed limit curve (the highest
    speed each point allows, at the top's share) varies (:func:`part_cuts`), each part capped
    at the curve's lowest on it. ``length``: the piece's [mm] (default: its points' last s).
    ``shares``: of each joint's jerk, the cruise's and the coupling's (not under speed bands,
    :func:`_banded_ladder`)."""
    m1, m2, m3, along = rates.magnitudes()
    n = m1.shape[1]
    L = float(rates.s[-1]) if length is None else length
    own, starts = np.zeros(n, dtype=int), np.zeros(1, dtype=int)
    f_jerk, f_couple = (F_JERK, F_COUPLE) if profile in BANDED else shares
    budget = _Budget(robot, m1, m2, m3, along, own, starts, np.array([accel]), np.array([decel]),
                     np.array([jerk]), np.array([f_couple]), np.array([profile in BANDED]))
    point_caps = _point_caps(budget, f_jerk)
    highest = min(top, float(np.min(point_caps)))
    if not math.isfinite(highest) or highest <= 0:
        return None
    most = RUNGS.get(profile, 1)
    if most <= 1:
        return None
    if profile in BANDED:
        return _banded_ladder(robot, (m1, m2, m3, along), rates.s, np.minimum(top, point_caps),
                              (accel, decel, jerk), ends, L)
    tops = highest * SHARES
    # the estimate on at most ESTIMATE_POINTS of the points (it only chooses c and K; each
    # part's limits are taken on all of its own)
    pick = np.unique(np.linspace(0, n - 1, min(n, ESTIMATE_POINTS)).astype(int))
    rough = _Budget(robot, m1[:, pick], m2[:, pick], m3[:, pick], along[:, pick], own[pick], starts,
                    np.array([accel]), np.array([decel]), np.array([jerk]), np.array([f_couple]))
    # per side and number of rungs K: the time its rungs take and the path they run (tops,)
    took = {side: [] for side in (0, 1) if ends[side] is not None}
    every = [tops[:, None] * np.sqrt(np.arange(1, K + 1) / K)[None, :]    # (tops, K) per K
             for K in range(1, most + 1)]
    flat = np.concatenate([x.reshape(-1) for x in every])                 # (all at once)
    limits = [x[..., 0] for x in rough.tangential(np.repeat(flat[:, None], len(pick), axis=1))]
    first = np.cumsum([0] + [x.size for x in every])
    for K in range(1, most + 1):
        levels = every[K - 1]
        a_t, d_t, j_t = (x[first[K - 1]:first[K]].reshape(levels.shape) for x in limits)
        below = np.concatenate([np.zeros((len(tops), 1)), levels[:, :-1]], axis=1)
        for side in took:
            lim = a_t if side == 0 else d_t
            lo, hi = np.maximum(below, ends[side]), np.maximum(levels, ends[side])
            T = np.where(lim > 0, _rung_times(profile, hi - lo, lim, j_t, k[side],
                                              (accel, decel)[side]), np.inf)
            took[side].append((T.sum(axis=1), (T * (hi + lo) / 2).sum(axis=1)))

    def estimate(counts):
        """The estimated time from end to end at each top with ``counts`` rungs a side (an
        int, or one per top)."""
        time, run = L / tops, np.zeros(len(tops))
        for side, K in counts.items():
            T, R = (np.stack(x)[np.asarray(K) - 1, np.arange(len(tops))]
                    for x in zip(*took[side]))
            time, run = time + T - R / tops, run + R
        return np.where((run <= L) & np.isfinite(time), time, np.inf)

    single = float(np.min(estimate({side: np.ones(len(tops), dtype=int) for side in took})))
    # each side its own count: the one that saves most at each top (the sides add up)
    counts = {side: np.argmin(np.stack([T - R / tops for T, R in took[side]]), axis=0) + 1
              for side in took}
    chosen = estimate(counts)
    i = int(np.argmin(chosen))
    rungs = {side: int(c[i]) for side, c in counts.items()}
    if not chosen[i] < single * (1 - LADDER_GAIN) or all(K == 1 for K in rungs.values()):
        return None
    c = float(tops[i])
    share = c / highest
    # the speed each point allows at the top's share (the speed limit curve) ...
    curve = np.minimum(top, share * point_caps)
    free = profile == "trapezoid"            # parts cost it nothing: rungs above c too
    s = rates.s
    reach = np.full(len(s), np.inf)      # the rung each point is on, from the ends
    rung_cuts = []
    peak = float(np.max(curve))
    for side, K in rungs.items():
        # the levels of the rungs: c sqrt(k / K), for the trapezoid on above c as far as the
        # curve goes, each RUNG_RATIO above the one before
        levels = c * np.sqrt(np.arange(1, K + 1) / K)
        if free and peak > c * RUNG_RATIO:
            steps = int(math.log(peak / c) / math.log(RUNG_RATIO))
            above = c * RUNG_RATIO ** np.arange(1, steps + 1)
            levels = np.concatenate([levels, above[above < peak * (1 - 1e-9)]])
        if K > 1 or len(levels) > 1:
            on, at = _rungs(budget, s, levels, profile, side, k[side], (accel, decel)[side],
                            ends[side])
            reach = np.minimum(reach, on)
            rung_cuts += at
    # between the rungs, parts where the curve varies: for the trapezoid finely; a part's
    # ends cost the others a ramp's ends, so for them only where it varies much
    cuts = _spaced(s, sorted({*rung_cuts, *part_cuts(s, curve, top, part_ratio(profile),
                                                      PART_LENGTH)}))
    if not cuts:
        return None
    edges = [s[0], *cuts, s[-1]]
    caps = []
    for a, b in zip(edges, edges[1:]):
        mine = (s >= a) & (s <= b)
        inner = (s > a) & (s < b)         # a rung's cap from its own points (not its ends')
        caps.append(min(float(np.max(reach[inner if inner.any() else mine])),
                        float(np.min(curve[mine]))))
    parts = _merged(cuts, caps)
    return None if parts is None else Ladder(*parts, c)


def _banded_ladder(robot: Robot, magnitudes, s: np.ndarray, curve: np.ndarray, tcp, ends,
                   length: float) -> Ladder | None:
    """The ladder of a piece under a profile with speed bands (:data:`BANDED`): no rungs (its
    bands raise the limits at low speeds within each part), the parts where its speed limit
    ``curve`` [mm/s] at ``s`` [mm] varies by more than a ratio (each of :data:`BANDED_RATIOS`
    tried), each capped at the curve's lowest on it: the cut whose parts, planned one after
    the other from the speed ``ends[0]`` to ``ends[1]`` (None: passed at speed, at the end
    part's cap), take least time, where that is less than one cap for the piece takes (each
    part's own section planned, its limits and bands from its points; a part's ends cost a
    ramp's two ends, which one cap does not pay)."""
    one = None
    best = (math.inf, None)
    for ratio in BANDED_RATIOS:
        parts = _lowest_parts(s, curve, _spaced(s, part_cuts(s, curve, math.inf, ratio,
                                                             PART_LENGTH)))
        if parts is None:
            continue
        if one is None:
            one = _chain_time(robot, magnitudes, s, [s[0], length], [min(parts[1])], tcp, ends)
        took = _chain_time(robot, magnitudes, s, [s[0], *parts[0], length], parts[1], tcp, ends)
        best = min(best, (took, parts), key=lambda x: x[0])
    if best[1] is None or not best[0] < one * (1 - LADDER_GAIN):
        return None
    cuts, caps = best[1]
    return Ladder(cuts, caps, min(caps))


def ladder_time(robot: Robot, rates: PathRates, found: Ladder, accel: float, decel: float,
                jerk: float, length: float) -> float:
    """The time [s] of an S-curve piece of ``length`` [mm] from rest to rest on its speed
    ladder ``found`` (:func:`_chain_time`, as :func:`_banded_ladder` judges it)."""
    return _chain_time(robot, rates.magnitudes(), rates.s, [rates.s[0], *found.cuts, length],
                       list(found.caps), (accel, decel, jerk), (0.0, 0.0))


def _chain_time(robot: Robot, magnitudes, s: np.ndarray, edges: list[float],
                caps: list[float], tcp, ends) -> float:
    """The time [s] of the parts of a piece between ``edges`` [mm], capped at ``caps``
    [mm/s], planned one after the other by the S-curve's law (the look-ahead's passes in
    small: the highest exit speed of each part, then each part's own plan), each part's limits
    and speed bands those of its points ``s`` (rates ``magnitudes``) at its cap, the TCP's
    ``tcp`` (ACCEL, DECEL, JERK)."""
    from scaractl.motion.profiles.scurve import SCurve     # (ruckig: where a ladder is tried)
    from scaractl.motion.profiles.section import Limits

    m1, m2, m3, along = magnitudes
    n = len(caps)
    own = np.clip(np.searchsorted(np.asarray(edges[1:-1]), s, side="right"), 0, n - 1)
    starts = np.searchsorted(own, np.arange(n))
    given = [np.full(n, float(x)) for x in tcp]
    share = np.full(n, F_COUPLE_BANDED)
    budget = _Budget(robot, m1, m2, m3, along, own, starts, *given, share)
    cap = np.asarray(caps, dtype=float)
    tangential = budget.tangential(cap[own])
    bands = _bands_of(budget, cap, tangential, *given)
    limits = [Limits(a, d, j, bands=b) for a, d, j, b in zip(*(x.tolist() for x in tangential),
                                                               bands)]
    return _planned_time(SCurve(), np.diff(edges).tolist(), caps, limits, ends)


def _planned_time(law, lengths: list[float], caps: list[float], limits: list, ends) -> float:
    """The time [s] of parts of ``lengths`` [mm] and ``caps`` [mm/s] under their section
    ``limits``, planned one after the other by ``law`` from the speed ``ends[0]`` to
    ``ends[1]`` (None: passed at the end part's cap): the look-ahead's passes in small, the
    highest exit speed of each part, then each part's own plan; inf where one does not fit."""
    n = len(caps)
    exits, nxt = [0.0] * n, caps[-1] if ends[1] is None else ends[1]
    for k in range(n - 1, -1, -1):
        exits[k] = min(nxt, caps[k])
        nxt = min(caps[k], caps[k - 1] if k else math.inf,
                  law.max_entry(exits[k], lengths[k], limits[k]))
    v, time = min(nxt, caps[0] if ends[0] is None else ends[0]), 0.0
    for k in range(n):
        out = min(exits[k], law.max_exit(v, lengths[k], limits[k]))
        planned = law.plan(lengths[k], v, 0.0, max(caps[k], out), out, limits[k])
        if planned is None:
            return math.inf
        time, v = time + sum(T for T, _ in planned), out
    return time


def quintic_ladder(robot: Robot, rates: PathRates, accel: float, decel: float, jerk: float,
                   top: float, ends: tuple[float | None, float | None], k: tuple[float, float],
                   length: float) -> tuple[tuple[float, float], Ladder | None]:
    """The pair of :data:`QUINTIC_SHARES` and the :func:`ladder` under it that plan a quintic
    piece fastest from the speed ``ends[0]`` to ``ends[1]`` by the zones' own law
    (:func:`_quintic_time`): the first pair unless another is :data:`LADDER_GAIN` faster."""
    first = best = None
    for shares in QUINTIC_SHARES:
        found = ladder(robot, rates, accel, decel, jerk, top, "quintic", ends, k, length, shares)
        took = _quintic_time(robot, rates, found, accel, decel, jerk, top, ends, k, length,
                             shares)
        if first is None:
            first = best = (took, shares, found)
        elif took < min(best[0], first[0] * (1 - LADDER_GAIN)):
            best = (took, shares, found)
    return best[1], best[2]


def quintic_ladder_time(robot: Robot, rates: PathRates, found: Ladder | None, accel: float,
                        decel: float, jerk: float, top: float, k: tuple[float, float],
                        length: float, shares: tuple[float, float]) -> float:
    """The time [s] of a quintic piece of ``length`` [mm] from rest to rest on its speed
    ladder ``found`` under the jerk ``shares`` (:func:`_quintic_time`, as
    :func:`quintic_ladder` judges it)."""
    return _quintic_time(robot, rates, found, accel, decel, jerk, top, (0.0, 0.0), k, length,
                         shares)


def _quintic_time(robot: Robot, rates: PathRates, found: Ladder | None, accel: float,
                  decel: float, jerk: float, top: float, ends, k: tuple[float, float],
                  length: float, shares: tuple[float, float]) -> float:
    """The time [s] of a quintic piece on the ladder ``found`` (None: one cap, the best of
    :data:`SHARES` of its highest, as :func:`pieces_limits` chooses it) under the jerk
    ``shares``: its parts' limits at their caps from their points, their zones' factors from
    the program's ``accel``, ``decel`` (``k``: k1, k2), planned one after the other."""
    from scaractl.motion.profiles.quintic import Quintic
    from scaractl.motion.profiles.section import Limits

    m1, m2, m3, along = rates.magnitudes()
    s = rates.s
    if found is None:           # the cap :func:`pieces_limits` takes: the same estimate
        one = _Budget(robot, m1, m2, m3, along, np.zeros(len(s), dtype=int),
                      np.zeros(1, dtype=int), np.array([accel]), np.array([decel]),
                      np.array([jerk]), np.array([shares[1]]))
        highest = min(top, float(np.min(_point_caps(one, shares[0]))))
        if not 0 < highest < math.inf:
            return math.inf
        tries = highest * SHARES
        a, d, j = (x[:, 0] for x in one.tangential(np.repeat(tries[:, None], len(s), axis=1)))
        cap = float(tries[int(_best_cap(tries, length, a, d, j))])
        found = Ladder((), (cap,), cap)
    edges = [0.0, *found.cuts, length]
    n = len(found.caps)
    own = np.clip(np.searchsorted(np.asarray(edges[1:-1]), s, side="right"), 0, n - 1)
    starts = np.searchsorted(own, np.arange(n))
    budget = _Budget(robot, m1, m2, m3, along, own, starts, np.full(n, float(accel)),
                     np.full(n, float(decel)), np.full(n, float(jerk)), np.full(n, shares[1]))
    cap = np.asarray(found.caps, dtype=float)
    a_t, d_t, j_t = (x.tolist() for x in budget.tangential(cap[own]))
    if not all(0 < x < math.inf for x in (*a_t, *d_t, *j_t)):
        return math.inf
    limits = [Limits(a, d, min(j, jerk), zone_factor(k[0], accel, a), zone_factor(k[1], decel, d),
                     robot.zone_jerk) for a, d, j in zip(a_t, d_t, j_t)]
    return _planned_time(Quintic(), np.diff(edges).tolist(), list(found.caps), limits, ends)


#: A corner path (ZONE) is cut where its speed limit curve varies by more than a ratio within
#: a part, into parts of at least a length [mm] (:func:`corner_ladder`): profile -> (ratio,
#: length). The trapezoid's finely (its parts meet at any acceleration, so they cost it
#: nothing, and the curvature that binds a corner falls steeply from its middle: on the
#: 100 mm square of ``bench --toppra`` these take 1.10x TOPP-RA's time, 1.2 and 1 mm 1.13x);
#: the others' as their pieces' (:data:`CURVE_RATIO`), 1 mm.
CORNER_PARTS = {"trapezoid": (1.05, 0.25)}
CORNER_PART_LENGTH = 1.0


def corner_parts(profile: str) -> tuple[float, float]:
    """The ratio and the least length [mm] of a corner path's parts under ``profile``
    (:data:`CORNER_PARTS`)."""
    return CORNER_PARTS.get(profile, (CURVE_RATIO, CORNER_PART_LENGTH))


@np.errstate(divide="ignore", invalid="ignore", over="ignore")
def speed_limit_curves(robot: Robot, batch: RatesBatch, accel, decel, jerk, top,
                       banded=None) -> np.ndarray:
    """The speed limit curve of every point of ``batch`` (N,) [mm/s]: the highest speed it
    allows with no tangential speed change (:func:`_point_caps`), at most its piece's ``top``
    (TCP limits and highest feed: one each per piece; ``banded``: which have speed bands), all
    pieces in one pass."""
    budget = _batch_budget(robot, batch, accel, decel, jerk, banded)
    return np.minimum(_point_caps(budget), np.asarray(top, dtype=float)[budget.own])


def _batch_budget(robot: Robot, batch: RatesBatch, accel, decel, jerk,
                  banded=None) -> "_Budget":
    """The :class:`_Budget` of every point of ``batch`` under its piece's TCP limits (one
    each) and the coupling share F_COUPLE (``banded``: which pieces have speed bands, their
    cap's share of the acceleration F_ACCEL_BANDED)."""
    starts = batch.starts
    m1, m2, m3, along = batch.all.magnitudes()
    own = np.repeat(np.arange(len(starts)), np.diff(np.append(starts, m1.shape[1])))
    accel, decel, jerk = (np.asarray(x, dtype=float) for x in (accel, decel, jerk))
    return _Budget(robot, m1, m2, m3, along, own, starts, accel, decel, jerk,
                   np.full(len(starts), F_COUPLE),
                   None if banded is None else np.asarray(banded, dtype=bool))


def part_ratio(profile: str) -> float:
    """How much a part's speed limit curve may vary: :data:`PART_RATIO` for the trapezoid
    (parts cost it nothing), :data:`CURVE_RATIO` for the others."""
    return PART_RATIO if profile == "trapezoid" else CURVE_RATIO


def corner_ladder(s: np.ndarray, curve: np.ndarray, profile: str) -> Ladder | None:
    """The parts of a corner path whose speed limit curve ``curve`` [mm/s] at its points
    ``s`` [mm] (:func:`speed_limit_curves`) varies by more than the profile's ratio
    (:func:`corner_parts`): cut where it does (:func:`part_cuts`, parts of at least the
    profile's length), each capped at the curve's lowest on it, so the corner slows
    only where its curvature needs it and the pieces beside it meet it at its ends' caps. A
    corner path has no rungs: the result's ``top`` is its lowest cap, the corner's as one
    piece. None where one cap fits."""
    ratio, length = corner_parts(profile)
    if not (np.all(np.isfinite(curve)) and 0 < np.min(curve) and
            np.max(curve) > ratio * np.min(curve)):
        return None
    parts = _lowest_parts(s, curve, part_cuts(s, curve, math.inf, ratio, length))
    return None if parts is None else Ladder(*parts, min(parts[1]))


def _spaced(s: np.ndarray, found: list[float]) -> list[float]:
    """The cuts of ``found`` [mm, ascending] at least :data:`RUNG_LENGTH` after the one before
    (or the start ``s[0]``) and before the end ``s[-1]``."""
    cuts = []
    for x in found:
        if x - (cuts[-1] if cuts else s[0]) >= RUNG_LENGTH and s[-1] - x >= RUNG_LENGTH:
            cuts.append(x)
    return cuts


def _lowest_parts(s: np.ndarray, curve: np.ndarray, cuts: list[float]
                  ) -> tuple[tuple, tuple] | None:
    """The parts between ``cuts`` [mm], each capped at the lowest of ``curve`` [mm/s] at its
    points ``s`` (:func:`_merged`); None without a cut."""
    if not cuts:
        return None
    edges = [s[0], *cuts, s[-1]]
    return _merged(cuts, [float(np.min(curve[(s >= a) & (s <= b)]))
                          for a, b in zip(edges, edges[1:])])


def _merged(cuts: list[float], caps: list[float]) -> tuple[tuple, tuple] | None:
    """``cuts`` [mm] and the ``caps`` [mm/s] of the parts between them (one more), without
    the cuts between parts of equal caps; None if no cut is left."""
    keep = [k for k in range(len(cuts)) if caps[k] != caps[k + 1]]
    if not keep:
        return None
    return tuple(cuts[k] for k in keep), tuple([caps[k] for k in keep] + [caps[-1]])


def _rungs(budget: "_Budget", s: np.ndarray, levels: np.ndarray, profile: str, side: int,
           k: float, written: float, speed: float) -> tuple[np.ndarray, list[float]]:
    """The cap of the rung each point at ``s`` [mm] is on, and where the rungs end [mm],
    climbing ``levels`` [mm/s] (those above ``speed``) from ``speed`` at the start (``side``
    0) or the end (1): each rung as long as its speed change takes at the least tangential
    acceleration (deceleration) of the points it covers at its cap (J_t: the piece's at that
    cap); past the last, inf."""
    n = len(s)
    order = np.arange(n) if side == 0 else np.arange(n)[::-1]
    dist = np.abs(s[order] - s[order[0]])
    j_t = budget.tangential(np.repeat(levels[:, None], n, axis=1))[2][:, 0]
    # each point's A_t (D_t) at each level, all levels at once (:meth:`_Budget.point_tangential`)
    points = budget._accelerations(np.repeat(levels[:-1, None], n, axis=1))[side]
    out = np.full(n, np.inf)                 # past the rungs: the speed limit curve's
    cuts = []
    at, v0, start = 0, speed, 0.0
    for i, (v1, jerk) in enumerate(zip(levels[:-1].tolist(), j_t[:-1].tolist())):
        if v1 <= v0:
            continue
        lim = points[i][order][at:]
        run = _rung_times(profile, v1 - v0, np.minimum.accumulate(lim), jerk, k,
                          written) * (v0 + v1) / 2
        fits = dist[at:] - start >= run - 1e-12
        if not fits.any():
            out[order[at:]] = v1
            return out, cuts
        need = at + int(np.argmax(fits))
        start += float(run[need - at])      # where the rung ends: within its last step
        cuts.append(float(s[order[0]] + start if side == 0 else s[order[0]] - start))
        out[order[at:need + 1]] = v1
        at, v0 = need, v1
    return out, cuts


@np.errstate(divide="ignore", invalid="ignore")
def _rung_times(profile: str, dv, accel, jerk, k: float, written: float):
    """The estimated time of speed changes ``dv`` [mm/s] at ``accel`` [mm/s^2] and ``jerk``
    [mm/s^3] under each profile [s]; the quintic's zones at the factor ``k`` of the
    program's ``written`` ACCEL or DECEL (:func:`~scaractl.motion.profiles.quintic.zone_factor`)."""
    if profile == "trapezoid":
        return dv / accel
    if profile == "scurve":
        return np.where(dv >= accel ** 2 / jerk, dv / accel + accel / jerk, 2 * np.sqrt(dv / jerk))
    return np.maximum(2 * dv / (zone_factor(k, written, accel) * accel), np.sqrt(6 * dv / jerk))


def part_cuts(s: np.ndarray, caps: np.ndarray, top: float, ratio: float = PART_RATIO,
              least: float = PART_LENGTH) -> list[float]:
    """Where to cut a stretch of path [mm along it] so that in each part the speed its points
    allow (``caps`` [mm/s] at ``s``, none above ``top``) varies by at most ``ratio``, each part
    at least ``least`` long (the last one too: it joins the one before if shorter)."""
    if len(s) < 2:
        return []
    v = np.minimum(caps, top)
    cuts, lo, hi, start = [], v[0], v[0], s[0]
    for k in range(1, len(s)):
        lo, hi = min(lo, v[k]), max(hi, v[k])
        if hi > ratio * lo and s[k - 1] - start >= least:
            cuts.append(float(s[k - 1]))
            start, lo, hi = s[k - 1], min(v[k - 1], v[k]), max(v[k - 1], v[k])
    while cuts and s[-1] - cuts[-1] < least:
        cuts.pop()
    return cuts


@np.errstate(divide="ignore", invalid="ignore", over="ignore")
def point_limits(robot: Robot, batch: RatesBatch, accel, decel) -> list:
    """The limits at the points of each piece of ``batch`` whose TCP may use ``accel`` and
    ``decel`` [mm/s^2] (one each per piece; no jerk limit: the trapezoid's):
    :class:`~scaractl.motion.profiles.pointwise.PointLimits`, each joint held within
    SPEED_SHARE and ACCEL_SHARE of its limits."""
    from scaractl.motion.profiles.pointwise import ACCEL_SHARE, SPEED_SHARE, PointLimits

    a = batch.all
    starts = batch.starts
    stops = np.append(starts[1:], len(a.s))
    own = np.repeat(np.arange(len(starts)), stops - starts)
    accel, decel = (np.asarray(x, dtype=float) for x in (accel, decel))
    joint_accel = ACCEL_SHARE * np.asarray(robot.joint_accel, float)[:, None]
    joint_speed = SPEED_SHARE * np.asarray(robot.joint_speed, float)[:, None]
    m1, m2, _, along = a.magnitudes()
    kappa, m1, m2 = m2[0], m1[1:], m2[1:]           # the TCP's curvature; the joints'
    moves = m1 > 0
    c = np.where(moves, joint_accel / m1, np.inf)
    b = np.where(moves, along / m1, 0.0)
    bounds = np.vstack([np.where(kappa > 0, np.minimum(accel, decel)[own] / kappa, np.inf),
                        np.where(moves, (joint_speed / m1) ** 2, np.inf),
                        np.where(m2 > 0, joint_accel / m2, np.inf)])       # (9, N): x_max
    which = np.argmin(bounds, axis=0)
    x_max = bounds[which, np.arange(len(which))]
    reasons = ["TCP acceleration", *(f"{j} speed" for j in JOINTS),
               *(f"{j} acceleration" for j in JOINTS)]
    out = []
    for k, (lo, hi) in enumerate(zip(starts.tolist(), stops.tolist())):
        low = lo + int(np.argmin(x_max[lo:hi]))       # what holds it where it allows least
        out.append(PointLimits(a.s[lo:hi] - a.s[lo], x_max[lo:hi], c[:, lo:hi], b[:, lo:hi],
                               kappa[lo:hi], float(accel[k]), float(decel[k]),
                               reasons[which[low]] if np.isfinite(x_max[low]) else ""))
    return out
