"""No input breaks the tool: each input that once did, and a seeded fuzz of hostile programs.

Every case gets the project's own error (naming the file, line and column) or a run; none
gets a traceback, a library's exception, a hang or a partial output file.
"""

import os
import re
import signal
import subprocess
import sys
import time
import warnings
from importlib import resources
from pathlib import Path

import numpy as np
import pytest
from typer.testing import CliRunner

from hostile import Programs, robot_files
from scaractl.cli.main import app
from scaractl.errors import ProgramError, ScaraError
from scaractl.kinematics.robot import RobotConfigError, _from_toml, default_robot
from scaractl.lang import compile_program
from scaractl.pipeline.run import run_program
from scaractl.motion.sampler import sample_all
from scaractl.motion.planned import build

FUZZ = int(os.environ.get("SCARACTL_FUZZ", "5000"))
ROOT = Path(__file__).resolve().parents[1]
ROBOT = default_robot()
runner = CliRunner()

#: (program, line, column, what the message says): inputs that raised a library's exception,
#: allocated terabytes or hung before.
REPRODUCTIONS = [
    ("MOVL (1e12, 0, 0, 0)", 1, 7, "x = 1e12 is beyond any arm: allowed magnitudes are up to 1e+06 mm"),
    ("MOVL (1e17, 0, 0, 0)", 1, 7, "x = 1e17 is beyond any arm"),
    ("START (300,0,50,0)\nMOVC (350, 0.000001, 50, 0) (320, 0, 50, 0)", 2, 1,
     "MOVC leaves the arm's reach at"),
    ("MOVL (1e308, 0, 0, 0)", 1, 7, "x = 1e308 is beyond any arm"),
    ("CYCLE 1e-310 s\nMOVL (300, 0, 50, 0)", 1, 7, "CYCLE must be in [0.01 ms, 1 s], got 1e-310 s"),
    ("MOVC (335, -85, 5e103, 0) (350, -50, 50, 0)", 1, 17, "z = 5e103 is beyond any arm"),
    ("SPLINE (300, 0, 50, 0) (1.7976931348623157e308, 10, 50, 0) (320, 20, 50, 0)", 1, 25,
     "x = 1.7976931348623157e308 is beyond any arm"),
    ("SPLINE (300, 0, 50, 0) (300, 0, 50, 0) (320, 20, 50, 0)", 1, 1, "spline points repeat"),
    ("START (300, 0, 50, 0)\nSPLINE (310, 0, 50, 0) (310.0000001, 0, 50, 0) (320, 20, 50, 0)",
     2, 1, "spline points 2 and 3 (counting from where the tool is) are 1e-07 mm apart"),
    ("ACCEL 1e308\nMOVL (300, 0, 50, 0)", 1, 7, "ACCEL 1e308 is beyond any arm: allowed "
     "magnitudes are up to 1e+08 mm/s^2"),
    ("MOVL (300, 0, 50, 0) ACC=1e308", 1, 26, "ACC=1e308 is beyond any arm"),
    ("ACCEL 1e308\nSPEED 20 AT 0.1\nMOVL (300, 0, 50, 0)", 1, 7, "ACCEL 1e308 is beyond any arm"),
    ("WAIT 1e23 s", 1, 6, "WAIT 1e23 s is beyond any arm: allowed magnitudes are up to 1e+09 s"),
    ("WAIT 1e6 s", 1, 1, "the stream would have 5e+08 rows (1e+06 s of motion at a 2 ms cycle), "
     "more than the 1e+08 allowed"),
    ("MOVJ J(10, 90, 0, 0) VJ=0.000001%", 1, 25, "VJ=0.000001% is too small: allowed "
     "[0.0001, 100] %"),
    ("SPEED 1e-320\nMOVL (300, 0, 50, 0)", 1, 7, "SPEED 1e-320 is too small: allowed "
     "[0.001, 1e+06] mm/s"),
    ("MOVL (300, 0, 50, 1e308 rad)", 1, 19, "phi = 1e308 rad is beyond any arm"),
    ("SPLINE (286.35, 144.81, 14.94, 95.45) (254.67, 146.62, 34.49, 100) "
     "(230.66, 111.57, 20.85, 114.58)", 1, 1, "mm is beyond its limit 0 mm at t = "),
    ("START J(10, 0, 50, 0)\nMOVL (300, 0, 50, 0)", 2, 1,
     "MOVL passes the stretched or folded arm at (393.923, 69.459, 50.000) (r = 400 mm)"),
]


