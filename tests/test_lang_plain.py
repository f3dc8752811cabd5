"""The plain-line reader (scaractl/lang/plain.py) against the grammar: on every line it reads,
the grammar's AST (spans included); on every program, the same AST or the same errors.

The differential cases are lines generated near the whitelist's edges (units, spacing, case,
signs, exponents, comments, trailing text, keywords as names, bad numbers); their number
scales with SCARACTL_PLAIN_FUZZ (a few thousand by default, some seconds).
"""

import dataclasses
import os

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from scaractl.errors import ProgramError, Source, Span
from scaractl.lang import ast
from scaractl.lang.parser import KEYWORDS, parse
from scaractl.lang.plain import BLANK, read_line

FUZZ = int(os.environ.get("SCARACTL_PLAIN_FUZZ", "2000"))
SOURCE = Source("inc.scr", "")


def grammar_result(text: str, source=None):
    """What the grammar alone makes of ``text``: its AST or its diagnostics."""
    try:
        return parse(text, source, plain=False)
    except ProgramError as error:
        return error.diagnostics


def plain_result(text: str, source=None):
    try:
        return parse(text, source)
    except ProgramError as error:
        return error.diagnostics


def spans(node):
    """Every Span inside an AST node (or a list of diagnostics)."""
    if isinstance(node, Span):
        yield node
    elif dataclasses.is_dataclass(node):
        for f in dataclasses.fields(node):
            yield from spans(getattr(node, f.name))
    elif isinstance(node, (tuple, list)):
        for item in node:
            yield from spans(item)


def assert_same(text: str, source=None) -> None:
    ours, reference = plain_result(text, source), grammar_result(text, source)
    assert ours == reference, text
    assert type(ours) is type(reference)
    # the spans' file is no part of their equality: compare it on its own
    assert [s.source for s in spans(ours)] == [s.source for s in spans(reference)], text


# -- lines near the whitelist's edges ---------------------------------------------------------
# Each part of a line is drawn from forms the reader takes or, with a probability drawn per
# line (none, some, many), from forms at or beyond the whitelist's edge as well.

CHOICE = st.integers(0, 999)   # one draw a part: few draws make a line quickly


def part(clean: list[str], edge: list[str]):
    any_form = clean + edge

    def draw_part(draw, weird: float) -> str:
        k = draw(CHOICE)
        forms = any_form if k < weird * 1000 else clean
        return forms[k % len(forms)]
    return draw_part


WS = part(["", "", " ", "  ", "\t", " \t"], ["\f", "\r", "\v", "\u00a0", "\n"])
SIGN = part(["", "", "", "-", "+"], ["- ", "+\t", "--", "-+", "\f-", "\u2212"])
DIGITS = part(["0", "1", "12", "301", "007", "65535", "1" * 25], ["", "\u0661", "1 2"])
FRACTION = part(["", "", ".", ".5", ".250", ".000", ".1234567890123"], [".5.", ".e", ",5"])
EXPONENT = part(["", "", "", "e3", "E-2", "e+07", "e400", "e-400"], ["e", "E+", "e1.5", "e 3"])
UNIT = part(["", "", "", "mm", " mm", "\tdeg", "MM", "Deg", "mm/s", "mm/s^2", "mm/s^3",
             "deg/s", "%", " %", "s", "ms", "rad", "  s", "deg/S"],
            ["m", "mmx", " sin", "mm/", "mm/s^4", "\fmm", "_", "e", "mm2", "%%", "s^2", "°"])
BAD_NUMBER = ["inf", "nan", "Infinity", "1.2.3", "0x10", ".", "1_000", "P1", "Here", "x", "J",
              "TO", "(1)", "1 + 2", "2 * 3", "sin(1)", "", "1e5e5", "V"]
KEYWORD = part(["MOVL", "MOVL", "MOVJ", "movl", "MovJ", "SPEED", "speed", "ZONE", "JSPEED",
                "ACCEL", "DECEL", "JERK", "CYCLE"],
               ["MOVC", "SPLINE", "MOVLX", "MOV", "MOVL_", "MOVL2", "START", "WAIT", "HAND",
                "P1", "V", "J", "HERE", "FOR", *sorted(KEYWORDS)])
OPTION_NAME = part(["V", "V", "v", "VJ", "vj", "ZONE", "Zone", "ACC", "DEC"],
                   ["VX", "Z", "ZONEE", "TO", "AT", "SPEED", "J", "P1", "V J", "DOUT", "TRIG",
                    "V_", "ACCEL"])
