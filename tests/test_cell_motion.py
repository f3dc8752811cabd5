"""The SCARA cell's motions: JUMP arches, pallets, tool offsets and user frames.

JUMPs are judged by the sampled stream (the TCP's z and the joints on every row); pallets by
their points, exactly; tools by the forward kinematics of the stream's joints against the
programmed TCP path; frames by the path they put out in the base frame."""

import math
from pathlib import Path

import numpy as np
import pytest

from limits import stream_ratios
from scaractl.errors import ProgramError
from scaractl.kinematics.robot import RobotConfigError, default_robot, load_robot
from scaractl.kinematics.scara import forward
from scaractl.lang import compile_program
from scaractl.motion.sampler import sample_all
from scaractl.motion.pieces import TIMED
from scaractl.motion.planned import build

ROBOT = default_robot()
SLACK = 1.05
PROGRAMS = Path(__file__).resolve().parent.parent / "programs"


def joints(cols):
    return np.column_stack([cols[c] for c in ("j1", "j2", "j3", "j4")])


def poses(cols):
    return np.column_stack([cols[c] for c in ("x", "y", "z", "phi")])


def run(text: str, cycle: float = 0.002, profile: str | None = None, robot=None):
    traj = build(compile_program(text, path="t.scr"), robot, profile=profile, cycle=cycle)
    return traj, sample_all(traj)


# -- JUMP ---------------------------------------------------------------------------------------

JUMP_100 = """START (300, -50, 20, 0)
JUMP (300, 50, 30, 0) LIMZ 100 ARCH 10, 15
"""


@pytest.mark.parametrize("profile", ["quintic", "scurve", "trapezoid"])
@pytest.mark.parametrize("cycle", [0.001, 0.004])
def test_jump_over_100_mm_lifts_arches_and_lowers_without_stopping(profile, cycle):
    traj, cols = run(JUMP_100, cycle, profile)
    z, xy = cols["z"], np.column_stack([cols["x"], cols["y"]])
    # one timed joint motion: lift, traverse and descent overlapped in time
    assert [p.kind for p in traj.pieces] == [TIMED]
    assert abs(z.max() - 100.0) < 1e-9                               # reaches LIMZ
    moving = (np.linalg.norm(xy - [300, -50], axis=1) > 1e-6) & (
        np.linalg.norm(xy - [300, 50], axis=1) > 1e-6)               # the traverse's rows
    assert moving.sum() > 10
    # the arch: the traverse starts once z has passed 10 mm below LIMZ and ends while z is
    # still 15 mm below it or higher (within a row's rise of those heights)
    top = np.argmax(z)
    assert z[moving & (np.arange(len(z)) <= top)].min() >= 90.0 - 1e-9
    assert z[moving & (np.arange(len(z)) >= top)].min() >= 85.0 - 1e-9
    first, last = np.flatnonzero(moving)[[0, -1]]
    rise = ROBOT.joint_speed[2] * cycle
    assert z[first] < 90.0 + rise and z[last] < 85.0 + rise
    assert not traj.notes                                            # the arch fits
    assert moving[np.argmax(z >= 100.0 - 1e-6)]                      # overlapped, not in turn
    # never at rest between lift and descent: some joint moves on every row in between
    step = np.abs(np.diff(joints(cols), axis=0)).max(axis=1)
    assert step[1:-2].min() > 0.0
    assert cols["v"][1:-1].min() > 0.0
    ratios = stream_ratios(traj, cols, ROBOT)
    for name, value in ratios.items():                    # a trapezoid's jerk is unbounded
        if profile != "trapezoid" or "jerk" not in name:
            assert value <= SLACK, (name, value)
    if profile != "trapezoid":                            # continuous acceleration
        accel = np.diff(joints(cols), 2, axis=0) / cycle**2
        jump = np.abs(np.diff(accel, axis=0)).max(axis=0)
        assert (jump <= np.asarray(ROBOT.joint_jerk) * cycle * SLACK).all()
    q = joints(cols)
    assert (q >= ROBOT.lower - 1e-9).all() and (q <= ROBOT.upper + 1e-9).all()
    # the last row: the target's joints by hand (lefty, as the home pose): r^2 = 92 500,
    # cos j2 = (r^2 - l1^2 - l2^2) / (2 l1 l2) = 0.1, j1 = atan2(y, x) - atan2(l2 sin j2,
    # l1 + l2 cos j2), j3 = z, j4 = phi - j1 - j2
    j2 = math.degrees(math.acos(0.1))
    j1 = math.degrees(math.atan2(50, 300) - math.atan2(150 * math.sin(math.radians(j2)),
                                                       250 + 150 * 0.1))
    assert np.abs(q[-1] - [j1, j2, 30.0, -j1 - j2]).max() < 1e-9, q[-1]
    assert np.abs(poses(cols)[-1] - [300, 50, 30, 0]).max() < 1e-9
    assert np.all(np.diff(cols["s"]) >= -1e-9) and np.all(np.diff(cols["progress"]) >= -1e-12)
    assert abs(cols["progress"][-1] - 1.0) < 1e-9


