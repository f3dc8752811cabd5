"""Speed ladders: a Cartesian piece that starts or ends slow (at rest, or into a corner path)
runs on rungs whose caps rise with the speed, each with the tangential acceleration that its
own speed and stretch of path leave (``scaractl/motion/limits.py``: ``ladder``), and the
trapezoid, whose acceleration steps by design, takes its path limits without jerk terms.
Where the joints bind, the trapezoid plans under its limits point by point instead
(``scaractl/motion/profiles/pointwise.py``, ``tests/test_pointwise.py``); it keeps its
ladders under a SHAPER (a shaped motion mixes the plan's states at several times: one box a
part), which is how the trapezoid's ladder is tested here.

Judged by duration against TOPP-RA (the time optimum under the joints' speed and acceleration
limits on the same path) and against the same programs with one cap a piece (the ladder
switched off), and by the sampled limits on every row.
"""

import math
import numpy as np
import pytest

from limits import stream_ratios
from scaractl.kinematics.robot import default_robot
from scaractl.lang import compile_program
from scaractl.motion import limits
from scaractl.motion.planned import build
from scaractl.motion.sampler import sample_all

ROBOT = default_robot()
PROFILES = ("quintic", "scurve", "trapezoid")
#: Cartesian limits so high that only the joints bind (as ``bench --toppra``).
FAST = "SPEED 5000\nACCEL 100000\nDECEL 100000\nJERK 10000000\n"
#: The paths of ``bench --toppra`` and a long diagonal across the work area, and on main
#: before the ladders (one cap a piece, the trapezoid with jerk terms) each profile's duration
#: over TOPP-RA's (quintic, scurve, trapezoid).
PATHS = {
    "line": ("START (250, -150, 50, 0)\nMOVL (250, 150, 50, 0)\n", (2.55, 1.96, 1.86)),
    "stretched": ("START (399, -15, 50, 0)\nMOVL (399, 15, 50, 0)\n", (4.53, 3.43, 3.29)),
    "base": ("START (166, -60, 50, 0)\nMOVL (166, 60, 50, 0)\n", (2.08, 1.71, 1.51)),
    "arc": ("START (360, 0, 50, 0)\nMOVC (280, 80, 50, 0) (200, 0, 50, 0)\n", (3.15, 2.47, 2.42)),
    "square": ("ZONE 10\nSTART (250, -50, 50, 0)\nMOVL (350, -50, 50, 0)\nMOVL (350, 50, 50, 0)\n"
               "MOVL (250, 50, 50, 0)\nMOVL (250, -50, 50, 0)\n", (2.72, 2.50, 2.28)),
    "diagonal": ("START (150, -300, 50, 0)\nMOVL (300, 250, 50, 0)\n", (7.60, 7.29, 7.20)),
}
#: What the trapezoid keeps to against TOPP-RA now (measured: 1.005, 1.016, 1.006, 1.006,
#: 1.024, 1.021), 1 % above: planned point by point, it is the time optimum but for the 1 %
#: of each joint's acceleration it keeps back (ACCEL_SHARE) and the corner paths' grid.
TRAPEZOID_WITHIN = {"line": 1.015, "stretched": 1.03, "base": 1.015, "arc": 1.015,
                    "square": 1.035, "diagonal": 1.03}
#: A shaper that keeps the trapezoid on its ladders (its plan is taken before shaping).
SHAPED = "SHAPER zv 50\n"


def _laddered_trapezoid(text: str):
    """The trapezoid's unshaped plan of ``text`` under :data:`SHAPED`: on its ladders."""
    from scaractl.motion.pieces.builder import build_growing

    return build_growing(compile_program(SHAPED + FAST + text, path="laddered.scr"),
                         profile="trapezoid")[0]
#: What the S-curve keeps to (measured: 1.44, 2.57, 1.46, 1.75, 2.25, 2.03), 2 % above: its
#: speed bands (19: higher limits at lower speeds within each part), the shares of the
#: joints' jerk each piece takes for its cruise and coupling (the fastest of BANDED_SHARES)
#: and its cap's 0.9 of the acceleration (with 10 bands, one pair and 0.6: 1.53, 2.68, 1.47,
#: 1.83, 2.29, 2.12; without bands 1.85, 3.17, 1.71, 2.12, 2.46, 2.57).
SCURVE_WITHIN = {"line": 1.47, "stretched": 2.62, "base": 1.49, "arc": 1.79, "square": 2.30,
                 "diagonal": 2.07}
