"""G-code (RS-274, the subset CAM writes for 2.5D paths) as a tool path.

The grammar is ``scaractl/grammar/gcode.lark`` (Lark, LALR), loaded once. Supported:
G0 (rapid: a MOVJ), G1 (line), G2 / G3 (clockwise / counter-clockwise arc in the XY plane,
its centre by I J (K ignored in G17: it is the Z offset) relative to the start, or by R,
negative for more than half a turn), G4 (dwell, P seconds: a WAIT), G17, G20 / G21 (inch /
mm), G90 / G91 (absolute / incremental), G94 (feed per minute), F (feed, per minute, in the
length unit in force); N, O, M, S, T, H, D words and G40 G49 G54 G80 are read and ignored.
Anything else is an error naming the file, line and column. Z is the file's Z plus ``z``
(where its Z0 lies); XY plus ``offset``.
"""

from __future__ import annotations

import functools
import math
from importlib import resources
from pathlib import Path

from lark import Lark, Token
from lark.exceptions import UnexpectedInput

from scaractl.cache import lalr_parser
from scaractl.inputs import read_file
from scaractl.lang.units import LENGTH, SPEED, TIME
from scaractl.importers.toolpath import SourceError, ToolMove, Toolpath

#: G codes that change nothing a path needs (cutter compensation off, tool length off,
#: work offset 1, canned cycles off).
IGNORED_G = {40.0, 49.0, 54.0, 80.0}
#: Letters read and ignored.
IGNORED_LETTERS = set("NOMSTHD")
MM_PER_INCH = 25.4
#: An arc's end may miss its circle by this much [mm] (CAM rounding) before it is an error.
ARC_END_TOL = 2e-3


@functools.lru_cache(maxsize=1)
def grammar() -> Lark:
    text = resources.files("scaractl").joinpath("grammar/gcode.lark").read_text("utf-8")
    return lalr_parser(text, propagate_positions=True, maybe_placeholders=False)


def read_gcode(path: Path, z: float, feed: float, offset=(0.0, 0.0)) -> Toolpath:
    text = read_file(path).decode("utf-8", "replace")
    source = text if text.endswith("\n") else text + "\n"
    try:
        tree = grammar().parse(source)
    except RecursionError:
        raise SourceError(path, None, "cannot read it: it nests too deeply") from None
    except UnexpectedInput as error:
        bad = source.splitlines()[error.line - 1] if 0 < error.line <= len(source.splitlines()) else ""
        raise SourceError(path, error.line, f"column {error.column}: cannot read "
                                            f"{bad[error.column - 1:error.column + 9]!r} in "
                                            f"{bad.strip()!r}: G-code words are a letter and "
                                            "a number (G1, X10.5)") from None
    machine = _Machine(path, z, feed, offset)
    lines = source.splitlines()
    for block in tree.children:
        words = [(str(w.children[0]).upper(), _number(w.children[1]), w.meta.column)
                 for w in block.children if not isinstance(w, Token)]
        if words:
            machine.block(block.meta.line, lines[block.meta.line - 1].strip(), words)
    if not any(m.kind != "rapid" for m in machine.moves):
        raise SourceError(path, None, "no cutting move (G1, G2, G3) in the file")
    return Toolpath(path.name, machine.moves, machine.notes,
                    f"Z0 at z {z:g} mm, feed {feed:g} mm/s until the first F"
                    + (f", offset {offset[0]:g}, {offset[1]:g} mm" if any(offset) else ""))


def _number(token) -> float:
    """A word's number (one of hundreds of digits is inf: refused as not finite)."""
    try:
        return float(str(token))
    except (ValueError, OverflowError):        # pragma: no cover - the grammar's numbers
        return math.nan


