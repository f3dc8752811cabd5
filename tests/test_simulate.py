"""`scaractl simulate`: the MuJoCo model against physics we can compute, the findings'
direction on small cases, the [dynamics] table's checks, the command's output."""

import json
import math
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
from typer.testing import CliRunner

mujoco = pytest.importorskip("mujoco")

from scaractl.cli.main import app  # noqa: E402
from scaractl.physics.dynamics import DynamicsError, dynamics_from_table, load_dynamics  # noqa: E402
from scaractl.kinematics.robot import default_robot  # noqa: E402
from scaractl.lang import compile_program  # noqa: E402
from scaractl.pipeline.run import run_program  # noqa: E402
from scaractl.physics.model import TO_SI, _differences, build_arm, modes, rigid_torque, \
    simulate_trajectory  # noqa: E402
from scaractl.physics.study import simulate_program  # noqa: E402
from scaractl.motion.sampler import sample_all  # noqa: E402
from scaractl.motion.planned import build  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
runner = CliRunner()
ROBOT = default_robot()
DYN = load_dynamics(None, ROBOT)

#: A 100 mm line, fast enough to excite the arm (0.325 s trapezoid, 0.513 s quintic).
LINE = """CYCLE 1 ms
SPEED 500
ACCEL 4000
DECEL 4000
JERK 10000000
START (300, -50, 50, 0)
MOVL (300, 50, 50, 0)
"""
#: A joint move of j1 and j2 only (j3, j4 still).
MOVJ = """CYCLE 1 ms
START J(-30, 60, 50, 0)
MOVJ J(20, 100, 50, 0) VJ=50%
"""


def program(text):
    return compile_program(text, ROBOT)


def run(text, profile, dyn=DYN, step=5e-4, tail=1.0, cycle=None):
    traj = build(program(text), ROBOT, profile, cycle)
    return simulate_trajectory(traj, build_arm(ROBOT, dyn, step), tail=tail)


# -- the model against physics we can compute ----------------------------------------------

def link_side_inertia_j1(dyn, q2_deg):
    """Everything beyond j1's transmission about its axis, other joints locked [kg m^2]."""
    l1, l2 = ROBOT.l1 * 1e-3, ROBOT.l2 * 1e-3
    (m1, m2), (c1, c2) = dyn.link_mass, (dyn.link_com[0] * 1e-3, dyn.link_com[1] * 1e-3)
    md = dyn.quill_mass + dyn.tool_mass + dyn.payload
    cos2 = math.cos(math.radians(q2_deg))
    return (dyn.link_inertia[0] + m1 * c1**2 + dyn.link_inertia[1]
            + m2 * (l1**2 + c2**2 + 2 * l1 * c2 * cos2) + md * (l1**2 + l2**2 + 2 * l1 * l2 * cos2)
            + dyn.quill_inertia + dyn.tool_inertia + dyn.payload_inertia)


def test_a_single_flexible_joint_vibrates_at_its_analytic_frequency_and_damping():
    dyn = replace(DYN, damping_ratio=(0.05, 0.03, 0.03, 0.03))
    arm = build_arm(ROBOT, dyn, 1e-4)
    model = arm.model
    # j1's rotor held, every other joint locked: a huge armature; the drives off
    for dof in (arm.motor_dof[0], *arm.motor_dof[1:], *arm.spring_dof[1:]):
        model.dof_armature[dof] = 1e9
    model.opt.disableflags |= mujoco.mjtDisableBit.mjDSBL_ACTUATION
    data = mujoco.MjData(model)
    data.qpos[:] = arm.qpos(ROBOT.home)
    data.qpos[arm.spring_qpos[0]] = 1e-3
    deflection = np.empty(10_000)
    for k in range(len(deflection)):
        mujoco.mj_step(model, data)
        deflection[k] = data.qpos[arm.spring_qpos[0]]
    t = np.arange(1, len(deflection) + 1) * 1e-4
    # analytic: k from the configured 15 Hz on the inertia computed by hand
    inertia = link_side_inertia_j1(dyn, ROBOT.home[1])
    assert arm.load_inertia[0] == pytest.approx(inertia, rel=1e-9)
    k, zeta = arm.stiffness[0], 0.05
    assert math.sqrt(k / inertia) / (2 * math.pi) == pytest.approx(15.0, rel=1e-9)
    f_damped = math.sqrt(k / inertia) * math.sqrt(1 - zeta**2) / (2 * math.pi)
    # measured: zero crossings (linear interpolation) and the logarithmic decrement of peaks
    s = np.sign(deflection)
    i = np.flatnonzero(s[1:] != s[:-1])
    crossings = t[i] - deflection[i] * (t[i + 1] - t[i]) / (deflection[i + 1] - deflection[i])
    period = 2 * np.mean(np.diff(crossings))
    assert 1 / period == pytest.approx(f_damped, rel=0.02)
    peaks = [np.abs(deflection[a:b]).max() for a, b in zip(i[:-1], i[1:])]
    delta = np.log(peaks[0] / peaks[10]) / 10 * 2          # per period: two half-waves a peak
    measured_zeta = delta / math.sqrt(4 * math.pi**2 + delta**2)
    assert measured_zeta == pytest.approx(zeta, rel=0.02)


