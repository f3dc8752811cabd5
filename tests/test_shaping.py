"""Input shaping (scaractl/motion/shaping.py): the residual of a mode it is tuned to, limits,
the end pose, the stream's column, the language and the robot file, and no change without it."""

import glob
import json
import math
import os
import re
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from limits import stream_ratios
from random_programs import statements
from scaractl.errors import ScaraError
from scaractl.kinematics.robot import RobotConfigError, _from_toml, default_robot
from scaractl.lang import compile_program, load_program
from scaractl.motion.shaping import ShapingError, impulses
from scaractl.motion.sampler import sample_all
from scaractl.motion.planned import build

ROBOT = default_robot()
MOVJ = "CYCLE 1 ms\nPROFILE {profile}\n{shaper}\nSTART J(-40, 60, 50, 0)\nMOVJ J(40, 110, 50, 0) VJ=100%\n"


LINE = ("CYCLE 0.1 ms\nPROFILE {profile}\nSPEED 500\nACCEL 4000\nDECEL 4000\n{shaper}\n"
        "START (300, -50, 50, 0)\nMOVL (300, 50, 50, 0)\n")


def _oscillator_residual(t, u, f: float, zeta: float, tail: float = 0.5):
    """The free vibration's amplitude after the motion of a linear oscillator
    x'' + 2 zeta w x' + w^2 x = w^2 u(t) driven by the rows ``u`` at ``t`` (evenly spaced;
    RK4 over two rows a step, its own integration), ``tail`` [s] after the last row."""
    w = 2 * math.pi * f
    h = t[1] - t[0]
    n_tail = int(tail / h) // 2 * 2
    u = np.concatenate([u, np.full(n_tail, u[-1])])
    dt = 2 * h
    x, v = float(u[0]), 0.0

    def acc(x, v, uu):
        return w * w * (uu - x) - 2 * zeta * w * v

    for k in range(0, len(u) - 2, 2):
        u0, um, u1 = u[k], u[k + 1], u[k + 2]
        k1x, k1v = v, acc(x, v, u0)
        k2x, k2v = v + dt / 2 * k1v, acc(x + dt / 2 * k1x, v + dt / 2 * k1v, um)
        k3x, k3v = v + dt / 2 * k2v, acc(x + dt / 2 * k2x, v + dt / 2 * k2v, um)
        k4x, k4v = v + dt * k3v, acc(x + dt * k3x, v + dt * k3v, u1)
        x += dt / 6 * (k1x + 2 * k2x + 2 * k3x + k4x)
        v += dt / 6 * (k1v + 2 * k2v + 2 * k3v + k4v)
    e = x - float(u[-1])                    # the free vibration, long after the motion
    wd = w * math.sqrt(1 - zeta ** 2)
    return math.hypot(e, (v + zeta * w * e) / wd)


def _command(move: str, shaper: str):
    """The MOVJ's j1 (joint-wise shaping) or the line's y (along its path) at 0.1 ms."""
    text = (MOVJ.replace("CYCLE 1 ms", "CYCLE 0.1 ms") if move == "MOVJ" else LINE)
    cols = sample_all(build(compile_program(text.format(profile="trapezoid", shaper=shaper),
                                            ROBOT)))
    return cols["t"], cols["j1" if move == "MOVJ" else "y"]


