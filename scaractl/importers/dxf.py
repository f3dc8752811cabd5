"""DXF contours (read with ezdxf) as a tool path at one working height.

LINE, ARC, CIRCLE, LWPOLYLINE (bulges as arcs), POLYLINE (2D) and SPLINE entities of the
model space are read in the xy plane (their own z is dropped: the path runs at ``z``);
other entities are skipped with a note. ``order="chain"`` joins them end to end: from the
first entity on, the next is the unused one whose start or end (it is then reversed) lies
nearest; ``"drawing"`` keeps the file's order. Where one entity does not start where the
last ended (within :data:`JOIN_TOL`), a rapid (MOVJ) goes there.

Comments name the line of the file where each entity begins (``glue.dxf:212 ARC``).
"""

from __future__ import annotations

import math
from dataclasses import replace
from pathlib import Path

import numpy as np

from scaractl.inputs import read_file
from scaractl.lang.units import LENGTH
from scaractl.importers.toolpath import SourceError, ToolMove, Toolpath

#: Ends closer than this are joined [mm].
JOIN_TOL = 1e-3
#: A SPLINE is written through points this far apart at most [mm].
SPLINE_STEP = 2.0
#: A SPLINE is written as at most this many points.
MAX_SPLINE_POINTS = 100_000
#: The most pieces ``order="chain"`` joins (O(n^2) in them: about a second at this many).
MAX_CHAINED = 10_000
ORDERS = ("chain", "drawing")
KINDS = ("LINE", "ARC", "CIRCLE", "LWPOLYLINE", "POLYLINE", "SPLINE")


def entity_lines(text: str) -> dict[str, int]:
    """Entity handle -> the 1-based line where the entity begins (its ``0`` group code)."""
    rows = text.splitlines()
    lines, start = {}, None
    for k in range(0, len(rows) - 1, 2):
        code = rows[k].strip()
        if code == "0":
            start = k + 1
        elif code == "5" and start is not None:
            lines.setdefault(rows[k + 1].strip(), start)
    return lines


def read_dxf(path: Path, z: float, feed: float, offset=(0.0, 0.0), order: str = "chain") -> Toolpath:
    import ezdxf

    if order not in ORDERS:
        raise SourceError(path, None, f"order {order!r}: expected one of {', '.join(ORDERS)}")
    raw = read_file(path)       # at most MAX_INPUT_BYTES, a regular file: ezdxf then reads it
    try:
        doc = ezdxf.readfile(str(path))
    except Exception as error:  # noqa: BLE001 - whatever ezdxf raises, the file is not DXF
        raise SourceError(path, None, f"not a readable DXF file: {_reason(error)}") from None
    where = entity_lines(raw.decode("utf-8", "replace"))
    pieces, skipped = [], {}
    try:
        entities = list(doc.modelspace())
    except Exception as error:  # noqa: BLE001 - a model space ezdxf cannot walk
        raise SourceError(path, None, f"the model space cannot be read: {_reason(error)}") from None
    for entity in entities:
        kind, line = "entity", 0
        try:
            kind = entity.dxftype()
            line = where.get(entity.dxf.get("handle", ""), 0)
            if kind not in KINDS:
                skipped[kind] = skipped.get(kind, 0) + 1
                continue
            pieces.extend(_entity(entity, kind, line, z, feed, offset))
        except Exception as error:  # noqa: BLE001 - the entity's data is wrong, whatever ezdxf says
            raise SourceError(path, line, f"{kind}: {_reason(error)}") from None
    if not pieces:
        raise SourceError(path, None, "no LINE, ARC, CIRCLE, LWPOLYLINE, POLYLINE or SPLINE "
                                      "entity in the model space")
    if order == "chain" and len(pieces) > MAX_CHAINED:
        raise SourceError(path, None, f"{len(pieces)} path pieces are more than the "
                          f"{MAX_CHAINED} that --order chain joins (it compares every end with "
                          "every other): give --order drawing")
    if order == "chain":
        pieces = _chain(pieces)
    moves, here = [], None
    for piece in pieces:
        start = piece["start"]
        if here is None or math.dist(here, start) > JOIN_TOL:
            m = piece["move"]
            moves.append(ToolMove("rapid", start, None, m.line, f"to the start of {m.text}"))
        moves.append(piece["move"])
        here = piece["move"].end
    notes = [f"{path.name}: skipped {n} {kind} entit{'y' if n == 1 else 'ies'} (not a path)"
             for kind, n in skipped.items()]
    return Toolpath(path.name, moves, notes,
                    f"z {z:g} mm, feed {feed:g} mm/s, order {order}"
                    + (f", offset {offset[0]:g}, {offset[1]:g} mm" if any(offset) else ""))


