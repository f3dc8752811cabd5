"""Wrong programs: each must be reported at its line and column with a clear message."""

import pytest

from scaractl.errors import ProgramError
from scaractl.lang import compile_program, decode

POINTS = "P1 = (300, 0, 50, 0)\nHOME = J(0, 90, 0, 0)\n"

# (program text, line, column, words the message must contain)
CASES = [
    # syntax
    ("MOVX P1", 1, 1, "unknown statement 'MOVX'"),
    ("MOVL", 1, 5, "missing argument: MOVL needs a point name"),
    ("MOVJ", 1, 5, "missing argument: MOVJ needs"),
    ("SPEED", 1, 6, "missing argument: SPEED needs a number"),
    ("CYCLE", 1, 6, "missing argument: CYCLE needs a number"),
    ("WAIT", 1, 5, "missing argument: WAIT needs a number"),
    ("MOVC (300, 10, 50, 0)", 1, 22, "MOVC needs a via point and an end point"),
    ("SPLINE", 1, 7, "SPLINE needs at least one point"),
    ("MOVL (300, 0, 50, 0", 1, 20, "missing ')'"),
    ("MOVL (300, , 50, 0)", 1, 12, "missing value before ','"),
    ("MOVL (300, 0, 50, )", 1, 19, "missing value in the point"),
    ("MOVL P1 F=30", 1, 9, "unknown option 'F' for MOVL"),
    ("MOVL P1 VEL=30", 1, 9, "unknown option 'VEL'"),
    ("MOVL P1 V 30", 1, 11, "missing '=' before '30'"),
    ("SPEED 30 km/h", 1, 10, "unknown unit 'km/h'"),
    ("SPEED 30kmh", 1, 9, "unknown unit 'kmh'"),
    ("WAIT 2 sec", 1, 8, "unknown unit 'sec'"),
    ("SPEED inf", 1, 7, "non-finite number 'inf'"),
    ("ZONE nan", 1, 6, "non-finite number 'nan'"),
    ("X = @", 1, 5, "unexpected character '@'"),
    ("MOVL P1 // comment", 1, 9, "unexpected character '/'"),
    ("SPEED 30 40", 1, 10, "expected 'AT t' or the end of the line"),
    ("MOVL P1 P1", 1, 9, "expected an option"),
    ("CYCLE 2 ms 3", 1, 12, "expected the end of the line"),
    ("= (1, 2, 3, 4)", 1, 1, "unexpected '='"),
    # names
    ("MOVL P9 V=30", 3, 6, "unknown point 'P9' (defined: P1, HOME)"),
    ("MOVL P2", 3, 6, "unknown point 'P2'"),
    ("P1 = (1, 2, 3, 4)", 3, 1, "point 'P1' is already defined"),
    ("PROFILE quintc", 3, 9, "unknown profile 'quintc'"),
    ("HAND left", 3, 6, "unknown hand 'left'"),
    # units of the wrong kind
    ("SPEED 10 s", 3, 7, "SPEED is a speed: unit 's' does not fit"),
    ("ACCEL 10 mm/s", 3, 7, "ACCEL is a acceleration"),
    ("JERK 10 mm/s^2", 3, 6, "JERK is a jerk"),
    ("CYCLE 4 mm", 3, 7, "CYCLE is a time"),
    ("ZONE 2 deg", 3, 6, "ZONE is a length"),
    ("MOVL (300 deg, 0, 50, 0)", 3, 7, "x is a length"),
    ("MOVJ J(0, 90 mm, 0, 0)", 3, 11, "j2 is a angle"),
    ("MOVL P1 V=30 mm/s^2", 3, 11, "V= is a speed"),
    ("JSPEED 50 mm/s", 3, 8, "JSPEED is a share"),
    ("WAIT 1 mm", 3, 6, "WAIT is a time"),
    # out of range
    ("SPEED -5", 3, 7, "SPEED must be > 0 mm/s, got -5"),
    ("SPEED 0", 3, 7, "SPEED must be > 0"),
    ("MOVL P1 V=-3", 3, 11, "V= must be > 0 mm/s, got -3"),
    ("CYCLE 0", 3, 7, "CYCLE must be in [0.01 ms, 1 s], got 0"),
    ("MOVL P1 V=", 3, 11, "missing value after V="),
    ("MOVL P1 ZONE =", 3, 15, "missing value after ZONE="),
    ("CALL", 3, 5, "missing argument: CALL needs the name of a PROC"),
    ("CYCLE 0 ms", 3, 7, "CYCLE must be in [0.01 ms, 1 s]"),
    ("CYCLE 2 s", 3, 7, "CYCLE must be in [0.01 ms, 1 s], got 2 s"),
    ("CYCLE 1e-310 s", 3, 7, "CYCLE must be in [0.01 ms, 1 s], got 1e-310 s"),
    ("JSPEED 120 %", 3, 8, "JSPEED must be in (0, 100] %, got 120 %"),
    ("JSPEED 0", 3, 8, "JSPEED must be in (0, 100] %"),
    ("MOVJ P1 VJ=101%", 3, 12, "VJ= must be in (0, 100] %"),
    ("ZONE -1", 3, 6, "ZONE must be >= 0 mm, got -1"),
    ("MOVL P1 ZONE=-2", 3, 14, "ZONE= must be >= 0 mm"),
    ("ACCEL 0", 3, 7, "ACCEL must be > 0"),
    ("DECEL -10", 3, 7, "DECEL must be > 0"),
    ("MOVL P1 ACC=0", 3, 13, "ACC= must be > 0"),
    ("WAIT -1 s", 3, 6, "WAIT must be >= 0 s"),
    ("SPEED 10 AT -1 s", 3, 13, "SPEED ... AT must be >= 0 s"),
    ("SPEED 1e999", 3, 7, "SPEED must be a finite number, got '1e999'"),
    # structure
    ("MOVL (300, 0, 50)", 3, 6, "a Cartesian point needs 4 values (x, y, z, phi), got 3"),
    ("MOVJ J(0, 90, 0)", 3, 6, "a joint point needs 4 values"),
    ("MOVJ P1 V=30", 3, 9, "V= does not apply to MOVJ"),
    ("MOVL P1 VJ=50%", 3, 9, "VJ= applies to MOVJ only"),
    ("MOVL P1 V=30 V=40", 3, 14, "option V= is given twice"),
    ("MOVL P1\nCYCLE 4 ms", 4, 1, "CYCLE must come before the first motion"),
    ("MOVL P1\nSTART HOME", 4, 1, "START must come once, before the first motion"),
    # a unit is ASCII: the long s (U+017F) is no s, though Unicode folds it to one
    ("MOVL P1 V=5 mm/\u017f", 3, 13, "unknown unit 'mm/\u017f'"),
    ("NEXT = 1", 3, 1, "NEXT is a keyword of the language, not a name"),
]


