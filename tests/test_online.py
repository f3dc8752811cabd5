"""The online interpolator without the network: abort, pause, appends, errors."""

import numpy as np
import pytest

from scaractl.errors import ProgramError
from scaractl.kinematics.robot import default_robot
from scaractl.online.session import OnlineError, OnlineSession
from scaractl.motion.sampler import COLUMNS

LINE = "SPEED 40\nACCEL 100\nJERK 800\nSTART (250, -150, 50, 0)\nMOVL (250, 150, 50, 0)"


def drain(session, rows=None):
    rows = [] if rows is None else rows
    while (chunk := session.take(50)) is not None:
        rows.append(chunk.columns)
    return rows


def moving(rows_first):
    """A session on LINE that has sent its first ``rows_first`` rows; and those rows."""
    s = OnlineSession(default_robot())
    s.append(LINE)
    return s, [s.take(rows_first).columns]


def joined(rows):
    return {c: np.concatenate([r[c] for r in rows]) for c in COLUMNS}


#: Targets across the work area for seeded sessions on fast diagonals, whose joints bind.
DIAGONALS = ["(300, 250, 50, 0)", "(150, -300, 50, 0)", "(250, 150, 50, 0)", "(280, -200, 50, 0)"]


def diagonal_session(robot, profile: str, jerk: bool = True):
    """An online session under ``profile`` that has begun a fast diagonal across the work area
    (SPEED 5000, ACCEL and DECEL 1e5, with ``jerk`` JERK 1e7: only the joints bind)."""
    from scaractl.online.session import OnlineSession

    session = OnlineSession(robot)
    session.append(f"PROFILE {profile}\nSPEED 5000\nACCEL 100000\nDECEL 100000\n"
                   + ("JERK 10000000\n" if jerk else "")
                   + "START (150, -300, 50, 0)\nMOVL (300, 250, 50, 0)")
    return session


def diagonal_ratios(robot, profile: str, rng, trials: int, requests: int, jerk: bool = True,
                    feeds=()) -> list[dict]:
    """The rows' ratios to the limits (:func:`limits.limited_ratios`, ACCEL and DECEL 1e5,
    JERK 1e7) of ``trials`` seeded sessions on fast diagonals (:func:`diagonal_session`),
    each driven by ``requests`` requests (:func:`requested`)."""
    from limits import limited_ratios

    return [limited_ratios(requested(diagonal_session(robot, profile, jerk), rng, DIAGONALS,
                                     requests, feeds), robot, 1e5, 1e5, 1e7)
            for _ in range(trials)]


def requested(session, rng, targets, requests: int, feeds=()) -> dict:
    """The rows of ``session`` driven by ``requests`` seeded requests between reads of 5 to 80
    rows: MOVLs to one of ``targets`` appended, pauses, resumes, aborts and (with ``feeds``)
    feed changes; resumed and drained at the end."""
    from scaractl.online.session import OnlineError

    rows = []
    for _ in range(requests):
        r = rng.random()
        try:
            if r < 0.15:
                session.append(f"MOVL {targets[rng.integers(0, len(targets))]}")
            elif r < 0.25:
                session.pause()
            elif r < 0.35:
                session.resume()
            elif r < 0.4:
                session.abort()
            elif r < 0.5 and feeds:
                session.feed(float(rng.choice(feeds)))
        except OnlineError:
            pass                    # (nothing to pause, already paused, ...)
        chunk = session.take(int(rng.integers(5, 80)))
        if chunk is not None:
            rows.append(chunk.columns)
    if session.phase in ("pausing", "paused"):
        session.resume()
    while (chunk := session.take(500)) is not None:
        rows.append(chunk.columns)
    return joined(rows)


def test_after_abort_new_moves_start_where_the_arm_stands():
    s, rows = moving(1000)
    s.abort()
    drain(s, rows)
    stop = joined(rows)
    assert abs(stop["v"][-1]) < 1e-9 and stop["y"][-1] < 150
    assert s.append("MOVL (300, 0, 80, 0)") == 1
    drain(s, rows)
    got = joined(rows)
    assert np.all(np.diff(got["t"]) > 0)
    assert np.abs(np.diff(got["x"])).max() < 40 * 0.002 * 1.01      # no jump in the path
    assert got["x"][-1] == pytest.approx(300) and got["z"][-1] == pytest.approx(80)


