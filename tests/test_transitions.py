"""The feed kept at tangent junctions: where a line meets a tangent arc (or an arc one of
another curvature) at ZONE 0, a curvature-continuous transition within TOLERANCE of the
programmed path joins them, so the TCP's normal acceleration v^2 k does not step.

Judged on the sampled stream at 1 ms and 4 ms: the speed on every row between reaching the
feed and braking at the end, the distance of every row's TCP from the programmed lines and
arcs (built here from the program's points, not from the planner's curves), and every TCP
and joint limit (tests/limits.py). Before (main): the stadium below dipped to 22.4 mm/s at
1 ms (44.7 at 4 ms) at each of its junctions, the bead to 20.9 (41.7), glue_dispense.scr to
31.6 of its 40 mm/s at 2 ms.

Every limit is held on every row (LIMIT: the peaks over the limits, by differences of the
rows, at most 1), the speed and the acceleration columns step by at most ACCEL Ts and JERK Ts
a row, the forward kinematics of the joint columns is within TOLERANCE of the programmed path
too, and each transition meets its neighbours with the same point, tangent and curvature.
A seeded sweep of random beads of lines and tangent arcs (feeds, TOLERANCEs and cycles drawn
too) checks the same, and that the transitions never make a bead slower than the junction
caps of TOLERANCE 0.
"""

import math
import re
from pathlib import Path

import numpy as np
import pytest

from limits import stream_ratios
from scaractl.errors import ProgramError
from scaractl.geometry import Arc, Line
from scaractl.geometry.blend import (TRANSITION_RATE, TRANSITION_REACH, _derivatives,
                                     transition_paths)
from scaractl.kinematics.robot import default_robot
from scaractl.kinematics.scara import forward
from scaractl.lang import compile_program
from scaractl.motion.sampler import sample_all
from scaractl.motion.planned import build

ROBOT = default_robot()
CYCLES = (0.001, 0.004)
LIMIT = 1.0
PROGRAMS = Path(__file__).resolve().parents[1] / "programs"

HEAD = "JERK 50000\nACCEL 2000\nDECEL 2000\nSPEED 100\n"
#: 80 mm straights joined by half circles of 20 mm.
STADIUM = HEAD + """START (250, -20, 30, 0)
MOVL (330, -20, 30, 0)
MOVC (350, 0, 30, 0) (330, 20, 30, 0)
MOVL (250, 20, 30, 0)
MOVC (230, 0, 30, 0) (250, -20, 30, 0)
"""
#: A bead: straights and quarter arcs of 20 mm, and a 20 mm arc into a 40 mm one (same sense).
BEAD = HEAD + """START (220, -60, 30, 0)
MOVL (280, -60, 30, 0)
MOVC (294.142136, -54.142136, 30, 0) (300, -40, 30, 0)
MOVL (300, -10, 30, 0)
MOVC (294.142136, 4.142136, 30, 0) (280, 10, 30, 0)
MOVC (264.692663, 6.955181, 30, 0) (240, -30, 30, 0)
MOVL (240, -70, 30, 0)
"""


def run(text: str, cycle: float):
    traj = build(compile_program(text, path="t.scr"), cycle=cycle)
    cols = sample_all(traj)
    return traj, cols, stream_ratios(traj, cols, ROBOT)


def programmed(text: str) -> list:
    """The program's lines and arcs, from its START and targets alone."""
    points = [np.array(tuple(map(float, p.split(",")))[:3]) for p in
              re.findall(r"\(([^)]*)\)", text)]
    out, here, k = [], points[0], 1
    for line in text.splitlines():
        if line.startswith("MOVL"):
            out.append(Line(here, points[k]))
            here, k = points[k], k + 1
        elif line.startswith("MOVC"):
            out.append(Arc.through(here, points[k], points[k + 1]))
            here, k = points[k + 1], k + 2
    return out


def off_path(text: str, cols) -> float:
    """The farthest any row's TCP is from the programmed path [mm]: the x, y, z columns, and
    the forward kinematics of the joint columns."""
    xyz = np.column_stack([cols["x"], cols["y"], cols["z"]])
    q = np.column_stack([cols[c] for c in ("j1", "j2", "j3", "j4")])
    curves = programmed(text)
    return max(float(np.min([c.distance(points) for c in curves], axis=0).max())
               for points in (xyz, forward(ROBOT, q)[:, :3]))


