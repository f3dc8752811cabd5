"""Expressions, point arithmetic, loops, subroutines, files and % speeds: each program expands
to exactly the moves of the same program written out by hand."""

import math
from pathlib import Path

import pytest

from scaractl.errors import ProgramError
from scaractl.kinematics.robot import RobotConfigError, _from_toml, default_robot
from scaractl.lang import compile_program, load_program
from scaractl.lang import expand as expand_module
from scaractl.lang.expand import Expander
from scaractl.lang.expressions import compile_expr
from scaractl.lang.files import SourceFile, load_units
from scaractl.lang.parser import parse

ROOT = Path(__file__).resolve().parents[1]


def moves(program):
    """Everything the planner reads of each move, but the source line."""
    return [(m.kind, [(p.frame, p.values) for p in m.targets], m.feed, m.feed_is_modal,
             m.joint_speed, m.accel, m.decel, m.jerk, m.zone, m.profile, m.hand, m.cycle,
             m.duration) for m in program.moves]


def same(written: str, by_hand: str, **kw) -> None:
    assert moves(compile_program(written, **kw)) == moves(compile_program(by_hand))


def value_of(expr: str) -> float:
    """The value of a constant number expression, in its internal unit (mm, deg, s)."""
    text = f"X = {expr}"
    node = parse(text).statements[0].value
    return compile_expr(node, SourceFile(None, text))(None).value


@pytest.mark.parametrize("expr, expected", [
    ("1 + 2 * 3 - 4 / 8", 6.5),
    ("(1 + 2) * 3", 9.0),
    ("-2 * -3", 6.0),
    ("- (2 + 3)", -5.0),
    ("2 - -3", 5.0),
    ("10 - 2 - 3", 5.0),
    ("24 / 4 / 2", 3.0),
    ("sin(30)", 0.5),
    ("cos(60 deg)", 0.5),
    ("tan(45)", 1.0),
    ("sin(0.5236 rad) * 1000", 1000 * math.sin(0.5236)),
    ("atan2(1, 1)", 45.0),
    ("atan2(-3 mm, 0 mm)", -90.0),
    ("sqrt(16)", 4.0),
    ("sqrt(900 mm * 1 mm)", 30.0),
    ("abs(-7.5)", 7.5),
    ("min(4, 2, 3)", 2.0),
    ("max(4 mm, 9)", 9.0),
    ("60 mm / 2 s * 1 s", 30.0),
    ("1 rad", 180 / math.pi),
    ("3 < 4", 1.0),
    ("3 >= 4", 0.0),
    ("2 = 2", 1.0),
    ("2 == 3", 0.0),
    ("2 <> 3", 1.0),
    ("1 AND 0", 0.0),
    ("0 OR 2 > 1", 1.0),
    ("NOT 0", 1.0),
    ("1 + 2 < 4 AND 5 > 4", 1.0),
    ("(300, 10, 50, 0).y", 10.0),
    ("J(1, 2, 3, 4).j3", 3.0),
    ("(300, 10, 50, 0) :Y(-4) .y", -4.0),
    ("50 %", 0.5),
    ("50 % + 10", 0.6),
    ("200 ms + 1", 1.2),
])
def test_expressions_evaluate(expr, expected):
    assert value_of(expr) == pytest.approx(expected, rel=1e-12, abs=1e-12)


def test_point_arithmetic():
    text = """P1 = (300, 0, 50, 10)
P2 = (250, 40, 20, 0)
MOVL P1 + (0, 0, 30, 0)
MOVL P1 - (10, 0, 0, 0)
MOVL (P1 + P2) / 2
MOVL 2 * P2 - P1
MOVL -P2 + (600, 0, 80, 0)
MOVL Offs(P1, 5, -5, 20)
MOVL P1 :Z(80)
MOVL P1 :X(P2.x) :PHI(45)
MOVL (P1.x, P2.y, P1.z + P2.z, P1.phi)
MOVL Here + (0, 0, -10, 0)
MOVJ J(0, 90, 0, 0) :J3(40)
MOVJ Here + J(10, 0, 0, 0)
"""
    by_hand = """MOVL (300, 0, 80, 10)
MOVL (290, 0, 50, 10)
MOVL (275, 20, 35, 5)
MOVL (200, 80, -10, -10)
MOVL (350, -40, 60, 0)
MOVL (305, -5, 70, 10)
MOVL (300, 0, 80, 10)
MOVL (250, 0, 50, 45)
MOVL (300, 40, 70, 10)
MOVL (300, 40, 60, 10)
MOVJ J(0, 90, 40, 0)
MOVJ J(10, 90, 40, 0)
"""
    same(text, by_hand)


def test_here_starts_at_the_start_pose():
    same("MOVJ Here :J1(10)", "MOVJ J(10, 90, 0, 0)")
    same("START (300, 0, 50, 0)\nMOVL Here + (0, 10, 0, 0)",
         "START (300, 0, 50, 0)\nMOVL (300, 10, 50, 0)")


