"""No input breaks it, round 2 (issue 31): each reproduction (exit code, message, no file
left), and seeded fuzz of the import formats, robot files' [dynamics] tables and the server's
requests: only our errors, no numpy warning. Every run: 2 000 mutated DXF and 2 000 G-code
files, 1 000 tables, 500 server sessions; ``SCARACTL_FUZZ31=100000`` runs 100 000 of each."""

import json
import os
import time
import warnings
from importlib import resources

import pytest
from typer.testing import CliRunner

from hostile import dxf_files, dynamics_tables, gcode_files, server_requests
from scaractl.cli.main import app
from scaractl.errors import ScaraError
from scaractl.importers import import_file
from scaractl.kinematics.robot import default_robot

FUZZ = int(os.environ.get("SCARACTL_FUZZ31", "0"))
runner = CliRunner()
BASE = resources.files("scaractl").joinpath("robots/paper_scara.toml").read_text()


def _import(tmp_path, name, text, *options):
    source = tmp_path / name
    source.write_text(text)
    out = tmp_path / "out.scr"
    began = time.process_time()
    result = runner.invoke(app, ["import", str(source), "-o", str(out), *options])
    assert time.process_time() - began < 2.0
    return result, out


def test_a_truncated_dxf_is_our_error(tmp_path):
    result, out = _import(tmp_path, "cut.dxf", "  0\nSECTION\n  2\nHEADER\n")
    assert result.exit_code == 2, result.output
    assert "cut.dxf: error: not a readable DXF file: it ends before its sections do" in result.output
    assert not out.exists() and "internal error" not in result.output


@pytest.mark.parametrize("count", [2, 4])
def test_a_spline_of_coincident_points_is_our_error(tmp_path, count):
    import io

    import ezdxf

    doc = ezdxf.new()
    doc.modelspace().add_spline(fit_points=[(300, 0, 0)] * count)
    text = io.StringIO()
    doc.write(text)
    result, out = _import(tmp_path, "s.dxf", text.getvalue())
    assert result.exit_code == 2, result.output
    assert f"SPLINE: its {count} fit and control points coincide: a curve of no length" in result.output
    assert not out.exists()


def _circle(tmp_path):
    import io

    import ezdxf

    doc = ezdxf.new()
    doc.modelspace().add_circle((300, 0), 40)
    text = io.StringIO()
    doc.write(text)
    return text.getvalue()


def test_an_import_that_check_would_refuse_is_not_written(tmp_path):
    result, out = _import(tmp_path, "c.dxf", _circle(tmp_path), "--feed", "0.001")
    assert result.exit_code == 2, result.output
    assert "the stream would have 1.26e+08 rows" in result.output and "--max-rows" in result.output
    assert not out.exists()


@pytest.mark.parametrize("options,words", [
    (["--z", "1e308"], "--z 1e+308 mm is beyond any arm: allowed magnitudes are up to 1e+06 mm"),
    (["--offset", "1e308,0"], "--offset x 1e+308 mm is beyond any arm"),
    (["--feed", "1e-9"], "--feed 1e-09 mm/s is too small: allowed [0.001, 1e+06] mm/s"),
])
def test_import_options_are_range_checked(tmp_path, options, words):
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        result, out = _import(tmp_path, "c.dxf", _circle(tmp_path), *options)
    assert result.exit_code == 1 and words in result.output, result.output
    assert len(result.output) < 200 and not out.exists()


@pytest.mark.parametrize("line,words", [
    ("G1 X310 F99999999999999999999999999999", "F1e+29 (a feed per minute) = "),
    ("G91\nG1 X900000\nG1 X900000", "X = 1800300.0 mm is beyond any arm"),
    ("G1 X310 Y1" + "1" * 400, "Y is not a finite number"),
])
def test_gcode_numbers_are_range_checked(tmp_path, line, words):
    result, out = _import(tmp_path, "p.nc", "G0 X300 Y0\n" + line + "\n")
    assert result.exit_code == 2 and words in result.output, result.output
    assert not out.exists()


