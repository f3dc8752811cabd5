"""A whole motion: speed sections in a row, look-ahead across them, timed feed changes.

:func:`plan_motion` chooses the entry and exit speed of every section by a backward and a
forward pass with each profile's own distance law, so that no later junction cap is ever
overshot (O(number of sections)), builds each section's profile, and applies the feed
changes of ``SPEED v AT t`` at exactly their time, from whatever state the motion is in.
"""

from __future__ import annotations

from dataclasses import dataclass
import numpy as np

from scaractl.errors import PlanningError
from scaractl.motion.profiles.profile import Profile, derivative_coefficients, horner, shift
from scaractl.motion.profiles import scurve
from scaractl.motion.profiles.quintic import Quintic, start_zone, zone
from scaractl.motion.profiles.scurve import SCurve
from scaractl.motion.profiles.section import LimitArrays, SpeedSection
from scaractl.motion.profiles.trapezoid import Trapezoid, ramp

LAWS = {"trapezoid": Trapezoid(), "quintic": Quintic(), "scurve": SCurve()}


@dataclass(frozen=True)
class TimedFeed:
    """At program time ``time`` [s] the feed of feed-following sections becomes ``feed`` [mm/s]."""

    time: float
    feed: float


@dataclass(frozen=True)
class Stop:
    """At program time ``time`` [s] the arm stops along its path and waits for a :class:`Go`:
    with the profile's own speed change (a pause), or ``fast``, as fast as the limits allow
    (jerk-limited; an abort)."""

    time: float
    fast: bool = False


@dataclass(frozen=True)
class Go:
    """At program time ``time`` [s] a stopped motion resumes from where it stands."""

    time: float


@dataclass(frozen=True)
class Plan:
    """The speed plan of a motion: one profile over all sections, in program time."""

    profile: Profile
    sections: tuple[SpeedSection, ...]
    feed_changes: tuple[TimedFeed, ...] = ()
    #: the speed each section was entered at by the last pass over it [mm/s] (what
    #: :func:`replan_end` goes on from)
    entry: np.ndarray | None = None

    @property
    def duration(self) -> float:
        return self.profile.duration

    def section_times(self) -> np.ndarray:
        """(n_sections, 2): start and end time of each section [s]."""
        p = self.profile
        n = len(self.sections)
        start = np.full(n, np.nan)
        end = np.full(n, np.nan)
        # a section's pieces are contiguous and in order: their count gives where they are
        counts = np.bincount(p.section, minlength=n)[:n]
        last = np.cumsum(counts)
        first = last - counts
        has = counts > 0
        start[has] = p.breaks[first[has]]
        end[has] = p.breaks[last[has]]
        return np.stack([start, end], axis=1)


def _piece_jerk(c: np.ndarray, T: float) -> float:
    j = derivative_coefficients(c, 3)
    ts = np.linspace(0.0, T, 9)
    return float(np.max(np.abs(horner(np.broadcast_to(j, (9, 3)), ts))))


@dataclass(frozen=True)
class _Pieces:
    """A run of polynomial pieces: the section each moves, its duration, its coefficients."""

    section: np.ndarray
    T: np.ndarray
    coeffs: np.ndarray

    @classmethod
    def of(cls, pieces) -> "_Pieces":
        """From ``(section, T, coeffs)`` tuples."""
        if not pieces:
            return cls(np.zeros(0, int), np.zeros(0), np.zeros((0, 6)))
        return cls(np.array([p[0] for p in pieces], dtype=int), np.array([p[1] for p in pieces]),
                   np.array([p[2] for p in pieces], dtype=float).reshape(-1, 6))

    @classmethod
    def join(cls, runs) -> "_Pieces":
        runs = [r for r in runs if len(r.T)]
        if not runs:
            return cls.of([])
        return cls(np.concatenate([r.section for r in runs]), np.concatenate([r.T for r in runs]),
                   np.concatenate([r.coeffs for r in runs]))

    def __getitem__(self, index) -> "_Pieces":
        return _Pieces(self.section[index], self.T[index], self.coeffs[index])

    def tuples(self) -> list:
        return list(zip(self.section.tolist(), self.T.tolist(), self.coeffs))

    def leading(self, j: int) -> int:
        """How many pieces at the start move section ``j`` (a section's pieces are contiguous)."""
        mine = self.section == j
        return len(mine) if mine.all() else int(np.argmin(mine))


