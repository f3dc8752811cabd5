"""The command line's tables (Rich), and printing them so that no number is ever cut.

Rich fits a table to the console and shortens cells that do not fit ("3.255e+…"); piped
output is 80 columns wide by default. :func:`show` prints piped tables as wide as they need
and lets cells fold onto a second line on a narrow terminal, so every digit is kept.
"""

from __future__ import annotations

import json

from rich import box
from rich.console import Console, Group
from rich.markup import escape
from rich.measure import Measurement
from rich.table import Table

from scaractl.bench.optimum import PROFILES
from scaractl.kinematics.robot import JOINT_UNITS, JOINTS
from scaractl.lang import Program


def show_json(console: Console, data) -> None:
    """``data`` as indented JSON on ``console``'s file, as it is (Rich's ``print_json``
    parses it again to colour it: minutes for the 100 000 diagnostics of a long program)."""
    console.file.write(json.dumps(data, indent=2, ensure_ascii=False) + "\n")
    console.file.flush()


def show(console: Console, renderable) -> None:
    """Print ``renderable`` (a table, text, or a ``Group`` of them) on ``console`` without
    cutting a cell: piped, as wide as it needs; on a terminal, cells fold (wrap) instead of
    ending in an ellipsis."""
    for table in renderable.renderables if isinstance(renderable, Group) else (renderable,):
        if isinstance(table, Table):
            for column in table.columns:
                column.overflow = "fold"
    if not console.is_terminal:
        needed = Measurement.get(console, console.options.update(width=100_000), renderable).maximum
        if needed > console.width:
            console = Console(file=console.file, width=needed, highlight=False,
                              color_system=None, soft_wrap=False)
    console.print(renderable)


def _target_text(pose) -> str:
    if pose is None:
        return ""
    values = ", ".join(f"{v:g}" for v in pose.values)
    literal = f"J({values})" if pose.is_joint else f"({values})"
    return f"{pose.name} {literal}" if pose.name else literal


def moves_table(program: Program) -> Table:
    """``check``'s list of the moves: a Cartesian move's feed in mm/s, a joint move's speed in
    % of the joints' (its own column), and with JUMPs their LIMZ and ARCH (as written; a
    missing ARCH is the default, 30 mm or the whole lift)."""
    jumps = any(m.kind in ("JUMP", "JUMP3") for m in program.moves)
    table = Table(title=f"{program.path or 'program'}", title_justify="left")
    columns = [("line", "right"), ("kind", "left"), ("target", "left"), ("feed [mm/s]", "right"),
               ("joint speed [%]", "right"), ("zone [mm]", "right")]
    if jumps:
        columns += [("LIMZ [mm]", "right"), ("ARCH [mm]", "right")]
    for name, justify in (*columns, ("profile", "left")):
        table.add_column(escape(name), justify=justify)
    for move in program.moves:
        feed = joint = ""
        if move.kind == "WAIT":
            wait = getattr(move, "wait_input", None)
            target = wait.describe() if wait else f"{move.duration:g} s"
        elif move.kind in ("MOVJ", "JUMP"):
            joint, target = f"{move.joint_speed * 100:g}", _target_text(move.target)
        else:
            feed = f"{move.feed:g}"
            target = "  ".join(_target_text(p) for p in move.targets)
        row = [str(move.line), move.kind, target, feed, joint,
               f"{move.zone:g}" if move.kind != "WAIT" else ""]
        if jumps:
            jump = move.kind in ("JUMP", "JUMP3")
            arch = ", ".join("default" if a is None else f"{a:g}" for a in move.arch) if jump else ""
            row += [f"{move.limz:g}" if jump else "", arch]
        table.add_row(*row, move.profile)
    return table


def output_events_table(timeline) -> Table:
    """``check``'s list of the digital outputs' switches, in time order."""
    table = Table(title="digital outputs", title_justify="left")
    for name, justify in (("line", "right"), ("output", "left"), ("state", "left"),
                          ("t [s]", "right"), ("s [mm]", "right"), ("where", "left"),
                          ("statement", "left")):
        table.add_column(escape(name), justify=justify)
    for e in timeline.events:
        table.add_row(str(e.line), f"do{e.output}", "ON" if e.state else "OFF", f"{e.time:.6f}",
                      "" if e.distance is None else f"{e.distance:.3f}", e.where, escape(e.text))
    return table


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


