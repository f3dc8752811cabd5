"""Every hint of a plan's error names a way out that works: applied to the program, the error
it was given for goes away (issue 30, item 1). Each error kind of the planner and the
kinematics is walked by a program of its own, then 500 seeded random programs with targets
beyond the reach and the joint limits, JUMPs with low LIMZ and long ARCH."""

import math
import random
import re
from dataclasses import dataclass, field

import pytest

from scaractl.errors import ProgramError
from scaractl.kinematics import workspace
from scaractl.kinematics.robot import load_robot
from scaractl.lang import compile_program
from scaractl.motion.pieces import ERROR_CODES
from scaractl.motion.planned import build

ROBOT = load_robot(None)
START = "START (300, 0, 50, 0)"


@dataclass
class Statement:
    kind: str                                   # MOVJ, MOVL, MOVC, JUMP, HAND, ...
    points: list = field(default_factory=list)  # (x, y, z, phi) tuples
    options: dict = field(default_factory=dict)  # "LIMZ" -> "90", "ARCH" -> "10, 10", "ZONE=" -> "0"
    word: str = ""                              # HAND's elbow


def _num(v: float) -> str:
    return f"{v:.3f}".rstrip("0").rstrip(".")


def render(statements):
    """The program's text and, per statement, its line and each point's column."""
    lines, where = [START], []
    for st in statements:
        if st.kind == "HAND":
            lines.append(f"HAND {st.word}")
            where.append((len(lines), []))
            continue
        text, cols = st.kind, []
        for p in st.points:
            text += " "
            cols.append(len(text) + 1)
            text += "(" + ", ".join(_num(v) for v in p) + ")"
        for name, value in st.options.items():
            text += f" {name}{value}" if name.endswith("=") else f" {name} {value}"
        lines.append(text)
        where.append((len(lines), cols))
    return "\n".join(lines) + "\n", where


def first_error(statements, max_rows=1e8):
    """(statement index, point index, diagnostic) of the program's first plan error, or None.
    The program is planned and sampled (the stream checks the joints' rates and its rows);
    a compile error (no plan's) is raised."""
    from scaractl.pipeline.run import run_program

    text, where = render(statements)
    program = compile_program(text, ROBOT)
    try:
        run_program(program, ROBOT, max_rows=max_rows)
        return None
    except ProgramError as error:
        d = error.diagnostics[0]
        k = [line for line, _ in where].index(d.span.line)
        point = max([i for i, c in enumerate(where[k][1]) if c <= d.span.column], default=0)
        return k, point, d


def _tuple(text):
    return tuple(float(v) for v in text.split(","))


def apply(hint, statements, k, point):
    """The program with ``hint`` applied to statement ``k`` (its point ``point``); every hint
    the planner gives must be one of these forms."""
    out = [Statement(s.kind, list(s.points), dict(s.options), s.word) for s in statements]
    st = out[k]
    if m := re.match(r"the (lefty|righty) elbow reaches it: HAND \1 before this (MOVJ|JUMP)$", hint):
        out.insert(k, Statement("HAND", word=m[1]))
    elif m := re.match(r"the (lefty|righty) elbow reaches it: HAND \1 and MOVJ instead of this ", hint):
        out[k] = Statement("MOVJ", [st.points[-1]])
        out.insert(k, Statement("HAND", word=m[1]))
    elif m := re.match(r"try \(([^)]*)\): the (lefty|righty) elbow reaches it within the joint limits$", hint):
        st.points[point] = _tuple(m[1])
    elif hint.startswith("get there with MOVJ instead") or hint.startswith(
            "a Cartesian move keeps the hand; change it with a MOVJ") or hint.startswith(
            "turn the tool in place with"):
        out[k] = Statement("MOVJ", [st.points[-1]])
    elif hint.startswith("ZONE=0 on this move"):
        st.options["ZONE="] = "0"
    elif m := re.match(r"LIMZ (\S+) or more on this (JUMP3?):", hint):
        st.options["LIMZ"] = m[1]
    elif m := re.match(r"ARCH (\S+), (\S+) on this (JUMP3?):", hint):
        st.options["ARCH"] = f"{m[1]}, {m[2]}"
    else:
        raise AssertionError(f"a hint of no known form: {hint!r}")
    return out, (k + 1 if len(out) > len(statements) else k)