def test_for_loops_with_steps():
    text = """FOR i = 1 TO 3
  MOVL (300, i * 10, 50, 0)
NEXT i
FOR x = 300 TO 280 STEP -10
  MOVL (x, 0, 50, 0)
NEXT
FOR k = 0 TO 0.3 STEP 0.1
  MOVL (300, 0, 50 + k * 100, 0)
NEXT
FOR z = 10 mm TO 20 mm STEP 5
  MOVL (300, 0, z, 0)
NEXT
FOR n = 3 TO 1
  MOVL (1e5, 0, 0, 0)
NEXT
"""
    by_hand = "".join(f"MOVL {p}\n" for p in [
        "(300, 10, 50, 0)", "(300, 20, 50, 0)", "(300, 30, 50, 0)",
        "(300, 0, 50, 0)", "(290, 0, 50, 0)", "(280, 0, 50, 0)",
        "(300, 0, 50, 0)", "(300, 0, 60, 0)", "(300, 0, 70, 0)", "(300, 0, 80, 0)",
        "(300, 0, 10, 0)", "(300, 0, 15, 0)", "(300, 0, 20, 0)"])
    same(text, by_hand)


def test_nested_loops_while_and_if():
    text = """n = 0
WHILE n < 3
  n = n + 1
  IF n = 2 THEN
    MOVL (300, 0, 50, 0) V=20
  ELSE
    MOVL (300, n, 50, 0)
  ENDIF
WEND
FOR i = 1 TO 2
  FOR j = 1 TO 2
    IF i <> j AND NOT 0
      MOVL (300, i, j, 0)
    ENDIF
  NEXT j
NEXT i
IF n > 5
  MOVL (1e5, 0, 0, 0)
ENDIF
"""
    by_hand = """MOVL (300, 1, 50, 0)
MOVL (300, 0, 50, 0) V=20
MOVL (300, 3, 50, 0)
MOVL (300, 1, 2, 0)
MOVL (300, 2, 1, 0)
"""
    same(text, by_hand)


def test_procedures_take_arguments_and_keep_their_names_local():
    text = """SPEED 40
PROC approach(p, h)
  d = h * 2
  MOVL p + (0, 0, d, 0)
  SPEED 20
  CALL touch(p)
ENDPROC
PROC touch(q)
  MOVL q V=5
ENDPROC
d = 1
CALL approach((300, 0, 50, 0), 10)
CALL approach((250, 50, 40, 0), 5 mm)
MOVL (300, 0, 50 + d, 0)
"""
    by_hand = """SPEED 40
MOVL (300, 0, 70, 0)
SPEED 20
MOVL (300, 0, 50, 0) V=5
MOVL (250, 50, 50, 0)
SPEED 20
MOVL (250, 50, 40, 0) V=5
MOVL (300, 0, 51, 0)
"""
    same(text, by_hand)


def test_percent_speeds_are_shares_of_the_arms_maxima():
    robot = default_robot()
    assert (robot.max_speed, robot.max_accel) == (2000.0, 10000.0)
    program = compile_program("SPEED 50 %\nACCEL 80 %\nDECEL 10%\nMOVL (300, 0, 50, 0)\n"
                              "MOVL (300, 10, 50, 0) V=1 % ACC=50 DEC=0.5 %")
    first, second = program.moves
    assert (first.feed, first.accel, first.decel) == (1000.0, 8000.0, 1000.0)
    assert (second.feed, second.accel, second.decel) == (20.0, 50.0, 50.0)
    same("SPEED 60 mm / 2 s\nWAIT 2 * 100 ms\nMOVL (300, 0, 50, 0)",
         "SPEED 30\nWAIT 0.2\nMOVL (300, 0, 50, 0)")


ROBOT = (ROOT / "scaractl/robots/paper_scara.toml").read_text()


def test_the_robot_file_gives_the_maxima_with_defaults():
    without = ROBOT.replace("max_speed = 2000.0", "").replace("max_accel = 10000.0", "")
    robot = _from_toml(without, "r.toml")
    assert (robot.max_speed, robot.max_accel) == (robot.speed, max(robot.accel, robot.decel))
    program = compile_program("SPEED 50 %\nMOVL (300, 0, 50, 0)", robot)
    assert program.moves[0].feed == robot.speed / 2
    for bad in ("max_speed = -1.0", "max_speed = nan", "max_speed = 1e12"):
        with pytest.raises(RobotConfigError, match=r"\[cartesian\] max_speed"):
            _from_toml(ROBOT.replace("max_speed = 2000.0", bad), "r.toml")


