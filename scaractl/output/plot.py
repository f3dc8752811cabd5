"""``scaractl plot``: a picture of a run, PNG, SVG or HTML, without a viewer.

One figure of :data:`SIZE` pixels (a 1600x900 screen): on the left the TCP's speed,
acceleration and jerk along its path against time, every profile overlaid in its own colour
(:data:`COLOURS`); on the right the path seen from above, the start of each move marked with
its source line and each planner note where it applies (the moves of its line), and beneath
it each joint's speed as a share of its limit. The title names the program, each profile's
cycle time and the interpolation period. HTML is a page that embeds the SVG.

matplotlib is an extra (``pip install 'scaractl[plot]'``), imported only here.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from scaractl.errors import ScaraError
from scaractl.kinematics.robot import JOINT_UNITS, JOINTS
from scaractl.motion.pieces import Trajectory
from scaractl.motion.sampler import sample

#: The figure's size [px] and resolution [dots per inch].
SIZE = (1600, 900)
DPI = 100
#: Each profile's colour (matplotlib's tab10 red, blue, green: distinct for colour-blind
#: readers by lightness too).
COLOURS = {"trapezoid": "#d62728", "quintic": "#1f77b4", "scurve": "#2ca02c"}
#: Other profile names (mixed programs: "quintic+trapezoid") take these in turn.
MORE_COLOURS = ("#9467bd", "#ff7f0e", "#8c564b")
#: The joints' line styles in the joint panel (the colour stays the profile's).
JOINT_STYLES = ("-", "--", ":", "-.")
#: A PNG's palette: this many colours.
PNG_COLOURS = 256
#: The formats ``plot`` writes, by file extension.
FORMATS = ("png", "svg", "html")
#: A curve of more rows is drawn as the least and most of this many buckets (its peaks kept).
BUCKETS = 3000
#: At most this many moves are labelled with their line on the path.
LABELS = 60


class PlotError(ScaraError):
    """``plot`` cannot write its picture (no matplotlib, an unknown format)."""


@dataclass(frozen=True)
class Series:
    """The rows of one run that the figure draws: t [s]; x, y [mm]; the TCP's v [mm/s],
    a [mm/s^2], jerk [mm/s^3]; ``joint_use`` (N, 4): each joint's |speed| / its limit."""

    profile: str
    duration: float
    t: np.ndarray
    x: np.ndarray
    y: np.ndarray
    v: np.ndarray
    a: np.ndarray
    jerk: np.ndarray
    segment: np.ndarray
    joint_use: np.ndarray


def series(traj: Trajectory) -> Series:
    """The stream of ``traj`` sampled for the figure."""
    parts = {k: [] for k in ("t", "x", "y", "v", "a", "jerk", "segment")}
    use = []
    limit = np.asarray(traj.robot.joint_speed, dtype=float)
    for chunk in sample(traj):
        for k in parts:
            parts[k].append(chunk.columns[k])
        use.append(np.abs(chunk.joint_speed) / limit)
    cols = {k: np.concatenate(v) for k, v in parts.items()}
    return Series(traj.profile, traj.duration, cols["t"], cols["x"], cols["y"], cols["v"],
                  cols["a"], cols["jerk"], cols["segment"].astype(np.int64),
                  np.concatenate(use))


def plot_format(path: Path) -> str:
    """The picture's format from ``path``'s extension (:data:`FORMATS`)."""
    fmt = path.suffix.lower().lstrip(".")
    if fmt not in FORMATS:
        raise PlotError(f"-o {path}: plot writes {', '.join('.' + f for f in FORMATS)} "
                        f"(the format follows the extension), not {path.suffix or 'no extension'}")
    return fmt


def colour(profile: str, index: int) -> str:
    return COLOURS.get(profile, MORE_COLOURS[index % len(MORE_COLOURS)])


