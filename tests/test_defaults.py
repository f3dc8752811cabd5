"""The built-in arm's Cartesian defaults are shares of its maxima a cell starts from, and an
imported drawing runs its arcs at the feed it was imported with (issue 30, item 2)."""

from pathlib import Path

import numpy as np
from typer.testing import CliRunner

from scaractl.cli.main import app
from scaractl.importers import import_file
from scaractl.kinematics.robot import load_robot
from scaractl.lang import compile_program
from scaractl.pipeline.run import run_program
from scaractl.motion.sampler import sample_all

ROOT = Path(__file__).resolve().parents[1]
runner = CliRunner()


def test_the_defaults_are_shares_of_the_maxima():
    arm = load_robot(None)
    assert (arm.speed, arm.accel, arm.decel) == (100.0, 1000.0, 1000.0)
    assert arm.speed / arm.max_speed == 0.05
    assert arm.accel / arm.max_accel == arm.decel / arm.max_accel == 0.10


def _arcs(text: str):
    """(line, radius [mm]) of each MOVC of an imported program."""
    from scaractl.geometry.arc import Arc

    prog = compile_program(text, load_robot(None))
    out, here = [], None
    for move in prog.moves:
        if move.kind == "MOVC":
            a, b = (np.asarray(p.values[:3], float) for p in move.targets)
            out.append((move.line, Arc.through(here, a, b).radius))
        here = np.asarray(move.target.values[:3], float)
    return prog, out


def test_an_imported_drawing_runs_its_arcs_at_its_feed():
    feed = 50.0
    imported = import_file(ROOT / "programs/glue_bead.dxf", z=40.0, feed=feed)
    prog, arcs = _arcs(imported.text)
    big = [line for line, radius in arcs if radius >= 10.0 - 1e-6]
    assert len(big) >= 5, arcs      # the rounded rectangle's four corners and the 10 mm ARC
    result = run_program(prog, load_robot(None))
    lowered = {n.span.line for n in result.trajectory.notes if n.code == "speed-lowered"}
    assert not lowered & set(big), [str(n.message) for n in result.trajectory.notes]
    cols = sample_all(result.trajectory)
    for line in big:
        v = cols["v"][cols["line"] == line]
        assert abs(v.max() - feed) < 1e-6, (line, v.max())
    # the old default, ACCEL 100 mm/s^2 (1 % of max_accel), halved the 10 mm arcs' speed
    slow = run_program(compile_program("ACCEL 100\nDECEL 100\n" + imported.text, load_robot(None)),
                       load_robot(None))
    assert any(n.code == "speed-lowered" for n in slow.trajectory.notes)


def test_import_sets_accel_decel_and_jerk(tmp_path):
    result = runner.invoke(app, ["import", str(ROOT / "programs/glue_bead.dxf"), "-o", "-",
                                 "--accel", "2000", "--decel", "1500", "--jerk", "250000"])
    assert result.exit_code == 0, result.output
    head = result.stdout.splitlines()[:5]
    assert head[2:5] == ["ACCEL 2000", "DECEL 1500", "JERK 250000"], head
    assert "accel 2000 mm/s^2, decel 1500 mm/s^2, jerk 250000 mm/s^3" in head[0]
    prog = compile_program(result.stdout, load_robot(None))
    assert {(m.accel, m.decel, m.jerk) for m in prog.moves if m.kind != "MOVJ"} == {
        (2000.0, 1500.0, 250000.0)}
    # a jerk of 2 v^2 / (R Ts) passes the 10 mm arc's tangent junctions at the feed
    capped = [n for n in run_program(prog, load_robot(None)).trajectory.notes
              if n.code == "junction-capped" and "TCP jerk" in n.message]
    assert not capped, [n.message for n in capped]


def test_import_refuses_a_limit_that_is_not_positive():
    result = runner.invoke(app, ["import", str(ROOT / "programs/glue_bead.dxf"), "-o", "-",
                                 "--jerk", "0"])
    assert result.exit_code == 1
    assert "--jerk must be > 0 mm/s^3, got 0.0" in result.output