def assert_smooth(traj, cols, cycle: float) -> None:
    """Positions on every row, speed and acceleration stepping by at most ACCEL (DECEL) Ts
    and JERK Ts a row; each transition meets its neighbours G2 (same point, unit tangent
    and curvature vector at both ends)."""
    move = traj.program.moves[0]
    assert np.isfinite([cols[c] for c in ("x", "y", "z", "j1", "j2", "j3", "j4")]).all()
    assert np.abs(np.diff(cols["v"])).max() <= max(move.accel, move.decel) * cycle * (1 + 1e-9)
    assert np.abs(np.diff(cols["a"])).max() <= move.jerk * cycle * (1 + 1e-9)
    pieces = traj.pieces
    for k, p in enumerate(pieces):
        if not p.transition:
            continue
        for before, after in ((pieces[k - 1], p), (p, pieces[k + 1])):
            ends = [(c.point(s), c.tangent(s), c.curvature_vector(s)) for c, s in
                    ((before.curve, np.array([before.curve.length])),
                     (after.curve, np.array([0.0])))]
            for x, y, tol in zip(*ends, (1e-9, 1e-7, 1e-5)):
                assert np.abs(x - y).max() <= tol, (k, x, y)


def cruising(cols, feed: float) -> np.ndarray:
    """The speeds of the rows from the first at the feed to the last at it."""
    v = cols["v"]
    at = np.flatnonzero(v >= feed * (1 - 1e-6))
    return v[at[0]:at[-1] + 1]


@pytest.mark.parametrize("cycle", CYCLES)
@pytest.mark.parametrize("text", [STADIUM, BEAD], ids=["stadium", "bead"])
def test_lines_and_tangent_arcs_keep_the_feed_within_the_tolerance(text, cycle):
    traj, cols, ratios = run(text, cycle)
    assert cruising(cols, 100.0).min() >= (100.0 if text is STADIUM else 98.0)
    assert 0.9e-3 < off_path(text, cols) <= 1e-3                   # TOLERANCE 0.001 mm
    assert all(value <= LIMIT for value in ratios.values()), ratios
    assert_smooth(traj, cols, cycle)
    assert sum(p.transition for p in traj.pieces) == (3 if text is STADIUM else 5)
    # (the bead's j2 passes its first junctions a little below the feed, and the notes say so)
    assert all(n.code == "junction-capped" and float(re.search(r"at ([0-9.]+) mm/s", n.message)
                                                     .group(1)) >= 97 for n in traj.notes)
    last = programmed(text)[-1]
    end = np.array([cols[c][-1] for c in ("x", "y", "z")])
    assert np.abs(end - last.point(np.array([last.length]))[0]).max() < 1e-9


@pytest.mark.parametrize("cycle", CYCLES)
def test_without_a_tolerance_the_junctions_are_capped_and_the_note_says_what_would_keep_the_feed(
        cycle):
    text = "TOLERANCE 0\n" + STADIUM
    traj, cols, ratios = run(text, cycle)
    capped = [n.message for n in traj.notes if n.code == "junction-capped"]
    assert len(capped) == 3 and all("TCP jerk at the curvature step" in m for m in capped)
    assert cols["v"][(cols["t"] > 0.5) & (cols["t"] < traj.duration - 0.5)].min() < 50
    assert off_path(text, cols) < 1e-9                              # the path as written
    assert all(value <= LIMIT for value in ratios.values()), ratios
    wanted = float(re.search(r"TOLERANCE ([0-9.e-]+) mm", capped[0]).group(1))
    assert 0.5e-3 < wanted < 1e-3                                  # the default keeps it


@pytest.mark.parametrize("cycle", CYCLES)
def test_a_transition_that_cannot_keep_the_feed_names_the_tolerance_that_would(cycle):
    """An S-bend of two 20 mm arcs (curvature 0.05 to -0.05 /mm) at 100 mm/s: within 1 um
    the transition allows some 70 mm/s; the TOLERANCE the note names keeps the feed."""
    text = HEAD + """START (220, -60, 30, 0)
MOVL (280, -60, 30, 0)
MOVC (294.142136, -54.142136, 30, 0) (300, -40, 30, 0)
MOVC (305.857864, -25.857864, 30, 0) (320, -20, 30, 0)
MOVL (360, -20, 30, 0)
"""
    traj, cols, ratios = run(text, cycle)
    capped = [n.message for n in traj.notes if n.code == "junction-capped"]
    assert len(capped) == 1 and "where line 7 meets line 8" in capped[0], capped
    assert "on its transition (TOLERANCE 0.001 mm)" in capped[0]
    assert all(value <= LIMIT for value in ratios.values()), ratios
    wanted = re.search(r"TOLERANCE ([0-9.e-]+) mm or ZONE", capped[0]).group(1)
    traj, cols, ratios = run(f"TOLERANCE {wanted}\n" + text, cycle)
    assert cruising(cols, 100.0).min() >= 97.0
    assert off_path(text, cols) <= float(wanted)
    assert_smooth(traj, cols, cycle)
    assert all(value <= LIMIT for value in ratios.values()), ratios


