"""One table of exit codes (docs/cli.md, "Exit codes"), kept by every command and path:
0 success, 2 the program (or an imported file) is wrong, 3 a file could not be read or
written (an INCLUDE too), 1 anything else (issue 30, item 4)."""

from pathlib import Path

import pytest
from typer.testing import CliRunner

from scaractl.cli.main import app

ROOT = Path(__file__).resolve().parents[1]
runner = CliRunner()
GOOD = "MOVL (300, 50, 50, 0) V=200\n"
BAD = "MOVL (300, 50, 50, 0) V=-1\n"
FAR = "MOVJ (90, 0, 50, 0)\n"


@pytest.fixture
def files(tmp_path):
    (tmp_path / "good.scr").write_text(GOOD)
    (tmp_path / "bad.scr").write_text(BAD)
    (tmp_path / "far.scr").write_text(FAR)
    (tmp_path / "inc.scr").write_text('INCLUDE "missing.scr"\n' + GOOD)
    (tmp_path / "far.nc").write_text("G1 X0 Y0 F600\nG1 X10 Y0\n")
    (tmp_path / "bad.toml").write_text("name = 3\n")
    return tmp_path


CASES = [
    ("check", ["check", "good.scr"], 0),
    ("check", ["check", "bad.scr"], 2),
    ("check", ["check", "far.scr"], 2),
    ("check", ["check", "missing.scr"], 3),
    ("check", ["check", "inc.scr"], 3),
    ("check", ["check", "inc.scr", "--json"], 3),
    ("check", ["check", "good.scr", "--robot", "bad.toml"], 1),
    ("run", ["run", "good.scr"], 0),
    ("run", ["run", "good.scr", "-o", "/dev/null"], 0),
    ("run", ["run", "good.scr", "-o", "/dev/null", "--format", "npz"], 0),
    ("run", ["run", "good.scr", "-o", "out.csv"], 0),
    ("run", ["run", "bad.scr", "-o", "out.csv"], 2),
    ("run", ["run", "inc.scr"], 3),
    ("run", ["run", "good.scr", "-o", "nodir/out.csv"], 3),
    ("run", ["run", "good.scr", "--robot", "missing.toml"], 3),
    ("run", ["run", "good.scr", "--cycle", "2"], 1),
    ("run", ["run", "good.scr", "--nope"], 1),
    ("compare", ["compare", "trapezoid", "vs", "quintic", "good.scr"], 0),
    ("compare", ["compare", "trapezoid", "vs", "quintic", "bad.scr"], 2),
    ("compare", ["compare", "trapezoid", "vs", "quintic", "missing.scr"], 3),
    ("compare", ["compare", "trapezoid", "good.scr"], 1),
    ("view", ["view", "bad.scr", "--save", "x.rrd"], 2),
    ("view", ["view", "missing.scr", "--save", "x.rrd"], 3),
    ("view", ["view", "good.scr", "--save", "x.txt"], 1),
    ("import", ["import", str(ROOT / "programs/glue_bead.dxf"), "-o", "g.scr"], 0),
    ("import", ["import", "far.nc", "-o", "f.scr"], 2),
    ("import", ["import", "missing.nc", "-o", "f.scr"], 3),
    ("import", ["import", "far.txt", "-o", "f.scr"], 1),
    ("bench", ["bench", "--case", "nope"], 1),
    ("serve", ["serve", "--cycle", "2"], 1),
    ("serve", ["serve", "--robot", "missing.toml"], 3),
    ("simulate", ["simulate", "good.scr", "--profile", "quintic", "--compare", "a,b"], 1),
    ("plot", ["plot", "good.scr", "-o", "x.svg"], 0),
    ("plot", ["plot", "bad.scr", "-o", "x.svg"], 2),
    ("plot", ["plot", "missing.scr", "-o", "x.svg"], 3),
    ("plot", ["plot", "good.scr", "-o", "nodir/x.png"], 3),
    ("plot", ["plot", "good.scr", "-o", "x.txt"], 1),
    ("urdf", ["urdf", "-o", "a.urdf"], 0),               # (no program: no 2)
    ("urdf", ["urdf", "--robot", "missing.toml"], 3),
    ("urdf", ["urdf", "-o", "nodir/a.urdf"], 3),
    ("urdf", ["urdf", "--robot", "bad.toml"], 1),
]


@pytest.mark.parametrize("command, args, code", CASES, ids=[" ".join(c[1]) for c in CASES])
def test_exit_code(files, monkeypatch, command, args, code):
    monkeypatch.chdir(files)
    result = runner.invoke(app, args)
    assert result.exit_code == code, result.output
    assert "Traceback" not in result.output


def test_every_command_is_in_the_table():
    from typer.main import get_command

    commands = set(get_command(app).commands)
    assert commands == {c for c, _, _ in CASES}, commands
    documented = (ROOT / "docs/cli.md").read_text()
    assert "## Exit codes" in documented
    for code in "0123":
        assert f"\n| {code} |" in documented


def test_a_missing_include_is_a_file_that_could_not_be_read(files, monkeypatch):
    monkeypatch.chdir(files)
    result = runner.invoke(app, ["check", "inc.scr"])
    assert "INCLUDE file 'missing.scr': cannot read" in result.output


def test_run_to_dev_null_writes_nothing_and_says_so(files, monkeypatch):
    monkeypatch.chdir(files)
    result = runner.invoke(app, ["run", "good.scr", "-o", "/dev/null"])
    assert result.exit_code == 0 and "rows to /dev/null (csv)" in result.output
