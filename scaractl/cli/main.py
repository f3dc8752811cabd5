"""The command line: thin commands over the library.

Each command parses its options, calls one library function and turns the library's
:class:`~scaractl.errors.ScaraError` into a message on stderr and an exit code
(0 success, 2 the program is wrong, 3 a file could not be read or written, 1 anything else).
"""

from __future__ import annotations

import contextlib
import functools
import os
import signal
import sys
import threading
from dataclasses import replace
from pathlib import Path
from typing import TYPE_CHECKING, Optional

import typer
from rich.console import Console

from scaractl.cli.arm import load_arm
from scaractl.errors import EXIT_OTHER, ScaraError
from scaractl.motion.budget import MAX_ROWS
from scaractl.suggest import closest, unknown_choice

if TYPE_CHECKING:
    from scaractl.cli.render import PhaseProgress

# The library is imported inside the commands that use it: `--version`, `--help` and shell
# completion load typer and rich alone, `check` what checking needs (docs/cli.md, "Start-up").

app = typer.Typer(no_args_is_help=True, pretty_exceptions_enable=False,
                  help="Robot programs to SCARA joint streams: check, run, compare, view, plot, "
                       "bench, import, serve, simulate.")
out = Console(highlight=False)
err = Console(stderr=True, highlight=False)

# A command line Typer (click) cannot parse (an unknown option, a missing argument, a value of
# the wrong type) is "anything else" in the contract's exit codes: 1, not click's 2, which
# says the program is wrong.
_click_exceptions = getattr(getattr(typer, "_click", None), "exceptions", None)
if _click_exceptions is not None:
    _click_exceptions.UsageError.exit_code = EXIT_OTHER

RobotOpt = typer.Option(None, "--robot", help="Robot configuration (TOML); default: the paper's arm.")
InputsOpt = typer.Option(None, "--inputs", help="When the digital inputs change (TOML; "
                         "docs/cli.md); default: every WAIT DIN's input comes at once.")
MaxRowsOpt = typer.Option(float(MAX_ROWS), "--max-rows", min=1.0, max=1e12,
                          help="Refuse a stream of more rows than this (the default is 55 h at 2 ms).")
StampOpt = typer.Option(None, "--stamp", help="A bag's (-o FILE.mcap) time of t = 0: seconds "
                        "since the Unix epoch or ISO 8601 (2026-01-01T12:00:00Z); default now.")


#: ``--debug``: an unexpected exception shows its traceback.
DEBUG = {"on": False}
#: Set when a command was stopped by Ctrl-C or SIGTERM and has cleaned up (:func:`main`).
INTERRUPTED = {"on": False}


class Terminated(KeyboardInterrupt):
    """SIGTERM, handled as Ctrl-C: the command stops and cleans up (no partial file)."""


@contextlib.contextmanager
def _terminate_as_interrupt():
    """SIGTERM raises :class:`Terminated` in the main thread while a command runs."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return

    def stop(signum, frame):
        raise Terminated()

    previous = signal.signal(signal.SIGTERM, stop)
    try:
        yield
    finally:
        signal.signal(signal.SIGTERM, previous)


def reports_errors(command):
    """Turn the library's errors into a message on stderr and the contract's exit code; an
    unexpected exception is a bug: one line that says so (the traceback with ``--debug``)."""

    @functools.wraps(command)
    def wrapper(*args, **kwargs):
        try:
            with _terminate_as_interrupt():
                return command(*args, **kwargs)
        except ScaraError as error:
            err.print(str(error), markup=False, soft_wrap=True)
            raise typer.Exit(error.exit_code) from None
        except KeyboardInterrupt as error:
            err.print("terminated" if isinstance(error, Terminated) else "interrupted")
            INTERRUPTED["on"] = True
            raise typer.Exit(EXIT_OTHER) from None
        except (typer.Exit, typer.Abort, typer.exceptions.TyperException):
            raise
        except Exception as error:
            if DEBUG["on"]:
                raise
            program = kwargs.get("program")
            err.print(f"internal error ({type(error).__name__}: {str(error)[:200]}) while "
                      f"running {command.__name__.removesuffix('_cmd')}"
                      + (f" on {program}" if program is not None else "")
                      + ": this is a bug in scaractl; please report it with the program "
                      "(--debug shows the traceback)", markup=False, soft_wrap=True)
            raise typer.Exit(EXIT_OTHER) from None

    return wrapper


def _version(value: bool) -> None:
    if value:
        from scaractl import __version__

        out.print(f"scaractl {__version__}")
        raise typer.Exit()


@app.callback()
def _main(version: bool = typer.Option(False, "--version", callback=_version, is_eager=True,
                                       help="Print the version and exit."),
          debug: bool = typer.Option(False, "--debug", help="Show the traceback of an internal "
                                     "error (a bug in scaractl).")) -> None:
    """Robot programs to SCARA joint streams: check, run, compare, view, plot, bench, import,
    serve, simulate."""
    DEBUG["on"] = debug


def _complete_profile(incomplete: str) -> list[str]:
    from scaractl.lang.moves import PROFILES

    return [p for p in PROFILES if p.startswith(incomplete.lower())]


def _complete_compare(incomplete: str) -> list[str]:
    """compare's PROFILE arguments: the profiles and ``vs``."""
    from scaractl.lang.moves import PROFILES

    return [p for p in (*PROFILES, "vs") if p.startswith(incomplete.lower())]


