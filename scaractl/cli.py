"""The command line: thin commands over the library.

Each command parses its options, calls one library function and turns the library's
:class:`~scaractl.errors.ScaraError` into a message on stderr and an exit code
(0 success, 2 the program is wrong, 3 a file could not be read or written, 1 anything else).
"""

from __future__ import annotations

import contextlib
import functools
import json
import signal
import threading
from pathlib import Path
from typing import Optional

import typer
from rich import box
from rich.console import Console
from rich.markup import escape
from rich.table import Table

from scaractl.errors import EXIT_OTHER, ScaraError
from scaractl.export import check_output
from scaractl.kinematics.robot import JOINT_UNITS, JOINTS, load_robot
from scaractl.lang import Program, load_program
from scaractl.lang.moves import PROFILES
from scaractl.lang.semantics import MAX_CYCLE, MIN_CYCLE
from scaractl.stream import MAX_ROWS
from scaractl.lang.units import TIME, split_quantity

app = typer.Typer(add_completion=False, no_args_is_help=True, pretty_exceptions_enable=False)
out = Console(highlight=False)
err = Console(stderr=True, highlight=False)

RobotOpt = typer.Option(None, "--robot", help="Robot configuration (TOML); default: the paper's arm.")
MaxRowsOpt = typer.Option(float(MAX_ROWS), "--max-rows", min=1.0, max=1e12,
                          help="Refuse a stream of more rows than this (the default is 55 h at 2 ms).")


#: ``--debug``: an unexpected exception shows its traceback.
DEBUG = {"on": False}


@app.callback()
def options(debug: bool = typer.Option(False, "--debug", help="Show the traceback of an "
                                       "internal error (a bug in scaractl).")) -> None:
    """Robot programs to SCARA joint streams: check, run, compare, view, bench."""
    DEBUG["on"] = debug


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
            raise typer.Exit(EXIT_OTHER) from None
        except (typer.Exit, typer.Abort, typer.exceptions.TyperException):
            raise
        except Exception as error:
            if DEBUG["on"]:
                raise
            program = kwargs.get("program")
            err.print(f"internal error ({type(error).__name__}: {str(error)[:200]}) while "
                      f"running {command.__name__}"
                      + (f" on {program}" if program is not None else "")
                      + ": this is a bug in scaractl; please report it with the program "
                      "(--debug shows the traceback)", markup=False, soft_wrap=True)
            raise typer.Exit(EXIT_OTHER) from None

    return wrapper


def _target_text(pose) -> str:
    if pose is None:
        return ""
    values = ", ".join(f"{v:g}" for v in pose.values)
    literal = f"J({values})" if pose.is_joint else f"({values})"
    return f"{pose.name} {literal}" if pose.name else literal


def moves_table(program: Program) -> Table:
    table = Table(title=f"{program.path or 'program'}", title_justify="left")
    for name, justify in (("line", "right"), ("kind", "left"), ("target", "left"),
                          ("feed [mm/s]", "right"), ("zone [mm]", "right"), ("profile", "left")):
        table.add_column(escape(name), justify=justify)
    for move in program.moves:
        if move.kind == "WAIT":
            feed, target = "", f"{move.duration:g} s"
        elif move.kind == "MOVJ":
            feed, target = f"{move.joint_speed * 100:g} %", _target_text(move.target)
        else:
            feed = f"{move.feed:g}"
            target = "  ".join(_target_text(p) for p in move.targets)
        table.add_row(str(move.line), move.kind, target, feed,
                      f"{move.zone:g}" if move.kind != "WAIT" else "", move.profile)
    return table


def parse_cycle(text: str | None) -> float | None:
    """``--cycle 2ms`` -> 0.002 [s]; a bare number is in seconds."""
    if text is None:
        return None
    number, unit = split_quantity(text)
    try:
        value = float(number) * TIME.factors[unit or "s"]
    except (ValueError, KeyError):
        raise ScaraError(f"--cycle {text!r}: expected a time such as 2ms or 0.004s") from None
    if not (MIN_CYCLE <= value <= MAX_CYCLE):
        raise ScaraError(f"--cycle {text!r} must be in [{MIN_CYCLE * 1e6:g} us, {MAX_CYCLE:g} s]")
    return value