@pytest.mark.parametrize("text, line, column, words", CASES)
def test_wrong_program_is_reported_at_its_place(text, line, column, words):
    source = (POINTS + text) if line > 2 else text
    with pytest.raises(ProgramError) as info:
        compile_program(source, path="bad.scr")
    first = info.value.diagnostics[0]
    assert (first.span.line, first.span.column) == (line, column), str(info.value)
    assert words in first.message, str(info.value)
    rendered = str(info.value)
    assert rendered.startswith(f"bad.scr:{line}:{column}: error: ")
    assert "^" in rendered


def test_there_are_at_least_forty_wrong_programs():
    assert len(CASES) >= 40


def test_the_contract_example_renders_exactly():
    source = "HOME = J(0, 90, 0, 0)\nP1 = (300, 0, 50, 0)\nP2 = (300, 10, 50, 0)\n\n\n\nMOVL P9 V=30\n"
    with pytest.raises(ProgramError) as info:
        compile_program(source, path="programs/bad.scr")
    assert str(info.value).splitlines()[:3] == [
        "programs/bad.scr:7:6: error: unknown point 'P9' (defined: HOME, P1, P2)",
        "  MOVL P9 V=30",
        "       ^^",
    ]


def test_several_independent_errors_are_all_reported():
    source = "MOVX P1\nSPEED -1\nMOVL P7\nZONE 3 deg\nMOVL (1, 2\n"
    with pytest.raises(ProgramError) as info:
        compile_program(source, path="bad.scr")
    # syntax errors come first: the semantic pass needs a whole parse
    assert [d.span.line for d in info.value.diagnostics] == [1, 5]
    source = "SPEED -1\nMOVL P7\nZONE 3 deg\nJSPEED 0\n"
    with pytest.raises(ProgramError) as info:
        compile_program(source, path="bad.scr")
    assert [d.span.line for d in info.value.diagnostics] == [1, 2, 3, 4]


def test_hints_name_the_near_miss_and_the_accepted_units():
    with pytest.raises(ProgramError) as info:
        compile_program("P1 = (300, 0, 50, 0)\nMOVL p2")
    assert info.value.diagnostics[0].hint == "did you mean P1?"
    with pytest.raises(ProgramError) as info:
        compile_program("MOVJ (0, 0, 0, 0)\nWAIT 2 mm/s")
    assert "accepts s, ms" in info.value.diagnostics[0].hint


@pytest.mark.parametrize("data, line, column, words", [
    (b"MOVL (300, 0, 50, 0)\n\x00\x01\x02", 2, 1, "binary file"),
    (b"\x7fELF\x02\x01\x00\x00", 1, 7, "binary file"),
    (b"SPEED 30\nMOVL (3\xff0, 0, 50, 0)\n", 2, 8, "byte 0xff is not UTF-8"),
    (b"\xfe\xff", 1, 1, "byte 0xfe is not UTF-8"),
])
def test_bad_bytes_are_program_errors(data, line, column, words):
    with pytest.raises(ProgramError) as info:
        decode(data)
    d = info.value.diagnostics[0]
    assert (d.span.line, d.span.column) == (line, column)
    assert words in d.message


def test_values_are_never_clamped():
    program = compile_program("JSPEED 100 %\nSPEED 0.001\nZONE 0\nMOVL (300, 0, 50, 0) V=0.001")
    move = program.moves[0]
    assert move.feed == 0.001 and move.joint_speed == 1.0 and move.zone == 0.0
    with pytest.raises(ProgramError, match=r"V=1e-6 is too small: allowed \[0.001, 1e\+06\] mm/s"):
        compile_program("MOVL (300, 0, 50, 0) V=1e-6")


def test_a_long_line_is_shown_around_its_error():
    """A hostile 4 000-character line: the message shows SHOWN characters around the span,
    marked '...', with the caret under it (was: the whole line)."""
    from scaractl.errors import SHOWN

    text = "x = " + "+".join(["1"] * 2000) + " + y9\nMOVL (300, 0, 50, 0)\n"
    with pytest.raises(ProgramError) as caught:
        compile_program(text, path="long.scr")
    source, caret = caught.value.render().splitlines()[1:3]
    assert source.startswith("  ...") and len(source) <= 2 + 3 + SHOWN + 3, source
    column = caret.index("^")
    assert source[column:column + 2] == "y9" and caret.strip("^ ") == "", (source, caret)
