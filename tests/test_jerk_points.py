"""The S-curve under a section's limits point by point, the jerk-limited sweep
(``scaractl/motion/profiles/jerk_points.py``): against ruckig's 1-D time optimum where the
tool's limits alone bind, against the jerk-limited time optimum on the paths of ``bench
--toppra``, and on sampled streams with pauses, aborts and the online server's requests.
"""

import math

import numpy as np
import pytest

from limits import paused_ratios, stream_ratios
from scaractl.bench.optimum import rest_to_rest, toppra_program_text
from scaractl.kinematics.robot import default_robot
from scaractl.lang import compile_program
from scaractl.motion.planned import build
from scaractl.motion.profiles.jerk_points import JERK_SHARE, STEP, JerkPoints
from scaractl.motion.sampler import sample_all

ROBOT = default_robot()
#: The jerk-limited time optimum of each path [s] (tools/jerk_optimum.py at N = 640,
#: docs/performance.md: every joint's speed, acceleration and jerk, as the sweep keeps them).
OPTIMUM = {"line": 0.550, "stretched": 0.231, "base": 0.441, "arc": 0.605, "diagonal": 0.881}


def _tool_alone(length: float, accel: float, decel: float, jerk: float) -> JerkPoints:
    """Limits at 201 points over ``length`` [mm] of a straight path whose joints never bind
    (no joint moves): the TCP's ACCEL, DECEL and JERK alone."""
    n = 201
    s, zero = np.linspace(0.0, length, n), np.zeros((4, n))
    free = np.full((3, 4), 1e12)
    return JerkPoints(s, zero, zero, zero, np.zeros(n), np.zeros(n), free, accel, decel, jerk,
                      math.inf, math.inf)


def _time(planned) -> float:
    return sum(T for T, _ in planned)


def _ends(planned) -> np.ndarray:
    """(s, v, a) at the end of each piece (m, 3)."""
    T = np.array([T for T, _ in planned])
    c = np.array([c for _, c in planned])
    return np.stack([c[:, 0] + T * (c[:, 1] + T * (c[:, 2] + T * c[:, 3])),
                     c[:, 1] + T * (2 * c[:, 2] + 3 * T * c[:, 3]), 2 * c[:, 2] + 6 * T * c[:, 3]],
                    axis=1)


def _assert_continuous(planned, length: float) -> None:
    """Position, speed and acceleration continuous from piece to piece; at rest at both ends,
    the end exactly ``length``."""
    c = np.array([c for _, c in planned])
    ends = _ends(planned)
    assert np.abs(ends[:-1] - np.stack([c[1:, 0], c[1:, 1], 2 * c[1:, 2]], axis=1)).max() < 1e-9
    assert (c[0, 0], c[0, 1], c[0, 2]) == (0.0, 0.0, 0.0)
    assert ends[-1] == pytest.approx([length, 0.0, 0.0], abs=1e-9)


@pytest.mark.parametrize("length, feed, accel, decel, jerk", [
    (100.0, 200.0, 1000.0, 1000.0, 2e4),       # reaches the feed
    (100.0, 2000.0, 1000.0, 3000.0, 2e4),      # reaches ACCEL, not the feed
    (5.0, 200.0, 1000.0, 1000.0, 1e5),         # reaches neither
    (300.0, 500.0, 5000.0, 2000.0, 1e6),
    (0.05, 100.0, 1000.0, 1000.0, 5e4)])       # a few steps
def test_with_the_tools_limits_alone_it_is_ruckigs_time_optimum(length, feed, accel, decel,
                                                                   jerk):
    """Where nothing varies along the path the sweep is the bang-bang control of the
    time-optimal rest-to-rest motion: within 2 % (and a step) of ruckig's under the same
    limits (the jerk at its share JERK_SHARE; the stop holds 0.995 of DECEL and releases at
    0.9 of the jerk), never below it; within every limit, continuous, the end exact."""
    planned = _tool_alone(length, accel, decel, jerk).plan(length, 0.0, 0.0, feed)
    best = rest_to_rest(length, feed, accel, decel, JERK_SHARE * jerk).duration
    assert best - 1e-9 <= _time(planned) <= best * 1.02 + STEP
    _assert_continuous(planned, length)
    ends, c = _ends(planned), np.array([c for _, c in planned])
    assert ends[:, 1].max() <= feed * (1 + 1e-6)
    assert -decel * (1 + 1e-6) <= ends[:, 2].min() and ends[:, 2].max() <= accel * (1 + 1e-6)
    assert np.abs(6 * c[:, 3]).max() <= JERK_SHARE * jerk * (1 + 1e-6)


