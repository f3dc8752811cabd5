"""The S-curve's speed bands: higher tangential limits at lower speeds
(scaractl.motion.profiles.bands), by hand, against ruckig, and on random limits."""

from __future__ import annotations

import math

import numpy as np
import pytest

from scaractl.motion.profiles import bands
from scaractl.motion.profiles.section import Limits
from scaractl.motion.profiles.scurve import SCurve
from scaractl.motion.profiles.scurve import brake as scurve_brake

LAW = SCurve()


def test_a_rise_through_two_bands_by_hand():
    """0 -> 200 mm/s, J = 1e5 mm/s^3, A = 2000 mm/s^2 up to 100 mm/s and 1000 above: ramp to
    2000 (0.02 s, to 20 mm/s), hold to 85 mm/s (0.0325 s), ramp down to 1000 by 100 mm/s
    (0.01 s), hold to 195 mm/s (0.095 s), ramp to 0 at 200 (0.01 s): 0.1675 s, against the
    one band's 200 / 1000 + 1000 / 1e5 = 0.21 s."""
    lim = Limits(1000.0, 1000.0, 1e5, bands=((100.0, 2000.0, 2000.0, 1e5),))
    phases = bands.climb(0.0, 200.0, bands.levels(lim, 0))
    assert [T for T, *_ in phases] == pytest.approx([0.02, 0.0325, 0.01, 0.095, 0.01], abs=1e-12)
    assert [j for _, j, *_ in phases] == [1e5, 0.0, -1e5, 0.0, -1e5]
    T, j, a, v = phases[-1]
    assert v + a * T + j * T * T / 2 == pytest.approx(200.0, abs=1e-9)
    assert a + j * T == pytest.approx(0.0, abs=1e-9)
    plain = Limits(1000.0, 1000.0, 1e5)
    assert LAW.distance(0.0, 200.0, lim) == pytest.approx(bands.run(phases), rel=1e-12)
    assert LAW.distance(0.0, 200.0, lim) < LAW.distance(0.0, 200.0, plain)


def _duration(pieces) -> float:
    return sum(T for T, _ in pieces)


def test_one_band_is_ruckigs_time_optimal_profile():
    """With a band equal to the section's own limits the plan is ruckig's, to 1e-9 of its
    duration, and so is the distance law, on 300 random changes."""
    rng = np.random.default_rng(17)
    done = 0
    for _ in range(300):
        A, D = rng.uniform(100, 5000, 2)
        J = rng.uniform(1e3, 1e6)
        L, v0, v1 = rng.uniform(0.1, 500), rng.uniform(0, 300), rng.uniform(0, 300)
        feed = max(v0, v1) + rng.uniform(0, 500)
        box = Limits(A, D, J)
        one = Limits(A, D, J, bands=((feed / 2, A, D, J),))
        top = max(v0, v1)
        if LAW.distance(v0, top, box) + LAW.distance(top, v1, box) > L:
            continue
        done += 1
        assert _duration(LAW.plan(L, v0, 0.0, feed, v1, one)) == pytest.approx(
            _duration(LAW.plan(L, v0, 0.0, feed, v1, box)), rel=1e-9)
        assert LAW.distance(v0, v1, one) == pytest.approx(LAW.distance(v0, v1, box), rel=1e-9)
    assert done > 100


def _at(c, t):
    return (c[0] + c[1] * t + c[2] * t * t + c[3] * t ** 3, c[1] + 2 * c[2] * t + 3 * c[3] * t * t,
            2 * c[2] + 6 * c[3] * t)


def _banded(rng):
    """Random limits of 1-8 bands falling with the speed, and the section's own below them."""
    top = rng.uniform(50, 1000)
    speeds = np.sort(rng.uniform(1, top, rng.integers(1, 9)))
    A0, D0, J0 = rng.uniform(500, 8000), rng.uniform(500, 8000), rng.uniform(1e4, 1e6)
    fall = 1 - speeds / top / 2
    made = tuple((float(u), float(A0 * rng.uniform(0.3, 1) * f), float(D0 * rng.uniform(0.3, 1) * f),
                  float(J0 * rng.uniform(0.3, 1))) for u, f in zip(speeds, fall))
    own = tuple(0.5 * min(b[k] for b in made) for k in (1, 2, 3))
    return top, Limits(*own, bands=made)


