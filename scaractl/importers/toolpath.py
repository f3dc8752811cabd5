"""A tool path as imported from a CAD/CAM file, and its program in our language.

A :class:`Toolpath` is a list of :class:`ToolMove` s (rapid, line, arc, spline) in mm,
each naming its source line. :func:`write_program` writes it as MOVJ (rapids), MOVL,
MOVC (arcs, through their middle point; a full circle as two halves) and SPLINE
statements, with ``ZONE 0`` (exact stops at corners, so the run follows the drawing) and a
``SPEED`` wherever the feed changes.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from scaractl.errors import EXIT_PROGRAM, ScaraError

#: An arc whose middle lies closer than this to its chord is written as a line [mm].
FLAT_ARC = 1e-7
#: Coordinates are written with this many decimals [mm] (1 nm).
DECIMALS = 6


class SourceError(ScaraError):
    """The imported file is wrong: names the file and line (exit code 2)."""

    exit_code = EXIT_PROGRAM

    def __init__(self, path: str | Path, line: int | None, message: str) -> None:
        where = f"{path}:{line}" if line else f"{path}"
        super().__init__(f"{where}: error: {message}")
        self.path, self.line, self.message = str(path), line, message


@dataclass(frozen=True)
class ToolMove:
    """One move to ``end`` (x, y, z) [mm]: ``kind`` rapid | line | arc | spline | wait; an
    arc's ``center`` [mm] and signed sweep ``sweep`` [rad] (counter-clockwise positive, seen
    from +z); a wait's duration in ``sweep`` [s]; a spline's ``points`` (K, 3) [mm] after its
    start; ``feed`` [mm/s] (None: rapid); ``line`` and ``text``: where it came from."""

    kind: str
    end: tuple[float, float, float]
    feed: float | None
    line: int
    text: str
    center: tuple[float, float, float] | None = None
    sweep: float = 0.0
    points: tuple[tuple[float, float, float], ...] = ()


@dataclass
class Toolpath:
    source: str                                  # the file, as named in comments
    moves: list[ToolMove] = field(default_factory=list)
    notes: list[str] = field(default_factory=list)
    settings: str = ""                           # e.g. "z 40 mm, feed 50 mm/s"
    #: ``ACCEL``, ``DECEL`` [mm/s^2] and ``JERK`` [mm/s^3] to set at the top (the arm's
    #: defaults for those not given)
    limits: dict[str, float] = field(default_factory=dict)


@dataclass
class Imported:
    """The program's text, and for each of its lines the move it writes (None for others)."""

    text: str
    toolpath: Toolpath
    moves_by_line: dict[int, ToolMove]

    @property
    def notes(self) -> list[str]:
        return self.toolpath.notes


def _num(v: float) -> str:
    text = f"{v:.{DECIMALS}f}".rstrip("0").rstrip(".")
    return "0" if text in ("-0", "") else text


def _point(p) -> str:
    return f"({_num(p[0])}, {_num(p[1])}, {_num(p[2])}, 0)"


def arc_point(start, center, sweep: float, share: float) -> np.ndarray:
    """The point ``share`` (0..1) of the way along the arc from ``start`` about ``center``
    by ``sweep`` [rad] (in the xy plane; z runs linearly)."""
    s, c = np.asarray(start, float), np.asarray(center, float)
    angle = sweep * share
    r = s[:2] - c[:2]
    rot = np.array([[math.cos(angle), -math.sin(angle)], [math.sin(angle), math.cos(angle)]])
    xy = c[:2] + rot @ r
    return np.array([xy[0], xy[1], s[2]])


def write_program(path: Toolpath) -> Imported:
    """The program for ``path``: a header naming the source, then one statement a move."""
    lines = [f"# imported from {path.source} by scaractl import ({path.settings})",
             "ZONE 0                     # exact stops at corners: the run follows the drawing"]
    lines += [f"{name} {_num(value)}" for name, value in path.limits.items()]
    by_line: dict[int, ToolMove] = {}
    feed = None
    here = None
    for move in path.moves:
        where = f"  # {path.source}:{move.line} {move.text}".rstrip()
        if move.feed is not None and move.feed != feed:
            lines.append(f"SPEED {_num(move.feed)}")
            feed = move.feed
        if move.kind == "rapid":
            lines.append(f"MOVJ {_point(move.end)}{where}")
        elif move.kind == "wait":
            lines.append(f"WAIT {_num(move.sweep)} s{where}")
        elif move.kind == "line":
            lines.append(f"MOVL {_point(move.end)}{where}")
        elif move.kind == "spline":
            lines.append("SPLINE " + " ".join(_point(p) for p in (*move.points, move.end)) + where)
        else:
            halves = 2 if abs(move.sweep) > 1.5 * math.pi else 1
            start = here
            for k in range(halves):
                a, b = k / halves, (k + 1) / halves
                mid = arc_point(start, move.center, move.sweep, (a + b) / 2)
                end = arc_point(start, move.center, move.sweep, b) if k + 1 < halves else move.end
                mid[2] = (start[2] + (move.end[2] - start[2]) * (a + b) / 2)
                chord_mid = (arc_point(start, move.center, move.sweep, a) + np.asarray(end)) / 2
                if np.linalg.norm(mid[:2] - chord_mid[:2]) < FLAT_ARC:
                    lines.append(f"MOVL {_point(end)}{where}")
                else:
                    lines.append(f"MOVC {_point(mid)} {_point(end)}{where}")
                by_line[len(lines)] = move
            here = move.end
            continue
        by_line[len(lines)] = move
        here = move.end
    return Imported("\n".join(lines) + "\n", path, by_line)