def test_jump_s_and_v_columns_are_the_tcps_arc_length_and_speed_through_the_arch():
    """With a tool that turns: s counts on through lift, corners, traverse and descent."""
    traj, cols = run("TOOL 1 = (20, 30, -10, 5)\nTOOL 1\nSTART (300, -150, 10, 0)\n"
                     "JUMP (200, 250, 10, 40) LIMZ 110 ARCH 30, 30\n", 0.0005)
    xyz = np.column_stack([cols["x"], cols["y"], cols["z"]])
    ds = np.linalg.norm(np.diff(xyz, axis=0), axis=1)
    assert np.abs(cols["s"] - np.concatenate([[0], np.cumsum(ds)])).max() < 1e-3   # of 619 mm
    v = ds / 0.0005
    assert np.abs((cols["v"][1:] + cols["v"][:-1]) / 2 - v).max() < 1e-5 * v.max()


def test_jump_default_limz_is_the_top_of_the_j3_stroke_and_default_arch_is_quiet():
    traj, cols = run("START (300, -50, 20, 0)\nJUMP (250, 100, 0, 30)\n")
    assert abs(cols["z"].max() - ROBOT.joint_max[2]) < 1e-6
    assert cols["j3"].max() <= ROBOT.joint_max[2]
    assert not traj.notes                      # the default ARCH fits silently


def test_a_limz_statement_sets_the_height_of_the_jumps_after_it():
    traj, cols = run("START (300, -50, 20, 0)\nLIMZ 60\nARCH 10, 10\nJUMP (300, 50, 20, 0)\n"
                     "JUMP (300, -50, 20, 0) LIMZ 90\n")
    seg = cols["segment"]
    assert abs(cols["z"][seg == 0].max() - 60) < 1e-9
    assert abs(cols["z"][seg == 1].max() - 90) < 1e-9


def test_a_short_traverse_lowers_the_peak_and_keeps_the_arch_heights():
    """100 mm of lift, 10 mm across, ARCH 90, 90: the traverse may start 30 mm up; the tool
    comes down before it reaches LIMZ, since waiting at the top would take longer."""
    text = "START (300, -5, 20, 0)\nJUMP (300, 5, 20, 0) LIMZ 120 ARCH 90, 90\n"
    traj, cols = run(text)
    gate, _ = run(text.replace("ARCH 90, 90", "ARCH 0, 0"))
    assert not traj.notes
    z = cols["z"]
    assert 30.0 <= z.max() < 120.0 - 1.0                   # lower than LIMZ, above the arch
    moving = np.abs(cols["y"] - np.clip(cols["y"], -5 + 1e-6, 5 - 1e-6)) == 0   # off both ends
    assert z[moving].min() >= 30.0 - 1e-9
    assert traj.duration < 0.8 * gate.duration