def check_hint(statements):
    """The first error's hint, applied, removes that error (its kind at its statement).
    Returns the error's code and whether it had a hint."""
    found = first_error(statements)
    if found is None:
        return None, False
    k, point, d = found
    assert d.code in ERROR_CODES, (d.code, d.message)
    if d.hint is None:
        return d.code, False
    fixed, k2 = apply(d.hint, statements, k, point)
    again = first_error(fixed)
    assert again is None or again[:2] != (k2, point) or again[2].code != d.code, (
        render(statements)[0], d.message, d.hint, again[2].message)
    return d.code, True


P = Statement
#: One program per error kind a program can reach (the others: below), with what its first
#: error's message says and whether it has a hint.
KINDS = [
    ("target-unreachable", [P("MOVJ", [(90, 0, 50, 0)])], "r = 163.445..400 mm", True),
    ("target-unreachable", [P("MOVJ", [(120, 0, 50, 0)])], "joint j2 = 160.277 deg", True),
    ("target-unreachable", [P("MOVL", [(300, 0, 200, 0)])],
     "z = 200.000 mm is beyond the j3 stroke", True),
    ("target-unreachable", [P("MOVJ", [(-150, -259.8, 50, 0)])], "polar angles", True),
    ("target-unreachable", [P("MOVL", [(-150, -259.8, 50, 0)])], "polar angles", True),
    ("target-unreachable", [P("MOVJ", [(300, 0, 50, 500)])], "joint j4", True),
    ("target-unreachable", [P("JUMP", [(-150, -259.8, 50, 0)])], "polar angles", True),
    ("target-unreachable", [P("MOVJ", [(-300, 50, 50, 0)])], "polar angles", True),
    ("path-unreachable", [P("MOVL", [(190, 60, 50, 0)]), P("MOVL", [(-190, 60, 50, 0)])],
     "leaves the arm's reach", True),
    ("path-beyond-limits", [P("MOVL", [(190, 60, 50, 0)]), P("MOVL", [(-160, 150, 50, 0)])],
     "joint j2", True),
    ("path-unreachable", [P("MOVC", [(390, -40, 50, 0), (300, 100, 50, 0)])],
     "r = 400.071 mm, the arm reaches r = 163.445..400 mm", True),
    ("elbow-change", [P("MOVJ", [(300, 20, 50, 0)]), P("HAND", word="righty"),
                      P("MOVL", [(300, 40, 50, 0)])],
     "cannot change the elbow", True),
    ("turn-only", [P("MOVL", [(300, 0, 50, 30)])], "only turns it", True),
    ("degenerate-path", [P("MOVC", [(310, 0, 50, 0), (320, 0, 50, 0)])], "", False),
    ("singular", [P("MOVL", [(400, 0, 50, 0)])],
     "stretched or folded", True),
    ("limz-low", [P("JUMP", [(300, 50, 50, 0)], {"LIMZ": "40"})], "below its start", True),
    ("arch-long", [P("JUMP", [(300, 50, 50, 0)], {"LIMZ": "100", "ARCH": "70, 20"})],
     "longer than the JUMP's lift", True),
]
#: Kinds no program here reaches: the planner keeps them out (a section the profile cannot
#: plan; joint rates beyond their limits, which the speed caps prevent); they carry no hint
#: (their advice is in the message). ``too-long`` is walked with --max-rows below.
SAFETY_NETS = {"unplannable", "joint-rate"}


@pytest.mark.parametrize("code, statements, words, hinted", KINDS,
                         ids=[f"{k[0]}-{i}" for i, k in enumerate(KINDS)])
