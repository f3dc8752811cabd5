"""Hostile programs: the generators that broke the tool, as a seeded source of test cases.

Each program is one to five statements whose numbers come from a distribution that mixes the
workspace's ordinary values with what an attacker (or a CAM post-processor gone wrong)
writes: zeros, denormals, 1e-310, magnitudes up to 1.8e308, points repeated or nearly
repeated, arcs through nearly collinear points, long WAITs and tiny shares.
"""

from __future__ import annotations

import math
import random

#: Numbers no arm has, and the edges of floating point.
EXTREMES = (0.0, -0.0, 5e-324, 1e-320, 1e-310, 2.2250738585072014e-308, 1e-12, 1e-9, 1e-6,
            1e6, 1.0000001e6, 1e7, 1e12, 1e17, 5e103, 1e200, 1e308, 1.7976931348623157e308)
UNITS = {"length": ("", "mm"), "angle": ("", "deg", "rad"), "time": ("s", "ms", ""),
         "speed": ("", "mm/s"), "accel": ("", "mm/s^2"), "jerk": ("", "mm/s^3"),
         "share": ("%", "")}


#: How often a number is an extreme (per program: some programs are all ordinary values).
HOSTILITY = (0.0, 0.05, 0.15, 0.4)


def number(rng: random.Random, ordinary: tuple[float, float], hostility: float = 0.15) -> float:
    """Mostly a value in ``ordinary``, sometimes an extreme, with either sign."""
    if rng.random() >= hostility:
        return rng.uniform(*ordinary)
    value = rng.choice(EXTREMES)
    return -value if rng.random() < 0.3 else value


def text(value: float) -> str:
    return repr(value) if value != int(value) or abs(value) >= 1e16 else str(int(value))


def quantity(rng: random.Random, kind: str, ordinary: tuple[float, float],
             hostility: float = 0.15) -> str:
    unit = rng.choice(UNITS[kind])
    value = text(number(rng, ordinary, hostility))
    return value + (" " + unit if unit and rng.random() < 0.5 else unit)


