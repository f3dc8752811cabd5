"""Smooth at the tool and at the motors: what a drive sees on every row.

Each case is judged by the sampled stream, as a drive would see it: the TCP's acceleration
and jerk (second and third differences of x, y, z) against ACCEL / DECEL and JERK on the rows
of Cartesian moves, every joint's speed, acceleration and jerk against the robot file's
limits on all rows, at 1 ms and 4 ms. The figures in the docstrings are main's before this
work, measured the same way.
"""

import numpy as np
import pytest

from limits import stream_ratios
from scaractl.errors import ProgramError
from scaractl.kinematics.robot import default_robot
from scaractl.kinematics.scara import forward
from scaractl.lang import compile_program
from scaractl.motion.sampler import sample_all
from scaractl.motion.pieces import SPLINE, TIMED
from scaractl.motion.planned import build

ROBOT = default_robot()
CYCLES = (0.001, 0.004)
#: A sampled figure may exceed its limit by this factor (the issue's measure).
SLACK = 1.05


def run(text: str, cycle: float):
    traj = build(compile_program(text, path="t.scr"), cycle=cycle)
    cols = sample_all(traj)
    return traj, cols, stream_ratios(traj, cols, ROBOT)


def assert_within(ratios: dict, jerk: bool = True) -> None:
    for name, value in ratios.items():
        if jerk or "jerk" not in name:
            assert value <= SLACK, (name, value)


def poses(cols):
    return np.column_stack([cols[c] for c in ("x", "y", "z", "phi")])


def joints(cols):
    return np.column_stack([cols[c] for c in ("j1", "j2", "j3", "j4")])


SQUARE = """JERK 50000
ACCEL 500
DECEL 500
SPEED 80
ZONE 10
START (250, -50, 50, 0)
MOVL (350, -50, 50, 0)
MOVL (350, 50, 50, 0)
MOVL (250, 50, 50, 0)
MOVL (250, -50, 50, 0) ZONE=0
"""

STADIUM = """JERK 50000
ACCEL 500
DECEL 500
SPEED 100
START (250, -50, 50, 0)
MOVL (330, -50, 50, 0)
MOVC (380, 0, 50, 0) (330, 50, 50, 0)
MOVL (250, 50, 50, 0)
MOVC (200, 0, 50, 0) (250, -50, 50, 0)
"""


@pytest.mark.parametrize("cycle", CYCLES)
def test_square_at_zone_10_is_smooth_at_the_tool_and_the_motors(cycle):
    """Before: TCP jerk 369 000 mm/s^3 at 1 ms (7.4 JERK), the worst joint's jerk 11.5x its
    limit: the circular fillet switched its curvature 1 / ZONE on in one cycle."""
    traj, cols, ratios = run(SQUARE, cycle)
    assert_within(ratios)
    assert sum(p.kind == SPLINE for p in traj.pieces) == 3          # three corner paths
    corner_rows = np.hypot(cols["x"] - 350, cols["y"] + 50) < 10
    assert cols["v"][corner_rows].min() > 20                        # passed, not stopped


def circumcircle(a, b, c):
    """The circle through three points (a MOVC's start, via and end) by the circumcentre
    formula: its centre, radius [mm] and unit normal (the test's own reference, not the
    planner's Arc). With u = b - a, w = c - a, n = u x w:
    centre = a + ((|u|^2 w - |w|^2 u) x n) / (2 |n|^2)."""
    a, b, c = (np.asarray(p, float)[:3] for p in (a, b, c))
    u, w = b - a, c - a
    n = np.cross(u, w)
    centre = a + np.cross(u @ u * w - w @ w * u, n) / (2.0 * (n @ n))
    return centre, float(np.linalg.norm(a - centre)), n / np.linalg.norm(n)


#: The stadium's junctions: (move before, move after); each joins a line and a half circle of
#: radius 50 mm (its MOVC's points), so the curvature steps by 1 / 50 mm there.
STADIUM_ARCS = [((330, -50, 50), (380, 0, 50), (330, 50, 50)),
                ((250, 50, 50), (200, 0, 50), (250, -50, 50))]
STADIUM_JUNCTIONS = [(0, 1), (1, 2), (2, 3)]


def junction_rows(cols, before: int, after: int) -> tuple[int, int]:
    """The last row of move ``before`` and the first of move ``after``: the two rows either
    side of the junction, each within one cycle of it."""
    seg = cols["segment"]
    i = int(np.flatnonzero(seg == before)[-1])
    assert seg[i + 1] == after
    return i, i + 1