def test_each_error_kind_has_a_hint_that_works(code, statements, words, hinted):
    k, _, d = first_error(statements)
    assert d.code == code and words in d.message, (d.code, d.message)
    got, had = check_hint(statements)
    assert (got, had) == (code, hinted), d.hint


def test_every_kind_is_walked():
    walked = {k[0] for k in KINDS} | SAFETY_NETS | {"too-long"}
    assert walked == set(ERROR_CODES)


def test_too_many_rows_says_how_to_raise_the_limit():
    statements = [P("MOVL", [(300, 100, 50, 0)])]
    k, _, d = first_error(statements, max_rows=100)
    assert d.code == "too-long" and "raise the limit (--max-rows)" in d.hint
    assert first_error(statements, max_rows=1e6) is None


def test_the_elbow_is_offered_only_where_it_reaches():
    """Both elbows fail at r = 120 mm (j2 beyond 141 deg either way): no elbow in the hint;
    at (-150, -259.8) the righty elbow reaches within j1's limits, the lefty does not."""
    _, _, d = first_error([P("MOVJ", [(120, 0, 50, 0)])])
    assert "elbow reaches it:" not in d.hint
    _, _, d = first_error([P("MOVJ", [(-150, -259.8, 50, 0)])])
    assert d.hint == "the righty elbow reaches it: HAND righty before this MOVJ"
    assert workspace.reaches(ROBOT, (-150, -259.8, 50, 0), "righty", 0.0)
    assert not workspace.reaches(ROBOT, (-150, -259.8, 50, 0), "lefty", 0.0)


def test_the_band_is_the_j2_limits_not_only_the_links():
    inner, outer = workspace.band(ROBOT)
    # r(141 deg) = sqrt(250^2 + 150^2 + 2 250 150 cos 141 deg)
    assert inner == pytest.approx(math.sqrt(250**2 + 150**2 + 2 * 250 * 150 * math.cos(
        math.radians(141))), abs=1e-12) and outer == 400.0
    assert 163.44 < inner < 163.45


def _random_statement(rng):
    kind = rng.choice(["MOVJ", "MOVL", "MOVL", "MOVC", "JUMP"])
    r = rng.choice([rng.uniform(60, 170), rng.uniform(150, 420), rng.uniform(100, 400)])
    a = rng.uniform(-180, 180)
    def point():
        rr = r + rng.uniform(-30, 30)
        aa = math.radians(a + rng.uniform(-40, 40))
        return (round(rr * math.cos(aa), 1), round(rr * math.sin(aa), 1),
                round(rng.choice([rng.uniform(0, 150), rng.uniform(-20, 190)]), 1),
                round(rng.choice([0.0, rng.uniform(-450, 450)]), 1))

    if kind == "MOVC":
        return P(kind, [point(), point()])
    st = P(kind, [point()])
    if kind == "JUMP" and rng.random() < 0.6:
        st.options["LIMZ"] = _num(rng.uniform(0, 150))
        if rng.random() < 0.5:
            st.options["ARCH"] = f"{_num(rng.uniform(0, 120))}, {_num(rng.uniform(0, 120))}"
    return st


def test_hints_hold_over_random_unreachable_programs():
    rng = random.Random(30)
    codes, hinted, errors = {}, 0, 0
    for _ in range(500):
        statements = []
        for _ in range(rng.randint(1, 3)):
            if rng.random() < 0.2:
                statements.append(P("HAND", word=rng.choice(["lefty", "righty"])))
            statements.append(_random_statement(rng))
        try:
            code, had = check_hint(statements)
        except ProgramError as error:        # a compile error (a LIMZ beyond the stroke, ...)
            assert error.diagnostics[0].code is None
            continue
        if code is not None:
            errors += 1
            hinted += had
            codes[code] = codes.get(code, 0) + 1
    assert errors >= 250 and hinted >= 200, (errors, hinted, codes)
    assert {"target-unreachable", "path-unreachable", "limz-low", "arch-long"} <= set(codes), codes
