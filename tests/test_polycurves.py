"""Corner paths evaluated by arc length, many at once (scaractl/geometry/polycurves.py)."""

import numpy as np

from scaractl.geometry import PolyCurves, blend, corner_paths, polycurves
from scaractl.geometry.polycurves import POINT_TOL
from scaractl.geometry.spline import ARC_TOL


def corners(count: int, seed: int = 3):
    """The corner paths between random pairs of lines (turns of 10..170 deg, zones 0.01 to
    20 mm): their coefficients."""
    rng = np.random.default_rng(seed)
    turn = np.radians(rng.uniform(10, 170, count))
    t_a = np.column_stack([np.ones(count), np.zeros(count), rng.uniform(-0.3, 0.3, count)])
    t_a /= np.linalg.norm(t_a, axis=1)[:, None]
    t_b = np.column_stack([np.cos(turn), np.sin(turn), np.zeros(count)])
    d = 10 ** rng.uniform(-2, np.log10(20), count)
    corner = np.column_stack([rng.uniform(200, 350, count), rng.uniform(-100, 100, count),
                              rng.uniform(20, 100, count)])
    zero = np.zeros((count, 3))
    coeffs, ok = corner_paths(corner - d[:, None] * t_a, t_a, zero, corner + d[:, None] * t_b,
                              t_b, zero, corner, d, np.full(count, 1000.0), np.full(count, 5e4))
    assert ok.all()
    return coeffs


def test_evaluation_by_arc_length_is_on_the_curve_and_exact_at_its_ends():
    batch = PolyCurves(corners(300))
    assert batch.valid.all() and np.all(batch.arc_error <= 1e-9)
    index = np.repeat(np.arange(len(batch)), 201)
    s = np.tile(np.linspace(0.0, 1.0, 201), len(batch)) * batch.length[index]
    point, tangent = batch.frame(index, s)
    u = batch.parameter(index, s)                       # Newton: the exact arc length
    for k in (0, 17, 299):
        curve = batch.curve(k)
        rows = index == k
        assert np.abs(curve.arc_length(u[rows]) - s[rows]).max() < 1e-12
    exact, d1 = batch.derivatives(index, u)
    unit = d1 / np.linalg.norm(d1, axis=0)
    miss = point - exact
    along = np.sum(miss * unit, axis=0)
    across = np.linalg.norm(miss - along * unit, axis=0)
    assert across.max() <= 10 * POINT_TOL                # on the curve
    assert np.abs(along).max() <= 1e-9                   # at its arc length
    # the tangent is the evaluation's slope by s: unit, as s is the arc length
    assert np.abs(np.linalg.norm(tangent, axis=0) - 1.0).max() < 1e-7
    assert np.linalg.norm(tangent - unit, axis=0).max() < 1e-7
    ends = batch.frame(np.arange(len(batch)), np.zeros(len(batch)))[0]
    assert np.abs(ends - batch.coeffs[:, 0].T).max() < 1e-12
    ends = batch.frame(np.arange(len(batch)), batch.length)[0]
    assert np.abs(ends - batch.coeffs.sum(axis=1).T).max() < 1e-9


def test_one_curve_of_a_batch_is_the_curve_alone():
    coeffs = corners(40, seed=5)
    batch, alone = PolyCurves(coeffs), PolyCurves(coeffs[7:8])
    s = np.linspace(0.0, batch.length[7], 333)
    mine, its = batch.curve(7), alone.curve(0)
    assert mine.length == its.length
    assert np.array_equal(mine.point(s), its.point(s))
    assert np.array_equal(mine.curvature_vector(s), its.curvature_vector(s))


def test_a_curve_that_stops_is_marked_and_an_empty_batch_is_empty():
    c = np.zeros((2, 6, 3))
    c[0, 1] = [1.0, 0.0, 0.0]                  # a line
    c[1, 2] = [1.0, 0.0, 0.0]                  # u^2: P'(0) = 0, it stops at its start
    batch = PolyCurves(c)
    assert list(batch.valid) == [True, False]
    assert abs(batch.length[0] - 1.0) < 1e-12
    assert len(PolyCurves(np.zeros((0, 6, 3)))) == 0


def test_corners_and_tables_made_in_runs_are_those_of_one_pass(monkeypatch):
    """corner_paths in runs of CORNERS_AT_ONCE corners and the tables' exact points in runs
    of POINTS_AT_ONCE: bit for bit what one pass over all of them gives (a curve that stops
    among them)."""
    coeffs = corners(700, seed=9)
    c = np.concatenate([coeffs, np.zeros((1, 6, 3))])
    c[-1, 2] = [1.0, 0.0, 0.0]
    batch = PolyCurves(c)
    monkeypatch.setattr(blend, "CORNERS_AT_ONCE", 10 ** 9)
    monkeypatch.setattr(polycurves, "POINTS_AT_ONCE", 10 ** 9)
    assert np.array_equal(corners(700, seed=9), coeffs)
    whole = PolyCurves(c)
    for name in ("valid", "length", "arc_error", "_u", "_s", "_inv", "_seg", "_per_mm"):
        assert np.array_equal(getattr(batch, name), getattr(whole, name)), name


def test_a_curve_split_is_the_curve_on_each_part_and_its_lengths_add_up():
    batch = PolyCurves(corners(40, seed=11))
    for k in (0, 13, 39):
        curve = batch.curve(k)
        edges = np.array([0.0, 0.17, 0.5, 0.81, 1.0]) * curve.length
        parts = polycurves.split([curve], [edges])[0]
        assert abs(sum(p.length for p in parts) - curve.length) < 1e-12 * max(1.0, curve.length)
        for p, a, b in zip(parts, edges, edges[1:]):
            assert abs(p.length - (b - a)) < 1e-12 * max(1.0, curve.length)
            s = np.linspace(0.0, p.length, 41)
            scale = max(1.0, curve.length)
            assert np.abs(p.point(s) - curve.point(s + a)).max() < 10 * POINT_TOL * scale
            assert np.abs(p.tangent(s) - curve.tangent(s + a)).max() < 1e-7
            kappa = np.abs(curve.curvature_vector(s + a)).max()
            assert np.abs(p.curvature_vector(s) - curve.curvature_vector(s + a)).max() \
                < 1e-6 * max(1.0, kappa)
        # the parts meet end to start: one polynomial, cut
        ends = np.array([p.curve(np.array([0.0, 1.0])) for p in parts])
        assert np.abs(ends[1:, 0] - ends[:-1, 1]).max() < 1e-12 * scale