def test_arch_zero_runs_lift_traverse_and_descent_in_turn():
    """ARCH 0, 0: the traverse starts at LIMZ, when the lift has stopped, and the descent
    when the traverse has: exactly as long as the three MOVJs one after the other."""
    traj, cols = run("START (300, -50, 20, 0)\nJUMP (300, 50, 20, 0) LIMZ 80 ARCH 0, 0\n", 0.001)
    moving = np.abs(cols["y"] - np.clip(cols["y"], -50 + 1e-6, 50 - 1e-6)) == 0
    assert np.abs(cols["z"][moving] - 80.0).max() < 1e-9
    turn, _ = run("START (300, -50, 20, 0)\nMOVJ (300, -50, 80, 0)\nMOVJ (300, 50, 80, 0)\n"
                  "MOVJ (300, 50, 20, 0)\n", 0.001)
    assert abs(traj.duration - turn.duration) < 1e-9


def test_a_jump_whose_arch_takes_its_descent_whole_stops_before_the_next_move():
    """The JUMP's descent corner ends where the MOVJ after it begins, at an angle (the ZONE
    between them has no descent left to round): the junction is a stop, and every row is
    within the joint limits (the sweep found j1 at 40 times its acceleration limit when the
    corner's junctions skipped the angle check)."""
    text = ("TOOL 1 = (8.700, 13.174, -5.275, 4.154)\nTOOL 1\nACCEL 780.9\nDECEL 575.0\n"
            "SPEED 91.574\nJERK 62954\nSTART (280, 0, 50, 0)\n"
            "SPLINE (272.462, -27.714, 53.339, 0.000) (275.978, -54.329, 56.678, 0.000) "
            "(287.961, -80.102, 60.017, 0.000) ZONE=17.33\n"
            "MOVL (222.370, -239.062, 110.591, 9.205)\n"
            "JUMP (197.044, 299.340, 115.828, 9.205) ZONE=16.64\n"
            "MOVJ (367.356, 76.444, 119.103, 9.205) ZONE=0.72\n"
            "SPEED 51.917 AT 0.158 s\nSPEED 160.185 AT 0.351 s\n")
    for cycle in (0.001, 0.004):
        traj = build(compile_program(text, path="t.scr"), cycle=cycle)
        cols = sample_all(traj)          # raises if a joint's sampled speed or accel is over
        assert cols["v"][-1] == 0.0


def test_jump_with_tool_changes_the_hand_like_movj():
    traj, cols = run("TOOL 1 = (0, 30, -10, 0)\nTOOL 1\nSTART (300, -50, 20, 0)\n"
                     "HAND righty\nJUMP (250, 100, 0, 30) LIMZ 110\n")
    assert cols["j2"][-1] < 0
    tool = (0, 30, -10, 0)
    assert np.abs(forward(ROBOT, joints(cols), tool) - poses(cols)).max() < 1e-9
    assert abs(cols["z"].max() - 110) < 1e-9


@pytest.mark.parametrize("profile", ["quintic", "scurve"])
def test_jump3_lifts_traverses_and_lowers_on_straight_lines_of_the_tcp(profile):
    traj, cols = run("SPEED 300\nACCEL 3000\nDECEL 3000\nSTART (300, -50, 20, 0)\n"
                     "JUMP3 (300, 50, 30, 20) LIMZ 100 ARCH 10, 15\n", 0.001, profile)
    assert {p.move for p in traj.pieces} == {0} and all(p.cartesian for p in traj.pieces)
    x, y, z = cols["x"], cols["y"], cols["z"]
    assert np.abs(x - 300).max() < 1e-9            # all in the vertical plane x = 300
    assert abs(z.max() - 100) < 1e-9
    lifting = z < 90 - 1e-6                        # below the arch: straight up or down
    start, end = lifting & (cols["t"] < traj.duration / 2), lifting & (cols["t"] > traj.duration / 2)
    assert np.abs(y[start] + 50).max() < 1e-9 and np.abs(y[(z < 85 - 1e-6) & end] - 50).max() < 1e-9
    moving = (np.abs(y + 50) > 1e-6) & (np.abs(y - 50) > 1e-6)
    assert z[moving].min() >= 85 - 1e-6            # the arch: 10 mm below LIMZ, 15 mm below it
    assert cols["v"][1:-1].min() > 0.0             # never at rest in between
    ratios = stream_ratios(traj, cols, ROBOT)
    assert max(ratios.values()) <= SLACK, ratios
    assert np.abs(poses(cols)[-1] - [300, 50, 30, 20]).max() < 1e-9