def _random_change(rng, top: float, lim, law):
    """A random speed change under ``lim`` that ``law`` can make: (length, v0, feed, v1)."""
    L = rng.uniform(0.01, 300)
    v0, v1 = rng.uniform(0, top) * rng.integers(0, 2), rng.uniform(0, top) * rng.integers(0, 2)
    feed = rng.uniform(max(v0, v1), top * 1.2)
    if v1 > v0:
        v1 = min(v1, law.max_exit(v0, L, lim))
    elif law.distance(v0, v1, lim) > L:
        v1 = law.min_exit(v0, L, lim)
    return L, v0, feed, v1


def test_random_banded_plans_are_continuous_exact_within_their_bands_and_never_slower():
    """3000 random sections of 1-8 bands (limits falling with the speed): the plan starts and
    ends at the speeds asked with zero acceleration, lands exactly on the length, keeps
    position, speed and acceleration continuous, never exceeds the feed, keeps every sampled
    acceleration within the band of its speed and every jerk within the band of its phase's
    middle speed, and is never slower than the plan under the section's own limits alone."""
    rng = np.random.default_rng(2412)
    for trial in range(3000):
        top, lim = _banded(rng)
        plain, own = Limits(lim.accel, lim.decel, lim.jerk), (lim.accel, lim.decel, lim.jerk)
        L, v0, feed, v1 = _random_change(rng, top, lim, LAW)
        pieces = LAW.plan(L, v0, 0.0, feed, v1, lim)
        assert pieces is not None, trial
        assert _at(pieces[0][1], 0.0)[1:] == pytest.approx((v0, 0.0), abs=1e-9)
        for (T, c), (_, d) in zip(pieces, pieces[1:]):
            assert _at(c, T) == pytest.approx(_at(d, 0.0), abs=1e-7), trial
        s, v, a = _at(pieces[-1][1], pieces[-1][0])
        assert s == pytest.approx(L, rel=1e-12, abs=1e-12) and v == pytest.approx(v1, abs=1e-6)
        assert a == pytest.approx(0.0, abs=1e-6)
        levels = [*lim.bands, (math.inf, *own)]
        for T, c in pieces:
            _, vs, acc = _at(c, np.linspace(0.0, T, 7))
            assert np.all(vs <= feed * (1 + 1e-9) + 1e-9)
            for speed, accel in zip(vs.tolist(), acc.tolist()):
                k = next(i for i, b in enumerate(levels) if speed <= b[0] * (1 + 1e-12))
                side = 1 if accel > 0 else 2
                assert abs(accel) <= min(b[side] for b in levels[:k + 1]) * (1 + 1e-7), trial
            middle = _at(c, T / 2)[1]
            k = next(i for i, b in enumerate(levels) if middle <= b[0] * (1 + 1e-12))
            assert abs(6 * c[3]) <= levels[k][3] * (1 + 1e-7), trial
        slow = LAW.plan(L, v0, 0.0, feed, v1, plain)
        if slow is not None:
            assert _duration(pieces) <= _duration(slow) * (1 + 1e-9), trial


def _within_bands(pieces, lim, trial):
    """Every sampled speed >= 0, every acceleration within the band of its speed, every jerk
    within the band of its phase's middle speed."""
    levels = [*lim.bands, (math.inf, lim.accel, lim.decel, lim.jerk)]
    for T, c in pieces:
        _, vs, acc = _at(c, np.linspace(0.0, T, 7))
        assert np.all(vs >= -1e-9), trial
        for speed, accel in zip(vs.tolist(), acc.tolist()):
            k = next(i for i, b in enumerate(levels) if speed <= b[0] * (1 + 1e-12))
            side = 1 if accel > 0 else 2
            assert abs(accel) <= min(b[side] for b in levels[:k + 1]) * (1 + 1e-7) + 1e-9, trial
        middle = _at(c, T / 2)[1]
        k = next(i for i, b in enumerate(levels) if middle <= b[0] * (1 + 1e-12))
        assert abs(6 * c[3]) <= levels[k][3] * (1 + 1e-7), trial


