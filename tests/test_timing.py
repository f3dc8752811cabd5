"""The timing table (scaractl.output.timing) and the summaries' TCP peaks on every kind of
move: times checked against the stream's own rows, limits against the planner's notes."""

from __future__ import annotations

import json
import re
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
from typer.testing import CliRunner

from scaractl.cli.main import app
from scaractl.cli.stdio import read_program
from scaractl.kinematics.robot import default_robot
from scaractl.lang import compile_program
from scaractl.motion.sampler import sample_all
from scaractl.pipeline.compare import compare_profiles
from scaractl.pipeline.run import run_program

ROOT = Path(__file__).resolve().parents[1]
PROGRAMS = ROOT / "programs"
runner = CliRunner()
#: What a move without a note of its own may be limited by.
PLAIN = re.compile(r"^(feed|JSPEED \d+ %|ACCEL/DECEL|joint acceleration|wait|input \d+|"
                   r"none \(already there\))$")


def _run(name: str):
    arm = default_robot()
    result = run_program(read_program(PROGRAMS / name, arm), arm)
    return result, sample_all(result.trajectory)


@pytest.fixture(scope="module", params=["palletize_12.scr", "pick_12.scr"])
def loop_run(request):
    return _run(request.param)


def test_move_times_add_up_and_start_where_the_stream_says(loop_run):
    result, rows = loop_run
    timing, cycle = result.timing(), result.trajectory.cycle
    assert sum(m.duration_s for m in timing.moves) == pytest.approx(result.duration, abs=cycle)
    seg, t = rows["segment"].astype(int), rows["t"]
    for m in timing.moves:
        mine = np.flatnonzero(seg == m.index)
        if m.duration_s >= cycle:        # every row of a move lies within its time
            assert len(mine) and t[mine[0]] >= m.start_s - 1e-9
            assert t[mine[0]] - m.start_s < cycle + 1e-9
            assert t[mine[-1]] < m.start_s + m.duration_s + cycle   # (the last: the held end)
            # its TCP peak: the stream's highest v on its rows
            assert m.peak_speed == pytest.approx(np.max(np.abs(rows["v"][mine])), rel=1e-12)


def test_pass_times_add_up_to_the_loop_and_to_the_rows(loop_run):
    result, rows = loop_run
    timing, cycle = result.timing(), result.trajectory.cycle
    seg, t = rows["segment"].astype(int), rows["t"]
    outer = [p for p in timing.passes if p.depth == 1]
    inside = {i for p in outer for i in range(p.first_move, p.last_move + 1)}
    rest = sum(m.duration_s for m in timing.moves if m.index not in inside)
    assert sum(p.duration_s for p in outer) + rest == pytest.approx(result.duration, abs=cycle)
    for p in timing.passes:
        mine = t[(seg >= p.first_move) & (seg <= p.last_move)]
        assert len(mine) * cycle == pytest.approx(p.duration_s, abs=1.001 * cycle)
        assert mine[0] == pytest.approx(p.start_s, abs=cycle)
    # the loop around one part: twelve passes, the cycle time per part
    parts = [lp for lp in timing.loops if lp.passes == 12 and lp.loop.startswith("FOR")]
    assert parts and parts[-1].min_s <= parts[-1].mean_s <= parts[-1].max_s
    assert 12 * parts[-1].mean_s == pytest.approx(
        sum(p.duration_s for p in timing.passes if p.loop == parts[-1].loop), rel=1e-12)


def _lowered(notes) -> dict:
    """(file, line) -> the limit a speed-lowered note names ("TCP acceleration")."""
    out = {}
    for n in notes:
        if n.code == "speed-lowered":
            found = re.search(r"by the (.+?) limit", n.message)
            out[(n.span.source.path if n.span.source else None, n.span.line)] = found[1]
    return out


#: The built-in arm with the Cartesian ACCEL and DECEL it had before issue 30 (100 mm/s^2):
#: the glue bead's arcs are then held below their feed by the TCP acceleration.
SLOW_ARM = replace(default_robot(), accel=100.0, decel=100.0)


@pytest.mark.parametrize("name, arm", [("palletize_12.scr", None), ("pick_12.scr", None),
                                       ("dispense_nozzle.scr", None), ("glue_bead.scr", None),
                                       ("glue_bead.scr", SLOW_ARM)],
                         ids=["palletize_12", "pick_12", "dispense_nozzle", "glue_bead",
                              "glue_bead-accel-100"])