@pytest.mark.parametrize("role", ["program", "INCLUDE", "POINTS", "robot", "inputs", "dxf", "nc"])
def test_a_named_pipe_is_refused_with_the_reason(tmp_path, role):
    fifo = tmp_path / ("pipe." + {"dxf": "dxf", "nc": "nc"}.get(role, "scr"))
    os.mkfifo(fifo)
    program = tmp_path / "p.scr"
    program.write_text({"INCLUDE": f'INCLUDE "{fifo.name}"\n', "POINTS": f'POINTS "{fifo.name}"\n'}
                       .get(role, "") + "MOVL (300, 0, 50, 0)\n")
    args = {"program": ["check", str(fifo)], "robot": ["check", str(program), "--robot", str(fifo)],
            "inputs": ["check", str(program), "--inputs", str(fifo)],
            "dxf": ["import", str(fifo), "-o", str(tmp_path / "o.scr")],
            "nc": ["import", str(fifo), "-o", str(tmp_path / "o.scr")]}.get(role, ["check", str(program)])
    result = runner.invoke(app, args)      # a wait for a writer would hang here
    assert result.exit_code in (2, 3), result.output
    assert "it is a named pipe (FIFO), not a regular file" in result.output, result.output
    assert not (tmp_path / "o.scr").exists()


def test_a_loop_of_minutes_is_refused_at_once():
    from scaractl.errors import ProgramError
    from scaractl.lang import compile_program

    add = " + ".join(["1"] * 2000)
    began = time.process_time()
    with pytest.raises(ProgramError) as info:
        compile_program(f"FOR i = 1 TO 999990\n  x = {add}\nNEXT\n")
    assert time.process_time() - began < 2.0
    (d,) = info.value.diagnostics
    assert d.span.line == 1 and d.message.startswith("FOR i (line 1) would run 999,990 passes of")
    assert "more than the compiler's budget of 10,000,000 units of work" in d.message


def test_check_json_names_the_inputs_file(tmp_path):
    import json

    program = tmp_path / "p.scr"
    program.write_text("MOVL (300, 0, 50, 0)\n")
    bad = tmp_path / "bad.toml"
    bad.write_text('[din.1]\nat = "x"\n')
    result = runner.invoke(app, ["check", str(program), "--json", "--inputs", str(bad)])
    (d,) = json.loads(result.output)["diagnostics"]
    assert d["file"] == str(bad) and "unknown key 'at'" in d["message"]


def test_inputs_and_robot_files_with_huge_ints_are_our_errors(tmp_path):
    program = tmp_path / "p.scr"
    program.write_text("MOVL (300, 0, 50, 0)\n")
    for digits in (400, 5000):
        bad = tmp_path / "bad.toml"
        bad.write_text("[din.1]\non = [" + "1" * digits + "]\n")
        result = runner.invoke(app, ["check", str(program), "--inputs", str(bad)])
        assert result.exit_code == 1 and "bad.toml" in result.output, result.output
        assert len(result.output) < 300 and "internal error" not in result.output
        arm = tmp_path / "arm.toml"
        arm.write_text(BASE.replace("l1 = 250.0", "l1 = " + "1" * digits))
        result = runner.invoke(app, ["check", str(program), "--robot", str(arm)])
        assert result.exit_code == 1 and "arm.toml" in result.output, result.output
        assert "internal error" not in result.output


def test_a_stiffness_beyond_any_arm_names_the_key(tmp_path):
    pytest.importorskip("mujoco")
    from scaractl.physics.dynamics import DynamicsError, dynamics_from_table
    from scaractl.physics.model import build_arm
    import tomllib

    robot = default_robot()
    for k3, words in ((1e-320, "below 0.1 Hz"), (1e12, "above the Nyquist limit 1000 Hz")):
        table = tomllib.loads(BASE)["dynamics"]
        table.pop("resonance_hz")
        table["stiffness"] = [1e5, 1e5, k3, 1e5]
        with warnings.catch_warnings():
            warnings.simplefilter("error")
            with pytest.raises(DynamicsError) as info:
                build_arm(robot, dynamics_from_table(table, robot), 0.0005)
        assert str(info.value).startswith("[dynamics] stiffness (j3) = ") and words in str(info.value)


