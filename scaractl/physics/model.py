"""The arm's physics in MuJoCo: the joint stream fed to position servos on flexible joints.

The model (:func:`build_arm`, MJCF made in code from the robot and its
:class:`~scaractl.physics.dynamics.Dynamics`): the upper arm and forearm turn about vertical axes
(j1, j2), the quill slides vertically at the forearm's end (j3) and the tool turns in it (j4). Each
joint is two MuJoCo joints on the same axis, in series: a motor-side joint whose coordinate is
the motor angle reflected through the gear (its armature is the reflected rotor inertia) and a
spring-damper joint, the transmission's deflection, so the link's angle is their sum. A drive
per joint is a MuJoCo ``general`` actuator on the motor-side joint: a PD position loop on the
motor encoder, with the setpoint's speed (velocity feedforward) and the rigid inverse dynamics
of the setpoints (torque feedforward; gravity always) folded into its control input.

:func:`simulate` samples a planned trajectory into the stream that ``run`` writes, refines it
to the simulation step by cubic Hermites through the setpoints (a drive's fine interpolation),
and rolls the model out in MuJoCo's C ``rollout`` (one call per run, no Python per step). From
the result it measures
what the arm does: tracking error, residual vibration and settling after every stop, torques.
Lengths are mm and angles deg at the interface (the stream's units); SI inside the model.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field

import numpy as np
from scipy.interpolate import CubicHermiteSpline

from scaractl.physics.dynamics import Dynamics, DynamicsError
from scaractl.errors import ScaraError
from scaractl.kinematics.robot import JOINT_UNITS, JOINTS, Robot
from scaractl.kinematics.scara import forward
from scaractl.motion.sampler import sample_all
from scaractl.motion.pieces import Trajectory
from scaractl.motion.planned import build

#: Joint units -> SI: deg -> rad for j1 j2 j4, mm -> m for j3.
TO_SI = np.array([math.pi / 180.0, math.pi / 180.0, 1e-3, math.pi / 180.0])
GRAVITY = 9.81                   # [m/s^2], along -z
#: Default simulation step [s] and the time simulated after the end of motion [s].
STEP = 5e-4
TAIL = 3.0
#: The fastest oscillatory mode's angular frequency times the step must stay below this
#: (semi-implicit Euler is stable to 2; docs/physics.md shows what finer steps change).
MAX_OMEGA_STEP = 0.3
#: The most simulation steps of one run (memory: about 400 bytes a step): 500 s at 0.5 ms.
MAX_STEPS = 1_000_000
#: Rows where no joint command moves by more than this are at rest [deg | mm].
REST = 1e-9
#: Default settling tolerances [um].
TOLERANCES_UM = (50.0, 10.0)


class SimulationError(ScaraError):
    """The simulation cannot be run as asked (a step too coarse, a motion too long)."""


def require_mujoco():
    """The ``mujoco`` module, or a clear error saying how to install it."""
    try:
        import mujoco
        from mujoco import rollout  # noqa: F401
    except ImportError:
        raise SimulationError("simulate needs MuJoCo: pip install 'scaractl[sim]' "
                              "(or pip install mujoco)") from None
    return mujoco


# -- the model -----------------------------------------------------------------------------

@dataclass
class Arm:
    """A MuJoCo model of the arm with its servo gains, every array per joint j1..j4 (SI:
    rad or m, N m or N)."""

    model: object                 # mujoco.MjModel
    robot: Robot
    dynamics: Dynamics
    motor_qpos: np.ndarray        # (4,) qpos index of each motor-side joint
    spring_qpos: np.ndarray       # (4,) ... of each transmission joint
    motor_dof: np.ndarray         # (4,) dof index of each motor-side joint
    spring_dof: np.ndarray
    load_inertia: np.ndarray      # link side at the home pose, rotor held [kg m^2 | kg]
    stiffness: np.ndarray         # [N m/rad | N/m]
    damping: np.ndarray           # [N m s/rad | N s/m]
    kp: np.ndarray                # servo [N m/rad | N/m]
    kd: np.ndarray                # [N m s/rad | N s/m]
    step: float                   # [s]

    def qpos(self, joints) -> np.ndarray:
        """The model's qpos for link joints (deg, mm), motors with them, transmissions at rest."""
        q = np.zeros(self.model.nq)
        q[self.motor_qpos] = np.asarray(joints, dtype=float) * TO_SI
        return q