def _state(pieces, t):
    """(s, v, a) of ``pieces`` at time ``t``."""
    for T, c in pieces:
        if t <= T:
            return _at(c, t)
        t -= T
    return _at(pieces[-1][1], pieces[-1][0])


def test_a_banded_plan_left_mid_way_stops_and_replans_within_its_bands():
    """From a state in the middle of 1500 random banded plans (a stop, a feed change: the
    section's own limits alone may not let that state's acceleration fall to zero before the
    speed does, so these are planned under the bands too): the fastest stop starts in that
    state, never goes backwards and ends at rest, within the bands; a plan on to the end at a
    new feed starts in that state, lands exactly, and keeps within the bands (or, where the
    rest of the section is too short for it, is None: the plan before is kept)."""
    rng = np.random.default_rng(1712)
    replanned = 0
    for trial in range(1500):
        top, lim = _banded(rng)
        L = rng.uniform(1, 300)
        v0 = rng.uniform(0, top) * rng.integers(0, 2)
        v1 = min(rng.uniform(0, top) * rng.integers(0, 2), LAW.max_exit(v0, L, lim))
        if v1 < v0 and LAW.distance(v0, v1, lim) > L:
            v1 = LAW.min_exit(v0, L, lim)
        pieces = LAW.plan(L, v0, 0.0, rng.uniform(max(v0, v1), top), v1, lim)
        s, v, a = _state(pieces, rng.uniform(0, _duration(pieces)))
        stop = scurve_brake(s, v, a, lim)
        assert _at(stop[0][1], 0.0) == pytest.approx((s, v, a), abs=1e-9), trial
        for (T, c), (_, d) in zip(stop, stop[1:]):
            assert _at(c, T) == pytest.approx(_at(d, 0.0), abs=1e-7), trial
        assert _at(stop[-1][1], stop[-1][0])[1:] == pytest.approx((0.0, 0.0), abs=1e-6), trial
        _within_bands(stop, lim, trial)
        if s >= L - 1e-9:
            continue
        feed = rng.uniform(max(v1, 1.0), top)
        again = LAW.plan(L - s, v, a, max(feed, v1), v1, lim, s0=s)
        if again is None:
            continue
        replanned += 1
        assert _at(again[0][1], 0.0) == pytest.approx((s, v, a), abs=1e-9), trial
        end = _at(again[-1][1], again[-1][0])
        assert end[0] == pytest.approx(L, rel=1e-12, abs=1e-9) and end[2] == pytest.approx(0, abs=1e-6)
        _within_bands(again, lim, trial)
    assert replanned > 700


def test_the_laws_the_look_ahead_inverts_grow_with_the_higher_speed():
    """The path of a rise (or a fall) grows with its higher speed, on 300 random banded
    limits: the look-ahead's passes find the highest entry and exit speeds by inverting these
    laws, which needs them monotone (a band of higher jerk above one of lower would break it:
    the jerk is taken as the lowest of the bands at or below each speed)."""
    rng = np.random.default_rng(23)
    for trial in range(300):
        top, lim = _banded(rng)
        v_known = rng.uniform(0, top) * rng.integers(0, 2)
        for upward in (True, False):
            law = bands.rise_law(v_known, lim, upward)
            path = np.array([law(v) for v in np.linspace(v_known, v_known + top, 300)])
            assert np.all(np.diff(path) >= -1e-12 * path.max()), (trial, upward)