@pytest.mark.parametrize("move", ["MOVJ", "MOVL"])
@pytest.mark.parametrize("kind", ["zv", "zvd", "mzv", "ei"])
def test_a_mode_the_shaper_is_tuned_to_is_left_still(kind, move):
    """A single mode (10 Hz, 5 % damping) driven by the shaped stream (a MOVJ's joint, a
    line's coordinate): its residual is the shaper's own at its design frequency (0 for zv,
    zvd, mzv; 5 % for ei) times the unshaped motion's; tuned 15 % off, what the shaper's
    sensitivity curve says (zvd and ei less than a fifth)."""
    f, zeta = 10.0, 0.05
    plain = _oscillator_residual(*_command(move, ""), f, zeta)
    shaped = _oscillator_residual(*_command(move, f"SHAPER {kind} {f}, {zeta}"), f, zeta)
    assert plain > 0.02                      # the trapezoid rings [deg | mm]
    if kind == "ei":
        assert shaped / plain == pytest.approx(0.05, abs=0.01)
    else:
        assert shaped / plain < 2e-3
    for off in (0.85, 1.15):
        detuned = _oscillator_residual(*_command(move, f"SHAPER {kind} {f * off}, {zeta}"),
                                       f, zeta)
        bound = {"zv": 0.3, "mzv": 0.25, "zvd": 0.1, "ei": 0.2}[kind]
        assert detuned / plain < bound
        # the sensitivity curve says the same (an independent evaluation: the impulses alone)
        assert detuned / plain == pytest.approx(
            float(impulses(kind, f * off, zeta).residual(f, zeta)), abs=0.01)


def test_the_shaped_move_lasts_the_shaper_longer_and_ends_exactly():
    plain = build(compile_program(MOVJ.format(profile="quintic", shaper=""), ROBOT))
    shaped = build(compile_program(MOVJ.format(profile="quintic", shaper="SHAPER zvd 8"), ROBOT))
    assert shaped.duration - plain.duration == pytest.approx(1 / 8, abs=1e-12)
    a, b = sample_all(plain), sample_all(shaped)
    for c in ("j1", "j2", "j3", "j4", "x", "y", "z", "phi"):
        assert abs(a[c][-1] - b[c][-1]) <= 1e-9
    assert set(b["shaped"]) == {1} and "shaped" not in a
    assert [n.code for n in shaped.notes] == ["shaped"]
    assert "125.0 ms longer" in shaped.notes[0].message


@pytest.mark.parametrize("profile", ["trapezoid", "quintic", "scurve"])
def test_limits_hold_on_every_row_with_shaping_on(profile):
    """Seeded random programs (lines, arcs, splines, joint moves, waits, zones) and JUMPs,
    each shaped: every TCP and joint limit on every row, the path's end as unshaped."""
    rng = np.random.default_rng(32)
    for seed in range(4):
        kind = ["zv", "zvd", "mzv", "ei"][seed]
        body = statements(100 + seed, 12)
        body.insert(6, "JUMP (300, 40, 50, 0) LIMZ 75")
        text = (f"CYCLE 1 ms\nPROFILE {profile}\nSTART (260, 0, 50, 0)\n"
                f"SHAPER {kind} {rng.uniform(5, 40):.3f}, {rng.uniform(0, 0.3):.3f}\n"
                + "\n".join(body) + "\n")
        plain, shaped = (build(compile_program(t, ROBOT)) for t in
                         (text.replace(f"SHAPER {kind}", "SHAPER off " + "#"), text))
        a, b = sample_all(plain), sample_all(shaped)
        ratios, before = stream_ratios(shaped, b, ROBOT), stream_ratios(plain, a, ROBOT)
        for name, value in ratios.items():     # every limit the unshaped stream held
            assert value <= max(1.0, before[name]) * (1 + 1e-6), (seed, name, value, before)
        for c in ("j1", "j2", "j3", "j4", "x", "y", "z"):
            assert abs(a[c][-1] - b[c][-1]) <= 1e-9
        assert not np.isnan(np.column_stack([b[c] for c in ("j1", "j2", "x", "y")])).any()
        # shaped, it keeps one box a part (no limits at points)
        assert shaped.duration >= plain.duration + shaped.shaping.extra - 1e-9
        assert b["shaped"].any() and shaped.shaping.extra > 0


#: The shipped programs' streams without a shaper, as fingerprints (tests/golden/streams.json:
#: the row count, and per column its sum, its sum weighted by the row's place and its sum of
#: magnitudes). They were bit-for-bit digests, but numpy's vectorized functions round in the
#: last bit differently on different CPUs (the same commit gave other digests for all 14
#: programs on another EPYC machine), so the fingerprints are compared within a relative 1e-9
#: of each column's magnitude: far below any change of a plan (a row moved, a cap changed),
#: far above rounding. Regenerate after a deliberate change with
#: ``SCARACTL_UPDATE_GOLDEN=1 pytest tests/test_shaping.py``.
STREAMS = Path(__file__).parent / "golden" / "streams.json"
FINGERPRINT_RTOL = 1e-9


