"""Digital I/O: DOUT between moves and along them, the do<n> columns, WAIT DIN offline.

Triggers are checked against the exact distance: on the switching row the move's s has
reached it, on the row before it had not, and the plan's s at the event's time is the
distance to rounding (the event is solved on the plan, not searched on rows)."""

import os
from pathlib import Path

import numpy as np
import pyarrow.parquet as pq
import pytest
from typer.testing import CliRunner

from scaractl.cli.main import app
from scaractl.errors import ProgramError
from scaractl.motion.inputs import InputsFileError, load_inputs
from scaractl.kinematics.robot import RobotConfigError, default_robot, load_robot
from scaractl.lang import compile_program, load_program
from scaractl.pipeline.run import run_program
from scaractl.motion.sampler import Sampler, sample_all
from scaractl.motion.kinds import TIMED
from scaractl.motion.planned import build

ROOT = Path(__file__).resolve().parents[1]
SWEEP = int(os.environ.get("SCARACTL_IO_SWEEP", "12"))


def stream(text, robot=None, **kw):
    program = compile_program(text, robot)
    traj = build(program, robot, **kw)
    sampler = Sampler(traj)
    return traj, sampler, sample_all(traj)


def switches(col):
    """Rows where a 0/1 column changes, and the state it changes to."""
    rows = np.flatnonzero(np.diff(col)) + 1
    return rows, col[rows]


def s_at(sampler, t):
    """The stream's s at a time between rows (the sampler's own formula, one row)."""
    return float(sampler.rows(np.array([t])).columns["s"][0])


# -- triggers along moves --------------------------------------------------------------------

MOVES = {
    "MOVL": "MOVL (330, 60, 40, 10) V={v}",
    "MOVC": "MOVC (320, 0, 50, 0) (250, 90, 50, 0) V={v}",
    "SPLINE": "SPLINE (290, -20, 50, 0) (310, 40, 60, 0) (260, 100, 50, 0) V={v}",
    "MOVJ": "MOVJ (250, 100, 60, 20) VJ={vj}",
}