def _complete_format(incomplete: str) -> list[str]:
    return [f for f in STREAM_FORMATS if f.startswith(incomplete.lower())]


ProgramArg = typer.Argument(..., help="Program file (.scr), or - for standard input.")
ProfileOpt = typer.Option(None, "--profile", help="trapezoid | quintic | scurve",
                          autocompletion=_complete_profile)
#: ``-o -`` writes the stream to standard output in one of these formats (``--format``).
STREAM_FORMATS = ("csv", "parquet", "npz", "mcap")


def parse_cycle(text: str | None) -> float | None:
    """``--cycle 2ms`` -> 0.002 [s]; a bare number is in seconds (``--cycle 2`` is out of
    range and the message suggests ``2ms``)."""
    from scaractl.lang.semantics import MAX_CYCLE, MIN_CYCLE
    from scaractl.lang.units import TIME, split_quantity

    if text is None:
        return None
    number, unit = split_quantity(text)
    try:
        value = float(number) * TIME.factors[unit or "s"]
    except (ValueError, KeyError):
        raise ScaraError(f"--cycle {text!r}: expected a time such as 2ms or 0.004s") from None
    low, high = MIN_CYCLE, MAX_CYCLE
    if not (low <= value <= high):
        hint = ""
        if not unit and low <= value * 1e-3 <= high:
            hint = f"; a bare number is in seconds: did you mean {number}ms?"
        raise ScaraError(f"--cycle {text!r} must be in [{low * 1e3:g} ms, {high:g} s]{hint}")
    return value


def sim_profile(text: str | None, option: str = "--profile") -> str | None:
    """A profile for ``simulate``: a plain one, or a shaped one (``trapezoid+zvd[@r]``)."""
    if text is not None and "+" in text:
        from scaractl.physics.study import parse_shaped

        parse_shaped(text)
        return text.lower()
    return parse_profile(text, option)


def parse_profile(text: str | None, option: str = "--profile") -> str | None:
    from scaractl.lang.moves import PROFILES

    if text is None:
        return None
    if text.lower() not in PROFILES:
        raise ScaraError(unknown_choice(option, text, PROFILES))
    return text.lower()


def parse_format(output: Path | None, fmt: str | None) -> str | None:
    """The stream format for ``-o``: ``--format`` for ``-o -`` (default csv); with a file,
    its extension (``--format``, if given, must agree)."""
    from scaractl.cli.stdio import is_dash, is_device

    if fmt is not None and fmt.lower().lstrip(".") not in STREAM_FORMATS:
        raise ScaraError(unknown_choice("--format", fmt, STREAM_FORMATS))
    fmt = fmt.lower().lstrip(".") if fmt else None
    if output is None:
        if fmt is not None:
            raise ScaraError("--format needs -o (a file, or - for standard output)")
        return None
    if is_dash(output) or is_device(output):
        return fmt or "csv"
    suffix = output.suffix.lower().lstrip(".")
    if fmt is not None and suffix != fmt:
        raise ScaraError(f"--format {fmt} disagrees with -o {output}: the format follows the "
                         "file's extension (use -o - to write to standard output)")
    return suffix


@app.command()
@reports_errors
def check(program: Path = ProgramArg,
          robot: Optional[Path] = RobotOpt, max_rows: float = MaxRowsOpt,
          inputs: Optional[Path] = InputsOpt,
          as_json: bool = typer.Option(False, "--json", help="Print the diagnostics as JSON: "
                                       '{"ok", "diagnostics": [{"line", "column", ...}], ...}.')
          ) -> None:
    """Parse and check a program (syntax, names, units, reach, joint limits); print its moves."""
    from scaractl.cli.render import (PhaseProgress, moves_table, output_events_table, show,
                                     show_json)
    from scaractl.cli.stdio import STDIN_NAME, is_dash

    if as_json:
        from scaractl.output.diagnostics import check_report

        report, code = check_report(lambda: _checked(program, robot, max_rows, inputs),
                                    STDIN_NAME if is_dash(program) else str(program))
        show_json(out, report)
        raise typer.Exit(code)
    with PhaseProgress(err) as progress:
        prog, result = _checked(program, robot, max_rows, inputs, progress)
    listed = getattr(result, "first_moves", None) or prog.moves   # (a long run's first)
    show(out, moves_table(replace(prog, moves=listed[:MOVES_SHOWN])))
    if len(prog.moves) > MOVES_SHOWN:
        out.print(f"... and {len(prog.moves) - MOVES_SHOWN} more moves")
    if result.outputs.events:
        show(out, output_events_table(result.outputs))
    show_timing(result)
    kinds = getattr(result, "kinds", None)
    if kinds is None:
        kinds = {}
        for m in prog.moves:
            kinds[m.kind] = kinds.get(m.kind, 0) + 1
    parts = ", ".join(f"{n} {k}" for k, n in kinds.items()) or "no motion"
    changes = f", {len(prog.feed_changes)} timed feed change(s)" if prog.feed_changes else ""
    out.print(f"{prog.path}: ok: {len(prog.moves)} moves ({parts}){changes}, "
              f"cycle {prog.cycle * 1e3:g} ms, motion {result.duration:.3f} s")
    print_notes(result.trajectory)


