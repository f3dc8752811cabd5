"""The feed kept at tangent junctions: where a line meets a tangent arc (or an arc one of
another curvature) at ZONE 0, a curvature-continuous transition within TOLERANCE of the
programmed path joins them, so the TCP's normal acceleration v^2 k does not step.

Judged on the sampled stream at 1 ms and 4 ms: the speed on every row between reaching the
feed and braking at the end, the distance of every row's TCP from the programmed lines and
arcs (built here from the program's points, not from the planner's curves), and every TCP
and joint limit (tests/limits.py). Before (main): the stadium below dipped to 22.4 mm/s at
1 ms (44.7 at 4 ms) at each of its junctions, the bead to 20.9 (41.7), glue_dispense.scr to
31.6 of its 40 mm/s at 2 ms.
"""

import re
from pathlib import Path

import numpy as np
import pytest

from limits import stream_ratios
from scaractl.errors import ProgramError
from scaractl.geometry import Arc, Line
from scaractl.kinematics.robot import default_robot
from scaractl.lang import compile_program
from scaractl.motion.sampler import sample_all
from scaractl.motion.pieces import build

ROBOT = default_robot()
CYCLES = (0.001, 0.004)
SLACK = 1.05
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
    """The farthest any row's TCP is from the programmed path [mm]."""
    xyz = np.column_stack([cols["x"], cols["y"], cols["z"]])
    return float(np.min([c.distance(xyz) for c in programmed(text)], axis=0).max())


def cruising(cols, feed: float) -> np.ndarray:
    """The speeds of the rows from the first at the feed to the last at it."""
    v = cols["v"]
    at = np.flatnonzero(v >= feed * (1 - 1e-6))
    return v[at[0]:at[-1] + 1]


@pytest.mark.parametrize("cycle", CYCLES)
@pytest.mark.parametrize("text", [STADIUM, BEAD], ids=["stadium", "bead"])
def test_lines_and_tangent_arcs_keep_the_feed_within_the_tolerance(text, cycle):
    traj, cols, ratios = run(text, cycle)
    assert cruising(cols, 100.0).min() >= 97.0
    assert off_path(text, cols) <= 1e-3 * (1 + 1e-6)             # TOLERANCE 0.001 mm
    assert all(value <= SLACK for value in ratios.values()), ratios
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
    assert all(value <= SLACK for value in ratios.values()), ratios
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
    assert all(value <= SLACK for value in ratios.values()), ratios
    wanted = re.search(r"TOLERANCE ([0-9.e-]+) mm or ZONE", capped[0]).group(1)
    traj, cols, ratios = run(f"TOLERANCE {wanted}\n" + text, cycle)
    assert cruising(cols, 100.0).min() >= 97.0
    assert off_path(text, cols) <= float(wanted) * (1 + 1e-6)
    assert all(value <= SLACK for value in ratios.values()), ratios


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
    assert all(value <= SLACK for value in ratios.values()), ratios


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