#: What the quintic keeps to (measured: 1.82, 3.20, 1.80, 2.04, 2.54, 2.67), 2 % above: each
#: laddered piece whose joints bind takes the shares of their jerk (QUINTIC_SHARES) that plan
#: it fastest (with one pair: 1.92, 3.43, 1.80, 2.29, 2.58, 2.79).
QUINTIC_WITHIN = {"line": 1.85, "stretched": 3.26, "base": 1.83, "arc": 2.08, "square": 2.59,
                  "diagonal": 2.72}


@pytest.fixture(scope="module")
def against_toppra():
    pytest.importorskip("toppra")
    from scaractl.bench.topp import toppra_result

    out = {}
    for name, (text, _) in PATHS.items():
        program = compile_program(FAST + text, path=f"{name}.scr")
        ours = {p: build(program, profile=p) for p in PROFILES}
        out[name] = {p: t.duration / toppra_result(ours["quintic"]).duration
                     for p, t in ours.items()}
    return out


@pytest.mark.parametrize("name", PATHS)
def test_every_profile_is_faster_than_one_cap_a_piece_and_the_trapezoid_near_toppra(
        against_toppra, name):
    ratios = against_toppra[name]
    for profile, before in zip(PROFILES, PATHS[name][1]):
        assert ratios[profile] <= before * 1.005, (profile, ratios[profile], before)
        if profile == "trapezoid":
            assert ratios[profile] <= 0.75 * before
        elif name not in ("base", "square"):   # there one cap is already the jerk's best
            assert ratios[profile] <= 0.95 * before, (profile, ratios[profile], before)
    assert ratios["trapezoid"] <= TRAPEZOID_WITHIN[name]
    assert ratios["scurve"] <= SCURVE_WITHIN[name]
    assert ratios["quintic"] <= QUINTIC_WITHIN[name]
    assert min(ratios.values()) >= 1.0          # TOPP-RA is a lower bound for every profile


def _with_the_first_pair(monkeypatch, name: str, profile: str, pairs: str):
    """The plans of path ``name`` under ``profile``: as it chooses its shares of the joints'
    jerk, and with the first pair of ``pairs`` (a constant of scaractl.motion.limits) alone;
    the first never slower."""
    from scaractl.motion import limits

    program = compile_program(FAST + PATHS[name][0], path=f"{name}.scr")
    chosen = build(program, profile=profile)
    monkeypatch.setattr(limits, pairs, getattr(limits, pairs)[:1])
    first = build(program, profile=profile)
    assert chosen.duration <= first.duration * (1 + 1e-9), (chosen.duration, first.duration)
    return chosen, first


@pytest.mark.parametrize("name", PATHS)
def test_the_s_curves_pieces_take_the_fastest_shares_of_the_joints_jerk(monkeypatch, name):
    """Where the joints bind, an S-curve piece tries each pair of shares of the joints' jerk
    for its cruise and its coupling (BANDED_SHARES) and takes the fastest: never slower
    than the first pair alone (each piece's choice is its rest-to-rest time; these paths
    gain 1-6 %), and on the line the pair with the coupling's larger share. (On their own
    limits: the sweep, which plans these paths' pieces from rest to rest, is kept off.)"""
    from scaractl.motion.pieces import rating

    monkeypatch.setattr(rating, "SWEEP_GAIN", math.inf)
    chosen, first = _with_the_first_pair(monkeypatch, name, "scurve", "BANDED_SHARES")
    if name == "line":
        assert chosen.duration <= 0.96 * first.duration
        (section,) = chosen.plan.sections
        assert section.limits.accel > first.plan.sections[0].limits.accel


@pytest.mark.parametrize("name", PATHS)
def test_the_quintics_laddered_pieces_take_the_fastest_shares_of_the_joints_jerk(monkeypatch,
                                                                                name):
    """Where the joints bind, a quintic piece on a speed ladder tries each pair of shares of
    the joints' jerk (QUINTIC_SHARES), each with its own ladder timed by the zones' law over
    its parts, and takes the fastest: never slower than the first pair alone (these paths
    gain up to 11 %), and the arc (its cap set by j1's jerk) at least 10 % faster, its zones
    accelerating harder (the pair that gives the coupling 0.5). (On their own limits: the
    zones at points, which plan these paths' pieces from rest to rest, are kept off.)"""
    from scaractl.motion.pieces import rating

    monkeypatch.setattr(rating, "SWEEP_GAIN", math.inf)
    chosen, first = _with_the_first_pair(monkeypatch, name, "quintic", "QUINTIC_SHARES")
    if name == "arc":
        assert chosen.duration <= 0.9 * first.duration, (chosen.duration, first.duration)
        assert min(s.limits.accel for s in chosen.plan.sections) > min(
            s.limits.accel for s in first.plan.sections)


