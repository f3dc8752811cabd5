"""Paths, kinematics and the sampled stream of whole programs."""

import math
import re
from pathlib import Path

import numpy as np
import pytest

from limits import stream_ratios
from scaractl.errors import ProgramError
from scaractl.geometry import Arc, GeometryError, Spline
from scaractl.kinematics.robot import RobotConfigError, default_robot, load_robot
from scaractl.kinematics.scara import forward, inverse, inverse_point
from scaractl.lang import compile_program, load_program
from scaractl.motion.sampler import sample_all, sample_count
from scaractl.motion.pieces import SPLINE
from scaractl.motion.planned import build

ROOT = Path(__file__).resolve().parents[1]
ROBOT = default_robot()
SLACK = 1.05         # sampled differences over an exact plan's peaks (as tests/test_cell_motion)


def stream(text, **kw):
    traj = build(compile_program(text, path="t.scr"), **kw)
    return traj, sample_all(traj)


def joints(cols):
    return np.column_stack([cols[c] for c in ("j1", "j2", "j3", "j4")])


def poses(cols):
    return np.column_stack([cols[c] for c in ("x", "y", "z", "phi")])


@pytest.mark.parametrize("path", sorted((ROOT / "programs").glob("*.scr")), ids=lambda p: p.name)
def test_shipped_programs_stream_with_exact_kinematics(path):
    traj = build(load_program(path))
    cols = sample_all(traj)
    q, p = joints(cols), poses(cols)
    assert np.all(np.isfinite(q)) and np.all(np.isfinite(p))
    tools = np.array([m.tool for m in traj.program.moves])[cols["segment"].astype(int)]
    assert np.abs(forward(ROBOT, q, tools) - p).max() < 1e-9      # the TCP of each move's tool
    assert np.all(q >= ROBOT.lower - 1e-9) and np.all(q <= ROBOT.upper + 1e-9)
    t = cols["t"]
    # every row on the cycle grid; the last is the first at or after the end, holding the end
    assert np.array_equal(t, np.arange(len(t)) * traj.cycle)
    assert t[-2] < traj.duration <= t[-1] + 1e-9 * traj.cycle
    assert len(t) == sample_count(traj.duration, traj.cycle)
    assert cols["v"][-1] == 0.0 and cols["a"][-1] == 0.0 and cols["jerk"][-1] == 0.0
    assert np.abs(np.diff(q, axis=0)).max() < 5.0          # no jumps (j4 and j1 continuous)


#: Joints by hand for the built-in arm (l1 = 250, l2 = 150 mm, z offset 0): (pose, hand, joints).
HAND_JOINTS = [
    ((400, 0, 0, 0), "lefty", (0, 0, 0, 0)),                # stretched along x: (l1 + l2, 0)
    ((250, 150, 20, 90), "lefty", (0, 90, 20, 0)),          # (l1, l2): the forearm at 90 deg
    ((250, -150, 20, -90), "righty", (0, -90, 20, 0)),
    ((150, 250, 35, 0), "righty", (90, -90, 35, 0)),        # upper arm along y, forearm along x
    ((-150, 250, 0, 180), "lefty", (90, 90, 0, 0)),         # the forearm back along -x
    ((0, 400, 150, 45), "lefty", (90, 0, 150, -45)),        # stretched along y, top of the stroke
    # r = 200: cos j2 = (200^2 - 250^2 - 150^2) / (2 250 150) = -0.6, sin j2 = 0.8;
    # j1 = -90 - atan2(150 * 0.8, 250 - 150 * 0.6) = -90 - atan2(3, 4); j4 = 30 - j1 - j2 = 30
    ((0, -200, 10, 30), "lefty", (-90 - math.degrees(math.atan2(3, 4)),
                                  90 + math.degrees(math.atan2(3, 4)), 10, 30)),
]


@pytest.mark.parametrize("pose, hand, joints", HAND_JOINTS)
def test_kinematics_meets_joint_values_by_hand(pose, hand, joints):
    """Forward and inverse kinematics against joint values worked out by hand (x = l1 cos j1 +
    l2 cos(j1 + j2), y likewise, z = j3, phi = j1 + j2 + j4), not against each other."""
    q, ok = inverse(ROBOT, np.array([pose], float), hand)
    assert ok.all() and np.abs(q[0] - joints).max() < 1e-9, q[0]
    assert np.abs(forward(ROBOT, np.array([joints], float))[0] - pose).max() < 1e-9
    point = inverse_point(ROBOT, *map(float, pose), hand, 0.0)
    assert point is not None and np.abs(np.asarray(point) - joints).max() < 1e-9
    # a tool 10 mm along the flange's x and 5 mm below it, turned 15 deg: at the flange's yaw
    # j1 + j2 + j4, its TCP lies 10 mm along that direction
    yaw = math.radians(joints[0] + joints[1] + joints[3])
    tcp = forward(ROBOT, np.array([joints], float), tool=(10.0, 0.0, -5.0, 15.0))[0]
    assert np.abs(tcp - [pose[0] + 10 * math.cos(yaw), pose[1] + 10 * math.sin(yaw),
                         pose[2] - 5, pose[3] + 15]).max() < 1e-9