def _mjcf(robot: Robot, dyn: Dynamics, step: float) -> str:
    """The model as MJCF text. The quill body's z is the flange's at j3 = 0."""
    l1, l2, z0 = robot.l1 * 1e-3, robot.l2 * 1e-3, robot.z_offset * 1e-3
    (m1, m2), (c1, c2) = dyn.link_mass, (dyn.link_com[0] * 1e-3, dyn.link_com[1] * 1e-3)
    (i1, i2) = dyn.link_inertia
    tool_mass, tool_inertia = dyn.tool_mass + dyn.payload, dyn.tool_inertia + dyn.payload_inertia

    def inertial(mass, x, izz):
        # only rotation about z is free: the other two moments only need to be valid
        return (f'<inertial pos="{x:.17g} 0 0" mass="{mass:.17g}" '
                f'diaginertia="{izz:.17g} {izz:.17g} {izz:.17g}"/>')

    def joints(name, kind, armature):
        return (f'<joint name="{name}_motor" type="{kind}" axis="0 0 1" armature="{armature:.17g}"/>'
                f'<joint name="{name}_spring" type="{kind}" axis="0 0 1"/>')

    r = dyn.rotor_inertia
    actuators = "".join(f'<general name="{j}_drive" joint="{j}_motor" gaintype="fixed" '
                        'biastype="affine" gainprm="1" biasprm="0 -1 -1"/>' for j in JOINTS)
    return f"""
<mujoco model="scara">
  <option timestep="{step:.17g}" integrator="implicitfast" gravity="0 0 {-GRAVITY}">
    <flag contact="disable"/>
  </option>
  <worldbody>
    <body name="upper_arm">{joints("j1", "hinge", r[0])}{inertial(m1, c1, i1)}
      <body name="forearm" pos="{l1:.17g} 0 0">{joints("j2", "hinge", r[1])}{inertial(m2, c2, i2)}
        <body name="quill" pos="{l2:.17g} 0 {z0:.17g}">{joints("j3", "slide", r[2])}
          {inertial(dyn.quill_mass, 0.0, dyn.quill_inertia)}
          <body name="tool">{joints("j4", "hinge", r[3])}{inertial(tool_mass, 0.0, tool_inertia)}
            <site name="tcp"/>
          </body>
        </body>
      </body>
    </body>
  </worldbody>
  <actuator>{actuators}</actuator>
</mujoco>"""


