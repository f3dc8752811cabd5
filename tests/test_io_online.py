"""Digital I/O online: WAIT DIN holds the arm at rest until a client's input event (or the
TIMEOUT: an error event to every client, the arm stays at rest); outputs in the rows."""

import json
import time

import numpy as np
import pytest
from websockets.sync.client import connect

from scaractl.kinematics.robot import default_robot
from scaractl.lang import compile_program
from scaractl.online.session import OnlineError, OnlineSession
from scaractl.motion.sampler import sample_all
from scaractl.motion.planned import build
from tests.test_serve import ask, server

ROBOT = default_robot()
PROGRAM = ("START (280, -120, 50, 0)\nMOVL (330, 60, 40, 10) V=80 DOUT(1, ON, 20 mm)\n"
           "WAIT DIN 3 ON{timeout}\nDOUT 2 ON\nMOVL (280, -120, 50, 0) V=80\n")


def drain(session, rows):
    while (chunk := session.take(400)) is not None:
        rows.append(chunk)


def joined(chunks):
    """The chunks' rows as columns; an output's column before it was used: OFF."""
    names = list(chunks[-1].columns)
    return {c: np.concatenate([ch.columns.get(c, np.zeros(len(ch), np.int8)) for ch in chunks])
            for c in names}


def offline(wait_s):
    text = PROGRAM.format(timeout="").replace("WAIT DIN 3 ON", f"WAIT {wait_s!r} s")
    return sample_all(build(compile_program("CYCLE 2 ms\n" + text)))


def test_the_arm_waits_at_rest_for_the_input_then_goes_on_as_offline():
    s = OnlineSession(ROBOT)
    s.append(PROGRAM.format(timeout=""))
    rows = []
    drain(s, rows)
    assert s.phase == "waiting"
    state = s.state()["waiting_for"]
    assert state["input"] == 3 and state["state"] == "on" and state["line"] == 3
    assert state["timeout_s"] is None and not state["timed_out"]
    assert abs(rows[-1].columns["v"][-1]) < 1e-2        # the last row before the move's end
    #                                                     (quintic at DECEL 1000: 2.7e-3 mm/s)
    held = [s.hold(50) for _ in range(3)]              # real-time pacing: standing rows
    assert not any(np.any(h.columns["v"]) for h in held)
    assert s.request("input", input=3, state=False) == {"resumes": False}   # not what it waits for
    assert s.request("input", input=4, state=True) == {"resumes": False}
    assert s.phase == "waiting"
    reply = s.request("input", input=3, state=True)
    assert reply["resumes"] and s.phase == "moving" and s.state()["waiting_for"] is None
    drain(s, rows)
    # the stream with the held rows in place is the offline run with WAIT of that duration
    stream = joined(_ordered(rows, held))
    off = offline(reply["waited_s"])
    assert len(stream["t"]) == len(off["t"])
    for c in ("t", "x", "y", "z", "phi", "v", "a", "j1", "j2", "do1", "do2"):
        assert np.abs(stream[c] - off[c]).max() <= 1e-9, c
    assert stream["do2"][-1] == 1 and stream["do1"].max() == 1 and stream["do1"][0] == 0


def _ordered(rows, held):
    """The rows as streamed: the rows up to the wait, the held ones, the rest."""
    first = [r for r in rows if r.columns["t"][-1] <= held[0].columns["t"][0]]
    rest = [r for r in rows if r.columns["t"][0] > held[-1].columns["t"][-1]]
    return first + held + rest


def test_an_input_already_there_does_not_stop_the_arm():
    s = OnlineSession(ROBOT)
    s.request("input", input=3, state=True)
    s.append(PROGRAM.format(timeout=" TIMEOUT 1 s"))
    rows = []
    drain(s, rows)
    assert s.phase == "idle"
    stream, off = joined(rows), offline(0.0)
    assert len(stream["t"]) == len(off["t"])
    assert np.abs(stream["x"] - off["x"]).max() <= 1e-9


def test_a_timeout_tells_the_clients_and_leaves_the_arm_at_rest():
    s = OnlineSession(ROBOT)
    clock = [100.0]
    s.clock = lambda: clock[0]
    s.append(PROGRAM.format(timeout=" TIMEOUT 2 s"))
    rows = []
    drain(s, rows)
    assert s.phase == "waiting" and not s.notices
    clock[0] += 1.0
    assert s.take(10) is None and not s.notices
    clock[0] += 1.5                                     # 2.5 s of wall time: paced stream
    assert s.take(10) is None
    (notice,) = s.notices
    assert "WAIT DIN 3 ON (line 3) timed out after 2 s" in notice
    assert s.state()["waiting_for"]["timed_out"] and s.phase == "waiting"
    standing = s.hold(20)
    assert np.ptp(standing.columns["x"]) == 0 and not np.any(standing.columns["v"])
    with pytest.raises(OnlineError, match="has timed out"):
        s.request("input", input=3, state=True)
    s.abort()                                           # drops the queue; the arm stands
    assert s.phase == "idle" and s.take(10) is None
    s.append("MOVL (300, 0, 60, 0) V=50")               # and takes new moves from there
    more = []
    drain(s, more)
    assert abs(more[0].columns["x"][0] - standing.columns["x"][-1]) < 1e-9
    assert abs(standing.columns["x"][0] - rows[-1].columns["x"][-1]) < 1e-6


