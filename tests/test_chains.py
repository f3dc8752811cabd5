"""Chains: Cartesian pieces passed at speed between two stops, planned as one motion by the
S-curve's sweep along all their points (docs/motion.md, "Chains at their points")."""

import math

import numpy as np
import pytest

from limits import paused_ratios, stream_ratios
from scaractl.bench.optimum import toppra_program_text
from scaractl.kinematics.robot import load_robot
from scaractl.lang import compile_program
from scaractl.motion.pieces import chains
from scaractl.motion.planned import build
from scaractl.motion.profiles.plan import Go, Stop
from scaractl.motion.sampler import sample_all

ROBOT = load_robot(None)
#: The square of ``bench --toppra``: four MOVLs at ZONE 10 where only the joints bind.
SQUARE = toppra_program_text("square")
#: Its jerk-limited time optimum (tools/jerk_optimum.py, N = 640) [s].
SQUARE_OPTIMUM = 1.51
JOINTS = ("joint_speed", "joint_accel", "joint_jerk")


def square(text=SQUARE, **options):
    return build(compile_program(text, ROBOT), ROBOT, profile="scurve", **options)


def test_the_square_is_one_chain_faster_than_its_sections_within_every_limit(monkeypatch):
    """Its twelve pieces (lines, corner paths, their ladders' parts) are one chain from rest
    to rest: 16 % faster than its sections planned one by one (2.151 s), within 1.2 of the
    jerk-limited optimum; every row at 1 and 4 ms within every joint's limits, and the end
    reached exactly."""
    chained = square()
    sections = chained.plan.sections
    assert len({id(s.chain) for s in sections}) == 1 and sections[0].chain is not None
    assert [s.link for s in sections] == list(range(len(sections)))
    monkeypatch.setattr(chains, "CHAIN_GAIN", math.inf)            # no chain is faster
    boxed = square()
    assert all(s.chain is None for s in boxed.plan.sections)
    assert SQUARE_OPTIMUM < chained.duration < 0.85 * boxed.duration
    assert chained.duration < 1.22 * SQUARE_OPTIMUM
    for cycle in (0.001, 0.004):
        traj = square(cycle=cycle)
        cols = sample_all(traj)
        ratios = stream_ratios(traj, cols, ROBOT)
        assert max(ratios[k] for k in JOINTS) <= 1.0, (cycle, ratios)
        assert (cols["x"][-1], cols["y"][-1]) == pytest.approx((250.0, -50.0), abs=1e-9)


def test_a_chains_steps_are_cut_where_its_sections_meet():
    """Each section's pieces move along its own length, from 0 to its end, and the motion
    is continuous in position, speed and acceleration where one section ends and the next
    begins."""
    traj = square()
    prof, sections = traj.plan.profile, traj.plan.sections
    T = np.diff(prof.breaks)
    c = prof.coeffs
    end = c[:, 0] + T * (c[:, 1] + T * (c[:, 2] + T * (c[:, 3] + T * (c[:, 4] + T * c[:, 5]))))
    speed = c[:, 1] + T * (2 * c[:, 2] + T * (3 * c[:, 3] + T * (4 * c[:, 4] + T * 5 * c[:, 5])))
    accel = 2 * c[:, 2] + T * (6 * c[:, 3] + T * (12 * c[:, 4] + T * 20 * c[:, 5]))
    for j, sec in enumerate(sections):
        mine = np.flatnonzero(prof.section == j)
        assert np.all(np.diff(mine) == 1)
        assert c[mine[0], 0] == pytest.approx(0.0, abs=1e-9)
        assert end[mine[-1]] == pytest.approx(sec.length, abs=1e-9)
        assert np.all(c[mine, 0] >= -1e-12) and np.all(end[mine] <= sec.length + 1e-9)
    inner = np.flatnonzero(prof.section[1:] == prof.section[:-1])
    assert np.allclose(end[inner], c[inner + 1, 0], atol=1e-9)
    assert np.allclose(speed[:-1], c[1:, 1], atol=1e-6)
    assert np.allclose(accel[:-1], 2 * c[1:, 2], atol=1e-3)


