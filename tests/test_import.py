"""`scaractl import`: DXF and G-code to programs whose runs follow the source geometry
within 1 um (arcs as arcs), and clear errors for malformed files."""

import math
from pathlib import Path

import ezdxf
import numpy as np
import pytest
from typer.testing import CliRunner

from scaractl.cli.main import app
from scaractl.importers import SourceError, import_file
from scaractl.lang import compile_program, load_program
from scaractl.motion.sampler import sample_all
from scaractl.motion.planned import build

ROOT = Path(__file__).resolve().parents[1]
runner = CliRunner()
#: The contract's tolerance for following the source geometry [mm].
#: How far the rows may be from the source [mm]: TOLERANCE (1 um, which the transitions at the
#: tangent junctions between lines and arcs may use whole) and 20 nm for the sag of the chords
#: between rows that the distance is measured along (at most 10.4 nm measured).
TOL = 1e-3 + 2e-5
CYCLE = 0.001


def dense(points, step=0.005):
    """A polyline through ``points`` (N, 3) with vertices at most ``step`` [mm] apart."""
    points = np.asarray(points, dtype=float)
    out = [points[:1]]
    for a, b in zip(points[:-1], points[1:]):
        n = max(1, math.ceil(np.linalg.norm(b - a) / step))
        out.append(a + np.outer(np.arange(1, n + 1) / n, b - a))
    return np.concatenate(out)


def line(a, b, z):
    """The source's straight cut from (x, y) ``a`` to ``b`` at height ``z`` [mm]."""
    return dense([(*a, z), (*b, z)])


def arc(center, start, sweep, z):
    """The source's arc about ``center`` from the point ``start``, turning ``sweep`` [deg]
    (> 0 counter-clockwise, G3; < 0 clockwise, G2), at height ``z`` [mm]."""
    c, p = np.asarray(center, float), np.asarray(start, float)
    r, a0 = math.dist(c, p), math.atan2(p[1] - c[1], p[0] - c[0])
    n = max(2, math.ceil(r * math.radians(abs(sweep)) / 0.005))
    angle = a0 + np.radians(sweep) * np.linspace(0, 1, n)
    return np.column_stack([c[0] + r * np.cos(angle), c[1] + r * np.sin(angle), np.full(angle.size, z)])


def drawing(path, z):
    """The DXF file's own entities as polylines at height ``z`` [mm], from ezdxf's reading of
    them (a polyline's bulges are its arcs by ezdxf's virtual_entities, not the importer's);
    DXF arcs run counter-clockwise from their start angle to their end angle."""
    out = []

    def add(entity):
        kind = entity.dxftype()
        if kind == "LINE":
            out.append(line(tuple(entity.dxf.start)[:2], tuple(entity.dxf.end)[:2], z))
        elif kind in ("ARC", "CIRCLE"):
            c, r = tuple(entity.dxf.center), entity.dxf.radius
            a0, a1 = (entity.dxf.start_angle, entity.dxf.end_angle) if kind == "ARC" else (0, 360)
            sweep = (a1 - a0) % 360 or 360
            start = (c[0] + r * math.cos(math.radians(a0)), c[1] + r * math.sin(math.radians(a0)))
            out.append(arc(c[:2], start, sweep, z))
        elif kind in ("LWPOLYLINE", "POLYLINE"):
            for part in entity.virtual_entities():
                add(part)

    for entity in ezdxf.readfile(path).modelspace():
        add(entity)
    return out


def gap(points, polylines):
    """Distance [mm] of each of ``points`` (N, 3) from the nearest of ``polylines`` (dense:
    the segments beside each point's four nearest vertices, where polylines meet too)."""
    from scipy.spatial import cKDTree

    verts = np.concatenate(polylines)
    owner = np.concatenate([np.full(len(p), k) for k, p in enumerate(polylines)])
    _, near = cKDTree(verts).query(points, k=4)
    best = np.full(len(points), np.inf)
    for i in near.T:
        best = np.minimum(best, np.linalg.norm(points - verts[i], axis=1))
        for j in (i - 1, i + 1):
            j = np.clip(j, 0, len(verts) - 1)
            a, ab = verts[i], verts[j] - verts[i]
            u = np.clip(np.sum((points - a) * ab, axis=1) / np.maximum(np.sum(ab * ab, axis=1),
                                                                       1e-300), 0, 1)
            d = np.linalg.norm(points - (a + ab * u[:, None]), axis=1)
            best = np.where(owner[j] == owner[i], np.minimum(best, d), best)
    return best