def test_one_point_inverse_is_the_arrays_inverse():
    """inverse_point (floats, a move's end) gives inverse's joints, j1 branch included, and
    None where inverse marks the point out of reach."""
    robot = default_robot()
    rng = np.random.default_rng(5)
    for _ in range(500):
        r, a = rng.uniform(95, 405), rng.uniform(-np.pi, np.pi)
        pose = (r * np.cos(a), r * np.sin(a), rng.uniform(0, 150), rng.uniform(-400, 400))
        hand, ref = str(rng.choice(["lefty", "righty"])), float(rng.uniform(-700, 700))
        q, ok = inverse(robot, np.array([pose]), hand, ref)
        mine = inverse_point(robot, *pose, hand, ref)
        if not ok[0]:
            assert mine is None
        else:
            assert np.abs(mine - q[0]).max() < 1e-9


def test_samples_lie_on_the_programmed_line_and_arc():
    _, cols = stream("ACCEL 100\nSPEED 30\nSTART (200, -100, 50, 0)\nMOVL (300, -100, 50, 0)\n"
                     "MOVC (335.355339059, -85.355339059, 50, 0) (350, -50, 50, 0)\n")
    p = poses(cols)
    line = cols["segment"] == 0
    assert np.abs(p[line, 1] + 100).max() < 1e-9 and np.abs(p[line, 2] - 50).max() < 1e-9
    arc = cols["segment"] == 1
    r = np.hypot(p[arc, 0] - 300, p[arc, 1] + 50)
    assert np.abs(r - 50).max() < 1e-6
    assert np.abs(p[-1, :3] - [350, -50, 50]).max() < 1e-9


def test_line_into_tangent_arc_keeps_its_speed():
    traj, cols = stream("ACCEL 100\nSPEED 30\nSTART (200, -100, 50, 0)\nMOVL (300, -100, 50, 0)\n"
                        "MOVC (335.355339059, -85.355339059, 50, 0) (350, -50, 50, 0)\n")
    k = np.flatnonzero(np.diff(cols["segment"]))[0]
    assert cols["v"][k] == pytest.approx(30.0) and cols["v"][k + 1] == pytest.approx(30.0)


def test_corner_stops_at_zone_0_and_is_rounded_at_zone_5():
    text = "ACCEL 100\nSPEED 30\nSTART (300, -50, 50, 0)\nMOVL (300, 50, 50, 0) ZONE={z}\nMOVL (200, 50, 50, 0)\n"
    traj0, sharp = stream(text.format(z=0))
    junction = traj0.plan.section_times()[1, 0]
    assert traj0.plan.profile(np.array([junction]), 1)[0] == pytest.approx(0.0, abs=1e-9)
    corner = np.argmin(np.hypot(sharp["x"] - 300, sharp["y"] - 50))
    assert sharp["v"][corner] < 1e-3
    traj, round_ = stream(text.format(z=5))
    # the corner path between the lines, in parts where its speed limit curve varies
    corner = traj.pieces[1:-1]
    assert corner and all(p.corner for p in corner) and not traj.pieces[0].corner
    assert not [n for n in traj.notes if "ZONE" in n.message]     # the zone fits as written
    # it starts 5 mm before the corner, ends 5 mm after; its parts meet end to start
    ends = np.array([c.curve.point(np.array([0.0, c.curve.length])) for c in corner])
    assert np.allclose([ends[0, 0], ends[-1, 1]], [[300, 45, 50], [295, 50, 50]], atol=1e-9)
    assert np.allclose(ends[1:, 0], ends[:-1, 1], atol=1e-9)
    d = np.hypot(round_["x"] - 300, round_["y"] - 50)
    assert 0 < d.min() < 5 * np.sqrt(0.5)        # inside the corner's triangle
    near = d < 8
    assert round_["v"][near].min() > 10          # passed without stopping


