"""Checked values -> moves: units, ranges and modal settings resolved.

The expansion pass (:mod:`scaractl.lang.expand`) runs the program's statements in order and
hands each setting and motion here with functions that evaluate its expressions. Values are
checked against their ranges and never clamped; every problem is a
:class:`~scaractl.lang.values.Problem` at its span.
"""

from __future__ import annotations

import difflib
from dataclasses import dataclass

from scaractl.kinematics.robot import Robot
from scaractl.lang import ast, fastnodes, signals
from scaractl.lang import units as u
from scaractl.lang.moves import HANDS, PROFILES, FeedChange, Move, Pose
from scaractl.lang.cell import whole_number
from scaractl.lang.values import Measured, Problem, gather, in_kind, written

DEFAULT_CYCLE = 0.002       # [s]
MAX_CYCLE = 1.0             # [s]
MIN_CYCLE = 1e-5            # [s]: 10 us, below any servo drive's period

_SHARE = u.PERCENT.dim
_PLAIN = ("MOVL", "MOVJ")   # motions of one target whose options are all in Move's settings


@dataclass
class Modal:
    cycle: float
    profile: str
    accel: float
    decel: float
    jerk: float
    feed: float
    joint_speed: float
    hand: str | None
    zone: float
    tool: tuple[float, float, float, float] = (0.0, 0.0, 0.0, 0.0)
    limz: tuple[float, object] | None = None     # LIMZ z [mm] and where it was written
    arch: tuple[float | None, float | None] = (None, None)
    shaper: object = None        # SHAPER in force (scaractl.kinematics.shaper.Shaper); None: off