def build_arm(robot: Robot, dyn: Dynamics, step: float = STEP) -> Arm:
    """The MuJoCo model of ``robot`` with ``dyn``; transmission stiffness from the resonance
    where one is given (at the home pose), damping and servo gains set.

    Load inertia J_L: the link side's diagonal of the mass matrix at the home pose (the other
    joints locked); k = J_L (2 pi f)^2, c = 2 zeta sqrt(k J_L). The servo is tuned on the
    motor and the load together, J = J_rotor + J_L: Kp = J w^2, Kd = 2 zeta_s J w with
    w = 2 pi bandwidth. j3's spring is preloaded by the weight it carries (its zero is
    calibrated under load), so an arm at rest has no deflection.
    """
    mujoco = require_mujoco()
    try:
        model = mujoco.MjModel.from_xml_string(_mjcf(robot, dyn, step))
    except ValueError as error:          # MuJoCo's compiler: a value it cannot take
        raise SimulationError(f"MuJoCo refused the arm's model: {error}") from None
    ids = {name: mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, name)
           for j in JOINTS for name in (f"{j}_motor", f"{j}_spring")}
    motor_q = np.array([model.jnt_qposadr[ids[f"{j}_motor"]] for j in JOINTS])
    spring_q = np.array([model.jnt_qposadr[ids[f"{j}_spring"]] for j in JOINTS])
    motor_d = np.array([model.jnt_dofadr[ids[f"{j}_motor"]] for j in JOINTS])
    spring_d = np.array([model.jnt_dofadr[ids[f"{j}_spring"]] for j in JOINTS])
    data = mujoco.MjData(model)
    data.qpos[:] = 0.0
    data.qpos[motor_q] = np.asarray(robot.home) * TO_SI
    mujoco.mj_forward(model, data)
    load = mass_matrix(model, data)[spring_d, spring_d]
    if dyn.stiffness is not None:
        k = np.asarray(dyn.stiffness, dtype=float)
    else:
        k = load * (2.0 * math.pi * np.asarray(dyn.resonance_hz)) ** 2
    _check_resonances(dyn, load, k, step)
    c = 2.0 * np.asarray(dyn.damping_ratio) * np.sqrt(k * load)
    total = load + np.asarray(dyn.rotor_inertia)
    w = 2.0 * math.pi * np.asarray(dyn.servo_bandwidth_hz)
    kp, kd = total * w * w, 2.0 * np.asarray(dyn.servo_damping) * total * w
    for j in range(4):
        model.jnt_stiffness[ids[f"{JOINTS[j]}_spring"]] = k[j]
        model.dof_damping[spring_d[j]] = c[j]
    model.actuator_biasprm[:, 1] = -kp
    model.actuator_biasprm[:, 2] = -kd
    model.actuator_gainprm[:, 0] = kp
    z_mass = dyn.quill_mass + dyn.tool_mass + dyn.payload
    model.qpos_spring[spring_q[2]] = z_mass * GRAVITY / k[2]
    return Arm(model, robot, dyn, motor_q, spring_q, motor_d, spring_d, load, k, c, kp, kd, step)


#: The lowest first resonance a joint may have [Hz] (softer describes no arm: its deflection
#: under its own weight, k in the denominator, would be meaningless).
MIN_RESONANCE_HZ = 0.1


def _check_resonances(dyn: Dynamics, load: np.ndarray, k: np.ndarray, step: float) -> None:
    """Each joint's first resonance on its load, sqrt(k / J_L) / 2 pi, between
    :data:`MIN_RESONANCE_HZ` and the step's Nyquist limit 1 / (2 step): else a
    :class:`DynamicsError` naming the key (``stiffness`` or ``resonance_hz``) and the joint."""
    key = "stiffness" if dyn.stiffness is not None else "resonance_hz"
    origin = "[dynamics] stiffness" if key == "stiffness" else dyn.resonance_origin
    nyquist = 0.5 / step
    for j, name in enumerate(JOINTS):
        f = math.sqrt(float(k[j]) / float(load[j])) / (2.0 * math.pi)
        given = (dyn.stiffness or dyn.resonance_hz)[j]
        unit = "N/m" if (key == "stiffness" and j == 2) else "N m/rad" if key == "stiffness" \
            else "Hz"
        if not MIN_RESONANCE_HZ <= f <= nyquist:
            where = (f"below {MIN_RESONANCE_HZ:g} Hz" if f < MIN_RESONANCE_HZ else
                     f"above the Nyquist limit {nyquist:g} Hz of the step {step * 1e3:g} ms")
            raise DynamicsError(
                f"{origin} ({name}) = {given:g} {unit} gives joint {name} a first "
                f"resonance of {f:.4g} Hz on its load ({float(load[j]):.4g} "
                f"{'kg' if j == 2 else 'kg m^2'}), {where}: no arm; " + (
                    f"give {origin} between {float(load[j]) * (2 * math.pi * MIN_RESONANCE_HZ) ** 2:.3g} "
                    f"and {float(load[j]) * (2 * math.pi * nyquist) ** 2:.3g} {unit}"
                    if key == "stiffness" else
                    f"give {origin} between {MIN_RESONANCE_HZ:g} and {nyquist:g} Hz")
                + " (or a finer --step)")


