"""`scaractl view`: the Rerun recording read back."""

import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pyarrow as pa
import pytest
from typer.testing import CliRunner

from scaractl.cli.main import app
from scaractl.kinematics.robot import default_robot
from scaractl.lang import load_program
from scaractl.motion.sampler import sample_all
from scaractl.motion.planned import build

rrchunk = pytest.importorskip("rerun.chunk")

ROOT = Path(__file__).resolve().parents[1]
PROGRAM = ROOT / "programs/pick_and_place.scr"
runner = CliRunner()


def read(path, content, component):
    """entity path -> {component column -> numpy array} of the non-static rows."""
    chunks = rrchunk.RrdReader(str(path)).stream().filter(
        content=content, components=component).to_chunks()
    out = {}
    for chunk in chunks:
        table = pa.Table.from_batches([chunk.to_record_batch()])
        entity = out.setdefault(str(chunk.entity_path), {})
        for name in table.column_names:
            column = table.column(name)
            if name == "time":      # durations in ns
                column = column.cast(pa.int64())
            elif ":" not in name:
                continue
            entity.setdefault(name, []).extend(column.to_pylist())
    return out


def quat_rotate(q, v):
    """Rotate vectors v (N, 3) by unit quaternions q (N, 4) as (x, y, z, w)."""
    u, w = q[:, :3], q[:, 3:]
    return v + 2 * np.cross(u, np.cross(u, v) + w * v)


@pytest.fixture(scope="module")
def recording(tmp_path_factory):
    path = tmp_path_factory.mktemp("view") / "pp.rrd"
    result = runner.invoke(app, ["view", str(PROGRAM), "--compare", "trapezoid,quintic",
                                 "--save", str(path)])
    assert result.exit_code == 0, result.output
    assert "trapezoid" in result.output and "quintic" in result.output
    return path


def streams():
    program = load_program(PROGRAM)
    return {p: sample_all(build(program, profile=p)) for p in ("trapezoid", "quintic")}


def plot(recording, quantity):
    data = read(recording, f"/profiles/{quantity}/**", "Scalars:scalars")
    assert set(data) == {f"/profiles/{quantity}/trapezoid", f"/profiles/{quantity}/quintic"}
    return {entity.rsplit("/", 1)[1]: (np.array([v[0] for v in rows["Scalars:scalars"]]),
                                       np.array(rows["time"]) * 1e-9)
            for entity, rows in data.items()}


def test_plots_have_one_row_per_cycle_for_each_profile(recording):
    cols = streams()
    for quantity, column in (("vel", "v"), ("acc", "a")):
        for profile, (values, t) in plot(recording, quantity).items():
            stream = cols[profile]
            assert len(values) == len(stream["t"])
            assert np.allclose(values, stream[column], atol=1e-9)
            assert np.allclose(t, stream["t"], atol=1e-9)
    joints = read(recording, "/joints/**", "Scalars:scalars")
    assert len(joints) == 8


def test_the_path_position_is_cumulative_over_the_moves(recording):
    """The distance travelled only grows, and within each move it grows as the stream's s
    (the TCP's arc length along the move) does, joint moves included."""
    cols = streams()
    for profile, (position, _) in plot(recording, "pos").items():
        stream = cols[profile]
        assert np.all(np.diff(position) >= 0) and position[0] == 0.0
        seg = stream["segment"]
        same = seg[1:] == seg[:-1]
        # chord (the plot) against arc (s) over steps of up to 3 mm: far below 1e-4 mm
        assert np.abs(np.diff(position)[same] - np.diff(stream["s"])[same]).max() < 1e-4
        moves = np.unique(seg)
        assert len(moves) > 5 and position[-1] > 1.5 * stream["s"].max()


def test_the_jerk_plot_is_sampled_and_shows_the_trapezoids_steps(recording):
    cols = streams()
    jerk = plot(recording, "jerk")
    for profile, (values, _) in jerk.items():
        a = cols[profile]["a"]
        assert np.allclose(values, np.diff(a, prepend=a[0]) / 0.002, rtol=1e-12, atol=1e-6)
    trapezoid, quintic = np.abs(jerk["trapezoid"][0]).max(), np.abs(jerk["quintic"][0]).max()
    assert trapezoid > 5 * quintic > 0             # the spikes are there, not a flat 0
    from scaractl.output.viewer import jerk_axis

    assert jerk_axis({"trapezoid": trapezoid, "quintic": quintic}) == pytest.approx(1.2 * quintic)
    assert jerk_axis({"trapezoid": trapezoid}) is None


def test_each_profile_has_its_own_label_apart_from_the_others(recording):
    labels = {}
    for chunk in rrchunk.RrdReader(str(recording)).stream().filter(
            content="/world/labels/**").to_chunks():
        table = pa.Table.from_batches([chunk.to_record_batch()])
        for name in table.column_names:
            if name.endswith("positions"):
                labels[str(chunk.entity_path)] = np.array(table.column(name).to_pylist()[0][0])
    assert set(labels) == {"/world/labels/trapezoid", "/world/labels/quintic"}
    a, b = labels.values()
    assert np.linalg.norm(a - b) > 10.0            # mm apart, not on one point


