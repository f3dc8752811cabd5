"""Programs block by block (scaractl/pipeline/blocked.py): the stream, summary, notes and
timing are the whole pipeline's, with small blocks forced on small programs; errors in a late
block are the whole pipeline's and leave no file; what the blocks cannot do runs whole; the
window the blocks keep does not grow with the program."""

import contextlib
from pathlib import Path

import numpy as np
import pytest

from scaractl.pipeline.blocked import BlockedRun, TooLong, blocks, run_blocked
from scaractl.errors import ProgramError
from scaractl.kinematics.robot import default_robot
from scaractl.pipeline.run import RunResult, run_text

from random_programs import statements

ROBOT = default_robot()
PROGRAMS = Path(__file__).resolve().parents[1] / "programs"


def both(text, tmp_path, path="prog.scr", lines=5, **options):
    """The whole run and the blocked run of ``text`` (blocks of ``lines`` lines), each
    written to an NPZ: (whole, blocked, their streams)."""
    whole = run_text(text, ROBOT, path, output=tmp_path / "whole.npz", blocked=False, **options)
    blocked = run_text(text, ROBOT, path, output=tmp_path / "blocked.npz", blocked=True,
                       block_lines=lines, **options)
    with np.load(tmp_path / "whole.npz") as a, np.load(tmp_path / "blocked.npz") as b:
        streams = {c: a[c] for c in a.files}, {c: b[c] for c in b.files}
    return whole, blocked, streams


def assert_same(whole, blocked, streams):
    a, b = streams
    assert a.keys() == b.keys() and len(a["t"]) == len(b["t"])
    for c in a:
        if c != "units":
            assert np.abs(a[c].astype(float) - b[c].astype(float)).max(initial=0.0) <= 1e-9, c
    sa, sb = whole.summary(), blocked.summary()
    n = len(sb["notes"])
    assert sa["notes"][:n] == sb["notes"]
    assert sb.get("notes_omitted", 0) == len(sa["notes"]) - n
    for key in sa:
        if key != "notes":
            assert close(sa[key], sb[key]), key


def close(a, b) -> bool:
    """Equal, numbers within 1e-9."""
    if isinstance(a, float) and isinstance(b, float):
        return abs(a - b) <= 1e-9 or a == b
    if isinstance(a, list) and isinstance(b, list):
        return len(a) == len(b) and all(close(x, y) for x, y in zip(a, b))
    if isinstance(a, dict) and isinstance(b, dict):
        return a.keys() == b.keys() and all(close(a[k], b[k]) for k in a)
    return a == b


def moves(seed: int, count: int) -> str:
    """A random program (:func:`random_programs.statements`: lines, arcs, splines, joint
    moves, waits, ZONEs and feeds) with JUMPs, FOR loops, IF blocks and CALLs of a PROC among
    them (so blocks end only between whole blocks)."""
    rng = np.random.default_rng(seed + 1000)
    out = ["SPEED 150", "ACCEL 1800", "LIMZ 90", "START (280, 0, 50, 0)",
           "PROC hop(dx)", "  MOVL Here + (dx, 2, 0, 0)", "  MOVL Here + (0, -2, 0, 0)",
           "ENDPROC"]
    for k, line in enumerate(statements(seed, count)):
        out.append(line)
        x, y, z = 240 + 50 * rng.random(), -60 + 120 * rng.random(), 45 + 10 * rng.random()
        extra = rng.choice(["", "", "JUMP", "FOR", "IF", "CALL"])
        if extra == "JUMP":
            out.append(f"JUMP ({x:.3f}, {y:.3f}, {z:.3f}, 0) ARCH 5, 10")
        elif extra == "FOR":
            out += ["FOR i = 1 TO 3", f"  MOVL ({x:.3f}, {y:.3f} + i, {z:.3f}, 0)",
                    "  MOVL Here + (1.5, 0, 0, 0)", "NEXT i"]
        elif extra == "IF":
            out += [f"IF {k % 2} == 1 THEN", f"  MOVL ({x:.3f}, {y:.3f}, {z:.3f}, 0)", "ELSE",
                    f"  MOVL ({x:.3f}, {y:.3f}, {z + 1:.3f}, 0)", "ENDIF"]
        elif extra == "CALL":
            out.append(f"CALL hop({rng.choice([1, 3])})")
    return "\n".join(out) + "\n"


