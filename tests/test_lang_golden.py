"""Golden files: every shipped program parses to the expected moves.

Regenerate after a deliberate change with ``SCARACTL_UPDATE_GOLDEN=1 pytest tests/test_lang_golden.py``
and review the diff.
"""

import json
import os
from pathlib import Path

import pytest

from scaractl.lang import load_program

ROOT = Path(__file__).resolve().parents[1]
PROGRAMS = sorted((ROOT / "programs").glob("*.scr"))
GOLDEN = Path(__file__).parent / "golden"


def moves_of(path: Path) -> dict:
    program = load_program(path)
    return {
        "cycle_s": program.cycle,
        "start": {"frame": program.start.frame, "values": list(program.start.values)},
        "feed_changes": [{"time_s": c.time, "feed": c.feed, "line": c.span.line}
                         for c in program.feed_changes],
        "moves": [{
            "line": m.line, "kind": m.kind,
            "targets": [{"frame": p.frame, "values": list(p.values), "name": p.name} for p in m.targets],
            "feed": m.feed, "feed_is_modal": m.feed_is_modal, "joint_speed": m.joint_speed,
            "accel": m.accel, "decel": m.decel, "jerk": m.jerk, "zone": m.zone,
            "profile": m.profile, "hand": m.hand, "duration": m.duration,
            **({"tool": list(m.tool)} if any(m.tool) else {}),
            **({"limz": m.limz, "arch": list(m.arch)} if m.kind == "JUMP" else {}),
        } for m in program.moves],
    }


def test_programs_are_shipped():
    names = {p.name for p in PROGRAMS}
    assert {"paper_fig1.scr", "paper_fig7.scr", "paper_table2.scr", "pick_and_place.scr",
            "glue_dispense.scr"} <= names


@pytest.mark.parametrize("path", PROGRAMS, ids=lambda p: p.name)
def test_program_parses_to_its_golden_moves(path):
    golden = GOLDEN / (path.stem + ".json")
    got = moves_of(path)
    if os.environ.get("SCARACTL_UPDATE_GOLDEN"):
        golden.write_text(json.dumps(got, indent=1) + "\n")
    assert got == json.loads(golden.read_text())