@pytest.mark.parametrize("cycle", CYCLES)
def test_stadium_line_arc_junctions_are_capped_without_a_transition(cycle):
    """Before: TCP jerk 132 438 mm/s^3 at 1 ms (2.6 JERK): v^2 / R switched on where each
    line meets its tangent half circle. With TOLERANCE 0 (no transition) the junction speed
    keeps v^2 dk within JERK Ts / 2: with dk = 1 / R the speed at the junction is
    sqrt(JERK Ts R / 2), by hand 35.355 mm/s at 1 ms, 70.711 at 4 ms (R = 50 mm from the
    MOVC's points, JERK 50 000 mm/s^3), below the feed of 100 mm/s, and the note says so.
    By default a transition within 1 um keeps the feed (tests/test_transitions.py).

    The sampling tolerance: the planned speed has its minimum, the cap, at the junction
    (the quintic's acceleration is continuous, so 0 there) and its tangential jerk is at most
    JERK, so within a cycle Ts of the junction it is above the cap by at most JERK Ts^2 / 2
    (0.025 mm/s at 1 ms, 0.4 at 4 ms); measured: at most 0.0024 / 0.086 mm/s above it.
    The chord speed of the two rows either side (what a drive sees) is their mean speed,
    in the same band (less the chord's shortfall on the arc, under 1e-7 of it)."""
    jerk, feed = 50000.0, 100.0
    radii = [circumcircle(*arc)[1] for arc in STADIUM_ARCS]
    assert radii == pytest.approx([50.0, 50.0], abs=1e-12)
    cap = np.sqrt(jerk * cycle * radii[0] / 2)                      # mm/s, by hand
    band = jerk * cycle ** 2 / 2                                    # mm/s
    assert cap < feed
    traj, cols, ratios = run("TOLERANCE 0\n" + STADIUM, cycle)
    assert_within(ratios)
    xyz = np.column_stack([cols["x"], cols["y"], cols["z"]])
    for before, after in STADIUM_JUNCTIONS:
        i, j = junction_rows(cols, before, after)
        chord = np.linalg.norm(xyz[j] - xyz[i]) / (cols["t"][j] - cols["t"][i])
        for speed in (cols["v"][i], cols["v"][j], chord):
            assert cap * (1 - 1e-6) <= speed <= cap + band, (before, speed, cap)
    capped = [n for n in traj.notes if n.code == "junction-capped"]
    assert len(capped) == 3 and all("TCP jerk" in n.message for n in capped)
    assert all(f"capped at {cap:.3f} mm/s" in n.message for n in capped)
    assert cols["v"][(cols["t"] > 0.5) & (cols["t"] < traj.duration - 0.5)].min() >= cap * (1 - 1e-9)
    traj, cols, ratios = run(STADIUM, cycle)
    assert_within(ratios)
    assert not traj.notes
    for before, after in STADIUM_JUNCTIONS:                         # the feed, on the dot
        assert np.abs(cols["v"][list(junction_rows(cols, before, after))] - feed).max() < 1e-9
    assert cols["v"][(cols["t"] > 0.5) & (cols["t"] < traj.duration - 0.5)].min() > 99.9


def zone_of_speed_change(profile, v0: float, v1: float, t0: float, t1: float, step=1e-6):
    """The time [s] the plan's speed takes from v0 to v1 between t0 and t1, measured on a grid
    of ``step`` [s]: from the last instant at v0 to the first at v1 (within 1e-12 mm/s), so
    to within two steps; and the plan's largest |jerk| [mm/s^3] and |acceleration| [mm/s^2]
    on the grid."""
    t = np.arange(t0, t1, step)
    v = profile(t, 1)
    inside = np.flatnonzero((np.abs(v - v0) > 1e-12) & (np.abs(v - v1) > 1e-12))
    assert inside.size and np.all(np.diff(inside) == 1)             # one zone, no other change
    lo, hi = t[inside[0]] - step, t[inside[-1]] + step
    return hi - lo, float(np.abs(profile(t, 3)).max()), float(np.abs(profile(t, 2)).max())


@pytest.mark.parametrize("jerk", [1000.0, 5000.0])
def test_small_feed_step_is_a_jerk_limited_quintic_zone_of_sqrt_6_dv_over_jerk(jerk):
    """A feed step dv = 0.005 mm/s (V=20 into V=19.995 at ACCEL 15 mm/s^2) is far below
    1.5 (kA)^2 / J (0.34 mm/s at JERK 1000, 0.068 at 5000), so its zone is the jerk-limited
    one: T = sqrt(6 |dv| / J), by hand 5.477 ms at JERK 1000 (2.449 ms at 5000), where the
    paper's 2 |dv| / (kA) would be 0.667 ms; its jerk peaks at 6 |dv| / T^2 = J at the
    zone's ends and its acceleration at 1.5 |dv| / T. Measured on the plan's speed on a
    1 us grid (so T within 2 us), and on the rows at 1 ms: the rows between the two feeds
    are the zone's, floor or ceil of T / Ts of them. (At JERK 50 000 the line's tangential
    jerk is lowered by j2's jerk limit to 43 532 mm/s^3, so that case is no hand figure.)"""
    dv, cycle = 0.005, 0.001
    text = (f"JERK {jerk:.0f}\nACCEL 15\nDECEL 15\nSTART (250, 0, 50, 0)\n"
            "MOVL (300, 0, 50, 0) V=20\nMOVL (350, 0, 50, 0) V=19.995\n")
    traj, cols, ratios = run(text, cycle)
    assert_within(ratios)
    T = np.sqrt(6 * dv / jerk)                                      # s, by hand
    assert T > 2 * dv / 15                                          # the jerk rule holds
    junction = traj.plan.section_times()[1, 0]                      # x = 300: the change's end
    took, peak_jerk, peak_accel = zone_of_speed_change(traj.plan.profile, 20, 19.995,
                                                       junction - 0.5, junction + 0.5)
    assert took == pytest.approx(T, abs=2e-6)
    assert peak_jerk == pytest.approx(jerk, rel=1e-3)               # 6 dv / T^2 = J
    assert peak_accel == pytest.approx(1.5 * dv / T, rel=1e-3)
    near = np.abs(cols["t"] - junction) < 0.1                      # (not the start's tail)
    between = near & (cols["v"] < 20 - 1e-12) & (cols["v"] > 19.995 + 1e-12)
    assert np.floor(T / cycle) <= between.sum() <= np.ceil(T / cycle)