def test_moves_appended_while_paused_wait_for_resume():
    s, rows = moving(500)
    s.pause()
    drain(s, rows)
    s.append("MOVL (300, 150, 50, 0)")
    assert s.take(10) is None and s.state()["paused"]
    s.resume()
    drain(s, rows)
    got = joined(rows)
    assert got["x"][-1] == pytest.approx(300) and got["y"][-1] == pytest.approx(150)
    with pytest.raises(OnlineError, match="nothing to resume"):
        s.resume()


def test_errors_are_numbered_as_sent_and_change_nothing():
    s = OnlineSession(default_robot())
    s.append(LINE)
    before = s.state()["queued_moves"]
    with pytest.raises(ProgramError) as info:
        s.append("\nMOVL (250, 150, 80, 0)\nMOVL Q7")
    assert info.value.diagnostics[0].span.line == 3
    assert "unknown point 'Q7'" in info.value.diagnostics[0].message
    assert s.state()["queued_moves"] == before


def test_a_feed_sent_while_idle_applies_to_the_next_moves():
    s = OnlineSession(default_robot())
    s.append("START (250, -150, 50, 0)")
    s.feed(10.0)
    s.append("MOVL (250, -50, 50, 0)")
    got = joined(drain(s))
    assert got["v"].max() == pytest.approx(10.0)


def test_blank_lines_in_messages_are_harmless_to_holding_and_abort():
    s = OnlineSession(default_robot())
    s.append("\nSPEED 40\n\nSTART (250, -150, 50, 0)\n")
    held = s.hold(3)
    assert held.columns["y"].tolist() == [-150.0] * 3 and np.all(held.columns["v"] == 0)
    s.append("MOVL (250, 0, 50, 0)\n\n")
    rows = [s.take(200).columns]
    s.abort()
    drain(s, rows)
    assert s.append("\nMOVL (300, 0, 50, 0)") == 1
    got = joined(drain(s, rows))
    assert got["x"][-1] == pytest.approx(300)


# -- every request in every phase ------------------------------------------------------------
import itertools  # noqa: E402
import os  # noqa: E402

from scaractl.lang import compile_program  # noqa: E402
from scaractl.online.session import MAX_APPEND, MAX_DIAGNOSTICS, PHASES  # noqa: E402
from scaractl.motion.sampler import sample_all  # noqa: E402
from scaractl.motion.planned import build  # noqa: E402
from limits import limited_ratios  # noqa: E402

ROBOT = default_robot()
PROFILES = ("trapezoid", "quintic", "scurve")
SMALL = "PROFILE trapezoid\nSPEED 200\nACCEL 2000\nSTART (250, 0, 50, 0)"
#: A sampled figure may exceed its limit by this factor (as in tests/test_smoothness.py).
SLACK = 1.05
POINTS = ["(270, 0, 50, 0)", "(270, 20, 60, 10)", "(250, 20, 50, 0)", "(250, 0, 50, 0)"]


