"""The command line's conventions: --version, completion, '-' for stdin and stdout,
check --json, tables that keep every digit, did-you-mean, the unitless-time hint."""

import io
import json
import re
from pathlib import Path

import numpy as np
import pyarrow.csv as pacsv
import pyarrow.parquet as pq
import pytest
from typer.testing import CliRunner

from scaractl import __version__
from scaractl.cli.main import app
from scaractl.motion.sampler import COLUMNS

ROOT = Path(__file__).resolve().parents[1]
GLUE = ROOT / "programs/glue_dispense.scr"
TABLE2 = ROOT / "programs/paper_table2.scr"
runner = CliRunner()


def test_version():
    result = runner.invoke(app, ["--version"])
    assert result.exit_code == 0 and result.output.strip() == f"scaractl {__version__}"


def test_shell_completion_script_and_option_values(monkeypatch):
    # typer detects the user's shell (shellingham, from the parent processes; the word after
    # --show-completion is not read): pinned to bash here, as a bash user's terminal has it
    # (run under a process that is no shell, the detection fails: "Shell  not supported")
    import typer.completion

    monkeypatch.setattr(typer.completion, "_get_shell_name", lambda: "bash")
    result = runner.invoke(app, ["--show-completion"], prog_name="scaractl")
    assert result.exit_code == 0, (result.output, result.exception)
    assert "complete" in result.output and "_SCARACTL_COMPLETE" in result.output
    words = f"scaractl run {GLUE} --profile q"
    result = runner.invoke(app, [], prog_name="scaractl",
                           env={"_SCARACTL_COMPLETE": "complete_bash", "COMP_WORDS": words,
                                "COMP_CWORD": "4"})
    assert result.output.split() == ["quintic"]
    result = runner.invoke(app, [], prog_name="scaractl",
                           env={"_SCARACTL_COMPLETE": "complete_bash",
                                "COMP_WORDS": "scaractl ru", "COMP_CWORD": "1"})
    assert "run" in result.output.split()


def test_check_reads_the_program_from_stdin():
    result = runner.invoke(app, ["check", "-"], input=GLUE.read_bytes())
    assert result.exit_code == 0, result.output
    assert "<stdin>: ok: 9 moves" in result.output
    result = runner.invoke(app, ["check", "-"], input="MOVL (250, 0, 50, 0)\nMOVL P9\n")
    assert result.exit_code == 2
    assert "<stdin>:2:6: error: unknown point 'P9'" in result.output


def test_run_writes_the_stream_to_stdout_in_each_format(tmp_path):
    files = {}
    for fmt in ("csv", "parquet", "npz"):
        path = tmp_path / f"glue.{fmt}"
        assert runner.invoke(app, ["run", str(GLUE), "-o", str(path)]).exit_code == 0
        files[fmt] = path.read_bytes()
    for fmt in ("csv", "parquet", "npz"):
        result = runner.invoke(app, ["run", "-", "-o", "-", "--format", fmt], input=GLUE.read_bytes())
        assert result.exit_code == 0, result.stderr
        data = result.stdout_bytes
        if fmt == "csv":
            assert data == files["csv"]           # byte for byte the file's text
            table = pacsv.read_csv(io.BytesIO(data))
        elif fmt == "parquet":
            table = pq.read_table(io.BytesIO(data))
            assert table.equals(pq.read_table(io.BytesIO(files["parquet"])))
        else:
            with np.load(io.BytesIO(data)) as z, np.load(io.BytesIO(files["npz"])) as ref:
                assert all(np.array_equal(z[c], ref[c]) for c in COLUMNS)
            continue
        assert table.column_names[:len(COLUMNS)] == list(COLUMNS) and table.num_rows == 7006
        assert "wrote 7006 rows to standard output" in result.stderr


def test_stdout_stream_defaults_to_csv_and_a_failed_run_writes_nothing():
    result = runner.invoke(app, ["run", str(GLUE), "-o", "-"])
    assert result.exit_code == 0 and result.stdout.startswith(",".join(COLUMNS) + "\n")
    result = runner.invoke(app, ["run", "-", "-o", "-"], input="MOVL (900, 0, 0, 0)\n")
    assert result.exit_code == 2 and result.stdout_bytes == b""


def test_format_must_agree_with_the_file(tmp_path):
    result = runner.invoke(app, ["run", str(GLUE), "-o", str(tmp_path / "a.csv"), "--format", "npz"])
    assert result.exit_code == 1 and "disagrees" in result.output
    result = runner.invoke(app, ["run", str(GLUE), "-o", "-", "--format", "parqet"])
    assert result.exit_code == 1 and "did you mean 'parquet'?" in result.output
    assert list(tmp_path.iterdir()) == []


