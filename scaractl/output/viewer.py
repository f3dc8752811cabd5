"""The Rerun view of a program: the arm moving, its path, and the profiles in time.

The only module that imports rerun. Everything is logged with columns (``send_columns``),
one row per cycle of the stream, chunk by chunk, so a long program logs in seconds and in
bounded memory. Entities:

- ``/world/arm/...``: the arm as a transform tree (base, j1 + upper arm, j2 + forearm,
  j3 / j4 + Z shaft and tool), driven by the first profile's joint stream;
- ``/world/path``: the programmed path; ``/world/trail/<profile>``: the tool's sampled trail;
  ``/world/labels/<profile>``: the profile's name beside its trail, each at its own place;
  ``/world/tcp``: the tool point in time;
- ``/joints/<j>/<profile>``: joint positions [deg, j3 mm];
- ``/profiles/<pos|vel|acc|jerk>/<profile>``: the TCP's distance travelled since the start
  [mm] (cumulative over the moves), its speed, acceleration (the stream's v, a, on joint
  moves too) and sampled jerk (a[k] - a[k-1]) / Ts [mm/s^3].

The web view (:func:`serve_web`) starts Rerun's own command line (``python -m rerun
--serve-web``), which binds the address it is given, and logs the recording into its gRPC
proxy, which keeps it for every browser that connects.
"""

from __future__ import annotations

import ipaddress
import os
import re
import shutil
import signal
import socket
import subprocess
import sys
import tempfile
import time
import urllib.parse
from collections.abc import Mapping
from pathlib import Path

import numpy as np
import rerun as rr
import rerun.blueprint as rrb

from scaractl.errors import ScaraError
from scaractl.kinematics.robot import JOINT_UNITS, JOINTS
from scaractl.kinematics.scara import forward
from scaractl.motion.sampler import Sampler
from scaractl.motion.pieces import Trajectory

APP_ID = "scaractl"
TIMELINE = "time"
#: Path quantities: entity name, stream column, unit.
QUANTITIES = (("pos", "s", "mm"), ("vel", "v", "mm/s"), ("acc", "a", "mm/s^2"),
              ("jerk", "jerk", "mm/s^3"))
PLOT_NAMES = ("TCP distance travelled", "TCP speed", "TCP acceleration", "TCP jerk, sampled")
SERIES_NAMES = ("", "", "", "sampled")
#: How far each profile's label stands above its trail [mm per profile].
LABEL_RISE = 12.0
COLORS = ((230, 85, 60), (50, 130, 220), (60, 170, 90), (200, 150, 40), (150, 90, 200))
#: At most this many points in a drawn trail (it is a picture; the plots keep every row).
TRAIL_POINTS = 20_000
#: Height of the link plane above the flange's highest position [mm].
SHAFT_HEAD = 50.0
#: Bind addresses that listen on every interface.
WILDCARDS = ("0.0.0.0", "::")
#: How long the web viewer may take to open its ports [s].
START_TIMEOUT_S = 30.0
#: What the web viewer's gRPC proxy may keep of the recording for late browsers.
SERVER_MEMORY = "4GiB"
_ANSI = re.compile(r"\x1b\[[0-9;]*m")