# -- pallets ------------------------------------------------------------------------------------

PALLET = """P1 = (200, -60, 10, 0)
P2 = (290, -60, 10, 0)
P3 = (200, 20, 30, 20)
PALLET tray, P1, P2, P3, 3, 4
"""


def targets(text: str):
    return [np.array(m.target.values) for m in compile_program(text).moves]


def test_pallet_points_count_row_by_row_and_hit_the_corners_exactly():
    moves = "".join(f"MOVL PALLET(tray, {i})\n" for i in range(1, 13))
    got = targets(PALLET + moves + "MOVL PALLET(tray, 2, 3)\nMOVL PALLET(tray, 2, 2)\n")
    p1, p2, p3 = np.array([200, -60, 10, 0.]), np.array([290, -60, 10, 0.]), np.array([200, 20, 30, 20.])
    assert (got[0] == p1).all() and (got[3] == p2).all() and (got[8] == p3).all()
    assert (got[11] == p2 + p3 - p1).all()
    # row by row: point 6 is row 2, column 2; the centre of the 3 x 4 grid lies between
    # row 2's columns 2 and 3, the middle of P2 and P3
    assert (got[5] == got[13]).all() and (got[6] == got[12]).all()
    assert np.abs((got[5] + got[6]) / 2 - (p2 + p3) / 2).max() < 1e-12
    assert np.abs(np.mean(got[:12], axis=0) - (p2 + p3) / 2).max() < 1e-12
    assert np.abs(got[1] - (p1 + (p2 - p1) / 3)).max() < 1e-12


def test_pallet_of_one_row_or_column():
    got = targets("PALLET row, (200, 0, 10, 0), (260, 0, 10, 0), (200, 50, 10, 0), 1, 4\n"
                  "MOVL PALLET(row, 4)\nMOVL PALLET(row, 1, 2)\n")
    assert (got[0] == [260, 0, 10, 0]).all() and (got[1] == [220, 0, 10, 0]).all()


# -- tools --------------------------------------------------------------------------------------

TOOL_PATH = """TOOL 2 = (25, 40, -20, 15)
TOOL 2
START (300, -50, 20, 0)
SPEED 150
ACCEL 1500
DECEL 1500
MOVL (300, 50, 20, 30)
MOVC (250, 100, 20, 30) (200, 50, 20, 60)
"""


@pytest.mark.parametrize("cycle", [0.001, 0.004])
def test_tool_offset_forward_kinematics_of_the_stream_is_the_programmed_tcp_path(cycle):
    traj, cols = run(TOOL_PATH, cycle)
    tool = (25, 40, -20, 15)
    q, pose = joints(cols), poses(cols)
    tcp = forward(ROBOT, q, tool)
    assert np.abs(tcp - pose).max() < 1e-9
    line = cols["segment"] == 0
    assert np.abs(tcp[line, 0] - 300).max() < 1e-9 and np.abs(tcp[line, 2] - 20).max() < 1e-9
    arc = cols["segment"] == 1           # the circle through (300, 50), (250, 100), (200, 50)
    r = np.hypot(tcp[arc, 0] - 250, tcp[arc, 1] - 50)
    assert np.abs(r - 50).max() < 1e-9
    # the flange is not the TCP: it runs 47 mm off the path
    flange = forward(ROBOT, q)
    assert np.abs(flange[line, 0] - 300).max() > 10
    ratios = stream_ratios(traj, cols, ROBOT)
    assert max(ratios.values()) <= SLACK, ratios