@pytest.mark.parametrize("text,line,column,words", REPRODUCTIONS)
def test_each_reproduction_is_refused_at_its_place_with_no_file(tmp_path, text, line, column, words):
    program = tmp_path / "bad.scr"
    program.write_text(text + "\n")
    out = tmp_path / "out.csv"
    result = runner.invoke(app, ["run", str(program), "-o", str(out)])
    assert result.exit_code == 2, result.output
    assert f"{program}:{line}:{column}: error: " in result.output, result.output
    assert words in result.output, result.output
    assert "Traceback" not in result.output
    assert sorted(p.name for p in tmp_path.iterdir()) == ["bad.scr"]


def test_a_stream_longer_than_the_limit_is_written_when_allowed():
    program = compile_program("CYCLE 1 s\nWAIT 1e6 s\n")
    with pytest.raises(ProgramError, match=r"more than the 1e\+06 allowed"):
        run_program(program, ROBOT, max_rows=1e6)
    assert run_program(program, ROBOT, max_rows=2e6).stats.samples == 1_000_001


def test_wait_0_alone_holds_the_start_pose():
    for text in ("WAIT 0 s\n", "WAIT 0 s\nWAIT 0 s\n"):
        cols = sample_all(build(compile_program(text)))
        assert len(cols["t"]) == 1 and cols["t"][0] == 0.0 and cols["v"][0] == 0.0
        assert np.allclose([cols[j][0] for j in ("j1", "j2", "j3", "j4")], ROBOT.home)


def test_every_row_within_the_joint_position_limits():
    """Arcs in a vertical plane whose lowest point is j3's limit (0 mm) or a hair below it,
    between the planner's check points: no row is ever beyond the limit (rounding within
    1e-9 is written as the limit); a path beyond it is an error naming its line."""
    touching = "START (300, 0, 10, 0)\nMOVC (310, 0, 0, 0) (320, 0, 10, 0)\n"
    for cycle in (0.001, 0.0005):
        cols = sample_all(build(compile_program(touching), cycle=cycle))
        assert cols["j3"].min() >= 0.0 and cols["j3"].min() < 1e-3
    for via in ("(310.2, 0, -0.0001, 0)", "(310, 0, -0.00001, 0)"):
        with pytest.raises(ProgramError) as info:
            sample_all(build(compile_program(f"START (300, 0, 10, 0)\nMOVC {via} (320, 0, 10, 0)\n")))
        d = info.value.diagnostics[0]    # found by the planner (the arc's lowest point), not a row
        assert d.span.line == 2 and "beyond the j3 stroke (j3 = -0.0" in d.message, d.message
        assert "limit 0 mm" in d.message and " at t = " not in d.message, d.message


def test_planning_errors_name_the_line(monkeypatch):
    import scaractl.motion.pieces.builder as trajectory
    from scaractl.errors import PlanningError

    def refuse(*args, **kwargs):       # the planner refusing the second section
        raise PlanningError("cannot go from 1 to 2 mm/s within 3 mm under its limits", 1)

    monkeypatch.setattr(trajectory, "plan_motion", refuse)
    program = compile_program("MOVL (300, 0, 50, 0)\nMOVL (320, 0, 50, 0)\n", path="p.scr")
    with pytest.raises(ProgramError) as info:
        build(program)
    d = info.value.diagnostics[0]
    assert d.span.line == 2 and "MOVL cannot be planned: cannot go from 1 to 2" in d.message


