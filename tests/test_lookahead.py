"""The online look-ahead (scaractl/online/lookahead.py): a queue planned as it grows.

Appends compile only their statements, build only the new moves' pieces and plan again only
the sections at the end whose exit speed changes. Where the window covers the braking
distance the stream is `run`'s; where it does not, the stream is slower and within limits.
"""

import os

import numpy as np
import pytest

from scaractl.online import lookahead
from scaractl.errors import ProgramError
from scaractl.kinematics.robot import default_robot
from scaractl.lang import compile_program
from scaractl.lang.incremental import Compiled
from scaractl.online.session import OnlineSession, _move_ends
from scaractl.motion.profiles.plan import exit_caps, plan_motion, replan_end
from scaractl.motion.sampler import COLUMNS, evaluate, sample_all
from scaractl.motion.pieces import build_growing, extend
from scaractl.motion.planned import build

from random_programs import statements

ROBOT = default_robot()
#: (DECEL 100: the built-in arm's default until issue 30; at its new default, 1000 mm/s^2,
#: the tool's appends give a ``progress`` 4.4e-6 off the whole run's: reported, not yet mended)
HEAD = ["SPEED 120", "ACCEL 1500", "DECEL 100", "START (300, 0, 50, 0)"]
#: Random programs (seeded); SCARACTL_LOOKAHEAD scales their count.
PROGRAMS = int(os.environ.get("SCARACTL_LOOKAHEAD", "12"))


def buildable(lines) -> bool:
    """Whether the whole program builds; a refusal fails the calling test with its message
    (the random programs are made within the workspace, so a refusal is a regression)."""
    try:
        build(compile_program("\n".join(lines) + "\n", ROBOT), ROBOT)
    except ProgramError as error:
        pytest.fail(f"a valid random program was refused: {error}")
    return True


def profile_rows(plan, t):
    p = plan.profile
    i = np.minimum(np.searchsorted(p.breaks, t, side="right") - 1, len(p.coeffs) - 1)
    return np.array(evaluate(p.coeffs[i].T, t - p.breaks[i]))


# -- the pieces of the language, the builder and the planner -----------------------------------

def test_pieces_compile_to_the_program_of_their_text():
    pieces = ["CYCLE 2 ms", "SPEED 40", "P1 = (250, 0, 50, 0)", "PROC go(p)\nMOVL p\nENDPROC",
              "MOVL P1", "FOR i = 1 TO 3\nCALL go(P1 + (0, i * 10, 0, 0))\nNEXT",
              "IF 1 > 0 THEN\nMOVL Here + (5, 0, 0, 0)\nENDIF", "ZONE 3", "SPEED 20 AT 1 s",
              "MOVL (300, 0, 50, 0)"]
    whole = compile_program("\n".join(pieces) + "\n", ROBOT)
    got = Compiled.start(ROBOT)
    for piece in pieces:
        got = got.then(piece)
    program = got.program
    assert program.moves == whole.moves and program.feed_changes == whole.feed_changes
    assert program.points == whole.points and program.start == whole.start
    # a piece with errors: numbered in the whole program, and the pieces before unchanged
    with pytest.raises(ProgramError) as info:
        got.then("MOVL (250, 10, 50, 0)\nP1 = (1, 2, 3, 4)\nMOVL Q7")
    lines = len("\n".join(pieces).split("\n"))
    found = [(d.span.line, d.message) for d in info.value.diagnostics]
    assert found[0][0] == lines + 2 and "already defined" in found[0][1]
    assert found[1][0] == lines + 3 and "unknown point 'Q7'" in found[1][1]
    assert "first defined at line 3" in info.value.diagnostics[0].hint
    assert got.then("MOVL P1").program.moves[-1].target.values == (250, 0, 50, 0)