def io_moves(seed: int, count: int) -> str:
    """:func:`moves` with digital I/O: DOUTs between moves (after corners, stops, waits and
    loops), triggers on lines, arcs, splines and joint moves at positive and negative
    distances and times, and WAIT DINs (with and without TIMEOUT)."""
    rng = np.random.default_rng(seed + 2000)
    out = []
    for line in moves(seed, count).splitlines():
        word = line.split(None, 1)[0] if line.strip() else ""
        if word in ("MOVL", "MOVJ", "MOVC", "SPLINE") and rng.random() < 0.5:
            offset = rng.choice(["0.2 mm", "-0.3 mm", "0 mm", "0.004 s", "-0.003 s", "1 ms"])
            line += f" DOUT({rng.integers(1, 4)}, {rng.choice(['ON', 'OFF'])}, {offset})"
        out.append(line)
        if word in ("MOVL", "MOVJ", "JUMP", "SPLINE", "MOVC", "WAIT", "NEXT", "ENDIF"):
            r = rng.random()
            if r < 0.25:
                out.append(f"DOUT {rng.integers(1, 4)} {rng.choice(['ON', 'OFF'])}")
            elif r < 0.32:
                out.append(f"WAIT DIN {rng.integers(1, 3)} ON" + rng.choice(["", " TIMEOUT 2 s"]))
    return "\n".join(out) + "\n"


def dispensing(lines: int) -> str:
    """A CAM dispensing program of ``lines`` lines: beads of short blended lines, the valve
    (output 1) opened and shut between moves around each bead, output 2 switched along it
    by distance and by time."""
    out = ["CYCLE 2 ms", "SPEED 150", "ACCEL 2000", "ZONE 0.5", "START (310, 0, 50, 0)"]
    i = 0
    while len(out) < lines:
        a = i * 0.01
        x, y = 250 + 60 * np.cos(a), 60 * np.sin(a)
        out += [f"MOVL ({x:.3f}, {y:.3f}, 55, 0)", "DOUT 1 ON",
                f"MOVL ({x + 1:.3f}, {y:.3f}, 50, 0) DOUT(2, ON, 0.3 mm)",
                f"MOVL ({x + 1:.3f}, {y + 1:.3f}, 50, 0) DOUT(2, OFF, -0.01 s)",
                f"MOVL ({x:.3f}, {y + 1 - 0.2 * (i % 3):.3f}, 50, 0)", "DOUT 1 OFF"]
        i += 1
    return "\n".join(out) + "\n"


@contextlib.contextmanager
def whole_pipeline(monkeypatch):
    """A context in which the command line runs the whole pipeline (as a program the blocks
    cannot run exactly), for the results block by block to be compared with."""
    import scaractl.pipeline.run
    from scaractl.lang import compile_program

    def whole(text, robot, path, base, *args, **kwargs):
        return compile_program(text, robot, path, base), None

    with monkeypatch.context() as patch:
        patch.setattr(scaractl.pipeline.run, "run_by_blocks", whole)
        yield


def forbid_whole_plan(monkeypatch) -> None:
    """From here on, a whole plan (``pipeline.run_program``) fails the test."""
    import scaractl.pipeline.run

    def no_whole_plan(*args, **kwargs):
        raise AssertionError("the whole program was planned")

    monkeypatch.setattr(scaractl.pipeline.run, "run_program", no_whole_plan)


def test_blocks_end_between_whole_statements():
    text = "\n".join(["MOVL P", "FOR i = 1 TO 2", "MOVL P", "NEXT i", "MOVL P", "MOVL P"])
    assert list(blocks(text, 2)) == ["MOVL P\nFOR i = 1 TO 2\nMOVL P\nNEXT i", "MOVL P\nMOVL P"]
    assert "\n".join(blocks(text + "\n", 1)) == text + "\n"


@pytest.mark.parametrize("name", sorted(p.name for p in PROGRAMS.glob("*.scr")))
def test_shipped_programs_run_block_by_block_as_whole(name, tmp_path):
    path = PROGRAMS / name
    whole, blocked, streams = both(path.read_text(), tmp_path, str(path), lines=3)
    assert_same(whole, blocked, streams)
    supported = " AT " not in path.read_text()          # SPEED ... AT runs whole
    assert isinstance(blocked, BlockedRun) == supported


@pytest.mark.parametrize("seed", range(6))
def test_random_programs_run_block_by_block_as_whole(seed, tmp_path):
    text = moves(seed, 60)
    whole, blocked, streams = both(text, tmp_path, lines=4)    # made within reach: no refusal
    assert isinstance(blocked, BlockedRun) and blocked.blocks > 10
    assert_same(whole, blocked, streams)