def test_the_transform_tree_puts_the_tool_on_the_stream(recording):
    stream = streams()["trapezoid"]
    robot = default_robot()

    def transforms(entity, component):
        data = read(recording, entity, f"Transform3D:{component}")[entity]
        return np.array([v[0] for v in data[f"Transform3D:{component}"]], dtype=float)

    q1 = transforms("/world/arm/j1", "quaternion")
    q2 = transforms("/world/arm/j1/elbow/j2", "quaternion")
    down = transforms("/world/arm/j1/elbow/j2/wrist/j3", "translation")
    n = len(stream["t"])
    assert len(q1) == len(q2) == len(down) == n
    base = robot.z_offset + robot.z_stroke + 50.0
    wrist = quat_rotate(q1, np.tile([robot.l1, 0, 0], (n, 1)) +
                        quat_rotate(q2, np.tile([robot.l2, 0, 0], (n, 1)) + down))
    tool = wrist + [0, 0, base]
    xyz = np.column_stack([stream["x"], stream["y"], stream["z"]])
    assert np.abs(tool - xyz).max() < 1e-3          # the rerun columns are float32


def test_path_trails_and_geometry_are_logged(recording):
    static = rrchunk.RrdReader(str(recording)).stream().filter(is_static=True).to_chunks()
    entities = {str(c.entity_path) for c in static}
    assert {"/world/path", "/world/trail/trapezoid", "/world/trail/quintic", "/world/arm/base",
            "/world/arm/j1/upper", "/world/arm/j1/elbow/j2/fore",
            "/world/arm/j1/elbow/j2/wrist/j3/shaft"} <= entities


def test_rerun_verifies_the_file(recording):
    rerun = Path(sys.executable).with_name("rerun")
    done = subprocess.run([str(rerun), "rrd", "verify", str(recording)], capture_output=True,
                          text=True, timeout=120)
    assert done.returncode == 0, done.stderr


def test_without_a_display_it_saves_and_says_how_to_open(tmp_path, monkeypatch):
    monkeypatch.delenv("DISPLAY", raising=False)
    monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)
    monkeypatch.chdir(tmp_path)
    result = runner.invoke(app, ["view", str(ROOT / "programs/paper_table2.scr"), "--cycle", "20ms"])
    assert result.exit_code == 0, result.output
    assert (tmp_path / "paper_table2.rrd").is_file()
    assert "rerun paper_table2.rrd" in result.output


def test_view_errors_leave_no_file(tmp_path):
    bad = tmp_path / "bad.scr"
    bad.write_text("MOVL (900, 0, 0, 0)\n")
    out = tmp_path / "o.rrd"
    result = runner.invoke(app, ["view", str(bad), "--save", str(out)])
    assert result.exit_code == 2 and "bad.scr:1:" in result.output
    result = runner.invoke(app, ["view", str(PROGRAM), "--save", str(tmp_path / "o.txt")])
    assert result.exit_code == 1 and "ends in .rrd" in result.output
    result = runner.invoke(app, ["view", str(PROGRAM), "--compare", "quintic,bogus",
                                 "--save", str(out)])
    assert result.exit_code == 1 and "'bogus'" in result.output
    assert os.listdir(tmp_path) == ["bad.scr"]


def test_the_blueprint_is_in_the_file_with_one_legend_and_a_clipped_jerk_axis(recording):
    reader = rrchunk.RrdReader(str(recording))
    (store,) = reader.blueprints()
    rows = {}
    for chunk in reader.stream(store=store).to_chunks():
        table = pa.Table.from_batches([chunk.to_record_batch()])
        rows[str(chunk.entity_path)] = {n: table.column(n).to_pylist()[-1]
                                        for n in table.column_names if ":" in n}
    views = {p: r for p, r in rows.items() if "ViewBlueprint:display_name" in r}
    names = sorted(r["ViewBlueprint:display_name"][0] for r in views.values())
    assert len(views) == 9 and "TCP jerk, sampled [mm/s^3]" in names
    assert "TCP distance travelled [mm]" in names and "arm and path" in names
    legends = [p.rsplit("/", 1)[0] for p, r in rows.items() if r.get("PlotLegend:visible") == [True]]
    assert [views[v]["ViewBlueprint:space_origin"] for v in legends] == [["/profiles/pos"]]
    (axis,) = [r for p, r in rows.items() if "ScalarAxis:range" in r]
    quintic = np.abs(plot(recording, "jerk")["quintic"][0]).max()
    assert axis["ScalarAxis:range"][0] == pytest.approx([-1.2 * quintic, 1.2 * quintic])
    assert rows["/time_panel"]["TimePanelBlueprint:state"] == [2]      # folded