def two_link_torques(dyn, q, qd, qdd):
    """The analytic planar two-link arm with a distal body on the forearm's end and reflected
    rotor inertia on the diagonal; j3 holds the weight, j4 turns the tool (q4 still). SI."""
    l1, l2 = ROBOT.l1 * 1e-3, ROBOT.l2 * 1e-3
    (m1, m2), (c1, c2) = dyn.link_mass, (dyn.link_com[0] * 1e-3, dyn.link_com[1] * 1e-3)
    i1, i2 = dyn.link_inertia
    md = dyn.quill_mass + dyn.tool_mass + dyn.payload
    tool = dyn.tool_inertia + dyn.payload_inertia
    idist = dyn.quill_inertia + tool
    r = dyn.rotor_inertia
    c, s = np.cos(q[:, 1]), np.sin(q[:, 1])
    m11 = r[0] + i1 + m1 * c1**2 + i2 + m2 * (l1**2 + c2**2 + 2 * l1 * c2 * c) \
        + md * (l1**2 + l2**2 + 2 * l1 * l2 * c) + idist
    m12 = i2 + m2 * (c2**2 + l1 * c2 * c) + md * (l2**2 + l1 * l2 * c) + idist
    m22 = r[1] + i2 + m2 * c2**2 + md * l2**2 + idist
    h = -l1 * s * (m2 * c2 + md * l2)
    tau1 = m11 * qdd[:, 0] + m12 * qdd[:, 1] + h * (2 * qd[:, 0] * qd[:, 1] + qd[:, 1] ** 2)
    tau2 = m12 * qdd[:, 0] + m22 * qdd[:, 1] - h * qd[:, 0] ** 2
    tau3 = np.full(len(q), md * 9.81)
    tau4 = tool * (qdd[:, 0] + qdd[:, 1])
    return np.column_stack([tau1, tau2, tau3, tau4])


def test_inverse_dynamics_of_a_stream_equals_the_analytic_two_link_model():
    cols = sample_all(build(program(MOVJ), ROBOT, "quintic"))
    q = np.column_stack([cols[j] for j in ("j1", "j2", "j3", "j4")]) * TO_SI
    qd, qdd = _differences(q, 0.001)
    mujoco_tau = rigid_torque(build_arm(ROBOT, DYN), q, qd, qdd)
    analytic = two_link_torques(DYN, q, qd, qdd)
    for j in range(3):
        scale = np.abs(analytic[:, j]).max()
        assert scale > 0.1                                  # the move does load it
        assert np.abs(mujoco_tau[:, j] - analytic[:, j]).max() <= 1e-3 * scale
    assert np.abs(mujoco_tau[:, 3] - analytic[:, 3]).max() <= 1e-3 * np.abs(analytic[:, 3]).max()


def test_a_servo_at_rest_holds_its_pose_with_and_without_torque_feedforward():
    text = "CYCLE 1 ms\nSTART (300, 0, 80, 10)\nWAIT 0.5 s\nMOVJ J(0, 90, 80, 0)\nWAIT 1 s\n"
    for dyn in (DYN, replace(DYN, torque_feedforward=False)):
        series = run(text, "quintic", dyn, tail=0.2).series
        still = series.t < 0.499                   # the move starts at 0.5 s
        assert np.abs(series.error[still]).max() < 1e-9          # mm: gravity compensated
        assert np.abs(series.joints[still] - series.command[still]).max() < 1e-9