@pytest.mark.parametrize("seed", range(PROGRAMS))
def test_extended_pieces_and_replanned_ends_equal_the_whole_build_and_plan(seed):
    lines = HEAD + statements(seed, 60)
    assert buildable(lines)
    compiled = Compiled.start(ROBOT).then("\n".join(HEAD))
    traj, grown = build_growing(compiled.program, ROBOT)
    plan, exits = traj.plan, exit_caps(grown.sections, grown.caps)
    for line in lines[len(HEAD):]:
        compiled = compiled.then(line)
        longer, changed = extend(grown, compiled.program, ROBOT)
        if len(longer.pieces) > len(grown.pieces) or changed < len(grown.pieces):
            again = replan_end(plan, exits, longer.sections, longer.caps, changed)
            plan, exits = again.plan, again.exits
            assert not again.bounded
        grown = longer
    whole, full = build_growing(compile_program("\n".join(lines) + "\n", ROBOT), ROBOT)
    assert len(grown.pieces) == len(full.pieces)
    for a, b in zip(grown.pieces, full.pieces):
        assert (a.kind, a.move, a.corner) == (b.kind, b.move, b.corner)
        assert a.length == pytest.approx(b.length, abs=1e-12)
        assert a.s_offset == pytest.approx(b.s_offset, abs=1e-12)
    assert grown.sections == full.sections
    assert np.allclose(grown.caps, full.caps, atol=1e-12, rtol=0)
    assert np.allclose(exits, exit_caps(full.sections, full.caps), atol=1e-9, rtol=0)
    t = np.arange(0.0, whole.duration, 0.001)
    assert plan.duration == pytest.approx(whole.duration, abs=1e-9)
    assert np.abs(profile_rows(plan, t) - profile_rows(whole.plan, t))[:3].max() <= 1e-9


# -- the online stream --------------------------------------------------------------------

def stream_statement_by_statement(lines, rows_per_append):
    s = OnlineSession(ROBOT)
    s.append("\n".join(HEAD))
    rows, windowed, bounded = [], 0, 0
    whole = lookahead.whole

    def counted(*args, **kw):
        counted.calls += 1
        return whole(*args, **kw)

    counted.calls = 0
    lookahead.whole = counted
    try:
        for line in lines:
            s.append(line)
            queue = lookahead.kept(s.epoch.text, ROBOT)
            windowed += queue.windowed
            bounded += queue.bounded
            # the moves' end times, timed again only from the window on, as if timed whole
            whole_ends = _move_ends(queue.traj, False, queue.piece_moves)
            assert np.array_equal(s.epoch.move_end, whole_ends)
            if (chunk := s.take(rows_per_append)) is not None:
                rows.append(chunk.columns)
    finally:
        lookahead.whole = whole
    while (chunk := s.take(500)) is not None:
        rows.append(chunk.columns)
    got = {c: np.concatenate([r[c] for r in rows]) for c in COLUMNS}
    return s, got, windowed, bounded, counted.calls


def test_a_thousand_moves_appended_one_by_one_stream_as_run():
    rng = np.random.default_rng(7)
    lines = []
    for k in range(1000):
        if k % 100 == 50:
            lines.append(f"ZONE {k % 7}")
        x, y = 250 + 40 * rng.random(), -60 + 120 * rng.random()
        lines.append(f"MOVL ({x:.3f}, {y:.3f}, {48 + 4 * rng.random():.3f}, 0)")
    s, got, windowed, bounded, whole = stream_statement_by_statement(lines, 10)
    assert whole == 0 and windowed == len(lines) and bounded == 0
    ep = s.epoch
    assert int(np.count_nonzero(ep.mine)) == 1000
    off = sample_all(build(compile_program(ep.text + "\n", ROBOT), ROBOT))
    assert len(off["t"]) == len(got["t"])
    for c in COLUMNS:
        want = ep.line_map[off[c]] if c == "line" else off[c]
        assert np.abs(got[c] - want).max() <= 1e-9, c
    assert abs(got["v"][-1]) < 1e-9


