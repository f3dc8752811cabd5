"""Random text and random mutations of valid programs: only the project's own error, no crash."""

import os
from pathlib import Path

from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from scaractl.errors import ProgramError
from scaractl.lang import compile_program, decode

EXAMPLES = int(os.environ.get("SCARACTL_HYPOTHESIS", "1500"))
ROOT = Path(__file__).resolve().parents[1]
VALID = [p.read_text() for p in sorted((ROOT / "programs").glob("*.scr"))]
ALPHABET = "MOVJLCSPINEDAHTZRKWJV0123456789.,()=%#;+- \t\nmsdegrad/^PQXe_"
#: Lines of the constructs that are more than one word: blocks, calls, expressions, files.
FLOW = ["FOR i = 1 TO 3", "FOR k = 0 TO 1 STEP 0.25", "NEXT", "NEXT i", "WHILE n < 3", "n = n + 1",
        "n = 0", "WEND", "IF i > 1 THEN", "ELSE", "ENDIF", "PROC pick(p, h)", "ENDPROC",
        "CALL pick(P, 10)", "CALL pick(Here, i * 2)", "P = (300, 0, 50, 0)",
        "MOVL P + (0, 0, h, 0)", "MOVL Offs(P, i, 0, 5) V=50 %", "MOVL P :Z(P.z + 1 / i)",
        "MOVJ J(0, 90, 0, 0) :J1(sin(i) * 10)", "SPEED 20 %", "ACCEL atan2(1, i) * 1 mm/s^2",
        "X = sqrt(i - 2) + max(1, i) - abs(-i) * tan(45)", 'INCLUDE "no.scr"', 'POINTS "a.pts"',
        "WAIT i * 10 ms", "MOVL (P.x, P.y + i, 50, P.phi)"]
FLOW_ALPHABET = ALPHABET + "<>*:\".FORWHIXNDTP"


def compiles_or_reports(text: str) -> None:
    try:
        compile_program(text, path="fuzz.scr")
    except ProgramError as error:
        assert error.diagnostics
        for d in error.diagnostics:
            assert d.message
            if d.span is not None:
                assert d.span.line >= 1 and d.span.column >= 1
        str(error)   # renders


@settings(max_examples=EXAMPLES, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(st.text(alphabet=ALPHABET, max_size=200))
def test_random_text_never_crashes(text):
    compiles_or_reports(text)


@settings(max_examples=EXAMPLES, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(st.sampled_from(VALID), st.lists(st.tuples(st.integers(0, 10_000), st.integers(0, 4),
                                                  st.text(alphabet=ALPHABET, max_size=6)),
                                        min_size=1, max_size=4))
def test_mutated_programs_never_crash(source, edits):
    text = source
    for pos, cut, insert in edits:
        pos %= len(text) + 1
        text = text[:pos] + insert + text[pos + cut:]
    compiles_or_reports(text)


@settings(max_examples=EXAMPLES // 3, deadline=None)
@given(st.binary(max_size=120))
def test_random_bytes_never_crash(data):
    try:
        text = decode(data)
    except ProgramError:
        return
    compiles_or_reports(text)


@settings(max_examples=EXAMPLES // 3, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(st.lists(st.sampled_from(FLOW), max_size=14),
       st.lists(st.tuples(st.integers(0, 10_000), st.integers(0, 4),
                          st.text(alphabet=FLOW_ALPHABET, max_size=6)), max_size=3))
def test_programs_of_the_new_constructs_never_crash(lines, edits):
    text = "\n".join(lines)
    for pos, cut, insert in edits:
        pos %= len(text) + 1
        text = text[:pos] + insert + text[pos + cut:]
    compiles_or_reports(text)
