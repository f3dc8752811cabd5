"""The command line: output, exit codes, atomic files."""

from pathlib import Path

import numpy as np
import pyarrow.parquet as pq
from typer.testing import CliRunner

from scaractl.cli.main import app

ROOT = Path(__file__).resolve().parents[1]
runner = CliRunner()


def test_check_prints_the_moves_and_a_summary():
    result = runner.invoke(app, ["check", str(ROOT / "programs/pick_and_place.scr")])
    assert result.exit_code == 0, result.output
    assert "MOVJ" in result.output and "ok: 9 moves" in result.output


def test_wrong_program_exits_2_with_the_diagnostic(tmp_path):
    bad = tmp_path / "bad.scr"
    bad.write_text("P1 = (300, 0, 50, 0)\nMOVL P9 V=30\n")
    result = runner.invoke(app, ["check", str(bad)])
    assert result.exit_code == 2
    assert f"{bad}:2:6: error: unknown point 'P9' (defined: P1)" in result.output
    assert "Traceback" not in result.output


def test_a_program_wrong_on_every_line_shows_the_first_errors_and_counts_the_rest(tmp_path):
    """120 wrong lines: the first ERRORS_SHOWN errors in full, the count of the others;
    ``check --json`` lists every one."""
    import json

    from scaractl.errors import ERRORS_SHOWN

    bad = tmp_path / "bad.scr"
    bad.write_text("".join(f"MOVL X={k} Y=1 Z=50\n" for k in range(120)))
    result = runner.invoke(app, ["check", str(bad)])
    assert result.exit_code == 2
    assert result.output.count(": error: ") == ERRORS_SHOWN
    assert f"{bad}:{ERRORS_SHOWN}:" in result.output and f"{bad}:{ERRORS_SHOWN + 1}:" not in result.output
    assert f"... and {120 - ERRORS_SHOWN} more errors" in result.output
    report = json.loads(runner.invoke(app, ["check", "--json", str(bad)]).stdout)
    assert [d["line"] for d in report["diagnostics"]] == list(range(1, 121))


def test_missing_file_exits_3():
    result = runner.invoke(app, ["check", "no/such/file.scr"])
    assert result.exit_code == 3


def test_run_writes_csv_npz_parquet_with_the_contract_columns(tmp_path):
    program = str(ROOT / "programs/paper_table2.scr")
    header = "t,j1,j2,j3,j4,x,y,z,phi,s,v,a,jerk,segment,line,progress"   # the contract's, then ours
    for ext in ("csv", "npz", "parquet"):
        out = tmp_path / f"o.{ext}"
        result = runner.invoke(app, ["run", program, "-o", str(out), "--cycle", "4ms"])
        assert result.exit_code == 0, result.output
        if ext == "csv":
            lines = out.read_text().splitlines()
            assert lines[0] == header and len(lines) == 1 + 16 / 0.004 + 1
        elif ext == "npz":
            data = np.load(out)
            assert data["t"][-1] == 16.0 and abs(data["s"][-1] - 300.0) < 1e-9
        else:
            assert pq.read_table(out).column_names == header.split(",")
    assert not list(tmp_path.glob(".*part"))


def test_run_json_summary_has_the_contract_keys():
    result = runner.invoke(app, ["run", str(ROOT / "programs/paper_table2.scr"), "--json",
                                 "--profile", "trapezoid", "--cycle", "2ms"])
    assert result.exit_code == 0, result.output
    import json
    summary = json.loads(result.output)
    assert {"duration_s", "samples", "cycle_s", "segments"} <= set(summary)
    assert summary["path_jerk_peak"] == 5000.0 and summary["path_jerk_peak_analytic"] is None


def test_failed_run_leaves_no_file(tmp_path, monkeypatch):
    """A run that fails after rows were written (here: a limit check that trips on the second
    chunk) exits 2 and leaves neither the file nor its temporary."""
    from scaractl.errors import ProgramError
    from scaractl.motion.sampler import Sampler

    calls = []

    def trips(self, chunk, prev_rate):
        calls.append(len(chunk))
        if len(calls) == 2:
            raise ProgramError.at(None, "joint j2 speed exceeds its limit (simulated)")

    monkeypatch.setattr(Sampler, "_check", trips)
    out = tmp_path / "o.csv"
    result = runner.invoke(app, ["run", str(ROOT / "programs/paper_table2.scr"), "-o", str(out),
                                 "--cycle", "0.2ms"])
    assert result.exit_code == 2, result.output
    assert len(calls) == 2
    assert not out.exists() and not list(tmp_path.glob(".o.csv*"))


def test_bad_options_exit_1():
    program = str(ROOT / "programs/paper_table2.scr")
    assert runner.invoke(app, ["run", program, "--profile", "bang"]).exit_code == 1
    assert runner.invoke(app, ["run", program, "--cycle", "0ms"]).exit_code == 1
    assert runner.invoke(app, ["run", program, "-o", "x.txt"]).exit_code == 1


def test_a_command_line_that_cannot_be_parsed_exits_1():
    program = str(ROOT / "programs/paper_table2.scr")
    for args in (["run", program, "--bogus"], ["run"], ["run", program, "--max-rows", "x"],
                 ["bench", "--cycles", "10"]):
        result = runner.invoke(app, args)
        assert result.exit_code == 1, (args, result.output)