def test_in_real_time_the_timeout_counts_the_held_rows():
    s = OnlineSession(ROBOT)
    s.clock = lambda: 0.0
    s.append(PROGRAM.format(timeout=" TIMEOUT 0.1 s"))
    drain(s, [])
    for _ in range(4):
        s.hold(10)                                      # 80 ms
    assert not s.notices
    s.hold(10)
    s.hold(1)
    assert len(s.notices) == 1


def test_over_the_network_the_input_event_resumes_and_a_timeout_is_an_error_event():
    with server() as url, connect(url) as ws, connect(url) as other:
        assert ask(ws, "hello")["ok"] and ask(other, "hello")["ok"]
        assert ask(ws, "append", text=PROGRAM.format(timeout=" TIMEOUT 30 s"))["ok"]
        assert ask(ws, "subscribe", window=1)["ok"]
        rows, names = _read(ws, lambda: ask(other, "state")["state"]["phase"] == "waiting")
        assert names[-2:] == ["do1", "do2"] and rows[-1][names.index("do1")] == 1
        assert rows[-1][names.index("do2")] == 0
        reply = ask(other, "input", input=3, state="on")
        assert reply["ok"] and reply["resumes"], reply
        rows2, names = _read(ws, lambda: ask(other, "state")["state"]["phase"] == "idle")
        assert rows2[-1][names.index("do2")] == 1
        bad = ask(other, "input", input="three", state="on")
        assert not bad["ok"] and "the input's number" in bad["error"]["message"]
        # a short timeout: every client gets the error event
        assert ask(ws, "append", text="WAIT DIN 5 ON TIMEOUT 0.2 s\nMOVL (300, 0, 60, 0)")["ok"]
        event = _event(ws, "error")
        assert event == _event(other, "error")
        assert "WAIT DIN 5 ON (line 6) timed out after 0.2 s" in event["message"]
        assert event["state"]["phase"] == "waiting" and event["state"]["waiting_for"]["timed_out"]


def _read(ws, done, limit=60):
    rows, names = [], None
    deadline = time.monotonic() + limit
    while time.monotonic() < deadline:
        try:
            msg = json.loads(ws.recv(timeout=0.3))
        except TimeoutError:
            if rows and done():
                return rows, names
            continue
        if msg.get("type") == "samples":
            rows += msg["rows"]
            names = msg["columns"]
            ws.send(json.dumps({"op": "ack", "id": "ack"}))
    raise AssertionError("the stream did not come to rest")


def _event(ws, kind, limit=30):
    deadline = time.monotonic() + limit
    while time.monotonic() < deadline:
        msg = json.loads(ws.recv(timeout=limit))
        if msg.get("type") == kind:
            return msg
        if msg.get("type") == "samples":
            ws.send(json.dumps({"op": "ack", "id": "ack"}))
    raise AssertionError(f"no {kind} event")


def test_moves_appended_while_waiting_run_after_the_input():
    s = OnlineSession(ROBOT)
    s.append(PROGRAM.format(timeout=""))
    rows = []
    drain(s, rows)
    rows += [s.hold(10) for _ in range(5)]              # real-time pacing: standing rows
    assert s.append("MOVL (300, 0, 50, 0) V=80\nDOUT 5 ON") == 1
    assert s.phase == "waiting" and s.take(10) is None  # still waiting: nothing moves
    rows.append(s.hold(10))
    assert s.request("input", input=3, state=True)["resumes"]
    drain(s, rows)
    c = joined(rows)
    assert s.phase == "idle" and c["x"][-1] == pytest.approx(300.0, abs=1e-9)
    assert c["do5"][-1] == 1 and c["do5"][:-1].max() == 0     # set where the last move ends
    step = np.abs(np.diff(c["x"]))
    assert step.max() < 80 * s.cycle * 1.01                   # no jump anywhere


def test_a_dout_appended_at_rest_switches_on_the_next_row():
    s = OnlineSession(ROBOT)
    s.append("MOVL (300, 0, 50, 0) V=80")
    drain(s, [])
    rows = []
    s.append("DOUT 6 ON")
    drain(s, rows)
    assert rows and rows[-1].columns["do6"][-1] == 1


def test_an_input_out_of_range_is_refused():
    s = OnlineSession(ROBOT)
    with pytest.raises(OnlineError, match="input 17 is out of range: the robot has inputs 1..16"):
        s.request("input", input=17, state=True)
    assert s.inputs == {}


def test_a_pause_before_a_trigger_holds_it_and_keeps_the_column():
    text = ("START (250, -100, 50, 0)\nMOVL (320, -100, 50, 0) V=30 DOUT(1, ON, 60 mm) "
            "DOUT(2, ON, -0.1 s)\nDOUT 3 ON\nMOVL (320, 0, 50, 0) V=30\n")
    s = OnlineSession(ROBOT)
    s.append(text)
    rows = [s.take(200) for _ in range(3)]
    s.pause()
    drain(s, rows)
    assert s.phase == "paused" and rows[-1].columns["s"][-1] < 60.0
    assert {k: int(v[-1]) for k, v in rows[-1].columns.items() if k.startswith("do")} == \
        {"do1": 0, "do2": 0, "do3": 0}                   # not reached: held OFF, columns kept
    s.resume()
    drain(s, rows)
    c = joined(rows)
    row = np.flatnonzero(np.diff(c["do1"]))[0] + 1
    assert c["s"][row] >= 60.0 - 1e-9 > c["s"][row - 1] and c["segment"][row] == 0
    assert c["do2"][-1] == 1 and c["do3"][-1] == 1
