"""``--inputs`` wherever a program runs: compare, view, simulate and plot plan the WAIT DINs
as run does (the same durations), and say the same note when no inputs are given."""

from __future__ import annotations

import json

import pytest
from typer.testing import CliRunner

from scaractl.cli.main import app

runner = CliRunner()
#: A wait on input 1 between two lines; its input comes 0.75 s after the wait begins.
PROGRAM = ("MOVJ (300, 100, 50, 0)\nMOVL (300, 0, 50, 0) V=200\nWAIT DIN 1 ON\n"
           "MOVL (300, 100, 50, 0) V=200\n")
NOTE = "no --inputs given; the input is taken as ON at once"


@pytest.fixture()
def files(tmp_path):
    program, inputs = tmp_path / "wait.scr", tmp_path / "in.toml"
    program.write_text(PROGRAM)
    inputs.write_text("[din.1]\ndelay = 0.75\n")
    return program, inputs


def _run_duration(program, *options) -> tuple[float, int]:
    result = runner.invoke(app, ["run", str(program), "--json", *options])
    assert result.exit_code == 0, result.output
    summary = json.loads(result.stdout)
    return summary["duration_s"], summary["samples"]


def test_compare_and_view_give_runs_durations_with_and_without_inputs(files, tmp_path):
    program, inputs = files
    waited, rows = _run_duration(program, "--inputs", str(inputs))
    at_once, _ = _run_duration(program)
    assert waited == pytest.approx(at_once + 0.75, abs=1e-9)
    for options, want in ((["--inputs", str(inputs)], waited), ([], at_once)):
        result = runner.invoke(app, ["compare", "trapezoid", "quintic", str(program), "--json",
                                     *options])
        assert result.exit_code == 0, result.output
        quintic = [r for r in json.loads(result.stdout)["runs"] if r["profile"] == "quintic"]
        assert quintic[0]["duration_s"] == pytest.approx(want, abs=1e-12)
        assert (NOTE in result.stderr) == (not options)
    save = tmp_path / "wait.rrd"
    result = runner.invoke(app, ["view", str(program), "--save", str(save), "--inputs", str(inputs)])
    assert result.exit_code == 0, result.output
    assert f"quintic {rows} rows" in result.output and NOTE not in result.output
    result = runner.invoke(app, ["view", str(program), "--save", str(save)])
    assert result.exit_code == 0 and NOTE in result.output


def test_plot_and_simulate_plan_the_waits_as_run_does(files, tmp_path):
    program, inputs = files
    waited, rows = _run_duration(program, "--inputs", str(inputs))
    pytest.importorskip("matplotlib")
    out = tmp_path / "wait.svg"
    result = runner.invoke(app, ["plot", str(program), "-o", str(out), "--inputs", str(inputs)])
    assert result.exit_code == 0, result.output
    assert f"quintic {waited:.3f} s, {rows} rows" in result.output and NOTE not in result.output
    result = runner.invoke(app, ["plot", str(program), "-o", str(out)])
    assert result.exit_code == 0 and NOTE in result.output
    pytest.importorskip("mujoco")
    result = runner.invoke(app, ["simulate", str(program), "--json", "--inputs", str(inputs),
                                 "--step", "1ms", "--tail", "0.2s"])
    assert result.exit_code == 0, result.output
    (run,) = json.loads(result.stdout)["runs"]
    assert run["duration_s"] == pytest.approx(waited, abs=1e-12)
    assert NOTE not in result.stderr