def test_line_that_leaves_the_workspace_is_rejected_with_its_line():
    with pytest.raises(ProgramError) as info:
        build(compile_program("START (300, -200, 50, 0)\nSPEED 30\nMOVL (190, 60, 50, 0)\n"
                              "MOVL (-190, 60, 50, 0)\n", path="t.scr"))
    d = info.value.diagnostics[0]
    assert d.span.line == 4 and "leaves the arm's reach" in d.message
    assert d.hint.startswith("get there with MOVJ instead")    # (-190, 60) is within the limits


def test_unreachable_target_names_its_position():
    with pytest.raises(ProgramError) as info:
        build(compile_program("P1 = (500, 0, 50, 0)\nMOVJ P1\n", path="t.scr"))
    d = info.value.diagnostics[0]
    assert (d.span.line, d.span.column) == (2, 6) and "out of reach: r = 500.000 mm" in d.message


def test_degenerate_arcs_are_errors():
    for via in ("(300, 0, 50, 0)", "(350, 0, 50, 0)"):
        with pytest.raises(ProgramError) as info:
            build(compile_program(f"START (300, 0, 50, 0)\nMOVC {via} (380, 0, 50, 0)\n", path="t.scr"))
        assert info.value.diagnostics[0].span.line == 2
    with pytest.raises(GeometryError):
        Arc.through([0, 0, 0], [1, 1, 1], [2, 2, 2])


def test_joint_speed_near_the_stretched_arm_is_slowed_not_refused():
    """A fast line across the stretched arm (r up to 399.98 mm): the tool slows down where
    j1 and j2 would exceed their speed, and the note says which joint."""
    traj = build(compile_program("ACCEL 50000\nDECEL 50000\nSTART (399.8, -12, 50, 0)\n"
                                 "MOVL (399.8, 12, 50, 0) V=5000\n", path="t.scr"))
    cols = sample_all(traj)
    rate = np.abs(np.diff(joints(cols), axis=0)) / traj.cycle
    assert np.all(rate <= np.asarray(ROBOT.joint_speed) * 1.05)
    assert np.abs(forward(ROBOT, joints(cols)) - poses(cols)).max() < 1e-9
    assert any("speed lowered" in n.message and "j" in n.message for n in traj.notes)
    assert traj.notes[0].span.line == 4


def test_spline_passes_through_its_points_with_arc_length_below_a_micrometre():
    pts = np.array([[250, 0, 50], [300, 50, 50], [250, 120, 60], [200, 150, 50]], float)
    sp = Spline(pts)
    s = np.linspace(0, sp.length, 20001)
    assert np.abs(sp.arc_length(sp.parameter(s)) - s).max() < 1e-6
    dense = sp.curve(np.linspace(0, sp._u[-1], 400001))
    assert np.linalg.norm(np.diff(dense, axis=0), axis=1).sum() == pytest.approx(sp.length, abs=1e-6)
    _, cols = stream("SPEED 20\nSTART (250, 0, 50, 0)\nSPLINE (300, 50, 50, 0) (250, 120, 60, 0) (200, 150, 50, 0)\n")
    p = poses(cols)[:, :3]
    for point in pts[1:]:
        assert np.linalg.norm(p - point, axis=1).min() < 20 * 0.002


def robot_file(tmp_path, text):
    base = (ROOT / "scaractl/robots/paper_scara.toml").read_text()
    path = tmp_path / "robot.toml"
    path.write_text(base.split("[quintic]")[0] + text)
    return path


def test_quintic_tuning_factors_come_from_the_robot_file(tmp_path):
    """k1 = k2 = 0.5 doubles the zones: 2 s each for 0 -> 50 mm/s at 100 mm/s^2, 50 mm long."""
    robot = load_robot(robot_file(tmp_path, "[quintic]\nk1 = 0.5\nk2 = 0.5\n"))
    program = compile_program("SPEED 50\nACCEL 100\nDECEL 100\nSTART (200, 0, 0, 0)\n"
                              "MOVL (200, 300, 0, 0)\n", path="t.scr")
    assert build(program, robot=robot).duration == pytest.approx(2 + 200 / 50 + 2, rel=1e-12)
    assert build(program).duration == pytest.approx(1 + 250 / 50 + 1, rel=1e-12)


def test_tuning_factor_above_four_thirds_is_refused(tmp_path):
    with pytest.raises(RobotConfigError, match=r"\[quintic\] k1 = 1.5 .* 0 < k1 <= 4/3"):
        load_robot(robot_file(tmp_path, "[quintic]\nk1 = 1.5\n"))