def bench_table(report: dict) -> Table:
    m, base = report["machine"], report["baseline"]["ruckig_update_ns_per_cycle"]
    table = Table(title=f"scaractl bench: {report['cycles']} cycles per case\n{m['processor']}, "
                        f"{m['cores']} cores, Python {m['python']}", title_justify="left",
                  caption=f"baseline, same run: ruckig update() for 1 axis, {base:.0f} ns/cycle. "
                          f"ns per cycle = (plan + sample) / cycles, medians of {report['repeat']} "
                          "runs after a warm-up; parse not included",
                  caption_justify="left", box=box.SIMPLE_HEAD)
    written = any(c.get("write_s") is not None for c in report["cases"])   # (parse: none)
    names = ["case", "moves", "cycle\n[ms]", "parse\n[s]", "plan\n[s]", "sample\n+ IK [s]",
             "ns per\ncycle", "vs\nruckig", "paper\n[ns]", "peak\nRSS [MB]"]
    if written:
        names.insert(6, "write\n[s]")
    for name in names:
        table.add_column(escape(name), justify="left" if name == "case" else "right",
                         min_width=6 if name == "case" else None)
    for c in report["cases"]:
        if c["name"] == "parse":
            continue   # parse_bench_table
        row = [c["name"], str(c["segments"]), f"{c['cycle_s'] * 1e3:.3f}", f"{c['parse_s']:.2f}",
               f"{c['plan_s']:.2f}", f"{c['sample_s']:.2f}", f"{c['ns_per_cycle']:.0f}",
               f"{c['vs_ruckig']:.2f}",
               "" if c["paper_ns_per_cycle"] is None else f"{c['paper_ns_per_cycle']:.0f}",
               f"{c['peak_rss_mb']:.0f}"]
        if written:
            row.insert(6, f"{c['write_s']:.2f}")
        table.add_row(*row)
    return table


def long_bench_table(report: dict) -> Table:
    """The million case: long programs run block by block, each length in a fresh process."""
    m = report["machine"]
    table = Table(title=f"million: a program of short MOVLs (ZONE 0.5) run and written block by "
                        f"block\n{m['processor']}, {m['cores']} cores, Python {m['python']}",
                  title_justify="left",
                  caption="CPU time of the process (compile, plan, sample, write); each length "
                          "in a fresh process, peak RSS its own",
                  caption_justify="left", box=box.SIMPLE_HEAD)
    for name in ("moves", "rows", "notes", "CPU [s]", "wall [s]", "CPU per\nmove [us]",
                 "peak\nRSS [MB]"):
        table.add_column(escape(name), justify="right")
    for c in report["cases"]:
        if c["name"] != "million":
            continue
        for r in c["runs"]:
            table.add_row(str(r["moves"]), str(r["rows"]), str(r["notes"]), f"{r['cpu_s']:.1f}",
                          f"{r['wall_s']:.1f}", f"{r['cpu_us_per_move']:.0f}",
                          f"{r['peak_rss_mb']:.0f}")
        table.add_row("", "", "", "", "", f"x{c['per_move_ratio']:.2f}", "")
    return table


def parse_bench_table(report: dict) -> Table:
    """The parse-only case: lines per second beside the grammar alone, measured in the same run."""
    table = Table(title="parse: text -> AST of a CAM program (MOVL lines, some options, comments, "
                        "blank lines)", title_justify="left",
                  caption="CPU time of the process. baseline, same run: the grammar alone "
                          "(Lark for every line, parse(plain=False)) on the program's first lines. "
                          "compile: parse and expansion to checked moves",
                  caption_justify="left", box=box.SIMPLE_HEAD)
    names = ["lines", "moves", "parse\n[s]", "lines/s", "baseline\nlines", "baseline\nlines/s",
             "vs\nbaseline", "compile\n[s]", "expand\n[us/line]"]
    for name in names:
        table.add_column(escape(name), justify="right")
    for c in report["cases"]:
        if c["name"] == "parse":
            table.add_row(str(c["lines"]), str(c["segments"]), f"{c['parse_s']:.2f}",
                          f"{c['lines_per_s']:.0f}", str(c["baseline_lines"]),
                          f"{c['baseline_grammar_lines_per_s']:.0f}", f"{c['vs_grammar']:.1f}x",
                          f"{c['compile_s']:.2f}", f"{c['expand_us_per_line']:.1f}")
    return table