def test_larger_feed_step_is_the_papers_acceleration_limited_zone():
    """A feed step dv = 0.5 mm/s at ACCEL 15 mm/s^2, JERK 50 000 mm/s^3: above 1.5 (kA)^2 / J
    (6.75e-3 mm/s; 7.8e-3 at the line's tangential jerk of 43 532), so the paper's zone,
    T = 2 |dv| / (kA) = 66.7 ms by hand, whose jerk peaks at 1.5 (kA)^2 / |dv| = 675 mm/s^3
    (k = 1: the robot file's k1 = k2 = 1) and whose acceleration peaks at 0.75 kA."""
    dv, accel = 0.5, 15.0
    text = ("JERK 50000\nACCEL 15\nDECEL 15\nSTART (250, 0, 50, 0)\nMOVL (300, 0, 50, 0) V=20\n"
            "MOVL (350, 0, 50, 0) V=19.5\n")
    traj, cols, ratios = run(text, 0.001)
    assert_within(ratios)
    junction = traj.plan.section_times()[1, 0]
    took, peak_jerk, peak_accel = zone_of_speed_change(traj.plan.profile, 20, 19.5,
                                                       junction - 0.5, junction + 0.5)
    assert took == pytest.approx(2 * dv / accel, abs=2e-6)
    assert peak_jerk == pytest.approx(1.5 * accel ** 2 / dv, rel=1e-3)
    assert peak_accel == pytest.approx(0.75 * accel, rel=1e-3)


def test_small_feed_step_keeps_the_quintic_within_jerk():
    """Before: V=20 then V=19.995 at ACCEL 15 gave a 0.67 ms zone with a planned path jerk of
    67 500 mm/s^3 under JERK 50 000: the paper's rule T = 2 |dv| / (k A)."""
    text = ("JERK 50000\nACCEL 15\nDECEL 15\nSTART (250, 0, 50, 0)\nMOVL (300, 0, 50, 0) V=20\n"
            "MOVL (350, 0, 50, 0) V=19.995\n")
    for cycle in CYCLES:
        traj, cols, ratios = run(text, cycle)
        assert traj.plan.profile.jerk_bound() <= 50000 * (1 + 1e-9)
        assert np.abs(np.diff(cols["a"])).max() / cycle <= 50000 * SLACK
        assert_within(ratios)


def test_the_papers_rule_stays_reachable(tmp_path):
    """``[quintic] jerk_limited = false`` in the robot file: the zone is the paper's again."""
    from scaractl.kinematics.robot import load_robot
    from importlib import resources

    text = resources.files("scaractl").joinpath("robots/paper_scara.toml").read_text()
    path = tmp_path / "paper.toml"
    path.write_text(text.replace("jerk_limited = true", "jerk_limited = false"))
    program = compile_program("JERK 50000\nACCEL 15\nDECEL 15\nSTART (250, 0, 50, 0)\n"
                              "MOVL (300, 0, 50, 0) V=20\nMOVL (350, 0, 50, 0) V=19.995\n")
    traj = build(program, load_robot(path))
    assert traj.plan.profile.jerk_bound() == pytest.approx(1.5 * 15**2 / 0.005, rel=1e-6)


def raster(passes: int, zone: float) -> str:
    """Passes 80 mm long, 0.4 mm apart, each straight back from the last (179.4 deg)."""
    lines = ["SPEED 100", "ACCEL 1000", "DECEL 1000", f"ZONE {zone}", "START (250, -100, 50, 0)"]
    for k in range(passes):
        lines.append(f"MOVL ({330 if k % 2 == 0 else 250}, {-100 + 0.4 * (k + 1):.4f}, 50, 0)")
    return "\n".join(lines) + "\n"


def test_raster_that_turns_back_runs_with_exact_stops():
    """Before: "the path turns back: such a corner cannot be rounded"."""
    traj, cols, ratios = run(raster(500, 2), 0.002)
    stops = [n for n in traj.notes if n.code == "exact-stop"]
    assert len(stops) == 499 and "turns back (179.4 deg)" in stops[0].message
    times = traj.plan.section_times()
    v = traj.plan.profile(times[1:, 0], 1)
    assert np.abs(v).max() < 1e-9                                  # at rest at every turn
    assert np.abs(poses(cols)[-1, :2] - [250, 100]).max() < 1e-9
    assert_within(ratios)


def test_zone_larger_than_its_moves_is_reduced_not_refused():
    """Before: "ZONE 10 mm needs 400 mm of the 40 mm path". Now a zone is at most half of each
    neighbouring move, and the note names the corner."""
    text = ("SPEED 100\nACCEL 1000\nDECEL 1000\nZONE 30\nSTART (250, 0, 50, 0)\n"
            "MOVL (278.28, 28.28, 50, 0)\nMOVL (306.56, 0, 50, 0)\nMOVL (334.84, 28.28, 50, 0)\n"
            "MOVL (363.12, 0, 50, 0) ZONE=0\n")
    for cycle in CYCLES:
        traj, cols, ratios = run(text, cycle)
        reduced = [n for n in traj.notes if n.code == "zone-reduced"]
        assert [n.span.line for n in reduced] == [6, 7, 8]
        assert "reduced to 19.997 mm" in reduced[0].message
        assert_within(ratios)
        # the middle lines are taken whole: the corner paths meet one another
        assert [p.kind for p in traj.pieces] == [0, SPLINE, SPLINE, SPLINE, 0]
    # and ZONE 10 between 40 mm moves fits as written
    traj, _, _ = run(text.replace("ZONE 30", "ZONE 10"), 0.002)
    assert not [n for n in traj.notes if n.code == "zone-reduced"]


