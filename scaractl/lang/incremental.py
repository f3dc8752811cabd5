"""A program compiled piece by piece: the online queue's statements as they come.

Each piece runs with the language state the pieces before it left: names, points and PROCs
defined so far, the modal settings (speeds, zones, profile, hand), the current pose (``Here``)
and the count of statements run in loops and calls; the moves compiled before are kept. The
program of all pieces is the program of their text joined by newlines (``compile_program``),
as long as each piece is whole: its blocks (FOR ... NEXT, PROC ... ENDPROC, ...) closed in it.
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from pathlib import Path

from scaractl.errors import ProgramError
from scaractl.kinematics.robot import Robot
from scaractl.lang.collector import collector_paused
from scaractl.lang.expand import Expander
from scaractl.lang.files import SourceFile, Unit, load_units
from scaractl.lang.moves import Program


@dataclass(frozen=True, eq=False)
class Compiled:
    """The pieces compiled so far: their program and the state the next piece starts from."""

    program: Program
    lines: int                   # lines of text so far (the next piece starts on lines + 1)
    expander: Expander

    @classmethod
    def start(cls, robot: Robot, path: str = "<queue>") -> "Compiled":
        """Nothing compiled yet."""
        expander = Expander(robot, Unit(SourceFile(path, ""), ()))
        return cls(expander.run(), 0, expander)

    def then(self, text: str, source: str | None = None, base: Path | None = None,
             keep: bool = True) -> "Compiled":
        """The pieces so far and ``text`` (its lines numbered after theirs); this one is left
        as it is. A piece with errors raises :class:`ProgramError` (its spans numbered in the
        whole program). ``source``: the whole program's text, for its messages; ``base``: the
        directory its INCLUDE and POINTS files are found in (None: they are errors).
        ``keep=False``: the program holds only this piece's moves and DOUTs (a long
        program compiled block by block, :mod:`scaractl.pipeline.blocked`); the moves before are only
        counted, so ``DOUT`` and the checks of ``CYCLE`` and ``START`` see them."""
        path = self.expander.main.file.path
        expander = self.expander.fork()
        if not keep:
            done = len(self.expander.resolver.moves)
            expander.resolver.moves = _Counted(done)
            expander.resolver.outputs = []          # (each DOUT numbered by the moves before)
        lines = text.count("\n") + 1
        try:
            with collector_paused(promote=False):
                expander.main = load_units(text, path, base, first_line=self.lines + 1)
                program = expander.run()
        except ProgramError as error:
            raise error.located(path, None) from None
        return Compiled(replace(program, path=path, source=source, files=expander.main.files()),
                        self.lines + lines, expander)


class _Counted(list):
    """A list of moves that counts ``before`` moves ahead of its own (dropped ones): its
    ``len`` is the program's count so far, its items the new moves only."""

    def __init__(self, before: int) -> None:
        super().__init__()
        self.before = before

    def __len__(self) -> int:
        return self.before + super().__len__()

    def __bool__(self) -> bool:
        return len(self) > 0
