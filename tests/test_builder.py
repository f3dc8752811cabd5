"""The builder places a program's moves in one batched pass: each move's end joints solved
alone, then the reach and joint-limit checks along every Cartesian path as one array pass
(``_Builder.place(q, deferred=[])``). Whatever it places must be exactly what placing and
checking one move at a time gives (``place(q)``, the way the errors are reported); where the
batched pass finds anything wrong it gives up (None) and the builder places the moves again
one at a time."""

from pathlib import Path

import numpy as np
import pytest

from scaractl.errors import ProgramError
from scaractl.kinematics.robot import default_robot
from scaractl.lang import compile_program
from scaractl.motion.pieces import _Builder
from test_smoothness import random_program

ROOT = Path(__file__).resolve().parents[1]
PROGRAMS = sorted((ROOT / "programs").glob("*.scr"))


def _signature(piece) -> tuple[tuple, np.ndarray]:
    """A piece's exact fields, and its numbers (the curve's ends, the yaw, the joints)."""
    curve = piece.curve
    ends = np.ravel(curve.point(np.array([0.0, curve.length]))) if curve is not None else ()
    numbers = np.concatenate([ends, [piece.length if curve is not None else 0.0, piece.phi0,
                                     piece.phi1, piece.s_offset, piece.j1_start],
                              piece.q0 if piece.q0 is not None else [],
                              piece.dq if piece.dq is not None else [],
                              piece.phi_coeffs or ()])
    exact = (piece.kind, piece.move, type(curve).__name__, piece.hand, piece.corner,
             piece.tool, piece.jump, piece.arch, piece.joined)
    return exact, numbers


def _compare(text: str, path: Path | None = None) -> str:
    """'batched' when the batched pass placed the program as the one-at-a-time pass does,
    'fallback' when it gave up (and the one-at-a-time pass then decides)."""
    program = compile_program(text, path=path)
    robot = default_robot()
    batched = _Builder(program, robot)
    q = batched.start_joints()
    fast = batched.place(q, deferred=[])
    one = _Builder(program, robot)
    try:
        slow = one.place(q)
    except ProgramError:
        assert fast is None, "the batched pass placed a program whose moves are wrong"
        return "fallback"
    if fast is None:
        return "fallback"
    assert len(fast) == len(slow)
    for a, b in zip(fast, slow):
        (ea, na), (eb, nb) = _signature(a), _signature(b)
        assert ea == eb
        assert na.shape == nb.shape and np.allclose(na, nb, rtol=0.0, atol=1e-9)
    np.testing.assert_allclose(batched.placed_end, one.placed_end, rtol=0.0, atol=1e-9)
    return "batched"


@pytest.mark.parametrize("path", PROGRAMS, ids=[p.name for p in PROGRAMS])
def test_shipped_programs_are_placed_as_one_move_at_a_time(path):
    assert _compare(path.read_text(), path) == "batched"


def test_random_programs_are_placed_as_one_move_at_a_time(sweep_count):
    """Seeded programs of the smoothness sweep (lines, arcs, splines, joint moves, JUMPs,
    tools, targets out of reach among them): the batched placement equals the one at a time,
    or gives up where a move is wrong; most are placed batched."""
    rng = np.random.default_rng(16)
    count = max(200, sweep_count // 5)
    ways = [_compare(random_program(rng)[0]) for _ in range(count)]
    assert ways.count("batched") >= 0.6 * count, ways.count("batched")
    assert "fallback" in ways             # some programs have a move out of reach


def test_limits_in_runs_of_points_are_those_of_one_pass(monkeypatch):
    """pieces_limits over runs of POINTS_AT_ONCE points (whole pieces each) gives every
    piece's caps and limits bit for bit as one pass over the batch does."""
    from scaractl.bench import cases as bench
    from scaractl.motion import limits as path_limits
    robot = default_robot()
    builder = _Builder(compile_program(bench.program_text("raster", 200), path="r.scr"), robot)
    raw = builder.place(builder.start_joints(), deferred=[])
    pieces = [p for p in builder.blend(raw) if p.cartesian]
    batch = path_limits.pieces_rates(robot, pieces)
    given = ([2000.0] * len(pieces), [1500.0] * len(pieces), [1e5] * len(pieces),
             [200.0] * len(pieces), [not p.corner for p in pieces])
    monkeypatch.setattr(path_limits, "POINTS_AT_ONCE", 500)
    assert len(batch.runs(500)) > 10
    runs = path_limits.pieces_limits(robot, batch, *given)
    monkeypatch.setattr(path_limits, "POINTS_AT_ONCE", 10 ** 9)
    whole = path_limits.pieces_limits(robot, batch, *given)
    assert [repr(x) for x in runs] == [repr(x) for x in whole]
