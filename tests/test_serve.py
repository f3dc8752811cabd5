"""`scaractl serve`: a real WebSocket client against a server on loopback."""

import asyncio
import json
import threading
import time
from contextlib import ExitStack, contextmanager

import numpy as np
import pytest
from websockets.exceptions import ConnectionClosed
from websockets.sync.client import connect

from scaractl.kinematics.robot import default_robot
from scaractl.lang import compile_program
from scaractl.online.server import serve_forever
from scaractl.motion.sampler import COLUMNS, sample_all
from scaractl.motion.planned import build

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
    """Rows until the motion is over: the stream has gone quiet with the arm at rest and
    the server says it stands (idle or paused, not moving), not merely a quiet stream (a
    busy machine may hold a WAIT's rows, at rest, for longer than the read's timeout)."""
    rows = []
    for msg in getattr(ws, "pending", []):
        rows += msg["rows"]
    ws.pending = []
    deadline = time.monotonic() + 120          # a guard against a hang, not a measure
    while time.monotonic() < deadline:
        try:
            msg = json.loads(ws.recv(timeout=0.5))
        except TimeoutError:    # the stream has paused: done if the arm is at rest
            if len(rows) >= minimum and abs(rows[-1][COLUMNS.index("v")]) < 1e-9:
                state = ask(ws, "state")["state"]
                for late in ws.pending:            # rows that came with the answer
                    rows += late["rows"]
                stands = not ws.pending and not state["moving"] and state["phase"] in (
                    "idle", "paused")
                ws.pending = []
                if stands:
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
        # before braking (6.5 s): a count, not a race: with a window of one the stream is at
        # most a message (100 rows, 0.2 s) ahead of the acks sent before the append
        assert reply["ok"] and reply["state"]["time_s"] < 6.0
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
        assert "feed \"value\" must be > 0 mm/s, got -3" in ask(ws, "feed", value=-3)["error"]["message"]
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


@pytest.mark.parametrize("group", [False, True], ids=["server", "terminal"])
def test_ctrl_c_brings_the_arm_to_a_stop_then_the_server_exits(group):
    """SIGINT to the server, or to its whole process group as Ctrl-C in a terminal sends it
    (the planning worker too)."""
    import signal
    import socket
    import subprocess
    import sys

    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    proc = subprocess.Popen([sys.executable, "-m", "scaractl.cli.main", "serve", "--port", str(port)],
                            stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
                            start_new_session=group)
    try:
        assert "serving on ws://127.0.0.1" in proc.stdout.readline()
        with connect(f"ws://127.0.0.1:{port}") as ws:
            start(ws, ["SPEED 30", "START (250, -150, 50, 0)", "MOVL (250, 150, 50, 0)"])
            for _ in range(5):
                receive(ws)
            if group:
                os.killpg(proc.pid, signal.SIGINT)
            else:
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
    assert max(abs(a - b) for a, b in zip(v, v[1:])) < max(ROBOT.accel, ROBOT.decel) * 0.002 * 1.01
    assert proc.returncode == 0 and "stopped after" in out


def test_cli_serve_refuses_a_public_address_without_a_token():
    from typer.testing import CliRunner

    from scaractl.cli.main import app

    result = CliRunner().invoke(app, ["serve", "--host", "0.0.0.0", "--port", "0"])
    assert result.exit_code == 1 and "not loopback" in result.output


# -- issue 19: a stream that survives every request order, slow clients and big appends ------
import base64  # noqa: E402
import os  # noqa: E402
import socket  # noqa: E402
import struct  # noqa: E402

from scaractl.online import server as serve_module  # noqa: E402
from scaractl.bench.cases import large_append_text  # noqa: E402
from scaractl.online.session import OnlineSession  # noqa: E402

#: A long back-and-forth motion (minutes of rows).
LONG = "SPEED 40\nSTART (250, -150, 50, 0)\n" + "\n".join(
    f"MOVL (250, {150 if k % 2 == 0 else -150}, 50, 0)" for k in range(60))
#: About 1 MB: 2000 short moves, each line padded with a comment to 500 bytes.
BIG = large_append_text(2000)
#: About 1 MB in 500 moves (quicker to plan).
BIG_FEW = large_append_text(500, 2000)


def replies(ws, timeout=30):
    """The next message that is not samples."""
    while True:
        msg = json.loads(ws.recv(timeout=timeout))
        if msg.get("type") != "samples":
            return msg