def _checked(program: Path, robot: Path | None, max_rows: float, inputs: Path | None = None,
             progress: PhaseProgress | None = None):
    """The checked program and its planned, sampled run (``check``'s work), with a progress
    bar on long programs when ``progress`` is given."""
    from scaractl.pipeline.run import run_program

    arm = load_arm(robot)
    timing = _inputs(inputs, arm)
    prog, result = _run_by_blocks(program, arm, (None, None), None, max_rows, timing,
                                  progress)
    if result is not None:
        return prog, result
    if progress is not None:
        progress.phase("planning")
    return prog, run_program(prog, arm, max_rows=max_rows, inputs=timing)


def _run_by_blocks(program: Path, arm, options, output, max_rows: float, timing,
                   progress=None, compiling: bool = True):
    """A program read and run block by block: (program, its run); or the program compiled
    whole and None, where the blocks cannot run it (the caller runs it whole;
    :func:`~scaractl.pipeline.run.run_by_blocks`, which raises a program's errors).
    ``progress``: a :class:`~scaractl.cli.render.PhaseProgress` for the blocks and, with
    ``compiling``, for the whole compile."""
    from scaractl.cli.stdio import read_source
    from scaractl.pipeline.run import run_by_blocks

    text, name, base = read_source(program)
    return run_by_blocks(text, arm, name, base, *options, output, max_rows, timing, progress,
                         progress if compiling else None)


def _inputs(path: Path | None, arm):
    """The ``--inputs`` file, read and checked (None without one)."""
    if path is None:
        return None
    from scaractl.motion.inputs import load_inputs

    return load_inputs(path, arm)


@app.command()
@reports_errors
def run(program: Path = ProgramArg,
        output: Optional[Path] = typer.Option(None, "-o", "--output",
                                              help="Write the stream: .csv, .npz, .parquet or .mcap "
                                                   "(a ROS 2 bag); - for standard output (see --format)."),
        fmt: Optional[str] = typer.Option(None, "--format", help="With -o -: csv | parquet | npz "
                                          "| mcap (default csv).", autocompletion=_complete_format),
        profile: Optional[str] = ProfileOpt,
        cycle: Optional[str] = typer.Option(None, "--cycle", help="Interpolation period, e.g. 2ms."),
        robot: Optional[Path] = RobotOpt,
        as_json: bool = typer.Option(False, "--json", help="Print the summary as JSON."),
        max_rows: float = MaxRowsOpt, inputs: Optional[Path] = InputsOpt,
        stamp: Optional[str] = StampOpt) -> None:
    """Plan a program and sample its joint stream; write it with -o (- for standard output)."""
    from scaractl.cli.render import PhaseProgress, show, show_json, summary_table
    from scaractl.cli.stdio import is_dash, is_device, stdout_file
    from scaractl.output.export import check_output
    from scaractl.pipeline.run import run_program

    stream_format = parse_format(output, fmt)
    device = is_device(output)                  # /dev/null, a pipe: written through
    bag_target(None, stream_format, None, stamp)        # a wrong --stamp: before any work
    if output is not None and not is_dash(output) and not device:
        check_output(output, None if is_dash(program) else program, robot)
    options = parse_profile(profile), parse_cycle(cycle)
    arm = load_arm(robot)
    timing = _inputs(inputs, arm)
    to_stdout = is_dash(output)
    report = err if to_stdout else out      # standard output carries the stream
    with contextlib.ExitStack() as stack:
        target = (stack.enter_context(stdout_file(stream_format, output if device else None))
                  if to_stdout or device else output)
        target = bag_target(target, stream_format, arm, stamp)
        progress = stack.enter_context(PhaseProgress(err)) if not as_json else None
        prog, result = _run_by_blocks(program, arm, options, target, max_rows, timing,
                                      progress, compiling=False)     # (run_program draws its own bar)
        if result is None:
            if output is not None and not to_stdout and not device:
                check_output(output, *prog.files)       # nor over a file the program INCLUDEs
            result = run_program(prog, arm, *options, target,
                                 progress=None if as_json else err, max_rows=max_rows,
                                 inputs=timing)
    summary = result.summary()
    summary["timing"] = result.timing().as_json()
    if as_json:
        show_json(report, summary)
        return
    show(report, summary_table(summary))
    show_timing(result, summary.get("timing"), report)
    print_notes(result.trajectory)
    if output is not None:
        report.print(f"wrote {summary['samples']} rows to "
                     f"{'standard output' if to_stdout else output}"
                     + (f" ({stream_format})" if to_stdout or device else ""))