def test_braking_to_a_cap_is_checked_itself_not_inferred_from_a_stop():
    """A fall's path need not grow as its end speed falls (from rest acceleration to rest
    acceleration a longer change can be shorter; with bands the last ramp may end in a band of
    higher jerk), so ``min_exit`` with a speed to reach returns it or less only where braking
    to it fits, else the lowest reachable speed above it; on 2000 random cases, with and
    without bands."""
    rng = np.random.default_rng(2412)
    for trial in range(2000):
        top, lim = _banded(rng)
        if trial % 2:
            lim = Limits(lim.accel, lim.decel, lim.jerk)
        v = rng.uniform(1, top)
        L = LAW.distance(v, 0.0, lim) * rng.uniform(0.5, 1.2)
        above = rng.uniform(0, v)
        got = LAW.min_exit(v, L, lim, above=above)
        reached = above if got <= above else got
        assert LAW.distance(v, reached, lim) <= L * (1 + 1e-9), trial


def test_a_fast_arc_into_a_line_stops_at_its_corner_through_feed_changes():
    """A MOVC into a MOVL at ZONE 0 under the joints' limits only, the feed dropped to 50 mm/s
    while braking for the corner and raised again: the arm stands still at the corner and
    every row is within every limit (the section before the corner was once entered at the
    highest speed from which a stop fits but braked only to 63.5 mm/s: a stop that fits was
    taken to mean that braking to the corner's zero cap does)."""
    from scaractl.kinematics.robot import default_robot
    from scaractl.lang import compile_program
    from scaractl.motion.planned import build
    from scaractl.motion.sampler import sample_all
    from limits import stream_ratios

    robot = default_robot()
    text = ("SPEED 5000\nACCEL 100000\nDECEL 100000\nJERK 10000000\nZONE 0\nPROFILE scurve\n"
            "START (219.914, -36.549, 50, 0)\n"
            "MOVC (249.133, 135.219, 50, 0) (267.197, 264.833, 50, 0)\n"
            "MOVL (152.166, 130.283, 50, 0)\n")
    for changes in ("", "SPEED 50 AT 0.553 s\nSPEED 5000 AT 1.072 s\n"):
        traj = build(compile_program(text + changes, robot), robot, cycle=0.001)
        cols = sample_all(traj)
        corner = np.flatnonzero(np.diff(cols["segment"].astype(int)) > 0)[0] + 1
        assert np.min(np.abs(cols["v"][corner - 2:corner + 3])) < 0.05, changes
        for name, value in stream_ratios(traj, cols, robot).items():
            assert value <= 1.05, (name, value, changes)


@pytest.mark.parametrize("fast", [False, True])
def test_pauses_and_aborts_on_banded_sections_keep_every_limit(fast):
    """The 570 mm diagonal of ``bench --toppra`` under the joints' limits only (every section
    banded), paused (or aborted) at 8 random times and resumed 1 s later: the stream never
    runs backwards, reaches the end exactly, and every row at 1 ms is within every TCP and
    joint limit (a stop from a banded state braked under the section's own jerk would let the
    speed pass zero before the deceleration does)."""
    from scaractl.bench.optimum import toppra_program_text
    from scaractl.kinematics.robot import default_robot
    from scaractl.lang import compile_program
    from scaractl.motion.planned import build
    from scaractl.motion.profiles.plan import Go, Stop
    from scaractl.motion.sampler import sample_all
    from limits import stream_ratios

    robot = default_robot()
    program = compile_program(toppra_program_text("diagonal"), robot)
    whole = build(program, robot, profile="scurve", cycle=0.001)
    assert all(s.limits.bands for s in whole.plan.sections)
    rng = np.random.default_rng(8 + fast)
    for t in rng.uniform(0.05, whole.duration - 0.05, 8).tolist():
        traj = build(program, robot, profile="scurve", cycle=0.001,
                     stops=[Stop(t, fast=fast), Go(t + 1.0)])
        assert traj.duration >= whole.duration - 1e-9, t     # (a late stop: the plan's own)
        cols = sample_all(traj)
        assert np.all(cols["v"] >= -1e-9), t
        assert cols["x"][-1] == pytest.approx(300.0, abs=1e-9)
        for name, value in stream_ratios(traj, cols, robot).items():
            assert value <= 1.05, (name, value, t)



