"""``scaractl simulate``'s Rich tables: the runs, the torques, the stops, the modes, the band."""

from __future__ import annotations

from rich import box
from rich.markup import escape
from rich.table import Table

from scaractl.kinematics.robot import JOINTS
from scaractl.physics.study import SimReport

TORQUE_UNITS = ("N m", "N m", "N", "N m")


def _fmt(value, spec: str = ".3f", none: str = "-") -> str:
    return none if value is None else format(value, spec)


def _f(run) -> str:
    return "file" if run["f_res_hz"] is None else f"{run['f_res_hz']:g}"


def _table(title: str, columns, caption: str | None = None) -> Table:
    table = Table(title=title, title_justify="left", caption=caption, caption_justify="left",
                  box=box.SIMPLE_HEAD)
    for k, name in enumerate(columns):
        table.add_column(escape(name), justify="left" if k == 0 else "right",
                         min_width=9 if k == 0 else None, no_wrap=k == 0)
    return table


def runs_table(report: SimReport) -> Table:
    tols = report.settings["tolerances_um"]
    first = report.profiles[0]
    scaled = report.settings["equal_time"]
    wall = sum(r["wall_s"] for r in report.runs)
    simulated = sum(r["simulated_s"] for r in report.runs)
    names = ["profile", "f_res\n[Hz]", *(["accel\nscale"] if scaled else []), "motion\n[s]",
             f"motion +\nsettling\n+-{tols[0]:g} um\n[s]", "residual\nvibration\n[um p-p]",
             "error at\nstop\n[um]", "tracking\nerror\nmax [mm]", "tracking\nerror\nRMS [mm]",
             "TCP\naccel\npeak\n[m/s^2]"]
    table = _table(
        f"{report.program}: simulated on {report.settings['robot']} "
        f"(step {report.settings['step_s'] * 1e3:g} ms)", names,
        caption=f"beneath a figure: its ratio to {first}'s at the same f_res ('file': the "
                "robot file's resonances). residual vibration: peak-to-peak of the TCP's "
                f"deviation after the final stop. {simulated:.3g} s simulated in "
                f"{wall:.3g} s of wall time")
    for run in report.runs:
        ratio = run["ratio_vs_first"] if run["profile"] != first else {}

        def cell(key, spec):
            text = _fmt(run[key], spec, "not\nsettled")
            return text if ratio.get(key) is None else f"{text}\n[dim]x{ratio[key]:.2f}[/dim]"

        table.add_row(run["profile"], _f(run), *([f"{run['accel_scale']:.3f}"] if scaled else []),
                      cell("duration_s", ".3f"), cell("settled_s", ".3f"),
                      cell("residual_vibration_um", ".1f"), f"{run['stop_error_um']:.1f}",
                      cell("tracking_error_max_mm", ".3f"), f"{run['tracking_error_rms_mm']:.3f}",
                      f"{run['tcp_accel_peak_mm_s2'] * 1e-3:.2f}")
    return table


def torque_table(report: SimReport) -> Table:
    table = _table("motor torque", ("profile", "f_res\n[Hz]", "joint\n[unit]", "peak,\nsimulated",
                                    "peak, rigid\ninverse\ndynamics", "rate, rigid\n[unit/s]"),
                   caption="rate: of the rigid inverse dynamics between setpoints; 'step': the "
                           "trapezoid's acceleration steps, so its rate is the step over one "
                           "cycle and scales with 1 / cycle")
    for run in report.runs:
        for k, (j, u) in enumerate(zip(JOINTS, TORQUE_UNITS)):
            rate = run["torque_rate_peak"][k]
            rate_text = f"{rate:.4g}"
            if run["torque_rate_is_step"] and rate > 0:
                rate_text = f"step ({rate_text})"
            table.add_row(run["profile"] if k == 0 else "", _f(run) if k == 0 else "",
                          f"{j} [{u}]", f"{run['torque_peak'][k]:.4g}",
                          f"{run['torque_rigid_peak'][k]:.4g}", rate_text,
                          end_section=k == 3)
    return table


def stops_table(report: SimReport) -> Table:
    tols = report.settings["tolerances_um"]
    table = _table("stops: the command at rest after motion",
                   ("profile", "f_res\n[Hz]", "line", "t\n[s]", "rest\n[s]", "error at\nstop [um]",
                    "residual\nvibration\n[um p-p]",
                    *(f"settling\n+-{t:g} um\n[s]" for t in tols)))
    for run in report.runs:
        for stop in run["stops"]:
            table.add_row(run["profile"], _f(run), str(stop["line"]), f"{stop['t_s']:.3f}",
                          f"{stop['rest_s']:.3f}", f"{stop['error_um']:.1f}",
                          f"{stop['residual_vibration_um']:.1f}",
                          *(_fmt(s, ".3f", "not settled") for s in stop["settling_s"]))
    return table


def modes_table(report: SimReport) -> Table:
    table = _table("modes of the servoed arm at the start pose", ("f_res\n[Hz]", "modes: frequency [Hz] (damping ratio)"))
    for f in dict.fromkeys(r["f_res_hz"] for r in report.runs):
        run = next(r for r in report.runs if r["f_res_hz"] == f)
        table.add_row(_f(run), "  ".join(f"{m['frequency_hz']:.1f} ({m['damping_ratio']:.3f})"
                                         for m in run["modes"]))
    return table


def sweep_table(report: SimReport) -> Table:
    sweep = report.sweep
    fs = sweep["f_res_hz"]
    table = _table(f"over f_res {fs[0]:g} to {fs[-1]:g} Hz ({len(fs)} resonances): min / median "
                   f"/ max", ("profile", "figure", "value", f"ratio to {report.profiles[0]}"))
    labels = {"duration_s": "motion [s]", "settled_s": "motion + settling [s]",
              "residual_vibration_um": "residual vibration [um]",
              "tracking_error_max_mm": "tracking error max [mm]"}

    def spread(s, spec):
        text = " / ".join(_fmt(s[k], spec) for k in ("min", "median", "max"))
        return text + (f" ({s['missing']} not settled)" if s["missing"] else "")

    for p, figures in sweep["profiles"].items():
        for key, label in labels.items():
            table.add_row(p, label, spread(figures[key], ".4g"), spread(figures[f"{key}_ratio"], ".3g"))
    return table


def verdict_lines(report: SimReport) -> list[str]:
    tol = report.settings["tolerances_um"][0]
    lines = []
    for v in report.verdict():
        where = "the robot file's resonances" if v["f_res_hz"] is None else f"f_res {v['f_res_hz']:g} Hz"
        first = v["settles_first"] or "none (no run settled)"
        lines.append(f"{where}: settles within +-{tol:g} um first: {first}; least residual "
                     f"vibration: {v['least_vibration']}")
    return lines


def simulate_tables(report: SimReport) -> list:
    """Everything ``simulate`` prints, in order (tables and lines)."""
    out = [runs_table(report), torque_table(report)]
    if report.sweep is None:
        out += [stops_table(report), modes_table(report)]
    else:
        out += [sweep_table(report)]
    if len(report.profiles) > 1:
        out += verdict_lines(report)
    return out
