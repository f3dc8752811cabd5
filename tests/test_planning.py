"""Speed planning: the paper's exact cases, derived facts, and seeded random sweeps."""

import math

import numpy as np
import pytest

from scaractl.motion.profiles.plan import TimedFeed, plan_motion, shift
from scaractl.motion.profiles.profile import Profile, derivative_coefficients, horner
from scaractl.motion.profiles.quintic import (Quintic, _start_zone_extremes, coefficients, start_zone,
                                      zone)
from scaractl.motion.profiles.section import Limits, SpeedSection

PROFILES = ("trapezoid", "quintic", "scurve")


def sampled(plan, cycle):
    t = np.arange(0.0, plan.duration, cycle)
    if plan.duration - t[-1] > 1e-12:
        t = np.append(t, plan.duration)
    return t


def sampled_jerk(plan, cycle):
    a = plan.profile(sampled(plan, cycle), 2)
    return float(np.max(np.abs(np.diff(a)))) / cycle


# -- eq. 4 and the derived facts of motion-model.md section 3 ---------------------------------

@pytest.mark.parametrize("h, T, v0, v1, a0, a1", [
    (10.0, 2.0, 0.0, 10.0, 0.0, 0.0), (5.0, 1.3, 3.0, 1.0, 2.0, 0.0),
    (-2.0, 0.7, 1.0, -4.0, -3.0, 5.0), (100.0, 9.0, 20.0, 0.0, 0.0, 0.0)])
def test_quintic_coefficients_meet_all_six_boundary_conditions(h, T, v0, v1, a0, a1):
    c = coefficients(h, T, v0, v1, a0, a1, s0=7.0)
    p = np.polynomial.Polynomial(c)
    assert p(0) == pytest.approx(7.0) and p(T) == pytest.approx(7.0 + h)
    assert p.deriv(1)(0) == pytest.approx(v0) and p.deriv(1)(T) == pytest.approx(v1)
    assert p.deriv(2)(0) == pytest.approx(a0) and p.deriv(2)(T) == pytest.approx(a1, abs=1e-9)


def test_zone_from_rest_acceleration_is_the_cubic_smoothstep():
    lim = Limits(10.0, 10.0, 1.0, zone_jerk=False)   # the paper's pure rule
    T, c = zone(0.0, 5.0, 35.0, lim)
    assert T == pytest.approx(2 * 30 / 10)
    assert c[5] == pytest.approx(0.0, abs=1e-12)           # A = 0
    tau = np.linspace(0, 1, 101)
    v = horner(np.polynomial.polynomial.polyder(c)[None].repeat(101, 0), tau * T)
    assert np.allclose(v, 5 + 30 * (3 * tau**2 - 2 * tau**3))
    a = np.polynomial.Polynomial(c).deriv(2)
    j = np.polynomial.Polynomial(c).deriv(3)
    assert a(T / 2) == pytest.approx(0.75 * 10)                         # 1.5 dv / T = 0.75 kA
    assert j(0) == pytest.approx(1.5 * 10**2 / 30) == pytest.approx(-j(T))   # 1.5 (kA)^2 / dv
    h = np.polynomial.Polynomial(c)(T)
    assert h == pytest.approx((35**2 - 5**2) / 10)                      # |v1^2 - v0^2| / (kA)


def test_tuning_factors_scale_the_zone():
    lim = Limits(10.0, 20.0, 1.0, k1=4 / 3, k2=0.5, zone_jerk=False)
    assert zone(0, 0, 30, lim)[0] == pytest.approx(2 * 30 / (4 / 3 * 10))
    assert zone(0, 30, 0, lim)[0] == pytest.approx(2 * 30 / (0.5 * 20))
    T, c = zone(0, 0, 30, lim)
    assert np.polynomial.Polynomial(c).deriv(2)(T / 2) == pytest.approx(10.0)  # k = 4/3: full limit