class Resolver:
    """The modal settings so far, and the checks of the values statements use."""

    def __init__(self, robot: Robot) -> None:
        self.robot = robot
        self.modal = Modal(DEFAULT_CYCLE, "quintic", robot.accel, robot.decel, robot.jerk,
                           robot.speed, 1.0, None, 0.0, shaper=robot.shaping)
        self.moves: list[Move] = []
        self.changes: list[FeedChange] = []
        self.start: Pose | None = None
        self.outputs: list[signals.OutputSet] = []
        self.tools: dict[int, tuple[float, float, float, float]] = dict(robot.tools)
        self.tool_number = 0

    # -- values ------------------------------------------------------------------------------

    def positive(self, q: Measured, kind: u.Kind, what: str, maximum: tuple[float, str] | None = None) -> float:
        """A value that must be > 0: within ``kind``'s range (a tiny positive value too is an
        error: it would make a motion of endless duration). With ``maximum`` (the arm's
        Cartesian maximum and its name) a share (``50 %``) of it is accepted too."""
        if maximum is not None and q.dim == _SHARE:
            share = self.share(q, what, f"a share of the arm's {maximum[1]}")
            v = share * maximum[0]
        else:
            v = in_kind(q, kind, what)
        if v <= 0:
            raise Problem.at(q.span, f"{what} must be > 0 {kind.default}, got {q.text}")
        if v < kind.smallest:
            raise Problem.at(q.span, f"{written(what, q.text)} is too small: allowed "
                             f"{kind.range_text()}", "a motion this slow would never end")
        if not v <= kind.largest:
            raise Problem.at(q.span, f"{written(what, q.text)} is beyond any arm: allowed "
                             f"magnitudes are up to {kind.largest:g} {kind.default}")
        return v

    def share(self, q: Measured, what: str, of: str = "a share of each joint's speed limit") -> float:
        v = in_kind(q, u.PERCENT, what)
        if not 0 < v <= 1:
            raise Problem.at(q.span, f"{what} must be in (0, 100] %, got {q.text}", of)
        if v < u.PERCENT.smallest:
            raise Problem.at(q.span, f"{written(what, q.text)} is too small: allowed "
                             f"[{u.PERCENT.smallest * 100:g}, 100] %",
                             "a motion this slow would never end")
        return v

    def zone(self, q: Measured, what: str) -> float:
        v = in_kind(q, u.LENGTH, what)
        if v < 0:
            raise Problem.at(q.span, f"{what} must be >= 0 mm, got {q.text}",
                             "0 stops exactly at corners that are not tangent")
        return v

    def word(self, value, choices: tuple[str, ...], what: str) -> str:
        if not isinstance(value, ast.Word):  # pragma: no cover - the grammar gives a word
            raise Problem.at(value.span, f"{what} expects one of {', '.join(choices)}")
        text = value.text.lower()
        if text not in choices:
            close = difflib.get_close_matches(text, choices, n=1, cutoff=0.5)
            raise Problem.at(value.span, f"unknown {what} {value.text!r}",
                             (f"did you mean {close[0]}? " if close else "")
                             + f"({what} is one of: {', '.join(choices)})")
        return text

    @property
    def max_speed(self) -> tuple[float, str]:
        return self.robot.max_speed, f"maximum speed ({self.robot.max_speed:g} mm/s)"

    @property
    def max_accel(self) -> tuple[float, str]:
        return self.robot.max_accel, f"maximum acceleration ({self.robot.max_accel:g} mm/s^2)"

    # -- statements --------------------------------------------------------------------------

    def setting(self, st: ast.Setting, measure, pose) -> None:
        """Apply a setting; ``measure(expr)`` -> Measured, ``pose(expr)`` -> Pose."""
        name, modal = st.name, self.modal
        if name == "CYCLE" and self.moves:
            raise Problem.at(st.span, "CYCLE must come before the first motion",
                             "a stream has one interpolation period")
        if name == "START":
            if self.moves or self.start is not None:
                raise Problem.at(st.span, "START must come once, before the first motion")
            self.start = pose(st.value)
            return
        if name == "PROFILE":
            modal.profile = self.word(st.value, PROFILES, "profile")
            return
        if name == "HAND":
            modal.hand = self.word(st.value, HANDS, "hand")
            return
        v = measure(st.value)
        if name == "CYCLE":
            cycle = in_kind(v, u.TIME, "CYCLE")
            if not MIN_CYCLE <= cycle <= MAX_CYCLE:
                raise Problem.at(v.span, f"CYCLE must be in [{MIN_CYCLE * 1e3:g} ms, "
                                 f"{MAX_CYCLE:g} s], got {v.text}")
            modal.cycle = cycle
        elif name == "ACCEL":
            modal.accel = self.positive(v, u.ACCELERATION, "ACCEL", self.max_accel)
        elif name == "DECEL":
            modal.decel = self.positive(v, u.ACCELERATION, "DECEL", self.max_accel)
        elif name == "JERK":
            modal.jerk = self.positive(v, u.JERK, "JERK")
        elif name == "SPEED":
            feed = self.positive(v, u.SPEED, "SPEED", self.max_speed)
            if st.at is None:
                modal.feed = feed
                return
            at_q = measure(st.at)
            at = in_kind(at_q, u.TIME, "SPEED ... AT")
            if at < 0:
                raise Problem.at(at_q.span, f"SPEED ... AT must be >= 0 s, got {at_q.text}")
            self.changes.append(FeedChange(at, feed, st.span))
        elif name == "JSPEED":
            modal.joint_speed = self.share(v, "JSPEED")
        elif name == "ZONE":
            modal.zone = self.zone(v, "ZONE")

    def output(self, st: ast.OutputSet, measure, context: tuple[str, ...] = ()) -> None:
        """``DOUT n ON|OFF``: set after the moves so far."""
        self.outputs.append(signals.output_set(st, measure, self.robot.outputs,
                                               len(self.moves), context))

    def input_wait(self, st: ast.InputWait, measure, context: tuple[str, ...] = ()) -> Move:
        """``WAIT DIN``: a WAIT of no duration of its own (the inputs give it one)."""
        modal = self.modal
        wait = signals.input_wait(st, measure, self.robot.inputs)
        move = Move("WAIT", (), modal.feed, True, modal.joint_speed, modal.accel, modal.decel,
                    modal.jerk, 0.0, modal.profile, modal.hand, modal.cycle, st.span, 0.0,
                    context, wait_input=wait, tool=modal.tool, shaper=modal.shaper)
        self.moves.append(move)
        return move

    def motion(self, st: ast.Motion, measure, pose, span, context: tuple[str, ...] = ()) -> Move:
        """The move of a motion statement (at ``span``: the statement's, in its file;
        ``context``: the loops and calls it was made in)."""
        modal = self.modal
        if st.kind == "WAIT":
            q = measure(st.duration)
            duration = in_kind(q, u.TIME, "WAIT")
            if duration < 0:
                raise Problem.at(q.span, f"WAIT must be >= 0 s, got {q.text}")
            move = Move("WAIT", (), modal.feed, True, modal.joint_speed, modal.accel,
                        modal.decel, modal.jerk, 0.0, modal.profile, modal.hand, modal.cycle,
                        span, duration, context, tool=modal.tool, shaper=modal.shaper)
            self.moves.append(move)
            return move
        if not st.options and not st.triggers and len(st.targets) == 1 and st.kind in _PLAIN:
            # no option: the modal settings, as below; a CAM program's moves are such
            move = fastnodes.move(st.kind, (pose(st.targets[0]),), modal.feed, True,
                                  modal.joint_speed, modal.accel, modal.decel, modal.jerk,
                                  modal.zone, modal.profile, modal.hand, modal.cycle, span,
                                  context, modal.tool, modal.shaper)
            self.moves.append(move)
            return move
        settings = {"feed": modal.feed, "joint_speed": modal.joint_speed, "accel": modal.accel,
                    "decel": modal.decel, "zone": modal.zone, "feed_is_modal": True}
        seen: set[str] = set()

        def option(opt: ast.Option):
            if opt.name in seen:
                raise Problem.at(opt.span, f"option {opt.name}= is given twice")
            seen.add(opt.name)
            if st.kind in ("MOVJ", "JUMP") and opt.name in ("V", "ACC", "DEC"):
                raise Problem.at(opt.span, f"{opt.name}= does not apply to {st.kind}",
                                 f"{st.kind} takes VJ= (share of each joint's speed limit) and "
                                 "ZONE=")
            if opt.name in ("LIMZ", "ARCH"):
                return self.jump_option(opt, measure, settings)
            if st.kind not in ("MOVJ", "JUMP") and opt.name == "VJ":
                raise Problem.at(opt.span, f"VJ= applies to MOVJ only, not {st.kind}",
                                 "use V= for the feed of Cartesian moves")
            q = measure(opt.value)
            if opt.name == "V":
                settings["feed"] = self.positive(q, u.SPEED, "V=", self.max_speed)
                settings["feed_is_modal"] = False
            elif opt.name == "VJ":
                settings["joint_speed"] = self.share(q, "VJ=")
            elif opt.name == "ACC":
                settings["accel"] = self.positive(q, u.ACCELERATION, "ACC=", self.max_accel)
            elif opt.name == "DEC":
                settings["decel"] = self.positive(q, u.ACCELERATION, "DEC=", self.max_accel)
            elif opt.name == "ZONE":
                settings["zone"] = self.zone(q, "ZONE=")

        got = gather(*((lambda t=t: pose(t)) for t in st.targets),
                     *((lambda o=o: option(o)) for o in st.options),
                     *((lambda g=g: signals.trigger(g, measure, self.robot.outputs))
                       for g in getattr(st, "triggers", ())))
        targets, triggers = got[:len(st.targets)], got[len(st.targets) + len(st.options):]
        jump = {}
        if st.kind in ("JUMP", "JUMP3"):
            jump = {"limz": self.limz(settings.get("limz", modal.limz), st.span),
                    "arch": settings.get("arch", modal.arch)}
        move = Move(st.kind, tuple(targets), settings["feed"], settings["feed_is_modal"],
                    settings["joint_speed"], settings["accel"], settings["decel"], modal.jerk,
                    settings["zone"], modal.profile, modal.hand, modal.cycle, span, 0.0, context,
                    triggers=tuple(triggers), tool=modal.tool, shaper=modal.shaper, **jump)
        self.moves.append(move)
        return move

    # -- the SCARA cell: JUMP, tools -----------------------------------------------------------

    def arch_values(self, nodes, measure, what: str) -> tuple[float, float]:
        """ARCH a, b: two lengths >= 0 [mm]."""
        out = []
        for node in nodes:
            q = measure(node)
            v = in_kind(q, u.LENGTH, what)
            if v < 0:
                raise Problem.at(q.span, f"{what} must be >= 0 mm, got {q.text}",
                                 "a: how far below LIMZ the traverse starts, b: how far below "
                                 "LIMZ it ends")
            out.append(v)
        return out[0], out[1]

    def jump_option(self, opt: ast.Option, measure, settings: dict) -> None:
        if opt.name == "LIMZ":
            q = measure(opt.value)
            settings["limz"] = (in_kind(q, u.LENGTH, "LIMZ"), q.span)
        else:
            settings["arch"] = self.arch_values(opt.value, measure, "ARCH")

    def limz(self, given: tuple[float, object] | None, span) -> float:
        """The TCP's z at the top of a JUMP [mm]: LIMZ as given, or the top of the j3 stroke
        (with the tool in force). A LIMZ the arm cannot reach is an error where it was
        written."""
        robot, tz = self.robot, self.modal.tool[2]
        low = robot.z_offset + robot.joint_min[2] + tz
        high = robot.z_offset + robot.joint_max[2] + tz
        if given is None:
            return high
        value, where = given
        if not low - 1e-9 <= value <= high + 1e-9:
            raise Problem.at(where or span, f"LIMZ {value:g} mm is out of the j3 stroke: the "
                             f"TCP's z reaches {low:g}..{high:g} mm" + (
                                 f" with the tool (z offset {tz:g} mm)" if tz else ""))
        return value

    def cell_setting(self, st: ast.CellSetting, measure, point) -> None:
        """LIMZ, ARCH and TOOL (FRAME is the expansion's: it converts targets);
        ``point(expr)``: the Point of an expression, as written."""
        modal = self.modal
        if st.keyword == "LIMZ":
            q = measure(st.values[0])
            modal.limz = (in_kind(q, u.LENGTH, "LIMZ"), q.span)
            self.limz(modal.limz, st.span)        # out of the stroke: an error here already
        elif st.keyword == "ARCH":
            modal.arch = self.arch_values(st.values, measure, "ARCH")
        elif st.keyword == "TOOL":
            self.tool(st, point)
        elif st.keyword == "SHAPER":
            self.modal.shaper = self.shaper(st, measure)

    def shaper(self, st: ast.CellSetting, measure):
        """``SHAPER kind [f [, damping]]``: the shaper of the moves after it (None: off); f in
        Hz (a bare number), damping a ratio in [0, 0.9]."""
        from scaractl.kinematics.shaper import DAMPING_RANGE, FREQUENCY_RANGE, SHAPERS, Shaper

        kind = self.word(ast.Word(st.key, st.key_span), SHAPERS + ("off",), "shaper")
        if kind == "off":
            if st.values:
                raise Problem.at(st.values[0].span, "SHAPER off takes no values")
            return None
        numbers = []
        for node, what, (low, high) in zip(st.values, ("SHAPER frequency", "SHAPER damping"),
                                           (FREQUENCY_RANGE, DAMPING_RANGE)):
            q = measure(node)
            if q.dim != u.BARE:
                raise Problem.at(q.span, f"{what} is a bare number ({'Hz' if 'freq' in what else 'a ratio'}), "
                                 f"got {q.text}")
            if not low <= q.value <= high:
                raise Problem.at(q.span, f"{written(what, q.text)} is out of range: allowed "
                                 f"[{low:g}, {high:g}]" + (" Hz" if "freq" in what else ""))
            numbers.append(float(q.value))
        return Shaper(kind, *numbers)

    def tool(self, st: ast.CellSetting, point) -> None:
        from scaractl.kinematics.robot import MAX_TOOL
        from scaractl.lang.units import split_quantity

        number, unit = split_quantity(st.key)
        if unit is not None:
            raise Problem.at(st.key_span, f"a tool's number is a bare whole number, got {st.key}")
        n = whole_number(float(number), st.key_span, "TOOL", 0, MAX_TOOL)
        if st.values:
            if n == 0:
                raise Problem.at(st.key_span, "TOOL 0 is the flange; it cannot be defined",
                                 f"define tools 1..{MAX_TOOL}")
            p = point(st.values[0])
            if p.frame != "cartesian":
                raise Problem.at(st.values[0].span, "a tool's offset is (x, y, z, phi) from the "
                                 "flange, got a joint point")
            self.tools[n] = p.values
            if self.tool_number == n:          # the tool in force, redefined
                self.modal.tool = p.values
            return
        if n == 0:
            self.modal.tool, self.tool_number = (0.0, 0.0, 0.0, 0.0), 0
            return
        if n not in self.tools:
            known = ", ".join(str(k) for k in sorted(self.tools)) or "none"
            raise Problem.at(st.key_span, f"unknown tool {n} (defined: {known})",
                             "define it with TOOL n = (x, y, z, phi), or in the robot file's "
                             "[tools] table; TOOL 0 is the flange")
        self.modal.tool, self.tool_number = self.tools[n], n