class Run:
    """A session on small fast moves, with every row it gave kept and checked."""

    def __init__(self, profile="trapezoid"):
        self.s = OnlineSession(ROBOT)
        self.s.append(SMALL.replace("trapezoid", profile))
        self.profile = profile
        self.rows, self.k, self.clean = [], 0, True

    def move(self):
        self.k += 1
        return f"MOVL {POINTS[self.k % len(POINTS)]}"

    def take(self, count):
        phase = self.s.phase
        chunk = self.s.take(count)
        # samples flow whenever motion is queued and not stopped by a pause
        assert (chunk is None) == (phase in ("idle", "paused")), phase
        if chunk is not None:
            assert len(chunk) > 0
            self.rows.append(chunk.columns)
        return chunk

    def drain(self):
        while self.take(500) is not None:
            pass

    def steps(self, ops):
        """Requests, ``drain`` and reads of a number of rows, in order."""
        for op in ops:
            if isinstance(op, (int, np.integer)):
                self.take(int(op))
            elif op == "drain":
                self.drain()
            else:
                self.do(str(op))
        return self

    def do(self, op):
        """One request; returns the phase after it, or "refused"."""
        s = self.s
        try:
            if op == "append":
                assert s.append(self.move()) == 1
            elif op == "wait0":
                s.append("WAIT 0 s")
            elif op == "bad":
                with pytest.raises(ProgramError):
                    s.append("MOVL (900, 0, 50, 0)")
                return "refused"
            elif op == "feed":
                s.feed(120.0)
            elif op == "percent":
                s.feed(percent=50)
            else:
                getattr(s, op)()
                if op in ("pause", "abort"):
                    self.clean = False
        except OnlineError:
            return "refused"
        assert s.phase in PHASES
        return s.phase

    def check(self):
        """Rows on the cycle grid, in order; on every row, stops and aborts included, the
        tool's acceleration within ACCEL 2000 (speeding up) / DECEL 100 (slowing down: the
        robot file's), its jerk within JERK and every joint within its speed, acceleration
        and jerk limits (jerk: quintic and S-curve; the trapezoid's steps by design)."""
        got = joined(self.rows) if self.rows else None
        if got is None:
            return got
        t = got["t"]
        assert np.all(np.diff(t) > 0)
        assert np.allclose(t / 0.002, np.round(t / 0.002), atol=1e-6)
        ratios = limited_ratios(got, ROBOT, 2000.0, ROBOT.decel, ROBOT.jerk)
        for name, value in ratios.items():
            if self.profile != "trapezoid" or "jerk" not in name:
                assert value <= SLACK, (self.profile, name, value)
        return got

    def finish(self):
        """Resume, drain: the arm ends at rest with nothing queued; then moves again."""
        if self.s.phase in ("pausing", "paused"):       # idle: the pause came at the end
            assert self.do("resume") in ("moving", "idle")
        self.drain()
        state = self.s.state()
        assert state["phase"] == "idle" and state["queued_moves"] == 0 and not state["moving"]
        self.s.append("MOVL (260, -10, 45, 5)")        # off every path of POINTS: it moves
        assert self.s.phase == "moving" and self.s.state()["queued_moves"] == 1
        self.drain()
        got = self.check()
        assert abs(got["v"][-1]) < 1e-9
        if self.clean:     # only appends and feeds: the stream is `run` of what was queued
            ep = self.s.epoch
            off = sample_all(build(compile_program(ep.text + "\n", ROBOT), ROBOT))
            assert len(off["t"]) == len(got["t"])
            # the row where the arm came to rest before a late append was sent before the
            # server's WAIT existed: its move's quantities are the move's that ended there
            mine = ep.mine[off["segment"]]
            for c in COLUMNS:
                want = ep.line_map[off[c]] if c == "line" else off[c]
                rows = mine if c in ("s", "segment", "line", "progress") else slice(None)
                assert np.abs(got[c] - want)[rows].max() <= 1e-9, c


#: How to reach each phase (and its variants: nothing sent yet, a move queued after an abort).
REACH = {"idle": [], "idle after motion": ["append", "drain"], "moving at row 0": ["append"],
         "moving": ["append", 40], "pausing": ["append", 40, "pause"],
         "paused": ["append", 40, "pause", "drain"], "aborting": ["append", 40, "abort"],
         "aborting, a move queued after": ["append", 40, "abort", "append"]}
#: Phases a request may lead to from each phase (the module's table); absent: refused.
ALLOWED = {
    # WAIT 0 at rest after a motion follows the server's WAIT to the next row: one row
    "idle": {"append": {"moving"}, "wait0": {"idle", "moving"}, "feed": {"idle"}, "abort": {"idle"},
             "percent": {"idle", "refused"}},          # refused: no move is the 100 %
    "moving": {"append": {"moving"}, "wait0": {"moving"}, "feed": {"moving"},
               "percent": {"moving"}, "pause": {"pausing", "paused"},
               "abort": {"aborting", "idle"}},
    "pausing": {"append": {"pausing"}, "wait0": {"pausing"}, "feed": {"pausing"},
                "percent": {"pausing"}, "resume": {"moving", "idle"}, "abort": {"aborting"}},
    "paused": {"append": {"paused"}, "wait0": {"paused"}, "feed": {"paused"},
               "percent": {"paused"}, "resume": {"moving", "idle"}, "abort": {"idle"}},
    "aborting": {"append": {"aborting"}, "wait0": {"aborting"}, "feed": {"aborting"},
                 "percent": {"aborting", "refused"}, "abort": {"aborting"}},
}
REQUESTS = ("append", "wait0", "bad", "feed", "percent", "pause", "resume", "abort")


def reach(name, profile="trapezoid"):
    return Run(profile).steps(REACH[name])