def mass_matrix(model, data) -> np.ndarray:
    """The dense joint-space mass matrix (nv, nv) of ``data``'s pose (after mj_forward).
    MuJoCo 4 takes (m, d, dst) where MuJoCo 3 took (m, dst, qM)."""
    mujoco = require_mujoco()
    dense = np.zeros((model.nv, model.nv))
    if hasattr(data, "qM"):
        mujoco.mj_fullM(model, dense, data.qM)
    else:
        mujoco.mj_fullM(model, data, dense)
    return dense


@dataclass(frozen=True)
class Mode:
    """A vibration mode of the servoed arm, linearized at a pose."""

    frequency_hz: float           # undamped natural frequency |lambda| / 2 pi
    damping_ratio: float          # -Re(lambda) / |lambda|


def modes(arm: Arm, joints) -> list[Mode]:
    """The oscillatory modes of the arm held by its servos at ``joints`` (deg, mm), lowest
    first: eigenvalues of the linearization M x'' + C x' + K x = 0 with MuJoCo's mass matrix
    (K: the transmissions' stiffness and the servos' Kp, C: their damping and Kd)."""
    mujoco = require_mujoco()
    data = mujoco.MjData(arm.model)
    data.qpos[:] = arm.qpos(joints)
    mujoco.mj_forward(arm.model, data)
    nv = arm.model.nv
    mass = mass_matrix(arm.model, data)
    stiff, damp = np.zeros(nv), np.zeros(nv)
    stiff[arm.spring_dof], stiff[arm.motor_dof] = arm.stiffness, arm.kp
    damp[arm.spring_dof], damp[arm.motor_dof] = arm.damping, arm.kd
    inv = np.linalg.inv(mass)
    a = np.block([[np.zeros((nv, nv)), np.eye(nv)], [-inv * stiff, -inv * damp]])
    lam = np.linalg.eigvals(a)
    lam = lam[lam.imag > 1e-9]
    out = [Mode(abs(v) / (2 * math.pi), -v.real / abs(v)) for v in lam]
    return sorted(out, key=lambda m: m.frequency_hz)


# -- the command and its rigid inverse dynamics ----------------------------------------------

def rigid_torque(arm: Arm, q: np.ndarray, qd: np.ndarray, qdd: np.ndarray) -> np.ndarray:
    """Motor torques (N, 4) [N m | N] that move the rigid arm (transmissions undeflected)
    along joints ``q`` (N, 4) with speeds ``qd`` and accelerations ``qdd``, SI: MuJoCo's
    ``mj_inverse``, one row at a time (it is not vectorized)."""
    mujoco = require_mujoco()
    model = arm.model
    data = mujoco.MjData(model)
    n = len(q)
    qpos, qvel, qacc = np.zeros((n, model.nq)), np.zeros((n, model.nv)), np.zeros((n, model.nv))
    qpos[:, arm.motor_qpos], qvel[:, arm.motor_dof], qacc[:, arm.motor_dof] = q, qd, qdd
    force = np.empty((n, model.nv))
    for r in range(n):
        data.qpos, data.qvel, data.qacc = qpos[r], qvel[r], qacc[r]
        mujoco.mj_inverse(model, data)
        force[r] = data.qfrc_inverse
    return force[:, arm.motor_dof]


def _differences(q: np.ndarray, dt: float) -> tuple[np.ndarray, np.ndarray]:
    """Speeds and accelerations (central differences) of rows ``q`` sampled every ``dt``;
    the first and last rows at rest (the stream starts and ends held)."""
    padded = np.vstack([q[:1], q, q[-1:]])
    return (padded[2:] - padded[:-2]) / (2 * dt), (padded[2:] - 2 * q + padded[:-2]) / dt**2


# -- one run -------------------------------------------------------------------------------

