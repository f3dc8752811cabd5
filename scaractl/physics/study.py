"""Which profile for this arm: one program simulated under several profiles and resonances.

:func:`simulate_program` plans the program under each profile (optionally at equal duration:
the faster profiles' accelerations lowered until they take as long as the slowest; optionally
with the S-curve's jerk limit set to the quintic's own peak jerk), simulates each plan on the
arm (:mod:`scaractl.physics.model`) at one resonance or over a band of them, and sets every run
against the first profile's at the same resonance. The JSON form is the contract's
``simulate --json``: ``{"program": ..., "runs": [...]}``.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field, replace

import numpy as np

from scaractl.physics.dynamics import Dynamics
from scaractl.kinematics.robot import Robot
from scaractl.lang.moves import Program
from scaractl.physics.model import STEP, TAIL, TOLERANCES_UM, SimulationError, build_arm, \
    simulate_trajectory
from scaractl.kinematics.shaper import SHAPERS, Shaper
from scaractl.motion.inputs import Inputs, plan_with_inputs
from scaractl.motion.shaping import shaped_plan
from scaractl.physics.shaping import ringing_mode
from scaractl.motion.pieces import Trajectory
from scaractl.motion.planned import build

#: The figures summarized over a resonance band (``sweep``), and set against the first profile.
SWEPT = ("duration_s", "settled_s", "residual_vibration_um", "tracking_error_max_mm")
COMPARED = ("duration_s", "settled_s", "residual_vibration_um", "tracking_error_max_mm")
#: Equal time: durations matched to this relative difference.
EQUAL_TIME_TOL = 1e-4


@dataclass(frozen=True)
class SimReport:
    """``runs``: one dict per (resonance, profile), resonance-major: the metrics of
    :func:`~scaractl.physics.model.simulate_trajectory` with ``f_res_hz`` (None: the robot
    file's), ``accel_scale`` and ``ratio_vs_first`` (per :data:`COMPARED` figure)."""

    program: str
    profiles: tuple[str, ...]
    runs: tuple[dict, ...]
    sweep: dict | None
    settings: dict
    series: tuple = field(default=(), repr=False)   # the runs' Series, in order (``-o``)
    detune: dict | None = None      # ``--detune``: :func:`_detune_summary`

    def as_json(self) -> dict:
        out = {"program": self.program, "profiles": list(self.profiles), **self.settings,
               "runs": list(self.runs), "sweep": self.sweep, "verdict": self.verdict()}
        if self.detune is not None:
            out["detune"] = self.detune
        return out

    def verdict(self) -> list[dict]:
        """Per resonance: the profile that settles first, and the one that vibrates least."""
        out = []
        for f in dict.fromkeys(r["f_res_hz"] for r in self.runs):
            runs = [r for r in self.runs if r["f_res_hz"] == f]
            settled = [r for r in runs if r["settled_s"] is not None]
            out.append({"f_res_hz": f,
                        "settles_first": min(settled, key=lambda r: r["settled_s"])["profile"]
                        if settled else None,
                        "least_vibration": min(runs, key=lambda r: r["residual_vibration_um"])
                        ["profile"]})
        return out


def parse_band(text: str) -> tuple[float, ...]:
    """``8:40`` -> 9 resonances from 8 to 40 Hz; ``8:40:5`` -> 5 of them [Hz]."""
    parts = text.split(":")
    try:
        low, high = float(parts[0]), float(parts[1])
        count = int(parts[2]) if len(parts) == 3 else 9
        if len(parts) not in (2, 3):
            raise ValueError
    except (ValueError, IndexError):
        raise SimulationError(f"--sweep-f {text!r}: expected LOW:HIGH[:COUNT] in Hz, e.g. 8:40") from None
    if not (0.5 <= low < high <= 2000.0) or not 2 <= count <= 200:
        raise SimulationError(f"--sweep-f {text!r}: need 0.5 <= LOW < HIGH <= 2000 Hz and "
                              "2 <= COUNT <= 200")
    return tuple(float(f) for f in np.linspace(low, high, count))


def parse_detune(text: str) -> tuple[float, ...]:
    """``0.8:1.25:7`` -> 7 ratios (real mode over the shaper's frequency) from 0.8 to 1.25,
    and 1 among them; ``0.8:1.25``: 9."""
    parts = text.split(":")
    try:
        if len(parts) not in (2, 3):
            raise ValueError
        low, high = float(parts[0]), float(parts[1])
        count = int(parts[2]) if len(parts) == 3 else 9
    except ValueError:
        raise SimulationError(f"--detune {text!r}: expected LOW:HIGH[:COUNT], ratios of the "
                              "real mode to the shaper's frequency, e.g. 0.8:1.25:7") from None
    if not (0.25 <= low < 1.0 < high <= 4.0) or not 2 <= count <= 50:
        raise SimulationError(f"--detune {text!r}: need 0.25 <= LOW < 1 < HIGH <= 4 and "
                              "2 <= COUNT <= 50")
    ratios = {round(float(r), 6) for r in np.geomspace(low, high, count)} | {1.0}
    return tuple(sorted(ratios))


def quintic_jerk(program: Program, robot: Robot, cycle: float | None) -> float:
    """The quintic plan's analytic peak path jerk over its Cartesian moves [mm/s^3]."""
    traj = build(program, robot, "quintic", cycle)
    prof = traj.plan.profile
    cartesian = np.array([traj.pieces[k].cartesian for k in prof.section], dtype=bool)
    if not cartesian.any():
        raise SimulationError("--match-jerk needs Cartesian moves (MOVL, MOVC, SPLINE): the "
                              "S-curve's JERK applies to them")
    return float(prof.jerk_bound(cartesian))


def scaled(program: Program, robot: Robot, accel: float = 1.0, jerk: float | None = None):
    """The program with every move's ACCEL and DECEL (and the robot's joint accelerations)
    times ``accel``, and every Cartesian move's JERK set to ``jerk`` if given."""
    moves = tuple(replace(m, accel=m.accel * accel, decel=m.decel * accel,
                          jerk=jerk if jerk is not None and m.is_cartesian else m.jerk)
                  for m in program.moves)
    arm = replace(robot, joint_accel=tuple(a * accel for a in robot.joint_accel))
    return replace(program, moves=moves), arm


def slowed_to(program: Program, robot: Robot, profile: str, cycle: float | None,
              duration: float, jerk: float | None = None,
              inputs: Inputs | None = None) -> tuple[Trajectory, float]:
    """The plan of ``profile`` with its accelerations scaled down until it lasts ``duration``
    [s] (bisection on the scale: a plan is slower the lower its accelerations)."""
    def plan(scale):
        return plan_with_inputs(*scaled(program, robot, scale, jerk), profile, cycle, inputs)

    traj = plan(1.0)
    if traj.duration >= duration * (1 - EQUAL_TIME_TOL):
        return traj, 1.0
    low, high = 0.5, 1.0
    while plan(low).duration < duration:
        low, high = low / 2, low
        if low < 1e-6:
            raise SimulationError(f"--equal-time: the {profile} plan cannot be slowed to "
                                  f"{duration:.4g} s by its accelerations")
    for _ in range(60):
        mid = 0.5 * (low + high)
        traj = plan(mid)
        if abs(traj.duration / duration - 1) <= EQUAL_TIME_TOL:
            return traj, mid
        low, high = (mid, high) if traj.duration > duration else (low, mid)
    return traj, mid


def simulate_program(program: Program, robot: Robot, dynamics: Dynamics,
                     profiles: Sequence[str] | None = None, cycle: float | None = None,
                     equal_time: bool = False, match_jerk: bool = False,
                     resonances: Sequence[float] | None = None,
                     tolerances_um: Sequence[float] = TOLERANCES_UM, step: float = STEP,
                     tail: float = TAIL, progress=None, inputs: Inputs | None = None,
                     detune: Sequence[float] | None = None) -> SimReport:
    """Simulate ``program`` under each of ``profiles`` (default: the program's own) on the
    arm, at each of ``resonances`` [Hz] (every joint's first resonance; default the robot
    file's). ``progress``: called with (done, total) after each run. ``inputs``: when the
    digital inputs change (``--inputs``; default: every ``WAIT DIN``'s input at once).
    ``detune``: each shaped profile (``trapezoid+zvd``) also with the real mode these times
    its shaper's frequency."""
    profiles = tuple(dict.fromkeys(profiles)) if profiles else (None,)
    if detune:
        profiles = tuple(dict.fromkeys(
            q for p in profiles for q in ([p] + [f"{p}@{r:.4g}" for r in detune if r != 1.0]
                                          if p is not None and "+" in p and "@" not in p
                                          else [p])))
    shaped = {p: parse_shaped(p) for p in profiles if p is not None and "+" in p}
    base = {p: shaped[p][0] if p in shaped else p for p in profiles}
    jerk = quintic_jerk(program, robot, cycle) if match_jerk and "scurve" in base.values() else None
    plans, scales = {}, {}
    for p in profiles:
        prog = unshaped(program) if p in shaped else program
        plans[p] = plan_with_inputs(*scaled(prog, robot, 1.0, jerk if base[p] == "scurve" else None),
                                    base[p], cycle, inputs)
        scales[p] = 1.0
    if equal_time and shaped:
        raise SimulationError("--equal-time does not apply to shaped profiles (a shaper's time "
                              "is set by the mode, not by the accelerations)")
    if equal_time and len(profiles) > 1:
        target = max(t.duration for t in plans.values())
        for p in profiles:
            plans[p], scales[p] = slowed_to(program, robot, p, cycle, target,
                                            jerk if p == "scurve" else None, inputs)
    fs = tuple(resonances) if resonances else (None,)
    runs, series, total = [], [], len(fs) * len(profiles)
    for f in fs:
        arm = build_arm(robot, dynamics if f is None else dynamics.with_resonance(f), step)
        first = None
        for p in profiles:
            traj = plans[p]
            if p in shaped:          # tuned to this arm's mode at each stop, or off by a ratio
                _, kind, ratio = shaped[p]
                traj = shaped_plan(traj, Shaper(kind), lambda q, arm=arm: ringing_mode(arm, q),
                                   1.0 / ratio)
            result = simulate_trajectory(traj, arm, tuple(tolerances_um), tail)
            series.append(result.series)
            run = {"profile": result.profile, "f_res_hz": f, "accel_scale": scales[p],
                   "jerk_limit": jerk if base[p] == "scurve" else None,
                   "shaping": _shaping_of(traj)} | result.metrics
            if p in shaped:
                run["profile"] = p
            first = first or run
            run["ratio_vs_first"] = {k: _ratio(run[k], first[k]) for k in COMPARED}
            runs.append(run)
            if progress is not None:
                progress(len(runs), total)
    names = tuple(dict.fromkeys(r["profile"] for r in runs))
    settings = {"robot": robot.name, "step_s": step, "tail_s": tail, "equal_time": equal_time,
                "match_jerk": match_jerk, "tolerances_um": list(tolerances_um)}
    return SimReport(program.path or "<program>", names, tuple(runs),
                     _sweep(runs, names) if len(fs) > 1 else None, settings, tuple(series),
                     _detune_summary(runs, shaped) if detune else None)


#: A shaper tolerates a frequency error while it leaves at most this share of the first
#: profile's residual vibration.
TOLERATED = 0.2


def _detune_summary(runs: list[dict], shaped: dict) -> dict:
    """Per shaped profile (``trapezoid+zvd``), per resonance: the residual vibration's ratio
    to the first profile's at each ratio (real mode over the shaper's), and the band of
    ratios in which it stays within :data:`TOLERATED` (``tolerated``: [low, high], the
    contiguous band around 1 of the ratios simulated; None if even 1 is not)."""
    out: dict = {}
    for r in runs:
        name = r["profile"]
        if name not in shaped:
            continue
        head = name.split("@")[0]
        key = "tuned" if r["f_res_hz"] is None else f"{r['f_res_hz']:g}"
        out.setdefault(head, {}).setdefault(key, {})[f"{shaped[name][2]:.4g}"] = \
            r["ratio_vs_first"]["residual_vibration_um"]
    for head, per_f in out.items():
        for key, ratios in per_f.items():
            ordered = sorted((float(k), v) for k, v in ratios.items())
            ok = [v is not None and v <= TOLERATED for _, v in ordered]
            band = None
            one = next((i for i, (k, _) in enumerate(ordered) if k == 1.0), None)
            if one is not None and ok[one]:
                lo = hi = one
                while lo > 0 and ok[lo - 1]:
                    lo -= 1
                while hi + 1 < len(ok) and ok[hi + 1]:
                    hi += 1
                band = [ordered[lo][0], ordered[hi][0]]
            per_f[key] = {"residual_ratio": dict((f"{k:.4g}", v) for k, v in ordered),
                          "tolerated": band}
    return out


def parse_shaped(text: str) -> tuple[str, str, float]:
    """``trapezoid+zvd`` -> ("trapezoid", "zvd", 1.0): the profile, shaped by the shaper tuned
    to the simulated arm's mode at each stop; ``trapezoid+zvd@1.15``: the real mode 1.15 times
    the shaper's frequency (a shaper tuned 13 % low)."""
    from scaractl.lang.moves import PROFILES

    head, _, tail = text.lower().partition("+")
    kind, at, ratio_text = tail.partition("@")
    if head not in PROFILES or kind not in SHAPERS:
        raise SimulationError(f"{text!r} is not a shaped profile: write PROFILE+SHAPER[@r] with "
                              f"PROFILE one of {', '.join(PROFILES)}, SHAPER one of "
                              f"{', '.join(SHAPERS)} (e.g. trapezoid+zvd, trapezoid+zvd@1.15)")
    ratio = 1.0
    if at:
        try:
            ratio = float(ratio_text)
        except ValueError:
            ratio = math.nan
        if not 0.25 <= ratio <= 4.0:
            raise SimulationError(f"{text!r}: the ratio after @ (the real mode over the "
                                  f"shaper's frequency) must be a number in [0.25, 4], got "
                                  f"{ratio_text!r}")
    return head, kind, ratio


def unshaped(program: Program) -> Program:
    """The program with no move shaped (a shaped profile's own shaper replaces it)."""
    if not any(m.shaper is not None for m in program.moves):
        return program
    return replace(program, moves=tuple(replace(m, shaper=None) for m in program.moves))


def _shaping_of(traj) -> dict | None:
    """A run's shaping: the time it adds [s] and each shaped stretch's shaper."""
    if traj.shaping is None:
        return None
    return {"extra_s": traj.shaping.extra,
            "shapers": [s.kernel.label for s in traj.shaping.shaped]}


def _ratio(value, reference) -> float | None:
    if value is None or reference is None or reference == 0:
        return None
    return value / reference


def _spread(values) -> dict:
    """min, median, max of the values that are not None (None for all if none are), and how
    many were None (did not settle)."""
    known = [v for v in values if v is not None]
    if not known:
        return {"min": None, "median": None, "max": None, "missing": len(values)}
    return {"min": float(np.min(known)), "median": float(np.median(known)),
            "max": float(np.max(known)), "missing": len(values) - len(known)}


def _sweep(runs: list[dict], profiles: tuple[str, ...]) -> dict:
    """Per profile, per figure: min / median / max over the band, of the figure and of its
    ratio to the first profile's at the same resonance."""
    out = {"f_res_hz": list(dict.fromkeys(r["f_res_hz"] for r in runs)), "profiles": {}}
    for p in profiles:
        mine = [r for r in runs if r["profile"] == p]
        out["profiles"][p] = {
            k: _spread([r[k] for r in mine]) for k in SWEPT} | {
            f"{k}_ratio": _spread([r["ratio_vs_first"][k] for r in mine]) for k in SWEPT}
    return out


def parse_quantity(text: str, option: str, kind, low: float, high: float, bare: str) -> float:
    """``--step 0.5ms`` -> 0.0005 in the base unit of ``kind`` (a unit table of
    :mod:`scaractl.lang.units`); a bare number is in ``bare``; within [low, high]."""
    from scaractl.lang.units import split_quantity

    number, unit = split_quantity(text.strip())
    try:
        value = float(number) * kind.factors[unit or bare]
    except (ValueError, KeyError):
        raise SimulationError(f"{option} {text!r}: expected a number with a unit such as "
                              f"{next(iter(kind.factors))}") from None
    if not low <= value <= high:
        raise SimulationError(f"{option} {text!r} must be within [{low:g}, {high:g}] "
                              f"{next(k for k, f in kind.factors.items() if f == 1.0)}")
    return value


def parse_tolerances(text: str) -> tuple[float, ...]:
    """``50um,10um`` -> (50.0, 10.0) [um]; ``um`` or ``mm``, a bare number in um."""
    out = []
    for part in (p.strip() for p in text.split(",")):
        if not part:
            continue
        scale = 1e3 if part.lower().endswith("mm") else 1.0
        number = part[:-2] if part.lower().endswith(("mm", "um")) else part
        try:
            value = float(number) * scale
        except ValueError:
            raise SimulationError(f"--tol {text!r}: expected tolerances such as 50um,10um") from None
        if not 0.001 <= value <= 1e5:
            raise SimulationError(f"--tol {part!r} must be within [0.001 um, 100 mm]")
        out.append(value)
    if not out or len(out) > 8:
        raise SimulationError(f"--tol {text!r}: expected 1 to 8 tolerances such as 50um,10um")
    return tuple(out)
