"""s, v, a, jerk keep their units on every row: the TCP's arc length along the active move
[mm] and its derivatives, joint moves included (measured against the sampled x, y, z);
``progress`` is the share of the move done; the files' metadata say the same."""

from pathlib import Path

import numpy as np
import pyarrow.parquet as pq
import pytest
from typer.testing import CliRunner

from scaractl.cli.main import app
from scaractl.lang import compile_program, load_program
from scaractl.motion.sampler import COLUMNS, TCP_TIMED_STEP, UNITS, sample_all
from scaractl.motion.planned import build

ROOT = Path(__file__).resolve().parents[1]
#: MOVJ with corner paths between them (ZONE), a WAIT and a line.
JOINT_PROGRAM = """START (300, -150, 50, 0)
ZONE 100
MOVJ (320, 0, 80, 0)
MOVJ (250, 150, 50, 10)
MOVJ J(60, 90, 100, 30)
WAIT 0.2 s
MOVL (250, 100, 50, 0)
MOVJ (300, -150, 50, 0) ZONE=0
"""
CYCLE = 0.0005


@pytest.fixture(scope="module", params=["quintic", "trapezoid"])
def stream(request):
    program = compile_program(JOINT_PROGRAM)
    cols = sample_all(build(program, profile=request.param, cycle=CYCLE))
    kinds = np.array([m.kind for m in program.moves])[cols["segment"]]
    return request.param, cols, kinds


def interior(mask, seg):
    """Rows whose neighbours on both sides are of the same move and in ``mask``."""
    m = mask[1:-1] & mask[2:] & mask[:-2] & (seg[2:] == seg[:-2])
    return np.concatenate([[False], m, [False]])


def test_joint_rows_carry_the_tcp_arc_length(stream):
    profile, c, kinds = stream
    xyz = np.column_stack([c["x"], c["y"], c["z"]])
    seg = c["segment"]
    same = (seg[1:] == seg[:-1]) & (kinds[1:] == "MOVJ")
    chord = np.linalg.norm(np.diff(xyz, axis=0), axis=1)
    assert same.sum() > 1000
    # arc minus chord over a step of at most 0.75 mm on these curves: well below 1e-6 mm. The
    # MOVJs blended in time (ZONE 100) take their arc length from a table of the TCP's speed
    # every 0.5 ms (cubic Hermite): exact to 1e-6 mm where the joints' acceleration is
    # continuous; across a trapezoid's acceleration steps 0.38 um (measured)
    bound = 1e-6 if profile == "quintic" else 5e-4
    assert np.abs(np.diff(c["s"])[same] - chord[same]).max() < bound
    assert np.all(np.diff(c["s"])[same] >= 0.0)
    # counted from the move's start: the first move and the one after the line start at 0;
    # those blended in time from where the one before hands over (within a cycle's travel)
    starts = np.flatnonzero(np.diff(seg, prepend=-1))
    first = c["s"][starts][kinds[starts] == "MOVJ"]
    travel = np.abs(c["v"]).max() * CYCLE
    assert first[0] == 0.0 and abs(first[-1]) <= travel and np.all(first[1:3] <= travel)


def test_joint_rows_carry_the_tcp_speed_and_acceleration(stream):
    profile, c, kinds = stream
    t, seg = c["t"], c["segment"]
    xyz = np.column_stack([c["x"], c["y"], c["z"]])
    rows = interior(kinds == "MOVJ", seg)
    speed = np.linalg.norm(xyz[2:] - xyz[:-2], axis=1) / (t[2:] - t[:-2])
    v = c["v"][1:-1]
    err = np.abs(speed - v)[rows[1:-1]]
    vmax = np.abs(c["v"][kinds == "MOVJ"]).max()
    assert vmax > 100
    # central differences are exact to O(Ts^2 v'''); the trapezoid's steps in a add O(Ts a')
    assert err.max() < (1e-5 if profile == "quintic" else 2e-3) * vmax
    if profile == "quintic":
        accel = (c["v"][2:] - c["v"][:-2]) / (t[2:] - t[:-2])
        amax = np.abs(c["a"][kinds == "MOVJ"]).max()
        assert np.abs(accel - c["a"][1:-1])[rows[1:-1]].max() < 2e-3 * amax