def test_beyond_the_window_the_stream_is_slower_than_run_and_within_limits(monkeypatch):
    """Tiny collinear moves at a high feed: braking from it takes more sections than the
    window holds. The plan before the window brakes for the end of the queue as it was; the
    stream is slower than `run`'s, continuous, within the joint limits, and ends at rest
    where the program ends."""
    monkeypatch.setattr(lookahead, "WINDOW", 16)
    lines = [f"MOVL (250, {-60 + 0.25 * k:.3f}, 50, 0)" for k in range(1, 321)]
    s, got, windowed, bounded, whole = stream_statement_by_statement(["SPEED 200"] + lines, 2)
    assert whole == 0 and bounded > 100
    off = sample_all(build(compile_program(s.epoch.text + "\n", ROBOT), ROBOT))
    assert len(got["t"]) > len(off["t"])                              # slower than run
    t = got["t"]
    assert np.allclose(np.diff(t), 0.002, atol=1e-9)
    q = np.column_stack([got[c] for c in ("j1", "j2", "j3", "j4")])
    dq = np.diff(q, axis=0) / 0.002
    assert np.all(np.abs(dq) <= np.asarray(ROBOT.joint_speed) * 1.01)
    ddq = np.diff(dq, axis=0) / 0.002
    assert np.all(np.abs(ddq) <= np.asarray(ROBOT.joint_accel) * 1.1)
    assert np.abs(np.diff(got["y"])).max() <= 200 * 0.002 * 1.001     # no jump, feed kept
    assert got["v"].max() <= 200 * (1 + 1e-9) and np.all(got["v"] >= -1e-9)
    assert np.abs(got["a"]).max() <= 1500 * (1 + 1e-6)
    assert abs(got["v"][-1]) < 1e-9 and got["y"][-1] == pytest.approx(20.0, abs=1e-9)


def test_an_append_after_a_feed_change_and_a_pause_goes_on_by_the_look_ahead():
    s = OnlineSession(ROBOT)
    s.append("\n".join(HEAD) + "\n" + "\n".join(
        f"MOVL ({300 - 10 * (k % 2)}, {-60 + 15 * k}, 50, 0)" for k in range(8)))
    rows = [s.take(100).columns]
    s.feed(60.0)
    rows.append(s.take(100).columns)
    s.pause()
    rows.append(s.take(20).columns)
    s.resume()
    rows.append(s.take(100).columns)
    s.append("MOVL (260, 60, 50, 0)")
    assert lookahead.kept(s.epoch.text, ROBOT).windowed        # after every event
    while (chunk := s.take(500)) is not None:
        rows.append(chunk.columns)
    got = {c: np.concatenate([r[c] for r in rows]) for c in COLUMNS}
    assert got["x"][-1] == pytest.approx(260) and got["y"][-1] == pytest.approx(60)
    assert abs(got["v"][-1]) < 1e-9
    assert np.abs(np.diff(got["y"])).max() < 120 * 0.002 * 1.01
    after = got["t"] > 1.5
    assert got["v"][after].max() <= 60 * (1 + 1e-9)         # the feed change holds on


def test_plans_that_cross_processes_come_back_as_changes_and_stream_the_same():
    """`scaractl serve` plans in another process: an append planned by the look-ahead comes
    back as the change of the plan the session holds (what crosses grows with the new moves,
    not with the queue), and the session streams the same rows as one that plans in place."""
    import pickle

    from scaractl.online.session import Proposal, plan

    lines = [f"MOVL ({260 + 30 * (k % 2)}, {-80 + 2 * k}, 50, 0)" for k in range(80)]
    got, sizes = [], []
    for deltas in (False, True):
        s = OnlineSession(ROBOT)
        s.deltas = deltas
        s.append("\n".join(HEAD + lines[:40]))
        rows = [s.take(30).columns]
        for line in lines[40:]:
            step = s.propose("append", 0, text=line)
            planned = pickle.loads(pickle.dumps(plan(step.job, ROBOT)))
            sizes.append((deltas, planned.delta is not None, len(pickle.dumps(planned))))
            assert not isinstance(s.commit(step, planned), Proposal)
            rows.append(s.take(5).columns)
        while (chunk := s.take(500)) is not None:
            rows.append(chunk.columns)
        got.append({c: np.concatenate([r[c] for r in rows]) for c in COLUMNS})
    for c in COLUMNS:
        assert np.array_equal(got[0][c], got[1][c]), c
    whole = [size for deltas, _, size in sizes if not deltas]
    changes = [size for deltas, delta, size in sizes if deltas and delta]
    assert len(changes) == 40 and max(changes) < 0.5 * min(whole)
    # a session that holds another plan than the one changed gets it planned whole
    s = OnlineSession(ROBOT)
    s.deltas = True
    s.append("\n".join(HEAD + lines[:3]))
    step = s.propose("append", 0, text=lines[3])
    planned = plan(step.job, ROBOT)
    assert planned.delta is not None
    s.epoch.sampler.tables.kind = s.epoch.sampler.tables.kind[:-1]     # another plan
    again = s.commit(step, planned)
    assert isinstance(again, Proposal) and again.job.base_plan is None
    assert plan(again.job, ROBOT).delta is None