def test_a_line_between_cut_corners_brakes_for_their_slowest_part(monkeypatch):
    """The square's third side (at the trapezoid, on its ladders): its ends' speeds are what the corner paths'
    parts let it be, each part's cap reached from there at the parts' A_t (before it) or D_t
    (after it), min over the parts of sqrt(cap^2 + 2 sum(A_t L)) by hand from the plan's
    sections; far below the cap of the corner's part next to it (its outer part is fast: the
    corner slows towards its middle), which is what the line was given before, so that it
    cruised at a single cap and braked for the corner at the D_t of that cap all along."""
    from scaractl.motion.pieces.rating import Rating

    seen = []
    slow_ends = Rating.slow_ends
    monkeypatch.setattr(Rating, "slow_ends",
                        lambda self, pieces, before: seen.append(
                            (pieces, out := slow_ends(self, pieces, before))) or out)
    traj = _laddered_trapezoid(PATHS["square"][0])
    pieces, ends = seen[-1]
    side = next(p for p in pieces if p.move == 2 and not p.corner)
    k = pieces.index(side)
    by_piece = dict(zip(map(id, traj.pieces), traj.plan.sections))
    for step, speed in ((-1, ends[id(side)][0]), (1, ends[id(side)][1])):
        parts, j = [], k + step
        while pieces[j].corner:
            parts.append(by_piece[id(pieces[j])])
            j += step
        assert len(parts) > 10                    # the corner cut finely
        room = np.cumsum([0.0] + [2 * (s.limits.decel if step > 0 else s.limits.accel) * s.length
                                  for s in parts[:-1]])
        caps = np.array([s.speed_cap for s in parts])
        assert speed == pytest.approx(np.min(np.sqrt(caps ** 2 + room)), rel=1e-12)
        assert speed < 0.7 * caps[0]


@pytest.mark.parametrize("sign", [1.0, -1.0])
def test_a_joints_curvature_term_takes_from_the_side_it_works_with(sign):
    """j1 at 2 deg/mm along the path and y_ss = 3 sign deg/mm^2 (with y_s's sign: speeding up
    adds to the curvature's y_ss v^2; against it: slowing down does). Over every speed up to
    v and every tangential acceleration in [-D_t, A_t], j1's acceleration 2 a + 3 sign v^2
    stays within A exactly when A_t = (A - 3 v^2) / 2 on the side it works with and A / 2 on
    the other."""
    A = ROBOT.joint_accel[0]
    one = lambda *x: np.array(x, dtype=float)[:, None]          # noqa: E731 - (5, 1)
    budget = limits._Budget(ROBOT, one(1, 2, 0, 0, 0), one(0, 3, 0, 0, 0), one(0, 0, 0, 0, 0),
                            one(3 * sign, 0, 0, 0), np.zeros(1, int), np.zeros(1, int),
                            np.array([1e12]), np.array([1e12]), np.array([np.inf]),
                            np.array([limits.F_COUPLE]))
    v = 0.5 * np.sqrt(A / 3)
    a_t, d_t = budget.point_tangential(v)
    worked, free = (A - 3 * v * v) / 2, A / 2
    assert (a_t[0], d_t[0]) == pytest.approx((worked, free) if sign > 0 else (free, worked),
                                             rel=1e-12)
    # the box's corners: the extremes of 2 a + 3 sign x over a in [-D_t, A_t], x in [0, v^2]
    corners = [2 * a + 3 * sign * x for a in (-d_t[0], a_t[0]) for x in (0.0, v * v)]
    assert max(abs(c) for c in corners) == pytest.approx(A, rel=1e-12)


