"""ZONE between MOVJs: the next move's motion overlaps the end of the one before in time.

Judged by the durations of the same chains at ZONE 0 (exact stops, each MOVJ its own
time-optimal rest-to-rest profile) and by the sampled stream at 1 ms and 4 ms: every joint
within 1.05 of its speed, acceleration and jerk limits on every row, the end pose exact, the
TCP within the zone of each corner it skips."""

import numpy as np
import pytest

from limits import stream_ratios
from scaractl.kinematics.robot import default_robot
from scaractl.kinematics.scara import forward
from scaractl.lang import compile_program
from scaractl.motion.profiles.plan import Stop
from scaractl.motion.sampler import sample_all
from scaractl.motion.pieces import TIMED
from scaractl.motion.planned import build

ROBOT = default_robot()
PROFILES = ("quintic", "scurve", "trapezoid")
ZONES = (0, 5, 20, 200)
CHAIN = ("START (300, -100, 50, 0)\nMOVJ (250, 50, 50, 30) ZONE={z}\n"
         "MOVJ (150, 200, 40, 0) ZONE={z}\nMOVJ (-100, 300, 60, 90) ZONE={z}\n"
         "MOVJ (300, 0, 50, 0)\n")


def run(text, profile, cycle=0.002, stops=()):
    return build(compile_program(text, path="t.scr"), profile=profile, cycle=cycle, stops=stops)


def random_chain(rng) -> tuple[str, list[np.ndarray]]:
    """3 to 5 MOVJs to random joint targets well inside the joints' range (some with a
    JSPEED share), a ZONE placeholder on each but the last."""
    lo, hi = np.array([-120, -130, 5, -300]), np.array([120, 130, 145, 300])
    targets = [rng.uniform(lo, hi) for _ in range(int(rng.integers(4, 7)))]
    lines = [f"START J({', '.join(f'{v:.4f}' for v in targets[0])})"]
    for k, q in enumerate(targets[1:], 1):
        share = f" VJ={rng.choice([100, 100, 60]):d}%"
        zone = " ZONE={z}" if k < len(targets) - 1 else ""
        lines.append(f"MOVJ J({', '.join(f'{v:.4f}' for v in q)}){share}{zone}")
    return "\n".join(lines) + "\n", [np.round(q, 4) for q in targets]


@pytest.mark.parametrize("profile", PROFILES)
def test_a_chain_is_faster_the_larger_its_zone_and_within_every_limit(profile):
    durations = [run(CHAIN.format(z=z), profile).duration for z in ZONES]
    assert durations[0] > durations[1] > durations[2] > durations[3]
    assert durations[3] < 0.8 * durations[0]
    for cycle in (0.001, 0.004):
        traj = run(CHAIN.format(z=20), profile, cycle)
        assert [p.kind for p in traj.pieces[:3]] == [TIMED] * 3     # (the trapezoid's last
        assert [p.flying for p in traj.pieces[:3]] == [False, True, True]   # corner: no gain)
        cols = sample_all(traj)
        for name, value in stream_ratios(traj, cols, ROBOT).items():
            if profile != "trapezoid" or "jerk" not in name:
                assert value <= 1.05, (name, value)
        assert abs(cols["x"][-1] - 300) < 1e-9 and abs(cols["y"][-1]) < 1e-9
        assert abs(cols["z"][-1] - 50) < 1e-9 and abs(cols["phi"][-1]) < 1e-9
        # the TCP passes each skipped target within its ZONE, and leaves it at most that far
        xyz = np.column_stack([cols["x"], cols["y"], cols["z"]])
        seg = cols["segment"].astype(int)
        for k, target in enumerate([(250, 50, 50), (150, 200, 40), (-100, 300, 60)]):
            d = np.linalg.norm(xyz - target, axis=1)
            assert d[seg == k + 1][0] <= 20 + 1e-6     # the next move begins within the zone
            assert d.min() <= 20
        assert np.all(np.diff(cols["progress"][seg == 1]) >= 0)


@pytest.mark.parametrize("profile", PROFILES)
def test_a_zone_the_joints_cannot_overlap_is_an_exact_stop_with_a_note(profile):
    """Back and forth on j1 only: the second move starts where the first turns back, and ruckig's
    motion from any state on the way is no faster than stopping first."""
    text = "START J(0, 90, 50, 0)\nMOVJ J(60, 90, 50, 0) ZONE=200\nMOVJ J(0, 90, 50, 0)\n"
    traj = run(text, profile)
    stop = run(text.replace(" ZONE=200", ""), profile)
    assert traj.duration <= stop.duration + 1e-9
    if traj.duration > stop.duration - 1e-9:
        assert [n.code for n in traj.notes] == ["exact-stop"]


