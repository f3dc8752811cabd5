"""ROS 2: the URDF (read by yourdfpy) and the MCAP bag of `run -o FILE.mcap` (read by the mcap
package with mcap_ros2's decoder, and by rosbags), checked against scaractl's own kinematics
and stream. To keep this file fast (decoding is some 100 us a message in pure Python), the
shipped programs run at a coarser cycle (a whole number of ms) where their own gives more than
ROWS rows; a synthetic stream of several chunks checks the chunk seams."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
from typer.testing import CliRunner

from scaractl.cli.main import app

from scaractl.kinematics.robot import default_robot, load_robot
from scaractl.kinematics.scara import forward

ROOT = Path(__file__).resolve().parents[1]
PROGRAMS = sorted(p for p in (ROOT / "programs").glob("*.scr"))
SI = np.array([math.pi / 180, math.pi / 180, 1e-3, math.pi / 180])
ROWS = 800
START = 1_767_225_600_123_456_789          # 2026-01-01T00:00:00.123456789Z [ns]

ARM = """name = "test-arm"
[links]
l1 = 325.0
l2 = 225.0
[z]
stroke = 200.0
offset = -37.5
[joints]
min = [-150.0, -145.0, 10.0, -400.0]
max = [140.0, 135.0, 190.0, 380.0]
speed = [320.0, 410.0, 900.0, 800.0]
accel = [1500.0, 2000.0, 3000.0, 4000.0]
jerk = [15000.0, 20000.0, 30000.0, 40000.0]
[home]
joints = [0.0, 90.0, 50.0, 0.0]
[cartesian]
speed = 50.0
accel = 100.0
decel = 100.0
jerk = 50000.0
[tools]
2 = [12.5, -40.0, -30.0, 37.0]
"""


def _urdf(tmp_path: Path, robot_file: Path | None, *args: str) -> Path:
    out = tmp_path / "arm.urdf"
    cmd = ["urdf", "-o", str(out), *args]
    if robot_file is not None:
        cmd += ["--robot", str(robot_file)]
    done = CliRunner().invoke(app, cmd)
    assert done.exit_code == 0, done.output
    return out


def _yaw(matrix: np.ndarray) -> float:
    return math.atan2(matrix[1, 0], matrix[0, 0])


def _wrapped(a) -> np.ndarray:
    return (np.asarray(a) + np.pi) % (2 * np.pi) - np.pi


@pytest.mark.parametrize("arm", ["built-in", "file"])
def test_urdf_forward_kinematics_equals_scaractl(tmp_path, arm):
    """yourdfpy's FK of the URDF at 1000 random joint vectors within the limits: the flange and
    the tcp (a tool) where scaractl puts them, to 1e-9 m and 1e-12 rad."""
    yourdfpy = pytest.importorskip("yourdfpy")
    robot_file = None
    if arm == "file":
        robot_file = tmp_path / "arm.toml"
        robot_file.write_text(ARM)
    robot = load_robot(robot_file)
    tool = (12.5, -40.0, -30.0, 37.0)
    path = _urdf(tmp_path, robot_file, "--tool", ",".join(map(str, tool)))
    model = yourdfpy.URDF.load(str(path), load_meshes=False, build_collision_scene_graph=False)
    assert model.actuated_joint_names == ["j1", "j2", "j3", "j4"]
    rng = np.random.default_rng(29)
    q = rng.uniform(robot.lower, robot.upper, size=(1000, 4))
    flange, tcp = forward(robot, q), forward(robot, q, tool)
    for row, f, t in zip(q, flange, tcp):
        model.update_cfg(row * SI)
        for frame, pose in (("flange", f), ("tcp", t)):
            m = model.get_transform(frame, "base_link")
            assert np.abs(m[:3, 3] - pose[:3] * 1e-3).max() <= 1e-9
            assert abs(_wrapped(_yaw(m) - math.radians(pose[3]))) <= 1e-12
            assert abs(m[2, 2] - 1.0) <= 1e-15            # the vertical stays vertical


def test_urdf_limits_and_inertials_equal_the_robot_file(tmp_path):
    yourdfpy = pytest.importorskip("yourdfpy")
    robot = default_robot()
    model = yourdfpy.URDF.load(str(_urdf(tmp_path, None)), load_meshes=False,
                               build_collision_scene_graph=False)
    kinds = {"j1": "revolute", "j2": "revolute", "j3": "prismatic", "j4": "revolute"}
    for i, name in enumerate(("j1", "j2", "j3", "j4")):
        joint = model.joint_map[name]
        assert joint.type == kinds[name]
        assert list(joint.axis) == [0, 0, 1]
        scale = 1e-3 if name == "j3" else math.pi / 180
        assert joint.limit.lower == pytest.approx(robot.joint_min[i] * scale, abs=1e-15)
        assert joint.limit.upper == pytest.approx(robot.joint_max[i] * scale, abs=1e-15)
        assert joint.limit.velocity == pytest.approx(robot.joint_speed[i] * scale, rel=1e-15)
        assert joint.limit.effort == robot.joint_effort[i]
    links = model.link_map
    assert links["l1"].inertial.mass == 3.0 and links["l2"].inertial.mass == 2.0
    assert links["l1"].inertial.origin[0, 3] == pytest.approx(0.110)
    assert links["quill"].inertial.mass == 0.5 and links["flange"].inertial.mass == 0.3
    assert links["payload"].inertial.mass == 0.5
    assert links["l1"].inertial.inertia[2, 2] == 0.020
    assert "tcp" not in links                            # no --tool: no tcp frame


def test_urdf_without_dynamics_or_effort_and_tool_by_number(tmp_path):
    yourdfpy = pytest.importorskip("yourdfpy")
    robot_file = tmp_path / "arm.toml"
    robot_file.write_text(ARM)
    model = yourdfpy.URDF.load(str(_urdf(tmp_path, robot_file, "--tool", "2")),
                               load_meshes=False, build_collision_scene_graph=False)
    assert all(model.link_map[n].inertial is None for n in ("l1", "l2", "quill", "flange"))
    assert all(model.joint_map[j].limit.effort == 0 for j in ("j1", "j2", "j3", "j4"))
    origin = model.joint_map["flange-tcp"].origin
    assert np.allclose(origin[:3, 3], [0.0125, -0.040, -0.030], atol=1e-15)


@pytest.mark.parametrize("args, message", [
    (["--tool", "1,2,3"], "expected x,y,z,phi"),
    (["--tool", "5"], "no tool 5"),
    (["--tool", "1,2,nan,0"], "expected x,y,z,phi"),
])
def test_urdf_bad_tool_is_one_line(args, message):
    done = CliRunner().invoke(app, ["urdf", *args])
    assert done.exit_code == 1 and message in done.output
    assert "Traceback" not in done.output and "<robot" not in done.output


# --- the bag ---------------------------------------------------------------------------------

def _run(program: Path, tmp_path: Path):
    """The program's stream (NPZ) and its bag, written from the same run settings."""
    from scaractl.lang import load_program
    from scaractl.output.rosbag import BagTarget
    from scaractl.pipeline.run import run_program

    robot = default_robot()
    prog = load_program(program, robot)
    rows = run_program(prog, robot).summary()["samples"]
    cycle = math.ceil(rows * prog.cycle / ROWS * 1e3) * 1e-3 if rows > ROWS else None
    npz, bag = tmp_path / f"{program.stem}.npz", tmp_path / f"{program.stem}.mcap"
    run_program(prog, robot, cycle=cycle, output=npz)
    run_program(prog, robot, cycle=cycle, output=BagTarget(bag, robot, START))
    with np.load(npz) as z:
        stream = {k: z[k] for k in z.files if k != "units"}
    return stream, bag