class _Planner:
    def __init__(self, sections, caps) -> None:
        self.sections = sections
        self.caps = caps
        self.n = len(sections)
        self.lengths = np.array([s.length for s in sections], dtype=float)
        self.limits = LimitArrays.of([s.limits for s in sections])
        self.laws = [LAWS[s.profile] for s in sections]
        self.moving = [s.dwell == 0 and s.length > 0 for s in sections]
        self.entry = np.zeros(self.n)
        #: id(chain) -> the pieces of its plan in force (:meth:`chain_plan`)
        self.chained: dict[int, _Pieces] = {}
        #: id(chain) of the chains planned on their sections' own limits: their sweep found
        #: no motion under the feed in force (a feed of a few mm/s, whose sweep would take
        #: more steps than it may), from their start or from where a resume found the arm
        self.unchained: set[int] = set()

    def linked(self, j: int) -> bool:
        """Whether section ``j`` moves in its chain's plan."""
        chain = self.sections[j].chain
        return chain is not None and id(chain) not in self.unchained

    def chain_plan(self, feeds, j: int, s_loc: float, v0: float = 0.0,
                   a0: float = 0.0) -> "_Pieces | None":
        """The motion of the chain that section ``j`` is in, from (``s_loc`` along it, ``v0``,
        ``a0``) to rest at the chain's end, under the feed in force at the chain's first
        section (:class:`~scaractl.motion.profiles.chain_points.ChainPoints`): from now on its
        plan in force; None where its points leave no motion from there."""
        sec = self.sections[j]
        first = j - sec.link
        found = sec.chain.plan(sec.link, s_loc, feeds[first], v0, a0)
        if found is None:
            return None
        links, T, c = found
        run = self.chained[id(sec.chain)] = _Pieces(links + first, T, c)
        return run

    def settle(self, feeds, i: int, s_loc: float, v0: float, a0: float, head) -> tuple:
        """The chains' plans from section ``i`` (at ``s_loc``, ``v0``, ``a0``; ``i`` = -1:
        none is under way) on: the one section ``i`` is in made from its state (unless it
        goes on as it was: ``head``), the later ones from rest at their start under the feed
        now in force (a feed change before a chain begins is its feed); a chain whose sweep
        finds no motion from rest planned on its sections' own limits. Returns the feeds
        (those sections' at their own caps), and False where the chain under way has no
        motion from its moving state (a feed change: it goes on)."""
        under_way = i >= 0 and head is None and self.moving[i] and self.linked(i)
        if under_way and self.chain_plan(feeds, i, s_loc, v0, a0) is None:
            if v0 != 0.0 or a0 != 0.0:
                return feeds, False
            self.unchained.add(id(self.sections[i].chain))
        for j in range(max(i + 1, 0), self.n):
            sec = self.sections[j]
            if sec.chain is not None and sec.link == 0 and id(sec.chain) not in self.unchained:
                if self.chain_plan(feeds, j, 0.0) is None:
                    self.unchained.add(id(sec.chain))
        if self.unchained:
            feeds = [min(f, s.speed_cap) if s.chain is not None and id(s.chain) in self.unchained
                     else f for f, s in zip(feeds, self.sections)]
        return feeds, True

    def chain_pieces(self, j: int) -> "_Pieces":
        """Section ``j``'s pieces in the plan in force of its chain (:meth:`settle`)."""
        run = self.chained[id(self.sections[j].chain)]
        return run[run.section == j]

    def chain_exit(self, j: int) -> float:
        """The speed [mm/s] at the end of chain section ``j`` in its chain's plan in force."""
        if self.sections[j].chain_end:
            return 0.0
        after = self.chain_pieces(j + 1)
        return float(after.coeffs[0, 1]) if len(after.T) else 0.0

    def forward(self, later, v_in: float, exit_cap) -> tuple[np.ndarray, np.ndarray]:
        """The entry and exit speeds of the moving sections ``later`` (the first entered at
        ``v_in``; ``exit_cap``: the backward pass's), in one forward pass."""
        v_start, v_end = np.zeros(len(later)), np.zeros(len(later))
        for k, j in enumerate(later):
            if self.linked(j):               # (its plan's speed where the next begins)
                v_out = self.chain_exit(j)
            else:
                v_out = self._exit_speed(j, v_in, self.sections[j].length, exit_cap[j])
            v_start[k], v_end[k] = v_in, v_out
            v_in = v_out
        return v_start, v_end

    def speeds(self, feeds, i, length_i):
        """Backward pass: the highest exit speed of each section from ``i`` on."""
        n, secs, caps, laws = self.n, self.sections, self.caps, self.laws
        exit_cap = np.zeros(n)
        nxt = caps[n]
        for j in range(n - 1, i - 1, -1):
            exit_cap[j] = cap = min(nxt, feeds[j])
            length = length_i if j == i else secs[j].length
            entry = min(feeds[j], laws[j].max_entry(cap, length, secs[j].limits))
            if j > 0:
                nxt = min(caps[j], entry, feeds[j - 1])
        return exit_cap

    def plan_from(self, feeds, i, s_loc, v0, a0, jerk_ref, head=None, ceiling=0.0):
        """The pieces (a :class:`_Pieces`) from a state inside section ``i`` to the end;
        ``None`` if section ``i`` cannot be planned from that state."""
        feeds, moves = self.settle(feeds, i, s_loc, v0, a0, head)
        if not moves:
            return None
        length_i = self.sections[i].length - s_loc
        exit_cap = self.speeds(feeds, i, length_i)
        first, v_in = self._first(feeds, i, s_loc, v0, a0, jerk_ref, head, ceiling, exit_cap)
        if first is None:
            return None
        # the sections after i start from rest acceleration: their exit speeds in one forward
        # pass, then their pieces by each law's batch planner
        later = [j for j in range(i + 1, self.n) if self.moving[j]]
        v_start, v_end = self.forward(later, v_in, exit_cap)
        self.entry[later] = v_start
        runs = [first] + self._later(feeds, i, later, v_start, v_end)
        return _Pieces.join(runs)

    def _first(self, feeds, i, s_loc, v0, a0, jerk_ref, head, ceiling, exit_cap):
        """Section ``i`` from its state: (its pieces, its exit speed), or (None, 0)."""
        sec, law = self.sections[i], self.laws[i]
        length = sec.length - s_loc
        if head is not None and sec.dwell > 0:      # a WAIT or a timed motion goes on as it was
            return _Pieces.of([(i, T, c) for T, c in head]), 0.0
        if self.moving[i] and self.linked(i):
            # a chain's plan goes on as it was (``head``: a feed change its points leave no
            # motion for holds to its end), or as :meth:`settle` made it from the state
            run = (_Pieces.of([(i, T, c) for T, c in head]) if head is not None
                   else self.chain_pieces(i))
            return run, self.chain_exit(i)
        if head is not None:
            # the section keeps its plan, unless that now runs too fast into what follows
            T, c = head[-1]
            v_out = float(horner(derivative_coefficients(c, 1)[None], np.array([T]))[0])
            pieces = None
            if v_out > exit_cap[i] * (1 + 1e-9) + 1e-9:
                target = max(exit_cap[i], law.min_exit(v0, length, sec.limits) if a0 == 0 else 0.0)
                pieces = law.plan(length, v0, a0, feeds[i], target, sec.limits, s0=s_loc,
                                  jerk_ref=jerk_ref, ceiling=ceiling)
                if pieces is not None:
                    v_out = target
            return _Pieces.of([(i, T, c) for T, c in (head if pieces is None else pieces)]), v_out
        if not self.moving[i]:
            return _Pieces.of([(i, sec.dwell - s_loc, _still(sec, s_loc))]
                              if sec.dwell > s_loc else []), 0.0 if sec.timed else v0
        v_out = self._exit_speed(i, v0, length, exit_cap[i], braking=a0 == 0)
        pieces = law.plan(length, v0, a0, max(feeds[i], v_out), v_out, sec.limits, s0=s_loc,
                          jerk_ref=jerk_ref, ceiling=ceiling)
        if pieces is None:
            return None, 0.0
        return _Pieces.of([(i, T, c) for T, c in pieces]), v_out

    def _exit_speed(self, j, v_in, length, cap, braking=True) -> float:
        """The exit speed of section ``j`` entered at ``v_in`` with ``length`` to go: the cap,
        or what accelerating allows. A late feed change may leave too little room to brake to
        the cap: then as low as braking allows (``braking``: from rest acceleration), and the
        next section goes on braking (the caps were met by the plan before the change)."""
        sec, law = self.sections[j], self.laws[j]
        v_out = min(cap, law.max_exit(v_in, length, sec.limits))
        if not braking or v_out >= v_in:       # never below the entry speed: v_in >= lowest
            return v_out
        within = v_out * (1 + 1e-9) + 1e-9
        lowest = law.min_exit(v_in, length, sec.limits, above=within)
        return lowest if lowest > within else v_out

    def _later(self, feeds, i, later, v_start, v_end) -> list[_Pieces]:
        """The pieces of the sections after ``i``: the moving ones ``later`` (from rest
        acceleration, speeds given) and the dwells."""
        secs, laws = self.sections, self.laws
        index = np.array(later, dtype=int)
        cruise = np.array([max(feeds[j], v) for j, v in zip(later, v_end)]) if later else np.zeros(0)
        runs = []
        pointwise = np.array([secs[j].limits.points is not None for j in later], dtype=bool)
        chained = np.array([self.linked(j) for j in later], dtype=bool)
        runs += [self.chain_pieces(later[k]) for k in np.flatnonzero(chained).tolist()]
        for law in {id(laws[j]): laws[j] for j in later}.values():
            mine = np.array([laws[j] is law for j in later], dtype=bool) & ~chained
            # (a section with limits at points is planned on its own)
            batched = mine & ~pointwise if hasattr(law, "plan_batch") else np.zeros_like(mine)
            mine &= ~batched
            idx = index[batched]
            if batched.any():
                try:
                    owner, T, c = law.plan_batch(self.lengths[idx], v_start[batched],
                                                 cruise[batched], v_end[batched],
                                                 self.limits[idx])
                except ValueError as error:
                    k = int(error.args[0])
                    raise self._cannot(int(idx[k]), v_start[batched][k],
                                       v_end[batched][k]) from None
                runs.append(_Pieces(idx[owner], T, c))
            pieces = []
            for k in np.flatnonzero(mine):
                j = later[k]
                points = secs[j].limits.points
                if points is not None and law is LAWS["trapezoid"]:     # (as arrays)
                    planned = points.plan(v_start[k], cruise[k], v_end[k])
                    if planned is None:
                        raise self._cannot(j, v_start[k], v_end[k])
                    runs.append(_Pieces(np.full(len(planned[0]), j), *planned))
                    continue
                planned = law.plan(secs[j].length, v_start[k], 0.0, cruise[k], v_end[k],
                                   secs[j].limits)
                if planned is None:
                    raise self._cannot(j, v_start[k], v_end[k])
                pieces += [(j, T, c) for T, c in planned]
            runs.append(_Pieces.of(pieces))
        # dwells, and the sections of several laws, back in program order
        dwell = [(j, secs[j].dwell, _still(secs[j])) for j in range(i + 1, self.n)
                 if secs[j].dwell > 0]
        both = _Pieces.join(runs + [_Pieces.of(dwell)])
        order = np.argsort(both.section, kind="stable")
        return [both[order]]

    def brake(self, tentative: "_Pieces", j: int, s_loc: float, v: float, a: float,
              fast: bool, jerk_ref: float) -> tuple[list, int, float]:
        """Stop from (section ``j``, ``s_loc``, ``v``, ``a``), where ``tentative`` is the plan
        from there on: the pieces, and where the arm stands (section, s). A stop that does not
        fit in the section follows the plan to the section's end and brakes in the next
        (sections end with zero acceleration)."""
        out, cut = [], 0
        while True:
            sec = self.sections[j]
            if sec.timed:     # a timed motion is stopped before it (plan_motion defers a stop
                return out, j, s_loc                # inside one to its end)
            if abs(v) <= 1e-12 and abs(a) <= 1e-9 * sec.limits.accel:
                return out, j, s_loc
            if self.linked(j):
                return self.chain_stop(tentative[cut:], out, j, s_loc, v, a)
            if sec.profile == "trapezoid" and sec.limits.points is not None:
                # (the hardest stop its points allow, fast or not: beyond its own limits'
                # speed they are all there is)
                pieces = sec.limits.points.tail(sec.length - s_loc).stop_pieces(v, s_loc)
            elif sec.profile in ("scurve", "quintic") and sec.limits.points is not None:
                # (the stop the sweep keeps safe from each of its states; the zones': the
                # shorter of a zone to rest and the sweep's stop from where it is, else from
                # the end of its zone or cruise)
                pieces = sec.limits.points.stop_pieces(sec.length - s_loc, v, a, s_loc)
            elif fast or sec.profile == "scurve":
                pieces = scurve.brake(s_loc, v, a, sec.limits)
            elif sec.profile == "trapezoid":
                pieces = [ramp(s_loc, v, -sec.limits.decel, v / sec.limits.decel)]
            elif abs(a) > 1e-9 * sec.limits.accel:
                zone_ = start_zone(s_loc, v, a, 0.0, sec.limits, jerk_ref)
                pieces = [zone_] if zone_ is not None else scurve.brake(s_loc, v, a, sec.limits)
            else:
                pieces = [zone(s_loc, v, 0.0, sec.limits)]
            if pieces is not None:         # (None: it does not stop within the section)
                T, c = pieces[-1] if pieces else (0.0, np.array([s_loc, 0, 0, 0, 0, 0]))
                end = float(horner(np.asarray(c, float)[None], np.array([T]))[0])
                if end <= sec.length + 1e-9:
                    return out + [(j, T, c) for T, c in pieces], j, min(end, sec.length)
            # follow the plan to the end of section j, then brake in the next
            rest = tentative[cut:]
            stop = rest.leading(j)
            out += rest[:stop].tuples()
            cut += stop
            if cut >= len(tentative.T):
                return out, j, sec.length
            j, s_loc, a = int(tentative.section[cut]), 0.0, 0.0
            v = float(tentative.coeffs[cut][1])
            jerk_ref = 0.0

    def chain_stop(self, rest: "_Pieces", out: list, j: int, s_loc: float, v: float,
                   a: float) -> tuple[list, int, float]:
        """:meth:`brake` inside a chain (section ``j``; ``rest``: the plan from there on): the
        stop its sweep keeps safe from the state, across its sections where it must, else
        the plan to the chain's end (at rest there)."""
        sec = self.sections[j]
        first = j - sec.link
        found = sec.chain.stop(sec.link, s_loc, v, a)
        if found is not None:
            links, T, c = found
            run = _Pieces(links + first, T, c)
            last = int(run.section[-1])
            end = float(horner(run.coeffs[-1:], run.T[-1:])[0])
            return out + run.tuples(), last, min(end, self.sections[last].length)
        last = first + len(sec.chain.offsets) - 2
        ahead = int(np.count_nonzero(rest.section <= last))
        return out + rest[:ahead].tuples(), last, self.sections[last].length

    def _cannot(self, j, v_in, v_out) -> PlanningError:
        return PlanningError(f"cannot go from {v_in:.6g} to {v_out:.6g} mm/s within "
                             f"{self.sections[j].length:.6g} mm under its limits", j)