def follow(imported, source):
    """Run the imported program: the worst distance [mm] of its cutting rows (those of MOVL and
    MOVC statements) from the ``source`` polylines (the drawing's entities, or the G-code's
    cuts worked out by hand), and of every source point from the cutting rows (all of the
    source is cut: an arc run the wrong way round is not); and the statements' kinds."""
    program = compile_program(imported.text, path="imported.scr")
    cols = sample_all(build(program, cycle=CYCLE))
    xyz = np.column_stack([cols["x"], cols["y"], cols["z"]])
    text = imported.text.splitlines()
    cutting = np.array([text[n - 1].startswith(("MOVL", "MOVC")) for n in cols["line"]])
    runs = np.split(np.arange(len(xyz)), np.flatnonzero(np.diff(cutting.astype(int))) + 1)
    path = [xyz[r] for r in runs if cutting[r[0]] and len(r) > 1]
    on_source = float(gap(xyz[cutting], source).max())
    covered = float(max(gap(p, path).max() for p in source))
    kinds = [ln.split(" ", 1)[0] for ln in text if ln and ln[0].isalpha()]
    return max(on_source, covered), kinds


def make_dxf(path):
    doc = ezdxf.new()
    msp = doc.modelspace()
    msp.add_line((260, -40), (320, -40))
    msp.add_arc((320, -20), 20, -90, 90)                       # a half circle, counter-clockwise
    msp.add_lwpolyline([(320, 0, 0), (280, 0, -0.5), (260, 20, 0)], format="xyb")  # a bulge
    msp.add_circle((280, 30), 8)
    msp.add_text("a label, not a path")
    doc.saveas(path)
    return path


def test_a_dxf_round_trips_within_1_um(tmp_path):
    path = make_dxf(tmp_path / "part.dxf")
    imported = import_file(path, z=35.0, feed=30.0)
    worst, kinds = follow(imported, drawing(path, 35.0))
    assert kinds.count("MOVC") == 1 + 1 + 2                 # the arc, the bulge, two half circles
    assert kinds.count("MOVL") == 2 and kinds[0] == "ZONE" and kinds[1] == "MOVJ"
    assert worst < TOL, worst
    assert any("skipped 1 TEXT" in n for n in imported.notes)
    assert "# part.dxf:" in imported.text and "ARC" in imported.text


def test_dxf_chaining_joins_reversed_entities(tmp_path):
    doc = ezdxf.new()
    msp = doc.modelspace()
    msp.add_line((260, 0), (300, 0))
    msp.add_line((330, 30), (300, 30))              # drawn backwards, and out of order
    msp.add_arc((300, 15), 15, -90, 90)             # joins the two
    path = tmp_path / "chain.dxf"
    doc.saveas(path)
    chained = import_file(path, order="chain")
    drawn = import_file(path, order="drawing")
    rapids = lambda imp: sum(m.kind == "rapid" for m in imp.toolpath.moves)  # noqa: E731
    assert rapids(chained) == 1 and rapids(drawn) == 3
    worst, _ = follow(chained, drawing(path, 40.0))        # the default z
    assert worst < TOL, worst


def test_a_dxf_spline_becomes_one_spline_statement(tmp_path):
    doc = ezdxf.new()
    fit = [(260, -20), (280, 0), (300, -10), (320, 10)]
    doc.modelspace().add_spline(fit)
    path = tmp_path / "s.dxf"
    doc.saveas(path)
    imported = import_file(path)
    assert [ln.split()[0] for ln in imported.text.splitlines()[2:]] == ["MOVJ", "SPEED", "SPLINE"]
    program = compile_program(imported.text)
    cols = sample_all(build(program, cycle=CYCLE))
    curve = np.array([tuple(p)[:2] for p in
                      ezdxf.readfile(path).modelspace()[0].construction_tool().approximate(200_000)])
    rows = cols["segment"] == 1
    xy = np.column_stack([cols["x"][rows], cols["y"][rows]])
    # distance to the curve: to the two segments of a dense polyline of it (0.5 um apart)
    # beside each row's nearest vertex
    xyz = np.column_stack([xy, np.zeros(len(xy))])
    far = gap(xyz, [np.column_stack([curve, np.zeros(len(curve))])])
    assert far.max() < 1e-3           # through points 2 mm apart: within 1 um (0.17 um here)


