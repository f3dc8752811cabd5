"""A JUMP as controllers run it: lift, traverse and descent overlapped in time.

Judged against references computed here, not by the code under test: ruckig's time-optimal
rest-to-rest strokes (the decoupled-axes bound of the standard cycle), the same JUMP run as
three MOVJs one after the other (its exact-stop version), the joints' limits on a dense grid
of the motion and on the sampled stream at 1 ms and 4 ms."""

import math
from pathlib import Path

import numpy as np
import pytest
import ruckig

from limits import stream_ratios
from scaractl.kinematics.robot import default_robot
from scaractl.kinematics.scara import forward, inverse
from scaractl.lang import compile_program
from scaractl.motion.profiles.plan import Go, Stop
from scaractl.motion.sampler import sample_all
from scaractl.motion.pieces import TIMED
from scaractl.motion.planned import build

ROBOT = default_robot()
PROFILES = ("quintic", "scurve", "trapezoid")
PROGRAMS = Path(__file__).resolve().parent.parent / "programs"
#: The standard SCARA cycle: 25 mm up, 300 mm across, 25 mm down, LIMZ 25 mm above the ends,
#: the traverse starting and ending 12.5 mm above them.
STANDARD = "START (300, -150, 50, 0)\nJUMP (300, 150, 50, 0) LIMZ 75 ARCH 12.5, 12.5\n"


def run(text, profile="scurve", cycle=0.002, stops=()):
    return build(compile_program(text, path="t.scr"), profile=profile, cycle=cycle, stops=stops)


def ruckig_time(distance, joints, jerk=True):
    """ruckig's time-optimal synchronized rest-to-rest duration of the joints ``joints``
    moving by ``distance`` (one value each) under the robot's limits [s]."""
    n = len(joints)
    inp = ruckig.InputParameter(n)
    inp.current_position, inp.target_position = [0.0] * n, [float(d) for d in distance]
    inp.max_velocity = [ROBOT.joint_speed[j] for j in joints]
    inp.max_acceleration = [ROBOT.joint_accel[j] for j in joints]
    inp.max_jerk = [ROBOT.joint_jerk[j] if jerk else math.inf for j in joints]
    trajectory = ruckig.Trajectory(n)
    assert ruckig.Ruckig(n).calculate(inp, trajectory) in (ruckig.Result.Working,
                                                           ruckig.Result.Finished)
    return trajectory.duration


@pytest.mark.parametrize("profile", ["scurve", "trapezoid"])
def test_the_standard_cycle_is_within_1_15_of_the_decoupled_axes_bound(profile):
    """The bound: the lift to the depart height (12.5 mm), the traverse, the descent from the
    approach height, each ruckig's time-optimal rest-to-rest stroke with the same limits."""
    traj = run(STANDARD, profile)
    q, _ = inverse(ROBOT, np.array([[300, -150, 50, 0], [300, 150, 50, 0.0]]), "lefty", 0.0)
    jerk = profile == "scurve"
    across = ruckig_time((q[1] - q[0])[[0, 1, 3]], [0, 1, 3], jerk)
    bound = 2 * ruckig_time([12.5], [2], jerk) + across
    assert traj.duration <= 1.15 * bound
    assert traj.duration < 2 * ruckig_time([25.0], [2], jerk) + across     # < in turn


@pytest.mark.parametrize("profile", PROFILES)
def test_the_traverse_starts_at_the_depart_height_and_ends_above_the_approach_height(profile):
    traj = run(STANDARD, profile)
    (piece,) = traj.pieces
    motion = piece.timed
    assert piece.kind == TIMED
    start, end = motion.traverse
    t = np.linspace(0.0, motion.duration, 20001)
    q, dq, ddq, dddq = motion.joints(t)
    assert abs(motion.joints(np.array([start]), 1)[0][2, 0] - 62.5) < 1e-6   # j3 = z here
    across = (t > start) & (t < end)
    assert np.abs(dq[[0, 1, 3]][:, (t < start - 1e-9) | (t > end + 1e-9)]).max() < 1e-12
    peak = t[np.argmax(q[2])]
    assert q[2][across & (t <= peak)].min() >= 62.5 - 1e-6
    assert q[2][across & (t >= peak)].min() >= 62.5 - 1e-9
    assert abs(q[2].max() - 75.0) < 1e-9                        # up to LIMZ on a long traverse
    # every joint within its limits on the dense grid (the trapezoid's jerk is unbounded)
    for values, limits in ((dq, ROBOT.joint_speed), (ddq, ROBOT.joint_accel),
                           (dddq, ROBOT.joint_jerk))[: 2 if profile == "trapezoid" else 3]:
        assert (np.abs(values).max(axis=1) <= np.asarray(limits) * (1 + 1e-9)).all()
    assert np.abs(q[:, -1] - piece.q0 - piece.dq).max() < 1e-12


@pytest.mark.parametrize("profile", PROFILES)
def test_palletize_12_is_faster_with_its_arch_than_with_arch_0_0(profile):
    text = (PROGRAMS / "palletize_12.scr").read_text()
    arch = run(text, profile).duration
    gate = run(text.replace("ARCH 25, 25", "ARCH 0, 0"), profile).duration
    wide = run(text.replace("ARCH 25, 25", "ARCH 40, 40"), profile).duration
    assert wide < arch < 0.85 * gate


