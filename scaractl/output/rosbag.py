"""The joint stream as a ROS 2 bag: one MCAP file (rosbag2's MCAP storage) that ``ros2 bag
play``, Foxglove and RViz open (docs/ros.md).

Topics, one message a cycle on the first two, stamped ``start + t``:

* ``/joint_states``, ``sensor_msgs/msg/JointState``: j1..j4 (the URDF's joint names,
  :mod:`scaractl.kinematics.urdf`), positions in rad, rad, m, rad;
* ``/tf``, ``tf2_msgs/msg/TFMessage``: the arm's chain base_link -> l1 -> l2 -> quill ->
  flange -> tcp, the last the TCP of the tool in force (the stream's x, y, z, phi);
* ``/scaractl/trajectory``, ``trajectory_msgs/msg/JointTrajectory``: the whole stream as one
  message at the start (header stamp 0: "start on receipt" for a joint_trajectory_controller);
* ``/scaractl/do<n>``, ``std_msgs/msg/Bool``: each digital output the program sets, at the
  first row and at every row where it changes.

rosbags writes the bag (schemas in ros2msg, messages in CDR, the ``ros2`` profile, the
``rosbag2`` metadata record, QoS offers), its MCAP storage extended by
:mod:`scaractl.output.bag_storage` to take rows of messages at once. The messages of a piece of
rows are encoded at once: rosbags serializes one message whose fixed-size fields hold distinct
marker values, the fields' byte offsets are found by those markers, and numpy fills them for
every row (:class:`_Layout`). The JointTrajectory, whose size grows with the stream (56 bytes
a point), is built in a temporary file and copied into the bag as one chunk of its own, so
that memory stays bounded whatever the length.
"""

from __future__ import annotations

import os
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from scaractl.errors import ScaraError
from scaractl.kinematics.robot import JOINTS, Robot
from scaractl.kinematics.urdf import BASE, LINKS, TCP

JOINT_STATES, TF, TRAJECTORY = "/joint_states", "/tf", "/scaractl/trajectory"
#: The TF chain's frames, parent before child (the URDF's links).
FRAMES = (BASE, *LINKS, TCP)
#: Message types by topic (digital outputs: :data:`OUTPUT_TYPE` on ``/scaractl/do<n>``).
TYPES = {JOINT_STATES: "sensor_msgs/msg/JointState", TF: "tf2_msgs/msg/TFMessage",
         TRAJECTORY: "trajectory_msgs/msg/JointTrajectory"}
OUTPUT_TYPE = "std_msgs/msg/Bool"
#: The largest stamp a ``builtin_interfaces/Time`` holds: int32 seconds (2038-01-19T03:14:07Z).
MAX_SECONDS = 2**31 - 1
#: Rows whose messages are built at once.
PIECE = 8192
#: rosbag2 metadata version 8 (Iron; Humble's MCAP plugin and Jazzy read it).
BAG_VERSION = 8


@dataclass(frozen=True)
class BagTarget(os.PathLike):
    """An output path with what a bag needs beyond the stream: the arm (its link lengths for
    /tf; None: the built-in arm) and the stamp of t = 0 [ns since the Unix epoch; None: now]."""

    path: Path
    robot: Robot | None = None
    start_ns: int | None = None

    def __fspath__(self) -> str:
        return os.fspath(self.path)


def topic_of_output(column: str) -> str:
    """The topic of a stream's digital output column ``do<n>``."""
    return f"/scaractl/{column}"