@pytest.mark.parametrize("start", list(REACH))
@pytest.mark.parametrize("op", REQUESTS)
def test_every_request_in_every_phase(start, op):
    run = reach(start)
    phase = run.s.phase
    assert start.startswith(phase)
    allowed = ALLOWED[phase].get(op, {"refused"})
    before = run.s.state()
    got = run.do(op)
    assert got in allowed, (start, op, got)
    if got == "refused":
        assert run.s.state() == before            # a refusal changes nothing
    run.finish()


@pytest.mark.parametrize("profile", PROFILES)
def test_every_sequence_of_three_requests_from_motion(profile):
    ops = ("append", "pause", "resume", "abort", 25)
    for seq in itertools.product(ops, repeat=3):
        reach("moving", profile).steps(seq).finish()


STORM = int(os.environ.get("SCARACTL_STORM", "1000"))


def test_request_storm_never_stops_the_stream():
    """Random interleavings (seeded) of requests and reads; ``SCARACTL_STORM`` sessions."""
    rng = np.random.default_rng(19)
    ops = ("append", "append", "wait0", "bad", "feed", "percent", "pause", "resume", "abort",
           "take", "take", "drain")
    for _ in range(STORM):
        seq = [int(rng.integers(1, 80)) if op == "take" else op
               for op in rng.choice(ops, size=int(rng.integers(1, 9)))]
        Run(str(rng.choice(PROFILES))).steps(seq).finish()


def test_a_quintic_pause_then_an_append_after_the_resume():
    """Pause while moving, 25 rows, resume, drain, append: the quintic's stop brakes along the
    plan to the move's end, into the WAIT the late append comes after; the go skipped that
    WAIT, so the plan moved on before the rows already sent at rest (the append refused)."""
    reach("moving", "quintic").steps(("pause", 25)).finish()


@pytest.mark.parametrize("profile", PROFILES)
def test_a_wait_a_pause_brakes_into_runs_after_the_resume(profile):
    """A pause late in a move stops at its end (the quintic brakes along the plan, into the
    WAIT after it): the WAIT has not begun, it lasts its 0.1 s after the resume. (DECEL 100:
    the 2 s the move brakes from SPEED 200 put row 300 late in it.)"""
    s = OnlineSession(ROBOT)
    s.append(SMALL.replace("trapezoid", profile) + "\nDECEL 100\nMOVL (270, 20, 60, 10)\nWAIT 0.1 s\n"
             "MOVL (250, 0, 50, 0)")
    rows = [s.take(300).columns]
    s.pause()
    drain(s, rows)
    assert s.phase == "paused"
    stopped = len(joined(rows)["t"])
    s.resume()
    got = joined(drain(s, rows))
    still = np.flatnonzero(np.abs(got["v"][stopped:]) > 1e-12)[0]    # rows at rest, resumed
    assert still * 0.002 == pytest.approx(0.1, abs=0.0021)
    assert got["x"][-1] == pytest.approx(250) and abs(got["v"][-1]) < 1e-9
    for name, value in limited_ratios(got, ROBOT, 2000.0, ROBOT.decel, ROBOT.jerk).items():
        assert value <= SLACK or (profile == "trapezoid" and "jerk" in name), (name, value)


def test_an_append_is_bounded_and_its_diagnostics_counted():
    s = OnlineSession(ROBOT)
    with pytest.raises(OnlineError, match=f"at most {MAX_APPEND} in one append"):
        s.append("WAIT 0\n" * (MAX_APPEND + 1))
    with pytest.raises(ProgramError) as info:
        s.append("MOVL P9\n" * 50)
    assert len(info.value.diagnostics) == MAX_DIAGNOSTICS and info.value.count == 50
    assert "and 30 more errors" in str(info.value)


def test_cycle_cannot_be_appended():
    s = OnlineSession(ROBOT)
    with pytest.raises(ProgramError, match=r"CYCLE cannot be appended.*2 ms, set by --cycle") as info:
        s.append("SPEED 30\n  cycle 7 ms")
    span = info.value.diagnostics[0].span
    assert (span.line, span.column) == (2, 3)
    assert s.state()["lines_received"] == 0