def test_a_pure_j4_turn_swings_an_offset_tcp_on_a_circle():
    traj, cols = run("TOOL 1 = (40, 0, 0, 0)\nTOOL 1\nSTART J(10, 80, 50, -90)\n"
                     "MOVJ J(10, 80, 50, 90)\n")
    q = joints(cols)
    assert np.ptp(q[:, :3], axis=0).max() < 1e-12               # only j4 turns
    centre = forward(ROBOT, q[0])[:2]                            # the flange stays
    r = np.hypot(cols["x"] - centre[0], cols["y"] - centre[1])
    assert np.abs(r - 40).max() < 1e-9
    angle = np.degrees(np.arctan2(cols["y"] - centre[1], cols["x"] - centre[0]))
    assert abs(angle[0] - 0.0) < 1e-9 and abs(abs(angle[-1]) - 180.0) < 1e-9   # half a turn
    assert np.ptp(cols["z"]) < 1e-12
    assert abs(cols["s"][-1] - math.pi * 40) < 1e-3              # the TCP's arc length


def test_tools_from_the_robot_file(tmp_path):
    text = (Path(__file__).resolve().parent.parent / "scaractl/robots/paper_scara.toml").read_text()
    path = tmp_path / "r.toml"
    path.write_text(text + "\n[tools]\n1 = [0.0, 35.0, -25.0, 0.0]\n")
    robot = load_robot(path)
    assert robot.tool(1) == (0.0, 35.0, -25.0, 0.0) and robot.tool(0) == (0, 0, 0, 0)
    program = compile_program("TOOL 1\nMOVJ (300, 0, 50, 0)\n", robot=robot)
    assert program.moves[0].tool == (0.0, 35.0, -25.0, 0.0)
    traj = build(program, robot)
    cols = sample_all(traj)
    assert np.abs(poses(cols)[-1] - [300, 0, 50, 0]).max() < 1e-9
    assert abs(cols["j3"][-1] - 75.0) < 1e-9                    # the flange is 25 mm higher


@pytest.mark.parametrize("table, words", [
    ("[tools]\nx = [0, 0, 0, 0]\n", "[tools] x: a tool is numbered 1..15"),
    ("[tools]\n0 = [0, 0, 0, 0]\n", "[tools] 0: a tool is numbered 1..15"),
    ("[tools]\n1 = [0, 0, 0]\n", "[tools] 1 must be 4 finite numbers"),
    ("[tools]\n2 = [0, 0, 0, nan]\n", "[tools] 2 must be 4 finite numbers"),
    ("tools = 3\n", "[tools] must be a table"),
])
def test_robot_file_tools_are_checked_key_by_key(tmp_path, table, words):
    text = (Path(__file__).resolve().parent.parent / "scaractl/robots/paper_scara.toml").read_text()
    path = tmp_path / "r.toml"
    path.write_text(table + text if table.startswith("tools") else text + "\n" + table)
    with pytest.raises(RobotConfigError) as error:
        load_robot(path)
    assert words in str(error.value)


# -- user frames --------------------------------------------------------------------------------

SQUARE = """SPEED 80
ACCEL 800
DECEL 800
{frame}
START (0, 0, 40, 0){in_}
MOVL (60, 0, 40, 0){in_}
MOVL (60, 60, 40, 0){in_}
MOVL (0, 60, 40, 0){in_}
MOVL (0, 0, 40, 0){in_}
"""


def rotate(points, origin, degrees):
    c, s = math.cos(math.radians(degrees)), math.sin(math.radians(degrees))
    x, y = points[:, 0], points[:, 1]
    return np.column_stack([origin[0] + c * x - s * y, origin[1] + s * x + c * y])


@pytest.mark.parametrize("frame, in_", [
    ("FRAME fixture = (220, -80, 10, 30)\nFRAME fixture", ""),
    ("FRAME fixture = (220, -80, 10, 30)", " IN fixture"),
])
def test_a_square_in_a_frame_rotated_30_deg_comes_out_rotated(frame, in_):
    traj, cols = run(SQUARE.format(frame=frame, in_=in_))
    corners = np.array([[0, 0], [60, 0], [60, 60], [0, 60], [0, 0]], float)
    want = rotate(corners, (220, -80), 30)
    ends = np.array([m.target.values for m in traj.program.moves])
    assert np.abs(ends[:, :2] - want[1:]).max() < 1e-9
    got = np.column_stack([cols["x"], cols["y"]])
    assert np.abs(got[0] - want[0]).max() < 1e-9 and np.abs(got[-1] - want[-1]).max() < 1e-9
    assert np.abs(cols["z"] - 50).max() < 1e-9 and np.abs(cols["phi"] - 30).max() < 1e-9
    for k in range(4):          # every row of each edge on the rotated square's edge
        edge = want[k + 1] - want[k]
        heading = math.degrees(math.atan2(edge[1], edge[0]))
        assert abs((heading - 30 - 90 * k + 180) % 360 - 180) < 1e-9
        d = got[cols["segment"] == k] - want[k]
        across = (d[:, 0] * edge[1] - d[:, 1] * edge[0]) / np.hypot(*edge)
        along = (d @ edge) / np.hypot(*edge)
        assert np.abs(across).max() < 1e-9 and along.min() > -1e-9 and along.max() < 60 + 1e-9


