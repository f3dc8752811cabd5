"""The main job as one library call: a checked program -> trajectory -> stream -> file.

:func:`run_program` is what ``scaractl run`` and ``scaractl check`` call; it can be used
without the command line.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from scaractl.output.analysis import StreamStats
from scaractl.output.export import check_format, write_stream
from scaractl.motion.inputs import Inputs, plan_with_inputs
from scaractl.kinematics.robot import Robot
from scaractl.lang.moves import Program
from scaractl.motion.outputs import OutputTimeline
from scaractl.motion.sampler import MAX_ROWS, Sampler
from scaractl.motion.pieces import NOTE_CODES, Trajectory

#: Show a progress bar from this many rows on.
PROGRESS_ROWS = 2_000_000


@dataclass
class RunResult:
    trajectory: Trajectory
    stats: StreamStats
    outputs: OutputTimeline = field(default_factory=lambda: OutputTimeline(()))

    @property
    def duration(self) -> float:
        return self.trajectory.duration

    def timing(self):
        """The run's timing table: each move's and each pass's start and duration, the
        speed each move reached and what limited it (:func:`~scaractl.output.timing.move_timing`)."""
        from scaractl.output.timing import move_timing

        return move_timing(self.trajectory, self.stats.move_speed)

    def summary(self) -> dict:
        """The run's summary: the contract's keys (``duration_s``, ``samples``, ``cycle_s``,
        ``segments``) and the peaks, in the CSV's units."""
        traj, st = self.trajectory, self.stats
        prof = traj.plan.profile
        cartesian = np.array([traj.pieces[k].cartesian for k in prof.section], dtype=bool)
        jerk = prof.jerk_bound(cartesian) if cartesian.any() else 0.0
        shaping = ({} if traj.shaping is None else     # only when the program shapes
                   {"shaping_extra_s": traj.shaping.extra,
                    "shaped_stretches": len(traj.shaping.shaped)})
        return {
            "program": traj.program.path or "<program>",
            "profile": traj.profile,
            "cycle_s": traj.cycle,
            "duration_s": traj.duration,
            "samples": st.samples,
            "moves": len(traj.program.moves),
            "segments": len(traj.pieces),
            "note_counts": {code: sum(n.code == code for n in traj.notes) for code in NOTE_CODES},
            "notes": [{"file": (n.span.source.path if n.span and n.span.source
                                else traj.program.path),
                       "line": n.span.line if n.span else None,
                       "column": n.span.column if n.span else None,
                       "code": n.code, "message": n.message} for n in traj.notes],
            "path_speed_peak": st.path_speed,
            "path_accel_peak": st.path_accel,
            "path_jerk_peak": st.path_jerk_sampled,
            # the plan's bound on Cartesian moves; on joint moves the TCP's at the samples
            "path_jerk_peak_analytic": None if math.isinf(jerk) else max(jerk, st.path_jerk),
            "tcp_jerk_peak": st.tcp_jerk,
            "joint_jerk_peak": [float(v) for v in st.joint_jerk],
            "joint_speed_peak": [float(v) for v in st.joint_speed],
            "output_columns": list(self.outputs.names),
            "output_events": [e.as_json() for e in self.outputs.events],
        } | shaping


def run_program(program: Program, robot: Robot, profile: str | None = None,
                cycle: float | None = None, output: str | Path | None = None,
                progress=None, max_rows: float | None = MAX_ROWS,
                inputs: Inputs | None = None) -> RunResult:
    """Plan and sample ``program``; write the stream to ``output`` if given.

    Joint positions, speeds and accelerations are checked on every row; a violation raises
    :class:`~scaractl.errors.ProgramError` and, with ``output``, leaves no file behind.
    ``progress``: a Rich console to draw a progress bar on for long programs.
    ``max_rows``: a longer stream is refused before any row is made (None: no limit).
    ``inputs``: when the digital inputs change (``--inputs``); without, every ``WAIT DIN``
    takes its input at once (and says so in a note).
    """
    if output is not None:
        check_format(Path(output))
    traj = plan_with_inputs(program, robot, profile, cycle, inputs)
    return sample_trajectory(traj, output, progress, max_rows)