def test_lowered_peak_speed_is_eq_11():
    lim = Limits(15.0, 10.0, 1.0, zone_jerk=False)
    vx = Quintic.peak(20.0, 2.0, 100.0, 1.0, lim)
    assert vx**2 == pytest.approx((15 * 10 * 20 + 10 * 4 + 15 * 1) / 25)
    plan = plan_motion([SpeedSection(20.0, 100.0, lim)])
    assert plan.profile(np.linspace(0, plan.duration, 2001), 1).max() == pytest.approx(
        math.sqrt(15 * 10 * 20 / 25))


@pytest.mark.parametrize("L, v0, v1", [(20.0, 0.0, 0.0), (12.0, 8.0, 3.0), (5.0, 10.0, 10.0),
                                       (30.0, 2.0, 14.0)])
def test_trapezoid_short_move_peak(L, v0, v1):
    """docs/motion.md: a trapezoid too short for its feed peaks at
    Vx^2 = (2 A D L + D v0^2 + A v1^2) / (A + D), here between two long sections that cruise
    at v0 and v1 into and out of it (A 15, D 40 mm/s^2, feed 100 mm/s)."""
    A, D = 15.0, 40.0
    lim = Limits(A, D, 1000.0)
    secs = [SpeedSection(300.0, max(v0, 1.0), lim, "trapezoid"), SpeedSection(L, 100.0, lim, "trapezoid"),
            SpeedSection(300.0, max(v1, 1.0), lim, "trapezoid")]
    plan = plan_motion(secs, np.array([0.0, v0, v1, 0.0]))
    times = plan.section_times()
    t = np.linspace(times[1, 0], times[1, 1], 20001)
    peak = math.sqrt((2 * A * D * L + D * v0 ** 2 + A * v1 ** 2) / (A + D))
    assert peak < 100.0
    v = plan.profile(t, 1)
    assert v.max() <= peak * (1 + 1e-9)
    top = plan.profile(np.array([times[1, 0] + (peak - v0) / A]), 1)[0]   # up at A to the peak
    assert top == pytest.approx(peak, rel=1e-9)
    assert v[0] == pytest.approx(v0, abs=1e-9) and v[-1] == pytest.approx(v1, abs=1e-9)
    # and the section's time: up at A, down at D, no cruise
    assert times[1, 1] - times[1, 0] == pytest.approx((peak - v0) / A + (peak - v1) / D, rel=1e-9)


# -- the paper's scenarios --------------------------------------------------------------------

TABLE2 = SpeedSection(300.0, 30.0, Limits(10.0, 10.0, 500.0))


@pytest.mark.parametrize("cycle, expected", [(0.002, 5000.0), (0.004, 2500.0), (0.020, 500.0)])
def test_table2_trapezoid_sampled_jerk_is_a_over_ts(cycle, expected):
    plan = plan_motion([SpeedSection(300.0, 30.0, TABLE2.limits, "trapezoid")])
    assert sampled_jerk(plan, cycle) == pytest.approx(expected, rel=1e-9)
    assert plan.profile.jerk_bound() == math.inf


@pytest.mark.parametrize("cycle", [0.002, 0.004, 0.020])
def test_table2_quintic_sampled_jerk_is_the_analytic_peak(cycle):
    plan = plan_motion([TABLE2])
    assert plan.profile.jerk_bound() == pytest.approx(1.5 * 10**2 / 30)
    assert sampled_jerk(plan, cycle) == pytest.approx(5.0, rel=0.01)
    assert plan.profile(np.array([plan.duration]))[0] == pytest.approx(300.0, abs=1e-9)


def test_fig7_trapezoid_and_quintic():
    lim = Limits(23.0, 18.0, 500.0)
    trap = plan_motion([SpeedSection(300.0, 30.0, lim, "trapezoid")])
    quin = plan_motion([SpeedSection(300.0, 30.0, lim)])
    assert sampled_jerk(trap, 0.004) == pytest.approx(5750.0)
    assert quin.profile.jerk_bound() == pytest.approx(26.45)
    assert sampled_jerk(quin, 0.004) == pytest.approx(26.45, rel=0.01)
    t = sampled(quin, 0.004)
    decel = quin.profile(t, 2) < 0
    assert np.max(np.abs(np.diff(quin.profile(t, 2))[decel[1:]])) / 0.004 == pytest.approx(16.2, rel=0.01)


