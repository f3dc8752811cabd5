"""Wrong programs of the new constructs: each reported at its line and column, with the
iteration or call chain where it happened, and the file when it is an included one."""

import pytest

from scaractl.errors import ProgramError
from scaractl.lang import compile_program, load_program

P = "P1 = (300, 0, 50, 0)\nHOME = J(0, 90, 0, 0)\n"     # lines 1 and 2 of the cases below

# (program text, line, column, words the first message must contain)
CASES = [
    # expressions
    ("X = 1 / 0", 1, 9, "division by zero: '0' is 0"),
    ("X = 1 / (2 - 2)", 1, 9, "division by zero: '(2 - 2)' is 0"),
    ("X = P1 / 0", 3, 10, "division by zero"),
    ("X = sqrt(-1)", 1, 10, "sqrt of a negative number: '-1' is -1"),
    ("X = sqrt(2 mm)", 1, 10, "sqrt of mm: that unit has no square root"),
    ("X = 1e200 * 1e200", 1, 5, "'1e200 * 1e200' is not a finite number"),
    ("X = tan(90) * 1e300", 1, 5, "is not a finite number"),
    ("X = Y + 1", 1, 5, "unknown name 'Y' (defined: none)"),
    ("X = 1\nZ = x + y", 2, 9, "unknown name 'y' (defined: X)"),
    ("MOVL Q", 1, 6, "unknown point 'Q'"),
    ("X = 3 mm + 2 s", 1, 5, "'+' needs one unit on both sides, got mm and s"),
    ("IF 2 mm < 3 deg\nENDIF", 1, 4, "'<' needs one unit on both sides, got mm and deg"),
    ("X = sin(3 mm)", 1, 9, "sin takes an angle (deg or rad; bare: deg), got mm"),
    ("X = atan2(1)", 1, 5, "atan2 takes two numbers of one unit (y, x), got 1 value"),
    ("X = min(1 mm, 2 s)", 1, 15, "min takes numbers of one unit, got mm and s"),
    ("X = sin(P1)", 3, 9, "the value of sin must be a number, got a Cartesian point 'P1'"),
    ("X = P1 + 1", 3, 5, "'+' cannot take a Cartesian point and a number"),
    ("X = P1 + HOME", 3, 5, "'+' cannot take a Cartesian point and a joint point"),
    ("X = P1 * 2 mm", 3, 5, "a point scales by a bare number, got mm"),
    ("X = P1 * P1", 3, 5, "'*' cannot take a Cartesian point and a Cartesian point"),
    ("X = P1 < 3", 3, 5, "'<' compares numbers, got a Cartesian point and a number"),
    ("X = P1.j1", 3, 8, "a Cartesian point has no coordinate 'j1'"),
    ("X = HOME.z", 3, 10, "a joint point has no coordinate 'z'"),
    ("X = (1 + 2).z", 1, 5, "the point before '.z' must be a point, got a number"),
    ("MOVL P1 :Q(3)", 3, 10, "a Cartesian point has no coordinate 'q'"),
    ("MOVL P1 :Z(3 deg)", 3, 12, "z is a length: unit 'deg' does not fit"),
    ("MOVL Offs(HOME, 1, 2, 3)", 3, 11, "Offs takes a Cartesian point, got a joint point 'HOME'"),
    ("MOVL Offs(P1, 1, 2)", 3, 6, "offs takes a Cartesian point and dx, dy, dz (mm), got 3 values"),
    ("MOVL Offs(P1, 1 s, 0, 0)", 3, 15, "Offs x is a length: unit 's' does not fit"),
    ("MOVL P1 + (1e6, 0, 0, 0)", 3, 6, "x of 'P1 + (1e6, 0, 0, 0)' = 1.0003e+06 mm is beyond any arm"),
    ("MOVL 5", 1, 6, "a target must be a point, got a number '5'"),
    ("SPEED P1", 3, 7, "expected a number, got a Cartesian point 'P1'"),
    ("MOVL (300, P1, 50, 0)", 3, 12, "y must be a number, got a Cartesian point 'P1'"),
    ("SPEED 2 * 1e6", 1, 7, "SPEED 2 * 1e6 (= 2e+06) is beyond any arm"),
    ("MOVL P1 V=60 mm / 2", 3, 11, "V= is a speed: unit 'mm' does not fit"),
    ("sin = 3", 1, 1, "'sin' is a function; choose another name"),
    ("HERE = (300, 0, 50, 0)\nMOVJ HERE", 1, 1, "'HERE' is a keyword of the language"),
    ("AND = 3", 1, 1, "'AND' is a keyword of the language; choose another name"),
    ("FOR to = 1 TO 2\nNEXT", 1, 5, "'to' is a keyword of the language"),
    ("X = 3\nX = (1, 2, 3, 4)", 2, 1, "'X' is a number; it cannot become a Cartesian point"),
    ("X = 3\nX = 4", 2, 1, "name 'X' is already defined"),
    ("X = inf", 1, 5, "non-finite number 'inf'"),
    ("X = ((((1)", 1, 11, "missing ')'"),
    ("X = 1 +", 1, 8, "missing argument"),
    ("X = " + "-" * 2000 + "1", 1, 1, "this line nests too deeply"),
    ("X = " + "sin(" * 300 + "1" + ")" * 300, 1, 1, "nests too deeply"),
    ("X = (1, 2, 3, 4)" + " :Z(1)" * 300, 1, 1, "nests too deeply"),
    # percent speeds
    ("SPEED 120 %", 1, 7, "SPEED must be in (0, 100] %, got 120 %"),
    ("ACCEL 101 %", 1, 7, "ACCEL must be in (0, 100] %"),
    ("SPEED 0 %", 1, 7, "SPEED must be in (0, 100] %, got 0 %"),
    ("MOVL P1 V=200 %", 3, 11, "V= must be in (0, 100] %"),
    ("MOVL P1 DEC=-5 %", 3, 13, "DEC= must be in (0, 100] %"),
    ("JERK 50 %", 1, 6, "JERK is a jerk: unit '%' does not fit"),
    # blocks
    ("FOR i = 1 TO 3\nMOVL (300, 0, 50, 0)", 1, 1, "FOR i has no NEXT"),
    ("NEXT", 1, 1, "NEXT without FOR"),
    ("WEND", 1, 1, "WEND without WHILE"),
    ("ELSE", 1, 1, "ELSE without IF"),
    ("ENDIF", 1, 1, "ENDIF without IF"),
    ("ENDPROC", 1, 1, "ENDPROC without PROC"),
    ("WHILE 1\nNEXT\nWEND", 2, 1, "NEXT cannot close WHILE (line 1): it needs WEND"),
    ("FOR i = 1 TO 2\nWHILE 0\nNEXT", 2, 1, "WHILE has no WEND"),
    ("FOR i = 1 TO 2\nNEXT j", 2, 1, "NEXT j does not match FOR i (line 1)"),
    ("IF 1\nELSE\nELSE\nENDIF", 3, 1, "a second ELSE for the IF of line 1"),
    ("FOR i = 1 TO 2\nELSE\nNEXT", 2, 1, "ELSE inside FOR i (line 1): ELSE belongs to an IF"),
    ("IF 1\nPROC a\nENDPROC\nENDIF", 2, 1, "PROC a inside IF (line 1): a PROC is defined at the top"),
    ("FOR i = 1 TO 2\nINCLUDE \"x.scr\"\nNEXT", 2, 1, "INCLUDE inside FOR i (line 1)"),
    ("\n".join(["FOR i = 1 TO 1"] * 40 + ["NEXT"] * 40), 33, 1, "blocks nest more than 32 deep"),
    ("FOR i = 1 TO 3 STEP 0\nNEXT", 1, 21, "STEP 0 never ends the loop"),
    ("FOR i = 1 mm TO 3 s\nNEXT", 1, 17, "FOR i: the bounds and the STEP need one unit, got mm and s"),
    ("FOR i = 1 TO 1e300\nNEXT", 1, 1, "FOR i would run 1e+300 times, more than the 1,000,000"),
    ("FOR P1 = 1 TO 2\nNEXT", 3, 5, "'P1' is a Cartesian point; a FOR counts with a number"),
    ("WHILE 1\nWEND", 1, 1, "WHILE ran 100,000 times and its condition is still true"),
    ("n = 0\nWHILE n < 5\nMOVL (300, 0, 50, 0)\nWEND", 2, 1, "WHILE ran 100,000 times"),
    ("IF 3 mm\nENDIF", 1, 4, "a condition is a comparison or a bare number, got a mm value"),
    ("IF P1\nENDIF", 3, 4, "a condition is a comparison or a bare number, got a Cartesian point"),
    # procedures
    ("PROC a()\nCALL a\nENDPROC\nCALL a", 2, 1, "recursion: a -> a"),
    ("PROC a\nCALL b\nENDPROC\nPROC b\nIF 0\nCALL a\nENDIF\nENDPROC", 6, 1, "recursion: a -> b -> a"),
    ("\n".join(f"PROC p{k}\nCALL p{(k + 1) % 3000}\nENDPROC" for k in range(3000)), 8999, 1,
     "recursion: p0 -> p1 -> p2 -> ... (2995 more) -> p2998 -> p2999 -> p0"),
    ("CALL nope(1)", 1, 6, "unknown PROC 'nope' (defined: none)"),
    ("PROC pick(p)\nENDPROC\nCALL pik(P1)", 5, 6, "unknown PROC 'pik' (defined: pick)"),
    ("PROC a(x)\nENDPROC\nCALL a(1, 2)", 3, 1, "PROC a takes 1 value (x), got 2"),
    ("PROC a\nENDPROC\nPROC A\nENDPROC", 3, 6, "PROC A is already defined"),
    ("PROC a(x, y, X)\nENDPROC", 1, 14, "PROC a names 'X' twice"),
    ("PROC a(max)\nENDPROC", 1, 8, "'max' is a function; choose another name"),
    ("PROC a(step)\nENDPROC", 1, 8, "'step' is a keyword of the language"),
    ("PROC go(p)\nMOVL p\nENDPROC\nCALL go(5)", 2, 6, "a target must be a point, got a number 'p', "
     "in CALL go(5) (line 4)"),
    # errors inside loops and calls name the iteration and the chain
    ("FOR i = 1 TO 3\nMOVL (300, 0, 50, 0) V=i - 2\nNEXT", 2, 24,
     "V= must be > 0 mm/s, got i - 2 (= -1), in FOR i = 1 (line 1) (and 1 more time)"),
    ("PROC pick(n)\nMOVL (300, 0, 50 + n * 1e6, 0)\nENDPROC\nFOR i = 3 TO 1 STEP -1\nCALL pick(i)\nNEXT",
     2, 15, "z = 50 + n * 1e6 (= 3.00005e+06) is beyond any arm: allowed magnitudes are up to "
     "1e+06 mm, in FOR i = 3 (line 4), CALL pick(3) (line 5) (and 2 more times)"),
    ("FOR i = 1 TO 2\nIF i = 2\nMOVL (300, 0, 50, 0) V=0\nENDIF\nNEXT", 3, 24,
     "V= must be > 0 mm/s, got 0, in FOR i = 2 (line 1)"),
    # files: a program given as text has no directory to look in
    ('INCLUDE "x.scr"', 1, 9, "INCLUDE needs the program's own file to find 'x.scr'"),
    ('POINTS "cell.pts"', 1, 8, "POINTS needs the program's own file"),
]