@pytest.mark.parametrize("seed", range(2))
def test_fast_trapezoid_programs_run_block_by_block_as_whole(seed, tmp_path):
    """The same at the trapezoid with the joints binding (SPEED 3000, ACCEL 60 000): most of
    its sections planned at their points (docs/motion.md, "The trapezoid at points"), whose
    sweeps the blocks' finality and look-ahead ask as the whole plan does."""
    text = "PROFILE trapezoid\n" + moves(seed, 40).replace("SPEED 150", "SPEED 3000").replace(
        "ACCEL 1800", "ACCEL 60000\nDECEL 60000")
    whole, blocked, streams = both(text, tmp_path, lines=4)
    assert isinstance(blocked, BlockedRun) and blocked.blocks > 10
    sections = whole.trajectory.plan.sections
    assert sum(s.limits.points is not None for s in sections) > len(sections) / 2
    assert_same(whole, blocked, streams)


@pytest.mark.parametrize("seed", range(2))
def test_fast_s_curve_programs_run_block_by_block_as_whole(seed, tmp_path):
    """The same at the S-curve with the joints binding (SPEED 3000, ACCEL 60 000, JERK
    2e6): its sections carry speed bands and each piece's shares of the joints' jerk chosen
    for its own time (docs/motion.md, "Limits along the path"), from its own points alone,
    so a block's pieces take the whole plan's."""
    text = "PROFILE scurve\nJERK 2000000\n" + moves(seed, 40).replace(
        "SPEED 150", "SPEED 3000").replace("ACCEL 1800", "ACCEL 60000\nDECEL 60000")
    whole, blocked, streams = both(text, tmp_path, lines=4)
    assert isinstance(blocked, BlockedRun) and blocked.blocks > 10
    sections = whole.trajectory.plan.sections
    assert sum(bool(s.limits.bands) for s in sections) > len(sections) / 2
    assert_same(whole, blocked, streams)


@pytest.mark.parametrize("seed", range(2))
def test_fast_quintic_programs_run_block_by_block_as_whole(seed, tmp_path, monkeypatch):
    """The same at the quintic with the joints binding: its laddered pieces choose their
    shares of the joints' jerk from their own points and end speeds (docs/motion.md, "Speed
    ladders"), so a block's pieces take the whole plan's."""
    from scaractl.motion.pieces import rating

    taken = []
    choose = rating.quintic_ladder
    monkeypatch.setattr(rating, "quintic_ladder", lambda *a: taken.append(
        (found := choose(*a))[0] != rating.QUINTIC_SHARES[0]) or found)
    text = "PROFILE quintic\nJERK 2000000\n" + moves(seed, 40).replace(
        "SPEED 150", "SPEED 3000").replace("ACCEL 1800", "ACCEL 60000\nDECEL 60000")
    whole, blocked, streams = both(text, tmp_path, lines=4)
    assert isinstance(blocked, BlockedRun) and blocked.blocks > 10
    assert any(taken)
    assert_same(whole, blocked, streams)


@pytest.mark.parametrize("seed", range(5))
def test_random_programs_with_io_run_block_by_block_as_whole(seed, tmp_path):
    """DOUTs, triggers and WAIT DINs: the do<n> columns, the output events and the notes
    ("input-at-once") are the whole run's, at blocks of 3 to 7 lines."""
    text = io_moves(seed, 60)
    whole, blocked, streams = both(text, tmp_path, lines=3 + seed % 5)
    assert isinstance(blocked, BlockedRun) and blocked.blocks > 10
    assert len(whole.summary()["output_events"]) > 50
    assert "input-at-once" in {n["code"] for n in blocked.summary()["notes"]}
    assert_same(whole, blocked, streams)


def test_an_output_named_only_in_a_late_block_has_its_column_from_the_first_row(tmp_path):
    body = line_program(60).splitlines()
    text = "\n".join(body[:50] + ["DOUT 7 ON", body[50] + " DOUT(9, ON, -0.5 mm)"]
                     + body[51:]) + "\n"
    whole, blocked, streams = both(text, tmp_path, lines=5)
    assert isinstance(blocked, BlockedRun) and blocked.blocks > 10
    assert_same(whole, blocked, streams)
    b = streams[1]
    assert b["do7"][0] == 0 and b["do7"][-1] == 1 and b["do9"][0] == 0 and b["do9"][-1] == 1
    assert blocked.summary()["output_columns"] == ["do7", "do9"]