def sample_trajectory(traj: Trajectory, output: str | Path | None = None,
                      progress=None, max_rows: float | None = MAX_ROWS) -> RunResult:
    """Sample a planned trajectory (its stats; the stream to ``output`` if given)."""
    sampler = Sampler(traj, max_rows=max_rows)
    stats = StreamStats(traj.cycle)

    def columns():
        bar = _progress(progress, sampler.count)
        try:
            for chunk in sampler:
                stats.add(chunk)
                if bar is not None:
                    bar[0].advance(bar[1], len(chunk))
                yield chunk.columns
        finally:
            if bar is not None:
                bar[0].stop()

    if output is None:
        for _ in columns():
            pass
    else:
        write_stream(columns(), output, rows=sampler.count)
    return RunResult(traj, stats, sampler.outputs)


def _progress(console, total: int):
    if console is None or total < PROGRESS_ROWS or not console.is_terminal:
        return None
    from rich.progress import Progress

    bar = Progress(console=console, transient=True)
    task = bar.add_task("sampling", total=total)
    bar.start()
    return bar, task


def run_text(text: str, robot: Robot, path: str | None = None, base: str | Path | None = None,
             profile: str | None = None, cycle: float | None = None,
             output: str | Path | None = None, progress=None,
             max_rows: float | None = MAX_ROWS, inputs: Inputs | None = None,
             blocked: bool | None = None, block_lines: int | None = None):
    """The program ``text`` (named ``path``, its INCLUDE and POINTS files relative to
    ``base``) compiled, planned, sampled and written to ``output`` if given.

    Any program runs block by block (:func:`run_by_blocks`: a
    :class:`~scaractl.pipeline.blocked.BlockedRun`), in the memory of a block and of the
    look-ahead behind it; what the blocks cannot do exactly runs the whole pipeline (a
    :class:`RunResult`), for the same result and messages. ``blocked=False``: the whole
    pipeline always (what ``compare``, ``view`` and the tests compare with). ``block_lines``:
    the blocks' length (tests force small blocks on small programs)."""
    from scaractl.lang import compile_program
    from scaractl.lang.files import is_file_path

    if base is None and is_file_path(path):
        base = Path(path).parent
    base = Path(base) if base is not None else None
    if blocked is False:
        program = compile_program(text, robot, path, base)
    else:
        program, result = run_by_blocks(text, robot, path, base, profile, cycle, output,
                                        max_rows, inputs, block_lines=block_lines)
        if result is not None:
            return result
    return run_program(program, robot, profile, cycle, output, progress, max_rows, inputs)


def run_by_blocks(text: str, robot: Robot, path: str | None, base: Path | None,
                  profile: str | None, cycle: float | None, output: str | Path | None,
                  max_rows: float | None, inputs: Inputs | None = None, progress=None,
                  compile_progress=None, block_lines: int | None = None):
    """The program run block by block (:func:`~scaractl.pipeline.blocked.run_blocked`):
    ``(its program, its run)``; or, with ``inputs`` (``--inputs``) and where the blocks cannot
    run it exactly (:class:`~scaractl.pipeline.blocked.Whole`), the program compiled whole and
    None (the caller runs it whole). An error of a block's plan (reach, joint limits) is
    raised after the whole text is compiled for its own errors (all of them, as a whole run
    reports them first): a whole plan, to look for more errors after it, would hold every
    move in memory (8 GB at a million). ``progress``: a
    :class:`~scaractl.cli.render.PhaseProgress` for the blocks, ``compile_progress`` for the
    whole compile."""
    from scaractl.pipeline.blocked import TooLong, Whole, run_blocked
    from scaractl.errors import ProgramError
    from scaractl.lang import compile_program

    if inputs is not None:
        return compile_program(text, robot, path, base, compile_progress), None
    try:
        result = run_blocked(text, robot, path, base, profile, cycle, output, max_rows,
                             block_lines, progress=progress)
    except TooLong:
        raise
    except ProgramError as error:         # (its traceback would keep the blocks' memory)
        planned = error.with_traceback(None)
    except Whole:
        return compile_program(text, robot, path, base, compile_progress), None
    else:
        return result.program, result
    compile_program(text, robot, path, base)
    raise planned