def random_jump(rng):
    """A JUMP between two random poses within reach (maybe changing the elbow), with a
    random LIMZ and arch, and its exact-stop version: three MOVJs in joint space."""
    while True:
        r0, r1 = rng.uniform(180, 380, 2)
        a0, a1 = rng.uniform(-2.0, 2.0, 2)
        z0, z1 = rng.uniform(0, 100, 2)
        p0 = (r0 * math.cos(a0), r0 * math.sin(a0), z0, rng.uniform(-90, 90))
        p1 = (r1 * math.cos(a1), r1 * math.sin(a1), z1, rng.uniform(-90, 90))
        hands = rng.choice(["lefty", "righty"], 2)
        q0, ok0 = inverse(ROBOT, np.array([p0]), hands[0], 0.0)
        q1, ok1 = inverse(ROBOT, np.array([p1]), hands[1], q0[0, 0])
        if ok0[0] and ok1[0] and (ROBOT.lower <= q0[0]).all() and (q0[0] <= ROBOT.upper).all() \
                and (ROBOT.lower <= q1[0]).all() and (q1[0] <= ROBOT.upper).all():
            break
    if rng.random() < 0.2:                                      # straight up and down
        q1 = q0.copy()
        q1[0, 2] = z1
    q0, q1 = np.round(q0, 6), np.round(q1, 6)                   # as written below
    z0, z1 = q0[0, 2], q1[0, 2]
    top = round(rng.uniform(max(z0, z1), 150), 6)
    room = top - z0 - 2e-6, top - z1 - 2e-6
    a, b = (rng.uniform(0, room[0]), rng.uniform(0, room[1])) if rng.random() < 0.8 else room
    a, b = max(a, 0.0), max(b, 0.0)                 # (the whole lift and descent, above)
    j = [", ".join(f"{v:.6f}" for v in q) for q in (q0[0], q1[0])]
    j_top = [", ".join(f"{v:.6f}" for v in (*q[:2], top, q[3])) for q in (q0[0], q1[0])]
    head = f"PROFILE {{profile}}\nSTART J({j[0]})\n"
    jump = head + f"JUMP J({j[1]}) LIMZ {top:.6f} ARCH {a:.6f}, {b:.6f}\n"
    gate = head + f"JUMP J({j[1]}) LIMZ {top:.6f} ARCH 0, 0\n"
    turn = head + f"MOVJ J({j_top[0]})\nMOVJ J({j_top[1]})\nMOVJ J({j[1]})\n"
    return jump, gate, turn, q1[0]


@pytest.mark.parametrize("seed", range(3))
def test_seeded_jumps_are_never_slower_than_their_exact_stops_and_keep_every_limit(seed):
    """Heights, arches, distances, elbow changes: an arch is never slower than ARCH 0, 0,
    which is exactly lift, traverse and descent one after the other; sampled at 1 ms and
    4 ms every row is within 1.05 of every joint limit, and the end pose is exact."""
    rng = np.random.default_rng(1000 + seed)
    for n in range(12):
        jump, gate, turn, q1 = random_jump(rng)
        for profile in PROFILES:
            arch = run(jump.format(profile=profile), profile)
            stop = run(gate.format(profile=profile), profile).duration
            assert arch.duration <= stop + 1e-9
            assert abs(stop - run(turn.format(profile=profile), profile).duration) < 1e-9
            if n % 4 == 0:
                for cycle in (0.001, 0.004):
                    traj = run(jump.format(profile=profile), profile, cycle)
                    cols = sample_all(traj)
                    ratios = stream_ratios(traj, cols, ROBOT)
                    for name, value in ratios.items():
                        if profile != "trapezoid" or "jerk" not in name:
                            assert value <= 1.05, (name, value, jump)
                    q = np.array([cols[c][-1] for c in ("j1", "j2", "j3", "j4")])
                    assert np.abs(q - q1).max() < 1e-6       # (the targets are written to 1e-6)
                    got = np.array([cols[c][-1] for c in ("x", "y", "z")])
                    assert np.abs(got - forward(ROBOT, q)[:3]).max() < 1e-9
                    assert np.isfinite(np.column_stack(list(cols.values()))).all()


def test_a_stop_inside_a_jump_takes_effect_at_its_end_and_a_resume_goes_on():
    traj = run(STANDARD + "MOVJ (300, 0, 50, 0)\n")
    jump_end = traj.plan.section_times()[0, 1]
    stopped = run(STANDARD + "MOVJ (300, 0, 50, 0)\n", stops=[Stop(0.2)])
    assert abs(stopped.plan.section_times()[0, 1] - jump_end) < 1e-12
    assert abs(stopped.duration - jump_end) < 1e-12             # stopped where the JUMP ends
    cols = sample_all(stopped)
    assert abs(cols["y"][-1] - 150.0) < 1e-9
    resumed = run(STANDARD + "MOVJ (300, 0, 50, 0)\n", stops=[Stop(0.2), Go(0.3)])
    assert abs(resumed.duration - traj.duration) < 1e-12        # never stopped
    late = run(STANDARD + "MOVJ (300, 0, 50, 0)\n", stops=[Stop(0.2), Go(jump_end + 0.5)])
    assert abs(late.duration - traj.duration - 0.5) < 1e-9