def _reason(error: Exception) -> str:
    """A library's exception as the reason in our message."""
    if isinstance(error, (StopIteration, EOFError)):
        return "it ends before its sections do (is it cut short?)"
    text = str(error).strip()
    return text[:300] if text else type(error).__name__


def _entity(e, kind: str, line: int, z: float, feed: float, offset) -> list[dict]:
    """The entity as pieces: dicts with ``start`` and a :class:`ToolMove` ``move``. Every
    point (a centre too) within the language's range of lengths, else a ValueError naming
    the coordinate."""
    dx, dy = offset

    def at(p) -> tuple[float, float, float]:
        out = (float(p[0]) + dx, float(p[1]) + dy, z)
        for axis, v in zip("xy", out):
            wrong = LENGTH.problem(v, axis)
            if wrong:
                raise ValueError(wrong + (" (with --offset)" if dx or dy else ""))
        return out

    def line_piece(a, b, text):
        return {"start": at(a), "move": ToolMove("line", at(b), feed, line, text)}

    def arc_piece(a, b, center, sweep, text):
        return {"start": at(a), "move": ToolMove("arc", at(b), feed, line, text,
                                                 center=at(center), sweep=sweep)}

    if kind == "LINE":
        return [line_piece(e.dxf.start, e.dxf.end, "LINE")]
    if kind in ("ARC", "CIRCLE"):
        r = float(e.dxf.radius)
        if not 0 < r <= LENGTH.largest:
            raise ValueError(f"radius {r:g} must be positive and at most {LENGTH.largest:g} mm")
        ocs = e.ocs()
        center = ocs.to_wcs(e.dxf.center)
        mirrored = e.dxf.extrusion[2] < 0        # seen from below: angles turn the other way
        if kind == "CIRCLE":
            start = ocs.to_wcs((e.dxf.center[0] + r, e.dxf.center[1], e.dxf.center[2]))
            sweep = -2 * math.pi if mirrored else 2 * math.pi
            return [arc_piece(start, start, center, sweep, "CIRCLE")]
        a0, a1 = math.radians(e.dxf.start_angle), math.radians(e.dxf.end_angle)
        sweep = (a1 - a0) % (2 * math.pi) or 2 * math.pi
        return [arc_piece(e.start_point, e.end_point, center, -sweep if mirrored else sweep, "ARC")]
    if kind in ("LWPOLYLINE", "POLYLINE"):
        if kind == "LWPOLYLINE":
            verts = [(x, y, b) for x, y, b in e.get_points("xyb")]
            closed = e.closed
        else:
            if e.is_3d_polyline or e.is_polygon_mesh or e.is_poly_face_mesh:
                raise ValueError("only 2D polylines are paths")
            verts = [(v.dxf.location[0], v.dxf.location[1], v.dxf.get("bulge", 0.0))
                     for v in e.vertices]
            closed = e.is_closed
        if closed and len(verts) > 1:
            verts = verts + [verts[0]]
        out = []
        for k, ((x0, y0, bulge), (x1, y1, _)) in enumerate(zip(verts[:-1], verts[1:])):
            if math.dist((x0, y0), (x1, y1)) < 1e-12:
                continue
            text = f"{kind} segment {k + 1}"
            if abs(bulge) < 1e-12:
                out.append(line_piece((x0, y0), (x1, y1), text))
                continue
            sweep = 4.0 * math.atan(bulge)
            chord = math.dist((x0, y0), (x1, y1))
            radius = chord / (2.0 * math.sin(abs(sweep) / 2.0))
            mx, my = (x0 + x1) / 2.0, (y0 + y1) / 2.0
            # the centre lies off the chord's middle, to the left for a counter-clockwise arc
            nx, ny = -(y1 - y0) / chord, (x1 - x0) / chord
            d = math.copysign(math.sqrt(max(radius * radius - chord * chord / 4.0, 0.0)), bulge)
            if abs(sweep) > math.pi:
                d = -d
            center = (mx + nx * d, my + ny * d)
            out.append(arc_piece((x0, y0), (x1, y1), center, sweep, text))
        return out
    # SPLINE: through points of the curve no more than SPLINE_STEP apart
    defining = [tuple(p) for p in (*e.fit_points, *e.control_points)]
    if len(set(defining)) < 2:
        raise ValueError(f"its {len(defining)} fit and control points coincide: a curve of no "
                         "length")
    try:
        tool = e.construction_tool()
        rough = [tuple(p) for p in tool.approximate(64)]
    except Exception as error:  # noqa: BLE001 - ezdxf's knots of a degenerate curve
        raise ValueError(f"it cannot be evaluated ({_reason(error)}): its "
                         f"{len(defining)} points do not make a curve") from None
    rough = np.array([at(p)[:2] for p in rough])    # each within range
    length = float(np.sum(np.linalg.norm(np.diff(rough, axis=0), axis=1)))
    if length < JOIN_TOL:
        raise ValueError(f"a curve {length:.3g} mm long: its points (nearly) coincide")
    n = max(4, int(math.ceil(length / SPLINE_STEP)) + 1)
    if n > MAX_SPLINE_POINTS:
        raise ValueError(f"a curve of {length:.6g} mm would be written as {n} points "
                         f"({SPLINE_STEP:g} mm apart), more than {MAX_SPLINE_POINTS}")
    pts = [at(p) for p in tool.approximate(n - 1)]
    return [{"start": pts[0], "move": ToolMove("spline", pts[-1], feed, line, "SPLINE",
                                               points=tuple(pts[1:-1]))}]