@pytest.mark.parametrize("lines", [1, 2, 3])
def test_a_dout_after_moves_that_take_no_time_switches_as_whole(lines, tmp_path):
    """DOUTs after WAIT 0 s and moves to where the arm is: where the move that took time
    before them ends, also when the window's moves before them take none (the sections
    that did were dropped)."""
    body = line_program(40).splitlines()
    text = body[:3]
    for i, line in enumerate(body[3:]):
        text.append(line)
        if i % 4 == 1:
            state = "ON" if i % 8 == 1 else "OFF"
            text += ["WAIT 0 s"] * 10 + [line] * 3 + [f"DOUT {1 + i % 3} {state}"]
    whole, blocked, streams = both("\n".join(text) + "\n", tmp_path, lines=lines)
    assert isinstance(blocked, BlockedRun)
    assert_same(whole, blocked, streams)


def test_outputs_included_from_a_file_run_block_by_block_as_whole(tmp_path):
    (tmp_path / "valve.scr").write_text("PROC shot\n  DOUT 3 ON\n  WAIT 0.01 s\n"
                                        "  DOUT 3 OFF\nENDPROC\n")
    body = line_program(40).splitlines()
    text = "\n".join(['INCLUDE "valve.scr"'] + body[:30] + ["CALL shot"] + body[30:]) + "\n"
    out = tmp_path / "out"
    out.mkdir()
    whole, blocked, streams = both(text, out, path=str(tmp_path / "main.scr"), lines=4)
    assert isinstance(blocked, BlockedRun)
    assert_same(whole, blocked, streams)
    assert blocked.summary()["output_columns"] == ["do3"]


@pytest.mark.parametrize("case", ["by a name", "never set", "timed feed change"])
def test_outputs_a_scan_of_the_text_cannot_tell_run_whole(case, tmp_path):
    """An output given by an expression, or named by a DOUT that never runs (its column
    would be missing from the whole run's stream): the whole pipeline runs it, with the
    same result."""
    body = line_program(40).splitlines()
    extra = {"by a name": ["k = 2", "DOUT k ON"],
             "never set": ["IF 0 == 1 THEN", "  DOUT 5 ON", "ENDIF", "DOUT 1 ON"],
             "timed feed change": ["DOUT 1 ON", "SPEED 50 AT 0.5 s"]}[case]
    text = "\n".join(body[:20] + extra + body[20:]) + "\n"
    whole, blocked, streams = both(text, tmp_path, lines=5)
    assert isinstance(blocked, RunResult)
    assert_same(whole, blocked, streams)


def test_triggers_beyond_their_moves_are_the_whole_runs_error_and_leave_no_file(
        tmp_path, monkeypatch):
    """Every trigger beyond its move, in whichever block, is reported at once, as the whole
    run reports them (before any row), without a whole plan."""
    body = line_program(60).splitlines()
    body[10] += " DOUT(1, ON, 50 mm)"
    body[50] += " DOUT(2, ON, -3 s)"
    text = "\n".join(body) + "\n"
    with pytest.raises(ProgramError) as whole:
        run_text(text, ROBOT, "prog.scr", blocked=False)
    forbid_whole_plan(monkeypatch)
    with pytest.raises(ProgramError) as blocked:
        run_text(text, ROBOT, "prog.scr", output=tmp_path / "out.npz", blocked=True,
                 block_lines=5)
    assert str(blocked.value) == str(whole.value)
    assert [d.span.line for d in blocked.value.diagnostics] == [11, 51]
    assert list(tmp_path.iterdir()) == []


def test_profile_and_cycle_overrides_run_block_by_block_as_whole(tmp_path):
    text = moves(3, 30)
    whole, blocked, streams = both(text, tmp_path, lines=6, profile="scurve", cycle=0.004)
    assert isinstance(blocked, BlockedRun)
    assert_same(whole, blocked, streams)


def line_program(n: int, bad: int | None = None) -> str:
    lines = ["SPEED 200", "ACCEL 2000", "ZONE 0.5"]
    for i in range(n):
        a = i * 0.01
        x = 900 if i == bad else 250 + 60 * np.cos(a) + (i % 7) * 0.3
        lines.append(f"MOVL ({x:.3f}, {60 * np.sin(a):.3f}, 50, 0)")
    return "\n".join(lines) + "\n"