def test_joint_rows_jerk_integrates_to_their_acceleration():
    """The trapezoid rule over each step, except the steps holding a break of the plan
    (where the TCP's jerk jumps: a corner path's end) or of a joint's profile in a motion
    blended in time (ruckig's phases: the joints' jerk jumps there)."""
    program = compile_program(JOINT_PROGRAM)
    traj = build(program, profile="quintic", cycle=CYCLE)
    c = sample_all(traj)
    kinds = np.array([m.kind for m in program.moves])[c["segment"]]
    t, a, j = c["t"], c["a"], c["jerk"]
    prof = traj.plan.profile
    holds_break = np.searchsorted(prof.breaks, t[:-1], side="right") != np.searchsorted(
        prof.breaks, t[1:])
    # a timed motion's TCP speed is a cubic Hermite table every TCP_TIMED_STEP: a jerk jump
    # there shows in the table's intervals beside it too
    phases = []
    for k, piece in enumerate(traj.pieces):
        if piece.timed is not None:          # its time in the stream: from its section's start
            begin = prof.breaks[np.flatnonzero(prof.section == k)[0]] - piece.window[0]
            phases += [begin + st.start + st.breaks for st in piece.timed.strokes]
    phases = np.sort(np.concatenate(phases))
    near = np.searchsorted(phases, t[:-1] - 2 * TCP_TIMED_STEP, side="right") != np.searchsorted(
        phases, t[1:] + 2 * TCP_TIMED_STEP)
    holds_break |= near
    steps = (kinds[1:] == "MOVJ") & (kinds[:-1] == "MOVJ") & ~holds_break
    assert steps.sum() > 2500                   # of the joint moves' 2900 steps (time blends)
    change = np.diff(a)[steps]
    rule = ((j[1:] + j[:-1]) / 2 * np.diff(t))[steps]
    assert np.abs(change - rule).max() < 1e-5 * np.abs(a).max()


def test_waits_stand_still_and_progress_runs_from_0_to_1(stream):
    _, c, kinds = stream
    wait = kinds == "WAIT"
    assert wait.any() and not np.any(c["s"][wait])
    assert not np.any(c["v"][wait]) and not np.any(c["a"][wait]) and not np.any(c["jerk"][wait])
    p, seg = c["progress"], c["segment"]
    assert p.min() >= 0.0 and p.max() <= 1.0 + 1e-12
    for move in np.unique(seg[kinds != "WAIT"]):
        rows = p[seg == move]
        assert np.all(np.diff(rows) >= -1e-12)
    assert abs(p[-1] - 1.0) < 1e-9


def test_cartesian_rows_are_unchanged_path_quantities():
    """The line of paper_table2 (one MOVL of 300 mm): s ends at 300 mm, progress at 1."""
    c = sample_all(build(load_program(ROOT / "programs/paper_table2.scr"), cycle=0.004))
    assert abs(c["s"][-1] - 300.0) < 1e-9 and abs(c["progress"][-1] - 1.0) < 1e-12
    assert np.allclose(c["progress"], c["s"] / 300.0, atol=1e-12)


def test_parquet_and_npz_say_the_units(tmp_path):
    program = str(ROOT / "programs/pick_and_place.scr")
    for ext in ("parquet", "npz"):
        out = tmp_path / f"o.{ext}"
        assert CliRunner().invoke(app, ["run", program, "-o", str(out)]).exit_code == 0
        if ext == "parquet":
            schema = pq.read_schema(out)
            units = {f.name: f.metadata[b"unit"].decode() for f in schema}
            listed = dict(p.split("=") for p in schema.metadata[b"units"].decode().split(","))
            assert units == listed == UNITS
        else:
            with np.load(out) as z:
                listed = dict(str(p).split("=") for p in z["units"])
                assert listed == UNITS and set(z.files) == {*COLUMNS, "units"}
    assert UNITS["s"] == "mm" and UNITS["v"] == "mm/s" and UNITS["a"] == "mm/s^2"
    assert UNITS["jerk"] == "mm/s^3" and UNITS["progress"] == "1"