@app.command(context_settings={"allow_interspersed_args": True})
@reports_errors
def compare(args: list[str] = typer.Argument(..., metavar="PROFILE_A [vs] PROFILE_B [...] [PROGRAM]",
                                             help="Two or more profiles, then optionally a program "
                                                  "(default: the paper's Table 2 scenario).",
                                             autocompletion=_complete_compare),
            cycle: Optional[list[str]] = typer.Option(
                None, "--cycle", help="Cycle time(s): repeat, or comma-separate (2ms,4ms,20ms)."),
            robot: Optional[Path] = RobotOpt, inputs: Optional[Path] = InputsOpt,
            as_json: bool = typer.Option(False, "--json", help="Print the runs as JSON.")) -> None:
    """Compare speed profiles on one program: jerk, acceleration, speed and time, per cycle."""
    from scaractl.cli.render import compare_timing_table, comparison_tables, show, show_json
    from scaractl.cli.stdio import read_program
    from scaractl.pipeline.compare import compare_profiles

    profiles, program = parse_compare_args(args)
    cycles = [parse_cycle(c) for text in cycle or () for c in text.split(",") if c.strip()]
    arm = load_arm(robot)
    timing = _inputs(inputs, arm)
    prog = read_program(program, arm) if program is not None else None
    report = compare_profiles(profiles, prog, arm, cycles or None, inputs=timing)
    if prog is not None:
        print_input_notes(prog, timing)
    if as_json:
        show_json(out, report.as_json())
        return
    for table in comparison_tables(report):
        show(out, table)
    table = compare_timing_table(report)
    if table is not None:
        show(out, table)


def parse_compare_args(args: list[str]) -> tuple[list[str], Path | None]:
    """``trapezoid vs quintic [PROGRAM]`` -> (profiles, program)."""
    from scaractl.cli.stdio import is_dash
    from scaractl.lang.moves import PROFILES

    words = [a for a in args if a.lower() != "vs"]
    program = None
    if words and words[-1].lower() not in PROFILES and (
            is_dash(words[-1]) or closest(words[-1], PROFILES) is None or Path(words[-1]).exists()):
        program = Path(words.pop())
    unknown = [w for w in words if w.lower() not in PROFILES]
    if unknown:
        guess = closest(unknown[0], PROFILES)
        raise ScaraError(f"compare: {unknown[0]!r} is not a profile (expected "
                         f"{', '.join(PROFILES)}; a program comes last)"
                         + (f"; did you mean {guess!r}?" if guess else ""))
    profiles = list(dict.fromkeys(w.lower() for w in words))
    if len(profiles) < 2:
        raise ScaraError(f"compare needs two or more different profiles, got {len(profiles)}: "
                         "e.g. scaractl compare trapezoid vs quintic")
    return profiles, program


@app.command()
@reports_errors
def view(program: Path = ProgramArg,
         compare_: Optional[str] = typer.Option(None, "--compare", metavar="A,B",
                                                help="Overlay these profiles (the first drives the arm)."),
         save: Optional[Path] = typer.Option(None, "--save", help="Write the recording to FILE.rrd."),
         web: bool = typer.Option(False, "--web", help="Serve the web viewer (127.0.0.1 unless "
                                                       "--bind says otherwise) until Ctrl-C."),
         port: int = typer.Option(9090, "--port", min=1, max=65534, help="Web viewer port (with --web); the "
                                                       "recording is served on the next one."),
         bind: str = typer.Option("127.0.0.1", "--bind", help="Address the web viewer listens "
                                                              "on (with --web)."),
         profile: Optional[str] = ProfileOpt,
         cycle: Optional[str] = typer.Option(None, "--cycle", help="Interpolation period, e.g. 2ms."),
         robot: Optional[Path] = RobotOpt, inputs: Optional[Path] = InputsOpt) -> None:
    """Show a program in Rerun: the arm moving, its path, joints and profiles in time.

    With a display the native viewer opens; with none the recording is saved (PROGRAM.rrd
    unless --save names a file) and the command says how to open it.
    """
    from scaractl.cli.stdio import is_dash, read_program
    from scaractl.motion.inputs import plan_with_inputs
    from scaractl.output import viewer
    from scaractl.output.export import atomic_path, check_output

    arm = load_arm(robot)
    timing = _inputs(inputs, arm)
    prog = read_program(program, arm)
    if compare_ is not None:
        profiles = [parse_profile(p.strip(), "--compare") for p in compare_.split(",") if p.strip()]
        if not profiles:
            raise ScaraError("--compare: expected profiles such as trapezoid,quintic")
    else:
        profiles = [parse_profile(profile) or None]
    dt = parse_cycle(cycle)
    trajectories = {}
    for p in dict.fromkeys(profiles):
        traj = plan_with_inputs(prog, arm, p, dt, timing)
        trajectories[traj.profile] = traj
    print_input_notes(prog, timing)
    target = save
    if target is None and not web and not viewer.has_display():
        target = Path("stdin.rrd" if is_dash(program) else program.with_suffix(".rrd").name)
    if target is not None:
        if target.suffix != ".rrd":
            raise ScaraError(f"--save {target}: a recording file ends in .rrd")
        check_output(target, program, robot)
        with atomic_path(target) as tmp:
            rows = viewer.save(trajectories, tmp)
        out.print(f"wrote {target}: " + ", ".join(f"{p} {n} rows" for p, n in rows.items()))
        if save is None:
            out.print(f"no display here: open it with `rerun {target}`, or serve it with "
                      f"`scaractl view {program} --web`", soft_wrap=True)
    if web:
        if not viewer.is_loopback(bind):
            err.print(f"warning: --bind {bind}: the viewer and the recording can be reached from "
                      "other machines, with no password", markup=False, soft_wrap=True)
        server, _ = viewer.serve_web(trajectories, port, port + 1, bind)
        previous = signal.signal(signal.SIGTERM, _interrupt)   # SIGTERM stops it as Ctrl-C does
        try:
            out.print(f"serving the web viewer at {server.address}  (Ctrl-C to stop)",
                      markup=False, soft_wrap=True)
            server.wait()
        except KeyboardInterrupt:
            out.print("stopped")
        finally:
            signal.signal(signal.SIGTERM, previous)
            server.stop()
    elif target is None:
        viewer.spawn(trajectories)