@pytest.mark.parametrize("fast", [False, True])
def test_pauses_and_aborts_inside_a_chain_keep_every_limit(fast):
    """Paused (or aborted) at 8 random times and resumed 0.5 s later: the stop is the chain's
    sweep's, across its sections where it must, and the resume plans it on from rest where
    the arm stands; every row within every joint's limits, the end reached exactly."""
    program = compile_program(SQUARE, ROBOT)
    rng = np.random.default_rng(31 + fast)
    for t, ratios in paused_ratios(program, ROBOT, "scurve", rng, fast, 0.5):
        assert max(ratios[k] for k in JOINTS) <= 1.0, (t, ratios)


def test_a_pause_that_stands_at_the_chains_end_resumes_to_it():
    """Paused 50 ms before the end, the arm stands within a micrometre of it: the resume
    creeps the rest (the sweep cannot land a motion that short) and ends exactly."""
    whole = square(cycle=0.001)
    t = whole.duration - 0.05
    traj = square(cycle=0.001, stops=[Stop(t), Go(t + 1.0)])
    cols = sample_all(traj)
    assert (cols["x"][-1], cols["y"][-1]) == pytest.approx((250.0, -50.0), abs=1e-9)
    assert max(stream_ratios(traj, cols, ROBOT)[k] for k in JOINTS) <= 1.0


def test_a_lower_feed_inside_a_chain_holds_until_the_chain_ends():
    """``SPEED 50 AT 0.2 s`` comes inside the chain moving at 455 mm/s: no motion of its
    points from that state keeps the new feed, so its plan goes on as it was (its states are
    safe for its own plan, not for another feed); the change holds after it: the move after
    the stop that ends the chain runs at 50 mm/s. (At 0.5 s, in a corner at 40 mm/s, the
    chain is planned on from there at 50 mm/s.)"""
    text = SQUARE.replace("START", "SPEED 50 AT 0.2 s\nSTART") + "MOVL (250, 0, 50, 0)\n"
    changed, plain = square(text), square(text.replace("SPEED 50 AT 0.2 s\n", ""))
    n = len(plain.plan.sections) - 1                            # the chain's sections
    assert all(s.chain is not None for s in changed.plan.sections[:n])
    times, before = changed.plan.section_times(), plain.plan.section_times()
    assert np.allclose(times[:n], before[:n], atol=1e-12)
    last = changed.plan.profile.coeffs[changed.plan.profile.section == n]
    assert np.max(last[:, 1]) <= 50.0 * (1 + 1e-6) < np.max(plain.plan.profile.coeffs[
        plain.plan.profile.section == n][:, 1])


def test_a_higher_feed_inside_a_chain_plans_it_on_from_the_state():
    """The square at SPEED 150, raised to 5000 at 0.3 s: the chain's motion is made again
    from the state it is in (as a section's is), faster than holding the old feed, every row
    within the joints' limits."""
    slow = SQUARE.replace("SPEED 5000", "SPEED 150")
    raised = square(slow.replace("START", "SPEED 5000 AT 0.3 s\nSTART"), cycle=0.001)
    held, fast = square(slow), square()
    assert raised.plan.sections[0].chain is not None
    assert fast.duration < raised.duration < held.duration - 0.5
    ratios = stream_ratios(raised, sample_all(raised), ROBOT)
    assert max(ratios[k] for k in JOINTS) <= 1.0, ratios


def test_a_chain_appended_one_move_at_a_time_is_planned_as_whole():
    """The online queue extends a chain that ran into its end with each new move: its plan is
    made again from the chain's start, the same as the whole program's."""
    from scaractl.online import lookahead

    lines = SQUARE.strip().split("\n")
    first = lines.index(next(x for x in lines if x.startswith("MOVL")))
    queue = lookahead.whole("\n".join(lines[:first + 1]), ROBOT)
    for line in lines[first + 1:]:
        queue = lookahead.appended(queue, line)
    whole = lookahead.whole(SQUARE, ROBOT)
    a, b = queue.traj.plan.profile, whole.traj.plan.profile
    assert a.coeffs.shape == b.coeffs.shape
    assert np.allclose(a.breaks, b.breaks, atol=1e-12, rtol=0)
    assert np.allclose(a.coeffs, b.coeffs, atol=1e-9, rtol=0)