def _fingerprint(cols) -> dict:
    out = {}
    for name, column in cols.items():
        x = np.asarray(column, dtype=float)
        place = np.linspace(0.0, 1.0, len(x)) if len(x) > 1 else np.zeros(len(x))
        out[name] = [float(x.sum()), float((x * place).sum()), float(np.abs(x).sum())]
    return {"rows": int(len(next(iter(cols.values())))), "columns": out}


#: docs/physics.md's study quotes the plans of the programs it simulates: each program, the
#: sentence that opens its table, and the profiles in the order the sentence gives them.
STUDY_MOTIONS = (("sim_line200.scr", "The 200 mm line (motion: "),
                 ("sim_jump.scr", "The JUMP cycle (motion: "))


@pytest.mark.parametrize("name, opening", STUDY_MOTIONS)
def test_the_physics_studys_motion_times_are_todays_plans(name, opening):
    """The motion times docs/physics.md's study gives for its programs (trapezoid, quintic,
    S-curve) are the plans' own, to the millisecond it prints: a change of a plan that
    leaves them stale fails here (regenerate the study's figures with its commands)."""
    text = (Path(__file__).parent.parent / "docs" / "physics.md").read_text()
    start = text.index(opening) + len(opening)
    quoted = re.match(r"trapezoid ([0-9.]+) s, quintic ([0-9.]+), S-curve ([0-9.]+)",
                      text[start:])
    program = load_program(f"programs/{name}", ROBOT)
    for profile, written in zip(("trapezoid", "quintic", "scurve"), quoted.groups()):
        assert round(build(program, ROBOT, profile).duration, 3) == float(written), (
            name, profile, written)


def test_without_a_shaper_the_streams_are_todays():
    programs = sorted(glob.glob("programs/*.scr"))
    got = {path.split("/")[-1]: _fingerprint(sample_all(build(load_program(path, ROBOT), ROBOT)))
           for path in programs}
    if os.environ.get("SCARACTL_UPDATE_GOLDEN"):
        STREAMS.write_text(json.dumps(got, indent=1, sort_keys=True) + "\n")
    want = json.loads(STREAMS.read_text())
    assert sorted(got) == sorted(want)
    for name, fp in got.items():
        ref = want[name]
        assert fp["rows"] == ref["rows"], name
        assert sorted(fp["columns"]) == sorted(ref["columns"]), name
        for column, values in fp["columns"].items():
            total, weighted, size = ref["columns"][column]
            scale = FINGERPRINT_RTOL * (size + 1.0)
            assert abs(values[0] - total) <= scale, (name, column, values[0], total)
            assert abs(values[1] - weighted) <= scale, (name, column, values[1], weighted)
            assert abs(values[2] - size) <= scale, (name, column, values[2], size)