def parse_stamp(text: str | None) -> int | None:
    """``--stamp``: seconds since the Unix epoch (``1767225600.25``) or an ISO 8601 time with
    its zone (``2026-01-01T00:00:00Z``) -> ns; None without the option (now)."""
    import re
    from datetime import datetime
    from decimal import Decimal, InvalidOperation

    if text is None:
        return None
    text = text.strip()
    try:
        exact = Decimal(text) * 10**9
        exact = exact if exact.is_finite() else None
    except (InvalidOperation, ValueError):
        exact = None
    if exact is None:
        # the seconds' fraction apart: datetime keeps microseconds only
        whole = re.sub(r"(T\d\d:\d\d:\d\d)[.,](\d+)", r"\1", text, count=1)
        digits = re.search(r"T\d\d:\d\d:\d\d[.,](\d+)", text)
        try:
            when = datetime.fromisoformat(whole)
        except ValueError:
            raise ScaraError(f"--stamp {text!r}: expected seconds since the Unix epoch (e.g. "
                             "1767225600.5) or an ISO 8601 time (e.g. 2026-01-01T12:00:00Z)") from None
        if when.tzinfo is None:
            raise ScaraError(f"--stamp {text!r}: give the time zone (e.g. Z or +01:00)")
        exact = Decimal(int(when.timestamp())) * 10**9
        if digits:
            exact += Decimal("0." + digits.group(1)) * 10**9
    if exact != exact.to_integral_value():
        raise ScaraError(f"--stamp {text!r}: finer than the nanosecond a ROS 2 time stamp holds")
    ns = int(exact)
    if not 0 <= ns <= MAX_SECONDS * 10**9:
        raise ScaraError(f"--stamp {text!r}: must lie in 1970-01-01 .. 2038-01-19T03:14:07Z "
                         f"(0 .. {MAX_SECONDS} s), the range of a ROS 2 time stamp")
    return ns


class _Markers:
    """Distinct marker values for a message's fixed-size fields: ``fields`` maps each field's
    name to its kind (``f8``, ``i4``, ``u4``) and marker."""

    def __init__(self) -> None:
        self.fields: dict[str, tuple[str, float | int]] = {}

    def __call__(self, name: str, kind: str):
        k = len(self.fields) + 1
        value = (float(np.pi * 1e-7 * (1.0 + k / 1024.0)) if kind == "f8"
                 else 0x3A5C0000 + 97 * k)      # int32 / uint32: positive, below 2^31
        self.fields[name] = (kind, value)
        return value


class _Layout:
    """One message type's CDR bytes (from ``skip`` on) with fixed-size fields at known offsets:
    ``data`` is a message serialized with markers in the ``fields`` to be filled (name ->
    (kind, marker)); each marker, found exactly once, gives its field's offset."""

    def __init__(self, data: bytes, fields: dict, skip: int = 0) -> None:
        self.template = np.frombuffer(data[skip:], dtype=np.uint8)
        offsets = {}
        for name, (kind, value) in fields.items():
            mark = np.array(value, dtype="<" + kind).tobytes()
            at = data.find(mark, skip)
            if at < 0 or data.find(mark, at + 1) >= 0:
                raise RuntimeError(f"cannot place the field {name} in the CDR template")
            offsets[name] = at - skip
        self.dtype = np.dtype({"names": list(offsets),
                               "formats": ["<" + fields[n][0] for n in offsets],
                               "offsets": list(offsets.values()),
                               "itemsize": len(self.template)})

    @property
    def size(self) -> int:
        return len(self.template)

    def fill(self, n: int, values: dict) -> np.ndarray:
        """``n`` messages, one a row, as an (n, size) uint8 array: the template with
        ``values`` (name -> scalar or (n,) array) in their fields."""
        buf = np.tile(self.template, (n, 1))
        rows = buf.reshape(-1).view(self.dtype)
        for name, value in values.items():
            rows[name] = value
        return buf


