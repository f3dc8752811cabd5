"""``simulate --save FILE.rrd``: the simulated runs as a Rerun recording.

Beside ``scaractl/output/viewer.py`` (the program's own view), for the simulation's results. One
label per run, ``<profile>`` or ``<profile> <f> Hz``; every step of the run is logged with
columns (``send_columns``). Entities:

- ``/world/command/<label>`` and ``/world/simulated/<label>``: the commanded and simulated
  TCP paths [mm]; ``/world/deviation_x100/<label>``: the command plus 100 times the TCP's
  deviation, so micrometres show; ``/world/tcp/<label>``: the simulated TCP in time;
- ``/error/<label>``: the TCP's distance from the command [um];
- ``/torque/<j>/<label>``: the motor torques [N m, j3 N].
"""

from __future__ import annotations

from pathlib import Path

import rerun as rr
import rerun.blueprint as rrb

from scaractl.kinematics.robot import JOINTS
from scaractl.physics.study import SimReport
from scaractl.output.viewer import APP_ID, COLORS, TIMELINE

TORQUE_UNITS = ("N m", "N m", "N", "N m")
#: Deviations are drawn this many times larger.
MAGNIFY = 100.0
#: At most this many points in a drawn path (the plots keep every step).
PATH_POINTS = 20_000


def labels(report: SimReport) -> list[str]:
    """One name per run: the profile, and the resonance when there are several."""
    several = len({r["f_res_hz"] for r in report.runs}) > 1
    return [r["profile"] + (f" {r['f_res_hz']:g} Hz" if several else "") for r in report.runs]


def blueprint() -> rrb.Blueprint:
    return rrb.Blueprint(
        rrb.Vertical(
            rrb.Horizontal(rrb.Spatial3DView(origin="/world", name="TCP: command, simulated, "
                                             f"deviation x{MAGNIFY:g} [mm]"),
                           rrb.TimeSeriesView(origin="/error", name="TCP error [um]"),
                           column_shares=[3, 2]),
            rrb.Horizontal(*(rrb.TimeSeriesView(origin=f"/torque/{j}", name=f"{j} torque [{u}]")
                             for j, u in zip(JOINTS, TORQUE_UNITS))),
            row_shares=[3, 2]),
        rrb.TimePanel(timeline=TIMELINE), collapse_panels=True)


def record(report: SimReport, rec: rr.RecordingStream) -> int:
    """Log every run of ``report`` into ``rec``; returns the steps logged."""
    rec.log("/world", rr.ViewCoordinates.RIGHT_HAND_Z_UP, static=True)
    steps = 0
    for k, (label, s) in enumerate(zip(labels(report), report.series)):
        color = COLORS[k % len(COLORS)]
        every = slice(None, None, max(1, len(s.t) // PATH_POINTS))
        magnified = s.tcp_command + MAGNIFY * (s.tcp - s.tcp_command)
        for entity, points in (("command", s.tcp_command), ("simulated", s.tcp),
                               (f"deviation_x{MAGNIFY:g}", magnified)):
            rec.log(f"/world/{entity}/{label}", rr.LineStrips3D(
                [points[every]], colors=[color], radii=[0.3], labels=[label]), static=True)
        index = [rr.TimeColumn(TIMELINE, duration=s.t)]
        rec.send_columns(f"/world/tcp/{label}", index, rr.Points3D.columns(positions=s.tcp))
        rec.log(f"/error/{label}", rr.SeriesLines(names=[f"{label} [um]"], colors=[color]),
                static=True)
        rec.send_columns(f"/error/{label}", index, rr.Scalars.columns(scalars=s.error * 1e3))
        for j, (name, unit) in enumerate(zip(JOINTS, TORQUE_UNITS)):
            entity = f"/torque/{name}/{label}"
            rec.log(entity, rr.SeriesLines(names=[f"{label} [{unit}]"], colors=[color]),
                    static=True)
            rec.send_columns(entity, index, rr.Scalars.columns(scalars=s.torque[:, j]))
        steps += len(s.t)
    return steps


def save(report: SimReport, path: Path) -> int:
    """Write the recording to ``path`` (.rrd); returns the steps logged."""
    rec = rr.RecordingStream(APP_ID)
    rec.save(path, default_blueprint=blueprint())
    try:
        return record(report, rec)
    finally:
        rec.flush()
        rec.disconnect()