def envelope(t: np.ndarray, y: np.ndarray, buckets: int = BUCKETS):
    """``(t, y)`` to draw: as they are if short, else each of ``buckets`` runs of rows as its
    least and most value (the peaks stay, the picture looks the same)."""
    n = len(t)
    if n <= 2 * buckets:
        return t, y
    edges = np.linspace(0, n, buckets + 1).astype(np.int64)[:-1]
    lo, hi = np.minimum.reduceat(y, edges), np.maximum.reduceat(y, edges)
    return np.repeat(t[edges], 2), np.column_stack([lo, hi]).ravel()


def figure(runs: list[tuple[Trajectory, Series]], title: str):
    """The figure of ``runs`` (the first one's path and notes are drawn)."""
    try:
        from matplotlib.figure import Figure
    except ImportError:
        raise PlotError("plot needs matplotlib: pip install 'scaractl[plot]' "
                        "(or pip install matplotlib)") from None
    fig = Figure(figsize=(SIZE[0] / DPI, SIZE[1] / DPI), dpi=DPI, layout="constrained")
    grid = fig.add_gridspec(3, 2, width_ratios=(1.35, 1.0))
    axes = [fig.add_subplot(grid[k, 0]) for k in range(3)]
    for ax in axes[1:]:
        ax.sharex(axes[0])
    path_ax, joint_ax = fig.add_subplot(grid[:2, 1]), fig.add_subplot(grid[2, 1])
    quantities = (("v", "TCP speed [mm/s]"), ("a", "TCP acceleration [mm/s²]"),
                  ("jerk", "TCP jerk [mm/s³]"))
    for k, (traj, s) in enumerate(runs):
        c = colour(s.profile, k)
        label = f"{s.profile}: {s.duration:.3f} s"
        for ax, (key, _) in zip(axes, quantities):
            ax.plot(*envelope(s.t, getattr(s, key)), color=c, linewidth=1.0, label=label)
        for j, style in enumerate(JOINT_STYLES):
            joint_ax.plot(*envelope(s.t, 100.0 * s.joint_use[:, j]), color=c, linestyle=style,
                          linewidth=0.9)
    for ax, (_, name) in zip(axes, quantities):
        ax.set_ylabel(name)
        ax.grid(True, alpha=0.3)
    axes[0].legend(loc="upper right", fontsize=9)
    axes[-1].set_xlabel("t [s]")
    for ax in axes[:-1]:
        ax.tick_params(labelbottom=False)
    joint_ax.axhline(100.0, color="black", linewidth=0.8)
    joint_ax.set_ylim(0.0, 110.0)
    joint_ax.set_xlabel("t [s]")
    joint_ax.set_ylabel("joint speed / limit [%]")
    joint_ax.grid(True, alpha=0.3)
    joint_ax.legend([joint_ax.lines[j] for j in range(4)],
                    [f"{n} (limit {v:g} {u}/s)" for n, u, v in
                     zip(JOINTS, JOINT_UNITS, runs[0][0].robot.joint_speed)],
                    loc="upper right", fontsize=8, ncols=2)
    _path(path_ax, *runs[0])
    fig.suptitle(title, fontsize=13)
    return fig