class _Messages:
    """The bag's message layouts, made with rosbags' message classes and serializer."""

    def __init__(self, store) -> None:
        self.store = store
        t = store.types
        self.Time, self.Header = t["builtin_interfaces/msg/Time"], t["std_msgs/msg/Header"]
        empty = np.zeros(0)

        def joint_state(m):
            return t[TYPES[JOINT_STATES]](
                header=self.Header(stamp=self.Time(sec=m("sec", "i4"), nanosec=m("nsec", "u4")),
                                   frame_id=""),
                name=list(JOINTS), position=np.array([m(j, "f8") for j in JOINTS]),
                velocity=empty, effort=empty)

        def transforms(m):
            vector, quaternion = t["geometry_msgs/msg/Vector3"], t["geometry_msgs/msg/Quaternion"]
            return t[TYPES[TF]](transforms=[t["geometry_msgs/msg/TransformStamped"](
                header=self.Header(stamp=self.Time(sec=m(f"sec{k}", "i4"),
                                                   nanosec=m(f"nsec{k}", "u4")),
                                   frame_id=FRAMES[k]),
                child_frame_id=FRAMES[k + 1],
                transform=t["geometry_msgs/msg/Transform"](
                    translation=vector(x=m(f"x{k}", "f8"), y=m(f"y{k}", "f8"), z=m(f"z{k}", "f8")),
                    rotation=quaternion(x=0.0, y=0.0, z=m(f"qz{k}", "f8"), w=m(f"qw{k}", "f8"))))
                for k in range(len(FRAMES) - 1)])

        def trajectory(m, points: int):
            point, duration = t["trajectory_msgs/msg/JointTrajectoryPoint"], t["builtin_interfaces/msg/Duration"]
            return t[TYPES[TRAJECTORY]](
                header=self.Header(stamp=self.Time(sec=0, nanosec=0), frame_id=""),
                joint_names=list(JOINTS),
                points=[point(positions=np.array([m(f"{k}:{j}", "f8") for j in JOINTS]),
                              velocities=empty, accelerations=empty, effort=empty,
                              time_from_start=duration(sec=m(f"{k}:sec", "i4"),
                                                       nanosec=m(f"{k}:nsec", "u4")))
                        for k in range(points)])

        self.joint_state = self._layout(TYPES[JOINT_STATES], joint_state)
        self.tf = self._layout(TYPES[TF], transforms)
        # The trajectory: its head (the header, the names, the count, point 0), then one
        # unit a point; a message of 3 points checks the units repeat (CDR alignment).
        sizes, data = [], []
        for points in (1, 2, 3):
            m = _Markers()
            data.append((bytes(store.serialize_cdr(trajectory(m, points), TYPES[TRAJECTORY])), m))
            sizes.append(len(data[-1][0]))
        (one, m1), (two, m2), _ = data
        if sizes[2] - sizes[1] != sizes[1] - sizes[0]:
            raise RuntimeError("JointTrajectory points do not repeat in CDR")
        self.head = _Layout(one, m1.fields)
        self.count_offset = next(i for i in range(len(one)) if one[i] != two[i])
        self.unit = _Layout(two, {name[2:]: v for name, v in m2.fields.items()
                                  if name.startswith("1:")}, skip=len(one))

    def _layout(self, typename: str, build) -> _Layout:
        m = _Markers()
        return _Layout(bytes(self.store.serialize_cdr(build(m), typename)), m.fields)

    def serialize(self, message, typename: str) -> bytes:
        return bytes(self.store.serialize_cdr(message, typename))


def _si_joints(cols: dict) -> list[np.ndarray]:
    """j1..j4 of a chunk in rad, rad, m, rad."""
    return [np.radians(cols["j1"]), np.radians(cols["j2"]), cols["j3"] * 1e-3,
            np.radians(cols["j4"])]


def _chain(cols: dict, robot: Robot, q: list[np.ndarray]) -> dict[str, np.ndarray]:
    """The /tf fields of a chunk: each link's transform from its parent [m, quaternion about z],
    the last the TCP's from the flange (the tool in force: the stream's pose less the flange's)."""
    from scaractl.kinematics.scara import planar_forward

    fx, fy = planar_forward(robot, cols["j1"], cols["j2"])
    yaw = cols["j1"] + cols["j2"] + cols["j4"]                  # the flange's [deg]
    a = np.radians(yaw)
    dx, dy = (cols["x"] - fx) * 1e-3, (cols["y"] - fy) * 1e-3
    tool = (np.cos(a) * dx + np.sin(a) * dy, np.cos(a) * dy - np.sin(a) * dx,
            (cols["z"] - robot.z_offset - cols["j3"]) * 1e-3, np.radians(cols["phi"] - yaw))
    zero = 0.0
    moves = [(zero, zero, zero, q[0]), (robot.l1 * 1e-3, zero, zero, q[1]),
             (robot.l2 * 1e-3, zero, robot.z_offset * 1e-3 + q[2], zero), (zero, zero, zero, q[3]),
             tool]
    values = {}
    for k, (x, y, z, angle) in enumerate(moves):
        values.update({f"x{k}": x, f"y{k}": y, f"z{k}": z,
                       f"qz{k}": np.sin(np.multiply(angle, 0.5)), f"qw{k}": np.cos(np.multiply(angle, 0.5))})
    return values