def assert_our_refusal(error: ScaraError, text: str, path: str = "fuzz.scr") -> None:
    """A refusal of a program: a ProgramError whose every diagnostic names a line and column
    of the program (or just past its end), and whose message starts with the file's name."""
    assert isinstance(error, ProgramError), (type(error).__name__, str(error), text)
    lines = text.count("\n") + 2
    assert str(error).startswith(f"{path}:"), (str(error), text)
    for d in error.diagnostics:
        assert d.span is not None and 1 <= d.span.line <= lines and d.span.column >= 1, (
            d.message, text)
        assert d.message.strip(), text


def assert_a_run(cols: dict, text: str) -> None:
    """A run of a hostile program: finite rows within the joint position limits, the last at
    rest, no more rows than the bound asked for."""
    q = np.column_stack([cols[c] for c in ("j1", "j2", "j3", "j4")])
    assert 1 <= len(q) <= 200_000, text
    assert all(np.all(np.isfinite(cols[c])) for c in ("t", "x", "y", "z", "phi", "v")), text
    assert np.all(q >= ROBOT.lower - 1e-9) and np.all(q <= ROBOT.upper + 1e-9), text
    assert abs(cols["v"][-1]) <= 1e-9, text
    assert np.all(np.diff(cols["t"]) > 0), text


def test_hostile_programs_get_our_error_or_a_run():
    """Seeded hostile programs (tests/hostile.py): compile, plan and sample each (at most 2e5
    rows). A refusal is a ProgramError at a line and column of the program; a run's rows are
    finite, within the joints' range and end at rest; no numpy warning."""
    programs = Programs(2026)
    ran = refused = 0
    for _ in range(FUZZ):
        text = next(programs)
        with warnings.catch_warnings():
            warnings.simplefilter("error")
            try:
                result = run_program(compile_program(text, ROBOT, "fuzz.scr"), ROBOT,
                                     max_rows=200_000)
            except ScaraError as error:
                assert_our_refusal(error, text)
                refused += 1
                continue
            except Exception as error:  # noqa: BLE001 - the point of the test
                raise AssertionError(f"{type(error).__name__}: {error}\n--- program:\n{text}")
        assert_a_run(sample_all(result.trajectory), text)
        ran += 1
    assert ran > FUZZ // 20 and refused > FUZZ // 2, (ran, refused)


#: The bound of one hostile program's run through the command line [s]: a hang guard, 6x the
#: slowest case measured (9.2 s on a 2-core machine under a load of 7); the median is 0.26 s.
CASE_BOUND_S = 60