def test_notes_beyond_the_kept_are_counted(tmp_path):
    text = line_program(400)
    whole, blocked, streams = both(text, tmp_path, lines=50)
    assert isinstance(blocked, BlockedRun)
    assert_same(whole, blocked, streams)
    notes = whole.trajectory.notes
    few = run_blocked(text, ROBOT, "prog.scr", block_lines=50, notes_kept=100)
    assert len(notes) > 700 and few.notes_total == len(notes)
    assert few.notes == notes[:100]
    assert few.summary()["notes_omitted"] == len(notes) - 100
    assert few.note_counts == whole.summary()["note_counts"]


@pytest.mark.parametrize("fmt", ["npz", "csv", "parquet"])
def test_an_error_in_a_late_block_is_the_whole_runs_and_leaves_no_file(fmt, tmp_path):
    text = line_program(300, bad=280)
    with pytest.raises(ProgramError) as whole:
        run_text(text, ROBOT, "prog.scr", output=tmp_path / f"whole.{fmt}", blocked=False)
    with pytest.raises(ProgramError) as blocked:
        run_text(text, ROBOT, "prog.scr", output=tmp_path / f"out.{fmt}", blocked=True,
                 block_lines=20)
    assert [(d.span.line, d.span.column, d.message) for d in blocked.value.diagnostics] == \
        [(d.span.line, d.span.column, d.message) for d in whole.value.diagnostics]
    assert blocked.value.diagnostics[0].span.line == 284
    assert list(tmp_path.iterdir()) == []


def test_a_plan_error_in_a_late_block_is_not_looked_for_by_a_whole_plan(monkeypatch):
    """Out of reach at line 284 of 300: the message is the whole run's, and no whole plan is
    made to find it (it would hold every move in memory); a text error in any block is
    reported with every other one of the program's text, as a whole compile finds them."""
    text = line_program(300, bad=280)
    with pytest.raises(ProgramError) as whole:
        run_text(text, ROBOT, "prog.scr", blocked=False)
    forbid_whole_plan(monkeypatch)
    with pytest.raises(ProgramError) as blocked:
        run_text(text, ROBOT, "prog.scr", blocked=True, block_lines=20)
    assert str(blocked.value) == str(whole.value)
    lines = text.split("\n")
    lines[30], lines[250] = "MOVL (300, 0, 50 mm/s, 0)", "SPEED fast"
    with pytest.raises(ProgramError) as wrong:
        run_text("\n".join(lines), ROBOT, "prog.scr", blocked=True, block_lines=20)
    assert [d.span.line for d in wrong.value.diagnostics] == [31, 251]


def test_a_timed_feed_change_runs_whole(tmp_path):
    text = "SPEED 50 AT 0.5 s\n" + line_program(40)
    whole, blocked, streams = both(text, tmp_path, lines=5)
    assert isinstance(blocked, RunResult)
    assert_same(whole, blocked, streams)


@pytest.mark.parametrize("later", [False, True])
def test_a_shaped_program_runs_whole(later, tmp_path):
    """Input shaping is made on the whole plan: a program that shapes (from its start, or
    from a later block on, its first blocks' rows made already) is shaped as its short twin
    is, never run unshaped block by block."""
    lines = line_program(40).splitlines()
    lines.insert(30 if later else 0, "SHAPER ei 12, 0.05" if later else "SHAPER zvd 8")
    text = "START (300, 0, 50, 0)\n" + "\n".join(lines) + "\nWAIT 0.1\n"
    whole, blocked, streams = both(text, tmp_path, lines=5)
    assert isinstance(blocked, RunResult) and blocked.summary()["shaped_stretches"] >= 1
    assert_same(whole, blocked, streams)


def test_the_window_does_not_grow_with_the_program():
    short = run_text(line_program(300), ROBOT, "p.scr", blocked=True, block_lines=30)
    long = run_text(line_program(1500), ROBOT, "p.scr", blocked=True, block_lines=30)
    assert long.summary()["segments"] > 2500
    assert long.widest <= short.widest + 20 < 250