@pytest.mark.parametrize("kind", list(MOVES))
def test_distance_triggers_switch_at_the_first_row_past_the_exact_distance(kind):
    rng = np.random.default_rng(15 + len(kind))
    for _ in range(max(1, SWEEP // 4)):
        v, vj, cycle = rng.uniform(20, 150), rng.uniform(20, 100), rng.choice([1e-3, 2e-3, 4e-3])
        move = MOVES[kind].format(v=f"{v:.3f}", vj=f"{vj:.2f}")
        base = compile_program(f"START (280, -120, 50, 0)\n{move}\n")
        length = sample_all(build(base, cycle=cycle))["s"][-1]
        d_on = round(rng.uniform(0.01, 0.5) * length, 6)
        d_off = round(-rng.uniform(0.01, 0.45) * length, 6)
        text = (f"START (280, -120, 50, 0)\n{move} DOUT(1, ON, {d_on:.6f} mm) "
                f"DOUT(1, OFF, {d_off:.6f} mm)\n")
        traj, sampler, c = stream(text, cycle=cycle)
        rows, states = switches(c["do1"])
        assert list(states) == [1, 0]
        on, off = sampler.outputs.events
        for row, event, target in ((rows[0], on, d_on), (rows[1], off, length + d_off)):
            assert c["s"][row] >= target - 1e-9 > c["s"][row - 1]
            assert c["t"][row - 1] < event.time <= c["t"][row]
            assert row == int(np.ceil(event.time / cycle - 1e-9))
            # exact on the plan: the s of the event's time is the distance
            assert abs(s_at(sampler, event.time) - target) < 1e-7
        assert c["do1"][0] == 0 and c["do1"][-1] == 0


def test_time_triggers_count_from_the_start_and_back_from_the_end():
    traj, sampler, c = stream("START (280, -120, 50, 0)\nMOVL (330, 60, 40, 10) V=80 "
                              "DOUT(2, ON, 0.25 s) DOUT(2, OFF, -300 ms)\nWAIT 0.1 s\n", cycle=0.002)
    start, end = traj.plan.section_times()[0]
    on, off = sampler.outputs.events
    assert on.time == pytest.approx(start + 0.25, abs=1e-12)
    assert off.time == pytest.approx(end - 0.3, abs=1e-12)
    rows, states = switches(c["do2"])
    assert list(states) == [1, 0]
    assert np.allclose(c["t"][rows], np.ceil(np.array([on.time, off.time]) / 0.002 - 1e-9) * 0.002)


def test_several_outputs_get_one_column_each_in_order_after_the_contract_columns():
    _, _, c = stream("START (280, -120, 50, 0)\nDOUT 7 ON\nMOVL (330, 60, 40, 10) V=80 "
                     "DOUT(3, ON, 5 mm) DOUT(12, ON, 0.1 s)\nDOUT 7 OFF\n")
    names = list(c)
    assert names[-3:] == ["do3", "do7", "do12"] and names[:16][0] == "t"
    for name in ("do3", "do7", "do12"):
        assert c[name].dtype == np.int8 and set(np.unique(c[name])) <= {0, 1}
    assert c["do7"][0] == 1 and c["do7"][-1] == 0 and c["do3"][-1] == 1


# -- DOUT between moves ------------------------------------------------------------------------

def test_dout_between_exact_stops_switches_where_the_move_ends_at_rest():
    text = ("START (280, -120, 50, 0)\nMOVL (330, 60, 40, 10) V=80\nDOUT 1 ON\n"
            "MOVL (250, 60, 40, 10) V=80\nDOUT 1 OFF\n")
    traj, sampler, c = stream(text)
    times = traj.plan.section_times()
    on, off = sampler.outputs.events
    assert on.time == times[0, 1] and on.where == "between moves"
    assert off.time == pytest.approx(traj.duration) and off.line == 5
    assert float(traj.plan.profile(np.array([on.time]), 1)[0]) == pytest.approx(0.0, abs=1e-9)
    row = switches(c["do1"])[0][0]
    assert c["t"][row - 1] < on.time <= c["t"][row] and c["segment"][row] == 1


def test_dout_between_blended_moves_switches_at_the_corner_paths_midpoint_without_a_stop():
    text = ("START (250, -100, 50, 0)\nMOVL (320, -100, 50, 0) V=60 ZONE=8\nDOUT 4 ON\n"
            "MOVL (320, 0, 50, 0) V=60\n")
    traj, sampler, c = stream(text, cycle=0.001)
    (event,) = sampler.outputs.events
    assert event.where == "corner midpoint"
    corner = next(k for k, p in enumerate(traj.pieces) if p.corner)
    lo, hi = traj.plan.section_times()[corner]
    assert lo < event.time < hi
    half = traj.pieces[corner].length / 2
    assert abs(float(traj.plan.profile(np.array([event.time]))[0]) - half) < 1e-9
    row = switches(c["do4"])[0][0]
    assert c["t"][row - 1] < event.time <= c["t"][row]
    assert c["v"][row - 1:row + 1].min() > 10.0           # the corner is passed, not stopped in
    # the corner path's midpoint lies on the bisector of the corner at (320, -100)
    assert abs((c["x"][row] - 320) + (c["y"][row] + 100)) < 0.5


def test_a_distance_inside_the_corner_before_the_move_switches_where_its_rows_begin():
    text = ("START (250, -100, 50, 0)\nMOVL (320, -100, 50, 0) V=60 ZONE=8\n"
            "MOVL (320, 0, 50, 0) V=60 DOUT(1, ON, 3 mm) DOUT(2, ON, 20 mm)\n")
    traj, sampler, c = stream(text, cycle=0.001)
    first_row = np.flatnonzero(c["segment"] == 1)[0]
    assert c["s"][first_row] >= 8.0 - 1e-6            # the move's rows begin after its corner
    assert switches(c["do1"])[0][0] == first_row
    row = switches(c["do2"])[0][0]
    assert c["s"][row] >= 20.0 > c["s"][row - 1] and c["segment"][row] == 1


def test_dout_after_a_wait_and_before_the_first_move():
    traj, sampler, c = stream("DOUT 1 ON\nWAIT 0.5 s\nDOUT 1 OFF\nMOVL (300, 0, 60, 0) V=50\n",
                              cycle=0.002)
    on, off = sampler.outputs.events
    assert on.time == 0.0 and off.time == pytest.approx(0.5)
    assert c["do1"][0] == 1 and switches(c["do1"])[0][0] == 250


# -- exports -----------------------------------------------------------------------------------

def test_exports_carry_the_output_columns_and_their_units(tmp_path):
    program = ROOT / "programs/dispense_nozzle.scr"
    runner = CliRunner()
    for ext in ("csv", "parquet", "npz"):
        out = tmp_path / f"o.{ext}"
        result = runner.invoke(app, ["run", str(program), "-o", str(out)])
        assert result.exit_code == 0, result.output
        if ext == "csv":
            header = out.read_text().split("\n", 1)[0].split(",")
            assert header[-2:] == ["do1", "do2"] and header[15] == "progress"
        elif ext == "parquet":
            table = pq.read_table(out)
            assert table.schema.field("do1").metadata[b"unit"] == b""
            assert str(table.schema.field("do1").type) == "int8"
            assert b"do2=" in table.schema.metadata[b"units"]
            assert set(table.column("do1").to_pylist()) == {0, 1}
        else:
            data = np.load(out)
            assert "do1=" in list(data["units"]) and data["do1"].max() == 1


# -- the dispensing program --------------------------------------------------------------------

def test_dispense_program_opens_ahead_of_the_bead_and_shuts_before_its_end():
    program = load_program(ROOT / "programs/dispense_nozzle.scr")
    traj = build(program)
    sampler = Sampler(traj)
    c = sample_all(traj)
    rows, states = switches(c["do1"])
    assert list(states) == [1, 0, 1, 0]
    kinds = np.array([m.kind for m in program.moves])
    for on, off in zip(rows[0::2], rows[1::2]):
        # open while still coming down to the bead (z above it), 60 ms ahead of its start
        assert c["z"][on] > 30.0 + 1e-6 and kinds[c["segment"][on]] == "MOVL"
        bead = (c["z"] < 30 + 1e-9) & (np.arange(len(c["t"])) > on)
        first = np.flatnonzero(bead)[0]
        assert 0.05 <= c["t"][first] - c["t"][on] <= 0.062
        # shut 4 mm before the end of the closing edge (60 mm... its s at 36 mm of 40)
        assert c["s"][off] >= 36.0 > c["s"][off - 1]
        assert abs(c["z"][off] - 30.0) < 1e-9
        # once under way, the nozzle never stops on the bead (the corners are blended)
        going = first + int(np.argmax(c["v"][first:] > 20.0))
        assert c["v"][going:off].min() > 5.0 and off - going > 1000
    assert c["do2"][-1] == 0 and c["do2"].max() == 1
    assert [e.output for e in sampler.outputs.events].count(2) == 3


# -- WAIT DIN offline --------------------------------------------------------------------------

WAITING = """START (280, -120, 50, 0)
MOVL (330, 60, 40, 10) V=80
WAIT DIN 3 ON TIMEOUT 2 s
MOVL (280, -120, 50, 0) V=80
WAIT DIN 5 OFF
MOVL (300, 0, 50, 0) V=80
"""


def inputs_file(tmp_path, text):
    path = tmp_path / "inputs.toml"
    path.write_text(text)
    return load_inputs(path, default_robot())


def test_wait_din_without_inputs_takes_the_input_at_once_and_says_so():
    program = compile_program(WAITING)
    result = run_program(program, default_robot())
    plain = build(compile_program(WAITING.replace("WAIT DIN 3 ON TIMEOUT 2 s", "WAIT 0 s")
                                  .replace("WAIT DIN 5 OFF", "WAIT 0 s")))
    assert result.duration == pytest.approx(plain.duration, abs=1e-12)
    notes = [n for n in result.trajectory.notes if n.code == "input-at-once"]
    assert [n.span.line for n in notes] == [3, 5]
    assert "no --inputs given" in notes[0].message and "taken as ON at once" in notes[0].message


def test_wait_din_waits_at_rest_until_the_input_rises_in_program_time(tmp_path):
    inputs = inputs_file(tmp_path, "[din.3]\non = [3.5]\n[din.5]\ninitial = \"on\"\ndelay = 0.3\n")
    program = compile_program(WAITING)
    traj = run_program(program, default_robot(), inputs=inputs).trajectory
    times = traj.plan.section_times()
    moves = [p.move for p in traj.pieces]
    first_end = times[moves.index(0), 1]
    assert 1.5 < first_end < 3.5        # (2.499 s): the wait begins within its TIMEOUT of 3.5 s
    # the second move starts when input 3 rises, the third 0.3 s after its wait began
    assert times[moves.index(2), 0] == pytest.approx(3.5, abs=1e-9)
    assert times[moves.index(4), 0] - times[moves.index(2), 1] == pytest.approx(0.3, abs=1e-9)
    c = sample_all(traj)
    during = (c["t"] > first_end) & (c["t"] < 3.5)
    assert during.sum() > 100
    assert np.ptp(c["x"][during]) == 0.0 and not np.any(c["v"][during])
    waited = [n.message for n in traj.notes if n.code == "input-waited"]
    assert len(waited) == 2 and "waits 0.3 s for input 5" in waited[1]


def test_wait_din_already_on_does_not_wait(tmp_path):
    inputs = inputs_file(tmp_path, "[din.3]\ninitial = \"on\"\n[din.5]\noff = [0.0]\n")
    traj = run_program(compile_program(WAITING), default_robot(), inputs=inputs).trajectory
    plain = build(compile_program(WAITING.replace("WAIT DIN 3 ON TIMEOUT 2 s", "WAIT 0 s")
                                  .replace("WAIT DIN 5 OFF", "WAIT 0 s")))
    assert traj.duration == pytest.approx(plain.duration, abs=1e-12)


def test_wait_din_timeout_stops_the_offline_run_with_an_error_at_the_wait(tmp_path):
    inputs = inputs_file(tmp_path, "[din.3]\non = [9.0]\n")
    with pytest.raises(ProgramError) as caught:
        run_program(compile_program(WAITING), default_robot(), inputs=inputs)
    (d,) = caught.value.diagnostics
    assert (d.span.line, d.span.column) == (3, 1)
    assert "WAIT DIN 3 ON TIMEOUT 2 s times out" in d.message and "inputs.toml" in d.message


def test_wait_din_whose_input_never_comes_is_an_error(tmp_path):
    inputs = inputs_file(tmp_path, "[din.3]\non = [1.0]\n[din.5]\ninitial = \"on\"\n")
    with pytest.raises(ProgramError) as caught:
        run_program(compile_program(WAITING), default_robot(), inputs=inputs)
    (d,) = caught.value.diagnostics
    assert d.span.line == 5 and "never ends" in d.message and "never becomes OFF" in d.message


@pytest.mark.parametrize("text, words", [
    ("[din.99]\non = [1]\n", "must be in 1..16"),
    ("[din.3]\nrise = [1]\n", "unknown key 'rise'"),
    ("[din.3]\non = [-1]\n", "must be a time in [0"),
    ("[din.3]\non = [\"soon\"]\n", "must be a time"),
    ("[din.3]\ndelay = 1\non = [2]\n", "either delay or on/off"),
    ("[din.3]\ninitial = \"high\"\n", "initial = 'high'"),
    ("[dout.3]\n", "unknown table [dout]"),
    ("[din.3]\non = [1, 1]\noff = [1]\n", "changes twice at 1 s"),
    ("din = 3\n", "din must be tables"),
])
def test_inputs_file_errors_name_the_key(tmp_path, text, words):
    with pytest.raises(InputsFileError, match=None) as caught:
        inputs_file(tmp_path, text)
    assert words in str(caught.value) and "inputs.toml" in str(caught.value)


def test_cli_inputs_option_and_check_lists_the_events(tmp_path):
    program = tmp_path / "p.scr"
    program.write_text(WAITING.replace("V=80\nWAIT DIN 3", "V=80 DOUT(1, ON, 10 mm)\nWAIT DIN 3"))
    inputs = tmp_path / "in.toml"
    inputs.write_text("[din.3]\non = [3.5]\n")   # within the TIMEOUT of the wait (at 2.499 s)
    runner = CliRunner()
    result = runner.invoke(app, ["check", str(program), "--inputs", str(inputs)])
    assert result.exit_code == 0, result.output
    assert "digital outputs" in result.output and "DOUT(1, ON, 10 mm)" in result.output
    result = runner.invoke(app, ["check", str(program), "--json", "--inputs", str(inputs)])
    import json
    report = json.loads(result.stdout)
    (event,) = report["output_events"]
    assert event["output"] == 1 and event["state"] == "on" and event["distance_mm"] == 10.0
    assert any(d["code"] == "input-waited" for d in report["diagnostics"])
    result = runner.invoke(app, ["run", str(program), "--json"])
    summary = json.loads(result.stdout)
    assert summary["output_columns"] == ["do1"] and len(summary["output_events"]) == 1
    inputs.write_text("[din.3]\non = [40]\n")
    result = runner.invoke(app, ["run", str(program), "--inputs", str(inputs)])
    assert result.exit_code != 0 and "times out" in result.output
    assert "Traceback" not in result.output


# -- the robot file's [io] -----------------------------------------------------------------

def robot_with(tmp_path, io: str):
    text = (ROOT / "scaractl/robots/paper_scara.toml").read_text()
    path = tmp_path / "r.toml"
    path.write_text(text + "\n" + io)
    return path


def test_robot_io_counts_bound_the_signal_numbers(tmp_path):
    robot = load_robot(robot_with(tmp_path, "[io]\noutputs = 4\ninputs = 2\n"))
    assert (robot.outputs, robot.inputs) == (4, 2)
    assert (default_robot().outputs, default_robot().inputs) == (16, 16)
    compile_program("DOUT 4 ON\nWAIT DIN 2 ON\n", robot)
    with pytest.raises(ProgramError) as caught:
        compile_program("DOUT 5 ON\nWAIT DIN 3 ON\nMOVL (300, 0, 50, 0) DOUT(9, ON, 1 mm)\n",
                        robot)
    messages = [(d.span.line, d.span.column, d.message) for d in caught.value.diagnostics]
    assert messages[0][:2] == (1, 6) and "Output 5 is out of range" in messages[0][2]
    assert messages[1][:2] == (2, 10) and "Input 3 is out of range" in messages[1][2]
    assert messages[2][:2] == (3, 27) and "outputs 1..4" in messages[2][2]


@pytest.mark.parametrize("io, words", [
    ("[io]\noutputs = -1\n", "[io] outputs = -1 must be a whole number"),
    ("[io]\ninputs = 2.5\n", "[io] inputs = 2.5"),
    ("[io]\noutput = 3\n", "unknown key [io] output; did you mean outputs?"),
])
def test_robot_io_keys_are_checked(tmp_path, io, words):
    with pytest.raises(RobotConfigError) as caught:
        load_robot(robot_with(tmp_path, io))
    assert words in str(caught.value)


# -- wrong uses, each at its line and column ---------------------------------------------------

LINE = "MOVL (330, 60, 40, 10) V=80"
WRONG = [
    ("DOUT 17 ON", 1, 6, "Output 17 is out of range: the robot has outputs 1..16"),
    ("DOUT 0 OFF", 1, 6, "Output 0 is out of range"),
    ("DOUT 1.5 ON", 1, 6, "Output number must be a whole number, got 1.5"),
    ("DOUT 2 mm ON", 1, 6, "Output number is a bare count, got unit 'mm'"),
    ("DOUT 1 OF", 1, 8, "DOUT's state must be ON or OFF, got 'OF'"),
    ("DOUT 1", 1, 7, "DOUT needs an output number and ON or OFF"),
    (f"{LINE} DOUT(20, ON, 5 mm)", 1, 34, "Output 20 is out of range"),
    (f"{LINE} DOUT(1, HIGH, 5 mm)", 1, 37, "DOUT's state must be ON or OFF"),
    (f"{LINE} DOUT(1, ON, 5)", 1, 41, "DOUT's offset 5 needs a unit: mm (a distance along "
     "the move) or s"),
    (f"{LINE} DOUT(1, ON, 5 deg)", 1, 41, "DOUT's offset is a distance (mm) or a time"),
    ("WAIT DIN 17 ON", 1, 10, "Input 17 is out of range: the robot has inputs 1..16"),
    ("WAIT DIN 2 UP", 1, 12, "DIN's state must be ON or OFF, got 'UP'"),
    ("WAIT DIN 2 ON TIMEOUT 3 mm", 1, 23, "TIMEOUT is a time: unit 'mm' does not fit"),
    ("WAIT DIN 2 ON TIMEOUT 0", 1, 23, "TIMEOUT must be > 0 s, got 0"),
    ("WAIT DIN 2 ON TIMEOUT -1 s", 1, 23, "TIMEOUT must be > 0 s"),
    # syntax
    ("DOUT ON", 1, 8, "DOUT needs an output number and ON or OFF"),
    ("DOUT 1 ON 2", 1, 11, "unexpected '2' after DOUT's state"),
    (f"{LINE} DOUT 1 ON", 1, 34, "a DOUT on a motion is written with parentheses"),
    (f"{LINE} DOUT(1, ON)", 1, 39, "missing the trigger's offset"),
    (f"{LINE} DOUT(1 ON, 5 mm)", 1, 36, "missing ',' before ON"),
    (f"{LINE} DOUT(1, ON, 5 mm", 1, 45, "missing ')' to close DOUT(...)"),
    ("WAIT DIN", 1, 9, "WAIT DIN needs an input number and ON or OFF"),
    ("WAIT DIN 1 ON TIMEOUT", 1, 22, "missing value after TIMEOUT"),
    ("WAIT DIN 1 ON 5 s", 1, 15, "unexpected '5 s' after WAIT DIN's state"),
    ("WAIT 1 s TIMEOUT 2", 1, 10, "TIMEOUT applies to WAIT DIN only"),
    ("DIN = 3", 1, 1, "'DIN' is a keyword of the language"),
]


@pytest.mark.parametrize("text, line, column, words", WRONG)
def test_wrong_io_statement_is_reported_at_its_place(text, line, column, words):
    with pytest.raises(ProgramError) as caught:
        compile_program(text, path="bad.scr")
    d = caught.value.diagnostics[0]
    assert (d.span.line, d.span.column) == (line, column), d.message
    assert words in d.message, d.message
    assert "Traceback" not in caught.value.render()


@pytest.mark.parametrize("trigger, column, words", [
    ("DOUT(1, ON, 300 mm)", 29, "DOUT's distance 300 mm is beyond the MOVL's length (187.083 mm)"),
    ("DOUT(1, ON, -300 mm)", 29, "DOUT's distance -300 mm is beyond the MOVL's length"),
    ("DOUT(1, ON, 90 s)", 29, "DOUT's time 90 s is beyond the MOVL's duration"),
])
def test_trigger_beyond_its_move_is_an_error_at_the_trigger(trigger, column, words):
    text = f"START (280, -120, 50, 0)\n{LINE} {trigger}\n"
    with pytest.raises(ProgramError) as caught:
        run_program(compile_program(text, path="bad.scr"), default_robot())
    (d,) = caught.value.diagnostics
    assert (d.span.line, d.span.column) == (2, column) and words in d.message, d.message
    assert "bad.scr:2:29" in caught.value.render()


@pytest.mark.parametrize("zone", [0, 5, 100])
def test_negative_distances_on_movj_count_back_from_its_programmed_length(zone):
    """A MOVJ's length is the TCP's arc length of the joint motion it runs: at ZONE 0 its
    joint line alone; blended in time with the MOVJs beside it (ZONE 5, 100: from where the
    MOVJ before hands over to where it hands over to the next) that motion's, so a trigger
    at -3 mm fires 3 mm of TCP travel before the move's last row."""
    alone = sample_all(build(compile_program("START (300, 50, 80, 0)\nMOVJ (310, 60, 80, 0)\n")))
    text = (f"START (300, -150, 50, 0)\nMOVJ (300, 50, 80, 0) ZONE={zone}\n"
            f"MOVJ (310, 60, 80, 0) ZONE={zone} DOUT(1, ON, -3 mm)\nMOVJ (250, 150, 50, 10)\n")
    traj, sampler, c = stream(text)
    (event,) = sampler.outputs.events
    mine = np.flatnonzero(c["segment"] == 1)
    step = np.abs(np.diff(c["s"][mine])).max()         # the TCP's travel in a cycle [mm]
    end = c["s"][mine[-1]]                              # the move's arc length at its last row
    assert end - 1e-9 <= event.distance + 3.0 <= end + step + 1e-9
    if zone == 0:                                       # exact stops: the joint line alone
        assert abs(event.distance + 3.0 - alone["s"][-1]) < 1e-6
    row = switches(c["do1"])[0][0]
    assert c["segment"][row] == 1 and c["s"][row] >= event.distance > c["s"][row - 1]
    assert (zone > 0) == all(p.kind == TIMED for p in traj.pieces if p.move == 1)


def test_a_trigger_on_a_move_that_goes_nowhere_is_an_error_at_the_trigger():
    text = "START (280, -120, 50, 0)\nMOVL (280, -120, 50, 0) DOUT(1, ON, 0 mm)\n"
    with pytest.raises(ProgramError) as caught:
        run_program(compile_program(text, path="bad.scr"), default_robot())
    (d,) = caught.value.diagnostics
    assert (d.span.line, d.span.column) == (2, 25) and "MOVL has no path" in d.message
