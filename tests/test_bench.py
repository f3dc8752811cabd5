"""`scaractl bench`: the generated programs are valid and the report has the contract's keys.

Speed itself is measured by the benchmark, never asserted here.
"""

import json
import math

import numpy as np
import pytest
from typer.testing import CliRunner

from scaractl.bench.cases import CASES, PAPER, program_text, run_case, segments_for
from scaractl.cli.main import app
from scaractl.kinematics.scara import forward
from scaractl.lang import compile_program
from scaractl.motion.sampler import sample_all
from scaractl.motion.planned import build

runner = CliRunner()


def test_segments_keep_the_papers_ratio():
    assert segments_for("joint", 10_000_000) == PAPER["joint"][0] == 20_986
    assert segments_for("line", 10_000_000) == 1_178
    assert segments_for("spline", 10_000_000) == 326
    assert segments_for("spline", 1_000) == 1


@pytest.mark.parametrize("case", CASES)
def test_generated_programs_stream_exactly(case):
    program = compile_program(program_text(case, 12), path=f"<{case}>")
    assert len(program.moves) == 12
    cols = sample_all(build(program))
    q = np.column_stack([cols[c] for c in ("j1", "j2", "j3", "j4")])
    p = np.column_stack([cols[c] for c in ("x", "y", "z", "phi")])
    assert np.abs(forward(build(program).robot, q) - p).max() < 1e-9


@pytest.mark.parametrize("case", [c for c in CASES if c != "joint"])
def test_generated_targets_stay_within_reach_at_any_size(case):
    """Every Cartesian target of the cases' programs lies within the arm's reach, also at
    1e7 cycles (the raster's passes go over their field again instead of out of reach)."""
    import re

    text = program_text(case, segments_for(case, 10_000_000))
    xy = np.array([[float(a), float(b)] for a, b in re.findall(r"\(([-\d.]+), ([-\d.]+),", text)])
    r = np.hypot(xy[:, 0], xy[:, 1])
    assert len(xy) > 300 and r.min() > 100.0 and r.max() < 400.0


def test_run_case_reports_what_it_measured():
    result = run_case("line", 30_000, write="npz")
    assert result.cycles == 30_000 and result.segments == segments_for("line", 30_000)
    assert result.ns_per_cycle > 0 and result.write_s is not None and result.peak_rss_mb > 0


def test_cli_bench_json_has_the_contract_keys():
    result = runner.invoke(app, ["bench", "--cycles", "20000", "--case", "joint", "--case",
                                 "arc", "--repeat", "1", "--json"])
    assert result.exit_code == 0, result.output
    report = json.loads(result.output)
    assert [c["name"] for c in report["cases"]] == ["joint", "arc"]
    for c in report["cases"]:
        assert {"name", "cycles", "segments", "ns_per_cycle", "baseline_ruckig_ns_per_cycle"} <= c.keys()
        assert c["cycles"] == 20_000
    assert report["baseline"]["ruckig_update_ns_per_cycle"] > 0
    assert [a["queue_moves"] for a in report["online"]["append"]] == [100, 300]


def test_cli_bench_table_and_errors():
    result = runner.invoke(app, ["bench", "--cycles", "20000", "--case", "spline"])
    assert result.exit_code == 0, result.output
    assert "spline" in result.output and "ruckig update()" in result.output
    assert "one MOVL appended" in result.output and "append, CPU" in result.output
    result = runner.invoke(app, ["bench", "--case", "nosuch"])
    assert result.exit_code == 1 and "'nosuch'" in result.output
    result = runner.invoke(app, ["bench", "--write", "xls", "--cycles", "20000"])
    assert result.exit_code == 1 and "expected one of csv, parquet, npz" in result.output


def test_online_bench_reports_cost_and_jitter():
    from scaractl.bench.cases import online_bench

    report = online_bench(20_000, jitter_cycles=50, queues=(20, 60))
    assert report["rows"] > 0 and report["ns_per_cycle"] > 0 and report["append_ms"] > 0
    assert report["realtime_2ms"]["cycles"] >= 50 and report["realtime_2ms"]["max_ms"] >= 0
    assert [a["queue_moves"] for a in report["append"]] == [20, 60]
    assert all(a["ms_per_append"] > 0 and a["cpu_ms_per_append"] > 0 and a["appends"] == 21
               for a in report["append"])


