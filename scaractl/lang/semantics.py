"""AST -> :class:`~scaractl.lang.moves.Program`: names, units and modal settings resolved.

Every problem found is collected, so that one run reports all independent mistakes.
Values the user wrote are checked against their ranges and never clamped.
"""

from __future__ import annotations

import difflib
import math
from dataclasses import dataclass

from scaractl.errors import Diagnostic, ProgramError, Span
from scaractl.kinematics.robot import Robot
from scaractl.lang import ast
from scaractl.lang import units as u
from scaractl.lang.moves import HANDS, PROFILES, FeedChange, Move, Pose, Program

DEFAULT_CYCLE = 0.002       # [s]
MAX_CYCLE = 1.0             # [s]
MIN_CYCLE = 1e-5            # [s]: 10 us, below any servo drive's period

_CARTESIAN_AXES = (("x", u.LENGTH), ("y", u.LENGTH), ("z", u.LENGTH), ("phi", u.ANGLE))
_JOINT_AXES = (("j1", u.ANGLE), ("j2", u.ANGLE), ("j3", u.LENGTH), ("j4", u.ANGLE))


def _written(what: str, text: str) -> str:
    """A value as the program states it: ``ACC=1e308``, ``ACCEL 1e308``, ``x = 1e12``."""
    if what.endswith("="):
        return what + text
    return f"{what} = {text}" if what.islower() else f"{what} {text}"


class _Invalid(Exception):
    """One value could not be resolved; its diagnostic is already recorded."""


@dataclass
class _Modal:
    cycle: float
    profile: str
    accel: float
    decel: float
    jerk: float
    feed: float
    joint_speed: float
    hand: str | None
    zone: float


