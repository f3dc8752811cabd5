"""The quintic under a section's limits point by point, the paper's zones checked along the
path (``scaractl/motion/profiles/zone_points.py``): on the paths of ``bench --toppra``
against the box it replaces and the jerk-limited optimum, the zones' own law, and on sampled
streams with pauses, aborts and the online server's requests."""

import math

import numpy as np
import pytest

from limits import paused_ratios, stream_ratios
from scaractl.bench.optimum import toppra_program_text
from scaractl.kinematics.robot import default_robot
from scaractl.lang import compile_program
from scaractl.motion.planned import build
from scaractl.motion.profiles.zone_points import ZonePoints
from scaractl.motion.sampler import sample_all
from test_jerk_points import OPTIMUM

ROBOT = default_robot()
#: Each path's quintic [s]: at its points (as docs/performance.md gives it), and on its box
#: (its speed ladder, or one section), as the points replaced.
AT_POINTS = {"line": 0.689, "stretched": 0.261, "base": 0.545, "arc": 0.805, "diagonal": 1.084}
BOXED = {"line": 0.769, "stretched": 0.365, "base": 0.586, "arc": 0.953, "diagonal": 2.018}


def _pieces(traj):
    """The plan's pieces: durations (m,) and coefficients (m, 6)."""
    return np.diff(traj.plan.profile.breaks), np.asarray(traj.plan.profile.coeffs)


def _derivatives(c: np.ndarray, t: np.ndarray) -> np.ndarray:
    """s, v, a of each piece ``c`` (m, 6) at its time ``t`` (m,): (m, 3)."""
    P = np.polynomial.polynomial
    return np.stack([P.polyval(t[k], np.polynomial.polynomial.polyder(c[k], d))
                     for k in range(len(c)) for d in range(3)]).reshape(len(c), 3)


@pytest.mark.parametrize("name", sorted(AT_POINTS))
def test_the_paths_of_bench_toppra_take_zones_checked_along_them(name):
    """The quintic's pieces from rest to rest whose joints bind plan their zones point by
    point: on the paths of ``bench --toppra`` 0.54 to 0.93 of the box's time, never below the
    jerk-limited optimum, every row at 1 ms and 4 ms within every joint's speed, acceleration
    and jerk."""
    program = compile_program(toppra_program_text(name), ROBOT)
    for cycle in (0.001, 0.004):
        traj = build(program, ROBOT, profile="quintic", cycle=cycle)
        assert all(type(s.limits.points) is ZonePoints for s in traj.plan.sections)
        assert OPTIMUM[name] < traj.duration <= AT_POINTS[name] * 1.001
        assert traj.duration <= 0.95 * BOXED[name]
        ratios = stream_ratios(traj, sample_all(traj), ROBOT)
        for key in ("joint_speed", "joint_accel", "joint_jerk"):
            assert ratios[key] <= 1.0, (name, cycle, ratios)


def test_the_box_is_what_the_points_replace(monkeypatch):
    """Where the points are not taken (forced), the plan is the box of before."""
    from scaractl.motion.pieces import rating

    monkeypatch.setattr(rating, "SWEEP_GAIN", math.inf)
    for name in ("line", "diagonal"):
        traj = build(compile_program(toppra_program_text(name), ROBOT), ROBOT, profile="quintic")
        assert all(s.limits.points is None for s in traj.plan.sections)
        assert traj.duration == pytest.approx(BOXED[name], abs=1e-3)


@pytest.mark.parametrize("name", ["line", "diagonal"])
def test_the_motion_is_the_papers_zones_and_cruises(name):
    """Each piece a zone from rest acceleration to rest acceleration (the cubic smoothstep of
    the speed: the paper's quintic with A = 0), no shorter than the paper's rate and its jerk
    rule allow (k = 1: T >= 2 |dv| / ACCEL or DECEL, T >= sqrt(6 |dv| / JERK)), or a cruise;
    position, speed and acceleration continuous, at rest at both ends, the end exact."""
    program = compile_program(toppra_program_text(name), ROBOT)
    traj = build(program, ROBOT, profile="quintic")
    move = program.moves[-1]
    T, c = _pieces(traj)
    start, end = _derivatives(c, np.zeros(len(T))), _derivatives(c, T)
    assert np.abs(end[:-1] - start[1:]).max() < 1e-6
    assert start[0] == pytest.approx([0.0, 0.0, 0.0], abs=1e-12)
    assert end[-1] == pytest.approx([traj.plan.sections[0].length, 0.0, 0.0], abs=1e-9)
    assert np.abs(start[:, 2]).max() < 1e-9 and np.abs(end[:, 2]).max() < 1e-6
    assert np.abs(c[:, 5]).max() < 1e-6 * np.abs(c[:, 3]).max()         # A = 0: a zone
    dv = np.abs(end[:, 1] - start[:, 1])
    zones = dv > 0
    rate = np.where(end[:, 1] > start[:, 1], move.accel, move.decel)
    assert np.all(T[zones] >= 2 * dv[zones] / rate[zones] * (1 - 1e-9))
    assert np.all(T[zones] >= np.sqrt(6 * dv[zones] / move.jerk) * (1 - 1e-9))
    cruises = ~zones
    assert np.abs(c[cruises, 2:]).max() == 0.0 if cruises.any() else True


@pytest.mark.parametrize("fast", [False, True])
def test_pauses_and_aborts_keep_every_limit(fast):
    """The diagonal at the quintic (one section of zones at its points), paused (or aborted)
    at 8 random times and resumed 1 s later: the stop is the shortest zone to rest from the
    state it is in that keeps every limit (else from the end of its zone or cruise), so the
    stream never runs backwards, ends exactly, and every row at 1 ms stays within every
    joint's speed, acceleration and jerk."""
    program = compile_program(toppra_program_text("diagonal"), ROBOT)
    rng = np.random.default_rng(31 + fast)
    for t, ratios in paused_ratios(program, ROBOT, "quintic", rng, fast, 1.0):
        for key in ("joint_speed", "joint_accel", "joint_jerk"):
            assert ratios[key] <= 1.0, (t, ratios)


@pytest.mark.parametrize("profile", ["quintic", "scurve"])
def test_the_online_server_plans_sections_at_points_through_every_request(profile):
    """``serve``'s session on fast diagonals (each from rest to rest, at its points): seeded
    appends, pauses, resumes, aborts and feed changes between reads of rows; every row within
    every joint's speed, acceleration and jerk. (A feed change inside such a piece holds after
    it: replanned from the states of its own plan under another feed, its rows broke the
    joints' limits, up to 100x.)"""
    from test_online import diagonal_ratios

    for trial, ratios in enumerate(diagonal_ratios(ROBOT, profile, np.random.default_rng(7), 6,
                                                   60, feeds=(100, 400, 2000, 5000))):
        for key in ("joint_speed", "joint_accel", "joint_jerk"):
            assert ratios[key] <= 1.0, (trial, ratios)


def test_the_papers_pure_rule_keeps_its_box():
    """Under the paper's pure rule (the robot's quintic zones not jerk-limited) no section is
    planned at its points: the zones' jerk is what that rule leaves free."""
    from dataclasses import replace

    robot = replace(ROBOT, zone_jerk=False)
    traj = build(compile_program(toppra_program_text("line"), robot), robot, profile="quintic")
    assert all(s.limits.points is None for s in traj.plan.sections)