@pytest.mark.parametrize("cycle", CYCLES)
def test_joint_moves_keep_every_joint_within_its_jerk(cycle):
    """Before: the worst joint's sampled jerk 1.2x its limit on these MOVJ (the quintic ignored
    the joint jerk limits)."""
    text = ("START (250, 0, 50, 0)\nMOVJ (250, 200, 80, 30)\nMOVJ (300, -100, 20, -30)\n"
            "MOVJ J(-120, 130, 140, 300) VJ=100%\n")
    for profile in ("quintic", "scurve", "trapezoid"):
        traj = build(compile_program(text, path="t.scr"), profile=profile, cycle=cycle)
        ratios = stream_ratios(traj, sample_all(traj), ROBOT)
        assert_within(ratios, jerk=profile != "trapezoid")
        assert ratios["joint_speed"] > 0.5           # and they do use the limits


MOVJ_CORNERS = """START (300, -150, 50, 0)
ZONE {zone}
MOVJ (320, 0, 80, 0)
MOVJ (250, 150, 50, 10)
MOVJ J(60, 90, 100, 30)
MOVJ (100, 250, 50, 0) ZONE=0
"""


@pytest.mark.parametrize("cycle", CYCLES)
def test_blended_joint_moves_pass_their_points_without_stopping(cycle):
    """ZONE on MOVJ: the moves blended in time (each next one entered moving, the chain one
    timed piece a move); the arm does not stop between the first and the last point, and
    every joint stays within its speed, acceleration and jerk limits through the blends."""
    for profile in ("quintic", "scurve", "trapezoid"):
        traj = build(compile_program(MOVJ_CORNERS.format(zone=100), path="t.scr"),
                     profile=profile, cycle=cycle)
        cols = sample_all(traj)
        assert_within(stream_ratios(traj, cols, ROBOT), jerk=profile != "trapezoid")
        assert [p.kind for p in traj.pieces] == [TIMED] * 4
        assert [p.flying for p in traj.pieces] == [False, True, True, True]
        speed = np.linalg.norm(np.diff(joints(cols), axis=0) / cycle, axis=1)
        inside = (cols["t"][1:] > 0.1) & (cols["t"][1:] < traj.duration - 0.1)
        assert speed[inside].min() > 5.0            # deg/s (mm/s for j3): never at rest
        assert np.abs(forward(ROBOT, joints(cols)) - poses(cols)).max() < 1e-9
        end = cols["segment"][-1]
        assert end == 3 and np.abs(joints(cols)[-1, 2] - 50.0) < 1e-9   # at the last point


def test_large_joint_zones_save_time_small_ones_cost_it():
    """MOVJs blended in time: any zone saves time over the exact stops, a larger one more
    (the joint-space corner path they had been made a zone of a few mm slower than a stop)."""
    times = {z: build(compile_program(MOVJ_CORNERS.format(zone=z))).duration for z in (0, 5, 200)}
    assert times[200] < times[5] < times[0]


def test_a_zone_after_a_joint_move_that_only_turns_the_tool_is_an_exact_stop():
    """The TCP stays where it is on the first move: there is no distance for ZONE to measure,
    and the tool's turn is what the move is for (no blend in time from it)."""
    traj = build(compile_program("ZONE 10\nSTART (250, 0, 50, 0)\nMOVJ (250, 0, 50, 90)\n"
                                 "MOVJ (250, 0, 50, 0)\nMOVJ (280, 0, 50, 0)\n", path="t.scr"))
    assert [n.code for n in traj.notes] == ["exact-stop", "exact-stop"]
    assert all("does not move" in n.message for n in traj.notes)
    assert not any(p.flying for p in traj.pieces)
    cols = sample_all(traj)
    assert cols["phi"].max() == pytest.approx(90.0, abs=1e-6)     # the turn made whole


def test_a_joint_move_meeting_a_cartesian_one_stops_and_says_so():
    traj = build(compile_program("START (300, 0, 50, 0)\nZONE 10\nMOVJ (300, 100, 50, 0)\n"
                                 "MOVL (250, 100, 50, 0)\n", path="t.scr"))
    stops = [n for n in traj.notes if n.code == "exact-stop"]
    assert len(stops) == 1 and "a joint move and a Cartesian move" in stops[0].message
    assert stops[0].span.line == 3


def line_points(cols, start, end) -> float:
    """The largest distance of the rows from the line start-end [mm]."""
    p, a, b = poses(cols)[:, :3], np.asarray(start, float), np.asarray(end, float)
    d = (b - a) / np.linalg.norm(b - a)
    rel = p - a
    return float(np.linalg.norm(rel - np.outer(rel @ d, d), axis=1).max())