def test_fig1_feed_changes():
    sec = SpeedSection(200.0, 20.0, Limits(15.0, 10.0, 500.0), follows_feed_changes=True)
    plan = plan_motion([sec], feed_changes=[TimedFeed(3.0, 10.0), TimedFeed(5.0, 30.0)])
    p = plan.profile
    assert p(np.array([2 * 20 / 15]), 1)[0] == pytest.approx(20.0)      # feed reached at T = 2.67 s
    assert p(np.array([3.0]), 1)[0] == pytest.approx(20.0)              # cruising when it changes
    assert p(np.array([3.0 + 2 * 10 / 10]), 1)[0] == pytest.approx(10.0)  # down to 10 after 2 s
    assert p(np.array([5.2]), 2)[0] > 0                                  # speeding up after 5 s
    assert p(np.array([plan.duration]))[0] == pytest.approx(200.0, abs=1e-9)
    assert p(np.array([plan.duration]), 1)[0] == pytest.approx(0.0, abs=1e-9)


def test_feed_change_mid_zone_keeps_acceleration_continuous():
    sec = SpeedSection(400.0, 30.0, Limits(10.0, 10.0, 500.0), follows_feed_changes=True)
    plan = plan_motion([sec], feed_changes=[TimedFeed(2.0, 12.0)])   # inside the 6 s start zone
    p = plan.profile
    eps = 1e-9
    assert p(np.array([2.0 - eps]), 2)[0] == pytest.approx(p(np.array([2.0 + eps]), 2)[0], abs=1e-6)
    t = np.linspace(0, plan.duration, 20001)
    assert p(t, 2).max() <= 10.0 + 1e-9 and p(t, 2).min() >= -10.0 - 1e-9
    assert p(np.array([plan.duration]))[0] == pytest.approx(400.0, abs=1e-9)


def test_start_zone_meets_its_boundary_conditions():
    lim = Limits(10.0, 10.0, 1.0, zone_jerk=False)
    T, c = start_zone(3.0, 12.0, 4.0, 20.0, lim, jerk_ref=2.0)
    p = np.polynomial.Polynomial(c)
    assert p.deriv(1)(0) == pytest.approx(12.0) and p.deriv(2)(0) == pytest.approx(4.0)
    assert p.deriv(1)(T) == pytest.approx(20.0) and p.deriv(2)(T) == pytest.approx(0.0, abs=1e-9)


def test_start_zone_extremes_are_exact():
    """The limits of a mid-zone start are checked at the exact extremes, not on a grid."""
    rng = np.random.default_rng(7)
    tau = np.linspace(0.0, 1.0, 20001)
    for _ in range(300):
        v0, v1 = rng.uniform(0, 100, 2)
        a0 = float(rng.uniform(-200, 200))
        T = rng.uniform(0.01, 5.0, 3)
        v_min, v_max, a_min, a_max, j_max = _start_zone_extremes(v0, a0, v1, T)
        for k, Tk in enumerate(T):
            h = Tk * ((v0 + v1) / 2 + a0 * Tk / 12)
            c = coefficients(h, Tk, v0, v1, a0)
            v, a, j = (horner(np.broadcast_to(derivative_coefficients(c, m), (tau.size, 6 - m)),
                              tau * Tk) for m in (1, 2, 3))
            scale = abs(v0) + abs(v1) + abs(a0) * Tk
            assert v_min[k] == pytest.approx(v.min(), abs=1e-6 * scale)
            assert v_max[k] == pytest.approx(v.max(), abs=1e-6 * scale)
            assert a_min[k] <= a.min() + 1e-9 * scale and a_max[k] >= a.max() - 1e-9 * scale
            assert a_min[k] == pytest.approx(a.min(), abs=1e-6 * scale / Tk)
            assert a_max[k] == pytest.approx(a.max(), abs=1e-6 * scale / Tk)
            assert j_max[k] == pytest.approx(np.abs(j).max(), rel=1e-9)