def test_a_long_dispensing_program_runs_block_by_block_in_bounded_memory():
    """20 000 lines (13 332 moves, 2.5 million rows, 13 332 output events) through
    ``run_text`` in a fresh process: block by block, the window about a block's pieces (not
    the program's), the peak RSS about 215 MB (the whole pipeline's grows with the
    program: 4.1 GB at 100 000 lines). The peak is the process's own (VmHWM): its
    ``ru_maxrss`` keeps the size of the test worker it was forked from (611 MB seen, once
    the worker had loaded numba)."""
    import subprocess
    import sys

    script = "\n".join([
        "import sys",
        f"sys.path.insert(0, {str(Path(__file__).parent)!r})",
        "from test_blocked import ROBOT, dispensing",
        "from scaractl.bench.cases import peak_rss_mb",
        "from scaractl.pipeline.run import run_text",
        "run = run_text(dispensing(20_000), ROBOT, 'cam.scr')",
        "print(type(run).__name__, run.widest, run.summary()['segments'],",
        "      len(run.summary()['output_events']), int(peak_rss_mb()))"])
    out = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True,
                         check=True).stdout.split()
    kind, widest, segments, events, peak_mb = out[0], *map(int, out[1:])
    assert kind == "BlockedRun" and events == 13_332
    assert widest < segments / 5 and peak_mb < 600, (widest, segments, peak_mb)


def test_a_stream_beyond_the_row_limit_is_refused_as_whole_and_leaves_no_file(tmp_path):
    text = line_program(200)
    with pytest.raises(ProgramError) as whole:
        run_text(text, ROBOT, "prog.scr", output=tmp_path / "whole.npz", blocked=False,
                 max_rows=2000)
    with pytest.raises(TooLong) as blocked:      # (run_text does not run it whole again)
        run_text(text, ROBOT, "prog.scr", output=tmp_path / "out.npz", max_rows=2000,
                 blocked=True, block_lines=20)
    (a,), (b,) = whole.value.diagnostics, blocked.value.diagnostics
    assert (a.message, a.span, a.hint) == (b.message, b.span, b.hint)
    assert "more than the 2e+03 allowed" in b.message
    assert list(tmp_path.iterdir()) == []


def test_the_command_line_reports_a_late_plan_error_without_a_whole_plan(tmp_path, monkeypatch):
    """``check`` and ``run`` of a long program out of reach at line 284: exit 2, the whole
    run's message, no file, and no whole plan made."""
    from typer.testing import CliRunner

    import scaractl.pipeline.blocked
    from scaractl.cli.main import app

    prog = tmp_path / "long.scr"
    prog.write_text(line_program(300, bad=280))
    runner = CliRunner()
    with whole_pipeline(monkeypatch):
        whole = runner.invoke(app, ["check", str(prog)])
    assert whole.exit_code == 2 and ":284:" in whole.output
    monkeypatch.setattr(scaractl.pipeline.blocked, "BLOCK_LINES", 20)
    forbid_whole_plan(monkeypatch)
    for args in (["check", str(prog)], ["run", str(prog), "-o", str(tmp_path / "out.csv")]):
        result = runner.invoke(app, args)
        assert result.exit_code == 2 and result.output == whole.output, result.output
    assert sorted(p.name for p in tmp_path.iterdir()) == ["long.scr"]


def test_the_command_line_runs_long_programs_block_by_block(tmp_path, monkeypatch):
    import json

    import scaractl.pipeline.blocked

    prog = tmp_path / "long.scr"
    prog.write_text(line_program(80))
    run = command_line
    with whole_pipeline(monkeypatch):
        whole = json.loads(run("run", str(prog), "-o", str(tmp_path / "whole.csv"), "--json"))
        check_whole = json.loads(run("check", str(prog), "--json"))
    monkeypatch.setattr(scaractl.pipeline.blocked, "BLOCK_LINES", 7)
    monkeypatch.setattr(scaractl.pipeline.blocked, "NOTES_KEPT", 20)
    blocked = json.loads(run("run", str(prog), "-o", str(tmp_path / "blocked.csv"), "--json"))
    assert (tmp_path / "whole.csv").read_bytes() == (tmp_path / "blocked.csv").read_bytes()
    assert blocked["notes"] == whole["notes"][:20]
    assert blocked["notes_omitted"] == len(whole["notes"]) - 20
    check = json.loads(run("check", str(prog), "--json"))
    assert check["diagnostics"] == check_whole["diagnostics"][:20]
    assert close({k: v for k, v in check.items() if k not in ("diagnostics", "notes_omitted")},
                 {k: v for k, v in check_whole.items() if k != "diagnostics"})
    text = " ".join(run("check", str(prog)).split())
    assert "ok: 80 moves (80 MOVL)" in text and "--json lists the first 20" in text