def test_a_very_stiff_arm_tracks_the_command_closely():
    stiff = replace(DYN, resonance_hz=(300.0,) * 4, servo_bandwidth_hz=(60.0,) * 4)
    soft = run(LINE, "quintic").metrics
    rigid = run(LINE, "quintic", stiff, step=2e-5, tail=0.1).metrics
    assert rigid["tracking_error_max_mm"] < 0.002
    assert rigid["tracking_error_max_mm"] < 0.01 * soft["tracking_error_max_mm"]
    assert rigid["residual_vibration_um"] < 0.5
    # the simulated torque is the rigid inverse dynamics where the arm does not deflect
    for peak, rigid_peak in zip(rigid["torque_peak"], rigid["torque_rigid_peak"]):
        assert peak == pytest.approx(rigid_peak, rel=0.03)


def test_a_soft_arm_rings_at_the_mode_the_linearization_predicts():
    soft = DYN.with_resonance(8.0)
    result = run(LINE, "trapezoid", soft, tail=2.0)
    expected = modes(build_arm(ROBOT, soft), result.series.joints[-1])
    assert expected[0].frequency_hz < 8.0                   # the servo's rotor gives way
    s = result.series
    after = s.t > s.t[-1] - 1.9
    deviation = (s.tcp - s.tcp_command)[after]
    axis = np.linalg.svd(deviation - deviation.mean(axis=0), full_matrices=False)[2][0]
    x = deviation @ axis
    x = x - x.mean()
    spectrum = np.abs(np.fft.rfft(x * np.hanning(len(x)), n=16 * len(x)))
    freq = np.fft.rfftfreq(16 * len(x), 5e-4)
    peak = freq[np.argmax(spectrum)]
    assert min(abs(peak / m.frequency_hz - 1) for m in expected[:2]) < 0.05


# -- the findings' direction on small cases ------------------------------------------------

def test_at_the_same_limits_the_trapezoid_leaves_more_vibration_than_the_quintic_at_15_hz():
    report = simulate_program(program(LINE), ROBOT, DYN, ["trapezoid", "quintic"],
                              resonances=[15.0], tail=1.0)
    trap, quin = report.runs
    assert trap["residual_vibration_um"] > 3 * quin["residual_vibration_um"]
    assert trap["duration_s"] < quin["duration_s"]
    assert quin["torque_rigid_peak"][0] < trap["torque_rigid_peak"][0]


def test_the_trapezoid_settles_first_on_a_stiff_arm_the_quintic_on_a_soft_one():
    report = simulate_program(program(LINE), ROBOT, DYN, ["trapezoid", "quintic"],
                              resonances=[8.0, 30.0], tail=2.0)
    (trap8, quin8), (trap30, quin30) = report.runs[:2], report.runs[2:]
    assert quin8["settled_s"] < trap8["settled_s"]
    assert trap30["settled_s"] < quin30["settled_s"]
    assert [v["settles_first"] for v in report.verdict()] == ["quintic", "trapezoid"]


BAND = (10.0, 15.0, 20.0, 25.0, 30.0, 35.0, 40.0)


def test_at_equal_time_an_scurve_with_the_quintics_jerk_is_no_worse_than_the_quintic():
    report = simulate_program(program(LINE), ROBOT, DYN, ["quintic", "scurve"], equal_time=True,
                              match_jerk=True, resonances=BAND, tail=1.0)
    quintic_jerk = run_program(program(LINE), ROBOT, "quintic").summary()["path_jerk_peak_analytic"]
    for quin, scurve in zip(report.runs[::2], report.runs[1::2]):
        assert scurve["duration_s"] == pytest.approx(quin["duration_s"], rel=2e-4)
        assert scurve["accel_scale"] < 1.0
        assert scurve["jerk_limit"] == pytest.approx(quintic_jerk, rel=1e-12)
    # over the band (median 1.12 measured); at its soft end (10, 15 Hz) it vibrates more
    # (docs/physics.md)
    ratio = report.sweep["profiles"]["scurve"]["residual_vibration_um_ratio"]
    assert ratio["median"] <= 1.15


