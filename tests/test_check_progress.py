"""`check`'s progress bar on long programs: drawn on a terminal only, never in --json output
or on a pipe; the library tells its phases through compile_program's ``progress``."""

import io

from rich.console import Console
from typer.testing import CliRunner

from scaractl.cli.main import app
from scaractl.lang import compile_program
from scaractl.cli.render import PhaseProgress

runner = CliRunner()


def program(moves: int) -> str:
    return "".join(f"MOVL ({250 + k % 40}, {k % 30}, 50, 0)\n" for k in range(moves))


def test_compile_tells_its_phases():
    seen = []
    compile_program(program(4500), progress=lambda *p: seen.append(p))
    parsing = [p for p in seen if p[0] == "parsing"]
    expanding = [p for p in seen if p[0] == "expanding"]
    assert parsing == [("parsing", 2000, 4500), ("parsing", 4000, 4500), ("parsing", 4500, 4500)]
    assert expanding == [("expanding", k, 4500) for k in (0, 2000, 4000, 4500)]
    assert seen == parsing + expanding


def drawn(text: str, terminal: bool, least: int) -> str:
    file = io.StringIO()
    console = Console(file=file, force_terminal=terminal, width=100)
    with PhaseProgress(console, least) as bar:
        compile_program(text, progress=bar)
        bar.phase("planning")
    return file.getvalue()


def test_the_bar_is_drawn_on_a_terminal_for_long_programs_only():
    long_program = program(3000)
    shown = drawn(long_program, terminal=True, least=2500)
    assert "parsing" in shown and "expanding" in shown and "planning" in shown
    assert drawn(long_program, terminal=False, least=2500) == ""     # a pipe
    assert drawn(long_program, terminal=True, least=5000) == ""      # not long enough


def test_check_draws_the_bar_on_a_terminal_only_and_never_in_json(tmp_path, monkeypatch):
    import scaractl.cli.main
    import scaractl.cli.render

    path = tmp_path / "long.scr"
    path.write_text(program(300))
    monkeypatch.setattr(scaractl.cli.render, "PROGRESS_LINES", 200)
    result = runner.invoke(app, ["check", str(path)])     # standard error is no terminal
    assert result.exit_code == 0, result.output
    assert "parsing" not in result.output
    terminal = io.StringIO()
    monkeypatch.setattr(scaractl.cli.main, "err", Console(file=terminal, force_terminal=True))
    for args, bar in ((["check", str(path), "--json"], False), (["check", str(path)], True)):
        terminal.seek(0)
        terminal.truncate()
        result = runner.invoke(app, args)
        assert result.exit_code == 0, result.output
        assert "block by block" not in result.output
        assert ("block by block" in terminal.getvalue()) is bar