def test_the_command_line_runs_a_long_dispensing_program_block_by_block(tmp_path, monkeypatch):
    """``run --json`` and ``check --json`` of a program with DOUTs and triggers: the whole
    run's stream (the do<n> columns too), summary and output events."""
    import json

    import scaractl.pipeline.blocked

    prog = tmp_path / "long.scr"
    prog.write_text(dispensing(200))

    def run(*args):
        return json.loads(command_line(*args))

    with whole_pipeline(monkeypatch):
        whole = run("run", str(prog), "-o", str(tmp_path / "whole.csv"), "--json")
        check_whole = run("check", str(prog), "--json")
    for report in (whole, check_whole):
        assert len(report["timing"]["moves"]) == report["moves"]
    monkeypatch.setattr(scaractl.pipeline.blocked, "BLOCK_LINES", 7)
    forbid_whole_plan(monkeypatch)
    blocked = run("run", str(prog), "-o", str(tmp_path / "blocked.csv"), "--json")
    assert (tmp_path / "whole.csv").read_bytes() == (tmp_path / "blocked.csv").read_bytes()
    assert blocked["output_columns"] == ["do1", "do2"] and len(blocked["output_events"]) == 132
    assert blocked.keys() == whole.keys()
    assert all(close(whole[k], blocked[k]) for k in whole)
    check = run("check", str(prog), "--json")
    assert check.keys() == check_whole.keys() and all(close(check_whole[k], check[k])
                                                       for k in check)


@pytest.mark.parametrize("seed", [1, 4])
def test_a_blocked_runs_timing_is_the_whole_runs(seed):
    """Each move's start, duration and limit, each pass and each loop's figures, as the whole
    run gives them (random programs of loops, calls, JUMPs, waits and DOUTs, blocks of 5
    lines)."""
    text = io_moves(seed, 60)
    whole = run_text(text, ROBOT, "prog.scr", blocked=False)
    blocked = run_text(text, ROBOT, "prog.scr", blocked=True, block_lines=5)
    assert isinstance(blocked, BlockedRun)
    timing = blocked.timing().as_json()
    assert timing["loops"] and timing["passes"] and len(timing["moves"]) == blocked.moves
    assert close(timing, whole.timing().as_json())


def test_a_long_programs_timing_keeps_its_first_moves_and_passes_and_every_loop(monkeypatch):
    """Beyond MOVES_KEPT moves and PASSES_KEPT passes the rest are counted, not kept; every
    loop's figures are over all its passes; the table says how many more there are and how
    many of them --json lists."""
    import scaractl.pipeline.blocked
    from scaractl.cli.render import timing_tables

    monkeypatch.setattr(scaractl.pipeline.blocked, "MOVES_KEPT", 30)
    monkeypatch.setattr(scaractl.pipeline.blocked, "PASSES_KEPT", 7)
    monkeypatch.setattr(scaractl.pipeline.blocked, "MOVES_AT_ONCE", 10)  # (many windows)
    monkeypatch.setattr("scaractl.cli.render.TIMING_SHOWN", 5)
    text = loop_program(40)
    whole = run_text(text, ROBOT, "loop.scr", blocked=False).timing().as_json()
    blocked = run_text(text, ROBOT, "loop.scr", blocked=True, block_lines=3).timing().as_json()
    assert close(blocked["moves"], whole["moves"][:30]) and close(blocked["loops"], whole["loops"])
    assert close(blocked["passes"], whole["passes"][:7])
    assert blocked["moves_omitted"] == len(whole["moves"]) - 30
    assert blocked["passes_omitted"] == len(whole["passes"]) - 7 > 0
    lines = [x for x in timing_tables(blocked, "loop.scr") if isinstance(x, str)]
    assert lines == [f"... and {len(whole['moves']) - 5} more moves (--json lists the first 30)",
                     f"... and {len(whole['passes']) - 5} more passes (--json lists the first 7)"]


def command_line(*args) -> str:
    """What ``scaractl *args`` prints (it must succeed)."""
    from typer.testing import CliRunner

    from scaractl.cli.main import app

    result = CliRunner().invoke(app, [*args])
    assert result.exit_code == 0, result.output
    return result.output


def test_a_speed_change_rounded_past_its_short_section_plans(tmp_path):
    """Move 292 955 of the million case: a 3e-5 mm piece between two corners, entered at
    19.076093037 and left at 2e-8 mm/s less; the braking zone came out 1.1e-12 mm longer
    than the piece, which was refused (planning error) until OVERRUN."""
    def point(i):
        a = i * 0.01
        return f"({250 + 60 * np.cos(a) + (i % 7) * 0.3:.3f}, {60 * np.sin(a):.3f}, 50, 0)"

    bad = 292955
    text = "\n".join(["SPEED 200", "ACCEL 2000", "ZONE 0.5", f"START {point(bad - 61)}"]
                     + [f"MOVL {point(i)}" for i in range(bad - 60, bad + 60)]) + "\n"
    whole, blocked, streams = both(text, tmp_path, lines=20)
    assert isinstance(blocked, BlockedRun)
    assert_same(whole, blocked, streams)