def online_table(online: dict) -> Table:
    """The online case of ``scaractl bench``: the cost of an append at each queue length."""
    j = online["realtime_2ms"]
    table = Table(title="online: one MOVL appended", title_justify="left",
                  caption=f"scaractl serve's queue, the stream going on; median of "
                          f"{online['append'][0]['appends']} appends each. Stream: "
                          f"{online['ns_per_cycle']:.0f} ns per row over {online['rows']} rows, "
                          f"{online['append_ms']:.2f} ms per append ({online['statements']} "
                          f"statements); real-time pacing at 2 ms: jitter max {j['max_ms']:.3f} "
                          f"ms, mean {j['mean_ms']:.3f} ms over {j['cycles']} cycles",
                  caption_justify="left", box=box.SIMPLE_HEAD)
    for name in ("queue\n[moves]", "append\n[ms]", "append, CPU\n[ms]", "vs the\nshortest"):
        table.add_column(escape(name), justify="right")
    first = online["append"][0]["cpu_ms_per_append"]
    for a in online["append"]:
        table.add_row(str(a["queue_moves"]), f"{a['ms_per_append']:.2f}",
                      f"{a['cpu_ms_per_append']:.2f}", f"{a['cpu_ms_per_append'] / first:.2f}")
    return table


def summary_table(summary: dict) -> Table:
    table = Table(title=f"{summary['program']}  ({summary['profile']}, cycle "
                        f"{summary['cycle_s'] * 1e3:g} ms)", title_justify="left")
    table.add_column("quantity")
    table.add_column("value", justify="right")
    rows = [("moves", f"{summary['moves']}"), ("segments (path pieces)", f"{summary['segments']}"),
            ("duration [s]", f"{summary['duration_s']:.4f}"), ("samples", f"{summary['samples']}"),
            *([("input shaping adds [s] (stretches shaped)", f"{summary['shaping_extra_s']:.4f} "
                f"({summary['shaped_stretches']})")] if "shaping_extra_s" in summary else []),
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


#: A program of this many lines or more gets ``check``'s progress bar (some seconds of work).
PROGRESS_LINES = 20_000


class PhaseProgress:
    """``check``'s progress bar over a long program's phases: parsing [lines], expanding
    [statements], then planning (no count). Called as ``compile_program``'s ``progress``; it
    decides at the first call (parsing, the program's length known) whether to draw: only on
    a terminal and for programs of ``least`` lines or more. A context manager: the bar is
    gone when it ends."""

    def __init__(self, console: Console, least: int | None = None) -> None:
        self.console = console
        self.least = PROGRESS_LINES if least is None else least
        self.bar = None
        self.off = False
        self.tasks: dict[str, int] = {}

    def __call__(self, phase: str, done: int, total: int | None) -> None:
        if self.bar is None:
            if self.off or total is None or total < self.least or not self.console.is_terminal:
                self.off = True
                return
            from rich.progress import Progress

            self.bar = Progress(console=self.console, transient=True)
            self.bar.start()
        if phase not in self.tasks:
            for task in self.tasks.values():   # the phase before is done
                self.bar.update(task, completed=self.bar.tasks[task].total)
            self.tasks[phase] = self.bar.add_task(phase, total=total)
        self.bar.update(self.tasks[phase], completed=done)

    def phase(self, name: str) -> None:
        """A phase whose length is not known (planning): an indeterminate bar."""
        if self.bar is not None:
            self(name, 0, None)

    def __enter__(self) -> "PhaseProgress":
        return self

    def __exit__(self, *exc) -> None:
        if self.bar is not None:
            self.bar.stop()
            self.bar = None


def _place(row: dict, program: str | None) -> str:
    """A move's line, with its file where that is not the program's ("gripper.scr:6")."""
    from os.path import basename

    file = row["file"]
    return str(row["line"]) if file in (None, program) else f"{basename(file)}:{row['line']}"


#: How many moves and passes the timing tables list (``--json`` lists them all).
TIMING_SHOWN = 200


def timing_tables(timing: dict, program: str | None) -> list[Table | str]:
    """The timing of a run (:meth:`~scaractl.output.timing.Timing.as_json`): every move's
    start, duration, TCP peak speed and limit; then each loop's and call's passes (the cycle
    time per part) and every pass (the first :data:`TIMING_SHOWN` moves and passes, and a
    line that says how many more)."""
    count = len(timing["moves"]) + timing.get("moves_omitted", 0)
    moves = Table(title=f"timing: {count} moves, {timing['duration_s']:.3f} s",
                  title_justify="left", box=box.SIMPLE_HEAD)
    for name in ("#", "line", "kind", "start\n[s]", "duration\n[s]", "TCP peak\nspeed [mm/s]",
                 "limited by"):
        moves.add_column(escape(name), justify="left" if name in ("kind", "limited by")
                         else "right")
    for m in timing["moves"][:TIMING_SHOWN]:
        moves.add_row(str(m["index"]), _place(m, program), m["kind"], f"{m['start_s']:.3f}",
                      f"{m['duration_s']:.3f}", f"{m['peak_speed']:.1f}", escape(m["limit"]))
    tables = [moves, *_more(timing, "moves")]
    if timing["loops"]:
        loops = Table(title="passes of each loop and call (a loop around one part: the cycle "
                            "time per part)", title_justify="left", box=box.SIMPLE_HEAD)
        for name in ("loop", "where", "passes", "mean\n[s]", "least\n[s]", "most\n[s]"):
            loops.add_column(escape(name), justify="left" if name in ("loop", "where") else "right")
        for lp in timing["loops"]:
            loops.add_row(escape("  " * (lp["depth"] - 1) + lp["loop"]), lp["where"],
                          str(lp["passes"]), f"{lp['mean_s']:.3f}", f"{lp['min_s']:.3f}",
                          f"{lp['max_s']:.3f}")
        passes = Table(title="every pass", title_justify="left", box=box.SIMPLE_HEAD)
        for name in ("pass", "where", "moves", "start\n[s]", "duration\n[s]"):
            passes.add_column(escape(name), justify="left" if name in ("pass", "where") else "right")
        for p in timing["passes"][:TIMING_SHOWN]:
            passes.add_row(escape("  " * (p["depth"] - 1) + p["what"]), p["where"],
                           f"{p['first_move']}..{p['last_move']}", f"{p['start_s']:.3f}",
                           f"{p['duration_s']:.3f}")
        tables += [loops, passes, *_more(timing, "passes")]
    return tables


def _more(timing: dict, what: str) -> list[str]:
    """The line under the table of ``timing[what]`` cut at :data:`TIMING_SHOWN` rows (none if
    it was not): how many more, and how many of them ``--json`` lists (a long program's run
    lists the first ones, ``<what>_omitted``: the rest)."""
    rows, omitted = timing[what], timing.get(f"{what}_omitted", 0)
    rest = len(rows) + omitted - TIMING_SHOWN
    if rest <= 0:
        return []
    listed = f"--json lists the first {len(rows)}" if omitted else "--json lists them all"
    return [f"... and {rest} more {what} ({listed})"]


def compare_timing_table(report) -> Table | None:
    """``compare``'s moves side by side: per profile, each move's start, duration and what
    limited it (the first :data:`TIMING_SHOWN`), at the first cycle time; the loops' mean
    pass and the total beneath."""
    cycle = report.runs[0]["cycle_s"]
    runs = [r for r in report.runs if r["cycle_s"] == cycle and "timing" in r]
    if not runs:
        return None
    table = Table(title=f"timing per move at {cycle * 1e3:g} ms", title_justify="left",
                  box=box.SIMPLE_HEAD)
    table.add_column("#", justify="right")
    table.add_column("line", justify="right")
    table.add_column("kind")
    for r in runs:
        table.add_column(escape(f"{r['profile']}\nstart [s]"), justify="right")
        table.add_column(escape(f"{r['profile']}\nduration [s]"), justify="right")
        table.add_column(escape(f"{r['profile']}\nlimited by"))
    first = runs[0]["timing"]
    for k, m in enumerate(first["moves"][:TIMING_SHOWN]):
        cells = [str(k), _place(m, report.program), m["kind"]]
        for r in runs:
            o = r["timing"]["moves"][k]
            cells += [f"{o['start_s']:.3f}", f"{o['duration_s']:.3f}", escape(o["limit"])]
        table.add_row(*cells)
    table.add_section()
    if len(first["moves"]) > TIMING_SHOWN:
        table.add_row("...", "", f"{len(first['moves']) - TIMING_SHOWN} more (--json)")
    for k, lp in enumerate(first["loops"]):
        cells = [escape(f"{lp['loop']} ({lp['where']})"), "", "mean pass"]
        for r in runs:
            cells += ["", f"{r['timing']['loops'][k]['mean_s']:.3f}", ""]
        table.add_row(*cells)
    table.add_row("total", "", "", *(c for r in runs for c in
                                     ("", f"{r['timing']['duration_s']:.3f}", "")))
    return table


def toppra_table(report: dict):
    """The comparison with TOPP-RA (``report``: :func:`~scaractl.bench.optimum.toppra_bench`'s)."""
    table = Table(title=f"ours against TOPP-RA {report['toppra_version']} on the same paths; "
                        f"Cartesian limits {', '.join(report['limits'])}: only joint limits bind",
                  title_justify="left", caption=report["note"] + ". ratio = ours / TOPP-RA; peak v: "
                  "the highest path speed.", caption_justify="left", box=box.SIMPLE_HEAD,
                  padding=0, show_edge=False)
    names = ["path", "quintic\n[s]", "scurve\n[s]", "trapez.\n[s]", "TOPP-RA\n[s]",
             "ratio\nquintic", "ratio\nscurve", "ratio\ntrapez.", "peak v\nquintic\n[mm/s]",
             "peak v\nTOPP-RA\n[mm/s]"]
    for name in names:
        table.add_column(escape(name), justify="left" if name == "path" else "right")
    for c in report["paths"]:
        table.add_row(c["name"], *(f"{c['ours_s'][p]:.3f}" for p in PROFILES),
                      f"{c['toppra_s']:.3f}", *(f"{c['ratio'][p]:.2f}" for p in PROFILES),
                      f"{c['peak_speed_mm_s']['quintic']:.0f}",
                      f"{c['peak_speed_mm_s']['toppra']:.0f}")
    return table


def joint_table(report: dict):
    """The joint comparison (``report``: :func:`~scaractl.bench.optimum.joint_bench`'s), and
    below it, when the report has the bead, :func:`bead_table` (the two as a Rich ``Group``).
    Each case names its reference by a number, the caption says what each number is (a
    terminal's width for the table)."""
    refs = list(dict.fromkeys(c["reference"] for c in report["cases"]))
    table = Table(title="joint moves and a dispensing bead against ruckig's time-optimal "
                        "references, same limits",
                  title_justify="left",
                  caption="ours: the plan's duration. ratio = ours / reference. reference "
                  "(ruckig's: with the jerk limits for the quintic and the S-curve, without for "
                  "the trapezoid): " + "; ".join(f"[{k}] {r}" for k, r in enumerate(refs, 1))
                  + ".",
                  caption_justify="left", box=box.SIMPLE_HEAD, padding=0, show_edge=False)
    names = ["case", "quintic\n[s]", "scurve\n[s]", "trapez.\n[s]", "ref.\nquintic\n[s]",
             "ref.\nscurve\n[s]", "ref.\ntrapez.\n[s]", "ratio\nquintic", "ratio\nscurve",
             "ratio\ntrapez.", "reference"]
    for name in names:
        table.add_column(escape(name), justify="left" if name == "case" else "right")
    for c in report["cases"]:
        table.add_row(c["name"], *(f"{c['ours_s'][p]:.3f}" for p in PROFILES),
                      *(f"{c['reference_s'][p]:.3f}" for p in PROFILES),
                      *(f"{c['ratio'][p]:.2f}" for p in PROFILES),
                      escape(f"[{refs.index(c['reference']) + 1}]"))
    beads = [c for c in report["cases"] if c["name"] == "bead"]
    return Group(table, *map(bead_table, beads)) if beads else table


def bead_table(case: dict):
    """The dispensing bead's figures per profile (``case``:
    :func:`~scaractl.bench.optimum.bead_case`'s)."""
    share = f"{100 * case['at_feed']:.0f} %"
    table = Table(title=f"dispensing bead: {case['length_mm']:.1f} mm at SPEED "
                        f"{case['feed_mm_s']:g}, rows every {1e3 * case['cycle_s']:g} ms",
                  title_justify="left",
                  caption=f"ACCEL {case['accel_mm_s2']:g}, DECEL {case['decel_mm_s2']:g}, JERK "
                          f"{case['jerk_mm_s3']:g}. "
                          f"reference: ruckig's 1-D time optimum over the bead's length under its "
                          f"feed, ACCEL, DECEL and JERK (no jerk limit for the trapezoid): a lower "
                          f"bound, the path's curvature only adds limits. at feed: the share of "
                          f"the rows from start to stop at >= {share} of the feed. middle: s "
                          f"{case['middle_mm'][0]:g} to {case['middle_mm'][1]:.1f} mm (the half "
                          f"circles and the far line), its lowest speed and where.",
                  caption_justify="left", box=box.SIMPLE_HEAD, padding=0, show_edge=False)
    names = ["profile", "ours\n[s]", "ref.\n[s]", "ratio", "at feed\nours\n[%]",
             "at feed\nref.\n[%]", "middle\nmin v\n[mm/s]", "at s\n[mm]"]
    for name in names:
        table.add_column(escape(name), justify="left" if name == "profile" else "right")
    for p in PROFILES:
        table.add_row(p, f"{case['ours_s'][p]:.3f}", f"{case['reference_s'][p]:.3f}",
                      f"{case['ratio'][p]:.3f}", f"{100 * case['at_feed_share'][p]:.1f}",
                      f"{100 * case['reference_at_feed_share'][p]:.1f}",
                      f"{case['middle_min_speed_mm_s'][p]:.1f}",
                      f"{case['middle_min_at_mm'][p]:.1f}")
    return table