#: A case that runs longer than this hangs [s] (a guard, not a measure: the slowest is printed).
HANG_S = 60


class _Hang(Exception):
    pass


def _fuzz(files, run, count: int) -> tuple[int, int, float]:
    import signal

    def hang(*_):
        raise _Hang(f"a case ran over {HANG_S} s")

    ran = refused = 0
    slowest = 0.0
    before = signal.signal(signal.SIGALRM, hang)
    try:
        for _ in range(count):
            case = next(files)
            began = time.perf_counter()
            signal.alarm(HANG_S)
            with warnings.catch_warnings():
                warnings.simplefilter("error")
                try:
                    run(case)
                    ran += 1
                except ScaraError as error:
                    assert str(error)
                    refused += 1
                except Exception as error:  # noqa: BLE001 - the point of the test (a hang too)
                    raise AssertionError(
                        f"{type(error).__name__}: {error}\n--- case:\n{case}"[:3000]) from None
                finally:
                    signal.alarm(0)
            slowest = max(slowest, time.perf_counter() - began)
    finally:
        signal.signal(signal.SIGALRM, before)
    return ran, refused, slowest


@pytest.mark.parametrize("kind", ["dxf", "nc"])
def test_mutated_import_files_get_our_error_or_a_program(tmp_path, kind):
    from scaractl.lang import compile_program
    from scaractl.motion.planned import build

    robot = default_robot()
    path = tmp_path / f"f.{kind}"

    def run(text):
        path.write_text(text)
        result = import_file(path, 40.0, 50.0)
        build(compile_program(result.text, robot, "imported.scr"), robot)

    files = dxf_files(31) if kind == "dxf" else gcode_files(31)
    count = FUZZ or 2000                    # the counts in every run
    ran, refused, slowest = _fuzz(files, run, count)
    assert ran and refused, (ran, refused)
    print(f"{count} mutated {kind}: {ran} imported, {refused} refused, slowest {slowest:.3f} s")


def test_varied_dynamics_tables_get_our_error():
    import tomllib

    from scaractl.physics.dynamics import dynamics_from_table

    robot = default_robot()

    def run(text):
        try:
            data = tomllib.loads(text)
        except (tomllib.TOMLDecodeError, ValueError):
            raise ScaraError("not TOML") from None
        dynamics_from_table(data.get("dynamics", {}), robot, "variant.toml")

    count = FUZZ or 1000
    ran, refused, slowest = _fuzz(dynamics_tables(31, BASE), run, count)
    assert ran and refused, (ran, refused)
    print(f"{count} [dynamics] tables: {ran} read, {refused} refused, slowest {slowest:.3f} s")


def test_hostile_requests_get_an_answer_from_the_session():
    """The server's own request handling (serve.Server.request without a socket) on seeded
    hostile requests with aborts among them: every request answered, none an internal error."""
    import asyncio

    from scaractl.online.session import OnlineSession
    from scaractl.online.server import Server, _Client

    async def session(requests, count):
        server = Server(OnlineSession(default_robot()))
        server.session.deltas = False

        async def planned(op, args):           # planned in this process (no worker)
            return server.session.request(op, **args)

        server._planned = planned

        client, answered = _Client(None, True), 0
        for _ in range(count):
            request = next(requests)
            reply = await server.request(client, json.dumps(request))
            if reply is not None:
                assert "internal error" not in reply.get("error", {}).get("message", ""), (request, reply)
                answered += 1
            if server.session.moving:
                server.session.take(50)
        assert server.incidents == 0
        return answered

    requests = server_requests(31)
    for _ in range(FUZZ or 500):            # sessions of 100 requests each
        with warnings.catch_warnings():
            warnings.simplefilter("error")
            assert asyncio.run(session(requests, 100)) > 0