def test_online_table_shows_the_append_cost_per_queue_length():
    from scaractl.cli.render import online_table
    from rich.console import Console

    online = {"rows": 10, "statements": 3, "ns_per_cycle": 900.0, "append_ms": 4.0,
              "realtime_2ms": {"max_ms": 0.5, "mean_ms": 0.1, "cycles": 50},
              "append": [{"queue_moves": q, "appends": 21, "ms_per_append": ms,
                          "cpu_ms_per_append": ms} for q, ms in ((100, 4.0), (10_000, 6.0))]}
    console = Console(width=120, record=True)
    console.print(online_table(online))
    text = " ".join(console.export_text().split())
    assert "10000" in text and "6.00" in text and "1.50" in text and "900 ns per row" in text


#: Our duration over TOPP-RA's on the line, per profile, as docs/performance.md gives them
#: (the line's row of "Against the time optimum"); the planner may get faster, not slower
#: than these by more than 10 %.
TOPPRA_LINE_RATIO = {"quintic": 1.63, "scurve": 1.33, "trapezoid": 1.01}


def test_toppra_bounds_our_duration_on_the_line():
    """TOPP-RA's time optimum under the joint speed and acceleration limits is a lower bound
    for our plan on the same path (ours also limits the joints' jerk), and ours is within 10 %
    of the ratio docs/performance.md states for each profile."""
    from scaractl.bench.optimum import toppra_program_text
    from scaractl.bench.topp import ToppUnsupported, toppra_result

    program = compile_program(toppra_program_text("line"), path="<toppra line>")
    opt = toppra_result(build(program))     # gridpoints doubled from 400 until within 1e-3
    assert np.isfinite(opt.duration) and opt.duration > 0 and opt.change <= 1e-3
    assert opt.speed_share <= 1.001 and opt.accel_share <= 1.001      # it keeps the limits
    # by hand: the TCP is at most r = 292 mm from j1's axis and l2 = 150 mm from j2's, so it
    # moves at most 300 deg/s * r + 400 deg/s * l2; 300 mm take longer than that allows
    assert opt.duration > 300 / (math.radians(300) * math.hypot(250, 150) + math.radians(400) * 150)
    for profile, ratio in TOPPRA_LINE_RATIO.items():
        ours = build(program, profile=profile).duration
        # TOPP-RA converges from above (within 1e-3): ours may sit at most that below it
        assert (1 - 1e-3) * opt.duration <= ours <= 1.1 * ratio * opt.duration, (profile, ours)
    joint = build(compile_program("MOVJ J(10, 80, 20, 0)\nMOVL (300, 0, 50, 0)\n"))
    with pytest.raises(ToppUnsupported, match="Cartesian moves only"):
        toppra_result(joint)


def test_joint_rows_set_movj_and_the_jump_cycle_beside_their_ruckig_references():
    """MOVJ's S-curve and trapezoid are ruckig's synchronized PTP; the standard JUMP cycle is
    within 1.15 of the decoupled-axes bound for every profile; the table shows the rows."""
    from rich.console import Console

    from scaractl.bench.optimum import joint_bench
    from scaractl.cli.render import joint_table

    report = joint_bench()
    cases = {c["name"]: c for c in report["cases"]}
    assert set(cases) == {"movj", "jump", "movj zone 5", "movj zone 20", "movj zone 200", "bead"}
    for zone in (5, 20, 200):          # a ZONE saves time over the exact stops, every profile
        assert all(r < 1.0 for r in cases[f"movj zone {zone}"]["ratio"].values())
    for profile in ("scurve", "trapezoid"):
        assert abs(cases["movj"]["ratio"][profile] - 1.0) < 1e-6
    assert cases["movj"]["ratio"]["quintic"] > 1.0                   # the paper's zones
    assert all(r <= 1.15 for r in cases["jump"]["ratio"].values())
    assert cases["jump"]["reference_s"]["trapezoid"] < cases["jump"]["reference_s"]["scurve"]
    console = Console(width=100, record=True)
    console.print(joint_table(report))
    lines = console.export_text().splitlines()
    jump = next(line for line in lines if line.startswith("jump "))
    assert jump.split()[-1] == "[2]"      # on one row of 100 columns, its reference by number...
    text = " ".join(" ".join(lines).split())
    assert "[2] decoupled axes" in text               # ...which the caption explains