def write_bag(chunks, tmp: Path, path: Path, target=None, prefix: str = ".bag.") -> int:
    """Write the stream's column chunks as a ROS 2 bag (one MCAP file) to ``tmp``, the
    temporary file of ``path``; ``target``: a :class:`BagTarget` (the arm, the start stamp),
    or a plain path (the built-in arm, now); ``prefix``: of the temporary directory beside
    ``tmp`` the bag is made in. Returns the number of rows."""
    from rosbags.rosbag2.enums import CompressionFormat, CompressionMode, StoragePlugin
    from rosbags.typesys import Stores, get_typestore

    from scaractl.kinematics.robot import default_robot
    from scaractl.output.bag_storage import BagWriter

    robot = getattr(target, "robot", None) or default_robot()
    start = getattr(target, "start_ns", None)
    start = time.time_ns() if start is None else start
    store = get_typestore(Stores.ROS2_JAZZY)
    messages = _Messages(store)
    with tempfile.TemporaryDirectory(dir=tmp.parent, prefix=prefix,
                                     suffix=".bag") as work:
        name = path.stem or "bag"       # the bag's file name in its metadata: the target's
        bag = BagWriter(Path(work) / name, version=BAG_VERSION, storage_plugin=StoragePlugin.MCAP)
        bag.set_compression(CompressionMode.STORAGE, CompressionFormat.ZSTD)
        bag.open()
        try:
            n = _write_messages(bag, store, messages, chunks, robot, start, Path(work) / "trajectory.cdr")
            bag.close()
        except BaseException:
            bag.abort()
            raise
        os.replace(Path(work) / name / f"{name}.mcap", tmp)
    return n


def _offers(latched: bool = False) -> list:
    """The QoS a topic's publisher offered, as rosbag2 records it: reliable, volatile (the
    trajectory transient-local: a controller that subscribes late still receives it)."""
    from rosbags.interfaces import (Qos, QosDurability, QosHistory, QosLiveliness,
                                    QosReliability, QosTime)

    forever = QosTime(2**31 - 1, 2**32 - 1)
    durability = QosDurability.TRANSIENT_LOCAL if latched else QosDurability.VOLATILE
    return [Qos(QosHistory.UNKNOWN, 0, QosReliability.RELIABLE, durability, forever, forever,
                QosLiveliness.AUTOMATIC, forever, False)]