def test_the_compiled_path_of_a_climb_is_the_sum_of_its_phases():
    """``climb_path`` (the look-ahead's distance queries, without the phases) is ``run`` of
    ``climb``'s phases to the bit, and the phases join: each starts where the one before
    ends, on 300 random band tables and end accelerations."""
    rng = np.random.default_rng(40)
    for _ in range(300):
        n = int(rng.integers(1, 40))
        speeds = np.sort(rng.uniform(1, 1000, n))
        speeds[-1] = math.inf
        table = np.column_stack([speeds, np.minimum.accumulate(rng.uniform(100, 5000, n)),
                                 np.minimum.accumulate(rng.uniform(1e3, 1e6, n))])
        v0, v1 = np.sort(rng.uniform(0, 1200, 2))
        w1 = (rng.uniform(0, 1) * table[-1, 1]) ** 2        # (ending at an acceleration)
        phases = bands.climb(v0, v1, table, 0.0, w1)
        assert bands.climb_path(v0, v1, table, 0.0, w1) == bands.run(phases)
        for (T, j, a, v), nxt in zip(phases, phases[1:]):
            assert nxt[3] == pytest.approx(v + a * T + j * T * T / 2, rel=1e-9, abs=1e-9)
            assert nxt[2] == pytest.approx(a + j * T, rel=1e-9, abs=1e-6)


def test_the_bands_limits_by_the_kernel_are_numpys():
    """The tangential limits that the speed bands take from the compiled kernel equal
    numpy's (:meth:`_Budget.tangential`) on the points of the diagonal's pieces, at 39 random
    speeds each, the TCP's limits and the coupling's share random too."""
    from scaractl.bench.optimum import toppra_program_text
    from scaractl.kinematics.robot import default_robot
    from scaractl.lang import compile_program
    from scaractl.motion import limits
    from scaractl.motion.planned import build

    robot = default_robot()
    traj = build(compile_program(toppra_program_text("diagonal"), robot), robot,
                 profile="scurve")
    batch = limits.pieces_rates(robot, [p for p in traj.pieces if p.cartesian])
    starts, n = batch.starts, len(batch.all.s)
    own = np.repeat(np.arange(len(starts)), np.diff(np.append(starts, n)))
    rng = np.random.default_rng(5)
    for _ in range(5):
        tcp = [rng.uniform(1e3, 1e5, len(starts)) for _ in range(2)] + [
            rng.uniform(1e5, 1e7, len(starts)), rng.uniform(0.1, 0.6, len(starts))]
        budget = limits._Budget(robot, *batch.all.magnitudes(), own, starts, *tcp)
        speeds = rng.uniform(1, 1000, (39, len(starts)))[:, own]
        # J_t is what the joints' jerk leaves after the path's own terms: to the rounding of
        # those (1e-12 of the largest jerk limit), the accelerations to 1e-12 of themselves
        scale = 1e-12 * max(max(robot.joint_jerk), tcp[2].max())
        for numpy_, compiled, atol in zip(budget.tangential(speeds),
                                          budget.tangential(speeds, compiled=True),
                                          (0.0, 0.0, scale)):
            assert compiled.shape == numpy_.shape
            np.testing.assert_allclose(compiled, numpy_, rtol=1e-12, atol=atol)