@pytest.mark.parametrize("start, end, joint", [
    ((166, -60, 50, 0), (166, 60, 50, 0), "j1"),        # past the base, j2 near its limit
    ((399, -15, 50, 0), (399, 15, 50, 0), "j2"),        # across the stretched arm
])
def test_lines_near_singularities_are_slowed_on_the_path(start, end, joint):
    """Before: joint speeds beyond the limits were a program error. Now the tool slows down
    and stays on the line."""
    text = (f"SPEED 1000\nACCEL 10000\nDECEL 10000\nJERK 200000\nSTART {start}\n"
            f"MOVL {end}\n")
    for cycle in CYCLES:
        traj, cols, ratios = run(text, cycle)
        assert_within(ratios)
        assert line_points(cols, start[:3], end[:3]) < 1e-9
        assert np.abs(forward(ROBOT, joints(cols)) - poses(cols)).max() < 1e-9
        lowered = [n for n in traj.notes if n.code == "speed-lowered"]
        assert len(lowered) == 1 and f"{joint} " in lowered[0].message


def test_blend_phi_keeps_j4_smooth():
    """A corner between moves that turn the tool at different rates: the corner path's yaw
    meets both rates, so j4 passes it without a step in speed or acceleration."""
    text = ("SPEED 60\nACCEL 600\nDECEL 600\nZONE 8\nSTART (250, -60, 50, 0)\n"
            "MOVL (330, -60, 50, 40)\nMOVL (330, 40, 50, -20)\nMOVL (250, 40, 50, -20) ZONE=0\n")
    for cycle in CYCLES:
        traj, cols, ratios = run(text, cycle)
        assert_within(ratios)
        corners = [n for n in traj.notes if n.code == "exact-stop"]
        assert not corners
        assert cols["v"][np.hypot(cols["x"] - 330, cols["y"] + 60) < 8].min() > 5


def off_circle(points, a, b, c) -> np.ndarray:
    """How far points (N, 3) are [mm] from the circle through a, b, c (:func:`circumcircle`):
    sqrt(height over its plane^2 + (distance from its axis - R)^2)."""
    centre, radius, normal = circumcircle(a, b, c)
    d = np.asarray(points, float) - centre
    height = d @ normal
    return np.hypot(height, np.linalg.norm(d - np.outer(height, normal), axis=1) - radius)


def along_arc(points, a, b, c) -> np.ndarray:
    """The angle [rad] of points about the centre of the circle through a, b, c, from a, in
    the sense a -> b -> c (counterclockwise about (b - a) x (c - a)), in [0, 2 pi)."""
    centre, _, normal = circumcircle(a, b, c)
    e1 = np.asarray(a, float)[:3] - centre
    e1 /= np.linalg.norm(e1)
    e2 = np.cross(normal, e1)
    d = np.asarray(points, float) - centre
    return np.arctan2(d @ e2, d @ e1) % (2 * np.pi)


def passes_through(rows, points) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """For each of ``points`` (programmed points of a curve): the index of the nearest of
    ``rows`` (N, 3), its distance [mm], and the distance of the point from the polyline of the
    rows [mm]."""
    rows, out = np.asarray(rows, float), []
    a, ab = rows[:-1], np.diff(rows, axis=0)
    for q in np.asarray(points, float):
        near = np.linalg.norm(rows - q, axis=1)
        u = np.clip(np.einsum("ij,ij->i", q - a, ab) / np.maximum(np.einsum("ij,ij->i", ab, ab),
                                                                  1e-300), 0.0, 1.0)
        out.append((np.argmin(near), near.min(), np.linalg.norm(a + ab * u[:, None] - q, axis=1).min()))
    k, d, line = (np.array(x) for x in zip(*out))
    return k, d, line


def chord_sag_bound(rows, k: int) -> float:
    """How far the path may pass [mm] from the rows' polyline near row ``k``: a chord h long
    of a curve of curvature kappa sags kappa h^2 / 8 from it; h the longer step beside row k,
    kappa the largest Menger curvature (circle through three consecutive rows) of the rows
    k - 2 .. k + 2, doubled for the curvature's change over a step."""
    lo, hi = max(k - 2, 0), min(k + 3, len(rows))
    r = np.asarray(rows, float)[lo:hi]
    h = float(np.linalg.norm(np.diff(r, axis=0), axis=1).max())
    kappa = 0.0
    for p, q, w in zip(r, r[1:], r[2:]):
        area2 = np.linalg.norm(np.cross(q - p, w - p))
        sides = np.linalg.norm(q - p) * np.linalg.norm(w - q) * np.linalg.norm(w - p)
        kappa = max(kappa, 2 * area2 / sides if sides > 0 else 0.0)
    return 2 * kappa * h * h / 8 + 1e-9


#: Arcs at ZONE 0 and TOLERANCE 0 (no corner path, no transition): a half circle, a major arc
#: over 180 deg in a tilted plane (its via 30 mm above its ends), and after a line a minor
#: arc whose z climbs: (segment, start, via, end) [mm].
ARCS = """TOLERANCE 0
ZONE 0
SPEED 80
ACCEL 1000
DECEL 1000
START (250, -80, 50, 0)
MOVC (300, -30, 50, 10) (250, 20, 50, 0)
MOVC (200, 70, 80, 0) (250, 120, 50, -20)
MOVL (300, 120, 50, -20)
MOVC (330, 90, 60, 0) (300, 60, 70, 0)
"""
ARCS_POINTS = [(0, (250, -80, 50), (300, -30, 50), (250, 20, 50)),
               (1, (250, 20, 50), (200, 70, 80), (250, 120, 50)),
               (3, (300, 120, 50), (330, 90, 60), (300, 60, 70))]


