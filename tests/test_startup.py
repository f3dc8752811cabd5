"""The command line loads only what a command uses (docs/cli.md, "Start-up"): `--version`,
`--help`, shell completion and `check` of a small program import none of the heavy
libraries. Counted by the modules loaded, not timed."""

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

HEAVY = ("scipy", "pyarrow", "rerun", "mujoco", "websockets", "ezdxf", "toppra", "matplotlib",
         "numba", "pydantic")
PROGRAM = "MOVJ (300, 0, 50, 0)\nMOVL (300, 100, 50, 0)\n"

# Runs the console script's main() in this process, then lists the top-level packages loaded.
PROBE = """
import json, sys
sys.argv = ["scaractl", *json.loads(sys.argv[1])]
from scaractl.cli.main import main
try:
    main()
except SystemExit:
    pass
print("MODULES=" + json.dumps(sorted({m.split(".")[0] for m in sys.modules})))
"""


def loaded(args, tmp_path, **env):
    result = subprocess.run([sys.executable, "-c", PROBE, json.dumps(args)], cwd=tmp_path,
                            capture_output=True, text=True, env={**os.environ, **env},
                            timeout=120)
    line = [x for x in result.stdout.splitlines() if x.startswith("MODULES=")]
    assert line, result.stdout + result.stderr
    return set(json.loads(line[-1].removeprefix("MODULES="))), result.stdout


@pytest.mark.parametrize("args", [["--version"], ["--help"], ["run", "--help"],
                                  ["check", "two.scr"]])
def test_commands_load_no_heavy_library(args, tmp_path):
    (tmp_path / "two.scr").write_text(PROGRAM)
    modules, out = loaded(args, tmp_path)
    assert not modules & set(HEAVY), sorted(modules & set(HEAVY))
    if args == ["check", "two.scr"]:
        assert "ok: 2 moves" in out


def test_completion_loads_no_heavy_library(tmp_path):
    modules, out = loaded([], tmp_path, _SCARACTL_COMPLETE="complete_bash",
                          COMP_WORDS="scaractl run x.scr --profile q", COMP_CWORD="4")
    assert "quintic" in out
    assert not modules & set(HEAVY), sorted(modules & set(HEAVY))


def test_version_loads_not_even_the_language(tmp_path):
    modules, _ = loaded(["--version"], tmp_path)
    assert "numpy" not in modules and "lark" not in modules


def test_the_parser_tables_are_cached(tmp_path):
    """The LALR tables are built once into the cache directory, then loaded."""
    (tmp_path / "two.scr").write_text(PROGRAM)
    cache = tmp_path / "cache"
    for _ in range(2):
        loaded(["check", "two.scr"], tmp_path, SCARACTL_CACHE_DIR=str(cache))
    assert len(list(cache.glob("lalr-*.cache"))) == 1


def test_an_unwritable_cache_directory_only_costs_time(tmp_path):
    (tmp_path / "two.scr").write_text(PROGRAM)
    blocked = tmp_path / "file"
    blocked.write_text("")          # a file where the directory should be
    _, out = loaded(["check", "two.scr"], tmp_path, SCARACTL_CACHE_DIR=str(blocked / "x"))
    assert "ok: 2 moves" in out