def _compose(transforms: np.ndarray) -> np.ndarray:
    """Rows of the /tf chain (rows, links, [x, y, z, qz, qw]) -> the last frame's x, y, z [m],
    yaw [rad] in base_link."""
    x = y = z = yaw = 0.0
    for k in range(transforms.shape[1]):
        tx, ty, tz, qz, qw = transforms[:, k].T
        c, s = np.cos(yaw), np.sin(yaw)
        x, y, z = x + c * tx - s * ty, y + s * tx + c * ty, z + tz
        yaw = yaw + 2 * np.arctan2(qz, qw)
    return np.stack([x, y, z, yaw], axis=1)


def _check_decoded(stream: dict, js, tf, traj, outputs) -> None:
    """The messages of one reader against the stream: counts, stamps, positions, the TCP."""
    n = len(stream["t"])
    expected = START + np.round(stream["t"] * 1e9).astype(np.int64)
    q = np.stack([stream[j] for j in ("j1", "j2", "j3", "j4")], axis=1) * SI
    assert len(js) == len(tf) == n
    stamps = np.array([m.header.stamp.sec * 10**9 + m.header.stamp.nanosec for m in js])
    assert np.abs((stamps - START) - stream["t"] * 1e9).max() <= 1.0        # 1 ns
    assert np.array_equal(stamps, expected)
    assert all(list(m.name) == ["j1", "j2", "j3", "j4"] for m in (js[0], js[-1]))
    assert np.abs(np.array([list(m.position) for m in js]) - q).max() <= 1e-12
    chain = np.array([[[t.transform.translation.x, t.transform.translation.y,
                        t.transform.translation.z, t.transform.rotation.z, t.transform.rotation.w]
                       for t in m.transforms] for m in tf])
    frames = [(t.header.frame_id, t.child_frame_id) for t in tf[0].transforms]
    assert frames == [("base_link", "l1"), ("l1", "l2"), ("l2", "quill"), ("quill", "flange"),
                      ("flange", "tcp")]
    tf_stamps = np.array([[t.header.stamp.sec * 10**9 + t.header.stamp.nanosec
                           for t in m.transforms] for m in tf])
    assert np.array_equal(tf_stamps, np.repeat(expected[:, None], 5, axis=1))
    tcp = _compose(chain)
    pose = np.stack([stream["x"], stream["y"], stream["z"]], axis=1) * 1e-3
    assert np.abs(tcp[:, :3] - pose).max() <= 1e-12
    assert np.abs(_wrapped(tcp[:, 3] - np.radians(stream["phi"]))).max() <= 1e-12
    assert len(traj) == 1
    points = traj[0].points
    assert list(traj[0].joint_names) == ["j1", "j2", "j3", "j4"] and len(points) == n
    assert np.abs(np.array([list(p.positions) for p in points]) - q).max() <= 1e-12
    from_start = np.array([p.time_from_start.sec * 10**9 + p.time_from_start.nanosec for p in points])
    assert np.array_equal(from_start, expected - START)
    for column in (c for c in stream if c.startswith("do")):
        values = stream[column].astype(int)
        rows = np.flatnonzero(np.diff(values, prepend=1 - values[0]))
        got = outputs[f"/scaractl/{column}"]
        assert [(stamp, bool(value)) for stamp, value in got] == \
            [(int(expected[r]), bool(values[r])) for r in rows]


