"""`scaractl serve`: a real WebSocket client against a server on loopback."""

import asyncio
import json
import threading
import time
from contextlib import contextmanager

import numpy as np
import pytest
from websockets.exceptions import ConnectionClosed
from websockets.sync.client import connect

from scaractl.kinematics.robot import default_robot
from scaractl.lang import compile_program
from scaractl.serve import serve_forever
from scaractl.stream import COLUMNS, sample_all
from scaractl.trajectory import build

ROBOT = default_robot()
COMPARED = [c for c in COLUMNS if c != "line"]     # line numbers count the queued statements


@contextmanager
def server(**kw):
    """A server on a free loopback port, in a thread; yields its URL."""
    started, box = threading.Event(), {}

    def run():
        async def main():
            box["loop"], box["stop"] = asyncio.get_running_loop(), asyncio.Event()
            await serve_forever(ROBOT, "127.0.0.1", 0, ready=lambda p: (box.update(port=p),
                                                                       started.set()),
                                stop=box["stop"], **kw)
        asyncio.run(main())

    thread = threading.Thread(target=run, daemon=True)
    thread.start()
    assert started.wait(30)
    try:
        yield f"ws://127.0.0.1:{box['port']}"
    finally:
        box["loop"].call_soon_threadsafe(box["stop"].set)
        thread.join(30)


def ask(ws, op, **data):
    """Send a request; return its reply (samples arriving meanwhile are kept, and acked)."""
    ws.send(json.dumps({"op": op, "id": op, **data}))
    while True:
        msg = json.loads(ws.recv(timeout=30))
        if msg.get("type") == "samples":
            ws.pending = getattr(ws, "pending", []) + [msg]
            ws.send(json.dumps({"op": "ack", "id": "ack"}))
            continue
        if msg.get("id") == "ack":
            continue
        return msg


def receive(ws):
    """The next samples message (acked), skipping replies to acks."""
    while True:
        msg = json.loads(ws.recv(timeout=30))
        if msg.get("type") == "samples":
            ws.pending = getattr(ws, "pending", []) + [msg]
            ws.send(json.dumps({"op": "ack", "id": "ack"}))
            return msg


def read_until_rest(ws, minimum=2):
    """Rows until the stream pauses with the arm at rest."""
    rows = []
    for msg in getattr(ws, "pending", []):
        rows += msg["rows"]
    ws.pending = []
    deadline = time.monotonic() + 60
    while time.monotonic() < deadline:
        try:
            msg = json.loads(ws.recv(timeout=0.5))
        except TimeoutError:    # the stream has paused: done if the arm is at rest
            if len(rows) >= minimum and abs(rows[-1][COLUMNS.index("v")]) < 1e-9:
                break
            continue
        if msg.get("type") == "samples":
            rows += msg["rows"]
            ws.send(json.dumps({"op": "ack", "id": "ack"}))
    return {c: np.array([r[k] for r in rows]) for k, c in enumerate(COLUMNS)}


def start(ws, lines):
    """hello, the program in one message, and a subscription with a window of one."""
    assert ask(ws, "hello")["ok"]
    assert ask(ws, "append", text="\n".join(lines))["ok"]
    assert ask(ws, "subscribe", window=1)["ok"]


def offline(text):
    return sample_all(build(compile_program("CYCLE 2 ms\n" + text, path="o.scr")))


def assert_same(online, off):
    assert len(online["t"]) == len(off["t"])
    for c in COMPARED:
        assert np.abs(online[c] - off[c]).max() <= 1e-9, c


PROGRAM = ["SPEED 40", "ACCEL 150", "ZONE 3", "P1 = (300, -60, 50, 0)", "MOVL P1",
           "MOVC (330, -20, 60, 10) (300, 20, 70, 20)", "MOVL (250, 80, 40, 0)",
           "SPLINE (270, 120, 40, 0) (300, 150, 60, 0)", "WAIT 0.1", "MOVJ J(0, 90, 0, 0)"]