def test_at_the_same_limits_an_scurve_with_the_quintics_jerk_is_faster_and_vibrates_alike():
    report = simulate_program(program(LINE), ROBOT, DYN, ["quintic", "scurve"], match_jerk=True,
                              resonances=BAND, tail=1.0)
    scurve = report.sweep["profiles"]["scurve"]
    # measured: 0.958 of the quintic's time (the quintic's zones take the path's whole
    # tangential acceleration, docs/motion.md), vibration median 1.08
    assert scurve["duration_s_ratio"]["max"] < 0.97
    assert 0.9 <= scurve["residual_vibration_um_ratio"]["median"] <= 1.12


def test_the_trapezoids_torque_rate_is_a_step_that_scales_with_the_cycle():
    # at 200 mm/s: at LINE's 500 the trapezoid (whose joints' jerk is free with its own)
    # cruises where the path's curvature alone (y_sss v^3) makes a torque rate above the
    # step's at 2 ms
    slow = LINE.replace("SPEED 500", "SPEED 200")
    rates = {(p, c): run(slow, p, cycle=c, tail=0.1).metrics["torque_rate_peak"][0]
             for p in ("trapezoid", "quintic") for c in (0.001, 0.002)}
    # the step over one cycle (the central differences spread it over two rows in part)
    # (to 1e-5: the smooth part of the torque rate, under the step, differs a hair)
    assert 1.6 < rates[("trapezoid", 0.001)] / rates[("trapezoid", 0.002)] <= 2.0 * (1 + 1e-5)
    assert rates[("quintic", 0.001)] == pytest.approx(rates[("quintic", 0.002)], rel=0.05)


def test_the_trapezoids_vibration_does_not_change_with_the_cycle_its_sampled_jerk_does():
    vib = {c: run(LINE, "trapezoid", cycle=c, tail=0.5).metrics["residual_vibration_um"]
           for c in (0.001, 0.002)}
    assert vib[0.001] == pytest.approx(vib[0.002], rel=0.02)
    jerk = {c: run_program(program(LINE), ROBOT, "trapezoid", c).summary()["path_jerk_peak"]
            for c in (0.001, 0.002)}
    assert jerk[0.001] == pytest.approx(2 * jerk[0.002], rel=1e-6)


def test_the_cost_figures_for_bench():
    from scaractl.physics.model import simulation_cost

    cost = simulation_cost(5e-4, repeat=1)
    assert cost["simulated_s"] > 6.0 and cost["step_s"] == 5e-4
    # the costs are the machine's (bench prints them); here only that they were measured
    assert cost["rollout_ms_per_simulated_s"] > 0 and cost["simulate_ms_per_simulated_s"] > 0
    assert cost["simulated_s_per_wall_s"] == pytest.approx(1e3 / cost["simulate_ms_per_simulated_s"])


def test_a_stop_is_found_after_each_move_with_its_line_and_settling():
    text = LINE + "WAIT 0.3 s\nMOVL (300, -50, 50, 0)\n"
    m = run(text, "quintic", tail=0.5).metrics
    assert [s["line"] for s in m["stops"]] == [7, 9]
    first = m["stops"][0]
    assert first["rest_s"] == pytest.approx(0.3, abs=2e-3)
    assert first["settling_s"][0] is not None and first["settling_s"][0] <= first["settling_s"][1]
    assert m["settled_s"] == pytest.approx(m["stops"][-1]["t_s"] + m["stops"][-1]["settling_s"][0])


# -- the [dynamics] table ------------------------------------------------------------------

TABLE = {"link_mass": [3.0, 2.0], "link_com": [110.0, 70.0], "link_inertia": [0.02, 0.008],
         "quill_mass": 0.5, "quill_inertia": 2e-4, "tool_mass": 0.3, "tool_inertia": 3e-4,
         "rotor_inertia": [0.15, 0.04, 2.0, 0.002], "resonance_hz": [15.0, 20.0, 40.0, 40.0],
         "damping_ratio": [0.03] * 4, "servo_bandwidth_hz": [10.0, 12.0, 20.0, 20.0]}