@dataclass
class Series:
    """The simulated run at every step, t = k h: commanded and simulated link joints (deg,
    mm), TCP (mm), the TCP's deviation (mm) and the motor torques [N m | N]."""

    t: np.ndarray                 # (N,) [s]
    command: np.ndarray           # (N, 4)
    joints: np.ndarray            # (N, 4)
    tcp_command: np.ndarray       # (N, 3)
    tcp: np.ndarray               # (N, 3)
    torque: np.ndarray            # (N, 4)

    @property
    def error(self) -> np.ndarray:
        """|TCP - commanded TCP| (N,) [mm]."""
        return np.linalg.norm(self.tcp - self.tcp_command, axis=1)


@dataclass(frozen=True)
class Stop:
    """A rest of the command after motion: from ``t_s`` (the motion before it ended) to
    ``t_e`` (the next one starts, or the simulation ends)."""

    t_s: float
    t_e: float
    line: int                     # the source line of the motion that stopped


@dataclass
class Run:
    """One simulated run: what it measured (a JSON run's keys) and its series."""

    profile: str
    metrics: dict
    series: Series = field(repr=False)


def simulate_trajectory(traj: Trajectory, arm: Arm, tolerances_um=TOLERANCES_UM,
                        tail: float = TAIL) -> Run:
    """Feed ``traj``'s joint stream to the arm's servos for its motion and ``tail`` [s]
    more, and measure the result (:func:`_metrics`)."""
    started = time.perf_counter()
    h = arm.step
    n = int(math.ceil((traj.duration + traj.cycle + tail) / h))
    if n > MAX_STEPS:
        raise SimulationError(
            f"{traj.program.path or 'the program'}: {traj.duration + tail:.4g} s of simulation "
            f"at a {h * 1e3:g} ms step are {n} steps, more than the {MAX_STEPS} allowed: "
            "simulate a shorter program, or a coarser --step")
    _check_step(arm, traj.start)
    cols = sample_all(traj)
    t = np.arange(int(math.ceil((float(cols["t"][-1]) + tail) / h)) + 1) * h
    command, control, tau_rows = _drive_input(arm, cols, traj.cycle, t)
    motor, motor_v, spring = _roll_out(arm, command[0], control[:-1])
    link = (motor + spring) / TO_SI
    torque = arm.kp * (control - motor) - arm.kd * motor_v
    series = Series(t, command / TO_SI, link, forward(arm.robot, command / TO_SI)[:, :3],
                    forward(arm.robot, link)[:, :3], torque)
    metrics = _metrics(traj, series, cols, tau_rows, tolerances_um, arm)
    metrics["wall_s"] = time.perf_counter() - started
    return Run(traj.profile, metrics, series)


def _drive_input(arm: Arm, cols: dict, cycle: float, t: np.ndarray):
    """The command (N, 4) and the drives' control inputs (N, 4) at times ``t`` (SI), and the
    torque feedforward at the setpoints (rows + 2, 4).

    The stream gets two more rows of its end pose (the drive holds it from there on). The
    command is the drive's fine interpolation: a cubic Hermite through the setpoints with
    their central-difference speeds, so position and speed are continuous (straight lines
    would step the speed feedforward at every setpoint). The torque feedforward comes from
    the setpoints' differences and is joined by straight lines.
    """
    rows_t = np.append(cols["t"], cols["t"][-1] + cycle * np.arange(1, 3))
    qs = np.column_stack([cols[j] for j in JOINTS]) * TO_SI
    qs = np.vstack([qs, qs[-1:], qs[-1:]])
    qd_rows, qdd_rows = _differences(qs, cycle)
    fine = CubicHermiteSpline(rows_t, qs, qd_rows, axis=0, extrapolate=False)
    held = t >= rows_t[-1]
    command, speed = fine(np.where(held, rows_t[-1], t)), fine(t, 1)
    speed[held] = 0.0
    dyn = arm.dynamics
    if dyn.torque_feedforward:
        tau_rows = rigid_torque(arm, qs, qd_rows, qdd_rows)
    else:       # gravity alone: constant
        tau_rows = np.tile(rigid_torque(arm, qs[:1], 0 * qs[:1], 0 * qs[:1]), (len(qs), 1))
    tau_ff = np.column_stack([np.interp(t, rows_t, tau_rows[:, j]) for j in range(4)])
    if not dyn.velocity_feedforward:
        speed[:] = 0.0
    return command, command + speed * (arm.kd / arm.kp) + tau_ff / arm.kp, tau_rows