def parse_profile(text: str | None) -> str | None:
    if text is None:
        return None
    if text.lower() not in PROFILES:
        raise ScaraError(f"--profile {text!r}: expected one of {', '.join(PROFILES)}")
    return text.lower()


@app.command()
@reports_errors
def check(program: Path = typer.Argument(..., help="Program file (.scr)."),
          robot: Optional[Path] = RobotOpt, max_rows: float = MaxRowsOpt) -> None:
    """Parse and check a program (syntax, names, units, reach, joint limits); print its moves."""
    from scaractl.pipeline import run_program

    arm = load_robot(robot)
    prog = load_program(program, arm)
    result = run_program(prog, arm, max_rows=max_rows)
    out.print(moves_table(prog))
    kinds = {}
    for m in prog.moves:
        kinds[m.kind] = kinds.get(m.kind, 0) + 1
    parts = ", ".join(f"{n} {k}" for k, n in kinds.items()) or "no motion"
    changes = f", {len(prog.feed_changes)} timed feed change(s)" if prog.feed_changes else ""
    out.print(f"{program}: ok: {len(prog.moves)} moves ({parts}){changes}, "
              f"cycle {prog.cycle * 1e3:g} ms, motion {result.duration:.3f} s")
    print_notes(result.trajectory)


@app.command()
@reports_errors
def run(program: Path = typer.Argument(..., help="Program file (.scr)."),
        output: Optional[Path] = typer.Option(None, "-o", "--output",
                                              help="Write the stream: .csv, .npz or .parquet."),
        profile: Optional[str] = typer.Option(None, "--profile", help="trapezoid | quintic | scurve"),
        cycle: Optional[str] = typer.Option(None, "--cycle", help="Interpolation period, e.g. 2ms."),
        robot: Optional[Path] = RobotOpt,
        as_json: bool = typer.Option(False, "--json", help="Print the summary as JSON."),
        max_rows: float = MaxRowsOpt) -> None:
    """Plan a program and sample its joint stream; write it with -o."""
    from scaractl.pipeline import run_program

    if output is not None:
        check_output(output, program, robot)
    arm = load_robot(robot)
    prog = load_program(program, arm)
    result = run_program(prog, arm, parse_profile(profile), parse_cycle(cycle), output,
                         progress=None if as_json else err, max_rows=max_rows)
    summary = result.summary()
    if as_json:
        out.print_json(json.dumps(summary))
        return
    out.print(summary_table(summary))
    print_notes(result.trajectory)
    if output is not None:
        out.print(f"wrote {summary['samples']} rows to {output}")


@app.command(context_settings={"allow_interspersed_args": True})
@reports_errors
def compare(args: list[str] = typer.Argument(..., metavar="PROFILE_A [vs] PROFILE_B [...] [PROGRAM]",
                                             help="Two or more profiles, then optionally a program "
                                                  "(default: the paper's Table 2 scenario)."),
            cycle: Optional[list[str]] = typer.Option(
                None, "--cycle", help="Cycle time(s): repeat, or comma-separate (2ms,4ms,20ms)."),
            robot: Optional[Path] = RobotOpt,
            as_json: bool = typer.Option(False, "--json", help="Print the runs as JSON.")) -> None:
    """Compare speed profiles on one program: jerk, acceleration, speed and time, per cycle."""
    from scaractl.compare import compare_profiles

    profiles, program = parse_compare_args(args)
    cycles = [parse_cycle(c) for text in cycle or () for c in text.split(",") if c.strip()]
    arm = load_robot(robot)
    prog = load_program(program, arm) if program is not None else None
    report = compare_profiles(profiles, prog, arm, cycles or None)
    if as_json:
        out.print_json(json.dumps(report.as_json()))
        return
    for table in comparison_tables(report):
        out.print(table)


