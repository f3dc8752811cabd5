"""The benchmark: the paper's Table 1 cases, cost per output cycle, peak memory.

Each case is a generated program with the paper's ratio of segments to cycles (Table 1:
20 986 joint moves, 1 178 lines, 326 splines in 1e7 cycles), plus arcs and zone-blended
lines. A case's program is planned once at the default cycle; its cycle time is then set so
that the stream has the requested number of cycles (the cost of a row does not depend on the
cycle; the plan depends on it only at junctions where the curvature steps, which these cases
do not have). Each case runs in a fresh process, so its peak memory
(the process's peak resident set) is its own. In the same run the machine's baseline is
measured: ruckig's per-cycle ``update()`` for one axis, called from Python.

With ``toppra`` (``scaractl bench --toppra``) the report also sets our durations beside the
time-optimal references (:mod:`scaractl.bench.optimum`).
"""

from __future__ import annotations

import multiprocessing
import platform
import resource
import statistics
import sys
import tempfile
import time
from collections.abc import Callable
from dataclasses import asdict, dataclass
from pathlib import Path
from queue import Empty

import numpy as np

from scaractl.errors import ScaraError

#: The paper's Table 1: segments in 1e7 cycles, and its ns per cycle on an ARM board.
PAPER = {"joint": (20_986, 4_510.0), "line": (1_178, 35_526.0), "spline": (326, 246_873.0)}
#: Segments per 1e7 cycles of the cases the paper did not run: as many as its lines, and a
#: dispensing raster of short moves (20 mm passes 0.5 mm apart, 90 deg corners at ZONE 2).
EXTRA = {"arc": 1_178, "blend": 1_178, "raster": 57_500}
CASES = ("joint", "line", "spline", "arc", "blend", "raster")
#: Every case ``--case`` takes by default: the stream cases and the parse-only case
#: (:func:`parse_bench`).
ALL_CASES = (*CASES, "parse")
#: Cases run only when asked for (``--case million``: long programs, :func:`long_bench`).
OPT_IN = ("million",)
#: The million case's program lengths [moves], each run in a fresh process.
LONG_MOVES = (100_000, 1_000_000)
#: The parse case's program: lines per output cycle of the other cases (1e6 cycles, the
#: default: 100 000 lines), at least PARSE_MIN_LINES; the grammar alone, its baseline, reads
#: the first PARSE_BASELINE_LINES of them (its cost per line does not depend on the length).
PARSE_LINES_PER_CYCLE = 0.1
PARSE_MIN_LINES = 2_000
PARSE_BASELINE_LINES = 20_000
#: Passes of the raster case's field (600 passes 0.5 mm apart, all within reach): longer
#: rasters go over it again.
RASTER_PASSES = 600
#: Cycles of the warm-up run before each measured one.
WARM_CYCLES = 200_000


def _walk(k: int) -> tuple[float, float]:
    """The k-th point of a smooth walk in front of the base, 240 to 340 mm out [mm]."""
    angle = np.radians(55.0 * np.sin(0.3 * k))
    r = 290.0 + 50.0 * np.sin(0.7 * k)
    return float(r * np.cos(angle)), float(r * np.sin(angle))