EQUALS = part(["=", "=", " = ", "\t="], ["==", "", ":", "= =", "=\f", "\f="])
TAIL = part(["", "", "", " ", "; comment", "#c", " # MOVL (1, 2)", ";", "\r", " ; V=3"],
            ["// x", " x", " + 1", ")", ",", " AT 5", " AT 5 s", " '", "\\", " THEN", "\v"])
POINT_HEAD = part(["", "", "", "J", "j", "J ", "J\t"], ["J\f", "K", "JJ", "J.", "-J"])
SEPARATOR = part([",", ",", ",", ", ", " , ", ",\t"], ["\f,", ";", " ", ",,", "."])
CLOSE = part([")", ")", " )"], ["", "))", ");", ",)"])
GAP = part([" ", " ", "\t", "  "], ["", "\f", "\v"])
COUNT = part(["4"], ["1", "2", "3", "5", "6"])


def number(draw, weird: float) -> str:
    k = draw(CHOICE)
    if k < weird * 250:
        return SIGN(draw, weird) + BAD_NUMBER[k % len(BAD_NUMBER)]
    digits = DIGITS(draw, weird)
    fraction = FRACTION(draw, weird)
    if k % 6 == 0 and fraction.startswith("."):
        digits = ""   # .5, or a lone '.'
    return SIGN(draw, weird) + digits + fraction + EXPONENT(draw, weird) + UNIT(draw, weird)


@st.composite
def lines(draw):
    weird = draw(st.sampled_from([0.0, 0.0, 0.0, 0.05, 0.05, 0.2, 0.5]))
    kind = draw(st.integers(0, 9))
    if kind == 0:   # blank, or a comment alone
        return WS(draw, weird) + draw(st.sampled_from(["", "; x", "#", "# MOVL (1, 2)", "\r"]))
    head = WS(draw, weird) + KEYWORD(draw, weird)
    if kind <= 2:   # a setting, or a keyword with one value
        return head + GAP(draw, weird) + number(draw, weird) + TAIL(draw, weird)
    count = int(COUNT(draw, weird))
    body = number(draw, weird)
    for _ in range(count - 1):
        body += WS(draw, weird) + SEPARATOR(draw, weird) + WS(draw, weird) + number(draw, weird)
    point = POINT_HEAD(draw, weird) + "(" + WS(draw, weird) + body + CLOSE(draw, weird)
    options = "".join(GAP(draw, weird) + OPTION_NAME(draw, weird) + EQUALS(draw, weird)
                      + number(draw, weird) for _ in range(draw(st.integers(0, 3))))
    return head + GAP(draw, weird) + point + options + TAIL(draw, weird)