def test_taylor_shift_is_the_same_polynomial():
    c = np.array([1.0, -2.0, 0.5, 3.0, -1.0, 0.25])
    s = shift(c, 0.7)
    x = np.linspace(0, 2, 11)
    assert np.allclose(np.polynomial.Polynomial(s)(x), np.polynomial.Polynomial(c)(x + 0.7))


# -- look-ahead ---------------------------------------------------------------------------------

@pytest.mark.parametrize("profile", PROFILES)
def test_junction_caps_are_never_overshot(profile):
    lim = Limits(50.0, 40.0, 800.0)
    secs = [SpeedSection(L, F, lim, profile) for L, F in ((5.0, 80.0), (40.0, 60.0), (2.0, 60.0),
                                                          (100.0, 30.0))]
    caps = np.array([0.0, 50.0, 10.0, 25.0, 0.0])
    plan = plan_motion(secs, caps)
    times = plan.section_times()
    for k in range(1, 4):
        assert plan.profile(np.array([times[k, 0]]), 1)[0] <= caps[k] + 1e-9


def test_a_hundred_thousand_short_moves_plan_in_seconds():
    lim = Limits(100.0, 100.0, 1000.0)
    secs = [SpeedSection(1.0, 30.0, lim)] * 100_000
    caps = np.full(100_001, 30.0)
    plan = plan_motion(secs, caps)
    assert plan.profile(np.array([plan.duration]))[0] == pytest.approx(1.0)
    assert len(np.unique(plan.profile.section)) == 100_000


# -- seeded random sweeps -----------------------------------------------------------------------

def trapezoid_time(L, v0, v1, A, D, F):
    """The least time [s] over ``L`` from speed ``v0`` to ``v1`` under acceleration ``A``,
    deceleration ``D`` and speed ``F`` (no jerk limit; docs/motion.md's short-move peak
    Vx^2 = (2 A D L + D v0^2 + A v1^2) / (A + D) where the feed is not reached)."""
    peak = min(F, math.sqrt((2 * A * D * L + D * v0 * v0 + A * v1 * v1) / (A + D)))
    up, down = (peak * peak - v0 * v0) / (2 * A), (peak * peak - v1 * v1) / (2 * D)
    return (peak - v0) / A + (peak - v1) / D + (L - up - down) / peak


def least_time(secs, caps, speed):
    """A reference for the look-ahead, by hand: the time-optimal motion through sections of
    ``speed`` limits [mm/s] (one per section), each section's ACCEL / DECEL and the junction
    caps, without a jerk limit. Junction speeds: the caps and both sides' speed limits, then
    what accelerating from the start (forward) and braking to the end (backward) allow; each
    section then runs its least time between them. No plan under the same limits is faster."""
    n = len(secs)
    u = np.array([0.0] + [min(caps[k], speed[k - 1], speed[k]) for k in range(1, n)] + [0.0])
    for k in range(1, n + 1):
        u[k] = min(u[k], math.sqrt(u[k - 1] ** 2 + 2 * secs[k - 1].limits.accel * secs[k - 1].length))
    for k in range(n - 1, -1, -1):
        u[k] = min(u[k], math.sqrt(u[k + 1] ** 2 + 2 * secs[k].limits.decel * secs[k].length))
    return sum(trapezoid_time(s.length, u[k], u[k + 1], s.limits.accel, s.limits.decel, speed[k])
               for k, s in enumerate(secs))