def has_display() -> bool:
    """Whether a native viewer can open here (spawning one without a display hangs ~11 s)."""
    if sys.platform in ("darwin", "win32"):
        return True
    return bool(os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY"))


def blueprint(profiles, jerk_range: float | None = None) -> rrb.Blueprint:
    """The 3D arm beside the path plots; the joint positions beneath; the time panel folded.

    One legend, on the path position plot (its top left stays empty: the position only
    grows); the profiles keep their colours on every plot. ``jerk_range`` [mm/s^3] clips the
    jerk plot's axis (the trapezoid's spikes run off it rather than flattening the rest).
    """
    hidden = rrb.PlotLegend(visible=False)
    plots = []
    for (q, _, unit), name in zip(QUANTITIES, PLOT_NAMES):
        axis = (rrb.ScalarAxis(range=(-jerk_range, jerk_range), zoom_lock=False)
                if q == "jerk" and jerk_range else None)
        legend = rrb.PlotLegend(corner=rrb.Corner2D.LeftTop, visible=True) if q == "pos" else hidden
        plots.append(rrb.TimeSeriesView(origin=f"/profiles/{q}", name=f"{name} [{unit}]",
                                        axis_y=axis, plot_legend=legend))
    joints = [rrb.TimeSeriesView(origin=f"/joints/{j}", name=f"{j} [{u}]", plot_legend=hidden)
              for j, u in zip(JOINTS, JOINT_UNITS)]
    return rrb.Blueprint(
        rrb.Vertical(
            rrb.Horizontal(rrb.Spatial3DView(origin="/world", name="arm and path"),
                           rrb.Vertical(*plots), column_shares=[1, 1]),
            rrb.Horizontal(*joints),
            row_shares=[3, 1]),
        rrb.TimePanel(timeline=TIMELINE, state="collapsed"),
        collapse_panels=True,
    )


def jerk_axis(peaks: Mapping[str, float]) -> float | None:
    """The jerk plot's half range [mm/s^3]: 1.2 times the largest sampled jerk of the
    jerk-limited profiles (None, no clipping, if there are only trapezoids)."""
    limited = [v for p, v in peaks.items() if p != "trapezoid" and v > 0]
    return 1.2 * max(limited) if limited and "trapezoid" in peaks else None


def record(trajectories: Mapping[str, Trajectory], rec: rr.RecordingStream) -> dict[str, int]:
    """Log ``trajectories`` (profile -> trajectory; the first drives the arm) into ``rec``,
    then its blueprint.

    Per profile: the TCP's distance travelled (path position, cumulative over the moves),
    speed, acceleration and the sampled jerk (the change of the acceleration over a cycle,
    the paper's method, so the trapezoid's steps show as spikes) [mm, mm/s, ...]. Returns the
    rows logged per profile: one per cycle of its stream.
    """
    profiles = list(trajectories)
    first = trajectories[profiles[0]]
    rec.log("/world", rr.ViewCoordinates.RIGHT_HAND_Z_UP, static=True)
    _log_arm_geometry(first, rec)
    _log_path(first, rec)
    rows, peaks = {}, {}
    for k, (profile, traj) in enumerate(trajectories.items()):
        color = COLORS[k % len(COLORS)]
        for (q, _, unit), name in zip(QUANTITIES, SERIES_NAMES):
            rec.log(f"/profiles/{q}/{profile}", rr.SeriesLines(
                names=[f"{profile} {name} [{unit}]".replace("  ", " ")], colors=[color]),
                static=True)
        for j, unit in zip(JOINTS, JOINT_UNITS):
            rec.log(f"/joints/{j}/{profile}",
                    rr.SeriesLines(names=[f"{profile} [{unit}]"], colors=[color]), static=True)
        sampler = Sampler(traj, check_limits=False)
        stride = max(1, sampler.count // TRAIL_POINTS)
        trail = []
        count, travelled, peak = 0, 0.0, 0.0
        last_xyz, last_a = None, None
        for chunk in sampler:
            c = chunk.columns
            index = [rr.TimeColumn(TIMELINE, duration=c["t"])]
            xyz = np.column_stack([c["x"], c["y"], c["z"]])
            steps = np.linalg.norm(np.diff(xyz, axis=0, prepend=xyz[:1] if last_xyz is None
                                           else last_xyz), axis=1)
            position = travelled + np.cumsum(steps)
            jerk = np.diff(c["a"], prepend=c["a"][0] if last_a is None else last_a) / traj.cycle
            peak = max(peak, float(np.max(np.abs(jerk))))
            for q, values in (("pos", position), ("vel", c["v"]), ("acc", c["a"]), ("jerk", jerk)):
                rec.send_columns(f"/profiles/{q}/{profile}", index,
                                 rr.Scalars.columns(scalars=values))
            for j in JOINTS:
                rec.send_columns(f"/joints/{j}/{profile}", index, rr.Scalars.columns(scalars=c[j]))
            trail.append(xyz[(count + np.arange(len(xyz))) % stride == 0])
            if k == 0:
                _send_arm(traj, c, index, rec)
                rec.send_columns("/world/tcp", index, rr.Points3D.columns(positions=xyz))
            count += len(xyz)
            travelled, last_xyz, last_a = float(position[-1]), xyz[-1:], c["a"][-1]
        trail.append(xyz[-1:])
        points = np.concatenate(trail)
        rec.log(f"/world/trail/{profile}",
                rr.LineStrips3D([points], colors=[color], radii=[0.6]), static=True)
        rec.log(f"/world/labels/{profile}", rr.Points3D(
            [_label_place(points, k, len(trajectories))], labels=[profile], colors=[color],
            radii=[2.0], show_labels=True), static=True)
        rows[profile] = count
        peaks[profile] = peak
    rec.send_blueprint(blueprint(profiles, jerk_axis(peaks)))
    return rows


def _label_place(points: np.ndarray, k: int, n: int) -> np.ndarray:
    """Where profile ``k`` of ``n`` writes its name: a point of its trail at its own share of
    the trail's length, raised by :data:`LABEL_RISE` mm per profile, so names stand apart."""
    steps = np.linalg.norm(np.diff(points, axis=0), axis=1)
    along = np.concatenate([[0.0], np.cumsum(steps)])
    at = np.searchsorted(along, along[-1] * (k + 1) / (n + 1))
    return points[min(at, len(points) - 1)] + [0.0, 0.0, LABEL_RISE * (k + 1)]


def _rot_z(deg: np.ndarray) -> np.ndarray:
    """Quaternions (x, y, z, w) of rotations about +z by ``deg``."""
    half = np.radians(deg) / 2.0
    zero = np.zeros_like(half)
    return np.column_stack([zero, zero, np.sin(half), np.cos(half)])


def _link_plane(traj: Trajectory) -> float:
    r = traj.robot
    return r.z_offset + r.z_stroke + SHAFT_HEAD


def _log_arm_geometry(traj: Trajectory, rec: rr.RecordingStream) -> None:
    """The static parts: each link under the joint that moves it (capsules lie along +x)."""
    r, h = traj.robot, _link_plane(traj)
    along_x = rr.Quaternion(xyzw=[0.0, np.sqrt(0.5), 0.0, np.sqrt(0.5)])
    rec.log("/world/arm", rr.Transform3D(translation=[0.0, 0.0, h]), static=True)
    rec.log("/world/arm/base", rr.Capsules3D(lengths=[h], radii=[25.0], translations=[[0, 0, -h]],
                                             colors=[(90, 90, 100)]), static=True)
    rec.log("/world/arm/j1/upper", rr.Capsules3D(lengths=[r.l1], radii=[18.0], quaternions=[along_x],
                                                 colors=[(240, 160, 40)]), static=True)
    rec.log("/world/arm/j1/elbow", rr.Transform3D(translation=[r.l1, 0.0, 0.0]), static=True)
    rec.log("/world/arm/j1/elbow/j2/fore", rr.Capsules3D(lengths=[r.l2], radii=[14.0],
                                                         quaternions=[along_x],
                                                         colors=[(240, 190, 80)]), static=True)
    rec.log("/world/arm/j1/elbow/j2/wrist", rr.Transform3D(translation=[r.l2, 0.0, 0.0]),
            static=True)
    shaft = "/world/arm/j1/elbow/j2/wrist/j3"
    rec.log(f"{shaft}/shaft", rr.Capsules3D(lengths=[r.z_stroke + SHAFT_HEAD], radii=[6.0],
                                            colors=[(180, 180, 190)]), static=True)
    rec.log(f"{shaft}/tool", rr.Arrows3D(vectors=[[30.0, 0.0, 0.0]], colors=[(220, 40, 40)],
                                         labels=["tool (phi)"]), static=True)


def _send_arm(traj: Trajectory, c: dict, index, rec: rr.RecordingStream) -> None:
    """The joints' motion: j1 and j2 rotate about z; j3 lowers the shaft and j4 turns it."""
    n = len(c["t"])
    rec.send_columns("/world/arm/j1", index, rr.Transform3D.columns(quaternion=_rot_z(c["j1"])))
    rec.send_columns("/world/arm/j1/elbow/j2", index,
                     rr.Transform3D.columns(quaternion=_rot_z(c["j2"])))
    down = traj.robot.z_offset + c["j3"] - _link_plane(traj)
    rec.send_columns("/world/arm/j1/elbow/j2/wrist/j3", index, rr.Transform3D.columns(
        translation=np.column_stack([np.zeros(n), np.zeros(n), down]),
        quaternion=_rot_z(c["j4"])))


def _log_path(traj: Trajectory, rec: rr.RecordingStream) -> None:
    """The programmed geometry: lines, arcs and splines; joint moves through FK."""
    strips = []
    for piece in traj.pieces:
        if not piece.cartesian:
            if piece.curve is not None:     # a MOVJ or its corner path, in scaled joint space
                s = np.linspace(0.0, piece.length, 64)
                q = piece.curve.point(s) * traj.robot.joint_scale
                strips.append(forward(traj.robot, q, piece.tool)[:, :3])
            continue
        n = int(np.clip(piece.length, 2, 2000))
        strips.append(piece.curve.point(np.linspace(0.0, piece.length, n)))
    if strips:
        rec.log("/world/path", rr.LineStrips3D(strips, colors=[(120, 120, 120)], radii=[0.4]),
                static=True)


def save(trajectories: Mapping[str, Trajectory], path: Path) -> dict[str, int]:
    """Write the recording to ``path`` (.rrd)."""
    rec = rr.RecordingStream(APP_ID)
    rec.save(path)
    try:
        return record(trajectories, rec)
    finally:
        rec.flush()
        rec.disconnect()


def spawn(trajectories: Mapping[str, Trajectory]) -> dict[str, int]:
    """Open the native viewer with the recording (needs a display)."""
    rec = rr.RecordingStream(APP_ID)
    rec.spawn()
    rows = record(trajectories, rec)
    rec.flush()
    return rows


class WebViewer:
    """Rerun's bundled command line serving the web viewer over HTTP on ``port`` and, on
    ``grpc_port``, a gRPC proxy that keeps what is logged into it for every browser that
    connects later (up to :data:`SERVER_MEMORY`); both bound to ``bind``. Lives as long as
    its child process (its own process group); :meth:`stop` ends the group and removes the
    temporary directory of its log.

    The proxy is fed over gRPC rather than given a saved file: given a file, rerun 0.41's
    server keeps a core busy for as long as it serves (measured: 90-99 % of a core, idle)."""

    def __init__(self, port: int, grpc_port: int, bind: str) -> None:
        self.workdir = Path(tempfile.mkdtemp(prefix="scaractl-view-"))
        self.log = self.workdir / "rerun.log"
        self.host = "127.0.0.1" if bind in WILDCARDS else bind
        with open(self.log, "wb") as log:
            self.process = subprocess.Popen(
                [sys.executable, "-m", "rerun", "--serve-web", "--bind", bind,
                 "--web-viewer-port", str(port), "--port", str(grpc_port),
                 "--server-memory-limit", SERVER_MEMORY],
                stdin=subprocess.DEVNULL, stdout=log, stderr=subprocess.STDOUT,
                start_new_session=True)
        shown = socket.gethostname() if bind in WILDCARDS else _url_host(bind)
        data = f"rerun+http://{shown}:{grpc_port}/proxy"
        self.address = f"http://{shown}:{port}/?url={urllib.parse.quote(data, safe='')}"
        self.proxy = f"rerun+http://{_url_host(self.host)}:{grpc_port}/proxy"
        self.ports = (port, grpc_port)

    def wait_ready(self, timeout: float = START_TIMEOUT_S) -> None:
        """Return once both ports accept connections; raise if the child exits first."""
        deadline = time.monotonic() + timeout
        pending = list(self.ports)
        while pending:
            if self.process.poll() is not None:
                raise ScaraError(f"the web viewer did not start: {self._last_words()}")
            if time.monotonic() > deadline:
                raise ScaraError(f"the web viewer did not open ports {pending} within "
                                 f"{timeout:g} s: {self._last_words()}")
            try:
                socket.create_connection((self.host, pending[0]), timeout=0.5).close()
                pending.pop(0)
            except OSError:
                time.sleep(0.1)

    def wait(self) -> None:
        """Block until the child ends (it serves until stopped); raise if it ends on its own."""
        self.process.wait()
        raise ScaraError(f"the web viewer stopped: {self._last_words()}")

    def stop(self) -> None:
        """End the child's process group and remove the temporary recording."""
        if self.process.poll() is None:
            try:
                os.killpg(self.process.pid, signal.SIGTERM)
                self.process.wait(timeout=5)
            except subprocess.TimeoutExpired:
                os.killpg(self.process.pid, signal.SIGKILL)
                self.process.wait()
            except ProcessLookupError:
                pass
        shutil.rmtree(self.workdir, ignore_errors=True)

    def _last_words(self) -> str:
        lines = [line for line in self.log.read_text(errors="replace").splitlines() if line.strip()]
        return _ANSI.sub("", lines[-1]).strip() if lines else f"exit code {self.process.returncode}"


def serve_web(trajectories: Mapping[str, Trajectory], port: int, grpc_port: int,
              bind: str = "127.0.0.1") -> tuple[WebViewer, dict[str, int]]:
    """Serve the recording to the web viewer (loopback unless ``bind`` says otherwise);
    returns the running :class:`WebViewer` (its ``address`` to open; ``stop()`` it) and the
    rows per profile. The recording stays served until the viewer is stopped."""
    for p in (port, grpc_port):
        _check_free(bind, p)
    server = WebViewer(port, grpc_port, bind)
    try:
        server.wait_ready()
        rec = rr.RecordingStream(APP_ID)
        rec.connect_grpc(server.proxy)
        try:
            rows = record(trajectories, rec)
            rec.flush()
        finally:
            rec.disconnect()
    except BaseException:
        server.stop()
        raise
    return server, rows


def _check_free(bind: str, port: int) -> None:
    """Raise a clear error if ``port`` cannot be listened on at ``bind`` (already in use)."""
    family = socket.AF_INET6 if ":" in bind else socket.AF_INET
    try:
        with socket.socket(family, socket.SOCK_STREAM) as probe:
            probe.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
            probe.bind((bind, port))
    except OSError as error:
        raise ScaraError(f"the web viewer cannot listen on {bind}:{port}: "
                         f"{error.strerror or error} (choose another --port; the recording "
                         "takes the next one)") from None


def is_loopback(bind: str) -> bool:
    """Whether ``bind`` (an address or host name) only listens to this machine."""
    if bind == "localhost":
        return True
    try:
        return ipaddress.ip_address(bind).is_loopback
    except ValueError:
        return False


def _url_host(host: str) -> str:
    return f"[{host}]" if ":" in host else host