def _still(section: SpeedSection, s_loc: float = 0.0) -> np.ndarray:
    """The coefficients of a section that takes time without moving along a path: a WAIT
    stands at 0, a timed motion's position is its time (from ``s_loc`` on)."""
    return np.array([s_loc, 1.0, 0, 0, 0, 0]) if section.timed else np.zeros(6)


def _defer(stop: Stop, tentative: "_Pieces", ends: np.ndarray, sections) -> Stop:
    """``stop``, or where it takes effect when it falls inside a timed motion (a JUMP, MOVJs
    blended in time): at that motion's end, where it is at rest (its joints move on their
    own profiles; it is not braked along)."""
    k = int(np.searchsorted(ends, stop.time, side="right"))
    if k == len(ends) or not sections[int(tentative.section[k])].timed:
        return stop
    section = sections[int(tentative.section[k])]
    if stop.time <= ends[k] - tentative.T[k] and not section.flying:
        return stop                               # at its start: it stops before it
    while True:                                   # to the end of the blended chain
        last = k + tentative[k:].leading(int(tentative.section[k])) - 1
        k = last + 1
        if k == len(ends) or not sections[int(tentative.section[k])].flying:
            return Stop(float(ends[last]), stop.fast)


def plan_motion(sections, caps=None, feed_changes=(), stops=()) -> Plan:
    """Plan sections in a row.

    ``caps``: shape (n+1,), the speed allowed at each junction [mm/s] (``caps[0]`` at the
    start, ``caps[n]`` at the end; both 0 for a motion that starts and ends at rest).
    ``feed_changes``: :class:`TimedFeed` s, in any order. ``stops``: :class:`Stop` and
    :class:`Go` events (the online interpolator's pause, abort and resume); a motion that is
    stopped at its last event ends there. A stop inside a timed motion (a JUMP) takes effect
    at its end; a resume before then goes on without stopping.
    """
    sections = tuple(sections)
    n = len(sections)
    caps = np.zeros(n + 1) if caps is None else np.asarray(caps, dtype=float).copy()
    if caps.shape != (n + 1,):
        raise ValueError(f"caps must have shape ({n + 1},), got {caps.shape}")
    caps[0] = caps[-1] = 0.0
    changes = sorted(feed_changes, key=lambda c: c.time)
    events = sorted([*changes, *stops], key=lambda e: (e.time, isinstance(e, TimedFeed)))
    if n == 0:
        return Plan(Profile(np.zeros(1), np.zeros((0, 6)), np.zeros(0, dtype=int)), sections)
    planner = _Planner(sections, caps)
    override: float | None = None
    committed: list[_Pieces] = []

    def feeds_now():
        return [s.cruise(override) if s.follows_feed_changes and override is not None
                else s.cruise() for s in sections]

    i, s_loc, v, a, jref, head, fallback, t_now = 0, 0.0, 0.0, 0.0, 0.0, None, None, 0.0
    ceiling = 0.0
    halted = deferred = False
    waits = False        # halted before a WAIT not begun: it runs after the go
    for event in events + [None]:
        if halted:
            if isinstance(event, Go) and event.time < t_now and deferred:
                event = Go(t_now)               # resumed before a deferred stop took effect
            if isinstance(event, Go) and event.time >= t_now:
                if event.time > t_now:      # standing still until the resume
                    committed.append(_Pieces.of([(i, event.time - t_now, (s_loc, 0, 0, 0, 0, 0))]))
                # stopped at the section's end (a WAIT the stop came inside ends there; one
                # it ran into, braking along the plan to the move's end, is still to come)
                if s_loc >= sections[i].length - 1e-12 and not waits:
                    if i + 1 == n:
                        continue                            # ... of the motion: nothing to resume
                    i, s_loc = i + 1, 0.0
                t_now, halted, head, fallback, jref, ceiling = event.time, False, None, None, 0.0, 0.0
            elif isinstance(event, TimedFeed):
                override = event.feed
            if event is None:
                break
            continue
        if isinstance(event, Go):
            continue
        tentative = planner.plan_from(feeds_now(), i, s_loc, v, a, jref, head, ceiling)
        if tentative is None:   # the remaining length cannot honour the change: keep the old plan
            if fallback is None:
                raise PlanningError("the motion cannot be planned from rest under its limits", i)
            tentative = planner.plan_from(feeds_now(), i, s_loc, v, a, jref, fallback)
        if event is None:
            committed.append(tentative)
            break
        ends = t_now + np.cumsum(tentative.T)
        if isinstance(event, Stop):
            stop, event = event, _defer(event, tentative, ends, sections)
            deferred = event is not stop
        te = event.time
        cut = int(np.searchsorted(ends, te, side="right"))   # the piece in force at te
        if cut == len(ends):    # this event and all later ones come after the end of motion
            committed.append(tentative)
            break
        committed.append(tentative[:cut])
        j, T, c = int(tentative.section[cut]), float(tentative.T[cut]), tentative.coeffs[cut]
        tau = te - (ends[cut] - T)
        if tau > 0:
            committed.append(_Pieces.of([(j, tau, c)]))
        rest = shift(c, tau)
        s_loc, v, a = float(rest[0]), float(rest[1]), float(2 * rest[2])
        jref = _piece_jerk(c, T)
        if isinstance(event, Stop):
            remaining = _Pieces.join([_Pieces.of([(j, T - tau, rest)]), tentative[cut + 1:]])
            pieces, i, s_loc = planner.brake(remaining, j, s_loc, v, a, event.fast, jref)
            # the stop ran into a WAIT (the sections in a row end at rest there), or came at
            # its very start: none of it has run
            waits = sections[i].dwell > 0 and (i != j or not _ran(committed, j))
            stopping = _Pieces.of(pieces)
            committed.append(stopping)
            t_now, v, a, halted = te + float(stopping.T.sum()), 0.0, 0.0, True
            continue
        after = tentative[cut + 1:]
        stop = after.leading(j)
        fallback = [(T - tau, rest)] + list(zip(after.T[:stop].tolist(), after.coeffs[:stop]))
        sec = sections[j]
        i, t_now = j, te
        # (a section at its points under the S-curve or the quintic goes on as planned: its
        # states are safe for its own plan, not for another feed; the change holds after it)
        swept = sec.limits.points is not None and sec.profile in ("scurve", "quintic")
        head = None if (sec.follows_feed_changes and sec.dwell == 0 and not swept) else fallback
        ceiling = feeds_now()[j]          # the feed in force before the change
        override = event.feed

    pieces = _Pieces.join(committed)
    breaks = np.concatenate([[0.0], np.cumsum(pieces.T)])
    return Plan(Profile(breaks, pieces.coeffs, pieces.section), sections,
                tuple(TimedFeed(c.time, c.feed) for c in changes), planner.entry)


