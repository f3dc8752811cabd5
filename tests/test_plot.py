"""``scaractl plot``: the picture read back (its size, the curves drawn, each profile's
colour) for every shipped program, PNG, SVG and HTML, and with --compare."""

from __future__ import annotations

import os
import re
import sys
from pathlib import Path

import numpy as np
import pytest
from typer.testing import CliRunner

from scaractl.cli.main import app

pytest.importorskip("matplotlib")

from scaractl.output.plot import COLOURS, FORMATS, SIZE  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
SHIPPED = sorted((ROOT / "programs").glob("*.scr"))
runner = CliRunner()
#: Plots are drawn at this period: the picture is the same, the stream ten times shorter.
FAST = "20ms"


def _plot(program: Path, out: Path, *options: str):
    result = runner.invoke(app, ["plot", str(program), "-o", str(out), "--cycle", FAST, *options])
    assert result.exit_code == 0, result.output
    assert out.exists() and f"wrote {out}" in result.output
    return result


def _pixels(path: Path) -> np.ndarray:
    from PIL import Image

    with Image.open(path) as image:
        assert image.size == SIZE
        return np.asarray(image.convert("RGB"), dtype=int)


def _share(rgb: np.ndarray, colour: str) -> float:
    """The share of the pixels within a small distance of ``colour`` (#rrggbb)."""
    want = np.array([int(colour[k:k + 2], 16) for k in (1, 3, 5)])
    return float(np.mean(np.abs(rgb - want).sum(axis=-1) < 40))


def test_compare_png_is_1600x900_and_draws_each_profile_in_its_colour(tmp_path):
    out = tmp_path / "pick.png"
    result = _plot(ROOT / "programs/pick_12.scr", out, "--compare", "trapezoid,quintic")
    assert "trapezoid" in result.output and "quintic" in result.output
    rgb = _pixels(out)
    red, blue = _share(rgb, COLOURS["trapezoid"]), _share(rgb, COLOURS["quintic"])
    assert red > 0.002 and blue > 0.002            # both profiles' curves are drawn
    left = rgb[:, : SIZE[0] // 2]                  # the speed, acceleration, jerk panels
    assert _share(left, COLOURS["trapezoid"]) > 0.002 and _share(left, COLOURS["quintic"]) > 0.002
    # one profile alone: its colour, and none of the other's
    single = tmp_path / "quintic.png"
    _plot(ROOT / "programs/pick_12.scr", single, "--profile", "quintic")
    rgb = _pixels(single)
    assert _share(rgb, COLOURS["quintic"]) > 0.002 and _share(rgb, COLOURS["trapezoid"]) == 0.0


@pytest.mark.parametrize("index", range(len(SHIPPED)), ids=[p.stem for p in SHIPPED])
def test_every_shipped_program_plots(tmp_path, index):
    """Each shipped program in one of the formats, in turn (all three: the slow test)."""
    _check(tmp_path, SHIPPED[index], FORMATS[index % len(FORMATS)])


if os.environ.get("SCARACTL_PLOT_ALL"):   # on request, as the sweeps' larger counts: 42 pictures
    @pytest.mark.slow
    @pytest.mark.parametrize("fmt", FORMATS)
    @pytest.mark.parametrize("program", SHIPPED, ids=[p.stem for p in SHIPPED])
    def test_every_shipped_program_plots_in_every_format(tmp_path, program, fmt):
        _check(tmp_path, program, fmt, "--compare", "trapezoid,quintic,scurve")


def _check(tmp_path: Path, program: Path, fmt: str, *options: str) -> None:
    out = tmp_path / f"{program.stem}.{fmt}"
    _plot(program, out, *options)
    if fmt == "png":
        assert _share(_pixels(out), COLOURS["quintic"]) > 0.001
        return
    text = out.read_text(encoding="utf-8")
    if fmt == "html":
        assert text.startswith("<!DOCTYPE html>") and program.name in text
        assert "<?xml" not in text
    assert f'width="{SIZE[0]}" height="{SIZE[1]}"' in text
    drawn = re.findall(r'stroke: ?(#[0-9a-f]{6})', text)
    assert drawn.count(COLOURS["quintic"]) >= 4            # speed, accel, jerk, path, joints
    assert len(re.findall(r"<path ", text)) > 20


def test_svg_and_html_compare_and_the_errors(tmp_path):
    out = tmp_path / "dispense.html"             # its corner at E is noted (TCP acceleration)
    _plot(ROOT / "programs/glue_dispense.scr", out, "--compare", "trapezoid,quintic")
    text = out.read_text(encoding="utf-8")
    assert COLOURS["trapezoid"] in text and COLOURS["quintic"] in text
    assert "notes:" in text                       # the notes marked on the path, in the legend
    bad = runner.invoke(app, ["plot", str(ROOT / "programs/glue_bead.scr"), "-o",
                              str(tmp_path / "x.jpg")])
    assert bad.exit_code != 0 and ".png, .svg, .html" in bad.output
    assert "Traceback" not in bad.output and not (tmp_path / "x.jpg").exists()


def test_the_command_line_does_not_import_matplotlib_at_start_up():
    import subprocess

    code = "import sys, scaractl.cli.main; print('matplotlib' in sys.modules)"
    shown = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert shown.stdout.strip() == "False", shown.stderr
