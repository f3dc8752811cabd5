"""``scaractl serve``: the online interpolator behind a WebSocket (docs/protocol.md).

One :class:`~scaractl.online.OnlineSession` per server; every client may send requests and
subscribe to the stream. Requests are JSON objects with an ``op``; every request gets a
reply (``{"id", "ok": true, ...}`` or ``{"id", "ok": false, "error": {...}}``) and the server
keeps running whatever a client sends. Samples go to subscribers as
``{"type": "samples", "columns": [...], "rows": [[...], ...]}`` batches.

Pacing: with ``realtime`` one row per cycle of wall time (jitter measured, in ``state``);
otherwise as fast as the slowest subscriber reads (each has a bounded queue: the stream
waits for it). A client that goes away is dropped; the others go on.
"""

from __future__ import annotations

import asyncio
import collections
import contextlib
import hmac
import ipaddress
import json
import math
import time
from dataclasses import dataclass, field

import numpy as np
from websockets.asyncio.server import ServerConnection, serve
from websockets.exceptions import ConnectionClosed

from scaractl.errors import ProgramError, ScaraError
from scaractl.kinematics.robot import Robot
from scaractl.online import OnlineSession
from scaractl.stream import COLUMNS, UNITS

#: Largest request accepted [bytes]; a larger one closes the connection (code 1009).
MAX_MESSAGE = 1 << 20
#: Rows per samples message.
BATCH = 100
#: Real time: rows computed ahead at a time (a request acts at most this many cycles later).
AHEAD = 10
#: Real time: the last part of each cycle waited out busily, not by the event loop [s].
SPIN = 0.0012
#: Samples messages waiting per subscriber before the stream waits (or, in real time, drops it).
QUEUE = 64
OPS = ("hello", "append", "feed", "pause", "resume", "abort", "state", "subscribe", "unsubscribe",
       "ack")


def is_loopback(host: str) -> bool:
    if host == "localhost":
        return True
    try:
        return ipaddress.ip_address(host).is_loopback
    except ValueError:
        return False


@dataclass(eq=False)
class _Client:
    conn: ServerConnection
    authorized: bool
    queue: asyncio.Queue | None = None       # set while subscribed
    sender: asyncio.Task | None = None
    credit: asyncio.Semaphore | None = None  # samples messages it may receive before an ack


@dataclass
class Jitter:
    """How late each real-time cycle was sent [s]."""

    count: int = 0
    worst: float = 0.0
    total: float = 0.0

    def add(self, late: float) -> None:
        self.count += 1
        self.worst = max(self.worst, late)
        self.total += late

    def as_json(self) -> dict:
        return {"cycles": self.count, "max_ms": 1e3 * self.worst,
                "mean_ms": 1e3 * self.total / self.count if self.count else 0.0}