def _ran(committed: list, j: int) -> bool:
    """Whether the last of the ``committed`` pieces is section ``j``'s and lasts (a section's
    pieces are a run, in order: whether some of ``j`` has run)."""
    last = next((r for r in reversed(committed) if len(r.T)), None)
    return last is not None and int(last.section[-1]) == j and float(last.T[-1]) > 0


def _feed(section, override: float | None) -> float:
    """A section's cruise speed with the feed ``override`` of the last feed change [mm/s]."""
    return section.cruise(override) if section.follows_feed_changes and override is not None \
        else section.cruise()


def _feeds(sections, override: float | None) -> list[float]:
    return [_feed(s, override) for s in sections]


def exit_caps(sections, caps, override: float | None = None) -> np.ndarray:
    """The highest exit speed of each section by the backward pass of :func:`plan_motion`
    over all of them (the feed ``override`` in force) [mm/s]: what :func:`replan_end` compares
    its own with."""
    sections = tuple(sections)
    n = len(sections)
    if n == 0:
        return np.zeros(0)
    caps = np.asarray(caps, dtype=float).copy()
    caps[0] = caps[-1] = 0.0
    planner = _Planner(sections, caps)
    return planner.speeds(_feeds(sections, override), 0, sections[0].length)


@dataclass(frozen=True)
class Replanned:
    """A plan made again from section ``first`` on (:func:`replan_end`); ``exits``: the exit
    speed caps of all sections; ``bounded``: the window ended the look-ahead before the
    exit speeds stopped changing (the plan before it is slower than a whole plan's)."""

    plan: Plan
    first: int
    exits: np.ndarray
    bounded: bool


