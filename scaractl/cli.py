"""The command line: thin commands over the library.

Each command parses its options, calls one library function and turns the library's
:class:`~scaractl.errors.ScaraError` into a message on stderr and an exit code
(0 success, 2 the program is wrong, 3 a file could not be read or written, 1 anything else).
"""

from __future__ import annotations

import functools
import json
from pathlib import Path
from typing import Optional

import typer
from rich.console import Console
from rich.table import Table

from scaractl.errors import EXIT_OTHER, ScaraError
from scaractl.kinematics.robot import load_robot
from scaractl.lang import Program, load_program

app = typer.Typer(add_completion=False, no_args_is_help=True, pretty_exceptions_enable=False,
                  help="Robot programs to SCARA joint streams: check, run, compare, view, bench.")
out = Console(highlight=False)
err = Console(stderr=True, highlight=False)

RobotOpt = typer.Option(None, "--robot", help="Robot configuration (TOML); default: the paper's arm.")


def reports_errors(command):
    """Turn the library's errors into a message on stderr and the contract's exit code."""

    @functools.wraps(command)
    def wrapper(*args, **kwargs):
        try:
            return command(*args, **kwargs)
        except ScaraError as error:
            err.print(str(error), markup=False, soft_wrap=True)
            raise typer.Exit(error.exit_code) from None
        except KeyboardInterrupt:
            err.print("interrupted")
            raise typer.Exit(EXIT_OTHER) from None

    return wrapper


def _target_text(pose) -> str:
    if pose is None:
        return ""
    values = ", ".join(f"{v:g}" for v in pose.values)
    literal = f"J({values})" if pose.is_joint else f"({values})"
    return f"{pose.name} {literal}" if pose.name else literal


def moves_table(program: Program) -> Table:
    table = Table(title=f"{program.path or 'program'}", title_justify="left")
    for name, justify in (("line", "right"), ("kind", "left"), ("target", "left"),
                          ("feed [mm/s]", "right"), ("zone [mm]", "right"), ("profile", "left")):
        table.add_column(name, justify=justify)
    for move in program.moves:
        if move.kind == "WAIT":
            feed, target = "", f"{move.duration:g} s"
        elif move.kind == "MOVJ":
            feed, target = f"{move.joint_speed * 100:g} %", _target_text(move.target)
        else:
            feed = f"{move.feed:g}"
            target = "  ".join(_target_text(p) for p in move.targets)
        table.add_row(str(move.line), move.kind, target, feed,
                      f"{move.zone:g}" if move.is_cartesian else "", move.profile)
    return table


@app.command()
@reports_errors
def check(program: Path = typer.Argument(..., help="Program file (.scr)."),
          robot: Optional[Path] = RobotOpt) -> None:
    """Parse and check a program; print its moves."""
    prog = load_program(program, load_robot(robot))
    out.print(moves_table(prog))
    kinds = {}
    for m in prog.moves:
        kinds[m.kind] = kinds.get(m.kind, 0) + 1
    parts = ", ".join(f"{n} {k}" for k, n in kinds.items()) or "no motion"
    changes = f", {len(prog.feed_changes)} timed feed change(s)" if prog.feed_changes else ""
    out.print(f"{program}: ok: {len(prog.moves)} moves ({parts}){changes}, "
              f"cycle {prog.cycle * 1e3:g} ms")


def main() -> None:  # pragma: no cover - the console script
    app()


if __name__ == "__main__":  # pragma: no cover
    main()