def test_rest_to_rest_reference_is_the_1d_time_optimum_by_hand():
    """The bead's reference at hand values: S-curve that reaches ACCEL (t = v/a + a/j per
    ramp, each ramp v t / 2 long), one that does not (a^2/j > v: t = 2 sqrt(v/j)), and the
    trapezoid (no jerk limit) with DECEL below ACCEL (t = v/a and v/d)."""
    from scaractl.bench.optimum import rest_to_rest

    length = 200 + 40 * math.pi                                    # the stadium bead
    # the ramp to 100 mm/s at 1000 mm/s^2 and 50 000 mm/s^3: 0.1 + 0.02 s, 6 mm, each end
    assert rest_to_rest(length, 100, 1000, 1000, 50_000).duration == pytest.approx(
        0.12 + length / 100, abs=1e-9)
    assert rest_to_rest(length, 100, 1000, 1000, 5_000).duration == pytest.approx(
        2 * math.sqrt(100 / 5_000) + length / 100, abs=1e-9)
    assert rest_to_rest(length, 100, 1000, 500, math.inf).duration == pytest.approx(
        100 / 1000 / 2 + 100 / 500 / 2 + length / 100, abs=1e-9)


def test_bead_row_against_its_1d_reference():
    """The dispensing bead of `bench --toppra`: its references are the 1-D time optima over
    its planned length (by hand), ours never beats them, and the speed figures are those of
    the rows: the reference trapezoid's share at >= 97 % of the feed counted by hand from its
    closed form, its middle at the feed."""
    import io

    from rich.console import Console

    from scaractl.bench.optimum import PROFILES, bead_case
    from scaractl.cli.render import joint_table
    from scaractl.cli.render import show

    case = bead_case()
    assert case["name"] == "bead" and case["program"].count("MOVC") == 2
    assert (case["feed_mm_s"], case["accel_mm_s2"], case["decel_mm_s2"], case["jerk_mm_s3"],
            case["cycle_s"]) == (100, 1000, 1000, 50_000, 0.002)       # the robot's defaults
    length = case["length_mm"]       # the tangent junctions' transitions (TOLERANCE 0.001 mm)
    assert abs(length - (200 + 40 * math.pi)) < 1e-3                  # cut it a little
    assert case["middle_mm"] == [50.0, pytest.approx(length - 50.0)]
    ref = case["reference_s"]
    assert ref["quintic"] == ref["scurve"] == pytest.approx(0.12 + length / 100, abs=1e-9)
    assert ref["trapezoid"] == pytest.approx(0.1 + length / 100, abs=1e-9)
    for p in PROFILES:
        assert case["ratio"][p] == pytest.approx(case["ours_s"][p] / ref[p], rel=1e-12)
        assert case["ratio"][p] >= 1 - 1e-9, p                   # a lower bound for ours
        assert 0 < case["at_feed_share"][p] <= 1
        # the feed kept through the tangent junctions, within 97 % (issue 26's bead): the
        # S-curve's and the quintic's j2 jerk on the half circles' transitions leaves 97.4
        assert 97.0 <= case["middle_min_speed_mm_s"][p] <= 100 * (1 + 1e-9), p
        assert 50 <= case["middle_min_at_mm"][p] <= length - 50
        assert case["reference_middle_min_speed_mm_s"][p] == pytest.approx(100, abs=1e-6)
    # the reference trapezoid's rows: v = min(a t, v, a (T - t)) at t = k * 2 ms, the last
    # row at or after the stop (as the stream's)
    T = ref["trapezoid"]
    t = np.minimum(np.arange(math.ceil(T / 0.002) + 1) * 0.002, T)
    v = np.minimum(np.minimum(1000 * t, 100), 1000 * (T - t))
    assert case["reference_at_feed_share"]["trapezoid"] == pytest.approx(np.mean(v >= 97),
                                                                         abs=1e-12)
    out = io.StringIO()
    report = {"note": "n", "cases": [case]}
    show(Console(file=out, width=60), joint_table(report))   # piped: as wide as it needs
    text = out.getvalue()
    assert "dispensing bead" in text and "at feed" in text and "…" not in text
    assert f"{100 * case['at_feed_share']['scurve']:.1f}" in text