def parse_compare_args(args: list[str]) -> tuple[list[str], Path | None]:
    """``trapezoid vs quintic [PROGRAM]`` -> (profiles, program)."""
    words = [a for a in args if a.lower() != "vs"]
    program = None
    if words and words[-1].lower() not in PROFILES:
        program = Path(words.pop())
    unknown = [w for w in words if w.lower() not in PROFILES]
    if unknown:
        raise ScaraError(f"compare: {unknown[0]!r} is not a profile (expected "
                         f"{', '.join(PROFILES)}; a program comes last)")
    profiles = list(dict.fromkeys(w.lower() for w in words))
    if len(profiles) < 2:
        raise ScaraError(f"compare needs two or more different profiles, got {len(profiles)}: "
                         "e.g. scaractl compare trapezoid vs quintic")
    return profiles, program


def comparison_tables(report) -> list[Table]:
    """The path table, each figure with its change against the first profile beneath it,
    and the joint table."""
    path = Table(title=f"{report.program}: {' vs '.join(report.profiles)}", title_justify="left",
                 caption=f"beneath a figure: its change against {report.profiles[0]} at the "
                         "same cycle time", caption_justify="left", box=box.SIMPLE_HEAD)
    for name in ("profile", "cycle\n[ms]", "duration\n[s]", "path jerk\nsampled\n[mm/s^3]",
                 "path jerk\nanalytic\n[mm/s^3]", "TCP jerk\n\n[mm/s^3]", "path\naccel\n[mm/s^2]",
                 "path\nspeed\n[mm/s]"):
        path.add_column(escape(name), justify="left" if name == "profile" else "right",
                        min_width=9 if name == "profile" else None)
    joint_tables = []
    for what, suffix in (("jerk", "/s^3"), ("speed", "/s")):
        table = Table(title=f"joint {what} peaks" + (" (third difference of the samples / Ts^3)"
                                                     if what == "jerk" else ""),
                      title_justify="left", box=box.SIMPLE_HEAD)
        table.add_column("profile", min_width=9)
        table.add_column("cycle\n[ms]", justify="right")
        for name, unit in zip(JOINTS, JOINT_UNITS):
            table.add_column(escape(f"{name}\n[{unit}{suffix}]"), justify="right")
        joint_tables.append(table)
    for run in report.runs:
        change = run["change_vs_first_pct"] if run["profile"] != report.profiles[0] else {}

        def cell(key, spec=".4g"):
            text = _num(run[key], spec)
            return text if change.get(key) is None else f"{text}\n[dim]{change[key]:+.1f} %[/dim]"

        ms = f"{run['cycle_s'] * 1e3:g}"
        path.add_row(run["profile"], ms, cell("duration_s", ".3f"), cell("path_jerk_peak"),
                     cell("path_jerk_peak_analytic"), cell("tcp_jerk_peak"),
                     f"{run['path_accel_peak']:.4g}", f"{run['path_speed_peak']:.4g}")
        for table, key in zip(joint_tables, ("joint_jerk_peak", "joint_speed_peak")):
            table.add_row(run["profile"], ms, *(f"{v:.4g}" for v in run[key]))
    return [path, *joint_tables]


@app.command()
@reports_errors
def view(program: Path = typer.Argument(..., help="Program file (.scr)."),
         compare_: Optional[str] = typer.Option(None, "--compare", metavar="A,B",
                                                help="Overlay these profiles (the first drives the arm)."),
         save: Optional[Path] = typer.Option(None, "--save", help="Write the recording to FILE.rrd."),
         web: bool = typer.Option(False, "--web", help="Serve the web viewer on localhost."),
         port: int = typer.Option(9090, "--port", help="Web viewer port (with --web)."),
         profile: Optional[str] = typer.Option(None, "--profile", help="trapezoid | quintic | scurve"),
         cycle: Optional[str] = typer.Option(None, "--cycle", help="Interpolation period, e.g. 2ms."),
         robot: Optional[Path] = RobotOpt) -> None:
    """Show a program in Rerun: the arm moving, its path, joints and profiles in time.

    With a display the native viewer opens; with none the recording is saved (PROGRAM.rrd
    unless --save names a file) and the command says how to open it.
    """
    from scaractl import viewer
    from scaractl.export import atomic_path
    from scaractl.trajectory import build

    arm = load_robot(robot)
    prog = load_program(program, arm)
    if compare_ is not None:
        profiles = [parse_profile(p.strip()) for p in compare_.split(",") if p.strip()]
        if not profiles:
            raise ScaraError("--compare: expected profiles such as trapezoid,quintic")
    else:
        profiles = [parse_profile(profile) or None]
    dt = parse_cycle(cycle)
    trajectories = {}
    for p in dict.fromkeys(profiles):
        traj = build(prog, arm, p, dt)
        trajectories[traj.profile] = traj
    target = save
    if target is None and not web and not viewer.has_display():
        target = Path(program.with_suffix(".rrd").name)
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
        address, rows = viewer.serve_web(trajectories, port, grpc_port=port + 1)
        out.print(f"serving the web viewer at {address}  (Ctrl-C to stop)", soft_wrap=True)
        _wait_for_interrupt()
    elif target is None:
        viewer.spawn(trajectories)