def replan_end(old: Plan, old_exits: np.ndarray, sections, caps, changed: int,
               override: float | None = None, not_before: float = -np.inf,
               window: int = 256) -> Replanned | None:
    """``old`` (the plan of the first sections) planned on over ``sections``, whose first
    ``changed`` are ``old``'s (and the caps before junction ``changed`` too): the look-ahead
    of an online queue.

    The backward pass runs from the new end until the exit speed of a section no longer
    changes (``old_exits``: the old ones); from the section after it on the plan is made
    again, from the speed ``old`` has there; before it, ``old`` is kept as it is. That is
    :func:`plan_motion`'s plan of all sections. A change that reaches back more than
    ``window`` sections is cut there, where the old speed lets the new sections be planned
    (``bounded``): the plan before is ``old``'s, which brakes for the old end earlier than a
    whole plan would (it is slower there, within every limit). ``override``: the feed of the
    last feed change; events (feed changes, stops) at ``not_before`` [s] or later, or a
    change reaching back to them, need the whole plan: None.
    """
    sections = tuple(sections)
    n = len(sections)
    caps = np.asarray(caps, dtype=float).copy()
    caps[0] = caps[-1] = 0.0
    def feed(j):
        return _feed(sections[j], override)

    prof = old.profile

    def entry_speed(j):
        """The speed at the start of section j in ``old``, and when that is [s]."""
        k = int(np.searchsorted(prof.section, j, side="left"))
        if k == 0:
            return 0.0, 0.0
        if old.entry is not None and j < len(old.entry):
            return float(old.entry[j]), float(prof.breaks[k])
        c, T = prof.coeffs[k - 1], prof.breaks[k] - prof.breaks[k - 1]
        v = float(horner(derivative_coefficients(c, 1)[None], np.array([T]))[0])
        return v, float(prof.breaks[k])

    exits = np.zeros(n)
    nxt, first, bounded = caps[n], 0, False
    for j in range(n - 1, -1, -1):
        sec = sections[j]
        f = feed(j)
        cap = min(nxt, f)
        if j < changed and (cap == old_exits[j] or n - 1 - j >= window):
            v_in, at = entry_speed(j + 1)
            if at <= not_before:
                return None
            if cap == old_exits[j] or v_in <= nxt * (1 + 1e-12):
                first, bounded = j + 1, cap != old_exits[j]
                break
        exits[j] = cap
        entry = min(f, LAWS[sec.profile].max_entry(cap, sec.length, sec.limits))
        if j > 0:
            nxt = min(caps[j], entry, feed(j - 1))
    else:                        # the whole plan is made again: as plan_motion makes it (its
        if np.isfinite(not_before):      # first section by the law's own planner, not the
            return None                  # batch one: the same pieces to the last bit)
        return Replanned(plan_motion(sections, caps), 0, exits, False)
    if first < n and sections[first].chain is not None and sections[first].link > 0:
        # (a chain is planned whole: from its first section, entered at rest)
        back = first - sections[first].link
        exits[back:first] = old_exits[back:first]
        first = back
        v_in, at = entry_speed(first)
        if at <= not_before:
            return None
    tail = sections[first:]
    planner = _Planner(tail, caps[first:])
    tail_feeds, _ = planner.settle([feed(j) for j in range(first, n)], -1, 0.0, 0.0, 0.0, None)
    if planner.unchained:        # (a chain on its sections' own limits: the whole plan)
        return None
    later = [k for k in range(len(tail)) if planner.moving[k]]
    v_start, v_end = planner.forward(later, v_in, exits[first:])
    planner.entry[later] = v_start
    try:
        (run,) = planner._later(tail_feeds, -1, later, v_start, v_end)
    except PlanningError as error:
        raise PlanningError(str(error), first + error.section) from None
    keep = int(np.searchsorted(prof.section, first, side="left"))
    # the breaks summed on from the old ones as plan_motion sums them, one after the other
    breaks = np.concatenate([prof.breaks[:keep], np.cumsum(np.concatenate(
        [prof.breaks[keep:keep + 1], run.T]))])
    profile = Profile(breaks, np.concatenate([prof.coeffs[:keep], run.coeffs]),
                      np.concatenate([prof.section[:keep], run.section + first]))
    entries = np.concatenate([old.entry[:first] if old.entry is not None else np.zeros(first),
                              planner.entry])
    return Replanned(Plan(profile, sections, old.feed_changes, entries), first,
                     np.concatenate([old_exits[:first], exits[first:]]), bounded)