def zone_time_length(dv, lim, profile, up=True):
    """Duration [s] and length over dv [mm] of one speed change from rest to ``dv`` (or back)
    by each profile's documented law (docs/motion.md): the trapezoid's dv / A; the quintic
    zone T = max(2 dv / (k A), sqrt(6 dv / J)), h = T dv / 2; the S-curve's jerk-limited ramp
    to zero acceleration, T = dv / A + A / J (or 2 sqrt(dv / J) where A is not reached)."""
    a = lim.accel if up else lim.decel
    if profile == "trapezoid":
        T = dv / a
    elif profile == "quintic":
        T = max(2 * dv / ((lim.k1 if up else lim.k2) * a), math.sqrt(6 * dv / lim.jerk))
    else:
        T = dv / a + a / lim.jerk if dv >= a * a / lim.jerk else 2 * math.sqrt(dv / lim.jerk)
    return T, T * dv / 2


def rest_to_rest_time(sec, profile):
    """An upper bound, by hand: the time [s] of the section alone from rest to rest by the
    profile's own zones, to the highest peak (at most the feed) whose two zones fit (by
    bisection). Stopping at every junction is a plan the look-ahead never needs to be slower
    than."""
    def fits(vp):
        return sum(zone_time_length(vp, sec.limits, profile, up)[1] for up in (True, False))

    lo, hi = 0.0, sec.feed
    if fits(hi) > sec.length:
        for _ in range(200):
            lo, hi = ((lo + hi) / 2, hi) if fits((lo + hi) / 2) <= sec.length else (lo, (lo + hi) / 2)
    vp = lo if fits(hi) > sec.length else hi
    (t1, h1), (t2, h2) = (zone_time_length(vp, sec.limits, profile, up) for up in (True, False))
    return t1 + t2 + (sec.length - h1 - h2) / vp



def random_case(rng, profile, with_changes=True):
    n = int(rng.integers(1, 5))
    secs = []
    for _ in range(n):
        lim = Limits(float(rng.uniform(5, 200)), float(rng.uniform(5, 200)),
                     float(rng.uniform(50, 5000)))
        secs.append(SpeedSection(float(rng.choice([rng.uniform(0.05, 5), rng.uniform(5, 300)])),
                                 float(rng.uniform(1, 100)), lim, profile,
                                 follows_feed_changes=bool(rng.random() < 0.8)))
    caps = np.concatenate([[0.0], rng.uniform(0, 60, n - 1) * (rng.random(n - 1) < 0.7), [0.0]])
    plan0 = plan_motion(secs, caps)
    changes = [TimedFeed(float(rng.uniform(0, plan0.duration)), float(rng.uniform(1, 100)))
               for _ in range(int(rng.integers(0, 4)))]
    return secs, caps, changes if with_changes else []