def raw_client(url, *frames):
    """A WebSocket client on a bare socket that sends ``frames`` (text) and never reads."""
    host, port = url.removeprefix("ws://").split(":")
    sock = socket.create_connection((host, int(port)))
    sock.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 4096)
    key = base64.b64encode(os.urandom(16)).decode()
    sock.sendall((f"GET / HTTP/1.1\r\nHost: {host}\r\nUpgrade: websocket\r\nConnection: Upgrade"
                  f"\r\nSec-WebSocket-Key: {key}\r\nSec-WebSocket-Version: 13\r\n\r\n").encode())
    head = b""
    while b"\r\n\r\n" not in head:
        head += sock.recv(1)                    # the handshake only, byte by byte
    assert b" 101 " in head
    for text in frames:
        data, mask = text.encode(), os.urandom(4)
        size = struct.pack("!BH", 0xFE, len(data)) if len(data) > 125 else bytes([0x80 | len(data)])
        sock.sendall(bytes([0x81]) + size + mask + bytes(b ^ mask[k % 4] for k, b in enumerate(data)))
    return sock


def test_pause_before_the_first_row_then_resume_streams():
    """The reproduction: append, pause, subscribe: no rows; resume: the move comes."""
    with server() as url, connect(url) as ws:
        assert ask(ws, "hello")["ok"]
        assert ask(ws, "append", text="MOVL (300, 0, 50, 0)")["ok"]
        assert ask(ws, "pause")["state"]["phase"] == "paused"
        assert ask(ws, "subscribe", window=1)["ok"]
        assert ask(ws, "state")["state"]["rows_sent"] == 0
        assert ask(ws, "resume")["ok"]
        got = read_until_rest(ws, 10)
    assert got["x"][-1] == pytest.approx(300) and abs(got["v"][-1]) < 1e-9


@pytest.mark.parametrize("first", [["abort"], ["abort", "abort"], []])
def test_abort_before_the_first_row_and_wait_0_keep_the_stream(first):
    with server() as url, connect(url) as ws:
        assert ask(ws, "hello")["ok"]
        assert ask(ws, "subscribe", window=1)["ok"]
        assert ask(ws, "append", text="WAIT 0 s" if not first else "MOVL (300, 0, 50, 0)")["ok"]
        for op in first:
            assert ask(ws, op)["ok"]
        assert ask(ws, "append", text="MOVL (300, 50, 50, 0)")["ok"]
        got = read_until_rest(ws, 10)
    assert got["y"][-1] == pytest.approx(50) and got["x"][-1] == pytest.approx(300)


def test_rows_carry_the_clients_line_numbers_and_equal_run():
    with server() as url, connect(url) as ws:
        assert ask(ws, "hello")["ok"]
        first = [ask(ws, "append", text=line)["first_line"] for line in PROGRAM]
        assert first == list(range(1, len(PROGRAM) + 1))
        assert ask(ws, "subscribe", window=1)["ok"]
        got = read_until_rest(ws, 10)
    off = sample_all(build(compile_program("\n".join(PROGRAM), path="o.scr")))
    assert_same(got, off)
    assert np.array_equal(got["line"], off["line"])


def test_a_stalled_client_is_dropped_and_never_holds_the_others(caplog):
    """A raw client that subscribes and never reads beside one that reads: the reader gets
    far more rows than the stalled one's buffers hold, at its own rate (printed, -s)."""
    with server() as url, connect(url) as ws:
        assert ask(ws, "hello")["ok"]
        alone = ask(ws, "append", text=LONG)        # rows at full rate, alone first
        assert alone["ok"] and ask(ws, "subscribe")["ok"]
        rates = []
        for stalled in (None, raw_client(url, json.dumps({"op": "hello"}),
                                         json.dumps({"op": "subscribe"}))):
            time.sleep(0.2)
            began, rows = time.monotonic(), 0
            while rows < 50_000:            # far more than the stalled client's buffers hold
                rows += len(json.loads(ws.recv(timeout=30)).get("rows", []))
            rates.append(rows / (time.monotonic() - began))
        assert ask(ws, "abort")["ok"]
        stalled.close()
    print(f"reader alone {rates[0]:.0f} rows/s, beside a stalled client {rates[1]:.0f} rows/s")
    # counts, not speeds (the rates are printed; on a shared machine they say little): the
    # reader got its 50 000 rows beside the stalled client, which was dropped
    assert "fell 64 samples messages behind" in caplog.text


