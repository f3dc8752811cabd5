"""How close to the optimum: our durations beside time-optimal references, same limits.

On six paths, TOPP-RA's time-optimal motion under the joints' speed and acceleration limits
(:func:`toppra_bench`, ``scaractl/bench/topp.py``): a lower bound for every profile. Beside
ruckig's time-optimal references: MOVJ (synchronized PTP), the standard JUMP cycle (the
decoupled axes' bound), MOVJ zones (the same chain with exact stops) and a dispensing bead
(the 1-D optimum over its length) (:func:`joint_bench`, :func:`bead_case`). What
``scaractl bench --toppra`` prints and ``docs/performance.md`` quotes.
"""

from __future__ import annotations

import math

import numpy as np

#: Cartesian limits so high that only the joints' limits bind (TOPP-RA knows only those).
TOPPRA_LIMITS = ("SPEED 5000", "ACCEL 100000", "DECEL 100000", "JERK 10000000")
#: The paths: name -> (what it is, the program's motion statements).
TOPPRA_PATHS = {
    "line": ("300 mm line, r 250 to 292 mm",
             ("START (250, -150, 50, 0)", "MOVL (250, 150, 50, 0)")),
    "stretched": ("30 mm line past the stretched arm, r 399 to 399.3 mm (reach 400)",
                  ("START (399, -15, 50, 0)", "MOVL (399, 15, 50, 0)")),
    "base": ("120 mm line past the base, r 166 to 177 mm, j2 up to 140 deg (limit 141)",
             ("START (166, -60, 50, 0)", "MOVL (166, 60, 50, 0)")),
    "arc": ("half circle (MOVC), radius 80 mm about (280, 0)",
            ("START (360, 0, 50, 0)", "MOVC (280, 80, 50, 0) (200, 0, 50, 0)")),
    "square": ("100 mm square, four MOVL, ZONE 10 (three corner paths)",
               ("ZONE 10", "START (250, -50, 50, 0)", "MOVL (350, -50, 50, 0)",
                "MOVL (350, 50, 50, 0)", "MOVL (250, 50, 50, 0)", "MOVL (250, -50, 50, 0)")),
    "diagonal": ("570 mm diagonal across the work area, r 224 to 391 mm",
                 ("START (150, -300, 50, 0)", "MOVL (300, 250, 50, 0)")),
}
PROFILES = ("quintic", "scurve", "trapezoid")
#: What the comparison is, for the table and the JSON.
TOPPRA_NOTE = ("ours: the planner's plan, which keeps every joint's speed, acceleration and (but "
               "for the trapezoid) jerk (robot joint_jerk) within limits through a speed cap and "
               "tangential limits per part of a path piece (speed ladders), or under its limits "
               "at the path's points (the trapezoid; the S-curve and the quintic from rest to "
               "rest, the S-curve's chains of pieces passed at speed between two stops); "
               "TOPP-RA: the "
               "time-optimal motion on the same path under the joint speed and acceleration "
               "limits only (no jerk limit), rest to rest, a lower bound for ours")


def toppra_program_text(name: str) -> str:
    """The program of the TOPP-RA comparison's path ``name``."""
    return "\n".join(TOPPRA_LIMITS + TOPPRA_PATHS[name][1]) + "\n"


def _peak_speed(traj, points: int = 20_001) -> float:
    """The highest path speed of a plan [mm/s] (sampled)."""
    return float(np.max(traj.plan.profile(np.linspace(0.0, traj.duration, points), 1)))


def _joint_use(traj, cycle: float = 5e-4) -> dict:
    """The highest joint speed, acceleration and jerk of a plan's stream sampled every
    ``cycle`` [s] (differences of the joints), as shares of the robot's limits (worst joint)."""
    from dataclasses import replace

    from scaractl.motion.sampler import sample_all

    cols = sample_all(replace(traj, cycle=cycle), check_limits=False)
    q = np.column_stack([cols[k] for k in ("j1", "j2", "j3", "j4")])
    robot = traj.robot
    use = {}
    for order, key, limit in ((1, "speed", robot.joint_speed), (2, "accel", robot.joint_accel),
                              (3, "jerk", robot.joint_jerk)):
        peak = np.abs(np.diff(q, order, axis=0)).max(axis=0) / cycle**order
        use[key] = float((peak / np.asarray(limit)).max())
    return use