def test_a_call_before_its_proc_in_a_later_block_runs_whole(tmp_path):
    """A PROC is known to the whole program before it runs; a block does not know the PROCs
    of later blocks: its error sends the program to the whole pipeline."""
    body = line_program(30).splitlines()
    text = "\n".join(body[:3] + ["CALL nudge"] + body[3:] + [
        "PROC nudge", "  MOVL (300, 5, 50, 0)", "ENDPROC"]) + "\n"
    whole, blocked, streams = both(text, tmp_path, lines=5)
    assert isinstance(blocked, RunResult)
    assert_same(whole, blocked, streams)


def test_a_block_compiled_leaves_the_process_young_garbage_young():
    """Compiling a block pauses the cycle collector but does not move what the process made
    meanwhile into the oldest generation (as a whole compile does): garbage with cycles
    from the blocks before would wait there for a full collection (200 MB more at 100 000
    moves)."""
    import gc
    import weakref

    from scaractl.lang.incremental import Compiled

    class Node:
        pass

    compiled = Compiled.start(default_robot())
    garbage = Node()
    garbage.me = garbage
    ref = weakref.ref(garbage)
    del garbage
    compiled.then("MOVL (300, 0, 50, 0)")
    gc.collect(1)                       # the young generations only
    assert ref() is None


def loop_program(n: int) -> str:
    """A short text whose FOR loop makes ``4 n`` moves (a 0.3 mm square, blended, each
    corner a note): one top-level statement, so one block."""
    return ("SPEED 200\nACCEL 2000\nZONE 0.5\nSTART (300, 0, 50, 0)\n"
            f"FOR i = 1 TO {n}\n  MOVL (300.3, 0, 50, 0)\n  MOVL (300.3, 0.3, 50, 0)\n"
            "  MOVL (300, 0.3, 50, 0)\n  MOVL (300, 0, 50, 0)\nNEXT i\nMOVL (310, 5, 50, 0)\n")


@pytest.mark.parametrize("seed", range(4))
def test_a_blocks_moves_join_the_window_a_few_at_a_time_as_whole(seed, tmp_path, monkeypatch):
    """The whole program as one block (its moves added to the window 2 or 3 at a time, as a
    loop's many moves are): the whole run's stream, summary and notes, I/O too."""
    import scaractl.pipeline.blocked

    monkeypatch.setattr(scaractl.pipeline.blocked, "MOVES_AT_ONCE", 2 + seed % 2)
    text = io_moves(seed, 40) if seed % 2 else moves(seed, 40)
    whole, blocked, streams = both(text, tmp_path, lines=10 ** 6)  # made within reach: no refusal
    assert isinstance(blocked, BlockedRun) and blocked.blocks == 1
    assert_same(whole, blocked, streams)


def test_a_short_program_whose_loop_makes_many_moves_runs_block_by_block(tmp_path,
                                                                        monkeypatch):
    """A FOR loop of 600 moves in 11 lines (one top-level statement: one block): run_text and
    the command line run it in a window of a few steps' pieces, not the loop's, as the whole
    run."""
    import json

    import scaractl.pipeline.blocked

    monkeypatch.setattr(scaractl.pipeline.blocked, "MOVES_AT_ONCE", 40)
    text, prog = loop_program(150), tmp_path / "loop.scr"
    prog.write_text(text)
    whole = run_text(text, ROBOT, str(prog), output=tmp_path / "whole.npz", blocked=False)
    blocked = run_text(text, ROBOT, str(prog), output=tmp_path / "blocked.npz")
    assert isinstance(blocked, BlockedRun) and blocked.moves == 601
    assert blocked.widest < 400 < whole.summary()["segments"]
    with np.load(tmp_path / "whole.npz") as a, np.load(tmp_path / "blocked.npz") as b:
        assert_same(whole, blocked, ({c: a[c] for c in a.files}, {c: b[c] for c in b.files}))
    run = json.loads(command_line("run", str(prog), "-o", str(tmp_path / "cli.npz"), "--json"))
    assert close(run.pop("timing"), whole.timing().as_json()) and run == blocked.summary()
