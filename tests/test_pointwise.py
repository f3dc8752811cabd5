"""The trapezoid under a section's limits point by point (``scaractl/motion/profiles/
pointwise.py``): by hand against closed forms, against TOPP-RA on the paths of ``bench
--toppra`` (``test_ladder.py``), and on sampled streams with stops, aborts and feed changes.
"""

import math

import numpy as np
import pytest

from limits import paused_ratios, stream_ratios
from scaractl.bench.optimum import toppra_program_text
from scaractl.kinematics.robot import default_robot
from scaractl.lang import compile_program
from scaractl.motion.planned import build
from scaractl.motion.profiles.pointwise import PointLimits, pieces
from scaractl.motion.profiles.trapezoid import Trapezoid
from scaractl.motion.sampler import sample_all

ROBOT = default_robot()
LAW = Trapezoid()


def _points(length, n, c=np.inf, b=0.0, kappa=0.0, accel=1e9, decel=1e9, x_max=np.inf):
    """Limits at ``n`` points over ``length`` [mm]: one joint with c - b x speeding up and
    c + b x slowing down, the TCP's curvature ``kappa`` and ACCEL / DECEL."""
    s = np.linspace(0.0, length, n)
    full = lambda v: np.full(n, float(v))              # noqa: E731
    return PointLimits(s, full(x_max), full(c)[None], full(b)[None], full(kappa), accel, decel)


def _box(lim: PointLimits):
    """A section's limits with ``lim`` at its points (its own box unused)."""
    from scaractl.motion.profiles.section import Limits

    return Limits(1.0, 1.0, 1e9, points=lim)


def _plan(lim: PointLimits, v0: float, feed: float, v1: float):
    """``lim.plan`` as ``[(T, coeffs)]``."""
    T, c = lim.plan(v0, feed, v1)
    return list(zip(T.tolist(), c))


def _time(planned) -> float:
    return sum(T for T, _ in planned)


def _end(planned) -> tuple[float, float]:
    T, c = planned[-1]
    return (c[0] + c[1] * T + c[2] * T * T, c[1] + 2 * c[2] * T)


def test_constant_limits_are_the_closed_form_trapezoid():
    """A joint bound that does not depend on the speed (b = 0) is a constant acceleration:
    rise, fall, stop and the whole plan are the trapezoid's closed forms, to rounding."""
    lim = _points(100.0, 201, c=800.0)
    x = lim.rise(0.0)
    assert x == pytest.approx(2 * 800.0 * lim.s, rel=1e-12)
    assert math.sqrt(lim.fall(50.0 ** 2)[0]) == pytest.approx(math.hypot(50, math.sqrt(1.6e5)))
    stop = lim.stop(200.0 ** 2)
    assert np.flatnonzero(stop <= 0)[0] == int(np.ceil(200 ** 2 / 1600 / 0.5))   # 25 mm
    planned = _plan(lim, 0.0, 160.0, 0.0)
    # ramps of 160 / 800 s each way (16 mm: they end on points) and the rest at 160 mm/s
    assert _time(planned) == pytest.approx(2 * 160 / 800 + (100 - 32) / 160, rel=1e-12)
    assert _end(planned) == pytest.approx((100.0, 0.0), abs=1e-9)
    assert len(planned) == 32 + 1 + 32      # a cruise of many steps is one piece
    # entered above its feed (a late feed change): braking at once, 200 -> 120 mm/s in 16 mm,
    # the cruise, the stop from 120 in 9 mm
    above = _plan(lim, 200.0, 120.0, 0.0)
    assert _time(above) == pytest.approx(80 / 800 + (100 - 16 - 9) / 120 + 120 / 800, rel=1e-12)
    assert above[0][1][2] == pytest.approx(-400.0)         # the first piece brakes (a / 2)
    # a feed reached between two points: that step is the slower, by less than one step
    off = _plan(lim, 0.0, 150.0, 0.0)
    exact = 2 * 150 / 800 + (100 - 150 ** 2 / 800) / 150
    assert exact < _time(off) < exact + 2 * 0.5 / 150


def test_a_bound_that_falls_with_the_speed_follows_its_exact_solution():
    """a <= c - b x with b > 0 (the curvature's y_ss v^2 taking from a joint): from rest
    dx/ds = 2 (c - b x), x = (c / b) (1 - exp(-2 b s)). Each step holds the bound at both of
    its ends, so the sweep stays below the exact curve, within 1 % at 0.5 mm points (0.5 %
    measured: a first-order scheme, its loss in time in proportion to the spacing)."""
    c, b = 5000.0, 0.01
    lim = _points(200.0, 401, c=c, b=b)
    x = lim.rise(0.0)
    exact = c / b * (1 - np.exp(-2 * b * lim.s))
    assert np.all(x <= exact * (1 + 1e-12))
    assert x[1:] == pytest.approx(exact[1:], rel=1e-2)
    finer = _points(200.0, 4001, c=c, b=b).rise(0.0)[::10]
    assert np.max(np.abs(finer[1:] / exact[1:] - 1)) < 0.2 * np.max(np.abs(x[1:] / exact[1:] - 1))
    # slowing down the same joint's curvature helps: -a <= c + b x, falling faster
    down = lim.fall(0.0)
    assert down[0] > x[-1]