def check_invariants(secs, caps, changes, profile):
    plan = plan_motion(secs, caps, changes)
    p = plan.profile
    assert np.all(np.isfinite(p.coeffs)) and np.all(np.isfinite(p.breaks))
    T = np.diff(p.breaks)
    assert np.all(T >= 0)
    # every section ends exactly at its length, the motion at rest
    ends = horner(p.coeffs, T)
    last = np.r_[p.section[1:] != p.section[:-1], True]
    lengths = np.array([s.length for s in secs])
    moving = np.array([s.length > 0 for s in secs])
    assert np.allclose(ends[last], lengths[p.section[last]], atol=1e-9, rtol=0)
    assert set(p.section[last]) == set(np.flatnonzero(moving))
    v_end = p(np.array([p.duration]), 1)[0]
    assert abs(v_end) < 1e-9
    # continuity of position inside sections, of speed everywhere (and acceleration)
    starts = p.coeffs[1:, 0]
    same = p.section[1:] == p.section[:-1]
    assert np.allclose(ends[:-1][same], starts[same], atol=1e-9)
    dv = np.polynomial.polynomial.polyder(p.coeffs.T).T
    v_ends, v_starts = horner(dv, T)[:-1], dv[1:, 0]
    # 1e-6 mm/s: ruckig's brake phase (a start that would undershoot speed 0) meets its main
    # profile to a few 1e-7 mm/s in rare cases (seen once in 10 000 scurve cases)
    assert np.allclose(v_ends, v_starts, atol=1e-6)
    acc = np.polynomial.polynomial.polyder(p.coeffs.T, 2).T
    a_ends, a_starts = horner(acc, T)[:-1], acc[1:, 0]
    if profile != "trapezoid":
        assert np.allclose(a_ends, a_starts, atol=1e-6 * max(s.limits.accel for s in secs))
    # dense samples: speed >= 0, within the feeds, acceleration within the limits
    t = np.linspace(0, p.duration, 4001)
    v, a = p(t, 1), p(t, 2)
    assert np.all(np.isfinite(v)) and np.all(np.isfinite(a))
    assert v.min() >= -1e-7
    feeds = [s.feed for s in secs] + [c.feed for c in changes]
    assert v.max() <= max(feeds) * (1 + 1e-9) + 1e-9
    sec_t = p.section[p.piece(t)]
    amax = np.array([s.limits.accel for s in secs])[sec_t]
    dmax = np.array([s.limits.decel for s in secs])[sec_t]
    assert np.all(a <= amax * (1 + 1e-6) + 1e-9) and np.all(a >= -dmax * (1 + 1e-6) - 1e-9)
    if profile != "trapezoid":      # jerk within JERK: the S-curve's and the quintic zones'
        jmax = np.array([s.limits.jerk for s in secs])[sec_t]
        assert np.all(np.abs(p(t, 3)) <= jmax * (1 + 1e-6) + 1e-9)
    # the speed after a change never exceeds the larger of the feeds before and after it
    if not changes:
        per_section = np.array([s.feed for s in secs])[sec_t]
        assert np.all(v <= per_section * (1 + 1e-9) + 1e-9)
    # junction caps
    times = plan.section_times()
    for k in range(1, len(secs)):
        if moving[k] and moving[k - 1]:
            assert p(np.array([times[k, 0]]), 1)[0] <= caps[k] + 1e-7
    # no faster than the time-optimal motion under the same limits (the feeds in force: with
    # changes, any of them); the trapezoid, with no jerk limit, is that motion
    speed = [s.feed for s in secs] if not changes else [max(feeds)] * len(secs)
    optimum = least_time(secs, caps, speed)
    assert plan.duration >= optimum * (1 - 1e-9)
    if not changes:
        # and no slower than stopping at every junction by the profile's own zones
        assert plan.duration <= sum(rest_to_rest_time(s, profile) for s in secs) * (1 + 1e-9)
        if profile == "trapezoid":
            assert plan.duration == pytest.approx(optimum, rel=1e-9)
        # a section long enough for both of its zones from rest to its feed reaches the feed
        for k, s in enumerate(secs):
            zones = sum(zone_time_length(s.feed, s.limits, profile, up)[1] for up in (True, False))
            if s.length >= 2 * zones:
                fine = np.linspace(times[k, 0], times[k, 1], 2001)
                assert p(fine, 1).max() >= s.feed * (1 - 1e-9), (k, s)
    return plan


@pytest.mark.parametrize("profile", PROFILES)
def test_random_sweep(profile, sweep_count):
    """Single and multi-section motions with random junction caps, without feed changes."""
    rng = np.random.default_rng({"trapezoid": 1, "quintic": 2, "scurve": 3}[profile])
    for _ in range(sweep_count):
        check_invariants(*random_case(rng, profile, with_changes=False), profile)


@pytest.mark.parametrize("profile", PROFILES)
def test_random_sweep_with_feed_changes(profile, sweep_count):
    """Up to three feed changes at random times, anywhere: in zones, cruises, before junctions."""
    rng = np.random.default_rng({"trapezoid": 11, "quintic": 12, "scurve": 13}[profile])
    for _ in range(sweep_count):
        check_invariants(*random_case(rng, profile), profile)


def test_profile_checks_its_shape():
    with pytest.raises(ValueError):
        Profile(np.zeros(3), np.zeros((1, 6)), np.zeros(1, int))