@pytest.mark.parametrize("seed", range(2))
def test_seeded_chains_are_faster_with_zones_and_keep_every_limit(seed):
    """ZONE 5, 20, 200 never slower than ZONE 0, and each larger one never slower than the
    smaller; over the sweep each zone saves time; sampled rows within every joint limit."""
    rng = np.random.default_rng(500 + seed)
    saved = {z: 0 for z in ZONES[1:]}
    for n in range(6):
        text, targets = random_chain(rng)
        for profile in PROFILES:
            durations = [run(text.format(z=z), profile).duration for z in ZONES]
            for a, b in zip(durations, durations[1:]):
                assert b <= a + 1e-9, (durations, text, profile)
            for z, d in zip(ZONES[1:], durations[1:]):
                saved[z] += d < durations[0] - 1e-6
            if n % 3 == 0:
                for cycle in (0.001, 0.004):
                    traj = run(text.format(z=20), profile, cycle)
                    cols = sample_all(traj)
                    for name, value in stream_ratios(traj, cols, ROBOT).items():
                        if profile != "trapezoid" or "jerk" not in name:
                            assert value <= 1.05, (name, value, text)
                    q = np.array([cols[c][-1] for c in ("j1", "j2", "j3", "j4")])
                    assert np.abs(q - targets[-1]).max() < 1e-9
                    assert np.abs(forward(ROBOT, q)[:3] - [cols[c][-1] for c in "xyz"]).max() < 1e-9
    assert all(count >= 0.8 * 6 * 3 for count in saved.values()), saved


def test_a_stop_during_a_blended_chain_takes_effect_where_the_chain_comes_to_rest():
    text = CHAIN.format(z=20) + "WAIT 0.1 s\nMOVJ (300, -100, 50, 0)\n"
    traj = run(text, "scurve")
    rest = traj.plan.section_times()[3, 1]           # the chain's last move ends at rest
    stopped = run(text, "scurve", stops=[Stop(0.3)])
    assert abs(stopped.duration - rest) < 1e-9
    cols = sample_all(stopped)
    assert abs(cols["x"][-1] - 300) < 1e-9 and abs(cols["y"][-1]) < 1e-9


MIXED = ("START (300, -100, 50, 0)\nMOVJ (250, 50, 50, 30) ZONE={z}\n"
         "JUMP (150, 200, 40, 0) LIMZ 90 ARCH 20, 20 ZONE={z}\nMOVJ (-100, 300, 60, 90) ZONE={z}\n"
         "JUMP (300, 0, 50, 0) LIMZ 100 ZONE={z}\nMOVJ (250, 50, 50, 30)\n")


@pytest.mark.parametrize("profile", PROFILES)
def test_zones_between_jumps_and_movjs_overlap_them_in_time(profile):
    """MOVJ into JUMP: the lift starts before the MOVJ ends (j3 against j1, j2, j4), the
    traverse not before it has; JUMP into MOVJ: the MOVJ goes on from the descent once the
    traverse has ended. A MOVJ that moves j3 into a JUMP stops (noted). Faster the larger
    the zone, every row within the joints' limits, z above the arches' heights while the
    JUMPs traverse."""
    durations = [run(MIXED.format(z=z), profile).duration for z in ZONES]
    assert durations[0] > durations[1] > durations[2] > durations[3]
    traj = run(MIXED.format(z=20), profile, 0.001)
    assert [p.flying for p in traj.pieces] == [False, True, True, False, True]
    assert [n.code for n in traj.notes] == ["exact-stop"] and "line 4" in traj.notes[0].message
    cols = sample_all(traj)
    for name, value in stream_ratios(traj, cols, ROBOT).items():
        if profile != "trapezoid" or "jerk" not in name:
            assert value <= 1.05, (name, value)
    assert abs(cols["x"][-1] - 250) < 1e-9 and abs(cols["y"][-1] - 50) < 1e-9
    seg = cols["segment"].astype(int)
    jump = traj.pieces[1].timed                       # the first JUMP, under the MOVJ's end
    start, end = jump.traverse
    t = cols["t"][seg == 1] - traj.plan.section_times()[1, 0]
    z = cols["z"][seg == 1]
    across = (t > start) & (t < end)
    assert z[across].min() >= 70.0 - 1e-9               # LIMZ 90, ARCH 20, 20
    # lifting before the MOVJ has ended: the JUMP's first rows raise z while the TCP is still
    # on its way to the MOVJ's target (the MOVJ's tail runs under the JUMP's segment)
    second = seg == 1
    xy = np.column_stack([cols["x"], cols["y"]])[second]
    lifting = cols["z"][second] > 50.0 + 1e-6
    assert (np.linalg.norm(xy[lifting] - [250, 50], axis=1) > 1e-3).any()
    assert cols["z"][seg == 0].max() <= 50.0 + 1e-9      # (the MOVJ's own rows stay level)