def test_here_reads_in_the_frame_in_force_and_frame_base_returns():
    got = targets("FRAME f = (100, 100, 0, 90)\nMOVL (300, 0, 50, 0)\nFRAME f\n"
                  "MOVL HERE + (10, 0, 0, 0)\nFRAME BASE\nMOVL HERE + (10, 0, 0, 0)\n")
    assert np.abs(got[1] - [300, 10, 50, 0]).max() < 1e-9        # frame x is base y
    assert np.abs(got[2] - [310, 10, 50, 0]).max() < 1e-9


def test_a_frames_arc_and_spline_points_are_all_converted():
    got = compile_program("FRAME f = (250, 0, 0, 90)\nFRAME f\nMOVC (10, 0, 50, 0) (0, 10, 50, 0)\n"
                          "SPLINE (10, 10, 50, 0) (20, 0, 50, 0) (0, 0, 50, 0) IN f\n").moves
    assert np.allclose([t.values for t in got[0].targets], [(250, 10, 50, 90), (240, 0, 50, 90)],
                       rtol=0, atol=1e-12)
    assert np.allclose([t.values[:2] for t in got[1].targets], [[240, 10], [250, 20], [250, 0]])


# -- the program --------------------------------------------------------------------------------

def test_palletize_12_runs_and_places_every_part_on_its_pallet_point():
    path = PROGRAMS / "palletize_12.scr"
    program = compile_program(path.read_text(), path=str(path))
    traj = build(program)
    cols = sample_all(traj)
    jumps = [m for m in program.moves if m.kind == "JUMP"]
    assert len(jumps) == 25 and all(m.tool == (0.0, 35.0, -25.0, 0.0) for m in jumps)
    places = [m.target.values for m in jumps[1:-1:2]]
    # the pallet's points: (20 + 40 c, 20 + 40 r) in the table's frame, turned 30 deg
    grid = np.array([[20 + 40 * c, 20 + 40 * r] for r in range(3) for c in range(4)], float)
    assert np.abs(np.array(places)[:, :2] - rotate(grid, (60, 150), 30)).max() < 1e-9
    seg = cols["segment"].astype(int)
    tool = (0, 35, -25, 0)
    assert np.abs(forward(ROBOT, joints(cols), tool) - poses(cols)).max() < 1e-9
    for k, move in enumerate(program.moves):
        if move.kind == "JUMP":
            rows = np.flatnonzero(seg == k)
            # up towards LIMZ, never below the arch's heights (25 mm below it) on the way
            assert 75.0 - 1e-9 <= cols["z"][rows].max() <= 100.0 + 1e-9
            held = np.flatnonzero(seg == k + 1) if k + 1 < len(program.moves) else [-1]
            assert np.abs(poses(cols)[held] - move.target.values).max() < 1e-9   # it arrived
    ratios = stream_ratios(traj, cols, ROBOT)
    assert max(ratios.values()) <= SLACK, ratios


# -- wrong uses ---------------------------------------------------------------------------------