def _roll_out(arm: Arm, q0: np.ndarray, control: np.ndarray):
    """MuJoCo's rollout from rest at motor positions ``q0`` (4,) [rad, m], transmissions
    undeflected, under ``control`` (N, 4), one row a step: motor positions, motor speeds and
    deflections (N + 1, 4) from the start on, SI. One call into C for the whole run."""
    mujoco = require_mujoco()
    from mujoco import rollout

    model = arm.model
    data = mujoco.MjData(model)
    data.qpos[arm.motor_qpos] = q0
    mujoco.mj_forward(model, data)
    spec = mujoco.mjtState.mjSTATE_FULLPHYSICS        # time, qpos, qvel, act, ...
    state0 = np.empty(mujoco.mj_stateSize(model, spec))
    mujoco.mj_getState(model, data, state0, spec)
    states, _ = rollout.rollout(model, data, state0[None], control[None])
    states = np.vstack([state0, states[0]])
    if not np.isfinite(states).all():
        raise SimulationError(f"the simulation diverged (a value became infinite): use a "
                              f"finer --step than {arm.step * 1e3:g} ms")
    qpos, qvel = states[:, 1:1 + model.nq], states[:, 1 + model.nq:1 + model.nq + model.nv]
    return qpos[:, arm.motor_qpos], qvel[:, arm.motor_dof], qpos[:, arm.spring_qpos]


def _check_step(arm: Arm, joints) -> None:
    fastest = max((m.frequency_hz for m in modes(arm, joints)), default=0.0)
    if 2 * math.pi * fastest * arm.step > MAX_OMEGA_STEP:
        limit = MAX_OMEGA_STEP / (2 * math.pi * fastest)
        raise SimulationError(
            f"the step {arm.step * 1e3:g} ms is too coarse for the arm's fastest mode "
            f"({fastest:.4g} Hz): use --step {limit * 1e3:.3g}ms or less (or softer, heavier "
            "joints in [dynamics])")


def stops(t_rows: np.ndarray, q_rows: np.ndarray, lines: np.ndarray, t_end: float) -> list[Stop]:
    """The command's rests after motion: runs of rows between which no joint moves."""
    if len(t_rows) < 2:
        return []
    rest = np.all(np.abs(np.diff(q_rows, axis=0)) <= REST, axis=1)      # interval r -> r + 1
    rest = np.append(rest, True)                                     # after the last row: held
    out, moved, r = [], False, 0
    while r < len(rest):
        if not rest[r]:
            moved, r = True, r + 1
            continue
        begin = r
        while r < len(rest) and rest[r]:
            r += 1
        if moved:
            t_e = t_end if r >= len(rest) else float(t_rows[r])
            out.append(Stop(float(t_rows[begin]), t_e, int(lines[max(begin - 1, 0)])))
    return out


def _settling(t: np.ndarray, error: np.ndarray, tol_mm: float) -> float | None:
    """Time from ``t[0]`` until ``error`` stays within ``tol_mm`` [s]; None if it is still
    outside at the end."""
    outside = np.flatnonzero(error > tol_mm)
    if outside.size == 0:
        return 0.0
    last = int(outside[-1])
    return None if last == len(t) - 1 else float(t[last + 1] - t[0])


def _peak_to_peak(deviation: np.ndarray) -> float:
    """The diagonal of the box the deviation (N, 3) moves in [same unit]."""
    return float(np.linalg.norm(deviation.max(axis=0) - deviation.min(axis=0)))


