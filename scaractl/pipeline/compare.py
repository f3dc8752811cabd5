"""The jerk comparison: one program under several profiles and cycle times.

For each profile and each cycle time the program is planned and sampled, and the metrics of
motion-model.md section 5 are taken from the stream (:class:`~scaractl.output.analysis.StreamStats`).
Each run is also set against the first profile at the same cycle time: the change of every
peak and of the duration, in per cent (negative: lower than the first profile).

>>> report = compare_profiles(["trapezoid", "quintic"])     # the paper's Table 2 scenario
>>> [round(r["path_jerk_peak"]) for r in report.runs if r["cycle_s"] == 0.004]
[2500, 5]
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from importlib import resources

from scaractl.kinematics.robot import Robot, default_robot
from scaractl.lang import Program, compile_program
from scaractl.motion.inputs import Inputs, plan_with_inputs
from scaractl.pipeline.run import sample_trajectory

#: The built-in scenario: the paper's Table 2 (300 mm, feed 30 mm/s, A = D = 10 mm/s^2).
SCENARIO = "paper_table2.scr"
#: The cycle times at which the paper ran Table 2 [s].
SCENARIO_CYCLES = (0.002, 0.004, 0.020)

#: The metrics of a run, in the CSV's units.
METRICS = ("duration_s", "path_jerk_peak", "path_jerk_peak_analytic", "path_accel_peak",
           "path_speed_peak", "tcp_jerk_peak", "joint_jerk_peak", "joint_speed_peak")
#: The metrics set against the first profile.
COMPARED = ("duration_s", "path_jerk_peak", "path_jerk_peak_analytic", "tcp_jerk_peak")


def scenario(robot: Robot | None = None) -> Program:
    """The paper's Table 2 scenario as a program (shipped with the package)."""
    text = resources.files("scaractl").joinpath(f"scenarios/{SCENARIO}").read_text("utf-8")
    return compile_program(text, robot, path=f"<built-in {SCENARIO}>")


@dataclass(frozen=True)
class Comparison:
    """``runs``: one dict per (cycle, profile), cycle-major, with :data:`METRICS`,
    ``profile``, ``cycle_s``, ``change_vs_first_pct`` (per :data:`COMPARED` metric) and
    ``timing`` (:meth:`~scaractl.output.timing.Timing.as_json`)."""

    program: str
    profiles: tuple[str, ...]
    runs: tuple[dict, ...]

    def as_json(self) -> dict:
        return {"program": self.program, "profiles": list(self.profiles), "runs": list(self.runs)}


def compare_profiles(profiles: Sequence[str], program: Program | None = None,
                     robot: Robot | None = None, cycles: Sequence[float] | None = None,
                     progress=None, inputs: Inputs | None = None) -> Comparison:
    """Run ``program`` (default: :func:`scenario`) under each profile at each cycle time.

    ``cycles`` [s]: default the program's own, or the paper's 2, 4 and 20 ms for the scenario.
    ``progress``: called with (done, total) after each run. ``inputs``: when the digital
    inputs change (``--inputs``; default: every ``WAIT DIN``'s input comes at once).
    """
    robot = robot or default_robot()
    if program is None:
        program = scenario(robot)
        cycles = cycles or SCENARIO_CYCLES
    cycles = tuple(cycles or (program.cycle,))
    runs, total = [], len(cycles) * len(profiles)
    for cycle in cycles:
        first = None
        for profile in profiles:
            # planned at each cycle: a junction where the curvature steps is passed at the
            # speed whose acceleration step stays within the jerk limit over one cycle
            traj = plan_with_inputs(program, robot, profile, cycle, inputs)
            result = sample_trajectory(traj)
            summary = result.summary()
            run = {"profile": profile, "cycle_s": cycle} | {k: summary[k] for k in METRICS}
            run["timing"] = result.timing().as_json()
            first = first or run
            run["change_vs_first_pct"] = {k: _change(run[k], first[k]) for k in COMPARED}
            runs.append(run)
            if progress is not None:
                progress(len(runs), total)
    return Comparison(program.path or "<program>", tuple(profiles), tuple(runs))


def _change(value: float | None, reference: float | None) -> float | None:
    """100 (value / reference - 1) [%]; ``None`` where either is unbounded or zero."""
    if value is None or reference is None or reference == 0:
        return None
    return 100.0 * (value / reference - 1.0)