# (program, line, column, words): found when the program is compiled
COMPILE_ERRORS = [
    # syntax
    ("JUMP", 1, 5, "missing argument: JUMP is written JUMP target [LIMZ z] [ARCH a, b]"),
    ("JUMP (300, 0, 50, 0) LIMZ", 1, 26, "missing value after LIMZ"),
    ("JUMP (300, 0, 50, 0) ARCH 5", 1, 28, "ARCH needs two values: ARCH a, b"),
    ("JUMP (300, 0, 50, 0) F=3", 1, 22, "unknown option 'F' for JUMP"),
    ("PALLET p, (200, 0, 0, 0)", 1, 25, "PALLET is written PALLET name, P1, P2, P3, rows, columns"),
    ("TOOL x", 1, 6, "unexpected name 'x': TOOL is written TOOL n"),
    ("FRAME", 1, 6, "FRAME is written FRAME name, FRAME name = (x, y, z, rot) or FRAME BASE"),
    ("MOVL (300, 0, 50, 0) IN", 1, 24, "missing frame name after IN"),
    ("MOVL PALLET(p)", 1, 14, "PALLET(name, ...) needs a point number, or a row and a column"),
    ("IN = 3", 1, 1, "'IN' is a keyword of the language"),
    ("Tool = 3", 1, 6, "unexpected '=': TOOL is written TOOL n"),
    # values
    ("JUMP (300, 50, 20, 0) LIMZ 200", 1, 28, "LIMZ 200 mm is out of the j3 stroke: the TCP's z reaches 0..150 mm"),
    ("TOOL 1 = (0, 0, 30, 0)\nTOOL 1\nLIMZ 10", 3, 6, "LIMZ 10 mm is out of the j3 stroke: the TCP's z reaches 30..180 mm with the tool"),
    ("JUMP (300, 50, 20, 0) ARCH -5, 10", 1, 28, "ARCH must be >= 0 mm, got -5"),
    ("ARCH 5, 10 s", 1, 9, "ARCH is a length"),
    ("JUMP (300, 50, 20, 0) V=30", 1, 23, "V= does not apply to JUMP"),
    ("JUMP3 (300, 50, 20, 0) VJ=30%", 1, 24, "VJ= applies to MOVJ only, not JUMP3"),
    ("JUMP3 (300, 50, 20, 0) LIMZ 151", 1, 29, "LIMZ 151 mm is out of the j3 stroke"),
    ("JUMP (300, 50, 20, 0) LIMZ 90 LIMZ 80", 1, 31, "option LIMZ= is given twice"),
    ("PALLET p, (200, 0, 0, 0), (250, 0, 0, 0), (300, 0, 0, 0), 3, 4", 1, 1, "PALLET p: its corners P1 (200, 0, 0), P2 (250, 0, 0) and P3 (300, 0, 0) lie in a line"),
    ("PALLET p, (200, 0, 0, 0), (200, 0, 0, 0), (200, 50, 0, 0), 3, 4", 1, 1, "lie in a line"),
    ("PALLET p, (200, 0, 0, 0), (250, 0, 0, 0), (200, 50, 0, 0), 0, 4", 1, 60, "PALLET rows = 0 is out of range: allowed >= 1"),
    ("PALLET p, (200, 0, 0, 0), (250, 0, 0, 0), (200, 50, 0, 0), 3, 2.5", 1, 63, "PALLET columns must be a whole number, got 2.5"),
    ("PALLET p, (200, 0, 0, 0), (250, 0, 0, 0), (200, 50, 0, 0), 3 mm, 2", 1, 60, "PALLET rows is a count"),
    ("PALLET p, J(0, 90, 0, 0), (250, 0, 0, 0), (200, 50, 0, 0), 3, 2", 1, 11, "corner P1 must be a Cartesian point"),
    ("PALLET p, (200, 0, 0, 0), (250, 0, 0, 0), (200, 50, 0, 0), 3, 4\nMOVL PALLET(p, 13)", 2, 16, "the point of PALLET p = 13 is out of range: allowed 1..12"),
    ("PALLET p, (200, 0, 0, 0), (250, 0, 0, 0), (200, 50, 0, 0), 3, 4\nMOVL PALLET(p, 4, 1)", 2, 16, "the row of PALLET p = 4 is out of range: allowed 1..3"),
    ("PALLET p, (200, 0, 0, 0), (250, 0, 0, 0), (200, 50, 0, 0), 3, 4\nMOVL PALLET(p, 0.5)", 2, 16, "must be a whole number"),
    ("MOVL PALLET(q, 1)", 1, 13, "unknown pallet 'q' (defined: none)"),
    ("TOOL 3", 1, 6, "unknown tool 3 (defined: none)"),
    ("TOOL 1 = (0, 0, 0, 0)\nTOOL 4", 2, 6, "unknown tool 4 (defined: 1)"),
    ("TOOL 16", 1, 6, "TOOL = 16 is out of range: allowed 0..15"),
    ("TOOL 1.5", 1, 6, "TOOL must be a whole number"),
    ("TOOL 0 = (0, 0, 10, 0)", 1, 6, "TOOL 0 is the flange"),
    ("TOOL 1 = J(0, 0, 10, 0)", 1, 10, "a tool's offset is (x, y, z, phi) from the flange"),
    ("FRAME fx", 1, 7, "unknown frame 'fx' (defined: none)"),
    ("FRAME fixture = (0, 0, 0, 0)\nMOVL (300, 0, 50, 0) IN fixtur", 2, 25, "unknown frame 'fixtur' (defined: fixture)"),
    ("FRAME base = (0, 0, 0, 10)", 1, 7, "'base' cannot name a frame"),
    ("FRAME f = (0, 0, 0, 10)\nMOVJ J(0, 90, 0, 0) IN f", 2, 6, "IN f applies to Cartesian targets, got a joint point 'J(0, 90, 0, 0)'"),
    ("FRAME f = J(0, 0, 10, 0)", 1, 11, "a frame is (x, y, z, rot)"),
]