def test_parse_case_reads_a_cam_program_beside_the_grammar_alone():
    from scaractl.bench.cases import cam_program_text, parse_bench
    from scaractl.lang.plain import read_line

    text = cam_program_text(1200)
    lines = text.splitlines()
    assert len(lines) == 1200
    assert any(" V=" in s for s in lines) and any("ZONE=" in s for s in lines)
    assert "" in lines and any(s.startswith(";") for s in lines)
    # all but the START line are plain: the case measures the plain reader
    assert [s for k, s in enumerate(lines, 1) if read_line(s, k) is None] == [
        "START (290, 0, 50, 0)"]
    report = parse_bench(3000)
    assert report["name"] == "parse" and report["lines"] == 3000 and report["cycles"] == 0
    assert report["segments"] == len(compile_program(cam_program_text(3000)).moves)
    assert report["lines_per_s"] > 0 and report["baseline_grammar_lines_per_s"] > 0
    assert report["baseline_lines"] == 3000 and report["expand_us_per_line"] >= 0


def test_cli_bench_parse_case():
    result = runner.invoke(app, ["bench", "--cycles", "20000", "--case", "parse", "--json"])
    assert result.exit_code == 0, result.output
    (case,) = json.loads(result.output)["cases"]
    assert {"name", "cycles", "segments", "ns_per_cycle", "baseline_ruckig_ns_per_cycle",
            "lines", "lines_per_s", "baseline_grammar_lines_per_s"} <= case.keys()
    assert case["lines"] == 2000 and case["ns_per_cycle"] is None and case["vs_ruckig"] is None
    assert json.loads(result.output)["online"] is None     # parsing alone: no online bench
    result = runner.invoke(app, ["bench", "--cycles", "20000", "--case", "parse"])
    assert result.exit_code == 0, result.output
    assert "lines/s" in result.output and "grammar alone" in result.output
    # beside a motion case, as the plain 'scaractl bench' runs it (the parse case has no
    # write time: the motion table had failed on it, an internal error)
    result = runner.invoke(app, ["bench", "--cycles", "20000", "--case", "parse", "--case", "spline"])
    assert result.exit_code == 0, result.output
    assert "lines/s" in result.output and "spline" in result.output


def test_a_case_whose_process_dies_is_an_error_not_a_hang():
    """A case's process killed before it reports (out of memory, a signal) ends the bench
    with an error naming the case and the exit code, instead of waiting for ever."""
    import multiprocessing
    import os

    from scaractl.bench.cases import _reported
    from scaractl.errors import ScaraError

    ctx = multiprocessing.get_context("spawn")
    queue = ctx.Queue()
    proc = ctx.Process(target=os._exit, args=(9,))
    proc.start()
    with pytest.raises(ScaraError, match=r"bench case raster: .*exit code 9"):
        _reported("case raster", proc, queue)


def test_million_case_reports_each_length_from_its_own_process():
    from scaractl.bench.cases import OPT_IN, long_bench, long_program_text

    assert "million" in OPT_IN and long_program_text(5).count("MOVL") == 5
    report = long_bench((200, 400), write="csv")
    assert [r["moves"] for r in report["runs"]] == [200, 400]
    for r in report["runs"]:
        assert r["rows"] > 0 and r["cpu_s"] > 0 and r["peak_rss_mb"] > 0
        assert r["notes"] > r["moves"]          # a reduced zone and a lowered speed a move
    assert report["per_move_ratio"] > 0


def test_cli_bench_runs_the_million_case_only_when_named(monkeypatch):
    import scaractl.bench.cases

    monkeypatch.setattr(scaractl.bench.cases, "LONG_MOVES", (150, 300))
    result = runner.invoke(app, ["bench", "--cycles", "20000", "--case", "million"])
    assert result.exit_code == 0, result.output
    assert "million" in result.output and "peak" in result.output
    assert "million" not in scaractl.bench.cases.ALL_CASES         # not in the default run