def test_ik_keeps_the_hand_and_inverts_fk():
    rng = np.random.default_rng(5)
    q = np.column_stack([rng.uniform(-130, 130, 500), rng.uniform(5, 140, 500),
                         rng.uniform(0, 150, 500), rng.uniform(-300, 300, 500)])
    for sign, hand in ((1, "lefty"), (-1, "righty")):
        qq = q * [1, sign, 1, 1]
        back, ok = inverse(ROBOT, forward(ROBOT, qq), hand)
        assert ok.all()
        assert np.all(np.sign(back[:, 1]) == sign)
        fk, want = forward(ROBOT, back), forward(ROBOT, qq)
        assert np.abs(fk[:, :3] - want[:, :3]).max() < 1e-9
        assert np.abs(fk[:, 3] - want[:, 3]).max() < 1e-9   # phi as written, j4 follows it




def assert_within_limits(traj, cols, text: str) -> None:
    """Every row within the joints' speed, acceleration and jerk and the tool's ACCEL, DECEL
    and JERK (``limits.stream_ratios``, sampled differences), up to the sampling's slack; the
    trapezoid's jerk is unbounded by design and not checked."""
    trapezoid = "PROFILE trapezoid" in text
    for name, value in stream_ratios(traj, cols, ROBOT).items():
        if not (trapezoid and "jerk" in name):
            assert value <= SLACK, (name, value, text)

def assert_a_reach_refusal(error: ProgramError, text: str) -> None:
    """The only refusal these random programs may meet: a joint beyond its limit somewhere on
    the path (2 % of the lines' programs, 0.2 % of the curved ones, measured with seeds 7 and
    11), said with its line. Any other refusal is a regression in a valid program."""
    for d in error.diagnostics:
        assert d.span is not None, text
        assert re.search(r"joint j\d = -?[\d.]+ deg is beyond its limit", d.message), (d.message, text)

def random_program(rng):
    lines = ["ACCEL 200", "DECEL 150", f"SPEED {rng.uniform(10, 60):.3f}",
             f"PROFILE {rng.choice(['quintic', 'trapezoid', 'scurve'])}", "JERK 3000",
             "START (280, 0, 50, 0)"]
    for _ in range(int(rng.integers(1, 6))):
        r, th = rng.uniform(180, 360), rng.uniform(-60, 60)
        x, y, z = r * np.cos(np.radians(th)), r * np.sin(np.radians(th)), rng.uniform(10, 140)
        kind = rng.choice(["MOVL", "MOVJ", "WAIT"])
        if kind == "WAIT":
            lines.append(f"WAIT {rng.uniform(0, 0.3):.3f}")
        else:
            lines.append(f"{kind} ({x:.3f}, {y:.3f}, {z:.3f}, {rng.uniform(-30, 30):.3f})"
                         + (f" ZONE={rng.uniform(0, 3):.2f}" if kind == "MOVL" else ""))
    return "\n".join(lines) + "\n"