@pytest.mark.parametrize("text, line, column, words", COMPILE_ERRORS)
def test_wrong_cell_statements_are_named_at_their_place(text, line, column, words):
    with pytest.raises(ProgramError) as error:
        compile_program(text + "\n")
    d = error.value.diagnostics[0]
    assert (d.span.line, d.span.column) == (line, column), d.message
    assert words in d.message, d.message


# found when the program is planned (they need the arm's joints at the JUMP's start)
PLAN_ERRORS = [
    ("START (300, 0, 100, 0)\nJUMP (300, 50, 20, 0) LIMZ 80", 2, 1, "JUMP's LIMZ 80 mm is below its start's z = 100.000 mm"),
    ("START (300, 0, 10, 0)\nJUMP (300, 50, 90, 0) LIMZ 80", 2, 1, "JUMP's LIMZ 80 mm is below its target's z = 90.000 mm"),
    ("START (300, 0, 60, 0)\nJUMP (300, 50, 20, 0) LIMZ 80 ARCH 30, 10", 2, 1, "ARCH 30 mm is longer than the JUMP's lift (20.000 mm"),
    ("START (300, 0, 60, 0)\nJUMP (300, 50, 20, 0) LIMZ 80 ARCH 10, 61", 2, 1, "ARCH 61 mm is longer than the JUMP's descent (60.000 mm"),
    ("START (300, 0, 60, 0)\nJUMP (450, 50, 20, 0)", 2, 6, "out of reach"),
    ("START (300, 0, 60, 0)\nJUMP3 (300, 50, 70, 0) LIMZ 65", 2, 1, "JUMP3's LIMZ 65 mm is below its target's z"),
    ("START (300, 0, 60, 0)\nJUMP3 (300, 0, 20, 30)", 2, 1, "JUMP3 does not move the tool at LIMZ, only turns it"),
    ("START (300, 0, 60, 0)\nMOVJ (300, 10, 60, 0)\nHAND righty\nJUMP3 (300, 50, 20, 0)", 4, 1, "JUMP3 cannot change the elbow from lefty to righty"),
]


@pytest.mark.parametrize("text, line, column, words", PLAN_ERRORS)
def test_wrong_jumps_are_named_at_their_line(text, line, column, words):
    with pytest.raises(ProgramError) as error:
        build(compile_program(text + "\n", path="t.scr"))
    d = error.value.diagnostics[0]
    assert (d.span.line, d.span.column) == (line, column), d.message
    assert words in d.message, d.message