def _interrupt(signum, frame) -> None:
    raise KeyboardInterrupt


@app.command("import")
@reports_errors
def import_cmd(source: Path = typer.Argument(..., help="A DXF drawing (.dxf) or G-code "
                                             "(.nc, .gcode, .ngc, .tap)."),
               output: Path = typer.Option(..., "-o", "--output",
                                           help="The program to write (.scr); - for standard output."),
               z: float = typer.Option(40.0, "--z", help="DXF: the working height \\[mm]; "
                                       "G-code: where its Z0 lies \\[mm]."),
               feed: float = typer.Option(50.0, "--feed", help="DXF: the feed \\[mm/s]; G-code: "
                                          "the feed before the first F word \\[mm/s]."),
               offset: str = typer.Option("0,0", "--offset", metavar="X,Y",
                                          help="Added to every point \\[mm], to place the "
                                               "drawing within reach."),
               order: str = typer.Option("chain", "--order", help="DXF: chain (join entities "
                                         "end to end by proximity) | drawing (the file's order)."),
               accel: Optional[float] = typer.Option(None, "--accel", help="ACCEL at the top "
                                                     "\\[mm/s^2] (default: the arm's)."),
               decel: Optional[float] = typer.Option(None, "--decel", help="DECEL at the top "
                                                     "\\[mm/s^2] (default: the arm's)."),
               jerk: Optional[float] = typer.Option(None, "--jerk", help="JERK at the top "
                                                    "\\[mm/s^3] (default: the arm's)."),
               robot: Optional[Path] = RobotOpt, max_rows: float = MaxRowsOpt) -> None:
    """Turn a DXF contour or a G-code file into a program; comments name each source line.
    The program is checked as `check` checks it (reach, joint limits on the path, the
    stream's rows against --max-rows); one `check` would refuse is not written."""
    from scaractl.cli.stdio import is_dash
    from scaractl.importers import import_file
    from scaractl.importers.dxf import ORDERS
    from scaractl.lang import compile_program
    from scaractl.motion.planned import build
    from scaractl.motion.sampler import rows_of
    from scaractl.output.export import atomic_path, check_output

    if order.lower() not in ORDERS:
        raise ScaraError(unknown_choice("--order", order, ORDERS))
    if not is_dash(output):
        check_output(output, source, robot)
    try:
        dx, dy = (float(v) for v in offset.split(","))
    except ValueError:
        raise ScaraError(f"--offset {offset!r}: expected X,Y in mm, e.g. 250,0") from None
    result = import_file(source, z, feed, (dx, dy), order.lower(), accel, decel, jerk)
    arm = load_arm(robot)     # the program must plan: in reach, within the joint limits
    program = compile_program(result.text, arm, f"{output} (imported from {source})")
    traj = build(program, arm)
    rows_of(traj, max_rows)            # as check: a stream longer than --max-rows is refused
    for note in result.notes:
        err.print(f"note: {note}", markup=False, soft_wrap=True)
    if is_dash(output):
        sys.stdout.write(result.text)
        return
    with atomic_path(output) as tmp:
        tmp.write_text(result.text)
    out.print(f"wrote {output}: {len(program.moves)} moves from {source}, motion "
              f"{traj.duration:.3f} s; check it with `scaractl check {output}`", markup=False,
              soft_wrap=True)


@app.command()
@reports_errors
def bench(cycles: int = typer.Option(1_000_000, "--cycles", min=1000,
                                     help="Output cycles per case (the paper used 10 000 000)."),
          case: Optional[list[str]] = typer.Option(None, "--case",
                                                   help="Run only these cases (repeat); "
                                                        "million (1e5 and 1e6 moves, minutes) "
                                                        "only when named."),
          write: Optional[str] = typer.Option(None, "--write", metavar="FORMAT",
                                              help="Also write each stream: npz | parquet | csv."),
          repeat: int = typer.Option(3, "--repeat", min=1,
                                     help="Timed runs per case; the medians are reported."),
          as_json: bool = typer.Option(False, "--json", help="Print the results as JSON."),
          toppra: bool = typer.Option(False, "--toppra",
                                      help="Also our durations against TOPP-RA's time optimum "
                                           "on six paths (pip install toppra).")) -> None:
    """Cost per output cycle of the whole pipeline, the paper's Table 1 cases and more."""
    from scaractl.cli.render import (bench_table, joint_table, long_bench_table, online_table,
                                     parse_bench_table, show, show_json, toppra_table)
    from scaractl.bench.cases import ALL_CASES, OPT_IN, run_bench

    cases = [c.lower() for c in case] if case else list(ALL_CASES)
    unknown = [c for c in cases if c not in ALL_CASES + OPT_IN]
    if unknown:
        raise ScaraError(unknown_choice("--case", unknown[0], list(ALL_CASES + OPT_IN)))
    if write is not None and write.lower().lstrip(".") not in STREAM_FORMATS:
        raise ScaraError(unknown_choice("--write", write, STREAM_FORMATS))
    fmt = write.lower().lstrip(".") if write else None
    online = not set(cases) <= {*OPT_IN, "parse"}    # (not for parsing or long programs alone)
    if as_json:
        show_json(out, run_bench(cycles, cases, fmt, repeat, toppra=toppra,
                                 include_online=online))
        return
    with err.status("benchmarking") as status:
        report = run_bench(cycles, cases, fmt, repeat, toppra=toppra, include_online=online,
                           progress=lambda name: status.update(f"benchmarking: {name}"))
    if any(c["name"] not in ("parse", "million") for c in report["cases"]):
        show(out, bench_table(report))
    if any(c["name"] == "parse" for c in report["cases"]):
        show(out, parse_bench_table(report))
    if any(c["name"] == "million" for c in report["cases"]):
        show(out, long_bench_table(report))
    if report.get("online"):
        show(out, online_table(report["online"]))
    if report.get("toppra"):
        show(out, toppra_table(report["toppra"]))
        show(out, joint_table(report["toppra"]["joint"]))


