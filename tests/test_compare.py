"""The jerk comparison: the paper's Table 2 and Fig. 7 reproduced by `compare`."""

import json
from pathlib import Path

import numpy as np
import pytest
from typer.testing import CliRunner

from scaractl.output.analysis import sampled_jerk
from scaractl.cli.main import app
from scaractl.pipeline.compare import compare_profiles
from scaractl.lang import load_program

ROOT = Path(__file__).resolve().parents[1]
runner = CliRunner()


def runs_by(report):
    return {(r["profile"], round(r["cycle_s"] * 1e3)): r for r in report.runs}


def test_table2_at_the_papers_three_cycle_times():
    runs = runs_by(compare_profiles(["trapezoid", "quintic", "scurve"]))
    for ms, trapezoid_jerk in ((2, 5000), (4, 2500), (20, 500)):
        trap, quin = runs[("trapezoid", ms)], runs[("quintic", ms)]
        assert trap["path_jerk_peak"] == pytest.approx(trapezoid_jerk, rel=1e-9)
        assert trap["path_jerk_peak_analytic"] is None
        assert quin["path_jerk_peak_analytic"] == pytest.approx(1.5 * 10**2 / 30, rel=1e-12)
        assert quin["path_jerk_peak"] == pytest.approx(5.0, rel=0.01)
        assert quin["path_accel_peak"] == pytest.approx(0.75 * 10, rel=1e-3)
        assert trap["duration_s"] == pytest.approx(300 / 30 + 30 / 10, rel=1e-12)
        assert quin["duration_s"] == pytest.approx(300 / 30 + 2 * 30 / 10, rel=1e-12)
        assert quin["change_vs_first_pct"]["path_jerk_peak"] < -90     # the paper's abstract
        assert quin["change_vs_first_pct"]["duration_s"] == pytest.approx(100 * 3 / 13, rel=1e-9)
        # a line has no lateral jerk: the TCP jerk is the path jerk, sampled by positions
        assert quin["tcp_jerk_peak"] == pytest.approx(5.0, rel=0.02)
        s = runs[("scurve", ms)]
        assert s["path_jerk_peak_analytic"] == pytest.approx(1000, rel=1e-9)   # the JERK limit
        assert trap["duration_s"] < s["duration_s"] < quin["duration_s"]


def test_fig7_trapezoid_5750_quintic_26_45():
    program = load_program(ROOT / "programs/paper_fig7.scr")
    runs = runs_by(compare_profiles(["trapezoid", "quintic"], program))
    assert runs[("trapezoid", 4)]["path_jerk_peak"] == pytest.approx(23 / 0.004, rel=1e-9)
    quin = runs[("quintic", 4)]
    assert quin["path_jerk_peak_analytic"] == pytest.approx(1.5 * 23**2 / 30, rel=1e-12)
    assert quin["path_jerk_peak"] == pytest.approx(26.45, rel=0.01)


def test_sampled_jerk_is_exact_on_a_cubic_even_with_a_short_last_step():
    t = np.r_[np.arange(0, 1, 0.01), 0.995]
    x = 3.0 * t**3 - t**2 + 5
    assert np.allclose(sampled_jerk(t, x[:, None]), 18.0, rtol=1e-6)


def test_cli_compare_reads_naturally_and_prints_json():
    result = runner.invoke(app, ["compare", "trapezoid", "vs", "quintic"])
    assert result.exit_code == 0, result.output
    assert "paper_table2" in result.output and "-99.9 %" in result.output
    result = runner.invoke(app, ["compare", "trapezoid", "QUINTIC", "scurve",
                                 str(ROOT / "programs/paper_fig7.scr"), "--cycle", "4ms,20ms",
                                 "--json"])
    assert result.exit_code == 0, result.output
    report = json.loads(result.output)
    assert report["program"].endswith("paper_fig7.scr")
    assert [(r["profile"], r["cycle_s"]) for r in report["runs"]] == [
        (p, c) for c in (0.004, 0.02) for p in ("trapezoid", "quintic", "scurve")]
    keys = {"profile", "cycle_s", "duration_s", "path_jerk_peak", "path_jerk_peak_analytic",
            "path_accel_peak", "path_speed_peak", "tcp_jerk_peak", "joint_jerk_peak",
            "joint_speed_peak"}
    for run in report["runs"]:
        assert keys <= run.keys()
        assert len(run["joint_jerk_peak"]) == 4 and len(run["joint_speed_peak"]) == 4


@pytest.mark.parametrize("args, code, message", [
    (["quintic"], 1, "two or more different profiles"),
    (["quintic", "vs", "quintic"], 1, "two or more different profiles"),
    (["quintic", "nosuch", "trapezoid"], 1, "'nosuch' is not a profile"),
    (["quintic", "trapezoid", "missing.scr"], 3, "cannot read missing.scr"),
    (["quintic", "trapezoid", "--cycle", "0"], 1, "--cycle '0' must be in [0.01 ms, 1 s]"),
])
def test_cli_compare_errors(args, code, message):
    result = runner.invoke(app, ["compare", *args])
    assert result.exit_code == code
    assert message in result.output and "Traceback" not in result.output