def _wait_for_interrupt() -> None:
    import time

    try:
        while True:
            time.sleep(3600)
    except KeyboardInterrupt:
        out.print("stopped")


@app.command()
@reports_errors
def bench(cycles: int = typer.Option(1_000_000, "--cycles", min=1000,
                                     help="Output cycles per case (the paper used 10 000 000)."),
          case: Optional[list[str]] = typer.Option(None, "--case",
                                                   help="Run only these cases (repeat)."),
          write: Optional[str] = typer.Option(None, "--write", metavar="FORMAT",
                                              help="Also write each stream: npz | parquet | csv."),
          repeat: int = typer.Option(3, "--repeat", min=1,
                                     help="Timed runs per case; the medians are reported."),
          as_json: bool = typer.Option(False, "--json", help="Print the results as JSON."),
          toppra: bool = typer.Option(False, "--toppra",
                                      help="Also our durations against TOPP-RA's time optimum "
                                           "on five paths (pip install toppra).")) -> None:
    """Cost per output cycle of the whole pipeline, the paper's Table 1 cases and more."""
    from scaractl.bench import CASES, run_bench, toppra_table

    cases = [c.lower() for c in case] if case else list(CASES)
    unknown = [c for c in cases if c not in CASES]
    if unknown:
        raise ScaraError(f"--case {unknown[0]!r}: expected one of {', '.join(CASES)}")
    if write is not None and write.lower().lstrip(".") not in ("npz", "parquet", "csv"):
        raise ScaraError(f"--write {write!r}: expected npz, parquet or csv")
    fmt = write.lower().lstrip(".") if write else None
    if as_json:
        out.print_json(json.dumps(run_bench(cycles, cases, fmt, repeat, toppra=toppra)))
        return
    with err.status("benchmarking") as status:
        report = run_bench(cycles, cases, fmt, repeat, toppra=toppra,
                           progress=lambda name: status.update(f"benchmarking: {name}"))
    out.print(bench_table(report))
    if report.get("online"):
        o = report["online"]
        j = o["realtime_2ms"]
        out.print(f"online interpolator (serve): {o['ns_per_cycle']:.0f} ns per row over {o['rows']} "
                  f"rows, {o['append_ms']:.2f} ms per append ({o['statements']} statements); "
                  f"real-time pacing at 2 ms: jitter max {j['max_ms']:.3f} ms, mean "
                  f"{j['mean_ms']:.3f} ms over {j['cycles']} cycles", soft_wrap=True)
    if report.get("toppra"):
        out.print(toppra_table(report["toppra"]))