@pytest.mark.parametrize("text, line, column, words", CASES)
def test_wrong_program_is_reported_at_its_place(text, line, column, words):
    source = (P + text) if "P1" in text or "HOME" in text else text
    with pytest.raises(ProgramError) as info:
        compile_program(source, path="<bad>")
    first = info.value.diagnostics[0]
    assert (first.span.line, first.span.column) == (line, column), str(info.value)
    assert words in first.message, str(info.value)
    assert str(info.value).startswith(f"<bad>:{line}:{column}: error: ")


def test_there_are_at_least_forty_new_wrong_programs():
    assert len(CASES) >= 40


def _tree(tmp_path, files: dict[str, str]):
    for name, text in files.items():
        (tmp_path / name).parent.mkdir(parents=True, exist_ok=True)
        (tmp_path / name).write_text(text)
    return tmp_path / "main.scr"


@pytest.mark.parametrize("files, where, words", [
    ({"main.scr": 'INCLUDE "lib.scr"\nCALL up(2)\n',
      "lib.scr": "PROC up(h)\n  MOVL (300, 0, 50 / (h - 2), 0)\nENDPROC\n"},
     "lib.scr:2:22", "division by zero: '(h - 2)' is 0, in CALL up(2) (main.scr:2)"),
    ({"main.scr": 'SPEED 30\nINCLUDE "sub/a.scr"\n', "sub/a.scr": 'INCLUDE "b.scr"\n',
      "sub/b.scr": "MOVL (300, 0, 50, 0) V=-1\n"},
     "b.scr:1:24", "V= must be > 0 mm/s, got -1, in INCLUDE 'sub/a.scr' (main.scr:2), "
     "INCLUDE 'b.scr' (a.scr:1)"),
    ({"main.scr": 'INCLUDE "lib.scr"\n', "lib.scr": "MOVL (300, 0, 50, 0\n"},
     "lib.scr:1:20", "missing ')' to close the point"),
    ({"main.scr": 'INCLUDE "lib.scr"\n', "lib.scr": "FOR i = 1 TO 2\n"},
     "lib.scr:1:1", "FOR i has no NEXT"),
    ({"main.scr": 'INCLUDE "missing.scr"\n'}, "main.scr:1:9",
     "INCLUDE file 'missing.scr': cannot read"),
    ({"main.scr": 'INCLUDE "a.scr"\n', "a.scr": 'INCLUDE "b.scr"\n', "b.scr": 'INCLUDE "a.scr"\n'},
     "b.scr:1:9", "INCLUDE cycle: a.scr -> b.scr -> a.scr"),
    ({"main.scr": 'INCLUDE "main.scr"\n'}, "main.scr:1:9", "INCLUDE cycle: main.scr -> main.scr"),
    ({"main.scr": 'POINTS "cell.pts"\nMOVL A\n', "cell.pts": "A = (300, 0, 50, 0)\nMOVL A\n"},
     "cell.pts:2:1", "a points file holds named points, one a line"),
    ({"main.scr": 'POINTS "cell.pts"\n', "cell.pts": "A = (300, 0, 50 + 1, 0)\n"},
     "cell.pts:1:1", "a points file holds named points, one a line"),
    ({"main.scr": 'POINTS "cell.pts"\n', "cell.pts": "A = (300, 0, 50 deg, 0)\n"},
     "cell.pts:1:14", "z is a length: unit 'deg' does not fit"),
    ({"main.scr": 'POINTS "cell.pts"\n', "cell.pts": "A = (300, 0, 50, 0)\nA = (1, 2, 3, 4)\n"},
     "cell.pts:2:1", "point 'A' is already defined"),
    ({"main.scr": 'POINTS "cell.pts"\n', "cell.pts": "A = (300, 0\n"},
     "cell.pts:1:12", "missing ')' to close the point"),
    ({"main.scr": 'POINTS "cell.pts"\n', "cell.pts": b"A = (3\xff0, 0, 50, 0)\n"},
     "main.scr:1:8", "POINTS file 'cell.pts', line 1: byte 0xff is not UTF-8"),
])
def test_errors_in_files_name_the_file_line_and_column(tmp_path, files, where, words):
    for name, text in files.items():
        path = tmp_path / name
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_bytes(text if isinstance(text, bytes) else text.encode())
    with pytest.raises(ProgramError) as info:
        load_program(tmp_path / "main.scr")
    rendered = str(info.value)
    first = rendered.splitlines()[0]
    assert first.startswith(str(tmp_path)) and f"{where}: error: " in first, rendered
    assert words in first, rendered
    assert "^" in rendered.splitlines()[2]      # the file's own line, with a caret under it