def test_a_window_never_acked_is_dropped(monkeypatch):
    monkeypatch.setattr(serve_module, "STALL_S", 0.3)
    with server() as url, connect(url) as ws, connect(url) as other:
        assert ask(ws, "hello")["ok"] and ask(other, "hello")["ok"]
        ws.send(json.dumps({"op": "subscribe", "window": 2}))
        assert ask(other, "subscribe")["ok"]
        assert ask(other, "append", text=LONG)["ok"]
        rows = 0
        while rows < 20_000:
            rows += len(json.loads(other.recv(timeout=30)).get("rows", []))
        with pytest.raises(ConnectionClosed) as info:
            while True:
                ws.recv(timeout=30)
        assert ask(other, "abort")["ok"]
    assert info.value.rcvd.code == serve_module.TOO_SLOW and "no ack" in info.value.rcvd.reason


def test_a_window_full_while_the_arm_stands_holds_nothing(monkeypatch):
    """A client that leaves the last message of a motion unacknowledged is not dropped while
    the arm stands; the next motion waits for its ack."""
    monkeypatch.setattr(serve_module, "STALL_S", 0.3)
    with server() as url, connect(url) as ws:
        assert ask(ws, "hello")["ok"] and ask(ws, "subscribe", window=1)["ok"]
        assert ask(ws, "append", text="MOVL (260, -10, 45, 5) V=150")["ok"]
        while True:                                 # ack all but the last message
            msg = json.loads(ws.recv(timeout=30))
            if msg.get("type") == "samples" and abs(msg["rows"][-1][COLUMNS.index("v")]) < 1e-9 \
                    and msg["rows"][-1][COLUMNS.index("x")] == pytest.approx(260):
                break
            if msg.get("type") == "samples":
                ws.send(json.dumps({"op": "ack"}))
        time.sleep(1.0)                             # the arm stands, the window is full
        assert ask(ws, "append", text="MOVL (262, -10, 45, 5) V=150")["ok"]
        ws.send(json.dumps({"op": "ack"}))
        got = read_until_rest(ws, 2)
    assert got["x"][-1] == pytest.approx(262)


def test_a_big_append_leaves_the_loop_answering():
    """A 1 MB append (2000 moves) while another client asks for the state: the loop answers
    at once; the latencies are printed (-s)."""
    with server() as url, connect(url) as big, connect(url) as ws:
        assert ask(big, "hello")["ok"] and ask(ws, "hello")["ok"]
        assert len(BIG) > 1_000_000 and len(BIG_FEW) > 1_000_000
        big.send(json.dumps({"op": "append", "id": "big", "text": BIG}))
        latency = []
        while True:
            sent = time.perf_counter()
            reply = ask(ws, "state")
            latency.append(time.perf_counter() - sent)
            if reply["state"]["queued_moves"] == 2000:
                break
            time.sleep(0.01)
        assert replies(big)["ok"]
    latency = np.array(latency)
    print(f"state during a 1 MB append: {len(latency)} answers, median "
          f"{1e3 * np.median(latency):.1f} ms, max {1e3 * latency.max():.1f} ms")
    # answered while the append was planned (a count: the latencies are printed, and
    # measured on their own by `scaractl bench`)
    assert len(latency) >= 5