GCODE = """%
(a test part)
G21 G90 G17
G0 Z10
G0 X260 Y-30
G1 Z0 F600
G1 X320 F1200
G3 X340 Y-10 I0 J20
G1 Y10
G2 X320 Y30 R-20 (more than half a turn? no: R<0 takes the long way)
G91 G1 X-40
G3 X-20 Y-20 R20
G90 G1 X260 Y-30
G4 P0.2
G0 Z10
M30
%
"""


#: GCODE's cuts by hand (Z0 at z = 30): the plunge, then G3 about I, J from its start, G2 R-20
#: the long way (270 deg clockwise about (320, 10)), G3 R20 the short way about (280, 10).
GCODE_CUTS = [dense([(260, -30, 40), (260, -30, 30)]),
              line((260, -30), (320, -30), 30), arc((320, -10), (320, -30), 90, 30),
              line((340, -10), (340, 10), 30), arc((320, 10), (340, 10), -270, 30),
              line((320, 30), (280, 30), 30), arc((280, 10), (280, 30), 90, 30),
              line((260, 10), (260, -30), 30)]


def test_gcode_round_trips_within_1_um(tmp_path):
    path = tmp_path / "part.nc"
    path.write_text(GCODE)
    imported = import_file(path, z=30.0)
    worst, kinds = follow(imported, GCODE_CUTS)
    assert kinds.count("MOVC") >= 3 and "WAIT" in kinds
    assert worst < TOL, worst
    assert "SPEED 20" in imported.text and "SPEED 10" in imported.text     # F mm/min -> mm/s
    lines = imported.text.splitlines()
    assert any("part.nc:8 G3 X340 Y-10 I0 J20" in ln for ln in lines)
    long_way = [m for m in imported.toolpath.moves if m.line == 10][0]
    assert abs(abs(long_way.sweep) - 1.5 * math.pi) < 1e-9 and long_way.sweep < 0


def test_gcode_in_inches_and_incremental(tmp_path):
    path = tmp_path / "inch.nc"
    path.write_text("G20 G90\nG0 X10 Y0\nG91\nG1 X1 Y0.5 F60\nG2 X1 Y-1 I0 J-1\n")
    imported = import_file(path, z=40.0)
    m = [mv for mv in imported.toolpath.moves if mv.kind != "rapid"]
    assert np.allclose(m[0].end, (279.4, 12.7, 40.0)) and m[0].feed == pytest.approx(25.4)
    assert np.allclose(m[1].end, (304.8, -12.7, 40.0)) and np.allclose(m[1].center, (279.4, -12.7, 40.0))
    inch = 25.4       # (10, 0) in, then (1, 0.5) on, then clockwise about (0, -1) from there
    worst, _ = follow(imported, [line((10 * inch, 0), (11 * inch, 0.5 * inch), 40),
                                 arc((11 * inch, -0.5 * inch), (11 * inch, 0.5 * inch), -90, 40)])
    assert worst < TOL, worst


@pytest.mark.parametrize("text, where, words", [
    ("G0 X260 Y0\nG1 X270 Y$\n", ":2:", "column 10"),
    ("G0 X260 Y0\nG18\n", ":2:", "only arcs in the XY plane"),
    ("G0 X260 Y0\nG28\n", ":2:", "G28 is not supported"),
    ("G0 X260 Y0\nG2 X280 Y0 I5 J0\n", ":2:", "not on the circle"),
    ("G0 X260 Y0\nG2 X300 Y0 R5\n", ":2:", "shorter than half the chord"),
    ("G0 X260 Y0 Z0\nG3 X280 Y0 Z5 I10 J0\n", ":2:", "helical"),
    ("G0 X260 Y0\nG1 X270 X280\n", ":2:", "given twice"),
    ("G0 X260 Y0\n", "", "no cutting move"),
])
def test_malformed_gcode_is_a_clear_error(tmp_path, text, where, words):
    path = tmp_path / "bad.nc"
    path.write_text(text)
    with pytest.raises(SourceError) as info:
        import_file(path)
    assert f"bad.nc{where}" in str(info.value) and words in str(info.value)
    result = runner.invoke(app, ["import", str(path), "-o", str(tmp_path / "out.scr")])
    assert result.exit_code == 2 and words in result.output and "Traceback" not in result.output
    assert not (tmp_path / "out.scr").exists()