@dataclass
class Server:
    session: OnlineSession
    realtime: bool = False
    token: str | None = None
    clients: set = field(default_factory=set)
    jitter: Jitter = field(default_factory=Jitter)
    stopping: bool = False
    wake: asyncio.Event = field(default_factory=asyncio.Event)

    # -- connections ----------------------------------------------------------------------
    async def handler(self, conn: ServerConnection) -> None:
        client = _Client(conn, authorized=self.token is None)
        self.clients.add(client)
        try:
            async for message in conn:
                reply = self.request(client, message)
                await conn.send(json.dumps(reply))
                if reply.get("close"):
                    await conn.close(1008, "bad token")
                    break
        except ConnectionClosed:
            pass
        finally:
            self._unsubscribe(client)
            self.clients.discard(client)

    def request(self, client: _Client, message) -> dict:
        """One request -> its reply. Never raises for what a client sends."""
        try:
            data = json.loads(message)
        except (ValueError, TypeError) as error:
            return _error(None, f"not JSON: {error}")
        if not isinstance(data, dict):
            return _error(None, "a request is a JSON object with an \"op\"")
        rid, op = data.get("id"), data.get("op")
        if op not in OPS:
            return _error(rid, f"unknown op {op!r}; expected one of {', '.join(OPS)}")
        if op == "hello":
            if self.token is not None and not hmac.compare_digest(str(data.get("token", "")),
                                                                  self.token):
                return _error(rid, "bad token", close=True)
            client.authorized = True
            return {"id": rid, "ok": True, "columns": list(COLUMNS),
                    "units": [UNITS[c] for c in COLUMNS], "cycle_s": self.session.cycle}
        if not client.authorized:
            return _error(rid, "send {\"op\": \"hello\", \"token\": ...} first", close=True)
        try:
            result = self._do(client, op, data)
        except ProgramError as error:
            return _error(rid, "the program is wrong", diagnostics=[
                {"line": d.span.line if d.span else None,
                 "column": d.span.column if d.span else None,
                 "message": d.message, "hint": d.hint} for d in error.diagnostics],
                text=str(error))
        except ScaraError as error:
            return _error(rid, str(error))
        except Exception as error:  # noqa: BLE001 - a bug must not cost the client its link
            return _error(rid, f"internal error ({type(error).__name__}: {error}); "
                               "the queue is unchanged")
        self.wake.set()
        return {"id": rid, "ok": True, **result}

    def _do(self, client: _Client, op: str, data: dict) -> dict:
        s = self.session
        if op == "append":
            text = data.get("text")
            if not isinstance(text, str):
                raise ScaraError("append needs \"text\": one statement or a whole program")
            return {"moves": s.append(text), "state": s.state()}
        if op == "feed":
            value = data.get("value")
            if not isinstance(value, (int, float)) or isinstance(value, bool) \
                    or not math.isfinite(value) or value <= 0:
                raise ScaraError(f"feed needs \"value\" > 0 [mm/s], got {value!r}")
            s.feed(float(value))
        elif op == "pause":
            s.pause()
        elif op == "resume":
            s.resume()
        elif op == "abort":
            s.abort()
        elif op == "subscribe":
            window = data.get("window")
            if window is not None and (not isinstance(window, int) or isinstance(window, bool)
                                       or window < 1):
                raise ScaraError(f"subscribe: \"window\" must be a whole number >= 1, got {window!r}")
            if client.queue is None:
                client.queue = asyncio.Queue(QUEUE)
                client.credit = asyncio.Semaphore(window) if window else None
                client.sender = asyncio.create_task(self._send_loop(client))
        elif op == "ack":
            count = data.get("count", 1)
            if not isinstance(count, int) or isinstance(count, bool) or count < 1:
                raise ScaraError(f"ack: \"count\" must be a whole number >= 1, got {count!r}")
            if client.credit is not None:
                for _ in range(count):
                    client.credit.release()
            return {}
        elif op == "unsubscribe":
            self._unsubscribe(client)
        state = s.state()
        if self.realtime:
            state["jitter"] = self.jitter.as_json()
        return {"state": state}

    def _unsubscribe(self, client: _Client) -> None:
        if client.sender is not None:
            client.sender.cancel()
        if client.credit is not None:          # a publisher waiting on it goes on
            client.credit.release()
        client.queue = client.sender = client.credit = None

    async def _send_loop(self, client: _Client) -> None:
        with contextlib.suppress(ConnectionClosed, asyncio.CancelledError):
            while True:
                await client.conn.send(await client.queue.get())

    # -- the stream -----------------------------------------------------------------------
    def subscribers(self) -> list[_Client]:
        return [c for c in self.clients if c.queue is not None]

    async def publish(self, chunk) -> None:
        message = json.dumps({"type": "samples", "columns": list(COLUMNS),
                              "rows": np.column_stack([chunk.columns[c] for c in COLUMNS]).tolist()})
        for client in self.subscribers():
            if self.realtime:
                try:
                    client.queue.put_nowait(message)
                except asyncio.QueueFull:       # real time does not wait: drop the slow one
                    self._unsubscribe(client)
                    with contextlib.suppress(Exception):
                        await client.conn.close(1013, "too slow for the real-time stream")
            else:
                if client.credit is not None:
                    await client.credit.acquire()
                if client.queue is not None:
                    await client.queue.put(message)

    async def run_stream(self) -> None:
        """Rows to subscribers: paced by the cycle (real time) or by the readers."""
        cycle = self.session.cycle
        start = time.perf_counter()
        sent = 0
        ahead: collections.deque = collections.deque()
        while True:
            if self.realtime:
                if not ahead:     # rows are computed AHEAD cycles at a time, sent one a cycle
                    chunk = self.session.take(AHEAD) or self.session.hold(AHEAD)
                    ahead.extend(chunk[k:k + 1] for k in range(len(chunk)))
                due = start + (sent + 1) * cycle
                # the event loop wakes up to a millisecond late: sleep to just before the
                # cycle, then wait out the rest (a fraction of a millisecond of busy wait)
                await asyncio.sleep(max(0.0, due - time.perf_counter() - SPIN))
                while time.perf_counter() < due:
                    pass
                self.jitter.add(max(0.0, time.perf_counter() - due))
                sent += 1
                await self.publish(ahead.popleft())
            else:
                chunk = self.session.take(BATCH) if self.subscribers() else None
                if chunk is None:
                    if self.stopping:
                        return
                    self.wake.clear()
                    with contextlib.suppress(asyncio.TimeoutError):
                        await asyncio.wait_for(self.wake.wait(), 0.05)
                    continue
                await self.publish(chunk)
            if self.stopping and not self.session.moving and not ahead:
                return


def _error(rid, message: str, close: bool = False, **extra) -> dict:
    reply = {"id": rid, "ok": False, "error": {"message": message, **extra}}
    if close:
        reply["close"] = True
    return reply


async def serve_forever(robot: Robot, host: str = "127.0.0.1", port: int = 8765,
                        realtime: bool = False, token: str | None = None, cycle: float = 0.002,
                        ready=None, stop: asyncio.Event | None = None) -> Server:
    """Run the server until ``stop`` is set (or the task is cancelled); then bring the arm
    to a controlled stop in the stream and close. ``ready(port)`` is called once listening."""
    if not is_loopback(host) and not token:
        raise ScaraError(f"--host {host} is not loopback: give a --token that clients must send")
    server = Server(OnlineSession(robot, cycle), realtime, token)
    stop = stop or asyncio.Event()
    async with serve(server.handler, host, port, max_size=MAX_MESSAGE) as ws:
        if ready is not None:
            ready(ws.sockets[0].getsockname()[1])
        stream = asyncio.create_task(server.run_stream())
        try:
            await stop.wait()
        finally:
            server.stopping = True
            if server.session.moving and not server.session.paused:
                server.session.pause()
            server.wake.set()
            with contextlib.suppress(Exception):
                await asyncio.wait_for(stream, 10.0)
            stream.cancel()
    return server