@pytest.mark.parametrize("program", PROGRAMS, ids=lambda p: p.stem)
def test_bag_of_every_shipped_program_reads_back(tmp_path, program):
    pytest.importorskip("mcap_ros2")
    from mcap.reader import make_reader
    from mcap_ros2.decoder import DecoderFactory
    from rosbags.rosbag2 import Reader
    from rosbags.typesys import Stores, get_typestore

    stream, bag = _run(program, tmp_path)
    n = len(stream["t"])
    dout = [c for c in stream if c.startswith("do")]
    types = {"/joint_states": "sensor_msgs/msg/JointState", "/tf": "tf2_msgs/msg/TFMessage",
             "/scaractl/trajectory": "trajectory_msgs/msg/JointTrajectory",
             **{f"/scaractl/{c}": "std_msgs/msg/Bool" for c in dout}}
    # the mcap package's reader and mcap_ros2's CDR decoder
    with open(bag, "rb") as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        assert reader.get_header().profile == "ros2"
        summary = reader.get_summary()
        counts = summary.statistics.channel_message_counts
        seen = {}
        for channel in summary.channels.values():
            schema = summary.schemas[channel.schema_id]
            assert (schema.name, schema.encoding, channel.message_encoding) == \
                (types[channel.topic], "ros2msg", "cdr")
            assert "offered_qos_profiles" in channel.metadata
            seen[channel.topic] = counts[channel.id]
        assert set(seen) == set(types)
        assert seen["/joint_states"] == seen["/tf"] == n and seen["/scaractl/trajectory"] == 1
        assert any(m.name == "rosbag2" for m in reader.iter_metadata())
        decoded = {t: [] for t in types}
        stamps = {t: [] for t in types}
        for _, channel, message, value in reader.iter_decoded_messages(log_time_order=True):
            decoded[channel.topic].append(value)
            stamps[channel.topic].append(message.log_time)
    assert stamps["/joint_states"] == [m.header.stamp.sec * 10**9 + m.header.stamp.nanosec
                                       for m in decoded["/joint_states"]]
    assert stamps["/scaractl/trajectory"] == [START]
    _check_decoded(stream, decoded["/joint_states"], decoded["/tf"], decoded["/scaractl/trajectory"],
                   {t: list(zip(stamps[t], (m.data for m in decoded[t]))) for t in types
                    if t.startswith("/scaractl/do")})
    # rosbags' reader and deserializer
    store = get_typestore(Stores.ROS2_HUMBLE)
    with Reader(bag) as reader:
        assert {c.topic: c.msgtype for c in reader.connections} == types
        assert reader.message_count == 2 * n + 1 + sum(len(decoded[t]) for t in types
                                                       if t.startswith("/scaractl/do"))
        got = {t: [] for t in types}
        for connection, stamp, raw in reader.messages():
            got[connection.topic].append((stamp, store.deserialize_cdr(raw, connection.msgtype)))
    _check_decoded(stream, [m for _, m in got["/joint_states"]], [m for _, m in got["/tf"]],
                   [m for _, m in got["/scaractl/trajectory"]],
                   {t: [(s, m.data) for s, m in got[t]] for t in types if t.startswith("/scaractl/do")})