@pytest.mark.parametrize("cycle", CYCLES)
def test_arc_rows_lie_on_the_circle_through_the_programmed_points(cycle):
    """Every row of a MOVC (its x, y, z and the forward kinematics of its joints) lies on the
    circle through the move's start, via and end point, computed here by the circumcentre
    formula, within 1e-9 mm (measured: 5e-14 for x, y, z, 1.2e-13 through the FK), and on
    the arc's side of it: from the start through the via to the end, its first and last rows
    at its start and end within a cycle's travel from rest, JERK Ts^3 / 6 (ZONE 0: the arm
    stops there, a = 0; 8.3e-6 mm at 1 ms, 5.3e-4 at 4 ms; measured 1.7e-6, 9.8e-5). Sweeps
    180, 197.5 and 174.0 deg. A circle of the planner's own
    that missed the programmed points (its centre off by 0.01 mm) passes the check of the
    rows against the curve that made them (:func:`off_path`), not this one."""
    traj, cols, ratios = run(ARCS, cycle)
    assert_within(ratios)
    assert not traj.notes
    rest = 50000 * cycle ** 3 / 6          # mm: a cycle from rest at the default JERK [mm/s^3]
    xyz = np.column_stack([cols["x"], cols["y"], cols["z"]])
    fk = forward(ROBOT, joints(cols))[:, :3]
    for segment, a, b, c in ARCS_POINTS:
        rows = cols["segment"] == segment
        for points in (xyz[rows], fk[rows]):
            assert off_circle(points, a, b, c).max() < 1e-9, segment
            angle = along_arc(points, a, b, c)
            end = float(along_arc([c], a, b, c)[0])
            assert np.all(np.diff(angle) >= -1e-12) and angle[-1] <= end + 1e-9, segment
            assert 0 < along_arc([b], a, b, c)[0] < end
            assert np.linalg.norm(points[[0, -1]] - [a, c], axis=1).max() <= rest, segment


#: Splines at ZONE 0 and TOLERANCE 0: four points after the start, then a line, then two.
SPLINES = """TOLERANCE 0
ZONE 0
SPEED 80
ACCEL 1000
DECEL 1000
START (250, -80, 50, 0)
SPLINE (300, -40, 60, 0) (280, 10, 50, 0) (330, 60, 40, 10) (300, 100, 50, 0)
MOVL (250, 100, 50, 0)
SPLINE (230, 60, 70, 0) (260, 20, 50, 0)
"""
SPLINES_POINTS = [(0, [(250, -80, 50), (300, -40, 60), (280, 10, 50), (330, 60, 40),
                       (300, 100, 50)]),
                  (2, [(250, 100, 50), (230, 60, 70), (260, 20, 50)])]


@pytest.mark.parametrize("cycle", CYCLES)
def test_spline_rows_pass_through_the_programmed_points_in_order(cycle):
    """A SPLINE interpolates its points (docs/language.md: "C2 cubic spline from here through
    the points"): the rows of the move (x, y, z, and through the FK of the joints) come within
    a cycle's travel (the longest step between two rows; with the row before the move and the
    one after it, between which it starts and ends) of each programmed point, the
    nearest rows in the points' order, and the point lies on the rows' polyline within the
    chord's sag there (:func:`chord_sag_bound`; measured 4e-6..4e-5 mm at 1 ms, up to
    6e-4 mm at 4 ms, the bounds some 2-6 times that)."""
    traj, cols, ratios = run(SPLINES, cycle)
    assert_within(ratios)
    assert not traj.notes
    xyz = np.column_stack([cols["x"], cols["y"], cols["z"]])
    fk = forward(ROBOT, joints(cols))[:, :3]
    for segment, points in SPLINES_POINTS:
        mine = np.flatnonzero(cols["segment"] == segment)
        rows = slice(max(mine[0] - 1, 0), mine[-1] + 2)     # and the rows either side of it
        for path in (xyz[rows], fk[rows]):
            travel = np.linalg.norm(np.diff(path, axis=0), axis=1).max()
            k, near, line = passes_through(path, points)
            assert np.all(near <= travel), (segment, near, travel)
            assert np.all(np.diff(k) > 0), (segment, k)
            for n, q in enumerate(points):
                assert line[n] <= chord_sag_bound(path, int(k[n])), (segment, q, line[n])


def off_path(traj, cols) -> float:
    """The largest distance [mm] of a Cartesian row from its piece's curve at the row's path
    length (the stream's s is the length along the move; the piece is the one of that move
    whose stretch of the move holds s)."""
    worst = 0.0
    xyz = np.column_stack([cols["x"], cols["y"], cols["z"]])
    for piece in traj.pieces:
        if not piece.cartesian:
            continue
        s = cols["s"] - piece.s_offset
        rows = (cols["segment"] == piece.move) & (s >= 0) & (s <= piece.length)
        if rows.any():
            d = np.linalg.norm(piece.curve.point(s[rows]) - xyz[rows], axis=1)
            worst = max(worst, float(d.max()))
    return worst


def exact_ends(path):
    """Point, unit tangent and curvature vector of a corner path at both ends, from its
    polynomial at u = 0 and 1 (the arc-length map is exact to 1e-7 mm only)."""
    out = []
    for u in (0.0, 1.0):
        d1, d2 = path.d1(u), path.d2(u)
        n2 = d1 @ d1
        out.append((path.curve(u), d1 / np.sqrt(n2), (d2 - d1 * (d1 @ d2) / n2) / n2))
    (p0, t0, k0), (p1, t1, k1) = out
    return p0, t0, k0, p1, t1, k1