def _path(ax, traj: Trajectory, s: Series) -> None:
    """The path from above: the TCP's x, y; each move's start labelled with its line; the
    notes marked on the moves of their line."""
    c = colour(s.profile, 0)
    ax.plot(s.x, s.y, color=c, linewidth=1.0)
    ax.set_aspect("equal", adjustable="datalim")
    ax.set_xlabel("x [mm]")
    ax.set_ylabel("y [mm]")
    ax.grid(True, alpha=0.3)
    ax.set_title(f"path from above ({s.profile}): moves by line, notes marked", fontsize=10)
    first = np.searchsorted(s.segment, np.arange(len(traj.program.moves)))
    first = np.minimum(first, len(s.t) - 1)
    seen: set[tuple] = set()
    for i, move in enumerate(traj.program.moves):
        where = (round(float(s.x[first[i]]), 1), round(float(s.y[first[i]]), 1), move.line)
        if move.kind == "WAIT" or where in seen or len(seen) >= LABELS:
            continue
        seen.add(where)
        ax.annotate(str(move.line), (s.x[first[i]], s.y[first[i]]), fontsize=7, color="0.25",
                    xytext=(3, 3), textcoords="offset points")
    lines = {}
    for note in traj.notes:
        if note.span is not None:
            lines.setdefault((id(note.span.source), note.span.line), note.code)
    marked = []
    for i, move in enumerate(traj.program.moves):
        code = lines.get((id(move.span.source) if move.span else None, move.line))
        rows = np.flatnonzero(s.segment == i) if code else ()
        if len(rows):
            mid = rows[len(rows) // 2]
            marked.append((s.x[mid], s.y[mid], code))
    if marked:
        xs, ys, codes = zip(*marked)
        ax.scatter(xs, ys, marker="x", color="black", s=30, zorder=3,
                   label=f"{len(marked)} notes: " + ", ".join(sorted(set(codes))))
        ax.legend(loc="best", fontsize=8)


def write_plot(runs: list[Trajectory], path: Path, title: str | None = None) -> dict:
    """Draw ``runs`` (one trajectory per profile) and write the picture to ``path`` (its
    format by extension, :data:`FORMATS`; atomically). Returns what was drawn: the
    ``size`` [px] and per profile its ``rows`` and ``duration_s``."""
    from scaractl.output.export import atomic_path

    fmt = plot_format(path)
    drawn = [(traj, series(traj)) for traj in runs]
    first = runs[0]
    title = title or (f"{first.program.path or 'program'}: "
                      + ", ".join(f"{s.profile} {s.duration:.3f} s" for _, s in drawn)
                      + f" (cycle time; Ts {first.cycle * 1e3:g} ms)")
    fig = figure(drawn, title)
    with atomic_path(path) as tmp:
        if fmt == "png":
            _png(fig, tmp)
        else:
            svg = _svg(fig)
            tmp.write_text(_html(title, svg) if fmt == "html" else svg, encoding="utf-8")
    return {"size": SIZE, "runs": {s.profile: {"rows": len(s.t), "duration_s": s.duration}
                                   for _, s in drawn}}


def _png(fig, path: Path) -> None:
    """The figure as a PNG of :data:`SIZE` pixels in :data:`PNG_COLOURS` colours (a third of
    the bytes of full colour, the lines and their edges alike)."""
    import io

    from PIL import Image             # (matplotlib's own dependency)

    raw = io.BytesIO()
    fig.savefig(raw, format="png", dpi=DPI)
    with Image.open(raw) as image:
        image.convert("RGB").quantize(PNG_COLOURS).save(path, format="png", optimize=True)


def _svg(fig) -> str:
    """The figure as SVG of :data:`SIZE` pixels (matplotlib writes points: 72 per inch), with
    no date in it (the same run gives the same file)."""
    import io

    import matplotlib

    text = io.StringIO()
    with matplotlib.rc_context({"svg.hashsalt": "scaractl"}):
        fig.savefig(text, format="svg", metadata={"Date": None})
    w, h = SIZE[0] * 72 // DPI, SIZE[1] * 72 // DPI
    return text.getvalue().replace(f'width="{w}pt" height="{h}pt"',
                                   f'width="{SIZE[0]}" height="{SIZE[1]}"', 1)


def _html(title: str, svg: str) -> str:
    """A page of its own around the SVG (the XML prologue dropped: it is inline)."""
    from html import escape

    body = svg[svg.index("<svg"):]
    return ("<!DOCTYPE html>\n<html lang=\"en\">\n<head>\n<meta charset=\"utf-8\">\n"
            f"<title>{escape(title)}</title>\n<style>body {{ margin: 0; background: #fff; }} "
            "svg { width: 100%; height: auto; max-width: 1600px; display: block; "
            "margin: auto; }</style>\n</head>\n<body>\n" + body + "</body>\n</html>\n")
