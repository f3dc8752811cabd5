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


@pytest.mark.parametrize("cycle", CYCLES)
def test_stadium_line_arc_junctions_are_capped_without_a_transition(cycle):
    """Before: TCP jerk 132 438 mm/s^3 at 1 ms (2.6 JERK): v^2 / R switched on where each
    line meets its tangent half circle. With TOLERANCE 0 (no transition) the junction speed
    keeps v^2 dk within JERK Ts / 2, and the note says so; by default a transition within
    1 um keeps the feed (tests/test_transitions.py)."""
    traj, cols, ratios = run("TOLERANCE 0\n" + STADIUM, cycle)
    assert_within(ratios)
    capped = [n for n in traj.notes if n.code == "junction-capped"]
    assert len(capped) == 3 and all("TCP jerk" in n.message for n in capped)
    assert cols["v"][(cols["t"] > 0.5) & (cols["t"] < traj.duration - 0.5)].min() > 10
    traj, cols, ratios = run(STADIUM, cycle)
    assert_within(ratios)
    assert not traj.notes
    assert cols["v"][(cols["t"] > 0.5) & (cols["t"] < traj.duration - 0.5)].min() > 99.9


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


def random_program(rng):
    """Lines, arcs, splines, joint moves, JUMPs and waits, zones 0..20 mm, feeds, feed
    changes, sometimes a tool offset (the targets are its TCP's)."""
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
        elif kind == "SPLINE":
            mid = [here + (end - here) * f + normal * rng.uniform(-20, 20) for f in (1 / 3, 2 / 3)]
            lines.append("SPLINE " + " ".join(fmt(p) for p in (*mid, end)) + opts)
        elif kind in ("JUMP", "JUMP3"):   # to the top of the stroke: over 22 mm up and down
            arch = (f" ARCH {rng.uniform(0, 20):.2f}, {rng.uniform(0, 20):.2f}"   # (z <= 120,
                    if rng.random() < 0.5 else "")                # a tool's z >= -10 mm)
            lines.append(f"{kind} {fmt(end)}{arch}{opts}")
        else:
            lines.append(f"{kind} {fmt(end)}{opts}")
        corners[len(lines)] = (end, zone)
        here = end
    for _ in range(int(rng.integers(0, 3))):
        lines.append(f"SPEED {rng.uniform(5, 200):.3f} AT {rng.uniform(0, 3):.3f} s")
    return "\n".join(lines) + "\n", here, profile, corners, tool


def test_random_programs_hold_every_limit_on_every_row(sweep_count):
    """Seeded programs: no refusal but for reach and joint position limits; every row within
    every limit (x 1.05 for the sampled figures, the joint positions exactly); FK on the
    stream; the end exact; every
    corner path within its zone, meeting its neighbours in position, tangent, curvature."""
    rng = np.random.default_rng(2026)
    done = 0
    for _ in range(sweep_count):
        text, end, profile, corners, tool = random_program(rng)
        for cycle in CYCLES:
            try:
                traj, cols, ratios = run(text, cycle)
            except ProgramError as error:
                message = error.diagnostics[0].message
                assert "reach" in message or "beyond its limit" in message, (message, text)
                break
            done += 1
            assert_within(ratios, jerk=profile != "trapezoid")
            q, p = joints(cols), poses(cols)
            assert np.all(np.isfinite(q)), text
            assert np.all((q >= ROBOT.lower) & (q <= ROBOT.upper)), text   # exactly, every row
            assert np.abs(forward(ROBOT, q, tool) - p).max() < 1e-9, text
            assert np.abs(p[-1, :3] - end).max() < 1e-9, text
            assert cols["v"][-1] == 0.0
            assert off_path(traj, cols) < 1e-9, text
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
    assert done >= sweep_count   # most programs run, at both cycle times