def test_include_and_points_files(tmp_path):
    (tmp_path / "lib").mkdir()
    (tmp_path / "lib" / "moves.scr").write_text(
        'INCLUDE "more.scr"\nPROC up(p)\n  MOVL p + (0, 0, LIFT, 0)\nENDPROC\n')
    (tmp_path / "lib" / "more.scr").write_text("LIFT = 25\n")
    (tmp_path / "cell.pts").write_text("# taught\nA = (300, 0, 50, 0)\n\nB = J(10, 80, 5, 0)  ; b\n")
    main = tmp_path / "main.scr"
    main.write_text('POINTS "cell.pts"\nINCLUDE "lib/moves.scr"\nMOVJ B\nCALL up(A)\nMOVL A\n')
    program = load_program(main)
    assert moves(program) == moves(compile_program(
        "MOVJ J(10, 80, 5, 0)\nMOVL (300, 0, 75, 0)\nMOVL (300, 0, 50, 0)"))
    assert set(program.points) == {"A", "B"}
    lines = [(m.span.line, m.span.source.path if m.span.source else None) for m in program.moves]
    assert lines[0] == (3, None) and lines[2] == (5, None)
    assert lines[1][0] == 3 and lines[1][1].endswith("moves.scr")
    # the same text given directly, with the directory to look in
    same(main.read_text(), "MOVJ J(10, 80, 5, 0)\nMOVL (300, 0, 75, 0)\nMOVL (300, 0, 50, 0)",
         base=tmp_path)


def test_moves_keep_their_line_and_the_loops_and_calls_that_made_them():
    program = compile_program("PROC go(x)\n  MOVL (x, 0, 50, 0)\nENDPROC\nMOVL (250, 0, 50, 0)\n"
                              "FOR i = 1 TO 2\n  CALL go(300 + i)\nNEXT\n")
    assert [(m.line, m.context) for m in program.moves] == [
        (4, ()),
        (2, ("FOR i = 1 (line 5)", "CALL go(301) (line 6)")),
        (2, ("FOR i = 2 (line 5)", "CALL go(302) (line 6)"))]


def test_the_twelve_part_program_places_twelve_parts():
    path = ROOT / "programs" / "pick_12.scr"
    statements = [ln for ln in path.read_text().splitlines()
                  if ln.strip() and not ln.lstrip().startswith("#")]
    assert len(statements) <= 20
    program = load_program(path)
    grips = [program.moves[k - 1].target.values for k, m in enumerate(program.moves)
             if m.kind == "WAIT" and m.duration == 0.15]
    expected = [(220.0 + 40 * col, -200.0 + 40 * row, 25.0, 0.0)
                for row in range(3) for col in range(4)]
    assert grips == expected
    assert len(program.moves) == 2 + 12 * 8
    from scaractl.motion.planned import build

    assert build(program).duration > 0        # reachable and plannable, every move


def test_a_long_loop_is_compiled_once():
    """Expansion is linear: each expression is compiled once, however often it runs."""
    text = "P0 = (250, 0, 50, 0)\nFOR i = 1 TO 10000\n  MOVL P0 + (0, (i - 5000) * 0.01, 0, 0)\nNEXT\n"
    expander = Expander(default_robot(), load_units(text, None, None))
    program = expander.run()
    assert len(program.moves) == 10000
    assert program.moves[-1].target.values == (250.0, 50.0, 50.0, 0.0)
    assert len(expander.compiled) == 3        # FOR's two bounds and the target


def test_the_expansion_bound_stops_a_long_program(monkeypatch):
    monkeypatch.setattr(expand_module, "MAX_EXPANDED", 50)
    with pytest.raises(ProgramError) as info:      # foreseen after the outer loop's first pass
        compile_program("FOR i = 1 TO 20\n  FOR j = 1 TO 20\n    WAIT 0\n  NEXT\nNEXT")
    (d,) = info.value.diagnostics
    assert d.message == ("FOR i (line 1) would run 20 passes of 42 statements each: 840 in all, "
                         "more than the compiler's budget of 50 statements") and d.span.line == 1
    with pytest.raises(ProgramError) as info:      # a WHILE: as it goes
        compile_program("n = 0\nWHILE n < 20\n  FOR j = 1 TO 2\n    WAIT 0\n  NEXT\n"
                        "  n = n + 1\nWEND")
    (d,) = info.value.diagnostics
    assert "the program runs more than 50 statements in its loops and calls" in d.message
    assert d.span.line in (3, 4, 6) and ", in WHILE pass " in d.message


def test_the_examples_of_the_language_reference_compile():
    import re

    doc = (ROOT / "docs" / "language.md").read_text()
    part = doc[doc.index("## Expressions"):doc.index("## Files: INCLUDE")]
    blocks = [b for b in re.findall(r"```\n(.*?)```", part, re.S) if "error:" not in b]
    assert len(blocks) == 3
    names = {"P1": "(300, 0, 50, 0)", "P2": "(250, 40, 20, 0)", "HOME": "J(0, 90, 0, 0)",
             "GRID": "(250, -100, 40, 0)", "PITCH": "10", "PARTS": "12", "LIFT": "20"}
    for block in blocks:
        defined = "".join(f"{n} = {v}\n" for n, v in names.items() if f"{n} = " not in block)
        assert compile_program(defined + block).moves