def test_the_tool_centre_points_curvature_shares_its_acceleration():
    """On an arc of radius 50 mm under ACCEL 1000 alone: at every point a^2 + (x / r)^2 <=
    ACCEL^2 for both of each step's ends, the speed never above sqrt(ACCEL r), and the rise
    from rest below and within 1 % of the exact dx/ds = 2 sqrt(A^2 - (x / r)^2)."""
    r, A = 50.0, 1000.0
    lim = _points(300.0, 601, kappa=1 / r, accel=A, decel=A, x_max=A * r)
    x = lim.rise(0.0)
    a = np.diff(x) / (2 * np.diff(lim.s))
    for end in (x[:-1], x[1:]):
        assert np.all(a ** 2 + (end / r) ** 2 <= A * A * (1 + 1e-9))
    assert x.max() <= A * r * (1 + 1e-12)
    # exact: x = A r sin(2 s / r) until it reaches A r at s = pi r / 4
    s = lim.s[lim.s < math.pi * r / 4]
    exact = A * r * np.sin(2 * s[1:] / r)
    assert x[:len(s)][1:] == pytest.approx(exact, rel=1e-2)
    assert np.all(x[:len(s)][1:] <= exact * (1 + 1e-12))


def test_a_plan_lands_exactly_and_its_law_is_the_look_aheads():
    """Random limits at points: plan() starts at v0 and ends at v1 exactly where the law's
    max_entry / max_exit allow them (as the look-ahead's passes choose them), its pieces
    continuous in position and speed; the tail of a section plans from a point inside it."""
    rng = np.random.default_rng(5)
    for trial in range(200):
        n = int(rng.integers(2, 300))
        length = rng.uniform(0.01, 200)
        s = np.sort(np.concatenate([[0.0, length], rng.uniform(0, length, n - 2)]))
        c, b = rng.uniform(100, 1e4, (4, n)), rng.uniform(-0.02, 0.02, (4, n))
        kappa, accel, decel = rng.uniform(0, 0.05, n), rng.uniform(500, 5000), rng.uniform(500, 5000)
        # x_max as the joints' and the curvature's bounds make it: standing still in speed
        # (a = 0) within every bound
        x_max = np.minimum.reduce([rng.uniform(100, 1e6, n), np.min(c / np.abs(b), axis=0),
                                   min(accel, decel) / np.maximum(kappa, 1e-12)])
        lim = PointLimits(s, x_max, c, b, kappa, accel, decel)
        box = _box(lim)
        tail = rng.uniform(0.3, 1.0) * length
        # as the look-ahead does: the entry within what brakes to the exit's cap, the exit
        # the cap or what the entry reaches
        cap = rng.uniform(0, 1000)
        v0 = min(rng.uniform(0, 1) * math.sqrt(lim.tail(tail).x_max[0]),
                 LAW.max_entry(cap, tail, box))
        v1 = min(cap, LAW.max_exit(v0, tail, box))
        planned = LAW.plan(tail, v0, 0.0, rng.uniform(max(v0, v1), 2000), v1, box, s0=length - tail)
        assert planned is not None, trial
        T0, c0 = planned[0]
        assert (c0[0], c0[1]) == pytest.approx((length - tail, v0), abs=1e-9)
        for (T, c), (_, d) in zip(planned, planned[1:]):
            assert c[0] + c[1] * T + c[2] * T * T == pytest.approx(d[0], rel=1e-12, abs=1e-9)
            assert c[1] + 2 * c[2] * T == pytest.approx(d[1], rel=1e-9, abs=1e-9)
        assert _end(planned) == pytest.approx((length, v1), rel=1e-9, abs=1e-9)
    assert pieces(np.array([0.0, 1.0]), np.array([0.0, 0.0])) is None     # never to stand still


@pytest.mark.parametrize("fast", [False, True])
def test_pauses_and_aborts_keep_every_limit(fast):
    """The 570 mm diagonal of ``bench --toppra`` at the trapezoid (one section, limits at its
    points), paused (or aborted) at 8 random times and resumed 1 s later: the stream never
    runs backwards, ends exactly, and every row at 1 ms within every joint's speed and
    acceleration (the box of its own limits holds only up to its own speed)."""
    program = compile_program(toppra_program_text("diagonal"), ROBOT)
    whole = build(program, ROBOT, profile="trapezoid", cycle=0.001)
    assert all(s.limits.points is not None for s in whole.plan.sections)
    rng = np.random.default_rng(18 + fast)
    for t, ratios in paused_ratios(program, ROBOT, "trapezoid", rng, fast, 1.0):
        assert ratios["joint_speed"] <= 1.0 and ratios["joint_accel"] <= 1.0, (ratios, t)