def test_an_error_in_an_included_file_shows_that_files_line(tmp_path):
    (tmp_path / "lib.scr").write_text("# the library\nLIFT = 10 s\nMOVL (300, 0, LIFT, 0)\n")
    (tmp_path / "main.scr").write_text('SPEED 30\nINCLUDE "lib.scr"\n')
    with pytest.raises(ProgramError) as info:
        load_program(tmp_path / "main.scr")
    lines = str(info.value).splitlines()
    assert lines[0].endswith("lib.scr:3:15: error: z is a length: unit 's' does not fit, in "
                             "INCLUDE 'lib.scr' (main.scr:2)")
    assert lines[1:3] == ["  MOVL (300, 0, LIFT, 0)", "                ^^^^"]


def test_all_independent_errors_are_reported_at_once():
    text = "X = 1 / 0\nMOVL Q\nFOR i = 1 TO 2\n  SPEED -i\nNEXT\nCALL nope\n"
    with pytest.raises(ProgramError) as info:
        compile_program(text)
    assert [(d.span.line, d.span.column) for d in info.value.diagnostics] == [
        (6, 6), (1, 9), (2, 6), (4, 9)]       # the CALLs are checked before the run


def test_a_syntax_error_in_an_included_file_names_the_includes(tmp_path):
    (tmp_path / "syn.scr").write_text("MOVL ((\n")
    (tmp_path / "mid.scr").write_text('INCLUDE "syn.scr"\n')
    main = tmp_path / "main.scr"
    main.write_text('START (250, 0, 50, 0)\nINCLUDE "mid.scr"\n')
    with pytest.raises(ProgramError) as info:
        load_program(main)
    (d,) = info.value.diagnostics
    assert d.span.source.path.endswith("syn.scr") and (d.span.line, d.span.column) == (1, 8)
    assert d.message == ("missing ')' to close the point, in INCLUDE 'mid.scr' (main.scr:2), "
                         "INCLUDE 'syn.scr' (mid.scr:1)")