def test_moves_queued_one_message_each_stream_exactly_as_run():
    with server() as url, connect(url) as ws:
        assert ask(ws, "hello")["ok"]
        for line in PROGRAM:
            assert ask(ws, "append", text=line)["ok"], line
        assert ask(ws, "subscribe", window=1)["ok"]
        assert_same(read_until_rest(ws, 10), offline("\n".join(PROGRAM)))


def test_moves_appended_during_motion_join_without_a_stop():
    first = ["SPEED 20", "START (250, -150, 50, 0)", "MOVL (250, 0, 50, 0)"]
    with server() as url, connect(url) as ws:
        start(ws, first)
        reply = ask(ws, "append", text="MOVL (250, 150, 50, 0)")     # collinear: tangent
        assert reply["ok"] and reply["state"]["time_s"] < 6.0          # before braking (6.5 s)
        got = read_until_rest(ws, 10)
    assert_same(got, offline("\n".join(first + ["MOVL (250, 150, 50, 0)"])))
    inside = (got["t"] > 1.5) & (got["t"] < got["t"][-1] - 1.5)
    assert got["v"][inside].min() == pytest.approx(20.0)               # no stop at the junction


def test_feed_change_equals_speed_at():
    prog = ["SPEED 30", "START (250, -150, 50, 0)", "MOVL (250, 150, 50, 0)"]
    with server() as url, connect(url) as ws:
        start(ws, prog)
        receive(ws)
        reply = ask(ws, "feed", value=12.5)
        t = reply["state"]["time_s"]
        got = read_until_rest(ws, 10)
    assert 0 < t < got["t"][-1]
    assert_same(got, offline("\n".join(prog + [f"SPEED 12.5 AT {t!r} s"])))


@pytest.mark.parametrize("ops", [("pause", "resume"), ("abort",)])
def test_pause_resume_and_abort_keep_acceleration_within_limits(ops):
    prog = ["SPEED 40", "ACCEL 100", "DECEL 80", "JERK 800", "START (250, -150, 50, 0)",
            "MOVL (250, 150, 50, 0)"]
    with server() as url, connect(url) as ws:
        start(ws, prog)
        for _ in range(3):
            receive(ws)
        rows = []
        for op in ops:
            reply = ask(ws, op)
            assert reply["ok"], reply
            if op == "pause":
                part = read_until_rest(ws, 10)
                rows.append(part)
                assert ask(ws, "state")["state"]["paused"]
        rows.append(read_until_rest(ws, 10))
    got = {c: np.concatenate([r[c] for r in rows]) for c in COLUMNS}
    assert np.all(np.diff(got["t"]) > 0)
    assert got["a"].max() <= 100 * (1 + 1e-6) and got["a"].min() >= -80 * (1 + 1e-6)
    assert got["v"].min() >= -1e-9
    dv = np.abs(np.diff(got["v"]))
    assert dv.max() <= 100 * 0.002 * 1.01                       # speed continuous
    y_end = got["y"][-1]
    assert (y_end == pytest.approx(150)) if ops == ("pause", "resume") else (y_end < 150)


def test_wrong_messages_are_answered_and_the_server_keeps_running():
    with server() as url, connect(url) as ws:
        ask(ws, "hello")
        ws.send("{not json")
        assert "not JSON" in json.loads(ws.recv(timeout=30))["error"]["message"]
        assert "unknown op 'fly'" in ask(ws, "fly")["error"]["message"]
        assert "needs \"value\" > 0" in ask(ws, "feed", value=-3)["error"]["message"]
        assert "nothing to resume" in ask(ws, "resume")["error"]["message"]
        ok = ask(ws, "append", text="MOVL (300, 0, 50, 0)")
        bad = ask(ws, "append", text="MOVL (300, 0, 50, 0)\nMOVL (900, 0, 0, 0)")
        assert not bad["ok"] and bad["error"]["diagnostics"][0]["line"] == 2
        assert "out of reach" in bad["error"]["diagnostics"][0]["message"] or \
            "reach" in bad["error"]["diagnostics"][0]["message"]
        bad = ask(ws, "append", text="MOVL P9")
        assert "unknown point 'P9'" in bad["error"]["diagnostics"][0]["message"]
        assert ask(ws, "state")["state"]["queued_moves"] == ok["state"]["queued_moves"] == 1
        with pytest.raises(ConnectionClosed):         # oversized: the connection closes (1009)
            ws.send("x" * (2 << 20))
            ws.recv(timeout=30)
        with connect(url) as other:                   # ... and the server goes on
            assert ask(other, "hello")["ok"] and ask(other, "state")["ok"]