def _write_messages(bag, store, messages: _Messages, chunks, robot: Robot, start: int,
                    trajectory: Path) -> int:
    """The topics' messages, chunk by chunk; the trajectory built in the file ``trajectory``."""
    from scaractl.output.bag_storage import RECORD_HEADER, records

    conn = {topic: bag.add_connection(topic, kind, typestore=store,
                                      offered_qos_profiles=_offers(topic == TRAJECTORY))
            for topic, kind in TYPES.items()}
    outputs, last = {}, {}          # a digital output's connection, its value on the last row
    js, tf, n = conn[JOINT_STATES], conn[TF], 0
    with open(trajectory, "wb") as traj:
        for cols in _pieces(chunks):
            rows = len(cols["t"])
            if rows == 0:
                continue
            ns = start + np.round(cols["t"] * 1e9).astype(np.int64)
            if ns[-1] // 10**9 > MAX_SECONDS:
                raise ScaraError(f"the bag's stamps would pass 2038-01-19T03:14:07Z (at t = "
                                 f"{cols['t'][-1]:g} s), the last a ROS 2 time stamp holds: "
                                 "choose an earlier --stamp")
            states, tfs, points = _piece(messages, cols, ns, start, robot, first=n == 0)
            traj.write(points)
            events = _output_events(bag, store, cols, outputs, last)
            block = records(ns, [(js.id, states), (tf.id, tfs)])
            widths = [(js, RECORD_HEADER.itemsize + states.shape[1]),
                      (tf, RECORD_HEADER.itemsize + tfs.shape[1])]
            done = 0
            for row, connection, data in events + [(rows - 1, None, None)]:
                if row + 1 > done:          # the cycles up to the event's, then the event
                    bag.write_rows(block[done:row + 1], ns[done:row + 1], widths)
                    done = row + 1
                if connection is not None:
                    bag.write(connection, int(ns[row]), data)
            n += rows
        if n:
            traj.seek(messages.count_offset)
            traj.write(n.to_bytes(4, "little"))
    if n == 0:
        empty = store.types[TYPES[TRAJECTORY]](
            header=messages.Header(stamp=messages.Time(sec=0, nanosec=0), frame_id=""),
            joint_names=list(JOINTS), points=[])
        trajectory.write_bytes(messages.serialize(empty, TYPES[TRAJECTORY]))
    bag.write_file(conn[TRAJECTORY], start, trajectory)
    return n


def _piece(messages: _Messages, cols: dict, ns: np.ndarray, start: int, robot: Robot,
           first: bool) -> tuple[np.ndarray, np.ndarray, bytes]:
    """A piece's JointState and TFMessage messages, (rows, size) uint8 each, and its points of
    the JointTrajectory (with the message's head before the first point of the stream)."""
    sec, nsec = np.divmod(ns, 10**9)
    q = _si_joints(cols)
    joints = dict(zip(JOINTS, q))
    states = messages.joint_state.fill(len(ns), {"sec": sec, "nsec": nsec, **joints})
    stamps = {f"{p}{k}": v for k in range(len(FRAMES) - 1) for p, v in (("sec", sec), ("nsec", nsec))}
    tfs = messages.tf.fill(len(ns), {**stamps, **_chain(cols, robot, q)})
    rel_sec, rel_nsec = np.divmod(ns - start, 10**9)
    points = dict(joints, sec=rel_sec, nsec=rel_nsec)
    head = b""
    if first:
        head = messages.head.fill(1, {f"0:{k}": v[0] for k, v in points.items()}).tobytes()
        points = {k: v[1:] for k, v in points.items()}
    return states, tfs, head + messages.unit.fill(len(points["sec"]), points).tobytes()


def _pieces(chunks):
    """The stream's chunks cut into pieces of at most :data:`PIECE` rows (the messages of a
    piece are built at once: some 1.5 kB a row)."""
    for cols in chunks:
        rows = len(cols["t"])
        for a in range(0, rows, PIECE):
            yield cols if rows <= PIECE else {k: v[a:a + PIECE] for k, v in cols.items()}


def _output_events(bag, store, cols: dict, outputs: dict, last: dict) -> list:
    """The digital outputs' messages of a chunk, (row, connection, bytes) in row order: each
    output's value at the first row and at every row where it changes."""
    events = []
    for column in (c for c in cols if c.startswith("do")):
        values = np.asarray(cols[column])
        if column not in outputs:
            outputs[column] = bag.add_connection(topic_of_output(column), OUTPUT_TYPE,
                                                 typestore=store, offered_qos_profiles=_offers())
            changed = np.flatnonzero(np.diff(values, prepend=values[0] ^ 1))
        else:
            changed = np.flatnonzero(np.diff(values, prepend=last[column]))
        last[column] = values[-1]
        kind = store.types[OUTPUT_TYPE]
        for row in changed.tolist():
            data = bytes(store.serialize_cdr(kind(data=bool(values[row])), OUTPUT_TYPE))
            events.append((row, outputs[column], data))
    events.sort(key=lambda event: event[0])
    return events
