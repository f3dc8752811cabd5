"""A piece of a program parsed on its own, numbered as part of the program (a long program's
blocks, an online append): ``parse(piece, first_line=k)`` gives the AST and the errors of the
piece at line k of a longer text, every span naming the program's line."""

from pathlib import Path

import pytest

from scaractl.errors import ProgramError
from scaractl.kinematics.robot import default_robot
from scaractl.lang import compile_program
from scaractl.lang.incremental import Compiled
from scaractl.lang.parser import parse
from scaractl.lang.values import Problem

from random_programs import statements

ROBOT = default_robot()
PROGRAMS = Path(__file__).resolve().parents[1] / "programs"
#: Lines the parser refuses, each in its own way: syntax, a keyword misspelt, a value out of
#: range, a unit of the wrong kind, a name not defined, a number beyond floating point.
WRONG = ["MOVL (250, 0, 50, 0", "MOVX (250, 0, 50, 0)", "SPEED -5", "SPEED 3 s",
         "ZONE 2 deg", "MOVL (250, 0, 50, 0) V=", "CYCLE 0 ms", "MOVL (1e999, 0, 50, 0)",
         "X = (1 + )", "MOVL P7", "FOR i = 1 TO", "WAIT", "DOUT 1 MAYBE"]


def outcome(text: str, first_line: int = 1):
    """The statements, or the diagnostics of the error, of ``text`` parsed with its first
    line numbered ``first_line``."""
    try:
        return parse(text, first_line=first_line).statements
    except (ProgramError, Problem) as error:
        return error.diagnostics


def pieces():
    for path in sorted(PROGRAMS.glob("*.scr")):
        yield path.name, path.read_text()
    for seed in range(20):
        yield f"random {seed}", "\n".join(statements(seed, 40)) + "\n"
    for k, line in enumerate(WRONG):
        yield f"wrong {k}", f"MOVL (250, 0, 50, 0)\n{line}\nMOVL (260, 0, 50, 0)\n{line}\n"


@pytest.mark.parametrize("name,text", list(pieces()), ids=lambda x: x if len(x) < 40 else None)
@pytest.mark.parametrize("first_line", [2, 1000, 123_457])
def test_a_piece_parses_as_it_does_at_its_place(name, text, first_line):
    at_its_place = outcome("\n" * (first_line - 1) + text)
    assert outcome(text, first_line) == at_its_place
    assert at_its_place != outcome(text)        # the numbers are the program's, not the piece's


def test_a_wrong_line_in_a_later_piece_is_the_whole_programs_error():
    """Compiled piece by piece (:meth:`Compiled.then`), a wrong line in the third piece is
    reported as the whole program reports it: the same messages on the same lines."""
    head, moves = "CYCLE 2 ms\nSPEED 100\n", "MOVL (250, 0, 50, 0)\nMOVL (260, 0, 50, 0)\n" * 300
    for line in WRONG:
        piece = f"MOVL (255, 5, 50, 0)\n{line}\n"
        with pytest.raises(ProgramError) as whole:
            compile_program(head + moves + moves + piece, ROBOT)
        with pytest.raises(ProgramError) as pieces:
            Compiled.start(ROBOT).then(head + moves[:-1]).then(moves[:-1]).then(piece[:-1])
        assert [(d.message, d.span.line if d.span else None) for d in pieces.value.diagnostics] \
            == [(d.message, d.span.line if d.span else None) for d in whole.value.diagnostics]
        assert all(d.span is None or d.span.line == 1204 for d in whole.value.diagnostics), line