def test_random_programs(sweep_count):
    rng = np.random.default_rng(7)
    done = 0
    attempts = max(20, sweep_count // 40)
    for _ in range(attempts):
        text = random_program(rng)
        try:
            traj = build(compile_program(text, path="r.scr"))
            cols = sample_all(traj)
        except ProgramError as error:    # a random path may leave the reach: must say where
            assert_a_reach_refusal(error, text)
            continue
        done += 1
        q, p = joints(cols), poses(cols)
        assert np.all(np.isfinite(q))
        assert np.abs(forward(ROBOT, q) - p).max() < 1e-9
        assert np.all(q >= ROBOT.lower - 1e-9) and np.all(q <= ROBOT.upper + 1e-9)
        assert_within_limits(traj, cols, text)
        assert cols["v"][-1] == pytest.approx(0, abs=1e-9)
    assert done >= 0.9 * attempts, (done, attempts)


def test_arc_and_spline_corners_get_curvature_continuous_corner_paths():
    """A line into an arc is tangent; the arc into a line and the line into a spline are
    corners, rounded by corner paths that meet both neighbours with the same position,
    tangent and curvature vector (G2), and stay within the zone of their corner."""
    text = ("ACCEL 200\nSPEED 40\nSTART (250, -100, 50, 0)\nMOVL (300, -100, 50, 0) ZONE=5\n"
            "MOVC (340, -60, 50, 0) (300, -20, 50, 0) ZONE=5\nMOVL (250, 50, 50, 0) ZONE=5\n"
            "SPLINE (280, 100, 50, 0) (320, 60, 60, 0) (300, 0, 50, 0)\n")
    traj, cols = stream(text)
    pieces = traj.pieces
    blends = [k for k, p in enumerate(pieces) if p.kind == SPLINE and len(p.curve.points) == 2]
    assert len(blends) == 2
    for k in blends:
        a, b, c = pieces[k - 1].curve, pieces[k].curve, pieces[k + 1].curve
        end, start = np.array([a.length]), np.array([0.0])
        for x, y in ((a.point(end), b.point(start)), (a.tangent(end), b.tangent(start)),
                     (a.curvature_vector(end), b.curvature_vector(start)),
                     (b.point(np.array([b.length])), c.point(start)),
                     (b.tangent(np.array([b.length])), c.tangent(start)),
                     (b.curvature_vector(np.array([b.length])), c.curvature_vector(start))):
            assert np.abs(x - y).max() < 1e-9
    v = cols["v"]
    inside = cols["t"] < traj.duration * 0.9          # before the final stop
    assert v[inside & (cols["t"] > 2.0)].min() > 10   # no stop at the corners
    q = joints(cols)
    assert np.abs(forward(ROBOT, q) - poses(cols)).max() < 1e-9
    dq = np.abs(np.diff(q, axis=0)) / np.diff(cols["t"])[:, None]
    assert np.abs(np.diff(dq, axis=0)).max() < 2.0       # joint speeds continuous [deg/s per cycle]


def random_curved_program(rng):
    """Lines, arcs, splines, joint moves and waits, with zones and timed feed changes."""
    lines = ["ACCEL 150", "DECEL 120", f"SPEED {rng.uniform(10, 50):.3f}", "JERK 2000",
             f"PROFILE {rng.choice(['quintic', 'trapezoid', 'scurve'])}"]
    here = np.array([280.0, 0.0, 50.0])
    lines.append("START (280, 0, 50, 0)")
    for _ in range(int(rng.integers(2, 7))):
        r, th = rng.uniform(220, 340), np.radians(rng.uniform(-50, 50))
        end = np.round([r * np.cos(th), r * np.sin(th), rng.uniform(20, 120)], 3)   # as written
        phi = rng.uniform(-30, 30)
        zone = f" ZONE={rng.uniform(0, 4):.2f}" if rng.random() < 0.6 else ""
        kind = rng.choice(["MOVL", "MOVC", "SPLINE", "MOVJ", "WAIT"], p=[.3, .25, .25, .1, .1])
        fmt = lambda p, a=phi: f"({p[0]:.3f}, {p[1]:.3f}, {p[2]:.3f}, {a:.3f})"
        normal = np.cross(end - here, [0, 0, 1.0])
        if kind == "WAIT":
            lines.append(f"WAIT {rng.uniform(0, 0.2):.3f}")
            continue
        if np.linalg.norm(end - here) < 5:
            continue
        normal /= np.linalg.norm(normal)
        if kind == "MOVC":
            via = (here + end) / 2 + normal * rng.uniform(5, 30) * rng.choice([-1, 1])
            lines.append(f"MOVC {fmt(via)} {fmt(end)}{zone}")
        elif kind == "SPLINE":
            mid = [here + (end - here) * f + normal * rng.uniform(-20, 20) for f in (1 / 3, 2 / 3)]
            lines.append("SPLINE " + " ".join(fmt(p) for p in (*mid, end)) + zone)
        else:
            lines.append(f"{kind} {fmt(end)}" + (zone if kind == "MOVL" else ""))
        here = end
    for _ in range(int(rng.integers(0, 3))):
        lines.append(f"SPEED {rng.uniform(5, 60):.3f} AT {rng.uniform(0, 4):.3f} s")
    return "\n".join(lines) + "\n", here


def test_random_curved_programs(sweep_count):
    """Seeded programs of lines, arcs, splines and blends with feed changes: no NaN, FK exact,
    joint limits held, joint positions and speeds continuous, the end pose reached exactly."""
    rng = np.random.default_rng(11)
    done = 0
    attempts = max(30, sweep_count // 20)
    for _ in range(attempts):
        text, end = random_curved_program(rng)
        try:
            traj = build(compile_program(text, path="r.scr"))
            cols = sample_all(traj)
        except ProgramError as error:    # a path through a joint's limit: said with a line
            assert_a_reach_refusal(error, text)
            continue
        done += 1
        q, p = joints(cols), poses(cols)
        assert np.all(np.isfinite(q)) and np.all(np.isfinite(p)), text
        assert np.abs(forward(ROBOT, q) - p).max() < 1e-9, text
        assert np.all(q >= ROBOT.lower - 1e-9) and np.all(q <= ROBOT.upper + 1e-9), text
        assert_within_limits(traj, cols, text)
        assert np.abs(p[-1, :3] - end).max() < 1e-9, text
        assert cols["v"][-1] == pytest.approx(0, abs=1e-9)
    assert done >= 0.9 * attempts, (done, attempts)
