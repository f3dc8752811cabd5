"""CAD/CAM files to robot programs: DXF contours (:mod:`.dxf`) and G-code (:mod:`.gcode`)
become tool paths (:mod:`.toolpath`), written in our language with a comment naming the
source line of every move.

>>> from scaractl.importers import import_file
>>> result = import_file("part.nc", z=40.0, feed=50.0)     # doctest: +SKIP
>>> print(result.text)                                       # doctest: +SKIP
"""

from __future__ import annotations

from pathlib import Path

from scaractl.errors import ScaraError
from scaractl.lang.units import ACCELERATION, JERK, LENGTH, SPEED
from scaractl.importers.toolpath import Imported, SourceError, Toolpath, write_program

#: File extensions and the reader of each.
READERS = {".dxf": "dxf", ".nc": "gcode", ".gcode": "gcode", ".ngc": "gcode", ".tap": "gcode"}

__all__ = ["Imported", "READERS", "SourceError", "Toolpath", "import_file", "write_program"]


def import_file(path: str | Path, z: float = 40.0, feed: float = 50.0,
                offset: tuple[float, float] = (0.0, 0.0), order: str = "chain",
                accel: float | None = None, decel: float | None = None,
                jerk: float | None = None) -> Imported:
    """Read ``path`` (by extension: .dxf, or .nc/.gcode/.ngc/.tap) and write it as a program.

    ``z`` [mm]: a DXF's working height, and where a G-code file's Z0 lies; ``feed`` [mm/s]:
    the feed of a DXF's moves and of G-code moves before the first F word; ``offset``
    (x, y) [mm]: added to every point (to place the drawing in the arm's reach); ``order``
    (DXF): ``chain`` joins entities end to end by proximity, ``drawing`` keeps the file's order.
    ``accel``, ``decel`` [mm/s^2], ``jerk`` [mm/s^3]: written as ``ACCEL``, ``DECEL``,
    ``JERK`` at the top (None: the arm's defaults hold).
    """
    path = Path(path)
    kind = READERS.get(path.suffix.lower())
    if kind is None:
        raise ScaraError(f"cannot tell what {path} is: import reads "
                         f"{', '.join(READERS)} files")
    limits = {"ACCEL": accel, "DECEL": decel, "JERK": jerk}
    for wrong in (SPEED.problem(feed, "--feed", positive=True), LENGTH.problem(z, "--z"),
                  *(LENGTH.problem(v, f"--offset {axis}") for axis, v in zip("xy", offset)),
                  *(kind_.problem(v, f"--{name.lower()}", positive=True)
                    for (name, v), kind_ in zip(limits.items(), (ACCELERATION, ACCELERATION, JERK))
                    if v is not None)):
        if wrong:                 # as the language's ranges: before any number is used
            raise ScaraError(wrong)
    if kind == "dxf":
        from scaractl.importers.dxf import read_dxf

        toolpath = read_dxf(path, z, feed, offset, order)
    else:
        from scaractl.importers.gcode import read_gcode

        toolpath = read_gcode(path, z, feed, offset)
    toolpath.limits = {k: v for k, v in limits.items() if v is not None}
    toolpath.settings += "".join(f", {k.lower()} {v:g} mm/s^{3 if k == 'JERK' else 2}"
                                 for k, v in toolpath.limits.items())
    return write_program(toolpath)