#: Found by the seeded sweep of test_smoothness (seed 2026, program 1377) on a branch that
#: made the quintic's zones shorter: after two timed feed changes within one capped cruise (a
#: corner path passed at its 56.5 mm/s cap, the feed lowered to 78 and raised to 183 mm/s),
#: the corner path's section ends 1.38e-6 mm short of its length, so the stream's position
#: steps by that much at the junction and the sampled TCP jerk there reads 1.0-1.5 JERK
#: depending on the cycle (0.99 at 1 ms, 1.06 at 0.995 ms, 1.54 at 0.5 ms). Either change
#: alone lands to 6e-14 mm. The cause: replanned from the second change at the cap, the
#: quintic's peak equalled the exit speed up to rounding, so no final zone was planned, but
#: the length of that (1e-12 mm/s, 1e-8 s, sqrt-of-jerk) zone was still taken off the cruise.
LANDING_PROGRAM = """TOOL 1 = (5.697, 4.703, -2.427, 18.733)
TOOL 1
ACCEL 1451.3
DECEL 1469.7
SPEED 169.488
JERK 19547
PROFILE quintic
START (280, 0, 50, 0)
MOVL (198.684, 128.507, 111.610, 0.000) ZONE=10.38
SPLINE (230.765, 106.031, 81.558, 0.000) (243.614, 69.599, 51.505, 0.000) (263.934, 38.588, 21.453, 0.000) ZONE=9.60
MOVL (197.404, -250.745, 114.536, 0.000) ZONE=16.79
SPEED 78.083 AT 2.178 s
SPEED 183.454 AT 2.414 s
"""


@pytest.mark.parametrize("profile", PROFILES)
def test_a_raised_feed_lifts_the_junctions_of_tangent_pieces(profile):
    """A chain of lines through ZONE 5 corner paths at SPEED 30, the feed raised to 90 at
    1 s: every junction after 1.5 s is passed above 33 mm/s (the corners' parts as fast as
    their geometry lets them; each was held at the feed written before, 30 mm/s, when the
    junction speeds included the feeds), and every row stays within every limit."""
    import sys

    from scaractl.kinematics.robot import default_robot
    from scaractl.lang import compile_program
    from scaractl.motion.planned import build
    from scaractl.motion.sampler import sample_all

    sys.path.insert(0, __file__.rsplit("/", 1)[0])
    from limits import stream_ratios

    robot = default_robot()
    text = ("SPEED 30\nZONE 5\nSTART (250, -100, 50, 0)\nMOVL (300, -100, 50, 0)\n"
            "MOVL (300, -50, 50, 0)\nMOVL (350, -50, 50, 0)\nMOVL (350, 0, 50, 0)\n"
            "MOVL (300, 0, 50, 0)\nMOVL (300, 50, 50, 0)\nMOVL (250, 50, 50, 0)\n"
            "SPEED 90 AT 1.0 s\n")
    traj = build(compile_program(text, robot), robot, profile=profile, cycle=0.001)
    starts = traj.plan.section_times()[:, 0]
    after = starts[starts > 1.5]
    speeds = traj.plan.profile(after, 1)
    assert len(after) >= 10 and np.min(speeds) > 33.0, np.min(speeds)
    trapezoid = profile == "trapezoid"
    for name, value in stream_ratios(traj, sample_all(traj), robot).items():
        if not (trapezoid and "jerk" in name):
            assert value <= 1.05, (name, value)


def test_every_section_ends_at_its_length_after_two_feed_changes_in_one_cruise():
    from scaractl.lang import compile_program
    from scaractl.motion.planned import build

    traj = build(compile_program(LANDING_PROGRAM, path="<landing>"), profile="quintic")
    profile = traj.plan.profile
    for k, section in enumerate(traj.plan.sections):
        mine = np.flatnonzero(profile.section == k)
        if not mine.size:
            continue
        last = mine[-1]
        T = profile.breaks[last + 1] - profile.breaks[last]
        end = horner(profile.coeffs[last][None], np.array([T]))[0]
        assert abs(end - section.length) <= 1e-9, (k, end - section.length)