def written(point) -> np.ndarray:
    """A point's x, y, z [mm] as a program writes them (3 decimals)."""
    return np.array([float(f"{x:.3f}") for x in point[:3]])


def random_program(rng):
    """Lines, arcs, splines, joint moves, JUMPs and waits, zones 0..20 mm, feeds, feed
    changes, sometimes a tool offset (the targets are its TCP's). Returns the text, the end
    point, the profile, the corners (line -> (point, zone)), the tool, and the shapes: for
    each MOVC and SPLINE (kind, line, its programmed points from its start to its end as
    written, the zone at its start, the zone at its end)."""
    profile = str(rng.choice(["quintic", "trapezoid", "scurve"]))
    lines = [f"ACCEL {rng.uniform(100, 2000):.1f}", f"DECEL {rng.uniform(100, 2000):.1f}",
             f"SPEED {rng.uniform(10, 200):.3f}", f"JERK {rng.uniform(5000, 100000):.0f}",
             f"PROFILE {profile}", "START (280, 0, 50, 0)"]
    tool = (0.0, 0.0, 0.0, 0.0)
    if rng.random() < 0.3:
        tool = tuple(np.round([rng.uniform(0, 15), rng.uniform(0, 15), rng.uniform(-10, 0),
                               rng.uniform(0, 20)], 3))
        lines[:0] = ["TOOL 1 = ({:.3f}, {:.3f}, {:.3f}, {:.3f})".format(*tool), "TOOL 1"]
    here, phi, corners = np.array([280.0, 0.0, 50.0]), 0.0, {}
    shapes, last_zone = [], 0.0
    for _ in range(int(rng.integers(2, 8))):
        r, th = rng.uniform(200, 385), np.radians(rng.uniform(-70, 70))
        end = np.round([r * np.cos(th), r * np.sin(th), rng.uniform(20, 120)], 3)
        if rng.random() < 0.5:
            phi = rng.uniform(-30, 30)
        zone = round(rng.uniform(0, 20), 2) if rng.random() < 0.7 else 0.0
        kind = rng.choice(["MOVL", "MOVC", "SPLINE", "MOVJ", "WAIT", "JUMP", "JUMP3"],
                          p=[.3, .22, .18, .15, .05, .06, .04])
        fmt = lambda p, a=phi: f"({p[0]:.3f}, {p[1]:.3f}, {p[2]:.3f}, {a:.3f})"
        if kind == "WAIT":
            lines.append(f"WAIT {rng.uniform(0, 0.2):.3f}")
            continue
        if np.linalg.norm(end - here) < 2:
            continue
        normal = np.cross(end - here, [0, 0, 1.0])
        normal /= np.linalg.norm(normal)
        opts = f" ZONE={zone:.2f}"
        if kind == "MOVC":
            via = (here + end) / 2 + normal * rng.uniform(5, 40) * rng.choice([-1, 1])
            lines.append(f"MOVC {fmt(via)} {fmt(end)}{opts}")
            shapes.append(("MOVC", len(lines), [here, written(via), end], last_zone, zone))
        elif kind == "SPLINE":
            mid = [here + (end - here) * f + normal * rng.uniform(-20, 20) for f in (1 / 3, 2 / 3)]
            lines.append("SPLINE " + " ".join(fmt(p) for p in (*mid, end)) + opts)
            shapes.append(("SPLINE", len(lines), [here, *map(written, mid), end], last_zone, zone))
        elif kind in ("JUMP", "JUMP3"):   # to the top of the stroke: over 22 mm up and down
            arch = (f" ARCH {rng.uniform(0, 20):.2f}, {rng.uniform(0, 20):.2f}"   # (z <= 120,
                    if rng.random() < 0.5 else "")                # a tool's z >= -10 mm)
            lines.append(f"{kind} {fmt(end)}{arch}{opts}")
        else:
            lines.append(f"{kind} {fmt(end)}{opts}")
        corners[len(lines)] = (end, zone)
        here, last_zone = end, zone
    for _ in range(int(rng.integers(0, 3))):
        lines.append(f"SPEED {rng.uniform(5, 200):.3f} AT {rng.uniform(0, 3):.3f} s")
    return "\n".join(lines) + "\n", here, profile, corners, tool, shapes


#: The transitions at tangent junctions leave the programmed path by at most the TOLERANCE
#: in force (the random programs: the default, 0.001 mm) [mm], or stay in their ZONE.
TOLERANCE = 0.001