def _reversed(piece: dict) -> dict:
    m = piece["move"]
    points = tuple(reversed((piece["start"], *m.points)))
    return {"start": m.end, "move": replace(m, end=piece["start"], sweep=-m.sweep,
                                            points=points[:-1] if m.kind == "spline" else ())}


def _chain(pieces: list[dict]) -> list[dict]:
    """Greedy nearest-end chaining from the first piece (reversing a piece that is nearer
    by its end). O(n^2) in the entities, vectorized per step."""
    starts = np.array([p["start"][:2] for p in pieces])
    ends = np.array([p["move"].end[:2] for p in pieces])
    used = np.zeros(len(pieces), bool)
    out = [pieces[0]]
    used[0] = True
    here = np.array(pieces[0]["move"].end[:2])
    for _ in range(len(pieces) - 1):
        ds = np.where(used, np.inf, np.linalg.norm(starts - here, axis=1))
        de = np.where(used, np.inf, np.linalg.norm(ends - here, axis=1))
        k_s, k_e = int(np.argmin(ds)), int(np.argmin(de))
        if de[k_e] < ds[k_s] - JOIN_TOL:
            piece = _reversed(pieces[k_e])
            used[k_e] = True
        else:
            piece = pieces[k_s]
            used[k_s] = True
        out.append(piece)
        here = np.array(piece["move"].end[:2])
    return out