def toppra_case(name: str) -> dict:
    """One path: our duration under each profile, TOPP-RA's, the ratios; JSON-ready."""
    from scaractl.lang import compile_program
    from scaractl.bench.topp import toppra_result
    from scaractl.motion.planned import build

    program = compile_program(toppra_program_text(name), path=f"<toppra {name}>")
    ours = {profile: build(program, profile=profile) for profile in PROFILES}
    opt = toppra_result(ours["quintic"])
    sections = ours["quintic"].plan.sections
    return {
        "name": name, "description": TOPPRA_PATHS[name][0],
        "program": toppra_program_text(name), "length_mm": opt.length,
        "ours_s": {p: t.duration for p, t in ours.items()},
        "toppra_s": opt.duration,
        "ratio": {p: t.duration / opt.duration for p, t in ours.items()},
        "peak_speed_mm_s": {**{p: _peak_speed(t) for p, t in ours.items()},
                            "toppra": opt.peak_speed},
        "joint_use": {**{p: _joint_use(t) for p, t in ours.items()},
                      "toppra": {"speed": opt.speed_share, "accel": opt.accel_share}},
        "speed_caps_mm_s": [s.speed_cap if np.isfinite(s.speed_cap) else None for s in sections],
        "tangential_accel_mm_s2": [s.limits.accel for s in sections],
        "notes": [n.message for n in ours["quintic"].notes],
        "toppra_gridpoints": opt.gridpoints, "toppra_change": opt.change,
        "toppra_stretches": opt.stretches, "toppra_solve_s": opt.solve_s,
    }


#: Joint moves against ruckig: name -> (what it is, the program, its reference).
JOINT_CASES = {
    "movj": ("MOVJ 300 mm across (y -150 to 150 at x = 300), rest to rest",
             ("START (300, -150, 50, 0)", "MOVJ (300, 150, 50, 0)"),
             "ruckig's time-optimal synchronized PTP, same joint limits"),
    "jump": ("the standard JUMP cycle: 25 mm up, 300 mm across, 25 mm down, LIMZ 25 mm above "
             "the ends, ARCH 12.5, 12.5",
             ("START (300, -150, 50, 0)", "JUMP (300, 150, 50, 0) LIMZ 75 ARCH 12.5, 12.5"),
             "decoupled axes: ruckig's lift to the depart height (12.5 mm), traverse, descent "
             "from the approach height, one after the other"),
}
#: A MOVJ chain (four moves through three corners) run at each ZONE against its exact stops.
ZONE_CHAIN = ("START (300, -100, 50, 0)", "MOVJ (250, 50, 50, 30) ZONE={z}",
              "MOVJ (150, 200, 40, 0) ZONE={z}", "MOVJ (-100, 300, 60, 90) ZONE={z}",
              "MOVJ (300, 0, 50, 0)")
ZONE_CASES = (5, 20, 200)
#: What the joint comparison is, for the table and the JSON.
JOINT_NOTE = ("ours: the plan's duration; the reference: ruckig's time-optimal rest-to-rest "
              "motions under the same joint limits (with jerk for the quintic and the S-curve, "
              "without for the trapezoid), or for a ZONE the same MOVJs with exact stops, or for "
              "the bead the 1-D motion over its path length under its feed, ACCEL, DECEL and "
              "JERK")

#: The dispensing bead: a closed stadium at the nozzle's height, two 100 mm lines joined by
#: two half circles of radius 20 mm (tangent at every junction), started and stopped in the
#: middle of the near line; feed SPEED 100, ZONE 0, the robot's default ACCEL, DECEL, JERK.
BEAD_LINES = ("SPEED 100", "ZONE 0", "START (280, 0, 30, 0)", "MOVL (280, 50, 30, 0)",
              "MOVC (300, 70, 30, 0) (320, 50, 30, 0)", "MOVL (320, -50, 30, 0)",
              "MOVC (300, -70, 30, 0) (280, -50, 30, 0)", "MOVL (280, 0, 30, 0)")
#: The bead's middle: its path from this far after the start to this far before the stop
#: [mm] (the two half circles and the far line; the motion starts and stops on the near
#: line's halves, 50 mm each).
BEAD_MARGIN = 50.0
#: A row is "at the feed" when its path speed is at least this share of the feed.
AT_FEED = 0.97


def _ruckig_ptp(robot, distance, joints, jerk: bool) -> float:
    """ruckig's time-optimal synchronized rest-to-rest duration of ``joints`` moving by
    ``distance`` under the robot's limits (``jerk``: with its jerk limits) [s]."""
    joints = [j for j, d in zip(joints, distance) if abs(d) > 1e-12]
    distance = [float(d) for d in distance if abs(d) > 1e-12]
    if not joints:
        return 0.0
    accel = [robot.joint_accel[j] for j in joints]
    return _ruckig(distance, [robot.joint_speed[j] for j in joints], accel, accel,
                   [robot.joint_jerk[j] if jerk else math.inf for j in joints]).duration