def test_rows_carry_the_clients_line_numbers_and_queued_moves_go_down():
    s = OnlineSession(ROBOT)
    s.append(SMALL)                                       # lines 1-4
    assert s.append("MOVL (270, 0, 50, 0)\n\nMOVL (270, 20, 50, 0)") == 2   # lines 5-7
    assert s.state()["queued_moves"] == 2
    rows = drain(s, [s.take(20).columns])
    assert s.state()["queued_moves"] == 0
    got = joined(rows)
    assert set(got["line"].tolist()) == {5, 7}
    s.append("MOVL (250, 0, 50, 0)")                      # line 8: after a WAIT of the server's
    got = joined(drain(s))
    assert set(got["line"].tolist()) <= {0, 8} and got["line"][-1] == 8


def test_feed_in_percent_of_the_programmed_feed():
    s = OnlineSession(ROBOT)
    with pytest.raises(OnlineError, match="needs a move queued"):
        s.feed(percent=50)
    s.append(LINE)
    s.take(300)
    assert s.feed(percent=25) == pytest.approx(10.0)      # SPEED 40
    got = joined(drain(s))
    assert got["v"][-600:-300].max() == pytest.approx(10.0)


def test_an_append_planned_while_the_stream_stands_on_follows_the_rows_sent():
    """Real time: standing rows go on while an append is planned; the move starts after them
    (a WAIT of the server's), without a jump, and the request is not given up."""
    from scaractl.online.session import Proposal, plan

    s = OnlineSession(ROBOT)
    s.append(SMALL)
    rows = [s.hold(5).columns]
    step = s.propose("append", 10, text="MOVL (270, 0, 50, 0)")
    for held in (40, 30):            # the first plan took longer than its lead, the next not
        planned = plan(step.job, ROBOT)
        rows.append(s.hold(held).columns)
        step = s.commit(step, planned, 40)
        if not isinstance(step, Proposal):
            break
    assert not isinstance(step, Proposal) and step["moves"] == 1   # two plans, not three
    got = joined(drain(s, rows))
    assert np.all(np.diff(got["t"]) > 0) and got["x"][-1] == pytest.approx(270)
    assert np.abs(np.diff(got["x"])).max() < 200 * 0.002 * 1.01       # no jump
    assert np.all(got["x"][:75] == got["x"][0])                      # it stood meanwhile


def test_after_a_halt_at_speed_the_next_move_starts_from_rest():
    """The emergency stop (a failed stream) holds the arm where the last row left it, at
    speed; the next append moves from rest there, its rows within every limit (the first
    row's step from the halted speeds is the halt's, not the move's: was a joint acceleration
    refusal, whose message then failed on the look-ahead's moves)."""
    s = OnlineSession(ROBOT)
    s.append("START (250, -150, 50, 0)\nMOVL (250, 150, 50, 0)")
    s.take(100)
    assert abs(s.take(100).columns["v"][-1]) > 50.0                 # at speed [mm/s]
    s.halt()
    assert s.phase == "idle"
    s.append("MOVL (300, 0, 50, 0)")
    got = joined(drain(s, []))
    assert got["v"][0] < 1e-9 and got["x"][-1] == pytest.approx(300.0, abs=1e-9)
    for name, value in limited_ratios(got, ROBOT, ROBOT.accel, ROBOT.decel, ROBOT.jerk).items():
        assert value <= SLACK, (name, value)


def test_a_look_ahead_move_names_no_loops():
    from scaractl.motion.kinds import in_context
    from scaractl.online.lookahead import MoveInfo

    assert in_context(MoveInfo("MOVL", 3, 100.0), "too fast") == "too fast"


def test_two_feed_changes_at_one_time_the_later_one_holds_after_an_append():
    """feed 120 then 50 % at the same stream time: the look-ahead's replan took the first
    (120 mm/s) for the feed in force, ended the queue sooner than the rows sent, and every
    append after it was refused as the stream having moved on (storm sequence 780)."""
    Run("quintic").steps(["append", "feed", "append", "percent"]).finish()


def test_a_shaper_is_refused_at_its_line_and_shaper_off_is_not():
    """The online stream is not shaped: a SHAPER (not SHAPER off) is refused where it stands,
    never accepted and left unapplied; nothing queued changes."""
    s = OnlineSession(default_robot())
    s.append(LINE)
    with pytest.raises(ProgramError) as info:
        s.append("SPEED 50\n  shaper zvd 8\nMOVL (300, 50, 50, 0)")
    d = info.value.diagnostics[0]
    assert (d.span.line, d.span.column) == (2, 3) and "SHAPER cannot be appended" in d.message
    assert s.append("SHAPER OFF\nMOVL (300, 50, 50, 0)") == 1
