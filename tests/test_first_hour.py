"""What a new user trips over (issue 30): option suggestions, folded plan errors, check's
JUMP columns, compare's completion, the README's first command, the arm's documented
geometry."""

import os
import re
import subprocess
import sys
from pathlib import Path

import pytest
from rich.console import Console
from typer.testing import CliRunner

from scaractl.cli.main import app
from scaractl.errors import ProgramError
from scaractl.kinematics.robot import load_robot
from scaractl.lang import compile_program
from scaractl.cli.render import moves_table
from scaractl.motion.planned import build

ROOT = Path(__file__).resolve().parents[1]
runner = CliRunner()
P = "P1 = (300, 0, 50, 0)\nP2 = (300, 50, 50, 0)\n"


def test_a_jump_option_is_suggested_with_limz_and_arch():
    with pytest.raises(ProgramError) as info:
        compile_program(P + "JUMP P1 LIMIT 90\n")
    d = info.value.diagnostics[0]
    assert "expected an option (LIMZ z, ARCH a, b, VJ=, ZONE=)" in d.message
    assert d.hint == "did you mean LIMZ?"
    with pytest.raises(ProgramError) as info:
        compile_program(P + "JUMP3 P1 ARC 5, 5\n")
    assert info.value.diagnostics[0].hint == "did you mean ARCH?"
    assert "(LIMZ z, ARCH a, b, V=, ZONE=, ACC=, DEC=)" in info.value.diagnostics[0].message


def test_plan_errors_in_a_loop_fold_as_compile_errors():
    text = P + "LIMZ 100\nFOR i = 1 TO 15\nJUMP P1\nARCH 70, 70\nJUMP P2\nNEXT\n"
    with pytest.raises(ProgramError) as info:
        build(compile_program(text))
    ds = info.value.diagnostics
    assert len(ds) == 2, [d.message for d in ds]
    assert ds[0].message.endswith("in FOR i = 1 (line 4) (and 14 more times)"), ds[0].message
    assert ds[1].message.endswith("in FOR i = 2 (line 4) (and 13 more times)"), ds[1].message
    assert ds[0].hint.startswith("ARCH 50, 50 on this JUMP")


def _table_text(program) -> str:
    console = Console(width=300, record=True, file=open(os.devnull, "w"))
    console.print(moves_table(program))
    return console.export_text()


def test_check_shows_a_jumps_speed_limz_and_arch_in_their_own_columns():
    prog = compile_program(P + "MOVL P2 V=30\nJSPEED 80 %\nJUMP P1 LIMZ 120 ARCH 10, 20\n")
    text = _table_text(prog)
    header = next(line for line in text.splitlines() if "feed [mm/s]" in line)
    names = [c.strip() for c in re.split(r"[┃│]", header) if c.strip()]
    assert names == ["line", "kind", "target", "feed [mm/s]", "joint speed [%]", "zone [mm]",
                     "LIMZ [mm]", "ARCH [mm]", "profile"]
    row = next(line for line in text.splitlines() if "JUMP" in line)
    cells = [c.strip() for c in re.split(r"[┃│]", row)][1:-1]
    assert cells[3:8] == ["", "80", "0", "120", "10, 20"], cells
    assert "%" not in row


def test_check_lists_a_long_programs_first_moves_and_counts_the_rest(tmp_path):
    """As many moves as its timing table lists (a screen of tables, not the whole program)."""
    from scaractl.cli.main import MOVES_SHOWN

    lines = [f"MOVJ ({250 + 20 * (k % 2)}, {k % 7 * 5}, 50, 0)" for k in range(MOVES_SHOWN + 37)]
    program = tmp_path / "long.scr"
    program.write_text("\n".join(lines) + "\n")
    result = runner.invoke(app, ["check", str(program)], env={"COLUMNS": "200"})
    assert result.exit_code == 0, result.output
    rows = [line for line in result.output.splitlines() if re.match(r"│\s+\d+ │ MOVJ", line)]
    assert len(rows) == MOVES_SHOWN and rows[-1].split()[1] == str(MOVES_SHOWN)
    assert "... and 37 more moves\n" in result.output


SCRIPT = str(Path(sys.executable).parent / "scaractl")


def test_compare_completes_profile_names():
    env = dict(os.environ, _SCARACTL_COMPLETE="complete_bash", COMP_WORDS="scaractl compare trapezoid v",
               COMP_CWORD="3")
    out = subprocess.run([SCRIPT], env=env, capture_output=True, text=True, timeout=60).stdout
    assert out.split() == ["vs"], out
    env.update(COMP_WORDS="scaractl compare q", COMP_CWORD="2")
    out = subprocess.run([SCRIPT], env=env, capture_output=True, text=True, timeout=60).stdout
    assert out.split() == ["quintic"], out


def test_the_readmes_first_command_writes_where_gitignore_covers():
    first = (ROOT / "README.md").read_text().split("```bash\n", 1)[1].splitlines()[0]
    target = re.search(r"scaractl run \S+ -o (\S+)", first)[1]
    assert target == "out/glue.csv" and "mkdir -p out" in first
    ignored = subprocess.run(["git", "check-ignore", "-q", target], cwd=ROOT)
    assert ignored.returncode == 0


def test_the_robot_doc_gives_the_built_in_arms_geometry_and_limits():
    doc = (ROOT / "docs/robot.md").read_text()
    arm = load_robot(None)
    for words in (f"| l1 | {arm.l1:g} mm", f"| l2 | {arm.l2:g} mm", f"| z stroke | {arm.z_stroke:g} mm",
                  f"| j2 | {arm.joint_min[1]:g} | {arm.joint_max[1]:g} |",
                  f"| j1 | {arm.joint_min[0]:g} | {arm.joint_max[0]:g} |", "163.444",
                  f"| SPEED | {arm.speed:g} mm/s |", f"| ACCEL, DECEL | {arm.accel:g} mm/s^2 |"):
        assert words in doc, words