def test_a_junction_within_the_limits_is_run_as_programmed():
    """Fig. 8 of the paper: a line into a 50 mm arc at 30 mm/s passes its step within the
    limits, so no transition is made and the path is the programmed one."""
    text = (PROGRAMS / "line_into_arc.scr").read_text()
    traj = build(compile_program(text), cycle=0.004)
    assert not any(p.transition for p in traj.pieces) and len(traj.pieces) == 3


@pytest.mark.parametrize("cycle", (0.002, 0.004))
def test_glue_dispense_keeps_its_feed_through_its_tangent_arcs(cycle):
    """Before: 31.6 mm/s at the line/arc junctions against SPEED 40."""
    traj, cols, ratios = run((PROGRAMS / "glue_dispense.scr").read_text(), cycle)
    assert not [n for n in traj.notes if n.code == "junction-capped"]
    arcs = np.isin(cols["segment"], [2, 3])                          # the two quarter arcs
    assert cols["v"][arcs].min() >= 0.97 * 40
    assert all(value <= LIMIT for value in ratios.values()), ratios


def test_tolerance_is_checked_with_file_line_and_column(tmp_path):
    for text, needle in (("TOLERANCE 2", "TOLERANCE must be within 0..1 mm, got 2"),
                         ("TOLERANCE -1", "TOLERANCE must be within 0..1 mm, got -1"),
                         ("TOLERANCE 3 s", "TOLERANCE")):
        with pytest.raises(ProgramError) as error:
            compile_program(text + "\nSTART (250, 0, 50, 0)\nMOVL (260, 0, 50, 0)\n",
                            path="p.scr")
        assert needle in str(error.value) and "p.scr:1:11" in str(error.value)
    moves = compile_program("TOLERANCE 0.005\nSTART (250, 0, 50, 0)\nMOVL (260, 0, 50, 0)\n"
                            "TOLERANCE 0\nMOVL (270, 0, 50, 0) V=20\n").moves
    assert [m.tolerance for m in moves] == [0.005, 0.0]


def test_the_robot_file_sets_the_default_tolerance(tmp_path):
    from importlib import resources

    from scaractl.errors import ScaraError
    from scaractl.kinematics.robot import load_robot

    text = resources.files("scaractl").joinpath("robots/paper_scara.toml").read_text()
    path = tmp_path / "r.toml"
    path.write_text(text.replace("[cartesian]", "[cartesian]\ntolerance = 0.01"))
    robot = load_robot(path)
    assert robot.tolerance == 0.01
    assert compile_program("START (250, 0, 50, 0)\nMOVL (260, 0, 50, 0)\n",
                           robot=robot).moves[0].tolerance == 0.01
    path.write_text(text.replace("[cartesian]", "[cartesian]\ntolerance = 2"))
    with pytest.raises(ScaraError, match="tolerance = 2 mm must be within 0..1 mm"):
        load_robot(path)


def test_distances_from_a_line_and_an_arc_by_hand():
    line = Line(np.array([0.0, 0.0, 0.0]), np.array([10.0, 0.0, 0.0]))
    points = np.array([[5.0, 3.0, 4.0], [-3.0, 4.0, 0.0], [13.0, 0.0, 4.0], [7.0, 0.0, 0.0]])
    assert np.allclose(line.distance(points), [5.0, 5.0, 5.0, 0.0], rtol=0, atol=1e-12)
    # the upper half circle of radius 10 about the origin, from (10, 0) to (-10, 0)
    arc = Arc.through(np.array([10.0, 0.0, 0.0]), np.array([0.0, 10.0, 0.0]),
                      np.array([-10.0, 0.0, 0.0]))
    points = np.array([[0.0, 13.0, 0.0], [0.0, 0.0, 0.0], [0.0, 10.0, 5.0],
                       [0.0, -10.0, 0.0], [6.0, 8.0, 0.0], [12.0, -1.0, 0.0]])
    expect = [3.0, 10.0, 5.0, math.sqrt(200.0), 0.0, math.sqrt(5.0)]
    assert np.allclose(arc.distance(points), expect, rtol=0, atol=1e-12)