def test_the_rest_to_rest_time_the_shares_are_chosen_by_is_the_laws():
    """The compiled rest-to-rest time (``banded_rest_to_rest``, by which each S-curve piece
    chooses its shares of the joints' jerk; its peak by regula falsi) is the duration of the
    S-curve's own plan from rest to rest under the same bands (its peak by bisection), to
    1e-11, on 300 random sections and band tables."""
    from scaractl.motion.profiles.climbs import banded_rest_to_rest

    rng = np.random.default_rng(41)
    for _ in range(300):
        n = int(rng.integers(1, 20))
        speeds = np.sort(rng.uniform(1, 1000, n))
        table = np.column_stack([speeds, rng.uniform(500, 5000, (n, 2)),
                                 rng.uniform(1e4, 1e6, n)])
        A, D = rng.uniform(100, 500, 2)
        J = rng.uniform(1e3, 1e4)
        lim = Limits(A, D, J, bands=tuple(map(tuple, table.tolist())))
        L, cap = rng.uniform(0.5, 500), rng.uniform(10, 1500)
        planned = LAW.plan(L, 0.0, 0.0, cap, 0.0, lim)
        assert banded_rest_to_rest(L, cap, table, A, D, J) == pytest.approx(
            _duration(planned), rel=1e-11)


def test_many_pieces_are_timed_from_rest_to_rest_as_each_alone():
    """``pieces_rest_to_rest`` (the pair search's one call for all the pieces of a run) gives
    each piece the time ``banded_rest_to_rest`` gives it alone, to the bit, and inf where its
    cap or a limit is not finite and > 0 (such a pair is never taken)."""
    from scaractl.motion.profiles.climbs import banded_rest_to_rest, pieces_rest_to_rest

    rng = np.random.default_rng(47)
    n = 200
    counts = rng.integers(0, 5, n)
    rows = []
    for c in counts:
        speeds = np.sort(rng.uniform(1, 1000, c))
        rows.append(np.column_stack([speeds, rng.uniform(500, 5000, (c, 2)),
                                     rng.uniform(1e4, 1e6, c)]))
    length, cap = rng.uniform(0.5, 500, n), rng.uniform(10, 1500, n)
    accel, decel = rng.uniform(100, 500, (2, n))
    jerk = rng.uniform(1e3, 1e4, n)
    cap[::17], accel[5::19], jerk[7::23] = np.inf, 0.0, np.inf        # never taken
    first = np.append(0, np.cumsum(counts))
    times = pieces_rest_to_rest(length, cap, accel, decel, jerk,
                                np.ascontiguousarray(np.vstack(rows)), first)
    for k in range(n):
        if not (np.isfinite([cap[k], jerk[k]]).all() and accel[k] > 0):
            assert times[k] == math.inf
        else:
            assert times[k] == banded_rest_to_rest(length[k], cap[k], rows[k], accel[k],
                                                   decel[k], jerk[k])


def test_the_highest_speed_a_length_allows_is_the_distance_laws_root():
    """The S-curve's inverse of its distance law (``_higher``: max_entry and max_exit without
    bands) in closed form: the speed whose change takes the length, on 20 000 random changes
    (ramps that reach the acceleration and ramps that do not, from rest and at speed, changes
    down to a few ulps of the speed): within 4e-15 of the bisection's root, and never a speed
    whose path, as the law computes it, is longer than the length."""
    from scaractl.motion.profiles.scurve import _distance, _higher

    rng = np.random.default_rng(43)
    for _ in range(20_000):
        a, j = 10 ** rng.uniform(1, 5), 10 ** rng.uniform(2, 8)
        v = 0.0 if rng.uniform() < 0.2 else 10 ** rng.uniform(-3, 4)
        length = 10 ** rng.uniform(-6, 3)
        lim = Limits(a, a, j)
        lo, hi = v, v + math.sqrt(2 * a * length) + 1.0
        for _ in range(60):
            mid = 0.5 * (lo + hi)
            lo, hi = (mid, hi) if _distance(v, mid, lim) <= length else (lo, mid)
        found = _higher(v, length, a, j)
        assert _distance(v, found, lim) <= length
        assert _distance(found, v, lim) <= length                  # (the law braking, too)
        assert found == pytest.approx(lo, rel=4e-15, abs=0.0), (a, j, v, length)