class _Resolver:
    def __init__(self, robot: Robot) -> None:
        self.robot = robot
        self.diagnostics: list[Diagnostic] = []
        self.points: dict[str, Pose] = {}
        self.point_lines: dict[str, int] = {}
        self.later_points: dict[str, int] = {}

    # -- values ------------------------------------------------------------------------------

    def error(self, span: Span | None, message: str, hint: str | None = None) -> _Invalid:
        self.diagnostics.append(Diagnostic(message, span, hint))
        return _Invalid()

    def value(self, q: ast.Quantity, kind: u.Kind, what: str) -> float:
        """``q`` in the internal unit of ``kind``; errors name the quantity and the units."""
        unit = q.unit or kind.default
        if unit not in kind.factors:
            raise self.error(q.span, f"{what} is a {kind.name}: unit '{q.unit}' does not fit",
                             f"{what} accepts {kind.accepts()} (a bare number is {kind.default})")
        if not math.isfinite(q.value):
            raise self.error(q.span, f"{what} must be a finite number, got {q.text!r}")
        v = q.value * kind.factors[unit]
        if not abs(v) <= kind.largest:
            raise self.error(q.span, f"{_written(what, q.text)} is beyond any arm: allowed "
                             f"magnitudes are up to {kind.largest:g} {kind.default}")
        return v

    def positive(self, q: ast.Quantity, kind: u.Kind, what: str) -> float:
        """A value that must be > 0: within ``kind``'s range (a tiny positive value too is an
        error: it would make a motion of endless duration)."""
        v = self.value(q, kind, what)
        if v <= 0:
            raise self.error(q.span, f"{what} must be > 0 {kind.default}, got {q.text}")
        if v < kind.smallest:
            raise self.error(q.span, f"{_written(what, q.text)} is too small: allowed "
                             f"{kind.range_text()}", "a motion this slow would never end")
        return v

    def share(self, q: ast.Quantity, what: str) -> float:
        v = self.value(q, u.PERCENT, what)
        if not 0 < v <= 1:
            raise self.error(q.span, f"{what} must be in (0, 100] %, got {q.text}",
                             "a share of each joint's speed limit")
        if v < u.PERCENT.smallest:
            raise self.error(q.span, f"{_written(what, q.text)} is too small: allowed "
                             f"[{u.PERCENT.smallest * 100:g}, 100] %",
                             "a motion this slow would never end")
        return v

    def zone(self, q: ast.Quantity, what: str) -> float:
        v = self.value(q, u.LENGTH, what)
        if v < 0:
            raise self.error(q.span, f"{what} must be >= 0 mm, got {q.text}",
                             "0 stops exactly at corners that are not tangent")
        return v

    def word(self, value, choices: tuple[str, ...], what: str) -> str:
        if not isinstance(value, ast.Word):  # pragma: no cover - the grammar gives a word
            raise self.error(value.span, f"{what} expects one of {', '.join(choices)}")
        text = value.text.lower()
        if text not in choices:
            close = difflib.get_close_matches(text, choices, n=1, cutoff=0.5)
            raise self.error(value.span, f"unknown {what} {value.text!r}",
                             (f"did you mean {close[0]}? " if close else "")
                             + f"({what} is one of: {', '.join(choices)})")
        return text

    # -- targets -----------------------------------------------------------------------------

    def pose(self, target: ast.Target) -> Pose:
        if isinstance(target, ast.PointRef):
            key = target.name.upper()
            if key in self.points:
                p = self.points[key]
                return Pose(p.frame, p.values, target.span, p.name)
            defined = ", ".join(p.name for p in self.points.values()) or "none"
            close = difflib.get_close_matches(key, list(self.points), n=1, cutoff=0.5)
            if key in self.later_points:
                hint = f"{target.name} is defined later, at line {self.later_points[key]}"
            else:
                hint = f"did you mean {self.points[close[0]].name}?" if close else None
            raise self.error(target.span, f"unknown point '{target.name}' (defined: {defined})", hint)
        joint = isinstance(target, ast.JointLiteral)
        axes = _JOINT_AXES if joint else _CARTESIAN_AXES
        form = "J(j1, j2, j3, j4)" if joint else "(x, y, z, phi)"
        if len(target.values) != 4:
            raise self.error(target.span,
                             f"a {'joint' if joint else 'Cartesian'} point needs 4 values {form}, "
                             f"got {len(target.values)}")
        values, bad = [], False
        for q, (axis, kind) in zip(target.values, axes):
            try:
                values.append(self.value(q, kind, axis))
            except _Invalid:
                bad = True
        if bad:
            raise _Invalid()
        return Pose("joint" if joint else "cartesian", tuple(values), target.span)

    # -- the pass ----------------------------------------------------------------------------

    def run(self, program: ast.ProgramAst) -> Program:
        robot = self.robot
        modal = _Modal(DEFAULT_CYCLE, "quintic", robot.accel, robot.decel, robot.jerk,
                       robot.speed, 1.0, None, 0.0)
        start: Pose | None = None
        moves: list[Move] = []
        changes: list[FeedChange] = []
        for st in program.statements:
            if isinstance(st, ast.PointDef):
                self.later_points.setdefault(st.name.upper(), st.span.line)
        for st in program.statements:
            try:
                if isinstance(st, ast.PointDef):
                    self.define(st)
                elif isinstance(st, ast.Setting):
                    if st.name == "CYCLE" and moves:
                        raise self.error(st.span, "CYCLE must come before the first motion",
                                         "a stream has one interpolation period")
                    if st.name == "START":
                        if moves or start is not None:
                            raise self.error(st.span, "START must come once, before the first motion")
                        start = self.pose(st.value)
                        continue
                    change = self.setting(st, modal)
                    if change is not None:
                        changes.append(change)
                else:
                    moves.append(self.motion(st, modal))
            except _Invalid:
                continue
        if self.diagnostics:
            raise ProgramError(self.diagnostics)
        home = Pose("joint", robot.home, None, "home")
        changes.sort(key=lambda c: c.time)
        return Program(tuple(moves), tuple(changes), start or home, modal.cycle,
                       {p.name: p for p in self.points.values()})

    def define(self, st: ast.PointDef) -> None:
        key = st.name.upper()
        if key in self.points:
            raise self.error(st.name_span, f"point '{st.name}' is already defined",
                             f"first defined at line {self.point_lines[key]}")
        pose = self.pose(st.target)
        self.points[key] = Pose(pose.frame, pose.values, st.span, st.name)
        self.point_lines[key] = st.span.line

    def setting(self, st: ast.Setting, modal: _Modal) -> FeedChange | None:
        name, v = st.name, st.value
        if name == "CYCLE":
            cycle = self.value(v, u.TIME, "CYCLE")
            if not MIN_CYCLE <= cycle <= MAX_CYCLE:
                raise self.error(v.span, f"CYCLE must be in [{MIN_CYCLE * 1e6:g} us, "
                                 f"{MAX_CYCLE:g} s], got {v.text}")
            modal.cycle = cycle
        elif name == "PROFILE":
            modal.profile = self.word(v, PROFILES, "profile")
        elif name == "ACCEL":
            modal.accel = self.positive(v, u.ACCELERATION, "ACCEL")
        elif name == "DECEL":
            modal.decel = self.positive(v, u.ACCELERATION, "DECEL")
        elif name == "JERK":
            modal.jerk = self.positive(v, u.JERK, "JERK")
        elif name == "SPEED":
            feed = self.positive(v, u.SPEED, "SPEED")
            if st.at is None:
                modal.feed = feed
                return None
            at = self.value(st.at, u.TIME, "SPEED ... AT")
            if at < 0:
                raise self.error(st.at.span, f"SPEED ... AT must be >= 0 s, got {st.at.text}")
            return FeedChange(at, feed, st.span)
        elif name == "JSPEED":
            modal.joint_speed = self.share(v, "JSPEED")
        elif name == "HAND":
            modal.hand = self.word(v, HANDS, "hand")
        elif name == "ZONE":
            modal.zone = self.zone(v, "ZONE")
        return None

    def motion(self, st: ast.Motion, modal: _Modal) -> Move:
        if st.kind == "WAIT":
            duration = self.value(st.duration, u.TIME, "WAIT")
            if duration < 0:
                raise self.error(st.duration.span, f"WAIT must be >= 0 s, got {st.duration.text}")
            return Move("WAIT", (), modal.feed, True, modal.joint_speed, modal.accel, modal.decel,
                        modal.jerk, 0.0, modal.profile, modal.hand, modal.cycle, st.span, duration)
        targets, bad = [], False
        for t in st.targets:
            try:
                targets.append(self.pose(t))
            except _Invalid:
                bad = True
        feed, joint_speed = modal.feed, modal.joint_speed
        accel, decel, zone = modal.accel, modal.decel, modal.zone
        feed_is_modal = True
        seen: set[str] = set()
        for opt in st.options:
            try:
                if opt.name in seen:
                    raise self.error(opt.span, f"option {opt.name}= is given twice")
                seen.add(opt.name)
                if st.kind == "MOVJ" and opt.name in ("V", "ACC", "DEC"):
                    raise self.error(opt.span, f"{opt.name}= does not apply to MOVJ",
                                     "MOVJ takes VJ= (share of each joint's speed limit) and "
                                     "ZONE=")
                if st.kind != "MOVJ" and opt.name == "VJ":
                    raise self.error(opt.span, f"VJ= applies to MOVJ only, not {st.kind}",
                                     "use V= for the feed of Cartesian moves")
                if opt.name == "V":
                    feed, feed_is_modal = self.positive(opt.value, u.SPEED, "V="), False
                elif opt.name == "VJ":
                    joint_speed = self.share(opt.value, "VJ=")
                elif opt.name == "ACC":
                    accel = self.positive(opt.value, u.ACCELERATION, "ACC=")
                elif opt.name == "DEC":
                    decel = self.positive(opt.value, u.ACCELERATION, "DEC=")
                elif opt.name == "ZONE":
                    zone = self.zone(opt.value, "ZONE=")
            except _Invalid:
                bad = True
        if bad:
            raise _Invalid()
        return Move(st.kind, tuple(targets), feed, feed_is_modal, joint_speed, accel, decel,
                    modal.jerk, zone, modal.profile, modal.hand, modal.cycle, st.span)


def resolve(program: ast.ProgramAst, robot: Robot) -> Program:
    """Resolve names, units and modal settings. Raises :class:`ProgramError` with every problem."""
    return _Resolver(robot).run(program)