def test_feed_changes_on_a_section_planned_by_points():
    """The diagonal with its feed lowered and raised mid-way (SPEED ... AT): each change
    plans on from the state it meets inside the section, within every joint's limits at
    1 ms and 4 ms, the end exact; a lower feed in force makes it slower."""
    text = toppra_program_text("diagonal")
    whole = build(compile_program(text, ROBOT), ROBOT, profile="trapezoid")
    for changes in ("SPEED 300 AT 0.2 s\nSPEED 5000 AT 0.9 s\n", "SPEED 600 AT 0.45 s\n"):
        for cycle in (0.001, 0.004):
            traj = build(compile_program(text + changes, ROBOT), ROBOT, profile="trapezoid",
                         cycle=cycle)
            assert traj.duration > whole.duration
            cols = sample_all(traj)
            assert cols["x"][-1] == pytest.approx(300.0, abs=1e-9)
            ratios = stream_ratios(traj, cols, ROBOT)
            assert ratios["joint_speed"] <= 1.0 and ratios["joint_accel"] <= 1.0, ratios
            assert ratios["tcp_accel"] <= 1.05


def test_a_slow_feed_keeps_the_closed_form():
    """Where the program's own limits bind everywhere (a slow line), no limits at points:
    the plan is the closed-form trapezoid, bit for bit the box's."""
    traj = build(compile_program("SPEED 100\nSTART (250, -150, 50, 0)\nMOVL (250, 150, 50, 0)\n",
                                 ROBOT), ROBOT, profile="trapezoid")
    assert all(s.limits.points is None for s in traj.plan.sections)
    assert len(traj.plan.profile.coeffs) == 3


def test_the_kernels_compile_where_no_cache_can_be_written():
    """Where numba finds no place to write its cache (a read-only install and no user cache
    directory: no locator), the kernels compile in the process and the plan is the same."""
    import subprocess
    import sys

    code = ("import numba.core.caching as c\n"
            "impl = getattr(c, 'CacheImpl', None) or getattr(c, '_CacheImpl')\n"
            "impl._locator_classes = []\n"
            "from scaractl.bench.optimum import toppra_program_text\n"
            "from scaractl.lang import compile_program\n"
            "from scaractl.motion.planned import build\n"
            "t = build(compile_program(toppra_program_text('diagonal')), profile='trapezoid')\n"
            "print(repr(t.duration))\n")
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                          timeout=300)
    assert done.returncode == 0, done.stderr
    here = build(compile_program(toppra_program_text("diagonal")), profile="trapezoid")
    assert float(done.stdout) == here.duration


def test_a_motion_from_rest_to_rest_within_one_step():
    """Resumed from rest 1 um before a section's end (its last point 0.5 mm away) and stopping
    there: the tail's one step takes a middle point, so the plan speeds up and slows down
    within it (with only the step's two ends at rest no constant-acceleration piece could;
    the online server refused such a resume)."""
    lim = _points(100.0, 201, c=800.0)
    tail = lim.tail(1e-3)
    assert len(tail.s) == 3 and tail.s[-1] == pytest.approx(1e-3, rel=1e-9)
    planned = LAW.plan(1e-3, 0.0, 0.0, 150.0, 0.0, _box(lim), s0=100.0 - 1e-3)
    assert planned is not None
    assert _end(planned) == pytest.approx((100.0, 0.0), abs=1e-12)
    # the same as the closed form at 800 mm/s^2 (half the way up, half down), to the step's
    # constant acceleration: 2 sqrt(L / A)
    assert _time(planned) == pytest.approx(2 * math.sqrt(1e-3 / 800.0), rel=1e-9)


def test_the_online_server_plans_sections_at_points_through_every_request():
    """``serve``'s session on fast diagonals under the trapezoid (sections at points): seeded
    appends, pauses, resumes, aborts and feeds between reads of rows; every session is
    planned (no refusal: a resume from rest inside a section's last step was one) and every
    row within every joint's speed and acceleration."""
    from test_online import diagonal_ratios

    rng = np.random.default_rng(2)
    for trial, ratios in enumerate(diagonal_ratios(ROBOT, "trapezoid", rng, 10, 60, jerk=False,
                                                   feeds=(100, 400, 2000, 5000))):
        assert ratios["joint_speed"] <= 1.0 and ratios["joint_accel"] <= 1.0, (trial, ratios)