class _Machine:
    """The modal state of a G-code interpreter, and the moves it makes."""

    def __init__(self, path: Path, z: float, feed: float, offset) -> None:
        self.path, self.z0, self.offset = path, z, offset
        self.feed = feed                   # mm/s
        self.unit = 1.0                    # mm per file unit
        self.absolute = True
        self.motion = None                 # 0, 1, 2, 3
        self.pos = None                    # (x, y, z) in the file's frame [mm]; None: unknown
        self.first_z = 0.0                 # Z before the first XY move [mm]
        self.moves: list[ToolMove] = []
        self.notes: list[str] = []

    def error(self, line: int, message: str):
        return SourceError(self.path, line, message)

    def block(self, line: int, text: str, words) -> None:
        values, dwell = {}, False
        for letter, value, column in words:
            if letter == "G":
                if value in (0.0, 1.0, 2.0, 3.0):
                    self.motion = int(value)
                elif value == 4.0:
                    dwell = True
                elif value == 17.0:
                    pass
                elif value in (18.0, 19.0):
                    raise self.error(line, f"column {column}: G{value:g}: only arcs in the XY "
                                           "plane (G17) are supported")
                elif value == 20.0:
                    self.unit = MM_PER_INCH
                elif value == 21.0:
                    self.unit = 1.0
                elif value in (90.0, 91.0):
                    self.absolute = value == 90.0
                elif value == 94.0 or value in IGNORED_G:
                    pass
                else:
                    raise self.error(line, f"column {column}: G{value:g} is not supported "
                                           "(G0 G1 G2 G3 G4 G17 G20 G21 G90 G91 G94 are)")
            elif letter in IGNORED_LETTERS:
                continue
            elif letter in "XYZIJKRFP":
                if letter in values:
                    raise self.error(line, f"column {column}: {letter} given twice in one block")
                if not math.isfinite(value):
                    raise self.error(line, f"column {column}: {letter} is not a finite number")
                kind = TIME if letter == "P" else None if letter == "F" else LENGTH
                wrong = kind and kind.problem(value * (1.0 if letter == "P" else self.unit),
                                              letter)
                if wrong:              # the language's ranges, so no sum or product overflows
                    raise self.error(line, f"column {column}: {wrong}")
                values[letter] = value
            else:
                raise self.error(line, f"column {column}: word {letter}{value:g} is not supported")
        if "F" in values:
            if not values["F"] > 0:
                raise self.error(line, f"F{values['F']:g}: a feed must be positive")
            self.feed = values["F"] * self.unit / 60.0
            wrong = SPEED.problem(self.feed, f"F{values['F']:g} (a feed per minute)", True)
            if wrong:
                raise self.error(line, wrong)
        if dwell:
            seconds = values.get("P", 0.0)
            if seconds < 0:
                raise self.error(line, f"G4 P{seconds:g}: a dwell must not be negative")
            if seconds > 0:
                self.moves.append(ToolMove("wait", self.here(), None, line, text, sweep=seconds))
            return
        if not ({"X", "Y", "Z"} & values.keys()) or self.motion is None:
            if {"I", "J", "R"} & values.keys() and self.motion in (2, 3):
                raise self.error(line, "an arc needs its end point (X, Y)")
            return
        if self.pos is None and not {"X", "Y"} <= values.keys():
            if values.keys() & {"X", "Y"}:
                raise self.error(line, "the first move must give both X and Y")
            self.first_z = values["Z"] * self.unit    # a Z-only first move: kept for the first XY
            return
        target = self.target(values, line)
        for axis, v in zip("XYZ", self.robot(target)):
            wrong = LENGTH.problem(v, axis)
            if wrong:                  # incremental moves summed, the offsets added
                raise self.error(line, f"{wrong} where the move ends (in the arm's frame)")
        if self.motion == 0 or self.pos is None:    # where the tool is, is not known yet
            self.moves.append(ToolMove("rapid", self.robot(target), None, line, text))
        elif self.motion == 1:
            self.moves.append(ToolMove("line", self.robot(target), self.feed, line, text))
        else:
            if self.pos is None:
                raise self.error(line, "an arc cannot be the first move: where it starts is unknown")
            self.moves.append(self.arc(values, target, line, text))
        self.pos = target

    def here(self):
        return self.robot(self.pos) if self.pos is not None else (0.0, 0.0, self.z0)

    def target(self, values, line: int):
        unit = self.unit
        base = self.pos if self.pos is not None else (0.0, 0.0, self.first_z)
        out = []
        for k, letter in enumerate("XYZ"):
            if letter not in values:
                out.append(base[k])
            elif self.absolute or self.pos is None:
                out.append(values[letter] * unit)
            else:
                out.append(base[k] + values[letter] * unit)
        return tuple(out)

    def robot(self, p):
        return (p[0] + self.offset[0], p[1] + self.offset[1], p[2] + self.z0)

    def arc(self, values, target, line: int, text: str) -> ToolMove:
        start = self.pos
        if abs(target[2] - start[2]) > 1e-9:
            raise self.error(line, "helical arcs (Z changing along G2/G3) are not supported")
        cw = self.motion == 2
        dx, dy = target[0] - start[0], target[1] - start[1]
        chord = math.hypot(dx, dy)
        if "R" in values:
            r = values["R"] * self.unit
            if chord < 1e-9:
                raise self.error(line, "an R arc cannot be a full circle: give I and J")
            if abs(r) < chord / 2 - ARC_END_TOL:
                raise self.error(line, f"R{values['R']:g}: radius {abs(r):g} mm is shorter than "
                                       f"half the chord ({chord / 2:g} mm)")
            h = math.sqrt(max(r * r - chord * chord / 4.0, 0.0))
            # the centre is left of the chord for a short counter-clockwise arc
            side = (1.0 if not cw else -1.0) * (1.0 if r > 0 else -1.0)
            cx = start[0] + dx / 2 - side * h * dy / chord
            cy = start[1] + dy / 2 + side * h * dx / chord
        else:
            if "I" not in values and "J" not in values:
                raise self.error(line, "an arc needs its centre: I and J, or R")
            cx = start[0] + values.get("I", 0.0) * self.unit
            cy = start[1] + values.get("J", 0.0) * self.unit
        r0 = math.hypot(start[0] - cx, start[1] - cy)
        r1 = math.hypot(target[0] - cx, target[1] - cy)
        if r0 < 1e-9:
            raise self.error(line, "the arc's centre is its start point (radius 0)")
        if abs(r1 - r0) > ARC_END_TOL:
            raise self.error(line, f"the arc's end is {r1:.4f} mm from its centre, its start "
                                   f"{r0:.4f} mm: the end is not on the circle")
        a0 = math.atan2(start[1] - cy, start[0] - cx)
        a1 = math.atan2(target[1] - cy, target[0] - cx)
        sweep = (a1 - a0) % (2 * math.pi)
        if chord < 1e-9:
            sweep = 2 * math.pi
        if cw:
            sweep = sweep - 2 * math.pi if sweep > 0 else -2 * math.pi
        center = self.robot((cx, cy, start[2]))
        return ToolMove("arc", self.robot(target), self.feed, line, text, center=center,
                        sweep=sweep)