def test_chains_run_block_by_block_as_whole(tmp_path):
    """Three squares one after the other (a chain each, a WAIT between): the blocked run
    keeps a chain's sections until the chain is final, and streams what the whole run
    streams."""
    from test_blocked import assert_same, both

    body = SQUARE.split("START")[1].split("\n", 1)[1]
    text = SQUARE + "WAIT 0.1\n" + body + "WAIT 0.1\n" + body
    whole, blocked, streams = both(text, tmp_path, lines=3, profile="scurve")
    assert sum(s.link == 0 and s.chain is not None
               for s in whole.trajectory.plan.sections) == 3
    assert_same(whole, blocked, streams)


def test_the_online_server_keeps_every_limit_through_requests_on_chains():
    """Seeded `serve` sessions on the square's corners (SPEED 5000, ZONE 10: chains), each
    driven by 30 requests (appends, pauses, resumes, aborts, feeds of 100, 300 and 5000 mm/s)
    between reads: every row within the joints' limits."""
    from limits import limited_ratios
    from test_online import requested
    from scaractl.online.session import OnlineSession

    corners = ["(350, -50, 50, 0)", "(350, 50, 50, 0)", "(250, 50, 50, 0)", "(250, -50, 50, 0)"]
    rng = np.random.default_rng(7)
    for _ in range(4):
        session = OnlineSession(ROBOT)
        session.append("PROFILE scurve\nSPEED 5000\nACCEL 100000\nDECEL 100000\nJERK 10000000\n"
                       "ZONE 10\nSTART (250, -50, 50, 0)\nMOVL (350, -50, 50, 0)\n"
                       "MOVL (350, 50, 50, 0)\nMOVL (250, 50, 50, 0)")
        cols = requested(session, rng, corners, 30, feeds=(100, 300, 5000))
        ratios = limited_ratios(cols, ROBOT, 1e5, 1e5, 1e7)
        assert max(ratios[k] for k in JOINTS) <= 1.0, ratios


def test_a_resume_at_a_feed_the_sweep_cannot_plan_goes_on_the_sections_own_limits():
    """Paused at 0.5 s, the feed set to 1 mm/s while the arm stands, resumed at 1.5 s: a
    sweep of the 300 mm left at 1 mm/s would take more steps than it may, so the rest of the
    chain is planned on its sections' own limits, from rest where the arm stands, within every
    limit, to the end."""
    from scaractl.motion.profiles.chain_points import ChainPoints

    chain = square().plan.sections[0].chain
    assert isinstance(chain, ChainPoints) and chain.plan(0, 0.0, 1.0) is None
    traj = square(SQUARE.replace("START", "SPEED 1 AT 1.0 s\nSTART"), cycle=0.004,
                  stops=[Stop(0.5), Go(1.5)])
    cols = sample_all(traj)
    assert 280 < traj.duration < 300
    assert (cols["x"][-1], cols["y"][-1]) == pytest.approx((250.0, -50.0), abs=1e-9)
    assert max(stream_ratios(traj, cols, ROBOT)[k] for k in JOINTS) <= 1.0


def test_a_feed_change_before_a_chain_begins_is_its_feed():
    """``SPEED 300 AT 0.1 s`` during a WAIT before the square: its chain is planned under
    300 mm/s (as its sections would be), not under the feed it was built at."""
    text = SQUARE.replace("MOVL (350, -50, 50, 0)", "WAIT 0.2\nMOVL (350, -50, 50, 0)", 1)
    changed = square(text.replace("START", "SPEED 300 AT 0.1 s\nSTART"))
    assert changed.plan.sections[1].chain is not None
    assert np.max(changed.plan.profile.coeffs[:, 1]) <= 300.0 * (1 + 1e-6)
    assert changed.duration > square(text).duration + 0.2