def bench_table(report: dict) -> Table:
    m, base = report["machine"], report["baseline"]["ruckig_update_ns_per_cycle"]
    table = Table(title=f"scaractl bench: {report['cycles']} cycles per case\n{m['processor']}, "
                        f"{m['cores']} cores, Python {m['python']}", title_justify="left",
                  caption=f"baseline, same run: ruckig update() for 1 axis, {base:.0f} ns/cycle. "
                          f"ns per cycle = (plan + sample) / cycles, medians of {report['repeat']} "
                          "runs after a warm-up; parse not included",
                  caption_justify="left", box=box.SIMPLE_HEAD)
    written = any(c["write_s"] is not None for c in report["cases"])
    names = ["case", "moves", "cycle\n[ms]", "parse\n[s]", "plan\n[s]", "sample\n+ IK [s]",
             "ns per\ncycle", "vs\nruckig", "paper\n[ns]", "peak\nRSS [MB]"]
    if written:
        names.insert(6, "write\n[s]")
    for name in names:
        table.add_column(escape(name), justify="left" if name == "case" else "right",
                         min_width=6 if name == "case" else None)
    for c in report["cases"]:
        row = [c["name"], str(c["segments"]), f"{c['cycle_s'] * 1e3:.3f}", f"{c['parse_s']:.2f}",
               f"{c['plan_s']:.2f}", f"{c['sample_s']:.2f}", f"{c['ns_per_cycle']:.0f}",
               f"{c['vs_ruckig']:.2f}",
               "" if c["paper_ns_per_cycle"] is None else f"{c['paper_ns_per_cycle']:.0f}",
               f"{c['peak_rss_mb']:.0f}"]
        if written:
            row.insert(6, f"{c['write_s']:.2f}")
        table.add_row(*row)
    return table


@app.command("serve")
@reports_errors
def serve_cmd(host: str = typer.Option("127.0.0.1", "--host", help="Address to listen on."),
              port: int = typer.Option(8765, "--port", help="Port to listen on."),
              robot: Optional[Path] = RobotOpt,
              realtime: bool = typer.Option(False, "--realtime",
                                            help="One row per cycle of wall time."),
              token: Optional[str] = typer.Option(None, "--token", envvar="SCARACTL_TOKEN",
                                                  help="Clients must send it (required off loopback)."),
              cycle: str = typer.Option("2ms", "--cycle", help="Interpolation period.")) -> None:
    """Online control over WebSocket: queue moves, change the feed, pause, resume, abort."""
    import asyncio

    from scaractl.serve import serve_forever

    arm = load_robot(robot)
    dt = parse_cycle(cycle)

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
             payload: Optional[float] = typer.Option(None, "--payload", help="Payload on the "
                                                     "tool, in kg (default: the robot file's)."),
             tol: str = typer.Option("50um,10um", "--tol", help="Settling tolerances of the TCP."),
             cycle: Optional[str] = typer.Option(None, "--cycle", help="Interpolation period, e.g. 1ms."),
             step: str = typer.Option("0.5ms", "--step", help="Simulation step."),
             tail: str = typer.Option("3s", "--tail", help="Simulated time after the motion."),
             robot: Optional[Path] = RobotOpt,
             output: Optional[Path] = typer.Option(None, "-o", "--output", help="Write the "
                                                   "simulated series: .csv, .npz or .parquet."),
             save: Optional[Path] = typer.Option(None, "--save", help="Write the runs as a "
                                                 "Rerun recording, FILE.rrd."),
             as_json: bool = typer.Option(False, "--json", help="Print the runs as JSON.")) -> None:
    """The arm's physics in MuJoCo: servos on flexible joints follow the stream; vibration,
    settling, tracking error and torque, per profile."""
    from scaractl.dynamics import load_dynamics
    from scaractl.lang.units import TIME
    from scaractl.simulate import require_mujoco, write_series
    from scaractl.simulate_report import simulate_tables
    from scaractl.simulate_study import parse_band, parse_quantity, parse_tolerances, \
        simulate_program

    if profile is not None and compare_ is not None:
        raise ScaraError("simulate: give --profile or --compare, not both")
    if f_res is not None and sweep_f is not None:
        raise ScaraError("simulate: give --f-res or --sweep-f, not both")
    profiles = ([parse_profile(p.strip()) for p in compare_.split(",") if p.strip()]
                if compare_ is not None else [parse_profile(profile)] if profile else None)
    if compare_ is not None and not profiles:
        raise ScaraError("--compare: expected profiles such as trapezoid,quintic,scurve")
    options = {"tolerances_um": parse_tolerances(tol), "cycle": parse_cycle(cycle),
               "step": parse_quantity(step, "--step", TIME, 1e-5, 0.01, "s"),
               "tail": parse_quantity(tail, "--tail", TIME, 0.0, 60.0, "s"),
               "resonances": parse_band(sweep_f) if sweep_f else (f_res,) if f_res is not None
               else None}
    require_mujoco()
    if save is not None and save.suffix != ".rrd":
        raise ScaraError(f"--save {save}: a recording file ends in .rrd")
    for target in (output, save):
        if target is not None:
            check_output(target, program, robot)
    arm = load_robot(robot)
    dyn = load_dynamics(robot, arm)
    if payload is not None:
        dyn = dyn.with_payload(payload)
    prog = load_program(program, arm)
    with contextlib.ExitStack() as stack:
        status = None if as_json else stack.enter_context(err.status("simulating"))
        report = simulate_program(prog, arm, dyn, profiles, equal_time=equal_time,
                                  match_jerk=match_jerk, **options,
                                  progress=None if status is None else lambda done, total:
                                  status.update(f"simulating: run {done} of {total}"))
    if output is not None:
        rows = write_series(report.series, output)
    if save is not None:
        from scaractl import simulate_viewer
        from scaractl.export import atomic_path

        with atomic_path(save) as tmp:
            steps = simulate_viewer.save(report, tmp)
    if as_json:
        out.print_json(json.dumps(report.as_json()))
        return
    for item in simulate_tables(report):
        out.print(item, soft_wrap=isinstance(item, str))
    if output is not None:
        out.print(f"wrote {rows} rows ({len(report.runs)} runs) to {output}")
    if save is not None:
        out.print(f"wrote {save}: {steps} steps ({len(report.runs)} runs); open it with "
                  f"`rerun {save}`", soft_wrap=True)