@pytest.mark.parametrize("change, words", [
    ({"link_mass": [-1.0, 2.0]}, "link_mass (upper arm) = -1.0"),
    ({"quill_mass": 0.0}, "quill_mass = 0.0"),
    ({"stiffness": [0.0, 1.0, 1.0, 1.0], "resonance_hz": None}, "stiffness (j1) = 0.0"),
    ({"damping_ratio": [0.03, float("nan"), 0.03, 0.03]}, "damping_ratio (j2) = nan"),
    ({"resonance_hz": [15.0, 20.0, float("inf"), 40.0]}, "resonance_hz (j3) = inf"),
    ({"servo_bandwidth_hz": [10.0, 12.0]}, "servo_bandwidth_hz must be 4 numbers"),
    ({"tool_mass": "heavy"}, "tool_mass = 'heavy'"),
    ({"link_com": [300.0, 70.0]}, "link_com (upper arm) = 300.0"),
    ({"stiffness": [1.0] * 4}, "exactly one of stiffness"),
    ({"rotor_inertia": None}, "missing [dynamics] rotor_inertia"),
    ({"payload": True}, "payload = True"),
    ({"velocity_feedforward": 1}, "velocity_feedforward = 1 must be true or false"),
    ({"mass": 3.0}, "mass is not a key"),
])
def test_a_bad_dynamics_table_is_refused_naming_the_key(change, words):
    table = {k: v for k, v in (TABLE | change).items() if v is not None}
    with pytest.raises(DynamicsError) as error:
        dynamics_from_table(table, ROBOT, "arm.toml")
    assert words in str(error.value) and str(error.value).startswith("arm.toml: ")


def test_the_default_table_loads_and_a_robot_file_without_one_is_told_what_is_missing(tmp_path):
    assert dynamics_from_table(TABLE, ROBOT) == replace(DYN, payload=0.0)
    text = (ROOT / "scaractl/robots/paper_scara.toml").read_text()
    bare = tmp_path / "bare.toml"
    bare.write_text(text[:text.index("[dynamics]")])
    result = runner.invoke(app, ["simulate", str(ROOT / "programs/paper_fig7.scr"),
                                 "--robot", str(bare)])
    assert result.exit_code == 1
    assert "no [dynamics] table" in result.output and "Traceback" not in result.output
    broken = tmp_path / "broken.toml"
    broken.write_text(text.replace("quill_mass = 0.5", "quill_mass = -0.5"))
    result = runner.invoke(app, ["simulate", str(ROOT / "programs/paper_fig7.scr"),
                                 "--robot", str(broken)])
    assert result.exit_code == 1
    assert f"{broken}: [dynamics] quill_mass = -0.5 must be a number in [1e-06, 1000]" in result.output


def test_a_stiffness_gives_the_model_its_resonance_gives():
    arm = build_arm(ROBOT, DYN)
    direct = build_arm(ROBOT, replace(DYN, resonance_hz=None,
                                      stiffness=tuple(float(k) for k in arm.stiffness)))
    assert np.array_equal(direct.model.jnt_stiffness, arm.model.jnt_stiffness)
    assert [m.frequency_hz for m in modes(direct, ROBOT.home)] == pytest.approx(
        [m.frequency_hz for m in modes(arm, ROBOT.home)], rel=1e-12)


# -- the command ---------------------------------------------------------------------------

@pytest.fixture
def line_file(tmp_path):
    path = tmp_path / "line.scr"
    path.write_text(LINE)
    return path


def test_cli_simulate_json_has_the_contracts_keys(line_file, tmp_path):
    out = tmp_path / "sim.csv"
    result = runner.invoke(app, ["simulate", str(line_file), "--compare", "trapezoid,quintic",
                                 "--f-res", "15", "--tail", "0.5s", "--json", "-o", str(out)])
    assert result.exit_code == 0, result.output
    report = json.loads(result.output)
    assert report["program"] == str(line_file)
    assert [r["profile"] for r in report["runs"]] == ["trapezoid", "quintic"]
    for r in report["runs"]:
        for key in ("profile", "duration_s", "settled_s", "residual_vibration_um",
                    "tracking_error_max_mm", "wall_s"):
            assert isinstance(r[key], (str, float)), key
        assert len(r["torque_peak"]) == 4 and r["f_res_hz"] == 15.0
        assert r["settled_s"] >= r["duration_s"] and r["wall_s"] > 0
    assert report["verdict"][0]["least_vibration"] == "quintic"
    header = out.read_text().splitlines()[0].split(",")
    assert header[:3] == ["run", "t", "j1_cmd"] and "error_um" in header and "torque_j4" in header
    rows = out.read_text().splitlines()[1:]
    assert {line.split(",")[0] for line in rows} == {"0", "1"}