@app.command("serve")
@reports_errors
def serve_cmd(host: str = typer.Option("127.0.0.1", "--host", help="Address to listen on."),
              port: int = typer.Option(8765, "--port", min=0, max=65535, help="Port to listen on."),
              robot: Optional[Path] = RobotOpt,
              realtime: bool = typer.Option(False, "--realtime",
                                            help="One row per cycle of wall time."),
              token: Optional[str] = typer.Option(None, "--token", envvar="SCARACTL_TOKEN",
                                                  help="Clients must send it (required off loopback)."),
              cycle: str = typer.Option("2ms", "--cycle", help="Interpolation period.")) -> None:
    """Online control over WebSocket: queue moves, change the feed, pause, resume, abort."""
    import asyncio

    from scaractl.online.server import serve_forever

    arm = load_arm(robot)
    dt = parse_cycle(cycle)
    if arm.shaping is not None:
        err.print(f"note: the robot file's [shaping] ({arm.shaping.text}) is not applied here: "
                  "the online stream is not shaped (scaractl run shapes a program)", soft_wrap=True)

    async def main() -> None:
        stop = asyncio.Event()
        loop = asyncio.get_running_loop()
        import signal

        for sig in (signal.SIGINT, signal.SIGTERM):
            loop.add_signal_handler(sig, stop.set)
        ready = lambda p: out.print(f"serving on ws://{host}:{p}  (cycle {dt * 1e3:g} ms"  # noqa: E731
                                    f"{', real time' if realtime else ''}; Ctrl-C stops the arm "
                                    "and the server)", soft_wrap=True)
        server = await serve_forever(arm, host, port, realtime, token, dt, ready, stop)
        out.print(f"stopped after {server.session.sent} rows"
                  + (f"; jitter {server.jitter.as_json()}" if realtime else ""), soft_wrap=True)

    asyncio.run(main())