def test_bag_of_a_stream_of_several_chunks(tmp_path, monkeypatch):
    """Chunks of 1, 700 and 2500 rows, two outputs changing on and across their seams: rosbags
    reads back every row, the TCP of a tool, the trajectory whole, each change once."""
    from rosbags.rosbag2 import Reader
    from rosbags.typesys import Stores, get_typestore

    from scaractl.output.export import write_stream
    from scaractl.output.rosbag import BagTarget

    robot, tool = default_robot(), (5.0, 30.0, -20.0, 15.0)
    rng = np.random.default_rng(7)
    n = 3201
    q = np.cumsum(rng.normal(0, 0.05, size=(n, 4)), axis=0) + robot.home
    pose = forward(robot, q, tool)
    do1 = (np.arange(n) // 700 % 2).astype(np.int8)           # changes at the seam, row 701..
    do2 = (rng.random(n) < 0.01).astype(np.int8)
    stream = {"t": np.arange(n) * 0.004, **{j: q[:, i] for i, j in enumerate(("j1", "j2", "j3", "j4"))},
              **{c: pose[:, i] for i, c in enumerate(("x", "y", "z", "phi"))}, "do1": do1, "do2": do2}
    seams = [0, 1, 701, n]
    bag = tmp_path / "seams.mcap"
    write_stream(({k: v[a:b] for k, v in stream.items()} for a, b in zip(seams, seams[1:])),
                 BagTarget(bag, robot, START))
    store = get_typestore(Stores.ROS2_JAZZY)
    got = {}
    with Reader(bag) as reader:
        for connection, stamp, raw in reader.messages():
            got.setdefault(connection.topic, []).append(
                (stamp, store.deserialize_cdr(raw, connection.msgtype)))
    _check_decoded(stream, [m for _, m in got["/joint_states"]], [m for _, m in got["/tf"]],
                   [m for _, m in got["/scaractl/trajectory"]],
                   {t: [(s, m.data) for s, m in got[t]] for t in got if t.startswith("/scaractl/do")})


def test_a_failed_bag_leaves_nothing(tmp_path):
    """A stream that fails midway: no bag, no temporary file or directory beside it."""
    from scaractl.output.export import write_stream
    from scaractl.output.rosbag import BagTarget

    def chunks():
        t = np.arange(1000) * 0.002
        cols = {c: np.zeros(1000) for c in ("j1", "j2", "j3", "j4", "x", "y", "z", "phi")}
        yield {"t": t, **cols}
        raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        write_stream(chunks(), BagTarget(tmp_path / "out.mcap", None, START))
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize("text, ns", [
    ("1767225600.123456789", START), ("2026-01-01T00:00:00.123456Z", START - 789),
    ("2026-01-01T01:00:00+01:00", START - 123456789), ("0", 0),
    ("2026-01-01T00:00:00.123456789Z", START), ("2026-01-01T00:00:00,1234567890+00:00", START)])
def test_stamp(text, ns):
    from scaractl.output.rosbag import parse_stamp

    assert parse_stamp(text) == ns


@pytest.mark.parametrize("text, message", [
    ("2026-01-01T00:00:00", "time zone"), ("tomorrow", "expected seconds"),
    ("-1", "must lie in"), ("2147483648", "must lie in"), ("nan", "expected seconds"),
    ("inf", "expected seconds"), ("1.0000000001", "finer than"),
    ("2026-01-01T00:00:00.1234567891Z", "finer than")])
def test_bad_stamp(text, message):
    from scaractl.errors import ScaraError
    from scaractl.output.rosbag import parse_stamp

    with pytest.raises(ScaraError, match=message):
        parse_stamp(text)


def test_run_writes_a_bag_from_the_command_line(tmp_path):
    """`run -o FILE.mcap --stamp ISO` and `-o - --format mcap`: the same bag; --stamp without
    a bag is refused before any work."""
    from rosbags.rosbag2 import Reader

    program = str(ROOT / "programs" / "sim_movj.scr")
    bag = tmp_path / "movj.mcap"
    done = CliRunner().invoke(app, ["run", program, "-o", str(bag), "--stamp",
                                    "2026-01-01T00:00:00.123456789Z"])
    assert done.exit_code == 0, done.output
    with Reader(bag) as reader:
        assert reader.start_time == START and reader.message_count == 2 * 655 + 1
    piped = CliRunner().invoke(app, ["run", program, "-o", "-", "--format", "mcap", "--stamp",
                                     "1767225600.123456789"])
    assert piped.exit_code == 0
    (tmp_path / "piped.mcap").write_bytes(piped.stdout_bytes)

    def messages(path):
        with Reader(path) as reader:
            return [(c.topic, stamp, bytes(raw)) for c, stamp, raw in reader.messages()]

    assert messages(tmp_path / "piped.mcap") == messages(bag)
    wrong = CliRunner().invoke(app, ["run", program, "-o", str(tmp_path / "x.csv"), "--stamp", "5"])
    assert wrong.exit_code == 1 and "needs -o FILE.mcap" in wrong.output
    assert not (tmp_path / "x.csv").exists()


def test_a_long_bag_is_written_in_bounded_memory(tmp_path, monkeypatch):
    """100 000 rows in chunks of 512 with pieces of 512 rows: the Python heap's peak while
    writing (tracemalloc, numpy's arrays included) stays below the JointTrajectory's own size
    (5.6 MB) and far below the bag's, so neither is ever held whole."""
    import tracemalloc

    import scaractl.output.rosbag as rosbag
    from scaractl.output.export import write_stream

    monkeypatch.setattr(rosbag, "PIECE", 512)
    robot, n, size = default_robot(), 100_000, 512
    home = np.array(robot.home)

    def chunks():
        for a in range(0, n, size):
            t = np.arange(a, min(n, a + size)) * 0.002
            q = home + 0.01 * np.sin(t)[:, None]
            pose = forward(robot, q)
            yield {"t": t, **{j: q[:, i] for i, j in enumerate(("j1", "j2", "j3", "j4"))},
                   **{c: pose[:, i] for i, c in enumerate(("x", "y", "z", "phi"))}}

    rosbag.write_bag(iter(()), tmp_path / "warm.part", tmp_path / "warm.mcap")   # imports
    (tmp_path / "warm.part").unlink()
    tracemalloc.start()
    try:
        write_stream(chunks(), rosbag.BagTarget(tmp_path / "long.mcap", robot, START))
        peak = tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()
    assert 56 * n > 5e6 and (tmp_path / "long.mcap").stat().st_size > 10e6
    assert peak < 4e6, peak