def test_each_moves_limit_is_the_one_its_notes_name(name, arm):
    arm = arm or default_robot()
    result = run_program(read_program(PROGRAMS / name, arm), arm)
    named = _lowered(result.trajectory.notes)
    own = result.trajectory.program.path
    moves = result.timing().moves
    for k, (m, move) in enumerate(zip(moves, result.trajectory.program.moves)):
        limit = named.get((None if m.file == own else m.file, m.line))
        # a line's transition into an arc is held by the arc's curvature: the arc's note
        own_limit, _, held = m.limit.partition("; transition: ")
        if held:
            after = moves[k + 1]
            assert held == named.get((None if after.file == own else after.file, after.line)), m
        if limit is None:
            assert PLAIN.match(own_limit), (m, "a limit no note names")
        else:
            assert limit in own_limit, (m, limit)
        if move.kind == "WAIT":
            assert m.duration_s == pytest.approx(move.duration, abs=1e-9)
    if name == "glue_bead.scr":
        arcs = [m.limit for m, move in zip(result.timing().moves, result.trajectory.program.moves)
                if move.kind == "MOVC"]
        if arm is SLOW_ARM:        # all 7 of its arcs (measured)
            assert sum(limit == "TCP acceleration" for limit in arcs) >= 4
        else:                      # the built-in ACCEL 1000: every arc at its feed (issue 30)
            assert arcs and all(limit == "feed" for limit in arcs), arcs


def test_hand_cases_feed_accel_jspeed_wait_and_a_move_already_there():
    # Trapezoid, A = D = 10 mm/s^2 at 30 mm/s over 300 mm: 3 s up, 7 s at feed, 3 s down = 13 s
    text = ("PROFILE trapezoid\nACCEL 10\nDECEL 10\nMOVJ (350, -150, 50, 0)\n"
            "MOVL (350, 150, 50, 0) V=30\nMOVL (340, 150, 50, 0) V=30\nWAIT 0.25 s\n"
            "MOVL (350, 150, 50, 0) V=300\nJSPEED 50 %\nMOVJ J(-60, 60, 50, 0)\n")
    arm = default_robot()
    moves = run_program(compile_program(text), arm).timing().moves
    line = moves[1]
    assert (line.start_s, line.limit) == (moves[0].duration_s, "feed")
    assert line.duration_s == pytest.approx(13.0, abs=1e-9)
    assert line.peak_speed == pytest.approx(30.0, abs=1e-9)
    assert moves[2].limit == "ACCEL/DECEL" and moves[2].peak_speed < 30.0   # 10 mm
    assert moves[3].limit == "wait" and moves[3].duration_s == pytest.approx(0.25, abs=1e-12)
    assert moves[4].limit == "ACCEL/DECEL" and moves[4].peak_speed < 300.0  # 10 mm at 300 mm/s
    assert moves[5].limit in ("JSPEED 50 %", "joint acceleration")
    again = run_program(compile_program("MOVJ J(0, 90, 0, 0)\nMOVL (300, 0, 50, 0)\n"), arm)
    assert again.timing().moves[0].limit == "none (already there)"
    assert again.timing().moves[0].duration_s == 0.0


@pytest.mark.parametrize("name", ["palletize_12.scr", "sim_movj.scr"])
def test_a_joint_move_programs_summary_has_the_tcps_real_peaks(name):
    result, rows = _run(name)
    summary = result.summary()
    v, a = np.max(np.abs(rows["v"])), np.max(np.abs(rows["a"]))
    assert v > 100.0 and summary["path_speed_peak"] == pytest.approx(v, rel=0.01)
    assert summary["path_accel_peak"] == pytest.approx(a, rel=0.01)
    sampled = np.max(np.abs(np.diff(rows["a"]))) / result.trajectory.cycle
    assert summary["path_jerk_peak"] == pytest.approx(sampled, rel=0.01)
    assert summary["path_jerk_peak_analytic"] >= np.max(np.abs(rows["jerk"])) * (1 - 1e-12)
    report = compare_profiles(["trapezoid", "quintic"], result.trajectory.program)
    for run in report.runs:
        assert run["path_speed_peak"] > 100.0 and run["path_accel_peak"] > 100.0


def test_json_carries_the_timing_and_compare_shows_it_side_by_side():
    program = str(PROGRAMS / "palletize_12.scr")
    summary = json.loads(runner.invoke(app, ["run", program, "--json"]).stdout)
    moves, passes = summary["timing"]["moves"], summary["timing"]["passes"]
    assert len(moves) == summary["moves"] and len(passes) == 12
    assert {"line", "file", "start_s", "duration_s", "peak_speed", "limit"} <= set(moves[0])
    report = json.loads(runner.invoke(app, ["check", program, "--json"]).stdout)
    assert report["timing"]["moves"] == moves
    result = runner.invoke(app, ["compare", "trapezoid", "quintic", program])
    assert result.exit_code == 0, result.output
    assert "timing per move" in result.output and "mean pass" in result.output
    assert "trapezoid\nduration" in result.output or "duration [s]" in result.output
    shown = runner.invoke(app, ["run", program])
    assert "passes of each loop" in shown.output and "FOR k" in shown.output
    assert f"{moves[3]['duration_s']:.3f}" in shown.output