def _ruckig(distance, speed, accel, decel, jerk):
    """ruckig's time-optimal synchronized rest-to-rest motion of axes moving by ``distance``
    under ``speed``, ``accel``, ``decel`` and ``jerk`` (one each per axis; ``math.inf``: no
    jerk limit): a ``ruckig.Trajectory``."""
    import ruckig

    n = len(distance)
    inp = ruckig.InputParameter(n)
    inp.current_position, inp.target_position = [0.0] * n, [float(d) for d in distance]
    inp.max_velocity, inp.max_acceleration = [float(v) for v in speed], [float(a) for a in accel]
    inp.min_acceleration = [-float(d) for d in decel]
    inp.max_jerk = [float(j) for j in jerk]
    trajectory = ruckig.Trajectory(n)
    ruckig.Ruckig(n).calculate(inp, trajectory)
    return trajectory


def joint_reference(traj, name: str, jerk: bool) -> float:
    """The reference duration of the joint case ``name`` built as ``traj`` [s]."""
    robot = traj.robot
    q0 = traj.start
    if name == "movj":
        (piece,) = traj.pieces
        return _ruckig_ptp(robot, piece.dq, range(4), jerk)
    from scaractl.kinematics.scara import forward

    (piece,) = traj.pieces                              # the JUMP: lift, traverse, descent
    across = piece.dq[[0, 1, 3]]
    move = traj.program.moves[0]
    ends = forward(robot, np.stack([q0, q0 + piece.dq]), move.tool)[:, 2]
    depart, approach = (move.limz - a - z for a, z in zip(move.arch, ends))
    return (_ruckig_ptp(robot, [depart], [2], jerk) + _ruckig_ptp(robot, across, [0, 1, 3], jerk)
            + _ruckig_ptp(robot, [approach], [2], jerk))


def rest_to_rest(length: float, speed: float, accel: float, decel: float, jerk: float):
    """ruckig's time-optimal 1-D rest-to-rest motion over ``length`` [mm] under ``speed``
    [mm/s], ``accel`` and ``decel`` [mm/s^2] and ``jerk`` [mm/s^3] (``math.inf``: no jerk
    limit, the trapezoid): a ``ruckig.Trajectory`` (``duration`` [s], ``at_time(t)``)."""
    return _ruckig([length], [speed], [accel], [decel], [jerk])


def speed_figures(s: np.ndarray, v: np.ndarray, feed: float, middle: tuple[float, float]) -> dict:
    """What a dispensing user reads off a bead's rows (path length ``s`` [mm] and path speed
    ``v`` [mm/s] of every row from start to stop): the share of the rows at the feed
    (``v >= AT_FEED * feed``), and the lowest speed on the ``middle`` (s from, to [mm]) and
    where it is."""
    mid = (s >= middle[0]) & (s <= middle[1])
    low = int(np.argmin(np.where(mid, v, np.inf)))
    return {"at_feed_share": float(np.mean(v >= AT_FEED * feed)),
            "middle_min_speed_mm_s": float(v[low]), "middle_min_at_mm": float(s[low])}