def test_malformed_dxf_is_a_clear_error(tmp_path):
    bad = tmp_path / "bad.dxf"
    bad.write_text("this is not a drawing\n")
    result = runner.invoke(app, ["import", str(bad), "-o", str(tmp_path / "o.scr")])
    assert result.exit_code == 2 and "bad.dxf: error: not a readable DXF file" in result.output
    doc = ezdxf.new()
    doc.modelspace().add_text("only text")
    doc.saveas(tmp_path / "empty.dxf")
    result = runner.invoke(app, ["import", str(tmp_path / "empty.dxf"), "-o", "-"])
    assert result.exit_code == 2 and "no LINE, ARC" in result.output
    doc = ezdxf.new()
    doc.modelspace().add_arc((300, 0), 0.0, 0, 90)
    doc.saveas(tmp_path / "zero.dxf")
    result = runner.invoke(app, ["import", str(tmp_path / "zero.dxf"), "-o", "-"])
    assert result.exit_code == 2 and "zero.dxf:" in result.output and "radius 0" in result.output
    result = runner.invoke(app, ["import", str(tmp_path / "x.step"), "-o", "-"])
    assert result.exit_code == 1 and "cannot tell what" in result.output
    result = runner.invoke(app, ["import", str(tmp_path / "missing.dxf"), "-o", "-"])
    assert result.exit_code == 3


def test_unreachable_drawing_is_a_program_error_naming_the_source(tmp_path):
    doc = ezdxf.new()
    doc.modelspace().add_line((0, 0), (40, 0))        # at the base: inside the folded reach
    doc.saveas(tmp_path / "base.dxf")
    result = runner.invoke(app, ["import", str(tmp_path / "base.dxf"), "-o", str(tmp_path / "o.scr")])
    assert result.exit_code == 2 and "base.dxf" in result.output
    result = runner.invoke(app, ["import", str(tmp_path / "base.dxf"), "-o", str(tmp_path / "o.scr"),
                                 "--offset", "270,0"])
    assert result.exit_code == 0, result.output
    assert load_program(tmp_path / "o.scr").moves


#: programs/pocket_outline.nc's cuts by hand (Z0 at z = 30, G0 Z20. at z = 50): the lid
#: counter-clockwise (G3 about I, J; R20 and R10 the short way), the slot clockwise (R5 half
#: circles about (310, -5) and (280, -5)).
POCKET_CUTS = [dense([(260, -40, 50), (260, -40, 30)]),
               line((260, -40), (320, -40), 30), arc((320, -20), (320, -40), 90, 30),
               line((340, -20), (340, 20), 30), arc((320, 20), (340, 20), 90, 30),
               line((320, 40), (260, 40), 30), arc((260, 30), (260, 40), 90, 30),
               line((250, 30), (250, -30), 30), arc((260, -30), (250, -30), 90, 30),
               dense([(280, 0, 50), (280, 0, 30)]),
               line((280, 0), (310, 0), 30), arc((310, -5), (310, 0), -180, 30),
               line((310, -10), (280, -10), 30), arc((280, -5), (280, -10), -180, 30)]


def test_the_shipped_imports_are_current(tmp_path):
    for source, z, feed, cuts in (("glue_bead.dxf", 30.0, 40.0, None),
                                  ("pocket_outline.nc", 30.0, 50.0, POCKET_CUTS)):
        imported = import_file(ROOT / "programs" / source, z=z, feed=feed)
        assert imported.text == (ROOT / "programs" / source).with_suffix(".scr").read_text()
        worst, _ = follow(imported, cuts or drawing(ROOT / "programs" / source, z))
        assert worst < TOL, (source, worst)


def test_import_writes_to_stdout_with_dash(tmp_path):
    result = runner.invoke(app, ["import", str(ROOT / "programs/glue_bead.dxf"), "-o", "-",
                                 "--z", "30", "--feed", "40"])
    assert result.exit_code == 0
    assert result.stdout == (ROOT / "programs/glue_bead.scr").read_text()