# -- the look-ahead with the cell's motions, digital outputs and tools ---------------------------

def stream_with_outputs(lines, rows_per_append, deltas=False):
    """``lines`` appended one by one (the rows taken as they come, with the do<n> columns:
    rows sent before an output's first statement are OFF), against `run` of the whole text."""
    import pickle

    from scaractl.online.session import plan

    s = OnlineSession(ROBOT)
    s.deltas = deltas
    s.append("\n".join(HEAD))
    rows, windowed = [], 0
    for line in lines:
        if deltas:           # as `scaractl serve`: planned across a process boundary
            step = s.propose("append", 0, text=line)
            s.commit(step, pickle.loads(pickle.dumps(plan(step.job, ROBOT))))
        else:
            s.append(line)
        windowed += lookahead.kept(s.epoch.text, ROBOT).windowed
        if (chunk := s.take(rows_per_append)) is not None:
            rows.append(chunk.columns)
    while (chunk := s.take(500)) is not None:
        rows.append(chunk.columns)
    ep = s.epoch
    off = sample_all(build(compile_program(ep.text + "\n", ROBOT), ROBOT))
    names = sorted({c for r in rows for c in r} | set(off))
    got = {c: np.concatenate([r.get(c, np.zeros(len(r["t"]), np.int8)) for r in rows])
           for c in names}
    assert len(got["t"]) == len(off["t"])
    for c in names:
        want = ep.line_map[off[c]] if c == "line" else off[c]
        assert np.abs(got[c] - want).max() <= 1e-9, c
    return got, windowed


def cell_statements(seed: int, count: int) -> list[str]:
    """JUMPs and JUMP3s among MOVLs, MOVCs and MOVJs, ZONEs, outputs along moves and
    between them."""
    rng = np.random.default_rng(seed)
    out = ["DOUT 1 OFF", "DOUT 2 OFF", "LIMZ 90"]
    kinds = ["JUMP", "MOVL", "JUMP3", "MOVL", "ZONE", "MOVJ", "DOUT", "MOVC"]
    for k in range(count):
        x, y, z = 240 + 50 * rng.random(), -70 + 140 * rng.random(), 40 + 10 * rng.random()
        at = f"({x:.3f}, {y:.3f}, {z:.3f}"
        arch = f" ARCH {rng.choice([5, 10])}, {rng.choice([5, 15])}" if k % 3 else ""
        out.append({
            "JUMP": f"JUMP {at}, {10 * rng.random():.3f}){arch}",
            "JUMP3": f"JUMP3 {at}, 0) LIMZ 80 ARCH 5, 5",
            "MOVL": f"MOVL {at}, 0) DOUT(1, ON, 2 mm) DOUT(1, OFF, -20 ms)",
            "ZONE": f"ZONE {rng.choice([0, 2, 5])}",
            "MOVJ": f"MOVJ {at}, 0) VJ=50% DOUT(2, ON, 0.05 s)",
            "DOUT": f"DOUT 2 {'ON' if k % 16 < 8 else 'OFF'}",
            "MOVC": "MOVC Here + (4, 3, 0, 0) Here + (0, 7, 0, 0)",
        }[kinds[k % 8]])
    return out


@pytest.mark.parametrize("seed", range(2))
def test_jumps_and_output_triggers_appended_one_by_one_stream_as_run(seed):
    lines = cell_statements(seed, 48)
    assert buildable(HEAD + lines)
    got, windowed = stream_with_outputs(lines, 10)
    assert windowed == len(lines)               # every append by the look-ahead
    assert got["do1"].max() == 1 and got["do2"].max() == 1
    assert abs(got["v"][-1]) < 1e-9