@pytest.mark.parametrize("suffix", [".npz", ".parquet"])
def test_cli_simulate_writes_npz_and_parquet(line_file, tmp_path, suffix):
    import pyarrow.parquet as pq

    out = tmp_path / f"sim{suffix}"
    result = runner.invoke(app, ["simulate", str(line_file), "--tail", "0.2s", "-o", str(out)])
    assert result.exit_code == 0, result.output
    if suffix == ".npz":
        cols = dict(np.load(out))
        assert "error_um=um" in cols.pop("units").tolist()
    else:
        table = pq.read_table(out)
        assert table.schema.field("torque_j3").metadata[b"unit"] == b"N"
        cols = {c: table[c].to_numpy() for c in table.column_names}
    assert cols["t"][0] == 0 and np.all(np.diff(cols["t"]) > 0)
    assert np.allclose(cols["error_um"], 1e3 * np.hypot(
        np.hypot(cols["x_sim"] - cols["x_cmd"], cols["y_sim"] - cols["y_cmd"]),
        cols["z_sim"] - cols["z_cmd"]))


def test_cli_simulate_saves_a_recording_of_the_error_and_torques(line_file, tmp_path):
    rrchunk = pytest.importorskip("rerun.chunk")
    path = tmp_path / "sim.rrd"
    result = runner.invoke(app, ["simulate", str(line_file), "--compare", "trapezoid,quintic",
                                 "--tail", "0.2s", "--save", str(path)])
    assert result.exit_code == 0, result.output
    assert f"wrote {path}" in result.output
    expected = {p: run(LINE, p, tail=0.2).series for p in ("trapezoid", "quintic")}
    chunks = rrchunk.RrdReader(str(path)).stream().filter(
        content="/error/**", components="Scalars:scalars").to_chunks()
    logged = {}
    for chunk in chunks:
        table = chunk.to_record_batch()
        values = [v[0] for v in table.column("Scalars:scalars").to_pylist()]
        logged.setdefault(str(chunk.entity_path), []).extend(values)
    assert set(logged) == {"/error/trapezoid", "/error/quintic"}
    for p, series in expected.items():
        assert np.allclose(logged[f"/error/{p}"], series.error * 1e3, rtol=1e-5, atol=1e-3)
    static = rrchunk.RrdReader(str(path)).stream().filter(is_static=True).to_chunks()
    assert {"/world/command/quintic", "/world/simulated/quintic", "/torque/j1/trapezoid"} <= {
        str(c.entity_path) for c in static}
    result = runner.invoke(app, ["simulate", str(line_file), "--save", str(tmp_path / "x.csv")])
    assert result.exit_code == 1 and "ends in .rrd" in result.output


def test_cli_simulate_prints_the_tables_and_a_sweep(line_file):
    result = runner.invoke(app, ["simulate", str(line_file), "--compare", "trapezoid,quintic",
                                 "--sweep-f", "10:30:3", "--tail", "0.5s"],
                           env={"COLUMNS": "200"})
    assert result.exit_code == 0, result.output
    for words in ("residual", "motor torque", "step (", "over f_res 10 to 30 Hz",
                  "f_res 20 Hz: settles within +-50 um first"):
        assert words in result.output, words


@pytest.mark.parametrize("args, words", [
    (["--profile", "quintic", "--compare", "trapezoid,quintic"], "not both"),
    (["--f-res", "15", "--sweep-f", "8:40"], "not both"),
    (["--sweep-f", "40:8"], "--sweep-f '40:8'"),
    (["--tol", "fifty"], "--tol 'fifty'"),
    (["--step", "1h"], "--step '1h'"),
    (["--step", "50ms"], "must be within"),
    (["--f-res", "0"], "--f-res = 0.0 must be a number in [0.5, 2000]"),
    (["--payload", "-1"], "--payload = -1.0"),
    (["--compare", "trapezoid,bogus"], "--compare 'bogus'"),
    (["--compare", "trapezoid,trapezoid+zz"], "'trapezoid+zz' is not a shaped profile"),
    (["--compare", "trapezoid,trapezoid+zv@9"], "must be a number in [0.25, 4]"),
    (["--compare", "trapezoid,trapezoid+zv", "--detune", "1.1:1.3"], "--detune '1.1:1.3'"),
    (["--compare", "trapezoid,trapezoid+zv", "--equal-time"], "does not apply to shaped"),
    (["--step", "5ms", "--f-res", "400"], "--f-res (j1) = 400 Hz gives joint j1 a first resonance"),
])
def test_cli_simulate_refuses_bad_options_in_one_line(line_file, args, words):
    result = runner.invoke(app, ["simulate", str(line_file), *args])
    assert result.exit_code == 1, result.output
    assert words in result.output and "Traceback" not in result.output


