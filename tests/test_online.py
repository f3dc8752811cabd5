"""The online interpolator without the network: abort, pause, appends, errors."""

import numpy as np
import pytest

from scaractl.errors import ProgramError
from scaractl.kinematics.robot import default_robot
from scaractl.online import OnlineError, OnlineSession
from scaractl.stream import COLUMNS

LINE = "SPEED 40\nACCEL 100\nJERK 800\nSTART (250, -150, 50, 0)\nMOVL (250, 150, 50, 0)"


def drain(session, rows=None):
    rows = [] if rows is None else rows
    while (chunk := session.take(50)) is not None:
        rows.append(chunk.columns)
    return rows


def moving(rows_first):
    """A session on LINE that has sent its first ``rows_first`` rows; and those rows."""
    s = OnlineSession(default_robot())
    s.append(LINE)
    return s, [s.take(rows_first).columns]


def joined(rows):
    return {c: np.concatenate([r[c] for r in rows]) for c in COLUMNS}


def test_after_abort_new_moves_start_where_the_arm_stands():
    s, rows = moving(1000)
    s.abort()
    drain(s, rows)
    stop = joined(rows)
    assert abs(stop["v"][-1]) < 1e-9 and stop["y"][-1] < 150
    assert s.append("MOVL (300, 0, 80, 0)") == 1
    drain(s, rows)
    got = joined(rows)
    assert np.all(np.diff(got["t"]) > 0)
    assert np.abs(np.diff(got["x"])).max() < 40 * 0.002 * 1.01      # no jump in the path
    assert got["x"][-1] == pytest.approx(300) and got["z"][-1] == pytest.approx(80)


def test_moves_appended_while_paused_wait_for_resume():
    s, rows = moving(500)
    s.pause()
    drain(s, rows)
    s.append("MOVL (300, 150, 50, 0)")
    assert s.take(10) is None and s.state()["paused"]
    s.resume()
    drain(s, rows)
    got = joined(rows)
    assert got["x"][-1] == pytest.approx(300) and got["y"][-1] == pytest.approx(150)
    with pytest.raises(OnlineError, match="nothing to resume"):
        s.resume()


def test_errors_are_numbered_as_sent_and_change_nothing():
    s = OnlineSession(default_robot())
    s.append(LINE)
    before = s.state()["queued_moves"]
    with pytest.raises(ProgramError) as info:
        s.append("\nMOVL (250, 150, 80, 0)\nMOVL Q7")
    assert info.value.diagnostics[0].span.line == 3
    assert "unknown point 'Q7'" in info.value.diagnostics[0].message
    assert s.state()["queued_moves"] == before


def test_a_feed_sent_while_idle_applies_to_the_next_moves():
    s = OnlineSession(default_robot())
    s.append("START (250, -150, 50, 0)")
    s.feed(10.0)
    s.append("MOVL (250, -50, 50, 0)")
    got = joined(drain(s))
    assert got["v"].max() == pytest.approx(10.0)


def test_blank_lines_in_messages_are_harmless_to_holding_and_abort():
    s = OnlineSession(default_robot())
    s.append("\nSPEED 40\n\nSTART (250, -150, 50, 0)\n")
    held = s.hold(3)
    assert held.columns["y"].tolist() == [-150.0] * 3 and np.all(held.columns["v"] == 0)
    s.append("MOVL (250, 0, 50, 0)\n\n")
    rows = [s.take(200).columns]
    s.abort()
    drain(s, rows)
    assert s.append("\nMOVL (300, 0, 50, 0)") == 1
    got = joined(drain(s, rows))
    assert got["x"][-1] == pytest.approx(300)