@app.command()
@reports_errors
def simulate(program: Path = typer.Argument(..., help="Program file (.scr)."),
             profile: Optional[str] = typer.Option(None, "--profile", help="trapezoid | quintic | scurve"),
             compare_: Optional[str] = typer.Option(None, "--compare", metavar="A,B[,C]",
                                                    help="Simulate each profile and compare them."),
             equal_time: bool = typer.Option(False, "--equal-time", help="Lower the faster "
                                             "profiles' accelerations until all take as long."),
             match_jerk: bool = typer.Option(False, "--match-jerk", help="The S-curve's JERK: "
                                             "the quintic's own peak path jerk."),
             f_res: Optional[float] = typer.Option(None, "--f-res", help="Every joint's first "
                                                   "resonance [Hz] (default: the robot file's)."),
             sweep_f: Optional[str] = typer.Option(None, "--sweep-f", metavar="LOW:HIGH[:N]",
                                                   help="Simulate over a band of resonances [Hz]."),
             detune: Optional[str] = typer.Option(None, "--detune", metavar="LOW:HIGH[:N]",
                                                  help="Each shaped profile (trapezoid+zvd) also "
                                                  "with the real mode LOW..HIGH times the "
                                                  "shaper's frequency (e.g. 0.8:1.25:7)."),
             payload: Optional[float] = typer.Option(None, "--payload", help="Payload on the "
                                                     "tool, in kg (default: the robot file's)."),
             tol: str = typer.Option("50um,10um", "--tol", help="Settling tolerances of the TCP."),
             cycle: Optional[str] = typer.Option(None, "--cycle", help="Interpolation period, e.g. 1ms."),
             step: str = typer.Option("0.5ms", "--step", help="Simulation step."),
             tail: str = typer.Option("3s", "--tail", help="Simulated time after the motion."),
             robot: Optional[Path] = RobotOpt, inputs: Optional[Path] = InputsOpt,
             output: Optional[Path] = typer.Option(None, "-o", "--output", help="Write the "
                                                   "simulated series: .csv, .npz or .parquet."),
             save: Optional[Path] = typer.Option(None, "--save", help="Write the runs as a "
                                                 "Rerun recording, FILE.rrd."),
             as_json: bool = typer.Option(False, "--json", help="Print the runs as JSON.")) -> None:
    """The arm's physics in MuJoCo: servos on flexible joints follow the stream; vibration,
    settling, tracking error and torque, per profile."""
    from scaractl.cli.render import show, show_json
    from scaractl.cli.stdio import read_program
    from scaractl.lang.units import TIME
    from scaractl.output.export import check_output
    from scaractl.physics.dynamics import load_dynamics
    from scaractl.physics.model import require_mujoco, write_series
    from scaractl.physics.report import simulate_tables
    from scaractl.physics.study import parse_band, parse_detune, parse_quantity, \
        parse_tolerances, simulate_program

    if profile is not None and compare_ is not None:
        raise ScaraError("simulate: give --profile or --compare, not both")
    if f_res is not None and sweep_f is not None:
        raise ScaraError("simulate: give --f-res or --sweep-f, not both")
    profiles = ([sim_profile(p.strip(), "--compare") for p in compare_.split(",") if p.strip()]
                if compare_ is not None else [sim_profile(profile)] if profile else None)
    if compare_ is not None and not profiles:
        raise ScaraError("--compare: expected profiles such as trapezoid,quintic,scurve")
    options = {"tolerances_um": parse_tolerances(tol), "cycle": parse_cycle(cycle),
               "step": parse_quantity(step, "--step", TIME, 1e-5, 0.01, "s"),
               "tail": parse_quantity(tail, "--tail", TIME, 0.0, 60.0, "s"),
               "resonances": parse_band(sweep_f) if sweep_f else (f_res,) if f_res is not None
               else None, "detune": parse_detune(detune) if detune else None}
    require_mujoco()
    if save is not None and save.suffix != ".rrd":
        raise ScaraError(f"--save {save}: a recording file ends in .rrd")
    for target in (output, save):
        if target is not None:
            check_output(target, program, robot)
    arm = load_arm(robot)
    dyn = load_dynamics(robot, arm)
    if payload is not None:
        dyn = dyn.with_payload(payload)
    timing = _inputs(inputs, arm)
    prog = read_program(program, arm)
    print_input_notes(prog, timing)
    with contextlib.ExitStack() as stack:
        status = None if as_json else stack.enter_context(err.status("simulating"))
        report = simulate_program(prog, arm, dyn, profiles, equal_time=equal_time,
                                  match_jerk=match_jerk, inputs=timing, **options,
                                  progress=None if status is None else lambda done, total:
                                  status.update(f"simulating: run {done} of {total}"))
    if output is not None:
        rows = write_series(report.series, output)
    if save is not None:
        from scaractl.physics import viewer as simulate_viewer
        from scaractl.output.export import atomic_path

        with atomic_path(save) as tmp:
            steps = simulate_viewer.save(report, tmp)
    if as_json:
        show_json(out, report.as_json())
        return
    for item in simulate_tables(report):
        if isinstance(item, str):
            out.print(item, soft_wrap=True)
        else:
            show(out, item)
    if output is not None:
        out.print(f"wrote {rows} rows ({len(report.runs)} runs) to {output}")
    if save is not None:
        out.print(f"wrote {save}: {steps} steps ({len(report.runs)} runs); open it with "
                  f"`rerun {save}`", soft_wrap=True)


def print_input_notes(prog, inputs) -> None:
    """On stderr, as ``run`` says them: each ``WAIT DIN`` whose input is taken at once (no
    ``--inputs``, or not in it)."""
    from scaractl.motion.inputs import at_once_notes

    for note in at_once_notes(prog, inputs):
        err.print(note.render(prog.path, prog.source), markup=False, soft_wrap=True)


@app.command()
@reports_errors
def plot(program: Path = ProgramArg,
         output: Path = typer.Option(..., "-o", "--output", help="The picture: .png, .svg or "
                                     ".html (a page that embeds the SVG)."),
         compare_: Optional[str] = typer.Option(None, "--compare", metavar="A,B[,C]",
                                                help="Overlay these profiles."),
         profile: Optional[str] = ProfileOpt,
         cycle: Optional[str] = typer.Option(None, "--cycle", help="Interpolation period, e.g. 2ms."),
         robot: Optional[Path] = RobotOpt, inputs: Optional[Path] = InputsOpt) -> None:
    """Draw a run without a viewer (1600x900): the TCP's speed, acceleration and jerk against
    time, the path from above with the moves' lines and the notes, the joints against their
    speed limits; profiles overlaid with --compare."""
    from scaractl.cli.stdio import is_dash, read_program
    from scaractl.kinematics.robot import load_robot
    from scaractl.motion.inputs import plan_with_inputs
    from scaractl.output.export import check_output
    from scaractl.output.plot import plot_format, write_plot

    if profile is not None and compare_ is not None:
        raise ScaraError("plot: give --profile or --compare, not both")
    plot_format(output)
    check_output(output, None if is_dash(program) else program, robot)
    if compare_ is not None:
        profiles = [parse_profile(p.strip(), "--compare") for p in compare_.split(",") if p.strip()]
        if not profiles:
            raise ScaraError("--compare: expected profiles such as trapezoid,quintic")
    else:
        profiles = [parse_profile(profile)]
    dt = parse_cycle(cycle)
    arm = load_robot(robot)
    timing = _inputs(inputs, arm)
    prog = read_program(program, arm)
    print_input_notes(prog, timing)
    runs = [plan_with_inputs(prog, arm, p, dt, timing) for p in dict.fromkeys(profiles)]
    drawn = write_plot(runs, output)
    width, height = drawn["size"]
    out.print(f"wrote {output} ({width}x{height}): " + ", ".join(
        f"{p} {r['duration_s']:.3f} s, {r['rows']} rows" for p, r in drawn["runs"].items()),
        markup=False, soft_wrap=True)