def test_hostile_programs_through_the_command_line(tmp_path):
    """A share of the fuzz through ``scaractl run`` as a user runs it: exit 0 with a whole
    output file, or exit 2 with one message naming fuzz.scr, its line and column, no
    traceback and no file left; each case within CASE_BOUND_S (SIGALRM: a hang fails)."""
    programs, out = Programs(2027), tmp_path / "out.npz"
    source = tmp_path / "fuzz.scr"
    codes = {0: 0, 2: 0}

    def hung(signum, frame):
        raise AssertionError(f"a hostile program ran over {CASE_BOUND_S} s:\n{text}")

    previous = signal.signal(signal.SIGALRM, hung)
    try:
        for _ in range(max(40, FUZZ // 25)):
            text = next(programs)
            source.write_text(text)
            signal.alarm(CASE_BOUND_S)
            result = runner.invoke(app, ["run", str(source), "-o", str(out), "--max-rows",
                                         "200000"])
            signal.alarm(0)
            assert result.exit_code in codes, (result.exit_code, result.output, text)
            assert "Traceback" not in result.output and not isinstance(
                result.exception, AssertionError), (result.output, text)
            codes[result.exit_code] += 1
            if result.exit_code == 0:
                with np.load(out) as npz:
                    assert len(npz["t"]) >= 1 and np.all(np.isfinite(npz["j1"])), text
                out.unlink()
            else:
                assert re.search(rf"{re.escape(str(source))}:\d+:\d+: error", result.output), (
                    result.output, text)
                assert not out.exists() and not list(tmp_path.glob(".out*")), text
    finally:
        signal.alarm(0)
        signal.signal(signal.SIGALRM, previous)
    assert codes[0] and codes[2] > codes[0], codes


# -- robot files ------------------------------------------------------------------------------

BASE = resources.files("scaractl").joinpath("robots/paper_scara.toml").read_text()


@pytest.mark.parametrize("text,words", [
    ("links = 5\n" + re.sub(r"\[links\]\n(l[12] = .*\n)+", "", BASE), "[links] must be a table"),
    (BASE.replace("[cartesian]", "[[cartesian]]"), "[cartesian] must be a table"),
    (BASE.replace("l1 = 250.0", "l1 = 1" + "0" * 400), "[links] l1 = 1000"),
    ("a = " + "[" * 100_000 + "]" * 100_000, "its tables nest too deeply"),
    (BASE.replace("max = [132.0, 141.0, 150.0, 360.0]", "max = [132.0, 141.0, 500.0, 360.0]"),
     "joint j3 limits [0, 500] mm must lie within the Z stroke [0, 150] mm"),
    (BASE.replace("stroke = 150.0", "stroke = nan"), "[z] stroke = nan is not a finite number"),
    (BASE.replace("stroke = 150.0", "stroke = inf"), "[z] stroke = inf is not a finite number"),
    (BASE.replace("stroke = 150.0", "stroke = -1"), "[z] stroke = -1 must be at least 0.001"),
    (BASE.replace("stroke = 150.0", "stroke = 0"), "[z] stroke = 0 must be at least 0.001"),
    (BASE.replace("stroke = 150.0", 'stroke = "150"'), "[z] stroke = '150' is not a finite number"),
    (BASE.replace("l1 = 250.0", "l1 = 1e300"), "[links] l1 = 1e+300 is not a finite number"),
    (BASE.replace('name = "paper-scara"', "name = 5"), "name = 5 must be a string"),
    (BASE.replace("[links]\nl1 = 250.0", "[links]"), "missing [links] l1"),
    ("", "missing [joints] min (4 numbers: j1, j2, j3, j4)"),
    (BASE.replace("[cartesian]", "[cartesian]\nmax_sped = 2000.0"),
     "unknown key [cartesian] max_sped; did you mean max_speed?"),
    (BASE + "\n[joint]\nspeed = [1, 2, 3, 4]\n", "unknown table [joint]; did you mean joints?"),
    (BASE.replace('name = "paper-scara"', 'name = "x"\ncolour = "red"'), "unknown table [colour]"),
    (BASE.replace("min = [-132.0, -141.0, 0.0, -360.0]", "min = [1, 2]"),
     "[joints] min must be 4 finite numbers (j1, j2, j3, j4) of magnitude up to 1e+09, got [1, 2]"),
])
def test_bad_robot_files_name_the_key(text, words):
    with pytest.raises(RobotConfigError) as info:
        _from_toml(text, "arm.toml")
    assert str(info.value).startswith("arm.toml: ") and words in str(info.value), str(info.value)


def test_varied_robot_files_get_our_error_or_a_run():
    """Seeded variants of the built-in arm (links, strokes and limits scaled by up to 1e3 or
    set far from the arm's), each running the shipped cell programs: only our errors, no
    numpy warning."""
    import tomllib

    programs = [(ROOT / "programs" / f"{name}.scr").read_text()
                for name in ("pick_and_place", "glue_dispense", "line_into_arc")]
    files = robot_files(7, tomllib.loads(BASE))
    ran = refused = 0
    for _ in range(max(100, FUZZ // 25)):
        text = next(files)
        with warnings.catch_warnings():
            warnings.simplefilter("error")
            try:
                robot = _from_toml(text, "variant.toml")
            except RobotConfigError:
                refused += 1
                continue
            for source in programs:
                try:
                    run_program(compile_program(source, robot, "p.scr"), robot, max_rows=300_000)
                    ran += 1
                except ScaraError:
                    refused += 1
                except Exception as error:  # noqa: BLE001 - the point of the test
                    raise AssertionError(f"{type(error).__name__}: {error}\n--- robot:\n{text}")
    assert ran and refused, (ran, refused)


def test_a_robot_file_with_a_bom_is_read(tmp_path):
    path = tmp_path / "arm.toml"
    path.write_bytes(b"\xef\xbb\xbf" + BASE.encode())
    program = tmp_path / "p.scr"
    program.write_text("MOVL (300, 0, 50, 0)\n")
    result = runner.invoke(app, ["check", str(program), "--robot", str(path)])
    assert result.exit_code == 0, result.output


def test_bad_robot_file_on_the_command_line_exits_1(tmp_path):
    path = tmp_path / "arm.toml"
    path.write_text(BASE.replace("[links]", "[[links]]"))
    program = tmp_path / "p.scr"
    program.write_text("MOVL (300, 0, 50, 0)\n")
    result = runner.invoke(app, ["run", str(program), "--robot", str(path)])
    assert result.exit_code == 1 and "[links] must be a table" in result.output, result.output


# -- files ------------------------------------------------------------------------------------

def test_the_output_may_not_be_the_program(tmp_path):
    program = tmp_path / "same.csv"
    program.write_text("MOVL (300, 0, 50, 0)\n")
    result = runner.invoke(app, ["run", str(program), "-o", str(program)])
    assert result.exit_code == 3 and "it is the input file" in result.output, result.output
    assert program.read_text() == "MOVL (300, 0, 50, 0)\n"


def test_an_output_symlink_is_written_through(tmp_path):
    program = tmp_path / "p.scr"
    program.write_text("MOVL (300, 0, 50, 0)\n")
    (tmp_path / "data").mkdir()
    real = tmp_path / "data" / "real.csv"
    link = tmp_path / "link.csv"
    link.symlink_to(real)
    result = runner.invoke(app, ["run", str(program), "-o", str(link)])
    assert result.exit_code == 0, result.output
    assert link.is_symlink() and real.read_text().startswith("t,j1,")
    assert not list(tmp_path.glob(".*")) and not list((tmp_path / "data").glob(".*"))


def test_leftovers_of_a_killed_run_are_removed_by_the_next(tmp_path):
    program = tmp_path / "p.scr"
    program.write_text("MOVL (300, 0, 50, 0)\n")
    dead = 2 ** 22 + 12345          # beyond pid_max on most systems: no such process
    stale = [tmp_path / f".o.npz.{dead}.abc.part", tmp_path / f".o.npz.{dead}.def.npz"]
    stale[0].write_bytes(b"x" * 100)
    stale[1].mkdir()
    (stale[1] / "t.npy").write_bytes(b"x")
    mine = tmp_path / f".o.npz.{os.getpid()}.keep.part"     # a live writer's: kept
    mine.write_bytes(b"x")
    other = tmp_path / ".other.csv.1.x.part"                 # another target's: kept
    other.write_bytes(b"x")
    result = runner.invoke(app, ["run", str(program), "-o", str(tmp_path / "o.npz")])
    assert result.exit_code == 0, result.output
    assert not any(p.exists() for p in stale) and mine.exists() and other.exists()


def test_sigterm_stops_a_run_and_leaves_no_file(tmp_path):
    program = tmp_path / "long.scr"
    program.write_text("CYCLE 0.1 ms\nWAIT 5000 s\n")
    out = tmp_path / "long.csv"
    proc = subprocess.Popen([sys.executable, "-m", "scaractl.cli.main", "run", str(program), "-o",
                             str(out)], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    deadline = time.monotonic() + 60
    while not list(tmp_path.glob(".long.csv.*")) and time.monotonic() < deadline:
        time.sleep(0.05)
    proc.send_signal(signal.SIGTERM)
    _, stderr = proc.communicate(timeout=60)
    assert proc.returncode == 1 and "terminated" in stderr, stderr
    assert sorted(p.name for p in tmp_path.iterdir()) == ["long.scr"]


def test_an_unexpected_exception_is_one_line_naming_the_program(tmp_path, monkeypatch):
    import scaractl.pipeline.blocked

    def broken(*args, **kwargs):
        raise ZeroDivisionError("float division by zero")

    monkeypatch.setattr(scaractl.pipeline.blocked, "run_blocked", broken)
    program = tmp_path / "p.scr"
    program.write_text("MOVL (300, 0, 50, 0)\n")
    result = runner.invoke(app, ["run", str(program)])
    assert result.exit_code == 1
    lines = result.output.strip().splitlines()
    assert len(lines) == 1 and "this is a bug in scaractl" in lines[0] and str(program) in lines[0]
    assert "ZeroDivisionError" in lines[0] and "Traceback" not in result.output
    debug = runner.invoke(app, ["--debug", "run", str(program)])
    assert isinstance(debug.exception, ZeroDivisionError)


def test_a_program_larger_than_the_limit_is_refused(tmp_path, monkeypatch):
    import scaractl.inputs
    import scaractl.lang as lang

    monkeypatch.setattr(scaractl.inputs, "MAX_INPUT_BYTES", 1000)
    big = tmp_path / "big.scr"
    big.write_text("WAIT 0 s\n" * 200)
    with pytest.raises(ScaraError, match="larger than 0.000953674 MiB"):
        lang.load_program(big)
    result = runner.invoke(app, ["check", "-"], input=b"WAIT 0 s\n" * 200)
    assert result.exit_code == 3 and "the program from standard input" in result.output


def test_an_endless_input_is_refused_without_reading_it_all(tmp_path):
    result = runner.invoke(app, ["check", "/dev/zero"])
    assert result.exit_code == 3 and "it is a character device" in result.output, result.output
    program = tmp_path / "p.scr"
    program.write_text("MOVL (300, 0, 50, 0)\n")
    result = runner.invoke(app, ["check", str(program), "--robot", "/dev/zero"])
    assert result.exit_code == 3 and "robot file /dev/zero: it is a character" in result.output
    for name in ("zero.nc", "zero.dxf"):
        (tmp_path / name).symlink_to("/dev/zero")
        result = runner.invoke(app, ["import", str(tmp_path / name), "-o", str(tmp_path / "z.scr")])
        assert result.exit_code == 3 and "a character device" in result.output, result.output
    assert not (tmp_path / "z.scr").exists()


def test_planner_errors_and_notes_in_loops_name_the_iteration():
    with pytest.raises(ProgramError) as info:
        build(compile_program("FOR i = 1 TO 3\n  MOVL (250 + i * 60, 0, 50, 0)\nNEXT\n"))
    d = info.value.diagnostics[0]
    assert d.span.line == 2 and d.message.endswith(
        "out of reach: r = 430.000 mm, the arm reaches r = 163.445..400 mm (the j2 limits "
        "-141..141 deg set the inner radius), in FOR i = 3 (line 1)"), d.message
    traj = build(compile_program("START (250, 0, 50, 0)\nZONE 5\nFOR i = 1 TO 2\n"
                                 "  MOVL (300, 0.2 * i, 50, 0)\n  MOVL (250, 0.2 * i + 0.1, 50, 0)\n"
                                 "NEXT\n"))
    assert any(n.message.endswith("in FOR i = 1 (line 3)") for n in traj.notes), traj.notes


def test_the_output_may_not_be_a_file_the_program_includes(tmp_path):
    library = tmp_path / "g.csv"
    library.write_text("PROC lift()\n  MOVL (300, 0, 80, 0)\nENDPROC\n")
    program = tmp_path / "p.scr"
    program.write_text('INCLUDE "g.csv"\nMOVL (300, 0, 50, 0)\nCALL lift()\n')
    result = runner.invoke(app, ["run", str(program), "-o", str(library)])
    assert result.exit_code == 3 and "it is the input file" in result.output, result.output
    assert library.read_text().startswith("PROC lift()")