def assert_on_programmed_shapes(traj, cols, shapes, tool, text) -> None:
    """The rows of each MOVC and SPLINE of a random program against its programmed points
    (the program's text, not the planner's curves): outside the balls of the move's ZONEs
    about its start and end corner (the corner paths stay in them), a MOVC's rows (x, y, z and
    the FK of the joints) within TOLERANCE of the circle through its start, via and end
    (:func:`off_circle`; a transition may leave the path by that much), their angle about it
    from the start non-decreasing and within the arc's sweep (5 mm of arc either side: the
    reach of a transition); a SPLINE's programmed points outside those balls passed within a
    cycle's travel of the nearest rows, in order, and on the rows' polyline within the sag of
    a chord (:func:`chord_sag_bound`; no transitions beside splines)."""
    xyz = np.column_stack([cols["x"], cols["y"], cols["z"]])
    fk = forward(ROBOT, joints(cols), tool)[:, :3]
    segment = {m.line: k for k, m in enumerate(traj.program.moves)}
    for kind, line, points, zone_in, zone_out in shapes:
        mine = np.flatnonzero(cols["segment"] == segment[line])
        start, end = points[0], points[-1]
        ball = lambda p, c, z: np.linalg.norm(np.atleast_2d(p) - c, axis=1) <= z * (1 + 1e-6) + 1e-9
        if kind == "MOVC":
            a, b, c = points
            radius = circumcircle(a, b, c)[1]
            sweep = float(along_arc([c], a, b, c)[0])
            for path in (xyz[mine], fk[mine]):
                keep = ~ball(path, start, zone_in) & ~ball(path, end, zone_out)
                if not keep.any():
                    continue
                assert off_circle(path[keep], a, b, c).max() <= TOLERANCE * (1 + 1e-6) + 1e-9, text
                angle = along_arc(path[keep], a, b, c)
                angle = np.where(angle > (sweep + 2 * np.pi) / 2, angle - 2 * np.pi, angle)
                slack = 5.0 / radius
                assert angle.min() >= -slack and angle.max() <= sweep + slack, text
                assert np.all(np.diff(angle) >= -1e-9), text
        else:
            outside = ~ball(points, start, zone_in) & ~ball(points, end, zone_out)
            if not outside.any():
                continue
            points = np.asarray(points)[outside]
            rows = slice(max(mine[0] - 1, 0), mine[-1] + 2)     # and the rows either side
            for path in (xyz[rows], fk[rows]):
                travel = np.linalg.norm(np.diff(path, axis=0), axis=1).max()
                k, near, line_off = passes_through(path, points)
                assert np.all(near <= travel * (1 + 1e-9)), (near, travel, text)
                assert np.all(np.diff(k) >= 0), text
                for n in range(len(points)):
                    assert line_off[n] <= chord_sag_bound(path, int(k[n])), (line_off[n], text)


def test_random_programs_hold_every_limit_on_every_row(sweep_count):
    """Seeded programs: no refusal but for reach and joint position limits, said with the
    line; every row within
    every limit (x 1.05 for the sampled figures, the joint positions exactly); FK on the
    stream; the end exact; every
    corner path within its zone, meeting its neighbours in position, tangent, curvature; the
    rows of every MOVC and SPLINE on the shape of its programmed points
    (:func:`assert_on_programmed_shapes`).

    At least 80 % of the programs build, at both cycles (was: half of the runs could be
    refused). Measured with seed 2026: 1723 of the first 2000 programs (86.2 %; 88 % of the
    first 100, 87 % of 200, 85.8 % of 1000); every refusal a reach one, nearly all a move
    between two targets far apart about the base passing inside the inner radius that j2's
    limits leave (163.4 mm): 111 MOVL, 87 MOVC, 72 SPLINE, 7 JUMP3 of the 277. (An outer
    reach 30 mm short, 370 mm, built 132 of the first 200: the old count over runs passed it.)"""
    rng = np.random.default_rng(2026)
    built = 0
    for _ in range(sweep_count):
        text, end, profile, corners, tool, shapes = random_program(rng)
        ran = 0
        for cycle in CYCLES:
            try:
                traj, cols, ratios = run(text, cycle)
            except ProgramError as error:
                for d in error.diagnostics:
                    assert d.span is not None, (d.message, text)
                    assert "reach" in d.message or "beyond its limit" in d.message, (d.message, text)
                break
            ran += 1
            assert_within(ratios, jerk=profile != "trapezoid")
            q, p = joints(cols), poses(cols)
            assert np.all(np.isfinite(q)), text
            assert np.all((q >= ROBOT.lower) & (q <= ROBOT.upper)), text   # exactly, every row
            assert np.abs(forward(ROBOT, q, tool) - p).max() < 1e-9, text
            assert np.abs(p[-1, :3] - end).max() < 1e-9, text
            assert cols["v"][-1] == 0.0
            assert off_path(traj, cols) < 1e-9, text
            assert_on_programmed_shapes(traj, cols, shapes, tool, text)
            pieces = traj.pieces
            for k, piece in enumerate(pieces):
                if (piece.kind != SPLINE or len(piece.curve.points) != 2 or k + 1 == len(pieces)
                        or piece.joined):          # (a JUMP3's arch: not the move's corner)
                    continue
                corner, zone = corners[traj.program.moves[piece.move].line]
                path = piece.curve.point(np.linspace(0, piece.length, 101))
                assert np.linalg.norm(path - corner, axis=1).max() <= zone * (1 + 1e-6), text
                a, b = pieces[k - 1].curve, pieces[k + 1].curve
                mine = exact_ends(piece.curve)
                for x, y in zip(mine, (a.point([a.length]), a.tangent([a.length]),
                                       a.curvature_vector(np.array([a.length])),
                                       b.point([0.0]), b.tangent([0.0]),
                                       b.curvature_vector(np.array([0.0])))):
                    assert np.abs(np.asarray(x) - np.asarray(y)).max() < 1e-9, text
        built += ran == len(CYCLES)
    assert built >= 0.8 * sweep_count, (built, sweep_count)      # programs, at both cycles