@pytest.mark.parametrize("name", sorted(OPTIMUM))
def test_the_paths_of_bench_toppra_come_within_4_percent_of_the_jerk_limited_optimum(name):
    """The S-curve's pieces from rest to rest whose joints bind are swept point by point: on
    the paths of ``bench --toppra`` the plan takes 1.00 to 1.04 of the jerk-limited time
    optimum (it was 1.08 to 1.74 on one box or a ladder of them a piece), and every row at
    1 ms and 4 ms within every joint's speed, acceleration and jerk."""
    program = compile_program(toppra_program_text(name), ROBOT)
    for cycle in (0.001, 0.004):
        traj = build(program, ROBOT, profile="scurve", cycle=cycle)
        assert all(type(s.limits.points) is JerkPoints for s in traj.plan.sections)
        assert 0.99 * OPTIMUM[name] <= traj.duration <= 1.04 * OPTIMUM[name]
        _assert_continuous([(T, c) for T, c in zip(np.diff(traj.plan.profile.breaks),
                                                   traj.plan.profile.coeffs)],
                           traj.plan.sections[0].length)
        ratios = stream_ratios(traj, sample_all(traj), ROBOT)
        for key in ("joint_speed", "joint_accel", "joint_jerk"):
            assert ratios[key] <= 1.0, (name, cycle, ratios)


@pytest.mark.parametrize("fast", [False, True])
def test_pauses_and_aborts_keep_every_limit(fast):
    """The diagonal at the S-curve (one section swept at its points), paused (or aborted) at 8
    random times and resumed 0.5 s later: the stop from each state is the sweep's own (the
    one it kept safe), so the stream never runs backwards, ends exactly, and every row at 1 ms
    stays within every joint's speed, acceleration and jerk."""
    program = compile_program(toppra_program_text("diagonal"), ROBOT)
    rng = np.random.default_rng(21 + fast)
    for t, ratios in paused_ratios(program, ROBOT, "scurve", rng, fast, 0.5):
        for key in ("joint_speed", "joint_accel", "joint_jerk"):
            assert ratios[key] <= 1.0, (t, ratios)


def test_a_piece_the_sweep_does_not_plan_faster_keeps_its_own_limits(monkeypatch):
    """A slow line (SPEED 34) that passes near the base: the joints bind on it (its box is
    below the feed somewhere), but so little that its box, ruckig's exact profile, is within
    2 % of the tool's own optimum (the sweep is not tried: SWEEP_TRY) and faster than the
    sweep, whose stop holds 0.995 of DECEL and releases at 0.9 of the jerk (8.081 s against
    8.086 for the move): the piece keeps its box. The sweep forced on it plans it within
    every limit."""
    from scaractl.motion.pieces import rating

    text = ("ACCEL 1626.5\nDECEL 1650.7\nSPEED 34.087\nJERK 72010\nPROFILE scurve\n"
            "START (280, 0, 50, 0)\nMOVL (125.383, -223.934, 80.599, 18.548)\n")
    program = compile_program(text, ROBOT)
    own = build(program, ROBOT)
    assert [s.limits.points for s in own.plan.sections] == [None]
    monkeypatch.setattr(rating, "SWEEP_GAIN", -math.inf)          # the sweep, however slow
    monkeypatch.setattr(rating, "SWEEP_TRY", -math.inf)
    swept = build(program, ROBOT)
    assert [type(s.limits.points) for s in swept.plan.sections] == [JerkPoints]
    assert own.duration < swept.duration < own.duration * 1.002
    ratios = stream_ratios(swept, sample_all(swept), ROBOT)
    assert max(ratios[k] for k in ("joint_speed", "joint_accel", "joint_jerk")) <= 1.0


@pytest.mark.parametrize("extra", ["SHAPER zv 12\n", "PROFILE quintic\n"])
def test_shapers_and_the_other_profiles_keep_their_limits(extra):
    """A program under a SHAPER or at another profile: no S-curve section at points (a shaped
    motion mixes states the sweep never checked: its boxes hold for it)."""
    text = toppra_program_text("diagonal").replace("START", extra + "START", 1)
    traj = build(compile_program(text, ROBOT), ROBOT, profile=None if "PROFILE" in extra
                 else "scurve")
    assert not any(type(s.limits.points) is JerkPoints for s in traj.plan.sections)


@pytest.mark.parametrize("profile", ["scurve", "quintic"])
def test_a_feed_change_inside_a_piece_at_its_points_holds_after_it(profile):
    """A timed feed change that falls inside a piece planned at its points takes effect at
    its end: the piece runs its own plan (its states are safe for that plan, not for another
    feed), so the plan is the one without the change."""
    text = toppra_program_text("diagonal")
    changed = text.replace("START", "SPEED 800 AT 0.3 s\nSTART", 1)
    plain, late = (build(compile_program(t, ROBOT), ROBOT, profile=profile)
                   for t in (text, changed))
    assert all(s.limits.points is not None for s in late.plan.sections)
    assert late.duration == pytest.approx(plain.duration, abs=1e-12)


def test_the_online_server_plans_swept_sections_through_every_request():
    """``serve``'s session on fast diagonals at the S-curve (each from rest to rest, swept):
    seeded appends, pauses, resumes and aborts between reads of rows; every session is
    planned and every row within every joint's speed, acceleration and jerk."""
    from test_online import diagonal_ratios

    for trial, ratios in enumerate(diagonal_ratios(ROBOT, "scurve", np.random.default_rng(3),
                                                   6, 50)):
        for key in ("joint_speed", "joint_accel", "joint_jerk"):
            assert ratios[key] <= 1.0, (trial, ratios)