@settings(max_examples=FUZZ, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(lines(), st.integers(1, 4))
def test_a_line_read_plain_is_the_grammars(line, number):
    """Every line read here: the grammar reads it, to the same nodes at the same places."""
    statement = read_line(line, number, SOURCE)
    if statement is None:
        return
    reference = parse("\n" * (number - 1) + line, SOURCE, plain=False).statements
    assert reference == (() if statement is BLANK else (statement,)), line
    assert all(s.source is SOURCE for s in spans(statement))


@settings(max_examples=max(FUZZ // 5, 50), deadline=None,
          suppress_health_check=[HealthCheck.too_slow])
@given(st.lists(lines(), min_size=1, max_size=8), st.sampled_from([None, SOURCE]))
def test_a_program_parses_as_with_the_grammar_alone(program, source):
    """Plain lines among others: the same statements in the same order, or the same errors
    (message, line, column, hint) on every line."""
    assert_same("\n".join(program), source)


# -- hand cases --------------------------------------------------------------------------------

@pytest.mark.parametrize("line", [
    "MOVL (301.250, -12.500, 50.000, 0.000)",
    "movj J(0, 90, -45, 0) V=30 ZONE=0.5 ; approach",
    "  MOVL(1,2,3,4)V=5zone=1#x",
    "MOVL ( - 1 mm, +2MM, 3.e3, .5deg ) vj = 20% acc=1e3 mm/s^2 dec=-2",
    "MOVL J\t(1, 2, 3, 4)\r",
    "SPEED 200 mm/s", "zone 0.5", "JSPEED 50 %", "CYCLE 2 ms ; servo", "ACCEL -1",
    "", "   ", "; only a comment", "\t# MOVL (1, 2, 3, 4) V=",
])
def test_plain_lines_are_read_here(line):
    statement = read_line(line, 7)
    assert statement is not None
    reference = parse("\n" * 6 + line, plain=False).statements
    assert reference == (() if statement is BLANK else (statement,))


@pytest.mark.parametrize("line", [
    "MOVL P1", "MOVL (1, 2, 3)", "MOVL (1, 2, 3, 4, 5)", "MOVL (1, 2, 3, 4) + P",
    "MOVL (1, 2, 3, 4) DOUT(1)=1", "MOVL (1, 2, 3, 4) TRIG=5", "MOVL (a, 2, 3, 4)",
    "MOVL (1, 2, 3, 4) V=v", "MOVL (1, 2, 3, 4) V=-(5)", "MOVL (--1, 2, 3, 4)",
    "MOVLJ(1, 2, 3, 4)", "MOVL J\f(1, 2, 3, 4)", "MOVL (1, 2, 3, 4) V=5 x",
    "MOVL (1, 2, 3, 4) // c", "SPEED 5 AT 2", "SPEED5", "SPEED x", "MOVC (1, 2, 3, 4)",
    "MOVL (1mmx, 2, 3, 4)", "MOVL (inf, 2, 3, 4)", "MOVL (1, 2, 3, 4)\v", "START (1, 2, 3, 4)",
])
def test_other_lines_are_left_to_the_grammar(line):
    assert read_line(line, 1) is None


def test_errors_beside_plain_lines_are_the_grammars():
    text = ("MOVL (1, 2, 3, 4)\nMOVL (1, 2, 3, 4) W=5\n\nMOVL (1, 2, 3 4)\nSPEED 5 mmx\n"
            "MOVL (1, 2, 3, 4) V=5\n")
    with pytest.raises(ProgramError) as caught:
        parse(text)
    assert [(d.message, d.span.line, d.span.column) for d in caught.value.diagnostics] == [
        ("unknown option 'W' for MOVL", 2, 19),
        ("unexpected number '4'; expected ',' or ')'", 4, 15),
        ("unknown unit 'mmx'", 5, 9)]
    assert_same(text)


def test_a_long_program_parses_as_with_the_grammar_alone():
    """Blocks of plain and other lines, across block boundaries: the same AST."""
    body = []
    for k in range(5000):
        body.append(f"MOVL ({300 + k % 7:.3f}, {k % 11 - 5:.3f}, 50.000, 0.000)"
                    + (" V=100" if k % 5 == 0 else ""))
        if k % 97 == 0:
            body.append("P = (300, 0, 50, 0)")
            body.append("MOVL P :Z(40) V=50")
        if k % 131 == 0:
            body.append("")
            body.append("; layer")
    text = "\n".join(body)
    program = parse(text)
    assert program == parse(text, plain=False)
    assert len(program.statements) == 5000 + 2 * len(range(0, 5000, 97))
    assert program.statements[-1].span.line == len(body)


def test_progress_is_told_after_each_block():
    seen = []
    parse("MOVL (1, 2, 3, 4)\n" * 4500, progress=lambda done, total: seen.append((done, total)))
    assert seen == [(2000, 4500), (4000, 4500), (4500, 4500)]


def test_a_changed_node_class_is_made_by_its_own_constructor(monkeypatch):
    """Should the AST's classes change (a field added, as a new move option may add one), the
    plain reader uses their constructors: the nodes stay the grammar's."""
    import scaractl.lang.fastnodes as make

    names = ("kind", "targets", "options", "span", "duration", "triggers")
    assert make.twin(ast.Motion, names) is not None and make.motion is make._motion
    assert make.twin(ast.Motion, names[:2]) is None
    assert make.twin(ast.Motion, names[::-1]) is None

    @dataclasses.dataclass(frozen=True)
    class Unslotted:
        kind: str

    assert make.twin(Unslotted, ("kind",)) is None
    monkeypatch.setattr(make, "motion", make._motion_by_constructor)
    monkeypatch.setattr(make, "setting", make._setting_by_constructor)
    monkeypatch.setattr(make, "span", Span)
    monkeypatch.setattr(make, "quantity", ast.Quantity)
    monkeypatch.setattr(make, "option", ast.Option)
    monkeypatch.setattr(make, "cartesian", ast.CartesianLiteral)
    for line in ("MOVL (1, 2, 3, 4) V=5", "SPEED 5 mm/s"):
        assert read_line(line, 1) == parse(line, plain=False).statements[0]


def test_a_move_made_fast_is_the_constructors():
    import pickle

    import scaractl.lang.fastnodes as make
    from scaractl.lang import compile_program

    program = compile_program("MOVL (300, 0, 50, 0)\nMOVJ J(1, 2, 3, 4)")
    for move in program.moves:
        args = (move.kind, move.targets, move.feed, move.feed_is_modal, move.joint_speed,
                move.accel, move.decel, move.jerk, move.zone, move.profile, move.hand,
                move.cycle, move.span, move.context, move.tool)
        assert make._move(*args) == make._move_by_constructor(*args) == move
        assert type(make._move(*args)) is type(move)
        copied = pickle.loads(pickle.dumps(move))   # (its limz, NaN, is another NaN)
        assert dataclasses.replace(copied, limz=move.limz) == move
        pose = move.targets[0]
        assert make._pose(pose.frame, pose.values, pose.span, pose.name) == pose
        assert type(make._pose(pose.frame, pose.values, pose.span, "P1")) is type(pose)
    from scaractl.lang.values import Point

    point = make._value_point("joint", (1.0, 2.0, 3.0, 4.0))
    assert type(point) is Point and point == Point("joint", (1.0, 2.0, 3.0, 4.0))
    assert hash(point) == hash(Point("joint", (1.0, 2.0, 3.0, 4.0)))


def test_a_node_made_fast_is_the_constructors():
    """The same class, fields and size as a node its constructor makes."""
    import sys

    import scaractl.lang.fastnodes as make

    fast, made = make.span(3, 1, 3, 9, SOURCE), Span(3, 1, 3, 9, SOURCE)
    assert type(fast) is Span and fast == made and fast.source is SOURCE
    assert sys.getsizeof(fast) == sys.getsizeof(made) and not hasattr(fast, "__dict__")
    with pytest.raises(dataclasses.FrozenInstanceError):
        fast.line = 4
    assert hash(fast) == hash(made)


def test_the_unit_look_ahead_applies_to_the_grammars_number():
    """The grammar's QUANTITY gets its look-ahead (a change of the terminal's form would
    leave the number unguarded: slower, not wrong; this says so), and a pattern of
    another form is taken as it is."""
    import re

    import scaractl.lang.plain as plain
    from scaractl.lang.grammar import grammar

    number = grammar().get_terminal("QUANTITY").pattern.to_regexp()
    guarded = plain._unit_guarded(number)
    assert guarded != number and r"(?=[ \t]*[%DMRSdmrs])" in guarded
    for text in ("1", "1.5e3", "2 mm", "3\tdeg", "4 mm/s^2", "5%", "6 s", "7ms", "8 rad", "9 x",
                 "1 mmx", "2 m"):
        assert re.match(guarded, text).group(0) == re.match(number, text).group(0), text
    assert plain._unit_guarded(r"\d+") == r"\d+"


def test_the_patterns_are_made_once_whoever_asks():
    import scaractl.lang.plain as plain

    first = list(plain._patterns())
    assert list(plain._patterns()) == first and len(first) == 4
    assert read_line("MOVL (1, 2, 3, 4)", 1) is not None


# -- the expansion's paths for plain moves -----------------------------------------------------
# A literal target of four numbers in range is its point at once (expressions.literal_point),
# and a MOVL or MOVJ without options is made from the modal settings (Resolver.motion): the
# same moves, or the same errors, as the general way.

def compile_result(text: str):
    from scaractl.lang import compile_program

    try:
        return compile_program(text)
    except ProgramError as error:
        return error.diagnostics


def general_result(text: str):
    import scaractl.lang.expand as expand
    import scaractl.lang.semantics as semantics

    with pytest.MonkeyPatch.context() as patch:
        patch.setattr(expand, "literal_point", lambda node: None)
        patch.setattr(semantics, "_PLAIN", ())
        return compile_result(text)


QUANTITY_TEXT = st.sampled_from(["0", "1", "-1", "300.5", "-12.25", "1e6", "-1e6", "1000001",
                                 "1e300", "1e400", "-1e400", "0.000001", "5e-324"])
UNIT_TEXT = st.sampled_from(["", "", "", " mm", " deg", " rad", " s", " %", " mm/s", " ms"])


@settings(max_examples=FUZZ, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(st.sampled_from(["", "J"]), st.lists(st.tuples(QUANTITY_TEXT, UNIT_TEXT), min_size=3,
                                            max_size=5), st.booleans())
def test_a_literal_point_is_the_compiled_expressions(head, values, name):
    """Where literal_point gives a point, it is the compiled expression's; where it gives
    none, the compiled expression has something to say (or the literal is no plain one)."""
    from scaractl.lang.expressions import compile_expr, literal_point
    from scaractl.lang.files import SourceFile
    from scaractl.lang.values import Problem

    inner = ", ".join(q + u for q, u in values)
    if name:
        inner = "V0, " + ", ".join(q + u for q, u in values[1:])
    line = f"MOVL {head}({inner})"
    (motion,) = parse(line, plain=False).statements
    node = motion.targets[0]
    fast = literal_point(node)

    class Env:
        def lookup(self, node, target):
            from scaractl.lang.values import Number
            return Number(1.0, (1, 0, 0, 0))

    try:
        general = compile_expr(node, SourceFile("<t>", line), True)(Env())
    except Problem:
        general = None
    if fast is not None:
        assert fast == general and type(fast.values[0]) is float
    else:
        assert general is None or name or len(values) != 4, line


GOOD = ["0", "1.5", "-250", "300.125", "12 mm", "-7deg", "0.5 rad", "1e6", "-0.0"]
COORDINATE = st.sampled_from(GOOD * 12 + ["1000001", "1e400", "5 s", "10 %", "P1.x", "-(2)"])
SETTING_LINE = st.sampled_from(["ZONE 0.5", "ZONE 2 mm", "ZONE 0", "SPEED 150", "SPEED 20 %",
                                "JSPEED 40 %", "ACCEL 2000", "DECEL 1500 mm/s^2", "JERK 1e5",
                                "P1 = (1, 2, 3, 4)"] * 3 + ["ZONE -1", "SPEED 0"])
OPTIONS_TEXT = st.sampled_from(["", "", "", "", "", " V=50", " ZONE=1", " VJ=50%", " ACC=100 DEC=200"])


@st.composite
def expansion_lines(draw):
    """Mostly plain moves and settings that expand (so that the moves are compared), some
    with a value out of range or of another unit, a name, or a line near the edges."""
    kind = draw(st.integers(0, 29))
    if kind == 0:
        return draw(lines())
    if kind <= 6:
        return draw(SETTING_LINE)
    values = ", ".join(draw(st.lists(COORDINATE, min_size=4, max_size=4)))
    motion = draw(st.sampled_from(["MOVL (", "MOVJ J(", "MOVJ (", "movl J("]))
    return motion + values + ")" + draw(OPTIONS_TEXT)


@settings(max_examples=max(FUZZ // 5, 50), deadline=None,
          suppress_health_check=[HealthCheck.too_slow])
@given(st.lists(expansion_lines(), min_size=1, max_size=8))
def test_a_program_expands_as_the_general_way(program):
    """Plain moves among others, in range or not: the same moves, or the same errors."""
    text = "\n".join(program)
    ours = compile_result(text)
    assert ours == general_result(text), text


def test_a_cam_program_expands_as_the_general_way():
    from scaractl.bench.cases import cam_program_text

    text = cam_program_text(3000) + "MOVJ J(10, 20, 30, 40)\nMOVL (300, 0, 50, 1e7)\n"
    assert compile_result(text) == general_result(text)
    text = cam_program_text(3000)
    assert compile_result(text) == general_result(text)


def test_every_unit_factor_is_finite_and_not_zero():
    """literal_point's range check stands for the finite check too: it needs this."""
    import math

    from scaractl.lang import units as u

    assert all(math.isfinite(f) and f != 0 for f, _ in u.UNITS.values())
    assert all(u.bare_factor(k.dim) in (1.0, 0.01) for k in (u.LENGTH, u.ANGLE))


def test_the_collector_resumes_with_the_ast_in_its_oldest_generation():
    """After a parse the collector runs again; the AST it made is in the oldest generation
    (not traversed as young objects); what the application froze stays frozen."""
    import gc

    assert gc.isenabled()
    program = parse("MOVL (1, 2, 3, 4)\n" * 50)
    assert gc.isenabled()
    oldest = {id(o) for o in gc.get_objects(generation=2)}
    assert id(program.statements[0]) in oldest and id(program.statements[-1].span) in oldest
    kept = [[k] for k in range(3)]
    gc.freeze()
    try:
        frozen = gc.get_freeze_count()
        parse("MOVL (1, 2, 3, 4)\n" * 50)
        assert gc.get_freeze_count() == frozen and gc.isenabled()
    finally:
        gc.unfreeze()
    assert kept