def test_check_json_reports_diagnostics_with_line_column_message_hint(tmp_path):
    bad = tmp_path / "bad.scr"
    bad.write_text("P1 = (250, 0, 50, 0)\nMOVL P9 V=30\n")
    result = runner.invoke(app, ["check", str(bad), "--json"])
    assert result.exit_code == 2
    report = json.loads(result.stdout)
    assert report["ok"] is False and report["program"] == str(bad)
    (d,) = report["diagnostics"]
    assert (d["line"], d["column"], d["severity"]) == (2, 6, "error")
    assert "unknown point 'P9'" in d["message"] and "hint" in d

    result = runner.invoke(app, ["check", str(GLUE), "--json"])
    assert result.exit_code == 0
    report = json.loads(result.stdout)
    assert report["ok"] is True and report["moves"] == 9
    notes = report["diagnostics"]
    assert notes and all(n["severity"] == "note" and n["line"] for n in notes)
    assert {n["line"] for n in notes} == {21}      # the corner at E; the arcs at their feed

    result = runner.invoke(app, ["check", "no/such.scr", "--json"])
    report = json.loads(result.stdout)
    assert result.exit_code == 3 and report["ok"] is False
    assert report["diagnostics"][0]["line"] is None and "no/such.scr" in report["diagnostics"][0]["message"]


@pytest.mark.parametrize("columns", ["40", "80"])
def test_piped_tables_keep_every_digit(columns):
    result = runner.invoke(app, ["run", str(GLUE), "--json"])
    summary = json.loads(result.stdout)
    result = runner.invoke(app, ["run", str(GLUE)], env={"COLUMNS": columns})
    assert result.exit_code == 0
    text = result.stdout
    assert "…" not in text
    for key, spec in (("duration_s", ".4f"), ("path_speed_peak", ".4f"), ("tcp_jerk_peak", ".4f"),
                      ("path_jerk_peak_analytic", ".4f")):
        assert re.search(rf"\s{re.escape(format(summary[key], spec))}\s", text), (key, text)
    for v in summary["joint_jerk_peak"]:
        assert f" {v:.1f} " in text
    result = runner.invoke(app, ["compare", "trapezoid", "vs", "quintic", str(TABLE2), "--cycle",
                                 "2ms"], env={"COLUMNS": columns})
    assert result.exit_code == 0 and "…" not in result.stdout
    runs = json.loads(runner.invoke(app, ["compare", "trapezoid", "vs", "quintic", str(TABLE2),
                                          "--cycle", "2ms", "--json"]).stdout)["runs"]
    for run in runs:
        for v in run["joint_jerk_peak"]:
            assert f" {v:.4g} " in result.stdout


def test_option_values_get_a_did_you_mean():
    result = runner.invoke(app, ["run", str(GLUE), "--profile", "quntic"])
    assert result.exit_code == 1 and "did you mean 'quintic'?" in result.output
    result = runner.invoke(app, ["view", str(GLUE), "--compare", "trapezoid,scurv"])
    assert result.exit_code == 1 and "did you mean 'scurve'?" in result.output
    result = runner.invoke(app, ["compare", "trapezoid", "vs", "quntic"])
    assert result.exit_code == 1 and "did you mean 'quintic'?" in result.output
    result = runner.invoke(app, ["run", str(GLUE), "--profile", "bang"])
    assert result.exit_code == 1 and "did you mean" not in result.output


def test_a_unitless_time_suggests_milliseconds():
    result = runner.invoke(app, ["run", str(GLUE), "--cycle", "2"])
    assert result.exit_code == 1
    assert "did you mean 2ms?" in result.output and "bare number is in seconds" in result.output
    result = runner.invoke(app, ["run", str(GLUE), "--cycle", "5000"])
    assert result.exit_code == 1 and "did you mean" not in result.output


def test_a_narrow_terminal_folds_cells_instead_of_cutting_them():
    from rich.console import Console
    from rich.table import Table

    from scaractl.cli.render import show

    table = Table()
    for name in ("quantity", "value"):
        table.add_column(name)
    numbers = ["98945.434712", "-0.000123456789", "12345678901234"]
    for k, n in enumerate(numbers):
        table.add_row(f"quantity number {k}", n)
    console = Console(force_terminal=True, width=24, color_system=None, record=True,
                      file=io.StringIO())
    show(console, table)
    text = console.export_text()
    assert "…" not in text
    value_column = "".join(line.split("│")[2].strip() for line in text.splitlines()
                           if line.count("│") == 3)
    assert value_column == "".join(numbers), text


def test_check_json_names_the_included_file_of_a_diagnostic(tmp_path):
    (tmp_path / "moves.scr").write_text("MOVL (300, 0, 50, 0)\nMOVL (500, 0, 50, 0)\n")
    main = tmp_path / "main.scr"
    main.write_text('START (250, 0, 50, 0)\nINCLUDE "moves.scr"\n')
    result = runner.invoke(app, ["check", str(main), "--json"])
    assert result.exit_code == 2, result.output
    (d,) = json.loads(result.output)["diagnostics"]
    assert d["file"].endswith("moves.scr") and (d["line"], d["column"]) == (2, 6), d
    assert "out of reach" in d["message"]