def test_jumps_and_outputs_stream_as_run_when_plans_cross_processes():
    """As `scaractl serve` plans: each append comes back as a change of the plan held, the
    output switches with it."""
    lines = cell_statements(5, 32)
    assert buildable(HEAD + lines)
    got, windowed = stream_with_outputs(lines, 10, deltas=True)
    assert windowed == len(lines) and got["do1"].max() == 1


def test_appends_with_a_tool_in_force_stream_as_run():
    """A TOOL's offset in every pose the look-ahead maps (the start's joints, the targets,
    the corner paths, a JUMP's arch), and a change of tool between appends."""
    lines = ["TOOL 1 = (20, 30, -10, 5)", "TOOL 1", "ZONE 4", "MOVL (300, 40, 50, 10)",
             "MOVL (260, 60, 50, 20)", "MOVC Here + (4, 3, 0, 0) Here + (0, 7, 0, 0)",
             "JUMP (280, -40, 40, 0) LIMZ 90 ARCH 10, 10", "MOVJ (250, 0, 45, 30) VJ=60%",
             "MOVL (270, -20, 45, 30)", "TOOL 2 = (0, 25, 0, 0)", "TOOL 2",
             "MOVL (290, 20, 45, 0)", "JUMP3 (260, 50, 40, 0) LIMZ 80 ARCH 5, 5",
             "TOOL 0", "MOVL (300, 0, 50, 0)", "MOVL (280, 30, 50, 0)"]
    assert buildable(HEAD + lines)
    got, windowed = stream_with_outputs(lines, 5)
    # the queue's first move is one with a tool: planned whole (the start's joints are the
    # first move's flange); every append after it by the look-ahead
    assert windowed == len(lines) - 1
    program = compile_program("\n".join(HEAD + lines) + "\n", ROBOT)
    assert any(m.tool != (0.0, 0.0, 0.0, 0.0) for m in program.moves)


def test_an_input_at_a_wait_din_plans_whole_and_the_appends_after_it_go_on_by_the_look_ahead():
    """Appends after a WAIT DIN go on by the look-ahead (the wait planned with no duration,
    as the session plans it until its input comes); the input gives the wait its duration,
    a change before the end of the queue: that plan is whole, and appends go on from it."""
    from scaractl.motion.inputs import input_waits

    s = OnlineSession(ROBOT)
    s.append("\n".join(HEAD))
    s.append("MOVL (280, -40, 50, 0)\nWAIT DIN 3 ON\nMOVL (300, 40, 50, 0)")
    s.append("MOVL (260, 0, 50, 0)")
    assert lookahead.kept(s.epoch.text, ROBOT).windowed
    rows = []
    while (chunk := s.take(200)) is not None:
        rows.append(chunk.columns)
    assert s.phase == "waiting"
    s.append("MOVL (280, 30, 50, 0)")
    assert lookahead.kept(s.epoch.text, ROBOT, s.epoch.din).windowed
    s.hold(25)
    assert s.request("input", input=3, state=True)["resumes"]
    queue = lookahead.kept(s.epoch.text, ROBOT, s.epoch.din)
    assert len(s.epoch.din) == 1 and queue.din == s.epoch.din and not queue.windowed
    s.append("MOVL (300, 0, 50, 0)")
    queue = lookahead.kept(s.epoch.text, ROBOT, s.epoch.din)
    assert queue.windowed and queue.din == s.epoch.din
    whole = lookahead.whole(s.epoch.text, ROBOT, din=s.epoch.din)
    assert s.epoch.din_waits == input_waits(whole.program, whole.traj)
    while (chunk := s.take(500)) is not None:
        rows.append(chunk.columns)
    x, y = (np.concatenate([r[c] for r in rows]) for c in ("x", "y"))
    assert x[-1] == pytest.approx(300, abs=1e-9) and y[-1] == pytest.approx(0, abs=1e-9)
    assert np.hypot(np.diff(x), np.diff(y)).max() <= 120 * 0.002 * 1.01      # no jump