def test_shaper_statements_and_the_robot_table():
    p = compile_program("SHAPER zvd 12.5, 0.05\nMOVJ J(10, 90, 0, 0)\nSHAPER off\n"
                        "MOVJ J(0, 90, 0, 0)\nSHAPER EI\nMOVJ J(5, 90, 0, 0)\n", ROBOT)
    assert [(m.shaper.kind, m.shaper.frequency_hz, m.shaper.damping) if m.shaper else None
            for m in p.moves] == [("zvd", 12.5, 0.05), None, ("ei", None, None)]
    for text, words in (("SHAPER zvx 10", "unknown shaper 'zvx'"),
                        ("SHAPER zv 2000", "out of range"),
                        ("SHAPER zv 10, 0.95", "out of range"),
                        ("SHAPER zv 10 mm", "bare number"),
                        ("SHAPER off 10", "takes no values")):
        with pytest.raises(ScaraError) as error:
            compile_program(text + "\nMOVJ J(10, 90, 0, 0)\n", ROBOT)
        assert words in str(error.value) and ":1:" in str(error.value)
    base = open("scaractl/robots/paper_scara.toml").read()
    arm = _from_toml(base + "\n[shaping]\nshaper = \"mzv\"\nfrequency_hz = 14.0\n", "r.toml")
    moves = compile_program("MOVJ J(10, 90, 0, 0)\n", arm).moves
    assert (moves[0].shaper.kind, moves[0].shaper.frequency_hz) == ("mzv", 14.0)
    for bad, words in (("shaper = \"zz\"", "must be one of"),
                       ("shaper = \"zv\"\nfrequency_hz = 0.1", "out of range"),
                       ("shaper = \"zv\"\nfreq = 3", "unknown key")):
        with pytest.raises(RobotConfigError) as error:
            _from_toml(base + f"\n[shaping]\n{bad}\n", "r.toml")
        assert words in str(error.value) and "r.toml" in str(error.value)


def test_a_shaper_without_frequency_needs_the_model(monkeypatch):
    """No frequency: without the arm's modes (a robot of the library, no [dynamics] table,
    no MuJoCo) an error that says which."""
    text = "SHAPER zvd\nMOVJ J(10, 90, 0, 0)\n"
    with pytest.raises(ShapingError, match="the arm's modes are not known here"):
        build(compile_program(text, ROBOT), ROBOT)
    from scaractl.physics import shaping as physics_shaping

    bare = physics_shaping.with_modes(replace(ROBOT, dynamics_table=()))
    with pytest.raises(ShapingError, match="no \\[dynamics\\] table"):
        build(compile_program(text, bare), bare)
    import scaractl.physics.model as model

    def missing():
        raise model.SimulationError("simulate needs MuJoCo: pip install 'scaractl[sim]'")

    monkeypatch.setattr(model, "require_mujoco", missing)
    physics_shaping._arm.cache_clear()
    arm = physics_shaping.with_modes(ROBOT)
    with pytest.raises(ShapingError, match="needs MuJoCo"):
        build(compile_program(text, arm), arm)
    physics_shaping._arm.cache_clear()


def test_a_jumps_timed_motion_ends_its_stretch():
    """A JUMP's overlapped axis motions end at rest (its plan's position is its time, whose
    speed never falls to 0): JUMP, JUMP, MOVL are three stretches, the JUMPs shaped joint by
    joint, the line along its path; a MOVJ blended in time from a JUMP shares its stretch."""
    text = ("CYCLE 1 ms\nSHAPER zv 10\nSTART (300, -150, 50, 0)\nLIMZ 75\n"
            "JUMP (300, 150, 50, 0)\nJUMP (300, -150, 50, 0)\nMOVL (350, -150, 50, 0)\n")
    shaped = build(compile_program(text, ROBOT))
    assert [s.joints for s in shaped.shaping.shaped] == [True, True, False]
    assert shaped.shaping.extra == pytest.approx(3 * 0.05, abs=1e-12)
    assert [n.code for n in shaped.notes].count("shaped") == 3
    blended = build(compile_program(
        "CYCLE 1 ms\nSHAPER zv 10\nSTART (300, -100, 50, 0)\n"
        "JUMP (150, 200, 40, 0) LIMZ 90 ARCH 20, 20 ZONE=20\nMOVJ (-100, 300, 60, 90)\n"
        "JUMP (300, 0, 50, 0) LIMZ 100\n", ROBOT))
    assert [p.flying for p in blended.pieces] == [False, True, False]
    assert [s.joints for s in blended.shaping.shaped] == [True, True]
    assert blended.shaping.shaped[0].last - blended.shaping.shaped[0].first >= 1
    plain = build(compile_program(text.replace("SHAPER zv 10", ""), ROBOT))
    a, b = sample_all(plain), sample_all(shaped)
    for c in ("j1", "j2", "j3", "j4", "x", "y", "z"):
        assert abs(a[c][-1] - b[c][-1]) <= 1e-9