def test_the_rungs_by_hand():
    """The 300 mm line from rest (the trapezoid on its ladders): the first rungs' caps are c sqrt(k / K) (K = 8 for the
    trapezoid), each rung is as long as its speed change takes at its own tangential
    acceleration, so the plan reaches each cap where its rung ends (within 2 %: the rung's
    length is taken on the ladder's points, its limits on the part's own), and that
    acceleration falls with the speed, from far above what one cap for the whole line leaves
    the S-curve and the quintic (2 061 mm/s^2 at 606 mm/s: the j2 acceleration's share)."""
    traj = _laddered_trapezoid(PATHS["line"][0])
    sections, times = traj.plan.sections, traj.plan.section_times()
    K = limits.RUNGS["trapezoid"]
    caps = np.array([s.speed_cap for s in sections])
    accel = np.array([s.limits.accel for s in sections])
    rising = int(np.argmax(np.diff(caps) <= 0))             # the rungs up to the first top
    assert rising >= K - 1
    c = caps[K - 1]                         # the K-th level: the top c
    assert np.allclose(caps[:K - 1], c * np.sqrt(np.arange(1, K) / K), rtol=1e-12)
    v_end = traj.plan.profile(times[:rising, 1] - 1e-9, 1)
    assert np.allclose(v_end, caps[:rising], rtol=0.02)
    # j1's and j2's curvature terms work against speeding up on the first rungs, so there
    # the bound is A / |y_s|, which follows the path (j1 needs more per mm at the start), not
    # the speed; from the second rung on the curvature takes its share and the bound falls
    assert np.all(np.diff(accel[1:rising]) < 0)
    assert min(accel[:2]) > 4.0 * 2061.0
    for s in sections[:rising]:              # each as long as its change takes
        assert s.length > 0


def _random_program(rng) -> str:
    """1-4 lines and arcs at random places in the work area, at ZONE 0 or 5, fast limits or
    the robot's defaults at a random feed."""
    limits_text = FAST if rng.random() < 0.6 else f"SPEED {rng.choice([50, 200, 800])}\n"
    text = limits_text + f"ZONE {rng.choice([0, 0, 5])}\n"
    while True:
        r, a = rng.uniform(180, 380), rng.uniform(-1.0, 1.0)
        points = [(r * np.cos(a), r * np.sin(a))]
        moves = []
        for _ in range(int(rng.integers(1, 5))):
            r, a = rng.uniform(180, 380), rng.uniform(-1.0, 1.0)
            x, y = r * np.cos(a), r * np.sin(a)
            if rng.random() < 0.3:
                (px, py), mid = points[-1], rng.uniform(-25, 25, 2)
                moves.append(f"MOVC ({(px + x) / 2 + mid[0]:.3f}, {(py + y) / 2 + mid[1]:.3f}, "
                             f"50, 0) ({x:.3f}, {y:.3f}, 50, 0)")
            else:
                moves.append(f"MOVL ({x:.3f}, {y:.3f}, 50, 0)")
            points.append((x, y))
        body = f"START ({points[0][0]:.3f}, {points[0][1]:.3f}, 50, 0)\n" + "\n".join(moves) + "\n"
        try:
            compile_program(text + body, ROBOT)
            build(compile_program(text + body, ROBOT), ROBOT)
        except Exception:              # off the work area or through the stretched arm: again
            continue
        return text + body


def test_a_ladder_is_never_slower_than_one_cap_and_keeps_every_limit_on_every_row(monkeypatch):
    """Seeded sweep: 60 programs, each profile, with ladders (the trapezoid: its limits at
    points) against the same with one cap a piece (``RUNGS`` empty, no limits at points):
    never more than 1 % slower (the ladder is chosen by an estimate: over 780 programs x
    profiles the worst was 0.5 % slower, 1 case in 780; the median 3-18 % faster; at points
    the trapezoid keeps 1 % of each joint's acceleration back), faster by more than 1 % on
    most; the first 15 also sampled at 1 ms, every TCP and joint figure within 1.05 of its
    limit (jerk not for the trapezoid), the end exact."""
    from scaractl.motion.pieces.rating import Rating

    rng = np.random.default_rng(26)
    programs = [_random_program(rng) for _ in range(60)]
    laddered = {}
    for k, text in enumerate(programs):
        program = compile_program(text, ROBOT)
        for profile in PROFILES:
            traj = build(program, ROBOT, profile=profile)
            laddered[k, profile] = traj.duration
            if k < 15:
                cols = sample_all(traj)
                for name, value in stream_ratios(traj, cols, ROBOT).items():
                    if profile != "trapezoid" or "jerk" not in name:
                        assert value <= 1.05, (text, profile, name, value)
                assert np.abs(cols["x"][-1] - traj.program.moves[-1].target.values[0]) < 1e-9
    monkeypatch.setattr(limits, "RUNGS", {})
    monkeypatch.setattr(Rating, "pointwise", lambda self, run, batch: None)
    faster = 0
    for k, text in enumerate(programs):
        program = compile_program(text, ROBOT)
        for profile in PROFILES:
            single = build(program, ROBOT, profile=profile).duration
            assert laddered[k, profile] <= single * 1.01, (text, profile)
            faster += laddered[k, profile] < single * 0.99
    assert faster >= 40          # and faster by more than 1 % on many