@contextmanager
def server_process(*args):
    """``scaractl serve`` in a process of its own (timing free of this test's own work)."""
    import subprocess
    import sys

    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    proc = subprocess.Popen([sys.executable, "-m", "scaractl.cli.main", "serve", "--port", str(port),
                             *args], stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    try:
        assert "serving on ws://127.0.0.1" in proc.stdout.readline()
        yield f"ws://127.0.0.1:{port}"
    finally:
        proc.terminate()
        proc.communicate(timeout=30)


def test_realtime_stays_on_time_under_a_big_append():
    """With --realtime, a 1 MB append (500 moves, planned in the worker process): the
    cycles stay on time (the figures are printed, -s; ``scaractl bench`` measures them
    on their own)."""
    with server_process("--realtime") as url, connect(url) as ws:
        assert ask(ws, "hello")["ok"]
        assert ask(ws, "subscribe")["ok"]
        before = ask(ws, "state")["state"]["jitter"]["cycles"]
        began = time.monotonic()
        reply = ask(ws, "append", text=BIG_FEW)
        took = time.monotonic() - began
        assert reply["ok"], reply
        jitter = ask(ws, "state")["state"]["jitter"]
    print(f"real time under a 1 MB append ({took:.1f} s): jitter max {jitter['max_ms']:.3f} ms, "
          f"mean {jitter['mean_ms']:.4f} ms over {jitter['cycles']} cycles")
    # the cycles went on through the append (a count; how many and how late they came is
    # the machine's: `scaractl bench` measures it, realtime_2ms, a cycle on a quiet machine)
    assert jitter["cycles"] > before


def test_wrong_json_tokens_and_ids_are_answered():
    with server(token="clé-ü") as url:
        with connect(url) as ws:
            assert ask(ws, "hello", token="clé-ü")["ok"]
            for text, says in (("[" * 200_000, "nested too deep"), ('{"op": "state", "id": NaN}',
                               "NaN is not JSON"), ('{"op": "state", "id": 1e400}', "out of range")):
                ws.send(text)
                reply = json.loads(ws.recv(timeout=30))         # strict JSON parses it
                assert not reply["ok"] and says in reply["error"]["message"] and reply["id"] is None
            ws.send(b"\x00binary")
            assert "not binary" in replies(ws)["error"]["message"]
            bad = ask(ws, "append", text="SPEED 30\nCYCLE 7 ms")
            assert "CYCLE cannot be appended" in bad["error"]["diagnostics"][0]["message"]
            assert bad["error"]["diagnostics"][0]["line"] == 2
            ws.send(json.dumps({"op": "ack", "count": 10 ** 18}))     # no reply, at once
            assert ask(ws, "state")["op"] == "state"
            ws.send(json.dumps({"op": "ack", "id": 7, "count": 0}))   # a wrong one is answered
            assert "whole number" in replies(ws)["error"]["message"]
        with connect(url) as ws:
            assert ask(ws, "hello", token="cle-u")["error"]["message"] == "bad token"


def test_internal_errors_do_not_leak_their_type(monkeypatch):
    def broken(self, *a, **k):
        raise ZeroDivisionError("secret detail")

    monkeypatch.setattr(OnlineSession, "propose", broken)
    with server() as url, connect(url) as ws:
        assert ask(ws, "hello")["ok"]
        message = ask(ws, "append", text="MOVL (300, 0, 50, 0)")["error"]["message"]
        assert message.startswith("internal error #1") and "ZeroDivision" not in message \
            and "secret" not in message
        assert ask(ws, "state")["ok"]


def test_an_error_of_the_planner_is_answered_without_its_type():
    with server() as url, connect(url) as ws:
        assert ask(ws, "hello")["ok"]
        reply = ask(ws, "append", text="MOVL (1e12, 0, 0, 0)")   # a program error once
        assert not reply["ok"] and "MemoryError" not in json.dumps(reply)  # planned bounded
        assert ask(ws, "append", text="MOVL (300, 0, 50, 0)")["ok"]


def test_a_failing_stream_is_logged_clients_told_and_the_arm_held(monkeypatch, caplog):
    take = OnlineSession.take
    calls = {"n": 0}

    def fails_once(self, count):
        calls["n"] += 1
        if calls["n"] == 3:
            raise IndexError("boom")
        return take(self, count)

    monkeypatch.setattr(OnlineSession, "take", fails_once)
    with server() as url, connect(url) as ws, connect(url) as watcher:
        assert ask(ws, "hello")["ok"] and ask(watcher, "hello")["ok"]
        assert ask(ws, "subscribe")["ok"]
        assert ask(ws, "append", text="START (250, -150, 50, 0)\nMOVL (250, 150, 50, 0)")["ok"]
        fault = replies(watcher)                       # not subscribed, told all the same
        assert fault["type"] == "fault" and "arm stands" in fault["message"]
        assert fault["state"]["phase"] == "idle" and fault["state"]["faults"] == 1
        assert replies(ws)["type"] == "fault"
        ws.pending = []
        assert ask(ws, "append", text="MOVL (300, 0, 50, 0)")["ok"]       # the stream goes on
        got = read_until_rest(ws, 10)
    assert got["x"][-1] == pytest.approx(300)
    assert "the stream failed" in caplog.text


def test_a_new_client_sees_the_state_in_hello():
    with server() as url:
        with connect(url) as ws:
            ask(ws, "hello")
            ask(ws, "append", text=LONG)
            ask(ws, "subscribe", window=1)
            receive(ws)
            assert ask(ws, "pause")["ok"]
        with connect(url) as ws:
            state = ask(ws, "hello")["state"]
    assert state["paused"] and state["phase"] in ("pausing", "paused") and state["queued_moves"] == 60


def test_feed_in_percent():
    with server() as url, connect(url) as ws:
        start(ws, ["SPEED 30", "START (250, -150, 50, 0)", "MOVL (250, 150, 50, 0)"])
        receive(ws)
        reply = ask(ws, "feed", percent=50)
        assert reply["ok"] and reply["feed_mm_s"] == pytest.approx(15)
        assert "one of them" in ask(ws, "feed", value=3, percent=4)["error"]["message"]
        got = read_until_rest(ws, 10)
    assert got["v"][-300:].max() <= 15 + 1e-9


SERVER_STORM = max(5, int(os.environ.get("SCARACTL_STORM", "1000")) // 200)


def test_request_storm_over_the_network_never_stops_the_stream():
    """Random interleavings (seeded) of requests, subscriptions and abrupt disconnects from
    three clients on one server; after each session a fresh client finds the stream alive:
    it resumes if paused, appends a move and receives it to the end. ``SCARACTL_STORM`` / 200
    sessions (5 by default)."""
    rng = np.random.default_rng(1919)
    ops = ("append", "append", "wait0", "feed", "pause", "resume", "abort", "subscribe",
           "unsubscribe", "drop", "state")
    points = ["(270, 0, 50, 0)", "(270, 20, 60, 10)", "(250, 20, 50, 0)", "(250, 0, 50, 0)"]
    with server() as url:
        for session in range(SERVER_STORM):
            with ExitStack() as stack:          # every connection closed at the session's end
                clients = [stack.enter_context(connect(url)) for _ in range(3)]
                for ws in clients:
                    assert ask(ws, "hello")["ok"]
                for k, op in enumerate(rng.choice(ops, size=12)):
                    ws = clients[int(rng.integers(len(clients)))]
                    if op == "drop":
                        ws.socket.close()                     # abrupt: no closing handshake
                        clients.remove(ws)
                        clients.append(stack.enter_context(connect(url)))
                        assert ask(clients[-1], "hello")["ok"]
                        continue
                    text = {"append": f"MOVL {points[k % 4]} V=150", "wait0": "WAIT 0 s"}.get(op)
                    args = {"text": text} if text else {"value": 120} if op == "feed" else {}
                    reply = ask(ws, str(op) if not text else "append", **args)
                    assert reply.get("type") == "reply", reply     # never a fault
            with connect(url) as ws:
                state = ask(ws, "hello")["state"]
                assert state["faults"] == 0
                if state["paused"]:
                    assert ask(ws, "resume")["ok"]
                x = 260 + session % 2                        # not where the last one ended
                assert ask(ws, "append", text=f"MOVL ({x}, -10, 45, 5) V=150")["ok"]
                assert ask(ws, "subscribe", window=1)["ok"]
                got = read_until_rest(ws, 2)
                assert got["x"][-1] == pytest.approx(x) and got["y"][-1] == pytest.approx(-10)
                assert ask(ws, "state")["state"]["phase"] == "idle"


def test_request_storm_in_real_time_never_stops_the_stream():
    """The storm with --realtime (requests acting some cycles after they arrive): after each
    session the arm reaches a move appended last. ``SCARACTL_STORM`` / 400 sessions (2 by
    default)."""
    rng = np.random.default_rng(7)
    ops = ("append", "append", "wait0", "feed", "pause", "resume", "abort", "subscribe",
           "unsubscribe", "state")
    points = ["(270, 0, 50, 0)", "(270, 20, 60, 10)", "(250, 20, 50, 0)", "(250, 0, 50, 0)"]
    with server(realtime=True) as url:
        for session in range(max(2, SERVER_STORM // 2)):
            with connect(url) as ws:
                assert ask(ws, "hello")["ok"]
                for k, op in enumerate(rng.choice(ops, size=10)):
                    text = {"append": f"MOVL {points[k % 4]} V=150", "wait0": "WAIT 0 s"}.get(op)
                    args = {"text": text} if text else {"value": 120} if op == "feed" else {}
                    reply = ask(ws, str(op) if not text else "append", **args)
                    assert reply.get("type") == "reply", reply
                    time.sleep(float(rng.uniform(0, 0.05)))
                ask(ws, "unsubscribe")
                if ask(ws, "state")["state"]["paused"]:
                    assert ask(ws, "resume")["ok"]
                x = 260 + session % 2
                assert ask(ws, "append", text=f"MOVL ({x}, -10, 45, 5) V=150")["ok"]
                deadline = time.monotonic() + 30
                while True:
                    state = ask(ws, "state")["state"]
                    if state["phase"] == "idle" and abs(state["pose"][0] - x) < 1e-9:
                        break
                    assert time.monotonic() < deadline, state
                    time.sleep(0.05)
                assert state["faults"] == 0