def _metrics(traj: Trajectory, s: Series, cols: dict, tau_rows: np.ndarray, tolerances_um,
             arm: Arm) -> dict:
    moving = s.t <= traj.duration
    err = s.error
    deviation = s.tcp - s.tcp_command
    q_rows = np.column_stack([cols[j] for j in JOINTS])
    stop_list = []
    for stop in stops(cols["t"], q_rows, cols["line"], float(s.t[-1])):
        window = (s.t >= stop.t_s - 1e-12) & (s.t <= stop.t_e + 1e-12)
        tw, ew = s.t[window], err[window]
        stop_list.append({
            "t_s": stop.t_s, "line": stop.line, "rest_s": stop.t_e - stop.t_s,
            "error_um": float(ew[0] * 1e3),
            "residual_vibration_um": _peak_to_peak(deviation[window]) * 1e3,
            "settling_s": [_settling(tw, ew, tol * 1e-3) for tol in tolerances_um]})
    final = stop_list[-1] if stop_list else None
    accel = np.linalg.norm(np.diff(s.tcp, 2, axis=0), axis=1) / arm.step**2
    rate = np.abs(np.diff(tau_rows, axis=0)).max(axis=0) / traj.cycle if len(tau_rows) > 1 \
        else np.zeros(4)
    settle = final["settling_s"][0] if final else 0.0
    end = final["t_s"] if final else 0.0
    return {
        "profile": traj.profile, "cycle_s": traj.cycle, "step_s": arm.step,
        "duration_s": traj.duration,
        "settled_s": None if settle is None else end + settle,
        "residual_vibration_um": final["residual_vibration_um"] if final else 0.0,
        "stop_error_um": final["error_um"] if final else 0.0,
        "tracking_error_max_mm": float(err[moving].max()),
        "tracking_error_rms_mm": float(np.sqrt(np.mean(err[moving] ** 2))),
        "tcp_accel_peak_mm_s2": float(accel.max()) if accel.size else 0.0,
        "torque_peak": [float(v) for v in np.abs(s.torque).max(axis=0)],
        "torque_rigid_peak": [float(v) for v in np.abs(tau_rows).max(axis=0)],
        "torque_rate_peak": [float(v) for v in rate],
        "torque_rate_is_step": traj.profile == "trapezoid",
        "tolerances_um": list(tolerances_um),
        "stops": stop_list,
        "modes": [{"frequency_hz": m.frequency_hz, "damping_ratio": m.damping_ratio}
                  for m in modes(arm, traj.start)],
        "simulated_s": float(s.t[-1]),
    }


# -- the series as a file ------------------------------------------------------------------

#: Columns of ``simulate -o``, with their units: the command and the simulated arm.
SERIES_UNITS = {"run": "", "t": "s",
                **{f"{j}_cmd": u for j, u in zip(JOINTS, JOINT_UNITS)},
                **{f"{j}_sim": u for j, u in zip(JOINTS, JOINT_UNITS)},
                "x_cmd": "mm", "y_cmd": "mm", "z_cmd": "mm", "x_sim": "mm", "y_sim": "mm",
                "z_sim": "mm", "error_um": "um",
                **{f"torque_{j}": u for j, u in zip(JOINTS, ("N m", "N m", "N", "N m"))}}


def series_columns(series: Series, run: int) -> dict[str, np.ndarray]:
    """One run's series as the columns of :data:`SERIES_UNITS`."""
    cols = {"run": np.full(len(series.t), run, dtype=np.int64), "t": series.t}
    for k, j in enumerate(JOINTS):
        cols[f"{j}_cmd"], cols[f"{j}_sim"] = series.command[:, k], series.joints[:, k]
    for k, a in enumerate("xyz"):
        cols[f"{a}_cmd"], cols[f"{a}_sim"] = series.tcp_command[:, k], series.tcp[:, k]
    cols["error_um"] = series.error * 1e3
    for k, j in enumerate(JOINTS):
        cols[f"torque_{j}"] = series.torque[:, k]
    return cols