def line_into_arc(radius: float, d: float):
    """The ends of a transition of half-length d from the line y = 0 (x < 0) into the arc
    of ``radius`` tangent to it at the origin (centre (0, radius)), by hand."""
    a = d / radius
    ends = (np.array([-d, 0.0, 0.0]), np.array([1.0, 0.0, 0.0]), np.zeros(3),
            np.array([radius * math.sin(a), radius * (1 - math.cos(a)), 0.0]),
            np.array([math.cos(a), math.sin(a), 0.0]),
            np.array([-math.sin(a), math.cos(a), 0.0]) / radius)
    line = Line(np.array([-2 * d, 0.0, 0.0]), np.zeros(3))
    arc = Arc.through(np.zeros(3), np.array([radius * math.sin(a), radius * (1 - math.cos(a)),
                                             0.0]),
                      np.array([radius * math.sin(2 * a), radius * (1 - math.cos(2 * a)), 0.0]))
    return ends, (line, arc)


@pytest.mark.parametrize("radius", (10.0, 20.0, 50.0, 100.0))
@pytest.mark.parametrize("tolerance", (0.0005, 0.001, 0.003))
def test_the_quintic_meets_both_ends_g2_and_leaves_the_path_by_dk_d_squared(radius, tolerance):
    """d = TRANSITION_REACH sqrt(tol / dk): the quintic (L = chord) leaves a line and the
    tangent arc of radius R by tol (within 1.5 % while d <= R / 6: the rule is the small-angle
    one; at d = 0.3 R it is 2.6 % more), and its curvature turns at most at
    TRANSITION_RATE dk / d (within 1.5 %); at both ends its point, unit tangent and
    curvature vector are the line's and the arc's."""
    dk = 1.0 / radius
    d = TRANSITION_REACH * math.sqrt(tolerance / dk)
    ends, curves = line_into_arc(radius, d)
    coeffs, _ = transition_paths(*(e[None] for e in ends))
    u = np.linspace(0.0, 1.0, 20001)
    (x, d1, d2) = _derivatives(coeffs, u)
    points, r1, r2 = (np.stack(c, axis=-1)[0] for c in (x, d1, d2))
    speed = np.linalg.norm(r1, axis=-1)
    tangent = r1 / speed[:, None]
    curvature = (r2 - tangent * np.sum(r2 * tangent, axis=-1)[:, None]) / speed[:, None] ** 2
    for at, (p, t, k) in ((0, ends[:3]), (-1, ends[3:])):
        assert np.abs(points[at] - p).max() < 1e-12
        assert np.abs(tangent[at] - t).max() < 1e-12
        assert np.abs(curvature[at] - k).max() < 1e-9
    off = np.min([c.distance(points) for c in curves], axis=0).max()
    assert abs(off / tolerance - 1) < 0.015, off / tolerance
    kappa = np.linalg.norm(curvature, axis=-1)
    s = np.concatenate([[0.0], np.cumsum(0.5 * (speed[1:] + speed[:-1]) * np.diff(u))])
    rate = np.abs(np.diff(kappa) / np.diff(s)).max()
    assert abs(rate / (TRANSITION_RATE * dk / d) - 1) < 0.015, rate * d / dk


def test_a_straight_transition_is_the_line():
    """From a line into its own continuation the quintic is that line: no deviation."""
    ends = (np.array([1.0, 2.0, 3.0]), np.array([0.6, 0.8, 0.0]), np.zeros(3),
            np.array([4.0, 6.0, 3.0]), np.array([0.6, 0.8, 0.0]), np.zeros(3))
    coeffs, points = transition_paths(*(e[None] for e in ends))
    assert np.abs(coeffs[0, 2:]).max() < 1e-12
    line = Line(ends[0], ends[3])
    assert line.distance(points[:, 0].T).max() < 1e-12