def bead_case() -> dict:
    """The dispensing bead (:data:`BEAD_LINES`): our duration under each profile against
    ruckig's 1-D time optimum over its path length (with its JERK for the quintic and the
    S-curve, without for the trapezoid: a lower bound, the path's curvature only adds
    limits), and for ours and the reference, sampled at the program's cycle, the share of
    the rows at the feed and the lowest speed on the bead's middle; JSON-ready."""
    from scaractl.lang import compile_program
    from scaractl.motion.planned import build
    from scaractl.motion.sampler import sample_all

    text = "\n".join(BEAD_LINES) + "\n"
    program = compile_program(text, path="<bead>")
    (feed, accel, decel, jerk), = {(m.feed, m.accel, m.decel, m.jerk) for m in program.moves}
    ours = {p: build(program, profile=p) for p in PROFILES}
    cycle = ours["quintic"].cycle
    length = float(sum(sec.length for sec in ours["quintic"].plan.sections))   # as planned
    middle = (BEAD_MARGIN, length - BEAD_MARGIN)
    refs = {p: rest_to_rest(length, feed, accel, decel, jerk if p != "trapezoid" else math.inf)
            for p in PROFILES}
    figures, ref_figures = {}, {}
    for p, traj in ours.items():
        cols = sample_all(traj, check_limits=False)
        t = np.minimum(cols["t"], traj.duration)    # (the last row may be after the stop)
        profile = traj.plan.profile
        lengths = np.array([sec.length for sec in traj.plan.sections])
        starts = np.cumsum(lengths) - lengths       # the sections' positions are their own
        s = starts[profile.section[profile.piece(t)]] + profile(t, 0)
        figures[p] = speed_figures(s, cols["v"], feed, middle)
        rows = math.ceil(refs[p].duration / cycle - 1e-9) + 1     # as the stream's rows
        times = np.minimum(np.arange(rows) * cycle, refs[p].duration)
        s_ref, v_ref = np.array([[x[0][0], x[1][0]] for x in map(refs[p].at_time, times)]).T
        ref_figures[p] = speed_figures(s_ref, v_ref, feed, middle)
    return {"name": "bead", "description": "a closed dispensing bead (stadium): two 100 mm lines "
            "and two half circles of radius 20 mm, tangent, MOVL/MOVC at SPEED 100, ZONE 0",
            "program": text,
            "reference": "ruckig's 1-D time optimum over the bead's length, its feed, ACCEL, "
                         "DECEL and JERK",
            "ours_s": {p: t.duration for p, t in ours.items()},
            "reference_s": {p: r.duration for p, r in refs.items()},
            "ratio": {p: ours[p].duration / refs[p].duration for p in PROFILES},
            "length_mm": length, "feed_mm_s": feed, "accel_mm_s2": accel, "decel_mm_s2": decel,
            "jerk_mm_s3": jerk, "cycle_s": cycle, "middle_mm": list(middle), "at_feed": AT_FEED,
            "at_feed_share": {p: f["at_feed_share"] for p, f in figures.items()},
            "middle_min_speed_mm_s": {p: f["middle_min_speed_mm_s"] for p, f in figures.items()},
            "middle_min_at_mm": {p: f["middle_min_at_mm"] for p, f in figures.items()},
            "reference_at_feed_share": {p: f["at_feed_share"] for p, f in ref_figures.items()},
            "reference_middle_min_speed_mm_s": {p: f["middle_min_speed_mm_s"]
                                                for p, f in ref_figures.items()},
            "notes": [n.message for n in ours["quintic"].notes]}


def joint_bench(names=tuple(JOINT_CASES), bead: bool = True) -> dict:
    """Our durations (three profiles) of the joint cases against their ruckig references;
    with ``bead``, also the dispensing bead's (:func:`bead_case`)."""
    from scaractl.lang import compile_program
    from scaractl.motion.planned import build

    cases = []
    for name in names:
        what, lines, reference = JOINT_CASES[name]
        text = "\n".join(lines) + "\n"
        program = compile_program(text, path=f"<joint {name}>")
        ours = {p: build(program, profile=p) for p in PROFILES}
        refs = {p: joint_reference(t, name, p != "trapezoid") for p, t in ours.items()}
        cases.append({"name": name, "description": what, "program": text,
                      "reference": reference, "ours_s": {p: t.duration for p, t in ours.items()},
                      "reference_s": refs,
                      "ratio": {p: ours[p].duration / refs[p] for p in PROFILES}})
    chain = "\n".join(ZONE_CHAIN) + "\n"
    stops = {p: build(compile_program(chain.format(z=0), path="<joint zones>"), profile=p)
             for p in PROFILES}
    for zone in ZONE_CASES:
        text = chain.format(z=zone)
        ours = {p: build(compile_program(text, path="<joint zones>"), profile=p)
                for p in PROFILES}
        cases.append({"name": f"movj zone {zone}",
                      "description": f"four MOVJs through three corners at ZONE {zone}",
                      "program": text, "reference": "the same chain at ZONE 0 (exact stops)",
                      "ours_s": {p: t.duration for p, t in ours.items()},
                      "reference_s": {p: t.duration for p, t in stops.items()},
                      "ratio": {p: ours[p].duration / stops[p].duration for p in PROFILES}})
    if bead:
        cases.append(bead_case())
    return {"note": JOINT_NOTE, "cases": cases}


def toppra_bench(names=tuple(TOPPRA_PATHS)) -> dict:
    """Our durations (three profiles) against TOPP-RA's optimum on the comparison's paths."""
    from importlib.metadata import version

    from scaractl.bench.topp import TOLERANCE, require_toppra

    require_toppra()
    return {"toppra_version": version("toppra"), "limits": list(TOPPRA_LIMITS),
            "tolerance": TOLERANCE, "note": TOPPRA_NOTE,
            "paths": [toppra_case(name) for name in names], "joint": joint_bench()}