class Programs:
    """A seeded stream of hostile programs (``next(programs)`` gives one text)."""

    def __init__(self, seed: int) -> None:
        self.rng = random.Random(seed)
        self.last = (300.0, 0.0, 50.0, 0.0)
        self.hostility = 0.15

    def number(self, ordinary: tuple[float, float]) -> float:
        return number(self.rng, ordinary, self.hostility)

    def quantity(self, kind: str, ordinary: tuple[float, float]) -> str:
        return quantity(self.rng, kind, ordinary, self.hostility)

    def __iter__(self):
        return self

    def point(self) -> str:
        rng = self.rng
        roll = rng.random()
        if roll < 0.15:                      # the last point again, or a hair from it
            x, y, z, phi = self.last
            eps = rng.choice((0.0, 1e-12, 1e-9, 1e-6))
            values = (x + eps, y, z, phi)
        elif roll < 0.3:                     # joints
            values = tuple(self.number(r) for r in ((-130, 130), (-140, 140), (0, 150), (-360, 360)))
            self.last = (300.0, 0.0, 50.0, 0.0)
            return "J(" + ", ".join(map(text, values)) + ")"
        else:                                # in the workspace, mostly: by radius and angle
            r, a = self.number((90, 410)), math.radians(self.number((-140, 140)))
            x, y = (r * math.cos(a), r * math.sin(a)) if abs(r) < 1e6 else (r, self.number((-1, 1)))
            values = (x, y, self.number((0, 150)), self.number((-180, 180)))
        self.last = values
        parts = [text(v) for v in values]
        if rng.random() < 0.2:
            parts[3] += rng.choice((" deg", " rad", "deg"))
        return "(" + ", ".join(parts) + ")"

    def near_line(self) -> tuple[str, str]:
        """An arc's via and end nearly in a line with where the tool is."""
        x, y, z, phi = self.last
        eps = self.rng.choice((0.0, 1e-12, 1e-6, 1e-3))
        far = self.rng.choice((20.0, 50.0, -20.0))
        self.last = (x + far / 2, y, z, phi)
        return (f"({text(x + far)}, {text(y + eps)}, {text(z)}, {text(phi)})",
                f"({text(x + far / 2)}, {text(y)}, {text(z)}, {text(phi)})")

    def options(self) -> str:
        rng = self.rng
        out = []
        for name, kind, ordinary in (("V", "speed", (1, 500)), ("ACC", "accel", (10, 2000)),
                                     ("DEC", "accel", (10, 2000)), ("ZONE", "length", (0, 20))):
            if rng.random() < 0.15:
                out.append(f"{name}={self.quantity(kind, ordinary)}")
        return (" " + " ".join(out)) if out else ""

    def cell(self) -> str:
        """A statement of the SCARA cell: JUMP, tools, frames, pallets, digital I/O."""
        rng = self.rng
        roll = rng.random()
        if roll < 0.25:
            kind = rng.choice(("JUMP", "JUMP3"))
            clauses = ""
            if rng.random() < 0.5:
                clauses += f" LIMZ {self.quantity('length', (0, 160))}"
            if rng.random() < 0.5:
                clauses += (f" ARCH {self.quantity('length', (0, 60))}, "
                            f"{self.quantity('length', (0, 60))}")
            return f"{kind} {self.point()}{clauses}"
        if roll < 0.4:
            n = text(self.number((0, 15)) // 1)
            if rng.random() < 0.6:
                values = ", ".join(text(self.number(r)) for r in ((-60, 60), (-60, 60), (-40, 40),
                                                                  (-180, 180)))
                return f"TOOL {n} = ({values})\nTOOL {n}"
            return f"TOOL {n}"
        if roll < 0.55:
            values = ", ".join(text(self.number(r)) for r in ((-200, 200), (-200, 200), (-50, 50),
                                                              (-180, 180)))
            return rng.choice((f"FRAME f = ({values})\nFRAME f",
                               f"FRAME f = ({values})\nMOVL {self.point()} IN f", "FRAME BASE"))
        if roll < 0.7:
            rows, cols = (text(self.number((1, 6)) // 1) for _ in range(2))
            return (f"PALLET p, {self.point()}, {self.point()}, {self.point()}, {rows}, {cols}\n"
                    f"MOVL PALLET(p, {text(self.number((1, 12)) // 1)})")
        n = text(self.number((1, 16)) // 1)
        state = rng.choice(("ON", "OFF", "on"))
        if roll < 0.8:
            return f"DOUT {n} {state}"
        if roll < 0.9:
            offset = self.quantity(rng.choice(("length", "time")), (-20, 20))
            return f"MOVL {self.point()} DOUT({n}, {state}, {offset})"
        timeout = f" TIMEOUT {self.quantity('time', (0.01, 5))}" if rng.random() < 0.5 else ""
        return f"WAIT DIN {n} {state}{timeout}"

    def statement(self) -> str:
        rng = self.rng
        if rng.random() < 0.2:
            return self.cell()
        roll = rng.random()
        if roll < 0.25:
            return f"MOVL {self.point()}{self.options()}"
        if roll < 0.35:
            via, end = self.near_line() if rng.random() < 0.5 else (self.point(), self.point())
            return f"MOVC {via} {end}{self.options()}"
        if roll < 0.45:
            points = " ".join(self.point() for _ in range(rng.randint(1, 4)))
            return f"SPLINE {points}{self.options()}"
        if roll < 0.55:
            vj = f" VJ={self.quantity('share', (1, 100))}" if rng.random() < 0.4 else ""
            return f"MOVJ {self.point()}{vj}"
        if roll < 0.62:
            return f"WAIT {self.quantity('time', (0, 1))}"
        setting, kind, ordinary = rng.choice((
            ("SPEED", "speed", (1, 500)), ("ACCEL", "accel", (10, 2000)),
            ("DECEL", "accel", (10, 2000)), ("JERK", "jerk", (100, 1e5)),
            ("ZONE", "length", (0, 20)), ("JSPEED", "share", (1, 100)),
            ("CYCLE", "time", (0.001, 0.02))))
        line = f"{setting} {self.quantity(kind, ordinary)}"
        if setting == "SPEED" and rng.random() < 0.3:
            line += f" AT {self.quantity('time', (0, 5))}"
        return line

    def __next__(self) -> str:
        rng = self.rng
        self.last = (300.0, 0.0, 50.0, 0.0)
        self.hostility = rng.choice(HOSTILITY)
        lines = []
        if rng.random() < 0.5:
            lines.append(f"START {self.point()}")
        lines += [self.statement() for _ in range(rng.randint(1, 5))]
        return "\n".join(lines) + "\n"


def robot_files(seed: int, base: dict):
    """A seeded stream of robot files (TOML text): the tables of ``base`` (a parsed robot
    file) with about a third of their numbers scaled by up to 1e3 either way or set to a
    value far from the arm's (0.001 to 1e6)."""
    rng = random.Random(seed)

    def vary(v: float) -> float:
        roll = rng.random()
        if roll < 0.6:
            return v * rng.choice((1e-3, 0.01, 0.1, 0.5, 2.0, 10.0, 100.0, 1e3))
        return rng.choice((1e-3, 1e-2, 0.5, 1.0, 1e4, 1e6))

    while True:
        lines = ['name = "variant"']
        for section, table in base.items():
            if not isinstance(table, dict):
                continue
            lines.append(f"[{section}]")
            for key, value in table.items():
                if isinstance(value, bool):
                    lines.append(f"{key} = {str(value).lower()}")
                    continue
                if isinstance(value, list):
                    value = [vary(x) if rng.random() < 0.3 else x for x in value]
                elif rng.random() < 0.3:
                    value = vary(value)
                lines.append(f"{key} = {value!r}")
        yield "\n".join(lines) + "\n"


# -- the import formats, the server's requests, robot files' [dynamics] -----------------------

def mutated(rng: random.Random, source: str) -> str:
    """``source`` cut short, or with a few of its lines dropped, repeated, swapped or given an
    extreme number (the mutations of a file damaged in transit or written by a broken tool)."""
    lines = source.splitlines()
    roll = rng.random()
    if roll < 0.2:                                   # truncated
        return "\n".join(lines[:rng.randrange(len(lines) + 1)]) + rng.choice(("", "\n"))
    for _ in range(rng.randint(1, 4)):
        k = rng.randrange(len(lines))
        kind = rng.random()
        if kind < 0.25:
            del lines[k]
        elif kind < 0.45:
            lines.insert(k, lines[k])
        elif kind < 0.6:
            j = rng.randrange(len(lines))
            lines[k], lines[j] = lines[j], lines[k]
        else:                                        # a number made extreme
            lines[k] = rng.choice((text(rng.choice(EXTREMES) * rng.choice((1, -1))),
                                   "1" * rng.choice((40, 400)), "nan", "-0", "1e999", ""))
        if not lines:
            lines = [""]
    return "\n".join(lines) + "\n"


def dxf_files(seed: int):
    """Seeded DXF texts: drawings of lines, arcs, circles, polylines and splines (degenerate
    ones too: coincident fit points, zero radii), then :func:`mutated`."""
    import io

    import ezdxf

    rng = random.Random(seed)
    while True:
        doc = ezdxf.new()
        msp = doc.modelspace()
        for _ in range(rng.randint(1, 4)):
            x, y = rng.uniform(150, 350), rng.uniform(-150, 150)
            kind = rng.random()
            if kind < 0.25:
                msp.add_line((x, y), (x + rng.uniform(-50, 50), y + rng.uniform(-50, 50)))
            elif kind < 0.45:
                msp.add_arc((x, y), rng.choice((rng.uniform(1, 40), 0.0, 1e-9)),
                            rng.uniform(0, 360), rng.uniform(0, 360))
            elif kind < 0.6:
                msp.add_circle((x, y), rng.choice((rng.uniform(1, 40), 1e-12)))
            elif kind < 0.8:
                pts = [(x + rng.uniform(-30, 30), y + rng.uniform(-30, 30), rng.uniform(-1, 1))
                       for _ in range(rng.randint(2, 5))]
                msp.add_lwpolyline(pts, format="xyb", close=rng.random() < 0.3)
            else:
                n = rng.randint(2, 5)
                same = rng.random() < 0.3
                pts = [(x, y, 0) if same else (x + rng.uniform(-30, 30), y + rng.uniform(-30, 30), 0)
                       for _ in range(n)]
                msp.add_spline(fit_points=pts)
        out = io.StringIO()
        doc.write(out)
        yield mutated(rng, out.getvalue())


def gcode_files(seed: int):
    """Seeded G-code texts (G0-G4, G20/G21, G90/G91, F, arcs by I J or R), then :func:`mutated`."""
    rng = random.Random(seed)
    while True:
        lines = ["G21 G90", f"G0 X{rng.uniform(200, 320):.3f} Y{rng.uniform(-80, 80):.3f} Z5"]
        for _ in range(rng.randint(1, 8)):
            roll = rng.random()
            x, y = rng.uniform(200, 320), rng.uniform(-80, 80)
            if roll < 0.4:
                lines.append(f"G1 X{x:.3f} Y{y:.3f} F{rng.choice((600, 1200, 1e-3, 1e9)):g}")
            elif roll < 0.7:
                lines.append(f"G{rng.choice((2, 3))} X{x:.3f} Y{y:.3f} "
                             + (f"R{rng.uniform(-80, 80):.3f}" if rng.random() < 0.4 else
                                f"I{rng.uniform(-30, 30):.3f} J{rng.uniform(-30, 30):.3f}"))
            elif roll < 0.8:
                lines.append(f"G4 P{rng.choice((0.1, 0, 1e12))}")
            else:
                lines.append(rng.choice(("G91", "G90", "G20", "G21", "M3 S1000", "(comment)")))
        yield mutated(rng, "\n".join(lines) + "\n")


def dynamics_tables(seed: int, base: str):
    """Seeded robot files whose [dynamics] numbers are varied by up to 1e6 either way, set to
    an extreme, or of another type."""
    import re

    rng = random.Random(seed)
    numbers = re.compile(r"(?<![\w.])(\d+\.\d+|\d+)(?![\w.])")
    head, _, dyn = base.partition("[dynamics]")
    while True:
        def vary(m):
            if rng.random() > 0.3:
                return m.group(0)
            v = float(m.group(0))
            roll = rng.random()
            if roll < 0.6:
                return repr(v * rng.choice((1e-6, 1e-3, 0.1, 10.0, 1e3, 1e6)))
            if roll < 0.9:
                return repr(rng.choice(EXTREMES) * rng.choice((1, -1)))
            return rng.choice(('"x"', "true", "1" * 400, "[]"))
        yield head + "[dynamics]" + numbers.sub(vary, dyn)


#: Requests a hostile client sends (with the numbers of :data:`EXTREMES`, ints of hundreds
#: of digits and wrong types), every op, aborts among them.
def server_requests(seed: int):
    rng = random.Random(seed)
    huge = int("1" * 400)
    values = (*EXTREMES, -1.0, 50.0, 100.0, huge, -huge, True, None, "10", [], {})
    while True:
        op = rng.choice(("append", "append", "feed", "pause", "resume", "abort", "abort",
                         "input", "state", "subscribe", "ack", "unsubscribe"))
        request = {"op": op, "id": rng.choice((1, huge, "x", None))}
        if op == "append":
            r, a = rng.uniform(150, 350), rng.uniform(-1, 1)
            request["text"] = rng.choice((
                f"MOVL ({r * math.cos(a):.3f}, {r * math.sin(a):.3f}, 50, 0)",
                f"MOVL ({text(rng.choice(EXTREMES))}, 0, 50, 0)", "SPEED 100", "ZONE 1",
                f"WAIT {rng.choice((0, 0.01, 1e9))} s", "PROC p()\n  MOVL (300, 0, 50, 0)\nENDPROC",
                "CALL p()", "FOR i = 1 TO 3\n  MOVL (300, i, 50, 0)\nNEXT"))
        elif op == "feed":
            request[rng.choice(("value", "percent"))] = rng.choice(values)
        elif op == "input":
            request["input"], request["state"] = rng.choice(values), rng.choice(("on", "off", 3))
        elif op in ("subscribe", "ack") and rng.random() < 0.5:
            request["window" if op == "subscribe" else "count"] = rng.choice(values)
        yield request