def program_text(case: str, segments: int) -> str:
    """A generated program of ``segments`` moves of kind ``case``."""
    head = ["CYCLE 2 ms", "ACCEL 200", "DECEL 200", "JERK 2000", "SPEED 80"]
    lines: list[str] = []
    if case == "joint":
        head = ["CYCLE 2 ms", "JSPEED 40 %"]
        for k in range(segments):
            j1 = 40.0 * np.sin(0.7 * k)
            lines.append(f"MOVJ J({j1:.3f}, {60 + 25 * np.cos(0.9 * k):.3f}, "
                         f"{20 + 10 * np.sin(0.3 * k):.3f}, {30 * np.cos(0.5 * k):.3f})")
        return "\n".join(head + lines) + "\n"
    head.append("START (290, 0, 50, 0)")
    if case in ("line", "blend"):
        if case == "blend":
            head.append("ZONE 5")
        for k in range(segments):
            x, y = _walk(k + 1)
            lines.append(f"MOVL ({x:.3f}, {y:.3f}, {50 + 20 * np.sin(k):.3f}, {20 * np.cos(k):.3f})")
    elif case == "arc":
        # a circle of radius 40 mm about (340, 0) in half circles: tangent at every junction
        for k in range(segments):
            side, end = (1, 380) if k % 2 == 0 else (-1, 300)
            lines.append(f"MOVC (340, {40 * side}, 50, 0) ({end}, 0, 50, 0)")
    elif case == "raster":
        head = ["CYCLE 2 ms", "ACCEL 500", "DECEL 500", "SPEED 100", "ZONE 2",
                "START (250, -40, 50, 0)"]
        x, y = 250.0, -40.0
        for k in range(segments):      # a pass along x, then a step along y, and so on; a
            if k % 2 == 0:             # field of RASTER_PASSES passes, then the next over it
                x = 270.0 if x == 250.0 else 250.0
            else:
                y = -40.0 if (k // 2 + 1) % RASTER_PASSES == 0 else y + 0.5
            lines.append(f"MOVL ({x:.3f}, {y:.3f}, 50, 0)")
    elif case == "spline":
        for k in range(segments):
            pts = [_walk(4 * k + i + 1) for i in range(4)]
            lines.append("SPLINE " + " ".join(f"({x:.3f}, {y:.3f}, {50 + 10 * i}, 0)"
                                              for i, (x, y) in enumerate(pts)))
    else:
        raise ValueError(f"unknown bench case {case!r}")
    return "\n".join(head + lines) + "\n"


def cam_program_text(lines: int) -> str:
    """A CAM program of ``lines`` lines, as a path generator writes them: MOVL along a smooth
    walk, coordinates of 3 decimals; every 20th move with a feed (``V=``), every 50th also a
    zone, every 10th a comment after it; a comment line every 100 lines, a blank line every
    500."""
    out = ["; generated path", "CYCLE 2 ms", "SPEED 100", "ZONE 0.5", "START (290, 0, 50, 0)"]
    k = 0
    while len(out) < lines:
        n = len(out)
        if n % 500 == 0:
            out.append("")
            continue
        if n % 100 == 0:
            out.append(f"; pass {n // 100}")
            continue
        x, y = _walk(0.01 * k)
        line = f"MOVL ({x:.3f}, {y:.3f}, {50 + 5 * np.sin(0.002 * k):.3f}, {np.cos(0.001 * k):.3f})"
        if k % 20 == 0:
            line += f" V={80 + k % 7 * 10}" + (" ZONE=0.2" if k % 50 == 0 else "")
        if k % 10 == 5:
            line += "  ; tool on"
        out.append(line)
        k += 1
    return "\n".join(out[:max(lines, 1)]) + "\n"


def parse_bench(lines: int) -> dict:
    """The parse-only case: ``parse()`` (text -> AST) of :func:`cam_program_text`'s program
    in lines per second of CPU time, beside the grammar alone (``parse(plain=False)``, the
    parser before plain lines were read without it) on the first PARSE_BASELINE_LINES lines,
    in the same run; and the whole compile (parse and expansion to checked moves)."""
    from scaractl.lang import compile_program
    from scaractl.lang.parser import parse

    text = cam_program_text(lines)
    base = "\n".join(text.split("\n")[:min(lines, PARSE_BASELINE_LINES)]) + "\n"
    warm = cam_program_text(200)
    parse(warm), parse(warm, plain=False), compile_program(warm)   # grammar, patterns, imports
    start = time.process_time()
    ast = parse(text)
    parse_s = time.process_time() - start
    start = time.process_time()
    parse(base, plain=False)
    base_s = time.process_time() - start
    start = time.process_time()
    program = compile_program(text, path="<bench parse>")
    compile_s = time.process_time() - start
    base_lines = base.count("\n")
    return {"name": "parse", "cycles": 0, "segments": len(program.moves), "lines": lines,
            "statements": len(ast.statements), "parse_s": parse_s,
            "lines_per_s": lines / parse_s, "ns_per_cycle": None, "ns_per_line": 1e9 * parse_s / lines,
            "baseline_lines": base_lines, "baseline_grammar_lines_per_s": base_lines / base_s,
            "vs_grammar": (lines / parse_s) / (base_lines / base_s), "compile_s": compile_s,
            "expand_us_per_line": 1e6 * max(compile_s - parse_s, 0.0) / lines,
            "clock": "CPU time of this process (time.process_time)"}


def parse_lines_for(cycles: int) -> int:
    return max(PARSE_MIN_LINES, round(PARSE_LINES_PER_CYCLE * cycles))


@dataclass(frozen=True)
class CaseResult:
    name: str
    cycles: int
    segments: int            # moves of the program
    cycle_s: float           # the cycle time that gives ``cycles`` [s]
    parse_s: float           # text -> checked moves (the Lark grammar and semantics) [s]
    plan_s: float            # moves -> path pieces, reach checks, speed plan [s]
    sample_s: float          # the stream: profile, path, IK, limit checks [s]
    write_s: float | None    # writing the stream (``write`` format), or None
    ns_per_cycle: float      # (plan + sample) / cycles [ns]
    peak_rss_mb: float       # the case process's peak resident memory [MB]
    paper_ns_per_cycle: float | None


def segments_for(case: str, cycles: int) -> int:
    per_1e7 = PAPER[case][0] if case in PAPER else EXTRA[case]
    return max(1, round(per_1e7 * cycles / 1e7))


def run_case(case: str, cycles: int, write: str | None = None, repeat: int = 3,
             warm: bool = True) -> CaseResult:
    """Run one case in this process: a warm-up run, then ``repeat`` timed runs of planning
    and sampling (the medians are reported), then, with ``write``, one written run."""
    from dataclasses import replace

    from scaractl.output.export import write_stream
    from scaractl.lang import compile_program
    from scaractl.lang.grammar import grammar
    from scaractl.motion.sampler import Sampler
    from scaractl.motion.planned import build

    segments = segments_for(case, cycles)
    text = program_text(case, segments)
    grammar()                                   # built once per process, not per program
    if warm:    # a short run first: imports, first calls, the allocator's heap (steady state)
        run_case(case, min(cycles, WARM_CYCLES), repeat=1, warm=False)
    start = time.perf_counter()
    program = compile_program(text, path=f"<bench {case}>")
    parse_s = time.perf_counter() - start
    plans, samples = [], []
    for _ in range(max(1, repeat)):
        start = time.perf_counter()
        traj = build(program)
        plans.append(time.perf_counter() - start)
        traj = replace(traj, cycle=traj.duration / max(cycles - 1, 1))
        start = time.perf_counter()
        sampler = Sampler(traj, max_rows=None)
        rows = sum(len(chunk) for chunk in sampler)
        samples.append(time.perf_counter() - start)
    plan_s, sample_s = statistics.median(plans), statistics.median(samples)
    write_s = None
    if write is not None:
        with tempfile.TemporaryDirectory() as tmp:
            start = time.perf_counter()
            write_stream((c.columns for c in Sampler(traj, max_rows=None)), Path(tmp) / f"bench.{write}",
                         rows=sampler.count)
            write_s = time.perf_counter() - start - sample_s
    peak = peak_rss_mb()
    return CaseResult(case, rows, len(program.moves), traj.cycle, parse_s, plan_s, sample_s,
                      write_s, 1e9 * (plan_s + sample_s) / rows, peak,
                      PAPER[case][1] if case in PAPER else None)


def peak_rss_mb() -> float:
    """This process's peak resident memory [MB]: Linux's VmHWM, which starts again at an exec;
    elsewhere ``ru_maxrss`` (which on Linux a forked child keeps from its parent: a process
    started from a large one would report the parent's size)."""
    try:
        with open("/proc/self/status", encoding="ascii") as status:
            for line in status:
                if line.startswith("VmHWM:"):
                    return int(line.split()[1]) / 1024.0                  # kB
    except OSError:
        pass
    scale = 1024.0 if sys.platform.startswith("linux") else 1024.0 * 1024.0   # kB / bytes
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / scale


def long_program_text(moves: int) -> str:
    """The million case's program: ``moves`` short MOVLs (0.6 mm apart, on a circle of
    60 mm with a zigzag of 0.3 mm) at SPEED 200, ACCEL 2000, ZONE 0.5: two notes a move
    (a reduced zone, a lowered speed), a corner path between every two."""
    lines = ["SPEED 200", "ACCEL 2000", "ZONE 0.5"]
    for i in range(moves):
        a = i * 0.01
        lines.append(f"MOVL ({250 + 60 * np.cos(a) + (i % 7) * 0.3:.3f}, "
                     f"{60 * np.sin(a):.3f}, 50, 0)")
    return "\n".join(lines) + "\n"


def long_run(moves: int, write: str | None = "npz") -> dict:
    """One program of :func:`long_program_text` run in this process as ``scaractl run`` runs
    it (block by block, :mod:`scaractl.pipeline.blocked`), its stream written as ``write`` (None: not
    written): CPU and wall time [s], per move [us], and the process's peak RSS [MB]."""
    from scaractl.kinematics.robot import default_robot
    from scaractl.pipeline.run import run_text

    robot = default_robot()
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "long.scr"
        path.write_text(long_program_text(moves))
        cpu, wall = time.process_time(), time.perf_counter()
        result = run_text(path.read_text(), robot, str(path),
                          output=Path(tmp) / f"long.{write}" if write else None)
        cpu, wall = time.process_time() - cpu, time.perf_counter() - wall
    summary = result.summary()
    return {"moves": moves, "rows": summary["samples"], "blocked": type(result).__name__ ==
            "BlockedRun", "write": write, "cpu_s": cpu, "wall_s": wall,
            "cpu_us_per_move": 1e6 * cpu / moves, "wall_us_per_move": 1e6 * wall / moves,
            "notes": sum(summary["note_counts"].values()),
            "peak_rss_mb": peak_rss_mb()}


def long_bench(moves=None, write: str | None = "npz") -> dict:
    """The million case: :func:`long_run` at each length of ``moves`` (default
    :data:`LONG_MOVES`), each in a fresh process; ``per_move_ratio``: the longest's CPU time
    per move over the shortest's."""
    runs = [_isolated(f"million ({n} moves)", long_run, n, write) for n in moves or LONG_MOVES]
    return {"name": "million", "ns_per_cycle": None, "write": write, "runs": runs,
            "per_move_ratio": runs[-1]["cpu_us_per_move"] / runs[0]["cpu_us_per_move"]}


def _call(function, args, queue) -> None:
    from scaractl.allocator import collect_cycles_less, keep_large_blocks_in_heap

    keep_large_blocks_in_heap()     # as the command line does
    collect_cycles_less()
    try:
        queue.put(("ok", function(*args)))
    except BaseException as error:          # reported in the parent
        queue.put(("error", f"{type(error).__name__}: {error}"))


def _isolated(what: str, function, *args):
    """``function(*args)`` in a fresh process (its own peak memory); ``what``: its name in
    the error if it fails."""
    ctx = multiprocessing.get_context("spawn")
    queue = ctx.Queue()
    proc = ctx.Process(target=_call, args=(function, args, queue))
    proc.start()
    return _reported(what, proc, queue)


def _reported(what: str, proc, queue):
    """What the process of ``what`` put on ``queue``; an error if it failed or ended without
    a word (killed: out of memory, a signal)."""
    while True:
        try:
            status, payload = queue.get(timeout=0.5)
            break
        except Empty:
            if not proc.is_alive() and queue.empty():
                proc.join()
                raise ScaraError(f"bench {what}: its process ended with exit code "
                                 f"{proc.exitcode} before reporting (out of memory or "
                                 f"killed?)") from None
    proc.join()
    if status != "ok":
        raise ScaraError(f"bench {what} failed: {payload}")
    return payload


def _case(case: str, cycles: int, write: str | None, repeat: int) -> dict:
    return asdict(run_case(case, cycles, write, repeat))


def run_isolated(case: str, cycles: int, write: str | None = None, repeat: int = 3) -> CaseResult:
    """Run one case in a fresh process (its own peak memory)."""
    return CaseResult(**_isolated(f"case {case}", _case, case, cycles, write, repeat))


def ruckig_baseline(cycles: int = 200_000) -> float:
    """ns per ``Ruckig.update()`` of one axis, called from Python, over ``cycles`` calls."""
    import ruckig

    otg = ruckig.Ruckig(1, 0.002)
    inp, out = ruckig.InputParameter(1), ruckig.OutputParameter(1)
    inp.max_velocity, inp.max_acceleration, inp.max_jerk = [80.0], [200.0], [2000.0]
    done = 0
    start = time.perf_counter()
    while done < cycles:
        inp.current_position, inp.current_velocity, inp.current_acceleration = [0.0], [0.0], [0.0]
        inp.target_position = [300.0 if done % 2 == 0 else 0.0]
        while done < cycles and otg.update(inp, out) == ruckig.Result.Working:
            out.pass_to_input(inp)
            done += 1
        otg.reset()
        done += 1
    return 1e9 * (time.perf_counter() - start) / cycles


#: Queue lengths [moves] at which the online case measures the cost of an append.
APPEND_QUEUES = (100, 1_000, 10_000)


def append_move(k: int) -> str:
    """The ``k``-th move of the online case: a MOVL of 10 to 60 mm in a 40 x 200 mm field."""
    return (f"MOVL ({260 + 40 * ((k * 7) % 11) / 11:.3f}, "
            f"{-100 + 200 * ((k * 5) % 13) / 13:.3f}, 50, 0)")


def append_cost(queues=APPEND_QUEUES, appends: int = 21) -> list[dict]:
    """The online case: the cost of appending one MOVL (with ZONE 2 corners) to a queue of
    each length in ``queues`` [moves] while the stream goes on (10 rows between appends):
    the median of ``appends`` appends, wall and CPU time [ms]."""
    from scaractl.kinematics.robot import default_robot
    from scaractl.online.session import MAX_APPEND, OnlineSession

    robot, out = default_robot(), []
    for queue in queues:
        session = OnlineSession(robot, 0.002)
        session.append("SPEED 200\nACCEL 2000\nZONE 2\nSTART (290, 0, 50, 0)")
        for first in range(0, queue, MAX_APPEND // 2):
            session.append("\n".join(append_move(k) for k in
                                     range(first, min(queue, first + MAX_APPEND // 2))))
        session.take(50)
        wall, cpu = [], []
        for k in range(queue, queue + appends):
            w, c = time.perf_counter(), time.process_time()
            session.append(append_move(k))
            wall.append(time.perf_counter() - w)
            cpu.append(time.process_time() - c)
            session.take(10)
        out.append({"queue_moves": queue, "appends": appends,
                     "ms_per_append": 1e3 * float(np.median(wall)),
                     "cpu_ms_per_append": 1e3 * float(np.median(cpu))})
    return out


def online_bench(cycles: int = 200_000, jitter_cycles: int = 1_000,
                 queues=None) -> dict:
    """The online interpolator (``scaractl serve``'s): ns per row of its stream for a line
    program appended statement by statement, the cost of one append, and the lateness of
    real-time pacing at 2 ms over ``jitter_cycles`` cycles (no clients); the cost of an
    append at each queue length of ``queues`` (:func:`append_cost`; by default
    :data:`APPEND_QUEUES`, 100 and 300 moves for fewer than 100 000 cycles)."""
    import asyncio

    from scaractl.kinematics.robot import default_robot
    from scaractl.online.session import OnlineSession
    from scaractl.online.server import Server

    robot = default_robot()
    text = program_text("line", segments_for("line", cycles)).splitlines()[1:]   # no CYCLE
    session = OnlineSession(robot, 0.002)
    start = time.perf_counter()
    for line in text:
        session.append(line)
    append_ms = 1e3 * (time.perf_counter() - start) / len(text)
    rows, start = 0, time.perf_counter()
    while (chunk := session.take(100)) is not None:
        rows += len(chunk)
    ns = 1e9 * (time.perf_counter() - start) / rows

    async def paced() -> dict:
        server = Server(OnlineSession(robot, 0.002), realtime=True)
        server.session.append("START (290, 0, 50, 0)\nMOVL (290, 100, 50, 0) V=50")
        task = asyncio.create_task(server.run_stream())
        while server.jitter.count < jitter_cycles:
            await asyncio.sleep(0.05)
        task.cancel()
        return server.jitter.as_json()

    moves = max(10, min(2000, cycles // 100))
    if queues is None:
        queues = APPEND_QUEUES if cycles >= 100_000 else (100, 300)
    return {"rows": rows, "statements": len(text), "ns_per_cycle": ns,
            "append_ms": append_ms, "append": append_cost(queues),
            "realtime_2ms": asyncio.run(paced()),
            "large_append": {"default": asyncio.run(under_append(robot, moves, False)),
                             "realtime_2ms": asyncio.run(under_append(robot, moves, True))}}


def large_append_text(moves: int, line_bytes: int = 500) -> str:
    """A program of ``moves`` short lines, each padded with a comment to ``line_bytes``
    (2000 moves: 1 MB, the largest message the server takes)."""
    lines = ["SPEED 200", "ACCEL 3000"]
    for k in range(moves):
        line = f"MOVL ({250 + (k % 2) * 20}, {(k % 3) * 10}, 50, 0) # "
        lines.append(line + "x" * max(0, line_bytes - len(line)))
    return "\n".join(lines)


async def under_append(robot, moves: int, realtime: bool) -> dict:
    """``scaractl serve``'s loop while one append of ``moves`` moves (about 500 bytes each)
    is planned: the worst and mean lateness of a 1 ms timer on the loop [ms] and, in real
    time, of the stream's cycles [ms]; how long the append took [s]."""
    import asyncio

    from scaractl.online import worker
    from scaractl.online.session import OnlineSession
    from scaractl.online.server import Jitter, Server

    loop = asyncio.get_running_loop()
    await loop.run_in_executor(None, worker.pool)
    server = Server(OnlineSession(robot, 0.002), realtime=realtime)
    stream = asyncio.create_task(server.run_stream())
    late: list[float] = []
    planning = True

    async def probe() -> None:
        while planning:
            due = time.perf_counter() + 1e-3
            await asyncio.sleep(1e-3)
            late.append(time.perf_counter() - due)

    await asyncio.sleep(0.2)
    server.jitter = Jitter()
    task = asyncio.create_task(probe())
    text = large_append_text(moves)
    start = time.perf_counter()
    await server._planned("append", {"text": text})
    append_s = time.perf_counter() - start
    planning = False
    await task
    stream.cancel()
    out = {"moves": moves, "bytes": len(text), "append_s": append_s,
           "loop_worst_ms": 1e3 * max(late), "loop_mean_ms": 1e3 * sum(late) / len(late)}
    if realtime:
        out["jitter"] = server.jitter.as_json()
    return out


def machine() -> dict:
    """What this machine is: CPU model, cores, Python, system."""
    import os

    model = platform.processor() or platform.machine()
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                model = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    return {"python": platform.python_version(), "machine": platform.machine(),
            "processor": model, "cores": os.cpu_count(),
            "system": f"{platform.system()} {platform.release()}"}


def simulate_bench(steps=(5e-4, 2.5e-4)) -> list[dict] | None:
    """``simulate``'s wall time per simulated second at each step
    (:func:`scaractl.physics.model.simulation_cost`); None without MuJoCo."""
    try:
        import mujoco  # noqa: F401
    except ImportError:
        return None
    from scaractl.physics.model import simulation_cost

    return [simulation_cost(step) for step in steps]


def run_bench(cycles: int, cases=CASES, write: str | None = None, repeat: int = 3,
              progress: Callable[[str], None] | None = None, include_online: bool = True,
              toppra: bool = False) -> dict:
    """The whole benchmark: every case, isolated, and the baseline; JSON-ready. With
    ``toppra``, also our durations against the time-optimal references
    (:func:`~scaractl.bench.optimum.toppra_bench`)."""
    if toppra:
        from scaractl.bench.topp import require_toppra

        require_toppra()                # before the long part: say now that it is missing
    results = []
    for case in cases:
        if progress:
            progress(case)
        if case == "parse":
            results.append(parse_bench(parse_lines_for(cycles)))
        elif case == "million":
            results.append(long_bench(write=write or "npz"))
        else:
            results.append(asdict(run_isolated(case, cycles, write, repeat)))
    baseline = ruckig_baseline(min(max(cycles, 50_000), 500_000))
    for r in results:
        r["baseline_ruckig_ns_per_cycle"] = baseline
        r["vs_ruckig"] = None if r["ns_per_cycle"] is None else r["ns_per_cycle"] / baseline
    online = online_bench(min(cycles, 200_000)) if include_online else None
    if toppra and progress:
        progress("TOPP-RA")
    simulate = simulate_bench() if include_online else None
    return {"machine": machine(), "cycles": cycles, "repeat": repeat, "online": online,
            "simulate": simulate,
            "baseline": {"ruckig_update_ns_per_cycle": baseline, "axes": 1},
            "cases": results, "toppra": _toppra_bench() if toppra else None}


def _toppra_bench() -> dict:
    from scaractl.bench.optimum import toppra_bench

    return toppra_bench()


if __name__ == "__main__":  # pragma: no cover
    print(run_bench(int(sys.argv[1]) if len(sys.argv) > 1 else 100_000))