def show_timing(result, timing: dict | None = None, console: Console | None = None) -> None:
    """``check``'s and ``run``'s timing tables."""
    from scaractl.cli.render import show, timing_tables

    console = console or out
    for item in timing_tables(timing or result.timing().as_json(), result.trajectory.program.path):
        show(console, item) if not isinstance(item, str) else console.print(item, markup=False)


#: How many notes ``check`` and ``run`` show in full (``--json`` lists them all).
NOTES_SHOWN = 10
#: How many moves ``check`` lists, as many as its timing table (a table of 1 000 moves took a
#: second to print).
MOVES_SHOWN = 200


def print_notes(traj) -> None:
    """The planner's notes on stderr, as the compiler's diagnostics (the first
    :data:`NOTES_SHOWN` in full, then how many of each kind follow)."""
    notes = traj.notes
    for note in notes[:NOTES_SHOWN]:
        err.print(note.render(traj.program.path, traj.program.source), markup=False,
                  soft_wrap=True)
    # a long program's run keeps its first notes and counts all (BlockedRun.note_counts)
    total = getattr(traj, "notes_total", len(notes))
    counts = dict(getattr(traj, "note_counts", None) or {})
    if not counts:
        for note in notes:
            counts[note.code] = counts.get(note.code, 0) + 1
    for note in notes[:NOTES_SHOWN]:
        counts[note.code] -= 1
    rest = total - len(notes[:NOTES_SHOWN])
    if rest:
        listed = ("--json lists them all" if total == len(notes) else
                  f"--json lists the first {len(notes)}")
        err.print(f"... and {rest} more notes (" + ", ".join(
            f"{n} {code}" for code, n in counts.items() if n) + f"; {listed})")


# --- ROS 2: `urdf`, and `run`'s bags (-o FILE.mcap, --stamp) -------------------------------


def bag_target(target, stream_format: str | None, arm, stamp: str | None):
    """``target`` with what a ROS 2 bag needs (the arm, ``--stamp``) when the format is mcap;
    ``--stamp`` with another format is refused."""
    if stream_format != "mcap":
        if stamp is not None:
            raise ScaraError("--stamp sets the time stamps of a ROS 2 bag: it needs -o FILE.mcap "
                             "(or --format mcap)")
        return target
    from scaractl.output.rosbag import BagTarget, parse_stamp

    return None if target is None else BagTarget(Path(target), arm, parse_stamp(stamp))


@app.command()
@reports_errors
def urdf(robot: Optional[Path] = RobotOpt,
         output: Optional[Path] = typer.Option(None, "-o", "--output", help="The URDF file to "
                                               "write; without (or -): standard output."),
         tool: Optional[str] = typer.Option(None, "--tool", metavar="X,Y,Z,PHI", help="Add a tcp "
                                            "frame: the TCP from the flange \\[mm, mm, mm, deg], or "
                                            "a tool number of the robot file.")) -> None:
    """Write the arm as a URDF robot description (SI units) for ROS 2 (docs/ros.md)."""
    from scaractl.cli.stdio import is_dash
    from scaractl.kinematics.robot import load_robot
    from scaractl.kinematics.urdf import parse_tool, urdf_text
    from scaractl.output.export import atomic_path, check_output
    from scaractl.physics.dynamics import load_dynamics

    arm = load_robot(robot)
    text = urdf_text(arm, load_dynamics(robot, arm, required=False), parse_tool(tool, arm),
                     str(robot) if robot else "the built-in paper_scara.toml")
    if output is None or is_dash(output):
        sys.stdout.write(text)
        return
    check_output(output, robot)
    with atomic_path(output) as tmp:
        tmp.write_text(text, encoding="utf-8")
    out.print(f"wrote {output}: {arm.name}, joints j1..j4" + (", a tcp frame" if tool else ""),
              markup=False, soft_wrap=True)


def main() -> None:  # pragma: no cover - the console script
    from scaractl.allocator import collect_cycles_less, keep_large_blocks_in_heap

    keep_large_blocks_in_heap()
    collect_cycles_less()
    try:
        app()
    except SystemExit as done:
        if not INTERRUPTED["on"]:
            raise
        # stopped and cleaned up (no partial file): exit now. The interrupt may have come
        # inside a lock of the sampler's thread pool (a `with` is not safe from an
        # asynchronous KeyboardInterrupt), which the interpreter's exit would wait on for ever
        sys.stdout.flush()
        sys.stderr.flush()
        os._exit(done.code if isinstance(done.code, int) else EXIT_OTHER)


if __name__ == "__main__":  # pragma: no cover
    main()