def test_the_stadium_transitions_by_hand():
    """d = 9.6 sqrt(0.001 mm x 20 mm) = 1.3576 mm either side of each junction: the 80 mm
    lines keep 80 - 2 d, the half circles 20 pi - 2 d (a first try within TOLERANCE, not
    shortened); each transition is within 0.01 % of 2 d long."""
    traj = build(compile_program(STADIUM, path="t.scr"), cycle=0.004)
    d = TRANSITION_REACH * math.sqrt(0.001 * 20.0)
    assert abs(d - 1.3576) < 1e-4
    pieces = []          # the parts of a speed ladder (the last arc ends at rest) as one
    for p in traj.pieces:
        if pieces and not p.transition and not pieces[-1][0].transition and \
                pieces[-1][0].move == p.move:
            pieces[-1][1] += p.curve.length
        else:
            pieces.append([p, p.curve.length])
    lengths = [length for _, length in pieces]
    kinds = ["transition" if p.transition else type(p.curve).__name__ for p, _ in pieces]
    assert kinds == ["Line", "transition", "Arc", "transition", "Line", "transition", "Arc"]
    assert abs(lengths[0] - (80 - d)) < 1e-9 and abs(lengths[4] - (80 - 2 * d)) < 1e-9
    assert abs(lengths[2] - (20 * math.pi - 2 * d)) < 1e-9
    assert abs(lengths[6] - (20 * math.pi - d)) < 1e-9
    assert all(abs(lengths[k] / (2 * d) - 1) < 1e-4 for k in (1, 3, 5))


def bead(rng) -> str:
    """A random bead of lines and tangent arcs (radius 6-60 mm, turning 23-115 deg either
    way) at z = 30 within reach: its START and moves."""
    while True:
        p = np.array([rng.uniform(250, 300), rng.uniform(-30, 30)])
        heading = rng.uniform(0, 2 * math.pi)
        start, lines, last = p, [], None
        for _ in range(int(rng.integers(4, 8))):
            kind = "arc" if last == "line" or rng.random() < 0.6 else "line"
            if kind == "line":
                q = p + rng.uniform(8, 40) * np.array([math.cos(heading), math.sin(heading)])
                ends = [q]
                path = [p + f * (q - p) for f in np.linspace(0, 1, 9)]
            else:
                radius, sweep = rng.uniform(6, 60), rng.uniform(0.4, 2.0) * rng.choice([-1, 1])
                c = p + radius * np.sign(sweep) * np.array([-math.sin(heading),
                                                            math.cos(heading)])
                def turned(a, c=c, p=p):
                    return c + np.array([[math.cos(a), -math.sin(a)],
                                         [math.sin(a), math.cos(a)]]) @ (p - c)
                ends = [turned(sweep / 2), turned(sweep)]
                path = [turned(sweep * f) for f in np.linspace(0, 1, 9)]
                heading += sweep
            if not all(200 < math.hypot(*x) < 340 and abs(math.atan2(x[1], x[0])) < 0.6
                       for x in path):
                break
            lines.append(("MOVL " if kind == "line" else "MOVC ") + " ".join(
                f"({float(x[0])!r}, {float(x[1])!r}, 30, 0)" for x in ends))
            last, p = kind, ends[-1]
        if len(lines) >= 3 and any(line.startswith("MOVC") for line in lines):
            return (f"START ({float(start[0])!r}, {float(start[1])!r}, 30, 0)\n"
                    + "\n".join(lines) + "\n")


@pytest.mark.parametrize("seed", range(12))
def test_random_beads_keep_every_limit_and_the_tolerance(seed):
    rng = np.random.default_rng(2600 + seed)
    tolerance = float(rng.choice([0.0005, 0.001, 0.003]))
    feed = float(rng.choice([60, 100, 150]))
    cycle = float(rng.choice(CYCLES))
    moves = bead(rng)
    text = f"JERK 50000\nACCEL 2000\nDECEL 2000\nSPEED {feed:g}\nTOLERANCE {tolerance:g}\n" + moves
    traj, cols, ratios = run(text, cycle)
    assert all(value <= LIMIT for value in ratios.values()), ratios
    assert off_path(text, cols) <= tolerance
    assert_smooth(traj, cols, cycle)
    last = programmed(text)[-1]
    end = np.array([cols[c][-1] for c in ("x", "y", "z")])
    assert np.abs(end - last.point(np.array([last.length]))[0]).max() < 1e-9
    plain, plain_cols, _ = run(text.replace(f"TOLERANCE {tolerance:g}", "TOLERANCE 0"), cycle)
    assert not any(p.transition for p in plain.pieces)
    assert traj.duration <= plain.duration + 1e-9           # never slower than the caps
    inner = lambda c, t: c["v"][(c["t"] > 0.3) & (c["t"] < t.duration - 0.3)]  # noqa: E731
    assert inner(cols, traj).min() >= inner(plain_cols, plain).min() * (1 - 1e-9)