#: How many notes ``check`` and ``run`` show in full (``--json`` lists them all).
NOTES_SHOWN = 10


def print_notes(traj) -> None:
    """The planner's notes on stderr, as the compiler's diagnostics (the first
    :data:`NOTES_SHOWN` in full, then how many of each kind follow)."""
    notes = traj.notes
    for note in notes[:NOTES_SHOWN]:
        err.print(note.render(traj.program.path, traj.program.source), markup=False,
                  soft_wrap=True)
    rest = notes[NOTES_SHOWN:]
    if rest:
        counts = {}
        for note in rest:
            counts[note.code] = counts.get(note.code, 0) + 1
        err.print(f"... and {len(rest)} more notes (" + ", ".join(
            f"{n} {code}" for code, n in counts.items()) + "; --json lists them all)")


def summary_table(summary: dict) -> Table:
    table = Table(title=f"{summary['program']}  ({summary['profile']}, cycle "
                        f"{summary['cycle_s'] * 1e3:g} ms)", title_justify="left")
    table.add_column("quantity")
    table.add_column("value", justify="right")
    rows = [("moves", f"{summary['moves']}"), ("segments (path pieces)", f"{summary['segments']}"),
            ("duration [s]", f"{summary['duration_s']:.4f}"), ("samples", f"{summary['samples']}"),
            ("path speed peak [mm/s]", f"{summary['path_speed_peak']:.4f}"),
            ("path acceleration peak [mm/s^2]", f"{summary['path_accel_peak']:.4f}"),
            ("path jerk peak, analytic [mm/s^3]", _num(summary["path_jerk_peak_analytic"])),
            ("path jerk peak, sampled [mm/s^3]", f"{summary['path_jerk_peak']:.4f}"),
            ("TCP jerk peak, sampled [mm/s^3]", f"{summary['tcp_jerk_peak']:.4f}")]
    for name, unit, value in zip(JOINTS, JOINT_UNITS, summary["joint_speed_peak"]):
        rows.append((f"{name} speed peak [{unit}/s]", f"{value:.3f}"))
    for name, unit, value in zip(JOINTS, JOINT_UNITS, summary["joint_jerk_peak"]):
        rows.append((f"{name} jerk peak, sampled [{unit}/s^3]", f"{value:.1f}"))
    for name, value in rows:
        table.add_row(escape(name), value)
    return table


def _num(value, spec: str = ".4f") -> str:
    return "unbounded" if value is None else format(value, spec)


def main() -> None:  # pragma: no cover - the console script
    from scaractl.allocator import keep_large_blocks_in_heap

    keep_large_blocks_in_heap()
    app()


if __name__ == "__main__":  # pragma: no cover
    main()