def test_cli_simulate_refuses_a_motion_too_long_and_a_jerk_it_cannot_match(tmp_path):
    long = tmp_path / "long.scr"
    long.write_text("SPEED 1\nSTART (300, -100, 50, 0)\nMOVL (300, 100, 50, 0)\n"
                    "MOVL (300, -100, 50, 0)\nMOVL (300, 100, 50, 0)\n")
    result = runner.invoke(app, ["simulate", str(long)])
    assert result.exit_code == 1
    assert "more than the 1000000 allowed" in result.output and "Traceback" not in result.output
    joint = tmp_path / "joint.scr"
    joint.write_text(MOVJ)
    result = runner.invoke(app, ["simulate", str(joint), "--compare", "quintic,scurve",
                                 "--match-jerk"])
    assert result.exit_code == 1 and "--match-jerk needs Cartesian moves" in result.output
    result = runner.invoke(app, ["simulate", str(joint), "--compare", "trapezoid,quintic",
                                 "--match-jerk", "--tail", "0.2s", "--json"])
    assert result.exit_code == 0, result.output        # no S-curve: nothing to match


# -- input shaping (scaractl/motion/shaping.py), judged on the arm ----------------------------

def test_a_shaper_tuned_to_the_soft_arms_mode_settles_the_line_first():
    """8 Hz (the servoed arm's lowest ringing mode about 6 Hz): the trapezoid shaped by an
    mzv tuned to the simulated arm's mode settles before the trapezoid and the quintic,
    leaves less than 1/20 of the trapezoid's vibration, and still less than 1/5 tuned 15 %
    off; its extra time is the shaper's."""
    report = simulate_program(program(LINE), ROBOT, DYN, ("trapezoid", "quintic", "trapezoid+mzv"),
                              resonances=(8.0,), tail=1.5, detune=(0.85, 1.15))
    runs = {r["profile"]: r for r in report.runs}
    plain, shaped = runs["trapezoid"], runs["trapezoid+mzv"]
    assert shaped["settled_s"] < min(plain["settled_s"], runs["quintic"]["settled_s"])
    assert shaped["residual_vibration_um"] < plain["residual_vibration_um"] / 20
    for off in ("trapezoid+mzv@0.85", "trapezoid+mzv@1.15"):
        assert runs[off]["residual_vibration_um"] < plain["residual_vibration_um"] / 5
    assert shaped["duration_s"] == pytest.approx(plain["duration_s"] + shaped["shaping"]["extra_s"],
                                                 abs=1e-3)
    assert shaped["shaping"]["shapers"][0].startswith("mzv 6.0")     # the mode at the end pose
    assert report.as_json()["detune"]["trapezoid+mzv"]["8"]["tolerated"] == [0.85, 1.15]


def test_a_program_shaper_without_frequency_takes_the_files_mode():
    from scaractl.physics.shaping import with_modes

    traj = build(program("SHAPER zvd\n" + MOVJ), with_modes(ROBOT))
    arm = build_arm(ROBOT, DYN)
    ringing = [m for m in modes(arm, (20.0, 100.0, 50.0, 0.0)) if m.damping_ratio < 0.5][0]
    kernel = traj.shaping.shaped[0].kernel
    assert kernel.duration == pytest.approx(
        1 / (ringing.frequency_hz * math.sqrt(1 - ringing.damping_ratio ** 2)), rel=1e-9)


def test_cli_run_tunes_a_shaper_without_frequency_to_the_files_mode(tmp_path):
    path = tmp_path / "movj.scr"
    path.write_text("SHAPER mzv\n" + MOVJ)
    result = runner.invoke(app, ["run", str(path), "--json"])
    assert result.exit_code == 0, result.output
    summary = json.loads(result.stdout)
    assert summary["shaped_stretches"] == 1 and summary["shaping_extra_s"] > 0
    assert any(n["code"] == "shaped" and "mzv" in n["message"] for n in summary["notes"])