def write_series(runs: list[Series], path) -> int:
    """Write the runs' series to ``path`` (.csv, .npz or .parquet, atomically), one after the
    other, numbered by the ``run`` column (the JSON's ``runs`` order). Returns the rows."""
    from pathlib import Path

    import pyarrow as pa
    import pyarrow.csv as pacsv
    import pyarrow.parquet as pq

    from scaractl.output.export import atomic_path, check_format

    suffix = check_format(Path(path))
    parts = [series_columns(s, k) for k, s in enumerate(runs)]
    cols = {c: np.concatenate([p[c] for p in parts]) for c in SERIES_UNITS}
    with atomic_path(Path(path)) as tmp:
        if suffix == ".npz":
            with open(tmp, "wb") as f:
                np.savez(f, **cols, units=np.array([f"{c}={u}" for c, u in SERIES_UNITS.items()]))
        else:
            schema = pa.schema([pa.field(c, pa.array(v).type, metadata={"unit": SERIES_UNITS[c]})
                                for c, v in cols.items()])
            table = pa.Table.from_arrays([pa.array(v) for v in cols.values()], schema=schema)
            if suffix == ".csv":
                with open(tmp, "wb") as f:      # the header unquoted, as ``run -o``'s
                    f.write((",".join(cols) + "\n").encode())
                    pacsv.write_csv(table, f, pacsv.WriteOptions(include_header=False,
                                                                 quoting_style="none"))
            else:
                pq.write_table(table, str(tmp), compression="zstd")
    return len(cols["t"])


# -- cost ----------------------------------------------------------------------------------

#: The program :func:`simulation_cost` simulates: the 200 mm line there and back, 5 times
#: (6 s of motion at a 1 ms cycle).
COST_PROGRAM = ("CYCLE 1 ms\nSPEED 500\nACCEL 4000\nDECEL 4000\nJERK 10000000\n"
                "START (300, -100, 50, 0)\n"
                + "MOVL (300, 100, 50, 0)\nMOVL (300, -100, 50, 0)\n" * 5)


def simulation_cost(step: float, repeat: int = 3) -> dict:
    """Wall time per simulated second [ms] at ``step`` [s] on the paper's arm: of MuJoCo's
    rollout alone, and of the whole run (stream, inverse dynamics, rollout, metrics); the
    medians of ``repeat`` runs of :data:`COST_PROGRAM` with a 0.5 s tail."""
    from statistics import median

    from scaractl.physics.dynamics import load_dynamics
    from scaractl.kinematics.robot import default_robot
    from scaractl.lang import compile_program

    mujoco = require_mujoco()
    from mujoco import rollout

    robot = default_robot()
    arm = build_arm(robot, load_dynamics(None, robot), step)
    traj = build(compile_program(COST_PROGRAM, robot), robot, "quintic")
    whole, engine, simulated = [], [], 0.0
    for _ in range(repeat):
        started = time.perf_counter()
        result = simulate_trajectory(traj, arm, tail=0.5)
        whole.append(time.perf_counter() - started)
        simulated = float(result.series.t[-1])
        data = mujoco.MjData(arm.model)
        data.qpos[:] = arm.qpos(robot.home)
        state = np.empty(mujoco.mj_stateSize(arm.model, mujoco.mjtState.mjSTATE_FULLPHYSICS))
        mujoco.mj_getState(arm.model, data, state, mujoco.mjtState.mjSTATE_FULLPHYSICS)
        control = np.tile(data.qpos[arm.motor_qpos], (len(result.series.t) - 1, 1))
        started = time.perf_counter()
        rollout.rollout(arm.model, data, state[None], control[None])
        engine.append(time.perf_counter() - started)
    return {"step_s": step, "simulated_s": simulated, "repeat": repeat,
            "rollout_ms_per_simulated_s": 1e3 * median(engine) / simulated,
            "simulate_ms_per_simulated_s": 1e3 * median(whole) / simulated,
            "simulated_s_per_wall_s": simulated / median(whole)}