def test_a_client_that_drops_mid_motion_does_not_stop_the_others():
    with server() as url, connect(url) as watcher, connect(url) as quitter:
        ask(watcher, "hello")
        ask(quitter, "hello")
        ask(quitter, "subscribe", window=1)            # the stream waits for its acks
        ask(watcher, "subscribe")                      # reads as the socket allows
        ask(watcher, "append", text="START (250, -150, 50, 0)\nMOVL (250, 150, 50, 0) V=60")
        receive(quitter)
        quitter.socket.close()                         # abrupt: no closing handshake
        got = read_until_rest(watcher, 10)
    assert got["y"][-1] == pytest.approx(150)


def test_token_is_required_and_checked():
    with server(token="s3cret") as url:
        with connect(url) as ws:
            assert "send {\"op\": \"hello\"" in ask(ws, "state")["error"]["message"]
        with connect(url) as ws:
            assert ask(ws, "hello", token="wrong")["error"]["message"] == "bad token"
            with pytest.raises(ConnectionClosed):
                ws.recv(timeout=30)
        with connect(url) as ws:
            assert ask(ws, "hello", token="s3cret")["ok"] and ask(ws, "state")["ok"]


def test_binding_off_loopback_needs_a_token():
    from scaractl.errors import ScaraError

    with pytest.raises(ScaraError, match="not loopback"):
        asyncio.run(serve_forever(ROBOT, "0.0.0.0", 0))


def test_ctrl_c_brings_the_arm_to_a_stop_then_the_server_exits():
    import signal
    import socket
    import subprocess
    import sys

    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    proc = subprocess.Popen([sys.executable, "-m", "scaractl.cli", "serve", "--port", str(port)],
                            stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    try:
        assert "serving on ws://127.0.0.1" in proc.stdout.readline()
        with connect(f"ws://127.0.0.1:{port}") as ws:
            start(ws, ["SPEED 30", "START (250, -150, 50, 0)", "MOVL (250, 150, 50, 0)"])
            for _ in range(5):
                receive(ws)
            proc.send_signal(signal.SIGINT)
            rows = []
            for msg in ws.pending:
                rows += msg["rows"]
            with pytest.raises(ConnectionClosed):
                while True:
                    msg = json.loads(ws.recv(timeout=30))
                    if msg.get("type") == "samples":
                        rows += msg["rows"]
                        ws.send(json.dumps({"op": "ack", "id": "ack"}))
        out, _ = proc.communicate(timeout=30)
    finally:
        proc.kill()
    v, y = [r[COLUMNS.index("v")] for r in rows], rows[-1][COLUMNS.index("y")]
    assert abs(v[-1]) < 1e-9 and y < 150 - 1           # stopped along the path, short of the end
    assert max(abs(a - b) for a, b in zip(v, v[1:])) < 100 * 0.002 * 1.01
    assert proc.returncode == 0 and "stopped after" in out


def test_cli_serve_refuses_a_public_address_without_a_token():
    from typer.testing import CliRunner

    from scaractl.cli import app

    result = CliRunner().invoke(app, ["serve", "--host", "0.0.0.0", "--port", "0"])
    assert result.exit_code == 1 and "not loopback" in result.output
